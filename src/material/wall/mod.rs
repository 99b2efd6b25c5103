//! Vessel-wall laws: isotropic hyperelastic energies per reference volume (MPa) of the
//! right Cauchy–Green tensor C, from Young's modulus E and Poisson's ratio ν,
//!
//!   μ = E/(2(1+ν)),  κ = E/(3(1−2ν)),  λ = κ − 2μ/3 = Eν/((1+ν)(1−2ν)),
//!
//! * [`hencky`] (default): W = μ |dev ln U|² + (κ/2)(ln J)², Kirchhoff stress
//!   τ = 2μ dev ln V + κ ln J I, linear in the logarithmic strain. This stands for the
//!   "linear elastic" wall of a large-deformation Abaqus run, whose hypoelastic update
//!   integrates, for loading with fixed principal axes, to the same expression for the
//!   Cauchy stress σ = τ/J: the two differ by the factor J, within 1 % for the
//!   near-incompressible wall (ν ≥ 0.45) at strains up to ~10 %, and the hypoelastic law
//!   also differs when principal axes rotate (it is not a potential);
//! * [`svk`]: W = (λ/2)(tr E)² + μ tr(E²), E = (C − I)/2;
//! * [`neo_hookean`]: W = (μ/2)(Ī1 − 3) + (κ/2)(ln J)², Ī1 = J^(−2/3) tr C.
//!
//! All three are linear elasticity (E, ν) at small strain.
//!
//! Convention for c = (C11, C22, C33, C23, C13, C12): C is symmetric and each
//! off-diagonal slot stands for *both* entries (C23 = C32 = c4, …). Hence, with
//! S = 2 ∂W/∂C the second Piola–Kirchhoff stress,
//!   ∂W/∂c_i = S_ii/2 (i = 1, 2, 3),  ∂W/∂c4 = S23,  ∂W/∂c5 = S13,  ∂W/∂c6 = S12,
//! and ∂²W/∂c² is the Hessian in these six independent variables (not the fourth-order
//! tensor ∂²W/∂C∂C, which would carry factors ½ on the shear slots). In the Voigt
//! strain e = (E11, E22, E33, 2E23, 2E13, 2E12): c = (1 + 2e1, 1 + 2e2, 1 + 2e3, e4, e5, e6).
//!
//! Mean-dilatation variant (for the hex8 element): the energy is evaluated at
//!   C̃ = (θ/J)^(2/3) C,  J = √det C,  so det C̃ = θ²,
//! as a function of the seven variables (c, θ). For hencky and neo_hookean, whose
//! isochoric part depends on C only through C̄ = J^(−2/3) C = J̃^(−2/3) C̃, this is exactly
//!   W(C̃) = W_iso(C̄) + (κ/2)(ln θ)²;
//! for svk it is just W at C̃ (no split exists).
//!
//! Validity: C must be FᵀF with det C > 0 ([`WallError::NotPositiveDefinite`]); hencky
//! also requires isochoric stretches within about [0.54, 1.86] ([`WallError::HenckyRange`],
//! see [`hencky`] for the truncation bounds). Errors are returned instead of NaN or
//! truncated numbers.

mod closed_form;
pub mod hencky;
pub mod neo_hookean;
pub mod site_terms;
pub mod svk;
pub mod sym;

#[cfg(test)]
mod tests;

use nalgebra::{Const, U1};
use num_dual::{Dual2SVec64, DualNum};
pub use site_terms::SiteTerms;
use std::fmt;
use std::str::FromStr;

/// Which wall law; `site.wall.law` in the problem file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WallLaw {
    #[default]
    Hencky,
    Svk,
    NeoHookean,
}

impl WallLaw {
    pub const ALL: [WallLaw; 3] = [WallLaw::Hencky, WallLaw::Svk, WallLaw::NeoHookean];

    pub fn name(self) -> &'static str {
        match self {
            WallLaw::Hencky => "hencky",
            WallLaw::Svk => "svk",
            WallLaw::NeoHookean => "neo_hookean",
        }
    }
}

impl fmt::Display for WallLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for WallLaw {
    type Err = WallError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        WallLaw::ALL
            .into_iter()
            .find(|law| law.name() == s)
            .ok_or_else(|| WallError::UnknownLaw { name: s.to_string() })
    }
}

/// Invalid wall constants (messages name the configuration key) or a state outside a
/// law's domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WallError {
    #[error("site.wall.E = {value} MPa must be finite and > 0")]
    Modulus { value: f64 },
    #[error(
        "site.wall.nu = {value} must satisfy -1 < nu < 0.5 (the laws are compressible; 0.49 is nearly incompressible)"
    )]
    Poisson { value: f64 },
    #[error("site.wall.law = \"{name}\" is not a wall law; valid: \"hencky\" (default), \"svk\", \"neo_hookean\"")]
    UnknownLaw { name: String },
    #[error("C is not positive definite (det C = {det}); the element is inverted or the state is not finite")]
    NotPositiveDefinite { det: f64 },
    #[error("mean dilatation θ = {theta} must be > 0 (the element volume is inverted)")]
    NonPositiveDilatation { theta: f64 },
    #[error(
        "Hencky strain outside the series' validity range: spectral radius of (C̄−I)(C̄+I)⁻¹ \
         is up to {bound:.4} > 0.55 (an isochoric stretch beyond [0.54, 1.86])"
    )]
    HenckyRange { bound: f64 },
}

/// Energy, gradient and Hessian with respect to N variables.
#[derive(Clone, Debug, PartialEq)]
pub struct WallEval<const N: usize> {
    pub energy: f64,
    pub grad: [f64; N],
    pub hess: [[f64; N]; N],
}

/// A wall law with validated constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallMaterial {
    law: WallLaw,
    e: f64,
    nu: f64,
    mu: f64,
    kappa: f64,
    lambda: f64,
    /// Stiffening, pre-stretch and modulus factor of a site (`site_terms`).
    terms: SiteTerms,
}

impl WallMaterial {
    /// `e` = E (MPa), `nu` = ν; requires E > 0 and −1 < ν < 0.5.
    pub fn new(law: WallLaw, e: f64, nu: f64) -> Result<Self, WallError> {
        if !(e.is_finite() && e > 0.0) {
            return Err(WallError::Modulus { value: e });
        }
        if !(nu > -1.0 && nu < 0.5) {
            return Err(WallError::Poisson { value: nu });
        }
        let mu = e / (2.0 * (1.0 + nu));
        let kappa = e / (3.0 * (1.0 - 2.0 * nu));
        Ok(WallMaterial {
            law,
            e,
            nu,
            mu,
            kappa,
            lambda: kappa - 2.0 * mu / 3.0,
            terms: SiteTerms::IDENTITY,
        })
    }

    /// The same law with site terms (`site_terms`): W = f/det G [W₀(GCG) + β E (tr E²)²].
    /// The mean-dilatation variant takes the factor f only (the model rejects the rest).
    pub fn with_terms(mut self, terms: SiteTerms) -> Self {
        self.terms = terms;
        self
    }

    pub fn terms(&self) -> SiteTerms {
        self.terms
    }

    pub fn law(&self) -> WallLaw {
        self.law
    }
    pub fn youngs_modulus(&self) -> f64 {
        self.e
    }
    pub fn poisson_ratio(&self) -> f64 {
        self.nu
    }
    pub fn shear_modulus(&self) -> f64 {
        self.mu
    }
    pub fn bulk_modulus(&self) -> f64 {
        self.kappa
    }
    pub fn lame_lambda(&self) -> f64 {
        self.lambda
    }

    /// W(c) for any scalar (f64 or a num-dual number), site terms included.
    pub fn energy<D: DualNum<Primitive = f64> + Copy>(&self, c: [D; 6]) -> Result<D, WallError> {
        if self.terms.is_identity() {
            return self.base_energy(c);
        }
        let ce = self.terms.elastic_c(c);
        let i2 = site_terms::tr_e2(ce);
        Ok((self.base_energy(ce)? + i2 * i2 * (self.terms.stiffening * self.e)) * self.terms.weight())
    }

    /// W₀(c) of the base law alone.
    fn base_energy<D: DualNum<Primitive = f64> + Copy>(&self, c: [D; 6]) -> Result<D, WallError> {
        let det = positive_det(c)?;
        let ln_j = det.ln() * 0.5;
        match self.law {
            WallLaw::Hencky => Ok(hencky::isochoric(self.mu, c, det)? + self.volumetric(ln_j)),
            WallLaw::NeoHookean => Ok(neo_hookean::isochoric(self.mu, c, det) + self.volumetric(ln_j)),
            WallLaw::Svk => Ok(svk::energy(self.lambda, self.mu, c)),
        }
    }

    /// W(C̃), C̃ = (θ²/det C)^(1/3) C: the mean-dilatation energy as a function of (c, θ).
    ///
    /// hencky and neo_hookean use the split W_iso(C̄) + (κ/2)(ln θ)², which is W(C̃)
    /// exactly (module doc) and makes ∂²W/∂c∂θ exactly zero; svk evaluates W(C̃).
    pub fn energy_dilated<D: DualNum<Primitive = f64> + Copy>(&self, c: [D; 6], theta: D) -> Result<D, WallError> {
        let det = positive_det(c)?;
        let ln_theta = positive_ln(theta)?;
        let w = match self.law {
            WallLaw::Hencky => hencky::isochoric(self.mu, c, det)? + self.volumetric(ln_theta),
            WallLaw::NeoHookean => neo_hookean::isochoric(self.mu, c, det) + self.volumetric(ln_theta),
            WallLaw::Svk => svk::energy(self.lambda, self.mu, modified(c, det, theta)),
        };
        Ok(w * self.terms.factor)
    }

    /// W(C̃) evaluated literally for every law: the reference that
    /// [`Self::energy_dilated`] is tested against.
    pub fn energy_modified<D: DualNum<Primitive = f64> + Copy>(&self, c: [D; 6], theta: D) -> Result<D, WallError> {
        let det = positive_det(c)?;
        positive_ln(theta)?;
        Ok(self.base_energy(modified(c, det, theta))? * self.terms.factor)
    }

    /// (κ/2)(ln J)² from ln J.
    fn volumetric<D: DualNum<Primitive = f64> + Copy>(&self, ln_j: D) -> D {
        ln_j * ln_j * (0.5 * self.kappa)
    }

    /// W, ∂W/∂c, ∂²W/∂c² (convention in the module doc), by the closed forms of
    /// `closed_form` (the hex8 wall's hot path).
    pub fn energy_grad_hess(&self, c: [f64; 6]) -> Result<WallEval<6>, WallError> {
        if self.terms.is_identity() {
            return self.closed_form(c, true);
        }
        site_terms::compose(&self.terms, self.e, c, |ce| self.closed_form(ce, true))
    }

    /// W and ∂W/∂c without the Hessian (the same closed forms, the same sums).
    pub fn energy_grad(&self, c: [f64; 6]) -> Result<(f64, [f64; 6]), WallError> {
        let e = if self.terms.is_identity() {
            self.closed_form(c, false)?
        } else {
            site_terms::compose(&self.terms, self.e, c, |ce| self.closed_form(ce, false))?
        };
        Ok((e.energy, e.grad))
    }

    /// The same by second-order duals through [`Self::energy`]: the reference that the
    /// closed forms are tested against.
    pub fn energy_grad_hess_dual(&self, c: [f64; 6]) -> Result<WallEval<6>, WallError> {
        evaluate(c, |x| self.energy(x))
    }

    /// W(C̃(c, θ)) with gradient and Hessian over (c1..c6, θ).
    pub fn energy_grad_hess_dilated(&self, c: [f64; 6], theta: f64) -> Result<WallEval<7>, WallError> {
        let x = [c[0], c[1], c[2], c[3], c[4], c[5], theta];
        evaluate(x, |v| self.energy_dilated([v[0], v[1], v[2], v[3], v[4], v[5]], v[6]))
    }
}

/// det C, which must be > 0; the test also rejects NaN, so that no law sees a non-finite state.
fn positive_det<D: DualNum<Primitive = f64> + Copy>(c: [D; 6]) -> Result<D, WallError> {
    let det = sym::det(c);
    if det.re() > 0.0 {
        Ok(det)
    } else {
        Err(WallError::NotPositiveDefinite { det: det.re() })
    }
}

fn positive_ln<D: DualNum<Primitive = f64> + Copy>(theta: D) -> Result<D, WallError> {
    if theta.re() > 0.0 {
        Ok(theta.ln())
    } else {
        Err(WallError::NonPositiveDilatation { theta: theta.re() })
    }
}

/// C̃ = (θ²/det C)^(1/3) C.
fn modified<D: DualNum<Primitive = f64> + Copy>(c: [D; 6], det: D, theta: D) -> [D; 6] {
    let scale = (theta * theta / det).cbrt();
    c.map(|v| v * scale)
}

/// S = 2 ∂W/∂C in the c order from the gradient ∂W/∂c (module doc convention).
pub fn second_piola(grad: &[f64]) -> [f64; 6] {
    [2.0 * grad[0], 2.0 * grad[1], 2.0 * grad[2], grad[3], grad[4], grad[5]]
}

fn evaluate<const N: usize>(
    x: [f64; N],
    f: impl FnOnce([Dual2SVec64<N>; N]) -> Result<Dual2SVec64<N>, WallError>,
) -> Result<WallEval<N>, WallError> {
    let vars = std::array::from_fn(|i| Dual2SVec64::<N>::from_re(x[i]).derivative(i));
    let w = f(vars)?;
    let g = w.v1.unwrap_generic(U1, Const::<N>);
    let h = w.v2.unwrap_generic(Const::<N>, Const::<N>);
    Ok(WallEval {
        energy: w.re,
        grad: std::array::from_fn(|i| g[i]),
        hess: std::array::from_fn(|i| std::array::from_fn(|j| h[(i, j)])),
    })
}
