//! Balloon-thickness identification from synthetic free-inflation recordings: the
//! table of notes/identification.md.
//!
//! Truth: the default mesh (64 × 60), H = 0.042 mm, 9 increments, 100 samples with noise
//! σ = 1 mmHg and 0.2 mm, 20 seeds. Fits: Gauss–Newton from H = 0.03 mm and the study's
//! grid search (step 0.01 mm, halved to 0.0005 mm), on (a) a coarser 48 × 44 mesh and
//! (b) the default mesh with 6 increments.
//!
//! Run: `cargo run --release --example identify_thickness` (several minutes).

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::identify::{identify_gradient, identify_grid};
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

fn main() {
    let seeds: u64 = std::env::var("SIZING_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let truth = problem(&["balloon.thickness=0.042", "inflation.increments=9"]);
    let model = Model::from_problem(&truth).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&truth), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
    let truth_curve = ModelCurve::new(&curve, &sens);
    let fits = [
        (
            "48 x 44 mesh",
            problem(&["balloon.n_around=48", "balloon.element_length=2.0667"]),
        ),
        ("default mesh, 6 increments", problem(&[])),
    ];
    println!(
        "| fit | method | median H (mm) | median |error| | 95 % coverage | median forward solves | median wall s |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, fit_problem) in &fits {
        let mut rows = [
            (Vec::new(), Vec::new(), 0usize, Vec::new(), Vec::new()),
            (Vec::new(), Vec::new(), 0usize, Vec::new(), Vec::new()),
        ];
        for seed in 0..seeds {
            let rec = synthetic_recording(&truth_curve, 100, 1.0, 0.2, 1000 + seed);
            let paths = vec!["balloon.thickness".to_string()];
            let g = identify_gradient(fit_problem, &rec, &paths, &[0.03], None).unwrap();
            let s = identify_grid(fit_problem, &rec, "balloon.thickness", 0.03, 0.01, 0.0005, None).unwrap();
            for (row, fit) in rows.iter_mut().zip([g, s]) {
                let p = &fit.parameters[0];
                row.0.push(p.value);
                row.1.push((p.value / H_TRUE - 1.0).abs());
                row.2 += usize::from(p.lower95 <= H_TRUE && H_TRUE <= p.upper95);
                row.3.push(fit.forward_solves as f64);
                row.4.push(fit.wall_s);
            }
        }
        for (method, row) in ["gradient", "grid"].iter().zip(rows) {
            println!(
                "| {name} | {method} | {:.5} | {:.2} % | {}/{seeds} | {} | {:.1} |",
                median(row.0),
                100.0 * median(row.1),
                row.2,
                median(row.3),
                median(row.4)
            );
        }
    }
}
