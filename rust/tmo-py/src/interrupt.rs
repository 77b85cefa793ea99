//! Long core calls that Ctrl-C stops: the work runs on its own thread while the calling thread, with the GIL
//! released between checks, asks Python every 50 ms whether a signal arrived. On `KeyboardInterrupt` (or any
//! signal handler's exception) it sets the work's cancel flag, waits for the work to stop (the core checks the
//! flag before every simulation and every few hundred timesteps of one, `tmo_core::sim::CANCEL_EVERY`) and
//! raises the exception.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::thread;
use std::time::Duration;

use pyo3::prelude::*;

/// How often the calling thread checks for signals.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work(cancel)` on a new thread until it returns or a Python signal handler raises.
pub fn run_interruptible<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(&AtomicBool) -> T + Send + 'static,
{
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let (tx, rx) = mpsc::channel();
    let rx = Mutex::new(rx); // shared with the GIL-free waits below (a Receiver alone is not Sync)
    let handle = thread::Builder::new()
        .name("tmo-batch".into())
        .spawn(move || {
            // the receiver may be gone after an interrupt; the result is dropped then
            let _ = tx.send(work(&flag));
        })
        .map_err(|e| {
            pyo3::exceptions::PyRuntimeError::new_err(format!("cannot start a thread: {e}"))
        })?;
    loop {
        let got = py.detach(|| {
            rx.lock()
                .unwrap_or_else(|e| e.into_inner())
                .recv_timeout(POLL)
        });
        match got {
            Ok(value) => {
                let _ = handle.join();
                return Ok(value);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(signal) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    py.detach(|| handle.join()).ok();
                    return Err(signal);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                // the work panicked: re-raise its panic here, where pyo3 turns it into a PanicException
                match py.detach(|| handle.join()) {
                    Err(payload) => std::panic::resume_unwind(payload),
                    Ok(()) => {
                        return Err(pyo3::exceptions::PyRuntimeError::new_err(
                            "the batch thread ended without a result",
                        ))
                    }
                }
            }
        }
    }
}
