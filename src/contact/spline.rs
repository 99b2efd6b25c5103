//! The lumen as a bicubic spline surface over its structured quad grid: a master surface
//! whose tangent plane is continuous across the faces' edges, so that the contact force
//! does not jump in direction where a slave passes from one face to the next.
//! `site.contact.surface = "catmull_rom"` (through the nodes, C¹) or `"spline"` (the
//! uniform B-spline, C², inside its nodes).
//!
//! **Why.** The smoothed Coons patches (`contact::smooth`) share their edge curves but meet
//! along those edges at a small kink wherever the lumen bends or tapers; near equilibrium a
//! descent on the 60k balloon-in-tube then steps closed slaves back and forth across such
//! edges, where the contact force jumps in direction (notes/benchmarks.md, "Session 23").
//!
//! **Surface.** Face f has corners x0..x3 at ζ = (ξ, η) ∈ {−1, 1}² (the `patch` order). Its
//! patch is the tensor-product cubic of the 4 × 4 lumen nodes around it, P_ab with
//! a, b ∈ {−1, 0, 1, 2} (a along ξ: P_00 = x0, P_10 = x1, P_11 = x2, P_01 = x3):
//!
//! ```text
//!   y(ζ) = Σ_ab B_a(s) B_b(t) P_ab,   s = (ξ + 1)/2,  t = (η + 1)/2,
//!   B-spline:     B_−1 = (1 − s)³/6,  B_0 = (3s³ − 6s² + 4)/6,  B_1 = (−3s³ + 3s² + 3s + 1)/6,  B_2 = s³/6
//!   Catmull–Rom:  B_−1 = (−s³ + 2s² − s)/2,  B_0 = (3s³ − 5s² + 2)/2,  B_1 = (−3s³ + 4s² + s)/2,  B_2 = (s³ − s²)/2
//! ```
//!
//! Neighbouring patches share their nodes, so the B-spline surface is C² across edges and
//! the Catmull–Rom surface C¹ (it passes through the nodes with the tangents
//! (P_1 − P_−1)/2; its curvature jumps across edges, which moves the tangent matrix's
//! −λ∇²g part, not the contact force). The nodes around a face are found through the
//! face neighbours; where the lumen ends (the tube's held ends) a missing row is the
//! linear extrapolation P_a,−1 = 2 P_a0 − P_a1. A face whose neighbourhood is not a
//! regular grid (a vertex not shared by four faces) has no spline patch and keeps the
//! Coons patch.
//!
//! **Approximation.** On a circle of radius R with N nodes around (θ = 2π/N) the
//! B-spline lies at R (2 + cos θ)/3 ≈ R (1 − θ²/6) at the knots, the lumen smaller by
//! R θ²/6 (9 µm for the 28 mm tube at 100 around, 90 µm at 32 around); the Catmull–Rom
//! curve passes through the nodes and lies at R (9 cos(θ/2) − cos(3θ/2))/8 ≈
//! R (1 − 3θ⁴/128) mid-face (0.5 µm at 32 around). The faceted lumen's chords lie up to
//! R θ²/8 inside.
//!
//! **Gap.** y is linear in the nodes with scalar weights, y = Σ_k w_k(ζ) x_k; with the slave
//! as a node of weight −1, r = y − x_s = Σ_k w_k x_k. The closest point solves r·y_α = 0
//! (Newton from the flat projection), g = r·n, n = y_ξ × y_η/|·| into the wall. With
//! T = [y_ξ y_η], a = TᵀT, b_αβ = n·y_αβ and P = a + g b, per node k (w_k,α = ∂w_k/∂ζ_α):
//!
//! ```text
//!   ∂g/∂x_k = w_k n
//!   Z_k = −P⁻¹ (U_k + g W_k),  U_k = w_k Tᵀ,  W_k = [w_k,ξ nᵀ; w_k,η nᵀ]     (∂ζ*/∂x_k, 2 × 3)
//!   Dn_k = −T a⁻¹ (W_k + b Z_k)                                               (∂n/∂x_k)
//!   ∂²g/∂x_j∂x_k = w_j Dn_k + n (w_j,ξ Z_k,ξ + w_j,η Z_k,η)
//! ```
//!
//! the scalar-weight form of `contact::smooth`'s derivatives (there M = [w_k I]).

use super::vec3::{cross, dot, norm, scale, sub, Vec3};
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, Vector3};

/// Newton iterations of the projection.
const MAX_PROJECTION_STEPS: usize = 30;

/// The patch of one face: its lumen nodes and each control point as a combination of them
/// (a node, or an extrapolation 2 P − P' past the lumen's border).
#[derive(Debug, Clone, PartialEq)]
pub struct SplineStencil {
    pub kind: SplineKind,
    /// The distinct lumen nodes the patch depends on (16 inside, 12 at a border row).
    pub nodes: Vec<usize>,
    /// Control point P_ab, a, b = −1..2 (stored at a + 1, b + 1), as (index into `nodes`,
    /// coefficient) pairs.
    control: [[Vec<(usize, f64)>; 4]; 4],
}

impl SplineStencil {
    /// The nodes a slave's gap on this patch depends on, in the order of its derivatives:
    /// the slave, then the patch's lumen nodes.
    pub fn gap_nodes(&self, slave: usize) -> Vec<usize> {
        std::iter::once(slave).chain(self.nodes.iter().copied()).collect()
    }
}

/// The tensor-product cubic over the 4 × 4 nodes (module doc, "Surface").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplineKind {
    /// Uniform B-spline: C² across edges, the lumen R θ²/6 inside its nodes.
    BSpline,
    /// Catmull–Rom: through the nodes (central-difference tangents), C¹ across edges.
    CatmullRom,
}

/// Local corner offsets (a, b) of a face's nodes x0..x3.
const CORNER_OFFSETS: [(i32, i32); 4] = [(0, 0), (1, 0), (1, 1), (0, 1)];

/// Local edges of a face (the `smooth::face_neighbours` order) with the outward offset of
/// the row across each: η = −1, ξ = 1, η = 1, ξ = −1.
const EDGE_OUTWARD: [([usize; 2], (i32, i32)); 4] =
    [([0, 1], (0, -1)), ([1, 2], (1, 0)), ([3, 2], (0, 1)), ([0, 3], (-1, 0))];

/// The spline patch of every face (None where the neighbourhood is not a regular grid).
pub fn spline_stencils(
    faces: &[[usize; 4]],
    neighbours: &[[Option<usize>; 4]],
    kind: SplineKind,
) -> Vec<Option<SplineStencil>> {
    (0..faces.len())
        .map(|f| stencil_of(faces, neighbours, f, kind))
        .collect()
}

/// The nodes of face g that lie across its edge (p, q) from p and from q: (p', q') with
/// p–p' and q–q' edges of g. None when p, q is not an edge of g.
fn across(face: &[usize; 4], p: usize, q: usize) -> Option<(usize, usize)> {
    let i = face.iter().position(|&n| n == p)?;
    let j = face.iter().position(|&n| n == q)?;
    let (next_i, prev_i) = ((i + 1) % 4, (i + 3) % 4);
    let (next_j, prev_j) = ((j + 1) % 4, (j + 3) % 4);
    let p_other = if next_i == j {
        prev_i
    } else if prev_i == j {
        next_i
    } else {
        return None;
    };
    let q_other = if next_j == i { prev_j } else { next_j };
    Some((face[p_other], face[q_other]))
}

/// The face sharing the edge (p, q) with face g, if any.
fn neighbour_across(
    faces: &[[usize; 4]],
    neighbours: &[[Option<usize>; 4]],
    g: usize,
    p: usize,
    q: usize,
) -> Option<usize> {
    EDGE_OUTWARD.iter().enumerate().find_map(|(e, ([a, b], _))| {
        let (u, v) = (faces[g][*a], faces[g][*b]);
        ((u == p && v == q) || (u == q && v == p))
            .then_some(neighbours[g][e])
            .flatten()
    })
}

type Grid = std::collections::HashMap<(i32, i32), usize>;

/// Record node n at offset o; false when the offset already holds another node (the grid
/// is not regular there).
fn place(grid: &mut Grid, o: (i32, i32), n: usize) -> bool {
    *grid.entry(o).or_insert(n) == n
}

fn stencil_of(
    faces: &[[usize; 4]],
    neighbours: &[[Option<usize>; 4]],
    f: usize,
    kind: SplineKind,
) -> Option<SplineStencil> {
    let mut grid = Grid::new();
    for (c, &o) in CORNER_OFFSETS.iter().enumerate() {
        grid.insert(o, faces[f][c]);
    }
    // The rows across the four edges.
    for (e, ([a, b], (da, db))) in EDGE_OUTWARD.iter().enumerate() {
        let Some(g) = neighbours[f][e] else { continue };
        let (p, q) = (faces[f][*a], faces[f][*b]);
        let (p_across, q_across) = across(&faces[g], p, q)?;
        let (op, oq) = (CORNER_OFFSETS[*a], CORNER_OFFSETS[*b]);
        if !place(&mut grid, (op.0 + da, op.1 + db), p_across) || !place(&mut grid, (oq.0 + da, oq.1 + db), q_across) {
            return None;
        }
    }
    // The four corners (sa, sb) next to core corner (ca, cb): across the side face's
    // edge from (ca, cb) to (sa, cb) lies the corner face, which holds (ca, sb) and
    // (sa, sb); the same from the other side face. At a regular vertex both agree.
    for (ca, sa, xi_edge) in [(0, -1, 3), (1, 2, 1)] {
        for (cb, sb, eta_edge) in [(0, -1, 0), (1, 2, 2)] {
            let core = grid[&(ca, cb)];
            let routes = [(xi_edge, (sa, cb), (ca, sb)), (eta_edge, (ca, sb), (sa, cb))];
            for (edge, side, beside) in routes {
                let (Some(s), Some(&n_side)) = (neighbours[f][edge], grid.get(&side)) else {
                    continue;
                };
                let Some(k) = neighbour_across(faces, neighbours, s, core, n_side) else {
                    continue;
                };
                let (n_beside, n_corner) = across(&faces[k], core, n_side)?;
                if !place(&mut grid, beside, n_beside) || !place(&mut grid, (sa, sb), n_corner) {
                    return None;
                }
            }
        }
    }
    stencil_from_grid(&grid, kind)
}

/// Control points from the grid of found nodes, rows missing past the border extrapolated.
fn stencil_from_grid(grid: &Grid, kind: SplineKind) -> Option<SplineStencil> {
    let mut nodes: Vec<usize> = grid.values().copied().collect();
    nodes.sort_unstable();
    nodes.dedup();
    let local = |n: usize| nodes.binary_search(&n).expect("a grid node is in the list");
    let mut control: [[Vec<(usize, f64)>; 4]; 4] = Default::default();
    for a in -1..3 {
        for b in -1..3 {
            if let Some(&n) = grid.get(&(a, b)) {
                control[(a + 1) as usize][(b + 1) as usize] = vec![(local(n), 1.0)];
            }
        }
    }
    // Past a border: 2 P_inner − P_next.
    let extrapolate =
        |control: &mut [[Vec<(usize, f64)>; 4]; 4], at: (i32, i32), inner: (i32, i32), next: (i32, i32)| {
            let get = |o: (i32, i32)| control[(o.0 + 1) as usize][(o.1 + 1) as usize].clone();
            let slot = (at.0 + 1) as usize;
            let slot_b = (at.1 + 1) as usize;
            if !control[slot][slot_b].is_empty() {
                return;
            }
            let (i, n) = (get(inner), get(next));
            if i.is_empty() || n.is_empty() {
                return;
            }
            let mut combined: Vec<(usize, f64)> = i.iter().map(|&(k, c)| (k, 2.0 * c)).collect();
            combined.extend(n.iter().map(|&(k, c)| (k, -c)));
            control[slot][slot_b] = combined;
        };
    // Along the direction in which the grid is missing: a corner past a border row takes
    // the extrapolation along its own column, as the neighbouring face's edge row does
    // (else the patches would part at the border faces' common edge).
    for a in -1..3 {
        for (b, inner, next) in [(-1, 0, 1), (2, 1, 0)] {
            extrapolate(&mut control, (a, b), (a, inner), (a, next));
        }
    }
    for b in -1..3 {
        for (a, inner, next) in [(-1, 0, 1), (2, 1, 0)] {
            extrapolate(&mut control, (a, b), (inner, b), (next, b));
        }
    }
    control
        .iter()
        .flatten()
        .all(|c| !c.is_empty())
        .then_some(SplineStencil { kind, nodes, control })
}

/// Basis B_−1..B_2 at s and its first and second derivatives in s.
fn basis(kind: SplineKind, s: f64) -> [[f64; 4]; 3] {
    let (s2, s3, m) = (s * s, s * s * s, 1.0 - s);
    match kind {
        SplineKind::BSpline => [
            [
                m * m * m / 6.0,
                (3.0 * s3 - 6.0 * s2 + 4.0) / 6.0,
                (-3.0 * s3 + 3.0 * s2 + 3.0 * s + 1.0) / 6.0,
                s3 / 6.0,
            ],
            [-0.5 * m * m, 1.5 * s2 - 2.0 * s, -1.5 * s2 + s + 0.5, 0.5 * s2],
            [m, 3.0 * s - 2.0, 1.0 - 3.0 * s, s],
        ],
        SplineKind::CatmullRom => [
            [
                0.5 * (-s3 + 2.0 * s2 - s),
                0.5 * (3.0 * s3 - 5.0 * s2 + 2.0),
                0.5 * (-3.0 * s3 + 4.0 * s2 + s),
                0.5 * (s3 - s2),
            ],
            [
                0.5 * (-3.0 * s2 + 4.0 * s - 1.0),
                0.5 * (9.0 * s2 - 10.0 * s),
                0.5 * (-9.0 * s2 + 8.0 * s + 1.0),
                0.5 * (3.0 * s2 - 2.0 * s),
            ],
            [2.0 - 3.0 * s, 9.0 * s - 5.0, 4.0 - 9.0 * s, 3.0 * s - 1.0],
        ],
    }
}

/// Weights of the stencil's nodes at ζ: per node (w, w_ξ, w_η, w_ξξ, w_ξη, w_ηη).
pub fn node_weights(stencil: &SplineStencil, zeta: [f64; 2]) -> Vec<[f64; 6]> {
    let kind = stencil.kind;
    let (bs, bt) = (basis(kind, 0.5 * (zeta[0] + 1.0)), basis(kind, 0.5 * (zeta[1] + 1.0)));
    let mut w = vec![[0.0; 6]; stencil.nodes.len()];
    for a in 0..4 {
        for b in 0..4 {
            // d/dξ = ½ d/ds.
            let tensor = [
                bs[0][a] * bt[0][b],
                0.5 * bs[1][a] * bt[0][b],
                0.5 * bs[0][a] * bt[1][b],
                0.25 * bs[2][a] * bt[0][b],
                0.25 * bs[1][a] * bt[1][b],
                0.25 * bs[0][a] * bt[2][b],
            ];
            for &(k, c) in &stencil.control[a][b] {
                for (wk, t) in w[k].iter_mut().zip(tensor) {
                    *wk += c * t;
                }
            }
        }
    }
    w
}

/// Point and derivatives y, y_ξ, y_η, y_ξξ, y_ξη, y_ηη of the patch at ζ.
fn local_frame(stencil: &SplineStencil, x: &[Vec3], zeta: [f64; 2]) -> [Vec3; 6] {
    frame_of(stencil, x, &node_weights(stencil, zeta))
}

/// `local_frame` from the node weights `w` of `node_weights`.
fn frame_of(stencil: &SplineStencil, x: &[Vec3], w: &[[f64; 6]]) -> [Vec3; 6] {
    let mut frame = [[0.0; 3]; 6];
    for (wk, &n) in w.iter().zip(&stencil.nodes) {
        for (order, f) in frame.iter_mut().enumerate() {
            for c in 0..3 {
                f[c] += wk[order] * x[n][c];
            }
        }
    }
    frame
}

/// Gap of `xs` to the patch and its closest point, by Newton on r·y_α = 0 from `start`;
/// None when it leaves |ζ| ≤ `limit` or does not converge.
pub fn spline_gap(
    stencil: &SplineStencil,
    x: &[Vec3],
    xs: Vec3,
    start: [f64; 2],
    limit: f64,
) -> Option<(f64, [f64; 2])> {
    let mut z = start;
    for _ in 0..MAX_PROJECTION_STEPS {
        let [y, yx, ye, yxx, yxe, yee] = local_frame(stencil, x, z);
        let r = sub(y, xs);
        let f = [dot(r, yx), dot(r, ye)];
        let j = [
            dot(yx, yx) + dot(r, yxx),
            dot(yx, ye) + dot(r, yxe),
            dot(ye, ye) + dot(r, yee),
        ];
        let next = super::smooth::projection_step(z, f, j)?;
        let moved = (next[0] - z[0]).abs().max((next[1] - z[1]).abs());
        z = next;
        if z[0].abs().max(z[1].abs()) > limit {
            return None;
        }
        if moved < 1e-13 {
            let [y, yx, ye, ..] = local_frame(stencil, x, z);
            let t = cross(yx, ye);
            let length = norm(t);
            return (length > 0.0).then(|| (dot(sub(y, xs), scale(1.0 / length, t)), z));
        }
    }
    None
}

/// Gap derivatives at a converged projection ζ*, over (x_s, the stencil's nodes),
/// node-major: the gradient (3 + 3K) and, when `hessian`, the Hessian row-major; None
/// where P = a + g b is not positive definite.
pub fn spline_gap_derivatives(
    stencil: &SplineStencil,
    x: &[Vec3],
    xs: Vec3,
    zeta: [f64; 2],
    hessian: bool,
) -> Option<(f64, Vec<f64>, Vec<f64>)> {
    let w = node_weights(stencil, zeta);
    let [y, yx, ye, yxx, yxe, yee] = frame_of(stencil, x, &w);
    let v = |a: Vec3| Vector3::from(a);
    let tangents = Matrix3x2::from_columns(&[v(yx), v(ye)]);
    let t = v(yx).cross(&v(ye));
    let length = t.norm();
    if length == 0.0 {
        return None;
    }
    let n = t / length;
    let g = (v(y) - v(xs)).dot(&n);
    // The slave as node 0 with weight −1 and no ζ-dependence.
    let weights: Vec<[f64; 6]> = std::iter::once([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0]).chain(w).collect();
    let dim = 3 * weights.len();
    let grad: Vec<f64> = weights
        .iter()
        .flat_map(|wk| (0..3).map(move |c| wk[0] * n[c]))
        .collect();
    if !hessian {
        return Some((g, grad, Vec::new()));
    }
    let metric = tangents.transpose() * tangents;
    let curvature = Matrix2::new(n.dot(&v(yxx)), n.dot(&v(yxe)), n.dot(&v(yxe)), n.dot(&v(yee)));
    let projection = metric + curvature * g;
    if projection[(0, 0)] <= 0.0 || projection.determinant() <= 0.0 {
        return None;
    }
    let (p_inv, a_inv) = (projection.try_inverse()?, metric.try_inverse()?);
    let (dzeta, dn): (Vec<Matrix2x3<f64>>, Vec<Matrix3<f64>>) = weights
        .iter()
        .map(|wk| {
            let u_rows = tangents.transpose() * wk[0];
            let w_rows = Matrix2x3::from_rows(&[n.transpose() * wk[1], n.transpose() * wk[2]]);
            let z = -(p_inv * (u_rows + w_rows * g));
            let e = w_rows + curvature * z;
            (z, -(tangents * a_inv * e))
        })
        .unzip();
    let mut hess = vec![0.0; dim * dim];
    for (j, wj) in weights.iter().enumerate() {
        for k in 0..weights.len() {
            let block = dn[k] * wj[0] + n * (dzeta[k].row(0) * wj[1] + dzeta[k].row(1) * wj[2]);
            for r in 0..3 {
                for c in 0..3 {
                    hess[(3 * j + r) * dim + 3 * k + c] = block[(r, c)];
                }
            }
        }
    }
    // The exact Hessian is symmetric; averaging removes the rounding asymmetry.
    for i in 0..dim {
        for j in 0..i {
            let mean = 0.5 * (hess[i * dim + j] + hess[j * dim + i]);
            hess[i * dim + j] = mean;
            hess[j * dim + i] = mean;
        }
    }
    Some((g, grad, hess))
}

#[cfg(test)]
mod tests;
