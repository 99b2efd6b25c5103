//! Where the explicit tube run turns unstable: Courant factors on the wall's element bound.
//! `cargo run --release --example explicit_tube_courant -- 0.95 1.2 1.5`
use sizing::problem::Problem;
use sizing::solve::{run_explicit, ExplicitSettings};
use sizing::Model;

fn main() {
    let sets: Vec<String> = [
        "site.tube.n_radial=1",
        "site.tube.n_around=24",
        "site.tube.n_along=15",
        "explicit.fill_bulk_modulus=1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let problem = Problem::from_toml(include_str!("../problems/tube_compliance.toml"), "tube", &sets).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    for c in std::env::args().skip(1) {
        let courant: f64 = c.parse().unwrap();
        let settings = ExplicitSettings {
            courant,
            max_steps: 1500,
            ..ExplicitSettings::from_problem(&problem)
        };
        let run = run_explicit(&model, &settings, &mut |_| {});
        let s = &run.curve.stats;
        println!(
            "courant {courant}: {:?}; steps {}, dt {:.3e}, dt_wall {:.3e}, dt_fill {:.3e}, balance {:.2e}",
            run.curve.failure, s.steps, s.dt_min_s, s.dt_wall_s, s.dt_fill_s, s.energy_balance_error
        );
    }
}
