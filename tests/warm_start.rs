//! Warm starts: a solve started, stage by stage, from a converged curve at nearby
//! parameters gives the cold solve's curve in fewer Newton iterations.
//!
//! Source: the frictionless quasi-static problem is path independent wherever its
//! equilibrium is unique nearby: each grid point is a KKT point of min Π s.t. V = V̄, and
//! Newton from a state close to it lands on it. Goal: at E × 1.1, a warm solve from the
//! curve at E and a cold solve from the start state agree at every grid point, and the
//! warm one needs fewer iterations. Tolerance of the agreement: both stop at a force
//! residual ≤ newton_tol × the internal force scale and a volume error ≤ volume_tol × V,
//! so their pressures differ by about that fraction of p (1e-9…1e-8 relative at the
//! defaults, amplified by K̃'s conditioning near first contact); 1e-6 relative and
//! 1e-6 mm are three orders above that and far below anything a fit resolves (the
//! recording's noise is 1 mmHg, 0.2 mm).

mod common;
use sizing::problem::Problem;
use sizing::solve::{
    grid_index, solve_implicit_warm, Curve, ImplicitSettings, ResumeError, SavedPoint, SavedStates, WarmStart,
    STATES_FILE,
};
use sizing::Model;

/// The contact tests' cylinder in the 21 mm tube at wall modulus `e` MPa.
fn cylinder_in_tube(e: f64) -> Problem {
    common::cylinder_in_tube(&[&format!("site.wall.E={e}")])
}

/// The study's test 3 on the coarse mesh (problems/ptsx405_tube28_coarse.toml: balloon
/// 32 × 3 mm folded in the 28 mm tube, 32 × 30 × 1 hexes, seated at 1 mmHg), at wall
/// modulus `e` MPa.
fn coarse_test3(e: f64) -> Problem {
    common::problem("ptsx405_tube28_coarse.toml", &[format!("site.wall.E={e}")])
}

/// Cold solves at `at` and `near`, and a warm one at `near` from `at`'s curve: the cold
/// and warm curves at `near`, and their largest differences on the grid (mmHg, mm).
fn cold_and_warm(name: &str, at: &Problem, near: &Problem) -> (Curve, Curve, (f64, f64)) {
    let first = common::solve(at).1;
    let reference = common::solve(near).1;
    let start = WarmStart::from_curve(&first, at.inflation.v0_ml, at.inflation.grid_step_ml()).unwrap();
    let model = Model::from_problem(near).unwrap();
    let warmed = solve_implicit_warm(&model, &ImplicitSettings::from_problem(near), &start, &mut |_| {});
    assert!(warmed.failure.is_none(), "{:?}", warmed.failure);
    eprintln!(
        "{name}: cold {} Newton iterations ({:.1} s), warm {} ({:.1} s), warm failures {}",
        reference.stats.newton_iterations,
        reference.stats.wall_s,
        warmed.stats.newton_iterations,
        warmed.stats.wall_s,
        warmed.stats.warm_failures
    );
    assert_eq!(warmed.stats.warm_failures, 0);
    let largest = differences_on_grid(near, &reference, &warmed);
    (reference, warmed, largest)
}

/// Largest differences of pressure (mmHg) and diameter (mm) between the cold and the
/// warm curve at `problem`'s grid points, which both must have.
fn differences_on_grid(problem: &Problem, cold: &Curve, warm: &Curve) -> (f64, f64) {
    let (v0, step) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
    let on_grid = |c: &Curve| c.on_grid(v0, step).points;
    let (a, b) = (on_grid(cold), on_grid(warm));
    assert_eq!(a.len(), b.len(), "grid points: cold {}, warm {}", a.len(), b.len());
    assert_eq!(a.len(), problem.inflation.increments + 1);
    let mut largest = (0.0f64, 0.0f64);
    for (c, w) in a.iter().zip(&b) {
        assert!(grid_index(c.volume_ml, v0, step).is_some());
        assert!(
            (c.volume_ml - w.volume_ml).abs() < 1e-9,
            "{} against {}",
            c.volume_ml,
            w.volume_ml
        );
        let (dp, dd) = (
            (c.pressure_mmhg - w.pressure_mmhg).abs(),
            (c.diameter_mm - w.diameter_mm).abs(),
        );
        eprintln!("  {:.4} ml: Δp {dp:.2e} mmHg, Δd {dd:.2e} mm", c.volume_ml);
        largest = (largest.0.max(dp), largest.1.max(dd));
    }
    largest
}

#[test]
fn warm_start_reproduces_the_cold_curve_of_a_cylinder_in_a_tube() {
    let (at, near) = (cylinder_in_tube(0.55), cylinder_in_tube(0.605));
    let (reference, warmed, (dp, dd)) = cold_and_warm("cylinder in tube, E 0.55 → 0.605", &at, &near);
    // The augmented Lagrangian stops once no node penetrates by more than the tolerance
    // (1e-6 mm here), so the pressed nodes' positions are defined to about that, and the
    // two paths' diameters may differ by a few of it, and the pressures by the wall's
    // and membrane's stiffness times that (measured 2.0e-6 mm and 2.8e-4 mmHg at 450
    // mmHg, 6e-7 relative): bounds 1e-5 mm and 1e-5 of the end pressure.
    let p_end = reference.points.last().unwrap().pressure_mmhg;
    assert!(
        dp <= 1e-5 * p_end && dd <= 1e-5,
        "Δp {dp} mmHg (end {p_end}), Δd {dd} mm"
    );
    // Measured 15 against 30 iterations.
    assert!(warmed.stats.newton_iterations < reference.stats.newton_iterations);
}

/// The folded balloon in the 28 mm tube (about 3 min here: three solves of coarse test
/// 3). Run: `cargo test --release --test warm_start -- --ignored --nocapture`.
#[test]
#[ignore]
fn warm_start_reproduces_the_cold_curve_of_coarse_test_3() {
    let (at, near) = (coarse_test3(0.55), coarse_test3(0.605));
    let (reference, warmed, (dp, dd)) = cold_and_warm("coarse test 3, E 0.55 → 0.605", &at, &near);
    // The slack and wrinkled parts of the folded balloon have near-zero-energy modes
    // (only the shift floor, in the matrix, acts on them), so where in them a state
    // settles depends on the path at a level far above the tolerances: measured 0.010
    // mmHg and 6.0e-4 mm at most. Bounds 0.05 mmHg and 0.003 mm, 5 % and 1.5 % of the
    // recordings' noise (1 mmHg, 0.2 mm), which is what a fit resolves.
    assert!(dp <= 0.05 && dd <= 0.003, "Δp {dp} mmHg, Δd {dd} mm");
    // Measured 88 against 271 iterations (17.0 s against 64.7 s).
    assert!(2 * warmed.stats.newton_iterations < reference.stats.newton_iterations);
}

/// Goal: a warm start is used only where it reproduces the cold curve. With sticking the
/// curve depends on the path (the springs re-anchor at every increment), and on another
/// grid the warm states sit at other volumes: there `usable_for` says no, so the callers
/// that retry a failed warm solve cold (identification, diagnosis) do not solve twice.
#[test]
fn warm_start_is_not_used_with_sticking_or_on_another_grid() {
    let problem = cylinder_in_tube(0.55);
    let curve = common::solve(&problem).1;
    let start = WarmStart::from_curve(&curve, problem.inflation.v0_ml, problem.inflation.grid_step_ml()).unwrap();
    let n = problem.inflation.increments;
    let model = Model::from_problem(&problem).unwrap();
    assert!(start.usable_for(&model, n));
    assert!(!start.usable_for(&model, n + 1));
    let sticking = common::cylinder_in_tube(&["site.wall.E=0.55", "site.contact.sticking=0.1"]);
    let sticking_model = Model::from_problem(&sticking).unwrap();
    assert!(sticking_model.sticks());
    assert!(!start.usable_for(&sticking_model, n));
}

/// Source: `WarmStart::resume` (solve::implicit::resume). Goal: a run of the cylinder in
/// the tube (wall contact, multipliers λ̂ saved per slave) stopped half way and resumed from
/// its saved states, written to JSON and read back, gives the cold curve. Set-up: 2 of
/// the 4 increments cold, saved, read, resumed on all 4. Expected: the file round trip is
/// exact (serde_json writes f64 to round-trip); the resumed curve within the tolerances
/// of the warm-start test above (the same argument: both stop at the penetration and
/// force tolerances) of the cold one, in fewer Newton iterations.
#[test]
fn a_run_resumed_from_its_saved_states_gives_the_cold_curve() {
    let whole = cylinder_in_tube(0.55);
    let (v0, step) = (whole.inflation.v0_ml, whole.inflation.grid_step_ml());
    let mut half = whole.clone();
    half.inflation.increments = 2;
    half.inflation.v_end_ml = v0 + 2.0 * step;
    let first = common::solve(&half).1;
    let saved = SavedStates::from_curve(&first, v0, step);
    assert!(
        saved.points.iter().all(|p| p.multipliers.is_some()),
        "contact multipliers saved"
    );
    let dir = tempfile::tempdir().unwrap();
    saved.write(&dir.path().join(STATES_FILE)).unwrap();
    let read = SavedStates::read(dir.path()).unwrap();
    assert_eq!(read, saved);
    let model = Model::from_problem(&whole).unwrap();
    let warm = WarmStart::resume(&read, &model, v0, step).unwrap();
    assert_eq!(warm.grid_points(), 2);
    let resumed = solve_implicit_warm(&model, &ImplicitSettings::from_problem(&whole), &warm, &mut |_| {});
    assert!(resumed.failure.is_none(), "{:?}", resumed.failure);
    assert_eq!(resumed.stats.warm_failures, 0);
    let cold = common::solve(&whole).1;
    let (dp, dd) = differences_on_grid(&whole, &cold, &resumed);
    let p_end = cold.points.last().unwrap().pressure_mmhg;
    assert!(
        dp <= 1e-5 * p_end && dd <= 1e-5,
        "Δp {dp} mmHg (end {p_end}), Δd {dd} mm"
    );
    eprintln!(
        "resumed {} Newton iterations, cold {}",
        resumed.stats.newton_iterations, cold.stats.newton_iterations
    );
    assert!(resumed.stats.newton_iterations < cold.stats.newton_iterations);
}

/// Source: `WarmStart::resume` of a seated run. Goal: the seated fold read back is the
/// equilibrium it was saved as, so that a resume pays nothing for the seating: the warm
/// seat retakes the lumen's normals and the proximity candidates at the saved positions
/// (without, they were the start state's: the resumed coarse test 3 began its re-seat at
/// |r| 2.1e-2 N against a scale of 4.0e-2 and took 35 trials, 29 Newton iterations in
/// all against 9). Set-up: coarse test 3 to the end of its second grid increment, saved,
/// resumed on the same problem. Expected: at most one Newton iteration per saved point
/// (seated state included): each is an equilibrium to the Newton tolerance already, and
/// the descent's first trial confirms it.
#[test]
fn a_resumed_seated_fold_needs_no_new_seating() {
    let mut problem = coarse_test3(0.55);
    let (v0, step) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
    problem.inflation.v_end_ml = v0 + 2.0 * step;
    problem.inflation.increments = 2;
    let first = common::solve(&problem).1;
    let saved = SavedStates::from_curve(&first, v0, step);
    let model = Model::from_problem(&problem).unwrap();
    let warm = WarmStart::resume(&saved, &model, v0, step).unwrap();
    let resumed = solve_implicit_warm(&model, &ImplicitSettings::from_problem(&problem), &warm, &mut |_| {});
    assert!(resumed.failure.is_none(), "{:?}", resumed.failure);
    eprintln!(
        "{} saved points; cold {} Newton iterations, resumed {}",
        saved.points.len(),
        first.stats.newton_iterations,
        resumed.stats.newton_iterations
    );
    assert!(
        resumed.stats.newton_iterations <= saved.points.len(),
        "{} Newton iterations for {} saved points",
        resumed.stats.newton_iterations,
        saved.points.len()
    );
}

/// Goal: saved states that do not fit the problem are refused, each with what was
/// expected (`ResumeError`). Set-up: the cylinder in the tube's start state saved as if
/// it were a run's, then changed: another mesh (a tube of 40 around), another grid (5
/// increments to the same end), a NaN position, the model with sticking, and a file
/// that is no states file.
#[test]
fn saved_states_that_do_not_fit_the_problem_are_refused() {
    let problem = cylinder_in_tube(0.55);
    let (v0, step) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
    let model = Model::from_problem(&problem).unwrap();
    let slaves = model.wall_contact.as_ref().unwrap().slaves.len();
    let saved = SavedStates {
        nodes: model.start.len(),
        v0_ml: v0,
        grid_step_ml: step,
        points: vec![SavedPoint {
            volume_ml: v0,
            pressure_mmhg: 0.0,
            positions: model.start.clone(),
            multipliers: Some(vec![0.0; slaves]),
        }],
    };
    assert!(WarmStart::resume(&saved, &model, v0, step).is_ok());
    let other_mesh = Model::from_problem(&common::cylinder_in_tube(&["site.tube.n_around=40"])).unwrap();
    let e = WarmStart::resume(&saved, &other_mesh, v0, step).unwrap_err();
    assert!(matches!(e, ResumeError::Mesh { .. }), "{e}");
    let e = WarmStart::resume(&saved, &model, v0, step * 4.0 / 5.0).unwrap_err();
    assert!(
        matches!(e, ResumeError::Grid { .. }) && e.to_string().contains("increments"),
        "{e}"
    );
    let mut nan = saved.clone();
    nan.points[0].positions[3][1] = f64::NAN;
    let e = WarmStart::resume(&nan, &model, v0, step).unwrap_err();
    assert!(matches!(e, ResumeError::NotFinite { point: 0 }), "{e}");
    let mut multipliers = saved.clone();
    multipliers.points[0].multipliers = Some(vec![0.0; slaves + 1]);
    let e = WarmStart::resume(&multipliers, &model, v0, step).unwrap_err();
    assert!(matches!(e, ResumeError::Multipliers { .. }), "{e}");
    let sticking = Model::from_problem(&common::cylinder_in_tube(&["site.contact.sticking=0.1"])).unwrap();
    let e = WarmStart::resume(&saved, &sticking, v0, step).unwrap_err();
    assert!(matches!(e, ResumeError::Sticking), "{e}");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(STATES_FILE), "{\"nodes\": 3}").unwrap();
    let e = SavedStates::read(dir.path()).unwrap_err();
    assert!(
        matches!(e, ResumeError::Parse { .. }) && e.to_string().contains("states.json"),
        "{e}"
    );
}
