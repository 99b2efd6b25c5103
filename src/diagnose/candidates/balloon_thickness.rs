//! `balloon_thickness`: the balloon wall is not uniform along its axis. Blow moulding
//! stretches the parison most in the body and least towards the necks, so the cones come
//! out thicker: H(r) = H (R/r)^a (`balloon.cone_thickening`, per-element thickness in
//! `Model::thickness_factor`), r an element's reference radius, R the body's. The body
//! keeps the fitted H; a = 1 is a thin parison's ideal moulding (thickness inverse to the
//! hoop stretch), a = 0 the uniform wall.
//!
//! Stiffer cones take less of the delivered volume, so at a given volume the body is
//! wider and the pressure higher (a = 0.5 on the 24 × 4 mm free balloon at 83.55 ml:
//! +13 mmHg, +0.23 mm); a thicker uniform wall raises the pressure without widening the
//! body, which is what tells the two apart. ∂/∂a ≠ 0 at a = 0, so the fit starts at the
//! null.
//!
//! A linear gradient from one end to the other (`balloon.thickness_gradient`) is kept as
//! a model path but is not a candidate: on a balloon symmetric about its centre +g and
//! −g give the same curves, so p and d are even in g and a 10 % gradient changed χ² by
//! less than 0.5 (notes/diagnosis.md, run A); no fit of p and d at the centre can name it.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const CONE_THICKENING_PATH: &str = "balloon.cone_thickening";

pub struct BalloonThickness;

impl Candidate for BalloonThickness {
    fn id(&self) -> &'static str {
        "balloon_thickness"
    }
    fn story(&self) -> &'static str {
        "the balloon's cones are thicker than its body (blow moulding stretches the body most), so the cones take less volume and the body widens sooner"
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
        // The box: thinner cones down to a = −1 (a neck at a tenth of the body's radius
        // then a tenth as thick), thicker up to 1.5 (beyond the ideal moulding).
        vec![CandidateParam {
            path: CONE_THICKENING_PATH.into(),
            start: problem.balloon.cone_thickening,
            null: 0.0,
            lower: -1.0,
            upper: 1.5,
        }]
    }
}
