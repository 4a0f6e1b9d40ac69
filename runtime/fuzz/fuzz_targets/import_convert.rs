//! Arbitrary text through the whole import, as `dfl case import` runs it: the MATPOWER or
//! PSS/E RAW parser (MATPOWER when the text mentions `mpc`, so the shipped files seed
//! both; the length picks the options: stated default dynamics, reactive limits), the
//! conversion to a case (out-of-service elements, mBase
//! 0, series capacitors, parallel circuits, several machines on a bus, taps and phase
//! shifts), the written case read back and validated, and the network's load flow of a
//! small result. None may panic, and every error must render.
#![no_main]

use dfl_runtime::case::Case;
use dfl_runtime::import::{DefaultDynamics, ImportOptions, convert};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let head = data.len();
    let parsed = if text.contains("mpc") {
        dfl_import::parse_matpower(&text, "fuzz.m")
    } else {
        dfl_import::parse_raw(&text, "fuzz.raw")
    };
    let net = match parsed {
        Ok(n) => n,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let opts = ImportOptions {
        default_dynamics: (head & 2 != 0).then_some(DefaultDynamics::Classical),
        no_q_limits: head & 4 != 0,
        ..ImportOptions::default()
    };
    let imp = match convert(&net, None, &opts) {
        Ok(i) => i,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    for w in &imp.warnings {
        let _ = w.to_string();
    }
    let Ok(text) = imp.to_toml() else {
        return;
    };
    match Case::from_toml_str_checked(&text) {
        Ok(case) if case.buses.len() <= 60 => {
            if let Some(op) = case.operating_points.first() {
                let opts = dfl_runtime::loadflow::Options {
                    max_iterations: 10,
                    ..Default::default()
                };
                if let Err(e) =
                    dfl_runtime::loadflow::report::network_load_flow(&case, &op.name, &opts)
                {
                    let _ = e.to_string();
                }
            }
        }
        Ok(_) => {}
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
