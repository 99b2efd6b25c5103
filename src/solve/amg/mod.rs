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
//! **Products in f32.** The cycle multiplies by A and P rounded to f32 (A in 3 × 3 node
//! blocks, `block`), so M⁻¹ is the exact V-cycle of matrices within 6e-8 of A and P:
//! still fixed, symmetric and positive definite; the conjugate gradients' own products
//! with A are f64, so the solution is that of A.
//!
//! **Refresh.** The next Newton matrix has the same pattern: `Amg::refresh` keeps the
//! aggregates and the patterns of every P and A_l and computes their values again.
//!
//! **Solve.** Preconditioned conjugate gradients to ‖b − A x‖ ≤ tol ‖b‖. A curvature
//! pᵀ A p ≤ 0 means A is not positive definite: the solve stops and reports it, as the
//! direct factor reports its failing pivot.

mod aggregate;
mod block;
mod csr;

use std::time::Instant;

use crate::solve::linear::{LowerPattern, NotPositiveDefinite, SparseCholesky};
pub use block::Block3;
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
    /// A's and P's values rounded to f32 for the cycle's products, which are bound by
    /// memory traffic (A in 3 × 3 blocks: 4.4 bytes per entry against 12). The cycle is then
    /// the exact V-cycle of matrices within 6e-8 of A and P: still a fixed symmetric
    /// positive definite preconditioner, as conjugate gradients needs; their own
    /// products with A stay in f64.
    single: Single,
    /// What `refresh` keeps of the aggregation: the level's blocks, their aggregates and
    /// the tentative prolongator (its pattern, to see that a new one has the same).
    block_of: Vec<usize>,
    aggregates: aggregate::Aggregates,
    p_tent: Csr,
    work: Work,
}

/// A level's matrices in f32 (`Level::single`): A in 3 × 3 blocks where its equations
/// come in node triples (`block::Block3`, the finest level of a hex wall), else A's CSR
/// values (empty when blocked), and P's CSR values.
struct Single {
    blocks: Option<Block3>,
    a: Vec<f32>,
    p: Vec<f32>,
}

impl Single {
    fn of(a: &Csr, p: &Csr) -> Single {
        let blocks = Block3::from_csr(a);
        Single {
            a: if blocks.is_some() { Vec::new() } else { a.values_f32() },
            blocks,
            p: p.values_f32(),
        }
    }

    /// New values on the same patterns.
    fn refill(&mut self, a: &Csr, p: &Csr) {
        self.refill_a(a);
        refill_f32(&mut self.p, p);
    }

    /// New values of A alone (P kept: `Amg::update_finest`).
    fn refill_a(&mut self, a: &Csr) {
        match &mut self.blocks {
            Some(blocks) => blocks.refill(a),
            None => refill_f32(&mut self.a, a),
        }
    }

    /// y = A x with A in f32 (`a`: the level's matrix, whose pattern the CSR values use).
    fn mul(&self, a: &Csr, x: &[f64], y: &mut [f64]) {
        match &self.blocks {
            Some(blocks) => blocks.mul(x, y),
            None => a.mul_values(&self.a, x, y),
        }
    }
}

fn refill_f32(single: &mut [f32], m: &Csr) {
    single.iter_mut().zip(&m.values).for_each(|(s, &v)| *s = v as f32);
}

/// A level's vectors for the cycle, owned by the level so that a conjugate-gradient
/// iteration allocates nothing (at the study's phantom a fresh vector of the finest level
/// is 7.8 MB, and the kernel zeroes every page of it again).
struct Work {
    /// The level's right-hand side and iterate.
    b: Vec<f64>,
    x: Vec<f64>,
    /// The residual, also the smoother's.
    r: Vec<f64>,
    /// The smoother's update d and A d; d also holds the prolonged correction.
    d: Vec<f64>,
    ad: Vec<f64>,
    /// One accumulator of Pᵀ r per thread (`Csr::mul_transpose_values`).
    partial: Vec<Vec<f64>>,
}

impl Work {
    fn new(n: usize, n_coarse: usize) -> Work {
        Work {
            b: vec![0.0; n],
            x: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            ad: vec![0.0; n],
            partial: vec![vec![0.0; n_coarse]; rayon::current_num_threads()],
        }
    }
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

/// Where the last build or refresh spent its time, s (for the benchmark tables).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SetupTimes {
    /// The finest matrix from the lower triangle, and every level's diagonal.
    pub matrices: f64,
    pub spectral_radius: f64,
    /// Strength graph and aggregates (a build only; a refresh keeps them).
    pub aggregation: f64,
    /// Tentative prolongators and their smoothing (A P_tent).
    pub prolongators: f64,
    pub galerkin: f64,
    pub coarse_factor: f64,
}

/// Seconds since `start`, added to `total`; the clock restarted.
fn lap(start: &mut Instant, total: &mut f64) {
    *total += start.elapsed().as_secs_f64();
    *start = Instant::now();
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
    /// The coarsest level's matrix (kept for `refresh`) and right-hand side, solved in
    /// place.
    coarse_matrix: Csr,
    coarse_rhs: Vec<f64>,
    summary: HierarchySummary,
    times: SetupTimes,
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
        let (mut times, mut clock) = (SetupTimes::default(), Instant::now());
        let mut a = Csr::from_lower(pattern, values);
        let mut block_of = node_of.to_vec();
        let mut n_blocks = positions.len();
        let mut b = rigid_body_modes(node_of, component_of, positions);
        let mut levels = Vec::new();
        let mut summary = HierarchySummary::default();
        while a.n_rows > settings.coarse_size && levels.len() + 1 < MAX_LEVELS {
            let inverse_diagonal = inverse_diagonal(&a)?;
            lap(&mut clock, &mut times.matrices);
            let rho = spectral_radius(&a, &inverse_diagonal);
            lap(&mut clock, &mut times.spectral_radius);
            let neighbours = aggregate::strong_neighbours(&a, &block_of, n_blocks, settings.strength);
            let aggregates = aggregate::aggregate(&neighbours);
            lap(&mut clock, &mut times.aggregation);
            let (p_tent, coarse_block_of, coarse_b) = aggregate::tentative_prolongator(&aggregates, &block_of, &b, 6);
            if p_tent.n_cols as f64 > STALLED_COARSENING * a.n_rows as f64 {
                break;
            }
            let mut p = a.mul_sparse(&p_tent);
            smooth_prolongator(&inverse_diagonal, rho, &p_tent, &mut p);
            lap(&mut clock, &mut times.prolongators);
            let coarse = a.galerkin_product(&p);
            lap(&mut clock, &mut times.galerkin);
            summary.unknowns.push(a.n_rows);
            summary.entries.push(a.nnz());
            let fine = std::mem::replace(&mut a, coarse);
            let work = Work::new(fine.n_rows, p.n_cols);
            n_blocks = aggregates.count;
            levels.push(Level {
                single: Single::of(&fine, &p),
                a: fine,
                inverse_diagonal,
                rho,
                p,
                block_of: std::mem::replace(&mut block_of, coarse_block_of),
                aggregates,
                p_tent,
                work,
            });
            b = coarse_b;
        }
        summary.unknowns.push(a.n_rows);
        summary.entries.push(a.nnz());
        clock = Instant::now();
        let (coarse_pattern, coarse_values) = a.lower();
        let mut coarse = SparseCholesky::new(coarse_pattern);
        coarse.factor(&coarse_values)?;
        lap(&mut clock, &mut times.coarse_factor);
        summary.coarse_factor_entries = coarse.factor_nnz();
        Ok(Amg {
            settings,
            levels,
            coarse_rhs: vec![0.0; a.n_rows],
            coarse_matrix: a,
            coarse,
            summary,
            times,
        })
    }

    /// The hierarchy of a new matrix on the same `pattern` (lower triangle `values`) and
    /// the nodes' new `positions`, built on this one's aggregates: the patterns of every
    /// level's P and A, and the coarse factor's symbolic analysis, are kept and only their
    /// values computed again (each Newton iteration's tangent has the pattern of the first,
    /// and allocating a hierarchy of the study's phantom costs ~2 GiB of fresh pages).
    /// Ok(false) when the rigid motions on an aggregate no longer have the rank they had
    /// (the tentative prolongator's pattern would change): build anew then. Err when A is
    /// found not positive definite; the hierarchy must then be refreshed before use.
    pub fn refresh(
        &mut self,
        pattern: &LowerPattern,
        values: &[f64],
        node_of: &[usize],
        component_of: &[usize],
        positions: &[[f64; 3]],
    ) -> Result<bool, NotPositiveDefinite> {
        if !self.has_pattern(pattern) {
            return Ok(false);
        }
        let (mut times, mut clock) = (SetupTimes::default(), Instant::now());
        let mut b = rigid_body_modes(node_of, component_of, positions);
        for l in 0..self.levels.len() {
            let (finer, coarser) = self.levels.split_at_mut(l);
            let level = &mut coarser[0];
            let (p_tent, _, coarse_b) = aggregate::tentative_prolongator(&level.aggregates, &level.block_of, &b, 6);
            if p_tent.row_ptr != level.p_tent.row_ptr || p_tent.col_idx != level.p_tent.col_idx {
                return Ok(false);
            }
            lap(&mut clock, &mut times.prolongators);
            match finer.last() {
                None => {
                    level.a.refill_from_lower(pattern, values);
                    lap(&mut clock, &mut times.matrices);
                }
                Some(previous) => {
                    previous.a.galerkin_product_into(&previous.p, &mut level.a);
                    lap(&mut clock, &mut times.galerkin);
                }
            }
            level.inverse_diagonal = inverse_diagonal(&level.a)?;
            lap(&mut clock, &mut times.matrices);
            level.rho = spectral_radius(&level.a, &level.inverse_diagonal);
            lap(&mut clock, &mut times.spectral_radius);
            level.a.mul_sparse_into(&p_tent, &mut level.p);
            smooth_prolongator(&level.inverse_diagonal, level.rho, &p_tent, &mut level.p);
            level.p_tent = p_tent;
            level.single.refill(&level.a, &level.p);
            lap(&mut clock, &mut times.prolongators);
            b = coarse_b;
        }
        match self.levels.last() {
            None => self.coarse_matrix.refill_from_lower(pattern, values),
            Some(last) => last.a.galerkin_product_into(&last.p, &mut self.coarse_matrix),
        }
        lap(&mut clock, &mut times.galerkin);
        let (_, coarse_values) = self.coarse_matrix.lower();
        self.coarse.factor(&coarse_values)?;
        lap(&mut clock, &mut times.coarse_factor);
        self.times = times;
        Ok(true)
    }

    /// Whether `pattern` is the one this hierarchy was built on, as far as its sizes tell
    /// (the Newton driver makes a new solver whenever its pattern changes; this keeps a
    /// caller that does not from writing values out of place). The count assumes every
    /// diagonal entry in the pattern, as the solver's patterns have (its shift sits there);
    /// one without them is declined, which costs a new hierarchy, never a wrong one.
    fn has_pattern(&self, pattern: &LowerPattern) -> bool {
        let finest = self.levels.first().map_or(&self.coarse_matrix, |l| &l.a);
        finest.n_rows == pattern.n && finest.nnz() + pattern.n == 2 * pattern.row_idx.len()
    }

    /// Keep the coarse levels and prolongators, but make the matrix whose lower triangle
    /// is `values` on `pattern` (the same pattern) the finest level's, with its diagonal
    /// and spectral radius: the smoother and the outer iteration see the new matrix, the
    /// coarse correction the old one's Galerkin products. Ok(false), nothing changed, when
    /// `pattern` is not the hierarchy's (`has_pattern`); Err on a non-positive diagonal.
    pub fn update_finest(&mut self, pattern: &LowerPattern, values: &[f64]) -> Result<bool, NotPositiveDefinite> {
        if !self.has_pattern(pattern) {
            return Ok(false);
        }
        let Some(finest) = self.levels.first_mut() else {
            // The whole matrix is the coarse level, whose pattern is `pattern`'s.
            return self.coarse.factor(values).map(|()| true);
        };
        finest.a.refill_from_lower(pattern, values);
        finest.single.refill_a(&finest.a);
        finest.inverse_diagonal = inverse_diagonal(&finest.a)?;
        finest.rho = spectral_radius(&finest.a, &finest.inverse_diagonal);
        Ok(true)
    }

    /// The relative residual at which `solve` stops from now on.
    pub fn set_tolerance(&mut self, tol: f64) {
        self.settings.tol = tol;
    }

    pub fn summary(&self) -> &HierarchySummary {
        &self.summary
    }

    /// The last build's or refresh's time split.
    pub fn setup_times(&self) -> SetupTimes {
        self.times
    }

    /// x ← M⁻¹ x: one V-cycle from level 0 on the right-hand side x.
    pub fn precondition(&mut self, x: &mut [f64]) {
        let Some(finest) = self.levels.first_mut() else {
            self.coarse.solve_in_place(x);
            return;
        };
        finest.work.b.copy_from_slice(x);
        let degree = self.settings.smoother_degree;
        // Down: smooth from zero, restrict the residual to the next level's right-hand side.
        for l in 0..self.levels.len() {
            let (level, coarser) = self.levels[l..].split_first_mut().expect("l is a level");
            level.work.x.fill(0.0);
            chebyshev(level, degree, true);
            level.residual();
            let coarse_rhs = match coarser.first_mut() {
                Some(next) => &mut next.work.b,
                None => &mut self.coarse_rhs,
            };
            let Level { p, single, work, .. } = level;
            p.mul_transpose_values(&single.p, &work.r, coarse_rhs, &mut work.partial);
        }
        self.coarse.solve_in_place(&mut self.coarse_rhs);
        // Up: add the prolonged correction, smooth again.
        for l in (0..self.levels.len()).rev() {
            let (finer, coarser) = self.levels.split_at_mut(l + 1);
            let level = &mut finer[l];
            let correction = match coarser.first() {
                Some(next) => &next.work.x,
                None => &self.coarse_rhs,
            };
            level.p.mul_values(&level.single.p, correction, &mut level.work.d);
            let Work { x, d, .. } = &mut level.work;
            x.iter_mut().zip(d.iter()).for_each(|(xi, c)| *xi += c);
            chebyshev(level, degree, false);
        }
        x.copy_from_slice(&self.levels[0].work.x);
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

/// D⁻¹ of a level's matrix; Err at a diagonal entry that is not positive.
fn inverse_diagonal(a: &Csr) -> Result<Vec<f64>, NotPositiveDefinite> {
    let diagonal = a.diagonal();
    match diagonal.iter().position(|&d| not_positive(d)) {
        Some(index) => Err(NotPositiveDefinite { index }),
        None => Ok(diagonal.iter().map(|d| 1.0 / d).collect()),
    }
}

/// x ≤ 0 or NaN: what a positive-definite matrix's diagonal and curvatures never are.
fn not_positive(x: f64) -> bool {
    x.is_nan() || x <= 0.0
}

/// P = P_tent − ω D⁻¹ A P_tent, ω = 4 / (3 ρ), in place of `p` = A P_tent. A's diagonal
/// is in every row's pattern, so the pattern of A P_tent contains P_tent's and one merge
/// per row suffices.
fn smooth_prolongator(inverse_diagonal: &[f64], rho: f64, p_tent: &Csr, p: &mut Csr) {
    let omega = 4.0 / (3.0 * rho);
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
/// [ρ/10, 1.1 ρ] (Saad, Iterative Methods, Alg. 12.1), on the level's b from its x
/// (`from_zero`: x is zero, so the first residual is b and costs no product).
fn chebyshev(level: &mut Level, degree: usize, from_zero: bool) {
    let (upper, lower) = (1.1 * level.rho, 0.1 * level.rho);
    let (theta, delta) = ((upper + lower) / 2.0, (upper - lower) / 2.0);
    let sigma = theta / delta;
    let mut rho_old = 1.0 / sigma;
    if from_zero {
        level.work.r.copy_from_slice(&level.work.b);
    } else {
        level.residual();
    }
    let Level {
        a,
        single,
        inverse_diagonal,
        work: Work { x, r, d, ad, .. },
        ..
    } = level;
    d.iter_mut()
        .zip(r.iter())
        .zip(inverse_diagonal.iter())
        .for_each(|((di, ri), dinv)| *di = ri * dinv / theta);
    for step in 0..degree {
        x.iter_mut().zip(d.iter()).for_each(|(xi, di)| *xi += di);
        if step + 1 == degree {
            break;
        }
        single.mul(a, d, ad);
        r.iter_mut().zip(ad.iter()).for_each(|(ri, a)| *ri -= a);
        let rho = 1.0 / (2.0 * sigma - rho_old);
        d.iter_mut()
            .zip(r.iter())
            .zip(inverse_diagonal.iter())
            .for_each(|((di, ri), dinv)| *di = rho * rho_old * *di + 2.0 * rho / delta * dinv * ri);
        rho_old = rho;
    }
}

impl Level {
    /// work.r ← b − A x (A in f32, as in the whole cycle).
    fn residual(&mut self) {
        let Work { b, x, r, .. } = &mut self.work;
        self.single.mul(&self.a, x, r);
        r.iter_mut().zip(b.iter()).for_each(|(ri, bi)| *ri = bi - *ri);
    }
}

#[cfg(test)]
mod tests;
