//! Control components (exciters, governors, stabilizers) attached to the plant's
//! machines: a [`Bank`] whose external signals are the machines' measurements.
//!
//! Per machine the bank sees [`N_EXTERNAL`] external signals ([`EXTERNAL_SIGNALS`], on
//! the machine's own MVA base as the component records define them), evaluated with
//! their derivative rows from the machine outputs' Jacobian and the network currents'.
//! The exciter's output is the machine's `E_fd`, the governor's its `P_m` (machine base,
//! times `S_machine / S_system` into the swing equation), the stabilizer's the exciter's
//! `v_s`; setpoints (`v_ref`, `p_ref`) are constants solved at rest
//! ([`super::Plant::init_components`]).

use dfl_model_api::{ComponentModel, MachineModel, Role};
use nalgebra::DMatrix;

use super::{Layout, MachineParams, PlantError, RateForm};
use crate::case::Case;
use crate::control::{Bank, Instance, SignalSrc};
use crate::models::Law;
use crate::models::{ModelKind, with_model};

/// The machine measurements a component may read as external signals, in the order of
/// each machine's block of external signals.
pub const EXTERNAL_SIGNALS: [&str; 10] = [
    "v_t",
    "v_d",
    "v_q",
    "i_d",
    "i_q",
    "p_e",
    "q_e",
    "omega_dev_pu",
    "xad_ifd",
    "theta_t",
];

/// Number of external signals per machine.
pub const N_EXTERNAL: usize = EXTERNAL_SIGNALS.len();

/// One component on a machine: its model and parameters (in the model's order, see
/// [`ComponentModel::params`]).
#[derive(Clone, Debug)]
pub struct ComponentData {
    /// The generated model.
    pub model: &'static ComponentModel,
    /// Parameter values in the model's order.
    pub params: Vec<f64>,
}

/// The control components of one machine (at most one of each role).
#[derive(Clone, Debug)]
pub struct MachineControls {
    /// Drives the machine's field voltage `E_fd`.
    pub exciter: Option<ComponentData>,
    /// Drives the machine's mechanical power `P_m`.
    pub governor: Option<ComponentData>,
    /// Drives the exciter's stabilizing input `v_s`.
    pub stabilizer: Option<ComponentData>,
    /// The machine's MVA base over the system's, `S_machine / S_system`: the components
    /// work on the machine base, the plant on the system base.
    pub mva_ratio: f64,
}

impl MachineControls {
    /// No components on a machine whose MVA base is `mva_ratio` times the system's.
    pub fn none(mva_ratio: f64) -> Self {
        MachineControls {
            exciter: None,
            governor: None,
            stabilizer: None,
            mva_ratio,
        }
    }

    /// Whether the machine has any component.
    pub fn is_empty(&self) -> bool {
        self.exciter.is_none() && self.governor.is_none() && self.stabilizer.is_none()
    }
}

/// Where one external signal of a machine comes from.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Measure {
    /// Machine output `k` (offset from the machine's first output row) times `scale`.
    Output(usize, f64),
    /// Network current `c` (0: `i_d`, 1: `i_q`) times `scale`.
    Current(usize, f64),
    /// The speed deviation state divided by `omega_0`.
    Speed(f64),
    /// Not available on this machine's model (no component reads it).
    Missing,
}

/// The components of one machine: bank instance indices and the signal sources.
#[derive(Clone, Debug)]
pub(crate) struct Attached {
    pub(crate) exciter: Option<usize>,
    pub(crate) governor: Option<usize>,
    pub(crate) stabilizer: Option<usize>,
    pub(crate) measures: [Measure; N_EXTERNAL],
}

/// Per machine, its components' roles and indices in the bank.
pub(crate) type Roles = Vec<Vec<(Role, usize)>>;

/// The plant's control components.
pub(crate) struct Controls {
    pub(crate) bank: Bank,
    /// Per machine (`None`: no component).
    pub(crate) attached: Vec<Option<Attached>>,
    /// External signal values (`N_EXTERNAL` per machine) of the last evaluation.
    pub(crate) ext: Vec<f64>,
    /// Their derivative rows (`N_EXTERNAL n x N`), with a Jacobian, on a dense plant
    /// (empty on the unreduced plant, whose rows are sparse: `ext_cols`, `ext_vals`).
    pub(crate) ext_rows: DMatrix<f64>,
    /// Sparse derivative rows (the unreduced plant): per machine, the unknowns its
    /// measurements depend on; per external signal, the derivatives by those.
    pub(crate) ext_cols: Vec<Vec<usize>>,
    pub(crate) ext_vals: Vec<Vec<f64>>,
    /// Rest values of the component unknowns (`(index, value)`), set by
    /// [`super::Plant::init_components`].
    pub(crate) rest: Vec<(usize, f64)>,
    /// Whether [`super::Plant::init_components`] ran.
    pub(crate) initialized: bool,
}

/// A component refusal on machine `i` (0-based).
fn refuse(i: usize, model: ModelKind, role: Role, component: &str, reason: String) -> PlantError {
    PlantError::Component {
        machine: i + 1,
        model: model.name(),
        role: role.name(),
        component: component.to_string(),
        reason,
    }
}

/// The instances of machine `i`'s components with placeholder signals, checked against
/// the model's roles and parameter rules, in the order governor, stabilizer, exciter.
fn instances(
    i: usize,
    model: ModelKind,
    c: &MachineControls,
) -> Result<Vec<(Role, Instance)>, PlantError> {
    let mut out = Vec::new();
    if !(c.mva_ratio.is_finite() && c.mva_ratio > 0.0) {
        return Err(PlantError::Shape(format!(
            "machine {}: MVA base ratio {} must be positive",
            i + 1,
            c.mva_ratio
        )));
    }
    for (role, d) in [
        (Role::Governor, &c.governor),
        (Role::Stabilizer, &c.stabilizer),
        (Role::Exciter, &c.exciter),
    ] {
        let Some(d) = d else { continue };
        let m = d.model;
        let err = |reason: String| refuse(i, model, role, m.name, reason);
        if m.role != role {
            return Err(err(format!(
                "is a {} model, attached as the {}",
                m.role.name(),
                role.name()
            )));
        }
        if d.params.len() != m.params.len() {
            return Err(err(format!(
                "takes {} parameters, {} given",
                m.params.len(),
                d.params.len()
            )));
        }
        for (p, v) in m.params.iter().zip(&d.params) {
            if !p.check.allows(*v) {
                return Err(err(format!(
                    "parameter {} = {v} {}",
                    p.name,
                    p.check.requirement()
                )));
            }
        }
        if role == Role::Exciter && !model.has_field() {
            return Err(err(
                "drives E_fd, but the machine model has no field input".into()
            ));
        }
        if role == Role::Stabilizer && c.exciter.is_none() {
            return Err(err(
                "feeds the exciter's v_s, but the machine has no exciter".into(),
            ));
        }
        out.push((role, Instance::new(m, d.params.clone(), Vec::new())));
    }
    Ok(out)
}

/// Machine `i`'s measurements on model `M` (outputs by name, scaled to the machine
/// base with `ratio = S_machine / S_system`).
fn measures<M: MachineModel>(omega_0: f64, ratio: f64) -> [Measure; N_EXTERNAL] {
    let out = |name: &str, scale: f64| {
        M::OUTPUT_NAMES
            .iter()
            .position(|n| *n == name)
            .map_or(Measure::Missing, |k| Measure::Output(k, scale))
    };
    [
        out("v_t", 1.0),
        out("v_d", 1.0),
        out("v_q", 1.0),
        Measure::Current(0, 1.0 / ratio),
        Measure::Current(1, 1.0 / ratio),
        out("p_e", 1.0 / ratio),
        out("q_e", 1.0 / ratio),
        Measure::Speed(1.0 / omega_0),
        out("xad_ifd", 1.0),
        // The terminal voltage angle in the network frame (rad), a machine output (its
        // derivative rows those of the output, as for v_t).
        out("theta_t", 1.0),
    ]
}

impl Controls {
    /// The components of every machine (`controls` one entry per machine), checked, with
    /// their unknown counts `(differential, algebraic)`; the signals are wired by
    /// [`Controls::wire`] once the layout places them.
    pub(crate) fn new(
        models: &[ModelKind],
        controls: &[MachineControls],
    ) -> Result<(Controls, Roles), PlantError> {
        let mut bank = Bank::default();
        let mut roles = Vec::with_capacity(models.len());
        for (i, (&model, c)) in models.iter().zip(controls).enumerate() {
            let mut mine = Vec::new();
            for (role, inst) in instances(i, model, c)? {
                mine.push((role, bank.instances.len()));
                bank.instances.push(inst);
            }
            roles.push(mine);
        }
        let n = models.len();
        Ok((
            Controls {
                bank,
                attached: vec![None; n],
                ext: vec![f64::NAN; N_EXTERNAL * n],
                ext_rows: DMatrix::zeros(0, 0),
                ext_cols: Vec::new(),
                ext_vals: Vec::new(),
                rest: Vec::new(),
                initialized: false,
            },
            roles,
        ))
    }

    /// Wire every instance's signals (the bank placed in `lay`) and fill the layout's
    /// per-machine component slots; `dense` allocates the dense derivative rows of the
    /// external signals ([`Controls::ext_rows`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn wire(
        &mut self,
        lay: &mut Layout,
        roles: &Roles,
        machines: &[MachineParams],
        controls: &[MachineControls],
        e_f_fixed: &[f64],
        omega_0: f64,
        dense: bool,
    ) -> Result<(), PlantError> {
        let n = lay.n_machines;
        if dense {
            self.ext_rows = DMatrix::zeros(N_EXTERNAL * n, lay.n);
        }
        for i in 0..n {
            if roles[i].is_empty() {
                continue;
            }
            let model = lay.machines[i].model;
            let ratio = controls[i].mva_ratio;
            let of = |r: Role| roles[i].iter().find(|(rr, _)| *rr == r).map(|(_, k)| *k);
            let att = Attached {
                exciter: of(Role::Exciter),
                governor: of(Role::Governor),
                stabilizer: of(Role::Stabilizer),
                measures: with_model!(model, M => measures::<M>(omega_0, ratio)),
            };
            let out = |k: Option<usize>| k.map(|k| self.bank.instances[k].output_index());
            let (e_fd, p_m, v_s) = (out(att.exciter), out(att.governor), out(att.stabilizer));
            for &(role, k) in &roles[i] {
                let inst = &self.bank.instances[k];
                let m = inst.model;
                let mut signals = Vec::with_capacity(m.signals.len());
                for (si, &name) in m.signals.iter().enumerate() {
                    let src = if Some(si) == m.setpoint {
                        SignalSrc::Const(0.0)
                    } else if let Some(e) = EXTERNAL_SIGNALS.iter().position(|s| *s == name) {
                        if matches!(att.measures[e], Measure::Missing) {
                            return Err(refuse(
                                i,
                                model,
                                role,
                                m.name,
                                format!("reads {name}, which the machine model does not provide"),
                            ));
                        }
                        SignalSrc::External(N_EXTERNAL * i + e)
                    } else {
                        match name {
                            "p_m" => p_m.map_or(
                                SignalSrc::Const(machines[i].p_m / ratio),
                                SignalSrc::Unknown,
                            ),
                            "e_fd" => {
                                e_fd.map_or(SignalSrc::Const(e_f_fixed[i]), SignalSrc::Unknown)
                            }
                            "v_s" => v_s.map_or(SignalSrc::Const(0.0), SignalSrc::Unknown),
                            _ => {
                                return Err(refuse(
                                    i,
                                    model,
                                    role,
                                    m.name,
                                    format!(
                                        "reads signal {name}, which a machine does not provide"
                                    ),
                                ));
                            }
                        }
                    };
                    signals.push(src);
                }
                self.bank.instances[k].signals = signals;
            }
            let slots = &mut lay.machines[i];
            slots.e_fd = e_fd;
            slots.p_m = p_m;
            slots.mva_ratio = ratio;
            slots.controlled = true;
            self.attached[i] = Some(att);
        }
        lay.component_vars.clear();
        for (i, mine) in roles.iter().enumerate() {
            for &(_, k) in mine {
                let inst = &self.bank.instances[k];
                let nx = inst.model.n_x();
                for (p, &v) in inst.vars.iter().enumerate() {
                    let name = if p < nx {
                        inst.model.states[p]
                    } else {
                        inst.model.algebraics[p - nx]
                    };
                    lay.component_vars.push((v, name, i, inst.model.name));
                }
            }
        }
        Ok(())
    }

    /// The external signals of every controlled machine (and with `jac` their derivative
    /// rows) from this evaluation's outputs `y_out` (all machines' outputs, each from its
    /// first output row), output rows `d_y_out` and current rows `d_net`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn external(
        &mut self,
        lay: &Layout,
        signals: &[super::MachineSignals],
        y_out: &[f64],
        d_y_out: &DMatrix<f64>,
        d_net: &DMatrix<f64>,
        y: &[f64],
        jac: bool,
    ) {
        let big_n = lay.n;
        for (i, att) in self.attached.iter().enumerate() {
            let Some(att) = att else { continue };
            let y0 = lay.machines[i].y0;
            for (e, ms) in att.measures.iter().enumerate() {
                let row = N_EXTERNAL * i + e;
                let v = match *ms {
                    Measure::Output(k, s) => s * y_out[y0 + k],
                    Measure::Current(c, s) => s * [signals[i].i_d, signals[i].i_q][c],
                    Measure::Speed(s) => s * y[lay.omega(i)],
                    Measure::Missing => f64::NAN,
                };
                self.ext[row] = v;
                if !jac {
                    continue;
                }
                match *ms {
                    Measure::Output(k, s) => {
                        for c in 0..big_n {
                            self.ext_rows[(row, c)] = s * d_y_out[(y0 + k, c)];
                        }
                    }
                    Measure::Current(cc, s) => {
                        for c in 0..big_n {
                            self.ext_rows[(row, c)] = s * d_net[(2 * i + cc, c)];
                        }
                    }
                    Measure::Speed(s) => {
                        self.ext_rows[(row, lay.omega(i))] = s;
                    }
                    Measure::Missing => {}
                }
            }
        }
    }
}

/// The layout of a plant on `models` under `law` (`law_on` as
/// [`Layout::with_components`] takes it) with the control components `components` (one
/// entry per machine, or none) placed and wired: their differential unknowns after the
/// machine states, their algebraic ones at the end; `e_f_fixed` is each machine's field
/// voltage without an exciter, `dense` as [`Controls::wire`]. No components (every
/// entry empty): the plain layout and `None`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn layout_with_controls(
    models: &[ModelKind],
    law: Law,
    law_on: &[bool],
    machines: &[MachineParams],
    rate_form: RateForm,
    components: &[MachineControls],
    e_f_fixed: &[f64],
    omega_0: f64,
    dense: bool,
) -> Result<(Layout, Option<Box<Controls>>), PlantError> {
    if !components.is_empty() && components.len() != machines.len() {
        return Err(PlantError::Shape(format!(
            "{} component sets for {} machines",
            components.len(),
            machines.len()
        )));
    }
    if !components.iter().any(|c| !c.is_empty()) {
        let layout = Layout::with_components(models, law, law_on, machines, rate_form, 0, 0)?;
        return Ok((layout, None));
    }
    let (mut comp, roles) = Controls::new(models, components)?;
    let (cd, ca) = (comp.bank.n_diff(), comp.bank.n_alg());
    let mut layout = Layout::with_components(models, law, law_on, machines, rate_form, cd, ca)?;
    let (mut next_diff, mut next_alg) = (layout.n_machine_states, layout.components_alg);
    comp.bank.place(&mut next_diff, &mut next_alg);
    debug_assert_eq!((next_diff, next_alg), (layout.n_diff, layout.n));
    comp.wire(
        &mut layout,
        &roles,
        machines,
        components,
        e_f_fixed,
        omega_0,
        dense,
    )?;
    Ok((layout, Some(Box::new(comp))))
}

impl Controls {
    /// The exciters' and governors' outputs at the machines' operating values in `y`
    /// (`E_f` = `e_f_fixed`, `P_m` on the machine base), before the evaluation whose
    /// signals [`Controls::rest_at`] reads.
    pub(crate) fn seed_outputs(
        lay: &Layout,
        machines: &[MachineParams],
        e_f_fixed: &[f64],
        y: &mut [f64],
    ) {
        for (i, m) in lay.machines.iter().enumerate() {
            if let Some(k) = m.e_fd {
                y[k] = e_f_fixed[i];
            }
            if let Some(k) = m.p_m {
                y[k] = machines[i].p_m / m.mva_ratio;
            }
        }
    }

    /// Write the rest values of [`Controls::rest_at`] into `y`; whether it ran.
    pub(crate) fn write_rest(&self, y: &mut [f64]) -> bool {
        for &(k, v) in &self.rest {
            y[k] = v;
        }
        self.initialized
    }

    /// Put every component at rest (see [`super::Plant::init_components`]) from the
    /// external signals [`Controls::ext`] of an evaluation at `y`: governors, then
    /// stabilizers, then exciters, each output at its machine's operating value (`P_m`
    /// on the machine base, `E_f` = `e_f_fixed`); writes their unknowns into `y`, keeps
    /// them in [`Controls::rest`], sets the setpoints and, when every component rests,
    /// [`Controls::initialized`].
    pub(crate) fn rest_at(
        &mut self,
        lay: &Layout,
        machines: &[MachineParams],
        e_f_fixed: &[f64],
        y: &mut [f64],
    ) -> Result<(), PlantError> {
        self.initialized = false;
        self.rest.clear();
        for (i, att) in self.attached.iter().enumerate() {
            let Some(att) = att else { continue };
            let m = &lay.machines[i];
            let p_m = machines[i].p_m / m.mva_ratio;
            for (k, out0) in [
                (att.governor, p_m),
                (att.stabilizer, 0.0),
                (att.exciter, e_f_fixed[i]),
            ] {
                let Some(k) = k else { continue };
                let inst = &self.bank.instances[k];
                let s: Vec<f64> = inst
                    .signals
                    .iter()
                    .map(|src| match *src {
                        SignalSrc::Const(c) => c,
                        SignalSrc::Unknown(u) => y[u],
                        SignalSrc::External(e) => self.ext[e],
                    })
                    .collect();
                let rest =
                    crate::control::init::rest(inst.model, &inst.p, &s, out0).map_err(|e| {
                        PlantError::Component {
                            machine: i + 1,
                            model: m.model.name(),
                            role: inst.model.role.name(),
                            component: inst.model.name.to_string(),
                            reason: format!("cannot rest at the operating point: {e}"),
                        }
                    })?;
                for (&v, &val) in inst.vars.iter().zip(&rest.vars) {
                    y[v] = val;
                    self.rest.push((v, val));
                }
                if let (Some(sp), Some(val)) = (inst.model.setpoint, rest.setpoint) {
                    self.bank.instances[k].signals[sp] = SignalSrc::Const(val);
                }
            }
        }
        self.initialized = true;
        Ok(())
    }
}

impl MachineControls {
    /// Every machine's control components of `case` with their parameters in the models' order (a
    /// parameter not written takes its default) and the machine's MVA base over the
    /// system's. For a validated case ([`Case::validate`](crate::case::Case::validate)); an entry whose model is not
    /// in the library is left out, a parameter neither written nor defaulted is NaN.
    pub fn of_case(case: &Case) -> Vec<MachineControls> {
        let data = |e: &Option<crate::case::ComponentEntry>| {
            let e = e.as_ref()?;
            let model = crate::control::model(&e.model)?;
            let params = model
                .params
                .iter()
                .map(|p| e.get(p.name).or(p.default).unwrap_or(f64::NAN))
                .collect();
            Some(ComponentData { model, params })
        };
        case.machines
            .iter()
            .map(|m| {
                let mut c =
                    MachineControls::none(m.mva_base.unwrap_or(case.base_mva) / case.base_mva);
                c.exciter = data(&m.exciter);
                c.governor = data(&m.governor);
                c.stabilizer = data(&m.stabilizer);
                c
            })
            .collect()
    }
}
