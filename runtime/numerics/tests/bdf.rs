//! Tests of the variable-order BDF (NDF) integrator: the order of each fixed maximum
//! order on a non-autonomous nonlinear ODE and on an index-1 DAE with known solutions,
//! dense output, stiffness, events located as Radau5 locates them and the output grid
//! contract. The fixtures are shared with the Rodas5P tests (`support`).

use dfl_numerics::bdf::{Bdf, MAX_ORDER};
use dfl_numerics::fit::loglog_slope;
use dfl_numerics::radau5::*;
use std::f64::consts::PI;

mod support;
use support::*;

/// Largest error over both components at `t_end` of a run at `tol` with the order
/// capped at `k`, and the accepted steps; `exact(t)` is the solution.
fn capped_run(
    s: &mut FnSys,
    y0: &[f64],
    t_end: f64,
    k: usize,
    tol: f64,
    exact: &dyn Fn(f64) -> [f64; 2],
) -> (f64, usize, usize) {
    let mut b = Bdf::new(s.n(), s.n_diff(), opts(tol, tol)).unwrap();
    b.set_max_order(k).unwrap();
    let mut y = y0.to_vec();
    let res = b
        .integrate(s, 0.0, &mut y, t_end, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(res.t, t_end);
    let e = exact(t_end);
    let err = (y[0] - e[0]).abs().max((y[1] - e[1]).abs());
    (err, b.stats().accepted, b.last_order())
}

/// Slope of log(error) against log(steps) over a tolerance sweep with the order capped
/// at `k`: about `−k` for a method of order `k` (the error per step is held at the
/// tolerance, so the global error goes as `h^k`).
fn order_slope(
    make: &dyn Fn() -> FnSys,
    y0: &[f64],
    k: usize,
    exact: &dyn Fn(f64) -> [f64; 2],
) -> f64 {
    let t_end = 3.0;
    let tols: &[f64] = match k {
        1 => &[1e-3, 1e-4, 1e-5, 1e-6],
        2 => &[1e-4, 1e-5, 1e-6, 1e-7, 1e-8],
        _ => &[1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10],
    };
    let mut pts = Vec::new();
    for &tol in tols {
        let (err, steps, last) = capped_run(&mut make(), y0, t_end, k, tol, exact);
        assert!(last <= k);
        pts.push((steps as f64, err));
    }
    let slope = loglog_slope(&pts).unwrap();
    eprintln!("order cap {k}: (steps, error) {pts:?}, slope {slope:.2}");
    slope
}

#[test]
fn each_order_converges_with_its_order_on_a_nonautonomous_ode() {
    let exact = |t: f64| [t.cos(), (-t).exp()];
    for k in 1..=MAX_ORDER {
        let p = -order_slope(&manufactured, &[1.0, 1.0], k, &exact);
        assert!(
            p > k as f64 - 0.5 && p < k as f64 + 3.0,
            "order cap {k}: observed order {p:.2}"
        );
    }
}

#[test]
fn each_order_converges_on_an_index1_dae_in_both_components() {
    let y0 = 0.3;
    let exact = move |t: f64| {
        let (y, z) = dae1_exact(t, y0);
        [y, z]
    };
    let (_, z0) = dae1_exact(0.0, y0);
    for k in [1, 3, 5] {
        let p = -order_slope(&dae1, &[y0, z0], k, &exact);
        assert!(
            p > k as f64 - 0.5 && p < k as f64 + 1.5,
            "order cap {k}: observed order {p:.2}"
        );
    }
}

#[test]
fn accuracy_follows_tolerance_and_order_rises() {
    let exact = |t: f64| [t.cos(), (-t).exp()];
    let mut prev = f64::INFINITY;
    for tol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let (err, steps, last) = capped_run(&mut manufactured(), &[1.0, 1.0], 3.0, 5, tol, &exact);
        eprintln!("tol {tol}: error {err:.2e}, {steps} steps, last order {last}");
        assert!(err < 50.0 * tol, "tol {tol}: error {err}");
        assert!(err < prev);
        prev = err;
        if tol <= 1e-8 {
            assert!(last >= 3, "the order rises at tight tolerances ({last})");
        }
    }
}

#[test]
fn dense_output_is_as_accurate_as_the_steps() {
    // Output points on a fine grid (many inside each step) against the exact solution.
    for tol in [1e-6, 1e-9] {
        let mut s = manufactured();
        let mut b = Bdf::new(2, 2, opts(tol, tol)).unwrap();
        let mut y = [1.0, 1.0];
        let mut grid = OutputGrid::uniform(0.0, 0.0137, 3.0).unwrap();
        let mut e = 0.0f64;
        let mut count = 0;
        b.integrate(&mut s, 0.0, &mut y, 3.0, &mut grid, |t, v| {
            e = e.max((v[0] - t.cos()).abs()).max((v[1] - (-t).exp()).abs());
            count += 1;
            Control::Continue
        })
        .unwrap();
        let steps = b.stats().accepted;
        eprintln!("tol {tol}: dense output error {e:.2e} at {count} points, {steps} steps");
        assert_eq!(count, grid.points().len());
        assert!(count > 2 * steps, "most points lie inside steps");
        assert!(e < 50.0 * tol, "tol {tol}: dense output error {e}");
    }
}

#[test]
fn stiff_prothero_robinson_and_van_der_pol() {
    // y' = λ (y − sin t) + cos t, λ = −1e6: y = sin t.
    let lam = -1e6;
    let mut s = sys(
        1,
        1,
        Box::new(move |t, y, f| f[0] = lam * (y[0] - t.sin()) + t.cos()),
        Box::new(move |_, _, j| j[(0, 0)] = lam),
        None,
    );
    let mut b = Bdf::new(1, 1, opts(1e-6, 1e-8)).unwrap();
    let mut y = [0.0];
    b.integrate(&mut s, 0.0, &mut y, 10.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert!((y[0] - 10f64.sin()).abs() < 1e-5, "{y:?}");
    assert!(b.stats().accepted < 2000, "{:?}", b.stats());
    // Van der Pol, ε = 1e-6 (Hairer & Wanner's test set, reference values there).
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
    let mut b = Bdf::new(2, 2, opts(1e-7, 1e-7)).unwrap();
    let mut y = [2.0, -0.66];
    b.integrate(&mut s, 0.0, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let st = b.stats();
    eprintln!("van der Pol: {y:?}, {st:?}");
    assert!((y[0] - 1.706_167_732_170_483).abs() < 1e-4, "y1 = {}", y[0]);
    assert!((y[1] + 0.892_809_701_024_8).abs() < 1e-3, "y2 = {}", y[1]);
    assert!(st.accepted < 5000, "{st:?}");
    // The Jacobian is kept over several steps.
    assert!(st.jacobian_evals * 3 < st.accepted, "{st:?}");
}

#[test]
fn oscillator_roots_match_k_pi_over_omega_and_grid_points_reported_once() {
    let omega = 2.0;
    for component in [false, true] {
        let mut s = oscillator_events(omega, component);
        let mut b = Bdf::new(2, 2, opts(1e-10, 1e-10)).unwrap();
        let mut y = [0.0, omega];
        let t_end = 10.0;
        let mut grid = OutputGrid::uniform(0.0, 0.1, t_end).unwrap();
        let mut reported = Vec::new();
        let (mut t, mut events) = (0.0, Vec::new());
        loop {
            let res = b
                .integrate(&mut s, t, &mut y, t_end, &mut grid, |tp, v| {
                    reported.push((tp, v[0]));
                    Control::Continue
                })
                .unwrap();
            t = res.t;
            match res.event {
                Some(ev) => {
                    assert_eq!(ev.t, t);
                    assert_eq!(b.fired_events(), &[ev]);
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
            assert!((ev.t - tk).abs() < 1e-7, "event {k}: {} vs {tk}", ev.t);
            assert_eq!(ev.direction, if k % 2 == 0 { -1 } else { 1 });
        }
        assert_eq!(b.stats().events, expected.len());
        let times: Vec<f64> = reported.iter().map(|p| p.0).collect();
        assert_eq!(times, grid.points());
        for &(tp, v) in &reported {
            assert!((v - (omega * tp).sin()).abs() < 1e-6, "t = {tp}");
        }
    }
}

#[test]
fn component_events_see_a_double_crossing_the_step_ends_miss() {
    // y1 = sin t against the level 0.995 (crossed twice near π/2, 0.2 s apart): at a
    // loose tolerance the steps there are longer than the excursion, so the step-end
    // signs agree; the component test on the polynomial's critical points finds both.
    let level = 0.995;
    let run = |component: bool| {
        let mut s = oscillator_events(1.0, component);
        s.g = Some(Box::new(move |_, y, g| g[0] = y[0] - level));
        let mut b = Bdf::new(2, 2, opts(1e-3, 1e-5)).unwrap();
        let mut y = [0.0, 1.0];
        let (mut t, mut times, mut hmin) = (0.0, Vec::new(), f64::INFINITY);
        while t < 3.0 {
            let out = b
                .integrate(&mut s, t, &mut y, 3.0, &mut OutputGrid::empty(), |_, _| {
                    Control::Continue
                })
                .unwrap();
            if let Some((a, e)) = b.last_step() {
                hmin = hmin.min(e - a);
            }
            t = out.t;
            if let Some(ev) = out.event {
                times.push(ev.t);
            }
        }
        (times, hmin)
    };
    let (general, hmin) = run(false);
    let (times, _) = run(true);
    eprintln!("general {general:?}, component {times:?}, smallest step {hmin}");
    assert!(
        general.len() < 2,
        "the step ends miss the graze: {general:?}"
    );
    assert_eq!(times.len(), 2, "both crossings: {times:?}");
    let exact = [level.asin(), PI - level.asin()];
    for (t, e) in times.iter().zip(exact) {
        assert!((t - e).abs() < 1e-2, "crossing at {t}, exact {e}");
    }
}

#[test]
fn limiter_dae_switch_times_agree_with_radau5() {
    let t_end = 10.0;
    let run = |bdf: bool| {
        let mut sys = Limiter { limited: false };
        let o = opts(1e-9, 1e-9);
        let mut r5 = Radau5::new(2, 1, o.clone()).unwrap();
        let mut b = Bdf::new(2, 1, o).unwrap();
        let copts = ConsistencyOptions::default();
        let mut y = [0.4, 0.0];
        r5.solve_algebraic(&mut sys, 0.0, &mut y, &copts).unwrap();
        let mut grid = OutputGrid::uniform(0.0, 0.05, t_end).unwrap();
        let (mut t, mut switches, mut points) = (0.0, Vec::new(), 0usize);
        loop {
            let mut out = |_: f64, v: &[f64]| {
                assert!(v[1] <= ZMAX + 1e-7);
                points += 1;
                Control::Continue
            };
            let res = if bdf {
                b.integrate(&mut sys, t, &mut y, t_end, &mut grid, &mut out)
            } else {
                r5.integrate(&mut sys, t, &mut y, t_end, &mut grid, &mut out)
            }
            .unwrap();
            t = res.t;
            let Some(ev) = res.event else { break };
            switches.push(ev.t);
            sys.limited = !sys.limited;
            if bdf {
                b.solve_algebraic(&mut sys, t, &mut y, &copts).unwrap();
            } else {
                r5.solve_algebraic(&mut sys, t, &mut y, &copts).unwrap();
            }
            assert!(switches.len() < 100);
        }
        assert_eq!(t, t_end);
        (switches, y, points)
    };
    let (s5, y5, n5) = run(false);
    let (sb, yb, nb) = run(true);
    eprintln!("switches radau5 {s5:?}, bdf {sb:?}");
    assert!(s5.len() >= 3, "{s5:?}");
    assert_eq!(s5.len(), sb.len(), "{s5:?} vs {sb:?}");
    for (a, b) in s5.iter().zip(&sb) {
        assert!((a - b).abs() < 1e-6, "switch {a} vs {b}");
    }
    assert!((y5[0] - yb[0]).abs() < 1e-6 && (y5[1] - yb[1]).abs() < 1e-6);
    assert_eq!(n5, nb);
}

#[test]
fn stop_at_an_output_point_returns_the_dense_state() {
    let mut s = oscillator_events(1.0, false);
    s.m = 0;
    let mut b = Bdf::new(2, 2, opts(1e-9, 1e-9)).unwrap();
    let mut y = [0.0, 1.0];
    let mut grid = OutputGrid::uniform(0.0, 0.25, 5.0).unwrap();
    let res = b
        .integrate(&mut s, 0.0, &mut y, 5.0, &mut grid, |t, _| {
            if t >= 1.0 {
                Control::Stop
            } else {
                Control::Continue
            }
        })
        .unwrap();
    assert!(res.stopped && res.t == 1.0 && res.event.is_none());
    assert!((y[0] - 1f64.sin()).abs() < 1e-7, "{y:?}");
    let mut times = Vec::new();
    b.integrate(&mut s, 1.0, &mut y, 5.0, &mut grid, |t, _| {
        times.push(t);
        Control::Continue
    })
    .unwrap();
    assert_eq!(times.first(), Some(&1.25));
    assert_eq!(times.len(), 16);
    assert!((y[0] - 5f64.sin()).abs() < 1e-7);
}

#[test]
fn bad_input_and_system_errors_are_typed() {
    assert!(matches!(
        Bdf::new(2, 3, Options::default()),
        Err(IntegratorError::InvalidInput(_))
    ));
    assert!(matches!(
        Bdf::new(2, 2, opts(0.0, 1e-6)),
        Err(IntegratorError::InvalidInput(_))
    ));
    let mut b = Bdf::new(2, 2, Options::default()).unwrap();
    assert!(matches!(
        b.set_max_order(0),
        Err(IntegratorError::InvalidInput(_))
    ));
    assert!(matches!(
        b.set_max_order(6),
        Err(IntegratorError::InvalidInput(_))
    ));
    let mut s = manufactured();
    let mut y = [1.0];
    assert!(matches!(
        b.integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out),
        Err(IntegratorError::InvalidInput(_))
    ));
    let mut bad = sys(
        1,
        1,
        Box::new(|t, _, f| f[0] = if t > 0.5 { f64::NAN } else { 1.0 }),
        Box::new(|_, _, _| {}),
        None,
    );
    let mut b = Bdf::new(1, 1, Options::default()).unwrap();
    let mut y = [0.0];
    let e = b
        .integrate(&mut bad, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert!(matches!(e, IntegratorError::NonFinite { .. }), "{e:?}");
}
