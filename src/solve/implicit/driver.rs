//! The inflation driver: the stages of a solve, each a call into `Newton`.
//!
//! Cold (from the problem's start state):
//!   1. seat the start state at the seat pressure p_s: x₀ = argmin Π − p_s V; its volume
//!      V_first is reported as V0 (volumes are V0 + V − V_first);
//!   2. double the pressure while one doubling gains more than a volume increment (the
//!      unfolding of a folded balloon; a path, not curve points);
//!   3. volume control to V_first + kΔ, Δ = (V_end − V0)/n, k = 1…n, each increment from
//!      a secant predictor, halved when it fails.
//!
//! Warm (`solve_implicit_warm`, the trial solves of identification): stage 1 starts from
//! the warm curve's seated state, stage 2 is skipped, and each grid point k of stage 3
//! starts from the warm curve's state at its k instead of the secant predictor. The
//! quasi-static problem is frictionless, so a converged state depends on the path only
//! through which equilibrium it lands in; a warm start lands in the one next to the warm
//! curve's, which for nearby parameters is where the cold path goes too (measured in
//! `tests/warm_start.rs`). Where a warm point fails, the solve goes on cold from the last
//! converged state. A run resumed from its own saved states (`resume`) is the same warm
//! solve at the same parameters, its grid ending where the saved run stopped.

use super::{state_from_positions, ImplicitSettings, IncrementError, Newton, State};
use crate::model::Model;
use crate::observe::observe_point;
use crate::solve::{grid_index, Curve, CurvePoint, Failure, PathStep, SolveStats};
use crate::units::{ml_to_mm3, mm3_to_ml, mmhg_to_mpa};
use std::time::Instant;

/// Converged states of a curve of the same mesh at nearby parameters, by grid index.
#[derive(Debug, Clone)]
pub struct WarmStart {
    pub(super) seated: WarmPoint,
    /// The grid points k ≥ 1 (cut-back points and an off-grid last point are left out).
    pub(super) grid: Vec<WarmPoint>,
    /// The states of an earlier run of the same problem that stopped before its end
    /// (`WarmStart::resume`): the grid may end before the problem's last point.
    pub(super) partial: bool,
}

#[derive(Debug, Clone)]
pub(super) struct WarmPoint {
    pub(super) index: usize,
    pub(super) positions: Vec<[f64; 3]>,
    pub(super) pressure_mpa: f64,
    /// The multipliers λ̂ per slave to start from: a resumed run's own (`resume`), with
    /// which the state is an equilibrium again; for a curve at nearby parameters its
    /// contact forces max(0, λ̂ − kg), a guess close to the λ̂ that the new solve ends at.
    pub(super) multipliers: Option<Vec<f64>>,
}

/// The warm points among `points` (volume, point with index 0) that lie on the grid
/// `v0_ml + k·step_ml` with k ≥ 1, each with its k.
pub(super) fn grid_points(points: impl Iterator<Item = (f64, WarmPoint)>, v0_ml: f64, step_ml: f64) -> Vec<WarmPoint> {
    points
        .filter_map(|(volume, p)| grid_index(volume, v0_ml, step_ml).map(|index| WarmPoint { index, ..p }))
        .filter(|p| p.index >= 1)
        .collect()
}

impl WarmStart {
    /// From a converged `curve` whose volumes lie on the grid `v0_ml + k·step_ml`; None
    /// when it failed or holds no grid point beyond its first.
    pub fn from_curve(curve: &Curve, v0_ml: f64, step_ml: f64) -> Option<WarmStart> {
        if curve.failure.is_some() || curve.states.len() != curve.points.len() {
            return None;
        }
        let has_forces = curve.contact_forces.len() == curve.points.len();
        let at = |k: usize| WarmPoint {
            index: 0,
            positions: curve.states[k].clone(),
            pressure_mpa: mmhg_to_mpa(curve.points[k].pressure_mmhg),
            multipliers: has_forces.then(|| curve.contact_forces[k].clone()),
        };
        let grid = grid_points(
            (1..curve.points.len()).map(|k| (curve.points[k].volume_ml, at(k))),
            v0_ml,
            step_ml,
        );
        if grid.is_empty() {
            return None;
        }
        Some(WarmStart {
            seated: at(0),
            grid,
            partial: false,
        })
    }

    /// Whether the solver starts from these states for `model` on `increments` steps: not
    /// when the model sticks (the curve depends on the path, which a warm start would
    /// change), nor when they are of another mesh or grid. Callers that retry a failed
    /// warm solve cold ask this first, or the cold solve runs twice.
    pub fn usable_for(&self, model: &Model, increments: usize) -> bool {
        !model.sticks() && self.fits(model, increments)
    }

    /// Whether the states are of `model`'s mesh and their grid of `increments` steps (the
    /// grid index is what matches a warm state to a target volume). A resumed run's grid
    /// step was checked against the problem's when it was read; its saved points may end
    /// before the problem's end or lie beyond it (`warm_grid_points` stops at the end).
    fn fits(&self, model: &Model, increments: usize) -> bool {
        let nodes = model.start.len();
        self.seated.positions.len() == nodes
            && self.grid.iter().all(|p| p.positions.len() == nodes)
            && (self.partial || self.grid.last().map(|p| p.index) == Some(increments))
    }
}

/// Inflate `model` under volume control from its start state to `settings.v_end_ml`.
pub fn solve_implicit(model: &Model, settings: &ImplicitSettings, progress: &mut dyn FnMut(f64)) -> Curve {
    solve(model, settings, None, progress)
}

/// As `solve_implicit`, each stage started from `warm`'s states (a curve of the same mesh
/// at nearby parameters); the same curve at the grid points within the tolerances, in
/// fewer Newton iterations.
pub fn solve_implicit_warm(
    model: &Model,
    settings: &ImplicitSettings,
    warm: &WarmStart,
    progress: &mut dyn FnMut(f64),
) -> Curve {
    solve(model, settings, Some(warm), progress)
}

fn solve(model: &Model, settings: &ImplicitSettings, warm: Option<&WarmStart>, progress: &mut dyn FnMut(f64)) -> Curve {
    let start = Instant::now();
    let mut newton = Newton::with_solver(model, settings.regularisation, settings.ordering, settings.linear);
    newton.set_factor_reuse(settings.factor_reuse);
    if settings.max_wall_s > 0.0 {
        newton.set_deadline(start.checked_add(std::time::Duration::from_secs_f64(settings.max_wall_s)));
    }
    let warm = warm.filter(|w| w.usable_for(model, settings.increments));
    let mut state = state_from_positions(model, &model.start, 0.0);
    let mut v_first = model.v_start;
    if settings.seat_pressure_mmhg > 0.0 {
        let p_seat = mmhg_to_mpa(settings.seat_pressure_mmhg);
        // A time limit ends the run; a stall or a non-finite state from the warm start
        // is retried from the start state.
        let retry = |r: &Result<usize, IncrementError>| {
            matches!(r, Err(IncrementError::NoConvergence | IncrementError::NonFinite))
        };
        let mut seated = Err(IncrementError::NoConvergence);
        if let Some(w) = warm {
            let unseated = newton.contact_multipliers();
            state = warm_state(&mut newton, &w.seated, p_seat);
            seated = newton.solve_at_pressure(&mut state, settings);
            // The seated state sits in the fold's nearly flat valley; from another point
            // of it the descent can stall on a kink of the relaxed energy (measured: a
            // residual floor of 2e-7 relative, outside the stall band). Seat cold then.
            if retry(&seated) {
                newton.stats.warm_failures += 1;
                newton.set_contact_multipliers(unseated);
            }
        }
        if retry(&seated) {
            state = state_from_positions(model, &model.start, p_seat);
            seated = newton.solve_at_pressure(&mut state, settings);
        }
        if let Err(error) = seated {
            return seating_failed(newton, start, error, settings);
        }
        newton.anchor_sticking(&state);
        v_first = newton.assembled.volume;
    }
    let seated_step = (settings.seat_pressure_mmhg > 0.0)
        .then(|| path_step(&newton, &state, Some(0), false))
        .flatten();
    let delivered_end = ml_to_mm3(settings.v_end_ml - model.v0_ml);
    let mut driver = Driver {
        settings,
        start,
        curve: Curve {
            points: Vec::new(),
            states: Vec::new(),
            failure: None,
            stats: SolveStats::default(),
            contact_forces: newton.contact_forces().into_iter().collect(),
            contact_multipliers: newton.contact_multipliers().into_iter().collect(),
            sticking_path: seated_step.into_iter().collect(),
        },
        v_first,
        // The curve's first point carries the recorded V0: volumes are V0 + (V − V_first).
        offset_ml: mm3_to_ml(v_first - model.v_start),
        full_step: delivered_end / settings.increments as f64,
        delivered_end,
        newton,
    };
    let (p0, x0) = driver.point(&state, 0);
    driver.curve.points.push(p0);
    driver.curve.states.push(x0);
    let mut from = Resume::default();
    if let Some(w) = warm {
        match driver.warm_grid_points(&mut state, w, progress) {
            Some(resume) => from = resume,
            None => return driver.finish(),
        }
    }
    if from.at_start() && settings.seat_pressure_mmhg > 0.0 {
        from.delivered = driver.unfold_by_pressure(&mut state);
    }
    driver.volume_control(&mut state, from, progress);
    driver.finish()
}

/// Where volume control takes over: the volume delivered so far (mm³) and the state and
/// step before the last increment (the secant predictor's).
#[derive(Default)]
struct Resume {
    delivered: f64,
    previous: Option<(State, f64)>,
}

impl Resume {
    /// No volume-controlled point yet: no warm one was taken, so the fold still has to
    /// be unfolded.
    fn at_start(&self) -> bool {
        self.previous.is_none()
    }
}

/// The state of a warm point at `pressure_mpa`, with its multipliers set and the contact
/// term's lumen normals and proximity candidates retaken there: they were taken at
/// another state (for the seated point, the start's, where the fold lies elsewhere;
/// resumed on the 60k balloon-in-tube without them: |r| 5.2e-3 N against a scale of
/// 1.7e-2 at the saved equilibrium, 20 + 23 + 6 trials to re-seat).
fn warm_state(newton: &mut Newton, point: &WarmPoint, pressure_mpa: f64) -> State {
    let state = state_from_positions(newton.model, &point.positions, pressure_mpa);
    set_multipliers(newton, point);
    newton.refresh_contact_pattern(&state);
    state
}

fn set_multipliers(newton: &mut Newton, point: &WarmPoint) {
    let expected = newton.assembler.contact.as_ref().map(|c| c.multipliers.len());
    if point.multipliers.as_ref().map(|f| f.len()) == expected {
        newton.set_contact_multipliers(point.multipliers.clone());
    }
}

fn seating_failed(mut newton: Newton, start: Instant, error: IncrementError, settings: &ImplicitSettings) -> Curve {
    let model = newton.model;
    let unseated = state_from_positions(model, &model.start, 0.0);
    let x0 = model.positions(&unseated.u);
    let p0 = observe_point(model, &x0, 0.0, 0);
    newton.stats.wall_s = start.elapsed().as_secs_f64();
    let failure = match error {
        IncrementError::TimeLimit => Failure::TimeLimit {
            volume_ml: model.v0_ml,
            wall_s: newton.stats.wall_s,
        },
        _ => Failure::SeatingFailed {
            pressure_mmhg: settings.seat_pressure_mmhg,
        },
    };
    Curve {
        points: vec![CurvePoint {
            contact: newton.contact_summary().unwrap_or_default(),
            ..p0
        }],
        states: vec![x0],
        failure: Some(failure),
        stats: newton.stats,
        contact_forces: Vec::new(),
        contact_multipliers: Vec::new(),
        sticking_path: Vec::new(),
    }
}

/// The state that `newton` has just anchored its sticking springs at (None without
/// sticking).
fn path_step(newton: &Newton, state: &State, point: Option<usize>, volume_controlled: bool) -> Option<PathStep> {
    let model = newton.model;
    if !model.sticks() {
        return None;
    }
    Some(PathStep {
        point,
        volume_controlled,
        positions: model.positions(&state.u),
        pressure_mpa: state.pressure,
        forces: newton.contact_forces().unwrap_or_default(),
        springs: newton.sticking_springs().to_vec(),
    })
}

/// Volume from `delivered` to the next multiple of `full_step` more than a thousandth of
/// a step ahead (mm³).
fn distance_to_grid(delivered: f64, full_step: f64) -> f64 {
    let k = (delivered / full_step + 1e-3).floor() + 1.0;
    k * full_step - delivered
}

struct Driver<'m, 's> {
    newton: Newton<'m>,
    settings: &'s ImplicitSettings,
    start: Instant,
    curve: Curve,
    /// Volume of the first (seated) state, mm³: delivered volumes count from it.
    v_first: f64,
    offset_ml: f64,
    /// Δ and the volume to deliver in all, mm³.
    full_step: f64,
    delivered_end: f64,
}

impl Driver<'_, '_> {
    /// Observed point at `state` (volume reported as V0 plus the delivered volume), with
    /// the contact totals of the solver's last assembly.
    fn point(&self, state: &State, iterations: usize) -> (CurvePoint, Vec<[f64; 3]>) {
        let model = self.newton.model;
        let x = model.positions(&state.u);
        let mut p = observe_point(model, &x, state.pressure, iterations);
        p.volume_ml -= self.offset_ml;
        p.contact = self.newton.contact_summary().unwrap_or_default();
        (p, x)
    }

    /// Add the converged `state` as a curve point; true when it ends the run (p_stop).
    fn record(&mut self, state: &State, iterations: usize, delivered: f64, progress: &mut dyn FnMut(f64)) -> bool {
        self.newton.stats.increments += 1;
        let (p, x) = self.point(state, iterations);
        let reached = self.settings.p_stop_mmhg > 0.0 && p.pressure_mmhg >= self.settings.p_stop_mmhg;
        if self.settings.trace {
            eprintln!(
                "point {}: {:.4} ml at {:.4} mmHg, {iterations} Newton iterations, {:.1} s",
                self.curve.points.len(),
                p.volume_ml,
                p.pressure_mmhg,
                self.start.elapsed().as_secs_f64()
            );
        }
        self.curve.points.push(p);
        self.curve.states.push(x);
        self.curve.contact_forces.extend(self.newton.contact_forces());
        self.curve.contact_multipliers.extend(self.newton.contact_multipliers());
        progress(delivered / self.delivered_end);
        reached
    }

    fn time_limit(&mut self) {
        let volume_ml = self
            .curve
            .points
            .last()
            .map_or(self.newton.model.v0_ml, |p| p.volume_ml);
        let wall_s = self.start.elapsed().as_secs_f64();
        self.curve.failure = Some(Failure::TimeLimit { volume_ml, wall_s });
    }

    fn finish(mut self) -> Curve {
        self.newton.stats.wall_s = self.start.elapsed().as_secs_f64();
        self.curve.stats = self.newton.stats;
        self.curve
    }

    /// Stage 3 from `warm`'s grid states. None when the run has ended (p_stop or time
    /// limit); else where cold volume control takes over (at a failed warm point, or
    /// past the warm curve's last).
    fn warm_grid_points(
        &mut self,
        state: &mut State,
        warm: &WarmStart,
        progress: &mut dyn FnMut(f64),
    ) -> Option<Resume> {
        let mut resume = Resume::default();
        for point in &warm.grid {
            let target = point.index as f64 * self.full_step;
            if target > self.delivered_end * (1.0 + 1e-12) {
                break;
            }
            if target <= resume.delivered + 1e-3 * self.full_step {
                continue;
            }
            let saved = (state.clone(), self.newton.contact_multipliers());
            *state = warm_state(&mut self.newton, point, point.pressure_mpa);
            // The wall's relaxed modes were last updated at another state.
            self.newton.modes_stale = true;
            let to = self.v_first + target;
            match self
                .newton
                .solve_increment_with_contact(state, to, self.full_step, self.settings)
            {
                Ok(iterations) => {
                    resume.previous = Some((saved.0, target - resume.delivered));
                    resume.delivered = target;
                    if self.record(state, iterations, target, progress) {
                        return None;
                    }
                }
                Err(IncrementError::TimeLimit) => {
                    self.time_limit();
                    return None;
                }
                Err(_) => {
                    *state = saved.0;
                    self.newton.set_contact_multipliers(saved.1);
                    self.newton.modes_stale = true;
                    self.newton.stats.warm_failures += 1;
                    return Some(resume);
                }
            }
        }
        Some(resume)
    }

    /// After seating, the unfolding of a folded balloon gains volume at almost no
    /// pressure, where volume control has no stiffness to work with: double the pressure
    /// (pressure control, energy descent) while one doubling gains more than a volume
    /// increment. Returns the volume delivered so far (mm³); stops early, leaving the
    /// rest to volume control, when a doubling would pass the end volume or fails. The
    /// states are a path, not curve points: whether a doubling succeeds, and where in the
    /// unfolding's nearly flat energy valley it stops, changes with the parameters by
    /// steps, and a curve whose point set changed with them would make the fit's
    /// objective jump (notes/decisions.md, "Volume grid after the unfolding").
    fn unfold_by_pressure(&mut self, state: &mut State) -> f64 {
        let newton = &mut self.newton;
        let mut delivered = 0.0;
        loop {
            let saved = (state.clone(), newton.contact_multipliers());
            newton.refresh_contact_pattern(state);
            state.pressure *= 2.0;
            if newton.solve_at_pressure(state, self.settings).is_err() {
                *state = saved.0;
                newton.set_contact_multipliers(saved.1);
                return delivered;
            }
            let gained = newton.assembled.volume - self.v_first - delivered;
            if delivered + gained > self.delivered_end {
                *state = saved.0;
                newton.set_contact_multipliers(saved.1);
                return delivered;
            }
            delivered += gained;
            newton.anchor_sticking(state);
            self.curve.sticking_path.extend(path_step(newton, state, None, false));
            newton.stats.increments += 1;
            newton.stats.pressure_driven_increments += 1;
            if gained < self.full_step {
                return delivered;
            }
        }
    }

    /// Stage 3: volume-controlled increments from `from` to the end volume, halved when
    /// they fail, grown back by half when one converges in few iterations.
    fn volume_control(&mut self, state: &mut State, from: Resume, progress: &mut dyn FnMut(f64)) {
        let Resume {
            mut delivered,
            mut previous,
        } = from;
        let (full_step, delivered_end) = (self.full_step, self.delivered_end);
        let mut step = full_step;
        let mut cutbacks = 0;
        while delivered < delivered_end * (1.0 - 1e-12) {
            if self.settings.max_wall_s > 0.0 && self.start.elapsed().as_secs_f64() > self.settings.max_wall_s {
                self.time_limit();
                return;
            }
            // Volume-controlled points fall on the grid V0 + kΔ whatever came before them
            // (the pressure-driven unfolding, cut-backs), so that curves at nearby
            // parameters are sampled at the same volumes: the unfolding's end volume is
            // not a smooth function of the parameters (its states sit in a nearly flat
            // valley of the energy). A remainder far below the increment would be a step
            // at the rounding floor of V.
            let to_grid = distance_to_grid(delivered, full_step).min(delivered_end - delivered);
            let this_step = if to_grid - step < 1e-3 * full_step {
                to_grid
            } else {
                step
            };
            let saved = state.clone();
            let saved_multipliers = self.newton.contact_multipliers();
            self.newton.refresh_contact_pattern(state);
            if let Some((prev, prev_step)) = &previous {
                let ratio = this_step / prev_step;
                state
                    .u
                    .iter_mut()
                    .zip(&prev.u)
                    .for_each(|(u, p)| *u += ratio * (*u - p));
                state.pressure += ratio * (state.pressure - prev.pressure);
            }
            let target = self.v_first + delivered + this_step;
            match self
                .newton
                .solve_increment_with_contact(state, target, this_step, self.settings)
            {
                Ok(iterations) => {
                    delivered += this_step;
                    previous = Some((saved, this_step));
                    self.newton.anchor_sticking(state);
                    let point = Some(self.curve.points.len());
                    self.curve
                        .sticking_path
                        .extend(path_step(&self.newton, state, point, true));
                    if self.record(state, iterations, delivered, progress) {
                        return;
                    }
                    cutbacks = 0;
                    if iterations <= 6 {
                        step = (step * 1.5).min(full_step);
                    }
                }
                Err(IncrementError::TimeLimit) => {
                    self.time_limit();
                    return;
                }
                Err(error) => {
                    *state = saved;
                    self.newton.set_contact_multipliers(saved_multipliers);
                    cutbacks += 1;
                    self.newton.stats.cutbacks += 1;
                    step *= 0.5;
                    if cutbacks > self.settings.max_cutbacks {
                        let volume_ml = self.newton.model.v0_ml + mm3_to_ml(delivered + this_step);
                        self.curve.failure = Some(match error {
                            IncrementError::NonFinite => Failure::NonFinite { volume_ml },
                            // Returned by the arm above; kept so that the match is total.
                            IncrementError::TimeLimit => Failure::TimeLimit {
                                volume_ml,
                                wall_s: self.start.elapsed().as_secs_f64(),
                            },
                            IncrementError::NoConvergence => Failure::IncrementTooSmall {
                                volume_ml,
                                increment_ml: mm3_to_ml(this_step),
                                cutbacks: cutbacks - 1,
                            },
                        });
                        return;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::distance_to_grid;

    #[test]
    fn volume_steps_head_for_the_next_grid_point() {
        let step = 2.5;
        // On the grid, or rounded just below or above it: a whole step to the next.
        for (d, next) in [(0.0, 2.5), (5.0, 7.5), (5.0 - 1e-12, 7.5), (5.0 + 1e-12, 7.5)] {
            assert!((distance_to_grid(d, step) - (next - d)).abs() < 1e-9, "{d}");
        }
        // Off the grid (after a pressure-driven unfolding or a cut-back): to the next point.
        assert!((distance_to_grid(0.8, step) - 1.7).abs() < 1e-12);
        assert!((distance_to_grid(6.0, step) - 1.5).abs() < 1e-12);
        // Within a thousandth of a step below a grid point: that point counts as reached.
        assert!((distance_to_grid(7.5 - 1e-3, step) - (10.0 - 7.5 + 1e-3)).abs() < 1e-12);
    }
}
