//! A whole screen in two calls, for the command line and the Python package alike: its
//! front door ([`plan`]: the laws it runs, the contingencies, every check before anything
//! runs or is written), then its runs ([`run`]: the ranking runs of a ranking screen, the
//! worst of them, the CCT searches), reporting its progress phase by phase.

use super::{Contingency, Ranked, ScreenOptions, ScreenRow, Workers, check, check_rank};
use super::{none_first, rank, report, screen, worst};
use crate::case::Case;
use crate::error::Result;
use crate::models::Law;
use crate::study::Names;

/// A ranking screen: every contingency run once without control cleared at `t1_s`, the
/// CCTs searched for the worst `top`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranking {
    pub top: usize,
    pub t1_s: f64,
}

/// A phase of a screen's runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// The ranking runs, cleared at `t1_s`.
    Ranking { t1_s: f64 },
    /// The CCT searches.
    Cct,
}

/// What a screen reports as it runs: each phase with its number of runs before it
/// starts, each finished run, the end of each phase. `()` reports nothing.
pub trait Progress: Sync {
    fn start(&self, _phase: Phase, _runs: usize) {}
    fn tick(&self) {}
    fn finish(&self) {}
}

impl Progress for () {}

/// A checked screen, ready to run.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The laws, law none first (the ranking and the comparison need it), each once.
    pub laws: Vec<Law>,
    /// Every contingency (a ranking screen ranks them all).
    pub contingencies: Vec<Contingency>,
    pub ranking: Option<Ranking>,
}

/// The front door of a screen of `laws` on `case` at operating point `op`: law none
/// first, then `laws` in order, each once; [`check`] (or [`check_rank`] for a ranking
/// screen). Nothing runs.
pub fn plan(
    case: &Case,
    op: &str,
    laws: &[Law],
    opts: &ScreenOptions,
    ranking: Option<Ranking>,
    name: Names,
) -> Result<Plan> {
    let all = none_first(laws);
    let contingencies = match ranking {
        None => check(case, op, &all, opts, name)?,
        Some(r) => check_rank(case, op, &all, opts, r.t1_s, r.top, name)?,
    };
    Ok(Plan {
        laws: all,
        contingencies,
        ranking,
    })
}

/// What a screen found: the CCT rows ([`screen`]) and, for a ranking screen, every
/// contingency's ranking run ([`rank`]).
#[derive(Clone, Debug)]
pub struct Screened {
    pub rows: Vec<ScreenRow>,
    pub ranked: Option<Vec<Ranked>>,
}

impl Screened {
    /// The output rows (`dfl screen --json` and `--out`, Python's `Case.screen`).
    pub fn output_rows(&self) -> Vec<report::OutRow<'_>> {
        report::output_rows(&self.rows, self.ranked.as_deref())
    }
}

/// Run a planned screen by `workers` (their `done` is replaced by `progress`'s tick):
/// for a ranking screen the ranking runs and then the CCT searches of the worst, else
/// the CCT searches of every contingency.
pub fn run(
    case: &Case,
    op: &str,
    plan: &Plan,
    opts: &ScreenOptions,
    workers: Workers<'_>,
    progress: &dyn Progress,
) -> Result<Screened> {
    let tick = || progress.tick();
    let w = Workers {
        done: &tick,
        ..workers
    };
    let (ranked, searched) = match plan.ranking {
        None => (None, None),
        Some(r) => {
            progress.start(Phase::Ranking { t1_s: r.t1_s }, plan.contingencies.len());
            let ranked = rank(case, op, opts, &plan.contingencies, r.t1_s, w)?;
            progress.finish();
            let worst = worst(&ranked, r.top);
            (Some(ranked), Some(worst))
        }
    };
    let searched = searched.as_deref().unwrap_or(&plan.contingencies);
    progress.start(Phase::Cct, searched.len() * plan.laws.len());
    let rows = screen(case, op, &plan.laws, opts, searched, w)?;
    progress.finish();
    Ok(Screened { rows, ranked })
}
