//! `map_io::parse_json` on arbitrary bytes: never a panic; an accepted floor round-trips through `to_json`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tmo_core::map_io::{parse_json, to_json};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(f) = parse_json(text, "fuzz") {
        let again = parse_json(&to_json(&f), "fuzz").expect("to_json output parses");
        assert_eq!(again.grid(), f.grid());
    }
});
