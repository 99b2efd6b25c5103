//! Node-to-surface gap between a slave node x_s and a bilinear master patch, with its
//! exact gradient and Hessian in the 15 coordinates u = (x_s, x0, x1, x2, x3).
//!
//! **Sign.** With ζ* the closest point (see `projection`), r = y(ζ*) − x_s and n the unit
//! normal at ζ*, pointing into the wall:
//!
//! ```text
//! g = r·n      > 0: separated (x_s in the lumen),  < 0: penetrated (x_s inside the wall)
//! ```
//!
//! **Interior closest point** (r·y_α = 0, so r = g n). Because y_α·n = 0 and n·dn = 0, the
//! variation is dg = n·(Σ N_a dx_a − dx_s), i.e. ∂g/∂x_s = −n, ∂g/∂x_a = N_a n. Its
//! variation gives the Hessian column for each direction du:
//!
//! ```text
//! u_α = (Σ N_b dx_b − dx_s)·y_α,   w_α = n·Σ N_b,α dx_b
//! (a_αβ + g b_αβ) dζ_β = −(u_α + g w_α)          (variation of r·y_α = 0)
//! e_α = w_α + b_αβ dζ_β = n·dy_α,   dn = −a^{αβ} e_α y_β
//! d(∂g/∂x_s) = −dn,   d(∂g/∂x_a) = N_a dn + (N_a,α dζ_α) n
//! ```
//!
//! with a_αβ = y_α·y_β and b_αβ = n·y_αβ. The term g b in the 2×2 matrix and b dζ in e
//! carry the curvature of the closest-point projection; both stay finite at g = 0.
//!
//! **Edge or corner** (a coordinate held at ±1). The closest point lies on a straight
//! edge or at a node and r is no longer normal to the patch, so the gap is the signed
//! distance g = s|r|, s = sign(r·n). With φ* = ½|r|² at the constrained minimum,
//! J = ∂r/∂u = [−I, N_0 I, …, N_3 I] and α the free coordinate of an edge,
//!
//! ```text
//! ∇φ* = Jᵀr,   ∇²φ* = JᵀJ − v vᵀ/|y_α|²,   v = Jᵀy_α + (∂y_α/∂u)ᵀ r   (no v at a corner)
//! ∇g = ∇φ*/g = [−ν, N_a ν], ν = r/g,    ∇²g = (∇²φ* − ∇g ∇gᵀ)/g
//! ```
//!
//! (y_αα = 0 on a bilinear edge). Value and gradient join the interior formulas
//! continuously where the region changes (there r ∥ n, ν = n); the Hessian jumps there,
//! and grows like 1/g near a ridge, which is geometry, not a defect. Below a floor of
//! 1e-6 of the patch size the 1/g is capped so that the caller never meets infinity.

use super::patch::{shape, shape_grad, Patch};
use super::projection::{project, Projection, Region};
use super::vec3::{dot, norm, scale, sub, Vec3};
use super::ContactError;

/// Relative floor on |g| in the edge and corner Hessians (see the module doc).
const EDGE_GAP_FLOOR: f64 = 1e-6;

/// Gap, gradient and Hessian over u = (x_s, x0, x1, x2, x3), node-major.
#[derive(Debug, Clone)]
pub struct NodeGap {
    pub gap: f64,
    pub grad: [f64; 15],
    pub hess: [[f64; 15]; 15],
    /// Unit contact direction ν (∂g/∂x_s = −ν): the normal n for interior points.
    pub direction: Vec3,
    pub projection: Projection,
}

/// Coefficient of each of the five nodes in r = Σ N_a x_a − x_s and in y_α.
fn node_weights(z: [f64; 2]) -> ([f64; 5], [[f64; 2]; 5]) {
    let n = shape(z[0], z[1]);
    let dn = shape_grad(z[0], z[1]);
    ([-1.0, n[0], n[1], n[2], n[3]], [[0.0; 2], dn[0], dn[1], dn[2], dn[3]])
}

/// Gap value alone (for line searches and finite-difference checks).
pub fn gap(xs: Vec3, nodes: &[Vec3; 4]) -> Result<f64, ContactError> {
    let patch = Patch::new(nodes);
    let pr = project(xs, &patch)?;
    Ok(gap_value(xs, &patch, &pr))
}

fn gap_value(xs: Vec3, patch: &Patch, pr: &Projection) -> f64 {
    let r = sub(pr.point, xs);
    let (n, _) = patch.normal(pr.xi[0], pr.xi[1]);
    match pr.region {
        Region::Interior => dot(r, n),
        _ => dot(r, n).signum() * norm(r),
    }
}

/// Projects x_s onto the patch and returns the gap with its derivatives.
pub fn gap_derivatives(xs: Vec3, nodes: &[Vec3; 4]) -> Result<NodeGap, ContactError> {
    let patch = Patch::new(nodes);
    let pr = project(xs, &patch)?;
    Ok(gap_derivatives_at(xs, &patch, pr))
}

/// Gap and derivatives for a projection already found (e.g. by the proximity search).
pub fn gap_derivatives_at(xs: Vec3, patch: &Patch, pr: Projection) -> NodeGap {
    let gap = gap_value(xs, patch, &pr);
    let (n, _) = patch.normal(pr.xi[0], pr.xi[1]);
    let (direction, hess) = match pr.region {
        Region::Interior => (n, interior_hessian(patch, pr.xi, n, gap)),
        Region::Edge { held } => distance_parts(xs, patch, &pr, n, gap, Some(1 - held)),
        Region::Corner => distance_parts(xs, patch, &pr, n, gap, None),
    };
    let (c, _) = node_weights(pr.xi);
    let grad = std::array::from_fn(|j| c[j / 3] * direction[j % 3]);
    NodeGap {
        gap,
        grad,
        hess,
        direction,
        projection: pr,
    }
}

fn inverse2(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]]
}

fn mul2(m: [[f64; 2]; 2], v: [f64; 2]) -> [f64; 2] {
    [m[0][0] * v[0] + m[0][1] * v[1], m[1][0] * v[0] + m[1][1] * v[1]]
}

fn interior_hessian(patch: &Patch, z: [f64; 2], n: Vec3, g: f64) -> [[f64; 15]; 15] {
    let t = patch.tangents(z[0], z[1]);
    let (c, dc) = node_weights(z);
    let a = [[dot(t[0], t[0]), dot(t[0], t[1])], [dot(t[0], t[1]), dot(t[1], t[1])]];
    let b12 = dot(n, patch.h);
    let a_inv = inverse2(a);
    let k_inv = inverse2([[a[0][0], a[0][1] + g * b12], [a[1][0] + g * b12, a[1][1]]]);
    let mut hess = [[0.0; 15]; 15];
    for j in 0..15 {
        let (k, i) = (j / 3, j % 3);
        let w = [dc[k][0] * n[i], dc[k][1] * n[i]];
        let rhs = [c[k] * t[0][i] + g * w[0], c[k] * t[1][i] + g * w[1]];
        let dz = mul2(k_inv, rhs).map(|v| -v);
        let e = [w[0] + b12 * dz[1], w[1] + b12 * dz[0]];
        let f = mul2(a_inv, e);
        let dn: Vec3 = std::array::from_fn(|m| -(f[0] * t[0][m] + f[1] * t[1][m]));
        for node in 0..5 {
            let along = dc[node][0] * dz[0] + dc[node][1] * dz[1];
            for m in 0..3 {
                hess[3 * node + m][j] = c[node] * dn[m] + along * n[m];
            }
        }
    }
    symmetrised(hess)
}

/// The analytic Hessian is symmetric; averaging removes the rounding asymmetry so that
/// the caller can hand its upper triangle to a solver.
fn symmetrised(mut h: [[f64; 15]; 15]) -> [[f64; 15]; 15] {
    for i in 0..15 {
        for j in 0..i {
            let m = 0.5 * (h[i][j] + h[j][i]);
            h[i][j] = m;
            h[j][i] = m;
        }
    }
    h
}

/// Contact direction and Hessian of the signed distance g = s|r| to an edge (`free` is
/// the coordinate that moves along it) or to a corner node (`free` is None).
fn distance_parts(
    xs: Vec3,
    patch: &Patch,
    pr: &Projection,
    n: Vec3,
    g: f64,
    free: Option<usize>,
) -> (Vec3, [[f64; 15]; 15]) {
    let r = sub(pr.point, xs);
    let dist = norm(r);
    let direction = if dist > 0.0 { scale(g.signum() / dist, r) } else { n };
    let floor = EDGE_GAP_FLOOR * patch.size();
    let g_cap = if g.abs() < floor { floor.copysign(g) } else { g };
    let (c, dc) = node_weights(pr.xi);
    let mut hess = [[0.0; 15]; 15];
    for j in 0..15 {
        for l in 0..15 {
            let jtj = if j % 3 == l % 3 { c[j / 3] * c[l / 3] } else { 0.0 };
            hess[j][l] = jtj;
        }
    }
    if let Some(al) = free {
        let t = patch.tangents(pr.xi[0], pr.xi[1])[al];
        let v: [f64; 15] = std::array::from_fn(|j| c[j / 3] * t[j % 3] + dc[j / 3][al] * r[j % 3]);
        let tt = dot(t, t);
        for j in 0..15 {
            for l in 0..15 {
                hess[j][l] -= v[j] * v[l] / tt;
            }
        }
    }
    let grad: [f64; 15] = std::array::from_fn(|j| c[j / 3] * direction[j % 3]);
    for j in 0..15 {
        for l in 0..15 {
            hess[j][l] = (hess[j][l] - grad[j] * grad[l]) / g_cap;
        }
    }
    (direction, hess)
}
