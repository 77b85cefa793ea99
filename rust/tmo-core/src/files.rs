//! The files the core opens itself (floor files): regular files only, checked before they are opened.
//!
//! Opening a FIFO for reading waits for a writer, forever if none comes, and no signal reaches a thread blocked
//! in `open`; a device may never end. So a path is examined first ([`std::fs::metadata`], which follows links
//! and opens nothing), and the opened file again, in case the path was replaced in between.

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::Path;

/// What a file that is not a regular file is, for messages ("a FIFO (named pipe)", "a folder", ...).
fn kind(meta: &Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
        if t.is_block_device() || t.is_char_device() {
            return "a device";
        }
    }
    "not a file"
}

/// `Ok` for a regular file, else an [`io::ErrorKind::InvalidInput`] error saying what it is.
fn regular(meta: &Metadata) -> io::Result<()> {
    if meta.is_file() {
        return Ok(());
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("it is {}, not a regular file; give a file", kind(meta)),
    ))
}

/// The bytes of the regular file at `path` (a link to one is followed), like [`std::fs::read`].
///
/// A folder, a FIFO, a socket or a device is refused without being opened.
pub(crate) fn read_regular(path: &Path) -> io::Result<Vec<u8>> {
    regular(&std::fs::metadata(path)?)?;
    let mut file = File::open(path)?;
    regular(&file.metadata()?)?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes)?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_regular_file_and_refuses_a_folder() {
        let dir = std::env::temp_dir().join(format!("tmo-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("floor.json");
        std::fs::write(&file, b"{}").unwrap();
        assert_eq!(read_regular(&file).unwrap(), b"{}");
        let e = read_regular(&dir).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert_eq!(
            e.to_string(),
            "it is a folder, not a regular file; give a file"
        );
        let missing = read_regular(&dir.join("missing.json")).unwrap_err();
        assert_eq!(missing.kind(), io::ErrorKind::NotFound);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A FIFO as a floor file: `read_floor` returns an error instead of waiting in `open` for a writer.
    #[cfg(unix)]
    #[test]
    fn a_fifo_floor_is_refused_before_it_is_opened() {
        let dir = std::env::temp_dir().join(format!("tmo-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("floor.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("no mkfifo here: skipped");
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let path = fifo.clone();
        let reader = std::thread::spawn(move || {
            let _ = tx.send(crate::map_io::read_floor(&path).map(|_| ()));
        });
        let got = rx.recv_timeout(std::time::Duration::from_secs(20));
        if got.is_err() {
            // the reader waits in `open`: a writer lets it go, so that the test ends (and fails)
            drop(std::fs::OpenOptions::new().write(true).open(&fifo));
        }
        reader.join().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let e = got
            .expect("read_floor waited for the FIFO's writer")
            .unwrap_err();
        assert!(
            e.to_string()
                .ends_with("it is a FIFO (named pipe), not a regular file; give a file"),
            "{e}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn refuses_a_device_without_waiting_for_it() {
        // /dev/zero never ends: read whole, it would fill the memory
        let e = read_regular(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "it is a device, not a regular file; give a file"
        );
    }
}
