//! `line_compliance`: trapped air or a soft tube in the filling line stores C ml per
//! mmHg, so the recorded (pumped) volume is the balloon's plus C p:
//! V_rec = V_b + C p(V_b). The curve is shifted right in proportion to its pressure, and
//! the diameter falls behind the recorded volume by the same amount.

use super::{Candidate, CandidateParam, Enters};
use crate::inverse::observation::COMPLIANCE_PATH;
use crate::problem::Problem;

pub struct LineCompliance;

impl Candidate for LineCompliance {
    fn id(&self) -> &'static str {
        "line_compliance"
    }
    fn story(&self) -> &'static str {
        "air trapped in the filling line (or a compliant line) takes up part of the pumped volume in proportion to the pressure"
    }
    fn enters(&self) -> Enters {
        Enters::Observation
    }
    fn applies_to(&self, _: &Problem) -> bool {
        true
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        // Bounds: 0.05 ml/mmHg is 5 ml of air-like give at 100 mmHg (a gross bubble); a
        // slightly negative lower bound lets the interval straddle zero on clean data
        // while 1 + C dp/dV stays positive on the stiff end of the curve.
        let c = problem.observation.line_compliance_ml_per_mmhg;
        vec![CandidateParam {
            path: COMPLIANCE_PATH.into(),
            start: c,
            null: c,
            lower: c - 0.005,
            upper: c + 0.05,
        }]
    }
    fn physical(&self, param: &CandidateParam, value: f64) -> bool {
        // Trapped air or a soft line only ever adds volume to the recording.
        value >= param.null
    }
}
