//! The interface between the generated model descriptors (`dfl-generated`, emitted by
//! `cargo xtask gen`) and the simulator (`dfl-runtime`).
//!
//! A machine model or a control law is declared once, in modelgen; `cargo xtask gen`
//! emits `impl MachineModel for FluxDecay` (and `TwoAxis`, `Classical`) and
//! `impl ControlLaw for Proposed` (and `Existing`, `Alternative`) from its IR. The
//! parameters of every generated kernel are filled from [`MachineData`],
//! [`LawGains`] and [`Measurements`] **by name**: xtask checks each kernel parameter
//! name against [`MACHINE_DATA_FIELDS`], [`LAW_GAIN_FIELDS`], [`MEASUREMENT_FIELDS`] and
//! [`STEADY_STATE_FIELDS`] and refuses to generate on a mismatch.
//!
//! Array types are associated types (`[f64; N]`) so generic code stays allocation-free
//! and monomorphized.

pub mod component;
pub use component::{
    ComponentModel, ComponentParam, LimitKind, Limiter, ParamCheck, Role, VarRef,
};

/// A fixed-size `f64` buffer (`[f64; N]`).
pub trait Buf: Copy + Default + AsRef<[f64]> + AsMut<[f64]> {}
impl<const N: usize> Buf for [f64; N] where [f64; N]: Default {}

/// Data of one machine, named as the modelgen kernel parameters (per unit on the
/// system base, seconds, rad/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MachineData {
    /// Synchronous speed `omega_0` (rad/s).
    pub omega_0: f64,
    /// Inertia constant `H` (s).
    pub h: f64,
    /// Damping `D` of seed (4.2), on the speed deviation.
    pub d: f64,
    /// `x_d`.
    pub x_d: f64,
    /// `x'_d`.
    pub x_d_prime: f64,
    /// `x_q`.
    pub x_q: f64,
    /// `x'_q`.
    pub x_q_prime: f64,
    /// Stator (armature) resistance `r_a`: the source sits behind `r_a + j x'_d`.
    pub r_a: f64,
    /// `T'_do` (s).
    pub t_do_prime: f64,
    /// `T'_qo` (s).
    pub t_qo_prime: f64,
    /// Exciter gain `k_e` of (4.9).
    pub k_e: f64,
    /// Mechanical power `P_m`.
    pub p_m: f64,
    /// Constant `E'_q` of the classical model (from the initial load flow).
    pub e_q_prime: f64,
}

/// Field names of [`MachineData`], the names a machine kernel parameter may have.
pub const MACHINE_DATA_FIELDS: &[&str] = &[
    "omega_0",
    "h",
    "d",
    "x_d",
    "x_d_prime",
    "x_q",
    "x_q_prime",
    "r_a",
    "t_do_prime",
    "t_qo_prime",
    "k_e",
    "p_m",
    "e_q_prime",
];

/// Outer-loop gains and target of a law, `v = -k_delta (delta - delta_0) - k_omega
/// omega_dev - k_p (p_e - p_m)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LawGains {
    /// `k_delta`.
    pub k_delta: f64,
    /// `k_omega`.
    pub k_omega: f64,
    /// `k_p`.
    pub k_p: f64,
    /// Target rotor angle `delta_0` (rad).
    pub delta_0: f64,
}

/// Field names of [`LawGains`].
pub const LAW_GAIN_FIELDS: &[&str] = &["k_delta", "k_omega", "k_p", "delta_0"];

/// What a law measures at its machine.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    /// d-axis current.
    pub i_d: f64,
    /// q-axis current.
    pub i_q: f64,
    /// `dI_d/dt`.
    pub j_d: f64,
    /// `dI_q/dt`.
    pub j_q: f64,
    /// Electrical power.
    pub p_e: f64,
    /// Reactive power.
    pub q_e: f64,
}

/// Field names of [`Measurements`].
pub const MEASUREMENT_FIELDS: &[&str] = &["i_d", "i_q", "j_d", "j_q", "p_e", "q_e"];

/// Where a measurement of a law comes from in the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementSource {
    /// Network current, component 0 (`i_d`) or 1 (`i_q`).
    Current(usize),
    /// Current rate, component 0 (`j_d`) or 1 (`j_q`).
    Rate(usize),
    /// The machine's output `p_e` ([`MachineModel::P_E`]).
    ActivePower,
    /// The machine's output `q_e` ([`MachineModel::Q_E`]).
    ReactivePower,
}

impl MeasurementSource {
    /// The source of measurement `name` (one of [`MEASUREMENT_FIELDS`]).
    pub fn of(name: &str) -> Option<MeasurementSource> {
        Some(match name {
            "i_d" => MeasurementSource::Current(0),
            "i_q" => MeasurementSource::Current(1),
            "j_d" => MeasurementSource::Rate(0),
            "j_q" => MeasurementSource::Rate(1),
            "p_e" => MeasurementSource::ActivePower,
            "q_e" => MeasurementSource::ReactivePower,
            _ => return None,
        })
    }
}

impl MachineData {
    /// The field named `name` (one of [`MACHINE_DATA_FIELDS`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "omega_0" => self.omega_0,
            "h" => self.h,
            "d" => self.d,
            "x_d" => self.x_d,
            "x_d_prime" => self.x_d_prime,
            "x_q" => self.x_q,
            "x_q_prime" => self.x_q_prime,
            "r_a" => self.r_a,
            "t_do_prime" => self.t_do_prime,
            "t_qo_prime" => self.t_qo_prime,
            "k_e" => self.k_e,
            "p_m" => self.p_m,
            "e_q_prime" => self.e_q_prime,
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_declared_name_resolves() {
        let d = MachineData::default();
        for f in MACHINE_DATA_FIELDS {
            assert!(d.get(f).is_some(), "MachineData::get({f})");
        }
        assert!(d.get("x_dd").is_none());
        for f in MEASUREMENT_FIELDS {
            assert!(
                MeasurementSource::of(f).is_some(),
                "MeasurementSource::of({f})"
            );
        }
    }
}

/// Steady state of a machine delivering terminal current `i_t` at terminal voltage
/// `v_t` (both network frame), besides the state vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SteadyState {
    /// q-axis EMF behind `x'_d` (a state, or the classical model's constant).
    pub e_q_prime: f64,
    /// d-axis transient EMF `E'_d` (0 unless the model has it).
    pub e_d_prime: f64,
    /// d-axis EMF behind `x'_d` that the network sees.
    pub e_d_source: f64,
    /// EMF behind `x_d`.
    pub e_q: f64,
    /// Field voltage holding the steady state.
    pub e_f: f64,
    /// Machine-frame current, d axis.
    pub i_d: f64,
    /// Machine-frame current, q axis.
    pub i_q: f64,
    /// Machine-frame terminal voltage, d axis.
    pub v_d: f64,
    /// Machine-frame terminal voltage, q axis.
    pub v_q: f64,
    /// Electrical power at the source behind `x'_d`.
    pub p_e: f64,
    /// Reactive power at the source behind `x'_d`.
    pub q_e: f64,
}

/// Field names of [`SteadyState`], the components of a `steady_state` kernel's `aux`.
pub const STEADY_STATE_FIELDS: &[&str] = &[
    "e_q_prime",
    "e_d_prime",
    "e_d_source",
    "e_q",
    "e_f",
    "i_d",
    "i_q",
    "v_d",
    "v_q",
    "p_e",
    "q_e",
];

/// One component of the source `[e_q, e_d]` behind `x'_d` that a machine presents to
/// the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Zero.
    Zero,
    /// The state of this index.
    State(usize),
    /// The [`MachineData`] field of this name (constant).
    Data(&'static str),
    /// The output of this index; it depends on the network currents, so the plant
    /// carries it as an algebraic unknown.
    Output(usize),
}

/// A machine model: states, parameters and kernels (generated; see `docs/ir.md`).
///
/// Kernels are the generated functions of the model's group; matrices are column-major.
pub trait MachineModel {
    /// The modelgen group.
    const GROUP: &'static str;
    /// State names, in state order.
    const STATE_NAMES: &'static [&'static str];
    /// Output names, in output order.
    const OUTPUT_NAMES: &'static [&'static str];
    /// Whether the model takes the field voltage `E_f` as input.
    const HAS_FIELD: bool;
    /// The source `[e_q, e_d]` behind `x'_d` seen by the network.
    const SOURCE: [Source; 2];
    /// Index of the rotor angle `delta` (rad) among the states.
    const DELTA: usize;
    /// Index of the speed deviation `omega_dev` (rad/s) among the states.
    const OMEGA_DEV: usize;
    /// Index of the electrical power `p_e` among the outputs.
    const P_E: usize;
    /// Index of the reactive power `q_e` among the outputs.
    const Q_E: usize;
    /// State vector.
    type X: Buf;
    /// Parameters of `rhs`, `outputs` and their Jacobians.
    type P: Buf;
    /// Outputs.
    type Y: Buf;
    /// `d dx / d x`.
    type DxDx: Buf;
    /// `d dx / d net`.
    type DxDnet: Buf;
    /// `d y / d x`.
    type DyDx: Buf;
    /// `d y / d net`.
    type DyDnet: Buf;
    /// Number of states.
    const N_STATES: usize = Self::STATE_NAMES.len();
    /// Number of outputs.
    const N_OUTPUTS: usize = Self::OUTPUT_NAMES.len();
    /// The parameter vector from the machine's data, by name.
    fn params(data: &MachineData) -> Self::P;
    /// State derivative; `e_f` is ignored without [`MachineModel::HAS_FIELD`].
    fn rhs(x: &Self::X, e_f: f64, net: &[f64; 2], p: &Self::P, dx: &mut Self::X);
    /// Jacobians of [`MachineModel::rhs`] (`d_dx_d_u` is zero without a field input).
    fn rhs_jacobian(
        x: &Self::X,
        e_f: f64,
        net: &[f64; 2],
        p: &Self::P,
        d_dx_d_x: &mut Self::DxDx,
        d_dx_d_u: &mut Self::X,
        d_dx_d_net: &mut Self::DxDnet,
    );
    /// Electrical outputs.
    fn outputs(x: &Self::X, net: &[f64; 2], p: &Self::P, y: &mut Self::Y);
    /// Jacobians of [`MachineModel::outputs`].
    fn outputs_jacobian(
        x: &Self::X,
        net: &[f64; 2],
        p: &Self::P,
        d_y_d_x: &mut Self::DyDx,
        d_y_d_net: &mut Self::DyDnet,
    );
    /// Steady state at terminal voltage `v_t` and current `i_t` (network frame,
    /// `[re, im]`): the state vector and the quantities of [`SteadyState`].
    fn steady_state(data: &MachineData, v_t: &[f64; 2], i_t: &[f64; 2]) -> (Self::X, SteadyState);
}

/// An excitation control law `E_f = num / den` (generated; see `docs/ir.md`).
pub trait ControlLaw {
    /// The modelgen group.
    const GROUP: &'static str;
    /// Names of the machine states the law reads, in the order of its `x` input.
    const STATE_NAMES: &'static [&'static str];
    /// Names of the measurements, in the order of its `meas` input.
    const MEASUREMENT_NAMES: &'static [&'static str];
    /// Whether `E_f` depends on the current rates `j_d`, `j_q`.
    const MEASURES_RATES: bool;
    /// The law's state input.
    type X: Buf;
    /// The law's measurement input.
    type M: Buf;
    /// Parameters.
    type P: Buf;
    /// Gains and target.
    type K: Buf;
    /// `d [num, den] / d x`.
    type DfDx: Buf;
    /// `d [num, den] / d meas`.
    type DfDm: Buf;
    /// Parameters from the machine's data, by name.
    fn params(data: &MachineData) -> Self::P;
    /// Gains from [`LawGains`], by name.
    fn gains(g: &LawGains) -> Self::K;
    /// Measurements from [`Measurements`], by name.
    fn measurements(m: &Measurements) -> Self::M;
    /// Unlimited field voltage as `[num, den]`.
    fn field_voltage(x: &Self::X, meas: &Self::M, k: &Self::K, p: &Self::P, e_f: &mut [f64; 2]);
    /// Jacobians of [`ControlLaw::field_voltage`].
    fn field_voltage_jacobian(
        x: &Self::X,
        meas: &Self::M,
        k: &Self::K,
        p: &Self::P,
        d_e_f_d_x: &mut Self::DfDx,
        d_e_f_d_meas: &mut Self::DfDm,
    );
}
