//! Volume-controlled implicit quasi-static solver.
//!
//! Each increment solves  min Π(x)  subject to  V(x) = V̄.  The KKT conditions are
//!   r = ∇Π − p ∇V = 0,   c = V − V̄ = 0,
//! and the multiplier p is the balloon pressure. Newton on the bordered system
//!   [ K̃   −∇V ] [δx]   [ −r ]
//!   [ ∇Vᵀ   0  ] [δp] = [ −c ],     K̃ = ∇²Π − p∇²V + μM,
//! is solved by two solves with one Cholesky factor of K̃ (the Schur complement):
//!   K̃a = −r,  K̃b = ∇V,  δp = (−c − ∇Vᵀa)/(∇Vᵀb),  δx = a + δp b.
//! M is the lumped reference area (mm² per node) and μ a shift: a small fixed floor
//! that removes the zero-energy modes of slack and wrinkled membrane (it enters the
//! matrix only, never the residual, so the converged state does not depend on it), and
//! a Levenberg shift raised when the factorisation meets a non-positive pivot or a step
//! is rejected, lowered after each accepted step.
//!
//! With `site.contact.sticking` > 0, Π also holds Σ ½ k_t (x_i − a_i)ᵀ(I − n_i n_iᵀ)(x_i − a_i)
//! over the balloon nodes i closed at the last converged state, a_i and n_i their position
//! and contact normal there (re-anchored after every converged state): a tangential drag
//! that relaxes between increments (notes/decisions.md, "Tangential sticking per increment").
//!
//! Increments start from a secant predictor in (u, p); a failed increment is halved,
//! and a run that cannot go on returns the converged part of the curve with a reason.
//! The stages of a solve (seating, unfolding, volume control) and warm starts from a
//! nearby converged curve are in `driver`; the descent at fixed pressure, volume control
//! through it and the contact multiplier updates in `pressure`; this module holds the
//! bordered Newton iterations.

mod driver;
mod pressure;
mod resume;
mod sticking;
pub use driver::{solve_implicit, solve_implicit_warm, WarmStart};
pub use resume::{ResumeError, SavedPoint, SavedStates, STATES_FILE};
pub use sticking::StickSpring;

use super::amg::AmgSettings;
use super::linear::{LowerPattern, NotPositiveDefinite, SparseCholesky};
use super::linear_solver::{LinearChoice, LinearSolver};
use super::minres::minres;
use super::ordering::OrderingChoice;
use super::SolveStats;
use crate::assembly::{Assembled, Assembler, ContactSummary};
use crate::model::Model;
use crate::problem::Problem;
use crate::units::mmhg_to_mpa;

/// Force scale floor: the nodal forces of a 1 mmHg pressure. The relaxed membrane has
/// states of zero energy and zero pressure (slack cones flatten towards the necks at no
/// cost), where a residual relative to the internal force alone never converges; with
/// the floor, Newton stops there at forces below newton_tol × (1 mmHg forces).
const FORCE_FLOOR_MMHG: f64 = 1.0;
use std::time::Instant;

/// A Newton iteration that cannot decrease the merit is accepted as converged when its
/// residuals are within this factor of the tolerances (counted in `stalled_increments`).
const STALL_FACTOR: f64 = 100.0;

/// Iterations of an increment in which the merit may grow (up to 4×).
const LENIENT_ITERATIONS: usize = 8;

/// The smoothed lumen's normals are retaken after a solve until no component moves by
/// more than this (a change δn moves an edge's bulge c = σ(n_a + n_b) by about δn h/2,
/// the surface by a quarter of that: ~2.5e-9 mm for 2 mm faces).
const NORMAL_TOL: f64 = 1e-8;

/// Penalty factor that turns the closed contacts into equality constraints for the
/// sensitivities: the wall's nodal stiffness is ~1e-2 N/mm against 10 N/mm penalties,
/// so × 1e4 leaves ~1e-7 relative, while K̃'s conditioning grows by the same 1e4.
const ACTIVE_SET_STIFFENING: f64 = 1e4;

/// Levenberg shifts beyond this (×μ0H per nodal area) mean the increment is lost.
const MAX_SHIFT: f64 = 1e3;

/// Converged states re-assembled on the patches of their closest points
/// (`Newton::settle_patches`) per Newton loop: a bound, so that a slave going back and
/// forth between two patches ends on the kept one rather than in a loop without end.
const MAX_SETTLES: usize = 3;

/// MINRES iterations allowed on an old factor before refactoring: each costs a solve pair
/// and a product with K̃, so a dozen stay well under one factorisation when the factor is
/// large (at 60,000 hexes a factorisation costs 20–40 solve pairs, notes/benchmarks.md).
const REUSE_ITERATIONS: usize = 12;

/// Relative residual asked of a reused direction: the relative force residual ρ of the
/// iterate, within these bounds. An error η in the direction leaves η ρ + O(ρ²) in the
/// next residual, so η ≤ ρ keeps Newton's quadratic rate (inexact Newton, Dembo,
/// Eisenstat & Steihaug 1982); the floor is near what the direct solve reaches.
const REUSE_TOL_MIN: f64 = 1e-11;
const REUSE_TOL_MAX: f64 = 1e-3;

/// Why one increment did not converge (the driver then cuts it back).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IncrementError {
    /// Residual or volume became NaN or infinite.
    NonFinite,
    /// No acceptable step, or `max_newton` iterations without convergence.
    NoConvergence,
    /// The run's wall-time budget (`solver.max_wall_s`) ran out inside the increment.
    TimeLimit,
}

/// Settings of the implicit solver.
#[derive(Debug, Clone, PartialEq)]
pub struct ImplicitSettings {
    /// Absolute target volumes run from V0 to this, ml.
    pub v_end_ml: f64,
    pub increments: usize,
    pub newton_tol: f64,
    pub volume_tol: f64,
    pub max_newton: usize,
    pub max_cutbacks: usize,
    /// Fixed shift floor relative to μ0 H per unit nodal area.
    pub regularisation: f64,
    /// Print every Newton step to stderr (the CLI sets it from SIZING_TRACE).
    pub trace: bool,
    /// Stop after the first point at or above this pressure, mmHg (0: none).
    pub p_stop_mmhg: f64,
    /// Seat the start state at this pressure first, mmHg (0: none).
    pub seat_pressure_mmhg: f64,
    /// Wall-time budget, s (0: none).
    pub max_wall_s: f64,
    /// Fill-reducing ordering of the factor.
    pub ordering: OrderingChoice,
    /// Reuse the last factor as a preconditioner before refactoring.
    pub factor_reuse: bool,
    /// The Newton matrix's solver (`solver.linear`).
    pub linear: LinearChoice,
}

impl ImplicitSettings {
    pub fn from_problem(problem: &Problem) -> ImplicitSettings {
        let s = &problem.solver;
        ImplicitSettings {
            v_end_ml: problem.inflation.v_end_ml,
            increments: problem.inflation.increments,
            newton_tol: s.newton_tol,
            volume_tol: s.volume_tol,
            max_newton: s.max_newton,
            max_cutbacks: s.max_cutbacks,
            regularisation: s.regularisation,
            trace: false,
            p_stop_mmhg: problem.inflation.p_stop_mmhg,
            seat_pressure_mmhg: problem.inflation.seat_pressure_mmhg,
            max_wall_s: s.max_wall_s,
            ordering: OrderingChoice::from_name(&s.ordering).unwrap_or_default(),
            factor_reuse: s.factor_reuse,
            linear: LinearChoice::from_name(&s.linear).unwrap_or_default(),
        }
    }
}

/// A point on the equilibrium path: free displacements and pressure (MPa).
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub u: Vec<f64>,
    pub pressure: f64,
}

/// Residual norms of one Newton iteration (for convergence studies).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationRecord {
    pub force_residual: f64,
    pub force_scale: f64,
    pub volume_residual: f64,
}

/// The Newton machinery of one model: pattern, factor, buffers.
pub struct Newton<'m> {
    model: &'m Model,
    assembler: Assembler,
    linear: LinearSolver,
    linear_choice: LinearChoice,
    /// Node positions of the last assembly (the multigrid's rigid motions).
    positions: Vec<[f64; 3]>,
    assembled: Assembled,
    shifted: Vec<f64>,
    diag_positions: Vec<usize>,
    /// μ0 H × nodal area / mean nodal area, per free dof.
    shift_weights: Vec<f64>,
    shift_floor: f64,
    ordering: OrderingChoice,
    /// Precondition with the last factor before refactoring (`reused_direction`).
    factor_reuse: bool,
    /// Newton iterations stop past this instant (`set_deadline`).
    deadline: Option<Instant>,
    pub stats: SolveStats,
    /// Residual history of the last increment.
    pub history: Vec<IterationRecord>,
    /// The last increment failed: the wall's modes were last updated at a rejected
    /// iterate, so the next increment starts by relaxing them (`Assembler::set_relax_modes`).
    modes_stale: bool,
    /// Tangential springs on the slaves closed at the last anchor (`anchor_sticking`).
    sticking: Vec<StickSpring>,
    /// Shift of the last successful factorisation (what a reused factor preconditions with).
    factored_shift: f64,
    /// Shift at which the last increment's first factorisation succeeded (or the last
    /// `factor_at`'s, for the sensitivities' own Newton): the next one's ladder starts one
    /// rung (×100) below it (`OPENING_RUNGS_BELOW`).
    opening_shift: f64,
}

/// How far below the last increment's opening shift the next one's ladder starts, as a
/// factor. Where the increments are large, K̃ at an increment's first state (the secant
/// predictor's) was indefinite from the second increment on (the tube on 5 increments,
/// coarse test 3 on its 8), and the ladder from the floor failed at 1e-8, 1e-6 and 1e-4
/// before 1e-2 served, three failed factorisations per increment; one rung below costs
/// one when nothing changed and lets the shift fall when K̃ has become definite
/// (decisions.md, "Slopes at the start … the increment's shift ladder remembered").
const OPENING_RUNGS_BELOW: f64 = 100.0;

/// The Cholesky factorisation of `pattern`, ordered as `choice` says (`solve::ordering`).
fn factorisation(model: &Model, pattern: LowerPattern, choice: OrderingChoice) -> SparseCholesky {
    if !choice.nested_dissection(pattern.n) {
        return SparseCholesky::new(pattern);
    }
    let ordering = super::ordering::for_model(model, &pattern);
    SparseCholesky::with_ordering(pattern, Some(&ordering))
}

/// The solver `linear` names for `pattern`: the ordered Cholesky factor, or multigrid
/// with each equation placed at its node's component.
fn linear_solver(model: &Model, pattern: LowerPattern, ordering: OrderingChoice, linear: LinearChoice) -> LinearSolver {
    match linear {
        LinearChoice::Cholesky => LinearSolver::Direct(Box::new(factorisation(model, pattern, ordering))),
        LinearChoice::Amg => {
            let (node_of, component_of) = model.dofs.equation_nodes();
            LinearSolver::multigrid(node_of, component_of, AmgSettings::default())
        }
    }
}

/// Relative residual asked of an iterative Newton direction at relative force residual
/// ρ. A direction error η leaves η ρ + O(ρ²) in the next residual (Dembo, Eisenstat &
/// Steihaug 1982), so η = ρ keeps the quadratic rate; once ρ² is below a tenth of the
/// Newton tolerance the next iterate converges whatever the rate, and η need only keep
/// η ρ below that tenth. Bounded to [`REUSE_TOL_MIN`, `REUSE_TOL_MAX`].
fn inexact_newton_tolerance(rho: f64, newton_tol: f64) -> f64 {
    let target = 0.1 * newton_tol;
    let eta = if rho * rho < target {
        target / rho.max(f64::MIN_POSITIVE)
    } else {
        rho
    };
    eta.clamp(REUSE_TOL_MIN, REUSE_TOL_MAX)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// A residual that a stalled iteration may be accepted at: within `STALL_FACTOR` of the
/// tolerance relative to the force scale.
fn within_stall_band(r: f64, scale: f64, tol: f64) -> bool {
    r <= STALL_FACTOR * tol * scale.max(f64::MIN_POSITIVE)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl<'m> Newton<'m> {
    pub fn new(model: &'m Model, regularisation: f64) -> Newton<'m> {
        Newton::with_ordering(model, regularisation, OrderingChoice::Auto)
    }

    /// As `new`, with the factor's fill-reducing ordering chosen (`solver.ordering`).
    pub fn with_ordering(model: &'m Model, regularisation: f64, ordering: OrderingChoice) -> Newton<'m> {
        Newton::with_solver(model, regularisation, ordering, LinearChoice::Cholesky)
    }

    /// As `with_ordering`, with the linear solver chosen (`solver.linear`).
    pub fn with_solver(
        model: &'m Model,
        regularisation: f64,
        ordering: OrderingChoice,
        linear_choice: LinearChoice,
    ) -> Newton<'m> {
        let assembler = Assembler::new(model);
        let pattern = assembler.pattern().clone();
        let diag_positions = pattern.diagonal_positions();
        let weights = model.shift_weights();
        let mut shift_weights = vec![0.0; model.dofs.n_free];
        for (dof, eq) in model.dofs.equation.iter().enumerate() {
            if let Some(i) = eq {
                shift_weights[*i] = model.stiffness_scale() * weights[dof / 3];
            }
        }
        let assembled = assembler.new_output();
        let shifted = assembled.matrix.clone();
        let linear = linear_solver(model, pattern, ordering, linear_choice);
        let stats = SolveStats {
            factor_entries: linear.factor_nnz(),
            ..SolveStats::default()
        };
        Newton {
            model,
            linear,
            linear_choice,
            positions: model.start.clone(),
            assembler,
            assembled,
            shifted,
            diag_positions,
            shift_weights,
            shift_floor: regularisation,
            ordering,
            factor_reuse: false,
            deadline: None,
            stats,
            history: Vec::new(),
            modes_stale: false,
            sticking: Vec::new(),
            factored_shift: f64::NAN,
            opening_shift: regularisation,
        }
    }

    /// The contact patches of the last assembly (None without contact).
    fn contact_patches(&self) -> Option<Vec<Option<usize>>> {
        self.assembler.contact.as_ref().map(|c| c.patches())
    }

    /// `assemble`, with the contact keeping `patches` near its edges (those of the state a
    /// trial starts from), not the last assembly's.
    fn assemble_from(&mut self, state: &State, patches: &Option<Vec<Option<usize>>>) -> [f64; 3] {
        if let (Some(p), Some(c)) = (patches, self.assembler.contact.as_mut()) {
            c.restore_patches(p.clone());
        }
        self.assemble(state)
    }

    fn assemble(&mut self, state: &State) -> [f64; 3] {
        let t = Instant::now();
        let x = self.model.positions(&state.u);
        let assembled = self
            .assembler
            .assemble(self.model, &x, state.pressure, &mut self.assembled);
        if assembled.is_ok() && !self.sticking.is_empty() {
            self.add_sticking(&x);
        }
        self.positions = x;
        self.stats.assembly_s += t.elapsed().as_secs_f64();
        let a = &self.assembled;
        let r: f64 = a
            .grad_energy
            .iter()
            .zip(&a.grad_volume)
            .map(|(ge, gv)| (ge - state.pressure * gv).powi(2))
            .sum::<f64>()
            .sqrt();
        // The floor makes the test meaningful in slack states, where every force is ~0.
        let pressure_floor = mmhg_to_mpa(FORCE_FLOOR_MMHG);
        let scale = norm(&a.grad_energy).max(state.pressure.abs().max(pressure_floor) * norm(&a.grad_volume));
        if assembled.is_err() {
            // An inverted wall element: a non-finite residual rejects the trial state.
            return [f64::NAN, scale, a.volume];
        }
        [r, scale, a.volume]
    }

    fn factor(&mut self, shift: f64) -> Result<(), NotPositiveDefinite> {
        let t = Instant::now();
        self.fill_shifted(shift);
        let before = self.linear.hierarchy_counts();
        let result = self
            .linear
            .factor(self.assembler.pattern(), &self.shifted, &self.positions);
        if let (Some((b0, r0, _)), Some((b1, r1, levels))) = (before, self.linear.hierarchy_counts()) {
            self.stats.hierarchy_builds += b1 - b0;
            self.stats.hierarchy_reuses += r1 - r0;
            self.stats.multigrid_levels = self.stats.multigrid_levels.max(levels);
        }
        if result.is_ok() {
            self.factored_shift = shift;
            // The multigrid's coarse factor exists only from here.
            self.stats.factor_entries = self.stats.factor_entries.max(self.linear.factor_nnz());
        }
        self.stats.factorisations += 1;
        self.stats.factor_s += t.elapsed().as_secs_f64();
        result
    }

    /// `shifted` ← the assembled K̃ + shift W (W the nodal-area weights on the diagonal).
    fn fill_shifted(&mut self, shift: f64) {
        self.shifted.copy_from_slice(&self.assembled.matrix);
        for (i, &pos) in self.diag_positions.iter().enumerate() {
            self.shifted[pos] += shift * self.shift_weights[i];
        }
    }

    /// The Newton direction on the current K̃ + shift W by MINRES preconditioned with the
    /// last factor (of an earlier iterate's matrix), when `factor_reuse` is on (the direct
    /// route; the multigrid route reuses its hierarchy instead, `LinearSolver::set_reuse`) and both
    /// solves reach the relative residual `tol` within `REUSE_ITERATIONS`; None otherwise,
    /// and the caller refactors. Also None when a solve shows K̃ + shift W not positive
    /// (xᵀ b ≤ 0), where the direct path would have raised the shift.
    fn reused_direction(
        &mut self,
        shift: f64,
        pressure: f64,
        volume_error: f64,
        tol: f64,
        trace: bool,
    ) -> Option<(Vec<f64>, f64)> {
        let rhs = self.negative_force_residual(pressure);
        let grad_volume = self.assembled.grad_volume.clone();
        let solved = self.reused_solves(shift, &[&rhs, &grad_volume], tol, trace)?;
        let [step, b]: [Vec<f64>; 2] = solved.try_into().ok()?;
        Some(self.bordered(step, &b, volume_error))
    }

    /// (K̃ + shift W)⁻¹ b for each of `rhs` by MINRES preconditioned with the last factor
    /// (`reused_direction`); None, counted as a reuse failure, when any one misses `tol`
    /// within `REUSE_ITERATIONS` or shows xᵀb ≤ 0, or when reuse is off or nothing is
    /// factored yet. With `trace`, each attempt is printed (its shift against the factor's).
    fn reused_solves(&mut self, shift: f64, rhs: &[&[f64]], tol: f64, trace: bool) -> Option<Vec<Vec<f64>>> {
        if !self.factor_reuse || !self.linear.is_factored() {
            return None;
        }
        let t = Instant::now();
        self.fill_shifted(shift);
        let (pattern, values) = (self.assembler.pattern(), &self.shifted);
        let cholesky = self.linear.direct_mut()?;
        let mut products = 0;
        let mut apply = |v: &[f64], out: &mut [f64]| {
            products += 1;
            pattern.symmetric_mul(values, v, out)
        };
        let mut precondition = |v: &mut [f64]| cholesky.solve_in_place(v);
        let mut solved = Vec::with_capacity(rhs.len());
        for b in rhs {
            let x = minres(b, &mut apply, &mut precondition, 0.1 * tol, REUSE_ITERATIONS);
            let mut residual = vec![0.0; b.len()];
            apply(&x, &mut residual);
            let error = residual
                .iter()
                .zip(b.iter())
                .map(|(kx, bi)| (kx - bi).powi(2))
                .sum::<f64>()
                .sqrt();
            if error > tol * norm(b) || dot(&x, b) <= 0.0 {
                break;
            }
            solved.push(x);
        }
        self.stats.reuse_products += products;
        self.stats.solve_s += t.elapsed().as_secs_f64();
        if trace {
            eprintln!(
                "reuse at shift {shift:.1e} on the factor at {:.1e}: {products} products, {}",
                self.factored_shift,
                if solved.len() < rhs.len() { "failed" } else { "taken" }
            );
        }
        if solved.len() < rhs.len() {
            self.stats.reuse_failures += 1;
            return None;
        }
        self.stats.reused_directions += 1;
        Some(solved)
    }

    /// `attempt` at `shift`, then at shifts raised by `growth` (at least to 1e-6) while it
    /// finds the matrix not positive definite; `shift` ends at the one that served. Err
    /// past `MAX_SHIFT`. `trace` names the attempt in the trace of each failure.
    fn with_raised_shift<T>(
        &mut self,
        shift: &mut f64,
        growth: f64,
        trace: Option<&str>,
        mut attempt: impl FnMut(&mut Self, f64) -> Result<T, NotPositiveDefinite>,
    ) -> Result<T, IncrementError> {
        loop {
            match attempt(self, *shift) {
                Ok(done) => return Ok(done),
                Err(e) => {
                    if let Some(what) = trace {
                        eprintln!("{what} failed at shift {:.1e}: {e}", *shift);
                    }
                    *shift = (*shift * growth).max(1e-6);
                    if *shift > MAX_SHIFT {
                        return Err(IncrementError::NoConvergence);
                    }
                }
            }
        }
    }

    /// Newton direction (δu, δp) from the current factor; Err when the multigrid
    /// route's solve finds the matrix not positive definite.
    fn direction(&mut self, pressure: f64, volume_error: f64) -> Result<(Vec<f64>, f64), NotPositiveDefinite> {
        let mut step = self.negative_force_residual(pressure);
        let mut b = self.assembled.grad_volume.clone();
        let solved = self
            .solve_with_factor(&mut step)
            .and_then(|_| self.solve_with_factor(&mut b));
        solved.map(|_| self.bordered(step, &b, volume_error))
    }

    /// rhs ← (K̃ + s W)⁻¹ rhs with the last factor or multigrid hierarchy; every such
    /// solve's time is counted here (on the multigrid route the seat's and the floor's
    /// solves are most of a run).
    fn solve_with_factor(&mut self, rhs: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        let t = Instant::now();
        let before = self.linear_iterations();
        let solved = self.linear.solve_in_place(rhs);
        self.stats.linear_iterations += self.linear_iterations() - before;
        self.stats.solve_s += t.elapsed().as_secs_f64();
        solved
    }

    fn linear_iterations(&self) -> usize {
        match &self.linear {
            LinearSolver::Multigrid(m) => m.iterations,
            LinearSolver::Direct(_) => 0,
        }
    }

    /// −(∇Π − p∇V) at the last assembly: the right-hand side of the force equations.
    fn negative_force_residual(&self, pressure: f64) -> Vec<f64> {
        let a = &self.assembled;
        a.grad_energy
            .iter()
            .zip(&a.grad_volume)
            .map(|(ge, gv)| -(ge - pressure * gv))
            .collect()
    }

    /// The bordered Newton step from the two solves step = K⁻¹(−r), b = K⁻¹∇V: the pressure
    /// change dp that makes the linearised volume error vanish, and step + dp b.
    fn bordered(&self, mut step: Vec<f64>, b: &[f64], volume_error: f64) -> (Vec<f64>, f64) {
        let gv = &self.assembled.grad_volume;
        let dp = (-volume_error - dot(gv, &step)) / dot(gv, b);
        step.iter_mut().zip(b).for_each(|(s, bi)| *s += dp * bi);
        (step, dp)
    }

    /// Solve one increment to V = `target` (mm³) from `state`; Ok(iterations) on success.
    pub fn solve_increment(
        &mut self,
        state: &mut State,
        target: f64,
        increment: f64,
        settings: &ImplicitSettings,
    ) -> Result<usize, IncrementError> {
        let result = self.solve_increment_from(state, target, increment, settings);
        self.modes_stale = result.is_err();
        result
    }

    fn solve_increment_from(
        &mut self,
        state: &mut State,
        target: f64,
        increment: f64,
        settings: &ImplicitSettings,
    ) -> Result<usize, IncrementError> {
        self.history.clear();
        let mut shift = (self.opening_shift / OPENING_RUNGS_BELOW).max(self.shift_floor);
        // After a failure the state is reset to the last converged one, far from where the
        // modes were last updated: relax them once rather than extrapolate from there.
        self.assembler.set_relax_modes(self.modes_stale);
        let mut current = self.assemble_whole(state);
        self.assembler.set_relax_modes(false);
        let volume_scale = target.abs();
        let falls_back = self.falls_back_by_pressure();
        let mut merit_raises = 0;
        let mut settles = 0;
        for iteration in 0..=settings.max_newton {
            let [r, scale, volume] = current;
            let c = volume - target;
            self.history.push(IterationRecord {
                force_residual: r,
                force_scale: scale,
                volume_residual: c,
            });
            if !r.is_finite() || !c.is_finite() {
                return Err(IncrementError::NonFinite);
            }
            if self.past_deadline() {
                return Err(IncrementError::TimeLimit);
            }
            let force_ok = r <= settings.newton_tol * scale.max(f64::MIN_POSITIVE);
            if force_ok && c.abs() <= settings.volume_tol * volume_scale {
                if let Some(settled) = self.settle_within(state, &mut settles, iteration < settings.max_newton) {
                    current = settled;
                    continue;
                }
                return Ok(iteration);
            }
            if iteration == settings.max_newton {
                break;
            }
            // Force residual relative to the internal force, volume error relative to the
            // increment: both are O(1) at the start of an increment.
            let merit = |r: f64, scale: f64, c: f64| r / scale.max(f64::MIN_POSITIVE) + c.abs() / increment.abs();
            let mut m0 = merit(r, scale, c);
            let mut accepted = false;
            for attempt in 0..6 {
                // A rejected step raised the shift: the next direction is from a fresh factor.
                let tol = (r / scale.max(f64::MIN_POSITIVE)).clamp(REUSE_TOL_MIN, REUSE_TOL_MAX);
                let reused = if attempt == 0 {
                    self.reused_direction(shift, state.pressure, c, tol, settings.trace)
                } else {
                    None
                };
                let (du, dp) = match reused {
                    Some(direction) => direction,
                    None => {
                        // The multigrid route solves only as exactly as Newton needs.
                        let eta = inexact_newton_tolerance(r / scale.max(f64::MIN_POSITIVE), settings.newton_tol);
                        let trace = settings.trace.then_some("factorisation");
                        let direction = self.with_raised_shift(&mut shift, 100.0, trace, |newton, shift| {
                            newton.linear.set_tolerance(Some(eta));
                            let solved = newton.factor(shift).and_then(|_| newton.direction(state.pressure, c));
                            newton.linear.set_tolerance(None);
                            solved
                        })?;
                        if iteration == 0 && attempt == 0 {
                            self.opening_shift = shift;
                        }
                        direction
                    }
                };
                // Early iterations may raise the merit (the predictor is force-free);
                // later ones must decrease it (Armijo with halving), which stops the
                // cycling that the tangent's jumps at regime boundaries can cause.
                // Every trial is judged with the contact patches of the state it starts from.
                let patches = self.contact_patches();
                for step in [1.0, 0.5, 0.25] {
                    let trial = State {
                        u: state.u.iter().zip(&du).map(|(u, d)| u + step * d).collect(),
                        pressure: state.pressure + step * dp,
                    };
                    let next = self.assemble_from(&trial, &patches);
                    let m1 = merit(next[0], next[1], next[2] - target);
                    if settings.trace {
                        eprintln!(
                            "iteration {iteration}: shift {shift:.1e}, step {step}, |r| {r:.3e} -> {:.3e}, volume error {c:.3e} -> {:.3e}, merit {m0:.3e} -> {m1:.3e}, p {:.4e} MPa",
                            next[0],
                            next[2] - target,
                            trial.pressure
                        );
                    }
                    let acceptable = if iteration < LENIENT_ITERATIONS {
                        iteration == 0 || m1 <= 4.0 * m0
                    } else {
                        m1 < (1.0 - 1e-4 * step) * m0
                    };
                    if m1.is_finite() && acceptable {
                        // A second lenient rise is a cycle between two states (coarse test
                        // 3's first increment: merit 1.0, 0.48, 1.0, 0.60, 1.0, … for eight
                        // iterations, then seven more to `max_newton`, 21 factorisations in
                        // all): where the energy descent by pressure can take over, hand
                        // the increment to it now.
                        if falls_back && iteration > 0 && m1 > m0 {
                            merit_raises += 1;
                            if merit_raises > 1 {
                                return Err(IncrementError::NoConvergence);
                            }
                        }
                        *state = trial;
                        current = self.widen_pattern_if_missed(state, &patches).unwrap_or(next);
                        shift = (shift * 0.1).max(self.shift_floor);
                        accepted = true;
                        break;
                    }
                }
                if accepted {
                    break;
                }
                shift = (shift * 100.0).max(1e-6);
                // Shifts this large leave steps too short to matter (seen: ×100 up to 1e10,
                // six factorisations and eighteen trials for nothing); with a fallback the
                // increment is lost here, as when the factorisation's ladder ends.
                if falls_back && shift > MAX_SHIFT {
                    break;
                }
                // As in `descend_at_pressure_relaxed`: the state is re-assembled on its own
                // patches (`ContactTerm::restore_patches`), so its merit is what it was.
                let again = self.assemble_from(state, &patches);
                m0 = merit(again[0], again[1], again[2] - target);
            }
            if !accepted {
                // No step decreases the merit: the tangent's jumps where Gauss points sit
                // on a regime boundary (the relaxed energy is only C¹) stall Newton at a
                // small residual. Accept if it is within STALL_FACTOR of the tolerance.
                let stalled_ok = within_stall_band(r, scale, settings.newton_tol)
                    && c.abs() <= STALL_FACTOR * settings.volume_tol * volume_scale;
                if stalled_ok {
                    self.stats.stalled_increments += 1;
                    return Ok(iteration);
                }
                break;
            }
            self.stats.newton_iterations += 1;
        }
        Err(IncrementError::NoConvergence)
    }
}

impl Newton<'_> {
    /// Stop Newton iterations past `deadline` (IncrementError::TimeLimit): the run's
    /// budget is then kept inside a long increment too, not only between increments.
    pub fn set_deadline(&mut self, deadline: Option<Instant>) {
        self.deadline = deadline;
    }

    fn past_deadline(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() > d)
    }

    /// Let the volume-controlled Newton take its directions by MINRES preconditioned with
    /// the last factor, refactoring only when that does not converge (`solver.factor_reuse`).
    pub fn set_factor_reuse(&mut self, on: bool) {
        self.factor_reuse = on;
        self.linear.set_reuse(on);
    }

    /// Rebuild the matrix pattern (and the factor's symbolic analysis) when the lumen
    /// nodes near the balloon's nodes at `state` differ from those of the pattern.
    /// The smoothed lumen's normals are retaken at `state` either way.
    pub fn refresh_contact_pattern(&mut self, state: &State) {
        let (Some(term), Some(c)) = (&mut self.assembler.contact, &self.model.wall_contact) else {
            return;
        };
        let x = self.model.positions(&state.u);
        term.refresh_normals(c, &x);
        let Ok(fresh) = crate::assembly::contact_candidates(c, &x) else {
            return;
        };
        if !term.candidates_changed(&fresh) {
            return;
        }
        let t = Instant::now();
        let mut assembler = Assembler::at_positions(self.model, &x);
        assembler.take_state(&self.assembler);
        self.install_assembler(assembler, t);
    }

    /// After a step is accepted whose assembly dropped tangent entries outside the pattern
    /// (a closed slave on a patch beyond its candidates), widen the pattern to the closed
    /// patches and re-assemble `state` on its `patches`: the next direction then comes
    /// from the whole tangent, not one with holes (which can make it indefinite).
    /// Returns the re-assembly's [|r|, scale, V] (the same state; the values move only by
    /// the incompatible modes' update at each assembly), None when nothing was dropped.
    fn widen_pattern_if_missed(&mut self, state: &State, patches: &Option<Vec<Option<usize>>>) -> Option<[f64; 3]> {
        let misses = self.assembler.contact.as_ref().map_or(0, |c| c.pattern_misses);
        if misses == 0 {
            return None;
        }
        let t = Instant::now();
        let widened = self.assembler.widened(self.model)?;
        self.install_assembler(widened, t);
        self.stats.pattern_widenings += 1;
        Some(self.assemble_from(state, patches))
    }

    /// At a converged `state`, re-assemble with no kept patches, so that each closed slave
    /// takes the patch that holds its closest point rather than the one it kept past an
    /// edge (`smooth::STICKY_OVERSHOOT`). Returns None when no slave changed patch (the
    /// state and its assembly stand), else the re-assembly's [|r|, scale, V] for the Newton
    /// loop to go on from. Why: a kept patch is a convergence aid, and the state it leaves
    /// depends on the path (seen at ~1e-7 mm, enough to move the differences of whole
    /// solves that check the sensitivities; notes/benchmarks.md, "Session 26").
    fn settle_patches(&mut self, state: &State) -> Option<[f64; 3]> {
        // Where the patches meet with kinks (the smoothed lumen) a slave moved to the
        // patch of its closest point can jump in force and the descent that follows
        // cycles (seen: the cylinder in the tube on the smoothed lumen stalled); only a
        // lumen of spline patches, C¹ across edges, is settled.
        if !self.model.wall_contact.as_ref().is_some_and(|c| c.spline_everywhere()) {
            return None;
        }
        if !self.assembler.contact.as_ref()?.kept_past_edge() {
            return None;
        }
        let kept = self.contact_patches()?;
        let open = vec![None; kept.len()];
        let settled = self.assemble_from(state, &Some(open));
        let moved = self.contact_patches()? != kept;
        self.stats.patch_settles += usize::from(moved);
        moved.then_some(settled)
    }

    /// `settle_patches` while a Newton loop has settles left (`MAX_SETTLES`, counted in
    /// `settles`) and an iteration to re-converge in (`room`).
    fn settle_within(&mut self, state: &State, settles: &mut usize, room: bool) -> Option<[f64; 3]> {
        if *settles >= MAX_SETTLES || !room {
            return None;
        }
        let settled = self.settle_patches(state)?;
        *settles += 1;
        Some(settled)
    }

    /// `assemble`, then widen the pattern if that dropped entries (`widen_pattern_if_missed`,
    /// on the patches just met): the start of a Newton loop, or a tangent that must be whole.
    fn assemble_whole(&mut self, state: &State) -> [f64; 3] {
        let assembled = self.assemble(state);
        let patches = self.contact_patches();
        self.widen_pattern_if_missed(state, &patches).unwrap_or(assembled)
    }

    /// Make `assembler` (a new pattern) the solver's, with a fresh symbolic factorisation.
    fn install_assembler(&mut self, assembler: Assembler, t: Instant) {
        let pattern = assembler.pattern().clone();
        self.diag_positions = pattern.diagonal_positions();
        self.linear = linear_solver(self.model, pattern, self.ordering, self.linear_choice);
        self.linear.set_reuse(self.factor_reuse);
        self.stats.factor_entries = self.stats.factor_entries.max(self.linear.factor_nnz());
        self.assembled = assembler.new_output();
        self.shifted = self.assembled.matrix.clone();
        self.assembler = assembler;
        self.stats.pattern_rebuilds += 1;
        self.stats.factor_s += t.elapsed().as_secs_f64();
    }

    /// Contact totals of the last assembly (None without contact).
    pub fn contact_summary(&self) -> Option<ContactSummary> {
        Some(
            self.assembler
                .contact
                .as_ref()?
                .summary(self.model.wall_contact.as_ref()?),
        )
    }

    /// Contact force per slave at the last assembly (None without contact).
    pub fn contact_forces(&self) -> Option<Vec<f64>> {
        Some(self.assembler.contact.as_ref()?.forces())
    }

    /// The multiplier estimates λ̂ (N per balloon node), to save before an increment.
    pub fn contact_multipliers(&self) -> Option<Vec<f64>> {
        self.assembler.contact.as_ref().map(|c| c.multipliers.clone())
    }

    pub fn set_contact_multipliers(&mut self, multipliers: Option<Vec<f64>>) {
        if let (Some(c), Some(m)) = (&mut self.assembler.contact, multipliers) {
            c.multipliers = m;
        }
    }

    /// Assemble (wall modes relaxed) and factor K̃ at a (converged) state for sensitivity
    /// solves; the shift starts at the floor, or one rung (×100) below the last call's
    /// where that was above it (successive curve points past a tube's pressure maximum
    /// stay indefinite: the ladder from the floor failed three times at each), and is
    /// raised ×100 while the factorisation meets non-positive pivots. Returns the shift
    /// used: the same rung as from the floor unless K̃ became definite at a lower one.
    pub fn factor_at(&mut self, state: &State) -> Result<f64, NotPositiveDefinite> {
        // The states may be far from the last assembly (successive curve points): relax
        // the wall's modes so that the tangent is the exact reduced Hessian there.
        self.assembler.set_relax_modes(true);
        self.assemble(state);
        self.assembler.set_relax_modes(false);
        let mut shift = (self.opening_shift / OPENING_RUNGS_BELOW).max(self.shift_floor);
        loop {
            match self.factor(shift) {
                Ok(()) => {
                    self.opening_shift = shift;
                    return Ok(shift);
                }
                Err(e) if shift * 100.0 > MAX_SHIFT => return Err(e),
                Err(_) => shift *= 100.0,
            }
        }
    }

    /// The next increment's or `factor_at`'s ladder starts from the floor again (a trial
    /// factorisation that is not a curve point's must not raise the next point's start).
    pub fn forget_opening_shift(&mut self) {
        self.opening_shift = self.shift_floor;
    }

    /// `factor_at` for a model with wall contact, at a converged state whose nodal
    /// contact forces were `forces`: normals retaken at the state, the closed set held
    /// as equality constraints (`ContactTerm::hold_active_set`, penalties × 1e4).
    pub fn factor_at_with_contact(&mut self, state: &State, forces: &[f64]) -> Result<f64, NotPositiveDefinite> {
        let Some(term) = &mut self.assembler.contact else {
            return self.factor_at(state);
        };
        term.multipliers.copy_from_slice(forces);
        self.refresh_contact_pattern(state);
        self.assemble_whole(state);
        if let (Some(term), Some(c)) = (&mut self.assembler.contact, &self.model.wall_contact) {
            term.hold_active_set(c, forces, ACTIVE_SET_STIFFENING);
        }
        self.factor_at(state)
    }

    /// Solve K̃ y = rhs in place with the last factor. The sensitivities' Newton is built
    /// with the direct factor (`Newton::with_ordering`), whose solve cannot fail; a
    /// multigrid solve that meets non-positive curvature leaves rhs as it was and is
    /// counted in `SolveStats::linear_failures`.
    pub fn solve_factored(&mut self, rhs: &mut [f64]) {
        if self.solve_with_factor(rhs).is_err() {
            self.stats.linear_failures += 1;
        }
    }

    /// Matrix pattern of the assembled K̃ (rebuilt when the contact neighbours change).
    pub fn pattern(&self) -> &crate::solve::linear::LowerPattern {
        self.assembler.pattern()
    }

    /// Arrays of the last assembly (∇Π, ∇V, K̃ values).
    pub fn assembled(&self) -> &Assembled {
        &self.assembled
    }
}

/// State (free displacements, pressure in MPa) of a curve point from its positions.
pub fn state_from_positions(model: &Model, x: &[[f64; 3]], pressure_mpa: f64) -> State {
    let mut u = vec![0.0; model.dofs.n_free];
    for (dof, eq) in model.dofs.equation.iter().enumerate() {
        if let Some(i) = eq {
            u[*i] = x[dof / 3][dof % 3] - model.mesh.nodes[dof / 3][dof % 3];
        }
    }
    State {
        u,
        pressure: pressure_mpa,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MembraneOgden;
    use crate::mesh::sphere::{cube_sphere, rigid_body_supports};

    /// Far from the solution the tolerance is the residual itself (quadratic rate kept);
    /// near it, what leaves the next residual a tenth of the tolerance; never outside the
    /// bounds.
    #[test]
    fn the_inexact_newton_tolerance_keeps_the_rate_and_then_only_the_tolerance() {
        let tol = 1e-9;
        assert_eq!(inexact_newton_tolerance(1e-4, tol), 1e-4);
        assert_eq!(inexact_newton_tolerance(0.5, tol), REUSE_TOL_MAX);
        // ρ = 1e-6: ρ² = 1e-12 < 1e-10, so η = 1e-10 / 1e-6 = 1e-4 and η ρ = 1e-10.
        let eta = inexact_newton_tolerance(1e-6, tol);
        assert!((eta - 1e-4).abs() < 1e-16, "{eta}");
        assert!(eta * 1e-6 <= 0.1 * tol * (1.0 + 1e-12));
        assert_eq!(inexact_newton_tolerance(1e-14, tol), REUSE_TOL_MAX);
        assert_eq!(inexact_newton_tolerance(1e-3, 1e-30), 1e-3);
        assert_eq!(inexact_newton_tolerance(1e-12, 1e-30), REUSE_TOL_MIN);
    }

    /// Source: Nielsen's shift rule in `descend_at_pressure_relaxed` divides the actual
    /// decrease of Π − pV by `predicted_decrease`, ½(−gᵀδ + σ δᵀWδ) for the shifted step
    /// δ = −(K̃ + σW)⁻¹g. Goal: that is the quadratic model's decrease −(gᵀδ + ½δᵀK̃δ).
    /// Set-up: the cube-sphere (R = 10 mm, n = 8) stretched uniformly by 1.04, taut
    /// everywhere (the energy is smooth there), at a pressure 20 % above its equilibrium
    /// value, so g ≠ 0; shifts raised until the step is short. Expected: the gain ratio
    /// ρ = actual / predicted tends to 1 with the step length (the cubic term of the
    /// energy makes 1 − ρ = O(|δ|/R) at most; measured 9e-3 at |δ| 1.2 mm down to 5e-7 at
    /// 5e-3 mm), so 1e-3 at the shortest step, and |1 − ρ| falling as the step shortens. A
    /// formula without σδᵀWδ would give ρ → 2 as σ grows (there −gᵀδ ≈ σδᵀWδ), one with
    /// it counted twice ρ → 2/3.
    #[test]
    fn predicted_decrease_is_the_quadratic_models_for_short_shifted_steps() {
        let mesh = cube_sphere(10.0, 8);
        let held = rigid_body_supports(&mesh, 10.0);
        let model = Model::new(mesh, &held, MembraneOgden::ptsx405(), 0.05, 4.0).unwrap();
        let mut newton = Newton::new(&model, 1e-8);
        let mut u = vec![0.0; model.dofs.n_free];
        for (dof, eq) in model.dofs.equation.iter().enumerate() {
            if let Some(i) = eq {
                u[*i] = 0.04 * model.mesh.nodes[dof / 3][dof % 3];
            }
        }
        // Laplace on the sphere at λ = 1.04 sets the equilibrium pressure; take it from the
        // volume gradient instead: p* = gᵀ∇V / |∇V|².
        let at = State { u, pressure: 0.0 };
        newton.assemble(&at);
        let a = &newton.assembled;
        let p_equilibrium = dot(&a.grad_energy, &a.grad_volume) / dot(&a.grad_volume, &a.grad_volume);
        let state = State {
            u: at.u.clone(),
            pressure: 1.2 * p_equilibrium,
        };
        let p = state.pressure;
        let mut ratios = Vec::new();
        for shift in [1e-1, 1e0, 1e1, 1e2] {
            newton.assemble(&state);
            let e0 = newton.assembled.energy - p * newton.assembled.volume;
            newton.factor(shift).unwrap();
            let minus_residual = newton.negative_force_residual(p);
            let mut step = minus_residual.clone();
            newton.linear.solve_in_place(&mut step).unwrap();
            let slope = -dot(&minus_residual, &step);
            let predicted = newton.predicted_decrease(&step, slope, shift);
            let trial = State {
                u: state.u.iter().zip(&step).map(|(u, d)| u + d).collect(),
                pressure: p,
            };
            newton.assemble(&trial);
            let e1 = newton.assembled.energy - p * newton.assembled.volume;
            let length = norm(&step);
            ratios.push((shift, length, (e0 - e1) / predicted));
        }
        eprintln!("(shift, |δ|, ρ): {ratios:?}");
        let (_, _, last) = ratios[ratios.len() - 1];
        assert!((last - 1.0).abs() < 1e-3, "{ratios:?}");
        for w in ratios.windows(2) {
            assert!(w[1].1 < w[0].1, "steps do not shorten: {ratios:?}");
            assert!(
                (w[1].2 - 1.0).abs() < (w[0].2 - 1.0).abs(),
                "ρ does not approach 1: {ratios:?}"
            );
        }
    }
}
