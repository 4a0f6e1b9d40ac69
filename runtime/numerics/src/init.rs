//! Consistent initialization, shared by every method: Newton on the algebraic rows
//! `F_alg(t, y) = 0` in the algebraic unknowns over the [`LinearSolver`] (dense, or
//! sparse for a system with a Jacobian pattern), and the algebraic rates at a
//! consistent point.

use crate::linsolve::{JacobianError, LinearSolver};
use crate::problem::{ConsistencyOptions, DaeSystem, IntegratorError, Stats};

/// `J` at `(t, y)` into `lin` (counted in `stats`); `h` is the step size the errors
/// name.
pub(crate) fn jacobian<S: DaeSystem + ?Sized>(
    lin: &mut LinearSolver,
    stats: &mut Stats,
    sys: &mut S,
    t: f64,
    y: &[f64],
    h: f64,
) -> Result<(), IntegratorError> {
    stats.jacobian_evals += 1;
    match lin.jacobian(sys, t, y) {
        Ok(()) => Ok(()),
        Err(JacobianError::System(source)) => Err(IntegratorError::System { t, h, source }),
        Err(JacobianError::NonFinite(component)) => {
            Err(IntegratorError::NonFinite { t, h, component })
        }
    }
}

/// `f = F(t, y)`, counted in `stats`; a non-finite value is an error (`h` is the step
/// size the errors name).
pub(crate) fn residual<S: DaeSystem + ?Sized>(
    sys: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    f: &mut [f64],
    h: f64,
) -> Result<(), IntegratorError> {
    sys.residual(t, y, f)
        .map_err(|source| IntegratorError::System { t, h, source })?;
    stats.rhs_evals += 1;
    if let Some(i) = f.iter().position(|v| !v.is_finite()) {
        return Err(IntegratorError::NonFinite { t, h, component: i });
    }
    Ok(())
}

/// The system and `y` fit a workspace of `n` unknowns, `nd` differential.
pub(crate) fn check_shape<S: DaeSystem + ?Sized>(
    sys: &S,
    n: usize,
    nd: usize,
    y: &[f64],
) -> Result<(), IntegratorError> {
    if sys.n() != n || sys.n_diff() != nd {
        return Err(IntegratorError::InvalidInput(format!(
            "system has n = {}, n_diff = {}, workspace has n = {n}, n_diff = {nd}",
            sys.n(),
            sys.n_diff(),
        )));
    }
    if y.len() != n {
        return Err(IntegratorError::InvalidInput(format!(
            "y has length {}, expected {n}",
            y.len()
        )));
    }
    Ok(())
}

/// Every component of `y` (at time `t`) is finite.
pub(crate) fn check_finite(t: f64, y: &[f64]) -> Result<(), IntegratorError> {
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(IntegratorError::NonFinite {
            t,
            h: 0.0,
            component: i,
        });
    }
    Ok(())
}

/// Make the algebraic components of `y` consistent at time `t`: Newton on
/// `F_alg(t, y_diff, y_alg) = 0` in the algebraic unknowns, with the algebraic rows and
/// columns of the analytic Jacobian factored by `lin` (the differential components are
/// left unchanged; `tmp`, length `n`, is scratch). Converged when `max |F_alg| ≤
/// residual_tol` or the last update is within `step_tol`. The number of Newton
/// iterations. Afterwards `lin` holds the Jacobian and the algebraic LU of the last
/// iterate ([`LinearSolver::algebraic_current`]), which [`algebraic_rates`] uses.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_algebraic<S: DaeSystem + ?Sized>(
    lin: &mut LinearSolver,
    stats: &mut Stats,
    sys: &mut S,
    t: f64,
    y: &mut [f64],
    opts: &ConsistencyOptions,
    tmp: &mut [f64],
) -> Result<usize, IntegratorError> {
    let (n, nd) = (lin.n(), lin.n_diff());
    check_shape(sys, n, nd, y)?;
    check_finite(t, y)?;
    if nd == n {
        return Ok(0);
    }
    lin.prepare(sys).map_err(IntegratorError::InvalidInput)?;
    lin.algebraic_current = false;
    let sys_err = |source| IntegratorError::System { t, h: 0.0, source };
    let mut step_converged = false;
    for iter in 0..=opts.max_iter {
        sys.residual(t, y, tmp).map_err(sys_err)?;
        stats.rhs_evals += 1;
        if let Some(i) = tmp.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t,
                h: 0.0,
                component: i,
            });
        }
        let (mut rmax, mut worst) = (0.0, nd);
        for (i, v) in tmp.iter().enumerate().skip(nd) {
            if v.abs() > rmax {
                rmax = v.abs();
                worst = i;
            }
        }
        if rmax <= opts.residual_tol || step_converged {
            return Ok(iter);
        }
        if iter == opts.max_iter {
            return Err(IntegratorError::ConsistencyFailure {
                t,
                component: worst,
                residual: rmax,
            });
        }
        jacobian(lin, stats, sys, t, y, 0.0)?;
        stats.lu_factorizations += 1;
        lin.factor_algebraic()
            .map_err(|component| IntegratorError::SingularMatrix {
                t,
                h: 0.0,
                component,
            })?;
        lin.solve_algebraic(tmp);
        step_converged = true;
        for (yi, &d) in y[nd..].iter_mut().zip(&tmp[nd..]) {
            *yi -= d;
            if d.abs() > opts.step_tol * (1.0 + yi.abs()) {
                step_converged = false;
            }
        }
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t,
                h: 0.0,
                component: i,
            });
        }
    }
    unreachable!("loop returns at iter == max_iter")
}

/// The rates of the algebraic unknowns of an index-1 DAE along the solution,
/// `y_a' = -(∂F_a/∂y_a)^{-1} ((∂F_a/∂y_d) y_d' + ∂F_a/∂t)`, from the differential rates
/// `y_d' = fy[..nd]`, the Jacobian and algebraic LU held by `lin` and, when the system
/// depends on `t`, `dfdt = ∂F/∂t`. Written into `out[nd..]` (`out.len() == n`; `out[..nd]`
/// is scratch).
pub(crate) fn algebraic_rates(
    lin: &mut LinearSolver,
    fy: &[f64],
    dfdt: Option<&[f64]>,
    out: &mut [f64],
) {
    let nd = lin.n_diff();
    lin.mul_alg_diff(fy, out);
    if let Some(d) = dfdt {
        for (o, &v) in out.iter_mut().zip(d).skip(nd) {
            *o += v;
        }
    }
    lin.solve_algebraic(out);
    for o in out.iter_mut().skip(nd) {
        *o = -*o;
    }
}
