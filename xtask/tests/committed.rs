//! The committed `generated/` tree against the generator.

use xtask::{Options, Source, project_root, python, run};

/// Emitting from the committed `generated/ir` reproduces the committed `generated/` byte
/// for byte (no Python needed). Fails if someone edited generated files by hand or
/// changed the emitter without running `cargo xtask gen`.
#[test]
fn committed_ir_reproduces_generated_tree() {
    let root = project_root();
    let opts = Options {
        root: root.clone(),
        source: Source::FromIr(root.join("generated/ir")),
        check: true,
        verbose: false,
    };
    if let Err(e) = run(&opts) {
        panic!("{e:#}\n(emitting from generated/ir; run `cargo xtask gen` and commit the result)");
    }
}

/// `cargo xtask gen --check` against the real tree, running modelgen. Uses
/// `modelgen/.venv/bin/python` or a `python3` with the pinned casadi; never creates a venv.
#[test]
fn modelgen_output_matches_generated_tree() {
    let root = project_root();
    let Some(py) = python::find_existing_python(&root) else {
        let pin = python::pinned_casadi(&root).unwrap_or_else(|_| "?".into());
        println!(
            "skipped: no Python with casadi=={pin} (run cargo xtask gen once to create modelgen/.venv)"
        );
        eprintln!(
            "skipped: no Python with casadi=={pin} (run cargo xtask gen once to create modelgen/.venv)"
        );
        return;
    };
    let opts = Options {
        root,
        source: Source::Python(py),
        check: true,
        verbose: false,
    };
    if let Err(e) = run(&opts) {
        panic!("{e:#}");
    }
}
