use sizing::solve::explicit::{run_explicit, ExplicitSettings};
use sizing::{solve_implicit, ImplicitSettings, Model, Problem};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let problem = Problem::from_toml(include_str!("../problems/ptsx405_free.toml"), "free", &args).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let imp = solve_implicit(&model, &ImplicitSettings::from_problem(&problem), &mut |_| {});
    println!("implicit {} s, {} quads", imp.stats.wall_s, model.elements.len());
    for p in &imp.points {
        println!("  {:.3} {:.3} {:.4}", p.volume_ml, p.pressure_mmhg, p.diameter_mm);
    }
    let settings = ExplicitSettings::from_problem(&problem);
    let run = run_explicit(&model, &settings, &mut |_| {});
    let c = &run.curve;
    println!("explicit {:?}", c.stats);
    println!(
        "status {} wave dt {:.3e} taut at {:?} limit {}",
        c.status(),
        run.dt_wave_s,
        run.taut_volume_ml,
        run.step_limit()
    );
    for (p, q) in c.points.iter().zip(&imp.points) {
        println!(
            "  {:.4} {:.3} {:.4}   dp {:.3} dd {:.4}",
            p.volume_ml,
            p.pressure_mmhg,
            p.diameter_mm,
            p.pressure_mmhg - q.pressure_mmhg,
            p.diameter_mm - q.diameter_mm
        );
    }
    if std::env::var_os("HIST").is_some() {
        for h in &run.history {
            println!(
                "{:.5e} {:.4} {:.4} {:.3} KE {:.3e} IE {:.3e} W {:.3e} D {:.3e}",
                h.time_s,
                h.volume_ml,
                h.fluid_volume_ml,
                h.pressure_mmhg,
                h.kinetic,
                h.internal,
                h.external_work,
                h.damping
            );
        }
    }
}
