//! The committed closed-loop exports (`modelgen/tests/fixtures/closed_loop/`, written by
//! `dfl eig --export-loop`) are what the small-signal analysis computes now: each is
//! re-exported in memory and compared field by field, so modelgen's symbolic check
//! (`modelgen/tests/test_closed_loop.py`, which rebuilds the closed loop from them and
//! compares its spectrum with the exported one) cannot go stale.

mod common;

use dfl_runtime::case::Case;
use dfl_runtime::eig::{self, EigStage, export};
use dfl_runtime::models::Law;
use dfl_runtime::study::Field;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Numbers agree to this, relative to `max(1, |a|, |b|)`.
const REL: f64 = 1e-9;

/// Eigenvalues below this fraction of the spectral radius are the common rotation (a
/// double zero eigenvalue, found only to about the square root of the machine precision
/// times the spectral radius): they must both be that small, not equal.
const ZERO: f64 = 1e-6;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn names(f: Field) -> &'static str {
    match f {
        Field::Op => "op",
        _ => "field",
    }
}

/// `dfl eig --case runtime/cases/ieee39/ieee39_genrou.toml --controller
/// runtime/cases/ieee39/lq_reference.toml --stage pre --law <law> --export-loop`, in
/// memory.
fn export_ieee39(law: Law) -> Value {
    let dir = root().join("runtime/cases/ieee39");
    let mut case = Case::load(dir.join("ieee39_genrou.toml")).unwrap();
    dfl_runtime::import::apply_controller_file(&mut case, &dir.join("lq_reference.toml")).unwrap();
    let (specs, _) = eig::linearization_specs(
        &case,
        "base",
        &[law],
        None,
        EigStage::Pre,
        None,
        1,
        false,
        &names,
    )
    .unwrap();
    let an = eig::analyze(&case, &specs[0], EigStage::Pre).unwrap();
    export::closed_loop(&an).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL * 1f64.max(a.abs()).max(b.abs())
}

/// Every field of `want` equals `got`'s (numbers to [`REL`]), `eigenvalues` aside.
fn compare(path: &str, want: &Value, got: &Value, bad: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(w), Value::Object(g)) => {
            let mut wk: Vec<_> = w.keys().collect();
            let mut gk: Vec<_> = g.keys().collect();
            wk.sort();
            gk.sort();
            if wk != gk {
                bad.push(format!("{path}: fields {wk:?}, now {gk:?}"));
                return;
            }
            for (k, v) in w {
                if path.is_empty() && k == "eigenvalues" {
                    continue;
                }
                compare(&format!("{path}.{k}"), v, &g[k], bad);
            }
        }
        (Value::Array(w), Value::Array(g)) => {
            if w.len() != g.len() {
                bad.push(format!("{path}: {} entries, now {}", w.len(), g.len()));
                return;
            }
            for (k, (a, b)) in w.iter().zip(g).enumerate() {
                compare(&format!("{path}[{k}]"), a, b, bad);
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            if !close(a, b) {
                bad.push(format!("{path}: {a:e}, now {b:e}"));
            }
        }
        (a, b) if a == b => {}
        (a, b) => bad.push(format!("{path}: {a}, now {b}")),
    }
}

fn eigenvalues(v: &Value) -> Vec<num_complex::Complex64> {
    v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| num_complex::Complex64::new(e["re"].as_f64().unwrap(), e["im"].as_f64().unwrap()))
        .collect()
}

/// The spectra paired one to one (smallest total distance): each pair within [`REL`] of
/// the spectral radius, or both within [`ZERO`] of it.
fn compare_spectra(want: &Value, got: &Value, bad: &mut Vec<String>) {
    let (w, g) = (eigenvalues(want), eigenvalues(got));
    if w.len() != g.len() {
        bad.push(format!("eigenvalues: {}, now {}", w.len(), g.len()));
        return;
    }
    let radius = w.iter().chain(&g).map(|z| z.norm()).fold(1.0, f64::max);
    let pair = eig::match_eigenvalues(&w, &g);
    for (i, &j) in pair.iter().enumerate() {
        let (a, b) = (w[i], g[j]);
        let zero = a.norm() <= ZERO * radius && b.norm() <= ZERO * radius;
        if !zero && (a - b).norm() > REL * radius {
            bad.push(format!("eigenvalue {a}, now {b}"));
        }
    }
}

fn fixture(law: Law) -> (PathBuf, Value) {
    let p = root().join(format!(
        "modelgen/tests/fixtures/closed_loop/ieee39_two_axis_{}.json",
        law.name()
    ));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    (p, serde_json::from_str(&text).unwrap())
}

fn check(law: Law) {
    let (path, want) = fixture(law);
    let got = export_ieee39(law);
    let mut bad = Vec::new();
    compare("", &want, &got, &mut bad);
    compare_spectra(&want, &got, &mut bad);
    assert!(
        bad.is_empty(),
        "{} is stale (rewrite it with `dfl eig --case runtime/cases/ieee39/ieee39_genrou.toml --controller runtime/cases/ieee39/lq_reference.toml --stage pre --law {} --export-loop {}`):\n{}",
        Path::new(&path).display(),
        law.name(),
        Path::new(&path).display(),
        bad.join("\n")
    );
}

#[test]
fn the_existing_laws_fixture_is_what_dfl_eig_computes() {
    check(Law::Existing);
}

#[test]
fn the_alternative_laws_fixture_is_what_dfl_eig_computes() {
    check(Law::Alternative);
}

#[test]
fn the_proposed_laws_fixture_is_what_dfl_eig_computes() {
    check(Law::Proposed);
}

#[test]
fn the_exact_laws_fixture_is_what_dfl_eig_computes() {
    check(Law::Exact);
}

#[test]
fn a_changed_export_is_found_stale() {
    // The comparison can fail: a gain moved by 1e-6 and an eigenvalue moved by 1e-6 of
    // the spectral radius are both reported.
    let (_, want) = fixture(Law::Alternative);
    let mut got = want.clone();
    let k = got["machines"][3]["controller"]["k"][0].as_f64().unwrap();
    got["machines"][3]["controller"]["k"][0] = Value::from(k * (1.0 + 1e-6));
    let re = got["eigenvalues"][0]["re"].as_f64().unwrap();
    got["eigenvalues"][0]["re"] = Value::from(re + 1e-6 * 23.0);
    let mut bad = Vec::new();
    compare("", &want, &got, &mut bad);
    compare_spectra(&want, &got, &mut bad);
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(bad[0].contains(".machines[3].controller.k[0]"), "{bad:?}");
    assert!(bad[1].starts_with("eigenvalue "), "{bad:?}");
}

#[test]
fn a_plant_with_control_components_is_not_exported() {
    // The full IEEE 39 case runs its own exciters, governors and stabilizers under
    // law none: the export does not describe them, and says so.
    let dir = root().join("runtime/cases/ieee39");
    let case = Case::load(dir.join("ieee39_full.toml")).unwrap();
    let (specs, _) = eig::linearization_specs(
        &case,
        "base",
        &[Law::None],
        None,
        EigStage::Pre,
        None,
        1,
        false,
        &names,
    )
    .unwrap();
    let an = eig::analyze(&case, &specs[0], EigStage::Pre).unwrap();
    let e = export::closed_loop(&an).unwrap_err().to_string();
    assert!(e.contains("control components"), "{e}");
}

#[test]
fn dfl_eig_writes_the_export_and_takes_one_law() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("closed_loop_export");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("ieee39_exact.json");
    let case = root().join("runtime/cases/ieee39/ieee39_genrou.toml");
    let controller = root().join("runtime/cases/ieee39/lq_reference.toml");
    let (case, controller) = (case.to_str().unwrap(), controller.to_str().unwrap());
    let base = [
        "eig",
        "--case",
        case,
        "--controller",
        controller,
        "--stage",
        "pre",
    ];
    let o = common::dfl(
        &[
            &base[..],
            &["--law", "exact", "--export-loop", out.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let written: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(written, export_ieee39(Law::Exact));
    let o = common::dfl(
        &[
            &base[..],
            &[
                "--law",
                "existing,exact",
                "--export-loop",
                out.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(!o.status.success());
    assert!(
        common::stderr(&o).contains("--export-loop writes one law's closed loop"),
        "{}",
        common::stderr(&o)
    );
}
