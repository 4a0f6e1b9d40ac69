//! `cargo xtask bench-report`: runs every benchmark with the release `dfl` and writes the
//! whole of `docs/performance.md` ([`PAGE`]; atomically, a temporary file renamed over it):
//! the machine and the date of the run at the top, then one table of the targets, one row
//! per target (target | measured | met or missed (by how much) | the exact command that
//! produced the figure), then the details of each run, each under its command.
//!
//! Runs, each in its own process: `dfl bench --scenario study --json` (law none, then
//! proposed, existing and alternative, each timing the uncontrolled study in the same run
//! for the controlled-to-uncontrolled ratio; then none and proposed with `--method
//! rodas5p`), `--scenario cct` (no control, then the proposed law), `--scenario sweep` (no
//! control at 1 and 2 threads, then the proposed law at 2), `--scenario scaling --sizes
//! 3,10,30,100`, `--scenario scaling --sizes 300` (alone, for its peak RSS; with a shorter
//! `--tend` when the 5 s run would take more than about 30 s), `--scenario scaling
//! --network unreduced --sizes 30,100,300,1000` on `--topology grid` and on `random` (the
//! large-system rows: the grid's figures, the random topology's beside them), the
//! comparison of `cargo xtask bench-compare` (dfl and CasADi CVODES/IDAS in the same run)
//! with its work-precision sweep over [`SWEEP_TOLERANCES`] (`--tolerances`), from which the
//! accuracy rows take, for dfl and for CVODES, the fastest setting whose largest error
//! against the tight reference is at most 0.01 deg, and, when the ANDES venv of
//! `modelgen/bench/andes/` exists, `cargo xtask bench-compare --peer andes --system
//! ieee14-full` (the full IEEE 14 against ANDES; without the venv its row says how to
//! create it). `--only` runs some of these groups ([`GROUPS`]); the others' rows say "not
//! run".
//!
//! The study runs (law none and each law with Radau IIA), the CCT and the sweep with the
//! proposed law run with `--profile`: under each target they miss, a row gives the profile
//! of that run ([`profile_row`], the phases of `dfl_runtime::profile` by share of the wall
//! time) and the cut the target takes. Any other row can use [`profile_row`] on a run's
//! `profile` object the same way.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use dfl_numerics::fit::loglog_slope;
use serde_json::{Value, json};

use crate::bench_andes::{self, FullComparison};
use crate::bench_compare::{
    self, BenchOptions, CVODES, DFL, MAX_ERR_DEG, WpRow, describe_fastest, fastest_dfl_within,
    fastest_within, sci, tol,
};
use crate::python::tail;

/// The page bench-report writes, relative to the repository root.
pub const PAGE: &str = "docs/performance.md";

/// The groups of runs `--only` selects from.
pub const GROUPS: [&str; 8] = [
    "study",
    "cct",
    "sweep",
    "scaling",
    "unreduced",
    "compare",
    "andes",
    "real",
];

/// The header of the target table.
pub const TARGET_HEADER: &str =
    "| target | measured | met or missed | command |\n|---|---|---|---|\n";

/// Relative tolerances of the report's work-precision sweep (absolute tolerance rtol/10).
pub const SWEEP_TOLERANCES: [f64; 5] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

/// Machine counts of the unreduced-form scaling runs (the large-system targets).
pub const UNREDUCED_SIZES: &str = "30,100,300,1000";

#[derive(Debug, Clone)]
pub struct ReportOptions {
    pub root: PathBuf,
    /// Timed runs of the study bench (each law).
    pub repeat: usize,
    /// Timed CCT searches.
    pub cct_repeat: usize,
    /// Scenarios of the sweep bench.
    pub scenarios: usize,
    /// bench-compare: dfl runs, CasADi runs, scipy runs; scipy off.
    pub compare_repeat: usize,
    pub casadi_repeat: usize,
    pub scipy_repeat: usize,
    pub no_scipy: bool,
    /// Horizon of the N = 300 run; `None`: 5 s unless that is estimated above ~30 s.
    pub tend_300: Option<f64>,
    /// Print the page instead of writing it.
    pub dry_run: bool,
    /// Relative tolerances of the bench-compare sweep (default [`SWEEP_TOLERANCES`]).
    pub tolerances: Vec<f64>,
    /// The full IEEE 14 against ANDES: timed `dfl simulate` processes per tolerance and
    /// timed ANDES runs per setting.
    pub andes_dfl_runs: usize,
    pub andes_repeat: usize,
    /// The groups of [`GROUPS`] to run (empty: all).
    pub only: Vec<String>,
}

fn run_dfl(dfl: &Path, root: &Path, args: &[&str]) -> Result<Value> {
    eprintln!("running dfl {} ...", args.join(" "));
    let out = Command::new(dfl)
        .args(args)
        .current_dir(root)
        .output()
        .with_context(|| format!("cannot run {}", dfl.display()))?;
    if !out.status.success() {
        bail!(
            "dfl {} failed ({}):\n{}",
            args.join(" "),
            out.status,
            tail(&out, 20)
        );
    }
    serde_json::from_slice(&out.stdout).with_context(|| format!("dfl {} JSON", args.join(" ")))
}

/// The last non-empty line of a failed run's message (its error), for a table cell.
fn last_line(e: &str) -> &str {
    e.lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .map_or(e, str::trim)
}

fn num(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

/// "met" or "missed by X (Y×)" for a measured value against an upper bound.
pub fn verdict_max(measured: Option<f64>, limit: f64, unit: &str, prec: usize) -> String {
    match measured {
        None => "not measured".into(),
        Some(m) if m <= limit => {
            format!("met ({:.0} % of the limit)", (100.0 * m / limit).max(0.0))
        }
        Some(m) => format!(
            "missed by {:.prec$}{}{unit} ({:.2}× the limit)",
            m - limit,
            if unit.is_empty() { "" } else { " " },
            m / limit
        ),
    }
}

/// For a lower bound (e.g. a speed-up ratio).
pub fn verdict_min(measured: Option<f64>, limit: f64, unit: &str, prec: usize) -> String {
    match measured {
        None => "not measured".into(),
        Some(m) if m >= limit => "met".into(),
        Some(m) => format!(
            "missed by {:.prec$}{unit} ({:.0} % of the target)",
            limit - m,
            100.0 * m / limit
        ),
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.prec$}"))
}

fn mb(kb: Option<f64>) -> Option<f64> {
    kb.map(|k| k * 1024.0 / 1e6)
}

/// The row "study simulation, no control, at max_dev_deg ≤ 0.01: fastest dfl setting vs
/// fastest CVODES setting": (measured, verdict) from the work-precision rows (`None`: the
/// sweep was not run). The settings are picked by [`fastest_within`] from the measured
/// numbers; judged against ≤ 100 µs and ≥ 18×.
pub fn accuracy_target(wp: Option<&[WpRow]>) -> (String, String) {
    let Some(rows) = wp else {
        return ("work-precision sweep not run".into(), "not measured".into());
    };
    let d = fastest_within(rows, DFL, MAX_ERR_DEG);
    let c = fastest_within(rows, CVODES, MAX_ERR_DEG);
    let setting = |method: &str, label: &str, r: Option<&WpRow>| match r {
        Some(r) => format!(
            "{label} {:.1} µs (rtol {}, error {} deg)",
            r.median_us,
            tol(r.rtol),
            sci(r.max_err_ref_deg)
        ),
        None => describe_fastest(rows, method, MAX_ERR_DEG),
    };
    let ratio = match (d, c) {
        (Some(d), Some(c)) if d.median_us > 0.0 => Some(c.median_us / d.median_us),
        _ => None,
    };
    let measured = format!(
        "{}; {}{}",
        setting(DFL, "dfl", d),
        setting(CVODES, "CVODES", c),
        ratio.map_or(String::new(), |r| format!("; ratio {r:.2}×"))
    );
    // No setting within the accuracy: missed when the method was run, else not measured.
    let none = |method: &str, label: &str| {
        if rows.iter().any(|r| r.method == method) {
            format!("no {label} setting within {MAX_ERR_DEG} deg")
        } else {
            format!("{label} not run")
        }
    };
    let time = match d {
        Some(d) => verdict_max(Some(d.median_us), 100.0, "µs", 1),
        None if rows.iter().any(|r| r.method == DFL) => format!("missed ({})", none(DFL, "dfl")),
        None => "not measured".into(),
    };
    let speed = match (d, c) {
        (Some(_), Some(_)) => verdict_min(ratio, 18.0, "×", 2),
        (None, _) if rows.iter().any(|r| r.method == DFL) => {
            format!("missed ({})", none(DFL, "dfl"))
        }
        (None, _) => "not measured".into(),
        (Some(_), None) => format!("not measured ({})", none(CVODES, "CVODES")),
    };
    (measured, format!("≤ 100 µs: {time}; ≥ 18×: {speed}"))
}

/// The row of the full IEEE 14 against ANDES: (measured, verdict), judged on the
/// comparison's headline row ([`bench_andes::headline`], ANDES at the 5 ms step).
pub fn andes_full_target(r: &Result<FullComparison, String>) -> (String, String) {
    let c = match r {
        Ok(c) => c,
        Err(e) => {
            return (
                e.lines().next().unwrap_or("").to_string(),
                "not measured".into(),
            );
        }
    };
    let Some(h) = bench_andes::headline(&c.rows) else {
        return ("no ANDES run".into(), "not measured".into());
    };
    let a = &h.andes;
    let dfl = match &h.dfl {
        Some(d) => format!(
            "dfl {:.1} ms at rtol {} (max dev {} deg)",
            d.median_s * 1e3,
            tol(d.rtol),
            sci(Some(d.max_err_deg))
        ),
        None => "no dfl tolerance as accurate".into(),
    };
    (
        format!(
            "{} ({dfl}; {}: {:.2} s, max dev {} deg vs its 1.25 ms run, {} deg vs dfl's tight run)",
            h.ratio.map_or("-".into(), |r| format!("{r:.0}×")),
            a.setting,
            a.median_s,
            sci(Some(a.max_err_deg)),
            sci(Some(a.max_err_vs_dfl_deg))
        ),
        bench_andes::ratio_verdict(h.ratio),
    )
}

/// The commands of the runs `keys` (fields of [`Measured`]) as a table cell.
pub fn commands_cell(m: &Measured, keys: &[&str]) -> String {
    let v: Vec<String> = keys
        .iter()
        .filter_map(|k| m.commands.get(k))
        .map(|c| format!("`{c}`"))
        .collect();
    if v.is_empty() {
        "-".into()
    } else {
        v.join("; ")
    }
}

/// The target rows of the controlled runs (as cheap as uncontrolled ones), the study near
/// the accuracy limit against CVODES, the CCT and sweep with the proposed law, and the
/// large systems (sparse, unreduced form); a missed row followed by its run's profile.
pub fn control_and_scale_rows(m: &Measured, wp: Option<&[WpRow]>) -> String {
    let ok = |r: &Result<Value, String>| r.as_ref().ok().cloned();
    let mut s = String::new();
    // A missed row is followed by the profile of the run it measured, if that run was
    // profiled (`--profile`): where the time goes, and how much of it has to go.
    let mut row = |keys: &[&str], t: &str, meas: String, v: String, prof: Option<String>| {
        s.push_str(&format!(
            "| {t} | {meas} | {v} | {} |\n",
            commands_cell(m, keys)
        ));
        if let Some(p) = prof.filter(|_| v.starts_with("missed") || v.contains(": missed")) {
            s.push_str(&p);
        }
    };
    for (law, key, r) in [
        ("proposed", "study_proposed", &m.study_proposed),
        ("existing", "study_existing", &m.study_existing),
        ("alternative", "study_alternative", &m.study_alternative),
    ] {
        let v = ok(r);
        let ratio = v.as_ref().and_then(|v| num(v, "ratio_to_none"));
        let dev = v.as_ref().and_then(|v| num(v, "max_dev_deg"));
        let meas = match &v {
            Some(v) => format!(
                "{}× ({} µs vs {} µs uncontrolled, same run; {} steps, {} limiter switches; max_dev_deg {})",
                opt(ratio, 2),
                opt(num(v, "median_us"), 1),
                opt(num(v, "none_median_us"), 1),
                v["steps"],
                v["limiter_switches"],
                dev.map_or("-".into(), |d| format!("{d:.2e}"))
            ),
            None => "not run".into(),
        };
        let acc = if dev.is_some_and(|d| d <= MAX_ERR_DEG) {
            "accuracy met"
        } else {
            "accuracy missed or not measured"
        };
        let prof = v.as_ref().and_then(|v| {
            profile_row(
                &format!("{law} law"),
                &v["profile"],
                ratio.map(|r| 1.5 / r),
                Some(format!(
                    "{} steps vs {} uncontrolled",
                    v["steps"],
                    ok(&m.study_none).map_or(Value::Null, |n| n["steps"].clone())
                )),
            )
        });
        row(
            &[key],
            &format!(
                "study simulation, {law} law ≤ 1.5× the uncontrolled study, max_dev_deg ≤ 0.01"
            ),
            meas,
            format!("{}; {acc}", verdict_max(ratio, 1.5, "×", 2)),
            prof,
        );
    }
    // The fastest dfl method (Radau IIA, Rodas5P or BDF), each at its fastest setting.
    let d = wp.and_then(|w| fastest_dfl_within(w, MAX_ERR_DEG));
    let c = wp.and_then(|w| fastest_within(w, CVODES, MAX_ERR_DEG));
    let ratio = match (d, c) {
        (Some(d), Some(c)) if d.median_us > 0.0 => Some(c.median_us / d.median_us),
        _ => None,
    };
    row(
        &["compare"],
        "study simulation, no control, ≥ 14× faster than CasADi CVODES, each at its fastest tolerance within 0.01 deg",
        match (d, c) {
            (Some(d), Some(c)) => format!(
                "{}× ({} {:.1} µs at rtol {}, CVODES {:.1} µs at rtol {}; work-precision sweep below)",
                opt(ratio, 2),
                d.method,
                d.median_us,
                tol(d.rtol),
                c.median_us,
                tol(c.rtol)
            ),
            _ => "work-precision sweep not run or no setting within 0.01 deg".into(),
        },
        verdict_min(ratio, 14.0, "×", 2),
        ok(&m.study_none).and_then(|v| {
            profile_row(
                "no control",
                &v["profile"],
                ratio.map(|r| r / 14.0),
                Some(format!("{} steps", v["steps"])),
            )
        }),
    );
    let cct = ok(&m.cct_proposed);
    let cct_ms = cct
        .as_ref()
        .and_then(|v| num(v, "median_us"))
        .map(|u| u / 1000.0);
    row(
        &["cct_proposed"],
        "one CCT to 0.1 ms with the proposed law ≤ 5 ms",
        format!(
            "{} ms ({} simulations)",
            opt(cct_ms, 2),
            cct.as_ref()
                .and_then(|v| v["simulations"].as_u64())
                .map_or("-".into(), |n| n.to_string())
        ),
        verdict_max(cct_ms, 5.0, "ms", 2),
        cct.as_ref().and_then(|v| {
            profile_row(
                "CCT search, per simulation",
                &v["profile"],
                cct_ms.map(|c| 5.0 / c),
                Some(format!(
                    "{} simulations; search {} ms profiled",
                    v["simulations"],
                    opt(num(&v["profile"], "search_wall_s").map(|s| s * 1e3), 2)
                )),
            )
        }),
    );
    let sw = ok(&m.sweep_proposed);
    let sw2 = sw.as_ref().and_then(|v| {
        v["threads"]
            .as_array()?
            .iter()
            .find(|r| r["threads"] == 2)
            .and_then(|r| num(r, "seconds"))
    });
    row(
        &["sweep_proposed"],
        &format!(
            "{}-scenario sweep with the proposed law ≤ 2 s on 2 threads",
            sw.as_ref()
                .and_then(|v| v["scenarios"].as_u64())
                .unwrap_or(0)
        ),
        format!(
            "{} s (median of {} runs)",
            opt(sw2, 3),
            sw.as_ref().and_then(|v| v["repeat"].as_u64()).unwrap_or(1)
        ),
        verdict_max(sw2, 2.0, "s", 3),
        sw.as_ref().and_then(|v| {
            profile_row(
                "sweep, per scenario (one thread, a sample)",
                &v["profile"],
                sw2.map(|x| 2.0 / x),
                Some(format!(
                    "preparation {} µs per scenario besides",
                    opt(num(&v["profile"], "prepare_s").map(|s| s * 1e6), 1)
                )),
            )
        }),
    );
    // Large systems: the unreduced form on the grid topology (a planar meshed network,
    // the realistic case), the random topology's figure beside it.
    let (grid, random) = (ok(&m.scaling_grid), ok(&m.scaling_random));
    let at = |v: &Option<Value>, n: u64, key: &str| {
        v.as_ref()?["sizes"]
            .as_array()?
            .iter()
            .find(|r| r["n"] == n)
            .and_then(|r| num(r, key))
    };
    let random_note = |n: u64, scale: f64, unit: &str, prec: usize| {
        at(&random, n, "seconds").map_or(String::new(), |x| {
            format!("; random topology {:.prec$} {unit}", x * scale)
        })
    };
    // The profile of one run of size `n` (grid topology), under its target's row.
    let at_profile = |v: &Option<Value>, n: u64, keep: Option<f64>| {
        let r = v.as_ref()?["sizes"]
            .as_array()?
            .iter()
            .find(|r| r["n"] == n)?;
        profile_row(&format!("N = {n}, one run"), &r["profile"], keep, None)
    };
    let n300_ms = at(&grid, 300, "seconds").map(|x| x * 1000.0);
    row(
        &["scaling_grid", "scaling_random"],
        "N = 300, 5 s simulation ≤ 100 ms (unreduced form, grid topology)",
        format!(
            "{} ms{}",
            opt(n300_ms, 1),
            random_note(300, 1000.0, "ms", 1)
        ),
        verdict_max(n300_ms, 100.0, "ms", 1),
        at_profile(&grid, 300, n300_ms.map(|x| 100.0 / x)),
    );
    let n1000 = at(&grid, 1000, "seconds");
    row(
        &["scaling_grid", "scaling_random"],
        "N = 1000, 5 s simulation ≤ 0.5 s (unreduced form, grid topology)",
        format!("{} s{}", opt(n1000, 3), random_note(1000, 1.0, "s", 3)),
        verdict_max(n1000, 0.5, "s", 3),
        at_profile(&grid, 1000, n1000.map(|x| 0.5 / x)),
    );
    let rss = |v: &Option<Value>| mb(v.as_ref().and_then(|v| num(v, "peak_rss_kb")));
    let (rss_grid, rss_random) = (rss(&grid), rss(&random));
    row(
        &["scaling_grid", "scaling_random"],
        "peak RSS at N = 1000 ≤ 100 MB (the process that ran N = 30..1000)",
        format!(
            "{} MB (random topology {} MB)",
            opt(rss_grid, 1),
            opt(rss_random, 1)
        ),
        verdict_max(rss_grid, 100.0, "MB", 1),
        None,
    );
    let slope = |v: &Option<Value>| {
        let pts: Vec<(f64, f64)> = v
            .as_ref()
            .and_then(|v| v["sizes"].as_array().cloned())
            .unwrap_or_default()
            .iter()
            .filter_map(|r| Some((num(r, "n")?, num(r, "us_per_step")?)))
            .collect();
        loglog_slope(&pts)
    };
    let (e_grid, e_random) = (slope(&grid), slope(&random));
    row(
        &["scaling_grid", "scaling_random"],
        &format!("per-step exponent against N ≤ 1.3, N = {UNREDUCED_SIZES} (unreduced form)"),
        format!(
            "{} grid topology ({} random)",
            opt(e_grid, 2),
            opt(e_random, 2)
        ),
        verdict_max(e_grid, 1.3, "", 2),
        None,
    );
    // The same sizes with the proposed law on every machine: each at most twice the
    // uncontrolled run of its size.
    let law = ok(&m.scaling_law);
    let ratios: Vec<(u64, Option<f64>, Option<f64>)> = [300u64, 1000]
        .iter()
        .map(|&n| {
            let t = at(&law, n, "seconds");
            (n, t, t.zip(at(&grid, n, "seconds")).map(|(a, b)| a / b))
        })
        .collect();
    let worst = ratios
        .iter()
        .map(|r| r.2)
        .try_fold(0.0_f64, |w, x| x.map(|x| w.max(x)));
    row(
        &["scaling_law", "scaling_grid"],
        "N = 300 and N = 1000 with the proposed law on every machine ≤ 2× the uncontrolled runs (unreduced form, grid topology)",
        match &m.scaling_law {
            Ok(_) => ratios
                .iter()
                .map(|(n, t, q)| format!("N = {n}: {} s ({}×)", opt(*t, 3), opt(*q, 2)))
                .collect::<Vec<_>>()
                .join("; "),
            Err(e) => format!("not run: {}", last_line(e)),
        },
        verdict_max(worst, 2.0, "×", 2),
        None,
    );
    for (key, r, name, limit_s) in [
        (
            "activsg2000",
            &m.activsg2000,
            "ACTIVSg2000 (2,000 buses; 432 machines",
            0.3,
        ),
        (
            "activsg10k",
            &m.activsg10k,
            "ACTIVSg10k (10,000 buses; 1,937 machines",
            3.0,
        ),
    ] {
        let v = ok(r);
        let secs = v.as_ref().and_then(|v| num(v, "median_s"));
        let rss = mb(v.as_ref().and_then(|v| num(v, "peak_rss_kb")));
        let file = REAL_NETWORKS
            .iter()
            .find(|x| x.0 == key)
            .map_or("", |x| x.1);
        row(
            &[key],
            &format!(
                "{name}, stated classical dynamics), a 5 s bus fault ≤ {limit_s} s and ≤ 500 MB, whole `dfl simulate` process"
            ),
            match (&v, r) {
                (Some(v), _) => format!(
                    "{} s, {} MB (median of {}; {} steps; `case.toml`: `dfl case import runtime/cases/{file} --default-dynamics classical`)",
                    opt(secs, 3),
                    opt(rss, 1),
                    v["runs"],
                    v["steps"]
                ),
                (None, Err(e)) => format!("not run: {}", last_line(e)),
                (None, Ok(_)) => "not run".into(),
            },
            format!(
                "{}; {}",
                verdict_max(secs, limit_s, "s", 3),
                verdict_max(rss, 500.0, "MB", 1)
            ),
            None,
        );
    }
    s
}

/// The table of the unreduced-form scaling runs, both topologies.
fn unreduced_section(grid: &Option<Value>, random: &Option<Value>, commands: &str) -> String {
    let mut s = String::new();
    if grid.is_none() && random.is_none() {
        return s;
    }
    s.push_str(&format!(
        "\n**Scaling, unreduced form** ({commands}; one process per topology; fault on \
         the first line, no control; J: nonzeros of the sparse Jacobian, L+U: of the LU factors \
         of its iteration matrix, COLAMD order):\n\n\
         | topology | N | time per simulation (s) | prepare (s) | steps | µs per step | LU factorizations | J nnz | L+U nnz |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    ));
    for (name, v) in [("grid", grid), ("random", random)] {
        let Some(v) = v else { continue };
        for r in v["sizes"].as_array().into_iter().flatten() {
            s.push_str(&format!(
                "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r["n"],
                opt(num(r, "seconds"), 4),
                opt(num(r, "prepare_seconds"), 3),
                r["steps"],
                opt(num(r, "us_per_step"), 1),
                r["lu_factorizations"],
                r["jacobian_nnz"],
                r["lu_nnz"]
            ));
        }
    }
    for (name, v) in [("grid", grid), ("random", random)] {
        let Some(v) = v else { continue };
        s.push_str(&format!(
            "\n{name}: fitted per-step exponent {} (N ≥ 30), peak RSS {} MB.",
            opt(num(v, "exponent"), 2),
            opt(mb(num(v, "peak_rss_kb")), 1)
        ));
    }
    s.push('\n');
    s
}

/// The table row under a missed target: the profile `p` (a `dfl bench --profile`
/// JSON `profile` object) of the run behind it, phases by share of the wall time, and
/// `keep` (the share of today's time the target allows, e.g. 1.5 / ratio) as the cut it
/// takes. `None` when the run was not profiled.
pub fn profile_row(
    what: &str,
    p: &Value,
    keep: Option<f64>,
    note: Option<String>,
) -> Option<String> {
    let phases = p.get("phases")?.as_object()?;
    let mut parts: Vec<(f64, String)> = phases
        .iter()
        .filter_map(|(name, ph)| {
            let share = num(ph, "share")?;
            let us = num(ph, "s")? * 1e6;
            let count = num(ph, "count").unwrap_or(0.0);
            let calls = if count > 0.0 {
                format!(", {count:.0}×")
            } else {
                String::new()
            };
            Some((
                share,
                format!("{name} {:.1} % ({us:.0} µs{calls})", 100.0 * share),
            ))
        })
        .collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    let list: Vec<String> = parts.into_iter().map(|p| p.1).collect();
    let wall_us = num(p, "wall_s")? * 1e6;
    let runs = p["runs"].as_u64().unwrap_or(0);
    let take = match keep {
        Some(k) if k < 1.0 => format!(
            "the target allows {:.0} % of today's time: {:.0} of every 100 µs must go",
            100.0 * k,
            100.0 * (1.0 - k)
        ),
        _ => "no cut needed".into(),
    };
    Some(format!(
        "| ↳ profile, {what} (`--profile`, {runs} profiled runs, {wall_us:.0} µs each; {:.0} % attributed) | {} | {take}{} | the run above |\n",
        100.0 * num(p, "attributed_share").unwrap_or(0.0),
        list.join("; "),
        note.map_or(String::new(), |n| format!("; {n}")),
    ))
}

/// Writes `text` to `path` through a temporary file beside it, renamed over `path`: a
/// reader sees the old page or the new one, never a part.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("md.bench-report.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))?;
    Ok(())
}

/// Everything measured, as JSON values (an `Err` text where a run failed).
pub struct Measured {
    pub study_none: Result<Value, String>,
    pub study_proposed: Result<Value, String>,
    /// The same two study runs with `--method rodas5p`.
    pub study_none_rodas5p: Result<Value, String>,
    pub study_proposed_rodas5p: Result<Value, String>,
    /// The study with the existing and the alternative law (each with the uncontrolled
    /// study timed in the same run, `ratio_to_none`).
    pub study_existing: Result<Value, String>,
    pub study_alternative: Result<Value, String>,
    pub cct: Result<Value, String>,
    /// One CCT search and the 10 000-scenario sweep (2 threads) with the proposed law.
    pub cct_proposed: Result<Value, String>,
    pub sweep_proposed: Result<Value, String>,
    pub sweep: Result<Value, String>,
    pub scaling: Result<Value, String>,
    pub scaling_300: Result<Value, String>,
    /// The unreduced form (`--network unreduced`) at [`UNREDUCED_SIZES`] on the grid and
    /// the random topology (`--topology`), one process each.
    pub scaling_grid: Result<Value, String>,
    pub scaling_random: Result<Value, String>,
    /// The grid-topology run of [`Measured::scaling_grid`] with the proposed law on
    /// every machine (`--law proposed`).
    pub scaling_law: Result<Value, String>,
    /// ACTIVSg2000 with the stated classical dynamics, a 5 s bus fault: the whole `dfl
    /// simulate` process ([`real_network`]).
    pub activsg2000: Result<Value, String>,
    /// The same on ACTIVSg10k.
    pub activsg10k: Result<Value, String>,
    pub compare: Result<(Value, Value), String>,
    /// The full IEEE 14 against ANDES (`bench-compare --peer andes --system ieee14-full`).
    pub andes_full: Result<FullComparison, String>,
    /// The command of each run, by the name of its field here.
    pub commands: BTreeMap<&'static str, String>,
    pub machine: String,
    pub date: String,
    pub loadavg: String,
    pub rustc: String,
}

fn date_utc() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown date".into())
}

fn rustc_version() -> String {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    Command::new(rustc)
        .arg("-V")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "rustc ?".into())
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "?".into())
}

pub fn measure(o: &ReportOptions) -> Result<Measured> {
    let root = &o.root;
    let dfl = bench_compare::build_dfl(root)?;
    let date = date_utc();
    let load = loadavg();
    let selected = |g: &str| o.only.is_empty() || o.only.iter().any(|x| x == g);
    let skipped = || format!("not run (--only {})", o.only.join(","));
    let mut commands: BTreeMap<&'static str, String> = BTreeMap::new();
    // One `dfl` process of group `group`: its command is recorded under `key` (run or
    // not), its JSON or why there is none returned.
    let mut go = |key: &'static str, group: &str, args: &[&str]| -> Result<Value, String> {
        commands.insert(key, format!("dfl {}", args.join(" ")));
        if !selected(group) {
            return Err(skipped());
        }
        run_dfl(&dfl, root, args).map_err(|e| format!("{e:#}"))
    };
    let rep = o.repeat.to_string();
    let study_none = go(
        "study_none",
        "study",
        &[
            "bench",
            "--scenario",
            "study",
            "--repeat",
            &rep,
            "--profile",
            "--json",
        ],
    );
    let mut study_law = |key: &'static str, law: &str, method: &str| {
        go(
            key,
            "study",
            &[
                "bench",
                "--scenario",
                "study",
                "--law",
                law,
                "--method",
                method,
                "--repeat",
                &rep,
                "--profile",
                "--json",
            ],
        )
    };
    let study_proposed = study_law("study_proposed", "proposed", "radau5");
    let study_existing = study_law("study_existing", "existing", "radau5");
    let study_alternative = study_law("study_alternative", "alternative", "radau5");
    let study_none_rodas5p = study_law("study_none_rodas5p", "none", "rodas5p");
    let study_proposed_rodas5p = study_law("study_proposed_rodas5p", "proposed", "rodas5p");
    let crep = o.cct_repeat.to_string();
    let cct = go(
        "cct",
        "cct",
        &[
            "bench",
            "--scenario",
            "cct",
            "--tol",
            "1e-4",
            "--repeat",
            &crep,
            "--json",
        ],
    );
    let cct_proposed = go(
        "cct_proposed",
        "cct",
        &[
            "bench",
            "--scenario",
            "cct",
            "--law",
            "proposed",
            "--tol",
            "1e-4",
            "--repeat",
            &crep,
            "--profile",
            "--json",
        ],
    );
    let sc = o.scenarios.to_string();
    let sweep_proposed = go(
        "sweep_proposed",
        "sweep",
        &[
            "bench",
            "--scenario",
            "sweep",
            "--law",
            "proposed",
            "--scenarios",
            &sc,
            "--threads",
            "2",
            "--repeat",
            "3",
            "--profile",
            "--json",
        ],
    );
    let sweep = go(
        "sweep",
        "sweep",
        &[
            "bench",
            "--scenario",
            "sweep",
            "--scenarios",
            &sc,
            "--threads",
            "1,2",
            "--repeat",
            "3",
            "--json",
        ],
    );
    let scaling = go(
        "scaling",
        "scaling",
        &[
            "bench",
            "--scenario",
            "scaling",
            "--sizes",
            "3,10,30,100",
            "--json",
        ],
    );
    // N = 300: estimate the 5 s run from N = 100 and the fitted exponent (at least 3.5:
    // the dense factorizations dominate there and the fit over small N underestimates).
    let tend = o.tend_300.or_else(|| {
        let s = scaling.as_ref().ok()?;
        let row = s["sizes"].as_array()?.iter().find(|r| r["n"] == 100)?;
        let secs = num(row, "seconds")?;
        let k = num(s, "exponent_n_ge_30")
            .or_else(|| num(s, "exponent"))?
            .max(3.5);
        let est = secs * 3f64.powf(k);
        eprintln!("estimated N = 300, 5 s: {est:.1} s");
        (est > 30.0).then(|| ((5.0 * 30.0 / est * 10.0).floor() / 10.0).clamp(0.3, 5.0))
    });
    let tend_s = tend.map(|t| t.to_string());
    let mut args = vec!["bench", "--scenario", "scaling", "--sizes", "300", "--json"];
    if let Some(t) = &tend_s {
        args.extend(["--tend", t.as_str()]);
    }
    let scaling_300 = go("scaling_300", "scaling", &args);
    // The unreduced form up to N = 1000, one process per topology (its peak RSS is that
    // of the largest size, N = 1000, or more), and the grid under the proposed law.
    // The uncontrolled grid run also profiles one more run of each size (`--profile`):
    // the profile rows under the N = 300 and N = 1000 targets.
    let mut unreduced = |key: &'static str, topology: &'static str, law: Option<&'static str>| {
        let mut args = vec![
            "bench",
            "--scenario",
            "scaling",
            "--network",
            "unreduced",
            "--topology",
            topology,
        ];
        if let Some(l) = law {
            args.extend(["--law", l]);
        }
        args.extend(["--sizes", UNREDUCED_SIZES, "--repeat", "5", "--json"]);
        if topology == "grid" && law.is_none() {
            args.push("--profile");
        }
        go(key, "unreduced", &args)
    };
    let scaling_grid = unreduced("scaling_grid", "grid", None);
    let scaling_random = unreduced("scaling_random", "random", None);
    let scaling_law = unreduced("scaling_law", "grid", Some("proposed"));
    let tols: Vec<String> = o.tolerances.iter().map(|&r| tol(r)).collect();
    commands.insert(
        "compare",
        format!(
            "cargo xtask bench-compare --repeat {} --casadi-repeat {} --scipy-repeat {}{}{}",
            o.compare_repeat,
            o.casadi_repeat,
            o.scipy_repeat,
            if o.no_scipy { " --no-scipy" } else { "" },
            if tols.is_empty() {
                String::new()
            } else {
                format!(" --tolerances {}", tols.join(","))
            }
        ),
    );
    let compare = if selected("compare") {
        bench_compare::collect(&BenchOptions {
            root: root.clone(),
            repeat: o.compare_repeat,
            casadi_repeat: o.casadi_repeat,
            scipy_repeat: o.scipy_repeat,
            no_scipy: o.no_scipy,
            json: true,
            tolerances: o.tolerances.clone(),
        })
        .map_err(|e| format!("{e:#}"))
    } else {
        Err(skipped())
    };
    commands.insert(
        "andes_full",
        bench_andes::full_command(o.andes_dfl_runs, o.andes_repeat),
    );
    let mut real = |key: &'static str| -> Result<Value, String> {
        let (_, file, bus) = REAL_NETWORKS
            .iter()
            .find(|r| r.0 == key)
            .expect("a real network of the page");
        commands.insert(key, format!("dfl {}", real_network_args(bus).join(" ")));
        if !selected("real") {
            return Err(skipped());
        }
        real_network(&dfl, root, file, bus).map_err(|e| format!("{e:#}"))
    };
    let activsg2000 = real("activsg2000");
    let activsg10k = real("activsg10k");
    let andes_full = if !selected("andes") {
        Err(skipped())
    } else if !bench_andes::venv_python(root).exists() {
        Err(format!(
            "not run: no ANDES venv ({} not found); create it with `{}`",
            bench_andes::venv_python(root)
                .strip_prefix(root)
                .unwrap_or(&bench_andes::venv_python(root))
                .display(),
            bench_andes::VENV_HOWTO
        ))
    } else {
        bench_andes::collect_full(&bench_andes::AndesOptions {
            root: root.clone(),
            system: bench_andes::PeerSystem::Ieee14Full,
            repeat: o.andes_dfl_runs,
            andes_repeat: o.andes_repeat,
            andes_steps: None,
        })
        .map_err(|e| format!("{e:#}"))
    };
    Ok(Measured {
        study_none,
        study_proposed,
        study_none_rodas5p,
        study_proposed_rodas5p,
        study_existing,
        study_alternative,
        cct,
        cct_proposed,
        sweep_proposed,
        sweep,
        scaling,
        scaling_300,
        scaling_grid,
        scaling_random,
        scaling_law,
        activsg2000,
        activsg10k,
        compare,
        andes_full,
        commands,
        machine: bench_compare::machine_description(),
        date,
        loadavg: load,
        rustc: rustc_version(),
    })
}

/// The real-network runs of the page: `case.toml` is the import of the system's file
/// with `--default-dynamics classical`, in a temporary directory.
const REAL_NETWORK_ARGS: [&str; 10] = [
    "simulate",
    "--case",
    "case.toml",
    "--fault-bus",
    "BUS",
    "--t1",
    "0.2",
    "--tend",
    "5",
    "--json",
];

/// The real networks of the page: key, file under `runtime/cases/`, faulted bus.
pub const REAL_NETWORKS: [(&str, &str, &str); 2] = [
    ("activsg2000", "activsg2000/case_ACTIVSg2000.m", "1001"),
    ("activsg10k", "activsg10k/case_ACTIVSg10k.m", "10001"),
];

/// The command of a real-network run, as the page shows it.
fn real_network_args(bus: &str) -> Vec<String> {
    REAL_NETWORK_ARGS
        .iter()
        .map(|a| if *a == "BUS" { bus } else { a }.to_string())
        .collect()
}

/// Run `dfl args` in `dir`: wall time (s, spawn to exit), peak resident set (KiB, the
/// child's own `wait4` rusage) and stdout.
fn timed_process(dfl: &Path, dir: &Path, args: &[String]) -> Result<(f64, Option<f64>, Vec<u8>)> {
    use std::io::Read;
    let t0 = std::time::Instant::now();
    let mut child = Command::new(dfl)
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()?;
    let mut out = Vec::new();
    let mut err = Vec::new();
    if let Some(mut o) = child.stdout.take() {
        o.read_to_end(&mut out)?;
    }
    if let Some(mut e) = child.stderr.take() {
        e.read_to_end(&mut err)?;
    }
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: wait4 writes only the status and the rusage it is given; the child is
    // reaped here, and `child` is not waited on afterwards.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let wall = t0.elapsed().as_secs_f64();
    anyhow::ensure!(rc == pid, "waiting for dfl failed");
    anyhow::ensure!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "dfl {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&err)
    );
    let rss = (ru.ru_maxrss > 0).then_some(ru.ru_maxrss as f64);
    Ok((wall, rss, out))
}

/// A real network as a user runs it: imported with the stated classical dynamics into a
/// temporary directory, then the whole `dfl simulate` process of a 5 s bus fault timed
/// (spawn to exit, reading the case and the load flows included) after one warm-up run:
/// `{median_s, runs, steps, machines, peak_rss_kb}`.
fn real_network(dfl: &Path, root: &Path, file: &str, bus: &str) -> Result<Value> {
    let dir = std::env::temp_dir().join(format!("dfl-bench-real-{}-{}", bus, std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let case = dir.join("case.toml");
    let o = Command::new(dfl)
        .arg("case")
        .arg("import")
        .arg(root.join("runtime/cases").join(file))
        .args(["--default-dynamics", "classical", "--out"])
        .arg(&case)
        .output()?;
    anyhow::ensure!(
        o.status.success(),
        "dfl case import of {file} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let args = real_network_args(bus);
    let mut times = Vec::new();
    let mut rss = None;
    let mut last = Value::Null;
    for k in 0..4 {
        let (wall, r, out) = timed_process(dfl, &dir, &args)?;
        if k > 0 {
            times.push(wall);
        }
        rss = match (rss, r) {
            (Some(a), Some(b)) => Some(f64::max(a, b)),
            (a, b) => a.or(b),
        };
        last = serde_json::from_slice(&out)?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    times.sort_by(f64::total_cmp);
    Ok(json!({
        "median_s": times[times.len() / 2],
        "runs": times.len(),
        "steps": last["steps"],
        "machines": last["delta0_deg"].as_array().map_or(0, Vec::len),
        "peak_rss_kb": rss,
    }))
}

/// The whole of `docs/performance.md`.
pub fn page(m: &Measured) -> String {
    let ok = |r: &Result<Value, String>| r.as_ref().ok().cloned();
    let none = ok(&m.study_none);
    let prop = ok(&m.study_proposed);
    let cct = ok(&m.cct);
    let sweep = ok(&m.sweep);
    let scaling = ok(&m.scaling);
    let s300 = ok(&m.scaling_300);
    let (cmp_dfl, cmp) = match &m.compare {
        Ok((a, b)) => (Some(a.clone()), Some(b.clone())),
        Err(_) => (None, None),
    };
    let cvodes_us = cmp.as_ref().and_then(|c| {
        c["results"]
            .as_array()?
            .iter()
            .find(|r| r["method"] == "casadi cvodes")
            .and_then(|r| num(r, "median_us"))
    });
    let cmp_dfl_us = cmp_dfl.as_ref().and_then(|d| num(d, "median_us"));
    let sweep_json = cmp.as_ref().and_then(|c| c.get("sweep").cloned());
    let wp: Option<Vec<WpRow>> = sweep_json.as_ref().map(bench_compare::wp_rows);
    let ratio = match (cvodes_us, cmp_dfl_us) {
        (Some(c), Some(d)) if d > 0.0 => Some(c / d),
        _ => None,
    };
    // The no-control figure of the target rows: the bench-compare run (same run as CVODES)
    // when it worked, else the study bench.
    let (none_us, none_src) = match cmp_dfl_us {
        Some(v) => (Some(v), "bench-compare run"),
        None => (
            none.as_ref().and_then(|v| num(v, "median_us")),
            "study bench",
        ),
    };
    let none_dev = cmp_dfl
        .as_ref()
        .and_then(|d| num(d, "max_dev_deg"))
        .or_else(|| none.as_ref().and_then(|v| num(v, "max_dev_deg")));
    let prop_us = prop.as_ref().and_then(|v| num(v, "median_us"));
    let cct_us = cct.as_ref().and_then(|v| num(v, "median_us"));
    let sweep2 = sweep.as_ref().and_then(|v| {
        v["threads"]
            .as_array()?
            .iter()
            .find(|r| r["threads"] == 2)
            .and_then(|r| num(r, "seconds"))
    });
    let sizes: Vec<Value> = scaling
        .as_ref()
        .and_then(|v| v["sizes"].as_array().cloned())
        .unwrap_or_default()
        .into_iter()
        .chain(
            s300.as_ref()
                .and_then(|v| v["sizes"].as_array().cloned())
                .unwrap_or_default(),
        )
        .collect();
    let n100 = sizes
        .iter()
        .find(|r| r["n"] == 100)
        .and_then(|r| num(r, "seconds"));
    let pts: Vec<(f64, f64)> = sizes
        .iter()
        .filter_map(|r| Some((num(r, "n")?, num(r, "us_per_step")?)))
        .collect();
    let exponent = loglog_slope(&pts);
    let large: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 >= 30.0).collect();
    let exponent_large = loglog_slope(&large);
    // The network part of a step: one residual / one Jacobian evaluation of the plant.
    let slope_of = |key: &str| {
        let p: Vec<(f64, f64)> = sizes
            .iter()
            .filter_map(|r| Some((num(r, "n")?, num(r, key)?)))
            .collect();
        loglog_slope(&p)
    };
    let residual_exponent = slope_of("residual_us");
    let jacobian_exponent = slope_of("jacobian_us");
    let rss_study = mb(none.as_ref().and_then(|v| num(v, "peak_rss_kb")));
    let rss_300 = mb(s300.as_ref().and_then(|v| num(v, "peak_rss_kb")));
    let tend_300 = s300.as_ref().and_then(|v| num(v, "tend_override"));

    let mut s = String::new();
    s.push_str(&format!(
        "# Performance\n\n\
         Written by `cargo xtask bench-report` (the whole page; do not edit it by hand). \
         Run on {} on {} ({}; load average {} at the start, the cores shared with other \
         work). Times are wall clock medians. Each figure names the command that produced \
         it, run from the repository root (`dfl` is the release build \
         `cargo build --release -p dfl-runtime --bin dfl`).\n\n## Targets\n\n",
        m.date, m.machine, m.rustc, m.loadavg
    ));
    s.push_str(TARGET_HEADER);
    s.push_str(&control_and_scale_rows(m, wp.as_deref()));
    let none_key = if cmp_dfl_us.is_some() {
        "compare"
    } else {
        "study_none"
    };
    let mut row = |keys: &[&str], t: &str, meas: String, v: String| {
        s.push_str(&format!(
            "| {t} | {meas} | {v} | {} |\n",
            commands_cell(m, keys)
        ));
    };
    row(
        &[none_key],
        "study simulation, no control ≤ 100 µs",
        format!("{} µs ({none_src})", opt(none_us, 1)),
        verdict_max(none_us, 100.0, "µs", 1),
    );
    row(
        &["compare"],
        "… ≥ 18× faster than CasADi CVODES in the same run",
        match (ratio, cvodes_us) {
            (Some(r), Some(c)) => format!("{r:.2}× (CVODES {c:.1} µs)"),
            _ => "CVODES not run".into(),
        },
        verdict_min(ratio, 18.0, "×", 2),
    );
    row(
        &[none_key],
        "… at max_dev_deg ≤ 0.01",
        format!(
            "{} deg",
            none_dev.map_or("-".into(), |d| format!("{d:.2e}"))
        ),
        verdict_max(none_dev, 0.01, "deg", 4),
    );
    let (meas, verdict) = accuracy_target(wp.as_deref());
    row(
        &["compare"],
        "study simulation, no control, at max_dev_deg ≤ 0.01: fastest dfl setting vs fastest CVODES setting",
        meas,
        verdict,
    );
    row(
        &["study_proposed"],
        "study simulation, proposed law ≤ 200 µs",
        format!("{} µs", opt(prop_us, 1)),
        verdict_max(prop_us, 200.0, "µs", 1),
    );
    row(
        &["cct"],
        "one CCT to 0.1 ms ≤ 3 ms",
        format!(
            "{} ms ({} simulations)",
            opt(cct_us.map(|u| u / 1000.0), 2),
            cct.as_ref()
                .and_then(|v| v["simulations"].as_u64())
                .map_or("-".into(), |n| n.to_string())
        ),
        verdict_max(cct_us.map(|u| u / 1000.0), 3.0, "ms", 2),
    );
    row(
        &["sweep"],
        &format!(
            "{}-scenario sweep ≤ 1 s on 2 threads",
            sweep
                .as_ref()
                .and_then(|v| v["scenarios"].as_u64())
                .unwrap_or(0)
        ),
        format!(
            "{} s (median of {} runs)",
            opt(sweep2, 3),
            sweep
                .as_ref()
                .and_then(|v| v["repeat"].as_u64())
                .unwrap_or(1)
        ),
        verdict_max(sweep2, 1.0, "s", 3),
    );
    row(
        &["scaling"],
        "N = 100, 5 s simulation ≤ 100 ms",
        format!("{} ms", opt(n100.map(|x| x * 1000.0), 1)),
        verdict_max(n100.map(|x| x * 1000.0), 100.0, "ms", 1),
    );
    row(
        &["scaling", "scaling_300"],
        "per-step exponent against N, network part (one residual evaluation) ≤ 2",
        format!(
            "{} (Jacobian evaluation: {})",
            opt(residual_exponent, 2),
            opt(jacobian_exponent, 2)
        ),
        verdict_max(residual_exponent, 2.0, "", 2),
    );
    row(
        &["scaling", "scaling_300"],
        "per-step exponent against N, whole step (reported: includes the O(N^3) factorizations)",
        format!(
            "{} (all sizes; {} for N ≥ 30)",
            opt(exponent, 2),
            opt(exponent_large, 2)
        ),
        "-".to_string(),
    );
    row(
        &["study_none"],
        "peak RSS of the study simulation ≤ 20 MB",
        format!("{} MB", opt(rss_study, 1)),
        verdict_max(rss_study, 20.0, "MB", 1),
    );
    row(
        &["scaling_300"],
        "peak RSS of N = 300 (reported, no target)",
        format!(
            "{} MB{}",
            opt(rss_300, 1),
            tend_300.map_or(String::new(), |t| format!(" (horizon {t} s)"))
        ),
        "-".into(),
    );
    let (meas, verdict) = andes_full_target(&m.andes_full);
    row(
        &["andes_full"],
        &format!(
            "full IEEE 14 (GENROU, exciters, governors, stabilizers), 10 s bus fault cleared: \
             dfl (the whole `dfl simulate` process) ≥ {:.0}× faster than ANDES' TDS.run() at \
             equal accuracy",
            bench_andes::FULL_TARGET_RATIO
        ),
        meas,
        verdict,
    );
    s.push_str("\nMB = 10^6 bytes (`ru_maxrss` of the `dfl bench` process). ");
    let default_tol =
        cmp.as_ref()
            .map_or(String::new(), |c| match (num(c, "rtol"), num(c, "atol")) {
                (Some(r), Some(a)) => format!(" (at the default rtol {}, atol {})", tol(r), tol(a)),
                _ => String::new(),
            });
    s.push_str(&format!(
        "The no-control time and the CVODES ratio come from one `cargo xtask bench-compare` run{default_tol}; \
         the row at max_dev_deg ≤ 0.01 from its work-precision sweep (below): for dfl and for CVODES \
         the fastest tolerance whose largest angle error against the tight reference is ≤ {MAX_ERR_DEG} deg, \
         picked from the measured numbers; the other figures from the `dfl bench` runs below.\n",
    ));

    // Details, each under the commands of its runs.
    s.push_str("\n## Details\n");
    s.push_str(&format!(
        "\n**Study simulation** (op II, λ = 0.005, t1 = 0.64 s, 5 s; {}):\n\n",
        commands_cell(
            m,
            &[
                "study_none",
                "study_existing",
                "study_alternative",
                "study_proposed",
                "study_none_rodas5p",
                "study_proposed_rodas5p"
            ]
        )
    ));
    s.push_str("| law | method | median µs | min µs | steps | rhs evals | Jacobians | LU | max_dev_deg | peak RSS (KiB) |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    let existing = ok(&m.study_existing);
    let alternative = ok(&m.study_alternative);
    let (rodas_none, rodas_prop) = (ok(&m.study_none_rodas5p), ok(&m.study_proposed_rodas5p));
    for (name, method, v) in [
        ("none", "radau5", &none),
        ("existing", "radau5", &existing),
        ("alternative", "radau5", &alternative),
        ("proposed", "radau5", &prop),
        ("none", "rodas5p", &rodas_none),
        ("proposed", "rodas5p", &rodas_prop),
    ] {
        if let Some(v) = v {
            s.push_str(&format!(
                "| {name} | {method} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                opt(num(v, "median_us"), 1),
                opt(num(v, "min_us"), 1),
                v["steps"],
                v["rhs_evals"],
                v["jacobian_evals"],
                v["lu_factorizations"],
                num(v, "max_dev_deg").map_or("-".into(), |d| format!("{d:.2e}")),
                v["peak_rss_kb"]
            ));
        }
    }
    if let Some(v) = &cct {
        s.push_str(&format!(
            "\n**CCT** ({}; op II, λ = 0.005, no control, bisection to 0.1 ms): \
             median {} µs, min {} µs, max {} µs over {} searches; {} simulations each; bracket [{}, {}] s.\n",
            commands_cell(m, &["cct"]),
            opt(num(v, "median_us"), 0),
            opt(num(v, "min_us"), 0),
            opt(num(v, "max_us"), 0),
            v["repeat"],
            v["simulations"],
            opt(num(v, "lower_s"), 5),
            opt(num(v, "upper_s"), 5)
        ));
    }
    if let Some(v) = &sweep {
        s.push_str(&format!(
            "\n**Sweep** ({}; {} scenarios, λ × t1 grid on op II, no control, \
             stop when unstable, {} stable; each scenario prepared and simulated as `dfl sweep` does; \
             median and fastest of {} runs per thread count). \
             CPU use is the process's CPU seconds per wall second: below the thread count when \
             the cores were busy with other work:\n\n| threads | seconds (median) | seconds (fastest) | scenarios/s (median) | CPU use (cores) |\n|---:|---:|---:|---:|---:|\n",
            commands_cell(m, &["sweep"]),
            v["scenarios"],
            v["stable_scenarios"],
            v["repeat"]
        ));
        for r in v["threads"].as_array().into_iter().flatten() {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} |\n",
                r["threads"],
                opt(num(r, "seconds"), 3),
                opt(num(r, "min_seconds"), 3),
                opt(num(r, "scenarios_per_s"), 0),
                opt(num(r, "cpu_cores_used"), 2)
            ));
        }
    }
    if !sizes.is_empty() {
        s.push_str(&format!(
            "\n**Scaling** ({}; the systems of `dfl case --synthetic N`, seed 1, op I, \
             fault ring-1, no control; residual and Jacobian: one evaluation of the plant on the \
             post-fault network, the network part of a step):\n\n| N | horizon (s) | time per simulation (s) | steps | µs per step | LU factorizations | µs per residual | µs per Jacobian |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n",
            commands_cell(m, &["scaling", "scaling_300"])
        ));
        for r in &sizes {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r["n"],
                r["t_end"],
                opt(num(r, "seconds"), 4),
                r["steps"],
                opt(num(r, "us_per_step"), 1),
                r["lu_factorizations"],
                opt(num(r, "residual_us"), 2),
                opt(num(r, "jacobian_us"), 1)
            ));
        }
        s.push_str(&format!(
            "\nFitted exponents (least squares of ln µs against ln N): per step {} over all sizes, {} over N ≥ 30; per residual evaluation {}, per Jacobian evaluation {}.{}\n",
            opt(exponent, 2),
            opt(exponent_large, 2),
            opt(residual_exponent, 2),
            opt(jacobian_exponent, 2),
            tend_300.map_or(String::new(), |t| format!(
                " N = 300 was run over {t} s instead of 5 s (the 5 s run was estimated above 30 s); \
                 its time per step is comparable, its time per simulation is not."
            ))
        ));
    }
    s.push_str(&unreduced_section(
        &ok(&m.scaling_grid),
        &ok(&m.scaling_random),
        &commands_cell(m, &["scaling_grid", "scaling_random"]),
    ));
    if let (Some(d), Some(c)) = (&cmp_dfl, &cmp) {
        match bench_compare::rows(d, c) {
            Ok(rows) => {
                s.push_str(&format!(
                    "\n**Comparison** ({}; the study scenario without control, same tolerances and output grid):\n\n",
                    commands_cell(m, &["compare"])
                ));
                s.push_str(&bench_compare::table(&rows));
            }
            Err(e) => s.push_str(&format!("\nbench-compare: {e:#}\n")),
        }
    }
    if let (Some(wp), Some(sw)) = (&wp, &sweep_json) {
        s.push_str(&work_precision_section(wp, sw));
    }
    if let Ok(c) = &m.andes_full {
        s.push_str(&format!(
            "\n**Full IEEE 14 against ANDES** ({}):\n\n",
            commands_cell(m, &["andes_full"])
        ));
        s.push_str(&bench_andes::full_report(c));
    }
    let mut failures = vec![];
    for (name, r) in [
        ("study (none)", &m.study_none),
        ("study (proposed)", &m.study_proposed),
        ("study (none, rodas5p)", &m.study_none_rodas5p),
        ("study (proposed, rodas5p)", &m.study_proposed_rodas5p),
        ("cct", &m.cct),
        ("sweep", &m.sweep),
        ("scaling", &m.scaling),
        ("scaling N = 300", &m.scaling_300),
        ("scaling, unreduced, grid", &m.scaling_grid),
        ("scaling, unreduced, random", &m.scaling_random),
    ] {
        if let Err(e) = r {
            failures.push(format!("{name}: {}", e.lines().next().unwrap_or("")));
        }
    }
    if let Err(e) = &m.compare {
        failures.push(format!("bench-compare: {}", e.lines().next().unwrap_or("")));
    }
    if let Err(e) = &m.andes_full {
        failures.push(format!(
            "full IEEE 14 against ANDES: {}",
            e.lines().next().unwrap_or("")
        ));
    }
    if !failures.is_empty() {
        s.push_str("\nNot measured in this run:\n");
        for f in failures {
            s.push_str(&format!("- {f}\n"));
        }
    }
    s
}

/// The work-precision part of the details: heading, table, legend, the fastest settings
/// and the sweep's notes.
pub fn work_precision_section(wp: &[WpRow], sweep: &Value) -> String {
    let mut tols: Vec<String> = Vec::new();
    for e in sweep.as_array().into_iter().flatten() {
        if let Some(r) = num(e, "rtol").map(tol).filter(|t| !tols.contains(t)) {
            tols.push(r);
        }
    }
    let mut s = format!(
        "\n**Work-precision** (`cargo xtask bench-compare --tolerances {}`, same run: dfl, CasADi \
         CVODES and IDAS at each rtol with atol = rtol/10; largest angle error against one tight \
         reference, dfl at rtol 1e-10, atol 1e-12, for every tolerance):\n\n",
        tols.join(",")
    );
    s.push_str(&bench_compare::wp_table(wp, MAX_ERR_DEG));
    s.push('\n');
    s.push_str(&bench_compare::wp_legend(MAX_ERR_DEG));
    s.push('\n');
    for l in bench_compare::wp_summary(wp, MAX_ERR_DEG)
        .into_iter()
        .chain(
            bench_compare::wp_notes(sweep)
                .into_iter()
                .map(|n| format!("note: {n}")),
        )
    {
        s.push_str(&format!("- {l}\n"));
    }
    s
}

/// `cargo xtask bench-report`.
pub fn run(o: &ReportOptions) -> Result<()> {
    let m = measure(o)?;
    let text = page(&m);
    if o.dry_run {
        print!("{text}");
        return Ok(());
    }
    let path = o.root.join(PAGE);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    write_atomic(&path, &text)?;
    print!("{text}");
    eprintln!("{PAGE} written");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_the_whole_file() {
        let dir = crate::python::TempDir::new("bench-report-test").unwrap();
        let p = dir.0.join("performance.md");
        std::fs::write(&p, "old page, longer than the new one\n").unwrap();
        write_atomic(&p, "# new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "# new\n");
        // No temporary file left beside it.
        let names: Vec<_> = std::fs::read_dir(&dir.0).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn profile_row_lists_phases_by_share() {
        let p = serde_json::json!({
            "runs": 10, "wall_s": 0.004, "attributed_share": 0.97,
            "phases": {
                "residuals": {"s": 0.001, "share": 0.25, "count": 3000.0},
                "event_tests": {"s": 0.002, "share": 0.5, "count": 300.0},
                "rest": {"s": 0.0008, "share": 0.2, "count": 0.0},
            }
        });
        let r = profile_row("proposed law", &p, Some(0.25), Some("390 steps".into())).unwrap();
        assert_eq!(
            r,
            "| ↳ profile, proposed law (`--profile`, 10 profiled runs, 4000 µs each; 97 % attributed) \
             | event_tests 50.0 % (2000 µs, 300×); residuals 25.0 % (1000 µs, 3000×); rest 20.0 % (800 µs) \
             | the target allows 25 % of today's time: 75 of every 100 µs must go; 390 steps | the run above |\n"
        );
        // A run without a profile gives no row.
        assert!(profile_row("x", &serde_json::Value::Null, Some(0.5), None).is_none());
    }

    #[test]
    fn verdicts_and_slope() {
        assert!(verdict_max(Some(50.0), 100.0, "µs", 1).starts_with("met"));
        assert_eq!(
            verdict_max(Some(150.0), 100.0, "µs", 1),
            "missed by 50.0 µs (1.50× the limit)"
        );
        assert_eq!(verdict_min(Some(20.0), 18.0, "×", 1), "met");
        assert!(verdict_min(Some(9.0), 18.0, "×", 1).contains("50 %"));
        let k = loglog_slope(&[(1.0, 1.0), (10.0, 100.0), (100.0, 10000.0)]).unwrap();
        assert!((k - 2.0).abs() < 1e-12);
    }

    fn wp(dfl: &[(f64, f64, f64)], cvodes: &[(f64, f64, f64)]) -> Vec<WpRow> {
        let row = |m: &str, &(rtol, us, err): &(f64, f64, f64)| WpRow {
            rtol,
            atol: rtol / 10.0,
            method: m.into(),
            median_us: us,
            solver_us: None,
            max_err_ref_deg: Some(err),
            steps: "-".into(),
            repeat: 1,
            formulation: None,
        };
        dfl.iter()
            .map(|r| row(DFL, r))
            .chain(cvodes.iter().map(|r| row(CVODES, r)))
            .collect()
    }

    #[test]
    fn accuracy_target_row() {
        // dfl: 1e-3 is fastest but too inaccurate, so 1e-4; CVODES: 1e-5.
        let rows = wp(
            &[(1e-3, 60.0, 0.02), (1e-4, 80.0, 0.004), (1e-6, 300.0, 4e-4)],
            &[
                (1e-4, 700.0, 0.012),
                (1e-5, 1600.0, 0.002),
                (1e-6, 1000.0, 0.003),
            ],
        );
        let (m, v) = accuracy_target(Some(&rows));
        assert_eq!(
            m,
            "dfl 80.0 µs (rtol 1e-4, error 4.00e-3 deg); CVODES 1000.0 µs (rtol 1e-6, error 3.00e-3 deg); ratio 12.50×"
        );
        assert_eq!(
            v,
            "≤ 100 µs: met (80 % of the limit); ≥ 18×: missed by 5.50× (69 % of the target)"
        );
        // Both targets met.
        let rows = wp(&[(1e-4, 50.0, 0.004)], &[(1e-6, 1000.0, 0.003)]);
        assert_eq!(
            accuracy_target(Some(&rows)).1,
            "≤ 100 µs: met (50 % of the limit); ≥ 18×: met"
        );
        // No dfl setting within 0.01 deg.
        let rows = wp(&[(1e-3, 60.0, 0.02)], &[(1e-6, 1000.0, 0.003)]);
        let (m, v) = accuracy_target(Some(&rows));
        assert!(m.starts_with("no dfl setting reached ≤ 0.01 deg (smallest error 2.00e-2 deg, at rtol 1e-3); CVODES 1000.0 µs"), "{m}");
        assert!(!m.contains("ratio"));
        assert_eq!(
            v,
            "≤ 100 µs: missed (no dfl setting within 0.01 deg); ≥ 18×: missed (no dfl setting within 0.01 deg)"
        );
        // No CVODES setting within 0.01 deg: the time is judged, the ratio is not.
        let rows = wp(&[(1e-4, 150.0, 0.004)], &[(1e-3, 400.0, 0.05)]);
        let (m, v) = accuracy_target(Some(&rows));
        assert!(m.ends_with("no casadi cvodes setting reached ≤ 0.01 deg (smallest error 5.00e-2 deg, at rtol 1e-3)"), "{m}");
        assert_eq!(
            v,
            "≤ 100 µs: missed by 50.0 µs (1.50× the limit); ≥ 18×: not measured (no CVODES setting within 0.01 deg)"
        );
        // CVODES not run; sweep not run.
        let rows = wp(&[(1e-4, 150.0, 0.004)], &[]);
        assert!(
            accuracy_target(Some(&rows))
                .1
                .ends_with("≥ 18×: not measured (CVODES not run)")
        );
        assert_eq!(
            accuracy_target(None),
            ("work-precision sweep not run".into(), "not measured".into())
        );
    }

    /// The large-system rows come from the unreduced-form runs: the grid's
    /// figures judged, the random topology's beside them, the exponent fitted to the
    /// grid's N = 30..1000.
    #[test]
    fn large_system_rows_from_the_unreduced_runs() {
        use serde_json::json;
        let run = |k: f64, rss: f64| {
            // µs per step = k N^1.25; 100 steps.
            let sizes: Vec<Value> = [30.0f64, 100.0, 300.0, 1000.0]
                .iter()
                .map(|&n| {
                    let us = k * n.powf(1.25);
                    json!({"n": n as u64, "us_per_step": us, "seconds": us * 100.0 / 1e6,
                           "prepare_seconds": 0.1, "steps": 100, "lu_factorizations": 20,
                           "jacobian_nnz": 50 * n as u64, "lu_nnz": 150 * n as u64,
                           "profile": {"runs": 1, "wall_s": us * 100.0 / 1e6,
                               "attributed_share": 0.98,
                               "phases": {"factor": {"s": us * 60.0 / 1e6, "share": 0.6,
                                                     "count": 20.0}}}})
                })
                .collect();
            Ok::<Value, String>(json!({"sizes": sizes, "exponent": 1.25, "peak_rss_kb": rss}))
        };
        let skipped = || Err::<Value, String>("skipped".into());
        let m = Measured {
            study_none: skipped(),
            study_proposed: skipped(),
            study_none_rodas5p: skipped(),
            study_proposed_rodas5p: skipped(),
            study_existing: skipped(),
            study_alternative: skipped(),
            cct: skipped(),
            cct_proposed: skipped(),
            sweep_proposed: skipped(),
            sweep: skipped(),
            scaling: skipped(),
            scaling_300: skipped(),
            scaling_grid: run(1.0, 80_000.0),
            scaling_random: run(4.0, 300_000.0),
            scaling_law: Err("dfl bench --law proposed failed (exit status: 1):\nError: runs with law proposed are not supported\n".into()),
            activsg2000: Err("not run".into()),
            activsg10k: Err("not run".into()),
            compare: Err("skipped".into()),
            andes_full: Err("skipped".into()),
            commands: BTreeMap::new(),
            machine: "test machine".into(),
            date: "today".into(),
            loadavg: "0".into(),
            rustc: "rustc".into(),
        };
        let t = control_and_scale_rows(&m, None);
        // 300^1.25 µs x 100 steps = 124.9 ms: missed; 1000^1.25 x 100 = 0.562 s: missed.
        assert!(
            t.contains("| N = 300, 5 s simulation ≤ 100 ms (unreduced form, grid topology) | 124.9 ms; random topology 499.4 ms | missed"),
            "{t}"
        );
        assert!(
            t.contains("| N = 1000, 5 s simulation ≤ 0.5 s (unreduced form, grid topology) | 0.562 s; random topology 2.249 s | missed"),
            "{t}"
        );
        // Each missed row carries its run's profile.
        let lines: Vec<&str> = t.lines().collect();
        let at = |needle: &str| lines.iter().position(|l| l.contains(needle)).unwrap();
        let p = at("| N = 300, 5 s simulation");
        assert!(
            lines[p + 1].starts_with("| ↳ profile, N = 300, one run (`--profile`, 1 profiled runs, 124854 µs each; 98 % attributed) | factor 60.0 % (74912 µs, 20×) | the target allows 80 % of today's time"),
            "{}",
            lines[p + 1]
        );
        let q = at("| N = 1000, 5 s simulation");
        assert!(
            lines[q + 1].starts_with("| ↳ profile, N = 1000, one run"),
            "{}",
            lines[q + 1]
        );
        assert!(
            t.contains("| 81.9 MB (random topology 307.2 MB) | met"),
            "{t}"
        );
        assert!(
            t.contains("| 1.25 grid topology (1.25 random) | met"),
            "{t}"
        );
        // A refused run: its error's last line, not measured.
        assert!(
            t.contains(
                "| not run: Error: runs with law proposed are not supported | not measured |"
            ),
            "{t}"
        );
        let s = page(&m);
        assert!(s.contains("| grid | 1000 | 0.5623 | 0.100 | 100 |"), "{s}");
        assert!(s.contains("| random | 30 |"), "{s}");
        // With the law: 2.5 times the uncontrolled run at every size, missed.
        let m = Measured {
            scaling_law: run(2.5, 0.0),
            ..m
        };
        let t = control_and_scale_rows(&m, None);
        assert!(
            t.contains("| N = 300: 0.312 s (2.50×); N = 1000: 1.406 s (2.50×) | missed by 0.50 × (1.25× the limit) |"),
            "{t}"
        );
        // Not run: not measured, no table.
        let m = Measured {
            scaling_grid: skipped(),
            scaling_random: skipped(),
            scaling_law: skipped(),
            activsg2000: Err("not run".into()),
            activsg10k: Err("not run".into()),
            ..m
        };
        let t = control_and_scale_rows(&m, None);
        assert!(t.contains("| N = 1000, 5 s simulation ≤ 0.5 s (unreduced form, grid topology) | - s | not measured"), "{t}");
        assert!(!page(&m).contains("Scaling, unreduced form"));
    }

    #[test]
    fn missed_rows_carry_their_profile() {
        use serde_json::json;
        let prof = json!({"runs": 2, "wall_s": 0.004, "attributed_share": 0.99,
            "phases": {"event_tests": {"s": 0.002, "share": 0.5, "count": 300.0}}});
        let study = |ratio: f64| {
            Ok(json!({"ratio_to_none": ratio, "median_us": 600.0 * ratio,
                "none_median_us": 600.0, "steps": 390, "limiter_switches": 55,
                "max_dev_deg": 4e-4, "profile": prof.clone()}))
        };
        let skipped = || Err::<Value, String>("skipped".into());
        let m = Measured {
            study_none: Ok(json!({"steps": 151})),
            study_proposed: study(6.4),
            study_none_rodas5p: skipped(),
            study_proposed_rodas5p: skipped(),
            // Met: no profile row under it.
            study_existing: study(1.2),
            study_alternative: skipped(),
            cct: skipped(),
            cct_proposed: Ok(json!({"median_us": 29400.0, "simulations": 15,
                "profile": {"runs": 15, "wall_s": 0.0026, "search_wall_s": 0.039,
                    "attributed_share": 0.99,
                    "phases": {"residuals": {"s": 0.00064, "share": 0.25, "count": 1650.0}}}})),
            sweep_proposed: skipped(),
            sweep: skipped(),
            scaling: skipped(),
            scaling_300: skipped(),
            scaling_grid: skipped(),
            scaling_random: skipped(),
            scaling_law: skipped(),
            activsg2000: Err("not run".into()),
            activsg10k: Err("not run".into()),
            compare: Err("skipped".into()),
            andes_full: Err("skipped".into()),
            commands: BTreeMap::new(),
            machine: "test machine".into(),
            date: "today".into(),
            loadavg: "0".into(),
            rustc: "rustc".into(),
        };
        let t = control_and_scale_rows(&m, None);
        let lines: Vec<&str> = t.lines().collect();
        let at = |needle: &str| lines.iter().position(|l| l.contains(needle)).unwrap();
        let p = at("| study simulation, proposed law");
        assert!(
            lines[p + 1].starts_with("| ↳ profile, proposed law (`--profile`, 2 profiled runs, 4000 µs each; 99 % attributed) | event_tests 50.0 % (2000 µs, 300×) | the target allows 23 % of today's time"),
            "{t}"
        );
        assert!(
            lines[p + 1].ends_with("; 390 steps vs 151 uncontrolled | the run above |"),
            "{t}"
        );
        let e = at("| study simulation, existing law");
        assert!(lines[e].contains("| met"), "{t}");
        assert!(!lines[e + 1].contains("↳ profile"), "{t}");
        let c = at("| one CCT to 0.1 ms with the proposed law");
        assert!(
            lines[c + 1].starts_with("| ↳ profile, CCT search, per simulation"),
            "{t}"
        );
        assert!(
            lines[c + 1].contains("15 simulations; search 39.00 ms profiled"),
            "{t}"
        );
        // Not profiled (skipped): no row.
        let sw = at("scenario sweep with the proposed law");
        assert!(!lines[sw + 1].contains("↳ profile"), "{t}");
    }

    #[test]
    fn section_with_a_sweep() {
        use serde_json::json;
        let dfl = json!({"median_us": 320.0, "steps": 159, "repeat": 50, "max_dev_deg": 4e-4});
        let cmp = json!({
            "rtol": 1e-6, "atol": 1e-7,
            "dfl": {"max_err_ref_deg": 4e-4},
            "results": [{"method": "casadi cvodes", "median_us": 960.0, "steps": 300,
                         "rhs_evals": 359, "repeat": 20, "max_diff_deg": 2e-3,
                         "max_err_ref_deg": 3e-3}],
            "sweep": [
                {"rtol": 1e-4, "atol": 1e-5,
                 "dfl": {"median_us": 160.0, "steps": 90, "max_err_ref_deg": 5e-3},
                 "results": [{"method": "casadi cvodes", "median_us": 640.0, "steps": 200,
                              "max_err_ref_deg": 2e-2}]},
                {"rtol": 1e-6, "atol": 1e-7, "main_run": true,
                 "dfl": {"median_us": 320.0, "steps": 159, "max_err_ref_deg": 4e-4},
                 "results": [{"method": "casadi cvodes", "median_us": 960.0, "steps": 300,
                              "max_err_ref_deg": 3e-3}]}
            ]
        });
        let skipped = || Err::<Value, String>("skipped".into());
        let m = Measured {
            study_none: skipped(),
            study_proposed: skipped(),
            study_none_rodas5p: Ok(json!({"median_us": 250.0, "min_us": 240.0, "steps": 110,
                "rhs_evals": 880, "jacobian_evals": 110, "lu_factorizations": 110,
                "max_dev_deg": 3e-4, "peak_rss_kb": 9000})),
            study_proposed_rodas5p: skipped(),
            study_existing: skipped(),
            study_alternative: skipped(),
            cct: skipped(),
            cct_proposed: skipped(),
            sweep_proposed: skipped(),
            sweep: skipped(),
            scaling: skipped(),
            scaling_300: skipped(),
            scaling_grid: skipped(),
            scaling_random: skipped(),
            scaling_law: skipped(),
            activsg2000: Err("not run".into()),
            activsg10k: Err("not run".into()),
            compare: Ok((dfl, cmp)),
            andes_full: Err("not run: no ANDES venv".into()),
            commands: BTreeMap::new(),
            machine: "test machine".into(),
            date: "today".into(),
            loadavg: "0".into(),
            rustc: "rustc".into(),
        };
        let s = page(&m);
        // The default-tolerance rows keep their meaning.
        assert!(
            s.contains("| study simulation, no control ≤ 100 µs | 320.0 µs (bench-compare run) |")
        );
        assert!(s.contains(
            "| … ≥ 18× faster than CasADi CVODES in the same run | 3.00× (CVODES 960.0 µs) |"
        ));
        assert!(s.contains(
            "| study simulation, no control, at max_dev_deg ≤ 0.01: fastest dfl setting vs fastest CVODES setting \
             | dfl 160.0 µs (rtol 1e-4, error 5.00e-3 deg); CVODES 960.0 µs (rtol 1e-6, error 3.00e-3 deg); ratio 6.00× \
             | ≤ 100 µs: missed by 60.0 µs (1.60× the limit); ≥ 18×: missed by 12.00× (33 % of the target) |"
        ), "{s}");
        assert!(s.contains("(at the default rtol 1e-6, atol 1e-7)"));
        assert!(
            s.contains(
                "| none | rodas5p | 250.0 | 240.0 | 110 | 880 | 110 | 110 | 3.00e-4 | 9000 |"
            ),
            "{s}"
        );
        assert!(s.contains("study (proposed, rodas5p): skipped"));
        // The CVODES row at the fastest settings: 960 / 160 = 6× against 14×.
        assert!(s.contains(
            "| study simulation, no control, ≥ 14× faster than CasADi CVODES, each at its fastest tolerance within 0.01 deg \
             | 6.00× (dfl 160.0 µs at rtol 1e-4, CVODES 960.0 µs at rtol 1e-6; work-precision sweep below) \
             | missed by 8.00× (43 % of the target) |"
        ), "{s}");
        assert!(s.contains("| study simulation, proposed law ≤ 1.5× the uncontrolled study, max_dev_deg ≤ 0.01 | not run |"));
        assert!(s.contains("`cargo xtask bench-compare --tolerances 1e-4,1e-6`"));
        assert!(s.contains("| 1e-4 | dfl * | 160.0 | - | 5.00e-3 | 90 | 0 |"));
        assert!(s.contains("| 1e-6 | casadi cvodes * | 960.0 |"));
        assert!(
            s.contains("- CVODES / dfl at ≤ 0.01 deg, each at its fastest such setting: 6.00×")
        );
        // Without a sweep the row says so.
        let mut m = m;
        if let Ok((_, c)) = &mut m.compare {
            c.as_object_mut().unwrap().remove("sweep");
        }
        let s = page(&m);
        assert!(s.contains("| work-precision sweep not run | not measured |"));
        assert!(!s.contains("**Work-precision**"));
    }

    fn skipped_measured() -> Measured {
        let skipped = || Err::<Value, String>("not run (--only andes)".into());
        Measured {
            study_none: skipped(),
            study_proposed: skipped(),
            study_none_rodas5p: skipped(),
            study_proposed_rodas5p: skipped(),
            study_existing: skipped(),
            study_alternative: skipped(),
            cct: skipped(),
            cct_proposed: skipped(),
            sweep_proposed: skipped(),
            sweep: skipped(),
            scaling: skipped(),
            scaling_300: skipped(),
            scaling_grid: skipped(),
            scaling_random: skipped(),
            scaling_law: skipped(),
            activsg2000: Err("not run".into()),
            activsg10k: Err("not run".into()),
            compare: Err("not run (--only andes)".into()),
            andes_full: Err("not run (--only andes)".into()),
            commands: BTreeMap::new(),
            machine: "test machine (2 threads)".into(),
            date: "2026-12-24 01:00 UTC".into(),
            loadavg: "1.00 1.00 1.00".into(),
            rustc: "rustc 1.x".into(),
        }
    }

    /// The page: title, the run's machine and date, one target table with a command per
    /// figure, the full IEEE 14 row (measured, or how to create the venv), the details.
    #[test]
    fn page_rendering() {
        use crate::bench_andes::{
            DflRun, FullAndesRun, FullComparison, FullScenario, full_command, full_rows,
        };
        use serde_json::json;
        let mut m = skipped_measured();
        m.commands.insert(
            "study_proposed",
            "dfl bench --scenario study --law proposed --method radau5 --repeat 200 --profile --json".into(),
        );
        m.commands.insert("andes_full", full_command(5, 3));
        m.study_proposed = Ok(json!({"ratio_to_none": 1.2, "median_us": 720.0,
            "none_median_us": 600.0, "steps": 200, "limiter_switches": 4, "max_dev_deg": 4e-4}));
        m.andes_full = Err(format!(
            "not run: no ANDES venv (modelgen/bench/andes/.venv/bin/python not found); create it with `{}`",
            crate::bench_andes::VENV_HOWTO
        ));
        let p = page(&m);
        assert!(
            p.starts_with("# Performance\n\nWritten by `cargo xtask bench-report`"),
            "{p}"
        );
        assert!(p.contains("Run on 2026-12-24 01:00 UTC on test machine (2 threads) (rustc 1.x;"));
        assert!(p.contains(&format!("## Targets\n\n{TARGET_HEADER}")), "{p}");
        assert!(p.contains(
            "| study simulation, proposed law ≤ 1.5× the uncontrolled study, max_dev_deg ≤ 0.01 \
             | 1.20× (720.0 µs vs 600.0 µs uncontrolled, same run; 200 steps, 4 limiter switches; max_dev_deg 4.00e-4) \
             | met (80 % of the limit); accuracy met \
             | `dfl bench --scenario study --law proposed --method radau5 --repeat 200 --profile --json` |"
        ), "{p}");
        // No command recorded: "-".
        assert!(
            p.contains("| one CCT to 0.1 ms ≤ 3 ms | - ms (- simulations) | not measured | - |"),
            "{p}"
        );
        let andes_row = p.lines().find(|l| l.starts_with("| full IEEE 14")).unwrap();
        assert!(
            andes_row.contains("not run: no ANDES venv")
                && andes_row.contains("python3 -m venv .venv"),
            "{andes_row}"
        );
        assert!(andes_row.ends_with("| not measured | `cargo xtask bench-compare --peer andes --system ieee14-full --dfl-runs 5 --andes-repeat 3` |"), "{andes_row}");
        assert!(p.contains("\n## Details\n"));
        assert!(p.contains("- full IEEE 14 against ANDES: not run: no ANDES venv"));
        assert!(!p.to_lowercase().contains("issue"), "{p}");
        assert!(!p.contains("**Full IEEE 14 against ANDES**"));

        // Measured: the headline row (5 ms) is judged; the details carry the tables.
        let andes = vec![
            FullAndesRun {
                setting: "ANDES trapezoid, fixed h = 5 ms".into(),
                step_s: Some(0.005),
                median_s: 30.0,
                steps: 2000,
                max_err_deg: 6e-3,
                max_err_vs_dfl_deg: 8e-3,
            },
            FullAndesRun {
                setting: "ANDES stock TDS".into(),
                step_s: None,
                median_s: 2.0,
                steps: 330,
                max_err_deg: 0.3,
                max_err_vs_dfl_deg: 0.3,
            },
        ];
        let dfl = vec![
            DflRun {
                rtol: 1e-4,
                median_s: 0.04,
                max_err_deg: 0.05,
            },
            DflRun {
                rtol: 1e-6,
                median_s: 0.06,
                max_err_deg: 1e-3,
            },
        ];
        m.andes_full = Ok(FullComparison {
            scenario: FullScenario {
                args: vec![],
                weights: vec![1.0; 5],
                description: "fault at bus 4".into(),
            },
            rows: full_rows(&dfl, &andes),
            dfl,
            andes_json: json!({"versions": {"andes": "2.0.0"},
                "andes_reference": {"csv": "runtime/cases/reference/andes/full/ieee14_bus4_cleared.csv", "step_s": 0.00125},
                "dfl_reference_vs_andes_reference_deg": 0.004}),
            dfl_repeat: 5,
            andes_repeat: 3,
            machine: "test machine".into(),
        });
        let p = page(&m);
        let andes_row = p.lines().find(|l| l.starts_with("| full IEEE 14")).unwrap();
        assert!(andes_row.contains("| 500× (dfl 60.0 ms at rtol 1e-6 (max dev 1.00e-3 deg); ANDES trapezoid, fixed h = 5 ms: 30.00 s, max dev 6.00e-3 deg vs its 1.25 ms run, 8.00e-3 deg vs dfl's tight run) | met (≥ 300×) |"), "{andes_row}");
        assert!(p.contains("**Full IEEE 14 against ANDES** (`cargo xtask bench-compare --peer andes --system ieee14-full"));
        assert!(p.contains("| ANDES stock TDS | 2.00 s | 330 | 3.00e-1 | 3.00e-1 | rtol 1e-4, atol 1e-5 | 40.0 ms | 5.00e-2 | 50× | missed (17 % of the 300× target) |"), "{p}");
        assert!(p.contains("which differs from ANDES' finest step by 4.00e-3 deg"));
        assert!(!p.contains("- full IEEE 14 against ANDES"));
    }
}
