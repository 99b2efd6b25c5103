//! Energy, gradient and tangent of one hexahedron over (x, α), and their condensation.
//!
//! Equations in the module doc of `hex8`: Π(x, α) = Σ_g s_g W(c_g, θ), the chain rule
//! through D_IJ,Ai = B_AI f_J,i + B_AJ f_I,i, the mean-dilatation terms
//! u ∇θᵀ + ∇θ uᵀ + W̄_θθ ∇θ∇θᵀ + W̄_θ ∇²θ, and
//!   r* = r_x − K_xα K_αα⁻¹ r_α,   K* = K_xx − K_xα K_αα⁻¹ K_αx.
//! Cauchy stress at a Gauss point: σ = F S Fᵀ/J + p̄ I, S = 2 ∂W/∂C at fixed θ and
//! p̄ = W̄_θ/V, because W̄_θ δθ = (W̄_θ/V) ∫ div δu dv is the virtual work of a uniform
//! pressure p̄ (zero without mean dilatation).

use super::{second_piola, Hex8, HexError, HexFull, HexOut, WallEval, WallMaterial, ALPHA, DOFS, GEN, NODES};
use crate::vec3::{cross, dot};
use nalgebra::SMatrix;

/// (I, J) of the slots of c = (C11, C22, C33, C23, C13, C12).
const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

/// Local Newton steps allowed in [`Hex8::relax_alpha`] (quadratic convergence needs ~4).
const RELAX_ITERATIONS: usize = 25;

impl Hex8 {
    /// Generalised nodes in use: the 8 nodes, plus the 3 modes if they are on.
    fn generalised(&self) -> usize {
        if self.formulation.incompatible_modes {
            GEN
        } else {
            NODES
        }
    }

    /// Columns f_I of F at Gauss point g, and c; errors if det F <= 0.
    fn kinematics(
        &self,
        g: usize,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
    ) -> Result<([[f64; 3]; 3], [f64; 6]), HexError> {
        let b = &self.gauss[g].b;
        let mut f = [[0.0; 3]; 3];
        for a in 0..self.generalised() {
            let q = if a < NODES {
                x[a]
            } else {
                let k = 3 * (a - NODES);
                [alpha[k], alpha[k + 1], alpha[k + 2]]
            };
            for col in 0..3 {
                for i in 0..3 {
                    f[col][i] += q[i] * b[a][col];
                }
            }
        }
        let det = dot(f[0], cross(f[1], f[2]));
        if det.is_nan() || det <= 0.0 {
            return Err(HexError::Inverted {
                element: self.element,
                gauss: g,
                det,
            });
        }
        let c = PAIRS.map(|(i, j)| dot(f[i], f[j]));
        Ok((f, c))
    }

    fn material(&self, g: usize, c: [f64; 6], theta: f64, law: &WallMaterial) -> Result<WallEval<7>, HexError> {
        let wrap = |source| HexError::Material {
            element: self.element,
            gauss: g,
            source,
        };
        if self.formulation.mean_dilatation {
            return law.energy_grad_hess_dilated(c, theta).map_err(wrap);
        }
        let r = law.energy_grad_hess(c).map_err(wrap)?;
        let mut out = WallEval {
            energy: r.energy,
            grad: [0.0; 7],
            hess: [[0.0; 7]; 7],
        };
        out.grad[..6].copy_from_slice(&r.grad);
        for i in 0..6 {
            out.hess[i][..6].copy_from_slice(&r.hess[i]);
        }
        Ok(out)
    }

    /// W and its gradient over (c, θ) at Gauss point g, without the Hessian where the
    /// law has closed forms (mean dilatation goes through the duals either way).
    fn material_grad(
        &self,
        g: usize,
        c: [f64; 6],
        theta: f64,
        law: &WallMaterial,
    ) -> Result<(f64, [f64; 7]), HexError> {
        if self.formulation.mean_dilatation {
            let m = self.material(g, c, theta, law)?;
            return Ok((m.energy, m.grad));
        }
        let (energy, grad) = law.energy_grad(c).map_err(|source| HexError::Material {
            element: self.element,
            gauss: g,
            source,
        })?;
        Ok((energy, std::array::from_fn(|k| if k < 6 { grad[k] } else { 0.0 })))
    }

    /// Π(x, α) (for line searches and checks); `alpha` is ignored without modes.
    pub fn energy(&self, x: &[[f64; 3]; NODES], alpha: &[f64; ALPHA], law: &WallMaterial) -> Result<f64, HexError> {
        let md = self.formulation.mean_dilatation;
        let theta = if md { self.dilatation(x) } else { 1.0 };
        let mut energy = 0.0;
        for g in 0..8 {
            let (_, c) = self.kinematics(g, x, alpha)?;
            let wrap = |source| HexError::Material {
                element: self.element,
                gauss: g,
                source,
            };
            let w = if md {
                law.energy_dilated(c, theta).map_err(wrap)?
            } else {
                law.energy(c).map_err(wrap)?
            };
            energy += self.gauss[g].weight * w;
        }
        Ok(energy)
    }

    /// Energy, gradient and Hessian over all 33 unknowns (x node-major, then α), uncondensed.
    pub fn energy_grad_hess_full(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
        out: &mut HexFull,
    ) -> Result<(), HexError> {
        // The loops over the 33 unknowns are the element's cost; with AVX2 they run four
        // lanes wide instead of SSE2's two. Same operations in the same order (no fused
        // multiply-add), so both paths give bit-identical results.
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.full_avx2(x, alpha, law, out) };
        }
        self.full_body(x, alpha, law, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn full_avx2(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
        out: &mut HexFull,
    ) -> Result<(), HexError> {
        self.full_body(x, alpha, law, out)
    }

    #[inline(always)]
    pub(super) fn full_body(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
        out: &mut HexFull,
    ) -> Result<(), HexError> {
        *out = HexFull::default();
        let na = self.generalised();
        let md = self.formulation.mean_dilatation;
        let dil = md.then(|| self.dilatation_derivatives(x));
        let theta = dil.as_ref().map_or(1.0, |d| d.theta);
        // u = Σ_g s_g Dᵀ w_cθ, W̄_θ, W̄_θθ
        let mut u = [0.0; DOFS];
        let (mut w_t, mut w_tt) = (0.0, 0.0);
        let nd = 3 * na;
        for g in 0..8 {
            let (f, c) = self.kinematics(g, x, alpha)?;
            let m = self.material(g, c, theta, law)?;
            let s = self.gauss[g].weight;
            let b = &self.gauss[g].b;
            out.energy += s * m.energy;
            // d[k][3A + l] = ∂c_k/∂q_Al, a 6 × 33 matrix: the rows are contiguous so that the
            // products below run as vector loops over the unknowns
            let mut d = [[0.0; DOFS]; 6];
            for a in 0..na {
                for (k, &(i, j)) in PAIRS.iter().enumerate() {
                    for l in 0..3 {
                        d[k][3 * a + l] = b[a][i] * f[j][l] + b[a][j] * f[i][l];
                    }
                }
            }
            // cd = s w_cc d, and the gradient s dᵀ w_c (and u = s dᵀ w_cθ); each output
            // row is written once, with the six products summed in registers
            let mut cd = [[0.0; DOFS]; 6];
            for k in 0..6 {
                let h: [f64; 6] = std::array::from_fn(|n| s * m.hess[k][n]);
                let row = &mut cd[k];
                for p in 0..nd {
                    row[p] = h[0] * d[0][p]
                        + h[1] * d[1][p]
                        + h[2] * d[2][p]
                        + h[3] * d[3][p]
                        + h[4] * d[4][p]
                        + h[5] * d[5][p];
                }
            }
            let gk: [f64; 6] = std::array::from_fn(|k| s * m.grad[k]);
            for p in 0..nd {
                out.grad[p] += gk[0] * d[0][p]
                    + gk[1] * d[1][p]
                    + gk[2] * d[2][p]
                    + gk[3] * d[3][p]
                    + gk[4] * d[4][p]
                    + gk[5] * d[5][p];
            }
            if md {
                for k in 0..6 {
                    let hk = s * m.hess[k][6];
                    for p in 0..nd {
                        u[p] += hk * d[k][p];
                    }
                }
                w_t += s * m.grad[6];
                w_tt += s * m.hess[6][6];
            }
            // material part dᵀ cd, upper triangle only
            for p in 0..nd {
                let dp: [f64; 6] = std::array::from_fn(|k| d[k][p]);
                let row = &mut out.hess[p];
                for q in p..nd {
                    row[q] += dp[0] * cd[0][q]
                        + dp[1] * cd[1][q]
                        + dp[2] * cd[2][q]
                        + dp[3] * cd[3][q]
                        + dp[4] * cd[4][q]
                        + dp[5] * cd[5][q];
                }
            }
            // geometric part δ_ik Σ_IJ w_c,IJ (B_AI B_BJ + B_AJ B_BI) = δ_ik B_Aᵀ S B_B with the
            // symmetric S_II = 2 w_c,II, S_IJ = w_c,IJ (I ≠ J): the second Piola stress
            let w = m.grad.map(|v| s * v);
            let sm = [
                [2.0 * w[0], w[5], w[4]],
                [w[5], 2.0 * w[1], w[3]],
                [w[4], w[3], 2.0 * w[2]],
            ];
            for a in 0..na {
                let sb: [f64; 3] = std::array::from_fn(|i| dot(sm[i], b[a]));
                for bb in a..na {
                    let geo = dot(sb, b[bb]);
                    for l in 0..3 {
                        out.hess[3 * a + l][3 * bb + l] += geo;
                    }
                }
            }
        }
        // only the upper triangle was accumulated; mirroring it makes the tangent exactly
        // symmetric
        for p in 0..nd {
            for q in 0..p {
                out.hess[p][q] = out.hess[q][p];
            }
        }
        if let Some(dil) = dil {
            for p in 0..24 {
                out.grad[p] += w_t * dil.grad[p];
            }
            for p in 0..nd {
                for q in p..nd {
                    let (tp, tq) = (grad_at(&dil.grad, p), grad_at(&dil.grad, q));
                    let mut v = u[p] * tq + tp * u[q] + w_tt * tp * tq;
                    if q < 24 {
                        v += w_t * dil.hess[p][q];
                    }
                    out.hess[p][q] += v;
                    // one evaluation for both triangles keeps the tangent exactly symmetric
                    if q != p {
                        out.hess[q][p] += v;
                    }
                }
            }
        }
        Ok(())
    }

    /// Energy and gradient over all 33 unknowns, without the tangent: the explicit
    /// solver's per-step path (its cost is the kinematics and one 6 × 33 product per
    /// Gauss point, against the tangent's 33 × 33 ones). The same sums as
    /// [`Self::energy_grad_hess_full`]'s gradient, in the same order.
    pub fn energy_grad_full(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
    ) -> Result<(f64, [f64; DOFS]), HexError> {
        let na = self.generalised();
        let md = self.formulation.mean_dilatation;
        let theta = if md { self.dilatation(x) } else { 1.0 };
        let (mut energy, mut grad) = (0.0, [0.0; DOFS]);
        let mut w_t = 0.0;
        for g in 0..8 {
            let (f, c) = self.kinematics(g, x, alpha)?;
            let (w, w_c) = self.material_grad(g, c, theta, law)?;
            let s = self.gauss[g].weight;
            let b = &self.gauss[g].b;
            energy += s * w;
            let gk: [f64; 6] = std::array::from_fn(|k| s * w_c[k]);
            for a in 0..na {
                for l in 0..3 {
                    let d: [f64; 6] = std::array::from_fn(|k| {
                        let (i, j) = PAIRS[k];
                        b[a][i] * f[j][l] + b[a][j] * f[i][l]
                    });
                    grad[3 * a + l] +=
                        gk[0] * d[0] + gk[1] * d[1] + gk[2] * d[2] + gk[3] * d[3] + gk[4] * d[4] + gk[5] * d[5];
                }
            }
            if md {
                w_t += s * w_c[6];
            }
        }
        if md {
            let dil = self.dilatation_derivatives(x);
            for p in 0..24 {
                grad[p] += w_t * dil.grad[p];
            }
        }
        Ok((energy, grad))
    }

    /// Condensed energy, gradient and tangent, and the α update data (module doc protocol).
    pub fn energy_grad_hess(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
        out: &mut HexOut,
    ) -> Result<(), HexError> {
        let mut full = HexFull::default();
        self.energy_grad_hess_full(x, alpha, law, &mut full)?;
        self.condense(&full, out)
    }

    /// r*, K* and the α update data from the uncondensed output (module doc).
    pub(super) fn condense(&self, full: &HexFull, out: &mut HexOut) -> Result<(), HexError> {
        *out = HexOut::default();
        out.energy = full.energy;
        out.grad.copy_from_slice(&full.grad[..24]);
        for p in 0..24 {
            out.hess[p].copy_from_slice(&full.hess[p][..24]);
        }
        if !self.formulation.incompatible_modes {
            return Ok(());
        }
        let sol = self.solve_modes(full)?;
        for i in 0..ALPHA {
            out.alpha_residual[i] = sol[(i, 0)];
            for q in 0..24 {
                out.alpha_coupling[i][q] = sol[(i, q + 1)];
            }
        }
        // K_xα K_αα⁻¹ K_αx is symmetric in exact arithmetic: the upper triangle, mirrored,
        // makes it so in floating point too
        for p in 0..24 {
            let k_xa = &full.hess[p][24..];
            out.grad[p] -= (0..ALPHA).map(|i| k_xa[i] * sol[(i, 0)]).sum::<f64>();
            for q in p..24 {
                let col = sol.column(q + 1);
                let mut v = 0.0;
                for i in 0..ALPHA {
                    v += k_xa[i] * col[i];
                }
                out.hess[p][q] -= v;
            }
            for q in 0..p {
                out.hess[p][q] = out.hess[q][p];
            }
        }
        Ok(())
    }

    /// K_αα⁻¹ [r_α | K_αx] (9 × 25).
    fn solve_modes(&self, full: &HexFull) -> Result<SMatrix<f64, ALPHA, 25>, HexError> {
        let k_aa = SMatrix::<f64, ALPHA, ALPHA>::from_fn(|i, j| full.hess[24 + i][24 + j]);
        let rhs = SMatrix::<f64, ALPHA, 25>::from_fn(|i, j| {
            if j == 0 {
                full.grad[24 + i]
            } else {
                full.hess[24 + i][j - 1]
            }
        });
        k_aa.lu()
            .solve(&rhs)
            .filter(|s| s.iter().all(|v| v.is_finite()))
            .ok_or(HexError::SingularModes { element: self.element })
    }

    /// One static-condensation update of the modes (module doc, protocol step 2): from the
    /// last evaluation `out` at (x_last, α), α − a − A (x − x_last), the α part of the
    /// Newton step of the coupled (x, α) system that moved x_last to x. Returns α unchanged
    /// without modes (a = A = 0).
    pub fn predict_alpha(
        &self,
        alpha: &[f64; ALPHA],
        out: &HexOut,
        x_last: &[[f64; 3]; NODES],
        x: &[[f64; 3]; NODES],
    ) -> [f64; ALPHA] {
        let dx = nodal_step(x_last, x);
        std::array::from_fn(|i| {
            alpha[i] - out.alpha_residual[i] - (0..24).map(|p| out.alpha_coupling[i][p] * dx[p]).sum::<f64>()
        })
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
        let mut full = HexFull::default();
        let mut step = f64::INFINITY;
        for it in 1..=RELAX_ITERATIONS {
            self.energy_grad_hess_full(x, alpha, law, &mut full)?;
            let sol = self.solve_modes(&full)?;
            step = 0.0;
            for i in 0..ALPHA {
                alpha[i] -= sol[(i, 0)];
                step = step.max(sol[(i, 0)].abs());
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

    /// Cauchy stress (σxx, σyy, σzz, σyz, σxz, σxy) at the 8 Gauss points.
    pub fn cauchy_stress(
        &self,
        x: &[[f64; 3]; NODES],
        alpha: &[f64; ALPHA],
        law: &WallMaterial,
    ) -> Result<[[f64; 6]; 8], HexError> {
        let theta = if self.formulation.mean_dilatation {
            self.dilatation(x)
        } else {
            1.0
        };
        let mut states = Vec::with_capacity(8);
        let mut w_t = 0.0;
        for g in 0..8 {
            let (f, c) = self.kinematics(g, x, alpha)?;
            let m = self.material(g, c, theta, law)?;
            w_t += self.gauss[g].weight * m.grad[6];
            states.push((f, second_piola(&m.grad[..6])));
        }
        let p_bar = w_t / self.volume;
        Ok(std::array::from_fn(|g| {
            let (f, s) = states[g];
            let sm = [[s[0], s[5], s[4]], [s[5], s[1], s[3]], [s[4], s[3], s[2]]];
            let det = dot(f[0], cross(f[1], f[2]));
            // σ_ij = F_iI S_IJ F_jJ / J with F_iI = f[I][i]
            let sigma = |i: usize, j: usize| {
                let mut v = 0.0;
                for ii in 0..3 {
                    for jj in 0..3 {
                        v += f[ii][i] * sm[ii][jj] * f[jj][j];
                    }
                }
                v / det + if i == j { p_bar } else { 0.0 }
            };
            [
                sigma(0, 0),
                sigma(1, 1),
                sigma(2, 2),
                sigma(1, 2),
                sigma(0, 2),
                sigma(0, 1),
            ]
        }))
    }
}

/// x − x_last, node-major (24).
pub(super) fn nodal_step(x_last: &[[f64; 3]; NODES], x: &[[f64; 3]; NODES]) -> [f64; 24] {
    std::array::from_fn(|p| x[p / 3][p % 3] - x_last[p / 3][p % 3])
}

/// ∂θ/∂q_p: zero for the α unknowns.
fn grad_at(grad: &[f64; 24], p: usize) -> f64 {
    if p < 24 {
        grad[p]
    } else {
        0.0
    }
}
