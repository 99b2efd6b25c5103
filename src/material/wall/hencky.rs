//! Hencky (logarithmic-strain) energy without eigenvalues.
//!
//!   W = μ |dev ln U|² + (κ/2)(ln J)²,   |dev ln U|² = ¼ tr((ln C̄)²),  C̄ = J^(−2/3) C,
//!   (ln J)² = ¼ (ln det C)².
//!
//! Gregory's series ln a = 2 artanh y, y = (a − 1)/(a + 1), applied to the matrix
//! C̄ (which commutes with I) gives ln C̄ = 2 artanh Y with the symmetric
//!
//!   Y = (C̄ − I)(C̄ + I)⁻¹,   eigenvalues y_i = (λ̄_i² − 1)/(λ̄_i² + 1) ∈ (−1, 1).
//!
//! Squaring the series termwise (a Cauchy product), artanh(y)² = Σ_{n≥1} b_n y^(2n) with
//! b_n = Σ_{k+l=n−1} 1/((2k+1)(2l+1)) (b_1 = 1, b_2 = 2/3, b_3 = 23/45, …; all b_n ≤ 1), so
//!
//!   |dev ln U|² = tr(artanh(Y)²) = Σ_{n=1}^{N} b_n p_n,   p_n = tr(Z^n),  Z = Y².
//!
//! Only invariants are needed. From the invariants (J1, J2, J3) of B = C̄ − I follow those
//! of Y (a Möbius function of B, see [`dev_from_invariants`]), then those of Z
//! (e1, e2, e3), and the power sums by Newton's identities
//!   p1 = e1,  p2 = e1² − 2 e2,  p3 = e1 p2 − e2 p1 + 3 e3,  p_n = e1 p_{n−1} − e2 p_{n−2} + e3 p_{n−3},
//! three multiplications per term. The recurrence's characteristic roots are the
//! eigenvalues z_i ∈ [0, 1) of Z, so rounding errors decay rather than grow. Everything is
//! a rational function of the entries of C, hence value, gradient and Hessian are exact (to
//! truncation) at coincident eigenvalues, in particular at C = I where B = Y = 0.
//!
//! Cost: the series is a function of the three numbers (J1, J2, J3) only. For scalars that
//! carry at most second derivatives it is evaluated on three-variable second-order duals
//! and composed with the D-valued invariants through its second-order Taylor polynomial,
//!   f(J) = f(J0) + f'(J0)·δ + ½ δᵀ f''(J0) δ,  δ = J − J0 (zero real part),
//! which is exact for such scalars; higher-order scalars run the series in D directly.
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
use nalgebra::{U1, U3};
use num_dual::{Dual2SVec64, DualNum};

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

/// b_n, n = 1..=N, at index n − 1 (also used by `closed_form`).
pub(super) const B: [f64; TERMS] = coefficients();

/// |dev ln U|² = ¼ tr((ln C̄)²) for C with determinant `det` (> 0, checked by the caller).
pub fn dev_log_norm_sq<D: DualNum<Primitive = f64> + Copy>(c: [D; 6], det: D) -> Result<D, WallError> {
    let j = shifted_invariants(c, det);
    if D::NDERIV > 2 {
        return dev_from_invariants(j);
    }
    // Second-order Taylor composition: exact for every scalar that carries at most second
    // derivatives (f64, Dual, Dual2, HyperDual and their vector forms), and the series runs
    // on three-variable duals instead of D.
    let j0 = j.map(|v| v.re());
    let inner = dev_from_invariants(std::array::from_fn(|k| Dual2SVec64::<3>::from_re(j0[k]).derivative(k)))?;
    let g = inner.v1.unwrap_generic(U1, U3);
    let h = inner.v2.unwrap_generic(U3, U3);
    let d: [D; 3] = std::array::from_fn(|k| j[k] - j0[k]);
    let mut out = D::from(inner.re);
    for k in 0..3 {
        let mut lin = D::from(g[k]) + d[k] * (0.5 * h[(k, k)]);
        for l in k + 1..3 {
            lin += d[l] * h[(k, l)];
        }
        out += d[k] * lin;
    }
    Ok(out)
}

/// (J1, J2, J3), the invariants of B = C̄ − I = s (C − I) + (s − 1) I, s = (det C)^(−1/3).
///
/// Working with B rather than C̄ keeps the relative accuracy of small strains, which the
/// invariants of C̄ (all ≈ 3) would lose to cancellation; the rounding of s − 1 is
/// isotropic and so does not reach the deviatoric energy at first order.
pub fn shifted_invariants<D: DualNum<Primitive = f64> + Copy>(c: [D; 6], det: D) -> [D; 3] {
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
    let j1 = sym::trace(b);
    [j1, (j1 * j1 - sym::frobenius_sq(b)) * 0.5, sym::det(b)]
}

/// Σ b_n tr(Z^n) from the invariants of B, with the validity check.
///
/// y_i = β_i/(β_i + 2) for the eigenvalues β_i of B, so the characteristic polynomial of
/// Y is Π((y − 1) β_i + 2y)/det(B + 2I), whose coefficients give
///   k = det(B + 2I) = 8 + 4 J1 + 2 J2 + J3,
///   s1 = tr Y = (4 J1 + 4 J2 + 3 J3)/k,  s2 = (2 J2 + 3 J3)/k,  s3 = det Y = J3/k,
/// and z_i = y_i²: e1 = s1² − 2 s2, e2 = s2² − 2 s1 s3, e3 = s3² (no cancellation: J2 ≤ 0
/// carries the leading order, J1 = −J2 − J3 is of second order since det C̄ = 1).
pub fn dev_from_invariants<T: DualNum<Primitive = f64> + Copy>(j: [T; 3]) -> Result<T, WallError> {
    let inv_k = (j[0] * 4.0 + j[1] * 2.0 + j[2] + 8.0).recip();
    let s1 = (j[0] * 4.0 + j[1] * 4.0 + j[2] * 3.0) * inv_k;
    let s2 = (j[1] * 2.0 + j[2] * 3.0) * inv_k;
    let s3 = j[2] * inv_k;
    let e1 = s1 * s1 - s2 * 2.0;
    let e2 = s2 * s2 - s1 * s3 * 2.0;
    let e3 = s3 * s3;
    let p2 = e1 * e1 - e2 * 2.0;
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

/// The isochoric part μ |dev ln U|² (a function of C̄ only).
pub fn isochoric<D: DualNum<Primitive = f64> + Copy>(mu: f64, c: [D; 6], det: D) -> Result<D, WallError> {
    Ok(dev_log_norm_sq(c, det)? * mu)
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
            let exact: f64 = 0.25
                * [a, 1.0 / l, 1.0 / l]
                    .iter()
                    .map(|v| (v / det.cbrt()).ln().powi(2))
                    .sum::<f64>();
            let got = dev_log_norm_sq(c, det).unwrap();
            // f64 rounding of the inputs' logarithms: a few ulp of the result.
            assert!(
                (got - exact).abs() <= 1e-14 * exact.max(1e-300),
                "λ = {l}: {got} vs {exact}"
            );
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
