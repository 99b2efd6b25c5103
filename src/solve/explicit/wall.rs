//! The site's hex8 wall in explicit dynamics: internal forces and the wall's stable step.
//!
//! Forces: the condensed element gradient of the hex8 kernel,
//!
//! ```text
//!   r*_e(x) = r_x(x, α) − K_xα K_αα⁻¹ r_α(x, α),     Π_wall = Σ_e Π_e(x, α_e),
//! ```
//!
//! with the incompatible modes α_e (massless, element-internal) carried from step to step
//! by one static-condensation update per evaluation. By default the step evaluates the
//! gradient only and condenses with A = K_αα⁻¹ K_αx and K_αα⁻¹ frozen at the last
//! refresh of the stable-step bound (`hex8::frozen`: α_p = α − A Δx, r* = r_x − Aᵀ r_α,
//! α ← α_p − K_αα⁻¹ r_α); a refresh evaluates the element tangents, which the bound
//! needs, and refreezes. A time step moves x by a tiny fraction of an element, so r_α
//! stays second order in the step and r* is the reduced (mode-free) internal force to
//! that order. `explicit.wall_tangent = true` evaluates the tangent at every step instead
//! (the matrices are then always current: the Newton solver's protocol), for comparison.
//!
//! Stable step, by the element eigenvalue theorem: with the lumped masses m_h/8 per node,
//! λ_max(M⁻¹K) ≤ max_h λ_max(K*_h)/(m_h/8) over the free dofs of each hex, K*_h the
//! condensed tangent at the refresh's positions (the global condensed tangent is the sum
//! of the element ones, since the modes are element-internal). Hencky's law softens in
//! tension, so the bound is largest near the start; it is refreshed with the others.

use crate::element::hex8::{FrozenModes, HexError, HexOut, ALPHA};
use crate::model::{Model, Wall};
use nalgebra::SMatrix;
use rayon::prelude::*;

/// Per-hex state: modes (corrected at the last evaluation), positions of the last
/// evaluation, the frozen condensation, and the last refresh's output (its tangent).
pub struct WallForces {
    alpha: Vec<[f64; ALPHA]>,
    x_last: Vec<[[f64; 3]; 8]>,
    frozen: Vec<FrozenModes>,
    out: Vec<HexOut>,
    /// Each element's energy and condensed gradient at the last evaluation.
    element_grads: Vec<(f64, [f64; 24])>,
    /// The tangent at every evaluation (`explicit.wall_tangent`).
    tangent_every_step: bool,
    /// No tangent evaluated yet: the first evaluation takes it.
    unfrozen: bool,
}

impl WallForces {
    /// Modes at zero, the reference positions as the last evaluation.
    pub fn new(wall: &Wall, reference: &[[f64; 3]], tangent_every_step: bool) -> WallForces {
        WallForces {
            alpha: vec![[0.0; ALPHA]; wall.hexes.len()],
            x_last: wall.hexes.iter().map(|h| h.nodes.map(|n| reference[n])).collect(),
            frozen: vec![FrozenModes::default(); wall.hexes.len()],
            out: vec![HexOut::default(); wall.hexes.len()],
            element_grads: vec![(0.0, [0.0; 24]); wall.hexes.len()],
            tangent_every_step,
            unfrozen: true,
        }
    }

    /// Π_wall at `x`; adds ∇Π_wall (condensed) into `grad` (per node). Fails on an
    /// inverted element.
    pub fn evaluate(&mut self, wall: &Wall, x: &[[f64; 3]], grad: &mut [[f64; 3]]) -> Result<f64, HexError> {
        let law = &wall.material;
        let with_tangent = self.tangent_every_step || self.unfrozen;
        self.unfrozen = false;
        self.element_grads
            .par_iter_mut()
            .zip(self.out.par_iter_mut())
            .zip(self.frozen.par_iter_mut())
            .zip(self.alpha.par_iter_mut())
            .zip(self.x_last.par_iter_mut())
            .zip(wall.hexes.par_iter())
            .try_for_each(|(((((slot, out), frozen), alpha), x_last), h)| {
                let xe = h.nodes.map(|n| x[n]);
                *slot = if with_tangent {
                    let predicted = frozen.predict(alpha, x_last, &xe);
                    *frozen = h.energy_grad_hess_frozen(&xe, &predicted, law, out)?;
                    *alpha = std::array::from_fn(|i| predicted[i] - out.alpha_residual[i]);
                    (out.energy, out.grad)
                } else {
                    h.condensed_grad_frozen(&xe, x_last, alpha, frozen, law)?
                };
                *x_last = xe;
                Ok::<(), HexError>(())
            })?;
        let mut energy = 0.0;
        for ((e, g), h) in self.element_grads.iter().zip(&wall.hexes) {
            energy += e;
            for (k, &a) in h.nodes.iter().enumerate() {
                for i in 0..3 {
                    grad[a][i] += g[3 * k + i];
                }
            }
        }
        Ok(energy)
    }

    /// Evaluate the tangents at `x` (the last evaluation's positions) and refreeze the
    /// condensation; the modes and forces stay as they are. Before a stable-step bound.
    pub fn refresh(&mut self, wall: &Wall, x: &[[f64; 3]]) -> Result<(), HexError> {
        if self.tangent_every_step {
            return Ok(());
        }
        let law = &wall.material;
        self.out
            .par_iter_mut()
            .zip(self.frozen.par_iter_mut())
            .zip(self.alpha.par_iter())
            .zip(wall.hexes.par_iter())
            .try_for_each(|(((out, frozen), alpha), h)| {
                let xe = h.nodes.map(|n| x[n]);
                *frozen = h.energy_grad_hess_frozen(&xe, alpha, law, out)?;
                Ok(())
            })
    }

    /// max_h λ_max(K*_h)/(m_h/8) (1/s²) from the tangents of the last refresh, for hex
    /// masses `hex_mass`; held dofs removed.
    pub fn stiffness_bound(&self, model: &Model, wall: &Wall, hex_mass: &[f64]) -> f64 {
        self.out
            .par_iter()
            .zip(wall.hexes.par_iter())
            .zip(hex_mass.par_iter())
            .map(|((out, h), m)| {
                let free: [bool; 24] =
                    std::array::from_fn(|k| model.dofs.equation[3 * h.nodes[k / 3] + k % 3].is_some());
                hex_bound(&out.hess, &free, 0.125 * m)
            })
            .reduce(|| 0.0, f64::max)
    }
}

/// λ_max of K/m on the free block of a 24 × 24 element tangent (equal nodal masses m).
pub fn hex_bound(hess: &[[f64; 24]; 24], free: &[bool; 24], node_mass: f64) -> f64 {
    let a = SMatrix::<f64, 24, 24>::from_fn(|i, j| {
        if free[i] && free[j] {
            hess[i][j] / node_mass
        } else {
            0.0
        }
    });
    a.symmetric_eigenvalues().max().max(0.0)
}

/// Textbook wall step min_h L_h / c_p (s): L_h the shortest edge of hex h (reference),
/// c_p = √((λ + 2μ)/ρ) the dilatational wave speed of the wall's small-strain moduli.
pub fn wall_wave_step(wall: &Wall, reference: &[[f64; 3]], mass_scale: f64) -> f64 {
    let m = &wall.material;
    let c = ((m.lame_lambda() + 2.0 * m.shear_modulus()) / (mass_scale * wall.density)).sqrt();
    let l_min = wall
        .hexes
        .iter()
        .flat_map(|h| {
            crate::mesh::solid::hex::EDGES.iter().map(move |&[a, b]| {
                let (p, q) = (reference[h.nodes[a]], reference[h.nodes[b]]);
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
            })
        })
        .fold(f64::INFINITY, f64::min);
    l_min / c
}
