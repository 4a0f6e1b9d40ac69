//! Controller gains: the case's gain table (the seed's by default) or an LQ design from
//! `(Q, R)` on the generated compensated model (4.11), (4.12), (4.16) through the CARE.

use crate::case::{Case, GainDesign};
use dfl_generated::lq;
use dfl_numerics::care::{CareError, solve_care};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// Why a machine's gains could not be had.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The case's `[[controller.machines]]` has no entry for the machine.
    #[error("controller.machines has no entry for machine {machine}")]
    NoEntry { machine: String },
    /// `design = "table"` without a gain table for the machine.
    #[error("controller.machines[{machine}].gains missing (design = \"table\")")]
    NoGains { machine: String },
    /// `design = "lq"` without LQ weights for the machine.
    #[error("controller.machines[{machine}].lq missing (design = \"lq\")")]
    NoWeights { machine: String },
    /// An LQ weight out of range.
    #[error("{what} = {value}: {rule}")]
    BadWeight {
        what: &'static str,
        value: f64,
        rule: &'static str,
    },
    /// The CARE of the LQ design has no stabilizing solution or did not converge.
    #[error("LQ design for machine {machine}: {source}")]
    Care {
        machine: String,
        #[source]
        source: CareError,
    },
}

impl ControllerError {
    /// Whether the failure is in the case's data (not in the computation).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ControllerError::Care { .. })
    }
}

/// Result with a [`ControllerError`].
pub type Result<T, E = ControllerError> = std::result::Result<T, E>;

/// The linear DFL-compensated model `(A, B)` of one machine (states `[Δδ, Δω, ΔP_e]`).
pub fn compensated_model(
    omega_0: f64,
    h: f64,
    d: f64,
    t_do_prime: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = [0.0; 9];
    let mut b = [0.0; 3];
    lq::compensated_model(&[omega_0, h, d, t_do_prime], &mut a, &mut b);
    // Generated outputs are column-major.
    (
        DMatrix::from_column_slice(3, 3, &a),
        DMatrix::from_column_slice(3, 1, &b),
    )
}

/// An LQ or table design with its closed-loop eigenvalues.
#[derive(Clone, Debug)]
pub struct Design {
    /// `[k_delta, k_omega, k_p]` of `v = -K x`.
    pub k: [f64; 3],
    /// Eigenvalues of `A - B K`, sorted by real part then imaginary part.
    pub eigenvalues: Vec<Complex64>,
}

fn sorted(mut ev: Vec<Complex64>) -> Vec<Complex64> {
    ev.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    ev
}

/// Closed-loop eigenvalues of machine `k` of `case` under gains `gains`.
pub fn closed_loop(case: &Case, machine: usize, gains: [f64; 3]) -> Vec<Complex64> {
    let m = &case.machines[machine];
    let (a, b) = compensated_model(case.omega_0(), m.h_s, m.d_pu, m.t_do_prime_s);
    let kk = DMatrix::from_row_slice(1, 3, &gains);
    let acl = &a - &b * kk;
    sorted(acl.complex_eigenvalues().iter().copied().collect())
}

/// LQ design for machine `machine`: `Q = diag(q)`, `R = r`.
pub fn lq_design(case: &Case, machine: usize, q: [f64; 3], r: f64) -> Result<Design> {
    let m = &case.machines[machine];
    if !(r > 0.0 && r.is_finite()) {
        return Err(ControllerError::BadWeight {
            what: "R",
            value: r,
            rule: "must be positive and finite",
        });
    }
    if let Some(bad) = q.iter().find(|v| !(**v >= 0.0 && v.is_finite())) {
        return Err(ControllerError::BadWeight {
            what: "Q diagonal entry",
            value: *bad,
            rule: "must be >= 0 and finite",
        });
    }
    let (a, b) = compensated_model(case.omega_0(), m.h_s, m.d_pu, m.t_do_prime_s);
    let qm = DMatrix::from_diagonal(&DVector::from_row_slice(&q));
    let rm = DMatrix::from_element(1, 1, r);
    let sol = solve_care(&a, &b, &qm, &rm).map_err(|source| ControllerError::Care {
        machine: m.name.clone(),
        source,
    })?;
    let k = [sol.k[(0, 0)], sol.k[(0, 1)], sol.k[(0, 2)]];
    Ok(Design {
        k,
        eigenvalues: sorted(sol.closed_loop_eigenvalues.iter().copied().collect()),
    })
}

/// Gains of machine `machine` from the case: the table, or the LQ design from its weights.
pub fn case_gains(case: &Case, _omega_0: f64, machine: usize) -> Result<[f64; 3]> {
    let m = &case.machines[machine];
    let c = case
        .controller
        .machine(&m.name)
        .ok_or_else(|| ControllerError::NoEntry {
            machine: m.name.clone(),
        })?;
    match case.controller.design {
        GainDesign::Table => {
            let g = c.gains.ok_or_else(|| ControllerError::NoGains {
                machine: m.name.clone(),
            })?;
            Ok([g.k_delta, g.k_omega, g.k_p])
        }
        GainDesign::Lq => {
            let w = c.lq.ok_or_else(|| ControllerError::NoWeights {
                machine: m.name.clone(),
            })?;
            Ok(lq_design(case, machine, w.q, w.r)?.k)
        }
    }
}
