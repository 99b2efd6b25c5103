//! Behaviour of the free inflation of the PTS-X405 balloon on coarse meshes.
//!
//! Source: study test 1 (free inflation, ends held). Goal: properties the solver must
//! have whatever the resolution: reproducibility, the exact scaling of pressure with
//! wall thickness, a monotone pressure–volume curve, and the contract's observables.

mod common;
use common::solve as run;
use sizing::problem::Problem;

fn coarse(overrides: &[&str]) -> Problem {
    let mut sets = common::sets(&["balloon.n_around=24", "balloon.element_length=4.0"]);
    sets.extend(common::sets(overrides));
    common::problem("ptsx405_free.toml", &sets)
}

/// The same inputs give the same curve, bit for bit (parallel assembly scatters serially).
#[test]
fn same_inputs_give_the_same_curve_twice() {
    let problem = coarse(&[]);
    let (_, a) = run(&problem);
    let (_, b) = run(&problem);
    assert_eq!(a.points, b.points);
}

/// A membrane's energy is linear in its thickness H while the volume constraint does not
/// involve H, so the equilibrium shape is independent of H and p ∝ H exactly. This is
/// what makes the thickness calibration a single run (notes/thickness.md).
#[test]
fn pressure_scales_linearly_with_thickness() {
    let (_, thin) = run(&coarse(&["balloon.thickness=0.04"]));
    let (_, thick) = run(&coarse(&["balloon.thickness=0.08"]));
    let p_thin = thin.points.last().unwrap().pressure_mmhg;
    let p_thick = thick.points.last().unwrap().pressure_mmhg;
    // Both solves stop at a relative residual of 1e-9.
    assert!((p_thick / p_thin - 2.0).abs() < 1e-6, "{p_thin} {p_thick}");
    let d_thin = thin.points.last().unwrap().diameter_mm;
    let d_thick = thick.points.last().unwrap().diameter_mm;
    assert!((d_thin - d_thick).abs() < 1e-6);
}

/// The curve starts at the recorded V0 at zero pressure, ends at the requested volume,
/// rises monotonically, and its diameters obey the contract (mean of AP and LAT; the
/// axisymmetric balloon has AP = LAT).
#[test]
fn curve_observables_follow_the_contract() {
    let problem = coarse(&[]);
    let (_, curve) = run(&problem);
    let first = &curve.points[0];
    assert_eq!(first.pressure_mmhg, 0.0);
    assert!((first.volume_ml - problem.inflation.v0_ml).abs() < 1e-12);
    let last = curve.points.last().unwrap();
    // The volume constraint is met to 1e-11 relative (solver.volume_tol).
    assert!((last.volume_ml - problem.inflation.v_end_ml).abs() < 1e-6);
    for w in curve.points.windows(2) {
        assert!(w[1].volume_ml > w[0].volume_ml && w[1].pressure_mmhg > w[0].pressure_mmhg);
        assert!(w[1].diameter_mm >= w[0].diameter_mm);
    }
    for p in &curve.points {
        assert!((p.diameter_mm - 0.5 * (p.diameter_ap_mm + p.diameter_lat_mm)).abs() < 1e-12);
        // 24 nodes around: nodes at 0° and 90° exist, so AP and LAT see the same ring.
        assert!((p.diameter_ap_mm - p.diameter_lat_mm).abs() < 1e-6);
    }
    // Unloaded diameter is the 40 mm body.
    assert!((first.diameter_mm - 40.0).abs() < 1e-9);
}

/// Source: the `solver.max_wall_s` contract (a run past its budget stops and keeps what it
/// has). Goal: the budget is kept inside an increment, not only between increments: a
/// Newton whose deadline has passed returns `TimeLimit` at its next iteration without
/// moving the state, and the same increment without a deadline converges.
#[test]
fn newton_past_its_deadline_stops_inside_the_increment() {
    use sizing::solve::implicit::{state_from_positions, IncrementError, Newton};
    let problem = coarse(&[]);
    let model = sizing::Model::from_problem(&problem).unwrap();
    let settings = sizing::solve::ImplicitSettings::from_problem(&problem);
    let start = state_from_positions(&model, &model.start, 0.0);
    let increment = 0.05 * model.v_start;
    let mut newton = Newton::new(&model, problem.solver.regularisation);
    newton.set_deadline(Some(std::time::Instant::now()));
    let mut state = start.clone();
    let stopped = newton.solve_increment(&mut state, model.v_start + increment, increment, &settings);
    assert_eq!(stopped, Err(IncrementError::TimeLimit));
    assert_eq!(state, start);
    newton.set_deadline(None);
    let converged = newton.solve_increment(&mut state, model.v_start + increment, increment, &settings);
    assert!(converged.is_ok(), "{converged:?}");
}
