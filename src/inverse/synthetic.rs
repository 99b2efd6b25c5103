//! Synthetic recordings: a solved model curve read at evenly spaced volumes (cubic
//! Hermite in V, `compare::ModelCurve`) plus Gaussian noise of given standard deviations,
//! seeded so that every recording can be made again. The pump's constant flow gives the
//! time column: t = (V − V0)/Q with Q = 60 ml/h as in the study.
//!
//! Through a measurement chain (`observation`: transducer offset p0, line compliance C)
//! the samples are evenly spaced in the *recorded* volume, from the first solved volume
//! to V_end + C p(V_end), each read at the balloon volume that the chain maps to it.
//!
//! `nominal_model_curve` is the one place a problem as written becomes such a curve
//! (model, implicit solve, sensitivities with respect to nothing): the CLI's `synth`, the
//! planner's noiseless recording, the diagnosis benchmark and the tests all start there.

use super::compare::ModelCurve;
use super::observation::{observe, Observed};
use super::recording::{Recording, Sample};
use super::sensitivity::{curve_sensitivities, SensitivityError};
use crate::model::{Model, ModelError};
use crate::problem::{ObservationSpec, Problem};
use crate::solve::{solve_implicit, Failure, ImplicitSettings};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// The study's pump flow, ml/s.
pub const PUMP_FLOW_ML_PER_S: f64 = 60.0 / 3600.0;

/// Why a problem as written gave no model curve.
#[derive(Debug, thiserror::Error)]
pub enum NominalCurveError {
    #[error("building the model: {0}")]
    Model(#[from] ModelError),
    #[error("the forward solve did not reach the end: {0}")]
    Solve(Failure),
    #[error("the curve's slopes: {0}")]
    Sensitivities(#[from] SensitivityError),
}

/// The problem's own curve, solved implicitly and with its volume slopes, ready for
/// `synthetic_observed` or `synthetic_views`.
pub fn nominal_model_curve(problem: &Problem) -> Result<ModelCurve, NominalCurveError> {
    let model = Model::from_problem(problem)?;
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(problem), &mut |_| {});
    if let Some(failure) = curve.failure.clone() {
        return Err(NominalCurveError::Solve(failure));
    }
    let sens = curve_sensitivities(problem, &model, &curve, &[])?;
    Ok(ModelCurve::new(&curve, &sens))
}

/// `n` samples from the first to the last volume of `model`, noise σ_p (mmHg), σ_d (mm).
pub fn synthetic_recording(model: &ModelCurve, n: usize, sigma_p: f64, sigma_d: f64, seed: u64) -> Recording {
    synthetic_observed(model, n, sigma_p, sigma_d, seed, &ObservationSpec::default())
}

/// The seeded generator and the pressure and diameter noise distributions.
fn noise(seed: u64, sigma_p: f64, sigma_d: f64) -> (rand::rngs::StdRng, Normal<f64>, Normal<f64>) {
    (
        rand::rngs::StdRng::seed_from_u64(seed),
        Normal::new(0.0, sigma_p.max(0.0)).expect("finite σ"),
        Normal::new(0.0, sigma_d.max(0.0)).expect("finite σ"),
    )
}

/// As `synthetic_observed`, with both fluoroscopic views recorded: AP and LAT each with
/// noise σ_d, and `diameter_mm` their mean (DESIGN.md's definition), so its noise is
/// σ_d/√2. A separate function so that the mean-only recordings' noise stays as seeded.
pub fn synthetic_views(
    model: &ModelCurve,
    n: usize,
    sigma_p: f64,
    sigma_d: f64,
    seed: u64,
    obs: &ObservationSpec,
) -> Recording {
    let (mut rng, noise_p, noise_d) = noise(seed, sigma_p, sigma_d);
    let samples = sample_volumes(model, n, obs)
        .map(|(time_s, volume_ml)| {
            let m = observe(model, volume_ml, obs);
            let pressure_mmhg = m.pressure_mmhg + noise_p.sample(&mut rng);
            let ap = m.views[0].diameter_mm + noise_d.sample(&mut rng);
            let lat = m.views[1].diameter_mm + noise_d.sample(&mut rng);
            Sample {
                time_s,
                volume_ml,
                pressure_mmhg,
                diameter_mm: Some(0.5 * (ap + lat)),
                diameter_ap_mm: Some(ap),
                diameter_lat_mm: Some(lat),
                extra_diameters_mm: extra_sections(&m, &noise_d, &mut rng),
            }
        })
        .collect();
    synthetic(samples, seed)
}

/// As `synthetic_recording`, seen through the measurement chain `obs`.
pub fn synthetic_observed(
    model: &ModelCurve,
    n: usize,
    sigma_p: f64,
    sigma_d: f64,
    seed: u64,
    obs: &ObservationSpec,
) -> Recording {
    let (mut rng, noise_p, noise_d) = noise(seed, sigma_p, sigma_d);
    let samples = sample_volumes(model, n, obs)
        .map(|(time_s, volume_ml)| {
            let m = observe(model, volume_ml, obs);
            Sample {
                time_s,
                volume_ml,
                pressure_mmhg: m.pressure_mmhg + noise_p.sample(&mut rng),
                diameter_mm: Some(m.diameter_mm + noise_d.sample(&mut rng)),
                diameter_ap_mm: None,
                diameter_lat_mm: None,
                extra_diameters_mm: extra_sections(&m, &noise_d, &mut rng),
            }
        })
        .collect();
    synthetic(samples, seed)
}

/// The further sections' readings, each with the diameter's noise, drawn after the main
/// section's (so a recording without further sections keeps its seeded noise).
fn extra_sections(m: &Observed, noise_d: &Normal<f64>, rng: &mut rand::rngs::StdRng) -> Vec<Option<f64>> {
    (m.extra_sections.iter())
        .map(|v| Some(v.diameter_mm + noise_d.sample(rng)))
        .collect()
}

/// The recorded times and volumes of n samples, evenly spaced from the curve's first
/// volume to its last as the pump records it (the line's compliance adds C p_end).
fn sample_volumes(model: &ModelCurve, n: usize, obs: &ObservationSpec) -> impl Iterator<Item = (f64, f64)> {
    let (v_first, v_end) = (model.volume_ml[0], *model.volume_ml.last().expect("a curve"));
    let p_end = *model.pressure_mmhg.last().expect("a curve");
    let v_last = v_end + obs.line_compliance_ml_per_mmhg * p_end;
    (0..n).map(move |i| {
        let v = v_first + (v_last - v_first) * i as f64 / (n - 1).max(1) as f64;
        ((v - v_first) / PUMP_FLOW_ML_PER_S, v)
    })
}

fn synthetic(samples: Vec<Sample>, seed: u64) -> Recording {
    Recording {
        source: format!("synthetic (seed {seed})"),
        samples,
    }
}
