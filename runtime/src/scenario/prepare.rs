//! The case prepared for one run ([`Prepared`]): transient case, pre- and post-fault
//! equilibria, stage networks; and the plant built on it with its initial unknowns.

use super::spec::{SimSpec, law_machines, network_form, run_controls, schedule, with_plant};
use crate::case::Case;
use crate::error::{Error, Result};
use crate::init::{self, Equilibrium};
use crate::models::{Law, machine_data};
use crate::network::{Network, Stage};
use crate::network_dae::{NetworkForm, UnreducedNetwork, UnreducedPlant};
use crate::plant::{ControllerParams, Layout, MachineControls, MachineParams, Plant};
use dfl_numerics::radau5::DaeSystem;
use nalgebra::DMatrix;

/// The case prepared for one operating point, plant and fault: equilibria and the
/// reduced networks of every stage (computed once).
pub struct Prepared {
    pub case: Case,
    pub pre: Equilibrium,
    pub post: Equilibrium,
    /// (start time when prepared, reduced G, reduced B) per stage, in the order of
    /// [`crate::network::fault_schedule`]; a simulation takes the times from its spec.
    /// In the unreduced form the matrices are empty (0 x 0): see `unreduced`.
    pub stages: Vec<crate::plant::ReducedStage>,
    pub theta_inf: f64,
    /// The stage networks in the unreduced form (the spec's [`SimSpec::network`]
    /// resolved to [`NetworkForm::Unreduced`]), `None` in the reduced form.
    pub unreduced: Option<UnreducedNetwork>,
    /// The control components the plant runs, one entry per machine ([`run_controls`]);
    /// empty when no machine runs one ([`build_plant`] then builds the plant without).
    pub controls: Vec<MachineControls>,
}

/// What every disturbance of one operating point, law, plant and network form shares:
/// the transient case and its pre-fault equilibrium ([`prepare_pre_fault`]). A screen
/// or a CCT search over many faults computes it once and prepares each fault on it
/// ([`prepare_on`]).
pub struct PreFault {
    case: Case,
    pre: Equilibrium,
    controls: Vec<MachineControls>,
    form: NetworkForm,
    lf_opts: crate::loadflow::Options,
    /// What it was prepared for ([`PreFault::key_of`]).
    key: PreFaultKey,
}

/// What a [`PreFault`] depends on besides the case: operating point, law, plant
/// override, network form, and whether the spec gives the laws' gains itself (then the
/// law covers every machine, [`super::spec::law_machines`]).
pub type PreFaultKey = (
    String,
    Law,
    Option<crate::case::ModelKind>,
    NetworkForm,
    bool,
);

impl PreFault {
    /// The key of `spec`'s pre-fault part: specs with equal keys share one.
    pub fn key_of(spec: &SimSpec) -> PreFaultKey {
        (
            spec.op.clone(),
            spec.law,
            spec.plant,
            spec.network,
            spec.gains.is_some(),
        )
    }

    fn fits(&self, spec: &SimSpec) -> bool {
        self.key == Self::key_of(spec)
    }
}

/// Load flows, initial state and stage networks for `spec`.
///
/// `spec` is taken as checked at the front door ([`crate::study::validate`]): the fault
/// times, tolerances, laws and network form.
pub fn prepare(case: &Case, spec: &SimSpec) -> Result<Prepared> {
    prepare_on(&prepare_pre_fault(case, spec)?, spec)
}

/// The part of [`prepare`] that does not depend on the disturbance: the transient case
/// (power loads as admittances, machine data on the system base, the slack's `P_m`)
/// and the pre-fault equilibrium of `spec`'s operating point, law, plant and network form.
pub fn prepare_pre_fault(case: &Case, spec: &SimSpec) -> Result<PreFault> {
    let case = with_plant(case, spec.plant);
    let law_on = law_machines(&case, spec.law, spec.gains.is_some());
    let controls = run_controls(&case, &law_on)?;
    let form = network_form(&case, spec);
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
    let (case, converted) = crate::loadflow::transient_case_and_flow(&case, &spec.op, &lf_opts)
        .map_err(|e| Error::Init {
            context: format!("transient case of operating point {}", spec.op),
            source: e.into(),
        })?;
    let op = case.operating_point(&spec.op)?.clone();
    let pre = init::equilibrium_of_transient_case(
        &case,
        &op,
        &Stage::Intact,
        &lf_opts,
        !unreduced,
        converted.as_ref(),
    )
    .map_err(|source| Error::Init {
        context: format!("pre-fault equilibrium of operating point {}", spec.op),
        source,
    })?;
    Ok(PreFault {
        case,
        pre,
        controls,
        form,
        lf_opts,
        key: PreFault::key_of(spec),
    })
}

/// [`prepare`] on a [`PreFault`] of the same operating point, law, plant and network
/// form (refused otherwise): the disturbance's stages, the post-fault equilibrium and
/// the stage networks.
pub fn prepare_on(shared: &PreFault, spec: &SimSpec) -> Result<Prepared> {
    if !shared.fits(spec) {
        return Err(Error::bad_input(format!(
            "a pre-fault preparation of operating point {}, law {} used for operating point {}, law {}",
            shared.key.0,
            shared.key.1.name(),
            spec.op,
            spec.law.name()
        )));
    }
    let (case, form, lf_opts) = (&shared.case, shared.form, &shared.lf_opts);
    let unreduced = form == NetworkForm::Unreduced;
    let op = case.operating_point(&spec.op)?.clone();
    let sched = schedule(case, spec)?;
    if let Some(isl) =
        crate::network::first_islanding(case, &sched).map_err(|source| Error::Network {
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
    let post = init::equilibrium_of_transient_case(
        case,
        &op,
        &post_stage,
        lf_opts,
        !unreduced,
        Some(&shared.pre.load_flow),
    )
    .map_err(|source| Error::Init {
        context: if spec.law == Law::None {
            format!("post-fault equilibrium, operating point {}", spec.op)
        } else {
            format!(
                "post-fault equilibrium (the laws' target), operating point {}",
                spec.op
            )
        },
        source,
    })?;
    let mut stages = Vec::new();
    let mut nets = Vec::new();
    for s in sched {
        let context = || {
            format!(
                "network of stage {:?} starting at t = {} s",
                s.stage, s.t_start_s
            )
        };
        let net = Network::new(case, &s.stage).map_err(|source| Error::Network {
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
    let pre = shared.pre.clone();
    let unreduced = (form == NetworkForm::Unreduced)
        .then(|| UnreducedNetwork::new(&nets, pre.infinite_voltage));
    let theta_inf = pre.infinite_voltage.arg();
    Ok(Prepared {
        case: case.clone(),
        pre,
        post,
        stages,
        theta_inf,
        unreduced,
        controls: shared.controls.clone(),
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

/// Build the plant for a case prepared in the unreduced network form, under the spec's
/// law, in its first stage, with the control components of [`Prepared::controls`] put
/// at rest at the pre-fault operating point ([`UnreducedPlant::init_components`]); the
/// laws' angle reference and anchoring as in the reduced form ([`build_plant`]).
pub fn build_unreduced_plant(prep: &Prepared, spec: &SimSpec) -> Result<UnreducedPlant> {
    let net = prep.unreduced.clone().ok_or_else(|| {
        Error::BadInput("the case was prepared for the reduced network form".into())
    })?;
    let case = &prep.case;
    let (machines, control) = machine_inputs(prep, spec)?;
    let coi = (spec.law != Law::None
        && law_angle_reference(case) == LawAngleReference::CentreOfInertia)
        .then(|| coi_weights(case));
    let anchor = coi.is_some();
    let mut plant = UnreducedPlant::with_law(
        case.machines.iter().map(|m| m.model).collect(),
        spec.law,
        case.omega_0(),
        machines,
        control,
        net,
        prep.controls.clone(),
        coi,
    )
    .map_err(|e| named_machine(case, e))?;
    if plant.has_components() {
        let mut y0 = unreduced_unknowns(prep, &plant);
        plant
            .init_components(&mut y0)
            .map_err(|e| named_machine(case, e))?;
    }
    if anchor {
        let y0 = initial_unreduced_vector(prep, &plant);
        plant.anchor_laws(&y0).map_err(Error::from)?;
    }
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
    let law_on = law_machines(case, spec.law, spec.gains.is_some());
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
            // No law, or a machine the law does not cover: the gains are never used.
            _ if !law_on[k] => [0.0; 3],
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
            law: law_on[k],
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
            "the case was prepared for the unreduced network form: use build_unreduced_plant"
                .into(),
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
    let name = |machine: usize| {
        case.machines
            .get(machine.wrapping_sub(1))
            .map_or_else(|| machine.to_string(), |m| m.name.clone())
    };
    match e {
        crate::plant::PlantError::Component {
            machine,
            model,
            role,
            component,
            reason,
        } => Error::BadInput(format!(
            "machine {} ({model} model): {role} {component} {reason}",
            name(machine)
        )),
        crate::plant::PlantError::LawNeedsField {
            law,
            machine,
            model,
            reason,
        } => Error::BadInput(format!(
            "law {law} cannot control machine {} ({model} model): {reason}",
            name(machine)
        )),
        e => e.into(),
    }
}

/// Initial unknown vector of the unreduced plant: the machine part as for the reduced
/// plant, bus voltages zero (the consistent restart at the first stage solves them);
/// with control components or a law, the machines' terminal voltages, the components'
/// rest values and the law's unknowns at rest ([`UnreducedPlant::init_law_unknowns`]).
pub fn initial_unreduced_vector(prep: &Prepared, plant: &UnreducedPlant) -> Vec<f64> {
    if plant.law == Law::None && !plant.has_components() {
        return initial_unknowns(prep, &plant.layout, DaeSystem::n(plant));
    }
    let mut y = unreduced_unknowns(prep, plant);
    plant.component_rest(&mut y);
    plant.init_law_unknowns(&mut y);
    y
}

/// The machine part of the unreduced plant's unknowns and each machine's terminal
/// voltage at the pre-fault operating point (the components' rest reads them).
fn unreduced_unknowns(prep: &Prepared, plant: &UnreducedPlant) -> Vec<f64> {
    let mut y = initial_unknowns(prep, &plant.layout, DaeSystem::n(plant));
    for (i, mi) in prep.pre.machines.iter().enumerate() {
        let k = plant.terminal_voltage(i);
        y[k] = mi.v_t.re;
        y[k + 1] = mi.v_t.im;
    }
    y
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
