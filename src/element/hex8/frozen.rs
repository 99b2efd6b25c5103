//! Condensed forces without the tangent: the modes' condensation frozen between refreshes.
//!
//! The explicit solver needs only the condensed force r*(x) at each step, and the element
//! tangent only when it refreshes its stable-step bound. With the condensation matrices
//! of the last refresh, A = K_αα⁻¹ K_αx and K_αα⁻¹ (frozen), one step from (x_last, α) to
//! x is
//!
//! ```text
//!   α_p = α − A (x − x_last)                      (the linearised relaxed modes at x)
//!   r_x, r_α = ∇_x Π(x, α_p), ∇_α Π(x, α_p)        (gradient only)
//!   r* = r_x − Aᵀ r_α                               (K_xα K_αα⁻¹ = Aᵀ, K symmetric)
//!   α ← α_p − K_αα⁻¹ r_α,   x_last ← x             (one frozen Newton correction)
//! ```
//!
//! With matrices from the current state this is exactly the tangent path's step
//! ([`Hex8::predict_alpha`] with a = K_αα⁻¹ r_α). Frozen, each step is a modified Newton
//! step on r_α = 0: after the matrices drift by D (the strain change since the refresh)
//! a step's prediction misses α* by O(D |Δx|), and the correction contracts the modes'
//! error by ‖I − K_αα,frozen⁻¹ K_αα‖ = O(D), so the error stays O(D |Δx|) instead of
//! accumulating; since Π is stationary in α, r* misses the reduced force by the drift of
//! A times r_α (tests in `tests.rs`: one step's force error O(|Δx|³) from exact
//! matrices; along a path on frozen ones the end error halves when the steps halve).
//! Without modes A = 0, K_αα⁻¹ = 0 and r* = r_x.

use super::kernel::nodal_step;
use super::{Hex8, HexError, HexFull, HexOut, WallMaterial, ALPHA, NODES};
use nalgebra::SMatrix;

/// A = K_αα⁻¹ K_αx and K_αα⁻¹ of one element at its last refresh.
#[derive(Debug, Clone, PartialEq)]
pub struct FrozenModes {
    pub coupling: [[f64; 24]; ALPHA],
    pub inverse: [[f64; ALPHA]; ALPHA],
}

impl Default for FrozenModes {
    fn default() -> Self {
        FrozenModes {
            coupling: [[0.0; 24]; ALPHA],
            inverse: [[0.0; ALPHA]; ALPHA],
        }
    }
}

impl FrozenModes {
    /// α_p = α − A (x − x_last).
    pub fn predict(&self, alpha: &[f64; ALPHA], x_last: &[[f64; 3]; NODES], x: &[[f64; 3]; NODES]) -> [f64; ALPHA] {
        let dx = nodal_step(x_last, x);
        std::array::from_fn(|i| alpha[i] - (0..24).map(|p| self.coupling[i][p] * dx[p]).sum::<f64>())
    }
}

impl Hex8 {
    /// Condensed energy, gradient and tangent at (x, α) into `out` (as
    /// [`Self::energy_grad_hess`]), and the condensation matrices to freeze.
    pub fn energy_grad_hess_frozen(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
        out: &mut HexOut,
    ) -> Result<FrozenModes, HexError> {
        let mut full = HexFull::default();
        self.energy_grad_hess_full(x, alpha, law, &mut full)?;
        self.condense(&full, out)?;
        let mut frozen = FrozenModes::default();
        if !self.formulation.incompatible_modes {
            return Ok(frozen);
        }
        let k_aa = SMatrix::<f64, ALPHA, ALPHA>::from_fn(|i, j| full.hess[24 + i][24 + j]);
        let inverse = k_aa
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()))
            .ok_or(HexError::SingularModes { element: self.element })?;
        frozen.coupling = out.alpha_coupling;
        frozen.inverse = std::array::from_fn(|i| std::array::from_fn(|j| inverse[(i, j)]));
        Ok(frozen)
    }

    /// One step of the module doc from (x_last, α) to x: returns Π(x, α_p) and r*, and
    /// leaves the corrected modes in `alpha`.
    pub fn condensed_grad_frozen(
        &self,
        x: &[[f64; 3]; NODES],
        x_last: &[[f64; 3]; NODES],
        alpha: &mut [f64; ALPHA],
        frozen: &FrozenModes,
        law: &WallMaterial,
    ) -> Result<(f64, [f64; 24]), HexError> {
        let predicted = frozen.predict(alpha, x_last, x);
        let (energy, full) = self.energy_grad_full(x, &predicted, law)?;
        let r_alpha: [f64; ALPHA] = std::array::from_fn(|i| full[24 + i]);
        let grad =
            std::array::from_fn(|p| full[p] - (0..ALPHA).map(|i| frozen.coupling[i][p] * r_alpha[i]).sum::<f64>());
        for i in 0..ALPHA {
            alpha[i] = predicted[i] - (0..ALPHA).map(|j| frozen.inverse[i][j] * r_alpha[j]).sum::<f64>();
        }
        Ok((energy, grad))
    }
}
