//! Emitter tests on the small fixture IR in `tests/fixtures/ir`.

use std::path::{Path, PathBuf};

use serde_json::Value;
use xtask::ir::GENERATED;
use xtask::python::TempDir;
use xtask::{IrSet, Options, Source, generate, tree};

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ir")
}

fn fixture() -> IrSet {
    IrSet::read_dir(&fixture_dir()).expect("fixture IR loads")
}

fn fixture_values() -> (Value, Value) {
    let read = |n: &str| {
        serde_json::from_str(&std::fs::read_to_string(fixture_dir().join(n)).unwrap()).unwrap()
    };
    (read("demo.json"), read("report.json"))
}

fn text(t: &xtask::Tree, k: &str) -> String {
    String::from_utf8(
        t.get(k)
            .unwrap_or_else(|| panic!("{k} not generated"))
            .clone(),
    )
    .unwrap()
}

#[test]
fn layout_and_headers() {
    let ir = fixture();
    let t = generate(&ir).unwrap();
    let names: Vec<&str> = t.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "Cargo.toml",
            "derivations/README.md",
            "derivations/demo.md",
            "derivations/errata.md",
            "ir/demo.json",
            "ir/report.json",
            "src/demo.rs",
            "src/lib.rs",
            "src/registry.rs",
        ]
    );
    let hash_line = format!("ir-sha256: {}", ir.hash);
    for (name, content) in &t {
        let s = String::from_utf8(content.clone()).unwrap();
        let head: String = s.lines().take(3).collect::<Vec<_>>().join("\n");
        assert!(head.contains(GENERATED), "{name}: no @generated header");
        assert!(head.contains(&hash_line), "{name}: no ir-sha256 header");
        assert!(
            s.ends_with('\n') && !s.ends_with("\n\n"),
            "{name}: must end with exactly one newline"
        );
    }
    assert_eq!(ir.hash.len(), 64);
}

#[test]
fn emitted_rust_parses_and_has_the_contract_signature() {
    let t = generate(&fixture()).unwrap();
    for f in ["src/demo.rs", "src/lib.rs", "src/registry.rs"] {
        syn::parse_file(&text(&t, f)).unwrap_or_else(|e| panic!("{f} does not parse: {e}"));
    }
    let demo = text(&t, "src/demo.rs");
    assert!(
        demo.contains("pub fn f(x: &[f64; 2], p: &[f64; 1], y: &mut [f64; 2])"),
        "{demo}"
    );
    assert!(demo.contains("pub fn f_jacobian(\n    x: &[f64; 2],\n    p: &[f64; 1],\n    d_y_d_x: &mut [f64; 4],\n    d_y_d_p: &mut [f64; 2],\n)"), "{demo}");
    assert!(demo.contains("/// Seed equations: (4.1), (4.2)."), "{demo}");
    assert!(demo.contains("pub mod f_x {"), "{demo}");
    assert!(
        demo.contains("pub const A: usize = 0;") && demo.contains("pub const B: usize = 1;"),
        "{demo}"
    );
    assert!(demo.contains("pub const LEN: usize = 4;"), "{demo}");
    assert!(demo.contains("let w2 = w0.sin();"), "{demo}");
    assert!(demo.contains("let w3 = w2 * w1;"), "{demo}");
    let lib = text(&t, "src/lib.rs");
    assert!(
        lib.contains("pub mod demo;") && lib.contains("pub mod registry;"),
        "{lib}"
    );
    let reg = text(&t, "src/registry.rs");
    assert!(reg.contains("pub static KERNELS: &[Kernel]"), "{reg}");
    assert!(
        reg.contains("Port::jacobian_of(\"d_y_d_x\", 2, 2, \"y\", \"x\")"),
        "{reg}"
    );
}

#[test]
fn deterministic() {
    let a = generate(&fixture()).unwrap();
    let b = generate(&fixture()).unwrap();
    assert_eq!(a, b);
    // Key order of the input does not leak beyond what modelgen wrote; re-reading the
    // canonical output reproduces it exactly (idempotent canonical form).
    let tmp = TempDir::new("xtask-test-canon").unwrap();
    for (k, v) in &a {
        if let Some(name) = k.strip_prefix("ir/") {
            std::fs::write(tmp.0.join(name), v).unwrap();
        }
    }
    let again = generate(&IrSet::read_dir(&tmp.0).unwrap()).unwrap();
    assert_eq!(a, again);
}

#[test]
fn rejects_unknown_op_naming_it() {
    let (mut g, r) = fixture_values();
    g["functions"][0]["algorithm"][2]["op"] = Value::from("frobnicate");
    let ir = IrSet::from_values(vec![("demo.json".into(), g)], r).unwrap();
    let err = format!("{:#}", generate(&ir).unwrap_err());
    assert!(err.contains("frobnicate"), "{err}");
    assert!(
        err.contains("demo") && err.contains("function `f`"),
        "{err}"
    );
}

#[test]
fn rejects_bad_ir() {
    let (g, r) = fixture_values();
    // Read before write.
    let mut bad = g.clone();
    bad["functions"][0]["algorithm"][2]["args"] = serde_json::json!([3]);
    let ir = IrSet::from_values(vec![("demo.json".into(), bad)], r.clone()).unwrap();
    let err = format!("{:#}", generate(&ir).unwrap_err());
    assert!(err.contains("read before it is written"), "{err}");
    // Wrong arity.
    let mut bad = g.clone();
    bad["functions"][0]["algorithm"][3]["args"] = serde_json::json!([2]);
    let ir = IrSet::from_values(vec![("demo.json".into(), bad)], r.clone()).unwrap();
    assert!(format!("{:#}", generate(&ir).unwrap_err()).contains("expected 2 args"));
    // Jacobian shape mismatch is caught when loading.
    let mut bad = g.clone();
    bad["functions"][1]["outputs"][0]["cols"] = Value::from(3);
    let err = format!(
        "{:#}",
        IrSet::from_values(vec![("demo.json".into(), bad)], r.clone()).unwrap_err()
    );
    assert!(err.contains("d_y_d_x"), "{err}");
    // Keyword as a port name.
    let mut bad = g.clone();
    bad["functions"][2]["outputs"][0]["name"] = Value::from("type");
    assert!(IrSet::from_values(vec![("demo.json".into(), bad)], r.clone()).is_err());
    // Non-finite numbers are not JSON; a non-finite literal is refused by the emitter.
    assert!(xtask::emit_rust::float_literal(f64::NAN).is_err());
    assert!(xtask::emit_rust::float_literal(f64::INFINITY).is_err());
}

/// Every `let wN = <literal>;` of the `consts` function parses back to the IR value, bit for bit.
#[test]
fn constants_round_trip() {
    let ir = fixture();
    let want: Vec<f64> = ir.groups[0].group.functions[2]
        .algorithm
        .iter()
        .filter_map(|i| i.value)
        .collect();
    assert_eq!(want.len(), 8);
    let file = syn::parse_file(&text(&generate(&ir).unwrap(), "src/demo.rs")).unwrap();
    let body = file
        .items
        .iter()
        .find_map(|i| match i {
            syn::Item::Fn(f) if f.sig.ident == "consts" => Some(f.block.clone()),
            _ => None,
        })
        .unwrap();
    let mut got = Vec::new();
    for s in &body.stmts {
        let syn::Stmt::Local(l) = s else { continue };
        let e = &*l.init.as_ref().unwrap().expr;
        let (neg, lit) = match e {
            syn::Expr::Lit(l) => (false, l),
            syn::Expr::Unary(syn::ExprUnary {
                op: syn::UnOp::Neg(_),
                expr,
                ..
            }) => match &**expr {
                syn::Expr::Lit(l) => (true, l),
                other => panic!("unexpected {}", quote::quote!(#other)),
            },
            other => panic!("unexpected {}", quote::quote!(#other)),
        };
        let syn::Lit::Float(f) = &lit.lit else {
            panic!("not a float literal")
        };
        assert_eq!(f.suffix(), "f64");
        let v: f64 = f.base10_parse().unwrap();
        got.push(if neg { -v } else { v });
    }
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(g.to_bits(), w.to_bits(), "{g:?} != {w:?}");
    }
}

#[test]
fn derivations_markdown() {
    let t = generate(&fixture()).unwrap();
    let demo = text(&t, "derivations/demo.md");
    assert!(
        demo.starts_with(&format!("<!-- {GENERATED} -->\n<!-- ir-sha256: ")),
        "{demo}"
    );
    assert!(demo.contains("# Demo model"), "{demo}");
    assert!(
        demo.contains("$$\ny_1 = p \\sin a \\qquad (4.1)\n$$"),
        "{demo}"
    );
    let errata = text(&t, "derivations/errata.md");
    assert!(
        errata.contains(
            "| equation | printed | derived | agrees as printed | agrees under the consistent reading | note |"
        ),
        "{errata}"
    );
    assert!(
        errata.contains(
            "| (4.7) | $I_d = \\|x\\|$ | $I_d = -x$ | **no** (1000 points, max abs diff 0.5) \
             | yes with erratum 2 (1000 points, max abs diff 0.0) \
             | Erratum 2. Sign flipped. **Contradicts the stated expectation.** |"
        ),
        "{errata}"
    );
    let readme = text(&t, "derivations/README.md");
    assert!(
        readme.contains("[Demo model](demo.md)") && readme.contains("(errata.md)"),
        "{readme}"
    );
}

#[test]
fn compare_detects_stale_missing_extra_and_preserves_unchanged() {
    let t = generate(&fixture()).unwrap();
    let tmp = TempDir::new("xtask-test-tree").unwrap();
    let root = tmp.0.join("generated");
    let d = tree::diff(&t, &root).unwrap();
    assert_eq!(d.missing.len(), t.len());
    tree::apply(&t, &root, &d).unwrap();
    let d = tree::diff(&t, &root).unwrap();
    assert!(d.is_clean(), "{d:?}");
    assert_eq!(d.unchanged.len(), t.len());

    let lib_mtime = std::fs::metadata(root.join("src/lib.rs"))
        .unwrap()
        .modified()
        .unwrap();
    std::fs::write(root.join("src/demo.rs"), "// edited\n").unwrap();
    std::fs::remove_file(root.join("derivations/errata.md")).unwrap();
    std::fs::create_dir_all(root.join("old")).unwrap();
    std::fs::write(root.join("old/gone.rs"), "").unwrap();
    let d = tree::diff(&t, &root).unwrap();
    assert_eq!(d.stale, ["src/demo.rs"]);
    assert_eq!(d.missing, ["derivations/errata.md"]);
    assert_eq!(d.extra, ["old/gone.rs"]);
    assert!(!d.is_clean());

    // --check reports every file and the command to run, and writes nothing.
    let opts = Options {
        root: tmp.0.clone(),
        source: Source::FromIr(fixture_dir()),
        check: true,
        verbose: false,
    };
    let err = format!("{:#}", xtask::run(&opts).unwrap_err());
    for f in [
        "generated/src/demo.rs",
        "generated/derivations/errata.md",
        "generated/old/gone.rs",
        "cargo xtask gen",
    ] {
        assert!(err.contains(f), "{err}");
    }
    assert!(root.join("old/gone.rs").exists());

    // gen fixes exactly those and leaves the rest untouched.
    let opts = Options {
        check: false,
        ..opts
    };
    let s = xtask::run(&opts).unwrap();
    assert_eq!(
        s.diff.stale.len() + s.diff.missing.len() + s.diff.extra.len(),
        3
    );
    assert!(!root.join("old").exists(), "empty directories are removed");
    assert_eq!(
        std::fs::metadata(root.join("src/lib.rs"))
            .unwrap()
            .modified()
            .unwrap(),
        lib_mtime
    );
    let opts = Options {
        check: true,
        ..opts
    };
    let s = xtask::run(&opts).unwrap();
    assert!(s.diff.is_clean());
    // No temp files left behind.
    let leftovers: Vec<_> = tree::list_files(&root)
        .unwrap()
        .into_iter()
        .filter(|f| f.contains("xtask-tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// Compiles the generated fixture crate with `rustc -D warnings` and runs every check
/// vector through the registry (the same path the workspace tests take for the real IR).
#[test]
fn fixture_compiles_without_warnings_and_matches_checks() {
    compile_and_check(&fixture(), 7);
}

/// Every op the emitter supports, with CasADi's own values (fixtures/make_ops_fixture.py).
#[test]
fn all_ops_match_casadi() {
    let ir =
        IrSet::read_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ops")).unwrap();
    let used: std::collections::BTreeSet<&str> = ir.groups[0].group.functions[0]
        .algorithm
        .iter()
        .map(|i| i.op.as_str())
        .collect();
    for op in xtask::emit_rust::SUPPORTED_OPS {
        if *op != "assign" {
            assert!(used.contains(op), "ops fixture does not exercise `{op}`");
        }
    }
    compile_and_check(&ir, 5);
}

fn compile_and_check(ir: &IrSet, n_cases: usize) {
    let t = generate(ir).unwrap();
    let tmp = TempDir::new(&format!("xtask-test-rustc-{}", ir.groups[0].group.group)).unwrap();
    for (k, v) in &t {
        let p = tmp.0.join(k);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, v).unwrap();
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let run = |args: &[&str]| {
        let out = std::process::Command::new(&rustc)
            .args(args)
            .current_dir(&tmp.0)
            .output()
            .expect("rustc runs");
        assert!(
            out.status.success(),
            "rustc {args:?} failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&[
        "--edition",
        "2024",
        "--crate-type",
        "rlib",
        "--crate-name",
        "dfl_generated",
        "-D",
        "warnings",
        "-o",
        "libdfl_generated.rlib",
        "src/lib.rs",
    ]);
    let mut cases = String::new();
    for g in &ir.groups {
        for f in &g.group.functions {
            for c in &f.checks {
                let v = |vs: &Vec<Vec<f64>>| {
                    let inner: Vec<String> = vs
                        .iter()
                        .map(|x| {
                            format!(
                                "&[{}]",
                                x.iter()
                                    .map(|y| format!("{y:?}_f64"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            )
                        })
                        .collect();
                    format!("&[{}]", inner.join(", "))
                };
                cases.push_str(&format!(
                    "    ({:?}, {:?}, {}, {}),\n",
                    g.group.group,
                    f.name,
                    v(&c.inputs),
                    v(&c.outputs)
                ));
            }
        }
    }
    let main = format!(
        r#"
#[allow(clippy::all)]
const CASES: &[(&str, &str, &[&[f64]], &[&[f64]])] = &[
{cases}];
fn main() {{
    for (g, n, ins, outs) in CASES {{
        let k = dfl_generated::registry::kernel(g, n).expect("kernel");
        let mut bufs: Vec<Vec<f64>> = outs.iter().map(|o| vec![f64::NAN; o.len()]).collect();
        let mut refs: Vec<&mut [f64]> = bufs.iter_mut().map(|b| b.as_mut_slice()).collect();
        (k.eval)(ins, &mut refs);
        for (got, want) in bufs.iter().zip(outs.iter()) {{
            for (a, b) in got.iter().zip(want.iter()) {{
                assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0) && a.to_bits() >> 63 == b.to_bits() >> 63 || a == b,
                        "{{g}}::{{n}}: {{a:?}} != {{b:?}}");
            }}
        }}
    }}
    println!("ok {{}}", CASES.len());
}}
"#
    );
    std::fs::write(tmp.0.join("main.rs"), main).unwrap();
    run(&[
        "--edition",
        "2024",
        "--extern",
        "dfl_generated=libdfl_generated.rlib",
        "-L",
        ".",
        "-o",
        "checks",
        "main.rs",
    ]);
    let out = std::process::Command::new(tmp.0.join("checks"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("ok {n_cases}")
    );
}

/// A failing modelgen shows the tail of its stderr and leaves generated/ untouched.
#[test]
fn modelgen_failure_is_reported_and_writes_nothing() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = TempDir::new("xtask-test-pyfail").unwrap();
    std::fs::create_dir_all(tmp.0.join("modelgen")).unwrap();
    std::fs::create_dir_all(tmp.0.join("generated")).unwrap();
    std::fs::write(tmp.0.join("generated/keep.txt"), "old").unwrap();
    let py = tmp.0.join("fake-python");
    let mut script = String::from("#!/bin/sh\n");
    for i in 0..30 {
        script.push_str(&format!("echo 'line {i}' >&2\n"));
    }
    script.push_str("echo 'ValueError: boom' >&2\nexit 1\n");
    std::fs::write(&py, script).unwrap();
    std::fs::set_permissions(&py, std::fs::Permissions::from_mode(0o755)).unwrap();
    let opts = Options {
        root: tmp.0.clone(),
        source: Source::Python(py),
        check: false,
        verbose: false,
    };
    let err = format!("{:#}", xtask::run(&opts).unwrap_err());
    assert!(
        err.contains("modelgen failed") && err.contains("ValueError: boom"),
        "{err}"
    );
    assert!(
        err.contains("line 29") && !err.contains("line 5\n"),
        "only the tail is shown: {err}"
    );
    assert_eq!(
        std::fs::read_to_string(tmp.0.join("generated/keep.txt")).unwrap(),
        "old"
    );
}

/// `ensure_venv` creates a venv and installs the requirements once (stamp), in a scratch
/// root with an empty requirements file. Ignored by default (spawns python3 -m venv).
#[test]
#[ignore]
fn ensure_venv_creates_and_stamps() {
    let tmp = TempDir::new("xtask-test-venv").unwrap();
    std::fs::create_dir_all(tmp.0.join("modelgen")).unwrap();
    std::fs::write(tmp.0.join("modelgen/requirements.txt"), "# nothing\n").unwrap();
    let py = xtask::python::ensure_venv(&tmp.0).unwrap();
    assert!(py.exists());
    assert!(
        tmp.0
            .join("modelgen/.venv/.xtask-requirements.sha256")
            .exists()
    );
    let again = xtask::python::ensure_venv(&tmp.0).unwrap();
    assert_eq!(py, again);
}

/// A kernel parameter that is not a `MachineData` field fails generation, naming it
/// (the parameter struct is built from the case data by name).
#[test]
fn descriptor_parameter_name_mismatch_fails_generation() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated/ir");
    let text = std::fs::read_to_string(root.join("flux_decay.json")).unwrap();
    let group: xtask::ir::Group = serde_json::from_str(&text).unwrap();
    assert!(xtask::emit_rust::emit_group(&group, "0").is_ok());
    let renamed = text.replace("\"x_d_prime\"", "\"x_dash_d\"");
    assert_ne!(renamed, text);
    let group: xtask::ir::Group = serde_json::from_str(&renamed).unwrap();
    let err = format!(
        "{:#}",
        xtask::emit_rust::emit_group(&group, "0").unwrap_err()
    );
    assert!(
        err.contains("x_dash_d") && err.contains("MachineData") && err.contains("flux_decay"),
        "{err}"
    );
}
