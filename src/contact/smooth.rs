//! Smoothed master surface: each lumen quad bulged along its edges so that the surface
//! meets the wall's nodal normals, and the node-to-surface gap on it.
//!
//! **Why.** On a faceted lumen a balloon node pressed against a flat face can gain
//! volume by sliding towards the face's corners (the radius grows like s²/2ρ along a
//! flat facet), which leaves the pressed balloon with a negative tangential stiffness
//! λ/ρ per node that a slack (wrinkled) membrane cannot resist, and at the corners the
//! gap has a kink. On a curved surface the same slide is neutral and the gap is smooth.
//!
//! **Edges** (`Edges`). Edge a→b, d = x_b − x_a, unit nodal normals n_a, n_b (fixed while
//! an increment is solved, see below). `Edges::Quadratic` (`site.contact.surface =
//! "smooth"`, the default) is the parabola y(t) = (1 − t) x_a + t x_b − t(1 − t) c with
//!
//! ```text
//!   c = σ (n_a + n_b),   σ = d·(n_a − n_b) / (2 (1 + n_a·n_b)),
//! ```
//!
//! whose end tangents d ∓ c meet the sum of the conditions (d − c)·n_a = 0,
//! (d + c)·n_b = 0 (an arc of radius R over θ: mid-edge point R θ²/8 outside the chord, as
//! on the circle, to O(θ⁴)). Where the lumen is not circular the two conditions differ and
//! the patches meet at a vertex with a small kink. `Edges::Hermite` (`"hermite"`) is
//! the cubic Hermite curve from x_a to x_b whose end
//! tangents are d projected on the planes normal to n_a and n_b, scaled by κ,
//!
//! ```text
//!   T_a = κ (I − n_a n_aᵀ) d,   T_b = κ (I − n_b n_bᵀ) d,   κ = 2 / ((1 + cos φ) cos φ),
//!   cos φ = √((1 + n_a·n_b)/2)   (2φ the angle between the normals),
//! ```
//!
//! so both end conditions T_a·n_a = 0, T_b·n_b = 0 hold exactly and every patch meeting at
//! a vertex has the nodal normal there (the tangent plane is shared at the vertices; it is
//! not the default because the folded balloon converges worse on it, notes/decisions.md). On an arc of
//! radius R and angle 2φ, κ gives the tangents the length 4R tan(φ/2) of the standard
//! Bézier arc, whose midpoint lies on the circle (radial error (2/27) sin⁶(φ/2)/cos²(φ/2) R,
//! 5e-10 R for a 10° face). The curve is the same for a→b and b→a, so neighbouring
//! patches share their edge curves (for both kinds). The departure from the chord, with
//! s ∈ [−1, 1] along the edge and q(s) = (1 − s²)/4,
//!
//! ```text
//!   y(s) − lin(s) = −[g_d(s) (κ − 1) d + g_a(s) κ n_a n_aᵀ d + g_b(s) κ n_b n_bᵀ d] =: −B(s),
//!   g_d = s q,   g_a = q (1 − s)/2,   g_b = −q (1 + s)/2,
//! ```
//!
//! (the parabola's is −q(s) σ (n_a + n_b)) is linear in the corners for fixed normals
//! (`bulge_weights`, `bulge_matrices`).
//!
//! **Patch** on [−1, 1]², bilinear part Σ N_a x_a (see `patch`), edges B0: x0→x1 (η = −1),
//! B1: x1→x2 (ξ = 1), B2: x3→x2 (η = 1), B3: x0→x3 (ξ = −1), blended linearly (a Coons
//! patch; the bulges vanish at the corners):
//!
//! ```text
//!   y = Σ N_a x_a − ½(1 − η) B0(ξ) − ½(1 + η) B2(ξ) − ½(1 + ξ) B1(η) − ½(1 − ξ) B3(η),
//! ```
//!
//! which reduces to each edge curve on its edge. With Hermite edges, along an edge between
//! vertices the two patches' tangent planes agree exactly on a prism (both interpolate the
//! same corner tangents) and to first order in the bend or taper otherwise; with either
//! kind `Lumen::closest` keeps a contact on its patch across such a small kink.
//!
//! **Gap.** The closest point ζ* solves r·y_α = 0 (r = y(ζ*) − x_s) by Newton from the
//! bilinear projection, unclamped (the polynomial extends smoothly past the edges);
//! g = r·n with the unit normal n = y_ξ × y_η/|·| into the wall. The patch is the one that
//! holds ζ*: `Lumen::closest` starts on the nearest flat face and walks across the edge
//! the projection lies past (near an edge the nearest flat face and the closest smoothed
//! patch differ, and the first face's polynomial past its edge gives another gap).
//!
//! **Derivatives** in the 15 coordinates u = (x_s, x0..x3), normals held fixed. With them
//! fixed each bulge is linear in the corners, B_e = Σ_k g_k C_ek (x_b − x_a), so r = M(ζ) u
//! with a 3 × 15 matrix polynomial in ζ (`PatchMaps`), and y_α = M_α u, y_αβ = M_αβ u. As on
//! the flat face (`contact::gap`):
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

/// Edge curves of the smoothed lumen (module doc, "Edges").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edges {
    /// Session 3's parabola c = σ(n_a + n_b): meets the sum of the two end conditions only.
    Quadratic,
    /// Cubic Hermite with both end tangents normal to the nodal normals (G1 at vertices).
    Hermite,
}

/// Tangent scale κ of an edge whose end normals meet at n_a·n_b = cos 2φ: the Hermite
/// tangents κ P d of an arc then have the length 4R tan(φ/2) that puts the cubic's
/// midpoint on the arc (module doc). Held at φ ≤ 75° so that a fold-back edge stays finite.
fn tangent_scale(na: Vec3, nb: Vec3) -> f64 {
    let cos_half = (0.5 * (1.0 + dot(na, nb))).max(0.0).sqrt().max(0.25);
    2.0 / ((1.0 + cos_half) * cos_half)
}

/// Weights (g_d, g_a, g_b) of an edge's bulge terms at s ∈ [−1, 1], each as (value,
/// first, second derivative): the cubic's departure from the chord is
/// −[g_d (κ − 1) d + g_a κ n_a n_aᵀ d + g_b κ n_b n_bᵀ d] (module doc); the parabola's,
/// −q(s) σ (n_a + n_b), is the first term alone.
fn bulge_weights<D: DualScalar>(edges: Edges, s: D) -> [[D; 3]; 3] {
    let one = D::one();
    let (half, quarter, eighth, three) = (D::from(0.5), D::from(0.25), D::from(0.125), D::from(3.0));
    let q = quarter * (one - s * s);
    if edges == Edges::Quadratic {
        let zero = [D::zero(); 3];
        return [[q, -(half * s), -half], zero, zero];
    }
    [
        [s * q, quarter * (one - three * s * s), D::from(-1.5) * s],
        [
            half * q * (one - s),
            -(eighth * (one - s) * (one + three * s)),
            quarter * (three * s - one),
        ],
        [
            -(half * q * (one + s)),
            -(eighth * (one + s) * (one - three * s)),
            quarter * (one + three * s),
        ],
    ]
}

/// The bulge terms' matrices C_k (v_k = C_k d) of edge a→b: (κ − 1) I, κ n_a n_aᵀ, κ n_b n_bᵀ
/// (Hermite) or (n_a + n_b) wᵀ, w = (n_a − n_b)/(2(1 + n_a·n_b)), 0, 0 (quadratic).
fn bulge_matrices(edges: Edges, na: Vec3, nb: Vec3) -> [Matrix3<f64>; 3] {
    let (va, vb) = (Vector3::from(na), Vector3::from(nb));
    if edges == Edges::Quadratic {
        let w = (va - vb) / (2.0 * (1.0 + va.dot(&vb)));
        return [(va + vb) * w.transpose(), Matrix3::zeros(), Matrix3::zeros()];
    }
    let kappa = tangent_scale(na, nb);
    let (na, nb) = (va, vb);
    [
        Matrix3::identity() * (kappa - 1.0),
        na * na.transpose() * kappa,
        nb * nb.transpose() * kappa,
    ]
}

/// The bulged patch of one face: corner positions and, per edge, the bulge terms' vectors
/// v_k = C_k (x_b − x_a).
struct SmoothPatch<D> {
    edges: Edges,
    x: [V<D>; 4],
    v: [[V<D>; 3]; 4],
}

/// Point, first and second derivatives of the patch at (ξ, η).
struct Local<D> {
    y: V<D>,
    d: [V<D>; 2],
    dd: [[V<D>; 2]; 2],
}

impl<D: DualScalar> SmoothPatch<D> {
    fn new(edges: Edges, x: [V<D>; 4], n: &[Vec3; 4]) -> Self {
        let v = EDGES.map(|[a, b]| {
            let d = vsub(x[b], x[a]);
            bulge_matrices(edges, n[a], n[b])
                .map(|c| std::array::from_fn(|i| (0..3).fold(D::zero(), |acc, j| acc + d[j] * c[(i, j)])))
        });
        SmoothPatch { edges, x, v }
    }

    /// Edge e's bulge B_e(s) and its first and second derivatives along the edge.
    fn bulge(&self, e: usize, s: D) -> [V<D>; 3] {
        let w = bulge_weights(self.edges, s);
        std::array::from_fn(|order| combine([w[0][order], w[1][order], w[2][order]], self.v[e]))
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
        // y = Σ N_a x_a − ½(1 − η) B0(ξ) − ½(1 + η) B2(ξ) − ½(1 + ξ) B1(η) − ½(1 − ξ) B3(η).
        let [b0, b1, b2, b3] = [
            self.bulge(0, xi),
            self.bulge(1, eta),
            self.bulge(2, xi),
            self.bulge(3, eta),
        ];
        let (lo_e, hi_e, lo_x, hi_x) = (
            half * (one - eta),
            half * (one + eta),
            half * (one - xi),
            half * (one + xi),
        );
        let m = -one;
        let (mh, h) = (-half, half);
        Local {
            y: combine(
                [one, m * lo_e, m * hi_e, m * hi_x, m * lo_x],
                [combine(n, self.x), b0[0], b2[0], b1[0], b3[0]],
            ),
            d: [
                combine(
                    [one, m * lo_e, m * hi_e, mh, h],
                    [combine(n_xi, self.x), b0[1], b2[1], b1[0], b3[0]],
                ),
                combine(
                    [one, h, mh, m * hi_x, m * lo_x],
                    [combine(n_eta, self.x), b0[0], b2[0], b1[1], b3[1]],
                ),
            ],
            dd: {
                let xx = combine([m * lo_e, m * hi_e], [b0[2], b2[2]]);
                let ee = combine([m * hi_x, m * lo_x], [b1[2], b3[2]]);
                let xe = combine(
                    [one, h, mh, mh, h],
                    [combine(n_xieta, self.x), b0[1], b2[1], b1[1], b3[1]],
                );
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
        projection_step(z, f, [j(0, 0), j(0, 1), j(1, 1)])
    }

    /// g = r·n at ζ.
    fn gap_at(&self, xs: V<D>, z: [D; 2]) -> D {
        let l = self.at(z[0], z[1]);
        let n = vcross(l.d[0], l.d[1]);
        vdot(vsub(l.y, xs), n) / vdot(n, n).sqrt()
    }
}

/// One Newton step of a closest-point projection, f_α = r·y_α = 0, from ζ: ζ − J⁻¹f with
/// the symmetric J = (J₀₀, J₀₁, J₁₁), J_αβ = y_α·y_β + r·y_αβ; None where J is not
/// positive definite (the point is not a local minimum of the distance there). Shared by
/// the Coons patches (over dual numbers) and the spline patches.
pub(crate) fn projection_step<D: DualScalar>(z: [D; 2], f: [D; 2], j: [D; 3]) -> Option<[D; 2]> {
    let [j00, j01, j11] = j;
    let det = j00 * j11 - j01 * j01;
    if j00.re() <= 0.0 || det.re() <= 0.0 {
        return None;
    }
    Some([
        z[0] - (j11 * f[0] - j01 * f[1]) / det,
        z[1] - (j00 * f[1] - j01 * f[0]) / det,
    ])
}

/// Gap of `xs` on the smoothed face and its closest point, from a starting guess (the
/// bilinear projection). None when the projection does not converge within the limits.
pub fn smooth_gap(
    edges: Edges,
    xs: Vec3,
    x: &[Vec3; 4],
    normals: &[Vec3; 4],
    start: [f64; 2],
) -> Option<(f64, [f64; 2])> {
    smooth_gap_within(edges, xs, x, normals, start, ZETA_LIMIT)
}

/// `smooth_gap` with the projection rejected beyond `limit` in ζ.
pub fn smooth_gap_within(
    edges: Edges,
    xs: Vec3,
    x: &[Vec3; 4],
    normals: &[Vec3; 4],
    start: [f64; 2],
    limit: f64,
) -> Option<(f64, [f64; 2])> {
    let patch = SmoothPatch::<f64>::new(edges, *x, normals);
    let mut z = start;
    for _ in 0..MAX_PROJECTION_STEPS {
        let next = patch.newton_step(xs, z)?;
        let moved = (next[0] - z[0]).abs().max((next[1] - z[1]).abs());
        z = next;
        if z[0].abs().max(z[1].abs()) > limit {
            return None;
        }
        if moved < 1e-13 {
            return Some((patch.gap_at(xs, z), z));
        }
    }
    None
}

/// The face across each local edge (`EDGES` order: η = −1, ξ = 1, η = 1, ξ = −1) of
/// every face; None on the lumen's border (or where more than two faces share an edge).
pub fn face_neighbours(faces: &[[usize; 4]]) -> Vec<[Option<usize>; 4]> {
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut sharing: std::collections::HashMap<(usize, usize), Vec<usize>> = std::collections::HashMap::new();
    for (f, face) in faces.iter().enumerate() {
        for [a, b] in EDGES {
            sharing.entry(key(face[a], face[b])).or_default().push(f);
        }
    }
    faces
        .iter()
        .enumerate()
        .map(|(f, face)| {
            EDGES.map(|[a, b]| match sharing[&key(face[a], face[b])].as_slice() {
                [p, q] => Some(if *p == f { *q } else { *p }),
                _ => None,
            })
        })
        .collect()
}

/// The faces that hold each node.
pub fn faces_by_node(faces: &[[usize; 4]]) -> std::collections::HashMap<usize, Vec<usize>> {
    let mut by_node: std::collections::HashMap<usize, Vec<usize>> = Default::default();
    for (f, face) in faces.iter().enumerate() {
        for &n in face {
            by_node.entry(n).or_default().push(f);
        }
    }
    by_node
}

/// How far ζ lies past the patch [−1, 1]² and across which local edge.
fn overshoot(z: [f64; 2]) -> (f64, usize) {
    [(-1.0 - z[1], 0), (z[0] - 1.0, 1), (z[1] - 1.0, 2), (-1.0 - z[0], 3)]
        .into_iter()
        .fold((f64::NEG_INFINITY, 0), |best, o| if o.0 > best.0 { o } else { best })
}

/// A projection this close past a patch's edge is on it: the neighbours share the edge
/// curve, so the gaps differ by O(overshoot × kink), at the rounding level here.
const EDGE_OVERSHOOT: f64 = 1e-6;

/// Whether ζ lies past its patch by more than `EDGE_OVERSHOOT`: a point the walk would
/// carry to a neighbour, held on this patch only by a kept margin.
pub fn lies_past_edge(z: [f64; 2]) -> bool {
    overshoot(z).0 > EDGE_OVERSHOOT
}

/// Faces visited at most while walking to the patch that holds the closest point.
const MAX_WALK: usize = 4;

/// While walking, a projection up to a face's width past its patch still shows which
/// neighbour to try (the final one must be within `ZETA_LIMIT`).
const WALK_ZETA_LIMIT: f64 = 3.0;

/// A slave stays on the patch it was in contact with at the last assembly while its
/// projection lies at most this far past that patch's edge (in ζ). Along an edge the
/// neighbouring patches meet with a small kink where the lumen bends or tapers (the
/// tangent plane is shared only at the vertices), so a contact force switching patch
/// there jumps in direction, and Newton cycles between the two sides; keeping the patch
/// removes the switch at the cost of a gap error O(overshoot² × kink), far below the
/// penetration tolerance.
pub const STICKY_OVERSHOOT: f64 = 0.1;

/// A slave whose patches are frozen (`ContactTerm::set_frozen`) keeps its preferred patch
/// while its projection lies at most this far past the edge: half a face, where the
/// patch's polynomial continued past its edge is still within O(0.5² × kink) of the
/// neighbour (25 times the sticky margin's error, still far below the penetration
/// tolerance on the meshes measured, notes/decisions.md "Frozen contact patches").
pub const FROZEN_OVERSHOOT: f64 = 0.5;

/// The lumen a slave is projected onto, at the wall's positions `x`: its faces and their
/// neighbours, each face's spline stencil (`contact::spline`; an empty slice: none) and,
/// for the faces without one, the Coons patches' `edges` and nodal `normals`.
#[derive(Debug, Clone, Copy)]
pub struct Lumen<'a> {
    pub faces: &'a [[usize; 4]],
    pub neighbours: &'a [[Option<usize>; 4]],
    pub stencils: &'a [Option<super::spline::SplineStencil>],
    pub edges: Edges,
    pub normals: &'a [Vec3],
    pub x: &'a [Vec3],
}

/// Where the walk to a closest point starts: the nearest flat `face` and the flat
/// projection `start` on it, the `preferred` patch (the last closed contact's) and how far
/// past its edge it is kept (`margin`).
#[derive(Debug, Clone, Copy)]
pub struct Walk {
    pub face: usize,
    pub start: [f64; 2],
    pub preferred: Option<usize>,
    pub margin: f64,
}

impl Lumen<'_> {
    /// Closest point of `xs` on the lumen: the projection onto the patch of the walk's
    /// face, walking to the face across the edge that the projection lies past until it
    /// lies on its own patch. The flat faces' nearest and the smooth surface's closest
    /// patch differ near edges; taking the first face's polynomial past its edge would make
    /// the gap jump where the nearest flat face changes. A preferred patch is kept while
    /// the projection lies within the margin past its edge (`STICKY_OVERSHOOT`, or
    /// `FROZEN_OVERSHOOT` when the patches are frozen). A face's patch is its spline patch
    /// where it has a stencil, else its Coons patch. Returns (face, gap, ζ*); where no
    /// visited patch holds the point (a corner or the border), the one it lies least far
    /// past.
    pub fn closest(&self, xs: Vec3, walk: Walk) -> Option<(usize, f64, [f64; 2])> {
        let project = |f: usize, guess: [f64; 2], limit: f64| match self.stencils.get(f).and_then(Option::as_ref) {
            Some(stencil) => super::spline::spline_gap(stencil, self.x, xs, guess, limit),
            None => {
                let corners = self.faces[f];
                let (nodes, n) = (corners.map(|c| self.x[c]), corners.map(|c| self.normals[c]));
                smooth_gap_within(self.edges, xs, &nodes, &n, guess, limit)
            }
        };
        self.closest_by_walk(project, xs, walk)
    }

    /// The walk of `closest`: `project(face, guess, limit)` gives the gap and closest
    /// point on that face's patch from a guess, None when the projection leaves
    /// |ζ| ≤ limit or fails.
    fn closest_by_walk(
        &self,
        project: impl Fn(usize, [f64; 2], f64) -> Option<(f64, [f64; 2])>,
        xs: Vec3,
        walk: Walk,
    ) -> Option<(usize, f64, [f64; 2])> {
        let flat_guess = |f: usize| {
            super::project(xs, &super::Patch::new(&self.faces[f].map(|n| self.x[n])))
                .map(|p| p.xi)
                .unwrap_or([0.0, 0.0])
        };
        if let Some(f) = walk.preferred {
            // The nearest flat face's projection is already known; another face needs its own.
            let guess = if f == walk.face { walk.start } else { flat_guess(f) };
            if let Some((gap, z)) = project(f, guess, ZETA_LIMIT) {
                if overshoot(z).0 <= walk.margin {
                    return Some((f, gap, z));
                }
            }
        }
        let mut best: Option<(f64, usize, f64, [f64; 2])> = None;
        let (mut current, mut guess) = (walk.face, walk.start);
        let mut visited = [usize::MAX; MAX_WALK];
        for step in 0..MAX_WALK {
            visited[step] = current;
            let Some((gap, z)) = project(current, guess, WALK_ZETA_LIMIT) else {
                break;
            };
            let (past, edge) = overshoot(z);
            if best.is_none_or(|b| past < b.0) {
                best = Some((past, current, gap, z));
            }
            if past <= EDGE_OVERSHOOT {
                break;
            }
            let Some(next) = self.neighbours[current][edge] else {
                break;
            };
            if visited.contains(&next) {
                break;
            }
            // The flat projection onto the next face starts its patch's Newton.
            guess = flat_guess(next);
            current = next;
        }
        best.filter(|b| b.3[0].abs().max(b.3[1].abs()) <= ZETA_LIMIT)
            .map(|(_, f, g, z)| (f, g, z))
    }
}

/// The linear maps u ↦ y and its ζ-derivatives of one patch (normals fixed): index 0 the
/// point (with −x_s, so that M u = r), 1–2 y_ξ, y_η, 3–5 y_ξξ, y_ξη, y_ηη.
struct PatchMaps {
    m: [SMatrix<f64, 3, 15>; 6],
}

/// Shape functions of the corners and the bulge terms' weights φ_ek (y = Σ N_a x_a −
/// Σ_ek φ_ek C_ek (x_b − x_a), φ_ek = blend × g_k(along)) with their ζ-derivatives in the
/// order of `PatchMaps`.
fn patch_weights(edges: Edges, xi: f64, eta: f64) -> ([[f64; 6]; 4], [[[f64; 6]; 3]; 4]) {
    let corners = super::patch::CORNERS;
    let shape = corners.map(|[a, b]| {
        let (u, v) = (0.25 * (1.0 + a * xi), 1.0 + b * eta);
        [u * v, 0.25 * a * v, u * b, 0.0, 0.25 * a * b, 0.0]
    });
    let (gx, ge) = (bulge_weights(edges, xi), bulge_weights(edges, eta));
    // Edges 0 and 2 run along ξ with the blend ½(1 ∓ η); edges 1 and 3 along η with ½(1 ± ξ).
    let along_xi = |side: f64| {
        let h = 0.5 * (1.0 + side * eta);
        gx.map(|g| [h * g[0], h * g[1], 0.5 * side * g[0], h * g[2], 0.5 * side * g[1], 0.0])
    };
    let along_eta = |side: f64| {
        let h = 0.5 * (1.0 + side * xi);
        ge.map(|g| [h * g[0], 0.5 * side * g[0], h * g[1], 0.0, 0.5 * side * g[1], h * g[2]])
    };
    (shape, [along_xi(-1.0), along_eta(1.0), along_xi(1.0), along_eta(-1.0)])
}

/// Corner pair (a, b) of each edge, a at the edge parameter s = −1: the bulges are
/// functions of x_b − x_a.
const EDGES: [[usize; 2]; 4] = [[0, 1], [1, 2], [3, 2], [0, 3]];

impl PatchMaps {
    fn new(edges: Edges, normals: &[Vec3; 4], zeta: [f64; 2]) -> PatchMaps {
        let bulge: [[Matrix3<f64>; 3]; 4] = EDGES.map(|[a, b]| bulge_matrices(edges, normals[a], normals[b]));
        let (shape, phi) = patch_weights(edges, zeta[0], zeta[1]);
        let m = std::array::from_fn(|k| {
            let mut m = SMatrix::<f64, 3, 15>::zeros();
            if k == 0 {
                m.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
                m.fixed_view_mut::<3, 3>(0, 0).neg_mut();
            }
            for (a, s) in shape.iter().enumerate() {
                let mut block = Matrix3::identity() * s[k];
                for (e, [from, to]) in EDGES.iter().enumerate() {
                    let edge: Matrix3<f64> = (0..3).map(|t| bulge[e][t] * phi[e][t][k]).sum();
                    if a == *to {
                        block -= edge;
                    } else if a == *from {
                        block += edge;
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
pub fn smooth_gap_gradient(
    edges: Edges,
    xs: Vec3,
    x: &[Vec3; 4],
    normals: &[Vec3; 4],
    zeta: [f64; 2],
) -> Option<(f64, [f64; 15])> {
    let maps = PatchMaps::new(edges, normals, zeta);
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
    edges: Edges,
    xs: Vec3,
    x: &[Vec3; 4],
    normals: &[Vec3; 4],
    zeta: [f64; 2],
) -> Option<(f64, [f64; 15], [[f64; 15]; 15])> {
    let maps = PatchMaps::new(edges, normals, zeta);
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
        edges: Edges,
        xs: Vec3,
        x: &[Vec3; 4],
        normals: &[Vec3; 4],
        zeta: [f64; 2],
    ) -> Option<(f64, [f64; 15], [[f64; 15]; 15])> {
        type D = Dual2SVec64<15>;
        let var = |node: usize, c: usize, value: f64| D::from_re(value).derivative(3 * node + c);
        let xs_d: V<D> = std::array::from_fn(|c| var(0, c, xs[c]));
        let x_d: [V<D>; 4] = std::array::from_fn(|a| std::array::from_fn(|c| var(a + 1, c, x[a][c])));
        let patch = SmoothPatch::new(edges, x_d, normals);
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

    /// Source: module doc (Hermite edges of an arc). Goal: a point at radius ρ < R anywhere
    /// over a 10° face is at gap R − ρ to within the cubic's departure from the arc.
    /// Expected: with the tangent scale κ the cubic is the arc's standard Bézier
    /// approximation (midpoint on the arc), whose largest radial error is
    /// (2/27) sin⁶(θ/4)/cos²(θ/4) R = 5.1e-10 R at θ = 10° (bound 1e-9 R); the parabola's
    /// mid-edge sagitta R sin²φ/(2 cos φ) exceeds the arc's by R φ⁴/8 (φ = θ/2), 7.3e-6 R
    /// (bound 1e-5 R); the flat face misses by R(1 − cos θ/2) = 3.8e-3 R.
    #[test]
    fn gap_to_a_smoothed_cylinder_face_is_the_radial_distance() {
        let r = 14.0;
        let theta = 10f64.to_radians();
        let (x, n) = cylinder_face(r, 0.0, theta, 0.0, 2.0);
        for (edges, tol) in [(Edges::Hermite, 1e-9), (Edges::Quadratic, 1e-5)] {
            for (frac, rho) in [(0.0, 13.0), (0.25, 13.5), (0.5, 13.9), (0.9, 14.2)] {
                let t = frac * theta;
                let xs = [rho * t.cos(), rho * t.sin(), 0.7];
                let (g, z) = smooth_gap(edges, xs, &x, &n, [0.0, 0.0]).unwrap();
                assert!(
                    (g - (r - rho)).abs() < tol * r,
                    "{edges:?} θ {t}: g {g} vs {}; ζ {z:?}",
                    r - rho
                );
            }
        }
    }

    /// Source: the bulge weights' closed forms (module doc). Goal: their first and second
    /// derivatives against central differences of the values over [−1.4, 1.4] (the
    /// projection may leave the patch by 0.5). Expected: 1e-8 (h = 1e-4: truncation
    /// h² × third derivative ≤ 1e-8 × 1.5, rounding 1e-16/h).
    #[test]
    fn bulge_weights_derivatives_match_finite_differences() {
        let h = 1e-4;
        for k in 0..=28 {
            let s = -1.4 + 0.1 * k as f64;
            let weights = |s: f64| bulge_weights(Edges::Hermite, s);
            let (w, wp, wm) = (weights(s), weights(s + h), weights(s - h));
            for term in 0..3 {
                let d1 = (wp[term][0] - wm[term][0]) / (2.0 * h);
                let d2 = (wp[term][1] - wm[term][1]) / (2.0 * h);
                assert!(
                    (d1 - w[term][1]).abs() < 1e-8,
                    "term {term} at {s}: {d1} vs {}",
                    w[term][1]
                );
                assert!(
                    (d2 - w[term][2]).abs() < 1e-8,
                    "term {term} at {s}: {d2} vs {}",
                    w[term][2]
                );
            }
        }
    }

    /// Faces of the prism over the ellipse (a cos t, b sin t), t_k = 2πk/n, from z0 to z1,
    /// with the nodal normals `nodal_normals` gives for the closed ring of faces.
    fn elliptic_ring(a: f64, b: f64, n: usize, z0: f64, z1: f64) -> (Vec<Vec3>, Vec<[usize; 4]>, Vec<Vec3>) {
        let t = |k: usize| std::f64::consts::TAU * k as f64 / n as f64;
        let mut x = Vec::new();
        for z in [z0, z1] {
            x.extend((0..n).map(|k| [a * t(k).cos(), b * t(k).sin(), z]));
        }
        let faces: Vec<[usize; 4]> = (0..n).map(|k| [k, (k + 1) % n, n + (k + 1) % n, n + k]).collect();
        let normals = nodal_normals(&x, &faces);
        (x, faces, normals)
    }

    /// Source: module doc (the Hermite edges' end tangents are perpendicular to the nodal
    /// normals). Goal: on a non-circular lumen the two patches meeting along an axial vertex
    /// line share the tangent plane there, so that a balloon node level with the line meets
    /// the same gap and the same normal from either side (the parabolic edges meet only the
    /// sum of the two end conditions, so their patches meet at an angle there, checked below
    /// by the projections missing the common edge; notes/rvot.md). Set-up: ellipse
    /// 11.63 × 10.98 mm (the valve level), 16 faces, points 0.4 mm inside along the nodal
    /// normal of the vertex at t = 90° and at 67.5°. Expected: both projections on the
    /// common edge (|ζ ∓ 1| < 1e-6); the gaps agree to 1e-12 mm and the normals (∂g/∂x_s = −n) to
    /// 1e-9 (prism: the corner normals are the same on both rings, exact up to rounding and
    /// the projection's 1e-13 tolerance).
    #[test]
    fn patches_share_the_tangent_plane_along_a_vertex_line_of_an_ellipse() {
        let (x, faces, normals) = elliptic_ring(11.63, 10.98, 16, 0.0, 3.0);
        for vertex in [4usize, 3] {
            let (left, right) = (vertex - 1, vertex);
            let p = x[vertex];
            let inward = scale(-0.4, normals[vertex]);
            let xs = [p[0] + inward[0], p[1] + inward[1], 1.3];
            let at = |edges: Edges, f: usize| {
                let nodes = faces[f].map(|n| x[n]);
                let n = faces[f].map(|a| normals[a]);
                let (g, z) = smooth_gap(edges, xs, &nodes, &n, [0.0, 0.0]).unwrap();
                let (_, grad) = smooth_gap_gradient(edges, xs, &nodes, &n, z).unwrap();
                (g, z, [grad[0], grad[1], grad[2]])
            };
            let (gl, zl, nl) = at(Edges::Hermite, left);
            let (gr, zr, nr) = at(Edges::Hermite, right);
            assert!(
                (zl[0] - 1.0).abs() < 1e-6 && (zr[0] + 1.0).abs() < 1e-6,
                "{zl:?} {zr:?}"
            );
            assert!((gl - gr).abs() < 1e-12, "vertex {vertex}: gaps {gl} vs {gr}");
            let kink = (0..3).map(|c| (nl[c] - nr[c]).abs()).fold(0.0, f64::max);
            assert!(kink < 1e-9, "vertex {vertex}: normals {nl:?} vs {nr:?}");
            // The parabolic edges meet at an angle there: the two projections miss the
            // common edge (measured 1.3e-4 to 3.4e-4 in ζ), so the test discriminates.
            let (_, zl, _) = at(Edges::Quadratic, left);
            let (_, zr, _) = at(Edges::Quadratic, right);
            assert!((zl[0] - 1.0).abs() + (zr[0] + 1.0).abs() > 1e-5, "{zl:?} {zr:?}");
        }
    }

    /// The 16-face elliptic ring of the walking tests, with its faces' neighbours.
    struct Ring {
        x: Vec<Vec3>,
        faces: Vec<[usize; 4]>,
        normals: Vec<Vec3>,
        neighbours: Vec<[Option<usize>; 4]>,
    }

    impl Ring {
        fn new() -> Self {
            let (x, faces, normals) = elliptic_ring(11.63, 10.98, 16, 0.0, 3.0);
            let neighbours = face_neighbours(&faces);
            Ring {
                x,
                faces,
                normals,
                neighbours,
            }
        }

        /// A point 0.5 mm inside the ring at the angle `past` of a face beyond the vertex
        /// at k = 4 (between faces 3 and 4).
        fn point_past_vertex(past: f64) -> Vec3 {
            let a = std::f64::consts::TAU * (4.0 + 0.5 * past) / 16.0;
            [11.13 * a.cos(), 10.48 * a.sin(), 1.1]
        }

        fn closest(
            &self,
            xs: Vec3,
            face: usize,
            start: [f64; 2],
            preferred: Option<usize>,
            margin: f64,
        ) -> (usize, f64, [f64; 2]) {
            let lumen = Lumen {
                faces: &self.faces,
                neighbours: &self.neighbours,
                stencils: &[],
                edges: Edges::Hermite,
                normals: &self.normals,
                x: &self.x,
            };
            let walk = Walk {
                face,
                start,
                preferred,
                margin,
            };
            lumen.closest(xs, walk).unwrap()
        }
    }

    /// Source: `Lumen::closest`. Goal: a point whose nearest flat face is not the patch that
    /// holds its closest point on the smoothed surface is handed to the neighbour (the
    /// first face's polynomial past its edge gives a different gap), and a last closed face
    /// is kept only within `STICKY_OVERSHOOT`. Set-up: the elliptic ring, a point inside near
    /// the edge between faces 3 and 4, started on face 3 with ζ past its edge by 0.02–0.3.
    /// Expected: the returned face holds the projection (|ζ| ≤ 1 + 1e-6) unless it is the
    /// preferred face within 0.1; the gap equals that face's own gap.
    #[test]
    fn closest_patch_is_found_by_walking_across_edges() {
        let ring = Ring::new();
        assert_eq!(ring.neighbours[3][1], Some(4));
        assert_eq!(ring.neighbours[4][3], Some(3));
        assert_eq!(ring.neighbours[3][0], None, "the ring's border");
        for past in [0.02, 0.05, 0.3] {
            let xs = Ring::point_past_vertex(past);
            let (face, gap, z) = ring.closest(xs, 3, [0.9, 0.0], None, STICKY_OVERSHOOT);
            assert_eq!(face, 4, "past {past}: ζ {z:?}");
            assert!(z[0].abs() <= 1.0 + 1e-6, "{z:?}");
            let own = smooth_gap(
                Edges::Hermite,
                xs,
                &ring.faces[4].map(|n| ring.x[n]),
                &ring.faces[4].map(|n| ring.normals[n]),
                [0.0, 0.0],
            )
            .unwrap();
            assert!((own.0 - gap).abs() < 1e-12);
            let kept = ring.closest(xs, 4, [0.0, 0.0], Some(3), STICKY_OVERSHOOT);
            let o = overshoot(kept.2).0;
            if past < 0.15 {
                assert_eq!(kept.0, 3, "past {past}: the preferred face within the margin");
                assert!(o <= STICKY_OVERSHOOT);
            } else {
                assert_eq!(kept.0, 4, "past {past}: beyond the margin the walk decides");
            }
        }
    }

    /// Source: `Lumen::closest`, the frozen patches of a descent. Goal: a frozen
    /// slave keeps its patch past the sticky margin, up to `FROZEN_OVERSHOOT`, with the
    /// gap of that patch continued past its edge, and walks beyond it. Set-up: the
    /// elliptic ring of the test above, the point past the vertex at k = 4 by 0.3 and 0.8
    /// of a face, preferred face 3. Expected: kept at 0.3 (overshoot ≤ 0.5) with the gap
    /// within 1e-4 mm of face 4's own (the continued patch's error, O(0.3² × kink):
    /// measured 4.2e-5 mm on this coarse 16-face ring), handed to face 4 at 0.8.
    #[test]
    fn a_frozen_slave_keeps_its_patch_to_half_a_face_past_the_edge() {
        let ring = Ring::new();
        for past in [0.3, 0.8] {
            let xs = Ring::point_past_vertex(past);
            let closest = |margin| ring.closest(xs, 4, [0.0, 0.0], Some(3), margin);
            let (sticky, frozen) = (closest(STICKY_OVERSHOOT), closest(FROZEN_OVERSHOOT));
            assert_eq!(sticky.0, 4, "past {past}: beyond the sticky margin the walk decides");
            if past < 0.5 {
                assert_eq!(frozen.0, 3, "past {past}: frozen on the preferred face");
                let o = overshoot(frozen.2).0;
                assert!(o > STICKY_OVERSHOOT && o <= FROZEN_OVERSHOOT, "{o}");
                assert!((frozen.1 - sticky.1).abs() < 1e-4, "{} {}", frozen.1, sticky.1);
            } else {
                assert_eq!(frozen.0, 4, "past {past}: beyond half a face the walk decides");
            }
        }
    }

    /// Source: derivatives of a function are the limits of its difference quotients.
    /// Goal: the closed-form gradient and Hessian against central differences of the f64
    /// gap and gradient on a skewed, curved face. Expected: 1e-7 relative (h = 1e-5 mm:
    /// truncation h² × third derivatives ~1e-10, rounding 1e-16/h ~ 1e-11).
    #[test]
    fn gap_derivatives_match_finite_differences() {
        for edges in [Edges::Quadratic, Edges::Hermite] {
            gap_derivatives_match_finite_differences_for(edges);
        }
    }

    fn gap_derivatives_match_finite_differences_for(edges: Edges) {
        let (mut x, n) = cylinder_face(14.0, 0.1, 0.35, -1.0, 1.5);
        x[2][2] += 0.3;
        x[1][0] -= 0.2;
        let xs = [12.9, 2.3, 0.4];
        let (_, z) = smooth_gap(edges, xs, &x, &n, [0.0, 0.0]).unwrap();
        let (g, grad, hess) = smooth_gap_derivatives(edges, xs, &x, &n, z).unwrap();
        let at = |u: &[f64; 15]| {
            let s = [u[0], u[1], u[2]];
            let y: [Vec3; 4] = std::array::from_fn(|a| [u[3 + 3 * a], u[4 + 3 * a], u[5 + 3 * a]]);
            let (_, z) = smooth_gap(edges, s, &y, &n, z).unwrap();
            smooth_gap_derivatives(edges, s, &y, &n, z).unwrap()
        };
        let mut u = [0.0; 15];
        u[..3].copy_from_slice(&xs);
        for a in 0..4 {
            u[3 + 3 * a..6 + 3 * a].copy_from_slice(&x[a]);
        }
        // Re-projecting from ζ* may take one more Newton step: rounding of coordinates of
        // ~14 mm, a few ulps (3e-15 each).
        assert!((at(&u).0 - g).abs() < 1e-13, "{} vs {g}", at(&u).0);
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
        let cases = [[12.9, 2.3, 0.4], [14.3, 2.9, -0.2], [13.1, 5.2, 1.0]];
        for (edges, xs) in [Edges::Quadratic, Edges::Hermite]
            .into_iter()
            .flat_map(|e| cases.map(|xs| (e, xs)))
        {
            let (_, z) = smooth_gap(edges, xs, &x, &n, [0.0, 0.0]).unwrap();
            let (g, grad, hess) = smooth_gap_derivatives(edges, xs, &x, &n, z).unwrap();
            let (g_ref, grad_ref, hess_ref) = dual_gap_derivatives(edges, xs, &x, &n, z).unwrap();
            let (g1, grad1) = smooth_gap_gradient(edges, xs, &x, &n, z).unwrap();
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
        for edges in [Edges::Quadratic, Edges::Hermite] {
            neighbouring_faces_agree_for(edges);
        }
    }

    fn neighbouring_faces_agree_for(edges: Edges) {
        let r = 14.0;
        let (xa, na) = cylinder_face(r, 0.0, 0.2, 0.0, 2.0);
        let (xb, nb) = cylinder_face(r, 0.2, 0.4, 0.0, 2.0);
        let xs = [13.0 * 0.2f64.cos(), 13.0 * 0.2f64.sin(), 1.1];
        let (ga, za) = smooth_gap(edges, xs, &xa, &na, [0.0, 0.0]).unwrap();
        let (gb, zb) = smooth_gap(edges, xs, &xb, &nb, [0.0, 0.0]).unwrap();
        assert!((ga - gb).abs() < 1e-12, "{ga} vs {gb}");
        assert!(
            (za[0] - 1.0).abs() < 1e-9 && (zb[0] + 1.0).abs() < 1e-9,
            "{za:?} {zb:?}"
        );
    }
}
