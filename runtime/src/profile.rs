//! In-process profile of a simulation run (`dfl bench ... --profile`,
//! [`crate::scenario::SimSpec::profile`]): the run's wall time split into phases.
//!
//! * `residuals`, `jacobians`: the plant's `F` and `∂F/∂y` (and `∂F/∂t`, which
//!   Rodas5P asks for) called by the integrator's step loop, timed by the wrapper
//!   [`Profiled`] around the plant.
//! * `event_tests`: event location on accepted steps (the general-event samples, each
//!   a call of the plant's event functions, and the component-event roots), timed by
//!   the integrator ([`dfl_numerics::Timings::events_s`]).
//! * `factor`, `solve`: the linear algebra of the step loop (LU factorizations of the
//!   iteration matrices, solves with them), timed by the integrator.
//! * `restarts`: the consistent restarts at stage starts and after limiter events,
//!   inclusive (their residuals, Jacobians and factorizations count here, not above).
//! * `rest`: the remainder of the integrator calls (step control, Newton updates,
//!   dense output, the output callback).
//! * `output`: building the recorded output rows after each stage (the machine
//!   outputs at every output point; absent when the run records none, as in CCT
//!   searches and sweeps).
//!
//! Every phase is a set of disjoint intervals inside the run, so the phases add up to
//! at most the wall time; what is not in any (setting up the run, building the output
//! rows) is `unattributed`. With profiling off (the default) the plant is not wrapped
//! and the integrator reads no clock.

use crate::case::ModelKind;
use crate::models::Law;
use crate::plant::{Layout, MachineSignals, ReducedStage, StudyPlant};
use dfl_numerics::radau5::{DaeSystem, SystemError};
use dfl_numerics::{SparsePattern, Timings};
use nalgebra::DMatrix;
use serde_json::json;
use std::time::Instant;

/// Names of the phases, in report order.
pub const PHASES: [&str; 8] = [
    "residuals",
    "jacobians",
    "event_tests",
    "factor",
    "solve",
    "restarts",
    "rest",
    "output",
];

/// Wall time (s) and count of one phase.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTime {
    pub s: f64,
    pub count: u64,
}

/// The profile of one run or the sum over several ([`Profile::add`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile {
    /// Runs summed here.
    pub runs: u64,
    /// Wall time of the runs (s), from the start of the simulation loop to its result.
    pub wall_s: f64,
    /// Per phase, in the order of [`PHASES`].
    pub phases: [PhaseTime; 8],
    /// Calls of the plant's event functions in the integrator calls and the time they
    /// took: those on accepted steps are part of `event_tests` (the rest of that phase
    /// is the component-event roots and the root refinement's bookkeeping), the one at
    /// the start of each integrator call is part of `rest`.
    pub event_function_calls: u64,
    pub event_function_s: f64,
    /// Wall time (s) of each stage of the run (pre-fault, fault-on, post-fault, ...),
    /// the same time as the phases, split by stage instead.
    pub stages_s: Vec<f64>,
}

impl Profile {
    /// The phase named `name` (one of [`PHASES`]).
    pub fn phase(&self, name: &str) -> Option<PhaseTime> {
        PHASES
            .iter()
            .position(|p| *p == name)
            .map(|k| self.phases[k])
    }

    /// Sum of the phases (s): at most [`Profile::wall_s`].
    pub fn attributed_s(&self) -> f64 {
        self.phases.iter().map(|p| p.s).sum()
    }

    /// Add `other` (another run) to this sum.
    pub fn add(&mut self, other: &Profile) {
        self.runs += other.runs;
        self.wall_s += other.wall_s;
        for (a, b) in self.phases.iter_mut().zip(&other.phases) {
            a.s += b.s;
            a.count += b.count;
        }
        self.event_function_calls += other.event_function_calls;
        self.event_function_s += other.event_function_s;
        if self.stages_s.len() < other.stages_s.len() {
            self.stages_s.resize(other.stages_s.len(), 0.0);
        }
        for (a, b) in self.stages_s.iter_mut().zip(&other.stages_s) {
            *a += b;
        }
    }

    /// The bench JSON `profile` object: per run, seconds, shares of the wall time and
    /// counts per phase.
    pub fn to_json(&self) -> serde_json::Value {
        let k = self.runs.max(1) as f64;
        let wall = self.wall_s;
        let share = |s: f64| if wall > 0.0 { s / wall } else { 0.0 };
        let mut phases = serde_json::Map::new();
        for (name, p) in PHASES.iter().zip(&self.phases) {
            phases.insert(
                (*name).to_string(),
                json!({"s": p.s / k, "share": share(p.s), "count": p.count as f64 / k}),
            );
        }
        let attributed = self.attributed_s();
        json!({
            "runs": self.runs,
            "wall_s": wall / k,
            "phases": phases,
            "attributed_share": share(attributed),
            "unattributed_s": (wall - attributed) / k,
            "event_function_calls": self.event_function_calls as f64 / k,
            "event_function_s": self.event_function_s / k,
            "stages_s": self.stages_s.iter().map(|s| s / k).collect::<Vec<_>>(),
        })
    }
}

/// The plant's own calls timed by [`Profiled`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantTimes {
    pub residual: PhaseTime,
    pub jacobian: PhaseTime,
    pub events: PhaseTime,
}

/// A plant whose residuals, Jacobians and event functions are timed.
pub(crate) struct Profiled<P> {
    pub(crate) inner: P,
    pub(crate) times: PlantTimes,
}

impl<P> Profiled<P> {
    pub(crate) fn new(inner: P) -> Self {
        Profiled {
            inner,
            times: PlantTimes::default(),
        }
    }
}

fn timed<R>(acc: &mut PhaseTime, f: impl FnOnce() -> R) -> R {
    let t0 = Instant::now();
    let r = f();
    acc.s += t0.elapsed().as_secs_f64();
    acc.count += 1;
    r
}

impl<P: DaeSystem> DaeSystem for Profiled<P> {
    fn n(&self) -> usize {
        self.inner.n()
    }
    fn n_diff(&self) -> usize {
        self.inner.n_diff()
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        let inner = &mut self.inner;
        timed(&mut self.times.residual, || inner.residual(t, y, f))
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        let inner = &mut self.inner;
        timed(&mut self.times.jacobian, || inner.jacobian(t, y, jac))
    }
    fn time_derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dfdt: &mut [f64],
    ) -> Result<bool, SystemError> {
        let inner = &mut self.inner;
        timed(&mut self.times.jacobian, || {
            inner.time_derivative(t, y, dfdt)
        })
    }
    fn jacobian_pattern(&self) -> Option<&SparsePattern> {
        self.inner.jacobian_pattern()
    }
    fn sparse_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        values: &mut [f64],
    ) -> Result<(), SystemError> {
        let inner = &mut self.inner;
        timed(&mut self.times.jacobian, || {
            inner.sparse_jacobian(t, y, values)
        })
    }
    fn n_events(&self) -> usize {
        self.inner.n_events()
    }
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        let inner = &mut self.inner;
        timed(&mut self.times.events, || inner.events(t, y, g))
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        self.inner.event_directions(dirs);
    }
    fn event_components(&self, components: &mut [Option<usize>]) {
        self.inner.event_components(components);
    }
}

/// The run-level clock of a profiled run (created by the simulation loop only when the
/// plant is [`Profiled`]).
pub(crate) struct RunClock {
    start: Instant,
    integrate_s: f64,
    restart: PhaseTime,
    /// Integrator timings accrued inside restarts (counted as restart time).
    in_restarts: Timings,
    output: PhaseTime,
    stages: Vec<f64>,
}

impl RunClock {
    pub(crate) fn start() -> Self {
        RunClock {
            start: Instant::now(),
            integrate_s: 0.0,
            restart: PhaseTime::default(),
            in_restarts: Timings::default(),
            output: PhaseTime::default(),
            stages: Vec::new(),
        }
    }

    /// Stage `k` (started at `t0`) is done.
    pub(crate) fn stage_done(&mut self, k: usize, t0: Instant) {
        if self.stages.len() <= k {
            self.stages.resize(k + 1, 0.0);
        }
        self.stages[k] += t0.elapsed().as_secs_f64();
    }
}

fn minus(a: Timings, b: Timings) -> Timings {
    Timings {
        factor_s: a.factor_s - b.factor_s,
        factorizations: a.factorizations - b.factorizations,
        solve_s: a.solve_s - b.solve_s,
        solves: a.solves - b.solves,
        events_s: a.events_s - b.events_s,
        event_steps: a.event_steps - b.event_steps,
    }
}

fn plus(a: Timings, b: Timings) -> Timings {
    Timings {
        factor_s: a.factor_s + b.factor_s,
        factorizations: a.factorizations + b.factorizations,
        solve_s: a.solve_s + b.solve_s,
        solves: a.solves + b.solves,
        events_s: a.events_s + b.events_s,
        event_steps: a.event_steps + b.event_steps,
    }
}

/// Run `f` (building a stage's output rows) as a timed section of `clock`, if any.
pub(crate) fn output_section<R>(clock: &mut Option<RunClock>, f: impl FnOnce() -> R) -> R {
    let Some(c) = clock else {
        return f();
    };
    let t0 = Instant::now();
    let r = f();
    c.output.s += t0.elapsed().as_secs_f64();
    c.output.count += 1;
    r
}

/// Run `f` (one integrator call) as a timed section of `clock`, if any.
pub(crate) fn integrate_section<P: StudyPlant + Timed, R>(
    clock: &mut Option<RunClock>,
    plant: &mut P,
    solver: &mut crate::integrator::Integrator,
    f: impl FnOnce(&mut P, &mut crate::integrator::Integrator) -> R,
) -> R {
    let Some(c) = clock else {
        return f(plant, solver);
    };
    let t0 = Instant::now();
    let r = f(plant, solver);
    c.integrate_s += t0.elapsed().as_secs_f64();
    r
}

/// Run `f` (a consistent restart) as a timed section of `clock`, if any: all its time
/// is restart time; the plant's and the integrator's timers it advanced are taken back
/// out of their phases.
pub(crate) fn restart_section<P: StudyPlant + Timed, R>(
    clock: &mut Option<RunClock>,
    plant: &mut P,
    solver: &mut crate::integrator::Integrator,
    f: impl FnOnce(&mut P, &mut crate::integrator::Integrator) -> R,
) -> R {
    let Some(c) = clock else {
        return f(plant, solver);
    };
    let p0 = plant.plant_times().copied();
    let n0 = solver.timings();
    let t0 = Instant::now();
    let r = f(plant, solver);
    c.restart.s += t0.elapsed().as_secs_f64();
    c.restart.count += 1;
    if let (Some(p0), Some(t)) = (p0, plant.plant_times()) {
        t.residual = p0.residual;
        t.jacobian = p0.jacobian;
        t.events = p0.events;
    }
    c.in_restarts = plus(c.in_restarts, minus(solver.timings(), n0));
    r
}

/// The profile of a finished run.
pub(crate) fn finish(clock: RunClock, plant: PlantTimes, solver: Timings) -> Profile {
    let wall_s = clock.start.elapsed().as_secs_f64();
    let la = minus(solver, clock.in_restarts);
    let loop_sum = plant.residual.s + plant.jacobian.s + la.events_s + la.factor_s + la.solve_s;
    let rest = (clock.integrate_s - loop_sum).max(0.0);
    let phases = [
        plant.residual,
        plant.jacobian,
        PhaseTime {
            s: la.events_s,
            count: la.event_steps,
        },
        PhaseTime {
            s: la.factor_s,
            count: la.factorizations,
        },
        PhaseTime {
            s: la.solve_s,
            count: la.solves,
        },
        clock.restart,
        PhaseTime { s: rest, count: 0 },
        clock.output,
    ];
    Profile {
        runs: 1,
        wall_s,
        phases,
        event_function_calls: plant.events.count,
        event_function_s: plant.events.s,
        stages_s: clock.stages,
    }
}

impl<P: StudyPlant> StudyPlant for Profiled<P> {
    fn layout(&self) -> &Layout {
        self.inner.layout()
    }
    fn models(&self) -> &[ModelKind] {
        self.inner.models()
    }
    fn omega_0(&self) -> f64 {
        self.inner.omega_0()
    }
    fn e_q_const(&self, i: usize) -> f64 {
        self.inner.e_q_const(i)
    }
    fn p_m_at(&self, i: usize, y: &[f64]) -> f64 {
        self.inner.p_m_at(i, y)
    }
    fn law(&self) -> Law {
        self.inner.law()
    }
    fn set_stage(&mut self, stages: &[ReducedStage], k: usize) {
        self.inner.set_stage(stages, k);
    }
    fn set_targets(&mut self, delta_0: &[f64]) {
        self.inner.set_targets(delta_0);
    }
    fn settle_limiters(&mut self, y: &[f64]) -> bool {
        self.inner.settle_limiters(y)
    }
    fn settle_components(&mut self, y: &[f64]) -> bool {
        self.inner.settle_components(y)
    }
    fn apply_component_resets(&mut self, y: &mut [f64]) {
        self.inner.apply_component_resets(y);
    }
    fn clamp_free_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool {
        self.inner.clamp_free_limiters(y, alg_rates)
    }
    fn time_to_limit(&self, y: &[f64], alg_rates: &[f64]) -> Option<f64> {
        self.inner.time_to_limit(y, alg_rates)
    }
    fn switch_limiter(&mut self, index: usize) {
        self.inner.switch_limiter(index);
    }
    fn eval_signals(&mut self, y: &[f64], f: &mut [f64]) {
        self.inner.eval_signals(y, f);
    }
    fn signals(&self) -> &[MachineSignals] {
        self.inner.signals()
    }
    fn guard_hits(&self) -> u64 {
        self.inner.guard_hits()
    }
    fn unknown_name(&self, k: usize) -> String {
        self.inner.unknown_name(k)
    }
    fn hold_outside_domain(&mut self, y: &[f64]) -> bool {
        self.inner.hold_outside_domain(y)
    }
    fn is_held(&self, i: usize) -> bool {
        self.inner.is_held(i)
    }
    fn law_loop_factors(&mut self, y: &[f64]) -> Vec<f64> {
        self.inner.law_loop_factors(y)
    }
}

/// A plant whose phase times a run can read: [`Profiled`] has timers, the plain plants
/// none.
pub trait Timed {
    /// The plant's timers; `None` for a plant without.
    fn plant_times(&mut self) -> Option<&mut PlantTimes> {
        None
    }
}

impl<P> Timed for Profiled<P> {
    fn plant_times(&mut self) -> Option<&mut PlantTimes> {
        Some(&mut self.times)
    }
}

impl Timed for crate::plant::Plant {}

impl Timed for crate::network_dae::UnreducedPlant {}
