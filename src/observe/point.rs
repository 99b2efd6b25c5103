//! Observables of a converged state, as the contracts define them: absolute volume
//! (V0 plus what the pump delivered, ml), pressure (the volume multiplier, mmHg), and
//! the central-section diameters in the AP (extent along x) and LAT (extent along y)
//! views with their mean, and the smallest and largest distances across that section
//! (`widths`); and the two views' diameters of each further section.

use super::section::{section_extent, section_points_in_plane};
use super::widths::widths;
use crate::model::Model;
use crate::solve::{CurvePoint, SectionDiameters};
use crate::units::{mm3_to_ml, mpa_to_mmhg};

/// Observe positions `x` at pressure `pressure_mpa`.
pub fn observe_point(model: &Model, x: &[[f64; 3]], pressure_mpa: f64, newton_iterations: usize) -> CurvePoint {
    let volume = model.enclosed_volume(x);
    // A plane's two views (NaN where the plane misses the surface).
    let views_at = |z: f64| {
        let extent = section_extent(x, &model.edges, z);
        let (ap_mm, lat_mm) = extent.map_or((f64::NAN, f64::NAN), |e| (e.ap(), e.lat()));
        SectionDiameters { ap_mm, lat_mm }
    };
    let main = views_at(model.section_z);
    let (ap, lat) = (main.ap_mm, main.lat_mm);
    let (ex, ey, ez) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let points = section_points_in_plane(x, &model.edges, [0.0, 0.0, model.section_z], ez, ex, ey);
    let w = widths(&points);
    let extra_sections = model.extra_section_z.iter().map(|&z| views_at(z)).collect();
    CurvePoint {
        volume_ml: model.v0_ml + mm3_to_ml(volume - model.v_start),
        pressure_mmhg: mpa_to_mmhg(pressure_mpa),
        diameter_mm: 0.5 * (ap + lat),
        diameter_ap_mm: ap,
        diameter_lat_mm: lat,
        diameter_min_mm: w.map_or(f64::NAN, |w| w.min),
        diameter_max_mm: w.map_or(f64::NAN, |w| w.max),
        extra_sections,
        newton_iterations,
        contact: Default::default(),
    }
}
