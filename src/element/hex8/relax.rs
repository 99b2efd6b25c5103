//! Relaxation of the incompatible modes at fixed nodes: Newton on r_α(x, α) = 0 with the
//! mode block alone.
//!
//! Only the 9 mode unknowns enter (module doc of `hex8`, chain rule, with A, B over the
//! three modes):
//!
//! ```text
//!   r_α,Ai = Σ_g s_g Σ_IJ w_c,IJ D_IJ,Ai,
//!   K_αα,Ai,Bk = Σ_g s_g (Dᵀ w_cc D + δ_ik B_Aᵀ S B_B)_Ai,Bk,     α ← α − K_αα⁻¹ r_α,
//! ```
//!
//! the same sums as the α rows of the full 33 × 33 kernel (test: equal to rounding), at
//! about a tenth of its products; the mean-dilatation terms do not enter, since θ depends
//! on the compatible part only (∂θ/∂α = 0). The material law's Hessian is still needed at
//! each Gauss point.

use super::kernel::PAIRS;
use super::{Hex8, HexError, WallMaterial, ALPHA, NODES};
use crate::vec3::dot;
use nalgebra::SMatrix;

/// Local Newton steps allowed in [`Hex8::relax_alpha`] (quadratic convergence needs ~4).
const RELAX_ITERATIONS: usize = 25;

impl Hex8 {
    /// r_α and K_αα at (x, α) (module doc); requires the modes to be on.
    pub fn mode_residual_and_block(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
    ) -> Result<([f64; ALPHA], [[f64; ALPHA]; ALPHA]), HexError> {
        let theta = if self.formulation.mean_dilatation {
            self.dilatation(x)
        } else {
            1.0
        };
        let mut r = [0.0; ALPHA];
        let mut k = [[0.0; ALPHA]; ALPHA];
        for g in 0..8 {
            let (f, c) = self.kinematics(g, x, alpha)?;
            let m = self.material(g, c, theta, law)?;
            let s = self.gauss[g].weight;
            let b = &self.gauss[g].b[NODES..];
            let mut d = [[0.0; ALPHA]; 6];
            for (a, ba) in b.iter().enumerate() {
                for (row, &(i, j)) in d.iter_mut().zip(PAIRS.iter()) {
                    for l in 0..3 {
                        row[3 * a + l] = ba[i] * f[j][l] + ba[j] * f[i][l];
                    }
                }
            }
            for p in 0..ALPHA {
                r[p] += (0..6).map(|n| s * m.grad[n] * d[n][p]).sum::<f64>();
                let cd: [f64; 6] = std::array::from_fn(|n| (0..6).map(|q| s * m.hess[n][q] * d[q][p]).sum());
                for q in 0..ALPHA {
                    k[q][p] += (0..6).map(|n| d[n][q] * cd[n]).sum::<f64>();
                }
            }
            let w = m.grad.map(|v| s * v);
            let sm = [
                [2.0 * w[0], w[5], w[4]],
                [w[5], 2.0 * w[1], w[3]],
                [w[4], w[3], 2.0 * w[2]],
            ];
            for (a, ba) in b.iter().enumerate() {
                let sb: [f64; 3] = std::array::from_fn(|i| dot(sm[i], *ba));
                for (bb, bv) in b.iter().enumerate() {
                    let geo = dot(sb, *bv);
                    for l in 0..3 {
                        k[3 * a + l][3 * bb + l] += geo;
                    }
                }
            }
        }
        Ok((r, k))
    }

    /// Local Newton on r_α(x, α) = 0 at fixed x, until a step is below `tol` × V^(1/3)
    /// (α is a displacement); returns the number of steps. No-op without modes.
    pub fn relax_alpha(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &mut [f64; ALPHA],
        law: &WallMaterial,
        tol: f64,
    ) -> Result<usize, HexError> {
        if !self.formulation.incompatible_modes {
            return Ok(0);
        }
        let limit = tol * self.volume.cbrt();
        let mut step = f64::INFINITY;
        for it in 1..=RELAX_ITERATIONS {
            let (r, k) = self.mode_residual_and_block(x, alpha, law)?;
            let delta = SMatrix::<f64, ALPHA, ALPHA>::from_fn(|i, j| k[i][j])
                .lu()
                .solve(&SMatrix::<f64, ALPHA, 1>::from_fn(|i, _| r[i]))
                .filter(|s| s.iter().all(|v| v.is_finite()))
                .ok_or(HexError::SingularModes { element: self.element })?;
            step = 0.0;
            for i in 0..ALPHA {
                alpha[i] -= delta[i];
                step = step.max(delta[i].abs());
            }
            if step <= limit {
                return Ok(it);
            }
        }
        Err(HexError::ModesNotConverged {
            element: self.element,
            iterations: RELAX_ITERATIONS,
            step,
        })
    }
}
