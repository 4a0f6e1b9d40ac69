//! Arbitrary text into the DYR parser, and the records bound to the WSCC 9-bus network:
//! never a panic; every error is located and renders.
#![no_main]

use std::sync::LazyLock;

use dfl_import::Network;
use libfuzzer_sys::fuzz_target;

static WSCC9: LazyLock<Network> = LazyLock::new(|| {
    dfl_import::parse_raw(
        include_str!("../../../cases/wscc9/wscc9_gencls.raw"),
        "wscc9_gencls.raw",
    )
    .expect("the shipped file parses")
});

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match dfl_import::parse_dyr(&text, "fuzz.dyr") {
        Ok(dyr) => {
            for w in &dyr.warnings {
                let _ = w.to_string();
            }
            if let Err(e) = dfl_import::match_machines(&WSCC9, &dyr) {
                assert!(e.location().is_some(), "{e}");
                let _ = e.to_string();
            }
        }
        Err(e) => {
            let at = e.location().expect("content errors are located");
            assert!(at.line >= 1 && at.line <= text.lines().count() + 1, "{e}");
            let _ = e.to_string();
        }
    }
});
