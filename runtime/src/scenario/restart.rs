//! The consistent restart at a stage start or after an event: component resets and
//! limits settled, the algebraic unknowns solved.

use super::failure::integrator_error;
use crate::error::Result;
use crate::integrator::Integrator;
use crate::plant::StudyPlant;
use dfl_numerics::radau5::ConsistencyOptions;

/// Fraction of the reference step (the larger of the controller's last proposal and the
/// smooth dynamics' step, [`RESTART_HISTORY_STEPS`]) used as the first step after a
/// limiter event.
pub const RESTART_STEP_FRACTION: f64 = 0.2;

/// Accepted steps a segment between limiter events needs for its last step proposal to
/// be taken as the step size of the smooth dynamics: kept across the short segments of a
/// fast swing between the limits, whose own proposals are set by the swing.
pub const RESTART_HISTORY_STEPS: usize = 2;

/// Multiple of the time a free limiter's `E_f` needs to reach its next limit at its
/// present rate ([`crate::plant::Plant::time_to_limit`]) up to which the first step after
/// a limiter event may go.
pub const RESTART_TRANSIT_FACTOR: f64 = 2.0;

/// Residual bound of the second attempt of a consistent restart whose first Newton
/// iteration stalled at rounding level ([`restart`]).
pub const RESTART_LOOSE_RESIDUAL: f64 = 1e-8;

/// Consistent restart after a switching instant or limiter event: set the limiter
/// modes (at a stage start, from the law's value), then solve the algebraic unknowns.
pub(crate) fn restart<P: StudyPlant>(
    plant: &mut P,
    solver: &mut Integrator,
    t: f64,
    y: &mut [f64],
    settle: bool,
) -> Result<()> {
    if plant.n() == plant.n_diff() {
        for _ in 0..8 {
            plant.apply_component_resets(y);
            if !plant.settle_components(y) {
                break;
            }
        }
        return Ok(());
    }
    for _ in 0..8 {
        // A just-released moving limit's held state restarts from its output first.
        plant.apply_component_resets(y);
        let first = solver.solve_algebraic(plant, t, y, &ConsistencyOptions::default());
        if let Err(dfl_numerics::radau5::IntegratorError::ConsistencyFailure { .. }) = first {
            // The laws' E_f equations (terms of size T'_do K / I_q) can stall Newton at
            // rounding level a little above 1e-10 (seen on Kundur's two-axis machines
            // at limiter events); retry once from the same point with a looser residual
            // bound, from where it stalled (no copy: the step loop does not allocate).
            // Runs that pass the first attempt are unchanged.
            let loose = ConsistencyOptions {
                residual_tol: RESTART_LOOSE_RESIDUAL,
                ..ConsistencyOptions::default()
            };
            solver.solve_algebraic(plant, t, y, &loose).map_err(|e| {
                integrator_error(plant, format!("consistent restart at t = {t} s"), e)
            })?;
        } else {
            first.map_err(|e| {
                integrator_error(plant, format!("consistent restart at t = {t} s"), e)
            })?;
        }
        // Component limits settle at every restart (their modes set, their event
        // functions armed); a changed mode needs the algebraic unknowns again.
        if plant.settle_components(y) {
            continue;
        }
        if !settle || !plant.settle_limiters(y) {
            break;
        }
    }
    Ok(())
}
