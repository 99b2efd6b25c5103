//! Symmetric 3×3 tensors stored as c = (A11, A22, A33, A23, A13, A12), the
//! off-diagonal slots each standing for both symmetric entries.
//!
//!   det A = A11 A22 A33 + 2 A23 A13 A12 − A11 A23² − A22 A13² − A33 A12²
//!   adj A = (A22 A33 − A23², A11 A33 − A13², A11 A22 − A12²,
//!            A13 A12 − A11 A23, A23 A12 − A22 A13, A23 A13 − A33 A12),  A adj A = det A · I
//!   A² (symmetric), A B for commuting A, B (symmetric), ‖A‖²_F = tr(A²) = Σ A_ii² + 2 Σ_{i<j} A_ij².
//!
//! Generic over every scalar the wall laws are evaluated with.

use num_dual::DualNum;

pub fn det<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> D {
    a[0] * a[1] * a[2] + a[3] * a[4] * a[5] * 2.0 - a[0] * a[3] * a[3] - a[1] * a[4] * a[4] - a[2] * a[5] * a[5]
}

pub fn adjugate<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> [D; 6] {
    [
        a[1] * a[2] - a[3] * a[3],
        a[0] * a[2] - a[4] * a[4],
        a[0] * a[1] - a[5] * a[5],
        a[4] * a[5] - a[0] * a[3],
        a[3] * a[5] - a[1] * a[4],
        a[3] * a[4] - a[2] * a[5],
    ]
}

/// A² of a symmetric A (again symmetric).
pub fn square<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> [D; 6] {
    [
        a[0] * a[0] + a[5] * a[5] + a[4] * a[4],
        a[5] * a[5] + a[1] * a[1] + a[3] * a[3],
        a[4] * a[4] + a[3] * a[3] + a[2] * a[2],
        a[4] * a[5] + a[1] * a[3] + a[3] * a[2],
        a[0] * a[4] + a[5] * a[3] + a[4] * a[2],
        a[0] * a[5] + a[5] * a[1] + a[4] * a[3],
    ]
}

/// A B for symmetric A, B that commute (so that A B is symmetric); the upper triangle is used.
pub fn product_commuting<D: DualNum<Primitive = f64> + Copy>(a: [D; 6], b: [D; 6]) -> [D; 6] {
    let full = |m: [D; 6]| [[m[0], m[5], m[4]], [m[5], m[1], m[3]], [m[4], m[3], m[2]]];
    let (fa, fb) = (full(a), full(b));
    let entry = |i: usize, j: usize| fa[i][0] * fb[0][j] + fa[i][1] * fb[1][j] + fa[i][2] * fb[2][j];
    [entry(0, 0), entry(1, 1), entry(2, 2), entry(1, 2), entry(0, 2), entry(0, 1)]
}

pub fn trace<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> D {
    a[0] + a[1] + a[2]
}

/// tr(A²) = A : A.
pub fn frobenius_sq<D: DualNum<Primitive = f64> + Copy>(a: [D; 6]) -> D {
    a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + (a[3] * a[3] + a[4] * a[4] + a[5] * a[5]) * 2.0
}
