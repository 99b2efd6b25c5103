//! Benchmark: the default free inflation (study test 1, 69.75 -> 83.55 ml), implicit.
//! Prints the median wall time over several runs, the time split and the Newton
//! iterations per increment (the machines are shared: medians, not means).
//!
//! Run: `cargo bench --bench free_inflation` (SIZING_BENCH_RUNS sets the run count).

use sizing::report::stats::median;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Curve, Model, Problem};

fn main() {
    let runs: usize = std::env::var("SIZING_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    let problem = Problem::from_toml(include_str!("../problems/ptsx405_free.toml"), "ptsx405_free.toml", &[]).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let settings = ImplicitSettings::from_problem(&problem);
    let curves: Vec<Curve> = (0..runs)
        .map(|_| solve_implicit(&model, &settings, &mut |_| {}))
        .collect();
    let stat = |f: fn(&Curve) -> f64| median(curves.iter().map(f).collect());
    let first = &curves[0];
    println!(
        "free inflation, {} quads, {} unknowns, {runs} runs, rayon threads {}",
        model.elements.len(),
        model.dofs.n_free,
        rayon::current_num_threads()
    );
    println!("status {}", first.status());
    println!("| quantity | median |");
    println!("|---|---|");
    println!("| wall s | {:.3} |", stat(|c| c.stats.wall_s));
    println!("| assembly s | {:.3} |", stat(|c| c.stats.assembly_s));
    println!("| factorisation s | {:.3} |", stat(|c| c.stats.factor_s));
    println!("| solve s | {:.3} |", stat(|c| c.stats.solve_s));
    println!("| increments | {} |", first.stats.increments);
    println!("| Newton iterations | {} |", first.stats.newton_iterations);
    println!("| factorisations | {} |", first.stats.factorisations);
    let walls: Vec<String> = curves.iter().map(|c| format!("{:.3}", c.stats.wall_s)).collect();
    println!("all wall times: {}", walls.join(" "));
    println!("\n| volume ml | pressure mmHg | diameter mm | Newton iterations |");
    println!("|---|---|---|---|");
    for p in &first.points {
        println!(
            "| {:.3} | {:.3} | {:.3} | {} |",
            p.volume_ml, p.pressure_mmhg, p.diameter_mm, p.newton_iterations
        );
    }
}
