//! `prestretch`: the site was stretched axially by λ (`site.prestretch`) before the
//! inflation and its ends are held at that length. The mesh is the in-situ (stretched)
//! tube; its stress-free state is G⁻¹ of it with G = diag(g_t, g_t, λ), g_t the lateral
//! stretch of uniaxial tension at axial stretch λ for the wall's law (lateral stress
//! S_11 = S_22 = 0), so that the meshed state is a homogeneous equilibrium at p = 0 with
//! axial stress only: a uniform stress does no work on the incompatible modes, the
//! lateral surfaces are traction free, and the held ends carry the axial force
//!
//!   N = σ_zz A = (1/det G) λ² S_e,33 A   (A the in-situ cross-section),
//!
//! which for Hencky is τ_zz/J A = E ln λ A / (λ g_t²), with g_t = λ^(−ν) exactly.
//! The wall law is evaluated at C_e = G C G (`material::wall::site_terms`).

use crate::material::wall::{SiteTerms, WallMaterial};
use crate::model::ModelError;

/// g_t with S_11(diag(g_t², g_t², λ²)) = 0 for `law` (its stiffening included), by Newton
/// on t = g_t² from the small-strain guess λ^(−2ν); 1 at λ = 1.
pub fn lateral_stretch(law: &WallMaterial, lambda: f64) -> Result<f64, ModelError> {
    if lambda == 1.0 {
        return Ok(1.0);
    }
    let plain = law.with_terms(SiteTerms {
        prestretch: [1.0, 1.0],
        factor: 1.0,
        ..law.terms()
    });
    let scale = law.youngs_modulus();
    let mut t = lambda.powf(-2.0 * law.poisson_ratio());
    for _ in 0..50 {
        let e = plain
            .energy_grad_hess([t, t, lambda * lambda, 0.0, 0.0, 0.0])
            .map_err(|e| ModelError::Unsupported(format!("site.prestretch = {lambda}: {e}")))?;
        let step = e.grad[0] / (e.hess[0][0] + e.hess[0][1]);
        t -= step;
        if step.abs() < 1e-15 && e.grad[0].abs() < 1e-13 * scale {
            return Ok(t.sqrt());
        }
    }
    Err(ModelError::Unsupported(format!(
        "site.prestretch = {lambda}: no lateral stretch of uniaxial tension found for this wall law"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::wall::WallLaw;

    #[test]
    fn hencky_uniaxial_lateral_stretch_is_lambda_to_minus_nu() {
        let law = WallMaterial::new(WallLaw::Hencky, 0.55, 0.45).unwrap();
        let g = lateral_stretch(&law, 1.1).unwrap();
        assert!((g - 1.1f64.powf(-0.45)).abs() < 1e-10, "{g}");
        // Other laws: the lateral stress vanishes at their own g_t.
        for l in [WallLaw::Svk, WallLaw::NeoHookean] {
            let m = WallMaterial::new(l, 0.55, 0.45).unwrap();
            let g = lateral_stretch(&m, 1.1).unwrap();
            let e = m.energy_grad_hess([g * g, g * g, 1.21, 0.0, 0.0, 0.0]).unwrap();
            assert!(e.grad[0].abs() < 1e-12 && g < 1.0, "{l}: {g} {}", e.grad[0]);
        }
    }
}
