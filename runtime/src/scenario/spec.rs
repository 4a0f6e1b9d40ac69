//! What one run is: its spec ([`SimSpec`]: operating point, disturbance, law, plant,
//! horizon, tolerances, method, network form) and its result ([`SimResult`]), and what
//! the spec resolves to on a case (machine models, control components, network form).

use crate::case::{Case, ModelKind};
use crate::disturbance::Disturbance;
use crate::error::Result;
use crate::integrator::Method;
use crate::models::Law;
use crate::network::ScheduledStage;
use crate::network_dae::NetworkForm;
use crate::plant::{MachineControls, RateForm};
use crate::profile::Profile;
use dfl_numerics::radau5::Stats;

/// Default integrator relative tolerance.
pub const DEFAULT_RTOL: f64 = 1e-6;

/// Default integrator absolute tolerance.
pub const DEFAULT_ATOL: f64 = 1e-7;

/// Everything that defines one simulation.
#[derive(Clone, Debug)]
pub struct SimSpec {
    /// Operating point name (`I`, `II`).
    pub op: String,
    /// What disturbs the system: a line fault, a bus fault or timed events.
    pub disturbance: Disturbance,
    pub law: Law,
    /// Machine model overriding every machine's model in the case (`--plant`); `None`:
    /// each machine on the model its case entry names.
    pub plant: Option<ModelKind>,
    /// Horizon from t = 0, s.
    pub t_end: f64,
    /// Output grid step, s.
    pub out_step: f64,
    /// Integrator tolerances.
    pub rtol: f64,
    pub atol: f64,
    /// Integration method (`--method`; Radau IIA by default).
    pub method: Method,
    /// End the run as soon as the stability criterion is violated (CCT searches).
    pub stop_when_unstable: bool,
    /// Outer-loop gains per machine `[k_delta, k_omega, k_p]`; `None`: from the case.
    pub gains: Option<Vec<[f64; 3]>>,
    /// Build the output table (`rows`). Stability searches (CCT, sweeps) only need the
    /// verdict, the separation and the final angles, and skip it; `limited_samples`
    /// is then 0.
    pub record_rows: bool,
    /// Reference machine (index) of the reported angles; `None`: the infinite bus, or
    /// the centre of inertia when the case has none.
    pub angle_ref: Option<usize>,
    /// How a law's current rates enter the DAE (eliminated by default; the implicit
    /// form is the reference the tests compare against).
    pub rate_form: RateForm,
    /// The network form (`--network`): chosen by size (auto, the default), Kron-reduced,
    /// or unreduced (bus voltages as unknowns, sparse LU).
    pub network: NetworkForm,
    /// Split the run's wall time into phases ([`crate::profile`], `dfl bench
    /// --profile`); the result's [`SimResult::profile`]. Off by default.
    pub profile: bool,
    /// Record every unknown of the control components (states and algebraic variables,
    /// named `<variable>_<machine>`) in the output table too (`dfl simulate --states
    /// all`). Off by default.
    pub component_columns: bool,
}

impl SimSpec {
    /// A spec with the case's defaults for horizon and output step.
    pub fn new(
        case: &Case,
        op: &str,
        disturbance: impl Into<Disturbance>,
        law: Law,
        plant: impl Into<Option<ModelKind>>,
    ) -> Self {
        SimSpec {
            op: op.to_string(),
            disturbance: disturbance.into(),
            law,
            plant: plant.into(),
            t_end: case.simulation.t_end_s,
            out_step: case.simulation.out_step_s,
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            method: Method::default(),
            stop_when_unstable: false,
            gains: None,
            record_rows: true,
            angle_ref: None,
            rate_form: RateForm::default(),
            profile: false,
            network: NetworkForm::default(),
            component_columns: false,
        }
    }
}

/// The network stages of `spec` with their start times ([`Disturbance::schedule`]).
pub fn schedule(case: &Case, spec: &SimSpec) -> Result<Vec<ScheduledStage>> {
    spec.disturbance.schedule(case)
}

/// Result of one simulation.
#[derive(Clone, Debug)]
pub struct SimResult {
    pub stable: bool,
    /// Largest rotor-angle separation over the run (infinite bus included), degrees.
    pub max_separation_deg: f64,
    /// Pre-fault rotor angles relative to the infinite bus, degrees.
    pub delta0_deg: Vec<f64>,
    /// Post-fault equilibrium angles (the controller target), degrees.
    pub delta_post_deg: Vec<f64>,
    /// Angles at the last output point, degrees.
    pub final_deg: Vec<f64>,
    /// Time of the last output point.
    pub t_final: f64,
    /// Column names of `rows`.
    pub header: Vec<String>,
    /// Rows on the output grid.
    pub rows: Vec<Vec<f64>>,
    /// Integrator statistics.
    pub stats: Stats,
    /// The integration method that ran.
    pub method: Method,
    /// Residual evaluations in which the `I_q` guard of a law was active.
    pub guard_hits: u64,
    /// Output samples at which some machine's `E_f` sat on a limit.
    pub limited_samples: usize,
    /// Time at which the stability criterion was first violated.
    pub t_unstable: Option<f64>,
    /// Field-voltage limiter switches (events located by the integrator).
    pub limiter_switches: usize,
    /// The phases of the run's wall time when [`SimSpec::profile`] was set.
    pub profile: Option<Profile>,
    /// Each stage in which a machine's field was held outside its law's domain
    /// ([`crate::plant::Plant::hold_outside_domain`]), in time order.
    pub law_holds: Vec<LawHold>,
}

/// A machine's field voltage held through one stage of a run because its law is outside
/// its domain in that stage's network (a bolted fault on its own terminal bus).
#[derive(Clone, Debug, PartialEq)]
pub struct LawHold {
    /// Machine index (case order).
    pub machine: usize,
    /// The stage's span, s.
    pub from_s: f64,
    pub to_s: f64,
}

/// The machines whose model the override `plant` changes, as `NAME MODEL` (their own
/// model); empty without an override.
pub fn overridden_models(case: &Case, plant: Option<ModelKind>) -> Vec<String> {
    let Some(model) = plant else {
        return Vec::new();
    };
    case.machines
        .iter()
        .filter(|m| m.model != model)
        .map(|m| format!("{} {}", m.name, m.model.name()))
        .collect()
}

/// A copy of `case` with every machine on model `plant`, or `case` itself for `None`.
pub fn with_plant(case: &Case, plant: Option<ModelKind>) -> Case {
    let mut case = case.clone();
    if let Some(model) = plant {
        for m in &mut case.machines {
            m.model = model;
        }
    }
    case
}

/// The machine models of a plant on `case` with override `plant`, in words: the one
/// model's name when all machines share it (`one-axis`), else `mixed (G1 classical, G2
/// two-axis)`.
pub fn plant_name(case: &Case, plant: Option<ModelKind>) -> String {
    let models: Vec<ModelKind> = case
        .machines
        .iter()
        .map(|m| plant.unwrap_or(m.model))
        .collect();
    match models.first() {
        Some(first) if models.iter().all(|m| m == first) => first.name().to_string(),
        _ => format!(
            "mixed ({})",
            case.machines
                .iter()
                .zip(&models)
                .map(|(m, k)| format!("{} {}", m.name, k.name()))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Which machines a law drives (machine order): under a law, each machine that the
/// case's controller covers (a `[[controller.machines]]` entry), or every machine when
/// the run gives the gains itself (`explicit_gains`, e.g. a design's candidates); under
/// law none, none. A machine the law does not cover keeps its own exciter and
/// stabilizer, or a constant field. A law whose controller covers no machine is taken
/// to cover every one, so that the run is refused on the first machine's missing gains.
pub fn law_machines(case: &Case, law: Law, explicit_gains: bool) -> Vec<bool> {
    if law == Law::None {
        return vec![false; case.machines.len()];
    }
    let on: Vec<bool> = case
        .machines
        .iter()
        .map(|m| explicit_gains || case.controller.machine(&m.name).is_some())
        .collect();
    if on.contains(&true) {
        on
    } else {
        vec![true; on.len()]
    }
}

/// What drives each machine's field voltage in a run of `case` under `law` (machine
/// order, gains from the case): `law NAME` on each machine the law covers
/// ([`law_machines`]), else `exciter MODEL`, or `constant`.
pub fn field_drives(case: &Case, law: Law) -> Vec<String> {
    case.machines
        .iter()
        .zip(law_machines(case, law, false))
        .map(|(m, on)| match (&m.exciter, on) {
            (_, true) => format!("law {}", law.name()),
            (Some(e), false) => format!("exciter {}", e.model),
            (None, false) => "constant".to_string(),
        })
        .collect()
}

/// What drives each machine's mechanical power in a run of `case` (machine order; the
/// same under every law, which keeps the governors): `governor MODEL` or `constant`.
pub fn mechanical_drives(case: &Case) -> Vec<String> {
    case.machines
        .iter()
        .map(|m| match &m.governor {
            Some(g) => format!("governor {}", g.model),
            None => "constant".to_string(),
        })
        .collect()
}

/// The control components the plant runs on `case`'s machines: the case's exciters,
/// governors and stabilizers ([`MachineControls::of_case`]), except the exciter and
/// stabilizer of each machine a law drives (`law_on`, [`law_machines`]), which keeps its
/// governor (the law keeps the operating point's `P_m` as its reference). Empty when no
/// machine runs a component.
pub fn run_controls(case: &Case, law_on: &[bool]) -> Result<Vec<MachineControls>> {
    if !case.has_components() {
        return Ok(Vec::new());
    }
    let mut controls = MachineControls::of_case(case);
    for (c, &on) in controls.iter_mut().zip(law_on) {
        if on {
            c.exciter = None;
            c.stabilizer = None;
        }
    }
    if controls.iter().all(MachineControls::is_empty) {
        return Ok(Vec::new());
    }
    Ok(controls)
}

/// The network form a run of `spec` takes on `case`: [`NetworkForm::resolve`] on its
/// machine count. Every law and the control components run in either form.
pub fn network_form(case: &Case, spec: &SimSpec) -> NetworkForm {
    spec.network.resolve(case.machines.len())
}
