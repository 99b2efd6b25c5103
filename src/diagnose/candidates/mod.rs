//! The library of candidate physics: each module is one effect that the baseline model
//! leaves out, stated as extra parameters (by path) whose null value is the baseline.
//!
//! A candidate enters either the forward model (`Enters::Model`: the path is a problem
//! field that `Model::from_problem` reads, so its exact sensitivities come from the
//! solver's KKT factor, `inverse::sensitivity`) or the measurement chain
//! (`Enters::Observation`: the path is in `[observation]`, applied to the model curve
//! with analytic derivatives, `inverse::observation`). Adding one is a new module with
//! a unit struct implementing `Candidate` and a line in `all()`.

mod balloon_thickness;
mod line_compliance;
mod pressure_offset;
mod prestretch;
mod stiff_band;
mod stiffening;
mod support;
mod v0;
mod view_calibration;

pub use balloon_thickness::BalloonThickness;
pub use line_compliance::LineCompliance;
pub use pressure_offset::PressureOffset;
pub use prestretch::{Prestretch, PRESTRETCH_PATH};
pub use stiff_band::{StiffBand, FACTOR_PATH};
pub use stiffening::{Stiffening, STIFFENING_PATH};
pub use support::{Support, SUPPORT_PATH};
pub use v0::{V0, V0_PATH};
pub use view_calibration::{View, ViewCalibration};

use crate::problem::Problem;

/// Where a candidate's parameters act.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Enters {
    /// A field of the forward model (solved, sensitivities from the KKT factor).
    Model,
    /// The measurement chain between the model and the recording.
    Observation,
}

/// One parameter of a candidate: its path, where the fit starts, the value that means
/// "no effect" (NaN for a location such as a band's centre, which has none), and the
/// box the fit stays in (in the path's own unit).
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateParam {
    pub path: String,
    pub start: f64,
    pub null: f64,
    pub lower: f64,
    pub upper: f64,
}

/// A candidate effect.
pub trait Candidate: Send + Sync {
    /// Effect id (DESIGN.md's contract names: `pressure_offset`, `line_compliance`, ...).
    fn id(&self) -> &'static str;
    /// One-line physical story.
    fn story(&self) -> &'static str;
    /// The story of the refit whose own parameters are `fitted` (path, value): the same
    /// line unless the fitted sign tells another story (a softer band).
    fn story_of(&self, _fitted: &[(&str, f64)]) -> String {
        self.story().into()
    }
    fn enters(&self) -> Enters;
    /// Whether the effect can exist in this problem (a site effect needs a wall).
    fn applies_to(&self, problem: &Problem) -> bool;
    /// Its parameters, with starts and bounds for this problem.
    fn params(&self, problem: &Problem) -> Vec<CandidateParam>;
    /// Further starts of the refit, each the starts of `params` in their order, tried
    /// beside `params`' own; the refit with the smaller χ² is judged. For an objective
    /// with more than one minimum (a band's centre: at the section or off it).
    fn other_starts(&self, _problem: &Problem) -> Vec<Vec<f64>> {
        Vec::new()
    }
    /// Whether a fitted value is on the side of its null where the effect can exist at
    /// all. The box may reach past the null (so that an interval can straddle it on clean
    /// data), but a fit that lands on the unphysical side names no effect: e.g. a line
    /// compliance below the problem's, which would take volume out of the recording.
    fn physical(&self, _param: &CandidateParam, _value: f64) -> bool {
        true
    }
    /// Whether it can only be seen in a recording of both views (AP and LAT).
    fn needs_views(&self) -> bool {
        false
    }
}

/// Every candidate in the library.
pub fn all() -> Vec<Box<dyn Candidate>> {
    vec![
        Box::new(PressureOffset),
        Box::new(LineCompliance),
        Box::new(V0),
        Box::new(BalloonThickness),
        Box::new(Support),
        Box::new(Stiffening),
        Box::new(StiffBand),
        Box::new(Prestretch),
        Box::new(ViewCalibration(View::Ap)),
        Box::new(ViewCalibration(View::Lat)),
    ]
}

/// Whether the problem's site is the generated straight tube (axis z), where the
/// candidates defined along z apply.
pub fn on_generated_tube(problem: &Problem) -> bool {
    problem
        .site
        .as_ref()
        .is_some_and(|s| s.mesh_file.is_empty() && s.surface_file.is_empty() && s.rvot.is_none())
}
