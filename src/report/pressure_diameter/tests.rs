//! The p–d plot draws what it is given where the axes say: checked by reading the
//! coordinates back out of the SVG and inverting the axis maps of the module doc.

use super::*;
use crate::inverse::recording::Sample;

/// A linear site response p = 4 (d − 28) on 28…33 mm with a band ±2 mmHg, and three
/// recorded samples (one without a diameter, which the plot must leave out).
fn fixture() -> (Vec<PdBandPoint>, Recording) {
    let points = (0..6)
        .map(|i| {
            let d = 28.0 + i as f64;
            let p = 4.0 * (d - 28.0);
            PdBandPoint {
                diameter_mm: d,
                pressure_mmHg: p,
                pressure_lower95: p - 2.0,
                pressure_upper95: p + 2.0,
                volume_ml: 36.0 + i as f64,
            }
        })
        .collect();
    let sample = |v: f64, p: f64, d: Option<f64>| Sample {
        time_s: v,
        volume_ml: v,
        pressure_mmhg: p,
        diameter_mm: d,
        diameter_ap_mm: None,
        diameter_lat_mm: None,
        extra_diameters_mm: Vec::new(),
    };
    let recording = Recording {
        source: "fixture".into(),
        samples: vec![
            sample(36.0, 0.5, Some(28.2)),
            sample(37.0, 3.0, None),
            sample(38.0, 8.5, Some(30.1)),
        ],
    };
    (points, recording)
}

/// The (x, y) pairs of the `points` attribute of the element of class `class`.
fn points_of(svg: &str, class: &str) -> Vec<(f64, f64)> {
    let start = svg.find(&format!(r#"class="{class}" points=""#)).unwrap() + class.len() + 17;
    let end = start + svg[start..].find('"').unwrap();
    svg[start..end]
        .split(' ')
        .map(|xy| {
            let (x, y) = xy.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

#[test]
fn the_fitted_curve_band_and_recording_are_drawn_on_their_axes() {
    let (points, recording) = fixture();
    let svg = pressure_diameter_svg(&points, &recording).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let line = points_of(&svg, "fit");
    let band = points_of(&svg, "band");
    assert_eq!(line.len(), 6);
    assert_eq!(band.len(), 12, "upper edge out, lower edge back");
    // Inside the canvas, and higher pressure drawn higher (smaller y).
    for &(x, y) in line.iter().chain(&band) {
        assert!((0.0..=WIDTH).contains(&x) && (0.0..=HEIGHT).contains(&y), "({x}, {y})");
    }
    assert!(line.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 < w[0].1));
    // The band encloses the curve: at each diameter its upper edge above, lower below.
    for (i, &(x, y)) in line.iter().enumerate() {
        let (up, down) = (band[i], band[11 - i]);
        assert_eq!((up.0, down.0), (x, x));
        assert!(up.1 < y && y < down.1);
    }
    // The axes are linear: the curve's points are collinear on the canvas, as p(d) is
    // (rounding to 0.1 px in the file: slopes agree to 1 %).
    let slope = |a: (f64, f64), b: (f64, f64)| (b.1 - a.1) / (b.0 - a.0);
    let s0 = slope(line[0], line[5]);
    assert!(line.windows(2).all(|w| (slope(w[0], w[1]) / s0 - 1.0).abs() < 0.01));
    // Only the samples with a diameter are drawn.
    assert_eq!(svg.matches(r#"class="recorded""#).count(), 2);
}

#[test]
fn a_band_of_fewer_than_two_points_draws_nothing() {
    let (points, recording) = fixture();
    assert!(pressure_diameter_svg(&points[..1], &recording).is_none());
    let mut broken = points.clone();
    for q in broken.iter_mut().skip(1) {
        q.pressure_upper95 = f64::NAN;
    }
    assert!(pressure_diameter_svg(&broken, &recording).is_none());
}

#[test]
fn ticks_are_round_numbers_inside_the_range() {
    for range in [(27.4, 33.6), (-2.0, 22.0), (0.001, 0.0042)] {
        let t = ticks(range);
        assert!(t.len() >= 3 && t.len() <= 12, "{range:?}: {t:?}");
        let step = t[1] - t[0];
        let mantissa = step / 10f64.powf(step.log10().floor());
        assert!([1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-9), "{step}");
        assert!(t.iter().all(|v| (range.0..=range.1).contains(v)));
    }
    assert_eq!(label(0.30000000000000004), "0.3");
    assert_eq!(label(30.0), "30");
}
