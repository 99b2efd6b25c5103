//! Smoothed-aggregation algebraic multigrid as the preconditioner of conjugate gradients
//! on the Newton matrix K̃ + s W (`solver.linear = "amg"`): the route for walls whose
//! Cholesky factor does not fit (notes/benchmarks.md, "Phantom wall at scale").
//!
//! **Hierarchy.** Level 0 is A₀ = K̃ + s W. Level l + 1 is A_{l+1} = P_lᵀ A_l P_l with the
//! smoothed prolongator P_l = (I − ω D_l⁻¹ A_l) P_tent,l, ω = 4 / (3 ρ(D_l⁻¹ A_l)),
//! D_l = diag A_l, and P_tent,l from aggregates of the nodes (`aggregate`: the near-null
//! space of rigid motions is reproduced exactly). Coarsening stops at
//! `AmgSettings::coarse_size` unknowns, where A_L is factored by sparse Cholesky.
//!
//! **Cycle.** One symmetric V-cycle is M⁻¹: on each level a Chebyshev smoother of degree
//! k on D⁻¹A for the interval [ρ/10, 1.1 ρ] (ρ estimated by power iteration), the
//! residual restricted by P_lᵀ, the coarse correction prolonged by P_l, the same smoother
//! after. A polynomial smoother is self-adjoint in the A inner product, so M is symmetric
//! positive definite whenever A is, as conjugate gradients needs.
//!
//! **Solve.** Preconditioned conjugate gradients to ‖b − A x‖ ≤ tol ‖b‖. A curvature
//! pᵀ A p ≤ 0 means A is not positive definite: the solve stops and reports it, as the
//! direct factor reports its failing pivot.

mod aggregate;
mod csr;

use crate::solve::linear::{LowerPattern, NotPositiveDefinite, SparseCholesky};
pub use csr::Csr;

/// Power iterations for ρ(D⁻¹A): the Chebyshev interval's upper end is 1.1× the estimate,
/// which a dozen iterations from a rough vector reach within a few per cent from below.
const POWER_ITERATIONS: usize = 15;

/// Levels beyond this are not built (a mesh of 10⁶ unknowns needs 3 or 4).
const MAX_LEVELS: usize = 8;

/// A coarsening step that leaves more than this fraction of the unknowns is not taken.
const STALLED_COARSENING: f64 = 0.8;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmgSettings {
    /// Strength threshold θ of the aggregation graph (0: every coupling is strong).
    pub strength: f64,
    /// Coarsening stops at this many unknowns; that level is factored directly.
    pub coarse_size: usize,
    /// Degree of the Chebyshev smoother, before and after the coarse correction.
    pub smoother_degree: usize,
    /// Relative residual at which conjugate gradients stop.
    pub tol: f64,
    pub max_iterations: usize,
}

impl Default for AmgSettings {
    fn default() -> Self {
        AmgSettings {
            strength: 0.0,
            coarse_size: 20_000,
            smoother_degree: 2,
            tol: 1e-10,
            max_iterations: 1000,
        }
    }
}

/// One level above the coarsest: its matrix, smoother data and the prolongator to it
/// from the next coarser level.
struct Level {
    a: Csr,
    inverse_diagonal: Vec<f64>,
    /// ρ(D⁻¹A), estimated.
    rho: f64,
    p: Csr,
}

/// What one hierarchy holds, for the benchmark tables.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HierarchySummary {
    /// Unknowns per level, finest first (the last is factored).
    pub unknowns: Vec<usize>,
    /// Matrix entries per level (both triangles).
    pub entries: Vec<usize>,
    pub coarse_factor_entries: usize,
}

/// Outcome of one preconditioned solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    pub iterations: usize,
    /// ‖b − A x‖ / ‖b‖ at the end.
    pub relative_residual: f64,
    pub converged: bool,
}

pub struct Amg {
    settings: AmgSettings,
    levels: Vec<Level>,
    coarse: SparseCholesky,
    summary: HierarchySummary,
}

/// Rows of B (row-major, n × 6): for equation i of node `node_of[i]`, component
/// `component_of[i]`: the three translations e_c and the rotations e_k × (x − x̄), x̄ the
/// centroid of the nodes that carry equations.
pub fn rigid_body_modes(node_of: &[usize], component_of: &[usize], positions: &[[f64; 3]]) -> Vec<f64> {
    let n = node_of.len();
    let mut centre = [0.0; 3];
    for &v in node_of {
        (0..3).for_each(|k| centre[k] += positions[v][k] / n as f64);
    }
    let mut b = vec![0.0; n * 6];
    for i in 0..n {
        let d: [f64; 3] = std::array::from_fn(|k| positions[node_of[i]][k] - centre[k]);
        let c = component_of[i];
        b[i * 6 + c] = 1.0;
        // (e_k × d)_c for k = x, y, z.
        let rotations = match c {
            0 => [0.0, d[2], -d[1]],
            1 => [-d[2], 0.0, d[0]],
            _ => [d[1], -d[0], 0.0],
        };
        b[i * 6 + 3..i * 6 + 6].copy_from_slice(&rotations);
    }
    b
}

impl Amg {
    /// The hierarchy of the symmetric matrix whose lower triangle is `values` on `pattern`;
    /// `node_of`/`component_of` per equation and the nodes' current `positions` give the
    /// blocks and the rigid motions. Err when A is found not positive definite (a
    /// non-positive diagonal, or the coarsest factor's pivot).
    pub fn new(
        pattern: &LowerPattern,
        values: &[f64],
        node_of: &[usize],
        component_of: &[usize],
        positions: &[[f64; 3]],
        settings: AmgSettings,
    ) -> Result<Amg, NotPositiveDefinite> {
        let mut a = Csr::from_lower(pattern, values);
        let mut block_of = node_of.to_vec();
        let mut n_blocks = positions.len();
        let mut b = rigid_body_modes(node_of, component_of, positions);
        let mut levels = Vec::new();
        let mut summary = HierarchySummary::default();
        while a.n_rows > settings.coarse_size && levels.len() + 1 < MAX_LEVELS {
            let diagonal = a.diagonal();
            if let Some(index) = diagonal.iter().position(|&d| not_positive(d)) {
                return Err(NotPositiveDefinite { index });
            }
            let inverse_diagonal: Vec<f64> = diagonal.iter().map(|d| 1.0 / d).collect();
            let rho = spectral_radius(&a, &inverse_diagonal);
            let neighbours = aggregate::strong_neighbours(&a, &block_of, n_blocks, settings.strength);
            let aggregates = aggregate::aggregate(&neighbours);
            let (p_tent, coarse_block_of, coarse_b) = aggregate::tentative_prolongator(&aggregates, &block_of, &b, 6);
            if p_tent.n_cols as f64 > STALLED_COARSENING * a.n_rows as f64 {
                break;
            }
            let p = smooth_prolongator(&a, &inverse_diagonal, rho, &p_tent);
            let coarse = a.galerkin_product(&p);
            summary.unknowns.push(a.n_rows);
            summary.entries.push(a.nnz());
            let fine = std::mem::replace(&mut a, coarse);
            levels.push(Level {
                a: fine,
                inverse_diagonal,
                rho,
                p,
            });
            block_of = coarse_block_of;
            n_blocks = aggregates.count;
            b = coarse_b;
        }
        summary.unknowns.push(a.n_rows);
        summary.entries.push(a.nnz());
        let (coarse_pattern, coarse_values) = a.lower();
        let mut coarse = SparseCholesky::new(coarse_pattern);
        coarse.factor(&coarse_values)?;
        summary.coarse_factor_entries = coarse.factor_nnz();
        Ok(Amg {
            settings,
            levels,
            coarse,
            summary,
        })
    }

    /// Keep the coarse levels and prolongators, but make the matrix whose lower triangle
    /// is `values` on `pattern` (the same pattern) the finest level's, with its diagonal
    /// and spectral radius: the smoother and the outer iteration see the new matrix, the
    /// coarse correction the old one's Galerkin products. Err on a non-positive diagonal.
    pub fn update_finest(&mut self, pattern: &LowerPattern, values: &[f64]) -> Result<(), NotPositiveDefinite> {
        let Some(finest) = self.levels.first_mut() else {
            // The whole matrix is the coarse level, whose pattern is `pattern`'s.
            return self.coarse.factor(values);
        };
        finest.a = Csr::from_lower(pattern, values);
        let diagonal = finest.a.diagonal();
        if let Some(index) = diagonal.iter().position(|&d| not_positive(d)) {
            return Err(NotPositiveDefinite { index });
        }
        finest.inverse_diagonal = diagonal.iter().map(|d| 1.0 / d).collect();
        finest.rho = spectral_radius(&finest.a, &finest.inverse_diagonal);
        Ok(())
    }

    /// The relative residual at which `solve` stops from now on.
    pub fn set_tolerance(&mut self, tol: f64) {
        self.settings.tol = tol;
    }

    pub fn summary(&self) -> &HierarchySummary {
        &self.summary
    }

    /// x ← M⁻¹ x: one V-cycle from level 0 on the right-hand side x.
    pub fn precondition(&mut self, x: &mut [f64]) {
        let b = x.to_vec();
        let solved = self.cycle(0, &b);
        x.copy_from_slice(&solved);
    }

    fn cycle(&mut self, level: usize, b: &[f64]) -> Vec<f64> {
        if level == self.levels.len() {
            let mut x = b.to_vec();
            self.coarse.solve_in_place(&mut x);
            return x;
        }
        let degree = self.settings.smoother_degree;
        let mut x = vec![0.0; b.len()];
        chebyshev(&self.levels[level], b, &mut x, degree, true);
        let lvl = &self.levels[level];
        let mut residual = vec![0.0; b.len()];
        lvl.a.mul(&x, &mut residual);
        residual.iter_mut().zip(b).for_each(|(r, bi)| *r = bi - *r);
        let mut coarse_rhs = vec![0.0; lvl.p.n_cols];
        lvl.p.mul_transpose(&residual, &mut coarse_rhs);
        let correction = self.cycle(level + 1, &coarse_rhs);
        let lvl = &self.levels[level];
        let mut fine = vec![0.0; b.len()];
        lvl.p.mul(&correction, &mut fine);
        x.iter_mut().zip(&fine).for_each(|(xi, c)| *xi += c);
        chebyshev(lvl, b, &mut x, degree, false);
        x
    }

    /// Solve A x = b (A the finest level's matrix) by preconditioned conjugate gradients
    /// from x = 0 (directly when A is small enough to be the coarse level itself). Err
    /// when a search direction has pᵀ A p ≤ 0.
    pub fn solve(&mut self, b: &[f64]) -> Result<(Vec<f64>, SolveReport), NotPositiveDefinite> {
        let n = b.len();
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, c)| a * c).sum::<f64>();
        let b_norm = dot(b, b).sqrt();
        let mut x = vec![0.0; n];
        let mut report = SolveReport {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
        if b_norm == 0.0 {
            return Ok((x, report));
        }
        if self.levels.is_empty() {
            // The whole matrix is the coarse level: its factor solves exactly.
            x.copy_from_slice(b);
            self.coarse.solve_in_place(&mut x);
            return Ok((x, report));
        }
        let mut r = b.to_vec();
        let mut z = r.clone();
        self.precondition(&mut z);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut ap = vec![0.0; n];
        for iteration in 1..=self.settings.max_iterations {
            self.levels[0].a.mul(&p, &mut ap);
            let curvature = dot(&p, &ap);
            if not_positive(curvature) {
                return Err(NotPositiveDefinite { index: iteration });
            }
            let alpha = rz / curvature;
            x.iter_mut().zip(&p).for_each(|(xi, pi)| *xi += alpha * pi);
            r.iter_mut().zip(&ap).for_each(|(ri, api)| *ri -= alpha * api);
            report.iterations = iteration;
            report.relative_residual = dot(&r, &r).sqrt() / b_norm;
            if report.relative_residual <= self.settings.tol {
                return Ok((x, report));
            }
            z.copy_from_slice(&r);
            self.precondition(&mut z);
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            p.iter_mut().zip(&z).for_each(|(pi, zi)| *pi = zi + beta * *pi);
        }
        report.converged = false;
        Ok((x, report))
    }
}

/// x ≤ 0 or NaN: what a positive-definite matrix's diagonal and curvatures never are.
fn not_positive(x: f64) -> bool {
    x.is_nan() || x <= 0.0
}

/// P = P_tent − ω D⁻¹ A P_tent, ω = 4 / (3 ρ). A's diagonal is in every row's pattern, so
/// the pattern of A P_tent contains P_tent's and one merge per row suffices.
fn smooth_prolongator(a: &Csr, inverse_diagonal: &[f64], rho: f64, p_tent: &Csr) -> Csr {
    let omega = 4.0 / (3.0 * rho);
    let mut p = a.mul_sparse(p_tent);
    for i in 0..p.n_rows {
        let scale = omega * inverse_diagonal[i];
        let tent = p_tent.row_ptr[i]..p_tent.row_ptr[i + 1];
        let mut t = tent.start;
        for k in p.row_ptr[i]..p.row_ptr[i + 1] {
            let mut value = -scale * p.values[k];
            if t < tent.end && p_tent.col_idx[t] == p.col_idx[k] {
                value += p_tent.values[t];
                t += 1;
            }
            p.values[k] = value;
        }
    }
    p
}

/// ρ(D⁻¹A) by power iteration in the D inner product (the Rayleigh quotient xᵀAx / xᵀDx
/// of D⁻¹A, which is self-adjoint there).
fn spectral_radius(a: &Csr, inverse_diagonal: &[f64]) -> f64 {
    let n = a.n_rows;
    // A rough start with every component present (a smooth one would see only the low end).
    let mut x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7548776662).fract() - 0.5).collect();
    let mut ax = vec![0.0; n];
    let mut estimate = 0.0;
    for _ in 0..POWER_ITERATIONS {
        a.mul(&x, &mut ax);
        let xax: f64 = x.iter().zip(&ax).map(|(u, v)| u * v).sum();
        let xdx: f64 = x.iter().zip(inverse_diagonal).map(|(u, d)| u * u / d).sum();
        estimate = xax / xdx;
        x.iter_mut()
            .zip(&ax)
            .zip(inverse_diagonal)
            .for_each(|((xi, axi), d)| *xi = axi * d);
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        x.iter_mut().for_each(|v| *v /= norm);
    }
    estimate
}

/// `degree` steps of Chebyshev iteration on D⁻¹A x = D⁻¹b, eigenvalues taken in
/// [ρ/10, 1.1 ρ] (Saad, Iterative Methods, Alg. 12.1), from the given x (`from_zero`: x
/// is zero, so the first residual is b and costs no product).
fn chebyshev(level: &Level, b: &[f64], x: &mut [f64], degree: usize, from_zero: bool) {
    let (upper, lower) = (1.1 * level.rho, 0.1 * level.rho);
    let (theta, delta) = ((upper + lower) / 2.0, (upper - lower) / 2.0);
    let sigma = theta / delta;
    let mut rho_old = 1.0 / sigma;
    let n = b.len();
    let mut residual = b.to_vec();
    if !from_zero {
        level.a.mul(x, &mut residual);
        residual.iter_mut().zip(b).for_each(|(r, bi)| *r = bi - *r);
    }
    let mut d: Vec<f64> = residual
        .iter()
        .zip(&level.inverse_diagonal)
        .map(|(r, di)| r * di / theta)
        .collect();
    let mut ad = vec![0.0; n];
    for step in 0..degree {
        x.iter_mut().zip(&d).for_each(|(xi, di)| *xi += di);
        if step + 1 == degree {
            break;
        }
        level.a.mul(&d, &mut ad);
        residual.iter_mut().zip(&ad).for_each(|(r, a)| *r -= a);
        let rho = 1.0 / (2.0 * sigma - rho_old);
        for i in 0..n {
            d[i] = rho * rho_old * d[i] + 2.0 * rho / delta * level.inverse_diagonal[i] * residual[i];
        }
        rho_old = rho;
    }
}

#[cfg(test)]
mod tests;
