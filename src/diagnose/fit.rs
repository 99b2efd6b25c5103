//! Weighted least squares of a recording against the model seen through the measurement
//! chain, over a mix of model parameters (solved, exact sensitivities from the KKT
//! factor) and observation parameters (analytic derivatives), inside bounds.
//!
//! Residuals r = (y_model(θ) − y_rec)/σ for every recorded pressure and diameter, where
//! y_model = observe(model curve at θ_model, V_rec; θ_obs) (`inverse::observation`);
//! χ² = |r|². Parameters φ are ln θ for the baseline stiffness-like paths (positive) and
//! θ itself for candidate paths (which may cross their null). Levenberg–Marquardt (at most
//! `MAX_EVALUATIONS` solves):
//! (JᵀJ + μ diag JᵀJ) δ = −Jᵀr, φ' = clamp(φ + δ) into the bounds, accepted when χ²
//! falls (μ/3), else μ×10; one forward solve per trial. It stops when the predicted
//! decrease of χ² is below `CHI2_TOL` (AIC differences of 0.01 mean nothing).
//! Covariance C = s² (JᵀJ)⁻¹ with s² = χ²/(n − k) over the parameters off their bounds;
//! 95 % intervals φ ± 1.96 √C_jj; a parameter at a bound has none (NaN, null in JSON).

use crate::inverse::compare::{ModelCurve, Noise};
use crate::inverse::observation::{
    observe, Observed, AP_SCALE_PATH, COMPLIANCE_PATH, LAT_SCALE_PATH, OBSERVATION_PATHS, OFFSET_PATH,
};
use crate::inverse::recording::Sample;
use crate::inverse::{curve_sensitivities, Recording, SensitivityError};
use crate::model::Model;
use crate::problem::{ObservationSpec, Problem, ProblemError};
use crate::solve::{solve_implicit, solve_implicit_warm, ImplicitSettings, WarmStart};
use nalgebra::{DMatrix, DVector};

use super::locate::{Residual, Signal};

/// Stop when the predicted decrease of χ² is below this.
const CHI2_TOL: f64 = 1e-2;
const MAX_ITERATIONS: usize = 20;
/// Forward evaluations per fit (each is a solve with sensitivities).
const MAX_EVALUATIONS: usize = 12;
/// Increment counts (relative to the problem's) tried when a forward solve stalls.
const RETRY_INCREMENTS: [i64; 3] = [2, -1, 4];

#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
    #[error("building the model at {params}: {message}")]
    Model { params: String, message: String },
    #[error("forward solve failed at {params}: {reason}")]
    Forward { params: String, reason: String },
    #[error("parameter `{path}` is fitted on a log scale and must be positive (start {value})")]
    NotPositive { path: String, value: f64 },
    #[error("the recording has no samples")]
    Empty,
}

/// A free parameter of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeParam {
    pub path: String,
    pub start: f64,
    pub lower: f64,
    pub upper: f64,
    /// Fitted as ln θ (θ > 0) rather than θ.
    pub log: bool,
}

impl FreeParam {
    fn to_phi(&self, theta: f64) -> f64 {
        if self.log {
            theta.ln()
        } else {
            theta
        }
    }
    fn to_theta(&self, phi: f64) -> f64 {
        if self.log {
            phi.exp()
        } else {
            phi
        }
    }
    fn clamp_phi(&self, phi: f64) -> f64 {
        phi.clamp(self.to_phi(self.lower), self.to_phi(self.upper))
    }
}

/// A fitted value with its 95 % interval.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedValue {
    pub path: String,
    pub value: f64,
    pub lower95: f64,
    pub upper95: f64,
    /// At a bound of its box.
    pub at_bound: bool,
}

/// Model and recording at one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub volume_ml: f64,
    pub pressure_mmhg: f64,
    pub diameter_mm: f64,
    pub diameter_ap_mm: f64,
    pub diameter_lat_mm: f64,
    /// The further sections' mean diameters.
    pub extra_sections_mm: Vec<f64>,
}

impl Prediction {
    /// The predicted value of `signal`.
    pub fn value(&self, signal: Signal) -> f64 {
        match signal {
            Signal::Pressure => self.pressure_mmhg,
            Signal::Diameter => self.diameter_mm,
            Signal::DiameterAp => self.diameter_ap_mm,
            Signal::DiameterLat => self.diameter_lat_mm,
            Signal::Section(k) => self.extra_sections_mm.get(k).copied().unwrap_or(f64::NAN),
        }
    }
}

/// The model's recorded value of `signal` and its derivative row (columns as
/// `Observed::dp`).
fn observed_signal(o: &Observed, signal: Signal) -> (f64, &[f64]) {
    match signal {
        Signal::Pressure => (o.pressure_mmhg, &o.dp),
        Signal::Diameter => (o.diameter_mm, &o.dd),
        Signal::DiameterAp => (o.views[0].diameter_mm, &o.views[0].dd),
        Signal::DiameterLat => (o.views[1].diameter_mm, &o.views[1].dd),
        Signal::Section(k) => (o.extra_sections[k].diameter_mm, &o.extra_sections[k].dd),
    }
}

/// The recorded value of `signal` at a sample, if recorded.
pub fn recorded(s: &Sample, signal: Signal) -> Option<f64> {
    match signal {
        Signal::Pressure => Some(s.pressure_mmhg),
        Signal::Diameter => s.diameter_mm,
        Signal::DiameterAp => s.diameter_ap_mm,
        Signal::DiameterLat => s.diameter_lat_mm,
        Signal::Section(k) => s.extra_diameters_mm.get(k).copied().flatten(),
    }
}

/// The signals a recording is fitted on, in the order of the residual vector: pressure,
/// then both views when the recording has them (their mean would add nothing), else the
/// mean diameter; then each further section it records.
pub fn signals_of(rec: &Recording) -> Vec<Signal> {
    let mut signals = if rec.has_views() {
        vec![Signal::Pressure, Signal::DiameterAp, Signal::DiameterLat]
    } else {
        vec![Signal::Pressure, Signal::Diameter]
    };
    signals.extend((0..rec.extra_sections()).map(Signal::Section));
    signals
}

/// The result of a fit.
#[derive(Debug, Clone)]
pub struct Fit {
    pub params: Vec<FittedValue>,
    pub chi2: f64,
    pub n: usize,
    pub residuals: Vec<Residual>,
    pub predictions: Vec<Prediction>,
    pub err_p_mmhg: f64,
    pub err_d_mm: f64,
    pub forward_solves: usize,
    pub iterations: usize,
    /// ∂r/∂θ at the optimum (rows as `residuals`, columns as `params`).
    pub jacobian: DMatrix<f64>,
}

impl Fit {
    /// AIC for Gaussian residuals of unknown common scale: n ln(χ²/n) + 2k.
    pub fn aic(&self) -> f64 {
        let n = self.n as f64;
        n * (self.chi2 / n).max(1e-300).ln() + 2.0 * self.params.len() as f64
    }
    /// Residual variance s² = χ²/(n − k).
    pub fn s2(&self) -> f64 {
        self.chi2 / (self.n.saturating_sub(self.params.len()).max(1)) as f64
    }
}

/// Solved model curves and the residuals at one θ.
struct Evaluation {
    theta: Vec<f64>,
    residuals: Vec<f64>,
    /// ∂r/∂θ, one row per residual.
    jacobian: DMatrix<f64>,
    meta: Vec<Residual>,
    predictions: Vec<Prediction>,
    err: (f64, f64),
}

/// The fit's problem: what is free and what the data are.
pub struct FitProblem<'a> {
    pub problem: &'a Problem,
    pub recording: &'a Recording,
    pub noise: Noise,
    pub free: Vec<FreeParam>,
    pub forward_solves: usize,
    /// The last converged curve's states, which start the next solve
    /// (`solver.warm_start`); None to begin with.
    pub warm: Option<WarmStart>,
}

impl FitProblem<'_> {
    fn describe(&self, theta: &[f64]) -> String {
        self.free
            .iter()
            .zip(theta)
            .map(|(p, v)| format!("{}={v:.6e}", p.path))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn evaluate(&mut self, theta: &[f64]) -> Result<Evaluation, FitError> {
        let v_last = self.recording.samples.last().ok_or(FitError::Empty)?.volume_ml;
        let mut obs = self.problem.observation.clone();
        let mut sets = Vec::new();
        let mut model_paths = Vec::new();
        for (p, v) in self.free.iter().zip(theta) {
            match p.path.as_str() {
                OFFSET_PATH => obs.pressure_offset_mmhg = *v,
                COMPLIANCE_PATH => obs.line_compliance_ml_per_mmhg = *v,
                AP_SCALE_PATH => obs.ap_scale_error = *v,
                LAT_SCALE_PATH => obs.lat_scale_error = *v,
                path => {
                    sets.push(format!("{path}={v:e}"));
                    model_paths.push(path.to_string());
                }
            }
        }
        // Up to the recording's last volume, whatever pressure the trial needs there.
        sets.push(format!("inflation.v_end_ml={v_last:e}"));
        sets.push("inflation.p_stop_mmhg=0".into());
        let problem = self.problem.with_overrides(&sets, "problem")?;
        // The increment count does not enter the model: built once for every retry.
        let model = Model::from_problem(&problem).map_err(|e| FitError::Model {
            params: self.describe(theta),
            message: e.to_string(),
        })?;
        // The slack start sometimes stalls for one increment count and not for another
        // (notes/status.md): retry with more increments before giving up. Frictionless,
        // the curve is path independent, so the retry changes nothing but the work.
        let base_increments = problem.inflation.increments;
        let mut problem = problem;
        let mut curve;
        let mut attempt = 0;
        loop {
            self.forward_solves += 1;
            let settings = ImplicitSettings::from_problem(&problem);
            curve = match self
                .warm
                .as_ref()
                .filter(|w| problem.solver.warm_start && attempt == 0 && w.usable_for(&model, settings.increments))
            {
                Some(warm) => solve_implicit_warm(&model, &settings, warm, &mut |_| {}),
                None => solve_implicit(&model, &settings, &mut |_| {}),
            };
            let Some(f) = &curve.failure else { break };
            let next = RETRY_INCREMENTS
                .iter()
                .skip(attempt)
                .map(|d| base_increments as i64 + d)
                .find(|n| *n >= 3);
            attempt += 1;
            // With sticking the curve depends on the increments, so a retry on others
            // would be another model: the failure stands.
            let Some(n) = next.filter(|_| attempt <= RETRY_INCREMENTS.len() && !model.sticks()) else {
                return Err(FitError::Forward {
                    params: self.describe(theta),
                    reason: f.to_string(),
                });
            };
            problem.inflation.increments = n as usize;
        }
        // Grid points only, as in identification: cut-back points come and go with the
        // parameters and would make the objective jump (notes/decisions.md, "Volume grid
        // after the unfolding").
        let (v0_ml, step_ml) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
        if problem.solver.warm_start {
            self.warm = WarmStart::from_curve(&curve, v0_ml, step_ml);
        }
        let curve = curve.on_grid(v0_ml, step_ml);
        let sens = curve_sensitivities(&problem, &model, &curve, &model_paths)?;
        let mc = ModelCurve::new(&curve, &sens);
        Ok(self.residuals(&mc, &obs, theta))
    }

    /// Residuals and Jacobian columns in the order of `free`: model paths come from the
    /// curve's parameters (same order), observation paths from the chain's last four.
    /// Rows are signal by signal (`signals_of`), each over the samples that record it.
    fn residuals(&self, mc: &ModelCurve, obs: &ObservationSpec, theta: &[f64]) -> Evaluation {
        let n_model = mc.params.len();
        let mut model_index = 0;
        let columns: Vec<usize> = self
            .free
            .iter()
            .map(|p| match OBSERVATION_PATHS.iter().position(|o| *o == p.path) {
                Some(k) => n_model + k,
                None => {
                    model_index += 1;
                    model_index - 1
                }
            })
            .collect();
        let observed: Vec<_> = self
            .recording
            .samples
            .iter()
            .map(|s| observe(mc, s.volume_ml, obs))
            .collect();
        let predictions: Vec<Prediction> = self
            .recording
            .samples
            .iter()
            .zip(&observed)
            .map(|(s, o)| Prediction {
                volume_ml: s.volume_ml,
                pressure_mmhg: o.pressure_mmhg,
                diameter_mm: o.diameter_mm,
                diameter_ap_mm: o.views[0].diameter_mm,
                diameter_lat_mm: o.views[1].diameter_mm,
                extra_sections_mm: o.extra_sections.iter().map(|v| v.diameter_mm).collect(),
            })
            .collect();
        let mut rows: Vec<(f64, Vec<f64>, Residual)> = Vec::new();
        let mut err = (f64::NAN, f64::NAN);
        let mut ss_d = (0.0, 0usize);
        for signal in signals_of(self.recording) {
            let sigma = signal.sigma(self.noise);
            let (mut ss, mut n) = (0.0, 0usize);
            for (s, o) in self.recording.samples.iter().zip(&observed) {
                let Some(y) = recorded(s, signal) else { continue };
                let (value, derivative) = observed_signal(o, signal);
                let e = value - y;
                (ss, n) = (ss + e * e, n + 1);
                rows.push((
                    e / sigma,
                    columns.iter().map(|&c| derivative[c] / sigma).collect(),
                    Residual {
                        signal,
                        volume_ml: s.volume_ml,
                        weighted: e / sigma,
                        sigma,
                    },
                ));
            }
            if signal == Signal::Pressure {
                err.0 = (ss / n.max(1) as f64).sqrt();
            } else {
                ss_d = (ss_d.0 + ss, ss_d.1 + n);
            }
        }
        // Err_d over every diameter residual (both views pooled when recorded).
        if ss_d.1 > 0 {
            err.1 = (ss_d.0 / ss_d.1 as f64).sqrt();
        }
        let jacobian = DMatrix::from_fn(rows.len(), self.free.len(), |i, j| rows[i].1[j]);
        Evaluation {
            theta: theta.to_vec(),
            residuals: rows.iter().map(|r| r.0).collect(),
            jacobian,
            meta: rows.iter().map(|r| r.2).collect(),
            predictions,
            err,
        }
    }

    /// Weighted residuals and their Jacobian ∂r/∂θ at θ (one forward solve).
    pub fn residuals_at(&mut self, theta: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), FitError> {
        let e = self.evaluate(theta)?;
        Ok((e.residuals, e.jacobian))
    }

    /// The model's predictions at θ, one per recorded sample.
    pub fn predict(&mut self, theta: &[f64]) -> Result<Vec<Prediction>, FitError> {
        Ok(self.evaluate(theta)?.predictions)
    }

    /// Jacobian with respect to φ.
    fn jacobian_phi(&self, e: &Evaluation) -> DMatrix<f64> {
        let mut j = e.jacobian.clone();
        for (c, p) in self.free.iter().enumerate() {
            if p.log {
                let scale = e.theta[c];
                j.column_mut(c).scale_mut(scale);
            }
        }
        j
    }

    /// Levenberg–Marquardt from the free parameters' starts.
    pub fn fit(&mut self) -> Result<Fit, FitError> {
        for p in &self.free {
            if p.log && p.start <= 0.0 {
                return Err(FitError::NotPositive {
                    path: p.path.clone(),
                    value: p.start,
                });
            }
        }
        let start: Vec<f64> = self.free.iter().map(|p| p.start).collect();
        let mut best = self.evaluate(&start)?;
        let mut phi: Vec<f64> = self.free.iter().zip(&start).map(|(p, v)| p.to_phi(*v)).collect();
        let chi2 = |e: &Evaluation| e.residuals.iter().map(|r| r * r).sum::<f64>();
        let mut mu = 1e-3;
        let mut iterations = 0;
        'outer: for _ in 0..MAX_ITERATIONS {
            iterations += 1;
            let j = self.jacobian_phi(&best);
            let r = DVector::from_column_slice(&best.residuals);
            let jtj = j.transpose() * &j;
            let g = j.transpose() * &r;
            let f0 = chi2(&best);
            loop {
                if mu > 1e10 || self.forward_solves >= MAX_EVALUATIONS {
                    break 'outer;
                }
                let damped = &jtj + DMatrix::from_diagonal(&jtj.diagonal().map(|d| mu * d.max(1e-12)));
                let Some(step) = damped.cholesky().map(|c| c.solve(&(-&g))) else {
                    mu *= 10.0;
                    continue;
                };
                let trial_phi: Vec<f64> = self
                    .free
                    .iter()
                    .zip(phi.iter().zip(step.iter()))
                    .map(|(p, (f, s))| p.clamp_phi(f + s))
                    .collect();
                let taken = DVector::from_iterator(phi.len(), trial_phi.iter().zip(&phi).map(|(a, b)| a - b));
                // Predicted decrease of χ² = |r|² for the (clamped) step.
                let predicted = -(2.0 * g.dot(&taken) + (&jtj * &taken).dot(&taken));
                if predicted < CHI2_TOL || taken.amax() < 1e-9 {
                    break 'outer;
                }
                let theta: Vec<f64> = self.free.iter().zip(&trial_phi).map(|(p, f)| p.to_theta(*f)).collect();
                match self.evaluate(&theta) {
                    Ok(trial) if chi2(&trial) < f0 => {
                        let gain = f0 - chi2(&trial);
                        phi = trial_phi;
                        best = trial;
                        mu = (mu / 3.0).max(1e-9);
                        if gain < CHI2_TOL {
                            break 'outer;
                        }
                        break;
                    }
                    _ => mu *= 10.0,
                }
            }
        }
        Ok(self.finish(best, iterations))
    }

    fn finish(&self, best: Evaluation, iterations: usize) -> Fit {
        let j = self.jacobian_phi(&best);
        let n = best.residuals.len();
        let k = self.free.len();
        let chi2: f64 = best.residuals.iter().map(|r| r * r).sum();
        let s2 = chi2 / n.saturating_sub(k).max(1) as f64;
        let at_bound: Vec<bool> = self
            .free
            .iter()
            .zip(&best.theta)
            .map(|(p, &t)| {
                let phi = p.to_phi(t);
                (phi - p.to_phi(p.lower)).abs() < 1e-9 || (phi - p.to_phi(p.upper)).abs() < 1e-9
            })
            .collect();
        let cov = covariance_off_bounds(&j, &at_bound, s2);
        let params = self
            .free
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let phi = p.to_phi(best.theta[i]);
                // NaN (held at its bound) stays NaN: f64::max would turn it into 0.
                let c = cov[(i, i)];
                let half = if c.is_nan() { c } else { 1.96 * c.max(0.0).sqrt() };
                let at_bound = at_bound[i];
                FittedValue {
                    path: p.path.clone(),
                    value: best.theta[i],
                    lower95: p.to_theta(phi - half),
                    upper95: p.to_theta(phi + half),
                    at_bound,
                }
            })
            .collect();
        Fit {
            params,
            chi2,
            n,
            residuals: best.meta,
            predictions: best.predictions,
            err_p_mmhg: best.err.0,
            err_d_mm: best.err.1,
            forward_solves: self.forward_solves,
            iterations,
            jacobian: best.jacobian,
        }
    }
}

/// C = s² (JᵀJ)⁻¹ over the parameters off their bounds, those at a bound held fixed (NaN
/// rows and columns): the quadratic model behind a Wald interval does not hold across
/// an active bound, and a parameter stopped where its column vanishes (a band centre at
/// the symmetric section, ∂/∂z_c = 0) would make JᵀJ singular and every interval
/// infinite. Singular over the free ones too: infinite.
fn covariance_off_bounds(j: &DMatrix<f64>, at_bound: &[bool], s2: f64) -> DMatrix<f64> {
    let k = at_bound.len();
    let free: Vec<usize> = (0..k).filter(|&i| !at_bound[i]).collect();
    let jf = j.select_columns(&free);
    let inverse = (jf.transpose() * &jf).try_inverse();
    DMatrix::from_fn(k, k, |a, b| {
        match (free.iter().position(|&i| i == a), free.iter().position(|&i| i == b)) {
            (Some(fa), Some(fb)) => inverse.as_ref().map_or(f64::INFINITY, |c| s2 * c[(fa, fb)]),
            _ => f64::NAN,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::covariance_off_bounds;
    use nalgebra::DMatrix;

    /// Source: the bounded least-squares optimum. Goal: a parameter held at its bound has
    /// no interval and leaves the others' covariance that of the fit without it, even
    /// when its column vanishes (∂/∂z_c = 0 at a band centred on the symmetric section).
    /// Set-up: J = [a | 0] with a = (1, 2, 2), s² = 2. Expected: C₀₀ = s²/|a|² = 2/9,
    /// NaN in the held row and column; the same J with nothing held is singular:
    /// infinite.
    #[test]
    fn a_parameter_held_at_its_bound_leaves_the_others_their_covariance() {
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 2.0, 0.0]);
        let c = covariance_off_bounds(&j, &[false, true], 2.0);
        assert!((c[(0, 0)] - 2.0 / 9.0).abs() < 1e-15, "{c}");
        assert!(c[(1, 1)].is_nan() && c[(0, 1)].is_nan() && c[(1, 0)].is_nan());
        let singular = covariance_off_bounds(&j, &[false, false], 2.0);
        assert!(singular[(0, 0)].is_infinite(), "{singular}");
    }
}
