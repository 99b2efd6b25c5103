//! Bilinear master patch on [−1,1]².
//!
//! Nodes x0..x3 sit at (ξ_a, η_a) = (−1,−1), (1,−1), (1,1), (−1,1) and
//! N_a = ¼(1 + ξ_a ξ)(1 + η_a η), so y(ξ,η) = Σ N_a x_a. In monomials
//!
//! ```text
//! y = c + ξ e1 + η e2 + ξη h,   c = ¼Σx_a,  e1 = ¼(−x0 + x1 + x2 − x3),
//!                               e2 = ¼(−x0 − x1 + x2 + x3),  h = ¼(x0 − x1 + x2 − x3),
//! y_ξ = e1 + η h,  y_η = e2 + ξ h,  y_ξξ = y_ηη = 0,  y_ξη = h.
//! ```
//!
//! The twist h is the only second derivative, so the curvature tensor in the normal n is
//! b_αβ = n·y_αβ = (n·h)·[[0, 1], [1, 0]]. Edges (ξ or η = ±1) are straight segments.
//! The unit normal is n = (y_ξ × y_η)/|y_ξ × y_η|; the contact convention is that master
//! faces are numbered so that this n points into the wall, away from the lumen.

use super::vec3::{add, cross, norm, scale, Vec3};

/// Reference coordinates of the four nodes.
pub const CORNERS: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];

/// Shape functions N_a(ξ, η).
pub fn shape(xi: f64, eta: f64) -> [f64; 4] {
    CORNERS.map(|[a, b]| 0.25 * (1.0 + a * xi) * (1.0 + b * eta))
}

/// ∂N_a/∂(ξ, η).
pub fn shape_grad(xi: f64, eta: f64) -> [[f64; 2]; 4] {
    CORNERS.map(|[a, b]| [0.25 * a * (1.0 + b * eta), 0.25 * b * (1.0 + a * xi)])
}

/// A bilinear patch in monomial form, built once per projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    pub nodes: [Vec3; 4],
    pub c: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    pub h: Vec3,
}

impl Patch {
    pub fn new(x: &[Vec3; 4]) -> Self {
        let combo =
            |w: [f64; 4]| -> Vec3 { std::array::from_fn(|i| 0.25 * (0..4).map(|a| w[a] * x[a][i]).sum::<f64>()) };
        Patch {
            nodes: *x,
            c: combo([1.0, 1.0, 1.0, 1.0]),
            e1: combo([-1.0, 1.0, 1.0, -1.0]),
            e2: combo([-1.0, -1.0, 1.0, 1.0]),
            h: combo([1.0, -1.0, 1.0, -1.0]),
        }
    }

    pub fn point(&self, xi: f64, eta: f64) -> Vec3 {
        add(
            add(self.c, scale(xi, self.e1)),
            add(scale(eta, self.e2), scale(xi * eta, self.h)),
        )
    }

    /// [y_ξ, y_η] at (ξ, η).
    pub fn tangents(&self, xi: f64, eta: f64) -> [Vec3; 2] {
        [add(self.e1, scale(eta, self.h)), add(self.e2, scale(xi, self.h))]
    }

    /// A length scale of the patch (half its mean diameter), for relative tolerances.
    pub fn size(&self) -> f64 {
        norm(self.e1) + norm(self.e2)
    }

    /// Unit normal and the area density |y_ξ × y_η| at (ξ, η).
    pub fn normal(&self, xi: f64, eta: f64) -> (Vec3, f64) {
        let [t1, t2] = self.tangents(xi, eta);
        let m = cross(t1, t2);
        let j = norm(m);
        (scale(1.0 / j, m), j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomials_reproduce_the_shape_functions() {
        let x = [[0.0, 0.0, 0.1], [2.0, 0.2, 0.0], [2.1, 1.9, 0.4], [-0.1, 1.7, 0.0]];
        let p = Patch::new(&x);
        for (xi, eta) in [(0.3, -0.7), (-1.0, 1.0), (0.9, 0.2)] {
            let n = shape(xi, eta);
            let dn = shape_grad(xi, eta);
            let y = p.point(xi, eta);
            let t = p.tangents(xi, eta);
            for i in 0..3 {
                let ya: f64 = (0..4).map(|a| n[a] * x[a][i]).sum();
                assert!((ya - y[i]).abs() < 1e-14);
                for al in 0..2 {
                    let ta: f64 = (0..4).map(|a| dn[a][al] * x[a][i]).sum();
                    assert!((ta - t[al][i]).abs() < 1e-14);
                }
            }
        }
        for (a, &[xa, ea]) in CORNERS.iter().enumerate() {
            let y = p.point(xa, ea);
            assert!((0..3).all(|i| (y[i] - x[a][i]).abs() < 1e-14));
        }
    }
}
