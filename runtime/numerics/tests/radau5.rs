//! Tests of the Radau IIA integrator against problems with known solutions.

use dfl_numerics::radau5::*;
use nalgebra::DMatrix;

/// A DAE defined by closures.
struct FnSys<R, J> {
    n: usize,
    nd: usize,
    r: R,
    j: J,
}

impl<R, J> DaeSystem for FnSys<R, J>
where
    R: FnMut(f64, &[f64], &mut [f64]),
    J: FnMut(f64, &[f64], &mut DMatrix<f64>),
{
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
}

fn sys<R, J>(n: usize, nd: usize, r: R, j: J) -> FnSys<R, J>
where
    R: FnMut(f64, &[f64], &mut [f64]),
    J: FnMut(f64, &[f64], &mut DMatrix<f64>),
{
    FnSys { n, nd, r, j }
}

/// Harmonic oscillator y1' = y2, y2' = −y1; y(0) = (1, 0) → (cos t, −sin t).
fn oscillator() -> impl DaeSystem {
    sys(
        2,
        2,
        |_, y, f| {
            f[0] = y[1];
            f[1] = -y[0];
        },
        |_, _, j| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = -1.0;
        },
    )
}

/// Index-1 DAE with a nonlinear algebraic equation coupled to the state:
/// y' = −y + z, 0 = z³ + z − (w³ + w), w = 2 cos t − sin t − y.
/// Exact: z = w, y = cos t + (y0 − 1) e^{−2t}.
fn dae1() -> impl DaeSystem {
    sys(
        2,
        1,
        |t, y, f| {
            let w = 2.0 * t.cos() - t.sin() - y[0];
            f[0] = -y[0] + y[1];
            f[1] = y[1].powi(3) + y[1] - (w * w * w + w);
        },
        |t, y, j| {
            let w = 2.0 * t.cos() - t.sin() - y[0];
            j[(0, 0)] = -1.0;
            j[(0, 1)] = 1.0;
            j[(1, 0)] = 3.0 * w * w + 1.0;
            j[(1, 1)] = 3.0 * y[1] * y[1] + 1.0;
        },
    )
}

fn dae1_exact(t: f64, y0: f64) -> (f64, f64) {
    let y = t.cos() + (y0 - 1.0) * (-2.0 * t).exp();
    (y, 2.0 * t.cos() - t.sin() - y)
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

fn fixed_step_error<S: DaeSystem>(
    s: &mut S,
    y0: &[f64],
    t_end: f64,
    steps: usize,
    exact: &[f64],
) -> Vec<f64> {
    let mut o = opts(1e-10, 1e-10);
    o.fixed_step = Some(t_end / steps as f64);
    o.newton_tol = Some(1e-5);
    o.newton_max_iter = 20;
    let mut r = Radau5::new(s.n(), s.n_diff(), o).unwrap();
    let mut y = y0.to_vec();
    let res = r
        .integrate(s, 0.0, &mut y, t_end, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(res.t, t_end);
    assert_eq!(r.stats().accepted, steps);
    y.iter().zip(exact).map(|(a, b)| (a - b).abs()).collect()
}

#[test]
fn order_five_fixed_step_oscillator() {
    let t_end: f64 = 4.0;
    let exact = [t_end.cos(), -t_end.sin()];
    let mut errs = Vec::new();
    for steps in [10, 20, 40] {
        let e = fixed_step_error(&mut oscillator(), &[1.0, 0.0], t_end, steps, &exact);
        errs.push(e[0].max(e[1]));
    }
    eprintln!("oscillator errors {errs:?}");
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (4.6..5.5).contains(&order),
            "order {order}, errors {errs:?}"
        );
    }
}

#[test]
fn order_five_fixed_step_dae_both_components() {
    let t_end = 2.0;
    let y0 = [0.3, 1.7];
    let (ye, ze) = dae1_exact(t_end, y0[0]);
    let mut ey = Vec::new();
    let mut ez = Vec::new();
    for steps in [16, 32, 64] {
        let e = fixed_step_error(&mut dae1(), &y0, t_end, steps, &[ye, ze]);
        ey.push(e[0]);
        ez.push(e[1]);
    }
    eprintln!("dae errors y {ey:?} z {ez:?}");
    for errs in [&ey, &ez] {
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > 4.5, "order {order}, errors {errs:?}");
        }
    }
}

#[test]
fn accuracy_follows_tolerance_nonlinear() {
    // Logistic y' = y(1 − y), y(0) = 0.1: y = 1 / (1 + 9 e^{−t}).
    let mut s = sys(
        1,
        1,
        |_, y, f| f[0] = y[0] * (1.0 - y[0]),
        |_, y, j| j[(0, 0)] = 1.0 - 2.0 * y[0],
    );
    let t_end: f64 = 10.0;
    let exact = 1.0 / (1.0 + 9.0 * (-t_end).exp());
    let mut prev = f64::INFINITY;
    for tol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let mut r = Radau5::new(1, 1, opts(tol, tol)).unwrap();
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
        move |t, y, f| f[0] = lam * (y[0] - t.sin()) + t.cos(),
        move |_, _, j| j[(0, 0)] = lam,
    );
    let mut r = Radau5::new(1, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [0.0];
    r.integrate(&mut s, 0.0, &mut y, 10.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert!((y[0] - 10f64.sin()).abs() < 1e-6);
    assert!(r.stats().accepted < 200, "{:?}", r.stats());
}

/// Van der Pol in Hairer–Wanner scaling: y1' = y2, y2' = ((1 − y1²) y2 − y1)/ε, ε = 1e-6.
fn van_der_pol() -> impl DaeSystem {
    let eps = 1e-6;
    sys(
        2,
        2,
        move |_, y, f| {
            f[0] = y[1];
            f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / eps;
        },
        move |_, y, j| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = (-2.0 * y[0] * y[1] - 1.0) / eps;
            j[(1, 1)] = (1.0 - y[0] * y[0]) / eps;
        },
    )
}

#[test]
fn stiff_van_der_pol() {
    let mut s = van_der_pol();
    let mut r = Radau5::new(2, 2, opts(1e-6, 1e-6)).unwrap();
    let mut y = [2.0, -0.66];
    r.integrate(&mut s, 0.0, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    // Reference values (Hairer & Wanner test set).
    assert!((y[0] - 1.706_167_732_170_483).abs() < 1e-4, "y1 = {}", y[0]);
    assert!((y[1] + 0.892_809_701_024_8).abs() < 1e-3, "y2 = {}", y[1]);
    let st = r.stats();
    assert!(st.accepted < 1500, "{st:?}");
    assert!(
        st.jacobian_evals < st.steps,
        "Jacobian reuse expected: {st:?}"
    );
}

#[test]
fn stiff_robertson_as_dae() {
    // y1' = −0.04 y1 + 1e4 y2 y3, y2' = 0.04 y1 − 1e4 y2 y3 − 3e7 y2², 0 = y1 + y2 + y3 − 1.
    let mut s = sys(
        3,
        2,
        |_, y, f| {
            f[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
            f[1] = 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] * y[1];
            f[2] = y[0] + y[1] + y[2] - 1.0;
        },
        |_, y, j| {
            j[(0, 0)] = -0.04;
            j[(0, 1)] = 1e4 * y[2];
            j[(0, 2)] = 1e4 * y[1];
            j[(1, 0)] = 0.04;
            j[(1, 1)] = -1e4 * y[2] - 6e7 * y[1];
            j[(1, 2)] = -1e4 * y[1];
            j[(2, 0)] = 1.0;
            j[(2, 1)] = 1.0;
            j[(2, 2)] = 1.0;
        },
    );
    let mut o = opts(1e-6, 1e-6);
    o.atol = Tolerance::PerComponent(vec![1e-8, 1e-12, 1e-8]);
    let mut r = Radau5::new(3, 2, o).unwrap();
    let mut y = [1.0, 0.0, 0.0];
    r.integrate(&mut s, 0.0, &mut y, 40.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let refv = [0.715_827_068_7e0, 0.918_553_476_4e-5, 0.284_163_745_7e0];
    for i in 0..3 {
        assert!(((y[i] - refv[i]) / refv[i]).abs() < 1e-4, "y{i} = {}", y[i]);
    }
    r.integrate(&mut s, 40.0, &mut y, 1e5, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-12);
    assert!(r.stats().accepted < 600, "{:?}", r.stats());
}

#[test]
fn index1_dae_algebraic_component_accurate() {
    let mut s = dae1();
    let mut r = Radau5::new(2, 1, opts(1e-7, 1e-7)).unwrap();
    // Inconsistent initial guess for z; make it consistent first.
    let mut y = [0.3, 5.0];
    let iters = r
        .solve_algebraic(&mut s, 0.0, &mut y, &ConsistencyOptions::default())
        .unwrap();
    assert!(iters > 0);
    assert!((y[1] - dae1_exact(0.0, 0.3).1).abs() < 1e-12);
    assert_eq!(y[0], 0.3);

    let mut grid = OutputGrid::uniform(0.0, 0.1, 10.0).unwrap();
    let mut max_ey: f64 = 0.0;
    let mut max_ez: f64 = 0.0;
    let mut count = 0;
    r.integrate(&mut s, 0.0, &mut y, 10.0, &mut grid, |t, v| {
        let (ye, ze) = dae1_exact(t, 0.3);
        max_ey = max_ey.max((v[0] - ye).abs());
        max_ez = max_ez.max((v[1] - ze).abs());
        count += 1;
        Control::Continue
    })
    .unwrap();
    assert_eq!(count, 101);
    assert!(max_ey < 1e-6, "y error {max_ey}");
    // Dense output of an algebraic component is the collocation polynomial
    // (order 3 between steps); it does not satisfy the constraint exactly.
    assert!(max_ez < 1e-5, "z error {max_ez}");
    // At step points the constraint holds and z is as accurate as y.
    let (ye, ze) = dae1_exact(10.0, 0.3);
    assert!((y[0] - ye).abs() < 1e-6 && (y[1] - ze).abs() < 1e-6);
}

#[test]
fn solve_algebraic_at_other_time() {
    let mut s = dae1();
    let mut r = Radau5::new(2, 1, Options::default()).unwrap();
    let mut y = [5.0, -3.0];
    r.solve_algebraic(&mut s, 1.0, &mut y, &ConsistencyOptions::default())
        .unwrap();
    assert_eq!(y[0], 5.0);
    assert!((y[1] - (2.0 * 1f64.cos() - 1f64.sin() - 5.0)).abs() < 1e-12);
}

#[test]
fn dense_output_accurate_without_shortening_steps() {
    let mut s = oscillator();
    let tol = 1e-8;
    let mut r = Radau5::new(2, 2, opts(tol, tol)).unwrap();
    let mut y = [1.0, 0.0];
    let mut grid = OutputGrid::uniform(0.0, 0.01, 10.0).unwrap();
    let mut max_err: f64 = 0.0;
    let mut times = Vec::new();
    r.integrate(&mut s, 0.0, &mut y, 10.0, &mut grid, |t, v| {
        max_err = max_err
            .max((v[0] - t.cos()).abs())
            .max((v[1] + t.sin()).abs());
        times.push(t);
        Control::Continue
    })
    .unwrap();
    assert_eq!(times.len(), 1001);
    assert_eq!(times.as_slice(), grid.points());
    assert!(max_err < 1e-6, "dense output error {max_err}");
    let st = r.stats();
    assert!(
        st.accepted < 150,
        "steps must not be shortened by the grid: {st:?}"
    );
    // Same step count without any output grid.
    let mut r2 = Radau5::new(2, 2, opts(tol, tol)).unwrap();
    let mut y2 = [1.0, 0.0];
    r2.integrate(&mut s, 0.0, &mut y2, 10.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(r2.stats().accepted, st.accepted);
    assert_eq!(y, y2);
}

#[test]
fn hits_t_end_exactly_and_reports_it() {
    let mut s = oscillator();
    let mut r = Radau5::new(2, 2, opts(1e-6, 1e-6)).unwrap();
    let t_end = 1.0 / 3.0 + 0.7;
    let mut y = [1.0, 0.0];
    let mut grid = OutputGrid::new(vec![0.5, t_end, t_end + 1.0]).unwrap();
    let mut seen = Vec::new();
    let res = r
        .integrate(&mut s, 0.0, &mut y, t_end, &mut grid, |t, v| {
            seen.push((t, v.to_vec()));
            Control::Continue
        })
        .unwrap();
    assert_eq!(res.t, t_end);
    assert!(!res.stopped);
    assert_eq!(seen.len(), 2);
    assert_eq!(seen[1].0, t_end);
    assert_eq!(seen[1].1, y.to_vec());
    assert_eq!(r.last_step().unwrap().1, t_end);
    assert_eq!(grid.remaining(), &[t_end + 1.0]);
}

/// Piecewise integration with switching: y' = −y + z, 0 = z − k with k
/// changing at t = 1 and t = 2.5. Each grid point is reported exactly once,
/// boundary points with the pre-switch state.
#[test]
fn piecewise_stages_report_each_grid_point_once() {
    let k = std::cell::Cell::new(1.0);
    let mut s = sys(
        2,
        1,
        |_, y, f| {
            f[0] = -y[0] + y[1];
            f[1] = y[1] - k.get();
        },
        |_, _, j| {
            j[(0, 0)] = -1.0;
            j[(0, 1)] = 1.0;
            j[(1, 1)] = 1.0;
        },
    );
    let mut r = Radau5::new(2, 1, opts(1e-8, 1e-8)).unwrap();
    let mut grid = OutputGrid::uniform(0.0, 0.25, 4.0).unwrap();
    let mut seen: Vec<(f64, f64, f64)> = Vec::new();
    let mut y = [0.0, 1.0];
    let stages = [(0.0, 1.0, 1.0), (1.0, 2.5, -1.0), (2.5, 4.0, 0.5)];
    for &(ta, tb, kv) in &stages {
        k.set(kv);
        r.solve_algebraic(&mut s, ta, &mut y, &ConsistencyOptions::default())
            .unwrap();
        let res = r
            .integrate(&mut s, ta, &mut y, tb, &mut grid, |t, v| {
                seen.push((t, v[0], v[1]));
                Control::Continue
            })
            .unwrap();
        assert_eq!(res.t, tb);
    }
    let times: Vec<f64> = seen.iter().map(|p| p.0).collect();
    assert_eq!(times.as_slice(), grid.points());
    assert!(grid.remaining().is_empty());
    // Boundary t = 1 belongs to stage 1 (z = 1), t = 1.25 to stage 2 (z = −1).
    let at = |t: f64| seen.iter().find(|p| p.0 == t).unwrap();
    assert!((at(1.0).2 - 1.0).abs() < 1e-12);
    assert!((at(1.25).2 + 1.0).abs() < 1e-12);
    assert!((at(2.5).2 + 1.0).abs() < 1e-12);
    assert!((at(2.75).2 - 0.5).abs() < 1e-12);
    // Exact differential component.
    let y1 = 1.0 - (-1f64).exp();
    let y25 = -1.0 + (y1 + 1.0) * (-1.5f64).exp();
    assert!((at(1.0).1 - y1).abs() < 1e-7);
    assert!((at(2.5).1 - y25).abs() < 1e-7);
}

#[test]
fn stop_callback_ends_early_with_dense_state() {
    let mut s = oscillator();
    let mut r = Radau5::new(2, 2, opts(1e-8, 1e-8)).unwrap();
    let mut y = [1.0, 0.0];
    let mut grid = OutputGrid::uniform(0.0, 0.1, 10.0).unwrap();
    let res = r
        .integrate(&mut s, 0.0, &mut y, 10.0, &mut grid, |t, _| {
            if t >= 1.25 {
                Control::Stop
            } else {
                Control::Continue
            }
        })
        .unwrap();
    assert!(res.stopped);
    assert!((res.t - 1.3).abs() < 1e-12);
    assert!((y[0] - res.t.cos()).abs() < 1e-6);
    assert!((y[1] + res.t.sin()).abs() < 1e-6);
}

#[test]
fn nan_from_system_is_error() {
    // NaN from t > 0.5 on.
    let mut s = sys(
        1,
        1,
        |t, y, f| f[0] = if t > 0.5 { f64::NAN } else { -y[0] },
        |_, _, j| j[(0, 0)] = -1.0,
    );
    let mut r = Radau5::new(1, 1, Options::default()).unwrap();
    let mut y = [1.0];
    let e = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    match e {
        IntegratorError::NonFinite { t, component, .. } => {
            assert!(t <= 0.5 && t > 0.4, "t = {t}");
            assert_eq!(component, 0);
        }
        other => panic!("unexpected {other:?}"),
    }

    // NaN in component 2 immediately.
    let mut s = sys(
        3,
        3,
        |_, y, f| {
            f[0] = -y[0];
            f[1] = -y[1];
            f[2] = f64::NAN;
        },
        |_, _, _| {},
    );
    let mut r = Radau5::new(3, 3, Options::default()).unwrap();
    let mut y = [1.0, 1.0, 1.0];
    let e = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert!(
        matches!(e, IntegratorError::NonFinite { t, component: 2, .. } if t == 0.0),
        "{e:?}"
    );

    // Infinite Jacobian entry.
    let mut s = sys(
        2,
        2,
        |_, y, f| {
            f[0] = -y[0];
            f[1] = -y[1];
        },
        |_, _, j| j[(1, 0)] = f64::INFINITY,
    );
    let mut r = Radau5::new(2, 2, Options::default()).unwrap();
    let mut y = [1.0, 1.0];
    let e = r
        .integrate(&mut s, 0.0, &mut y, 1.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert!(
        matches!(e, IntegratorError::NonFinite { component: 1, .. }),
        "{e:?}"
    );
}

#[test]
fn blow_up_is_error_not_panic() {
    // y' = y², y(0) = 1 blows up at t = 1.
    let mut s = sys(
        1,
        1,
        |_, y, f| f[0] = y[0] * y[0],
        |_, y, j| j[(0, 0)] = 2.0 * y[0],
    );
    let mut r = Radau5::new(1, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [1.0];
    let e = r
        .integrate(&mut s, 0.0, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    let t = match e {
        IntegratorError::StepSizeUnderflow { t, .. }
        | IntegratorError::TooManySteps { t, .. }
        | IntegratorError::NonFinite { t, .. }
        | IntegratorError::NewtonFailure { t, .. } => t,
        other => panic!("unexpected {other:?}"),
    };
    assert!(t > 0.99 && t < 1.01, "t = {t}");
    // The error message names time, step and component.
    assert!(e.to_string().contains("component 0"));
}

#[test]
fn too_many_steps() {
    let mut s = oscillator();
    let mut o = opts(1e-10, 1e-10);
    o.max_steps = 5;
    let mut r = Radau5::new(2, 2, o).unwrap();
    let mut y = [1.0, 0.0];
    let e = r
        .integrate(&mut s, 0.0, &mut y, 100.0, &mut OutputGrid::empty(), no_out)
        .unwrap_err();
    assert!(
        matches!(e, IntegratorError::TooManySteps { max_steps: 5, .. }),
        "{e:?}"
    );
}

#[test]
fn system_error_propagates() {
    struct Failing;
    impl DaeSystem for Failing {
        fn n(&self) -> usize {
            1
        }
        fn n_diff(&self) -> usize {
            1
        }
        fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
            if t > 0.2 {
                return Err(SystemError::new("table lookup out of range"));
            }
            f[0] = -y[0];
            Ok(())
        }
        fn jacobian(&mut self, _: f64, _: &[f64], j: &mut DMatrix<f64>) -> Result<(), SystemError> {
            j[(0, 0)] = -1.0;
            Ok(())
        }
    }
    let mut r = Radau5::new(1, 1, Options::default()).unwrap();
    let mut y = [1.0];
    let e = r
        .integrate(
            &mut Failing,
            0.0,
            &mut y,
            1.0,
            &mut OutputGrid::empty(),
            no_out,
        )
        .unwrap_err();
    assert!(matches!(e, IntegratorError::System { .. }), "{e:?}");
    assert!(e.to_string().contains("table lookup"));
}

#[test]
fn stats_are_counted() {
    let mut s = dae1();
    let mut r = Radau5::new(2, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y = [0.3, 1.7];
    r.integrate(&mut s, 0.0, &mut y, 5.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let st = r.stats();
    assert!(st.accepted > 5);
    assert_eq!(st.steps, st.accepted + st.rejected + st.newton_failures);
    assert!(st.newton_iters >= st.steps);
    assert!(st.rhs_evals >= 3 * st.newton_iters);
    assert!(st.jacobian_evals >= 1 && st.jacobian_evals <= st.steps);
    assert!(st.lu_factorizations >= 1 && st.lu_factorizations <= st.steps);
    r.reset_stats();
    assert_eq!(r.stats(), Stats::default());

    // Linear constant-coefficient problem: Newton converges in one iteration,
    // so the Jacobian is computed once per integrate call.
    let mut r = Radau5::new(2, 2, opts(1e-6, 1e-6)).unwrap();
    let mut y = [1.0, 0.0];
    r.integrate(
        &mut oscillator(),
        0.0,
        &mut y,
        20.0,
        &mut OutputGrid::empty(),
        no_out,
    )
    .unwrap();
    assert!(r.stats().jacobian_evals <= 2, "{:?}", r.stats());
}

#[test]
fn workspace_reuse_is_deterministic() {
    let mut s = dae1();
    let mut r = Radau5::new(2, 1, opts(1e-6, 1e-6)).unwrap();
    let mut y1 = [0.3, 1.7];
    r.integrate(&mut s, 0.0, &mut y1, 3.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let mut y2 = [0.3, 1.7];
    r.integrate(&mut s, 0.0, &mut y2, 3.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    assert_eq!(y1, y2);
}

#[test]
fn invalid_input_is_error() {
    assert!(matches!(
        Radau5::new(2, 3, Options::default()),
        Err(IntegratorError::InvalidInput(_))
    ));
    assert!(Radau5::new(2, 2, opts(-1.0, 1e-6)).is_err());
    let o = Options {
        atol: Tolerance::PerComponent(vec![1e-6]),
        ..Options::default()
    };
    assert!(Radau5::new(2, 2, o).is_err());
    assert!(OutputGrid::new(vec![0.0, 1.0, 1.0]).is_err());
    assert!(OutputGrid::new(vec![f64::NAN]).is_err());

    let mut r = Radau5::new(2, 2, Options::default()).unwrap();
    let mut s = oscillator();
    let g = &mut OutputGrid::empty();
    assert!(
        r.integrate(&mut s, 0.0, &mut [1.0], 1.0, g, no_out)
            .is_err()
    );
    assert!(
        r.integrate(&mut s, 1.0, &mut [1.0, 0.0], 0.0, g, no_out)
            .is_err()
    );
    assert!(
        r.integrate(&mut s, 0.0, &mut [f64::NAN, 0.0], 1.0, g, no_out)
            .is_err()
    );
    let mut d = dae1();
    assert!(
        r.integrate(&mut d, 0.0, &mut [1.0, 0.0], 1.0, g, no_out)
            .is_err()
    );
    // Zero-length interval reports a grid point at t0 and returns.
    let mut grid = OutputGrid::new(vec![0.0, 1.0]).unwrap();
    let mut n = 0;
    let res = r
        .integrate(&mut s, 0.0, &mut [1.0, 0.0], 0.0, &mut grid, |_, _| {
            n += 1;
            Control::Continue
        })
        .unwrap();
    assert_eq!((res.t, n), (0.0, 1));
}

#[test]
fn algebraic_excluded_from_error_norm_still_accurate() {
    let mut s = dae1();
    let mut o = opts(1e-7, 1e-7);
    o.algebraic_in_error = false;
    let mut r = Radau5::new(2, 1, o).unwrap();
    let mut y = [0.3, 1.7];
    r.integrate(&mut s, 0.0, &mut y, 5.0, &mut OutputGrid::empty(), no_out)
        .unwrap();
    let (ye, ze) = dae1_exact(5.0, 0.3);
    assert!((y[0] - ye).abs() < 1e-6 && (y[1] - ze).abs() < 1e-6);
}

#[test]
fn stale_lu_band_keeps_accuracy_with_fewer_factorizations() {
    // Van der Pol (stiff) with the LU kept for steps within [0.5, 2] of its own and a
    // lenient Jacobian reuse: same reference values, fewer LU factorizations.
    let run = |stale: (f64, f64)| {
        let mut s = van_der_pol();
        let o = Options {
            lu_stale_band: stale,
            jacobian_reuse_theta: 0.1,
            ..opts(1e-6, 1e-6)
        };
        let mut r = Radau5::new(2, 2, o).unwrap();
        let mut y = [2.0, -0.66];
        r.integrate(&mut s, 0.0, &mut y, 2.0, &mut OutputGrid::empty(), no_out)
            .unwrap();
        (y, r.stats())
    };
    let (y0, st0) = run((1.0, 1.0));
    let (y1, st1) = run((0.5, 2.0));
    for y in [y0, y1] {
        assert!((y[0] - 1.706_167_732_170_483).abs() < 1e-4, "y1 = {}", y[0]);
        assert!((y[1] + 0.892_809_701_024_8).abs() < 1e-3, "y2 = {}", y[1]);
    }
    assert!(
        st1.lu_factorizations < st0.lu_factorizations,
        "stale band: {st1:?}\nexact LU: {st0:?}"
    );
    // A slow contraction with matrices of another step size refactors them before it
    // evaluates the Jacobian again: within 10 % of the Jacobians with exact matrices
    // (evaluating one at every slow contraction with stale matrices takes half again as
    // many here, 109 against 71).
    assert!(
        10 * st1.jacobian_evals <= 11 * st0.jacobian_evals,
        "stale band: {st1:?}\nexact LU: {st0:?}"
    );
}

#[test]
fn stale_lu_band_is_validated() {
    for band in [(0.0, 1.0), (1.1, 2.0), (0.5, 0.9), (0.5, f64::INFINITY)] {
        let o = Options {
            lu_stale_band: band,
            ..opts(1e-6, 1e-6)
        };
        assert!(Radau5::new(1, 1, o).is_err(), "{band:?} accepted");
    }
}

#[test]
fn huge_uniform_grid_is_an_input_error() {
    // Not an allocation failure (a panic): more than MAX_UNIFORM_POINTS points.
    let e = OutputGrid::uniform(0.0, 1e-300, 1.0).unwrap_err();
    assert!(
        matches!(e, IntegratorError::InvalidInput(ref m) if m.contains("points")),
        "{e}"
    );
    assert!(OutputGrid::uniform(0.0, 0.01, 5.0).is_ok());
}
