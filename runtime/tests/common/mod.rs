//! Helpers shared by the integration tests that run the `dfl` binary.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Run `dfl` with `args`; fails the test if it panicked.
pub fn dfl(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
        .output()
        .expect("run the dfl binary");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "dfl {args:?} panicked:\n{stderr}"
    );
    out
}

/// Standard output as UTF-8.
pub fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

/// Standard error, lossily decoded.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Header and rows of a CSV file of numbers (the `dfl simulate --out` and reference files).
pub fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// Index of column `name` in `header`.
pub fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}
