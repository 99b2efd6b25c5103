//! `prestretch`: the site sits axially stretched by λ between held ends before the
//! inflation (`site.prestretch`, `site::prestretch`): its stress-free tube is shorter
//! and wider, and the axial tension changes how the wall shares hoop and axial strain.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const PRESTRETCH_PATH: &str = "site.prestretch";

pub struct Prestretch;

impl Candidate for Prestretch {
    fn id(&self) -> &'static str {
        "prestretch"
    }
    fn story(&self) -> &'static str {
        "the site is stretched along its axis in the body (held at a longer length than its unloaded one), which pre-stresses the wall"
    }
    fn enters(&self) -> Enters {
        Enters::Model
    }
    fn applies_to(&self, problem: &Problem) -> bool {
        // Defined along z for the generated straight tube (`site::prestretch`).
        super::on_generated_tube(problem)
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let l = problem.site.as_ref().map_or(1.0, |s| s.prestretch);
        vec![CandidateParam {
            path: PRESTRETCH_PATH.into(),
            start: l,
            null: 1.0,
            lower: 0.85,
            upper: 1.35,
        }]
    }
}
