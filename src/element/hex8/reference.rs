//! Reference data of a hexahedron: shape-function gradients, Gauss weights and the
//! Taylor-corrected incompatible-mode gradients.
//!
//!   ∂N_a/∂ξ_j = ⅛ ξ_a,j Π_{l≠j} (1 + ξ_a,l ξ_l),   J0_ij = ∂X_i/∂ξ_j = Σ_a X_a,i ∂N_a/∂ξ_j,
//!   ∇N_a = J0^(−T) ∂N_a/∂ξ,   ∇̃φ_k = (j_c/j) J_c^(−T) (−2 ξ_k e_k),
//!
//! with J_c = J0(0), j_c = det J_c, and weight w_g j = j (all w_g = 1).

use super::{Formulation, Hex8, HexError, HexGauss, GEN, NODES};

/// 1/√3, the 2-point Gauss abscissa.
const G: f64 = 0.577_350_269_189_625_8;

/// Natural coordinates of the nodes in VTK_HEXAHEDRON order (the mesh module's).
pub use crate::mesh::solid::hex::CORNERS;
pub use crate::vec3::cross;

/// ∂N_a/∂ξ_j at ξ.
pub fn shape_derivatives(xi: [f64; 3]) -> [[f64; 3]; NODES] {
    CORNERS.map(|c| {
        let f = [0, 1, 2].map(|l| 1.0 + c[l] * xi[l]);
        [
            0.125 * c[0] * f[1] * f[2],
            0.125 * c[1] * f[0] * f[2],
            0.125 * c[2] * f[0] * f[1],
        ]
    })
}

/// Gauss point g (same order as the nodes).
pub fn gauss_point(g: usize) -> [f64; 3] {
    CORNERS[g].map(|v| v * G)
}

pub fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Cofactor matrix, cof(M) = det M · M^(−T).
pub fn cofactor3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    std::array::from_fn(|i| std::array::from_fn(|j| c(i, j)))
}

/// J_ij = Σ_a x_a,i d_a,j.
fn jacobian(x: &[[f64; 3]; NODES], d: &[[f64; 3]; NODES]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..NODES).map(|a| x[a][i] * d[a][j]).sum()))
}

/// M^(−T) v from the cofactor matrix and determinant.
fn inv_t_mul(cof: &[[f64; 3]; 3], det: f64, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|j| cof[i][j] * v[j]).sum::<f64>() / det)
}

impl Hex8 {
    /// Reference data with the default formulation (incompatible modes); `element` names it in errors.
    pub fn new(element: usize, nodes: [usize; NODES], reference: &[[f64; 3]]) -> Result<Self, HexError> {
        Hex8::with_formulation(element, nodes, reference, Formulation::default())
    }

    pub fn with_formulation(
        element: usize,
        nodes: [usize; NODES],
        reference: &[[f64; 3]],
        formulation: Formulation,
    ) -> Result<Self, HexError> {
        let x: [[f64; 3]; NODES] = nodes.map(|n| reference[n]);
        // Relative threshold: a det J of 1e-12 of the element's bounding box is a collapsed
        // element whatever the units.
        let size = (0..3)
            .map(|i| {
                let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p[i]), hi.max(p[i]))
                });
                hi - lo
            })
            .fold(0.0, f64::max);
        let tiny = 1e-12 * size * size * size;
        let centre = jacobian(&x, &shape_derivatives([0.0; 3]));
        let det_c = det3(&centre);
        if det_c.is_nan() || det_c <= tiny {
            return Err(HexError::Degenerate {
                element,
                gauss: 8,
                det: det_c,
            });
        }
        let cof_c = cofactor3(&centre);
        let mut gauss = [HexGauss {
            b: [[0.0; 3]; GEN],
            weight: 0.0,
        }; 8];
        for (g, gp) in gauss.iter_mut().enumerate() {
            let xi = gauss_point(g);
            let d = shape_derivatives(xi);
            let jac = jacobian(&x, &d);
            let det = det3(&jac);
            if det.is_nan() || det <= tiny {
                return Err(HexError::Degenerate { element, gauss: g, det });
            }
            let cof = cofactor3(&jac);
            for a in 0..NODES {
                gp.b[a] = inv_t_mul(&cof, det, d[a]);
            }
            for k in 0..3 {
                let mut dphi = [0.0; 3];
                dphi[k] = -2.0 * xi[k];
                // (j_c/j) J_c^(−T) ∂φ/∂ξ = cof_c ∂φ/∂ξ / j
                gp.b[NODES + k] = inv_t_mul(&cof_c, det, dphi);
            }
            gp.weight = det;
        }
        let volume = gauss.iter().map(|g| g.weight).sum();
        Ok(Hex8 {
            element,
            nodes,
            gauss,
            volume,
            formulation,
        })
    }

    /// Gathers the element's node positions from a global array.
    pub fn gather(&self, positions: &[[f64; 3]]) -> [[f64; 3]; NODES] {
        self.nodes.map(|n| positions[n])
    }
}
