//! `stiff_band`: a stiffer band of the wall, E(z) = E (1 + a s(z)),
//!
//!   s(z) = [tanh((z − z_c + w/2)/δ) − tanh((z − z_c − w/2)/δ)] / (2 tanh(w/(2δ))),
//!
//! a plateau of width w (`site.band.width_mm`) centred at z_c (`site.band.z_mm`) with
//! s(z_c) = 1, s → 0 far away, and smooth edges of length δ = w/4, so that s and every
//! element's factor are smooth in z_c and w (the band's centre has a derivative as long
//! as δ is not below the element length). a = `site.band.factor` > −1. Evaluated at each
//! hex's reference centroid: E is constant per element.

use crate::model::{ModelError, Wall};
use crate::problem::BandSpec;

/// s(z) of the band.
pub fn profile(z: f64, centre: f64, width: f64) -> f64 {
    let delta = 0.25 * width;
    let half = 0.5 * width;
    (((z - centre + half) / delta).tanh() - ((z - centre - half) / delta).tanh()) / (2.0 * (half / delta).tanh())
}

/// 1 + a s(z_e) per hex of `wall` (global `nodes`); all 1 when a = 0.
pub fn element_factors(wall: &Wall, nodes: &[[f64; 3]], band: &BandSpec) -> Result<Vec<f64>, ModelError> {
    if band.factor == 0.0 {
        return Ok(vec![1.0; wall.hexes.len()]);
    }
    let (lo, hi) = nodes[wall.first_node..]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[2]), b.max(p[2]))
        });
    if !(band.z_mm >= lo && band.z_mm <= hi) {
        return Err(ModelError::Unsupported(format!(
            "site.band.z_mm = {} mm lies outside the wall, which spans z = {lo:.3} .. {hi:.3} mm",
            band.z_mm
        )));
    }
    Ok(wall
        .hexes
        .iter()
        .map(|h| {
            let z = 0.125 * h.nodes.iter().map(|&n| nodes[n][2]).sum::<f64>();
            1.0 + band.factor * profile(z, band.z_mm, band.width_mm)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::profile;

    #[test]
    fn plateau_is_one_at_the_centre_half_at_the_edges_and_fades() {
        assert!((profile(3.0, 3.0, 8.0) - 1.0).abs() < 1e-15);
        // At z_c ± w/2 the two tanh terms are tanh(0) and ∓tanh(w/δ) = tanh(4).
        let edge = profile(7.0, 3.0, 8.0);
        assert!((edge - 4f64.tanh() / (2.0 * 2f64.tanh())).abs() < 1e-15, "{edge}");
        assert!(profile(30.0, 3.0, 8.0) < 1e-9);
        assert!(
            (profile(1.0, 3.0, 8.0) - profile(5.0, 3.0, 8.0)).abs() < 1e-15,
            "symmetric"
        );
    }
}
