//! Symmetric 3×3 tensors stored as c = (A11, A22, A33, A23, A13, A12), the
//! off-diagonal slots each standing for both symmetric entries.
//!
//!   det A = A11 A22 A33 + 2 A23 A13 A12 − A11 A23² − A22 A13² − A33 A12²
//!   ‖A‖²_F = tr(A²) = Σ A_ii² + 2 Σ_{i<j} A_ij²,
//! from which J2 = ((tr A)² − tr(A²))/2.
//!
//! Generic over every scalar the wall laws are evaluated with.

use num_dual::DualNum;

pub fn det<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> D {
    a[0] * a[1] * a[2] + a[3] * a[4] * a[5] * 2.0 - a[0] * a[3] * a[3] - a[1] * a[4] * a[4] - a[2] * a[5] * a[5]
}

pub fn trace<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> D {
    a[0] + a[1] + a[2]
}

/// tr(A²) = A : A.
pub fn frobenius_sq<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> D {
    a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + (a[3] * a[3] + a[4] * a[4] + a[5] * a[5]) * 2.0
}
