//! The site's pressure–diameter response at the identified parameters, with its 95 %
//! band by the delta method.
//!
//! Along the model curve p(V; θ), d(V; θ), the pressure at a fixed diameter d is
//! p(V*(θ); θ) with d(V*(θ); θ) = d, so dV*/dθ = −(∂d/∂θ)/(dd/dV) and
//!   ∂p/∂θ |_d = ∂p/∂θ − (dp/dV)/(dd/dV) · ∂d/∂θ.
//! (For V0 the two terms cancel exactly, ∂p/∂V0 = −dp/dV and ∂d/∂V0 = −dd/dV: the
//! pressure–diameter response does not depend on the volume offset, which is why it is
//! the site's response.) With g = ∂p/∂φ |_d (φ = log θ, V0 additive) and the reported
//! covariance C of φ, the band is p ± 1.96 √(gᵀ C g).
//! Points: every solved volume and `SUBDIVISIONS` − 1 between each pair (values Hermite,
//! sensitivities linear, `compare::ModelCurve::at`), where the diameter rises (dd/dV > 0;
//! elsewhere p at fixed d is not a function).

use super::compare::{Interpolated, ModelCurve};
use super::identify::{dtheta_dphi, Z95};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Points per solved interval of the reported curve.
pub const SUBDIVISIONS: usize = 4;

/// One point of the site's pressure–diameter curve with its 95 % band.
#[allow(non_snake_case)] // field names are the JSON contract (units in their case)
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PdBandPoint {
    pub diameter_mm: f64,
    pub pressure_mmHg: f64,
    pub pressure_lower95: f64,
    pub pressure_upper95: f64,
    /// The model volume at this point (not part of the site's response).
    pub volume_ml: f64,
}

/// ∂p/∂θ_j at fixed diameter, None where the diameter does not rise with volume.
pub fn pressure_gradient_at_fixed_diameter(m: &Interpolated) -> Option<Vec<f64>> {
    if m.dd_dv.is_nan() || m.dd_dv <= 0.0 || !m.diameter_mm.is_finite() {
        return None;
    }
    let ratio = m.dp_dv / m.dd_dv;
    Some(m.dp.iter().zip(&m.dd).map(|(dp, dd)| dp - ratio * dd).collect())
}

/// The pressure–diameter curve of `mc` (at θ, parameters `paths`) with its band from the
/// covariance `cov` of φ.
pub fn pressure_diameter_band(
    mc: &ModelCurve,
    theta: &[f64],
    paths: &[String],
    cov: &DMatrix<f64>,
) -> Vec<PdBandPoint> {
    let scale = dtheta_dphi(paths, theta);
    let v = &mc.volume_ml;
    let volumes = v
        .windows(2)
        .flat_map(|w| (0..SUBDIVISIONS).map(move |i| w[0] + (w[1] - w[0]) * i as f64 / SUBDIVISIONS as f64));
    volumes
        .chain(v.last().copied())
        .filter_map(|volume| {
            let m = mc.at(volume)?;
            let g = pressure_gradient_at_fixed_diameter(&m)?;
            let g = DVector::from_iterator(g.len(), g.iter().zip(&scale).map(|(a, s)| a * s));
            let half = Z95 * g.dot(&(cov * &g)).max(0.0).sqrt();
            Some(PdBandPoint {
                diameter_mm: m.diameter_mm,
                pressure_mmHg: m.pressure_mmhg,
                pressure_lower95: m.pressure_mmhg - half,
                pressure_upper95: m.pressure_mmhg + half,
                volume_ml: volume,
            })
        })
        .collect()
}

/// The model's pressure at diameter `d` (the first solved interval whose diameters
/// bracket it, bisection in V on the Hermite diameter); None outside the curve.
pub fn pressure_at_diameter(mc: &ModelCurve, d: f64) -> Option<f64> {
    let k = mc
        .diameter_mm
        .windows(2)
        .position(|w| w[0] <= d && d <= w[1] && w[0] < w[1])?;
    let (mut lo, mut hi) = (mc.volume_ml[k], mc.volume_ml[k + 1]);
    // 60 halvings take the bracket to 2⁻⁶⁰ of an increment: below rounding.
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mc.at(mid)?.diameter_mm < d {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(mc.at(0.5 * (lo + hi))?.pressure_mmhg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curve p = a (V − V0)², d = 10 + (V − V0) with parameters (a, V0): at fixed d,
    /// p = a (d − 10)², so ∂p/∂a|_d = (d − 10)² and ∂p/∂V0|_d = 0.
    fn quadratic(a: f64, v0: f64) -> ModelCurve {
        let volume_ml: Vec<f64> = (0..6).map(|i| v0 + i as f64).collect();
        let u: Vec<f64> = volume_ml.iter().map(|v| v - v0).collect();
        ModelCurve {
            pressure_mmhg: u.iter().map(|u| a * u * u).collect(),
            diameter_mm: u.iter().map(|u| 10.0 + u).collect(),
            dp_dv: u.iter().map(|u| 2.0 * a * u).collect(),
            dd_dv: vec![1.0; 6],
            params: vec![
                ("a".into(), u.iter().map(|u| u * u).collect(), vec![0.0; 6]),
                ("inflation.v0_ml".into(), vec![0.0; 6], vec![0.0; 6]),
            ],
            volume_ml,
            views: None,
            extra_sections: Vec::new(),
        }
    }

    #[test]
    fn fixed_diameter_gradient_cancels_v0_and_keeps_the_modulus() {
        let mc = quadratic(2.0, 20.0);
        // At a solved volume (sensitivities are interpolated linearly between them, the
        // values by Hermite, exact on this quadratic): ∂p/∂a|_d = 2² up to rounding, and
        // V0's two terms cancel exactly.
        let m = mc.at(22.0).unwrap();
        let g = pressure_gradient_at_fixed_diameter(&m).unwrap();
        assert!((g[0] - 4.0).abs() < 1e-12, "{g:?}");
        assert!(g[1].abs() < 1e-12, "{g:?}");
        assert!((pressure_at_diameter(&mc, 12.5).unwrap() - 2.0 * 6.25).abs() < 1e-9);
        assert_eq!(pressure_at_diameter(&mc, 9.0), None);
        // The band from σ_ln a = 0.1, σ_V0 = 1 ml: only a contributes: 1.96·0.1·a·2².
        let cov = DMatrix::from_diagonal(&DVector::from_vec(vec![0.01, 1.0]));
        let band = pressure_diameter_band(&mc, &[2.0, 20.0], &["a".into(), "inflation.v0_ml".into()], &cov);
        let p = band.iter().find(|b| (b.diameter_mm - 12.0).abs() < 1e-12).unwrap();
        assert!(
            (p.pressure_upper95 - p.pressure_mmHg - Z95 * 0.1 * 8.0).abs() < 1e-9,
            "{p:?}"
        );
        assert_eq!(band.len(), 5 * SUBDIVISIONS + 1);
    }
}
