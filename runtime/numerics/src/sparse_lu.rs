//! A real sparse LU on a fixed [`SparsePattern`], for callers outside the integrator
//! (e.g. a Newton iteration over a sparse Jacobian): faer's sparse LU with its COLAMD
//! column ordering and partial pivoting by rows, the symbolic analysis once per pattern,
//! a numeric factorization per [`SparseLu::factor`]. Also [`lu_fill`], the number of
//! nonzeros of the factors `L + U` of a matrix on a pattern (a measure of fill-in).

use crate::sparse::SparsePattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::simplicial::{
    SimplicialLu, factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch,
};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

/// Why a sparse factorization failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SparseLuError {
    /// The symbolic analysis failed (out of memory).
    #[error("sparse LU symbolic analysis failed: {0}")]
    Symbolic(String),
    /// `values` does not have one entry per stored position of the pattern.
    #[error("{got} values for a pattern with {expected} entries")]
    Values {
        /// Entries of the pattern.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// The matrix is structurally singular at this column (unknown), or a numeric
    /// failure (column 0).
    #[error("sparse LU: singular matrix at column {column}")]
    Singular {
        /// Column (unknown) where the factorization broke down.
        column: usize,
    },
}

fn symbolic_ref(p: &SparsePattern) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(p.n(), p.n(), p.col_ptr(), None, p.row_idx())
}

/// The symbolic analysis of [`SparseLu`] (the load flows' Newton steps): COLAMD and
/// faer's supernodal factorization whatever the size. Its numeric factorization follows
/// the structure the symbolic analysis fixed; the simplicial one (faer's choice for
/// sparse power-network matrices) searches each column's reach again at every
/// factorization, which made the load flows of a 2,000-bus system a third of its
/// simulation. (It allocates at every factorization, so the integrator's iteration
/// matrices keep the simplicial one.)
fn symbolic_params() -> faer::sparse::linalg::lu::LuSymbolicParams<'static> {
    faer::sparse::linalg::lu::LuSymbolicParams {
        supernodal_flop_ratio_threshold:
            faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
        ..Default::default()
    }
}

/// A real sparse LU on one pattern.
pub struct SparseLu {
    pattern: SparsePattern,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    mem: MemBuffer,
}

impl SparseLu {
    /// The symbolic analysis of `pattern`.
    pub fn new(pattern: &SparsePattern) -> Result<Self, SparseLuError> {
        let symbolic = factorize_symbolic_lu(symbolic_ref(pattern), symbolic_params())
            .map_err(|e| SparseLuError::Symbolic(format!("{e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Ok(SparseLu {
            pattern: pattern.clone(),
            symbolic,
            numeric: NumericLu::new(),
            mem: MemBuffer::new(req),
        })
    }

    /// Factor the matrix with `values` on the pattern (column by column, as
    /// [`SparsePattern`] stores them).
    pub fn factor(&mut self, values: &[f64]) -> Result<(), SparseLuError> {
        if values.len() != self.pattern.nnz() {
            return Err(SparseLuError::Values {
                expected: self.pattern.nnz(),
                got: values.len(),
            });
        }
        let sym = symbolic_ref(&self.pattern);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                SparseColMatRef::new(sym, values),
                Par::Seq,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .map(|_| ())
            .map_err(|e| {
                let column = match e {
                    faer::sparse::linalg::LuError::SymbolicSingular { index } => {
                        self.symbolic.col_perm().arrays().0
                            [index.min(self.pattern.n().saturating_sub(1))]
                    }
                    faer::sparse::linalg::LuError::Generic(_) => 0,
                };
                SparseLuError::Singular { column }
            })
    }

    /// Solve `A x = b` in place with the last factorization (a numerically singular
    /// matrix gives non-finite values).
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let n = b.len();
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
    }
}

/// Nonzeros of `L` plus those of `U` (the unit diagonal of `L` counted once, in `U`)
/// of the matrix with `values` on `pattern`, factored with the same COLAMD column
/// ordering as [`SparseLu`] by faer's simplicial LU (the supernodal LU faer picks for
/// large matrices has the same structure, stored with some explicit zeros). Compare
/// with [`SparsePattern::nnz`] for the fill-in.
pub fn lu_fill(pattern: &SparsePattern, values: &[f64]) -> Result<usize, SparseLuError> {
    if values.len() != pattern.nnz() {
        return Err(SparseLuError::Values {
            expected: pattern.nnz(),
            got: values.len(),
        });
    }
    let n = pattern.n();
    let symbolic = factorize_symbolic_lu(symbolic_ref(pattern), Default::default())
        .map_err(|e| SparseLuError::Symbolic(format!("{e:?}")))?;
    let mut mem = MemBuffer::new(factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n));
    let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
    let mut lu = SimplicialLu::<usize, f64>::new();
    factorize_simplicial_numeric_lu(
        &mut perm,
        &mut perm_inv,
        &mut lu,
        SparseColMatRef::new(symbolic_ref(pattern), values),
        symbolic.col_perm(),
        MemStack::new(&mut mem),
    )
    .map_err(|_| SparseLuError::Singular { column: 0 })?;
    let l = lu.l_factor_unsorted().compute_nnz();
    let u = lu.u_factor_unsorted().compute_nnz();
    Ok(l + u - n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal system solved against a hand-checked solution; its LU has no fill.
    #[test]
    fn tridiagonal_solve_and_fill() {
        let n = 6;
        let mut entries = Vec::new();
        for i in 1..n {
            entries.push((i, i - 1));
            entries.push((i - 1, i));
        }
        let p = SparsePattern::from_entries(n, &entries).unwrap();
        // Column of each stored entry.
        let col_of: Vec<usize> = (0..p.nnz())
            .map(|k| p.col_ptr().partition_point(|&c| c <= k) - 1)
            .collect();
        let vals: Vec<f64> = (0..p.nnz())
            .map(|k| {
                if p.row_idx()[k] == col_of[k] {
                    4.0
                } else {
                    -1.0
                }
            })
            .collect();
        let x: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        // b = A x.
        let mut b = vec![0.0; n];
        for (k, (&r, &c)) in p.row_idx().iter().zip(&col_of).enumerate() {
            b[r] += vals[k] * x[c];
        }
        let mut lu = SparseLu::new(&p).unwrap();
        lu.factor(&vals).unwrap();
        lu.solve_in_place(&mut b);
        for (a, e) in b.iter().zip(&x) {
            assert!((a - e).abs() < 1e-13, "{a} vs {e}");
        }
        // COLAMD orders for `A^T A`: a little fill on a band, never more than its width.
        let fill = lu_fill(&p, &vals).unwrap();
        assert!(fill >= p.nnz() && fill <= p.nnz() + n, "fill {fill}");
        assert!(matches!(
            lu.factor(&vals[1..]),
            Err(SparseLuError::Values { .. })
        ));
    }

    /// An arrow matrix (dense first row and column) eliminated in its natural order fills
    /// in completely (`n²` entries); COLAMD orders the dense column late.
    #[test]
    fn arrow_matrix_fill_is_ordered_away() {
        let n = 8;
        let mut entries = Vec::new();
        for i in 1..n {
            entries.push((i, 0));
            entries.push((0, i));
        }
        let p = SparsePattern::from_entries(n, &entries).unwrap();
        let vals: Vec<f64> = (0..p.nnz())
            .map(|k| if p.row_idx()[k] == 0 { 1.0 } else { 10.0 })
            .collect();
        let fill = lu_fill(&p, &vals).unwrap();
        assert!(fill < n * n / 2, "fill {fill}, pattern {}", p.nnz());
    }
}
