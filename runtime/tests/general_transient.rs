//! Transients on the shipped general cases (slack machine, no infinite bus): bus faults
//! cleared by opening a line, the CCT search, angles relative to the centre of inertia,
//! islanding and the law checks.

use dfl_runtime::case::Case;
use dfl_runtime::scenario::coi_weights;
use std::path::PathBuf;
use std::process::{Command, Output};

fn case_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(name)
        .join(format!("{name}.toml"))
}

fn dfl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
        .output()
        .expect("run dfl")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "dfl failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfl-general-transient-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The CSV table: header and rows.
fn read_csv(p: &PathBuf) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// `dfl simulate` of a bus fault cleared by opening a line, no `--op` (one operating
/// point), classical machines, no control: the CSV's angle columns are in machine order
/// and relative to the centre of inertia (inertia-weighted sum zero at every point).
fn bus_fault_run(case: &str, bus: &str, open: &str, n: usize) -> serde_json::Value {
    let path = case_path(case);
    let out = tmp(&format!("{case}.csv"));
    let v = json(&dfl(&[
        "simulate",
        "--case",
        path.to_str().unwrap(),
        "--fault-bus",
        bus,
        "--t0",
        "0.1",
        "--t1",
        "0.15",
        "--open",
        open,
        "--tend",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    let (header, rows) = read_csv(&out);
    assert_eq!(header[0], "t");
    for i in 1..=n {
        assert_eq!(header[i], format!("delta_{i}_deg"));
        assert_eq!(header[n + i], format!("omega_{i}"));
    }
    assert!(rows.len() >= 300, "{} rows", rows.len());
    let w = coi_weights(&Case::load(&path).unwrap());
    assert_eq!(w.len(), n);
    for r in &rows {
        let s: f64 = (0..n).map(|i| w[i] * r[1 + i]).sum();
        assert!(
            s.abs() < 1e-9,
            "t = {}: sum H_i delta_i / sum H = {s}",
            r[0]
        );
    }
    // The pre-fault and post-fault equilibria are reported in the same frame.
    for key in ["delta0_deg", "delta_post_deg", "final_deg"] {
        let d: Vec<f64> = v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let s: f64 = d.iter().zip(&w).map(|(d, w)| d * w).sum();
        assert!(s.abs() < 1e-9, "{key}: weighted sum {s}");
    }
    v
}

#[test]
fn wscc9_bus_fault_cleared_by_opening_a_line() {
    let v = bus_fault_run("wscc9", "7", "7-5", 3);
    assert_eq!(v["stable"], true, "{v}");
    // A real swing: the machines separate during and after the fault.
    assert!(v["max_separation_deg"].as_f64().unwrap() > 20.0, "{v}");
}

#[test]
fn ieee39_bus_fault_cleared_by_opening_a_line() {
    let v = bus_fault_run("ieee39", "16", "16-17", 10);
    assert!(v["max_separation_deg"].as_f64().unwrap() > 10.0, "{v}");
}

#[test]
fn wscc9_angle_ref_machine_column_is_zero() {
    let path = case_path("wscc9");
    let out = tmp("wscc9_ref.csv");
    let o = dfl(&[
        "simulate",
        "--case",
        path.to_str().unwrap(),
        "--fault-bus",
        "7",
        "--t0",
        "0.1",
        "--t1",
        "0.15",
        "--open",
        "7-5",
        "--tend",
        "1",
        "--angle-ref",
        "G2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = read_csv(&out);
    assert!(rows.iter().all(|r| r[2] == 0.0));
    assert!(rows.iter().any(|r| r[1].abs() > 1.0));
}

/// `dfl cct` with the bus-fault flags: a bracket whose width is the tolerance, stable
/// below and unstable above (checked by simulating both ends); `upper_s` null when stable
/// to `--max`.
#[test]
fn wscc9_cct_of_a_bus_fault_brackets_the_stability_boundary() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let base = [
        "--case",
        p,
        "--fault-bus",
        "7",
        "--open",
        "7-5",
        "--t0",
        "0.1",
        "--tend",
        "3",
    ];
    let mut args = vec!["cct", "--json", "--tol", "1e-3"];
    args.extend_from_slice(&base);
    let b = json(&dfl(&args));
    let lo = b["lower_s"].as_f64().expect("lower_s");
    let hi = b["upper_s"].as_f64().expect("upper_s");
    assert!(lo > 0.1 && hi > lo && hi - lo <= 1e-3 + 1e-12, "{b}");
    // The default scan checked 8 clearing times below the bracket, all stable.
    assert_eq!(b["scan"], 8, "{b}");
    assert!(b["non_monotone"].is_null(), "{b}");
    let scanned = b["simulations"].as_u64().unwrap();
    let mut args = vec!["cct", "--json", "--tol", "1e-3", "--scan", "0"];
    args.extend_from_slice(&base);
    let b0 = json(&dfl(&args));
    assert_eq!(
        (b0["lower_s"].clone(), b0["upper_s"].clone()),
        (b["lower_s"].clone(), b["upper_s"].clone()),
        "{b0}"
    );
    assert_eq!(b0["simulations"].as_u64().unwrap() + 8, scanned, "{b0} {b}");
    for (t1, stable) in [(lo, true), (hi, false)] {
        let t = t1.to_string();
        let mut a = vec!["simulate", "--json", "--t1", &t];
        a.extend_from_slice(&base);
        let v = json(&dfl(&a));
        assert_eq!(v["stable"], stable, "t1 = {t1}: {v}");
    }
    let mut args = vec!["cct", "--json", "--max", "0.02", "--tol", "1e-3"];
    args.extend_from_slice(&base);
    let b = json(&dfl(&args));
    assert!(b["upper_s"].is_null(), "{b}");
    assert!(b["lower_s"].as_f64().is_some(), "{b}");
}

/// Opening the transformer of G1 islands its bus: an input error naming the islands,
/// exit code 2, no panic and no output file.
#[test]
fn islanding_event_is_an_input_error() {
    let path = case_path("wscc9");
    let out = tmp("island.csv");
    let o = dfl(&[
        "simulate",
        "--case",
        path.to_str().unwrap(),
        "--fault-bus",
        "4",
        "--t0",
        "0.1",
        "--t1",
        "0.15",
        "--open",
        "4-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("splits into 2 islands at t = 0.15 s"), "{e}");
    assert!(e.contains("[1]"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists());
}

/// `--law none` needs no controller gains (the shipped cases have none); a law does and
/// says which table is missing.
#[test]
fn law_none_needs_no_gains_and_a_law_names_the_missing_table() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let common = [
        "simulate",
        "--case",
        p,
        "--fault-bus",
        "7",
        "--t0",
        "0.1",
        "--t1",
        "0.15",
        "--open",
        "7-5",
        "--tend",
        "1",
        "--plant",
        "one-axis",
    ];
    let mut a = common.to_vec();
    a.extend_from_slice(&["--law", "none"]);
    let o = dfl(&a);
    // The imported classical data may lack one-axis parameters; whatever the outcome it
    // must not be the missing-gains error.
    assert!(
        !stderr(&o).contains("controller.machines"),
        "{}",
        stderr(&o)
    );
    let o = dfl(&[
        "simulate",
        "--case",
        p,
        "--fault-bus",
        "7",
        "--t0",
        "0.1",
        "--t1",
        "0.15",
        "--tend",
        "1",
        "--law",
        "none",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut a = common.to_vec();
    a.extend_from_slice(&["--law", "proposed"]);
    let o = dfl(&a);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("law proposed needs gains: controller.machines has no entry for machine G1"),
        "{e}"
    );
}

/// A case's `[[disturbances]]` entry run by name: a line fault, the line opened and
/// reclosed; a CCT of it is refused (its times are fixed).
#[test]
fn case_disturbance_by_name() {
    let mut text = std::fs::read_to_string(case_path("wscc9")).unwrap();
    text.push_str(
        r#"
[[disturbances]]
name = "reclose"
events = [
  { kind = "line-fault", t_s = 0.1, line = "7-5", lambda = 0.5 },
  { kind = "open", t_s = 0.2, branches = ["7-5"] },
  { kind = "close", t_s = 0.6, branches = ["7-5"] },
]
"#,
    );
    let p = tmp("wscc9_dist.toml");
    std::fs::write(&p, text).unwrap();
    let ps = p.to_str().unwrap();
    let v = json(&dfl(&[
        "simulate",
        "--case",
        ps,
        "--disturbance",
        "reclose",
        "--tend",
        "2",
        "--json",
    ]));
    // Reclosed: the final network is the intact one, so the post-fault equilibrium is
    // the pre-fault one.
    assert_eq!(v["delta0_deg"], v["delta_post_deg"], "{v}");
    assert!(v["max_separation_deg"].as_f64().unwrap() > 20.0, "{v}");
    let o = dfl(&["cct", "--case", ps, "--disturbance", "reclose"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--disturbance reclose: a CCT search varies the clearing time"),
        "{}",
        stderr(&o)
    );
    let o = dfl(&["simulate", "--case", ps, "--disturbance", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("disturbances: reclose"),
        "{}",
        stderr(&o)
    );
}

/// `dfl screen` on WSCC 9: one object per branch end (law none), the generator
/// transformers reported as islanding (no numbers), and each CCT the one `dfl cct` finds
/// for the same fault with the same search settings.
#[test]
fn wscc9_screen_line_ends() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let svg = tmp("screen.svg");
    let csv = tmp("screen.csv");
    let o = dfl(&[
        "screen",
        "--case",
        p,
        "--laws",
        "none",
        "--json",
        "--plot",
        svg.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let (h, rows_csv) = {
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut l = text.lines();
        let h = l.next().unwrap().to_string();
        (h, l.count())
    };
    assert_eq!(
        h,
        "branch,end_bus,law,lower_s,upper_s,islands,failure,error"
    );
    assert_eq!(rows_csv, 18);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2 * 9, "{v}");
    for r in rows {
        let b = r["branch"].as_str().unwrap();
        let islands = r["islands"].as_bool().unwrap();
        // The three generator step-up transformers island their machine.
        assert_eq!(islands, ["4-1", "2-7", "9-3"].contains(&b), "{r}");
        if islands {
            assert!(r["lower_s"].is_null() && r["upper_s"].is_null(), "{r}");
        }
    }
    // Ranked by the uncontrolled CCT: the shortest first.
    let first = &rows[0];
    assert_eq!(first["branch"], "7-5");
    assert_eq!(first["end_bus"], "7");
    let lo = first["lower_s"].as_f64().unwrap();
    let hi = first["upper_s"].as_f64().unwrap();
    let b = json(&dfl(&[
        "cct",
        "--case",
        p,
        "--fault-bus",
        "7",
        "--open",
        "7-5",
        "--t0",
        "0.1",
        "--tol",
        "1e-3",
        "--max",
        "1",
        "--json",
    ]));
    assert!(
        (b["lower_s"].as_f64().unwrap() - lo).abs() < 1e-12,
        "{b} vs {first}"
    );
    assert!(
        (b["upper_s"].as_f64().unwrap() - hi).abs() < 1e-12,
        "{b} vs {first}"
    );
}

/// `dfl screen --scan N`: the same CCTs where stability is monotone (WSCC 9 without
/// control), the scan's fields in the JSON and the CSV, and the scan in the record's name.
#[test]
fn wscc9_screen_with_a_scan() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let csv = tmp("screen_scan.csv");
    let plain = json(&dfl(&[
        "screen",
        "--case",
        p,
        "--branches",
        "7-5,8-9",
        "--json",
    ]));
    let o = dfl(&[
        "screen",
        "--case",
        p,
        "--branches",
        "7-5,8-9",
        "--scan",
        "4",
        "--json",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let scanned: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (a, b) = (plain.as_array().unwrap(), scanned.as_array().unwrap());
    assert_eq!(a.len(), 4, "{plain}");
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!(x.get("non_monotone").is_none(), "{x}");
        assert!(y["non_monotone"].is_null(), "{y}");
        for k in ["branch", "end_bus", "lower_s", "upper_s"] {
            assert_eq!(x[k], y[k], "{k}: {x} vs {y}");
        }
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "branch,end_bus,law,lower_s,upper_s,islands,failure,error,non_monotone_unstable_s,non_monotone_stable_s"
    );
    assert!(text.lines().skip(1).all(|l| l.ends_with(",,")), "{text}");
}

/// WSCC 9 with a radial load bus `10` behind line `9-10` and a second circuit of `8-9`
/// written as its own branch `8-9#2`.
fn wscc9_radial() -> PathBuf {
    let text = std::fs::read_to_string(case_path("wscc9")).unwrap();
    let i = text.find("[[lines]]").unwrap();
    let j = text.find("[[loads]]").unwrap();
    let case = format!(
        "{}[[buses]]\nname = \"10\"\nkind = \"ht\"\nbase_kv = 230.0\n\n{}\
         [[lines]]\nname = \"9-10\"\nfrom = \"9\"\nto = \"10\"\nx_pu = 0.05\nr_pu = 0.005\ncircuits = 1\n\n\
         [[lines]]\nname = \"8-9#2\"\nfrom = \"8\"\nto = \"9\"\nx_pu = 0.1008\nr_pu = 0.0119\nb_shunt_pu = 0.209\ncircuits = 1\n\n\
         [[loads]]\nbus = \"10\"\np_pu = 0.1\nq_pu = 0.02\nmodel = \"power\"\n\n{}",
        &text[..i],
        &text[i..j],
        &text[j..]
    );
    let p = tmp("wscc9_radial.toml");
    std::fs::write(&p, case).unwrap();
    p
}

#[test]
fn screen_survives_contingencies_without_a_post_fault_solution() {
    let p = wscc9_radial();
    let p = p.to_str().unwrap();
    // Opening 9-10 leaves bus 10 (a load) without a source: no post-fault equilibrium.
    // The screen reports it as its row and goes on; a named circuit from the other end
    // (9-8: both circuits of 8-9) is screened as well.
    let o = dfl(&["screen", "--case", p, "--branches", "9-10,9-8", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    let rows = v.as_array().unwrap();
    let branches: Vec<&str> = rows.iter().map(|r| r["branch"].as_str().unwrap()).collect();
    assert_eq!(rows.len(), 6, "two ends of 9-10, 8-9 and 8-9#2: {v}");
    assert!(
        branches.contains(&"8-9") && branches.contains(&"8-9#2"),
        "{v}"
    );
    for r in rows {
        if r["branch"] == "9-10" {
            assert_eq!(r["failure"], "no solution", "{r}");
            assert!(
                r["error"]
                    .as_str()
                    .unwrap()
                    .contains("bus `10` is not connected"),
                "{r}"
            );
        } else {
            assert!(
                r["failure"].is_null() && r["lower_s"].as_f64().is_some(),
                "{r}"
            );
        }
    }
    // An unknown name lists the nearest existing ones.
    let o = dfl(&["screen", "--case", p, "--branches", "9-11"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nearest: 9-10"), "{}", stderr(&o));
}

#[test]
fn a_line_name_opens_all_its_circuits_from_either_end() {
    let p = wscc9_radial();
    let p = p.to_str().unwrap();
    let case = Case::load(p).unwrap();
    let all = case.branch_refs("8-9");
    assert_eq!(all.len(), 1, "the exact name is that branch only: {all:?}");
    let both = case.branch_refs("9-8");
    assert_eq!(
        both.len(),
        2,
        "from the other end: every circuit of 8-9: {both:?}"
    );
    assert!(case.branch_refs("9-11").is_empty());
    // Opening 9-8 with a fault at 8 is the same run as opening both by name.
    let run = |open: &str| {
        json(&dfl(&[
            "simulate",
            "--case",
            p,
            "--fault-bus",
            "8",
            "--open",
            open,
            "--t1",
            "0.2",
            "--tend",
            "1",
            "--json",
        ]))
    };
    let a = run("9-8");
    let b = run("8-9,8-9#2");
    assert_eq!(a["final_deg"], b["final_deg"]);
    assert_ne!(a["final_deg"], run("8-9")["final_deg"]);
}

#[test]
fn screen_takes_a_fault_impedance() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let cct = |extra: &[&str]| {
        let mut args = vec!["screen", "--case", p, "--branches", "8-9", "--json"];
        args.extend(extra);
        let v = json(&dfl(&args));
        v[0]["lower_s"].as_f64().unwrap()
    };
    let bolted = cct(&[]);
    let through = cct(&["--r-f", "0.0", "--x-f", "0.05"]);
    assert!(
        through > bolted,
        "a fault through 0.05 p.u. is cleared later: {through} vs {bolted}"
    );
    let o = dfl(&["screen", "--case", p, "--r-f=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--r-f -1"), "{}", stderr(&o));
}

/// `dfl screen --top K`: every contingency run once at a fixed clearing time and ranked,
/// CCTs for the worst K only. Checked against the full screen's own bisection (a
/// contingency unstable at the ranking time has its CCT before it, a stable one after)
/// and against `dfl simulate` of the same fault.
#[test]
fn ranking_screen_searches_the_worst_only() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let full = json(&dfl(&["screen", "--case", p, "--json"]));
    let full = full.as_array().unwrap();
    let key = |r: &serde_json::Value| {
        (
            r["branch"].as_str().unwrap().to_string(),
            r["end_bus"].as_str().unwrap().to_string(),
        )
    };
    // A ranking time between two CCTs, so that some faults are unstable and some stable.
    let mut ccts: Vec<f64> = full.iter().filter_map(|r| r["lower_s"].as_f64()).collect();
    ccts.sort_by(f64::total_cmp);
    ccts.dedup();
    assert!(ccts.len() >= 4, "{full:?}");
    let t1 = 0.5 * (ccts[1] + ccts[2]);
    let t1s = format!("{t1}");
    let o = dfl(&[
        "screen",
        "--case",
        p,
        "--top",
        "3",
        "--rank-t1",
        &t1s,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), full.len(), "one row per contingency: {v}");
    let searched: Vec<&serde_json::Value> =
        rows.iter().filter(|r| r["cct_searched"] == true).collect();
    assert_eq!(searched.len(), 3, "{v}");
    let mut ranks: Vec<u64> = rows.iter().map(|r| r["rank"].as_u64().unwrap()).collect();
    ranks.sort();
    assert_eq!(ranks, (1..=rows.len() as u64).collect::<Vec<_>>());
    let mut unstable = 0;
    for r in rows {
        let f = full.iter().find(|x| key(x) == key(r)).unwrap();
        match r["stable_at_rank_t1"].as_bool() {
            Some(false) => {
                unstable += 1;
                let upper = f["upper_s"].as_f64().unwrap();
                assert!(upper <= t1 + 1e-3, "unstable at {t1} s, CCT {f} ({r})");
            }
            Some(true) => {
                if let Some(lower) = f["lower_s"].as_f64() {
                    assert!(lower >= t1 - 1e-3, "stable at {t1} s, CCT {f} ({r})");
                }
            }
            None => assert_eq!(r["failure"], "islanded", "{r}"),
        }
        if r["cct_searched"] == true {
            // The searched CCTs are the full screen's, and the worst ranked first.
            assert_eq!(r["lower_s"], f["lower_s"], "{r} vs {f}");
            assert_eq!(r["upper_s"], f["upper_s"], "{r} vs {f}");
            assert!(r["rank"].as_u64().unwrap() <= 3, "{r}");
        }
    }
    assert!(unstable >= 2, "{v}");
    // A stable ranking run is the `dfl simulate` of that fault.
    let stable = rows
        .iter()
        .find(|r| r["stable_at_rank_t1"] == true)
        .unwrap();
    let (b, bus) = key(stable);
    let sim = json(&dfl(&[
        "simulate",
        "--case",
        p,
        "--fault-bus",
        &bus,
        "--open",
        &b,
        "--t1",
        &t1s,
        "--json",
    ]));
    let a = stable["max_separation_at_rank_deg"].as_f64().unwrap();
    let s = sim["max_separation_deg"].as_f64().unwrap();
    assert!((a - s).abs() < 1e-6 * s.abs().max(1.0), "{a} vs {s}");
    // The CSV has the ranking columns.
    let csv = tmp("ranked.csv");
    let o = dfl(&[
        "screen",
        "--case",
        p,
        "--top",
        "1",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("ranking: 18 contingencies"));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(
        "branch,end_bus,law,lower_s,upper_s,islands,failure,error,rank,stable_at_rank_t1,max_separation_at_rank_deg,cct_searched\n"
    ));
    assert_eq!(text.lines().count(), 1 + full.len());
    // Bad input names the flag.
    for (args, want) in [
        (vec!["--top", "0"], "--top 0"),
        (vec!["--top", "2", "--rank-t1", "0.05"], "--rank-t1 0.05"),
    ] {
        let mut a = vec!["screen", "--case", p];
        a.extend(args);
        let o = dfl(&a);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
    }
    let o = dfl(&["screen", "--case", p, "--rank-t1", "0.3"]);
    assert_eq!(o.status.code(), Some(2), "--rank-t1 needs --top");
}

/// A screen writing `--out F.csv` records every finished run in `F.csv.part`; `--resume
/// F.csv` runs only what is not recorded (a torn last line dropped) and writes the file
/// an uninterrupted screen writes, byte for byte; a record of another screen is refused.
#[test]
fn an_interrupted_screen_resumes_to_the_same_file() {
    use dfl_runtime::models::Law;
    use dfl_runtime::screen::{self, Journal, ScreenOptions, Workers};
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let full = tmp("screen_full.csv");
    let args = |flag: &'static str, out: &PathBuf| -> Vec<String> {
        [
            "screen",
            "--case",
            p,
            "--top",
            "3",
            "--rank-t1",
            "0.3",
            flag,
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.to_str().unwrap().to_string()])
        .collect()
    };
    let run = |a: Vec<String>| dfl(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let o = run(args("--out", &full));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !screen::journal::part_path(&full).exists(),
        "removed when complete"
    );
    let reference = std::fs::read_to_string(&full).unwrap();
    // The record an interrupted run leaves: the first ranking runs and one CCT search,
    // then a line torn by the kill.
    let case = Case::load(&path).unwrap();
    let op = case.operating_points[0].name.clone();
    let opts = ScreenOptions::default();
    let laws = [Law::None];
    let cont = screen::check_rank(&case, &op, &laws, &opts, 0.3, 3, &|_| "?").unwrap();
    let one = Workers {
        threads: 1,
        ..Default::default()
    };
    let ranked = screen::rank(&case, &op, &opts, &cont, 0.3, one).unwrap();
    let worst = screen::worst(&ranked, 3);
    let rows = screen::screen(&case, &op, &laws, &opts, &worst[..1], one).unwrap();
    let resumed = tmp("screen_resumed.csv");
    let name = screen::journal::describe_screen(&case, &op, &laws, &opts, Some((0.3, 3)));
    let j = Journal::create(&resumed, &name).unwrap();
    for r in ranked.iter().take(5) {
        j.ranked(r).unwrap();
    }
    j.row(&rows[0]).unwrap();
    drop(j);
    let part = screen::journal::part_path(&resumed);
    let mut text = std::fs::read_to_string(&part).unwrap();
    text.push_str("rank,7-5,7,1,12.");
    std::fs::write(&part, text).unwrap();
    let o = run(args("--resume", &resumed));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("resuming: 5 ranking runs and 1 CCT searches recorded"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&resumed).unwrap(), reference);
    assert!(!part.exists());
    // A recorded run is taken as recorded, not run again.
    let mut r = ranked[10].clone();
    r.max_separation_deg = Some(99.5);
    let j = Journal::create(&resumed, &name).unwrap();
    j.ranked(&r).unwrap();
    drop(j);
    let o = run(args("--resume", &resumed));
    assert!(o.status.success(), "{}", stderr(&o));
    let c = &r.contingency;
    let line = format!("{},{},none", c.branch.as_deref().unwrap_or(""), c.end_bus);
    let text = std::fs::read_to_string(&resumed).unwrap();
    let row = text.lines().find(|l| l.starts_with(&line)).unwrap();
    assert!(row.contains(",99.5000,"), "{row}");
    // The record of another screen is refused, and left as it is.
    let j = Journal::create(&resumed, &name).unwrap();
    j.ranked(&ranked[0]).unwrap();
    drop(j);
    let o = dfl(&[
        "screen",
        "--case",
        p,
        "--top",
        "3",
        "--rank-t1",
        "0.25",
        "--resume",
        resumed.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the record is of another screen"),
        "{}",
        stderr(&o)
    );
    assert!(part.exists());
}

/// `dfl simulate` builds its output table only for `--out`, `--plot` or a law's count of
/// samples on an E_f limit: the JSON summary is the same with and without `--out`.
#[test]
fn simulate_summary_does_not_depend_on_the_output_table() {
    let path = case_path("wscc9");
    let p = path.to_str().unwrap();
    let csv = tmp("summary_table.csv");
    let base = [
        "simulate",
        "--case",
        p,
        "--fault-bus",
        "7",
        "--open",
        "7-5",
        "--t1",
        "0.2",
        "--tend",
        "2",
        "--json",
    ];
    let without = json(&dfl(&base));
    let mut args = base.to_vec();
    args.extend(["--out", csv.to_str().unwrap()]);
    let with = json(&dfl(&args));
    assert_eq!(without, with);
    assert!(std::fs::read_to_string(&csv).unwrap().lines().count() > 100);
}
