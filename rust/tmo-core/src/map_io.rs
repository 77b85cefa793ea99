//! Reading and writing floors: the study's JSON format and MovingAI `.map` files.
//!
//! JSON: an object with `layout` (list of row strings) and optionally `name`, `n_row`, `n_col` (checked against the
//! layout when present); other keys are ignored. MovingAI: `type`, `height H`, `width W`, `map`, then H rows.
//!
//! # Letters of a `.map` file
//!
//! A `.map` row may use tmo's own letters or those of the League of Robot Runners' Start-Kit and PlanViz (the
//! Start-Kit's map format), in any mix:
//!
//! | letter | tmo | Start-Kit / PlanViz | read as |
//! |---|---|---|---|
//! | `.` | floor | free space | floor |
//! | `e` / `E` | endpoint | emitter (a delivery goal), traversable | endpoint |
//! | `w` / `S` | workstation | service point (a pick-up goal), traversable | workstation |
//! | `@` | chute | hard obstacle | chute |
//! | `T` | obstacle | obstacle ("trees") | obstacle |
//! | `G` | - | free ground (MovingAI) | floor |
//! | `O` | - | out of bounds (MovingAI) | obstacle |
//!
//! [`to_movingai_letters`] writes either alphabet ([`MapLetters`]); with [`MapLetters::Lorr`] a floor is written as
//! PlanViz reads it (`w` as `S`, `e` as `E`) and reads back unchanged.
//!
//! This is *tmo's reading* of a `.map` file, the default: `@` marks the chutes. A map drawn in the Start-Kit's own
//! convention, where `@` is a plain obstacle and no letter marks a chute, is read with the *LoRR reading*
//! ([`crate::lorr`]), which names its chutes explicitly; a caller chooses the reading, it is never guessed.

use std::path::Path;

use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::floor::Floor;
use crate::grid::CellKind;

fn format_err(source_name: &str, message: impl Into<String>) -> Error {
    Error::FloorFormat {
        source_name: source_name.to_string(),
        message: message.into(),
    }
}

/// Parses a floor from the study's JSON text. `source_name` names the input in errors and is the default name.
pub fn parse_json(text: &str, source_name: &str) -> Result<Floor> {
    let v: Value = serde_json::from_str(text)
        .map_err(|e| format_err(source_name, format!("invalid JSON: {e}")))?;
    let obj = v
        .as_object()
        .ok_or_else(|| format_err(source_name, "expected a JSON object with a \"layout\" list"))?;
    let layout = obj
        .get("layout")
        .and_then(Value::as_array)
        .ok_or_else(|| format_err(source_name, "missing \"layout\": a list of row strings"))?;
    let rows: Vec<&str> = layout
        .iter()
        .enumerate()
        .map(|(i, r)| {
            r.as_str()
                .ok_or_else(|| format_err(source_name, format!("layout row {i} is not a string")))
        })
        .collect::<Result<_>>()?;
    for (key, actual) in [
        ("n_row", rows.len()),
        ("n_col", rows.first().map_or(0, |r| r.chars().count())),
    ] {
        if let Some(n) = obj.get(key) {
            let n = n
                .as_u64()
                .ok_or_else(|| format_err(source_name, format!("\"{key}\" is not an integer")))?;
            if n as usize != actual {
                return Err(format_err(
                    source_name,
                    format!("\"{key}\" is {n} but the layout has {actual}"),
                ));
            }
        }
    }
    let name = obj
        .get("name")
        .and_then(Value::as_str)
        .unwrap_or(source_name);
    Floor::from_rows(name, &rows)
}

/// The alphabet of a written `.map` file (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapLetters {
    /// tmo's own letters: `.`, `e`, `w`, `@`, `T`.
    #[default]
    Tmo,
    /// The Start-Kit's and PlanViz's letters: `.`, `E` (endpoints), `S` (workstations), `@`, `T`.
    Lorr,
}

/// The tmo letter of a `.map` letter in either alphabet, or `None` for a letter that neither knows.
pub fn movingai_letter(ch: char) -> Option<char> {
    Some(match ch {
        '.' | 'G' => '.',
        'e' | 'E' => 'e',
        'w' | 'S' => 'w',
        '@' => '@',
        'T' | 'O' => 'T',
        _ => return None,
    })
}

/// Translates one `.map` row to tmo's letters; an unknown letter is [`Error::UnknownCell`] (its place named).
fn movingai_row(i: usize, row: &str) -> Result<String> {
    row.chars()
        .enumerate()
        .map(|(j, ch)| movingai_letter(ch).ok_or(Error::UnknownCell { ch, row: i, col: j }))
        .collect()
}

/// Parses a MovingAI `.map` text written with tmo's letters or the Start-Kit's (module documentation).
pub fn parse_movingai(text: &str, source_name: &str) -> Result<Floor> {
    let rows = movingai_rows(text, source_name)?;
    let rows: Vec<String> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| movingai_row(i, r))
        .collect::<Result<_>>()?;
    Floor::from_rows(movingai_name(source_name), &rows)
}

/// The grid rows of a MovingAI `.map` text, as written: its header (`type`, `height H`, `width W`, `map`) read and
/// checked against the rows that follow (blank lines skipped). Either reading ([`crate::lorr`]) starts here.
pub(crate) fn movingai_rows<'a>(text: &'a str, source_name: &str) -> Result<Vec<&'a str>> {
    let mut lines = text.lines();
    let (mut height, mut width) = (None, None);
    for line in lines.by_ref() {
        let mut parts = line.split_whitespace();
        match (parts.next(), parts.next()) {
            (Some("map"), None) => break,
            (Some("height"), Some(h)) => height = h.parse::<usize>().ok(),
            (Some("width"), Some(w)) => width = w.parse::<usize>().ok(),
            (Some("type"), _) | (None, _) => {}
            _ => {
                return Err(format_err(
                    source_name,
                    format!("unexpected header line {line:?}"),
                ))
            }
        }
    }
    let (Some(h), Some(w)) = (height, width) else {
        return Err(format_err(
            source_name,
            "header needs \"height H\" and \"width W\" before \"map\"",
        ));
    };
    let rows: Vec<&str> = lines.filter(|l| !l.trim().is_empty()).collect();
    if rows.len() != h {
        return Err(format_err(
            source_name,
            format!("header says height {h} but {} rows follow", rows.len()),
        ));
    }
    if let Some(r) = rows.first() {
        if r.chars().count() != w {
            return Err(format_err(
                source_name,
                format!(
                    "header says width {w} but row 0 has {} cells",
                    r.chars().count()
                ),
            ));
        }
    }
    Ok(rows)
}

/// The name of a floor read from the `.map` file `source_name`: the file's stem.
pub(crate) fn movingai_name(source_name: &str) -> &str {
    Path::new(source_name)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(source_name)
}

/// Reads a floor file: `.map` as MovingAI, anything else as the study's JSON.
pub fn read_floor(path: impl AsRef<Path>) -> Result<Floor> {
    let path = path.as_ref();
    let (shown, text) = read_floor_text(path)?;
    let text = text.as_str();
    if path.extension().is_some_and(|e| e == "map") {
        parse_movingai(text, &shown)
    } else {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or(&shown);
        parse_json(text, stem).map_err(|e| match e {
            Error::FloorFormat { message, .. } => format_err(&shown, message),
            other => other,
        })
    }
}

/// The text of a floor file and the path as errors show it: read whole, a UTF-8 byte-order mark (some editors
/// write one) skipped, text that is not UTF-8 named as such. Either reading ([`crate::lorr`]) opens files here.
pub(crate) fn read_floor_text(path: &Path) -> Result<(String, String)> {
    let shown = path.display().to_string();
    let bytes = crate::files::read_regular(path).map_err(|source| Error::Io {
        path: shown.clone(),
        source,
    })?;
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(&bytes);
    let text = std::str::from_utf8(bytes)
        .map_err(|e| format_err(&shown, format!("the file is not UTF-8 text ({e})")))?
        .to_string();
    Ok((shown, text))
}

/// The floor in the study's JSON format (pretty-printed, one row string per line).
pub fn to_json(floor: &Floor) -> String {
    let n_endpoint = floor
        .grid()
        .cells()
        .iter()
        .filter(|&&c| c == CellKind::Endpoint)
        .count();
    let v = json!({
        "name": floor.name(),
        "n_row": floor.rows(),
        "n_col": floor.cols(),
        "n_endpoint": n_endpoint,
        "layout": floor.grid().to_rows(),
    });
    let mut s = serde_json::to_string_pretty(&v).expect("a JSON value always serialises");
    s.push('\n');
    s
}

/// The floor as a MovingAI `.map` text with tmo's characters.
pub fn to_movingai(floor: &Floor) -> String {
    to_movingai_letters(floor, MapLetters::Tmo)
}

/// The floor as a MovingAI `.map` text in the given alphabet; [`parse_movingai`] reads either back unchanged.
pub fn to_movingai_letters(floor: &Floor, letters: MapLetters) -> String {
    let mut s = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        floor.rows(),
        floor.cols()
    );
    for row in floor.grid().to_rows() {
        match letters {
            MapLetters::Tmo => s.push_str(&row),
            MapLetters::Lorr => s.extend(row.chars().map(|c| match c {
                'w' => 'S',
                'e' => 'E',
                other => other,
            })),
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generator::small_spec;

    #[test]
    fn json_and_movingai_roundtrip() {
        let f = small_spec().floor().unwrap();
        let g = parse_json(&to_json(&f), "x").unwrap();
        assert_eq!(g.grid(), f.grid());
        assert_eq!(g.name(), f.name());
        let h = parse_movingai(&to_movingai(&f), "dir/small.map").unwrap();
        assert_eq!(h.grid(), f.grid());
        assert_eq!(h.name(), "small");
    }

    #[test]
    fn lorr_letters_roundtrip_and_read() {
        let f = small_spec().floor().unwrap();
        let text = to_movingai_letters(&f, MapLetters::Lorr);
        let grid = text.split_once("map\n").unwrap().1;
        assert!(
            !grid.contains('w') && !grid.contains('e') && grid.contains('S') && grid.contains('E')
        );
        let g = parse_movingai(&text, "small.map").unwrap();
        assert_eq!(g.grid(), f.grid());
        // a hand-written map in the Start-Kit's letters, with MovingAI's G and O
        let hand = "type octile\nheight 3\nwidth 5\nmap\nS.GGO\nE@E..\n.E..S\n";
        let h = parse_movingai(hand, "hand.map").unwrap();
        assert_eq!(h.grid().to_rows(), vec!["w...T", "e@e..", ".e..w"]);
        let e = parse_movingai("type octile\nheight 1\nwidth 3\nmap\nSxE\n", "m.map").unwrap_err();
        assert!(
            matches!(
                e,
                Error::UnknownCell {
                    ch: 'x',
                    row: 0,
                    col: 1
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn format_errors() {
        assert!(matches!(
            parse_json("[1]", "x"),
            Err(Error::FloorFormat { .. })
        ));
        assert!(matches!(
            parse_json("{\"layout\": [1]}", "x"),
            Err(Error::FloorFormat { .. })
        ));
        let e = parse_json("{\"n_row\": 3, \"layout\": [\"w.e@\"]}", "x").unwrap_err();
        assert!(e.to_string().contains("n_row"), "{e}");
        assert!(matches!(
            parse_json("{\"layout\": [\"w.e@\", \"..\"]}", "x"),
            Err(Error::RaggedRow { .. })
        ));
        assert!(parse_movingai("type octile\nheight 2\nwidth 4\nmap\nw.e@\n", "m").is_err());
    }
}
