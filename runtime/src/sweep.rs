//! Parallel scenario grids: fault location x clearing time (x operating point x law).

use crate::case::Case;
use crate::cli::{SweepArgs, bad, parse_grid, spec_from};
use crate::models::Law;
use crate::output::{csv_string, write_atomic};
use crate::plot::{Chart, Series, write_svg};
use crate::scenario::{Prepared, SimSpec, prepare, simulate_prepared};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;

/// One cell of a sweep.
#[derive(Clone, Debug)]
pub struct Cell {
    pub op: String,
    pub law: Law,
    pub lambda: f64,
    pub t1: f64,
    pub stable: bool,
    pub max_separation_deg: f64,
}

/// CCT estimate per (op, law, lambda) from a grid: the largest clearing time of the
/// stable run of clearing times starting at the smallest one.
pub fn cct_estimates(cells: &[Cell], t1s: &[f64]) -> Vec<(String, Law, f64, Option<f64>)> {
    let mut out = Vec::new();
    let mut keys: Vec<(String, Law, f64)> = Vec::new();
    for c in cells {
        if !keys
            .iter()
            .any(|k| k.0 == c.op && k.1 == c.law && k.2 == c.lambda)
        {
            keys.push((c.op.clone(), c.law, c.lambda));
        }
    }
    for (op, law, lambda) in keys {
        let mut last = None;
        for t1 in t1s {
            let cell = cells
                .iter()
                .find(|c| c.op == op && c.law == law && c.lambda == lambda && c.t1 == *t1);
            match cell {
                Some(c) if c.stable => last = Some(*t1),
                _ => break,
            }
        }
        out.push((op, law, lambda, last));
    }
    out
}

/// Run every spec of `jobs` in `pool` (in parallel; each one prepared and simulated on its
/// own, as `dfl sweep` does), ticking `bar` per scenario. Cells are in the order of `jobs`.
pub fn run_specs(
    case: &Case,
    jobs: &[SimSpec],
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<Vec<Cell>> {
    // The load flows and stage networks depend on the operating point, plant and fault
    // location and sequence, not on the clearing time: prepare each distinct one once.
    let key = |s: &SimSpec| {
        format!(
            "{}|{:?}|{}|{}|{:?}|{:?}|{:?}",
            s.op,
            s.plant,
            s.fault.line,
            s.fault.circuit,
            s.fault.lambda.to_bits(),
            s.fault.t0_s.to_bits(),
            s.fault.t2_s.is_some()
        )
    };
    // One preparation per distinct fault (first job with each key), found in O(jobs).
    let job_keys: Vec<String> = jobs.iter().map(key).collect();
    let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    let mut firsts: Vec<usize> = Vec::new();
    for (k, kk) in job_keys.iter().enumerate() {
        index.entry(kk.as_str()).or_insert_with(|| {
            firsts.push(k);
            firsts.len() - 1
        });
    }
    let prepared: Vec<Result<Prepared>> = pool.install(|| {
        firsts
            .par_iter()
            .map(|&k| prepare(case, &jobs[k]))
            .collect()
    });
    let prepared: Vec<Prepared> = prepared.into_iter().collect::<Result<_>>()?;
    let job_prep: Vec<usize> = job_keys.iter().map(|k| index[k.as_str()]).collect();
    let results: Vec<Result<Cell>> = pool.install(|| {
        jobs.par_iter()
            .zip(job_prep.par_iter())
            .map(|(spec, &p)| {
                let prep = &prepared[p];
                let r = simulate_prepared(prep, spec)?;
                bar.inc(1);
                Ok(Cell {
                    op: spec.op.clone(),
                    law: spec.law,
                    lambda: spec.fault.lambda,
                    t1: spec.fault.t1_s,
                    stable: r.stable,
                    max_separation_deg: r.max_separation_deg,
                })
            })
            .collect()
    });
    results.into_iter().collect()
}

pub fn cmd_sweep(a: SweepArgs) -> Result<i32> {
    let case = a.case.load()?;
    crate::cli::note_override(&case, a.fault.plant);
    let lambdas = parse_grid("--lambda", &a.lambda)?;
    let t1s = parse_grid("--t1", &a.t1)?;
    if let Some(t) = a.threads
        && t == 0
    {
        return Err(bad("--threads 0: need at least one thread"));
    }
    let mut jobs = Vec::new();
    for op in &a.op {
        for law in &a.laws {
            for &lambda in &lambdas {
                for &t1 in &t1s {
                    let mut fa = a.fault.clone();
                    fa.law = *law;
                    let mut spec = spec_from(&case, op, &fa, lambda, t1)?;
                    spec.stop_when_unstable = true;
                    spec.record_rows = false;
                    jobs.push(spec);
                }
            }
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()?;
    let bar = if a.quiet || a.json {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(jobs.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} scenarios, {per_sec}, eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    };
    let cells = run_specs(&case, &jobs, &pool, &bar);
    bar.finish_and_clear();
    let cells = cells?;
    // CSV: op, law as text columns.
    let mut text = String::from("op,law,lambda,t1,stable,max_separation_deg\n");
    for c in &cells {
        text.push_str(&format!(
            "{},{},{},{},{},{}\n",
            c.op,
            c.law.name(),
            c.lambda,
            c.t1,
            c.stable as u8,
            c.max_separation_deg
        ));
    }
    write_atomic(&a.out, text.as_bytes())?;
    let est = cct_estimates(&cells, &t1s);
    if let Some(p) = &a.plot {
        let mut xs: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
        for (op, law, lambda, cct) in &est {
            let label = format!("op {op}, law {}", law.name());
            let entry = match xs.iter_mut().position(|e| e.0 == label) {
                Some(i) => &mut xs[i],
                None => {
                    xs.push((label, vec![], vec![]));
                    xs.last_mut().expect("just pushed")
                }
            };
            entry.1.push(*lambda);
            entry
                .2
                .push(cct.map(|c| c - a.fault.t0).unwrap_or(f64::NAN));
        }
        let chart = Chart {
            title: "critical fault duration (grid estimate) against fault location".into(),
            x_label: "fault location λ (fraction of the circuit from its from-bus)",
            y_label: "largest stable t1 - t0 on the grid (s)",
            series: xs
                .iter()
                .map(|(l, x, y)| Series {
                    label: l.clone(),
                    x,
                    y,
                })
                .collect(),
            hlines: vec![],
        };
        write_svg(p, &chart)?;
    }
    let _ = csv_string;
    if a.json {
        let v: Vec<_> = est
            .iter()
            .map(|(op, law, lambda, cct)| json!({"op": op, "law": law.name(), "lambda": lambda, "last_stable_t1": cct}))
            .collect();
        println!(
            "{}",
            serde_json::to_string(&json!({"scenarios": cells.len(), "cct": v}))?
        );
    } else {
        println!("{} scenarios written to {}", cells.len(), a.out.display());
        for (op, law, lambda, cct) in &est {
            println!(
                "op {op} law {:<11} lambda {lambda:<8} last stable t1 on the grid: {}",
                law.name(),
                cct.map(|c| format!("{c:.4} s"))
                    .unwrap_or_else(|| "none".into())
            );
        }
    }
    Ok(0)
}
