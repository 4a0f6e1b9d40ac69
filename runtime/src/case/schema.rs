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
    /// Unique name (imported buses are named by their number, `"7"`).
    pub name: String,
    /// Terminal, HT or infinite.
    pub kind: BusKind,
    /// Nominal voltage, kV (informational; everything is per unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_kv: Option<f64>,
    /// Shunt conductance to ground, p.u. on the system base at 1 p.u. voltage (MATPOWER
    /// `Gs / baseMVA`): it draws `g_shunt_pu |V|²` of active power. Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub g_shunt_pu: f64,
    /// Shunt susceptance to ground, p.u. at 1 p.u. voltage (MATPOWER `Bs / baseMVA`;
    /// positive = capacitive, it injects `b_shunt_pu |V|²` of reactive power). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub b_shunt_pu: f64,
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
    /// In service (default true). An out-of-service line is not part of the network
    /// until an event closes it.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub in_service: bool,
}

/// A two-winding transformer (or phase shifter): a series impedance `r_pu + j x_pu`
/// with total charging `b_shunt_pu` behind an ideal transformer of complex ratio
/// `t = tap_ratio e^{j phase_shift_deg}` on the `from` side (MATPOWER's branch model,
/// `makeYbus`): with `y_s = 1/(r + jx)`,
/// `Y_ff = (y_s + j b/2) / |t|²`, `Y_ft = -y_s / conj(t)`, `Y_tf = -y_s / t`,
/// `Y_tt = y_s + j b/2`. At the defaults (`1`, `0`, `0`) it is the plain series
/// impedance of the seed's step-up transformers.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Transformer {
    /// Unique name.
    pub name: String,
    /// The tap side.
    pub from: String,
    /// The other end (impedance side).
    pub to: String,
    /// Leakage reactance.
    pub x_pu: f64,
    /// Winding resistance (default 0).
    #[serde(default)]
    pub r_pu: f64,
    /// Total charging susceptance (MATPOWER `b`; default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub b_shunt_pu: f64,
    /// Off-nominal turns ratio `|t|` on the `from` side (MATPOWER `ratio`, whose 0
    /// means 1; here it must be positive). Default 1.
    #[serde(default = "one_f64", skip_serializing_if = "is_one")]
    pub tap_ratio: f64,
    /// Phase shift `arg t`, degrees (MATPOWER `angle`; positive: the `from` voltage
    /// leads). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub phase_shift_deg: f64,
    /// In service (default true).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub in_service: bool,
}

/// How a load behaves.
///
/// The ZIP choice of this simulator: in the **load flow** a load is either constant
/// impedance (`impedance`, the seed's and the default) or constant power (`power`, the
/// MATPOWER/PSS/E `Pd`, `Qd`); in the **transient** every load is a constant
/// admittance, a `power` load being converted at its solved pre-disturbance voltage,
/// `y = (P - jQ) / |V_0|²` (it draws exactly `P + jQ` at `V_0`). No constant-current or
/// voltage-dependent part is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadModel {
    /// Constant impedance: `p_pu + j q_pu` drawn at 1 p.u. voltage, the shunt admittance
    /// `p_pu - j q_pu` throughout.
    #[default]
    Impedance,
    /// Constant power `p_pu + j q_pu` in the load flow (a PQ specification), then the
    /// constant admittance that draws it at the solved voltage.
    Power,
}

/// A load. With `model = "impedance"` (the default) it is specified by the power it
/// draws at 1 p.u. voltage and enters the network as the shunt admittance
/// `p_pu - j q_pu`; with `model = "power"` it draws `p_pu + j q_pu` in the load flow
/// and is a constant admittance at the solved voltage in the transient ([`LoadModel`]).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// Optional name for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// Bus it is connected to.
    pub bus: String,
    /// Active power drawn (at 1 p.u. voltage for `impedance`).
    pub p_pu: f64,
    /// Reactive power drawn (positive = inductive).
    pub q_pu: f64,
    /// Constant impedance (default) or constant power in the load flow.
    #[serde(default, skip_serializing_if = "is_default")]
    pub model: LoadModel,
}

/// Machine model (case files, the library and the `--plant` flag; descriptors and
/// dispatch in [`crate::models`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Constant `E'_q` behind `x'_d` (states `delta, omega_dev`).
    Classical,
    /// One-axis flux-decay model, seed (4.1)-(4.4) (states `delta, omega_dev, e_q_prime`).
    OneAxis,
    /// Two-axis model of docs/physics.md (states `delta, omega_dev, e_q_prime, e_d_prime`).
    TwoAxis,
    /// PSS/E GENROU: round rotor, subtransient, saturation of `|psi''|` (states `delta,
    /// omega_dev, e_q_prime, e_d_prime, psi_kd, psi_kq`); source behind `r_a + j x''_d`.
    Genrou,
    /// PSS/E GENSAL: salient pole, subtransient, saturation of `E'_q` (states `delta,
    /// omega_dev, e_q_prime, psi_kd, psi_q_dprime`); source behind `r_a + j x''_d`.
    Gensal,
}

/// A synchronous machine.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    /// Unique name.
    pub name: String,
    /// Its terminal bus (kind `terminal`). Several machines may share a bus: they then
    /// need the same `v_t_pu` at every operating point and share the bus's reactive
    /// power in proportion to their MVA bases (equally when the bases are equal).
    pub bus: String,
    /// Classical, one-axis or two-axis. A machine that gives none of the dynamic data
    /// ([`Machine::DYNAMIC_FIELDS`]: `x_d_pu`, `x_d_prime_pu`, `t_do_prime_s`, `h_s`,
    /// `d_pu`) is a load-flow source only (a PV bus, or the slack): the load flow runs,
    /// the dynamic commands refuse the case ([`super::Case::require_dynamics`]).
    pub model: ModelKind,
    /// Synchronous d-axis reactance `x_d`.
    #[serde(default = "not_given", skip_serializing_if = "is_not_given")]
    pub x_d_pu: f64,
    /// Transient d-axis reactance `x'_d`; the internal EMF sits behind it.
    #[serde(default = "not_given", skip_serializing_if = "is_not_given")]
    pub x_d_prime_pu: f64,
    /// Stator (armature) resistance `r_a` (default 0): the internal EMF sits behind
    /// `r_a + j x'_d` (`V_d = E_d + x'_d I_q - r_a I_d`, `V_q = E_q - x'_d I_d - r_a I_q`,
    /// `dfl_modelgen.models`), and the swing equation's `P_e` is the air-gap power
    /// `P_t + r_a |I|^2`. On the machine's `mva_base` when that is given, like `x'_d`.
    /// Imported from GENCLS `ZSORCE` R and GENROU/GENSAL `RA`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub r_a_pu: f64,
    /// Synchronous q-axis reactance `x_q` (two-axis only; default `x_d`, an assumption).
    #[serde(default)]
    pub x_q_pu: Option<f64>,
    /// Transient q-axis reactance `x'_q` (two-axis only; default `x'_d`, an assumption).
    #[serde(default)]
    pub x_q_prime_pu: Option<f64>,
    /// d-axis open-circuit transient time constant `T'_do`.
    #[serde(default = "not_given", skip_serializing_if = "is_not_given")]
    pub t_do_prime_s: f64,
    /// q-axis open-circuit transient time constant `T'_qo` (two-axis only; default
    /// [`DEFAULT_T_QO_PRIME_S`], an assumption).
    #[serde(default)]
    pub t_qo_prime_s: Option<f64>,
    /// Inertia constant `H`.
    #[serde(default = "not_given", skip_serializing_if = "is_not_given")]
    pub h_s: f64,
    /// Damping `D` of seed (4.2), acting on the speed deviation in rad/s:
    /// `d(omega_dev)/dt = -D/(2H) omega_dev + omega_0/(2H) (P_m - P_e)`.
    #[serde(default = "not_given", skip_serializing_if = "is_not_given")]
    pub d_pu: f64,
    /// Exciter gain `k_e`, `E_f = k_e u_f` (4.9) (default 1).
    #[serde(default = "one_f64")]
    pub k_e: f64,
    /// Subtransient reactance `x''_d` (= `x''_q`; GENROU and GENSAL only, required there):
    /// their source `psi''` sits behind `r_a + j x''_d`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_d_dprime_pu: Option<f64>,
    /// Stator leakage reactance `x_l` (GENROU and GENSAL only, required there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_l_pu: Option<f64>,
    /// d-axis open-circuit subtransient time constant `T''_do` (GENROU, GENSAL).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_do_dprime_s: Option<f64>,
    /// q-axis open-circuit subtransient time constant `T''_qo` (GENROU, GENSAL).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_qo_dprime_s: Option<f64>,
    /// Saturation factor `S(1.0)` of PSS/E's quadratic saturation (GENROU, GENSAL;
    /// default 0: no saturation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub s_1_0: Option<f64>,
    /// Saturation factor `S(1.2)` (GENROU, GENSAL; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub s_1_2: Option<f64>,
    /// d-axis magnetizing reactance `x_ad`, `E_q = x_ad I_f` (4.10); reports only.
    #[serde(default)]
    pub x_ad_pu: Option<f64>,
    /// The machine's own MVA base, when its data (reactances, `H`, `D`) are per unit on
    /// it rather than on the system base (`Case::base_mva`). Converted with
    /// `x_sys = x S_sys / S_mach`, `H_sys = H S_mach / S_sys`, `D_sys = D S_mach / S_sys`
    /// ([`Machine::on_system_base`]). Absent: the data are on the system base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mva_base: Option<f64>,
    /// Upper reactive-power limit of the machine, MVAr (MATPOWER `Qmax`, PSS/E `QT`):
    /// the load flow holds the bus voltage while the bus's machines stay within their
    /// limits and holds `Q` at the limit otherwise ([`crate::loadflow::Options::q_limits`]).
    /// Absent: unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_max_mvar: Option<f64>,
    /// Lower reactive-power limit, MVAr (MATPOWER `Qmin`, PSS/E `QB`). Absent: unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_min_mvar: Option<f64>,
    /// The machine's exciter (`[machines.exciter]`): drives its field voltage `E_fd` when
    /// no law does. Absent: a constant field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exciter: Option<ComponentEntry>,
    /// The machine's governor (`[machines.governor]`): drives its mechanical power `P_m`.
    /// Absent: a constant `P_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub governor: Option<ComponentEntry>,
    /// The machine's stabilizer (`[machines.stabilizer]`): its signal enters the
    /// exciter (an exciter is then required).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stabilizer: Option<ComponentEntry>,
}

/// One control component of a machine in a case file: the library model's name
/// (`model = "esst3a"`, see `docs/models.md`) and its parameters by name, in the order
/// written (`k_a = 200.0`). A parameter left out takes the model's default when it has
/// one. Names and values are checked by [`super::Case::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentEntry {
    /// The model's case-file name (`ieeet1`, `esst3a`, `tgov1`, ...).
    pub model: String,
    /// Parameters as written: `(name, value)`.
    pub params: Vec<(String, f64)>,
}

impl ComponentEntry {
    /// The value written for parameter `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|(n, _)| n == name).map(|p| p.1)
    }
}

impl Serialize for ComponentEntry {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(1 + self.params.len()))?;
        m.serialize_entry("model", &self.model)?;
        for (k, v) in &self.params {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for ComponentEntry {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = ComponentEntry;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table with `model = \"NAME\"` and numeric parameters")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<ComponentEntry, A::Error> {
                let mut model = None;
                let mut params: Vec<(String, f64)> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    if key == "model" {
                        model = Some(map.next_value::<String>()?);
                    } else {
                        let v = map.next_value::<f64>().map_err(|_| {
                            serde::de::Error::custom(format!("parameter `{key}` must be a number"))
                        })?;
                        params.push((key, v));
                    }
                }
                let model = model.ok_or_else(|| serde::de::Error::missing_field("model"))?;
                // In the model's parameter order (names it lacks after, as written), so
                // that a case reads back as it was written.
                if let Some(m) = crate::control::model(&model) {
                    params.sort_by_key(|(k, _)| {
                        m.params
                            .iter()
                            .position(|p| p.name == k.as_str())
                            .unwrap_or(usize::MAX)
                    });
                }
                Ok(ComponentEntry { model, params })
            }
        }
        d.deserialize_map(V)
    }
}

impl Machine {
    /// The dynamic data a machine gives all of, or (a load-flow-only machine) none of.
    pub const DYNAMIC_FIELDS: [&'static str; 5] =
        ["x_d_pu", "x_d_prime_pu", "t_do_prime_s", "h_s", "d_pu"];

    /// The [`Machine::DYNAMIC_FIELDS`] with their values ([`NOT_GIVEN`]: not given).
    pub fn dynamic_data(&self) -> [(&'static str, f64); 5] {
        let f = Self::DYNAMIC_FIELDS;
        [
            (f[0], self.x_d_pu),
            (f[1], self.x_d_prime_pu),
            (f[2], self.t_do_prime_s),
            (f[3], self.h_s),
            (f[4], self.d_pu),
        ]
    }

    /// Whether the machine has dynamic data (any of [`Machine::DYNAMIC_FIELDS`] a number;
    /// validation requires all of them then). Without: a load-flow source only.
    pub fn has_dynamics(&self) -> bool {
        self.dynamic_data().iter().any(|(_, x)| !x.is_nan())
    }

    /// This machine with its data on the system base `system_mva` (and `mva_base`
    /// cleared): reactances times `system_mva / mva_base`, `H` and `D` times
    /// `mva_base / system_mva`. Unchanged when `mva_base` is absent.
    pub fn on_system_base(&self, system_mva: f64) -> Machine {
        let mut m = self.clone();
        if let Some(s_m) = self.mva_base {
            let z = system_mva / s_m;
            m.x_d_pu *= z;
            m.x_d_prime_pu *= z;
            m.r_a_pu *= z;
            m.x_q_pu = m.x_q_pu.map(|x| x * z);
            m.x_q_prime_pu = m.x_q_prime_pu.map(|x| x * z);
            m.x_d_dprime_pu = m.x_d_dprime_pu.map(|x| x * z);
            m.x_l_pu = m.x_l_pu.map(|x| x * z);
            m.x_ad_pu = m.x_ad_pu.map(|x| x * z);
            m.h_s /= z;
            m.d_pu /= z;
            m.mva_base = None;
        }
        m
    }
    /// `x_q`: the given value or the default assumption `x_d`.
    pub fn x_q(&self) -> f64 {
        self.x_q_pu.unwrap_or(self.x_d_pu)
    }
    /// `x'_q`: the given value or the default assumption `x'_d`.
    pub fn x_q_prime(&self) -> f64 {
        self.x_q_prime_pu.unwrap_or(self.x_d_prime_pu)
    }
    /// Whether the model has the subtransient circuits (GENROU, GENSAL), whose data
    /// `x_d_dprime_pu`, `x_l_pu`, `t_do_dprime_s`, `t_qo_dprime_s` are then required.
    pub fn is_subtransient(&self) -> bool {
        matches!(self.model, ModelKind::Genrou | ModelKind::Gensal)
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

/// A slack *machine* (instead of an infinite bus): its terminal bus is the load flow's
/// reference, with `|V| = v_t_pu` of its set point and the angle `angle_deg`; its active
/// power is the load flow's balance (its set point's `p_m_pu` is ignored and replaced
/// by the solved value for the transient). Other machines on the same bus keep their
/// `p_m_pu` (MATPOWER's rule: the first generator at the reference bus takes the
/// balance).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SlackMachine {
    /// The machine.
    pub machine: String,
    /// Voltage angle of its terminal bus (default 0); the source file's convention is
    /// kept (every angle the load flow reports is in this frame).
    #[serde(default)]
    pub angle_deg: f64,
}

/// Set point of one machine at an operating point.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MachineSetpoint {
    /// The machine.
    pub machine: String,
    /// Mechanical power `P_m` (= terminal `P` in the load flow, lossless stator);
    /// ignored for the slack machine ([`SlackMachine`]).
    pub p_m_pu: f64,
    /// Terminal voltage magnitude `|V_t|`.
    pub v_t_pu: f64,
    /// The rotor angle printed in the source, for reports only (not used to initialize).
    #[serde(default)]
    pub delta_deg: Option<f64>,
    /// The machine's reactive power as the source file gives it (MATPOWER `Qg`, PSS/E
    /// `QG`). Machines sharing a bus split the bus's solved `Q` as these say (each its
    /// own, the difference by MVA base); absent on any of them: by MVA base alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_pu: Option<f64>,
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
    /// This machine's lower field-voltage limit, p.u. (default: `controller.e_f_min`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e_f_min: Option<f64>,
    /// This machine's upper field-voltage limit, p.u. (default: `controller.e_f_max`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e_f_max: Option<f64>,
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

    /// Field-voltage limits `[e_f_min, e_f_max]` of machine `name`: its own entry's, else
    /// the controller's defaults.
    pub fn limits(&self, name: &str) -> [f64; 2] {
        let cm = self.machine(name);
        [
            cm.and_then(|c| c.e_f_min).unwrap_or(self.e_f_min),
            cm.and_then(|c| c.e_f_max).unwrap_or(self.e_f_max),
        ]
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
    /// The infinite bus (the slack of the load flow). Exactly one of `infinite_bus` and
    /// `slack` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub infinite_bus: Option<InfiniteBus>,
    /// The slack machine, for a case without an infinite bus.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slack: Option<SlackMachine>,
    /// Named pre-fault operating points.
    pub operating_points: Vec<OperatingPoint>,
    /// Controller data.
    #[serde(default)]
    pub controller: Controller,
    /// Named fault scenarios (a line fault, clearing, optional reclosing).
    #[serde(default)]
    pub faults: Vec<FaultScenario>,
    /// Named disturbances: general timed event lists ([`Event`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub disturbances: Vec<Disturbance>,
    /// Simulation settings.
    #[serde(default)]
    pub simulation: Simulation,
    /// Stability criterion.
    #[serde(default)]
    pub stability: Stability,
}

/// A named disturbance: a list of timed network events, applied in time order (events
/// at the same instant in list order). The legacy [`FaultScenario`] is the special case
/// `line-fault` at `t0`, `open` of the faulted circuit at `t1` (which also removes the
/// fault), `close` at `t2` ([`FaultScenario::events`]).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// Unique name (shared with `faults`: a name is a fault or a disturbance).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The operating point the source pairs with it (informational default).
    #[serde(default)]
    pub operating_point: Option<String>,
    /// The events.
    pub events: Vec<Event>,
}

/// One timed network event. In a case file, an inline table with a `kind`:
/// `{ kind = "bus-fault", t_s = 1.0, bus = "7", r_f_pu = 0.0, x_f_pu = 0.0 }`,
/// `{ kind = "line-fault", t_s = 1.0, line = "7-5", lambda = 0.5 }`,
/// `{ kind = "clear-fault", t_s = 1.1 }`,
/// `{ kind = "open", t_s = 1.1, branches = ["7-5"] }`,
/// `{ kind = "close", t_s = 2.0, branches = ["7-5"] }`,
/// `{ kind = "trip-machine", t_s = 1.5, machine = "G2" }`.
///
/// A branch is named by its line or transformer name; `NAME#k` selects circuit `k` of
/// a multi-circuit line (an exact name match comes first, so imported parallel lines
/// named `"FROM-TO#CKT"` are found as such). A line name alone means all its circuits.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Event {
    /// Three-phase fault from `bus` to ground through `r_f_pu + j x_f_pu` (both 0, the
    /// default: a bolted fault, the bus is grounded).
    BusFault {
        /// Time, s.
        t_s: f64,
        /// The faulted bus.
        bus: String,
        /// Fault resistance (default 0).
        #[serde(default)]
        r_f_pu: f64,
        /// Fault reactance (default 0).
        #[serde(default)]
        x_f_pu: f64,
    },
    /// Three-phase fault on circuit `circuit` of `line` at fraction `lambda` from its
    /// `from` bus, through `r_f_pu + j x_f_pu` (default bolted).
    LineFault {
        /// Time, s.
        t_s: f64,
        /// The line.
        line: String,
        /// 1-based circuit (default 1).
        #[serde(default = "one")]
        circuit: usize,
        /// Location, `0..=1`.
        lambda: f64,
        /// Fault resistance (default 0).
        #[serde(default)]
        r_f_pu: f64,
        /// Fault reactance (default 0).
        #[serde(default)]
        x_f_pu: f64,
    },
    /// Every fault applied so far is removed (the network otherwise unchanged).
    ClearFault {
        /// Time, s.
        t_s: f64,
    },
    /// The branches are opened (taken out of service); a fault on an opened circuit goes
    /// with it.
    Open {
        /// Time, s.
        t_s: f64,
        /// Branch names (see [`Event`]).
        branches: Vec<String>,
    },
    /// The branches are closed (put back into service, healthy).
    Close {
        /// Time, s.
        t_s: f64,
        /// Branch names.
        branches: Vec<String>,
    },
    /// The machine is disconnected from its terminal bus (its current is zero from then
    /// on).
    TripMachine {
        /// Time, s.
        t_s: f64,
        /// The machine.
        machine: String,
    },
}

impl Event {
    /// The event's time, s.
    pub fn t_s(&self) -> f64 {
        match self {
            Event::BusFault { t_s, .. }
            | Event::LineFault { t_s, .. }
            | Event::ClearFault { t_s }
            | Event::Open { t_s, .. }
            | Event::Close { t_s, .. }
            | Event::TripMachine { t_s, .. } => *t_s,
        }
    }
}

impl FaultScenario {
    /// The scenario as a timed event list: the line fault at `t0`, the faulted circuit
    /// opened at `t1` (removing the fault), closed again at `t2` when reclosed.
    pub fn events(&self) -> Vec<Event> {
        let circuit = format!("{}#{}", self.line, self.circuit);
        let mut ev = vec![
            Event::LineFault {
                t_s: self.t0_s,
                line: self.line.clone(),
                circuit: self.circuit,
                lambda: self.lambda,
                r_f_pu: 0.0,
                x_f_pu: 0.0,
            },
            Event::Open {
                t_s: self.t1_s,
                branches: vec![circuit.clone()],
            },
        ];
        if let Some(t2) = self.t2_s {
            ev.push(Event::Close {
                t_s: t2,
                branches: vec![circuit],
            });
        }
        ev
    }
}

/// What a branch name in an event resolves to ([`Case::branch_ref`](crate::case::Case::branch_ref)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BranchRef {
    /// `lines[index]`: all its circuits (`circuit: None`) or one (1-based).
    Line {
        /// Index into `Case::lines`.
        index: usize,
        /// 1-based circuit, or all.
        circuit: Option<usize>,
    },
    /// `transformers[index]`.
    Transformer {
        /// Index into `Case::transformers`.
        index: usize,
    },
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}
fn is_true(b: &bool) -> bool {
    *b
}
fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}
fn one() -> usize {
    1
}
/// A dynamic datum not written in the case file (a load-flow-only machine): a NaN of
/// its own payload, so that validation tells it from a `nan` written in the file.
pub const NOT_GIVEN: f64 = f64::from_bits(0x7ff8_0000_0000_d1f1);

/// Whether `x` is [`NOT_GIVEN`].
pub fn is_not_given_value(x: f64) -> bool {
    x.to_bits() == NOT_GIVEN.to_bits()
}

fn not_given() -> f64 {
    NOT_GIVEN
}
/// Never written: not given, or NaN (no NaN in a written case).
fn is_not_given(x: &f64) -> bool {
    x.is_nan()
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
