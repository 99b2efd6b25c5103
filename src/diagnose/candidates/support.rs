//! `support`: perivascular tissue holds the wall from outside, a Winkler foundation of
//! normal springs on the outer surface, k per area (`site.support.k`, `site::support`).
//! At small strain it adds k to the wall's E h/R² (p = (E h/R² + k) u: the two cannot be
//! told apart there); at large strain the springs stay linear while a Hencky wall
//! softens towards its limit point, which is what separates them.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const SUPPORT_PATH: &str = "site.support.k";

pub struct Support;

impl Candidate for Support {
    fn id(&self) -> &'static str {
        "support"
    }
    fn story(&self) -> &'static str {
        "the surrounding tissue pushes back on the wall's outer surface (an elastic foundation), stiffening it in proportion to its radial displacement"
    }
    fn enters(&self) -> Enters {
        Enters::Model
    }
    fn applies_to(&self, problem: &Problem) -> bool {
        problem.site.is_some()
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let k = problem.site.as_ref().map_or(0.0, |s| s.support.k);
        // ∂/∂k ≠ 0 at k = 0 (forward-difference sensitivity there), so the fit starts at
        // the null; the box reaches ~8 × a 20 mm tube's E h/R².
        vec![CandidateParam {
            path: SUPPORT_PATH.into(),
            start: k,
            null: 0.0,
            lower: 0.0,
            upper: 0.05,
        }]
    }
}
