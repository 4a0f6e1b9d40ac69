//! The integration methods behind one interface: [`Stepper`], what a caller (the
//! simulator's scenario runner) does with any method's workspace — integrate a stage,
//! make the algebraic unknowns consistent, restart after an event, read the counters —
//! so that a caller holds a `Box<dyn Stepper>` and never matches on the method.
//!
//! The system and the output callback are passed as trait objects (one indirect call
//! per residual or output point, nothing allocated).

use crate::bdf::Bdf;
use crate::problem::{
    ConsistencyOptions, Control, DaeSystem, EventInfo, IntegratorError, Outcome, OutputGrid, Stats,
};
use crate::radau5::Radau5;
use crate::rodas::Rodas5P;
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

    /// Consistent algebraic unknowns at `t` (the shared solve of [`crate::init`]); the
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

    /// Events fired at the time the last `integrate` call returned.
    fn fired_events(&self) -> &[EventInfo];
    /// The controller's step proposal after the last call.
    fn suggested_step(&self) -> Option<f64>;
    /// A one-shot initial step for the next call.
    fn set_initial_step(&mut self, h0: Option<f64>);
    /// Time the factorizations, solves and event location (or stop).
    fn set_timing(&mut self, on: bool);
    fn timings(&self) -> Timings;
    fn stats(&self) -> Stats;
    /// A copy of the workspace.
    fn boxed_clone(&self) -> Box<dyn Stepper>;
}

impl Clone for Box<dyn Stepper> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}

/// The forwarding functions every method shares.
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
        fn fired_events(&self) -> &[EventInfo] {
            Self::fired_events(self)
        }
        fn suggested_step(&self) -> Option<f64> {
            Self::suggested_step(self)
        }
        fn set_initial_step(&mut self, h0: Option<f64>) {
            Self::set_initial_step(self, h0)
        }
        fn set_timing(&mut self, on: bool) {
            Self::set_timing(self, on)
        }
        fn timings(&self) -> Timings {
            Self::timings(self)
        }
        fn stats(&self) -> Stats {
            Self::stats(self)
        }
        fn boxed_clone(&self) -> Box<dyn Stepper> {
            Box::new(self.clone())
        }
    };
}

impl Stepper for Radau5 {
    forward_common!();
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

impl Stepper for Rodas5P {
    forward_common!();
}

impl Stepper for Bdf {
    forward_common!();
}
