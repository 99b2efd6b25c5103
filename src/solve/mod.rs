//! Solvers and what they return. A solver takes `&Model` and returns a `Curve`: every
//! converged point, the reason it stopped, and where its time went. A failure keeps the
//! converged part of the curve.

pub mod amg;
pub mod explicit;
pub mod implicit;
pub mod linear;
pub mod linear_solver;
pub mod minres;
pub mod ordering;

pub use explicit::{run_explicit, solve_explicit, ExplicitRun, ExplicitSettings};
pub use implicit::{
    solve_implicit, solve_implicit_warm, ImplicitSettings, ResumeError, SavedPoint, SavedStates, StickSpring,
    WarmStart, STATES_FILE,
};

use crate::model::Model;
use serde::Serialize;

/// One converged point of the inflation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Absolute balloon volume, ml (V0 plus what the pump delivered).
    pub volume_ml: f64,
    pub pressure_mmhg: f64,
    /// Mean of AP and LAT.
    pub diameter_mm: f64,
    /// Extent of the central section along x.
    pub diameter_ap_mm: f64,
    /// Extent of the central section along y.
    pub diameter_lat_mm: f64,
    /// Smallest and largest distances across the central section (`observe::widths`).
    pub diameter_min_mm: f64,
    pub diameter_max_mm: f64,
    /// The further sections' diameters (`Model::extra_section_z`, in its order).
    pub extra_sections: Vec<SectionDiameters>,
    /// Newton iterations that this point took (0 for the start).
    pub newton_iterations: usize,
    /// Balloon-wall contact totals (zero without a site).
    pub contact: crate::assembly::ContactSummary,
}

/// The two views' diameters of one further section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SectionDiameters {
    /// Extent along x (AP view) and along y (LAT view), mm.
    pub ap_mm: f64,
    pub lat_mm: f64,
}

impl SectionDiameters {
    /// Their mean, the section's `diameter_mm`.
    pub fn mean_mm(&self) -> f64 {
        0.5 * (self.ap_mm + self.lat_mm)
    }
}

/// Why a solve stopped before the end.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Failure {
    #[error("no convergence at {volume_ml:.4} ml after {cutbacks} cut-backs (increment {increment_ml:.3e} ml)")]
    IncrementTooSmall {
        volume_ml: f64,
        increment_ml: f64,
        cutbacks: usize,
    },
    #[error("non-finite residual at {volume_ml:.4} ml")]
    NonFinite { volume_ml: f64 },
    /// Explicit dynamics: the energy balance broke (KE + IE + D and the work W differ by
    /// more than 5 %), the signature of a time step above the stable limit.
    #[error("explicit run unstable at {volume_ml:.4} ml (t = {time_s:.3e} s): energy balance error {error:.2e}")]
    Unstable { volume_ml: f64, time_s: f64, error: f64 },
    /// The folded balloon could not be seated at `inflation.seat_pressure_mmhg`.
    #[error("the folded balloon could not be seated at {pressure_mmhg} mmHg")]
    SeatingFailed { pressure_mmhg: f64 },
    /// Implicit: the wall-time budget (`solver.max_wall_s`) ran out.
    #[error("stopped at {volume_ml:.4} ml after {wall_s:.0} s (solver.max_wall_s)")]
    TimeLimit { volume_ml: f64, wall_s: f64 },
    /// Explicit dynamics: the step budget (`explicit.max_steps`) ran out.
    #[error("explicit run stopped after {steps} time steps at {volume_ml:.4} ml")]
    StepLimit { volume_ml: f64, steps: usize },
}

impl Failure {
    /// Short machine-readable name (the `status` field of summary.json).
    pub fn code(&self) -> &'static str {
        match self {
            Failure::IncrementTooSmall { .. } => "increment_too_small",
            Failure::NonFinite { .. } => "non_finite",
            Failure::StepLimit { .. } => "step_limit",
            Failure::SeatingFailed { .. } => "seating_failed",
            Failure::Unstable { .. } => "unstable",
            Failure::TimeLimit { .. } => "time_limit",
        }
    }
}

/// Counts and wall time of a solve, in seconds. The implicit solver fills the first
/// block; explicit dynamics counts its output intervals as `increments`, its force
/// evaluations as `assembly_s`, and fills the second block (zero for implicit runs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SolveStats {
    pub increments: usize,
    pub newton_iterations: usize,
    pub factorisations: usize,
    pub cutbacks: usize,
    /// Increments accepted at a stalled residual within 100× the tolerance.
    pub stalled_increments: usize,
    /// Descents accepted on a kink of the frozen contact patches, their residual above
    /// the tolerance but within `KINK_RESIDUAL` of the force scale (implicit, pressure
    /// route; notes/decisions.md, "Accepted on a patch kink").
    pub kink_accepted: usize,
    /// Descents from a tangent predictor that failed and were retried from a quarter of
    /// it (implicit, pressure route).
    pub predictor_retreats: usize,
    /// Contact multiplier updates (augmented Lagrangian) and matrix pattern rebuilds.
    pub contact_updates: usize,
    pub pattern_rebuilds: usize,
    /// Of those rebuilds, the ones inside an increment that widened the pattern to a
    /// closed slave's patch beyond its candidates (implicit).
    pub pattern_widenings: usize,
    /// Converged states re-assembled on the patches of their slaves' closest points that
    /// moved a slave to another patch (implicit, spline lumens; `Newton::settle_patches`).
    pub patch_settles: usize,
    /// Largest number of entries in a Cholesky factor L over the run (implicit).
    pub factor_entries: usize,
    /// Newton directions solved by MINRES on an older factor (`solver.factor_reuse`), the
    /// products with K̃ they took, and the attempts that fell back to refactoring.
    pub reused_directions: usize,
    pub reuse_products: usize,
    pub reuse_failures: usize,
    /// Multigrid route (`solver.linear = "amg"`): conjugate-gradient iterations over all
    /// solves, and solves that met non-positive curvature outside a Newton step (where
    /// the shift cannot be raised).
    pub linear_iterations: usize,
    pub linear_failures: usize,
    /// Multigrid route: hierarchies built or refreshed (`Amg::new`, `Amg::refresh`),
    /// matrices served by the last one with only its finest level replaced
    /// (`solver.factor_reuse`), and the levels of the largest hierarchy (0 on the direct
    /// route; 1 when the matrix is below the coarse size and factored whole).
    pub hierarchy_builds: usize,
    pub hierarchy_reuses: usize,
    pub multigrid_levels: usize,
    /// Increments solved by pressure steps after the bordered Newton failed.
    pub pressure_driven_increments: usize,
    /// Warm-started solves: warm stages that failed, the seating (then seated from the
    /// start state) or a grid point (the solve went on cold from there).
    pub warm_failures: usize,
    pub wall_s: f64,
    pub assembly_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    /// Explicit: central-difference time steps taken.
    pub steps: usize,
    /// Explicit: smallest and largest time step used, s.
    pub dt_min_s: f64,
    pub dt_max_s: f64,
    /// Explicit: smallest stable step over the run of the membrane alone and of the fill
    /// alone, s (the smaller one limits the step).
    pub dt_membrane_s: f64,
    pub dt_fill_s: f64,
    /// Explicit: the same for the site's wall and for penalty contact (∞ without them).
    pub dt_wall_s: f64,
    pub dt_contact_s: f64,
    /// Explicit: uniform density factor, and the mass added by selective scaling as a
    /// fraction of the wall's mass.
    pub mass_scale: f64,
    pub added_mass_fraction: f64,
    /// Explicit: simulated inflation time, s.
    pub simulated_time_s: f64,
    /// Explicit: largest kinetic/internal energy ratio once the balloon is taut.
    pub max_kinetic_internal_ratio: f64,
    /// Explicit: largest |KE + IE + D − W| / max(W, KE + IE + D) over the run (W the fill
    /// pressure's work), once the energies are above rounding (start-up included).
    pub energy_balance_error: f64,
}

/// The result of a solve.
#[derive(Debug, Clone)]
pub struct Curve {
    pub points: Vec<CurvePoint>,
    /// Node positions at each point (same order as `points`).
    pub states: Vec<Vec<[f64; 3]>>,
    /// `None` when the whole requested range converged.
    pub failure: Option<Failure>,
    pub stats: SolveStats,
    /// Balloon-wall contact force of each slave (N, order of `WallContact::slaves`) at
    /// each point; empty without wall contact.
    pub contact_forces: Vec<Vec<f64>>,
    /// The augmented Lagrangian's multiplier estimates λ̂ (N per slave) each point was
    /// solved with (implicit only; empty otherwise): with them, and only with them, the
    /// point's positions are an equilibrium again (`SavedStates`, a resumed run).
    pub contact_multipliers: Vec<Vec<f64>>,
    /// With `site.contact.sticking`: every state that anchored springs, in order; empty
    /// without sticking.
    pub sticking_path: Vec<PathStep>,
}

/// A converged state that anchored the sticking springs (`site.contact.sticking`): the
/// seated state, each pressure doubling of the unfolding, each accepted increment. The
/// springs anchored at one state act in the solve of the next, so the curve depends on
/// this path, and its sensitivities are a chain along it (`inverse::sensitivity`).
#[derive(Debug, Clone)]
pub struct PathStep {
    /// The curve point that this state is; None for the doublings and for points that
    /// `Curve::on_grid` left out.
    pub point: Option<usize>,
    /// Solved under volume control (the increments) or at a fixed pressure (the seating
    /// and the doublings).
    pub volume_controlled: bool,
    pub positions: Vec<[f64; 3]>,
    pub pressure_mpa: f64,
    /// Contact force per slave at the state (N).
    pub forces: Vec<f64>,
    /// The springs anchored here, which the next state was solved with.
    pub springs: Vec<StickSpring>,
}

/// The k of a volume on the grid v0_ml + k·step_ml, or None off it. Grid volumes carry
/// rounding of ~1e-12 of a step; a cut-back point lies at least 2^-max_cutbacks (1e-3 at
/// the default 10) of a step off the grid.
pub fn grid_index(volume_ml: f64, v0_ml: f64, step_ml: f64) -> Option<usize> {
    let steps = (volume_ml - v0_ml) / step_ml;
    ((steps - steps.round()).abs() < 1e-6 && steps.round() >= 0.0).then(|| steps.round() as usize)
}

impl Curve {
    pub fn status(&self) -> &'static str {
        self.failure.as_ref().map_or("converged", Failure::code)
    }

    /// Enclosed volume (mm³) of the first state. After seating a folded balloon that is
    /// the seated state, which holds more than the fold the run started from (1.39 ml on
    /// coarse test 3) but is reported as V0; the explicit solver's first state is the fold.
    pub fn first_enclosed_volume(&self, model: &Model) -> f64 {
        self.states.first().map_or(model.v_start, |x| model.enclosed_volume(x))
    }

    /// The points on the volume grid V0 + k·`step_ml` (and the last point, wherever the
    /// run ended), with their states and contact forces. Cut-backs add points between
    /// the grid volumes in some runs and not in others at nearby parameters; a model
    /// curve interpolated through them would change with the parameters by steps.
    pub fn on_grid(&self, v0_ml: f64, step_ml: f64) -> Curve {
        let last = self.points.len().saturating_sub(1);
        let keep: Vec<usize> = (0..self.points.len())
            .filter(|&k| k == last || grid_index(self.points[k].volume_ml, v0_ml, step_ml).is_some())
            .collect();
        let pick = |v: &[Vec<[f64; 3]>]| keep.iter().map(|&k| v[k].clone()).collect();
        let per_point = |v: &Vec<Vec<f64>>| {
            if v.len() == self.points.len() {
                keep.iter().map(|&k| v[k].clone()).collect()
            } else {
                v.clone()
            }
        };
        Curve {
            points: keep.iter().map(|&k| self.points[k].clone()).collect(),
            states: pick(&self.states),
            failure: self.failure.clone(),
            stats: self.stats,
            contact_forces: per_point(&self.contact_forces),
            contact_multipliers: per_point(&self.contact_multipliers),
            // The whole path stays (the left-out points anchored springs too); its point
            // indices follow the kept points.
            sticking_path: self
                .sticking_path
                .iter()
                .map(|step| PathStep {
                    point: step.point.and_then(|k| keep.iter().position(|&kept| kept == k)),
                    ..step.clone()
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_grid_keeps_the_grid_points_and_the_last() {
        let point = |v: f64| CurvePoint {
            volume_ml: v,
            pressure_mmhg: v,
            diameter_mm: 0.0,
            diameter_ap_mm: 0.0,
            diameter_lat_mm: 0.0,
            diameter_min_mm: 0.0,
            diameter_max_mm: 0.0,
            extra_sections: Vec::new(),
            newton_iterations: 0,
            contact: Default::default(),
        };
        // Grid 36.44 + 2.4675 k; a cut-back point at 41.98; a run stopped at 45.0.
        let volumes = [36.44, 38.9075, 41.375, 41.98, 43.8425, 45.0];
        let curve = Curve {
            points: volumes.iter().map(|&v| point(v)).collect(),
            states: volumes.iter().map(|&v| vec![[v, 0.0, 0.0]]).collect(),
            failure: None,
            stats: SolveStats::default(),
            contact_forces: volumes.iter().map(|&v| vec![v]).collect(),
            contact_multipliers: Vec::new(),
            // A seated start (point 0), a doubling between it and point 1, then each point.
            sticking_path: [Some(0), None, Some(1), Some(2), Some(3), Some(4), Some(5)]
                .into_iter()
                .map(|point| PathStep {
                    point,
                    volume_controlled: point.is_some_and(|k| k > 0),
                    positions: Vec::new(),
                    pressure_mpa: 0.0,
                    forces: Vec::new(),
                    springs: Vec::new(),
                })
                .collect(),
        };
        let grid = curve.on_grid(36.44, 2.4675);
        let kept: Vec<f64> = grid.points.iter().map(|p| p.volume_ml).collect();
        assert_eq!(kept, vec![36.44, 38.9075, 41.375, 43.8425, 45.0]);
        assert!(grid.states.iter().zip(&kept).all(|(x, v)| x[0][0] == *v));
        assert!(grid.contact_forces.iter().zip(&kept).all(|(f, v)| f[0] == *v));
        // The whole path stays; the cut-back point is no longer a point, the later ones
        // follow the kept points' indices.
        let points: Vec<Option<usize>> = grid.sticking_path.iter().map(|s| s.point).collect();
        assert_eq!(points, vec![Some(0), None, Some(1), Some(2), None, Some(3), Some(4)]);
    }
}
