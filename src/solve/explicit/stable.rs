//! The stable time step of central differences on the lumped-mass membrane with its fill.
//!
//! Central differences are stable for Δt ≤ 2/ω_max, ω_max² the largest eigenvalue of
//! M⁻¹K (K the tangent of all forces). Two bounds of it are computed and combined:
//!
//! * Membrane, by the element eigenvalue theorem: with M = Σ_e M_e and K = Σ_e K_e
//!   (element masses and tangents), λ_max(M⁻¹K) ≤ max_e λ_max(M_e⁻¹K_e). K_e is the
//!   element tangent of the *unrelaxed* plane-stress law at the current positions, with
//!   held dofs removed: the relaxed law is softer where wrinkled or slack (at the
//!   stress-free start it keeps only the residual fraction ε of the stiffness), so a step
//!   from its tangent would become unstable the moment the wall goes taut.
//! * Fill: λ_fill = (K_f/V) Σ_i (∂V/∂x_i)²/m_i, the exact eigenvalue of the rank-one fill
//!   stiffness (`cavity`).
//!
//! For symmetric positive semi-definite parts λ_max(A + B) ≤ λ_max(A) + λ_max(B) (in the
//! M-inner product), so Δt = c · 2/√(λ_membrane + λ_fill + λ_other) with Courant factor
//! c < 1 is stable; the larger of the two eigenvalues names the limit.
//!
//! For comparison, the textbook estimate Δt ≈ L_min/c_d with the plane-stress
//! dilatational wave speed c_d = √(E/(ρ(1 − ν²))) and L_min the shortest edge that has a
//! free node ([`wave_speed_step`]). For a bar of lumped two-node elements it is exactly
//! 2/ω_max; for a square membrane quad the uniform dilatation is faster by √(1 + ν)
//! (ω² = 4E/(ρL²(1 − ν)), tested), so the estimate is 18 % optimistic there, while on
//! elements with held nodes or high aspect ratio it can be pessimistic. The element bound
//! is the one used; both are reported.

use crate::element::{MembraneQuad, QuadOut};
use crate::material::MembraneOgden;
use crate::model::Model;
use nalgebra::SMatrix;

/// λ_max(M_e⁻¹ K_e) (1/s²) of one element: `masses` are the element's share at its four
/// nodes (m_e/4 each), `free` marks its 12 dofs that move.
pub fn element_bound(
    quad: &MembraneQuad,
    x: &[[f64; 3]; 4],
    thickness: f64,
    law: &MembraneOgden,
    node_mass: f64,
    free: &[bool; 12],
    out: &mut QuadOut,
) -> f64 {
    quad.energy_grad_hess(x, thickness, law, out);
    // M^{-1/2} K M^{-1/2} with equal masses is K/m on the free block.
    let a = SMatrix::<f64, 12, 12>::from_fn(|i, j| {
        if free[i] && free[j] {
            out.hess[i][j] / node_mass
        } else {
            0.0
        }
    });
    a.symmetric_eigenvalues().max().max(0.0)
}

/// The unrelaxed plane-stress law of `model` (the stiffest branch of its relaxed law).
pub fn stiffest_law(model: &Model) -> MembraneOgden {
    MembraneOgden {
        ogden: model.law.ogden.clone(),
        relaxed: false,
        compression_stiffness: 0.0,
    }
}

/// Element bounds λ_e (1/s²) at positions `x` for element masses `element_mass`.
pub fn element_bounds(model: &Model, x: &[[f64; 3]], element_mass: &[f64]) -> Vec<f64> {
    use rayon::prelude::*;
    let law = stiffest_law(model);
    model
        .elements
        .par_iter()
        .zip(element_mass.par_iter())
        .map_init(QuadOut::default, |out, (e, m)| {
            let free: [bool; 12] = std::array::from_fn(|k| model.dofs.equation[3 * e.nodes[k / 3] + k % 3].is_some());
            element_bound(e, &e.nodes.map(|n| x[n]), model.thickness, &law, 0.25 * m, &free, out)
        })
        .collect()
}

/// Stable step 2/√λ (s) of an eigenvalue bound λ (1/s²); infinite for λ = 0.
pub fn step_of(lambda: f64) -> f64 {
    if lambda > 0.0 {
        2.0 / lambda.sqrt()
    } else {
        f64::INFINITY
    }
}

/// Textbook estimate L_min / c_d (s) with the small-strain moduli of the law and the
/// density × `mass_scale`.
pub fn wave_speed_step(model: &Model, mass_scale: f64) -> f64 {
    let mu = model.law.ogden.initial_shear_modulus();
    let nu = model.law.ogden.poisson_ratio();
    let e = 2.0 * mu * (1.0 + nu);
    let c = (e / (mass_scale * model.density * (1.0 - nu * nu))).sqrt();
    let x = &model.mesh.nodes;
    let free = |a: usize| (0..3).any(|i| model.dofs.equation[3 * a + i].is_some());
    let l_min = model
        .edges
        .iter()
        .filter(|[a, b]| free(*a) || free(*b))
        .map(|&[a, b]| {
            let d = [x[a][0] - x[b][0], x[a][1] - x[b][1], x[a][2] - x[b][2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .fold(f64::INFINITY, f64::min);
    l_min / c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Ogden;

    /// A square element of side L with lumped masses: its largest eigenvalue in closed
    /// form, its scaling with ρ and L, and held dofs removed.
    #[test]
    fn element_bound_scales_with_modulus_density_and_size() {
        let law = MembraneOgden {
            ogden: Ogden::ptsx405(),
            relaxed: false,
            compression_stiffness: 0.0,
        };
        let bound = |side: f64, rho: f64| {
            let nodes = [[0.0, 0.0, 0.0], [side, 0.0, 0.0], [side, side, 0.0], [0.0, side, 0.0]];
            let quad = MembraneQuad::new(0, [0, 1, 2, 3], &nodes).unwrap();
            let m = rho * 0.04 * side * side / 4.0;
            element_bound(&quad, &nodes, 0.04, &law, m, &[true; 12], &mut QuadOut::default())
        };
        let l1 = bound(1.0, 1.1e-9);
        // λ ∝ (stiffness ∝ H, size-independent in 2-D) / (mass ∝ ρ H L²): L² and ρ exactly,
        // to the rounding of a 12×12 eigenvalue solve (1e-13).
        assert!((bound(2.0, 1.1e-9) * 4.0 / l1 - 1.0).abs() < 1e-12);
        assert!((bound(1.0, 2.2e-9) * 2.0 / l1 - 1.0).abs() < 1e-12);
        let e = 2.0 * law.ogden.initial_shear_modulus() * (1.0 + law.ogden.poisson_ratio());
        let nu = law.ogden.poisson_ratio();
        let wave = (2.0 / 1.0) * (e / (1.1e-9 * (1.0 - nu * nu))).sqrt();
        // The square's highest mode is its uniform dilatation u = ε X (corners along the
        // diagonals): energy H L² E ε²/(1 − ν), mass form Σ m|u|² = ρ H L⁴ ε²/2, so
        // ω² = 4E/(ρ L² (1 − ν)) = (2 c_d/L)² (1 + ν): faster than the bar's 2c/L by
        // √(1 + ν) = 1.18. The tangent at C = I is the plane-stress Hooke tangent of the
        // law's small-strain E and ν to rounding, so this holds to ~1e-12.
        let ratio = l1.sqrt() / wave;
        assert!(
            (ratio * ratio / (1.0 + nu) - 1.0).abs() < 1e-9,
            "ω_max L / 2c_d = {ratio}"
        );
        // Held dofs: an element with three corners held moves only through the fourth.
        let nodes = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let quad = MembraneQuad::new(0, [0, 1, 2, 3], &nodes).unwrap();
        let mut free = [false; 12];
        free[6..9].fill(true);
        let m = 1.1e-9 * 0.04 / 4.0;
        let one = element_bound(&quad, &nodes, 0.04, &law, m, &free, &mut QuadOut::default());
        assert!(one > 0.0 && one < l1);
    }
}
