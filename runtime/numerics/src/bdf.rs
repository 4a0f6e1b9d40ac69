//! Variable-step, variable-order (1–5) backward differentiation formulas for
//! semi-explicit index-1 DAEs `M y' = F(t, y)`, `M = diag(1, …, 1, 0, …, 0)`: the problem
//! class, the [`DaeSystem`] trait, [`Options`], [`OutputGrid`], [`Control`], [`Stats`](crate::problem::Stats)
//! and [`EventInfo`](crate::problem::EventInfo) semantics of [`crate::problem`] (read its module docs: output grids
//! across piecewise calls, events, consistent restarts). Each `integrate` call restarts
//! the method at order 1 (a call boundary is where the caller switches the system).
//!
//! # Method
//!
//! The quasi-constant step size numerical differentiation formulas (NDF, orders 1–5;
//! order 5 is BDF5) of L. F. Shampine and M. W. Reichelt, *The MATLAB ODE Suite*, SIAM
//! J. Sci. Comput. 18, 1 (1997), Sect. 2 (the method of MATLAB's `ode15s`, which
//! solves index-1 DAEs through a singular mass matrix the same way), in the
//! backward-difference form of `scipy.integrate.BDF` (`scipy/integrate/_ivp/bdf.py`):
//! the history is the array of modified divided differences `D_0 = y_n, D_j = ∇^j y_n`
//! at the current step `h`; a step size change by `ρ` rescales it with the matrices `R(ρ)
//! U` (`compute_R`, `change_D` there; Shampine & Reichelt eq. (2.5) ff.). With `γ_k =
//! Σ_{j≤k} 1/j`, `α_k = (1 − κ_k) γ_k` and the NDF constants `κ = (0, −0.1850, −1/9,
//! −0.0823, −0.0415, 0)` (Shampine & Reichelt, Table 1), a step of order `k` solves for
//! the correction `d = y_{n+1} − y⁽⁰⁾`, `y⁽⁰⁾ = Σ_{j≤k} D_j`:
//!
//! ```text
//! M (d + ψ) − c F(t_{n+1}, y⁽⁰⁾ + d) = 0,   c = h / α_k,   ψ = Σ_{1≤j≤k} γ_j D_j / α_k
//! ```
//!
//! by a simplified Newton iteration with `M − c J` (factored as `M/c − J` by the same
//! linear solver as Radau IIA's real matrix: dense with singleton rows eliminated, or
//! faer's sparse LU), the exact Jacobian `J = ∂F/∂y`. The local error estimate is
//! `(κ_k γ_k + 1/(k+1)) d`, in the RMS norm with weights `atol_i + rtol·max(|y_n,i|,
//! |y_{n+1},i|)` (algebraic components included unless [`Options::algebraic_in_error`]
//! is false).
//!
//! # Reuse, convergence test, step and order selection
//!
//! * The Jacobian is kept across steps and re-evaluated (at the predictor) only when
//!   the Newton iteration fails with a Jacobian from an earlier step (scipy, CVODE); a
//!   failure with a current one halves the step.
//! * The LU of `M/c − J` is kept while `c` stays within 30 % of the `c` it was built
//!   for (CVODE's `DGMAX`); with a stale `c` the Newton correction is scaled by `2c/(c
//!   + c_LU)` (CVODE's `2/(1 + γ̄)`, A. C. Hindmarsh et al., *SUNDIALS*, ACM TOMS 31,
//!   363 (2005), and the CVODE guide, Sect. 2.1). A failure with a stale LU refactors
//!   at the current `c` first.
//! * Convergence test in the error-test norm (the form of CVODE's test, Hindmarsh et
//!   al. Sect. 2.1): the iteration stops when the last correction, scaled by the error
//!   constant, `C_k ‖Δ‖`, is at most [`NEWTON_ERROR_FRACTION`] of the error tolerance
//!   (for a contracting iteration the remaining Newton error is smaller). A good
//!   predictor thus costs one residual and one solve. CVODE multiplies by `min(1, ρ)`
//!   with a convergence rate `ρ` remembered from earlier steps or measured in this
//!   solve; both let the index-1 test DAE's algebraic component through inconsistent by
//!   more than the tolerance here (the next corrections then do not shrink with `h`: a
//!   step-size underflow), so neither is used. At most [`NEWTON_MAX_ITER`] iterations
//!   (scipy's `NEWTON_MAXITER`); divergence (`ρ ≥ 1`, or a rate too slow to converge in
//!   the remaining iterations) fails early. [`Options::newton_tol`], when set,
//!   replaces the fraction.
//! * Step size and order as scipy (Shampine & Reichelt Sect. 2.3): after `k + 1` steps of
//!   the same size, the error estimates of orders `k − 1`, `k`, `k + 1` (from `D_k`, `d`
//!   and `D_{k+2}`) each propose a step `err_q^{−1/(q+1)}`; the largest wins, times the
//!   safety factor `safety · (2 N + 1)/(2 N + n_iter)`, capped at [`Options::fac_max`]
//!   and [`Options::h_max`]. A rejected step shrinks by `max(fac_min, safety ·
//!   err^{−1/(k+1)})` at the same order. [`Options::predictive_controller`], the Radau
//!   Newton options (`newton_max_iter`, `jacobian_reuse_theta`, `lu_reuse_band`,
//!   `lu_stale_band`) do not apply.
//! * [`Options::fixed_step`] (reference and test runs): every converged step is accepted
//!   at the fixed size and the order stays 1 (backward Euler), since order selection
//!   needs the error estimates; [`Bdf::set_max_order`] caps the order of adaptive runs.
//! * Start (each call): order 1, `D_1 = h y'(t_0)` with the differential rates from `F`
//!   and the algebraic rates `z' = −F_z⁻¹ (F_x x' + ∂F_z/∂t)` from the Jacobian (so the
//!   first predictor is first-order accurate in every component); the initial step as
//!   in Radau5 ([`Options::h0`], [`Options::auto_h0`] with the order-1 exponent 1/2).
//!
//! # Dense output and events
//!
//! The interpolating polynomial of the accepted step (scipy's `BdfDenseOutput`): with
//! `D` after the step and `h` the step size, `y(t) = D_0 + Σ_{1≤j≤k} D_j Π_{m<j} (t −
//! t_{n+1} + m h)/((m + 1) h)`, degree `k ≤ 5` in every component, through the last `k +
//! 1` solution points. Output points and events use it. A component event is tested at
//! the roots of the polynomial's derivative inside the step (between which it is
//! monotone), found by recursive splitting at the roots of the higher derivatives and
//! bisection, so every sign change inside the step is seen; general events through
//! event tracker as with Rodas5P.
//!
//! The step loop performs no heap allocation (all buffers are sized at construction or
//! at the start of each `integrate` call).

use crate::init::{self, jacobian as jacobian_at};
use crate::method::Core;
pub use crate::method::Stepper;
use crate::output::Accepted;
use crate::problem::{
    ConsistencyOptions, Control, DaeSystem, IntegratorError, Options, Outcome, OutputGrid, UROUND,
};
use crate::start;
use crate::timing::{Part, tick};

/// Highest order.
pub const MAX_ORDER: usize = 5;
/// Newton iterations per attempt (scipy's `NEWTON_MAXITER`).
pub const NEWTON_MAX_ITER: usize = 4;
/// Newton error bound as a fraction of the error-test tolerance (CVODE's default
/// `nlscoef`).
pub const NEWTON_ERROR_FRACTION: f64 = 0.1;
/// A factorization is reused while `c / c_LU` stays within this relative distance of 1
/// (CVODE's `DGMAX`).
const LU_C_BAND: f64 = 0.3;

/// The NDF constants `κ_k` (Shampine & Reichelt 1997, Table 1; scipy's `kappa`).
const KAPPA: [f64; MAX_ORDER + 1] = [0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];

/// `γ_k = Σ_{j≤k} 1/j`.
const GAMMA: [f64; MAX_ORDER + 1] = {
    let mut g = [0.0; MAX_ORDER + 1];
    let mut k = 1;
    while k <= MAX_ORDER {
        g[k] = g[k - 1] + 1.0 / k as f64;
        k += 1;
    }
    g
};

/// `α_k = (1 − κ_k) γ_k`.
const ALPHA: [f64; MAX_ORDER + 1] = {
    let mut a = [0.0; MAX_ORDER + 1];
    let mut k = 0;
    while k <= MAX_ORDER {
        a[k] = (1.0 - KAPPA[k]) * GAMMA[k];
        k += 1;
    }
    a
};

/// Error constants `κ_k γ_k + 1/(k + 1)` (index up to `MAX_ORDER + 1` for the order-up
/// estimate; `κ_6 = 0`).
const ERROR_CONST: [f64; MAX_ORDER + 2] = {
    let mut e = [0.0; MAX_ORDER + 2];
    let mut k = 0;
    while k <= MAX_ORDER + 1 {
        let kg = if k <= MAX_ORDER {
            KAPPA[k] * GAMMA[k]
        } else {
            0.0
        };
        e[k] = kg + 1.0 / (k as f64 + 1.0);
        k += 1;
    }
    e
};

/// Rows of the difference array: `D_0 … D_{MAX_ORDER + 2}`.
const ND: usize = MAX_ORDER + 3;

/// scipy's `compute_R(order, factor)`: `R[i][j] = Π_{l≤i} M[l][j]` with `M[0][·] = 1`,
/// `M[i][j] = (i − 1 − ρ j)/i` for `i, j ≥ 1`, `M[i][0] = 0` for `i ≥ 1`.
#[allow(clippy::needless_range_loop)] // the matrix recurrence reads best indexed
fn compute_r(order: usize, factor: f64) -> [[f64; MAX_ORDER + 1]; MAX_ORDER + 1] {
    let mut r = [[0.0; MAX_ORDER + 1]; MAX_ORDER + 1];
    for v in r[0].iter_mut().take(order + 1) {
        *v = 1.0;
    }
    for i in 1..=order {
        for j in 1..=order {
            let m = (i as f64 - 1.0 - factor * j as f64) / i as f64;
            r[i][j] = r[i - 1][j] * m;
        }
    }
    r
}

/// Rescale the differences `D_0..=D_order` (rows of `n` in `d`) from step `h` to `ρ h`
/// (scipy's `change_D`: `D ← (R(ρ) U)ᵀ D` with `U = R(1)`); `tmp` holds `(order + 1) n`.
fn change_d(d: &mut [f64], n: usize, order: usize, factor: f64, tmp: &mut [f64]) {
    if factor == 1.0 {
        return;
    }
    let r = compute_r(order, factor);
    let u = compute_r(order, 1.0);
    let mut ru = [[0.0; MAX_ORDER + 1]; MAX_ORDER + 1];
    for i in 0..=order {
        for j in 0..=order {
            ru[i][j] = (0..=order).map(|l| r[i][l] * u[l][j]).sum();
        }
    }
    let rows = order + 1;
    let tmp = &mut tmp[..rows * n];
    tmp.fill(0.0);
    for (i, out) in tmp.chunks_exact_mut(n).enumerate() {
        for (k, dk) in d.chunks_exact(n).take(rows).enumerate() {
            let w = ru[k][i];
            if w != 0.0 {
                for (o, &v) in out.iter_mut().zip(dk) {
                    *o += w * v;
                }
            }
        }
    }
    d[..rows * n].copy_from_slice(tmp);
}

/// The interpolating polynomial at `t` (module docs): `dd` holds `D_0..=D_order` of the
/// step ending at `x` of size `h`.
fn dense_eval(dd: &[f64], n: usize, order: usize, x: f64, h: f64, t: f64, out: &mut [f64]) {
    out.copy_from_slice(&dd[..n]);
    let mut p = 1.0;
    for j in 1..=order {
        let m = (j - 1) as f64;
        p *= (t - x + m * h) / ((m + 1.0) * h);
        for (o, &v) in out.iter_mut().zip(&dd[j * n..(j + 1) * n]) {
            *o += p * v;
        }
    }
}

/// Roots in `(0, 1)` of the polynomial `Σ c_i u^i` (degree `c.len() − 1 ≤ 7`) into
/// `out`, ascending; their number. `(0, 1)` is cut at the roots of the derivative
/// (recursively) into pieces on which the polynomial is monotone, each piece with a sign
/// change bisected to rounding level.
fn roots_in_unit(c: &[f64], out: &mut [f64; 8]) -> usize {
    let deg = c.len().saturating_sub(1);
    if deg == 0 {
        return 0;
    }
    if deg == 1 {
        if c[1] != 0.0 {
            let r = -c[0] / c[1];
            if r.is_finite() && r > 0.0 && r < 1.0 {
                out[0] = r;
                return 1;
            }
        }
        return 0;
    }
    let mut dc = [0.0; 8];
    for i in 1..=deg {
        dc[i - 1] = i as f64 * c[i];
    }
    let mut cuts_in = [0.0; 8];
    let nc = roots_in_unit(&dc[..deg], &mut cuts_in);
    let mut cuts = [0.0; 10];
    cuts[1..=nc].copy_from_slice(&cuts_in[..nc]);
    cuts[nc + 1] = 1.0;
    let p = |u: f64| c.iter().rev().fold(0.0, |acc, &ci| acc * u + ci);
    let mut count = 0;
    for w in cuts[..nc + 2].windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (p(a), p(b));
        if fa == 0.0 {
            if a > 0.0 && count < 8 {
                out[count] = a;
                count += 1;
            }
            continue;
        }
        if fb == 0.0 || (fa > 0.0) == (fb > 0.0) {
            continue;
        }
        let pos = fa > 0.0;
        for _ in 0..64 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            let fm = p(m);
            if fm == 0.0 {
                a = m;
                b = m;
                break;
            }
            if (fm > 0.0) == pos {
                a = m;
            } else {
                b = m;
            }
        }
        if count < 8 {
            out[count] = 0.5 * (a + b);
            count += 1;
        }
    }
    count
}

/// Variable-order BDF (NDF) integrator workspace for systems of a fixed size (create
/// once, reuse for any number of [`Bdf::integrate`] calls; each call restarts the method
/// at order 1). Its counters ([`Stepper::stats`]): `lu_factorizations` counts each
/// factorization of `M/c − J` and of the algebraic block.
#[derive(Debug, Clone)]
pub struct Bdf {
    n: usize,
    n_diff: usize,
    /// Options, counters, linear solver, events and step proposals ([`Core`]).
    pub(crate) core: Core,
    max_order: usize,
    /// Differences `D_0..D_{MAX_ORDER+2}`, row `j` at `d[j n..(j + 1) n]`.
    d: Vec<f64>,
    dtmp: Vec<f64>,
    /// `D_0..=D_k` of the last accepted step (its dense output).
    dd: Vec<f64>,
    dense_order: usize,
    /// Predictor, `ψ`, Newton iterate, accumulated correction, residual / solve buffer.
    y_pred: Vec<f64>,
    psi: Vec<f64>,
    y_new: Vec<f64>,
    corr: Vec<f64>,
    rhs: Vec<f64>,
    fy: Vec<f64>,
    dfdt: Vec<f64>,
    scal: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    /// Last accepted step `[x - hold, x]`.
    x: f64,
    hold: f64,
    dense_valid: bool,
    worst: usize,
}

/// The step loop's state during one [`Bdf::integrate`] call.
struct Loop {
    t_end: f64,
    hmax: f64,
    n_err: usize,
    x: f64,
    h: f64,
    order: usize,
    n_equal: usize,
    last: bool,
    /// The Jacobian was evaluated during the current step attempt (or at the start).
    jac_current: bool,
    /// `c` of the current factorization (`None`: none valid).
    c_lu: Option<f64>,
    nsing: usize,
    nonfinite_count: usize,
    nsteps: usize,
    newton_tol: f64,
}

/// How [`Bdf::integrate`] starts: done at once, or with the loop's state.
enum Start {
    Done(Outcome),
    Run(Loop),
}

/// The result of one Newton solve.
enum Newton {
    Converged(usize),
    /// Divergence, too slow, or iteration limit.
    Failed,
    /// A residual or iterate not finite (component).
    NonFinite(usize),
}

impl Bdf {
    /// Workspace for systems with `n` unknowns of which the first `n_diff` are
    /// differential.
    pub fn new(n: usize, n_diff: usize, opts: Options) -> Result<Self, IntegratorError> {
        if n == 0 || n_diff > n {
            return Err(IntegratorError::InvalidInput(format!(
                "need n > 0 and n_diff <= n (n = {n}, n_diff = {n_diff})"
            )));
        }
        let mut s = Self {
            n,
            n_diff,
            core: Core::new(n, n_diff),
            max_order: MAX_ORDER,
            d: vec![0.0; ND * n],
            dtmp: vec![0.0; (MAX_ORDER + 1) * n],
            dd: vec![0.0; (MAX_ORDER + 1) * n],
            dense_order: 0,
            y_pred: vec![0.0; n],
            psi: vec![0.0; n],
            y_new: vec![0.0; n],
            corr: vec![0.0; n],
            rhs: vec![0.0; n],
            fy: vec![0.0; n],
            dfdt: vec![0.0; n],
            scal: vec![1.0; n],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            x: 0.0,
            hold: 0.0,
            dense_valid: false,
            worst: 0,
        };
        s.set_options(opts)?;
        Ok(s)
    }

    /// Replace the options (validated as for every method).
    pub fn set_options(&mut self, opts: Options) -> Result<(), IntegratorError> {
        self.core.set_options(opts)
    }

    /// Cap the order (1..=[`MAX_ORDER`], default [`MAX_ORDER`]); with 1 the method is
    /// the backward Euler method with the order-1 NDF error estimate.
    pub fn set_max_order(&mut self, k: usize) -> Result<(), IntegratorError> {
        if !(1..=MAX_ORDER).contains(&k) {
            return Err(IntegratorError::InvalidInput(format!(
                "BDF order must be in 1..={MAX_ORDER}, got {k}"
            )));
        }
        self.max_order = k;
        Ok(())
    }

    /// Interval of the last accepted step, on which [`Bdf::dense_output`] is valid.
    pub fn last_step(&self) -> Option<(f64, f64)> {
        self.dense_valid.then_some((self.x - self.hold, self.x))
    }

    /// The interpolating polynomial of the last accepted step at `t` (false, `out`
    /// untouched, if no step was taken or `out.len() != n`).
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> bool {
        if !self.dense_valid || out.len() != self.n {
            return false;
        }
        dense_eval(
            &self.dd,
            self.n,
            self.dense_order,
            self.x,
            self.hold,
            t,
            out,
        );
        true
    }

    /// Order of the last accepted step (0 before any).
    pub fn last_order(&self) -> usize {
        if self.dense_valid {
            self.dense_order
        } else {
            0
        }
    }

    /// Make the algebraic components of `y` consistent at `t`: the shared Newton
    /// iteration of `init` (dense or sparse by the system), as for every method.
    pub fn solve_algebraic<Y: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        t: f64,
        y: &mut [f64],
        opts: &ConsistencyOptions,
    ) -> Result<usize, IntegratorError> {
        init::solve_algebraic(
            &mut self.core.lin,
            &mut self.core.stats,
            sys,
            t,
            y,
            opts,
            &mut self.tmp,
        )
    }

    /// Integrate from `t0` to exactly `t_end` (`t_end >= t0`): the contract of
    /// [`crate::problem`] (output points, stops, events, the state
    /// returned in `y`).
    #[allow(clippy::needless_range_loop)] // component loops over several buffers
    pub fn integrate<Y, O>(
        &mut self,
        sys: &mut Y,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        grid: &mut OutputGrid,
        mut out: O,
    ) -> Result<Outcome, IntegratorError>
    where
        Y: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        let mut st = match self.start(sys, t0, y, t_end, grid, &mut out)? {
            Start::Done(outcome) => return Ok(outcome),
            Start::Run(st) => st,
        };
        let n = self.n;
        loop {
            self.count_step(&mut st)?;
            // Land on t_end exactly.
            if st.x + st.h * 1.0001 >= st.t_end {
                let factor = (st.t_end - st.x) / st.h;
                self.rescale(&mut st, factor);
                st.last = true;
            }
            let (x, h, k) = (st.x, st.h, st.order);
            let t_new = if st.last { st.t_end } else { x + h };
            // Predictor and ψ.
            let alpha = ALPHA[k];
            for i in 0..n {
                let mut p = self.d[i];
                let mut s = 0.0;
                for j in 1..=k {
                    let v = self.d[j * n + i];
                    p += v;
                    s += GAMMA[j] * v;
                }
                self.y_pred[i] = p;
                self.psi[i] = s / alpha;
                self.scal[i] = self.core.atol[i] + self.core.opts.rtol * p.abs();
            }
            let c = h / alpha;
            let outcome = loop {
                // A factorization for this c (kept while within the band).
                let fresh = match st.c_lu {
                    Some(cl) => (c / cl - 1.0).abs() > LU_C_BAND,
                    None => true,
                };
                if fresh {
                    self.core.stats.lu_factorizations += 1;
                    let factored = self.core.lin.factor_real(1.0 / c);
                    if let Err(comp) = factored {
                        st.c_lu = None;
                        if !st.jac_current {
                            jacobian_at(
                                &mut self.core.lin,
                                &mut self.core.stats,
                                sys,
                                t_new,
                                &self.y_pred,
                                h,
                            )?;
                            st.jac_current = true;
                            continue;
                        }
                        break Err(comp);
                    }
                    st.c_lu = Some(c);
                }
                let c_lu = st.c_lu.expect("factored above");
                match self.newton(sys, t_new, c, c_lu, k, &mut st)? {
                    Newton::Converged(it) => break Ok(it),
                    r => {
                        if let Newton::NonFinite(i) = r {
                            self.worst = i;
                            st.nonfinite_count += 1;
                            if st.nonfinite_count > self.core.opts.max_nonfinite_retries
                                || self.core.opts.fixed_step.is_some()
                            {
                                return Err(IntegratorError::NonFinite {
                                    t: x,
                                    h,
                                    component: i,
                                });
                            }
                        }
                        if c_lu != c {
                            // Stale factorization: refactor at this c first.
                            st.c_lu = None;
                            continue;
                        }
                        if !st.jac_current {
                            jacobian_at(
                                &mut self.core.lin,
                                &mut self.core.stats,
                                sys,
                                t_new,
                                &self.y_pred,
                                h,
                            )?;
                            st.jac_current = true;
                            st.c_lu = None;
                            continue;
                        }
                        break Err(usize::MAX);
                    }
                }
            };
            let n_iter = match outcome {
                Ok(it) => it,
                Err(comp) => {
                    if comp == usize::MAX {
                        self.core.stats.newton_failures += 1;
                        if self.core.opts.fixed_step.is_some() {
                            return Err(IntegratorError::NewtonFailure {
                                t: x,
                                h,
                                component: self.worst,
                            });
                        }
                    } else {
                        st.nsing += 1;
                        self.worst = comp;
                        if st.nsing >= 5 || self.core.opts.fixed_step.is_some() {
                            return Err(IntegratorError::SingularMatrix {
                                t: x,
                                h,
                                component: comp,
                            });
                        }
                    }
                    self.rescale(&mut st, 0.5);
                    st.last = false;
                    continue;
                }
            };
            st.nonfinite_count = 0;
            // y_new = y_pred + d; error estimate.
            for i in 0..n {
                self.y_new[i] = self.y_pred[i] + self.corr[i];
            }
            let err = if self.core.opts.fixed_step.is_some() {
                0.0
            } else {
                self.error_norm(ERROR_CONST[k], st.n_err)
            };
            let safety = self.core.opts.safety * (2 * NEWTON_MAX_ITER + 1) as f64
                / (2 * NEWTON_MAX_ITER + n_iter) as f64;
            if err > 1.0 {
                self.core.stats.rejected += 1;
                let factor = self
                    .core
                    .opts
                    .fac_min
                    .max(safety * err.powf(-1.0 / (k as f64 + 1.0)));
                self.rescale(&mut st, factor);
                st.last = false;
                continue;
            }
            if let Some(outcome) = self.accept(sys, &mut st, t_new, safety, y, grid, &mut out)? {
                return Ok(outcome);
            }
        }
    }

    /// Change the step to `factor · h` (the differences rescaled, the equal-step count
    /// reset).
    fn rescale(&mut self, st: &mut Loop, factor: f64) {
        change_d(&mut self.d, self.n, st.order, factor, &mut self.dtmp);
        st.h *= factor;
        st.n_equal = 0;
    }

    /// Simplified Newton for the correction `corr` at `t_new` with the factorization of
    /// `M/c_lu − J`.
    fn newton<Y: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        t_new: f64,
        c: f64,
        c_lu: f64,
        order: usize,
        st: &mut Loop,
    ) -> Result<Newton, IntegratorError> {
        let (n, nd) = (self.n, self.n_diff);
        let inv_c = 1.0 / c;
        // Stale c: CVODE's correction scaling, on the differential components (the
        // algebraic rows of the matrix do not depend on c).
        let scale = if c_lu == c { 1.0 } else { 2.0 * c / (c + c_lu) };
        let econst = ERROR_CONST[order];
        self.y_new.copy_from_slice(&self.y_pred);
        self.corr.fill(0.0);
        let mut norm_old = 0.0;
        for it in 0..NEWTON_MAX_ITER {
            sys.residual(t_new, &self.y_new, &mut self.rhs)
                .map_err(|source| IntegratorError::System {
                    t: t_new,
                    h: st.h,
                    source,
                })?;
            self.core.stats.rhs_evals += 1;
            if let Some(i) = self.rhs.iter().position(|v| !v.is_finite()) {
                return Ok(Newton::NonFinite(i));
            }
            for i in 0..nd {
                self.rhs[i] -= (self.psi[i] + self.corr[i]) * inv_c;
            }
            self.core.lin.solve_real(&mut self.rhs);
            self.core.stats.newton_iters += 1;
            let mut sum = 0.0;
            for i in 0..n {
                let dy = if i < nd {
                    self.rhs[i] * scale
                } else {
                    self.rhs[i]
                };
                self.rhs[i] = dy;
                sum += (dy / self.scal[i]).powi(2);
            }
            let norm = (sum / n as f64).sqrt();
            if !norm.is_finite() {
                let i = self.rhs.iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Ok(Newton::NonFinite(i));
            }
            if it > 0 {
                let r = norm / norm_old;
                if r >= 1.0
                    || r.powi((NEWTON_MAX_ITER - it) as i32) / (1.0 - r) * norm * econst
                        > st.newton_tol
                {
                    return Ok(Newton::Failed);
                }
            }
            for i in 0..n {
                self.y_new[i] += self.rhs[i];
                self.corr[i] += self.rhs[i];
            }
            if norm == 0.0 || norm * econst <= st.newton_tol {
                return Ok(Newton::Converged(it + 1));
            }
            norm_old = norm;
        }
        Ok(Newton::Failed)
    }

    /// RMS of `econst · corr / (atol + rtol·max(|D_0|, |y_new|))` over the first `n_err`
    /// components; non-finite as 1e10.
    #[allow(clippy::needless_range_loop)]
    fn error_norm(&mut self, econst: f64, n_err: usize) -> f64 {
        let rtol = self.core.opts.rtol;
        let v = &self.corr;
        let mut sum = 0.0;
        let mut qmax = -1.0;
        for i in 0..n_err {
            let sc = self.core.atol[i] + rtol * self.d[i].abs().max(self.y_new[i].abs());
            let q = (econst * v[i] / sc).powi(2);
            sum += q;
            if q > qmax {
                qmax = q;
                self.worst = i;
            }
        }
        let err = (sum / n_err as f64).sqrt();
        if err.is_finite() { err } else { 1e10 }
    }

    /// Check the input, report grid points at or before `t0`, the first step and the
    /// order-1 history; or the outcome when there is nothing to integrate.
    fn start<Y, O>(
        &mut self,
        sys: &mut Y,
        t0: f64,
        y: &[f64],
        t_end: f64,
        grid: &mut OutputGrid,
        out: &mut O,
    ) -> Result<Start, IntegratorError>
    where
        Y: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        self.dense_valid = false;
        let first = match self.core.begin(sys, t0, y, t_end, grid, out)? {
            start::Begin::Done(done) => return Ok(Start::Done(done)),
            start::Begin::Run(first) => first,
        };
        let (n, nd) = (self.n, self.n_diff);
        let (hmax, n_err, x, mut h) = (first.hmax, first.n_err, t0, first.h);
        let opts = &self.core.opts;
        let newton_tol = opts.newton_tol.unwrap_or(NEWTON_ERROR_FRACTION);
        let (substeps, ev_tol) = (opts.event_substeps, opts.event_tol);
        // F at t0: the differential rates.
        init::residual(sys, &mut self.core.stats, x, y, &mut self.fy, h)?;
        for ((s, &a), &v) in self.scal.iter_mut().zip(&self.core.atol).zip(y) {
            *s = a + self.core.opts.rtol * v.abs();
        }
        if first.auto {
            h = start::starting_step(
                sys,
                x,
                y,
                &self.fy,
                &self.scal,
                nd,
                hmax,
                0.5,
                &mut self.tmp,
                &mut self.tmp2,
                &mut self.core.stats,
            )?
            .min(hmax)
            .min(t_end - t0);
        }
        // The Jacobian at t0 (kept for the first steps) and the algebraic rates.
        jacobian_at(&mut self.core.lin, &mut self.core.stats, sys, x, y, h)?;
        self.d.fill(0.0);
        self.d[..n].copy_from_slice(y);
        for i in 0..nd {
            self.d[n + i] = h * self.fy[i];
        }
        if nd < n {
            self.core.stats.lu_factorizations += 1;
            if self.core.lin.factor_algebraic().is_ok() {
                let has_dt = sys
                    .time_derivative(x, y, &mut self.dfdt)
                    .map_err(|source| IntegratorError::System { t: x, h, source })?;
                let dfdt = has_dt.then_some(&self.dfdt[..]);
                init::algebraic_rates(&mut self.core.lin, &self.fy, dfdt, &mut self.tmp2);
                for i in nd..n {
                    let z = self.tmp2[i];
                    self.d[n + i] = if z.is_finite() { h * z } else { 0.0 };
                }
            }
        }
        self.core.ev.start(sys, x, y, h, substeps, ev_tol)?;
        // Component events: up to MAX_ORDER - 1 critical points each.
        let m = self.core.ev.m();
        self.core.ev.points.reserve(MAX_ORDER * m + substeps.max(1));
        self.hold = h;
        self.worst = 0;
        Ok(Start::Run(Loop {
            t_end,
            hmax,
            n_err,
            x,
            h,
            order: 1,
            n_equal: 0,
            last: false,
            jac_current: true,
            c_lu: None,
            nsing: 0,
            nonfinite_count: 0,
            nsteps: 0,
            newton_tol,
        }))
    }

    /// Count a step attempt; too many steps or a step below `h_min` (unless it reaches
    /// `t_end`) or the rounding of `x` is an error.
    fn count_step(&mut self, st: &mut Loop) -> Result<(), IntegratorError> {
        let (x, h) = (st.x, st.h);
        let remaining = st.t_end - x;
        let too_small = (0.1 * h.abs() <= x.abs() * UROUND
            || (h < self.core.opts.h_min && h < remaining))
            && !(st.last && h >= remaining);
        start::count_step(
            &self.core.opts,
            &mut self.core.stats,
            &mut st.nsteps,
            x,
            h,
            too_small,
            st.nonfinite_count > 0,
            self.worst,
        )
    }

    /// An accepted step: history, dense output, events, output points, the next step
    /// size and order (or the outcome of the call).
    #[allow(clippy::too_many_arguments)]
    fn accept<Y, O>(
        &mut self,
        sys: &mut Y,
        st: &mut Loop,
        x_new: f64,
        safety: f64,
        y: &mut [f64],
        grid: &mut OutputGrid,
        out: &mut O,
    ) -> Result<Option<Outcome>, IntegratorError>
    where
        Y: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        let n = self.n;
        let (h, k) = (st.h, st.order);
        self.core.stats.accepted += 1;
        st.nsing = 0;
        st.jac_current = false;
        // D_{k+2} = d − D_{k+1}, D_{k+1} = d, D_i += D_{i+1} for i = k..0 (scipy).
        {
            let (lo, hi) = self.d.split_at_mut((k + 2) * n);
            let (dk1, dk2) = (&mut lo[(k + 1) * n..], &mut hi[..n]);
            for i in 0..n {
                dk2[i] = self.corr[i] - dk1[i];
                dk1[i] = self.corr[i];
            }
        }
        for j in (0..=k).rev() {
            let (lo, hi) = self.d.split_at_mut((j + 1) * n);
            for (a, &b) in lo[j * n..].iter_mut().zip(&hi[..n]) {
                *a += b;
            }
        }
        // D_0 is y_new up to rounding; keep it exact.
        self.d[..n].copy_from_slice(&self.y_new);
        self.dd[..(k + 1) * n].copy_from_slice(&self.d[..(k + 1) * n]);
        self.dense_order = k;
        let x_prev = st.x;
        let x = x_new;
        st.x = x;
        self.x = x;
        self.hold = h;
        self.dense_valid = true;
        st.n_equal += 1;

        let event_t = if self.core.ev.m() > 0 {
            self.core.ev.begin_points(x_prev, x);
            let comps = self.core.ev.components().len();
            for e in 0..comps {
                let Some(c) = self.core.ev.components()[e] else {
                    continue;
                };
                // The polynomial in u = (t − x_prev)/h: s = (t − x)/h = u − 1.
                let mut coef = [0.0; MAX_ORDER + 1];
                let mut basis = [0.0; MAX_ORDER + 1];
                basis[0] = 1.0;
                coef[0] = self.dd[c];
                for j in 1..=k {
                    // basis *= (u − 1 + m)/(m + 1), m = j − 1.
                    let m = (j - 1) as f64;
                    let (a0, a1) = ((m - 1.0) / (m + 1.0), 1.0 / (m + 1.0));
                    for p in (0..=j).rev() {
                        let hi = if p > 0 { basis[p - 1] * a1 } else { 0.0 };
                        basis[p] = basis[p] * a0 + hi;
                    }
                    let v = self.dd[j * n + c];
                    for p in 0..=j {
                        coef[p] += v * basis[p];
                    }
                }
                let mut dcoef = [0.0; MAX_ORDER];
                for p in 1..=k {
                    dcoef[p - 1] = p as f64 * coef[p];
                }
                let mut roots = [0.0; 8];
                let nr = roots_in_unit(&dcoef[..k], &mut roots);
                for &u in &roots[..nr] {
                    let t = x_prev + u * h;
                    if t > x_prev && t < x {
                        self.core.ev.points.push(t);
                    }
                }
            }
            let (dd, order) = (&self.dd, k);
            let dense = |t: f64, o: &mut [f64]| dense_eval(dd, n, order, x, h, t, o);
            let tk = tick(self.core.lin.timing);
            let found = self.core.ev.step(sys, x_prev, x, h, &self.y_new, &dense);
            self.core.lin.timings.add(tk, Part::Events);
            found?
        } else {
            None
        };
        let dd = &self.dd;
        let step = Accepted {
            x,
            y_end: &self.y_new,
            dense: |t: f64, o: &mut [f64]| dense_eval(dd, n, k, x, h, t, o),
            event_t,
            last: st.last,
            t_end: st.t_end,
            h_suggest: h.min(st.hmax),
            suggest_on_stop: true,
        };
        if let Some(outcome) = self.core.conclude(grid, out, y, &mut self.tmp, step) {
            return Ok(Some(outcome));
        }
        // Order and step selection after k + 1 steps of the same size (scipy).
        if self.core.opts.fixed_step.is_none() && st.n_equal > k {
            let inf = f64::INFINITY;
            let err_m = if k > 1 {
                self.diff_norm(ERROR_CONST[k - 1], k, st.n_err)
            } else {
                inf
            };
            let err_k = self.error_norm(ERROR_CONST[k], st.n_err);
            let err_p = if k < self.max_order {
                self.diff_norm(ERROR_CONST[k + 1], k + 2, st.n_err)
            } else {
                inf
            };
            let fac = |e: f64, q: usize| {
                if e == 0.0 {
                    inf
                } else {
                    e.powf(-1.0 / q as f64)
                }
            };
            let f = [fac(err_m, k), fac(err_k, k + 1), fac(err_p, k + 2)];
            let mut best = 1;
            for (i, &v) in f.iter().enumerate() {
                if v > f[best] {
                    best = i;
                }
            }
            let new_order = k + best - 1;
            st.order = new_order;
            let mut factor = (safety * f[best]).min(self.core.opts.fac_max);
            if st.h * factor > st.hmax {
                factor = st.hmax / st.h;
            }
            self.rescale(st, factor);
        } else if st.h > st.hmax {
            let factor = st.hmax / st.h;
            self.rescale(st, factor);
        }
        Ok(None)
    }

    /// The error norm of `econst · D_j` (the order-change estimates).
    fn diff_norm(&mut self, econst: f64, j: usize, n_err: usize) -> f64 {
        let n = self.n;
        let rtol = self.core.opts.rtol;
        let mut sum = 0.0;
        for i in 0..n_err {
            let sc = self.core.atol[i] + rtol * self.y_new[i].abs();
            sum += (econst * self.d[j * n + i] / sc).powi(2);
        }
        let e = (sum / n_err as f64).sqrt();
        if e.is_finite() { e } else { f64::INFINITY }
    }
}

impl Stepper for Bdf {
    crate::method::forward_common!();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_are_scipys() {
        // scipy.integrate.BDF: gamma = [0, 1, 1.5, 1.8333, 2.0833, 2.2833],
        // error_const = kappa * gamma + 1 / arange(1, 7).
        assert_eq!(GAMMA[1], 1.0);
        assert!((GAMMA[5] - 137.0 / 60.0).abs() < 1e-15);
        assert!((ALPHA[1] - 1.185).abs() < 1e-15);
        assert!((ERROR_CONST[1] - (0.5 - 0.185)).abs() < 1e-15);
        assert!((ERROR_CONST[6] - 1.0 / 7.0).abs() < 1e-15);
    }

    #[test]
    fn change_d_keeps_the_polynomial() {
        // Values of a cubic at t = 0, -h, -2h, -3h; differences; rescale to 0.5 h and
        // compare the new differences with those of the same cubic at the new points.
        let p = |t: f64| 1.0 + 2.0 * t - 0.5 * t * t + 0.3 * t * t * t;
        let h = 0.2;
        let back = |h: f64| -> Vec<f64> {
            let v: Vec<f64> = (0..4).map(|i| p(-(i as f64) * h)).collect();
            // D_0 = y_n, D_j = ∇^j y_n.
            let mut d = vec![v[0]];
            let mut cur = v.clone();
            for _ in 1..4 {
                let next: Vec<f64> = cur.windows(2).map(|w| w[0] - w[1]).collect();
                d.push(next[0]);
                cur = next;
            }
            d
        };
        let mut d = back(h);
        let mut tmp = vec![0.0; 4];
        change_d(&mut d, 1, 3, 0.5, &mut tmp);
        let want = back(0.5 * h);
        for (a, b) in d.iter().zip(&want) {
            assert!((a - b).abs() < 1e-13, "{d:?} vs {want:?}");
        }
    }

    #[test]
    fn roots_of_a_quartic() {
        // (u - 0.1)(u - 0.4)(u - 0.6)(u - 0.95)
        let r = [0.1, 0.4, 0.6, 0.95];
        let mut c = vec![1.0];
        for &x in &r {
            let mut nc = vec![0.0; c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                nc[i + 1] += ci;
                nc[i] -= x * ci;
            }
            c = nc;
        }
        let mut out = [0.0; 8];
        let k = roots_in_unit(&c, &mut out);
        assert_eq!(k, 4);
        for (a, b) in out[..k].iter().zip(r) {
            assert!((a - b).abs() < 1e-14, "{out:?}");
        }
        assert_eq!(roots_in_unit(&[1.0, 0.0, 1.0], &mut out), 0);
    }
}
