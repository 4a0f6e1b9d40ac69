//! Tests of the restart helpers of the Radau IIA integrator: the rates of the algebraic
//! unknowns at a consistent point (`Radau5::algebraic_rates`) and the reuse of the
//! consistent solve's Jacobian by the next `integrate` call
//! (`Radau5::reuse_restart_jacobian`).

use dfl_numerics::radau5::*;
use nalgebra::DMatrix;

/// `y0' = -y0`, `0 = y1 - y0^2`: along the solution `y1' = 2 y0 y0' = -2 y0^2`.
struct Square;

impl DaeSystem for Square {
    fn n(&self) -> usize {
        2
    }
    fn n_diff(&self) -> usize {
        1
    }
    fn residual(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        f[0] = -y[0];
        f[1] = y[1] - y[0] * y[0];
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], j: &mut DMatrix<f64>) -> Result<(), SystemError> {
        j[(0, 0)] = -1.0;
        j[(1, 0)] = -2.0 * y[0];
        j[(1, 1)] = 1.0;
        Ok(())
    }
}

fn opts() -> Options {
    Options {
        rtol: 1e-8,
        atol: Tolerance::Scalar(1e-10),
        ..Options::default()
    }
}

#[test]
fn algebraic_rates_follow_the_index_one_formula() {
    let mut s = Radau5::new(2, 1, opts()).unwrap();
    let mut y = [2.0, 3.0];
    let mut rates = [f64::NAN];
    // Nothing solved yet: no Jacobian to use.
    assert!(!s.algebraic_rates(&mut Square, 0.0, &y, &mut rates).unwrap());
    assert!(rates[0].is_nan());
    s.solve_algebraic(&mut Square, 0.0, &mut y, &ConsistencyOptions::default())
        .unwrap();
    assert!((y[1] - 4.0).abs() < 1e-12);
    assert!(s.algebraic_rates(&mut Square, 0.0, &y, &mut rates).unwrap());
    // y1' = -2 y0^2 = -8 (the Jacobian's algebraic row does not depend on y1).
    assert!((rates[0] + 8.0).abs() < 1e-12, "rate {}", rates[0]);
    // A consistent start needs no Newton iteration and evaluates no Jacobian.
    s.solve_algebraic(&mut Square, 0.0, &mut y, &ConsistencyOptions::default())
        .unwrap();
    assert!(!s.algebraic_rates(&mut Square, 0.0, &y, &mut rates).unwrap());
    assert!(!s.reuse_restart_jacobian());
}

/// The same restart with and without the consistent solve's Jacobian: one Jacobian less,
/// the same solution to the tolerance.
#[test]
fn restart_reuses_the_consistent_solves_jacobian() {
    let run = |reuse: bool| {
        let mut s = Radau5::new(2, 1, opts()).unwrap();
        let mut y = [2.0, 3.0];
        s.solve_algebraic(&mut Square, 0.0, &mut y, &ConsistencyOptions::default())
            .unwrap();
        let before = s.stats().jacobian_evals;
        assert!(s.reuse_restart_jacobian());
        if !reuse {
            // Cleared by a consistent solve that evaluates nothing: the flag is one-shot
            // and tied to the last solve.
            s.solve_algebraic(&mut Square, 0.0, &mut y, &ConsistencyOptions::default())
                .unwrap();
        }
        let mut grid = OutputGrid::empty();
        s.integrate(&mut Square, 0.0, &mut y, 1.0, &mut grid, |_, _| {
            Control::Continue
        })
        .unwrap();
        (y, s.stats().jacobian_evals - before)
    };
    let (ya, ja) = run(false);
    let (yb, jb) = run(true);
    assert_eq!(jb + 1, ja, "Jacobians: {jb} with reuse, {ja} without");
    let e = (-1.0f64).exp();
    for (y, exact) in [(ya, [2.0 * e, 4.0 * e * e]), (yb, [2.0 * e, 4.0 * e * e])] {
        assert!(
            (y[0] - exact[0]).abs() < 1e-7 && (y[1] - exact[1]).abs() < 1e-7,
            "{y:?}"
        );
    }
    assert!((ya[0] - yb[0]).abs() < 1e-7);
}
