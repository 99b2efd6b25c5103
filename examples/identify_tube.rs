//! Wall-modulus identification on the lumen-cavity tube (the study's test-2 set-up: the
//! pump fills the tube's lumen), a stand-in until the balloon-in-tube case (test 3)
//! works: the table of notes/identification.md. **Not** the study's 28 mm balloon-in-tube
//! test.
//!
//! Truth: the 20 mm tube on a finer mesh (32 × 16 × 4 hexes), E = 0.35, 0.55, 0.90 MPa,
//! lumen V0 = 21.80 ml, 7.2 ml delivered, 8 increments, 50 samples, σ = 1 mmHg and
//! 0.2 mm, seeds 2000… Fit mesh 16 × 8 × 2, 5 increments, whose problem says
//! V0 = 18.80 ml (3 ml off). Methods:
//! - gradient: E and V0 freed (V0 from 18.80), mesh control on (a solve on 24 × 12 × 3);
//! - the study's grid on E alone (step E0/3 halved to E0/60 from E0 = 0.5 MPa), with V0
//!   at the problem's 18.80 ml, and with V0 at the truth.
//!
//! Run: `SIZING_SEEDS=5 cargo run --release --example identify_tube`.

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::curve_sensitivities;
use sizing::inverse::identify::{identify_grid, identify_with, IdentifyOptions};
use sizing::inverse::synthetic::synthetic_recording;
use sizing::problem::Problem;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Model};

mod common;
use common::Row;

const V0_TRUE: f64 = 21.8;

fn tube(extra: &[String]) -> Problem {
    let mut sets: Vec<String> = [
        "site.tube.n_around=16",
        "site.tube.n_along=8",
        "output.vtk_every=0",
        "inflation.p_stop_mmhg=0",
        "inflation.v_end_ml=26",
        "inflation.increments=5",
        "solver.newton_tol=1e-10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend_from_slice(extra);
    Problem::from_toml(
        include_str!("../problems/tube_compliance.toml"),
        "tube_compliance.toml",
        &sets,
    )
    .unwrap()
}

fn main() {
    let seeds: u64 = std::env::var("SIZING_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    println!("| E true (MPa) | method | seeds | median E | median error | median V0 (ml) | noise interval covers | widened covers (median width) | median forward solves | median wall s | failed |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let options = IdentifyOptions {
        noise: None,
        profile: false,
        mesh_control: true,
        control_ratio: None,
        precision: None,
    };
    for e_true in [0.35, 0.55, 0.90] {
        let truth = tube(&[
            format!("site.wall.E={e_true}"),
            "site.tube.n_around=32".into(),
            "site.tube.n_along=16".into(),
            "site.tube.n_radial=4".into(),
            "inflation.increments=8".into(),
            format!("inflation.v0_ml={V0_TRUE}"),
            format!("inflation.v_end_ml={}", V0_TRUE + 7.2),
        ]);
        let model = Model::from_problem(&truth).unwrap();
        let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&truth), &mut |_| {});
        assert!(curve.failure.is_none(), "{:?}", curve.failure);
        let sens = curve_sensitivities(&truth, &model, &curve, &[]).unwrap();
        let truth_curve = ModelCurve::new(&curve, &sens);
        let mut rows: [Row; 3] = Default::default();
        for seed in 0..seeds {
            let rec = synthetic_recording(&truth_curve, 50, 1.0, 0.2, 2000 + seed);
            let paths = ["site.wall.E".to_string(), "inflation.v0_ml".to_string()];
            let g = identify_with(&tube(&[]), &rec, &paths, &[0.5, 18.8], &options).unwrap();
            eprintln!("E {e_true} seed {seed}: {:?}", g.parameters);
            rows[0].add(Ok(g), e_true);
            let off = identify_grid(&tube(&[]), &rec, "site.wall.E", 0.5, 0.5 / 3.0, 0.5 / 60.0, None);
            let right = tube(&[format!("inflation.v0_ml={V0_TRUE}")]);
            let on = identify_grid(&right, &rec, "site.wall.E", 0.5, 0.5 / 3.0, 0.5 / 60.0, None);
            // A grid fit with V0 3 ml off may not fit at all (a clear error): counted as failed.
            for (row, fit) in rows[1..].iter_mut().zip([off, on]) {
                row.add(fit.map_err(|e| e.to_string()), e_true);
            }
        }
        let [a, b, c] = rows;
        a.print(e_true, "gradient, E + V0 freed, mesh control");
        b.print(e_true, "study's grid, E only, V0 3 ml off");
        c.print(e_true, "study's grid, E only, V0 right");
    }
}
