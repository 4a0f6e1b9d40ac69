//! Arbitrary text into the MATPOWER parser: never a panic; every error is located in the
//! input (a line from 1 to one past the last) and renders.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = dfl_import::parse_matpower(&text, "fuzz.m") {
        let at = e.location().expect("content errors are located");
        assert!(at.line >= 1 && at.line <= text.lines().count() + 1, "{e}");
        let _ = e.to_string();
    }
});
