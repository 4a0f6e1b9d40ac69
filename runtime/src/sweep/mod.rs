//! Parallel scenario grids: fault location x clearing time (x operating point x law).
//!
//! A sweep streams ([`run_stream`]): each scenario's [`Outcome`] (its [`Cell`], or the
//! error that stopped it: a failed scenario does not stop the sweep) reaches the caller
//! in grid order as soon as it and every earlier one have finished, with memory bounded
//! whatever the grid's size. [`part`] writes the rows to `OUT.part` as they come and
//! resumes an interrupted sweep from it; [`shard`] splits a grid for batch schedulers.

pub mod part;
pub mod shard;
mod stream;

pub use shard::{SHARD_INDEX_COLUMN, merge_shards, parse_shard, shard_range};
pub use stream::{StreamLimits, prep_key, run_stream};

use crate::case::Case;
use crate::error::{Error, Result};
use crate::models::Law;
use crate::scenario::SimSpec;
use indicatif::ProgressBar;

/// One cell of a sweep: a scenario that ran.
#[derive(Clone, Debug)]
pub struct Cell {
    pub op: String,
    pub law: Law,
    pub lambda: f64,
    pub t1: f64,
    pub stable: bool,
    pub max_separation_deg: f64,
}

/// What one scenario of a sweep gave: its cell, or the error that stopped it (bad spec,
/// failed preparation of its fault or operating point, failed simulation).
pub type Outcome = std::result::Result<Cell, Error>;

/// A sweep grid: the Cartesian product op x law x lambda x t1, in that order (t1
/// innermost): scenario `i` is a pure function of `i`, so no list of scenarios is kept.
#[derive(Clone, Debug)]
pub struct Grid {
    pub ops: Vec<String>,
    pub laws: Vec<Law>,
    pub lambdas: Vec<f64>,
    pub t1s: Vec<f64>,
}

/// The grid point of one scenario: the columns that name its row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point<'a> {
    pub op: &'a str,
    pub law: Law,
    pub lambda: f64,
    pub t1: f64,
}

impl Grid {
    /// Number of scenarios.
    pub fn len(&self) -> usize {
        self.ops.len() * self.laws.len() * self.lambdas.len() * self.t1s.len()
    }

    /// Whether the grid has no scenario.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The point of scenario `i` (< [`Grid::len`]).
    pub fn point(&self, i: usize) -> Point<'_> {
        let n_t = self.t1s.len();
        let n_l = self.lambdas.len();
        let n_law = self.laws.len();
        let t = i % n_t;
        let l = (i / n_t) % n_l;
        let law = (i / (n_t * n_l)) % n_law;
        let op = i / (n_t * n_l * n_law);
        Point {
            op: &self.ops[op],
            law: self.laws[law],
            lambda: self.lambdas[l],
            t1: self.t1s[t],
        }
    }
}

/// The header of the `dfl sweep` CSV.
pub const HEADER: [&str; 7] = [
    "op",
    "law",
    "lambda",
    "t1",
    "stable",
    "max_separation_deg",
    "error",
];

/// The fields of the CSV row of scenario `p`: its point, then `stable` (0/1) and
/// `max_separation_deg` with an empty `error` when it ran, or those two empty and the
/// error message (on one line: line breaks become spaces) when it failed. Numbers in
/// shortest round-trip form.
pub fn row_fields(p: &Point, outcome: &Outcome) -> [String; 7] {
    let (stable, sep, error) = match outcome {
        Ok(c) => (
            (c.stable as u8).to_string(),
            c.max_separation_deg.to_string(),
            String::new(),
        ),
        Err(e) => (String::new(), String::new(), one_line(&e.to_string())),
    };
    [
        p.op.to_string(),
        p.law.name().to_string(),
        p.lambda.to_string(),
        p.t1.to_string(),
        stable,
        sep,
        error,
    ]
}

/// `s` on one line: every line break a space.
fn one_line(s: &str) -> String {
    s.replace("\r\n", " ").replace(['\n', '\r'], " ")
}

/// CSV text of records (RFC 4180 quoting where a field needs it, `\n` line ends).
pub(crate) fn csv_text<I, R>(records: I) -> String
where
    I: IntoIterator<Item = R>,
    R: IntoIterator,
    R::Item: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in records {
        // Writing to a Vec cannot fail.
        let _ = w.write_record(r);
    }
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

/// The `dfl sweep` CSV text of a whole grid's outcomes (`(point, outcome)` in grid order):
/// [`HEADER`], then one [`row_fields`] row per scenario.
pub fn sweep_csv<'a>(rows: impl IntoIterator<Item = (Point<'a>, &'a Outcome)>) -> String {
    let mut text = csv_text([HEADER]);
    for (p, o) in rows {
        text.push_str(&csv_text([row_fields(&p, o)]));
    }
    text
}

/// The CCT estimate of one (op, law, lambda) of a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub op: String,
    pub law: Law,
    pub lambda: f64,
    /// The largest clearing time of the run of stable clearing times that starts at the
    /// grid's first one (`None`: the first is unstable or failed).
    pub last_stable_t1: Option<f64>,
    /// Every clearing time of the grid is stable: the CCT is beyond the grid
    /// ("stable to the limit"), `last_stable_t1` is only a lower bound.
    pub stable_to_limit: bool,
    /// Scenarios of this (op, law, lambda) that failed.
    pub failed: usize,
}

/// [`Estimate`]s computed as the rows of a grid come, in grid order: one estimate per
/// (op, law, lambda), nothing kept per scenario.
pub struct CctTracker<'g> {
    grid: &'g Grid,
    /// Key index (`scenario / t1s.len()`) of the estimate being built, and that estimate
    /// (with whether its stable run is still open).
    current: Option<(usize, Estimate, bool)>,
    done: Vec<Estimate>,
    next: usize,
}

impl<'g> CctTracker<'g> {
    /// A tracker for `grid`, fed from scenario `first` (a shard's first) on.
    pub fn new(grid: &'g Grid, first: usize) -> Self {
        CctTracker {
            grid,
            current: None,
            done: Vec::new(),
            next: first,
        }
    }

    /// The next scenario's verdict: `Some(stable)`, or `None` when it failed. Rows must
    /// come in grid order without gaps.
    pub fn push(&mut self, stable: Option<bool>) {
        let i = self.next;
        self.next += 1;
        let n_t = self.grid.t1s.len();
        let key = i / n_t;
        if self.current.as_ref().is_none_or(|c| c.0 != key) {
            self.flush();
            let p = self.grid.point(i);
            self.current = Some((
                key,
                Estimate {
                    op: p.op.to_string(),
                    law: p.law,
                    lambda: p.lambda,
                    last_stable_t1: None,
                    stable_to_limit: false,
                    failed: 0,
                },
                true,
            ));
        }
        let t1 = self.grid.t1s[i % n_t];
        let Some((_, est, open)) = self.current.as_mut() else {
            return;
        };
        if stable.is_none() {
            est.failed += 1;
        }
        if *open && stable == Some(true) {
            est.last_stable_t1 = Some(t1);
        } else {
            *open = false;
        }
        if i % n_t == n_t - 1 {
            est.stable_to_limit = *open;
        }
    }

    fn flush(&mut self) {
        if let Some((_, est, _)) = self.current.take() {
            self.done.push(est);
        }
    }

    /// The estimates, in grid order (a key whose rows were not all pushed is partial:
    /// never `stable_to_limit`).
    pub fn finish(mut self) -> Vec<Estimate> {
        self.flush();
        self.done
    }
}

/// Run every spec of `jobs` in `pool` (in parallel; each prepared and simulated on its
/// own, as `dfl sweep` does), ticking `bar` per scenario: the outcome of each, in the
/// order of `jobs`. A failed scenario is its outcome; the others still run.
pub fn run_outcomes(
    case: &Case,
    jobs: &[SimSpec],
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Vec<Outcome> {
    let mut out = Vec::with_capacity(jobs.len());
    let r = run_stream(
        case,
        0..jobs.len(),
        |i| Ok(jobs[i].clone()),
        pool,
        bar,
        StreamLimits::default(),
        |_, o| {
            out.push(o);
            Ok(())
        },
    );
    debug_assert!(r.is_ok(), "the sink never fails");
    out
}

/// [`run_outcomes`], failing with the first failed scenario's error (in the order of
/// `jobs`).
pub fn run_specs(
    case: &Case,
    jobs: &[SimSpec],
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<Vec<Cell>> {
    run_outcomes(case, jobs, pool, bar).into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            ops: vec!["I".into(), "II".into()],
            laws: vec![Law::None, Law::Proposed],
            lambdas: vec![0.1, 0.5, 0.9],
            t1s: vec![0.2, 0.3, 0.4, 0.5],
        }
    }

    #[test]
    fn grid_points_are_in_op_law_lambda_t1_order() {
        let g = grid();
        assert_eq!(g.len(), 48);
        let mut k = 0;
        for op in &g.ops {
            for &law in &g.laws {
                for &lambda in &g.lambdas {
                    for &t1 in &g.t1s {
                        assert_eq!(
                            g.point(k),
                            Point {
                                op,
                                law,
                                lambda,
                                t1
                            }
                        );
                        k += 1;
                    }
                }
            }
        }
    }

    #[test]
    fn estimates_follow_the_leading_stable_run() {
        let g = Grid {
            ops: vec!["II".into()],
            laws: vec![Law::None],
            lambdas: vec![0.1, 0.5, 0.9, 0.95],
            t1s: vec![0.2, 0.3, 0.4],
        };
        let mut t = CctTracker::new(&g, 0);
        // lambda 0.1: stable, stable, unstable -> 0.3.
        // lambda 0.5: all stable -> stable to the limit at 0.4.
        // lambda 0.9: unstable first -> none.
        // lambda 0.95: stable, failed, stable -> 0.2, one failure.
        for s in [
            Some(true),
            Some(true),
            Some(false),
            Some(true),
            Some(true),
            Some(true),
            Some(false),
            Some(true),
            Some(true),
            Some(true),
            None,
            Some(true),
        ] {
            t.push(s);
        }
        let e = t.finish();
        let summary: Vec<_> = e
            .iter()
            .map(|e| (e.lambda, e.last_stable_t1, e.stable_to_limit, e.failed))
            .collect();
        assert_eq!(
            summary,
            [
                (0.1, Some(0.3), false, 0),
                (0.5, Some(0.4), true, 0),
                (0.9, None, false, 0),
                (0.95, Some(0.2), false, 1)
            ]
        );
    }

    #[test]
    fn error_rows_quote_the_message_and_leave_the_verdict_empty() {
        let p = Point {
            op: "II",
            law: Law::None,
            lambda: 0.5,
            t1: 0.25,
        };
        let ok: Outcome = Ok(Cell {
            op: "II".into(),
            law: Law::None,
            lambda: 0.5,
            t1: 0.25,
            stable: true,
            max_separation_deg: 61.5,
        });
        let bad: Outcome = Err(Error::bad_input("no \"x\", y\nor z"));
        let text = sweep_csv([(p, &ok), (p, &bad)]);
        assert_eq!(
            text,
            "op,law,lambda,t1,stable,max_separation_deg,error\n\
             II,none,0.5,0.25,1,61.5,\n\
             II,none,0.5,0.25,,,\"no \"\"x\"\", y or z\"\n"
        );
    }
}
