//! Site terms on a wall law: strain stiffening, an axial pre-stretch and a modulus
//! factor, composed around the base law W₀ (hencky, svk, neo_hookean) as
//!
//!   W(C) = f/det G · [ W₀(C_e) + β E (tr E_e²)² ],   C_e = G C G,  E_e = (C_e − I)/2,
//!
//! * f = 1 + a s(z): the modulus factor of a stiff band (`site::band`); it scales E, so
//!   the whole energy (every base law is linear in E at fixed ν);
//! * β ≥ 0: strain stiffening (`site.wall.stiffening`). tr E² ≈ ε²(1 + 2ν²) in uniaxial
//!   strain ε, so the tangent modulus grows like E (1 + c β ε²): zero effect at β = 0,
//!   linear in β (differentiable there), convex in C (a square of a convex non-negative
//!   quadratic), and a potential, so the tangent stays symmetric;
//! * G = diag(g_t, g_t, g_z): the map from the stress-free tube to the in-situ (meshed)
//!   one, an axial stretch g_z = λ and the lateral stretch g_t of uniaxial tension
//!   (`site::prestretch`); the energy per in-situ volume carries 1/det G.
//!
//! In the c = (C11, C22, C33, C23, C13, C12) convention, C_e = G C G is the scaling
//! c_e,i = s_i c_i with s = (g_t², g_t², g_z², g_t g_z, g_t g_z, g_t²), so
//!   ∂W/∂c_i = f/det G · s_i ∂W_e/∂c_e,i,   ∂²W/∂c_i∂c_j = f/det G · s_i s_j ∂²W_e/∂c_e,i∂c_e,j.

use super::WallEval;
use num_dual::DualNum;

/// The terms; `IDENTITY` leaves the base law unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SiteTerms {
    /// Modulus factor f (> 0).
    pub factor: f64,
    /// Stiffening β (energy β E (tr E²)², E Young's modulus).
    pub stiffening: f64,
    /// Lateral and axial stretches (g_t, g_z) of the pre-stretch map G.
    pub prestretch: [f64; 2],
}

impl SiteTerms {
    pub const IDENTITY: SiteTerms = SiteTerms {
        factor: 1.0,
        stiffening: 0.0,
        prestretch: [1.0, 1.0],
    };

    pub fn is_identity(&self) -> bool {
        *self == SiteTerms::IDENTITY
    }

    /// The c scaling s of C_e = G C G.
    pub fn scale(&self) -> [f64; 6] {
        let [t, z] = self.prestretch;
        [t * t, t * t, z * z, t * z, t * z, t * t]
    }

    /// f / det G: energy per in-situ volume over energy per stress-free volume, times f.
    pub fn weight(&self) -> f64 {
        let [t, z] = self.prestretch;
        self.factor / (t * t * z)
    }

    /// C_e from C, any scalar.
    pub fn elastic_c<D: DualNum<Primitive = f64> + Copy>(&self, c: [D; 6]) -> [D; 6] {
        let s = self.scale();
        std::array::from_fn(|i| c[i] * s[i])
    }
}

/// tr E² = ¼ Σ_i (c_i − 1)² + ½ Σ_shear c_k² (each shear slot stands for two entries).
pub fn tr_e2<D: DualNum<Primitive = f64> + Copy>(c: [D; 6]) -> D {
    let d = |i: usize| c[i] - 1.0;
    (d(0) * d(0) + d(1) * d(1) + d(2) * d(2)) * 0.25 + (c[3] * c[3] + c[4] * c[4] + c[5] * c[5]) * 0.5
}

/// β E (tr E²)² with its gradient and Hessian in c, added to `out`.
pub fn add_stiffening(beta_e: f64, c: [f64; 6], out: &mut WallEval<6>) {
    if beta_e == 0.0 {
        return;
    }
    let i2 = tr_e2(c);
    let g: [f64; 6] = std::array::from_fn(|i| if i < 3 { 0.5 * (c[i] - 1.0) } else { c[i] });
    out.energy += beta_e * i2 * i2;
    for i in 0..6 {
        out.grad[i] += 2.0 * beta_e * i2 * g[i];
        for j in 0..6 {
            let second = if i == j {
                if i < 3 {
                    0.5
                } else {
                    1.0
                }
            } else {
                0.0
            };
            out.hess[i][j] += 2.0 * beta_e * (g[i] * g[j] + i2 * second);
        }
    }
}

/// W, ∂W/∂c, ∂²W/∂c² of the composed law from the base law's closed form at C_e.
pub fn compose<E>(
    terms: &SiteTerms,
    youngs: f64,
    c: [f64; 6],
    base: impl FnOnce([f64; 6]) -> Result<WallEval<6>, E>,
) -> Result<WallEval<6>, E> {
    let ce = terms.elastic_c(c);
    let mut e = base(ce)?;
    add_stiffening(terms.stiffening * youngs, ce, &mut e);
    let (s, w) = (terms.scale(), terms.weight());
    Ok(WallEval {
        energy: w * e.energy,
        grad: std::array::from_fn(|i| w * s[i] * e.grad[i]),
        hess: std::array::from_fn(|i| std::array::from_fn(|j| w * s[i] * s[j] * e.hess[i][j])),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::wall::{WallLaw, WallMaterial};

    #[test]
    fn composed_closed_form_matches_second_order_duals_for_every_law() {
        let terms = SiteTerms {
            factor: 1.7,
            stiffening: 0.8,
            prestretch: [0.96, 1.08],
        };
        let c = [1.21, 0.93, 1.05, 0.04, -0.03, 0.07];
        for law in WallLaw::ALL {
            let m = WallMaterial::new(law, 0.55, 0.45).unwrap().with_terms(terms);
            let (a, b) = (m.energy_grad_hess(c).unwrap(), m.energy_grad_hess_dual(c).unwrap());
            // The gradient-only path is the same sums without the Hessian's.
            assert_eq!(m.energy_grad(c).unwrap(), (a.energy, a.grad), "{law}");
            // Both are exact to rounding (the duals carry no truncation error).
            let tol = 1e-10 * (1.0 + a.energy.abs());
            assert!((a.energy - b.energy).abs() < tol, "{law}");
            for i in 0..6 {
                assert!((a.grad[i] - b.grad[i]).abs() < tol, "{law} grad {i}");
                for j in 0..6 {
                    assert!((a.hess[i][j] - b.hess[i][j]).abs() < 1e-9, "{law} hess {i}{j}");
                }
            }
        }
    }

    #[test]
    fn stiffening_is_the_quartic_term_and_zero_at_beta_zero() {
        let c = [1.21, 1.0, 1.0, 0.0, 0.0, 0.0]; // uniaxial E11 = 0.105
        let plain = WallMaterial::new(WallLaw::Svk, 0.55, 0.45).unwrap();
        let stiff = plain.with_terms(SiteTerms {
            stiffening: 2.0,
            ..SiteTerms::IDENTITY
        });
        let d = stiff.energy(c).unwrap() - plain.energy(c).unwrap();
        assert!((d - 2.0 * 0.55 * 0.105f64.powi(4)).abs() < 1e-15, "{d}");
        let zero = plain.with_terms(SiteTerms::IDENTITY);
        assert_eq!(zero.energy_grad_hess(c).unwrap(), plain.energy_grad_hess(c).unwrap());
    }
}
