//! Tests of event location (root finding on the dense output) in the Radau
//! IIA integrator.

use dfl_numerics::radau5::*;
use nalgebra::DMatrix;
use std::f64::consts::PI;

type Rhs = Box<dyn FnMut(f64, &[f64], &mut [f64])>;
type Jac = Box<dyn FnMut(f64, &[f64], &mut DMatrix<f64>)>;
type Ev = Box<dyn FnMut(f64, &[f64], &mut [f64])>;

/// A DAE with event functions, defined by closures.
struct EvSys {
    n: usize,
    nd: usize,
    r: Rhs,
    j: Jac,
    m: usize,
    g: Ev,
    dirs: Vec<i8>,
}

impl DaeSystem for EvSys {
    fn n(&self) -> usize {
        self.n
    }
    fn n_diff(&self) -> usize {
        self.nd
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        (self.r)(t, y, f);
        Ok(())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        (self.j)(t, y, jac);
        Ok(())
    }
    fn n_events(&self) -> usize {
        self.m
    }
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        (self.g)(t, y, g);
        Ok(())
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        dirs.copy_from_slice(&self.dirs);
    }
}

/// y' = 1 with the given event functions of y.
fn ramp(m: usize, g: impl FnMut(f64, &[f64], &mut [f64]) + 'static) -> EvSys {
    EvSys {
        n: 1,
        nd: 1,
        r: Box::new(|_, _, f| f[0] = 1.0),
        j: Box::new(|_, _, _| {}),
        m,
        g: Box::new(g),
        dirs: vec![0; m],
    }
}

/// y1' = y2, y2' = −ω² y1; event g = y1.
fn oscillator(omega: f64) -> EvSys {
    let w2 = omega * omega;
    EvSys {
        n: 2,
        nd: 2,
        r: Box::new(move |_, y, f| {
            f[0] = y[1];
            f[1] = -w2 * y[0];
        }),
        j: Box::new(move |_, _, j| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = -w2;
        }),
        m: 1,
        g: Box::new(|_, y, g| g[0] = y[0]),
        dirs: vec![0],
    }
}

fn opts(rtol: f64, atol: f64) -> Options {
    Options {
        rtol,
        atol: Tolerance::Scalar(atol),
        ..Options::default()
    }
}

fn no_out(_: f64, _: &[f64]) -> Control {
    Control::Continue
}

#[test]
fn ramp_event_located_and_restart_does_not_refire() {
    let mut s = ramp(1, |_, y, g| g[0] = y[0] - 0.5);
    let mut r = Radau5::new(1, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [0.0];
    let res = r
        .integrate(&mut s, 0.0, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let ev = res.event.expect("event");
    assert!(!res.stopped);
    assert_eq!(ev.index, 0);
    assert_eq!(ev.direction, 1);
    assert_eq!(ev.t, res.t);
    assert!((res.t - 0.5).abs() < 1e-10, "t = {}", res.t);
    assert!((y[0] - 0.5).abs() < 1e-10);
    // Located time is the right end of the bracket: g is zero or positive.
    assert!(y[0] - 0.5 >= 0.0);
    assert_eq!(r.fired_events(), &[ev]);
    assert_eq!(r.stats().events, 1);

    // Restart at the event: g(t0) is 0 or already positive → no re-fire.
    let res = r
        .integrate(&mut s, res.t, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(res.event, None);
    assert_eq!(res.t, 2.0);
    assert!((y[0] - 2.0).abs() < 1e-12);
    assert!(r.fired_events().is_empty());
    assert_eq!(r.stats().events, 1);
}

#[test]
fn event_with_g_exactly_zero_at_start_is_disarmed_until_it_moves_away() {
    // g(t0) == 0 exactly: no event at t0 (nor just after it) ...
    let mut s = ramp(1, |_, y, g| g[0] = y[0] - 0.5);
    let mut r = Radau5::new(1, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [0.5];
    let res = r
        .integrate(&mut s, 1.0, &mut y, 3.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(res.event, None);
    assert_eq!(res.t, 3.0);

    // ... but it is armed again once g is nonzero: g = (t − 1)(t − 2) on y
    // = t, zero at the start t0 = 1, negative, back through zero at t = 2.
    let mut s = ramp(1, |_, y, g| g[0] = (y[0] - 1.0) * (y[0] - 2.0));
    let mut y = [1.0];
    let res = r
        .integrate(&mut s, 1.0, &mut y, 3.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let ev = res.event.expect("event at t = 2");
    assert!((ev.t - 2.0).abs() < 1e-10, "t = {}", ev.t);
    assert_eq!(ev.direction, 1);
}

#[test]
fn oscillator_roots_match_k_pi_over_omega() {
    let omega = 2.0;
    let mut s = oscillator(omega);
    let mut r = Radau5::new(2, 2, opts(1e-10, 1e-10)).unwrap();
    // y1 = sin(ωt): g(0) == 0 exactly (disarmed at the start).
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
        // sin(2t) falls through zero at odd k (k = 1 first), rises at even.
        assert_eq!(ev.direction, if k % 2 == 0 { -1 } else { 1 });
    }
    assert_eq!(r.stats().events, expected.len());
    // Each grid point reported exactly once, in order, accurately.
    let times: Vec<f64> = reported.iter().map(|p| p.0).collect();
    assert_eq!(times, grid.points());
    for &(tp, v) in &reported {
        assert!((v - (omega * tp).sin()).abs() < 1e-7, "t = {tp}");
    }
}

#[test]
fn direction_filter() {
    let omega = 1.0;
    let mut s = oscillator(omega);
    s.dirs = vec![1]; // rising crossings of y1 = sin t only: t = 2π, 4π
    let mut r = Radau5::new(2, 2, opts(1e-10, 1e-10)).unwrap();
    let mut y = [0.0, 1.0];
    let mut t = 0.0;
    let mut times = Vec::new();
    while t < 13.0 {
        let res = r
            .integrate(&mut s, t, &mut y, 13.0, &mut OutputGrid::empty(), no_out)
            .unwrap();
        t = res.t;
        if let Some(ev) = res.event {
            assert_eq!(ev.direction, 1);
            times.push(ev.t);
        }
    }
    assert_eq!(times.len(), 2, "{times:?}");
    assert!((times[0] - 2.0 * PI).abs() < 1e-8 && (times[1] - 4.0 * PI).abs() < 1e-8);
}

#[test]
fn earliest_of_several_events_in_one_step_and_simultaneous_ones() {
    // A linear problem with one large step: three events inside it.
    let mut s = ramp(3, |_, y, g| {
        g[0] = y[0] - 0.7;
        g[1] = 0.3 - y[0];
        g[2] = 2.0 * (y[0] - 0.3);
    });
    let mut o = opts(1e-6, 1e-6);
    o.h0 = Some(1.0);
    let mut r = Radau5::new(1, 1, o).unwrap();
    let mut y = [0.0];
    let res = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(r.stats().accepted, 1);
    let ev = res.event.unwrap();
    assert!((ev.t - 0.3).abs() < 1e-12, "{ev:?}");
    assert_eq!(ev.index, 1);
    assert_eq!(ev.direction, -1);
    let fired: Vec<(usize, i8)> = r
        .fired_events()
        .iter()
        .map(|e| (e.index, e.direction))
        .collect();
    assert_eq!(fired, [(1, -1), (2, 1)]);
    let res = r
        .integrate(&mut s, res.t, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let ev = res.event.unwrap();
    assert_eq!(ev.index, 0);
    assert!((ev.t - 0.7).abs() < 1e-12);
    let res = r
        .integrate(&mut s, res.t, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!((res.t, res.event), (1.0, None));
}

#[test]
fn grid_points_up_to_the_event_are_reported_before_returning() {
    let mut s = ramp(1, |_, y, g| g[0] = y[0] - 0.55);
    let mut r = Radau5::new(1, 1, opts(1e-8, 1e-8)).unwrap();
    let mut grid = OutputGrid::uniform(0.0, 0.1, 1.0).unwrap();
    let mut y = [0.0];
    let mut seen = Vec::new();
    let res = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut grid, |t, v| {
            seen.push((t, v[0]));
            Control::Continue
        })
        .unwrap();
    assert!((res.t - 0.55).abs() < 1e-10);
    assert!(seen.iter().all(|p| p.0 <= res.t));
    assert_eq!(seen.len(), 6); // 0.0 … 0.5
    assert_eq!(grid.remaining().len(), 5); // 0.6 … 1.0
    r.integrate(&mut s, res.t, &mut y, 1.0, &mut grid, |t, v| {
        seen.push((t, v[0]));
        Control::Continue
    })
    .unwrap();
    let times: Vec<f64> = seen.iter().map(|p| p.0).collect();
    assert_eq!(times, grid.points());
    for (t, v) in seen {
        assert!((t - v).abs() < 1e-10);
    }
}

/// Limiter in mode-switching form:
///   y' = −y + z,
///   free:    0 = z − u(t, y),  u = 2 + 3 sin t − y,
///   limited: 0 = z − z_max,    z_max = 2,
/// with the event g = u(t, y) − z_max (rising in free mode, falling in
/// limited mode).
struct Limiter {
    limited: bool,
}

const ZMAX: f64 = 2.0;

fn u_law(t: f64, y: f64) -> f64 {
    2.0 + 3.0 * t.sin() - y
}

impl DaeSystem for Limiter {
    fn n(&self) -> usize {
        2
    }
    fn n_diff(&self) -> usize {
        1
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        f[0] = -y[0] + y[1];
        f[1] = if self.limited {
            y[1] - ZMAX
        } else {
            y[1] - u_law(t, y[0])
        };
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], j: &mut DMatrix<f64>) -> Result<(), SystemError> {
        j[(0, 0)] = -1.0;
        j[(0, 1)] = 1.0;
        j[(1, 1)] = 1.0;
        if !self.limited {
            j[(1, 0)] = 1.0;
        }
        Ok(())
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        g[0] = u_law(t, y[0]) - ZMAX;
        Ok(())
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        dirs[0] = if self.limited { -1 } else { 1 };
    }
}

/// Analytic piecewise solution of [`Limiter`]: free mode
/// y = 1 + 1.2 sin t − 0.6 cos t + C e^{−2t}; limited mode
/// y = z_max + (y_s − z_max) e^{−(t − t_s)}. Switch times by bisection on
/// the closed forms. Returns the switch times and y(t_end).
fn limiter_exact(y0: f64, t_end: f64) -> (Vec<f64>, f64) {
    let yp = |t: f64| 1.0 + 1.2 * t.sin() - 0.6 * t.cos();
    let (mut ts, mut ys, mut limited) = (0.0f64, y0, false);
    let mut switches = Vec::new();
    loop {
        let (t0, y0s) = (ts, ys);
        let c = (y0s - yp(t0)) * (2.0 * t0).exp();
        let y_at = move |t: f64| {
            if limited {
                ZMAX + (y0s - ZMAX) * (-(t - t0)).exp()
            } else {
                yp(t) + c * (-2.0 * t).exp()
            }
        };
        // Sign of g that ends the mode: free ends at g >= 0, limited at g <= 0.
        let fired = |t: f64| {
            let g = u_law(t, y_at(t)) - ZMAX;
            if limited { g <= 0.0 } else { g >= 0.0 }
        };
        let dt = 1e-3;
        let mut a = t0 + dt;
        while a < t_end && !fired(a + dt) {
            a += dt;
        }
        if a >= t_end {
            return (switches, y_at(t_end));
        }
        let mut b = a + dt;
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if fired(m) {
                b = m;
            } else {
                a = m;
            }
        }
        if b >= t_end {
            return (switches, y_at(t_end));
        }
        switches.push(b);
        ts = b;
        ys = y_at(b);
        limited = !limited;
    }
}

#[test]
fn limiter_dae_with_mode_switching() {
    let t_end = 10.0;
    let (exact_switches, y_exact) = limiter_exact(0.4, t_end);
    assert!(exact_switches.len() >= 3, "{exact_switches:?}");

    let mut sys = Limiter { limited: false };
    let mut r = Radau5::new(2, 1, opts(1e-9, 1e-9)).unwrap();
    let copts = ConsistencyOptions::default();
    let mut y = [0.4, 0.0];
    r.solve_algebraic(&mut sys, 0.0, &mut y, &copts).unwrap();
    let mut grid = OutputGrid::uniform(0.0, 0.05, t_end).unwrap();
    let mut t = 0.0;
    let mut switches = Vec::new();
    let mut max_z_err = 0.0f64;
    loop {
        let limited = sys.limited;
        let res = r
            .integrate(&mut sys, t, &mut y, t_end, &mut grid, |tp, v| {
                // z obeys the law of the active mode and never exceeds z_max
                // (beyond the location tolerance).
                let z = if limited { ZMAX } else { u_law(tp, v[0]) };
                max_z_err = max_z_err.max((v[1] - z).abs());
                assert!(v[1] <= ZMAX + 1e-8, "z = {} at t = {tp}", v[1]);
                Control::Continue
            })
            .unwrap();
        t = res.t;
        let Some(ev) = res.event else { break };
        assert_eq!(ev.direction, if sys.limited { -1 } else { 1 });
        switches.push(ev.t);
        sys.limited = !sys.limited;
        r.solve_algebraic(&mut sys, t, &mut y, &copts).unwrap();
        assert!(switches.len() < 100);
    }
    assert_eq!(t, t_end);
    assert!(max_z_err < 1e-7, "{max_z_err}");
    assert_eq!(switches.len(), exact_switches.len(), "{switches:?}");
    for (a, b) in switches.iter().zip(&exact_switches) {
        assert!((a - b).abs() < 1e-7, "switch {a} vs {b}");
    }
    assert!((y[0] - y_exact).abs() < 1e-7, "{} vs {y_exact}", y[0]);
    let z_exact = if sys.limited {
        ZMAX
    } else {
        u_law(t_end, y_exact)
    };
    assert!((y[1] - z_exact).abs() < 1e-7);
    assert_eq!(r.stats().events, switches.len());
}

/// The index-1 DAE `dae1` of the main test file, optionally with an event
/// function that never changes sign.
struct Dae1 {
    with_event: bool,
}

impl DaeSystem for Dae1 {
    fn n(&self) -> usize {
        2
    }
    fn n_diff(&self) -> usize {
        1
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        let w = 2.0 * t.cos() - t.sin() - y[0];
        f[0] = -y[0] + y[1];
        f[1] = y[1].powi(3) + y[1] - (w * w * w + w);
        Ok(())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], j: &mut DMatrix<f64>) -> Result<(), SystemError> {
        let w = 2.0 * t.cos() - t.sin() - y[0];
        j[(0, 0)] = -1.0;
        j[(0, 1)] = 1.0;
        j[(1, 0)] = 3.0 * w * w + 1.0;
        j[(1, 1)] = 3.0 * y[1] * y[1] + 1.0;
        Ok(())
    }
    fn n_events(&self) -> usize {
        usize::from(self.with_event)
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        g[0] = 10.0 + y[0];
        Ok(())
    }
}

fn run_dae1(with_event: bool, eliminate: bool) -> (Vec<u64>, [f64; 2], Stats) {
    let o = Options {
        eliminate_singletons: eliminate,
        ..opts(1e-6, 1e-6)
    };
    let mut r = Radau5::new(2, 1, o).unwrap();
    let mut y = [0.3, 1.7];
    let mut grid = OutputGrid::uniform(0.0, 0.25, 5.0).unwrap();
    let mut samples = Vec::new();
    let res = r
        .integrate(
            &mut Dae1 { with_event },
            0.0,
            &mut y,
            5.0,
            &mut grid,
            |_, v| {
                samples.push(v[0].to_bits());
                samples.push(v[1].to_bits());
                Control::Continue
            },
        )
        .unwrap();
    assert_eq!((res.t, res.event), (5.0, None));
    (samples, y, r.stats())
}

#[test]
fn no_events_bit_for_bit_identical_to_before() {
    // Reference recorded with the integrator before event support was added (and
    // before singleton elimination, which rounds differently: off here).
    let (samples, y, st) = run_dae1(false, false);
    assert_eq!(y[0].to_bits(), 0x3fd2_2700_2207_6dc9);
    assert_eq!(y[1].to_bits(), 0x3ff3_e1c3_96e6_7b4d);
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for s in &samples {
        hash ^= *s;
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    assert_eq!(samples.len(), 42);
    assert_eq!(hash, 0xa903_41d5_7379_c5ae);
    let reference = Stats {
        steps: 53,
        accepted: 41,
        rejected: 0,
        rhs_evals: 605,
        jacobian_evals: 35,
        lu_factorizations: 53,
        newton_iters: 188,
        newton_failures: 12,
        events: 0,
    };
    assert_eq!(st, reference);

    // An event that never fires does not change the step sequence either.
    let (samples_ev, y_ev, st_ev) = run_dae1(true, false);
    assert_eq!(samples_ev, samples);
    assert_eq!(y_ev, y);
    assert_eq!(st_ev, st);
}

#[test]
fn singleton_elimination_changes_only_rounding() {
    // Row 0 of dae1 (y0' = -y0 + y1) is a singleton row: eliminated by default.
    let (a, ya, sa) = run_dae1(false, false);
    let (b, yb, sb) = run_dae1(false, true);
    assert_eq!(a.len(), b.len());
    for (u, v) in a.iter().zip(&b) {
        let (u, v) = (f64::from_bits(*u), f64::from_bits(*v));
        assert!((u - v).abs() <= 1e-10 * u.abs().max(1.0), "{u} vs {v}");
    }
    for k in 0..2 {
        assert!((ya[k] - yb[k]).abs() <= 1e-10, "{ya:?} vs {yb:?}");
    }
    assert_eq!(sa.accepted, sb.accepted, "same step sequence");
}

#[test]
fn non_finite_event_is_error() {
    let mut s = ramp(2, |_, y, g| {
        g[0] = 1.0;
        g[1] = if y[0] > 0.25 { f64::NAN } else { 1.0 };
    });
    let mut r = Radau5::new(1, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [0.0];
    let err = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert!(
        matches!(err, IntegratorError::EventNonFinite { index: 1, t } if t > 0.25),
        "{err:?}"
    );
    // At the initial point too.
    let mut s = ramp(1, |_, _, g| g[0] = f64::INFINITY);
    let err = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert_eq!(err, IntegratorError::EventNonFinite { t: 0.0, index: 0 });
}

#[test]
fn stop_callback_before_event_forgets_it_and_finds_it_again() {
    let mut s = ramp(1, |_, y, g| g[0] = y[0] - 0.55);
    let mut o = opts(1e-6, 1e-6);
    o.h0 = Some(1.0);
    let mut r = Radau5::new(1, 1, o).unwrap();
    let mut grid = OutputGrid::new(vec![0.5]).unwrap();
    let mut y = [0.0];
    let res = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut grid, |_, _| Control::Stop)
        .unwrap();
    assert!(res.stopped && res.event.is_none() && res.t == 0.5);
    assert!(r.fired_events().is_empty());
    assert_eq!(r.stats().events, 0);
    let res = r
        .integrate(&mut s, 0.5, &mut y, 1.0, &mut grid, no_out)
        .unwrap();
    assert!((res.event.unwrap().t - 0.55).abs() < 1e-12);
    assert_eq!(r.stats().events, 1);
}

/// A double sign change inside one step (g > 0 only for 0.4 < y < 0.6) is invisible at
/// the step ends; with interior test points it is found at its first root.
#[test]
fn interior_points_catch_a_double_crossing_inside_one_step() {
    let g = |_: f64, y: &[f64], g: &mut [f64]| g[0] = 0.01 - (y[0] - 0.5) * (y[0] - 0.5);
    for (substeps, expect) in [(1usize, None), (8, Some(0.4))] {
        let mut sys = ramp(1, g);
        let opts = Options {
            fixed_step: Some(1.0),
            event_substeps: substeps,
            ..Options::default()
        };
        let mut solver = Radau5::new(1, 1, opts).unwrap();
        let mut y = [0.0];
        let mut grid = OutputGrid::empty();
        let out = solver
            .integrate(&mut sys, 0.0, &mut y, 1.0, &mut grid, |_, _| {
                Control::Continue
            })
            .unwrap();
        match expect {
            None => assert!(
                out.event.is_none(),
                "substeps {substeps}: unexpected event {:?}",
                out.event
            ),
            Some(t) => {
                let ev = out.event.expect("event at the first root");
                assert!(
                    (ev.t - t).abs() < 1e-9,
                    "located at {} instead of {t}",
                    ev.t
                );
                assert!((y[0] - t).abs() < 1e-9);
            }
        }
    }
}

/// The oscillator `y1 = sin t` with the event `g = y1 - level` (`level` just below the
/// amplitude 1, a graze: `g > 0` only within about 0.045 of `t = π/2`), optionally declared
/// a component event.
struct Graze {
    inner: EvSys,
    level: f64,
    component: bool,
}

impl DaeSystem for Graze {
    fn n(&self) -> usize {
        2
    }
    fn n_diff(&self) -> usize {
        2
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        self.inner.residual(t, y, f)
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        self.inner.jacobian(t, y, jac)
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        g[0] = y[0] - self.level;
        Ok(())
    }
    fn event_components(&self, components: &mut [Option<usize>]) {
        if self.component {
            components[0] = Some(0);
        }
    }
}

/// Fixed steps of 0.5 put the graze strictly inside the step (1.5, 2.0]: the step-end
/// test misses it; the exact component test finds both crossings, at the roots of the
/// continuous extension, close to `asin(level)` and `π - asin(level)`.
#[test]
fn component_events_catch_a_graze_inside_one_step() {
    let level = 0.999;
    let run = |component: bool, substeps: usize| {
        let mut sys = Graze {
            inner: oscillator(1.0),
            level,
            component,
        };
        let opts = Options {
            fixed_step: Some(0.5),
            event_substeps: substeps,
            ..opts(1e-10, 1e-12)
        };
        let mut solver = Radau5::new(2, 2, opts).unwrap();
        let mut y = [0.0, 1.0];
        let mut grid = OutputGrid::empty();
        let mut t = 0.0;
        let mut times = Vec::new();
        while t < 3.0 {
            let out = solver
                .integrate(&mut sys, t, &mut y, 3.0, &mut grid, no_out)
                .unwrap();
            t = out.t;
            if let Some(ev) = out.event {
                times.push(ev.t);
            }
        }
        times
    };
    assert!(
        run(false, 1).is_empty(),
        "the step ends do not see the graze"
    );
    let times = run(true, 1);
    assert_eq!(times.len(), 2, "both crossings: {times:?}");
    let exact = [level.asin(), PI - level.asin()];
    for (t, e) in times.iter().zip(exact) {
        // Fixed steps of 0.5: the continuous extension (order 3) is accurate to ~1e-4
        // here, the crossing times (slope ~0.045) to a few 1e-3.
        assert!((t - e).abs() < 5e-3, "crossing at {t}, exact {e}");
    }
}
