//! DFL control on cases without an infinite bus: the laws measure
//! angles and speeds from the centre of inertia (exact Jacobian, blind to a common
//! rotation and drift), per-machine field-voltage limits, and the shipped controlled cases
//! (WSCC 9, IEEE 39 and Kundur, GENROU as two-axis, LQ design) through `simulate`, `cct`,
//! `screen` and `eig` with no control and with each law, and the closed loop's rest at the
//! operating point (the laws anchored there, `Plant::anchor_laws`).

use dfl_runtime::case::Case;
use dfl_runtime::disturbance::BusFault;
use dfl_runtime::plant::{Law, Plant};
use dfl_runtime::scenario::{Prepared, SimSpec, build_plant, initial_vector, prepare};
use nalgebra::DMatrix;
use std::path::PathBuf;
use std::process::{Command, Output};

fn case_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(rel)
}

const KUNDUR: &str = "kundur/kundur_lq.toml";
const IEEE39: &str = "ieee39/ieee39_genrou.toml";
const WSCC9: &str = "wscc9/wscc9_lq.toml";
const WSCC9_ONE_AXIS: &str = "wscc9/wscc9_lq_one_axis.toml";
/// Every shipped case with field dynamics and a controller.
const CONTROLLED: [&str; 4] = [WSCC9, WSCC9_ONE_AXIS, KUNDUR, IEEE39];
const LAWS: [Law; 3] = [Law::Existing, Law::Alternative, Law::Proposed];

fn dfl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
        .output()
        .expect("run dfl")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "dfl failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(o)).expect("JSON on stdout")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfl-controlled-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Kundur (controlled) with a bus fault at bus 7 cleared at 0.2 s by opening 7-8#1.
fn kundur_plant(law: Law) -> (Prepared, Plant, Vec<f64>) {
    bus_fault_plant(KUNDUR, law, "7", "7-8#1")
}

/// Case `rel` with a bus fault at `bus` (0.1 s to 0.2 s) cleared by opening `open`.
fn bus_fault_plant(rel: &str, law: Law, bus: &str, open: &str) -> (Prepared, Plant, Vec<f64>) {
    let case = Case::load(case_path(rel)).unwrap();
    let fault = BusFault {
        bus: bus.into(),
        r_f: 0.0,
        x_f: 0.0,
        open: vec![open.into()],
        t0_s: 0.1,
        t1_s: 0.2,
        t2_s: None,
    };
    let spec = SimSpec::new(&case, "base", fault, law, None);
    let prep = prepare(&case, &spec).unwrap();
    let plant = build_plant(&prep, &spec).unwrap();
    let y = initial_vector(&prep, &plant);
    (prep, plant, y)
}

/// Largest residual entry of `plant` at `y` (pre-fault network as built).
fn largest_residual(plant: &mut Plant, y: &[f64]) -> (f64, String) {
    let mut f = vec![0.0; plant.n()];
    plant.eval(y, &mut f, None);
    let (k, v) = f
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .unwrap();
    (v.abs(), plant.layout.name(k))
}

/// The pre-fault operating point is an equilibrium of the closed loop with every law on
/// every controlled case: the laws' inner loops are anchored there (`y_0`, the law
/// output's own value, instead of `P_m`). Without the anchor the two-axis machines (whose
/// `P_e` is not `E'_q I_q`) and the proposed law (`E_q I_q`) leave the `E_f` equations
/// far from zero at the operating point: the failure `dfl eig --law` reported.
#[test]
fn operating_point_is_an_equilibrium_of_every_closed_loop() {
    for rel in CONTROLLED {
        let bus = if rel == KUNDUR { "7" } else { "5" };
        let open = match rel {
            KUNDUR => "7-8#1",
            IEEE39 => "5-6",
            _ => "5-4",
        };
        for law in LAWS {
            let (_, mut plant, y) = bus_fault_plant(rel, law, bus, open);
            let (r, at) = largest_residual(&mut plant, &y);
            assert!(r < 1e-9, "{rel} {law:?}: residual {r:e} in {at}");
            let anchored: Vec<f64> = plant.control.iter().map(|c| c.y_offset).collect();
            for c in plant.control.iter_mut() {
                c.y_offset = 0.0;
            }
            let (r0, at0) = largest_residual(&mut plant, &y);
            let one_axis_existing = rel == WSCC9_ONE_AXIS && law != Law::Proposed;
            if one_axis_existing {
                // One-axis: y = E'_q I_q is P_e itself, nothing to anchor.
                assert!(r0 < 1e-9, "{rel} {law:?}: {r0:e} in {at0}");
                assert!(anchored.iter().all(|o| o.abs() < 1e-9), "{anchored:?}");
            } else {
                assert!(r0 > 1e-3, "{rel} {law:?}: unanchored residual {r0:e}");
                assert!(at0.starts_with("e_f"), "{rel} {law:?}: {at0}");
            }
        }
    }
}

/// A run without a disturbance (a bus "fault" through 1e9 p.u.) stays at the operating
/// point for 10 s with every law on WSCC 9 and Kundur (their closed loops are
/// small-signal stable at it; IEEE 39's alternative and proposed laws are not, see
/// `eig_on_every_controlled_case_with_every_law`).
#[test]
fn undisturbed_controlled_run_stays_put() {
    for (rel, bus) in [(WSCC9, "5"), (KUNDUR, "7")] {
        let p = case_path(rel);
        for law in ["existing", "alternative", "proposed"] {
            let out = ok(&dfl(&[
                "simulate",
                "--case",
                p.to_str().unwrap(),
                "--fault-bus",
                bus,
                "--r-f",
                "1e9",
                "--x-f",
                "1e9",
                "--t0",
                "0.1",
                "--t1",
                "0.2",
                "--law",
                law,
                "--tend",
                "10",
            ]));
            let angles = |prefix: &str| -> Vec<f64> {
                let line = out
                    .lines()
                    .find(|l| l.starts_with(prefix))
                    .unwrap_or_else(|| panic!("{out}"));
                line.rsplit(':')
                    .next()
                    .unwrap()
                    .split(',')
                    .map(|v| v.trim().parse().unwrap())
                    .collect()
            };
            let (pre, fin) = (angles("pre-fault delta"), angles("final delta"));
            assert_eq!(pre.len(), fin.len());
            for (a, b) in pre.iter().zip(&fin) {
                assert!((a - b).abs() < 1e-3, "{rel} {law}: {pre:?} -> {fin:?}");
            }
        }
    }
}

/// Away from equilibrium, deterministically.
fn perturbed(mut y: Vec<f64>) -> Vec<f64> {
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.05 * ((k as f64 * 1.7).sin() + 0.3);
    }
    y
}

/// With the centre-of-inertia reference every law's Jacobian row carries the coupling to
/// all machines' angles and speeds: the assembled Jacobian against central finite
/// differences of the residual, per law, in the fault-on and post-fault networks.
#[test]
fn centre_of_inertia_laws_jacobian_matches_finite_differences() {
    for law in [Law::Existing, Law::Alternative, Law::Proposed] {
        let (prep, mut plant, y) = kundur_plant(law);
        let w = plant
            .law_reference()
            .expect("no infinite bus: COI reference");
        assert_eq!(w.len(), 4);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let y = perturbed(y);
        for stage in 1..prep.stages.len() {
            let (_, g, b) = &prep.stages[stage];
            plant.set_network(g, b);
            let n = plant.n();
            let mut f = vec![0.0; n];
            let mut jac = DMatrix::zeros(n, n);
            plant.eval(&y, &mut f, Some(&mut jac));
            for c in 0..n {
                let h = 1e-6 * (1.0 + y[c].abs());
                let (mut yp, mut ym) = (y.clone(), y.clone());
                yp[c] += h;
                ym[c] -= h;
                let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
                plant.eval(&yp, &mut fp, None);
                plant.eval(&ym, &mut fm, None);
                for r in 0..n {
                    let fd = (fp[r] - fm[r]) / (2.0 * h);
                    let an = jac[(r, c)];
                    let tol = 1e-6 * (1.0 + fd.abs().max(an.abs()));
                    assert!(
                        (fd - an).abs() <= tol,
                        "{law:?} stage {stage}: dF[{}]/dy[{}] analytic {an} vs FD {fd}",
                        plant.layout.name(r),
                        plant.layout.name(c)
                    );
                }
            }
        }
    }
}

/// The laws' field voltages do not change when every rotor angle is rotated by the same
/// amount and every speed shifted by the same amount (a common drift is no angle error),
/// with the centre-of-inertia reference; in the network frame they do.
#[test]
fn centre_of_inertia_laws_are_blind_to_a_common_rotation_and_drift() {
    for law in [Law::Existing, Law::Alternative, Law::Proposed] {
        let (prep, mut plant, y) = kundur_plant(law);
        let (_, g, b) = &prep.stages[prep.stages.len() - 1];
        plant.set_network(g, b);
        let y = perturbed(y);
        let mut shifted = y.clone();
        for i in 0..plant.layout.n_machines {
            shifted[plant.layout.delta(i)] += 0.3;
            shifted[plant.layout.omega(i)] += 0.7;
        }
        let ef = plant.layout.ef.expect("a law has E_f unknowns");
        let rows = ef..ef + plant.layout.n_machines;
        let n = plant.n();
        let residual = |plant: &mut Plant, y: &[f64]| {
            let mut f = vec![0.0; n];
            plant.eval(y, &mut f, None);
            f
        };
        let (f0, f1) = (residual(&mut plant, &y), residual(&mut plant, &shifted));
        for r in rows.clone() {
            assert!(
                (f0[r] - f1[r]).abs() <= 1e-9 * (1.0 + f0[r].abs()),
                "{law:?}: {} moved from {} to {}",
                plant.layout.name(r),
                f0[r],
                f1[r]
            );
        }
        plant.set_law_reference(None).unwrap();
        let (g0, g1) = (residual(&mut plant, &y), residual(&mut plant, &shifted));
        assert!(
            rows.clone().any(|r| (g0[r] - g1[r]).abs() > 1e-3),
            "{law:?}: the network-frame law should see the common rotation"
        );
    }
}

/// Per-machine field-voltage limits override the controller's defaults in the plant; a
/// reversed pair is refused naming the field.
#[test]
fn per_machine_field_voltage_limits_reach_the_plant() {
    let (_, plant, _) = kundur_plant(Law::Proposed);
    for c in &plant.control {
        assert_eq!((c.e_f_min, c.e_f_max), (-4.16, 5.2));
    }
    let mut case = Case::load(case_path(KUNDUR)).unwrap();
    case.controller.machines[2].e_f_max = Some(4.0);
    case.controller.e_f_max = 7.0;
    assert_eq!(case.controller.limits("G3"), [-4.16, 4.0]);
    assert_eq!(case.controller.limits("G1"), [-4.16, 5.2]);
    case.validate().unwrap();
    case.controller.machines[2].e_f_min = Some(4.5);
    let e = case.validate().unwrap_err().to_string();
    assert!(e.contains("controller.machines[2].e_f_max"), "{e}");
}

/// `dfl simulate`, `cct` and `screen` on the shipped controlled Kundur case, short
/// horizon, with no control and with each law; the law's angle reference is printed.
#[test]
fn kundur_controlled_runs_every_command_with_every_law() {
    let p = case_path(KUNDUR);
    let p = p.to_str().unwrap();
    for law in ["none", "existing", "alternative", "proposed"] {
        let out = ok(&dfl(&[
            "simulate",
            "--case",
            p,
            "--fault-bus",
            "7",
            "--t0",
            "0.1",
            "--t1",
            "0.2",
            "--open",
            "7-8#1",
            "--law",
            law,
            "--tend",
            "1",
        ]));
        assert!(out.starts_with("stable"), "{law}: {out}");
        assert_eq!(
            out.contains("law angle reference: centre of inertia"),
            law != "none",
            "{out}"
        );
        let b = json(&dfl(&[
            "cct",
            "--case",
            p,
            "--fault-bus",
            "7",
            "--open",
            "7-8#1",
            "--law",
            law,
            "--tol",
            "0.02",
            "--max",
            "0.3",
            "--tend",
            "1",
            "--json",
        ]));
        assert!(b["lower_s"].is_number() || b["upper_s"].is_number(), "{b}");
    }
    let v = json(&dfl(&[
        "screen",
        "--case",
        p,
        "--laws",
        "existing,alternative,proposed",
        "--branches",
        "7-8#1",
        "--tol",
        "0.02",
        "--max",
        "0.3",
        "--tend",
        "1",
        "--threads",
        "1",
        "--json",
    ]));
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2 * 4, "{v}");
    for r in rows {
        assert_eq!(r["branch"], "7-8#1");
        // Clearing times t1 (after t0 = 0.1 s), as dfl cct.
        if let Some(l) = r["lower_s"].as_f64() {
            assert!(l > 0.1, "{r}");
        }
    }
}

/// The same on IEEE 39 (10 two-axis machines): simulate with each law, a CCT with the
/// proposed law, and a one-branch screen with and without it.
#[test]
fn ieee39_controlled_runs_every_command_with_every_law() {
    let p = case_path(IEEE39);
    let p = p.to_str().unwrap();
    let fault = [
        "--fault-bus",
        "16",
        "--t0",
        "0.1",
        "--open",
        "16-17",
        "--tend",
        "0.6",
    ];
    for law in ["none", "existing", "alternative", "proposed"] {
        let mut args = vec!["simulate", "--case", p, "--t1", "0.15", "--law", law];
        args.extend(fault);
        let out = ok(&dfl(&args));
        assert!(out.starts_with("stable"), "{law}: {out}");
    }
    let mut args = vec![
        "cct", "--case", p, "--law", "proposed", "--tol", "0.05", "--max", "0.4", "--json",
    ];
    args.extend(fault);
    let b = json(&dfl(&args));
    assert!(b["lower_s"].as_f64().unwrap() > 0.1, "{b}");
    let v = json(&dfl(&[
        "screen",
        "--case",
        p,
        "--laws",
        "proposed",
        "--branches",
        "16-17",
        "--tol",
        "0.05",
        "--max",
        "0.4",
        "--tend",
        "0.6",
        "--threads",
        "1",
        "--json",
    ]));
    assert_eq!(v.as_array().unwrap().len(), 4, "{v}");
}

/// The same on WSCC 9 with field dynamics (Anderson & Fouad's machines, two-axis):
/// simulate, cct and a two-branch screen with no control and with each law; the
/// one-axis variant simulates with each law.
#[test]
fn wscc9_controlled_runs_every_command_with_every_law() {
    let p = case_path(WSCC9);
    let p = p.to_str().unwrap();
    let fault = [
        "--fault-bus",
        "7",
        "--t0",
        "0.1",
        "--open",
        "7-5",
        "--tend",
        "1",
    ];
    for law in ["none", "existing", "alternative", "proposed"] {
        let mut args = vec!["simulate", "--case", p, "--t1", "0.15", "--law", law];
        args.extend(fault);
        let out = ok(&dfl(&args));
        assert!(out.starts_with("stable"), "{law}: {out}");
        let mut args = vec![
            "cct", "--case", p, "--law", law, "--tol", "0.02", "--max", "0.5", "--json",
        ];
        args.extend(fault);
        let b = json(&dfl(&args));
        assert!(b["lower_s"].as_f64().unwrap() > 0.1, "{law}: {b}");
    }
    let one = case_path(WSCC9_ONE_AXIS);
    for law in ["none", "existing", "alternative", "proposed"] {
        let mut args = vec![
            "simulate",
            "--case",
            one.to_str().unwrap(),
            "--t1",
            "0.15",
            "--law",
            law,
        ];
        args.extend(fault);
        let out = ok(&dfl(&args));
        assert!(out.starts_with("stable"), "one-axis {law}: {out}");
    }
    let csv = tmp("wscc9_screen.csv");
    let svg = tmp("wscc9_screen.svg");
    let text = ok(&dfl(&[
        "screen",
        "--case",
        p,
        "--laws",
        "existing,alternative,proposed",
        "--branches",
        "7-5,9-6",
        "--tol",
        "0.02",
        "--max",
        "0.5",
        "--tend",
        "1",
        "--threads",
        "1",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    // branch,end_bus,law,lower_s,upper_s,islands
    let table = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2 * 2 * 4, "{table}");
    for r in &rows {
        assert!(r[0] == "7-5" || r[0] == "9-6", "{r:?}");
        assert!(!r[3].is_empty() || !r[4].is_empty(), "{r:?}");
    }
    // The per-law summary under the table, against counts from the CSV rows.
    let num = |v: &str| v.parse::<f64>().ok();
    for law in ["existing", "alternative", "proposed"] {
        let (mut longer, mut shorter) = (0, 0);
        for none in rows.iter().filter(|r| r[2] == "none") {
            let with = rows
                .iter()
                .find(|r| r[2] == law && r[0] == none[0] && r[1] == none[1])
                .unwrap();
            if let (Some(x), Some(y), Some(_), Some(_)) =
                (num(none[3]), num(with[3]), num(none[4]), num(with[4]))
            {
                if y - x >= 0.02 {
                    longer += 1;
                } else if y - x <= -0.02 {
                    shorter += 1;
                }
            }
        }
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("law {law} vs none, 4 contingencies")))
            .unwrap_or_else(|| panic!("{text}"));
        assert!(line.contains(&format!("CCT longer in {longer}")), "{line}");
        assert!(line.contains(&format!("shorter in {shorter}")), "{line}");
    }
}

/// `dfl cct --lambda A:B:N`: one bisected CCT per λ, as a table, as a JSON array of
/// `{lambda, lower_s, upper_s}` (each equal to the single-λ search), and as a plot.
#[test]
fn cct_lambda_curve() {
    let base = ["cct", "--op", "II", "--tol", "1e-2", "--max", "1"];
    let svg = tmp("cct_curve.svg");
    let mut args = base.to_vec();
    args.extend([
        "--lambda",
        "0.2:0.8:3",
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let v = json(&dfl(&args));
    let rows = v.as_array().expect("an array for a λ curve");
    assert_eq!(rows.len(), 3);
    for (r, l) in rows.iter().zip([0.2, 0.5, 0.8]) {
        assert!((r["lambda"].as_f64().unwrap() - l).abs() < 1e-12, "{r}");
        let mut one = base.to_vec();
        let ls = format!("{l}");
        one.extend(["--lambda", ls.as_str(), "--json"]);
        let single = json(&dfl(&one));
        assert!(single.is_object(), "single λ keeps the object form");
        assert_eq!(r["lower_s"], single["lower_s"], "λ = {l}");
        assert_eq!(r["upper_s"], single["upper_s"], "λ = {l}");
    }
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let mut args = base.to_vec();
    args.extend(["--lambda", "0.2:0.8:3"]);
    let text = ok(&dfl(&args));
    assert!(text.contains("lambda") && text.contains("0.5000"), "{text}");
    let mut args = base.to_vec();
    args.extend(["--lambda", "0.2:1.5:3"]);
    let o = dfl(&args);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside [0, 1]"));
}

/// `dfl eig --stage pre` needs no `--line` on a case without a fault scenario, and the
/// common rotation's zero eigenvalues have no damping ratio (n/a, JSON null).
#[test]
fn eig_pre_fault_without_line_and_zero_eigenvalue_damping() {
    let p = case_path(KUNDUR);
    let p = p.to_str().unwrap();
    let text = ok(&dfl(&["eig", "--case", p, "--stage", "pre"]));
    assert!(text.contains("pre-fault network (intact)"), "{text}");
    let zero_rows: Vec<&str> = text
        .lines()
        .filter(|l| l.split_whitespace().nth(4) == Some("n/a"))
        .collect();
    assert!(!zero_rows.is_empty(), "{text}");
    assert!(!text.contains("-1.0000"), "{text}");
    let v = json(&dfl(&["eig", "--case", p, "--stage", "pre", "--json"]));
    let ev = v["eigenvalues"].as_array().unwrap();
    let nulls = ev.iter().filter(|e| e["damping_ratio"].is_null()).count();
    assert_eq!(nulls, zero_rows.len(), "{v}");
    for e in ev.iter().filter(|e| e["damping_ratio"].is_null()) {
        let (re, im) = (e["re"].as_f64().unwrap(), e["im"].as_f64().unwrap());
        assert!(re.hypot(im) < 1e-5, "{e}");
    }
}

/// `dfl eig --law` on every controlled case: the pre-fault operating point is the
/// closed-loop equilibrium (Newton needs no iteration), and the common rotation of the
/// machines (the centre-of-inertia laws see none of it) is the double zero eigenvalue,
/// reported with no damping ratio (JSON null). With the shipped designs (`dfl design`,
/// docs/laws.md) every case is stable with every law and every oscillatory mode has at
/// least 5 % damping.
#[test]
fn eig_on_every_controlled_case_with_every_law() {
    for rel in CONTROLLED {
        let p = case_path(rel);
        let p = p.to_str().unwrap();
        for law in ["existing", "alternative", "proposed", "exact"] {
            let text = ok(&dfl(&["eig", "--case", p, "--stage", "pre", "--law", law]));
            assert!(
                text.contains("equilibrium: Newton 0 iterations"),
                "{rel} {law}: {text}"
            );
            let v = json(&dfl(&[
                "eig", "--case", p, "--stage", "pre", "--law", law, "--json",
            ]));
            let ev = v["eigenvalues"].as_array().unwrap();
            let zeros: Vec<_> = ev.iter().filter(|e| e["damping_ratio"].is_null()).collect();
            assert_eq!(zeros.len(), 2, "{rel} {law}: {v}");
            for e in zeros {
                let (re, im) = (e["re"].as_f64().unwrap(), e["im"].as_f64().unwrap());
                assert!(re.hypot(im) < 1e-5, "{e}");
            }
            let rightmost = ev
                .iter()
                .filter(|e| !e["damping_ratio"].is_null())
                .map(|e| e["re"].as_f64().unwrap())
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(rightmost < 0.0, "{rel} {law}: rightmost {rightmost}");
            let least = ev
                .iter()
                .filter(|e| e["im"].as_f64().unwrap() > 1e-3)
                .filter_map(|e| e["damping_ratio"].as_f64())
                .fold(f64::INFINITY, f64::min);
            assert!(least >= 0.05, "{rel} {law}: least damping ratio {least}");
        }
    }
}

/// WSCC 9 two-axis with the proposed law through a long bus fault at bus 5 (cleared at
/// 0.5 s by opening 7-5): with the first step after a limiter restart taken from the step
/// history (a heuristic since taken out), a limiter was released at t = 0.375 s with the
/// law a hair inside E_f,min but the unknown E_f a rounding step outside; its event
/// started on the wrong side, E_f followed the law through the limit unseen and the step
/// size underflowed at t = 0.4549 s. (The arming itself is tested in limiter_restart.rs.)
/// The run must get through the fault with every E_f within its limits.
#[test]
fn wscc9_long_bus_fault_keeps_field_voltages_within_limits() {
    let p = case_path(WSCC9);
    let out = tmp("wscc9_bus5.csv");
    let args = [
        "simulate",
        "--case",
        p.to_str().unwrap(),
        "--fault-bus",
        "5",
        "--t0",
        "0.1",
        "--t1",
        "0.5",
        "--open",
        "7-5",
        "--law",
        "proposed",
        "--tend",
        "0.6",
        "--out",
        out.to_str().unwrap(),
    ];
    ok(&dfl(&args));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cols: Vec<usize> = (0..header.len())
        .filter(|&k| header[k].starts_with("e_f_"))
        .collect();
    assert_eq!(cols.len(), 3, "{header:?}");
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        for &k in &cols {
            lo = lo.min(v[k]);
            hi = hi.max(v[k]);
        }
    }
    // The case's limits: -3 <= E_f <= 6 (runtime/cases/wscc9/lq_controller.toml).
    assert!(lo >= -3.0 - 1e-6 && hi <= 6.0 + 1e-6, "E_f in [{lo}, {hi}]");
}

/// The full IEEE 39 (two-axis machines with their IEEEX1 exciters, IEEEST stabilizers and
/// TGOV1 governors, `ieee39/ieee39_full.toml`): its own AVR + PSS and every law (which
/// replace the exciters and stabilizers and keep the governors) are small-signal stable
/// at the operating point with at least 5 % damping in every oscillatory mode.
#[test]
fn full_ieee39_is_stable_and_damped_under_its_avrs_and_every_law() {
    let p = case_path("ieee39/ieee39_full.toml");
    let p = p.to_str().unwrap();
    for law in ["none", "existing", "alternative", "proposed", "exact"] {
        let v = json(&dfl(&[
            "eig", "--case", p, "--stage", "pre", "--law", law, "--json",
        ]));
        let ev = v["eigenvalues"].as_array().unwrap();
        let rightmost = ev
            .iter()
            .filter(|e| !e["damping_ratio"].is_null())
            .map(|e| e["re"].as_f64().unwrap())
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(rightmost < 0.0, "{law}: rightmost {rightmost}");
        let least = ev
            .iter()
            .filter(|e| e["im"].as_f64().unwrap() > 1e-3)
            .filter_map(|e| e["damping_ratio"].as_f64())
            .fold(f64::INFINITY, f64::min);
        assert!(least >= 0.05, "{law}: least damping ratio {least}");
    }
}
