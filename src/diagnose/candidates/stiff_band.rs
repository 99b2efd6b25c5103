//! `stiff_band`: a stiffer ring of the wall (a calcified or scarred band, a stent's edge),
//! E(z) = E (1 + a s(z)) with s a smooth plateau of centre z_c and width w
//! (`site.band.{factor, z_mm, width_mm}`, `site::band`). Fitted: a alone, with z_c and w
//! at the problem's values (default: 10 mm at the tube's centre, where the diameter is
//! measured). Not z_c: on a tube symmetric about its measured section, p and d are even
//! in z_c there (∂/∂z_c = 0, a singular Jacobian: only |z_c| is identified, like the
//! balloon's thickness gradient), and at a = 0 nothing depends on z_c at all; a band's
//! width and amplitude trade off in p-V-d data. A band elsewhere is a problem setting.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const FACTOR_PATH: &str = "site.band.factor";

pub struct StiffBand;

impl Candidate for StiffBand {
    fn id(&self) -> &'static str {
        "stiff_band"
    }
    fn story(&self) -> &'static str {
        "a band of the wall is stiffer than the rest (calcification, scar): the wall bulges less there and the diameter measured in it lags"
    }
    fn enters(&self) -> Enters {
        Enters::Model
    }
    fn applies_to(&self, problem: &Problem) -> bool {
        // A band along z of the generated tube (`site::band` measures z globally).
        super::on_generated_tube(problem)
    }
    fn params(&self, problem: &Problem) -> Vec<CandidateParam> {
        let Some(site) = &problem.site else { return Vec::new() };
        // ∂/∂a ≠ 0 at a = 0: start at the problem's value.
        let b = &site.band;
        vec![CandidateParam {
            path: FACTOR_PATH.into(),
            start: b.factor,
            null: 0.0,
            lower: -0.5,
            upper: 5.0,
        }]
    }
}
