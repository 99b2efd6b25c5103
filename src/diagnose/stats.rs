//! The few distribution functions the diagnosis needs, written out (no statistics crate).
//!
//! Regularised upper incomplete gamma Q(a, x) = Γ(a, x)/Γ(a): for x < a + 1 the series
//!   P(a, x) = e^{−x} x^a / Γ(a+1) · Σ_n x^n / ((a+1)…(a+n)),  Q = 1 − P;
//! otherwise the continued fraction
//!   Q(a, x) = e^{−x} x^a / Γ(a) · 1/(x+1−a − 1(1−a)/(x+3−a − 2(2−a)/(x+5−a − …)))
//! evaluated by the modified Lentz method. Γ(a) is only needed at half-integers
//! a = k/2 (χ² with k degrees of freedom), where the recursion Γ(a+1) = aΓ(a) from
//! Γ(1/2) = √π and Γ(1) = 1 is exact.
//! Then: χ²_k survival = Q(k/2, x/2); the standard normal's lower tail
//! Φ(z) = ½ Q(1/2, z²/2) for z ≤ 0 (erfc(t) = Q(1/2, t²)).

/// ln Γ(a) for a = k/2, k ≥ 1 (exact recursion).
fn ln_gamma_half_integer(a: f64) -> f64 {
    let twice = (2.0 * a).round();
    debug_assert!((2.0 * a - twice).abs() < 1e-12 && twice >= 1.0);
    let (mut x, mut value) = if twice as i64 % 2 == 1 {
        (0.5, 0.5 * std::f64::consts::PI.ln())
    } else {
        (1.0, 0.0)
    };
    while x < a - 0.25 {
        value += x.ln();
        x += 1.0;
    }
    value
}

/// Q(a, x) for a half-integer a > 0 and x ≥ 0.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let prefactor = (-x + a * x.ln() - ln_gamma_half_integer(a)).exp();
    if x < a + 1.0 {
        // Series for P(a, x) = prefactor/a · Σ x^n/((a+1)…(a+n)).
        let (mut term, mut sum, mut n) = (1.0 / a, 1.0 / a, a);
        for _ in 0..500 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < 1e-16 * sum.abs() {
                break;
            }
        }
        (1.0 - prefactor * sum).clamp(0.0, 1.0)
    } else {
        // Lentz: b_0 = x + 1 − a, a_n = −n(n − a), b_n = x + 2n + 1 − a.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..500 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (prefactor * h).clamp(0.0, 1.0)
    }
}

/// P(χ²_k > x).
pub fn chi2_sf(x: f64, k: usize) -> f64 {
    gamma_q(0.5 * k.max(1) as f64, 0.5 * x.max(0.0))
}

/// P(χ'²_q(λ) > x) for the noncentral χ² (a test statistic when the residuals carry a
/// known bias b, λ = |projected b|²): the Poisson mixture
///   Σ_j e^{−λ/2} (λ/2)^j / j! · Q(q/2 + j, x/2).
pub fn noncentral_chi2_sf(x: f64, q: usize, lambda: f64) -> f64 {
    if lambda.is_nan() || lambda <= 0.0 {
        return chi2_sf(x, q);
    }
    let half = 0.5 * lambda;
    let j_max = (half + 12.0 * half.sqrt() + 30.0) as usize;
    let mut log_factorial = 0.0;
    let mut sum = 0.0;
    for j in 0..=j_max {
        if j > 0 {
            log_factorial += (j as f64).ln();
        }
        let weight = (-half + j as f64 * half.ln() - log_factorial).exp();
        sum += weight * gamma_q(0.5 * q.max(1) as f64 + j as f64, 0.5 * x.max(0.0));
    }
    sum.clamp(0.0, 1.0)
}

/// Standard normal distribution function Φ(z).
pub fn normal_cdf(z: f64) -> f64 {
    let tail = 0.5 * gamma_q(0.5, 0.5 * z * z);
    if z <= 0.0 {
        tail
    } else {
        1.0 - tail
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_quantiles() {
        // Tabulated: χ²_1 3.841 → 0.05, χ²_1 6.635 → 0.01, χ²_2 5.991 → 0.05,
        // χ²_10 18.307 → 0.05, χ²_100 124.342 → 0.05; Φ(−1.96) = 0.025.
        for (x, k, p) in [
            (3.841459, 1, 0.05),
            (6.634897, 1, 0.01),
            (5.991465, 2, 0.05),
            (18.307038, 10, 0.05),
            (124.342113, 100, 0.05),
            (0.454936, 1, 0.5),
        ] {
            let q = chi2_sf(x, k);
            assert!((q - p).abs() < 1e-6, "χ²_{k}({x}) = {q}, expected {p}");
        }
        assert!((normal_cdf(-1.959964) - 0.025).abs() < 1e-7);
        assert!((normal_cdf(1.0) - 0.841344746).abs() < 1e-8);
        assert_eq!(chi2_sf(0.0, 3), 1.0);
    }

    #[test]
    fn noncentral_chi2_with_one_degree_is_a_shifted_normal() {
        // χ'²_1(λ) is (Z + √λ)²: P(> x) = Φ(−√x − √λ) + 1 − Φ(√x − √λ).
        for (x, lambda) in [(10.0f64, 4.0f64), (3.0, 0.5), (60.0, 40.0)] {
            let (a, b) = (x.sqrt(), lambda.sqrt());
            let exact = normal_cdf(-a - b) + 1.0 - normal_cdf(a - b);
            let q = noncentral_chi2_sf(x, 1, lambda);
            assert!((q - exact).abs() < 1e-9, "{x} {lambda}: {q} vs {exact}");
        }
        assert_eq!(noncentral_chi2_sf(5.0, 2, 0.0), chi2_sf(5.0, 2));
    }
}
