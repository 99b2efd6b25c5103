//! Ranges of the site-physics fields (`site::*`): bad values are input errors that name
//! the field. Where the band's centre lies is checked against the mesh (`site::band`).

use super::{ProblemError, SiteSpec};

/// Check support, stiffening, band and pre-stretch of `site` (problem file `file`).
pub fn check_site_terms(site: &SiteSpec, file: &str) -> Result<(), ProblemError> {
    let fail = |field: &str, expected: &str, found: f64| {
        Err(ProblemError::Invalid {
            file: file.to_string(),
            field: field.to_string(),
            expected: expected.to_string(),
            found: found.to_string(),
        })
    };
    let k = site.support.k;
    if !(k.is_finite() && k >= 0.0) {
        return fail("site.support.k", "a foundation stiffness per area >= 0 in MPa/mm", k);
    }
    let beta = site.wall.stiffening;
    if !(beta.is_finite() && (0.0..=1e3).contains(&beta)) {
        return fail(
            "site.wall.stiffening",
            "a strain-stiffening coefficient in [0, 1000]",
            beta,
        );
    }
    let b = &site.band;
    if !(b.factor.is_finite() && b.factor > -1.0 && b.factor <= 100.0) {
        return fail(
            "site.band.factor",
            "a relative modulus change in (-1, 100] (E must stay positive)",
            b.factor,
        );
    }
    if !(b.width_mm.is_finite() && b.width_mm > 0.0) {
        return fail("site.band.width_mm", "a positive band width in mm", b.width_mm);
    }
    if !b.z_mm.is_finite() {
        return fail("site.band.z_mm", "a finite axial position in mm", b.z_mm);
    }
    let l = site.prestretch;
    if !(l.is_finite() && (0.5..=2.0).contains(&l)) {
        return fail("site.prestretch", "an axial stretch in [0.5, 2]", l);
    }
    Ok(())
}
