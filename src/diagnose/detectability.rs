//! What a recording can see: the smallest size of each candidate effect that the gate
//! would name with probability `DETECTION_POWER`.
//!
//! Linearised at the candidate's refit (weighted residuals r, Jacobian J = [J_b | J_c],
//! the baseline's k_b columns first). A true effect δ along the candidate's parameter i
//! moves the data by δ j_i; the baseline's parameters absorb its part in span(J_b), and
//! the refit recovers the rest, so the likelihood ratio's noncentrality is
//!   μ(δ) = δ² g_i / s²,   g_i = |(I − P_b) j_i|²,
//! s² the refit's residual variance (the LR's own scale). The gate names the candidate
//! when LR > c, where c is the (1 − α/m) quantile of χ'²_q(λ) with λ the mesh allowance
//! (`discretisation`), so the power at δ is P(χ'²_q(μ(δ)) > c) and the detectable size
//!   δ* = s √(μ* / g_i),   P(χ'²_q(μ*) > c) = DETECTION_POWER.
//! The mesh error's own part of the noncentrality is left out of μ: its sign against the
//! effect's is unknown (it adds on one side of the null and subtracts on the other), and
//! it is already in c.
//!
//! Why: a planted effect smaller than δ* is a miss the data explain, not a wrong verdict;
//! an effect that E absorbs (g ≈ 0, a perivascular support seen only at the centre's
//! diameter) has δ* far beyond any realistic size, and the report says so instead of
//! implying that "none" means "absent".

use super::discretisation::explained;
use super::stats::noncentral_chi2_sf;
use nalgebra::{DMatrix, DVector};

/// The power at which a size counts as detectable (the conventional 80 %).
pub const DETECTION_POWER: f64 = 0.8;

/// c with P(χ'²_q(λ) > c) = `level`: bisection on the monotone tail.
pub fn critical_lr(q: usize, lambda: f64, level: f64) -> f64 {
    let tail = |c: f64| noncentral_chi2_sf(c, q, lambda) - level;
    let mut hi = (q as f64 + lambda.max(0.0)) * 2.0 + 10.0;
    while tail(hi) > 0.0 && hi < 1e8 {
        hi *= 2.0;
    }
    bisect(tail, 0.0, hi)
}

/// μ with P(χ'²_q(μ) > c) = `power`: bisection (the tail grows with μ).
pub fn noncentrality_for_power(q: usize, c: f64, power: f64) -> f64 {
    let shortfall = |mu: f64| power - noncentral_chi2_sf(c, q, mu);
    let mut hi = (c.sqrt() + 4.0).powi(2) + q as f64;
    while shortfall(hi) > 0.0 && hi < 1e8 {
        hi *= 2.0;
    }
    bisect(shortfall, 0.0, hi)
}

/// The root of a function that is positive at `lo` and not positive at `hi`.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    if f(lo) <= 0.0 {
        return lo;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-10 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// g = |(I − P_b) j|²: what of column `col` the baseline's first `k_base` columns cannot
/// absorb (0 when the baseline's normal matrix is singular and absorbs nothing useful).
pub fn unabsorbed(j: &DMatrix<f64>, k_base: usize, col: usize) -> f64 {
    let c: DVector<f64> = j.column(col).into_owned();
    if k_base == 0 {
        return c.norm_squared();
    }
    let base = j.columns(0, k_base).into_owned();
    if (base.transpose() * &base).cholesky().is_none() {
        return 0.0;
    }
    (c.norm_squared() - explained(&base, &c)).max(0.0)
}

/// δ* for the candidate parameter in column `col` (its own unit): the gate has q
/// candidate parameters, mesh allowance `lambda`, level `level` (α/m) and the refit's
/// residual variance `s2`. Infinite when the baseline absorbs the column entirely.
pub fn detectable_size(j: &DMatrix<f64>, k_base: usize, col: usize, q: usize, lambda: f64, level: f64, s2: f64) -> f64 {
    let g = unabsorbed(j, k_base, col);
    if g <= 0.0 || !g.is_finite() {
        return f64::INFINITY;
    }
    let c = critical_lr(q, lambda, level);
    let mu = noncentrality_for_power(q, c, DETECTION_POWER);
    (s2.max(0.0) * mu / g).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::stats::chi2_sf;
    use rand::{rngs::StdRng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    #[test]
    fn critical_value_without_mesh_allowance_is_the_central_quantile() {
        // χ²_1 at 0.05 is 3.8415 (tables); with λ > 0 the quantile moves up.
        let c = critical_lr(1, 0.0, 0.05);
        assert!((c - 3.841459).abs() < 1e-5, "{c}");
        assert!((chi2_sf(c, 1) - 0.05).abs() < 1e-9);
        assert!(critical_lr(1, 4.0, 0.05) > c + 3.0);
        let c2 = critical_lr(2, 2.5, 0.01);
        assert!((noncentral_chi2_sf(c2, 2, 2.5) - 0.01).abs() < 1e-9);
    }

    #[test]
    fn power_noncentrality_matches_the_shifted_normal_for_one_degree() {
        // q = 1: LR = (Z + √μ)², so P(LR > c) ≈ Φ(√μ − √c) once √μ ≫ 0 (the far tail
        // Φ(−√c − √μ) is below 1e-6 here): √μ* = √c + z_0.8, z_0.8 = 0.841621.
        let c = critical_lr(1, 0.0, 0.05 / 8.0);
        let mu = noncentrality_for_power(1, c, 0.8);
        let expected = (c.sqrt() + 0.841621).powi(2);
        assert!((mu - expected).abs() < 1e-4 * expected, "{mu} vs {expected}");
    }

    /// A linear Gaussian model y = J θ + σ ε with a baseline column and a candidate column
    /// that overlap (cos 0.6). With the effect planted at δ*, the F-form LR against c passes
    /// with probability 0.8; the Monte-Carlo estimate over 4000 draws has a standard error
    /// √(0.8·0.2/4000) = 0.0063 and the F form's s² (n − k = 98 degrees) moves the power by
    /// ~0.01, so |estimate − 0.8| < 0.035 (>4 standard errors plus that shift).
    #[test]
    fn an_effect_planted_at_the_detectable_size_is_named_four_times_in_five() {
        let n = 100;
        let j = DMatrix::from_fn(n, 2, |i, k| {
            let t = i as f64 / n as f64;
            if k == 0 {
                1.0
            } else {
                0.6 + 0.8 * (6.0 * t).sin() * std::f64::consts::SQRT_2
            }
        });
        let (q, level, lambda) = (1, 0.05 / 8.0, 0.0);
        let delta = detectable_size(&j, 1, 1, q, lambda, level, 1.0);
        let c = critical_lr(q, lambda, level);
        let mut rng = StdRng::seed_from_u64(12345);
        let unit = Normal::new(0.0, 1.0).unwrap();
        let draws = 4000;
        let mut named = 0;
        for _ in 0..draws {
            let y = DVector::from_fn(n, |i, _| 0.3 + delta * j[(i, 1)] + unit.sample(&mut rng));
            let chi2 = |cols: DMatrix<f64>| -> f64 {
                let beta = (cols.transpose() * &cols)
                    .cholesky()
                    .unwrap()
                    .solve(&(cols.transpose() * &y));
                (&y - &cols * beta).norm_squared()
            };
            let (chi2_b, chi2_c) = (chi2(j.columns(0, 1).into_owned()), chi2(j.clone()));
            let lr = (chi2_b - chi2_c) / (chi2_c / (n - 2) as f64);
            if lr > c {
                named += 1;
            }
        }
        let power = named as f64 / draws as f64;
        assert!((power - DETECTION_POWER).abs() < 0.035, "power {power} at δ* = {delta}");
    }

    #[test]
    fn a_column_the_baseline_absorbs_is_never_detectable() {
        let j = DMatrix::from_fn(10, 2, |i, _| 1.0 + i as f64);
        assert_eq!(unabsorbed(&j, 1, 1), 0.0);
        assert!(detectable_size(&j, 1, 1, 1, 0.0, 0.05, 1.0).is_infinite());
        // Orthogonal columns: nothing absorbed, g = |j|².
        let k = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
        assert!((unabsorbed(&k, 1, 1) - 4.0).abs() < 1e-12);
    }
}
