//! Global assembly: the sparsity pattern and each element's scatter map are built once;
//! every Newton iteration recomputes values only.
//!
//! For pressure multiplier p the assembled quantities are
//!   Π(x), ∇Π(x), V(x), ∇V(x), and the lower triangle of K̃ = ∇²Π − p ∇²V,
//! restricted to the free degrees of freedom. Element kernels run in parallel (rayon)
//! into element-owned buffers; the scatter into the global arrays is one serial pass.
//! Wall hexes keep their incompatible-mode state between assemblies and update it once
//! per assembly (`hex8` module doc, solver protocol) unless `set_relax_modes` is on.

use crate::constraint::volume::{quad_volume_derivatives, triangle_volume, triangle_volume_derivatives};
use crate::element::hex8::{HexError, HexOut, ALPHA};
use crate::element::QuadOut;
use crate::model::Model;
use crate::solve::linear::LowerPattern;
use rayon::prelude::*;

mod contact;
mod support;
pub use contact::{contact_candidates, describe_contact_change, ContactSummary, ContactTerm, GapRoute, SlaveContact};

const SKIP: usize = usize::MAX;

/// Per-quad work buffers.
#[derive(Clone)]
struct QuadWork {
    membrane: QuadOut,
    /// The deflated start's stabiliser on the same nodes (zero without one).
    stabiliser: QuadOut,
    volume: f64,
    volume_grad: [f64; 12],
    volume_hess: [[f64; 12]; 12],
}

/// A balloon node that may touch a rigid obstacle: its dofs, the 9 positions of its 3×3
/// block in the matrix values, and its penalty weight (reference area over the mean).
struct ObstacleNode {
    node: usize,
    dofs: [Option<usize>; 3],
    block: [usize; 9],
    weight: f64,
}

/// Global arrays of one assembly (free degrees of freedom only).
#[derive(Debug, Clone)]
pub struct Assembled {
    pub energy: f64,
    pub volume: f64,
    pub grad_energy: Vec<f64>,
    pub grad_volume: Vec<f64>,
    /// Lower-triangle values of ∇²Π − p∇²V in the pattern's order.
    pub matrix: Vec<f64>,
}

/// Sparsity pattern, scatter maps and element buffers of one model.
pub struct Assembler {
    pattern: LowerPattern,
    /// For each quad, 144 positions (row-major over local dofs) into the matrix values.
    quad_maps: Vec<usize>,
    quad_dofs: Vec<[Option<usize>; 12]>,
    /// Cap triangles that touch free dofs, with their local 6×6 maps.
    caps: Vec<([f64; 3], usize, usize)>,
    cap_maps: Vec<usize>,
    cap_dofs: Vec<[Option<usize>; 6]>,
    /// Volume of caps whose ring is held (constant).
    held_cap_volume: f64,
    work: Vec<QuadWork>,
    /// Wall hexes: dofs, 576 scatter positions each, output buffers, and the state of the
    /// incompatible modes: α and the element positions of the last assembly, whose `HexOut`
    /// holds the condensation data a, A for the next update.
    hex_dofs: Vec<[Option<usize>; 24]>,
    hex_maps: Vec<usize>,
    hex_work: Vec<HexOut>,
    hex_alpha: Vec<[f64; ALPHA]>,
    hex_x: Vec<[[f64; 3]; 8]>,
    /// Relax α to convergence at every assembly (exact reduced residual at any x, several
    /// element evaluations) instead of one condensation update (one evaluation).
    relax_modes: bool,
    /// Balloon nodes that can touch a rigid obstacle.
    obstacle_nodes: Vec<ObstacleNode>,
    /// Balloon–wall contact: multipliers, pattern candidates, last results.
    pub contact: Option<ContactTerm>,
    /// Perivascular springs' scatter data (`site::support`).
    support: Option<support::SupportBlocks>,
}

/// Why an assembly failed (the caller rejects that trial state).
#[derive(Debug, thiserror::Error)]
pub enum AssemblyError {
    #[error(transparent)]
    Hex(#[from] HexError),
    #[error("contact: {0}")]
    Contact(#[from] crate::contact::ContactError),
}

/// Tolerance of the local relaxation of the incompatible modes (when `relax_modes` is on),
/// relative to the element size: far below the global Newton tolerance so that the
/// condensed gradient is exact.
const ALPHA_TOL: f64 = 1e-12;

fn local_dofs<const N: usize>(model: &Model, nodes: &[usize]) -> [Option<usize>; N] {
    std::array::from_fn(|k| model.dofs.equation[3 * nodes[k / 3] + k % 3])
}

fn lower_entries(dofs: &[Option<usize>], entries: &mut Vec<(usize, usize)>) {
    for gi in dofs.iter().flatten() {
        for gj in dofs.iter().flatten() {
            if gi >= gj {
                entries.push((*gi, *gj));
            }
        }
    }
}

fn scatter_map(pattern: &LowerPattern, dofs: &[Option<usize>], map: &mut Vec<usize>) {
    for p in dofs {
        for q in dofs {
            map.push(match (p, q) {
                (Some(i), Some(j)) if i >= j => pattern.position(*i, *j).expect("entry in pattern"),
                _ => SKIP,
            });
        }
    }
}

impl Assembler {
    /// Build the pattern and scatter maps of `model`, with contact candidates taken at the
    /// start positions.
    pub fn new(model: &Model) -> Assembler {
        Assembler::at_positions(model, &model.start)
    }

    /// As `new`, with the contact pattern built from the slaves' neighbours at `x`.
    pub fn at_positions(model: &Model, x: &[[f64; 3]]) -> Assembler {
        let contact = model.wall_contact.as_ref().map(|c| {
            // A degenerate lumen face is caught by the mesh checks when the model is built.
            let candidates = contact_candidates(c, x).unwrap_or_else(|_| vec![Vec::new(); c.slaves.len()]);
            ContactTerm::new(c, candidates, x)
        });
        Assembler::with_contact(model, contact)
    }

    /// This assembler with its contact pattern widened to the closed slaves' patches of
    /// the last assembly (`ContactTerm::widen_to_closed`), every other state carried over;
    /// None when nothing was missing.
    pub fn widened(&self, model: &Model) -> Option<Assembler> {
        let mut term = self.contact.clone()?;
        if !term.widen_to_closed() {
            return None;
        }
        let mut assembler = Assembler::with_contact(model, Some(term));
        assembler.take_state(self);
        Some(assembler)
    }

    /// Carry the incompatible modes (α, the positions and update data of their last
    /// evaluation) and the contact multipliers over from `old` (same model).
    pub fn take_state(&mut self, old: &Assembler) {
        self.hex_alpha.clone_from(&old.hex_alpha);
        self.hex_x.clone_from(&old.hex_x);
        self.hex_work.clone_from(&old.hex_work);
        self.relax_modes = old.relax_modes;
        if let (Some(new), Some(old)) = (&mut self.contact, &old.contact) {
            new.multipliers.clone_from(&old.multipliers);
        }
    }

    fn with_contact(model: &Model, contact: Option<ContactTerm>) -> Assembler {
        // Cavity quads carry the volume; where the cavity is the balloon, quad k is also
        // membrane element k (the lumen of a site has no membrane).
        assert!(
            model.elements.is_empty()
                || model.elements.iter().zip(&model.mesh.quads).all(|(e, q)| e.nodes == *q)
                    && model.elements.len() == model.mesh.quads.len(),
            "membrane elements must be the cavity quads, in order"
        );
        let quad_dofs: Vec<[Option<usize>; 12]> = model.mesh.quads.iter().map(|q| local_dofs::<12>(model, q)).collect();
        let mut caps = Vec::new();
        let mut held_cap_volume = 0.0;
        for (apex, a, b) in model.mesh.cap_triangles() {
            let dofs = local_dofs::<6>(model, &[a, b]);
            if dofs.iter().any(Option::is_some) {
                caps.push((apex, a, b));
            } else {
                let x = &model.mesh.nodes;
                held_cap_volume += triangle_volume(&[apex, x[a], x[b]]);
            }
        }
        let cap_dofs: Vec<[Option<usize>; 6]> = caps.iter().map(|&(_, a, b)| local_dofs::<6>(model, &[a, b])).collect();
        let hexes = model.wall.as_ref().map_or(&[][..], |w| &w.hexes[..]);
        let hex_dofs: Vec<[Option<usize>; 24]> = hexes.iter().map(|h| local_dofs::<24>(model, &h.nodes)).collect();
        let mut entries = Vec::new();
        quad_dofs.iter().for_each(|d| lower_entries(d, &mut entries));
        hex_dofs.iter().for_each(|d| lower_entries(d, &mut entries));
        cap_dofs.iter().for_each(|d| lower_entries(d, &mut entries));
        if let (Some(term), Some(c)) = (&contact, &model.wall_contact) {
            term.pattern_entries(model, c, &mut entries);
        }
        let pattern = LowerPattern::from_entries(model.dofs.n_free, entries);
        let mut quad_maps = Vec::with_capacity(144 * quad_dofs.len());
        quad_dofs.iter().for_each(|d| scatter_map(&pattern, d, &mut quad_maps));
        let mut hex_maps = Vec::with_capacity(576 * hex_dofs.len());
        hex_dofs.iter().for_each(|d| scatter_map(&pattern, d, &mut hex_maps));
        let mut obstacle_nodes = Vec::new();
        if model.rigid_cylinder.is_some() {
            let areas = model.nodal_areas();
            let (sum, count) = areas
                .iter()
                .filter(|a| **a > 0.0)
                .fold((0.0, 0), |(s, c), a| (s + a, c + 1));
            let mean = sum / count.max(1) as f64;
            for (n, area) in areas.iter().enumerate().filter(|(_, a)| **a > 0.0) {
                let dofs = local_dofs::<3>(model, &[n]);
                if dofs.iter().any(Option::is_some) {
                    let mut map = Vec::with_capacity(9);
                    scatter_map(&pattern, &dofs, &mut map);
                    obstacle_nodes.push(ObstacleNode {
                        node: n,
                        dofs,
                        block: std::array::from_fn(|k| map[k]),
                        weight: area / mean,
                    });
                }
            }
        }
        let mut cap_maps = Vec::with_capacity(36 * cap_dofs.len());
        cap_dofs.iter().for_each(|d| scatter_map(&pattern, d, &mut cap_maps));
        let blank = QuadWork {
            membrane: QuadOut::default(),
            stabiliser: QuadOut::default(),
            volume: 0.0,
            volume_grad: [0.0; 12],
            volume_hess: [[0.0; 12]; 12],
        };
        Assembler {
            quad_maps,
            quad_dofs,
            caps,
            cap_maps,
            cap_dofs,
            held_cap_volume,
            work: vec![blank; model.mesh.quads.len()],
            hex_work: vec![HexOut::default(); hex_dofs.len()],
            hex_alpha: vec![[0.0; ALPHA]; hex_dofs.len()],
            hex_x: hexes.iter().map(|h| h.nodes.map(|n| model.mesh.nodes[n])).collect(),
            relax_modes: false,
            hex_dofs,
            hex_maps,
            obstacle_nodes,
            support: model
                .support
                .as_ref()
                .map(|s| support::SupportBlocks::new(model, s, &pattern)),
            pattern,
            contact,
        }
    }

    /// Modes update at each assembly: `false` (default) one static-condensation update of α
    /// from the last assembly, α ← α − a − A (x − x_last) (Simo–Rifai; the Newton solver's
    /// protocol, `hex8` module doc), whose residual is the exact reduced gradient only where
    /// α has converged with x; `true` relaxes α to r_α = 0 at every assembly, for callers
    /// that assemble at unrelated states (finite differences in parameters).
    pub fn set_relax_modes(&mut self, on: bool) {
        self.relax_modes = on;
    }

    pub fn pattern(&self) -> &LowerPattern {
        &self.pattern
    }

    /// A zeroed output of the right sizes.
    pub fn new_output(&self) -> Assembled {
        let n = self.pattern.n;
        Assembled {
            energy: 0.0,
            volume: 0.0,
            grad_energy: vec![0.0; n],
            grad_volume: vec![0.0; n],
            matrix: vec![0.0; self.pattern.row_idx.len()],
        }
    }

    /// Assemble everything at positions `x` and multiplier `pressure` into `out`. Fails
    /// when a wall element is inverted (the caller rejects that trial state).
    pub fn assemble(
        &mut self,
        model: &Model,
        x: &[[f64; 3]],
        pressure: f64,
        out: &mut Assembled,
    ) -> Result<(), AssemblyError> {
        let stabilised = 1.0 - model.stabiliser.as_ref().map_or(0.0, |s| s.fraction);
        let law = &model.law;
        let membranes = &model.elements;
        let stabiliser = model.stabiliser.as_ref();
        self.work
            .par_iter_mut()
            .zip(model.mesh.quads.par_iter())
            .enumerate()
            .for_each(|(k, (w, q))| {
                let xe = q.map(|n| x[n]);
                if let Some(e) = membranes.get(k) {
                    e.energy_grad_hess(&xe, stabilised * model.element_thickness(k), law, &mut w.membrane);
                }
                if let Some(s) = stabiliser {
                    s.elements[k].energy_grad_hess(&xe, s.thickness, &s.law, &mut w.stabiliser);
                }
                (w.volume, w.volume_grad, w.volume_hess) = quad_volume_derivatives(&xe);
            });
        if let Some(wall) = &model.wall {
            let relax = self.relax_modes;
            self.hex_work
                .par_iter_mut()
                .zip(self.hex_alpha.par_iter_mut())
                .zip(self.hex_x.par_iter_mut())
                .zip(wall.hexes.par_iter())
                .enumerate()
                .try_for_each(|(k, (((w, alpha), x_last), h))| {
                    let xe = h.nodes.map(|n| x[n]);
                    let material = wall.material_of(k);
                    let mut next = h.predict_alpha(alpha, w, x_last, &xe);
                    // Extrapolated from a wild trial state (a rejected step, a failed
                    // increment) the prediction may be far off or not finite: the relaxed α
                    // is unique, so it is then sought from α = 0 (the protocol's valid start).
                    if relax && h.relax_alpha(&xe, &mut next, material, ALPHA_TOL).is_err() {
                        next = [0.0; ALPHA];
                        h.relax_alpha(&xe, &mut next, material, ALPHA_TOL)?;
                    }
                    // the state (α, x_last, a, A) changes only on a successful evaluation
                    h.energy_grad_hess(&xe, &next, material, w)?;
                    (*alpha, *x_last) = (next, xe);
                    Ok::<(), HexError>(())
                })?;
        }
        out.energy = 0.0;
        out.volume = self.held_cap_volume;
        out.grad_energy.fill(0.0);
        out.grad_volume.fill(0.0);
        out.matrix.fill(0.0);
        for (k, w) in self.work.iter().enumerate() {
            out.energy += w.membrane.energy + w.stabiliser.energy;
            out.volume += w.volume;
            let map = &self.quad_maps[144 * k..144 * (k + 1)];
            for (p, dof) in self.quad_dofs[k].iter().enumerate() {
                let Some(i) = dof else { continue };
                out.grad_energy[*i] += w.membrane.grad[p] + w.stabiliser.grad[p];
                out.grad_volume[*i] += w.volume_grad[p];
                for q in 0..12 {
                    let pos = map[12 * p + q];
                    if pos != SKIP {
                        out.matrix[pos] +=
                            w.membrane.hess[p][q] + w.stabiliser.hess[p][q] - pressure * w.volume_hess[p][q];
                    }
                }
            }
        }
        for (k, w) in self.hex_work.iter().enumerate() {
            out.energy += w.energy;
            let map = &self.hex_maps[576 * k..576 * (k + 1)];
            for (p, dof) in self.hex_dofs[k].iter().enumerate() {
                let Some(i) = dof else { continue };
                out.grad_energy[*i] += w.grad[p];
                for q in 0..24 {
                    let pos = map[24 * p + q];
                    if pos != SKIP {
                        out.matrix[pos] += w.hess[p][q];
                    }
                }
            }
        }
        if let (Some(blocks), Some(s)) = (&self.support, &model.support) {
            blocks.add(model, s, x, out);
        }
        if let Some((cylinder, k)) = &model.rigid_cylinder {
            self.add_obstacle_penalty(cylinder, *k, x, out);
        }
        if let (Some(term), Some(c)) = (&mut self.contact, &model.wall_contact) {
            term.add(
                model,
                c,
                &self.pattern,
                x,
                &mut out.energy,
                &mut out.grad_energy,
                &mut out.matrix,
            )?;
        }
        for (k, &(apex, a, b)) in self.caps.iter().enumerate() {
            let (v, g, h) = triangle_volume_derivatives(&[apex, x[a], x[b]]);
            out.volume += v;
            let map = &self.cap_maps[36 * k..36 * (k + 1)];
            for (p, dof) in self.cap_dofs[k].iter().enumerate() {
                let Some(i) = dof else { continue };
                out.grad_volume[*i] += g[3 + p];
                for q in 0..6 {
                    let pos = map[6 * p + q];
                    if pos != SKIP {
                        out.matrix[pos] -= pressure * h[3 + p][3 + q];
                    }
                }
            }
        }
        Ok(())
    }

    /// Penalty ½ k_i g² on every balloon node that has left the rigid cylinder (g < 0),
    /// k_i = k × (nodal area / mean nodal area) so that a uniform penetration is a uniform
    /// contact pressure: gradient k_i g ∇g, tangent k_i (∇g ∇gᵀ + g ∇²g), positive
    /// semi-definite since ∇²g = −(I − nnᵀ − e_z e_zᵀ)/ρ and g < 0.
    fn add_obstacle_penalty(
        &self,
        cylinder: &crate::contact::RigidCylinder,
        k: f64,
        x: &[[f64; 3]],
        out: &mut Assembled,
    ) {
        for ObstacleNode {
            node,
            dofs,
            block,
            weight,
        } in &self.obstacle_nodes
        {
            if cylinder.gap(x[*node]) >= 0.0 {
                continue;
            }
            let k = k * weight;
            let Ok(g) = cylinder.gap_derivatives(x[*node]) else {
                continue;
            };
            out.energy += 0.5 * k * g.gap * g.gap;
            for (p, dof) in dofs.iter().enumerate() {
                let Some(i) = dof else { continue };
                out.grad_energy[*i] += k * g.gap * g.grad[p];
                for q in 0..3 {
                    let pos = block[3 * p + q];
                    if pos != SKIP {
                        out.matrix[pos] += k * (g.grad[p] * g.grad[q] + g.gap * g.hess[p][q]);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Problem;

    /// Source: `hex8` module doc (solver protocol: for given x the relaxed α solves r_α = 0
    /// and is unique, so any start is valid). Goal: a mode state poisoned by a wild trial
    /// (here set to NaN, as a failed extrapolation leaves it) does not make every later
    /// relaxed assembly fail: the relaxation is retried from α = 0. Set-up: the test-2 tube,
    /// 16 × 8 × 1 hexes, the lumen expanded radially by 3 %, relaxed assembly twice.
    /// Expected: the second assembly succeeds and equals the first to 1e-9 relative (both
    /// are the unique relaxed state, converged to 1e-12 of the element size).
    #[test]
    fn relaxed_modes_recover_from_a_poisoned_state() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
        let sets = ["site.tube.n_around=16", "site.tube.n_along=8", "site.tube.n_radial=1"].map(String::from);
        let problem = Problem::load(&path, &sets).unwrap();
        let model = Model::from_problem(&problem).unwrap();
        let x: Vec<[f64; 3]> = model.start.iter().map(|p| [1.03 * p[0], 1.03 * p[1], p[2]]).collect();
        let mut assembler = Assembler::new(&model);
        assembler.set_relax_modes(true);
        let mut first = assembler.new_output();
        assembler.assemble(&model, &x, 0.0, &mut first).unwrap();
        assert!(
            assembler.hex_alpha.iter().flatten().any(|a| *a != 0.0),
            "the modes are active"
        );
        assembler.hex_alpha.iter_mut().for_each(|a| *a = [f64::NAN; ALPHA]);
        let mut second = assembler.new_output();
        assembler.assemble(&model, &x, 0.0, &mut second).unwrap();
        let size = first.grad_energy.iter().map(|g| g * g).sum::<f64>().sqrt();
        let diff = first
            .grad_energy
            .iter()
            .zip(&second.grad_energy)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(diff <= 1e-9 * size, "{diff} of {size}");
        assert!((first.energy - second.energy).abs() <= 1e-9 * first.energy.abs());
    }

    /// Source: `ContactTerm::widen_to_closed` (the pattern inside an increment only
    /// widens, to the patches the closed slaves met). Goal: a pattern that lacked every
    /// contact coupling, once widened, holds the whole contact tangent. Set-up: coarse
    /// test 3 at its fold, every slave in range closed by a multiplier of 1 N (so that
    /// k∇g∇gᵀ − λ∇²g is present without moving a node); one assembler with no candidates,
    /// one with the ring. Expected: the bare pattern drops entries; the widened one drops
    /// none and its K v equals the ring's for a fixed v to 1e-12 of |K v| (the same
    /// element values summed in another order: rounding only).
    #[test]
    fn a_widened_contact_pattern_holds_the_whole_tangent() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/ptsx405_tube28_coarse.toml");
        let problem = Problem::load(&path, &[]).unwrap();
        let model = Model::from_problem(&problem).unwrap();
        let contact = model.wall_contact.as_ref().expect("test 3 has wall contact");
        let x = model.start.clone();
        let closed_by = |mut term: ContactTerm| {
            term.multipliers.iter_mut().for_each(|l| *l = 1.0);
            term
        };
        let bare = ContactTerm::new(contact, vec![Vec::new(); contact.slaves.len()], &x);
        let mut assembler = Assembler::with_contact(&model, Some(closed_by(bare)));
        let mut out = assembler.new_output();
        assembler.assemble(&model, &x, 0.0, &mut out).unwrap();
        let misses = |a: &Assembler| a.contact.as_ref().unwrap().pattern_misses;
        assert!(
            misses(&assembler) > 0,
            "a pattern without candidates drops the contact entries"
        );
        let mut widened = assembler.widened(&model).expect("the closed patches were missing");
        let mut wide = widened.new_output();
        widened.assemble(&model, &x, 0.0, &mut wide).unwrap();
        assert_eq!(misses(&widened), 0);
        assert!(widened.widened(&model).is_none(), "nothing left to widen");

        let ring = contact_candidates(contact, &x).unwrap();
        let mut reference = Assembler::with_contact(&model, Some(closed_by(ContactTerm::new(contact, ring, &x))));
        let mut full = reference.new_output();
        reference.assemble(&model, &x, 0.0, &mut full).unwrap();
        assert_eq!(misses(&reference), 0);
        let v: Vec<f64> = (0..model.dofs.n_free)
            .map(|i| ((i * 7919) % 101) as f64 / 101.0 - 0.5)
            .collect();
        let product = |a: &Assembler, values: &[f64]| {
            let mut y = vec![0.0; v.len()];
            a.pattern().symmetric_mul(values, &v, &mut y);
            y
        };
        let (kv_wide, kv_full) = (product(&widened, &wide.matrix), product(&reference, &full.matrix));
        let size = kv_full.iter().map(|y| y * y).sum::<f64>().sqrt();
        let diff = kv_wide
            .iter()
            .zip(&kv_full)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(diff <= 1e-12 * size, "|K v| differs by {diff} of {size}");
    }
}
