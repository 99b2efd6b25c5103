//! Aggregation and the tentative prolongator of smoothed aggregation (Vaněk, Mandel &
//! Brezina 1996).
//!
//! **Blocks.** The unknowns of one mesh node (on coarser levels: of one aggregate) form a
//! block; blocks I ≠ J are neighbours when the matrix couples them, strongly when
//! ‖A_IJ‖_F ≥ θ √(‖A_II‖_F ‖A_JJ‖_F).
//!
//! **Aggregates** (three passes): (1) a block whose strong neighbours are all free
//! starts an aggregate with them; (2) a block left over joins the aggregate of its
//! strongest aggregated neighbour; (3) what is still left forms aggregates with its free
//! neighbours (or alone).
//!
//! **Tentative prolongator.** The near-null space B (n × 6 on the finest level: the
//! three translations and the three rotations ω × (x − x̄) of the nodes) restricted to
//! an aggregate's rows is orthonormalised, B_a = Q_a R_a (modified Gram–Schmidt, twice,
//! dropping the columns that B_a does not span, e.g. the rotations of a single node).
//! P_tent holds the Q_a as its block columns, so P_tent R = B: the coarse space
//! reproduces the rigid motions exactly, and the coarse level's near-null space is R.

use rayon::prelude::*;

use super::csr::{Csr, Index};

/// A column of B_a counts as spanned by the ones before it when Gram–Schmidt leaves less
/// than this fraction of its norm (rounding leaves ~1e-15 of a dependent column).
const DEPENDENT_COLUMN: f64 = 1e-8;

/// Which aggregate each block belongs to, and how many aggregates there are.
#[derive(Debug, Clone, PartialEq)]
pub struct Aggregates {
    pub of_block: Vec<usize>,
    pub count: usize,
}

/// The strongly coupled neighbours of every block (strength ≥ `threshold`, see above),
/// with the strength of each coupling.
pub fn strong_neighbours(a: &Csr, block_of: &[usize], n_blocks: usize, threshold: f64) -> Vec<Vec<(usize, f64)>> {
    let mut rows_of = vec![Vec::new(); n_blocks];
    for (i, &b) in block_of.iter().enumerate() {
        rows_of[b].push(i);
    }
    // ‖A_IJ‖_F² accumulated over the block's rows, with a dense accumulator per block.
    let mut squared = vec![0.0; n_blocks];
    let mut touched = Vec::new();
    let mut couplings: Vec<Vec<(usize, f64)>> = Vec::with_capacity(n_blocks);
    for rows in &rows_of {
        for &i in rows {
            for k in a.row_ptr[i]..a.row_ptr[i + 1] {
                let j = block_of[a.col_idx[k] as usize];
                if squared[j] == 0.0 {
                    touched.push(j);
                }
                squared[j] += a.values[k] * a.values[k] + f64::MIN_POSITIVE;
            }
        }
        couplings.push(touched.iter().map(|&j| (j, squared[j].sqrt())).collect());
        touched.iter().for_each(|&j| squared[j] = 0.0);
        touched.clear();
    }
    let own: Vec<f64> = couplings
        .iter()
        .enumerate()
        .map(|(b, list)| list.iter().find(|(j, _)| *j == b).map_or(0.0, |&(_, s)| s))
        .collect();
    couplings
        .into_iter()
        .enumerate()
        .map(|(b, list)| {
            list.into_iter()
                .filter(|&(j, _)| j != b)
                .map(|(j, s)| (j, s / (own[b] * own[j]).sqrt().max(f64::MIN_POSITIVE)))
                .filter(|&(_, s)| s >= threshold)
                .collect()
        })
        .collect()
}

/// The three passes of the module doc over the strong graph.
pub fn aggregate(neighbours: &[Vec<(usize, f64)>]) -> Aggregates {
    const FREE: usize = usize::MAX;
    let n = neighbours.len();
    let mut of_block = vec![FREE; n];
    let mut count = 0;
    for b in 0..n {
        if of_block[b] == FREE && neighbours[b].iter().all(|&(j, _)| of_block[j] == FREE) {
            of_block[b] = count;
            neighbours[b].iter().for_each(|&(j, _)| of_block[j] = count);
            count += 1;
        }
    }
    let first_pass = of_block.clone();
    for b in 0..n {
        if of_block[b] != FREE {
            continue;
        }
        let strongest = neighbours[b]
            .iter()
            .filter(|&&(j, _)| first_pass[j] != FREE)
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some(&(j, _)) = strongest {
            of_block[b] = first_pass[j];
        }
    }
    for b in 0..n {
        if of_block[b] == FREE {
            of_block[b] = count;
            for &(j, _) in &neighbours[b] {
                if of_block[j] == FREE {
                    of_block[j] = count;
                }
            }
            count += 1;
        }
    }
    Aggregates { of_block, count }
}

/// The tentative prolongator and the coarse level's blocks and near-null space:
/// `(P_tent, coarse block_of, coarse B)`; `b` is row-major n × `modes`. Every row lies in
/// one aggregate, so its entries are that aggregate's kept columns, consecutive.
pub fn tentative_prolongator(
    aggregates: &Aggregates,
    block_of: &[usize],
    b: &[f64],
    modes: usize,
) -> (Csr, Vec<usize>, Vec<f64>) {
    let aggregate_of_row: Vec<usize> = block_of.iter().map(|&blk| aggregates.of_block[blk]).collect();
    let mut rows_of = vec![Vec::new(); aggregates.count];
    let mut local_of_row = vec![0; block_of.len()];
    for (i, &agg) in aggregate_of_row.iter().enumerate() {
        local_of_row[i] = rows_of[agg].len();
        rows_of[agg].push(i);
    }
    let factors: Vec<QrFactor> = rows_of.par_iter().map(|rows| orthonormalise(rows, b, modes)).collect();
    let mut first_column = Vec::with_capacity(aggregates.count);
    let (mut coarse_block_of, mut coarse_b) = (Vec::new(), Vec::new());
    for (agg, (q, r)) in factors.iter().enumerate() {
        first_column.push(coarse_block_of.len());
        coarse_block_of.extend(std::iter::repeat_n(agg, q.len()));
        r.iter().for_each(|r_row| coarse_b.extend(r_row));
    }
    let mut row_ptr = Vec::with_capacity(block_of.len() + 1);
    row_ptr.push(0);
    let (mut col_idx, mut values) = (Vec::new(), Vec::new());
    for (i, &agg) in aggregate_of_row.iter().enumerate() {
        let q = &factors[agg].0;
        for (col, q_col) in q.iter().enumerate() {
            col_idx.push((first_column[agg] + col) as Index);
            values.push(q_col[local_of_row[i]]);
        }
        row_ptr.push(col_idx.len());
    }
    let p = Csr {
        n_rows: block_of.len(),
        n_cols: coarse_block_of.len(),
        row_ptr,
        col_idx,
        values,
    };
    (p, coarse_block_of, coarse_b)
}

/// The kept columns of Q and the matching rows of R (`orthonormalise`).
type QrFactor = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// B restricted to `rows` = Q R: the kept orthonormal columns of Q (each over `rows`) and
/// the matching rows of R (each of length `modes`).
fn orthonormalise(rows: &[usize], b: &[f64], modes: usize) -> QrFactor {
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, c)| a * c).sum::<f64>();
    let mut q: Vec<Vec<f64>> = Vec::new();
    let mut r: Vec<Vec<f64>> = Vec::new();
    for mode in 0..modes {
        let mut v: Vec<f64> = rows.iter().map(|&i| b[i * modes + mode]).collect();
        let original = dot(&v, &v).sqrt();
        let mut coefficients = vec![0.0; q.len()];
        for _ in 0..2 {
            for (k, qk) in q.iter().enumerate() {
                let c = dot(qk, &v);
                coefficients[k] += c;
                v.iter_mut().zip(qk).for_each(|(vi, qi)| *vi -= c * qi);
            }
        }
        for (k, c) in coefficients.into_iter().enumerate() {
            r[k][mode] = c;
        }
        let norm = dot(&v, &v).sqrt();
        if norm > DEPENDENT_COLUMN * original && norm > 0.0 {
            v.iter_mut().for_each(|vi| *vi /= norm);
            q.push(v);
            let mut row = vec![0.0; modes];
            row[mode] = norm;
            r.push(row);
        }
    }
    (q, r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::linear::LowerPattern;

    /// A chain of `n` blocks of `size` unknowns, each coupled to the next.
    fn chain(n: usize, size: usize) -> (Csr, Vec<usize>) {
        let m = n * size;
        let mut entries = Vec::new();
        for i in 0..m {
            for j in 0..i {
                if i / size == j / size || i / size == j / size + 1 {
                    entries.push((i, j));
                }
            }
        }
        let pattern = LowerPattern::from_entries(m, entries);
        let values: Vec<f64> = (0..pattern.row_idx.len()).map(|k| 1.0 + (k % 3) as f64).collect();
        (Csr::from_lower(&pattern, &values), (0..m).map(|i| i / size).collect())
    }

    #[test]
    fn every_block_is_aggregated_with_neighbours_and_a_chain_of_nine_gives_three() {
        let (a, block_of) = chain(9, 3);
        let neighbours = strong_neighbours(&a, &block_of, 9, 0.0);
        assert_eq!(neighbours[0].len(), 1);
        assert_eq!(neighbours[4].len(), 2);
        let agg = aggregate(&neighbours);
        // Pass 1 (in block order): {0, 1}, {2, 3, 4}, {5, 6, 7}; block 8's only neighbour
        // is taken, so pass 2 puts it with 7.
        assert_eq!(agg.of_block, vec![0, 0, 1, 1, 1, 2, 2, 2, 2]);
        assert_eq!(agg.count, 3);
    }

    #[test]
    fn the_tentative_prolongator_is_orthonormal_and_reproduces_the_near_null_space() {
        // Nine nodes on a line, three unknowns each; B: translations and rotations.
        let (a, block_of) = chain(9, 3);
        let x: Vec<[f64; 3]> = (0..9)
            .map(|k| [k as f64, 0.3 * (k as f64).sin(), 0.1 * k as f64])
            .collect();
        let component_of: Vec<usize> = (0..27).map(|i| i % 3).collect();
        let b = super::super::rigid_body_modes(&block_of, &component_of, &x);
        let agg = aggregate(&strong_neighbours(&a, &block_of, 9, 0.0));
        let (p, coarse_block_of, coarse_b) = tentative_prolongator(&agg, &block_of, &b, 6);
        assert_eq!(coarse_block_of.len(), p.n_cols);
        // P_tent^T P_tent = I.
        let pt = p.transpose();
        let ptp = pt.mul_sparse(&p);
        for i in 0..ptp.n_rows {
            for k in ptp.row_ptr[i]..ptp.row_ptr[i + 1] {
                let expected = if ptp.col_idx[k] as usize == i { 1.0 } else { 0.0 };
                assert!((ptp.values[k] - expected).abs() < 1e-12, "({i}, {})", ptp.col_idx[k]);
            }
        }
        // P_tent · B_coarse = B, column by column.
        for mode in 0..6 {
            let coarse: Vec<f64> = (0..p.n_cols).map(|j| coarse_b[j * 6 + mode]).collect();
            let mut fine = vec![0.0; p.n_rows];
            p.mul(&coarse, &mut fine);
            for i in 0..p.n_rows {
                assert!((fine[i] - b[i * 6 + mode]).abs() < 1e-10, "mode {mode} row {i}");
            }
        }
    }
}
