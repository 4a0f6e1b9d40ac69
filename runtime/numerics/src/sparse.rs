//! The structure of a sparse Jacobian: a compressed-column (CSC) pattern that a
//! [`crate::DaeSystem`] can offer ([`crate::DaeSystem::jacobian_pattern`]) so that the
//! integrator factors its iteration matrices with a sparse LU instead of a dense one.
//!
//! The pattern always holds the diagonal (the iteration matrices `(s/h) M - J` put the
//! shift there, and the consistency solve puts ones on the differential rows), sorted
//! row indices within each column and no duplicates. Values of a Jacobian on this
//! pattern are one `f64` per entry, column by column ([`SparsePattern::nnz`] of them).

/// A square CSC pattern with the diagonal, sorted and duplicate-free.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SparsePattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Position of the diagonal entry of each column.
    diag: Vec<usize>,
}

impl SparsePattern {
    /// The pattern of an `n x n` matrix with nonzeros at `entries` (`(row, col)`, any
    /// order, duplicates allowed) and on the diagonal. `None` when an entry is out of
    /// range.
    pub fn from_entries(n: usize, entries: &[(usize, usize)]) -> Option<Self> {
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        for &(r, c) in entries {
            if r >= n || c >= n {
                return None;
            }
            cols[c].push(r);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut diag = Vec::with_capacity(n);
        col_ptr.push(0);
        for (j, mut rows) in cols.into_iter().enumerate() {
            rows.sort_unstable();
            rows.dedup();
            let at = rows.binary_search(&j).expect("the diagonal was added");
            diag.push(row_idx.len() + at);
            row_idx.extend_from_slice(&rows);
            col_ptr.push(row_idx.len());
        }
        Some(SparsePattern {
            n,
            col_ptr,
            row_idx,
            diag,
        })
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Column pointers (`n + 1`).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row index of each entry.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// Position of the diagonal entry of column `j`.
    pub fn diag(&self, j: usize) -> usize {
        self.diag[j]
    }

    /// Position of entry `(row, col)` in the values, `None` when it is not stored.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        if col >= self.n {
            return None;
        }
        let (a, b) = (self.col_ptr[col], self.col_ptr[col + 1]);
        self.row_idx[a..b].binary_search(&row).ok().map(|k| a + k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_sorts_dedups_and_adds_the_diagonal() {
        let p = SparsePattern::from_entries(3, &[(2, 0), (1, 0), (2, 0), (0, 2)]).unwrap();
        assert_eq!(p.col_ptr(), &[0, 3, 4, 6]);
        assert_eq!(p.row_idx(), &[0, 1, 2, 1, 0, 2]);
        assert_eq!(p.diag(0), 0);
        assert_eq!(p.diag(1), 3);
        assert_eq!(p.diag(2), 5);
        assert_eq!(p.position(2, 0), Some(2));
        assert_eq!(p.position(2, 1), None);
        assert!(SparsePattern::from_entries(2, &[(2, 0)]).is_none());
    }
}
