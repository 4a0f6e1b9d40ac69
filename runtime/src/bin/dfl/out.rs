//! What the commands print besides their results (JSON lines, notes on stderr, numbers)
//! and the exit codes they return.

use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::error::{Error, ErrorKind};

/// Print one JSON object on stdout (`Value`'s `Display` is compact JSON).
pub fn print_json(v: &serde_json::Value) {
    println!("{v}");
}

/// Say on stderr when `--plant` overrides the case's machine models.
pub fn note_override(case: &Case, plant: Option<ModelKind>) {
    if let Some(note) = override_note(case, plant) {
        eprintln!("{note}");
    }
}

/// The note to print when `--plant` overrides the case's machine models, `None` when it
/// changes nothing.
pub fn override_note(case: &Case, plant: Option<ModelKind>) -> Option<String> {
    let changed = dfl_runtime::scenario::overridden_models(case, plant);
    let model = plant?;
    (!changed.is_empty()).then(|| {
        format!(
            "note: --plant {} overrides the case's machine models ({})",
            model.name(),
            changed.join(", ")
        )
    })
}

pub fn fmt_vec(v: &[f64], prec: usize) -> String {
    v.iter()
        .map(|x| format!("{x:.prec$}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Exit codes, documented in `--help`.
pub const EXIT_CHECK_FAILED: i32 = 1;

pub const EXIT_BAD_INPUT: i32 = 2;

pub const EXIT_NUMERICAL: i32 = 3;

pub const EXIT_IO: i32 = 4;

/// The exit code of a failed command: from the kind of the error.
pub fn exit_code(e: &Error) -> i32 {
    match e.kind() {
        ErrorKind::BadInput => EXIT_BAD_INPUT,
        ErrorKind::Numerical => EXIT_NUMERICAL,
        ErrorKind::Io => EXIT_IO,
    }
}
