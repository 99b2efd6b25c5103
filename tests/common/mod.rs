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
