//! The restart after a field-voltage limiter event (the scenario loop's part that is
//! about limiters): switch the modes that fired, make the algebraic unknowns consistent,
//! re-clamp a just-freed limiter only if its law moves outward, and start from a
//! fraction of the last step proposal, keeping the Jacobian the consistent solve
//! evaluated at the restart point.

use super::restart::{RESTART_STEP_FRACTION, restart};
use crate::error::Result;
use crate::integrator::Integrator;
use crate::plant::StudyPlant;

/// State kept across the limiter events of one run (allocated once, before the step
/// loop).
pub(crate) struct LimiterRestart {
    /// Rates of the algebraic unknowns at the restart point.
    alg_rates: Vec<f64>,
}

impl LimiterRestart {
    pub(crate) fn new<P: StudyPlant>(plant: &P) -> Self {
        LimiterRestart {
            alg_rates: vec![0.0; plant.n() - plant.n_diff()],
        }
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
        for e in solver.fired_events() {
            plant.switch_limiter(e.index);
        }
        restart(plant, solver, t, y, false)?;
        let rates = self.rates(plant, solver, t, y)?;
        if plant.clamp_free_limiters(y, rates.then_some(&self.alg_rates[..])) {
            restart(plant, solver, t, y, false)?;
        }
        // A limiter switch changes the dynamics only mildly (E_f is continuous through
        // it): continue from a fraction of the controller's last proposal instead of a
        // tiny step. (A first step from the longer step history, capped by the free
        // laws' transit time to their next limit (`Plant::time_to_limit`), saved step
        // attempts on the study but led WSCC 9's two-axis case with the proposed law
        // into a step-size underflow at t = 0.4549 s during a long bus fault. The cause
        // was a blind event, since fixed: a knife-edge release left the lower limit's
        // event function a rounding step on the wrong side, so E_f followed the law
        // through the limit (see `Plant::clamp_free_limiters`). The heuristic is not
        // reinstated: it needs measuring again.)
        let h0 = h_sugg.map(|h| h * RESTART_STEP_FRACTION);
        solver.set_initial_step(h0);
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
