//! Output that cannot be written: exit code 4, a message naming the path, and no partial
//! or temporary file left behind. The simulated mid-write failure (a full
//! disk) is tested on `output::write_atomic_with` in the library.

use std::path::{Path, PathBuf};

mod common;
use common::{dfl, stderr};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfl-io-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn names(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

/// A short simulation; the output flag and path follow.
const SIMULATE: [&str; 9] = [
    "simulate", "--op", "II", "--lambda", "0.5", "--t1", "0.3", "--tend", "0.5",
];

/// `dfl simulate` with `flag path` (`--out`, `--plot`).
fn simulate_to_flag(flag: &str, path: &Path) -> std::process::Output {
    let mut args = SIMULATE.to_vec();
    args.extend([flag, path.to_str().unwrap()]);
    dfl(&args)
}

fn simulate_to(out: &Path) -> std::process::Output {
    simulate_to_flag("--out", out)
}

fn expect_io_failure(o: &std::process::Output, path: &Path) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(4), "{err}");
    assert!(
        err.contains(&path.display().to_string()),
        "stderr does not name {}:\n{err}",
        path.display()
    );
}

/// `dfl simulate --out out` as an unprivileged user: as root (whom directory permissions
/// do not stop) the child runs as `nobody` (uid 65534); `None` when that is not possible.
fn simulate_unprivileged(out: &Path) -> Option<std::process::Output> {
    use std::os::unix::process::CommandExt;
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"));
    cmd.args(SIMULATE).arg("--out").arg(out);
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        cmd.uid(65534).gid(65534);
    }
    let o = cmd.output().ok()?;
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    Some(o)
}

#[test]
fn out_into_a_read_only_directory_exits_4_and_leaves_nothing() {
    let dir = tmp("readonly");
    let ro = dir.join("ro");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let out = ro.join("traj.csv");
    match simulate_unprivileged(&out) {
        Some(o) => {
            expect_io_failure(&o, &out);
            assert!(names(&ro).is_empty(), "{:?}", names(&ro));
        }
        None => eprintln!("skipped: cannot run dfl as an unprivileged user here"),
    }
    // A file that cannot be replaced is left as it was: write one as root (or the owner),
    // then try again.
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::write(&out, "GOOD\n").unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    if let Some(o) = simulate_unprivileged(&out) {
        expect_io_failure(&o, &out);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "GOOD\n");
        assert_eq!(names(&ro), ["traj.csv"]);
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn out_below_a_regular_file_exits_4_for_every_command() {
    // A directory that cannot be created or written whoever runs the test: its "parent"
    // is a regular file.
    let dir = tmp("notdir");
    let file = dir.join("plain.txt");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("traj.csv");
    expect_io_failure(&simulate_to(&out), &out);
    let plot = file.join("angles.svg");
    expect_io_failure(&simulate_to_flag("--plot", &plot), &plot);
    let sweep = file.join("sweep.csv");
    let o = dfl(&[
        "sweep",
        "--lambda",
        "0.5",
        "--t1",
        "0.3",
        "--laws",
        "none",
        "--tend",
        "0.5",
        "--quiet",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    expect_io_failure(&o, &sweep);
    let rep = file.join("reproduce");
    let o = dfl(&["reproduce", "--out", rep.to_str().unwrap()]);
    expect_io_failure(&o, &rep);
    assert_eq!(names(&dir), ["plain.txt"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn help_lists_exit_code_4() {
    let o = dfl(&["--help"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("4 an output could not be written"), "{text}");
}
