//! Contingency screening: for every branch (or the given ones) a three-phase fault at
//! each end cleared by opening the branch ([`FaultSet::LineEnds`]), or a fault at every
//! bus cleared without opening anything ([`FaultSet::Bus`]); the CCT by bisection on t1
//! per law, in parallel, ranked by the uncontrolled CCT. A contingency without a CCT is a
//! row that says why (it islands the network, it has no post-fault solution, the
//! integrator failed); bad input ends the screen.
//!
//! A large system is screened as operators do ([`rank`], then [`screen`] on the [`worst`]):
//! every contingency is first run once at a fixed clearing time and ranked (unstable
//! first, the earliest loss of synchronism first, then the stable ones by their largest
//! rotor-angle separation), and the CCT is searched only for the worst `K`.

use crate::case::{BranchRef, Case, ModelKind};
use crate::cct::{NonMonotone, critical_clearing_time_scanned};
use crate::disturbance::BusFault;
use crate::error::{Error, ErrorKind, Result};
use crate::integrator::Method;
use crate::models::Law;
use crate::scenario::{PreFault, SimSpec};
use crate::study::{self, Field, Names};
use rayon::prelude::*;

pub mod journal;
mod rank;
pub mod report;
mod run;

pub use journal::{Journal, Workers};
pub use rank::{Ranked, check_rank, rank, worst};
pub use run::{Phase, Plan, Progress, Ranking, Screened, plan, run};

/// Which contingencies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FaultSet {
    /// A fault at each end of every branch, cleared by opening the branch.
    #[default]
    LineEnds,
    /// A fault at every bus, cleared without opening a branch.
    Bus,
}

/// How to screen: the contingencies and the CCT search of each.
#[derive(Clone, Debug)]
pub struct ScreenOptions {
    pub faults: FaultSet,
    /// Only these branches (line ends), names as events take them ([`Case::branch_refs`]).
    pub branches: Option<Vec<String>>,
    /// Machine model of every machine; `None`: each machine's model in the case.
    pub plant: Option<ModelKind>,
    /// Fault inception (s).
    pub t0: f64,
    /// Bisection tolerance on t1 (s).
    pub tol: f64,
    /// Longest fault duration searched, t1 - t0 (s).
    pub max: f64,
    /// Horizon (s); `None`: the case's.
    pub t_end: Option<f64>,
    /// Fault impedance `r_f + j x_f` (p.u., system base); 0: a bolted fault.
    pub r_f: f64,
    pub x_f: f64,
    pub rtol: f64,
    pub atol: f64,
    pub method: Method,
    /// Clearing times checked below each CCT bracket for an earlier boundary (as `dfl
    /// cct --scan`; [`crate::cct::critical_clearing_time_scanned`]); 0: bisection only.
    pub scan: usize,
}

impl Default for ScreenOptions {
    /// The `dfl screen` defaults: line ends, bolted faults at 0.1 s, CCTs to 1 ms up to
    /// 1 s of fault, Radau IIA at `rtol = 1e-6`, `atol = 1e-7`.
    fn default() -> Self {
        ScreenOptions {
            faults: FaultSet::LineEnds,
            branches: None,
            plant: None,
            t0: 0.1,
            tol: 1e-3,
            max: 1.0,
            t_end: None,
            r_f: 0.0,
            x_f: 0.0,
            rtol: crate::scenario::DEFAULT_RTOL,
            atol: crate::scenario::DEFAULT_ATOL,
            method: Method::default(),
            scan: 0,
        }
    }
}

/// One contingency: the faulted bus and the branch opened at clearing (`None`: none).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Contingency {
    pub branch: Option<String>,
    pub end_bus: String,
}

impl Contingency {
    /// In words: `7-5 at bus 7`, `bus 7`.
    pub fn describe(&self) -> String {
        match &self.branch {
            Some(b) => format!("{b} at bus {}", self.end_bus),
            None => format!("bus {}", self.end_bus),
        }
    }
}

/// The CCT of one contingency under one law.
#[derive(Clone, Debug)]
pub struct ScreenRow {
    pub contingency: Contingency,
    pub law: Law,
    /// Last stable clearing time t1, s from t = 0 (as `dfl cct`'s `lower_s`).
    pub lower_s: Option<f64>,
    /// First unstable clearing time t1, s; `None`: stable to `t0 + max`.
    pub upper_s: Option<f64>,
    /// The clearing islands the network (no CCT).
    pub islands: bool,
    /// Why there is no CCT: `islanded`, `no solution` (the post-fault network or
    /// equilibrium has none) or `diverged` (the integrator failed).
    pub failure: Option<&'static str>,
    /// The message of a failed search.
    pub error: Option<String>,
    /// The scan found stability not monotone in t1 (the bracket is the earliest
    /// boundary's).
    pub non_monotone: Option<NonMonotone>,
}

/// The contingencies of `opts` on `case`.
pub fn contingencies(case: &Case, opts: &ScreenOptions, name: Names) -> Result<Vec<Contingency>> {
    let mut out = Vec::new();
    match opts.faults {
        FaultSet::Bus => {
            if opts.branches.is_some() {
                return Err(Error::bad_input(format!(
                    "{} is for line-end faults",
                    name(Field::Branches)
                )));
            }
            out.extend(case.buses.iter().map(|b| Contingency {
                branch: None,
                end_bus: b.name.clone(),
            }));
        }
        FaultSet::LineEnds => {
            let all: Vec<(&str, &str, &str)> = case
                .lines
                .iter()
                .map(|l| (l.name.as_str(), l.from.as_str(), l.to.as_str()))
                .chain(
                    case.transformers
                        .iter()
                        .map(|t| (t.name.as_str(), t.from.as_str(), t.to.as_str())),
                )
                .collect();
            let chosen: Vec<(&str, &str, &str)> = match &opts.branches {
                None => all,
                Some(names) => {
                    let mut v = Vec::new();
                    for n in names {
                        let refs = case.branch_refs(n);
                        if refs.is_empty() {
                            return Err(Error::bad_input(format!(
                                "{} {n}: no such line or transformer (nearest: {})",
                                name(Field::Branches),
                                case.nearest_branch_names(n, 3).join(", ")
                            )));
                        }
                        for r in refs {
                            let b = match r {
                                BranchRef::Line { index, .. } => &case.lines[index].name,
                                BranchRef::Transformer { index } => &case.transformers[index].name,
                            };
                            if let Some(e) = all.iter().find(|e| e.0 == b)
                                && !v.contains(e)
                            {
                                v.push(*e);
                            }
                        }
                    }
                    v
                }
            };
            for (b, from, to) in chosen {
                for end in [from, to] {
                    out.push(Contingency {
                        branch: Some(b.to_string()),
                        end_bus: end.to_string(),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// The spec of contingency `c` under `law`: its end-bus fault cleared at `t0 + tol` (the
/// CCT search moves the clearing time).
pub fn spec_of(case: &Case, op: &str, opts: &ScreenOptions, c: &Contingency, law: Law) -> SimSpec {
    spec_at(case, op, opts, c, law, opts.t0 + opts.tol)
}

/// The spec of contingency `c` under `law`, cleared at `t1_s`.
pub(crate) fn spec_at(
    case: &Case,
    op: &str,
    opts: &ScreenOptions,
    c: &Contingency,
    law: Law,
    t1_s: f64,
) -> SimSpec {
    let fault = BusFault {
        bus: c.end_bus.clone(),
        r_f: opts.r_f,
        x_f: opts.x_f,
        open: c.branch.iter().cloned().collect(),
        t0_s: opts.t0,
        t1_s,
        t2_s: None,
    };
    let mut spec = SimSpec::new(case, op, fault, law, opts.plant);
    if let Some(t) = opts.t_end {
        spec.t_end = t;
    }
    spec.rtol = opts.rtol;
    spec.atol = opts.atol;
    spec.method = opts.method;
    spec
}

/// The front door of a screen: its options, then every law's spec on the first
/// contingency (the others differ only in the bus and the branch, which the screen
/// takes from the case itself); the contingencies.
pub fn check(
    case: &Case,
    op: &str,
    laws: &[Law],
    opts: &ScreenOptions,
    name: Names,
) -> Result<Vec<Contingency>> {
    study::check_op(case, op, name)?;
    study::check_cct_search(&Default::default(), opts.tol, opts.max, name)?;
    if let Some(t) = opts.t_end
        && !(t > opts.t0 + opts.max)
    {
        return Err(Error::bad_input(format!(
            "{} {t}: must be after {} + {} = {} s",
            name(Field::Fault(crate::fault_rules::FaultDatum::Horizon)),
            name(Field::Fault(crate::fault_rules::FaultDatum::T0)),
            name(Field::Max),
            opts.t0 + opts.max
        )));
    }
    let cont = contingencies(case, opts, name)?;
    if let Some(c) = cont.first() {
        for &law in laws {
            study::validate(case, &spec_of(case, op, opts, c, law), name)?;
        }
    }
    Ok(cont)
}

/// The pre-fault part of every law's runs, shared by all contingencies (the transient
/// case and its pre-fault equilibrium depend on the operating point and the law, not
/// on the fault). A law whose pre-fault part fails gets none: each contingency then
/// prepares on its own and reports the failure as its row.
pub(crate) fn pre_fault_of(
    case: &Case,
    op: &str,
    opts: &ScreenOptions,
    contingencies: &[Contingency],
    laws: &[Law],
) -> Vec<(Law, PreFault)> {
    let Some(c) = contingencies.first() else {
        return Vec::new();
    };
    laws.iter()
        .filter_map(|&law| {
            crate::scenario::prepare_pre_fault(case, &spec_of(case, op, opts, c, law))
                .ok()
                .map(|p| (law, p))
        })
        .collect()
}

/// The kind of a contingency's failure, by its error: the integrator's (`diverged`), or
/// the post-fault network or equilibrium (`no solution`).
pub(crate) fn failure_kind(e: &Error) -> &'static str {
    match e {
        Error::Integrator { .. } | Error::LimiterChattering { .. } => "diverged",
        Error::Within { source, .. } => failure_kind(source),
        Error::Shared(inner) => failure_kind(inner),
        _ => "no solution",
    }
}

/// The CCT search of one contingency under one law. A numerical failure (the
/// integrator, a post-fault network or equilibrium without a solution) and islanding are
/// the contingency's result; bad input is an error.
pub fn screen_one(
    case: &Case,
    op: &str,
    opts: &ScreenOptions,
    c: &Contingency,
    law: Law,
    shared: Option<&PreFault>,
) -> Result<ScreenRow> {
    let spec = spec_of(case, op, opts, c, law);
    let row = |lower_s, upper_s, islands: bool| ScreenRow {
        contingency: c.clone(),
        law,
        lower_s,
        upper_s,
        islands,
        failure: islands.then_some("islanded"),
        error: None,
        non_monotone: None,
    };
    let within = format!(
        "fault at bus {}{}, law {}",
        c.end_bus,
        c.branch
            .as_ref()
            .map(|b| format!(" cleared by opening {b}"))
            .unwrap_or_default(),
        law.name()
    );
    match critical_clearing_time_scanned(case, shared, &spec, opts.tol, opts.max, opts.scan) {
        Ok(b) => Ok(ScreenRow {
            non_monotone: b.non_monotone,
            ..row(b.lower_s, b.upper_s, false)
        }),
        Err(Error::Islanded { .. }) => Ok(row(None, None, true)),
        Err(e) if e.kind() == ErrorKind::Numerical => Ok(ScreenRow {
            failure: Some(failure_kind(&e)),
            error: Some(format!("{within}: {e}")),
            ..row(None, None, false)
        }),
        Err(e) => Err(e.within(within)),
    }
}

/// Law none first (a screen's ranking and comparison need it), then `laws` in order,
/// each once.
pub(crate) fn none_first(laws: &[Law]) -> Vec<Law> {
    let mut all = vec![Law::None];
    for l in laws {
        if !all.contains(l) {
            all.push(*l);
        }
    }
    all
}

/// Screen `contingencies` (from [`check`]) under `laws` (law none first: the ranking
/// uses it) by `workers` (each search recorded in its journal; those it records already
/// not run again);
/// the rows ranked by the uncontrolled CCT (shortest first, then stable to the limit,
/// then islanding and failed), each contingency's laws in the order of `laws`.
pub fn screen(
    case: &Case,
    op: &str,
    laws: &[Law],
    opts: &ScreenOptions,
    contingencies: &[Contingency],
    workers: Workers<'_>,
) -> Result<Vec<ScreenRow>> {
    let laws_run = none_first(laws);
    let shared = pre_fault_of(case, op, opts, contingencies, &laws_run);
    let jobs: Vec<(usize, Law)> = (0..contingencies.len())
        .flat_map(|k| laws_run.iter().map(move |&l| (k, l)))
        .collect();
    let pool = workers.pool()?;
    let rows: Vec<Result<ScreenRow>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(k, law)| {
                let c = &contingencies[k];
                if let Some(r) = workers.row(c, law) {
                    (workers.done)();
                    return Ok(r.clone());
                }
                let pre = shared.iter().find(|(l, _)| *l == law).map(|(_, p)| p);
                let r = screen_one(case, op, opts, c, law, pre)?;
                if let Some(j) = workers.journal {
                    j.row(&r)?;
                }
                (workers.done)();
                Ok(r)
            })
            .collect()
    });
    let rows: Vec<ScreenRow> = rows.into_iter().collect::<Result<_>>()?;
    // Jobs are contingency-major: the rows of contingency k are k * m .. (k + 1) * m.
    let m = laws_run.len();
    let key = |k: usize| {
        let r = &rows[k * m];
        match (r.islands || r.error.is_some(), r.upper_s, r.lower_s) {
            (true, _, _) => f64::INFINITY,
            (false, None, _) => f64::MAX,
            (false, Some(_), l) => l.unwrap_or(0.0),
        }
    };
    let mut order: Vec<usize> = (0..contingencies.len()).collect();
    order.sort_by(|&x, &y| key(x).total_cmp(&key(y)));
    Ok(order
        .iter()
        .flat_map(|&k| rows[k * m..(k + 1) * m].iter().cloned())
        .collect())
}
