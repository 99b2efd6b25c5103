//! `stiffening`: the wall stiffens with strain beyond its linear (Hencky) law, as
//! collagen is recruited: W += β E (tr E²)² (`site.wall.stiffening`,
//! `material::wall::site_terms`). Its share of the pressure grows like the strain
//! squared: invisible at the start of the curve, it bends the upper part upwards.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const STIFFENING_PATH: &str = "site.wall.stiffening";

pub struct Stiffening;

impl Candidate for Stiffening {
    fn id(&self) -> &'static str {
        "stiffening"
    }
    fn story(&self) -> &'static str {
        "the wall stiffens as it stretches (collagen recruitment): the pressure rises faster than a linear wall's at large strain"
    }
    fn enters(&self) -> Enters {
        Enters::Model
    }
    fn applies_to(&self, problem: &Problem) -> bool {
        problem.site.is_some()
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let beta = problem.site.as_ref().map_or(0.0, |s| s.wall.stiffening);
        // Linear in β, ∂/∂β ≠ 0 at 0: start at the null. β = 2 raises a 20 mm tube's
        // pressure by ~170 % at 60 % more lumen volume (tests/site_physics.rs).
        vec![CandidateParam {
            path: STIFFENING_PATH.into(),
            start: beta,
            null: 0.0,
            lower: 0.0,
            upper: 20.0,
        }]
    }
}
