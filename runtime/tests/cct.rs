//! The CCT search against a plain reference bisection (both ends of the bracket
//! simulated first, then the midpoints, every run from scratch with `simulate`): the same
//! bracket to the bit, with the proposed law and without control, in fewer simulations.

use dfl_runtime::case::Case;
use dfl_runtime::cct::critical_clearing_time;
use dfl_runtime::models::Law;
use dfl_runtime::scenario::{SimSpec, simulate};
use dfl_runtime::study::study_spec;

/// Bisection on `(t0 + tol, t0 + max]`, the ends tested first.
fn reference(case: &Case, spec: &SimSpec, tol: f64, max: f64) -> (Option<f64>, Option<f64>, usize) {
    let mut runs = 0;
    let mut stable = |t1: f64| {
        let mut s = spec.clone();
        s.disturbance.set_clearing_time(t1).unwrap();
        s.stop_when_unstable = true;
        s.record_rows = false;
        runs += 1;
        simulate(case, &s).unwrap().stable
    };
    let t0 = spec.disturbance.times().unwrap().t0_s;
    let (first, last) = (t0 + tol, t0 + max);
    if !stable(first) {
        return (None, Some(first), runs);
    }
    if stable(last) {
        return (Some(last), None, runs);
    }
    let (mut lo, mut hi) = (first, last);
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (Some(lo), Some(hi), runs)
}

fn check(law: Law, tol: f64, max: f64) {
    let case = Case::default_study();
    let spec = study_spec(&case, law, None, 1e-6, 1e-7).unwrap();
    let (lo, hi, ref_runs) = reference(&case, &spec, tol, max);
    let b = critical_clearing_time(&case, &spec, tol, max).unwrap();
    assert_eq!(
        (b.lower_s, b.upper_s),
        (lo, hi),
        "law {}: the search and the reference bisection",
        law.name()
    );
    let (lo, hi) = (lo.unwrap(), hi.unwrap());
    assert!(hi - lo <= tol && lo < hi);
    assert!(
        b.simulations < ref_runs,
        "law {}: {} simulations, the reference {ref_runs}",
        law.name(),
        b.simulations
    );
    eprintln!(
        "law {}: CCT in [{lo}, {hi}] s, {} simulations (reference {ref_runs})",
        law.name(),
        b.simulations
    );
}

#[test]
fn cct_with_the_proposed_law_matches_the_reference_bisection() {
    check(Law::Proposed, 1e-4, 3.0);
}

#[test]
fn cct_without_control_matches_the_reference_bisection() {
    check(Law::None, 1e-4, 3.0);
}

/// The ends of the bracket are still found: unstable at once (a fault that cannot be
/// cleared in time: the shortest clearing is longer than the horizon allows, here by
/// a bracket that starts past the CCT) and stable up to the limit.
#[test]
fn cct_search_reports_open_brackets() {
    let case = Case::default_study();
    let spec = study_spec(&case, Law::None, None, 1e-6, 1e-7).unwrap();
    // Stable up to the limit: max well below the CCT (about 0.55 s after t0).
    let b = critical_clearing_time(&case, &spec, 0.05, 0.2).unwrap();
    let r = reference(&case, &spec, 0.05, 0.2);
    assert_eq!((b.lower_s, b.upper_s), (r.0, r.1));
    assert!(b.upper_s.is_none() && b.lower_s.is_some());
    // Unstable at once: the first clearing time (t0 + tol) is already past the CCT.
    let b = critical_clearing_time(&case, &spec, 1.0, 2.0).unwrap();
    let r = reference(&case, &spec, 1.0, 2.0);
    assert_eq!((b.lower_s, b.upper_s), (r.0, r.1));
    assert!(b.lower_s.is_none() && b.upper_s.is_some());
}
