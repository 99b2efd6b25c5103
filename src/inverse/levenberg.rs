//! Levenberg–Marquardt on the fit's parameters φ (ln θ, or V0 as it is), written out
//! because each trial costs a forward solve.
//!
//! With weighted residuals r(φ) and Jacobian J, each iteration solves
//! (JᵀJ + μ diag(JᵀJ)) δ = −Jᵀr and accepts δ when ½|r|² decreases (μ /= 3); otherwise it
//! raises μ ×10 and tries again. It stops, without trying the step, when the undamped
//! Gauss–Newton step's predicted decrease Δ is below ε² ½|r|² k/(n − k) (k parameters,
//! n residuals; ε = `RELATIVE_OFFSET`): Bates and Watts' relative offset
//! √(Δ/k) / √(½|r|²/(n − k)) < ε. With C_n = s² (JᵀJ)⁻¹ and s² = |r|²/(n − k), Δ equals
//! ½ s² |δ/σ|² for one parameter, so ε bounds the step that is left in units of the
//! estimate's noise standard deviation: another solve could not move the estimate by a
//! fraction of its interval that matters.
//!
//! After a rejected trial the looser ε_r = `RELATIVE_OFFSET_REJECTED` applies: a step that
//! the model predicted to gain and that lost says the forward model's own jitter between
//! solves (the fold's path, ~0.01 in ½χ² on test 3) is as large as what is left to gain,
//! and further trials with more damping only chase it. It also stops after an accepted
//! step below 1e-6 in φ (converged); when rejected trials have damped the step below
//! 1e-6 (a limit: no trial lowered the cost); after 25 iterations; and when the
//! directions the data determine have converged by the relative offset while some other
//! direction is not determined at all (a singular value of J below 1.96: a unit move in
//! φ along it changes χ² by less than 3.84) and what is left along it is worth less than
//! a 1σ move (without this the loop crawls along such a valley to its iteration limit). A caller may also stop
//! it, before trying the step, when the undamped step would move every θ_j by less than
//! a precision of its own (`EarlyStop::precision`: the grid search's notion, so that the
//! two methods can be compared at equal precision).
//!
//! argmin 0.11's trust-region solver never reports convergence (its `terminate` is
//! always "not terminated"), so every extra iteration would cost a forward solve; hence
//! this loop, written as an argmin `Solver` whose `terminate` holds the rules above and
//! run by argmin's `Executor` (notes/decisions.md, "Identification loop written out").

use super::identify::{dtheta_dphi, to_theta, Z95};
use argmin::core::{Error, Executor, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Bates and Watts' relative offset at which the fit counts as converged: 1 % of the
/// noise confidence radius (they propose 0.1 % for reporting to many digits; here the
/// reported intervals are wider than the noise's and quoted to 3–4 digits, and each
/// further step costs a forward solve).
pub const RELATIVE_OFFSET: f64 = 0.01;
/// The relative offset that ends the fit after a rejected trial: the step left is then
/// below 0.1 σ (a twentieth of the noise interval's half-width, less of the widened
/// one's). Seed 3007 of the test-3 table took 12 fit solves, 9 of them chasing 0.01 in
/// ½χ² at offsets below 0.1 (notes/identification.md).
pub const RELATIVE_OFFSET_REJECTED: f64 = 0.1;
/// A step in φ below which the loop ends: 1e-6 relative in θ, far below any interval.
const SMALL_STEP: f64 = 1e-6;
/// Singular values of the weighted Jacobian in φ below this are directions the data do
/// not determine: a unit move along one (a factor e in log-parameters) changes χ² by less
/// than 1.96², so its 95 % interval is wider than ±1 in φ.
const IDENTIFIABLE_SINGULAR_VALUE: f64 = Z95;
/// Iterations before the loop gives up.
const MAX_ITERATIONS: u64 = 25;

/// Why the loop ended (identify.json `stopped`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LmStop {
    /// The Gauss–Newton step left is below `RELATIVE_OFFSET` σ: converged.
    RelativeOffset,
    /// A trial was rejected within `RELATIVE_OFFSET_REJECTED` σ: the rest is below the
    /// forward model's jitter between solves.
    RejectedNearOptimum,
    /// An accepted step below 1e-6 in φ: converged.
    SmallStep,
    /// The directions the data determine are converged (relative offset below
    /// `RELATIVE_OFFSET` on them), some combination of the parameters is not determined
    /// at all, and the gain left along it is below a 1σ move's: converged as far as the
    /// data go, with a warning.
    IdentifiablePartConverged,
    /// Trials rejected until the damped step fell below 1e-6 in φ without one lowering the
    /// cost (e.g. every solve failed): a limit, the start or last point is returned.
    SmallRejectedStep,
    /// The damped step would gain less than asked (`enough`, the profiles' inner fits).
    GainBelowEnough,
    /// The undamped step left moves every parameter by less than its asked precision
    /// (`IdentifyOptions::precision`): converged to that precision.
    Precision,
    /// μ reached 1e8 without a trial that lowered the cost (e.g. every solve failed).
    DampingLimit,
    /// 25 iterations without meeting a rule above.
    IterationLimit,
    /// Nothing to fit (all parameters held).
    NothingFree,
}

impl LmStop {
    /// Whether the loop ended by a convergence rule rather than a limit.
    pub fn converged(self) -> bool {
        !matches!(
            self,
            LmStop::SmallRejectedStep | LmStop::DampingLimit | LmStop::IterationLimit
        )
    }

    /// The warning identify.json carries when the loop ended by a limit, or converged
    /// only in the directions the data determine.
    pub fn warning(self) -> Option<String> {
        if self == LmStop::IdentifiablePartConverged {
            return Some(format!(
                "{}: along the undetermined combination the estimate is wherever the fit stopped; fix or constrain one of the correlated parameters",
                self.describe()
            ));
        }
        (!self.converged()).then(|| {
            format!(
                "the fit stopped by a limit, not by convergence ({}): the estimate may not be the least-squares optimum",
                self.describe()
            )
        })
    }

    pub fn describe(self) -> String {
        let percent = |offset: f64| 100.0 * offset;
        match self {
            LmStop::RelativeOffset => format!("converged (relative offset below {} %)", percent(RELATIVE_OFFSET)),
            LmStop::RejectedNearOptimum => format!(
                "converged to the model's jitter (a trial rejected within a relative offset of {} %)",
                percent(RELATIVE_OFFSET_REJECTED)
            ),
            LmStop::SmallStep => format!("converged (accepted step below {SMALL_STEP:e} in the log-parameters)"),
            LmStop::IdentifiablePartConverged => format!(
                "converged in the directions the data determine (relative offset below {} % there); a combination of the parameters is not determined (singular value of the weighted Jacobian below {IDENTIFIABLE_SINGULAR_VALUE})",
                percent(RELATIVE_OFFSET)
            ),
            LmStop::SmallRejectedStep => {
                format!("no trial lowered the cost before the damped step fell below {SMALL_STEP:e} (solves failing?)")
            }
            LmStop::GainBelowEnough => "predicted gain below what was asked".into(),
            LmStop::Precision => "converged to the asked precision (the step left is below it)".into(),
            LmStop::DampingLimit => "damping limit (no trial lowered the cost)".into(),
            LmStop::IterationLimit => format!("iteration limit ({MAX_ITERATIONS})"),
            LmStop::NothingFree => "no free parameter".into(),
        }
    }
}

/// The loop's result: the best point, its φ, the iterations and why it stopped.
pub(crate) struct LmResult<P> {
    pub best: P,
    pub phi: Vec<f64>,
    pub iterations: usize,
    pub stopped: LmStop,
}

/// What the loop reads of a solved trial: where it is, its weighted residuals, and their
/// derivatives ∂r_i/∂θ_j (rows as residuals).
pub(crate) trait FitPoint {
    fn theta(&self) -> &[f64];
    fn residuals(&self) -> &[f64];
    fn jacobian_theta(&self) -> &[Vec<f64>];
}

/// The trials of a fit: the parameter paths and a solve at θ (None when it failed).
pub(crate) trait Trials {
    type Point: FitPoint;
    fn paths(&self) -> &[String];
    fn trial(&mut self, theta: &[f64]) -> Option<Self::Point>;
}

/// ½|r|².
pub(crate) fn half_chi2(residuals: &[f64]) -> f64 {
    0.5 * residuals.iter().map(|r| r * r).sum::<f64>()
}

/// Jacobian with respect to φ.
pub(crate) fn jacobian_phi<P: FitPoint>(paths: &[String], point: &P) -> DMatrix<f64> {
    let (r, jac) = (point.residuals(), point.jacobian_theta());
    let scale = dtheta_dphi(paths, point.theta());
    DMatrix::from_fn(r.len(), paths.len(), |i, j| jac[i][j] * scale[j])
}

/// Early stops a caller may ask for, besides the loop's own rules.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct EarlyStop<'a> {
    /// Steps predicted to gain less than this in ½χ² are not taken (0: converge fully).
    pub enough: f64,
    /// θ_j precisions, one per path: stop when the undamped Gauss–Newton step would move
    /// every free θ_j by at most its precision (the grid search's sense of precision).
    pub precision: Option<&'a [f64]>,
}

impl EarlyStop<'_> {
    /// Whether the step δ (over `free`) from φ stays within the precision.
    fn within_precision(&self, paths: &[String], phi: &[f64], free: &[usize], step: &DVector<f64>) -> bool {
        let Some(precision) = self.precision else {
            return false;
        };
        let mut moved = phi.to_vec();
        for (&i, s) in free.iter().zip(step.iter()) {
            moved[i] += s;
        }
        let (from, to) = (to_theta(paths, phi), to_theta(paths, &moved));
        free.iter().all(|&i| (to[i] - from[i]).abs() <= precision[i])
    }
}

enum Step<P> {
    Accepted { point: Box<P>, phi: Vec<f64>, small: bool },
    Stop(LmStop),
}

/// One Levenberg–Marquardt iteration over the parameters `free`: trials with rising
/// damping until one lowers the cost (a trial whose forward solve fails is rejected).
/// A step predicted to gain less than `early.enough` (in ½χ²) is not tried at all.
fn lm_step<T: Trials>(
    trials: &mut T,
    phi: &[f64],
    free: &[usize],
    best: &T::Point,
    mu: &mut f64,
    early: EarlyStop,
) -> Step<T::Point> {
    let j = jacobian_phi(trials.paths(), best).select_columns(free);
    let r = DVector::from_column_slice(best.residuals());
    let jtj = j.transpose() * &j;
    let g = j.transpose() * &r;
    let f0 = half_chi2(best.residuals());
    let (n, k) = (r.len() as f64, free.len() as f64);
    // The relative offset is measured by the undamped Gauss–Newton step's gain.
    let gauss_newton_step = jtj.clone().cholesky().map(|c| -c.solve(&g));
    let gauss_newton_gain = gauss_newton_step.as_ref().map(|step| -0.5 * g.dot(step));
    // ½ s², s² = 2 f0/(n − k) the residual variance: the worth of a 1σ move in ½χ².
    let half_s2 = f0 / (n - k).max(1.0);
    let offset_bound = |offset: f64| offset.powi(2) * k * half_s2;
    let within_offset = |offset: f64| gauss_newton_gain.is_some_and(|gain| gain < offset_bound(offset));
    if within_offset(RELATIVE_OFFSET) {
        return Step::Stop(LmStop::RelativeOffset);
    }
    // What is left along the undetermined directions must also be below a 1σ move's
    // worth: else the data do prefer another point there (a log-parameter started far
    // too small, say) and the loop goes on.
    if split_gain(&j, &r)
        .is_some_and(|(determined, undetermined)| determined < offset_bound(RELATIVE_OFFSET) && undetermined < half_s2)
    {
        return Step::Stop(LmStop::IdentifiablePartConverged);
    }
    if gauss_newton_step.is_some_and(|step| early.within_precision(trials.paths(), phi, free, &step)) {
        return Step::Stop(LmStop::Precision);
    }
    while *mu < 1e8 {
        let damped = &jtj + DMatrix::from_diagonal(&jtj.diagonal().map(|d| *mu * d.max(1e-12)));
        let Some(step) = damped.cholesky().map(|c| c.solve(&(-&g))) else {
            *mu *= 10.0;
            continue;
        };
        let predicted = -(g.dot(&step) + 0.5 * (&jtj * &step).dot(&step));
        if predicted < early.enough {
            return Step::Stop(LmStop::GainBelowEnough);
        }
        let mut trial_phi = phi.to_vec();
        for (&i, s) in free.iter().zip(step.iter()) {
            trial_phi[i] += s;
        }
        let small = step.amax() < SMALL_STEP;
        let theta = to_theta(trials.paths(), &trial_phi);
        match trials.trial(&theta) {
            Some(trial) if half_chi2(trial.residuals()) < f0 => {
                *mu = (*mu / 3.0).max(1e-9);
                return Step::Accepted {
                    point: Box::new(trial),
                    phi: trial_phi,
                    small,
                };
            }
            _ if small => return Step::Stop(LmStop::SmallRejectedStep),
            _ if within_offset(RELATIVE_OFFSET_REJECTED) => return Step::Stop(LmStop::RejectedNearOptimum),
            _ => *mu *= 10.0,
        }
    }
    Step::Stop(LmStop::DampingLimit)
}

/// The Gauss–Newton gain ½ Σ (u_iᵀ r)² (J = U Σ Vᵀ) split between the directions whose
/// singular value σ_i is at least `IDENTIFIABLE_SINGULAR_VALUE` and the others; None
/// when every direction is determined (then the full gain, already tested, is the measure).
fn split_gain(j: &DMatrix<f64>, r: &DVector<f64>) -> Option<(f64, f64)> {
    let svd = j.clone().svd(true, false);
    let u = svd.u.as_ref()?;
    let sigma = &svd.singular_values;
    if sigma.iter().all(|&s| s >= IDENTIFIABLE_SINGULAR_VALUE) {
        return None;
    }
    let mut split = (0.0, 0.0);
    for (i, &s) in sigma.iter().enumerate() {
        let gain = 0.5 * u.column(i).dot(r).powi(2);
        if s >= IDENTIFIABLE_SINGULAR_VALUE {
            split.0 += gain;
        } else {
            split.1 += gain;
        }
    }
    Some(split)
}

/// The loop's iteration state in argmin: φ and ½χ².
type LmState = IterState<Vec<f64>, (), (), (), (), f64>;

/// The loop as an argmin solver: each iteration is one `lm_step` (trials with rising
/// damping until one lowers the cost), the trials are the problem, and the stopping
/// rules are its `terminate`; argmin's executor runs it and counts the iterations.
struct LevenbergMarquardt<'a, P> {
    free: &'a [usize],
    early: EarlyStop<'a>,
    mu: f64,
    best: P,
    stopped: Option<LmStop>,
}

impl<T: Trials> Solver<&mut T, LmState> for LevenbergMarquardt<'_, T::Point> {
    fn name(&self) -> &str {
        "Levenberg–Marquardt with relative-offset stops"
    }

    fn next_iter(&mut self, problem: &mut Problem<&mut T>, state: LmState) -> Result<(LmState, Option<KV>), Error> {
        let trials = problem
            .problem
            .as_mut()
            .ok_or_else(|| Error::msg("Levenberg–Marquardt: the executor holds no problem"))?;
        let phi = state
            .get_param()
            .cloned()
            .ok_or_else(|| Error::msg("Levenberg–Marquardt: the executor holds no parameters"))?;
        match lm_step(*trials, &phi, self.free, &self.best, &mut self.mu, self.early) {
            Step::Accepted { point, phi, small } => {
                let cost = half_chi2(point.residuals());
                self.best = *point;
                if small {
                    self.stopped = Some(LmStop::SmallStep);
                }
                Ok((state.param(phi).cost(cost), None))
            }
            Step::Stop(why) => {
                self.stopped = Some(why);
                Ok((state, None))
            }
        }
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        match self.stopped {
            None => TerminationStatus::NotTerminated,
            Some(stop) if stop.converged() => TerminationStatus::Terminated(TerminationReason::SolverConverged),
            Some(stop) => TerminationStatus::Terminated(TerminationReason::SolverExit(stop.describe())),
        }
    }
}

/// Levenberg–Marquardt over the parameters `free` (indices into the paths), the others
/// held at their values in `phi`; `first` is the trial at `phi`; `early` may end it
/// sooner (a gain or a precision that is enough). Err only when argmin's executor fails
/// (it runs here without observers, checkpoints or a Ctrl-C handler).
pub(crate) fn levenberg_marquardt<T: Trials>(
    trials: &mut T,
    phi: Vec<f64>,
    free: &[usize],
    first: T::Point,
    early: EarlyStop,
) -> Result<LmResult<T::Point>, Error> {
    if free.is_empty() {
        return Ok(LmResult {
            best: first,
            phi,
            iterations: 0,
            stopped: LmStop::NothingFree,
        });
    }
    let cost = half_chi2(first.residuals());
    let solver = LevenbergMarquardt {
        free,
        early,
        mu: 1e-3,
        best: first,
        stopped: None,
    };
    let run = Executor::new(trials, solver)
        .configure(|state| state.param(phi).cost(cost).max_iters(MAX_ITERATIONS))
        .ctrlc(false)
        .run()?;
    let mut state = run.state;
    let iterations = state.get_iter() as usize;
    let phi = state
        .take_param()
        .ok_or_else(|| Error::msg("Levenberg–Marquardt: no parameters after the run"))?;
    Ok(LmResult {
        best: run.solver.best,
        phi,
        iterations,
        // Only argmin's own limit (max_iters) ends the run without a rule of ours.
        stopped: run.solver.stopped.unwrap_or(LmStop::IterationLimit),
    })
}

#[cfg(test)]
mod tests;
