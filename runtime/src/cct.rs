//! Critical clearing time: bisection on `t1` between a stable and an unstable clearing.

use crate::case::Case;
use crate::error::Result;
use crate::profile::Profile;
use crate::scenario::{PreFault, Prepared, SimSpec, prepare, prepare_on, simulate_prepared};

/// Bracket of the critical clearing time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CctBracket {
    /// Last stable clearing time found (s); `None` when unstable at once.
    pub lower_s: Option<f64>,
    /// First unstable clearing time found (s); `None` when stable up to `max`.
    pub upper_s: Option<f64>,
    /// Simulations run.
    pub simulations: usize,
    /// The summed profile of the simulations when the spec asked for one
    /// ([`SimSpec::profile`]).
    #[serde(skip)]
    pub profile: Option<Profile>,
}

/// Search the CCT of `spec` (its disturbance's clearing time is varied) in `(t0, t0 + max]` to `tol`.
pub fn critical_clearing_time(
    case: &Case,
    spec: &SimSpec,
    tol: f64,
    max: f64,
) -> Result<CctBracket> {
    critical_clearing_time_on(case, None, spec, tol, max)
}

/// [`critical_clearing_time`], the fault prepared on `shared` (the pre-fault part of
/// its operating point, law, plant and network form: [`crate::scenario::prepare_pre_fault`])
/// when given.
pub fn critical_clearing_time_on(
    case: &Case,
    shared: Option<&PreFault>,
    spec: &SimSpec,
    tol: f64,
    max: f64,
) -> Result<CctBracket> {
    let mut spec = spec.clone();
    spec.stop_when_unstable = true;
    spec.record_rows = false;
    // An event list has no clearing time to search (the front door says so by name).
    let times = spec.disturbance.times().ok_or_else(|| {
        crate::error::Error::bad_input(format!(
            "{}: a CCT search varies the clearing time, and a list of timed events has none",
            spec.disturbance.describe()
        ))
    })?;
    let t0 = times.t0_s;
    // t2 (sequence I) must stay after t1: the search is limited below it.
    let hi_limit = match times.t2_s {
        Some(t2) => (t0 + max).min(t2 - 1e-9),
        None => t0 + max,
    };
    let mut runs = 0usize;
    let mut profile: Option<Profile> = None;
    let mut stable_at = |t1: f64, prep: &mut Option<Prepared>| -> Result<bool> {
        let mut s = spec.clone();
        s.disturbance.set_clearing_time(t1)?;
        runs += 1;
        // The equilibria and stage networks do not depend on t1: prepare once.
        if prep.is_none() {
            *prep = Some(match shared {
                Some(p) => prepare_on(p, &s)?,
                None => prepare(case, &s)?,
            });
        }
        let p = prep.as_ref().expect("prepared above");
        let r = simulate_prepared(p, &s)?;
        if let Some(pr) = &r.profile {
            profile.get_or_insert_with(Profile::default).add(pr);
        }
        Ok(r.stable)
    };
    let mut prep = None;
    let first = (t0 + tol).min(hi_limit);
    // Bisect on [first, hi_limit] as if `first` were stable and `hi_limit` unstable, and
    // simulate an end of the bracket only if the search never moved off it: the
    // midpoints, and so the bracket, are those of testing both ends first, and a
    // search that leaves both ends (the usual case) saves the two runs, one of them
    // (`first`: a fault cleared at once) a stable run over the whole horizon.
    let (mut lo, mut hi) = (first, hi_limit);
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if stable_at(mid, &mut prep)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    if lo == first && !stable_at(first, &mut prep)? {
        return Ok(CctBracket {
            lower_s: None,
            upper_s: Some(first),
            simulations: runs,
            profile,
        });
    }
    if hi == hi_limit && stable_at(hi_limit, &mut prep)? {
        return Ok(CctBracket {
            lower_s: Some(hi_limit),
            upper_s: None,
            simulations: runs,
            profile,
        });
    }
    Ok(CctBracket {
        lower_s: Some(lo),
        upper_s: Some(hi),
        simulations: runs,
        profile,
    })
}
