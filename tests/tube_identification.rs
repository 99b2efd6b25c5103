//! Sensitivities with respect to the wall's constants, and the wall stiffness identified
//! from a synthetic recording of the tube alone (study test 2 set-up, coarse mesh).
//!
//! Source: issue 4. Goal: the KKT sensitivities are right for the hex8 wall too, and
//! Gauss–Newton recovers E. Set-up: the 20 mm tube, 16 around, 8 along, 2 through the
//! wall, filled to 26 ml. Expected: the Hencky energy is linear in E at fixed ν (μ and κ
//! both ∝ E), so the equilibrium shape does not depend on E and dp/dE = p/E, dd/dE = 0
//! exactly; dp/dν against central differences of whole solves to 1e-5; E recovered within
//! 2 % from pressure σ = 1 mmHg and diameter σ = 0.2 mm.

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::identify::identify_gradient;
use sizing::inverse::synthetic::synthetic_recording;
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
