//! The output table of a run: its columns and the angles' reference.

use super::prepare::coi_weights;
use crate::case::{Case, ModelKind};
use crate::error::{Error, Result};
use crate::init::Equilibrium;

/// Whether the output table has `e_d_prime_*` columns: some machine has that state.
pub(super) fn has_e_d_prime(models: &[ModelKind]) -> bool {
    models
        .iter()
        .any(|m| m.state_names().contains(&"e_d_prime"))
}

/// Column names of the output table for machines on `models`.
pub fn header(models: &[ModelKind]) -> Vec<String> {
    let n = models.len();
    let mut h = vec!["t".to_string()];
    for q in ["delta", "omega", "e_q_prime", "e_f", "p_e", "p_m"] {
        for i in 1..=n {
            h.push(if q == "delta" {
                format!("delta_{i}_deg")
            } else {
                format!("{q}_{i}")
            });
        }
    }
    if has_e_d_prime(models) {
        for i in 1..=n {
            h.push(format!("e_d_prime_{i}"));
        }
    }
    h
}

/// The angle the reported rotor angles are measured from.
#[derive(Clone, Debug)]
pub(super) enum AngleReference {
    /// A fixed angle (the infinite bus), rad.
    Fixed(f64),
    /// Machine `k`'s rotor angle.
    Machine(usize),
    /// The centre of inertia: weights `H_i / sum H` (system base).
    CentreOfInertia(Vec<f64>),
}

impl AngleReference {
    pub(super) fn new(
        case: &Case,
        machine: Option<usize>,
        theta_inf: f64,
    ) -> Result<AngleReference> {
        if let Some(k) = machine {
            if k >= case.machines.len() {
                return Err(Error::BadInput(format!(
                    "angle reference machine {} out of range 1..={}",
                    k + 1,
                    case.machines.len()
                )));
            }
            return Ok(AngleReference::Machine(k));
        }
        if case.infinite_bus.is_some() {
            return Ok(AngleReference::Fixed(theta_inf));
        }
        Ok(AngleReference::CentreOfInertia(coi_weights(case)))
    }

    /// The reference angle (rad) for the rotor angles `deltas` of `y`.
    pub(super) fn of(&self, y: &[f64], deltas: &[usize]) -> f64 {
        match self {
            AngleReference::Fixed(t) => *t,
            AngleReference::Machine(k) => y[deltas[*k]],
            AngleReference::CentreOfInertia(w) => {
                w.iter().zip(deltas).map(|(w, &k)| w * y[k]).sum()
            }
        }
    }

    /// The rotor angles of an equilibrium relative to this reference, degrees.
    pub(super) fn equilibrium_deg(&self, eq: &Equilibrium) -> Vec<f64> {
        let d: Vec<f64> = eq.machines.iter().map(|m| m.delta).collect();
        let idx: Vec<usize> = (0..d.len()).collect();
        let r = self.of(&d, &idx);
        d.iter().map(|x| (x - r).to_degrees()).collect()
    }
}
