//! The trilinear 8-node hexahedron on [−1, 1]³ in VTK_HEXAHEDRON order (identical to
//! Gmsh's element type 5): corner a sits at (ξ_a, η_a, ζ_a) = `CORNERS[a]`, with
//! N_a = (1 + ξ_a ξ)(1 + η_a η)(1 + ζ_a ζ) / 8.
//!
//! det J of a trilinear map is of degree 2 in each reference coordinate, so the 2×2×2
//! Gauss rule integrates it, and hence the element volume, exactly. It is not monotone
//! over the element: a concave element can be positive at every Gauss point yet negative
//! at a corner, which is why checks sample both.

/// Reference coordinates of the corners.
pub const CORNERS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// Local faces, each counter-clockwise seen from outside the element, so that the face
/// normal (node 0→1) × (node 0→3) points out of an element with det J > 0. Order:
/// ζ = −1, ζ = +1, η = −1, ξ = +1, η = +1, ξ = −1.
pub const FACES: [[usize; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [3, 7, 6, 2],
    [0, 4, 7, 3],
];

/// The 12 edges as corner pairs.
pub const EDGES: [[usize; 2]; 12] = [
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// The 2×2×2 Gauss points (weight 1 each), in corner order scaled by 1/√3.
pub fn gauss_points() -> [[f64; 3]; 8] {
    let g = 1.0 / 3f64.sqrt();
    CORNERS.map(|c| c.map(|s| s * g))
}

/// The coordinates of a hex's corners.
pub fn corner_coords(nodes: &[[f64; 3]], hex: &[usize; 8]) -> [[f64; 3]; 8] {
    hex.map(|n| nodes[n])
}

/// The columns of J = ∂x/∂(ξ, η, ζ) at a reference point: [x_ξ, x_η, x_ζ].
pub fn jacobian_columns(x: &[[f64; 3]; 8], p: [f64; 3]) -> [[f64; 3]; 3] {
    let mut cols = [[0.0; 3]; 3];
    for (a, c) in CORNERS.iter().enumerate() {
        let f = [1.0 + c[0] * p[0], 1.0 + c[1] * p[1], 1.0 + c[2] * p[2]];
        let dn = [
            c[0] * f[1] * f[2] / 8.0,
            f[0] * c[1] * f[2] / 8.0,
            f[0] * f[1] * c[2] / 8.0,
        ];
        for (col, d) in cols.iter_mut().zip(dn) {
            for i in 0..3 {
                col[i] += d * x[a][i];
            }
        }
    }
    cols
}

/// det J from its columns.
pub fn det(cols: &[[f64; 3]; 3]) -> f64 {
    dot(cols[0], cross(cols[1], cols[2]))
}

/// Element volume by the 2×2×2 Gauss rule (exact for a trilinear element).
pub fn hex_volume(x: &[[f64; 3]; 8]) -> f64 {
    gauss_points().iter().map(|&p| det(&jacobian_columns(x, p))).sum()
}

/// ∫ n dA of a bilinear quad (its vector area): half the cross product of its diagonals,
/// exact for a warped quad as for a flat one.
pub fn quad_vector_area(nodes: &[[f64; 3]], q: &[usize; 4]) -> [f64; 3] {
    let d02 = sub(nodes[q[2]], nodes[q[0]]);
    let d13 = sub(nodes[q[3]], nodes[q[1]]);
    cross(d02, d13).map(|c| 0.5 * c)
}

/// The same cycle of nodes up to a rotation of its starting point.
pub fn same_cycle(a: &[usize; 4], b: &[usize; 4]) -> bool {
    (0..4).any(|s| (0..4).all(|i| a[i] == b[(i + s) % 4]))
}

/// A face's nodes sorted, to recognise it whatever its orientation and starting node.
pub fn face_key(f: &[usize; 4]) -> [usize; 4] {
    let mut k = *f;
    k.sort_unstable();
    k
}

pub(super) use crate::vec3::{cross, dot, norm, sub};

#[cfg(test)]
mod tests {
    use super::*;

    fn box_corners(a: f64, b: f64, c: f64) -> [[f64; 3]; 8] {
        CORNERS.map(|p| [0.5 * a * (p[0] + 1.0), 0.5 * b * (p[1] + 1.0), 0.5 * c * (p[2] + 1.0)])
    }

    #[test]
    fn box_volume_and_jacobian() {
        let x = box_corners(2.0, 3.0, 0.5);
        assert!((hex_volume(&x) - 3.0).abs() < 1e-14);
        let j = jacobian_columns(&x, [0.3, -0.2, 0.9]);
        assert!((det(&j) - 3.0 / 8.0).abs() < 1e-15);
    }

    #[test]
    fn local_faces_point_out_of_the_unit_cube() {
        let x = box_corners(1.0, 1.0, 1.0);
        let nodes = x.to_vec();
        let centre = [0.5; 3];
        for f in FACES {
            let n = quad_vector_area(&nodes, &f);
            let c = sub(nodes[f[0]], centre);
            assert!((norm(n) - 1.0).abs() < 1e-15);
            assert!(dot(n, c) > 0.0, "face {f:?}");
        }
        // Every edge appears in exactly two faces, once in each direction: a closed surface.
        for [a, b] in EDGES {
            let uses = |p: usize, q: usize| {
                FACES
                    .iter()
                    .filter(|f| (0..4).any(|i| f[i] == p && f[(i + 1) % 4] == q))
                    .count()
            };
            assert_eq!((uses(a, b), uses(b, a)), (1, 1));
        }
    }
}
