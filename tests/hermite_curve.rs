//! The model curve between solved volumes: cubic Hermite interpolation of values and
//! the KKT system's slopes (`compare::ModelCurve`), on the lumen-filled tube.
//!
//! Source: the Hermite interpolant's error is O(h⁴) in the increment h where the curve
//! is smooth (a cubic matching value and slope at both ends; the error term is
//! f''''(ξ) (V − V_k)²(V − V_{k+1})²/4!). Goal: the interpolant that identification,
//! diagnosis and the benchmarks read between solved volumes is that accurate, including
//! its first interval, which starts at the stress-free wall (p = 0), whose slope the
//! sensitivities take from the start's own K̃. Set-up: a coarse tube (16 around, 12
//! along, 1 through the wall) filled from 18.8 to 26 ml, below the pressure maximum.
//! Expected: the start slopes equal a second-order one-sided difference of two small
//! increments; halving h divides the interpolant's error at the finest curve's volumes
//! by about 16.

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::problem::Problem;
use sizing::Curve;
mod common;
use common::solve;

const V0_ML: f64 = 18.8;

fn tube(v_end_ml: f64, increments: usize) -> Problem {
    let sets = [
        "site.tube.n_around=16".to_string(),
        "site.tube.n_along=12".into(),
        "site.tube.n_radial=1".into(),
        format!("inflation.v_end_ml={v_end_ml}"),
        "inflation.p_stop_mmhg=0".into(),
        format!("inflation.increments={increments}"),
        "solver.newton_tol=1e-11".into(),
        "solver.volume_tol=1e-13".into(),
        "output.vtk_every=0".into(),
    ];
    common::problem("tube_compliance.toml", &sets)
}

fn model_curve(problem: &Problem) -> (Curve, ModelCurve) {
    let (model, curve) = solve(problem);
    let sens = curve_sensitivities(problem, &model, &curve, &[]).unwrap();
    let hermite = ModelCurve::new(&curve, &sens);
    (curve, hermite)
}

#[test]
fn the_start_slopes_of_the_stress_free_tube_are_the_curves_own() {
    let (curve, hermite) = model_curve(&tube(26.0, 6));
    assert_eq!(curve.points[0].pressure_mmhg, 0.0);
    // Two increments of δ: (−3 f(0) + 4 f(δ) − f(2δ))/2δ = f'(0) + O(δ² f'''). With
    // f''' ~ 1 mmHg/ml³ on this curve (its slopes fall by ~15 % per 0.6 ml) the error is
    // ~1e-6 mmHg/ml against slopes of ~15: 1e-5 relative leaves room for the Newton
    // tolerance (1e-11 of the force scale) over differences of 0.15 mmHg.
    let delta = 0.01;
    let (_, near) = solve(&tube(V0_ML + 2.0 * delta, 2));
    let f = |k: usize| (near.points[k].pressure_mmhg, near.points[k].diameter_mm);
    let ((p0, d0), (p1, d1), (p2, d2)) = (f(0), f(1), f(2));
    let dp = (-3.0 * p0 + 4.0 * p1 - p2) / (2.0 * delta);
    let dd = (-3.0 * d0 + 4.0 * d1 - d2) / (2.0 * delta);
    eprintln!(
        "start: dp/dV {} against {dp}, dd/dV {} against {dd}",
        hermite.dp_dv[0], hermite.dd_dv[0]
    );
    assert!(hermite.dp_dv[0] > 0.0);
    assert!(
        (hermite.dp_dv[0] - dp).abs() < 1e-5 * dp.abs(),
        "dp/dV {} against {dp}",
        hermite.dp_dv[0]
    );
    assert!(
        (hermite.dd_dv[0] - dd).abs() < 1e-5 * dd.abs(),
        "dd/dV {} against {dd}",
        hermite.dd_dv[0]
    );
}

#[test]
fn the_hermite_curve_converges_at_fourth_order_in_the_increment() {
    let (_, fine) = solve(&tube(26.0, 24));
    let error = |increments: usize| {
        let (_, hermite) = model_curve(&tube(26.0, increments));
        let worst = (fine.points.iter())
            .map(|p| {
                let m = hermite.at(p.volume_ml).expect("within the solved range");
                (m.pressure_mmhg - p.pressure_mmhg).abs()
            })
            .fold(0.0, f64::max);
        eprintln!("{increments} increments: largest pressure error {worst:e} mmHg");
        worst
    };
    let (coarse, half) = (error(6), error(12));
    // h⁴ gives 16 per halving once in the asymptotic range; a rate of 3 (8) is the bound,
    // which a wrong slope anywhere (an O(h²) interval: ratio 4) fails.
    assert!(
        coarse / half > 8.0,
        "error ratio {} for a halved increment",
        coarse / half
    );
}
