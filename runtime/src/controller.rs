//! Controller gains: the case's gain table (the seed's by default) or an LQ design from
//! `(Q, R)` on the generated compensated model (4.11), (4.12), (4.16) through the CARE.

use crate::case::{Case, GainDesign};
use anyhow::{Context, Result, bail};
use dfl_generated::lq;
use dfl_numerics::care::solve_care;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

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
        bail!("R = {r}: must be positive and finite");
    }
    if let Some(bad) = q.iter().find(|v| !(**v >= 0.0 && v.is_finite())) {
        bail!("Q diagonal entry {bad}: must be >= 0 and finite");
    }
    let (a, b) = compensated_model(case.omega_0(), m.h_s, m.d_pu, m.t_do_prime_s);
    let qm = DMatrix::from_diagonal(&DVector::from_row_slice(&q));
    let rm = DMatrix::from_element(1, 1, r);
    let sol = solve_care(&a, &b, &qm, &rm)
        .with_context(|| format!("LQ design for machine {}", m.name))?;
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
        .with_context(|| format!("controller.machines has no entry for machine {}", m.name))?;
    match case.controller.design {
        GainDesign::Table => {
            let g = c.gains.with_context(|| {
                format!(
                    "controller.machines[{}].gains missing (design = \"table\")",
                    m.name
                )
            })?;
            Ok([g.k_delta, g.k_omega, g.k_p])
        }
        GainDesign::Lq => {
            let w = c.lq.with_context(|| {
                format!(
                    "controller.machines[{}].lq missing (design = \"lq\")",
                    m.name
                )
            })?;
            Ok(lq_design(case, machine, w.q, w.r)?.k)
        }
    }
}
