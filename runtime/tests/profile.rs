//! The in-process run profile (`SimSpec::profile`, `dfl bench --profile`): its phases are
//! disjoint parts of the run, so they add up to at most the wall time and cover most of
//! it; profiling does not change the run.

use dfl_runtime::case::Case;
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::profile::PHASES;
use dfl_runtime::scenario::{prepare, simulate_prepared};
use dfl_runtime::study::study_spec;

fn check(law: Law, method: Method) {
    let case = Case::default_study();
    let mut spec = study_spec(&case, law, None, 1e-6, 1e-7).unwrap();
    spec.method = method;
    // 2 s: the fault, its clearing and (with a law) limiter switches, short in debug.
    spec.t_end = 2.0;
    let prep = prepare(&case, &spec).unwrap();
    let plain = simulate_prepared(&prep, &spec).unwrap();
    assert!(plain.profile.is_none(), "no profile unless asked for");
    let mut ps = spec.clone();
    ps.profile = true;
    let r = simulate_prepared(&prep, &ps).unwrap();
    let p = r.profile.clone().expect("a profile was asked for");
    let what = format!("law {}, {}", law.name(), method.name());

    // Profiling changes nothing of the run itself.
    assert_eq!(r.stats, plain.stats, "{what}: same step statistics");
    assert_eq!(r.limiter_switches, plain.limiter_switches, "{what}");
    assert_eq!(r.rows, plain.rows, "{what}: same trajectory");

    assert_eq!(p.runs, 1);
    let sum = p.attributed_s();
    assert!(
        sum <= p.wall_s,
        "{what}: phases {sum} s exceed the wall time {} s",
        p.wall_s
    );
    assert!(
        sum > 0.8 * p.wall_s,
        "{what}: phases {sum} s cover less than 80 % of the wall time {} s: {p:?}",
        p.wall_s
    );
    let count = |name: &str| p.phase(name).unwrap().count;
    for name in PHASES {
        assert!(p.phase(name).unwrap().s >= 0.0, "{what}: {name}");
    }
    // The counts are those of the step loop: at most the run's totals (restarts take
    // their residuals and factorizations out of the step-loop phases).
    assert!(count("residuals") > 0 && count("residuals") <= r.stats.rhs_evals as u64);
    assert!(count("factor") > 0 && count("factor") <= r.stats.lu_factorizations as u64);
    assert!(count("solve") >= r.stats.newton_iters as u64 || method == Method::Rodas5P);
    // By stage: three stages, together within the wall time.
    assert_eq!(p.stages_s.len(), 3, "{what}");
    assert!(p.stages_s.iter().sum::<f64>() <= p.wall_s, "{what}");
    // The output rows are built once per stage (pre-fault, fault-on, post-fault).
    assert_eq!(count("output"), 3, "{what}");
    // One restart per stage plus one per limiter event.
    assert!(
        count("restarts") >= 3 + r.limiter_switches as u64,
        "{what}: {p:?}"
    );
    if law == Law::None {
        assert_eq!(count("event_tests"), 0, "{what}: no limiter, no events");
    } else {
        assert!(
            r.limiter_switches > 0,
            "{what}: the law switches its limiter"
        );
        assert_eq!(count("event_tests"), r.stats.accepted as u64, "{what}");
        assert!(p.event_function_calls > 0);
    }
}

#[test]
fn phases_cover_the_run_without_control() {
    check(Law::None, Method::Radau5);
}

#[test]
fn phases_cover_the_run_with_the_proposed_law() {
    check(Law::Proposed, Method::Radau5);
}

#[test]
fn phases_cover_the_run_with_rodas5p() {
    check(Law::Proposed, Method::Rodas5P);
}

#[test]
fn phases_cover_the_run_with_bdf() {
    check(Law::Proposed, Method::Bdf);
}
