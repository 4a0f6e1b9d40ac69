//! Streaming sweeps and their error rows: a sweep killed with SIGKILL
//! resumes to the same bytes as an uninterrupted run; memory does not grow with the
//! grid; a failing scenario is an error row, not a failed sweep, unless `--fail-fast`.

mod common;
use common::{dfl, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("stream-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn part(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_os_string();
    s.push(".part");
    PathBuf::from(s)
}

/// A grid of 2 x 2 x 8 x 12 = 384 scenarios that takes some seconds in a debug build.
const KILL_GRID: [&str; 14] = [
    "sweep",
    "--op",
    "I,II",
    "--laws",
    "none,proposed",
    "--lambda",
    "0.005:0.99:8",
    "--t1",
    "0.2:0.7:12",
    "--tend",
    "1.5",
    "--threads",
    "2",
    "--quiet",
];

fn args_with<'a>(grid: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = grid.to_vec();
    a.extend_from_slice(extra);
    a
}

/// Start `dfl args` on one thread (the same bytes as on two, by design, and twice the
/// time left to kill it in) flushing every row (a fast machine may finish a shard before
/// the 0.5 s flush), wait until `file` has at least `lines` complete lines, SIGKILL it.
fn kill_when(args: &[&str], file: &Path, lines: usize) {
    let mut args = args.to_vec();
    if let Some(i) = args.iter().position(|a| *a == "--threads") {
        args[i + 1] = "1";
    }
    args.extend_from_slice(&["--flush-rows", "1"]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        let n = std::fs::read(file)
            .map(|b| b.iter().filter(|&&c| c == b'\n').count())
            .unwrap_or(0);
        if n >= lines {
            break;
        }
        if let Some(st) = child.try_wait().unwrap() {
            panic!("dfl {args:?} ended ({st}) before {file:?} had {lines} lines");
        }
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "no rows after 600 s"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let st = child.wait().unwrap();
    assert!(
        !st.success(),
        "dfl finished before the kill: make the grid larger"
    );
}

#[test]
fn a_killed_sweep_resumes_to_the_same_bytes() {
    let whole = tmp("whole.csv");
    let o = dfl(&args_with(&KILL_GRID, &["--out", whole.to_str().unwrap()]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        !part(&whole).exists(),
        "the .part file is renamed at the end"
    );
    let expected = std::fs::read(&whole).unwrap();

    let out = tmp("killed.csv");
    let args = args_with(&KILL_GRID, &["--out", out.to_str().unwrap()]);
    kill_when(&args, &part(&out), 4);
    assert!(!out.exists(), "a killed sweep leaves no {out:?}");
    let partial = std::fs::read(part(&out)).unwrap();
    assert!(partial.len() < expected.len());
    assert!(
        expected.starts_with(&partial[..partial.iter().rposition(|&c| c == b'\n').unwrap() + 1]),
        "the .part file is a prefix of the final file"
    );
    let o = dfl(&args_with(&KILL_GRID, &["--resume", out.to_str().unwrap()]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        std::fs::read(&out).unwrap() == expected,
        "resumed file differs"
    );
    assert!(!part(&out).exists());
    // The printed estimates are those of the uninterrupted run too.

    // A shard, killed and resumed, merges with the others to the same file.
    let shards: Vec<PathBuf> = (1..=2).map(|k| tmp(&format!("shard-{k}.csv"))).collect();
    // Shard 1/2 runs whole; shard 2/2 (operating point II: runs that last their horizon,
    // the slower half) is killed and resumed.
    let o = dfl(&args_with(
        &KILL_GRID,
        &["--shard", "1/2", "--out", shards[0].to_str().unwrap()],
    ));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s2 = args_with(
        &KILL_GRID,
        &["--shard", "2/2", "--out", shards[1].to_str().unwrap()],
    );
    kill_when(&s2, &part(&shards[1]), 2);
    let o = dfl(&args_with(
        &KILL_GRID,
        &["--shard", "2/2", "--resume", shards[1].to_str().unwrap()],
    ));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let merged = tmp("merged.csv");
    let o = dfl(&[
        "sweep",
        "merge",
        merged.to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        std::fs::read(&merged).unwrap() == expected,
        "merged shards differ"
    );
}

#[test]
fn resume_refuses_the_part_of_another_grid() {
    let out = tmp("other.csv");
    let grid = [
        "sweep", "--laws", "none", "--lambda", "0.5", "--t1", "0.2,0.3", "--tend", "1", "--quiet",
    ];
    let o = dfl(&args_with(&grid, &["--out", out.to_str().unwrap()]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::rename(&out, part(&out)).unwrap();
    let other = [
        "sweep", "--laws", "none", "--lambda", "0.6", "--t1", "0.2,0.3", "--tend", "1", "--quiet",
    ];
    let o = dfl(&args_with(&other, &["--resume", out.to_str().unwrap()]));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "{}: line 2: row `II,none,0.5,0.2,",
            part(&out).display()
        )),
        "{e}"
    );
    assert!(e.contains("lambda 0.6, t1 0.2"), "{e}");
    // Nothing to resume.
    std::fs::remove_file(part(&out)).unwrap();
    let o = dfl(&args_with(&grid, &["--resume", out.to_str().unwrap()]));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--resume: cannot read"),
        "{}",
        stderr(&o)
    );
}

/// A case with a third operating point beyond the steady-state limit: its load flow
/// fails, so every scenario on it fails while the others run.
fn case_with_a_failing_op() -> PathBuf {
    let o = dfl(&["case", "--print-default"]);
    let mut text = stdout(&o);
    text.push_str(
        r#"
[[operating_points]]
name = "III"
description = "G1 far beyond its steady-state limit: no load-flow solution"

[[operating_points.machines]]
machine = "G1"
p_m_pu = 9.0
v_t_pu = 0.95
delta_deg = 48.51

[[operating_points.machines]]
machine = "G2"
p_m_pu = 0.4
v_t_pu = 0.95
delta_deg = 50.0
"#,
    );
    let path = tmp("failing-op.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_failed_scenario_is_an_error_row_and_fail_fast_stops_with_its_code() {
    let case = case_with_a_failing_op();
    let out = tmp("errors.csv");
    let grid = [
        "sweep",
        "--case",
        case.to_str().unwrap(),
        "--op",
        "II,III,I",
        "--laws",
        "none",
        "--lambda",
        "0.5",
        "--t1",
        "0.2",
        "--tend",
        "1",
        "--quiet",
    ];
    let o = dfl(&args_with(&grid, &["--out", out.to_str().unwrap()]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "op,law,lambda,t1,stable,max_separation_deg,error");
    assert_eq!(lines.len(), 4, "{text}");
    assert!(
        lines[1].starts_with("II,none,0.5,0.2,1,") && lines[1].ends_with(','),
        "{text}"
    );
    assert!(
        lines[2].starts_with(
            "III,none,0.5,0.2,,,pre-fault equilibrium of operating point III: load flow did not converge"
        ),
        "{text}"
    );
    assert!(
        lines[3].starts_with("I,none,0.5,0.2,") && lines[3].ends_with(','),
        "{text}"
    );
    let e = stderr(&o);
    assert!(
        e.contains("1 of 3 scenarios failed (error rows in")
            && e.contains("the first: scenario 1 (op III, law none, lambda 0.5, t1 0.2): pre-fault equilibrium"),
        "{e}"
    );
    assert!(stdout(&o).contains("op III law none"), "{}", stdout(&o));

    // --fail-fast: exit 3 (numerical), the rows before it in the .part file, no CSV.
    let ff = tmp("fail-fast.csv");
    let o = dfl(&args_with(
        &grid,
        &["--out", ff.to_str().unwrap(), "--fail-fast"],
    ));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o)
            .contains("error: scenario 1 (op III, law none, lambda 0.5, t1 0.2) (--fail-fast"),
        "{}",
        stderr(&o)
    );
    assert!(!ff.exists());
    let kept = std::fs::read_to_string(part(&ff)).unwrap();
    assert_eq!(
        kept,
        lines[..2]
            .iter()
            .map(|l| format!("{l}\n"))
            .collect::<String>()
    );
}

/// Run `dfl args` and return its peak resident set (kB, `ru_maxrss` from `wait4`) and
/// wall time; fails the test if it does not exit 0.
#[allow(
    clippy::zombie_processes,
    reason = "reaped by libc::wait4, which also gives its rusage"
)]
fn peak_rss_kb(args: &[&str]) -> (i64, Duration) {
    let t0 = Instant::now();
    let child = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: plain wait4 on our own child's pid with valid out-pointers; `child` is not
    // waited for again.
    let ru = unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        let r = libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut ru);
        assert_eq!(r, child.id() as libc::pid_t, "wait4 failed");
        ru
    };
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "dfl {args:?}: status {status}"
    );
    (ru.ru_maxrss, t0.elapsed())
}

/// A sweep of `n_lambda x n_t1` short runs (classical plant, 0.25 s horizon).
fn short_runs(n_lambda: usize, n_t1: usize, out: &Path) -> (i64, Duration) {
    let lambda = format!("0.005:0.99:{n_lambda}");
    let t1 = format!("0.15:0.24:{n_t1}");
    peak_rss_kb(&[
        "sweep",
        "--laws",
        "none",
        "--plant",
        "classical",
        "--tend",
        "0.25",
        "--lambda",
        &lambda,
        "--t1",
        &t1,
        "--threads",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// CI-sized: 10^4 and 10^5 scenarios have the same peak memory (the rows stream out, and no
/// spec or result is kept per scenario); `--nocapture` prints both peaks.
#[test]
fn sweep_memory_does_not_grow_with_the_grid() {
    let small = tmp("rss-small.csv");
    let large = tmp("rss-large.csv");
    let (rss_small, _) = short_runs(100, 100, &small);
    let (rss_large, wall) = short_runs(100, 1000, &large);
    assert_eq!(
        std::fs::read_to_string(&large).unwrap().lines().count(),
        100_001
    );
    eprintln!("peak RSS: 10^4 scenarios {rss_small} kB, 10^5 {rss_large} kB ({wall:?})");
    assert!(
        rss_large < rss_small + 4 * 1024,
        "peak RSS grew from {rss_small} kB (10^4 scenarios) to {rss_large} kB (10^5)"
    );
}

/// 10^6 short runs under a fixed peak RSS. Ignored by default (minutes in a debug build);
/// run with `--ignored`.
#[test]
#[ignore = "10^6 scenarios: minutes in a debug build; sweep_memory_does_not_grow_with_the_grid is the CI-sized check"]
fn a_million_scenarios_stay_under_64_mb() {
    let out = tmp("rss-million.csv");
    let (rss, wall) = short_runs(1000, 1000, &out);
    eprintln!("peak RSS of 10^6 scenarios: {rss} kB in {wall:?}");
    assert!(rss < 64 * 1024, "peak RSS {rss} kB");
    let lines =
        std::io::BufRead::lines(std::io::BufReader::new(std::fs::File::open(&out).unwrap()))
            .count();
    assert_eq!(lines, 1_000_001);
    let _ = std::fs::remove_file(&out);
}

/// A sweep over several laws on a case with components prepares each law on its own:
/// law none runs the case's exciters, a law replaces them (different components, and
/// on a large case a different network form). Each law's rows of a mixed sweep are
/// those of a sweep of that law alone, to the byte.
#[test]
fn each_law_of_a_mixed_sweep_is_prepared_for_that_law() {
    let case = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml");
    let run = |laws: &str, name: &str| -> Vec<String> {
        let out = tmp(name);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
            .args([
                "sweep",
                "--case",
                case.to_str().unwrap(),
                "--op",
                "base",
                "--line",
                "7-8#1",
                "--plant",
                "two-axis",
                "--laws",
                laws,
                "--lambda",
                "0.3:0.6:2",
                "--t1",
                "0.15:0.3:2",
                "--tend",
                "2",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect()
    };
    let mixed = run("none,proposed", "mixed.csv");
    for law in ["none", "proposed"] {
        let alone = run(law, &format!("{law}.csv"));
        let col = alone[0].split(',').position(|h| h == "law").unwrap();
        let of_law = |rows: &[String]| -> Vec<String> {
            rows[1..]
                .iter()
                .filter(|r| r.split(',').nth(col) == Some(law))
                .cloned()
                .collect()
        };
        assert_eq!(mixed[0], alone[0]);
        assert!(!of_law(&alone).is_empty());
        assert_eq!(of_law(&mixed), of_law(&alone), "law {law}");
    }
}
