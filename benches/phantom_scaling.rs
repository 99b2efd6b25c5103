//! Benchmark: the RVOT phantom's wall from a coarse mesh up to the study's resolution
//! (259,278 hex8 in the study's Abaqus model), filled as a lumen under volume control
//! (problems/rvot_phantom.toml: 22.12 → 27.0 ml, about 11 % hoop strain at the valve;
//! issue 6). The balloon is left out on purpose: its membrane has 3,840 quads at the
//! default resolution against the wall's 10⁵ hexes, and it does not yet get through the
//! phantom implicitly (notes/rvot.md), so the wall alone is what says how the implicit
//! solver scales with the site's size.
//!
//! Ladder (around × along × through the wall): 32 × 20 × 2 (the file's default), then each
//! level about 4× the hexes of the one before, up to 256 × 254 × 4 = 260,096 hexes. For each
//! level: hexes, unknowns, whole-curve wall time, its split (assembly, numeric Cholesky,
//! triangular solves), Newton iterations, factorisations, nnz(L), peak resident memory and
//! the end point. The levels run in increasing size in one process, so the peak resident
//! set read after a level (VmHWM) is that level's peak. One run per level: the largest take
//! minutes, and the point is the growth with size, not a median.
//!
//! Run: `cargo bench --bench phantom_scaling` (env: SIZING_BENCH_LEVELS, how many levels
//! from the first, default all 5; SIZING_BENCH_FROM, the first level run, default 1;
//! SIZING_BENCH_MAX_WALL_S, a budget per level, default 1200 s, after which the curve so
//! far is reported with status `time_limit`; SIZING_BENCH_LINEAR, `cholesky` (default)
//! or `amg`, the Newton solve's route, `solver.linear`). With `amg` the "factor s" column
//! is the hierarchies' setup, "nnz(L)" the coarsest level's factor, and "CG its" the
//! conjugate-gradient iterations of the whole curve.

// Only `env_usize` is used here; the rest serves the implicit-vs-explicit benchmarks.
#[allow(dead_code)]
mod common;

use common::env_usize;
use sizing::{solve_implicit, Model, Problem};
use std::time::Instant;

const LEVELS: [[usize; 3]; 5] = [[32, 20, 2], [64, 40, 2], [128, 80, 2], [128, 160, 4], [256, 254, 4]];

/// Peak resident memory of this process so far, GiB (Linux; NaN elsewhere).
fn peak_rss_gib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|kb| kb.parse::<f64>().ok()))
        })
        .map_or(f64::NAN, |kb| kb / (1024.0 * 1024.0))
}

fn main() {
    let levels = env_usize("SIZING_BENCH_LEVELS", LEVELS.len()).min(LEVELS.len());
    let first = env_usize("SIZING_BENCH_FROM", 1).clamp(1, levels.max(1));
    let budget = env_usize("SIZING_BENCH_MAX_WALL_S", 1200);
    let linear = std::env::var("SIZING_BENCH_LINEAR").unwrap_or_else(|_| "cholesky".to_string());
    println!("route: solver.linear = {linear}");
    println!("| around × along × layers | hexes | unknowns | build s | status | wall s | assembly s | factor s | solve s | Newton its | factorisations | CG its | nnz(L) | peak RSS GiB | end ml | end mmHg | valve AP / LAT mm |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &[around, along, layers] in &LEVELS[first - 1..levels] {
        let sets = [
            format!("site.rvot.n_around={around}"),
            format!("site.rvot.n_along={along}"),
            format!("site.wall_layers={layers}"),
            format!("solver.max_wall_s={budget}"),
            format!("solver.linear={linear}"),
        ];
        let problem = Problem::from_toml(
            include_str!("../problems/rvot_phantom.toml"),
            "rvot_phantom.toml",
            &sets,
        )
        .expect("problem");
        let clock = Instant::now();
        let model = Model::from_problem(&problem).expect("model");
        let build_s = clock.elapsed().as_secs_f64();
        let hexes = model.wall.as_ref().map_or(0, |w| w.hexes.len());
        let curve = solve_implicit(
            &model,
            &sizing::solve::ImplicitSettings::from_problem(&problem),
            &mut |_| {},
        );
        let s = &curve.stats;
        let end = curve.points.last().expect("a start point");
        println!(
            "| {around} × {along} × {layers} | {hexes} | {} | {build_s:.1} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} | {:.3e} | {:.2} | {:.3} | {:.2} | {:.3} / {:.3} |",
            model.dofs.n_free,
            curve.status(),
            s.wall_s,
            s.assembly_s,
            s.factor_s,
            s.solve_s,
            s.newton_iterations,
            s.factorisations,
            s.linear_iterations,
            s.factor_entries as f64,
            peak_rss_gib(),
            end.volume_ml,
            end.pressure_mmhg,
            end.diameter_ap_mm,
            end.diameter_lat_mm,
        );
    }
}
