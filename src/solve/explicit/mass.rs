//! Lumped (diagonal) nodal masses and mass scaling.
//!
//! Element e of reference area A_e carries m_e = s_e σ ρ H A_e (ρ the wall density, H the
//! reference thickness, σ ≥ 1 the uniform mass scale, s_e ≥ 1 its selective factor), a
//! quarter on each of its nodes: m_a = Σ_{e ∋ a} m_e / 4. Row-sum lumping of the bilinear
//! consistent mass gives the same quarters on a parallelogram, and the total mass is
//! exact on any quad. Held degrees of freedom get inverse mass 0: they never move.
//!
//! Wall hexes (a site): hex h of reference volume V_h carries m_h = σ ρ_w V_h (ρ_w the
//! wall's density, `site.wall.density`), an eighth on each of its nodes (row-sum lumping
//! of the trilinear consistent mass gives eighths on a parallelepiped). Selective
//! scaling acts on the membrane only.
//!
//! Selective scaling: an element whose own stable step Δt_e is below the target Δt* gets
//! s_e = (Δt*/Δt_e)², since Δt_e ∝ √m_e (see `stable`). It adds mass where the mesh is
//! finest, which changes the dynamics there and nowhere else; the added mass is reported.

use crate::model::Model;

/// Element and nodal masses (t) and inverse masses per dof (1/t, 0 where held).
#[derive(Debug, Clone, PartialEq)]
pub struct LumpedMass {
    pub element: Vec<f64>,
    /// Mass of each wall hex (empty without a site), t.
    pub hex: Vec<f64>,
    pub node: Vec<f64>,
    pub inverse: Vec<[f64; 3]>,
    /// Σ m_e (membrane and wall) without selective scaling (with the uniform scale), t.
    pub unscaled_total: f64,
}

impl LumpedMass {
    /// Masses of `model` with uniform scale `scale` and selective factors `factors`
    /// (one per element; empty for none).
    pub fn new(model: &Model, scale: f64, factors: &[f64]) -> LumpedMass {
        let rho_h = scale * model.density * model.thickness;
        let unscaled: Vec<f64> = model.elements.iter().map(|e| rho_h * e.reference_area()).collect();
        let element: Vec<f64> = if factors.is_empty() {
            unscaled.clone()
        } else {
            unscaled.iter().zip(factors).map(|(m, s)| m * s).collect()
        };
        let hex: Vec<f64> = model.wall.as_ref().map_or(Vec::new(), |w| {
            w.hexes.iter().map(|h| scale * w.density * h.volume).collect()
        });
        let mut node = vec![0.0; model.mesh.nodes.len()];
        for (e, m) in model.elements.iter().zip(&element) {
            for &a in &e.nodes {
                node[a] += 0.25 * m;
            }
        }
        if let Some(w) = &model.wall {
            for (h, m) in w.hexes.iter().zip(&hex) {
                for &a in &h.nodes {
                    node[a] += 0.125 * m;
                }
            }
        }
        let inverse = node
            .iter()
            .enumerate()
            .map(|(a, m)| {
                std::array::from_fn(|i| {
                    if model.dofs.equation[3 * a + i].is_some() {
                        1.0 / m
                    } else {
                        0.0
                    }
                })
            })
            .collect();
        LumpedMass {
            element,
            unscaled_total: unscaled.iter().sum::<f64>() + hex.iter().sum::<f64>(),
            hex,
            node,
            inverse,
        }
    }

    /// Mass added by selective scaling as a fraction of the (uniformly scaled) total mass.
    pub fn added_fraction(&self) -> f64 {
        (self.element.iter().sum::<f64>() + self.hex.iter().sum::<f64>()) / self.unscaled_total - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Problem;

    #[test]
    fn total_mass_is_density_thickness_area_and_held_dofs_are_fixed() {
        let problem =
            Problem::from_toml("[balloon]\nn_around = 16\nelement_length = 6.0\n", "coarse.toml", &[]).unwrap();
        let model = Model::from_problem(&problem).unwrap();
        let mass = LumpedMass::new(&model, 2.0, &[]);
        let area: f64 = model.elements.iter().map(|e| e.reference_area()).sum();
        let total: f64 = mass.node.iter().sum();
        // Quarters of each element: the same sum in another order, to rounding.
        let expected = 2.0 * model.density * model.thickness * area;
        assert!((total / expected - 1.0).abs() < 1e-13);
        assert_eq!(mass.added_fraction(), 0.0);
        for ring in &model.mesh.rings {
            for &a in ring {
                assert_eq!(mass.inverse[a], [0.0; 3]);
            }
        }
        let mut factors = vec![1.0; model.elements.len()];
        factors[0] = 5.0;
        let scaled = LumpedMass::new(&model, 2.0, &factors);
        let m0 = mass.element[0];
        assert!((scaled.added_fraction() - 4.0 * m0 / expected).abs() < 1e-12);
    }
}
