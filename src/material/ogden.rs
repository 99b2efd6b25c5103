//! Compressible N-term Ogden law in the Abaqus form.
//!
//! U(λ1,λ2,λ3) = Σ_i 2μ_i/α_i² (λ̄1^α_i + λ̄2^α_i + λ̄3^α_i − 3) + Σ_n (J − 1)^(2n) / D_n
//!
//! with λ̄_k = J^(−1/3) λ_k and J = λ1 λ2 λ3; energy per reference volume (MPa).
//! A term with D_n = 0 is absent (it is not an incompressibility constraint).
//!
//! Small strain, λ_k = exp(ε_k): write ε = e + (tr ε/3)(1,1,1) with Σ e_k = 0.
//! Since λ̄_k = exp(e_k), λ̄_k^α = 1 + α e_k + α² e_k²/2 + O(ε³) and the linear
//! terms cancel, so the deviatoric part is Σ_i μ_i Σ_k e_k² = μ0 e:e, i.e. the
//! initial shear modulus is μ0 = Σ_i μ_i (not Σ μ_i α_i / 2, which belongs to
//! the μ_i/α_i normalisation). The volumetric part is (tr ε)²/D_1 = K (tr ε)²/2,
//! so K = 2/D_1. [`Ogden::initial_shear_modulus`] evaluates μ0 from the
//! energy's exact second derivative along the isochoric path
//! λ = (e^s, e^−s, 1), where U = 2 μ0 s² + O(s⁴) (U is even in s there).
//! Then E = 9Kμ0/(3K + μ0) and ν = (3K − 2μ0)/(2(3K + μ0)).

use crate::material::{DualScalar, MaterialError};
use num_dual::{second_derivative, Dual2_64, DualNum};

/// Number of terms k = 0..N_SERIES-1 kept in the even Taylor series of
/// [`crate::material::spectral`]; see there for the truncation argument.
pub(crate) const N_SERIES: usize = 5;

/// One deviatoric term, with the constants the hot loops need precomputed.
#[derive(Clone, Debug)]
pub(crate) struct Term {
    /// 2 μ_i / α_i²
    pub(crate) k: f64,
    pub(crate) alpha: f64,
    /// α_i / 3, the exponent of J in J^(−α/3)
    pub(crate) third: f64,
    /// α_i / 2, the exponent of an eigenvalue of C
    pub(crate) half: f64,
    /// c_k = β(β−1)…(β−2k+1)/(2k)!, β = α/2: the series of f(m+d)+f(m−d)
    pub(crate) series: [f64; N_SERIES],
}

/// Compressible Ogden law; see the module documentation for the energy.
#[derive(Clone, Debug)]
pub struct Ogden {
    mu: Vec<f64>,
    alpha: Vec<f64>,
    d: Vec<f64>,
    terms: Vec<Term>,
    /// (2n, 1/D_n) for every D_n > 0
    vol: Vec<(i32, f64)>,
    mu0: f64,
}

impl Ogden {
    /// Validates and builds the law. `mu` (MPa) and `alpha` must have the same
    /// non-zero length; `d` (1/MPa) may be shorter, with `d[0] > 0` and the
    /// others >= 0 (zero entries are absent terms).
    pub fn new(mu: Vec<f64>, alpha: Vec<f64>, d: Vec<f64>) -> Result<Ogden, MaterialError> {
        if mu.is_empty() {
            return Err(MaterialError::NoTerms);
        }
        if mu.len() != alpha.len() {
            return Err(MaterialError::LengthMismatch {
                mu: mu.len(),
                alpha: alpha.len(),
            });
        }
        if d.is_empty() {
            return Err(MaterialError::MissingD);
        }
        if d.len() > mu.len() {
            return Err(MaterialError::TooManyD {
                d: d.len(),
                terms: mu.len(),
            });
        }
        for (name, values) in [("mu", &mu), ("alpha", &alpha), ("d", &d)] {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(MaterialError::NonFinite { name, index, value });
            }
        }
        if let Some(index) = alpha.iter().position(|&a| a == 0.0) {
            return Err(MaterialError::ZeroAlpha { index });
        }
        if let Some((index, &value)) = d.iter().enumerate().find(|(_, &v)| v < 0.0) {
            return Err(MaterialError::NegativeD { index, value });
        }
        if d[0] <= 0.0 {
            return Err(MaterialError::NotCompressible { value: d[0] });
        }
        let sum: f64 = mu.iter().sum();
        if sum <= 0.0 {
            return Err(MaterialError::NonPositiveShear { sum });
        }

        let terms = mu
            .iter()
            .zip(&alpha)
            .map(|(&m, &a)| {
                let beta = 0.5 * a;
                let mut series = [1.0; N_SERIES];
                for k in 1..N_SERIES {
                    let j = (2 * k) as f64;
                    series[k] = series[k - 1] * (beta - j + 2.0) * (beta - j + 1.0) / ((j - 1.0) * j);
                }
                Term {
                    k: 2.0 * m / (a * a),
                    alpha: a,
                    third: a / 3.0,
                    half: beta,
                    series,
                }
            })
            .collect();
        let vol = d
            .iter()
            .enumerate()
            .filter(|(_, &v)| v > 0.0)
            .map(|(n, &v)| (2 * (n as i32 + 1), 1.0 / v))
            .collect();
        let mut law = Ogden {
            mu,
            alpha,
            d,
            terms,
            vol,
            mu0: f64::NAN,
        };
        law.mu0 = law.shear_modulus_from_energy();
        Ok(law)
    }

    /// PTS-X405 balloon wall, the study's Table 1 (μ0 = Σ μ_i = 77.04 MPa).
    pub fn ptsx405() -> Ogden {
        Ogden::new(
            vec![-1183.29, 470.70, 789.63],
            vec![-2.73, -0.74, -4.96],
            vec![0.0056, 0.0, 0.0],
        )
        .expect("Table 1 constants are valid")
    }

    pub fn mu(&self) -> &[f64] {
        &self.mu
    }

    pub fn alpha(&self) -> &[f64] {
        &self.alpha
    }

    pub fn d(&self) -> &[f64] {
        &self.d
    }

    /// μ0 from d²U/ds² = 4 μ0 along λ = (e^s, e^−s, 1) at s = 0; equals Σ μ_i.
    pub fn initial_shear_modulus(&self) -> f64 {
        self.mu0
    }

    /// K = 2/D_1 (MPa).
    pub fn bulk_modulus(&self) -> f64 {
        2.0 / self.d[0]
    }

    /// Small-strain Young's modulus E = 9Kμ0/(3K + μ0).
    pub fn youngs_modulus(&self) -> f64 {
        let (k, g) = (self.bulk_modulus(), self.mu0);
        9.0 * k * g / (3.0 * k + g)
    }

    /// Small-strain Poisson ratio ν = (3K − 2μ0)/(2(3K + μ0)).
    pub fn poisson_ratio(&self) -> f64 {
        let (k, g) = (self.bulk_modulus(), self.mu0);
        (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))
    }

    fn shear_modulus_from_energy(&self) -> f64 {
        let (_, _, d2) = second_derivative(
            |s: Dual2_64| self.energy_principal([s.exp(), (-s).exp(), Dual2_64::from(1.0)]),
            0.0,
        );
        0.25 * d2
    }

    pub(crate) fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// Strain energy per reference volume from the three principal stretches.
    pub fn energy_principal<D: DualScalar>(&self, l: [D; 3]) -> D {
        let ln_l = l.map(|x| x.ln());
        let ln_jac = ln_l[0] + ln_l[1] + ln_l[2];
        let mut u = self.volumetric(ln_jac).0;
        for t in &self.terms {
            // λ̄_k^α = exp(α (ln λ_k − ln J / 3))
            let sum = (ln_l[0] * t.alpha).exp() + (ln_l[1] * t.alpha).exp() + (ln_l[2] * t.alpha).exp();
            u += ((ln_jac * (-t.third)).exp() * sum - 3.0) * t.k;
        }
        u
    }

    /// V = Σ (J−1)^(2n)/D_n and its first two derivatives with respect to ln J,
    /// i.e. (V, J V', J V' + J² V''). J − 1 = expm1(ln J) keeps full relative
    /// accuracy near the reference, where V is a tiny difference otherwise.
    pub(crate) fn volumetric<D: DualScalar>(&self, ln_jac: D) -> (D, D, D) {
        let w = ln_jac.exp_m1();
        let jac = w + 1.0;
        let zero = D::from(0.0);
        let (mut v, mut dv, mut ddv) = (zero, zero, zero);
        for &(p, inv_d) in &self.vol {
            let wp2 = w.powi(p - 2);
            v += wp2 * w * w * inv_d;
            dv += wp2 * w * (p as f64 * inv_d);
            ddv += wp2 * ((p * (p - 1)) as f64 * inv_d);
        }
        let jdv = jac * dv;
        (v, jdv, jdv + jac * jac * ddv)
    }

    /// J V'(J) = dV/d ln J alone, for the dual Newton steps.
    pub(crate) fn volumetric_slope<D: DualScalar>(&self, ln_jac: D) -> D {
        let w = ln_jac.exp_m1();
        let mut dv = D::from(0.0);
        for &(p, inv_d) in &self.vol {
            dv += w.powi(p - 1) * (p as f64 * inv_d);
        }
        dv * (w + 1.0)
    }

    /// W_ps(c): plane-stress energy of the in-plane tensor c = (C11, C22, C12),
    /// without wrinkling relaxation.
    pub fn plane_stress_energy<D: DualScalar>(&self, c: [D; 3]) -> D {
        let problem = self.plane_stress_problem(c);
        let x = problem.solve();
        problem.energy(x)
    }

    /// Through-thickness stretch λ3 of the plane-stress state, with exact first
    /// and second derivatives when `D` is a dual number.
    pub fn plane_stress_stretch<D: DualScalar>(&self, c: [D; 3]) -> D {
        self.plane_stress_problem(c).solve().exp()
    }

    /// W_ps from the principal in-plane stretches (either order), for the
    /// closed-form sphere and cylinder solutions. No relaxation.
    pub fn plane_stress_principal<D: DualScalar>(&self, l1: D, l2: D) -> D {
        let (ln1, ln2) = (l1.ln(), l2.ln());
        let a = self
            .terms
            .iter()
            .map(|t| (ln1 * t.alpha).exp() + (ln2 * t.alpha).exp())
            .collect();
        let problem = crate::material::reduced::Reduced::plane_stress(self, ln1 + ln2, a);
        let x = problem.solve();
        problem.energy(x)
    }

    /// W_uni(λ1) = U(λ1, t, t), t = natural width (zero lateral stress).
    pub fn uniaxial_energy<D: DualScalar>(&self, l1: D) -> D {
        let problem = crate::material::reduced::Reduced::uniaxial(self, l1.ln());
        let x = problem.solve();
        problem.energy(x)
    }

    /// Natural width t(λ1): lateral stretch in uniaxial tension, ∂U/∂λ2(λ1,t,t) = 0.
    pub fn natural_width<D: DualScalar>(&self, l1: D) -> D {
        crate::material::reduced::Reduced::uniaxial(self, l1.ln()).solve().exp()
    }

    fn plane_stress_problem<D: DualScalar>(&self, c: [D; 3]) -> crate::material::reduced::Reduced<'_, D> {
        let (a, ln_det) = crate::material::spectral::power_sums(self, c);
        crate::material::reduced::Reduced::plane_stress(self, ln_det * 0.5, a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use num_dual::Dual64;

    #[test]
    fn table1_moduli() {
        let law = Ogden::ptsx405();
        let sum: f64 = law.mu().iter().sum();
        // exact dual second derivative vs a 3-term sum of O(1e3) numbers: rounding ~1e-13 relative
        assert_relative_eq!(law.initial_shear_modulus(), sum, max_relative = 1e-12);
        assert_relative_eq!(law.initial_shear_modulus(), 77.04, max_relative = 1e-12);
        // the rejected normalisation Σ μ_i α_i / 2 differs by far more than any rounding
        let wrong: f64 = law.mu().iter().zip(law.alpha()).map(|(m, a)| 0.5 * m * a).sum();
        assert!((wrong - sum).abs() > 1.0);
        assert_relative_eq!(law.bulk_modulus(), 2.0 / 0.0056, max_relative = 1e-15);
    }

    #[test]
    fn bulk_modulus_from_energy() {
        // λ_k = e^s: tr ε = 3s, U = K (3s)²/2 + O(s³), so d²U/ds² = 9K at s = 0
        let law = Ogden::ptsx405();
        let (_, d1, d2) = second_derivative(|s: Dual2_64| law.energy_principal([s.exp(), s.exp(), s.exp()]), 0.0);
        // stress-free reference: the slope is a sum of O(1e3) terms cancelling to zero
        assert!(d1.abs() < 1e-11);
        assert_relative_eq!(d2 / 9.0, law.bulk_modulus(), max_relative = 1e-12);
    }

    #[test]
    fn reference_is_stress_free() {
        let law = Ogden::ptsx405();
        let one = Dual64::from(1.0);
        for k in 0..3 {
            let mut l = [one; 3];
            l[k] = Dual64::from(1.0).derivative();
            let u = law.energy_principal(l);
            // U and ∂U/∂λ_k vanish exactly in exact arithmetic; rounding of O(1e3) terms
            assert!(u.re.abs() < 1e-12 && u.eps.abs() < 1e-11, "{u}");
        }
    }

    #[test]
    fn absent_volumetric_terms_are_not_stiff() {
        // D = [D1, 0] must equal D = [D1]: the zero entry is an absent term
        let a = Ogden::new(vec![1.0, 2.0], vec![2.0, -2.0], vec![0.01, 0.0]).unwrap();
        let b = Ogden::new(vec![1.0, 2.0], vec![2.0, -2.0], vec![0.01]).unwrap();
        let l = [1.3, 0.9, 1.1];
        assert_eq!(a.energy_principal(l), b.energy_principal(l));
        // and D2 > 0 adds exactly (J−1)^4/D2
        let c = Ogden::new(vec![1.0, 2.0], vec![2.0, -2.0], vec![0.01, 0.5]).unwrap();
        let j: f64 = l.iter().product();
        assert_relative_eq!(
            c.energy_principal(l) - b.energy_principal(l),
            (j - 1.0).powi(4) / 0.5,
            max_relative = 1e-12
        );
    }

    #[test]
    fn neo_hookean_special_case() {
        // α = 2: U = (μ/2)(Ī1 − 3) + (J−1)²/D, the compressible neo-Hookean form (C10 = μ/2)
        let (mu, d) = (3.0, 0.1);
        let law = Ogden::new(vec![mu], vec![2.0], vec![d]).unwrap();
        let l: [f64; 3] = [1.4, 0.8, 1.05];
        let j: f64 = l.iter().product();
        let i1bar = j.powf(-2.0 / 3.0) * l.iter().map(|x| x * x).sum::<f64>();
        let expected = 0.5 * mu * (i1bar - 3.0) + (j - 1.0).powi(2) / d;
        assert_relative_eq!(law.energy_principal(l), expected, max_relative = 1e-13);
    }

    #[test]
    fn validation_errors() {
        use MaterialError::*;
        let ok = || (vec![1.0, 2.0], vec![2.0, -2.0], vec![0.01]);
        let check = |mu: Vec<f64>, alpha: Vec<f64>, d: Vec<f64>, expected: MaterialError| {
            let err = Ogden::new(mu, alpha, d).unwrap_err();
            assert_eq!(err, expected);
            assert!(err.to_string().starts_with("balloon.ogden."), "{err}");
        };
        let (mu, alpha, d) = ok();
        assert!(Ogden::new(mu, alpha, d).is_ok());
        check(vec![], vec![], vec![0.01], NoTerms);
        check(
            vec![1.0],
            vec![2.0, 3.0],
            vec![0.01],
            LengthMismatch { mu: 1, alpha: 2 },
        );
        check(vec![1.0], vec![2.0], vec![], MissingD);
        check(vec![1.0], vec![2.0], vec![0.01, 0.0], TooManyD { d: 2, terms: 1 });
        let (_, alpha, d) = ok();
        // NaN != NaN, so this one is matched structurally
        let err = Ogden::new(vec![1.0, f64::NAN], alpha, d).unwrap_err();
        assert!(matches!(
            err,
            NonFinite {
                name: "mu",
                index: 1,
                ..
            }
        ));
        let (mu, _, d) = ok();
        check(mu, vec![2.0, 0.0], d, ZeroAlpha { index: 1 });
        let (mu, alpha, _) = ok();
        check(
            mu.clone(),
            alpha.clone(),
            vec![0.01, -1.0],
            NegativeD { index: 1, value: -1.0 },
        );
        check(mu, alpha, vec![0.0, 1.0], NotCompressible { value: 0.0 });
        let (_, alpha, d) = ok();
        check(vec![1.0, -1.0], alpha, d, NonPositiveShear { sum: 0.0 });
        assert_eq!(
            Ogden::new(vec![1.0, 2.0], vec![2.0, 0.0], vec![0.01])
                .unwrap_err()
                .to_string(),
            "balloon.ogden.alpha[1] must be non-zero"
        );
        let err = Ogden::new(vec![1.0], vec![f64::INFINITY], vec![0.01]).unwrap_err();
        assert_eq!(err.to_string(), "balloon.ogden.alpha[0] = inf must be finite");
    }
}
