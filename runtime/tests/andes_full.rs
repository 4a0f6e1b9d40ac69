//! Validation of the full dynamic models against ANDES 2.0: IEEE 14 (GENROU machines with
//! ESST3A, EXST1, TGOV1, IEEEG1, IEEEST, ST2CUT) and Kundur (GENROU with EXDC2, TGOV1), the
//! shipped cases `ieee14/ieee14.toml` and `kundur/kundur_full.toml` imported from the same
//! RAW + DYR files ANDES read. Every scenario of
//! `runtime/cases/reference/andes/full/manifest.json` (a bus fault cleared with and without
//! a line trip, 10 s; made by `modelgen/bench/andes/reference_full.py`) is replayed with
//! `dfl simulate` and compared on the reference's output grid: rotor angles relative to
//! the centre of inertia within 0.05 deg, speeds within 1e-5 p.u., `E_fd` and `P_m` within
//! 1e-3 p.u.; and the electromechanical modes of `dfl eig` within 0.5 % in frequency and
//! 0.005 in damping ratio of ANDES's EIG.
//!
//! IEEE 14's EXST1 (machine 2) swings its field voltage to about 28 p.u. in the fault and
//! switches its limits there; ANDES, first order across limits switched at step points,
//! runs that window (the fault and 0.2 s after its clearing) at 1/32 of its steps, where
//! its two step sizes agree in `E_fd` to the manifest's `step_agreement_max_abs_diff`, so
//! the 1e-3 bound holds everywhere. Kundur's EXDC2 regulators reach their limits in the
//! fault too; its runs take the same window at 1/8 of their steps.
//!
//! The variants of IEEE 14 in `runtime/cases/reference/andes/variants/` (one option the
//! stock DYR does not use each: ESST4B with KIR = KIM = 0, ST2CUT's VCU/VCL, IEEEST's
//! input codes 2 and 6, ST2CUT's inputs on codes 2 and 6) are replayed with the same
//! bounds; the references of the variants with codes 2 and 6 carry the stabilizer
//! outputs, bounded as `E_fd`.
// `!(a <= b)` is deliberate: it also fails on NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

mod common;
use common::{col, read_csv};

const ANGLE_TOL_DEG: f64 = 0.05;
const SPEED_TOL_PU: f64 = 1e-5;
const POWER_TOL_PU: f64 = 1e-3;
const EFD_TOL_PU: f64 = 1e-3;
/// The stabilizer outputs, where the reference has them (the variants with codes 2 and 6).
const VS_TOL_PU: f64 = 1e-3;
const FREQ_TOL_REL: f64 = 5e-3;
const DAMPING_TOL: f64 = 5e-3;

fn cases() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn reference_dir() -> PathBuf {
    cases().join("reference").join("andes").join("full")
}

/// The references of the IEEE 14 variants (one option the stock DYR does not use each;
/// `reference_full.py --variants`).
fn variants_dir() -> PathBuf {
    cases().join("reference").join("andes").join("variants")
}

fn manifest_in(dir: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn manifest() -> Value {
    manifest_in(&reference_dir())
}

/// The shipped case of a reference system.
fn case_file(system: &str) -> PathBuf {
    match system {
        "ieee14" => cases().join("ieee14/ieee14.toml"),
        "kundur" => cases().join("kundur/kundur_full.toml"),
        "ieee14_esst4b" => cases().join("ieee14/ieee14_esst4b.toml"),
        "ieee14_st2cut_vc" => cases().join("ieee14/ieee14_st2cut_vc.toml"),
        "ieee14_ieeest_freq" => cases().join("ieee14/ieee14_ieeest_freq.toml"),
        "ieee14_ieeest_dvdt" => cases().join("ieee14/ieee14_ieeest_dvdt.toml"),
        "ieee14_st2cut_freq_dvdt" => cases().join("ieee14/ieee14_st2cut_freq_dvdt.toml"),
        s => panic!("no shipped case for {s}"),
    }
}

/// Largest differences of one scenario: `[delta_coi deg, omega p.u., E_fd p.u., P_m p.u.]`
/// and the failures.
fn replay(m: &Value, s: &Value) -> ([f64; 4], Vec<String>) {
    let (w, _, f) = replay_in(&reference_dir(), m, s);
    (w, f)
}

/// As [`replay`], for the references in `dir`; also the largest difference of the
/// stabilizer outputs `v_s` where the reference has them (its `vs_<bus>` columns; `None`
/// otherwise), bounded as `E_fd`.
fn replay_in(dir: &std::path::Path, m: &Value, s: &Value) -> ([f64; 4], Option<f64>, Vec<String>) {
    let name = s["name"].as_str().unwrap();
    let system = s["system"].as_str().unwrap();
    let sys = &m["systems"][system];
    let machines = sys["machines"].as_array().unwrap();
    let weights: Vec<f64> = machines
        .iter()
        .map(|x| x["m_s_system_base"].as_f64().unwrap())
        .collect();
    let buses: Vec<i64> = machines
        .iter()
        .map(|x| x["bus"].as_i64().unwrap())
        .collect();
    let omega_0 = 2.0 * std::f64::consts::PI * sys["frequency_hz"].as_f64().unwrap();
    let out =
        std::env::temp_dir().join(format!("dfl-andes-full-{}-{name}.csv", std::process::id()));
    let mut args: Vec<String> = vec![
        "simulate".into(),
        "--case".into(),
        case_file(system).to_str().unwrap().into(),
        "--fault-bus".into(),
        s["fault_bus"].to_string(),
    ];
    for (flag, v) in [
        ("--r-f", s["r_f_pu"].as_f64().unwrap()),
        ("--x-f", s["x_f_pu"].as_f64().unwrap()),
        ("--t0", s["t_fault_s"].as_f64().unwrap()),
        ("--t1", s["t_clear_s"].as_f64().unwrap()),
        ("--tend", s["t_end_s"].as_f64().unwrap()),
        ("--out-step", 0.01),
        ("--rtol", 1e-8),
        ("--atol", 1e-9),
    ] {
        args.push(flag.into());
        args.push(v.to_string());
    }
    // The case names a branch `FROM-TO`, or `FROM-TO#CKT` where circuits are parallel.
    let case = dfl_runtime::case::Case::load(case_file(system)).unwrap();
    let open: Vec<String> = s["open_branches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            let (f, t, c) = (&b["from"], &b["to"], b["ckt"].as_str().unwrap());
            let plain = format!("{f}-{t}");
            let with_ckt = format!("{plain}#{c}");
            case.lines
                .iter()
                .map(|l| l.name.clone())
                .find(|n| *n == with_ckt || *n == plain)
                .unwrap_or_else(|| panic!("{name}: no line {with_ckt} in the case"))
        })
        .collect();
    if !open.is_empty() {
        args.push("--open".into());
        args.push(open.join(","));
    }
    let (rh, reference) = read_csv(&dir.join(s["csv"].as_str().unwrap()));
    let with_vs = rh.iter().any(|c| c.starts_with("vs_"));
    if with_vs {
        // The components' unknowns as columns: the stabilizers' outputs `v_s_out_<k>`.
        args.push("--states".into());
        args.push("all".into());
    }
    args.push("--out".into());
    args.push(out.to_str().unwrap().into());
    let o = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(&args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (h, ours) = read_csv(&out);
    std::fs::remove_file(&out).ok();
    let by_t: BTreeMap<i64, &Vec<f64>> = reference
        .iter()
        .map(|r| ((r[0] * 1e6).round() as i64, r))
        .collect();
    let (t_fault, t_clear) = (
        s["t_fault_s"].as_f64().unwrap(),
        s["t_clear_s"].as_f64().unwrap(),
    );
    let sum_w: f64 = weights.iter().sum();
    let mut worst = [0.0f64; 4];
    let mut worst_vs = with_vs.then_some(0.0f64);
    let mut failures = Vec::new();
    let mut matched = 0;
    for r in &ours {
        let t = r[0];
        let Some(x) = by_t.get(&((t * 1e6).round() as i64)) else {
            continue;
        };
        // The reference's rows at the event instants hold the pre-event values; ours
        // there may be either side: compare strictly between events.
        if (t - t_fault).abs() < 1e-9 || (t - t_clear).abs() < 1e-9 {
            continue;
        }
        matched += 1;
        let d: Vec<f64> = (1..=buses.len())
            .map(|i| r[col(&h, &format!("delta_{i}_deg"))])
            .collect();
        let coi: f64 = d.iter().zip(&weights).map(|(a, w)| a * w).sum::<f64>() / sum_w;
        for (i, b) in buses.iter().enumerate() {
            let k = i + 1;
            let efd_ref = x[col(&rh, &format!("efd_{b}"))];
            let diffs = [
                (d[i] - coi) - x[col(&rh, &format!("delta_coi_{b}"))],
                r[col(&h, &format!("omega_{k}"))] / omega_0 - x[col(&rh, &format!("omega_{b}"))],
                r[col(&h, &format!("e_f_{k}"))] - efd_ref,
                r[col(&h, &format!("p_m_{k}"))] - x[col(&rh, &format!("pm_{b}"))],
            ];
            let tols = [ANGLE_TOL_DEG, SPEED_TOL_PU, EFD_TOL_PU, POWER_TOL_PU];
            let names = [
                "delta_coi (deg)",
                "omega (p.u.)",
                "E_fd (p.u.)",
                "P_m (p.u.)",
            ];
            for q in 0..4 {
                worst[q] = worst[q].max(diffs[q].abs());
                if !(diffs[q].abs() <= tols[q]) {
                    failures.push(format!(
                        "{name}: t = {t:.3} s, machine at bus {b}: {} differs by {:.3e} (bound {:.1e})",
                        names[q], diffs[q], tols[q]
                    ));
                }
            }
            if let Some(w) = worst_vs.as_mut() {
                // A machine without a stabilizer has v_s = 0 in the reference, no column here.
                let ours_vs = h
                    .iter()
                    .position(|c| *c == format!("v_s_out_{k}"))
                    .map_or(0.0, |c| r[c]);
                let d = ours_vs - x[col(&rh, &format!("vs_{b}"))];
                *w = w.max(d.abs());
                if !(d.abs() <= VS_TOL_PU) {
                    failures.push(format!(
                        "{name}: t = {t:.3} s, machine at bus {b}: v_s differs by {d:.3e} (bound {VS_TOL_PU:.1e})"
                    ));
                }
            }
        }
    }
    assert!(
        matched + 2 >= reference.len() / 2,
        "{name}: only {matched} of {} reference times matched",
        reference.len()
    );
    (worst, worst_vs, failures)
}

fn validate_transients(system: &str) {
    let m = manifest();
    let mut failures = Vec::new();
    let mut n = 0;
    for s in m["scenarios"].as_array().unwrap() {
        if s["system"] != system {
            continue;
        }
        n += 1;
        let (w, f) = replay(&m, s);
        eprintln!(
            "{}: max |d delta_coi| = {:.2e} deg, |d omega| = {:.2e}, |d E_fd| = {:.2e}, |d P_m| = {:.2e} p.u.",
            s["name"], w[0], w[1], w[2], w[3]
        );
        failures.extend(f.into_iter().take(5));
    }
    assert_eq!(n, 2, "{system}: two scenarios in the manifest");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `dfl eig`'s oscillatory modes against ANDES's electromechanical modes: each ANDES mode
/// has one of ours within the bounds.
fn validate_modes(system: &str) {
    let m = manifest();
    let o = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(["eig", "--stage", "pre", "--json", "--case"])
        .arg(case_file(system))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    // A component's state names its component (`x_f_1 (exdc2)`), a machine's does not.
    let names: Vec<&str> = v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["dominant"].as_array().unwrap())
        .map(|d| d.as_str().unwrap())
        .collect();
    let models: &[&str] = match system {
        "ieee14" => &["esst3a", "exst1", "tgov1", "ieeeg1", "ieeest", "st2cut"],
        _ => &["exdc2", "tgov1"],
    };
    assert!(
        names
            .iter()
            .any(|n| models.iter().any(|m| n.ends_with(&format!(" ({m})")))),
        "{system}: no dominant state names its component: {names:?}"
    );
    assert!(
        names
            .iter()
            .any(|n| n.starts_with("omega_dev_") && !n.contains('('))
    );
    let ours: Vec<(f64, f64)> = v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        // Oscillatory modes; the cluster of zero eigenvalues (the angle reference,
        // constant states such as ST2CUT's rest voltage) has no damping ratio.
        .filter(|e| e["im"].as_f64().unwrap() > 0.0 && e["damping_ratio"].is_number())
        .map(|e| {
            (
                e["freq_hz"].as_f64().unwrap(),
                e["damping_ratio"].as_f64().unwrap(),
            )
        })
        .collect();
    let modes = m["systems"][system]["eigenvalues"]["electromechanical_modes"]
        .as_array()
        .unwrap();
    assert!(!modes.is_empty());
    let mut failures = Vec::new();
    for mode in modes {
        let (f, z) = (
            mode["frequency_hz"].as_f64().unwrap(),
            mode["damping_ratio"].as_f64().unwrap(),
        );
        let best = ours
            .iter()
            .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()))
            .unwrap();
        let (df, dz) = ((best.0 - f).abs() / f, (best.1 - z).abs());
        eprintln!(
            "{system}: ANDES {f:.4} Hz, zeta {z:.4}; dfl {:.4} Hz, zeta {:.4} (rel. freq {df:.1e}, zeta {dz:.1e})",
            best.0, best.1
        );
        if !(df <= FREQ_TOL_REL && dz <= DAMPING_TOL) {
            failures.push(format!(
                "{system}: mode {f:.4} Hz / {z:.4}: nearest {:.4} Hz / {:.4}",
                best.0, best.1
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The variant of system `system`: its one scenario against its reference.
fn validate_variant(system: &str) {
    let dir = variants_dir();
    let m = manifest_in(&dir);
    let s: Vec<&Value> = m["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["system"] == system)
        .collect();
    assert_eq!(
        s.len(),
        1,
        "{system}: one scenario in the variants' manifest"
    );
    let (w, vs, f) = replay_in(&dir, &m, s[0]);
    eprintln!(
        "{}: max |d delta_coi| = {:.2e} deg, |d omega| = {:.2e}, |d E_fd| = {:.2e}, |d P_m| = {:.2e} p.u.{}",
        s[0]["name"],
        w[0],
        w[1],
        w[2],
        w[3],
        vs.map_or(String::new(), |v| format!(", |d v_s| = {v:.2e} p.u."))
    );
    let f: Vec<String> = f.into_iter().take(10).collect();
    assert!(f.is_empty(), "{}", f.join("\n"));
}

/// ESST4B with KIR = 0 and KIM = 0 (both PIs proportional) on machine 6.
#[test]
fn ieee14_esst4b_proportional_matches_andes_through_a_bus_fault() {
    validate_variant("ieee14_esst4b");
}

/// ST2CUT's output cutoff relative to the rest terminal voltage (VCU = 0.05, VCL = -0.1)
/// on machine 2.
#[test]
fn ieee14_st2cut_cutoff_matches_andes_through_a_bus_fault() {
    validate_variant("ieee14_st2cut_vc");
}

/// IEEEST with ICS = 2 (bus frequency deviation, ANDES's BusFreq) and KS = 20 on
/// machine 3; the stabilizer outputs compared as well.
#[test]
fn ieee14_ieeest_bus_frequency_matches_andes_through_a_bus_fault() {
    validate_variant("ieee14_ieeest_freq");
}

/// IEEEST with ICS = 6 (dV/dt of the terminal voltage) on machine 3, its first filter a
/// lag (A1 = 0.05 s) and KS = -1; the stabilizer outputs compared as well.
#[test]
fn ieee14_ieeest_dvdt_matches_andes_through_a_bus_fault() {
    validate_variant("ieee14_ieeest_dvdt");
}

/// ST2CUT with ICS1 = 2 (bus frequency deviation) and ICS2 = 6 (dV/dt of the terminal
/// voltage, transducer K2 = 0.1, T2 = 0.05 s) on machine 2; the stabilizer outputs
/// compared as well.
#[test]
fn ieee14_st2cut_bus_frequency_and_dvdt_match_andes_through_a_bus_fault() {
    validate_variant("ieee14_st2cut_freq_dvdt");
}

#[test]
fn ieee14_full_models_match_andes_through_bus_faults() {
    validate_transients("ieee14");
}

#[test]
fn kundur_full_models_match_andes_through_bus_faults() {
    validate_transients("kundur");
}

#[test]
fn ieee14_electromechanical_modes_match_andes() {
    validate_modes("ieee14");
}

#[test]
fn kundur_electromechanical_modes_match_andes() {
    validate_modes("kundur");
}
