//! Continuous algebraic Riccati equation (CARE)
//!
//! ```text
//! AᵀX + XA − X B R⁻¹ Bᵀ X + Q = 0
//! ```
//!
//! solved for the symmetric stabilizing solution `X` by the **matrix sign
//! function** of the Hamiltonian
//!
//! ```text
//! H = [  A   −G  ]     G = B R⁻¹ Bᵀ.
//!     [ −Q   −Aᵀ ]
//! ```
//!
//! If `X` is stabilizing, `H [I; X] = [I; X] (A − G X)` with `A − G X` stable,
//! so the columns of `[I; X]` span the stable invariant subspace of `H` and
//! `(sign(H) + I) [I; X] = 0`. Writing `W = sign(H)` in `n × n` blocks, `X`
//! solves the overdetermined but consistent system
//!
//! ```text
//! [ W12     ] X = − [ W11 + I ]
//! [ W22 + I ]       [ W21     ]
//! ```
//!
//! which is solved in the least-squares sense (SVD) and symmetrized.
//! `sign(H)` is computed by the Newton iteration
//! `Z ← (Z/c + c Z⁻¹)/2` with determinant scaling `c = |det Z|^(1/2n)`, which
//! converges globally and quadratically when `H` has no eigenvalues on the
//! imaginary axis — exactly the condition for a stabilizing solution to exist
//! given stabilizability of `(A, B)` and detectability of `(Q, A)`. The method
//! needs only LU inversions (no Schur reordering), is robust for the small
//! dense systems of controller design, and failure modes map onto clear errors:
//! a (nearly) singular iterate or non-convergence means imaginary-axis
//! eigenvalues, a rank-deficient `[W12; W22 + I]` means the stable subspace is
//! not a graph (no stabilizing solution), and the closed loop is verified.
//!
//! The result includes the LQ gain `K = R⁻¹ Bᵀ X` (control `u = −K x`) and the
//! closed-loop eigenvalues of `A − B K`.

use nalgebra::{DMatrix, DVector, Schur};
use num_complex::Complex64;

/// Options of [`solve_care_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareOptions {
    /// Stop when `‖Z_{k+1} − Z_k‖_F ≤ tol·‖Z_{k+1}‖_F` (also stops when the
    /// change stagnates below `1e-6`, i.e. at rounding level).
    pub tol: f64,
    pub max_iter: usize,
    /// Relative tolerance for `Q` symmetry and the least-squares rank test.
    pub symmetry_tol: f64,
}

impl Default for CareOptions {
    fn default() -> Self {
        Self {
            tol: 1e-13,
            max_iter: 100,
            symmetry_tol: 1e-10,
        }
    }
}

/// Solution of the CARE.
#[derive(Debug, Clone, PartialEq)]
pub struct CareSolution {
    /// Symmetric stabilizing solution.
    pub x: DMatrix<f64>,
    /// LQ gain `K = R⁻¹ Bᵀ X` (`m × n`).
    pub k: DMatrix<f64>,
    /// Eigenvalues of `A − B K` (all with negative real part).
    pub closed_loop_eigenvalues: DVector<Complex64>,
    /// Sign-function iterations used.
    pub iterations: usize,
    /// `‖AᵀX + XA − XGX + Q‖_F / max(1, ‖Q‖_F)`.
    pub relative_residual: f64,
}

/// CARE failures.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CareError {
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    #[error("matrix {0} contains non-finite entries")]
    NonFinite(&'static str),
    #[error("Q must be symmetric")]
    QNotSymmetric,
    #[error("R must be symmetric positive definite")]
    RNotPositiveDefinite,
    #[error(
        "Hamiltonian has eigenvalues on (or numerically near) the imaginary axis at iteration {iteration}: \
         (A, B) not stabilizable or (Q, A) not detectable"
    )]
    ImaginaryAxisEigenvalues { iteration: usize },
    #[error("sign function iteration did not converge in {iterations} iterations")]
    NoConvergence { iterations: usize },
    #[error(
        "no stabilizing solution: the stable invariant subspace is not a graph ((A, B) not stabilizable)"
    )]
    NotStabilizable,
    #[error("closed loop A − BK is not stable (max real part {max_real_part})")]
    ClosedLoopUnstable { max_real_part: f64 },
    #[error("eigenvalue computation of the closed loop failed")]
    Eigenvalues,
}

/// Solve the CARE with default options.
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<CareSolution, CareError> {
    solve_care_with(a, b, q, r, &CareOptions::default())
}

fn fro(m: &DMatrix<f64>) -> f64 {
    m.norm()
}

/// Solve the CARE `AᵀX + XA − XBR⁻¹BᵀX + Q = 0` (`A: n×n`, `B: n×m`,
/// `Q: n×n` symmetric, `R: m×m` symmetric positive definite).
pub fn solve_care_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, CareError> {
    let n = a.nrows();
    let m = b.ncols();
    if n == 0 || a.ncols() != n {
        return Err(CareError::Dimension(format!(
            "A must be square and nonempty, got {}×{}",
            a.nrows(),
            a.ncols()
        )));
    }
    if b.nrows() != n || m == 0 {
        return Err(CareError::Dimension(format!(
            "B must be {n}×m with m > 0, got {}×{}",
            b.nrows(),
            b.ncols()
        )));
    }
    if q.shape() != (n, n) {
        return Err(CareError::Dimension(format!(
            "Q must be {n}×{n}, got {}×{}",
            q.nrows(),
            q.ncols()
        )));
    }
    if r.shape() != (m, m) {
        return Err(CareError::Dimension(format!(
            "R must be {m}×{m}, got {}×{}",
            r.nrows(),
            r.ncols()
        )));
    }
    for (name, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if mat.iter().any(|v| !v.is_finite()) {
            return Err(CareError::NonFinite(name));
        }
    }
    if fro(&(q - q.transpose())) > opts.symmetry_tol * fro(q).max(1.0) {
        return Err(CareError::QNotSymmetric);
    }
    if fro(&(r - r.transpose())) > opts.symmetry_tol * fro(r).max(1.0) {
        return Err(CareError::RNotPositiveDefinite);
    }
    let q = (q + q.transpose()) * 0.5;
    let r = (r + r.transpose()) * 0.5;
    let chol = r
        .clone()
        .cholesky()
        .ok_or(CareError::RNotPositiveDefinite)?;
    let rinv_bt = chol.solve(&b.transpose()); // m × n
    let g = b * &rinv_bt;
    let g = (&g + g.transpose()) * 0.5;

    // Hamiltonian.
    let nn = 2 * n;
    let mut z = DMatrix::<f64>::zeros(nn, nn);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    // Newton iteration for the sign function with determinant scaling.
    let mut iterations = 0;
    let mut prev_rel = f64::INFINITY;
    let mut converged = false;
    let mut scaling = true;
    for it in 1..=opts.max_iter {
        iterations = it;
        let lu = z.clone().lu();
        let u = lu.u();
        let diag_max = u.diagonal().iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let diag_min = u
            .diagonal()
            .iter()
            .fold(f64::INFINITY, |acc, v| acc.min(v.abs()));
        if diag_min.is_nan() || diag_min <= diag_max * nn as f64 * f64::EPSILON {
            return Err(CareError::ImaginaryAxisEigenvalues { iteration: it });
        }
        let zinv = lu
            .try_inverse()
            .ok_or(CareError::ImaginaryAxisEigenvalues { iteration: it })?;
        let c = if scaling {
            let logdet: f64 = u.diagonal().iter().map(|v| v.abs().ln()).sum();
            (logdet / nn as f64).exp()
        } else {
            1.0
        };
        let znew = (&z / c + &zinv * c) * 0.5;
        if znew.iter().any(|v| !v.is_finite()) {
            return Err(CareError::ImaginaryAxisEigenvalues { iteration: it });
        }
        let rel = fro(&(&znew - &z)) / fro(&znew).max(f64::MIN_POSITIVE);
        z = znew;
        if rel <= opts.tol || (rel < 1e-6 && rel >= prev_rel) {
            converged = true;
            break;
        }
        // Near convergence the scaling factor tends to 1; switching it off
        // restores pure quadratic convergence.
        if rel < 1e-2 {
            scaling = false;
        }
        prev_rel = rel;
    }
    if !converged {
        return Err(CareError::NoConvergence { iterations });
    }

    // Least squares for X.
    let w11 = z.view((0, 0), (n, n));
    let w12 = z.view((0, n), (n, n));
    let w21 = z.view((n, 0), (n, n));
    let w22 = z.view((n, n), (n, n));
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(nn, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w22 + &eye));
    let mut rhs = DMatrix::<f64>::zeros(nn, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w11 + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    let svd = nalgebra::SVD::try_new(lhs, true, true, f64::EPSILON, 10_000)
        .ok_or(CareError::NotStabilizable)?;
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    if smin.is_nan() || smin <= smax * opts.symmetry_tol {
        return Err(CareError::NotStabilizable);
    }
    let x = svd
        .solve(&rhs, 0.0)
        .map_err(|_| CareError::NotStabilizable)?;
    let x = (&x + x.transpose()) * 0.5;
    if x.iter().any(|v| !v.is_finite()) {
        return Err(CareError::NotStabilizable);
    }

    let k = &rinv_bt * &x;
    let acl = a - b * &k;
    let schur = Schur::try_new(acl, f64::EPSILON, 10_000).ok_or(CareError::Eigenvalues)?;
    let eig = schur.complex_eigenvalues();
    let max_real_part = eig.iter().fold(f64::NEG_INFINITY, |acc, e| acc.max(e.re));
    if max_real_part.is_nan() || max_real_part >= 0.0 {
        return Err(CareError::ClosedLoopUnstable { max_real_part });
    }
    let res = a.transpose() * &x + &x * a - &x * &g * &x + &q;
    let relative_residual = fro(&res) / fro(&q).max(1.0);
    Ok(CareSolution {
        x,
        k,
        closed_loop_eigenvalues: eig,
        iterations,
        relative_residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn scalar_closed_form() {
        for &(a, b, q, r) in &[
            (1.0, 1.0, 1.0, 1.0),
            (-2.0, 0.5, 3.0, 0.1),
            (5.0, 2.0, 0.01, 4.0),
        ] {
            let s = solve_care(
                &DMatrix::from_element(1, 1, a),
                &DMatrix::from_element(1, 1, b),
                &DMatrix::from_element(1, 1, q),
                &DMatrix::from_element(1, 1, r),
            )
            .unwrap();
            let x: f64 = (a + (a * a + q * b * b / r).sqrt()) * r / (b * b);
            assert_relative_eq!(s.x[(0, 0)], x, max_relative = 1e-12);
            assert_relative_eq!(s.k[(0, 0)], b * x / r, max_relative = 1e-12);
            let pole = a - b * b * x / r;
            assert_relative_eq!(s.closed_loop_eigenvalues[0].re, pole, max_relative = 1e-12);
            assert!(s.closed_loop_eigenvalues[0].re < 0.0);
        }
    }

    #[test]
    fn double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        let s = solve_care(&a, &b, &q, &r).unwrap();
        let s3 = 3f64.sqrt();
        let expected = DMatrix::from_row_slice(2, 2, &[s3, 1.0, 1.0, s3]);
        assert_relative_eq!(s.x, expected, epsilon = 1e-12);
        assert_relative_eq!(
            s.k,
            DMatrix::from_row_slice(1, 2, &[1.0, s3]),
            epsilon = 1e-12
        );
        // Closed loop s² + √3 s + 1: poles (−√3 ± i)/2.
        for e in s.closed_loop_eigenvalues.iter() {
            assert_relative_eq!(e.re, -s3 / 2.0, epsilon = 1e-12);
            assert_relative_eq!(e.im.abs(), 0.5, epsilon = 1e-12);
        }
        assert!(s.relative_residual < 1e-13);
    }

    /// Deterministic pseudo-random numbers in [-1, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn random_3x3_residual_and_stability() {
        let mut seed = 12345u64;
        for _ in 0..20 {
            let a = DMatrix::from_fn(3, 3, |_, _| 2.0 * lcg(&mut seed));
            let b = DMatrix::from_fn(3, 2, |_, _| lcg(&mut seed));
            let c = DMatrix::from_fn(3, 3, |_, _| lcg(&mut seed));
            let q = c.transpose() * &c + DMatrix::identity(3, 3) * 0.1;
            let rr = DMatrix::from_fn(2, 2, |_, _| lcg(&mut seed));
            let r = rr.transpose() * &rr + DMatrix::identity(2, 2);
            let s = solve_care(&a, &b, &q, &r).unwrap();
            let g = &b * r.clone().cholesky().unwrap().solve(&b.transpose());
            let res = a.transpose() * &s.x + &s.x * &a - &s.x * &g * &s.x + &q;
            assert!(
                res.norm() < 1e-9 * (1.0 + s.x.norm().powi(2)),
                "residual {}",
                res.norm()
            );
            assert!(s.relative_residual < 1e-9);
            assert!(s.closed_loop_eigenvalues.iter().all(|e| e.re < 0.0));
            // X symmetric positive definite (Q > 0).
            assert_relative_eq!(s.x, s.x.transpose(), epsilon = 1e-14);
            assert!(s.x.clone().cholesky().is_some());
        }
    }

    #[test]
    fn not_stabilizable_is_error() {
        // Second mode unstable and uncontrollable.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(solve_care(&a, &b, &q, &r).is_err());
        // Uncontrollable mode on the imaginary axis.
        let z = DMatrix::zeros(1, 1);
        let e = solve_care(&z, &z, &DMatrix::identity(1, 1), &DMatrix::identity(1, 1));
        assert!(e.is_err());
    }

    #[test]
    fn bad_input_is_error() {
        let a = DMatrix::identity(2, 2);
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert_eq!(
            solve_care(&a, &b, &q, &DMatrix::from_element(1, 1, -1.0)),
            Err(CareError::RNotPositiveDefinite)
        );
        assert!(matches!(
            solve_care(&a, &b, &DMatrix::identity(3, 3), &DMatrix::identity(1, 1)),
            Err(CareError::Dimension(_))
        ));
        let qn = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        assert_eq!(
            solve_care(&a, &b, &qn, &DMatrix::identity(1, 1)),
            Err(CareError::QNotSymmetric)
        );
        let mut an = a.clone();
        an[(0, 1)] = f64::NAN;
        assert_eq!(
            solve_care(&an, &b, &q, &DMatrix::identity(1, 1)),
            Err(CareError::NonFinite("A"))
        );
    }
}
