//! The problem API shared by every integration method of the crate: the DAE
//! ([`DaeSystem`]), the options ([`Options`], [`ConsistencyOptions`]), the output grid
//! ([`OutputGrid`]), what a call returns ([`Outcome`], [`EventInfo`], [`Stats`]) and its
//! errors ([`IntegratorError`]). The methods ([`crate::radau5::Radau5`],
//! [`crate::rodas::Rodas5P`], [`crate::bdf::Bdf`]) implement this contract, each behind
//! [`crate::method::Stepper`].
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
//!
//! # Piecewise integration and output grids
//!
//! `integrate` integrates from `t0` to exactly `t_end` (the last step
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
//! again with `solve_algebraic` and calls `integrate` for the next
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
//!   the continuous extension are polynomials in `t` (a cubic for Radau IIA, a
//!   quartic for Rodas5P, degree up to 5 for the BDF): they are tested at the
//!   roots of each polynomial's derivative inside the step, between which every
//!   `g_i` is monotone, so every sign change of the polynomial is seen, at the
//!   cost of a few cheap evaluations per step and a root search only where a
//!   sign changes.
//! * An event with `g_i(t0) == 0` exactly — typically the event just located,
//!   at a restart — is disarmed until it leaves zero, so it does not fire
//!   again at the restart point.
//! * The root is located on the continuous extension (the method's dense
//!   output, which covers the algebraic components too) by the Illinois
//!   variant of regula falsi with forced bisection steps, down to a bracket of
//!   width `max(Options::event_tol, 4·ε·(|t| + |h|))`. The located time is the
//!   *right* end of the final bracket, where `g_i` is already zero or of the
//!   new sign, so restarting there cannot re-fire `i`.
//! * If several events fire in one step, the earliest is returned; every
//!   event whose sign has changed by that time is listed by
//!   `fired_events` (sorted by index), and [`Outcome::event`] is the
//!   first of them.
//! * `integrate` then reports the pending output points
//!   `p ≤ t_event` (from the continuous extension), sets `y` to the
//!   continuous-extension state at `t_event` and returns with
//!   `Outcome { t: t_event, stopped: false, event: Some(..) }`. A grid point
//!   exactly at `t_event` is therefore reported once, with the pre-switch
//!   state, by the call ending at the event — the same rule as for a stage
//!   boundary. If the output callback stops at a point before the event, the
//!   event is not reported (it is found again when the caller continues);
//!   if it stops at a point equal to `t_event`, the outcome carries both
//!   `stopped: true` and the event.
//! * The state at the event comes from the continuous extension,
//!   so its algebraic part satisfies `0 = F_alg` only approximately. The
//!   caller switches the mode, calls `solve_algebraic` at
//!   `t_event`, and continues with `integrate(.., t_event, ..)` (a fresh
//!   restart; `suggested_step` is a reasonable `h0`).
//! * Non-finite `g` is [`IntegratorError::EventNonFinite`]. Event evaluations
//!   are not counted in [`Stats::rhs_evals`]; returned events are counted in
//!   [`Stats::events`]. With no events the step sequence and results are
//!   bit-for-bit those of the integrator without event support.
//!
//! Each method's workspace holds every buffer; the step loop performs no heap
//! allocation (event buffers are sized at the start of each `integrate` call
//! and reused).

use crate::sparse::SparsePattern;
use nalgebra::DMatrix;

/// The unit roundoff.
pub(crate) const UROUND: f64 = f64::EPSILON;

/// Check `opts` for a system of `n` unknowns (the rules of `set_options`,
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
    /// at the start of each `integrate` and `solve_algebraic` call;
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
    /// start of each `integrate` call.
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
    /// `integrate` call); `components` (`len == n_events()`) is pre-filled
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
    /// A one-shot `set_initial_step` overrides it.
    pub h0: Option<f64>,
    /// When `h0` is `None`: estimate the initial step at every
    /// `integrate` call with Hairer's starting-step heuristic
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
    /// Maximum number of step attempts per `integrate` call.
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
/// `reset_stats`.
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
    /// Events returned by `integrate` (one per call that stopped at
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

/// Result of a successful `integrate` call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Time reached: `t_end`, the output point at which the callback
    /// returned [`Control::Stop`], or the located event time.
    pub t: f64,
    /// Whether the callback stopped the integration.
    pub stopped: bool,
    /// The event located at [`Outcome::t`], if the integration stopped at an
    /// event (the lowest-index one if several fired at that time; all of them
    /// are listed by `fired_events`).
    pub event: Option<EventInfo>,
}

/// An event located by `integrate`.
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

/// Options of `solve_algebraic`.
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
