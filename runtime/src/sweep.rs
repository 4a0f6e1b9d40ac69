//! Parallel scenario grids: fault location x clearing time (x operating point x law).

use crate::case::Case;
use crate::error::Result;
use crate::models::Law;
use crate::scenario::{Prepared, SimSpec, prepare, simulate_prepared};
use indicatif::ProgressBar;
use rayon::prelude::*;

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
            "{}|{:?}|{}|{}|{:?}|{:?}|{:?}|{:?}|{:?}",
            s.op,
            s.plant,
            s.fault.line,
            s.fault.circuit,
            s.fault.lambda.to_bits(),
            s.fault.t0_s.to_bits(),
            s.fault.t2_s.is_some(),
            s.bus_fault,
            s.events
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
