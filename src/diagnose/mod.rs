//! Diagnosis: why a recording does not fit the model, among a library of candidate
//! physics.
//!
//! 1. Fit the baseline (free: `site.wall.E` with a site, else `balloon.thickness`; plus
//!    `inflation.v0_ml` as a nuisance when asked) and locate its mismatch (`locate`).
//! 2. For every candidate that applies (`candidates`), refit baseline + candidate from
//!    the baseline's optimum (`fit`).
//! 3. Compare with the baseline, q = the candidate's number of parameters, n residuals:
//!    - ΔAIC = AIC_c − AIC_b, AIC = n ln(χ²/n) + 2k (Gaussian, common scale unknown);
//!    - likelihood ratio Λ = (χ²_b − χ²_c)/s²_c with s²_c = χ²_c/(n − k_c): the F form,
//!      robust to a misestimated σ and to a scale error common to all residuals, tested
//!      against χ²_q at α/m (Bonferroni over the m candidates tried: family-wise α);
//!      — and not against the central χ²_q but the noncentral χ²_q(λ), where λ is the
//!      LR that the fit mesh's own discretisation error e(V) alone would give the
//!      candidate (the part of e/σ in the candidate's Jacobian column orthogonal to the
//!      baseline's, over s²_c); e(V) = (y_h − y_c) r²/(r² − 1) from the baseline optimum
//!      solved on the fit mesh h and on two finer control meshes c = h/r, r = 1.5 and
//!      4/3, and λ the larger of the two (`discretisation`: where the mesh is not in its
//!      asymptotic range the two estimates differ, and the larger allowance keeps a mesh
//!      error from being named); where a balloon is modelled, also the larger of two
//!      jittered meshes' e = y_h − y_f (the balloon's meridian one element finer and
//!      one coarser per segment, at the fit's resolution: an error that scatters with
//!      where the nodes fall, which no control sees). Without it a mesh coarser than the truth's names `v0`
//!      on clean data (notes/diagnosis.md); a coarser control overestimated the error
//!      fourfold (pre-asymptotic coarse meshes), so the controls are finer;
//!    - the candidate's 95 % interval must exclude its null value;
//!    - whether its refit leaves residuals consistent with the noise (`locate`).
//! 4. Verdict: the best ΔAIC among candidates that pass both the gate and the interval
//!    check, else "none". Equivalent: other passing candidates within `EQUIVALENT_AIC` of
//!    it; for each, where their fitted predictions differ most relative to the noise
//!    (the measurement that would separate them).
//! 5. What the recording could not have seen: per candidate parameter, the distance δ*
//!    from its null at which the gate above would name it with 80 % probability,
//!    δ* = s √(μ*/|(I − P_b) j|²) (`detectability`); `plan` gives the same before any
//!    recording.

pub mod candidates;
pub mod detectability;
pub mod discretisation;
pub mod fit;
pub mod locate;
pub mod plan;
pub mod report;
pub mod stats;

use crate::inverse::compare::Noise;
use crate::inverse::Recording;
use crate::problem::Problem;
use candidates::Candidate;
use discretisation::{discretisation_bias, Bias, ControlReport};
use fit::{recorded, signals_of, Fit, FitError, FitProblem, FreeParam};
use locate::{locate, Mismatch, Signal};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// Family-wise false-alarm level of the verdict.
pub const DEFAULT_ALPHA: f64 = 0.05;
/// Two candidates whose ΔAIC differ by less than this explain the data equally well
/// (Burnham & Anderson's rule of thumb for "substantial support").
pub const EQUIVALENT_AIC: f64 = 2.0;

#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    #[error("baseline fit: {0}")]
    Baseline(#[from] FitError),
    #[error("baseline parameter `{path}`: {message}")]
    BaselineParam { path: String, message: String },
    #[error("--candidate {0}: unknown effect; known: {1}")]
    UnknownCandidate(String, String),
    #[error(transparent)]
    Recording(#[from] crate::inverse::recording::RecordingError),
}

/// How to run a diagnosis.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnoseOptions {
    /// Free `inflation.v0_ml` in the baseline (then the `v0` candidate is not tried).
    pub v0_nuisance: bool,
    /// Noise levels (default: estimated from the recording).
    pub noise: Option<Noise>,
    /// Family-wise level of the verdict.
    pub alpha: f64,
    /// Only these candidates (default: all that apply).
    pub candidates: Option<Vec<String>>,
    /// Estimate the fit mesh's discretisation error on a finer control mesh and test
    /// against it (off only when the recording comes from the fit mesh itself).
    pub discretisation_control: bool,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            v0_nuisance: false,
            noise: None,
            alpha: DEFAULT_ALPHA,
            candidates: None,
            discretisation_control: true,
        }
    }
}

/// Parameters and statistics of one fit (JSON).
#[allow(non_snake_case)] // unit suffixes are the JSON contract's
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitSummary {
    pub params: BTreeMap<String, f64>,
    pub intervals95: BTreeMap<String, [f64; 2]>,
    pub chi2: f64,
    pub n_residuals: usize,
    pub aic: f64,
    pub err_p_mmHg: f64,
    pub err_d_mm: f64,
    pub forward_solves: usize,
    pub mismatch: Mismatch,
}

impl FitSummary {
    fn new(fit: &Fit) -> FitSummary {
        FitSummary {
            params: fit.params.iter().map(|p| (p.path.clone(), p.value)).collect(),
            intervals95: fit
                .params
                .iter()
                .map(|p| (p.path.clone(), [p.lower95, p.upper95]))
                .collect(),
            chi2: fit.chi2,
            n_residuals: fit.n,
            aic: fit.aic(),
            err_p_mmHg: fit.err_p_mmhg,
            err_d_mm: fit.err_d_mm,
            forward_solves: fit.forward_solves,
            mismatch: locate(&fit.residuals),
        }
    }
}

/// One candidate's refit and its comparison with the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hypothesis {
    pub effect: String,
    pub story: String,
    /// The candidate's own parameters at the refit (the baseline's refit values are in
    /// `fit.params`).
    pub params: BTreeMap<String, f64>,
    pub intervals95: BTreeMap<String, [f64; 2]>,
    pub delta_aic: f64,
    pub lr_statistic: f64,
    /// Noncentrality: the LR the fit mesh's discretisation error alone would give (the
    /// largest of the controls' and jittered meshes', `discretisation`).
    pub discretisation_lambda: f64,
    /// Each mesh's λ (controls, then jitters), in the order of
    /// `Diagnosis::discretisation_controls`.
    pub discretisation_lambdas: Vec<f64>,
    pub p_value: f64,
    /// α/m: the Bonferroni level the p-value must beat.
    pub p_threshold: f64,
    pub significant: bool,
    /// Every candidate parameter's 95 % interval excludes its null value (one parameter:
    /// its profile-likelihood interval, LR > χ²₁(0.95); several: each Wald interval).
    pub away_from_null: bool,
    /// Every candidate parameter is on the side of its null where the effect exists
    /// (`Candidate::physical`; a negative line compliance is not).
    pub physical: bool,
    /// The refit's residuals are consistent with the noise.
    pub removes_mismatch: bool,
    pub passes: bool,
    /// Per candidate parameter with a null value: the distance from the null at which
    /// the gate would name this effect with 80 % probability (`detectability`; linearised
    /// at the refit, in the parameter's unit; null in JSON when the baseline absorbs it).
    pub detectable_size: BTreeMap<String, f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitSummary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Where two equivalent explanations differ most.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Separation {
    pub effects: [String; 2],
    pub signal: Signal,
    pub volume_ml: f64,
    pub difference: f64,
    pub difference_sigma: f64,
    pub recorded: bool,
    pub advice: String,
}

/// `diagnosis.json`.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    pub verdict: String,
    pub equivalent: Vec<String>,
    pub hypotheses: Vec<Hypothesis>,
    pub baseline: FitSummary,
    pub separation: Vec<Separation>,
    pub alpha_family: f64,
    pub candidates_tried: usize,
    pub noise_pressure_mmHg: f64,
    pub noise_diameter_mm: f64,
    /// RMS of the estimated discretisation error over σ (pressure, diameter), if known:
    /// the largest of the meshes' (controls and jitters).
    pub discretisation_rms_sigma: Option<[f64; 2]>,
    /// Each control or jittered mesh that solved: its kind, ratio and RMS.
    pub discretisation_controls: Vec<ControlReport>,
    /// cos ∠(e₁, e₂) and |e₂|/|e₁| of the two controls' estimates (`discretisation`).
    pub discretisation_agreement: Option<[f64; 2]>,
    pub recording: String,
    pub forward_solves: usize,
    pub wall_s: f64,
    pub notes: Vec<String>,
    /// The fits themselves (residual plots).
    #[serde(skip)]
    pub fits: Vec<(String, Fit)>,
}

fn numeric(problem: &Problem, path: &str) -> Result<f64, DiagnoseError> {
    problem
        .params()
        .into_iter()
        .find(|e| e.path == path)
        .and_then(|e| e.value.parse().ok())
        .ok_or_else(|| DiagnoseError::BaselineParam {
            path: path.into(),
            message: "not a numeric parameter of this problem".into(),
        })
}

/// The baseline's free parameters for a problem.
pub fn baseline_params(problem: &Problem, v0_nuisance: bool) -> Result<Vec<FreeParam>, DiagnoseError> {
    let path = if problem.site.is_some() {
        "site.wall.E"
    } else {
        "balloon.thickness"
    };
    let value = numeric(problem, path)?;
    if value.is_nan() || value <= 0.0 {
        return Err(DiagnoseError::BaselineParam {
            path: path.into(),
            message: format!("{value} must be positive"),
        });
    }
    let mut free = vec![FreeParam {
        path: path.into(),
        start: value,
        lower: value / 20.0,
        upper: value * 20.0,
        log: true,
    }];
    if v0_nuisance {
        let v0 = problem.inflation.v0_ml;
        free.push(FreeParam {
            path: candidates::V0_PATH.into(),
            start: v0,
            lower: v0 - 6.0,
            upper: v0 + 6.0,
            log: false,
        });
    }
    Ok(free)
}

/// Run the diagnosis of `recording` against `problem`.
pub fn diagnose(
    problem: &Problem,
    recording: &Recording,
    options: &DiagnoseOptions,
) -> Result<Diagnosis, DiagnoseError> {
    recording.check_sections(problem.observation.extra_sections_mm.len())?;
    let clock = Instant::now();
    let noise = options.noise.unwrap_or_else(|| {
        if recording.has_views() {
            Noise::estimate_views(recording)
        } else {
            Noise::estimate(recording)
        }
    });
    let library = candidates::all();
    let chosen = chosen_candidates(
        &library,
        problem,
        recording.has_views(),
        options.v0_nuisance,
        options.candidates.as_ref(),
    )?;
    let base_free = baseline_params(problem, options.v0_nuisance)?;
    let mut base_problem = FitProblem {
        problem,
        recording,
        noise,
        free: base_free.clone(),
        forward_solves: 0,
        warm: None,
    };
    let baseline = base_problem.fit()?;
    let mut forward_solves = baseline.forward_solves;
    let mut notes = Vec::new();
    let theta_b: Vec<f64> = baseline.params.iter().map(|p| p.value).collect();
    let bias = match options
        .discretisation_control
        .then(|| discretisation_bias(problem, recording, noise, &base_free, &theta_b, &baseline))
        .transpose()
    {
        Ok(b) => {
            let b = b.flatten();
            forward_solves += b.as_ref().map_or(0, Bias::solves);
            notes.extend(b.as_ref().map_or_else(Vec::new, Bias::notes));
            b
        }
        Err(e) => {
            notes.push(format!("no discretisation control: {e}"));
            None
        }
    };
    if let Some(only) = &options.candidates {
        for c in library.iter().filter(|c| c.needs_views() && !recording.has_views()) {
            if only.iter().any(|x| x == c.id()) {
                notes.push(format!(
                    "`{}` was not tried: it needs a recording with both views (diameter_ap_mm and diameter_lat_mm on every sample with a diameter)",
                    c.id()
                ));
            }
        }
    }
    let m = chosen.len().max(1);
    let threshold = options.alpha / m as f64;
    let mut hypotheses = Vec::new();
    let mut fits = vec![("baseline".to_string(), baseline.clone())];
    // The refits are independent (each from the baseline's optimum and its last
    // converged states, some candidates from more than one start): run them in
    // parallel, judge them in the library's order.
    let warm = base_problem.warm.clone();
    let jobs: Vec<(usize, Vec<candidates::CandidateParam>)> = chosen
        .iter()
        .enumerate()
        .flat_map(|(i, candidate)| {
            let own = candidate.params(problem);
            let others: Vec<Vec<candidates::CandidateParam>> = candidate
                .other_starts(problem)
                .into_iter()
                .map(|starts| {
                    own.iter()
                        .zip(starts)
                        .map(|(c, start)| candidates::CandidateParam { start, ..c.clone() })
                        .collect()
                })
                .collect();
            std::iter::once(own).chain(others).map(move |c| (i, c))
        })
        .collect();
    let fitted: Vec<(usize, Result<Fit, FitError>, usize)> = jobs
        .par_iter()
        .map(|(i, cparams)| {
            let mut fp = FitProblem {
                problem,
                recording,
                noise,
                free: candidate_free(&base_free, &baseline, cparams),
                forward_solves: 0,
                warm: warm.clone(),
            };
            let result = fp.fit();
            (*i, result, fp.forward_solves)
        })
        .collect();
    let refits = best_per_candidate(fitted)
        .into_iter()
        .enumerate()
        .map(|(i, (result, solves))| (chosen[i].params(problem), result, solves));
    for (candidate, (cparams, result, solves)) in chosen.iter().zip(refits) {
        forward_solves += solves;
        let hypothesis = match result {
            Ok(fit) => {
                let h = judge(*candidate, &cparams, &baseline, &fit, threshold, bias.as_ref());
                fits.push((candidate.id().to_string(), fit));
                h
            }
            Err(e) => Hypothesis {
                effect: candidate.id().into(),
                story: candidate.story().into(),
                params: BTreeMap::new(),
                intervals95: BTreeMap::new(),
                delta_aic: f64::NAN,
                lr_statistic: f64::NAN,
                discretisation_lambda: f64::NAN,
                discretisation_lambdas: Vec::new(),
                p_value: f64::NAN,
                p_threshold: threshold,
                significant: false,
                away_from_null: false,
                physical: false,
                removes_mismatch: false,
                passes: false,
                detectable_size: BTreeMap::new(),
                fit: None,
                error: Some(e.to_string()),
            },
        };
        hypotheses.push(hypothesis);
    }
    // Best first; failed fits last.
    hypotheses.sort_by(|a, b| {
        let key = |h: &Hypothesis| {
            if h.delta_aic.is_finite() {
                h.delta_aic
            } else {
                f64::INFINITY
            }
        };
        key(a).total_cmp(&key(b))
    });
    let verdict = hypotheses.iter().find(|h| h.passes);
    let equivalent: Vec<String> = match verdict {
        Some(v) => hypotheses
            .iter()
            .filter(|h| h.passes && h.effect != v.effect && h.delta_aic - v.delta_aic < EQUIVALENT_AIC)
            .map(|h| h.effect.clone())
            .collect(),
        None => Vec::new(),
    };
    let fit_of = |id: &str| fits.iter().find(|(k, _)| k == id).map(|(_, f)| f);
    let mut separation = Vec::new();
    if let Some(v) = verdict {
        for other in &equivalent {
            if let (Some(a), Some(b)) = (fit_of(&v.effect), fit_of(other)) {
                separation.extend(separate([&v.effect, other], a, b, noise, recording));
            }
        }
    }
    let base_summary = FitSummary::new(&baseline);
    if base_summary.mismatch.present && verdict.is_none() {
        notes.push(
            "the baseline's residuals are more than noise but no candidate passes the gate: an effect outside the library, or a combination".into(),
        );
    }
    if let Some(v) = verdict {
        if !v.removes_mismatch {
            notes.push(format!(
                "`{}` is the best explanation tried, but its refit still leaves residuals beyond the noise",
                v.effect
            ));
        }
    }
    Ok(Diagnosis {
        verdict: verdict.map_or("none".into(), |v| v.effect.clone()),
        equivalent,
        hypotheses,
        baseline: base_summary,
        separation,
        alpha_family: options.alpha,
        candidates_tried: chosen.len(),
        noise_pressure_mmHg: noise.pressure_mmhg,
        noise_diameter_mm: noise.diameter_mm,
        discretisation_rms_sigma: bias.as_ref().map(Bias::rms_sigma),
        discretisation_controls: bias.as_ref().map_or_else(Vec::new, Bias::reports),
        discretisation_agreement: bias.as_ref().and_then(Bias::agreement),
        recording: recording.source.clone(),
        forward_solves,
        wall_s: clock.elapsed().as_secs_f64(),
        notes,
        fits,
    })
}

/// Per candidate, the refit with the smallest χ² among its starts (else the first
/// start's error), and the forward solves of all of them; `fitted` in job order, each
/// candidate's own start first.
fn best_per_candidate(fitted: Vec<(usize, Result<Fit, FitError>, usize)>) -> Vec<(Result<Fit, FitError>, usize)> {
    let mut best: Vec<(Result<Fit, FitError>, usize)> = Vec::new();
    for (i, result, solves) in fitted {
        match best.get_mut(i) {
            None => best.push((result, solves)),
            Some((kept, total)) => {
                *total += solves;
                let better = match (&*kept, &result) {
                    (Ok(a), Ok(b)) => b.chi2 < a.chi2,
                    (Err(_), Ok(_)) => true,
                    _ => false,
                };
                if better {
                    *kept = result;
                }
            }
        }
    }
    best
}

/// The candidates a diagnosis (or a plan) tries: those that apply to the problem and the
/// recorded signals, without `v0` when V0 is a nuisance of the baseline, restricted to
/// `only` when given (an unknown id there is bad input).
fn chosen_candidates<'a>(
    library: &'a [Box<dyn Candidate>],
    problem: &Problem,
    has_views: bool,
    v0_nuisance: bool,
    only: Option<&Vec<String>>,
) -> Result<Vec<&'a dyn Candidate>, DiagnoseError> {
    for id in only.into_iter().flatten() {
        if !library.iter().any(|c| c.id() == id) {
            let known: Vec<&str> = library.iter().map(|c| c.id()).collect();
            return Err(DiagnoseError::UnknownCandidate(id.clone(), known.join(", ")));
        }
    }
    Ok(library
        .iter()
        .map(|c| c.as_ref())
        .filter(|c| c.applies_to(problem))
        .filter(|c| !c.needs_views() || has_views)
        .filter(|c| !(v0_nuisance && c.id() == "v0"))
        .filter(|c| only.is_none_or(|o| o.iter().any(|x| x == c.id())))
        .collect())
}

fn judge(
    candidate: &dyn Candidate,
    cparams: &[candidates::CandidateParam],
    baseline: &Fit,
    fit: &Fit,
    threshold: f64,
    bias: Option<&Bias>,
) -> Hypothesis {
    let q = cparams.len();
    let lr = ((baseline.chi2 - fit.chi2) / fit.s2()).max(0.0);
    // The candidate's own fitted values, each with its parameter's null and box.
    let own: Vec<(&fit::FittedValue, &candidates::CandidateParam)> = fit
        .params
        .iter()
        .filter_map(|p| cparams.iter().find(|c| c.path == p.path).map(|c| (p, c)))
        .collect();
    let lambdas = bias.map_or_else(Vec::new, |b| {
        b.lambdas(&held_locations_zeroed(fit, &own), baseline.params.len(), fit.s2())
    });
    let lambda = discretisation::largest(&lambdas);
    let p_value = stats::noncentral_chi2_sf(lr, q, lambda);
    let away = away_from_null(&own, lr);
    let physical = own.iter().all(|(p, c)| candidate.physical(c, p.value));
    let k_base = baseline.params.len();
    let detectable_size = fit
        .params
        .iter()
        .enumerate()
        .filter_map(|(col, p)| cparams.iter().find(|c| c.path == p.path).map(|c| (col, c)))
        .filter(|(_, c)| c.null.is_finite())
        .map(|(col, c)| {
            let size = detectability::detectable_size(&fit.jacobian, k_base, col, q, lambda, threshold, fit.s2());
            (c.path.clone(), size)
        })
        .collect();
    let summary = FitSummary::new(fit);
    let significant = p_value < threshold;
    Hypothesis {
        effect: candidate.id().into(),
        story: candidate.story_of(&own.iter().map(|(p, _)| (p.path.as_str(), p.value)).collect::<Vec<_>>()),
        params: own.iter().map(|(p, _)| (p.path.clone(), p.value)).collect(),
        intervals95: own
            .iter()
            .map(|(p, _)| (p.path.clone(), [p.lower95, p.upper95]))
            .collect(),
        delta_aic: fit.aic() - baseline.aic(),
        lr_statistic: lr,
        discretisation_lambda: lambda,
        discretisation_lambdas: lambdas,
        p_value,
        p_threshold: threshold,
        significant,
        away_from_null: away,
        physical,
        removes_mismatch: !summary.mismatch.present,
        passes: significant && away && physical,
        detectable_size,
        fit: Some(summary),
        error: None,
    }
}

/// The refit's Jacobian with the columns of location parameters (no null) held at a
/// bound set to zero: a band centre stopped at the symmetric section, where
/// ∂/∂z_c = 0, has a column of difference round-off, which must not take part of the
/// mesh error's allowance; the fit holds it fixed there (as its covariance does).
fn held_locations_zeroed(
    fit: &Fit,
    own: &[(&fit::FittedValue, &candidates::CandidateParam)],
) -> nalgebra::DMatrix<f64> {
    let mut j = fit.jacobian.clone();
    for (col, p) in fit.params.iter().enumerate() {
        let held = own
            .iter()
            .any(|(q, c)| q.path == p.path && c.null.is_nan() && q.at_bound);
        if held {
            j.column_mut(col).fill(0.0);
        }
    }
    j
}

/// Whether every candidate parameter lies away from its null beyond its 95 % interval.
/// A value stuck at its box has no trustworthy interval. Several parameters: each one's
/// linearised (Wald) interval must exclude its null. One parameter: the
/// profile-likelihood interval, which excludes the null exactly when the likelihood
/// ratio against the baseline (the profile at the null) exceeds χ²₁(0.95) = 3.84;
/// the Wald interval is its linearisation at the refit, and where the response bends
/// between the null and the refit the two part (the balloon-in-tube's pre-stretch
/// λ = 1.3: LR 30.2, p 1e-5, Wald interval 0.90 … 1.79; notes/decisions.md, "Away from
/// the null by the likelihood").
fn away_from_null(own: &[(&fit::FittedValue, &candidates::CandidateParam)], lr: f64) -> bool {
    let wald = |p: &fit::FittedValue, c: &candidates::CandidateParam| p.lower95 > c.null || p.upper95 < c.null;
    // A location (a band's centre, no null) is not tested: at the null of the others it
    // means nothing, so the LR against the baseline is the profile likelihood of those.
    let tested: Vec<_> = own.iter().filter(|(_, c)| !c.null.is_nan()).collect();
    match tested.as_slice() {
        [(p, c)] => !p.at_bound && (stats::chi2_sf(lr, 1) < 0.05 || wald(p, c)),
        _ => tested.iter().all(|(p, c)| !p.at_bound && wald(p, c)),
    }
}

/// A candidate's free parameters: the baseline's, starting at its optimum, then the
/// candidate's own.
fn candidate_free(base_free: &[FreeParam], baseline: &Fit, cparams: &[candidates::CandidateParam]) -> Vec<FreeParam> {
    let mut free: Vec<FreeParam> = base_free
        .iter()
        .zip(&baseline.params)
        .map(|(p, v)| FreeParam {
            start: v.value,
            ..p.clone()
        })
        .collect();
    free.extend(cparams.iter().map(|c| FreeParam {
        path: c.path.clone(),
        start: c.start,
        lower: c.lower,
        upper: c.upper,
        log: false,
    }));
    free
}

/// Per signal, the recorded volume where two fits' predictions differ most, relative to
/// the noise; also at the further sections the problem places and the recording lacks,
/// whose reading the advice can then ask for.
fn separate(effects: [&String; 2], a: &Fit, b: &Fit, noise: Noise, rec: &Recording) -> Vec<Separation> {
    let mut out = Vec::new();
    let placed = a.predictions.first().map_or(0, |p| p.extra_sections_mm.len());
    let mut signals = signals_of(rec);
    signals.extend((rec.extra_sections()..placed).map(Signal::Section));
    for signal in signals {
        let sigma = signal.sigma(noise);
        let recorded = rec.samples.iter().any(|s| recorded(s, signal).is_some());
        let best = a
            .predictions
            .iter()
            .zip(&b.predictions)
            .map(|(x, y)| (x.volume_ml, x.value(signal) - y.value(signal)))
            .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()));
        if let Some((v, d)) = best {
            let z = d.abs() / sigma;
            let advice = if z >= 3.0 && !recorded {
                let placed_at = match signal {
                    Signal::Section(k) => format!(", observation.extra_sections_mm[{k}]"),
                    _ => String::new(),
                };
                format!(
                    "record the {}{placed_at} (they differ by {:.2} {} at {v:.2} ml, {z:.1} σ per sample)",
                    signal.name(),
                    d.abs(),
                    signal.unit()
                )
            } else if z >= 3.0 {
                format!(
                    "the {} near {v:.2} ml separates them ({:.2} {}, {z:.1} σ per sample); more samples there or a lower-noise {} would decide",
                    signal.name(),
                    d.abs(),
                    signal.unit(),
                    signal.name()
                )
            } else {
                format!(
                    "the {} cannot separate them in this volume range (at most {:.2} σ per sample)",
                    signal.name(),
                    z
                )
            };
            out.push(Separation {
                effects: [effects[0].clone(), effects[1].clone()],
                signal,
                volume_ml: v,
                difference: d,
                difference_sigma: z,
                recorded,
                advice,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(lower95: f64, upper95: f64, at_bound: bool) -> fit::FittedValue {
        fit::FittedValue {
            path: "site.prestretch".into(),
            value: 0.5 * (lower95 + upper95),
            lower95,
            upper95,
            at_bound,
        }
    }

    fn param(null: f64) -> candidates::CandidateParam {
        candidates::CandidateParam {
            path: "site.prestretch".into(),
            start: null,
            null,
            lower: 0.5,
            upper: 2.0,
        }
    }

    /// Source: the profile-likelihood interval of one parameter. Goal: one parameter is
    /// away from its null when its LR against the baseline exceeds χ²₁(0.95) = 3.841,
    /// whatever its linearised interval says; several parameters need each Wald interval
    /// to exclude its null; a value at its box never is. Set-up: the pre-stretch numbers
    /// of the balloon-in-tube rec_07 (interval 0.90 … 1.79 around 1.35, LR 30.2), LR 3.80
    /// and 3.88 on either side of the quantile. Expected: exactly those verdicts.
    #[test]
    fn one_parameter_is_away_from_its_null_by_the_likelihood_ratio() {
        let (wide, c) = (value(0.8988, 1.7933, false), param(1.0));
        assert!(away_from_null(&[(&wide, &c)], 30.2));
        assert!(away_from_null(&[(&wide, &c)], 3.88));
        assert!(!away_from_null(&[(&wide, &c)], 3.80));
        let stuck = value(0.8988, 1.7933, true);
        assert!(!away_from_null(&[(&stuck, &c)], 30.2));
        let narrow = value(1.05, 1.2, false);
        assert!(
            away_from_null(&[(&narrow, &c)], 0.0),
            "a Wald interval off the null stays away"
        );
        // Two parameters: Wald per parameter, the LR does not speak for each.
        assert!(!away_from_null(&[(&wide, &c), (&narrow, &c)], 30.2));
        assert!(away_from_null(&[(&narrow, &c), (&narrow, &c)], 0.0));
    }

    /// Source: the band candidate (a factor with null 0, a centre with none). Goal: a
    /// location is not tested against a null, even held at its bound (a band fitted to the
    /// symmetric section), so the factor alone decides by the LR rule of one parameter.
    /// Set-up: the factor's wide interval of the test above, the centre at its bound with
    /// no interval (NaN). Expected: away at LR 30.2, not at 3.80, not with the factor at
    /// its own bound.
    #[test]
    fn a_location_parameter_is_not_tested_against_a_null() {
        let (wide, c) = (value(0.8988, 1.7933, false), param(1.0));
        let centre = value(f64::NAN, f64::NAN, true);
        let location = param(f64::NAN);
        assert!(away_from_null(&[(&wide, &c), (&centre, &location)], 30.2));
        assert!(!away_from_null(&[(&wide, &c), (&centre, &location)], 3.80));
        let stuck = value(0.8988, 1.7933, true);
        assert!(!away_from_null(&[(&stuck, &c), (&centre, &location)], 30.2));
    }

    /// Source: the separation advice. Goal: a further section the problem places but the
    /// recording lacks is where the advice asks for a reading, when the two fits differ
    /// there beyond 3 σ per sample. Set-up: two fits with equal pressures and centre
    /// diameters that differ by 1 mm at section 2 at one volume (σ_d 0.2 mm: 5 σ); a
    /// recording of pressure and the centre only. Expected: pressure and diameter say they
    /// cannot separate; section 2 is not recorded, at 5 σ, and its advice names its path.
    #[test]
    fn the_advice_asks_for_a_placed_section_the_recording_lacks() {
        let prediction = |v: f64, d2: f64| fit::Prediction {
            volume_ml: v,
            pressure_mmhg: 10.0 * v,
            diameter_mm: 40.0,
            diameter_ap_mm: 40.0,
            diameter_lat_mm: 40.0,
            extra_sections_mm: vec![d2],
        };
        let fit_with = |d2_at_72: f64| Fit {
            params: Vec::new(),
            chi2: 0.0,
            n: 3,
            residuals: Vec::new(),
            predictions: vec![
                prediction(70.0, 25.0),
                prediction(72.0, d2_at_72),
                prediction(74.0, 27.0),
            ],
            err_p_mmhg: 0.0,
            err_d_mm: 0.0,
            forward_solves: 0,
            iterations: 0,
            jacobian: nalgebra::DMatrix::zeros(0, 0),
        };
        let (a, b) = (fit_with(26.0), fit_with(27.0));
        let sample = |v: f64| crate::inverse::Sample {
            time_s: v,
            volume_ml: v,
            pressure_mmhg: 10.0 * v,
            diameter_mm: Some(40.0),
            diameter_ap_mm: None,
            diameter_lat_mm: None,
            extra_diameters_mm: Vec::new(),
        };
        let rec = Recording {
            source: "r.csv".into(),
            samples: vec![sample(70.0), sample(72.0), sample(74.0)],
        };
        let noise = Noise {
            pressure_mmhg: 1.0,
            diameter_mm: 0.2,
        };
        let (x, y) = ("support".to_string(), "stiffening".to_string());
        let found = separate([&x, &y], &a, &b, noise, &rec);
        let signals: Vec<Signal> = found.iter().map(|s| s.signal).collect();
        assert_eq!(signals, [Signal::Pressure, Signal::Diameter, Signal::Section(0)]);
        assert!(
            found[..2]
                .iter()
                .all(|s| s.recorded && s.advice.contains("cannot separate")),
            "{found:#?}"
        );
        let section = &found[2];
        assert!(
            !section.recorded && (section.difference_sigma - 5.0).abs() < 1e-9,
            "{section:#?}"
        );
        assert_eq!(section.volume_ml, 72.0);
        assert!(
            section
                .advice
                .contains("record the diameter at section 2, observation.extra_sections_mm[0]"),
            "{}",
            section.advice
        );
    }
}
