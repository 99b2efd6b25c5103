//! Balloon wall material: compressible Ogden law reduced to a plane-stress
//! membrane, with optional tension-field (wrinkling) relaxation.
//!
//! Units are mm and MPa; every energy here is per unit *reference volume*
//! (multiply by the reference wall thickness for energy per reference area).
//!
//! * [`ogden`]: U(λ1,λ2,λ3) = Σ_i 2μ_i/α_i² (λ̄1^α_i + λ̄2^α_i + λ̄3^α_i − 3)
//!   + Σ_n (J−1)^(2n)/D_n, with λ̄_k = J^(−1/3) λ_k and J = λ1λ2λ3.
//! * [`reduced`]: the two one-parameter problems U(x) that the membrane needs,
//!   x = ln λ3 (plane stress, ∂U/∂λ3 = 0) and x = ln t (uniaxial tension,
//!   λ2 = λ3 = t, ∂U/∂λ2 = 0), solved in f64 and then differentiated by
//!   Newton steps in dual arithmetic (implicit function theorem).
//! * [`spectral`]: Σ_{k=1,2} λ_k^α = f(m+d) + f(m−d), f(x) = x^(α/2), from the
//!   in-plane right Cauchy–Green tensor without ever differentiating √q at
//!   coincident eigenvalues.
//! * [`membrane`]: W(c) with c = (C11, C22, C12), the relaxed law
//!   W = 0 (slack), W_uni(λ1) (wrinkled) or W_ps(c) (taut).
//!
//! Convention for c: the in-plane tensor is symmetric with C21 = C12, and
//! c3 = C12 stands for *both* off-diagonal entries. Hence
//! ∂W/∂c1 = S11/2, ∂W/∂c2 = S22/2 and ∂W/∂c3 = S12 (the full second
//! Piola–Kirchhoff shear component, S = 2 ∂W/∂C). Equivalently, with the
//! Voigt strain e = (E11, E22, 2E12) and E = (C − I)/2, c = (1 + 2e1, 1 + 2e2, e3).

pub mod membrane;
pub mod ogden;
pub mod reduced;
pub mod spectral;
pub mod wall;

#[cfg(test)]
mod tests;

pub use membrane::{MembraneLaw, MembraneOgden, Regime};
pub use ogden::Ogden;

use num_dual::DualNum;

/// Scalar types the material can be evaluated with: `f64` and every num-dual
/// number built on `f64` (num-dual 0.15 spells this `DualNum<Primitive = f64>`).
pub trait DualScalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> DualScalar for T {}

/// Invalid material constants. Messages name the configuration key so that a
/// user can find the offending entry of the input file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    #[error("balloon.ogden.mu must have at least one term")]
    NoTerms,
    #[error("balloon.ogden.mu has {mu} entries but balloon.ogden.alpha has {alpha}; they must be equal")]
    LengthMismatch { mu: usize, alpha: usize },
    #[error("balloon.ogden.d must have at least one entry (D_1 > 0, compressible law)")]
    MissingD,
    #[error("balloon.ogden.d has {d} entries but there are only {terms} Ogden terms")]
    TooManyD { d: usize, terms: usize },
    #[error("balloon.ogden.{name}[{index}] = {value} must be finite")]
    NonFinite {
        name: &'static str,
        index: usize,
        value: f64,
    },
    #[error("balloon.ogden.alpha[{index}] must be non-zero")]
    ZeroAlpha { index: usize },
    #[error("balloon.ogden.d[{index}] = {value} must be >= 0 (0 means the term is absent)")]
    NegativeD { index: usize, value: f64 },
    #[error(
        "balloon.ogden.d[0] = {value} must be > 0: the small-strain bulk modulus is 2/D_1, \
         and higher terms alone give no volumetric stiffness at small strain"
    )]
    NotCompressible { value: f64 },
    #[error("balloon.ogden.mu must sum to a positive initial shear modulus (sum = {sum} MPa)")]
    NonPositiveShear { sum: f64 },
}
