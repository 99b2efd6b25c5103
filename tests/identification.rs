//! Identification recovers the parameter a synthetic recording was made with.
//!
//! Source: issue 4. Goal: Gauss–Newton on exact sensitivities and the study's grid
//! search both find the balloon thickness from a noisy free-inflation recording, the
//! 95 % interval covers the truth, and V0 can be freed as a nuisance parameter.
//! Set-up: coarse free inflation (24 around, 4 mm along); the recording is made with 9
//! increments (the fit uses 6, so interpolation differs), H = 0.042 mm, V0 = 69.75 ml,
//! 60 samples, noise σ = 1 mmHg and 0.2 mm (the levels), fixed seeds.
//! Expected: H within 2 % (the target), interval covering it.

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::identify::{identify_gradient, identify_grid};
use sizing::inverse::synthetic::synthetic_recording;
use sizing::inverse::Recording;
use sizing::problem::Problem;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Model};

const H_TRUE: f64 = 0.042;

fn coarse(extra: &[&str]) -> Problem {
    let mut sets: Vec<String> = vec!["balloon.n_around=24".into(), "balloon.element_length=4.0".into()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    Problem::from_toml(
        include_str!("../problems/ptsx405_free.toml"),
        "ptsx405_free.toml",
        &sets,
    )
    .unwrap()
}

fn recording(seed: u64, v0_ml: f64) -> Recording {
    let truth = coarse(&[
        &format!("balloon.thickness={H_TRUE}"),
        "inflation.increments=9",
        &format!("inflation.v0_ml={v0_ml}"),
    ]);
    let model = Model::from_problem(&truth).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&truth), &mut |_| {});
    assert!(curve.failure.is_none());
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    synthetic_recording(&ModelCurve::new(&curve, &sens), 60, 1.0, 0.2, seed)
}

#[test]
fn gradient_fit_recovers_the_thickness_with_an_interval_that_covers_it() {
    let rec = recording(7, 69.75);
    let problem = coarse(&[]);
    let paths = vec!["balloon.thickness".to_string()];
    let fit = identify_gradient(&problem, &rec, &paths, &[0.03], None).unwrap();
    let h = &fit.parameters[0];
    assert!((h.value / H_TRUE - 1.0).abs() < 0.02, "{h:?}");
    assert!(h.lower95 <= H_TRUE && H_TRUE <= h.upper95, "{h:?}");
    // Noise estimated from the recording itself is near the σ it was made with: the
    // sampling error of a variance from 60 samples is √(2/60) ≈ 18 %, and correlated
    // second differences widen it, so ±35 % (about two standard errors).
    assert!(
        (fit.noise_pressure_mmHg - 1.0).abs() < 0.35,
        "{}",
        fit.noise_pressure_mmHg
    );
    // Gauss–Newton on a one-parameter problem that is nearly linear in ln H (p ∝ H):
    // a handful of solves; 10 leaves room for a rejected Levenberg–Marquardt trial or two.
    assert!(fit.forward_solves <= 10, "{} forward solves", fit.forward_solves);
    // The fitted curve's band brackets the curve itself.
    let end = fit.curve.last().unwrap();
    assert!(end.pressure_lower95 < end.pressure_mmHg && end.pressure_mmHg < end.pressure_upper95);
}

#[test]
fn grid_search_baseline_finds_the_thickness_to_its_precision() {
    let rec = recording(8, 69.75);
    let problem = coarse(&[]);
    let fit = identify_grid(&problem, &rec, "balloon.thickness", 0.03, 0.01, 0.0005, None).unwrap();
    let h = fit.parameters[0].value;
    // The step halves from 0.01 mm until below 0.0005 mm, so the last step tried is
    // 0.000625 mm and the answer lies within one such step of the objective's minimum:
    // the bound 0.0005 + 0.003 H = 0.000626 mm is that step.
    assert!((h - H_TRUE).abs() <= 0.0005 + 0.003 * H_TRUE, "{h}");
    assert!(fit.forward_solves >= 5);
}

#[test]
fn v0_freed_as_a_nuisance_parameter_is_recovered_with_the_thickness() {
    // Recording made with V0 = 71.0 ml, fit started from the nominal 69.75 ml.
    let rec = recording(9, 71.0);
    // 8 increments: the Hermite interpolant must resolve the slack start, where the
    // curve bends sharply and V0 acts.
    let problem = coarse(&["inflation.increments=8"]);
    let paths = vec!["balloon.thickness".to_string(), "inflation.v0_ml".to_string()];
    let fit = identify_gradient(&problem, &rec, &paths, &[0.035, 69.75], None).unwrap();
    let (h, v0) = (&fit.parameters[0], &fit.parameters[1]);
    assert!((h.value / H_TRUE - 1.0).abs() < 0.02, "{h:?}");
    assert!((v0.value - 71.0).abs() < 0.1, "{v0:?}");
    assert!(v0.lower95 <= 71.0 && 71.0 <= v0.upper95, "{v0:?}");
    assert_eq!(fit.correlations.len(), 2);
}
