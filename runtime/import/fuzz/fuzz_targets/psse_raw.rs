//! Arbitrary text into the PSS/E RAW parser: never a panic; every error is located in the
//! input (a line from 1 to one past the last) and renders.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = dfl_import::parse_raw(&text, "fuzz.raw") {
        let at = e.location().expect("content errors are located");
        assert!(at.line >= 1 && at.line <= text.lines().count() + 1, "{e}");
        let _ = e.to_string();
    }
});
