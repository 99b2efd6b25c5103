//! Shared helpers of the integration tests: the bundled problems with overrides, and a
//! solve that must reach the end of its curve.
#![allow(dead_code)] // each test binary uses a subset

use sizing::problem::Problem;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Curve, Model};

/// `problems/NAME` with `PATH=VALUE` overrides.
pub fn problem(name: &str, overrides: &[String]) -> Problem {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    Problem::load(&path, overrides).unwrap()
}

/// Overrides from string slices.
pub fn sets(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// Build and solve; the whole requested range must converge.
pub fn solve(problem: &Problem) -> (Model, Curve) {
    let model = Model::from_problem(problem).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(problem), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    (model, curve)
}

/// A membrane cylinder R = 10 mm, 60 mm long, 24 around, 6 mm elements, ends held
/// axially only, H = 0.05 mm: the overrides shared by the contact tests.
pub const CYLINDER_BALLOON: [&str; 12] = [
    "balloon.profile[0][0]=-30",
    "balloon.profile[0][1]=10",
    "balloon.profile[1][0]=-10",
    "balloon.profile[1][1]=10",
    "balloon.profile[2][0]=10",
    "balloon.profile[2][1]=10",
    "balloon.profile[3][0]=30",
    "balloon.profile[3][1]=10",
    "balloon.n_around=24",
    "balloon.element_length=6",
    "balloon.ends=axial",
    "balloon.thickness=0.05",
];

/// The contact tests' set-up (tests/balloon_wall_contact.rs): the `CYLINDER_BALLOON`
/// inside a hex8 tube of 21 mm inner diameter, 1.2 mm wall, 70 mm long, 48 around, filled
/// 2.71 ml from its reference volume in 4 increments; `extra` overrides on top.
pub fn cylinder_in_tube(extra: &[&str]) -> Problem {
    let mut items = CYLINDER_BALLOON.to_vec();
    items.extend_from_slice(&[
        "balloon.start_radius=0",
        "site.tube.inner_diameter=21",
        "site.tube.length=70",
        "site.tube.n_radial=1",
        "site.tube.n_around=48",
        "site.tube.n_along=14",
        "site.contact.penetration_tol=1e-6",
        "inflation.increments=4",
        "output.vtk_every=0",
        // The settings these tests were written and measured with, before the test-3 file
        // took the seating at 1 mmHg and newton_tol 1e-8 (its default mesh needs them): an
        // unfolded cylinder needs no seating, and the sensitivity checks want 1e-9.
        "inflation.seat_pressure_mmhg=0",
        "solver.newton_tol=1e-9",
        "solver.max_newton=40",
    ]);
    items.extend_from_slice(extra);
    let base = problem("ptsx405_tube28.toml", &sets(&items));
    let v_ref = Model::from_problem(&base).unwrap().v_ref / 1000.0;
    let mut problem = base;
    problem.inflation.v0_ml = v_ref;
    // 2.71 ml delivered: hoop stretch 1.07, 0.2 mm beyond first contact at 1.05. (With
    // 2.765 ml the fifth increment does not converge: notes/status.md.)
    problem.inflation.v_end_ml = v_ref + 2.71;
    problem
}
