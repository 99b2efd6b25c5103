//! Mean dilatation θ = v(x)/V and its exact derivatives.
//!
//!   v = Σ_g s_g det F_c,   F_c = Σ_a x_a ⊗ ∇N_a,   s_g = w_g j_g,
//!   ∂v/∂x_a,i = Σ_g s_g cof(F_c)_iJ ∇N_a,J,
//!   ∂²v/∂x_a,i ∂x_b,k = Σ_g s_g ε_ikm s_ab,m,   s_ab = F_c (∇N_a × ∇N_b),
//!
//! from ∂ det F/∂F_iI = cof_iI and ∂² det F/∂F_iI ∂F_kL = ε_ikm ε_ILN F_mN. Since
//! s_g det F_c = w_g det(∂x/∂ξ) is a polynomial of degree ≤ 2 in each ξ_i, the 2×2×2 rule
//! gives the exact current volume, so v is a cubic polynomial of the nodal coordinates
//! and these are its exact gradient and Hessian.

use super::reference::{cofactor3, cross, det3};
use super::{Hex8, NODES};

/// θ, ∂θ/∂x (24) and ∂²θ/∂x² (24×24).
pub struct Dilatation {
    pub theta: f64,
    pub grad: [f64; 24],
    pub hess: [[f64; 24]; 24],
}

impl Hex8 {
    fn compatible_gradient(&self, g: usize, x: &[[f64; 3]; NODES]) -> [[f64; 3]; 3] {
        let b = &self.gauss[g].b;
        std::array::from_fn(|i| std::array::from_fn(|j| (0..NODES).map(|a| x[a][i] * b[a][j]).sum()))
    }

    /// Current element volume v (mm³).
    pub fn current_volume(&self, x: &[[f64; 3]; NODES]) -> f64 {
        (0..8)
            .map(|g| self.gauss[g].weight * det3(&self.compatible_gradient(g, x)))
            .sum()
    }

    /// θ = v/V.
    pub fn dilatation(&self, x: &[[f64; 3]; NODES]) -> f64 {
        self.current_volume(x) / self.volume
    }

    pub fn dilatation_derivatives(&self, x: &[[f64; 3]; NODES]) -> Dilatation {
        let mut out = Dilatation {
            theta: 0.0,
            grad: [0.0; 24],
            hess: [[0.0; 24]; 24],
        };
        let inv_v = 1.0 / self.volume;
        for g in 0..8 {
            let f = self.compatible_gradient(g, x);
            let s = self.gauss[g].weight * inv_v;
            let b = &self.gauss[g].b;
            out.theta += s * det3(&f);
            let cof = cofactor3(&f);
            for a in 0..NODES {
                for i in 0..3 {
                    out.grad[3 * a + i] += s * (0..3).map(|j| cof[i][j] * b[a][j]).sum::<f64>();
                }
                // diagonal blocks vanish: b_a × b_a = 0
                for bb in a + 1..NODES {
                    let n = cross(b[a], b[bb]);
                    let sv: [f64; 3] = std::array::from_fn(|m| s * (f[m][0] * n[0] + f[m][1] * n[1] + f[m][2] * n[2]));
                    // ε_ikm s_m as a 3×3 block; the (b, a) block is its transpose
                    let block = [[0.0, sv[2], -sv[1]], [-sv[2], 0.0, sv[0]], [sv[1], -sv[0], 0.0]];
                    for i in 0..3 {
                        for k in 0..3 {
                            out.hess[3 * a + i][3 * bb + k] += block[i][k];
                            out.hess[3 * bb + k][3 * a + i] += block[i][k];
                        }
                    }
                }
            }
        }
        out
    }
}
