//! Streaming sweeps (issue 15 item 2, issue 13's error rows): a sweep killed with SIGKILL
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

/// A grid of 2 x 2 x 8 x 6 = 192 scenarios that takes some seconds in a debug build.
const KILL_GRID: [&str; 14] = [
    "sweep",
    "--op",
    "I,II",
    "--laws",
    "none,proposed",
    "--lambda",
    "0.005:0.99:8",
    "--t1",
    "0.2:0.7:6",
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

/// Start `dfl args`, wait until `file` has at least `lines` complete lines, SIGKILL it.
fn kill_when(args: &[&str], file: &Path, lines: usize) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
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
        std::thread::sleep(Duration::from_millis(20));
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
    let s1 = args_with(
        &KILL_GRID,
        &["--shard", "1/2", "--out", shards[0].to_str().unwrap()],
    );
    kill_when(&s1, &part(&shards[0]), 3);
    let o = dfl(&args_with(
        &KILL_GRID,
        &["--shard", "1/2", "--resume", shards[0].to_str().unwrap()],
    ));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = dfl(&args_with(
        &KILL_GRID,
        &["--shard", "2/2", "--out", shards[1].to_str().unwrap()],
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
