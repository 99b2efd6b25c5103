//! Hencky (logarithmic-strain) energy without eigenvalues.
//!
//!   W = μ |dev ln U|² + (κ/2)(ln J)²,   |dev ln U|² = ¼ tr((ln C̄)²),  C̄ = J^(−2/3) C,
//!   (ln J)² = ¼ (ln det C)².
//!
//! Gregory's series ln a = 2 artanh y, y = (a − 1)/(a + 1), applied to the matrix
//! C̄ (which commutes with I) gives ln C̄ = 2 artanh Y with the symmetric
//!
//!   Y = (C̄ − I)(C̄ + I)⁻¹ = (C̄ − I) adj(C̄ + I)/det(C̄ + I),   eigenvalues y_i = (λ̄_i² − 1)/(λ̄_i² + 1) ∈ (−1, 1).
//!
//! Squaring the series termwise (a Cauchy product), artanh(y)² = Σ_{n≥1} b_n y^(2n) with
//! b_n = Σ_{k+l=n−1} 1/((2k+1)(2l+1)) (b_1 = 1, b_2 = 2/3, b_3 = 23/45, …; all b_n ≤ 1), so
//!
//!   |dev ln U|² = tr(artanh(Y)²) = Σ_{n=1}^{N} b_n p_n,   p_n = tr(Z^n),  Z = Y².
//!
//! The power sums follow Newton's identities for the invariants of Z
//! (e1 = p1, e2 = (p1² − p2)/2, e3 = det Z):
//!   p3 = e1 p2 − e2 p1 + 3 e3,   p_n = e1 p_{n−1} − e2 p_{n−2} + e3 p_{n−3} (n ≥ 4),
//! three multiplications per term instead of a matrix product. The recurrence's
//! characteristic roots are the eigenvalues z_i ∈ [0, 1) of Z, so rounding errors decay
//! rather than grow. Everything is a rational function of the entries of C, hence value,
//! gradient and Hessian are exact (to truncation) at coincident eigenvalues, in particular
//! at C = I where Y = 0.
//!
//! Truncation, per eigenvalue, with T_N(y) = Σ_{n>N} b_n y^(2n) and ρ = max |y_i|:
//! value ≤ T_N(ρ)/artanh²ρ, gradient ≤ T_N'(ρ)/(artanh²)'(ρ), Hessian ≤ T_N''(ρ)/2 (the
//! divided differences of the spectral Hessian are second derivatives at intermediate
//! points, and (artanh²)'' ≥ 2), relative to the deviatoric part. With N = 28
//! (multiprecision evaluation of the tails):
//!
//! ```text
//!   ρ ≤ 0.486  (λ̄ in [1/1.7, 1.7] ⊃ [0.6, 1.7]):  value 3e-19, gradient 7e-18, Hessian 6e-16
//!   ρ ≤ 0.55   (λ̄ in [0.539, 1.855], the validity range): 3e-16, 7e-15, 7e-13
//! ```
//!
//! Outside the validity range the result is [`WallError::HenckyRange`], not a silently
//! truncated number. The test uses ρ ≤ p_N^(1/2N) (since p_N ≥ ρ^(2N)), which is at most
//! 3^(1/56) − 1 = 2 % above ρ, so every state with ρ ≤ 0.539 passes. The λ̄ are the
//! isochoric stretches; for the near-incompressible wall they are the stretches.

use super::{sym, WallError};
use num_dual::DualNum;

/// Number N of terms of Σ b_n tr(Z^n).
pub const TERMS: usize = 28;

/// Validity range: largest admitted spectral radius of Y.
pub const Y_VALID: f64 = 0.55;

const fn coefficients() -> [f64; TERMS] {
    let mut b = [0.0; TERMS];
    let mut n = 1;
    while n <= TERMS {
        let mut s = 0.0;
        let mut k = 0;
        while k < n {
            s += 1.0 / ((2 * k + 1) * (2 * (n - 1 - k) + 1)) as f64;
            k += 1;
        }
        b[n - 1] = s;
        n += 1;
    }
    b
}

/// b_n, n = 1..=N, at index n − 1.
const B: [f64; TERMS] = coefficients();

/// |dev ln U|² = ¼ tr((ln C̄)²) for C with determinant `det` (> 0, checked by the caller).
pub fn dev_log_norm_sq<D: DualNum<Primitive = f64> + Copy>(c: [D; 6], det: D) -> Result<D, WallError> {
    // C̄ − I = s (C − I) + (s − 1) I keeps the relative accuracy of small strains that
    // I − 2 (C̄ + I)⁻¹ would lose to cancellation; the rounding of s − 1 is isotropic and
    // so does not reach the deviatoric energy at first order (tr Y = O(|Y|³) as det C̄ = 1).
    let s = det.cbrt().recip();
    let s1 = s - 1.0;
    let b = [
        (c[0] - 1.0) * s + s1,
        (c[1] - 1.0) * s + s1,
        (c[2] - 1.0) * s + s1,
        c[3] * s,
        c[4] * s,
        c[5] * s,
    ];
    let a = [b[0] + 2.0, b[1] + 2.0, b[2] + 2.0, b[3], b[4], b[5]];
    let inv_det = sym::det(a).recip();
    let y = sym::product_commuting(b, sym::adjugate(a)).map(|v| v * inv_det);
    let z = sym::square(y);
    let e1 = sym::trace(z);
    let p2 = sym::frobenius_sq(z);
    let e2 = (e1 * e1 - p2) * 0.5;
    let e3 = sym::det(z);
    let p3 = e1 * p2 - e2 * e1 + e3 * 3.0;
    let mut sum = e1 * B[0] + p2 * B[1] + p3 * B[2];
    // (p_{n−3}, p_{n−2}, p_{n−1})
    let (mut q1, mut q2, mut q3) = (e1, p2, p3);
    for &b in &B[3..] {
        let p = e1 * q3 - e2 * q2 + e3 * q1;
        sum += p * b;
        (q1, q2, q3) = (q2, q3, p);
    }
    let bound = q3.re().abs().powf(0.5 / TERMS as f64);
    if bound <= Y_VALID {
        Ok(sum)
    } else {
        Err(WallError::HenckyRange { bound })
    }
}

/// W = μ |dev ln U|² + (κ/8)(ln det C)².
pub fn energy<D: DualNum<Primitive = f64> + Copy>(mu: f64, kappa: f64, c: [D; 6], det: D) -> Result<D, WallError> {
    let ln_det = det.ln();
    Ok(dev_log_norm_sq(c, det)? * mu + ln_det * ln_det * (0.125 * kappa))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_are_the_square_of_the_artanh_series() {
        assert_eq!(B[0], 1.0);
        assert!((B[1] - 2.0 / 3.0).abs() < 1e-16);
        assert!((B[2] - 23.0 / 45.0).abs() < 1e-16);
        // closed form b_n = (H_2n − H_n/2)/n
        for n in 1..=TERMS {
            let h = |m: usize| (1..=m).map(|k| 1.0 / k as f64).sum::<f64>();
            let closed = (h(2 * n) - 0.5 * h(n)) / n as f64;
            assert!((B[n - 1] - closed).abs() < 1e-15 * closed, "b_{n}");
        }
    }

    #[test]
    fn series_matches_the_scalar_logarithm_on_diagonal_states() {
        // Isochoric diag(a, 1/√a, 1/√a) squared stretches: ¼ Σ (ln λ̄_i²)² exactly.
        for &l in &[1.0, 1.0001, 0.9, 1.2, 1.5, 1.7, 1.0 / 1.7, 1.8f64] {
            let a = l * l;
            let c = [a, 1.0 / l, 1.0 / l, 0.0, 0.0, 0.0];
            let det = sym::det(c);
            let exact: f64 = 0.25 * [a, 1.0 / l, 1.0 / l].iter().map(|v| (v / det.cbrt()).ln().powi(2)).sum::<f64>();
            let got = dev_log_norm_sq(c, det).unwrap();
            // f64 rounding of the inputs' logarithms: a few ulp of the result.
            assert!((got - exact).abs() <= 1e-14 * exact.max(1e-300), "λ = {l}: {got} vs {exact}");
        }
    }

    #[test]
    fn states_beyond_the_validity_range_are_errors() {
        let c = [4.0, 0.5, 0.5, 0.0, 0.0, 0.0]; // λ̄1 = 2, y1 = 0.6
        assert!(matches!(
            dev_log_norm_sq(c, sym::det(c)),
            Err(WallError::HenckyRange { .. })
        ));
        let c = [f64::NAN, 1.0, 1.0, 0.0, 0.0, 0.0];
        assert!(dev_log_norm_sq(c, sym::det(c)).is_err());
    }
}
