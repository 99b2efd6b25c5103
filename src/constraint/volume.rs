//! Enclosed volume of a closed, outward-oriented surface mesh, facet by facet.
//!
//! Since div x = 3, the divergence theorem gives V = (1/3) ∮ x·n dA, a sum of
//! per-facet terms. Each term below is exact (no quadrature error), so the sum
//! over a closed surface is exact too; a single facet's term depends on the
//! origin, only the closed sum does not.
//!
//! **Bilinear quad** x0..x3, counter-clockwise seen from outside, with
//! x(ξ,η) = Σ N_a(ξ,η) x_a on [−1,1]² and outward x_ξ × x_η:
//!
//! ```text
//! V_q = (1/3) ∫∫ x·(x_ξ × x_η) dξ dη.
//! ```
//!
//! The integrand has degree ≤ 2 in each of ξ and η, so 2×2 Gauss would be
//! exact; we integrate in closed form instead. With x = c + ξ e1 + η e2 + ξη h
//! (c the node mean, e1 = (x1+x2−x0−x3)/4, e2 = (x2+x3−x0−x1)/4,
//! h = (x0−x1+x2−x3)/4) the normal is x_ξ × x_η = e1×e2 + ξ e1×h + η h×e2.
//! Terms odd in ξ or η integrate to zero and the even ones ξ² e1·(e1×h),
//! η² e2·(h×e2) are zero, leaving V_q = (4/3) c·(e1×e2), i.e.
//!
//! ```text
//! V_q = (1/24) s·(p × q),   s = x0+x1+x2+x3,  p = x2 − x0,  q = x3 − x1,
//! ```
//!
//! one third of the centroid dotted with the vector area (p × q)/2.
//!
//! **Flat triangle** (x0, x1, x2): V_t = (1/6) x0·(x1 × x2).
//!
//! **Derivatives.** Both are triple products T = s·(p × q) of vectors linear
//! in the nodes: ∂T/∂s = p×q, ∂T/∂p = q×s, ∂T/∂q = s×p, and with the skew
//! matrix [w]× (defined by [w]× v = w × v) the mixed second derivatives are
//! ∂²T/∂s∂p = −[q]×, ∂²T/∂s∂q = [p]×, ∂²T/∂p∂q = −[s]× (the others vanish).
//! With s = Σ x_a, p = Σ α_a x_a, q = Σ β_a x_a, α = (−1,0,1,0), β = (0,−1,0,1):
//!
//! ```text
//! ∂V_q/∂x_a      = (1/24) [p×q + α_a q×s + β_a s×p]
//! ∂²V_q/∂x_a∂x_b = (1/24) [w_ab]×,
//!     w_ab = (α_a − α_b) q + (β_b − β_a) p − (α_a β_b − β_a α_b) s
//! ∂V_t/∂x_a      = (1/6) x_{a+1} × x_{a+2}          (indices mod 3)
//! ∂²V_t/∂x_a∂x_b = −(1/6) ε_abc [x_c]×
//! ```
//!
//! Every monomial of V holds exactly one x-, one y- and one z-component, so V
//! is affine along each single coordinate: the diagonal node blocks of the
//! Hessian vanish and each off-diagonal block is skew. V is a homogeneous
//! cubic, hence Σ_a x_a·∂V/∂x_a = 3V and H·x = 2∇V.

/// A point or vector in 3-D (mm).
use crate::vec3::{cross, dot, Vec3};

/// Weights of the quad nodes in the diagonal p = x2 − x0.
const ALPHA: [f64; 4] = [-1.0, 0.0, 1.0, 0.0];
/// Weights of the quad nodes in the diagonal q = x3 − x1.
const BETA: [f64; 4] = [0.0, -1.0, 0.0, 1.0];

#[inline]
fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn scale(k: f64, a: Vec3) -> Vec3 {
    [k * a[0], k * a[1], k * a[2]]
}

/// Writes [w]× into the 3×3 block (a, b) of `h`; the block's diagonal is
/// left as it is (zero), which is where a skew matrix is zero.
#[inline]
fn put_skew<const N: usize>(h: &mut [[f64; N]; N], a: usize, b: usize, w: Vec3) {
    let (r, c) = (3 * a, 3 * b);
    h[r][c + 1] = -w[2];
    h[r][c + 2] = w[1];
    h[r + 1][c] = w[2];
    h[r + 1][c + 2] = -w[0];
    h[r + 2][c] = -w[1];
    h[r + 2][c + 1] = w[0];
}

/// The node sum and the two diagonals, in which V_q is one triple product.
#[inline]
fn quad_spq(x: &[Vec3; 4]) -> (Vec3, Vec3, Vec3) {
    let s = add(add(x[0], x[1]), add(x[2], x[3]));
    (s, sub(x[2], x[0]), sub(x[3], x[1]))
}

/// Signed volume contribution (1/3) ∫ x·n dA of a bilinear quad patch.
pub fn quad_volume(x: &[[f64; 3]; 4]) -> f64 {
    let (s, p, q) = quad_spq(x);
    dot(s, cross(p, q)) / 24.0
}

/// value, gradient (12, node-major: [x0.x, x0.y, x0.z, x1.x, ...]) and Hessian (12x12, symmetric)
pub fn quad_volume_derivatives(x: &[[f64; 3]; 4]) -> (f64, [f64; 12], [[f64; 12]; 12]) {
    const K: f64 = 1.0 / 24.0;
    let (s, p, q) = quad_spq(x);
    let (pq, qs, sp) = (cross(p, q), cross(q, s), cross(s, p));
    let value = dot(s, pq) / 24.0;

    let mut grad = [0.0; 12];
    for ((ga, &al), &be) in grad.chunks_exact_mut(3).zip(&ALPHA).zip(&BETA) {
        let g = add(pq, add(scale(al, qs), scale(be, sp)));
        ga.copy_from_slice(&scale(K, g));
    }

    let mut hess = [[0.0; 12]; 12];
    for a in 0..4 {
        for b in (0..4).filter(|&b| b != a) {
            let ks = -(ALPHA[a] * BETA[b] - BETA[a] * ALPHA[b]);
            let w = add(
                add(scale(ALPHA[a] - ALPHA[b], q), scale(BETA[b] - BETA[a], p)),
                scale(ks, s),
            );
            put_skew(&mut hess, a, b, scale(K, w));
        }
    }
    (value, grad, hess)
}

/// Value and gradient only (explicit dynamics: the pressure force is p ∂V/∂x, no Hessian).
pub fn quad_volume_gradient(x: &[[f64; 3]; 4]) -> (f64, [f64; 12]) {
    const K: f64 = 1.0 / 24.0;
    let (s, p, q) = quad_spq(x);
    let (pq, qs, sp) = (cross(p, q), cross(q, s), cross(s, p));
    let mut grad = [0.0; 12];
    for ((ga, &al), &be) in grad.chunks_exact_mut(3).zip(&ALPHA).zip(&BETA) {
        ga.copy_from_slice(&scale(K, add(pq, add(scale(al, qs), scale(be, sp)))));
    }
    (dot(s, pq) / 24.0, grad)
}

/// Signed volume contribution (1/6) x0·(x1 × x2) of a flat triangle.
pub fn triangle_volume(x: &[[f64; 3]; 3]) -> f64 {
    dot(x[0], cross(x[1], x[2])) / 6.0
}

/// value, gradient (9, node-major) and Hessian (9x9, symmetric)
pub fn triangle_volume_derivatives(x: &[[f64; 3]; 3]) -> (f64, [f64; 9], [[f64; 9]; 9]) {
    const K: f64 = 1.0 / 6.0;
    let value = dot(x[0], cross(x[1], x[2])) / 6.0;
    let mut grad = [0.0; 9];
    let mut hess = [[0.0; 9]; 9];
    for a in 0..3 {
        // (a, b, c) runs over the even permutations, where ε_abc = +1.
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        grad[3 * a..3 * a + 3].copy_from_slice(&scale(K, cross(x[b], x[c])));
        put_skew(&mut hess, a, b, scale(-K, x[c]));
        put_skew(&mut hess, b, a, scale(K, x[c]));
    }
    (value, grad, hess)
}

/// Value and gradient (9, node-major) of a flat triangle's contribution.
pub fn triangle_volume_gradient(x: &[[f64; 3]; 3]) -> (f64, [f64; 9]) {
    const K: f64 = 1.0 / 6.0;
    let mut grad = [0.0; 9];
    for a in 0..3 {
        grad[3 * a..3 * a + 3].copy_from_slice(&scale(K, cross(x[(a + 1) % 3], x[(a + 2) % 3])));
    }
    (dot(x[0], cross(x[1], x[2])) / 6.0, grad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// SplitMix64: deterministic random numbers without a dependency.
    struct Rng(u64);

    impl Rng {
        /// Uniform in [−1, 1).
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }

        fn vec3(&mut self, k: f64) -> Vec3 {
            [k * self.uniform(), k * self.uniform(), k * self.uniform()]
        }
    }

    #[derive(Clone, Default)]
    struct Mesh {
        nodes: Vec<Vec3>,
        quads: Vec<[usize; 4]>,
        tris: Vec<[usize; 3]>,
    }

    impl Mesh {
        fn quad(&self, f: &[usize; 4]) -> [Vec3; 4] {
            f.map(|i| self.nodes[i])
        }

        fn tri(&self, f: &[usize; 3]) -> [Vec3; 3] {
            f.map(|i| self.nodes[i])
        }

        fn volume(&self) -> f64 {
            let vq: f64 = self.quads.iter().map(|f| quad_volume(&self.quad(f))).sum();
            let vt: f64 = self.tris.iter().map(|f| triangle_volume(&self.tri(f))).sum();
            vq + vt
        }

        /// Assembled ∂V/∂x_a per node.
        fn gradient(&self) -> Vec<Vec3> {
            let mut g = vec![[0.0; 3]; self.nodes.len()];
            for f in &self.quads {
                let (_, ge, _) = quad_volume_derivatives(&self.quad(f));
                scatter(&mut g, f, &ge);
            }
            for f in &self.tris {
                let (_, ge, _) = triangle_volume_derivatives(&self.tri(f));
                scatter(&mut g, f, &ge);
            }
            g
        }

        /// Assembled ∮ N_a n dA per node, by quadrature independent of the
        /// closed forms above.
        fn weighted_normals(&self) -> Vec<Vec3> {
            let mut g = vec![[0.0; 3]; self.nodes.len()];
            for f in &self.quads {
                let (_, w) = quad_gauss(&self.quad(f));
                let flat: Vec<f64> = w.iter().flatten().copied().collect();
                scatter(&mut g, f, &flat);
            }
            for f in &self.tris {
                let x = self.tri(f);
                // A linear N_a integrates to A/3 over a flat triangle.
                let n = scale(1.0 / 6.0, cross(sub(x[1], x[0]), sub(x[2], x[0])));
                scatter(&mut g, f, &[n, n, n].concat());
            }
            g
        }

        fn translated(&self, t: Vec3) -> Mesh {
            let mut m = self.clone();
            m.nodes.iter_mut().for_each(|x| *x = add(*x, t));
            m
        }
    }

    fn scatter(g: &mut [Vec3], face: &[usize], ge: &[f64]) {
        for (&n, ga) in face.iter().zip(ge.chunks_exact(3)) {
            g[n] = add(g[n], [ga[0], ga[1], ga[2]]);
        }
    }

    /// 2×2 Gauss of (1/3) ∫ x·(x_ξ × x_η) and of ∫ N_a (x_ξ × x_η): both
    /// integrands have degree ≤ 2 in ξ and in η, where 2-point Gauss is exact.
    fn quad_gauss(x: &[Vec3; 4]) -> (f64, [Vec3; 4]) {
        let g = 1.0 / 3f64.sqrt();
        let (mut v, mut w) = (0.0, [[0.0; 3]; 4]);
        for (xi, eta) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
            let n = [(1. - xi) * (1. - eta), (1. + xi) * (1. - eta)];
            let n = [n[0], n[1], (1. + xi) * (1. + eta), (1. - xi) * (1. + eta)];
            let dxi = [-(1. - eta), 1. - eta, 1. + eta, -(1. + eta)];
            let deta = [-(1. - xi), -(1. + xi), 1. + xi, 1. - xi];
            let (mut p, mut a, mut b) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            for k in 0..4 {
                p = add(p, scale(n[k] / 4., x[k]));
                a = add(a, scale(dxi[k] / 4., x[k]));
                b = add(b, scale(deta[k] / 4., x[k]));
            }
            let normal = cross(a, b);
            v += dot(p, normal) / 3.0;
            for k in 0..4 {
                w[k] = add(w[k], scale(n[k] / 4., normal));
            }
        }
        (v, w)
    }

    /// Outward faces of a hexahedron whose node a sits at reference corner
    /// (±1, ±1, ±1) with bits (a & 1, a & 2, a & 4) selecting +1.
    const HEX_FACES: [[usize; 4]; 6] = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];

    fn reference_corner(a: usize) -> Vec3 {
        [0, 1, 2].map(|k| if a >> k & 1 == 1 { 1.0 } else { -1.0 })
    }

    fn hex_surface(corners: [Vec3; 8]) -> Mesh {
        Mesh {
            nodes: corners.to_vec(),
            quads: HEX_FACES.to_vec(),
            tris: vec![],
        }
    }

    /// ∫ det(∂x/∂ξ) over [−1,1]³ by 2×2×2 Gauss: det J has degree ≤ 2 in each
    /// reference coordinate for a trilinear map, so this is exact.
    fn hex_volume_gauss(x: &[Vec3; 8]) -> f64 {
        let g = 1.0 / 3f64.sqrt();
        let mut v = 0.0;
        for gp in 0..8 {
            let xi = reference_corner(gp).map(|r| r * g);
            let mut jac = [[0.0; 3]; 3];
            for (a, xa) in x.iter().enumerate() {
                let r = reference_corner(a);
                let f = [0, 1, 2].map(|k| 1.0 + r[k] * xi[k]);
                let dn = [r[0] * f[1] * f[2], f[0] * r[1] * f[2], f[0] * f[1] * r[2]];
                for (col, d) in jac.iter_mut().zip(dn) {
                    *col = add(*col, scale(d / 8.0, *xa));
                }
            }
            v += dot(jac[0], cross(jac[1], jac[2]));
        }
        v
    }

    fn random_hex(rng: &mut Rng) -> [Vec3; 8] {
        let affine = [rng.vec3(0.4), rng.vec3(0.4), rng.vec3(0.4)];
        let shift = rng.vec3(5.0);
        std::array::from_fn(|a| {
            let r = reference_corner(a);
            let skew = [dot(affine[0], r), dot(affine[1], r), dot(affine[2], r)];
            add(add(add(r, skew), rng.vec3(0.3)), shift)
        })
    }

    #[test]
    fn closed_form_quad_matches_gauss_quadrature() {
        let mut rng = Rng(1);
        for _ in 0..200 {
            let x: [Vec3; 4] = std::array::from_fn(|_| rng.vec3(2.0));
            let (v, _) = quad_gauss(&x);
            // Both are exact; they differ by rounding of O(10) flops on O(1) terms.
            assert!((quad_volume(&x) - v).abs() <= 1e-13 * (1.0 + v.abs()));
        }
    }

    #[test]
    fn hexahedron_boundary_encloses_its_jacobian_integral() {
        let mut rng = Rng(2);
        for _ in 0..500 {
            let x = random_hex(&mut rng);
            let (v_surf, v_hex) = (hex_surface(x).volume(), hex_volume_gauss(&x));
            // The faces of a trilinear hex are exactly bilinear patches and
            // both sides are exact: only rounding (~1e-15 × the node offset³,
            // offsets ≤ 5× the size) separates them.
            assert!((v_surf - v_hex).abs() <= 1e-12 * v_hex.abs(), "{v_surf} {v_hex}");
        }
    }

    #[test]
    fn unit_cube_of_quads_has_unit_volume() {
        let cube = hex_surface(std::array::from_fn(|a| reference_corner(a).map(|r| 0.5 * (r + 1.0))));
        // Exact binary arithmetic on 0, 1 and small integers: no rounding.
        assert_eq!(cube.volume(), 1.0);
    }

    #[test]
    fn triangle_polyhedra() {
        let tet = Mesh {
            nodes: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
            quads: vec![],
            tris: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        // Products of small integers over 6: rounding of one division.
        approx::assert_relative_eq!(tet.volume(), 1.0 / 6.0, max_relative = 1e-15);

        let mut octa = Mesh::default();
        for k in 0..3 {
            let e: Vec3 = std::array::from_fn(|i| if i == k { 1.0 } else { 0.0 });
            octa.nodes.extend([e, scale(-1.0, e)]);
        }
        for (sx, sy, sz) in (0..8).map(|o| (o & 1, o >> 1 & 1, o >> 2 & 1)) {
            let f = [sx, 2 + sy, 4 + sz];
            // (e_x, e_y, e_z) is outward; each negative axis flips the order.
            let flip = (sx + sy + sz) % 2 == 1;
            octa.tris.push(if flip { [f[0], f[2], f[1]] } else { f });
        }
        approx::assert_relative_eq!(octa.volume(), 4.0 / 3.0, max_relative = 1e-15);
    }

    #[test]
    fn mixed_quad_triangle_surfaces() {
        let h = 1.7;
        let pyramid = Mesh {
            nodes: vec![
                [-1., -1., 0.],
                [1., -1., 0.],
                [1., 1., 0.],
                [-1., 1., 0.],
                [0.3, -0.2, h],
            ],
            quads: vec![[0, 3, 2, 1]],
            tris: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
        };
        // base area 4 × height / 3; a few roundings of O(1) terms.
        approx::assert_relative_eq!(pyramid.volume(), 4.0 * h / 3.0, max_relative = 1e-14);

        let base = [[0., 0., 0.], [2., 0., 0.], [0.5, 1.5, 0.]];
        let shear = [0.4, -0.3, h];
        let mut nodes = base.to_vec();
        nodes.extend(base.iter().map(|&b| add(b, shear)));
        let prism = Mesh {
            nodes,
            quads: vec![[0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]],
            tris: vec![[0, 2, 1], [3, 4, 5]],
        };
        // Oblique prism: base area 1.5 × height h (Cavalieri).
        approx::assert_relative_eq!(prism.volume(), 1.5 * h, max_relative = 1e-14);
    }

    /// Latitude-longitude sphere: quads between rings, triangle fans at the
    /// poles, each node's radius drawn from `radius()` in node order.
    fn uv_sphere(n_lat: usize, n_lon: usize, mut radius: impl FnMut() -> f64) -> Mesh {
        let mut m = Mesh::default();
        let mut at = |phi: f64, theta: f64| {
            let r = radius();
            let (sp, cp) = phi.sin_cos();
            [r * sp * theta.cos(), r * sp * theta.sin(), r * cp]
        };
        m.nodes.push(at(0.0, 0.0));
        for i in 1..=n_lat {
            let phi = PI * i as f64 / (n_lat + 1) as f64;
            for k in 0..n_lon {
                m.nodes.push(at(phi, 2.0 * PI * k as f64 / n_lon as f64));
            }
        }
        m.nodes.push(at(PI, 0.0));
        let south = m.nodes.len() - 1;
        let id = |i: usize, k: usize| 1 + i * n_lon + k % n_lon;
        for k in 0..n_lon {
            // Walking down the meridian then east (e_φ × e_θ) is outward.
            m.tris.push([0, id(0, k), id(0, k + 1)]);
            m.tris.push([south, id(n_lat - 1, k + 1), id(n_lat - 1, k)]);
            for i in 0..n_lat - 1 {
                m.quads.push([id(i, k), id(i + 1, k), id(i + 1, k + 1), id(i, k + 1)]);
            }
        }
        m
    }

    #[test]
    fn sphere_mesh_is_outward_and_inscribed() {
        let v = uv_sphere(40, 80, || 2.0).volume();
        let exact = 4.0 / 3.0 * PI * 8.0;
        // Inscribed polyhedron with planar faces: below the sphere, by
        // O((π/41)²) ≈ 0.6 % relative.
        assert!(v < exact && v > 0.98 * exact, "{v} {exact}");
    }

    #[test]
    fn closed_surface_volume_is_translation_invariant() {
        let mut rng = Rng(3);
        let sphere = uv_sphere(12, 20, || 1.0 + 0.2 * rng.uniform());
        let v0 = sphere.volume();
        let t = [7.0, -3.0, 11.0];
        let moved = sphere.translated(t);
        // Facet terms grow to ~|t|/r = 14 × their size and cancel in the sum;
        // rounding of ~600 terms leaves ≲ 1e-13 relative.
        approx::assert_relative_eq!(moved.volume(), v0, max_relative = 1e-12);
        let f = &sphere.quads[5];
        let (a, b) = (quad_volume(&sphere.quad(f)), quad_volume(&moved.quad(f)));
        assert!((a - b).abs() > 1e-3, "a single facet is origin dependent");
    }

    fn unflatten<const M: usize>(y: &[f64]) -> [Vec3; M] {
        std::array::from_fn(|a| [y[3 * a], y[3 * a + 1], y[3 * a + 2]])
    }

    type Derivs<const N: usize> = (f64, [f64; N], [[f64; N]; N]);

    /// Central differences of value and gradient along each coordinate. V is
    /// affine along any coordinate line (see module doc) and ∇V is quadratic,
    /// so there is no truncation error at any step: h = 0.25 keeps the
    /// rounding ≈ 1e-16 × |V| / h ≈ 1e-15 for O(1) coordinates.
    fn check_fd<const N: usize>(x: [f64; N], eval: impl Fn(&[f64; N]) -> Derivs<N>) {
        let h = 0.25;
        let (v, g, hess) = eval(&x);
        for k in 0..N {
            let (mut xp, mut xm) = (x, x);
            xp[k] += h;
            xm[k] -= h;
            let ((vp, gp, _), (vm, gm, _)) = (eval(&xp), eval(&xm));
            assert!(((vp - vm) / (2.0 * h) - g[k]).abs() < 1e-12, "grad {k} at v={v}");
            for j in 0..N {
                let fd = (gp[j] - gm[j]) / (2.0 * h);
                assert!((fd - hess[j][k]).abs() < 1e-12, "hess {j},{k}");
                assert_eq!(hess[j][k], hess[k][j], "symmetric by construction");
            }
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        let mut rng = Rng(4);
        for _ in 0..50 {
            let xq: [f64; 12] = std::array::from_fn(|_| 1.5 * rng.uniform());
            check_fd(xq, |y| {
                let d = quad_volume_derivatives(&unflatten(y));
                assert_eq!(d.0, quad_volume(&unflatten(y)));
                // The gradient-only kernel does the same arithmetic: equal to the bit.
                assert_eq!(quad_volume_gradient(&unflatten(y)), (d.0, d.1));
                d
            });
            let xt: [f64; 9] = std::array::from_fn(|_| 1.5 * rng.uniform());
            check_fd(xt, |y| {
                let d = triangle_volume_derivatives(&unflatten(y));
                assert_eq!(d.0, triangle_volume(&unflatten(y)));
                assert_eq!(triangle_volume_gradient(&unflatten(y)), (d.0, d.1));
                d
            });
        }
    }

    #[test]
    fn euler_identities_for_a_homogeneous_cubic() {
        let mut rng = Rng(5);
        for _ in 0..50 {
            let x: [Vec3; 4] = std::array::from_fn(|_| rng.vec3(2.0));
            let (v, g, h) = quad_volume_derivatives(&x);
            let flat: Vec<f64> = x.iter().flatten().copied().collect();
            let gx: f64 = g.iter().zip(&flat).map(|(a, b)| a * b).sum();
            // Sums of a dozen O(1) products: rounding ≈ 1e-15.
            assert!((gx - 3.0 * v).abs() < 1e-13);
            for (row, gi) in h.iter().zip(g) {
                let hx: f64 = row.iter().zip(&flat).map(|(a, b)| a * b).sum();
                assert!((hx - 2.0 * gi).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn sphere_gradient_is_area_weighted_normal() {
        let mut rng = Rng(6);
        let sphere = uv_sphere(10, 16, || 3.0 * (1.0 + 0.25 * rng.uniform()));
        let (g, w) = (sphere.gradient(), sphere.weighted_normals());
        let mut gx = 0.0;
        for ((ga, wa), xa) in g.iter().zip(&w).zip(&sphere.nodes) {
            // Entries are areas ~ (3 mm)² × 4π / 180 ≈ 0.6 mm²; rounding of
            // the per-facet origin-dependent parts (~|x|·edge) is ≲ 1e-14.
            for i in 0..3 {
                assert!((ga[i] - wa[i]).abs() < 1e-12, "{ga:?} {wa:?}");
            }
            gx += dot(*ga, *xa);
        }
        let v = sphere.volume();
        approx::assert_relative_eq!(gx, 3.0 * v, max_relative = 1e-13);
    }
}
