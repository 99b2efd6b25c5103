//! Penalty contact between the balloon's nodes and the site's lumen faces, forces only.
//!
//! Slave i (a free balloon node) meets its nearest lumen face (`contact::FaceGrid`, the
//! implicit solver's search) at the closest point y(ζ*) (`contact::project`). On a
//! smoothed lumen (`WallContact::smooth`, the default) the gap is the implicit solver's,
//! `contact::smooth`, with the nodal normals retaken at every evaluation, and on a spline
//! lumen `contact::spline`'s (gradient over the slave and the patch's nodes); on a faceted
//! one it is the node-to-surface gap of `contact::gap`: g = r·n on the face,
//! g = sign(r·n)|r| on an edge or corner, r = y(ζ*) − x_s, n the face normal into the
//! wall, with gradient [−ν, N_a ν] over (x_s, x_0..x_3), ν = n (face) or r/g (edge,
//! corner). The penalty is
//!
//! ```text
//!   E = Σ_i ½ k_i ⟨−g_i⟩²,   f = −∂E/∂x = −k_i g_i ∇g_i   (g_i < 0 only),
//! ```
//!
//! k_i = `site.contact.penalty` × (slave area / mean area), so that a uniform penetration
//! is a uniform contact pressure; the contact force of a slave is λ_i = −k_i g_i ≥ 0.
//! Penalty, not the implicit solver's augmented Lagrangian: explicit steps have no
//! iterations to update multipliers in, and the penetration λ/k is reported
//! (`max_penetration_mm`).
//!
//! Stable step: the tangent k ∇g∇gᵀ (the curvature term k g ∇²g is smaller by g/R and left
//! to the Courant factor). With v_i = M^{−1/2}∇g_i, λ_max(Σ_i k_i v_i v_iᵀ) is bounded by
//! Gershgorin's row sums max_p Σ_i k_i |v_ip| Σ_q |v_iq|, taken over every slave that has a
//! face within the search radius (closed or not: a node may close before the next
//! refresh). For one slave against a heavy wall it is ≈ k_i/m_i, the slave on its spring.

use super::forces::NodalForce;
use crate::assembly::ContactSummary;
use crate::contact::patch::shape;
use crate::contact::smooth::{nodal_normals, smooth_gap_gradient, Walk, STICKY_OVERSHOOT};
use crate::contact::spline::spline_gap_derivatives;
use crate::contact::{FaceGrid, Patch, Region};
use crate::model::WallContact;
use rayon::prelude::*;

/// One slave against its nearest face: the gap and its gradient over the slave and the
/// lumen nodes it depends on (`nodes`, slave first: the face's four, or a B-spline
/// patch's stencil).
#[derive(Debug, Clone)]
struct SlaveGap {
    nodes: Vec<usize>,
    gap: f64,
    grad: Vec<f64>,
}

/// Penalty contact of one balloon-in-site model.
pub struct PenaltyContact<'m> {
    contact: &'m WallContact,
    /// Whether the gaps need the nodal normals (a smoothed lumen with a Coons patch).
    coons: bool,
    /// Contact force −k g of each slave at the last evaluation (N, 0 where open).
    forces: Vec<f64>,
    summary: ContactSummary,
}

impl<'m> PenaltyContact<'m> {
    pub fn new(contact: &'m WallContact) -> PenaltyContact<'m> {
        PenaltyContact {
            contact,
            coons: contact.smooth && !contact.spline_everywhere(),
            forces: vec![0.0; contact.slaves.len()],
            summary: ContactSummary::default(),
        }
    }

    /// Gaps of every slave with a face within the search radius at `x` (None otherwise, or
    /// where the search fails on a degenerate face).
    fn gaps(&self, x: &[[f64; 3]]) -> Vec<Option<SlaveGap>> {
        let c = self.contact;
        let Ok(grid) = FaceGrid::new(x, &c.faces, c.search_radius) else {
            return vec![None; c.slaves.len()];
        };
        // Every evaluation: the normals of a Coons patch move with the wall (a lumen of
        // spline patches alone needs none).
        let normals = if self.coons {
            nodal_normals(x, &c.faces)
        } else {
            Vec::new()
        };
        c.slaves
            .par_iter()
            .map(|&s| {
                let near = grid.nearest(x[s]).ok()??;
                if c.smooth {
                    if let Some(g) = smoothed_slave_gap(c, x, s, &normals, near.face, near.projection.xi) {
                        return Some(g);
                    }
                }
                let nodes = c.faces[near.face].map(|n| x[n]);
                Some(slave_gap(
                    s,
                    x,
                    &c.faces[near.face],
                    &Patch::new(&nodes),
                    &near.projection,
                ))
            })
            .collect()
    }
}

impl SlaveGap {
    fn of_face(slave: usize, face: &[usize; 4], gap: f64, grad: [f64; 15]) -> SlaveGap {
        SlaveGap {
            nodes: std::iter::once(slave).chain(face.iter().copied()).collect(),
            gap,
            grad: grad.to_vec(),
        }
    }
}

/// The gap on the smoothed lumen (the implicit solver's: a face's spline patch where it
/// has one, else its Coons patch), walking from the nearest flat face. None where the
/// projection fails (the flat face is used then).
fn smoothed_slave_gap(
    c: &WallContact,
    x: &[[f64; 3]],
    slave: usize,
    normals: &[[f64; 3]],
    face: usize,
    start: [f64; 2],
) -> Option<SlaveGap> {
    let xs = x[slave];
    let walk = Walk {
        face,
        start,
        preferred: None,
        margin: STICKY_OVERSHOOT,
    };
    let (f, _, zeta) = c.lumen(normals, x).closest(xs, walk)?;
    match c.stencil(f) {
        Some(stencil) => {
            let (gap, grad, _) = spline_gap_derivatives(stencil, x, xs, zeta, false)?;
            let nodes = stencil.gap_nodes(slave);
            Some(SlaveGap { nodes, gap, grad })
        }
        None => {
            let corners = c.faces[f];
            let (gap, grad) =
                smooth_gap_gradient(c.edges, xs, &corners.map(|n| x[n]), &corners.map(|n| normals[n]), zeta)?;
            Some(SlaveGap::of_face(slave, &corners, gap, grad))
        }
    }
}

/// The gap of `contact::gap` and its gradient direction at a projection already found.
fn slave_gap(
    slave: usize,
    x: &[[f64; 3]],
    face: &[usize; 4],
    patch: &Patch,
    pr: &crate::contact::Projection,
) -> SlaveGap {
    let xs = x[slave];
    let r = std::array::from_fn(|i| pr.point[i] - xs[i]);
    let (n, _) = patch.normal(pr.xi[0], pr.xi[1]);
    let rn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
    let (gap, direction) = match pr.region {
        Region::Interior => (rn, n),
        _ => {
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            let g = rn.signum() * len;
            // At r = 0 the slave sits on the edge: the face normal is the limit direction.
            let nu = if len > 0.0 { r.map(|v| v / g) } else { n };
            (g, nu)
        }
    };
    let weights = shape(pr.xi[0], pr.xi[1]);
    let coef = [-1.0, weights[0], weights[1], weights[2], weights[3]];
    SlaveGap::of_face(
        slave,
        face,
        gap,
        std::array::from_fn(|p| coef[p / 3] * direction[p % 3]),
    )
}

impl NodalForce for PenaltyContact<'_> {
    fn add_force(&mut self, x: &[[f64; 3]], force: &mut [[f64; 3]]) -> f64 {
        let c = self.contact;
        let gaps = self.gaps(x);
        let mut energy = 0.0;
        self.summary = ContactSummary::default();
        for (i, g) in gaps.iter().enumerate() {
            self.forces[i] = 0.0;
            let Some(g) = g.as_ref().filter(|g| g.gap < 0.0) else {
                continue;
            };
            let k = c.penalty[i];
            let lambda = -k * g.gap;
            energy += 0.5 * k * g.gap * g.gap;
            // f = −∂E/∂x = λ ∇g (on a faceted lumen −λν on the slave, +λ N_a ν on the face).
            for (p, d) in g.grad.iter().enumerate() {
                force[g.nodes[p / 3]][p % 3] += lambda * d;
            }
            self.forces[i] = lambda;
            self.summary.force_n += lambda;
            self.summary.area_mm2 += c.areas[i];
            self.summary.closed_nodes += 1;
            self.summary.max_penetration_mm = self.summary.max_penetration_mm.max(-g.gap);
        }
        energy
    }

    fn stiffness_bound(&self, x: &[[f64; 3]], inverse_mass: &[[f64; 3]]) -> f64 {
        let c = self.contact;
        let mut rows = vec![[0.0f64; 3]; x.len()];
        for (i, g) in self.gaps(x).iter().enumerate() {
            let Some(g) = g else { continue };
            // |v_p| = |∂g/∂u_p| / √m over the gap's dofs (0 where held).
            let v = |p: usize| g.grad[p].abs() * inverse_mass[g.nodes[p / 3]][p % 3].sqrt();
            let sum: f64 = (0..g.grad.len()).map(v).sum();
            for p in 0..g.grad.len() {
                rows[g.nodes[p / 3]][p % 3] += c.penalty[i] * v(p) * sum;
            }
        }
        rows.iter().flatten().fold(0.0, |m, &r| m.max(r))
    }

    fn contact(&self) -> Option<(ContactSummary, &[f64])> {
        Some((self.summary, &self.forces))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{gap_derivatives, project};

    /// The forces-only gap is the contact module's gap: the same value and gradient
    /// [−ν, N_a ν] on the face, at an edge and at a corner of a warped patch (same
    /// formulas, so to rounding).
    #[test]
    fn gap_and_gradient_match_the_contact_kernels() {
        let nodes = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.1], [2.0, 2.0, -0.1], [0.0, 2.0, 0.05]];
        let patch = Patch::new(&nodes);
        for xs in [[0.7, 1.1, -0.05], [2.3, 1.0, 0.2], [2.4, 2.5, -0.3], [1.0, 1.0, 0.3]] {
            let pr = project(xs, &patch).unwrap();
            // The slave as node 4 after the face's 0..3.
            let x = [nodes[0], nodes[1], nodes[2], nodes[3], xs];
            let mine = slave_gap(4, &x, &[0, 1, 2, 3], &patch, &pr);
            let reference = gap_derivatives(xs, &nodes).unwrap();
            assert!((mine.gap - reference.gap).abs() < 1e-12, "{xs:?}");
            for p in 0..15 {
                assert!((mine.grad[p] - reference.grad[p]).abs() < 1e-12, "{xs:?} dof {p}");
            }
        }
    }

    /// The explicit gap on a spline lumen is the implicit one's, and the contact forces are
    /// internal. Set-up: a Catmull–Rom ring lumen of radius 10 mm (12 around, 5 rings 2 mm
    /// apart), one slave pushed 0.05 mm past the circle between two knots, penalty 10 N/mm.
    /// Expected: energy ½ k g² and the slave's force k|g| along −∂g/∂x_s from
    /// `spline_gap_derivatives` (same kernel: to rounding, 1e-12), and the forces on the
    /// slave and the 16 lumen nodes summing to zero (the weights sum to one: 1e-12).
    #[test]
    fn spline_lumen_forces_are_the_implicit_gap_and_balance() {
        use crate::contact::smooth::{face_neighbours, Edges};
        use crate::contact::spline::{spline_stencils, SplineKind};
        let (around, rings) = (12, 5);
        let mut x: Vec<[f64; 3]> = (0..rings * around)
            .map(|n| {
                let t = std::f64::consts::TAU * (n % around) as f64 / around as f64;
                [10.0 * t.cos(), 10.0 * t.sin(), 2.0 * (n / around) as f64]
            })
            .collect();
        let node = |i: usize, j: usize| j * around + i % around;
        let faces: Vec<[usize; 4]> = (0..rings - 1)
            .flat_map(|j| (0..around).map(move |i| [node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)]))
            .collect();
        let t = std::f64::consts::TAU * 2.3 / around as f64;
        x.push([10.05 * t.cos(), 10.05 * t.sin(), 4.3]);
        let slave = x.len() - 1;
        let neighbours = face_neighbours(&faces);
        let contact = WallContact {
            spline: spline_stencils(&faces, &neighbours, SplineKind::CatmullRom),
            faces_of_node: crate::contact::smooth::faces_by_node(&faces),
            neighbours,
            faces,
            slaves: vec![slave],
            penalty: vec![10.0],
            areas: vec![1.0],
            search_radius: 3.0,
            penetration_tol: 1e-3,
            max_updates: 1,
            smooth: true,
            edges: Edges::Quadratic,
            sticking: vec![0.0],
        };
        let mut term = PenaltyContact::new(&contact);
        let mut force = vec![[0.0; 3]; x.len()];
        let energy = term.add_force(&x, &mut force);
        let g = term.gaps(&x)[0].clone().expect("the slave meets the lumen");
        // 0.05 mm past the circle, which the curve lies within 3Rθ⁴/128 = 0.018 mm inside.
        assert!(g.gap < -0.05 && g.gap > -0.068, "gap {}", g.gap);
        assert_eq!(g.nodes.len(), 17, "the slave and a patch's 16 nodes");
        assert!((energy - 0.5 * 10.0 * g.gap * g.gap).abs() < 1e-12 * energy);
        for d in 0..3 {
            assert!(
                (force[slave][d] + 10.0 * g.gap * g.grad[d]).abs() < 1e-12,
                "{:?}",
                force[slave]
            );
            let total: f64 = force.iter().map(|f| f[d]).sum();
            assert!(total.abs() < 1e-12, "net contact force {total:e} in direction {d}");
        }
    }
}
