//! `map_io::parse_movingai` on arbitrary bytes: never a panic; an accepted floor round-trips through
//! `to_movingai`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tmo_core::map_io::{parse_movingai, to_movingai};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(f) = parse_movingai(text, "fuzz.map") {
        let again =
            parse_movingai(&to_movingai(&f), "fuzz.map").expect("to_movingai output parses");
        assert_eq!(again.grid(), f.grid());
    }
});
