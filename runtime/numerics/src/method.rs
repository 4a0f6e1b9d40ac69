//! The integration methods behind one interface: [`Stepper`], what a caller (the
//! simulator's scenario runner) does with any method's workspace — integrate a stage,
//! make the algebraic unknowns consistent, restart after an event, read the counters —
//! so that a caller holds a `Box<dyn Stepper>` and never matches on the method.
//!
//! The system and the output callback are passed as trait objects (one indirect call
//! per residual or output point, nothing allocated).

use crate::events::EventTracker;
use crate::linsolve::LinearSolver;
use crate::problem::{
    ConsistencyOptions, Control, DaeSystem, EventInfo, IntegratorError, Options, Outcome,
    OutputGrid, Stats,
};
use crate::problem::{Tolerance, validate_options};
use crate::timing::Timings;

/// An integrator workspace of any method (see the method's inherent functions of the
/// same names for the details of each).
pub trait Stepper: std::fmt::Debug + Send {
    /// Integrate from `t0` to exactly `t_end`: the contract of [`crate::problem`].
    fn integrate(
        &mut self,
        sys: &mut dyn DaeSystem,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        grid: &mut OutputGrid,
        out: &mut dyn FnMut(f64, &[f64]) -> Control,
    ) -> Result<Outcome, IntegratorError>;

    /// Consistent algebraic unknowns at `t` (the shared solve of `init`); the
    /// number of Newton iterations.
    fn solve_algebraic(
        &mut self,
        sys: &mut dyn DaeSystem,
        t: f64,
        y: &mut [f64],
        opts: &ConsistencyOptions,
    ) -> Result<usize, IntegratorError>;

    /// Start the next `integrate` call with the Jacobian of the last consistency solve;
    /// whether it is available. Default: false (the method evaluates its own).
    fn reuse_restart_jacobian(&mut self) -> bool {
        false
    }

    /// The algebraic unknowns' rates at a consistent point, from the last consistency
    /// solve's Jacobian; `Ok(false)` when the method does not offer them (the default).
    fn algebraic_rates(
        &mut self,
        _sys: &mut dyn DaeSystem,
        _t: f64,
        _y: &[f64],
        _out: &mut [f64],
    ) -> Result<bool, IntegratorError> {
        Ok(false)
    }

    /// The parts of the workspace every method shares.
    fn core(&self) -> &Core;
    fn core_mut(&mut self) -> &mut Core;

    /// Unknowns.
    fn n(&self) -> usize {
        self.core().lin.n()
    }
    /// Differential unknowns (the first ones).
    fn n_diff(&self) -> usize {
        self.core().lin.n_diff()
    }
    /// The options in force.
    fn options(&self) -> &Options {
        &self.core().opts
    }
    /// Counters, cumulative over all calls since construction or
    /// [`Stepper::reset_stats`] (the method's docs say what each counts for it).
    fn stats(&self) -> Stats {
        self.core().stats
    }
    fn reset_stats(&mut self) {
        self.core_mut().stats = Stats::default();
    }
    /// Time the factorizations, solves and event location from now on (`true`, the
    /// totals reset) or stop timing (`false`, the default). See [`crate::timing`].
    fn set_timing(&mut self, on: bool) {
        let lin = &mut self.core_mut().lin;
        lin.timing = on;
        lin.timings = Timings::default();
    }
    /// The totals timed since [`Stepper::set_timing`] (all zero when off).
    fn timings(&self) -> Timings {
        self.core().lin.timings
    }
    /// Step size the controller proposed after the last completed `integrate` call
    /// (useful as `h0` for a continuation without discontinuity).
    fn suggested_step(&self) -> Option<f64> {
        self.core().h_suggest
    }
    /// Initial step for the next `integrate` call only (overrides [`Options::h0`] and
    /// [`Options::auto_h0`]; ignored with [`Options::fixed_step`]). Typical use after
    /// an event or switching instant that changes the dynamics only mildly:
    /// `solver.set_initial_step(solver.suggested_step())`, which continues with the
    /// controller's last proposal instead of restarting from a tiny step. `None` or a
    /// non-finite / non-positive value clears it.
    fn set_initial_step(&mut self, h0: Option<f64>) {
        self.core_mut().h_next = h0.filter(|h| h.is_finite() && *h > 0.0);
    }
    /// Events fired at the time returned by the last `integrate` call, sorted by
    /// index (empty if that call returned no event); the first is [`Outcome::event`].
    fn fired_events(&self) -> &[EventInfo] {
        self.core().ev.fired()
    }
    /// A copy of the workspace.
    fn boxed_clone(&self) -> Box<dyn Stepper>;
}

/// The parts of a workspace every method shares: the options, the counters, the linear
/// solver (Jacobian, iteration matrices and their LU), the event tracker and the step
/// proposals across calls.
#[derive(Debug, Clone)]
pub struct Core {
    pub(crate) opts: Options,
    /// The absolute tolerance of each component, as given.
    pub(crate) atol: Vec<f64>,
    pub(crate) stats: Stats,
    pub(crate) lin: LinearSolver,
    pub(crate) ev: EventTracker,
    /// The controller's proposal after the last call.
    pub(crate) h_suggest: Option<f64>,
    /// One-shot initial step for the next call.
    pub(crate) h_next: Option<f64>,
}

impl Core {
    /// For `n` unknowns, the first `n_diff` differential (the options are the
    /// defaults until the method sets its own).
    pub(crate) fn new(n: usize, n_diff: usize) -> Self {
        Core {
            opts: Options::default(),
            atol: vec![0.0; n],
            stats: Stats::default(),
            lin: LinearSolver::new(n, n_diff),
            ev: EventTracker::default(),
            h_suggest: None,
            h_next: None,
        }
    }
}

impl Core {
    /// Validate and take `opts`: the per-component absolute tolerances and the linear
    /// solver's singleton elimination from them.
    pub(crate) fn set_options(&mut self, opts: Options) -> Result<(), IntegratorError> {
        validate_options(&opts, self.lin.n())?;
        for (i, a) in self.atol.iter_mut().enumerate() {
            *a = match &opts.atol {
                Tolerance::Scalar(a) => *a,
                Tolerance::PerComponent(v) => v[i],
            };
        }
        self.lin.eliminate_singletons = opts.eliminate_singletons;
        if !opts.eliminate_singletons {
            // Nothing eliminated: the full matrices are factored.
            self.lin.reset_singletons();
        }
        self.opts = opts;
        Ok(())
    }
}

impl Clone for Box<dyn Stepper> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}

/// The forwarding functions every method shares: each method's `impl Stepper` (in its
/// own file) invokes it.
macro_rules! forward_common {
    () => {
        fn integrate(
            &mut self,
            sys: &mut dyn DaeSystem,
            t0: f64,
            y: &mut [f64],
            t_end: f64,
            grid: &mut OutputGrid,
            out: &mut dyn FnMut(f64, &[f64]) -> Control,
        ) -> Result<Outcome, IntegratorError> {
            Self::integrate(self, sys, t0, y, t_end, grid, out)
        }
        fn solve_algebraic(
            &mut self,
            sys: &mut dyn DaeSystem,
            t: f64,
            y: &mut [f64],
            opts: &ConsistencyOptions,
        ) -> Result<usize, IntegratorError> {
            Self::solve_algebraic(self, sys, t, y, opts)
        }
        fn core(&self) -> &Core {
            &self.core
        }
        fn core_mut(&mut self) -> &mut Core {
            &mut self.core
        }
        fn boxed_clone(&self) -> Box<dyn Stepper> {
            Box::new(self.clone())
        }
    };
}

pub(crate) use forward_common;
