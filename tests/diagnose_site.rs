//! Diagnosis of site effects (issue 7) on the lumen-filled tube (balloon-in-site contact
//! is not robust yet).
//!
//! Source: issue 7. Goals: the pipeline names a planted stiff band (the site effect with
//! its own signature: the diameter lags while the pressure barely changes), keeps a
//! planted perivascular support among the explanations it cannot tell apart, and names
//! nothing on clean data (sensitivities: tests/site_sensitivities.rs).
//! Set-up: a coarse tube (16 around, 12 along, 1 through the wall: ~0.15 s a curve) filled
//! from 18.8 to 30 ml in 6 increments; recordings made on that mesh (no discretisation
//! control), σ = 1 mmHg and 0.2 mm.

use sizing::diagnose::{diagnose, DiagnoseOptions};
use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::synthetic::synthetic_observed;
use sizing::inverse::Recording;
use sizing::problem::{ObservationSpec, Problem};
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Curve, Model};

fn tube(extra: &[String]) -> Problem {
    let mut sets: Vec<String> = [
        "site.tube.n_around=16",
        "site.tube.n_along=12",
        "site.tube.n_radial=1",
        // to ~100 mmHg without a site effect (K̃ stays positive definite, so the Jacobian
        // is exact: tests/site_sensitivities.rs)
        "inflation.v_end_ml=28",
        "inflation.p_stop_mmhg=0",
        "inflation.increments=6",
        "solver.newton_tol=1e-11",
        "solver.volume_tol=1e-13",
        "output.vtk_every=0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend_from_slice(extra);
    Problem::from_toml(
        include_str!("../problems/tube_compliance.toml"),
        "tube_compliance.toml",
        &sets,
    )
    .unwrap()
}

fn solve(problem: &Problem) -> (Model, Curve) {
    let model = Model::from_problem(problem).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(problem), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    (model, curve)
}

fn recording(extra: &[String], seed: u64) -> Recording {
    let problem = tube(extra);
    let (model, curve) = solve(&problem);
    let sens = curve_sensitivities(&problem, &model, &curve, &[]).unwrap();
    synthetic_observed(
        &ModelCurve::new(&curve, &sens),
        50,
        1.0,
        0.2,
        seed,
        &ObservationSpec::default(),
    )
}

/// The recordings come from the fit mesh itself: no discretisation error to allow for.
fn options() -> DiagnoseOptions {
    DiagnoseOptions {
        discretisation_control: false,
        ..DiagnoseOptions::default()
    }
}

fn summary(d: &sizing::diagnose::Diagnosis) -> Vec<(String, f64, bool)> {
    d.hypotheses
        .iter()
        .map(|h| (h.effect.clone(), h.delta_aic, h.passes))
        .collect()
}

/// The diagnosis of a recording with `planted` (seed `seed`), asserted to name the band.
fn band_named(label: &str, planted: &[String], seed: u64) -> sizing::diagnose::Diagnosis {
    let rec = recording(planted, seed);
    let d = diagnose(&tube(&[]), &rec, &options()).unwrap();
    eprintln!(
        "{label}: verdict {} equivalent {:?}: {:?}",
        d.verdict,
        d.equivalent,
        summary(&d)
    );
    assert_eq!(d.verdict, "stiff_band", "{:?}", summary(&d));
    let h = &d.hypotheses[0];
    eprintln!("{label}: {:?} {:?}", h.params, h.intervals95);
    d
}

/// Whether the 95 % interval of `path` in the verdict's hypothesis covers `truth`.
fn covers(h: &sizing::diagnose::Hypothesis, path: &str, truth: f64) -> bool {
    let [lo, hi] = h.intervals95[path];
    lo <= truth && truth <= hi
}

/// Source: issue 7. Goal: a planted stiff band is named, and nothing on clean data.
/// Set-up: the tube above, a band twice as stiff (a = 1), 10 mm wide, at the section.
/// Expected: stiff_band, with the planted a and centre inside their 95 % intervals. Not a
/// tolerance on a itself: with its centre free, a band's amplitude and centre trade off
/// along a ridge of χ² (a = 1.60 at |z_c| = 4.1 mm fits this recording as well as the
/// truth: χ² 116.7 against 119.1 with the centre held at the section), which the
/// intervals carry.
#[test]
fn the_pipeline_names_a_planted_stiff_band_and_nothing_on_clean_data() {
    let problem = tube(&[]);
    // Twice as stiff over 10 mm at the section: the section's diameter lags by ~0.8 mm
    // (4 σ) at 22 ml while the pressure rises by a few mmHg.
    let d = band_named("band", &["site.band.factor=1".into()], 31);
    let h = &d.hypotheses[0];
    assert!(covers(h, "site.band.factor", 1.0), "{:?}", h.intervals95);
    assert!(covers(h, "site.band.z_mm", 0.0), "{:?}", h.intervals95);
    let clean = recording(&[], 32);
    let d = diagnose(&problem, &clean, &options()).unwrap();
    eprintln!("clean: verdict {}: {:?}", d.verdict, summary(&d));
    assert_eq!(d.verdict, "none", "{:?}", summary(&d));
    assert_in_short(&d);
}

/// Source: issue 7 ("which place"). Goal: a band off the measured section is named, its
/// centre fitted, and the planted band is inside the intervals (a band at the section,
/// its amplitude alone fitted, gave a = 0.41 for this recording: a confident wrong
/// amplitude). Set-up: the tube above, a = 1, 10 mm wide, centred 6 mm from the section
/// (the section 1 mm inside its edge). Expected: stiff_band, |z_c| off its bound, a and
/// z_c covering 1 and 6 mm; the report's runner-up line as `assert_runner_up_line`.
#[test]
fn a_band_off_the_section_is_named_with_its_centre() {
    let d = band_named(
        "band at 6 mm",
        &["site.band.factor=1".into(), "site.band.z_mm=6".into()],
        33,
    );
    let h = &d.hypotheses[0];
    assert!(
        h.params["site.band.z_mm"] > 0.0,
        "centre at the section: {:?}",
        h.params
    );
    assert!(covers(h, "site.band.factor", 1.0), "{:?}", h.intervals95);
    assert!(covers(h, "site.band.z_mm", 6.0), "{:?}", h.intervals95);
    assert_runner_up_line(&d);
    assert_in_short(&d);
}

/// The report's minute read: the verdict's story in one sentence (or that the baseline
/// stands), and the wall's E as refitted with the effect beside the baseline's, in the
/// precision the report prints.
fn assert_in_short(d: &sizing::diagnose::Diagnosis) {
    let report = sizing::diagnose::report::markdown(d);
    let line = |start: &str| report.lines().find(|l| l.starts_with(start)).unwrap_or("").to_string();
    let sentence = line("**In one sentence:**");
    let baseline_e = format!("site.wall.E = {:.5}", d.baseline.params["site.wall.E"]);
    if d.verdict == "none" {
        assert!(sentence.contains("baseline model stands"), "{report}");
        assert!(line("**Parameters:**").contains(&baseline_e), "{report}");
        return;
    }
    let h = d.hypotheses.iter().find(|h| h.effect == d.verdict).unwrap();
    assert!(sentence.contains(&h.story), "{report}");
    let refit_e = format!("site.wall.E = {:.5}", h.fit.as_ref().unwrap().params["site.wall.E"]);
    let corrected = line("**Parameters, corrected:**");
    assert!(
        corrected.contains(&refit_e) && corrected.contains(&baseline_e),
        "{report}"
    );
    assert!(
        line("**Improvement:**").contains(&format!("ΔAIC {:.1}", h.delta_aic)),
        "{report}"
    );
}

/// The report's runner-up line names exactly the other passing candidates that are not
/// equivalent and lie within `RUNNER_UP_AIC` of the verdict (no line when there are none).
fn assert_runner_up_line(d: &sizing::diagnose::Diagnosis) {
    let report = sizing::diagnose::report::markdown(d);
    let line = report.lines().find(|l| l.starts_with("Also passing")).unwrap_or("");
    let verdict = &d.hypotheses[0];
    for other in d.hypotheses.iter().skip(1) {
        let named = line.contains(&format!("{} (", other.effect));
        let close = other.delta_aic - verdict.delta_aic < sizing::diagnose::report::RUNNER_UP_AIC;
        let expected = other.passes && close && !d.equivalent.contains(&other.effect);
        assert_eq!(named, expected, "{}: {line}", other.effect);
    }
}

#[test]
fn a_planted_support_is_named_or_kept_equivalent_with_a_separating_measurement() {
    let problem = tube(&[]);
    // k = 0.003 MPa/mm, 45 % of this wall's E h/R² at small strain. With E refitted, what
    // is left of a linear foundation is an upward bend of p(V), which strain stiffening
    // also makes: the two may come out equivalent; then the report must say where they
    // differ.
    let rec = recording(&["site.support.k=0.003".into()], 21);
    let d = diagnose(&problem, &rec, &options()).unwrap();
    eprintln!(
        "support: verdict {} equivalent {:?}: {:?}",
        d.verdict,
        d.equivalent,
        summary(&d)
    );
    let named = d.verdict == "support" || d.equivalent.iter().any(|e| e == "support");
    assert!(named, "{:?}", summary(&d));
    // Stiffening passes 4.3 units behind here: the runner-up line is not empty.
    assert_runner_up_line(&d);
    if d.verdict == "support" {
        let k = d.hypotheses[0].params["site.support.k"];
        assert!((k / 0.003 - 1.0).abs() < 0.3, "fitted k = {k}");
    }
    if !d.equivalent.is_empty() {
        assert!(!d.separation.is_empty(), "equivalent without a separating measurement");
    }
}
