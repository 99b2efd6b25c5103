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
use sizing::inverse::identify::{identify_grid, identify_grid_search, identify_with, IdentifyOptions, V0_PATH};
use sizing::inverse::levenberg::LmStop;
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
    recording_on(seed, v0_ml, &[], 1.0)
}

/// A recording made on the coarse mesh changed by `mesh`, pressure noise σ_p.
fn recording_on(seed: u64, v0_ml: f64, mesh: &[&str], sigma_p: f64) -> Recording {
    let mut sets = vec![
        format!("balloon.thickness={H_TRUE}"),
        "inflation.increments=9".to_string(),
        format!("inflation.v0_ml={v0_ml}"),
    ];
    sets.extend(mesh.iter().map(|s| s.to_string()));
    let truth = coarse(&sets.iter().map(String::as_str).collect::<Vec<_>>());
    let model = Model::from_problem(&truth).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&truth), &mut |_| {});
    assert!(curve.failure.is_none());
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    synthetic_recording(&ModelCurve::new(&curve, &sens), 60, sigma_p, 0.2, seed)
}

fn with(profile: bool, mesh_control: bool) -> IdentifyOptions {
    IdentifyOptions {
        noise: None,
        profile,
        mesh_control,
        control_ratio: None,
        precision: None,
    }
}

#[test]
fn gradient_fit_recovers_the_thickness_with_an_interval_that_covers_it() {
    let rec = recording(7, 69.75);
    let problem = coarse(&[]);
    let paths = vec!["balloon.thickness".to_string()];
    let fit = identify_with(&problem, &rec, &paths, &[0.03], &with(true, false)).unwrap();
    let h = &fit.parameters[0];
    assert!((h.value / H_TRUE - 1.0).abs() < 0.02, "{h:?}");
    assert!(h.lower95 <= H_TRUE && H_TRUE <= h.upper95, "{h:?}");
    // Without the mesh control the reported interval is the noise interval.
    assert_eq!((h.lower95, h.upper95), (h.noise_lower95, h.noise_upper95));
    // p ∝ H at fixed shape, so the residuals are e^φ f − y in φ = ln H: the profile is
    // quadratic up to terms of relative size σ_φ ≈ 1e-3, far inside the 10 % flag; its
    // ends bracket the estimate and agree with Gauss–Newton's to 10 % of the width.
    let (lo, hi) = (h.profile_lower95.unwrap(), h.profile_upper95.unwrap());
    let width = h.noise_upper95 - h.noise_lower95;
    assert!(lo < h.value && h.value < hi, "{h:?}");
    assert!((lo - h.noise_lower95).abs() < 0.1 * width && (hi - h.noise_upper95).abs() < 0.1 * width);
    assert!(!h.nonlinear, "{h:?}");
    // One parameter: each profile point is one solve; the Gauss–Newton end is within
    // Q_TOL of the root or one Illinois step away: ≤ 3 per side.
    assert!(fit.profile_forward_solves <= 6, "{}", fit.profile_forward_solves);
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
    let fit_solves = fit.forward_solves - fit.profile_forward_solves;
    assert!(fit_solves <= 10, "{fit_solves} forward solves");
    // The fitted curve's band brackets the curve itself.
    let end = fit.curve.last().unwrap();
    assert!(end.pressure_lower95 < end.pressure_mmHg && end.pressure_mmHg < end.pressure_upper95);
}

/// The stopping rule (Bates and Watts' relative offset below 1 %, inverse/identify.rs):
/// at the optimum the Gauss–Newton step's predicted gain is below the threshold, so a fit
/// started at its own answer takes no step (one forward solve) and returns that answer;
/// and the record of the first fit shows its solves in order, each accepted one lowering
/// ½χ². A rule that measured the damped step, or one that needed a last tiny step to be
/// tried, would spend solves here.
#[test]
fn a_fit_started_at_its_own_optimum_stops_without_a_step() {
    let rec = recording(7, 69.75);
    let problem = coarse(&[]);
    let paths = vec!["balloon.thickness".to_string()];
    let fit = identify_with(&problem, &rec, &paths, &[0.03], &with(false, false)).unwrap();
    let h = fit.parameters[0].value;
    assert_eq!(fit.evaluations.len(), fit.forward_solves);
    assert!(fit.evaluations.iter().all(|e| e.stage == "fit"));
    assert_eq!(fit.evaluations[0].theta, vec![0.03]);
    // The accepted solves are those below every earlier cost (a running minimum).
    let mut lowest = f64::INFINITY;
    let accepted: Vec<f64> = fit
        .evaluations
        .iter()
        .filter_map(|e| e.half_chi2)
        .filter(|&c| {
            let lower = c < lowest;
            lowest = lowest.min(c);
            lower
        })
        .collect();
    assert!(accepted.len() >= 2, "{:?}", fit.evaluations);
    let last = fit
        .evaluations
        .iter()
        .rev()
        .find(|e| e.half_chi2 == accepted.last().copied());
    assert_eq!(last.unwrap().theta, vec![h]);
    let again = identify_with(&problem, &rec, &paths, &[h], &with(false, false)).unwrap();
    assert_eq!(again.forward_solves, 1, "{:?}", again.evaluations);
    assert_eq!(again.parameters[0].value, h);
}

/// A precision (the grid search's notion: the step left below it) ends the fit sooner,
/// and where it ends lies within that precision of the fully converged answer. The
/// precision here is the grid test's 0.0005 mm; the fit from 0.03 mm moves by ~0.012 mm
/// in its first step (p ∝ H: the Gauss–Newton step in ln H is near exact), so the step
/// left after it is far below 0.0005 while the relative offset (1 % of σ_H, ~1e-6 mm)
/// asks one more solve. The Gauss–Newton step left estimates the distance to the optimum
/// to its quadratic term, (step/H)² H ≈ 1e-5 of 0.0005 here: the bound is the precision.
#[test]
fn a_fit_asked_for_a_precision_stops_within_it_in_fewer_solves() {
    let rec = recording(7, 69.75);
    let problem = coarse(&[]);
    let paths = vec!["balloon.thickness".to_string()];
    let full = identify_with(&problem, &rec, &paths, &[0.03], &with(false, false)).unwrap();
    let precision = 0.0005;
    let coarse_fit = IdentifyOptions {
        precision: Some(vec![precision]),
        ..with(false, false)
    };
    let fit = identify_with(&problem, &rec, &paths, &[0.03], &coarse_fit).unwrap();
    assert_eq!(fit.stopped, Some(LmStop::Precision), "{:?}", fit.evaluations);
    let (h, h_full) = (fit.parameters[0].value, full.parameters[0].value);
    assert!((h - h_full).abs() <= precision, "{h} against {h_full}");
    assert!(
        fit.forward_solves < full.forward_solves,
        "{} against {}",
        fit.forward_solves,
        full.forward_solves
    );
    // One precision per parameter, positive: refused before any solve otherwise.
    for bad in [vec![], vec![precision, precision], vec![0.0], vec![f64::NAN]] {
        let options = IdentifyOptions {
            precision: Some(bad.clone()),
            ..with(false, false)
        };
        let err = identify_with(&problem, &rec, &paths, &[0.03], &options).unwrap_err();
        assert!(err.to_string().starts_with("precision:"), "{bad:?}: {err}");
    }
}

#[test]
fn grid_search_baseline_finds_the_thickness_to_its_precision() {
    let rec = recording(8, 69.75);
    let problem = coarse(&[]);
    let fit = identify_grid(&problem, &rec, "balloon.thickness", 0.03, 0.01, 0.0005, None).unwrap();
    let h = fit.parameters[0].value;
    // The step halves from 0.01 mm until a level at or below 0.0005 mm finds no better
    // neighbour: the last level is 0.0003125 mm and the objective's minimum lies within it
    // of the answer. The minimum itself sits off H_TRUE by the noise's share (the
    // gradient fit's interval on such recordings is ~±0.3 % of H): the bound 0.0005 mm
    // covers both (0.0003125 + 0.003 H = 0.00044 mm).
    assert!((h - H_TRUE).abs() <= 0.0005, "{h}");
    assert!(fit.forward_solves >= 5);
    // No θ is solved twice: the grid's record holds distinct values, then the
    // re-evaluation at the optimum for its interval (not counted as a solve).
    let grid: Vec<f64> = fit.evaluations.iter().map(|e| e.theta[0]).collect();
    let (last, searched) = grid.split_last().unwrap();
    for (i, a) in searched.iter().enumerate() {
        assert!(
            searched[..i].iter().all(|b| (a - b).abs() > 1e-12),
            "{a} solved twice: {grid:?}"
        );
    }
    assert_eq!(*last, h);
    assert_eq!(fit.forward_solves, searched.len());
    // A precision of zero would halve the step forever: refused before any solve.
    let err = identify_grid(&problem, &rec, "balloon.thickness", 0.03, 0.01, 0.0, None).unwrap_err();
    assert!(err.to_string().contains("precision (0)"), "{err}");
}

/// The study's search generalised to two parameters (`grid::identify_grid_search`): the
/// thickness with V0 freed, on the recording of the V0 test below (V0 = 71.0 ml).
#[test]
fn grid_search_on_thickness_and_v0_ends_at_a_poll_with_no_better_neighbour() {
    let rec = recording(9, 71.0);
    let problem = coarse(&["inflation.increments=8"]);
    let paths = vec!["balloon.thickness".to_string(), V0_PATH.to_string()];
    let (steps, precisions) = ([0.005, 1.0], [0.00125, 0.25]);
    let options = with(false, false);
    let fit = identify_grid_search(&problem, &rec, &paths, &[0.035, 69.75], &steps, &precisions, &options).unwrap();
    let (h, v0) = (fit.parameters[0].value, fit.parameters[1].value);
    // Both steps halve twice together, to 0.00125 mm and 0.25 ml, the first levels at or
    // below their precisions (coarse, to keep the test's ~20 solves short). The answer is a lattice point whose four
    // neighbours at those steps were all solved (and none was better, or it would have
    // moved): the record must hold them.
    let last = [0.005 / 4.0, 1.0 / 4.0];
    let solved: Vec<&[f64]> = fit.evaluations.iter().map(|e| e.theta.as_slice()).collect();
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9 * y.abs());
    for (j, step) in last.iter().enumerate() {
        for sign in [-1.0, 1.0] {
            let mut neighbour = vec![h, v0];
            neighbour[j] += sign * step;
            assert!(
                solved.iter().any(|t| near(t, &neighbour)),
                "neighbour {neighbour:?} of the answer not polled: {solved:?}"
            );
        }
    }
    // The Err_p·Err_d minimum lies within the last step of the answer on a unimodal
    // objective, and the minimum sits off the truth by the noise's share: the gradient
    // fit's intervals on this recording are ~±0.3 % of H and ~±0.1 ml of V0 (the test
    // below); so last step + that: 0.00125 + 0.00013 mm and 0.25 + 0.1 ml.
    assert!((h - H_TRUE).abs() <= 0.0014, "{h}");
    assert!((v0 - 71.0).abs() <= 0.35, "{v0}");
    // Every θ once, then the re-evaluation at the optimum (not counted as a solve). A
    // warm-started solve that fails is retried cold and both count, so the solves are at
    // least the θ searched and at most twice as many.
    let (answer, searched) = solved.split_last().unwrap();
    for (i, a) in searched.iter().enumerate() {
        assert!(!searched[..i].iter().any(|b| near(a, b)), "{a:?} solved twice");
    }
    assert!(near(answer, &[h, v0]));
    assert!((searched.len()..=2 * searched.len()).contains(&fit.forward_solves));
    eprintln!("2-D grid: H {h}, V0 {v0}, {} solves", fit.forward_solves);
    // Steps and precisions: one per parameter, each positive; the error names the path.
    let err = identify_grid_search(&problem, &rec, &paths, &[0.035, 69.75], &steps, &[0.0005], &options).unwrap_err();
    assert!(
        err.to_string()
            .contains("2 parameters but 2 first steps and 1 precisions"),
        "{err}"
    );
    let err = identify_grid_search(
        &problem,
        &rec,
        &paths,
        &[0.035, 69.75],
        &[0.005, -1.0],
        &precisions,
        &options,
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("`inflation.v0_ml`: the first step (-1)"),
        "{err}"
    );
}

#[test]
fn v0_freed_as_a_nuisance_parameter_is_recovered_with_the_thickness() {
    // Recording made with V0 = 71.0 ml, fit started from the nominal 69.75 ml.
    let rec = recording(9, 71.0);
    // 8 increments: the Hermite interpolant must resolve the slack start, where the
    // curve bends sharply and V0 acts.
    let problem = coarse(&["inflation.increments=8"]);
    let paths = vec!["balloon.thickness".to_string(), "inflation.v0_ml".to_string()];
    let fit = identify_with(&problem, &rec, &paths, &[0.035, 69.75], &with(true, false)).unwrap();
    let (h, v0) = (&fit.parameters[0], &fit.parameters[1]);
    assert!((h.value / H_TRUE - 1.0).abs() < 0.02, "{h:?}");
    assert!((v0.value - 71.0).abs() < 0.1, "{v0:?}");
    assert!(v0.lower95 <= 71.0 && 71.0 <= v0.upper95, "{v0:?}");
    assert_eq!(fit.correlations.len(), 2);
    // The profile with the other parameter re-optimised: both ends found and around
    // the estimate (their agreement with Gauss–Newton is reported, not asserted: V0
    // acts through the curve's bend at the slack start, where nonlinearity is allowed).
    for p in [h, v0] {
        let (lo, hi) = (p.profile_lower95.unwrap(), p.profile_upper95.unwrap());
        assert!(lo < p.value && p.value < hi, "{p:?}");
    }
    eprintln!("V0 nuisance: {fit:#?}", fit = fit.parameters);
    eprintln!(
        "profile solves {} of {}",
        fit.profile_forward_solves, fit.forward_solves
    );
}

#[test]
fn mesh_control_widens_the_interval_to_cover_a_truth_from_a_finer_mesh() {
    // Truth on a finer mesh (32 around, 3 mm; 6 increments: with 9, or on 36 × 2.67 mm,
    // the slack start stalls, notes/status.md) with small pressure noise (0.2 mmHg), fit
    // on the coarse mesh (24, 4 mm): the fit is biased by the coarse mesh's error. The
    // control (36 around) stalls the same way and falls back to 32 around (ratio 4/3).
    let fine = [
        "balloon.n_around=32",
        "balloon.element_length=3.0",
        "inflation.increments=6",
    ];
    let rec = recording_on(11, 69.75, &fine, 0.2);
    let problem = coarse(&[]);
    let paths = vec!["balloon.thickness".to_string()];
    let fit = identify_with(&problem, &rec, &paths, &[0.03], &with(false, true)).unwrap();
    let h = &fit.parameters[0];
    eprintln!("{h:?} {:?}", fit.mesh_control);
    let control = fit.mesh_control.as_ref().unwrap();
    assert!(control.forward_solves >= 1);
    let bias = h.discretisation_bias.unwrap();
    // The control estimates the coarse mesh's error against the converged solution; the
    // truth's mesh is the control's, so the error that matters is 1 − (3/4)² ≈ 0.44 of it:
    // the estimated bias has the sign of the actual error and is larger in magnitude.
    let actual = h.value - H_TRUE;
    assert!(
        bias.signum() == actual.signum() && bias.abs() > actual.abs(),
        "{bias} vs {actual}"
    );
    // Before: the noise interval misses the truth (measured: a −1.5 % bias against a
    // ±0.12 % half-width with σ = 0.2 mmHg, a margin of 12 half-widths, so this holds
    // for any seed). After: the widened interval covers it.
    assert!(!(h.noise_lower95 <= H_TRUE && H_TRUE <= h.noise_upper95), "{h:?}");
    assert!(h.lower95 < h.noise_lower95 && h.noise_upper95 < h.upper95, "{h:?}");
    assert!(h.lower95 <= H_TRUE && H_TRUE <= h.upper95, "{h:?}");
}
