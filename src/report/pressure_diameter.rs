//! The site's pressure–diameter response as an SVG plot (`pressure_diameter.svg` beside
//! identify.json): what a cardiologist looks at after a fit.
//!
//! Pressure p (mmHg) against balloon diameter d (mm): the fitted curve, its 95 % band
//! p ± 1.96 √(gᵀCg) at fixed d (`inverse::band`), and the recorded samples that carry a
//! diameter. Both axes are linear, mapped as x = m + (d − d_min)/(d_max − d_min)·(W − 2m)
//! and y = H − m − (p − p_min)/(p_max − p_min)·(H − 2m), so a higher pressure is drawn
//! higher up.

use crate::inverse::band::PdBandPoint;
use crate::inverse::Recording;
use std::fmt::Write;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 420.0;
const MARGIN: f64 = 56.0;
/// Tick labels per axis (about; the step is rounded to 1, 2 or 5 × 10^k).
const TICKS: f64 = 6.0;

/// The plot, or None when the band has fewer than two points (nothing to draw a curve
/// through: the diameter never rose with volume).
pub fn pressure_diameter_svg(points: &[PdBandPoint], recording: &Recording) -> Option<String> {
    let curve: Vec<&PdBandPoint> = points.iter().filter(|q| finite_point(q)).collect();
    if curve.len() < 2 {
        return None;
    }
    let recorded: Vec<(f64, f64)> = recording
        .samples
        .iter()
        .filter_map(|s| s.diameter_mm.map(|d| (d, s.pressure_mmhg)))
        .filter(|(d, p)| d.is_finite() && p.is_finite())
        .collect();
    let x_range = range(curve.iter().map(|q| q.diameter_mm).chain(recorded.iter().map(|r| r.0)));
    let y_range = range(
        curve
            .iter()
            .flat_map(|q| [q.pressure_lower95, q.pressure_upper95])
            .chain(recorded.iter().map(|r| r.1)),
    );
    let sx = |d: f64| MARGIN + (d - x_range.0) / (x_range.1 - x_range.0) * (WIDTH - 2.0 * MARGIN);
    let sy = |p: f64| HEIGHT - MARGIN - (p - y_range.0) / (y_range.1 - y_range.0) * (HEIGHT - 2.0 * MARGIN);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{MARGIN}" y="20">Pressure against diameter: the fit (blue) with its 95 % band; the recording (grey)</text>"#
    );
    axes(&mut s, x_range, y_range, &sx, &sy);
    let upper = curve.iter().map(|q| (sx(q.diameter_mm), sy(q.pressure_upper95)));
    let lower = curve.iter().rev().map(|q| (sx(q.diameter_mm), sy(q.pressure_lower95)));
    let band: Vec<(f64, f64)> = upper.chain(lower).collect();
    let _ = writeln!(
        s,
        r##"<polygon class="band" points="{}" fill="#9ec3ef" fill-opacity="0.6" stroke="none"/>"##,
        svg_points(&band)
    );
    for &(d, p) in &recorded {
        let _ = writeln!(
            s,
            r##"<circle class="recorded" cx="{:.1}" cy="{:.1}" r="2" fill="#777"/>"##,
            sx(d),
            sy(p)
        );
    }
    let line: Vec<(f64, f64)> = curve.iter().map(|q| (sx(q.diameter_mm), sy(q.pressure_mmHg))).collect();
    let _ = writeln!(
        s,
        r##"<polyline class="fit" points="{}" fill="none" stroke="#1f5fbf" stroke-width="2"/>"##,
        svg_points(&line)
    );
    s.push_str("</svg>\n");
    Some(s)
}

fn finite_point(q: &PdBandPoint) -> bool {
    [q.diameter_mm, q.pressure_mmHg, q.pressure_lower95, q.pressure_upper95]
        .iter()
        .all(|v| v.is_finite())
}

/// (min, max) of the values, widened to a non-empty interval.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let pad = ((hi - lo) * 0.03).max(1e-6 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// A tick step of 1, 2 or 5 × 10^k giving about `TICKS` ticks over the range.
fn tick_step((lo, hi): (f64, f64)) -> f64 {
    let raw = (hi - lo) / TICKS;
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&step| step >= raw)
        .unwrap_or(10.0 * decade)
}

fn ticks(range: (f64, f64)) -> Vec<f64> {
    let step = tick_step(range);
    let first = (range.0 / step).ceil() as i64;
    let last = (range.1 / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn axes(s: &mut String, x: (f64, f64), y: (f64, f64), sx: &dyn Fn(f64) -> f64, sy: &dyn Fn(f64) -> f64) {
    let (left, right, bottom, top) = (MARGIN, WIDTH - MARGIN, HEIGHT - MARGIN, MARGIN);
    let _ = writeln!(
        s,
        r#"<path d="M{left},{top} L{left},{bottom} L{right},{bottom}" fill="none" stroke="black"/>"#
    );
    for d in ticks(x) {
        let _ = writeln!(
            s,
            r#"<line x1="{0:.1}" x2="{0:.1}" y1="{bottom}" y2="{1}" stroke="black"/><text x="{0:.1}" y="{2}" text-anchor="middle">{3}</text>"#,
            sx(d),
            bottom + 4.0,
            bottom + 18.0,
            label(d)
        );
    }
    for p in ticks(y) {
        let _ = writeln!(
            s,
            r#"<line x1="{0}" x2="{left}" y1="{1:.1}" y2="{1:.1}" stroke="black"/><text x="{2}" y="{3:.1}" text-anchor="end">{4}</text>"#,
            left - 4.0,
            sy(p),
            left - 6.0,
            sy(p) + 4.0,
            label(p)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{}" text-anchor="middle">balloon diameter (mm)</text>"#,
        (left + right) / 2.0,
        HEIGHT - 12.0
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(14,{:.1}) rotate(-90)" text-anchor="middle">pressure (mmHg)</text>"#,
        (top + bottom) / 2.0
    );
}

/// A tick label without float noise (0.30000000000000004 → 0.3).
fn label(v: f64) -> String {
    let text = format!("{:.6}", v);
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn svg_points(points: &[(f64, f64)]) -> String {
    points
        .iter()
        .map(|(x, y)| format!("{x:.1},{y:.1}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests;
