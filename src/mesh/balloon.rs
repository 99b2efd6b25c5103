//! The balloon surface from its zero-pressure meridian (z, r), revolved about the z axis.
//!
//! Each straight segment of the profile is cut into ⌈L/h⌉ equal elements (h the target
//! element length); rings of `n_around` nodes sit at θ_k = 2πk/n. Node (j, k) is at
//! (r_j cos θ_k, r_j sin θ_k, z_j). Quad (j, k) has nodes (j,k), (j,k+1), (j+1,k+1),
//! (j+1,k): ξ runs around (+θ), η along +z, so x_ξ × x_η points away from the axis.
//! The two end rings are closed by flat caps with their apex on the axis.

use super::{CapFan, MeshError, SurfaceMesh};

/// Length of each segment of the profile, in its order.
pub fn segment_lengths(profile: &[[f64; 2]]) -> Vec<f64> {
    profile
        .windows(2)
        .map(|pair| ((pair[1][0] - pair[0][0]).powi(2) + (pair[1][1] - pair[0][1]).powi(2)).sqrt())
        .collect()
}

/// Elements on a segment of this length: the fewest no longer than `element_length`.
pub fn segment_elements(length: f64, element_length: f64) -> usize {
    (length / element_length).ceil().max(1.0) as usize
}

/// Stations (z, r) along the meridian after subdividing each segment.
pub fn meridian_stations(profile: &[[f64; 2]], element_length: f64) -> Vec<[f64; 2]> {
    let mut stations = vec![profile[0]];
    for (pair, length) in profile.windows(2).zip(segment_lengths(profile)) {
        let [z0, r0] = pair[0];
        let [z1, r1] = pair[1];
        let n = segment_elements(length, element_length);
        for i in 1..=n {
            let t = i as f64 / n as f64;
            stations.push([z0 + t * (z1 - z0), r0 + t * (r1 - r0)]);
        }
    }
    stations
}

/// Revolve a meridian into a quad surface with capped ends.
pub fn revolve_profile(profile: &[[f64; 2]], n_around: usize, element_length: f64) -> Result<SurfaceMesh, MeshError> {
    if profile.len() < 2 || n_around < 3 || element_length.is_nan() || element_length <= 0.0 {
        return Err(MeshError::BadProfile {
            reason: "need at least two profile points, 3 elements around and a positive element length".into(),
        });
    }
    if let Some(i) =
        (0..profile.len()).find(|&i| profile[i][1].is_nan() || profile[i][1] <= 0.0 || !profile[i][0].is_finite())
    {
        return Err(MeshError::BadProfile {
            reason: format!("profile point {i} must have finite z and radius > 0 (an axis crossing has no ring)"),
        });
    }
    let stations = meridian_stations(profile, element_length);
    let mut nodes = Vec::with_capacity(stations.len() * n_around);
    for &[z, r] in &stations {
        for k in 0..n_around {
            let theta = std::f64::consts::TAU * k as f64 / n_around as f64;
            nodes.push([r * theta.cos(), r * theta.sin(), z]);
        }
    }
    let id = |j: usize, k: usize| j * n_around + (k % n_around);
    let mut quads = Vec::with_capacity((stations.len() - 1) * n_around);
    for j in 0..stations.len() - 1 {
        for k in 0..n_around {
            quads.push([id(j, k), id(j, k + 1), id(j + 1, k + 1), id(j + 1, k)]);
        }
    }
    let last = stations.len() - 1;
    let bottom: Vec<usize> = (0..n_around).map(|k| id(0, k)).collect();
    let top: Vec<usize> = (0..n_around).map(|k| id(last, k)).collect();
    // Seen from outside (below), the bottom ring runs clockwise in θ: reverse it.
    let bottom_cap: Vec<usize> = bottom.iter().rev().copied().collect();
    let caps = vec![
        CapFan {
            apex: [0.0, 0.0, stations[0][0]],
            ring: bottom_cap,
        },
        CapFan {
            apex: [0.0, 0.0, stations[last][0]],
            ring: top.clone(),
        },
    ];
    Ok(SurfaceMesh {
        nodes,
        quads,
        caps,
        rings: vec![bottom, top],
    })
}

/// Volume of the solid of revolution of the profile (exact, frustum by frustum), mm³.
pub fn profile_volume(profile: &[[f64; 2]]) -> f64 {
    profile
        .windows(2)
        .map(|p| {
            let (h, r0, r1) = (p[1][0] - p[0][0], p[0][1], p[1][1]);
            std::f64::consts::PI * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check_closed;

    const PTSX405: [[f64; 2]; 4] = [[-34.05, 2.0], [-24.05, 20.0], [24.05, 20.0], [34.05, 2.0]];

    #[test]
    fn ptsx405_profile_volume_is_near_the_study_v0() {
        // Frustum sums are exact: 69.74 ml against the study's measured 69.75 ml.
        let v_ml = profile_volume(&PTSX405) / 1000.0;
        assert!((v_ml - 69.75).abs() < 0.05, "{v_ml}");
    }

    #[test]
    fn revolved_surface_is_closed_and_counts_match() {
        let mesh = revolve_profile(&PTSX405, 64, 1.55).unwrap();
        check_closed(&mesh).unwrap();
        // 48.1/1.55 -> 32, 20.59/1.55 -> 14 per cone: 60 along x 64 around.
        assert_eq!(mesh.quads.len(), 60 * 64);
        assert_eq!(mesh.rings.len(), 2);
        assert!(mesh.rings.iter().all(|r| r.len() == 64));
    }

    #[test]
    fn bad_profile_is_an_error() {
        assert!(revolve_profile(&[[0.0, 1.0]], 16, 1.0).is_err());
        assert!(revolve_profile(&[[0.0, 0.0], [1.0, 1.0]], 16, 1.0).is_err());
    }
}
