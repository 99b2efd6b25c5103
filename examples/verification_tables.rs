//! Prints the tables of notes/verification.md: the closed-form comparisons and the mesh
//! convergence of the free inflation's end pressure.
//!
//! Run: `cargo run --release --example verification_tables`

use sizing::closed_form::{cylinder_pressure, sphere_pressure};
use sizing::material::{MembraneOgden, Ogden};
use sizing::mesh::sphere::{cube_sphere, rigid_body_supports};
use sizing::problem::{EndCondition, InflationSpec, Problem};
use sizing::solve::ImplicitSettings;
use sizing::units::{mmhg_to_mpa, mpa_to_mmhg};
use sizing::{solve_implicit, Model};

fn sphere(n: usize) -> Model {
    let r = 10.0;
    let mesh = cube_sphere(r, n);
    let held = rigid_body_supports(&mesh, r);
    let v_ref_ml = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / 1000.0;
    Model::new(mesh, &held, MembraneOgden::ptsx405(), 0.05, v_ref_ml).unwrap()
}

fn settings(v0_ml: f64, v_end_ml: f64, increments: usize) -> ImplicitSettings {
    ImplicitSettings::from_problem(&Problem {
        inflation: InflationSpec {
            v0_ml,
            v_end_ml,
            increments,
            ..Default::default()
        },
        ..Problem::default()
    })
}

fn main() {
    let law = Ogden::ptsx405();
    println!("## Sphere R = 10 mm, H = 0.05 mm (cube-sphere, n quads per cube edge)\n");
    println!("| n | quads | λ | p FE (mmHg) | p exact (mmHg) | rel. error |");
    println!("|---|---|---|---|---|---|");
    for n in [4, 8, 16, 32] {
        let model = sphere(n);
        let v0 = model.v0_ml;
        let curve = solve_implicit(&model, &settings(v0, v0 * 1.08f64.powi(3), 4), &mut |_| {});
        for p in &curve.points[1..] {
            let stretch = (1.0 + (p.volume_ml - v0) * 1000.0 / model.v_ref).cbrt();
            let exact = mpa_to_mmhg(sphere_pressure(&law, 0.05, 10.0, stretch));
            println!(
                "| {n} | {} | {stretch:.4} | {:.4} | {exact:.4} | {:.2e} |",
                model.elements.len(),
                p.pressure_mmhg,
                p.pressure_mmhg / exact - 1.0
            );
        }
    }
    println!("\n## Cylinder R = 10 mm, L = 60 mm, N = 24 around, ends held axially\n");
    println!("| λθ | p FE (mmHg) | p exact, apothem (mmHg) | rel. error |");
    println!("|---|---|---|---|");
    let mut problem = Problem::default();
    problem.balloon.profile = vec![[-30.0, 10.0], [30.0, 10.0]];
    problem.balloon.n_around = 24;
    problem.balloon.element_length = 6.0;
    problem.balloon.ends = EndCondition::Axial;
    problem.balloon.thickness = 0.05;
    let v_ref = Model::from_problem(&problem).unwrap().v_ref / 1000.0;
    problem.inflation = InflationSpec {
        v0_ml: v_ref,
        v_end_ml: v_ref * 1.15f64.powi(2),
        increments: 5,
        ..Default::default()
    };
    let model = Model::from_problem(&problem).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&problem), &mut |_| {});
    let apothem = 10.0 * (std::f64::consts::PI / 24.0).cos();
    for p in &curve.points[1..] {
        let hoop = (p.volume_ml / v_ref).sqrt();
        let exact = cylinder_pressure(&law, 0.05, apothem, hoop, 1.0);
        println!(
            "| {hoop:.4} | {:.6} | {:.6} | {:.1e} |",
            p.pressure_mmhg,
            mpa_to_mmhg(exact),
            mmhg_to_mpa(p.pressure_mmhg) / exact - 1.0
        );
    }
    println!("\n## Free inflation, mesh convergence of the pressure at 83.55 ml\n");
    println!("| around x along | quads | p(83.55 ml) mmHg | diameter mm | wall s |");
    println!("|---|---|---|---|---|");
    let base = Problem::from_toml(include_str!("../problems/ptsx405_free.toml"), "ptsx405_free.toml", &[]).unwrap();
    let mut results = Vec::new();
    // Refinement ratio 1.5 in both directions; the default mesh is 64 x 60.
    let ratio: f64 = 1.5;
    for (n_around, length) in [(48, 2.0667), (72, 2.0667 / 1.5), (108, 2.0667 / 2.25), (64, 1.55)] {
        let sets = [
            format!("balloon.n_around={n_around}"),
            format!("balloon.element_length={length}"),
        ];
        let p = base.with_overrides(&sets, "ptsx405_free.toml").unwrap();
        let model = Model::from_problem(&p).unwrap();
        let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&p), &mut |_| {});
        let end = curve.points.last().unwrap();
        println!(
            "| {n_around} x {} | {} | {:.4} | {:.4} | {:.2} |",
            model.elements.len() / n_around,
            model.elements.len(),
            end.pressure_mmhg,
            end.diameter_mm,
            curve.stats.wall_s
        );
        results.push((end.pressure_mmhg, end.diameter_mm, curve.status()));
    }
    let (p1, p2, p3) = (results[0].0, results[1].0, results[2].0);
    let order = ((p1 - p2) / (p2 - p3)).abs().ln() / ratio.ln();
    let extrapolated = p3 + (p3 - p2) / (ratio.powf(order) - 1.0);
    let p_default = results[3].0;
    println!("\nobserved order {order:.2}; Richardson extrapolation {extrapolated:.3} mmHg; default-mesh (64 x 60) error {:.2e}", p_default / extrapolated - 1.0);
    let (d1, d2, d3) = (results[0].1, results[1].1, results[2].1);
    let order_d = ((d1 - d2) / (d2 - d3)).abs().ln() / ratio.ln();
    println!(
        "diameter: observed order {order_d:.2}; statuses {:?}",
        results.iter().map(|r| r.2).collect::<Vec<_>>()
    );
}
