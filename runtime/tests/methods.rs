//! The integration methods on the study system: Rodas5P and BDF against Radau IIA (the
//! reference) — trajectories to the tolerance, the same stability verdicts, and the
//! instant of a limiter switch located by each; every method on the unreduced network
//! form (sparse LU) against the same method on the reduced one.

use dfl_numerics::radau5::{ConsistencyOptions, Control, Options, OutputGrid};
use dfl_runtime::case::Case;
use dfl_runtime::disturbance::BusFault;
use dfl_runtime::integrator::{Integrator, Method};
use dfl_runtime::network_dae::NetworkForm;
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

/// A bolted fault at `bus` from 0.1 s, cleared at `t1` by opening `open`.
fn bolted_bus_fault(bus: &str, open: &str, t1: f64) -> BusFault {
    BusFault {
        bus: bus.into(),
        r_f: 0.0,
        x_f: 0.0,
        open: vec![open.into()],
        t0_s: 0.1,
        t1_s: t1,
        t2_s: None,
    }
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
fn every_method_agrees_with_radau5_to_the_tolerance() {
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
        for method in Method::ALL {
            let run_spec = SimSpec {
                method,
                ..base.clone()
            };
            let run = simulate_prepared(&prep, &run_spec).unwrap();
            assert_eq!(run.method, method);
            let d = max_angle_deviation(&run, &reference);
            eprintln!(
                "{} / {}: default tolerance, max angle deviation from the tight Radau5 run: {} {d:.2e} deg ({} steps, {} residuals, {} Jacobians); limiter switches {} / {}",
                law.name(),
                plant.name(),
                method.name(),
                run.stats.accepted,
                run.stats.rhs_evals,
                run.stats.jacobian_evals,
                run.limiter_switches,
                reference.limiter_switches
            );
            // The accuracy bar (0.01 deg), at the default tolerance.
            assert!(d <= 0.01, "{} deviates {d} deg", method.name());
            assert_eq!(run.stable, reference.stable);
            assert!((run.max_separation_deg - reference.max_separation_deg).abs() < 0.01);
            // Tight runs against tight Radau5: the methods solve the same equations.
            let run_tight = simulate_prepared(
                &prep,
                &SimSpec {
                    method,
                    ..tight.clone()
                },
            )
            .unwrap();
            let d_tight = max_angle_deviation(&run_tight, &reference);
            eprintln!(
                "  tight: {} vs radau5 {d_tight:.2e} deg, limiter switches {} / {}",
                method.name(),
                run_tight.limiter_switches,
                reference.limiter_switches
            );
            assert!(d_tight < 1e-5, "tight runs differ by {d_tight} deg");
            // The switch counts need not agree exactly: an excursion of E_f off a limit
            // that lasts less than a step is a general event (the law's value on a
            // limit), caught at the sub-step test points, whose places depend on the
            // step sequence.
            if law != Law::None {
                assert!(run.limiter_switches > 0 && run_tight.limiter_switches > 0);
            }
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
    assert!(t5 > 0.1 && t5 < 0.64);
    for m in [Method::Rodas5P, Method::Bdf] {
        let (tp, ip) = first_event(m, 1e-10);
        eprintln!(
            "first limiter switch: radau5 t = {t5} (event {i5}), {} t = {tp} (event {ip})",
            m.name()
        );
        assert_eq!(i5, ip);
        assert!((t5 - tp).abs() < 1e-7, "{}: {t5} vs {tp}", m.name());
    }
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

/// Every method on WSCC 9 (a bolted fault at bus 7 cleared by opening line 7-5) in the
/// unreduced form, whose Jacobian is sparse (the integrators factor it with the sparse
/// LU), and in the reduced form (dense): the same trajectory at a tight tolerance.
#[test]
fn every_method_agrees_across_network_forms() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/wscc9/wscc9.toml");
    let case = Case::load(path).unwrap();
    let op = case.operating_points[0].name.clone();
    let fault = bolted_bus_fault("7", "7-5", 0.25);
    let mut base = SimSpec::new(&case, &op, fault, Law::None, None);
    base.t_end = 2.0;
    base.rtol = 1e-10;
    base.atol = 1e-10;
    for method in Method::ALL {
        let run = |network: NetworkForm| {
            let sp = SimSpec {
                method,
                network,
                ..base.clone()
            };
            let prep = prepare(&case, &sp).unwrap();
            assert_eq!(prep.unreduced.is_some(), network == NetworkForm::Unreduced);
            simulate_prepared(&prep, &sp).unwrap()
        };
        let (reduced, unreduced) = (run(NetworkForm::Reduced), run(NetworkForm::Unreduced));
        let d = max_angle_deviation(&unreduced, &reduced);
        eprintln!(
            "{}: unreduced vs reduced {d:.2e} deg ({} / {} steps)",
            method.name(),
            unreduced.stats.accepted,
            reduced.stats.accepted
        );
        assert!(
            d < 1e-5,
            "{}: the network forms differ by {d} deg",
            method.name()
        );
    }
}

/// The default method ([`Method::Auto`]): the BDF on a sparse system without events (the
/// unreduced form of IEEE 39 with classical machines and no control components), Radau IIA
/// on a dense one (its reduced form) and on a sparse one with events (IEEE 39 with its
/// full dynamic data: exciters with limits, governors, stabilizers), each at the default
/// tolerances within the study's accuracy bound (0.01 deg at every output point) of the
/// tight Radau IIA run. A bolted fault at bus 16 cleared by opening 16-17.
#[test]
fn the_default_method_follows_the_system_within_the_accuracy_bound() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee39");
    let fault = bolted_bus_fault("16", "16-17", 0.2);
    for (file, network, expected) in [
        ("ieee39.toml", NetworkForm::Unreduced, Method::Bdf),
        ("ieee39.toml", NetworkForm::Reduced, Method::Radau5),
        ("ieee39_full.toml", NetworkForm::Unreduced, Method::Radau5),
    ] {
        let case = Case::load(dir.join(file)).unwrap();
        let op = case.operating_points[0].name.clone();
        let mut sp = SimSpec::new(&case, &op, fault.clone(), Law::None, None);
        assert_eq!(sp.method, Method::Auto, "the default");
        sp.t_end = 3.0;
        sp.network = network;
        let prep = prepare(&case, &sp).unwrap();
        let run = simulate_prepared(&prep, &sp).unwrap();
        assert_eq!(run.method, expected, "{file}, {}", network.name());
        let tight = SimSpec {
            method: Method::Radau5,
            rtol: 1e-10,
            atol: 1e-12,
            ..sp.clone()
        };
        let reference = simulate_prepared(&prep, &tight).unwrap();
        let d = max_angle_deviation(&run, &reference);
        eprintln!(
            "{file}, {}: {} at the default tolerances vs tight Radau IIA: {d:.2e} deg ({} steps)",
            network.name(),
            run.method.name(),
            run.stats.accepted
        );
        assert!(d < 0.01, "{file}, {}: {d} deg", network.name());
    }
}
