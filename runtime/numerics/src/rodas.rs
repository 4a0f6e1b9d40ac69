//! Linearly implicit Rosenbrock–Wanner integrator Rodas5P for semi-explicit index-1
//! DAEs `M y' = F(t, y)`, `M = diag(1, …, 1, 0, …, 0)`: the problem class, the
//! [`DaeSystem`] trait, [`Options`], [`OutputGrid`], [`Control`], [`Stats`](crate::problem::Stats) and
//! [`crate::problem::EventInfo`] semantics of [`crate::problem`] (read its module docs:
//! output grids across piecewise calls, events, consistent restarts).
//!
//! # Method
//!
//! G. Steinebach, *Construction of Rosenbrock–Wanner method Rodas5P and numerical
//! benchmarks within the Julia Differential Equations package*, BIT Numer. Math. 63, 27
//! (2023): 8 stages, order 5 with an embedded order-4 solution, stiffly accurate and
//! L-stable, with the order conditions for index-1 DAEs with a singular mass matrix
//! satisfied (the method PowerSimulationsDynamics.jl uses for such DAEs). One step from
//! `(x, y)` with the exact Jacobian `J = ∂F/∂y(x, y)`:
//!
//! ```text
//! (M/(hγ) − J) k_i = F(x + c_i h, y + Σ_{j<i} a_ij k_j) + h d_i ∂F/∂t + M Σ_{j<i} (C_ij/h) k_j
//! y_new = y + Σ_{j<8} a_8j k_j + k_8,        error estimate k_8
//! ```
//!
//! one Jacobian, one LU of `M/(hγ) − J` (the shared linear solver: dense with
//! singleton rows eliminated, or faer's sparse LU for a system with a pattern), 8
//! residuals and 8 solves per step, no Newton iteration. `∂F/∂t` comes from
//! [`DaeSystem::time_derivative`] (default: autonomous, zero). The coefficients (`A`,
//! `C`, `c`, `d`, `γ` and the dense-output matrix `H`) are those of `Rodas5PTableau`
//! in SciML/OrdinaryDiffEq.jl, file
//! `lib/OrdinaryDiffEqRosenbrock/src/rosenbrock_tableaus.jl` (constants `RODAS5PA`,
//! `RODAS5PC`, `RODAS5Pc`, `RODAS5Pd`, `RODAS5PH`), digits as published there; the
//! tests check the convergence order on an ODE and on an index-1 DAE with known
//! solutions (`runtime/numerics/tests/rodas.rs`).
//!
//! # Dense output
//!
//! The method's own interpolant (`H`, three rows): with `θ = (t − x_old)/h` and `κ_r =
//! Σ_i H_ri k_i`, `y(θ) = (1 − θ) y_old + θ (y_new + (1 − θ)(κ_1 + θ (κ_2 + θ κ_3)))`, a
//! quartic in `θ` through both step ends, covering the algebraic components too. Output
//! points and events use it. A component event (`g_i = y[k] − c`) is tested at the
//! roots of the quartic's derivative inside the step (a cubic; found by splitting the
//! step at the roots of its derivative and bisecting each sign change), between which
//! the quartic is monotone, so every sign change inside the step is seen.
//!
//! # Error control
//!
//! The local error `k_8` in the RMS norm with weights `atol_i + rtol·max(|y_i|,
//! |y_new,i|)` (the user tolerances as given: no RADAU5-style transformation; algebraic
//! components included unless [`Options::algebraic_in_error`] is false); new step `h ·
//! clamp(safety · err^(−1/5))` combined with Gustafsson's predictive controller
//! ([`Options::predictive_controller`]). A Jacobian and a factorization at every step
//! (a rejected step refactors at the same Jacobian). The Newton options of [`Options`]
//! (`newton_*`, `jacobian_reuse_theta`, `lu_reuse_band`, `lu_stale_band`) do not apply.
//!
//! The step loop performs no heap allocation (event buffers are sized at the start of
//! each `integrate` call).

use crate::events::cubic_roots_in_unit;
use crate::init;
use crate::method::Core;
pub use crate::method::Stepper;
use crate::output::Accepted;
use crate::problem::{
    ConsistencyOptions, Control, DaeSystem, IntegratorError, Options, Outcome, OutputGrid,
};
use crate::start;
use crate::stepsize::Predictive;
use crate::timing::{Part, tick};

/// Stages.
const S: usize = 8;

/// Rodas5P coefficients (SciML/OrdinaryDiffEq.jl, `rosenbrock_tableaus.jl`,
/// `Rodas5PTableau`), digits as published there.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
mod tableau {
    use super::S;
    pub const GAMMA: f64 = 0.21193756319429014;
    /// `a_ij` (strictly lower triangular).
    pub const A: [[f64; S]; S] = [
        [0.0; S],
        [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            2.849394379747939,
            0.45842242204463923,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -6.954028509809101,
            2.489845061869568,
            -10.358996098473584,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            2.8029986275628964,
            0.5072464736228206,
            -0.3988312541770524,
            -0.04721187230404641,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -7.502846399306121,
            2.561846144803919,
            -11.627539656261098,
            -0.18268767659942256,
            0.030198172008377946,
            0.0,
            0.0,
            0.0,
        ],
        [
            -7.502846399306121,
            2.561846144803919,
            -11.627539656261098,
            -0.18268767659942256,
            0.030198172008377946,
            1.0,
            0.0,
            0.0,
        ],
        [
            -7.502846399306121,
            2.561846144803919,
            -11.627539656261098,
            -0.18268767659942256,
            0.030198172008377946,
            1.0,
            1.0,
            0.0,
        ],
    ];
    /// `C_ij` (strictly lower triangular, `S × (S − 1)`).
    pub const C: [[f64; S - 1]; S] = [
        [0.0; S - 1],
        [-14.155112264123755, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            -17.97296035885952,
            -2.859693295451294,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            147.12150275711716,
            -1.41221402718213,
            71.68940251302358,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            165.43517024871676,
            -0.4592823456491126,
            42.90938336958603,
            -5.961986721573306,
            0.0,
            0.0,
            0.0,
        ],
        [
            24.854864614690072,
            -3.0009227002832186,
            47.4931110020768,
            5.5814197821558125,
            -0.6610691825249471,
            0.0,
            0.0,
        ],
        [
            30.91273214028599,
            -3.1208243349937974,
            77.79954646070892,
            34.28646028294783,
            -19.097331116725623,
            -28.087943162872662,
            0.0,
        ],
        [
            37.80277123390563,
            -3.2571969029072276,
            112.26918849496327,
            66.9347231244047,
            -40.06618937091002,
            -54.66780262877968,
            -9.48861652309627,
        ],
    ];
    /// Stage times `c_i`.
    pub const CT: [f64; S] = [
        0.0,
        0.6358126895828704,
        0.4095798393397535,
        0.9769306725060716,
        0.4288403609558664,
        1.0,
        1.0,
        1.0,
    ];
    /// `d_i = Σ_j γ_ij` (weights of `∂F/∂t`).
    pub const D: [f64; S] = [
        0.21193756319429014,
        -0.42387512638858027,
        -0.3384627126235924,
        1.8046452872882734,
        2.325825639765069,
        0.0,
        0.0,
        0.0,
    ];
    /// Dense-output matrix `H` (3 × S).
    pub const H: [[f64; S]; 3] = [
        [
            25.948786856663858,
            -2.5579724845846235,
            10.433815404888879,
            -2.3679251022685204,
            0.524948541321073,
            1.1241088310450404,
            0.4272876194431874,
            -0.17202221070155493,
        ],
        [
            -9.91568850695171,
            -0.9689944594115154,
            3.0438037242978453,
            -24.495224566215796,
            20.176138334709044,
            15.98066361424651,
            -6.789040303419874,
            -6.710236069923372,
        ],
        [
            11.419903575922262,
            2.8879645146136994,
            72.92137995996029,
            80.12511834622643,
            -52.072871366152654,
            -59.78993625266729,
            -0.15582684282751913,
            4.883087185713722,
        ],
    ];
}
use tableau::*;

/// `C` padded to `S` columns (the stage combinations are [`dot8`]s).
const CP: [[f64; S]; S] = {
    let mut p = [[0.0; S]; S];
    let mut i = 0;
    while i < S {
        let mut j = 0;
        while j < S - 1 {
            p[i][j] = C[i][j];
            j += 1;
        }
        i += 1;
    }
    p
};

/// `Σ_j w_j k_j` over the 8 stages.
#[inline(always)]
fn dot8(w: &[f64; S], k: &[f64]) -> f64 {
    let k: &[f64; S] = k.try_into().expect("a stage row has S entries");
    (w[0] * k[0] + w[1] * k[1])
        + (w[2] * k[2] + w[3] * k[3])
        + ((w[4] * k[4] + w[5] * k[5]) + (w[6] * k[6] + w[7] * k[7]))
}

/// The continuous extension over `[x_old, x_old + h]` at `t` (see the module docs),
/// from `y0 = y(x_old)`, `y1 = y(x_old + h)` and `kd = [κ_1 | κ_2 | κ_3]`.
fn dense_eval(y0: &[f64], y1: &[f64], kd: &[f64], x_old: f64, h: f64, t: f64, out: &mut [f64]) {
    let n = out.len();
    let th = (t - x_old) / h;
    let th1 = 1.0 - th;
    for (i, o) in out.iter_mut().enumerate() {
        *o = th1 * y0[i] + th * (y1[i] + th1 * (kd[i] + th * (kd[n + i] + th * kd[2 * n + i])));
    }
}

/// Rodas5P integrator workspace for systems of a fixed size (create once, reuse for any
/// number of [`Rodas5P::integrate`] calls; each call restarts the method). Its
/// counters ([`Stepper::stats`]): `newton_iters` stays 0 (the method has no Newton
/// iteration); `lu_factorizations` counts one per step attempt and per consistency-solve
/// iteration.
#[derive(Debug, Clone)]
pub struct Rodas5P {
    n: usize,
    n_diff: usize,
    /// Options, counters, linear solver, events and step proposals ([`Core`]).
    pub(crate) core: Core,
    /// Current state and `F` there.
    y: Vec<f64>,
    fy: Vec<f64>,
    /// `∂F/∂t` at the current point, when the system has it (`has_dt`).
    dfdt: Vec<f64>,
    has_dt: bool,
    /// Stage increments, component-major: `k[i * S + s]` is component `i` of `k_{s+1}`, so
    /// every stage combination is an 8-term dot product with a tableau row (zero-padded).
    k: Vec<f64>,
    /// Stage point, stage right-hand side / step result.
    u: Vec<f64>,
    rhs: Vec<f64>,
    y_new: Vec<f64>,
    /// State at the start of the last accepted step, and its dense coefficients.
    y_old: Vec<f64>,
    kd: Vec<f64>,
    scal: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    /// Last accepted step `[x - hold, x]`.
    x: f64,
    hold: f64,
    dense_valid: bool,
    worst: usize,
}

/// The step loop's state during one [`Rodas5P::integrate`] call.
struct Loop {
    t_end: f64,
    hmax: f64,
    n_err: usize,
    x: f64,
    h: f64,
    last: bool,
    first: bool,
    reject: bool,
    /// Jacobian (and `∂F/∂t`) at the current point are needed.
    need_jac: bool,
    nsing: usize,
    nonfinite_count: usize,
    /// Gustafsson's controller: the accepted steps and the last one's size and error.
    pred: Predictive,
    nsteps: usize,
}

/// How [`Rodas5P::integrate`] starts: done at once, or with the loop's state.
enum Start {
    Done(Outcome),
    Run(Loop),
}

/// Error estimate exponent: `1 / (q + 1)` with the embedded order `q = 4`.
const ERR_EXP: f64 = 0.2;

impl Rodas5P {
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
            y: vec![0.0; n],
            fy: vec![0.0; n],
            dfdt: vec![0.0; n],
            has_dt: false,
            k: vec![0.0; S * n],
            u: vec![0.0; n],
            rhs: vec![0.0; n],
            y_new: vec![0.0; n],
            y_old: vec![0.0; n],
            kd: vec![0.0; 3 * n],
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

    /// Interval of the last accepted step, on which [`Rodas5P::dense_output`] is valid.
    pub fn last_step(&self) -> Option<(f64, f64)> {
        self.dense_valid.then_some((self.x - self.hold, self.x))
    }

    /// The continuous extension of the last accepted step at `t` (false, `out`
    /// untouched, if no step was taken or `out.len() != n`).
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> bool {
        if !self.dense_valid || out.len() != self.n {
            return false;
        }
        dense_eval(
            &self.y_old,
            &self.y,
            &self.kd,
            self.x - self.hold,
            self.hold,
            t,
            out,
        );
        true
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

    /// Error weights `atol + rtol·|v|` into `scal`.
    fn compute_scal(&mut self) {
        let rtol = self.core.opts.rtol;
        for ((s, &a), &y) in self.scal.iter_mut().zip(&self.core.atol).zip(&self.y) {
            *s = a + rtol * y.abs();
        }
    }

    /// `fy = F(x, y)`; non-finite values are an error.
    fn eval_fy<Y: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        x: f64,
        h: f64,
    ) -> Result<(), IntegratorError> {
        init::residual(sys, &mut self.core.stats, x, &self.y, &mut self.fy, h)
    }

    /// Integrate from `t0` to exactly `t_end` (`t_end >= t0`): the contract of
    /// [`crate::problem`] (output points, stops, events, the state
    /// returned in `y`).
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
        loop {
            self.count_step(&mut st)?;
            if st.need_jac {
                self.new_jacobian(sys, &st)?;
                st.need_jac = false;
            }
            if !self.factor(&mut st)? {
                continue;
            }
            match self.stages(sys, st.x, st.h)? {
                Some(i) => {
                    st.nonfinite_count += 1;
                    if st.nonfinite_count > self.core.opts.max_nonfinite_retries
                        || self.core.opts.fixed_step.is_some()
                    {
                        return Err(IntegratorError::NonFinite {
                            t: st.x,
                            h: st.h,
                            component: i,
                        });
                    }
                    self.worst = i;
                    st.h *= 0.5;
                    st.reject = true;
                    st.last = false;
                    continue;
                }
                None => st.nonfinite_count = 0,
            }
            let err = if self.core.opts.fixed_step.is_some() {
                0.0
            } else {
                self.error_norm(st.n_err)
            };
            let safe = self.core.opts.safety;
            let facl = 1.0 / self.core.opts.fac_min;
            let facr = 1.0 / self.core.opts.fac_max;
            let quot = facr.max(facl.min(err.powf(ERR_EXP) / safe));
            let hnew = st.h / quot;
            if err <= 1.0 {
                if let Some(outcome) =
                    self.accept(sys, &mut st, err, quot, hnew, y, grid, &mut out)?
                {
                    return Ok(outcome);
                }
            } else {
                st.reject = true;
                st.last = false;
                self.core.stats.rejected += 1;
                st.h = if st.first { st.h * 0.1 } else { hnew };
            }
        }
    }

    /// Check the input, report grid points at or before `t0`, `F` and the event
    /// functions at `t0`, the first step; or the outcome when there is nothing to
    /// integrate (a stop at `t0`, or `t_end == t0`).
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
        self.y.copy_from_slice(y);
        let nd = self.n_diff;
        let (hmax, n_err, x, mut h) = (first.hmax, first.n_err, t0, first.h);
        let opts = &self.core.opts;
        let (substeps, ev_tol) = (opts.event_substeps, opts.event_tol);
        self.eval_fy(sys, x, h)?;
        self.compute_scal();
        if first.auto {
            h = start::starting_step(
                sys,
                x,
                &self.y,
                &self.fy,
                &self.scal,
                nd,
                hmax,
                ERR_EXP,
                &mut self.tmp,
                &mut self.tmp2,
                &mut self.core.stats,
            )?
            .min(hmax)
            .min(t_end - t0);
        }
        let (h, last) = start::clip_to_end(x, h, t_end);
        self.core.ev.start(sys, x, &self.y, h, substeps, ev_tol)?;
        self.hold = h;
        self.worst = 0;
        Ok(Start::Run(Loop {
            t_end,
            hmax,
            n_err,
            x,
            h,
            last,
            first: true,
            reject: false,
            need_jac: true,
            nsing: 0,
            nonfinite_count: 0,
            pred: Predictive::new(h),
            nsteps: 0,
        }))
    }

    /// Count a step attempt; too many steps or a step below `h_min` or the rounding of
    /// `x` is an error.
    fn count_step(&mut self, st: &mut Loop) -> Result<(), IntegratorError> {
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

    /// `J` (and `∂F/∂t`) at the current point into the linear solver (which reads the
    /// singleton pattern from it).
    fn new_jacobian<Y: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        st: &Loop,
    ) -> Result<(), IntegratorError> {
        let (x, h) = (st.x, st.h);
        let sys_err = |source| IntegratorError::System { t: x, h, source };
        init::jacobian(&mut self.core.lin, &mut self.core.stats, sys, x, &self.y, h)?;
        self.has_dt = sys
            .time_derivative(x, &self.y, &mut self.dfdt)
            .map_err(sys_err)?;
        if self.has_dt
            && let Some(i) = self.dfdt.iter().position(|v| !v.is_finite())
        {
            return Err(IntegratorError::NonFinite {
                t: x,
                h,
                component: i,
            });
        }
        Ok(())
    }

    /// Factor `M/(hγ) − J`; `false` when singular and the step was halved.
    fn factor(&mut self, st: &mut Loop) -> Result<bool, IntegratorError> {
        self.core.stats.lu_factorizations += 1;
        let shift = 1.0 / (st.h * GAMMA);
        let res = self.core.lin.factor_real(shift);
        if let Err(k) = res {
            st.nsing += 1;
            if st.nsing >= 5 || self.core.opts.fixed_step.is_some() {
                return Err(IntegratorError::SingularMatrix {
                    t: st.x,
                    h: st.h,
                    component: k,
                });
            }
            self.worst = k;
            st.h *= 0.5;
            st.reject = true;
            st.last = false;
            return Ok(false);
        }
        Ok(true)
    }

    /// The 8 stages of a step of size `h` from `(x, y)`; the result in `y_new`, the
    /// error estimate `k_8`. `Some(i)` when a stage residual was not finite (component
    /// `i`).
    fn stages<Y: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        x: f64,
        h: f64,
    ) -> Result<Option<usize>, IntegratorError> {
        let (n, nd) = (self.n, self.n_diff);
        let inv_h = 1.0 / h;
        // The dot products read every stage slot (with zero weights beyond the current
        // stage): clear the last attempt's values, which may be non-finite.
        self.k.fill(0.0);
        for s in 0..S {
            if s == 0 {
                self.rhs.copy_from_slice(&self.fy);
            } else {
                let a = &A[s];
                for ((u, &y), ki) in self.u.iter_mut().zip(&self.y).zip(self.k.chunks_exact(S)) {
                    *u = y + dot8(a, ki);
                }
                sys.residual(x + CT[s] * h, &self.u, &mut self.rhs)
                    .map_err(|source| IntegratorError::System { t: x, h, source })?;
                self.core.stats.rhs_evals += 1;
                if let Some(i) = self.rhs.iter().position(|v| !v.is_finite()) {
                    return Ok(Some(i));
                }
                let c = &CP[s];
                for (r, ki) in self.rhs[..nd].iter_mut().zip(self.k.chunks_exact(S)) {
                    *r += inv_h * dot8(c, ki);
                }
            }
            if self.has_dt && D[s] != 0.0 {
                let hd = h * D[s];
                for (r, &d) in self.rhs.iter_mut().zip(&self.dfdt) {
                    *r += hd * d;
                }
            }
            self.core.lin.solve_real(&mut self.rhs);
            for (ki, &r) in self.k.chunks_exact_mut(S).zip(&self.rhs) {
                ki[s] = r;
            }
        }
        // Stiffly accurate: y_new = (the last stage point) + k_8.
        for i in 0..n {
            self.y_new[i] = self.u[i] + self.k[i * S + S - 1];
        }
        if let Some(i) = self.y_new.iter().position(|v| !v.is_finite()) {
            return Ok(Some(i));
        }
        Ok(None)
    }

    /// RMS of `k_8 / (atol + rtol·max(|y|, |y_new|))` over the first `n_err`
    /// components, the worst recorded; at least 1e-10, non-finite as 1e10.
    fn error_norm(&mut self, n_err: usize) -> f64 {
        let rtol = self.core.opts.rtol;
        let mut sum = 0.0;
        let mut qmax = -1.0;
        for i in 0..n_err {
            let sc = self.core.atol[i] + rtol * self.y[i].abs().max(self.y_new[i].abs());
            let q = (self.k[i * S + S - 1] / sc).powi(2);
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

    /// An accepted step: state and dense output, events, output points, the next step
    /// (or the outcome of the call).
    #[allow(clippy::too_many_arguments)]
    fn accept<Y, O>(
        &mut self,
        sys: &mut Y,
        st: &mut Loop,
        err: f64,
        quot: f64,
        hnew: f64,
        y: &mut [f64],
        grid: &mut OutputGrid,
        out: &mut O,
    ) -> Result<Option<Outcome>, IntegratorError>
    where
        Y: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        let n = self.n;
        let h = st.h;
        self.core.stats.accepted += 1;
        st.first = false;
        // Gustafsson's predictive controller.
        let hnew = st.pred.accept(&self.core.opts, h, err, quot, hnew, ERR_EXP);
        let x_prev = st.x;
        let x = if st.last { st.t_end } else { st.x + h };
        st.x = x;
        // Dense coefficients κ_r = Σ_i H_ri k_i.
        for (i, ki) in self.k.chunks_exact(S).enumerate() {
            for (r, hr) in H.iter().enumerate() {
                self.kd[r * n + i] = dot8(hr, ki);
            }
        }
        std::mem::swap(&mut self.y_old, &mut self.y);
        self.y.copy_from_slice(&self.y_new);
        self.x = x;
        self.hold = h;
        self.dense_valid = true;

        let event_t = if self.core.ev.m() > 0 {
            let tk = tick(self.core.lin.timing);
            self.core.ev.begin_points(x_prev, x);
            let comps = self.core.ev.components().len();
            for e in 0..comps {
                let Some(k) = self.core.ev.components()[e] else {
                    continue;
                };
                // p(θ) = a + e1 θ + e2 θ² + e3 θ³ + e4 θ⁴ (see `dense_eval`).
                let (a, b) = (self.y_old[k], self.y[k]);
                let (c0, c1, c2) = (self.kd[k], self.kd[n + k], self.kd[2 * n + k]);
                let (e1, e2, e3, e4) = (b - a + c0, c1 - c0, c2 - c1, -c2);
                let pts = &mut self.core.ev.points;
                cubic_roots_in_unit([e1, 2.0 * e2, 3.0 * e3, 4.0 * e4], |th| {
                    let t = x_prev + th * h;
                    if t > x_prev && t < x {
                        pts.push(t);
                    }
                });
            }
            let (y0, y1, kd) = (&self.y_old, &self.y, &self.kd);
            let dense = |t: f64, o: &mut [f64]| dense_eval(y0, y1, kd, x_prev, h, t, o);
            let r = self.core.ev.step(sys, x_prev, x, h, y1, &dense);
            self.core.lin.timings.add(tk, Part::Events);
            r?
        } else {
            None
        };
        let (y0, y1, kd) = (&self.y_old, &self.y, &self.kd);
        let step = Accepted {
            x,
            y_end: y1,
            dense: |t: f64, o: &mut [f64]| dense_eval(y0, y1, kd, x_prev, h, t, o),
            event_t,
            last: st.last,
            t_end: st.t_end,
            h_suggest: hnew.min(st.hmax),
            suggest_on_stop: false,
        };
        if let Some(outcome) = self.core.conclude(grid, out, y, &mut self.tmp, step) {
            return Ok(Some(outcome));
        }
        // The next step: F and J at the new point.
        self.eval_fy(sys, x, h)?;
        st.need_jac = true;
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
            st.h = hnew;
        }
        Ok(None)
    }
}

impl Stepper for Rodas5P {
    crate::method::forward_common!();
}
