//! The case's exciters, governors and stabilizers on the command line: `dfl simulate` on
//! the shipped IEEE 14 runs them (E_fd, P_m and `--states all` columns, at rest until a
//! late disturbance), `--json` names the machines and what drives each field and each
//! mechanical power, a law keeps the case's governors, a bad hand edit of a component names the
//! file, line and field, and `dfl cct` runs the components.

use serde_json::Value;
use std::path::PathBuf;

mod common;
use common::{dfl, stderr, stdout};

fn ieee14() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases/ieee14/ieee14.toml")
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfl-components-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

const MACHINES: [&str; 5] = ["G1", "G2", "G3", "G6", "G8"];

#[test]
fn simulate_runs_the_shipped_components_at_rest() {
    let out = tmp("ieee14.csv");
    let case = ieee14();
    // A bus fault at t = 1.9 s: the rows before it are the undisturbed operating point.
    let o = dfl(&[
        "simulate",
        "--case",
        &case,
        "--fault-bus",
        "4",
        "--t0",
        "1.9",
        "--t1",
        "1.95",
        "--tend",
        "2",
        "--out-step",
        "0.1",
        "--states",
        "all",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["stable"], true);
    let names: Vec<&str> = v["machines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(names, MACHINES);
    let drives: Vec<&str> = v["field_drive"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(
        drives,
        [
            "exciter esst3a",
            "exciter exst1",
            "exciter esst3a",
            "exciter esst3a",
            "exciter esst3a"
        ]
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    for i in 1..=5 {
        col(&format!("e_f_{i}"));
        col(&format!("p_m_{i}"));
    }
    // Component unknowns, by variable and machine number: G1's TGOV1 output and ESST3A
    // field voltage, G2's EXST1 regulator.
    let (p_mech, e_fd) = (col("p_mech_1"), col("e_fd_1"));
    col("v_r_2");
    // G1's governor output (machine base, 100 MVA = the system base) is its P_m, the
    // exciter's output its E_fd.
    let r0 = &rows[0];
    assert!((r0[p_mech] - r0[col("p_m_1")]).abs() < 1e-9, "{r0:?}");
    assert!((r0[e_fd] - r0[col("e_f_1")]).abs() < 1e-9, "{r0:?}");
    assert!(r0[col("e_f_1")] > 1.0, "E_fd of G1 {}", r0[col("e_f_1")]);
    // At rest until the fault: no column moves.
    let t = col("t");
    let mut drift = 0.0_f64;
    for r in rows.iter().filter(|r| r[t] < 1.85) {
        for (c, h) in header.iter().enumerate() {
            if *h != "t" {
                let scale = if h.ends_with("_deg") {
                    1f64.to_radians()
                } else {
                    1.0
                };
                drift = drift.max(((r[c] - r0[c]) * scale).abs());
            }
        }
    }
    assert!(drift < 1e-7, "drift {drift:e} before the fault");
    assert!(rows.iter().filter(|r| r[t] < 1.85).count() >= 18);
    // Without --json: what drives each field, on stderr.
    let o = dfl(&[
        "simulate",
        "--case",
        &case,
        "--fault-bus",
        "4",
        "--t0",
        "0.5",
        "--t1",
        "0.55",
        "--tend",
        "0.6",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("field voltage: G1: exciter esst3a, G2: exciter exst1"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn loadflow_and_simulate_json_name_the_machines() {
    let o = dfl(&["loadflow", "--case", &ieee14(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let names: Vec<&str> = v["machines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(names, MACHINES);
    assert_eq!(v["e_f"].as_array().unwrap().len(), 5);
    // The study case: no components, a law drives every field.
    let o = dfl(&[
        "simulate", "--op", "II", "--lambda", "0.5", "--t1", "0.2", "--tend", "0.5", "--law",
        "proposed", "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["machines"].as_array().unwrap().len(), 2, "{v}");
    assert_eq!(v["field_drive"][0], "law proposed", "{v}");
    let o = dfl(&[
        "simulate", "--op", "II", "--lambda", "0.5", "--t1", "0.2", "--tend", "0.5", "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["field_drive"][1], "constant", "{v}");
}

#[test]
fn a_law_keeps_the_case_governors() {
    // Kundur's full case on two-axis machines: each law replaces the EXDC2 exciters and
    // reads the TGOV1 governors' P_m.
    let kundur = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml");
    let kundur = kundur.to_str().unwrap();
    let csv = tmp("law-governor.csv");
    let fault = [
        "--fault-bus",
        "7",
        "--t0",
        "0.5",
        "--t1",
        "0.6",
        "--tend",
        "3",
    ];
    let mut args = vec![
        "simulate", "--case", kundur, "--plant", "two-axis", "--law", "proposed", "--json", "--out",
    ];
    args.push(csv.to_str().unwrap());
    args.extend(fault);
    let o = dfl(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["stable"], true, "{v}");
    for k in 0..4 {
        assert_eq!(v["field_drive"][k], "law proposed", "{v}");
        assert_eq!(v["mechanical_drive"][k], "governor tgov1", "{v}");
    }
    let (header, rows) = common::read_csv(&csv);
    for k in 1..=4 {
        let c = common::col(&header, &format!("p_m_{k}"));
        let (lo, hi) = rows
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, r| {
                (a.0.min(r[c]), a.1.max(r[c]))
            });
        assert!(
            hi - lo > 1e-3,
            "G{k}: the governor's P_m stays at {lo}..{hi}"
        );
    }
    // Without --json the drives are on stderr.
    let mut args = vec![
        "simulate",
        "--case",
        kundur,
        "--plant",
        "two-axis",
        "--law",
        "alternative",
    ];
    args.extend(fault);
    let o = dfl(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("field voltage: G1: law alternative")
            && e.contains("mechanical power: G1: governor tgov1"),
        "{e}"
    );
    // GENROU has no law yet: refused naming the machine and the model.
    let mut args = vec!["simulate", "--case", kundur, "--law", "proposed"];
    args.extend(fault);
    let o = dfl(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("machine G1 (genrou model)"),
        "{}",
        stderr(&o)
    );
}

/// Components run in both network forms: `--network unreduced` on the full IEEE 14
/// gives the reduced form's run (to about the default tolerance) and names its field
/// drives the same way.
#[test]
fn components_run_in_the_unreduced_network_form_too() {
    let run = |form: &str| {
        let o = dfl(&[
            "simulate",
            "--case",
            &ieee14(),
            "--network",
            form,
            "--fault-bus",
            "4",
            "--t0",
            "0.5",
            "--t1",
            "0.55",
            "--tend",
            "2",
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let a = run("reduced");
    let b = run("unreduced");
    let sep = |v: &serde_json::Value| v["max_separation_deg"].as_f64().unwrap();
    assert!(sep(&a) > 1.0, "{a}");
    assert!((sep(&a) - sep(&b)).abs() < 1e-2, "{a}\n{b}");
    assert_eq!(a["field_drive"], b["field_drive"]);
    assert!(
        a["field_drive"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d.as_str().unwrap().starts_with("exciter ")),
        "{a}"
    );
}

#[test]
fn a_bad_component_edit_names_file_line_and_field() {
    let text = std::fs::read_to_string(ieee14()).unwrap();
    let edited = text.replacen("k_a = 20.0", "k_a = -20.0", 1);
    let line = edited.lines().position(|l| l == "k_a = -20.0").unwrap() + 1;
    let f = tmp("edited.toml");
    std::fs::write(&f, edited).unwrap();
    let o = dfl(&[
        "simulate",
        "--case",
        f.to_str().unwrap(),
        "--fault-bus",
        "4",
        "--t1",
        "0.2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "edited.toml:{line}: machines[0].exciter.k_a = -20: machine G1 exciter esst3a: must be positive"
        )),
        "{e}"
    );
    // An unknown model lists the known ones.
    let edited = text.replacen("model = \"tgov1\"", "model = \"tgov9\"", 1);
    std::fs::write(&f, edited).unwrap();
    let o = dfl(&["case", "--case", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("machines[0].governor.model = \"tgov9\": machine G1 governor: unknown model (known governors: ")
            && e.contains("tgov1")
            && e.contains("hygov"),
        "{e}"
    );
}

/// `dfl cct` runs the case's components: on Kundur's full models (EXDC2, TGOV1), the
/// bisected bracket of a bus-7 fault from t = 1 s is tight, `dfl simulate` is stable when
/// the fault clears at its lower end and unstable at its upper end, and the components
/// change the answer (the same network with constant field voltage and mechanical power,
/// `--no-components`, gives another critical time).
#[test]
fn cct_runs_the_case_components() {
    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases/kundur/kundur_full.toml")
        .display()
        .to_string();
    let fault = [
        "--fault-bus",
        "7",
        "--x-f",
        "1e-4",
        "--t0",
        "1.0",
        "--tend",
        "5",
    ];
    let cct = |case: &str| -> (f64, f64) {
        let mut args = vec!["cct", "--case", case, "--json"];
        args.extend(fault);
        let v: Value = serde_json::from_str(&stdout(&dfl(&args))).unwrap();
        (
            v["lower_s"].as_f64().unwrap(),
            v["upper_s"].as_f64().unwrap(),
        )
    };
    let (lo, hi) = cct(&case);
    assert!(lo < hi && hi - lo < 1e-3, "bracket [{lo}, {hi}]");
    assert!(lo > 1.1 && hi < 3.0, "critical clearing at [{lo}, {hi}] s");
    for (t1, stable) in [(lo, true), (hi, false)] {
        let t1 = t1.to_string();
        let mut args = vec!["simulate", "--case", &case, "--json", "--t1", &t1];
        args.extend(fault);
        let v: Value = serde_json::from_str(&stdout(&dfl(&args))).unwrap();
        assert_eq!(v["stable"], stable, "clearing at {t1} s");
    }
    // The same files without the components.
    let bare = tmp("kundur_bare.toml");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur");
    let (raw, dyr) = (dir.join("kundur.raw"), dir.join("kundur_full.dyr"));
    dfl(&[
        "case",
        "import",
        raw.to_str().unwrap(),
        "--dyr",
        dyr.to_str().unwrap(),
        "--no-components",
        "--out",
        bare.to_str().unwrap(),
    ]);
    let (lo_bare, hi_bare) = cct(bare.to_str().unwrap());
    assert!(
        (lo_bare - lo).abs() > 1e-3,
        "components: [{lo}, {hi}]; none: [{lo_bare}, {hi_bare}]"
    );
}

#[test]
fn screen_of_a_terminal_fault_holds_the_field_and_finds_the_cct() {
    // IEEE 14's G2 sits on bus 2: a bolted fault there shorts its terminals, where the
    // network's input gain of its law vanishes and the synthesized law cannot be solved
    // for E_f. The plant holds G2's field through the fault (the law's domain), so every
    // search finds its CCT; the case's own exciters (whose voltage transducers read
    // |V_t| = 0 there) ride through the same faults. (A search that fails is a row with
    // its message: `general_transient.rs`.)
    let ctl = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee14/lq_controller.toml");
    let o = dfl(&[
        "screen",
        "--case",
        &ieee14(),
        "--controller",
        ctl.to_str().unwrap(),
        "--laws",
        "none,exact",
        "--branches",
        "1-2",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 4, "{v}");
    for r in rows {
        assert!(r["error"].is_null(), "{r}");
        assert!(r["lower_s"].is_number(), "{r}");
    }
}
