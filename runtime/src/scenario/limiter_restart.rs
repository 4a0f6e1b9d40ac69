//! The restart after a field-voltage limiter event (the scenario loop's part that is
//! about limiters): switch the modes that fired, make the algebraic unknowns consistent,
//! re-clamp a just-freed limiter only if its law moves outward, and choose the first
//! step from the step-size history and the free limiters' rates, keeping the Jacobian
//! the consistent solve evaluated at the restart point.

use super::restart::{
    RESTART_HISTORY_STEPS, RESTART_STEP_FRACTION, RESTART_TRANSIT_FACTOR, restart,
};
use crate::error::Result;
use crate::integrator::Integrator;
use crate::plant::StudyPlant;

/// State kept across the limiter events of one run (allocated once, before the step
/// loop).
pub(crate) struct LimiterRestart {
    /// Rates of the algebraic unknowns at the restart point.
    alg_rates: Vec<f64>,
    /// The step proposal at the end of the last segment of at least
    /// [`RESTART_HISTORY_STEPS`] accepted steps: the step size of the smooth dynamics.
    h_smooth: Option<f64>,
    /// Accepted steps when the current segment began.
    accepted_at_start: usize,
}

impl LimiterRestart {
    pub(crate) fn new<P: StudyPlant>(plant: &P) -> Self {
        LimiterRestart {
            alg_rates: vec![0.0; plant.n() - plant.n_diff()],
            h_smooth: None,
            accepted_at_start: 0,
        }
    }

    /// A new segment begins (a stage start): its step history starts afresh.
    pub(crate) fn segment_start(&mut self, solver: &Integrator) {
        self.accepted_at_start = solver.stats().accepted;
    }

    /// After the integrator stopped at a limiter event at `t` with state `y`: switch the
    /// fired limiters, restart consistently and set up the next `integrate` call.
    pub(crate) fn after_event<P: StudyPlant>(
        &mut self,
        plant: &mut P,
        solver: &mut Integrator,
        t: f64,
        y: &mut [f64],
    ) -> Result<()> {
        let h_sugg = solver.suggested_step();
        let accepted = solver.stats().accepted;
        if accepted - self.accepted_at_start >= RESTART_HISTORY_STEPS {
            self.h_smooth = h_sugg;
        }
        for e in solver.fired_events() {
            plant.switch_limiter(e.index);
        }
        restart(plant, solver, t, y, false)?;
        let mut rates = self.rates(plant, solver, t, y)?;
        if plant.clamp_free_limiters(y, rates.then_some(&self.alg_rates[..])) {
            restart(plant, solver, t, y, false)?;
            rates = self.rates(plant, solver, t, y)?;
        }
        // A limiter switch changes the dynamics only mildly (E_f is continuous through
        // it): continue from a fraction of the step size of the smooth dynamics instead of
        // a tiny step, but cross a fast swing of a free law to its next limit in about two
        // steps. This relies on every free limiter's event being armed on the right side
        // (`Plant::clamp_free_limiters`): a blind event lets E_f follow the law through
        // the limit (`runtime/tests/controlled_cases.rs` runs WSCC 9's two-axis case with
        // the proposed law through a long bus fault, where that showed as a step-size
        // underflow).
        let h_ref = match (h_sugg, self.h_smooth) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
        let mut h0 = h_ref.map(|h| h * RESTART_STEP_FRACTION);
        if rates && let Some(tau) = plant.time_to_limit(y, &self.alg_rates) {
            let cap = RESTART_TRANSIT_FACTOR * tau;
            h0 = Some(h0.map_or(cap, |h| h.min(cap)));
        }
        solver.set_initial_step(h0);
        self.accepted_at_start = accepted;
        solver.reuse_restart_jacobian();
        Ok(())
    }

    fn rates<P: StudyPlant>(
        &mut self,
        plant: &mut P,
        solver: &mut Integrator,
        t: f64,
        y: &[f64],
    ) -> Result<bool> {
        solver
            .algebraic_rates(plant, t, y, &mut self.alg_rates)
            .map_err(|source| crate::Error::Integrator {
                context: format!("algebraic rates at the limiter restart at t = {t} s"),
                source,
                unknown: None,
            })
    }
}
