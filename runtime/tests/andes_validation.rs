//! Validation against ANDES on the classical cases: every scenario of
//! `runtime/cases/reference/andes/manifest.json` (classical machines, constant-impedance
//! loads, a three-phase bus fault cleared with optional branch openings) is replayed with
//! `dfl simulate` on the same RAW + DYR files; the rotor angles relative to the centre of
//! inertia and to machine 1 must agree within 0.05 deg on the reference's 0.01 s grid,
//! and the load flow's bus voltages within 1e-6 p.u.
// `!(a <= b)` is deliberate: it also fails on NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

mod common;
use common::{col, read_csv};

const ANGLE_TOL_DEG: f64 = 0.05;
const LOADFLOW_TOL_PU: f64 = 1e-6;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn reference_dir() -> PathBuf {
    root().join("reference").join("andes")
}

fn manifest() -> Value {
    let text = std::fs::read_to_string(reference_dir().join("manifest.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The RAW and DYR files of a system.
fn files(m: &Value, system: &str) -> (PathBuf, PathBuf) {
    let s = &m["systems"][system];
    let dir = root().join(system);
    (
        dir.join(s["raw"].as_str().unwrap()),
        dir.join(s["dyr"].as_str().unwrap()),
    )
}

/// Largest differences (COI angles, angles relative to machine 1) of one scenario, deg.
fn replay(m: &Value, s: &Value) -> (f64, f64) {
    let system = s["system"].as_str().unwrap();
    let (raw, dyr) = files(m, system);
    let n = m["systems"][system]["machines"].as_array().unwrap().len();
    let out = std::env::temp_dir().join(format!(
        "dfl-andes-{}-{}.csv",
        std::process::id(),
        s["name"].as_str().unwrap()
    ));
    // ANDES needs a non-zero impedance for a bolted fault (x_f = 1e-7); ours is exact.
    let bolted = s["bolted"].as_bool().unwrap();
    let (r_f, x_f) = if bolted {
        (0.0, 0.0)
    } else {
        (s["r_f_pu"].as_f64().unwrap(), s["x_f_pu"].as_f64().unwrap())
    };
    let mut args: Vec<String> = [
        "simulate",
        "--case",
        raw.to_str().unwrap(),
        "--dyr",
        dyr.to_str().unwrap(),
        "--fault-bus",
    ]
    .iter()
    .map(|x| x.to_string())
    .collect();
    args.push(s["fault_bus"].to_string());
    for (flag, v) in [
        ("--r-f", r_f),
        ("--x-f", x_f),
        ("--t0", s["t_fault_s"].as_f64().unwrap()),
        ("--t1", s["t_clear_s"].as_f64().unwrap()),
        ("--tend", s["t_end_s"].as_f64().unwrap()),
        ("--rtol", 1e-8),
        ("--atol", 1e-9),
    ] {
        args.push(flag.into());
        args.push(v.to_string());
    }
    let open: Vec<&str> = s["open_branches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    if !open.is_empty() {
        args.push("--open".into());
        args.push(open.join(","));
    }
    args.push("--out".into());
    args.push(out.to_str().unwrap().into());
    let o = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(&args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}: {}",
        s["name"],
        String::from_utf8_lossy(&o.stderr)
    );
    let (h, ours) = read_csv(&out);
    let (rh, reference) = read_csv(&reference_dir().join(s["csv"].as_str().unwrap()));
    let by_t: BTreeMap<i64, &Vec<f64>> = reference
        .iter()
        .map(|r| ((r[0] * 1e6).round() as i64, r))
        .collect();
    let (mut coi, mut rel1) = (0.0f64, 0.0f64);
    let mut matched = 0;
    for r in &ours {
        let Some(x) = by_t.get(&((r[0] * 1e6).round() as i64)) else {
            continue;
        };
        matched += 1;
        let d: Vec<f64> = (1..=n)
            .map(|i| r[col(&h, &format!("delta_{i}_deg"))])
            .collect();
        for i in 0..n {
            coi = coi.max((d[i] - x[col(&rh, &format!("delta_coi_{}_deg", i + 1))]).abs());
            rel1 =
                rel1.max((d[i] - d[0] - x[col(&rh, &format!("delta_rel1_{}_deg", i + 1))]).abs());
        }
    }
    assert_eq!(matched, reference.len(), "{}: grids differ", s["name"]);
    (coi, rel1)
}

/// Largest |V_dfl - V_andes| over the buses, p.u. (complex voltages).
fn loadflow_difference(m: &Value, system: &str) -> f64 {
    let (raw, dyr) = files(m, system);
    let o = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(["loadflow", "--json", "--case"])
        .arg(&raw)
        .arg("--dyr")
        .arg(&dyr)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let csv = m["systems"][system]["loadflow"]["buses_csv"]
        .as_str()
        .unwrap();
    let (_, rows) = read_csv(&reference_dir().join(csv));
    let mut worst = 0.0f64;
    let buses = v["buses"].as_array().unwrap();
    assert_eq!(buses.len(), rows.len());
    for r in &rows {
        let name = format!("{}", r[0] as i64);
        let b = buses
            .iter()
            .find(|b| b["name"] == name.as_str())
            .unwrap_or_else(|| panic!("bus {name}"));
        let ours = num_complex::Complex64::from_polar(
            b["v_pu"].as_f64().unwrap(),
            b["angle_deg"].as_f64().unwrap().to_radians(),
        );
        let theirs = num_complex::Complex64::from_polar(r[1], r[2].to_radians());
        worst = worst.max((ours - theirs).norm());
    }
    worst
}

fn validate(system: &str) {
    let m = manifest();
    let lf = loadflow_difference(&m, system);
    eprintln!("{system}: load flow max |dV| = {lf:.3e} p.u.");
    let mut failures = Vec::new();
    if !(lf <= LOADFLOW_TOL_PU) {
        failures.push(format!("load flow {lf:.3e} p.u."));
    }
    for s in m["scenarios"].as_array().unwrap() {
        if s["system"] != system {
            continue;
        }
        let (coi, rel1) = replay(&m, s);
        eprintln!(
            "{}: max |d delta_coi| = {coi:.4} deg, max |d delta_rel1| = {rel1:.4} deg",
            s["name"]
        );
        if !(coi <= ANGLE_TOL_DEG && rel1 <= ANGLE_TOL_DEG) {
            failures.push(format!(
                "{}: coi {coi:.4} deg, rel1 {rel1:.4} deg",
                s["name"]
            ));
        }
    }
    assert!(failures.is_empty(), "beyond tolerance: {failures:?}");
}

#[test]
fn wscc9_agrees_with_andes() {
    validate("wscc9");
}

/// The IEEE 39 RAW file gives the machines a stator (source) resistance, ZSORCE R up to
/// 0.0615 p.u. on the machine base: imported as `r_a_pu`, the EMF behind
/// `r_a + j x'_d` and the air-gap power in the swing equation, as ANDES' GENCLS.
#[test]
fn ieee39_agrees_with_andes() {
    validate("ieee39");
}
