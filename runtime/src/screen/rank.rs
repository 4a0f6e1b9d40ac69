//! The ranking of a large screen: every contingency run once without control at a fixed
//! clearing time, worst first.

use super::journal::Workers;
use super::{Contingency, ScreenOptions, check, failure_kind, pre_fault_of, spec_at};
use crate::case::Case;
use crate::error::{Error, ErrorKind, Result};
use crate::models::Law;
use crate::scenario::{PreFault, prepare_on, simulate_prepared};
use crate::study::{Field, Names};
use rayon::prelude::*;

/// One contingency run once at the ranking clearing time ([`rank`]).
#[derive(Clone, Debug)]
pub struct Ranked {
    pub contingency: Contingency,
    /// The verdict at the ranking clearing time; `None`: no run (see `failure`).
    pub stable: Option<bool>,
    /// Largest rotor-angle separation of the run (deg), to the loss of synchronism for
    /// an unstable one.
    pub max_separation_deg: Option<f64>,
    /// When the stability criterion was first violated (s).
    pub t_unstable: Option<f64>,
    /// Why there is no run: `islanded`, `no solution` or `diverged` (as [`ScreenRow`]).
    pub failure: Option<&'static str>,
    pub error: Option<String>,
}

impl Ranked {
    /// The ranking key, worst first: unstable by the time of the loss of synchronism,
    /// then stable by the separation (largest first), then failed runs.
    fn key(&self) -> (u8, f64) {
        match (self.stable, self.t_unstable, self.max_separation_deg) {
            (Some(false), t, _) => (0, t.unwrap_or(0.0)),
            (Some(true), _, Some(sep)) => (1, -sep),
            _ => (2, 0.0),
        }
    }
}

/// The front door of a ranking screen: [`check`], then the ranking clearing time
/// `t1_s` (after the inception, before the horizon) and `top` (at least one).
pub fn check_rank(
    case: &Case,
    op: &str,
    laws: &[Law],
    opts: &ScreenOptions,
    t1_s: f64,
    top: usize,
    name: Names,
) -> Result<Vec<Contingency>> {
    let cont = check(case, op, laws, opts, name)?;
    let t_end = opts.t_end.unwrap_or(case.simulation.t_end_s);
    if !(t1_s.is_finite() && t1_s > opts.t0 && t1_s < t_end) {
        return Err(Error::bad_input(format!(
            "{} {t1_s}: the clearing time of the ranking runs must be after {} = {} s and before the horizon {t_end} s",
            name(Field::RankT1),
            name(Field::Fault(crate::fault_rules::FaultDatum::T0)),
            opts.t0
        )));
    }
    if top == 0 {
        return Err(Error::bad_input(format!(
            "{} 0: need at least one contingency to search a CCT for",
            name(Field::Top)
        )));
    }
    Ok(cont)
}

/// Run every contingency once without control, cleared at `t1_s`, by `workers` (each
/// run recorded in its journal; those it records already not run again); ranked worst
/// first
/// ([`Ranked`]), ties in the order of `contingencies`. A contingency without a run
/// (islanding, no post-fault solution, a failed integration) is its row, last.
pub fn rank(
    case: &Case,
    op: &str,
    opts: &ScreenOptions,
    contingencies: &[Contingency],
    t1_s: f64,
    workers: Workers<'_>,
) -> Result<Vec<Ranked>> {
    let pool = workers.pool()?;
    let shared = pre_fault_of(case, op, opts, contingencies, &[Law::None]);
    let shared = shared.first().map(|(_, p)| p);
    let rows: Vec<Result<Ranked>> = pool.install(|| {
        contingencies
            .par_iter()
            .map(|c| {
                if let Some(r) = workers.ranked(c) {
                    (workers.done)();
                    return Ok(r.clone());
                }
                let r = rank_one(case, op, opts, c, t1_s, shared)?;
                if let Some(j) = workers.journal {
                    j.ranked(&r)?;
                }
                (workers.done)();
                Ok(r)
            })
            .collect()
    });
    let mut rows: Vec<Ranked> = rows.into_iter().collect::<Result<_>>()?;
    rows.sort_by(|a, b| {
        let (ka, kb) = (a.key(), b.key());
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    Ok(rows)
}

/// One ranking run: contingency `c` without control, cleared at `t1_s`.
fn rank_one(
    case: &Case,
    op: &str,
    opts: &ScreenOptions,
    c: &Contingency,
    t1_s: f64,
    shared: Option<&PreFault>,
) -> Result<Ranked> {
    let mut spec = spec_at(case, op, opts, c, Law::None, t1_s);
    spec.stop_when_unstable = true;
    spec.record_rows = false;
    let row = |failure: Option<&'static str>, error: Option<String>| Ranked {
        contingency: c.clone(),
        stable: None,
        max_separation_deg: None,
        t_unstable: None,
        failure,
        error,
    };
    let run = match shared {
        Some(p) => prepare_on(p, &spec).and_then(|prep| simulate_prepared(&prep, &spec)),
        None => crate::scenario::simulate(case, &spec),
    };
    match run {
        Ok(r) => Ok(Ranked {
            stable: Some(r.stable),
            max_separation_deg: Some(r.max_separation_deg),
            t_unstable: r.t_unstable,
            ..row(None, None)
        }),
        Err(Error::Islanded { .. }) => Ok(row(Some("islanded"), None)),
        Err(e) if e.kind() == ErrorKind::Numerical => Ok(row(
            Some(failure_kind(&e)),
            Some(format!(
                "fault at {} cleared at t1 = {t1_s} s: {e}",
                c.describe()
            )),
        )),
        Err(e) => Err(e.within(format!("fault at {}", c.describe()))),
    }
}

/// The worst `top` contingencies of a ranking that ran (failed runs have no CCT to
/// search), in ranking order.
pub fn worst(ranked: &[Ranked], top: usize) -> Vec<Contingency> {
    ranked
        .iter()
        .filter(|r| r.stable.is_some())
        .take(top)
        .map(|r| r.contingency.clone())
        .collect()
}
