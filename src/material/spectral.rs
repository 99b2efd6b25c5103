//! In-plane spectral power sums without differentiating through a double root.
//!
//! For c = (C11, C22, C12), the eigenvalues of C are λ1,2² = m ± d with
//!
//!   m = (C11 + C22)/2,  q = d² = ((C11 − C22)/2)² + C12²,  det C = C11 C22 − C12² = m² − q,
//!
//! and each Ogden term needs S(α) = λ1^α + λ2^α = f(m + d) + f(m − d), f(x) = x^β, β = α/2.
//! S is a smooth (even) function of d, hence of q, but √q is not differentiable
//! at q = 0, which is every equibiaxial state including the reference C = I.
//!
//! * q ≥ τ m² (sqrt route): d = √q, ln λ1² = ln(m + d), ln λ2² = ln det C − ln(m + d)
//!   (no cancellation in m − d), S = exp(β ln λ1²) + exp(β ln λ2²).
//!   The Hessian suffers cancellation between f'(m ± d) ∂²d with ∂²d ~ 1/d,
//!   losing a factor m/d ≤ τ^(−1/2) = 1e3: relative error ≲ 2e-13.
//! * q < τ m² (series route): the even Taylor series in d,
//!
//!   S = 2 Σ_k f^(2k)(m) q^k/(2k)! = 2 m^β Σ_k c_k r^k,  r = q/m²,
//!   c_k = β(β−1)…(β−2k+1)/(2k)!  (so f^(2k)(m) = (2k)! c_k m^(β−2k)),
//!
//!   which is a polynomial in q with exact derivatives at q = 0. With τ = 1e-6
//!   and k = 0..4 the first omitted term is |c_5| r^5 ≈ 27·1e-30 relative to
//!   the leading one (for the steepest PTS-X405 term, β = −2.48), and in the
//!   Hessian the omitted part is ~ 5²|c_5/c_1| r^4 ≈ 3e-23 of the k = 1 part:
//!   far below 1e-16 for any |α| up to ~20, where |c_5| stays below 1e4.
//!
//! The branch is taken on real parts, so the same route is used for all
//! derivative orders of one evaluation.

use crate::material::ogden::N_SERIES;
use crate::material::{DualScalar, Ogden};

/// τ: relative threshold on q/m² separating the series and sqrt routes.
pub const SERIES_THRESHOLD: f64 = 1e-6;

/// Which way [`power_sums_with`] evaluates S.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    Auto,
    Sqrt,
    Series,
}

/// (S_i = λ1^α_i + λ2^α_i for every Ogden term, ln det C).
pub fn power_sums<D: DualScalar>(law: &Ogden, c: [D; 3]) -> (Vec<D>, D) {
    power_sums_with(law, c, Route::Auto)
}

/// [`power_sums`] with the route forced (for testing both near the threshold).
pub fn power_sums_with<D: DualScalar>(law: &Ogden, c: [D; 3], route: Route) -> (Vec<D>, D) {
    let m = (c[0] + c[1]) * 0.5;
    let h = (c[0] - c[1]) * 0.5;
    let q = h * h + c[2] * c[2];
    let ln_det = (c[0] * c[1] - c[2] * c[2]).ln();
    let mr = m.re();
    let use_sqrt = match route {
        Route::Auto => q.re() >= SERIES_THRESHOLD * mr * mr,
        Route::Sqrt => true,
        Route::Series => false,
    };
    let sums = if use_sqrt {
        let ln_major = (m + q.sqrt()).ln();
        let ln_minor = ln_det - ln_major;
        law.terms()
            .iter()
            .map(|t| (ln_major * t.half).exp() + (ln_minor * t.half).exp())
            .collect()
    } else {
        let ln_m = m.ln();
        let r = q / (m * m);
        law.terms()
            .iter()
            .map(|t| {
                let mut poly = D::from(t.series[N_SERIES - 1]);
                for &ck in t.series[..N_SERIES - 1].iter().rev() {
                    poly = poly * r + ck;
                }
                (ln_m * t.half).exp() * poly * 2.0
            })
            .collect()
    };
    (sums, ln_det)
}

/// Squared principal stretches (λ1² ≥ λ2²) in f64; λ2² = det C/λ1² avoids
/// the cancellation in m − d.
pub fn principal_squares(c: [f64; 3]) -> (f64, f64) {
    let m = 0.5 * (c[0] + c[1]);
    let h = 0.5 * (c[0] - c[1]);
    let major = m + h.hypot(c[2]);
    (major, (c[0] * c[1] - c[2] * c[2]) / major)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{U1, U3};
    use num_dual::Dual2SVec64;

    fn dual_c(c: [f64; 3]) -> [Dual2SVec64<3>; 3] {
        [0, 1, 2].map(|i| Dual2SVec64::<3>::from_re(c[i]).derivative(i))
    }

    fn parts(x: &Dual2SVec64<3>) -> (f64, Vec<f64>, Vec<f64>) {
        (
            x.re,
            x.v1.unwrap_generic(U1, U3).iter().copied().collect(),
            x.v2.unwrap_generic(U3, U3).iter().copied().collect(),
        )
    }

    #[test]
    fn routes_agree_near_threshold() {
        let law = Ogden::ptsx405();
        let mut worst = [0.0f64; 3];
        for &m in &[0.5, 1.0, 1.7, 3.5] {
            for &rel in &[0.5, 0.99, 1.01, 3.0, 100.0] {
                // put q = rel·τ·m², split between the diagonal and the shear
                let d = (rel * SERIES_THRESHOLD).sqrt() * m;
                let phi = 0.7f64;
                let c = [m + d * phi.cos(), m - d * phi.cos(), d * phi.sin()];
                let (a, _) = power_sums_with(&law, dual_c(c), Route::Sqrt);
                let (b, _) = power_sums_with(&law, dual_c(c), Route::Series);
                for (x, y) in a.iter().zip(&b) {
                    let (xa, ga, ha) = parts(x);
                    let (xb, gb, hb) = parts(y);
                    let hscale = hb.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                    let gscale = gb.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                    // value: both exact to rounding; gradient: the d-dependent part is O(d) and loses m/d ≤ 1.5e3
                    assert_relative_eq!(xa, xb, max_relative = 1e-14);
                    worst[0] = worst[0].max((xa - xb).abs() / xb.abs());
                    for (u, v) in ga.iter().zip(&gb) {
                        worst[1] = worst[1].max((u - v).abs() / gscale);
                    }
                    for (u, v) in ha.iter().zip(&hb) {
                        worst[2] = worst[2].max((u - v).abs() / hscale);
                    }
                    for (u, v) in ga.iter().zip(&gb) {
                        assert!((u - v).abs() < 1e-12 * gscale, "m {m} rel {rel}: {u} {v}");
                    }
                    // Hessian: sqrt-route cancellation ε·m/d ≤ 2e-16/sqrt(0.5e-6) ≈ 3e-13 (observed
                    // 1.1e-13); series truncation even at rel = 100 is ~k²|c5/c1| r⁴ ≈ 1e-15.
                    // Keeping 3 series terms instead of 5 fails this by 2.6e-11.
                    for (u, v) in ha.iter().zip(&hb) {
                        assert!((u - v).abs() < 1e-12 * hscale, "m {m} rel {rel}: {u} {v}");
                    }
                }
            }
        }
        println!(
            "sqrt vs series route, worst relative difference (value, grad, hess): {:e} {:e} {:e}",
            worst[0], worst[1], worst[2]
        );
    }

    #[test]
    fn series_exact_for_neo_hookean_exponent() {
        // α = 2: S = λ1² + λ2² = tr C = 2m exactly, so every c_k with k ≥ 1 vanishes
        let law = Ogden::new(vec![1.0], vec![2.0], vec![0.1]).unwrap();
        let (s, _) = power_sums_with(&law, [1.3, 1.1, 0.2], Route::Series);
        assert_relative_eq!(s[0], 2.4, max_relative = 1e-15);
    }

    #[test]
    fn sums_match_eigen_decomposition() {
        let law = Ogden::ptsx405();
        let c = [1.8, 0.7, 0.3];
        let (l1sq, l2sq) = principal_squares(c);
        let eig = nalgebra::Matrix2::new(c[0], c[2], c[2], c[1]).symmetric_eigenvalues();
        assert_relative_eq!(l1sq + l2sq, eig.sum(), max_relative = 1e-14);
        assert_relative_eq!(l1sq * l2sq, eig.product(), max_relative = 1e-14);
        let (s, ln_det) = power_sums(&law, c);
        assert_relative_eq!(ln_det.exp(), l1sq * l2sq, max_relative = 1e-14);
        for (t, s) in law.terms().iter().zip(s) {
            let expected = l1sq.powf(t.half) + l2sq.powf(t.half);
            // independent route (eigen-solver + powf); both are a few roundings deep
            assert_relative_eq!(s, expected, max_relative = 1e-13);
        }
    }
}
