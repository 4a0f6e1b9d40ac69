//! A sparse LU on a fixed [`SparsePattern`] that keeps its pivot sequence and the
//! structure of its factors between factorizations (KLU's `klu_refactor` idea), generic
//! over `f64` and `Complex64`: the integrator's iteration matrices (`linsolve`).
//!
//! * [`Ordering`]: the column ordering of a pattern (AMD on `A + Aᵀ` by default, KLU's
//!   choice, or COLAMD; faer's implementations), computed once per pattern and shared (behind an [`Arc`]) by every
//!   factorization on it, also across solvers ([`Ordering::shared`]).
//! * [`RefactorLu::factor`]: the first factorization, and whenever a kept pivot fails the
//!   check below, is Gilbert and Peierls' left-looking LU: for each column in that order
//!   a depth-first search over the columns of `L` already computed finds the reach of the
//!   column (the structure of its `U` part, in a topological order), a sparse triangular
//!   solve over that reach gives its values, and threshold partial pivoting picks the
//!   pivot row (the diagonal when its magnitude is at least [`PIVOT_TOLERANCE`] times the
//!   largest candidate's, as KLU does, else the largest). The row permutation and the
//!   patterns of `L` and `U` are kept.
//! * The next factorizations recompute only the values: per column the same triangular
//!   solve over the known structure, no search and no pivot choice. A kept pivot is
//!   accepted when its magnitude is at least [`PIVOT_TOLERANCE`] times that of every
//!   other entry of its column below the diagonal (the bound a fresh factorization
//!   guarantees: every `|l_ij| <= 1 / PIVOT_TOLERANCE`); otherwise, or when it is zero or
//!   not finite, the matrix is factored again with pivoting.
//!
//! Magnitudes are [`FactorScalar::magnitude`] (`|re| + |im|` for complex values). The
//! buffers grow at the first factorization (to twice its fill) and at a refactorization
//! with pivoting that needs more room than that; the refactorizations allocate nothing.

use crate::sparse::SparsePattern;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::lu::factorize_symbolic_lu;
use num_complex::Complex64;
use std::ops::{Add, Div, Mul, Sub};
use std::sync::{Arc, Mutex};

/// The scalars of [`RefactorLu`]: `f64` and `Complex64`.
pub trait FactorScalar:
    Copy
    + PartialEq
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
{
    /// Zero.
    fn zero() -> Self;
    /// The magnitude the pivoting compares (`|x|`; `|re| + |im|` for complex values).
    fn magnitude(self) -> f64;
}

impl FactorScalar for f64 {
    #[inline]
    fn zero() -> Self {
        0.0
    }
    #[inline]
    fn magnitude(self) -> f64 {
        self.abs()
    }
}

impl FactorScalar for Complex64 {
    #[inline]
    fn zero() -> Self {
        Complex64::new(0.0, 0.0)
    }
    #[inline]
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// The relative pivot tolerance of the pivot choice and of the check of a kept pivot
/// (KLU's default `tol`).
pub const PIVOT_TOLERANCE: f64 = 1e-3;

/// No pivot position yet (a row not yet pivoted, a column not yet factored).
const NONE: usize = usize::MAX;

/// The fill-reducing column ordering of one pattern.
#[derive(Debug, PartialEq, Eq)]
pub struct Ordering {
    pattern: SparsePattern,
    /// `q[k]`: the column (unknown) eliminated at step `k`.
    q: Vec<usize>,
}

/// Orderings computed in this process, the most recent last (at most
/// [`SHARED_ORDERINGS`]): solvers on the same pattern share one.
static ORDERINGS: Mutex<Vec<Arc<Ordering>>> = Mutex::new(Vec::new());

/// Orderings [`Ordering::shared`] keeps.
const SHARED_ORDERINGS: usize = 8;

/// The fill-reducing orderings [`Ordering::with`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrderingKind {
    /// Approximate minimum degree on the pattern of `A + Aᵀ` (KLU's default), faer's
    /// AMD: the diagonal pivots it plans are the ones the pivot choice prefers.
    Amd,
    /// Column approximate minimum degree (for `Aᵀ A`), the column ordering of faer's
    /// symbolic LU analysis.
    Colamd,
}

impl Ordering {
    /// The [`OrderingKind::Amd`] ordering of `pattern`.
    pub fn new(pattern: &SparsePattern) -> Result<Self, String> {
        Self::with(pattern, OrderingKind::Amd)
    }

    /// The ordering of `pattern` of that kind.
    pub fn with(pattern: &SparsePattern, kind: OrderingKind) -> Result<Self, String> {
        let n = pattern.n();
        let sym =
            SymbolicSparseColMatRef::new_checked(n, n, pattern.col_ptr(), None, pattern.row_idx());
        let q = match kind {
            OrderingKind::Amd => {
                let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
                let mut mem = MemBuffer::new(amd::order_scratch::<usize>(n, pattern.nnz()));
                amd::order(
                    &mut perm,
                    &mut perm_inv,
                    sym,
                    amd::Control::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| format!("sparse LU ordering failed: {e:?}"))?;
                perm
            }
            OrderingKind::Colamd => factorize_symbolic_lu(sym, Default::default())
                .map_err(|e| format!("sparse LU symbolic analysis failed: {e:?}"))?
                .col_perm()
                .arrays()
                .0
                .to_vec(),
        };
        Ok(Ordering {
            pattern: pattern.clone(),
            q,
        })
    }

    /// The ordering of `pattern`, computed once per process for each of the last
    /// [`SHARED_ORDERINGS`] patterns asked for and shared: the ordering depends on the
    /// pattern alone, so sharing it changes no result.
    pub fn shared(pattern: &SparsePattern) -> Result<Arc<Self>, String> {
        {
            let cache = ORDERINGS.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(o) = cache.iter().find(|o| o.pattern == *pattern) {
                return Ok(Arc::clone(o));
            }
        }
        let o = Arc::new(Ordering::new(pattern)?);
        let mut cache = ORDERINGS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(same) = cache.iter().find(|c| c.pattern == *pattern) {
            return Ok(Arc::clone(same));
        }
        if cache.len() == SHARED_ORDERINGS {
            cache.remove(0);
        }
        cache.push(Arc::clone(&o));
        Ok(o)
    }

    /// The pattern ordered.
    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }

    /// The column eliminated at each step.
    pub fn columns(&self) -> &[usize] {
        &self.q
    }
}

/// How the last [`RefactorLu::factor`] went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factored {
    /// With pivoting (the first factorization, or a kept pivot failed its check).
    Pivoted,
    /// The values only, on the kept pivot sequence and structure.
    Refactored,
}

/// Counters of a [`RefactorLu`]'s factorizations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FactorCounts {
    /// Factorizations with pivoting.
    pub pivoted: usize,
    /// Refactorizations on the kept structure.
    pub refactored: usize,
    /// Refactorizations given up for a pivot that failed its check (each followed by a
    /// factorization with pivoting, counted in `pivoted`).
    pub fallbacks: usize,
}

/// The LU factors `P A Q = L U` of matrices on one pattern.
#[derive(Clone, Debug)]
pub struct RefactorLu<T: FactorScalar> {
    ordering: Arc<Ordering>,
    /// `L` by columns (pivot steps), unit diagonal not stored, row indices as pivot
    /// positions (original rows while a pivoting factorization runs).
    l_ptr: Vec<usize>,
    l_idx: Vec<usize>,
    l_val: Vec<T>,
    /// `U` by columns, diagonal apart, row indices as pivot positions in an order that
    /// the elimination may follow (topological).
    u_ptr: Vec<usize>,
    u_idx: Vec<usize>,
    u_val: Vec<T>,
    u_diag: Vec<T>,
    /// `perm[k]`: the row pivoted at step `k`; `pinv` its inverse.
    perm: Vec<usize>,
    pinv: Vec<usize>,
    /// The factors hold a pivot sequence and structure to refactor on.
    have_structure: bool,
    /// Dense work vector (zero between uses).
    x: Vec<T>,
    /// Depth-first search: the stack of nodes, each one's next edge, visited marks.
    stack: Vec<usize>,
    next: Vec<usize>,
    mark: Vec<usize>,
    stamp: usize,
    /// The reach of one column (topological order at `reach[top..]`).
    reach: Vec<usize>,
    /// The relative pivot tolerance (default [`PIVOT_TOLERANCE`]; 1 is plain partial
    /// pivoting, the largest candidate always).
    pub tolerance: f64,
    pub counts: FactorCounts,
}

impl<T: FactorScalar> RefactorLu<T> {
    /// Empty factors on `ordering`'s pattern.
    pub fn new(ordering: Arc<Ordering>) -> Self {
        let n = ordering.pattern.n();
        let zero = T::zero();
        RefactorLu {
            ordering,
            l_ptr: vec![0; n + 1],
            l_idx: Vec::new(),
            l_val: Vec::new(),
            u_ptr: vec![0; n + 1],
            u_idx: Vec::new(),
            u_val: Vec::new(),
            u_diag: vec![zero; n],
            perm: vec![NONE; n],
            pinv: vec![NONE; n],
            have_structure: false,
            x: vec![zero; n],
            stack: vec![0; n],
            next: vec![0; n],
            mark: vec![0; n],
            stamp: 0,
            reach: vec![0; n],
            tolerance: PIVOT_TOLERANCE,
            counts: FactorCounts::default(),
        }
    }

    /// The ordering the factors use.
    pub fn ordering(&self) -> &Arc<Ordering> {
        &self.ordering
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.u_diag.len()
    }

    /// Nonzeros of `L` plus those of `U` (the unit diagonal of `L` not counted) of the
    /// last factorization.
    pub fn nnz(&self) -> usize {
        self.l_idx.len() + self.u_idx.len() + self.n()
    }

    /// Forget the pivot sequence: the next factorization pivots.
    pub fn forget_pivots(&mut self) {
        self.have_structure = false;
    }

    /// Factor the matrix with `values` on the pattern (one per stored entry, column by
    /// column): on the kept structure when there is one and every kept pivot passes its
    /// check, with pivoting otherwise. `Err(j)`: singular (no usable pivot) at column
    /// (unknown) `j`; the factors are then unusable until a factorization succeeds.
    pub fn factor(&mut self, values: &[T]) -> Result<Factored, usize> {
        assert_eq!(
            values.len(),
            self.ordering.pattern.nnz(),
            "one value per entry"
        );
        if self.have_structure {
            if self.refactor(values) {
                self.counts.refactored += 1;
                return Ok(Factored::Refactored);
            }
            self.counts.fallbacks += 1;
        }
        self.have_structure = false;
        self.counts.pivoted += 1;
        self.factor_pivoting(values)?;
        self.have_structure = true;
        Ok(Factored::Pivoted)
    }

    /// The values of the factors on the kept structure; `false` (the factors left
    /// unusable) when a pivot fails its check.
    fn refactor(&mut self, values: &[T]) -> bool {
        let ord = &*self.ordering;
        let (cp, ri) = (ord.pattern.col_ptr(), ord.pattern.row_idx());
        let x = &mut self.x;
        let zero = T::zero();
        for (k, &c) in ord.q.iter().enumerate() {
            for e in cp[c]..cp[c + 1] {
                x[self.pinv[ri[e]]] = values[e];
            }
            let us = self.u_ptr[k]..self.u_ptr[k + 1];
            for &j in &self.u_idx[us.clone()] {
                let xj = x[j];
                if xj != zero {
                    let ls = self.l_ptr[j]..self.l_ptr[j + 1];
                    for (&r, &l) in self.l_idx[ls.clone()].iter().zip(&self.l_val[ls]) {
                        x[r] = x[r] - l * xj;
                    }
                }
            }
            for (u, &j) in self.u_val[us.clone()].iter_mut().zip(&self.u_idx[us]) {
                *u = x[j];
                x[j] = zero;
            }
            let piv = x[k];
            x[k] = zero;
            let ls = self.l_ptr[k]..self.l_ptr[k + 1];
            let mut big = 0.0f64;
            for &r in &self.l_idx[ls.clone()] {
                big = big.max(x[r].magnitude());
            }
            let p = piv.magnitude();
            let ok = p.is_finite() && p > 0.0 && p >= self.tolerance * big;
            if !ok {
                // Leave the work vector zero for the pivoting factorization.
                for &r in &self.l_idx[ls] {
                    x[r] = zero;
                }
                return false;
            }
            self.u_diag[k] = piv;
            for (l, &r) in self.l_val[ls.clone()].iter_mut().zip(&self.l_idx[ls]) {
                *l = x[r] / piv;
                x[r] = zero;
            }
        }
        true
    }

    /// Gilbert–Peierls with threshold partial pivoting (see the module's text).
    fn factor_pivoting(&mut self, values: &[T]) -> Result<(), usize> {
        let ord = Arc::clone(&self.ordering);
        let (cp, ri) = (ord.pattern.col_ptr(), ord.pattern.row_idx());
        let n = ord.pattern.n();
        let zero = T::zero();
        self.perm.fill(NONE);
        self.pinv.fill(NONE);
        self.l_idx.clear();
        self.l_val.clear();
        self.u_idx.clear();
        self.u_val.clear();
        self.l_ptr[0] = 0;
        self.u_ptr[0] = 0;
        for (k, &c) in ord.q.iter().enumerate() {
            let rows = &ri[cp[c]..cp[c + 1]];
            let top = self.reach_of(rows);
            // Scatter the column (original rows) and eliminate along the reach.
            for (e, &r) in rows.iter().enumerate() {
                self.x[r] = values[cp[c] + e];
            }
            let x = &mut self.x;
            for &i in &self.reach[top..n] {
                let j = self.pinv[i];
                if j == NONE {
                    continue;
                }
                let xj = x[i];
                if xj != zero {
                    let ls = self.l_ptr[j]..self.l_ptr[j + 1];
                    for (&r, &l) in self.l_idx[ls.clone()].iter().zip(&self.l_val[ls]) {
                        x[r] = x[r] - l * xj;
                    }
                }
            }
            // The U part (pivoted rows, in the reach's order) and the pivot candidates.
            let (mut best, mut best_row, mut diag) = (-1.0f64, NONE, -1.0f64);
            for &i in &self.reach[top..n] {
                let j = self.pinv[i];
                if j != NONE {
                    self.u_idx.push(j);
                    self.u_val.push(x[i]);
                    x[i] = zero;
                } else {
                    let m = x[i].magnitude();
                    // A NaN is never chosen: it fails both comparisons.
                    if m > best {
                        best = m;
                        best_row = i;
                    }
                    if i == c {
                        diag = m;
                    }
                }
            }
            self.u_ptr[k + 1] = self.u_idx.len();
            if !(best.is_finite() && best > 0.0) {
                for &i in &self.reach[top..n] {
                    x[i] = zero;
                }
                return Err(c);
            }
            let prow = if diag >= self.tolerance * best {
                c
            } else {
                best_row
            };
            let piv = x[prow];
            x[prow] = zero;
            self.u_diag[k] = piv;
            self.perm[k] = prow;
            self.pinv[prow] = k;
            // The L part: the other candidates over the pivot (original rows for now).
            for &i in &self.reach[top..n] {
                if self.pinv[i] == NONE {
                    self.l_idx.push(i);
                    self.l_val.push(x[i] / piv);
                    x[i] = zero;
                }
            }
            self.l_ptr[k + 1] = self.l_idx.len();
        }
        for r in self.l_idx.iter_mut() {
            *r = self.pinv[*r];
        }
        // At the first factorization, room for those with other pivots that follow (a
        // limiter switch changes the matrix's values, and with them the pivots and the
        // fill): twice its fill, so that they allocate nothing in the step loop unless
        // their fill exceeds that.
        if self.counts.pivoted == 1 {
            let (nl, nu) = (self.l_idx.len(), self.u_idx.len());
            self.l_idx.reserve(nl);
            self.l_val.reserve(nl);
            self.u_idx.reserve(nu);
            self.u_val.reserve(nu);
        }
        Ok(())
    }

    /// The rows of the structure of the column with rows `rows` in `L`'s graph (the
    /// pivoted ones lead on through their column of `L`) at `reach[top..]` in a
    /// topological order; returns `top`.
    fn reach_of(&mut self, rows: &[usize]) -> usize {
        let n = self.n();
        self.stamp += 1;
        let stamp = self.stamp;
        let mut top = n;
        for &start in rows {
            if self.mark[start] == stamp {
                continue;
            }
            let mut head = 0usize;
            self.stack[0] = start;
            loop {
                let i = self.stack[head];
                let j = self.pinv[i];
                if self.mark[i] != stamp {
                    self.mark[i] = stamp;
                    self.next[head] = if j == NONE { 0 } else { self.l_ptr[j] };
                }
                let end = if j == NONE { 0 } else { self.l_ptr[j + 1] };
                let mut p = self.next[head];
                let mut child = NONE;
                while p < end {
                    let r = self.l_idx[p];
                    p += 1;
                    if self.mark[r] != stamp {
                        child = r;
                        break;
                    }
                }
                self.next[head] = p;
                if child != NONE {
                    head += 1;
                    self.stack[head] = child;
                } else {
                    top -= 1;
                    self.reach[top] = i;
                    if head == 0 {
                        break;
                    }
                    head -= 1;
                }
            }
        }
        top
    }

    /// Solve `A x = b` in place with the last factorization (which succeeded).
    pub fn solve_in_place(&mut self, b: &mut [T]) {
        let n = self.n();
        assert_eq!(b.len(), n, "one right-hand side entry per unknown");
        let w = &mut self.x;
        for (wk, &r) in w.iter_mut().zip(&self.perm) {
            *wk = b[r];
        }
        let zero = T::zero();
        for j in 0..n {
            let wj = w[j];
            if wj != zero {
                let ls = self.l_ptr[j]..self.l_ptr[j + 1];
                for (&r, &l) in self.l_idx[ls.clone()].iter().zip(&self.l_val[ls]) {
                    w[r] = w[r] - l * wj;
                }
            }
        }
        for k in (0..n).rev() {
            let wk = w[k] / self.u_diag[k];
            w[k] = wk;
            if wk != zero {
                let us = self.u_ptr[k]..self.u_ptr[k + 1];
                for (&j, &u) in self.u_idx[us.clone()].iter().zip(&self.u_val[us]) {
                    w[j] = w[j] - u * wk;
                }
            }
        }
        for (&c, wk) in self.ordering.q.iter().zip(w.iter_mut()) {
            b[c] = *wk;
            *wk = zero;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_rng::Rng;

    /// A column diagonally dominant matrix of `n` unknowns with about three
    /// off-diagonal entries a column, its rows permuted (so that the pivoting has to swap
    /// rows), as a pattern and values.
    fn permuted_dominant(n: usize, rng: &mut Rng) -> (SparsePattern, Vec<f64>) {
        let mut entries = Vec::new();
        for c in 0..n {
            entries.push((c, c, 4.0 + rng.next()));
            for _ in 0..3 {
                let r = (((rng.next() + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
                if r != c {
                    entries.push((r, c, rng.next()));
                }
            }
        }
        // Row i goes to (7 i + 3) mod n (n not a multiple of 7).
        let rows: Vec<(usize, usize, f64)> = entries
            .iter()
            .map(|&(r, c, v)| ((7 * r + 3) % n, c, v))
            .collect();
        let rc: Vec<(usize, usize)> = rows.iter().map(|&(r, c, _)| (r, c)).collect();
        let p = SparsePattern::from_entries(n, &rc).unwrap();
        let mut vals = vec![0.0; p.nnz()];
        for &(r, c, v) in &rows {
            vals[p.position(r, c).unwrap()] += v;
        }
        (p, vals)
    }

    fn col_of(p: &SparsePattern) -> Vec<usize> {
        (0..p.nnz())
            .map(|k| p.col_ptr().partition_point(|&c| c <= k) - 1)
            .collect()
    }

    /// `A x` for the matrix with `vals` on `p`.
    fn mul<T: FactorScalar>(p: &SparsePattern, vals: &[T], x: &[T]) -> Vec<T> {
        let mut b = vec![T::zero(); p.n()];
        for (k, (&r, &c)) in p.row_idx().iter().zip(&col_of(p)).enumerate() {
            b[r] = b[r] + vals[k] * x[c];
        }
        b
    }

    /// Largest residual `|A x - b|` of the solution `x` of `A x = b`, `b = A e`, relative
    /// to the largest `|b|` (small for a backward-stable solve, whatever the condition).
    fn solve_error<T: FactorScalar>(
        lu: &mut RefactorLu<T>,
        p: &SparsePattern,
        vals: &[T],
        e: &[T],
    ) -> f64 {
        let b = mul(p, vals, e);
        let mut x = b.clone();
        lu.solve_in_place(&mut x);
        let ax = mul(p, vals, &x);
        let big = b.iter().map(|v| v.magnitude()).fold(0.0, f64::max);
        ax.iter()
            .zip(&b)
            .map(|(&a, &b)| (a - b).magnitude())
            .fold(0.0, f64::max)
            / big
    }

    /// Factored with pivoting, then refactored on new values of the same size: both
    /// solve to rounding, the second on the kept structure.
    #[test]
    fn factor_then_refactor_solve_real_and_complex() {
        let mut rng = Rng(3);
        let n = 200;
        let (p, v0) = permuted_dominant(n, &mut rng);
        let ord = Arc::new(Ordering::new(&p).unwrap());
        let e: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
        let mut lu = RefactorLu::<f64>::new(Arc::clone(&ord));
        assert_eq!(lu.factor(&v0), Ok(Factored::Pivoted));
        // Rows were swapped (the test exercises the pivoting).
        assert!((0..n).any(|k| lu.perm[k] != ord.columns()[k]));
        let err0 = solve_error(&mut lu, &p, &v0, &e);
        assert!(err0 < 1e-11, "{err0}");
        let nnz = lu.nnz();
        // Values near the first ones: the kept pivots pass.
        let v1: Vec<f64> = v0.iter().map(|v| v * (1.0 + 0.01 * rng.next())).collect();
        assert_eq!(lu.factor(&v1), Ok(Factored::Refactored));
        assert!(solve_error(&mut lu, &p, &v1, &e) < 1e-11);
        assert_eq!(lu.nnz(), nnz);
        // Complex values on the same ordering.
        let mut lc = RefactorLu::<Complex64>::new(ord);
        let vc: Vec<Complex64> = v0
            .iter()
            .map(|&v| Complex64::new(v, 0.2 * v * rng.next()))
            .collect();
        let ec: Vec<Complex64> = e.iter().map(|&v| Complex64::new(v, -v)).collect();
        assert_eq!(lc.factor(&vc), Ok(Factored::Pivoted));
        assert!(solve_error(&mut lc, &p, &vc, &ec) < 1e-11);
        let vc1: Vec<Complex64> = vc.iter().map(|&v| v * Complex64::new(1.0, 0.01)).collect();
        assert_eq!(lc.factor(&vc1), Ok(Factored::Refactored));
        assert!(solve_error(&mut lc, &p, &vc1, &ec) < 1e-11);
        assert_eq!(
            lc.counts,
            FactorCounts {
                pivoted: 1,
                refactored: 1,
                fallbacks: 0
            }
        );
    }

    /// A kept pivot that becomes small against its column is refused: the matrix is
    /// factored again with pivoting, and solves.
    #[test]
    fn a_small_kept_pivot_falls_back_to_pivoting() {
        // [[d, 1], [1, -1]] in its natural order: the diagonal pivot d = 1 is kept
        // first; d = 1e-6 fails the check (1e-6 < 1e-3 * 1) and the rows are swapped.
        let p = SparsePattern::from_entries(2, &[(0, 1), (1, 0)]).unwrap();
        let ord = Ordering {
            pattern: p.clone(),
            q: vec![0, 1],
        };
        let mut lu = RefactorLu::<f64>::new(Arc::new(ord));
        let at = |d: f64| {
            let mut v = vec![1.0; p.nnz()];
            v[p.diag(0)] = d;
            v[p.diag(1)] = -1.0;
            v
        };
        let e = [2.0, -3.0];
        assert_eq!(lu.factor(&at(1.0)), Ok(Factored::Pivoted));
        assert!(solve_error(&mut lu, &p, &at(1.0), &e) < 1e-12);
        assert_eq!(lu.factor(&at(0.5)), Ok(Factored::Refactored));
        assert!(solve_error(&mut lu, &p, &at(0.5), &e) < 1e-12);
        assert_eq!(lu.factor(&at(1e-6)), Ok(Factored::Pivoted));
        assert_eq!(lu.counts.fallbacks, 1);
        assert!(solve_error(&mut lu, &p, &at(1e-6), &e) < 1e-12);
        assert_eq!(lu.perm, [1, 0]);
        // The pivot sequence kept now is the swapped one: d = 0 refactors on it.
        assert_eq!(lu.factor(&at(0.0)), Ok(Factored::Refactored));
        assert!(solve_error(&mut lu, &p, &at(0.0), &e) < 1e-12);
    }

    /// A column without a nonzero candidate is reported by its unknown, with and without
    /// a kept structure.
    #[test]
    fn a_singular_matrix_names_its_column() {
        // Column 1 of [[1, 0], [0, 0]] (the diagonal stored, zero).
        let p = SparsePattern::from_entries(2, &[]).unwrap();
        let mut lu = RefactorLu::<f64>::new(Arc::new(Ordering::new(&p).unwrap()));
        assert_eq!(lu.factor(&[1.0, 0.0]), Err(1));
        assert_eq!(lu.factor(&[1.0, 2.0]), Ok(Factored::Pivoted));
        assert_eq!(lu.factor(&[0.0, 2.0]), Err(0));
        assert_eq!(lu.factor(&[3.0, 2.0]), Ok(Factored::Pivoted));
    }

    /// Solvers on one pattern share its ordering; another pattern has its own.
    #[test]
    fn orderings_are_shared_by_pattern() {
        let p = SparsePattern::from_entries(3, &[(0, 2), (2, 1)]).unwrap();
        let q = SparsePattern::from_entries(3, &[(1, 2)]).unwrap();
        let a = Ordering::shared(&p).unwrap();
        let b = Ordering::shared(&p.clone()).unwrap();
        let c = Ordering::shared(&q).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert!(!Arc::ptr_eq(&a, &c));
        assert_eq!(*a, Ordering::new(&p).unwrap());
    }
}
