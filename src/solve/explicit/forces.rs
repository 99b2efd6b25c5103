//! Nodal forces of one explicit step: the membrane's internal force ∇Π(x), the enclosed
//! volume V(x) with its gradient ∇V(x) (the fill pressure's force is p ∇V), and the seam
//! for further conservative forces such as penalty contact.
//!
//! Π(x) = Σ_e Π_e (element energies, `element::membrane`), V(x) = Σ_quads V_q + Σ_caps V_t
//! (`constraint::volume`) over the cavity's quads: the balloon's (quad k is membrane
//! element k) or a site's lumen (no membrane elements; the wall's forces are `wall`). The element kernels (gradient only: no tangent is needed) run
//! in parallel into element-owned buffers; the scatter is one serial pass in element
//! order, so a run is reproducible bit for bit.

use crate::constraint::volume::{quad_volume_gradient, triangle_volume_gradient};
use crate::model::Model;
use rayon::prelude::*;

/// A conservative nodal force besides the membrane and the fill, E(x) its potential.
/// Penalty contact is one (`contact`): E = ½ k Σ ⟨−g⟩² over the gaps g.
pub trait NodalForce: Send {
    /// Add −∂E/∂x at positions `x` into `force` (per node); return E (N·mm).
    fn add_force(&mut self, x: &[[f64; 3]], force: &mut [[f64; 3]]) -> f64;
    /// An upper bound of λ_max(M⁻¹ ∂²E/∂x²) (1/s²) for lumped inverse masses `inverse_mass`
    /// (per dof, 0 where held); it enters the stable step.
    fn stiffness_bound(&self, x: &[[f64; 3]], inverse_mass: &[[f64; 3]]) -> f64;
    /// Contact totals and per-slave forces (N) of the last evaluation, if this is contact.
    fn contact(&self) -> Option<(crate::assembly::ContactSummary, &[f64])> {
        None
    }
}

#[derive(Clone, Copy)]
struct ElementWork {
    energy: f64,
    grad: [f64; 12],
    /// The deflated start's stabiliser on the same nodes (zero without one).
    stabiliser_energy: f64,
    stabiliser_grad: [f64; 12],
    volume: f64,
    volume_grad: [f64; 12],
}

/// Element buffers of one model.
pub struct MembraneForces {
    work: Vec<ElementWork>,
}

/// What one evaluation returns besides the two gradients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Membrane energy Π(x), N·mm.
    pub energy: f64,
    /// Enclosed volume V(x), mm³.
    pub volume: f64,
}

impl MembraneForces {
    pub fn new(model: &Model) -> MembraneForces {
        let blank = ElementWork {
            energy: 0.0,
            grad: [0.0; 12],
            stabiliser_energy: 0.0,
            stabiliser_grad: [0.0; 12],
            volume: 0.0,
            volume_grad: [0.0; 12],
        };
        MembraneForces {
            work: vec![blank; model.mesh.quads.len()],
        }
    }

    /// Π, V, ∇Π (into `grad_energy`) and ∇V (into `grad_volume`) at positions `x`, all nodes.
    pub fn evaluate(
        &mut self,
        model: &Model,
        x: &[[f64; 3]],
        grad_energy: &mut [[f64; 3]],
        grad_volume: &mut [[f64; 3]],
    ) -> Evaluation {
        // With a deflated start the law's residual stiffness ε is carried by the
        // stabiliser, referred to the start (model::Stabiliser): (1 − ε) H on the law.
        let stabiliser = model.stabiliser.as_ref();
        let thickness = model.thickness * (1.0 - stabiliser.map_or(0.0, |s| s.fraction));
        let law = &model.law;
        let membranes = &model.elements;
        self.work
            .par_iter_mut()
            .zip(model.mesh.quads.par_iter())
            .enumerate()
            .for_each(|(k, (w, q))| {
                let xe = q.map(|n| x[n]);
                // A lumen cavity has no membrane: its quads carry the volume only.
                if let Some(e) = membranes.get(k) {
                    w.energy = e.energy_grad(&xe, thickness, law, &mut w.grad);
                }
                if let Some(s) = stabiliser {
                    w.stabiliser_energy = s.elements[k].energy_grad(&xe, s.thickness, &s.law, &mut w.stabiliser_grad);
                }
                (w.volume, w.volume_grad) = quad_volume_gradient(&xe);
            });
        grad_energy.fill([0.0; 3]);
        grad_volume.fill([0.0; 3]);
        let mut energy = 0.0;
        let mut volume = 0.0;
        for (w, q) in self.work.iter().zip(&model.mesh.quads) {
            energy += w.energy + w.stabiliser_energy;
            volume += w.volume;
            for (k, &a) in q.iter().enumerate() {
                for i in 0..3 {
                    grad_energy[a][i] += w.grad[3 * k + i] + w.stabiliser_grad[3 * k + i];
                    grad_volume[a][i] += w.volume_grad[3 * k + i];
                }
            }
        }
        for (apex, a, b) in model.mesh.cap_triangles() {
            let (v, g) = triangle_volume_gradient(&[apex, x[a], x[b]]);
            volume += v;
            for i in 0..3 {
                grad_volume[a][i] += g[3 + i];
                grad_volume[b][i] += g[6 + i];
            }
        }
        Evaluation { energy, volume }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::Assembler;
    use crate::problem::Problem;

    /// The explicit force path (gradient kernels, all nodes) and the implicit assembly
    /// (Hessian kernels, free dofs) are two codings of the same sums: equal on the free
    /// dofs to rounding (different operation order in the material law, ~1e-15 relative).
    #[test]
    fn forces_match_the_implicit_assembly() {
        let problem =
            Problem::from_toml("[balloon]\nn_around = 16\nelement_length = 6.0\n", "coarse.toml", &[]).unwrap();
        let model = Model::from_problem(&problem).unwrap();
        // An inflated, non-symmetric state: radial growth varying around and along.
        let x: Vec<[f64; 3]> = model
            .mesh
            .nodes
            .iter()
            .map(|p| {
                let s = 1.0 + 0.05 * (1.0 + 0.3 * p[0].atan2(p[1]).sin()) * (1.0 - (p[2] / 34.05).powi(2));
                [s * p[0], s * p[1], p[2] * (1.0 + 0.01 * s)]
            })
            .collect();
        let n = x.len();
        let (mut ge, mut gv) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        let eval = MembraneForces::new(&model).evaluate(&model, &x, &mut ge, &mut gv);
        let mut assembler = Assembler::new(&model);
        let mut out = assembler.new_output();
        assembler
            .assemble(&model, &x, 0.0, &mut out)
            .expect("a membrane-only model assembles");
        assert!((eval.energy / out.energy - 1.0).abs() < 1e-12);
        assert!((eval.volume / out.volume - 1.0).abs() < 1e-13);
        assert!((eval.volume - model.enclosed_volume(&x)).abs() < 1e-9);
        let fmax = out.grad_energy.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        let vmax = out.grad_volume.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        for (dof, eq) in model.dofs.equation.iter().enumerate() {
            if let Some(i) = eq {
                let (a, c) = (dof / 3, dof % 3);
                assert!((ge[a][c] - out.grad_energy[*i]).abs() < 1e-12 * fmax);
                assert!((gv[a][c] - out.grad_volume[*i]).abs() < 1e-13 * vmax);
            }
        }
    }
}
