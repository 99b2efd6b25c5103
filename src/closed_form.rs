//! Closed-form membrane solutions used by the verification tests (derivations in
//! `notes/verification.md`). W(λ1, λ2) is the plane-stress energy per reference volume
//! and W_1 = ∂W/∂λ1, the nominal (first Piola–Kirchhoff) membrane stress per thickness.
//!
//! - Sphere of reference radius R, thickness H, equibiaxial stretch λ:
//!   Π = 4πR²H W(λ,λ), V = (4/3)πR³λ³, p = dΠ/dV = 2 H W_1(λ,λ) / (R λ²).
//! - Cylinder of reference radius R, hoop stretch λ, axial stretch λz, ends held
//!   axially: per unit reference length Π = 2πR H W(λ,λz), V = πR²λ²λz,
//!   p = ∂Π/∂V at fixed λz = H W_1(λ,λz) / (R λ λz).
//!   A prism on a regular N-gon (the revolved mesh) has the same form with R replaced
//!   by the apothem R cos(π/N): perimeter/(2 × area) = 1/(R cos(π/N)).

use crate::material::Ogden;
use num_dual::{first_derivative, Dual64};

/// W_1(λ1, λ2) = ∂W_ps/∂λ1 (MPa).
pub fn nominal_stress(law: &Ogden, l1: f64, l2: f64) -> f64 {
    let (_, d) = first_derivative(|l: Dual64| law.plane_stress_principal(l, Dual64::from(l2)), l1);
    d
}

/// Pressure (MPa) in a sphere of radius `radius` at equibiaxial stretch `stretch`.
pub fn sphere_pressure(law: &Ogden, thickness: f64, radius: f64, stretch: f64) -> f64 {
    2.0 * thickness * nominal_stress(law, stretch, stretch) / (radius * stretch * stretch)
}

/// Pressure (MPa) in a long cylinder at hoop stretch `hoop` and axial stretch `axial`.
pub fn cylinder_pressure(law: &Ogden, thickness: f64, radius: f64, hoop: f64, axial: f64) -> f64 {
    thickness * nominal_stress(law, hoop, axial) / (radius * hoop * axial)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_strain_sphere_follows_laplace() {
        // Laplace with linear plane-stress elasticity: p = 2 H σ / R with
        // σ = E/(1−ν) ε at equibiaxial strain ε; second order in ε is neglected, so at
        // ε = 1e-5 the relative difference is of order 1e-5.
        let law = Ogden::ptsx405();
        let (e, nu) = (law.youngs_modulus(), law.poisson_ratio());
        let eps = 1e-5;
        let p = sphere_pressure(&law, 0.05, 20.0, 1.0 + eps);
        let laplace = 2.0 * 0.05 * e / (1.0 - nu) * eps / 20.0;
        assert!((p / laplace - 1.0).abs() < 1e-4, "{p} vs {laplace}");
    }
}
