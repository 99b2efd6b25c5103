//! The study's grid search, the baseline the gradient fit is measured against, on one
//! parameter or several (V0 beside E, say).
//!
//! From θ0, with a step Δ_j per parameter: evaluate the 2k neighbours θ ± Δ_j e_j of the
//! centre, move to the best of them when it beats the centre, and halve every Δ_j still
//! above its precision when none does; stop at a level where every Δ_j is at or below its
//! precision and no neighbour is better. With one parameter this is the study's E0 ± 0.20,
//! then ± 0.10 MPa … search. Objective: Err_p·Err_d (Err_p alone without diameters), the
//! study's. Every θ is solved once: a move makes the old centre a neighbour again, and a
//! search by hand would not rerun a simulation it already has. The interval is the
//! Gauss–Newton one at the grid's optimum (one more solve, with sensitivities, not counted:
//! it only adds the Jacobian).

use super::identify::{
    finish, to_phi, Evaluation, Evaluator, Identification, IdentifyError, IdentifyOptions, LoopEnd, Optimum, V0_PATH,
};
use super::recording::Recording;
use crate::problem::Problem;
use std::time::Instant;

/// V0's first step when none is given (ml): ±2 ml reaches the 6 ml by which the study's
/// two views disagree in three moves.
pub const V0_FIRST_STEP_ML: f64 = 2.0;
/// V0's precision when none is given (ml): a twentieth of its first step, as start/60
/// against start/3 for a log-parameter, so both reach their last level after the same
/// five halvings.
pub const V0_PRECISION_ML: f64 = 0.1;

/// The default first step and precision of each path: start/3 and start/60, or the V0
/// constants above.
pub fn default_grid_steps(paths: &[String], start: &[f64]) -> (Vec<f64>, Vec<f64>) {
    paths
        .iter()
        .zip(start)
        .map(|(p, s)| {
            if p == V0_PATH {
                (V0_FIRST_STEP_ML, V0_PRECISION_ML)
            } else {
                (s.abs() / 3.0, s.abs() / 60.0)
            }
        })
        .unzip()
}

/// Relative slack in "a step at or below its precision" (halving is exact in binary, but
/// a precision typed as 0.00625 need not be).
const AT_PRECISION: f64 = 1e-9;

/// The grid search on `paths` from `start`, first steps `first_steps`, stopping at the
/// precisions `precisions` (one of each per path, in the parameters' units).
pub fn identify_grid_search(
    problem: &Problem,
    recording: &Recording,
    paths: &[String],
    start: &[f64],
    first_steps: &[f64],
    precisions: &[f64],
    options: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    let clock = Instant::now();
    check_grid(paths, start, first_steps, precisions)?;
    recording.check_sections(problem.observation.extra_sections_mm.len())?;
    let mut evaluator = Evaluator::new(problem, recording, paths.to_vec(), options.noise);
    evaluator.stage = "grid";
    let mut solved: Vec<(Vec<f64>, f64)> = Vec::new();
    let objective_at = |theta: &[f64]| -> Result<f64, IdentifyError> {
        if let Some((_, value)) = solved.iter().find(|(t, _)| same_point(t, theta)) {
            return Ok(*value);
        }
        let value = grid_objective(&evaluator.evaluate(theta, false)?);
        solved.push((theta.to_vec(), value));
        Ok(value)
    };
    let (centre, iterations) = search(paths, start, first_steps, precisions, objective_at)?;
    // The optimum was solved by the search; solving it again for its sensitivities (one
    // solve, or two when the warm one is retried cold) is not a search solve.
    let searched = evaluator.forward_solves;
    let best = evaluator.evaluate(&centre, true)?;
    evaluator.forward_solves = searched;
    let phi = to_phi(paths, &best.theta)?;
    let opt = Optimum::new(paths, best, phi);
    let end = LoopEnd {
        iterations,
        stopped: None,
    };
    finish(&mut evaluator, start, opt, end, clock, "grid", options)
}

/// The search itself on `objective`: the best point found and the levels it took. A
/// neighbour where the forward solve fails (a soft wall that cannot be seated, say)
/// counts as no better than the centre, as a search by hand would skip a simulation that
/// did not run; its failure stays in the evaluation history. The start must solve.
fn search(
    paths: &[String],
    start: &[f64],
    first_steps: &[f64],
    precisions: &[f64],
    mut objective: impl FnMut(&[f64]) -> Result<f64, IdentifyError>,
) -> Result<(Vec<f64>, usize), IdentifyError> {
    let mut centre = (start.to_vec(), objective(start)?);
    let mut steps = first_steps.to_vec();
    let at_precision = |step: f64, precision: f64| step <= precision * (1.0 + AT_PRECISION);
    let mut failed: Vec<Vec<f64>> = Vec::new();
    let mut iterations = 0;
    loop {
        iterations += 1;
        let level_centre = centre.0.clone();
        let mut moved = false;
        for neighbour in neighbours(paths, &level_centre, &steps) {
            if failed.iter().any(|f| same_point(f, &neighbour)) {
                continue;
            }
            let value = match objective(&neighbour) {
                Ok(value) => value,
                Err(IdentifyError::Forward { .. }) => {
                    failed.push(neighbour);
                    continue;
                }
                Err(e) => return Err(e),
            };
            if value < centre.1 {
                centre = (neighbour, value);
                moved = true;
            }
        }
        if moved {
            continue;
        }
        if steps.iter().zip(precisions).all(|(&s, &p)| at_precision(s, p)) {
            return Ok((centre.0, iterations));
        }
        for (s, &p) in steps.iter_mut().zip(precisions) {
            if !at_precision(*s, p) {
                *s *= 0.5;
            }
        }
    }
}

/// The study's objective, Err_p·Err_d (mmHg·mm), or Err_p without diameters.
fn grid_objective(e: &Evaluation) -> f64 {
    let c = &e.comparison;
    if c.err_d_mm.is_finite() {
        c.err_p_mmhg * c.err_d_mm
    } else {
        c.err_p_mmhg
    }
}

/// θ ± Δ_j e_j in the order −, + for each parameter; a log-scale parameter's neighbour at
/// or below zero is left out (V0 may go anywhere).
fn neighbours(paths: &[String], centre: &[f64], steps: &[f64]) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(2 * paths.len());
    for (j, path) in paths.iter().enumerate() {
        for sign in [-1.0, 1.0] {
            let mut theta = centre.to_vec();
            theta[j] += sign * steps[j];
            if theta[j] > 0.0 || path == V0_PATH {
                out.push(theta);
            }
        }
    }
    out
}

fn same_point(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9 * y.abs().max(1e-12))
}

fn check_grid(paths: &[String], start: &[f64], steps: &[f64], precisions: &[f64]) -> Result<(), IdentifyError> {
    if paths.is_empty() {
        return Err(IdentifyError::NoParameters);
    }
    if start.len() != paths.len() {
        return Err(IdentifyError::StartCount(paths.len(), start.len()));
    }
    if steps.len() != paths.len() || precisions.len() != paths.len() {
        return Err(IdentifyError::GridStepCount {
            paths: paths.len(),
            steps: steps.len(),
            precisions: precisions.len(),
        });
    }
    to_phi(paths, start)?;
    let positive = |v: f64| v.is_finite() && v > 0.0;
    for ((path, &first_step), &precision) in paths.iter().zip(steps).zip(precisions) {
        if !(positive(first_step) && positive(precision)) {
            return Err(IdentifyError::GridSteps {
                path: path.clone(),
                first_step,
                precision,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failure(theta: f64) -> IdentifyError {
        IdentifyError::Forward {
            params: format!("[{theta}]"),
            reason: "the folded balloon could not be seated at 1 mmHg".into(),
        }
    }

    /// A quadratic objective with its minimum at 0.55 and no solve below 0.3 (the soft
    /// wall that cannot be seated): the search from 0.43 with ± 0.2 steps skips 0.23,
    /// moves up and halves down to 0.01, ending on the grid point nearest 0.55.
    #[test]
    fn a_neighbour_that_does_not_solve_is_skipped_and_the_search_goes_on() {
        let paths = vec!["site.wall.E".to_string()];
        let mut calls: Vec<f64> = Vec::new();
        let objective = |theta: &[f64]| {
            calls.push(theta[0]);
            if theta[0] < 0.3 {
                Err(failure(theta[0]))
            } else {
                Ok((theta[0] - 0.55).powi(2))
            }
        };
        let (best, _) = search(&paths, &[0.43], &[0.2], &[0.01], objective).unwrap();
        // Grid points reachable from 0.43 at the last step 0.00625: 0.43 + k 0.00625.
        assert!((best[0] - 0.54875).abs() < 1e-9, "{best:?}");
        let failed_calls = calls.iter().filter(|&&t| t < 0.3).count();
        assert_eq!(failed_calls, 1, "the failed point is tried once: {calls:?}");
    }

    #[test]
    fn a_start_that_does_not_solve_is_an_error() {
        let paths = vec!["site.wall.E".to_string()];
        let err = search(&paths, &[0.2], &[0.1], &[0.01], |t: &[f64]| Err(failure(t[0]))).unwrap_err();
        assert!(err.to_string().contains("seated"), "{err}");
    }
}
