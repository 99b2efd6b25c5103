//! The site's hex8 wall in explicit dynamics: internal forces and the wall's stable step.
//!
//! Forces: the condensed element gradient of the existing hex8 kernel,
//!
//! ```text
//!   r*_e(x) = r_x(x, α) − K_xα K_αα⁻¹ r_α(x, α),     Π_wall = Σ_e Π_e(x, α_e),
//! ```
//!
//! with the incompatible modes α_e (massless, element-internal) carried from step to step
//! by one static-condensation update α ← α − a − A (x − x_last) from the last evaluation
//! (`Hex8::predict_alpha`, the Newton solver's protocol). A time step moves x by a tiny
//! fraction of an element, so the update is a Newton step from an α that was converged
//! for the previous x: r_α after it is second order in the step, and r* is the reduced
//! (mode-free) internal force to that order. No gradient-only hex path exists, so each
//! step evaluates the element tangent too; that tangent is what the step bound needs.
//!
//! Stable step, by the element eigenvalue theorem: with the lumped masses m_h/8 per node,
//! λ_max(M⁻¹K) ≤ max_h λ_max(K*_h)/(m_h/8) over the free dofs of each hex, K*_h the
//! condensed tangent at the current positions (the global condensed tangent is the sum of
//! the element ones, since the modes are element-internal). Hencky's law softens in
//! tension, so the bound is largest near the start; it is refreshed with the others.

use crate::element::hex8::{HexError, HexOut, ALPHA};
use crate::model::{Model, Wall};
use nalgebra::SMatrix;
use rayon::prelude::*;

/// Per-hex state: modes, positions of the last evaluation and its output.
pub struct WallForces {
    alpha: Vec<[f64; ALPHA]>,
    x_last: Vec<[[f64; 3]; 8]>,
    out: Vec<HexOut>,
}

impl WallForces {
    /// Modes at zero, the reference positions as the last evaluation.
    pub fn new(wall: &Wall, reference: &[[f64; 3]]) -> WallForces {
        WallForces {
            alpha: vec![[0.0; ALPHA]; wall.hexes.len()],
            x_last: wall.hexes.iter().map(|h| h.nodes.map(|n| reference[n])).collect(),
            out: vec![HexOut::default(); wall.hexes.len()],
        }
    }

    /// Π_wall at `x`; adds ∇Π_wall (condensed) into `grad` (per node). Fails on an
    /// inverted element.
    pub fn evaluate(&mut self, wall: &Wall, x: &[[f64; 3]], grad: &mut [[f64; 3]]) -> Result<f64, HexError> {
        let law = &wall.material;
        self.out
            .par_iter_mut()
            .zip(self.alpha.par_iter_mut())
            .zip(self.x_last.par_iter_mut())
            .zip(wall.hexes.par_iter())
            .try_for_each(|(((out, alpha), x_last), h)| {
                let xe = h.nodes.map(|n| x[n]);
                let next = h.predict_alpha(alpha, out, x_last, &xe);
                h.energy_grad_hess(&xe, &next, law, out)?;
                (*alpha, *x_last) = (next, xe);
                Ok::<(), HexError>(())
            })?;
        let mut energy = 0.0;
        for (out, h) in self.out.iter().zip(&wall.hexes) {
            energy += out.energy;
            for (k, &a) in h.nodes.iter().enumerate() {
                for i in 0..3 {
                    grad[a][i] += out.grad[3 * k + i];
                }
            }
        }
        Ok(energy)
    }

    /// max_h λ_max(K*_h)/(m_h/8) (1/s²) from the tangents of the last evaluation, for hex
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
