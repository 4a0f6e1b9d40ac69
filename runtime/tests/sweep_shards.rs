//! `dfl sweep --shard K/N` and `dfl sweep merge`: the shards of a grid, joined in any
//! order, give byte for byte the CSV of the unsharded sweep; a missing or repeated shard
//! is refused and named.

mod common;
use common::{dfl, stderr};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("shards-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

const GRID: [&str; 12] = [
    "sweep",
    "--op",
    "II",
    "--laws",
    "none,proposed",
    "--lambda",
    "0.005,0.5",
    "--t1",
    "0.2,0.45,0.7",
    "--tend",
    "1.5",
    "--quiet",
];

fn run(extra: &[&str]) {
    let mut args: Vec<&str> = GRID.to_vec();
    args.extend_from_slice(extra);
    let o = dfl(&args);
    assert_eq!(o.status.code(), Some(0), "dfl {args:?}: {}", stderr(&o));
}

#[test]
fn shards_merge_to_the_unsharded_csv() {
    let whole = tmp("whole.csv");
    run(&["--out", whole.to_str().unwrap()]);
    // 12 scenarios in 5 shards: blocks of 2 or 3 (one of them 2).
    let parts: Vec<PathBuf> = (1..=5).map(|k| tmp(&format!("part-{k}.csv"))).collect();
    for (k, p) in parts.iter().enumerate() {
        let shard = format!("{}/5", k + 1);
        run(&["--shard", &shard, "--out", p.to_str().unwrap()]);
    }
    let first = std::fs::read_to_string(&parts[0]).unwrap();
    assert!(
        first.starts_with(
            "scenario,op,law,lambda,t1,stable,max_separation_deg,error\n0,II,none,0.005,0.2,"
        ),
        "{first}"
    );
    assert!(first.ends_with("# shard 1/5 of 12\n"), "{first}");
    let merged = tmp("merged.csv");
    let mut args = vec!["sweep", "merge", merged.to_str().unwrap()];
    // In reverse order: the merge sorts by the scenario index.
    args.extend(parts.iter().rev().map(|p| p.to_str().unwrap()));
    let o = dfl(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&merged).unwrap(),
        std::fs::read_to_string(&whole).unwrap()
    );
    // A missing shard and a repeated one are refused with exit 2, named.
    let o = dfl(&[
        "sweep",
        "merge",
        merged.to_str().unwrap(),
        parts[0].to_str().unwrap(),
        parts[2].to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("missing shard(s) 2/5, 4/5, 5/5"),
        "{}",
        stderr(&o)
    );
    let o = dfl(&[
        "sweep",
        "merge",
        merged.to_str().unwrap(),
        parts[1].to_str().unwrap(),
        parts[1].to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("shard 2/5 is also in"),
        "{}",
        stderr(&o)
    );
    let o = dfl(&["sweep", "--shard", "6/5", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--shard 6/5: expected K/N"),
        "{}",
        stderr(&o)
    );
}
