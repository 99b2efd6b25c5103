//! A closed quad sphere for verification: the six faces of a cube, each an n×n grid,
//! projected radially onto the sphere of radius R (no poles, no degenerate quads).
//! Nodes shared by neighbouring faces are merged, so the surface is closed.

use super::SurfaceMesh;
use std::collections::HashMap;

/// Cube-sphere of radius `radius` with `n` quads along each cube edge (6 n² quads).
pub fn cube_sphere(radius: f64, n: usize) -> SurfaceMesh {
    // Each face: a corner and two edge vectors with u × v along the outward normal.
    let faces: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
        ([1.0, -1.0, -1.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]),
        ([-1.0, 1.0, -1.0], [0.0, -2.0, 0.0], [0.0, 0.0, 2.0]),
        ([1.0, 1.0, -1.0], [-2.0, 0.0, 0.0], [0.0, 0.0, 2.0]),
        ([-1.0, -1.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]),
        ([-1.0, -1.0, 1.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]),
        ([-1.0, 1.0, -1.0], [2.0, 0.0, 0.0], [0.0, -2.0, 0.0]),
    ];
    let mut nodes = Vec::new();
    let mut index: HashMap<[i64; 3], usize> = HashMap::new();
    let mut quads = Vec::with_capacity(6 * n * n);
    for (corner, u, v) in faces {
        let mut id = |i: usize, j: usize| {
            let s = i as f64 / n as f64;
            let t = j as f64 / n as f64;
            let p: [f64; 3] = std::array::from_fn(|c| corner[c] + s * u[c] + t * v[c]);
            // Grid points are k/n·2−1 exactly up to rounding: key them on a fine lattice.
            let key = p.map(|c| (c * 4.0 * n as f64).round() as i64);
            *index.entry(key).or_insert_with(|| {
                let norm = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                nodes.push(p.map(|c| radius * c / norm));
                nodes.len() - 1
            })
        };
        for j in 0..n {
            for i in 0..n {
                quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    SurfaceMesh {
        nodes,
        quads,
        caps: Vec::new(),
        rings: Vec::new(),
    }
}

/// Held-dof flags that remove the rigid motions of a cube-sphere (3-2-1 supports):
/// the south pole fully, the north pole in x and y, the +x point in y. All are compatible
/// with a uniform expansion plus a translation, so they add no reaction to an inflation.
/// Needs an even `n` (nodes at the face centres).
pub fn rigid_body_supports(mesh: &SurfaceMesh, radius: f64) -> Vec<bool> {
    let find = |p: [f64; 3]| {
        mesh.nodes
            .iter()
            .position(|q| (0..3).all(|c| (q[c] - p[c]).abs() < 1e-9 * radius))
            .expect("cube-sphere with an even number of quads per edge")
    };
    let (bottom, top, side) = (
        find([0.0, 0.0, -radius]),
        find([0.0, 0.0, radius]),
        find([radius, 0.0, 0.0]),
    );
    let mut held = vec![false; 3 * mesh.nodes.len()];
    held[3 * bottom..3 * bottom + 3].fill(true);
    held[3 * top] = true;
    held[3 * top + 1] = true;
    held[3 * side + 1] = true;
    held
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check_closed;

    #[test]
    fn cube_sphere_is_closed_with_euler_characteristic_two() {
        for n in [1, 2, 5] {
            let mesh = cube_sphere(3.0, n);
            check_closed(&mesh).unwrap();
            // V - E + F = 2 with E = 2F for quads: V = F + 2.
            assert_eq!(mesh.nodes.len(), mesh.quads.len() + 2);
            for p in &mesh.nodes {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                assert!((r - 3.0).abs() < 1e-12);
            }
        }
    }
}
