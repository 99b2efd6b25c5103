//! Balloon-thickness identification from synthetic free-inflation recordings: the
//! tables of notes/identification.md.
//!
//! Truth: the default mesh (64 × 60), H = 0.042 mm, 9 increments, 100 samples with noise
//! σ = 1 mmHg and 0.2 mm, seeds 1000… Fits: Gauss–Newton from H = 0.03 mm on (a) a
//! coarser 48 × 44 mesh and (b) the default mesh with 6 increments, each with the mesh
//! control (a solve on a 1.5× finer mesh at the optimum whose Richardson error estimate
//! widens the interval) and, with SIZING_PROFILE=1, the profile-likelihood interval;
//! with SIZING_GRID=1 also the study's grid search (step 0.01 mm, halved to 0.0005 mm).
//! Coverage is counted for the noise-only interval (before) and the widened one (after).
//!
//! Run: `SIZING_SEEDS=20 cargo run --release --example identify_thickness` (about 10 min
//! for the 48 × 44 fit alone with SIZING_FITS=a).

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::identify::{identify_grid, identify_with, Identification, IdentifyOptions};
use sizing::inverse::synthetic::synthetic_recording;
use sizing::problem::Problem;
use sizing::report::stats::median;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Model};

const H_TRUE: f64 = 0.042;

fn problem(sets: &[&str]) -> Problem {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Problem::from_toml(
        include_str!("../problems/ptsx405_free.toml"),
        "ptsx405_free.toml",
        &sets,
    )
    .unwrap()
}

fn env_flag(name: &str) -> bool {
    std::env::var(name).is_ok_and(|v| v == "1")
}

/// Per-method tallies over the seeds.
#[derive(Default)]
struct Row {
    values: Vec<f64>,
    errors: Vec<f64>,
    noise_covers: usize,
    widened_covers: usize,
    profile_covers: usize,
    noise_width: Vec<f64>,
    widened_width: Vec<f64>,
    solves: Vec<f64>,
    profile_solves: Vec<f64>,
    wall: Vec<f64>,
}

impl Row {
    fn add(&mut self, fit: &Identification) {
        let p = &fit.parameters[0];
        let covers = |lo: f64, hi: f64| usize::from(lo <= H_TRUE && H_TRUE <= hi);
        self.values.push(p.value);
        self.errors.push((p.value / H_TRUE - 1.0).abs());
        self.noise_covers += covers(p.noise_lower95, p.noise_upper95);
        self.widened_covers += covers(p.lower95, p.upper95);
        if let (Some(lo), Some(hi)) = (p.profile_lower95, p.profile_upper95) {
            self.profile_covers += covers(lo, hi);
        }
        self.noise_width.push((p.noise_upper95 - p.noise_lower95) / H_TRUE);
        self.widened_width.push((p.upper95 - p.lower95) / H_TRUE);
        self.solves.push(fit.forward_solves as f64);
        self.profile_solves.push(fit.profile_forward_solves as f64);
        self.wall.push(fit.wall_s);
    }

    fn print(self, name: &str, method: &str, seeds: u64) {
        println!(
            "| {name} | {method} | {:.5} | {:.2} % | {}/{seeds} ({:.2} %) | {}/{seeds} ({:.2} %) | {}/{seeds} | {} (profile {}) | {:.1} |",
            median(self.values),
            100.0 * median(self.errors),
            self.noise_covers,
            100.0 * median(self.noise_width),
            self.widened_covers,
            100.0 * median(self.widened_width),
            self.profile_covers,
            median(self.solves),
            median(self.profile_solves),
            median(self.wall)
        );
    }
}

fn main() {
    let seeds: u64 = std::env::var("SIZING_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let fits_wanted = std::env::var("SIZING_FITS").unwrap_or_else(|_| "ab".into());
    let truth = problem(&["balloon.thickness=0.042", "inflation.increments=9"]);
    let model = Model::from_problem(&truth).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&truth), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    let truth_curve = ModelCurve::new(&curve, &sens);
    let fits = [
        (
            'a',
            "48 x 44 mesh",
            problem(&["balloon.n_around=48", "balloon.element_length=2.0667"]),
        ),
        ('b', "default mesh, 6 increments", problem(&[])),
    ];
    let options = IdentifyOptions {
        noise: None,
        profile: env_flag("SIZING_PROFILE"),
        mesh_control: true,
        control_ratio: None,
        precision: None,
    };
    println!("| fit | method | median H (mm) | median error | noise interval covers (median width) | widened covers (median width) | profile covers | median forward solves | median wall s |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (key, name, fit_problem) in fits.iter().filter(|f| fits_wanted.contains(f.0)) {
        let (mut gradient, mut grid) = (Row::default(), Row::default());
        for seed in 0..seeds {
            let rec = synthetic_recording(&truth_curve, 100, 1.0, 0.2, 1000 + seed);
            let paths = vec!["balloon.thickness".to_string()];
            let g = identify_with(fit_problem, &rec, &paths, &[0.03], &options).unwrap();
            let p = &g.parameters[0];
            eprintln!(
                "{key} seed {seed}: H {:.6} noise [{:.6}, {:.6}] widened [{:.6}, {:.6}] profile {:?}..{:?} bias {:?}",
                p.value,
                p.noise_lower95,
                p.noise_upper95,
                p.lower95,
                p.upper95,
                p.profile_lower95,
                p.profile_upper95,
                p.discretisation_bias
            );
            gradient.add(&g);
            if env_flag("SIZING_GRID") {
                grid.add(&identify_grid(fit_problem, &rec, "balloon.thickness", 0.03, 0.01, 0.0005, None).unwrap());
            }
        }
        gradient.print(name, "gradient (LM)", seeds);
        if env_flag("SIZING_GRID") {
            grid.print(name, "study's grid (no control)", seeds);
        }
    }
}
