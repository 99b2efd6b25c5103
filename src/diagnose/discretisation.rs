//! The gate's allowance for the fit mesh's discretisation error, from two control meshes.
//!
//! At the baseline optimum θ̂ the model is solved on two control meshes c_i = h/r_i,
//! r₁ = 1.5 and r₂ = 4/3, and each gives a Richardson estimate of the fit mesh's error at
//! every recorded sample, weighted like the residuals:
//!   e_i = (y_h − y_{c_i}) r_i²/(r_i² − 1) / σ.
//! A candidate's likelihood ratio under that error alone (no noise) is its projected gain
//!   λ_i = (|P_full e_i|² − |P_base e_i|²) / s²_c,
//! P the projections on the refit's and on the baseline's Jacobian columns, and the gate
//! tests the candidate's LR against the noncentral χ²_q(λ) with λ = max_i λ_i.
//!
//! Why two, and why the larger: in the asymptotic range both controls estimate the same
//! vector (e₁ = e₂, so λ₁ = λ₂, and the second solve only confirms it). Where the
//! convergence is not monotone they differ, and neither is the fit mesh's error. The folded
//! balloon on test 3 is such a case (notes/diagnosis.md, "Two controls"): its seated volume
//! scatters by ±0.13 ml with the element length, the end pressure moves +0.15 mmHg from
//! the fit mesh to the one refined by 1.25 and −0.46 to the one refined by 1.5, and a
//! single r = 1.5 control allowed the v0 candidate 0.33 σ² of χ² where the r = 1.25
//! truth's own mesh difference gives 10.9 σ²: a clean recording was named `v0`. A diagnosis that names a mesh error as physics is worse than one that
//! misses a small effect, so the gate takes the larger allowance; the two estimates'
//! agreement (cosine and length ratio) is reported so that a user sees when the mesh is
//! not in its asymptotic range.
//!
//! Jittered meshes, where a balloon is modelled: the fit's own resolution with the
//! balloon's meridian element length times a finer and a coarser factor f (n_around and
//! the site kept),
//!   e_f = (y_h − y_f) / σ,
//! unscaled, enter the same maximum. A control cannot see an error that scatters with
//! where the nodes fall rather than converging: the folded balloon's seated volume on
//! test 3 scatters by ±0.13 ml over element lengths within 15 % of the fit's, with no
//! trend (notes/diagnosis.md, "Two controls"), and with two diameter sections the clean
//! recording was named `v0` again at the controls' λ 1.26. The factors are the nearest to
//! 1 at which every segment of the profile gains (loses) an element: with n_i = ⌈L_i/ℓ⌉,
//!   f_finer < min_i L_i/(n_i ℓ),   f_coarser ≥ max_i L_i/((n_i − 1) ℓ),
//! so each jitter is a neighbouring mesh of every segment, not a rescaling that leaves a
//! segment's count as it was (× 1.1 left test 3's cones at 7 elements and moved its curve
//! by 0.04 σ), clamped to [0.8, 1.25] (a segment of one or two elements would otherwise
//! make the whole mesh twice as fine or coarse). In the asymptotic range y_h − y_f ≈
//! (1 − f^p) C h^p is a small part of the error, so the jitter leaves the gate to the
//! controls; outside it, e_f samples the scatter. Unscaled, a difference of two meshes'
//! draws is √2 times one draw's on average: the conservative side, and what a recording
//! made on another mesh meets.

use super::fit::{recorded, signals_of, Fit, FitError, FitProblem, FreeParam, Prediction};
use crate::inverse::compare::Noise;
use crate::inverse::discretisation::{control_problem, ControlError, CONTROL_RATIO, FALLBACK_RATIO};
use crate::inverse::Recording;
use crate::mesh::balloon::{segment_elements, segment_lengths};
use crate::problem::Cavity;
use crate::problem::Problem;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

/// The control meshes' refinement ratios, in the order they are reported.
pub const CONTROL_RATIOS: [f64; 2] = [CONTROL_RATIO, FALLBACK_RATIO];
/// The range the jittered meshes' factors are clamped to (module doc).
pub const JITTER_RANGE: [f64; 2] = [0.8, 1.25];
/// Relative margin past a count's edge, so that rounding cannot leave a segment's count
/// unchanged.
const JITTER_MARGIN: f64 = 1e-3;

/// The finer and the coarser factor on `element_length` at which every segment of
/// `profile` gains and loses an element (module doc); the coarser only where every
/// segment has two elements or more. Clamped to `JITTER_RANGE`.
pub fn jitter_factors(profile: &[[f64; 2]], element_length: f64) -> Vec<f64> {
    let lengths = segment_lengths(profile);
    let counts: Vec<f64> = lengths
        .iter()
        .map(|&l| segment_elements(l, element_length) as f64)
        .collect();
    let ratio = |l: f64, n: f64| l / (n * element_length);
    let finer = lengths
        .iter()
        .zip(&counts)
        .map(|(&l, &n)| ratio(l, n))
        .fold(f64::INFINITY, f64::min);
    let mut factors = vec![(finer * (1.0 - JITTER_MARGIN)).max(JITTER_RANGE[0])];
    if counts.iter().all(|&n| n >= 2.0) {
        let coarser = lengths
            .iter()
            .zip(&counts)
            .map(|(&l, &n)| ratio(l, n - 1.0))
            .fold(0.0, f64::max);
        factors.push((coarser * (1.0 + JITTER_MARGIN)).min(JITTER_RANGE[1]));
    }
    factors
}

/// Two estimates agree when the angle between them is below ~25° and their lengths are
/// within a factor 1.5: then both describe the same error to within what one more
/// refinement would tell (a Richardson estimate off by its next-order term).
const AGREEING_COSINE: f64 = 0.9;
const AGREEING_LENGTH_RATIO: f64 = 1.5;

/// A mesh beside the fit's: refined by a ratio (a Richardson control) or at the fit's
/// resolution with the balloon's element length times a factor (a jitter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeshVariant {
    Refined(f64),
    Jittered(f64),
}

impl MeshVariant {
    /// The factor on y_h − y_variant that makes it an estimate of the fit mesh's error:
    /// Richardson's r²/(r² − 1) for a control, 1 for a jitter (module doc).
    fn scale(self) -> f64 {
        match self {
            Self::Refined(r) => r * r / (r * r - 1.0),
            Self::Jittered(_) => 1.0,
        }
    }

    /// The variant's problem, or why there is none.
    fn problem(self, problem: &Problem) -> Result<Problem, ControlError> {
        match self {
            Self::Refined(r) => control_problem(problem, r).map(|(p, _, _)| p),
            Self::Jittered(f) => {
                let mut p = problem.clone();
                p.balloon.element_length *= f;
                Ok(p)
            }
        }
    }

    fn is_jitter(self) -> bool {
        matches!(self, Self::Jittered(_))
    }

    fn describe(self) -> String {
        match self {
            Self::Refined(r) => format!("the control mesh refined by {r:.3}"),
            Self::Jittered(f) => format!("the mesh with the balloon's element length times {f:.2}"),
        }
    }
}

/// One mesh's estimate of the fit mesh's error, weighted like the residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlEstimate {
    pub variant: MeshVariant,
    pub weighted: DVector<f64>,
    /// RMS over σ of the pressure rows and of the diameter rows.
    pub rms_sigma: [f64; 2],
}

/// What the controls said, for diagnosis.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlReport {
    /// Refinement ratio; 1 for a jittered mesh.
    pub ratio: f64,
    /// "refined" (a Richardson control) or "jittered" (the fit's resolution, the
    /// balloon's element length times `element_length_factor`).
    pub kind: &'static str,
    /// The balloon's element length over the fit's (1/ratio for a control).
    pub element_length_factor: f64,
    pub rms_sigma: [f64; 2],
}

/// The fit mesh's estimated discretisation error: one estimate per mesh that solved,
/// and the variant and error of each that did not.
#[derive(Debug, Clone, PartialEq)]
pub struct Bias {
    pub estimates: Vec<ControlEstimate>,
    pub failures: Vec<(MeshVariant, String)>,
}

impl Bias {
    /// λ_i of every estimate for a refit whose Jacobian is `j` (the first `k_base`
    /// columns the baseline's), with the refit's residual variance `s2`.
    pub fn lambdas(&self, j: &DMatrix<f64>, k_base: usize, s2: f64) -> Vec<f64> {
        self.estimates
            .iter()
            .map(|e| projected_gain(j, k_base, &e.weighted) / s2)
            .collect()
    }

    /// The gate's λ: the largest of `lambdas` (0 without estimates).
    pub fn lambda(&self, j: &DMatrix<f64>, k_base: usize, s2: f64) -> f64 {
        largest(&self.lambdas(j, k_base, s2))
    }

    /// Per signal, the larger RMS of the estimates.
    pub fn rms_sigma(&self) -> [f64; 2] {
        let max = |i: usize| self.estimates.iter().map(|e| e.rms_sigma[i]).fold(0.0, f64::max);
        [max(0), max(1)]
    }

    pub fn reports(&self) -> Vec<ControlReport> {
        self.estimates
            .iter()
            .map(|e| {
                let (ratio, kind, element_length_factor) = match e.variant {
                    MeshVariant::Refined(r) => (r, "refined", 1.0 / r),
                    MeshVariant::Jittered(f) => (1.0, "jittered", f),
                };
                ControlReport {
                    ratio,
                    kind,
                    element_length_factor,
                    rms_sigma: e.rms_sigma,
                }
            })
            .collect()
    }

    /// The controls' estimates (`jittered` false) or the jitters' (true).
    fn estimates_of(&self, jittered: bool) -> impl Iterator<Item = &ControlEstimate> {
        self.estimates.iter().filter(move |e| e.variant.is_jitter() == jittered)
    }

    /// cos ∠(e₁, e₂) and |e₂|/|e₁| of the first two controls' estimates (None with fewer,
    /// or with a zero estimate).
    pub fn agreement(&self) -> Option<[f64; 2]> {
        let mut refined = self.estimates_of(false);
        let [a, b] = [refined.next()?, refined.next()?].map(|e| &e.weighted);
        let (na, nb) = (a.norm(), b.norm());
        (na > 0.0 && nb > 0.0).then(|| [a.dot(b) / (na * nb), nb / na])
    }

    /// The forward solves the controls took, failed ones included.
    pub fn solves(&self) -> usize {
        self.estimates.len() + self.failures.len()
    }

    /// Sentences for the report: a control that did not solve, or two estimates that
    /// describe different errors.
    pub fn notes(&self) -> Vec<String> {
        let mut notes: Vec<String> = self
            .failures
            .iter()
            .map(|(variant, e)| {
                format!(
                    "{} did not solve ({e}): the gate allows for the other meshes' estimates",
                    variant.describe()
                )
            })
            .collect();
        notes.extend(self.disagreement_note());
        notes.extend(self.jitter_note());
        notes
    }

    /// A sentence for the report when a jittered mesh differs from the fit by more than
    /// the controls estimate: the fit mesh's answer depends on where its nodes fall.
    fn jitter_note(&self) -> Option<String> {
        let norm = |e: &ControlEstimate| e.weighted.norm();
        let control = self.estimates_of(false).map(norm).fold(0.0, f64::max);
        let jitter = self.estimates_of(true).max_by(|a, b| norm(a).total_cmp(&norm(b)))?;
        (norm(jitter) > control).then(|| {
            format!(
                "{} differs from the fit mesh by RMS {:.2} σ in pressure and {:.2} σ in diameter, more \
                 than the controls' estimate of its error: the fit mesh's answer depends on where \
                 its nodes fall, and the gate allows for that difference",
                jitter.variant.describe(),
                jitter.rms_sigma[0],
                jitter.rms_sigma[1]
            )
        })
    }

    /// A sentence for the report when the two estimates describe different errors.
    fn disagreement_note(&self) -> Option<String> {
        let [cosine, length] = self.agreement()?;
        let agree =
            cosine >= AGREEING_COSINE && (1.0 / AGREEING_LENGTH_RATIO..=AGREEING_LENGTH_RATIO).contains(&length);
        (!agree).then(|| {
            format!(
                "the two control meshes' estimates of the fit mesh's discretisation error disagree \
                 (cosine {cosine:.2}, length ratio {length:.2}): the mesh is not in its asymptotic \
                 range, and the gate allows for the larger of the two"
            )
        })
    }
}

/// The gate's λ of the controls' λ_i: the largest (0 without any).
pub fn largest(lambdas: &[f64]) -> f64 {
    lambdas.iter().copied().fold(0.0, f64::max)
}

/// |P_full b|² − |P_base b|²: the χ² decrease that fitting the bias b alone would give
/// when the columns after the first `k_base` are added (linearised at the refit).
pub fn projected_gain(j: &DMatrix<f64>, k_base: usize, b: &DVector<f64>) -> f64 {
    if j.nrows() != b.len() {
        return 0.0;
    }
    (explained(&j.clone(), b) - explained(&j.columns(0, k_base).into_owned(), b)).max(0.0)
}

/// |P b|², P the projection on the span of the columns of `cols`: Σ (u_i·b)² over the
/// left singular vectors whose singular value is above `RANK_TOL` of the largest. A zero
/// column (a band centre held at the symmetric section, `judge`) spans nothing and adds
/// nothing; a Cholesky factor of the normal matrix would fail there and explain nothing
/// of the other columns either.
pub fn explained(cols: &DMatrix<f64>, b: &DVector<f64>) -> f64 {
    if cols.ncols() == 0 || cols.nrows() == 0 {
        return 0.0;
    }
    let svd = cols.clone().svd(true, false);
    let Some(u) = svd.u else { return 0.0 };
    let largest = svd.singular_values.max();
    svd.singular_values
        .iter()
        .enumerate()
        .filter(|(_, &sv)| sv > RANK_TOL * largest)
        .map(|(i, _)| u.column(i).dot(b).powi(2))
        .sum()
}

/// Relative singular value below which a direction counts as absent: far below any ratio
/// of column scales a fit has (ln E against a line compliance in ml/mmHg: ~1e-5), far
/// above the round-off of an SVD (1e-16).
const RANK_TOL: f64 = 1e-8;

/// The controls (and, with a balloon, the jittered meshes) at the baseline optimum θ,
/// solved in parallel. Ok(None): no control mesh for this problem; an error only when no
/// mesh solves.
pub fn discretisation_bias(
    problem: &Problem,
    recording: &Recording,
    noise: Noise,
    free: &[FreeParam],
    theta: &[f64],
    baseline: &Fit,
) -> Result<Option<Bias>, FitError> {
    let Some(variants) = mesh_variants(problem) else {
        return Ok(None);
    };
    let solved: Vec<(MeshVariant, Result<Vec<Prediction>, FitError>)> = variants
        .par_iter()
        .map(|(variant, mesh)| {
            let mut fp = FitProblem {
                problem: mesh,
                recording,
                noise,
                free: free.to_vec(),
                forward_solves: 0,
                warm: None,
            };
            (*variant, fp.predict(theta))
        })
        .collect();
    let mut bias = Bias {
        estimates: Vec::new(),
        failures: Vec::new(),
    };
    let mut last_error = None;
    for (variant, result) in solved {
        match result {
            Ok(other) => bias
                .estimates
                .push(estimate(variant, recording, noise, baseline, &other)),
            Err(e) => {
                bias.failures.push((variant, e.to_string()));
                last_error = Some(e);
            }
        }
    }
    match last_error {
        Some(e) if bias.estimates.is_empty() => Err(e),
        _ => Ok(Some(bias)),
    }
}

/// The meshes beside the fit's: both controls, then a jitter per factor where a balloon
/// is modelled (a free balloon, or one inside the site). None when the problem has no
/// control mesh (an imported site).
pub fn mesh_variants(problem: &Problem) -> Option<Vec<(MeshVariant, Problem)>> {
    let has_balloon = problem.site.is_none() || problem.inflation.cavity == Cavity::Balloon;
    let factors = if has_balloon {
        jitter_factors(&problem.balloon.profile, problem.balloon.element_length)
    } else {
        Vec::new()
    };
    let jitters = factors.into_iter().map(MeshVariant::Jittered);
    CONTROL_RATIOS
        .iter()
        .map(|&r| MeshVariant::Refined(r))
        .chain(jitters)
        .map(|v| v.problem(problem).ok().map(|p| (v, p)))
        .collect()
}

/// e = (y_h − y_v)·scale/σ, rows as the fit's residuals (signal by signal, over the
/// samples that record it); scale r²/(r² − 1) for a control, 1 for a jitter.
fn estimate(
    variant: MeshVariant,
    recording: &Recording,
    noise: Noise,
    baseline: &Fit,
    other: &[Prediction],
) -> ControlEstimate {
    let scale = variant.scale();
    let mut rows = Vec::with_capacity(baseline.n);
    for signal in signals_of(recording) {
        for ((h, c), s) in baseline.predictions.iter().zip(other).zip(&recording.samples) {
            if recorded(s, signal).is_some() {
                rows.push(scale * (h.value(signal) - c.value(signal)) / signal.sigma(noise));
            }
        }
    }
    let n_p = recording.samples.len().min(rows.len());
    let rms = |r: &[f64]| (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt();
    ControlEstimate {
        variant,
        rms_sigma: [rms(&rows[..n_p]), rms(&rows[n_p..])],
        weighted: DVector::from_vec(rows),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate_of(ratio: f64, v: &[f64]) -> ControlEstimate {
        ControlEstimate {
            variant: MeshVariant::Refined(ratio),
            weighted: DVector::from_row_slice(v),
            rms_sigma: [0.0, 0.0],
        }
    }

    /// Baseline column (1, 1, 1, 1), candidate column (1, −1, 1, −1): an error along the
    /// baseline's column is absorbed by the baseline (gain 0); one along the candidate's
    /// column of length 2 gives gain |e|² = 4.
    fn jacobian() -> DMatrix<f64> {
        DMatrix::from_row_slice(4, 2, &[1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0])
    }

    #[test]
    fn gate_takes_the_larger_of_two_disagreeing_estimates() {
        let bias = Bias {
            estimates: vec![
                estimate_of(1.5, &[0.5, 0.5, 0.5, 0.5]),
                estimate_of(4.0 / 3.0, &[1.0, -1.0, 1.0, -1.0]),
            ],
            failures: Vec::new(),
        };
        let s2 = 2.0;
        let lambdas = bias.lambdas(&jacobian(), 1, s2);
        assert!(lambdas[0].abs() < 1e-12, "baseline-shaped error: {lambdas:?}");
        assert!(
            (lambdas[1] - 4.0 / s2).abs() < 1e-12,
            "candidate-shaped error: {lambdas:?}"
        );
        assert_eq!(bias.lambda(&jacobian(), 1, s2), lambdas[1]);
        // Orthogonal estimates: cosine 0, and the report says so.
        let [cosine, length] = bias.agreement().unwrap();
        assert!(cosine.abs() < 1e-12 && (length - 2.0).abs() < 1e-12);
        assert!(bias.disagreement_note().unwrap().contains("disagree"));
    }

    #[test]
    fn agreeing_estimates_give_one_lambda_and_no_note() {
        // The asymptotic range: the second control's estimate is the first's to 5 %.
        let e = [0.3, -0.7, 0.2, 0.4];
        let bias = Bias {
            estimates: vec![estimate_of(1.5, &e), estimate_of(4.0 / 3.0, &e.map(|v| 1.05 * v))],
            failures: Vec::new(),
        };
        let l = bias.lambdas(&jacobian(), 1, 1.0);
        assert!((l[1] / l[0] - 1.05f64.powi(2)).abs() < 1e-12, "{l:?}");
        assert!(bias.notes().is_empty());
        // One estimate alone (the other control failed): its λ, nothing to compare, and
        // the failure named with its ratio.
        let single = Bias {
            estimates: vec![estimate_of(1.5, &e)],
            failures: vec![(MeshVariant::Refined(4.0 / 3.0), "no convergence".into())],
        };
        assert_eq!(single.lambda(&jacobian(), 1, 1.0), l[0]);
        assert_eq!(single.agreement(), None);
        assert_eq!(single.solves(), 2);
        let notes = single.notes();
        assert!(
            notes.len() == 1 && notes[0].contains("1.333") && notes[0].contains("no convergence"),
            "{notes:?}"
        );
    }

    #[test]
    fn a_jitter_enters_the_gate_unscaled_and_stays_out_of_the_controls_agreement() {
        // Richardson's factor for r = 1.5 is 2.25/1.25 = 1.8; a jitter's is 1 (module doc).
        assert!((MeshVariant::Refined(1.5).scale() - 1.8).abs() < 1e-12);
        assert_eq!(MeshVariant::Jittered(0.9).scale(), 1.0);
        // Two agreeing controls along the baseline's column (absorbed: λ 0) and a jitter
        // along the candidate's, listed between them: the gate takes the jitter's λ, the
        // agreement is the controls' (cosine 1, length 1), and the report says that the
        // jitter differs by more than the controls estimate.
        let e = [0.5, 0.5, 0.5, 0.5];
        let bias = Bias {
            estimates: vec![
                estimate_of(1.5, &e),
                ControlEstimate {
                    variant: MeshVariant::Jittered(0.9),
                    weighted: DVector::from_row_slice(&[1.0, -1.0, 1.0, -1.0]),
                    rms_sigma: [1.0, 1.0],
                },
                estimate_of(4.0 / 3.0, &e),
            ],
            failures: Vec::new(),
        };
        assert!((bias.lambda(&jacobian(), 1, 1.0) - 4.0).abs() < 1e-12);
        let [cosine, length] = bias.agreement().unwrap();
        assert!((cosine - 1.0).abs() < 1e-12 && (length - 1.0).abs() < 1e-12);
        let notes = bias.notes();
        assert!(
            notes.len() == 1 && notes[0].contains("element length times 0.90"),
            "{notes:?}"
        );
        let kinds: Vec<_> = bias
            .reports()
            .iter()
            .map(|r| (r.kind, r.element_length_factor))
            .collect();
        assert_eq!(kinds[1], ("jittered", 0.9));
        assert!((kinds[0].1 - 1.0 / 1.5).abs() < 1e-12);
    }

    #[test]
    fn jittered_meshes_only_where_a_balloon_is_modelled() {
        let free = Problem::from_toml("[balloon]\nn_around = 16\nelement_length = 6.0\n", "free.toml", &[]).unwrap();
        let variants = mesh_variants(&free).unwrap();
        let kinds: Vec<MeshVariant> = variants.iter().map(|(v, _)| *v).collect();
        let factors = jitter_factors(&free.balloon.profile, 6.0);
        let mut expected = vec![
            MeshVariant::Refined(CONTROL_RATIO),
            MeshVariant::Refined(FALLBACK_RATIO),
        ];
        expected.extend(factors.iter().map(|&f| MeshVariant::Jittered(f)));
        assert_eq!(kinds, expected);
        // A jitter keeps the resolution around and changes the meridian's only.
        let (_, jittered) = &variants[2];
        assert_eq!(jittered.balloon.n_around, 16);
        assert!((jittered.balloon.element_length - 6.0 * factors[0]).abs() < 1e-12);
        // The lumen-filled tube has no balloon in its model: the controls alone.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
        let tube = Problem::load(&path, &[]).unwrap();
        assert_eq!(mesh_variants(&tube).unwrap().len(), 2);
    }

    #[test]
    fn each_jitter_changes_every_segments_count() {
        // The study's profile (cones 20.59 mm, body 48.1 mm). Test 3's coarse 3 mm: 7 and 17
        // elements; the finer jitter 8 and 18 (f 0.942), the coarser 6 and 15 (f 1.145: the
        // cone's count sets it; 1.1 left the cone at 7). The free file's 1.55 mm: 14 and 32,
        // then 15 and 33, and 13 and 31 at f 1.023. Every count moves, each by one at the
        // segment that sets the factor and by at most two elsewhere.
        let profile = [[-34.05, 2.0], [-24.05, 20.0], [24.05, 20.0], [34.05, 2.0]];
        for element in [3.0, 1.55, 0.8] {
            let counts = |f: f64| -> Vec<usize> {
                segment_lengths(&profile)
                    .iter()
                    .map(|&l| segment_elements(l, element * f))
                    .collect()
            };
            let base = counts(1.0);
            let factors = jitter_factors(&profile, element);
            assert_eq!(factors.len(), 2, "{element}");
            let [finer, coarser] = [counts(factors[0]), counts(factors[1])];
            for i in 0..base.len() {
                assert!(
                    finer[i] > base[i] && finer[i] <= base[i] + 2,
                    "{element}: {finer:?} against {base:?}"
                );
                assert!(
                    coarser[i] < base[i] && coarser[i] + 2 >= base[i],
                    "{element}: {coarser:?} against {base:?}"
                );
            }
            assert!(factors[0] < 1.0 && factors[1] > 1.0, "{factors:?}");
        }
        assert_eq!(
            segment_lengths(&profile)
                .iter()
                .map(|&l| segment_elements(l, 3.0 * jitter_factors(&profile, 3.0)[1]))
                .collect::<Vec<_>>(),
            vec![6, 15, 6]
        );
        // One element on a segment: no coarser mesh, and the finer clamped to 0.8.
        let short = [[0.0, 2.0], [1.0, 2.0], [40.0, 20.0]];
        let factors = jitter_factors(&short, 6.0);
        assert_eq!(factors, vec![JITTER_RANGE[0]]);
    }

    #[test]
    fn projected_gain_is_what_the_added_columns_explain() {
        // The bias along the candidate column alone: fully explained by the refit.
        let b = DVector::from_row_slice(&[1.0, -1.0, 1.0, -1.0]);
        assert!((projected_gain(&jacobian(), 1, &b) - 4.0).abs() < 1e-12);
        // A Jacobian of the wrong height explains nothing (no panic).
        assert_eq!(projected_gain(&DMatrix::zeros(3, 2), 1, &b), 0.0);
        // A zero third column (a band centre held at the section) adds nothing and takes
        // nothing from the candidate column beside it: still 4 (a Cholesky factor of the
        // singular normal matrix explained 0).
        let mut with_zero = jacobian().insert_column(2, 0.0);
        assert!((projected_gain(&with_zero, 1, &b) - 4.0).abs() < 1e-12);
        with_zero.column_mut(1).fill(0.0);
        assert!(projected_gain(&with_zero, 1, &b).abs() < 1e-12);
    }
}
