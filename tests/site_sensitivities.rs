//! Sensitivities of the site candidates' paths (issue 7) on the lumen-filled tube.
//!
//! Source: issue 7. Goals: (1) the exact sensitivities of every new path
//! (`site.support.k`, `site.wall.stiffening`, `site.band.{factor, z_mm, width_mm}`,
//! `site.prestretch`) equal finite differences of whole solves, also at the null values
//! where the sensitivity takes a forward difference (k = 0, β = 0).
//! Set-up: a coarse tube (16 around, 12 along, 1 through the wall: ~0.15 s a curve) filled
//! from 18.8 to 30 ml in 6 increments.

use sizing::inverse::curve_sensitivities;
use sizing::problem::Problem;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Curve, Model};

fn tube(extra: &[String]) -> Problem {
    let mut sets: Vec<String> = [
        "site.tube.n_around=16",
        "site.tube.n_along=12",
        "site.tube.n_radial=1",
        // Past ~28 ml (~110 mmHg with k = 0.002) K̃ turns indefinite on this tube: the
        // last points check the MINRES path of the sensitivities (without it dd/dk was
        // 5 % off at 30 ml, measured).
        "inflation.v_end_ml=30",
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

/// Compare the exact sensitivities of `path` at `value` (with `base` overrides) with
/// differences of whole solves: central, or the second-order forward difference
/// (−3 f(θ) + 4 f(θ + h) − f(θ + 2h))/2h when `forward` (θ at the range's lower end).
fn check_path(base: &[String], path: &str, value: f64, h: f64, forward: bool) {
    let at = |v: f64| {
        let mut sets = base.to_vec();
        sets.push(format!("{path}={v}"));
        tube(&sets)
    };
    let problem = at(value);
    let (model, curve) = solve(&problem);
    let sens = curve_sensitivities(&problem, &model, &curve, &[path.to_string()]).unwrap();
    let s = &sens.params[0];
    let curves: Vec<Curve> = if forward {
        vec![solve(&at(value + h)).1, solve(&at(value + 2.0 * h)).1]
    } else {
        vec![solve(&at(value + h)).1, solve(&at(value - h)).1]
    };
    let diff = |f: &dyn Fn(&Curve) -> f64| {
        if forward {
            (-3.0 * f(&curve) + 4.0 * f(&curves[0]) - f(&curves[1])) / (2.0 * h)
        } else {
            (f(&curves[0]) - f(&curves[1])) / (2.0 * h)
        }
    };
    let (p_max, d_max) = (
        s.pressure_mmhg.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        s.diameter_mm.iter().fold(0.0f64, |m, v| m.max(v.abs())),
    );
    assert!(p_max > 0.0 && d_max > 0.0, "{path}: no effect at all");
    for k in 1..curve.points.len() {
        let fd_p = diff(&|c: &Curve| c.points[k].pressure_mmhg);
        let fd_d = diff(&|c: &Curve| c.points[k].diameter_mm);
        eprintln!(
            "{path}={value} point {k}: dp exact {:e} FD {fd_p:e}; dd exact {:e} FD {fd_d:e}",
            s.pressure_mmhg[k], s.diameter_mm[k]
        );
        // Newton to 1e-11 relative: FD noise ~1e-11/1e-4 = 1e-7 of the curve's scale;
        // truncation O(h²) ~1e-8 relative; 1e-4 of the largest sensitivity catches any
        // missing term (an O(1) error) with a wide margin.
        assert!(
            (s.pressure_mmhg[k] - fd_p).abs() <= 1e-4 * p_max,
            "dp/d{path} at point {k}: exact {:e}, FD {fd_p:e}",
            s.pressure_mmhg[k]
        );
        assert!(
            (s.diameter_mm[k] - fd_d).abs() <= 1e-4 * d_max,
            "dd/d{path} at point {k}: exact {:e}, FD {fd_d:e}",
            s.diameter_mm[k]
        );
    }
}

#[test]
fn support_and_stiffening_sensitivities_match_whole_solves_also_at_their_null() {
    // Steps: large enough that the solves' own error (~1e-7 relative in p near the end of
    // the curve) stays below 1e-4 of the difference, small against the scale of k over
    // which p bends (the wall's E h/R² ≈ 0.007 MPa/mm).
    check_path(&[], "site.support.k", 0.002, 2e-5, false);
    check_path(&[], "site.support.k", 0.0, 2e-5, true);
    check_path(&[], "site.wall.stiffening", 0.3, 1e-4, false);
    check_path(&[], "site.wall.stiffening", 0.0, 1e-4, true);
}

#[test]
fn band_and_prestretch_sensitivities_match_whole_solves() {
    let band = ["site.band.factor=0.5".to_string(), "site.band.width_mm=12".to_string()];
    check_path(&band[1..], "site.band.factor", 0.5, 1e-4, false);
    check_path(&band, "site.band.z_mm", 3.0, 1e-3, false);
    check_path(&band[..1], "site.band.width_mm", 12.0, 1e-3, false);
    check_path(&[], "site.prestretch", 1.1, 1e-5, false);
    check_path(&[], "site.prestretch", 1.0, 1e-5, false);
}
