//! The multimachine plant as a semi-explicit DAE `M y' = F(y)`, assembled from the
//! generated model descriptors (`impl MachineModel`, `impl ControlLaw`, see
//! [`crate::models`]) and the per-pair network kernels.
//!
//! Unknowns, machine-major within each block:
//! - differential: the machine states, each machine on its own model (names and order
//!   from its descriptor: `classical` δ, Δω; `flux_decay` δ, Δω, E'_q; `two_axis` δ, Δω,
//!   E'_q, E'_d);
//! - algebraic, per machine, only where the configuration needs them:
//!   `E_f` (a control law is active: the law with its limits is solved in the implicit
//!   step, across machines), `j_d = dI_d/dt`, `j_q = dI_q/dt` only with
//!   [`RateForm::Implicit`] (the law measures current derivatives: alternative and
//!   proposed laws; by default they are computed explicitly in each evaluation, see
//!   [`RateForm::Eliminated`]), and a network source that depends on the currents (the
//!   two-axis `ψ = E'_d + (x'_q - x'_d) I_q`, the d-axis source behind `x'_d`), one per
//!   machine whose model has one;
//! - control components ([`Plant::with_components`]): their differential states after
//!   the machine states (in `n_diff`), their algebraic states and variables at the end
//!   of `y`; an exciter's output is its machine's `E_f`, a governor's its `P_m`.
//!
//! One evaluation is: sources, network currents (and their Jacobian), per-machine
//! blocks (dynamics and outputs), current rates, laws with limiters, control components
//! (their external signals from the machine outputs, then the bank); each a function
//! below. The reduced network `Y = G + jB` (machines, then the infinite bus) is swapped
//! per stage by the scenario; everything here is allocation-free after construction.

use dfl_generated::network;
use dfl_model_api::{
    Buf, LawGains, MAX_AFFINE_TERMS, MachineModel, MeasurementSource, Measurements, Source,
};
use nalgebra::DMatrix;

use crate::control::External;
use crate::models::{ControlLaw, with_law, with_model};
pub use crate::models::{Law, ModelKind};

pub(crate) mod controls;
mod field_limiters;
mod study_plant;

use controls::Controls;
pub use controls::{ComponentData, EXTERNAL_SIGNALS, MachineControls, N_EXTERNAL};
pub(crate) use field_limiters::FieldLimiters;
pub use study_plant::{ReducedStage, StudyPlant};

/// Parameters of one machine, named as the kernels' parameters (per unit, s, rad/s).
pub type MachineParams = dfl_model_api::MachineData;

/// Controller data of one machine.
#[derive(Clone, Debug)]
pub struct ControllerParams {
    /// `[k_delta, k_omega, k_p]` of `v = -K [Δδ, Δω, Δy]`.
    pub k: [f64; 3],
    /// Target rotor angle δ_0 (rad), the equilibrium of the network that follows.
    pub delta_0: f64,
    pub e_f_min: f64,
    pub e_f_max: f64,
    /// Field voltage when no law is active (pre-fault value).
    pub e_f_fixed: f64,
    /// `y_0 - P_m`: how far the inner loop's reference `y_0` sits from `P_m`. The laws
    /// as derived (`0`, the default) drive their output `y` (`E'_q I_q`, or `E_q I_q` for
    /// the proposed law) by `dy/dt = -(y - P_m)/T'_do + v/T'_do`; with an offset,
    /// `dy/dt = -(y - y_0)/T'_do + v/T'_do`, which adds `y_0 - P_m` to the law's numerator
    /// (its coefficient there is exactly 1, as that of `v`). [`Plant::anchor_laws`] sets
    /// it from an operating point.
    pub y_offset: f64,
    /// Whether the plant's law drives this machine's field. A machine the law does not
    /// cover keeps its own exciter (and stabilizer), or `e_f_fixed` without one: its
    /// `E_f` unknown follows that source and its limiter never switches. Ignored without
    /// a law.
    pub law: bool,
}

/// Below this own-input loop factor ([`Plant::law_loop_factors`]) a failed run names
/// the machine's law as at or beyond the edge of its domain.
pub const LAW_LOOP_EDGE: f64 = 0.05;

/// A machine's own-input loop factor within this of zero at a network change is the
/// network's, not the state's: its `P_e` does not depend on its field in that network
/// (a bolted fault on its own terminal bus; the factor is zero to rounding there), and
/// its law cannot be solved for `E_f`. The plant holds that machine's field instead
/// ([`Plant::hold_outside_domain`]). Factors of states near the edge are larger by
/// orders of magnitude (0.16 and more at the fault instants of the full IEEE 14).
pub const LAW_HOLD_FACTOR: f64 = 1e-9;

/// Guard of the laws' `1 / I_q` (per unit current). Outside `|I_q| < eps` the laws use
/// the exact `1 / I_q`; inside, the odd cubic `2 I_q / eps^2 - I_q^3 / eps^4`, which meets
/// `1 / I_q` with value and slope at `|I_q| = eps` (C1, so Newton sees a smooth equation),
/// passes through zero at `I_q = 0` and is bounded by `1.09 / eps`: no division by zero,
/// no NaN. The band is wide enough that the law's swing from one field-voltage limit to the
/// other while a fault drives `I_q` through zero lasts tens of milliseconds, so it is
/// resolved the same way at any tolerance (with a 1e-3 band it lasted about 2 ms and was
/// resolved or skipped depending on the step sequence). Normal operation (`|I_q| >= 0.05`)
/// is untouched. Evaluations inside the band count as guard hits.
pub const I_Q_GUARD: f64 = 0.05;

/// Largest excess of a just-freed limiter's law value beyond its limit, relative to
/// `1 + |u|`, that [`Plant::clamp_free_limiters`] leaves free when the value moves
/// inward and is back inside within [`KNIFE_EDGE_S`] at its present rate (the error of
/// the event location and the consistent restart, seen up to a few 1e-6 here).
pub const KNIFE_EDGE: f64 = 1e-6;

/// Longest time (s) a knife-edge release may stay outside its limit
/// ([`KNIFE_EDGE`]): far below any step of the runs, so the field voltage's excursion
/// (at most `KNIFE_EDGE (1 + |u|)` for at most this long) is invisible to the states.
pub const KNIFE_EDGE_S: f64 = 1e-6;

/// How the current rates `j_d = dI_d/dt`, `j_q = dI_q/dt` that a law measures enter the DAE.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RateForm {
    /// Computed explicitly in each evaluation from the states and `E_f` (the machines'
    /// dynamics and the pair rate kernels), with their exact derivative rows chained into
    /// the law's Jacobian row: no algebraic unknowns for them. Used unless some machine's
    /// network source depends on the currents (two-axis `ψ`, whose rate reads `j_q`):
    /// such a plant falls back to [`RateForm::Implicit`].
    #[default]
    Eliminated,
    /// `j_d`, `j_q` per machine as algebraic unknowns with residual `j - j(y)` (the
    /// original formulation; kept as the reference of the eliminated one).
    Implicit,
}

/// A law drives the field voltage, so a machine under it runs with a governor only: an
/// exciter or stabilizer beside it is a [`PlantError::Shape`] naming the machine (both
/// network forms' plants check it as they are built).
pub(crate) fn check_law_beside_components(
    law: Law,
    components: &[MachineControls],
    control: &[ControllerParams],
) -> Result<(), PlantError> {
    if law != Law::None
        && let Some(i) = components
            .iter()
            .zip(control)
            .position(|(c, k)| k.law && (c.exciter.is_some() || c.stabilizer.is_some()))
    {
        return Err(PlantError::Shape(format!(
            "law {} with an exciter or stabilizer on machine {}: the law drives the field voltage, so it runs with governors only; use law none for the machine's own exciter and stabilizer",
            law.name(),
            i + 1
        )));
    }
    Ok(())
}

/// How far to move a free limiter's event threshold outward when its `E_f` (or the
/// law) sits `excess >= 0` beyond `limit`: twice the excess plus a few rounding units,
/// so the event function starts strictly inside (an exact zero would disarm it).
pub(crate) fn arming_shift(excess: f64, limit: f64) -> f64 {
    2.0 * excess.max(0.0) + 4.0 * f64::EPSILON * (1.0 + limit.abs())
}

/// A plant that cannot be built as configured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The law needs a field input or a state the machine's model lacks.
    #[error("law {law} cannot control machine {machine} ({model} model): {reason}")]
    LawNeedsField {
        law: &'static str,
        machine: usize,
        model: &'static str,
        reason: String,
    },
    /// Inconsistent input lengths.
    #[error("{0}")]
    Shape(String),
    /// A control component cannot be attached to its machine as given (or cannot rest
    /// at the operating point).
    #[error("machine {machine} ({model} model): {role} {component} {reason}")]
    Component {
        machine: usize,
        model: &'static str,
        role: &'static str,
        component: String,
        reason: String,
    },
}

/// A network source component of one machine: a constant, an unknown of `y`, or an
/// affine combination `c + sum_k w_k y[k]` of the machine's states (a
/// [`Source::StateAffine`] output, e.g. GENROU's `psi''_d`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Slot {
    Const(f64),
    Unknown(usize),
    Affine { c: f64, terms: Terms },
}

/// The `(unknown, weight)` terms of a source slot: at most [`MAX_AFFINE_TERMS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Terms {
    n: usize,
    t: [(usize, f64); MAX_AFFINE_TERMS],
}

impl Terms {
    const NONE: Terms = Terms {
        n: 0,
        t: [(0, 0.0); MAX_AFFINE_TERMS],
    };
    fn one(k: usize) -> Terms {
        let mut t = Terms::NONE;
        t.t[0] = (k, 1.0);
        t.n = 1;
        t
    }
    pub(crate) fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.t[..self.n].iter().copied()
    }
}

impl Slot {
    /// The slot's value at `y`.
    #[inline]
    pub(crate) fn value(&self, y: &[f64]) -> f64 {
        match *self {
            Slot::Const(v) => v,
            Slot::Unknown(k) => y[k],
            Slot::Affine { c, terms } => terms.iter().fold(c, |a, (k, w)| a + w * y[k]),
        }
    }
    /// Its derivative: `(unknown, d slot / d unknown)` pairs (none for a constant).
    #[inline]
    pub(crate) fn terms(&self) -> Terms {
        match *self {
            Slot::Const(_) => Terms::NONE,
            Slot::Unknown(k) => Terms::one(k),
            Slot::Affine { terms, .. } => terms,
        }
    }
}

/// Where machine `i`'s unknowns are.
#[derive(Clone, Debug)]
pub struct MachineSlots {
    /// Machine model.
    pub model: ModelKind,
    /// Index of the first state in `y`.
    pub x0: usize,
    /// Number of states.
    pub nx: usize,
    /// Index of the rotor angle in `y`.
    pub delta: usize,
    /// Index of the speed deviation in `y`.
    pub omega: usize,
    /// Index of the algebraic network source in `y`, if the model has one.
    pub psi: Option<usize>,
    /// First row of the machine's outputs in the output-derivative block.
    pub(crate) y0: usize,
    /// The network source `[e_q, e_d]`.
    pub(crate) source: [Slot; 2],
    /// Output index of the algebraic source (with `psi`).
    pub(crate) source_output: Option<usize>,
    /// Output indices of `e_q` and `v_t` (absent from the classical model).
    e_q: Option<usize>,
    v_t: Option<usize>,
    /// Indices in `y` of the law's state inputs (empty without a law).
    pub(crate) law_x: Vec<usize>,
    /// Index in `y` of the exciter's output (the machine's `E_fd`), with an exciter.
    pub(crate) e_fd: Option<usize>,
    /// Index in `y` of the governor's output (`P_m` on the machine base), with a governor.
    pub(crate) p_m: Option<usize>,
    /// `S_machine / S_system` (1 without components).
    pub(crate) mva_ratio: f64,
    /// Whether some component reads this machine's signals or drives its inputs.
    pub(crate) controlled: bool,
}

/// Layout of the unknown vector.
#[derive(Clone, Debug)]
pub struct Layout {
    pub n_machines: usize,
    /// Number of differential unknowns: the machine states, then the components'
    /// differential states.
    pub n_diff: usize,
    /// Number of machine states (the first differential unknowns).
    pub n_machine_states: usize,
    pub ef: Option<usize>,
    /// First current-rate unknown (`j_d`, `j_q` per machine), with [`RateForm::Implicit`].
    pub rates: Option<usize>,
    /// Whether the law measures the current rates (computed in every evaluation).
    pub measures_rates: bool,
    /// First algebraic source unknown (see [`MachineSlots::psi`]).
    pub psi: Option<usize>,
    pub n: usize,
    /// Per machine.
    pub machines: Vec<MachineSlots>,
    /// Rows of the output-derivative block (sum of the machines' outputs).
    pub(crate) n_outputs: usize,
    /// Rotor-angle and speed indices per machine, contiguous for the network loops.
    deltas: Vec<usize>,
    omegas: Vec<usize>,
    /// Component unknowns: `(index in y, variable name, machine)`.
    component_vars: Vec<(usize, &'static str, usize, &'static str)>,
    /// First component algebraic unknown (after every other algebraic unknown).
    pub(crate) components_alg: usize,
}

impl Layout {
    /// The layout of a plant on `models` under `law` (also the machine part of the
    /// unreduced network form, [`crate::network_dae`]), with room for `comp_diff`
    /// differential component unknowns (after the machine states) and `comp_alg`
    /// algebraic ones (at the end of `y`); `law_on` says which machines the law drives
    /// (empty: all).
    pub(crate) fn with_components(
        models: &[ModelKind],
        law: Law,
        law_on: &[bool],
        data: &[MachineParams],
        rate_form: RateForm,
        comp_diff: usize,
        comp_alg: usize,
    ) -> Result<Self, PlantError> {
        let n_machines = models.len();
        let mut machines = Vec::with_capacity(n_machines);
        let (mut x0, mut y0) = (0, 0);
        for (i, &model) in models.iter().enumerate() {
            let m = with_model!(model, M => slots::<M>(model, x0, y0, &data[i]));
            x0 += m.nx;
            y0 += with_model!(model, M => M::N_OUTPUTS);
            machines.push(m);
        }
        let n_machine_states = x0;
        let n_diff = x0 + comp_diff;
        let mut next = n_diff;
        let mut take = |width: usize, on: bool| {
            on.then(|| {
                let at = next;
                next += width * n_machines;
                at
            })
        };
        let ef = take(1, law != Law::None);
        let measures_rates = law.needs_rates();
        // An output source's rate reads the current rates: keep them implicit there.
        let implicit =
            rate_form == RateForm::Implicit || machines.iter().any(|m| m.source_output.is_some());
        let rates = take(2, measures_rates && implicit);
        let psi = machines
            .iter()
            .any(|m| m.source_output.is_some())
            .then_some(next);
        for m in &mut machines {
            if m.source_output.is_some() {
                m.psi = Some(next);
                next += 1;
            }
        }
        let components_alg = next;
        let mut lay = Layout {
            n_machines,
            n_diff,
            n_machine_states,
            ef,
            rates,
            measures_rates,
            psi,
            n: next + comp_alg,
            component_vars: Vec::new(),
            components_alg,
            deltas: machines.iter().map(|m| m.delta).collect(),
            omegas: machines.iter().map(|m| m.omega).collect(),
            machines,
            n_outputs: y0,
        };
        for i in 0..n_machines {
            let (psi, m) = (lay.machines[i].psi, &mut lay.machines[i]);
            for s in &mut m.source {
                if *s == Slot::Unknown(usize::MAX) {
                    *s = Slot::Unknown(psi.expect("an output source has a psi unknown"));
                }
            }
            if law != Law::None && law_on.get(i).copied().unwrap_or(true) {
                m.law_x = with_law!(law, m.model, L => law_states::<L>(law, i, m)?, Vec::new());
            }
        }
        Ok(lay)
    }
    /// Readable name of unknown `k` (e.g. `e_q_prime_2`, `e_f_1`, `j_q_2`; a component's
    /// variable and its machine, e.g. `v_r_3`).
    pub fn name(&self, k: usize) -> String {
        if k < self.n_machine_states {
            for (i, m) in self.machines.iter().enumerate() {
                if (m.x0..m.x0 + m.nx).contains(&k) {
                    return format!("{}_{}", m.model.state_names()[k - m.x0], i + 1);
                }
            }
        }
        if let Some(o) = self.ef
            && (o..o + self.n_machines).contains(&k)
        {
            return format!("e_f_{}", k - o + 1);
        }
        if let Some(o) = self.rates
            && (o..o + 2 * self.n_machines).contains(&k)
        {
            let r = k - o;
            return format!(
                "{}_{}",
                if r.is_multiple_of(2) { "j_d" } else { "j_q" },
                r / 2 + 1
            );
        }
        if let Some(i) = self.machines.iter().position(|m| m.psi == Some(k)) {
            return format!("psi_{}", i + 1);
        }
        if let Some((_, name, i, _)) = self.component_vars.iter().find(|(v, ..)| *v == k) {
            return format!("{name}_{}", i + 1);
        }
        format!("unknown_{k}")
    }
    /// Machine `i`'s mechanical power on the system base at `y`: its governor's output
    /// `y[k]` (machine base) times `S_machine / S_system`, else `p_m0`, the operating
    /// point's.
    pub(crate) fn p_m_at(&self, i: usize, p_m0: f64, y: &[f64]) -> f64 {
        let m = &self.machines[i];
        m.p_m.map_or(p_m0, |k| y[k] * m.mva_ratio)
    }
    /// The control component (its model name, e.g. `esst3a`) that owns unknown `k`, if any.
    pub fn component_of(&self, k: usize) -> Option<&'static str> {
        self.component_vars
            .iter()
            .find(|(v, ..)| *v == k)
            .map(|(.., model)| *model)
    }
    /// Index of machine i's state component c (in its model's state order).
    pub fn x(&self, i: usize, c: usize) -> usize {
        self.machines[i].x0 + c
    }
    /// Index of machine i's rotor angle.
    #[inline]
    pub fn delta(&self, i: usize) -> usize {
        self.deltas[i]
    }
    /// Index of machine i's speed deviation.
    #[inline]
    pub fn omega(&self, i: usize) -> usize {
        self.omegas[i]
    }
    /// Index of machine i's state named `name`, if its model has it.
    pub fn state(&self, i: usize, name: &str) -> Option<usize> {
        let m = &self.machines[i];
        m.model
            .state_names()
            .iter()
            .position(|s| *s == name)
            .map(|c| m.x0 + c)
    }
}

/// The slots of a machine on model `M` whose states start at `x0` (`psi` and the law's
/// states are filled by [`Layout::with_components`]).
fn slots<M: MachineModel>(
    model: ModelKind,
    x0: usize,
    y0: usize,
    data: &MachineParams,
) -> MachineSlots {
    let mut source_output = None;
    let source = M::SOURCE.map(|s| match s {
        Source::Zero => Slot::Const(0.0),
        Source::State(c) => Slot::Unknown(x0 + c),
        // Names checked by xtask against MACHINE_DATA_FIELDS.
        Source::Data(name) => Slot::Const(data.get(name).unwrap_or(f64::NAN)),
        Source::Output(k) => {
            source_output = Some(k);
            Slot::Unknown(usize::MAX)
        }
        Source::StateAffine(k) => state_affine::<M>(k, x0, data),
    });
    let out = |name: &str| M::OUTPUT_NAMES.iter().position(|n| *n == name);
    MachineSlots {
        model,
        x0,
        nx: M::N_STATES,
        delta: x0 + M::DELTA,
        omega: x0 + M::OMEGA_DEV,
        psi: None,
        y0,
        source,
        source_output,
        e_q: out("e_q"),
        v_t: out("v_t"),
        law_x: Vec::new(),
        e_fd: None,
        p_m: None,
        mva_ratio: 1.0,
        controlled: false,
    }
}

/// The slot of output `k` of model `M`, affine in the states alone (modelgen checks it):
/// its value at zero states and its constant derivative row, from the generated
/// `outputs` and `outputs_jacobian` (machine states from `x0` in `y`).
fn state_affine<M: MachineModel>(k: usize, x0: usize, data: &MachineParams) -> Slot {
    let p = M::params(data);
    let (x, net) = (M::X::zeros(), [0.0; 2]);
    let mut y = M::Y::zeros();
    M::outputs(&x, &net, &p, &mut y);
    let mut yx = M::DyDx::zeros();
    let mut yn = M::DyDnet::zeros();
    M::outputs_jacobian(&x, &net, &p, &mut yx, &mut yn);
    let ny = M::N_OUTPUTS;
    let mut terms = Terms::NONE;
    for c in 0..M::N_STATES {
        let w = yx.as_ref()[k + ny * c];
        if w != 0.0 && terms.n < MAX_AFFINE_TERMS {
            terms.t[terms.n] = (x0 + c, w);
            terms.n += 1;
        }
    }
    Slot::Affine {
        c: y.as_ref()[k],
        terms,
    }
}

/// Indices in `y` of law `L`'s state inputs on machine `i`, by name.
fn law_states<L: ControlLaw>(
    law: Law,
    i: usize,
    m: &MachineSlots,
) -> Result<Vec<usize>, PlantError> {
    if let Some(reason) = law.misfit(m.model) {
        return Err(PlantError::LawNeedsField {
            law: law.name(),
            machine: i + 1,
            model: m.model.name(),
            reason,
        });
    }
    L::STATE_NAMES
        .iter()
        .map(|s| {
            m.model
                .state_names()
                .iter()
                .position(|n| n == s)
                .map(|c| m.x0 + c)
                .ok_or_else(|| PlantError::LawNeedsField {
                    law: law.name(),
                    machine: i + 1,
                    model: m.model.name(),
                    reason: format!("the law reads state {s}, which the model lacks"),
                })
        })
        .collect()
}

/// Per-machine quantities computed by an evaluation (kept for output and checks).
#[derive(Clone, Debug, Default)]
pub struct MachineSignals {
    pub i_d: f64,
    pub i_q: f64,
    pub p_e: f64,
    pub q_e: f64,
    /// `E_q` (NaN for a model without it, e.g. classical).
    pub e_q: f64,
    /// Terminal voltage magnitude (NaN for a model without it).
    pub v_t: f64,
    pub e_f: f64,
    /// Whether the `I_q` guard was active in the law at this evaluation.
    pub guarded: bool,
    /// Whether `E_f` sits on a limit.
    pub limited: bool,
    /// The law's unlimited field voltage `E_f = num / den`.
    pub u_law: f64,
    /// Whether `E_f` is held outside the law's domain ([`Plant::hold_outside_domain`]).
    pub held: bool,
}

/// Mode of a field-voltage limiter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitMode {
    /// `E_f` follows the law.
    Free,
    /// `E_f = E_f,max`.
    AtMax,
    /// `E_f = E_f,min`.
    AtMin,
}

/// The DAE of the multimachine plant under one control law.
pub struct Plant {
    /// Machine model per machine.
    pub models: Vec<ModelKind>,
    pub law: Law,
    pub omega_0: f64,
    pub machines: Vec<MachineParams>,
    pub control: Vec<ControllerParams>,
    /// Infinite bus source `[|V|, angle]`.
    pub infinite_bus: [f64; 2],
    pub layout: Layout,
    /// Reduced network of the current stage, (n+1)x(n+1), machines then infinite bus.
    pub g: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub signals: Vec<MachineSignals>,
    /// Number of evaluations in which the `I_q` guard was active.
    pub guard_hits: u64,
    /// Limiter mode per machine (used when a law is active).
    pub limiter: Vec<LimitMode>,
    /// Per machine, how far a free limiter's event threshold is moved outward after a
    /// knife-edge release ([`Plant::clamp_free_limiters`]): `> 0` the upper limit's,
    /// `< 0` the lower limit's, `0` none. Twice the release's excess, so the event
    /// function starts on the inside and a later outward turn is still seen.
    release_shift: Vec<f64>,
    /// The laws' angle reference: `None`, the network frame (an infinite bus fixes it);
    /// `Some(w)`, the centre of inertia with weights `w` (see [`Plant::set_law_reference`]).
    law_reference: Option<Vec<f64>>,
    /// Control components attached to the machines ([`Plant::with_components`]).
    comp: Option<Box<Controls>>,
    /// Per machine, the field voltage held while its law is outside its domain in the
    /// current network ([`Plant::hold_outside_domain`]); `None`: the law (or the limiter).
    held: Vec<Option<f64>>,
    /// Jacobian scratch of [`Plant::hold_outside_domain`] (allocated at first use).
    domain_jac: DMatrix<f64>,
    scratch: Scratch,
    fbuf: Vec<f64>,
}

/// Preallocated derivative rows (each row is d(quantity)/dy over all unknowns).
struct Scratch {
    src: Vec<[f64; 2]>,
    /// `[sin, cos]` of `delta_i - delta_j` per pair `i * (n + 1) + j`, once per evaluation.
    trig: Vec<[f64; 2]>,
    net: NetScratch,
    src_rate: Vec<[f64; 2]>,
    /// Per machine with an output source: `d y_k / d x` (states) then `d y_k / d net`.
    src_out_rate: Vec<Vec<f64>>,
    d_src: DMatrix<f64>,      // 2n x N
    d_src_rate: DMatrix<f64>, // 2n x N
    /// Current rates `[j_d, j_q]` per machine of the last evaluation (with a law that
    /// measures them), and their derivative rows `d j / dy` (2n x N).
    rates: Vec<[f64; 2]>,
    d_rate: DMatrix<f64>,
    d_net: DMatrix<f64>,   // 2n x N  (i_d, i_q)
    d_dx: DMatrix<f64>,    // n_machine_states x N
    d_y_out: DMatrix<f64>, // (sum of outputs) x N
    /// Outputs of the machines that components read (sum of outputs).
    y_out: Vec<f64>,
}

/// What one evaluation computes.
#[derive(Clone, Copy)]
struct Want {
    /// The Jacobian.
    jac: bool,
    /// The machine outputs in `signals`.
    signals: bool,
}

impl Plant {
    /// A plant with one machine per entry of `models`; networks are set with
    /// [`Plant::set_network`]. Fails if the law cannot control some machine's model.
    pub fn new(
        models: Vec<ModelKind>,
        law: Law,
        omega_0: f64,
        machines: Vec<MachineParams>,
        control: Vec<ControllerParams>,
        infinite_bus: [f64; 2],
    ) -> Result<Self, PlantError> {
        Self::with_rate_form(
            models,
            law,
            omega_0,
            machines,
            control,
            infinite_bus,
            RateForm::default(),
        )
    }

    /// [`Plant::new`] with the current rates in the form `rate_form`.
    pub fn with_rate_form(
        models: Vec<ModelKind>,
        law: Law,
        omega_0: f64,
        machines: Vec<MachineParams>,
        control: Vec<ControllerParams>,
        infinite_bus: [f64; 2],
        rate_form: RateForm,
    ) -> Result<Self, PlantError> {
        Self::with_components(
            models,
            law,
            omega_0,
            machines,
            control,
            infinite_bus,
            rate_form,
            Vec::new(),
        )
    }

    /// [`Plant::with_rate_form`] with control components on the machines: `components`
    /// has one entry per machine, or is empty (no components: the plant of
    /// [`Plant::with_rate_form`]). A machine's exciter output is its field voltage, its
    /// governor's its mechanical power. Component differential states follow the
    /// machine states, component algebraic unknowns end `y`. Fails if a component does
    /// not fit its role or machine (a signal the machine model lacks, a parameter out
    /// of range), or with a control law (the laws replace the exciter and are derived at
    /// constant `P_m`). Before a run the components must rest at the operating point:
    /// [`Plant::init_components`].
    #[allow(clippy::too_many_arguments)]
    pub fn with_components(
        models: Vec<ModelKind>,
        law: Law,
        omega_0: f64,
        machines: Vec<MachineParams>,
        control: Vec<ControllerParams>,
        infinite_bus: [f64; 2],
        rate_form: RateForm,
        components: Vec<MachineControls>,
    ) -> Result<Self, PlantError> {
        let n = machines.len();
        if models.len() != n || control.len() != n {
            return Err(PlantError::Shape(format!(
                "{} machine models, {} machines and {} controllers: must be equal",
                models.len(),
                n,
                control.len()
            )));
        }
        check_law_beside_components(law, &components, &control)?;
        let law_on: Vec<bool> = control.iter().map(|c| c.law).collect();
        let e_f_fixed: Vec<f64> = control.iter().map(|c| c.e_f_fixed).collect();
        let (layout, comp) = controls::layout_with_controls(
            &models,
            law,
            &law_on,
            &machines,
            rate_form,
            &components,
            &e_f_fixed,
            omega_0,
            true,
        )?;
        let big_n = layout.n;
        let src_out_rate = layout
            .machines
            .iter()
            .map(|m| vec![0.0; if m.psi.is_some() { m.nx + 2 } else { 0 }])
            .collect();
        Ok(Plant {
            models,
            law,
            omega_0,
            machines,
            control,
            infinite_bus,
            g: DMatrix::zeros(n + 1, n + 1),
            b: DMatrix::zeros(n + 1, n + 1),
            signals: vec![MachineSignals::default(); n],
            guard_hits: 0,
            limiter: vec![LimitMode::Free; n],
            release_shift: vec![0.0; n],
            law_reference: None,
            comp,
            held: vec![None; n],
            domain_jac: DMatrix::zeros(0, 0),
            fbuf: vec![0.0; big_n],
            scratch: Scratch {
                src: vec![[0.0; 2]; n + 1],
                trig: vec![[0.0, 1.0]; n * (n + 1)],
                net: NetScratch::new(n),
                src_rate: vec![[0.0; 2]; n + 1],
                src_out_rate,
                d_src: DMatrix::zeros(2 * n, big_n),
                d_src_rate: DMatrix::zeros(2 * n, big_n),
                rates: vec![[0.0; 2]; n],
                d_rate: DMatrix::zeros(2 * n, big_n),
                d_net: DMatrix::zeros(2 * n, big_n),
                d_dx: DMatrix::zeros(layout.n_machine_states, big_n),
                d_y_out: DMatrix::zeros(layout.n_outputs, big_n),
                y_out: vec![0.0; layout.n_outputs],
            },
            layout,
        })
    }

    /// Install the reduced network of a stage.
    pub fn set_network(&mut self, g: &DMatrix<f64>, b: &DMatrix<f64>) {
        self.g.copy_from(g);
        self.b.copy_from(b);
    }

    /// Measure the laws' angles and speeds from the centre of inertia with weights `w`
    /// (`w_i = H_i / sum H`, summing to 1), or from the network frame (`None`, the
    /// default, for a case with an infinite bus). With the centre of inertia every law
    /// sees `Δδ_i = (δ_i - δ_COI) - (δ_0,i - δ_0,COI)` and `Δω_i = ω_i - ω_COI`, with
    /// `δ_COI = sum_k w_k δ_k`, `ω_COI = sum_k w_k ω_k` and `δ_0,COI = sum_k w_k δ_0,k`
    /// over the targets: the deviations of (4.15), (4.18) and the proposed law from the
    /// operating point, blind to a common drift of every machine. Their Jacobian rows
    /// carry the coupling `∂Δδ_i/∂δ_j = [i = j] - w_j` (the same for ω) exactly.
    pub fn set_law_reference(&mut self, weights: Option<Vec<f64>>) -> Result<(), PlantError> {
        if let Some(w) = &weights
            && w.len() != self.layout.n_machines
        {
            return Err(PlantError::Shape(format!(
                "{} centre-of-inertia weights for {} machines",
                w.len(),
                self.layout.n_machines
            )));
        }
        self.law_reference = weights;
        Ok(())
    }

    /// The laws' angle reference: the centre-of-inertia weights, `None` for the network
    /// frame.
    pub fn law_reference(&self) -> Option<&[f64]> {
        self.law_reference.as_deref()
    }

    /// `[δ_COI - δ_0,COI, ω_COI]` at `y` under the centre-of-inertia law reference,
    /// `None` in the network frame.
    fn law_frame(&self, y: &[f64]) -> Option<[f64; 2]> {
        let w = self.law_reference.as_ref()?;
        let lay = &self.layout;
        let (mut d, mut o) = (0.0, 0.0);
        for (i, wi) in w.iter().enumerate() {
            d += wi * (y[lay.delta(i)] - self.control[i].delta_0);
            o += wi * y[lay.omega(i)];
        }
        Some([d, o])
    }

    /// Anchor every law's inner reference at the operating point `y` (an equilibrium of
    /// the plant with the laws' `E_f` unknowns at their operating values, `Δδ = 0`,
    /// `ω = 0`): sets each machine's [`ControllerParams::y_offset`] so that its unlimited
    /// law returns exactly `y`'s `E_f` there, i.e. `y_0` is the law output's value at the
    /// operating point. Then the operating point is an equilibrium of the closed loop.
    ///
    /// Why: at rest a law needs `y - y_0 = v = 0`, but `y` equals `P_e = P_m` only for
    /// the one-axis model under the existing and alternative laws; the two-axis `P_e` has
    /// `E'_d I_d + (x'_q - x'_d) I_d I_q` besides `E'_q I_q`, and the proposed law's
    /// `E_q I_q` differs from `P_e` on every model. With an infinite bus each machine's
    /// angle absorbs the difference (the closed loop rests at `δ ≠ δ_0`); with the
    /// centre-of-inertia reference the `n` angle offsets it would need have only `n - 1`
    /// degrees of freedom and the power no longer balances, so the closed loop has no
    /// equilibrium at rest and drifts. The offset is found from the generated law itself
    /// (two evaluations, the numerator being affine in it), so no law formula is restated.
    pub fn anchor_laws(&mut self, y: &[f64]) -> Result<(), PlantError> {
        let Some(eo) = self.layout.ef else {
            return Ok(());
        };
        let n = self.layout.n_machines;
        let guard_hits = self.guard_hits;
        let mut u = [Vec::with_capacity(n), Vec::with_capacity(n)];
        for (k, offset) in [0.0, 1.0].into_iter().enumerate() {
            for c in self.control.iter_mut() {
                c.y_offset = offset;
            }
            self.eval_law_values(y);
            u[k].extend(self.signals.iter().map(|s| s.u_law));
        }
        self.guard_hits = guard_hits;
        for i in 0..n {
            if !self.control[i].law {
                continue;
            }
            // u(offset) = u0 + offset * inv: inv = u1 - u0.
            let inv = u[1][i] - u[0][i];
            let offset = (y[eo + i] - u[0][i]) / inv;
            if !offset.is_finite() || inv == 0.0 {
                for c in self.control.iter_mut() {
                    c.y_offset = 0.0;
                }
                return Err(PlantError::Shape(format!(
                    "cannot anchor the law of machine {} at the operating point: its field voltage does not depend on the inner reference there (1/I_q = {inv})",
                    i + 1
                )));
            }
            self.control[i].y_offset = offset;
        }
        Ok(())
    }

    /// Per machine, its law's own-input loop factor at `y`: the pivot of its `E_f`
    /// equation once its own current-rate unknowns are eliminated (the Schur complement
    /// of its `[E_f, j_d, j_q]` block of `dF/dy`; with eliminated rates, the `E_f`
    /// diagonal). It is `1 - dE_f,law/dj dj/dE_f`: the law measures current rates that
    /// its own field voltage drives (through the self admittance), and where the factor
    /// vanishes, so does the network's input gain `L_g P_e`, and the law cannot be
    /// solved for `E_f` (the law's domain on a network, beyond `den != 0`). Empty
    /// without a law.
    pub fn law_loop_factors(&mut self, y: &[f64]) -> Vec<f64> {
        if self.layout.ef.is_none() {
            return Vec::new();
        }
        let n = self.layout.n;
        let mut f = vec![0.0; n];
        let mut jac = DMatrix::zeros(n, n);
        self.eval(y, &mut f, Some(&mut jac));
        self.law_loop_factors_of(&jac)
    }

    /// At a network change (a stage start), before the consistent solve: hold the field
    /// voltage of each machine whose law is outside its domain in the new network (its
    /// own-input loop factor at `y` within [`LAW_HOLD_FACTOR`] of zero, with every law in
    /// the loop),
    /// at its value `y[E_f]`, and release every other. A bolted fault on a machine's own
    /// terminal bus is the case: its `P_e` no longer depends on its field there (the
    /// network's input gain `L_g P_e` vanishes) and the law cannot be solved for `E_f`;
    /// the held field keeps its pre-event value until the next network change. Its
    /// limiter events are off while it is held. Returns whether any machine is held.
    pub fn hold_outside_domain(&mut self, y: &[f64]) -> bool {
        let Some(eo) = self.layout.ef else {
            return false;
        };
        self.held.fill(None);
        // Every law in the loop, limiters free: a limiter on a limit hides the law's
        // equation, and the consistent restart may free it.
        let modes = std::mem::take(&mut self.limiter);
        self.limiter = vec![LimitMode::Free; modes.len()];
        let n = self.layout.n;
        if self.domain_jac.nrows() != n {
            self.domain_jac = DMatrix::zeros(n, n);
        }
        let mut jac = std::mem::replace(&mut self.domain_jac, DMatrix::zeros(0, 0));
        jac.fill(0.0);
        let mut f = std::mem::take(&mut self.fbuf);
        let hits = self.guard_hits;
        self.eval(y, &mut f, Some(&mut jac));
        self.guard_hits = hits;
        self.fbuf = f;
        self.limiter = modes;
        let mut any = false;
        for i in 0..self.layout.n_machines {
            if !self.control[i].law {
                continue;
            }
            let factor = self.loop_factor_of(&jac, i);
            // Beyond the singularity (a negative factor, common during a fault) the law
            // can still be solved for E_f; at it, not.
            if !(factor.abs() > LAW_HOLD_FACTOR) {
                self.held[i] = Some(y[eo + i]);
                self.limiter[i] = LimitMode::Free;
                self.release_shift[i] = 0.0;
                any = true;
            }
        }
        self.domain_jac = jac;
        any
    }

    /// Whether machine `i`'s field voltage is held outside its law's domain
    /// ([`Plant::hold_outside_domain`]).
    pub fn is_held(&self, i: usize) -> bool {
        self.held[i].is_some()
    }

    /// Whether the law drives machine `i`'s field now (it covers the machine, which is
    /// not held): then its limiter and its events are live.
    fn law_in_loop(&self, i: usize) -> bool {
        self.control[i].law && self.held[i].is_none()
    }

    /// The field voltage of machine `i` that the law does not cover: its exciter's output
    /// at `y`, or its fixed field voltage without an exciter.
    fn own_field(&self, i: usize, y: &[f64]) -> f64 {
        self.layout.machines[i]
            .e_fd
            .map_or(self.control[i].e_f_fixed, |k| y[k])
    }

    /// [`Plant::law_loop_factors`] from `dF/dy` already evaluated at the point.
    pub fn law_loop_factors_of(&self, jac: &DMatrix<f64>) -> Vec<f64> {
        if self.layout.ef.is_none() {
            return Vec::new();
        }
        (0..self.layout.n_machines)
            .map(|i| self.loop_factor_of(jac, i))
            .collect()
    }

    /// Machine `i`'s own-input loop factor from `dF/dy` (see [`Plant::law_loop_factors`]).
    fn loop_factor_of(&self, jac: &DMatrix<f64>, i: usize) -> f64 {
        let Some(eo) = self.layout.ef else {
            return f64::NAN;
        };
        let e = eo + i;
        let Some(ro) = self.layout.rates else {
            return jac[(e, e)];
        };
        let idx = [e, ro + 2 * i, ro + 2 * i + 1];
        let b = nalgebra::Matrix3::from_fn(|r, c| jac[(idx[r], idx[c])]);
        let rr = b.fixed_view::<2, 2>(1, 1).determinant();
        b.determinant() / rr
    }

    /// Change the controllers' target angles (rad), e.g. at fault inception.
    pub fn set_targets(&mut self, delta_0: &[f64]) {
        for (c, d) in self.control.iter_mut().zip(delta_0) {
            c.delta_0 = *d;
        }
    }

    pub fn n(&self) -> usize {
        self.layout.n
    }
    pub fn n_diff(&self) -> usize {
        self.layout.n_diff
    }

    /// Evaluate `F(y)`; with `jac` also `dF/dy` (dense, row-major semantics of nalgebra).
    pub fn eval(&mut self, y: &[f64], f: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        self.eval_with(y, f, jac, true);
    }

    /// [`Plant::eval`]; with `signals = false` and no law the machine outputs (`P_e`,
    /// `Q_e`, `E_q`, `V_t` in `signals`) are not computed: the integrator's residuals
    /// without control need only the dynamics.
    fn eval_with(
        &mut self,
        y: &[f64],
        f: &mut [f64],
        mut jac: Option<&mut DMatrix<f64>>,
        signals: bool,
    ) {
        let lay = &self.layout;
        let want = Want {
            jac: jac.is_some(),
            signals: signals || lay.ef.is_some() || jac.is_some(),
        };
        if want.jac {
            let s = &mut self.scratch;
            s.d_src.fill(0.0);
            s.d_net.fill(0.0);
            s.d_dx.fill(0.0);
            // Read only with a law (outputs, current rates) or an output source.
            if lay.measures_rates {
                s.d_src_rate.fill(0.0);
            }
            if lay.ef.is_some() || lay.psi.is_some() || self.comp.is_some() {
                s.d_y_out.fill(0.0);
            }
        }
        self.sources(y, want.jac);
        // Pair sin/cos only for the pair kernels (Jacobian, current rates).
        let need_trig = want.jac || self.layout.measures_rates;
        self.currents(y, need_trig);
        if want.jac {
            self.network_jacobian();
        }
        for i in 0..self.layout.n_machines {
            with_model!(self.models[i], M => self.machine_block::<M>(i, y, f, jac.as_deref_mut(), want));
        }
        if self.layout.measures_rates {
            self.current_rates(self.layout.rates, y, f, jac.as_deref_mut());
        }
        if let Some(eo) = self.layout.ef {
            let frame = self.law_frame(y);
            for i in 0..self.layout.n_machines {
                if self.control[i].law {
                    with_law!(self.law, self.models[i], L => self.law_row::<L>(i, eo, frame, y, f, jac.as_deref_mut()), ());
                } else {
                    self.own_field_row(i, eo, y, f, jac.as_deref_mut());
                }
            }
        }
        if let Some(jac) = jac.as_deref_mut() {
            let (lay, s) = (&self.layout, &self.scratch);
            let nr = jac.nrows();
            let nd = s.d_dx.nrows();
            let nm = lay.n_machine_states;
            let src = s.d_dx.as_slice();
            let dst = jac.as_mut_slice();
            for k in 0..lay.n {
                dst[k * nr..k * nr + nm].copy_from_slice(&src[k * nd..k * nd + nm]);
            }
        }
        if self.comp.is_some() {
            self.component_block(y, f, jac);
        }
    }

    /// The components' rows of `F` (and of the Jacobian, their rows overwritten), from
    /// this evaluation's machine signals.
    fn component_block(&mut self, y: &[f64], f: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        let Some(comp) = self.comp.as_deref_mut() else {
            return;
        };
        let (lay, s) = (&self.layout, &self.scratch);
        comp.external(
            lay,
            &self.signals,
            &s.y_out,
            &s.d_y_out,
            &s.d_net,
            y,
            jac.is_some(),
        );
        match jac {
            Some(jac) => {
                for &(k, ..) in &lay.component_vars {
                    jac.row_mut(k).fill(0.0);
                }
                let ext = External {
                    values: &comp.ext,
                    rows: Some(crate::control::ExtRows::Dense(&comp.ext_rows)),
                };
                comp.bank.residual_jacobian(y, &ext, f, jac);
            }
            None => {
                let ext = External {
                    values: &comp.ext,
                    rows: None,
                };
                comp.bank.residual(y, &ext, f);
            }
        }
    }

    /// The sources `[E'_q, e_d_source]` the network sees, machines then the infinite bus
    /// (and with `jac` their unit derivative rows).
    fn sources(&mut self, y: &[f64], jac: bool) {
        let (lay, s) = (&self.layout, &mut self.scratch);
        for (i, m) in lay.machines.iter().enumerate() {
            s.src[i] = [m.source[0].value(y), m.source[1].value(y)];
            if jac {
                for (c, slot) in m.source.iter().enumerate() {
                    for (k, w) in slot.terms().iter() {
                        s.d_src[(2 * i + c, k)] = w;
                    }
                }
            }
        }
        s.src[lay.n_machines] = [self.infinite_bus[0], 0.0];
    }

    /// Network currents `I_i = sum_j pair(src_j, delta_i, delta_j)` into `signals`.
    fn currents(&mut self, y: &[f64], trig: bool) {
        let s = &mut self.scratch;
        network_currents(
            &mut self.signals,
            trig.then_some(&mut s.trig[..]),
            &mut s.net,
            &s.src,
            &self.g,
            &self.b,
            &self.layout,
            self.infinite_bus,
            y,
        );
    }

    /// `d [i_d, i_q] / dy` of every machine from the pair kernels.
    fn network_jacobian(&mut self) {
        let (lay, s) = (&self.layout, &mut self.scratch);
        let n = lay.n_machines;
        for i in 0..n {
            for j in 0..=n {
                let yij = [self.g[(i, j)], self.b[(i, j)]];
                let t = s.trig[i * (n + 1) + j];
                let mut d_src = [0.0; 4];
                let mut d_trig = [0.0; 4];
                network::pair_currents_trig_jacobian(&s.src[j], &t, &yij, &mut d_src, &mut d_trig);
                let d_ang = angle_derivative(&d_trig, t);
                for r in 0..2 {
                    // column-major 2x2: (r, c) at r + 2c
                    s.d_net[(2 * i + r, lay.delta(i))] += d_ang[r];
                    if j < n {
                        s.d_net[(2 * i + r, lay.delta(j))] += d_ang[r + 2];
                        // d_src rows: the source's terms (one 1.0 for a source unknown).
                        for c in 0..2 {
                            let w = d_src[r + 2 * c];
                            if w == 0.0 {
                                continue;
                            }
                            for (k, a) in lay.machines[j].source[c].terms().iter() {
                                s.d_net[(2 * i + r, k)] += w * a;
                            }
                        }
                    }
                }
            }
        }
    }

    /// Machine `i` on model `M`: its dynamics into `f` (and `d_dx`), its outputs into
    /// `signals` (and `d_y_out`), its algebraic source's residual.
    fn machine_block<M: MachineModel>(
        &mut self,
        i: usize,
        y: &[f64],
        f: &mut [f64],
        jac: Option<&mut DMatrix<f64>>,
        want: Want,
    ) {
        let (lay, s) = (&self.layout, &mut self.scratch);
        let m = &lay.machines[i];
        let net = [self.signals[i].i_d, self.signals[i].i_q];
        let e_f = match (lay.ef, m.e_fd) {
            (Some(o), _) => y[o + i],
            (None, Some(k)) => y[k],
            (None, None) => self.control[i].e_f_fixed,
        };
        self.signals[i].e_f = e_f;
        let xo = m.x0;
        let mut x = M::X::zeros();
        x.as_mut().copy_from_slice(&y[xo..xo + M::N_STATES]);
        let mut data = self.machines[i];
        data.p_m = lay.p_m_at(i, data.p_m, y);
        let p = M::params(&data);
        let mut dx = M::X::zeros();
        M::rhs(&x, e_f, &net, &p, &mut dx);
        f[xo..xo + M::N_STATES].copy_from_slice(dx.as_ref());
        if want.signals || m.psi.is_some() || m.controlled {
            let mut out = M::Y::zeros();
            M::outputs(&x, &net, &p, &mut out);
            let out = out.as_ref();
            if m.controlled {
                s.y_out[m.y0..m.y0 + M::N_OUTPUTS].copy_from_slice(out);
            }
            let sg = &mut self.signals[i];
            sg.p_e = out[M::P_E];
            sg.q_e = out[M::Q_E];
            sg.e_q = m.e_q.map_or(f64::NAN, |k| out[k]);
            sg.v_t = m.v_t.map_or(f64::NAN, |k| out[k]);
            if let (Some(ps), Some(k)) = (m.psi, m.source_output) {
                f[ps] = y[ps] - out[k];
            }
        }
        let need_y_jac = want.jac && (lay.ef.is_some() || m.psi.is_some() || m.controlled);
        let need_rate_coef = lay.rates.is_some() && m.psi.is_some();
        if want.jac {
            let mut jx = M::DxDx::zeros();
            let mut ju = M::X::zeros();
            let mut jn = M::DxDnet::zeros();
            M::rhs_jacobian(&x, e_f, &net, &p, &mut jx, &mut ju, &mut jn);
            let nx = M::N_STATES;
            chain(
                &mut s.d_dx,
                xo,
                nx,
                jx.as_ref(),
                nx,
                xo,
                &s.d_net,
                2 * i,
                jn.as_ref(),
            );
            if let (Some(o), true) = (lay.ef, M::HAS_FIELD) {
                for (r, &v) in ju.as_ref().iter().enumerate() {
                    s.d_dx[(xo + r, o + i)] += v;
                }
            } else if let (Some(k), true) = (m.e_fd, M::HAS_FIELD) {
                for (r, &v) in ju.as_ref().iter().enumerate() {
                    s.d_dx[(xo + r, k)] += v;
                }
            }
            if let Some(k) = m.p_m {
                // The dynamics are affine in P_m (it enters the swing equation alone and
                // linearly), so the difference of the right-hand sides one unit apart is
                // the exact column, times d P_m / d y[k] = S_machine / S_system.
                let mut data1 = data;
                data1.p_m += 1.0;
                let mut dx1 = M::X::zeros();
                M::rhs(&x, e_f, &net, &M::params(&data1), &mut dx1);
                for (r, (&a, &b)) in dx1.as_ref().iter().zip(dx.as_ref()).enumerate() {
                    s.d_dx[(xo + r, k)] += (a - b) * m.mva_ratio;
                }
            }
        }
        if need_y_jac || need_rate_coef {
            let mut yx = M::DyDx::zeros();
            let mut yn = M::DyDnet::zeros();
            M::outputs_jacobian(&x, &net, &p, &mut yx, &mut yn);
            let ny = M::N_OUTPUTS;
            if need_y_jac {
                chain(
                    &mut s.d_y_out,
                    m.y0,
                    ny,
                    yx.as_ref(),
                    M::N_STATES,
                    xo,
                    &s.d_net,
                    2 * i,
                    yn.as_ref(),
                );
            }
            if let (true, Some(k)) = (need_rate_coef, m.source_output) {
                let coef = &mut s.src_out_rate[i];
                for (c, w) in coef[..M::N_STATES].iter_mut().enumerate() {
                    *w = yx.as_ref()[k + ny * c];
                }
                coef[M::N_STATES] = yn.as_ref()[k];
                coef[M::N_STATES + 1] = yn.as_ref()[k + ny];
            }
        }
        if let (Some(ps), Some(k), Some(jac), true) = (m.psi, m.source_output, jac, want.jac) {
            for c in 0..lay.n {
                jac[(ps, c)] = -s.d_y_out[(m.y0 + k, c)];
            }
            jac[(ps, ps)] += 1.0;
        }
    }

    /// Current derivatives `j = dI/dt` of every machine along the dynamics, into
    /// `scratch.rates` (and with `jac` their derivative rows `d j / dy` into
    /// `scratch.d_rate`). With the implicit form (`ro`, [`RateForm::Implicit`]) the
    /// rates are also the algebraic unknowns at `ro`: their residual rows `y_j - j(y)`
    /// go into `f` and `jac`.
    ///
    /// `j_i = sum_k pair_current_rates(src_k, d src_k / dt, ...)`, and each source's rate
    /// is a state's derivative `f` (computed above with this evaluation's `E_f`) or an
    /// output's along the dynamics; the latter (two-axis `ψ`) reads the current rates
    /// themselves, so it is only used with the implicit form (see [`Layout::with_components`]).
    fn current_rates(
        &mut self,
        ro: Option<usize>,
        y: &[f64],
        f: &mut [f64],
        mut jac: Option<&mut DMatrix<f64>>,
    ) {
        let (lay, s) = (&self.layout, &mut self.scratch);
        let n = lay.n_machines;
        let want = jac.is_some();
        if want {
            s.d_rate.fill(0.0);
        }
        for (i, m) in lay.machines.iter().enumerate() {
            // d/dt of each source component: a state's derivative, or an output's along
            // the dynamics and the current rates (affine outputs: modelgen checks it).
            let mut rate = [0.0; 2];
            for (c, slot) in m.source.iter().enumerate() {
                if let Slot::Affine { terms, .. } = *slot {
                    // Affine in the states: the weighted state derivatives.
                    rate[c] = terms.iter().fold(0.0, |a, (k, w)| a + w * f[k]);
                    if want {
                        for col in 0..lay.n {
                            s.d_src_rate[(2 * i + c, col)] =
                                terms.iter().fold(0.0, |a, (k, w)| a + w * s.d_dx[(k, col)]);
                        }
                    }
                    continue;
                }
                let Slot::Unknown(k) = *slot else { continue };
                if Some(k) != m.psi {
                    rate[c] = f[k];
                    if want {
                        for col in 0..lay.n {
                            s.d_src_rate[(2 * i + c, col)] = s.d_dx[(k, col)];
                        }
                    }
                    continue;
                }
                let ro = ro.expect("an output source's rate reads the implicit current rates");
                let coef = &s.src_out_rate[i];
                let mut v = 0.0;
                for (st, &w) in coef[..m.nx].iter().enumerate() {
                    if w != 0.0 {
                        v += w * f[m.x0 + st];
                    }
                }
                for (r, &w) in coef[m.nx..].iter().enumerate() {
                    if w != 0.0 {
                        v += w * y[ro + 2 * i + r];
                    }
                }
                rate[c] = v;
                if want {
                    for col in 0..lay.n {
                        let mut d = 0.0;
                        for (st, &w) in coef[..m.nx].iter().enumerate() {
                            if w != 0.0 {
                                d += w * s.d_dx[(m.x0 + st, col)];
                            }
                        }
                        s.d_src_rate[(2 * i + c, col)] = d;
                    }
                    for (r, &w) in coef[m.nx..].iter().enumerate() {
                        s.d_src_rate[(2 * i + c, ro + 2 * i + r)] += w;
                    }
                }
            }
            s.src_rate[i] = rate;
        }
        s.src_rate[n] = [0.0, 0.0];
        let nr_src = s.d_src.nrows();
        let nr_rate = s.d_rate.nrows();
        for i in 0..n {
            let wi = y[lay.omega(i)];
            let mut jsum = [0.0; 2];
            for j in 0..=n {
                let yij = [self.g[(i, j)], self.b[(i, j)]];
                let t = s.trig[i * (n + 1) + j];
                let rate = [wi, if j < n { y[lay.omega(j)] } else { 0.0 }];
                let mut c = [0.0; 2];
                network::pair_current_rates_trig(
                    &s.src[j],
                    &s.src_rate[j],
                    &t,
                    &rate,
                    &yij,
                    &mut c,
                );
                jsum[0] += c[network::pair_current_rates_trig_j::J_D];
                jsum[1] += c[network::pair_current_rates_trig_j::J_Q];
                if want {
                    let mut ds = [0.0; 4];
                    let mut dsr = [0.0; 4];
                    let mut dt = [0.0; 4];
                    let mut dar = [0.0; 4];
                    network::pair_current_rates_trig_jacobian(
                        &s.src[j],
                        &s.src_rate[j],
                        &t,
                        &rate,
                        &yij,
                        &mut ds,
                        &mut dsr,
                        &mut dt,
                        &mut dar,
                    );
                    let da = angle_derivative(&dt, t);
                    for r in 0..2 {
                        let row = 2 * i + r;
                        s.d_rate[(row, lay.delta(i))] += da[r];
                        s.d_rate[(row, lay.omega(i))] += dar[r];
                        if j < n {
                            s.d_rate[(row, lay.delta(j))] += da[r + 2];
                            s.d_rate[(row, lay.omega(j))] += dar[r + 2];
                            let src_sl = s.d_src.as_slice();
                            let rate_sl = s.d_src_rate.as_slice();
                            let out_sl = s.d_rate.as_mut_slice();
                            for c in 0..2 {
                                let w1 = ds[r + 2 * c];
                                let w2 = dsr[r + 2 * c];
                                let sr = 2 * j + c;
                                for k in 0..lay.n {
                                    let v = w1 * src_sl[sr + k * nr_src]
                                        + w2 * rate_sl[sr + k * nr_src];
                                    if v != 0.0 {
                                        out_sl[row + k * nr_rate] += v;
                                    }
                                }
                            }
                        }
                    }
                }
            }
            s.rates[i] = jsum;
            let Some(ro) = ro else { continue };
            f[ro + 2 * i] = y[ro + 2 * i] - jsum[0];
            f[ro + 2 * i + 1] = y[ro + 2 * i + 1] - jsum[1];
            if let Some(jac) = jac.as_deref_mut() {
                for r in 0..2 {
                    for k in 0..lay.n {
                        jac[(ro + 2 * i + r, k)] = -s.d_rate[(2 * i + r, k)];
                    }
                    jac[(ro + 2 * i + r, ro + 2 * i + r)] += 1.0;
                }
            }
        }
    }

    /// Control law `L` with guard and limiter on machine `i` (algebraic `E_f` at `eo`;
    /// `frame` from [`Plant::law_frame`]).
    fn law_row<L: ControlLaw>(
        &mut self,
        i: usize,
        eo: usize,
        frame: Option<[f64; 2]>,
        y: &[f64],
        f: &mut [f64],
        jac: Option<&mut DMatrix<f64>>,
    ) {
        let lv = law_value::<L>(
            &self.layout,
            &self.signals[i],
            &self.control[i],
            &self.machines[i],
            i,
            y,
            self.scratch.rates[i],
            frame,
        );
        let c = &self.control[i];
        let u = lv.nd[0] * lv.inv;
        // The limiter is a mode (free or on a limit), switched by events, so that
        // each mode's algebraic equation is smooth for the Newton iteration.
        let mode = self.limiter[i];
        let held = self.held[i];
        let target = match (held, mode) {
            (Some(v), _) => v,
            (None, LimitMode::Free) => u,
            (None, LimitMode::AtMax) => c.e_f_max,
            (None, LimitMode::AtMin) => c.e_f_min,
        };
        let inside = mode == LimitMode::Free && held.is_none();
        f[eo + i] = y[eo + i] - target;
        if lv.guarded {
            self.guard_hits += 1;
        }
        let sg = &mut self.signals[i];
        sg.u_law = u;
        sg.guarded = lv.guarded;
        sg.limited = mode != LimitMode::Free && held.is_none();
        sg.held = held.is_some();
        if let Some(jac) = jac {
            for k in 0..self.layout.n {
                jac[(eo + i, k)] = 0.0;
            }
            jac[(eo + i, eo + i)] = 1.0;
            if inside {
                self.law_jacobian::<L>(i, eo, &lv, jac);
            }
        }
    }

    /// The `E_f` row of machine `i`, which the law does not cover: `E_f` follows the
    /// machine's exciter output, or its fixed field voltage without an exciter.
    fn own_field_row(
        &mut self,
        i: usize,
        eo: usize,
        y: &[f64],
        f: &mut [f64],
        jac: Option<&mut DMatrix<f64>>,
    ) {
        let k = self.layout.machines[i].e_fd;
        let source = self.own_field(i, y);
        f[eo + i] = y[eo + i] - source;
        let sg = &mut self.signals[i];
        sg.u_law = source;
        sg.guarded = false;
        sg.limited = false;
        if let Some(jac) = jac {
            for c in 0..self.layout.n {
                jac[(eo + i, c)] = 0.0;
            }
            jac[(eo + i, eo + i)] = 1.0;
            if let Some(k) = k {
                jac[(eo + i, k)] = -1.0;
            }
        }
    }

    /// Row `eo + i` of the Jacobian: `-d E_f / dy` of machine `i`'s free law.
    fn law_jacobian<L: ControlLaw>(
        &self,
        i: usize,
        eo: usize,
        lv: &LawValue<L>,
        jac: &mut DMatrix<f64>,
    ) {
        let (lay, s) = (&self.layout, &self.scratch);
        let m = &lay.machines[i];
        let mut dx = L::DfDx::zeros();
        let mut dm = L::DfDm::zeros();
        L::field_voltage_jacobian(&lv.x, &lv.meas, &lv.k, &lv.p, &mut dx, &mut dm);
        let (dx, dm) = (dx.as_ref(), dm.as_ref());
        // u = num * inv(den): du = inv * dnum + num * inv'(den) * dden
        let wn = lv.inv;
        let wd = lv.nd[0] * lv.d_inv;
        // w.r.t. the law's states (2 x nx column-major: (r, c) at r + 2c)
        for (cc, &col) in m.law_x.iter().enumerate() {
            let g = wn * dx[2 * cc] + wd * dx[1 + 2 * cc];
            jac[(eo + i, col)] -= g;
            // Centre-of-inertia reference: the law's angle (speed) is δ_i - sum w_j δ_j
            // (ω_i - sum w_j ω_j), so every machine's angle (speed) enters with -w_j.
            if let Some(w) = &self.law_reference
                && g != 0.0
            {
                let cols = if col == m.delta {
                    &lay.deltas
                } else if col == m.omega {
                    &lay.omegas
                } else {
                    continue;
                };
                for (wj, &cj) in w.iter().zip(cols) {
                    jac[(eo + i, cj)] += g * wj;
                }
            }
        }
        // w.r.t. the measurements (2 x n_meas)
        for (mi, name) in L::MEASUREMENT_NAMES.iter().enumerate() {
            let g = wn * dm[2 * mi] + wd * dm[1 + 2 * mi];
            if g == 0.0 {
                continue;
            }
            let out_row = |k: usize| m.y0 + k;
            let row = match MeasurementSource::of(name) {
                Some(MeasurementSource::Current(c)) => Some((&s.d_net, 2 * i + c)),
                Some(MeasurementSource::Rate(c)) => match lay.rates {
                    Some(ro) => {
                        jac[(eo + i, ro + 2 * i + c)] -= g;
                        None
                    }
                    // Eliminated: j_c's own derivative row (chain rule).
                    None => Some((&s.d_rate, 2 * i + c)),
                },
                Some(MeasurementSource::ActivePower) => {
                    Some((&s.d_y_out, with_model!(m.model, M => out_row(M::P_E))))
                }
                Some(MeasurementSource::ReactivePower) => {
                    Some((&s.d_y_out, with_model!(m.model, M => out_row(M::Q_E))))
                }
                None => None,
            };
            if let Some((d, r)) = row {
                for k in 0..lay.n {
                    jac[(eo + i, k)] -= g * d[(r, k)];
                }
            }
        }
    }

    /// The laws' unlimited field voltages `u_law` at `y` (into `signals`), computed
    /// exactly as in [`Plant::eval`] but without the dynamics, the current rates (the
    /// law reads `j_d`, `j_q` from `y`) and any derivative: the event functions need
    /// only these. With eliminated current rates the law needs the dynamics (the rates
    /// follow from them): a whole residual evaluation.
    fn eval_law_values(&mut self, y: &[f64]) {
        if self.layout.ef.is_none() {
            return;
        }
        if self.layout.measures_rates && self.layout.rates.is_none() {
            let mut f = std::mem::take(&mut self.fbuf);
            self.eval_with(y, &mut f, None, true);
            self.fbuf = f;
            return;
        }
        self.sources(y, false);
        self.currents(y, false);
        for i in 0..self.layout.n_machines {
            let [p_e, q_e] = with_model!(self.models[i], M => self.powers::<M>(i, y));
            self.signals[i].p_e = p_e;
            self.signals[i].q_e = q_e;
        }
        let frame = self.law_frame(y);
        for i in 0..self.layout.n_machines {
            if !self.control[i].law {
                self.signals[i].u_law = self.own_field(i, y);
                continue;
            }
            with_law!(self.law, self.models[i], L => {
                let lv = law_value::<L>(&self.layout, &self.signals[i], &self.control[i], &self.machines[i], i, y, [0.0; 2], frame);
                if lv.guarded {
                    self.guard_hits += 1;
                }
                self.signals[i].u_law = lv.nd[0] * lv.inv;
            }, ());
        }
    }

    /// `[P_e, Q_e]` of machine `i` on model `M` at `y` (currents from `signals`).
    fn powers<M: MachineModel>(&self, i: usize, y: &[f64]) -> [f64; 2] {
        let xo = self.layout.machines[i].x0;
        let mut x = M::X::zeros();
        x.as_mut().copy_from_slice(&y[xo..xo + M::N_STATES]);
        let p = M::params(&self.machines[i]);
        let net = [self.signals[i].i_d, self.signals[i].i_q];
        let mut out = M::Y::zeros();
        M::outputs(&x, &net, &p, &mut out);
        [out.as_ref()[M::P_E], out.as_ref()[M::Q_E]]
    }
}

/// Law `L` of machine `i` at `y`, from the measurements in `sg` (currents, `P_e`, `Q_e`
/// of this evaluation) and `j_d`, `j_q`: from `y` with implicit rates, else `rates` (this
/// evaluation's, see [`Plant::current_rates`]); `frame` is `[δ_COI - δ_0,COI, ω_COI]`
/// under the centre-of-inertia reference ([`Plant::set_law_reference`]), subtracted
/// from the law's angle and speed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn law_value<L: ControlLaw>(
    lay: &Layout,
    sg: &MachineSignals,
    c: &ControllerParams,
    m: &MachineParams,
    i: usize,
    y: &[f64],
    rates: [f64; 2],
    frame: Option<[f64; 2]>,
) -> LawValue<L> {
    let mut x = L::X::zeros();
    let slots = &lay.machines[i];
    for (v, &k) in x.as_mut().iter_mut().zip(&slots.law_x) {
        *v = match frame {
            Some([d, _]) if k == slots.delta => y[k] - d,
            Some([_, o]) if k == slots.omega => y[k] - o,
            _ => y[k],
        };
    }
    let [j_d, j_q] = match lay.rates {
        Some(ro) => [y[ro + 2 * i], y[ro + 2 * i + 1]],
        None => rates,
    };
    let meas = L::measurements(&Measurements {
        i_d: sg.i_d,
        i_q: sg.i_q,
        j_d,
        j_q,
        p_e: sg.p_e,
        q_e: sg.q_e,
    });
    let [k_delta, k_omega, k_p] = c.k;
    let k = L::gains(&LawGains {
        k_delta,
        k_omega,
        k_p,
        delta_0: c.delta_0,
    });
    let p = L::params(m);
    let mut nd = [0.0; 2];
    L::field_voltage(&x, &meas, &k, &p, &mut nd);
    // Inner reference y_0 instead of P_m (ControllerParams::y_offset).
    nd[0] += c.y_offset;
    let (inv, d_inv, guarded) = guarded_inverse(nd[1]);
    LawValue {
        x,
        meas,
        k,
        p,
        nd,
        inv,
        d_inv,
        guarded,
    }
}

/// One law evaluation: its inputs and `E_f = nd[0] * inv` (`inv` the guarded `1 / nd[1]`).
pub(crate) struct LawValue<L: ControlLaw> {
    pub(crate) x: L::X,
    pub(crate) meas: L::M,
    pub(crate) k: L::K,
    pub(crate) p: L::P,
    pub(crate) nd: [f64; 2],
    pub(crate) inv: f64,
    pub(crate) d_inv: f64,
    pub(crate) guarded: bool,
}

/// Up to this many machines [`network_currents`] sums row by row (in registers);
/// above, column by column (vectorized).
const SMALL_NETWORK: usize = 8;

/// Buffers of [`network_currents`].
struct NetScratch {
    /// `[sin, cos]` of each machine's angle (once per evaluation) and of the infinite
    /// bus's (`sc[n]`, recomputed when its angle, stored in `sc[n + 1][0]`, changes).
    sc: Vec<[f64; 2]>,
    /// Network-frame source phasors `E_j`, `j = 0..=n`.
    ph: Vec<[f64; 2]>,
    /// Network-frame machine currents `I_i = sum_j Y_ij E_j`, real and imaginary parts.
    acc_re: Vec<f64>,
    acc_im: Vec<f64>,
}

impl NetScratch {
    fn new(n: usize) -> Self {
        let mut sc = vec![[0.0, 1.0]; n + 2];
        sc[n + 1] = [f64::NAN, 0.0];
        NetScratch {
            sc,
            ph: vec![[0.0; 2]; n + 1],
            acc_re: vec![0.0; n],
            acc_im: vec![0.0; n],
        }
    }
}

/// Machine-frame currents `I_i = sum_j pair(src_j, delta_i, delta_j)` into `signals`, in
/// the generated phasor form: `E_j = source_phasor(src_j, delta_j)`, the network-frame
/// sum `sum_j Y_ij E_j` as a matrix-vector product, `machine_frame_currents(., delta_i)`
/// (equal to the pair kernels' sum: modelgen checks it). With `trig`, also the pairs'
/// `[sin, cos]` of `delta_i - delta_j` for the pair kernels of the Jacobian and the rates.
#[allow(clippy::too_many_arguments)]
fn network_currents(
    signals: &mut [MachineSignals],
    trig: Option<&mut [[f64; 2]]>,
    ns: &mut NetScratch,
    src: &[[f64; 2]],
    g: &DMatrix<f64>,
    b: &DMatrix<f64>,
    lay: &Layout,
    infinite_bus: [f64; 2],
    y: &[f64],
) {
    let n = lay.n_machines;
    let np1 = n + 1;
    let sc = &mut ns.sc;
    for (j, t) in sc.iter_mut().enumerate().take(n) {
        let (sn, cs) = y[lay.delta(j)].sin_cos();
        *t = [sn, cs];
    }
    if sc[n + 1][0].to_bits() != infinite_bus[1].to_bits() {
        let (sn, cs) = infinite_bus[1].sin_cos();
        sc[n] = [sn, cs];
        sc[n + 1] = [infinite_bus[1], 0.0];
    }
    for j in 0..np1 {
        network::source_phasor(&src[j], &sc[j], &mut ns.ph[j]);
    }
    let gs = g.as_slice();
    let bs = b.as_slice();
    let gr = g.nrows();
    let (are, aim) = (&mut ns.acc_re[..n], &mut ns.acc_im[..n]);
    if n <= SMALL_NETWORK {
        // Few machines: one row at a time, sums in registers (same products and order
        // of summation as the column sweep below).
        for i in 0..n {
            let (mut re, mut im) = (0.0, 0.0);
            for (j, &[vr, vi]) in ns.ph.iter().enumerate() {
                let (gv, bv) = (gs[i + j * gr], bs[i + j * gr]);
                re += gv * vr - bv * vi;
                im += gv * vi + bv * vr;
            }
            are[i] = re;
            aim[i] = im;
        }
    } else {
        // Column sweep over the column-major G and B (vectorizes over i).
        are.fill(0.0);
        aim.fill(0.0);
        for (j, &[vr, vi]) in ns.ph.iter().enumerate() {
            let gc = &gs[j * gr..j * gr + n];
            let bc = &bs[j * gr..j * gr + n];
            for (((re, im), &gv), &bv) in are.iter_mut().zip(aim.iter_mut()).zip(gc).zip(bc) {
                *re += gv * vr - bv * vi;
                *im += gv * vi + bv * vr;
            }
        }
    }
    for (i, sg) in signals.iter_mut().enumerate().take(n) {
        let mut cur = [0.0; 2];
        network::machine_frame_currents(&[are[i], aim[i]], &sc[i], &mut cur);
        sg.i_d = cur[network::machine_frame_currents_i::I_D];
        sg.i_q = cur[network::machine_frame_currents_i::I_Q];
    }
    if let Some(trig) = trig {
        for i in 0..n {
            let [si, ci] = sc[i];
            for (j, t_out) in trig[i * np1..(i + 1) * np1].iter_mut().enumerate() {
                *t_out = if j == i {
                    [0.0, 1.0]
                } else {
                    let [sj, cj] = sc[j];
                    [si * cj - ci * sj, ci * cj + si * sj]
                };
            }
        }
    }
}

/// Derivatives w.r.t. `[delta_i, delta_j]` (2x2 column-major) from those w.r.t.
/// `trig = [sin, cos]` of `delta_i - delta_j`: `d/d delta_i = cos d/d sin - sin d/d cos`,
/// `d/d delta_j = -d/d delta_i`.
fn angle_derivative(d_trig: &[f64; 4], trig: [f64; 2]) -> [f64; 4] {
    let [sn, cs] = trig;
    let a = d_trig[0] * cs - d_trig[2] * sn;
    let b = d_trig[1] * cs - d_trig[3] * sn;
    [a, b, -a, -b]
}

/// `(guarded 1 / den, its derivative, guard active)`; see [`I_Q_GUARD`].
fn guarded_inverse(den: f64) -> (f64, f64, bool) {
    let e = I_Q_GUARD;
    if den.abs() >= e {
        (1.0 / den, -1.0 / (den * den), false)
    } else {
        let e2 = e * e;
        (
            den * (2.0 - den * den / e2) / e2,
            (2.0 - 3.0 * den * den / e2) / e2,
            true,
        )
    }
}

/// `dst[r0 + r, :] += Jx (rows x nxl, column-major) * e_{x0..x0+nxl} + Jn (rows x 2) * d_net[n0..n0+2, :]`
///
/// One pass per row; the terms of each entry are summed in the order
/// `0 + Jx + Jn[:, 0] d_net[n0] + Jn[:, 1] d_net[n0 + 1]` (zero weights skipped).
#[allow(clippy::too_many_arguments)]
fn chain(
    dst: &mut DMatrix<f64>,
    r0: usize,
    rows: usize,
    jx: &[f64],
    nxl: usize,
    x0: usize,
    d_net: &DMatrix<f64>,
    n0: usize,
    jn: &[f64],
) {
    let big_n = dst.ncols();
    let dr = dst.nrows();
    let nr = d_net.nrows();
    let dst = dst.as_mut_slice();
    let d_net = d_net.as_slice();
    for k in 0..big_n {
        let a0 = d_net[n0 + k * nr];
        let a1 = d_net[n0 + 1 + k * nr];
        let col = &mut dst[k * dr + r0..k * dr + r0 + rows];
        let local = (x0..x0 + nxl).contains(&k);
        for (r, d) in col.iter_mut().enumerate() {
            let w0 = jn[r];
            let w1 = jn[r + rows];
            let mut v = 0.0;
            if local {
                v += jx[r + rows * (k - x0)];
            }
            if w0 != 0.0 {
                v += w0 * a0;
            }
            if w1 != 0.0 {
                v += w1 * a1;
            }
            *d += v;
        }
    }
}

impl Plant {
    /// Set each limiter's mode from the law's current value at `y` (no hysteresis):
    /// free inside the limits, on the violated limit outside. Returns whether any changed
    /// ([`FieldLimiters::settle_field_limiters`]).
    pub fn settle_limiters(&mut self, y: &[f64]) -> bool {
        self.settle_field_limiters(y)
    }

    /// Put every free limiter whose law value at `y` lies outside its limits on the
    /// violated limit, unless it is moving back inside (a knife-edge release); returns
    /// whether any changed ([`FieldLimiters::clamp_free_field_limiters`], which says
    /// why and how the event thresholds are armed).
    pub fn clamp_free_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool {
        self.clamp_free_field_limiters(y, alg_rates)
    }

    /// The shortest time in which a free limiter's `E_f` would reach the limit it moves
    /// towards at its present rate ([`FieldLimiters::field_time_to_limit`]).
    pub fn time_to_limit(&self, y: &[f64], alg_rates: &[f64]) -> Option<f64> {
        self.field_time_to_limit(y, alg_rates)
    }

    /// Whether the plant carries control components.
    pub fn has_components(&self) -> bool {
        self.comp.is_some()
    }

    /// At a restart from a consistent `y`: put each component limit in the mode its
    /// values call for and arm its event functions ([`crate::control::Bank::settle`]).
    /// Returns whether a mode changed (then re-solve the algebraic unknowns and call
    /// again).
    pub fn settle_components(&mut self, y: &[f64]) -> bool {
        if self.comp.is_none() {
            return false;
        }
        let mut f = std::mem::take(&mut self.fbuf);
        self.eval_with(y, &mut f, None, false);
        self.fbuf = f;
        let Some(comp) = self.comp.as_deref_mut() else {
            return false;
        };
        let ext = External {
            values: &comp.ext,
            rows: None,
        };
        comp.bank.settle(y, &ext)
    }

    /// Restart the held state of every just-released moving non-windup component limit
    /// from the limit's output ([`crate::control::Bank::apply_resets`]); called before the
    /// consistent solve of each restart.
    pub fn apply_component_resets(&mut self, y: &mut [f64]) {
        if let Some(comp) = self.comp.as_deref_mut() {
            comp.bank.apply_resets(y);
        }
    }

    /// Put every component at rest at the operating point `y` (machine states and
    /// algebraic sources of an equilibrium at the machines' fixed `E_f` and `P_m`):
    /// governors, then stabilizers, then exciters ([`crate::control::init::rest`] with
    /// the signals at `y`; the exciter's output at the machine's `E_f`, the governor's at
    /// its `P_m` on the machine base); writes their unknowns into `y` (kept for
    /// [`Plant::component_rest`]) and sets the setpoints (`v_ref`, `p_ref`). Fails,
    /// naming the machine and component, if a component cannot rest there.
    pub fn init_components(&mut self, y: &mut [f64]) -> Result<(), PlantError> {
        if self.comp.is_none() {
            return Ok(());
        }
        // Outputs at their operating values first (the machine signals do not depend on
        // them, but the residual is then the rest's).
        let e_f_fixed: Vec<f64> = self.control.iter().map(|c| c.e_f_fixed).collect();
        Controls::seed_outputs(&self.layout, &self.machines, &e_f_fixed, y);
        let mut f = std::mem::take(&mut self.fbuf);
        self.eval_with(y, &mut f, None, true);
        self.fbuf = f;
        let Some(mut comp) = self.comp.take() else {
            return Ok(());
        };
        let r = comp.rest_at(&self.layout, &self.machines, &e_f_fixed, y);
        self.comp = Some(comp);
        r
    }

    /// Write the components' rest values (from [`Plant::init_components`]) into `y`;
    /// returns whether the components were initialized (always true without components).
    pub fn component_rest(&self, y: &mut [f64]) -> bool {
        self.comp.as_deref().is_none_or(|c| c.write_rest(y))
    }

    /// The setpoint (`v_ref`, `p_ref`) of machine `machine`'s (0-based) component of
    /// role `role`, if it has one with a setpoint.
    pub fn setpoint(&self, machine: usize, role: dfl_model_api::Role) -> Option<f64> {
        let (inst, sp) = self.component(machine, role)?;
        match inst.signals[sp?] {
            crate::control::SignalSrc::Const(v) => Some(v),
            _ => None,
        }
    }

    /// Change that setpoint (a step in a reference); false if there is none.
    pub fn set_setpoint(&mut self, machine: usize, role: dfl_model_api::Role, value: f64) -> bool {
        let Some(k) = self.component_index(machine, role) else {
            return false;
        };
        let Some(comp) = self.comp.as_deref_mut() else {
            return false;
        };
        let inst = &mut comp.bank.instances[k];
        let Some(sp) = inst.model.setpoint else {
            return false;
        };
        inst.signals[sp] = crate::control::SignalSrc::Const(value);
        true
    }

    /// Index in `y` of the output of machine `machine`'s component of role `role`.
    pub fn component_output(&self, machine: usize, role: dfl_model_api::Role) -> Option<usize> {
        self.component(machine, role).map(|(i, _)| i.output_index())
    }

    /// The component instances (all machines), e.g. to read their limit modes.
    pub fn components(&self) -> &[crate::control::Instance] {
        self.comp.as_deref().map_or(&[], |c| &c.bank.instances[..])
    }

    fn component_index(&self, machine: usize, role: dfl_model_api::Role) -> Option<usize> {
        use dfl_model_api::Role;
        let att = self.comp.as_deref()?.attached.get(machine)?.as_ref()?;
        match role {
            Role::Exciter => att.exciter,
            Role::Governor => att.governor,
            Role::Stabilizer => att.stabilizer,
        }
    }

    fn component(
        &self,
        machine: usize,
        role: dfl_model_api::Role,
    ) -> Option<(&crate::control::Instance, Option<usize>)> {
        let k = self.component_index(machine, role)?;
        let inst = &self.comp.as_deref()?.bank.instances[k];
        Some((inst, inst.model.setpoint))
    }

    /// Switch the limiter of event `index`: the field-voltage limiters' first (2 per
    /// machine: upper, lower limit), then the components' ([`crate::control::Bank::switch`]).
    pub fn switch_limiter(&mut self, index: usize) {
        let nl = self.n_field_events();
        if index >= nl {
            if let Some(comp) = self.comp.as_deref_mut() {
                comp.bank.switch(index - nl);
            }
            return;
        }
        self.switch_field_limiter(index);
    }
}

impl FieldLimiters for Plant {
    fn field_unknowns(&self) -> Option<usize> {
        self.layout.ef
    }
    fn differential_unknowns(&self) -> usize {
        self.layout.n_diff
    }
    fn machines(&self) -> usize {
        self.layout.n_machines
    }
    fn modes(&self) -> &[LimitMode] {
        &self.limiter
    }
    fn modes_mut(&mut self) -> &mut [LimitMode] {
        &mut self.limiter
    }
    fn release_shifts(&self) -> &[f64] {
        &self.release_shift
    }
    fn release_shifts_mut(&mut self) -> &mut [f64] {
        &mut self.release_shift
    }
    fn law_value(&self, i: usize) -> f64 {
        self.signals[i].u_law
    }
    fn field_limits(&self, i: usize) -> (f64, f64) {
        (self.control[i].e_f_min, self.control[i].e_f_max)
    }
    fn limiter_live(&self, i: usize) -> bool {
        self.law_in_loop(i)
    }
    fn evaluate_laws(&mut self, y: &[f64]) {
        self.eval_law_values(y);
    }
}

impl dfl_numerics::radau5::DaeSystem for Plant {
    fn n_events(&self) -> usize {
        self.n_field_events() + self.comp.as_deref().map_or(0, |c| c.bank.n_events())
    }
    /// Limiter events ([`FieldLimiters::field_events`]), then the components'.
    fn event_components(&self, components: &mut [Option<usize>]) {
        self.field_event_components(components);
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        let nl = self.n_field_events();
        if let Some(comp) = self.comp.as_deref() {
            comp.bank.event_directions(&mut dirs[nl..]);
        }
        self.field_event_directions(dirs);
    }
    fn events(
        &mut self,
        _t: f64,
        y: &[f64],
        g: &mut [f64],
    ) -> Result<(), dfl_numerics::radau5::SystemError> {
        if self.comp.is_some() {
            let nl = self.n_field_events();
            let mut f = std::mem::take(&mut self.fbuf);
            self.eval_with(y, &mut f, None, false);
            self.fbuf = f;
            if let Some(comp) = self.comp.as_deref_mut() {
                let ext = External {
                    values: &comp.ext,
                    rows: None,
                };
                comp.bank.events(y, &ext, &mut g[nl..]);
            }
        }
        if self.layout.ef.is_some() && self.any_field_limited() {
            self.eval_law_values(y);
        }
        self.field_events(y, g);
        Ok(())
    }
    fn n(&self) -> usize {
        self.layout.n
    }
    fn n_diff(&self) -> usize {
        self.layout.n_diff
    }
    fn residual(
        &mut self,
        _t: f64,
        y: &[f64],
        f: &mut [f64],
    ) -> Result<(), dfl_numerics::radau5::SystemError> {
        self.eval_with(y, f, None, false);
        Ok(())
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), dfl_numerics::radau5::SystemError> {
        let mut f = std::mem::take(&mut self.fbuf);
        self.eval(y, &mut f, Some(jac));
        self.fbuf = f;
        Ok(())
    }
}
