//! `dfl design`: the spectrum it prints is the one `dfl eig` finds on a case imported
//! with the controller file it writes, and it says when the target is missed.

use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;
use common::{dfl, stderr, stdout};

fn cases() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfl-design-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The first mode row after the line starting with `after` (`re`, `im`, damping).
fn first_after_mode(out: &str) -> (f64, f64, f64) {
    let mut lines = out.lines().skip_while(|l| !l.starts_with("after"));
    let head = lines.next().expect("an 'after' block");
    assert!(
        head.contains("smallest electromechanical damping ratio"),
        "{out}"
    );
    let row = lines
        .find(|l| l.trim_start().starts_with("1 "))
        .unwrap_or_else(|| panic!("no mode row in\n{out}"));
    let v: Vec<f64> = row
        .split_whitespace()
        .skip(1)
        .take(4)
        .map(|s| s.parse().unwrap())
        .collect();
    (v[0], v[1], v[3])
}

fn import_with(controller: &Path, out: &Path) {
    let dir = cases().join("kundur");
    let o = dfl(&[
        "case",
        "import",
        dir.join("kundur.raw").to_str().unwrap(),
        "--dyr",
        dir.join("kundur_full.dyr").to_str().unwrap(),
        "--model",
        "two-axis",
        "--no-components",
        "--controller",
        controller.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn the_design_printed_is_the_design_written() {
    // Kundur's shipped weights give the proposed law 6.6 % damping in one inter-area
    // mode; the design raises it to 10 %.
    let ctl = tmp("proposed.toml");
    let case = cases().join("kundur/kundur_lq.toml");
    let o = dfl(&[
        "design",
        "--case",
        case.to_str().unwrap(),
        "--law",
        "proposed",
        "--min-damping",
        "0.1",
        "--out",
        ctl.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{}", stderr(&o));
    assert!(out.contains("target damping ratio 0.1 reached"), "{out}");
    let (re, im, zeta) = first_after_mode(&out);
    assert!(zeta >= 0.1, "{out}");
    let text = std::fs::read_to_string(&ctl).unwrap();
    assert!(text.starts_with("# Designed by"), "{text}");
    let imported = tmp("kundur_designed.toml");
    import_with(&ctl, &imported);
    let o = dfl(&[
        "eig",
        "--case",
        imported.to_str().unwrap(),
        "--law",
        "proposed",
        "--stage",
        "pre",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let found = v["eigenvalues"].as_array().unwrap().iter().any(|e| {
        (e["re"].as_f64().unwrap() - re).abs() < 1e-4
            && (e["im"].as_f64().unwrap() - im).abs() < 1e-4
    });
    assert!(
        found,
        "mode {re} {im} of the design not in dfl eig's spectrum: {v}"
    );
    let least = v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["im"].as_f64().unwrap() > 1e-3)
        .filter_map(|e| e["damping_ratio"].as_f64())
        .fold(f64::INFINITY, f64::min);
    assert!(least >= 0.1 - 1e-6, "least damping ratio {least}");
}

#[test]
fn a_missed_target_is_said_and_exits_1() {
    let ctl = tmp("missed.toml");
    let case = cases().join("kundur/kundur_lq.toml");
    let o = dfl(&[
        "design",
        "--case",
        case.to_str().unwrap(),
        "--law",
        "proposed",
        "--min-damping",
        "0.5",
        "--max-evaluations",
        "1",
        "--out",
        ctl.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{}", stderr(&o));
    assert!(
        out.contains("target damping ratio 0.5 not reached")
            && out.contains("stays at damping ratio 0.0663"),
        "{out}"
    );
    // Still written: the best found.
    assert!(
        std::fs::read_to_string(&ctl)
            .unwrap()
            .contains("[controller]")
    );
    let o = dfl(&[
        "design",
        "--case",
        case.to_str().unwrap(),
        "--law",
        "none",
        "--out",
        ctl.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--law none"), "{}", stderr(&o));
}
