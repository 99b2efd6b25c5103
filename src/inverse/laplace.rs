//! The study's starting estimate of the wall stiffness from Laplace's law: the balloon
//! pressure is taken as the wall's transmural pressure, the wall as a thin cylinder,
//!   σ_θ = p r / h,  ε_θ = (d − d0)/d0,  E0 = σ_θ / ε_θ = p r / (h ε_θ),
//! with r = d/2 the loaded radius (border distance at maximum pressure) and d0 the
//! unloaded one (border distance at zero pressure). Only a start: it ignores the
//! balloon's own tension, the end fixation and the finite strain.

use crate::units::mmhg_to_mpa;

/// E0 (MPa) from the pressure (mmHg), unloaded and loaded diameters (mm), wall thickness (mm).
pub fn laplace_e0(pressure_mmhg: f64, d0_mm: f64, d_mm: f64, wall_thickness_mm: f64) -> Option<f64> {
    let strain = (d_mm - d0_mm) / d0_mm;
    (strain > 0.0 && wall_thickness_mm > 0.0)
        .then(|| mmhg_to_mpa(pressure_mmhg) * 0.5 * d_mm / (wall_thickness_mm * strain))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_the_study_test_4_start() {
        // Test 4: 120.39 mmHg, valve level 22.61 mm unloaded, 29.96 mm at the end, 1.2 mm
        // wall: 0.01605 MPa × 14.98 mm / (1.2 mm × 0.325) = 0.62 MPa; the study quotes
        // 0.60 MPa (its rounding of the same numbers, reference/PAPER_FACTS.md).
        let e0 = laplace_e0(120.39, 22.61, 29.96, 1.2).unwrap();
        assert!((e0 - 0.6166).abs() < 0.002, "{e0}");
        assert!((e0 - 0.60).abs() < 0.03);
        assert!(laplace_e0(100.0, 20.0, 19.0, 1.2).is_none(), "no stretch, no estimate");
    }
}
