//! The integration methods on the study system: Rodas5P against Radau IIA (the
//! reference) — trajectories to the tolerance, the same stability verdicts, and the
//! instant of a limiter switch located by each.

use dfl_numerics::radau5::{ConsistencyOptions, Control, Options, OutputGrid};
use dfl_runtime::case::Case;
use dfl_runtime::integrator::{Integrator, Method};
use dfl_runtime::plant::{Law, ModelKind};
use dfl_runtime::scenario::{
    H_MAX, SimResult, SimSpec, build_plant, initial_vector, prepare, simulate_prepared,
};

/// The study fault (op II, lambda 0.005, t0 0.1 s, sequence II) cleared at `t1`.
fn spec(case: &Case, t1: f64, law: Law, plant: ModelKind, method: Method) -> SimSpec {
    let mut f = case.fault("near-h1-0.66").unwrap().clone();
    f.t1_s = t1;
    let mut s = SimSpec::new(case, "II", f, law, plant);
    s.method = method;
    s
}

/// Largest |difference| of the angle columns (deg) of two runs on the same grid.
fn max_angle_deviation(a: &SimResult, b: &SimResult) -> f64 {
    assert_eq!(a.rows.len(), b.rows.len());
    let n = a.delta0_deg.len();
    let mut worst: f64 = 0.0;
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        assert_eq!(ra[0], rb[0]);
        for i in 1..=n {
            worst = worst.max((ra[i] - rb[i]).abs());
        }
    }
    worst
}

#[test]
fn rodas5p_trajectories_agree_with_radau5_to_the_tolerance() {
    let case = Case::default_study();
    for (law, plant) in [
        (Law::None, ModelKind::OneAxis),
        (Law::Proposed, ModelKind::OneAxis),
        (Law::Existing, ModelKind::TwoAxis),
    ] {
        let base = spec(&case, 0.64, law, plant, Method::Radau5);
        let prep = prepare(&case, &base).unwrap();
        let mut tight = base.clone();
        tight.rtol = 1e-10;
        tight.atol = 1e-12;
        let reference = simulate_prepared(&prep, &tight).unwrap();
        assert_eq!(reference.method, Method::Radau5);
        let radau = simulate_prepared(&prep, &base).unwrap();
        let rodas_spec = SimSpec {
            method: Method::Rodas5P,
            ..base.clone()
        };
        let rodas = simulate_prepared(&prep, &rodas_spec).unwrap();
        assert_eq!(rodas.method, Method::Rodas5P);
        let (d_radau, d_rodas) = (
            max_angle_deviation(&radau, &reference),
            max_angle_deviation(&rodas, &reference),
        );
        eprintln!(
            "{} / {}: default tolerance, max angle deviation from the tight Radau5 run: radau5 {d_radau:.2e} deg ({} steps), rodas5p {d_rodas:.2e} deg ({} steps, {} Jacobians); limiter switches {} / {}",
            law.name(),
            plant.name(),
            radau.stats.accepted,
            rodas.stats.accepted,
            rodas.stats.jacobian_evals,
            radau.limiter_switches,
            rodas.limiter_switches
        );
        // The accuracy bar, at the default tolerance.
        assert!(d_rodas <= 0.01, "rodas5p deviates {d_rodas} deg");
        assert_eq!(rodas.stable, reference.stable);
        assert!((rodas.max_separation_deg - reference.max_separation_deg).abs() < 0.01);
        // Tight Rodas5P against tight Radau5: the two methods solve the same equations.
        let rodas_tight = simulate_prepared(
            &prep,
            &SimSpec {
                method: Method::Rodas5P,
                ..tight.clone()
            },
        )
        .unwrap();
        let d_tight = max_angle_deviation(&rodas_tight, &reference);
        eprintln!(
            "  tight: rodas5p vs radau5 {d_tight:.2e} deg, limiter switches {} / {}",
            rodas_tight.limiter_switches, reference.limiter_switches
        );
        assert!(d_tight < 1e-5, "tight runs differ by {d_tight} deg");
        // The switch counts need not agree exactly: an excursion of E_f off a limit
        // that lasts less than a step is a general event (the law's value on a limit),
        // caught at the sub-step test points, whose places depend on the step sequence.
        if law != Law::None {
            assert!(rodas.limiter_switches > 0 && rodas_tight.limiter_switches > 0);
        }
    }
}

/// The first limiter event of the proposed law in the fault-on stage, located by each
/// method at tight tolerance: the same instant.
#[test]
fn first_limiter_switch_instant_agrees() {
    let case = Case::default_study();
    let base = spec(
        &case,
        0.64,
        Law::Proposed,
        ModelKind::OneAxis,
        Method::Radau5,
    );
    let prep = prepare(&case, &base).unwrap();
    let first_event = |method: Method, rtol: f64| -> (f64, usize) {
        let mut plant = build_plant(&prep, &base).unwrap();
        let mut y = initial_vector(&prep, &plant);
        // Stage 1: the fault-on network from t0, aimed at the post-fault equilibrium.
        let (t0, g, b) = &prep.stages[1];
        plant.set_network(g, b);
        let targets: Vec<f64> = prep.post.machines.iter().map(|m| m.delta).collect();
        plant.set_targets(&targets);
        let opts = Options {
            rtol,
            atol: (rtol * 1e-2).into(),
            h_max: H_MAX,
            auto_h0: true,
            event_substeps: dfl_runtime::scenario::EVENT_SUBSTEPS,
            ..Options::default()
        };
        let mut solver = Integrator::new(method, plant.n(), plant.n_diff(), opts).unwrap();
        for _ in 0..8 {
            solver
                .solve_algebraic(&mut plant, *t0, &mut y, &ConsistencyOptions::default())
                .unwrap();
            if !plant.settle_limiters(&y) {
                break;
            }
        }
        let out = solver
            .integrate(
                &mut plant,
                *t0,
                &mut y,
                prep.stages[2].0,
                &mut OutputGrid::empty(),
                |_, _| Control::Continue,
            )
            .unwrap();
        let ev = out.event.expect("a limiter event in the fault-on stage");
        (ev.t, ev.index)
    };
    let (t5, i5) = first_event(Method::Radau5, 1e-10);
    let (tp, ip) = first_event(Method::Rodas5P, 1e-10);
    eprintln!("first limiter switch: radau5 t = {t5} (event {i5}), rodas5p t = {tp} (event {ip})");
    assert_eq!(i5, ip);
    assert!(t5 > 0.1 && t5 < 0.64);
    assert!((t5 - tp).abs() < 1e-7, "{t5} vs {tp}");
    // At the default tolerance both stay within 1e-4 s of the tight instant.
    for m in Method::ALL {
        let (t, i) = first_event(m, 1e-6);
        assert_eq!(i, i5);
        assert!(
            (t - t5).abs() < 1e-4,
            "{} at rtol 1e-6: {t} vs {t5}",
            m.name()
        );
    }
}
