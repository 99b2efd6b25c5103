//! `balloon_thickness`: the balloon wall is not uniform along its axis, here a linear
//! gradient H(z) = H (1 + g ζ), ζ ∈ [−1, 1] from one end ring to the other
//! (`balloon.thickness_gradient`, per-element thickness in `Model::thickness_factor`).
//!
//! On a balloon symmetric about its centre, +g and −g give the same curves, so p and d
//! are even in g and ∂/∂g = 0 at g = 0: the fit starts at g = 0.05 (not at the null) and
//! only |g| is identified; its interval is wide near g = 0 for the same reason.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const GRADIENT_PATH: &str = "balloon.thickness_gradient";

pub struct BalloonThickness;

impl Candidate for BalloonThickness {
    fn id(&self) -> &'static str {
        "balloon_thickness"
    }
    fn story(&self) -> &'static str {
        "the balloon wall thickens from one end to the other (blow moulding), so one end stretches more than the other"
    }
    fn enters(&self) -> Enters {
        Enters::Model
    }
    fn applies_to(&self, problem: &Problem) -> bool {
        // The balloon's own membrane is modelled only without a site (a lumen cavity
        // has no membrane).
        problem.site.is_none()
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let g = problem.balloon.thickness_gradient;
        vec![CandidateParam {
            path: GRADIENT_PATH.into(),
            start: if g == 0.0 { 0.05 } else { g },
            null: 0.0,
            lower: -0.6,
            upper: 0.6,
        }]
    }
}
