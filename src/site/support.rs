//! `support`: a perivascular elastic (Winkler) foundation on the wall's outer surface.
//!
//!   Π_s(x) = ½ k Σ_n A_n ((x_n − X_n) · n_n)²,
//!
//! k the stiffness per area (MPa/mm = N/mm³), A_n the node's tributary reference area (a
//! quarter of each adjacent outer quad) and n_n its unit reference normal (the normalised
//! sum of those quads' area vectors, out of the wall). Gradient k A_n (u·n) n, Hessian
//! k A_n n nᵀ: constant, symmetric, positive semi-definite, on each node's own 3×3 block
//! (already in the wall's pattern).
//!
//! Why the normal component and not ½ k |u|²: the surrounding tissue is pushed away by
//! the wall's radial motion, while it lets the wall slide along it (the axial Poisson
//! shortening and the sliding of a tube's ends); for the inflated tube the normal spring
//! is exactly the Winkler term of the closed form p = (E h/R² + k) u. Lumped at the nodes
//! (rather than ∫ (u·n)² dA with the faceted face normals) the normal is the smooth
//! surface's radial direction at the node, so a uniform radial u meets k A u exactly.

/// Normal springs on a set of nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    /// Global node numbers.
    pub nodes: Vec<usize>,
    /// Unit reference normals.
    pub normals: Vec<[f64; 3]>,
    /// k A_n, N/mm.
    pub stiffness: Vec<f64>,
}

impl Support {
    /// Springs of stiffness `k` per area on the nodes of `faces` (local numbers into
    /// `nodes`, outward area vectors); global number = local + `first_node`.
    pub fn on_faces(nodes: &[[f64; 3]], faces: &[[usize; 4]], first_node: usize, k: f64) -> Support {
        let mut area_vec = vec![[0.0; 3]; nodes.len()];
        let mut area = vec![0.0; nodes.len()];
        for q in faces {
            let a = crate::mesh::solid::hex::quad_vector_area(nodes, q);
            let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            for &n in q {
                area[n] += 0.25 * norm;
                (0..3).for_each(|c| area_vec[n][c] += 0.25 * a[c]);
            }
        }
        let mut out = Support {
            nodes: Vec::new(),
            normals: Vec::new(),
            stiffness: Vec::new(),
        };
        for (n, v) in area_vec.iter().enumerate().filter(|(n, _)| area[*n] > 0.0) {
            let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            out.nodes.push(n + first_node);
            out.normals.push(v.map(|c| c / norm));
            out.stiffness.push(k * area[n]);
        }
        out
    }

    /// Spring `i` at position `x` of its node with reference `reference`: energy, gradient
    /// and Hessian over the node's three coordinates.
    pub fn node_terms(&self, i: usize, x: [f64; 3], reference: [f64; 3]) -> (f64, [f64; 3], [[f64; 3]; 3]) {
        let n = self.normals[i];
        let s = self.stiffness[i];
        let un: f64 = (0..3).map(|c| (x[c] - reference[c]) * n[c]).sum();
        let grad = n.map(|c| s * un * c);
        let hess = std::array::from_fn(|a| std::array::from_fn(|b| s * n[a] * n[b]));
        (0.5 * s * un * un, grad, hess)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ring_of_faces_gets_radial_normals_and_its_area() {
        // One band of a 16-gon cylinder, radius 2, height 1: faces out of the axis.
        let n = 16;
        let mut nodes = Vec::new();
        for level in 0..2 {
            for j in 0..n {
                let t = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
                nodes.push([2.0 * t.cos(), 2.0 * t.sin(), level as f64]);
            }
        }
        let faces: Vec<[usize; 4]> = (0..n).map(|j| [j, (j + 1) % n, n + (j + 1) % n, n + j]).collect();
        let s = Support::on_faces(&nodes, &faces, 5, 3.0);
        assert_eq!(s.nodes.len(), 2 * n);
        assert_eq!(s.nodes[0], 5);
        // Normals radial (by symmetry of the two adjacent facets), outward.
        for (i, nrm) in s.normals.iter().enumerate() {
            let p = nodes[i];
            let r = p[0].hypot(p[1]);
            assert!((nrm[0] - p[0] / r).abs() < 1e-12 && (nrm[1] - p[1] / r).abs() < 1e-12 && nrm[2].abs() < 1e-12);
        }
        // Total k A: k times the faceted lateral area 2 n sin(π/n) r h.
        let total: f64 = s.stiffness.iter().sum();
        let facet_area = n as f64 * 2.0 * 2.0 * (std::f64::consts::PI / n as f64).sin();
        assert!((total - 3.0 * facet_area).abs() < 1e-12, "{total}");
        // Tangential motion is free, normal motion costs ½ k A u².
        let (e, g, _) = s.node_terms(0, [2.0, 0.3, 0.2], nodes[0]);
        assert!(e < 1e-30 && g.iter().all(|c| c.abs() < 1e-15), "{e} {g:?}");
        let (e, _, h) = s.node_terms(0, [2.1, 0.0, 0.0], nodes[0]);
        assert!((e - 0.5 * s.stiffness[0] * 0.01).abs() < 1e-15 && (h[0][0] - s.stiffness[0]).abs() < 1e-15);
    }
}
