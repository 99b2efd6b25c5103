//! Identification of parameters (by path) from a recording: Gauss–Newton with a
//! Levenberg–Marquardt trust region on log-parameters (`levenberg`), intervals from the
//! Gauss–Newton Hessian, profile-likelihood intervals (`profile`), the fit mesh's
//! discretisation error as a model-error covariance (`discretisation`), correlations and
//! identifiability warnings, the site's pressure–diameter band (`band`); and the study's
//! grid search as the baseline (`grid`).
//!
//! Parameters φ_j = ln θ_j (θ > 0), except `inflation.v0_ml` (additive, φ = V0); the
//! residuals are weighted, r = (model − recording)/σ, with the Jacobian J from the exact
//! sensitivities (`sensitivity`). Each trial of the fit is one forward solve
//! (`Evaluator`), warm-started from the last converged one.
//! Covariance from the noise: C_n = s² (JᵀJ)⁻¹ with s² = |r|²/(n − k) (the residual
//! scale; with the noise levels right s² ≈ 1). With the mesh control on, the reported
//! covariance is C = C_n + C_m (C_m from `discretisation`). 95 % interval: φ ± 1.96 √C_jj,
//! mapped back through exp; `noise_lower95`/`noise_upper95` keep the C_n interval.
//! The fit is `levenberg::levenberg_marquardt`, an argmin `Solver` of our own run by
//! argmin's `Executor` (argmin 0.11's trust-region solver never reports convergence, so
//! every extra iteration would cost a forward solve; notes/decisions.md).

use super::band::{pressure_diameter_band, PdBandPoint};
use super::compare::{compare, Comparison, ModelCurve, Noise};
use super::discretisation::{model_error, ModelError};
pub use super::grid::identify_grid_search;
use super::levenberg::{half_chi2, jacobian_phi, levenberg_marquardt, EarlyStop, FitPoint, LmStop, Trials};
use super::profile::{profile_interval, ProfileSide};
use super::recording::Recording;
use super::sensitivity::{curve_sensitivities, SensitivityError};
use crate::model::Model;
use crate::problem::{Problem, ProblemError};
use crate::solve::{solve_implicit, solve_implicit_warm, Curve, ImplicitSettings, WarmStart};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::time::Instant;

/// The path of V0, the one parameter fitted on an additive scale.
pub const V0_PATH: &str = "inflation.v0_ml";
/// z of the two-sided 95 % normal interval.
pub(crate) const Z95: f64 = 1.959964;
/// Profile and Gauss–Newton intervals differing by more than this fraction of the
/// Gauss–Newton width (at either end) flag the parameter as nonlinear.
pub const NONLINEAR_FRACTION: f64 = 0.10;
pub use super::levenberg::{RELATIVE_OFFSET, RELATIVE_OFFSET_REJECTED};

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
    #[error(transparent)]
    Recording(#[from] super::recording::RecordingError),
    #[error("{0} parameter paths but {1} start values")]
    StartCount(usize, usize),
    #[error("no parameter to fit")]
    NoParameters,
    #[error("grid search on `{path}`: the first step ({first_step}) and the precision ({precision}) must be positive and finite")]
    GridSteps {
        path: String,
        first_step: f64,
        precision: f64,
    },
    #[error("grid search: {paths} parameters but {steps} first steps and {precisions} precisions")]
    GridStepCount {
        paths: usize,
        steps: usize,
        precisions: usize,
    },
    #[error("the optimiser's executor failed: {0}")]
    Optimiser(String),
    #[error("precision: {given} values for {paths} parameters; each must be positive and finite (got {values:?})")]
    Precision {
        given: usize,
        paths: usize,
        values: Vec<f64>,
    },
}

/// What to compute beyond the fit and its Gauss–Newton interval.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IdentifyOptions {
    /// Noise levels (None: estimated from the recording).
    pub noise: Option<Noise>,
    /// Profile-likelihood intervals (`profile`): a few forward solves per parameter side.
    pub profile: bool,
    /// Solve once on a refined mesh at the optimum and add the fit mesh's estimated
    /// discretisation error to the intervals (`discretisation`).
    pub mesh_control: bool,
    /// The control mesh's refinement (None: `CONTROL_RATIO`, falling back to
    /// `FALLBACK_RATIO` when that mesh does not solve; Some(r): r alone, above 1, else the
    /// control is skipped with a warning).
    pub control_ratio: Option<f64>,
    /// The gradient fit stops, before trying a step, once the Gauss–Newton step left
    /// would move every parameter by at most its precision (one per path, in the
    /// parameter's units: MPa for E, ml for V0); the grid search's sense of precision,
    /// for comparing the two at equal precision. None: the relative-offset rules alone.
    pub precision: Option<Vec<f64>>,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParam {
    pub path: String,
    pub value: f64,
    /// The reported 95 % interval: Gauss–Newton, widened by the discretisation error
    /// when the mesh control ran.
    pub lower95: f64,
    pub upper95: f64,
    pub start: f64,
    /// Gauss–Newton 95 % interval from the noise alone.
    pub noise_lower95: f64,
    pub noise_upper95: f64,
    /// Profile-likelihood 95 % interval (widened like `lower95` when the mesh control
    /// ran); null when not computed or when the profile does not close on that side.
    pub profile_lower95: Option<f64>,
    pub profile_upper95: Option<f64>,
    /// Profile and Gauss–Newton (noise-only) ends differ by more than 10 % of the
    /// Gauss–Newton width: the objective is not quadratic there, use the profile interval.
    pub nonlinear: bool,
    /// Estimated bias of `value` from the fit mesh's discretisation error (value minus
    /// the value a converged mesh would give); null without the mesh control.
    pub discretisation_bias: Option<f64>,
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
    /// Of `forward_solves`: those spent on the profile intervals.
    pub profile_forward_solves: usize,
    pub iterations: usize,
    /// Why the gradient fit stopped (`levenberg::LmStop`); null for the grid.
    pub stopped: Option<LmStop>,
    pub wall_s: f64,
    pub noise_pressure_mmHg: f64,
    pub noise_diameter_mm: f64,
    pub correlations: Vec<Vec<f64>>,
    pub warnings: Vec<String>,
    /// The fitted model's pressure and diameter against volume, with 95 % bands.
    pub curve: Vec<BandPoint>,
    /// The site's pressure–diameter response at the identified parameters with its 95 %
    /// band (pressure at fixed diameter, delta method; `band`).
    pub pressure_diameter: Vec<PdBandPoint>,
    /// The fit mesh's discretisation control, when it ran.
    pub mesh_control: Option<ModelError>,
    /// Every forward solve, in order: the fit's (or the grid's), the profiles', the control's.
    pub evaluations: Vec<EvaluationRecord>,
}

/// Evaluates the model at parameter values (one forward solve + sensitivities each).
pub struct Evaluator<'a> {
    pub(crate) problem: &'a Problem,
    pub(crate) recording: &'a Recording,
    pub(crate) paths: Vec<String>,
    noise: Noise,
    pub forward_solves: usize,
    /// Every forward solve of this evaluator, in order.
    pub history: Vec<EvaluationRecord>,
    /// What the solves are for now: "fit", "grid", "profile" (recorded in `history`).
    pub(crate) stage: &'static str,
    /// The last converged curve's states, which start the next solve (`solver.warm_start`).
    warm: Option<WarmStart>,
}

/// One forward solve of an identification: where, what for, and the cost found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvaluationRecord {
    pub stage: String,
    pub theta: Vec<f64>,
    /// ½χ² of the weighted residuals; null when the solve failed.
    pub half_chi2: Option<f64>,
    pub wall_s: f64,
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
            history: Vec::new(),
            stage: "fit",
            warm: None,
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
        let clock = Instant::now();
        let result = self.solve_and_compare(theta, with_sensitivities);
        self.history.push(EvaluationRecord {
            stage: self.stage.to_string(),
            theta: theta.to_vec(),
            half_chi2: result.as_ref().ok().map(cost),
            wall_s: clock.elapsed().as_secs_f64(),
        });
        result
    }

    /// One forward solve, warm from the last converged one when there is one; a warm
    /// solve that fails is retried cold (both count as forward solves).
    fn forward_solve(&mut self, problem: &Problem, model: &Model) -> Curve {
        let settings = ImplicitSettings::from_problem(problem);
        self.forward_solves += 1;
        if let Some(warm) = self
            .warm
            .as_ref()
            .filter(|w| problem.solver.warm_start && w.usable_for(model, settings.increments))
        {
            let curve = solve_implicit_warm(model, &settings, warm, &mut |_| {});
            if curve.failure.is_none() {
                return curve;
            }
            self.forward_solves += 1;
        }
        solve_implicit(model, &settings, &mut |_| {})
    }

    fn solve_and_compare(&mut self, theta: &[f64], with_sensitivities: bool) -> Result<Evaluation, IdentifyError> {
        let problem = self.problem_at(theta)?;
        let model = Model::from_problem(&problem).map_err(|e| IdentifyError::Model(e.to_string()))?;
        let curve = self.forward_solve(&problem, &model);
        if let Some(f) = &curve.failure {
            return Err(IdentifyError::Forward {
                params: format!("{:?}", theta),
                reason: f.to_string(),
            });
        }
        let (v0_ml, step_ml) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
        if problem.solver.warm_start {
            self.warm = WarmStart::from_curve(&curve, v0_ml, step_ml);
        }
        let curve = curve.on_grid(v0_ml, step_ml);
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

impl FitPoint for Evaluation {
    fn theta(&self) -> &[f64] {
        &self.theta
    }
    fn residuals(&self) -> &[f64] {
        &self.comparison.residuals
    }
    fn jacobian_theta(&self) -> &[Vec<f64>] {
        &self.comparison.jacobian
    }
}

/// A fit's trial: a forward solve with sensitivities; a failed solve is a rejected trial.
impl Trials for Evaluator<'_> {
    type Point = Evaluation;
    fn paths(&self) -> &[String] {
        &self.paths
    }
    fn trial(&mut self, theta: &[f64]) -> Option<Evaluation> {
        self.evaluate(theta, true).ok()
    }
}

pub(crate) fn to_phi(paths: &[String], theta: &[f64]) -> Result<Vec<f64>, IdentifyError> {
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

pub(crate) fn to_theta(paths: &[String], phi: &[f64]) -> Vec<f64> {
    paths
        .iter()
        .zip(phi)
        .map(|(p, &f)| if p == V0_PATH { f } else { f.exp() })
        .collect()
}

/// dθ/dφ: θ on the log scale, 1 for the additive V0.
pub(crate) fn dtheta_dphi(paths: &[String], theta: &[f64]) -> Vec<f64> {
    paths
        .iter()
        .zip(theta)
        .map(|(p, &t)| if p == V0_PATH { 1.0 } else { t })
        .collect()
}

/// ½|r|².
pub(crate) fn cost(eval: &Evaluation) -> f64 {
    half_chi2(&eval.comparison.residuals)
}

fn check_start(paths: &[String], start: &[f64]) -> Result<(), IdentifyError> {
    if paths.is_empty() {
        return Err(IdentifyError::NoParameters);
    }
    if paths.len() != start.len() {
        return Err(IdentifyError::StartCount(paths.len(), start.len()));
    }
    Ok(())
}

fn check_precision(paths: &[String], precision: Option<&[f64]>) -> Result<(), IdentifyError> {
    match precision {
        Some(values) if values.len() != paths.len() || !values.iter().all(|v| v.is_finite() && *v > 0.0) => {
            Err(IdentifyError::Precision {
                given: values.len(),
                paths: paths.len(),
                values: values.to_vec(),
            })
        }
        _ => Ok(()),
    }
}

/// Gauss–Newton/Levenberg–Marquardt fit of `paths` from `start` (no profile, no mesh
/// control; `identify_with` for those).
pub fn identify_gradient(
    problem: &Problem,
    recording: &Recording,
    paths: &[String],
    start: &[f64],
    noise: Option<Noise>,
) -> Result<Identification, IdentifyError> {
    let options = IdentifyOptions {
        noise,
        ..IdentifyOptions::default()
    };
    identify_with(problem, recording, paths, start, &options)
}

/// Gauss–Newton/Levenberg–Marquardt fit with the intervals `options` ask for.
pub fn identify_with(
    problem: &Problem,
    recording: &Recording,
    paths: &[String],
    start: &[f64],
    options: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    check_start(paths, start)?;
    check_precision(paths, options.precision.as_deref())?;
    recording.check_sections(problem.observation.extra_sections_mm.len())?;
    let clock = Instant::now();
    let mut evaluator = Evaluator::new(problem, recording, paths.to_vec(), options.noise);
    let phi = to_phi(paths, start)?;
    let first = evaluator.evaluate(start, true)?;
    let free: Vec<usize> = (0..paths.len()).collect();
    let early = EarlyStop {
        precision: options.precision.as_deref(),
        ..EarlyStop::default()
    };
    let fit = levenberg_marquardt(&mut evaluator, phi, &free, first, early)
        .map_err(|e| IdentifyError::Optimiser(e.to_string()))?;
    let end = LoopEnd {
        iterations: fit.iterations,
        stopped: Some(fit.stopped),
    };
    let opt = Optimum::new(paths, fit.best, fit.phi);
    finish(&mut evaluator, start, opt, end, clock, "gradient", options)
}

/// The study's search on one parameter (`grid::identify_grid_search`): from θ0, evaluate
/// θ ± Δ, move to the best, halve Δ when neither neighbour is better, until a level with
/// Δ ≤ `precision` finds no better neighbour; objective Err_p·Err_d. No θ is solved twice.
pub fn identify_grid(
    problem: &Problem,
    recording: &Recording,
    path: &str,
    start: f64,
    first_step: f64,
    precision: f64,
    noise: Option<Noise>,
) -> Result<Identification, IdentifyError> {
    let options = IdentifyOptions {
        noise,
        ..IdentifyOptions::default()
    };
    identify_grid_with(problem, recording, path, start, first_step, precision, &options)
}

/// The one-parameter grid search with the intervals `options` ask for (computed at its
/// optimum).
pub fn identify_grid_with(
    problem: &Problem,
    recording: &Recording,
    path: &str,
    start: f64,
    first_step: f64,
    precision: f64,
    options: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    let paths = [path.to_string()];
    identify_grid_search(
        problem,
        recording,
        &paths,
        &[start],
        &[first_step],
        &[precision],
        options,
    )
}

/// The optimum with its Gauss–Newton statistics.
pub(crate) struct Optimum {
    pub best: Evaluation,
    pub phi: Vec<f64>,
    /// χ² = |r|² at the optimum.
    pub chi2: f64,
    /// Residual scale s² = χ²/(n − k).
    pub s2: f64,
    /// Weighted Jacobian in φ at the optimum.
    pub jacobian: DMatrix<f64>,
    /// Noise covariance C_n of φ (NaN when JᵀJ is singular).
    pub cov: DMatrix<f64>,
    pub warnings: Vec<String>,
}

impl Optimum {
    pub(crate) fn new(paths: &[String], best: Evaluation, phi: Vec<f64>) -> Optimum {
        let j = jacobian_phi(paths, &best);
        let (n, k) = (best.comparison.residuals.len(), paths.len());
        let chi2 = 2.0 * cost(&best);
        let s2 = if n > k { chi2 / (n - k) as f64 } else { 1.0 };
        let jtj = j.transpose() * &j;
        let mut warnings = Vec::new();
        let cov = match jtj.clone().try_inverse() {
            Some(inv) => inv * s2,
            None => {
                warnings.push(
                    "the Gauss–Newton Hessian is singular: the parameters are not identifiable from these signals"
                        .into(),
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
        Optimum {
            best,
            phi,
            chi2,
            s2,
            jacobian: j,
            cov,
            warnings,
        }
    }
}

fn correlation_warnings(paths: &[String], corr: &DMatrix<f64>, warnings: &mut Vec<String>) {
    for a in 0..paths.len() {
        for b in a + 1..paths.len() {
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
}

/// The widened half-width √(h² + z² C_m,jj) of a φ interval end at distance h.
fn widen(h: f64, model_var: f64) -> f64 {
    (h * h + Z95 * Z95 * model_var).sqrt()
}

/// One parameter's intervals: Gauss–Newton (noise, reported), profile, nonlinearity flag.
fn fitted_param(
    j: usize,
    paths: &[String],
    opt: &Optimum,
    start: f64,
    profile: Option<&[ProfileSide; 2]>,
    control: Option<&ModelError>,
    warnings: &mut Vec<String>,
) -> FittedParam {
    let path = &paths[j];
    let one = |phi: f64| to_theta(std::slice::from_ref(path), &[phi])[0];
    let phi = opt.phi[j];
    let half = Z95 * opt.cov[(j, j)].sqrt();
    let model_var = control.map_or(0.0, |m| m.cov_phi[(j, j)]);
    let (noise_lo, noise_hi) = (one(phi - half), one(phi + half));
    let wide = widen(half, model_var);
    let ends = profile.map(|sides| sides.each_ref().map(|s| s.bound));
    let mut nonlinear = false;
    let width = noise_hi - noise_lo;
    // Without a finite Gauss–Newton width there is nothing to compare (the singular-
    // Hessian warning already says why).
    if let Some([lo, hi]) = ends.filter(|_| width.is_finite()) {
        let off = |end: Option<f64>, gn: f64| end.is_none_or(|e| (one(e) - gn).abs() > NONLINEAR_FRACTION * width);
        nonlinear = off(lo, noise_lo) || off(hi, noise_hi);
        if nonlinear {
            warnings.push(format!(
                "`{path}`: the profile-likelihood interval differs from the Gauss–Newton one by more than {:.0} % of its width (nonlinear: use the profile interval)",
                100.0 * NONLINEAR_FRACTION
            ));
        }
    }
    let profile_end = |end: Option<Option<f64>>| {
        end.flatten()
            .map(|e| one(phi + (e - phi).signum() * widen((e - phi).abs(), model_var)))
    };
    FittedParam {
        path: path.clone(),
        value: opt.best.theta[j],
        lower95: one(phi - wide),
        upper95: one(phi + wide),
        start,
        noise_lower95: noise_lo,
        noise_upper95: noise_hi,
        profile_lower95: profile_end(ends.map(|e| e[0])),
        profile_upper95: profile_end(ends.map(|e| e[1])),
        nonlinear,
        discretisation_bias: control.map(|m| opt.best.theta[j] - one(phi - m.bias_phi[j])),
    }
}

/// The fitted curve against volume with its 95 % band: half-width 1.96 √(gᵀ C g) with
/// g = ∂y/∂φ at each solved point.
fn volume_band(paths: &[String], best: &Evaluation, cov: &DMatrix<f64>) -> Vec<BandPoint> {
    let mc = &best.model_curve;
    let scale = dtheta_dphi(paths, &best.theta);
    let half = |derivative: &dyn Fn(usize) -> f64| -> f64 {
        let g = DVector::from_fn(paths.len(), |j, _| derivative(j) * scale[j]);
        Z95 * (g.dot(&(cov * &g))).max(0.0).sqrt()
    };
    (0..mc.volume_ml.len())
        .map(|m| {
            let bp = half(&|j| mc.params[j].1[m]);
            let bd = half(&|j| mc.params[j].2[m]);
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
        .collect()
}

/// The profiles (when asked) and the mesh control (when asked), with their warnings.
fn extras(
    evaluator: &mut Evaluator,
    opt: &Optimum,
    options: &IdentifyOptions,
    warnings: &mut Vec<String>,
) -> (Option<Vec<[ProfileSide; 2]>>, usize, Option<ModelError>) {
    let before = evaluator.forward_solves;
    evaluator.stage = "profile";
    let profiles = options.profile.then(|| {
        (0..opt.phi.len())
            .map(|j| profile_interval(evaluator, opt, j))
            .collect::<Vec<_>>()
    });
    for side in profiles.iter().flatten().flatten() {
        warnings.extend(side.note.clone());
    }
    let profile_solves = evaluator.forward_solves - before;
    let control = if options.mesh_control {
        match model_error(evaluator, opt, options.control_ratio) {
            Ok(m) => Some(m),
            Err(e) => {
                warnings.push(format!("no discretisation control: {e}"));
                None
            }
        }
    } else {
        None
    };
    (profiles, profile_solves, control)
}

/// How the fit's loop ended.
pub(crate) struct LoopEnd {
    pub iterations: usize,
    /// The gradient fit's stopping rule (None for the grid).
    pub stopped: Option<LmStop>,
}

pub(crate) fn finish(
    evaluator: &mut Evaluator,
    start: &[f64],
    opt: Optimum,
    end: LoopEnd,
    clock: Instant,
    method: &str,
    options: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    let paths = evaluator.paths.clone();
    let k = paths.len();
    let mut warnings = opt.warnings.clone();
    warnings.extend(end.stopped.and_then(LmStop::warning));
    let (profiles, profile_forward_solves, control) = extras(evaluator, &opt, options, &mut warnings);
    let cov = match &control {
        Some(m) => &opt.cov + &m.cov_phi,
        None => opt.cov.clone(),
    };
    let corr = DMatrix::from_fn(k, k, |a, b| {
        opt.cov[(a, b)] / (opt.cov[(a, a)] * opt.cov[(b, b)]).sqrt()
    });
    correlation_warnings(&paths, &corr, &mut warnings);
    let parameters = (0..k)
        .map(|j| {
            let profile = profiles.as_ref().map(|p| &p[j]);
            fitted_param(j, &paths, &opt, start[j], profile, control.as_ref(), &mut warnings)
        })
        .collect();
    let best = &opt.best;
    let noise = evaluator.noise();
    Ok(Identification {
        method: method.into(),
        parameters,
        err_p_mmHg: best.comparison.err_p_mmhg,
        err_d_mm: best.comparison.err_d_mm,
        objective: opt.chi2,
        forward_solves: evaluator.forward_solves,
        profile_forward_solves,
        iterations: end.iterations,
        stopped: end.stopped,
        wall_s: clock.elapsed().as_secs_f64(),
        noise_pressure_mmHg: noise.pressure_mmhg,
        noise_diameter_mm: noise.diameter_mm,
        correlations: (0..k).map(|a| (0..k).map(|b| corr[(a, b)]).collect()).collect(),
        warnings,
        curve: volume_band(&paths, best, &cov),
        pressure_diameter: pressure_diameter_band(&best.model_curve, &best.theta, &paths, &cov),
        mesh_control: control,
        evaluations: evaluator.history.clone(),
    })
}
