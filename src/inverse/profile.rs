//! Profile-likelihood intervals.
//!
//! With weighted residuals r(φ), −2 ln L = |r|² + const, and with the residual scale s²
//! of the Gauss–Newton covariance (so that both intervals use the same σ, given or
//! estimated, and are comparable), the profile of parameter j is
//!   Δ_j(ψ) = (min_{φ: φ_j = ψ} |r(φ)|² − χ²_min)/s²,
//! minimised over the other parameters by Levenberg–Marquardt (`identify::
//! levenberg_marquardt`), warm-started from the previous profile point moved along the
//! Gauss–Newton regression of the others on φ_j, φ_i += (C_ij/C_jj) δφ_j (exact for a
//! linear model), and stopped once a step would gain less than `INNER_ENOUGH`·s² in χ²
//! (the root needs Δ to about 0.04). The 95 % ends are the roots of
//! Δ_j = χ²₁(0.95) = 3.841 on either side of φ̂_j, on φ (log θ; V0 additive). The search
//! works on q(t) = √Δ_j(φ̂_j ± t) − 1.96, nearly linear in t (exactly t/σ_j for a
//! linear model), so the Gauss–Newton half-width t₀ = 1.96 σ_j is the first guess:
//! 1. bracket: q(0) = −1.96 is known; from t₀, extrapolate t ← t·1.96/√Δ (clamped to
//!    ×1.2…×4) until q ≥ 0 (at most `MAX_EXPANSIONS`);
//! 2. Illinois regula falsi in the bracket until |q| < `Q_TOL` (the end to 0.5 % of
//!    the half-width) or `MAX_REFINEMENTS` evaluations.
//!
//! Each evaluation is one inner fit (for one parameter, a single forward solve without
//! sensitivities). A side that does not close (the profile stays below 3.841, or a
//! forward solve fails) has no bound and a note.

use super::identify::{cost, to_theta, Evaluator, Optimum};
use super::levenberg::{levenberg_marquardt, EarlyStop};

/// χ²₁(0.95).
pub const CHI2_1_95: f64 = 3.841_458_820_694_124;
/// Stop when √Δ is within this of √3.841 (end accurate to 0.5 % of the half-width).
const Q_TOL: f64 = 0.01;
const MAX_EXPANSIONS: usize = 8;
const MAX_REFINEMENTS: usize = 8;
/// Inner fits stop when the predicted χ² gain is below this times s² (a tenth of the
/// error in Δ that `Q_TOL` allows: 2·1.96·0.01 ≈ 0.04).
const INNER_ENOUGH: f64 = 0.004;

/// One side of a profile interval.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSide {
    /// The end in φ, None when the profile did not close.
    pub bound: Option<f64>,
    /// Profile evaluations (inner fits) spent on this side.
    pub evaluations: usize,
    pub note: Option<String>,
}

/// The profile at distance t on one side, with the inner optimum's φ for warm starts.
struct Profiler<'e, 'a> {
    ev: &'e mut Evaluator<'a>,
    opt: &'e Optimum,
    j: usize,
    sign: f64,
    warm: Vec<f64>,
    evaluations: usize,
}

impl Profiler<'_, '_> {
    /// q(t) = √Δ(φ̂_j + sign·t) − √3.841; Err: the forward solve failed.
    fn q(&mut self, t: f64) -> Result<f64, String> {
        self.evaluations += 1;
        let j = self.j;
        let psi = self.opt.phi[j] + self.sign * t;
        let shift = psi - self.warm[j];
        let cov = &self.opt.cov;
        let mut phi: Vec<f64> = (0..self.warm.len())
            .map(|i| self.warm[i] + cov[(i, j)] / cov[(j, j)] * shift)
            .collect();
        phi[j] = psi;
        let theta = to_theta(&self.ev.paths, &phi);
        let free: Vec<usize> = (0..phi.len()).filter(|&i| i != self.j).collect();
        let first = self.ev.evaluate(&theta, !free.is_empty()).map_err(|e| e.to_string())?;
        let enough = 0.5 * INNER_ENOUGH * self.opt.s2; // in ½χ²
        let early = EarlyStop {
            enough,
            ..EarlyStop::default()
        };
        let inner = levenberg_marquardt(self.ev, phi, &free, first, early).map_err(|e| e.to_string())?;
        self.warm = inner.phi;
        let delta = (2.0 * cost(&inner.best) - self.opt.chi2) / self.opt.s2;
        Ok(delta.max(0.0).sqrt() - CHI2_1_95.sqrt())
    }
}

/// q(t) of one profile side: Err when a forward solve failed.
type Q<'q> = dyn FnMut(f64) -> Result<f64, String> + 'q;

/// A point (t, q(t)) of the root search.
type Point = (f64, f64);

/// Bracket the root: (t, q) with q < 0 and with q ≥ 0, or a note why not.
fn bracket(q_of: &mut Q, t0: f64) -> Result<(Point, Point), String> {
    let target = CHI2_1_95.sqrt();
    let mut lo = (0.0, -target);
    let mut t = t0;
    for _ in 0..MAX_EXPANSIONS {
        let q = q_of(t)?;
        // Within Q_TOL below the target counts as the crossing (`refine` takes it as is).
        if q >= -Q_TOL {
            return Ok((lo, (t, q)));
        }
        lo = (t, q);
        let root = q + target; // √Δ at t
        let factor = if root > 1e-12 { target / root } else { 4.0 };
        t *= factor.clamp(1.2, 4.0);
    }
    Err(format!(
        "the profile stays below χ²₁(0.95) up to {:.3e} from the optimum in φ: not bounded on this side",
        lo.0
    ))
}

/// Illinois regula falsi inside a bracket [(a, qa), (b, qb)] with qa < 0 and qb ≥ −Q_TOL.
fn refine(q_of: &mut Q, mut a: Point, mut b: Point) -> Result<f64, String> {
    if b.1.abs() < Q_TOL {
        // Already at the level: the secant through (a, b) costs nothing and, q being
        // nearly linear in t, is closer still.
        return Ok((a.0 * b.1 - b.0 * a.1) / (b.1 - a.1));
    }
    let mut side = 0i8; // which end was kept last time (Illinois halves its q)
    for _ in 0..MAX_REFINEMENTS {
        let t = (a.0 * b.1 - b.0 * a.1) / (b.1 - a.1);
        let q = q_of(t)?;
        if q.abs() < Q_TOL {
            return Ok(t);
        }
        if q < 0.0 {
            a = (t, q);
            if side == -1 {
                b.1 *= 0.5;
            }
            side = -1;
        } else {
            b = (t, q);
            if side == 1 {
                a.1 *= 0.5;
            }
            side = 1;
        }
    }
    // Not within Q_TOL after MAX_REFINEMENTS: the bracket's interpolant is the estimate.
    Ok((a.0 * b.1 - b.0 * a.1) / (b.1 - a.1))
}

/// The t > 0 where q(t) = 0, from the first guess t0.
fn find_crossing(q_of: &mut Q, t0: f64) -> Result<f64, String> {
    let (a, b) = bracket(q_of, t0)?;
    refine(q_of, a, b)
}

/// Both ends of parameter j's profile interval (lower, upper), in φ.
pub(crate) fn profile_interval(ev: &mut Evaluator, opt: &Optimum, j: usize) -> [ProfileSide; 2] {
    let t0 = super::identify::Z95 * opt.cov[(j, j)].sqrt();
    [-1.0, 1.0].map(|sign| {
        if !t0.is_finite() || t0 <= 0.0 {
            return ProfileSide {
                bound: None,
                evaluations: 0,
                note: Some(format!(
                    "`{}`: no profile (the Gauss–Newton variance is not finite)",
                    ev.paths[j]
                )),
            };
        }
        let mut p = Profiler {
            ev: &mut *ev,
            opt,
            j,
            sign,
            warm: opt.phi.clone(),
            evaluations: 0,
        };
        let result = find_crossing(&mut |t| p.q(t), t0);
        let evaluations = p.evaluations;
        let path = &ev.paths[j];
        let which = if sign < 0.0 { "lower" } else { "upper" };
        match result {
            Ok(t) => ProfileSide {
                bound: Some(opt.phi[j] + sign * t),
                evaluations,
                note: None,
            },
            Err(why) => ProfileSide {
                bound: None,
                evaluations,
                note: Some(format!("`{path}`: {which} profile end not found: {why}")),
            },
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The crossing of an analytic profile Δ(t) = (t/σ)² (1 + c t), and the number of
    /// evaluations it took.
    fn root_of(sigma: f64, c: f64, t0: f64) -> (f64, usize) {
        let mut n = 0;
        let mut q = |t: f64| {
            n += 1;
            Ok(((t / sigma).powi(2) * (1.0 + c * t)).max(0.0).sqrt() - CHI2_1_95.sqrt())
        };
        let t = find_crossing(&mut q, t0).unwrap();
        (t, n)
    }

    #[test]
    fn root_search_finds_the_chi2_crossing_in_few_evaluations() {
        // Quadratic profile: the Gauss–Newton guess is the root (one evaluation).
        let (t, n) = root_of(0.1, 0.0, 1.96 * 0.1);
        assert!((t / (CHI2_1_95.sqrt() * 0.1) - 1.0).abs() < 0.01 && n == 1, "{t} {n}");
        // A skewed profile (Δ 40 % above quadratic at the GN end): the true root solves
        // (t/σ)²(1 + c t) = 3.841; Q_TOL = 0.01 in √Δ bounds the error in t by about
        // 0.01/(dq/dt) ≈ 0.01 σ / 1.3, so 1 % of σ; a handful of evaluations.
        let (sigma, c) = (0.1, 2.0);
        let (t, n) = root_of(sigma, c, 1.96 * sigma);
        let exact = {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..100 {
                let m = 0.5 * (lo + hi);
                if (m / sigma).powi(2) * (1.0 + c * m) < CHI2_1_95 {
                    lo = m
                } else {
                    hi = m
                }
            }
            lo
        };
        assert!((t - exact).abs() < 0.01 * sigma, "{t} vs {exact}");
        assert!(n <= 5, "{n} evaluations");
        // A flat profile far wider than the GN guess is bracketed by expansion.
        let (t, _) = root_of(1.0, 0.0, 0.05);
        assert!((t - CHI2_1_95.sqrt()).abs() < 0.01, "{t}");
    }
}
