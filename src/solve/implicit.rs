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
//! Increments start from a secant predictor in (u, p); a failed increment is halved,
//! and a run that cannot go on returns the converged part of the curve with a reason.

use super::linear::{NotPositiveDefinite, SparseCholesky};
use super::{Curve, CurvePoint, Failure, SolveStats};
use crate::assembly::{Assembled, Assembler};
use crate::model::Model;
use crate::observe::observe_point;
use crate::problem::Problem;
use crate::units::{ml_to_mm3, mm3_to_ml, mmhg_to_mpa};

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

/// Levenberg shifts beyond this (×μ0H per nodal area) mean the increment is lost.
const MAX_SHIFT: f64 = 1e3;

/// Why one increment did not converge (the driver then cuts it back).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IncrementError {
    /// Residual or volume became NaN or infinite.
    NonFinite,
    /// No acceptable step, or `max_newton` iterations without convergence.
    NoConvergence,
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
    cholesky: SparseCholesky,
    assembled: Assembled,
    shifted: Vec<f64>,
    diag_positions: Vec<usize>,
    /// μ0 H × nodal area / mean nodal area, per free dof.
    shift_weights: Vec<f64>,
    shift_floor: f64,
    pub stats: SolveStats,
    /// Residual history of the last increment.
    pub history: Vec<IterationRecord>,
    /// The last increment failed: the wall's modes were last updated at a rejected
    /// iterate, so the next increment starts by relaxing them (`Assembler::set_relax_modes`).
    modes_stale: bool,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl<'m> Newton<'m> {
    pub fn new(model: &'m Model, regularisation: f64) -> Newton<'m> {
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
        Newton {
            model,
            cholesky: SparseCholesky::new(pattern),
            assembler,
            assembled,
            shifted,
            diag_positions,
            shift_weights,
            shift_floor: regularisation,
            stats: SolveStats::default(),
            history: Vec::new(),
            modes_stale: false,
        }
    }

    fn assemble(&mut self, state: &State) -> [f64; 3] {
        let t = Instant::now();
        let x = self.model.positions(&state.u);
        let assembled = self
            .assembler
            .assemble(self.model, &x, state.pressure, &mut self.assembled);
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
        self.shifted.copy_from_slice(&self.assembled.matrix);
        for (i, &pos) in self.diag_positions.iter().enumerate() {
            self.shifted[pos] += shift * self.shift_weights[i];
        }
        let result = self.cholesky.factor(&self.shifted);
        self.stats.factorisations += 1;
        self.stats.factor_s += t.elapsed().as_secs_f64();
        result
    }

    /// Newton direction (δu, δp) from the current factor.
    fn direction(&mut self, pressure: f64, volume_error: f64) -> (Vec<f64>, f64) {
        let t = Instant::now();
        let a = &self.assembled;
        let mut step: Vec<f64> = a
            .grad_energy
            .iter()
            .zip(&a.grad_volume)
            .map(|(ge, gv)| -(ge - pressure * gv))
            .collect();
        let mut b = a.grad_volume.clone();
        self.cholesky.solve_in_place(&mut step);
        self.cholesky.solve_in_place(&mut b);
        let gv = &self.assembled.grad_volume;
        let dp = (-volume_error - dot(gv, &step)) / dot(gv, &b);
        step.iter_mut().zip(&b).for_each(|(s, bi)| *s += dp * bi);
        self.stats.solve_s += t.elapsed().as_secs_f64();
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
        let mut shift = self.shift_floor;
        // After a failure the state is reset to the last converged one, far from where the
        // modes were last updated: relax them once rather than extrapolate from there.
        self.assembler.set_relax_modes(self.modes_stale);
        let mut current = self.assemble(state);
        self.assembler.set_relax_modes(false);
        let volume_scale = target.abs();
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
            let force_ok = r <= settings.newton_tol * scale.max(f64::MIN_POSITIVE);
            if force_ok && c.abs() <= settings.volume_tol * volume_scale {
                return Ok(iteration);
            }
            if iteration == settings.max_newton {
                break;
            }
            // Force residual relative to the internal force, volume error relative to the
            // increment: both are O(1) at the start of an increment.
            let merit = |r: f64, scale: f64, c: f64| r / scale.max(f64::MIN_POSITIVE) + c.abs() / increment.abs();
            let m0 = merit(r, scale, c);
            let mut accepted = false;
            for _attempt in 0..6 {
                while let Err(e) = self.factor(shift) {
                    if settings.trace {
                        eprintln!("factorisation failed at shift {shift:.1e}: {e}");
                    }
                    shift = (shift * 100.0).max(1e-6);
                    if shift > MAX_SHIFT {
                        return Err(IncrementError::NoConvergence);
                    }
                }
                let (du, dp) = self.direction(state.pressure, c);
                // Early iterations may raise the merit (the predictor is force-free);
                // later ones must decrease it (Armijo with halving), which stops the
                // cycling that the tangent's jumps at regime boundaries can cause.
                for step in [1.0, 0.5, 0.25] {
                    let trial = State {
                        u: state.u.iter().zip(&du).map(|(u, d)| u + step * d).collect(),
                        pressure: state.pressure + step * dp,
                    };
                    let next = self.assemble(&trial);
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
                        *state = trial;
                        current = next;
                        shift = (shift * 0.1).max(self.shift_floor);
                        accepted = true;
                        break;
                    }
                }
                if accepted {
                    break;
                }
                shift = (shift * 100.0).max(1e-6);
                self.assemble(state);
            }
            if !accepted {
                // No step decreases the merit: the tangent's jumps where Gauss points sit
                // on a regime boundary (the relaxed energy is only C¹) stall Newton at a
                // small residual. Accept if it is within STALL_FACTOR of the tolerance.
                let stalled_ok = r <= STALL_FACTOR * settings.newton_tol * scale.max(f64::MIN_POSITIVE)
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
    /// Assemble (wall modes relaxed) and factor K̃ at a (converged) state for sensitivity
    /// solves; the shift is the fixed floor only, raised ×100 while the factorisation
    /// meets non-positive pivots. Returns the shift used.
    pub fn factor_at(&mut self, state: &State) -> Result<f64, NotPositiveDefinite> {
        // The states may be far from the last assembly (successive curve points): relax
        // the wall's modes so that the tangent is the exact reduced Hessian there.
        self.assembler.set_relax_modes(true);
        self.assemble(state);
        self.assembler.set_relax_modes(false);
        let mut shift = self.shift_floor;
        loop {
            match self.factor(shift) {
                Ok(()) => return Ok(shift),
                Err(e) if shift * 100.0 > MAX_SHIFT => return Err(e),
                Err(_) => shift *= 100.0,
            }
        }
    }

    /// Solve K̃ y = rhs in place with the last factor.
    pub fn solve_factored(&mut self, rhs: &mut [f64]) {
        let t = Instant::now();
        self.cholesky.solve_in_place(rhs);
        self.stats.solve_s += t.elapsed().as_secs_f64();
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

/// Observed point at `state` (volume reported as V0 plus the delivered volume).
fn point(model: &Model, state: &State, iterations: usize) -> (CurvePoint, Vec<[f64; 3]>) {
    let x = model.positions(&state.u);
    (observe_point(model, &x, state.pressure, iterations), x)
}

/// Inflate `model` under volume control from its start state to `settings.v_end_ml`.
pub fn solve_implicit(model: &Model, settings: &ImplicitSettings, progress: &mut dyn FnMut(f64)) -> Curve {
    let start = Instant::now();
    let mut newton = Newton::new(model, settings.regularisation);
    let mut state = state_from_positions(model, &model.start, 0.0);
    let (p0, x0) = point(model, &state, 0);
    let mut curve = Curve {
        points: vec![p0],
        states: vec![x0],
        failure: None,
        stats: SolveStats::default(),
    };
    let delivered_end = ml_to_mm3(settings.v_end_ml - model.v0_ml);
    let full_step = delivered_end / settings.increments as f64;
    let mut step = full_step;
    let mut delivered = 0.0;
    let mut previous: Option<(State, f64)> = None;
    let mut cutbacks = 0;
    while delivered < delivered_end * (1.0 - 1e-12) {
        let remaining = delivered_end - delivered;
        // A remainder far below the increment would be a step at the rounding floor of V.
        let this_step = if remaining - step < 1e-3 * full_step {
            remaining
        } else {
            step
        };
        let saved = state.clone();
        if let Some((prev, prev_step)) = &previous {
            let ratio = this_step / prev_step;
            state
                .u
                .iter_mut()
                .zip(&prev.u)
                .for_each(|(u, p)| *u += ratio * (*u - p));
            state.pressure += ratio * (state.pressure - prev.pressure);
        }
        match newton.solve_increment(&mut state, model.v_start + delivered + this_step, this_step, settings) {
            Ok(iterations) => {
                delivered += this_step;
                previous = Some((saved, this_step));
                newton.stats.increments += 1;
                let (p, x) = point(model, &state, iterations);
                let reached = settings.p_stop_mmhg > 0.0 && p.pressure_mmhg >= settings.p_stop_mmhg;
                curve.points.push(p);
                curve.states.push(x);
                progress(delivered / delivered_end);
                if reached {
                    break;
                }
                cutbacks = 0;
                if iterations <= 6 {
                    step = (step * 1.5).min(full_step);
                }
            }
            Err(error) => {
                state = saved;
                cutbacks += 1;
                newton.stats.cutbacks += 1;
                step *= 0.5;
                if cutbacks > settings.max_cutbacks {
                    let volume_ml = model.v0_ml + mm3_to_ml(delivered + this_step);
                    curve.failure = Some(match error {
                        IncrementError::NonFinite => Failure::NonFinite { volume_ml },
                        IncrementError::NoConvergence => Failure::IncrementTooSmall {
                            volume_ml,
                            increment_ml: mm3_to_ml(this_step),
                            cutbacks: cutbacks - 1,
                        },
                    });
                    break;
                }
            }
        }
    }
    newton.stats.wall_s = start.elapsed().as_secs_f64();
    curve.stats = newton.stats;
    curve
}
