//! The smallest and largest distances across a planar section (caliper widths), the
//! "minimum and maximum distances" one reads off a section of the balloon at the valve.
//!
//! For the section's points P in plane coordinates and a unit direction d, the width is
//! w(d) = max_P p·d − min_P p·d. The largest distance across is the set's diameter
//! max_{p,q} |p − q| = max_d w(d); the smallest is min_d w(d). Both depend only on the
//! convex hull H of P (Andrew's monotone chain), and the minimum is attained with d
//! normal to an edge of H (rotating calipers), so
//!   max distance = max over hull vertex pairs |p − q|,
//!   min distance = min over hull edges e of max over hull vertices of dist(p, line(e)).
//! The AP and LAT extents are w(e_x) and w(e_y), so min ≤ AP, LAT ≤ max always.

/// Smallest and largest distances across a section, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Widths {
    pub min: f64,
    pub max: f64,
}

/// Widths of the point set (None when it is empty). With fewer than three hull points
/// (a segment or a point) the smallest width is 0.
pub fn widths(points: &[(f64, f64)]) -> Option<Widths> {
    let hull = convex_hull(points);
    if hull.is_empty() {
        return None;
    }
    let dist = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let max = hull
        .iter()
        .flat_map(|&a| hull.iter().map(move |&b| dist(a, b)))
        .fold(0.0, f64::max);
    if hull.len() < 3 {
        return Some(Widths { min: 0.0, max });
    }
    let n = hull.len();
    let min = (0..n)
        .map(|k| {
            let (a, b) = (hull[k], hull[(k + 1) % n]);
            let len = dist(a, b);
            // Hull vertices all lie on one side of each hull edge: the farthest one's
            // distance is the width normal to that edge.
            hull.iter()
                .map(|&p| ((b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)).abs() / len)
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min);
    Some(Widths { min, max })
}

/// Convex hull, counter-clockwise, without collinear points (Andrew's monotone chain).
fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * p.len());
    for pass in [p.clone(), p.iter().rev().copied().collect()] {
        let base = hull.len();
        for q in pass {
            while hull.len() >= base + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop(); // the last point starts the other chain
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    // Widths are differences of O(10 mm) coordinates: rounding ~1e-14 mm.
    const EPS: f64 = 1e-12;

    #[test]
    fn rectangle_widths_are_its_sides_and_diagonal() {
        let pts = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0), (2.0, 1.0), (4.0, 1.5)];
        let w = widths(&pts).unwrap();
        assert!((w.min - 3.0).abs() < EPS && (w.max - 5.0).abs() < EPS, "{w:?}");
    }

    #[test]
    fn polygon_widths_are_across_corners_and_across_flats() {
        // A regular 32-gon of radius R with a vertex on each axis: the largest distance is
        // 2R (opposite vertices), the smallest 2R cos(π/32) (opposite parallel edges), as
        // the inscribed 16-gon of the coarse balloon gives 19.616 mm for R = 10 mm.
        let ring = |a: f64, b: f64| -> Vec<(f64, f64)> {
            (0..32)
                .map(|k| {
                    let t = TAU * k as f64 / 32.0;
                    (a * t.cos(), b * t.sin())
                })
                .collect()
        };
        let w = widths(&ring(10.0, 10.0)).unwrap();
        assert!((w.max - 20.0).abs() < EPS, "{w:?}");
        assert!((w.min - 20.0 * (TAU / 64.0).cos()).abs() < EPS, "{w:?}");
        // The valve's ellipse: the largest distance is the major axis exactly; the
        // smallest lies between the minor axis across flats and across vertices.
        let w = widths(&ring(11.63, 10.98)).unwrap();
        assert!((w.max - 23.26).abs() < EPS, "{w:?}");
        assert!(w.min <= 21.96 && w.min >= 21.96 * (TAU / 64.0).cos() - EPS, "{w:?}");
    }

    #[test]
    fn rotated_square_min_is_side_max_is_diagonal() {
        let (s, c) = 0.3f64.sin_cos();
        let pts: Vec<_> = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
            .iter()
            .map(|&(x, y)| (c * x - s * y, s * x + c * y))
            .collect();
        let w = widths(&pts).unwrap();
        assert!((w.min - 2.0).abs() < EPS && (w.max - 8f64.sqrt()).abs() < EPS);
    }

    #[test]
    fn degenerate_sets() {
        assert_eq!(widths(&[]), None);
        assert_eq!(widths(&[(1.0, 2.0)]), Some(Widths { min: 0.0, max: 0.0 }));
        let w = widths(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]).unwrap();
        assert!(w.min == 0.0 && (w.max - 8f64.sqrt()).abs() < EPS);
    }
}
