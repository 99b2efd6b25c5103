//! Benchmark: the study's test 3 (the PTS-X405 folded into the 28 mm × 90 mm tube,
//! 36.44 → 56.18 ml) by the implicit quasi-static solver and by explicit dynamics, at two
//! resolutions (issue 5).
//!
//! Meshes: the identification's fit mesh (balloon 32 around × 3 mm, tube 1 × 32 × 30, 8
//! increments) and its mesh control at r = 1.25 (balloon 40 × 2.4 mm, tube 2 × 40 × 38,
//! 10 increments). Implicit: seated at 1 mmHg, max_newton 15 (notes/test3.md), median of
//! SIZING_BENCH_RUNS runs on the coarse mesh (default 3) and SIZING_BENCH_FINE_RUNS on the
//! finer (default 1).
//!
//! Explicit: a 10 MPa fill (the cavity's own V dp/dV at the end is ~0.03 MPa, so the
//! fill still imposes the volume and its step, 1.4e-5 s, stays above the membrane's),
//! selective mass scaling towards a 5 µs membrane step (set on the stress-free
//! reference, so it reaches ~1.8 µs from the fold; 2–3 % mass added), the default 24 ms
//! inflation (time_scale 2e-5), α = 2600 /s on the balloon, and a ladder of wall damping
//! α_w = 500, 250, 125 /s tried in order until a run has RMS Δp ≤ 1 mmHg and KE/IE ≤ 0.1
//! once taut. The wall is 30 times heavier per area than the balloon: the balloon's α on
//! it costs ~5 mmHg of damping pressure α_w Q S (notes/explicit.md), which is why α_w is
//! the knob. SIZING_BENCH_UNIFORM=1 adds the uniform α = 2600 /s run for comparison.
//! SIZING_BENCH_EXPLICIT_RUNS (default 1) runs each rung that often (a coarse run takes
//! 5–9 min here); SIZING_BENCH_FINE=0 skips the finer mesh.
//!
//! Volumes: the implicit curve's first point is its seated state (1 mmHg), which carries
//! the recorded V0; the explicit run has no seating and its first point, the fold at
//! p = 0, carries V0 (notes/decisions.md, "Folded start"). The seated balloon holds
//! 1.39 ml more than the fold on the coarse mesh (1.52 ml on the finer: the cones and
//! shoulders unfold at 1 mmHg as well), ~3.6 mmHg at the end of the curve. Both curves
//! are therefore compared at equal enclosed volume, counted from the fold:
//! V0 + V(x) − V(fold), the explicit solver's own convention, and the explicit runs go on
//! to the implicit curve's end on that count.
//!
//! The implicit curve is also solved on half its increments and read through its Hermite
//! interpolant (benches/common), and each explicit run's time is set against that too;
//! SIZING_BENCH_EXPLICIT=0 prints the implicit rows only.
//!
//! Run: `cargo bench --bench balloon_in_tube` (38 min here with the finer mesh).

mod common;

use common::{env_usize, explicit_runs, hermite_runs, print_against_hermite, print_hermite_rows, row, Measured};
use sizing::report::stats::median;
use sizing::solve::ImplicitSettings;
use sizing::units::mm3_to_ml;
use sizing::{solve_implicit, Curve, Model, Problem};

struct Mesh {
    name: &'static str,
    balloon: (usize, f64),
    tube: [usize; 3],
    increments: usize,
    implicit_runs: usize,
}

fn main() {
    let mut meshes = vec![Mesh {
        name: "balloon 32 x 3 mm, tube 1 x 32 x 30 (coarse)",
        balloon: (32, 3.0),
        tube: [1, 32, 30],
        increments: 8,
        implicit_runs: env_usize("SIZING_BENCH_RUNS", 3),
    }];
    if env_usize("SIZING_BENCH_FINE", 1) != 0 {
        meshes.push(Mesh {
            name: "balloon 40 x 2.4 mm, tube 2 x 40 x 38 (r = 1.25)",
            balloon: (40, 2.4),
            tube: [2, 40, 38],
            increments: 10,
            implicit_runs: env_usize("SIZING_BENCH_FINE_RUNS", 1),
        });
    }
    println!(
        "implicit vs explicit, balloon in the 28 mm tube (test 3); rayon threads {}",
        rayon::current_num_threads()
    );
    let mut summary = Vec::new();
    for mesh in &meshes {
        summary.push(compare_on(mesh));
    }
    println!("\n## Cost growth");
    println!("| mesh | quads | hexes | implicit s | Newton its | explicit s (matched) | explicit steps | × implicit |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, quads, hexes, imp, its, m) in &summary {
        let explicit = m.as_ref().map_or("no rung met the target | – | –".to_string(), |m| {
            format!("{:.1} | {} | {:.1}", m.wall_s, m.run.curve.stats.steps, m.wall_s / imp)
        });
        println!("| {name} | {quads} | {hexes} | {imp:.1} | {its} | {explicit} |");
    }
}

fn problem(mesh: &Mesh, extra: &[String]) -> Problem {
    let mut sets: Vec<String> = vec![
        format!("balloon.n_around={}", mesh.balloon.0),
        format!("balloon.element_length={}", mesh.balloon.1),
        format!("site.tube.n_radial={}", mesh.tube[0]),
        format!("site.tube.n_around={}", mesh.tube[1]),
        format!("site.tube.n_along={}", mesh.tube[2]),
        format!("inflation.increments={}", mesh.increments),
        "inflation.seat_pressure_mmhg=1".into(),
        "solver.max_newton=15".into(),
        // The tolerance the benchmark was measured with (the file has 1e-8 since session 13).
        "solver.newton_tol=1e-9".into(),
        "output.vtk_every=0".into(),
        "explicit.fill_bulk_modulus=10".into(),
        "explicit.target_dt=5e-6".into(),
    ];
    sets.extend_from_slice(extra);
    Problem::from_toml(
        include_str!("../problems/ptsx405_tube28.toml"),
        "ptsx405_tube28.toml",
        &sets,
    )
    .expect("the bundled test-3 problem with mesh overrides")
}

/// `curve` with its volumes counted from the fold: V0 + V(x) − V(fold).
fn from_the_fold(model: &Model, curve: &Curve) -> Curve {
    let offset = mm3_to_ml(curve.first_enclosed_volume(model) - model.v_start);
    let mut shifted = curve.clone();
    for p in &mut shifted.points {
        p.volume_ml += offset;
    }
    shifted
}

/// The implicit curve and the explicit ladder on one mesh: (name, quads, hexes, implicit
/// median s, Newton iterations, the first explicit run that met the target).
fn compare_on(mesh: &Mesh) -> (&'static str, usize, usize, f64, usize, Option<Measured>) {
    let base = problem(mesh, &[]);
    let model = Model::from_problem(&base).expect("the test-3 model builds");
    let settings = ImplicitSettings::from_problem(&base);
    let implicit: Vec<Curve> = (0..mesh.implicit_runs.max(1))
        .map(|_| solve_implicit(&model, &settings, &mut |_| {}))
        .collect();
    let implicit_wall = median(implicit.iter().map(|c| c.stats.wall_s).collect());
    let reference = from_the_fold(&model, &implicit[0]);
    let hexes = model.wall.as_ref().map_or(0, |w| w.hexes.len());
    let seated = reference.points[0].volume_ml;
    println!(
        "\n## {}: {} quads, {hexes} hexes, {} unknowns; implicit {} ({} Newton iterations), median {implicit_wall:.1} s of {}; seated state at {seated:.3} ml from the fold",
        mesh.name,
        model.elements.len(),
        model.dofs.n_free,
        reference.status(),
        reference.stats.newton_iterations,
        implicit.len(),
    );
    // Half the increments, read through the Hermite interpolant (counted from the fold
    // like the reference).
    let mut hermite: Vec<_> = hermite_runs(&base, mesh.increments / 2, mesh.implicit_runs)
        .into_iter()
        .collect();
    for h in &mut hermite {
        h.curve = from_the_fold(&model, &h.curve);
        h.model_curve.volume_ml = h.curve.points.iter().map(|p| p.volume_ml).collect();
    }
    print_hermite_rows(&reference, implicit_wall, &hermite);
    if env_usize("SIZING_BENCH_EXPLICIT", 1) == 0 {
        return (
            mesh.name,
            model.elements.len(),
            hexes,
            implicit_wall,
            reference.stats.newton_iterations,
            None,
        );
    }
    // The explicit runs go on to the implicit curve's end counted from the fold.
    let v_end = format!(
        "inflation.v_end_ml={}",
        reference.points.last().map_or(0.0, |p| p.volume_ml)
    );
    let runs = env_usize("SIZING_BENCH_EXPLICIT_RUNS", 1);
    let mut measured = Vec::new();
    if env_usize("SIZING_BENCH_UNIFORM", 0) != 0 {
        let p = problem(mesh, std::slice::from_ref(&v_end));
        measured.push(explicit_runs(&model, &p, runs, &reference, "uniform α 2600"));
    }
    let mut matched = None;
    for wall_alpha in [500.0, 250.0, 125.0] {
        let p = problem(mesh, &[format!("explicit.wall_damping={wall_alpha}"), v_end.clone()]);
        let m = explicit_runs(&model, &p, runs, &reference, &format!("α 2600, wall α {wall_alpha}"));
        let s = &m.run.curve.stats;
        println!(
            "  ladder: wall α {wall_alpha}: RMS Δp {:.3} mmHg, RMS Δd {:.4} mm, max KE/IE {:.3}, {:.1} s",
            m.rms_p, m.rms_d, s.max_kinetic_internal_ratio, m.wall_s
        );
        let done = m.rms_p <= 1.0 && s.max_kinetic_internal_ratio <= 0.1 && m.run.curve.failure.is_none();
        measured.push(m);
        if done {
            matched = measured.len().checked_sub(1);
            break;
        }
    }
    print_table(&reference, implicit_wall, &measured);
    print_against_hermite(&measured, &hermite);
    let matched = matched.map(|k| measured.swap_remove(k));
    (
        mesh.name,
        model.elements.len(),
        hexes,
        implicit_wall,
        reference.stats.newton_iterations,
        matched,
    )
}

fn print_table(reference: &Curve, implicit_wall: f64, measured: &[Measured]) {
    println!(
        "| run | status | wall s | × implicit | RMS Δp mmHg | RMS Δd mm | steps | dt s | dt wall s | dt fill s | limit | µs per step | max KE/IE taut | balance |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| implicit | {} | {implicit_wall:.1} | 1 | 0 | 0 | | | | | | | | |",
        reference.status()
    );
    for m in measured {
        row(m, implicit_wall);
    }
    let end = |c: &Curve| {
        c.points
            .last()
            .map_or((f64::NAN, f64::NAN), |p| (p.volume_ml, p.pressure_mmhg))
    };
    let (v, p) = end(reference);
    println!("implicit end: {v:.3} ml from the fold, {p:.2} mmHg");
    for m in measured {
        let (v, p) = end(&m.run.curve);
        println!(
            "{} end: {v:.3} ml, {p:.2} mmHg; added mass {:.2} %",
            m.label,
            100.0 * m.run.curve.stats.added_mass_fraction
        );
    }
}
