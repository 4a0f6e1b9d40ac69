//! Output that cannot be written: exit code 4, a message naming the path, and no partial
//! or temporary file left behind (issue 15). The simulated mid-write failure (a full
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

fn simulate_to(out: &Path) -> std::process::Output {
    dfl(&[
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
    ])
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

#[test]
fn out_into_a_read_only_directory_exits_4_and_leaves_nothing() {
    let dir = tmp("readonly");
    let ro = dir.join("ro");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // Root ignores directory permissions: then the directory is writable and this part of
    // the test cannot be made (the test below covers an unwritable path for everyone).
    let probe = ro.join("probe");
    if std::fs::File::create(&probe).is_ok() {
        std::fs::remove_file(&probe).unwrap();
        eprintln!("skipped: directory permissions do not apply to this user (root)");
    } else {
        let out = ro.join("traj.csv");
        let o = simulate_to(&out);
        expect_io_failure(&o, &out);
        assert!(names(&ro).is_empty(), "{:?}", names(&ro));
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
    let o = dfl(&[
        "simulate", "--op", "II", "--lambda", "0.5", "--t1", "0.3", "--tend", "0.5", "--plot",
        plot.to_str().unwrap(),
    ]);
    expect_io_failure(&o, &plot);
    let sweep = file.join("sweep.csv");
    let o = dfl(&[
        "sweep", "--lambda", "0.5", "--t1", "0.3", "--laws", "none", "--tend", "0.5", "--quiet",
        "--out", sweep.to_str().unwrap(),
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
