//! The routes at fixed pressure, and volume control through them, for the folded balloon
//! and the balloon in a site (where slack zones make the bordered Newton's steps long):
//!   x*(p) = argmin Π(x) − p V(x)        (`descend_at_pressure`: Levenberg–Marquardt,
//!                                         Nielsen's shift rule on the gain ratio),
//!   p ← p + (V̄ − V(x*)) / (dV/dp),  dV/dp = ∇Vᵀ K̃⁻¹ ∇V   (`solve_increment_by_pressure`),
//! and, with wall contact, the augmented Lagrangian's multiplier updates
//! λ̂ ← max(0, λ̂ − k g) around either route (`with_multiplier_updates`).

use super::{
    dot, within_stall_band, ImplicitSettings, IncrementError, Newton, State, MAX_SHIFT, NORMAL_TOL, REUSE_TOL_MAX,
    REUSE_TOL_MIN,
};
use crate::assembly::{describe_contact_change, SlaveContact};

/// Relative residual below which a descent's state counts as near its equilibrium for the
/// patch freeze: the 60k balloon-in-tube's cycling states sat at 6.3e-4 (session 21) and
/// 1.2e-2 (session 22, after a quarter predictor), the wild trials of coarse test 4 and
/// of the test-3 control meshes that a freeze sent astray (a seating that then failed) at
/// 0.1–1 (decisions.md, "Frozen contact patches"). 3e-2 lies between; in the traces of
/// coarse tests 3 and 4 no refused patch-only trial lies between 1e-2 and 5e-2, so they
/// keep their paths.
const FREEZE_RESIDUAL: f64 = 3e-2;

/// Relative residual at which a descent on frozen patches that no step can lower any more
/// (the shift at its limit) is accepted: the state is a minimum on a kink between lumen
/// patches (each slave held to its patch up to half a face past the edge, and some lie
/// further), whose residual is the kink's force jump, not an unconverged step. Measured on
/// the 60k balloon-in-tube: stuck at 6.9e-4 (|r| 2.9e-5 N) with every trial moving 4
/// slaves across an edge. Counted in `SolveStats::kink_accepted`, not silent.
const KINK_RESIDUAL: f64 = 1e-3;

/// Trials a descent from a tangent predictor gets to come near its equilibrium (|r|/scale
/// ≤ `FREEZE_RESIDUAL`) before the outer Newton retreats to a quarter of the predictor,
/// in multiples of `solver.max_newton`; once near, the full budget. On coarse test 3 the
/// longest such descent took 23 trials (from |r|/scale 1, still 0.7 at trial 15, so a
/// count alone at max_newton would cut descents that converge); on the 60k
/// balloon-in-tube the descent from the full predictor crawled 107 trials to 5e-2, from a
/// quarter of it came within 3e-2 in 9 and then went on falling, slowly, across patch
/// kinks for 40 more (benchmarks.md, "Session 22", "Session 23").
const PREDICTOR_DESCENT: usize = 3;
/// Trials of any descent, in multiples of `solver.max_newton`.
const FULL_DESCENT: usize = 8;
/// The smallest predictor fraction tried: a quarter each retreat, five retreats.
const MIN_PREDICTOR_FRACTION: f64 = 1e-3;
/// Outer iterations of the pressure route, in multiples of `solver.max_newton`, of which
/// at most `max_newton` with the whole predictor: a step damped to f closes the volume
/// error by f, so after a retreat to 1/64 the fraction needs six doublings to come back
/// to whole steps (the 60k balloon-in-tube, session 23: every outer iteration retreated
/// to a quarter or below, and fifteen such steps leave 0.75^15 ≈ 1.3 % of the error).
const DAMPED_OUTER: usize = 3;

impl Newton<'_> {
    /// Equilibrium at a fixed pressure: min Π(x) − p V(x) by Newton with the shifted K̃
    /// and an Armijo line search on that energy (a true merit under pressure control, so
    /// the zero-pressure mechanisms of a folded balloon are crossed by descent), with the
    /// contact multiplier updates of `solve_increment_with_contact`.
    pub fn solve_at_pressure(
        &mut self,
        state: &mut State,
        settings: &ImplicitSettings,
    ) -> Result<usize, IncrementError> {
        let budget = FULL_DESCENT * settings.max_newton;
        self.with_multiplier_updates(state, |newton, state| {
            newton.descend_at_pressure(state, settings, budget)
        })
    }

    /// Levenberg–Marquardt descent on Π − pV: a step that does not lower the energy raises
    /// the shift (×2, ×4, … after successive refusals: shorter steps, turning towards the
    /// area-weighted gradient) instead of backtracking along a direction that the slack
    /// zones make far too long. At most `FULL_DESCENT × max_newton` trials, and at most
    /// `far_trials` while the state has not come within `FREEZE_RESIDUAL` of its scale.
    pub(super) fn descend_at_pressure(
        &mut self,
        state: &mut State,
        settings: &ImplicitSettings,
        far_trials: usize,
    ) -> Result<usize, IncrementError> {
        // The line search compares energies, so the wall's modes are relaxed at every
        // evaluation (Π a function of x alone), not updated once along the path.
        self.assembler.set_relax_modes(true);
        let result = self.descend_at_pressure_relaxed(state, settings, far_trials);
        self.assembler.set_relax_modes(false);
        self.freeze_patches(false);
        self.modes_stale = result.is_err();
        result
    }

    fn descend_at_pressure_relaxed(
        &mut self,
        state: &mut State,
        settings: &ImplicitSettings,
        far_trials: usize,
    ) -> Result<usize, IncrementError> {
        let p = state.pressure;
        let mut came_near = false;
        let mut settles = 0;
        let mut shift = self.shift_floor.max(1e-4);
        let mut current = self.assemble_whole(state);
        let mut energy = self.assembled.energy - p * self.assembled.volume;
        let mut rejected = 0;
        let mut raise = 2.0;
        for iteration in 0..(FULL_DESCENT * settings.max_newton) {
            let [r, scale, _] = current;
            if !r.is_finite() {
                return Err(IncrementError::NonFinite);
            }
            came_near |= r <= FREEZE_RESIDUAL * scale;
            if iteration >= far_trials && !came_near {
                return Err(IncrementError::NoConvergence);
            }
            if self.past_deadline() {
                return Err(IncrementError::TimeLimit);
            }
            if r <= settings.newton_tol * scale.max(f64::MIN_POSITIVE) {
                // A settle at the last trial would leave no trial to re-converge in.
                let room = iteration + 1 < FULL_DESCENT * settings.max_newton;
                if let Some(settled) = self.settle_within(state, &mut settles, room) {
                    current = settled;
                    energy = self.assembled.energy - p * self.assembled.volume;
                    continue;
                }
                return Ok(iteration);
            }
            let minus_residual = self.negative_force_residual(p);
            // With `factor_reuse`, the step first by MINRES on the last factor (an inexact
            // step still descends: the solve is refused unless stepᵀ(−r) > 0).
            let tol = (r / scale.max(f64::MIN_POSITIVE)).clamp(REUSE_TOL_MIN, REUSE_TOL_MAX);
            let reused = self
                .reused_solves(shift, &[&minus_residual], tol, settings.trace)
                .and_then(|mut solved| solved.pop());
            let step = match reused {
                Some(step) => step,
                None => {
                    let trace = settings.trace.then_some("seat factorisation");
                    self.with_raised_shift(&mut shift, 10.0, trace, |newton, shift| {
                        let mut step = minus_residual.clone();
                        newton.factor(shift).and_then(|_| newton.solve_with_factor(&mut step))?;
                        Ok(step)
                    })?
                }
            };
            // Directional derivative of Π − pV along the step: −rᵀK̃⁻¹r < 0.
            let slope = -dot(&minus_residual, &step);
            let trial = State {
                u: state.u.iter().zip(&step).map(|(u, d)| u + d).collect(),
                pressure: p,
            };
            let patches = self.contact_patches();
            let before = self.traced_contacts(settings);
            let next = self.assemble_from(&trial, &patches);
            let e1 = self.assembled.energy - p * self.assembled.volume;
            if settings.trace {
                let misses = self.assembler.contact.as_ref().map_or(0, |c| c.pattern_misses);
                eprintln!(
                    "seat {iteration}: shift {shift:.1e}, |r| {r:.3e} -> {:.3e} (scale {scale:.3e}), energy {energy:.9e} -> {e1:.9e}{}",
                    next[0],
                    if misses > 0 { format!(", {misses} tangent entries outside the pattern") } else { String::new() }
                );
                self.trace_trial(before.as_deref(), p, e1 > energy);
            }
            // Near the minimum the energy change falls to its rounding level (1e-16 of the
            // stored energies): there a step that lowers the residual is taken instead.
            let at_rounding = (e1 - energy).abs() <= 1e-11 * energy.abs().max(f64::MIN_POSITIVE);
            let descends = if at_rounding {
                next[0] < r
            } else {
                e1 <= energy + 1e-4 * slope
            };
            if next[0].is_finite() && descends {
                // A step that lowers the residual by less than a tenth at the energy's
                // rounding level counts as a stall, not as progress: at the residual's own
                // rounding floor such steps would otherwise reset the count forever while
                // the shift climbs to its limit (seen seating a 40-around balloon: |r|
                // 1.06e-10 against a stall band of 2.2e-9, "seating failed").
                let stagnates = at_rounding && next[0] > 0.9 * r;
                *state = trial;
                current = self.widen_pattern_if_missed(state, &patches).unwrap_or(next);
                // Nielsen's rule on the gain ratio ρ = actual / predicted decrease: the
                // shift falls (to a third at most) where the quadratic model held and rises
                // where it did not, instead of the fixed ×0.3 / ×10, which on the folded
                // phantom settled into two steps taken and one refused (coarse test 4).
                let predicted = self.predicted_decrease(&step, slope, shift);
                let gain = if at_rounding { 1.0 } else { (energy - e1) / predicted };
                energy = e1;
                shift = (shift * (1.0 - (2.0 * gain - 1.0).powi(3)).max(1.0 / 3.0)).max(self.shift_floor);
                raise = 2.0;
                rejected = if stagnates { rejected + 1 } else { 0 };
                self.stats.newton_iterations += 1;
                let [r1, scale1, _] = current;
                if stagnates && rejected > 3 && within_stall_band(r1, scale1, settings.newton_tol) {
                    self.stats.stalled_increments += 1;
                    return Ok(iteration + 1);
                }
                continue;
            }
            rejected += 1;
            // A refused trial near equilibrium that only moved closed slaves to other
            // patches may have crossed a kink of the lumen: the rest of this descent
            // keeps the patches (`ContactTerm::set_frozen`; decisions.md, "Frozen
            // contact patches"). Far from it, or where contacts opened or closed, the
            // step was a wild one and the descent must stay free to move the fold.
            if r <= FREEZE_RESIDUAL * scale {
                self.freeze_if_switched(&patches, settings.trace);
            }
            // At the rounding floor of the energy no step lowers it: accept a residual in
            // the stall band.
            if rejected > 1 && within_stall_band(r, scale, settings.newton_tol) {
                self.stats.stalled_increments += 1;
                self.assemble_from(state, &patches);
                return Ok(iteration);
            }
            shift *= raise;
            raise *= 2.0;
            if shift > MAX_SHIFT {
                if self.on_frozen_kink(r, scale) {
                    self.stats.kink_accepted += 1;
                    if settings.trace {
                        eprintln!("  accepted on a patch kink at |r|/scale {:.1e}", r / scale);
                    }
                    self.assemble_from(state, &patches);
                    return Ok(iteration);
                }
                return Err(IncrementError::NoConvergence);
            }
            // The state is re-assembled on its own contact patches: a slave keeps its last
            // closed patch near an edge (`STICKY_OVERSHOOT`), and the refused trial may
            // have moved it to the neighbour. Re-assembled on the trial's patches, the same
            // state had another energy and residual (the coarse phantom at E = 0.5712:
            // |r| 2.4e-4 came back as 1.3e-2; the 60k balloon-in-tube: energy jumps of
            // 9e-6 against steps gaining 1e-6, and the descent cycled). The energy is
            // still retaken from this assembly (it equals the one before the trial).
            current = self.assemble_from(state, &patches);
            energy = self.assembled.energy - p * self.assembled.volume;
        }
        Err(IncrementError::NoConvergence)
    }

    /// Whether a descent whose every trial is refused sits on a kink of the frozen patches
    /// near equilibrium: frozen, and |r| within `KINK_RESIDUAL` of the scale.
    fn on_frozen_kink(&self, r: f64, scale: f64) -> bool {
        let frozen = self.assembler.contact.as_ref().is_some_and(|c| c.is_frozen());
        frozen && r <= KINK_RESIDUAL * scale
    }

    /// Freeze (or release) the closed slaves' patches.
    pub(super) fn freeze_patches(&mut self, on: bool) {
        if let Some(c) = self.assembler.contact.as_mut() {
            c.set_frozen(on);
        }
    }

    /// Freeze the patches when the last assembly moved a closed slave off its patch in
    /// `patches` (the state's) and opened or closed none.
    fn freeze_if_switched(&mut self, patches: &Option<Vec<Option<usize>>>, trace: bool) {
        let (Some(p), Some(c)) = (patches, self.assembler.contact.as_mut()) else {
            return;
        };
        let Some(changed) = c.patch_switches_only(p) else {
            return;
        };
        if changed > 0 && !c.is_frozen() {
            c.set_frozen(true);
            if trace {
                eprintln!("  {changed} slaves changed patch in a refused trial: patches frozen");
            }
        }
    }

    /// The slaves' contacts of the last assembly when tracing (to compare a trial with).
    fn traced_contacts(&self, settings: &ImplicitSettings) -> Option<Vec<SlaveContact>> {
        settings
            .trace
            .then(|| self.assembler.contact.as_ref().map(|c| c.slave_contacts()))
            .flatten()
    }

    /// Trace of a trial that raised the energy: what its contacts changed against the
    /// state's, and where its residual is largest (node, balloon or wall).
    fn trace_trial(&self, before: Option<&[SlaveContact]>, pressure: f64, raised: bool) {
        let (Some(before), Some(c), true) = (before, self.assembler.contact.as_ref(), raised) else {
            return;
        };
        let r = self.negative_force_residual(pressure);
        let (i, value) = r.iter().enumerate().fold(
            (0, 0.0f64),
            |best, (i, v)| if v.abs() > best.1 { (i, v.abs()) } else { best },
        );
        let dof = self.model.dofs.equation.iter().position(|e| *e == Some(i)).unwrap_or(0);
        let node = dof / 3;
        let part = match &self.model.wall {
            Some(w) if node >= w.first_node => "wall",
            _ => "balloon",
        };
        eprintln!(
            "  trial: {}; largest residual {value:.3e} N at {part} node {node}",
            describe_contact_change(before, &c.slave_contacts())
        );
    }

    /// Decrease of Π − pV that the quadratic model predicts for the step δ = −(K̃ + σW)⁻¹ g:
    /// −(gᵀδ + ½ δᵀK̃δ) = ½ (−gᵀδ + σ δᵀWδ), with `slope` = gᵀδ.
    pub(super) fn predicted_decrease(&self, step: &[f64], slope: f64, shift: f64) -> f64 {
        let weighted: f64 = step.iter().zip(&self.shift_weights).map(|(d, w)| w * d * d).sum();
        0.5 * (-slope + shift * weighted)
    }

    /// Solve an increment, then update the contact multipliers and solve again until the
    /// largest penetration is below the tolerance (augmented Lagrangian).
    pub(super) fn solve_increment_with_contact(
        &mut self,
        state: &mut State,
        target: f64,
        increment: f64,
        settings: &ImplicitSettings,
    ) -> Result<usize, IncrementError> {
        // A multiplier update does not open a fold the bordered Newton failed on: once the
        // increment has gone by pressure, its re-solves do too (coarse test 3: the retried
        // bordered Newton failed again, after 15 iterations and 22 factorisations).
        let mut by_pressure = false;
        self.with_multiplier_updates(state, |newton, state| {
            newton.solve_increment_or_by_pressure(state, target, increment, settings, &mut by_pressure)
        })
    }

    /// Whether a failed bordered Newton hands its increment to the descent by pressure
    /// (with wall contact or the fold's stabiliser, where slack zones make its steps long).
    pub(super) fn falls_back_by_pressure(&self) -> bool {
        self.model.wall_contact.is_some() || self.model.stabiliser.is_some()
    }

    /// Run `solve`, then, with wall contact, update the multipliers λ̂ ← max(0, λ̂ − kg) and
    /// run it again until the largest penetration is below the tolerance (augmented
    /// Lagrangian) and the smoothed lumen's normals, retaken at the solution, have stopped
    /// moving (so that the result does not depend on where the increment started); the
    /// iterations of all solves.
    fn with_multiplier_updates(
        &mut self,
        state: &mut State,
        mut solve: impl FnMut(&mut Self, &mut State) -> Result<usize, IncrementError>,
    ) -> Result<usize, IncrementError> {
        let mut iterations = solve(self, state)?;
        let Some(c) = self.model.wall_contact.as_ref() else {
            return Ok(iterations);
        };
        for _ in 0..c.max_updates {
            let penetrated = self.contact_summary().unwrap_or_default().max_penetration_mm > c.penetration_tol;
            let x = self.model.positions(&state.u);
            let Some(term) = &mut self.assembler.contact else { break };
            let turned = term.refresh_normals(c, &x) > NORMAL_TOL;
            if !penetrated && !turned {
                break;
            }
            if penetrated {
                term.update_multipliers(c);
                self.stats.contact_updates += 1;
            }
            iterations += solve(self, state)?;
        }
        Ok(iterations)
    }

    /// The bordered Newton of `solve_increment`; where it fails (the long, nearly free
    /// steps of a folded balloon's slack zones), the same increment by pressure steps,
    /// and `by_pressure` set. Already set: by pressure at once.
    fn solve_increment_or_by_pressure(
        &mut self,
        state: &mut State,
        target: f64,
        increment: f64,
        settings: &ImplicitSettings,
        by_pressure: &mut bool,
    ) -> Result<usize, IncrementError> {
        if *by_pressure {
            return self.solve_increment_by_pressure(state, target, settings);
        }
        let saved = state.clone();
        match self.solve_increment(state, target, increment, settings) {
            Ok(iterations) => Ok(iterations),
            Err(e) if e != IncrementError::TimeLimit && self.falls_back_by_pressure() => {
                *state = saved;
                self.stats.pressure_driven_increments += 1;
                *by_pressure = true;
                self.solve_increment_by_pressure(state, target, settings)
            }
            Err(e) => Err(e),
        }
    }

    /// Volume control as an outer Newton on the pressure around a robust inner solve:
    /// x*(p) = argmin Π − pV (`descend_at_pressure`), and p ← p + f (V̄ − V)/(dV/dp) with
    /// dV/dp = ∇VᵀK̃⁻¹∇V from the factor at x*(p), which also gives the tangent predictor
    /// δx = f δp K̃⁻¹∇V. Valid on a rising pressure-volume curve (dV/dp > 0). The fraction
    /// f is a trust region on the predictor: a quarter after each descent that failed from
    /// it, twice the last accepted one at the next outer iteration, so a hard stretch is
    /// crossed in damped steps and full Newton steps come back after it.
    fn solve_increment_by_pressure(
        &mut self,
        state: &mut State,
        target: f64,
        settings: &ImplicitSettings,
    ) -> Result<usize, IncrementError> {
        let mut iterations = self.descend_at_pressure(state, settings, FULL_DESCENT * settings.max_newton)?;
        let mut trust = PredictorTrust::default();
        for _ in 0..DAMPED_OUTER * settings.max_newton {
            let volume = self.assembled.volume;
            let error = target - volume;
            if error.abs() <= settings.volume_tol * target.abs() {
                return Ok(iterations);
            }
            if trust.full_steps >= settings.max_newton {
                break;
            }
            let mut b = self.assembled.grad_volume.clone();
            self.solve_at_floor(&mut b)?;
            let dv_dp = dot(&self.assembled.grad_volume, &b);
            if dv_dp.is_nan() || dv_dp <= 0.0 {
                return Err(IncrementError::NoConvergence);
            }
            let dp = error / dv_dp;
            let base = state.clone();
            loop {
                *state = predicted(&base, dp, &b, trust.fraction);
                let retreat = trust.can_retreat();
                let far = if retreat { PREDICTOR_DESCENT } else { FULL_DESCENT };
                match self.descend_at_pressure(state, settings, far * settings.max_newton) {
                    Ok(n) => {
                        iterations += n + 1;
                        break;
                    }
                    Err(e) if retreat && e != IncrementError::TimeLimit => {
                        trust.retreat();
                        self.stats.predictor_retreats += 1;
                    }
                    Err(e) => {
                        *state = base;
                        return Err(e);
                    }
                }
            }
            trust.accept();
        }
        Err(IncrementError::NoConvergence)
    }

    /// rhs ← K̃⁻¹ rhs, K̃ the last assembly shifted by the smallest shift (from the floor,
    /// ×100) at which it is found positive definite.
    fn solve_at_floor(&mut self, rhs: &mut [f64]) -> Result<f64, IncrementError> {
        let mut shift = self.shift_floor;
        let original = rhs.to_vec();
        self.with_raised_shift(&mut shift, 100.0, None, |newton, shift| {
            rhs.copy_from_slice(&original);
            newton.factor(shift).and_then(|_| newton.solve_with_factor(rhs))
        })?;
        Ok(shift)
    }
}

/// The trust region on the tangent predictor across the pressure route's outer
/// iterations: the fraction f of the predictor the next descent starts from.
#[derive(Debug, Clone, PartialEq)]
struct PredictorTrust {
    fraction: f64,
    /// Outer iterations accepted from the whole predictor.
    full_steps: usize,
}

impl Default for PredictorTrust {
    fn default() -> Self {
        PredictorTrust {
            fraction: 1.0,
            full_steps: 0,
        }
    }
}

impl PredictorTrust {
    /// Whether a failed descent may still be retried from a smaller fraction.
    fn can_retreat(&self) -> bool {
        self.fraction > MIN_PREDICTOR_FRACTION
    }

    /// After a descent that failed from the current fraction: a quarter of it.
    fn retreat(&mut self) {
        self.fraction *= 0.25;
    }

    /// After a descent that converged: counted if whole, and the next outer iteration
    /// starts from twice the fraction (at most the whole predictor).
    fn accept(&mut self) {
        if self.fraction >= 1.0 {
            self.full_steps += 1;
        }
        self.fraction = (2.0 * self.fraction).min(1.0);
    }
}

/// The state at a fraction f of the tangent predictor from `base`: u + f δp b,
/// p + f δp, with b = K̃⁻¹∇V.
fn predicted(base: &State, dp: f64, b: &[f64], fraction: f64) -> State {
    State {
        u: base.u.iter().zip(b).map(|(u, d)| u + fraction * dp * d).collect(),
        pressure: base.pressure + fraction * dp,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Source: the trust region of `solve_increment_by_pressure`. Goal: failed descents
    /// shrink the fraction by quarters down to `MIN_PREDICTOR_FRACTION` (five retreats
    /// from the whole predictor: 4⁻⁵ ≈ 9.8e-4 < 1e-3 < 4⁻⁴), accepted ones double it back
    /// to 1 and only then count as whole steps, so `max_newton` counts Newton steps that
    /// were taken whole. Expected: exact powers of two and four (no rounding in ×0.25, ×2).
    #[test]
    fn the_predictor_fraction_retreats_by_quarters_and_doubles_back() {
        let mut trust = PredictorTrust::default();
        let mut retreats = 0;
        while trust.can_retreat() {
            trust.retreat();
            retreats += 1;
        }
        assert_eq!(retreats, 5);
        assert_eq!(trust.fraction, 0.25f64.powi(5));
        for doublings in 1..=10 {
            trust.accept();
            assert_eq!(trust.fraction, (2f64.powi(doublings) * 0.25f64.powi(5)).min(1.0));
            // The step that brought the fraction to 1 was itself damped.
            assert_eq!(trust.full_steps, 0);
        }
        trust.accept();
        assert_eq!((trust.fraction, trust.full_steps), (1.0, 1));
        trust.retreat();
        trust.accept();
        assert_eq!(
            (trust.fraction, trust.full_steps),
            (0.5, 1),
            "a damped step is not whole"
        );
    }
}
