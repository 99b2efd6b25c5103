//! Planning a recording: which effects a protocol could reveal, before any data exist.
//!
//! The problem as written is solved once and read without noise at `samples` evenly
//! spaced recorded volumes (`synthetic_observed`, σ = 0): the recording a perfect
//! instrument would make of the nominal model. There the baseline fits exactly (θ_b as
//! written, every candidate at its null), so each candidate's detectable size follows
//! from its Jacobian columns at one forward solve (`detectability`), with the residual
//! variance known (s² = 1, the residuals being weighted by the σ given) and the gate's
//! mesh allowance λ from the two control meshes at θ_b (`discretisation`), as a diagnosis
//! of a real recording would have them:
//!   δ* = √(μ* / |(I − P_b) j|²),   P(χ'²_q(μ*) > c) = 0.8,   P(χ'²_q(λ) > c) = α/m.
//! A diagnosis reports the same δ* at its own refit; this one answers "which mesh, which
//! noise, which signals do I need to see a 10 % support?" without a recording.

use super::candidates::{self, Candidate, CandidateParam};
use super::discretisation::{discretisation_bias, Bias, ControlReport};
use super::fit::{FitError, FitProblem};
use super::{baseline_params, candidate_free, chosen_candidates, DiagnoseError};
use crate::inverse::compare::Noise;
use crate::inverse::synthetic::{nominal_model_curve, synthetic_observed, synthetic_views};
use crate::inverse::Recording;
use crate::problem::Problem;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// How to plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    /// Recorded samples, evenly spaced in recorded volume from V0 to V_end.
    pub samples: usize,
    /// The instrument's noise (σ_p in mmHg, σ_d in mm; per view with `views`).
    pub noise: Noise,
    /// Both fluoroscopic views recorded (AP and LAT) instead of their mean.
    pub views: bool,
    /// Family-wise level of the diagnosis that will be run.
    pub alpha: f64,
    /// Only these candidates (default: all that apply).
    pub candidates: Option<Vec<String>>,
    /// Include the mesh allowance (two control solves), as a diagnosis does by default.
    pub discretisation_control: bool,
}

/// One effect's visibility.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Visibility {
    pub effect: String,
    pub story: String,
    /// δ* per parameter with a null value (null in JSON: the baseline absorbs it).
    pub detectable_size: BTreeMap<String, f64>,
    /// The gate's mesh allowance for this candidate (0 without the controls).
    pub discretisation_lambda: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// `plan.json`.
#[allow(non_snake_case)] // unit suffixes are the JSON contract's
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    pub samples: usize,
    pub views: bool,
    /// Where the diameter is read, mm from the default section: the main section's
    /// offset, then the further sections' (`observation.extra_sections_mm`).
    pub sections_mm: Vec<f64>,
    pub noise_pressure_mmHg: f64,
    pub noise_diameter_mm: f64,
    pub alpha_family: f64,
    /// α/m over the candidates planned for.
    pub p_threshold: f64,
    /// The baseline's parameters at which the sizes hold.
    pub baseline: BTreeMap<String, f64>,
    pub effects: Vec<Visibility>,
    pub discretisation_controls: Vec<ControlReport>,
    pub forward_solves: usize,
    pub wall_s: f64,
    pub notes: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("{0}")]
    Diagnose(#[from] DiagnoseError),
    #[error("baseline: {0}")]
    Fit(#[from] FitError),
    #[error(
        "--samples {0}: expected at least 5 (the baseline and a candidate need residuals beyond their parameters)"
    )]
    Samples(usize),
    #[error("noise σ_p {0} mmHg, σ_d {1} mm: expected positive values")]
    Noise(f64, f64),
    #[error("the nominal model: {0}")]
    Nominal(String),
}

/// The recording a noiseless instrument would make of the problem as written.
pub fn noiseless_recording(problem: &Problem, samples: usize, views: bool) -> Result<Recording, PlanError> {
    let mc = nominal_model_curve(problem).map_err(|e| PlanError::Nominal(e.to_string()))?;
    let record = if views { synthetic_views } else { synthetic_observed };
    let mut rec = record(&mc, samples, 0.0, 0.0, 0, &problem.observation);
    rec.source = "noiseless nominal recording".into();
    Ok(rec)
}

/// Each applicable candidate's detectable size for the problem as written.
pub fn plan(problem: &Problem, options: &PlanOptions) -> Result<Plan, PlanError> {
    let clock = Instant::now();
    if options.samples < 5 {
        return Err(PlanError::Samples(options.samples));
    }
    let (sp, sd) = (options.noise.pressure_mmhg, options.noise.diameter_mm);
    if !(sp.is_finite() && sp > 0.0 && sd.is_finite() && sd > 0.0) {
        return Err(PlanError::Noise(sp, sd));
    }
    let library = candidates::all();
    let chosen = chosen_candidates(&library, problem, options.views, false, options.candidates.as_ref())?;
    let recording = noiseless_recording(problem, options.samples, options.views)?;
    let noise = options.noise;
    let base_free = baseline_params(problem, false)?;
    let mut base = FitProblem {
        problem,
        recording: &recording,
        noise,
        free: base_free.clone(),
        forward_solves: 0,
        warm: None,
    };
    let baseline = base.fit()?;
    let theta_b: Vec<f64> = baseline.params.iter().map(|p| p.value).collect();
    // The nominal solve that made the recording, then the baseline's.
    let mut forward_solves = 1 + base.forward_solves;
    let mut notes = Vec::new();
    let bias = if options.discretisation_control {
        match discretisation_bias(problem, &recording, noise, &base_free, &theta_b, &baseline) {
            Ok(b) => {
                forward_solves += b.as_ref().map_or(0, Bias::solves);
                notes.extend(b.as_ref().map_or_else(Vec::new, Bias::notes));
                b
            }
            Err(e) => {
                notes.push(format!("no discretisation control: {e}"));
                None
            }
        }
    } else {
        None
    };
    let threshold = options.alpha / chosen.len().max(1) as f64;
    let k_base = baseline.params.len();
    let columns: Vec<(Vec<CandidateParam>, Result<Jacobian, FitError>, usize)> = chosen
        .par_iter()
        .map(|candidate| {
            let cparams = candidate.params(problem);
            let mut free = candidate_free(&base_free, &baseline, &cparams);
            // At the null, where the noiseless recording is fitted exactly (a location
            // without a null stays at its start).
            for (f, c) in free[k_base..].iter_mut().zip(&cparams) {
                if c.null.is_finite() {
                    f.start = c.null;
                }
            }
            let theta: Vec<f64> = free.iter().map(|f| f.start).collect();
            let mut fp = FitProblem {
                problem,
                recording: &recording,
                noise,
                free,
                forward_solves: 0,
                warm: None,
            };
            let jacobian = fp.residuals_at(&theta).map(|(_, j)| j);
            (cparams, jacobian, fp.forward_solves)
        })
        .collect();
    let mut effects = Vec::new();
    for (candidate, (cparams, result, solves)) in chosen.iter().zip(columns) {
        forward_solves += solves;
        effects.push(visibility(
            *candidate,
            &cparams,
            result,
            k_base,
            threshold,
            bias.as_ref(),
        ));
    }
    Ok(Plan {
        samples: options.samples,
        views: options.views,
        sections_mm: std::iter::once(problem.observation.section_offset_mm)
            .chain(problem.observation.extra_sections_mm.iter().copied())
            .collect(),
        noise_pressure_mmHg: sp,
        noise_diameter_mm: sd,
        alpha_family: options.alpha,
        p_threshold: threshold,
        baseline: baseline.params.iter().map(|p| (p.path.clone(), p.value)).collect(),
        effects,
        discretisation_controls: bias.as_ref().map_or_else(Vec::new, Bias::reports),
        forward_solves,
        wall_s: clock.elapsed().as_secs_f64(),
        notes,
    })
}

/// A candidate refit's weighted Jacobian at the null (rows as the residuals).
type Jacobian = nalgebra::DMatrix<f64>;

/// δ* of every parameter of one candidate from its Jacobian at the null (s² = 1).
fn visibility(
    candidate: &dyn Candidate,
    cparams: &[CandidateParam],
    jacobian: Result<Jacobian, FitError>,
    k_base: usize,
    threshold: f64,
    bias: Option<&Bias>,
) -> Visibility {
    let mut v = Visibility {
        effect: candidate.id().into(),
        story: candidate.story().into(),
        detectable_size: BTreeMap::new(),
        discretisation_lambda: 0.0,
        error: None,
    };
    match jacobian {
        Ok(j) => {
            let lambda = bias.map_or(0.0, |b| b.lambda(&j, k_base, 1.0));
            v.discretisation_lambda = lambda;
            for (i, c) in cparams.iter().enumerate().filter(|(_, c)| c.null.is_finite()) {
                let size = super::detectability::detectable_size(
                    &j,
                    k_base,
                    k_base + i,
                    cparams.len(),
                    lambda,
                    threshold,
                    1.0,
                );
                v.detectable_size.insert(c.path.clone(), size);
            }
        }
        Err(e) => v.error = Some(e.to_string()),
    }
    v
}
