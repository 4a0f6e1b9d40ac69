//! Case files: the power system, its operating points, controller data, fault scenarios
//! and simulation settings, read from TOML.
//!
//! A case is parsed into typed structs with [`Case::from_toml_str`] and checked with
//! [`Case::validate`]; [`Case::load`] (a file) and [`Case::from_toml_str_checked`] (text)
//! do both and locate every problem: validation issues are mapped from their field path
//! (`machines[1].h_s`) to a line through the TOML span API, so a bad value reads
//! `FILE:LINE: machines[1].h_s = -5.1: must be positive and finite (s)`. Unknown keys
//! are errors, with the nearest valid name suggested.
//! The seed's study system (section 4.4) is embedded as [`DEFAULT_CASE`]
//! (`runtime/cases/study.toml`) and available as [`Case::default_study`].
//!
//! Units: per unit on the system base unless a field name carries a unit (`_s`, `_deg`,
//! `_rad_s`, `_hz`).

use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The seed's study system (section 4.4), `runtime/cases/study.toml`.
pub const DEFAULT_CASE: &str = include_str!("../cases/study.toml");

/// Default reading of the two-axis data the seed does not give: `T'_qo` in seconds.
pub const DEFAULT_T_QO_PRIME_S: f64 = 0.5;

/// One problem found in a case: which field, its value, and what is wrong.
///
/// `field` is a path into the case such as `machines[0].h_s` (0-based indices, in file
/// order); `value` is the offending value as written (or as parsed); `span` is a byte
/// range in the source file when known.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// Path of the field, e.g. `lines[2].x_pu`.
    pub field: String,
    /// The offending value, rendered for humans.
    pub value: String,
    /// What is wrong.
    pub message: String,
    /// Byte range in the source text, when known.
    pub span: Option<Range<usize>>,
    /// 1-based line in the source text, when known.
    pub line: Option<usize>,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.message)
    }
}

/// Errors reading, parsing or validating a case.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{}: cannot read case file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML or does not match the case schema (unknown key,
    /// missing field, wrong type).
    #[error("{}: {message}", origin(file))]
    Parse {
        /// The file, if the case came from one.
        file: Option<PathBuf>,
        /// The parser's message (it names the key and usually the line).
        message: String,
        /// Byte range in the source text, when known.
        span: Option<Range<usize>>,
    },
    /// The case parsed but failed validation.
    #[error("{}", invalid_text(file, issues))]
    Invalid {
        /// The file, if the case came from one.
        file: Option<PathBuf>,
        /// All problems found (at least one).
        issues: Vec<Issue>,
    },
    /// A name given by the caller (operating point, fault, machine...) is not in the case.
    #[error("unknown {kind} `{name}` (known: {known})")]
    Unknown {
        /// What was looked up (`operating point`, `fault`, ...).
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names the case has, comma separated.
        known: String,
    },
}

fn origin(file: &Option<PathBuf>) -> String {
    match file {
        Some(p) => p.display().to_string(),
        None => "<case>".to_string(),
    }
}

/// `invalid case FILE (N problems):` then one `FILE:LINE: field = value: message` line
/// per issue (the line is left out when unknown).
fn invalid_text(file: &Option<PathBuf>, issues: &[Issue]) -> String {
    let o = origin(file);
    let n = issues.len();
    let mut s = format!(
        "invalid case {o} ({n} problem{}):",
        if n == 1 { "" } else { "s" }
    );
    for i in issues {
        match i.line {
            Some(l) => s.push_str(&format!("\n  {o}:{l}: {i}")),
            None => s.push_str(&format!("\n  {o}: {i}")),
        }
    }
    s
}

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

/// Machine model (case files, the library and the `--plant` flag; descriptors and
/// dispatch in [`crate::models`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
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

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    it.collect::<Vec<_>>().join(", ")
}

impl Case {
    /// Parses a case from TOML text (no validation; see [`Case::validate`]).
    pub fn from_toml_str(text: &str) -> Result<Case, CaseError> {
        toml::from_str(text).map_err(|e| CaseError::Parse {
            file: None,
            message: with_suggestion(e.message().trim_end()),
            span: e.span(),
        })
    }

    /// Reads, parses and validates a case file. Errors carry the path.
    pub fn load(path: impl AsRef<Path>) -> Result<Case, CaseError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Case::from_toml_str_checked(&text).map_err(|e| match e {
            CaseError::Parse { message, span, .. } => CaseError::Parse {
                file: Some(path.to_path_buf()),
                message,
                span,
            },
            CaseError::Invalid { issues, .. } => CaseError::Invalid {
                file: Some(path.to_path_buf()),
                issues,
            },
            other => other,
        })
    }

    /// Parses and validates a case from TOML text, locating every problem in `text`:
    /// parse errors are prefixed with `line L, column C:`, and each validation
    /// [`Issue`] gets the span and line of its field (of the enclosing table when the
    /// field was left to its default). [`Case::load`] is this plus the file name.
    pub fn from_toml_str_checked(text: &str) -> Result<Case, CaseError> {
        let case = Case::from_toml_str(text).map_err(|e| match e {
            CaseError::Parse {
                file,
                message,
                span,
            } => {
                let message = match &span {
                    Some(s) => {
                        let (line, col) = line_col(text, s.start);
                        located_parse_message(text, line, col, &message)
                    }
                    None => message,
                };
                CaseError::Parse {
                    file,
                    message,
                    span,
                }
            }
            other => other,
        })?;
        case.validate().map_err(|e| match e {
            CaseError::Invalid { file, mut issues } => {
                locate_issues(text, &mut issues);
                CaseError::Invalid { file, issues }
            }
            other => other,
        })?;
        Ok(case)
    }

    /// The seed's study system ([`DEFAULT_CASE`]), parsed and validated.
    pub fn default_study() -> Case {
        let case = Case::from_toml_str(DEFAULT_CASE).expect("embedded study case parses (tested)");
        case.validate()
            .expect("embedded study case is valid (tested)");
        case
    }

    /// Synchronous speed `omega_0` in rad/s.
    pub fn omega_0(&self) -> f64 {
        match (self.omega_0_rad_s, self.frequency_hz) {
            (Some(w), _) => w,
            (None, Some(f)) => 2.0 * std::f64::consts::PI * f,
            (None, None) => f64::NAN,
        }
    }

    /// Index of bus `name`.
    pub fn bus_index(&self, name: &str) -> Option<usize> {
        self.buses.iter().position(|b| b.name == name)
    }

    /// Index of machine `name`.
    pub fn machine_index(&self, name: &str) -> Option<usize> {
        self.machines.iter().position(|m| m.name == name)
    }

    /// Line `name`.
    pub fn line(&self, name: &str) -> Option<&Line> {
        self.lines.iter().find(|l| l.name == name)
    }

    /// Operating point `name`, or [`CaseError::Unknown`].
    pub fn operating_point(&self, name: &str) -> Result<&OperatingPoint, CaseError> {
        self.operating_points
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| CaseError::Unknown {
                kind: "operating point",
                name: name.to_string(),
                known: names(self.operating_points.iter().map(|o| o.name.as_str())),
            })
    }

    /// Fault scenario `name`, or [`CaseError::Unknown`].
    pub fn fault(&self, name: &str) -> Result<&FaultScenario, CaseError> {
        self.faults
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| CaseError::Unknown {
                kind: "fault",
                name: name.to_string(),
                known: names(self.faults.iter().map(|f| f.name.as_str())),
            })
    }

    /// Checks that every name refers to something that exists, names are unique,
    /// parameters are finite and of the right sign, and the pieces fit together (one
    /// infinite bus, machines on terminal buses, every machine in every operating
    /// point...). Returns all problems found, each naming the field and its value.
    pub fn validate(&self) -> Result<(), CaseError> {
        let mut v = Validator::default();
        self.check(&mut v);
        if v.issues.is_empty() {
            Ok(())
        } else {
            Err(CaseError::Invalid {
                file: None,
                issues: v.issues,
            })
        }
    }

    fn check(&self, v: &mut Validator) {
        v.positive("base_mva", self.base_mva);
        match (self.omega_0_rad_s, self.frequency_hz) {
            (None, None) => v.push(
                "omega_0_rad_s",
                "missing",
                "give omega_0_rad_s or frequency_hz",
            ),
            (w, f) => {
                if let Some(w) = w {
                    v.positive("omega_0_rad_s", w);
                }
                if let Some(f) = f {
                    v.positive("frequency_hz", f);
                }
                if let (Some(w), Some(f)) = (w, f) {
                    let w_f = 2.0 * std::f64::consts::PI * f;
                    if w > 0.0 && f > 0.0 && ((w - w_f) / w_f).abs() > 1e-3 {
                        v.push(
                            "omega_0_rad_s",
                            w,
                            format!("disagrees with frequency_hz = {f} (2 pi f = {w_f})"),
                        );
                    }
                }
            }
        }

        // Buses.
        v.unique("buses", self.buses.iter().map(|b| b.name.as_str()));
        let n_inf = self
            .buses
            .iter()
            .filter(|b| b.kind == BusKind::Infinite)
            .count();
        if n_inf != 1 {
            v.push(
                "buses",
                format!("{n_inf} infinite buses"),
                "exactly one bus must have kind = \"infinite\"",
            );
        }

        // Branches.
        let bus_exists = |name: &str| self.bus_index(name).is_some();
        v.unique("lines", self.lines.iter().map(|l| l.name.as_str()));
        for (k, l) in self.lines.iter().enumerate() {
            let p = format!("lines[{k}]");
            v.bus_ref(&format!("{p}.from"), &l.from, bus_exists(&l.from));
            v.bus_ref(&format!("{p}.to"), &l.to, bus_exists(&l.to));
            if l.from == l.to {
                v.push(
                    &format!("{p}.to"),
                    &l.to,
                    "a line must join two different buses",
                );
            }
            v.impedance(&p, l.r_pu, l.x_pu);
            v.finite(&format!("{p}.b_shunt_pu"), l.b_shunt_pu);
            if l.circuits == 0 {
                v.push(&format!("{p}.circuits"), 0, "must be at least 1");
            }
        }
        v.unique(
            "transformers",
            self.transformers.iter().map(|t| t.name.as_str()),
        );
        for (k, t) in self.transformers.iter().enumerate() {
            let p = format!("transformers[{k}]");
            v.bus_ref(&format!("{p}.from"), &t.from, bus_exists(&t.from));
            v.bus_ref(&format!("{p}.to"), &t.to, bus_exists(&t.to));
            if t.from == t.to {
                v.push(
                    &format!("{p}.to"),
                    &t.to,
                    "a transformer must join two different buses",
                );
            }
            v.impedance(&p, t.r_pu, t.x_pu);
        }
        for (k, l) in self.loads.iter().enumerate() {
            let p = format!("loads[{k}]");
            v.bus_ref(&format!("{p}.bus"), &l.bus, bus_exists(&l.bus));
            v.finite(&format!("{p}.p_pu"), l.p_pu);
            v.finite(&format!("{p}.q_pu"), l.q_pu);
        }

        // Machines.
        if self.machines.is_empty() {
            v.push("machines", "[]", "at least one machine is required");
        }
        v.unique("machines", self.machines.iter().map(|m| m.name.as_str()));
        let mut machine_buses = BTreeSet::new();
        for (k, m) in self.machines.iter().enumerate() {
            let p = format!("machines[{k}]");
            match self.bus_index(&m.bus) {
                None => v.bus_ref(&format!("{p}.bus"), &m.bus, false),
                Some(b) if self.buses[b].kind != BusKind::Terminal => v.push(
                    &format!("{p}.bus"),
                    &m.bus,
                    "a machine must sit on a bus of kind \"terminal\"",
                ),
                Some(_) => {}
            }
            if !machine_buses.insert(m.bus.as_str()) {
                v.push(
                    &format!("{p}.bus"),
                    &m.bus,
                    "another machine already sits on this bus (one machine per terminal bus)",
                );
            }
            v.positive(&format!("{p}.x_d_pu"), m.x_d_pu);
            v.positive(&format!("{p}.x_d_prime_pu"), m.x_d_prime_pu);
            v.positive(&format!("{p}.t_do_prime_s"), m.t_do_prime_s);
            v.positive(&format!("{p}.h_s"), m.h_s);
            v.non_negative(&format!("{p}.d_pu"), m.d_pu);
            v.positive(&format!("{p}.k_e"), m.k_e);
            if m.x_d_pu.is_finite() && m.x_d_prime_pu.is_finite() && m.x_d_pu < m.x_d_prime_pu {
                v.push(
                    &format!("{p}.x_d_pu"),
                    m.x_d_pu,
                    format!("must be >= x_d_prime_pu = {}", m.x_d_prime_pu),
                );
            }
            if let Some(x) = m.x_ad_pu {
                v.positive(&format!("{p}.x_ad_pu"), x);
            }
            if let Some(x) = m.x_q_pu {
                v.positive(&format!("{p}.x_q_pu"), x);
            }
            if let Some(x) = m.x_q_prime_pu {
                v.positive(&format!("{p}.x_q_prime_pu"), x);
            }
            if let Some(t) = m.t_qo_prime_s {
                v.positive(&format!("{p}.t_qo_prime_s"), t);
            }
            if m.x_q() < m.x_q_prime() {
                v.push(
                    &format!("{p}.x_q_pu"),
                    m.x_q(),
                    format!("must be >= x'_q = {}", m.x_q_prime()),
                );
            }
        }

        // Infinite bus.
        {
            let ib = &self.infinite_bus;
            match self.bus_index(&ib.bus) {
                None => v.bus_ref("infinite_bus.bus", &ib.bus, false),
                Some(b) if self.buses[b].kind != BusKind::Infinite => v.push(
                    "infinite_bus.bus",
                    &ib.bus,
                    "must be the bus of kind \"infinite\"",
                ),
                Some(_) => {}
            }
            v.positive("infinite_bus.v_pu", ib.v_pu);
            v.finite("infinite_bus.angle_deg", ib.angle_deg);
        }

        // Operating points.
        if self.operating_points.is_empty() {
            v.push(
                "operating_points",
                "[]",
                "at least one operating point is required",
            );
        }
        v.unique(
            "operating_points",
            self.operating_points.iter().map(|o| o.name.as_str()),
        );
        for (k, op) in self.operating_points.iter().enumerate() {
            let p = format!("operating_points[{k}]");
            for (j, s) in op.machines.iter().enumerate() {
                let q = format!("{p}.machines[{j}]");
                if self.machine_index(&s.machine).is_none() {
                    v.push(&format!("{q}.machine"), &s.machine, "no such machine");
                }
                if op.machines[..j].iter().any(|o| o.machine == s.machine) {
                    v.push(&format!("{q}.machine"), &s.machine, "given twice");
                }
                v.finite(&format!("{q}.p_m_pu"), s.p_m_pu);
                v.positive(&format!("{q}.v_t_pu"), s.v_t_pu);
                if let Some(d) = s.delta_deg {
                    v.finite(&format!("{q}.delta_deg"), d);
                }
            }
            for m in &self.machines {
                if op.setpoint(&m.name).is_none() {
                    v.push(
                        &format!("{p}.machines"),
                        &op.name,
                        format!("no set point for machine `{}`", m.name),
                    );
                }
            }
        }

        // Controller.
        let c = &self.controller;
        v.finite("controller.e_f_min", c.e_f_min);
        v.finite("controller.e_f_max", c.e_f_max);
        if !(c.e_f_min < c.e_f_max) {
            v.push(
                "controller.e_f_max",
                c.e_f_max,
                format!("must exceed e_f_min = {} (p.u.)", c.e_f_min),
            );
        }
        for (k, cm) in c.machines.iter().enumerate() {
            let p = format!("controller.machines[{k}]");
            if self.machine_index(&cm.machine).is_none() {
                v.push(&format!("{p}.machine"), &cm.machine, "no such machine");
            }
            if c.machines[..k].iter().any(|o| o.machine == cm.machine) {
                v.push(&format!("{p}.machine"), &cm.machine, "given twice");
            }
            if let Some(g) = &cm.gains {
                v.finite(&format!("{p}.gains.k_delta"), g.k_delta);
                v.finite(&format!("{p}.gains.k_omega"), g.k_omega);
                v.finite(&format!("{p}.gains.k_p"), g.k_p);
            }
            if let Some(lq) = &cm.lq {
                for (i, q) in lq.q.iter().enumerate() {
                    v.non_negative(&format!("{p}.lq.q[{i}]"), *q);
                }
                v.positive(&format!("{p}.lq.r"), lq.r);
            }
        }
        if !c.machines.is_empty() {
            for m in &self.machines {
                let cm = c.machine(&m.name);
                let ok = match c.design {
                    GainDesign::Table => cm.is_some_and(|cm| cm.gains.is_some()),
                    GainDesign::Lq => cm.is_some_and(|cm| cm.lq.is_some()),
                };
                if !ok {
                    let what = match c.design {
                        GainDesign::Table => "gains",
                        GainDesign::Lq => "lq",
                    };
                    v.push(
                        "controller.machines",
                        &m.name,
                        format!("design = {:?} needs `{what}` for this machine", c.design),
                    );
                }
            }
        }

        // Faults.
        v.unique("faults", self.faults.iter().map(|f| f.name.as_str()));
        for (k, f) in self.faults.iter().enumerate() {
            let p = format!("faults[{k}]");
            match self.line(&f.line) {
                None => v.push(&format!("{p}.line"), &f.line, "no such line"),
                Some(l) => {
                    if f.circuit == 0 || f.circuit > l.circuits {
                        v.push(
                            &format!("{p}.circuit"),
                            f.circuit,
                            format!(
                                "line `{}` has circuits 1..={} (1-based)",
                                l.name, l.circuits
                            ),
                        );
                    }
                    let inf = &self.infinite_bus.bus;
                    if (f.lambda == 0.0 && &l.from == inf) || (f.lambda == 1.0 && &l.to == inf) {
                        v.push(
                            &format!("{p}.lambda"),
                            f.lambda,
                            "the fault would ground the infinite bus",
                        );
                    }
                }
            }
            // 0 <= t0 < t1 < t2, lambda in [0, 1] (crate::fault_rules); and every
            // switching before the horizon.
            let t_end = self.simulation.t_end_s;
            let field = |d: crate::fault_rules::FaultDatum| {
                use crate::fault_rules::FaultDatum::*;
                let key = match d {
                    T0 => "t0_s",
                    T1 => "t1_s",
                    T2 => "t2_s",
                    Lambda => "lambda",
                    Horizon => "simulation.t_end_s",
                };
                key.to_string()
            };
            for x in crate::fault_rules::violations(f.t0_s, f.t1_s, f.t2_s, f.lambda, None, field) {
                v.push(&format!("{p}.{}", field(x.datum)), num(x.value), x.rule);
            }
            let (last, last_name) = match f.t2_s {
                Some(t2) => (t2, "t2_s"),
                None => (f.t1_s, "t1_s"),
            };
            if last.is_finite() && t_end.is_finite() && !(last < t_end) {
                v.push(
                    &format!("{p}.{last_name}"),
                    last,
                    format!("must be before the horizon simulation.t_end_s = {t_end} (s)"),
                );
            }
            if let Some(op) = &f.operating_point
                && self.operating_point(op).is_err()
            {
                v.push(
                    &format!("{p}.operating_point"),
                    op,
                    "no such operating point",
                );
            }
        }

        v.positive("simulation.t_end_s", self.simulation.t_end_s);
        v.positive("simulation.out_step_s", self.simulation.out_step_s);
        let (t_end, out_step) = (self.simulation.t_end_s, self.simulation.out_step_s);
        let both_valid = [t_end, out_step].iter().all(|x| x.is_finite() && *x > 0.0);
        if let Some(points) = excess_output_points(t_end, out_step).filter(|_| both_valid) {
            v.push(
                "simulation.out_step_s",
                num(self.simulation.out_step_s),
                format!(
                    "gives {points:.3e} output points over simulation.t_end_s; at most {MAX_OUTPUT_POINTS}"
                ),
            );
        }
        v.positive(
            "stability.max_separation_deg",
            self.stability.max_separation_deg,
        );
    }
}

/// Most output points a simulation records (`t_end_s / out_step_s`).
pub const MAX_OUTPUT_POINTS: usize = 10_000_000;

/// The number of output points `t_end / out_step` when it exceeds [`MAX_OUTPUT_POINTS`]
/// (an overflow to infinity counts), for the case check and the `--tend`/`--out-step` flags.
pub fn excess_output_points(t_end: f64, out_step: f64) -> Option<f64> {
    let points = t_end / out_step;
    (points > MAX_OUTPUT_POINTS as f64).then_some(points)
}

/// `line L, column C: message`, the key of that line when the parser's message does not
/// name it (`duplicate key`, `invalid type: ...`), and the line itself.
fn located_parse_message(text: &str, line: usize, col: usize, message: &str) -> String {
    let src = text
        .lines()
        .nth(line.saturating_sub(1))
        .unwrap_or("")
        .trim_end();
    let key = src
        .split_once('=')
        .map(|(k, _)| k.trim())
        .filter(|k| {
            !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        })
        .filter(|k| !message.contains(&format!("`{k}`")));
    let key_part = match key {
        Some(k) if message == "duplicate key" => format!(" `{k}`"),
        Some(k) => format!(" (key `{k}`)"),
        None => String::new(),
    };
    let shown: String = src.chars().take(120).collect();
    let ellipsis = if src.chars().count() > 120 {
        " ..."
    } else {
        ""
    };
    format!("line {line}, column {col}: {message}{key_part}\n    {line} | {shown}{ellipsis}")
}

/// 1-based line and column (in bytes) of byte offset `pos` in `text`.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..pos.min(text.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    (line, before.len() - start + 1)
}

/// A number as written by a human: plain for ordinary magnitudes, exponent form for
/// very large or very small ones (`1e308`, not 309 digits).
/// A value as the user would write it: plain, or in exponent form when very large or small.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && a.is_finite() && !(1e-5..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// ` (unit)` for a field path, from its name's suffix (`_pu`, `_s`, `_deg`, ...);
/// empty when the name carries no unit.
fn unit_of(field: &str) -> &'static str {
    let last = field.rsplit('.').next().unwrap_or(field);
    let last = last.split('[').next().unwrap_or(last);
    if last.ends_with("_rad_s") {
        " (rad/s)"
    } else if last.ends_with("_s") {
        " (s)"
    } else if last.ends_with("_pu") || last.starts_with("e_f_") {
        " (p.u.)"
    } else if last.ends_with("_deg") {
        " (deg)"
    } else if last.ends_with("_hz") {
        " (Hz)"
    } else if last.ends_with("_mva") {
        " (MVA)"
    } else {
        ""
    }
}

/// Fill in each issue's span and line from its field path, looked up in the TOML
/// document `text`.
fn locate_issues(text: &str, issues: &mut [Issue]) {
    let Ok(doc) = toml::de::DeTable::parse(text) else {
        return;
    };
    for i in issues {
        if let Some(span) = field_span(doc.get_ref(), &i.field) {
            i.line = Some(line_col(text, span.start).0);
            i.span = Some(span);
        }
    }
}

/// Span of the field path `field` (`machines[1].h_s`, `controller.machines[0].lq.q[2]`)
/// in the parsed document: the value's span when the field is written, else the span of
/// the deepest enclosing element that is (e.g. the `[[faults]]` table of a fault whose
/// `t2_s` is missing). `None` when not even the first key is in the file.
fn field_span(root: &toml::de::DeTable<'_>, field: &str) -> Option<Range<usize>> {
    use toml::de::DeValue;
    let mut table = Some(root);
    let mut best: Option<Range<usize>> = None;
    'segments: for seg in field.split('.') {
        let (key, rest) = match seg.find('[') {
            Some(i) => (&seg[..i], &seg[i..]),
            None => (seg, ""),
        };
        let Some(t) = table else { break };
        let Some((_, mut node)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        best = Some(node.span());
        for idx in rest
            .split(['[', ']'])
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>())
        {
            let (Ok(idx), DeValue::Array(a)) = (idx, node.get_ref()) else {
                break 'segments;
            };
            let Some(e) = a.get(idx) else {
                break 'segments;
            };
            node = e;
            best = Some(node.span());
        }
        table = match node.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    best
}

#[derive(Default)]
struct Validator {
    issues: Vec<Issue>,
}

impl Validator {
    fn push(&mut self, field: &str, value: impl fmt::Display, message: impl Into<String>) {
        self.issues.push(Issue {
            field: field.to_string(),
            value: value.to_string(),
            message: message.into(),
            span: None,
            line: None,
        });
    }
    fn finite(&mut self, field: &str, x: f64) {
        if !x.is_finite() {
            self.push(field, num(x), format!("must be finite{}", unit_of(field)));
        }
    }
    fn positive(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.push(
                field,
                num(x),
                format!("must be positive and finite{}", unit_of(field)),
            );
        }
    }
    fn non_negative(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.push(
                field,
                num(x),
                format!("must be non-negative and finite{}", unit_of(field)),
            );
        }
    }
    fn impedance(&mut self, prefix: &str, r: f64, x: f64) {
        self.non_negative(&format!("{prefix}.r_pu"), r);
        self.positive(&format!("{prefix}.x_pu"), x);
    }
    fn bus_ref(&mut self, field: &str, name: &str, exists: bool) {
        if !exists {
            self.push(field, name, "no such bus");
        }
    }
    fn unique<'a>(&mut self, field: &str, names: impl Iterator<Item = &'a str>) {
        let mut seen = BTreeSet::new();
        for (k, n) in names.enumerate() {
            if n.is_empty() {
                self.push(&format!("{field}[{k}].name"), "\"\"", "must not be empty");
            } else if !seen.insert(n) {
                self.push(&format!("{field}[{k}].name"), n, "duplicate name");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_case_parses_and_validates() {
        let c = Case::from_toml_str(DEFAULT_CASE).unwrap();
        c.validate().unwrap();
        assert_eq!(c.machines.len(), 2);
        assert_eq!(c.omega_0(), 314.159);
        assert_eq!(c.line("H1-H2").unwrap().circuits, 2);
        assert_eq!(c.line("H1-H2").unwrap().x_pu, 1.1);
        let op = c.operating_point("II").unwrap();
        assert_eq!(op.setpoint("G2").unwrap().p_m_pu, 0.4);
        assert_eq!(c.controller.e_f_min, -3.0);
        assert_eq!(c.controller.e_f_max, 6.0);
        let g1 = c.controller.machine("G1").unwrap().gains.unwrap();
        assert_eq!(g1.k_p, 55.4999);
        assert_eq!(c.simulation.t_end_s, 5.0);
        assert_eq!(c.stability.max_separation_deg, 180.0);
        // Two-axis defaults: the physics-notes assumption.
        let m = &c.machines[0];
        assert_eq!(m.x_q(), m.x_d_pu);
        assert_eq!(m.x_q_prime(), m.x_d_prime_pu);
        assert_eq!(m.t_qo_prime(), 0.5);
        assert_eq!(c, Case::default_study());
    }

    #[test]
    fn unknown_key_is_a_parse_error() {
        let text = DEFAULT_CASE.replace("h_s = 4.0", "h_s = 4.0\nh_typo = 1.0");
        match Case::from_toml_str(&text) {
            Err(CaseError::Parse { message, span, .. }) => {
                assert!(message.contains("h_typo"), "{message}");
                assert!(span.is_some());
            }
            other => panic!("expected parse error, got {other:?}"),
        }
    }

    #[test]
    fn validation_names_field_and_value() {
        let mut c = Case::default_study();
        c.machines[1].h_s = -5.1;
        c.lines[0].to = "H9".into();
        c.faults[0].lambda = 1.5;
        c.operating_points[0].machines.pop();
        let err = c.validate().unwrap_err();
        let CaseError::Invalid { issues, .. } = &err else {
            panic!("{err}")
        };
        let find = |f: &str| issues.iter().find(|i| i.field == f).cloned();
        let h = find("machines[1].h_s").expect("h_s issue");
        assert_eq!(h.value, "-5.1");
        assert_eq!(find("lines[0].to").unwrap().value, "H9");
        assert_eq!(find("faults[0].lambda").unwrap().value, "1.5");
        assert!(find("operating_points[0].machines").is_some());
        let text = err.to_string();
        assert!(text.contains("machines[1].h_s = -5.1"), "{text}");
    }

    #[test]
    fn fault_grounding_infinite_bus_rejected() {
        let mut c = Case::default_study();
        c.faults[0].line = "H1-INF".into();
        c.faults[0].lambda = 1.0;
        assert!(c.validate().is_err());
    }

    #[test]
    fn load_reports_file_and_line() {
        let dir = std::env::temp_dir().join(format!("dfl-case-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, DEFAULT_CASE.replace("x_pu = 0.53", "x_pu = \"a\"")).unwrap();
        let err = Case::load(&path).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("bad.toml"), "{text}");
        assert!(text.contains("line "), "{text}");
        let good = dir.join("good.toml");
        std::fs::write(&good, DEFAULT_CASE).unwrap();
        assert_eq!(Case::load(&good).unwrap(), Case::default_study());
        std::fs::remove_dir_all(&dir).ok();
        assert!(matches!(
            Case::load(dir.join("missing.toml")),
            Err(CaseError::Io { .. })
        ));
    }

    #[test]
    fn unknown_names() {
        let c = Case::default_study();
        let e = c.operating_point("III").unwrap_err().to_string();
        assert!(e.contains("III") && e.contains("I, II"), "{e}");
        assert!(c.fault("near-h1-0.66").is_ok());
    }
}

/// serde's "unknown field `x`, expected one of `a`, `b`" with the nearest valid name
/// appended as a suggestion (edit distance at most 3).
fn with_suggestion(message: &str) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return message.to_string();
    };
    let Some((field, tail)) = rest.split_once('`') else {
        return message.to_string();
    };
    let candidates: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
    let best = candidates
        .iter()
        .map(|c| (edit_distance(field, c), *c))
        .min_by_key(|(d, c)| (*d, c.len()));
    match best {
        Some((d, c)) if d <= 3 && d < field.len().max(1) => {
            format!("{message} (did you mean `{c}`?)")
        }
        _ => message.to_string(),
    }
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod suggestion_tests {
    use super::*;

    #[test]
    fn unknown_field_gets_the_nearest_name() {
        let text = DEFAULT_CASE.replacen("h_s = 4.0", "hs = 4.0", 1);
        let err = Case::from_toml_str(&text).unwrap_err().to_string();
        assert!(err.contains("unknown field `hs`"), "{err}");
        assert!(err.contains("did you mean `h_s`?"), "{err}");
    }

    #[test]
    fn far_names_get_no_suggestion() {
        assert_eq!(
            with_suggestion("unknown field `zzzzzzzz`, expected `h_s`"),
            "unknown field `zzzzzzzz`, expected `h_s`"
        );
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
