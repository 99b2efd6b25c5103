use super::*;
use crate::contact::smooth::face_neighbours;

/// A lumen grid of `around` nodes on rings at z = 0, dz, … (`rows` rings): node (i, j) at
/// radius `radius(i, j)` and angle 2πi/around, faces numbered so that y_ξ × y_η points
/// out of the lumen (into the wall), face (i, j) = f(j·around + i).
fn ring_grid(
    around: usize,
    rows: usize,
    dz: f64,
    radius: impl Fn(usize, usize) -> f64,
) -> (Vec<Vec3>, Vec<[usize; 4]>) {
    let node = |i: usize, j: usize| j * around + i % around;
    let x = (0..rows)
        .flat_map(|j| (0..around).map(move |i| (i, j)))
        .map(|(i, j)| {
            let t = std::f64::consts::TAU * i as f64 / around as f64;
            let r = radius(i, j);
            [r * t.cos(), r * t.sin(), j as f64 * dz]
        })
        .collect();
    let faces = (0..rows - 1)
        .flat_map(|j| (0..around).map(move |i| [node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)]))
        .collect();
    (x, faces)
}

fn control_point(stencil: &SplineStencil, x: &[Vec3], a: usize, b: usize) -> Vec3 {
    let mut p = [0.0; 3];
    for &(k, c) in &stencil.control[a][b] {
        for d in 0..3 {
            p[d] += c * x[stencil.nodes[k]][d];
        }
    }
    p
}

/// Source: the construction (module doc). Goal: every face of a straight tube's lumen has
/// a patch whose 16 control points are the ring nodes around it, past the held ends the
/// rows extrapolated, which on a straight tube are the next rings exactly.
/// Expected: control points equal the ring positions to rounding (1e-12 mm on 10 mm).
#[test]
fn stencils_of_a_tube_lumen_are_its_rings_extrapolated_past_the_ends() {
    let (around, rows, dz) = (12, 5, 1.5);
    let (x, faces) = ring_grid(around, rows, dz, |_, _| 10.0);
    let stencils = spline_stencils(&faces, &face_neighbours(&faces), SplineKind::BSpline);
    for (f, stencil) in stencils.iter().enumerate() {
        let stencil = stencil.as_ref().expect("a regular grid has a patch at every face");
        let (i, j) = (f % around, f / around);
        let border = j == 0 || j == rows - 2;
        assert_eq!(stencil.nodes.len(), if border { 12 } else { 16 }, "face {f}");
        for a in 0..4 {
            for b in 0..4 {
                let t = std::f64::consts::TAU * (i as f64 + a as f64 - 1.0) / around as f64;
                let z = (j as f64 + b as f64 - 1.0) * dz;
                let expected = [10.0 * t.cos(), 10.0 * t.sin(), z];
                let p = control_point(stencil, &x, a, b);
                for d in 0..3 {
                    assert!(
                        (p[d] - expected[d]).abs() < 1e-12,
                        "face {f}, control ({a}, {b}): {p:?} vs {expected:?}"
                    );
                }
            }
        }
    }
}

/// Source: the uniform cubic B-spline and the Catmull–Rom curve of a regular N-gon of
/// radius R (closed forms). Goal: the gap is measured to the spline. Set-up: 16 nodes
/// around, a slave at radius 0.9 R on the ray through a knot and through a mid-face.
/// Expected: by symmetry the closest point lies on the same ray; B-spline at R (2 + cos θ)/3
/// at the knot and R (23 cos(θ/2) + cos(3θ/2))/24 mid-face (B = 1/48, 23/48, 23/48, 1/48
/// at s = ½), Catmull–Rom at R at the knot and R (9 cos(θ/2) − cos(3θ/2))/8 mid-face
/// (B = −1/16, 9/16, 9/16, −1/16); the projection converges to 1e-13 in ζ, so 1e-12 mm.
#[test]
fn the_spline_of_a_ring_lies_at_its_closed_form_radius() {
    let (around, radius) = (16, 14.0);
    let (x, faces) = ring_grid(around, 6, 2.0, |_, _| radius);
    let theta = std::f64::consts::TAU / around as f64;
    let (c1, c3) = ((0.5 * theta).cos(), (1.5 * theta).cos());
    let cases = [
        (
            SplineKind::BSpline,
            radius * (2.0 + theta.cos()) / 3.0,
            radius * (23.0 * c1 + c3) / 24.0,
        ),
        (SplineKind::CatmullRom, radius, radius * (9.0 * c1 - c3) / 8.0),
    ];
    for (kind, knot, mid) in cases {
        let stencils = spline_stencils(&faces, &face_neighbours(&faces), kind);
        let stencil = stencils[2 * around + 3].as_ref().unwrap();
        for (angle, expected, start) in [(3.0 * theta, knot, [-0.9, 0.0]), (3.5 * theta, mid, [0.1, 0.1])] {
            let r = 0.9 * radius;
            let xs = [r * angle.cos(), r * angle.sin(), 5.0];
            let (gap, zeta) = spline_gap(stencil, &x, xs, start, 1.5).expect("the projection converges");
            assert!(
                (gap - (expected - r)).abs() < 1e-12,
                "{kind:?}: gap {gap} vs {}",
                expected - r
            );
            assert!(zeta[1].abs() < 1e-12, "midway along: {zeta:?}");
        }
    }
    // The radii are the ones the module doc gives to leading order: the B-spline R θ²/6
    // inside at the knots (next term −R θ⁴/72, so within R θ⁴/50), the Catmull–Rom
    // 3Rθ⁴/128 inside mid-face (next term R θ⁶/512, so within R θ⁶/100).
    let (knot, mid) = (cases[0].1, cases[1].2);
    assert!(((radius - knot) - radius * theta * theta / 6.0).abs() < radius * theta.powi(4) / 50.0);
    assert!(((radius - mid) - 3.0 * radius * theta.powi(4) / 128.0).abs() < radius * theta.powi(6) / 100.0);
}

/// A lumen that is neither circular nor straight: elliptic, tapering, nodes shifted.
fn wavy_grid() -> (Vec<Vec3>, Vec<[usize; 4]>) {
    let (mut x, faces) = ring_grid(10, 6, 2.0, |i, j| 9.0 + 0.8 * (2.0 * i as f64).cos() + 0.3 * j as f64);
    for (n, p) in x.iter_mut().enumerate() {
        let k = n as f64;
        p[0] += 0.05 * (1.7 * k).sin();
        p[1] += 0.04 * (2.3 * k).cos();
        p[2] += 0.06 * (0.9 * k).sin();
    }
    (x, faces)
}

/// Source: the splines' continuity (module doc). Goal: no kink between patches. Set-up:
/// the wavy lumen (10 around, 5 faces along); along the edge ξ = 1 of face (i, j) and
/// ξ = −1 of face (i + 1, j), and η = 1 of (i, j) and η = −1 of (i, j + 1) (the same
/// orientation), points at five places. Expected: the point and both tangents agree (C¹)
/// on both kinds, and the second derivatives too on the B-spline (C²), to rounding of sums
/// of 16 terms of size 10 (1e-12); the Catmull–Rom's second derivative across the edge
/// differs (C¹ only): measured 1.48 mm at most here, and the bound 1e-3 lies far from
/// both that and the rounding, so the test tells the two kinds apart.
#[test]
fn neighbouring_patches_agree_along_their_edge() {
    let (x, faces) = wavy_grid();
    for kind in [SplineKind::BSpline, SplineKind::CatmullRom] {
        let stencils = spline_stencils(&faces, &face_neighbours(&faces), kind);
        let mut largest_jump = 0.0f64;
        // (face, its neighbour, along ξ = 1 | η = 1): interior, across the seam of the
        // ring, on the border row, and along the tube.
        for (f, g, along_xi) in [
            (23, 24, true),
            (29, 20, true),
            (1, 2, true),
            (3, 13, false),
            (32, 42, false),
        ] {
            let (sf, sg) = (stencils[f].as_ref().unwrap(), stencils[g].as_ref().unwrap());
            // The second derivative across the edge (y_ξξ or y_ηη in `local_frame`).
            let across = if along_xi { 3 } else { 5 };
            for t in [-1.0, -0.5, 0.0, 0.3, 1.0] {
                let (on_f, on_g) = if along_xi {
                    ([1.0, t], [-1.0, t])
                } else {
                    ([t, 1.0], [t, -1.0])
                };
                let (a, b) = (local_frame(sf, &x, on_f), local_frame(sg, &x, on_g));
                for (order, (u, v)) in a.iter().zip(&b).enumerate() {
                    let jump = (0..3).map(|d| (u[d] - v[d]).abs()).fold(0.0, f64::max);
                    if order == across && kind == SplineKind::CatmullRom {
                        largest_jump = largest_jump.max(jump);
                        continue;
                    }
                    assert!(
                        jump < 1e-12,
                        "{kind:?}, faces {f}/{g} at {t}, derivative {order}: {u:?} vs {v:?}"
                    );
                }
            }
        }
        if kind == SplineKind::CatmullRom {
            assert!(
                largest_jump > 1e-3,
                "the Catmull–Rom surface is C¹ only: jump {largest_jump:e}"
            );
        }
    }
}

/// Source: the derivatives in the module doc against central differences. Set-up: the
/// wavy lumen, a slave near the middle of an interior face, just inside; every coordinate
/// of the slave and the 16 nodes moved by ±h, h = 1e-6 mm, the projection redone from ζ*.
/// Expected: the gradient matches differences of the gap and the Hessian differences of
/// the exact gradient; their errors are O(h²·g''') ≈ 1e-12 plus rounding ε g / h ≈ 1e-9
/// (on terms of order 1), so 1e-7 absolute.
#[test]
fn gap_derivatives_match_finite_differences() {
    for kind in [SplineKind::BSpline, SplineKind::CatmullRom] {
        gap_derivatives_match_finite_differences_for(kind);
    }
}

fn gap_derivatives_match_finite_differences_for(kind: SplineKind) {
    let (x, faces) = wavy_grid();
    let stencils = spline_stencils(&faces, &face_neighbours(&faces), kind);
    let face = 23;
    let stencil = stencils[face].as_ref().unwrap();
    let centre = local_frame(stencil, &x, [0.2, -0.3])[0];
    let xs = [0.93 * centre[0], 0.95 * centre[1], centre[2] + 0.1];
    let (gap, zeta) = spline_gap(stencil, &x, xs, [0.0, 0.0], 1.5).unwrap();
    let (g0, grad, hess) = spline_gap_derivatives(stencil, &x, xs, zeta, true).unwrap();
    assert!((g0 - gap).abs() < 1e-14 && gap > 0.0);
    let dim = 3 * (stencil.nodes.len() + 1);
    let h = 1e-6;
    let moved = |i: usize, by: f64| {
        let (mut x, mut xs) = (x.clone(), xs);
        if i < 3 {
            xs[i] += by;
        } else {
            x[stencil.nodes[i / 3 - 1]][i % 3] += by;
        }
        let (_, z) = spline_gap(stencil, &x, xs, zeta, 1.5).unwrap();
        spline_gap_derivatives(stencil, &x, xs, z, false).unwrap()
    };
    for i in 0..dim {
        let (plus, minus) = (moved(i, h), moved(i, -h));
        let fd = (plus.0 - minus.0) / (2.0 * h);
        assert!((grad[i] - fd).abs() < 1e-7, "{kind:?} ∂g/∂u_{i}: {} vs {fd}", grad[i]);
        for j in 0..dim {
            let fd = (plus.1[j] - minus.1[j]) / (2.0 * h);
            assert!(
                (hess[i * dim + j] - fd).abs() < 1e-7,
                "{kind:?} ∂²g/∂u_{i}∂u_{j}: {} vs {fd}",
                hess[i * dim + j]
            );
        }
    }
}

/// Goal: a quad mesh that is not a regular grid gets no spline patch (it keeps the
/// Coons patch). Set-up: the six faces of a cube, every vertex shared by three faces.
/// Expected: no stencil.
#[test]
fn a_lumen_with_irregular_vertices_has_no_spline_patch() {
    let faces = vec![
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    assert!(spline_stencils(&faces, &face_neighbours(&faces), SplineKind::BSpline)
        .iter()
        .all(Option::is_none));
}
