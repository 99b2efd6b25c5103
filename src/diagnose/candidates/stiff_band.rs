//! `stiff_band`: a stiffer ring of the wall (a calcified or scarred band, a stent's edge),
//! or, with a negative factor, a softer one (its story says which),
//! E(z) = E (1 + a s(z)) with s a smooth plateau of centre z_c and width w
//! (`site.band.{factor, z_mm, width_mm}`, `site::band`). Fitted: a and z_c, w at the
//! problem's value (default 10 mm). The diameter is measured at the tube's centre z = 0,
//! about which the tube is symmetric, so p and d are even in z_c: only |z_c| is
//! identified, and z_c is fitted in [0, L/2 − w/2] (the band inside the wall). At
//! z_c = 0, ∂/∂z_c = 0 (a band at the section is a stationary point), and at a = 0
//! nothing depends on z_c: the fit starts at |z_c| of the problem, or at w/2 when that
//! is 0 (where the band's edge lies on the section and ∂d/∂z_c is large), and once more
//! at z_c = 0 (`other_starts`), the better kept; a band that ends at z_c = 0 is held
//! there for the intervals (`fit`: a parameter at its bound is not in the covariance).
//! z_c has no null (NaN): at a = 0 no centre means anything, so the likelihood ratio at
//! a = 0 is that against the baseline. A band's width and amplitude trade off in p-V-d
//! data: w stays fixed.

use super::{Candidate, CandidateParam, Enters};
use crate::problem::Problem;

pub const FACTOR_PATH: &str = "site.band.factor";
pub const CENTRE_PATH: &str = "site.band.z_mm";

pub struct StiffBand;

impl Candidate for StiffBand {
    fn id(&self) -> &'static str {
        "stiff_band"
    }
    fn story(&self) -> &'static str {
        "a band of the wall is stiffer than the rest (calcification, scar): the wall bulges less there and the diameter measured in it lags"
    }
    fn story_of(&self, fitted: &[(&str, f64)]) -> String {
        // The factor's box reaches down to −0.5: a refit can land on a softer band.
        let softer = fitted.iter().any(|&(path, a)| path == FACTOR_PATH && a < 0.0);
        if softer {
            "a band of the wall is softer than the rest (a thinner or weakened segment): the wall bulges more there and the diameter measured in it leads".into()
        } else {
            self.story().into()
        }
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
        let b = &site.band;
        // ∂/∂a ≠ 0 at a = 0: start at the problem's value.
        let factor = CandidateParam {
            path: FACTOR_PATH.into(),
            start: b.factor,
            null: 0.0,
            lower: -0.5,
            upper: 5.0,
        };
        let far = 0.5 * (site.tube.length - b.width_mm);
        if far <= 0.0 {
            // A band as long as the tube has no centre to fit.
            return vec![factor];
        }
        let start = if b.z_mm != 0.0 { b.z_mm.abs() } else { 0.5 * b.width_mm };
        let centre = CandidateParam {
            path: CENTRE_PATH.into(),
            start: start.min(far),
            null: f64::NAN,
            lower: 0.0,
            upper: far,
        };
        vec![factor, centre]
    }
    fn other_starts(&self, problem: &Problem) -> Vec<Vec<f64>> {
        // At the section: ∂/∂z_c = 0 there, so this refit keeps the centre at 0 and fits
        // the factor alone. From w/2 the refit can stop on a ridge short of it (the
        // lumen-filled tube's λ = 1.15 recording: ΔAIC −49.7 from w/2, −51.1 from 0).
        match self.params(problem).as_slice() {
            [factor, _centre] => vec![vec![factor.start, 0.0]],
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refit_on_the_negative_side_tells_of_a_softer_band() {
        let story = |a: f64| StiffBand.story_of(&[(FACTOR_PATH, a), (CENTRE_PATH, 4.0)]);
        assert!(story(0.3).contains("stiffer"), "{}", story(0.3));
        assert!(story(-0.09).contains("softer"), "{}", story(-0.09));
        // The centre's sign says nothing about the band's stiffness.
        assert_eq!(StiffBand.story_of(&[(CENTRE_PATH, -4.0)]), StiffBand.story());
    }
}
