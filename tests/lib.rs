//! Test-only crate; see `tests/`. Helpers to read the committed IR (`generated/ir/`).

use std::path::{Path, PathBuf};

/// `generated/ir` of this workspace.
pub fn ir_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated/ir")
}

pub use dfl_ir_schema::{Check, Function, Group, JacobianSpec, Port};

/// All `generated/ir/<group>.json` files (not the report), sorted by group.
pub fn groups() -> Vec<Group> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(ir_dir())
        .expect("generated/ir exists (run cargo xtask gen)")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json") && !p.ends_with("report.json"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        })
        .collect()
}

/// `generated/ir/report.json`.
pub fn report() -> serde_json::Value {
    let text =
        std::fs::read_to_string(ir_dir().join("report.json")).expect("generated/ir/report.json");
    serde_json::from_str(&text).unwrap()
}

/// Evaluates a kernel on owned input vectors, returning fresh output vectors
/// (pre-filled with NaN so an unwritten entry shows up).
pub fn eval(k: &dfl_generated::registry::Kernel, inputs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let ins: Vec<&[f64]> = inputs.iter().map(Vec::as_slice).collect();
    let mut outs: Vec<Vec<f64>> = k.outputs.iter().map(|p| vec![f64::NAN; p.len()]).collect();
    let mut refs: Vec<&mut [f64]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
    (k.eval)(&ins, &mut refs);
    outs
}
