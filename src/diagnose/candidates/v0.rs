//! `v0`: the zero-pressure volume V0 the recording is referred to is off (the study's AP
//! and LAT estimates differ by 6 ml), so the whole model curve shifts along the volume
//! axis: p(V) → p(V − ΔV0), in pressure and diameter alike.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const V0_PATH: &str = "inflation.v0_ml";

pub struct V0;

impl Candidate for V0 {
    fn id(&self) -> &'static str {
        "v0"
    }
    fn story(&self) -> &'static str {
        "the recorded volume at zero pressure (V0) is wrong: the curve is shifted along the volume axis"
    }
    fn enters(&self) -> Enters {
        Enters::Model
    }
    fn applies_to(&self, _: &Problem) -> bool {
        true
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let v0 = problem.inflation.v0_ml;
        vec![CandidateParam {
            path: V0_PATH.into(),
            start: v0,
            null: v0,
            lower: v0 - 6.0,
            upper: v0 + 6.0,
        }]
    }
}
