//! The seed's gain table (section 4.4) on the generated compensated model (4.11), (4.12),
//! (4.16): per machine the implied `Q11/R`, the Kalman return-difference minimum
//! `min_w |1 + K (jwI - A)^-1 B|` and its frequency, the closed-loop eigenvalues with the
//! speed in rad/s and in p.u. (the gain applied to `omega_dev / omega_0`), and the LQ gains
//! of `Q = diag(500, 10, 1)`, `R = 1`. `dfl lq --check-table` prints it; the derivation
//! report `generated/derivations/lq.md` computes the same in modelgen (a test compares them).

use crate::case::Case;
use crate::controller::{Result, case_gains, closed_loop, compensated_model, lq_design};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;

/// The reference design of the check: `Q = diag(500, 10, 1)`, `R = 1`.
pub const REFERENCE_Q: [f64; 3] = [500.0, 10.0, 1.0];
/// `R` of the reference design.
pub const REFERENCE_R: f64 = 1.0;
/// Frequency range (rad/s) of the return-difference search (log grid, then refined).
pub const FREQ_RANGE: (f64, f64) = (1e-3, 1e3);
const GRID: usize = 4001;

/// The gain-table analysis of one machine (field names are the `--json` contract).
#[derive(Clone, Debug, Serialize)]
pub struct TableCheck {
    pub machine: String,
    /// The case's gains `[k_delta, k_omega, k_p]` (omega in rad/s).
    pub k: [f64; 3],
    /// `k_delta^2`: A's first column is zero, so the CARE forces `|k_delta| = sqrt(Q11/R)`.
    pub implied_q11_over_r: f64,
    /// `min_w |1 + K (jwI - A)^-1 B|` over [`FREQ_RANGE`]; below 1: not LQ-optimal for any `Q >= 0`.
    pub return_difference_min: f64,
    pub return_difference_freq_rad_s: f64,
    /// Eigenvalues `[re, im]` of `A - B K` (1/s), omega in rad/s.
    pub eigenvalues_omega_rad_s: Vec<[f64; 2]>,
    /// The same gains applied to the speed in p.u. (`k_omega` on `omega_dev / omega_0`).
    pub eigenvalues_omega_pu: Vec<[f64; 2]>,
    /// Gains of the reference design `Q = diag(500, 10, 1)`, `R = 1`.
    pub lq_k: [f64; 3],
    pub lq_eigenvalues: Vec<[f64; 2]>,
    pub lq_return_difference_min: f64,
}

fn pairs(ev: &[Complex64]) -> Vec<[f64; 2]> {
    ev.iter().map(|c| [c.re, c.im]).collect()
}

/// `|1 + K (jwI - A)^-1 B|`.
pub fn return_difference(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &[f64; 3], w: f64) -> f64 {
    let n = a.nrows();
    let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let d = if i == j {
            Complex64::new(0.0, w)
        } else {
            Complex64::new(0.0, 0.0)
        };
        d - Complex64::new(a[(i, j)], 0.0)
    });
    let rhs = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(b[(i, 0)], 0.0));
    match m.lu().solve(&rhs) {
        Some(x) => {
            let l: Complex64 = (0..n).map(|i| x[i] * k[i]).sum();
            (Complex64::new(1.0, 0.0) + l).norm()
        }
        None => f64::INFINITY, // a pole on the imaginary axis: |1 + L| unbounded
    }
}

/// The minimum of [`return_difference`] over [`FREQ_RANGE`] and its frequency: a log grid,
/// then golden-section refinement between the grid neighbours of the best point.
pub fn return_difference_min(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &[f64; 3]) -> (f64, f64) {
    let (lo, hi) = (FREQ_RANGE.0.log10(), FREQ_RANGE.1.log10());
    let grid: Vec<f64> = (0..GRID)
        .map(|i| 10f64.powf(lo + (hi - lo) * i as f64 / (GRID - 1) as f64))
        .collect();
    let f = |w: f64| return_difference(a, b, k, w);
    let (mut best, mut best_w) = (f64::INFINITY, grid[0]);
    let mut at = 0;
    for (i, &w) in grid.iter().enumerate() {
        let v = f(w);
        if v < best {
            (best, best_w, at) = (v, w, i);
        }
    }
    let (mut x0, mut x1) = (grid[at.saturating_sub(1)], grid[(at + 1).min(GRID - 1)]);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (c, d) = (x1 - g * (x1 - x0), x0 + g * (x1 - x0));
        if f(c) < f(d) {
            x1 = d;
        } else {
            x0 = c;
        }
    }
    let w = 0.5 * (x0 + x1);
    if f(w) < best {
        (best, best_w) = (f(w), w);
    }
    (best, best_w)
}

/// The analysis of machine `machine` (0-based) with the case's gains.
pub fn check_table(case: &Case, machine: usize) -> Result<TableCheck> {
    let m = &case.machines[machine];
    let omega_0 = case.omega_0();
    let k = case_gains(case, omega_0, machine)?;
    let (a, b) = compensated_model(omega_0, m.h_s, m.d_pu, m.t_do_prime_s);
    let (rd, w) = return_difference_min(&a, &b, &k);
    let k_pu = [k[0], k[1] / omega_0, k[2]];
    let reference = lq_design(case, machine, REFERENCE_Q, REFERENCE_R)?;
    Ok(TableCheck {
        machine: m.name.clone(),
        k,
        implied_q11_over_r: k[0] * k[0],
        return_difference_min: rd,
        return_difference_freq_rad_s: w,
        eigenvalues_omega_rad_s: pairs(&closed_loop(case, machine, k)),
        eigenvalues_omega_pu: pairs(&closed_loop(case, machine, k_pu)),
        lq_k: reference.k,
        lq_eigenvalues: pairs(&reference.eigenvalues),
        lq_return_difference_min: return_difference_min(&a, &b, &reference.k).0,
    })
}

impl TableCheck {
    /// Human-readable lines for `dfl lq --check-table`.
    pub fn summary(&self) -> String {
        let ev = |v: &[[f64; 2]]| {
            v.iter()
                .map(|c| format!("{:.4}{:+.4}i", c[0], c[1]))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let stable = |v: &[[f64; 2]]| {
            if v.iter().all(|c| c[0] < 0.0) {
                "stable"
            } else {
                "unstable"
            }
        };
        let kalman = if self.return_difference_min >= 1.0 - 1e-6 {
            "holds"
        } else {
            "fails: not LQ-optimal for any Q >= 0, R > 0"
        };
        format!(
            "machine {}: table K = [{:.4}, {:.4}, {:.4}]\n  implied Q11/R = k_delta^2 = {:.2}\n  \
             min |1 + K(jwI - A)^-1 B| = {:.4} at w = {:.3} rad/s (over {}..{} rad/s): Kalman test {}\n  \
             closed loop, omega in rad/s: {} ({})\n  closed loop, omega in p.u.: {} ({})\n  \
             Q = diag(500, 10, 1), R = 1: K = [{:.4}, {:.4}, {:.4}], eigenvalues {}, return-difference minimum {:.4}",
            self.machine,
            self.k[0],
            self.k[1],
            self.k[2],
            self.implied_q11_over_r,
            self.return_difference_min,
            self.return_difference_freq_rad_s,
            FREQ_RANGE.0,
            FREQ_RANGE.1,
            kalman,
            ev(&self.eigenvalues_omega_rad_s),
            stable(&self.eigenvalues_omega_rad_s),
            ev(&self.eigenvalues_omega_pu),
            stable(&self.eigenvalues_omega_pu),
            self.lq_k[0],
            self.lq_k[1],
            self.lq_k[2],
            ev(&self.lq_eigenvalues),
            self.lq_return_difference_min,
        )
    }
}
