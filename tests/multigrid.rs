//! The multigrid route (`solver.linear = "amg"`) against the direct factor on a whole
//! curve.
//!
//! Source: both routes solve the same Newton equations; only the linear solve differs
//! (conjugate gradients preconditioned by smoothed aggregation, to an inexact-Newton
//! tolerance, against a Cholesky factor). Goal: the route changes the cost, not the
//! answer. Set-up: the RVOT phantom filled through its lumen (problems/rvot_phantom.toml)
//! at 64 × 40 × 2 hexes, 22,464 unknowns: above the coarse size (20,000), so the
//! hierarchy has two levels (asserted). Expected: the same volumes; pressures and diameters equal
//! within what the Newton tolerance leaves (force residual 1e-9 of the internal force:
//! a pressure error of that order relative, 1e-6 allows for the wall's conditioning, as
//! the lumen's compliance turns a force error into a pressure error); every multigrid
//! solve converged.

use sizing::problem::Problem;
use sizing::solve::implicit::solve_implicit;
use sizing::solve::ImplicitSettings;
use sizing::Model;

fn phantom_curve(linear: &str, reuse: bool) -> sizing::solve::Curve {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/rvot_phantom.toml");
    let sets: Vec<String> = [
        "site.rvot.n_around=64",
        "site.rvot.n_along=40",
        "output.vtk_every=0",
        &format!("solver.linear={linear}"),
        &format!("solver.factor_reuse={reuse}"),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let problem = Problem::load(&path, &sets).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let settings = ImplicitSettings::from_problem(&problem);
    solve_implicit(&model, &settings, &mut |_| {})
}

/// Both multigrid variants against one direct curve: a new hierarchy for every matrix,
/// and with `solver.factor_reuse = true`, under which the route keeps its coarse levels
/// for later matrices (`Amg::update_finest`) and refreshes them on their kept patterns
/// (`Amg::refresh`) when the solves slow down. A preconditioner that lags the matrix
/// changes the CG iterations, not the directions CG converges to, so the same bound holds.
#[test]
fn the_multigrid_route_gives_the_direct_factors_curve_on_the_phantom() {
    let direct = phantom_curve("cholesky", false);
    assert_eq!(direct.stats.linear_iterations, 0);
    assert_eq!(direct.stats.multigrid_levels, 0);
    for reuse in [false, true] {
        let multigrid = phantom_curve("amg", reuse);
        // A level has about 1/11 of the unknowns of the one above (971,520 -> 86,700 at
        // the study's size, benchmarks.md): 22,464 give ~2,000, below the coarse size of
        // 20,000, which is factored: exactly two levels.
        assert_eq!(
            multigrid.stats.multigrid_levels, 2,
            "reuse {reuse}: {:?}",
            multigrid.stats
        );
        let s = &multigrid.stats;
        // A factorisation that met a non-positive pivot builds nothing.
        assert!(
            s.hierarchy_builds > 0 && s.hierarchy_builds + s.hierarchy_reuses <= s.factorisations,
            "reuse {reuse}: {s:?}"
        );
        if reuse {
            assert!(s.hierarchy_reuses > 0, "no hierarchy kept: {s:?}");
        } else {
            assert_eq!(s.hierarchy_reuses, 0, "{s:?}");
        }
        assert_same_curve(&direct, &multigrid);
    }
}

fn assert_same_curve(direct: &sizing::solve::Curve, multigrid: &sizing::solve::Curve) {
    assert!(direct.failure.is_none() && multigrid.failure.is_none());
    assert_eq!(direct.points.len(), multigrid.points.len());
    assert!(
        multigrid.stats.linear_iterations > 0,
        "no multigrid solve: {:?}",
        multigrid.stats
    );
    assert_eq!(multigrid.stats.linear_failures, 0);
    let mut worst = 0.0f64;
    for (a, b) in direct.points.iter().zip(&multigrid.points) {
        assert!((a.volume_ml - b.volume_ml).abs() < 1e-9 * a.volume_ml);
        let scale = a.pressure_mmhg.abs().max(1.0);
        worst = worst.max((a.pressure_mmhg - b.pressure_mmhg).abs() / scale);
        assert!((a.diameter_mm - b.diameter_mm).abs() < 1e-6 * a.diameter_mm);
    }
    eprintln!(
        "largest relative pressure difference {worst:e}; CG iterations {} over {} Newton iterations; hierarchies built {}, reused {}",
        multigrid.stats.linear_iterations,
        multigrid.stats.newton_iterations,
        multigrid.stats.hierarchy_builds,
        multigrid.stats.hierarchy_reuses
    );
    assert!(worst < 1e-6, "pressures differ by {worst:e}");
}
