//! One solve of the RVOT phantom's wall tangent (unloaded start, the lumen's pressure
//! load) by multigrid-preconditioned conjugate gradients, against the direct factor when
//! `DIRECT=1`: hierarchy, iterations, setup and solve times (medians over `REPS` runs).
//!
//! `cargo run --release --example amg_probe -- AROUND ALONG LAYERS` with env
//! `DEGREE` (Chebyshev degree, 2), `COARSE` (coarse size, 20000), `STRENGTH` (0),
//! `TOL` (1e-8), `REPS` (3), `DIRECT` (0).

use std::time::Instant;

use sizing::problem::Problem;
use sizing::solve::amg::{Amg, AmgSettings};
use sizing::solve::implicit::{Newton, State};
use sizing::solve::linear::SparseCholesky;
use sizing::Model;

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let [around, along, layers] = [0, 1, 2].map(|k| args.get(k).copied().unwrap_or([128, 80, 2][k]));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/rvot_phantom.toml");
    let sets = vec![
        format!("site.rvot.n_around={around}"),
        format!("site.rvot.n_along={along}"),
        format!("site.wall_layers={layers}"),
    ];
    let problem = Problem::load(&path, &sets).expect("the phantom's problem file");
    let model = Model::from_problem(&problem).expect("the phantom's model");
    let mut newton = Newton::new(&model, problem.solver.regularisation);
    let state = State {
        u: vec![0.0; model.dofs.n_free],
        pressure: 0.0,
    };
    newton
        .factor_at(&state)
        .expect("the unloaded wall is positive definite");
    let (pattern, values) = (newton.pattern().clone(), newton.assembled().matrix.clone());
    let load = newton.assembled().grad_volume.clone();
    drop(newton);
    let (mut node_of, mut component_of) = (vec![0; pattern.n], vec![0; pattern.n]);
    for (dof, eq) in model.dofs.equation.iter().enumerate() {
        if let Some(i) = eq {
            (node_of[*i], component_of[*i]) = (dof / 3, dof % 3);
        }
    }
    let settings = AmgSettings {
        smoother_degree: env_or("DEGREE", 2),
        coarse_size: env_or("COARSE", 20_000),
        strength: env_or("STRENGTH", 0.0),
        tol: env_or("TOL", 1e-8),
        ..AmgSettings::default()
    };
    let reps = env_or("REPS", 3usize);
    let (mut setup, mut solve, mut iterations) = (Vec::new(), Vec::new(), 0);
    let mut summary = None;
    for _ in 0..reps {
        let t = Instant::now();
        let mut amg = Amg::new(&pattern, &values, &node_of, &component_of, &model.start, settings).expect("setup");
        setup.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let (_, report) = amg.solve(&load).expect("solve");
        solve.push(t.elapsed().as_secs_f64());
        iterations = report.iterations;
        summary = Some(amg.summary().clone());
    }
    println!(
        "{around}x{along}x{layers}: {} unknowns, {settings:?}\n  levels {:?}, entries {:?}, coarse factor {}\n  {iterations} iterations, setup {:.3} s, solve {:.3} s (medians of {reps})",
        pattern.n,
        summary.as_ref().map(|s| s.unknowns.clone()),
        summary.as_ref().map(|s| s.entries.clone()),
        summary.as_ref().map_or(0, |s| s.coarse_factor_entries),
        median(setup),
        median(solve)
    );
    if env_or("DIRECT", 0) == 1 {
        let t = Instant::now();
        let mut cholesky = SparseCholesky::new(pattern.clone());
        cholesky.factor(&values).expect("factor");
        let mut x = load.clone();
        cholesky.solve_in_place(&mut x);
        println!(
            "  direct (AMD): {:.3} s, {} factor entries",
            t.elapsed().as_secs_f64(),
            cholesky.factor_nnz()
        );
    }
}
