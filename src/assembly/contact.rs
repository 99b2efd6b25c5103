//! Balloon–wall contact in the Newton system: augmented Lagrangian, node to surface.
//!
//! Slave i (a free balloon node) meets its nearest lumen face (`contact::search`) with
//! gap g_i (> 0 open, < 0 penetrated; `contact::gap`). With the multiplier estimate
//! λ̂_i ≥ 0 (N) and penalty k_i (N/mm) its energy is
//!
//! ```text
//!   Ψ_i = −λ̂ g + ½ k g²      if λ̂ − k g > 0   (closed; contact force λ = λ̂ − k g)
//!   Ψ_i = −λ̂² / (2k)         otherwise        (open; no force)
//!   ∇Ψ = −λ ∇g,   ∇²Ψ = k ∇g ∇gᵀ − λ ∇²g
//! ```
//!
//! Ψ is C¹ in g; the curvature term −λ∇²g (the gap Hessian over the slave and the face's
//! four nodes) keeps Newton quadratic on a curved wall. After each converged solve the
//! solver sets λ̂ ← max(0, λ̂ − k g) and solves again (Powell–Hestenes–Uzawa) until the
//! largest penetration is below a tolerance: at that fixed point λ ≥ 0, g ≥ 0 and λ g = 0
//! hold to the tolerance, so the λ are the nodal forces of the exact constraint and k
//! only sets how fast the updates converge.
//!
//! With `WallContact::smooth` the gap is measured to the lumen smoothed through its nodal
//! normals (`contact::smooth`: the nearest flat face starts the projection, which walks to
//! the patch that holds the closest point; a closed slave keeps its last patch near the
//! edges, `smooth::STICKY_OVERSHOOT`); the normals are taken from the positions when the term is made and at
//! `refresh_normals` (each increment) and held fixed in between, so Ψ stays a potential.
//!
//! With `WallContact::spline` (`"catmull_rom"` or `"spline"`) the gap is measured to the
//! face's bicubic patch over the 4 × 4 lumen nodes around it (`contact::spline`): no
//! normals, and the derivatives run over the slave and those 16 nodes.
//!
//! The matrix pattern couples each slave with the lumen nodes near it when the pattern is
//! built (within twice the search radius). A slave that meets a face outside its
//! candidates during an increment still gets its exact residual; the coupling entries
//! outside the pattern are dropped from that iteration's tangent and counted; the solver
//! widens the pattern to the closed slaves' patches at the next accepted state
//! (`ContactTerm::widen_to_closed`) and rebuilds it from the current positions before the
//! next increment.

use crate::contact::smooth::{
    lies_past_edge, nodal_normals, smooth_gap_derivatives, Walk, FROZEN_OVERSHOOT, STICKY_OVERSHOOT,
};
use crate::contact::spline::spline_gap_derivatives;
use crate::contact::{gap_derivatives_at, ContactError, FaceGrid, Patch};
use crate::model::{Model, WallContact};
use crate::solve::linear::LowerPattern;
use rayon::prelude::*;

/// Where a slave's gap derivatives come from: the smoothed lumen at its projection, or
/// the flat face (already computed with the gap).
enum Derivatives {
    Smooth([f64; 2]),
    Faceted(Box<crate::contact::NodeGap>),
}

/// A gap's gradient and Hessian (row-major) over the slave and the lumen nodes it depends
/// on, slave first: the face's four (flat or Coons patch) or a spline patch's stencil.
#[derive(Debug, Clone)]
struct GapDerivatives {
    nodes: Vec<usize>,
    grad: Vec<f64>,
    hess: Vec<f64>,
}

impl GapDerivatives {
    /// From the fixed-size derivatives over (x_s, x0..x3) of the flat and Coons patches.
    fn of_face(slave: usize, face: &[usize; 4], grad: [f64; 15], hess: [[f64; 15]; 15]) -> GapDerivatives {
        GapDerivatives {
            nodes: std::iter::once(slave).chain(face.iter().copied()).collect(),
            grad: grad.to_vec(),
            hess: hess.iter().flatten().copied().collect(),
        }
    }
}

/// A closed contact of one slave at the last assembly.
#[derive(Debug, Clone)]
struct Closed {
    face: usize,
    /// Whether the closest point lies past the edge of `face` (a patch kept near its edge,
    /// `smooth::STICKY_OVERSHOOT`): only then can another patch hold the closest point.
    past_edge: bool,
    /// How the gap and its derivatives were found (for the solver's trace).
    route: GapRoute,
    gap: f64,
    force: f64,
    derivatives: GapDerivatives,
}

/// How a closed slave's gap was found: on the smoothed patch, on the flat nearest face
/// because the smoothed projection failed, or on the smoothed patch with the flat face's
/// derivatives because those of the patch failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapRoute {
    Smooth,
    Faceted,
    FlatDerivatives,
}

/// One slave at the last assembly, for comparing two assemblies in the solver's trace:
/// its patch, gap route and force (N) when closed.
pub type SlaveContact = Option<(usize, GapRoute, f64)>;

/// Contact totals at one state, for output and for the multiplier loop.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct ContactSummary {
    /// Largest penetration −min g over the slaves (mm; 0 when none penetrates).
    pub max_penetration_mm: f64,
    /// Sum of the nodal contact forces (N).
    pub force_n: f64,
    /// Reference area of the balloon nodes in contact (mm²).
    pub area_mm2: f64,
    /// Number of slaves carrying a contact force.
    pub closed_nodes: usize,
}

/// Contact state of an assembler: multipliers, pattern candidates, last results.
#[derive(Debug, Clone)]
pub struct ContactTerm {
    /// λ̂ per slave (N).
    pub multipliers: Vec<f64>,
    /// Lumen nodes coupled with each slave in the matrix pattern (sorted).
    candidates: Vec<Vec<usize>>,
    /// Gap of every slave with a face in range at the last assembly (∞ otherwise).
    gaps: Vec<f64>,
    closed: Vec<Option<Closed>>,
    /// The patches the next assembly prefers in place of `closed`'s, once
    /// (`restore_patches`: a refused trial's must not become the state's).
    preference: Option<Vec<Option<usize>>>,
    /// Coupling entries dropped at the last assembly because the pattern lacked them.
    pub pattern_misses: usize,
    /// Unit normal per node of the smoothed lumen (empty when the lumen is faceted).
    normals: Vec<[f64; 3]>,
    /// Factor on every penalty (1 while solving; large for sensitivities, see
    /// `hold_active_set`).
    penalty_scale: f64,
    /// Closed slaves keep their patch up to `smooth::FROZEN_OVERSHOOT` past its edge
    /// instead of `STICKY_OVERSHOOT` (`set_frozen`).
    frozen: bool,
}

/// For each slave, the lumen nodes its gap may depend on during the next increment at
/// positions `x`: the nodes of its nearest face (within twice the search radius) and of
/// every face sharing a node with it, the ring a slave can slide into within an increment.
///
/// Why not every face within that distance: the pattern's width along the tube sets the
/// Cholesky fill. With the faces in a 12 mm box the coarse test 3 factor held 6.6 M
/// entries for 8,448 unknowns (785 per column, a dense band of ±2 rings); the ring keeps
/// the coupling to one face around (measured in notes/benchmarks.md). A slave that slides
/// past it still gets its exact residual; the entries outside are dropped and counted
/// (`pattern_misses`), and the solver widens the pattern at the next accepted state.
pub fn contact_candidates(contact: &WallContact, x: &[[f64; 3]]) -> Result<Vec<Vec<usize>>, ContactError> {
    let grid = FaceGrid::new(x, &contact.faces, 2.0 * contact.search_radius)?;
    let faces_of_node = &contact.faces_of_node;
    contact
        .slaves
        .par_iter()
        .map(|&s| {
            let Some(near) = grid.nearest(x[s])? else {
                return Ok(Vec::new());
            };
            let ring = contact.faces[near.face].iter().flat_map(|n| &faces_of_node[n]);
            // A spline patch depends on the 4 × 4 nodes around its face, so a slave
            // that walks onto a face of the ring couples with that face's stencil; left
            // out, the dropped entries of k∇g∇gᵀ made the tangent indefinite (coarse
            // test 3 failed to seat, the factorisation refused at every other trial).
            let mut nodes: Vec<usize> = ring
                .flat_map(|&f| match contact.stencil(f) {
                    Some(stencil) => stencil.nodes.clone(),
                    None => contact.faces[f].to_vec(),
                })
                .collect();
            nodes.sort_unstable();
            nodes.dedup();
            Ok(nodes)
        })
        .collect()
}

impl ContactTerm {
    /// Term with zero multipliers, the pattern's `candidates` and, for a smoothed lumen,
    /// the nodal normals at positions `x`.
    pub fn new(contact: &WallContact, candidates: Vec<Vec<usize>>, x: &[[f64; 3]]) -> ContactTerm {
        let n = contact.slaves.len();
        let mut term = ContactTerm {
            multipliers: vec![0.0; n],
            candidates,
            gaps: vec![f64::INFINITY; n],
            closed: vec![None; n],
            preference: None,
            pattern_misses: 0,
            normals: Vec::new(),
            penalty_scale: 1.0,
            frozen: false,
        };
        term.refresh_normals(contact, x);
        term
    }

    /// Take the smoothed lumen's nodal normals at positions `x` (no-op when faceted);
    /// returns the largest change of a normal component.
    pub fn refresh_normals(&mut self, contact: &WallContact, x: &[[f64; 3]]) -> f64 {
        if !contact.smooth {
            return 0.0;
        }
        let fresh = nodal_normals(x, &contact.faces);
        // A lumen of spline patches is a function of the positions alone: the normals
        // only serve faces without a patch, and a turn of them changes no gap.
        let change = if contact.spline_everywhere() {
            0.0
        } else if self.normals.len() == fresh.len() {
            self.normals
                .iter()
                .zip(&fresh)
                .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
                .fold(0.0, f64::max)
        } else {
            f64::INFINITY
        };
        self.normals = fresh;
        change
    }

    /// Lower-triangle entries that couple each slave with its candidate lumen nodes.
    pub fn pattern_entries(&self, model: &Model, contact: &WallContact, entries: &mut Vec<(usize, usize)>) {
        for (&s, nodes) in contact.slaves.iter().zip(&self.candidates) {
            for &m in nodes {
                for a in 0..3 {
                    for b in 0..3 {
                        let (Some(i), Some(j)) = (model.dofs.equation[3 * s + a], model.dofs.equation[3 * m + b])
                        else {
                            continue;
                        };
                        entries.push((i.max(j), i.min(j)));
                    }
                }
            }
        }
        self.stencil_entries(model, contact, entries);
    }

    /// With spline patches, the entries between the lumen nodes of each patch a slave
    /// may close on (a face whose stencil lies within the slave's candidates): k∇g∇gᵀ
    /// couples all 16 nodes of the patch, where the wall's elements couple only the
    /// nodes of one face (left out, coarse test 3 dropped 449,280 entries per assembly).
    fn stencil_entries(&self, model: &Model, contact: &WallContact, entries: &mut Vec<(usize, usize)>) {
        if contact.spline.is_empty() {
            return;
        }
        let faces_of_node = &contact.faces_of_node;
        let mut needed = vec![false; contact.faces.len()];
        for nodes in &self.candidates {
            for f in nodes.iter().filter_map(|n| faces_of_node.get(n)).flatten() {
                if let Some(stencil) = contact.stencil(*f) {
                    needed[*f] |= stencil.nodes.iter().all(|n| nodes.binary_search(n).is_ok());
                }
            }
        }
        let dofs = |n: usize| (0..3).filter_map(move |a| model.dofs.equation[3 * n + a]);
        for stencil in needed
            .iter()
            .zip(&contact.spline)
            .filter(|(n, _)| **n)
            .filter_map(|(_, s)| s.as_ref())
        {
            for &p in &stencil.nodes {
                for &q in &stencil.nodes {
                    for i in dofs(p) {
                        entries.extend(dofs(q).filter(|&j| j <= i).map(|j| (i, j)));
                    }
                }
            }
        }
    }

    /// Add to each closed slave's candidates the lumen nodes its gap depended on at the
    /// last assembly; true when some were missing. Within an increment the pattern only
    /// widens, so that no state's tangent keeps a hole once it has been seen
    /// (`Newton::widen_pattern_if_missed`); the next increment starts from the ring again.
    pub fn widen_to_closed(&mut self) -> bool {
        let mut widened = false;
        for (candidates, closed) in self.candidates.iter_mut().zip(&self.closed) {
            let Some(c) = closed else { continue };
            for &n in &c.derivatives.nodes[1..] {
                if let Err(at) = candidates.binary_search(&n) {
                    candidates.insert(at, n);
                    widened = true;
                }
            }
        }
        widened
    }

    /// Whether the candidates at positions `x` differ from those of the pattern.
    pub fn candidates_changed(&self, fresh: &[Vec<usize>]) -> bool {
        self.candidates != fresh
    }

    /// The patch each slave closed on at the last assembly: the one the next assembly
    /// keeps near its edges (`smooth::STICKY_OVERSHOOT`).
    pub fn patches(&self) -> Vec<Option<usize>> {
        self.closed.iter().map(|c| c.as_ref().map(|c| c.face)).collect()
    }

    /// Whether a closed slave at the last assembly sat on a patch past its edge, kept from
    /// an earlier assembly (`Newton::settle_patches` has nothing to do otherwise).
    pub fn kept_past_edge(&self) -> bool {
        self.closed.iter().flatten().any(|c| c.past_edge)
    }

    /// Freeze the closed slaves' patches (`on`) or release them. Where the lumen's patches
    /// meet with a kink, the contact force of a slave crossing the sticky margin jumps in
    /// direction; a descent whose minimum lies across that margin then steps back and
    /// forth over it without converging (the 60k balloon-in-tube: the residual 6e-6 at
    /// the state, 1.6e-3 after any step however short, notes/benchmarks.md). Frozen, the
    /// energy is a smooth function of the positions near the state and the descent ends
    /// at its minimum, with the slave a little further past its patch's edge.
    pub fn set_frozen(&mut self, on: bool) {
        self.frozen = on;
    }

    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// Slaves on another patch at the last assembly than in `patches`, when no slave
    /// opened or closed between the two (None when one did: a step that opens or closes
    /// contacts is no kink of the patches).
    pub fn patch_switches_only(&self, patches: &[Option<usize>]) -> Option<usize> {
        let mut switched = 0;
        for (c, p) in self.closed.iter().zip(patches) {
            match (c, p) {
                (Some(c), Some(p)) => switched += usize::from(c.face != *p),
                (None, None) => {}
                _ => return None,
            }
        }
        Some(switched)
    }

    /// Each slave's patch, gap route and force at the last assembly (None where open).
    pub fn slave_contacts(&self) -> Vec<SlaveContact> {
        self.closed
            .iter()
            .map(|c| c.as_ref().map(|c| (c.face, c.route, c.force)))
            .collect()
    }

    /// Make `patches` the next assembly's preference. A trial state that the solver
    /// refuses has moved some slaves to the neighbouring patch; without this, the state
    /// re-assembled after it has another energy than before the trial, and a descent on
    /// a flat valley compares each step with an energy that jumps by more than the steps
    /// gain (the 60k balloon-in-tube: 9e-6 against 1e-6, notes/benchmarks.md).
    pub fn restore_patches(&mut self, patches: Vec<Option<usize>>) {
        self.preference = Some(patches);
    }

    /// Evaluate every slave at positions `x` (parallel), then add Ψ, ∇Ψ and ∇²Ψ into the
    /// global arrays (serial). Fails only on a degenerate lumen face.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        model: &Model,
        contact: &WallContact,
        pattern: &LowerPattern,
        x: &[[f64; 3]],
        energy: &mut f64,
        grad: &mut [f64],
        matrix: &mut [f64],
    ) -> Result<(), ContactError> {
        let grid = FaceGrid::new(x, &contact.faces, contact.search_radius)?;
        let preferred = self.preference.take().unwrap_or_else(|| self.patches());
        let results: Vec<Result<(f64, Option<Closed>), ContactError>> = contact
            .slaves
            .par_iter()
            .zip(&self.multipliers)
            .zip(&contact.penalty)
            .zip(&preferred)
            .map(|(((&s, &lambda_hat), &k), &last)| {
                let k = k * self.penalty_scale;
                let Some(near) = grid.nearest(x[s])? else {
                    return Ok((f64::INFINITY, None));
                };
                let (face_index, gap, derivatives) =
                    match self.smooth_gap(contact, x, x[s], near.face, near.projection.xi, last) {
                        Some((f, gap, zeta)) => (f, gap, Derivatives::Smooth(zeta)),
                        None => {
                            let nodes = contact.faces[near.face].map(|n| x[n]);
                            let g = gap_derivatives_at(x[s], &Patch::new(&nodes), near.projection);
                            (near.face, g.gap, Derivatives::Faceted(Box::new(g)))
                        }
                    };
                let force = lambda_hat - k * gap;
                if force <= 0.0 {
                    return Ok((gap, None));
                }
                let flat = |near: &crate::contact::Nearest| {
                    let nodes = contact.faces[near.face].map(|n| x[n]);
                    let g = gap_derivatives_at(x[s], &Patch::new(&nodes), near.projection);
                    (
                        near.face,
                        GapDerivatives::of_face(s, &contact.faces[near.face], g.grad, g.hess),
                    )
                };
                let past_edge = matches!(derivatives, Derivatives::Smooth(z) if lies_past_edge(z));
                let (face_index, route, derivatives) = match derivatives {
                    Derivatives::Faceted(g) => {
                        let d = GapDerivatives::of_face(s, &contact.faces[face_index], g.grad, g.hess);
                        (face_index, GapRoute::Faceted, d)
                    }
                    Derivatives::Smooth(zeta) => match self.patch_derivatives(contact, x, s, face_index, zeta) {
                        Some(d) => (face_index, GapRoute::Smooth, d),
                        None => {
                            let (f, d) = flat(&near);
                            (f, GapRoute::FlatDerivatives, d)
                        }
                    },
                };
                Ok((
                    gap,
                    Some(Closed {
                        face: face_index,
                        past_edge,
                        route,
                        gap,
                        force,
                        derivatives,
                    }),
                ))
            })
            .collect();
        self.pattern_misses = 0;
        for (i, result) in results.into_iter().enumerate() {
            let (gap, closed) = result?;
            self.gaps[i] = gap;
            let (lambda_hat, k) = (self.multipliers[i], contact.penalty[i] * self.penalty_scale);
            match &closed {
                None => *energy -= lambda_hat * lambda_hat / (2.0 * k),
                Some(c) => {
                    *energy += -lambda_hat * c.gap + 0.5 * k * c.gap * c.gap;
                    self.scatter(model, k, c, pattern, grad, matrix);
                }
            }
            self.closed[i] = closed;
        }
        Ok(())
    }

    /// Face, gap and closest point on the smoothed lumen (`smooth::Lumen::closest`),
    /// started from the nearest flat face and its projection `start`, keeping the
    /// `preferred` face (the slave's closed face at the last assembly) near its edges;
    /// None when faceted or when that projection fails.
    fn smooth_gap(
        &self,
        contact: &WallContact,
        x: &[[f64; 3]],
        xs: [f64; 3],
        face: usize,
        start: [f64; 2],
        preferred: Option<usize>,
    ) -> Option<(usize, f64, [f64; 2])> {
        if self.normals.is_empty() {
            return None;
        }
        let margin = if self.frozen {
            FROZEN_OVERSHOOT
        } else {
            STICKY_OVERSHOOT
        };
        let walk = Walk {
            face,
            start,
            preferred,
            margin,
        };
        contact.lumen(&self.normals, x).closest(xs, walk)
    }

    /// The gap derivatives on the smoothed lumen at ζ*: the face's spline patch where
    /// it has one, else its Coons patch; None where the projection's matrix is not
    /// positive definite.
    fn patch_derivatives(
        &self,
        contact: &WallContact,
        x: &[[f64; 3]],
        slave: usize,
        face: usize,
        zeta: [f64; 2],
    ) -> Option<GapDerivatives> {
        if let Some(stencil) = contact.stencil(face) {
            let (_, grad, hess) = spline_gap_derivatives(stencil, x, x[slave], zeta, true)?;
            let nodes = stencil.gap_nodes(slave);
            return Some(GapDerivatives { nodes, grad, hess });
        }
        let corners = contact.faces[face];
        let (nodes, normals) = (corners.map(|n| x[n]), corners.map(|n| self.normals[n]));
        let (_, grad, hess) = smooth_gap_derivatives(contact.edges, x[slave], &nodes, &normals, zeta)?;
        Some(GapDerivatives::of_face(slave, &corners, grad, hess))
    }

    fn scatter(
        &mut self,
        model: &Model,
        k: f64,
        c: &Closed,
        pattern: &LowerPattern,
        grad: &mut [f64],
        matrix: &mut [f64],
    ) {
        let d = &c.derivatives;
        let dim = d.grad.len();
        let dofs: Vec<Option<usize>> = (0..dim)
            .map(|j| model.dofs.equation[3 * d.nodes[j / 3] + j % 3])
            .collect();
        for p in 0..dim {
            let Some(i) = dofs[p] else { continue };
            grad[i] -= c.force * d.grad[p];
            for q in 0..dim {
                let Some(j) = dofs[q] else { continue };
                if i < j {
                    continue;
                }
                let value = k * d.grad[p] * d.grad[q] - c.force * d.hess[p * dim + q];
                match pattern.position(i, j) {
                    Some(pos) => matrix[pos] += value,
                    None => self.pattern_misses += 1,
                }
            }
        }
    }

    /// λ̂ ← max(0, λ̂ − k g) from the last assembly; open slaves out of range get 0.
    pub fn update_multipliers(&mut self, contact: &WallContact) {
        for ((lambda, &g), &k) in self.multipliers.iter_mut().zip(&self.gaps).zip(&contact.penalty) {
            *lambda = if g.is_finite() { (*lambda - k * g).max(0.0) } else { 0.0 };
        }
    }

    /// Make the tangent that of the active contacts held as equality constraints, the
    /// limit the sensitivities need (a converged AL state has g ≈ 0 on its closed set
    /// whatever θ does): penalties × `scale`, and λ̂ = λ + k·scale·g at the gaps of the
    /// last assembly so that the forces stay the solve's `forces`; open slaves (λ = 0)
    /// stay open. The residual is unchanged; the tangent's constraint part is scale × k,
    /// which leaves an error of about k_wall/(scale × k) in the sensitivities.
    pub fn hold_active_set(&mut self, contact: &WallContact, forces: &[f64], scale: f64) {
        self.penalty_scale = scale;
        for (i, lambda) in self.multipliers.iter_mut().enumerate() {
            let g = if self.gaps[i].is_finite() { self.gaps[i] } else { 0.0 };
            *lambda = if forces[i] > 0.0 {
                forces[i] + contact.penalty[i] * scale * g
            } else {
                0.0
            };
        }
    }

    /// Slaves whose force is positive but below `fraction` of the largest: contacts
    /// where strict complementarity nearly fails (the sensitivity is one-sided there).
    pub fn weakly_active(forces: &[f64], fraction: f64) -> usize {
        let largest = forces.iter().cloned().fold(0.0, f64::max);
        forces.iter().filter(|&&f| f > 0.0 && f < fraction * largest).count()
    }

    /// Totals of the last assembly.
    pub fn summary(&self, contact: &WallContact) -> ContactSummary {
        let mut s = ContactSummary::default();
        for (i, c) in self.closed.iter().enumerate() {
            s.max_penetration_mm = s.max_penetration_mm.max(-self.gaps[i]);
            if let Some(c) = c {
                s.force_n += c.force;
                s.area_mm2 += contact.areas[i];
                s.closed_nodes += 1;
            }
        }
        s
    }

    /// The unit gap gradient with respect to each closed slave's position at the last
    /// assembly (the contact normal, into the lumen), None where open.
    pub fn slave_normals(&self) -> Vec<Option<[f64; 3]>> {
        self.closed
            .iter()
            .map(|c| {
                let c = c.as_ref()?;
                let g = [c.derivatives.grad[0], c.derivatives.grad[1], c.derivatives.grad[2]];
                let length = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                (length > 0.0).then(|| g.map(|v| v / length))
            })
            .collect()
    }

    /// Nodal contact forces of the last assembly (N, 0 where open), per slave.
    pub fn forces(&self) -> Vec<f64> {
        self.closed
            .iter()
            .map(|c| c.as_ref().map_or(0.0, |c| c.force))
            .collect()
    }
}

/// What changed between two assemblies' slaves (`ContactTerm::slave_contacts`), for the
/// solver's trace: slaves that closed, opened, changed patch or gap route, and the
/// largest change of a force.
pub fn describe_contact_change(before: &[SlaveContact], after: &[SlaveContact]) -> String {
    let (mut closed, mut opened, mut patch, mut route) = (0, 0, 0, 0);
    let (mut largest, mut at) = (0.0f64, usize::MAX);
    let mut routes = [0usize; 3];
    for (i, (b, a)) in before.iter().zip(after).enumerate() {
        let (fb, fa) = (b.map_or(0.0, |c| c.2), a.map_or(0.0, |c| c.2));
        if (fa - fb).abs() > largest {
            (largest, at) = ((fa - fb).abs(), i);
        }
        match (b, a) {
            (None, Some(_)) => closed += 1,
            (Some(_), None) => opened += 1,
            (Some(b), Some(a)) => {
                patch += usize::from(b.0 != a.0);
                route += usize::from(b.1 != a.1);
            }
            (None, None) => {}
        }
        if let Some(a) = a {
            routes[a.1 as usize] += 1;
        }
    }
    let largest = if at == usize::MAX {
        "no force changed".to_string()
    } else {
        format!("largest force change {largest:.3e} N at slave {at}")
    };
    format!(
        "closed {closed}, opened {opened}, patch changed {patch}, route changed {route}; {largest}; routes smooth/faceted/flat-derivatives {}/{}/{}",
        routes[0], routes[1], routes[2]
    )
}
