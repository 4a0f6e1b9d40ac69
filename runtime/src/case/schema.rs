//! The case schema: typed structs that a case file deserializes into (serde), with
//! their defaults. Checks are in `validation`, error reporting in `diagnostics`.

use serde::{Deserialize, Serialize};

/// Default reading of the two-axis data the seed does not give: `T'_qo` in seconds.
pub const DEFAULT_T_QO_PRIME_S: f64 = 0.5;

/// Kind of a bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BusKind {
    /// A machine terminal bus (PV in the load flow when a machine sits on it).
    Terminal,
    /// A high-tension network bus (PQ, zero injection apart from constant-impedance loads).
    Ht,
    /// The infinite bus (slack, fixed voltage phasor).
    Infinite,
}

/// A bus (node) of the network.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Bus {
    /// Unique name.
    pub name: String,
    /// Terminal, HT or infinite.
    pub kind: BusKind,
}

/// A transmission line: `circuits` identical parallel circuits, each with the stated
/// series impedance `r_pu + j x_pu` and total charging susceptance `b_shunt_pu` (split
/// half at each end, pi model).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Line {
    /// Unique name (faults refer to it).
    pub name: String,
    /// Bus at the `lambda = 0` end.
    pub from: String,
    /// Bus at the `lambda = 1` end.
    pub to: String,
    /// Series reactance of one circuit.
    pub x_pu: f64,
    /// Series resistance of one circuit (default 0).
    #[serde(default)]
    pub r_pu: f64,
    /// Total charging susceptance of one circuit (default 0).
    #[serde(default)]
    pub b_shunt_pu: f64,
    /// Number of identical parallel circuits (default 1).
    #[serde(default = "one")]
    pub circuits: usize,
}

/// A two-winding transformer at nominal ratio: a series impedance `r_pu + j x_pu`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Transformer {
    /// Unique name.
    pub name: String,
    /// One end.
    pub from: String,
    /// Other end.
    pub to: String,
    /// Leakage reactance.
    pub x_pu: f64,
    /// Winding resistance (default 0).
    #[serde(default)]
    pub r_pu: f64,
}

/// A constant-impedance load, specified by the power it draws at 1 p.u. voltage; it
/// enters the network as the shunt admittance `p_pu - j q_pu`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// Optional name for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// Bus it is connected to.
    pub bus: String,
    /// Active power drawn at 1 p.u. voltage.
    pub p_pu: f64,
    /// Reactive power drawn at 1 p.u. voltage (positive = inductive).
    pub q_pu: f64,
}

/// Machine model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Constant `E'_q` behind `x'_d` (states `delta, omega_dev`).
    Classical,
    /// One-axis flux-decay model, seed (4.1)-(4.4) (states `delta, omega_dev, e_q_prime`).
    OneAxis,
    /// Two-axis model of the physics notes (states `delta, omega_dev, e_q_prime, e_d_prime`).
    TwoAxis,
}

/// A synchronous machine.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    /// Unique name.
    pub name: String,
    /// Its terminal bus (kind `terminal`, one machine per bus).
    pub bus: String,
    /// Classical, one-axis or two-axis.
    pub model: ModelKind,
    /// Synchronous d-axis reactance `x_d`.
    pub x_d_pu: f64,
    /// Transient d-axis reactance `x'_d`; the internal EMF sits behind it.
    pub x_d_prime_pu: f64,
    /// Synchronous q-axis reactance `x_q` (two-axis only; default `x_d`, an assumption).
    #[serde(default)]
    pub x_q_pu: Option<f64>,
    /// Transient q-axis reactance `x'_q` (two-axis only; default `x'_d`, an assumption).
    #[serde(default)]
    pub x_q_prime_pu: Option<f64>,
    /// d-axis open-circuit transient time constant `T'_do`.
    pub t_do_prime_s: f64,
    /// q-axis open-circuit transient time constant `T'_qo` (two-axis only; default
    /// [`DEFAULT_T_QO_PRIME_S`], an assumption).
    #[serde(default)]
    pub t_qo_prime_s: Option<f64>,
    /// Inertia constant `H`.
    pub h_s: f64,
    /// Damping `D` of seed (4.2), acting on the speed deviation in rad/s:
    /// `d(omega_dev)/dt = -D/(2H) omega_dev + omega_0/(2H) (P_m - P_e)`.
    pub d_pu: f64,
    /// Exciter gain `k_e`, `E_f = k_e u_f` (4.9) (default 1).
    #[serde(default = "one_f64")]
    pub k_e: f64,
    /// d-axis magnetizing reactance `x_ad`, `E_q = x_ad I_f` (4.10); reports only.
    #[serde(default)]
    pub x_ad_pu: Option<f64>,
}

impl Machine {
    /// `x_q`: the given value or the default assumption `x_d`.
    pub fn x_q(&self) -> f64 {
        self.x_q_pu.unwrap_or(self.x_d_pu)
    }
    /// `x'_q`: the given value or the default assumption `x'_d`.
    pub fn x_q_prime(&self) -> f64 {
        self.x_q_prime_pu.unwrap_or(self.x_d_prime_pu)
    }
    /// `T'_qo`: the given value or [`DEFAULT_T_QO_PRIME_S`].
    pub fn t_qo_prime(&self) -> f64 {
        self.t_qo_prime_s.unwrap_or(DEFAULT_T_QO_PRIME_S)
    }
}

/// The infinite bus: fixed voltage phasor `v_pu ∠ angle_deg` (its angle is the network
/// frame's reference when 0).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InfiniteBus {
    /// The bus (kind `infinite`).
    pub bus: String,
    /// Voltage magnitude.
    pub v_pu: f64,
    /// Voltage angle (default 0).
    #[serde(default)]
    pub angle_deg: f64,
}

/// Set point of one machine at an operating point.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MachineSetpoint {
    /// The machine.
    pub machine: String,
    /// Mechanical power `P_m` (= terminal `P` in the load flow, lossless stator).
    pub p_m_pu: f64,
    /// Terminal voltage magnitude `|V_t|`.
    pub v_t_pu: f64,
    /// The rotor angle printed in the source, for reports only (not used to initialize).
    #[serde(default)]
    pub delta_deg: Option<f64>,
}

/// A named pre-fault operating point.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// Unique name (`I`, `II`, ...).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// One entry per machine.
    pub machines: Vec<MachineSetpoint>,
}

impl OperatingPoint {
    /// The set point of machine `name`, if given.
    pub fn setpoint(&self, name: &str) -> Option<&MachineSetpoint> {
        self.machines.iter().find(|m| m.machine == name)
    }
}

/// Where the controller gains come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GainDesign {
    /// The per-machine gain table (`gains`), e.g. the seed's.
    #[default]
    Table,
    /// LQ design from the per-machine weights (`lq`).
    Lq,
}

/// Outer-loop gains `v = -(k_delta Δδ + k_omega Δω + k_p Δy)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// `K̂_δ`.
    pub k_delta: f64,
    /// `K̂_ω`.
    pub k_omega: f64,
    /// `K̂_P`.
    pub k_p: f64,
}

/// LQ weights for states `[Δδ, Δω, ΔP_e]`: `Q = diag(q)`, scalar `R = r`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LqWeights {
    /// Diagonal of `Q` (each `>= 0`).
    pub q: [f64; 3],
    /// `R > 0`.
    pub r: f64,
}

/// Controller data of one machine.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerMachine {
    /// The machine.
    pub machine: String,
    /// Gain table entry (required when `design = "table"`).
    #[serde(default)]
    pub gains: Option<Gains>,
    /// LQ weights (required when `design = "lq"`).
    #[serde(default)]
    pub lq: Option<LqWeights>,
}

/// Controller defaults.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Lower field-voltage limit (default -3).
    #[serde(default = "default_e_f_min")]
    pub e_f_min: f64,
    /// Upper field-voltage limit (default 6).
    #[serde(default = "default_e_f_max")]
    pub e_f_max: f64,
    /// Table or LQ (default table).
    #[serde(default)]
    pub design: GainDesign,
    /// Per-machine data.
    #[serde(default)]
    pub machines: Vec<ControllerMachine>,
}

impl Default for Controller {
    fn default() -> Self {
        Controller {
            e_f_min: default_e_f_min(),
            e_f_max: default_e_f_max(),
            design: GainDesign::Table,
            machines: Vec::new(),
        }
    }
}

impl Controller {
    /// Controller data for machine `name`, if given.
    pub fn machine(&self, name: &str) -> Option<&ControllerMachine> {
        self.machines.iter().find(|m| m.machine == name)
    }
}

/// A fault scenario: a bolted three-phase fault on circuit `circuit` of line `line` at
/// fraction `lambda` of its length from the line's `from` bus, at `t0_s`; the circuit
/// is opened at `t1_s`; if `t2_s` is given it is reclosed healthy then (sequence I),
/// otherwise it stays open (sequence II).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultScenario {
    /// Unique name.
    pub name: String,
    /// Free text (e.g. the seed figure).
    #[serde(default)]
    pub description: String,
    /// The operating point the source pairs with this scenario (informational default).
    #[serde(default)]
    pub operating_point: Option<String>,
    /// The faulted line.
    pub line: String,
    /// Which circuit of the line, 1-based (default 1).
    #[serde(default = "one")]
    pub circuit: usize,
    /// Fault location as a fraction of the circuit length from `from` (0..=1).
    pub lambda: f64,
    /// Fault inception time.
    pub t0_s: f64,
    /// Time the faulted circuit is opened.
    pub t1_s: f64,
    /// Reclosing time (sequence I); absent for a permanent fault (sequence II).
    #[serde(default)]
    pub t2_s: Option<f64>,
}

/// Simulation settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Horizon from t = 0 (default 5 s).
    #[serde(default = "default_t_end")]
    pub t_end_s: f64,
    /// Output sampling step (default 0.01 s).
    #[serde(default = "default_out_step")]
    pub out_step_s: f64,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            t_end_s: default_t_end(),
            out_step_s: default_out_step(),
        }
    }
}

/// Stability criterion: unstable when the largest rotor-angle separation passes
/// `max_separation_deg` within the horizon.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Stability {
    /// Threshold (default 180°).
    #[serde(default = "default_max_sep")]
    pub max_separation_deg: f64,
    /// Whether the infinite bus angle takes part in the separation (default true).
    #[serde(default = "yes")]
    pub include_infinite_bus: bool,
}

impl Default for Stability {
    fn default() -> Self {
        Stability {
            max_separation_deg: default_max_sep(),
            include_infinite_bus: true,
        }
    }
}

/// A complete case.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Case name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// System power base, MVA (informational; everything is per unit). Default 100.
    #[serde(default = "default_base_mva")]
    pub base_mva: f64,
    /// Nominal frequency; `omega_0 = 2 pi f` unless `omega_0_rad_s` is given.
    #[serde(default)]
    pub frequency_hz: Option<f64>,
    /// Synchronous speed `omega_0`; takes precedence over `frequency_hz` (they must
    /// agree to 0.1 % when both are given).
    #[serde(default)]
    pub omega_0_rad_s: Option<f64>,
    /// Buses.
    pub buses: Vec<Bus>,
    /// Lines.
    #[serde(default)]
    pub lines: Vec<Line>,
    /// Transformers.
    #[serde(default)]
    pub transformers: Vec<Transformer>,
    /// Constant-impedance loads.
    #[serde(default)]
    pub loads: Vec<Load>,
    /// Machines.
    pub machines: Vec<Machine>,
    /// The infinite bus.
    pub infinite_bus: InfiniteBus,
    /// Named pre-fault operating points.
    pub operating_points: Vec<OperatingPoint>,
    /// Controller data.
    #[serde(default)]
    pub controller: Controller,
    /// Named fault scenarios.
    #[serde(default)]
    pub faults: Vec<FaultScenario>,
    /// Simulation settings.
    #[serde(default)]
    pub simulation: Simulation,
    /// Stability criterion.
    #[serde(default)]
    pub stability: Stability,
}

fn one() -> usize {
    1
}
fn one_f64() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_e_f_min() -> f64 {
    -3.0
}
fn default_e_f_max() -> f64 {
    6.0
}
fn default_t_end() -> f64 {
    5.0
}
fn default_out_step() -> f64 {
    0.01
}
fn default_max_sep() -> f64 {
    180.0
}
fn default_base_mva() -> f64 {
    100.0
}
