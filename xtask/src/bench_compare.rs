//! `cargo xtask bench-compare`: the study scenario timed by `dfl bench` and, in the same
//! run, by CasADi's SUNDIALS integrators (CVODES, IDAS) and scipy's `solve_ivp` on the
//! same problem (the one `dfl bench --export-problem` writes), with a table of time per
//! simulation, ratio to dfl and the largest trajectory difference.
//!
//! Steps: `cargo build --release -p dfl-runtime --bin dfl`; `dfl bench --scenario study
//! --repeat N --json --export-problem <tmp>/problem.json`; `modelgen/.venv/bin/python
//! modelgen/bench/bench_compare.py <tmp>/problem.json` (the venv is created or updated
//! from `modelgen/requirements.txt` first, as for `cargo xtask gen`).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use serde_json::Value;

use crate::python::{self, TempDir, tail};

#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub root: PathBuf,
    /// Timed `dfl` runs.
    pub repeat: usize,
    /// Timed CasADi runs per integrator.
    pub casadi_repeat: usize,
    /// Timed scipy runs per method.
    pub scipy_repeat: usize,
    pub no_scipy: bool,
    /// Print the combined JSON instead of the table.
    pub json: bool,
}

/// CPU model name (from `/proc/cpuinfo`) and the number of hardware threads.
pub fn machine_description() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| format!("unknown CPU ({})", std::env::consts::ARCH));
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!(
        "{model}, {threads} threads (nproc), {}",
        std::env::consts::OS
    )
}

pub fn target_dir(root: &Path) -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => {
            let p = PathBuf::from(d);
            if p.is_absolute() { p } else { root.join(p) }
        }
        None => root.join("target"),
    }
}

fn f(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

/// One table row: method, median µs, ratio to dfl, largest angle difference from dfl
/// (deg), largest error against dfl's tight reference (deg), steps, repetitions.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub method: String,
    pub median_us: f64,
    pub ratio: f64,
    pub max_diff_deg: Option<f64>,
    pub max_err_ref_deg: Option<f64>,
    pub steps: String,
    pub repeat: u64,
    pub setup_us: Option<f64>,
}

/// The rows of the table from `dfl bench --json` output and the script's JSON.
pub fn rows(dfl: &Value, cmp: &Value) -> Result<Vec<Row>> {
    let base = f(dfl, "median_us").context("dfl bench JSON has no median_us")?;
    let mut out = vec![Row {
        method: "dfl (Radau IIA, generated kernels)".into(),
        median_us: base,
        ratio: 1.0,
        max_diff_deg: Some(0.0),
        max_err_ref_deg: cmp.get("dfl").and_then(|d| f(d, "max_err_ref_deg")),
        steps: dfl
            .get("steps")
            .and_then(Value::as_u64)
            .map_or("-".into(), |s| s.to_string()),
        repeat: dfl.get("repeat").and_then(Value::as_u64).unwrap_or(0),
        setup_us: None,
    }];
    for r in cmp
        .get("results")
        .and_then(Value::as_array)
        .context("comparison JSON has no results")?
    {
        let med = f(r, "median_us").context("result without median_us")?;
        let steps = match (r.get("steps"), r.get("rhs_evals")) {
            (Some(s), Some(n)) if s.is_u64() && n.is_u64() => format!("{s} ({n} f-evals)"),
            (Some(s), _) if s.is_u64() => s.to_string(),
            (_, Some(n)) if n.is_u64() => format!("{n} f-evals"),
            _ => "-".into(),
        };
        let method = r
            .get("method")
            .and_then(Value::as_str)
            .unwrap_or("?")
            .to_string();
        let row = Row {
            method: method.clone(),
            median_us: med,
            ratio: med / base,
            max_diff_deg: f(r, "max_diff_deg"),
            max_err_ref_deg: f(r, "max_err_ref_deg"),
            steps,
            repeat: r.get("repeat").and_then(Value::as_u64).unwrap_or(0),
            setup_us: f(r, "setup_us").filter(|s| *s > 0.0),
        };
        let internal = f(r, "internal_median_us").map(|us| Row {
            method: format!("{method}, solver only (CasADi t_wall_total)"),
            median_us: us,
            ratio: us / base,
            setup_us: None,
            ..row.clone()
        });
        out.push(row);
        out.extend(internal);
    }
    Ok(out)
}

fn sci(v: Option<f64>) -> String {
    match v {
        Some(x) if x == 0.0 => "0".into(),
        Some(x) => format!("{x:.2e}"),
        None => "-".into(),
    }
}

/// The Markdown table.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| method | time per simulation (µs, median) | ratio to dfl | largest angle difference from dfl (deg) | largest error vs tight reference (deg) | steps | runs |\n\
         |---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {:.1} | {:.2} | {} | {} | {} | {} |\n",
            r.method,
            r.median_us,
            r.ratio,
            sci(r.max_diff_deg),
            sci(r.max_err_ref_deg),
            r.steps,
            r.repeat
        ));
    }
    s
}

/// Builds the release `dfl` (`cargo build --release -p dfl-runtime --bin dfl`) and returns
/// the path of the binary.
pub fn build_dfl(root: &Path) -> Result<PathBuf> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    eprintln!("building dfl (cargo build --release -p dfl-runtime --bin dfl) ...");
    let st = Command::new(&cargo)
        .args(["build", "--release", "-p", "dfl-runtime", "--bin", "dfl"])
        .current_dir(root)
        .status()
        .context("cannot run cargo")?;
    if !st.success() {
        bail!("cargo build --release -p dfl-runtime --bin dfl failed ({st})");
    }
    Ok(target_dir(root).join("release").join("dfl"))
}

/// Runs the comparison: `dfl bench` JSON (with the exported problem) and the script's JSON,
/// both from the same run.
pub fn collect(o: &BenchOptions) -> Result<(Value, Value)> {
    let root = &o.root;
    let dfl = build_dfl(root)?;
    let tmp = TempDir::new("dfl-bench-compare")?;
    let problem = tmp.0.join("problem.json");
    let repeat = o.repeat.to_string();
    let args = [
        "bench",
        "--scenario",
        "study",
        "--repeat",
        repeat.as_str(),
        "--json",
        "--export-problem",
    ];
    eprintln!("running dfl {} {} ...", args.join(" "), problem.display());
    let out = Command::new(&dfl)
        .args(args)
        .arg(&problem)
        .current_dir(root)
        .output()
        .with_context(|| format!("cannot run {}", dfl.display()))?;
    if !out.status.success() {
        bail!("dfl bench failed ({}):\n{}", out.status, tail(&out, 20));
    }
    let dfl_json: Value = serde_json::from_slice(&out.stdout).context("dfl bench --json output")?;

    let py = match python::ensure_venv(root) {
        Ok(p) => p,
        Err(e) => match python::find_existing_python(root) {
            Some(p) => {
                eprintln!("warning: {e:#}; using {}", p.display());
                p
            }
            None => return Err(e.context("bench-compare needs modelgen/.venv (casadi, scipy)")),
        },
    };
    let modelgen = root.join("modelgen");
    let mut cmd = Command::new(&py);
    cmd.arg("bench/bench_compare.py")
        .arg(&problem)
        .args(["--repeat", &o.casadi_repeat.to_string()])
        .args(["--scipy-repeat", &o.scipy_repeat.to_string()])
        .current_dir(&modelgen)
        .env("PYTHONPATH", &modelgen)
        .env("PYTHONDONTWRITEBYTECODE", "1");
    if o.no_scipy {
        cmd.arg("--no-scipy");
    }
    eprintln!(
        "running modelgen/bench/bench_compare.py (CasADi CVODES, IDAS{}) ...",
        if o.no_scipy { "" } else { "; scipy solve_ivp" }
    );
    let out = cmd
        .output()
        .with_context(|| format!("cannot run {}", py.display()))?;
    if !out.status.success() {
        bail!(
            "bench_compare.py failed ({}):\n{}",
            out.status,
            tail(&out, 20)
        );
    }
    let cmp: Value = serde_json::from_slice(&out.stdout).context("bench_compare.py output")?;
    Ok((dfl_json, cmp))
}

/// `cargo xtask bench-compare`.
pub fn run(o: &BenchOptions) -> Result<()> {
    let (dfl_json, cmp) = collect(o)?;
    let machine = machine_description();
    let rows = rows(&dfl_json, &cmp)?;
    if o.json {
        let v = serde_json::json!({"machine": machine, "dfl": dfl_json, "compare": cmp});
        println!("{}", serde_json::to_string(&v)?);
        return Ok(());
    }
    let v = &cmp["versions"];
    println!(
        "bench-compare: study scenario (op II, lambda 0.005, t1 0.64 s, sequence II, no control, one-axis plant, 5 s),"
    );
    println!(
        "output every 0.01 s ({} points), rtol {}, atol {}",
        cmp["output_points"], cmp["rtol"], cmp["atol"]
    );
    println!("machine: {machine}");
    println!(
        "python {}, casadi {}, numpy {}, scipy {}",
        v["python"].as_str().unwrap_or("?"),
        v["casadi"].as_str().unwrap_or("?"),
        v["numpy"].as_str().unwrap_or("?"),
        v["scipy"].as_str().unwrap_or("not installed")
    );
    println!();
    print!("{}", table(&rows));
    println!();
    println!(
        "Time per simulation: median wall clock of one full 5 s simulation on prepared data (load flow, \
         equilibria and the stage networks outside the timing), all output points included."
    );
    println!(
        "CasADi: one integrator per network stage created once and called per simulation; creation \
         (excluded above) took {}. The first CasADi rows include the Python call and conversion overhead \
         (3 calls per simulation); the \"solver only\" rows are CasADi's own wall time of the same calls.",
        rows.iter()
            .filter_map(|r| r.setup_us.map(|s| format!("{:.0} µs ({})", s, r.method)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "scipy: numpy right-hand side, Jacobian a CasADi function of the same expression. \
         Differences: largest |Δδ| over both machines and all output points; the tight reference is \
         dfl at rtol 1e-10, atol 1e-12."
    );
    if let Some(errs) = cmp["errors"].as_array() {
        for e in errs {
            println!("note: {}", e.as_str().unwrap_or("?"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn rows_and_table() {
        let dfl = json!({"median_us": 200.0, "steps": 150, "repeat": 500});
        let cmp = json!({
            "dfl": {"max_err_ref_deg": 4e-4},
            "results": [
                {"method": "casadi cvodes", "median_us": 1000.0, "steps": 300, "repeat": 200,
                 "rhs_evals": 359, "internal_median_us": 600.0,
                 "setup_us": 1800.0, "max_diff_deg": 2.6e-3, "max_err_ref_deg": 3e-3},
                {"method": "scipy LSODA (CasADi jac)", "median_us": 12000.0, "rhs_evals": 450,
                 "repeat": 10, "setup_us": 0.0, "max_diff_deg": 5e-4, "max_err_ref_deg": 9e-4}
            ]
        });
        let r = rows(&dfl, &cmp).unwrap();
        assert_eq!(r.len(), 4);
        assert_eq!(r[1].ratio, 5.0);
        assert_eq!(r[1].steps, "300 (359 f-evals)");
        assert_eq!(r[2].ratio, 3.0);
        assert!(r[2].method.contains("solver only"));
        assert_eq!(r[3].steps, "450 f-evals");
        assert_eq!(r[3].setup_us, None);
        let t = table(&r);
        assert!(t.contains(
            "| casadi cvodes | 1000.0 | 5.00 | 2.60e-3 | 3.00e-3 | 300 (359 f-evals) | 200 |"
        ));
        assert!(t.lines().nth(2).unwrap().starts_with("| dfl"));
        assert!(rows(&json!({}), &cmp).is_err());
    }

    #[test]
    fn machine_is_named() {
        assert!(machine_description().contains("threads"));
    }
}
