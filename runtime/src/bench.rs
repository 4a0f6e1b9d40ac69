//! `dfl bench`: wall-clock timing of the study simulation in one process.
//!
//! The `study` scenario is the 5 s study run (operating point II, λ = 0.005,
//! t1 = 0.64 s, sequence II, output every 0.01 s). The load flow and the stage
//! networks are prepared once; each timed run is one [`simulate_prepared`], the
//! per-run work. One full [`simulate`] (preparation included) is timed as well.

use crate::case::Case;
use crate::cli::{CaseOpt, FaultArgs, LawArg, PlantArg, bad, spec_from};
use crate::scenario::{SimResult, SimSpec, prepare, simulate, simulate_prepared};
use anyhow::Result;
use clap::{Args, ValueEnum};
use serde_json::json;
use std::time::Instant;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum BenchScenario {
    /// The 5 s study run: op II, λ = 0.005, t1 = 0.64 s, sequence II.
    Study,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scenario to time.
    #[arg(long, value_enum, default_value = "study")]
    pub scenario: BenchScenario,
    /// Timed repetitions (after a warm-up).
    #[arg(long, default_value_t = 200)]
    pub repeat: usize,
    /// Control law.
    #[arg(long, value_enum, default_value = "none")]
    pub law: LawArg,
    /// Machine model of the plant.
    #[arg(long, value_enum, default_value = "one-axis")]
    pub plant: PlantArg,
    /// Integrator relative tolerance (the simulator's default).
    #[arg(long, default_value_t = crate::scenario::DEFAULT_RTOL)]
    pub rtol: f64,
    /// Integrator absolute tolerance (the simulator's default).
    #[arg(long, default_value_t = crate::scenario::DEFAULT_ATOL)]
    pub atol: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub case: CaseOpt,
}

/// The spec of the study scenario with the given law and plant.
pub fn study_spec(
    case: &Case,
    law: LawArg,
    plant: PlantArg,
    rtol: f64,
    atol: f64,
) -> Result<SimSpec> {
    let fault = FaultArgs {
        law,
        plant,
        t2: None,
        t0: 0.1,
        line: None,
        circuit: 1,
        tend: Some(5.0),
        rtol,
        atol,
    };
    let mut spec = spec_from(case, "II", &fault, 0.005, 0.64)?;
    spec.out_step = 0.01;
    Ok(spec)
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

pub fn cmd_bench(a: BenchArgs) -> Result<i32> {
    if a.repeat == 0 {
        return Err(bad("--repeat 0: at least one timed run is needed"));
    }
    let case = a.case.load()?;
    let spec = match a.scenario {
        BenchScenario::Study => study_spec(&case, a.law, a.plant, a.rtol, a.atol)?,
    };
    let prep = prepare(&case, &spec)?;

    // Reference for the accuracy figure: same scenario, tight tolerances.
    let mut tight = spec.clone();
    tight.rtol = 1e-10;
    tight.atol = 1e-12;
    let reference = simulate_prepared(&prep, &tight)?;

    // Warm-up.
    let warm = a.repeat.clamp(1, 10);
    let mut last = simulate_prepared(&prep, &spec)?;
    for _ in 1..warm {
        last = simulate_prepared(&prep, &spec)?;
    }
    let mut times = Vec::with_capacity(a.repeat);
    for _ in 0..a.repeat {
        let t = Instant::now();
        let r = simulate_prepared(&prep, &spec)?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
        last = std::hint::black_box(r);
    }
    let per_run = summarize(times);

    // Full simulation (load flows, equilibria, network reduction included).
    let n_full = a.repeat.min(50);
    let mut full = Vec::with_capacity(n_full);
    for _ in 0..n_full {
        let t = Instant::now();
        let r = simulate(&case, &spec)?;
        full.push(t.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(r);
    }
    let full = summarize(full);
    let max_dev = max_angle_deviation_deg(&last, &reference);
    let s = last.stats;
    let machine = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);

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
            "scenario": "study",
            "law": spec.law.name(),
            "plant": spec.plant.name(),
            "repeat": a.repeat,
            "stable": last.stable,
            "machine": {
                "os": std::env::consts::OS,
                "arch": std::env::consts::ARCH,
                "threads": machine,
            },
        });
        println!("{}", serde_json::to_string(&v)?);
        return Ok(0);
    }
    println!(
        "bench study: op II, lambda = 0.005, t1 = 0.64 s, sequence II, 5 s, law {}, {} plant",
        spec.law.name(),
        spec.plant.name()
    );
    println!(
        "{} timed runs after {warm} warm-up runs ({} {}, {machine} threads)",
        a.repeat,
        std::env::consts::OS,
        std::env::consts::ARCH
    );
    println!("{:<28} {:>12} {:>12} {:>12}", "", "median", "min", "max");
    println!(
        "{:<28} {:>9.1} us {:>9.1} us {:>9.1} us",
        "simulate_prepared", per_run.median_us, per_run.min_us, per_run.max_us
    );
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
        "max angle deviation from the tight reference (rtol 1e-10, atol 1e-12): {max_dev:.2e} deg"
    );
    Ok(0)
}
