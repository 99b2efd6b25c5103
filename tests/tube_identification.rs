//! Sensitivities with respect to the wall's constants, and the wall stiffness identified
//! from a synthetic recording of the tube alone (study test 2 set-up, coarse mesh); V0
//! freed as a nuisance; the pressure–diameter band against a Monte-Carlo over the
//! covariance.
//!
//! Source: issue 4. Goal: the KKT sensitivities are right for the hex8 wall too, and
//! Gauss–Newton recovers E. Set-up: the 20 mm tube, 16 around, 8 along, 2 through the
//! wall, filled to 26 ml. Expected: the Hencky energy is linear in E at fixed ν (μ and κ
//! both ∝ E), so the equilibrium shape does not depend on E and dp/dE = p/E, dd/dE = 0
//! exactly; dp/dν against central differences of whole solves to 1e-5; E recovered within
//! 2 % from pressure σ = 1 mmHg and diameter σ = 0.2 mm.

use sizing::inverse::band::{pressure_at_diameter, pressure_gradient_at_fixed_diameter};
use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::identify::{identify_gradient, Evaluator, Identification};
use sizing::inverse::levenberg::LmStop;
use sizing::inverse::synthetic::synthetic_recording;
use sizing::inverse::Recording;
use sizing::problem::Problem;
mod common;
use common::solve as run;

fn tube(extra: &[String]) -> Problem {
    let mut sets: Vec<String> = [
        "site.tube.n_around=16",
        "site.tube.n_along=8",
        "output.vtk_every=0",
        "inflation.p_stop_mmhg=0",
        "inflation.v_end_ml=26",
        "inflation.increments=5",
        "solver.newton_tol=1e-10",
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

#[test]
fn wall_modulus_and_poisson_sensitivities() {
    let problem = tube(&[]);
    let (model, curve) = run(&problem);
    let paths = vec!["site.wall.E".to_string(), "site.wall.nu".to_string()];
    let sens = curve_sensitivities(&problem, &model, &curve, &paths).unwrap();
    let e = 0.55;
    let nu = 0.45;
    let h = 1e-4;
    let (_, plus) = run(&tube(&[format!("site.wall.nu={}", nu + h)]));
    let (_, minus) = run(&tube(&[format!("site.wall.nu={}", nu - h)]));
    for k in 1..curve.points.len() {
        let p = curve.points[k].pressure_mmhg;
        // Linear in E: the residual derivative is exact up to rounding.
        assert!(
            (sens.params[0].pressure_mmhg[k] / (p / e) - 1.0).abs() < 1e-7,
            "dp/dE at {k}"
        );
        assert!(
            sens.params[0].diameter_mm[k].abs() < 1e-7 * curve.points[k].diameter_mm / e,
            "dd/dE at {k}"
        );
        // Newton at 1e-10 relative: FD noise 1e-10/1e-4 = 1e-6 of p; truncation O(h²).
        let fd = (plus.points[k].pressure_mmhg - minus.points[k].pressure_mmhg) / (2.0 * h);
        assert!(
            (sens.params[1].pressure_mmhg[k] - fd).abs() < 1e-5 * p / nu,
            "dp/dν at {k}: {} vs {fd}",
            sens.params[1].pressure_mmhg[k]
        );
        let fd_d = (plus.points[k].diameter_mm - minus.points[k].diameter_mm) / (2.0 * h);
        let d = curve.points[k].diameter_mm;
        assert!(
            (sens.params[1].diameter_mm[k] - fd_d).abs() < 1e-5 * d / nu,
            "dd/dν at {k}: {} vs {fd_d}",
            sens.params[1].diameter_mm[k]
        );
    }
}

#[test]
fn wall_modulus_is_recovered_from_a_noisy_tube_recording() {
    let truth = tube(&["site.wall.E=0.7".into(), "inflation.increments=8".into()]);
    let (model, curve) = run(&truth);
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    let rec = synthetic_recording(&ModelCurve::new(&curve, &sens), 50, 1.0, 0.2, 3);
    let fit = identify_gradient(&tube(&[]), &rec, &["site.wall.E".to_string()], &[0.4], None).unwrap();
    let e = &fit.parameters[0];
    assert!((e.value / 0.7 - 1.0).abs() < 0.02, "{e:?}");
    assert!(e.lower95 <= 0.7 && 0.7 <= e.upper95, "{e:?}");
}

/// A recording of the coarse tube at E = 0.7 MPa with its lumen volume V0 = 18.80 + 3 ml
/// (7.2 ml delivered, as in `tube`), 50 samples, σ = 1 mmHg / 0.2 mm.
fn recording_v0_off() -> Recording {
    let truth = tube(&[
        "site.wall.E=0.7".into(),
        "inflation.increments=8".into(),
        "inflation.v0_ml=21.8".into(),
        "inflation.v_end_ml=29".into(),
    ]);
    let (model, curve) = run(&truth);
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    synthetic_recording(&ModelCurve::new(&curve, &sens), 50, 1.0, 0.2, 5)
}

/// The fit problem: the truth's mesh and increments (with 5 increments the Hermite
/// interpolation error biased E by −0.8 % and the noise interval missed 0.7 MPa by 0.1 %;
/// the mesh control, which refines the increments too, is what covers that).
fn fit_problem() -> Problem {
    tube(&["inflation.increments=8".into()])
}

fn fit_e_and_v0(rec: &Recording) -> Identification {
    let paths = ["site.wall.E".to_string(), "inflation.v0_ml".to_string()];
    // V0 starts at the problem's 18.80 ml: 3 ml off.
    identify_gradient(&fit_problem(), rec, &paths, &[0.4, 18.8], None).unwrap()
}

#[test]
fn v0_off_by_3_ml_is_freed_and_recovered_with_the_wall_modulus() {
    let fit = fit_e_and_v0(&recording_v0_off());
    let (e, v0) = (&fit.parameters[0], &fit.parameters[1]);
    // Same mesh and increments as the truth: only the noise separates them; 2 % on E is the target, and the diameter (which does not
    // depend on E for this wall) pins V0 to a few hundredths of a ml: 0.1 ml bound.
    assert!((e.value / 0.7 - 1.0).abs() < 0.02, "{e:?}");
    assert!(e.lower95 <= 0.7 && 0.7 <= e.upper95, "{e:?}");
    assert!((v0.value - 21.8).abs() < 0.1, "{v0:?}");
    assert!(v0.lower95 <= 21.8 && 21.8 <= v0.upper95, "{v0:?}");
    // Two parameters, nearly linear in (ln E, V0): a handful of LM iterations.
    assert!(fit.forward_solves <= 12, "{}", fit.forward_solves);
}

/// The covariance of φ = (ln E, V0) rebuilt from the reported intervals and correlation
/// (no mesh control: the reported interval is the Gauss–Newton one, φ ± 1.96 σ).
fn covariance(fit: &Identification) -> [[f64; 2]; 2] {
    let e = &fit.parameters[0];
    let v0 = &fit.parameters[1];
    let s = [
        (e.upper95.ln() - e.lower95.ln()) / (2.0 * 1.959964),
        (v0.upper95 - v0.lower95) / (2.0 * 1.959964),
    ];
    let r = fit.correlations[0][1];
    [[s[0] * s[0], r * s[0] * s[1]], [r * s[0] * s[1], s[1] * s[1]]]
}

#[test]
fn pressure_diameter_band_matches_a_monte_carlo_over_the_covariance() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let rec = recording_v0_off();
    let fit = fit_e_and_v0(&rec);
    let c = covariance(&fit);
    // Cholesky of the 2 × 2 covariance.
    let l00 = c[0][0].sqrt();
    let l10 = c[1][0] / l00;
    let l11 = (c[1][1] - l10 * l10).max(0.0).sqrt();
    let paths = vec!["site.wall.E".to_string(), "inflation.v0_ml".to_string()];
    let problem = fit_problem();
    let noise = Some(sizing::inverse::compare::Noise {
        pressure_mmhg: fit.noise_pressure_mmHg,
        diameter_mm: fit.noise_diameter_mm,
    });
    let mut ev = Evaluator::new(&problem, &rec, paths.clone(), noise);
    let theta: Vec<f64> = fit.parameters.iter().map(|p| p.value).collect();
    let centre = ev.evaluate(&theta, true).unwrap().model_curve;
    // Three points of the reported band, inside the curve's diameter range.
    let pd = &fit.pressure_diameter;
    let picks: Vec<_> = [0.4, 0.7, 0.9]
        .iter()
        .map(|f| &pd[(f * (pd.len() - 1) as f64) as usize])
        .collect();
    let gradients: Vec<[f64; 2]> = picks
        .iter()
        .map(|b| {
            let g = pressure_gradient_at_fixed_diameter(&centre.at(b.volume_ml).unwrap()).unwrap();
            [g[0] * theta[0], g[1]] // per ln E, per ml
        })
        .collect();
    let p_hat: Vec<f64> = picks
        .iter()
        .map(|b| pressure_at_diameter(&centre, b.diameter_mm).unwrap())
        .collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(17);
    let n = 32;
    let (mut dev_nl, mut dev_lin) = (vec![Vec::new(); 3], vec![Vec::new(); 3]);
    let mut z_sq = 0.0;
    for _ in 0..n {
        let (z0, z1): (f64, f64) = (StandardNormal.sample(&mut rng), StandardNormal.sample(&mut rng));
        z_sq += z0 * z0;
        let d = [l00 * z0, l10 * z0 + l11 * z1];
        let sample = ev.evaluate(&[theta[0] * d[0].exp(), theta[1] + d[1]], false).unwrap();
        for k in 0..3 {
            let p = pressure_at_diameter(&sample.model_curve, picks[k].diameter_mm).unwrap();
            dev_nl[k].push(p - p_hat[k]);
            dev_lin[k].push(gradients[k][0] * d[0] + gradients[k][1] * d[1]);
        }
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    eprintln!("RMS of the ln E draws in σ: {:.3}", (z_sq / n as f64).sqrt());
    for k in 0..3 {
        let diff: Vec<f64> = dev_nl[k].iter().zip(&dev_lin[k]).map(|(a, b)| a - b).collect();
        // Sample by sample, the solves agree with the delta method's linearisation: at
        // fixed diameter p = E f(d) exactly (the Hencky energy is linear in E) and V0
        // does not enter, so the only departure is e^δ − 1 − δ ≈ δ²/2 with δ ~ σ_lnE
        // (< 2 %): below 5 % of the spread. A wrong V0 or chain-rule term would leave
        // dp/dV·δV0 here, tens of percent of it.
        assert!(
            rms(&diff) < 0.05 * rms(&dev_lin[k]),
            "point {k}: {} vs {}",
            rms(&diff),
            rms(&dev_lin[k])
        );
        // The band: half-width 1.96 σ_p against the Monte-Carlo spread (RMS about the
        // centre, as the mean deviation is zero to first order): the RMS over 32 normal
        // samples has a relative standard error 1/√64 = 12.5 %, so 40 % (3.2 errors).
        let sigma_band = (picks[k].pressure_upper95 - picks[k].pressure_mmHg) / 1.959964;
        let ratio = rms(&dev_nl[k]) / sigma_band;
        assert!((ratio - 1.0).abs() < 0.4, "point {k}: Monte-Carlo σ / band σ = {ratio}");
        eprintln!("point {k}: d = {:.3} mm, p = {:.3} mmHg, band σ {sigma_band:.4}, MC σ ratio {ratio:.3}, nonlinearity {:.4}", picks[k].diameter_mm, p_hat[k], rms(&diff) / rms(&dev_lin[k]));
    }
}

/// Source: issue 4 ("a plain warning when parameters are not identifiable from the given
/// signals, e.g. wall E with an outer support at small strain"). Goal: the fit says so
/// rather than reporting two numbers. Set-up: the coarse tube filled from its 18.85 ml to
/// 20 ml (≈ 3 % radial strain), an elastic foundation k = 0.0066 MPa/mm (about the wall's
/// own radial stiffness E t/R² = 0.55 · 1.2/10² MPa/mm), 40 samples, σ = 1 mmHg /
/// 0.2 mm; E and k fitted together from 0.5 MPa and 0.005 MPa/mm. Expected: at small
/// strain wall and support both add a radial stiffness linear in the displacement, so
/// only E t/R² + k is seen: ln E and ln k correlate near −1 (−1.000 measured), past the
/// 0.95 flag, with a warning naming both paths, and the intervals span decades; the fit
/// stops once the determined combination has converged (`LmStop::IdentifiablePartConverged`).
#[test]
fn wall_modulus_and_outer_support_at_small_strain_are_flagged_not_identifiable() {
    let small = |k: f64| tube(&["inflation.v_end_ml=20".into(), format!("site.support.k={k}")]);
    let truth = small(0.0066);
    let (model, curve) = run(&truth);
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    let rec = synthetic_recording(&ModelCurve::new(&curve, &sens), 40, 1.0, 0.2, 5);
    let paths = ["site.wall.E".to_string(), "site.support.k".to_string()];
    let fit = identify_gradient(&small(0.005), &rec, &paths, &[0.5, 0.005], None).unwrap();
    let correlation = fit.correlations[0][1];
    assert!(correlation < -0.95, "correlation {correlation}");
    assert!(
        fit.warnings.iter().any(|w| w.contains("site.wall.E")
            && w.contains("site.support.k")
            && w.contains("not separately identifiable")),
        "{:?}",
        fit.warnings
    );
    let e = &fit.parameters[0];
    assert!(e.upper95 / e.lower95 > 10.0, "{e:?}");
    // The fit ends once E t/R² + k, what the data see, has converged, instead of crawling
    // along the valley to the iteration limit (40 solves before that rule, session 10),
    // and says so: the loop goes on only while the data prefer another point along the
    // valley by more than a 1σ move (16 solves measured; 20 is half the crawl's 40 and
    // leaves room).
    assert_eq!(fit.stopped, Some(LmStop::IdentifiablePartConverged));
    assert!(
        fit.warnings.iter().any(|w| w.contains("not determined")),
        "{:?}",
        fit.warnings
    );
    eprintln!("support and E: {} solves", fit.forward_solves);
    assert!(fit.forward_solves <= 20, "{} solves", fit.forward_solves);
}
