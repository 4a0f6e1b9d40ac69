//! Implicit Runge–Kutta integrator for semi-explicit index-1 DAEs: the 3-stage
//! Radau IIA method of order 5, implemented after Hairer & Wanner's `RADAU5`
//! (E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
//! Springer 1996, Sect. IV.8).
//!
//! # Problem class
//!
//! The integrator solves `M y' = F(t, y)` where `M = diag(1, …, 1, 0, …, 0)`:
//! the first `n_diff` unknowns are differential, the remaining `n - n_diff` are
//! algebraic and are defined implicitly by `0 = F_alg(t, y)` (index 1, i.e. the
//! block `∂F_alg/∂y_alg` is nonsingular along the solution). The user supplies
//! `F` ([`DaeSystem::residual`]) and its analytic Jacobian `∂F/∂y`
//! ([`DaeSystem::jacobian`]); the integrator never differentiates numerically.
//!
//! # Why Radau IIA (order 5)
//!
//! * **Algebraic loops in the same Newton iteration.** The stage equations of
//!   an implicit RK method on `M y' = F` contain the algebraic rows `0 = F_alg`
//!   at every stage, so algebraic variables — e.g. a limited field voltage, or
//!   currents whose derivatives appear elsewhere — are solved simultaneously
//!   with the differential ones in one simplified Newton iteration. No separate
//!   inner algebraic solve, no partitioning, no lagging by one step.
//! * **Stiffly accurate and L-stable.** The last stage equals the step result
//!   (`c₃ = 1`), so the algebraic constraints hold exactly (to Newton tolerance)
//!   at every accepted step and the algebraic components converge with the full
//!   order for index 1. L-stability damps arbitrarily fast modes (stiff
//!   electrical transients, large gains, small time constants) instead of
//!   letting them ring, and step sizes are governed by accuracy, not stability.
//! * **High order, few Jacobians.** Order 5 (stage order 3) permits large steps
//!   at tight tolerances; the Jacobian is reused across steps while Newton
//!   converges fast, and the LU factorizations are reused while `h` is
//!   unchanged.
//! * **Dense output.** The collocation polynomial through the stage values is a
//!   continuous extension of order 3 on each step. Output at an arbitrary,
//!   caller-defined time grid is obtained by evaluating this polynomial, so
//!   the grid never shortens steps and never perturbs the step-size sequence.
//!
//! # Algorithm summary
//!
//! With the Radau IIA matrix `A` diagonalised as `T⁻¹ A⁻¹ T = diag(γ, α ± iβ)`,
//! the simplified Newton iteration for the stage increments `Z` is carried out
//! on the transformed variables `W = T⁻¹ Z` and requires one real
//! factorization of `(γ/h) M − J` and one complex factorization of
//! `((α + iβ)/h) M − J` (complex `f64` arithmetic). Convergence is monitored
//! with the contraction estimate `Θ`; slow convergence shrinks the step and
//! fast convergence (`Θ ≤ jacobian_reuse_theta`) keeps the Jacobian for the
//! next step. The local error is the embedded estimate filtered by
//! `((γ₀/h) M − J)⁻¹` (with one refinement after a rejected or first step); it is
//! measured in the RMS norm with weights `atol_i + rtol·|y_i|` (algebraic
//! components included, as `RADAU5` does for index-1 variables, unless
//! [`Options::algebraic_in_error`] is false). The new step size comes from the
//! standard formula combined with Gustafsson's predictive controller.
//!
//! As in `RADAU5`, the user tolerances are mapped internally to
//! `rtol' = 0.1·rtol^(2/3)`, `atol' = rtol'·atol/rtol`, which makes the
//! attained global error roughly proportional to the requested tolerance.
//!
//! # Piecewise integration and output grids
//!
//! [`Radau5::integrate`] integrates from `t0` to exactly `t_end` (the last step
//! is stretched or shortened to land on `t_end`, so switching instants are hit
//! exactly). Output points come from an [`OutputGrid`] which carries a cursor,
//! so a caller integrating stage by stage over `[t0, t1]`, `[t1, t2]`, … with
//! the same grid receives every grid point exactly once:
//!
//! * a call reports the pending points `p` with `t0 < p ≤ t_end`, in order;
//! * a pending point `p == t0` is reported with the initial value `y0` — this
//!   only happens for the very first stage, because a point on a stage
//!   boundary has already been consumed by the stage *ending* there;
//! * hence a point exactly on a boundary is reported once, with the
//!   pre-switch (left-limit) state of the stage ending there;
//! * pending points `p < t0` (the caller jumped ahead) are skipped.
//!
//! After a discontinuity the caller makes the algebraic variables consistent
//! again with [`Radau5::solve_algebraic`] and calls `integrate` for the next
//! stage; each call restarts the method (fresh Jacobian, zero Newton starting
//! values), so no information leaks across the discontinuity.
//!
//! # Events
//!
//! A system may define event functions `g(t, y)` ([`DaeSystem::n_events`],
//! [`DaeSystem::events`], optional direction filter
//! [`DaeSystem::event_directions`]; the defaults define none). They serve
//! mode switching, e.g. a limiter whose clamped and free laws are each kept
//! smooth in the algebraic equations:
//!
//! * `g` is evaluated at `t0` and at the end of every accepted step. Event `i`
//!   fires in the step `(t_prev, t_new]` when `g_i(t_prev) ≠ 0` and
//!   `g_i(t_new)` is zero or of the opposite sign (in the allowed direction).
//!   An even number of sign changes within one step is not seen (limit
//!   `h_max` if that matters, or test interior points:
//!   [`Options::event_substeps`]) — except for *component events*
//!   ([`DaeSystem::event_components`]: `g_i = y[k_i] - c_i`), whose values on
//!   the continuous extension are cubics in `t`: they are tested at the roots
//!   of each cubic's derivative inside the step, between which every `g_i` is
//!   monotone, so every sign change of the polynomial is seen, at the cost of
//!   at most `2 m` cheap evaluations per step and a root search only where a
//!   sign changes.
//! * An event with `g_i(t0) == 0` exactly — typically the event just located,
//!   at a restart — is disarmed until it leaves zero, so it does not fire
//!   again at the restart point.
//! * The root is located on the continuous extension (the collocation
//!   polynomial, which covers the algebraic components too) by the Illinois
//!   variant of regula falsi with forced bisection steps, down to a bracket of
//!   width `max(Options::event_tol, 4·ε·(|t| + |h|))`. The located time is the
//!   *right* end of the final bracket, where `g_i` is already zero or of the
//!   new sign, so restarting there cannot re-fire `i`.
//! * If several events fire in one step, the earliest is returned; every
//!   event whose sign has changed by that time is listed by
//!   [`Radau5::fired_events`] (sorted by index), and [`Outcome::event`] is the
//!   first of them.
//! * [`Radau5::integrate`] then reports the pending output points
//!   `p ≤ t_event` (from the continuous extension), sets `y` to the
//!   continuous-extension state at `t_event` and returns with
//!   `Outcome { t: t_event, stopped: false, event: Some(..) }`. A grid point
//!   exactly at `t_event` is therefore reported once, with the pre-switch
//!   state, by the call ending at the event — the same rule as for a stage
//!   boundary. If the output callback stops at a point before the event, the
//!   event is not reported (it is found again when the caller continues);
//!   if it stops at a point equal to `t_event`, the outcome carries both
//!   `stopped: true` and the event.
//! * The state at the event comes from the continuous extension (order 3),
//!   so its algebraic part satisfies `0 = F_alg` only approximately. The
//!   caller switches the mode, calls [`Radau5::solve_algebraic`] at
//!   `t_event`, and continues with `integrate(.., t_event, ..)` (a fresh
//!   restart; [`Radau5::suggested_step`] is a reasonable `h0`).
//! * Non-finite `g` is [`IntegratorError::EventNonFinite`]. Event evaluations
//!   are not counted in [`Stats::rhs_evals`]; returned events are counted in
//!   [`Stats::events`]. With no events the step sequence and results are
//!   bit-for-bit those of the integrator without event support.
//!
//! The workspace [`Radau5`] holds every buffer; the step loop performs no heap
//! allocation (event buffers are sized at the start of each `integrate` call
//! and reused).
//!
//! # Example
//!
//! ```
//! use dfl_numerics::radau5::*;
//! use nalgebra::DMatrix;
//!
//! /// y' = −y + z, 0 = z − sin t (one differential, one algebraic unknown).
//! struct Lag;
//! impl DaeSystem for Lag {
//!     fn n(&self) -> usize { 2 }
//!     fn n_diff(&self) -> usize { 1 }
//!     fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
//!         f[0] = -y[0] + y[1];
//!         f[1] = y[1] - t.sin();
//!         Ok(())
//!     }
//!     fn jacobian(&mut self, _t: f64, _y: &[f64], j: &mut DMatrix<f64>) -> Result<(), SystemError> {
//!         j[(0, 0)] = -1.0;
//!         j[(0, 1)] = 1.0;
//!         j[(1, 1)] = 1.0;
//!         Ok(())
//!     }
//! }
//!
//! let mut solver = Radau5::new(2, 1, Options { rtol: 1e-8, atol: 1e-8.into(), ..Options::default() })?;
//! let mut y = [0.0, 123.0];
//! solver.solve_algebraic(&mut Lag, 0.0, &mut y, &ConsistencyOptions::default())?; // z = 0
//! let mut grid = OutputGrid::uniform(0.0, 0.5, 2.0)?;
//! let mut samples = Vec::new();
//! // Two stages sharing one grid: t = 1.0 is reported once, by the first stage.
//! solver.integrate(&mut Lag, 0.0, &mut y, 1.0, &mut grid, |t, v| {
//!     samples.push((t, v[0]));
//!     Control::Continue
//! })?;
//! solver.integrate(&mut Lag, 1.0, &mut y, 2.0, &mut grid, |t, v| {
//!     samples.push((t, v[0]));
//!     Control::Continue
//! })?;
//! let times: Vec<f64> = samples.iter().map(|s| s.0).collect();
//! assert_eq!(times, [0.0, 0.5, 1.0, 1.5, 2.0]);
//! let exact = |t: f64| (t.sin() - t.cos() + (-t).exp()) / 2.0;
//! assert!((y[0] - exact(2.0)).abs() < 1e-7);
//! # Ok::<(), IntegratorError>(())
//! ```

use crate::linsolve::{JacobianError, LinearSolver};
use crate::lu::DenseLu;
pub use crate::sparse::SparsePattern;
use crate::timing::{Part, Timings, tick};
use nalgebra::DMatrix;
use num_complex::Complex64;

// ---------------------------------------------------------------------------
// Method coefficients (Radau IIA, s = 3), as in RADAU5.
// ---------------------------------------------------------------------------

const SQ6: f64 = 2.449_489_742_783_178;
const C1: f64 = (4.0 - SQ6) / 10.0;
const C2: f64 = (4.0 + SQ6) / 10.0;
const C1M1: f64 = C1 - 1.0;
const C2M1: f64 = C2 - 1.0;
const C1MC2: f64 = C1 - C2;
const DD1: f64 = -(13.0 + 7.0 * SQ6) / 3.0;
const DD2: f64 = (-13.0 + 7.0 * SQ6) / 3.0;
const DD3: f64 = -1.0 / 3.0;

/// Transformation matrices `T`, `T⁻¹` (with `T32 = 1`, `T33 = 0`), digits as
/// published in RADAU5.
#[allow(clippy::excessive_precision)]
mod tmat {
    pub const T11: f64 = 9.123_239_487_089_294_279_2e-2;
    pub const T12: f64 = -0.141_255_295_020_954_208_43;
    pub const T13: f64 = -3.002_919_410_514_742_449_2e-2;
    pub const T21: f64 = 0.241_717_932_707_107_018_96;
    pub const T22: f64 = 0.204_129_352_293_799_931_99;
    pub const T23: f64 = 0.382_942_112_757_261_937_79;
    pub const T31: f64 = 0.966_048_182_615_092_936_19;
    pub const TI11: f64 = 4.325_579_890_063_155_351_0;
    pub const TI12: f64 = 0.339_199_251_815_809_869_54;
    pub const TI13: f64 = 0.541_770_539_935_874_871_19;
    pub const TI21: f64 = -4.178_718_591_551_904_727_3;
    pub const TI22: f64 = -0.327_682_820_761_062_387_08;
    pub const TI23: f64 = 0.476_623_554_500_550_451_96;
    pub const TI31: f64 = -0.502_872_634_945_786_875_95;
    pub const TI32: f64 = 2.571_926_949_855_605_429_2;
    pub const TI33: f64 = -0.596_039_204_828_224_924_97;
}
use tmat::*;

/// Eigenvalues of `A⁻¹`: real `γ` (= `u1`) and complex pair `α ± iβ`.
fn eigen_constants() -> (f64, f64, f64) {
    let c81 = 81f64.powf(1.0 / 3.0);
    let c9 = 9f64.powf(1.0 / 3.0);
    let u1 = (6.0 + c81 - c9) / 30.0;
    let alph = (12.0 - c81 + c9) / 60.0;
    let beta = (c81 + c9) * 3f64.sqrt() / 60.0;
    let cno = alph * alph + beta * beta;
    (1.0 / u1, alph / cno, beta / cno)
}

pub(crate) const UROUND: f64 = f64::EPSILON;

/// Whether an event with value `old` at the step start and `new` at a later
/// point has fired: `old ≠ 0` and `new` is zero or of the opposite sign, in
/// the allowed direction (`dir`: 0 both, > 0 rising only, < 0 falling only).
/// An event with `old == 0` is disarmed until it moves away from zero.
pub(crate) fn crossed(old: f64, new: f64, dir: i8) -> bool {
    if old == 0.0 || !(new == 0.0 || (new > 0.0) != (old > 0.0)) {
        return false;
    }
    match dir {
        0 => true,
        d if d > 0 => old < 0.0,
        _ => old > 0.0,
    }
}

/// Evaluate the collocation polynomial of the step ending at `x` (length
/// `hold`) with coefficients `cont` (4 blocks of `n`) at `t`.
fn dense_eval(cont: &[f64], x: f64, hold: f64, t: f64, out: &mut [f64]) {
    let n = out.len();
    let s = (t - x) / hold;
    for (i, o) in out.iter_mut().enumerate() {
        *o = cont[i]
            + s * (cont[i + n] + (s - C2M1) * (cont[i + 2 * n] + (s - C1M1) * cont[i + 3 * n]));
    }
}

/// Newton on the algebraic rows `F_alg(t, y) = 0` in the algebraic unknowns (the first
/// `nd` components of `y` are left unchanged), with the algebraic block of the analytic
/// Jacobian factored by `alg`; `tmp` (length `n`) and `jac` (`n x n`) are scratch.
/// Used by [`crate::rodas::Rodas5P::solve_algebraic`] (dense only); [`Radau5::solve_algebraic`]
/// runs the same iteration through its [`LinearSolver`] (dense or sparse).
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_algebraic_dense<S: DaeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &mut [f64],
    opts: &ConsistencyOptions,
    nd: usize,
    tmp: &mut [f64],
    jac: &mut DMatrix<f64>,
    alg: &mut DenseLu<f64>,
    stats: &mut Stats,
) -> Result<usize, IntegratorError> {
    let n = y.len();
    if nd == n {
        return Ok(0);
    }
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
        jac.fill(0.0);
        sys.jacobian(t, y, jac).map_err(sys_err)?;
        stats.jacobian_evals += 1;
        if let Some(k) = jac.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t,
                h: 0.0,
                component: k % n,
            });
        }
        for j in nd..n {
            for i in nd..n {
                alg.a[(i - nd, j - nd)] = jac[(i, j)];
            }
        }
        stats.lu_factorizations += 1;
        alg.factor().map_err(|k| IntegratorError::SingularMatrix {
            t,
            h: 0.0,
            component: nd + k,
        })?;
        let rhs = &mut tmp[nd..];
        alg.solve(rhs);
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

/// Hairer's starting-step heuristic (`HINIT` of `DOP853`; Hairer, Nørsett & Wanner,
/// *Solving ODE I*, Sect. II.4) on the differential components (the first `nd`), with
/// `fy = F(x, y)` and the error weights `scal`; `expo` is `1 / (q + 1)` for an error
/// estimate of order `q`. One residual evaluation into the scratch `tmp`, `tmp2`.
/// Shared by Radau5 (exponent 1/4) and Rodas5P (1/5).
#[allow(clippy::too_many_arguments)]
pub(crate) fn starting_step<S: DaeSystem + ?Sized>(
    sys: &mut S,
    x: f64,
    y: &[f64],
    fy: &[f64],
    scal: &[f64],
    nd: usize,
    hmax: f64,
    expo: f64,
    tmp: &mut [f64],
    tmp2: &mut [f64],
    stats: &mut Stats,
) -> Result<f64, IntegratorError> {
    if nd == 0 {
        return Ok(1e-6f64.min(hmax));
    }
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..nd {
        dnf += (fy[i] / scal[i]).powi(2);
        dny += (y[i] / scal[i]).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    // Explicit Euler step on the differential part (algebraic part kept).
    for i in 0..y.len() {
        tmp[i] = if i < nd { y[i] + h * fy[i] } else { y[i] };
    }
    sys.residual(x + h, tmp, tmp2)
        .map_err(|source| IntegratorError::System { t: x, h, source })?;
    stats.rhs_evals += 1;
    let mut der2 = 0.0;
    for i in 0..nd {
        der2 += ((tmp2[i] - fy[i]) / scal[i]).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if !der12.is_finite() {
        1e-6
    } else if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(expo)
    };
    Ok((100.0 * h).min(h1).min(hmax))
}

/// Check `opts` for a system of `n` unknowns (the rules of [`Radau5::set_options`],
/// shared with [`crate::rodas::Rodas5P::set_options`]).
pub(crate) fn validate_options(opts: &Options, n: usize) -> Result<(), IntegratorError> {
    let bad = |m: String| Err(IntegratorError::InvalidInput(m));
    if !(opts.rtol.is_finite() && opts.rtol > 10.0 * UROUND) {
        return bad(format!(
            "rtol must be finite and > 10·eps, got {}",
            opts.rtol
        ));
    }
    match &opts.atol {
        Tolerance::Scalar(a) => {
            if !(a.is_finite() && *a > 0.0) {
                return bad(format!("atol must be finite and > 0, got {a}"));
            }
        }
        Tolerance::PerComponent(v) => {
            if v.len() != n {
                return bad(format!("atol has {} entries, expected {}", v.len(), n));
            }
            if let Some(a) = v.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
                return bad(format!("atol entries must be finite and > 0, got {a}"));
            }
        }
    }
    if let Some(h0) = opts.h0
        && !(h0.is_finite() && h0 > 0.0)
    {
        return bad(format!("h0 must be finite and > 0, got {h0}"));
    }
    if let Some(hf) = opts.fixed_step
        && !(hf.is_finite() && hf > 0.0)
    {
        return bad(format!("fixed_step must be finite and > 0, got {hf}"));
    }
    if opts.h_max.is_nan() || opts.h_max <= 0.0 || !(opts.h_min.is_finite() && opts.h_min >= 0.0) {
        return bad("need h_max > 0 and finite h_min >= 0".into());
    }
    if opts.newton_max_iter == 0 || opts.max_steps == 0 {
        return bad("newton_max_iter and max_steps must be > 0".into());
    }
    if let Some(ft) = opts.newton_tol
        && !(ft.is_finite() && ft > 0.0)
    {
        return bad(format!("newton_tol must be finite and > 0, got {ft}"));
    }
    let in_range = |v: f64, lo: f64, hi: f64| v > lo && v <= hi;
    if !in_range(opts.safety, 0.0, 1.0)
        || !in_range(opts.fac_min, 0.0, 1.0)
        || !in_range(opts.fac_max, 1.0 - f64::EPSILON, f64::MAX)
    {
        return bad("need 0 < safety <= 1, 0 < fac_min <= 1 <= fac_max".into());
    }
    if !(opts.event_tol.is_finite() && opts.event_tol >= 0.0) {
        return bad(format!(
            "event_tol must be finite and >= 0, got {}",
            opts.event_tol
        ));
    }
    let (q1, q2) = opts.lu_reuse_band;
    if !(q1 <= 1.0 && q2 >= 1.0) {
        return bad("lu_reuse_band must contain 1".into());
    }
    let (s1, s2) = opts.lu_stale_band;
    if !(s1 > 0.0 && s1 <= 1.0 && s2 >= 1.0 && s2.is_finite()) {
        return bad(format!(
            "lu_stale_band must be a finite band (lo, hi) with 0 < lo <= 1 <= hi, got ({s1}, {s2})"
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

/// Error reported by a [`DaeSystem`] callback (e.g. a model evaluation that
/// cannot proceed). Propagated unchanged inside [`IntegratorError::System`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct SystemError {
    pub message: String,
}

impl SystemError {
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

/// A semi-explicit index-1 DAE `M y' = F(t, y)` with
/// `M = diag(1 × n_diff, 0 × (n − n_diff))`.
pub trait DaeSystem {
    /// Total number of unknowns.
    fn n(&self) -> usize;
    /// Number of differential unknowns; they come first in `y`.
    fn n_diff(&self) -> usize;
    /// Evaluate `F(t, y)` into `f` (`f.len() == n`). Rows `n_diff..` are the
    /// algebraic residuals. Non-finite values are treated as errors.
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError>;
    /// Evaluate the analytic Jacobian `∂F/∂y` into `jac` (`n × n`). The buffer
    /// is zeroed by the integrator before each call, so only nonzero entries
    /// need to be written.
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError>;

    /// The analytic partial derivative `∂F/∂t` at `(t, y)` into `dfdt` (`len == n`),
    /// needed by the Rosenbrock method ([`crate::rodas::Rodas5P`]; Radau5 never calls
    /// it). Returns `Ok(false)` when `F` does not depend on `t` explicitly, leaving
    /// `dfdt` untouched: the default, right for a system that is autonomous between
    /// the caller's switching instants. A non-autonomous system must override it (the
    /// integrators never differentiate numerically).
    fn time_derivative(
        &mut self,
        _t: f64,
        _y: &[f64],
        _dfdt: &mut [f64],
    ) -> Result<bool, SystemError> {
        Ok(false)
    }

    /// The structure of `∂F/∂y` when the system offers a sparse Jacobian (default
    /// `None`: dense). With a pattern the integrator calls [`DaeSystem::sparse_jacobian`]
    /// instead of [`DaeSystem::jacobian`] and factors its iteration matrices with a
    /// sparse LU whose symbolic analysis is reused while the pattern is unchanged. Read
    /// at the start of each [`Radau5::integrate`] and [`Radau5::solve_algebraic`] call;
    /// it must not change during one.
    fn jacobian_pattern(&self) -> Option<&SparsePattern> {
        None
    }

    /// Evaluate `∂F/∂y` on [`DaeSystem::jacobian_pattern`] into `values` (one per
    /// stored entry, column by column; zeroed by the integrator before each call).
    /// Called only for a system that offers a pattern.
    fn sparse_jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        _values: &mut [f64],
    ) -> Result<(), SystemError> {
        Err(SystemError::new(
            "the system offers a Jacobian pattern but no sparse Jacobian",
        ))
    }

    /// Number of event functions (default 0: no events). Read once at the
    /// start of each [`Radau5::integrate`] call.
    fn n_events(&self) -> usize {
        0
    }

    /// Evaluate the event functions `g(t, y)` into `g` (`g.len() ==
    /// n_events()`). An event fires where a component changes sign (see the
    /// module docs, section *Events*). Called on step-end states and on
    /// dense-output states, so `y` need not satisfy the algebraic equations
    /// exactly. Non-finite values are errors
    /// ([`IntegratorError::EventNonFinite`]).
    fn events(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) -> Result<(), SystemError> {
        Ok(())
    }

    /// Direction filter per event, written into `dirs` (`dirs.len() ==
    /// n_events()`, pre-filled with 0): `0` fires on both crossings, `> 0`
    /// only when `g` rises (from `< 0` to `>= 0`), `< 0` only when it falls
    /// (from `> 0` to `<= 0`). Default: leave all 0.
    fn event_directions(&self, _dirs: &mut [i8]) {}

    /// Component events: event `i` with `components[i] = Some(k)` is one unknown
    /// against a level, `g_i(t, y) = y[k] - c_i` (`c_i` constant during an
    /// [`Radau5::integrate`] call); `components` (`len == n_events()`) is pre-filled
    /// with `None` (a general event) and read once at the start of each `integrate`
    /// call. The integrator tests component events exactly on the continuous
    /// extension: each is a cubic in `t` over the step, monotone between the roots of
    /// its derivative, so testing `g` at those roots (besides the
    /// [`Options::event_substeps`] uniform points, used only while some event is
    /// general) sees every sign change of the polynomial inside the step. Default:
    /// all general.
    fn event_components(&self, _components: &mut [Option<usize>]) {}
}

/// Absolute tolerance: one value for all components or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    Scalar(f64),
    PerComponent(Vec<f64>),
}

impl From<f64> for Tolerance {
    fn from(v: f64) -> Self {
        Tolerance::Scalar(v)
    }
}

impl From<Vec<f64>> for Tolerance {
    fn from(v: Vec<f64>) -> Self {
        Tolerance::PerComponent(v)
    }
}

/// Integrator options. Defaults follow `RADAU5`.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance (> 10·ε).
    pub rtol: f64,
    /// Absolute tolerance(s) (> 0).
    pub atol: Tolerance,
    /// Initial step size; `None` → `1e-6`, or the starting-step heuristic
    /// if [`Options::auto_h0`] (clipped to `h_max` and the interval length).
    /// A one-shot [`Radau5::set_initial_step`] overrides it.
    pub h0: Option<f64>,
    /// When `h0` is `None`: estimate the initial step at every
    /// [`Radau5::integrate`] call with Hairer's starting-step heuristic
    /// (Hairer, Nørsett & Wanner, *Solving ODE I*, Sect. II.4; `HINIT` of
    /// `DOP853`) on the differential components, in the controller's scaled
    /// norm and with the exponent 1/4 of the error estimate. Costs one extra
    /// residual evaluation per call and avoids the ramp-up from `1e-6` after
    /// every restart. Default false (bit-for-bit the `1e-6` behaviour).
    pub auto_h0: bool,
    /// Maximum step size.
    pub h_max: f64,
    /// Minimum step size; a smaller required step is a
    /// [`IntegratorError::StepSizeUnderflow`]. Steps below `10·ε·|t|` always are.
    pub h_min: f64,
    /// Maximum number of step attempts per [`Radau5::integrate`] call.
    pub max_steps: usize,
    /// Maximum simplified-Newton iterations per step (`NIT`, default 7).
    pub newton_max_iter: usize,
    /// Newton stopping tolerance in the scaled norm (`FNEWT`); `None` →
    /// `max(10ε/rtol', min(0.03, √rtol'))`.
    pub newton_tol: Option<f64>,
    /// Keep the Jacobian for the next step when the Newton contraction rate is
    /// at most this (`THET`, default 0.001). Negative → recompute every step.
    pub jacobian_reuse_theta: f64,
    /// Keep the current step size and LU factorizations when the proposed
    /// `h_new/h` lies in this band (`QUOT1`, `QUOT2`; default `(1.0, 1.2)`).
    pub lu_reuse_band: (f64, f64),
    /// Keep the LU factorizations, built for a step `h_lu`, for a new step `h` with
    /// `h / h_lu` in this band (and the Jacobian kept): the simplified Newton iteration
    /// then uses the current `h` in its right-hand sides and the matrices of `h_lu`, an
    /// inexact iteration matrix that converges more slowly (a Newton failure with a stale
    /// matrix refactors at the current `h` before the step is shrunk). The error
    /// estimate is filtered by the `h_lu` matrix. Worth it when a factorization costs
    /// much more than a Newton iteration (large dense systems). Default `(1.0, 1.0)`:
    /// never (RADAU5's behaviour).
    pub lu_stale_band: (f64, f64),
    /// Eliminate differential rows of the Jacobian with a single off-diagonal entry
    /// (kinematic rows such as `δ' = ω_b ω`) before the dense LU: exact block
    /// elimination, about 0.3 of the factorization cost when one unknown in three has
    /// such a row. Default true; false factors the full matrices (RADAU5's way).
    pub eliminate_singletons: bool,
    /// Safety factor of the step-size controller (default 0.9).
    pub safety: f64,
    /// Bounds on `h_new/h_old` (default 0.2 and 8.0).
    pub fac_min: f64,
    pub fac_max: f64,
    /// Gustafsson predictive step-size controller (default true).
    pub predictive_controller: bool,
    /// Include algebraic components in the local error norm (default true,
    /// as `RADAU5` does for index-1 variables). When false, only the
    /// differential components control the step size.
    pub algebraic_in_error: bool,
    /// Fixed step size (testing and reference runs): no error control, every
    /// converged step is accepted, Newton failure is an error. The final step
    /// is shortened to hit `t_end`.
    pub fixed_step: Option<f64>,
    /// Consecutive step attempts with non-finite stage residuals (the step is
    /// halved each time) before [`IntegratorError::NonFinite`] is returned.
    pub max_nonfinite_retries: usize,
    /// Absolute time tolerance of event location (width of the final
    /// bracket). Never below `4·ε·(|t| + |h|)`; the default 0.0 means exactly
    /// that, i.e. roots are located to machine precision.
    pub event_tol: f64,
    /// Points per accepted step at which the event functions are tested
    /// (default 1: the step end only). With `k > 1` they are also tested on the
    /// dense output at `k - 1` equally spaced interior points, so an excursion
    /// that starts and ends inside one step (a double sign change, invisible at
    /// the step ends) is caught when it is longer than about `h / k`. Not used
    /// for component events ([`DaeSystem::event_components`]), which are tested
    /// exactly.
    pub event_substeps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-6),
            h0: None,
            auto_h0: false,
            h_max: f64::INFINITY,
            h_min: 0.0,
            max_steps: 100_000,
            newton_max_iter: 7,
            newton_tol: None,
            jacobian_reuse_theta: 0.001,
            lu_reuse_band: (1.0, 1.2),
            lu_stale_band: (1.0, 1.0),
            eliminate_singletons: true,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 8.0,
            predictive_controller: true,
            algebraic_in_error: true,
            fixed_step: None,
            max_nonfinite_retries: 10,
            event_tol: 0.0,
            event_substeps: 1,
        }
    }
}

/// Counters, cumulative over all calls since construction or
/// [`Radau5::reset_stats`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Step attempts (accepted, rejected by error test, or failed in Newton).
    pub steps: usize,
    pub accepted: usize,
    /// Steps rejected by the error test.
    pub rejected: usize,
    /// Evaluations of `F`.
    pub rhs_evals: usize,
    pub jacobian_evals: usize,
    /// LU decompositions; each integrator decomposition (real + complex
    /// matrix pair) counts once, each consistency-solve factorization once.
    pub lu_factorizations: usize,
    /// Simplified-Newton iterations (each is one real and one complex solve).
    pub newton_iters: usize,
    /// Step attempts abandoned because Newton diverged, converged too slowly,
    /// hit a singular matrix or produced non-finite values.
    pub newton_failures: usize,
    /// Events returned by [`Radau5::integrate`] (one per call that stopped at
    /// an event, however many components fired there).
    pub events: usize,
}

/// Returned by the output callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    Continue,
    /// End the integration at this output point.
    Stop,
}

/// Result of a successful [`Radau5::integrate`] call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Time reached: `t_end`, the output point at which the callback
    /// returned [`Control::Stop`], or the located event time.
    pub t: f64,
    /// Whether the callback stopped the integration.
    pub stopped: bool,
    /// The event located at [`Outcome::t`], if the integration stopped at an
    /// event (the lowest-index one if several fired at that time; all of them
    /// are listed by [`Radau5::fired_events`]).
    pub event: Option<EventInfo>,
}

/// An event located by [`Radau5::integrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventInfo {
    /// Index of the event function (into the `g` of [`DaeSystem::events`]).
    pub index: usize,
    /// Located time (right end of the final bracket: `g_index` is zero or
    /// has already changed sign there).
    pub t: f64,
    /// `+1` if `g_index` rose (from negative), `-1` if it fell (from positive).
    pub direction: i8,
}

/// Errors of the integrator. Time `t` is the start of the failing step, `h` the
/// step size being attempted, `component` the index (into `y`) of the worst
/// component of the most recent error / Newton norm (or of the offending
/// value), so callers can name the variable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegratorError {
    #[error("Newton iteration failed at t = {t}, h = {h} (worst component {component})")]
    NewtonFailure { t: f64, h: f64, component: usize },
    #[error("step size underflow at t = {t}, h = {h} (worst component {component})")]
    StepSizeUnderflow { t: f64, h: f64, component: usize },
    #[error("too many steps ({max_steps}) at t = {t}, h = {h} (worst component {component})")]
    TooManySteps {
        t: f64,
        h: f64,
        component: usize,
        max_steps: usize,
    },
    #[error("non-finite value from the system at t = {t}, h = {h} (component {component})")]
    NonFinite { t: f64, h: f64, component: usize },
    #[error("singular iteration matrix at t = {t}, h = {h} (pivot column {component})")]
    SingularMatrix { t: f64, h: f64, component: usize },
    #[error(
        "consistent algebraic initialization failed at t = {t}: residual {residual} in component {component}"
    )]
    ConsistencyFailure {
        t: f64,
        component: usize,
        residual: f64,
    },
    #[error("system callback failed at t = {t}, h = {h}: {source}")]
    System {
        t: f64,
        h: f64,
        #[source]
        source: SystemError,
    },
    #[error("non-finite event function value at t = {t} (event {index})")]
    EventNonFinite { t: f64, index: usize },
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// Most points [`OutputGrid::uniform`] builds (a larger grid is an input error, not an
/// allocation failure). The simulator's case check and flags use the same bound.
pub const MAX_UNIFORM_POINTS: usize = 10_000_000;

/// A strictly increasing list of output times with a cursor (see the module
/// docs for the reporting rule across consecutive `integrate` calls).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OutputGrid {
    points: Vec<f64>,
    next: usize,
}

impl OutputGrid {
    /// Grid from strictly increasing finite points.
    pub fn new(points: Vec<f64>) -> Result<Self, IntegratorError> {
        if points.iter().any(|p| !p.is_finite()) {
            return Err(IntegratorError::InvalidInput(
                "output grid contains non-finite points".into(),
            ));
        }
        if points.windows(2).any(|w| w[1] <= w[0]) {
            return Err(IntegratorError::InvalidInput(
                "output grid must be strictly increasing".into(),
            ));
        }
        Ok(Self { points, next: 0 })
    }

    /// `t0, t0 + dt, t0 + 2dt, …` up to `t_end` (included when it is a
    /// multiple of `dt` up to a relative `1e-9`); points are `t0 + k·dt`.
    pub fn uniform(t0: f64, dt: f64, t_end: f64) -> Result<Self, IntegratorError> {
        if !(t0.is_finite() && t_end.is_finite() && dt.is_finite() && dt > 0.0 && t_end >= t0) {
            return Err(IntegratorError::InvalidInput(format!(
                "invalid uniform grid t0 = {t0}, dt = {dt}, t_end = {t_end}"
            )));
        }
        let span = (t_end - t0) / dt + 1e-9;
        if span >= MAX_UNIFORM_POINTS as f64 {
            return Err(IntegratorError::InvalidInput(format!(
                "uniform grid t0 = {t0:e}, dt = {dt:e}, t_end = {t_end:e} has {span:.3e} points, more than {MAX_UNIFORM_POINTS}"
            )));
        }
        let count = span.floor() as usize;
        Self::new((0..=count).map(|k| t0 + k as f64 * dt).collect())
    }

    /// No output points.
    pub fn empty() -> Self {
        Self::default()
    }

    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Index of the next point to be reported.
    pub fn next_index(&self) -> usize {
        self.next
    }

    /// Points not yet reported.
    pub fn remaining(&self) -> &[f64] {
        &self.points[self.next..]
    }

    /// Make all points pending again.
    pub fn rewind(&mut self) {
        self.next = 0;
    }

    pub(crate) fn peek(&self) -> Option<f64> {
        self.points.get(self.next).copied()
    }

    pub(crate) fn advance(&mut self) {
        self.next += 1;
    }
}

/// Options of [`Radau5::solve_algebraic`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsistencyOptions {
    /// Converged when `max |F_alg| ≤ residual_tol` …
    pub residual_tol: f64,
    /// … or when the last Newton update satisfies `|Δz_i| ≤ step_tol·(1 + |z_i|)`.
    pub step_tol: f64,
    pub max_iter: usize,
}

impl Default for ConsistencyOptions {
    fn default() -> Self {
        Self {
            residual_tol: 1e-10,
            step_tol: 1e-12,
            max_iter: 25,
        }
    }
}

/// Radau IIA (order 5) integrator workspace for systems of a fixed size.
///
/// Create once with [`Radau5::new`] and reuse for any number of
/// [`Radau5::integrate`] calls (each call restarts the method).
#[derive(Debug, Clone)]
pub struct Radau5 {
    n: usize,
    n_diff: usize,
    opts: Options,
    // transformed tolerances
    rtol_t: f64,
    atol_t: Vec<f64>,
    fnewt: f64,
    u1: f64,
    alph: f64,
    beta: f64,
    // state
    y: Vec<f64>,
    fy: Vec<f64>,
    scal: Vec<f64>,
    z1: Vec<f64>,
    z2: Vec<f64>,
    z3: Vec<f64>,
    w1: Vec<f64>,
    w2: Vec<f64>,
    w3: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    cont: Vec<f64>,
    zc: Vec<Complex64>,
    /// Jacobian, iteration matrices and their LU (dense or sparse).
    lin: LinearSolver,
    // dense output of the last accepted step [x_old, x]
    x: f64,
    hold: f64,
    dense_valid: bool,
    faccon: f64,
    worst: usize,
    h_suggest: Option<f64>,
    /// One-shot initial step for the next `integrate` call.
    h_next: Option<f64>,
    stats: Stats,
    // events (sized per integrate call, outside the step loop)
    /// g at the step start (reference signs).
    ev_old: Vec<f64>,
    /// g at the left end of the current sub-interval (event sub-steps).
    ev_left: Vec<f64>,
    /// g at the step end, during location g at the current right bracket end.
    ev_new: Vec<f64>,
    ev_trial: Vec<f64>,
    ev_dir: Vec<i8>,
    ev_fired: Vec<EventInfo>,
    /// Dense-output state for event evaluation.
    ye: Vec<f64>,
    /// The unknown of each component event ([`DaeSystem::event_components`]).
    ev_comp: Vec<Option<usize>>,
    /// Some event is general (not a component event).
    ev_general: bool,
    /// Interior test points of the current step.
    ev_points: Vec<f64>,
    /// `jac` and the algebraic block's LU `alg` are those of the last
    /// [`Radau5::solve_algebraic`] call (from its last Newton iteration), unchanged since.
    alg_jac: bool,
    /// One-shot: start the next `integrate` call with `jac` ([`Radau5::reuse_restart_jacobian`]).
    reuse_jac: bool,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Next {
    NewJacobian,
    NewLu,
    ReuseLu,
}

enum NewtonResult {
    Converged {
        iters: usize,
    },
    /// Slow convergence predicted: retry with `h *= factor`.
    Shrink(f64),
    /// Divergence or too many iterations: halve.
    Fail,
    NonFinite(usize),
}

/// How [`Radau5::integrate`] starts: done at once (a stop at `t0`, or `t_end == t0`), or
/// with the step loop's state.
enum Start {
    Done(Outcome),
    Run(StepLoop),
}

/// The step loop's state during one [`Radau5::integrate`] call.
struct StepLoop {
    /// End of the integration interval.
    t_end: f64,
    /// Largest step (`h_max`, at most the interval).
    hmax: f64,
    /// Components in the error norm.
    n_err: usize,
    /// Event functions.
    m: usize,
    /// Current time and step size.
    x: f64,
    h: f64,
    /// The step ends at `t_end`.
    last: bool,
    /// No step accepted yet.
    first: bool,
    /// The last attempt was rejected.
    reject: bool,
    /// The Jacobian was evaluated at the current point.
    caljac: bool,
    /// Newton contraction rate of the last iteration.
    theta: f64,
    /// Singular decompositions so far.
    nsing: usize,
    /// Consecutive non-finite Newton failures.
    nonfinite_count: usize,
    /// Accepted steps, and the previous accepted step and error (predictive controller).
    naccpt: usize,
    hacc: f64,
    erracc: f64,
    /// Step attempts.
    nsteps: usize,
    /// What the next attempt needs: a Jacobian, an LU or neither.
    next: Next,
    /// Step size of the current factorizations.
    h_lu: f64,
}

impl Radau5 {
    /// Workspace for systems with `n` unknowns of which the first `n_diff` are
    /// differential.
    pub fn new(n: usize, n_diff: usize, opts: Options) -> Result<Self, IntegratorError> {
        if n == 0 || n_diff > n {
            return Err(IntegratorError::InvalidInput(format!(
                "need n > 0 and n_diff <= n (n = {n}, n_diff = {n_diff})"
            )));
        }
        let (u1, alph, beta) = eigen_constants();
        let mut s = Self {
            n,
            n_diff,
            opts: Options::default(),
            rtol_t: 0.0,
            atol_t: vec![0.0; n],
            fnewt: 0.0,
            u1,
            alph,
            beta,
            y: vec![0.0; n],
            fy: vec![0.0; n],
            scal: vec![1.0; n],
            z1: vec![0.0; n],
            z2: vec![0.0; n],
            z3: vec![0.0; n],
            w1: vec![0.0; n],
            w2: vec![0.0; n],
            w3: vec![0.0; n],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            cont: vec![0.0; 4 * n],
            zc: vec![Complex64::new(0.0, 0.0); n],
            lin: LinearSolver::new(n, n_diff),
            x: 0.0,
            hold: 0.0,
            dense_valid: false,
            faccon: 1.0,
            worst: 0,
            h_suggest: None,
            h_next: None,
            stats: Stats::default(),
            ev_old: Vec::new(),
            ev_left: Vec::new(),
            ev_new: Vec::new(),
            ev_trial: Vec::new(),
            ev_dir: Vec::new(),
            ev_fired: Vec::new(),
            ev_comp: Vec::new(),
            ev_general: false,
            ev_points: Vec::new(),
            alg_jac: false,
            reuse_jac: false,
            ye: vec![0.0; n],
        };
        s.set_options(opts)?;
        Ok(s)
    }

    /// Replace the options (validated).
    pub fn set_options(&mut self, opts: Options) -> Result<(), IntegratorError> {
        validate_options(&opts, self.n)?;
        // RADAU5 tolerance transformation.
        let expm = 2.0 / 3.0;
        self.rtol_t = 0.1 * opts.rtol.powf(expm);
        let quot = self.rtol_t / opts.rtol;
        for i in 0..self.n {
            let a = match &opts.atol {
                Tolerance::Scalar(a) => *a,
                Tolerance::PerComponent(v) => v[i],
            };
            self.atol_t[i] = a * quot;
        }
        self.fnewt = opts
            .newton_tol
            .unwrap_or_else(|| (10.0 * UROUND / self.rtol_t).max(0.03f64.min(self.rtol_t.sqrt())));
        self.lin.eliminate_singletons = opts.eliminate_singletons;
        if !opts.eliminate_singletons {
            // Nothing eliminated: the full matrices are factored.
            self.lin.reset_singletons();
        }
        self.opts = opts;
        Ok(())
    }

    pub fn options(&self) -> &Options {
        &self.opts
    }

    pub fn n(&self) -> usize {
        self.n
    }

    pub fn n_diff(&self) -> usize {
        self.n_diff
    }

    pub fn stats(&self) -> Stats {
        self.stats
    }

    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// Time the factorizations, solves and event location from now on (`true`, the
    /// totals reset) or stop timing (`false`, the default). See [`crate::timing`].
    pub fn set_timing(&mut self, on: bool) {
        self.lin.timing = on;
        self.lin.timings = Timings::default();
    }

    /// The totals timed since [`Radau5::set_timing`] (all zero when off).
    pub fn timings(&self) -> Timings {
        self.lin.timings
    }

    /// Step size the controller proposed after the last completed
    /// `integrate` call (useful as `h0` for a continuation without
    /// discontinuity).
    pub fn suggested_step(&self) -> Option<f64> {
        self.h_suggest
    }

    /// Initial step for the next [`Radau5::integrate`] call only (overrides
    /// [`Options::h0`] and [`Options::auto_h0`]; ignored with
    /// [`Options::fixed_step`]). Typical use after an event or switching
    /// instant that changes the dynamics only mildly:
    /// `solver.set_initial_step(solver.suggested_step())`, which continues
    /// with the controller's last proposal instead of restarting from a tiny
    /// step. `None` or a non-finite / non-positive value clears it.
    pub fn set_initial_step(&mut self, h0: Option<f64>) {
        self.h_next = h0.filter(|h| h.is_finite() && *h > 0.0);
    }

    /// Interval `[t_old, t]` of the last accepted step, on which
    /// [`Radau5::dense_output`] is valid.
    pub fn last_step(&self) -> Option<(f64, f64)> {
        self.dense_valid.then_some((self.x - self.hold, self.x))
    }

    /// Evaluate the continuous extension of the last accepted step at `t`
    /// (meaningful for `t` in [`Radau5::last_step`]; extrapolates otherwise).
    /// Returns false (and leaves `out` untouched) if no step has been taken
    /// or `out.len() != n`.
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> bool {
        if !self.dense_valid || out.len() != self.n {
            return false;
        }
        dense_eval(&self.cont, self.x, self.hold, t, out);
        true
    }

    fn check_system<S: DaeSystem + ?Sized>(&self, sys: &S) -> Result<(), IntegratorError> {
        if sys.n() != self.n || sys.n_diff() != self.n_diff {
            return Err(IntegratorError::InvalidInput(format!(
                "system has n = {}, n_diff = {}, workspace has n = {}, n_diff = {}",
                sys.n(),
                sys.n_diff(),
                self.n,
                self.n_diff
            )));
        }
        Ok(())
    }

    fn compute_scal(&mut self) {
        let rtol = self.rtol_t;
        for ((s, &a), &y) in self.scal.iter_mut().zip(&self.atol_t).zip(&self.y) {
            *s = a + rtol * y.abs();
        }
    }

    /// Make the algebraic components of `y` consistent at time `t`: Newton on
    /// `F_alg(t, y_diff, y_alg) = 0` in the algebraic unknowns, using the
    /// algebraic rows and columns of the analytic Jacobian; the differential
    /// components are left unchanged. Returns the number of Newton iterations.
    pub fn solve_algebraic<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &mut [f64],
        opts: &ConsistencyOptions,
    ) -> Result<usize, IntegratorError> {
        self.check_system(sys)?;
        if y.len() != self.n {
            return Err(IntegratorError::InvalidInput(format!(
                "y has length {}, expected {}",
                y.len(),
                self.n
            )));
        }
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t,
                h: 0.0,
                component: i,
            });
        }
        let (n, nd) = (self.n, self.n_diff);
        if nd == n {
            return Ok(0);
        }
        self.lin
            .prepare(sys)
            .map_err(IntegratorError::InvalidInput)?;
        let sys_err = |source| IntegratorError::System { t, h: 0.0, source };
        self.alg_jac = false;
        self.reuse_jac = false;
        let mut step_converged = false;
        for iter in 0..=opts.max_iter {
            sys.residual(t, y, &mut self.tmp).map_err(sys_err)?;
            self.stats.rhs_evals += 1;
            if let Some(i) = self.tmp.iter().position(|v| !v.is_finite()) {
                return Err(IntegratorError::NonFinite {
                    t,
                    h: 0.0,
                    component: i,
                });
            }
            let (mut rmax, mut worst) = (0.0, nd);
            for i in nd..n {
                if self.tmp[i].abs() > rmax {
                    rmax = self.tmp[i].abs();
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
            match self.lin.jacobian(sys, t, y) {
                Ok(()) => {}
                Err(JacobianError::System(source)) => return Err(sys_err(source)),
                Err(JacobianError::NonFinite(component)) => {
                    return Err(IntegratorError::NonFinite {
                        t,
                        h: 0.0,
                        component,
                    });
                }
            }
            self.stats.jacobian_evals += 1;
            self.stats.lu_factorizations += 1;
            self.lin
                .factor_algebraic()
                .map_err(|component| IntegratorError::SingularMatrix {
                    t,
                    h: 0.0,
                    component,
                })?;
            self.alg_jac = true;
            self.lin.solve_algebraic(&mut self.tmp);
            step_converged = true;
            for (yi, &d) in y[nd..].iter_mut().zip(&self.tmp[nd..]) {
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

    /// Start the next [`Radau5::integrate`] call with the Jacobian of the last
    /// [`Radau5::solve_algebraic`] call (taken at its last Newton iterate, with the
    /// system as it is now) instead of evaluating a new one; one-shot. Returns whether
    /// that Jacobian is available (the call computed one and nothing has replaced it);
    /// if not, the next call evaluates its own as usual. For a restart at an event
    /// after which only the mode of some algebraic equations changed: the consistent
    /// solve already evaluated the Jacobian there.
    pub fn reuse_restart_jacobian(&mut self) -> bool {
        self.reuse_jac = self.alg_jac;
        self.reuse_jac
    }

    /// The rates of the algebraic unknowns along the solution at a consistent point
    /// `(t, y)` of an index-1 DAE: `y_a' = -(∂F_a/∂y_a)^{-1} (∂F_a/∂y_d) y_d'`, with
    /// `y_d' = F_d(t, y)` (one residual evaluation) and the Jacobian and algebraic LU of
    /// the last [`Radau5::solve_algebraic`] call (its last Newton iterate: an estimate to
    /// the accuracy of that iterate). Writes `out[k - n_diff]` for each algebraic `k`
    /// (`out.len() == n - n_diff`) and returns true; returns false (and leaves `out`
    /// alone) when that Jacobian is not available ([`Radau5::reuse_restart_jacobian`]).
    pub fn algebraic_rates<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) -> Result<bool, IntegratorError> {
        let (n, nd) = (self.n, self.n_diff);
        if !self.alg_jac || y.len() != n || out.len() != n - nd {
            return Ok(false);
        }
        sys.residual(t, y, &mut self.tmp)
            .map_err(|source| IntegratorError::System { t, h: 0.0, source })?;
        self.stats.rhs_evals += 1;
        self.lin.mul_alg_diff(&self.tmp, &mut self.tmp2);
        self.lin.solve_algebraic(&mut self.tmp2);
        for (o, &v) in out.iter_mut().zip(&self.tmp2[nd..]) {
            *o = -v;
        }
        Ok(true)
    }

    /// Integrate from `t0` to exactly `t_end` (`t_end >= t0`).
    ///
    /// `y` holds the initial value on entry (its algebraic part should be
    /// consistent, see [`Radau5::solve_algebraic`]) and the state at
    /// [`Outcome::t`] on return: `y(t_end)`, or — if `out` returned
    /// [`Control::Stop`] or an event was located ([`Outcome::event`], see
    /// the module docs, *Events*) — the dense-output value at that time.
    ///
    /// `out(t, y)` is called for the pending points of `grid` as described in
    /// the module docs (`t0 < p ≤ t_end`, plus `p == t0` with `y0`). Values
    /// between steps come from the continuous extension; a point equal to a
    /// step end gets the step value itself.
    pub fn integrate<S, O>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        grid: &mut OutputGrid,
        mut out: O,
    ) -> Result<Outcome, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        let mut st = match self.start(sys, t0, y, t_end, grid, &mut out)? {
            Start::Done(outcome) => return Ok(outcome),
            Start::Run(st) => st,
        };
        loop {
            if !self.prepare_matrices(sys, &mut st)? {
                continue;
            }
            self.count_step(&mut st)?;
            let xph = if st.last { st.t_end } else { st.x + st.h };
            self.newton_start_values(st.h, st.first);
            let Some(newt) = self.solve_stages(sys, &mut st)? else {
                continue;
            };
            let (err, quot, hnew) = self.error_control(sys, &st, newt)?;
            if err < 1.0 {
                if let Some(outcome) =
                    self.accept_step(sys, &mut st, xph, err, quot, hnew, y, grid, &mut out)?
                {
                    return Ok(outcome);
                }
            } else {
                self.reject_step(&mut st, hnew);
            }
        }
    }

    /// Check the input, report the grid points at or before `t0`, evaluate `F` and the
    /// event functions at `t0` and choose the first step: the loop state of one
    /// [`Radau5::integrate`] call, or its outcome when there is nothing to integrate.
    fn start<S, O>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y: &[f64],
        t_end: f64,
        grid: &mut OutputGrid,
        out: &mut O,
    ) -> Result<Start, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        self.check_system(sys)?;
        let n = self.n;
        let nd = self.n_diff;
        if y.len() != n {
            return Err(IntegratorError::InvalidInput(format!(
                "y has length {}, expected {n}",
                y.len()
            )));
        }
        if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
            return Err(IntegratorError::InvalidInput(format!(
                "need finite t0 <= t_end (t0 = {t0}, t_end = {t_end})"
            )));
        }
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t: t0,
                h: 0.0,
                component: i,
            });
        }
        self.lin
            .prepare(sys)
            .map_err(IntegratorError::InvalidInput)?;
        self.dense_valid = false;
        self.ev_fired.clear();
        self.y.copy_from_slice(y);

        // Grid points at or before t0.
        while let Some(p) = grid.peek() {
            if p < t0 {
                grid.advance();
            } else if p == t0 {
                grid.advance();
                if out(p, y) == Control::Stop {
                    return Ok(Start::Done(Outcome {
                        t: t0,
                        stopped: true,
                        event: None,
                    }));
                }
            } else {
                break;
            }
        }
        if t_end == t0 {
            return Ok(Start::Done(Outcome {
                t: t0,
                stopped: false,
                event: None,
            }));
        }

        let opts = &self.opts;
        let fixed = opts.fixed_step;
        let n_err = if opts.algebraic_in_error || nd == 0 {
            n
        } else {
            nd
        };
        let x = t0;
        let hmax = opts.h_max.min(t_end - t0);
        let h_once = self.h_next.take();
        let auto_h0 = fixed.is_none() && h_once.is_none() && opts.h0.is_none() && opts.auto_h0;
        let mut h = fixed
            .or(h_once)
            .or(opts.h0)
            .unwrap_or(1e-6)
            .min(hmax)
            .min(t_end - t0);
        let mut last = false;
        if x + h * 1.0001 >= t_end {
            h = t_end - x;
            last = true;
        }

        // F at the initial point.
        self.eval_fy(sys, x, h)?;
        self.compute_scal();
        if auto_h0 {
            h = self.starting_step(sys, x, hmax)?.min(hmax).min(t_end - t0);
            last = x + h * 1.0001 >= t_end;
            if last {
                h = t_end - x;
            }
        }

        // Event functions at the initial point (buffers sized here, outside
        // the step loop; no reallocation when the count is unchanged).
        let m = sys.n_events();
        for v in [
            &mut self.ev_old,
            &mut self.ev_new,
            &mut self.ev_trial,
            &mut self.ev_left,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        self.ev_dir.clear();
        self.ev_dir.resize(m, 0);
        self.ev_fired.reserve(m);
        self.ev_comp.clear();
        self.ev_comp.resize(m, None);
        if m > 0 {
            sys.event_components(&mut self.ev_comp);
        }
        if let Some(k) = self.ev_comp.iter().flatten().find(|&&k| k >= self.n) {
            return Err(IntegratorError::InvalidInput(format!(
                "event component {k} out of range (n = {})",
                self.n
            )));
        }
        self.ev_general = self.ev_comp.iter().any(Option::is_none);
        self.ev_points.clear();
        self.ev_points
            .reserve(2 * m + self.opts.event_substeps.max(1));
        if m > 0 {
            sys.event_directions(&mut self.ev_dir);
            sys.events(x, &self.y, &mut self.ev_old)
                .map_err(|source| IntegratorError::System { t: x, h, source })?;
            if let Some(index) = self.ev_old.iter().position(|v| !v.is_finite()) {
                return Err(IntegratorError::EventNonFinite { t: x, index });
            }
        }

        self.faccon = 1.0;
        self.hold = h;
        self.worst = 0;
        // The reused Jacobian's singleton pattern was read when it was evaluated.
        let reuse = std::mem::take(&mut self.reuse_jac) && self.alg_jac;
        Ok(Start::Run(StepLoop {
            t_end,
            hmax,
            n_err,
            m,
            x,
            h,
            last,
            first: true,
            reject: false,
            caljac: false,
            theta: 0.0,
            nsing: 0,
            nonfinite_count: 0,
            naccpt: 0,
            hacc: h,
            erracc: 1.0,
            nsteps: 0,
            next: if reuse {
                Next::NewLu
            } else {
                Next::NewJacobian
            },
            h_lu: 0.0,
        }))
    }

    /// Jacobian and decompositions as `st.next` asks. `false` when a decomposition was
    /// singular and the step was shrunk (the loop tries again).
    fn prepare_matrices<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        st: &mut StepLoop,
    ) -> Result<bool, IntegratorError> {
        let (x, h) = (st.x, st.h);
        if let Next::NewJacobian = st.next {
            match self.lin.jacobian(sys, x, &self.y) {
                Ok(()) => {}
                Err(JacobianError::System(source)) => {
                    return Err(IntegratorError::System { t: x, h, source });
                }
                Err(JacobianError::NonFinite(component)) => {
                    return Err(IntegratorError::NonFinite { t: x, h, component });
                }
            }
            self.stats.jacobian_evals += 1;
            self.alg_jac = false;
            st.caljac = true;
            st.next = Next::NewLu;
        }
        if let Next::NewLu = st.next {
            st.h_lu = h;
            let fac1 = self.u1 / h;
            let alphn = self.alph / h;
            let betan = self.beta / h;
            let shift = Complex64::new(alphn, betan);
            self.stats.lu_factorizations += 1;
            let res = self.lin.factor(fac1, shift);
            if let Err(k) = res {
                st.nsing += 1;
                self.stats.newton_failures += 1;
                if st.nsing >= 5 || self.opts.fixed_step.is_some() {
                    return Err(IntegratorError::SingularMatrix {
                        t: x,
                        h,
                        component: k,
                    });
                }
                self.worst = k;
                st.h *= 0.5;
                st.reject = true;
                st.last = false;
                st.next = if st.caljac {
                    Next::NewLu
                } else {
                    Next::NewJacobian
                };
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Count one step attempt; fail on too many steps or a step size below `h_min` or
    /// the rounding of `x`.
    fn count_step(&mut self, st: &mut StepLoop) -> Result<(), IntegratorError> {
        let (x, h) = (st.x, st.h);
        let max_steps = self.opts.max_steps;
        st.nsteps += 1;
        self.stats.steps += 1;
        if st.nsteps > max_steps {
            return Err(IntegratorError::TooManySteps {
                t: x,
                h,
                component: self.worst,
                max_steps,
            });
        }
        if 0.1 * h.abs() <= x.abs() * UROUND || (h < self.opts.h_min && !st.last) {
            if st.nonfinite_count > 0 {
                // The step collapsed while the system kept returning NaN/Inf.
                return Err(IntegratorError::NonFinite {
                    t: x,
                    h,
                    component: self.worst,
                });
            }
            return Err(IntegratorError::StepSizeUnderflow {
                t: x,
                h,
                component: self.worst,
            });
        }
        Ok(())
    }

    /// Starting values of the stage increments `z` and their transforms `w` for a step
    /// of size `h`: zero on the first step, else the last step's collocation polynomial
    /// extrapolated.
    fn newton_start_values(&mut self, h: f64, first: bool) {
        let n = self.n;
        if first {
            for v in [
                &mut self.z1,
                &mut self.z2,
                &mut self.z3,
                &mut self.w1,
                &mut self.w2,
                &mut self.w3,
            ] {
                v.fill(0.0);
            }
        } else {
            let c3q = h / self.hold;
            let c1q = C1 * c3q;
            let c2q = C2 * c3q;
            let cont = &self.cont[..4 * n];
            let (z1, z2, z3) = (&mut self.z1[..n], &mut self.z2[..n], &mut self.z3[..n]);
            let (w1, w2, w3) = (&mut self.w1[..n], &mut self.w2[..n], &mut self.w3[..n]);
            for i in 0..n {
                let ak1 = cont[i + n];
                let ak2 = cont[i + 2 * n];
                let ak3 = cont[i + 3 * n];
                let z1i = c1q * (ak1 + (c1q - C2M1) * (ak2 + (c1q - C1M1) * ak3));
                let z2i = c2q * (ak1 + (c2q - C2M1) * (ak2 + (c2q - C1M1) * ak3));
                let z3i = c3q * (ak1 + (c3q - C2M1) * (ak2 + (c3q - C1M1) * ak3));
                z1[i] = z1i;
                z2[i] = z2i;
                z3[i] = z3i;
                w1[i] = TI11 * z1i + TI12 * z2i + TI13 * z3i;
                w2[i] = TI21 * z1i + TI22 * z2i + TI23 * z3i;
                w3[i] = TI31 * z1i + TI32 * z2i + TI33 * z3i;
            }
        }
    }

    /// The simplified Newton iteration of the step: its iteration count, or `None` when
    /// it failed and the loop retries (new matrices or a smaller step, as `st.next` and
    /// `st.h` now say).
    fn solve_stages<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        st: &mut StepLoop,
    ) -> Result<Option<usize>, IntegratorError> {
        let nit = self.opts.newton_max_iter;
        let thet = self.opts.jacobian_reuse_theta;
        let fixed = self.opts.fixed_step;
        let max_nonfinite = self.opts.max_nonfinite_retries;
        let (x, h) = (st.x, st.h);
        self.faccon = self.faccon.max(UROUND).powf(0.8);
        st.theta = thet.abs();
        let newton = self.newton(sys, x, h, self.u1 / h, nit, self.fnewt, &mut st.theta)?;
        let failure = match newton {
            NewtonResult::Converged { iters } => {
                st.nonfinite_count = 0;
                return Ok(Some(iters));
            }
            failure => failure,
        };
        self.stats.newton_failures += 1;
        let factor = match failure {
            NewtonResult::Shrink(f) => f,
            NewtonResult::NonFinite(i) => {
                st.nonfinite_count += 1;
                if st.nonfinite_count > max_nonfinite {
                    return Err(IntegratorError::NonFinite {
                        t: x,
                        h,
                        component: i,
                    });
                }
                0.5
            }
            _ => 0.5,
        };
        if h != st.h_lu && !matches!(failure, NewtonResult::NonFinite(_)) {
            // The matrices were those of another step size: refactor at
            // this one and retry before shrinking the step.
            st.reject = true;
            st.next = Next::NewLu;
            return Ok(None);
        }
        if fixed.is_some() {
            if !st.caljac {
                // Retry the same step with a fresh Jacobian.
                st.next = Next::NewJacobian;
                return Ok(None);
            }
            return Err(match failure {
                NewtonResult::NonFinite(i) => IntegratorError::NonFinite {
                    t: x,
                    h,
                    component: i,
                },
                _ => IntegratorError::NewtonFailure {
                    t: x,
                    h,
                    component: self.worst,
                },
            });
        }
        st.h *= factor;
        st.reject = true;
        st.last = false;
        st.next = if st.caljac {
            Next::NewLu
        } else {
            Next::NewJacobian
        };
        Ok(None)
    }

    /// Error control: the scaled error of the converged step (`newt` Newton iterations)
    /// and the step-size quotient `quot = h / hnew` with the proposed `hnew`.
    fn error_control<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        st: &StepLoop,
        newt: usize,
    ) -> Result<(f64, f64, f64), IntegratorError> {
        let nit = self.opts.newton_max_iter;
        let safe = self.opts.safety;
        let facl = 1.0 / self.opts.fac_min;
        let facr = 1.0 / self.opts.fac_max;
        let cfac = safe * (1 + 2 * nit) as f64;
        let h = st.h;
        let err = if self.opts.fixed_step.is_some() {
            0.0
        } else {
            self.estimate_error(sys, st.x, h, st.first || st.reject, st.n_err)?
        };
        let fac = safe.min(cfac / (newt + 2 * nit) as f64);
        let quot = facr.max(facl.min(err.powf(0.25) / fac));
        let hnew = h / quot;
        Ok((err, quot, hnew))
    }

    /// An accepted step to `xph` with error `err`: the predictive controller's step
    /// proposal, the new state and dense output, events located on the dense output,
    /// the output points of the step, and the plan of the next step. The outcome of the
    /// call when the step ends it (output stop, event, `t_end`).
    #[allow(clippy::too_many_arguments)]
    fn accept_step<S, O>(
        &mut self,
        sys: &mut S,
        st: &mut StepLoop,
        xph: f64,
        err: f64,
        quot: f64,
        hnew: f64,
        y: &mut [f64],
        grid: &mut OutputGrid,
        out: &mut O,
    ) -> Result<Option<Outcome>, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        let h = st.h;
        st.first = false;
        st.naccpt += 1;
        self.stats.accepted += 1;
        let hnew = self.predictive_step(st, err, quot, hnew);
        self.hold = h;
        let x_prev = st.x;
        st.x = xph;
        let x = xph;
        self.update_dense_output();
        self.x = x;
        self.dense_valid = true;
        if let Some(i) = self.y.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t: x,
                h,
                component: i,
            });
        }
        self.compute_scal();
        st.caljac = false;

        // Events: sign changes of g over (x_prev, x].
        let event_t = if st.m > 0 {
            let tk = tick(self.lin.timing);
            let r = self.step_events(sys, x_prev, x, h);
            self.lin.timings.add(tk, Part::Events);
            r?
        } else {
            None
        };
        let event = event_t.map(|_| self.ev_fired[0]);
        let upto = event_t.unwrap_or(x);
        if let Some(outcome) = self.emit_output(grid, out, y, upto, event_t, event) {
            return Ok(Some(outcome));
        }

        if let Some(te) = event_t {
            dense_eval(&self.cont, self.x, self.hold, te, &mut self.tmp);
            y.copy_from_slice(&self.tmp);
            self.stats.events += 1;
            self.h_suggest = Some(hnew.min(st.hmax));
            return Ok(Some(Outcome {
                t: te,
                stopped: false,
                event,
            }));
        }

        if st.last {
            y.copy_from_slice(&self.y);
            self.h_suggest = Some(hnew.min(st.hmax));
            return Ok(Some(Outcome {
                t: st.t_end,
                stopped: false,
                event: None,
            }));
        }
        self.plan_next_step(sys, st, hnew)?;
        Ok(None)
    }

    /// Gustafsson's predictive controller (when enabled): the step proposal after an
    /// accepted step of error `err` with the standard proposal `hnew = h / quot`.
    fn predictive_step(&mut self, st: &mut StepLoop, err: f64, quot: f64, hnew: f64) -> f64 {
        if !self.opts.predictive_controller {
            return hnew;
        }
        let safe = self.opts.safety;
        let facl = 1.0 / self.opts.fac_min;
        let facr = 1.0 / self.opts.fac_max;
        let h = st.h;
        let mut hnew = hnew;
        if st.naccpt > 1 {
            let facgus = (st.hacc / h) * (err * err / st.erracc).powf(0.25) / safe;
            let facgus = facr.max(facl.min(facgus));
            let quot = quot.max(facgus);
            hnew = h / quot;
        }
        st.hacc = h;
        st.erracc = err.max(1e-2);
        hnew
    }

    /// `y += z3` (the step's end value) and the coefficients of the collocation
    /// polynomial for dense output over the accepted step.
    fn update_dense_output(&mut self) {
        let n = self.n;
        let cont = &mut self.cont[..4 * n];
        let yv = &mut self.y[..n];
        let (z1, z2, z3) = (&self.z1[..n], &self.z2[..n], &self.z3[..n]);
        for i in 0..n {
            yv[i] += z3[i];
            let z1i = z1[i];
            let z2i = z2[i];
            let z3i = z3[i];
            cont[i] = yv[i];
            let c1 = (z2i - z3i) / C2M1;
            let ak = (z1i - z2i) / C1MC2;
            let acont3 = (ak - z1i / C1) / C2;
            let c2 = (ak - c1) / C1M1;
            cont[i + n] = c1;
            cont[i + 2 * n] = c2;
            cont[i + 3 * n] = c2 - acont3;
        }
    }

    /// Event location over the accepted step `(x_prev, x]` (of size `h`): the event
    /// functions at `x` and at `event_substeps - 1` interior points of the dense output,
    /// the earliest bracket refined by [`Radau5::locate_events`]. The event time, with
    /// the fired events in `ev_fired`; `ev_old` holds `g` at the right end otherwise.
    fn step_events<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x_prev: f64,
        x: f64,
        h: f64,
    ) -> Result<Option<f64>, IntegratorError> {
        let m = self.ev_old.len();
        let mut event_t = None;
        sys.events(x, &self.y, &mut self.ev_new)
            .map_err(|source| IntegratorError::System { t: x, h, source })?;
        if let Some(index) = self.ev_new.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::EventNonFinite { t: x, index });
        }
        self.event_test_points(x_prev, x);
        let mut a = x_prev;
        if !self.ev_points.is_empty() {
            // Test interior points first: the earliest bracket wins.
            self.ev_left.copy_from_slice(&self.ev_old);
            for p in 0..self.ev_points.len() {
                let s = self.ev_points[p];
                self.eval_events_dense(sys, s)?;
                let fired =
                    (0..m).any(|i| crossed(self.ev_left[i], self.ev_trial[i], self.ev_dir[i]));
                if fired {
                    self.ev_old.copy_from_slice(&self.ev_left);
                    self.ev_new.copy_from_slice(&self.ev_trial);
                    event_t = self.locate_events(sys, a, s)?;
                    break;
                }
                self.ev_left.copy_from_slice(&self.ev_trial);
                a = s;
            }
            if event_t.is_none() {
                // Last sub-interval (a, x]; ev_new still holds g(x).
                self.ev_old.copy_from_slice(&self.ev_left);
            }
        }
        if event_t.is_none() {
            event_t = self.locate_events(sys, a, x)?;
        }
        if event_t.is_none() {
            self.ev_old.copy_from_slice(&self.ev_new);
        }
        Ok(event_t)
    }

    /// Interior points of the accepted step `(x_prev, x)` at which the event functions
    /// are tested, ascending, into `ev_points`: for the component events the roots of
    /// the time derivative of each one's cubic (between them every such `g_i` is
    /// monotone, so the end values of each piece show every sign change), and while
    /// some event is general the `event_substeps - 1` uniform points.
    fn event_test_points(&mut self, x_prev: f64, x: f64) {
        self.ev_points.clear();
        if self.ev_general {
            let k_sub = self.opts.event_substeps.max(1);
            for k in 1..k_sub {
                self.ev_points
                    .push(x_prev + (x - x_prev) * (k as f64) / (k_sub as f64));
            }
        }
        let n = self.n;
        let h = self.hold;
        // p(s) = c0 + s (c1 + (s - a) (c2 + (s - b) c3)), s = (t - x) / h in [-1, 0]
        // (see `dense_eval`): p'(s) = d1 + d2 s + d3 s^2.
        let (a, b) = (C2M1, C1M1);
        for &k in self.ev_comp.iter().flatten() {
            let (c1, c2, c3) = (self.cont[k + n], self.cont[k + 2 * n], self.cont[k + 3 * n]);
            let d1 = c1 - a * c2 + a * b * c3;
            let d2 = 2.0 * (c2 - (a + b) * c3);
            let d3 = 3.0 * c3;
            let mut push = |s: f64| {
                let t = x + s * h;
                if s.is_finite() && t > x_prev && t < x {
                    self.ev_points.push(t);
                }
            };
            if d3 == 0.0 {
                if d2 != 0.0 {
                    push(-d1 / d2);
                }
                continue;
            }
            let disc = d2 * d2 - 4.0 * d3 * d1;
            if disc < 0.0 {
                continue;
            }
            // Roots without cancellation: q = -(d2 + sign(d2) sqrt(disc)) / 2.
            let q = -0.5 * (d2 + d2.signum() * disc.sqrt());
            if q != 0.0 {
                push(q / d3);
                push(d1 / q);
            } else {
                push(0.0);
            }
        }
        self.ev_points.sort_unstable_by(f64::total_cmp);
        self.ev_points.dedup();
    }

    /// Dense output: `out` at the pending grid points up to `upto` in the accepted step
    /// (the step value itself at its end). The outcome when `out` stops the run, with
    /// `y` set to the value at that point.
    fn emit_output<O>(
        &mut self,
        grid: &mut OutputGrid,
        out: &mut O,
        y: &mut [f64],
        upto: f64,
        event_t: Option<f64>,
        event: Option<EventInfo>,
    ) -> Option<Outcome>
    where
        O: FnMut(f64, &[f64]) -> Control,
    {
        let x = self.x;
        while let Some(p) = grid.peek() {
            if p > upto {
                break;
            }
            grid.advance();
            // An event located exactly at a stopping output point is
            // reported with it (otherwise it would be lost on restart).
            let ev = if Some(p) == event_t { event } else { None };
            let value = if p == x {
                &self.y
            } else {
                dense_eval(&self.cont, self.x, self.hold, p, &mut self.tmp);
                &self.tmp
            };
            if out(p, value) == Control::Stop {
                y.copy_from_slice(value);
                self.finish_stop(ev.is_some());
                return Some(Outcome {
                    t: p,
                    stopped: true,
                    event: ev,
                });
            }
        }
        None
    }

    /// After an accepted step that does not end the call: `F` at the new point and the
    /// next step size and matrices (reuse the LU while `h` stays in the band and Newton
    /// contracted well).
    fn plan_next_step<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        st: &mut StepLoop,
        hnew: f64,
    ) -> Result<(), IntegratorError> {
        let (x, h) = (st.x, st.h);
        let thet = self.opts.jacobian_reuse_theta;
        let (quot1, quot2) = self.opts.lu_reuse_band;
        self.eval_fy(sys, x, h)?;
        let mut hnew = hnew.min(st.hmax);
        if st.reject {
            hnew = hnew.min(h);
        }
        st.reject = false;
        if let Some(hf) = self.opts.fixed_step {
            hnew = hf;
        }
        if x + hnew * 1.0001 >= st.t_end {
            st.h = st.t_end - x;
            st.last = true;
        } else {
            let qt = hnew / h;
            if st.theta <= thet && qt >= quot1 && qt <= quot2 {
                st.next = Next::ReuseLu;
                return Ok(());
            }
            st.h = hnew;
        }
        st.next = if st.theta <= thet {
            Next::NewLu
        } else {
            Next::NewJacobian
        };
        if st.next == Next::NewLu && self.stale_ok(st.h, st.h_lu) {
            st.next = Next::ReuseLu;
        }
        Ok(())
    }

    /// A rejected step: retry with `hnew` (a tenth of the step on the first step).
    fn reject_step(&mut self, st: &mut StepLoop, hnew: f64) {
        st.reject = true;
        st.last = false;
        if st.first {
            st.h *= 0.1;
        } else {
            st.h = hnew;
        }
        self.stats.rejected += 1;
        st.next = if st.caljac {
            Next::NewLu
        } else {
            Next::NewJacobian
        };
        if st.next == Next::NewLu && self.stale_ok(st.h, st.h_lu) {
            st.next = Next::ReuseLu;
        }
    }

    /// `fy = F(x, y)` at the current point (`h` for the error report); non-finite
    /// values are an error.
    fn eval_fy<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x: f64,
        h: f64,
    ) -> Result<(), IntegratorError> {
        sys.residual(x, &self.y, &mut self.fy)
            .map_err(|source| IntegratorError::System { t: x, h, source })?;
        self.stats.rhs_evals += 1;
        if let Some(i) = self.fy.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::NonFinite {
                t: x,
                h,
                component: i,
            });
        }
        Ok(())
    }

    /// Keep the LU factored at `h_lu` for a step `h` (`Options::lu_stale_band`)?
    fn stale_ok(&self, h: f64, h_lu: f64) -> bool {
        let (stale_lo, stale_hi) = self.opts.lu_stale_band;
        h != h_lu && h >= stale_lo * h_lu && h <= stale_hi * h_lu
    }

    /// Hairer's starting-step heuristic (`HINIT` of `DOP853`) on the
    /// differential components, with `fy = F(x, y)` and `scal` set. Uses the
    /// exponent 1/4 of the embedded error estimate. One residual evaluation.
    fn starting_step<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x: f64,
        hmax: f64,
    ) -> Result<f64, IntegratorError> {
        starting_step(
            sys,
            x,
            &self.y,
            &self.fy,
            &self.scal,
            self.n_diff,
            hmax,
            0.25,
            &mut self.tmp,
            &mut self.tmp2,
            &mut self.stats,
        )
    }

    /// Bookkeeping when the output callback stopped the integration: an event
    /// at the stopping point counts, an event beyond it is forgotten (it is
    /// found again when the caller continues).
    fn finish_stop(&mut self, with_event: bool) {
        if with_event {
            self.stats.events += 1;
        } else {
            self.ev_fired.clear();
        }
    }

    /// Events fired at the time returned by the last [`Radau5::integrate`]
    /// call, sorted by index (empty if that call returned no event). The
    /// first one is [`Outcome::event`].
    pub fn fired_events(&self) -> &[EventInfo] {
        &self.ev_fired
    }

    /// Evaluate the event functions on the dense-output state at `t` into
    /// `ev_trial`.
    fn eval_events_dense<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
    ) -> Result<(), IntegratorError> {
        dense_eval(&self.cont, self.x, self.hold, t, &mut self.ye);
        sys.events(t, &self.ye, &mut self.ev_trial)
            .map_err(|source| IntegratorError::System {
                t,
                h: self.hold,
                source,
            })?;
        if let Some(index) = self.ev_trial.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::EventNonFinite { t, index });
        }
        Ok(())
    }

    /// On `(x_prev, b_end]` inside the accepted step, with `ev_old = g(x_prev)`
    /// and `ev_new = g(b_end)`: locate the earliest event time in the step (if
    /// any fires), leaving `ev_new = g(t_event)` and the fired events in
    /// `ev_fired`.
    fn locate_events<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x_prev: f64,
        b_end: f64,
    ) -> Result<Option<f64>, IntegratorError> {
        let m = self.ev_old.len();
        let mut b = b_end;
        let mut any = false;
        for i in 0..m {
            let go = self.ev_old[i];
            // `ev_new` holds g at the current right end `b`; an event whose
            // sign has not changed on (x_prev, b] cannot be the earliest.
            if !crossed(go, self.ev_new[i], self.ev_dir[i]) {
                continue;
            }
            any = true;
            b = self.illinois(sys, i, x_prev, go, b)?;
        }
        if !any {
            return Ok(None);
        }
        self.ev_fired.clear();
        for i in 0..m {
            let go = self.ev_old[i];
            if crossed(go, self.ev_new[i], self.ev_dir[i]) {
                self.ev_fired.push(EventInfo {
                    index: i,
                    t: b,
                    direction: if go < 0.0 { 1 } else { -1 },
                });
            }
        }
        debug_assert!(!self.ev_fired.is_empty());
        Ok(Some(b))
    }

    /// Illinois (modified regula falsi) for event `i` on `[a, b]`, where
    /// `g_i(a) = fa ≠ 0` and `g_i(b) = ev_new[i]` is zero or of the opposite
    /// sign. Returns the right end of the final bracket (width ≤ tolerance),
    /// keeping `ev_new = g(b)`. A bisection step is forced whenever three
    /// iterations failed to halve the bracket, so convergence is guaranteed.
    fn illinois<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        i: usize,
        mut a: f64,
        mut fa: f64,
        mut b: f64,
    ) -> Result<f64, IntegratorError> {
        const MAX_ITER: usize = 500;
        let positive = fa > 0.0;
        let mut fb = self.ev_new[i];
        let mut side = 0i8;
        let mut bisect = false;
        let mut width_ref = b - a;
        let h = self.hold;
        for iter in 1..=MAX_ITER {
            let tol = self.opts.event_tol.max(4.0 * UROUND * (b.abs() + h.abs()));
            if b - a <= tol || self.ev_new[i] == 0.0 {
                break;
            }
            let half = 0.5 * tol;
            let c = if bisect {
                0.5 * (a + b)
            } else {
                b - fb * (b - a) / (fb - fa)
            };
            let c = if c.is_finite() { c } else { 0.5 * (a + b) };
            // Stay at least half a tolerance inside the bracket.
            let c = c.clamp(a + half, b - half);
            self.eval_events_dense(sys, c)?;
            let fc = self.ev_trial[i];
            if fc == 0.0 || (fc > 0.0) != positive {
                b = c;
                fb = fc;
                self.ev_new.copy_from_slice(&self.ev_trial);
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
            bisect = false;
            if iter % 3 == 0 {
                bisect = b - a > 0.5 * width_ref;
                width_ref = b - a;
            }
        }
        Ok(b)
    }

    /// Simplified Newton iteration for the stage equations. On entry `z*`/`w*`
    /// hold starting values; on convergence `z*` hold the stage increments.
    #[allow(clippy::too_many_arguments)]
    fn newton<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x: f64,
        h: f64,
        fac1: f64,
        nit: usize,
        fnewt: f64,
        theta: &mut f64,
    ) -> Result<NewtonResult, IntegratorError> {
        let fixed_step = self.opts.fixed_step.is_some();
        let n = self.n;
        let nd = self.n_diff;
        let alphn = self.alph / h;
        let betan = self.beta / h;
        let mut newt = 0usize;
        let mut dynold = 0.0f64;
        let mut thqold = 0.0f64;
        loop {
            if newt >= nit {
                return Ok(NewtonResult::Fail);
            }
            // Stage residuals F(x + c_k h, y + z_k) into z_k.
            for (ck, z) in [(C1, &mut self.z1), (C2, &mut self.z2), (1.0, &mut self.z3)] {
                for ((t, &yi), &zi) in self.tmp.iter_mut().zip(&self.y).zip(z.iter()) {
                    *t = yi + zi;
                }
                sys.residual(x + ck * h, &self.tmp, z)
                    .map_err(|source| IntegratorError::System { t: x, h, source })?;
                self.stats.rhs_evals += 1;
                if let Some(i) = z.iter().position(|v| !v.is_finite()) {
                    self.worst = i;
                    return Ok(NewtonResult::NonFinite(i));
                }
            }
            // Transform, form right-hand sides, solve.
            {
                let (z1, z2, z3) = (&mut self.z1[..n], &self.z2[..n], &self.z3[..n]);
                let (w1, w2, w3) = (&self.w1[..n], &self.w2[..n], &self.w3[..n]);
                let zc = &mut self.zc[..n];
                for i in 0..n {
                    let (a1, a2, a3) = (z1[i], z2[i], z3[i]);
                    let mut r1 = TI11 * a1 + TI12 * a2 + TI13 * a3;
                    let mut r2 = TI21 * a1 + TI22 * a2 + TI23 * a3;
                    let mut r3 = TI31 * a1 + TI32 * a2 + TI33 * a3;
                    if i < nd {
                        let (s1, s2, s3) = (-w1[i], -w2[i], -w3[i]);
                        r1 += s1 * fac1;
                        r2 += s2 * alphn - s3 * betan;
                        r3 += s3 * alphn + s2 * betan;
                    }
                    z1[i] = r1;
                    zc[i] = Complex64::new(r2, r3);
                }
            }
            self.lin.solve_real(&mut self.z1);
            self.lin.solve_complex(&mut self.zc);
            for ((z2, z3), c) in self.z2.iter_mut().zip(self.z3.iter_mut()).zip(&self.zc) {
                *z2 = c.re;
                *z3 = c.im;
            }
            self.stats.newton_iters += 1;
            newt += 1;

            let mut sum = 0.0;
            let mut wmax = -1.0;
            {
                let (z1, z2, z3) = (&self.z1[..n], &self.z2[..n], &self.z3[..n]);
                let scal = &self.scal[..n];
                for i in 0..n {
                    let s = scal[i];
                    let q = (z1[i] / s).powi(2) + (z2[i] / s).powi(2) + (z3[i] / s).powi(2);
                    sum += q;
                    if q > wmax {
                        wmax = q;
                        self.worst = i;
                    }
                }
            }
            let dyno = (sum / (3 * n) as f64).sqrt();
            if !dyno.is_finite() {
                return Ok(NewtonResult::NonFinite(self.worst));
            }

            if newt > 1 && newt < nit {
                let thq = dyno / dynold;
                *theta = if newt == 2 {
                    thq
                } else {
                    (thq * thqold).sqrt()
                };
                thqold = thq;
                if *theta < 0.99 {
                    self.faccon = *theta / (1.0 - *theta);
                    let dyth = self.faccon * dyno * theta.powi((nit - 1 - newt) as i32) / fnewt;
                    if dyth >= 1.0 && !fixed_step {
                        let qnewt = dyth.clamp(1e-4, 20.0);
                        let hhfac = 0.8 * qnewt.powf(-1.0 / (4.0 + (nit - 1 - newt) as f64));
                        return Ok(NewtonResult::Shrink(hhfac));
                    }
                } else {
                    return Ok(NewtonResult::Fail);
                }
            }
            dynold = dyno.max(UROUND);
            {
                let (z1, z2, z3) = (&mut self.z1[..n], &mut self.z2[..n], &mut self.z3[..n]);
                let (w1, w2, w3) = (&mut self.w1[..n], &mut self.w2[..n], &mut self.w3[..n]);
                for i in 0..n {
                    let f1 = w1[i] + z1[i];
                    let f2 = w2[i] + z2[i];
                    let f3 = w3[i] + z3[i];
                    w1[i] = f1;
                    w2[i] = f2;
                    w3[i] = f3;
                    z1[i] = T11 * f1 + T12 * f2 + T13 * f3;
                    z2[i] = T21 * f1 + T22 * f2 + T23 * f3;
                    z3[i] = T31 * f1 + f2;
                }
            }
            if self.faccon * dyno <= fnewt {
                return Ok(NewtonResult::Converged { iters: newt });
            }
        }
    }

    /// Embedded error estimate filtered by `((γ₀/h) M − J)⁻¹` (the real LU), with
    /// the refinement of RADAU5 after the first or a rejected step.
    fn estimate_error<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x: f64,
        h: f64,
        refine: bool,
        n_err: usize,
    ) -> Result<f64, IntegratorError> {
        let n = self.n;
        let nd = self.n_diff;
        let (hee1, hee2, hee3) = (DD1 / h, DD2 / h, DD3 / h);
        {
            let (z1, z2, z3) = (&self.z1[..n], &self.z2[..n], &self.z3[..n]);
            let (tmp, tmp2, fy) = (&mut self.tmp[..n], &mut self.tmp2[..n], &self.fy[..n]);
            for i in 0..n {
                let v = hee1 * z1[i] + hee2 * z2[i] + hee3 * z3[i];
                // tmp2 = M·(Σ e_k z_k)/h
                tmp2[i] = if i < nd { v } else { 0.0 };
                tmp[i] = tmp2[i] + fy[i];
            }
        }
        self.lin.solve_real(&mut self.tmp);
        let mut err = self.error_norm(n_err);
        if err >= 1.0 && refine {
            // tmp ← F(x, y + tmp) + tmp2, filtered again.
            for i in 0..n {
                self.w1[i] = self.y[i] + self.tmp[i];
            }
            sys.residual(x, &self.w1, &mut self.w2)
                .map_err(|source| IntegratorError::System { t: x, h, source })?;
            self.stats.rhs_evals += 1;
            if self.w2.iter().all(|v| v.is_finite()) {
                for i in 0..n {
                    self.tmp[i] = self.w2[i] + self.tmp2[i];
                }
                self.lin.solve_real(&mut self.tmp);
                err = self.error_norm(n_err);
            }
        }
        Ok(err)
    }

    /// RMS norm of `tmp[..n_err] / scal`, records the worst component; never
    /// below 1e-10, non-finite mapped to a huge value (forcing rejection).
    fn error_norm(&mut self, n_err: usize) -> f64 {
        let mut sum = 0.0;
        let mut qmax = -1.0;
        let (tmp, scal) = (&self.tmp[..n_err], &self.scal[..n_err]);
        for i in 0..n_err {
            let q = (tmp[i] / scal[i]).powi(2);
            sum += q;
            if q > qmax {
                qmax = q;
                self.worst = i;
            }
        }
        let err = (sum / n_err as f64).sqrt();
        if err.is_finite() {
            err.max(1e-10)
        } else {
            1e10
        }
    }
}
