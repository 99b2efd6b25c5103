//! The step QP reduced to the contact zone, the rest condensed with a P_rr solve.
//!
//! Split δ = (δ_c, δ_r): c holds every dof a gap row touches (plus any the caller adds),
//! r the rest. With the caller's solve by P_rr (positive definite, e.g. a faer Cholesky
//! of the regularised K̃ restricted to r),
//!
//! ```text
//! W = P_rr⁻¹ P_rc,  v = P_rr⁻¹ q_r,  w = P_rr⁻¹ a_r,  α = a_rᵀ w,
//! u = Wᵀ a_r,       β = a_rᵀ v,      S = P_cc − P_cr W,  q̃ = q_c − P_cr v.
//! ```
//!
//! Minimising over δ_r at fixed δ_c and s = a_rᵀδ_r gives (s + uᵀδ_c + β)²/(2α) plus
//! terms in δ_c alone, so in z = (δ_c, s), with ũ = (u, 1):
//!
//! ```text
//! min ½ zᵀ([S 0; 0 0] + ũũᵀ/α) z + ((q̃, 0) + (β/α) ũ)ᵀ z
//! s.t. (a_c, 1)ᵀ z = b,   g_k + ∇g_kᵀ δ_c ≥ 0
//! ```
//!
//! The multipliers μ and λ are those of the full QP, and δ_r = P_rr⁻¹(μ a_r − q_r − P_rc δ_c).
//! Where a_r = 0 there is no s. Cost: n_c + 2 solves by P_rr and a dense (n_c + 1)² QP,
//! so this pays only when the zone is a small part of the mesh and the solves are
//! cheap; each solve is one column of W, so memory stays O(n).

use super::qp::{ContactQp, Equality, GapRow, QpSolution, UpperCsc};
use super::ContactError;

/// Which dofs are kept (`zone`, sorted) and which condensed (`rest`, sorted).
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    pub zone: Vec<usize>,
    pub rest: Vec<usize>,
    /// Position of a dof in `zone` (Ok) or in `rest` (Err).
    place: Vec<Result<usize, usize>>,
}

impl Split {
    /// The zone is every dof of a gap row plus `extra`.
    pub fn new(n: usize, gaps: &[GapRow], extra: &[usize]) -> Result<Self, ContactError> {
        let mut in_zone = vec![false; n];
        let dofs = gaps
            .iter()
            .flat_map(|g| g.entries.iter().map(|e| e.0))
            .chain(extra.iter().copied());
        for d in dofs {
            *in_zone
                .get_mut(d)
                .ok_or_else(|| ContactError::InvalidInput(format!("zone dof {d} beyond {n}")))? = true;
        }
        let (mut zone, mut rest, mut place) = (Vec::new(), Vec::new(), Vec::with_capacity(n));
        for (d, &z) in in_zone.iter().enumerate() {
            if z {
                place.push(Ok(zone.len()));
                zone.push(d);
            } else {
                place.push(Err(rest.len()));
                rest.push(d);
            }
        }
        Ok(Split { zone, rest, place })
    }
}

/// The reduced QP data (owned), and what is needed to expand its solution.
#[derive(Debug, Clone)]
pub struct Condensed {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    q: Vec<f64>,
    a: Vec<f64>,
    b: f64,
    gaps: Vec<GapRow>,
    has_equality: bool,
}

impl Condensed {
    /// The reduced problem in z = (δ_c, s) (no s when a_r = 0 or without equality).
    pub fn qp(&self) -> ContactQp<'_> {
        ContactQp {
            p: UpperCsc {
                n: self.q.len(),
                col_ptr: &self.col_ptr,
                row_idx: &self.row_idx,
                values: &self.values,
            },
            q: &self.q,
            equality: self.has_equality.then_some(Equality { a: &self.a, b: self.b }),
            gaps: &self.gaps,
        }
    }
}

/// Symmetric columns of P from its upper triangle.
fn symmetric_columns(p: &UpperCsc) -> Vec<Vec<(usize, f64)>> {
    let mut cols = vec![Vec::new(); p.n];
    for j in 0..p.n {
        for k in p.col_ptr[j]..p.col_ptr[j + 1] {
            let (i, v) = (p.row_idx[k], p.values[k]);
            cols[j].push((i, v));
            if i != j {
                cols[i].push((j, v));
            }
        }
    }
    cols
}

/// P_{c,r} y for y in rest ordering, one entry per zone dof.
fn zone_times_rest(split: &Split, cols: &[Vec<(usize, f64)>], y: &[f64]) -> Vec<f64> {
    split
        .zone
        .iter()
        .map(|&d| {
            cols[d]
                .iter()
                .filter_map(|&(i, v)| split.place[i].err().map(|r| v * y[r]))
                .sum()
        })
        .collect()
}

/// Builds the reduced QP; `solve_rr` overwrites its argument (rest ordering) by P_rr⁻¹ times it.
pub fn condense(
    split: &Split,
    qp: &ContactQp,
    solve_rr: &mut dyn FnMut(&mut [f64]),
) -> Result<Condensed, ContactError> {
    let cols = symmetric_columns(&qp.p);
    let (nc, nr) = (split.zone.len(), split.rest.len());
    let take = |v: &[f64], ids: &[usize]| ids.iter().map(|&d| v[d]).collect::<Vec<f64>>();
    let zero = vec![0.0; qp.p.n];
    let a_full = qp.equality.map_or(&zero[..], |e| e.a);
    let (a_c, a_r) = (take(a_full, &split.zone), take(a_full, &split.rest));
    let mut v = take(qp.q, &split.rest);
    solve_rr(&mut v);
    let pv = zone_times_rest(split, &cols, &v);
    let q_c: Vec<f64> = split.zone.iter().zip(&pv).map(|(&d, x)| qp.q[d] - x).collect();
    let mut w = a_r.clone();
    solve_rr(&mut w);
    let alpha: f64 = a_r.iter().zip(&w).map(|(x, y)| x * y).sum();
    let beta: f64 = a_r.iter().zip(&v).map(|(x, y)| x * y).sum();
    let with_s = qp.equality.is_some() && a_r.iter().any(|&x| x != 0.0);
    if with_s && (alpha.is_nan() || alpha <= 0.0) {
        return Err(ContactError::InvalidInput(format!(
            "P_rr is not positive definite on a_r (a_rᵀP_rr⁻¹a_r = {alpha})"
        )));
    }
    // Dense S column by column: each needs one solve for W e_j.
    let mut s_mat = vec![vec![0.0; nc]; nc];
    let mut u = vec![0.0; nc];
    for (j, &dj) in split.zone.iter().enumerate() {
        let mut col = vec![0.0; nr];
        for &(i, val) in &cols[dj] {
            match split.place[i] {
                Err(r) => col[r] = val,
                Ok(c) => s_mat[c][j] += val,
            }
        }
        solve_rr(&mut col);
        let pw = zone_times_rest(split, &cols, &col);
        for c in 0..nc {
            s_mat[c][j] -= pw[c];
        }
        u[j] = a_r.iter().zip(&col).map(|(x, y)| x * y).sum();
    }
    let mut red = Condensed {
        col_ptr: vec![0],
        row_idx: Vec::new(),
        values: Vec::new(),
        q: q_c,
        a: a_c,
        b: qp.equality.map_or(0.0, |e| e.b),
        gaps: Vec::with_capacity(qp.gaps.len()),
        has_equality: qp.equality.is_some(),
    };
    let ut: Vec<f64> = if with_s {
        u.iter().copied().chain([1.0]).collect()
    } else {
        Vec::new()
    };
    let nz = nc + usize::from(with_s);
    for j in 0..nz {
        for i in 0..=j {
            let s_ij = if i < nc && j < nc {
                0.5 * (s_mat[i][j] + s_mat[j][i])
            } else {
                0.0
            };
            let rank_one = if with_s { ut[i] * ut[j] / alpha } else { 0.0 };
            red.row_idx.push(i);
            red.values.push(s_ij + rank_one);
        }
        red.col_ptr.push(red.row_idx.len());
    }
    if with_s {
        red.q.push(0.0);
        red.q.iter_mut().zip(&ut).for_each(|(q, x)| *q += beta / alpha * x);
        red.a.push(1.0);
    }
    for row in qp.gaps {
        let entries = row
            .entries
            .iter()
            .map(|&(d, v)| (split.place[d].expect("gap dofs are in the zone"), v));
        red.gaps.push(GapRow {
            gap: row.gap,
            entries: entries.collect(),
        });
    }
    Ok(red)
}

/// The full-dof solution from the reduced one: δ_r = P_rr⁻¹(μ a_r − q_r − P_rc δ_c).
pub fn expand(split: &Split, qp: &ContactQp, reduced: &QpSolution, solve_rr: &mut dyn FnMut(&mut [f64])) -> QpSolution {
    let cols = symmetric_columns(&qp.p);
    let mu = reduced.multiplier;
    let mut rhs: Vec<f64> = split
        .rest
        .iter()
        .map(|&d| mu * qp.equality.map_or(0.0, |e| e.a[d]) - qp.q[d])
        .collect();
    for (c, &dc) in split.zone.iter().enumerate() {
        for &(i, val) in &cols[dc] {
            if let Err(r) = split.place[i] {
                rhs[r] -= val * reduced.delta[c];
            }
        }
    }
    solve_rr(&mut rhs);
    let mut delta = vec![0.0; qp.p.n];
    for (c, &d) in split.zone.iter().enumerate() {
        delta[d] = reduced.delta[c];
    }
    for (r, &d) in split.rest.iter().enumerate() {
        delta[d] = rhs[r];
    }
    QpSolution {
        delta,
        ..reduced.clone()
    }
}
