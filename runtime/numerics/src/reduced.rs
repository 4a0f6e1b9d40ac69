//! The integrator's linear systems `(S - J) x = b` with singleton rows eliminated
//! before the dense LU.
//!
//! `S` is diagonal: a shift `s` (real `γ/h`, or complex `(α + iβ)/h`) on the
//! differential components and zero on the algebraic ones. A differential row `k` of
//! `J` whose only off-diagonal nonzero is `J[k][m]` (a kinematic row such as
//! `δ' = ω_b ω`) gives `x_k = (b_k + J[k][m] x_m) / (s - J[k][k])`; substituting it
//! into the other rows folds column `k` into column `m`, and the dense LU works on the
//! remaining rows only. For a system with one such row per three unknowns the
//! factorization costs `(2/3)^3 ≈ 0.3` of the full one and a solve about half.
//!
//! The elimination is exact (it is block Gaussian elimination with a diagonal pivot
//! block); it is used only when the pivot `s - J[k][k]` is nonzero and `m` is itself
//! kept, so no chains are formed. The pattern ([`Singletons`]) is read from the
//! values of each new Jacobian (exact zeros are structural zeros here) and shared by
//! the real and the complex system.

use crate::lu::{DenseLu, LuScalar};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Scalars of the shifted systems: the LU scalars with a real embedding.
pub(crate) trait ShiftScalar: LuScalar {
    fn real(v: f64) -> Self;
}

impl ShiftScalar for f64 {
    #[inline]
    fn real(v: f64) -> Self {
        v
    }
}

impl ShiftScalar for Complex64 {
    #[inline]
    fn real(v: f64) -> Self {
        Complex64::new(v, 0.0)
    }
}

/// Which rows of a Jacobian are eliminated, and into which column each folds.
#[derive(Clone, Debug, Default)]
pub(crate) struct Singletons {
    /// Eliminated rows `(k, m)`: row `k`'s only off-diagonal nonzero is in column `m`.
    elim: Vec<(usize, usize)>,
    /// Kept unknowns in increasing order.
    keep: Vec<usize>,
    /// Position of each unknown in `keep`, or `usize::MAX` when eliminated.
    pos: Vec<usize>,
    /// Scratch: per row, the column of its single off-diagonal nonzero (or a marker).
    single: Vec<usize>,
}

const NONE: usize = usize::MAX;
const MANY: usize = usize::MAX - 1;

impl Singletons {
    pub fn new(n: usize) -> Self {
        Self {
            elim: Vec::with_capacity(n),
            keep: (0..n).collect(),
            pos: (0..n).collect(),
            single: vec![NONE; n],
        }
    }

    /// Copy `other` into `self` without allocating when the sizes agree (a derived
    /// `clone_from` would allocate new vectors).
    pub fn copy_from(&mut self, other: &Singletons) {
        self.elim.clone_from(&other.elim);
        self.keep.clone_from(&other.keep);
        self.pos.clone_from(&other.pos);
    }

    /// Number of unknowns kept in the dense system.
    #[cfg(test)]
    pub fn kept(&self) -> usize {
        self.keep.len()
    }

    /// Read the pattern from `jac` (n x n); only differential rows (`k < nd`) are
    /// candidates. Allocation-free (buffers sized in [`Singletons::new`]).
    pub fn analyze(&mut self, jac: &DMatrix<f64>, nd: usize) {
        let n = jac.nrows();
        debug_assert_eq!(self.pos.len(), n);
        self.single.iter_mut().for_each(|v| *v = NONE);
        // Scan column by column (column-major storage) counting off-diagonal nonzeros
        // of the candidate rows.
        let data = jac.as_slice();
        for (j, col) in data.chunks_exact(n).enumerate() {
            for (k, &v) in col[..nd].iter().enumerate() {
                if k != j && v != 0.0 {
                    self.single[k] = if self.single[k] == NONE { j } else { MANY };
                }
            }
        }
        self.elim.clear();
        for k in 0..nd {
            let m = self.single[k];
            // Exactly one off-diagonal nonzero, in a column that is not itself a
            // candidate (its row stays, so x_m comes out of the dense solve).
            if m < n && !(m < nd && self.single[m] < MANY) {
                self.elim.push((k, m));
            }
        }
        self.keep.clear();
        self.pos.iter_mut().for_each(|p| *p = 0);
        for &(k, _) in &self.elim {
            self.pos[k] = NONE;
        }
        for i in 0..n {
            if self.pos[i] != NONE {
                self.pos[i] = self.keep.len();
                self.keep.push(i);
            }
        }
    }
}

/// LU of `S - J` with the singleton rows of a [`Singletons`] pattern eliminated.
#[derive(Clone, Debug)]
pub(crate) struct ShiftedLu<T: ShiftScalar> {
    n: usize,
    /// Dense LU of the kept rows (re-created only when their number changes).
    lu: DenseLu<T>,
    /// `1 / (s - J[k][k])` per eliminated row.
    d: Vec<T>,
    /// `J[k][m]` per eliminated row.
    jkm: Vec<f64>,
    /// `-J[keep, k] d_k`, kept x eliminated, column-major.
    c: Vec<T>,
    /// Reduced right-hand side / solution.
    rb: Vec<T>,
    pattern: Singletons,
}

impl<T: ShiftScalar> ShiftedLu<T> {
    pub fn new(n: usize) -> Self {
        Self {
            n,
            lu: DenseLu::new(n),
            d: Vec::with_capacity(n),
            jkm: Vec::with_capacity(n),
            c: Vec::with_capacity(n * n),
            rb: vec![T::zero(); n],
            pattern: Singletons::new(n),
        }
    }

    /// Factor `S - J` (`S = s` on components `< nd`, 0 elsewhere) with `pattern`'s
    /// rows eliminated. `Err(k)`: a zero or non-finite pivot at unknown `k`.
    pub fn factor(
        &mut self,
        jac: &DMatrix<f64>,
        nd: usize,
        shift: T,
        pattern: &Singletons,
    ) -> Result<(), usize> {
        let n = self.n;
        self.pattern.copy_from(pattern);
        let p = &self.pattern;
        let r = p.keep.len();
        if self.lu.dim() != r {
            self.lu = DenseLu::new(r);
        }
        let js = jac.as_slice();
        // Kept block: S - J restricted to the kept rows and columns.
        {
            let a = &mut self.lu.a.as_mut_slice()[..r * r];
            for (jj, &j) in p.keep.iter().enumerate() {
                let col = &js[j * n..(j + 1) * n];
                let out = &mut a[jj * r..(jj + 1) * r];
                for (o, &i) in out.iter_mut().zip(&p.keep) {
                    *o = T::real(-col[i]);
                }
                if j < nd {
                    out[jj] = out[jj] + shift;
                }
            }
        }
        // Eliminated rows: pivots, the folded columns, and their fold into column m.
        self.d.clear();
        self.jkm.clear();
        self.c.clear();
        for &(k, m) in &p.elim {
            let piv = shift - T::real(js[k * n + k]);
            let mag = piv.magnitude();
            if !(mag > 0.0 && mag.is_finite()) {
                return Err(k);
            }
            let dk = T::real(1.0) / piv;
            let jkm = js[m * n + k];
            self.d.push(dk);
            self.jkm.push(jkm);
            let colk = &js[k * n..(k + 1) * n];
            let pm = p.pos[m];
            let a = self.lu.a.as_mut_slice();
            for (ii, &i) in p.keep.iter().enumerate() {
                let cv = T::real(-colk[i]) * dk;
                self.c.push(cv);
                a[pm * r + ii] = a[pm * r + ii] + cv * T::real(jkm);
            }
        }
        self.lu.factor().map_err(|jj| p.keep[jj])
    }

    /// Solve `(S - J) x = b` in place.
    pub fn solve(&mut self, b: &mut [T]) {
        let p = &self.pattern;
        let r = p.keep.len();
        let rb = &mut self.rb[..r];
        for (o, &i) in rb.iter_mut().zip(&p.keep) {
            *o = b[i];
        }
        for (e, &(k, _)) in p.elim.iter().enumerate() {
            let bk = b[k];
            if bk != T::zero() {
                for (o, &cv) in rb.iter_mut().zip(&self.c[e * r..(e + 1) * r]) {
                    *o = *o - cv * bk;
                }
            }
        }
        self.lu.solve(rb);
        for (o, &i) in rb.iter().zip(&p.keep) {
            b[i] = *o;
        }
        for (e, &(k, m)) in p.elim.iter().enumerate() {
            b[k] = self.d[e] * (b[k] + T::real(self.jkm[e]) * b[m]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Jacobian with swing-like structure: per block of 3 unknowns, row 0 has a
    /// single entry in column 1; the other rows are dense. Plus `na` algebraic rows.
    fn swing_like(blocks: usize, na: usize) -> (DMatrix<f64>, usize) {
        let nd = 3 * blocks;
        let n = nd + na;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut j = DMatrix::zeros(n, n);
        for i in 0..n {
            if i < nd && i % 3 == 0 {
                j[(i, i + 1)] = 376.99;
                continue;
            }
            for c in 0..n {
                j[(i, c)] = rnd();
            }
            if i >= nd {
                j[(i, i)] += 3.0; // well-posed algebraic block
            }
        }
        (j, nd)
    }

    fn full_matrix<T: ShiftScalar>(jac: &DMatrix<f64>, nd: usize, s: T) -> DMatrix<T> {
        let n = jac.nrows();
        DMatrix::from_fn(n, n, |i, c| {
            let v = T::real(-jac[(i, c)]);
            if i == c && i < nd { v + s } else { v }
        })
    }

    fn residual<T: ShiftScalar>(a: &DMatrix<T>, x: &[T], b: &[T]) -> f64 {
        let n = x.len();
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let mut acc = T::zero();
            for c in 0..n {
                acc = acc + a[(i, c)] * x[c];
            }
            worst = worst.max((acc - b[i]).magnitude());
        }
        worst
    }

    #[test]
    fn swing_rows_are_eliminated_and_solve_is_exact() {
        let (jac, nd) = swing_like(4, 3);
        let n = jac.nrows();
        let mut pat = Singletons::new(n);
        pat.analyze(&jac, nd);
        assert_eq!(pat.elim.len(), 4, "one kinematic row per block");
        assert_eq!(pat.kept(), n - 4);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.3).collect();

        let mut lu = ShiftedLu::<f64>::new(n);
        lu.factor(&jac, nd, 25.0, &pat).unwrap();
        let mut x = b.clone();
        lu.solve(&mut x);
        let a = full_matrix(&jac, nd, 25.0);
        assert!(residual(&a, &x, &b) < 1e-11, "real residual");

        let s = Complex64::new(20.0, 11.0);
        let mut lc = ShiftedLu::<Complex64>::new(n);
        lc.factor(&jac, nd, s, &pat).unwrap();
        let bc: Vec<Complex64> = b.iter().map(|&v| Complex64::new(v, 1.0 - v)).collect();
        let mut xc = bc.clone();
        lc.solve(&mut xc);
        let ac = full_matrix(&jac, nd, s);
        assert!(residual(&ac, &xc, &bc) < 1e-11, "complex residual");
    }

    #[test]
    fn chains_and_algebraic_rows_are_not_eliminated() {
        // Row 0 -> column 1, row 1 -> column 2 (both singletons: a chain); row 2 dense;
        // row 3 algebraic with one off-diagonal entry.
        let jac = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 2.0, 0.0, 0.0, //
                0.0, -1.0, 3.0, 0.0, //
                1.0, 0.5, -2.0, 0.7, //
                0.0, 0.0, 1.5, 1.0,
            ],
        );
        let mut pat = Singletons::new(4);
        pat.analyze(&jac, 3);
        // Row 0 folds into column 1, which is itself a candidate: not eliminated;
        // row 1 folds into column 2 (dense row): eliminated. Row 3 is algebraic.
        assert_eq!(pat.elim, vec![(1, 2)]);
        let mut lu = ShiftedLu::<f64>::new(4);
        lu.factor(&jac, 3, 4.0, &pat).unwrap();
        let b = [1.0, -2.0, 0.5, 3.0];
        let mut x = b;
        lu.solve(&mut x);
        assert!(residual(&full_matrix(&jac, 3, 4.0), &x, &b) < 1e-13);
    }

    #[test]
    fn zero_pivot_of_an_eliminated_row_is_reported() {
        // Row 0 is a singleton (column 1) with s - J00 = 0 at s = 2.
        let jac = DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 0.0, 1.0, -1.0, 1.0, 0.5, 1.0, 1.0]);
        let mut pat = Singletons::new(3);
        pat.analyze(&jac, 3);
        assert_eq!(pat.elim, vec![(0, 1)]);
        let mut lu = ShiftedLu::<f64>::new(3);
        assert_eq!(lu.factor(&jac, 3, 2.0, &pat).err(), Some(0));
        assert!(lu.factor(&jac, 3, 2.5, &pat).is_ok());
    }

    #[test]
    fn no_singletons_is_the_plain_lu() {
        let jac = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 0.5, -1.0, 0.3, 2.0, 0.4, 0.1, -3.0]);
        let mut pat = Singletons::new(3);
        pat.analyze(&jac, 3);
        assert_eq!(pat.kept(), 3);
        let mut lu = ShiftedLu::<f64>::new(3);
        lu.factor(&jac, 3, 1.5, &pat).unwrap();
        let b = [0.2, 0.4, -1.0];
        let mut x = b;
        lu.solve(&mut x);
        assert!(residual(&full_matrix(&jac, 3, 1.5), &x, &b) < 1e-13);
    }
}
