//! Rigid cylinder of radius R about the z axis, the lumen inside: a closed-form gap for
//! verification cases ("balloon inflated against a rigid tube").
//!
//! ```text
//! g(x) = R − ρ,   ρ = √(x² + y²)                 (> 0 inside, as for the patches)
//! ∇g   = −n,      n = (x/ρ, y/ρ, 0)              (n points into the wall)
//! ∇²g  = −(1/ρ) (I − n nᵀ − e_z e_zᵀ)            (the cylinder bends only in the xy-plane)
//! ```
//!
//! ρ is convex, so g is concave and −λ∇²g, the term the contact adds to the step
//! matrix, is positive semidefinite. On the axis ρ = 0 the gradient is undefined.

use super::vec3::Vec3;
use super::ContactError;

/// A rigid tube about the z axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidCylinder {
    pub radius: f64,
}

/// Gap of one node with gradient and Hessian in its three coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointGap {
    pub gap: f64,
    pub grad: [f64; 3],
    pub hess: [[f64; 3]; 3],
}

impl RigidCylinder {
    pub fn gap(&self, x: Vec3) -> f64 {
        self.radius - x[0].hypot(x[1])
    }

    /// Gap with derivatives; an error on the axis, where the normal is undefined.
    pub fn gap_derivatives(&self, x: Vec3) -> Result<PointGap, ContactError> {
        let rho = x[0].hypot(x[1]);
        if rho <= 1e-12 * self.radius.abs().max(f64::MIN_POSITIVE) {
            return Err(ContactError::OnAxis { point: x });
        }
        let n = [x[0] / rho, x[1] / rho];
        let mut hess = [[0.0; 3]; 3];
        for i in 0..2 {
            for j in 0..2 {
                let delta = if i == j { 1.0 } else { 0.0 };
                hess[i][j] = -(delta - n[i] * n[j]) / rho;
            }
        }
        Ok(PointGap {
            gap: self.radius - rho,
            grad: [-n[0], -n[1], 0.0],
            hess,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_and_hessian_match_central_differences() {
        let cyl = RigidCylinder { radius: 14.0 };
        // Inside, outside and near the wall, at several azimuths and heights.
        let points = [
            [3.0, -4.0, 1.0],
            [-13.5, 2.2, -7.0],
            [10.1, 10.2, 30.0],
            [0.4, 0.1, 0.0],
        ];
        for x in points {
            let d = cyl.gap_derivatives(x).unwrap();
            approx::assert_relative_eq!(d.gap, cyl.gap(x), max_relative = 1e-15);
            // h² truncation against ε/h² rounding in the second differences.
            let h = 1e-4;
            for i in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[i] += h;
                xm[i] -= h;
                let fd = (cyl.gap(xp) - cyl.gap(xm)) / (2.0 * h);
                assert!((fd - d.grad[i]).abs() < 1e-8, "grad {i}: {fd} vs {}", d.grad[i]);
                for j in 0..3 {
                    let second = |si: f64, sj: f64| {
                        let mut y = x;
                        y[i] += si * h;
                        y[j] += sj * h;
                        cyl.gap(y)
                    };
                    let fd =
                        (second(1.0, 1.0) - second(1.0, -1.0) - second(-1.0, 1.0) + second(-1.0, -1.0)) / (4.0 * h * h);
                    let tol = 1e-5 * (1.0 + d.hess[i][j].abs());
                    assert!((fd - d.hess[i][j]).abs() < tol, "hess {i}{j}: {fd} vs {}", d.hess[i][j]);
                }
            }
        }
    }

    #[test]
    fn sign_convention_and_axis() {
        let cyl = RigidCylinder { radius: 14.0 };
        assert!(cyl.gap([1.0, 2.0, 3.0]) > 0.0, "inside the lumen is separated");
        assert!(cyl.gap([15.0, 0.0, 0.0]) < 0.0, "beyond the wall is penetrated");
        let d = cyl.gap_derivatives([20.0, 0.0, 5.0]).unwrap();
        assert_eq!(d.grad, [-1.0, 0.0, 0.0]);
        assert!(matches!(
            cyl.gap_derivatives([0.0, 0.0, 2.0]),
            Err(ContactError::OnAxis { .. })
        ));
    }
}
