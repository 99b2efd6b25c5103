//! Compressible neo-Hookean law with a logarithmic volumetric term,
//!
//!   W = (μ/2)(Ī1 − 3) + (κ/2)(ln J)²,   Ī1 = J^(−2/3) tr C = (det C)^(−1/3) tr C,
//!   (ln J)² = ¼ (ln det C)²,
//!
//! the isochoric/volumetric split whose small-strain limit is linear elasticity with
//! shear modulus μ and bulk modulus κ.

use num_dual::DualNum;

/// The isochoric part (μ/2)(Ī1 − 3) for c = (C11, C22, C33, C23, C13, C12), `det` = det C > 0.
pub fn isochoric<D: DualNum<Primitive = f64> + Copy>(mu: f64, c: [D; 6], det: D) -> D {
    ((det.cbrt().recip()) * (c[0] + c[1] + c[2]) - 3.0) * (0.5 * mu)
}
