//! Site physics beyond a uniform linear wall, each a model extension with parameters by
//! path (the diagnosis's site candidates, `diagnose::candidates`):
//!
//! * [`support`] — `site.support.k` (MPa/mm): perivascular tissue as normal springs on
//!   the wall's outer surface, Π_s = ½ k Σ_n A_n ((x_n − X_n)·n_n)²;
//! * `site.wall.stiffening` (β): W += β E (tr E²)² (`material::wall::site_terms`);
//! * [`band`] — `site.band.{factor, z_mm, width_mm}`: E(z) = E (1 + a s(z));
//! * [`prestretch`] — `site.prestretch` (λ): the meshed tube is its stress-free state
//!   stretched axially by λ (ends held at that length), W evaluated at C_e = G C G.
//!
//! Every term is zero at its null (k = 0, β = 0, a = 0, λ = 1) and smooth through it, and
//! each is an energy, so the tangent stays symmetric; none changes the mesh, so the
//! sensitivities of `inverse::sensitivity` (residual derivative at fixed positions) apply.

pub mod band;
pub mod prestretch;
pub mod support;

use crate::material::wall::SiteTerms;
use crate::model::{Model, ModelError};
use crate::problem::SiteSpec;

/// Add the site terms of `site` to a model whose wall is built.
pub fn apply(model: &mut Model, site: &SiteSpec, straight_tube: bool) -> Result<(), ModelError> {
    let Some(wall) = model.wall.as_mut() else {
        return Ok(());
    };
    let bad = |msg: String| ModelError::Unsupported(msg);
    let needs_plain = site.wall.stiffening != 0.0 || site.prestretch != 1.0;
    if needs_plain && site.wall.mean_dilatation {
        return Err(bad(
            "site.wall.stiffening and site.prestretch need site.wall.mean_dilatation = false".into(),
        ));
    }
    if site.prestretch != 1.0 && !straight_tube {
        return Err(bad(format!(
            "site.prestretch = {}: an axial pre-stretch along z is defined for the generated straight tube only",
            site.prestretch
        )));
    }
    let base = wall.material.with_terms(SiteTerms {
        stiffening: site.wall.stiffening,
        ..SiteTerms::IDENTITY
    });
    let prestretch = [prestretch::lateral_stretch(&base, site.prestretch)?, site.prestretch];
    let factors = band::element_factors(wall, &model.mesh.nodes, &site.band)?;
    let terms = |factor: f64| SiteTerms {
        factor,
        stiffening: site.wall.stiffening,
        prestretch,
    };
    if factors.iter().any(|&f| !terms(f).is_identity()) {
        wall.element_materials = factors.iter().map(|&f| wall.material.with_terms(terms(f))).collect();
    }
    if site.support.k != 0.0 {
        let outer = wall.mesh.face_sets.get("outer").ok_or_else(|| {
            bad(
                "site.support.k > 0 needs the wall's outer surface (face set \"outer\"), which this wall mesh lacks"
                    .into(),
            )
        })?;
        model.support = Some(support::Support::on_faces(
            &wall.mesh.nodes,
            outer,
            wall.first_node,
            site.support.k,
        ));
    }
    Ok(())
}
