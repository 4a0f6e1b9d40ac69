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
    /// Clearing times checked below the bisection's bracket ([`critical_clearing_time_scanned`]).
    pub scan: usize,
    /// Stability found not monotone in the clearing time: an unstable clearing time
    /// below a stable one. The bracket is then that of the earliest boundary found.
    pub non_monotone: Option<NonMonotone>,
    /// The summed profile of the simulations when the spec asked for one
    /// ([`SimSpec::profile`]).
    #[serde(skip)]
    pub profile: Option<Profile>,
}

/// An unstable clearing time below a stable one: stability is not monotone in t1 (the
/// swings of a longer fault can land in a better phase), and the CCT is the earliest
/// boundary.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NonMonotone {
    /// The unstable clearing time the scan found (s).
    pub unstable_s: f64,
    /// The stable clearing time above it, where the bisection first ended (s).
    pub stable_s: f64,
}

impl std::fmt::Display for NonMonotone {
    /// "stability is not monotone in the clearing time: unstable at t1 = ... s below the
    /// stable t1 = ... s the bisection ended on", the times to the formatter's precision
    /// (4 digits by default).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = f.precision().unwrap_or(4);
        write!(
            f,
            "stability is not monotone in the clearing time: unstable at t1 = {:.p$} s below the stable t1 = {:.p$} s the bisection ended on",
            self.unstable_s, self.stable_s
        )
    }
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
    critical_clearing_time_scanned(case, shared, spec, tol, max, 0)
}

/// [`critical_clearing_time_on`], then `scan` clearing times evenly spaced below the
/// bracket's stable end checked too: a bisection assumes stability monotone in t1 and
/// finds one boundary; the first unstable scan point means an earlier one, which is then
/// bisected between it and the stable point below it ([`CctBracket::non_monotone`]).
/// Stable scan points are whole-horizon runs: the check costs up to `scan` of them.
pub fn critical_clearing_time_scanned(
    case: &Case,
    shared: Option<&PreFault>,
    spec: &SimSpec,
    tol: f64,
    max: f64,
    scan: usize,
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
    let (lower_s, upper_s, non_monotone) = search(first, hi_limit, tol, scan, &mut |t1| {
        stable_at(t1, &mut prep)
    })?;
    Ok(CctBracket {
        lower_s,
        upper_s,
        simulations: runs,
        scan,
        non_monotone,
        profile,
    })
}

/// The bracket `(last stable, first unstable)` of the stability boundary in
/// `[first, hi_limit]` to `tol`, from the verdicts `stable_at(t1)` (`None` ends: unstable
/// at `first`, stable to `hi_limit`), and what a scan of `scan` points below it found.
///
/// Bisects on `[first, hi_limit]` as if `first` were stable and `hi_limit` unstable, and
/// asks for an end of the bracket only if the search never moved off it: the midpoints,
/// and so the bracket, are those of testing both ends first, and a search that leaves
/// both ends (the usual case) saves the two runs, one of them (`first`: a fault cleared
/// at once) a stable run over the whole horizon. Then the scan, ascending from `first`:
/// the first unstable point bounds an earlier boundary, bisected between it and the
/// stable point below it.
fn search(
    first: f64,
    hi_limit: f64,
    tol: f64,
    scan: usize,
    stable_at: &mut dyn FnMut(f64) -> Result<bool>,
) -> Result<(Option<f64>, Option<f64>, Option<NonMonotone>)> {
    let bisect = |mut lo: f64, mut hi: f64, stable_at: &mut dyn FnMut(f64) -> Result<bool>| {
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            if stable_at(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok::<_, crate::error::Error>((lo, hi))
    };
    let (lo, hi) = bisect(first, hi_limit, stable_at)?;
    let mut first_stable = false;
    if lo == first {
        if !stable_at(first)? {
            return Ok((None, Some(first), None));
        }
        first_stable = true;
    }
    let (mut lower, mut upper) = (lo, Some(hi));
    if hi == hi_limit && stable_at(hi_limit)? {
        (lower, upper) = (hi_limit, None);
    }
    let mut below = first;
    for j in 1..=scan {
        let p = first + (lower - first) * j as f64 / (scan + 1) as f64;
        if p - below <= tol || lower - p <= tol {
            continue;
        }
        if stable_at(p)? {
            below = p;
            continue;
        }
        let found = NonMonotone {
            unstable_s: p,
            stable_s: lower,
        };
        if below == first && !first_stable && !stable_at(first)? {
            return Ok((None, Some(first), Some(found)));
        }
        let (lo, hi) = bisect(below, p, stable_at)?;
        return Ok((Some(lo), Some(hi), Some(found)));
    }
    Ok((Some(lower), upper, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The search on a verdict function, counting its calls.
    fn run(
        stable: impl Fn(f64) -> bool,
        scan: usize,
    ) -> (Option<f64>, Option<f64>, Option<NonMonotone>, usize) {
        let mut calls = 0;
        let (lo, hi, nm) = search(0.1001, 1.1, 1e-3, scan, &mut |t| {
            calls += 1;
            Ok(stable(t))
        })
        .unwrap();
        (lo, hi, nm, calls)
    }

    #[test]
    fn a_monotone_boundary_is_bracketed_and_the_scan_finds_nothing() {
        for scan in [0, 4] {
            let (lo, hi, nm, calls) = run(|t| t <= 0.2537, scan);
            let (lo, hi) = (lo.unwrap(), hi.unwrap());
            assert!(lo <= 0.2537 && hi > 0.2537 && hi - lo <= 1e-3, "{lo} {hi}");
            assert!(nm.is_none());
            // Bisection of a 1 s interval to 1 ms: 10 verdicts, and the scan's.
            assert_eq!(calls, 10 + scan, "scan {scan}");
        }
    }

    #[test]
    fn a_stable_window_above_an_unstable_one_is_found_and_the_earliest_boundary_bracketed() {
        // Stable to 0.25 s, unstable to 0.285 s, stable again to 0.31 s, then unstable:
        // the bisection of [0.1001, 1.1] (midpoints 0.600, 0.350, 0.225, 0.288, ...)
        // lands in the upper window.
        let stable = |t: f64| t <= 0.25 || (0.285..=0.31).contains(&t);
        let (lo, hi, nm, _) = run(stable, 0);
        let lo = lo.unwrap();
        assert!((0.285..=0.31).contains(&lo), "bisection alone: {lo}");
        assert!(hi.unwrap() > 0.31);
        let (lo, hi, nm4, _) = run(stable, 4);
        assert!(nm.is_none());
        let nm4 = nm4.expect("the scan finds the unstable window");
        assert!((0.25..0.285).contains(&nm4.unstable_s), "{nm4:?}");
        assert!((0.285..=0.31).contains(&nm4.stable_s), "{nm4:?}");
        let (lo, hi) = (lo.unwrap(), hi.unwrap());
        assert!(lo <= 0.25 && hi > 0.25 && hi - lo <= 1e-3, "{lo} {hi}");
    }

    #[test]
    fn the_ends_are_reported_as_the_bisection_finds_them() {
        let (lo, hi, nm, _) = run(|_| false, 4);
        assert_eq!((lo, hi), (None, Some(0.1001)));
        assert!(nm.is_none());
        let (lo, hi, nm, _) = run(|_| true, 4);
        assert_eq!((lo, hi), (Some(1.1), None));
        assert!(nm.is_none());
        // Stable to the limit except a window low down: the scan finds it.
        let (lo, hi, nm, _) = run(|t| !(0.3..0.4).contains(&t), 4);
        assert!(nm.is_some());
        assert!(lo.unwrap() < 0.3 && hi.unwrap() >= 0.3, "{lo:?} {hi:?}");
    }
}
