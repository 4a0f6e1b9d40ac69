//! Helpers shared by the integration tests that run the `dfl` binary.
#![allow(dead_code)]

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
