//! `dfl sweep`: a grid of scenarios run in parallel and streamed to CSV in grid order
//! ([`dfl_runtime::sweep::run_stream`], [`dfl_runtime::sweep::part`]), with the CCT
//! estimate per law and an optional plot; `--resume` continues an interrupted sweep.

use crate::args::{CaseOpt, FaultArgs};
use crate::args::{bad, parse_grid, spec_from};
use crate::out::print_json;
use clap::{Args, Subcommand};
use dfl_runtime::error::Result;
use dfl_runtime::models::Law;
use dfl_runtime::output::write_atomic;
use dfl_runtime::plot::{Chart, Marker, Markers, Series, write_svg};
use dfl_runtime::scenario::SimSpec;
use dfl_runtime::sweep::part::{PartWriter, Recorded, ShardOf, part_path};
use dfl_runtime::sweep::{
    CctTracker, Estimate, Grid, Point, StreamLimits, merge_shards, parse_shard, run_stream,
    shard_range,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};

/// The output file: `--resume F` or `--out F` (the same when both are given), or
/// `sweep.csv`.
fn out_path(a: &SweepArgs) -> Result<PathBuf> {
    Ok(
        crate::args::out_or_resume(&a.out, &a.resume)?
            .unwrap_or_else(|| PathBuf::from("sweep.csv")),
    )
}

/// Scenario `i` at `p`, in words (for messages).
fn describe(i: usize, p: &Point) -> String {
    format!(
        "scenario {i} (op {}, law {}, lambda {}, t1 {})",
        p.op,
        p.law.name(),
        p.lambda,
        p.t1
    )
}

pub fn cmd_sweep(a: SweepArgs) -> Result<i32> {
    if let Some(SweepAction::Merge { out, parts }) = &a.action {
        return cmd_merge(out, parts);
    }
    let shard = a
        .shard
        .as_deref()
        .map(parse_shard)
        .transpose()
        .map_err(|e| bad(format!("--{e}")))?;
    let out = out_path(&a)?;
    let case = a.case.load()?;
    crate::out::note_override(&case, a.fault.plant);
    let grid = Grid {
        ops: a.op.clone(),
        laws: a.laws.clone(),
        lambdas: parse_grid("--lambda", &a.lambda)?,
        t1s: parse_grid("--t1", &a.t1)?,
    };
    if let Some(t) = a.threads
        && t == 0
    {
        return Err(bad("--threads 0: need at least one thread"));
    }
    if a.flush_rows == 0 {
        return Err(bad("--flush-rows 0: need at least one row per flush"));
    }
    let spec_at = |p: &Point| -> Result<SimSpec> {
        let mut fa = a.fault.clone();
        fa.law = p.law;
        let mut spec = spec_from(&case, p.op, &fa, Some(p.lambda), p.t1)?;
        spec.stop_when_unstable = true;
        spec.record_rows = false;
        Ok(spec)
    };
    // Bad flags fail before anything runs: every value of every axis is checked (with
    // the first value of the others); each scenario's spec is built when it runs.
    if !grid.is_empty() {
        let first = grid.point(0);
        for op in &grid.ops {
            spec_at(&Point { op, ..first })?;
        }
        for &lambda in &grid.lambdas {
            spec_at(&Point { lambda, ..first })?;
        }
        for &t1 in &grid.t1s {
            spec_at(&Point { t1, ..first })?;
        }
    }
    let total = grid.len();
    let range = match shard {
        Some((k, n)) => shard_range(total, k, n),
        None => 0..total,
    };
    let shard_of = shard.map(|(k, n)| ShardOf { k, n, total });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| bad(format!("--threads: {e}")))?;

    let mut tracker = CctTracker::new(&grid, range.start);
    let mut failed = 0usize;
    let mut first_failure: Option<String> = None;
    let mut note = |i: usize, stable: Option<bool>, msg: Option<&str>| {
        if let Some(m) = msg {
            failed += 1;
            if first_failure.is_none() {
                first_failure = Some(format!("{}: {m}", describe(i, &grid.point(i))));
            }
        }
        tracker.push(stable);
    };
    let (mut writer, done) = if a.resume.is_some() {
        let mut i = range.start;
        let (w, done) = PartWriter::resume(
            &out,
            shard_of,
            range.clone(),
            |i| grid.point(i),
            |r| {
                match r {
                    Recorded::Ran(s) => note(i, Some(s), None),
                    Recorded::Failed(m) => note(i, None, Some(&m)),
                }
                i += 1;
            },
        )
        .map_err(|e| match e.kind() {
            dfl_runtime::error::ErrorKind::BadInput => bad(format!("--resume: {e}")),
            _ => e,
        })?;
        (w.with_flush_rows(a.flush_rows), done)
    } else {
        (
            PartWriter::create(&out, shard_of)?.with_flush_rows(a.flush_rows),
            0,
        )
    };
    let todo = range.start + done..range.end;
    if a.resume.is_some() && !a.json {
        eprintln!(
            "resuming {}: {done} of {} scenarios done, {} to run",
            part_path(&out).display(),
            range.len(),
            todo.len()
        );
    }
    let bar = if a.quiet || a.json {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(todo.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} scenarios, {per_sec}, eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    };
    let streamed = run_stream(
        &case,
        todo,
        |i| spec_at(&grid.point(i)),
        &pool,
        &bar,
        StreamLimits::default(),
        |i, o| {
            let p = grid.point(i);
            let o = match o {
                Err(e) if a.fail_fast => {
                    writer.flush()?;
                    return Err(e.within(format!(
                        "{} (--fail-fast; the rows before it are in {})",
                        describe(i, &p),
                        part_path(&out).display()
                    )));
                }
                o => o,
            };
            match &o {
                Err(e) => note(i, None, Some(&e.to_string())),
                Ok(c) => note(i, Some(c.stable), None),
            }
            writer.write(i, &p, &o)?;
            Ok(())
        },
    );
    bar.finish_and_clear();
    streamed?;
    writer.finish()?;
    let est = tracker.finish();
    let ran = range.len();
    if let Some(first) = &first_failure {
        eprintln!(
            "{failed} of {ran} scenarios failed (error rows in {}); the first: {first}",
            out.display()
        );
    }
    if let Some((k, n)) = shard {
        if a.json {
            print_json(&json!({
                "scenarios": ran, "failed": failed, "shard": format!("{k}/{n}"),
                "first": range.start, "total": total
            }));
        } else {
            println!(
                "shard {k}/{n}: scenarios {}..{} of {total} written to {}",
                range.start,
                range.end,
                out.display()
            );
        }
        return Ok(0);
    }
    if let Some(p) = &a.plot {
        plot(p, &grid, &est, a.fault.t0)?;
    }
    if a.json {
        let v: Vec<_> = est
            .iter()
            .map(|e| {
                json!({
                    "op": e.op, "law": e.law.name(), "lambda": e.lambda,
                    "last_stable_t1": e.last_stable_t1, "stable_to_limit": e.stable_to_limit,
                    "failed": e.failed
                })
            })
            .collect();
        print_json(&json!({"scenarios": ran, "failed": failed, "cct": v}));
    } else {
        println!("{ran} scenarios written to {}", out.display());
        for e in &est {
            let what = match (e.last_stable_t1, e.stable_to_limit) {
                (Some(c), true) => {
                    format!("{c:.4} s (stable to the limit: the CCT is beyond the grid)")
                }
                (Some(c), false) => format!("{c:.4} s"),
                (None, _) => "none".into(),
            };
            let fails = if e.failed > 0 {
                format!(" ({} failed)", e.failed)
            } else {
                String::new()
            };
            println!(
                "op {} law {:<11} lambda {:<8} last stable t1 on the grid: {what}{fails}",
                e.op,
                e.law.name(),
                e.lambda
            );
        }
    }
    Ok(0)
}

/// The estimate plot: per (op, law) a line of the largest stable fault duration against
/// lambda; a lambda stable through the grid's largest t1 is a marker at that limit and a
/// lambda with no stable t1 a marker at the smallest, not numbers.
fn plot(path: &Path, grid: &Grid, est: &[Estimate], t0: f64) -> Result<()> {
    let t_max = grid.t1s.iter().copied().fold(f64::NEG_INFINITY, f64::max) - t0;
    let t_min = grid.t1s.iter().copied().fold(f64::INFINITY, f64::min) - t0;
    let mut lines: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
    let mut limit = Markers {
        label: format!(
            "stable to the limit (every t1 up to {:.4} s stable)",
            t_max + t0
        ),
        shape: Marker::Up,
        points: Vec::new(),
    };
    let mut none = Markers {
        label: format!("no stable t1 (unstable from t1 = {:.4} s)", t_min + t0),
        shape: Marker::Down,
        points: Vec::new(),
    };
    for e in est {
        let label = format!("op {}, law {}", e.op, e.law.name());
        let k = match lines.iter().position(|l| l.0 == label) {
            Some(k) => k,
            None => {
                lines.push((label, vec![], vec![]));
                lines.len() - 1
            }
        };
        let y = match (e.last_stable_t1, e.stable_to_limit) {
            (Some(_), true) => {
                limit.points.push((k, e.lambda, t_max));
                f64::NAN
            }
            (Some(c), false) => c - t0,
            (None, _) => {
                none.points.push((k, e.lambda, t_min));
                f64::NAN
            }
        };
        lines[k].1.push(e.lambda);
        lines[k].2.push(y);
    }
    let chart = Chart {
        title: "critical fault duration (grid estimate) against fault location".into(),
        x_label: "fault location λ (fraction of the circuit from its from-bus)",
        y_label: "largest stable t1 - t0 on the grid (s)",
        series: lines
            .iter()
            .map(|(l, x, y)| Series {
                label: l.clone(),
                x,
                y,
            })
            .collect(),
        hlines: vec![],
        markers: [limit, none]
            .into_iter()
            .filter(|m| !m.points.is_empty())
            .collect(),
    };
    write_svg(path, &chart)?;
    Ok(())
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

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// Operating points, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "II")]
    pub op: Vec<String>,
    /// Laws, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "none,proposed")]
    pub laws: Vec<Law>,
    /// Fault locations: comma-separated values, or start:stop:count.
    #[arg(long, default_value = "0.005:0.99:12")]
    pub lambda: String,
    /// Clearing times t1 (s): comma-separated values, or start:stop:count.
    #[arg(long, default_value = "0.15:1.0:18")]
    pub t1: String,
    #[command(flatten)]
    pub fault: FaultArgs,
    /// Threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only the K-th of N deterministic shards of the grid (contiguous blocks, 1-based
    /// K), for batch schedulers; the CSV gets a first `scenario` column (index in the whole
    /// grid) and a `# shard K/N of TOTAL` last line. Join with `dfl sweep merge`.
    #[arg(long, value_name = "K/N", conflicts_with = "plot")]
    pub shard: Option<String>,
    /// CSV of the grid [default: sweep.csv]. Rows are written to `F.csv.part` in grid
    /// order as they finish (flushed in batches); the file is renamed to F.csv when the
    /// last row is written, so F.csv is never half written. A scenario that fails is a
    /// row with its message in the last column, `error` (`stable` and
    /// `max_separation_deg` then empty); the sweep goes on, exits 0 and says on stderr
    /// how many failed.
    #[arg(long, value_name = "F.csv")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted sweep from `F.csv.part` (give the same other flags): its
    /// rows are checked to be the first rows of this grid, a torn last line is dropped,
    /// the remaining scenarios run, and F.csv comes out byte for byte as an
    /// uninterrupted run writes it. Works with --shard.
    #[arg(long, value_name = "F.csv")]
    pub resume: Option<PathBuf>,
    /// Rows written to F.csv.part at most between two flushes (also flushed 0.5 s after
    /// the last flush): 1 loses at most the running scenarios to a kill.
    #[arg(long, value_name = "N", default_value_t = dfl_runtime::sweep::part::FLUSH_ROWS)]
    pub flush_rows: usize,
    /// Stop at the first failed scenario (in grid order) and exit with its error's code
    /// (2 bad input, 3 numerical); the rows before it stay in F.csv.part.
    #[arg(long)]
    pub fail_fast: bool,
    /// SVG plot of the CCT estimate against lambda per law; a lambda stable at every t1
    /// of the grid is drawn as "stable to the limit" (a triangle at the grid's largest
    /// t1), one with no stable t1 as a downward triangle at the smallest, not as values.
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub case: CaseOpt,
}

#[derive(Subcommand, Debug)]
pub enum SweepAction {
    /// Join the CSVs of all shards of `dfl sweep --shard K/N` (any order) into the CSV of
    /// the whole grid, as one unsharded `dfl sweep` writes it.
    Merge {
        /// The joined CSV.
        #[arg(value_name = "OUT.csv")]
        out: PathBuf,
        /// The shards' CSVs.
        #[arg(value_name = "PARTS", required = true)]
        parts: Vec<PathBuf>,
    },
}
