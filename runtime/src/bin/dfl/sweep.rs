//! `dfl sweep`: a grid of scenarios run in parallel ([`dfl_runtime::sweep::run_specs`]),
//! written as CSV, with the CCT estimate per law and an optional plot.

use crate::cli::{SweepAction, SweepArgs, bad, parse_grid, print_json, spec_from};
use dfl_runtime::error::Result;
use dfl_runtime::output::write_atomic;
use dfl_runtime::plot::{Chart, Series, write_svg};
use dfl_runtime::sweep::{
    cct_estimates, merge_shards, parse_shard, run_specs, shard_csv, shard_range, sweep_csv,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::PathBuf;

pub fn cmd_sweep(a: SweepArgs) -> Result<i32> {
    if let Some(SweepAction::Merge { out, parts }) = &a.action {
        return cmd_merge(out, parts);
    }
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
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
                    let mut spec = spec_from(&case, op, &fa, Some(lambda), t1)?;
                    spec.stop_when_unstable = true;
                    spec.record_rows = false;
                    jobs.push(spec);
                }
            }
        }
    }
    let total = jobs.len();
    let range = match shard {
        Some((k, n)) => shard_range(total, k, n),
        None => 0..total,
    };
    let jobs = &jobs[range.clone()];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| bad(format!("--threads: {e}")))?;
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
    let cells = run_specs(&case, jobs, &pool, &bar);
    bar.finish_and_clear();
    let cells = cells?;
    if let Some((k, n)) = shard {
        let text = shard_csv(&cells, range.start, k, n, total);
        write_atomic(&a.out, text.as_bytes())?;
        if a.json {
            print_json(
                &json!({"scenarios": cells.len(), "shard": format!("{k}/{n}"), "first": range.start, "total": total}),
            );
        } else {
            println!(
                "shard {k}/{n}: scenarios {}..{} of {total} written to {}",
                range.start,
                range.end,
                a.out.display()
            );
        }
        return Ok(0);
    }
    let text = sweep_csv(&cells);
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
    if a.json {
        let v: Vec<_> = est
            .iter()
            .map(|(op, law, lambda, cct)| json!({"op": op, "law": law.name(), "lambda": lambda, "last_stable_t1": cct}))
            .collect();
        print_json(&json!({"scenarios": cells.len(), "cct": v}));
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

/// `dfl sweep merge OUT PARTS...`.
fn cmd_merge(out: &std::path::Path, parts: &[PathBuf]) -> Result<i32> {
    let mut texts = Vec::with_capacity(parts.len());
    for p in parts {
        let t = std::fs::read_to_string(p).map_err(|e| bad(format!("{}: {e}", p.display())))?;
        texts.push((p.display().to_string(), t));
    }
    let text = merge_shards(&texts)?;
    write_atomic(out, text.as_bytes())?;
    println!(
        "{} scenarios from {} shards written to {}",
        text.lines().count() - 1,
        parts.len(),
        out.display()
    );
    Ok(0)
}
