//! `cargo xtask soak [--minutes M]`: the randomized tests with many cases and the fuzz
//! targets, for a set time; prints what ran and what it found.
//!
//! A third of the time goes to the proptests (in rounds, each a `cargo test --release` of
//! one property with `PROPTEST_CASES` sized from the previous round's rate, a fresh random
//! seed per round), two thirds to the cargo-fuzz targets (libFuzzer's `-max_total_time`,
//! `-s none`, which works on the stable toolchain). Builds happen first and are not
//! counted. Findings: a failing round (its minimal failing input is printed) or a fuzz run
//! that fails or leaves a new file in its `artifacts/` directory.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};

/// A property test: package, test target, test function.
pub struct Property {
    pub package: &'static str,
    pub test: &'static str,
    pub name: &'static str,
}

/// The randomized tests that honour `PROPTEST_CASES`.
pub const PROPERTIES: [Property; 2] = [
    Property {
        package: "dfl-runtime",
        test: "robust",
        name: "mutated_default_case_never_panics",
    },
    Property {
        package: "dfl-import",
        test: "mutated",
        name: "mutated_source_files_never_panic_and_errors_name_a_line",
    },
];

/// A cargo-fuzz target: its fuzz directory (relative to the root), name, seed directories
/// (relative to the fuzz directory) and extra libFuzzer flags.
pub struct FuzzTarget {
    pub dir: &'static str,
    pub name: &'static str,
    /// Seed directories (relative to `dir`), in groups: each group's directories in turn.
    pub seeds: &'static [&'static [&'static str]],
    pub flags: &'static [&'static str],
}

/// The shipped cases' directories, relative to an importer fuzz directory.
const SHIPPED: &[&str] = &[
    "../../cases/wscc9",
    "../../cases/kundur",
    "../../cases/ieee39",
    "../../cases/ieee14",
];

/// The RAW files written by PSS/E 34 (revision 34's record layout, switching devices);
/// ACTIVSg2000's is 1.5 MB, cut to `-max_len` by libFuzzer.
const RAW34: &[&str] = &["../../cases/raw34"];

pub const FUZZ_TARGETS: [FuzzTarget; 5] = [
    FuzzTarget {
        dir: "runtime/fuzz",
        name: "case_parse",
        seeds: &[&["seeds"]],
        flags: &["-dict=case.dict"],
    },
    FuzzTarget {
        dir: "runtime/fuzz",
        name: "import_convert",
        seeds: &[&[
            "../cases/wscc9",
            "../cases/kundur",
            "../cases/ieee39",
            "../cases/ieee14",
        ]],
        flags: &[],
    },
    FuzzTarget {
        dir: "runtime/import/fuzz",
        name: "matpower",
        seeds: &[SHIPPED],
        flags: &[],
    },
    FuzzTarget {
        dir: "runtime/import/fuzz",
        name: "psse_raw",
        seeds: &[SHIPPED, RAW34],
        flags: &["-max_len=65536"],
    },
    FuzzTarget {
        dir: "runtime/import/fuzz",
        name: "dyr",
        seeds: &[SHIPPED],
        flags: &[],
    },
];

pub struct SoakOptions {
    pub root: PathBuf,
    pub minutes: f64,
}

/// libFuzzer's closing line `Done 147130 runs in 31 second(s)`: the number of runs.
pub fn libfuzzer_runs(output: &str) -> Option<u64> {
    output.lines().rev().find_map(|l| {
        let rest = l.trim().strip_prefix("Done ")?;
        rest.split_whitespace().next()?.parse().ok()
    })
}

/// Cases for the next round: the measured rate times the time left, at least 16, at
/// most 10x the last round (a slow start must not plan a huge round).
pub fn next_round_cases(last_cases: u32, last_secs: f64, secs_left: f64) -> u32 {
    let rate = last_cases as f64 / last_secs.max(1e-3);
    let n = (rate * secs_left * 0.9).clamp(16.0, last_cases as f64 * 10.0);
    n as u32
}

fn cargo() -> std::ffi::OsString {
    std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into())
}

fn run_checked(cmd: &mut Command, what: &str) -> Result<()> {
    let out = cmd.output().with_context(|| format!("cannot run {what}"))?;
    if !out.status.success() {
        bail!(
            "{what} failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(())
}

fn cargo_fuzz_version(root: &Path) -> Option<String> {
    let out = Command::new(cargo())
        .args(["fuzz", "--version"])
        .current_dir(root)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn artifacts(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Runs the soak and prints its report on stdout; fails when something was found.
pub fn run(opts: &SoakOptions) -> Result<()> {
    let root = &opts.root;
    let total = opts.minutes * 60.0;
    let fuzz = cargo_fuzz_version(root);
    let (prop_budget, fuzz_budget) = if fuzz.is_some() {
        (total / 3.0, total * 2.0 / 3.0)
    } else {
        (total, 0.0)
    };
    let mut report = Vec::new();
    report.push(format!(
        "cargo xtask soak --minutes {}: proptests {:.0} s, fuzz targets {:.0} s ({})",
        opts.minutes,
        prop_budget,
        fuzz_budget,
        fuzz.as_deref()
            .unwrap_or("cargo-fuzz not installed: fuzz targets skipped; cargo install cargo-fuzz"),
    ));

    // Builds first, not counted.
    let t_build = Instant::now();
    for p in &PROPERTIES {
        eprintln!("soak: building {} --test {} (release)", p.package, p.test);
        run_checked(
            Command::new(cargo())
                .args([
                    "test",
                    "--release",
                    "-p",
                    p.package,
                    "--test",
                    p.test,
                    "--no-run",
                ])
                .current_dir(root),
            &format!(
                "cargo test --release -p {} --test {} --no-run",
                p.package, p.test
            ),
        )?;
    }
    if fuzz.is_some() {
        for t in &FUZZ_TARGETS {
            eprintln!("soak: building fuzz target {} ({})", t.name, t.dir);
            run_checked(
                Command::new(cargo())
                    .args(["fuzz", "build", "-s", "none", t.name])
                    .current_dir(root.join(t.dir)),
                &format!("cargo fuzz build -s none {} in {}", t.name, t.dir),
            )?;
        }
    }
    report.push(format!(
        "build: {:.0} s (not counted)",
        t_build.elapsed().as_secs_f64()
    ));

    let mut findings = Vec::new();
    let per_prop = prop_budget / PROPERTIES.len() as f64;
    for p in &PROPERTIES {
        let start = Instant::now();
        let (mut rounds, mut cases_total, mut cases) = (0u32, 0u64, 64u32);
        loop {
            eprintln!(
                "soak: {}::{} round {} with PROPTEST_CASES={cases}",
                p.test,
                p.name,
                rounds + 1
            );
            let t = Instant::now();
            let out = Command::new(cargo())
                .args([
                    "test",
                    "--release",
                    "-q",
                    "-p",
                    p.package,
                    "--test",
                    p.test,
                    "--",
                    p.name,
                    "--exact",
                ])
                .env("PROPTEST_CASES", cases.to_string())
                .current_dir(root)
                .output()
                .context("cannot run cargo test")?;
            let secs = t.elapsed().as_secs_f64();
            rounds += 1;
            let text = String::from_utf8_lossy(&out.stdout).to_string();
            if !out.status.success() {
                let minimal: Vec<&str> = text
                    .lines()
                    .filter(|l| {
                        l.contains("minimal failing input")
                            || l.contains("panicked")
                            || l.contains("Test failed")
                    })
                    .collect();
                findings.push(format!(
                    "proptest {}::{} failed in round {rounds} (PROPTEST_CASES={cases}):\n  {}",
                    p.test,
                    p.name,
                    if minimal.is_empty() {
                        text.trim().to_string()
                    } else {
                        minimal.join("\n  ")
                    }
                ));
                break;
            }
            if !text.contains("1 passed") {
                bail!(
                    "cargo test ran no test named {} in {}:\n{text}",
                    p.name,
                    p.test
                );
            }
            cases_total += u64::from(cases);
            let left = per_prop - start.elapsed().as_secs_f64();
            if left < 0.1 * per_prop || left < 1.0 {
                break;
            }
            cases = next_round_cases(cases, secs, left);
        }
        report.push(format!(
            "proptest {} --test {} {}: {rounds} round(s), {cases_total} cases passed, {:.0} s",
            p.package,
            p.test,
            p.name,
            start.elapsed().as_secs_f64()
        ));
    }

    if fuzz.is_some() {
        let per_target = (fuzz_budget / FUZZ_TARGETS.len() as f64).max(1.0).round() as u64;
        for t in &FUZZ_TARGETS {
            let dir = root.join(t.dir);
            let corpus = dir.join("corpus").join(t.name);
            std::fs::create_dir_all(&corpus)
                .with_context(|| format!("cannot create {}", corpus.display()))?;
            let art_dir = dir.join("artifacts").join(t.name);
            let before = artifacts(&art_dir);
            let start = Instant::now();
            eprintln!("soak: fuzzing {} for {per_target} s", t.name);
            let mut cmd = Command::new(cargo());
            cmd.args(["fuzz", "run", "-s", "none", t.name])
                .arg(format!("corpus/{}", t.name))
                .args(t.seeds.iter().copied().flatten())
                .arg("--")
                .arg(format!("-max_total_time={per_target}"))
                .args(t.flags)
                .current_dir(&dir);
            let out = cmd.output().context("cannot run cargo fuzz")?;
            let log = String::from_utf8_lossy(&out.stderr).to_string()
                + &String::from_utf8_lossy(&out.stdout);
            let runs = libfuzzer_runs(&log);
            let new: Vec<PathBuf> = artifacts(&art_dir)
                .into_iter()
                .filter(|a| !before.contains(a))
                .collect();
            let corpus_size = artifacts(&corpus).len();
            if !out.status.success() || !new.is_empty() {
                let tail: Vec<&str> = log.lines().rev().take(15).collect();
                findings.push(format!(
                    "fuzz {} ({}) failed ({}); new artifacts: {:?}\n  {}",
                    t.name,
                    t.dir,
                    out.status,
                    new,
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n  ")
                ));
            }
            report.push(format!(
                "fuzz {}/{}: {:.0} s, {} inputs, corpus {corpus_size} files",
                t.dir,
                t.name,
                start.elapsed().as_secs_f64(),
                runs.map_or("?".to_string(), |r| r.to_string()),
            ));
        }
    }
    if findings.is_empty() {
        report.push("found: nothing (no failing case, no crash, no new artifact)".to_string());
    } else {
        report.push(format!("found: {} problem(s)", findings.len()));
        report.extend(findings.iter().cloned());
    }
    println!("{}", report.join("\n"));
    if findings.is_empty() {
        Ok(())
    } else {
        bail!("soak found {} problem(s)", findings.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_libfuzzer_done_line() {
        let log = "#1024 pulse cov: 10\nDone 147130 runs in 31 second(s)\n";
        assert_eq!(libfuzzer_runs(log), Some(147130));
        assert_eq!(libfuzzer_runs("crashed\n"), None);
    }

    #[test]
    fn round_sizes_follow_the_rate() {
        // 64 cases in 1 s, 30 s left: ~1728, capped at 10x the last round.
        assert_eq!(next_round_cases(64, 1.0, 30.0), 640);
        assert_eq!(next_round_cases(1000, 1.0, 1.0), 900);
        assert_eq!(next_round_cases(64, 10.0, 0.1), 16);
    }
}
