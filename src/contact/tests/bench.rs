//! Cost measurements, run with `cargo test --release -- --ignored --nocapture`.

use std::time::Instant;

use super::super::patch::Patch;
use super::super::vec3::{add, Vec3};
use super::super::{gap_derivatives_at, nearest_faces, project, solve_contact_qp, ContactQp, Equality, QpSettings};
use super::qp::coupled_problem;
use super::search::tube;
use super::{curved_patch, Rng};

#[test]
#[ignore = "timing"]
fn bench_projection_and_gap_derivatives() {
    let mut rng = Rng::new(53);
    let patches: Vec<Patch> = (0..100).map(|_| Patch::new(&curved_patch(&mut rng, 0.2))).collect();
    let points: Vec<Vec3> = (0..1000).map(|k| add(patches[k % 100].c, rng.vec3(0.6))).collect();
    let reps = 100;
    let t = Instant::now();
    let mut sum = 0.0;
    for _ in 0..reps {
        for (k, &x) in points.iter().enumerate() {
            sum += project(x, &patches[k % 100]).unwrap().distance;
        }
    }
    let per_projection = t.elapsed().as_secs_f64() / (reps * points.len()) as f64;
    let t = Instant::now();
    for _ in 0..reps {
        for (k, &x) in points.iter().enumerate() {
            let p = &patches[k % 100];
            sum += gap_derivatives_at(x, p, project(x, p).unwrap()).hess[0][0];
        }
    }
    let per_gap = t.elapsed().as_secs_f64() / (reps * points.len()) as f64;
    eprintln!(
        "projection {:.2} us, projection + gap + gradient + Hessian {:.2} us ({sum:.3})",
        per_projection * 1e6,
        per_gap * 1e6
    );

    let (nodes, faces) = tube(&mut rng, 14.0, 40.0, 120, 60, 0.05);
    let slaves: Vec<Vec3> = (0..10_000)
        .map(|_| {
            let (t, rho) = (rng.range(0.0, 6.3), rng.range(12.5, 14.2));
            [rho * t.cos(), rho * t.sin(), rng.range(0.0, 40.0)]
        })
        .collect();
    let t = Instant::now();
    let found = nearest_faces(&nodes, &faces, &slaves, 1.0).unwrap();
    let hits = found.iter().filter(|f| f.is_some()).count();
    eprintln!(
        "search: {} faces, {} slaves ({hits} within 1 mm): {:.1} ms incl. grid build",
        faces.len(),
        slaves.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
}

#[test]
#[ignore = "timing"]
fn bench_qp_1000_and_10000_variables_100_contacts() {
    let mut rng = Rng::new(59);
    for nodes in [334, 3334] {
        let (p, q, a, gaps) = coupled_problem(&mut rng, nodes, 100);
        let qp = ContactQp {
            p: p.view(),
            q: &q,
            equality: Some(Equality { a: &a, b: 10.0 }),
            gaps: &gaps,
        };
        let reps = 5;
        let t = Instant::now();
        let mut last = None;
        for _ in 0..reps {
            last = Some(solve_contact_qp(&qp, &QpSettings::default()).unwrap());
        }
        let sol = last.unwrap();
        let active = sol.forces.iter().filter(|&&l| l > 1e-6).count();
        eprintln!(
            "QP n = {}, m = {}: {} iterations, {active} active, {:.1} ms per solve incl. setup (Clarabel {:.1} ms)",
            p.n,
            gaps.len(),
            sol.iterations,
            t.elapsed().as_secs_f64() * 1e3 / reps as f64,
            sol.solve_time_s * 1e3
        );
    }
}
