//! One contact step as a convex QP, solved by Clarabel's interior-point method.
//!
//! ```text
//! min ½ δᵀPδ + qᵀδ   s.t.   aᵀδ = b,   g_k + ∇g_kᵀδ ≥ 0   (k = 0..m)
//! KKT:  Pδ + q = μ a + Σ_k λ_k ∇g_k,   λ_k ≥ 0,   λ_k (g_k + ∇g_kᵀδ) = 0
//! ```
//!
//! With q = ∇Π − p∇V, a = ∇V, b = V̄ − V and P the regularised K̃ = ∇²Π − p∇²V − Σλ∇²g
//! (from the previous iterate's λ), δ is the Newton step of the bordered system, μ = Δp
//! the pressure increment and λ_k ∇g_k the nodal contact forces (λ_k in N; on the slave
//! node the force is −λ_k ν_k, back into the lumen). With q = ∇Π instead, μ is p itself.
//!
//! Clarabel solves min ½xᵀPx + qᵀx s.t. Ax + s = c, s ∈ K with Px + q + Aᵀz = 0. The
//! rows are aᵀ with s ∈ {0} (c = b) and −∇g_kᵀ with s ∈ ℝ₊ (c = g_k), hence
//! μ = −z_0 and λ_k = z_k. Clarabel reads only the upper triangle of P; we require that
//! the caller gives exactly that, since a lower triangle would be silently dropped.
//!
//! **Condensing to the contact zone.** Split δ = (δ_c, δ_r), c the dofs that some gap
//! row touches (the whole balloon does not), r the rest, and keep the faer factor of
//! P_rr. With W = P_rr⁻¹P_rc, w = P_rr⁻¹a_r, v = P_rr⁻¹q_r, α = a_rᵀw (n_c + 2 solves)
//! and the auxiliary scalar s = a_rᵀδ_r, minimising over δ_r first leaves the QP
//!
//! ```text
//! min ½δ_cᵀ(P_cc − P_cr W)δ_c + (q_c − P_cr v)ᵀδ_c + (s + wᵀP_rc δ_c + wᵀq_r)²/(2α)
//! s.t. a_cᵀδ_c + s = b,   g_k + ∇g_kᵀδ_c ≥ 0
//! ```
//!
//! in n_c + 1 variables (dense but small, and PSD), with the same μ and λ; then
//! δ_r = μ w − Wδ_c − v. `condense::condensed_qp` builds it from a P_rr⁻¹ callback.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::ContactError;

/// A symmetric matrix by the upper triangle of its compressed columns (row ≤ column,
/// rows increasing within a column), as faer's `SparseColMatRef` exposes it.
#[derive(Debug, Clone, Copy)]
pub struct UpperCsc<'a> {
    pub n: usize,
    pub col_ptr: &'a [usize],
    pub row_idx: &'a [usize],
    pub values: &'a [f64],
}

/// The equality row aᵀδ = b (the volume constraint), a dense over all dofs.
#[derive(Debug, Clone, Copy)]
pub struct Equality<'a> {
    pub a: &'a [f64],
    pub b: f64,
}

/// One linearised gap g + ∇gᵀδ ≥ 0, ∇g as (dof, value) pairs; repeats are summed.
#[derive(Debug, Clone, PartialEq)]
pub struct GapRow {
    pub gap: f64,
    pub entries: Vec<(usize, f64)>,
}

impl GapRow {
    /// From an element-local gradient and the global dof of each local coordinate
    /// (None for a prescribed one, e.g. a rigid or clamped wall node).
    pub fn from_local(gap: f64, grad: &[f64], dofs: &[Option<usize>]) -> Self {
        let entries = grad
            .iter()
            .zip(dofs)
            .filter_map(|(&v, d)| d.map(|d| (d, v)))
            .filter(|&(_, v)| v != 0.0)
            .collect();
        GapRow { gap, entries }
    }

    /// g + ∇gᵀδ.
    pub fn linearised(&self, delta: &[f64]) -> f64 {
        self.gap + self.entries.iter().map(|&(j, v)| v * delta[j]).sum::<f64>()
    }
}

/// The QP of one step; `p` and `q` span all n variables.
#[derive(Debug, Clone, Copy)]
pub struct ContactQp<'a> {
    pub p: UpperCsc<'a>,
    pub q: &'a [f64],
    pub equality: Option<Equality<'a>>,
    pub gaps: &'a [GapRow],
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSettings {
    /// Clarabel's absolute and relative gap and feasibility tolerances.
    pub tol: f64,
    pub max_iter: u32,
    pub time_limit_s: f64,
}

impl Default for QpSettings {
    fn default() -> Self {
        QpSettings {
            tol: 1e-9,
            max_iter: 200,
            time_limit_s: f64::INFINITY,
        }
    }
}

/// Clarabel met its full tolerances, or only its reduced ones (AlmostSolved).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accuracy {
    Full,
    Reduced,
}

#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    pub delta: Vec<f64>,
    /// μ of the equality row (the pressure increment); 0 without one.
    pub multiplier: f64,
    /// λ_k ≥ 0 per gap row (N).
    pub forces: Vec<f64>,
    pub accuracy: Accuracy,
    pub iterations: u32,
    pub solve_time_s: f64,
}

/// How a contact ended up, for the sensitivity step (strict complementarity needed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactState {
    Active,
    Inactive,
    /// Both λ and the linearised gap are below their tolerances.
    Weak,
}

impl QpSolution {
    /// Classifies each gap row with a force tolerance (N) and a gap tolerance (mm).
    pub fn states(&self, gaps: &[GapRow], force_tol: f64, gap_tol: f64) -> Vec<ContactState> {
        gaps.iter()
            .zip(&self.forces)
            .map(|(row, &lam)| {
                let g = row.linearised(&self.delta);
                match (lam > force_tol, g > gap_tol) {
                    (true, _) => ContactState::Active,
                    (false, true) => ContactState::Inactive,
                    (false, false) => ContactState::Weak,
                }
            })
            .collect()
    }
}

fn invalid(msg: String) -> ContactError {
    ContactError::InvalidInput(msg)
}

fn check_finite(name: &str, v: &[f64]) -> Result<(), ContactError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(invalid(format!("{name}[{i}] is not finite ({})", v[i]))),
        None => Ok(()),
    }
}

fn check_upper(p: &UpperCsc) -> Result<(), ContactError> {
    let n = p.n;
    if p.col_ptr.len() != n + 1 || p.col_ptr[0] != 0 {
        return Err(invalid(format!(
            "P: col_ptr must have n + 1 = {} entries from 0",
            n + 1
        )));
    }
    let nnz = p.col_ptr[n];
    if p.row_idx.len() != nnz || p.values.len() != nnz {
        return Err(invalid(format!(
            "P: col_ptr ends at {nnz} but there are {} rows and {} values",
            p.row_idx.len(),
            p.values.len()
        )));
    }
    for j in 0..n {
        let (s, e) = (p.col_ptr[j], p.col_ptr[j + 1]);
        if e < s {
            return Err(invalid(format!("P: col_ptr decreases at column {j}")));
        }
        let rows = &p.row_idx[s..e];
        if rows.iter().any(|&i| i > j) {
            return Err(invalid(format!(
                "P: column {j} has an entry below the diagonal (upper triangle only)"
            )));
        }
        if rows.windows(2).any(|w| w[0] >= w[1]) {
            return Err(invalid(format!("P: rows of column {j} are not strictly increasing")));
        }
    }
    check_finite("P", p.values)
}

fn check(qp: &ContactQp) -> Result<(), ContactError> {
    let n = qp.p.n;
    check_upper(&qp.p)?;
    if qp.q.len() != n {
        return Err(invalid(format!("q has {} entries for {n} variables", qp.q.len())));
    }
    check_finite("q", qp.q)?;
    if let Some(eq) = qp.equality {
        if eq.a.len() != n {
            return Err(invalid(format!("a has {} entries for {n} variables", eq.a.len())));
        }
        check_finite("a", eq.a)?;
        if !eq.b.is_finite() || eq.a.iter().all(|&v| v == 0.0) {
            return Err(invalid("the equality row is zero or its right side not finite".into()));
        }
    }
    for (k, row) in qp.gaps.iter().enumerate() {
        if !row.gap.is_finite() || row.entries.iter().any(|&(j, v)| j >= n || !v.is_finite()) {
            return Err(invalid(format!(
                "gap row {k}: a dof beyond {n} or a value that is not finite"
            )));
        }
    }
    Ok(())
}

/// The constraint matrix in compressed columns, duplicates summed.
fn constraint_matrix(qp: &ContactQp) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
    let n = qp.p.n;
    let mut trip: Vec<(usize, usize, f64)> = Vec::new();
    let mut rhs = Vec::new();
    let mut cones = Vec::new();
    if let Some(eq) = qp.equality {
        trip.extend(
            eq.a.iter()
                .enumerate()
                .filter(|(_, &v)| v != 0.0)
                .map(|(j, &v)| (j, 0, v)),
        );
        rhs.push(eq.b);
        cones.push(SupportedConeT::ZeroConeT(1));
    }
    let first = rhs.len();
    for (k, row) in qp.gaps.iter().enumerate() {
        trip.extend(row.entries.iter().map(|&(j, v)| (j, first + k, -v)));
        rhs.push(row.gap);
    }
    if !qp.gaps.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(qp.gaps.len()));
    }
    trip.sort_unstable_by_key(|&(c, r, _)| (c, r));
    let mut col_ptr = vec![0usize; n + 1];
    let mut rows: Vec<usize> = Vec::with_capacity(trip.len());
    let mut vals: Vec<f64> = Vec::with_capacity(trip.len());
    let mut last = (usize::MAX, usize::MAX);
    for (c, r, v) in trip {
        if (c, r) == last {
            *vals.last_mut().expect("a repeat follows an entry") += v;
            continue;
        }
        last = (c, r);
        rows.push(r);
        vals.push(v);
        col_ptr[c + 1] += 1;
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j];
    }
    (CscMatrix::new(rhs.len(), n, col_ptr, rows, vals), rhs, cones)
}

/// Solves the step QP; infeasible or unbounded problems and solver failures are errors.
pub fn solve_contact_qp(qp: &ContactQp, settings: &QpSettings) -> Result<QpSolution, ContactError> {
    check(qp)?;
    let n = qp.p.n;
    let p = CscMatrix::new(n, n, qp.p.col_ptr.to_vec(), qp.p.row_idx.to_vec(), qp.p.values.to_vec());
    let (a, rhs, cones) = constraint_matrix(qp);
    let s = DefaultSettings::<f64> {
        verbose: false,
        max_iter: settings.max_iter,
        time_limit: settings.time_limit_s,
        tol_gap_abs: settings.tol,
        tol_gap_rel: settings.tol,
        tol_feas: settings.tol,
        ..Default::default()
    };
    let mut solver = DefaultSolver::new(&p, qp.q, &a, &rhs, &cones, s)
        .map_err(|e| ContactError::InvalidInput(format!("Clarabel rejected the problem: {e}")))?;
    solver.solve();
    let sol = &solver.solution;
    let accuracy = match sol.status {
        SolverStatus::Solved => Accuracy::Full,
        SolverStatus::AlmostSolved => Accuracy::Reduced,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => return Err(ContactError::Infeasible),
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => return Err(ContactError::Unbounded),
        other => {
            return Err(ContactError::QpFailed {
                status: format!("{other:?}"),
                iterations: sol.iterations,
            })
        }
    };
    let first = usize::from(qp.equality.is_some());
    Ok(QpSolution {
        delta: sol.x.clone(),
        multiplier: if first == 1 { -sol.z[0] } else { 0.0 },
        forces: sol.z[first..].to_vec(),
        accuracy,
        iterations: sol.iterations,
        solve_time_s: sol.solve_time,
    })
}
