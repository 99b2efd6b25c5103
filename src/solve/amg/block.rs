//! The finest level's matrix in 3 × 3 blocks of f32 for the cycle's products.
//!
//! A hex wall's matrix couples nodes, three equations each: rows 3k, 3k + 1, 3k + 2
//! have the same columns, in triples 3j, 3j + 1, 3j + 2. Stored as blocks B_kj, y = A x is
//! y_k = Σ_j B_kj x_j with one column index per nine values: 4 + 4/9 bytes per entry
//! against 12 for f64 CSR with 32-bit indices (8 for f32 CSR). The products of the cycle
//! are bound by memory traffic, so this is their cost (measured in notes/benchmarks.md,
//! "Session 31").

use rayon::prelude::*;

use super::csr::{Csr, Index};

/// Block rows in one parallel task (12,288 equations, as `csr::ROWS_PER_TASK` rows).
const BLOCK_ROWS_PER_TASK: usize = 4096;

pub struct Block3 {
    row_ptr: Vec<usize>,
    col_idx: Vec<Index>,
    /// Row-major 3 × 3 blocks.
    values: Vec<[f32; 9]>,
}

impl Block3 {
    /// The blocks of `a` when its equations come in node triples as the module doc says;
    /// None otherwise (a node with one or two of its three equations, or equations not
    /// numbered node by node).
    pub fn from_csr(a: &Csr) -> Option<Block3> {
        if !a.n_rows.is_multiple_of(3) || a.n_cols != a.n_rows {
            return None;
        }
        let n_blocks = a.n_rows / 3;
        let mut row_ptr = Vec::with_capacity(n_blocks + 1);
        row_ptr.push(0);
        let mut col_idx = Vec::with_capacity(a.nnz() / 9);
        for k in 0..n_blocks {
            let cols: [&[Index]; 3] =
                std::array::from_fn(|c| &a.col_idx[a.row_ptr[3 * k + c]..a.row_ptr[3 * k + c + 1]]);
            if cols[1] != cols[0] || cols[2] != cols[0] || !cols[0].len().is_multiple_of(3) {
                return None;
            }
            for triple in cols[0].chunks_exact(3) {
                if !triple[0].is_multiple_of(3) || triple[1] != triple[0] + 1 || triple[2] != triple[0] + 2 {
                    return None;
                }
                col_idx.push(triple[0] / 3);
            }
            row_ptr.push(col_idx.len());
        }
        let mut blocks = Block3 {
            values: vec![[0.0; 9]; col_idx.len()],
            row_ptr,
            col_idx,
        };
        blocks.refill(a);
        Some(blocks)
    }

    /// New values from `a`, whose pattern `from_csr` accepted.
    pub fn refill(&mut self, a: &Csr) {
        let Block3 { row_ptr, values, .. } = self;
        for k in 0..row_ptr.len() - 1 {
            for r in 0..3 {
                let start = a.row_ptr[3 * k + r];
                for (m, block) in values[row_ptr[k]..row_ptr[k + 1]].iter_mut().enumerate() {
                    for c in 0..3 {
                        block[3 * r + c] = a.values[start + 3 * m + c] as f32;
                    }
                }
            }
        }
    }

    /// y = A x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(3 * BLOCK_ROWS_PER_TASK)
            .enumerate()
            .for_each(|(chunk, ys)| {
                let first = chunk * BLOCK_ROWS_PER_TASK;
                for (k, yk) in ys.chunks_exact_mut(3).enumerate() {
                    let range = self.row_ptr[first + k]..self.row_ptr[first + k + 1];
                    let mut sum = [0.0f64; 3];
                    for (&j, block) in self.col_idx[range.clone()].iter().zip(&self.values[range]) {
                        let xj = &x[3 * j as usize..3 * j as usize + 3];
                        for r in 0..3 {
                            sum[r] += f64::from(block[3 * r]) * xj[0]
                                + f64::from(block[3 * r + 1]) * xj[1]
                                + f64::from(block[3 * r + 2]) * xj[2];
                        }
                    }
                    yk.copy_from_slice(&sum);
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::linear::LowerPattern;

    /// `nodes` nodes in a chain, three equations each, every node coupled to the next.
    fn chain(nodes: usize) -> Csr {
        let n = 3 * nodes;
        let mut entries = Vec::new();
        for i in 0..n {
            for j in 0..i {
                if i / 3 == j / 3 || i / 3 == j / 3 + 1 {
                    entries.push((i, j));
                }
            }
        }
        let pattern = LowerPattern::from_entries(n, entries);
        let values: Vec<f64> = (0..pattern.row_idx.len()).map(|k| 1.0 + 0.37 * k as f64).collect();
        Csr::from_lower(&pattern, &values)
    }

    /// The block product is the CSR product of the f32-rounded values: the same sums of
    /// the same products in another order, so within a few ulps of f64 (1e-14 relative).
    #[test]
    fn the_block_product_is_the_product_of_the_rounded_matrix() {
        let a = chain(4);
        let blocks = Block3::from_csr(&a).expect("node triples");
        let x: Vec<f64> = (0..12).map(|i| (i as f64 * 0.7).sin()).collect();
        let (mut y_blocks, mut y_csr) = (vec![0.0; 12], vec![0.0; 12]);
        blocks.mul(&x, &mut y_blocks);
        a.mul_values(&a.values_f32(), &x, &mut y_csr);
        for (i, (u, v)) in y_blocks.iter().zip(&y_csr).enumerate() {
            assert!((u - v).abs() <= 1e-14 * v.abs().max(1.0), "row {i}: {u} against {v}");
        }
    }

    /// A matrix whose rows of one node have different columns (a scalar chain of 12
    /// unknowns: row 0 couples to 1, row 1 to 0 and 2) is refused, and the caller keeps
    /// the CSR product.
    #[test]
    fn a_matrix_not_in_node_triples_is_refused() {
        let pattern = LowerPattern::from_entries(12, (1..12).map(|i| (i, i - 1)).collect());
        let values = vec![1.0; pattern.row_idx.len()];
        assert!(Block3::from_csr(&Csr::from_lower(&pattern, &values)).is_none());
    }
}
