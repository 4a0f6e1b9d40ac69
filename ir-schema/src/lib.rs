//! The modelgen IR schema (`docs/ir.md`): one `ir/<group>.json` file per kernel group.
//! Deserialised by `cargo xtask gen` (which validates it and emits Rust) and by the
//! kernel tests (`tests/`, check vectors), from this one definition.

use serde::Deserialize;

/// One `ir/<group>.json` file.
#[derive(Debug, Clone, Deserialize)]
pub struct Group {
    pub group: String,
    #[serde(default)]
    pub doc: String,
    pub functions: Vec<Function>,
    /// What the group describes, when xtask emits a trait impl for it.
    #[serde(default)]
    pub descriptor: Option<Descriptor>,
}

/// A group that is a machine model or a control law (docs/ir.md, "descriptor").
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "trait", rename_all = "snake_case", deny_unknown_fields)]
pub enum Descriptor {
    /// `impl MachineModel for <type_name>`.
    MachineModel {
        type_name: String,
        /// The network source `[e_q, e_d]`: `x.<state>`, `p.<param>`, `y.<output>`
        /// (affine in the states and currents), `s.<output>` (affine in the states alone)
        /// or `0`.
        source: [String; 2],
        /// The `MachineData` field the source sits behind (`r_a + j x`).
        source_reactance: String,
    },
    /// `impl ControlLaw for <type_name>`.
    ControlLaw {
        type_name: String,
        /// Whether the field voltage depends on the current rates `j_d`, `j_q`.
        measures_rates: bool,
    },
    /// `pub static MODEL: ComponentModel` (an exciter, governor or stabilizer).
    Component {
        type_name: String,
        /// `exciter`, `governor` or `stabilizer`.
        role: String,
        /// PSS/E record names the model implements.
        records: Vec<String>,
        /// The output variable: `x.<state>` or `z.<algebraic>`.
        output: String,
        /// The signal solved at initialization (`v_ref`, `p_ref`), if any.
        setpoint: Option<String>,
        params: Vec<ComponentParam>,
        limiters: Vec<ComponentLimiter>,
        #[serde(default)]
        notes: Vec<String>,
    },
}

/// A parameter of a component descriptor.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentParam {
    pub name: String,
    pub doc: String,
    /// 1-based position in the DYR record after `bus 'MODEL' id`.
    pub dyr: Option<usize>,
    /// `positive`, `nonneg`, `nonzero`, `any`, `one_of` or `remote_bus`.
    pub check: String,
    pub unit: String,
    pub default: Option<f64>,
    /// `one_of` only: the allowed values.
    #[serde(default)]
    pub allowed: Option<Vec<f64>>,
    /// `one_of` only: why the other values are refused.
    #[serde(default)]
    pub reason: Option<String>,
}

/// A limit of a component descriptor.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentLimiter {
    pub name: String,
    /// `clip`, `anti_windup`, `anti_windup_moving`, `rate` or `cutoff`.
    pub kind: String,
    /// The variable it acts on (a state or algebraic name).
    pub var: String,
    pub lo: String,
    pub hi: String,
    /// `anti_windup_moving` only: the state held while `var` is on a limit.
    #[serde(default)]
    pub held: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Function {
    pub name: String,
    #[serde(default)]
    pub doc: String,
    #[serde(default)]
    pub equations: Vec<String>,
    #[serde(default)]
    pub jacobian_of: Option<String>,
    pub inputs: Vec<Port>,
    pub outputs: Vec<Port>,
    pub n_work: usize,
    pub algorithm: Vec<Instr>,
    #[serde(default)]
    pub checks: Vec<Check>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Port {
    pub name: String,
    pub rows: usize,
    pub cols: usize,
    #[serde(default)]
    pub doc: String,
    #[serde(default)]
    pub components: Option<Vec<String>>,
    #[serde(default)]
    pub jacobian: Option<JacobianSpec>,
}

impl Port {
    /// Number of entries, `rows * cols`.
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }
}

#[derive(Debug, Clone, Deserialize)]
pub struct JacobianSpec {
    pub of: String,
    pub wrt: String,
}

/// One CasADi instruction. Which fields are present depends on `op`.
#[derive(Debug, Clone, Deserialize)]
pub struct Instr {
    pub op: String,
    #[serde(default)]
    pub out: Option<usize>,
    #[serde(default)]
    pub args: Option<Vec<usize>>,
    #[serde(default)]
    pub value: Option<f64>,
    #[serde(default)]
    pub input: Option<usize>,
    #[serde(default)]
    pub output: Option<usize>,
    #[serde(default)]
    pub nz: Option<usize>,
    #[serde(default)]
    pub arg: Option<usize>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Check {
    pub inputs: Vec<Vec<f64>>,
    pub outputs: Vec<Vec<f64>>,
}
