//! The `dfl` command-line contract: JSON output shapes, the CSV header, exit codes and
//! messages for bad flags, and the embedded default case.

use dfl_runtime::case::Case;
use serde_json::Value;
use std::path::PathBuf;

mod common;
use common::{dfl, stderr, stdout};

/// Run, require exit 0, and parse stdout as exactly one JSON object.
fn dfl_json(args: &[&str]) -> serde_json::Map<String, Value> {
    let o = dfl(args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "dfl {args:?} failed:\n{}",
        stderr(&o)
    );
    let text = stdout(&o);
    // serde_json::from_str rejects trailing non-whitespace: nothing else on stdout.
    let v: Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("dfl {args:?}: stdout is not one JSON value ({e}):\n{text}"));
    match v {
        Value::Object(m) => m,
        other => panic!("dfl {args:?}: expected a JSON object, got {other}"),
    }
}

fn numbers(m: &serde_json::Map<String, Value>, key: &str) -> Vec<f64> {
    let a = m
        .get(key)
        .and_then(Value::as_array)
        .unwrap_or_else(|| panic!("key {key} missing or not an array in {m:?}"));
    a.iter()
        .map(|v| {
            v.as_f64()
                .unwrap_or_else(|| panic!("{key}: non-number {v}"))
        })
        .collect()
}

fn tmp(name: &str) -> PathBuf {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn loadflow_json() {
    let m = dfl_json(&["loadflow", "--op", "II", "--json"]);
    for key in ["delta_deg", "e_q_prime", "e_f", "p_e", "q_e", "v_t"] {
        let v = numbers(&m, key);
        assert_eq!(v.len(), 2, "{key}: {v:?}");
        assert!(v.iter().all(|x| x.is_finite()), "{key}: {v:?}");
    }
    // Seed 4.4, Case II: P_m = 0.3, 0.4 and |V_t| = 0.95 are the load-flow set points.
    let p = numbers(&m, "p_e");
    let vt = numbers(&m, "v_t");
    for (got, want) in p.iter().zip([0.3, 0.4]) {
        assert!((got - want).abs() < 1e-6, "P_e {got} vs P_m {want}");
    }
    for got in vt {
        assert!((got - 0.95).abs() < 1e-6, "|V_t| {got}");
    }
}

#[test]
fn simulate_json_and_csv() {
    let m = dfl_json(&[
        "simulate", "--op", "II", "--lambda", "0.005", "--t1", "0.64", "--json",
    ]);
    for key in [
        "stable",
        "max_separation_deg",
        "delta0_deg",
        "delta_post_deg",
        "final_deg",
        "steps",
    ] {
        assert!(m.contains_key(key), "simulate --json lacks {key}: {m:?}");
    }
    assert_eq!(
        m["stable"],
        Value::Bool(true),
        "seed: stable at t1 = 0.64 s"
    );
    assert!(m["max_separation_deg"].as_f64().unwrap() <= 180.0);
    assert!(m["steps"].as_u64().unwrap() > 0);
    for key in ["delta0_deg", "delta_post_deg", "final_deg"] {
        assert_eq!(numbers(&m, key).len(), 2, "{key}");
    }

    let f = tmp("one-axis.csv");
    let o = dfl(&[
        "simulate",
        "--op",
        "II",
        "--lambda",
        "0.005",
        "--t1",
        "0.64",
        "--out",
        f.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&f).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,delta_1_deg,delta_2_deg,omega_1,omega_2,e_q_prime_1,e_q_prime_2,e_f_1,e_f_2,p_e_1,p_e_2,p_m_1,p_m_2"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 501);
    for r in &rows {
        let v: Vec<f64> = r.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 13);
    }

    let f2 = tmp("two-axis.csv");
    let o = dfl(&[
        "simulate",
        "--op",
        "II",
        "--lambda",
        "0.005",
        "--t1",
        "0.64",
        "--plant",
        "two-axis",
        "--out",
        f2.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&f2).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "t,delta_1_deg,delta_2_deg,omega_1,omega_2,e_q_prime_1,e_q_prime_2,e_f_1,e_f_2,p_e_1,p_e_2,p_m_1,p_m_2,e_d_prime_1,e_d_prime_2"
    );
}

#[test]
fn cct_json() {
    let m = dfl_json(&[
        "cct", "--op", "II", "--lambda", "0.005", "--tol", "1e-3", "--max", "1", "--json",
    ]);
    let lo = m["lower_s"].as_f64().expect("lower_s is a number");
    let hi = m["upper_s"].as_f64().expect("upper_s is a number");
    assert!(lo < hi && hi - lo <= 1e-3 + 1e-12, "[{lo}, {hi}]");
    // Seed: stable at 0.64 s, unstable at 0.66 s.
    assert!(lo >= 0.64 && hi <= 0.66, "[{lo}, {hi}]");
}

#[test]
fn lq_json() {
    for args in [
        &["lq", "--machine", "1", "--json"][..],
        &["lq", "--machine", "1", "--q", "500,10,1", "--json"][..],
    ] {
        let m = dfl_json(args);
        let k = numbers(&m, "k");
        assert_eq!(k.len(), 3, "{args:?}: k = {k:?}");
        let ev = m["eigenvalues"].as_array().expect("eigenvalues array");
        assert_eq!(ev.len(), 3);
        for e in ev {
            let p = e.as_array().expect("[re, im]");
            assert_eq!(p.len(), 2);
            assert!(
                p[0].as_f64().unwrap() < 0.0,
                "{args:?}: eigenvalue {e} not in the LHP"
            );
        }
    }
    // Case gains are the seed's table.
    let m = dfl_json(&["lq", "--machine", "1", "--json"]);
    let k = numbers(&m, "k");
    for (got, want) in k.iter().zip([-22.3607, -7.8317, 55.4999]) {
        assert!((got - want).abs() < 1e-9, "gain {got} vs seed {want}");
    }
}

fn expect_bad(args: &[&str], names: Option<&str>) {
    let o = dfl(args);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "dfl {args:?}: expected exit 2, got {:?}\nstderr: {err}",
        o.status.code()
    );
    if let Some(flag) = names {
        assert!(
            err.contains(flag),
            "dfl {args:?}: stderr does not name {flag}:\n{err}"
        );
    }
}

#[test]
fn bad_flags_exit_2_and_name_the_flag() {
    let base = ["simulate", "--op", "II", "--lambda", "0.005"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(extra);
        v
    };
    expect_bad(&with(&["--t1", "0.05"]), Some("--t1"));
    expect_bad(&with(&["--t1", "0.6", "--t2", "0.5"]), Some("--t2"));
    expect_bad(&with(&["--t2", "0.5", "--t1", "0.6"]), Some("--t2"));
    expect_bad(&with(&["--t1", "0.6", "--law", "bogus"]), Some("bogus"));
    expect_bad(
        &[
            "simulate", "--op", "III", "--lambda", "0.005", "--t1", "0.6",
        ],
        Some("--op"),
    );
    expect_bad(&["loadflow", "--op", "III"], Some("--op"));
    expect_bad(&["cct", "--op", "III", "--lambda", "0.005"], Some("--op"));
    expect_bad(
        &["simulate", "--op", "II", "--lambda", "1.5", "--t1", "0.6"],
        Some("--lambda"),
    );
    expect_bad(&["lq", "--machine", "3"], Some("--machine"));
    expect_bad(&["lq", "--machine", "1", "--q", "1,2"], Some("--q"));
    // Missing required flag: clap's usage error, also exit 2.
    expect_bad(
        &["simulate", "--op", "II", "--lambda", "0.005"],
        Some("--t1"),
    );
}

#[test]
fn case_print_default_round_trips() {
    let o = dfl(&["case", "--print-default"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    let parsed = Case::from_toml_str(&text).expect("printed default case parses");
    parsed.validate().expect("printed default case validates");
    assert_eq!(parsed, Case::default_study());

    // And the printed file is accepted back through --case.
    let f = tmp("study.toml");
    std::fs::write(&f, &text).unwrap();
    let o = dfl(&["case", "--case", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn bench_json_shape() {
    let m = dfl_json(&["bench", "--scenario", "study", "--repeat", "3", "--json"]);
    for k in [
        "median_us",
        "min_us",
        "max_us",
        "steps",
        "rhs_evals",
        "jacobian_evals",
        "lu_factorizations",
        "max_dev_deg",
        "median_full_us",
    ] {
        let v = m[k].as_f64().unwrap_or_else(|| panic!("{k} is a number"));
        assert!(v.is_finite() && v >= 0.0, "{k} = {v}");
    }
    assert!(m["min_us"].as_f64() <= m["median_us"].as_f64());
    assert!(m["median_us"].as_f64() <= m["max_us"].as_f64());
    assert!(m["steps"].as_u64().unwrap() > 0);
    assert!(m["max_dev_deg"].as_f64().unwrap() < 0.01);
    let o = dfl(&["bench", "--repeat", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn method_flag_selects_the_integrator() {
    let base = [
        "simulate", "--op", "II", "--lambda", "0.005", "--t1", "0.64", "--json",
    ];
    let radau = dfl_json(&base);
    assert_eq!(radau["method"], "radau5", "the default method");
    for method in ["rodas5p", "bdf"] {
        let mut args = base.to_vec();
        args.extend(["--method", method]);
        let run = dfl_json(&args);
        assert_eq!(run["method"], method);
        assert_eq!(
            run["stable"],
            Value::Bool(true),
            "seed: stable at t1 = 0.64 s"
        );
        let (a, b) = (numbers(&radau, "final_deg"), numbers(&run, "final_deg"));
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() < 0.01,
                "{method}: final angles {a:?} vs {b:?}"
            );
        }
        let m = dfl_json(&[
            "bench",
            "--scenario",
            "study",
            "--method",
            method,
            "--repeat",
            "2",
            "--json",
        ]);
        assert_eq!(m["method"], method);
        assert!(m["max_dev_deg"].as_f64().unwrap() < 0.01);
        let m = dfl_json(&[
            "cct", "--op", "II", "--lambda", "0.005", "--tol", "1e-2", "--max", "1", "--method",
            method, "--json",
        ]);
        let (lo, hi) = (
            m["lower_s"].as_f64().unwrap(),
            m["upper_s"].as_f64().unwrap(),
        );
        assert!(
            lo < 0.66 && hi > 0.64,
            "{method}: seed bracket 0.64..0.66 s: [{lo}, {hi}]"
        );
    }
    expect_bad(
        &[
            "simulate", "--op", "II", "--lambda", "0.005", "--t1", "0.6", "--method", "ode15s",
        ],
        Some("ode15s"),
    );
}

/// `dfl case --synthetic N --topology grid|random`: the grid case is the library's, the
/// default topology is random (unchanged output), and `--topology` needs `--synthetic`.
#[test]
fn synthetic_topology_flag() {
    use dfl_runtime::synthetic::{Topology, synthetic_case_with, synthetic_toml};
    let grid = dfl(&["case", "--synthetic", "12", "--topology", "grid"]);
    assert_eq!(grid.status.code(), Some(0), "{}", stderr(&grid));
    let text = stdout(&grid);
    assert!(text.starts_with(
        "# Synthetic case generated by `dfl case --synthetic 12 --seed 1 --topology grid`"
    ));
    assert_eq!(
        Case::from_toml_str(&text).unwrap(),
        synthetic_case_with(12, 1, Topology::Grid)
    );
    let default = dfl(&["case", "--synthetic", "12"]);
    assert_eq!(stdout(&default), synthetic_toml(12, 1).unwrap());
    let random = dfl(&["case", "--synthetic", "12", "--topology", "random"]);
    assert_eq!(stdout(&random), stdout(&default));
    let bad = dfl(&["case", "--topology", "grid"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    assert!(stderr(&bad).contains("--synthetic"), "{}", stderr(&bad));
    let bad = dfl(&["case", "--synthetic", "12", "--topology", "ring"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("ring"), "{}", stderr(&bad));
}
