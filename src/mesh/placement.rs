//! Placing the straight balloon in the RVOT phantom at a named level, and checking that
//! its deflated start fits the lumen.
//!
//! The balloon is revolved about z with its centre at z = 0 (local coordinates X, Y, Z).
//! At the level's arc length s₀ (a station's s plus `balloon_offset`) the phantom's
//! frame is (c, t, n₁, n₂) ([`PhantomSpec::frame_at`]); the balloon is moved rigidly,
//!   x = c + X n₁ + Y n₂ + Z t,
//! so its centre lies on the centreline, its axis along the local tangent, and its local
//! x and y along the section's AP and LAT axes. A rigid motion keeps every length, area
//! and the enclosed volume (the caps' apices move with it). At the valve level the frame
//! is the identity (c = 0, t = e_z, n₁ = e_x), so the balloon stays where it was built.
//!
//! Fit of the fold: a node at local radius ρ = √(X² + Y²) starts at ρ_f = min(ρ, R)
//! (R = `balloon.start_radius`, ρ_f = ρ without a fold). It spans the lumen section at
//! s = s₀ + Z, whose smaller semi-axis is m(s) = min(AP(s), LAT(s)) / 2, and must lie
//! strictly inside it: ρ_f < m(s), and s must lie within the phantom. This is the
//! straight-tube test; where the centreline bends under the straight balloon the section
//! at s₀ + Z is shifted from the balloon's axis, which the start-gap check of the model
//! (node-to-lumen distance, `Model::start_gap_mm`) catches.

use super::solid::rvot::{Frame, PhantomSpec};
use super::SurfaceMesh;

/// A placement or fit failure, naming the parameter to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlacementError(pub String);

/// Where the balloon goes: arc length and the frame there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub s: f64,
    pub frame: Frame,
}

/// The narrowest fit of the fold: the smallest m(s) − ρ_f over the balloon's nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoldFit {
    /// m(s) − ρ_f at the tightest node, mm (positive: fits).
    pub margin_mm: f64,
    /// Arc length of that node's section, mm.
    pub s_mm: f64,
}

impl Placement {
    /// The frame at the named level shifted by `offset` mm along the centreline.
    pub fn at_level(spec: &PhantomSpec, level: &str, offset: f64) -> Result<Placement, PlacementError> {
        let base = spec.station_s(level).ok_or_else(|| {
            PlacementError(format!(
                "site.rvot.balloon_level = {level:?}; expected \"valve\", \"outflow\" or \"mpa\""
            ))
        })?;
        let s = base + offset;
        if !(s.is_finite() && (-spec.outflow_length..=spec.mpa_length).contains(&s)) {
            return Err(PlacementError(format!(
                "site.rvot.balloon_offset = {offset} mm puts the balloon's centre at s = {s} mm, outside the \
                 phantom's centreline [{}, {}] mm",
                -spec.outflow_length, spec.mpa_length
            )));
        }
        Ok(Placement {
            s,
            frame: spec.frame_at(s),
        })
    }

    /// A local point (balloon frame) in space.
    pub fn map(&self, p: [f64; 3]) -> [f64; 3] {
        let f = &self.frame;
        std::array::from_fn(|i| f.centre[i] + p[0] * f.ap_axis[i] + p[1] * f.lat_axis[i] + p[2] * f.tangent[i])
    }

    /// Move the balloon's nodes and its caps' apices rigidly.
    pub fn apply(&self, surface: &mut SurfaceMesh) {
        for p in &mut surface.nodes {
            *p = self.map(*p);
        }
        for cap in &mut surface.caps {
            cap.apex = self.map(cap.apex);
        }
    }
}

/// Check, on the unplaced balloon (local coordinates), that every node's fold fits the
/// lumen section it spans and that the balloon lies within the phantom's length.
pub fn check_fold_fits(
    spec: &PhantomSpec,
    placement: &Placement,
    local_nodes: &[[f64; 3]],
    start_radius: f64,
) -> Result<FoldFit, PlacementError> {
    let mut fit = FoldFit {
        margin_mm: f64::INFINITY,
        s_mm: placement.s,
    };
    for p in local_nodes {
        let s = placement.s + p[2];
        check_span(spec, placement.s, s)?;
        let rho = p[0].hypot(p[1]);
        let rho_f = if start_radius > 0.0 { rho.min(start_radius) } else { rho };
        let d = spec.diameters(s);
        let margin = 0.5 * d.ap.min(d.lat) - rho_f;
        if margin < fit.margin_mm {
            fit = FoldFit {
                margin_mm: margin,
                s_mm: s,
            };
        }
    }
    if fit.margin_mm <= 0.0 {
        let d = spec.diameters(fit.s_mm);
        return Err(PlacementError(format!(
            "balloon.start_radius = {start_radius} mm: the folded balloon does not fit the RVOT lumen; at s = {:.2} mm \
             along the centreline the lumen is {:.2} x {:.2} mm (AP x LAT) and the fold reaches {:.2} mm beyond its \
             smaller semi-axis {:.2} mm; set balloon.start_radius below {:.2} mm (0 means no fold)",
            fit.s_mm,
            d.ap,
            d.lat,
            -fit.margin_mm,
            0.5 * d.ap.min(d.lat),
            0.5 * d.ap.min(d.lat)
        )));
    }
    Ok(fit)
}

fn check_span(spec: &PhantomSpec, s0: f64, s: f64) -> Result<(), PlacementError> {
    let (lo, hi) = (-spec.outflow_length, spec.mpa_length);
    if s < lo {
        return Err(PlacementError(format!(
            "the balloon reaches s = {s:.2} mm, beyond the phantom's outflow end at {lo} mm (centre at s = {s0} mm): \
             lengthen site.rvot.outflow.distance to at least {:.1} mm or move site.rvot.balloon_offset",
            -s
        )));
    }
    if s > hi {
        return Err(PlacementError(format!(
            "the balloon reaches s = {s:.2} mm, beyond the phantom's MPA end at {hi} mm (centre at s = {s0} mm): \
             lengthen site.rvot.mpa.distance to at least {s:.1} mm or move site.rvot.balloon_offset"
        )));
    }
    Ok(())
}
