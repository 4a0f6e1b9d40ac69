//! Tests of the Rodas5P integrator: the tableau's order on problems with known
//! solutions (an ODE and an index-1 DAE, both non-autonomous so the `d_i` weights of
//! `∂F/∂t` are exercised), its dense output, stiff problems, events and the output
//! grid contract shared with Radau5.

use dfl_numerics::radau5::*;
use dfl_numerics::rodas::Rodas5P;
use std::f64::consts::PI;

mod support;
use support::*;

/// Errors per component after `steps` fixed steps to `t_end`, and the solver.
fn fixed_step_run(s: &mut FnSys, y0: &[f64], t_end: f64, steps: usize) -> (Vec<f64>, Rodas5P) {
    let mut o = opts(1e-10, 1e-10);
    o.fixed_step = Some(t_end / steps as f64);
    let mut r = Rodas5P::new(s.n(), s.n_diff(), o).unwrap();
    let mut y = y0.to_vec();
    let res = r
        .integrate(s, 0.0, &mut y, t_end, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(res.t, t_end);
    assert_eq!(r.stats().accepted, steps);
    (y, r)
}

fn orders(errs: &[f64]) -> Vec<f64> {
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn order_five_fixed_step_nonlinear_ode() {
    let t_end: f64 = 2.0;
    let exact = [t_end.cos(), (-t_end).exp()];
    let mut errs = Vec::new();
    for steps in [8, 16, 32] {
        let (y, r) = fixed_step_run(&mut manufactured(), &[1.0, 1.0], t_end, steps);
        errs.push((y[0] - exact[0]).abs().max((y[1] - exact[1]).abs()));
        // 8 residuals per step (the first at the step start), one Jacobian and LU.
        let st = r.stats();
        assert_eq!(st.rhs_evals, 8 * steps);
        assert_eq!(st.jacobian_evals, steps);
        assert_eq!(st.lu_factorizations, steps);
    }
    let p = orders(&errs);
    eprintln!("manufactured ODE errors {errs:?}, orders {p:?}");
    for o in p {
        assert!((4.6..5.6).contains(&o), "order {o}, errors {errs:?}");
    }
}

#[test]
fn ignoring_the_time_derivative_loses_the_order() {
    // The same problem with `∂F/∂t` withheld: the method is then inconsistent with the
    // non-autonomous problem beyond first order in the d_i terms (a check that the
    // `d` weights are used and matter).
    let t_end: f64 = 2.0;
    let exact = [t_end.cos(), (-t_end).exp()];
    let mut errs = Vec::new();
    for steps in [16, 32] {
        let mut s = manufactured();
        s.dt = None;
        let (y, _) = fixed_step_run(&mut s, &[1.0, 1.0], t_end, steps);
        errs.push((y[0] - exact[0]).abs().max((y[1] - exact[1]).abs()));
    }
    let p = orders(&errs);
    assert!(
        p[0] < 3.5,
        "order {p:?} without the time derivative, errors {errs:?}"
    );
}

#[test]
fn order_five_fixed_step_index1_dae_both_components() {
    let t_end = 2.0;
    let y0 = [0.3, 0.0];
    let (ye, ze) = dae1_exact(t_end, y0[0]);
    let (mut ey, mut ez) = (Vec::new(), Vec::new());
    for steps in [8, 16, 32] {
        let mut s = dae1();
        let mut y = y0;
        let mut r = Rodas5P::new(2, 1, opts(1e-6, 1e-6)).unwrap();
        r.solve_algebraic(&mut s, 0.0, &mut y, &ConsistencyOptions::default())
            .unwrap();
        let (yf, _) = fixed_step_run(&mut s, &y, t_end, steps);
        ey.push((yf[0] - ye).abs());
        ez.push((yf[1] - ze).abs());
    }
    let (py, pz) = (orders(&ey), orders(&ez));
    eprintln!("dae errors y {ey:?} {py:?}, z {ez:?} {pz:?}");
    for o in py.iter().chain(&pz) {
        assert!(
            *o > 4.5,
            "orders y {py:?} z {pz:?}; errors y {ey:?} z {ez:?}"
        );
    }
}

#[test]
fn dense_output_converges_with_order_four() {
    // Largest error of the continuous extension at interior points of every step.
    let t_end: f64 = 2.0;
    let mut errs = Vec::new();
    for steps in [8, 16, 32] {
        let mut s = manufactured();
        let mut o = opts(1e-10, 1e-10);
        o.fixed_step = Some(t_end / steps as f64);
        let mut r = Rodas5P::new(2, 2, o).unwrap();
        let mut y = [1.0, 1.0];
        let pts: Vec<f64> = (0..steps)
            .flat_map(|k| [0.3, 0.55, 0.8].map(|f| (k as f64 + f) * t_end / steps as f64))
            .collect();
        let mut grid = OutputGrid::new(pts).unwrap();
        let mut e = 0.0f64;
        r.integrate(&mut s, 0.0, &mut y, t_end, &mut grid, |t, v| {
            e = e.max((v[0] - t.cos()).abs()).max((v[1] - (-t).exp()).abs());
            Control::Continue
        })
        .unwrap();
        errs.push(e);
    }
    let p = orders(&errs);
    eprintln!("dense output errors {errs:?}, orders {p:?}");
    for o in p {
        assert!(o > 3.6, "dense output order {o}, errors {errs:?}");
    }
}

#[test]
fn accuracy_follows_tolerance_nonlinear() {
    // Logistic y' = y(1 − y), y(0) = 0.1: y = 1 / (1 + 9 e^{−t}).
    let mut s = sys(
        1,
        1,
        Box::new(|_, y, f| f[0] = y[0] * (1.0 - y[0])),
        Box::new(|_, y, j| j[(0, 0)] = 1.0 - 2.0 * y[0]),
        None,
    );
    let t_end: f64 = 10.0;
    let exact = 1.0 / (1.0 + 9.0 * (-t_end).exp());
    let mut prev = f64::INFINITY;
    for tol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let mut r = Rodas5P::new(1, 1, opts(tol, tol)).unwrap();
        let mut y = [0.1];
        r.integrate(&mut s, 0.0, &mut y, t_end, &mut OutputGrid::empty(), no_out)
            .unwrap();
        let err = (y[0] - exact).abs();
        assert!(err < 10.0 * tol, "tol {tol}: error {err}");
        assert!(err < prev, "error must decrease with tolerance");
        prev = err;
    }
}

#[test]
fn stiff_prothero_robinson() {
    // y' = λ (y − sin t) + cos t, λ = −1e6: y = sin t.
    let lam = -1e6;
    let mut s = sys(
        1,
        1,
        Box::new(move |t, y, f| f[0] = lam * (y[0] - t.sin()) + t.cos()),
        Box::new(move |_, _, j| j[(0, 0)] = lam),
        Some(Box::new(move |t, _, d| d[0] = -lam * t.cos() - t.sin())),
    );
    let mut r = Rodas5P::new(1, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [0.0];
    r.integrate(&mut s, 0.0, &mut y, 10.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert!((y[0] - 10f64.sin()).abs() < 1e-6, "{}", y[0]);
    assert!(r.stats().accepted < 200, "{:?}", r.stats());
}

#[test]
fn stiff_van_der_pol() {
    let eps = 1e-6;
    let mut s = sys(
        2,
        2,
        Box::new(move |_, y, f| {
            f[0] = y[1];
            f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / eps;
        }),
        Box::new(move |_, y, j| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = (-2.0 * y[0] * y[1] - 1.0) / eps;
            j[(1, 1)] = (1.0 - y[0] * y[0]) / eps;
        }),
        None,
    );
    let mut r = Rodas5P::new(2, 2, opts(1e-7, 1e-7)).unwrap();
    let mut y = [2.0, -0.66];
    r.integrate(&mut s, 0.0, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    // Reference values (Hairer & Wanner test set).
    assert!((y[0] - 1.706_167_732_170_483).abs() < 1e-4, "y1 = {}", y[0]);
    assert!((y[1] + 0.892_809_701_024_8).abs() < 1e-3, "y2 = {}", y[1]);
    assert!(r.stats().accepted < 2000, "{:?}", r.stats());
}

#[test]
fn oscillator_roots_match_k_pi_over_omega_and_grid_points_reported_once() {
    let omega = 2.0;
    for component in [false, true] {
        let mut s = oscillator_events(omega, component);
        let mut r = Rodas5P::new(2, 2, opts(1e-10, 1e-10)).unwrap();
        let mut y = [0.0, omega];
        let t_end = 10.0;
        let mut grid = OutputGrid::uniform(0.0, 0.1, t_end).unwrap();
        let mut reported = Vec::new();
        let mut t = 0.0;
        let mut events = Vec::new();
        loop {
            let res = r
                .integrate(&mut s, t, &mut y, t_end, &mut grid, |tp, v| {
                    reported.push((tp, v[0]));
                    Control::Continue
                })
                .unwrap();
            t = res.t;
            match res.event {
                Some(ev) => {
                    assert_eq!(ev.t, t);
                    assert_eq!(r.fired_events(), &[ev]);
                    events.push(ev);
                }
                None => break,
            }
            assert!(events.len() < 100);
        }
        assert_eq!(t, t_end);
        let expected: Vec<f64> = (1..)
            .map(|k| k as f64 * PI / omega)
            .take_while(|&tk| tk <= t_end)
            .collect();
        assert_eq!(events.len(), expected.len(), "{events:?}");
        for (k, (ev, tk)) in events.iter().zip(&expected).enumerate() {
            assert!((ev.t - tk).abs() < 1e-8, "event {k}: {} vs {tk}", ev.t);
            assert_eq!(ev.direction, if k % 2 == 0 { -1 } else { 1 });
        }
        assert_eq!(r.stats().events, expected.len());
        let times: Vec<f64> = reported.iter().map(|p| p.0).collect();
        assert_eq!(times, grid.points());
        for &(tp, v) in &reported {
            assert!((v - (omega * tp).sin()).abs() < 1e-7, "t = {tp}");
        }
    }
}

#[test]
fn component_events_catch_a_graze_inside_one_step() {
    // Fixed steps of 0.5 on y1 = sin t: the level 0.999 is crossed twice inside the
    // step (1.5, 2.0]. The step ends miss it; the component test finds both crossings.
    let level = 0.999;
    let run = |component: bool| {
        let mut s = oscillator_events(1.0, component);
        s.g = Some(Box::new(move |_, y, g| g[0] = y[0] - level));
        let o = Options {
            fixed_step: Some(0.5),
            ..opts(1e-10, 1e-12)
        };
        let mut solver = Rodas5P::new(2, 2, o).unwrap();
        let mut y = [0.0, 1.0];
        let mut grid = OutputGrid::empty();
        let (mut t, mut times) = (0.0, Vec::new());
        while t < 3.0 {
            let out = solver
                .integrate(&mut s, t, &mut y, 3.0, &mut grid, no_out)
                .unwrap();
            t = out.t;
            if let Some(ev) = out.event {
                times.push(ev.t);
            }
        }
        times
    };
    assert!(run(false).is_empty(), "the step ends do not see the graze");
    let times = run(true);
    assert_eq!(times.len(), 2, "both crossings: {times:?}");
    let exact = [level.asin(), PI - level.asin()];
    for (t, e) in times.iter().zip(exact) {
        assert!((t - e).abs() < 5e-3, "crossing at {t}, exact {e}");
    }
}

#[test]
fn limiter_dae_switch_times_agree_with_radau5() {
    // Both integrators at tight tolerance: the same switch instants to 1e-7 and the
    // same final state (Radau5's version of this test checks it against the closed
    // form).
    let t_end = 10.0;
    let run = |rodas: bool| {
        let mut sys = Limiter { limited: false };
        let o = opts(1e-9, 1e-9);
        let mut r5 = Radau5::new(2, 1, o.clone()).unwrap();
        let mut rp = Rodas5P::new(2, 1, o).unwrap();
        let copts = ConsistencyOptions::default();
        let mut y = [0.4, 0.0];
        r5.solve_algebraic(&mut sys, 0.0, &mut y, &copts).unwrap();
        let mut grid = OutputGrid::uniform(0.0, 0.05, t_end).unwrap();
        let (mut t, mut switches, mut points) = (0.0, Vec::new(), 0usize);
        loop {
            let mut out = |_: f64, v: &[f64]| {
                assert!(v[1] <= ZMAX + 1e-8);
                points += 1;
                Control::Continue
            };
            let res = if rodas {
                rp.integrate(&mut sys, t, &mut y, t_end, &mut grid, &mut out)
            } else {
                r5.integrate(&mut sys, t, &mut y, t_end, &mut grid, &mut out)
            }
            .unwrap();
            t = res.t;
            let Some(ev) = res.event else { break };
            switches.push(ev.t);
            sys.limited = !sys.limited;
            if rodas {
                rp.solve_algebraic(&mut sys, t, &mut y, &copts).unwrap();
            } else {
                r5.solve_algebraic(&mut sys, t, &mut y, &copts).unwrap();
            }
            assert!(switches.len() < 100);
        }
        assert_eq!(t, t_end);
        (switches, y, points)
    };
    let (s5, y5, n5) = run(false);
    let (sp, yp, np) = run(true);
    assert!(s5.len() >= 3, "{s5:?}");
    assert_eq!(s5.len(), sp.len(), "{s5:?} vs {sp:?}");
    for (a, b) in s5.iter().zip(&sp) {
        assert!((a - b).abs() < 1e-7, "switch {a} vs {b}");
    }
    assert!((y5[0] - yp[0]).abs() < 1e-7 && (y5[1] - yp[1]).abs() < 1e-7);
    assert_eq!(n5, np);
}

#[test]
fn stop_at_an_output_point_returns_the_dense_state() {
    let mut s = oscillator_events(1.0, false);
    s.m = 0;
    let mut r = Rodas5P::new(2, 2, opts(1e-9, 1e-9)).unwrap();
    let mut y = [0.0, 1.0];
    let mut grid = OutputGrid::uniform(0.0, 0.25, 5.0).unwrap();
    let res = r
        .integrate(&mut s, 0.0, &mut y, 5.0, &mut grid, |t, _| {
            if t >= 1.0 {
                Control::Stop
            } else {
                Control::Continue
            }
        })
        .unwrap();
    assert!(res.stopped && res.t == 1.0 && res.event.is_none());
    assert!((y[0] - 1f64.sin()).abs() < 1e-8, "{y:?}");
    // Continuing reports the remaining points once.
    let mut times = Vec::new();
    r.integrate(&mut s, 1.0, &mut y, 5.0, &mut grid, |t, _| {
        times.push(t);
        Control::Continue
    })
    .unwrap();
    assert_eq!(times.first(), Some(&1.25));
    assert_eq!(times.len(), 16);
    assert!((y[0] - 5f64.sin()).abs() < 1e-8);
}

#[test]
fn bad_input_and_system_errors_are_typed() {
    assert!(matches!(
        Rodas5P::new(2, 3, Options::default()),
        Err(IntegratorError::InvalidInput(_))
    ));
    assert!(matches!(
        Rodas5P::new(2, 2, opts(0.0, 1e-6)),
        Err(IntegratorError::InvalidInput(_))
    ));
    let mut s = manufactured();
    let mut r = Rodas5P::new(2, 2, Options::default()).unwrap();
    let mut y = [1.0];
    assert!(matches!(
        r.integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out),
        Err(IntegratorError::InvalidInput(_))
    ));
    // NaN from the system: halved steps, then a NonFinite error (no panic).
    let mut bad = sys(
        1,
        1,
        Box::new(|t, _, f| f[0] = if t > 0.5 { f64::NAN } else { 1.0 }),
        Box::new(|_, _, _| {}),
        None,
    );
    let mut r = Rodas5P::new(1, 1, Options::default()).unwrap();
    let mut y = [0.0];
    let e = r
        .integrate(&mut bad, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert!(matches!(e, IntegratorError::NonFinite { .. }), "{e:?}");
}
