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

/// The `dfl sweep` CSV text of `cells`: `op,law,lambda,t1,stable,max_separation_deg`,
/// numbers in shortest round-trip form, `stable` as 0/1.
pub fn sweep_csv(cells: &[Cell]) -> String {
    let mut text = String::from("op,law,lambda,t1,stable,max_separation_deg\n");
    for c in cells {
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
    text
}

/// Column of a shard's CSV with the scenario's index in the whole grid (`dfl sweep --shard`).
pub const SHARD_INDEX_COLUMN: &str = "scenario";

/// Parse `K/N` (1 <= K <= N): the K-th of N shards.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || {
        crate::error::Error::bad_input(format!(
            "--shard {s}: expected K/N with 1 <= K <= N (the K-th of N shards)"
        ))
    };
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// The scenarios of shard `k` of `n` (1-based) of a grid of `total`: a contiguous block,
/// the blocks as even as they can be, so any scheduler gets the same split.
pub fn shard_range(total: usize, k: usize, n: usize) -> std::ops::Range<usize> {
    (total * (k - 1) / n)..(total * k / n)
}

/// The CSV of one shard: the [`sweep_csv`] columns after a first column
/// [`SHARD_INDEX_COLUMN`] with each cell's index in the whole grid, and a last line
/// `# shard K/N of TOTAL`.
pub fn shard_csv(cells: &[Cell], first: usize, k: usize, n: usize, total: usize) -> String {
    let body = sweep_csv(cells);
    let mut lines = body.lines();
    let mut text = format!(
        "{SHARD_INDEX_COLUMN},{}\n",
        lines.next().unwrap_or_default()
    );
    for (i, l) in lines.enumerate() {
        text.push_str(&format!("{},{l}\n", first + i));
    }
    text.push_str(&format!("# shard {k}/{n} of {total}\n"));
    text
}

/// Join shard CSVs (`(name, text)`, in any order) into the [`sweep_csv`] text of the whole
/// grid. Every shard of the same split must be there exactly once; errors name the part.
pub fn merge_shards(parts: &[(String, String)]) -> Result<String> {
    use crate::error::Error;
    let mut split: Option<(usize, usize)> = None;
    let mut seen: Vec<Option<String>> = Vec::new();
    let mut rows: Vec<Option<String>> = Vec::new();
    let mut header: Option<String> = None;
    for (name, text) in parts {
        let bad = |m: String| Error::bad_input(format!("{name}: {m}"));
        let mut lines: Vec<&str> = text.lines().collect();
        let trailer = lines.pop().unwrap_or_default();
        let spec = trailer.strip_prefix("# shard ").ok_or_else(|| {
            bad("not a shard of `dfl sweep --shard` (no `# shard K/N of TOTAL` last line)".into())
        })?;
        let (kn, total) = spec
            .split_once(" of ")
            .ok_or_else(|| bad(format!("bad shard line `{trailer}`")))?;
        let (k, n) = parse_shard(kn).map_err(|e| bad(e.to_string()))?;
        let total: usize = total
            .trim()
            .parse()
            .map_err(|_| bad(format!("bad shard line `{trailer}`")))?;
        match split {
            None => {
                split = Some((n, total));
                seen = vec![None; n];
                rows = vec![None; total];
            }
            Some((n0, t0)) if (n0, t0) != (n, total) => {
                return Err(bad(format!(
                    "shard of {n} shards of {total} scenarios, but the first part is of {n0} shards of {t0}"
                )));
            }
            _ => {}
        }
        if let Some(other) = &seen[k - 1] {
            return Err(bad(format!("shard {k}/{n} is also in {other}")));
        }
        seen[k - 1] = Some(name.clone());
        let Some((head, body)) = lines.split_first() else {
            return Err(bad("empty".into()));
        };
        let h = head
            .strip_prefix(&format!("{SHARD_INDEX_COLUMN},"))
            .ok_or_else(|| {
                bad(format!(
                    "header does not start with `{SHARD_INDEX_COLUMN},`"
                ))
            })?;
        match &header {
            None => header = Some(h.to_string()),
            Some(h0) if h0 != h => return Err(bad(format!("header `{h}` differs from `{h0}`"))),
            _ => {}
        }
        let range = shard_range(total, k, n);
        if body.len() != range.len() {
            return Err(bad(format!(
                "shard {k}/{n} should have {} rows, has {} (incomplete?)",
                range.len(),
                body.len()
            )));
        }
        for (line_no, l) in body.iter().enumerate() {
            let (idx, rest) = l.split_once(',').ok_or_else(|| {
                bad(format!(
                    "line {}: no `{SHARD_INDEX_COLUMN}` value",
                    line_no + 2
                ))
            })?;
            let idx: usize = idx
                .parse()
                .map_err(|_| bad(format!("line {}: bad index `{idx}`", line_no + 2)))?;
            if !range.contains(&idx) {
                return Err(bad(format!(
                    "line {}: scenario {idx} is not in shard {k}/{n} ({range:?})",
                    line_no + 2
                )));
            }
            rows[idx] = Some(rest.to_string());
        }
    }
    let Some((n, _)) = split else {
        return Err(Error::bad_input("no parts to merge"));
    };
    let missing: Vec<String> = (0..n)
        .filter(|k| seen[*k].is_none())
        .map(|k| format!("{}/{n}", k + 1))
        .collect();
    if !missing.is_empty() {
        return Err(Error::bad_input(format!(
            "missing shard(s) {}",
            missing.join(", ")
        )));
    }
    let mut text = format!("{}\n", header.unwrap_or_default());
    for (i, r) in rows.into_iter().enumerate() {
        let r = r.ok_or_else(|| Error::bad_input(format!("scenario {i} is in no part")))?;
        text.push_str(&r);
        text.push('\n');
    }
    Ok(text)
}

#[cfg(test)]
mod shard_tests {
    use super::*;

    #[test]
    fn shards_cover_every_scenario_once_in_order() {
        for total in [0usize, 1, 5, 12, 97] {
            for n in 1..=7 {
                let all: Vec<usize> = (1..=n).flat_map(|k| shard_range(total, k, n)).collect();
                assert_eq!(all, (0..total).collect::<Vec<_>>(), "total {total}, n {n}");
            }
        }
        assert_eq!(parse_shard("2/5").unwrap(), (2, 5));
        for bad in ["0/5", "6/5", "5", "a/b", "1/0"] {
            let e = parse_shard(bad).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("--shard {bad}: expected K/N")),
                "{e}"
            );
        }
    }
}
