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
//! The problem API it implements (the DAE, options, output grids across consecutive
//! calls, events and their semantics) is [`crate::problem`], re-exported here.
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

use crate::init;
use crate::method::Core;
pub use crate::method::Stepper;
use crate::output::Accepted;
use crate::problem::UROUND;
pub use crate::problem::{
    ConsistencyOptions, Control, DaeSystem, EventInfo, IntegratorError, MAX_UNIFORM_POINTS,
    Options, Outcome, OutputGrid, Stats, SystemError, Tolerance,
};
pub use crate::sparse::SparsePattern;
use crate::start;
use crate::stepsize::Predictive;
use crate::timing::{Part, tick};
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

/// Radau IIA (order 5) integrator workspace for systems of a fixed size.
///
/// Create once with [`Radau5::new`] and reuse for any number of
/// [`Radau5::integrate`] calls (each call restarts the method).
#[derive(Debug, Clone)]
pub struct Radau5 {
    n: usize,
    n_diff: usize,
    /// Options, counters, linear solver, events and step proposals ([`Core`]).
    pub(crate) core: Core,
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
    // dense output of the last accepted step [x_old, x]
    x: f64,
    hold: f64,
    dense_valid: bool,
    faccon: f64,
    worst: usize,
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
    /// Gustafsson's controller: the accepted steps and the last one's size and error.
    pred: Predictive,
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
            core: Core::new(n, n_diff),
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
            x: 0.0,
            hold: 0.0,
            dense_valid: false,
            faccon: 1.0,
            worst: 0,
            reuse_jac: false,
        };
        s.set_options(opts)?;
        Ok(s)
    }

    /// Replace the options (validated), with RADAU5's tolerance transformation.
    pub fn set_options(&mut self, opts: Options) -> Result<(), IntegratorError> {
        self.core.set_options(opts)?;
        let opts = &self.core.opts;
        // RADAU5 tolerance transformation.
        let expm = 2.0 / 3.0;
        self.rtol_t = 0.1 * opts.rtol.powf(expm);
        let quot = self.rtol_t / opts.rtol;
        for (t, &a) in self.atol_t.iter_mut().zip(&self.core.atol) {
            *t = a * quot;
        }
        self.fnewt = opts
            .newton_tol
            .unwrap_or_else(|| (10.0 * UROUND / self.rtol_t).max(0.03f64.min(self.rtol_t.sqrt())));
        Ok(())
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

    fn compute_scal(&mut self) {
        let rtol = self.rtol_t;
        for ((s, &a), &y) in self.scal.iter_mut().zip(&self.atol_t).zip(&self.y) {
            *s = a + rtol * y.abs();
        }
    }

    /// Make the algebraic components of `y` consistent at time `t`: Newton on
    /// `F_alg(t, y_diff, y_alg) = 0` in the algebraic unknowns, using the
    /// algebraic rows and columns of the analytic Jacobian; the differential
    /// components are left unchanged. Returns the number of Newton iterations
    /// (the shared solve of `init`).
    pub fn solve_algebraic<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &mut [f64],
        opts: &ConsistencyOptions,
    ) -> Result<usize, IntegratorError> {
        self.reuse_jac = false;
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

    /// Start the next [`Radau5::integrate`] call with the Jacobian of the last
    /// [`Radau5::solve_algebraic`] call (taken at its last Newton iterate, with the
    /// system as it is now) instead of evaluating a new one; one-shot. Returns whether
    /// that Jacobian is available (the call computed one and nothing has replaced it);
    /// if not, the next call evaluates its own as usual. For a restart at an event
    /// after which only the mode of some algebraic equations changed: the consistent
    /// solve already evaluated the Jacobian there.
    pub fn reuse_restart_jacobian(&mut self) -> bool {
        self.reuse_jac = self.core.lin.algebraic_current;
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
        if !self.core.lin.algebraic_current || y.len() != n || out.len() != n - nd {
            return Ok(false);
        }
        sys.residual(t, y, &mut self.tmp)
            .map_err(|source| IntegratorError::System { t, h: 0.0, source })?;
        self.core.stats.rhs_evals += 1;
        init::algebraic_rates(&mut self.core.lin, &self.tmp, None, &mut self.tmp2);
        out.copy_from_slice(&self.tmp2[nd..]);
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
        self.dense_valid = false;
        let first = match self.core.begin(sys, t0, y, t_end, grid, out)? {
            start::Begin::Done(done) => return Ok(Start::Done(done)),
            start::Begin::Run(first) => first,
        };
        self.y.copy_from_slice(y);
        let (hmax, x) = (first.hmax, t0);
        let (mut h, mut last) = start::clip_to_end(x, first.h, t_end);
        // F at the initial point.
        self.eval_fy(sys, x, h)?;
        self.compute_scal();
        if first.auto {
            let h0 = self.starting_step(sys, x, hmax)?.min(hmax).min(t_end - t0);
            (h, last) = start::clip_to_end(x, h0, t_end);
        }
        // Event functions at the initial point (buffers sized outside the step loop).
        let (substeps, ev_tol) = (self.core.opts.event_substeps, self.core.opts.event_tol);
        self.core.ev.start(sys, x, &self.y, h, substeps, ev_tol)?;
        self.faccon = 1.0;
        self.hold = h;
        self.worst = 0;
        // The reused Jacobian's singleton pattern was read when it was evaluated.
        let reuse = std::mem::take(&mut self.reuse_jac) && self.core.lin.algebraic_current;
        Ok(Start::Run(StepLoop {
            t_end,
            hmax,
            n_err: first.n_err,
            m: self.core.ev.m(),
            x,
            h,
            last,
            first: true,
            reject: false,
            caljac: false,
            theta: 0.0,
            nsing: 0,
            nonfinite_count: 0,
            pred: Predictive::new(h),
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
            init::jacobian(&mut self.core.lin, &mut self.core.stats, sys, x, &self.y, h)?;
            st.caljac = true;
            st.next = Next::NewLu;
        }
        if let Next::NewLu = st.next {
            st.h_lu = h;
            let fac1 = self.u1 / h;
            let alphn = self.alph / h;
            let betan = self.beta / h;
            let shift = Complex64::new(alphn, betan);
            self.core.stats.lu_factorizations += 1;
            let res = self.core.lin.factor(fac1, shift);
            if let Err(k) = res {
                st.nsing += 1;
                self.core.stats.newton_failures += 1;
                if st.nsing >= 5 || self.core.opts.fixed_step.is_some() {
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
        let too_small = start::too_small(&self.core.opts, st.x, st.h, st.last);
        start::count_step(
            &self.core.opts,
            &mut self.core.stats,
            &mut st.nsteps,
            st.x,
            st.h,
            too_small,
            st.nonfinite_count > 0,
            self.worst,
        )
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
        let nit = self.core.opts.newton_max_iter;
        let thet = self.core.opts.jacobian_reuse_theta;
        let fixed = self.core.opts.fixed_step;
        let max_nonfinite = self.core.opts.max_nonfinite_retries;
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
        self.core.stats.newton_failures += 1;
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
        let nit = self.core.opts.newton_max_iter;
        let safe = self.core.opts.safety;
        let facl = 1.0 / self.core.opts.fac_min;
        let facr = 1.0 / self.core.opts.fac_max;
        let cfac = safe * (1 + 2 * nit) as f64;
        let h = st.h;
        let err = if self.core.opts.fixed_step.is_some() {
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
        self.core.stats.accepted += 1;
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
            let tk = tick(self.core.lin.timing);
            let r = self.step_events(sys, x_prev, x, h);
            self.core.lin.timings.add(tk, Part::Events);
            r?
        } else {
            None
        };
        let (cont, x_end, hold) = (&self.cont, self.x, self.hold);
        let step = Accepted {
            x,
            y_end: &self.y,
            dense: |t: f64, o: &mut [f64]| dense_eval(cont, x_end, hold, t, o),
            event_t,
            last: st.last,
            t_end: st.t_end,
            h_suggest: hnew.min(st.hmax),
            suggest_on_stop: false,
        };
        if let Some(outcome) = self.core.conclude(grid, out, y, &mut self.tmp, step) {
            return Ok(Some(outcome));
        }
        self.plan_next_step(sys, st, hnew)?;
        Ok(None)
    }

    /// Gustafsson's predictive controller (when enabled): the step proposal after an
    /// accepted step of error `err` with the standard proposal `hnew = h / quot`.
    fn predictive_step(&mut self, st: &mut StepLoop, err: f64, quot: f64, hnew: f64) -> f64 {
        st.pred.accept(&self.core.opts, st.h, err, quot, hnew, 0.25)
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

    /// Event location over the accepted step `(x_prev, x]` (of size `h`) by the shared
    /// [`EventTracker`] on the collocation polynomial: the event time, with the fired
    /// events listed by the tracker.
    fn step_events<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x_prev: f64,
        x: f64,
        h: f64,
    ) -> Result<Option<f64>, IntegratorError> {
        self.core.ev.begin_points(x_prev, x);
        self.component_event_points(x_prev, x);
        let (cont, x_end, hold) = (&self.cont, self.x, self.hold);
        let dense = |t: f64, out: &mut [f64]| dense_eval(cont, x_end, hold, t, out);
        self.core.ev.step(sys, x_prev, x, h, &self.y, &dense)
    }

    /// The critical points of the component events in the accepted step `(x_prev, x)`,
    /// pushed to the tracker's test points: the roots of the time derivative of each
    /// one's cubic (between them every such `g_i` is monotone, so the end values of each
    /// piece show every sign change).
    fn component_event_points(&mut self, x_prev: f64, x: f64) {
        let n = self.n;
        let h = self.hold;
        // p(s) = c0 + s (c1 + (s - a) (c2 + (s - b) c3)), s = (t - x) / h in [-1, 0]
        // (see `dense_eval`): p'(s) = d1 + d2 s + d3 s^2.
        let (a, b) = (C2M1, C1M1);
        for e in 0..self.core.ev.components().len() {
            let Some(k) = self.core.ev.components()[e] else {
                continue;
            };
            let (c1, c2, c3) = (self.cont[k + n], self.cont[k + 2 * n], self.cont[k + 3 * n]);
            let d1 = c1 - a * c2 + a * b * c3;
            let d2 = 2.0 * (c2 - (a + b) * c3);
            let d3 = 3.0 * c3;
            let mut push = |s: f64| {
                let t = x + s * h;
                if s.is_finite() && t > x_prev && t < x {
                    self.core.ev.points.push(t);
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
        let thet = self.core.opts.jacobian_reuse_theta;
        let (quot1, quot2) = self.core.opts.lu_reuse_band;
        self.eval_fy(sys, x, h)?;
        let mut hnew = hnew.min(st.hmax);
        if st.reject {
            hnew = hnew.min(h);
        }
        st.reject = false;
        if let Some(hf) = self.core.opts.fixed_step {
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
        // A slow contraction with matrices of another step size (`lu_stale_band`) says
        // the matrices are stale, not the Jacobian: refactor at the new step first.
        let stale_used = h != st.h_lu;
        st.next = if st.theta <= thet || stale_used {
            Next::NewLu
        } else {
            Next::NewJacobian
        };
        if st.next == Next::NewLu && st.theta <= thet && self.stale_ok(st.h, st.h_lu) {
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
        self.core.stats.rejected += 1;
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
        init::residual(sys, &mut self.core.stats, x, &self.y, &mut self.fy, h)
    }

    /// Keep the LU factored at `h_lu` for a step `h` (`Options::lu_stale_band`)?
    fn stale_ok(&self, h: f64, h_lu: f64) -> bool {
        let (stale_lo, stale_hi) = self.core.opts.lu_stale_band;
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
        start::starting_step(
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
            &mut self.core.stats,
        )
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
        let fixed_step = self.core.opts.fixed_step.is_some();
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
                self.core.stats.rhs_evals += 1;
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
            self.core.lin.solve_real(&mut self.z1);
            self.core.lin.solve_complex(&mut self.zc);
            for ((z2, z3), c) in self.z2.iter_mut().zip(self.z3.iter_mut()).zip(&self.zc) {
                *z2 = c.re;
                *z3 = c.im;
            }
            self.core.stats.newton_iters += 1;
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
        self.core.lin.solve_real(&mut self.tmp);
        let mut err = self.error_norm(n_err);
        if err >= 1.0 && refine {
            // tmp ← F(x, y + tmp) + tmp2, filtered again.
            for i in 0..n {
                self.w1[i] = self.y[i] + self.tmp[i];
            }
            sys.residual(x, &self.w1, &mut self.w2)
                .map_err(|source| IntegratorError::System { t: x, h, source })?;
            self.core.stats.rhs_evals += 1;
            if self.w2.iter().all(|v| v.is_finite()) {
                for i in 0..n {
                    self.tmp[i] = self.w2[i] + self.tmp2[i];
                }
                self.core.lin.solve_real(&mut self.tmp);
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

impl Stepper for Radau5 {
    crate::method::forward_common!();
    fn reuse_restart_jacobian(&mut self) -> bool {
        Radau5::reuse_restart_jacobian(self)
    }
    fn algebraic_rates(
        &mut self,
        sys: &mut dyn DaeSystem,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) -> Result<bool, IntegratorError> {
        Radau5::algebraic_rates(self, sys, t, y, out)
    }
}
