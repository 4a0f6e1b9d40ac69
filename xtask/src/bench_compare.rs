//! `cargo xtask bench-compare`: the study scenario timed by `dfl bench` and, in the same
//! run, by CasADi's SUNDIALS integrators (CVODES, IDAS) and scipy's `solve_ivp` on the
//! same problem (the one `dfl bench --export-problem` writes), with a table of time per
//! simulation, ratio to dfl and the largest trajectory difference.
//!
//! Steps: `cargo build --release -p dfl-runtime --bin dfl`; `dfl bench --scenario study
//! --repeat N --json --export-problem <tmp>/problem.json`; `modelgen/.venv/bin/python
//! modelgen/bench/bench_compare.py <tmp>/problem.json` (the venv is created or updated
//! from `modelgen/requirements.txt` first, as for `cargo xtask gen`).
//!
//! `--tolerances R1,R2,...` adds a work-precision sweep: for each relative tolerance R
//! (absolute tolerance R/10, as the default pair 1e-6/1e-7) `dfl bench ... --rtol R --atol
//! R/10 --export-problem <tmp>/problem-k.json`, then CVODES and IDAS on each of these files
//! in the same script run (`bench_compare.py ... --sweep <files>`; scipy only at the default
//! tolerance), and a table of time, largest error against the tight reference and steps
//! per tolerance and method, with the fastest setting of each method whose error is at most
//! [`MAX_ERR_DEG`]. A tolerance equal to the default pair reuses the main run. Every error is
//! taken against one reference trajectory (the main run's; see `bench_compare.py`).
//! Each tolerance also runs `dfl bench --method rodas5p --rtol R --atol R/10` and `dfl
//! bench --method bdf ...` (rows [`DFL_RODAS5P`], [`DFL_BDF`]; the error of each is that
//! run's `max_dev_deg`, against the same tight Radau5 reference, which `dfl bench`
//! recomputes deterministically in every run).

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
    /// Relative tolerances of the work-precision sweep (absolute tolerance: [`atol_for`]);
    /// empty: no sweep.
    pub tolerances: Vec<f64>,
}

/// Largest angle error against the tight reference (deg) at which a setting counts as
/// accurate enough: the targets' "at max_dev_deg ≤ 0.01".
pub const MAX_ERR_DEG: f64 = 0.01;

/// Method names in the work-precision table (the script's names for CasADi).
pub const DFL: &str = "dfl";
/// dfl with `--method rodas5p` (the Rosenbrock method; [`DFL`] is the default, Radau IIA).
pub const DFL_RODAS5P: &str = "dfl rodas5p";
/// dfl with `--method bdf` (the variable-order BDF/NDF).
pub const DFL_BDF: &str = "dfl bdf";
/// The sweep's extra dfl methods: (`--method` name, sweep-entry key, row name).
pub const DFL_EXTRA_METHODS: [(&str, &str, &str); 2] = [
    ("rodas5p", "dfl_rodas5p", DFL_RODAS5P),
    ("bdf", "dfl_bdf", DFL_BDF),
];
pub const CVODES: &str = "casadi cvodes";
pub const IDAS: &str = "casadi idas";

/// The absolute tolerance paired with `rtol` in the sweep: `rtol / 10`, as in the default
/// pair 1e-6/1e-7, rounded to 12 significant digits (1e-5 gives 1e-6, not
/// 1.0000000000000002e-6).
pub fn atol_for(rtol: f64) -> f64 {
    format!("{:.11e}", rtol / 10.0)
        .parse()
        .unwrap_or(rtol / 10.0)
}

/// A tolerance as written on the command line and in the tables (`1e-4`).
pub fn tol(x: f64) -> String {
    format!("{x:e}")
}

/// `--tolerances R1,R2,...`: relative tolerances, each in (0, 1); returned from loose to
/// tight, duplicates dropped.
pub fn parse_tolerances(s: &str) -> Result<Vec<f64>> {
    let mut v = Vec::new();
    for part in s.split(',') {
        let p = part.trim();
        let x: f64 = p
            .parse()
            .ok()
            .filter(|x: &f64| *x > 0.0 && *x < 1.0)
            .with_context(|| format!("`{p}` is not a relative tolerance in (0, 1)"))?;
        v.push(x);
    }
    v.sort_by(|a, b| b.total_cmp(a));
    v.dedup();
    Ok(v)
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

/// "300 (359 f-evals)", "300", "450 f-evals" or "-" from a result's `steps`, `rhs_evals`.
fn steps_text(r: &Value) -> String {
    match (r.get("steps"), r.get("rhs_evals")) {
        (Some(s), Some(n)) if s.is_u64() && n.is_u64() => format!("{s} ({n} f-evals)"),
        (Some(s), _) if s.is_u64() => s.to_string(),
        (_, Some(n)) if n.is_u64() => format!("{n} f-evals"),
        _ => "-".into(),
    }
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
        let steps = steps_text(r);
        let mut method = r
            .get("method")
            .and_then(Value::as_str)
            .unwrap_or("?")
            .to_string();
        if let Some(form) = r.get("formulation").and_then(Value::as_str) {
            method.push_str(&format!(" ({form}"));
            if let Some(o) = f(r, "other_formulation_median_us") {
                method.push_str(&format!("; the other formulation {o:.1} µs"));
            }
            method.push(')');
        }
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

/// `1.23e-4`, `0` or `-`.
pub fn sci(v: Option<f64>) -> String {
    match v {
        Some(0.0) => "0".into(),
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

/// One row of the work-precision table: a method at one tolerance pair.
#[derive(Debug, Clone, PartialEq)]
pub struct WpRow {
    pub rtol: f64,
    pub atol: f64,
    /// [`DFL`], [`CVODES`], [`IDAS`].
    pub method: String,
    /// Time per simulation (median, µs); for CasADi the Python call included, as in the
    /// main table.
    pub median_us: f64,
    /// CasADi's own wall time of the same calls (`t_wall_total`).
    pub solver_us: Option<f64>,
    /// Largest angle error against the tight reference (deg).
    pub max_err_ref_deg: Option<f64>,
    pub steps: String,
    pub repeat: u64,
    /// CasADi's formulation that ran faster (`parameters` or `folded`), if reported.
    pub formulation: Option<String>,
}

/// The rows of the sweep (`compare.sweep`, one entry per tolerance), in its order: dfl
/// then each CasADi result of every tolerance. Entries without numbers (a failed run)
/// give no row; their `errors` are in [`wp_notes`].
pub fn wp_rows(sweep: &Value) -> Vec<WpRow> {
    let mut out = Vec::new();
    for e in sweep.as_array().into_iter().flatten() {
        let (Some(rtol), Some(atol)) = (f(e, "rtol"), f(e, "atol")) else {
            continue;
        };
        let row = |method: &str, r: &Value| {
            Some(WpRow {
                rtol,
                atol,
                method: method.to_string(),
                median_us: f(r, "median_us")?,
                solver_us: f(r, "internal_median_us"),
                max_err_ref_deg: f(r, "max_err_ref_deg"),
                steps: steps_text(r),
                repeat: r.get("repeat").and_then(Value::as_u64).unwrap_or(0),
                formulation: r
                    .get("formulation")
                    .and_then(Value::as_str)
                    .map(str::to_string),
            })
        };
        if let Some(d) = e.get("dfl") {
            out.extend(row(DFL, d));
        }
        for (_, key, name) in DFL_EXTRA_METHODS {
            if let Some(d) = e.get(key) {
                out.extend(row(name, d));
            }
        }
        for r in e
            .get("results")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            out.extend(row(
                r.get("method").and_then(Value::as_str).unwrap_or("?"),
                r,
            ));
        }
    }
    out
}

/// The errors of the sweep's runs, and any reference that differs from the main run's.
pub fn wp_notes(sweep: &Value) -> Vec<String> {
    let mut out = Vec::new();
    for e in sweep.as_array().into_iter().flatten() {
        for m in e
            .get("errors")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            out.push(m.as_str().unwrap_or("?").to_string());
        }
        if let Some(d) = f(e, "reference_diff_deg").filter(|d| *d != 0.0) {
            out.push(format!(
                "rtol {}: the reference trajectory exported with this run differs from the main run's by {d:.2e} deg (the main run's is used)",
                f(e, "rtol").map_or("?".into(), tol)
            ));
        }
    }
    out
}

/// The fastest setting of `method` whose largest error against the reference is at most
/// `max_err` deg (`None` when no setting is that accurate, or the method was not run).
pub fn fastest_within<'a>(rows: &'a [WpRow], method: &str, max_err: f64) -> Option<&'a WpRow> {
    rows.iter()
        .filter(|r| r.method == method && r.max_err_ref_deg.is_some_and(|e| e <= max_err))
        .min_by(|a, b| a.median_us.total_cmp(&b.median_us))
}

/// The methods of `rows` in order of first appearance.
pub fn wp_methods(rows: &[WpRow]) -> Vec<&str> {
    let mut m: Vec<&str> = Vec::new();
    for r in rows {
        if !m.contains(&r.method.as_str()) {
            m.push(&r.method);
        }
    }
    m
}

/// The fastest setting within `max_err` deg over every dfl method (Radau IIA and
/// [`DFL_EXTRA_METHODS`]), for a target that asks for the fastest dfl.
pub fn fastest_dfl_within(rows: &[WpRow], max_err: f64) -> Option<&WpRow> {
    std::iter::once(DFL)
        .chain(DFL_EXTRA_METHODS.iter().map(|m| m.2))
        .filter_map(|m| fastest_within(rows, m, max_err))
        .min_by(|a, b| a.median_us.total_cmp(&b.median_us))
}

/// The Markdown work-precision table; the fastest setting of each method within `max_err`
/// deg is marked `*` (see [`wp_legend`]).
pub fn wp_table(rows: &[WpRow], max_err: f64) -> String {
    let mut s = String::from(
        "| rtol (atol = rtol/10) | method | time per simulation (µs, median) | CasADi solver only (µs) | largest error vs tight reference (deg) | steps | runs |\n\
         |---:|---|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let best = fastest_within(rows, &r.method, max_err).is_some_and(|b| std::ptr::eq(b, r));
        s.push_str(&format!(
            "| {} | {}{}{} | {:.1} | {} | {} | {} | {} |\n",
            tol(r.rtol),
            r.method,
            r.formulation
                .as_ref()
                .map_or(String::new(), |f| format!(" ({f})")),
            if best { " *" } else { "" },
            r.median_us,
            r.solver_us.map_or("-".into(), |u| format!("{u:.1}")),
            sci(r.max_err_ref_deg),
            r.steps,
            r.repeat
        ));
    }
    s
}

/// The line under [`wp_table`] that explains the mark and the dfl methods.
pub fn wp_legend(max_err: f64) -> String {
    format!(
        "Marked *: the fastest setting of its method whose largest error is ≤ {max_err} deg. \
         {DFL}: Radau IIA (`--method radau5`, which the default `auto` takes on the study); {DFL_RODAS5P}: `--method rodas5p`; \
         {DFL_BDF}: `--method bdf`. Each CasADi row is its integrator's faster formulation at \
         that tolerance: `(parameters)`, the stage's reduced G, B as the integrator's \
         parameters; `(folded)`, folded into the right-hand side as constants, one integrator \
         per stage."
    )
}

/// "dfl 123.4 µs at rtol 1e-4 (largest error 2.10e-3 deg)", or why there is none.
pub fn describe_fastest(rows: &[WpRow], method: &str, max_err: f64) -> String {
    if let Some(r) = fastest_within(rows, method, max_err) {
        return format!(
            "{method} {:.1} µs at rtol {} (largest error {} deg)",
            r.median_us,
            tol(r.rtol),
            sci(r.max_err_ref_deg)
        );
    }
    let best = rows
        .iter()
        .filter(|r| r.method == method)
        .filter_map(|r| Some((r, r.max_err_ref_deg?)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match best {
        Some((r, e)) => format!(
            "no {method} setting reached ≤ {max_err} deg (smallest error {} deg, at rtol {})",
            sci(Some(e)),
            tol(r.rtol)
        ),
        None => format!("{method}: no setting measured"),
    }
}

/// The lines under the table: the fastest setting of each method within `max_err` deg
/// and the ratio of CVODES's to dfl's.
pub fn wp_summary(rows: &[WpRow], max_err: f64) -> Vec<String> {
    let mut out: Vec<String> = wp_methods(rows)
        .into_iter()
        .map(|m| {
            format!(
                "fastest within {max_err} deg: {}",
                describe_fastest(rows, m, max_err)
            )
        })
        .collect();
    match (
        fastest_within(rows, DFL, max_err),
        fastest_within(rows, CVODES, max_err),
    ) {
        (Some(d), Some(c)) => out.push(format!(
            "CVODES / dfl at ≤ {max_err} deg, each at its fastest such setting: {:.2}×",
            c.median_us / d.median_us
        )),
        _ => out.push(format!(
            "CVODES / dfl at ≤ {max_err} deg: not defined (a method has no setting within {max_err} deg)"
        )),
    }
    for (_, _, name) in DFL_EXTRA_METHODS {
        if let (Some(d), Some(c)) = (
            fastest_within(rows, name, max_err),
            fastest_within(rows, CVODES, max_err),
        ) {
            out.push(format!(
                "CVODES / {name} at ≤ {max_err} deg, each at its fastest such setting: {:.2}×",
                c.median_us / d.median_us
            ));
        }
    }
    out
}

/// The sweep as JSON: the rows and the fastest setting of each method within `max_err`.
pub fn wp_json(rows: &[WpRow], max_err: f64) -> Value {
    let row = |r: &WpRow| {
        serde_json::json!({
            "rtol": r.rtol, "atol": r.atol, "method": r.method, "median_us": r.median_us,
            "solver_us": r.solver_us, "max_err_ref_deg": r.max_err_ref_deg,
            "steps": r.steps, "repeat": r.repeat,
        })
    };
    let fastest: serde_json::Map<String, Value> = wp_methods(rows)
        .into_iter()
        .map(|m| {
            (
                m.to_string(),
                fastest_within(rows, m, max_err).map_or(Value::Null, row),
            )
        })
        .collect();
    let ratio = match (
        fastest_within(rows, DFL, max_err),
        fastest_within(rows, CVODES, max_err),
    ) {
        (Some(d), Some(c)) => Some(c.median_us / d.median_us),
        _ => None,
    };
    serde_json::json!({
        "atol": "rtol/10",
        "max_err_deg": max_err,
        "reference": "dfl at rtol 1e-10, atol 1e-12 (the main run's trajectory, for every tolerance)",
        "rows": rows.iter().map(row).collect::<Vec<_>>(),
        "fastest_within_max_err": fastest,
        "cvodes_over_dfl_at_max_err": ratio,
        "cvodes_over_dfl_rodas5p_at_max_err": match (
            fastest_within(rows, DFL_RODAS5P, max_err),
            fastest_within(rows, CVODES, max_err),
        ) {
            (Some(d), Some(c)) => Some(c.median_us / d.median_us),
            _ => None,
        },
        "cvodes_over_dfl_bdf_at_max_err": match (
            fastest_within(rows, DFL_BDF, max_err),
            fastest_within(rows, CVODES, max_err),
        ) {
            (Some(d), Some(c)) => Some(c.median_us / d.median_us),
            _ => None,
        },
    })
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

/// One tolerance of the sweep: rtol, atol, and the exported problem with that run's `dfl
/// bench` JSON, or why `dfl bench` failed.
type SweepRun = (f64, f64, Result<(PathBuf, Value), String>);

/// `dfl bench --scenario study --repeat N --json [--rtol R --atol A] --export-problem F`:
/// its JSON (the problem is written to `problem`).
fn run_dfl_bench(
    dfl: &Path,
    root: &Path,
    repeat: usize,
    tolerances: Option<(f64, f64)>,
    problem: &Path,
) -> Result<Value> {
    run_dfl_bench_method(dfl, root, repeat, tolerances, Some(problem), None)
}

/// `dfl bench --scenario study --repeat N --json [--rtol R --atol A] [--method M]
/// [--export-problem F]`: its JSON.
fn run_dfl_bench_method(
    dfl: &Path,
    root: &Path,
    repeat: usize,
    tolerances: Option<(f64, f64)>,
    problem: Option<&Path>,
    method: Option<&str>,
) -> Result<Value> {
    let repeat = repeat.to_string();
    let mut args: Vec<String> = ["bench", "--scenario", "study", "--repeat", repeat.as_str()]
        .map(String::from)
        .to_vec();
    if let Some((r, a)) = tolerances {
        args.extend(["--rtol".into(), tol(r), "--atol".into(), tol(a)]);
    }
    if let Some(m) = method {
        args.extend(["--method".into(), m.into()]);
    }
    args.push("--json".into());
    if let Some(p) = problem {
        args.extend(["--export-problem".into(), p.display().to_string()]);
    }
    eprintln!("running dfl {} ...", args.join(" "));
    let out = Command::new(dfl)
        .args(&args)
        .current_dir(root)
        .output()
        .with_context(|| format!("cannot run {}", dfl.display()))?;
    if !out.status.success() {
        bail!("dfl bench failed ({}):\n{}", out.status, tail(&out, 20));
    }
    serde_json::from_slice(&out.stdout).context("dfl bench --json output")
}

/// Runs the comparison: `dfl bench` JSON (with the exported problem) and the script's JSON,
/// both from the same run. With `tolerances`, the script's JSON has the sweep under `sweep`
/// (one entry per tolerance, loose to tight; a failed `dfl bench` gives an entry with
/// only `rtol`, `atol` and `errors`), each entry with that run's `dfl bench` JSON as
/// `dfl_bench`.
pub fn collect(o: &BenchOptions) -> Result<(Value, Value)> {
    let root = &o.root;
    let dfl = build_dfl(root)?;
    let tmp = TempDir::new("dfl-bench-compare")?;
    let problem = tmp.0.join("problem.json");
    let dfl_json = run_dfl_bench(&dfl, root, o.repeat, None, &problem)?;

    // The sweep's problems: the main run's file where the tolerances are its own.
    let mut sweep_runs: Vec<SweepRun> = Vec::new();
    // Per tolerance, the extra methods' entries ([`DFL_EXTRA_METHODS`] order).
    let mut extra_runs: Vec<Vec<std::result::Result<Value, String>>> = Vec::new();
    if !o.tolerances.is_empty() {
        let main: Value = serde_json::from_slice(
            &std::fs::read(&problem)
                .with_context(|| format!("cannot read {}", problem.display()))?,
        )
        .context("the exported problem")?;
        let main_tol = (f(&main, "rtol"), f(&main, "atol"));
        for (k, &rtol) in o.tolerances.iter().enumerate() {
            let atol = atol_for(rtol);
            let run = if main_tol == (Some(rtol), Some(atol)) {
                eprintln!("rtol {} atol {}: the main run", tol(rtol), tol(atol));
                Ok((problem.clone(), dfl_json.clone()))
            } else {
                let p = tmp.0.join(format!("problem-{k}.json"));
                run_dfl_bench(&dfl, root, o.repeat, Some((rtol, atol)), &p)
                    .map(|v| (p, v))
                    .map_err(|e| {
                        format!(
                            "dfl at rtol {}: {}",
                            tol(rtol),
                            format!("{e:#}").lines().next().unwrap_or("")
                        )
                    })
            };
            sweep_runs.push((rtol, atol, run));
            let extra = DFL_EXTRA_METHODS
                .iter()
                .map(|&(method, _, name)| {
                    run_dfl_bench_method(
                        &dfl,
                        root,
                        o.repeat,
                        Some((rtol, atol)),
                        None,
                        Some(method),
                    )
                    .map(|v| rodas_entry(&v))
                    .map_err(|e| {
                        format!(
                            "{name} at rtol {}: {}",
                            tol(rtol),
                            format!("{e:#}").lines().next().unwrap_or("")
                        )
                    })
                })
                .collect();
            extra_runs.push(extra);
        }
    }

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
    let sweep_files: Vec<&PathBuf> = sweep_runs
        .iter()
        .filter_map(|(_, _, r)| r.as_ref().ok().map(|(p, _)| p))
        .collect();
    if !sweep_files.is_empty() {
        cmd.arg("--sweep").args(&sweep_files);
    }
    eprintln!(
        "running modelgen/bench/bench_compare.py (CasADi CVODES, IDAS{}{}) ...",
        if o.no_scipy { "" } else { "; scipy solve_ivp" },
        if sweep_files.is_empty() {
            String::new()
        } else {
            format!("; CVODES, IDAS at {} tolerances", sweep_files.len())
        }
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
    let mut cmp: Value = serde_json::from_slice(&out.stdout).context("bench_compare.py output")?;
    if !sweep_runs.is_empty() {
        let mut points = cmp
            .get_mut("sweep")
            .and_then(Value::as_array_mut)
            .map(std::mem::take)
            .unwrap_or_default()
            .into_iter();
        let mut sweep = Vec::new();
        for (rtol, atol, run) in sweep_runs {
            sweep.push(match run {
                Ok((_, dfl_bench)) => {
                    let mut p = points
                        .next()
                        .context("bench_compare.py: fewer sweep entries than problems")?;
                    p["dfl_bench"] = dfl_bench;
                    p
                }
                Err(e) => serde_json::json!({
                    "rtol": rtol, "atol": atol, "main_run": false, "results": [], "errors": [e],
                }),
            });
        }
        for (entry, extra) in sweep.iter_mut().zip(extra_runs) {
            for ((_, key, _), run) in DFL_EXTRA_METHODS.iter().zip(extra) {
                match run {
                    Ok(v) => entry[*key] = v,
                    Err(e) => {
                        if !entry["errors"].is_array() {
                            entry["errors"] = Value::Array(Vec::new());
                        }
                        if let Some(a) = entry["errors"].as_array_mut() {
                            a.push(Value::String(e));
                        }
                    }
                }
            }
        }
        cmp["sweep"] = Value::Array(sweep);
    }
    Ok((dfl_json, cmp))
}

/// The sweep entry of a `dfl bench --method rodas5p|bdf --json` run: its timing, steps and
/// error against the tight Radau5 reference (`max_dev_deg`) as `max_err_ref_deg`.
pub fn rodas_entry(v: &Value) -> Value {
    serde_json::json!({
        "median_us": v.get("median_us"),
        "steps": v.get("steps"),
        "rhs_evals": v.get("rhs_evals"),
        "jacobian_evals": v.get("jacobian_evals"),
        "repeat": v.get("repeat"),
        "max_err_ref_deg": v.get("max_dev_deg"),
        "method": v.get("method"),
    })
}

/// `cargo xtask bench-compare`.
pub fn run(o: &BenchOptions) -> Result<()> {
    let (dfl_json, cmp) = collect(o)?;
    let machine = machine_description();
    let rows = rows(&dfl_json, &cmp)?;
    let wp = cmp.get("sweep").map(wp_rows);
    if o.json {
        let mut v = serde_json::json!({"machine": machine, "dfl": dfl_json, "compare": cmp});
        if let Some(wp) = &wp {
            v["work_precision"] = wp_json(wp, MAX_ERR_DEG);
        }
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
    if let Some(wp) = &wp {
        println!();
        println!(
            "Work-precision: dfl (Radau IIA, Rodas5P and BDF), CVODES and IDAS at each relative tolerance rtol, absolute \
             tolerance rtol/10 (scipy at the default tolerance only, above); errors against one \
             tight reference (dfl at rtol 1e-10, atol 1e-12) for every tolerance."
        );
        println!();
        print!("{}", wp_table(wp, MAX_ERR_DEG));
        println!();
        println!("{}", wp_legend(MAX_ERR_DEG));
        for l in wp_summary(wp, MAX_ERR_DEG) {
            println!("{l}");
        }
        for n in wp_notes(&cmp["sweep"]) {
            println!("note: {n}");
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
    fn tolerance_list() {
        assert_eq!(
            parse_tolerances("1e-6, 1e-4,1e-6").unwrap(),
            vec![1e-4, 1e-6]
        );
        for bad in ["", "0", "1", "1e-4,abc", "-1e-3", "1e-4,,1e-5", "nan"] {
            assert!(parse_tolerances(bad).is_err(), "{bad}");
        }
        assert_eq!(atol_for(1e-5), 1e-6);
        assert_eq!(atol_for(1e-6), 1e-7);
        assert_eq!(tol(atol_for(1e-3)), "1e-4");
        assert_eq!(tol(2.5e-5), "2.5e-5");
    }

    /// A sweep as `collect` leaves it: the script's entries and a failed dfl run.
    fn sweep() -> Value {
        json!([
            {"rtol": 1e-3, "atol": 1e-4, "main_run": false, "reference_diff_deg": 0.0,
             "dfl": {"median_us": 150.0, "steps": 70, "rhs_evals": 400, "repeat": 50,
                     "max_err_ref_deg": 2.3e-2},
             "results": [
                {"method": "casadi cvodes", "median_us": 500.0, "internal_median_us": 300.0,
                 "steps": 150, "rhs_evals": 180, "repeat": 20, "max_err_ref_deg": 5e-2},
                {"method": "casadi idas", "median_us": 600.0, "steps": 170, "rhs_evals": 200,
                 "repeat": 20, "max_err_ref_deg": 9e-2}],
             "errors": []},
            {"rtol": 1e-4, "atol": 1e-5, "main_run": false, "reference_diff_deg": 0.0,
             "dfl": {"median_us": 200.0, "steps": 100, "rhs_evals": 600, "repeat": 50,
                     "max_err_ref_deg": 4e-3},
             "results": [
                {"method": "casadi cvodes", "median_us": 800.0, "internal_median_us": 500.0,
                 "formulation": "folded", "steps": 250, "rhs_evals": 300, "repeat": 20, "max_err_ref_deg": 9.5e-3},
                {"method": "casadi idas", "median_us": 900.0, "steps": 300, "rhs_evals": 350,
                 "repeat": 20, "max_err_ref_deg": 2e-2}],
             "errors": []},
            {"rtol": 1e-5, "atol": 1e-6, "main_run": false, "results": [],
             "errors": ["dfl at rtol 1e-5: dfl bench failed (exit status: 1):"]},
            {"rtol": 1e-6, "atol": 1e-7, "main_run": true, "reference_diff_deg": 1e-9,
             "dfl": {"median_us": 320.0, "steps": 159, "rhs_evals": 1055, "repeat": 50,
                     "max_err_ref_deg": 4e-4},
             "results": [
                {"method": "casadi cvodes", "median_us": 1000.0, "internal_median_us": 600.0,
                 "steps": 300, "rhs_evals": 359, "repeat": 20, "max_err_ref_deg": 3e-3}],
             "errors": ["casadi idas at rtol 1e-06: boom"]}
        ])
    }

    #[test]
    fn work_precision_rows_table_and_selection() {
        let sw = sweep();
        let r = wp_rows(&sw);
        assert_eq!(r.len(), 3 + 3 + 2);
        assert_eq!(
            (r[0].method.as_str(), r[0].rtol, r[0].atol),
            (DFL, 1e-3, 1e-4)
        );
        assert_eq!(r[0].steps, "70 (400 f-evals)");
        assert_eq!(r[1].solver_us, Some(300.0));
        assert_eq!(wp_methods(&r), vec![DFL, CVODES, IDAS]);
        // Fastest within 0.01 deg: not the fastest overall (1e-3 is too inaccurate).
        let d = fastest_within(&r, DFL, MAX_ERR_DEG).unwrap();
        assert_eq!((d.rtol, d.median_us), (1e-4, 200.0));
        let c = fastest_within(&r, CVODES, MAX_ERR_DEG).unwrap();
        assert_eq!((c.rtol, c.median_us), (1e-4, 800.0));
        // IDAS never within 0.01 deg; a method not run has no setting either.
        assert_eq!(fastest_within(&r, IDAS, MAX_ERR_DEG), None);
        assert_eq!(fastest_within(&r, "scipy Radau", MAX_ERR_DEG), None);
        assert_eq!(
            describe_fastest(&r, IDAS, MAX_ERR_DEG),
            "no casadi idas setting reached ≤ 0.01 deg (smallest error 2.00e-2 deg, at rtol 1e-4)"
        );
        assert_eq!(
            describe_fastest(&r, DFL, MAX_ERR_DEG),
            "dfl 200.0 µs at rtol 1e-4 (largest error 4.00e-3 deg)"
        );

        let t = wp_table(&r, MAX_ERR_DEG);
        assert_eq!(t.lines().count(), 2 + r.len());
        assert!(t.contains("| 1e-3 | dfl | 150.0 | - | 2.30e-2 | 70 (400 f-evals) | 50 |"));
        assert!(t.contains("| 1e-4 | dfl * | 200.0 | - | 4.00e-3 | 100 (600 f-evals) | 50 |"));
        assert!(t.contains(
            "| 1e-4 | casadi cvodes (folded) * | 800.0 | 500.0 | 9.50e-3 | 250 (300 f-evals) | 20 |"
        ));
        assert_eq!(t.matches(" * |").count(), 2, "{t}");

        let sum = wp_summary(&r, MAX_ERR_DEG);
        assert_eq!(sum.len(), 4);
        assert!(sum[2].contains("no casadi idas setting reached"));
        assert!(sum[3].ends_with(": 4.00×"), "{}", sum[3]);
        let notes = wp_notes(&sw);
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(notes[0].contains("dfl bench failed") && notes[1].contains("boom"));
        assert!(notes[2].starts_with("rtol 1e-6: the reference"));

        let j = wp_json(&r, MAX_ERR_DEG);
        assert_eq!(j["rows"].as_array().unwrap().len(), r.len());
        assert_eq!(j["fastest_within_max_err"][DFL]["rtol"], 1e-4);
        assert!(j["fastest_within_max_err"][IDAS].is_null());
        assert_eq!(j["cvodes_over_dfl_at_max_err"], 4.0);
    }

    #[test]
    fn no_setting_accurate_enough() {
        let sw = json!([{"rtol": 1e-3, "atol": 1e-4,
            "dfl": {"median_us": 100.0, "steps": 70, "max_err_ref_deg": 0.05},
            "results": [{"method": "casadi cvodes", "median_us": 400.0, "steps": 90,
                         "max_err_ref_deg": 0.011}]}]);
        let r = wp_rows(&sw);
        assert_eq!(fastest_within(&r, DFL, MAX_ERR_DEG), None);
        assert_eq!(fastest_within(&r, CVODES, MAX_ERR_DEG), None);
        assert!(!wp_table(&r, MAX_ERR_DEG).contains(" * |"));
        let sum = wp_summary(&r, MAX_ERR_DEG);
        assert!(sum[0].contains("no dfl setting reached ≤ 0.01 deg (smallest error 5.00e-2 deg"));
        assert!(sum[2].contains("not defined"));
        assert!(wp_json(&r, MAX_ERR_DEG)["cvodes_over_dfl_at_max_err"].is_null());
        assert!(wp_rows(&json!(null)).is_empty());
    }

    #[test]
    fn bdf_rows_beside_rodas_rows() {
        let rodas = json!({"median_us": 90.0, "steps": 60, "rhs_evals": 480,
            "jacobian_evals": 60, "repeat": 50, "max_dev_deg": 5e-3, "method": "rodas5p"});
        let bdf = json!({"median_us": 75.0, "steps": 230, "rhs_evals": 400,
            "jacobian_evals": 3, "repeat": 50, "max_dev_deg": 2e-2, "method": "bdf"});
        let bdf_tight = json!({"median_us": 120.0, "steps": 300, "rhs_evals": 560,
            "jacobian_evals": 3, "repeat": 50, "max_dev_deg": 3e-3, "method": "bdf"});
        let sw = json!([{"rtol": 1e-5, "atol": 1e-6,
            "dfl": {"median_us": 100.0, "steps": 70, "max_err_ref_deg": 4e-3},
            "dfl_rodas5p": rodas_entry(&rodas), "dfl_bdf": rodas_entry(&bdf),
            "results": [{"method": "casadi cvodes", "median_us": 600.0, "steps": 90,
                         "max_err_ref_deg": 9e-3}]},
            {"rtol": 1e-6, "atol": 1e-7, "dfl_bdf": rodas_entry(&bdf_tight)}]);
        let r = wp_rows(&sw);
        assert_eq!(wp_methods(&r), vec![DFL, DFL_RODAS5P, DFL_BDF, CVODES]);
        // The 1e-5 BDF run misses 0.01 deg: its fastest accurate setting is at 1e-6.
        let d = fastest_within(&r, DFL_BDF, MAX_ERR_DEG).unwrap();
        assert_eq!((d.rtol, d.median_us), (1e-6, 120.0));
        assert_eq!(d.steps, "300 (560 f-evals)");
        let t = wp_table(&r, MAX_ERR_DEG);
        assert!(t.contains("| 1e-6 | dfl bdf * | 120.0 |"), "{t}");
        assert!(t.contains("| 1e-5 | dfl bdf | 75.0 |"), "{t}");
        let sum = wp_summary(&r, MAX_ERR_DEG);
        assert!(sum.last().unwrap().contains("CVODES / dfl bdf"), "{sum:?}");
        assert!(sum.last().unwrap().ends_with(": 5.00×"), "{sum:?}");
        assert_eq!(
            wp_json(&r, MAX_ERR_DEG)["cvodes_over_dfl_bdf_at_max_err"],
            5.0
        );
        assert!(wp_legend(MAX_ERR_DEG).contains("`--method bdf`"));
        // The fastest dfl method within 0.01 deg: Rodas5P's 90 µs.
        let best = fastest_dfl_within(&r, MAX_ERR_DEG).unwrap();
        assert_eq!((best.method.as_str(), best.median_us), (DFL_RODAS5P, 90.0));
    }

    #[test]
    fn rodas_rows_per_tolerance() {
        let bench = json!({"median_us": 90.0, "steps": 60, "rhs_evals": 480,
            "jacobian_evals": 60, "repeat": 50, "max_dev_deg": 5e-3, "method": "rodas5p"});
        let sw = json!([{"rtol": 1e-4, "atol": 1e-5,
            "dfl": {"median_us": 100.0, "steps": 70, "max_err_ref_deg": 4e-3},
            "dfl_rodas5p": rodas_entry(&bench),
            "results": [{"method": "casadi cvodes", "median_us": 450.0, "steps": 90,
                         "max_err_ref_deg": 9e-3}]}]);
        let r = wp_rows(&sw);
        assert_eq!(wp_methods(&r), vec![DFL, DFL_RODAS5P, CVODES]);
        let d = fastest_within(&r, DFL_RODAS5P, MAX_ERR_DEG).unwrap();
        assert_eq!((d.median_us, d.max_err_ref_deg), (90.0, Some(5e-3)));
        assert_eq!(d.steps, "60 (480 f-evals)");
        let t = wp_table(&r, MAX_ERR_DEG);
        assert!(t.contains("| 1e-4 | dfl rodas5p * | 90.0 |"), "{t}");
        let sum = wp_summary(&r, MAX_ERR_DEG);
        assert!(sum.last().unwrap().contains("CVODES / dfl rodas5p"));
        assert!(sum.last().unwrap().ends_with(": 5.00×"), "{sum:?}");
        assert_eq!(
            wp_json(&r, MAX_ERR_DEG)["cvodes_over_dfl_rodas5p_at_max_err"],
            5.0
        );
    }

    #[test]
    fn machine_is_named() {
        assert!(machine_description().contains("threads"));
    }
}
