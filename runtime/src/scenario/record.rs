//! The output table of a run: its columns and the angles' reference.

use super::prepare::coi_weights;
use crate::case::{Case, ModelKind};
use crate::error::{Error, Result};
use crate::init::Equilibrium;
use crate::models::Law;
use crate::plant::StudyPlant;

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

/// The output table of a run as it is recorded: the columns ([`header`], then the
/// control components' unknowns when asked for), the rows, and the samples at which a
/// law's `E_f` sat on a limit.
pub(super) struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// Output samples at which some machine's `E_f` sat on a limit (under a law).
    pub limited_samples: usize,
    /// Unknowns of the rotor angles, per machine.
    deltas: Vec<usize>,
    /// `E'_q` per machine: its state, or `None` for the classical model's constant.
    e_q_cols: Vec<Option<usize>>,
    /// `E'_d` per machine (its state, 0 for a model without it) when some model has it.
    e_d_cols: Option<Vec<Option<usize>>>,
    /// The control components' unknowns recorded (`--states all`).
    comp_cols: Vec<usize>,
    /// Residual scratch of the signal evaluation.
    fbuf: Vec<f64>,
}

impl Table {
    /// An empty table for `plant`, with room for `points` rows; with the control
    /// components' unknowns as columns when `components` is set.
    pub fn new<P: StudyPlant>(plant: &P, components: bool, points: usize) -> Table {
        let lay = plant.layout();
        let n = lay.n_machines;
        let mut header = header(plant.models());
        let comp_cols: Vec<usize> = if components {
            (lay.n_machine_states..lay.n_diff)
                .chain(lay.components_alg..lay.n)
                .collect()
        } else {
            Vec::new()
        };
        header.extend(comp_cols.iter().map(|&k| plant.unknown_name(k)));
        Table {
            header,
            rows: Vec::with_capacity(points),
            limited_samples: 0,
            deltas: (0..n).map(|i| lay.delta(i)).collect(),
            e_q_cols: (0..n).map(|i| lay.state(i, "e_q_prime")).collect(),
            e_d_cols: has_e_d_prime(plant.models())
                .then(|| (0..n).map(|i| lay.state(i, "e_d_prime")).collect()),
            comp_cols,
            fbuf: vec![0.0; plant.n()],
        }
    }

    /// Append the rows of the output points `times` with unknowns `ys` (flat, stride
    /// `plant.n()`): the plant's signals are evaluated at each.
    pub fn push<P: StudyPlant>(
        &mut self,
        plant: &mut P,
        reference: &AngleReference,
        times: &[f64],
        ys: &[f64],
    ) {
        let n = self.deltas.len();
        let stride = plant.n();
        for (t, yy) in times.iter().zip(ys.chunks_exact(stride)) {
            plant.eval_signals(yy, &mut self.fbuf);
            let mut row = Vec::with_capacity(self.header.len());
            row.push(*t);
            let r = reference.of(yy, &self.deltas);
            row.extend(self.deltas.iter().map(|&k| (yy[k] - r).to_degrees()));
            let lay = plant.layout();
            for i in 0..n {
                row.push(plant.omega_0() + yy[lay.omega(i)]);
            }
            for (i, col) in self.e_q_cols.iter().enumerate() {
                row.push(col.map_or(plant.e_q_const(i), |k| yy[k]));
            }
            row.extend(plant.signals()[..n].iter().map(|s| s.e_f));
            row.extend(plant.signals()[..n].iter().map(|s| s.p_e));
            for i in 0..n {
                row.push(plant.p_m_at(i, yy));
            }
            if let Some(cols) = &self.e_d_cols {
                row.extend(cols.iter().map(|col| col.map_or(0.0, |k| yy[k])));
            }
            row.extend(self.comp_cols.iter().map(|&k| yy[k]));
            if plant.law() != Law::None && plant.signals().iter().any(|s| s.limited) {
                self.limited_samples += 1;
            }
            self.rows.push(row);
        }
    }
}
