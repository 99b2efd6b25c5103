//! The loop on a straight-line model y = θ x with a closed-form least-squares optimum
//! θ̂ = Σxy/Σx², so where it stops can be measured in units of the estimate's standard
//! deviation σ_φ = σ_θ/θ̂. The model can jitter between trials in a way its Jacobian
//! does not see, as the fold's path jitters test 3's curves: each trial's residuals are
//! the line's at θ − a u(θ) σ_θ (u in [−1, 1], changing wholly between neighbouring θ),
//! so every trial sees the optimum moved by up to a σ, and one more residual adds up to
//! J to ½χ². It can also fail chosen trials, as a forward solve can.

use super::*;

const N: usize = 50;
const SIGMA: f64 = 0.1;
const THETA_TRUE: f64 = 2.0;

struct Line {
    paths: Vec<String>,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Largest move of the optimum a trial sees, in σ (a).
    shift: f64,
    /// Largest jitter added to ½χ² (J).
    cost_jitter: f64,
    /// Trials (counted from 0, the start's solve included) that fail.
    failing: Vec<usize>,
    solves: usize,
}

struct LinePoint {
    theta: Vec<f64>,
    residuals: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
}

impl FitPoint for LinePoint {
    fn theta(&self) -> &[f64] {
        &self.theta
    }
    fn residuals(&self) -> &[f64] {
        &self.residuals
    }
    fn jacobian_theta(&self) -> &[Vec<f64>] {
        &self.jacobian
    }
}

/// A number in [0, 1) that changes wholly between θ values one ulp apart.
fn hash01(theta: f64, salt: u64) -> f64 {
    let mut h = (theta.to_bits() ^ salt).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

impl Line {
    fn new(shift: f64, cost_jitter: f64, failing: &[usize]) -> Line {
        let x: Vec<f64> = (0..N).map(|i| 1.0 + i as f64 / 10.0).collect();
        // A fixed noise pattern of about unit variance.
        let y = x
            .iter()
            .enumerate()
            .map(|(i, xi)| THETA_TRUE * xi + SIGMA * 2f64.sqrt() * (2.3 * i as f64 + 0.4).sin())
            .collect();
        Line {
            paths: vec!["site.wall.E".into()],
            x,
            y,
            shift,
            cost_jitter,
            failing: failing.to_vec(),
            solves: 0,
        }
    }

    fn optimum(&self) -> f64 {
        let xy: f64 = self.x.iter().zip(&self.y).map(|(x, y)| x * y).sum();
        xy / self.x.iter().map(|x| x * x).sum::<f64>()
    }

    /// σ_φ at the optimum: s² (JᵀJ)⁻¹ in φ = ln θ, s² = |r|²/(n − 1) without the jitter.
    fn sigma_phi(&self) -> f64 {
        let t = self.optimum();
        let r2: f64 = self
            .x
            .iter()
            .zip(&self.y)
            .map(|(x, y)| ((t * x - y) / SIGMA).powi(2))
            .sum();
        let jtj: f64 = self.x.iter().map(|x| (t * x / SIGMA).powi(2)).sum();
        (r2 / (N - 1) as f64 / jtj).sqrt()
    }

    /// Residuals of the line at the jittered θ, plus one that carries the cost jitter;
    /// the Jacobian is the smooth line's.
    fn point(&self, theta: f64) -> LinePoint {
        let sigma_theta = SIGMA / self.x.iter().map(|x| x * x).sum::<f64>().sqrt();
        let seen = theta - self.shift * (2.0 * hash01(theta, 1) - 1.0) * sigma_theta;
        let mut residuals: Vec<f64> = self
            .x
            .iter()
            .zip(&self.y)
            .map(|(x, y)| (seen * x - y) / SIGMA)
            .collect();
        let mut jacobian: Vec<Vec<f64>> = self.x.iter().map(|x| vec![x / SIGMA]).collect();
        residuals.push((2.0 * self.cost_jitter * hash01(theta, 2)).sqrt());
        jacobian.push(vec![0.0]);
        LinePoint {
            theta: vec![theta],
            residuals,
            jacobian,
        }
    }
}

impl Trials for Line {
    type Point = LinePoint;
    fn paths(&self) -> &[String] {
        &self.paths
    }
    fn trial(&mut self, theta: &[f64]) -> Option<LinePoint> {
        self.solves += 1;
        (!self.failing.contains(&(self.solves - 1))).then(|| self.point(theta[0]))
    }
}

/// Fits from θ0 = 0.6 θ*; returns (distance from the optimum in σ_φ, solves, why it
/// stopped).
fn fit(line: &mut Line) -> (f64, usize, LmStop) {
    let start = 0.6 * THETA_TRUE;
    let first = line.trial(&[start]).expect("the start solves");
    let result = levenberg_marquardt(line, vec![start.ln()], &[0], first, EarlyStop::default()).expect("argmin runs");
    assert_eq!(result.best.theta[0].ln(), result.phi[0]);
    let distance = (result.phi[0] - line.optimum().ln()).abs() / line.sigma_phi();
    (distance, line.solves, result.stopped)
}

/// On a smooth objective the loop stops within `RELATIVE_OFFSET` σ of the optimum: the
/// stopping rule bounds the Gauss–Newton step left, and on this problem (linear in θ,
/// so in φ nonlinear only through exp over a step of ~1e-3) that step is the distance
/// to the optimum to within a few per cent, hence the bound 1.1 ε.
#[test]
fn a_smooth_fit_stops_within_the_relative_offset_of_the_optimum() {
    let mut line = Line::new(0.0, 0.0, &[]);
    let (distance, solves, stopped) = fit(&mut line);
    assert!(distance < 1.1 * RELATIVE_OFFSET, "{distance} σ from the optimum");
    assert_eq!(stopped, LmStop::RelativeOffset);
    // From 40 % low: a few Gauss–Newton steps; no rejection on a smooth objective.
    assert!(solves <= 6, "{solves} solves");
}

/// When each trial sees the optimum moved by up to a σ (a above `RELATIVE_OFFSET`, as
/// on test 3, where E moved by ~0.03 σ between solves), the smooth rule cannot be met
/// where the trial happens to land, and a rejected trial only raised μ: seed 3007 took
/// 12 fit solves. Now a rejection within `RELATIVE_OFFSET_REJECTED` of the optimum the
/// trial sees ends the fit, so it lies within (ε_r + a) σ of the true optimum (10 %
/// added for the cost jitter's effect on s² and for exp over the step).
#[test]
fn a_rejected_trial_near_the_optimum_ends_the_fit_under_jitter() {
    for (shift, cost_jitter) in [(0.03, 0.01), (0.05, 0.01), (0.08, 0.05)] {
        let mut line = Line::new(shift, cost_jitter, &[]);
        let (distance, solves, stopped) = fit(&mut line);
        let bound = 1.1 * (RELATIVE_OFFSET_REJECTED + shift);
        // Either rule may end it: the smooth one where a trial lands near its own optimum.
        assert!(
            matches!(stopped, LmStop::RejectedNearOptimum | LmStop::RelativeOffset),
            "a = {shift}: {stopped:?}"
        );
        assert!(
            distance < bound,
            "a = {shift}: {distance} σ from the optimum, bound {bound}"
        );
        // The smooth fit's ≤ 6 solves and one rejected trial.
        assert!(solves <= 7, "a = {shift}: {solves} solves");
    }
}

/// A failed trial far from the optimum (offset above `RELATIVE_OFFSET_REJECTED`) does
/// not end the fit: the loop damps the step and goes on to the optimum.
#[test]
fn a_failed_trial_far_from_the_optimum_damps_the_step_and_goes_on() {
    let mut line = Line::new(0.0, 0.0, &[1, 2]);
    let (distance, solves, stopped) = fit(&mut line);
    assert!(distance < 1.1 * RELATIVE_OFFSET, "{distance} σ from the optimum");
    assert_eq!(stopped, LmStop::RelativeOffset);
    assert!(solves >= 4, "{solves} solves: the two failures count");
}

/// Every trial failing (a forward model that cannot solve away from the start) ends the
/// loop with the start returned, once the damped step is below 1e-6 in φ: μ rises ×10
/// from 1e-3 and the step ln(1/0.6)/(1 + μ) falls below 1e-6 at μ = 1e6, the 10th trial.
/// That is a limit, not convergence: the caller must warn.
#[test]
fn every_trial_failing_ends_the_fit_at_the_start() {
    let mut line = Line::new(0.0, 0.0, &(1..100).collect::<Vec<_>>());
    let start = 0.6 * THETA_TRUE;
    let first = line.trial(&[start]).expect("the start solves");
    let result =
        levenberg_marquardt(&mut line, vec![start.ln()], &[0], first, EarlyStop::default()).expect("argmin runs");
    assert_eq!(result.best.theta, vec![start]);
    assert_eq!(result.stopped, LmStop::SmallRejectedStep);
    let warning = result.stopped.warning().expect("a limit warns");
    assert!(
        warning.contains("not by convergence") && warning.contains("1e-6"),
        "{warning}"
    );
    assert_eq!(line.solves, 11);
}

/// Each convergence rule is silent and each limit warns, naming its rule.
#[test]
fn limits_warn_and_convergence_rules_do_not() {
    use LmStop::*;
    for stop in [
        RelativeOffset,
        RejectedNearOptimum,
        SmallStep,
        GainBelowEnough,
        NothingFree,
    ] {
        assert!(stop.warning().is_none(), "{stop:?}");
    }
    for stop in [SmallRejectedStep, DampingLimit, IterationLimit] {
        let warning = stop.warning().unwrap_or_default();
        assert!(warning.contains(&stop.describe()), "{stop:?}: {warning}");
    }
    assert!(RelativeOffset.describe().contains("1 %"));
    assert!(RejectedNearOptimum.describe().contains("10 %"));
}

/// A precision in θ ends the fit once the Gauss–Newton step left is below it, before
/// that step is tried. From 0.6 θ̂ the steps in φ = ln θ on this linear model land at
/// 1.169 θ̂, 1.0116 θ̂, 1.00007 θ̂ (δφ = (θ̂ − θ)/θ), i.e. 0.34, 0.023, 1.4e-4 from θ̂ ≈ 2:
/// a precision of 0.05 stops at the third solve, within 0.023 of the optimum; the
/// relative offset alone takes more. A precision finer than the relative offset's reach
/// (1e-9) changes nothing.
#[test]
fn a_precision_ends_the_fit_when_the_step_left_is_below_it() {
    let run = |precision: Option<&[f64]>| {
        let mut line = Line::new(0.0, 0.0, &[]);
        let start = 0.6 * THETA_TRUE;
        let first = line.trial(&[start]).expect("the start solves");
        let early = EarlyStop {
            precision,
            ..EarlyStop::default()
        };
        let result = levenberg_marquardt(&mut line, vec![start.ln()], &[0], first, early).expect("argmin runs");
        // Every trial accepted: each iteration solves once, the last (the stop) not at all.
        assert_eq!(result.iterations, line.solves);
        (result.best.theta[0] - line.optimum(), line.solves, result.stopped)
    };
    let (error, solves, stopped) = run(Some(&[0.05]));
    assert_eq!(stopped, LmStop::Precision);
    assert!(error.abs() <= 0.05, "{error}");
    assert_eq!(solves, 3);
    let (_, full_solves, full_stopped) = run(None);
    assert_eq!(full_stopped, LmStop::RelativeOffset);
    assert!(full_solves > solves, "{full_solves}");
    let (_, fine_solves, fine_stopped) = run(Some(&[1e-9]));
    assert_eq!((fine_solves, fine_stopped), (full_solves, full_stopped));
}

/// The line with its Jacobian 100× too steep: every step goes 1 % of the way, lowers the
/// cost and is accepted, while the predicted gain (½ gᵀ(JᵀJ)⁻¹g, the same as the true
/// Gauss–Newton gain) stays large, so no rule is met: argmin's iteration limit ends it.
struct SteepLine(Line);

impl Trials for SteepLine {
    type Point = LinePoint;
    fn paths(&self) -> &[String] {
        &self.0.paths
    }
    fn trial(&mut self, theta: &[f64]) -> Option<LinePoint> {
        let mut point = self.0.trial(theta)?;
        point.jacobian.iter_mut().for_each(|row| row[0] *= 100.0);
        Some(point)
    }
}

#[test]
fn a_fit_that_meets_no_rule_ends_at_the_iteration_limit_and_warns() {
    let mut line = SteepLine(Line::new(0.0, 0.0, &[]));
    let start = 0.6 * THETA_TRUE;
    let first = line.trial(&[start]).expect("the start solves");
    let result =
        levenberg_marquardt(&mut line, vec![start.ln()], &[0], first, EarlyStop::default()).expect("argmin runs");
    assert_eq!(result.stopped, LmStop::IterationLimit);
    assert_eq!(result.iterations as u64, MAX_ITERATIONS);
    // One solve per iteration, each accepted, plus the start's.
    assert_eq!(line.0.solves, 1 + MAX_ITERATIONS as usize);
    assert!(result.best.theta[0] > start && result.best.theta[0] < line.0.optimum());
    assert!(result.stopped.warning().is_some());
}

/// Two parameters that trade almost exactly: y = θ₁ x + θ₂ x (1 + ε x) on the line's
/// abscissae and noise, truth θ₁ = θ₂ = 1. Only θ₁ + θ₂ is seen at ε → 0 (as a wall
/// modulus and an outer support at small strain, tests/tube_identification.rs); ε sets
/// how weakly θ₁ − θ₂ is: the Jacobian's small singular value grows in proportion to ε.
struct Pair {
    paths: Vec<String>,
    line: Line,
    epsilon: f64,
}

impl Pair {
    fn new(epsilon: f64) -> Pair {
        let mut pair = Pair {
            paths: vec!["site.wall.E".into(), "site.support.k".into()],
            line: Line::new(0.0, 0.0, &[]),
            epsilon,
        };
        // The line's data are THETA_TRUE x + noise: keep x of it (θ₁ = 1), add θ₂'s shape (θ₂ = 1).
        let shapes: Vec<f64> = pair.line.x.iter().map(|&x| pair.shape(x)).collect();
        for ((y, x), s) in pair.line.y.iter_mut().zip(&pair.line.x).zip(shapes) {
            *y += (1.0 - THETA_TRUE) * x + s;
        }
        pair
    }

    /// θ₂'s shape, x (1 + ε x).
    fn shape(&self, x: f64) -> f64 {
        x * (1.0 + self.epsilon * x)
    }
}

impl Trials for Pair {
    type Point = LinePoint;
    fn paths(&self) -> &[String] {
        &self.paths
    }
    fn trial(&mut self, theta: &[f64]) -> Option<LinePoint> {
        self.line.solves += 1;
        let l = &self.line;
        let residuals =
            l.x.iter()
                .zip(&l.y)
                .map(|(&x, y)| (theta[0] * x + theta[1] * self.shape(x) - y) / SIGMA)
                .collect();
        let jacobian = l.x.iter().map(|&x| vec![x / SIGMA, self.shape(x) / SIGMA]).collect();
        Some(LinePoint {
            theta: theta.to_vec(),
            residuals,
            jacobian,
        })
    }
}

/// The least ½χ² of the pair, in closed form (the model is linear in θ).
fn pair_minimum(pair: &Pair) -> f64 {
    let l = &pair.line;
    let a = DMatrix::from_fn(N, 2, |i, j| if j == 0 { l.x[i] } else { pair.shape(l.x[i]) } / SIGMA);
    let b = DVector::from_iterator(N, l.y.iter().map(|y| y / SIGMA));
    let theta = (a.transpose() * &a).cholesky().unwrap().solve(&(a.transpose() * &b));
    0.5 * (a * theta - b).norm_squared()
}

fn fit_pair(epsilon: f64) -> (LmStop, usize, f64, f64) {
    let mut pair = Pair::new(epsilon);
    let first = pair.trial(&[0.6, 0.6]).unwrap();
    let phi = vec![0.6f64.ln(); 2];
    let result = levenberg_marquardt(&mut pair, phi, &[0, 1], first, EarlyStop::default()).unwrap();
    let gap = half_chi2(&result.best.residuals) - pair_minimum(&pair);
    let sum = result.best.theta[0] + result.best.theta[1];
    (result.stopped, pair.line.solves, gap, sum)
}

/// A valley the data do not resolve ends the fit once the determined direction has
/// converged. At ε = 1e-4 the weak singular value is well below 1.96: the loop used to
/// crawl along the valley to its iteration limit (36 solves measured before the rule,
/// ending at ½χ² 24.4154 against 24.4156 where it now stops); now it stops with a warning. Its ½χ² lies above
/// the closed-form minimum (which sits elsewhere along the valley) by less than 0.5, the
/// worth of a 1σ move: inside the minimum's 68 % likelihood region, so the data cannot
/// tell the two points apart (0.012 measured); and θ₁ + θ₂, what the data see, is at
/// the line's optimum to 1e-3 (its σ is ~0.2 %; the relative offset leaves 1 % of that).
/// At ε = 0.1 both directions are determined and the rule stays out of the way: the
/// relative offset ends that fit, within 0.01 of the minimum as the smooth line's test.
#[test]
fn a_direction_the_data_do_not_determine_ends_the_fit_with_a_warning() {
    let (stop, solves, gap, sum) = fit_pair(1e-4);
    eprintln!("pair at ε = 1e-4: {stop:?} after {solves} solves, ½χ² {gap:.4} above the minimum");
    assert_eq!(stop, LmStop::IdentifiablePartConverged);
    assert!(solves <= 7, "{solves} solves");
    assert!((0.0..0.5).contains(&gap), "½χ² {gap} above the minimum");
    // The pair's data are the line's (θ₁ + θ₂ = 1 + 1 = THETA_TRUE, the same noise), so
    // at ε → 0 the sum's optimum is the line's.
    let line_optimum = Line::new(0.0, 0.0, &[]).optimum();
    assert!(
        (sum / line_optimum - 1.0).abs() < 1e-3,
        "θ₁ + θ₂ = {sum} against {line_optimum}"
    );
    assert!(stop.converged());
    let warning = stop.warning().unwrap_or_default();
    assert!(
        warning.contains(&stop.describe()) && warning.contains("not determined"),
        "{warning}"
    );

    let (stop, _, gap, _) = fit_pair(0.1);
    assert_eq!(stop, LmStop::RelativeOffset);
    assert!(gap < 0.01, "{gap}");
}

/// The rule must not end a fit whose parameter only looks undetermined where it starts:
/// the line from θ0 = 0.002 (a thousandth of the optimum), where ∂r/∂ln θ = θ x/σ has
/// norm ~0.5 < 1.96, but the data want θ ≈ 2 (a gain of ~10⁵ in ½χ² along that
/// direction). The loop must go on to the optimum, as it does from 0.6 θ̂ (within
/// 1.1 ε σ_φ, the smooth fit's bound above).
#[test]
fn a_parameter_started_where_it_looks_undetermined_is_still_fitted() {
    let mut line = Line::new(0.0, 0.0, &[]);
    let start: f64 = 0.002;
    let first = line.trial(&[start]).unwrap();
    let result = levenberg_marquardt(&mut line, vec![start.ln()], &[0], first, EarlyStop::default()).unwrap();
    assert_ne!(result.stopped, LmStop::IdentifiablePartConverged);
    assert!(result.stopped.converged(), "{:?}", result.stopped);
    let distance = (result.phi[0] - line.optimum().ln()).abs() / line.sigma_phi();
    assert!(distance < 1.1 * RELATIVE_OFFSET, "{distance} σ from the optimum");
}
