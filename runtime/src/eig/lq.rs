//! The DFL promise checked at the linearization: on the one-axis plant the laws make each
//! machine's output coordinates `z_i = [δ_i - δ_0i, Δω_i, P_e,i - P_m,i]` follow the LQ
//! design's linear model (4.11), (4.12), (4.16) under `v_i = -K_i z_i`,
//!
//! `z_i' = (A_i - B_i K_i) z_i + e_3 R_i`,
//!
//! exactly for the alternative law (4.18) (`R_i = 0`) and up to the uncancelled
//! interconnection `R_i` of (4.13) for the existing law (4.15):
//! `R_i = Δω_i Q_e,i + E'_qi dI_q,i/dt = E'_qi (dI_q,i/dt + I_d,i Δω_i)`, the part of
//! `dI_q,i/dt` its own-frame rule `-(Q_e/E'_q) Δω` drops. Per node `j` of the reduced
//! network (pair kernels of `generated/src/network.rs`), `R_i` has a flux term
//! `E'_qi ∂j_q,ij/∂E'_qj' dE'_qj/dt` (the self term `G_ii` for `j = i`) and a speed term
//! `E'_qi (∂j_q,ij/∂ω_i + I_d,ij) Δω_i + E'_qi ∂j_q,ij/∂ω_j Δω_j` (the self term
//! `-B_ii E'_qi^2 Δω_i` for `j = i`).
//!
//! Here the plant's state matrix `A_x` (from [`super::analyze`]) is mapped to these
//! coordinates with `T = ∂z/∂x` (generated output and pair-current Jacobians):
//! `A_z = T A_x T^{-1}`, compared with `blockdiag(A_i - B_i K_i) + E_R` (`E_R`: the
//! linearized residual terms, `P_e` rows), and each eigenvalue of the closed loop is
//! paired with one of the LQ design's (smallest total distance). The largest shift is
//! attributed to the residual term that alone (`blockdiag(A_i - B_i K_i) + E_t`) moves that
//! mode the most; the shift with every term but that one is reported next to it.

use super::{Analysis, EigError, eigen, match_eigenvalues};
use crate::case::ModelKind;
use crate::controller;
use crate::models::Law;
use dfl_generated::{flux_decay, network};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// One computed eigenvalue paired with its LQ prediction.
#[derive(Clone, Debug)]
pub struct ModeShift {
    pub computed: Complex64,
    pub predicted: Complex64,
    /// `|computed - predicted|`.
    pub shift: f64,
}

/// One uncancelled term of the existing law's residual and its effect on the most
/// shifted mode.
#[derive(Clone, Debug)]
pub struct TermShift {
    /// E.g. `R_1: E'_q1 dE'_q2/dt via Y_12`.
    pub name: String,
    /// That mode's eigenvalue of `blockdiag(A_i - B_i K_i) + E_t` (this term alone).
    pub alone: Complex64,
    /// `|alone - λ_LQ|`: the shift this term causes by itself.
    pub alone_shift: f64,
    /// The mode's shift from `λ_LQ` with every term but this one.
    pub without_shift: f64,
}

/// The residual's account of the existing law's eigenvalue shifts.
#[derive(Clone, Debug)]
pub struct ResidualReport {
    /// Every term, largest shift alone first: the first is the cause named in reports.
    pub terms: Vec<TermShift>,
    /// Eigenvalues of `blockdiag(A_i - B_i K_i) + E_R` (the residual-corrected LQ model).
    pub corrected: Vec<Complex64>,
    /// Largest distance between the closed-loop eigenvalues and `corrected` (paired).
    pub corrected_error: f64,
}

/// The closed loop against the LQ design.
#[derive(Clone, Debug)]
pub struct LqComparison {
    /// Paired eigenvalues, largest shift first.
    pub pairs: Vec<ModeShift>,
    pub max_shift: f64,
    /// `max |T A_x T^{-1} - blockdiag(A_i - B_i K_i) - E_R|` (entrywise, relative to the
    /// largest entry of the block-diagonal model): the coordinate identity behind the
    /// comparison.
    pub similarity_error: f64,
    /// Present for the existing law.
    pub residual: Option<ResidualReport>,
}

/// Residual terms as rows over the states `x` (one per term), with the machine whose
/// `P_e` row they belong to.
struct Term {
    name: String,
    machine: usize,
    row: Vec<f64>,
}

/// Compare the closed loop with the LQ design: for the alternative and existing laws on
/// the one-axis plant (every machine on it) with every machine's law in the loop; `None`
/// otherwise.
pub fn compare(analysis: &Analysis) -> Result<Option<LqComparison>, EigError> {
    if analysis
        .plant
        .models
        .iter()
        .any(|m| *m != ModelKind::OneAxis)
        || !matches!(analysis.law, Law::Alternative | Law::Existing)
        || !analysis.on_limit.is_empty()
    {
        return Ok(None);
    }
    let plant = &analysis.plant;
    let y = &analysis.y;
    let lay = &plant.layout;
    let n = lay.n_machines;
    let nd = lay.n_diff;
    let (t, terms) = coordinates_and_residual(plant, y, &analysis.a);
    let t_inv = t.clone().try_inverse().ok_or_else(|| EigError::Singular {
        what: "output coordinate map dz/dx",
        detail: "dP_e/dE'_q is singular".into(),
    })?;
    // Block-diagonal LQ model in the plant's state order.
    let mut m0 = DMatrix::<f64>::zeros(nd, nd);
    for i in 0..n {
        let m = &plant.machines[i];
        let (a, b) = controller::compensated_model(plant.omega_0, m.h, m.d, m.t_do_prime);
        let k = DMatrix::from_row_slice(1, 3, &plant.control[i].k);
        let acl = a - b * k;
        for r in 0..3 {
            for c in 0..3 {
                m0[(lay.x(i, r), lay.x(i, c))] = acl[(r, c)];
            }
        }
    }
    let p_row = |i: usize| lay.x(i, flux_decay::rhs_x::E_Q_PRIME);
    let mut e_r = DMatrix::<f64>::zeros(nd, nd);
    let term_mats: Vec<DMatrix<f64>> = terms
        .iter()
        .map(|tm| {
            let row = nalgebra::RowDVector::from_row_slice(&tm.row) * &t_inv;
            let mut e = DMatrix::<f64>::zeros(nd, nd);
            e.row_mut(p_row(tm.machine)).copy_from(&row);
            e
        })
        .collect();
    if analysis.law == Law::Existing {
        for e in &term_mats {
            e_r += e;
        }
    }
    let a_z = &t * &analysis.a * &t_inv;
    let scale = m0.amax().max(1.0);
    let similarity_error = (&a_z - &m0 - &e_r).amax() / scale;

    let computed: Vec<Complex64> = analysis.modes.iter().map(|m| m.eigenvalue).collect();
    let (lq_l, _, _) = eigen(&m0)?;
    let pair = match_eigenvalues(&computed, &lq_l);
    let mut pairs: Vec<(ModeShift, usize)> = computed
        .iter()
        .zip(&pair)
        .map(|(c, &j)| {
            (
                ModeShift {
                    computed: *c,
                    predicted: lq_l[j],
                    shift: (c - lq_l[j]).norm(),
                },
                j,
            )
        })
        .collect();
    pairs.sort_by(|a, b| {
        b.0.shift
            .total_cmp(&a.0.shift)
            .then(b.0.computed.im.total_cmp(&a.0.computed.im))
    });
    let max_shift = pairs.first().map_or(0.0, |p| p.0.shift);
    let residual = if analysis.law == Law::Existing {
        let j = pairs.first().map_or(0, |p| p.1);
        // The eigenvalue of `m` that pairs with the LQ eigenvalue j.
        let tracked = |m: &DMatrix<f64>| -> Result<Complex64, EigError> {
            let (l, _, _) = eigen(m)?;
            let pr = match_eigenvalues(&lq_l, &l);
            Ok(l[pr[j]])
        };
        let mut ts = Vec::with_capacity(terms.len());
        for (tm, e) in terms.iter().zip(&term_mats) {
            let alone = tracked(&(&m0 + e))?;
            let without = tracked(&(&m0 + &e_r - e))?;
            ts.push(TermShift {
                name: tm.name.clone(),
                alone,
                alone_shift: (alone - lq_l[j]).norm(),
                without_shift: (without - lq_l[j]).norm(),
            });
        }
        ts.sort_by(|a, b| b.alone_shift.total_cmp(&a.alone_shift));
        let (corrected, _, _) = eigen(&(&m0 + &e_r))?;
        let cp = match_eigenvalues(&computed, &corrected);
        let corrected_error = computed
            .iter()
            .zip(&cp)
            .map(|(c, &k)| (c - corrected[k]).norm())
            .fold(0.0, f64::max);
        Some(ResidualReport {
            terms: ts,
            corrected,
            corrected_error,
        })
    } else {
        None
    };
    Ok(Some(LqComparison {
        pairs: pairs.into_iter().map(|p| p.0).collect(),
        max_shift,
        similarity_error,
        residual,
    }))
}

/// `T = ∂z/∂x` at `y` (one-axis plant: `z_i = [δ_i, Δω_i, P_e,i]`) and the existing law's
/// residual terms linearized at the equilibrium, as rows over `x` (`a_x`: the plant's
/// state matrix, which gives `dE'_qj/dt`).
fn coordinates_and_residual(
    plant: &crate::plant::Plant,
    y: &[f64],
    a_x: &DMatrix<f64>,
) -> (DMatrix<f64>, Vec<Term>) {
    use flux_decay::rhs_x::{DELTA, E_Q_PRIME, OMEGA_DEV};
    use network::pair_current_rates_trig_angle_rate::{OMEGA_DEV_I, OMEGA_DEV_J};
    use network::pair_current_rates_trig_j::J_Q;
    use network::pair_current_rates_trig_src_rate::E_Q_DOT_J;
    use network::pair_currents_trig_i::{I_D, I_Q};
    let lay = &plant.layout;
    let n = lay.n_machines;
    let nd = lay.n_diff;
    let src = |j: usize| -> [f64; 2] {
        if j < n {
            [y[lay.x(j, E_Q_PRIME)], 0.0]
        } else {
            [plant.infinite_bus[0], 0.0]
        }
    };
    let angle = |j: usize| {
        if j < n {
            y[lay.x(j, DELTA)]
        } else {
            plant.infinite_bus[1]
        }
    };
    let mut t = DMatrix::<f64>::identity(nd, nd);
    let mut terms = Vec::new();
    for i in 0..n {
        // dI_i/dx (rows i_d, i_q) over the states.
        let mut d_i = [vec![0.0; nd], vec![0.0; nd]];
        let mut i_net = [0.0; 2];
        let e_i = src(i)[0];
        for j in 0..=n {
            let d = angle(i) - angle(j);
            let trig = if j == i {
                [0.0, 1.0]
            } else {
                [d.sin(), d.cos()]
            };
            let yij = [plant.g[(i, j)], plant.b[(i, j)]];
            let s = src(j);
            let mut cur = [0.0; 2];
            network::pair_currents_trig(&s, &trig, &yij, &mut cur);
            i_net[0] += cur[I_D];
            i_net[1] += cur[I_Q];
            let mut d_src = [0.0; 4];
            let mut d_trig = [0.0; 4];
            network::pair_currents_trig_jacobian(&s, &trig, &yij, &mut d_src, &mut d_trig);
            for r in 0..2 {
                // d/dδ_i = cos d/dsin - sin d/dcos; d/dδ_j = -d/dδ_i.
                let dd = d_trig[r] * trig[1] - d_trig[r + 2] * trig[0];
                if j < n {
                    if j != i {
                        d_i[r][lay.x(i, DELTA)] += dd;
                        d_i[r][lay.x(j, DELTA)] -= dd;
                    }
                    d_i[r][lay.x(j, E_Q_PRIME)] += d_src[r];
                } else {
                    d_i[r][lay.x(i, DELTA)] += dd;
                }
            }
            // Residual terms of R_i (pair j), linearized at the equilibrium.
            let mut ds = [0.0; 4];
            let mut dsr = [0.0; 4];
            let mut dt = [0.0; 4];
            let mut dar = [0.0; 4];
            network::pair_current_rates_trig_jacobian(
                &s,
                &[0.0, 0.0],
                &trig,
                &[0.0, 0.0],
                &yij,
                &mut ds,
                &mut dsr,
                &mut dt,
                &mut dar,
            );
            let q = J_Q;
            let c_flux = e_i * dsr[q + 2 * E_Q_DOT_J];
            let c_wi = e_i * (dar[q + 2 * OMEGA_DEV_I] + cur[I_D]);
            let c_wj = e_i * dar[q + 2 * OMEGA_DEV_J];
            let (mi, mj) = (i + 1, j + 1);
            if j < n && c_flux != 0.0 {
                let row: Vec<f64> = (0..nd)
                    .map(|k| c_flux * a_x[(lay.x(j, E_Q_PRIME), k)])
                    .collect();
                let name = if j == i {
                    format!("R_{mi}: G_{mi}{mi} E'_q{mi} dE'_q{mi}/dt (self)")
                } else {
                    format!("R_{mi}: E'_q{mi} dE'_q{mj}/dt via Y_{mi}{mj}")
                };
                terms.push(Term {
                    name,
                    machine: i,
                    row,
                });
            }
            let mut row = vec![0.0; nd];
            row[lay.x(i, OMEGA_DEV)] += c_wi;
            if j < n {
                row[lay.x(j, OMEGA_DEV)] += c_wj;
            }
            if row.iter().any(|v| *v != 0.0) {
                let name = if j == i {
                    format!("R_{mi}: -B_{mi}{mi} E'_q{mi}^2 omega_dev_{mi} (self)")
                } else if j < n {
                    format!("R_{mi}: E'_q{mi} omega_dev_{mj} via Y_{mi}{mj}")
                } else {
                    format!("R_{mi}: omega_dev_{mi} via the infinite bus")
                };
                terms.push(Term {
                    name,
                    machine: i,
                    row,
                });
            }
        }
        // dP_e,i/dx from the generated output Jacobian and the currents' derivatives.
        let m = &plant.machines[i];
        let mut p = [0.0; flux_decay::outputs_jacobian_p::LEN];
        {
            use flux_decay::outputs_jacobian_p as pi;
            p[pi::OMEGA_0] = plant.omega_0;
            p[pi::H] = m.h;
            p[pi::D] = m.d;
            p[pi::T_DO_PRIME] = m.t_do_prime;
            p[pi::X_D] = m.x_d;
            p[pi::X_D_PRIME] = m.x_d_prime;
            p[pi::R_A] = m.r_a;
            p[pi::P_M] = m.p_m;
        }
        let x = [
            y[lay.x(i, DELTA)],
            y[lay.x(i, OMEGA_DEV)],
            y[lay.x(i, E_Q_PRIME)],
        ];
        let mut yx = [0.0; flux_decay::outputs_jacobian_d_y_d_x::LEN];
        let mut yn = [0.0; flux_decay::outputs_jacobian_d_y_d_net::LEN];
        flux_decay::outputs_jacobian(&x, &i_net, &p, &mut yx, &mut yn);
        let rows = flux_decay::outputs_jacobian_d_y_d_x::ROWS;
        let pe = flux_decay::outputs_y::P_E;
        let r = lay.x(i, E_Q_PRIME);
        for k in 0..nd {
            let mut v = yn[pe] * d_i[0][k] + yn[pe + rows] * d_i[1][k];
            if k >= lay.x(i, 0) && k < lay.x(i, 0) + 3 {
                v += yx[pe + rows * (k - lay.x(i, 0))];
            }
            t[(r, k)] = v;
        }
    }
    (t, terms)
}
