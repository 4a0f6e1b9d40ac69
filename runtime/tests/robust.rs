//! Input robustness: every bad case value gets an error naming the file, line,
//! field and value with exit code 2; flags are checked; output files are written
//! atomically; runs are deterministic across runs and thread counts; a closed stdout
//! does not panic; and a proptest mutating the default case never panics.

use dfl_runtime::case::{Case, CaseError, DEFAULT_CASE};
use dfl_runtime::plant::{Law, ModelKind};
use dfl_runtime::scenario::{SimSpec, simulate};
use proptest::prelude::*;
use std::path::PathBuf;
use std::process::{Command, Stdio};

mod common;
use common::{dfl, stderr};

fn tmp(name: &str) -> PathBuf {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("robust-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Replace the value of the `n`-th (0-based) line `key = ...` of `text` by `value`;
/// returns the new text and the 1-based line number of the edited line.
fn set_nth(text: &str, key: &str, n: usize, value: &str) -> (String, usize) {
    let prefix = format!("{key} = ");
    let mut seen = 0;
    let mut at = None;
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if l.starts_with(&prefix) {
                seen += 1;
                if seen == n + 1 {
                    at = Some(i + 1);
                    return format!("{prefix}{value}");
                }
            }
            l.to_string()
        })
        .collect();
    let at = at.unwrap_or_else(|| panic!("no {n}-th `{key}` line in the default case"));
    (lines.join("\n") + "\n", at)
}

/// One bad value: the edit to the default case, the field path the error must name and
/// a fragment of the message (the unit or the rule).
struct Bad {
    key: &'static str,
    nth: usize,
    value: &'static str,
    field: &'static str,
    shown: &'static str,
    says: &'static str,
}

#[rustfmt::skip]
const BAD: &[Bad] = &[
    Bad { key: "h_s", nth: 1, value: "-5.1", field: "machines[1].h_s", shown: "-5.1", says: "must be positive and finite (s)" },
    Bad { key: "h_s", nth: 0, value: "nan", field: "machines[0].h_s", shown: "NaN", says: "(s)" },
    Bad { key: "x_d_prime_pu", nth: 0, value: "0.0", field: "machines[0].x_d_prime_pu", shown: "0", says: "must be positive and finite (p.u.)" },
    Bad { key: "x_d_pu", nth: 1, value: "-1.0", field: "machines[1].x_d_pu", shown: "-1", says: "(p.u.)" },
    Bad { key: "t_do_prime_s", nth: 0, value: "-6.9", field: "machines[0].t_do_prime_s", shown: "-6.9", says: "must be positive and finite (s)" },
    Bad { key: "x_pu", nth: 0, value: "0.0", field: "transformers[0].x_pu", shown: "0", says: "a zero series impedance (r_pu = x_pu = 0) is no branch" },
    Bad { key: "x_pu", nth: 3, value: "nan", field: "lines[1].x_pu", shown: "NaN", says: "must be finite (p.u.)" },
    Bad { key: "lambda", nth: 0, value: "1.5", field: "faults[0].lambda", shown: "1.5", says: "[0, 1]" },
    Bad { key: "lambda", nth: 2, value: "-0.01", field: "faults[2].lambda", shown: "-0.01", says: "[0, 1]" },
    Bad { key: "t0_s", nth: 0, value: "-0.1", field: "faults[0].t0_s", shown: "-0.1", says: "(s)" },
    Bad { key: "t1_s", nth: 1, value: "0.05", field: "faults[1].t1_s", shown: "0.05", says: "after the fault inception" },
    Bad { key: "t1_s", nth: 0, value: "0.1", field: "faults[0].t1_s", shown: "0.1", says: "after the fault inception" },
    Bad { key: "t2_s", nth: 0, value: "0.2", field: "faults[4].t2_s", shown: "0.2", says: "after the clearing time" },
    Bad { key: "t2_s", nth: 0, value: "6.0", field: "faults[4].t2_s", shown: "6", says: "before the horizon simulation.t_end_s" },
    Bad { key: "t1_s", nth: 3, value: "7.0", field: "faults[3].t1_s", shown: "7", says: "before the horizon" },
    Bad { key: "e_f_min", nth: 0, value: "7.0", field: "controller.e_f_max", shown: "6", says: "must exceed e_f_min = 7 (p.u.)" },
    Bad { key: "from", nth: 2, value: "\"H9\"", field: "lines[0].from", shown: "H9", says: "no such bus" },
    Bad { key: "bus", nth: 0, value: "\"T9\"", field: "machines[0].bus", shown: "T9", says: "no such bus" },
    Bad { key: "bus", nth: 2, value: "\"NOPE\"", field: "infinite_bus.bus", shown: "NOPE", says: "no such bus" },
    Bad { key: "line", nth: 3, value: "\"H1-H9\"", field: "faults[3].line", shown: "H1-H9", says: "no such line" },
    Bad { key: "circuit", nth: 0, value: "3", field: "faults[0].circuit", shown: "3", says: "circuits 1..=2" },
    Bad { key: "out_step_s", nth: 0, value: "1e-300", field: "simulation.out_step_s", shown: "1e-300", says: "output points over simulation.t_end_s" },
    Bad { key: "circuit", nth: 1, value: "0", field: "faults[1].circuit", shown: "0", says: "circuits 1..=2" },
    Bad { key: "machine", nth: 0, value: "\"G9\"", field: "operating_points[0].machines[0].machine", shown: "G9", says: "no such machine" },
    Bad { key: "machine", nth: 5, value: "\"G7\"", field: "controller.machines[1].machine", shown: "G7", says: "no such machine" },
    Bad { key: "operating_point", nth: 0, value: "\"IX\"", field: "faults[0].operating_point", shown: "IX", says: "no such operating point" },
];

#[test]
fn each_bad_value_names_file_line_field_value_and_unit() {
    for (k, b) in BAD.iter().enumerate() {
        let (text, line) = set_nth(DEFAULT_CASE, b.key, b.nth, b.value);
        // Library, from text: the issue names the field, its value and the line.
        let err = Case::from_toml_str_checked(&text).unwrap_err();
        let CaseError::Invalid { issues, .. } = &err else {
            panic!("{}: expected a validation error, got {err}", b.field)
        };
        let i = issues
            .iter()
            .find(|i| i.field == b.field)
            .unwrap_or_else(|| panic!("{}: no issue for the field in {err}", b.field));
        assert_eq!(i.value, b.shown, "{}", b.field);
        assert!(i.message.contains(b.says), "{}: {}", b.field, i.message);
        // e_f_min = 7 is reported on e_f_max (its own line, the line after).
        let want_line = if b.field == "controller.e_f_max" {
            line + 1
        } else {
            line
        };
        assert_eq!(i.line, Some(want_line), "{}: {err}", b.field);

        // From a file: `FILE:LINE: field = value: message`.
        let path = tmp(&format!("bad-{k}.toml"));
        std::fs::write(&path, &text).unwrap();
        let msg = Case::load(&path).unwrap_err().to_string();
        let expect = format!(
            "{}:{want_line}: {} = {}: ",
            path.display(),
            b.field,
            b.shown
        );
        assert!(msg.contains(&expect), "want `{expect}` in:\n{msg}");

        // The binary: exit 2, the same line on stderr.
        let o = dfl(&["case", "--case", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}: {}", b.field, stderr(&o));
        assert!(stderr(&o).contains(&expect), "{}", stderr(&o));
    }
}

#[test]
fn defaulted_field_points_at_its_table() {
    // e_f_max left to its default (6) with e_f_min = 7: the issue sits on `[controller]`.
    let (text, _) = set_nth(DEFAULT_CASE, "e_f_min", 0, "7.0");
    let text = text.replace("e_f_max = 6.0\n", "");
    let err = Case::from_toml_str_checked(&text).unwrap_err();
    let CaseError::Invalid { issues, .. } = &err else {
        panic!("{err}")
    };
    let i = issues
        .iter()
        .find(|i| i.field == "controller.e_f_max")
        .expect("e_f_max issue");
    let line = i.line.expect("a line for a defaulted field");
    let header = text
        .lines()
        .position(|l| l.trim() == "[controller]")
        .unwrap()
        + 1;
    assert!(
        (header..header + 3).contains(&line),
        "line {line}, [controller] at {header}"
    );
}

#[test]
fn several_problems_are_all_reported() {
    let (text, _) = set_nth(DEFAULT_CASE, "h_s", 1, "-5.1");
    let (text, _) = set_nth(&text, "lambda", 0, "2");
    let (text, _) = set_nth(&text, "circuit", 4, "9");
    let msg = Case::from_toml_str_checked(&text).unwrap_err().to_string();
    assert!(msg.contains("3 problems"), "{msg}");
    for f in ["machines[1].h_s", "faults[0].lambda", "faults[4].circuit"] {
        assert!(msg.contains(f), "{f} missing in {msg}");
    }
}

#[test]
fn parse_errors_name_line_and_key() {
    // Unknown field: suggestion and line, exit 2.
    let text = DEFAULT_CASE.replacen("h_s = 4.0", "hs = 4.0", 1);
    let path = tmp("typo.toml");
    std::fs::write(&path, &text).unwrap();
    let o = dfl(&["case", "--case", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("did you mean `h_s`?") && e.contains("line "),
        "{e}"
    );
    // Wrong type.
    let (text, line) = set_nth(DEFAULT_CASE, "h_s", 0, "\"four\"");
    let path = tmp("type.toml");
    std::fs::write(&path, &text).unwrap();
    let o = dfl(&["case", "--case", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("line {line}"))
            && e.contains("(key `h_s`)")
            && e.contains(&format!("{line} | h_s = \"four\"")),
        "{e}"
    );
    // Duplicate key: the key and the line are shown.
    let text = DEFAULT_CASE.replacen("h_s = 4.0\n", "h_s = 4.0\nh_s = 4.0\n", 1);
    let msg = Case::from_toml_str_checked(&text).unwrap_err().to_string();
    assert!(
        msg.contains("duplicate key `h_s`") && msg.contains("| h_s = 4.0"),
        "{msg}"
    );
    // Missing required field.
    // (The five dynamic data are all given or all left out: a load-flow-only machine.)
    let text = DEFAULT_CASE.replacen("h_s = 4.0\n", "", 1);
    let msg = Case::from_toml_str_checked(&text).unwrap_err().to_string();
    assert!(
        msg.contains("machines[0].h_s = missing: give all of x_d_pu")
            && msg.contains("or none (a load-flow-only machine)"),
        "{msg}"
    );
    // Not TOML at all.
    let msg = Case::from_toml_str_checked("[[machines]\nx = ")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("line 1"), "{msg}");
}

#[test]
fn bad_flags_name_the_flag_with_exit_2() {
    let base = ["simulate", "--op", "II", "--lambda", "0.5", "--tend", "0.5"];
    let cases: &[(&[&str], &str)] = &[
        (&["--t1", "0.05"], "--t1"),
        (&["--t1", "0.3", "--t2", "0.2"], "--t2"),
        (&["--t1", "0.3", "--circuit", "3"], "--circuit"),
        (&["--t1", "0.3", "--circuit", "0"], "--circuit"),
        (&["--t1", "0.3", "--line", "NOPE"], "--line"),
        (&["--t1", "0.3", "--law", "magic"], "--law"),
        (&["--t1", "0.3", "--plant", "steam"], "--plant"),
        (&["--t1", "0.3", "--rtol", "2"], "--rtol"),
        (&["--t1", "0.3", "--t0=-1"], "--t0"),
        (&["--t1", "0.3", "--out-step", "1e-12"], "--out-step 1e-12"),
    ];
    for (extra, flag) in cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        let o = dfl(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag), "{args:?}: {}", stderr(&o));
    }
    let o = dfl(&["simulate", "--op", "VII", "--lambda", "0.5", "--t1", "0.3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--op VII"), "{}", stderr(&o));
    // A horizon with more output points than the simulator records: a usage error, not an
    // allocation failure (a proptest mutant with a tiny out_step_s found the panic).
    let o = dfl(&[
        "simulate", "--op", "II", "--lambda", "0.5", "--t1", "0.3", "--tend", "1e300",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--tend 1e300") && stderr(&o).contains("output points"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn failed_run_leaves_existing_output_untouched() {
    let dir = tmp("atomic");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("traj.csv");
    std::fs::write(&out, "GOOD\n").unwrap();
    let (text, _) = set_nth(DEFAULT_CASE, "h_s", 0, "-1");
    let case = dir.join("bad.toml");
    std::fs::write(&case, text).unwrap();
    let o = dfl(&[
        "simulate",
        "--op",
        "II",
        "--lambda",
        "0.5",
        "--t1",
        "0.3",
        "--tend",
        "0.5",
        "--case",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "GOOD\n");
    // A bad flag after a good case: same.
    let o = dfl(&[
        "simulate",
        "--op",
        "II",
        "--lambda",
        "0.5",
        "--t1",
        "0.3",
        "--t2",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "GOOD\n");
    // No temporary files left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}

#[test]
fn out_into_missing_directory_creates_it() {
    let out = tmp("fresh").join("a/b/traj.csv");
    let _ = std::fs::remove_dir_all(tmp("fresh"));
    let o = dfl(&[
        "simulate",
        "--op",
        "II",
        "--lambda",
        "0.5",
        "--t1",
        "0.3",
        "--tend",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("t,"));
}

#[test]
fn simulate_csv_is_byte_identical_across_runs() {
    let run = |name: &str| {
        let out = tmp(name);
        let o = dfl(&[
            "simulate",
            "--op",
            "II",
            "--lambda",
            "0.005",
            "--t1",
            "0.64",
            "--law",
            "proposed",
            "--tend",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        std::fs::read(&out).unwrap()
    };
    let a = run("det-a.csv");
    let b = run("det-b.csv");
    assert!(a.len() > 100);
    assert!(a == b, "simulate --out differs between identical runs");
}

#[test]
fn sweep_csv_is_byte_identical_across_thread_counts() {
    let run = |threads: &str| {
        let out = tmp(&format!("sweep-{threads}.csv"));
        let o = dfl(&[
            "sweep",
            "--op",
            "II",
            "--laws",
            "none,proposed",
            "--lambda",
            "0.005,0.5,0.99",
            "--t1",
            "0.3,0.6",
            "--tend",
            "1.5",
            "--quiet",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        std::fs::read(&out).unwrap()
    };
    let one = run("1");
    let two = run("2");
    assert!(one.len() > 50);
    assert!(one == two, "sweep CSV differs between --threads 1 and 2");
}

/// Start `dfl args` with its stdout a pipe that is closed at once: writing must not panic.
fn closed_stdout(args: &[&str]) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert!(!e.contains("panicked"), "dfl {args:?}: {e}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert!(
            o.status.success() || o.status.signal() == Some(libc_sigpipe()),
            "dfl {args:?}: {:?} {e}",
            o.status
        );
    }
}

#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}

#[test]
fn closed_stdout_does_not_panic() {
    closed_stdout(&["case", "--print-default"]);
    closed_stdout(&["loadflow", "--op", "I"]);
    closed_stdout(&["loadflow", "--op", "II", "--json"]);
    closed_stdout(&[
        "simulate", "--op", "II", "--lambda", "0.5", "--t1", "0.3", "--tend", "0.5",
    ]);
}

// --- proptest: mutate the default case ---------------------------------------------

/// Replacement numbers: negative, zero, huge, tiny, NaN/Inf, and ordinary ones (so that a
/// fair share of mutants stays valid and gets simulated).
const NUMBERS: &[&str] = &[
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-5.1",
    "1e308",
    "-1e308",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "+inf",
    "3",
    "0.5",
    "0.9",
    "1.0",
    "1.2",
    "2.0",
    "4.5",
    "100",
    "99999999999999999999",
];

/// Replacement values of another type, for any key.
const OTHERS: &[&str] = &[
    "\"x\"", "true", "[]", "{}", "\"\"", "\"G1\"", "\"H1\"", "\"INF\"", "\"II\"", "1",
];

const KEYS: &[&str] = &[
    "h_s", "hs", "x_pu", "name", "bus", "lambda", "t2_s", "zz", "circuits",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the value of the `k`-th numeric `key = value` line by a number.
    Number(usize, &'static str),
    /// Replace the value of the `k`-th `key = value` line by anything.
    Value(usize, &'static str),
    /// Delete the `k`-th line.
    Delete(usize),
    /// Rename the key of the `k`-th `key = value` line.
    Rename(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<usize>(), prop::sample::select(NUMBERS)).prop_map(|(k, v)| Mutation::Number(k, v)),
        1 => (any::<usize>(), prop::sample::select(OTHERS)).prop_map(|(k, v)| Mutation::Value(k, v)),
        1 => any::<usize>().prop_map(Mutation::Delete),
        1 => (any::<usize>(), prop::sample::select(KEYS)).prop_map(|(k, n)| Mutation::Rename(k, n)),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in muts {
        let kv: Vec<usize> = lines
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.starts_with('#') && l.contains(" = "))
            .map(|(i, _)| i)
            .collect();
        let numeric: Vec<usize> = kv
            .iter()
            .copied()
            .filter(|&i| {
                let v = lines[i].split_once(" = ").unwrap().1;
                v.trim().parse::<f64>().is_ok()
            })
            .collect();
        let set = |lines: &mut Vec<String>, i: usize, v: &str| {
            let key = lines[i].split(" = ").next().unwrap().to_string();
            lines[i] = format!("{key} = {v}");
        };
        match m {
            Mutation::Number(k, v) if !numeric.is_empty() => {
                set(&mut lines, numeric[k % numeric.len()], v)
            }
            Mutation::Value(k, v) if !kv.is_empty() => set(&mut lines, kv[k % kv.len()], v),
            Mutation::Rename(k, n) if !kv.is_empty() => {
                let i = kv[k % kv.len()];
                let rest = lines[i].split_once(" = ").unwrap().1.to_string();
                lines[i] = format!("{n} = {rest}");
            }
            Mutation::Delete(k) if !lines.is_empty() => {
                let i = k % lines.len();
                lines.remove(i);
            }
            _ => {}
        }
    }
    lines.join("\n") + "\n"
}

/// 64 cases (the CI default) unless `PROPTEST_CASES` asks for another number: a long
/// randomized run is `PROPTEST_CASES=5000 cargo test --release -p dfl-runtime --test robust
/// mutated` (or `cargo xtask soak`).
fn proptest_cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: proptest_cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Parsing and validation never panic; a valid mutant runs a short simulation that
    /// returns (Ok or Err, never a panic); an invalid one names a field or a line.
    #[test]
    fn mutated_default_case_never_panics(muts in prop::collection::vec(mutation(), 1..3)) {
        let text = apply(DEFAULT_CASE, &muts);
        match Case::from_toml_str_checked(&text) {
            Ok(case) => {
                let op = case.operating_points[0].name.clone();
                let Some(fault) = case.faults.first().cloned() else { return Ok(()) };
                for plant in [ModelKind::OneAxis, ModelKind::TwoAxis] {
                    let mut spec = SimSpec::new(&case, &op, fault.clone(), Law::Proposed, plant);
                    spec.t_end = 0.3;
                    let _ = simulate(&case, &spec);
                }
            }
            Err(CaseError::Invalid { issues, .. }) => {
                prop_assert!(!issues.is_empty());
                for i in &issues {
                    prop_assert!(!i.field.is_empty(), "{i}");
                    prop_assert!(!i.message.is_empty(), "{i}");
                }
            }
            Err(e @ CaseError::Parse { .. }) => {
                let msg = e.to_string();
                prop_assert!(
                    msg.contains("line ") || msg.contains("field") || msg.contains("key"),
                    "parse error names neither a line nor a field: {}", msg
                );
            }
            Err(e) => prop_assert!(false, "unexpected error kind: {}", e),
        }
    }
}

/// A valid but absurd case makes the integrator fail: exit 3 and a message with the
/// stage, the time, the step size and the unknown by name, never a panic.
#[test]
fn numerical_failure_names_time_step_and_variable() {
    for (key, value, law) in [("h_s", "1e-300", "none"), ("d_pu", "1e200", "alternative")] {
        let (text, _) = set_nth(DEFAULT_CASE, key, 0, value);
        let path = tmp(&format!("absurd-{key}.toml"));
        std::fs::write(&path, text).unwrap();
        let o = dfl(&[
            "simulate",
            "--case",
            path.to_str().unwrap(),
            "--op",
            "II",
            "--lambda",
            "0.005",
            "--t1",
            "0.64",
            "--law",
            law,
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{key} = {value}: {e}");
        assert!(e.contains("integration failed in stage"), "{e}");
        assert!(e.contains("t = ") && e.contains("h = "), "{e}");
        assert!(e.contains("[unknown "), "message names the unknown: {e}");
    }
}
