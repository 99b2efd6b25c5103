//! Gap kernels: sign, projection, and derivatives against central differences.

use super::super::patch::{shape, shape_grad, Patch};
use super::super::vec3::{add, dot, norm, scale, sub, Vec3};
use super::super::{gap, gap_derivatives, project, project_from, ContactError, NodeGap, Region};
use super::{curved_patch, flatten, unflatten, Rng};

fn derivs(u: &[f64; 15]) -> NodeGap {
    let (xs, nodes) = unflatten(u);
    gap_derivatives(xs, &nodes).unwrap()
}

fn value(u: &[f64; 15]) -> f64 {
    let (xs, nodes) = unflatten(u);
    gap(xs, &nodes).unwrap()
}

fn max_abs(m: &[[f64; 15]; 15]) -> f64 {
    m.iter().flatten().fold(0.0, |a, v| a.max(v.abs()))
}

/// Checks gradient and Hessian of the gap at u against central differences.
fn check_against_differences(u: &[f64; 15], region: Region) {
    let d = derivs(u);
    assert_eq!(d.projection.region, region, "at {u:?}");
    let gscale = d.grad.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    let hscale = max_abs(&d.hess).max(1e-3);
    let h1 = 1e-6;
    for j in 0..15 {
        let (mut up, mut um) = (*u, *u);
        up[j] += h1;
        um[j] -= h1;
        let fd = (value(&up) - value(&um)) / (2.0 * h1);
        assert!(
            (fd - d.grad[j]).abs() < 1e-8 * gscale,
            "grad {j}: {fd} vs {}",
            d.grad[j]
        );
        let (dp, dm) = (derivs(&up), derivs(&um));
        for i in 0..15 {
            let fd = (dp.grad[i] - dm.grad[i]) / (2.0 * h1);
            assert!(
                (fd - d.hess[i][j]).abs() < 1e-7 * hscale,
                "hess {i},{j} from gradients: {fd} vs {}",
                d.hess[i][j]
            );
        }
    }
    let h2 = 1e-4;
    for i in 0..15 {
        for j in 0..=i {
            let at = |si: f64, sj: f64| {
                let mut v = *u;
                v[i] += si * h2;
                v[j] += sj * h2;
                value(&v)
            };
            let fd = (at(1.0, 1.0) - at(1.0, -1.0) - at(-1.0, 1.0) + at(-1.0, -1.0)) / (4.0 * h2 * h2);
            assert!(
                (fd - d.hess[i][j]).abs() < 2e-5 * hscale,
                "hess {i},{j} from values: {fd} vs {}",
                d.hess[i][j]
            );
        }
    }
}

/// A slave node at distance g0 along the normal from the patch point at ζ0.
fn slave_above(nodes: &[Vec3; 4], z0: [f64; 2], g0: f64) -> Vec3 {
    let p = Patch::new(nodes);
    let (n, _) = p.normal(z0[0], z0[1]);
    sub(p.point(z0[0], z0[1]), scale(g0, n))
}

#[test]
fn sign_convention_on_a_flat_face() {
    // y_ξ × y_η = +z here, so the wall lies at z > 0 and the lumen at z < 0.
    let nodes = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let d = gap_derivatives([0.3, 0.6, -1.0], &nodes).unwrap();
    approx::assert_relative_eq!(d.gap, 1.0, epsilon = 1e-15);
    assert_eq!(d.projection.region, Region::Interior);
    assert!(
        gap([0.3, 0.6, 0.5], &nodes).unwrap() < 0.0,
        "inside the wall is penetrated"
    );
    approx::assert_relative_eq!(d.grad[2], -1.0, epsilon = 1e-15);
    // The master nodes share the normal by their shape functions at (ξ, η) = (−0.4, 0.2).
    let n = shape(-0.4, 0.2);
    for a in 0..4 {
        approx::assert_relative_eq!(d.grad[3 * (a + 1) + 2], n[a], epsilon = 1e-14);
    }
}

#[test]
fn interior_derivatives_match_central_differences_on_curved_patches() {
    let mut rng = Rng::new(7);
    for case in 0..12 {
        let nodes = curved_patch(&mut rng, 0.25);
        let z0 = [rng.range(-0.6, 0.6), rng.range(-0.6, 0.6)];
        // Both sides of the wall and a node just touching it.
        let g0 = if case % 4 == 0 { 0.0 } else { rng.range(-0.3, 0.3) };
        let xs = slave_above(&nodes, z0, g0);
        let d = gap_derivatives(xs, &nodes).unwrap();
        assert!((d.projection.xi[0] - z0[0]).abs() < 1e-10 && (d.projection.xi[1] - z0[1]).abs() < 1e-10);
        approx::assert_abs_diff_eq!(d.gap, g0, epsilon = 1e-12);
        check_against_differences(&flatten(xs, &nodes), Region::Interior);
    }
}

/// ∇²g = (∇²φ* − ∇g∇gᵀ)/g with ∇²φ* = JᵀJ − Vᵀ(∂²φ/∂ζ²)⁻¹V, an independent route to
/// the interior Hessian (valid where g ≠ 0).
fn distance_form_hessian(xs: Vec3, nodes: &[Vec3; 4], z: [f64; 2], g: f64) -> [[f64; 15]; 15] {
    let p = Patch::new(nodes);
    let r = sub(p.point(z[0], z[1]), xs);
    let t = p.tangents(z[0], z[1]);
    let (nn, dn) = (shape(z[0], z[1]), shape_grad(z[0], z[1]));
    let c = |k: usize| if k == 0 { -1.0 } else { nn[k - 1] };
    let dc = |k: usize, al: usize| if k == 0 { 0.0 } else { dn[k - 1][al] };
    let rh = dot(r, p.h);
    let k = [
        [dot(t[0], t[0]), dot(t[0], t[1]) + rh],
        [dot(t[0], t[1]) + rh, dot(t[1], t[1])],
    ];
    let det = k[0][0] * k[1][1] - k[0][1] * k[1][0];
    let kinv = [[k[1][1] / det, -k[0][1] / det], [-k[1][0] / det, k[0][0] / det]];
    let v: Vec<[f64; 15]> = (0..2)
        .map(|al| std::array::from_fn(|j| c(j / 3) * t[al][j % 3] + dc(j / 3, al) * r[j % 3]))
        .collect();
    let grad: [f64; 15] = std::array::from_fn(|j| c(j / 3) * r[j % 3] / g);
    let mut h = [[0.0; 15]; 15];
    for i in 0..15 {
        for j in 0..15 {
            let jtj = if i % 3 == j % 3 { c(i / 3) * c(j / 3) } else { 0.0 };
            let mut implicit = 0.0;
            for a in 0..2 {
                for b in 0..2 {
                    implicit += v[a][i] * kinv[a][b] * v[b][j];
                }
            }
            h[i][j] = (jtj - implicit - grad[i] * grad[j]) / g;
        }
    }
    h
}

#[test]
fn interior_hessian_equals_the_distance_form() {
    let mut rng = Rng::new(11);
    for _ in 0..20 {
        let nodes = curved_patch(&mut rng, 0.3);
        let z0 = [rng.range(-0.8, 0.8), rng.range(-0.8, 0.8)];
        let g0 = rng.range(0.05, 0.4) * if rng.range(-1.0, 1.0) > 0.0 { 1.0 } else { -1.0 };
        let xs = slave_above(&nodes, z0, g0);
        let d = gap_derivatives(xs, &nodes).unwrap();
        let other = distance_form_hessian(xs, &nodes, d.projection.xi, d.gap);
        let scale = max_abs(&d.hess);
        for i in 0..15 {
            for j in 0..15 {
                assert!(
                    (d.hess[i][j] - other[i][j]).abs() < 1e-10 * scale,
                    "{i},{j}: {} vs {} at {:?}, z0 {z0:?} g0 {g0}",
                    d.hess[i][j],
                    other[i][j],
                    d.projection
                );
            }
        }
    }
}

/// A curved face and slave nodes beyond its edge ξ = 1 and its corner (1, 1), on both
/// sides of the face's plane.
#[test]
fn edge_and_corner_derivatives_match_central_differences() {
    let mut rng = Rng::new(3);
    for _ in 0..6 {
        let nodes = curved_patch(&mut rng, 0.15);
        let p = Patch::new(&nodes);
        let t = p.tangents(1.0, 0.2);
        let (n, _) = p.normal(1.0, 0.2);
        let out = scale(1.0 / norm(t[0]), t[0]);
        for side in [1.0, -1.0] {
            let xs = add(p.point(1.0, 0.2), add(scale(0.3, out), scale(-0.2 * side, n)));
            check_against_differences(&flatten(xs, &nodes), Region::Edge { held: 0 });
        }
        let t = p.tangents(1.0, 1.0);
        let diag = add(scale(1.0 / norm(t[0]), t[0]), scale(1.0 / norm(t[1]), t[1]));
        let xs = add(
            p.point(1.0, 1.0),
            add(scale(0.3, diag), scale(-0.2, p.normal(1.0, 1.0).0)),
        );
        check_against_differences(&flatten(xs, &nodes), Region::Corner);
    }
}

#[test]
fn value_and_gradient_are_continuous_where_the_region_changes() {
    let mut rng = Rng::new(5);
    let nodes = curved_patch(&mut rng, 0.2);
    let p = Patch::new(&nodes);
    let (n, _) = p.normal(1.0, 0.1);
    let foot = p.point(1.0, 0.1);
    // The point whose closest point is exactly on the edge, moved ±ε along the tangent.
    let xs = sub(foot, scale(0.3, n));
    let t = p.tangents(1.0, 0.1)[0];
    let eps = 1e-7;
    let inside = gap_derivatives(sub(xs, scale(eps / norm(t), t)), &nodes).unwrap();
    let beyond = gap_derivatives(add(xs, scale(eps / norm(t), t)), &nodes).unwrap();
    assert_eq!(inside.projection.region, Region::Interior);
    assert_eq!(beyond.projection.region, Region::Edge { held: 0 });
    assert!((inside.gap - beyond.gap).abs() < 1e-6);
    for j in 0..15 {
        assert!((inside.grad[j] - beyond.grad[j]).abs() < 1e-5, "grad {j}");
    }
}

#[test]
fn projection_is_the_closest_point_of_a_dense_sample() {
    let mut rng = Rng::new(19);
    for _ in 0..30 {
        let nodes = curved_patch(&mut rng, 0.35);
        let p = Patch::new(&nodes);
        let xs = add(p.c, rng.vec3(1.5));
        let pr = project(xs, &p).unwrap();
        let m = 300;
        let mut best = f64::INFINITY;
        for i in 0..=m {
            for j in 0..=m {
                let z = [-1.0 + 2.0 * i as f64 / m as f64, -1.0 + 2.0 * j as f64 / m as f64];
                best = best.min(norm(sub(p.point(z[0], z[1]), xs)));
            }
        }
        // The sample spacing is 2/300 of a unit patch: it lies at most O(1e-4) above the minimum.
        assert!(pr.distance <= best + 1e-14, "{} > sampled {best}", pr.distance);
        assert!(best - pr.distance < 1e-3, "sample {best} far above {}", pr.distance);
    }
}

#[test]
fn projection_converges_beyond_the_centre_of_curvature_and_from_a_warm_start() {
    let mut rng = Rng::new(23);
    let nodes = curved_patch(&mut rng, 0.4);
    let p = Patch::new(&nodes);
    // Far beyond the twisted patch, where r·h makes ∂²φ/∂ζ² indefinite and two opposite
    // corners are both local minima: the sample start must pick the global one, a warm
    // start may settle in the other.
    let xs = sub(p.c, scale(6.0, p.normal(0.0, 0.0).0));
    let cold = project(xs, &p).unwrap();
    let warm = project_from(xs, &p, [0.9, -0.9]).unwrap();
    assert!(cold.iterations <= 20 && warm.iterations <= 30);
    assert!(cold.distance <= warm.distance + 1e-12, "{cold:?} {warm:?}");
    assert_eq!((cold.region, warm.region), (Region::Corner, Region::Corner));
    let near = sub(p.point(0.3, -0.2), scale(0.1, p.normal(0.3, -0.2).0));
    let warm = project_from(near, &p, [-1.0, 1.0]).unwrap();
    assert!(
        (warm.xi[0] - 0.3).abs() < 1e-12 && (warm.xi[1] + 0.2).abs() < 1e-12,
        "{warm:?}"
    );
}

#[test]
fn degenerate_patch_is_an_error() {
    let line = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
    assert!(matches!(
        gap_derivatives([0.5, 1.0, 0.0], &line),
        Err(ContactError::DegeneratePatch { .. })
    ));
    let point = [[1.0, 1.0, 1.0]; 4];
    assert!(gap([0.0, 0.0, 0.0], &point).is_err());
}
