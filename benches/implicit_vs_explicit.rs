//! Benchmark: the free inflation (study test 1, 69.75 -> 83.55 ml) by the implicit
//! quasi-static solver and by explicit dynamics, at two resolutions.
//!
//! For each mesh: the implicit curve (median wall time of several runs), then explicit runs
//! in two settings:
//! - `defaults`: the schema's explicit defaults (water-like fill 2200 MPa, 16.6 ms
//!   inflation, damping 4000/s, no mass scaling);
//! - `matched`: the cheapest run found with an RMS pressure difference to the implicit
//!   curve of at most 1 mmHg (the matched accuracy): a 50 MPa fill (230 times the
//!   balloon's own V dp/dV, still volume control), selective mass scaling to a 1 µs step,
//!   and the ladder of time scales 2.5e-6, 5e-6, 1e-5, 2e-5 (inflation times 2, 4, 8 and
//!   17 ms) tried from the shortest, until a run meets both the 1 mmHg target and the
//!   quasi-static check (KE/IE ≤ 0.1 once taut); every rung is printed, so the cheapest
//!   run that meets the pressure target alone is in the table too.
//!
//! RMS differences of pressure and diameter are taken at the implicit curve's volumes
//! (explicit interpolated linearly in volume; the start, equal by construction, left out).
//!
//! Then the compliant tube (study test 2, lumen cavity, stopped at 99.24 mmHg) on the
//! 1 × 24 × 15 and the default 2 × 48 × 30 hex8 wall: implicit against explicit runs with a
//! 10 MPa fill (500× the tube's V dp/dV) on a ladder of inflation times 4, 8, 16 ms
//! (time_scale 5e-6, 1e-5, 2e-5) with the damping scaled with them (α = 125, 250, 500 /s),
//! which keeps the damping pressure α Q S (tests/explicit_tube.rs) at ~0.9 mmHg; the
//! schema's defaults (water, α = 2600 /s) on the coarse wall only (fill-limited step, and
//! a ~5 mmHg damping pressure on this heavy wall). SIZING_BENCH_TUBE=0 skips the tube,
//! SIZING_BENCH_FREE=0 the balloon. On the tube, the implicit curve is also solved on 1/2,
//! 1/4 and 1/8 of its increments and read through its Hermite interpolant (benches/common),
//! and each explicit run's time is set against those too; SIZING_BENCH_EXPLICIT=0 prints
//! the implicit rows only.
//!
//! Run: `cargo bench --bench implicit_vs_explicit`. SIZING_BENCH_RUNS sets the implicit
//! runs (default 5), SIZING_BENCH_EXPLICIT_RUNS the explicit runs on the coarse mesh
//! (default 3); the default mesh's explicit runs take minutes each and run once unless
//! SIZING_BENCH_FINE_RUNS says otherwise; SIZING_BENCH_FINE=0 skips the default mesh.

mod common;

use common::{env_usize, explicit_runs, hermite_runs, print_against_hermite, print_hermite_rows, row, HermiteRun};
use sizing::report::stats::median;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Curve, Model, Problem};

fn main() {
    if env_usize("SIZING_BENCH_FREE", 1) != 0 {
        free_inflation();
    }
    if env_usize("SIZING_BENCH_TUBE", 1) != 0 {
        tube();
    }
}

fn free_inflation() {
    let implicit_runs = env_usize("SIZING_BENCH_RUNS", 5);
    let coarse_runs = env_usize("SIZING_BENCH_EXPLICIT_RUNS", 3);
    let fine_runs = env_usize("SIZING_BENCH_FINE_RUNS", 1);
    let mut meshes = vec![("16 x 17 (coarse)", 16usize, 6.0f64, coarse_runs)];
    if env_usize("SIZING_BENCH_FINE", 1) != 0 {
        meshes.push(("64 x 60 (default)", 64, 1.55, fine_runs));
    }
    println!(
        "implicit vs explicit, free inflation; rayon threads {}; implicit runs {implicit_runs}",
        rayon::current_num_threads()
    );
    let mut summary = Vec::new();
    for (name, n_around, length, runs) in meshes {
        let base = vec![
            format!("balloon.n_around={n_around}"),
            format!("balloon.element_length={length}"),
        ];
        let text = include_str!("../problems/ptsx405_free.toml");
        let problem = Problem::from_toml(text, "ptsx405_free.toml", &base).unwrap();
        let model = Model::from_problem(&problem).unwrap();
        let settings = ImplicitSettings::from_problem(&problem);
        let implicit: Vec<Curve> = (0..implicit_runs)
            .map(|_| solve_implicit(&model, &settings, &mut |_| {}))
            .collect();
        let implicit_wall = median(implicit.iter().map(|c| c.stats.wall_s).collect());
        let reference = &implicit[0];
        println!(
            "\n## {name}: {} quads, {} unknowns; implicit {} ({} Newton iterations), median {:.3} s",
            model.elements.len(),
            model.dofs.n_free,
            reference.status(),
            reference.stats.newton_iterations,
            implicit_wall
        );
        let mut measured = vec![explicit_runs(&model, &problem, runs, reference, "defaults")];
        for scale in [2.5e-6, 5e-6, 1e-5, 2e-5] {
            let mut sets = base.clone();
            sets.extend([
                "explicit.fill_bulk_modulus=50".to_string(),
                "explicit.target_dt=1e-6".to_string(),
                format!("explicit.time_scale={scale}"),
            ]);
            let p = Problem::from_toml(text, "ptsx405_free.toml", &sets).unwrap();
            let m = explicit_runs(&model, &p, runs, reference, &format!("matched, time_scale {scale:.1e}"));
            println!(
                "  ladder: time_scale {scale:.1e}: RMS Δp {:.3} mmHg, max KE/IE {:.3}, {:.2} s",
                m.rms_p, m.run.curve.stats.max_kinetic_internal_ratio, m.wall_s
            );
            let s = &m.run.curve.stats;
            let done = m.rms_p <= 1.0 && s.max_kinetic_internal_ratio <= 0.1 && m.run.curve.failure.is_none();
            measured.push(m);
            if done {
                break;
            }
        }
        println!(
            "| run | status | wall s | × implicit | RMS Δp mmHg | RMS Δd mm | steps | dt s | dt membrane s | dt fill s | limit | added mass | µs per step | max KE/IE taut | balance |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        println!(
            "| implicit | {} | {implicit_wall:.3} | 1 | 0 | 0 | | | | | | | | | |",
            reference.status()
        );
        for m in &measured {
            let s = &m.run.curve.stats;
            println!(
                "| {} | {} | {:.2} | {:.0} | {:.3} | {:.4} | {} | {:.3e} | {:.3e} | {:.3e} | {} | {:.2} % | {:.0} | {:.2e} | {:.1e} |",
                m.label,
                m.run.curve.status(),
                m.wall_s,
                m.wall_s / implicit_wall,
                m.rms_p,
                m.rms_d,
                s.steps,
                s.dt_min_s,
                s.dt_membrane_s,
                s.dt_fill_s,
                m.run.step_limit(),
                100.0 * s.added_mass_fraction,
                1e6 * s.assembly_s / s.steps as f64,
                s.max_kinetic_internal_ratio,
                s.energy_balance_error
            );
        }
        println!("textbook membrane step L_min/c_d: {:.3e} s", measured[0].run.dt_wave_s);
        let matched = measured.last().expect("ladder ran");
        summary.push((
            name,
            model.elements.len(),
            implicit_wall,
            measured[0].wall_s,
            matched.wall_s,
            matched.run.curve.stats.steps,
        ));
    }
    println!("\n## Cost growth");
    println!("| mesh | quads | implicit s | explicit defaults s | explicit matched s | matched steps |");
    println!("|---|---|---|---|---|---|");
    for (name, quads, imp, def, mat, steps) in &summary {
        println!("| {name} | {quads} | {imp:.3} | {def:.2} | {mat:.2} | {steps} |");
    }
}

/// The tube (lumen cavity) at two resolutions; see the module doc.
fn tube() {
    let implicit_runs = env_usize("SIZING_BENCH_RUNS", 5);
    let coarse_runs = env_usize("SIZING_BENCH_EXPLICIT_RUNS", 3);
    let fine_runs = env_usize("SIZING_BENCH_FINE_RUNS", 1);
    let mut meshes = vec![("1 x 24 x 15 (coarse)", [1usize, 24, 15], implicit_runs, coarse_runs)];
    if env_usize("SIZING_BENCH_FINE", 1) != 0 {
        meshes.push(("2 x 48 x 30 (default)", [2, 48, 30], implicit_runs.min(3), fine_runs));
    }
    let text = include_str!("../problems/tube_compliance.toml");
    for (name, [radial, around, along], imp_runs, runs) in meshes {
        let base = vec![
            format!("site.tube.n_radial={radial}"),
            format!("site.tube.n_around={around}"),
            format!("site.tube.n_along={along}"),
        ];
        let problem = Problem::from_toml(text, "tube_compliance.toml", &base).unwrap();
        let model = Model::from_problem(&problem).unwrap();
        let settings = ImplicitSettings::from_problem(&problem);
        let implicit: Vec<Curve> = (0..imp_runs)
            .map(|_| solve_implicit(&model, &settings, &mut |_| {}))
            .collect();
        let implicit_wall = median(implicit.iter().map(|c| c.stats.wall_s).collect());
        let reference = &implicit[0];
        println!(
            "\n## tube {name}: {} hexes, {} unknowns; implicit {} ({} increments, {} Newton iterations), median {:.3} s",
            model.wall.as_ref().map_or(0, |w| w.hexes.len()),
            model.dofs.n_free,
            reference.status(),
            reference.stats.increments,
            reference.stats.newton_iterations,
            implicit_wall
        );
        let hermite: Vec<HermiteRun> = [2, 4, 8]
            .iter()
            .filter_map(|k| hermite_runs(&problem, problem.inflation.increments / k, imp_runs))
            .collect();
        print_hermite_rows(reference, implicit_wall, &hermite);
        if env_usize("SIZING_BENCH_EXPLICIT", 1) == 0 {
            continue;
        }
        let mut measured = Vec::new();
        if radial == 1 {
            measured.push(explicit_runs(
                &model,
                &problem,
                1,
                reference,
                "defaults (water, α 2600)",
            ));
        }
        for (scale, alpha) in [(5e-6, 125.0), (1e-5, 250.0), (2e-5, 500.0)] {
            let mut sets = base.clone();
            sets.extend([
                "explicit.fill_bulk_modulus=10".to_string(),
                format!("explicit.damping={alpha}"),
                format!("explicit.time_scale={scale}"),
            ]);
            let p = Problem::from_toml(text, "tube_compliance.toml", &sets).unwrap();
            let label = format!("time_scale {scale:.1e}, α {alpha}");
            measured.push(explicit_runs(&model, &p, runs, reference, &label));
        }
        println!(
            "| run | status | wall s | × implicit | RMS Δp mmHg | RMS Δd mm | steps | dt s | dt wall s | dt fill s | limit | µs per step | max KE/IE taut | balance |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        println!(
            "| implicit | {} | {implicit_wall:.3} | 1 | 0 | 0 | | | | | | | | |",
            reference.status()
        );
        for m in &measured {
            row(m, implicit_wall);
        }
        println!("textbook wall step L_min/c_p: {:.3e} s", measured[0].run.dt_wave_s);
        print_against_hermite(&measured, &hermite);
    }
}
