//! The Newton matrix's solver, chosen by `solver.linear`: a sparse Cholesky factor of
//! K̃ + s W (the default, `solve::linear`) or conjugate gradients preconditioned by
//! smoothed-aggregation multigrid (`solve::amg`), for walls whose factor does not fit in
//! memory or time (issue 6's 260,000-hex phantom: 1.25 × 10⁹ factor entries).
//!
//! Both answer the same three calls: `factor` (the direct route factors; the multigrid
//! route builds its hierarchy), `solve_in_place`, and a report that the matrix is not
//! positive definite, which the Newton driver reads as "raise the shift". The direct
//! route finds that at a pivot in `factor`; the multigrid route at a coarse pivot in
//! `factor` or at a direction of non-positive curvature in `solve_in_place`.

use crate::solve::amg::{Amg, AmgSettings, HierarchySummary};
use crate::solve::linear::{LowerPattern, NotPositiveDefinite, SparseCholesky};

/// Which solver `solver.linear` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearChoice {
    #[default]
    Cholesky,
    Amg,
}

impl LinearChoice {
    /// From the problem file's name for it (validated there).
    pub fn from_name(name: &str) -> Option<LinearChoice> {
        match name {
            "cholesky" => Some(LinearChoice::Cholesky),
            "amg" => Some(LinearChoice::Amg),
            _ => None,
        }
    }
}

/// A hierarchy is kept for the next matrices (only its finest level replaced,
/// `Amg::update_finest`) while their solves take at most this many times the iterations
/// per decade of residual of the first solve after it was built: the coarse levels then
/// still fit the new matrix, and their setup (two sparse triple products per level) is
/// saved. Per decade, because the Newton driver asks each solve for its own tolerance.
const REUSE_RATIO: f64 = 1.5;

/// Conjugate gradients with a multigrid hierarchy. It holds no copy of the matrix or its
/// pattern beyond the hierarchy's own (at the study's phantom every copy of the lower
/// triangle is 0.3 GiB against issue 6's 8 GiB).
pub struct Multigrid {
    node_of: Vec<usize>,
    component_of: Vec<usize>,
    settings: AmgSettings,
    /// The tolerance of the next solves (`set_tolerance`).
    tolerance: f64,
    hierarchy: Option<Amg>,
    /// The hierarchy belongs to the last matrix factored (a refresh that found the matrix
    /// not positive definite leaves it part old, part new).
    usable: bool,
    /// Conjugate-gradient iterations over all solves, and the solves that stopped at
    /// `AmgSettings::max_iterations` short of the tolerance.
    pub iterations: usize,
    pub unconverged: usize,
    /// The largest hierarchy built (finest level's unknowns first).
    largest: HierarchySummary,
    /// Hierarchies built (new or refreshed), and matrices that reused one
    /// (`LinearSolver::hierarchy_counts`).
    builds: usize,
    reuses: usize,
    /// Iterations per decade of residual of the first solve after the last build, and of
    /// the last solve.
    fresh_rate: Option<f64>,
    last_rate: f64,
    /// The next `factor` builds afresh: a reused hierarchy met non-positive curvature.
    stale: bool,
    /// Keep hierarchies for later matrices (`solver.factor_reuse`).
    reuse: bool,
}

impl Multigrid {
    /// A hierarchy for this matrix: the last one's refreshed on its own aggregates and
    /// patterns (`Amg::refresh`), or a new one where there is none or the refresh cannot
    /// keep the patterns.
    fn build(
        &mut self,
        pattern: &LowerPattern,
        values: &[f64],
        positions: &[[f64; 3]],
    ) -> Result<(), NotPositiveDefinite> {
        self.usable = false;
        let refreshed = match self.hierarchy.as_mut() {
            Some(amg) => amg.refresh(pattern, values, &self.node_of, &self.component_of, positions)?,
            None => false,
        };
        if !refreshed {
            // The old hierarchy goes first: two of the study's phantom do not fit.
            self.hierarchy = None;
            let settings = AmgSettings {
                tol: self.tolerance,
                ..self.settings
            };
            let amg = Amg::new(pattern, values, &self.node_of, &self.component_of, positions, settings)?;
            if amg.summary().unknowns.first() >= self.largest.unknowns.first() {
                self.largest = amg.summary().clone();
            }
            self.hierarchy = Some(amg);
        }
        self.usable = true;
        self.builds += 1;
        self.fresh_rate = None;
        self.stale = false;
        Ok(())
    }

    /// Whether the current hierarchy may serve the next matrix (`REUSE_RATIO`).
    fn reusable(&self) -> bool {
        match (self.reuse && !self.stale && self.usable, self.fresh_rate) {
            (true, Some(fresh)) => self.last_rate <= REUSE_RATIO * fresh,
            _ => false,
        }
    }

    fn factor(
        &mut self,
        pattern: &LowerPattern,
        values: &[f64],
        positions: &[[f64; 3]],
    ) -> Result<(), NotPositiveDefinite> {
        if self.reusable() {
            let amg = self.hierarchy.as_mut().expect("reusable means built");
            match amg.update_finest(pattern, values) {
                Ok(true) => {
                    self.reuses += 1;
                    return Ok(());
                }
                Ok(false) => {}
                // A non-positive diagonal leaves the finest level part replaced.
                Err(_) => self.usable = false,
            }
        }
        self.build(pattern, values, positions)
    }

    /// One solve. A reused hierarchy that meets non-positive curvature reports it like a
    /// fresh one (the Newton driver then raises the shift), and the next `factor` builds
    /// afresh, so a stale coarse level costs at most one raised shift.
    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        let tol = self.tolerance;
        let amg = self
            .hierarchy
            .as_mut()
            .filter(|_| self.usable)
            .expect("solve before a successful factor");
        amg.set_tolerance(tol);
        let (x, report) = amg.solve(rhs).inspect_err(|_| self.stale = true)?;
        self.iterations += report.iterations;
        // A solve that needed no iteration (zero right-hand side) says nothing of the rate.
        if report.iterations > 0 {
            let decades = -report.relative_residual.max(f64::MIN_POSITIVE).log10();
            self.last_rate = report.iterations as f64 / decades.max(1.0);
            if self.fresh_rate.is_none() {
                self.fresh_rate = Some(self.last_rate);
            }
        }
        if !report.converged {
            self.unconverged += 1;
        }
        rhs.copy_from_slice(&x);
        Ok(())
    }
}

pub enum LinearSolver {
    Direct(Box<SparseCholesky>),
    Multigrid(Box<Multigrid>),
}

impl LinearSolver {
    /// The multigrid route on `pattern`; `node_of[eq]` and `component_of[eq]` place each
    /// equation at a node's x, y or z (the blocks and rigid motions of the aggregation).
    pub fn multigrid(node_of: Vec<usize>, component_of: Vec<usize>, settings: AmgSettings) -> LinearSolver {
        LinearSolver::Multigrid(Box::new(Multigrid {
            node_of,
            component_of,
            settings,
            tolerance: settings.tol,
            hierarchy: None,
            usable: false,
            iterations: 0,
            unconverged: 0,
            largest: HierarchySummary::default(),
            builds: 0,
            reuses: 0,
            fresh_rate: None,
            last_rate: 0.0,
            stale: false,
            reuse: false,
        }))
    }

    /// Entries of the Cholesky factor (direct) or of the coarsest level's factor.
    pub fn factor_nnz(&self) -> usize {
        match self {
            LinearSolver::Direct(c) => c.factor_nnz(),
            LinearSolver::Multigrid(m) => m.largest.coarse_factor_entries,
        }
    }

    pub fn is_factored(&self) -> bool {
        match self {
            LinearSolver::Direct(c) => c.is_factored(),
            LinearSolver::Multigrid(m) => m.usable,
        }
    }

    /// Factor (direct) or build the hierarchy of (multigrid) the matrix whose lower
    /// triangle is `values` on `pattern` (the direct factor's own, from its symbolic
    /// analysis); `positions` are the nodes' current coordinates.
    pub fn factor(
        &mut self,
        pattern: &LowerPattern,
        values: &[f64],
        positions: &[[f64; 3]],
    ) -> Result<(), NotPositiveDefinite> {
        match self {
            LinearSolver::Direct(c) => c.factor(values),
            LinearSolver::Multigrid(m) => m.factor(pattern, values, positions),
        }
    }

    /// rhs ← A⁻¹ rhs with the last factor or hierarchy. Err (multigrid only) when
    /// conjugate gradients meet non-positive curvature; rhs is then left unchanged.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        match self {
            LinearSolver::Direct(c) => {
                c.solve_in_place(rhs);
                Ok(())
            }
            LinearSolver::Multigrid(m) => m.solve_in_place(rhs),
        }
    }

    /// The relative residual the multigrid route's solves stop at (None: its default,
    /// `AmgSettings::tol`); the direct route is exact and ignores it.
    pub fn set_tolerance(&mut self, tol: Option<f64>) {
        if let LinearSolver::Multigrid(m) = self {
            m.tolerance = tol.unwrap_or(m.settings.tol);
        }
    }

    /// Whether the multigrid route keeps a hierarchy for later matrices while it serves
    /// them (`REUSE_RATIO`); the direct route's reuse is the Newton driver's
    /// (`solver.factor_reuse`: MINRES on an older factor).
    pub fn set_reuse(&mut self, on: bool) {
        if let LinearSolver::Multigrid(m) = self {
            m.reuse = on;
        }
    }

    /// The multigrid route's hierarchies so far: (built or refreshed, matrices that reused
    /// one, levels of the largest built); None on the direct route.
    pub fn hierarchy_counts(&self) -> Option<(usize, usize, usize)> {
        match self {
            LinearSolver::Direct(_) => None,
            LinearSolver::Multigrid(m) => Some((m.builds, m.reuses, m.largest.unknowns.len())),
        }
    }

    /// The direct factor, for the solves that precondition with it (`factor_reuse`).
    pub fn direct_mut(&mut self) -> Option<&mut SparseCholesky> {
        match self {
            LinearSolver::Direct(c) => Some(c),
            LinearSolver::Multigrid(_) => None,
        }
    }
}
