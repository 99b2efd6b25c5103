//! `pressure_offset`: the pressure transducer's zero is off, p_rec = p + p0 (mmHg).
//! A vertical shift of the whole pressure curve; the diameter–volume curve is untouched.

use super::{Candidate, CandidateParam, Enters};
use crate::inverse::observation::OFFSET_PATH;
use crate::problem::Problem;

pub struct PressureOffset;

impl Candidate for PressureOffset {
    fn id(&self) -> &'static str {
        "pressure_offset"
    }
    fn story(&self) -> &'static str {
        "the pressure transducer was zeroed off the balloon's level: every recorded pressure is shifted by p0"
    }
    fn enters(&self) -> Enters {
        Enters::Observation
    }
    fn applies_to(&self, _: &Problem) -> bool {
        true
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        // Start at the problem's own offset (0 unless stated); ±30 mmHg is far beyond
        // any hydrostatic error (a 40 cm height difference).
        let p0 = problem.observation.pressure_offset_mmhg;
        vec![CandidateParam {
            path: OFFSET_PATH.into(),
            start: p0,
            null: p0,
            lower: p0 - 30.0,
            upper: p0 + 30.0,
        }]
    }
}
