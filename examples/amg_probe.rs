//! One solve of the RVOT phantom's wall tangent (unloaded start, the lumen's pressure
//! load) by multigrid-preconditioned conjugate gradients, against the direct factor when
//! `DIRECT=1`: hierarchy, iterations, setup and solve times (medians over `REPS` runs),
//! a refresh's time (`Amg::refresh` on the same matrix), the setup's split
//! (`Amg::setup_times`), and the finest y = A x in f64 CSR, f32 CSR and f32 3 × 3 blocks.
//!
//! `cargo run --release --example amg_probe -- AROUND ALONG LAYERS` with env
//! `DEGREE` (Chebyshev degree, 2), `COARSE` (coarse size, 20000), `STRENGTH` (0),
//! `TOL` (1e-8), `REPS` (3), `DIRECT` (0).

use std::time::Instant;

use sizing::problem::Problem;
use sizing::solve::amg::{Amg, AmgSettings, Block3, Csr};
use sizing::solve::implicit::{Newton, State};
use sizing::solve::linear::SparseCholesky;
use sizing::solve::linear_solver::LinearChoice;
use sizing::solve::ordering::OrderingChoice;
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
    // The multigrid route's own factor_at: the tangent without a Cholesky factor of it.
    let mut newton = Newton::with_solver(
        &model,
        problem.solver.regularisation,
        OrderingChoice::Auto,
        LinearChoice::Amg,
    );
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
    let (node_of, component_of) = model.dofs.equation_nodes();
    let settings = AmgSettings {
        smoother_degree: env_or("DEGREE", 2),
        coarse_size: env_or("COARSE", 20_000),
        strength: env_or("STRENGTH", 0.0),
        tol: env_or("TOL", 1e-8),
        ..AmgSettings::default()
    };
    let reps = env_or("REPS", 3usize);
    let (mut setup, mut solve, mut refresh, mut iterations) = (Vec::new(), Vec::new(), Vec::new(), 0);
    let mut summary = None;
    let (mut build_times, mut refresh_times) = Default::default();
    for _ in 0..reps {
        let t = Instant::now();
        let mut amg = Amg::new(&pattern, &values, &node_of, &component_of, &model.start, settings).expect("setup");
        setup.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let (_, report) = amg.solve(&load).expect("solve");
        solve.push(t.elapsed().as_secs_f64());
        iterations = report.iterations;
        summary = Some(amg.summary().clone());
        build_times = amg.setup_times();
        // The same matrix again on the kept aggregates and patterns, as each Newton
        // iteration after the first does.
        let t = Instant::now();
        let kept = amg
            .refresh(&pattern, &values, &node_of, &component_of, &model.start)
            .expect("refresh");
        assert!(kept, "the refresh kept the patterns");
        refresh.push(t.elapsed().as_secs_f64());
        refresh_times = amg.setup_times();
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
    println!(
        "  refresh {:.3} s (median of {reps})\n  last build's split {build_times:?}\n  last refresh's split {refresh_times:?}",
        median(refresh)
    );
    // The finest level's product y = A x, the cycle's most frequent operation, with the
    // values in f64 and in f32 (medians of 10).
    let a = Csr::from_lower(&pattern, &values);
    let single = a.values_f32();
    let mut y = vec![0.0; pattern.n];
    let blocks = Block3::from_csr(&a);
    let (mut double_s, mut single_s, mut blocks_s) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..10 {
        let t = Instant::now();
        a.mul(&load, &mut y);
        double_s.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        a.mul_values(&single, &load, &mut y);
        single_s.push(t.elapsed().as_secs_f64());
        if let Some(b) = &blocks {
            let t = Instant::now();
            b.mul(&load, &mut y);
            blocks_s.push(t.elapsed().as_secs_f64());
        }
    }
    println!(
        "  finest A x: f64 CSR {:.4} s, f32 CSR {:.4} s, f32 3x3 blocks {} ({} entries)",
        median(double_s),
        median(single_s),
        if blocks_s.is_empty() {
            "refused".to_string()
        } else {
            format!("{:.4} s", median(blocks_s))
        },
        a.nnz()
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
