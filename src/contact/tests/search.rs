//! Broad phase against brute force on a perturbed tube wall.

use super::super::patch::Patch;
use super::super::vec3::Vec3;
use super::super::{nearest_faces, project, ContactError, FaceGrid, Nearest};
use super::Rng;

/// Inner face of a tube of radius r about z, nt × nz quads, nodes jittered by `jitter`;
/// faces run (θ, z) so that y_ξ × y_η points radially out, into the wall.
pub fn tube(rng: &mut Rng, r: f64, len: f64, nt: usize, nz: usize, jitter: f64) -> (Vec<Vec3>, Vec<[usize; 4]>) {
    let mut nodes = Vec::new();
    for k in 0..=nz {
        for i in 0..nt {
            let t = 2.0 * std::f64::consts::PI * i as f64 / nt as f64;
            let j = rng.vec3(jitter);
            nodes.push([
                r * t.cos() + j[0],
                r * t.sin() + j[1],
                len * k as f64 / nz as f64 + j[2],
            ]);
        }
    }
    let id = |i: usize, k: usize| k * nt + i % nt;
    let mut faces = Vec::new();
    for k in 0..nz {
        for i in 0..nt {
            faces.push([id(i, k), id(i + 1, k), id(i + 1, k + 1), id(i, k + 1)]);
        }
    }
    (nodes, faces)
}

fn brute_force(nodes: &[Vec3], faces: &[[usize; 4]], x: Vec3, radius: f64) -> Vec<(f64, usize)> {
    let mut all: Vec<(f64, usize)> = faces
        .iter()
        .enumerate()
        .map(|(f, q)| (project(x, &Patch::new(&q.map(|n| nodes[n]))).unwrap().distance, f))
        .filter(|&(d, _)| d <= radius)
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    all
}

#[test]
fn grid_matches_brute_force_on_a_jittered_tube() {
    let mut rng = Rng::new(31);
    let (nodes, faces) = tube(&mut rng, 10.0, 20.0, 40, 16, 0.15);
    let radius = 1.5;
    let slaves: Vec<Vec3> = (0..2000)
        .map(|_| {
            let (t, rho) = (rng.range(0.0, 6.3), rng.range(7.5, 11.0));
            [rho * t.cos(), rho * t.sin(), rng.range(-1.0, 21.0)]
        })
        .collect();
    let found = nearest_faces(&nodes, &faces, &slaves, radius).unwrap();
    let (mut hits, mut misses) = (0, 0);
    for (x, got) in slaves.iter().zip(&found) {
        let reference = brute_force(&nodes, &faces, *x, radius);
        match (got, reference.first()) {
            (None, None) => misses += 1,
            (Some(Nearest { face, projection }), Some(&(d, f))) => {
                hits += 1;
                assert!(
                    (projection.distance - d).abs() < 1e-12,
                    "{} vs {d}",
                    projection.distance
                );
                // The face must agree unless a second face is as close (a shared edge).
                let tied = reference.get(1).is_some_and(|&(d2, _)| d2 - d < 1e-12);
                assert!(*face == f || tied, "face {face} vs {f} at {x:?}");
            }
            (g, r) => panic!("grid {g:?} vs brute force {r:?} at {x:?}"),
        }
    }
    // Both outcomes must be exercised by the sample.
    assert!(hits > 500 && misses > 200, "hits {hits}, misses {misses}");
}

#[test]
fn candidates_hold_every_face_within_the_radius() {
    let mut rng = Rng::new(37);
    let (nodes, faces) = tube(&mut rng, 10.0, 10.0, 24, 8, 0.2);
    let grid = FaceGrid::new(&nodes, &faces, 2.0).unwrap();
    for _ in 0..500 {
        let x = [rng.range(-11.0, 11.0), rng.range(-11.0, 11.0), rng.range(0.0, 10.0)];
        let cand: Vec<usize> = grid.candidates(x).collect();
        for (_, f) in brute_force(&nodes, &faces, x, 2.0) {
            assert!(cand.contains(&f), "face {f} missing at {x:?}");
        }
    }
}

#[test]
fn bad_search_input_is_an_error() {
    let nodes = vec![[0.0; 3]; 3];
    let faces = vec![[0, 1, 2, 3]];
    assert!(matches!(
        FaceGrid::new(&nodes, &faces, 1.0),
        Err(ContactError::InvalidInput(_))
    ));
    assert!(FaceGrid::new(&nodes, &[], 0.0).is_err());
    assert!(FaceGrid::new(&nodes, &[], f64::NAN).is_err());
}
