//! The bundled problem files (problems/*.toml): each one loads, passes the problem's
//! validation and builds its model (meshes generated or imported, balloon folded and
//! placed, no inverted element), so that `sizing run` on any of them starts; and the
//! coarse test-3 file is the default test 3 with exactly the coarse mesh it says.

mod common;

use sizing::problem::Problem;
use sizing::Model;

fn bundled() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_bundled_problem_loads_and_builds_its_model() {
    let files = bundled();
    // The study's four tests: free inflation, tube compliance, test 3 (two meshes), the
    // phantom (lumen filled, and with the balloon).
    assert!(files.len() >= 6, "{files:?}");
    for file in &files {
        let problem = Problem::load(file, &[]).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let model = Model::from_problem(&problem).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!(model.v_ref > 0.0, "{}: cavity volume {}", file.display(), model.v_ref);
    }
}

#[test]
fn the_coarse_test3_file_is_test3_on_the_coarse_mesh() {
    let coarse = common::problem("ptsx405_tube28_coarse.toml", &[]);
    let overrides = common::sets(&[
        "balloon.n_around=32",
        "balloon.element_length=3",
        "site.tube.n_around=32",
        "site.tube.n_along=30",
        "site.tube.n_radial=1",
        "solver.newton_tol=1e-9",
        "output.vtk_every=0",
    ]);
    let mut default = common::problem("ptsx405_tube28.toml", &overrides);
    default.title = coarse.title.clone();
    assert_eq!(coarse, default);
}
