//! Compressed sparse rows for the multigrid hierarchy: the full symmetric matrix built
//! from the solver's lower triangle, y = A x over rows in parallel, the transpose, and
//! the row-by-row (Gustavson) product C = A B with a dense accumulator per row.

use rayon::prelude::*;

use crate::solve::linear::LowerPattern;

/// Column index: 32 bits halve the index traffic of a product, which is bound by memory
/// bandwidth (a wall of 10⁶ unknowns has ~8 × 10⁷ entries).
pub type Index = u32;

/// Rows in one parallel task: large enough that a task outweighs its scheduling.
const ROWS_PER_TASK: usize = 4096;

/// Coarse rows per task of the Galerkin product: ~680 aggregates of six, a patch whose
/// halo (the fine rows recomputed by two tasks) is a small part of it on a sheet
/// (measured at the study's phantom: 54,200 fine rows per task, 1.23× the rows once).
/// Smaller where that would leave fewer than four tasks per thread.
const COARSE_ROWS_PER_TASK: usize = 4096;

fn coarse_rows_per_task(n_coarse: usize) -> usize {
    let tasks = 4 * rayon::current_num_threads();
    COARSE_ROWS_PER_TASK.min(n_coarse.div_ceil(tasks)).max(1)
}

/// Rows of a product in the making: their lengths, columns and values in order.
#[derive(Default)]
struct Rows {
    lengths: Vec<usize>,
    cols: Vec<Index>,
    values: Vec<f64>,
}

/// One row of a sparse product at a time (Gustavson): a dense accumulator over the
/// columns, the columns it touched, emitted sorted.
struct RowProduct {
    accumulator: Vec<f64>,
    occupied: Vec<bool>,
    touched: Vec<usize>,
}

impl RowProduct {
    fn new(n_cols: usize) -> RowProduct {
        RowProduct {
            accumulator: vec![0.0; n_cols],
            occupied: vec![false; n_cols],
            touched: Vec::new(),
        }
    }

    /// Add Σ_k a_k · other(k, :) over the (k, a_k) of `terms`.
    fn accumulate(&mut self, other: &Csr, terms: impl Iterator<Item = (usize, f64)>) {
        for (k, a) in terms {
            let (b_cols, b_vals) = other.row(k);
            for (&j, &b) in b_cols.iter().zip(b_vals) {
                let j = j as usize;
                if !self.occupied[j] {
                    self.occupied[j] = true;
                    self.touched.push(j);
                }
                self.accumulator[j] += a * b;
            }
        }
    }

    /// Write the accumulated row at the columns `cols` (the row's pattern, which the
    /// product's structure fixes) into `values`, and clear the accumulator.
    fn emit_into(&mut self, cols: &[Index], values: &mut [f64]) {
        debug_assert_eq!(cols.len(), self.touched.len(), "a product's row keeps its pattern");
        for (&j, v) in cols.iter().zip(values.iter_mut()) {
            *v = self.accumulator[j as usize];
        }
        for &j in &self.touched {
            self.accumulator[j] = 0.0;
            self.occupied[j] = false;
        }
        self.touched.clear();
    }

    /// Append the accumulated row to `out` and clear the accumulator.
    fn emit(&mut self, out: &mut Rows) {
        self.touched.sort_unstable();
        out.lengths.push(self.touched.len());
        for &j in &self.touched {
            out.cols.push(j as Index);
            out.values.push(self.accumulator[j]);
            self.accumulator[j] = 0.0;
            self.occupied[j] = false;
        }
        self.touched.clear();
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Csr {
    pub n_rows: usize,
    pub n_cols: usize,
    pub row_ptr: Vec<usize>,
    pub col_idx: Vec<Index>,
    pub values: Vec<f64>,
}

impl Csr {
    /// Both triangles of the symmetric matrix whose lower triangle is `values` on `pattern`.
    pub fn from_lower(pattern: &LowerPattern, values: &[f64]) -> Csr {
        let n = pattern.n;
        let mut count = vec![0usize; n + 1];
        for c in 0..n {
            for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
                count[r + 1] += 1;
                if r != c {
                    count[c + 1] += 1;
                }
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let row_ptr = count.clone();
        let mut next = count;
        let nnz = row_ptr[n];
        let (mut col_idx, mut vals) = (vec![0 as Index; nnz], vec![0.0; nnz]);
        // Columns in increasing order put each row's entries in increasing column order:
        // row r receives (r, c) for c < r from column c's lower part, in order of c, then
        // its own column's entries (r' ≥ r) as (r, r') after them.
        for c in 0..n {
            for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                let r = pattern.row_idx[k];
                col_idx[next[r]] = c as Index;
                vals[next[r]] = values[k];
                next[r] += 1;
                if r != c {
                    col_idx[next[c]] = r as Index;
                    vals[next[c]] = values[k];
                    next[c] += 1;
                }
            }
        }
        Csr {
            n_rows: n,
            n_cols: n,
            row_ptr,
            col_idx,
            values: vals,
        }
    }

    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    fn row(&self, i: usize) -> (&[Index], &[f64]) {
        let range = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col_idx[range.clone()], &self.values[range])
    }

    /// y = A x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        self.mul_values(&self.values, x, y);
    }

    /// y = A x with `values` (f64, or the f32 copy the cycle reads) on this pattern.
    pub fn mul_values<V: Copy + Sync>(&self, values: &[V], x: &[f64], y: &mut [f64])
    where
        f64: From<V>,
    {
        y.par_chunks_mut(ROWS_PER_TASK).enumerate().for_each(|(chunk, ys)| {
            let first = chunk * ROWS_PER_TASK;
            for (k, yi) in ys.iter_mut().enumerate() {
                let range = self.row_ptr[first + k]..self.row_ptr[first + k + 1];
                let (cols, vals) = (&self.col_idx[range.clone()], &values[range]);
                *yi = cols.iter().zip(vals).map(|(&j, &a)| f64::from(a) * x[j as usize]).sum();
            }
        });
    }

    /// y = Aᵀ x (`mul_transpose_values` with the f64 values).
    pub fn mul_transpose(&self, x: &[f64], y: &mut [f64], partial: &mut [Vec<f64>]) {
        self.mul_transpose_values(&self.values, x, y, partial);
    }

    /// y = Aᵀ x without a stored transpose, with `values` on this pattern: one share of
    /// the rows per accumulator of `partial` (one per thread, each n_cols long), the
    /// accumulators summed into y (y is short: the coarse level's).
    pub fn mul_transpose_values<V: Copy + Sync>(&self, values: &[V], x: &[f64], y: &mut [f64], partial: &mut [Vec<f64>])
    where
        f64: From<V>,
    {
        let share = self.n_rows.div_ceil(partial.len().max(1)).max(1);
        x.par_chunks(share)
            .zip(partial.par_iter_mut())
            .enumerate()
            .for_each(|(part, (xs, acc))| {
                acc.fill(0.0);
                let first = part * share;
                for (k, &xi) in xs.iter().enumerate() {
                    let range = self.row_ptr[first + k]..self.row_ptr[first + k + 1];
                    for (&j, &a) in self.col_idx[range.clone()].iter().zip(&values[range]) {
                        acc[j as usize] += f64::from(a) * xi;
                    }
                }
            });
        let used = self.n_rows.div_ceil(share);
        y.par_chunks_mut(ROWS_PER_TASK).enumerate().for_each(|(chunk, ys)| {
            let first = chunk * ROWS_PER_TASK;
            for (k, yj) in ys.iter_mut().enumerate() {
                *yj = partial[..used].iter().map(|acc| acc[first + k]).sum();
            }
        });
    }

    /// The values rounded to f32, for the products of the cycle (`Level::single`).
    pub fn values_f32(&self) -> Vec<f32> {
        self.values.iter().map(|&v| v as f32).collect()
    }

    /// The diagonal (zero where a row has no diagonal entry).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n_rows)
            .map(|i| {
                let (cols, vals) = self.row(i);
                cols.binary_search(&(i as Index)).map(|k| vals[k]).unwrap_or(0.0)
            })
            .collect()
    }

    pub fn transpose(&self) -> Csr {
        let mut count = vec![0usize; self.n_cols + 1];
        for &j in &self.col_idx {
            count[j as usize + 1] += 1;
        }
        for j in 0..self.n_cols {
            count[j + 1] += count[j];
        }
        let row_ptr = count.clone();
        let mut next = count;
        let mut col_idx = vec![0 as Index; self.nnz()];
        let mut values = vec![0.0; self.nnz()];
        for i in 0..self.n_rows {
            let (cols, vals) = self.row(i);
            for (&j, &a) in cols.iter().zip(vals) {
                let j = j as usize;
                col_idx[next[j]] = i as Index;
                values[next[j]] = a;
                next[j] += 1;
            }
        }
        Csr {
            n_rows: self.n_cols,
            n_cols: self.n_rows,
            row_ptr,
            col_idx,
            values,
        }
    }

    /// C = self · other, rows in parallel; each row's columns sorted.
    pub fn mul_sparse(&self, other: &Csr) -> Csr {
        assert_eq!(self.n_cols, other.n_rows, "inner dimensions of a sparse product");
        let chunks: Vec<Rows> = (0..self.n_rows.div_ceil(ROWS_PER_TASK))
            .into_par_iter()
            .map(|chunk| {
                let rows = chunk * ROWS_PER_TASK..((chunk + 1) * ROWS_PER_TASK).min(self.n_rows);
                let mut product = RowProduct::new(other.n_cols);
                let mut out = Rows::default();
                for i in rows {
                    let (a_cols, a_vals) = self.row(i);
                    let terms = a_cols.iter().zip(a_vals).map(|(&k, &a)| (k as usize, a));
                    product.accumulate(other, terms);
                    product.emit(&mut out);
                }
                out
            })
            .collect();
        Csr::from_row_chunks(self.n_rows, other.n_cols, chunks)
    }

    /// A_c = Pᵀ A P (self = A), by chunks of coarse rows: a chunk forms the rows of A P
    /// that its columns of P touch, keeps them for the chunk only, and sums each coarse row
    /// c = Σᵢ P(i, c) (A P)(i, :). A P whole would be the setup's largest array (at the
    /// study's phantom ~10⁸ entries); a chunk's rows are recomputed where chunks meet.
    pub fn galerkin_product(&self, p: &Csr) -> Csr {
        assert_eq!(self.n_cols, p.n_rows, "inner dimensions of a Galerkin product");
        let pt = p.transpose();
        let per_task = coarse_rows_per_task(pt.n_rows);
        let chunks: Vec<Rows> = (0..pt.n_rows.div_ceil(per_task))
            .into_par_iter()
            .map(|chunk| {
                let coarse_rows = chunk * per_task..((chunk + 1) * per_task).min(pt.n_rows);
                let (local_of, ap, mut product) = self.fine_rows_of_ap(p, &pt, coarse_rows.clone());
                let mut out = Rows::default();
                for c in coarse_rows {
                    accumulate_coarse_row(&mut product, &pt, c, &local_of, &ap);
                    product.emit(&mut out);
                }
                out
            })
            .collect();
        Csr::from_row_chunks(p.n_cols, p.n_cols, chunks)
    }

    /// New values on the same pattern: those of the symmetric matrix whose lower triangle
    /// is `values` on `pattern` (the pattern `from_lower` built this matrix from).
    pub fn refill_from_lower(&mut self, pattern: &LowerPattern, values: &[f64]) {
        debug_assert_eq!(pattern.n, self.n_rows);
        // The order of `from_lower`, so that every value lands where its column index is.
        let mut next = self.row_ptr.clone();
        for c in 0..pattern.n {
            for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                let r = pattern.row_idx[k];
                self.values[next[r]] = values[k];
                next[r] += 1;
                if r != c {
                    self.values[next[c]] = values[k];
                    next[c] += 1;
                }
            }
        }
    }

    /// `out` ← self · other on `out`'s pattern, which must be the product's (as
    /// `mul_sparse` made it from matrices of these patterns).
    pub fn mul_sparse_into(&self, other: &Csr, out: &mut Csr) {
        assert_eq!(self.n_cols, other.n_rows, "inner dimensions of a sparse product");
        let Csr {
            row_ptr,
            col_idx,
            values,
            ..
        } = out;
        row_chunks_mut(row_ptr, values, ROWS_PER_TASK)
            .into_par_iter()
            .enumerate()
            .for_each(|(chunk, chunk_values)| {
                let rows = chunk * ROWS_PER_TASK..((chunk + 1) * ROWS_PER_TASK).min(self.n_rows);
                let offset = row_ptr[rows.start];
                let mut product = RowProduct::new(other.n_cols);
                for i in rows {
                    let (a_cols, a_vals) = self.row(i);
                    product.accumulate(other, a_cols.iter().zip(a_vals).map(|(&k, &a)| (k as usize, a)));
                    let range = row_ptr[i] - offset..row_ptr[i + 1] - offset;
                    product.emit_into(&col_idx[row_ptr[i]..row_ptr[i + 1]], &mut chunk_values[range]);
                }
            });
    }

    /// `out` ← Pᵀ A P (self = A) on `out`'s pattern, the Galerkin product's of matrices of
    /// these patterns, by the chunks of `galerkin_product`.
    pub fn galerkin_product_into(&self, p: &Csr, out: &mut Csr) {
        let pt = p.transpose();
        let Csr {
            row_ptr,
            col_idx,
            values,
            ..
        } = out;
        let per_task = coarse_rows_per_task(pt.n_rows);
        row_chunks_mut(row_ptr, values, per_task)
            .into_par_iter()
            .enumerate()
            .for_each(|(chunk, chunk_values)| {
                let coarse_rows = chunk * per_task..((chunk + 1) * per_task).min(pt.n_rows);
                let offset = row_ptr[coarse_rows.start];
                let (local_of, ap, mut product) = self.fine_rows_of_ap(p, &pt, coarse_rows.clone());
                for c in coarse_rows {
                    accumulate_coarse_row(&mut product, &pt, c, &local_of, &ap);
                    let range = row_ptr[c] - offset..row_ptr[c + 1] - offset;
                    product.emit_into(&col_idx[row_ptr[c]..row_ptr[c + 1]], &mut chunk_values[range]);
                }
            });
    }

    /// The rows of A P (self = A) that the coarse rows `coarse_rows` of Pᵀ touch, sorted by
    /// fine row: (each fine row's place among them, `u32::MAX` for the rows not touched;
    /// their rows of A P; the accumulator for the next product).
    fn fine_rows_of_ap(&self, p: &Csr, pt: &Csr, coarse_rows: std::ops::Range<usize>) -> (Vec<u32>, Csr, RowProduct) {
        let mut fine: Vec<usize> = coarse_rows
            .flat_map(|c| pt.row(c).0.iter().map(|&i| i as usize))
            .collect();
        fine.sort_unstable();
        fine.dedup();
        let mut local_of = vec![u32::MAX; self.n_rows];
        fine.iter().enumerate().for_each(|(m, &i)| local_of[i] = m as u32);
        let mut product = RowProduct::new(p.n_cols);
        let mut ap = Rows::default();
        for &i in &fine {
            let (a_cols, a_vals) = self.row(i);
            product.accumulate(p, a_cols.iter().zip(a_vals).map(|(&k, &a)| (k as usize, a)));
            product.emit(&mut ap);
        }
        let ap = Csr::from_row_chunks(fine.len(), p.n_cols, vec![ap]);
        (local_of, ap, product)
    }

    /// Rows built chunk by chunk, concatenated in order.
    fn from_row_chunks(n_rows: usize, n_cols: usize, chunks: Vec<Rows>) -> Csr {
        let mut row_ptr = Vec::with_capacity(n_rows + 1);
        row_ptr.push(0);
        let nnz: usize = chunks.iter().map(|c| c.cols.len()).sum();
        let (mut col_idx, mut values) = (Vec::with_capacity(nnz), Vec::with_capacity(nnz));
        for chunk in chunks {
            for len in chunk.lengths {
                row_ptr.push(row_ptr.last().copied().unwrap_or(0) + len);
            }
            col_idx.extend(chunk.cols);
            values.extend(chunk.values);
        }
        debug_assert_eq!(row_ptr.len(), n_rows + 1);
        Csr {
            n_rows,
            n_cols,
            row_ptr,
            col_idx,
            values,
        }
    }

    /// The lower triangle as the solver's pattern and values (for the coarsest level's
    /// Cholesky factor). The product P^T A P is symmetric up to rounding; its lower half is
    /// taken as the matrix.
    pub fn lower(&self) -> (LowerPattern, Vec<f64>) {
        let t = self.transpose();
        let n = self.n_rows;
        let mut col_ptr = vec![0usize; n + 1];
        let (mut row_idx, mut values) = (Vec::new(), Vec::new());
        // Column c of the lower triangle = row c of the transpose, entries with row ≥ c.
        for c in 0..n {
            let (rows, vals) = t.row(c);
            for (&r, &a) in rows.iter().zip(vals) {
                let r = r as usize;
                if r >= c {
                    row_idx.push(r);
                    values.push(a);
                }
            }
            col_ptr[c + 1] = row_idx.len();
        }
        (LowerPattern { n, col_ptr, row_idx }, values)
    }
}

/// Row c of Pᵀ (A P) into `product`: Σᵢ P(i, c) (A P)(i, :) over the fine rows i of
/// column c of P, whose rows of A P are `ap`'s rows `local_of[i]`.
fn accumulate_coarse_row(product: &mut RowProduct, pt: &Csr, c: usize, local_of: &[u32], ap: &Csr) {
    let (fine_rows, weights) = pt.row(c);
    let terms = fine_rows
        .iter()
        .zip(weights)
        .map(|(&i, &w)| (local_of[i as usize] as usize, w));
    product.accumulate(ap, terms);
}

/// `values` cut into the consecutive pieces that hold rows [k·rows, (k + 1)·rows) of a
/// matrix with `row_ptr`, for filling them in parallel.
fn row_chunks_mut<'a>(row_ptr: &[usize], values: &'a mut [f64], rows: usize) -> Vec<&'a mut [f64]> {
    let n_rows = row_ptr.len() - 1;
    let mut pieces = Vec::with_capacity(n_rows.div_ceil(rows));
    let mut rest = values;
    for first in (0..n_rows).step_by(rows) {
        let last = (first + rows).min(n_rows);
        let (piece, tail) = rest.split_at_mut(row_ptr[last] - row_ptr[first]);
        pieces.push(piece);
        rest = tail;
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 × 4 symmetric matrix with every kind of entry: diagonal, off-diagonal, empty.
    fn small() -> (LowerPattern, Vec<f64>, [[f64; 4]; 4]) {
        let dense = [
            [4.0, 1.0, 0.0, 2.0],
            [1.0, 5.0, 3.0, 0.0],
            [0.0, 3.0, 6.0, 0.0],
            [2.0, 0.0, 0.0, 7.0],
        ];
        let pattern = LowerPattern::from_entries(4, vec![(1, 0), (3, 0), (2, 1)]);
        let mut values = vec![0.0; pattern.row_idx.len()];
        for c in 0..4 {
            for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                values[k] = dense[pattern.row_idx[k]][c];
            }
        }
        (pattern, values, dense)
    }

    fn dense_of(a: &Csr) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; a.n_cols]; a.n_rows];
        for (i, row) in d.iter_mut().enumerate() {
            let (cols, vals) = a.row(i);
            for (&j, &v) in cols.iter().zip(vals) {
                row[j as usize] += v;
            }
        }
        d
    }

    #[test]
    fn the_full_matrix_and_its_products_match_the_dense_ones() {
        let (pattern, values, dense) = small();
        let a = Csr::from_lower(&pattern, &values);
        let d = dense_of(&a);
        for i in 0..4 {
            assert_eq!(d[i], dense[i].to_vec(), "row {i}");
            let (cols, _) = a.row(i);
            assert!(cols.windows(2).all(|w| w[0] < w[1]), "row {i} sorted");
        }
        let x = [1.0, -2.0, 0.5, 3.0];
        let mut y = [0.0; 4];
        a.mul(&x, &mut y);
        let mut yt = [0.0; 4];
        // Three accumulators for four rows: shares of two rows, the third left unused.
        a.mul_transpose(&x, &mut yt, &mut vec![vec![0.0; 4]; 3]);
        assert_eq!(y, yt, "a symmetric matrix: Aᵀx = Ax");
        let mut y_lower = [0.0; 4];
        pattern.symmetric_mul(&values, &x, &mut y_lower);
        assert_eq!(y, y_lower);
        // A² against the dense product: integer entries, so exact.
        let a2 = dense_of(&a.mul_sparse(&a));
        for i in 0..4 {
            for j in 0..4 {
                let expected: f64 = (0..4).map(|k| dense[i][k] * dense[k][j]).sum();
                assert_eq!(a2[i][j], expected, "({i}, {j})");
            }
        }
        // Pᵀ A P by chunks against the two products, with a rectangular P (4 × 2).
        let p = Csr {
            n_rows: 4,
            n_cols: 2,
            row_ptr: vec![0, 1, 3, 4, 5],
            col_idx: vec![0, 0, 1, 1, 0],
            values: vec![1.0, 0.5, 0.5, 1.0, 2.0],
        };
        let two_products = p.transpose().mul_sparse(&a.mul_sparse(&p));
        assert_eq!(a.galerkin_product(&p), two_products);
        let (lower_pattern, lower_values) = a.lower();
        assert_eq!(lower_pattern, pattern);
        assert_eq!(lower_values, values);
        assert_eq!(a.transpose(), a, "a symmetric matrix is its own transpose");
        assert_eq!(a.diagonal(), vec![4.0, 5.0, 6.0, 7.0]);
    }
}
