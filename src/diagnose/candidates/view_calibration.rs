//! `ap_calibration`, `lat_calibration`: one fluoroscopic view is calibrated at another
//! depth than the balloon's, so its distances are scaled, d_v,rec = (1 + ε_v) d_v
//! (`observation.ap_scale_error`, `observation.lat_scale_error`). A magnification error
//! is proportional to the object's distance from the calibration plane: 1 cm of depth at
//! a 1 m source–detector distance is about 1 %, and each view has its own.
//! One candidate per view (one parameter each), so that the verdict names the view.
//! They need a recording with both views: with the mean alone a scale error looks like
//! a wider balloon and the two views' columns are one (d_AP = d_LAT on a round section).

use super::{Candidate, CandidateParam, Enters};
use crate::inverse::observation::{AP_SCALE_PATH, LAT_SCALE_PATH};
use crate::problem::Problem;

/// Which view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    Ap,
    Lat,
}

pub struct ViewCalibration(pub View);

impl Candidate for ViewCalibration {
    fn id(&self) -> &'static str {
        match self.0 {
            View::Ap => "ap_calibration",
            View::Lat => "lat_calibration",
        }
    }
    fn story(&self) -> &'static str {
        match self.0 {
            View::Ap => "the AP view was calibrated at another depth than the balloon's, so every distance it records is scaled by 1 + ε",
            View::Lat => "the LAT view was calibrated at another depth than the balloon's, so every distance it records is scaled by 1 + ε",
        }
    }
    fn enters(&self) -> Enters {
        Enters::Observation
    }
    fn applies_to(&self, _: &Problem) -> bool {
        true
    }
    fn needs_views(&self) -> bool {
        true
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let (path, value) = match self.0 {
            View::Ap => (AP_SCALE_PATH, problem.observation.ap_scale_error),
            View::Lat => (LAT_SCALE_PATH, problem.observation.lat_scale_error),
        };
        // ±20 %: a calibration object some 20 cm off the balloon's depth, beyond practice.
        vec![CandidateParam {
            path: path.into(),
            start: value,
            null: value,
            lower: value - 0.2,
            upper: value + 0.2,
        }]
    }
}
