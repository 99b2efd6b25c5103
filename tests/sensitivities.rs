//! Sensitivities of pressure and diameter against central finite differences of whole
//! solves.
//!
//! Source: issue 4 (exact sensitivities). Goal: the one-solve-per-parameter derivatives
//! from the factored KKT system equal d(p, d)/dθ of the converged curve. Set-up: the
//! free inflation on a coarse mesh (24 around, 4 mm along), parameters balloon
//! thickness, one Ogden modulus, and the delivered volume (dp/dV, which also gives
//! d/dV0). Expected: relative agreement 1e-5 where every Gauss point keeps its regime
//! between θ ± h (the taut part of the curve, above 74 ml).

use sizing::inverse::{curve_sensitivities, CurveSensitivities};
use sizing::material::{MembraneLaw, Regime};
use sizing::problem::Problem;
mod common;
use common::solve;
use sizing::{Curve, Model};

fn coarse(extra: &[String]) -> Problem {
    let mut sets: Vec<String> = [
        "balloon.n_around=24",
        "balloon.element_length=4.0",
        "solver.newton_tol=1e-10",
        "solver.volume_tol=1e-13",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend_from_slice(extra);
    Problem::from_toml(
        include_str!("../problems/ptsx405_free.toml"),
        "ptsx405_free.toml",
        &sets,
    )
    .unwrap()
}

/// No Gauss point wrinkled or slack: the relaxed energy is C² there, so finite
/// differences of the whole solve are smooth in θ.
fn all_taut(model: &Model, x: &[[f64; 3]]) -> bool {
    model.elements.iter().all(|e| {
        e.gauss_strains(&e.nodes.map(|n| x[n]))
            .iter()
            .all(|c| model.law.regime(*c) == Regime::Taut)
    })
}

fn assert_close(what: &str, analytic: f64, fd: f64, scale: f64) {
    // Newton stops at 1e-10 relative, so the FD quotient carries ~1e-10/1e-4 = 1e-6 noise;
    // truncation is O(h²) = 1e-8 relative: 1e-5 leaves a wide margin while catching any
    // missing term (a dropped ∂r/∂θ or curvature term is an O(1) error).
    assert!(
        (analytic - fd).abs() <= 1e-5 * scale,
        "{what}: analytic {analytic:e}, finite difference {fd:e}"
    );
}

/// Central differences of whole solves of `make(θ ± h)` against the analytic column
/// `param` at every taut point of `curve`, scales p and d per `per` of θ; the points checked.
fn check_taut_points(
    make: &dyn Fn(&[String]) -> Problem,
    (model, curve, sens): (&Model, &Curve, &CurveSensitivities),
    (path, param): (&str, usize),
    (value, h, per): (f64, f64, f64),
) -> usize {
    let (_, plus) = solve(&make(&[format!("{path}={}", value + h)]));
    let (_, minus) = solve(&make(&[format!("{path}={}", value - h)]));
    let mut checked = 0;
    for k in 1..curve.points.len() {
        if !all_taut(model, &curve.states[k]) {
            continue;
        }
        checked += 1;
        let fd_p = (plus.points[k].pressure_mmhg - minus.points[k].pressure_mmhg) / (2.0 * h);
        let fd_d = (plus.points[k].diameter_mm - minus.points[k].diameter_mm) / (2.0 * h);
        let s = &sens.params[param];
        let (p_scale, d_scale) = (curve.points[k].pressure_mmhg / per, curve.points[k].diameter_mm / per);
        assert_close(&format!("dp/d{path} at point {k}"), s.pressure_mmhg[k], fd_p, p_scale);
        assert_close(&format!("dd/d{path} at point {k}"), s.diameter_mm[k], fd_d, d_scale);
    }
    checked
}

#[test]
fn thickness_and_modulus_sensitivities_match_finite_differences() {
    let problem = coarse(&[]);
    let (model, curve) = solve(&problem);
    let paths = vec!["balloon.thickness".to_string(), "balloon.ogden.mu[1]".to_string()];
    let sens = curve_sensitivities(&problem, &model, &curve, &paths).unwrap();
    let mut checked = 0;
    for (param, value) in [(0, problem.balloon.thickness), (1, problem.balloon.ogden.mu[1])] {
        let (h, per) = (1e-4 * value.abs(), value.abs());
        checked += check_taut_points(
            &coarse,
            (&model, &curve, &sens),
            (&paths[param], param),
            (value, h, per),
        );
    }
    assert!(checked >= 2, "too few taut points checked: {checked}");
    // p ∝ H with the shape independent of H: dp/dH = p/H and dd/dH = 0 exactly.
    let last = curve.points.len() - 1;
    let dp_dh = sens.params[0].pressure_mmhg[last];
    assert!((dp_dh / (curve.points[last].pressure_mmhg / problem.balloon.thickness) - 1.0).abs() < 1e-8);
    assert!(sens.params[0].diameter_mm[last].abs() < 1e-6 * curve.points[last].diameter_mm / problem.balloon.thickness);
}

/// The same check with the diameter read on a cone (`observation.section_offset_mm` =
/// 29 mm: half-way down the 24.05 → 34.05 mm cone, r ≈ 11 mm), where the cones'
/// thickening H (R/r)^a acts on the diameter at first order. Parameters: the exponent a
/// at its null 0 (h = 1e-4 absolute, scales per unit a) and one Ogden modulus; the
/// tolerance is `assert_close`'s.
#[test]
fn sensitivities_of_a_diameter_read_on_the_cone_match_finite_differences() {
    let on_cone = |extra: &[String]| {
        let mut sets = vec!["observation.section_offset_mm=29".to_string()];
        sets.extend_from_slice(extra);
        coarse(&sets)
    };
    let problem = on_cone(&[]);
    let (model, curve) = solve(&problem);
    let paths = vec!["balloon.cone_thickening".to_string(), "balloon.ogden.mu[1]".to_string()];
    let sens = curve_sensitivities(&problem, &model, &curve, &paths).unwrap();
    let mu = problem.balloon.ogden.mu[1];
    let mut checked = 0;
    for (param, value, h, per) in [(0, 0.0, 1e-4, 1.0), (1, mu, 1e-4 * mu.abs(), mu.abs())] {
        checked += check_taut_points(
            &on_cone,
            (&model, &curve, &sens),
            (&paths[param], param),
            (value, h, per),
        );
    }
    assert!(checked >= 2, "too few taut points checked: {checked}");
    // The section lies on the cone (its diameter well below the body's 40 mm), where a
    // thicker cone stretches less: ∂d/∂a < 0 at first order, the body's is ~0 by symmetry.
    let last = curve.points.len() - 1;
    let end = curve.points[last].diameter_mm;
    assert!(end > 10.0 && end < 35.0, "cone section diameter {end} mm");
    let dd_da = sens.params[0].diameter_mm[last];
    assert!(dd_da < -1e-2, "dd/da on the cone {dd_da:e} mm");
}

/// Source: decisions.md, "A recording with further sections". Goal: a further section
/// (`observation.extra_sections_mm`) is the main section's reading moved there, with the
/// same derivatives, and the main section is left alone. Set-up: the coarse free
/// balloon with a further section on the cone (29 mm) against the same balloon with its
/// main section moved there, sensitivities to the cones' exponent a and an Ogden
/// modulus; then both read through a measurement chain with view scale errors.
/// Expected: equal values, volume slopes and parameter columns up to run-to-run
/// rounding (the two solves are one problem: a section does not enter the residual),
/// held to 1e-12 of each quantity's scale; the cone column itself is checked against
/// whole solves in `sensitivities_of_a_diameter_read_on_the_cone_match_finite_differences`.
#[test]
fn a_further_section_reads_what_the_section_moved_there_reads() {
    use sizing::inverse::compare::ModelCurve;
    use sizing::inverse::observation::observe;
    let paths = vec!["balloon.cone_thickening".to_string(), "balloon.ogden.mu[1]".to_string()];
    let run = |sets: &[&str]| {
        let problem = coarse(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        let (model, curve) = solve(&problem);
        let sens = curve_sensitivities(&problem, &model, &curve, &paths).unwrap();
        (problem, curve, sens)
    };
    let (_, moved_curve, moved) = run(&["observation.section_offset_mm=29"]);
    let (both_problem, both_curve, both) = run(&["observation.extra_sections_mm=[29]"]);
    let (_, main_curve, main) = run(&[]);
    assert_eq!(both_curve.points.len(), moved_curve.points.len());
    let close = |what: &str, a: f64, b: f64, scale: f64| {
        assert!((a - b).abs() <= 1e-12 * scale, "{what}: {a:e} vs {b:e}");
    };
    for (k, (b, m)) in both_curve.points.iter().zip(&moved_curve.points).enumerate() {
        let extra = b.extra_sections[0];
        close(&format!("AP at point {k}"), extra.ap_mm, m.diameter_ap_mm, 40.0);
        close(&format!("LAT at point {k}"), extra.lat_mm, m.diameter_lat_mm, 40.0);
        close(
            &format!("main at point {k}"),
            b.diameter_mm,
            main_curve.points[k].diameter_mm,
            40.0,
        );
        close(
            &format!("dd/dV at point {k}"),
            both.dd_extra_dv[0][0][k],
            moved.dd_ap_dv[k],
            1.0,
        );
        for (j, (bp, mp)) in both.params.iter().zip(&moved.params).enumerate() {
            let scale = 40.0 * (1.0 + mp.diameter_ap_mm[k].abs());
            close(
                &format!("dd_AP/dθ{j} at point {k}"),
                bp.extra_sections[0][0][k],
                mp.diameter_ap_mm[k],
                scale,
            );
            close(
                &format!("dd_LAT/dθ{j} at point {k}"),
                bp.extra_sections[0][1][k],
                mp.diameter_lat_mm[k],
                scale,
            );
            close(
                &format!("main dd/dθ{j} at point {k}"),
                bp.diameter_mm[k],
                main.params[j].diameter_mm[k],
                scale,
            );
        }
    }
    // Through the chain: the further section's recorded mean is the moved section's.
    let obs = sizing::problem::ObservationSpec {
        line_compliance_ml_per_mmhg: 0.004,
        ap_scale_error: 0.02,
        lat_scale_error: -0.01,
        ..both_problem.observation.clone()
    };
    let (mc_both, mc_moved) = (
        ModelCurve::new(&both_curve, &both),
        ModelCurve::new(&moved_curve, &moved),
    );
    for v in [74.3, 79.9, 82.1] {
        let (b, m) = (observe(&mc_both, v, &obs), observe(&mc_moved, v, &obs));
        close(
            &format!("observed at {v} ml"),
            b.extra_sections[0].diameter_mm,
            m.diameter_mm,
            40.0,
        );
        for (c, (x, y)) in b.extra_sections[0].dd.iter().zip(&m.dd).enumerate() {
            close(
                &format!("observed column {c} at {v} ml"),
                *x,
                *y,
                40.0 * (1.0 + y.abs()),
            );
        }
    }
}

#[test]
fn volume_slope_and_v0_sensitivity_match_finite_differences() {
    let problem = coarse(&[]);
    let (model, curve) = solve(&problem);
    let sens = curve_sensitivities(&problem, &model, &curve, &["inflation.v0_ml".to_string()]).unwrap();
    let last = curve.points.len() - 1;
    let v_end = problem.inflation.v_end_ml;
    let dv = 1e-3;
    let (_, plus) = solve(&coarse(&[format!("inflation.v_end_ml={}", v_end + dv)]));
    let (_, minus) = solve(&coarse(&[format!("inflation.v_end_ml={}", v_end - dv)]));
    let end = |c: &Curve| c.points.last().unwrap().clone();
    let fd_p = (end(&plus).pressure_mmhg - end(&minus).pressure_mmhg) / (2.0 * dv);
    let fd_d = (end(&plus).diameter_mm - end(&minus).diameter_mm) / (2.0 * dv);
    assert_close("dp/dV", sens.dp_dv[last], fd_p, sens.dp_dv[last].abs());
    assert_close("dd/dV", sens.dd_dv[last], fd_d, sens.dd_dv[last].abs());
    // The recorded V0 only shifts the delivered volume: d/dV0 = −d/dV.
    assert!((sens.params[0].pressure_mmhg[last] + sens.dp_dv[last]).abs() < 1e-9 * sens.dp_dv[last].abs());
    assert!((sens.params[0].diameter_mm[last] + sens.dd_dv[last]).abs() < 1e-9 * sens.dd_dv[last].abs());
}

#[test]
fn unknown_and_mesh_changing_paths_are_errors() {
    let problem = coarse(&[]);
    let (model, curve) = solve(&problem);
    let err = curve_sensitivities(&problem, &model, &curve, &["site.wall.E".to_string()]).unwrap_err();
    assert!(err.to_string().contains("valid paths"), "{err}");
    let err = curve_sensitivities(&problem, &model, &curve, &["balloon.profile[1][1]".to_string()]).unwrap_err();
    assert!(err.to_string().contains("changes the mesh"), "{err}");
    let section = ["observation.section_offset_mm".to_string()];
    let err = curve_sensitivities(&problem, &model, &curve, &section).unwrap_err();
    assert!(err.to_string().contains("moves the diameter section"), "{err}");
}
