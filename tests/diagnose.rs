//! Diagnosis (issue 7): the candidates' models and sensitivities, and the pipeline.
//!
//! Source: issue 7. Goals: (1) every candidate parameter's residual derivative, as the
//! fit uses it (exact sensitivities from the KKT factor for model paths, the
//! measurement chain's analytic derivatives for observation paths), equals a central
//! difference of whole forward solves; (2) the thickness gradient and the cone thickening
//! are per-element thicknesses H (1 + g ζ) and H (R/r)^a that leave the uniform model
//! untouched at 0; (3) the pipeline names a planted effect and names none on clean data.
//! Set-up: the coarse free inflation of tests/cli.rs (16 around, 6 mm along: ~0.3 s a
//! solve), samples at the solved volumes so that the linearly interpolated parameter
//! sensitivities (compare.rs) are exact there, noise σ = 1 mmHg and 0.2 mm.

use sizing::diagnose::fit::{FitProblem, FreeParam};
use sizing::diagnose::{diagnose, DiagnoseOptions};
use sizing::inverse::compare::{ModelCurve, Noise};
use sizing::inverse::synthetic::{nominal_model_curve, synthetic_observed, synthetic_views};
use sizing::inverse::{Recording, Sample};
use sizing::problem::{ObservationSpec, Problem};
use sizing::Model;

fn coarse(extra: &[String]) -> Problem {
    let mut sets: Vec<String> = vec!["balloon.n_around=16".into(), "balloon.element_length=6".into()];
    sets.extend(extra.iter().cloned());
    Problem::from_toml(
        include_str!("../problems/ptsx405_free.toml"),
        "ptsx405_free.toml",
        &sets,
    )
    .unwrap()
}

/// The error of the free-inflation problem with one bad override.
fn rejected(set: &str) -> String {
    Problem::from_toml(include_str!("../problems/ptsx405_free.toml"), "p.toml", &[set.into()])
        .unwrap_err()
        .to_string()
}

fn model_curve(problem: &Problem) -> ModelCurve {
    nominal_model_curve(problem).expect("the nominal curve")
}

#[test]
fn thickness_gradient_is_a_per_element_factor_and_zero_leaves_the_model_alone() {
    let uniform = Model::from_problem(&coarse(&[])).unwrap();
    assert!(uniform.thickness_factor.is_empty());
    let graded = Model::from_problem(&coarse(&["balloon.thickness_gradient=0.1".into()])).unwrap();
    let f = &graded.thickness_factor;
    assert_eq!(f.len(), graded.elements.len());
    // Element centroids lie inside the end planes: factors within 1 ± 0.1, both signs
    // of ζ present, and the mean 1 by the balloon's symmetry.
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
    assert!(lo >= 0.9 && hi <= 1.1 && lo < 0.95 && hi > 1.05, "{lo} {hi}");
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    assert!((mean - 1.0).abs() < 1e-12, "{mean}");
    // Out of range is bad input naming the field, not a panic.
    let err = rejected("balloon.thickness_gradient=1.2");
    assert!(err.contains("balloon.thickness_gradient"), "{err}");
}

#[test]
fn cone_thickening_leaves_the_body_alone_and_thickens_towards_the_necks() {
    let uniform = Model::from_problem(&coarse(&[])).unwrap();
    let a = 0.5;
    let coned = Model::from_problem(&coarse(&[format!("balloon.cone_thickening={a}")])).unwrap();
    let f = &coned.thickness_factor;
    assert_eq!(f.len(), coned.elements.len());
    // Quad centroid radius on the reference surface (its nodes lie on circles about z).
    let radius = |k: usize| {
        let nodes = coned.elements[k].nodes;
        0.25 * nodes
            .iter()
            .map(|&n| coned.mesh.nodes[n][0].hypot(coned.mesh.nodes[n][1]))
            .sum::<f64>()
    };
    let body = 20.0; // the profile's body radius, mm
    let neck = 2.0; // its end rings' radius, mm
    let mut by_radius: Vec<(f64, f64)> = (0..f.len()).map(|k| (radius(k), f[k])).collect();
    by_radius.sort_by(|x, y| x.0.total_cmp(&y.0));
    for &(r, factor) in &by_radius {
        if r > body * (1.0 - 1e-9) {
            // The body keeps H: only the cones change.
            assert!((factor - 1.0).abs() < 1e-12, "body element at r = {r}: {factor}");
        } else {
            // A cone element lies between the neck and the body: 1 < factor < (R/r_neck)^a.
            assert!(factor > 1.0 && factor < (body / neck).powf(a), "r = {r}: {factor}");
        }
    }
    // Narrower is thicker: the factor falls as the radius grows.
    assert!(by_radius.windows(2).all(|w| w[1].1 <= w[0].1 + 1e-12));
    // Both laws multiply, and the uniform model has no factor at all.
    assert!(uniform.thickness_factor.is_empty());
    let both = Model::from_problem(&coarse(&[
        format!("balloon.cone_thickening={a}"),
        "balloon.thickness_gradient=0.1".into(),
    ]))
    .unwrap();
    let graded = Model::from_problem(&coarse(&["balloon.thickness_gradient=0.1".into()])).unwrap();
    for ((fk, gk), bk) in f.iter().zip(&graded.thickness_factor).zip(&both.thickness_factor) {
        let product = fk * gk;
        assert!((bk - product).abs() < 1e-12 * product);
    }
    let err = rejected("balloon.cone_thickening=3");
    assert!(err.contains("balloon.cone_thickening"), "{err}");
}

/// A recording at the solved volumes of `problem` (values offset so residuals are not 0).
fn recording_at_solved_volumes(problem: &Problem) -> Recording {
    let mc = model_curve(problem);
    let samples = mc
        .volume_ml
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, &v)| Sample {
            time_s: i as f64,
            volume_ml: v,
            pressure_mmhg: mc.pressure_mmhg[i] + 0.7,
            diameter_mm: Some(mc.diameter_mm[i] - 0.1),
            diameter_ap_mm: None,
            diameter_lat_mm: None,
            extra_diameters_mm: Vec::new(),
        })
        .collect();
    Recording {
        source: "solved volumes".into(),
        samples,
    }
}

#[test]
fn every_candidate_derivative_matches_central_differences_of_whole_solves() {
    // Cold solves: the finite differences are of the curve as defined from the start
    // state, not of a warm path's (which differs at the solver's tolerance).
    let problem = coarse(&[
        "balloon.thickness_gradient=0.1".into(),
        "balloon.cone_thickening=0.2".into(),
        "solver.warm_start=false".into(),
    ]);
    let rec = recording_at_solved_volumes(&problem);
    // At the recording's own solved volumes and C = 0, where the model paths'
    // interpolated sensitivities are exact; the chain off the solved volumes (C > 0) is
    // checked on an analytic curve in inverse::observation's unit tests.
    let theta = [0.039857, 0.1, 69.75, 1.5, 0.0, 0.2];
    let mut fp = unbounded_fit(
        &problem,
        &rec,
        &[
            "balloon.thickness",
            "balloon.thickness_gradient",
            "inflation.v0_ml",
            "observation.pressure_offset_mmhg",
            "observation.line_compliance_ml_per_mmhg",
            "balloon.cone_thickening",
        ],
        &theta,
    );
    let (_, jac) = fp.residuals_at(&theta).unwrap();
    columns_match_central_differences(&mut fp, &theta, &[1e-5, 1e-3, 1e-3, 1e-3, 1e-6, 1e-3], &jac);
}

/// The fit of `paths` (unbounded, linear scale) starting at `theta`, σ = 1 mmHg and 0.2 mm.
fn unbounded_fit<'a>(problem: &'a Problem, rec: &'a Recording, paths: &[&str], theta: &[f64]) -> FitProblem<'a> {
    FitProblem {
        problem,
        recording: rec,
        noise: Noise {
            pressure_mmhg: 1.0,
            diameter_mm: 0.2,
        },
        free: paths
            .iter()
            .zip(theta)
            .map(|(path, v)| FreeParam {
                path: path.to_string(),
                start: *v,
                lower: -1e9,
                upper: 1e9,
                log: false,
            })
            .collect(),
        forward_solves: 0,
        warm: None,
    }
}

/// Every column of the fit's Jacobian at θ against central differences of whole solves
/// with the given steps.
fn columns_match_central_differences(fp: &mut FitProblem, theta: &[f64], steps: &[f64], jac: &nalgebra::DMatrix<f64>) {
    for (j, h) in steps.iter().enumerate() {
        let (mut plus, mut minus) = (theta.to_vec(), theta.to_vec());
        plus[j] += h;
        minus[j] -= h;
        let (rp, _) = fp.residuals_at(&plus).unwrap();
        let (rm, _) = fp.residuals_at(&minus).unwrap();
        let scale = jac.column(j).amax().max(1e-12);
        for i in 0..jac.nrows() {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            // Whole solves converge to newton_tol 1e-9; central steps are chosen so
            // that truncation and solver noise stay below 1e-4 of the column's size.
            assert!(
                (jac[(i, j)] - fd).abs() <= 2e-4 * scale,
                "{}: residual {i}: exact {} vs FD {fd}",
                fp.free[j].path,
                jac[(i, j)]
            );
        }
    }
}

/// Goal: with a recording of both views the fit's rows are the AP and LAT diameters, and
/// their columns — the model's per-view sensitivities (here `balloon.thickness`, from the
/// KKT factor) and the two views' scale errors — equal central differences of whole
/// solves. Tolerance and steps as in the test above. (On this round balloon the views
/// coincide, so the check cannot tell AP from LAT apart in the model's part.)
#[test]
fn view_rows_and_their_derivatives_match_central_differences() {
    let problem = coarse(&["solver.warm_start=false".into()]);
    let mut rec = recording_at_solved_volumes(&problem);
    for s in &mut rec.samples {
        let d = s.diameter_mm.unwrap();
        (s.diameter_ap_mm, s.diameter_lat_mm) = (Some(d + 0.3), Some(d - 0.3));
    }
    assert!(rec.has_views());
    let theta = [0.039857, 0.02, -0.01];
    let paths = [
        "balloon.thickness",
        "observation.ap_scale_error",
        "observation.lat_scale_error",
    ];
    let mut fp = unbounded_fit(&problem, &rec, &paths, &theta);
    let (r0, jac) = fp.residuals_at(&theta).unwrap();
    // Pressure, then AP, then LAT: three rows per sample.
    assert_eq!(r0.len(), 3 * rec.samples.len());
    let n = rec.samples.len();
    // The AP scale moves only the AP rows, by d_AP/σ.
    for i in 0..3 * n {
        let expected_nonzero = (n..2 * n).contains(&i);
        assert_eq!(jac[(i, 1)] != 0.0, expected_nonzero, "row {i}: {}", jac[(i, 1)]);
    }
    columns_match_central_differences(&mut fp, &theta, &[1e-5, 1e-4, 1e-4], &jac);
}

#[test]
fn the_pipeline_names_a_miscalibrated_view_and_nothing_on_clean_views() {
    // The LAT view 3 % large (a calibration object ~3 cm nearer the source than the
    // balloon): the mismatch must be located in the LAT diameter, the verdict must name
    // that view, and the fitted ε's 95 % interval must cover 0.03. Clean recordings of
    // both views must name nothing, with the two view candidates in the family.
    let problem = coarse(&[]);
    let mc = model_curve(&problem);
    let obs = ObservationSpec {
        lat_scale_error: 0.03,
        ..ObservationSpec::default()
    };
    let rec = synthetic_views(&mc, 50, 1.0, 0.2, 41, &obs);
    let options = DiagnoseOptions {
        discretisation_control: false,
        ..DiagnoseOptions::default()
    };
    let d = diagnose(&problem, &rec, &options).unwrap();
    assert_eq!(d.verdict, "lat_calibration", "{:#?}", d.hypotheses);
    let flagged: Vec<String> = d
        .baseline
        .mismatch
        .signals
        .iter()
        .filter(|s| s.significant)
        .map(|s| s.signal.name())
        .collect();
    assert_eq!(flagged, ["LAT diameter"], "{:?}", d.baseline.mismatch);
    let [lo, hi] = d.hypotheses[0].intervals95["observation.lat_scale_error"];
    assert!(lo < 0.03 && 0.03 < hi, "[{lo}, {hi}]");
    let ap = d.hypotheses.iter().find(|h| h.effect == "ap_calibration").unwrap();
    assert!(!ap.passes, "{ap:#?}");
    let clean = synthetic_views(&mc, 50, 1.0, 0.2, 42, &ObservationSpec::default());
    let d = diagnose(&problem, &clean, &options).unwrap();
    assert_eq!(d.verdict, "none", "{:#?}", d.hypotheses);
    assert!(d.hypotheses.iter().any(|h| h.effect == "ap_calibration"));
    // A scale error of half the distance or more is bad input, named by its path.
    let err = rejected("observation.lat_scale_error=0.5");
    assert!(
        err.contains("observation.lat_scale_error") && err.contains("|ε| < 0.5"),
        "{err}"
    );
    // Without the views the candidates are not tried, and asking for one says why.
    let mean_only = planted(&[], ObservationSpec::default(), 43);
    let only = DiagnoseOptions {
        candidates: Some(vec!["lat_calibration".into()]),
        ..options
    };
    let d = diagnose(&problem, &mean_only, &only).unwrap();
    assert!(d.hypotheses.is_empty(), "{:#?}", d.hypotheses);
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("lat_calibration") && n.contains("both views")),
        "{:?}",
        d.notes
    );
}

fn planted(extra: &[String], obs: ObservationSpec, seed: u64) -> Recording {
    synthetic_observed(&model_curve(&coarse(extra)), 50, 1.0, 0.2, seed, &obs)
}

#[test]
fn the_pipeline_names_a_planted_offset_and_nothing_on_clean_data() {
    let problem = coarse(&[]);
    let offset = planted(
        &[],
        ObservationSpec {
            pressure_offset_mmhg: 3.0,
            ..ObservationSpec::default()
        },
        11,
    );
    // The recordings come from the fit mesh itself: no discretisation error to allow for.
    let options = DiagnoseOptions {
        discretisation_control: false,
        ..DiagnoseOptions::default()
    };
    let d = diagnose(&problem, &offset, &options).unwrap();
    assert_eq!(d.verdict, "pressure_offset", "{:#?}", d.hypotheses);
    let p0 = d.hypotheses[0].params["observation.pressure_offset_mmhg"];
    assert!((p0 - 3.0).abs() < 1.0, "{p0}");
    assert!(d.baseline.mismatch.present, "{:?}", d.baseline.mismatch);
    let clean = planted(&[], ObservationSpec::default(), 12);
    let d = diagnose(&problem, &clean, &options).unwrap();
    assert_eq!(d.verdict, "none", "{:#?}", d.hypotheses);
    assert!(d.equivalent.is_empty());
    // The JSON contract's keys.
    let json: serde_json::Value = serde_json::to_value(&d).unwrap();
    for key in ["verdict", "equivalent", "hypotheses"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    let h = &json["hypotheses"][0];
    assert!(h["effect"].is_string() && h["params"].is_object() && h["delta_aic"].is_number());
}

/// Source: `diagnose::detectability` (what a recording can see). Goal: the reported
/// detectable size is the size the gate names. Set-up: the offset test's clean recording
/// (seed 12) gives the pressure offset's δ*; offsets of 2 δ* and δ*/4 are planted with
/// other seeds. Expected: δ* is at least the size that 50 pressure rows alone would need
/// (the baseline can only absorb part of an offset, so it cannot be smaller); at 2 δ* the
/// noncentrality is 4 μ*, √(4μ*) − √c ≈ 4.5 standard deviations beyond the gate, named
/// with probability > 0.9999; at δ*/4 it is μ*/16 and the gate passes with probability
/// ≈ 0.04 (q = 1: P((Z + √μ)² > c)), so the fixed seed names nothing there.
#[test]
fn an_offset_at_twice_its_detectable_size_is_named_and_at_a_quarter_is_not() {
    use sizing::diagnose::detectability::{critical_lr, noncentrality_for_power, DETECTION_POWER};
    let problem = coarse(&[]);
    let options = DiagnoseOptions {
        discretisation_control: false,
        ..DiagnoseOptions::default()
    };
    let path = "observation.pressure_offset_mmhg";
    let clean = diagnose(&problem, &planted(&[], ObservationSpec::default(), 12), &options).unwrap();
    let h = clean.hypotheses.iter().find(|h| h.effect == "pressure_offset").unwrap();
    let size = h.detectable_size[path];
    let fit = h.fit.as_ref().unwrap();
    let s2 = fit.chi2 / (fit.n_residuals - fit.params.len()) as f64;
    let c = critical_lr(1, h.discretisation_lambda, h.p_threshold);
    let mu = noncentrality_for_power(1, c, DETECTION_POWER);
    let pressure_rows = 50.0 / clean.noise_pressure_mmHg.powi(2);
    let floor = (s2 * mu / pressure_rows).sqrt();
    eprintln!("pressure offset: δ* {size:.4} mmHg, floor of the pressure rows alone {floor:.4}");
    assert!(
        size.is_finite() && size >= floor * (1.0 - 1e-9),
        "δ* {size} below the floor {floor}"
    );
    assert!(
        size < 3.0,
        "an offset is a direction the thickness barely absorbs: δ* {size} mmHg"
    );
    let at = |factor: f64, seed: u64| {
        let obs = ObservationSpec {
            pressure_offset_mmhg: factor * size,
            ..ObservationSpec::default()
        };
        diagnose(&problem, &planted(&[], obs, seed), &options).unwrap()
    };
    let large = at(2.0, 21);
    assert_eq!(
        large.verdict,
        "pressure_offset",
        "2 δ* = {}: {:#?}",
        2.0 * size,
        large.hypotheses
    );
    let small = at(0.25, 22);
    assert_eq!(small.verdict, "none", "δ*/4 = {}: {:#?}", 0.25 * size, small.hypotheses);
}

#[test]
fn two_control_meshes_agree_on_the_smooth_free_balloon_and_the_gate_takes_the_larger() {
    // A clean recording from a finer mesh (24 around, 4 mm) diagnosed on the coarse one
    // with the discretisation control on. Both controls (r = 1.5 and 4/3) must solve and be
    // reported; each hypothesis carries their λ and the two jittered meshes' (the
    // balloon's meridian one element finer and coarser per segment), and the gate's λ is the maximum. The free
    // balloon converges smoothly (order 2.05 in pressure, notes/verification.md), so the
    // two Richardson estimates describe one error: no disagreement note (the module's
    // thresholds are cosine 0.9 and length ratio 1.5; measured here: cosine 0.989, length
    // ratio 1.009). In that range a jitter moves the meridian's share of the error by
    // |1 − f²| of it while a control estimates all of it; this 6 mm mesh's jitters are
    // f = 0.857 and 1.145 (one element more and fewer per segment), |1 − f²| 0.27 and
    // 0.31, so a jitter's pressure RMS stays below half the controls' (bound: 1.6× the
    // larger, for the meridian's share being all of the error at most; measured 2.32 σ
    // against 15.5 σ, 0.15, with × 0.9 / × 1.1 0.04: most of this coarse mesh's error is
    // around, which a jitter keeps) and no jitter note is written. And the verdict on
    // clean data is none.
    let problem = coarse(&[]);
    let finer = coarse(&["balloon.n_around=24".into(), "balloon.element_length=4".into()]);
    let rec = synthetic_observed(&model_curve(&finer), 50, 1.0, 0.2, 13, &ObservationSpec::default());
    let options = DiagnoseOptions {
        candidates: Some(vec!["v0".into(), "pressure_offset".into()]),
        ..DiagnoseOptions::default()
    };
    let d = diagnose(&problem, &rec, &options).unwrap();
    let meshes: Vec<(&str, f64)> = d.discretisation_controls.iter().map(|c| (c.kind, c.ratio)).collect();
    assert_eq!(
        meshes,
        vec![
            ("refined", 1.5),
            ("refined", 4.0 / 3.0),
            ("jittered", 1.0),
            ("jittered", 1.0)
        ],
        "{:?}",
        d.notes
    );
    let [cosine, length] = d.discretisation_agreement.expect("two estimates");
    assert!(
        !d.notes
            .iter()
            .any(|n| n.contains("disagree") || n.contains("element length")),
        "cosine {cosine}, length ratio {length}: {:?}",
        d.notes
    );
    let rms_p = |kind: &str| {
        d.discretisation_controls
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| c.rms_sigma[0])
            .fold(0.0, f64::max)
    };
    eprintln!(
        "pressure RMS/σ: jittered {:.4}, refined {:.4}",
        rms_p("jittered"),
        rms_p("refined")
    );
    assert!(
        rms_p("jittered") < 0.5 * rms_p("refined"),
        "{:?}",
        d.discretisation_controls
    );
    for h in &d.hypotheses {
        assert_eq!(h.discretisation_lambdas.len(), 4, "{h:#?}");
        let max = h.discretisation_lambdas.iter().copied().fold(0.0, f64::max);
        assert_eq!(h.discretisation_lambda, max, "{h:#?}");
    }
    assert_eq!(d.verdict, "none", "{:#?}", d.hypotheses);
}

#[test]
fn the_pipeline_names_planted_thick_cones() {
    // a = 0.5 (cones 1.35× as thick half-way down, the body unchanged), recorded on the
    // fit mesh: the cone exponent must be named first, and its refit's 95 % interval must
    // cover the truth (it does with probability 0.95 over seeds; this seed is fixed) and be
    // narrow enough to exclude a uniform wall by a margin (half-width below 0.2; measured
    // 0.11 at 50 samples, σ = 1 mmHg and 0.2 mm).
    let problem = coarse(&[]);
    let rec = planted(&["balloon.cone_thickening=0.5".into()], ObservationSpec::default(), 21);
    let options = DiagnoseOptions {
        discretisation_control: false,
        ..DiagnoseOptions::default()
    };
    let d = diagnose(&problem, &rec, &options).unwrap();
    assert_eq!(d.verdict, "balloon_thickness", "{:#?}", d.hypotheses);
    let [lo, hi] = d.hypotheses[0].intervals95["balloon.cone_thickening"];
    assert!(
        lo < 0.5 && 0.5 < hi && hi - lo < 0.4,
        "[{lo}, {hi}]: {:#?}",
        d.hypotheses[0]
    );
}

/// Source: decisions.md, "A recording with further sections". Goal: a second diameter
/// read on the cone enters the fit as its own signal and sees the cones' thickening
/// better than the centre alone. Set-up: the thick-cones recording of the test above
/// (a = 0.5, seed 21, the fit mesh's own curve) made once with the centre only and once
/// with a further section 29 mm off it, half-way down the cone; both diagnosed with the
/// cones and the line compliance as candidates. Expected: both name the cones; the
/// baseline's mismatch is significant on the cone's own signal (`diameter_2`); and the
/// cones' 95 % interval is narrower with the cone read. How much narrower is the plan's
/// ratio of detectable sizes (both are the parameter's standard error times one factor),
/// 0.52 on the default mesh (notes/diagnosis.md); measured 0.53 here (0.118 against
/// 0.223): the width goes as one over the root of the information on a, so the cone's
/// rows carry 2.56 times the centre's. The bound, 0.75 (total information 1.78 times the
/// centre's), leaves the seed's draw room and fails if the cone's rows carried less than
/// a third of that.
#[test]
fn a_second_section_on_the_cone_is_its_own_signal_and_narrows_the_cones_interval() {
    let options = DiagnoseOptions {
        discretisation_control: false,
        candidates: Some(vec!["balloon_thickness".into(), "line_compliance".into()]),
        ..DiagnoseOptions::default()
    };
    let cones = ["balloon.cone_thickening=0.5".to_string()];
    let cone_read = "observation.extra_sections_mm=[29]".to_string();
    let centre = diagnose(&coarse(&[]), &planted(&cones, ObservationSpec::default(), 21), &options).unwrap();
    let both_sets = [cones[0].clone(), cone_read.clone()];
    let both_rec = planted(&both_sets, ObservationSpec::default(), 21);
    assert_eq!(both_rec.extra_sections(), 1);
    let both = diagnose(&coarse(&[cone_read]), &both_rec, &options).unwrap();
    for d in [&centre, &both] {
        assert_eq!(d.verdict, "balloon_thickness", "{:#?}", d.hypotheses);
    }
    let flagged: Vec<String> = (both.baseline.mismatch.signals.iter())
        .filter(|s| s.significant)
        .map(|s| serde_json::to_value(s.signal).unwrap().as_str().unwrap().to_string())
        .collect();
    assert!(
        flagged.contains(&"diameter_2".to_string()),
        "{:?}",
        both.baseline.mismatch
    );
    let width = |d: &sizing::diagnose::Diagnosis| {
        let [lo, hi] = d.hypotheses[0].intervals95["balloon.cone_thickening"];
        assert!(lo < 0.5 && 0.5 < hi, "[{lo}, {hi}]");
        hi - lo
    };
    let (w_centre, w_both) = (width(&centre), width(&both));
    eprintln!("cones' 95 % width: centre {w_centre:.4}, centre and cone {w_both:.4}");
    assert!(w_both < 0.75 * w_centre, "centre {w_centre}, both {w_both}");
}

#[test]
fn a_line_compliance_fitted_below_zero_names_no_effect() {
    // A recording whose pumped volume falls short of the balloon's by 0.004 ml/mmHg × p
    // (a "negative compliance": no trapped air or soft line does that). The compliance
    // refit follows it below zero, clearly away from the null, and must still not pass:
    // the effect it stands for cannot take volume out of the recording.
    let problem = coarse(&[]);
    let obs = ObservationSpec {
        line_compliance_ml_per_mmhg: -0.004,
        ..ObservationSpec::default()
    };
    let rec = synthetic_observed(&model_curve(&coarse(&[])), 50, 1.0, 0.2, 31, &obs);
    let options = DiagnoseOptions {
        discretisation_control: false,
        candidates: Some(vec!["line_compliance".into()]),
        ..DiagnoseOptions::default()
    };
    let d = diagnose(&problem, &rec, &options).unwrap();
    let h = &d.hypotheses[0];
    let c = h.params["observation.line_compliance_ml_per_mmhg"];
    assert!(c < 0.0 && h.significant && h.away_from_null, "{h:#?}");
    assert!(!h.physical && !h.passes, "{h:#?}");
    assert_eq!(d.verdict, "none");
}

#[test]
fn an_unknown_candidate_is_bad_input_before_any_solve() {
    let problem = coarse(&[]);
    let rec = planted(&[], ObservationSpec::default(), 1);
    let options = DiagnoseOptions {
        candidates: Some(vec!["gremlins".into()]),
        ..DiagnoseOptions::default()
    };
    let err = diagnose(&problem, &rec, &options).unwrap_err().to_string();
    assert!(err.contains("gremlins") && err.contains("pressure_offset"), "{err}");
}

#[test]
fn the_cli_names_a_missing_recording_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sizing"))
        .arg("diagnose")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/ptsx405_free.toml"))
        .arg("--recording")
        .arg(dir.path().join("nowhere.csv"))
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nowhere.csv"), "{err}");
}

/// Source: `diagnose::plan` against a closed form. Goal: the planned detectable size of a
/// transducer offset is the one the free balloon's physics gives. Set-up: the coarse free
/// balloon with 39 increments and 40 samples, so that every sample is a solved volume
/// (between solved volumes the parameter sensitivities are interpolated linearly,
/// compare.rs, and ∂p/∂H is then not p/H: at 70.10 ml, 0.35 ml into a 2.3 ml increment,
/// H ∂p/∂H is 6.1 mmHg where p is 1.3), σ_p 1.5 mmHg, σ_d 0.3 mm, control off. With a
/// uniform thickness H the membrane's forces scale with H and the shape at a given volume
/// does not, so ∂p/∂H = p(V)/H and ∂d/∂H = 0 (measured on this mesh: |H ∂d/∂H| < 1e-10
/// mm); an offset's column is 1/σ_p on the pressure rows. What the baseline cannot absorb
/// is then g = (n − (Σp)²/Σp²)/σ_p² over the noiseless recording's pressures, and
/// δ* = √(μ*/g) with μ* from the gate's level α/m. Expected: equal to 1e-6 relative (the
/// sensitivities come from the KKT factor, exact to the solver's tolerance).
#[test]
fn a_planned_offset_size_matches_the_closed_form_of_a_uniform_membrane() {
    use sizing::diagnose::detectability::{critical_lr, noncentrality_for_power, DETECTION_POWER};
    use sizing::diagnose::plan::{noiseless_recording, plan, PlanOptions};
    let problem = coarse(&["inflation.increments=39".into()]);
    let options = PlanOptions {
        samples: 40,
        noise: Noise {
            pressure_mmhg: 1.5,
            diameter_mm: 0.3,
        },
        views: false,
        alpha: 0.05,
        candidates: None,
        discretisation_control: false,
    };
    let planned = plan(&problem, &options).unwrap();
    let size = planned
        .effects
        .iter()
        .find(|e| e.effect == "pressure_offset")
        .unwrap()
        .detectable_size["observation.pressure_offset_mmhg"];
    let rec = noiseless_recording(&problem, 40, false).unwrap();
    let p: Vec<f64> = rec.samples.iter().map(|s| s.pressure_mmhg).collect();
    let (sum, sum2) = (p.iter().sum::<f64>(), p.iter().map(|x| x * x).sum::<f64>());
    let g = (p.len() as f64 - sum * sum / sum2) / 1.5f64.powi(2);
    let c = critical_lr(1, 0.0, planned.p_threshold);
    let expected = (noncentrality_for_power(1, c, DETECTION_POWER) / g).sqrt();
    eprintln!("planned δ* {size:.5} mmHg, closed form {expected:.5}");
    assert!((size / expected - 1.0).abs() < 1e-6, "{size} vs {expected}");
    assert_eq!(planned.p_threshold, 0.05 / planned.effects.len() as f64);
    assert!(
        planned.effects.iter().all(|e| e.error.is_none()),
        "{:?}",
        planned.effects
    );
}

/// Bad input to a plan is named before any solve: too few samples, a non-positive σ, an
/// unknown candidate; and the CLI exits 1 on it.
#[test]
fn a_plan_names_bad_input_and_the_cli_exits_1() {
    use sizing::diagnose::plan::{plan, PlanOptions};
    let problem = coarse(&[]);
    let good = PlanOptions {
        samples: 60,
        noise: Noise {
            pressure_mmhg: 1.0,
            diameter_mm: 0.2,
        },
        views: false,
        alpha: 0.05,
        candidates: None,
        discretisation_control: false,
    };
    let err = |o: PlanOptions| plan(&problem, &o).unwrap_err().to_string();
    let e = err(PlanOptions {
        samples: 3,
        ..good.clone()
    });
    assert!(e.contains("--samples 3"), "{e}");
    let e = err(PlanOptions {
        noise: Noise {
            pressure_mmhg: 0.0,
            diameter_mm: 0.2,
        },
        ..good.clone()
    });
    assert!(e.contains("σ_p 0"), "{e}");
    let e = err(PlanOptions {
        candidates: Some(vec!["gravity".into()]),
        ..good
    });
    assert!(e.contains("gravity") && e.contains("pressure_offset"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sizing"))
        .arg("plan")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/ptsx405_free.toml"))
        .args(["--samples", "2", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--samples 2"), "{stderr}");
}
