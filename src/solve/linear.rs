//! Sparse symmetric positive-definite solves with faer: the symbolic Cholesky analysis
//! (fill-reducing ordering, supernodal structure) is done once per sparsity pattern; each
//! Newton iteration refactors the values into buffers this type owns. The ordering is
//! AMD unless the caller gives one (`solve::ordering`: nested dissection on the mesh).
//!
//! A matrix that is not numerically positive definite reports its failing pivot, which
//! the Newton driver reads as "shift the matrix and try again".

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::solve::ordering::Ordering;

/// Lower-triangle CSC pattern of a symmetric matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct LowerPattern {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl LowerPattern {
    /// Build from (row, col) pairs with row >= col; duplicates are merged.
    pub fn from_entries(n: usize, mut entries: Vec<(usize, usize)>) -> LowerPattern {
        for i in 0..n {
            entries.push((i, i));
        }
        entries.sort_unstable_by_key(|&(r, c)| (c, r));
        entries.dedup();
        let mut col_ptr = vec![0; n + 1];
        for &(_, c) in &entries {
            col_ptr[c + 1] += 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx = entries.iter().map(|&(r, _)| r).collect();
        LowerPattern { n, col_ptr, row_idx }
    }

    /// Position of entry (row, col), row >= col, in the values array.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let start = self.col_ptr[col];
        let rows = &self.row_idx[start..self.col_ptr[col + 1]];
        rows.binary_search(&row).ok().map(|k| start + k)
    }

    /// Positions of the diagonal entries.
    pub fn diagonal_positions(&self) -> Vec<usize> {
        (0..self.n)
            .map(|i| self.position(i, i).expect("diagonal is in the pattern"))
            .collect()
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    /// y = A x for the symmetric matrix whose lower triangle is `values`.
    pub fn symmetric_mul(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..self.n {
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                let r = self.row_idx[k];
                y[r] += values[k] * x[c];
                if r != c {
                    y[c] += values[k] * x[r];
                }
            }
        }
    }
}

/// The matrix was not positive definite: the pivot at `index` (in the permuted order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("matrix not positive definite (pivot {index})")]
pub struct NotPositiveDefinite {
    pub index: usize,
}

/// A reusable sparse Cholesky factorisation.
pub struct SparseCholesky {
    pattern: LowerPattern,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_buffer: MemBuffer,
    solve_buffer: MemBuffer,
    factored: bool,
    /// Parallelism of the numeric factorisation (sequential unless set).
    par: Par,
}

impl SparseCholesky {
    /// Symbolic analysis of the pattern (done once), AMD ordering.
    pub fn new(pattern: LowerPattern) -> SparseCholesky {
        SparseCholesky::with_ordering(pattern, None)
    }

    /// Symbolic analysis with the given ordering (AMD when None).
    pub fn with_ordering(pattern: LowerPattern, ordering: Option<&Ordering>) -> SparseCholesky {
        let ord = match ordering {
            Some(o) => SymmetricOrdering::Custom(PermRef::new_checked(&o.forward, &o.inverse, pattern.n)),
            None => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(pattern.symbolic(), Side::Lower, ord, Default::default())
            .expect("symbolic Cholesky of a valid pattern");
        let par = Par::Seq;
        let factor_buffer = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
        let solve_buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par));
        let l_values = vec![0.0; symbolic.len_val()];
        SparseCholesky {
            pattern,
            symbolic,
            l_values,
            factor_buffer,
            solve_buffer,
            factored: false,
            par: Par::Seq,
        }
    }

    /// Run the numeric factorisation on `threads` rayon threads (1: sequential, the
    /// default, which the solver keeps because the cores are shared with the element
    /// loop and other jobs; measured in notes/benchmarks.md).
    pub fn set_threads(&mut self, threads: usize) {
        self.par = if threads > 1 { Par::rayon(threads) } else { Par::Seq };
        let scratch = self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(self.par, Default::default());
        self.factor_buffer = MemBuffer::new(scratch);
    }

    pub fn pattern(&self) -> &LowerPattern {
        &self.pattern
    }

    /// Number of nonzeros in the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Numeric factorisation of the lower-triangle `values`.
    pub fn factor(&mut self, values: &[f64]) -> Result<(), NotPositiveDefinite> {
        self.factored = false;
        let matrix = SparseColMatRef::new(self.pattern.symbolic(), values);
        let stack = MemStack::new(&mut self.factor_buffer);
        let result = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.l_values,
            matrix,
            Side::Lower,
            LltRegularization::default(),
            self.par,
            stack,
            Default::default(),
        );
        match result {
            Ok(_) => {
                self.factored = true;
                Ok(())
            }
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                Err(NotPositiveDefinite { index })
            }
        }
    }

    /// Whether the last factorisation succeeded (a solve is possible).
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Solve A x = rhs in place with the last successful factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before a successful factorisation");
        let n = rhs.len();
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.solve_buffer);
        LltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1-D Laplacian plus identity: SPD, with a known product.
    fn laplacian(n: usize) -> (LowerPattern, Vec<f64>) {
        let mut entries = Vec::new();
        for i in 1..n {
            entries.push((i, i - 1));
        }
        let pattern = LowerPattern::from_entries(n, entries);
        let mut values = vec![0.0; pattern.row_idx.len()];
        for c in 0..n {
            for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                values[k] = if pattern.row_idx[k] == c { 3.0 } else { -1.0 };
            }
        }
        (pattern, values)
    }

    #[test]
    fn solve_reproduces_the_right_hand_side() {
        let n = 50;
        let (pattern, values) = laplacian(n);
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; n];
        pattern.symmetric_mul(&values, &x, &mut b);
        let mut chol = SparseCholesky::new(pattern);
        chol.factor(&values).unwrap();
        chol.solve_in_place(&mut b);
        // Condition number of this matrix is below 5: errors near machine precision.
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn indefinite_matrix_is_reported() {
        let (pattern, mut values) = laplacian(10);
        let d = pattern.position(4, 4).unwrap();
        values[d] = -5.0;
        let mut chol = SparseCholesky::new(pattern);
        assert!(chol.factor(&values).is_err());
    }
}
