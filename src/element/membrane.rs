//! Four-node membrane quad (M3D4-like), 2×2 Gauss.
//!
//! Reference map X(ξ,η) = Σ N_a X_a. At a Gauss point the tangents G_ξ, G_η span the
//! tangent plane; E1 = G_ξ/|G_ξ|, E2 = n × E1 is an orthonormal basis of it, and
//! ∂N_a/∂X_i (i = 1, 2 along E1, E2) follow from the 2×2 Jacobian. The in-plane
//! deformation gradient has columns F_i = Σ_a x_a ∂N_a/∂X_i (3-vectors), and
//! c = (F1·F1, F2·F2, F1·F2) = (C11, C22, C12). The element energy is
//!   Π_e = H Σ_g w_g |G_ξ × G_η| W(c_g)
//! with H the reference thickness and W the membrane law's energy per reference volume.
//! With D_ak = ∂c_k/∂x_a = (2 b_a1 F1, 2 b_a2 F2, b_a1 F2 + b_a2 F1), b_ai = ∂N_a/∂X_i:
//!   ∂Π/∂x_a      = H Σ_g A_g Σ_k g_k D_ak
//!   ∂²Π/∂x_a∂x_b = H Σ_g A_g [ Σ_kl h_kl D_ak ⊗ D_bl
//!                               + (2 g_1 b_a1 b_b1 + 2 g_2 b_a2 b_b2 + g_3 (b_a1 b_b2 + b_a2 b_b1)) I ]
//! with g = ∂W/∂c, h = ∂²W/∂c² (the second term is the geometric, stress, stiffness).

use crate::material::MembraneLaw;
use crate::mesh::MeshError;
use crate::vec3::{cross, dot, norm};

const GAUSS: f64 = 0.577_350_269_189_625_8; // 1/√3

/// Reference data of one Gauss point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MembraneGauss {
    /// ∂N_a/∂X_i in the local orthonormal frame.
    pub dn: [[f64; 2]; 4],
    /// Gauss weight × reference area Jacobian (mm²); multiply by thickness for volume.
    pub area: f64,
}

/// A membrane quad: its nodes and the reference data of its four Gauss points.
#[derive(Debug, Clone, PartialEq)]
pub struct MembraneQuad {
    pub nodes: [usize; 4],
    pub gauss: [MembraneGauss; 4],
}

/// Element output buffers: energy, gradient (node-major, 12) and tangent (12×12).
#[derive(Debug, Clone)]
pub struct QuadOut {
    pub energy: f64,
    pub grad: [f64; 12],
    pub hess: [[f64; 12]; 12],
}

impl Default for QuadOut {
    fn default() -> Self {
        QuadOut {
            energy: 0.0,
            grad: [0.0; 12],
            hess: [[0.0; 12]; 12],
        }
    }
}

fn shape_derivatives(xi: f64, eta: f64) -> [[f64; 2]; 4] {
    [
        [-0.25 * (1.0 - eta), -0.25 * (1.0 - xi)],
        [0.25 * (1.0 - eta), -0.25 * (1.0 + xi)],
        [0.25 * (1.0 + eta), 0.25 * (1.0 + xi)],
        [-0.25 * (1.0 + eta), 0.25 * (1.0 - xi)],
    ]
}

impl MembraneQuad {
    /// Reference data from the reference node positions; `element` names it in errors.
    pub fn new(element: usize, nodes: [usize; 4], reference: &[[f64; 3]]) -> Result<Self, MeshError> {
        let x: [[f64; 3]; 4] = nodes.map(|n| reference[n]);
        let mut gauss = [MembraneGauss {
            dn: [[0.0; 2]; 4],
            area: 0.0,
        }; 4];
        let points = [(-GAUSS, -GAUSS), (GAUSS, -GAUSS), (GAUSS, GAUSS), (-GAUSS, GAUSS)];
        for (g, &(xi, eta)) in points.iter().enumerate() {
            let dnr = shape_derivatives(xi, eta);
            let mut g_xi = [0.0; 3];
            let mut g_eta = [0.0; 3];
            for a in 0..4 {
                for c in 0..3 {
                    g_xi[c] += dnr[a][0] * x[a][c];
                    g_eta[c] += dnr[a][1] * x[a][c];
                }
            }
            let normal = cross(g_xi, g_eta);
            let area = norm(normal);
            let scale = norm(g_xi).max(norm(g_eta));
            if area.is_nan() || area <= 1e-12 * scale * scale {
                return Err(MeshError::Degenerate { element, area });
            }
            let e1 = g_xi.map(|c| c / norm(g_xi));
            let e2 = cross(normal.map(|c| c / area), e1);
            // J maps (dξ, dη) to local (dX1, dX2); b = J^{-T} ∂N/∂ξ.
            let (j11, j12, j21, j22) = (dot(g_xi, e1), dot(g_eta, e1), dot(g_xi, e2), dot(g_eta, e2));
            let det = j11 * j22 - j12 * j21;
            let mut dn = [[0.0; 2]; 4];
            for a in 0..4 {
                let (nx, ne) = (dnr[a][0], dnr[a][1]);
                dn[a] = [(j22 * nx - j21 * ne) / det, (-j12 * nx + j11 * ne) / det];
            }
            gauss[g] = MembraneGauss { dn, area };
        }
        Ok(MembraneQuad { nodes, gauss })
    }

    /// Reference area (mm²).
    pub fn reference_area(&self) -> f64 {
        self.gauss.iter().map(|g| g.area).sum()
    }

    fn gauss_c(gp: &MembraneGauss, x: &[[f64; 3]; 4]) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let mut f1 = [0.0; 3];
        let mut f2 = [0.0; 3];
        for a in 0..4 {
            for c in 0..3 {
                f1[c] += gp.dn[a][0] * x[a][c];
                f2[c] += gp.dn[a][1] * x[a][c];
            }
        }
        (f1, f2, [dot(f1, f1), dot(f2, f2), dot(f1, f2)])
    }

    /// In-plane Cauchy–Green components at each Gauss point.
    pub fn gauss_strains(&self, x: &[[f64; 3]; 4]) -> [[f64; 3]; 4] {
        self.gauss.map(|gp| Self::gauss_c(&gp, x).2)
    }

    /// Energy only (for line searches and finite-difference checks).
    pub fn energy(&self, x: &[[f64; 3]; 4], thickness: f64, law: &dyn MembraneLaw) -> f64 {
        self.gauss
            .iter()
            .map(|gp| thickness * gp.area * law.energy(Self::gauss_c(gp, x).2))
            .sum()
    }

    /// Energy and gradient only (explicit dynamics: the internal force is the gradient),
    /// the gradient into `grad` (overwritten, node-major). Same formula as the gradient of
    /// [`Self::energy_grad_hess`], with the law's first-order path.
    pub fn energy_grad(&self, x: &[[f64; 3]; 4], thickness: f64, law: &dyn MembraneLaw, grad: &mut [f64; 12]) -> f64 {
        *grad = [0.0; 12];
        let mut energy = 0.0;
        for gp in &self.gauss {
            let (f1, f2, c) = Self::gauss_c(gp, x);
            let (w, g) = law.energy_grad(c);
            let scale = thickness * gp.area;
            energy += scale * w;
            let b = &gp.dn;
            for a in 0..4 {
                // Σ_k g_k ∂c_k/∂x_a with ∂c/∂x_a = (2 b_a1 F1, 2 b_a2 F2, b_a1 F2 + b_a2 F1)
                let s1 = 2.0 * g[0] * b[a][0] + g[2] * b[a][1];
                let s2 = 2.0 * g[1] * b[a][1] + g[2] * b[a][0];
                for i in 0..3 {
                    grad[3 * a + i] += scale * (s1 * f1[i] + s2 * f2[i]);
                }
            }
        }
        energy
    }

    /// Energy, gradient and tangent into `out` (overwritten).
    pub fn energy_grad_hess(&self, x: &[[f64; 3]; 4], thickness: f64, law: &dyn MembraneLaw, out: &mut QuadOut) {
        *out = QuadOut::default();
        for gp in &self.gauss {
            let (f1, f2, c) = Self::gauss_c(gp, x);
            let (w, g, h) = law.energy_grad_hess(c);
            let scale = thickness * gp.area;
            out.energy += scale * w;
            let b = &gp.dn;
            // d[a][k] = ∂c_k/∂x_a
            let d: [[[f64; 3]; 3]; 4] = std::array::from_fn(|a| {
                [
                    f1.map(|v| 2.0 * b[a][0] * v),
                    f2.map(|v| 2.0 * b[a][1] * v),
                    std::array::from_fn(|i| b[a][0] * f2[i] + b[a][1] * f1[i]),
                ]
            });
            for a in 0..4 {
                for i in 0..3 {
                    out.grad[3 * a + i] += scale * (g[0] * d[a][0][i] + g[1] * d[a][1][i] + g[2] * d[a][2][i]);
                }
            }
            // hd[b][k] = Σ_l h_kl D_bl (3-vectors), so the material block is D_ak · hd_bk.
            let hd: [[[f64; 3]; 3]; 4] = std::array::from_fn(|bb| {
                std::array::from_fn(|k| std::array::from_fn(|j| (0..3).map(|l| h[k][l] * d[bb][l][j]).sum()))
            });
            for a in 0..4 {
                for bb in 0..4 {
                    let geo = 2.0 * g[0] * b[a][0] * b[bb][0]
                        + 2.0 * g[1] * b[a][1] * b[bb][1]
                        + g[2] * (b[a][0] * b[bb][1] + b[a][1] * b[bb][0]);
                    for i in 0..3 {
                        for j in 0..3 {
                            let mut m =
                                d[a][0][i] * hd[bb][0][j] + d[a][1][i] * hd[bb][1][j] + d[a][2][i] * hd[bb][2][j];
                            if i == j {
                                m += geo;
                            }
                            out.hess[3 * a + i][3 * bb + j] += scale * m;
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MembraneOgden;

    fn reference() -> Vec<[f64; 3]> {
        // A slightly warped, skewed quad: exercises the local frame and the Jacobian.
        vec![[0.0, 0.0, 0.0], [2.0, 0.1, 0.05], [2.3, 1.8, -0.1], [0.2, 1.5, 0.0]]
    }

    fn stretched(reference: &[[f64; 3]]) -> [[f64; 3]; 4] {
        // A general deformation: biaxial stretch, shear and out-of-plane motion, taut.
        let f = [[1.12, 0.03, 0.0], [0.02, 1.07, 0.0], [0.05, -0.04, 1.0]];
        std::array::from_fn(|a| {
            let x = reference[a];
            std::array::from_fn(|i| (0..3).map(|j| f[i][j] * x[j]).sum::<f64>() + 0.01 * (a as f64).sin())
        })
    }

    #[test]
    fn gradient_and_tangent_match_central_differences_of_the_energy() {
        let reference = reference();
        let quad = MembraneQuad::new(0, [0, 1, 2, 3], &reference).unwrap();
        let law = MembraneOgden::ptsx405();
        let x = stretched(&reference);
        let mut out = QuadOut::default();
        quad.energy_grad_hess(&x, 0.05, &law, &mut out);
        assert!((out.energy - quad.energy(&x, 0.05, &law)).abs() < 1e-14);
        // Central differences: truncation O(h²)·|third derivative|, rounding O(ε/h);
        // h = 1e-5 mm on 2 mm elements gives relative agreement near 1e-7.
        let h = 1e-5;
        for k in 0..12 {
            let mut xp = x;
            let mut xm = x;
            xp[k / 3][k % 3] += h;
            xm[k / 3][k % 3] -= h;
            let fd = (quad.energy(&xp, 0.05, &law) - quad.energy(&xm, 0.05, &law)) / (2.0 * h);
            let scale = out.grad.iter().map(|g| g.abs()).fold(0.0, f64::max);
            assert!(
                (fd - out.grad[k]).abs() < 1e-6 * scale,
                "grad {k}: {fd} vs {}",
                out.grad[k]
            );
            let (mut op, mut om) = (QuadOut::default(), QuadOut::default());
            quad.energy_grad_hess(&xp, 0.05, &law, &mut op);
            quad.energy_grad_hess(&xm, 0.05, &law, &mut om);
            let hscale = out.hess.iter().flatten().map(|g| g.abs()).fold(0.0, f64::max);
            for j in 0..12 {
                let fd = (op.grad[j] - om.grad[j]) / (2.0 * h);
                assert!(
                    (fd - out.hess[j][k]).abs() < 1e-6 * hscale,
                    "hess {j},{k}: {fd} vs {}",
                    out.hess[j][k]
                );
            }
        }
    }

    #[test]
    fn gradient_path_matches_the_hessian_path() {
        // Both paths run the same branch; λ3 gets one dual Newton refinement on the
        // gradient path and two on the Hessian path (one per derivative order, see
        // material::reduced), so gradients agree to rounding (measured 4e-15 of the
        // largest entry) and energies to what the extra step changes (measured 1.1e-13
        // relative, as the material tests find for the law alone).
        let reference = reference();
        let quad = MembraneQuad::new(0, [0, 1, 2, 3], &reference).unwrap();
        let law = MembraneOgden {
            compression_stiffness: 1e-3,
            ..MembraneOgden::ptsx405()
        };
        let taut = stretched(&reference);
        // Compressed along one direction: wrinkled and slack Gauss points.
        let squeezed: [[f64; 3]; 4] = std::array::from_fn(|a| {
            let p = reference[a];
            [1.08 * p[0], 0.9 * p[1], p[2]]
        });
        let slack: [[f64; 3]; 4] = std::array::from_fn(|a| reference[a].map(|v| 0.95 * v));
        for x in [taut, squeezed, slack] {
            let mut out = QuadOut::default();
            quad.energy_grad_hess(&x, 0.05, &law, &mut out);
            let mut grad = [0.0; 12];
            let energy = quad.energy_grad(&x, 0.05, &law, &mut grad);
            let scale = out.grad.iter().map(|g| g.abs()).fold(0.0, f64::max);
            assert!(scale > 0.0);
            assert!((energy - out.energy).abs() <= 1e-12 * out.energy.abs());
            for k in 0..12 {
                assert!(
                    (grad[k] - out.grad[k]).abs() <= 1e-12 * scale,
                    "{k}: {} vs {}",
                    grad[k],
                    out.grad[k]
                );
            }
        }
    }

    #[test]
    fn rigid_motion_carries_no_energy() {
        let reference = reference();
        let quad = MembraneQuad::new(0, [0, 1, 2, 3], &reference).unwrap();
        let law = MembraneOgden::ptsx405();
        let (s, c) = (0.6f64.sin(), 0.6f64.cos());
        let x: [[f64; 3]; 4] = std::array::from_fn(|a| {
            let p = reference[a];
            [c * p[0] - s * p[1] + 3.0, s * p[0] + c * p[1] - 1.0, p[2] + 0.5]
        });
        // W(I) = 0 exactly up to rounding in c = FᵀF (a few ulp).
        assert!(quad.energy(&x, 0.05, &law).abs() < 1e-10);
    }

    #[test]
    fn degenerate_quad_is_an_error() {
        let flat = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        assert!(matches!(
            MembraneQuad::new(7, [0, 1, 2, 3], &flat),
            Err(MeshError::Degenerate { element: 7, .. })
        ));
    }
}
