//! The machine models and control laws the simulator knows, and the one place where a
//! [`ModelKind`] or a [`Law`] meets its generated descriptor (`dfl_generated`:
//! `impl MachineModel for FluxDecay`, `impl ControlLaw for Proposed`, ...).
//!
//! Adding a machine model: one modelgen function (`modelgen/dfl_modelgen/models.py`),
//! `cargo xtask gen`, a variant of [`ModelKind`] and one arm in [`with_model!`]; a law:
//! one modelgen law, a variant of [`Law`] and one arm in [`with_law!`]; the synthesized
//! law of a new model: one entry in `modelgen/dfl_modelgen/synthesis.py` and one arm.

pub use crate::case::ModelKind;
pub use dfl_model_api::{ControlLaw, MachineData, MachineModel};

/// Excitation control law.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Law {
    /// No DFL law: the case's own exciters, governors and stabilizers (a machine without
    /// an exciter holds `E_f` at its pre-fault value).
    None,
    /// Existing DFL law (4.14)/(4.15).
    Existing,
    /// Alternative DFL law (4.17)/(4.18).
    Alternative,
    /// Proposed (two-axis) DFL law of section 4.3.
    Proposed,
    /// The feedback-linearizing law synthesized from each machine's own model
    /// (`modelgen/dfl_modelgen/synthesis.py`): `T'_do dP_e/dt = -(P_e - P_m) + v` exactly
    /// along the model, with measured current rates, on every model with a field.
    Exact,
}

impl Law {
    /// Name as used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Law::None => "none",
            Law::Existing => "existing",
            Law::Alternative => "alternative",
            Law::Proposed => "proposed",
            Law::Exact => "exact",
        }
    }
    /// All laws, in command-line order.
    pub const ALL: [Law; 5] = [
        Law::None,
        Law::Existing,
        Law::Alternative,
        Law::Proposed,
        Law::Exact,
    ];
    /// The seed's study: no control and the seed's three laws.
    pub const SEED: [Law; 4] = [Law::None, Law::Existing, Law::Alternative, Law::Proposed];
    /// Whether the law measures the current derivatives `j_d`, `j_q` (from its
    /// generated descriptors; the synthesized laws all do).
    pub fn needs_rates(self) -> bool {
        crate::with_law!(self, ModelKind::TwoAxis, L => L::MEASURES_RATES, false)
    }
    /// Whether the law can drive a machine on `model`: every law needs a field input;
    /// the seed's three laws are derived for a source `E'_q` behind `x'_d` (one-axis,
    /// two-axis), the synthesized law for every model with a field.
    pub fn supports(self, model: ModelKind) -> bool {
        match self {
            Law::None => true,
            Law::Exact => model.has_field(),
            _ => model.supports_dfl_laws(),
        }
    }

    /// Why this law cannot control a machine on `model` (`None`: it can): the one rule,
    /// which the front door checks with machine names and the plant keeps as its own
    /// guard.
    pub fn misfit(self, model: ModelKind) -> Option<String> {
        if self == Law::None {
            return None;
        }
        if !model.has_field() {
            return Some(
                "the law needs field dynamics, and the model has no field input (constant E'_q): take a one-axis or two-axis plant".into(),
            );
        }
        if !self.supports(model) {
            return Some(format!(
                "the seed's DFL laws are derived for a source E'_q behind x'_d, and this model's source sits behind {}: take law exact (synthesized from the model itself), law none, or a one-axis or two-axis plant",
                model.source_reactance()
            ));
        }
        None
    }
}

impl ModelKind {
    /// Name as used on the command line and in case files.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Classical => "classical",
            ModelKind::OneAxis => "one-axis",
            ModelKind::TwoAxis => "two-axis",
            ModelKind::Genrou => "genrou",
            ModelKind::Gensal => "gensal",
        }
    }
    /// All models, in command-line order.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::Classical,
        ModelKind::OneAxis,
        ModelKind::TwoAxis,
        ModelKind::Genrou,
        ModelKind::Gensal,
    ];
    /// Number of differential states (from the generated descriptor).
    pub fn n_states(self) -> usize {
        crate::with_model!(self, M => M::N_STATES)
    }
    /// State names in the generated kernels' order.
    pub fn state_names(self) -> &'static [&'static str] {
        crate::with_model!(self, M => M::STATE_NAMES)
    }
    /// Whether the model takes the field voltage `E_f` as input.
    pub fn has_field(self) -> bool {
        crate::with_model!(self, M => M::HAS_FIELD)
    }
    /// The [`MachineData`] field its network source sits behind (`r_a + j x`), from the
    /// generated descriptor: `x_d_prime` or `x_d_dprime`.
    pub fn source_reactance(self) -> &'static str {
        crate::with_model!(self, M => M::SOURCE_REACTANCE)
    }
    /// Whether the DFL laws apply: they are derived with the source `E'_q` behind
    /// `x'_d` (seed chapter 4), so not for a model whose source sits behind another
    /// reactance (GENROU, GENSAL: `psi''` behind `x''_d`).
    pub fn supports_dfl_laws(self) -> bool {
        self.has_field() && self.source_reactance() == "x_d_prime"
    }
}

/// The source reactance of case machine `m` (on its data's base), the field its
/// model's descriptor names ([`ModelKind::source_reactance`]).
pub fn source_reactance(m: &crate::case::Machine) -> f64 {
    let name = m.model.source_reactance();
    // Names checked by xtask against MACHINE_DATA_FIELDS.
    machine_data(m, 0.0, 0.0, 0.0).get(name).unwrap_or(f64::NAN)
}

/// Runs `$body` with the type alias `$m` for the generated descriptor of machine model
/// `$kind`: the only dispatch on [`ModelKind`].
#[macro_export]
macro_rules! with_model {
    ($kind:expr, $m:ident => $body:expr) => {
        match $kind {
            $crate::case::ModelKind::Classical => {
                type $m = ::dfl_generated::classical::Classical;
                $body
            }
            $crate::case::ModelKind::OneAxis => {
                type $m = ::dfl_generated::flux_decay::FluxDecay;
                $body
            }
            $crate::case::ModelKind::TwoAxis => {
                type $m = ::dfl_generated::two_axis::TwoAxis;
                $body
            }
            $crate::case::ModelKind::Genrou => {
                type $m = ::dfl_generated::genrou::Genrou;
                $body
            }
            $crate::case::ModelKind::Gensal => {
                type $m = ::dfl_generated::gensal::Gensal;
                $body
            }
        }
    };
}

/// Runs `$body` with the type alias `$l` for the generated descriptor of law `$law` on a
/// machine of model `$model` (the synthesized law has one per model; the seed's laws
/// one for all), or evaluates `$none` for [`Law::None`] (and for the synthesized law on
/// a model without a field, which no plant builds): the only dispatch on [`Law`].
#[macro_export]
macro_rules! with_law {
    ($law:expr, $model:expr, $l:ident => $body:expr, $none:expr) => {
        match ($law, $model) {
            ($crate::models::Law::None, _) => $none,
            ($crate::models::Law::Existing, _) => {
                type $l = ::dfl_generated::law_existing::Existing;
                $body
            }
            ($crate::models::Law::Alternative, _) => {
                type $l = ::dfl_generated::law_alternative::Alternative;
                $body
            }
            ($crate::models::Law::Proposed, _) => {
                type $l = ::dfl_generated::law_proposed::Proposed;
                $body
            }
            ($crate::models::Law::Exact, $crate::case::ModelKind::OneAxis) => {
                type $l = ::dfl_generated::law_exact_flux_decay::ExactFluxDecay;
                $body
            }
            ($crate::models::Law::Exact, $crate::case::ModelKind::TwoAxis) => {
                type $l = ::dfl_generated::law_exact_two_axis::ExactTwoAxis;
                $body
            }
            ($crate::models::Law::Exact, $crate::case::ModelKind::Genrou) => {
                type $l = ::dfl_generated::law_exact_genrou::ExactGenrou;
                $body
            }
            ($crate::models::Law::Exact, $crate::case::ModelKind::Gensal) => {
                type $l = ::dfl_generated::law_exact_gensal::ExactGensal;
                $body
            }
            ($crate::models::Law::Exact, $crate::case::ModelKind::Classical) => $none,
        }
    };
}

pub use crate::{with_law, with_model};

/// The [`MachineData`] of case machine `m` (the kernels' parameter names), with the
/// system's `omega_0`, the operating point's `p_m` and the classical model's constant
/// `e_q_prime`.
pub fn machine_data(
    m: &crate::case::Machine,
    omega_0: f64,
    p_m: f64,
    e_q_prime: f64,
) -> MachineData {
    MachineData {
        omega_0,
        h: m.h_s,
        d: m.d_pu,
        x_d: m.x_d_pu,
        x_d_prime: m.x_d_prime_pu,
        r_a: m.r_a_pu,
        x_q: m.x_q(),
        x_q_prime: m.x_q_prime(),
        t_do_prime: m.t_do_prime_s,
        t_qo_prime: m.t_qo_prime(),
        k_e: m.k_e,
        p_m,
        e_q_prime,
        // Absent outside GENROU/GENSAL (validation requires them there): NaN, so a
        // model that read one by mistake would show it.
        x_d_dprime: m.x_d_dprime_pu.unwrap_or(f64::NAN),
        x_l: m.x_l_pu.unwrap_or(f64::NAN),
        t_do_dprime: m.t_do_dprime_s.unwrap_or(f64::NAN),
        t_qo_dprime: m.t_qo_dprime_s.unwrap_or(f64::NAN),
        s_1_0: m.s_1_0.unwrap_or(0.0),
        s_1_2: m.s_1_2.unwrap_or(0.0),
    }
}
