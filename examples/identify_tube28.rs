//! Wall-modulus identification on the study's test-3 set-up: the PTS-X405 balloon folded
//! into the 28 mm × 90 mm × 1.2 mm tube, 36.44 → 56.18 ml (notes/identification.md,
//! "The 28 mm balloon-in-tube table").
//!
//! Truth: a finer mesh than the fit's (balloon 48 around × 2 mm, tube 48 × 45 × 1, 12
//! increments) at E = 0.35, 0.55, 0.90 MPa, 50 samples, σ = 1 mmHg and 0.2 mm, seeds
//! 3000…; the noise is estimated from each recording. Fit mesh: balloon 32 × 3 mm, tube
//! 32 × 30 × 1, 8 increments (the coarse test-3 mesh of notes/test3.md). Start: E0 by
//! Laplace's law from the recording (first sample unloaded, last loaded), as the study.
//! Rows (`SIZING_ROWS`, comma separated, default all):
//! - `gradient`: E alone, mesh control on at ratio 1.25 (balloon 40 × 2.4 mm, tube
//!   40 × 38 × 2, 10 increments);
//! - `v0`: E and V0 freed, the fit problem's V0 3 ml low (33.44 ml), the same control;
//! - `grid`: the study's search on E alone (E0 ± 0.20, halved until a level at or below
//!   0.01 MPa, i.e. 0.00625, finds no better neighbour; no E solved twice), V0 right, no
//!   mesh control (its interval is the Gauss–Newton one at its optimum), first seed only
//!   unless `SIZING_GRID_SEEDS` says more
//!   (`SIZING_V0_SEEDS` likewise for `v0`, default all seeds);
//! - `precision`: as `gradient`, but the fit stops once the Gauss–Newton step left is
//!   below the grid's last step (0.00625 MPa): the two methods at equal precision; first
//!   seed only unless `SIZING_PRECISION_SEEDS` says more;
//! - `grid_v0`: the grid on E and V0 at once from the `v0` row's start (steps 0.2 MPa
//!   and 2 ml, halved together to 0.00625 MPa and 0.0625 ml), no mesh control; seeds and
//!   moduli as `grid`;
//! - `precision_v0`: as `v0`, stopped once the step left is below those last steps;
//!   seeds and moduli as `precision`.
//!
//! The truths run in parallel, then the fits as a queue taken in order by one worker per
//! core (each modulus's first seeds before further seeds); every fit is logged on
//! stderr as it ends, the table is printed at the end. `SIZING_E`, `SIZING_V0_E`,
//! `SIZING_GRID_E`, `SIZING_PRECISION_E` choose the moduli of each row; `SIZING_CACHE=DIR` keeps the
//! recordings there and reuses them (no truth solve) on the next run; `SIZING_FIRST_SEED`
//! skips the seeds below it. Each fit's trial solves are warm-started from its last
//! converged one (`solver.warm_start`, notes/decisions.md). Run:
//! `SIZING_SEEDS=3 cargo run --release --example identify_tube28`.

use rayon::prelude::*;
use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::grid::{V0_FIRST_STEP_ML, V0_PRECISION_ML};
use sizing::inverse::identify::{
    identify_grid_search, identify_grid_with, identify_with, Identification, IdentifyOptions,
};
use sizing::inverse::laplace::laplace_e0;
use sizing::inverse::recording::Recording;
use sizing::inverse::synthetic::synthetic_recording;
use sizing::problem::Problem;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Model};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

mod common;
use common::Row;

const V0_TRUE: f64 = 36.44;
/// The control mesh: balloon 40 × 2.4 mm, tube 40 × 38 × 2, 10 increments, ~4 min (the
/// default 1.5 would be balloon 48 × 2 mm, tube 48 × 45 × 2: over 8 min measured, against
/// ~1 min for a fit solve).
const CONTROL_RATIO: f64 = 1.25;
const WALL_MM: f64 = 1.2;
/// The grid's last level, 0.2/2⁵ MPa, the first at or below its 0.01 MPa precision: the
/// optimum lies within that of its centre, and the `precision` row's fit stops once the
/// Gauss–Newton step left is below it (the same precision, reached by the other method).
const GRID_LAST_STEP: f64 = 0.2 / 32.0;

/// The coarse test-3 problem with V0 at `v0_ml`.
fn v0_low(v0_ml: f64) -> Problem {
    tube28(&[format!("inflation.v0_ml={v0_ml}")])
}

/// The coarse test-3 problem (problems/ptsx405_tube28_coarse.toml) with `extra` overrides.
fn tube28(extra: &[String]) -> Problem {
    Problem::from_toml(
        include_str!("../problems/ptsx405_tube28_coarse.toml"),
        "ptsx405_tube28_coarse.toml",
        extra,
    )
    .unwrap()
}

fn truth_curve(e_true: f64) -> ModelCurve {
    let truth = tube28(&[
        format!("site.wall.E={e_true}"),
        "balloon.n_around=48".into(),
        "balloon.element_length=2".into(),
        "site.tube.n_around=48".into(),
        "site.tube.n_along=45".into(),
        "inflation.increments=12".into(),
    ]);
    let model = Model::from_problem(&truth).unwrap();
    let clock = Instant::now();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&truth), &mut |_| {});
    assert!(curve.failure.is_none(), "truth at E = {e_true}: {:?}", curve.failure);
    eprintln!("truth E = {e_true}: {:.0} s", clock.elapsed().as_secs_f64());
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    ModelCurve::new(&curve, &sens)
}

/// The study's start: thin-cylinder Laplace law between the first (unloaded) and the last
/// (loaded) sample.
fn laplace_start(rec: &Recording) -> f64 {
    let (first, last) = (&rec.samples[0], rec.samples.last().unwrap());
    laplace_e0(
        last.pressure_mmhg,
        first.diameter_mm.unwrap(),
        last.diameter_mm.unwrap(),
        WALL_MM,
    )
    .unwrap()
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// Which fit a job makes.
#[derive(Clone, Copy, PartialEq)]
enum Method {
    Gradient,
    V0,
    Grid,
    Precision,
    GridV0,
    PrecisionV0,
}

impl Method {
    fn name(self) -> &'static str {
        match self {
            Method::Gradient => "gradient",
            Method::V0 => "v0",
            Method::Grid => "grid",
            Method::Precision => "precision",
            Method::GridV0 => "grid_v0",
            Method::PrecisionV0 => "precision_v0",
        }
    }

    fn label(self) -> &'static str {
        match self {
            Method::Gradient => "gradient, E, mesh control",
            Method::V0 => "gradient, E + V0 freed from 3 ml low, mesh control",
            Method::Grid => "study's grid, E, to 0.01 MPa",
            Method::Precision => "gradient, E, stopped at the grid's last step (0.00625 MPa), mesh control",
            Method::GridV0 => "study's grid on E + V0 from 3 ml low, to 0.01 MPa and 0.1 ml",
            Method::PrecisionV0 => "gradient, E + V0 from 3 ml low, stopped at the grid's last steps, mesh control",
        }
    }

    fn fit(self, rec: &Recording) -> Result<Identification, String> {
        let control = IdentifyOptions {
            noise: None,
            profile: false,
            mesh_control: true,
            control_ratio: Some(CONTROL_RATIO),
            precision: None,
        };
        let e0 = laplace_start(rec);
        let e_path = ["site.wall.E".to_string()];
        let low = V0_TRUE - 3.0;
        let both = ["site.wall.E".to_string(), "inflation.v0_ml".to_string()];
        let plain = IdentifyOptions {
            mesh_control: false,
            ..control.clone()
        };
        let result = match self {
            Method::Gradient => identify_with(&tube28(&[]), rec, &e_path, &[e0], &control),
            Method::V0 => identify_with(&v0_low(low), rec, &both, &[e0, low], &control),
            Method::Grid => identify_grid_with(&tube28(&[]), rec, "site.wall.E", e0, 0.2, 0.01, &plain),
            Method::GridV0 => {
                let (steps, precisions) = ([0.2, V0_FIRST_STEP_ML], [0.01, V0_PRECISION_ML]);
                identify_grid_search(&v0_low(low), rec, &both, &[e0, low], &steps, &precisions, &plain)
            }
            Method::PrecisionV0 => {
                let coarse = IdentifyOptions {
                    precision: Some(vec![GRID_LAST_STEP, V0_FIRST_STEP_ML / 32.0]),
                    ..control
                };
                identify_with(&v0_low(low), rec, &both, &[e0, low], &coarse)
            }
            Method::Precision => {
                let coarse = IdentifyOptions {
                    precision: Some(vec![GRID_LAST_STEP]),
                    ..control
                };
                identify_with(&tube28(&[]), rec, &e_path, &[e0], &coarse)
            }
        };
        result.map_err(|e| e.to_string())
    }
}

/// Comma-separated moduli (MPa) from `name`, or `default`.
fn env_moduli(name: &str, default: &[f64]) -> Vec<f64> {
    match std::env::var(name) {
        Ok(list) => list
            .split(',')
            .map(|s| {
                s.trim()
                    .parse()
                    .unwrap_or_else(|_| panic!("{name}: moduli in MPa, comma separated"))
            })
            .collect(),
        Err(_) => default.to_vec(),
    }
}

/// The recordings of one truth, from `cache` when they are there (the truth solve is
/// skipped then), else simulated and written to it.
fn recordings(e_true: f64, seeds: usize, cache: Option<&Path>) -> Vec<Recording> {
    let file = |seed: usize| cache.map(|dir| dir.join(format!("tube28_E{e_true}_seed{}.csv", 3000 + seed)));
    let cached: Option<Vec<Recording>> = (0..seeds)
        .map(|seed| file(seed).and_then(|f| Recording::load(&f).ok()))
        .collect();
    if let Some(recs) = cached {
        return recs;
    }
    let truth = truth_curve(e_true);
    (0..seeds)
        .map(|seed| {
            let rec = synthetic_recording(&truth, 50, 1.0, 0.2, 3000 + seed as u64);
            if let Some(f) = file(seed) {
                std::fs::create_dir_all(f.parent().unwrap()).unwrap();
                std::fs::write(&f, rec.to_csv()).unwrap();
            }
            rec
        })
        .collect()
}

/// One fit's line in the log: enough to rebuild the table from it.
fn log_fit(e_true: f64, method: Method, seed: usize, fit: &Result<Identification, String>) {
    match fit {
        Ok(f) => {
            let p = &f.parameters[0];
            let v0 = f.parameters.get(1).map_or(String::new(), |v| {
                format!(
                    ", V0 {:.3} ml (noise [{:.3}, {:.3}], widened [{:.3}, {:.3}])",
                    v.value, v.noise_lower95, v.noise_upper95, v.lower95, v.upper95
                )
            });
            eprintln!(
                "E {e_true} {} seed {seed}: E {:.5} (start {:.4}), noise [{:.5}, {:.5}], widened [{:.5}, {:.5}], bias {:?}{v0}, Err_p {:.3} mmHg, Err_d {:.3} mm, {} solves, {:.0} s",
                method.name(),
                p.value,
                p.start,
                p.noise_lower95,
                p.noise_upper95,
                p.lower95,
                p.upper95,
                p.discretisation_bias,
                f.err_p_mmHg,
                f.err_d_mm,
                f.forward_solves,
                f.wall_s
            );
            for e in &f.evaluations {
                let cost = e.half_chi2.map_or("failed".into(), |c| format!("{c:.4}"));
                eprintln!("    {}: θ {:?}, ½χ² {cost}, {:.0} s", e.stage, e.theta, e.wall_s);
            }
        }
        Err(err) => eprintln!("E {e_true} {} seed {seed}: failed: {err}", method.name()),
    }
}

fn main() {
    let seeds = env_usize("SIZING_SEEDS", 3);
    let grid_seeds = env_usize("SIZING_GRID_SEEDS", 1);
    let v0_seeds = env_usize("SIZING_V0_SEEDS", seeds);
    let rows =
        std::env::var("SIZING_ROWS").unwrap_or_else(|_| "gradient,v0,grid,precision,grid_v0,precision_v0".into());
    let moduli = env_moduli("SIZING_E", &[0.35, 0.55, 0.90]);
    let v0_moduli = env_moduli("SIZING_V0_E", &moduli);
    let grid_moduli = env_moduli("SIZING_GRID_E", &moduli);
    let precision_seeds = env_usize("SIZING_PRECISION_SEEDS", 1);
    let precision_moduli = env_moduli("SIZING_PRECISION_E", &moduli);
    let cache = std::env::var("SIZING_CACHE").ok().map(PathBuf::from);
    let wanted = |name: &str| rows.split(',').any(|r| r.trim() == name);
    // Jobs in the order they run: every modulus's first seeds before more seeds of one.
    // `SIZING_FIRST_SEED` skips the seeds below it (to finish an interrupted table).
    let first_seed = env_usize("SIZING_FIRST_SEED", 0);
    let mut jobs = Vec::new();
    let needed = seeds.max(v0_seeds).max(grid_seeds).max(precision_seeds);
    for seed in first_seed..needed {
        for (e, &e_true) in moduli.iter().enumerate() {
            let runs = [
                (Method::Gradient, seed < seeds),
                (Method::V0, seed < v0_seeds && v0_moduli.contains(&e_true)),
                (Method::Grid, seed < grid_seeds && grid_moduli.contains(&e_true)),
                (
                    Method::Precision,
                    seed < precision_seeds && precision_moduli.contains(&e_true),
                ),
                (Method::GridV0, seed < grid_seeds && grid_moduli.contains(&e_true)),
                (
                    Method::PrecisionV0,
                    seed < precision_seeds && precision_moduli.contains(&e_true),
                ),
            ];
            for (method, run) in runs {
                if run && wanted(method.name()) {
                    jobs.push((method, e, seed));
                }
            }
        }
    }
    let recs: Vec<Vec<Recording>> = moduli
        .par_iter()
        .map(|&e| recordings(e, needed, cache.as_deref()))
        .collect();
    // A queue taken in order by one worker per core (rayon would split the list in halves).
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(&(method, e, seed)) = jobs.get(i) else {
                    break;
                };
                let fit = method.fit(&recs[e][seed]);
                log_fit(moduli[e], method, seed, &fit);
                results.lock().unwrap().push((method, e, fit));
            });
        }
    });
    let results = results.into_inner().unwrap();
    println!("| E true (MPa) | method | seeds | median E | median error | median V0 (ml) | noise interval covers | widened covers (median width) | median forward solves | median wall s | failed |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (e, &e_true) in moduli.iter().enumerate() {
        for method in [
            Method::Gradient,
            Method::V0,
            Method::Grid,
            Method::Precision,
            Method::GridV0,
            Method::PrecisionV0,
        ] {
            let mut row = Row::default();
            for (_, _, fit) in results.iter().filter(|r| r.0 == method && r.1 == e) {
                row.add(fit.clone(), e_true);
            }
            row.print(e_true, method.label());
        }
    }
}
