//! Allocation-free dense LU factorization with partial pivoting, generic over
//! `f64` and `Complex<f64>`.
//!
//! nalgebra's `LU` consumes its matrix and allocates a permutation on every
//! factorization; the integrator refactors inside its step loop, so it uses this
//! small in-place variant operating on a preallocated column-major matrix.

use nalgebra::DMatrix;
use num_complex::Complex64;
use std::ops::{Add, Div, Mul, Sub};

/// Scalar types the LU supports.
pub(crate) trait LuScalar:
    nalgebra::Scalar
    + Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
{
    fn zero() -> Self;
    /// A magnitude used for pivoting (|x| for reals, |re| + |im| for complex).
    fn magnitude(self) -> f64;
}

impl LuScalar for f64 {
    #[inline]
    fn zero() -> Self {
        0.0
    }
    #[inline]
    fn magnitude(self) -> f64 {
        self.abs()
    }
}

impl LuScalar for Complex64 {
    #[inline]
    fn zero() -> Self {
        Complex64::new(0.0, 0.0)
    }
    #[inline]
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// In-place LU factorization `P A = L U` of a square matrix.
///
/// Fill [`DenseLu::a`] with the matrix, call [`DenseLu::factor`], then
/// [`DenseLu::solve`] any number of times.
#[derive(Clone, Debug)]
pub(crate) struct DenseLu<T: LuScalar> {
    /// The matrix to factor; after `factor` it holds L (unit lower, below the
    /// diagonal) and U (upper, including the diagonal).
    pub a: DMatrix<T>,
    perm: Vec<usize>,
}

impl<T: LuScalar> DenseLu<T> {
    pub fn new(n: usize) -> Self {
        Self {
            a: DMatrix::from_element(n, n, T::zero()),
            perm: vec![0; n],
        }
    }

    pub fn dim(&self) -> usize {
        self.perm.len()
    }

    /// Factor `a` in place. On a zero or non-finite pivot returns `Err(k)` with
    /// the column where elimination broke down.
    ///
    /// Slice-based (no per-element bounds checks in the inner loops); the
    /// arithmetic and its order are those of the textbook right-looking
    /// elimination, so results are bit-for-bit those of the indexed version.
    pub fn factor(&mut self) -> Result<(), usize> {
        let n = self.dim();
        let data = &mut self.a.as_mut_slice()[..n * n];
        let zero = T::zero();
        for k in 0..n {
            let colk = &data[k * n..(k + 1) * n];
            let mut p = k;
            let mut pmax = colk[k].magnitude();
            for (i, v) in colk.iter().enumerate().skip(k + 1) {
                let m = v.magnitude();
                if m > pmax {
                    pmax = m;
                    p = i;
                }
            }
            self.perm[k] = p;
            if !(pmax > 0.0 && pmax.is_finite()) {
                return Err(k);
            }
            if p != k {
                for col in data.chunks_exact_mut(n) {
                    col.swap(k, p);
                }
            }
            let (left, right) = data.split_at_mut((k + 1) * n);
            let colk = &mut left[k * n..];
            // Divisions (not a reciprocal multiply): keeps the factors
            // bit-identical to the reference elimination; event-driven runs
            // are sensitive to last-bit changes.
            let piv = colk[k];
            let lk = &mut colk[k + 1..];
            for v in lk.iter_mut() {
                *v = *v / piv;
            }
            let lk = &*lk;
            for colj in right.chunks_exact_mut(n) {
                let akj = colj[k];
                if akj != zero {
                    for (a, &l) in colj[k + 1..].iter_mut().zip(lk) {
                        *a = *a - l * akj;
                    }
                }
            }
        }
        Ok(())
    }

    /// Solve `A x = b` in place using the factorization.
    pub fn solve(&self, b: &mut [T]) {
        let n = self.dim();
        debug_assert_eq!(b.len(), n);
        let b = &mut b[..n];
        let data = &self.a.as_slice()[..n * n];
        let zero = T::zero();
        for (k, &p) in self.perm.iter().enumerate() {
            if p != k {
                b.swap(k, p);
            }
        }
        for (j, col) in data.chunks_exact(n).enumerate() {
            let (head, tail) = b.split_at_mut(j + 1);
            let bj = head[j];
            if bj != zero {
                for (bi, &c) in tail.iter_mut().zip(&col[j + 1..]) {
                    *bi = *bi - c * bj;
                }
            }
        }
        for (j, col) in data.chunks_exact(n).enumerate().rev() {
            let (head, tail) = b.split_at_mut(j);
            let bj = tail[0] / col[j];
            tail[0] = bj;
            if bj != zero {
                for (bi, &c) in head.iter_mut().zip(&col[..j]) {
                    *bi = *bi - c * bj;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_solve_matches() {
        let mut lu = DenseLu::<f64>::new(3);
        let m = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        lu.a.copy_from(&m);
        lu.factor().unwrap();
        let x = [1.0, -2.0, 0.5];
        let b = &m * nalgebra::DVector::from_column_slice(&x);
        let mut bb: Vec<f64> = b.iter().copied().collect();
        lu.solve(&mut bb);
        for i in 0..3 {
            assert!((bb[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn complex_solve_matches() {
        let n = 4;
        let mut lu = DenseLu::<Complex64>::new(n);
        let m = DMatrix::from_fn(n, n, |i, j| {
            Complex64::new(
                ((i * 7 + j * 3) % 5) as f64 - 2.0,
                (i as f64) - (j as f64) * 0.5,
            )
        }) + DMatrix::from_diagonal_element(n, n, Complex64::new(3.0, 1.0));
        lu.a.copy_from(&m);
        lu.factor().unwrap();
        let x: Vec<Complex64> = (0..n)
            .map(|i| Complex64::new(i as f64, 1.0 - i as f64))
            .collect();
        let b = &m * nalgebra::DVector::from_column_slice(&x);
        let mut bb: Vec<Complex64> = b.iter().copied().collect();
        lu.solve(&mut bb);
        for i in 0..n {
            assert!((bb[i] - x[i]).norm() < 1e-13);
        }
    }

    #[test]
    fn singular_reports_column() {
        let mut lu = DenseLu::<f64>::new(2);
        lu.a.copy_from(&DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]));
        assert_eq!(lu.factor(), Err(1));
        lu.a.copy_from(&DMatrix::from_row_slice(2, 2, &[f64::NAN, 2.0, 2.0, 4.0]));
        assert!(lu.factor().is_err());
    }
}
