//! One-parameter reductions of the Ogden energy solved for zero stress.
//!
//! Both membrane sub-problems have the form, with n ∈ {1, 2} and unknown x,
//!
//!   U(x) = Σ_i k_i [P_i (A_i + n E_i) − 3] + V(J),
//!   ln J = ln j + n x,  P_i = J^(−α_i/3),  E_i = e^(α_i x),  k_i = 2μ_i/α_i²,
//!
//! * plane stress (n = 1): x = ln λ3, j = λ1λ2, A_i = λ1^α_i + λ2^α_i;
//! * uniaxial tension (n = 2): x = ln t with λ2 = λ3 = t, j = λ1, A_i = λ1^α_i.
//!
//! Using dP_i/dx = −n (α_i/3) P_i and dE_i/dx = α_i E_i (a_i = α_i/3):
//!
//!   U'(x)  = Σ_i k_i [−n a_i P_i (A_i + n E_i) + n α_i P_i E_i] + n J V'(J)
//!   U''(x) = Σ_i k_i [n² a_i² P_i (A_i + n E_i) + (n α_i² − 2 n² a_i α_i) P_i E_i]
//!            + n² (J V' + J² V'').
//!
//! U'(x) = λ3 ∂U/∂λ3 (n = 1) or 2t ∂U/∂λ2 (n = 2), so U'(x) = 0 is the
//! zero-stress condition. The root is found in f64 by Newton's method on x
//! (log-stretch keeps it positive and makes U' closer to linear), safeguarded
//! by a sign bracket (bisection when Newton leaves it, doubling search when no
//! bracket is known yet) and a step cap.
//!
//! Derivatives with respect to the inputs (j, A_i) then come from Newton
//! steps in dual arithmetic started at the f64 root x0 (implicit function
//! theorem). The steps use the dual slope but only the real curvature,
//! x ← x − U'(x)/re U''(x0): with e = x − x*(inputs),
//! e_new = e (1 − U''(x)/re U''(x0)) + O(e²), and the bracket has zero real
//! part, so a step turns "e vanishes through derivative order p" into order
//! p + 1. x0 is exact (e has zero real part), so one step gives exact
//! gradients and two give exact Hessians, as full Newton steps would, but
//! without a dual U''. (The energy would already have an exact Hessian after
//! one step, since U' = 0 removes the O(e) error, but λ3 is a public output.)

use crate::material::{DualScalar, Ogden};

/// Largest Newton step in log-stretch (a factor e^0.5 ≈ 1.65 in stretch):
/// U is a sum of exponentials in x, so unbounded steps can overflow.
const MAX_STEP: f64 = 0.5;
/// Newton has converged once a step is below this (log-stretch): the
/// remaining error is ~ |U‴/(2U″)| STEP_TOL² ≈ 1e-16, i.e. f64 resolution.
const STEP_TOL: f64 = 1e-8;
const MAX_ITER: usize = 200;

/// The problem U(x) for fixed inputs; `a[i]` is A_i for term i.
pub struct Reduced<'a, D> {
    law: &'a Ogden,
    n: f64,
    ln_j: D,
    a: Vec<D>,
    /// x ≈ −kappa ln j at small strain: ν/(1−ν) for plane stress, ν uniaxially
    kappa: f64,
}

impl<'a, D: DualScalar> Reduced<'a, D> {
    /// Zero through-thickness stress: x = ln λ3, `ln_j` = ln(λ1λ2), `a[i]` = λ1^α_i + λ2^α_i.
    pub fn plane_stress(law: &'a Ogden, ln_j: D, a: Vec<D>) -> Self {
        let nu = law.poisson_ratio();
        Reduced {
            law,
            n: 1.0,
            ln_j,
            a,
            kappa: nu / (1.0 - nu),
        }
    }

    /// Uniaxial tension along λ1: x = ln t, the common lateral stretch.
    pub fn uniaxial(law: &'a Ogden, ln_l1: D) -> Self {
        let a = law.terms().iter().map(|t| (ln_l1 * t.alpha).exp()).collect();
        Reduced {
            law,
            n: 2.0,
            ln_j: ln_l1,
            a,
            kappa: law.poisson_ratio(),
        }
    }

    /// U(x).
    pub fn energy(&self, x: D) -> D {
        let n = self.n;
        let ln_jac = self.ln_j + x * n;
        let mut u = self.law.volumetric(ln_jac).0;
        for (t, &a) in self.law.terms().iter().zip(&self.a) {
            // P_i A_i, and P_i E_i = exp(−a_i ln J + α_i x): one exp, no product
            let s = ln_jac * (-t.third);
            let pa = s.exp() * a;
            let pe = (s + x * t.alpha).exp();
            u += pa * t.k + pe * (t.k * n) - 3.0 * t.k;
        }
        u
    }

    /// U'(x) alone: all the dual refinement needs.
    pub fn slope(&self, x: D) -> D {
        let n = self.n;
        let ln_jac = self.ln_j + x * n;
        let mut g = self.law.volumetric_slope(ln_jac) * n;
        for (t, &a) in self.law.terms().iter().zip(&self.a) {
            // U'_i = k n [(α − n a) P E − a P A]
            let s = ln_jac * (-t.third);
            let pa = s.exp() * a;
            let pe = (s + x * t.alpha).exp();
            g += pe * (t.k * n * (t.alpha - n * t.third)) - pa * (t.k * n * t.third);
        }
        g
    }

    /// (U'(x), U''(x)).
    pub fn slope_curvature(&self, x: D) -> (D, D) {
        let n = self.n;
        let ln_jac = self.ln_j + x * n;
        let (_, v1, v2) = self.law.volumetric(ln_jac);
        let mut g = v1 * n;
        let mut h = v2 * (n * n);
        for (t, &a) in self.law.terms().iter().zip(&self.a) {
            let p = (ln_jac * (-t.third)).exp();
            let pe = p * (x * t.alpha).exp();
            let pa = p * a + pe * n;
            g += (pe * (n * t.alpha) - pa * (n * t.third)) * t.k;
            h += (pa * (n * n * t.third * t.third) + pe * (n * t.alpha * t.alpha - 2.0 * n * n * t.third * t.alpha))
                * t.k;
        }
        (g, h)
    }

    /// The f64 version of this problem (real parts of all inputs).
    pub fn real_part(&self) -> Reduced<'a, f64> {
        Reduced {
            law: self.law,
            n: self.n,
            ln_j: self.ln_j.re(),
            a: self.a.iter().map(|a| a.re()).collect(),
            kappa: self.kappa,
        }
    }

    /// The f64 root x0 (NaN if none was found).
    pub fn root(&self) -> f64 {
        self.real_part().solve_real()
    }

    /// Root with derivatives: Newton steps in `D` from the f64 root `x0`,
    /// with the real curvature (see the module documentation).
    pub fn refine(&self, x0: f64) -> D {
        if D::NDERIV == 0 {
            return D::from(x0);
        }
        self.refine_with(&self.real_part(), x0)
    }

    fn refine_with(&self, real: &Reduced<'a, f64>, x0: f64) -> D {
        let mut x = D::from(x0);
        if D::NDERIV > 0 {
            let inv_curvature = 1.0 / real.slope_curvature(x0).1;
            for _ in 0..D::NDERIV {
                x -= self.slope(x) * inv_curvature;
            }
        }
        x
    }

    /// Root with derivatives.
    pub fn solve(&self) -> D {
        let real = self.real_part();
        self.refine_with(&real, real.solve_real())
    }
}

impl Reduced<'_, f64> {
    /// Safeguarded Newton for U'(x) = 0. Assumes U' is negative left of the
    /// root and positive right of it (a stable zero-stress state), which holds
    /// for any law whose uniaxial and plane-stress responses are monotone.
    pub fn solve_real(&self) -> f64 {
        self.solve_real_from(-self.kappa * self.ln_j)
    }

    /// [`Self::solve_real`] from the starting point `x`.
    pub fn solve_real_from(&self, mut x: f64) -> f64 {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut search = 0.25;
        for _ in 0..MAX_ITER {
            let (g, h) = self.slope_curvature(x);
            if !g.is_finite() || !h.is_finite() {
                return f64::NAN;
            }
            if g == 0.0 {
                return x;
            }
            if g < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let newton = x - g / h;
            let capped = h > 0.0 && (newton - x).abs() <= MAX_STEP;
            let next = if capped && newton > lo && newton < hi {
                newton
            } else if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                // no bracket yet: walk downhill in U with growing steps
                let step = if h > 0.0 {
                    (newton - x).abs().min(search)
                } else {
                    search
                };
                search *= 2.0;
                if g < 0.0 {
                    x + step
                } else {
                    x - step
                }
            };
            if (next - x).abs() <= STEP_TOL && next == newton {
                return next;
            }
            if hi - lo <= 4.0 * f64::EPSILON * (1.0 + x.abs()) {
                return 0.5 * (lo + hi);
            }
            x = next;
        }
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual2_64, Dual64};

    #[test]
    fn slope_and_curvature_match_dual_derivatives_of_energy() {
        let law = Ogden::ptsx405();
        for &(ln_j, x) in &[(0.3, -0.2), (-0.4, 0.5), (0.9, -0.6)] {
            let a: Vec<Dual2_64> = law
                .terms()
                .iter()
                .map(|t| Dual2_64::from(1.7f64.powf(t.alpha) + 0.8f64.powf(t.alpha)))
                .collect();
            for problem in [
                Reduced::plane_stress(&law, Dual2_64::from(ln_j), a),
                Reduced::uniaxial(&law, Dual2_64::from(ln_j)),
            ] {
                let u = problem.energy(Dual2_64::from(x).derivative());
                let (g, h) = problem.real_part().slope_curvature(x);
                // two independent closed forms of the same derivative, O(1e3) terms
                assert!((u.v1 - g).abs() < 1e-10 * (1.0 + g.abs()), "{} {g}", u.v1);
                assert!((u.v2 - h).abs() < 1e-10 * (1.0 + h.abs()), "{} {h}", u.v2);
            }
        }
    }

    #[test]
    fn solver_from_far_starting_points() {
        // the reference state has the root x = 0 for both problems; start the
        // safeguarded iteration from guesses far away on either side
        let law = Ogden::ptsx405();
        let a: Vec<f64> = law.terms().iter().map(|_| 2.0).collect();
        for problem in [Reduced::plane_stress(&law, 0.0, a), Reduced::uniaxial(&law, 0.0)] {
            for start in [-8.0, -3.0, -0.7, 0.7, 3.0, 8.0] {
                let x = problem.solve_real_from(start);
                // Newton stops once |Δx| < 1e-10, leaving an error ~1e-20
                assert!(x.abs() < 1e-14, "start {start}: {x}");
            }
        }
    }

    #[test]
    fn first_order_dual_needs_one_step() {
        let law = Ogden::ptsx405();
        let problem = Reduced::uniaxial(&law, Dual64::from(0.2f64).derivative());
        let x = problem.solve();
        let (g, _) = problem.slope_curvature(x);
        // after refinement, U' vanishes with its first derivative (IFT)
        assert!(g.re.abs() < 1e-11 && g.eps.abs() < 1e-10, "{g}");
    }
}
