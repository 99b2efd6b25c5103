//! Study test 2 (the tube alone, problems/tube_compliance.toml): mesh convergence of the
//! end volume and distensibility, and their dependence on Poisson's ratio (tables of
//! notes/tube.md and notes/verification.md).
//!
//!   cargo run --release --example tube_studies -- mesh    # 1×24×15, 2×48×30, 4×96×60 hexes
//!   cargo run --release --example tube_studies -- nu      # ν = 0.45, 0.49, 0.499 on 2×48×30
//!   cargo run --release --example tube_studies -- one NR NA NL NU   # a single run
//!
//! Quantities at the study's end pressure P* = 99.24 mmHg, interpolated linearly between
//! the last two curve points (the run stops at the first point above P*): the injected
//! volume ΔV = V(P*) − V0 (V0 = 18.80 ml, the problem's recorded lumen volume),
//! D = ΔV/(P* V0), the mid diameter d(P*). Mesh convergence: each refinement halves the
//! element size in every direction, so the observed order is
//!   p = ln((f1 − f2)/(f2 − f3))/ln 2,   Richardson extrapolation f∞ = f3 + (f3 − f2)/(2^p − 1).
//! The ν study keeps E fixed.

use sizing::problem::Problem;
use sizing::solve::ImplicitSettings;
use sizing::{solve_implicit, Model};
use std::time::Instant;

const P_STAR: f64 = 99.24;
const V0: f64 = 18.80;

struct Row {
    label: String,
    hexes: usize,
    dv: f64,
    d: f64,
    diameter: f64,
    increments: usize,
    newton: usize,
    seconds: f64,
}

fn run(label: &str, nr: usize, na: usize, nl: usize, nu: f64) -> Row {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
    let sets = vec![
        format!("site.tube.n_radial={nr}"),
        format!("site.tube.n_around={na}"),
        format!("site.tube.n_along={nl}"),
        format!("site.wall.nu={nu}"),
        "output.vtk_every=0".to_string(),
    ];
    let problem = Problem::load(&path, &sets).unwrap();
    let t = Instant::now();
    let model = Model::from_problem(&problem).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&problem), &mut |_| {});
    let seconds = t.elapsed().as_secs_f64();
    assert!(curve.failure.is_none(), "{label}: {:?}", curve.failure);
    let pts = &curve.points;
    let k = pts
        .iter()
        .position(|p| p.pressure_mmhg >= P_STAR)
        .expect("the curve reaches P*");
    let (a, b) = (&pts[k - 1], &pts[k]);
    let s = (P_STAR - a.pressure_mmhg) / (b.pressure_mmhg - a.pressure_mmhg);
    let v = a.volume_ml + s * (b.volume_ml - a.volume_ml);
    let diameter = a.diameter_mm + s * (b.diameter_mm - a.diameter_mm);
    let dv = v - V0;
    let row = Row {
        label: label.to_string(),
        hexes: model.wall.as_ref().unwrap().hexes.len(),
        dv,
        d: dv / (P_STAR * V0),
        diameter,
        increments: pts.len() - 1,
        newton: curve.stats.newton_iterations,
        seconds,
    };
    eprintln!(
        "{label}: {} hexes, ΔV {:.4} ml, D {:.4e}, d {:.3} mm, {} increments, {} Newton, {:.1} s",
        row.hexes, row.dv, row.d, row.diameter, row.increments, row.newton, row.seconds
    );
    row
}

fn table(rows: &[Row]) {
    println!(
        "| case | hexes | ΔV at 99.24 mmHg (ml) | D (1/mmHg) | mid diameter (mm) | increments, Newton its, wall s |"
    );
    println!("|---|---|---|---|---|---|");
    for r in rows {
        println!(
            "| {} | {} | {:.4} | {:.4e} | {:.3} | {}, {}, {:.1} |",
            r.label, r.hexes, r.dv, r.d, r.diameter, r.increments, r.newton, r.seconds
        );
    }
}

fn order(name: &str, f: [f64; 3]) {
    let p = ((f[0] - f[1]) / (f[1] - f[2])).ln() / 2f64.ln();
    let extrapolated = f[2] + (f[2] - f[1]) / (2f64.powf(p) - 1.0);
    println!(
        "{name}: observed order {p:.2}, Richardson {extrapolated:.4}, finest mesh off by {:+.2} %",
        100.0 * (f[2] / extrapolated - 1.0)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("mesh") => {
            let rows: Vec<Row> = [(1, 24, 15), (2, 48, 30), (4, 96, 60)]
                .iter()
                .map(|&(nr, na, nl)| run(&format!("{nr}×{na}×{nl}"), nr, na, nl, 0.45))
                .collect();
            table(&rows);
            order("ΔV", [rows[0].dv, rows[1].dv, rows[2].dv]);
            order("mid diameter", [rows[0].diameter, rows[1].diameter, rows[2].diameter]);
        }
        Some("nu") => {
            let rows: Vec<Row> = [0.45, 0.49, 0.499]
                .iter()
                .map(|&nu| run(&format!("ν = {nu}"), 2, 48, 30, nu))
                .collect();
            table(&rows);
            let steps = [rows[1].dv - rows[0].dv, rows[2].dv - rows[1].dv];
            // 1 − 2ν falls by 5 and then by 10: a locking-free result changes ~linearly in it
            println!(
                "ΔV change 0.45→0.49: {:+.4} ml, 0.49→0.499: {:+.4} ml (ratio {:.1}; 1 − 2ν: 0.1, 0.02, 0.002)",
                steps[0],
                steps[1],
                steps[0] / steps[1]
            );
        }
        Some("one") => {
            let n: Vec<usize> = args[1..4].iter().map(|s| s.parse().unwrap()).collect();
            let nu: f64 = args.get(4).map_or(0.45, |s| s.parse().unwrap());
            table(&[run("one", n[0], n[1], n[2], nu)]);
        }
        _ => eprintln!("usage: tube_studies mesh | nu | one NR NA NL [NU]"),
    }
}
