//! One fault study: load flow and initial state, the controller targets, the network
//! stages, and the stage-by-stage implicit integration with consistent restarts.

use crate::case::{Case, ModelKind};
use crate::disturbance::Disturbance;
use crate::error::{Error, Result};
use crate::init::{self, Equilibrium};
use crate::integrator::{Integrator, Method};
use crate::limiter_restart::LimiterRestart;
use crate::models::{Law, machine_data};
use crate::network::{Network, ScheduledStage, Stage};
use crate::network_dae::{NetworkForm, UnreducedNetwork, UnreducedPlant};
use crate::plant::{
    ControllerParams, Layout, MachineControls, MachineParams, MachineSignals, Plant, RateForm,
};
use crate::profile::{
    self, PlantTimes, Profile, Profiled, RunClock, integrate_section, output_section,
    restart_section,
};
use dfl_numerics::radau5::{ConsistencyOptions, Control, DaeSystem, Options, OutputGrid, Stats};
use nalgebra::DMatrix;

/// Largest integrator step (s).
pub const H_MAX: f64 = 0.1;
/// Points per step at which the limiter event functions are tested. A brief excursion of
/// a law's `E_f` off a limit (a few ms while a fault drives `I_q` through zero) starts and
/// ends inside one step; tested only at step ends it was missed at some tolerances and
/// found at others, and the runs parted by up to 0.9 deg. Testing 8 points per step on the
/// dense output catches it (`runtime/tests/study.rs` compares with tight references). The
/// cubic that interpolates the law's value at the step's four collocation nodes does not:
/// it missed a 7 ms excursion at t = 3.49 s of the proposed-law study (0.27 deg from the
/// tight reference), so the on-limit events are still sampled.
pub const EVENT_SUBSTEPS: usize = 8;

/// Fraction of the controller's last proposed step used as the first step after a
/// limiter event.
pub const RESTART_STEP_FRACTION: f64 = 0.2;

/// Residual bound of the second attempt of a consistent restart whose first Newton
/// iteration stalled at rounding level ([`restart`]).
pub const RESTART_LOOSE_RESIDUAL: f64 = 1e-8;

/// Newton contraction rate up to which the integrator keeps its Jacobian.
pub const JACOBIAN_REUSE_THETA: f64 = 0.05;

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
    /// The network form (`--network`): Kron-reduced (default), unreduced (bus voltages
    /// as unknowns, sparse LU; runs without a law), or chosen by size.
    pub network: NetworkForm,
    /// Split the run's wall time into phases ([`crate::profile`], `dfl bench
    /// --profile`); the result's [`SimResult::profile`]. Off by default.
    pub profile: bool,
    /// Record every unknown of the control components (states and algebraic variables,
    /// named `<variable>_<machine>`) in the output table too (`dfl simulate --states
    /// all`). Off by default.
    pub component_columns: bool,
}

/// The network stages of `spec` with their start times ([`Disturbance::schedule`]).
pub fn schedule(case: &Case, spec: &SimSpec) -> Result<Vec<ScheduledStage>> {
    spec.disturbance.schedule(case)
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
}

/// Bound on limiter switches in one run (chattering guard).
pub const MAX_LIMITER_SWITCHES: usize = 10_000;

/// Largest rotor-angle separation (deg) among the machines of `y` (rotor angles at
/// indices `deltas`), with the infinite bus angle when `include_inf`.
fn separation_of(y: &[f64], deltas: &[usize], theta_inf: f64, include_inf: bool) -> f64 {
    let (mut lo, mut hi) = if include_inf {
        (theta_inf, theta_inf)
    } else {
        (f64::INFINITY, f64::NEG_INFINITY)
    };
    for &k in deltas {
        let d = y[k];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    (hi - lo).to_degrees()
}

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

/// Below this own-input loop factor a failed run names the law's domain as the cause.
const LAW_LOOP_EDGE: f64 = 0.05;

/// After a failed step under a law: a note naming each machine whose law is at the edge
/// of its domain at `y` (the last accepted point), where the law's own field voltage
/// reaches its measured current rates with a loop factor near zero
/// ([`Plant::law_loop_factors`]), or an empty string.
fn law_domain_note<P: StudyPlant>(plant: &mut P, case: &Case, t: f64, y: &[f64]) -> String {
    let factors = plant.law_loop_factors(y);
    let edge: Vec<String> = factors
        .iter()
        .enumerate()
        .filter(|(_, d)| **d < LAW_LOOP_EDGE)
        .map(|(i, d)| {
            let name = case.machines.get(i).map_or("?", |m| m.name.as_str());
            format!("machine {name} (loop factor {d:.3})")
        })
        .collect();
    if edge.is_empty() {
        return String::new();
    }
    format!(
        "; at t = {t} s law {} is at or beyond the edge of its domain: {}: the law measures current rates its own field voltage drives, and where the network's input gain L_g P_e vanishes (loop factor 0) it cannot be solved for E_f",
        plant.law().name(),
        edge.join(", ")
    )
}

/// An integrator error with the offending unknown named.
fn integrator_error<P: StudyPlant>(
    plant: &P,
    context: String,
    e: dfl_numerics::radau5::IntegratorError,
) -> Error {
    use dfl_numerics::radau5::IntegratorError as E;
    let comp = match &e {
        E::NewtonFailure { component, .. }
        | E::StepSizeUnderflow { component, .. }
        | E::TooManySteps { component, .. }
        | E::NonFinite { component, .. }
        | E::SingularMatrix { component, .. }
        | E::ConsistencyFailure { component, .. } => Some(*component),
        _ => None,
    };
    let unknown = comp
        .filter(|&c| c < plant.n())
        .map(|c| format!("unknown {c} = {}", plant.unknown_name(c)));
    Error::Integrator {
        context,
        source: e,
        unknown,
    }
}

/// The case prepared for one operating point, plant and fault: equilibria and the
/// reduced networks of every stage (computed once).
pub struct Prepared {
    pub case: Case,
    pub pre: Equilibrium,
    pub post: Equilibrium,
    /// (start time when prepared, reduced G, reduced B) per stage, in the order of
    /// [`crate::network::fault_schedule`]; a simulation takes the times from its spec.
    /// In the unreduced form the matrices are empty (0 x 0): see `unreduced`.
    pub stages: Vec<(f64, DMatrix<f64>, DMatrix<f64>)>,
    pub theta_inf: f64,
    /// The stage networks in the unreduced form (the spec's [`SimSpec::network`]
    /// resolved to [`NetworkForm::Unreduced`]), `None` in the reduced form.
    pub unreduced: Option<UnreducedNetwork>,
    /// The control components the plant runs, one entry per machine ([`run_controls`]);
    /// empty when no machine runs one ([`build_plant`] then builds the plant without).
    pub controls: Vec<MachineControls>,
}

/// The control components the plant of `spec` runs on `case`'s machines: the case's
/// exciters, governors and stabilizers ([`Case::machine_controls`]) under law none;
/// under a law, which replaces every machine's exciter and stabilizer, its governors
/// (the law keeps the operating point's `P_m` as its reference). Empty when no machine
/// runs a component.
pub fn run_controls(case: &Case, law: Law) -> Result<Vec<MachineControls>> {
    if !case.has_components() {
        return Ok(Vec::new());
    }
    let mut controls = case.machine_controls();
    if law != Law::None {
        for c in &mut controls {
            c.exciter = None;
            c.stabilizer = None;
        }
        if controls.iter().all(MachineControls::is_empty) {
            return Ok(Vec::new());
        }
    }
    Ok(controls)
}

/// What drives each machine's field voltage in a run of `case` under `law` (machine
/// order): `law NAME`, `exciter MODEL`, or `constant`.
pub fn field_drives(case: &Case, law: Law) -> Vec<String> {
    case.machines
        .iter()
        .map(|m| match (&m.exciter, law) {
            (_, l) if l != Law::None => format!("law {}", l.name()),
            (Some(e), _) => format!("exciter {}", e.model),
            (None, _) => "constant".to_string(),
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

/// The note to print when `--plant` overrides the case's machine models, `None` when it
/// changes nothing.
pub fn override_note(case: &Case, plant: Option<ModelKind>) -> Option<String> {
    let model = plant?;
    let changed: Vec<String> = case
        .machines
        .iter()
        .filter(|m| m.model != model)
        .map(|m| format!("{} {}", m.name, m.model.name()))
        .collect();
    (!changed.is_empty()).then(|| {
        format!(
            "note: --plant {} overrides the case's machine models ({})",
            model.name(),
            changed.join(", ")
        )
    })
}

/// Why a run cannot take the unreduced network form that its spec names.
#[derive(Clone, Debug, PartialEq)]
pub enum FormConflict {
    /// The run is under a law (the laws measure current rates, which need the
    /// bus-voltage rates in that form).
    Law(Law),
    /// The machine (name) has control components, which run in the reduced form only.
    Components(String),
}

impl FormConflict {
    /// The reason in words (no option names: the caller adds its own).
    pub fn reason(&self) -> String {
        match self {
            FormConflict::Law(l) => format!(
                "runs with law {} are not supported in the unreduced network form (the laws measure current rates, which need the bus-voltage rates there)",
                l.name()
            ),
            FormConflict::Components(m) => format!(
                "machine {m} has control components (exciter, governor or stabilizer), which run in the reduced network form only"
            ),
        }
    }
}

/// The network form a run of `spec` takes on `case` (its machine models as the spec
/// overrides them): [`NetworkForm::resolve`], with `Auto` kept reduced where the
/// unreduced form cannot run; an explicitly unreduced spec that cannot run is a
/// [`FormConflict`].
pub fn network_form(case: &Case, spec: &SimSpec) -> std::result::Result<NetworkForm, FormConflict> {
    let form = spec.network.resolve(case.machines.len(), spec.law);
    if form != NetworkForm::Unreduced {
        return Ok(form);
    }
    if spec.law != Law::None {
        return Err(FormConflict::Law(spec.law));
    }
    let with_components = case
        .machines
        .iter()
        .find(|m| m.exciter.is_some() || m.governor.is_some() || m.stabilizer.is_some());
    match with_components {
        Some(_) if spec.network == NetworkForm::Auto => Ok(NetworkForm::Reduced),
        Some(m) => Err(FormConflict::Components(m.name.clone())),
        None => Ok(form),
    }
}

/// Load flows, initial state and stage networks for `spec`.
///
/// `spec` is taken as checked at the front door ([`crate::study::validate`]): the fault
/// times, tolerances, laws and network form.
pub fn prepare(case: &Case, spec: &SimSpec) -> Result<Prepared> {
    let case = with_plant(case, spec.plant);
    let controls = run_controls(&case, spec.law)?;
    let form = network_form(&case, spec).map_err(|c| Error::bad_input(c.reason()))?;
    // The unreduced form never forms a dense matrix: sparse load flows, no Kron
    // reduction of the equilibria (each machine's steady state follows from its own
    // terminal voltage and current). The reduced form keeps the dense path of old.
    let unreduced = form == NetworkForm::Unreduced;
    let lf_opts = crate::loadflow::Options {
        linear: if unreduced {
            crate::loadflow::LinearForm::Sparse
        } else {
            crate::loadflow::LinearForm::Auto
        },
        ..Default::default()
    };
    // Power loads as admittances at the solved voltage, machine data on the system
    // base, the slack machine's P_m solved; the study case comes back unchanged.
    let case = crate::loadflow::transient_case_with(&case, &spec.op, &lf_opts).map_err(|e| {
        Error::Init {
            context: format!("transient case of operating point {}", spec.op),
            source: e.into(),
        }
    })?;
    let op = case.operating_point(&spec.op)?.clone();
    let pre = init::equilibrium_with(&case, &op, &Stage::Intact, &lf_opts, !unreduced).map_err(
        |source| Error::Init {
            context: format!("pre-fault equilibrium of operating point {}", spec.op),
            source,
        },
    )?;
    let sched = schedule(&case, spec)?;
    if let Some(isl) =
        crate::network::first_islanding(&case, &sched).map_err(|source| Error::Network {
            context: "islanding check".into(),
            source,
        })?
    {
        return Err(Error::Islanded {
            t_s: isl.t_s,
            islands: isl.islands,
        });
    }
    let post_stage = sched.last().map_or(Stage::Intact, |s| s.stage.clone());
    let post = init::equilibrium_with(&case, &op, &post_stage, &lf_opts, !unreduced).map_err(
        |source| Error::Init {
            context: format!(
                "post-fault equilibrium (controller target), operating point {}",
                spec.op
            ),
            source,
        },
    )?;
    let mut stages = Vec::new();
    let mut nets = Vec::new();
    for s in sched {
        let context = || {
            format!(
                "network of stage {:?} starting at t = {} s",
                s.stage, s.t_start_s
            )
        };
        let net = Network::new(&case, &s.stage).map_err(|source| Error::Network {
            context: context(),
            source,
        })?;
        if form == NetworkForm::Unreduced {
            stages.push((s.t_start_s, DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)));
            nets.push(net);
            continue;
        }
        let red = net.reduce().map_err(|source| Error::Network {
            context: context(),
            source,
        })?;
        stages.push((s.t_start_s, red.g.clone(), red.b.clone()));
    }
    let unreduced = (form == NetworkForm::Unreduced)
        .then(|| UnreducedNetwork::new(&nets, pre.infinite_voltage));
    let theta_inf = pre.infinite_voltage.arg();
    Ok(Prepared {
        case,
        pre,
        post,
        stages,
        theta_inf,
        unreduced,
        controls,
    })
}

/// Build the plant for a prepared case (reduced network form), with the control
/// components of [`Prepared::controls`] when there are any
/// ([`build_plant_with_components`]).
pub fn build_plant(prep: &Prepared, spec: &SimSpec) -> Result<Plant> {
    if prep.unreduced.is_some() {
        return Err(Error::BadInput(
            "the case was prepared for the unreduced network form: use build_unreduced_plant"
                .into(),
        ));
    }
    if !prep.controls.is_empty() {
        return build_plant_with_components(prep, spec, prep.controls.clone());
    }
    let case = &prep.case;
    let omega_0 = case.omega_0();
    let (machines, control) = machine_inputs(prep, spec)?;
    let v_inf = prep.pre.infinite_voltage;
    let mut plant = Plant::with_rate_form(
        case.machines.iter().map(|m| m.model).collect(),
        spec.law,
        omega_0,
        machines,
        control,
        [v_inf.norm(), v_inf.arg()],
        spec.rate_form,
    )
    .map_err(|e| named_machine(case, e))?;
    let (_, g, b) = &prep.stages[0];
    plant.set_network(g, b);
    set_up_laws(prep, spec, &mut plant)?;
    Ok(plant)
}

/// The laws' angle reference and anchoring on a plant in its first stage (components
/// at rest). Without an infinite bus the laws measure angles and speeds from the centre
/// of inertia (docs/case.md, "Angle reference of the laws") and aim their inner loop at
/// the operating point's own output ([`Plant::anchor_laws`]): otherwise the two-axis
/// model and the proposed law leave the closed loop with no equilibrium at rest. With
/// an infinite bus the laws stay as the seed derives them (the angle absorbs the
/// difference).
fn set_up_laws(prep: &Prepared, spec: &SimSpec, plant: &mut Plant) -> Result<()> {
    let case = &prep.case;
    if spec.law != Law::None && law_angle_reference(case) == LawAngleReference::CentreOfInertia {
        plant
            .set_law_reference(Some(coi_weights(case)))
            .map_err(Error::from)?;
        let y0 = initial_vector(prep, plant);
        plant.anchor_laws(&y0).map_err(Error::from)?;
    }
    Ok(())
}

/// Build the plant for a case prepared in the unreduced network form (no law), in its
/// first stage.
pub fn build_unreduced_plant(prep: &Prepared, spec: &SimSpec) -> Result<UnreducedPlant> {
    let net = prep.unreduced.clone().ok_or_else(|| {
        Error::BadInput("the case was prepared for the reduced network form".into())
    })?;
    let case = &prep.case;
    let (machines, control) = machine_inputs(prep, spec)?;
    let plant = UnreducedPlant::new(
        case.machines.iter().map(|m| m.model).collect(),
        case.omega_0(),
        machines,
        control.iter().map(|c| c.e_f_fixed).collect(),
        net,
    )?;
    Ok(plant)
}

/// The machine data and controller data of every machine of a prepared case.
fn machine_inputs(
    prep: &Prepared,
    spec: &SimSpec,
) -> Result<(Vec<MachineParams>, Vec<ControllerParams>)> {
    let case = &prep.case;
    let omega_0 = case.omega_0();
    let mut machines = Vec::new();
    let mut control = Vec::new();
    for (k, (m, mi)) in case.machines.iter().zip(&prep.pre.machines).enumerate() {
        let op = case.operating_point(&spec.op)?;
        let sp = op.setpoint(&m.name).ok_or_else(|| {
            Error::BadInput(format!(
                "operating point {} has no set point for machine {}",
                spec.op, m.name
            ))
        })?;
        // P_m holds the equilibrium: the air-gap power, the set point's terminal P plus
        // the stator loss r_a |I_t|^2 (exactly the set point when r_a = 0).
        let p_m = sp.p_m_pu + m.r_a_pu * mi.i_t.norm_sqr();
        machines.push(machine_data(m, omega_0, p_m, mi.e_q_prime));
        let gains = match &spec.gains {
            // No law: the gains are never used.
            _ if spec.law == Law::None => [0.0; 3],
            Some(g) => *g
                .get(k)
                .ok_or_else(|| Error::BadInput(format!("no gains given for machine {}", m.name)))?,
            None if case.controller.machine(&m.name).is_none() => {
                return Err(Error::BadInput(format!(
                    "law {} needs gains: controller.machines has no entry for machine {} (give a [[controller.machines]] table with gains, or lq weights with design = \"lq\")",
                    spec.law.name(),
                    m.name
                )));
            }
            None => crate::controller::case_gains(case, omega_0, k)?,
        };
        let [e_f_min, e_f_max] = case.controller.limits(&m.name);
        control.push(ControllerParams {
            k: gains,
            delta_0: mi.delta,
            e_f_min,
            e_f_max,
            e_f_fixed: mi.e_f,
            y_offset: 0.0,
        });
    }
    Ok((machines, control))
}

/// Initial unknown vector (states and algebraic variables) of the plant, with its
/// components' rest values ([`Plant::init_components`]; zeros if it did not run).
pub fn initial_vector(prep: &Prepared, plant: &Plant) -> Vec<f64> {
    let mut y = initial_unknowns(prep, &plant.layout, plant.layout.n);
    plant.component_rest(&mut y);
    y
}

/// [`build_plant`] with control components on the machines (`controls`, one entry per
/// machine; [`Plant::with_components`]), put at rest at the pre-fault operating point
/// ([`Plant::init_components`]): [`initial_vector`] then includes their unknowns.
pub fn build_plant_with_components(
    prep: &Prepared,
    spec: &SimSpec,
    controls: Vec<MachineControls>,
) -> Result<Plant> {
    if prep.unreduced.is_some() {
        return Err(Error::BadInput(
            "control components run in the reduced network form only".into(),
        ));
    }
    let case = &prep.case;
    let (machines, control) = machine_inputs(prep, spec)?;
    let v_inf = prep.pre.infinite_voltage;
    let mut plant = Plant::with_components(
        case.machines.iter().map(|m| m.model).collect(),
        spec.law,
        case.omega_0(),
        machines,
        control,
        [v_inf.norm(), v_inf.arg()],
        spec.rate_form,
        controls,
    )
    .map_err(|e| named_machine(case, e))?;
    let (_, g, b) = &prep.stages[0];
    plant.set_network(g, b);
    let mut y0 = initial_unknowns(prep, &plant.layout, plant.layout.n);
    plant
        .init_components(&mut y0)
        .map_err(|e| named_machine(case, e))?;
    set_up_laws(prep, spec, &mut plant)?;
    Ok(plant)
}

/// A component error with the machine named as in `case` (the plant numbers them).
fn named_machine(case: &Case, e: crate::plant::PlantError) -> Error {
    match e {
        crate::plant::PlantError::Component {
            machine,
            model,
            role,
            component,
            reason,
        } => {
            let name = case
                .machines
                .get(machine.wrapping_sub(1))
                .map_or_else(|| machine.to_string(), |m| m.name.clone());
            Error::BadInput(format!(
                "machine {name} ({model} model): {role} {component} {reason}"
            ))
        }
        crate::plant::PlantError::LawNeedsField {
            law,
            machine,
            model,
            reason,
        } => {
            let name = case
                .machines
                .get(machine.wrapping_sub(1))
                .map_or_else(|| machine.to_string(), |m| m.name.clone());
            Error::BadInput(format!(
                "law {law} cannot control machine {name} ({model} model): {reason}"
            ))
        }
        e => e.into(),
    }
}

/// Run one simulation of a plant built for `prep` (e.g. by
/// [`build_plant_with_components`], possibly changed since, such as a setpoint step)
/// from `y`; also returns the unknowns at the end of the run.
pub fn simulate_plant(
    prep: &Prepared,
    spec: &SimSpec,
    plant: Plant,
    y: Vec<f64>,
) -> Result<(SimResult, Vec<f64>)> {
    if prep.unreduced.is_some() {
        return Err(Error::BadInput(
            "the case was prepared for the unreduced network form: a dense plant cannot run it"
                .into(),
        ));
    }
    if !plant.component_rest(&mut vec![0.0; plant.n()]) {
        return Err(Error::BadInput(
            "the plant's control components were not put at rest (Plant::init_components)".into(),
        ));
    }
    if spec.profile {
        run_final(prep, spec, Profiled::new(plant), y)
    } else {
        run_final(prep, spec, plant, y)
    }
}

/// Initial unknown vector of the unreduced plant: the machine part as for the reduced
/// plant, bus voltages zero (the consistent restart at the first stage solves them).
pub fn initial_unreduced_vector(prep: &Prepared, plant: &UnreducedPlant) -> Vec<f64> {
    initial_unknowns(prep, &plant.layout, DaeSystem::n(plant))
}

/// The machine part of the initial unknowns in `layout`, zeros up to `n`.
fn initial_unknowns(prep: &Prepared, lay: &Layout, n: usize) -> Vec<f64> {
    let mut y = vec![0.0; n];
    for (i, mi) in prep.pre.machines.iter().enumerate() {
        for (c, v) in mi.state.iter().enumerate() {
            y[lay.x(i, c)] = *v;
        }
        if let Some(o) = lay.ef {
            y[o + i] = mi.e_f;
        }
        // The algebraic source (two-axis: the d-axis source behind x'_d).
        if let Some(ps) = lay.machines[i].psi {
            y[ps] = mi.e_d_source;
        }
    }
    y
}

/// Whether the output table has `e_d_prime_*` columns: some machine has that state.
fn has_e_d_prime(models: &[ModelKind]) -> bool {
    models
        .iter()
        .any(|m| m.state_names().contains(&"e_d_prime"))
}

/// Column names of the output table for machines on `models`.
pub fn header(models: &[ModelKind]) -> Vec<String> {
    let n = models.len();
    let mut h = vec!["t".to_string()];
    for q in ["delta", "omega", "e_q_prime", "e_f", "p_e", "p_m"] {
        for i in 1..=n {
            h.push(if q == "delta" {
                format!("delta_{i}_deg")
            } else {
                format!("{q}_{i}")
            });
        }
    }
    if has_e_d_prime(models) {
        for i in 1..=n {
            h.push(format!("e_d_prime_{i}"));
        }
    }
    h
}

/// Run one simulation.
pub fn simulate(case: &Case, spec: &SimSpec) -> Result<SimResult> {
    let prep = prepare(case, spec)?;
    simulate_prepared(&prep, spec)
}

/// Run one simulation on a prepared case (in the network form it was prepared for).
pub fn simulate_prepared(prep: &Prepared, spec: &SimSpec) -> Result<SimResult> {
    // A profiled run wraps the plant in timers (a separate instantiation of the loop:
    // the default one reads no clock).
    if prep.unreduced.is_some() {
        let plant = build_unreduced_plant(prep, spec)?;
        let y = initial_unreduced_vector(prep, &plant);
        if spec.profile {
            run(prep, spec, Profiled::new(plant), y)
        } else {
            run(prep, spec, plant, y)
        }
    } else {
        let plant = build_plant(prep, spec)?;
        let y = initial_vector(prep, &plant);
        if spec.profile {
            run(prep, spec, Profiled::new(plant), y)
        } else {
            run(prep, spec, plant, y)
        }
    }
}

/// What the simulation loop needs of a plant, in either network form.
pub(crate) trait StudyPlant: DaeSystem {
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
    fn set_stage(&mut self, prep: &Prepared, k: usize);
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
    fn switch_limiter(&mut self, index: usize);
    /// Evaluate at `y` for the machine outputs in [`StudyPlant::signals`].
    fn eval_signals(&mut self, y: &[f64], f: &mut [f64]);
    fn signals(&self) -> &[MachineSignals];
    fn guard_hits(&self) -> u64;
    fn unknown_name(&self, k: usize) -> String;
    /// Per machine under a law, its law's own-input loop factor at `y`
    /// ([`Plant::law_loop_factors`]); empty without a law.
    fn law_loop_factors(&mut self, _y: &[f64]) -> Vec<f64> {
        Vec::new()
    }
    /// The timers of a profiled plant ([`crate::profile::Profiled`]); `None` otherwise.
    fn plant_times(&mut self) -> Option<&mut PlantTimes> {
        None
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
    fn set_stage(&mut self, prep: &Prepared, k: usize) {
        self.inner.set_stage(prep, k);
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
    fn plant_times(&mut self) -> Option<&mut PlantTimes> {
        Some(&mut self.times)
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
    fn set_stage(&mut self, prep: &Prepared, k: usize) {
        let (_, g, b) = &prep.stages[k];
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
    fn law_loop_factors(&mut self, y: &[f64]) -> Vec<f64> {
        Plant::law_loop_factors(self, y)
    }
}

impl StudyPlant for UnreducedPlant {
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
        Law::None
    }
    fn set_stage(&mut self, _prep: &Prepared, k: usize) {
        UnreducedPlant::set_stage(self, k);
    }
    // No law: no targets, no limiters.
    fn set_targets(&mut self, _delta_0: &[f64]) {}
    fn settle_limiters(&mut self, _y: &[f64]) -> bool {
        false
    }
    fn clamp_free_limiters(&mut self, _y: &[f64], _alg_rates: Option<&[f64]>) -> bool {
        false
    }
    fn switch_limiter(&mut self, _index: usize) {}
    fn eval_signals(&mut self, y: &[f64], f: &mut [f64]) {
        UnreducedPlant::eval_signals(self, y, f);
    }
    fn signals(&self) -> &[MachineSignals] {
        &self.signals
    }
    fn guard_hits(&self) -> u64 {
        0
    }
    fn unknown_name(&self, k: usize) -> String {
        self.name(k)
    }
}

/// The simulation loop of [`simulate_prepared`] on `plant` from `y`.
fn run<P: StudyPlant>(prep: &Prepared, spec: &SimSpec, plant: P, y: Vec<f64>) -> Result<SimResult> {
    run_final(prep, spec, plant, y).map(|(r, _)| r)
}

/// [`run`], also returning the unknowns at the end of the run.
fn run_final<P: StudyPlant>(
    prep: &Prepared,
    spec: &SimSpec,
    mut plant: P,
    mut y: Vec<f64>,
) -> Result<(SimResult, Vec<f64>)> {
    let mut clock = plant.plant_times().is_some().then(RunClock::start);
    let n = plant.layout().n_machines;
    let opts = Options {
        rtol: spec.rtol,
        atol: spec.atol.into(),
        h_max: H_MAX,
        event_substeps: EVENT_SUBSTEPS,
        // Start each stage with Hairer's starting-step estimate instead of 1e-6 (a
        // stage begins at every switching and limiter event: the ramp-up from 1e-6
        // cost about 10 steps per study run).
        auto_h0: true,
        // Keep the Jacobian while the Newton contraction stays below 0.05 (RADAU5's
        // default 0.001 re-evaluated it at every other step; measured on the study
        // runs: 79 -> 7 Jacobians without control, 339 -> 143 with the proposed law, the
        // run 15-20 % faster at the same accuracy).
        jacobian_reuse_theta: JACOBIAN_REUSE_THETA,
        ..Options::default()
    };
    let mut solver =
        Integrator::new(spec.method, plant.n(), plant.n_diff(), opts).map_err(|source| {
            Error::Integrator {
                context: format!("integrator {}", spec.method.name()),
                source,
                unknown: None,
            }
        })?;
    solver.set_timing(clock.is_some());
    let mut grid = OutputGrid::uniform(0.0, spec.out_step, spec.t_end).map_err(|source| {
        Error::Integrator {
            context: "output grid".into(),
            source,
            unknown: None,
        }
    })?;
    let stab = &prep.case.stability;
    let limit = stab.max_separation_deg;
    let theta_inf = prep.theta_inf;
    let post_targets: Vec<f64> = prep.post.machines.iter().map(|m| m.delta).collect();
    let pre_targets: Vec<f64> = prep.pre.machines.iter().map(|m| m.delta).collect();

    let mut hdr = header(plant.models());
    // The control components' unknowns (`--states all`): indices and names.
    let comp_cols: Vec<usize> = if spec.component_columns {
        let lay = plant.layout();
        (lay.n_machine_states..lay.n_diff)
            .chain(lay.components_alg..lay.n)
            .collect()
    } else {
        Vec::new()
    };
    hdr.extend(comp_cols.iter().map(|&k| plant.unknown_name(k)));
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(grid.points().len());
    let mut max_sep: f64 = 0.0;
    let mut t_unstable = None;
    let mut limited_samples = 0usize;
    let mut stopped = false;
    // Output points of the current stage: times and the unknown vectors, flat
    // (stride `plant.n()`), reused across stages so that the step loop does not allocate.
    let n_unknowns = plant.n();
    let mut raw_t: Vec<f64> = Vec::with_capacity(grid.points().len());
    let mut raw_y: Vec<f64> = Vec::with_capacity(grid.points().len() * n_unknowns);
    let mut fbuf = vec![0.0; plant.n()];
    // Under a law, the last output point (time, unknowns), where a failed run examines
    // the law's domain (law_domain_note); allocated here, not in the step loop.
    let watch_law = plant.law() != Law::None;
    let mut last_point: (f64, Vec<f64>) = (
        0.0,
        Vec::with_capacity(if watch_law { n_unknowns } else { 0 }),
    );
    let mut limiter_switches = 0usize;
    let mut limiter_restart = LimiterRestart::new(&plant);
    // The last output point: time and rotor angles (deg), overwritten in place.
    let mut last_t: Option<f64> = None;
    let mut last_deg: Vec<f64> = Vec::with_capacity(n);
    let deltas: Vec<usize> = (0..n).map(|i| plant.layout().delta(i)).collect();
    // Output columns: E'_q (the state, or the classical model's constant) and E'_d (the
    // state, 0 for a model without it), by name.
    let e_q_cols: Vec<Option<usize>> = (0..n)
        .map(|i| plant.layout().state(i, "e_q_prime"))
        .collect();
    let e_d_cols: Option<Vec<Option<usize>>> = has_e_d_prime(plant.models()).then(|| {
        (0..n)
            .map(|i| plant.layout().state(i, "e_d_prime"))
            .collect()
    });
    // Without an infinite bus the criterion is the largest separation between two
    // machines (a case's include_infinite_bus has nothing to include then).
    let include_inf = stab.include_infinite_bus && prep.case.infinite_bus.is_some();
    // Reported angles: relative to the infinite bus, a reference machine, or the
    // centre of inertia (weights H_i on the system base).
    let reference = AngleReference::new(&prep.case, spec.angle_ref, theta_inf)?;

    // Stage boundaries from the spec's switching times (the prepared networks do not
    // depend on them, so one preparation serves every clearing time): stage k runs from
    // its start to the next start (or t_end).
    let schedule = schedule(&prep.case, spec)?;
    if schedule.len() != prep.stages.len() {
        return Err(Error::StageMismatch {
            prepared: prep.stages.len(),
            sequence: schedule.len(),
        });
    }
    let mut bounds: Vec<(f64, f64, usize)> = Vec::new();
    for (k, st) in schedule.iter().enumerate() {
        if st.t_start_s >= spec.t_end {
            break;
        }
        let t_stop = schedule
            .get(k + 1)
            .map(|s| s.t_start_s)
            .unwrap_or(spec.t_end)
            .min(spec.t_end);
        bounds.push((st.t_start_s, t_stop, k));
    }

    for (t_start, t_stop, k) in bounds {
        let stage_clock = clock.as_ref().map(|_| std::time::Instant::now());
        plant.set_stage(prep, k);
        // The controller aims at the equilibrium of the network that follows the fault.
        plant.set_targets(if k == 0 { &pre_targets } else { &post_targets });
        raw_t.clear();
        raw_y.clear();
        let mut t = t_start;
        restart_section(&mut clock, &mut plant, &mut solver, |plant, solver| {
            restart(plant, solver, t, &mut y, true)?;
            // The consistent solve evaluated the Jacobian on this stage's network: keep it.
            solver.reuse_restart_jacobian();
            Ok::<(), Error>(())
        })?;
        loop {
            let mut unstable_now = false;
            // Per output point: the separation, the instability time and the last point
            // here; the unknown vectors are kept only to build the recorded rows after
            // the stage (which evaluates the plant, busy in the integrator here).
            let out = integrate_section(&mut clock, &mut plant, &mut solver, |plant, solver| {
                solver.integrate(plant, t, &mut y, t_stop, &mut grid, |tt, yy| {
                    if watch_law {
                        last_point.0 = tt;
                        last_point.1.clear();
                        last_point.1.extend_from_slice(yy);
                    }
                    let sep = separation_of(yy, &deltas, theta_inf, include_inf);
                    max_sep = max_sep.max(sep);
                    last_t = Some(tt);
                    last_deg.clear();
                    let r = reference.of(yy, &deltas);
                    last_deg.extend(deltas.iter().map(|&k| (yy[k] - r).to_degrees()));
                    if spec.record_rows {
                        raw_t.push(tt);
                        raw_y.extend_from_slice(yy);
                    }
                    if sep > limit && t_unstable.is_none() {
                        t_unstable = Some(tt);
                        if spec.stop_when_unstable {
                            unstable_now = true;
                            return Control::Stop;
                        }
                    }
                    Control::Continue
                })
            });
            let outcome = out.map_err(|e| {
                let mut context =
                    format!("integration failed in stage {k} ({t_start} s to {t_stop} s)");
                if watch_law {
                    let (tp, yp) = if last_point.1.is_empty() {
                        (t, &y)
                    } else {
                        (last_point.0, &last_point.1)
                    };
                    context.push_str(&law_domain_note(&mut plant, &prep.case, tp, yp));
                }
                integrator_error(&plant, context, e)
            })?;
            if unstable_now || outcome.stopped {
                stopped = unstable_now;
                break;
            }
            match outcome.event {
                Some(_) => {
                    t = outcome.t;
                    limiter_switches += 1;
                    if limiter_switches > MAX_LIMITER_SWITCHES {
                        return Err(Error::LimiterChattering {
                            limit: MAX_LIMITER_SWITCHES,
                            t,
                        });
                    }
                    restart_section(&mut clock, &mut plant, &mut solver, |plant, solver| {
                        limiter_restart.after_event(plant, solver, t, &mut y)
                    })?;
                }
                None => break,
            }
        }
        // Recorded rows (raw_t is empty unless spec.record_rows).
        output_section(&mut clock, || {
            for (t, yy) in raw_t.iter().zip(raw_y.chunks_exact(n_unknowns)) {
                plant.eval_signals(yy, &mut fbuf);
                let lay = plant.layout();
                let mut row = Vec::with_capacity(hdr.len());
                row.push(*t);
                let r = reference.of(yy, &deltas);
                for i in 0..n {
                    row.push((yy[lay.delta(i)] - r).to_degrees());
                }
                for i in 0..n {
                    row.push(plant.omega_0() + yy[lay.omega(i)]);
                }
                for (i, col) in e_q_cols.iter().enumerate() {
                    row.push(col.map_or(plant.e_q_const(i), |k| yy[k]));
                }
                for i in 0..n {
                    row.push(plant.signals()[i].e_f);
                }
                for i in 0..n {
                    row.push(plant.signals()[i].p_e);
                }
                for i in 0..n {
                    row.push(plant.p_m_at(i, yy));
                }
                if let Some(cols) = &e_d_cols {
                    for col in cols {
                        row.push(col.map_or(0.0, |k| yy[k]));
                    }
                }
                row.extend(comp_cols.iter().map(|&k| yy[k]));
                if plant.signals().iter().any(|s| s.limited) && plant.law() != Law::None {
                    limited_samples += 1;
                }
                rows.push(row);
            }
        });
        if let (Some(c), Some(t0)) = (clock.as_mut(), stage_clock) {
            c.stage_done(k, t0);
        }
        if stopped {
            break;
        }
    }
    let t_final = last_t.ok_or(Error::NoOutput)?;
    let final_deg = last_deg;
    let profile = match (clock, plant.plant_times()) {
        (Some(c), Some(times)) => Some(profile::finish(c, *times, solver.timings())),
        _ => None,
    };
    Ok((
        SimResult {
            stable: t_unstable.is_none(),
            max_separation_deg: max_sep,
            delta0_deg: reference.equilibrium_deg(&prep.pre),
            delta_post_deg: reference.equilibrium_deg(&prep.post),
            final_deg,
            t_final,
            header: hdr,
            rows,
            stats: solver.stats(),
            method: solver.method(),
            limiter_switches,
            profile,
            guard_hits: plant.guard_hits(),
            limited_samples,
            t_unstable,
        },
        y,
    ))
}

/// The angle the reported rotor angles are measured from.
#[derive(Clone, Debug)]
enum AngleReference {
    /// A fixed angle (the infinite bus), rad.
    Fixed(f64),
    /// Machine `k`'s rotor angle.
    Machine(usize),
    /// The centre of inertia: weights `H_i / sum H` (system base).
    CentreOfInertia(Vec<f64>),
}

impl AngleReference {
    fn new(case: &Case, machine: Option<usize>, theta_inf: f64) -> Result<AngleReference> {
        if let Some(k) = machine {
            if k >= case.machines.len() {
                return Err(Error::BadInput(format!(
                    "angle reference machine {} out of range 1..={}",
                    k + 1,
                    case.machines.len()
                )));
            }
            return Ok(AngleReference::Machine(k));
        }
        if case.infinite_bus.is_some() {
            return Ok(AngleReference::Fixed(theta_inf));
        }
        Ok(AngleReference::CentreOfInertia(coi_weights(case)))
    }

    /// The reference angle (rad) for the rotor angles `deltas` of `y`.
    fn of(&self, y: &[f64], deltas: &[usize]) -> f64 {
        match self {
            AngleReference::Fixed(t) => *t,
            AngleReference::Machine(k) => y[deltas[*k]],
            AngleReference::CentreOfInertia(w) => {
                w.iter().zip(deltas).map(|(w, &k)| w * y[k]).sum()
            }
        }
    }

    /// The rotor angles of an equilibrium relative to this reference, degrees.
    fn equilibrium_deg(&self, eq: &Equilibrium) -> Vec<f64> {
        let d: Vec<f64> = eq.machines.iter().map(|m| m.delta).collect();
        let idx: Vec<usize> = (0..d.len()).collect();
        let r = self.of(&d, &idx);
        d.iter().map(|x| (x - r).to_degrees()).collect()
    }
}

/// Centre-of-inertia weights `H_i / sum_j H_j` of the machines of `case`, with `H` on
/// the system base (`case` as prepared: [`Case::on_system_base`]).
pub fn coi_weights(case: &Case) -> Vec<f64> {
    let h: Vec<f64> = case
        .on_system_base()
        .machines
        .iter()
        .map(|m| m.h_s)
        .collect();
    let total: f64 = h.iter().sum();
    h.iter().map(|x| x / total).collect()
}

/// The frame in which the control laws measure rotor angles and speeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LawAngleReference {
    /// The network frame fixed by the infinite bus (the seed's system).
    InfiniteBus,
    /// The centre of inertia of the machines' angles and speeds (no infinite bus).
    CentreOfInertia,
}

impl LawAngleReference {
    /// The words the reports print after "law angle reference: ".
    pub fn describe(self) -> &'static str {
        match self {
            LawAngleReference::InfiniteBus => "infinite bus",
            LawAngleReference::CentreOfInertia => "centre of inertia",
        }
    }
}

/// The laws' angle reference on `case`: the infinite bus when it has one, else the centre
/// of inertia ([`crate::plant::Plant::set_law_reference`], weights [`coi_weights`]).
pub fn law_angle_reference(case: &Case) -> LawAngleReference {
    if case.infinite_bus.is_some() {
        LawAngleReference::InfiniteBus
    } else {
        LawAngleReference::CentreOfInertia
    }
}
