//! `cargo xtask gen`: modelgen IR -> `generated/` (Rust kernels, registry, canonical IR,
//! derivation reports). See `docs/ir.md` for the contract.
//!
//! The generator builds the whole tree in memory, then compares it with the disk: only
//! changed files are written (atomically), extra files are removed, unchanged files keep
//! their mtime. `--check` writes nothing and fails on any difference.

pub mod bench_andes;
pub mod bench_compare;
pub mod bench_report;
pub mod compare_report;
pub mod emit_component;
pub mod emit_descriptor;
pub mod emit_md;
pub mod emit_rust;
pub mod ir;
pub mod python;
pub mod soak;
pub mod tree;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, bail};

pub use ir::IrSet;
pub use tree::{Diff, Tree};

/// The workspace root (parent of `xtask/`).
pub fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// `generated/Cargo.toml` after the header lines.
const GENERATED_CARGO_TOML: &str = r#"[package]
name = "dfl-generated"
description = "Kernels generated from the modelgen IR (CasADi straight-line code)"
edition.workspace = true
version.workspace = true
license.workspace = true
publish = false

[lib]
path = "src/lib.rs"

[dependencies]
dfl-model-api.workspace = true
"#;

/// The complete `generated/` tree for an IR set.
pub fn generate(ir: &IrSet) -> Result<Tree> {
    let mut t = Tree::new();
    let hash = &ir.hash;
    t.insert(
        "Cargo.toml".into(),
        format!(
            "# {}\n# ir-sha256: {hash}\n{GENERATED_CARGO_TOML}",
            ir::GENERATED
        )
        .into_bytes(),
    );
    for (name, text) in ir.canonical_files() {
        t.insert(format!("ir/{name}"), text.into_bytes());
    }
    for g in &ir.groups {
        t.insert(
            format!("src/{}.rs", g.group.group),
            emit_rust::emit_group(&g.group, hash)?.into_bytes(),
        );
    }
    t.insert("src/lib.rs".into(), emit_rust::emit_lib(ir)?.into_bytes());
    t.insert(
        "src/registry.rs".into(),
        emit_rust::emit_registry(ir)?.into_bytes(),
    );
    for (name, text) in emit_md::emit_derivations(&ir.report, hash)? {
        t.insert(format!("derivations/{name}"), text.into_bytes());
    }
    Ok(t)
}

/// Where the IR comes from.
#[derive(Debug, Clone)]
pub enum Source {
    /// Run modelgen with this interpreter.
    Python(PathBuf),
    /// Run modelgen with `modelgen/.venv`, creating/updating it first if needed.
    Venv,
    /// An existing IR directory (e.g. the committed `generated/ir`).
    FromIr(PathBuf),
}

#[derive(Debug, Clone)]
pub struct Options {
    pub root: PathBuf,
    pub source: Source,
    pub check: bool,
    /// Print progress and the summary.
    pub verbose: bool,
}

#[derive(Debug, Clone)]
pub struct Summary {
    pub diff: Diff,
    pub hash: String,
    pub elapsed: std::time::Duration,
}

/// Loads the IR according to `source`.
pub fn load_ir(root: &Path, source: &Source, verbose: bool) -> Result<IrSet> {
    match source {
        Source::FromIr(dir) => IrSet::read_dir(dir),
        Source::Python(py) => python::run_modelgen(root, py),
        Source::Venv => {
            let py = python::ensure_venv(root)?;
            if verbose {
                println!("running modelgen (modelgen/.venv/bin/python -m dfl_modelgen) ...");
            }
            python::run_modelgen(root, &py)
        }
    }
}

/// `cargo xtask gen [--check]`.
pub fn run(opts: &Options) -> Result<Summary> {
    let start = Instant::now();
    let ir = load_ir(&opts.root, &opts.source, opts.verbose)?;
    let tree = generate(&ir)?;
    let out = opts.root.join("generated");
    let diff = tree::diff(&tree, &out)?;
    if opts.check {
        if !diff.is_clean() {
            let mut msg = String::from("generated/ is out of date:\n");
            for f in &diff.stale {
                msg.push_str(&format!("  stale:   generated/{f}\n"));
            }
            for f in &diff.missing {
                msg.push_str(&format!("  missing: generated/{f}\n"));
            }
            for f in &diff.extra {
                msg.push_str(&format!("  extra:   generated/{f}\n"));
            }
            msg.push_str("run `cargo xtask gen` and commit the result");
            bail!(msg);
        }
    } else {
        tree::apply(&tree, &out, &diff)?;
    }
    let summary = Summary {
        diff,
        hash: ir.hash.clone(),
        elapsed: start.elapsed(),
    };
    if opts.verbose {
        let d = &summary.diff;
        let secs = summary.elapsed.as_secs_f64();
        if opts.check {
            println!(
                "generated/ is up to date ({} files, ir-sha256 {}) in {secs:.2} s",
                d.unchanged.len(),
                &ir.hash[..12]
            );
        } else {
            println!(
                "generated/: {} written, {} unchanged, {} removed (ir-sha256 {}) in {secs:.2} s",
                d.stale.len() + d.missing.len(),
                d.unchanged.len(),
                d.extra.len(),
                &ir.hash[..12]
            );
        }
    }
    Ok(summary)
}
