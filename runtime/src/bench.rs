//! `dfl bench`: wall-clock timing of the study simulation in one process.
//!
//! The `study` scenario is the 5 s study run (operating point II, λ = 0.005,
//! t1 = 0.64 s, sequence II, output every 0.01 s). The load flow and the stage
//! networks are prepared once; each timed run is one [`simulate_prepared`], the
//! per-run work. One full [`simulate`] (preparation included) is timed as well.

use crate::case::Case;
use crate::cli::{CaseOpt, FaultArgs, LawArg, PlantArg, bad, spec_from};
use crate::plant::{Law, PlantKind};
use crate::scenario::{
    Prepared, SimResult, SimSpec, build_plant, initial_vector, prepare, simulate, simulate_prepared,
};
use anyhow::{Context, Result, bail};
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
    /// Write the prepared problem (machine data, initial state, stage networks, output
    /// grid, tolerances) and dfl's trajectory and timing from this run to F (JSON), for
    /// `cargo xtask bench-compare`. One-axis plant without control only (a pure ODE).
    #[arg(long, value_name = "F")]
    pub export_problem: Option<std::path::PathBuf>,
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
    if spec.plant != PlantKind::OneAxis || spec.law != Law::None {
        return Err(bad(format!(
            "--export-problem supports the one-axis plant without control only (got plant {}, law {})",
            spec.plant.name(),
            spec.law.name()
        )));
    }
    let plant = build_plant(prep, spec)?;
    if plant.n() != plant.n_diff() {
        bail!("--export-problem: the plant has algebraic unknowns (not a pure ODE)");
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

pub fn cmd_bench(a: BenchArgs) -> Result<i32> {
    if a.repeat == 0 {
        return Err(bad("--repeat 0: at least one timed run is needed"));
    }
    let case = a.case.load()?;
    let spec = match a.scenario {
        BenchScenario::Study => study_spec(&case, a.law, a.plant, a.rtol, a.atol)?,
    };
    if a.export_problem.is_some() && (spec.plant != PlantKind::OneAxis || spec.law != Law::None) {
        return Err(bad(format!(
            "--export-problem supports the one-axis plant without control only (got plant {}, law {})",
            spec.plant.name(),
            spec.law.name()
        )));
    }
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
    if let Some(path) = &a.export_problem {
        let v = export_problem(&prep, &spec, &last, &reference, per_run, a.repeat)?;
        std::fs::write(path, serde_json::to_string(&v)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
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
