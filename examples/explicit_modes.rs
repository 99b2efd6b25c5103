//! The slowest vibration of the inflated balloon at constant volume, from the implicit
//! solver's equilibria: the frequency that the explicit solver's damping and inflation
//! time are chosen against (notes/explicit.md).
//!
//! At an equilibrium (x, p) of the volume-controlled problem, small motions with the fill
//! incompressible obey M ü + K̃ u = ∇V μ, ∇Vᵀu = 0, K̃ = ∇²Π − p∇²V (the implicit solver's
//! matrix). The lowest ω² = min uᵀK̃u / uᵀMu over ∇Vᵀu = 0 is found by inverse iteration
//! with the constraint: z = K̃⁻¹(M y) − β K̃⁻¹∇V with β making ∇Vᵀz = 0, y ← z/‖z‖_M,
//! and the Rayleigh quotient of the iterate. (A nearly incompressible fill adds
//! (K_f/V) ∇V∇Vᵀ instead of the constraint; the constrained problem is its limit.)
//!
//! Run: `cargo run --release --example explicit_modes [-- PATH=VALUE ...]`.

use sizing::assembly::Assembler;
use sizing::solve::explicit::mass::LumpedMass;
use sizing::solve::linear::SparseCholesky;
use sizing::units::mmhg_to_mpa;
use sizing::{solve_implicit, ImplicitSettings, Model, Problem};

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let text = include_str!("../problems/ptsx405_free.toml");
    let problem = Problem::from_toml(text, "ptsx405_free.toml", &sets).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&problem), &mut |_| {});
    let mass = LumpedMass::new(&model, 1.0, &[]);
    let n = model.dofs.n_free;
    let mut m = vec![0.0; n];
    for (dof, eq) in model.dofs.equation.iter().enumerate() {
        if let Some(i) = eq {
            m[*i] = mass.node[dof / 3];
        }
    }
    println!(
        "{} quads, {} unknowns; slowest constant-volume mode at each implicit point",
        model.elements.len(),
        n
    );
    println!("| volume ml | pressure mmHg | ω₁ rad/s | f₁ Hz | iterations |");
    println!("|---|---|---|---|---|");
    let mut assembler = Assembler::new(&model);
    let mut out = assembler.new_output();
    let mut cholesky = SparseCholesky::new(assembler.pattern().clone());
    for (point, x) in curve.points.iter().zip(&curve.states).skip(1) {
        let p = mmhg_to_mpa(point.pressure_mmhg);
        assembler
            .assemble(&model, x, p, &mut out)
            .expect("a membrane-only model assembles");
        if cholesky.factor(&out.matrix).is_err() {
            println!(
                "| {:.2} | {:.1} | (K̃ not positive definite) | | |",
                point.volume_ml, point.pressure_mmhg
            );
            continue;
        }
        let mut b = out.grad_volume.clone();
        cholesky.solve_in_place(&mut b);
        let gb = dot(&out.grad_volume, &b);
        // Start from a smooth, volume-neutral pattern: the dofs' own ordering, alternating.
        let mut y: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.37).sin()).collect();
        let (mut lambda, mut iterations) = (f64::NAN, 0);
        let mut ky = vec![0.0; n];
        for k in 0..500 {
            let mut z: Vec<f64> = y.iter().zip(&m).map(|(a, w)| a * w).collect();
            cholesky.solve_in_place(&mut z);
            let beta = dot(&out.grad_volume, &z) / gb;
            z.iter_mut().zip(&b).for_each(|(zi, bi)| *zi -= beta * bi);
            let norm = z.iter().zip(&m).map(|(a, w)| a * a * w).sum::<f64>().sqrt();
            y = z.iter().map(|a| a / norm).collect();
            assembler.pattern().symmetric_mul(&out.matrix, &y, &mut ky);
            let next = dot(&y, &ky);
            iterations = k + 1;
            if (next - lambda).abs() <= 1e-10 * next.abs() {
                lambda = next;
                break;
            }
            lambda = next;
        }
        let omega = lambda.sqrt();
        println!(
            "| {:.2} | {:.1} | {:.0} | {:.0} | {iterations} |",
            point.volume_ml,
            point.pressure_mmhg,
            omega,
            omega / std::f64::consts::TAU
        );
    }
}
