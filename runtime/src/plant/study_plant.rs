//! What the simulation loop needs of a plant, in either network form ([`StudyPlant`]),
//! and its implementation for the reduced-network [`Plant`].

use super::{Layout, MachineSignals, Plant};
use crate::case::ModelKind;
use crate::models::Law;
use dfl_numerics::radau5::DaeSystem;
use nalgebra::DMatrix;

/// One stage of the reduced network: its start time when prepared and the reduced
/// `G` and `B` over the machines' internal nodes (empty, 0 x 0, in the unreduced form).
pub type ReducedStage = (f64, DMatrix<f64>, DMatrix<f64>);

/// What the simulation loop needs of a plant, in either network form.
pub trait StudyPlant: DaeSystem {
    fn layout(&self) -> &Layout;
    fn models(&self) -> &[ModelKind];
    fn omega_0(&self) -> f64;
    /// The constant `E'_q` of machine `i` (a model without that state).
    fn e_q_const(&self, i: usize) -> f64;
    /// Machine `i`'s mechanical power on the system base at `y`: its governor's output,
    /// or the constant of the operating point.
    fn p_m_at(&self, i: usize, y: &[f64]) -> f64;
    fn law(&self) -> Law;
    /// Install stage `k` of `prep`.
    fn set_stage(&mut self, stages: &[ReducedStage], k: usize);
    fn set_targets(&mut self, delta_0: &[f64]);
    fn settle_limiters(&mut self, y: &[f64]) -> bool;
    /// Settle the control components' limit modes at a consistent restart point
    /// ([`Plant::settle_components`]); whether a mode changed.
    fn settle_components(&mut self, _y: &[f64]) -> bool {
        false
    }
    /// Restart the held states of just-released moving component limits from their
    /// outputs ([`Plant::apply_component_resets`]).
    fn apply_component_resets(&mut self, _y: &mut [f64]) {}
    fn clamp_free_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool;
    /// The shortest time in which a free limiter's `E_f` reaches its next limit at its
    /// present rate ([`Plant::time_to_limit`]); `None` without free limiters in motion.
    fn time_to_limit(&self, _y: &[f64], _alg_rates: &[f64]) -> Option<f64> {
        None
    }
    fn switch_limiter(&mut self, index: usize);
    /// Evaluate at `y` for the machine outputs in [`StudyPlant::signals`].
    fn eval_signals(&mut self, y: &[f64], f: &mut [f64]);
    fn signals(&self) -> &[MachineSignals];
    fn guard_hits(&self) -> u64;
    fn unknown_name(&self, k: usize) -> String;
    /// Per machine under a law, its law's own-input loop factor at `y`
    /// ([`Plant::law_loop_factors`]); empty without a law.
    /// At a network change, hold the field of each machine whose law is outside its
    /// domain there ([`Plant::hold_outside_domain`]); whether any is held.
    fn hold_outside_domain(&mut self, _y: &[f64]) -> bool {
        false
    }
    /// Whether machine `i`'s field is held outside its law's domain.
    fn is_held(&self, _i: usize) -> bool {
        false
    }
    fn law_loop_factors(&mut self, _y: &[f64]) -> Vec<f64> {
        Vec::new()
    }
}

impl StudyPlant for Plant {
    fn layout(&self) -> &Layout {
        &self.layout
    }
    fn models(&self) -> &[ModelKind] {
        &self.models
    }
    fn omega_0(&self) -> f64 {
        self.omega_0
    }
    fn e_q_const(&self, i: usize) -> f64 {
        self.machines[i].e_q_prime
    }
    fn p_m_at(&self, i: usize, y: &[f64]) -> f64 {
        self.layout.p_m_at(i, self.machines[i].p_m, y)
    }
    fn law(&self) -> Law {
        self.law
    }
    fn set_stage(&mut self, stages: &[ReducedStage], k: usize) {
        let (_, g, b) = &stages[k];
        self.set_network(g, b);
    }
    fn set_targets(&mut self, delta_0: &[f64]) {
        Plant::set_targets(self, delta_0);
    }
    fn settle_limiters(&mut self, y: &[f64]) -> bool {
        Plant::settle_limiters(self, y)
    }
    fn settle_components(&mut self, y: &[f64]) -> bool {
        Plant::settle_components(self, y)
    }
    fn apply_component_resets(&mut self, y: &mut [f64]) {
        Plant::apply_component_resets(self, y);
    }
    fn time_to_limit(&self, y: &[f64], alg_rates: &[f64]) -> Option<f64> {
        Plant::time_to_limit(self, y, alg_rates)
    }
    fn clamp_free_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool {
        Plant::clamp_free_limiters(self, y, alg_rates)
    }
    fn switch_limiter(&mut self, index: usize) {
        Plant::switch_limiter(self, index);
    }
    fn eval_signals(&mut self, y: &[f64], f: &mut [f64]) {
        self.eval(y, f, None);
    }
    fn signals(&self) -> &[MachineSignals] {
        &self.signals
    }
    fn guard_hits(&self) -> u64 {
        self.guard_hits
    }
    fn unknown_name(&self, k: usize) -> String {
        self.layout.name(k)
    }
    fn hold_outside_domain(&mut self, y: &[f64]) -> bool {
        Plant::hold_outside_domain(self, y)
    }
    fn is_held(&self, i: usize) -> bool {
        Plant::is_held(self, i)
    }
    fn law_loop_factors(&mut self, y: &[f64]) -> Vec<f64> {
        Plant::law_loop_factors(self, y)
    }
}
