//! A failed run in words: the integrator error with the offending unknown named, and,
//! under a law, the machines at the edge of the law's domain.

use crate::case::Case;
use crate::error::Error;
use crate::plant::{LAW_LOOP_EDGE, StudyPlant};

/// An integrator error with the offending unknown named.
pub(super) fn integrator_error<P: StudyPlant>(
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

/// After a failed step under a law: a note naming each machine whose law is at the edge
/// of its domain at `y` (the last accepted point), where the law's own field voltage
/// reaches its measured current rates with a loop factor near zero
/// ([`Plant::law_loop_factors`]), or an empty string.
pub(super) fn law_domain_note<P: StudyPlant>(
    plant: &mut P,
    case: &Case,
    t: f64,
    y: &[f64],
) -> String {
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
