//! `dfl bench`: wall-clock timings in one process.
//!
//! Scenarios: `study` (below), `cct` (one critical-clearing-time search, bisection to
//! `--tol`), `sweep` (a lambda x t1 grid of `--scenarios` runs at 1 and 2 threads, or
//! `--threads`), `scaling` (a 5 s fault simulation of the synthetic case of each of
//! `--sizes` machines, with the fitted exponent of time per step against N). Every JSON
//! object reports `peak_rss_kb`, the process's peak resident set (`getrusage`).
//!
//! The `study` scenario is the 5 s study run (operating point II, λ = 0.005,
//! t1 = 0.64 s, sequence II, output every 0.01 s). The load flow and the stage
//! networks are prepared once; each timed run is one [`simulate_prepared`], the
//! per-run work. One full [`simulate`] (preparation included) is timed as well.

use crate::args::{CaseOpt, FaultArgs, bad, check_tolerances, spec_from};
use crate::out::print_json;
use clap::{Args, ValueEnum};
use dfl_numerics::fit::loglog_slope;
use dfl_runtime::case::ModelKind;
use dfl_runtime::cct::critical_clearing_time;
use dfl_runtime::error::{Error, Result};
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::output::write_atomic;
use dfl_runtime::profile::Profile;
use dfl_runtime::scenario::plant_name;
use dfl_runtime::scenario::{
    Prepared, SimResult, SimSpec, build_plant, build_unreduced_plant, initial_unreduced_vector,
    initial_vector, prepare, simulate, simulate_prepared,
};
use dfl_runtime::study::study_spec;
use serde_json::{Value, json};
use std::time::Instant;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum BenchScenario {
    /// The 5 s study run: op II, λ = 0.005, t1 = 0.64 s, sequence II.
    Study,
    /// One CCT search (op II, λ = 0.005, bisection to --tol, t1 - t0 up to 3 s).
    Cct,
    /// A λ x t1 grid of --scenarios runs on op II (stop when unstable), per thread count.
    Sweep,
    /// A 5 s fault simulation of `dfl case --synthetic N` (seed 1, op I) for each of --sizes.
    Scaling,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scenario to time.
    #[arg(long, value_enum, default_value = "study")]
    pub scenario: BenchScenario,
    /// Timed repetitions (after a warm-up). Default: 200 (study), 20 (cct), 1 (sweep, per
    /// thread count), scaling: up to 20, fewer so that each size takes about 1 s.
    #[arg(long)]
    pub repeat: Option<usize>,
    /// cct: bisection tolerance on t1 (s).
    #[arg(long, default_value_t = 1e-4)]
    pub tol: f64,
    /// sweep: number of scenarios (a λ x t1 grid, λ in 0.005..0.99, t1 in 0.15..1.0 s).
    #[arg(long, default_value_t = 10_000)]
    pub scenarios: usize,
    /// sweep: thread counts, comma separated (default 1,2).
    #[arg(long, value_delimiter = ',')]
    pub threads: Option<Vec<usize>>,
    /// scaling: machine counts N, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "3,10,30,100,300")]
    pub sizes: Vec<usize>,
    /// scaling: horizon (s) instead of 5 s (reported in the output).
    #[arg(long)]
    pub tend: Option<f64>,
    /// scaling: network of the synthetic cases (random chords or a planar grid).
    #[arg(long, value_enum, default_value = "random")]
    pub topology: dfl_runtime::synthetic::Topology,
    /// Control law.
    #[arg(long, value_enum, default_value = "none")]
    pub law: Law,
    /// Machine model of every machine (default: each machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
    /// scaling, cct, sweep: network form (reduced, unreduced, or auto: by machine count).
    #[arg(long, value_enum, default_value = "reduced")]
    pub network: NetworkForm,
    /// Integrator relative tolerance (the simulator's default).
    #[arg(long, default_value_t = dfl_runtime::scenario::DEFAULT_RTOL)]
    pub rtol: f64,
    /// Integrator absolute tolerance (the simulator's default).
    #[arg(long, default_value_t = dfl_runtime::scenario::DEFAULT_ATOL)]
    pub atol: f64,
    /// Integration method of the timed runs, as `dfl simulate --method` (auto by default:
    /// the BDF in the unreduced network form when nothing switches, Radau IIA
    /// otherwise; the tight reference of `study` is always Radau IIA).
    #[arg(long, value_enum, default_value = "auto")]
    pub method: Method,
    /// Also split the wall time of separate, profiled runs into phases (residuals,
    /// Jacobians, event tests, LU factor / solve, restarts, the rest, output rows;
    /// `profile` in the JSON: study, cct, sweep, and each scaling row). The timed runs
    /// are never profiled.
    #[arg(long)]
    pub profile: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write the prepared problem (machine data, initial state, stage networks, output
    /// grid, tolerances) and dfl's trajectory and timing from this run to F (JSON), for
    /// `cargo xtask bench-compare`. One-axis plant without control only (a pure ODE).
    #[arg(long, value_name = "F")]
    pub export_problem: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub case: CaseOpt,
}

/// Timing summary in microseconds.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    pub median_us: f64,
    pub min_us: f64,
    pub max_us: f64,
}

fn summarize(mut v: Vec<f64>) -> Timing {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    Timing {
        median_us: median,
        min_us: v[0],
        max_us: v[n - 1],
    }
}

/// Largest rotor-angle difference (degrees) between two runs on the same output grid.
pub fn max_angle_deviation_deg(a: &SimResult, b: &SimResult) -> f64 {
    if a.rows.len() != b.rows.len() {
        return f64::INFINITY;
    }
    let n = a.delta0_deg.len();
    let mut dev: f64 = 0.0;
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        for i in 1..=n {
            dev = dev.max((ra[i] - rb[i]).abs());
        }
    }
    dev
}

fn matrix_rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Rotor angles (degrees, relative to the infinite bus) per output row.
fn angle_rows(r: &SimResult) -> Vec<Vec<f64>> {
    let n = r.delta0_deg.len();
    r.rows.iter().map(|row| row[1..=n].to_vec()).collect()
}

/// The prepared problem of `--export-problem`: everything another integrator needs to
/// solve the same ODE (one-axis plant, constant field voltage), and dfl's answer.
pub fn export_problem(
    prep: &Prepared,
    spec: &SimSpec,
    last: &SimResult,
    reference: &SimResult,
    timing: Timing,
    repeat: usize,
) -> Result<serde_json::Value> {
    let plant_models = plant_name(&prep.case, None);
    if plant_models != ModelKind::OneAxis.name() || spec.law != Law::None {
        return Err(bad(format!(
            "--export-problem supports the one-axis plant without control only (got plant {}, law {})",
            plant_models,
            spec.law.name()
        )));
    }
    let plant = build_plant(prep, spec)?;
    if plant.n() != plant.n_diff() {
        return Err(bad(
            "--export-problem: the plant has algebraic unknowns (not a pure ODE)",
        ));
    }
    let y0 = initial_vector(prep, &plant);
    let machines: Vec<serde_json::Value> = plant
        .machines
        .iter()
        .zip(&plant.control)
        .zip(&prep.case.machines)
        .map(|((m, c), cm)| {
            json!({
                "name": cm.name,
                "omega_0": plant.omega_0,
                "h": m.h,
                "d": m.d,
                "t_do_prime": m.t_do_prime,
                "x_d": m.x_d,
                "x_d_prime": m.x_d_prime,
                "p_m": m.p_m,
                "r_a": m.r_a,
                "e_f": c.e_f_fixed,
            })
        })
        .collect();
    let stages: Vec<serde_json::Value> = prep
        .stages
        .iter()
        .filter(|(t, _, _)| *t < spec.t_end)
        .map(|(t, g, b)| json!({"t_start": t, "g": matrix_rows(g), "b": matrix_rows(b)}))
        .collect();
    let times: Vec<f64> = last.rows.iter().map(|r| r[0]).collect();
    Ok(json!({
        "format": "dfl-bench-problem-1",
        "scenario": "study",
        "description": "op II, lambda 0.005, t0 0.1 s, t1 0.64 s, sequence II, no control, one-axis plant",
        "state_layout": "per machine [delta (rad), omega_dev (rad/s), e_q_prime (pu)]",
        "equations": "ddelta = omega_dev; domega = -d/(2h) omega_dev + omega_0/(2h) (p_m - E'q I_q); \
                      dE'q = (e_f - E'q - (x_d - x'_d) I_d) / T'do; I_q,i = sum_j E_j (G_ij cos d_ij + B_ij sin d_ij), \
                      I_d,i = sum_j E_j (G_ij sin d_ij - B_ij cos d_ij), j over machines then the infinite bus",
        "omega_0": plant.omega_0,
        "machines": machines,
        "infinite_bus": {"v": plant.infinite_bus[0], "angle": plant.infinite_bus[1]},
        "theta_inf": prep.theta_inf,
        "x0": y0,
        "t_end": spec.t_end,
        "out_step": spec.out_step,
        "stages": stages,
        "rtol": spec.rtol,
        "atol": spec.atol,
        "times": times,
        "dfl": {
            "method": last.method.name(),
            "delta_deg": angle_rows(last),
            "median_us": timing.median_us,
            "min_us": timing.min_us,
            "max_us": timing.max_us,
            "repeat": repeat,
            "steps": last.stats.steps,
            "accepted": last.stats.accepted,
            "rejected": last.stats.rejected,
            "rhs_evals": last.stats.rhs_evals,
            "jacobian_evals": last.stats.jacobian_evals,
            "lu_factorizations": last.stats.lu_factorizations,
        },
        "reference": {
            "rtol": 1e-10,
            "atol": 1e-12,
            "delta_deg": angle_rows(reference),
        },
    }))
}

/// Peak resident set size of this process so far (KiB), from `getrusage(RUSAGE_SELF)`.
pub fn peak_rss_kb() -> Option<u64> {
    // SAFETY: getrusage only writes the struct it is given.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    if rc != 0 {
        return None;
    }
    let v = ru.ru_maxrss.max(0) as u64;
    // Linux reports KiB, macOS bytes.
    Some(if cfg!(target_os = "macos") {
        v / 1024
    } else {
        v
    })
}

/// User + system CPU time of this process so far (s), from `getrusage(RUSAGE_SELF)`.
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) } != 0 {
        return f64::NAN;
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

fn machine_json() -> serde_json::Value {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    json!({"os": std::env::consts::OS, "arch": std::env::consts::ARCH, "threads": threads})
}

fn rss_text() -> String {
    peak_rss_kb()
        .map(|k| format!("{k} KiB ({:.1} MiB)", k as f64 / 1024.0))
        .unwrap_or_else(|| "unknown".into())
}

pub fn cmd_bench(a: BenchArgs) -> Result<i32> {
    if a.repeat == Some(0) {
        return Err(bad("--repeat 0: at least one timed run is needed"));
    }
    match a.scenario {
        BenchScenario::Study => bench_study(a),
        BenchScenario::Cct => bench_cct(a),
        BenchScenario::Sweep => bench_sweep(a),
        BenchScenario::Scaling => bench_scaling(a),
    }
}

fn bench_study(a: BenchArgs) -> Result<i32> {
    let repeat = a.repeat.unwrap_or(200);
    let case = a.case.load()?;
    check_tolerances(a.rtol, a.atol)?;
    let mut spec = study_spec(&case, a.law, a.plant, a.rtol, a.atol)?;
    spec.method = a.method;
    let plant_models = plant_name(&case, spec.plant);
    if a.export_problem.is_some()
        && (plant_models != ModelKind::OneAxis.name() || spec.law != Law::None)
    {
        return Err(bad(format!(
            "--export-problem supports the one-axis plant without control only (got plant {}, law {})",
            plant_models,
            spec.law.name()
        )));
    }
    let prep = prepare(&case, &spec)?;

    // Reference for the accuracy figure: same scenario, tight tolerances.
    let mut tight = spec.clone();
    tight.rtol = 1e-10;
    tight.atol = 1e-12;
    tight.method = Method::Radau5;
    let reference = simulate_prepared(&prep, &tight)?;

    // Warm-up.
    let warm = repeat.clamp(1, 10);
    let mut last = simulate_prepared(&prep, &spec)?;
    for _ in 1..warm {
        last = simulate_prepared(&prep, &spec)?;
    }
    // With a law, the uncontrolled study in the same run (alternating with the law's
    // runs, so both see the same machine load): the controlled-to-uncontrolled ratio.
    let none_prep = match spec.law {
        Law::None => None,
        _ => {
            let s = study_spec(&case, Law::None, a.plant, a.rtol, a.atol)?;
            let p = prepare(&case, &s)?;
            for _ in 0..warm {
                std::hint::black_box(simulate_prepared(&p, &s)?);
            }
            Some((s, p))
        }
    };
    let mut times = Vec::with_capacity(repeat);
    let mut none_times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t = Instant::now();
        let r = simulate_prepared(&prep, &spec)?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
        last = std::hint::black_box(r);
        if let Some((s, p)) = &none_prep {
            let t = Instant::now();
            std::hint::black_box(simulate_prepared(p, s)?);
            none_times.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let per_run = summarize(times);
    let none_run = (!none_times.is_empty()).then(|| summarize(none_times));
    let ratio_to_none = none_run.map(|n| per_run.median_us / n.median_us);

    // Full simulation (load flows, equilibria, network reduction included).
    let n_full = repeat.min(50);
    let mut full = Vec::with_capacity(n_full);
    for _ in 0..n_full {
        let t = Instant::now();
        let r = simulate(&case, &spec)?;
        full.push(t.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(r);
    }
    let full = summarize(full);
    // Profiles: separate runs after the timed ones (the law's, and the uncontrolled
    // study's when a law is on).
    let n_prof = repeat.clamp(1, 50);
    let profile = if a.profile {
        Some(profile_runs(&prep, &spec, n_prof)?)
    } else {
        None
    };
    let none_profile = match (&none_prep, a.profile) {
        (Some((s, p)), true) => Some(profile_runs(p, s, n_prof)?),
        _ => None,
    };
    let max_dev = max_angle_deviation_deg(&last, &reference);
    let s = last.stats;
    let machine = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    if let Some(path) = &a.export_problem {
        let v = export_problem(&prep, &spec, &last, &reference, per_run, repeat)?;
        write_atomic(path, v.to_string().as_bytes())?;
    }

    if a.json {
        let v = json!({
            "median_us": per_run.median_us,
            "min_us": per_run.min_us,
            "max_us": per_run.max_us,
            "steps": s.steps,
            "rhs_evals": s.rhs_evals,
            "jacobian_evals": s.jacobian_evals,
            "lu_factorizations": s.lu_factorizations,
            "max_dev_deg": max_dev,
            "accepted": s.accepted,
            "rejected": s.rejected,
            "newton_iters": s.newton_iters,
            "limiter_switches": last.limiter_switches,
            "median_full_us": full.median_us,
            "min_full_us": full.min_us,
            "none_median_us": none_run.map(|n| n.median_us),
            "ratio_to_none": ratio_to_none,
            "profile": profile.as_ref().map(Profile::to_json),
            "none_profile": none_profile.as_ref().map(Profile::to_json),
            "scenario": "study",
            "method": last.method.name(),
            "law": spec.law.name(),
            "plant": plant_name(&case, spec.plant),
            "repeat": repeat,
            "stable": last.stable,
            "peak_rss_kb": peak_rss_kb(),
            "machine": machine_json(),
        });
        print_json(&v);
        return Ok(0);
    }
    println!(
        "bench study: op II, lambda = 0.005, t1 = 0.64 s, sequence II, 5 s, law {}, {} plant, method {}",
        spec.law.name(),
        plant_name(&case, spec.plant),
        spec.method.name()
    );
    println!(
        "{} timed runs after {warm} warm-up runs ({} {}, {machine} threads)",
        repeat,
        std::env::consts::OS,
        std::env::consts::ARCH
    );
    println!("{:<28} {:>12} {:>12} {:>12}", "", "median", "min", "max");
    println!(
        "{:<28} {:>9.1} us {:>9.1} us {:>9.1} us",
        "simulate_prepared", per_run.median_us, per_run.min_us, per_run.max_us
    );
    if let Some(n) = none_run {
        println!(
            "{:<28} {:>9.1} us {:>9.1} us {:>9.1} us  (same run, alternating; ratio of medians {:.2})",
            "simulate_prepared, law none",
            n.median_us,
            n.min_us,
            n.max_us,
            per_run.median_us / n.median_us
        );
    }
    println!(
        "{:<28} {:>9.1} us {:>9.1} us {:>9.1} us",
        format!("simulate (full, {n_full} runs)"),
        full.median_us,
        full.min_us,
        full.max_us
    );
    println!(
        "steps {} (accepted {}, rejected {}), rhs evals {}, jacobian evals {}, LU {}, newton iters {}",
        s.steps,
        s.accepted,
        s.rejected,
        s.rhs_evals,
        s.jacobian_evals,
        s.lu_factorizations,
        s.newton_iters
    );
    println!(
        "max angle deviation from the tight reference (radau5, rtol 1e-10, atol 1e-12): {max_dev:.2e} deg"
    );
    if let Some(p) = &profile {
        print_profile(&format!("profile, law {}", spec.law.name()), p);
    }
    if let Some(p) = &none_profile {
        print_profile("profile, law none", p);
    }
    println!("peak RSS: {}", rss_text());
    Ok(0)
}

/// The fault flags of the cct and sweep benches: op II defaults, horizon from the case.
fn bench_fault_args(a: &BenchArgs) -> FaultArgs {
    FaultArgs {
        law: a.law,
        plant: a.plant,
        t2: None,
        t0: 0.1,
        line: None,
        circuit: 1,
        fault_bus: None,
        r_f: 0.0,
        x_f: 0.0,
        open: Vec::new(),
        disturbance: None,
        angle_ref: None,
        tend: None,
        rtol: a.rtol,
        atol: a.atol,
        method: a.method,
        network: a.network,
    }
}

/// Longest fault duration of the cct bench (`dfl cct`'s default `--max`).
const CCT_MAX: f64 = 3.0;

fn bench_cct(a: BenchArgs) -> Result<i32> {
    let repeat = a.repeat.unwrap_or(20);
    if !(a.tol > 0.0 && a.tol.is_finite() && a.tol < CCT_MAX) {
        return Err(bad(format!(
            "--tol {}: must be positive and below {CCT_MAX} s",
            a.tol
        )));
    }
    let case = a.case.load()?;
    let fa = bench_fault_args(&a);
    let spec = spec_from(&case, "II", &fa, Some(0.005), fa.t0 + a.tol)?;
    // Warm-up, then the timed searches (each one prepares the load flow, equilibria and
    // stage networks once and bisects, as `dfl cct` does).
    let mut last = critical_clearing_time(&case, &spec, a.tol, CCT_MAX)?;
    let mut times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t = Instant::now();
        let b = critical_clearing_time(&case, &spec, a.tol, CCT_MAX)?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
        last = std::hint::black_box(b);
    }
    let tm = summarize(times);
    // Profile: one more search with profiled simulations (the sum over its runs; the
    // search's own wall time, preparation included, beside it).
    let profile = if a.profile {
        let mut s = spec.clone();
        s.profile = true;
        let t = Instant::now();
        let b = critical_clearing_time(&case, &s, a.tol, CCT_MAX)?;
        let wall = t.elapsed().as_secs_f64();
        Some((b.profile.unwrap_or_default(), wall))
    } else {
        None
    };
    if a.json {
        let v = json!({
            "median_us": tm.median_us,
            "min_us": tm.min_us,
            "max_us": tm.max_us,
            "profile": profile.as_ref().map(|(p, wall)| {
                let mut v = p.to_json();
                v["search_wall_s"] = json!(wall);
                v
            }),
            "simulations": last.simulations,
            "lower_s": last.lower_s,
            "upper_s": last.upper_s,
            "scenario": "cct",
            "method": spec.method.name(),
            "tol": a.tol,
            "max": CCT_MAX,
            "law": spec.law.name(),
            "plant": plant_name(&case, spec.plant),
            "repeat": repeat,
            "peak_rss_kb": peak_rss_kb(),
            "machine": machine_json(),
        });
        print_json(&v);
        return Ok(0);
    }
    let f = |v: Option<f64>| v.map_or("none".to_string(), |x| format!("{x:.5} s"));
    println!(
        "bench cct: op II, lambda = 0.005, law {}, {} plant, bisection to {} s, t1 - t0 up to {CCT_MAX} s",
        spec.law.name(),
        plant_name(&case, spec.plant),
        a.tol
    );
    println!(
        "{repeat} timed searches after 1 warm-up: median {:.1} us, min {:.1} us, max {:.1} us",
        tm.median_us, tm.min_us, tm.max_us
    );
    println!(
        "{} simulations per search; last stable t1 {}, first unstable t1 {}",
        last.simulations,
        f(last.lower_s),
        f(last.upper_s)
    );
    if let Some((p, wall)) = &profile {
        println!("profiled search: {:.1} us in all", wall * 1e6);
        print_profile("profile of its simulations (per simulation)", p);
    }
    println!("peak RSS: {}", rss_text());
    Ok(0)
}

/// `k` evenly spaced values from `lo` to `hi` (both included).
fn linspace(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    if k <= 1 {
        return vec![lo];
    }
    (0..k)
        .map(|i| lo + (hi - lo) * i as f64 / (k - 1) as f64)
        .collect()
}

/// The (λ, t1) pairs of the sweep bench: a near-square grid, λ in 0.005..0.99 and t1 in
/// 0.15..1.0 s (the ranges of `dfl sweep`'s defaults), cut to exactly `n` pairs.
pub fn sweep_grid(n: usize) -> Vec<(f64, f64)> {
    let nl = (n as f64).sqrt().ceil().max(1.0) as usize;
    let nt = n.div_ceil(nl);
    let mut out = Vec::with_capacity(nl * nt);
    for lambda in linspace(0.005, 0.99, nl) {
        for t1 in linspace(0.15, 1.0, nt) {
            out.push((lambda, t1));
        }
    }
    out.truncate(n);
    out
}

fn bench_sweep(a: BenchArgs) -> Result<i32> {
    let repeat = a.repeat.unwrap_or(1);
    if a.scenarios == 0 {
        return Err(bad("--scenarios 0: at least one scenario is needed"));
    }
    let threads = a.threads.clone().unwrap_or_else(|| vec![1, 2]);
    if threads.is_empty() || threads.contains(&0) {
        return Err(bad("--threads: each thread count must be at least 1"));
    }
    let case = a.case.load()?;
    let fa = bench_fault_args(&a);
    let mut jobs = Vec::with_capacity(a.scenarios);
    for (lambda, t1) in sweep_grid(a.scenarios) {
        let mut spec = spec_from(&case, "II", &fa, Some(lambda), t1)?;
        spec.stop_when_unstable = true;
        spec.record_rows = false;
        jobs.push(spec);
    }
    let bar = indicatif::ProgressBar::hidden();
    let mut rows = Vec::new();
    let mut stable = 0usize;
    for &t in &threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| bad(format!("--threads {t}: {e}")))?;
        // Warm-up: a few scenarios in this pool (threads started, caches warm).
        let warm = jobs.len().min(20 * t);
        dfl_runtime::sweep::run_specs(&case, &jobs[..warm], &pool, &bar)?;
        let mut secs = Vec::with_capacity(repeat);
        let cpu0 = cpu_seconds();
        for _ in 0..repeat {
            let t0 = Instant::now();
            let cells = dfl_runtime::sweep::run_specs(&case, &jobs, &pool, &bar)?;
            secs.push(t0.elapsed().as_secs_f64());
            stable = cells.iter().filter(|c| c.stable).count();
            std::hint::black_box(cells);
        }
        let wall: f64 = secs.iter().sum();
        let timing = summarize(secs); // seconds here; summarize is unit-agnostic
        // CPU seconds per wall second: below `t` when the cores were busy elsewhere.
        let cores = (cpu_seconds() - cpu0) / wall;
        rows.push((t, timing.median_us, timing.min_us, cores));
    }
    // Profile: a sequential pass over an evenly spread sample of the scenarios, each
    // prepared and simulated (profiled) as one sweep scenario.
    let profile = if a.profile {
        Some(profile_sample(&case, &jobs, 500)?)
    } else {
        None
    };
    if a.json {
        let v = json!({
            "profile": profile.as_ref().map(|(p, prep_s)| {
                let mut v = p.to_json();
                v["prepare_s"] = json!(prep_s / p.runs.max(1) as f64);
                v
            }),
            "scenarios": jobs.len(),
            "threads": rows.iter().map(|&(t, s, smin, c)| json!({
                "threads": t,
                "seconds": s,
                "min_seconds": smin,
                "scenarios_per_s": jobs.len() as f64 / s,
                "cpu_cores_used": c,
            })).collect::<Vec<_>>(),
            "stable_scenarios": stable,
            "scenario": "sweep",
            "method": a.method.name(),
            "law": a.law.name(),
            "plant": plant_name(&case, a.plant),
            "repeat": repeat,
            "peak_rss_kb": peak_rss_kb(),
            "machine": machine_json(),
        });
        print_json(&v);
        return Ok(0);
    }
    println!(
        "bench sweep: {} scenarios (op II, lambda 0.005..0.99 x t1 0.15..1.0 s, law {}, stop when unstable), \
         each prepared and simulated as `dfl sweep` does; {stable} stable",
        jobs.len(),
        a.law.name()
    );
    for &(t, s, _, c) in &rows {
        println!(
            "{t} thread(s): {s:.3} s ({:.0} scenarios/s, median of {repeat}; {c:.2} cores of CPU time per wall second)",
            jobs.len() as f64 / s
        );
    }
    if let Some((p, prep_s)) = &profile {
        println!(
            "profiled sample of {} scenarios, one thread: preparation {:.1} us per scenario",
            p.runs,
            prep_s / p.runs.max(1) as f64 * 1e6
        );
        print_profile("profile of the simulations (per scenario)", p);
    }
    println!("peak RSS: {}", rss_text());
    Ok(0)
}

/// The summed profile of `k` profiled runs of `spec` on `prep`.
fn profile_runs(prep: &Prepared, spec: &SimSpec, k: usize) -> Result<Profile> {
    let mut s = spec.clone();
    s.profile = true;
    let mut sum = Profile::default();
    for _ in 0..k {
        let r = simulate_prepared(prep, &s)?;
        sum.add(&r.profile.unwrap_or_default());
    }
    Ok(sum)
}

/// The summed profile of up to `k` of `jobs` (evenly spread), each prepared and run
/// profiled, with the summed preparation time (s).
fn profile_sample(
    case: &dfl_runtime::case::Case,
    jobs: &[SimSpec],
    k: usize,
) -> Result<(Profile, f64)> {
    let stride = jobs.len().div_ceil(k.max(1)).max(1);
    let mut sum = Profile::default();
    let mut prep_s = 0.0;
    for spec in jobs.iter().step_by(stride) {
        let mut s = spec.clone();
        s.profile = true;
        let t = Instant::now();
        let prep = prepare(case, &s)?;
        prep_s += t.elapsed().as_secs_f64();
        let r = simulate_prepared(&prep, &s)?;
        sum.add(&r.profile.unwrap_or_default());
    }
    Ok((sum, prep_s))
}

fn k_runs(p: &Profile) -> f64 {
    p.runs.max(1) as f64
}

/// Print a profile: per run, each phase's time, share and count.
fn print_profile(title: &str, p: &Profile) {
    let k = p.runs.max(1) as f64;
    println!(
        "{title} ({} runs, {:.1} us per run):",
        p.runs,
        p.wall_s / k * 1e6
    );
    for name in dfl_runtime::profile::PHASES {
        let ph = p.phase(name).unwrap_or_default();
        println!(
            "  {name:<12} {:>9.1} us {:>6.1} %  {:>8.1} calls",
            ph.s / k * 1e6,
            100.0 * ph.s / p.wall_s.max(f64::MIN_POSITIVE),
            ph.count as f64 / k
        );
    }
    let stages: Vec<String> = p
        .stages_s
        .iter()
        .enumerate()
        .map(|(k, s)| format!("stage {k} {:.1} us", s / k_runs(p) * 1e6))
        .collect();
    println!("  by stage: {}", stages.join(", "));
    println!(
        "  attributed {:.1} % of the wall time; event-function calls {:.1} per run ({:.1} us)",
        100.0 * p.attributed_s() / p.wall_s.max(f64::MIN_POSITIVE),
        p.event_function_calls as f64 / k,
        p.event_function_s / k * 1e6
    );
}

/// Median wall time (µs) of one residual and of one Jacobian evaluation of the plant
/// (the network and machine kernels, what the integrator calls) at the initial state on
/// the last stage's network: the "network part" of a step, without the linear algebra.
/// In the unreduced form the Jacobian is the sparse one (values on its pattern).
fn network_part_us(prep: &Prepared, spec: &SimSpec) -> Result<(f64, f64)> {
    use dfl_numerics::radau5::DaeSystem;
    let last = prep
        .stages
        .len()
        .checked_sub(1)
        .ok_or_else(|| bad("the prepared case has no network stage"))?;
    if prep.unreduced.is_some() {
        let mut plant = build_unreduced_plant(prep, spec)?;
        plant.set_stage(last);
        let y = initial_unreduced_vector(prep, &plant);
        let mut f = vec![0.0; plant.n()];
        let nnz = plant.jacobian_pattern().map_or(0, |p| p.nnz());
        let mut vals = vec![0.0; nnz];
        let residual = time_batches(&mut || {
            plant
                .residual(0.0, std::hint::black_box(&y), &mut f)
                .map_err(|e| system_error("residual", e))
        })?;
        let jacobian = time_batches(&mut || {
            vals.fill(0.0);
            plant
                .sparse_jacobian(0.0, std::hint::black_box(&y), &mut vals)
                .map_err(|e| system_error("jacobian", e))
        })?;
        return Ok((residual, jacobian));
    }
    let mut plant = build_plant(prep, spec)?;
    let (_, g, b) = &prep.stages[last];
    plant.set_network(g, b);
    let y = initial_vector(prep, &plant);
    let n = plant.n();
    let mut f = vec![0.0; n];
    let mut jac = nalgebra::DMatrix::zeros(n, n);
    let residual = time_batches(&mut || {
        plant
            .residual(0.0, std::hint::black_box(&y), &mut f)
            .map_err(|e| system_error("residual", e))
    })?;
    let jacobian = time_batches(&mut || {
        plant
            .jacobian(0.0, std::hint::black_box(&y), &mut jac)
            .map_err(|e| system_error("jacobian", e))
    })?;
    Ok((residual, jacobian))
}

/// The unreduced form's sparse Jacobian size and the fill of its iteration matrix: `(nnz
/// of J, nnz of L + U)` of `(1/h) M - J` at the initial point of the last stage with
/// `h = 0.01 s` (the integrator's COLAMD ordering, [`dfl_numerics::lu_fill`]); `None`
/// in the reduced form.
fn unreduced_fill(prep: &Prepared, spec: &SimSpec) -> Result<Option<(usize, usize)>> {
    use dfl_numerics::radau5::DaeSystem;
    if prep.unreduced.is_none() {
        return Ok(None);
    }
    let mut plant = build_unreduced_plant(prep, spec)?;
    plant.set_stage(prep.stages.len().saturating_sub(1));
    let y = initial_unreduced_vector(prep, &plant);
    let Some(pattern) = plant.jacobian_pattern().cloned() else {
        return Ok(None);
    };
    let mut vals = vec![0.0; pattern.nnz()];
    plant
        .sparse_jacobian(0.0, &y, &mut vals)
        .map_err(|e| system_error("jacobian", e))?;
    vals.iter_mut().for_each(|v| *v = -*v);
    for j in 0..plant.n_diff() {
        vals[pattern.diag(j)] += 100.0;
    }
    let fill = dfl_numerics::lu_fill(&pattern, &vals)
        .map_err(|e| bad(format!("fill of the iteration matrix: {e}")))?;
    Ok(Some((pattern.nnz(), fill)))
}

/// Median wall time (µs) of `run`: 5 batches of about 4 ms each (at least 3 calls per
/// batch), the median batch.
fn time_batches(run: &mut dyn FnMut() -> Result<()>) -> Result<f64> {
    {
        let t = Instant::now();
        run()?;
        let once = t.elapsed().as_secs_f64().max(1e-8);
        let reps = ((0.004 / once).ceil() as usize).clamp(3, 100_000);
        let mut per = Vec::with_capacity(5);
        for _ in 0..5 {
            let t = Instant::now();
            for _ in 0..reps {
                run()?;
            }
            per.push(t.elapsed().as_secs_f64() / reps as f64);
        }
        Ok(summarize(per).median_us * 1e6)
    }
}

/// A plant evaluation failure outside the integrator.
fn system_error(what: &str, source: dfl_numerics::SystemError) -> Error {
    Error::Integrator {
        context: format!("{what} at the initial state"),
        source: dfl_numerics::IntegratorError::System {
            t: 0.0,
            h: 0.0,
            source,
        },
        unknown: None,
    }
}

fn bench_scaling(a: BenchArgs) -> Result<i32> {
    if a.sizes.is_empty() || a.sizes.contains(&0) {
        return Err(bad("--sizes: each machine count must be at least 1"));
    }
    if let Some(t) = a.tend
        && !(t > 0.2 && t.is_finite())
    {
        return Err(bad(format!(
            "--tend {t}: the horizon must be after the clearing time 0.2 s"
        )));
    }
    // Up to this many timed runs per size, fewer when one run is long (about 1 s per size).
    let max_repeat = a.repeat.unwrap_or(20);
    let mut rows = Vec::new();
    for &n in &a.sizes {
        let case = dfl_runtime::synthetic::synthetic_case_with(
            n,
            dfl_runtime::synthetic::DEFAULT_SEED,
            a.topology,
        );
        let fault = case
            .faults
            .first()
            .cloned()
            .ok_or_else(|| bad("the synthetic case has no fault scenario"))?;
        let mut spec = SimSpec::new(&case, "I", fault, a.law, a.plant);
        spec.rtol = a.rtol;
        spec.atol = a.atol;
        spec.method = a.method;
        spec.network = a.network;
        // As `dfl simulate --json` without `--out` or `--plot` runs it: the output table
        // only under a law (its samples on an E_f limit).
        spec.record_rows = spec.law != Law::None;
        if let Some(t) = a.tend {
            spec.t_end = t;
        }
        let t = Instant::now();
        let prep = prepare(&case, &spec)?;
        let prepare_s = t.elapsed().as_secs_f64();
        // The first run is timed too; when it is short it serves as the warm-up.
        let t = Instant::now();
        let mut last = simulate_prepared(&prep, &spec)?;
        let first = t.elapsed().as_secs_f64();
        let mut secs = vec![first];
        let more = if first >= 0.5 {
            0
        } else {
            ((1.0 / first.max(1e-9)).ceil() as usize).clamp(1, max_repeat)
        };
        if more > 0 {
            secs.clear();
            for _ in 0..more {
                let t = Instant::now();
                let r = simulate_prepared(&prep, &spec)?;
                secs.push(t.elapsed().as_secs_f64());
                last = std::hint::black_box(r);
            }
        }
        let runs = secs.len();
        let s = summarize(secs).median_us; // seconds
        let steps = last.stats.steps;
        let (residual_us, jacobian_us) = network_part_us(&prep, &spec)?;
        let (jacobian_nnz, lu_nnz) = match unreduced_fill(&prep, &spec)? {
            Some((a, b)) => (json!(a), json!(b)),
            None => (Value::Null, Value::Null),
        };
        // With --profile, one more (profiled) run of this size.
        let profile = if a.profile {
            Some(profile_runs(&prep, &spec, 1)?)
        } else {
            None
        };
        let form = if prep.unreduced.is_some() {
            NetworkForm::Unreduced
        } else {
            NetworkForm::Reduced
        };
        rows.push(json!({
            "n": n,
            "network": form.name(),
            "seconds": s,
            "steps": steps,
            "us_per_step": s * 1e6 / steps.max(1) as f64,
            "t_end": spec.t_end,
            "stable": last.stable,
            "runs": runs,
            "prepare_seconds": prepare_s,
            "rhs_evals": last.stats.rhs_evals,
            "jacobian_evals": last.stats.jacobian_evals,
            "lu_factorizations": last.stats.lu_factorizations,
            "residual_us": residual_us,
            "jacobian_us": jacobian_us,
            "topology": a.topology.name(),
            "jacobian_nnz": jacobian_nnz,
            "lu_nnz": lu_nnz,
            "profile": profile.as_ref().map(Profile::to_json),
        }));
    }
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| {
            (
                r["n"].as_f64().unwrap_or(0.0),
                r["us_per_step"].as_f64().unwrap_or(0.0),
            )
        })
        .collect();
    let exponent = loglog_slope(&pts);
    let large: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 >= 30.0).collect();
    let exponent_large = loglog_slope(&large);
    let slope_of = |key: &str| {
        let p: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| {
                (
                    r["n"].as_f64().unwrap_or(0.0),
                    r[key].as_f64().unwrap_or(0.0),
                )
            })
            .collect();
        loglog_slope(&p)
    };
    let residual_exponent = slope_of("residual_us");
    let jacobian_exponent = slope_of("jacobian_us");
    if a.json {
        let v = json!({
            "sizes": rows,
            "exponent": exponent,
            "exponent_n_ge_30": exponent_large,
            "residual_exponent": residual_exponent,
            "jacobian_exponent": jacobian_exponent,
            "tend_override": a.tend,
            "scenario": "scaling",
            "method": a.method.name(),
            "seed": dfl_runtime::synthetic::DEFAULT_SEED,
            "law": a.law.name(),
            // The synthetic cases are one-axis.
            "plant": a.plant.unwrap_or(ModelKind::OneAxis).name(),
            "network": a.network.name(),
            "topology": a.topology.name(),
            "peak_rss_kb": peak_rss_kb(),
            "machine": machine_json(),
        });
        print_json(&v);
        return Ok(0);
    }
    println!(
        "bench scaling: `dfl case --synthetic N --topology {}` (seed {}), op I, fault on the first line (lambda 0.5, t0 0.1 s, t1 0.2 s), law {}",
        a.topology.name(),
        dfl_runtime::synthetic::DEFAULT_SEED,
        a.law.name()
    );
    if let Some(t) = a.tend {
        println!("note: horizon {t} s (--tend) instead of the case's 5 s");
    }
    println!(
        "{:>6} {:>10} {:>10} {:>12} {:>8} {:>12} {:>6} {:>14} {:>14} {:>10} {:>10} {:>10}",
        "N",
        "network",
        "t_end (s)",
        "time (s)",
        "steps",
        "us/step",
        "runs",
        "residual us",
        "jacobian us",
        "prep (s)",
        "J nnz",
        "L+U nnz"
    );
    let count = |v: &Value| v.as_u64().map_or("-".to_string(), |x| x.to_string());
    for r in &rows {
        println!(
            "{:>6} {:>10} {:>10} {:>12.6} {:>8} {:>12.2} {:>6} {:>14.3} {:>14.3} {:>10.3} {:>10} {:>10}",
            r["n"].as_u64().unwrap_or(0),
            r["network"].as_str().unwrap_or("-"),
            r["t_end"].as_f64().unwrap_or(f64::NAN),
            r["seconds"].as_f64().unwrap_or(f64::NAN),
            r["steps"].as_u64().unwrap_or(0),
            r["us_per_step"].as_f64().unwrap_or(f64::NAN),
            r["runs"].as_u64().unwrap_or(0),
            r["residual_us"].as_f64().unwrap_or(f64::NAN),
            r["jacobian_us"].as_f64().unwrap_or(f64::NAN),
            r["prepare_seconds"].as_f64().unwrap_or(f64::NAN),
            count(&r["jacobian_nnz"]),
            count(&r["lu_nnz"])
        );
    }
    let fmt = |e: Option<f64>| e.map_or("-".to_string(), |e| format!("{e:.2}"));
    println!(
        "fitted exponent of time per step against N: {} (all sizes), {} (N >= 30)",
        fmt(exponent),
        fmt(exponent_large)
    );
    println!(
        "network part (one residual / one Jacobian evaluation of the plant on the post-fault network): exponents {} / {}",
        fmt(residual_exponent),
        fmt(jacobian_exponent)
    );
    println!("peak RSS: {}", rss_text());
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_grid_has_exactly_n_distinct_pairs() {
        for n in [1, 2, 7, 100, 10_000] {
            let g = sweep_grid(n);
            assert_eq!(g.len(), n);
            let mut u: Vec<_> = g.iter().map(|(l, t)| (l.to_bits(), t.to_bits())).collect();
            u.sort_unstable();
            u.dedup();
            assert_eq!(u.len(), n);
            assert!(
                g.iter()
                    .all(|&(l, t)| (0.005..=0.99).contains(&l) && (0.15..=1.0).contains(&t))
            );
        }
    }

    #[test]
    fn peak_rss_is_known() {
        assert!(peak_rss_kb().is_some_and(|k| k > 0));
    }
}
