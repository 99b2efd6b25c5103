//! Smoothed master surface: each lumen quad bulged along its edges so that the surface
//! meets the wall's nodal normals, and the node-to-surface gap on it.
//!
//! **Why.** On a faceted lumen a balloon node pressed against a flat face can gain
//! volume by sliding towards the face's corners (the radius grows like s²/2ρ along a
//! flat facet), which leaves the pressed balloon with a negative tangential stiffness
//! λ/ρ per node that a slack (wrinkled) membrane cannot resist, and at the corners the
//! gap has a kink. On a curved surface the same slide is neutral and the gap is smooth.
//!
//! **Edges.** Edge a→b, d = x_b − x_a, unit nodal normals n_a, n_b (fixed while an
//! increment is solved, see below), curve y(t) = (1 − t) x_a + t x_b − t(1 − t) c with
//!
//! ```text
//!   c = σ (n_a + n_b),   σ = d·(n_a − n_b) / (2 (1 + n_a·n_b)),
//! ```
//!
//! the bulge in the plane of the normals whose end tangents d ∓ c satisfy the sum of the
//! conditions (d − c)·n_a = 0, (d + c)·n_b = 0 (their difference, an S-shaped twist, is
//! left out: it is singular for parallel normals). c is the same for a→b and b→a, so
//! neighbouring patches share their edge curves (the surface is continuous). An arc of
//! radius R over an angle θ gets c = −2R sin²(θ/2)/cos(θ/2) e_r: the mid-edge point lies
//! R θ²/8 outside the chord, as on the circle, to O(θ⁴).
//!
//! **Patch** on [−1, 1]², bilinear part Σ N_a x_a (see `patch`), edges c0: x0→x1 (η = −1),
//! c1: x1→x2 (ξ = 1), c2: x3→x2 (η = 1), c3: x0→x3 (ξ = −1), q(t) = (1 − t²)/4:
//!
//! ```text
//!   y = Σ N_a x_a − q(ξ) A(η) − q(η) B(ξ),
//!   A(η) = ½(1 − η) c0 + ½(1 + η) c2,   B(ξ) = ½(1 − ξ) c3 + ½(1 + ξ) c1,
//! ```
//!
//! which reduces to each edge curve on its edge.
//!
//! **Gap.** The closest point ζ* solves r·y_α = 0 (r = y(ζ*) − x_s) by Newton from the
//! bilinear projection, unclamped (the polynomial extends smoothly a little past the
//! edges, where the face search may still pick this face); g = r·n with the unit normal
//! n = y_ξ × y_η/|·| into the wall.
//!
//! **Derivatives** in the 15 coordinates u = (x_s, x0..x3), normals held fixed. With them
//! fixed each bulge is linear in the corners, c_e = (n_a + n_b) w_eᵀ(x_b − x_a),
//! w_e = (n_a − n_b)/(2(1 + n_a·n_b)), so r = M(ζ) u with a 3 × 15 matrix polynomial in ζ
//! (`PatchMaps`), and y_α = M_α u, y_αβ = M_αβ u. As on the flat face (`contact::gap`):
//!
//! ```text
//!   ∇g = Mᵀ n                                   (r·y_α = 0 and n·dn = 0)
//!   (a + g b) Z = −(U + g W),  U_α = y_αᵀ M,  W_α = nᵀ M_α   (variation of r·y_α = 0)
//!   E = W + b Z,   Dn = −[y_ξ y_η] a⁻¹ E        (dn = −a^{αβ} (n·dy_α) y_β)
//!   ∇²g = Mᵀ Dn + Σ_α M_αᵀ n Z_α
//! ```
//!
//! with a_αβ = y_α·y_β, b_αβ = n·y_αβ and Z = ∂ζ*/∂u (2 × 15): a few 3 × 15 products,
//! where second-order dual numbers carried through the projection (kept as the tests'
//! reference) cost far more (measured in notes/benchmarks.md).
//!
//! **Normals** at each lumen node: the normalised sum of the cross products of the
//! diagonals of its faces (area-weighted normals). They are a function of the wall's
//! positions but are evaluated once per increment and held fixed inside it, so that the
//! gap stays a function of five nodes and Ψ a potential; the converged state satisfies
//! contact with the surface of the normals it was solved with (refreshed each increment).

use super::vec3::{cross, dot, norm, scale, sub, Vec3};
use crate::material::DualScalar;

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector3};

/// The projection is rejected beyond this in ζ (the face search then picks another face).
const ZETA_LIMIT: f64 = 1.5;

/// Newton iterations of the f64 projection.
const MAX_PROJECTION_STEPS: usize = 30;

/// Unit normal at each node from the faces around it (zero for nodes on no face).
pub fn nodal_normals(x: &[Vec3], faces: &[[usize; 4]]) -> Vec<Vec3> {
    let mut sum = vec![[0.0; 3]; x.len()];
    for f in faces {
        // (x2 − x0) × (x3 − x1) is twice the area times the normal of a planar quad.
        let n = cross(sub(x[f[2]], x[f[0]]), sub(x[f[3]], x[f[1]]));
        for &a in f {
            for c in 0..3 {
                sum[a][c] += n[c];
            }
        }
    }
    sum.into_iter()
        .map(|s| {
            let l = norm(s);
            if l > 0.0 {
                scale(1.0 / l, s)
            } else {
                s
            }
        })
        .collect()
}

type V<D> = [D; 3];

fn vsub<D: DualScalar>(a: V<D>, b: V<D>) -> V<D> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn vdot<D: DualScalar>(a: V<D>, b: V<D>) -> D {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn vcross<D: DualScalar>(a: V<D>, b: V<D>) -> V<D> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Σ w_k v_k.
fn combine<D: DualScalar, const N: usize>(w: [D; N], v: [V<D>; N]) -> V<D> {
    std::array::from_fn(|c| (0..N).fold(D::zero(), |acc, k| acc + w[k] * v[k][c]))
}

/// Bulge c of edge a→b (module doc).
fn edge_bulge<D: DualScalar>(xa: V<D>, xb: V<D>, na: Vec3, nb: Vec3) -> V<D> {
    let d = vsub(xb, xa);
    let w = sub(na, nb);
    let m = dot(na, nb);
    let sigma = (d[0] * w[0] + d[1] * w[1] + d[2] * w[2]) / (2.0 * (1.0 + m));
    std::array::from_fn(|c| sigma * (na[c] + nb[c]))
}

/// The bulged patch of one face: corner positions and edge bulges.
struct SmoothPatch<D> {
    x: [V<D>; 4],
    c: [V<D>; 4],
}

/// Point, first and second derivatives of the patch at (ξ, η).
struct Local<D> {
    y: V<D>,
    d: [V<D>; 2],
    dd: [[V<D>; 2]; 2],
}

impl<D: DualScalar> SmoothPatch<D> {
    fn new(x: [V<D>; 4], n: &[Vec3; 4]) -> Self {
        let c = [
            edge_bulge(x[0], x[1], n[0], n[1]),
            edge_bulge(x[1], x[2], n[1], n[2]),
            edge_bulge(x[3], x[2], n[3], n[2]),
            edge_bulge(x[0], x[3], n[0], n[3]),
        ];
        SmoothPatch { x, c }
    }

    fn at(&self, xi: D, eta: D) -> Local<D> {
        let one = D::one();
        let half = D::from(0.5);
        let quarter = D::from(0.25);
        let corners = super::patch::CORNERS;
        let n: [D; 4] = corners.map(|[a, b]| quarter * (one + xi * a) * (one + eta * b));
        let n_xi: [D; 4] = corners.map(|[a, b]| quarter * (one + eta * b) * a);
        let n_eta: [D; 4] = corners.map(|[a, b]| quarter * (one + xi * a) * b);
        let n_xieta: [D; 4] = corners.map(|[a, b]| D::from(0.25 * a * b));
        let q = |t: D| quarter * (one - t * t);
        let dq = |t: D| -(half * t);
        let c = &self.c;
        let a = combine([half * (one - eta), half * (one + eta)], [c[0], c[2]]);
        let da = combine([-half, half], [c[0], c[2]]);
        let b = combine([half * (one - xi), half * (one + xi)], [c[3], c[1]]);
        let db = combine([-half, half], [c[3], c[1]]);
        let (qx, qe, dqx, dqe) = (q(xi), q(eta), dq(xi), dq(eta));
        let m = -one;
        Local {
            y: combine([one, m * qx, m * qe], [combine(n, self.x), a, b]),
            d: [
                combine([one, m * dqx, m * qe], [combine(n_xi, self.x), a, db]),
                combine([one, m * qx, m * dqe], [combine(n_eta, self.x), da, b]),
            ],
            dd: {
                let xx = combine([half], [a]);
                let ee = combine([half], [b]);
                let xe = combine([one, m * dqx, m * dqe], [combine(n_xieta, self.x), da, db]);
                [[xx, xe], [xe, ee]]
            },
        }
    }

    /// One Newton step of r·y_α = 0 from ζ; None where the 2×2 matrix is not positive.
    fn newton_step(&self, xs: V<D>, z: [D; 2]) -> Option<[D; 2]> {
        let l = self.at(z[0], z[1]);
        let r = vsub(l.y, xs);
        let f = [vdot(r, l.d[0]), vdot(r, l.d[1])];
        let j = |a: usize, b: usize| vdot(l.d[a], l.d[b]) + vdot(r, l.dd[a][b]);
        let (j00, j01, j11) = (j(0, 0), j(0, 1), j(1, 1));
        let det = j00 * j11 - j01 * j01;
        if j00.re() <= 0.0 || det.re() <= 0.0 {
            return None;
        }
        Some([
            z[0] - (j11 * f[0] - j01 * f[1]) / det,
            z[1] - (j00 * f[1] - j01 * f[0]) / det,
        ])
    }

    /// g = r·n at ζ.
    fn gap_at(&self, xs: V<D>, z: [D; 2]) -> D {
        let l = self.at(z[0], z[1]);
        let n = vcross(l.d[0], l.d[1]);
        vdot(vsub(l.y, xs), n) / vdot(n, n).sqrt()
    }
}

/// Gap of `xs` on the smoothed face and its closest point, from a starting guess (the
/// bilinear projection). None when the projection does not converge within the limits.
pub fn smooth_gap(xs: Vec3, x: &[Vec3; 4], normals: &[Vec3; 4], start: [f64; 2]) -> Option<(f64, [f64; 2])> {
    let patch = SmoothPatch::<f64>::new(*x, normals);
    let mut z = start;
    for _ in 0..MAX_PROJECTION_STEPS {
        let next = patch.newton_step(xs, z)?;
        let moved = (next[0] - z[0]).abs().max((next[1] - z[1]).abs());
        z = next;
        if z[0].abs().max(z[1].abs()) > ZETA_LIMIT {
            return None;
        }
        if moved < 1e-13 {
            return Some((patch.gap_at(xs, z), z));
        }
    }
    None
}

/// The linear maps u ↦ y and its ζ-derivatives of one patch (normals fixed): index 0 the
/// point (with −x_s, so that M u = r), 1–2 y_ξ, y_η, 3–5 y_ξξ, y_ξη, y_ηη.
struct PatchMaps {
    m: [SMatrix<f64, 3, 15>; 6],
}

/// Shape functions of the corners and the bulge weights φ_e (y = Σ N_a x_a − Σ φ_e c_e)
/// with their ζ-derivatives in the order of `PatchMaps`.
fn patch_weights(xi: f64, eta: f64) -> ([[f64; 6]; 4], [[f64; 6]; 4]) {
    let corners = super::patch::CORNERS;
    let shape = corners.map(|[a, b]| {
        let (u, v) = (0.25 * (1.0 + a * xi), 1.0 + b * eta);
        [u * v, 0.25 * a * v, u * b, 0.0, 0.25 * a * b, 0.0]
    });
    // q(t) = (1 − t²)/4 and its derivatives; half(s, t) = ½(1 + s t).
    let q = |t: f64| [0.25 * (1.0 - t * t), -0.5 * t, -0.5];
    let (qx, qe) = (q(xi), q(eta));
    // φ0 = q(ξ)½(1 − η), φ1 = q(η)½(1 + ξ), φ2 = q(ξ)½(1 + η), φ3 = q(η)½(1 − ξ).
    let along_xi = |s: f64| {
        let h = 0.5 * (1.0 + s * eta);
        [qx[0] * h, qx[1] * h, 0.5 * s * qx[0], qx[2] * h, 0.5 * s * qx[1], 0.0]
    };
    let along_eta = |s: f64| {
        let h = 0.5 * (1.0 + s * xi);
        [qe[0] * h, 0.5 * s * qe[0], qe[1] * h, 0.0, 0.5 * s * qe[1], qe[2] * h]
    };
    (shape, [along_xi(-1.0), along_eta(1.0), along_xi(1.0), along_eta(-1.0)])
}

/// Corner pair (a, b) of each edge bulge c_e = C_e (x_b − x_a), as in `SmoothPatch::new`.
const EDGES: [[usize; 2]; 4] = [[0, 1], [1, 2], [3, 2], [0, 3]];

impl PatchMaps {
    fn new(normals: &[Vec3; 4], zeta: [f64; 2]) -> PatchMaps {
        let n = normals.map(Vector3::from);
        let bulge: [Matrix3<f64>; 4] = EDGES.map(|[a, b]| {
            let w = (n[a] - n[b]) / (2.0 * (1.0 + n[a].dot(&n[b])));
            (n[a] + n[b]) * w.transpose()
        });
        let (shape, phi) = patch_weights(zeta[0], zeta[1]);
        let m = std::array::from_fn(|k| {
            let mut m = SMatrix::<f64, 3, 15>::zeros();
            if k == 0 {
                m.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
                m.fixed_view_mut::<3, 3>(0, 0).neg_mut();
            }
            for (a, s) in shape.iter().enumerate() {
                let mut block = Matrix3::identity() * s[k];
                for (e, [from, to]) in EDGES.iter().enumerate() {
                    if a == *to {
                        block -= bulge[e] * phi[e][k];
                    } else if a == *from {
                        block += bulge[e] * phi[e][k];
                    }
                }
                m.fixed_view_mut::<3, 3>(0, 3 + 3 * a).copy_from(&block);
            }
            m
        });
        PatchMaps { m }
    }
}

/// The 15 coordinates (x_s, x0..x3) as one vector.
fn stacked(xs: Vec3, x: &[Vec3; 4]) -> SVector<f64, 15> {
    SVector::from_fn(|i, _| if i < 3 { xs[i] } else { x[(i - 3) / 3][(i - 3) % 3] })
}

/// Gap and gradient at a converged projection ζ* (from `smooth_gap`), normals held fixed.
pub fn smooth_gap_gradient(xs: Vec3, x: &[Vec3; 4], normals: &[Vec3; 4], zeta: [f64; 2]) -> Option<(f64, [f64; 15])> {
    let maps = PatchMaps::new(normals, zeta);
    let u = stacked(xs, x);
    let r = maps.m[0] * u;
    let t = (maps.m[1] * u).cross(&(maps.m[2] * u));
    let length = t.norm();
    if length == 0.0 {
        return None;
    }
    let n = t / length;
    let grad = maps.m[0].transpose() * n;
    Some((r.dot(&n), std::array::from_fn(|i| grad[i])))
}

/// Gap, gradient and Hessian over u = (x_s, x0, x1, x2, x3) at a converged projection ζ*
/// (from `smooth_gap`), normals held fixed (module doc); None where the projection's
/// 2 × 2 matrix a + g b is not positive definite.
pub fn smooth_gap_derivatives(
    xs: Vec3,
    x: &[Vec3; 4],
    normals: &[Vec3; 4],
    zeta: [f64; 2],
) -> Option<(f64, [f64; 15], [[f64; 15]; 15])> {
    let maps = PatchMaps::new(normals, zeta);
    let u = stacked(xs, x);
    let [m, m_xi, m_eta, m_xixi, m_xieta, m_etaeta] = &maps.m;
    let r = m * u;
    let tangents = SMatrix::<f64, 3, 2>::from_columns(&[m_xi * u, m_eta * u]);
    let t = tangents.column(0).cross(&tangents.column(1));
    let length = t.norm();
    if length == 0.0 {
        return None;
    }
    let n = t / length;
    let g = r.dot(&n);
    let metric = tangents.transpose() * tangents;
    let curvature = Matrix2::new(
        n.dot(&(m_xixi * u)),
        n.dot(&(m_xieta * u)),
        n.dot(&(m_xieta * u)),
        n.dot(&(m_etaeta * u)),
    );
    let projection = metric + curvature * g;
    if projection[(0, 0)] <= 0.0 || projection.determinant() <= 0.0 {
        return None;
    }
    let u_rows = tangents.transpose() * m;
    let w_rows = SMatrix::<f64, 2, 15>::from_rows(&[n.transpose() * m_xi, n.transpose() * m_eta]);
    let dzeta = -(projection.try_inverse()? * (u_rows + w_rows * g));
    let e_rows = w_rows + curvature * dzeta;
    let dn = -(tangents * metric.try_inverse()? * e_rows);
    let mut hess = m.transpose() * dn;
    hess += (m_xi.transpose() * n) * dzeta.row(0) + (m_eta.transpose() * n) * dzeta.row(1);
    let grad = m.transpose() * n;
    Some((
        g,
        std::array::from_fn(|i| grad[i]),
        // The exact Hessian is symmetric; averaging removes the rounding asymmetry.
        std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (hess[(i, j)] + hess[(j, i)]))),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{U1, U15};
    use num_dual::Dual2SVec64;

    /// The reference: gap, gradient and Hessian by second-order dual numbers carried through
    /// three Newton steps of the projection from ζ* (each doubles the order it gets right).
    fn dual_gap_derivatives(
        xs: Vec3,
        x: &[Vec3; 4],
        normals: &[Vec3; 4],
        zeta: [f64; 2],
    ) -> Option<(f64, [f64; 15], [[f64; 15]; 15])> {
        type D = Dual2SVec64<15>;
        let var = |node: usize, c: usize, value: f64| D::from_re(value).derivative(3 * node + c);
        let xs_d: V<D> = std::array::from_fn(|c| var(0, c, xs[c]));
        let x_d: [V<D>; 4] = std::array::from_fn(|a| std::array::from_fn(|c| var(a + 1, c, x[a][c])));
        let patch = SmoothPatch::new(x_d, normals);
        let mut z = [D::from_re(zeta[0]), D::from_re(zeta[1])];
        for _ in 0..3 {
            z = patch.newton_step(xs_d, z)?;
        }
        let g = patch.gap_at(xs_d, z);
        let grad = g.v1.unwrap_generic(U1, U15);
        let hess = g.v2.unwrap_generic(U15, U15);
        Some((
            g.re,
            std::array::from_fn(|i| grad[i]),
            std::array::from_fn(|i| std::array::from_fn(|j| hess[(i, j)])),
        ))
    }

    /// Four nodes of a circular cylinder of radius R (axis z), a face spanning θ0..θ1 and
    /// z0..z1 (ξ along θ, η along z, so that y_ξ × y_η points outward, into the wall),
    /// normals radial.
    fn cylinder_face(r: f64, t0: f64, t1: f64, z0: f64, z1: f64) -> ([Vec3; 4], [Vec3; 4]) {
        let p = |t: f64, z: f64| [r * t.cos(), r * t.sin(), z];
        let n = |t: f64| [t.cos(), t.sin(), 0.0];
        (
            [p(t0, z0), p(t1, z0), p(t1, z1), p(t0, z1)],
            [n(t0), n(t1), n(t1), n(t0)],
        )
    }

    /// Source: module doc (edge bulge of an arc). Goal: a point at radius ρ < R anywhere
    /// over a 10° face is at gap R − ρ to within the parabola's departure from the arc.
    /// Expected: its mid-edge sagitta R sin²φ/(2 cos φ) exceeds the arc's R(1 − cos φ) by
    /// R φ⁴/8 (φ = θ/2), 7.3e-6 R at θ = 10°; the flat face misses by up to
    /// R(1 − cos φ) = 3.8e-3 R.
    #[test]
    fn gap_to_a_smoothed_cylinder_face_is_the_radial_distance() {
        let r = 14.0;
        let theta = 10f64.to_radians();
        let (x, n) = cylinder_face(r, 0.0, theta, 0.0, 2.0);
        for (frac, rho) in [(0.0, 13.0), (0.25, 13.5), (0.5, 13.9), (0.9, 14.2)] {
            let t = frac * theta;
            let xs = [rho * t.cos(), rho * t.sin(), 0.7];
            let (g, z) = smooth_gap(xs, &x, &n, [0.0, 0.0]).unwrap();
            assert!((g - (r - rho)).abs() < 1e-5 * r, "θ {t}: g {g} vs {}; ζ {z:?}", r - rho);
        }
    }

    /// Source: derivatives of a function are the limits of its difference quotients.
    /// Goal: the closed-form gradient and Hessian against central differences of the f64
    /// gap and gradient on a skewed, curved face. Expected: 1e-7 relative (h = 1e-5 mm:
    /// truncation h² × third derivatives ~1e-10, rounding 1e-16/h ~ 1e-11).
    #[test]
    fn gap_derivatives_match_finite_differences() {
        let (mut x, n) = cylinder_face(14.0, 0.1, 0.35, -1.0, 1.5);
        x[2][2] += 0.3;
        x[1][0] -= 0.2;
        let xs = [12.9, 2.3, 0.4];
        let (_, z) = smooth_gap(xs, &x, &n, [0.0, 0.0]).unwrap();
        let (g, grad, hess) = smooth_gap_derivatives(xs, &x, &n, z).unwrap();
        let at = |u: &[f64; 15]| {
            let s = [u[0], u[1], u[2]];
            let y: [Vec3; 4] = std::array::from_fn(|a| [u[3 + 3 * a], u[4 + 3 * a], u[5 + 3 * a]]);
            let (_, z) = smooth_gap(s, &y, &n, z).unwrap();
            smooth_gap_derivatives(s, &y, &n, z).unwrap()
        };
        let mut u = [0.0; 15];
        u[..3].copy_from_slice(&xs);
        for a in 0..4 {
            u[3 + 3 * a..6 + 3 * a].copy_from_slice(&x[a]);
        }
        assert!((at(&u).0 - g).abs() < 1e-15);
        let h = 1e-5;
        let size = grad.iter().map(|v| v * v).sum::<f64>().sqrt();
        let hsize = hess.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
        for i in 0..15 {
            let (mut p, mut m) = (u, u);
            p[i] += h;
            m[i] -= h;
            let (gp, dp, _) = at(&p);
            let (gm, dm, _) = at(&m);
            assert!(((gp - gm) / (2.0 * h) - grad[i]).abs() < 1e-7 * size, "∂g/∂u{i}");
            for j in 0..15 {
                let fd = (dp[j] - dm[j]) / (2.0 * h);
                assert!(
                    (fd - hess[i][j]).abs() < 1e-7 * hsize,
                    "∂²g/∂u{i}∂u{j}: {fd} vs {}",
                    hess[i][j]
                );
            }
        }
    }

    /// Source: two independent derivations of the same derivatives. Goal: the closed form
    /// (module doc) equals second-order dual numbers carried through the projection, and
    /// the gradient path equals the Hessian path, for a separated point, a penetrated one
    /// and one whose projection lies past the face's edge (|ξ| > 1). Expected: equal to
    /// rounding, 1e-12 of the largest entry (both are exact; the duals take three Newton
    /// steps whose rounding is ~1e-15 each).
    #[test]
    fn closed_form_derivatives_match_dual_numbers() {
        let (mut x, n) = cylinder_face(14.0, 0.1, 0.35, -1.0, 1.5);
        x[2][2] += 0.3;
        x[1][0] -= 0.2;
        for xs in [[12.9, 2.3, 0.4], [14.3, 2.9, -0.2], [13.1, 5.2, 1.0]] {
            let (_, z) = smooth_gap(xs, &x, &n, [0.0, 0.0]).unwrap();
            let (g, grad, hess) = smooth_gap_derivatives(xs, &x, &n, z).unwrap();
            let (g_ref, grad_ref, hess_ref) = dual_gap_derivatives(xs, &x, &n, z).unwrap();
            let (g1, grad1) = smooth_gap_gradient(xs, &x, &n, z).unwrap();
            let scale = hess_ref.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                (g - g_ref).abs() < 1e-12 && (g1 - g_ref).abs() < 1e-12,
                "{xs:?}: {g} {g1} {g_ref}"
            );
            for i in 0..15 {
                assert!((grad[i] - grad_ref[i]).abs() < 1e-12, "{xs:?} ∂g/∂u{i}");
                assert!((grad1[i] - grad_ref[i]).abs() < 1e-12, "{xs:?} gradient path ∂g/∂u{i}");
                for j in 0..15 {
                    assert!(
                        (hess[i][j] - hess_ref[i][j]).abs() < 1e-12 * scale,
                        "{xs:?} ∂²g/∂u{i}∂u{j}: {} vs {}",
                        hess[i][j],
                        hess_ref[i][j]
                    );
                }
            }
        }
    }

    /// Source: the shared edge curve (module doc). Goal: two neighbouring faces of a
    /// cylinder give the same gap for a point level with their common edge, and the gap
    /// stays continuous as the point crosses it (differences at the rounding level).
    #[test]
    fn neighbouring_faces_agree_at_their_common_edge() {
        let r = 14.0;
        let (xa, na) = cylinder_face(r, 0.0, 0.2, 0.0, 2.0);
        let (xb, nb) = cylinder_face(r, 0.2, 0.4, 0.0, 2.0);
        let xs = [13.0 * 0.2f64.cos(), 13.0 * 0.2f64.sin(), 1.1];
        let (ga, za) = smooth_gap(xs, &xa, &na, [0.0, 0.0]).unwrap();
        let (gb, zb) = smooth_gap(xs, &xb, &nb, [0.0, 0.0]).unwrap();
        assert!((ga - gb).abs() < 1e-12, "{ga} vs {gb}");
        assert!(
            (za[0] - 1.0).abs() < 1e-9 && (zb[0] + 1.0).abs() < 1e-9,
            "{za:?} {zb:?}"
        );
    }
}
