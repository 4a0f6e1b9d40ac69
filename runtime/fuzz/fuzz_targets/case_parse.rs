//! Arbitrary UTF-8 into case parsing and validation: `Case::from_toml_str` then
//! `validate()`, and the located variant `Case::from_toml_str_checked` (which also maps
//! every issue's field path back to a line through the TOML span API). None may panic,
//! and every error must render.
#![no_main]

use dfl_runtime::case::Case;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Case::from_toml_str(text) {
        Ok(case) => {
            if let Err(e) = case.validate() {
                let _ = e.to_string();
            }
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
    if let Err(e) = Case::from_toml_str_checked(text) {
        let _ = e.to_string();
    }
});
