//! Identification of parameters (by path) from a recording: Gauss–Newton with a
//! Levenberg–Marquardt trust region on log-parameters, intervals from the Gauss–Newton
//! Hessian, correlations and identifiability warnings; and the study's grid search as the
//! baseline.
//!
//! Parameters φ_j = ln θ_j (θ > 0), except `inflation.v0_ml` (additive, φ = V0). With
//! weighted residuals r(φ) and Jacobian J (exact sensitivities, `sensitivity`), each
//! iteration solves (JᵀJ + μ diag(JᵀJ)) δ = −Jᵀr, accepts δ when ½|r|² decreases (μ /= 3)
//! and otherwise raises μ ×10 — one forward solve per trial. It stops when the predicted
//! decrease is below 1e-6 of the cost or the step is below 1e-6 in φ.
//! Covariance: C = s² (JᵀJ)⁻¹ with s² = |r|²/(n − k) (the residual scale; with the
//! noise levels right s² ≈ 1). 95 % interval: φ ± 1.96 √C_jj, mapped back through exp.
//! argmin 0.11's trust-region solver never reports convergence (its `terminate` is
//! always "not terminated"), so every extra iteration would cost a forward solve; the
//! loop is therefore written out here (notes/decisions.md).

use super::compare::{compare, Comparison, ModelCurve, Noise};
use super::recording::Recording;
use super::sensitivity::{curve_sensitivities, SensitivityError};
use crate::model::Model;
use crate::problem::{Problem, ProblemError};
use crate::solve::{solve_implicit, ImplicitSettings};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::time::Instant;

const V0_PATH: &str = "inflation.v0_ml";

#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
    #[error("building the model: {0}")]
    Model(String),
    #[error("forward solve failed at {params}: {reason}")]
    Forward { params: String, reason: String },
    #[error("parameter `{path}` must be positive to be fitted on a log scale (value {value})")]
    NotPositive { path: String, value: f64 },
    #[error("no recorded sample lies within the simulated volume range")]
    NoOverlap,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParam {
    pub path: String,
    pub value: f64,
    pub lower95: f64,
    pub upper95: f64,
    pub start: f64,
}

/// A point of the fitted curve with its 95 % band.
#[allow(non_snake_case)] // field names are the JSON contract (units in their case)
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandPoint {
    pub volume_ml: f64,
    pub pressure_mmHg: f64,
    pub pressure_lower95: f64,
    pub pressure_upper95: f64,
    pub diameter_mm: f64,
    pub diameter_lower95: f64,
    pub diameter_upper95: f64,
}

/// The result of an identification (`identify.json`).
#[allow(non_snake_case)] // field names are the JSON contract (units in their case)
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    pub method: String,
    pub parameters: Vec<FittedParam>,
    pub err_p_mmHg: f64,
    pub err_d_mm: f64,
    pub objective: f64,
    pub forward_solves: usize,
    pub iterations: usize,
    pub wall_s: f64,
    pub noise_pressure_mmHg: f64,
    pub noise_diameter_mm: f64,
    pub correlations: Vec<Vec<f64>>,
    pub warnings: Vec<String>,
    pub curve: Vec<BandPoint>,
}

/// Evaluates the model at parameter values (one forward solve + sensitivities each).
pub struct Evaluator<'a> {
    problem: &'a Problem,
    recording: &'a Recording,
    paths: Vec<String>,
    noise: Noise,
    pub forward_solves: usize,
}

/// The model's curve and its comparison with the recording at some θ.
pub struct Evaluation {
    pub theta: Vec<f64>,
    pub model_curve: ModelCurve,
    pub comparison: Comparison,
}

impl<'a> Evaluator<'a> {
    pub fn new(
        problem: &'a Problem,
        recording: &'a Recording,
        paths: Vec<String>,
        noise: Option<Noise>,
    ) -> Evaluator<'a> {
        let noise = noise.unwrap_or_else(|| Noise::estimate(recording));
        Evaluator {
            problem,
            recording,
            paths,
            noise,
            forward_solves: 0,
        }
    }

    pub fn noise(&self) -> Noise {
        self.noise
    }

    /// The problem at θ, solved to the last recorded volume.
    pub fn problem_at(&self, theta: &[f64]) -> Result<Problem, ProblemError> {
        let v_last = self.recording.samples.last().map_or(0.0, |s| s.volume_ml);
        let mut sets: Vec<String> = self
            .paths
            .iter()
            .zip(theta)
            .map(|(p, v)| format!("{p}={v:e}"))
            .collect();
        sets.push(format!("inflation.v_end_ml={v_last:e}"));
        self.problem.with_overrides(&sets, "problem")
    }

    /// Forward solve, sensitivities and comparison at θ.
    pub fn evaluate(&mut self, theta: &[f64], with_sensitivities: bool) -> Result<Evaluation, IdentifyError> {
        let problem = self.problem_at(theta)?;
        let model = Model::from_problem(&problem).map_err(|e| IdentifyError::Model(e.to_string()))?;
        self.forward_solves += 1;
        let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&problem), &mut |_| {});
        if let Some(f) = &curve.failure {
            return Err(IdentifyError::Forward {
                params: format!("{:?}", theta),
                reason: f.to_string(),
            });
        }
        let paths: &[String] = if with_sensitivities { &self.paths } else { &[] };
        let sens = curve_sensitivities(&problem, &model, &curve, paths)?;
        let model_curve = ModelCurve::new(&curve, &sens);
        let comparison = compare(&model_curve, self.recording, self.noise);
        if comparison.residuals.is_empty() {
            return Err(IdentifyError::NoOverlap);
        }
        Ok(Evaluation {
            theta: theta.to_vec(),
            model_curve,
            comparison,
        })
    }
}

fn to_phi(paths: &[String], theta: &[f64]) -> Result<Vec<f64>, IdentifyError> {
    paths
        .iter()
        .zip(theta)
        .map(|(p, &v)| {
            if p == V0_PATH {
                Ok(v)
            } else if v > 0.0 {
                Ok(v.ln())
            } else {
                Err(IdentifyError::NotPositive {
                    path: p.clone(),
                    value: v,
                })
            }
        })
        .collect()
}

fn to_theta(paths: &[String], phi: &[f64]) -> Vec<f64> {
    paths
        .iter()
        .zip(phi)
        .map(|(p, &f)| if p == V0_PATH { f } else { f.exp() })
        .collect()
}

/// Jacobian with respect to φ (dθ/dφ = θ on the log scale).
fn jacobian_phi(paths: &[String], eval: &Evaluation) -> DMatrix<f64> {
    let c = &eval.comparison;
    DMatrix::from_fn(c.residuals.len(), paths.len(), |i, j| {
        let scale = if paths[j] == V0_PATH { 1.0 } else { eval.theta[j] };
        c.jacobian[i][j] * scale
    })
}

fn cost(eval: &Evaluation) -> f64 {
    0.5 * eval.comparison.residuals.iter().map(|r| r * r).sum::<f64>()
}

/// Gauss–Newton/Levenberg–Marquardt fit of `paths` from `start`.
pub fn identify_gradient(
    problem: &Problem,
    recording: &Recording,
    paths: &[String],
    start: &[f64],
    noise: Option<Noise>,
) -> Result<Identification, IdentifyError> {
    let clock = Instant::now();
    let mut evaluator = Evaluator::new(problem, recording, paths.to_vec(), noise);
    let mut phi = to_phi(paths, start)?;
    let mut best = evaluator.evaluate(start, true)?;
    let mut mu = 1e-3;
    let mut iterations = 0;
    for _ in 0..25 {
        iterations += 1;
        let j = jacobian_phi(paths, &best);
        let r = DVector::from_vec(best.comparison.residuals.clone());
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let f0 = cost(&best);
        let mut accepted = false;
        while mu < 1e8 {
            let damped = &jtj + DMatrix::from_diagonal(&jtj.diagonal().map(|d| mu * d.max(1e-12)));
            let Some(step) = damped.cholesky().map(|c| c.solve(&(-&g))) else {
                mu *= 10.0;
                continue;
            };
            let predicted = -(g.dot(&step) + 0.5 * (&jtj * &step).dot(&step));
            let trial_phi: Vec<f64> = phi.iter().zip(step.iter()).map(|(p, s)| p + s).collect();
            let small = step.amax() < 1e-6 || predicted < 1e-6 * f0.max(1e-300);
            match evaluator.evaluate(&to_theta(paths, &trial_phi), true) {
                Ok(trial) if cost(&trial) < f0 => {
                    phi = trial_phi;
                    best = trial;
                    mu = (mu / 3.0).max(1e-9);
                    accepted = true;
                    if small {
                        return finish(&mut evaluator, paths, start, best, iterations, clock, "gradient");
                    }
                    break;
                }
                _ if small => return finish(&mut evaluator, paths, start, best, iterations, clock, "gradient"),
                _ => mu *= 10.0,
            }
        }
        if !accepted {
            break;
        }
    }
    finish(&mut evaluator, paths, start, best, iterations, clock, "gradient")
}

/// The study's search: from θ0, evaluate θ ± Δ, move to the best, halve Δ, until Δ is
/// below `precision` (relative to θ0); objective Err_p·Err_d (Err_p alone without diameters).
pub fn identify_grid(
    problem: &Problem,
    recording: &Recording,
    path: &str,
    start: f64,
    first_step: f64,
    precision: f64,
    noise: Option<Noise>,
) -> Result<Identification, IdentifyError> {
    let clock = Instant::now();
    let paths = vec![path.to_string()];
    let mut evaluator = Evaluator::new(problem, recording, paths.clone(), noise);
    let objective = |e: &Evaluation| {
        let c = &e.comparison;
        if c.err_d_mm.is_finite() {
            c.err_p_mmhg * c.err_d_mm
        } else {
            c.err_p_mmhg
        }
    };
    let mut centre = evaluator.evaluate(&[start], false)?;
    let mut step = first_step;
    let mut iterations = 0;
    while step >= precision * 0.999 {
        iterations += 1;
        let mut moved = false;
        for candidate in [centre.theta[0] - step, centre.theta[0] + step] {
            if candidate <= 0.0 && path != V0_PATH {
                continue;
            }
            let e = evaluator.evaluate(&[candidate], false)?;
            if objective(&e) < objective(&centre) {
                centre = e;
                moved = true;
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    let best = evaluator.evaluate(&centre.theta, true)?;
    evaluator.forward_solves -= 1; // the re-evaluation only adds the Jacobian for the interval
    finish(&mut evaluator, &paths, &[start], best, iterations, clock, "grid")
}

fn finish(
    evaluator: &mut Evaluator,
    paths: &[String],
    start: &[f64],
    best: Evaluation,
    iterations: usize,
    clock: Instant,
    method: &str,
) -> Result<Identification, IdentifyError> {
    let j = jacobian_phi(paths, &best);
    let n = best.comparison.residuals.len();
    let k = paths.len();
    let chi2 = 2.0 * cost(&best);
    let s2 = if n > k { chi2 / (n - k) as f64 } else { 1.0 };
    let jtj = j.transpose() * &j;
    let mut warnings = Vec::new();
    let cov = match jtj.clone().try_inverse() {
        Some(inv) => inv * s2,
        None => {
            warnings.push(
                "the Gauss–Newton Hessian is singular: the parameters are not identifiable from these signals".into(),
            );
            DMatrix::from_element(k, k, f64::NAN)
        }
    };
    let eig = jtj.symmetric_eigen().eigenvalues;
    let (lo, hi) = (eig.min(), eig.max());
    if lo <= 1e-10 * hi {
        warnings.push(format!(
            "ill-conditioned fit (eigenvalue ratio {:.1e}): some combination of parameters is not determined",
            lo / hi
        ));
    }
    let corr = DMatrix::from_fn(k, k, |a, b| cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt());
    for a in 0..k {
        for b in a + 1..k {
            if corr[(a, b)].abs() > 0.95 {
                warnings.push(format!(
                    "`{}` and `{}` are correlated ({:.3}): not separately identifiable from these signals",
                    paths[a],
                    paths[b],
                    corr[(a, b)]
                ));
            }
        }
    }
    let phi = to_phi(paths, &best.theta)?;
    let parameters = paths
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let half = 1.96 * cov[(i, i)].sqrt();
            let bounds = to_theta(&[p.clone(), p.clone()], &[phi[i] - half, phi[i] + half]);
            FittedParam {
                path: p.clone(),
                value: best.theta[i],
                lower95: bounds[0],
                upper95: bounds[1],
                start: start[i],
            }
        })
        .collect();
    let mc = &best.model_curve;
    // Half-width 1.96 √(gᵀ C g) with g = ∂y/∂φ at solved point m; `derivative(j, m)` is
    // ∂y/∂θ_j there.
    let band = |derivative: &dyn Fn(usize, usize) -> f64, m: usize| -> f64 {
        let g = DVector::from_fn(k, |j, _| {
            let scale = if paths[j] == V0_PATH { 1.0 } else { best.theta[j] };
            derivative(j, m) * scale
        });
        1.96 * (g.dot(&(&cov * &g))).max(0.0).sqrt()
    };
    let dp = |j: usize, m: usize| mc.params[j].1[m];
    let dd = |j: usize, m: usize| mc.params[j].2[m];
    let curve = (0..mc.volume_ml.len())
        .map(|m| {
            let (bp, bd) = (band(&dp, m), band(&dd, m));
            BandPoint {
                volume_ml: mc.volume_ml[m],
                pressure_mmHg: mc.pressure_mmhg[m],
                pressure_lower95: mc.pressure_mmhg[m] - bp,
                pressure_upper95: mc.pressure_mmhg[m] + bp,
                diameter_mm: mc.diameter_mm[m],
                diameter_lower95: mc.diameter_mm[m] - bd,
                diameter_upper95: mc.diameter_mm[m] + bd,
            }
        })
        .collect();
    let noise = evaluator.noise();
    Ok(Identification {
        method: method.into(),
        parameters,
        err_p_mmHg: best.comparison.err_p_mmhg,
        err_d_mm: best.comparison.err_d_mm,
        objective: chi2,
        forward_solves: evaluator.forward_solves,
        iterations,
        wall_s: clock.elapsed().as_secs_f64(),
        noise_pressure_mmHg: noise.pressure_mmhg,
        noise_diameter_mm: noise.diameter_mm,
        correlations: (0..k).map(|a| (0..k).map(|b| corr[(a, b)]).collect()).collect(),
        warnings,
        curve,
    })
}
