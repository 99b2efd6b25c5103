//! Synthetic recordings: a solved model curve read at evenly spaced volumes (cubic
//! Hermite in V, `compare::ModelCurve`) plus Gaussian noise of given standard deviations,
//! seeded so that every recording can be made again. The pump's constant flow gives the
//! time column: t = (V − V0)/Q with Q = 60 ml/h as in the study.

use super::compare::ModelCurve;
use super::recording::{Recording, Sample};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// The study's pump flow, ml/s.
pub const PUMP_FLOW_ML_PER_S: f64 = 60.0 / 3600.0;

/// `n` samples from the first to the last volume of `model`, noise σ_p (mmHg), σ_d (mm).
pub fn synthetic_recording(model: &ModelCurve, n: usize, sigma_p: f64, sigma_d: f64, seed: u64) -> Recording {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise_p = Normal::new(0.0, sigma_p.max(0.0)).expect("finite σ");
    let noise_d = Normal::new(0.0, sigma_d.max(0.0)).expect("finite σ");
    let (v_first, v_last) = (model.volume_ml[0], *model.volume_ml.last().expect("a curve"));
    let samples = (0..n)
        .map(|i| {
            let v = v_first + (v_last - v_first) * i as f64 / (n - 1).max(1) as f64;
            let m = model.at(v).expect("inside the model's range");
            Sample {
                time_s: (v - v_first) / PUMP_FLOW_ML_PER_S,
                volume_ml: v,
                pressure_mmhg: m.pressure_mmhg + noise_p.sample(&mut rng),
                diameter_mm: Some(m.diameter_mm + noise_d.sample(&mut rng)),
                diameter_ap_mm: None,
                diameter_lat_mm: None,
            }
        })
        .collect();
    Recording {
        source: format!("synthetic (seed {seed})"),
        samples,
    }
}
