//! Which mesh entity gives each extreme of a section, and the derivative of the
//! section's extents with respect to node motions.
//!
//! The AP diameter is x_max − x_min of the intersection points of the surface's edges
//! with the plane z = z0. Each intersection is either a node lying in the plane or the
//! point P = x_i + t (x_j − x_i), t = (z0 − z_i)/(z_j − z_i), of a crossing edge, so
//!   dP = dx_i + t (dx_j − dx_i) + (x_j − x_i) dt,  dt = −((1 − t) dz_i + t dz_j)/(z_j − z_i).
//! The extent is only piecewise smooth: where the extreme switches from one edge or node
//! to another its derivative jumps. Between switches it is the derivative of the
//! current extreme point; for a node lying in the plane it is that node's coordinate
//! derivative (exact while the node stays in the plane, e.g. the central ring of a
//! balloon symmetric about z0).

/// An intersection point of the section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SectionPoint {
    Node(usize),
    Edge { i: usize, j: usize, t: f64 },
}

impl SectionPoint {
    pub fn position(&self, x: &[[f64; 3]]) -> [f64; 3] {
        match *self {
            SectionPoint::Node(k) => x[k],
            SectionPoint::Edge { i, j, t } => std::array::from_fn(|c| x[i][c] + t * (x[j][c] - x[i][c])),
        }
    }

    /// Change of the point's position for node changes `dx` (first order).
    pub fn derivative(&self, x: &[[f64; 3]], dx: &[[f64; 3]]) -> [f64; 3] {
        match *self {
            SectionPoint::Node(k) => dx[k],
            SectionPoint::Edge { i, j, t } => {
                let dz = x[j][2] - x[i][2];
                let dt = -((1.0 - t) * dx[i][2] + t * dx[j][2]) / dz;
                std::array::from_fn(|c| dx[i][c] + t * (dx[j][c] - dx[i][c]) + (x[j][c] - x[i][c]) * dt)
            }
        }
    }
}

/// The four extreme points (x_min, x_max, y_min, y_max) of the section z = z0.
pub fn extreme_points(x: &[[f64; 3]], edges: &[[usize; 2]], z0: f64, tol: f64) -> Option<[SectionPoint; 4]> {
    let dist = |k: usize| {
        let d = x[k][2] - z0;
        if d.abs() <= tol {
            0.0
        } else {
            d
        }
    };
    let mut best: Option<[(f64, SectionPoint); 4]> = None;
    let mut consider = |p: SectionPoint| {
        let q = p.position(x);
        let keys = [-q[0], q[0], -q[1], q[1]];
        let current = best.get_or_insert([(f64::NEG_INFINITY, p); 4]);
        for (slot, key) in current.iter_mut().zip(keys) {
            if key > slot.0 {
                *slot = (key, p);
            }
        }
    };
    for &[i, j] in edges {
        let (di, dj) = (dist(i), dist(j));
        if di == 0.0 {
            consider(SectionPoint::Node(i));
        }
        if dj == 0.0 {
            consider(SectionPoint::Node(j));
        }
        if di * dj < 0.0 {
            consider(SectionPoint::Edge {
                i,
                j,
                t: di / (di - dj),
            });
        }
    }
    best.map(|b| b.map(|(_, p)| p))
}

/// d(AP), d(LAT) for node changes `dx`, from the extreme points.
pub fn diameter_derivatives(points: &[SectionPoint; 4], x: &[[f64; 3]], dx: &[[f64; 3]]) -> (f64, f64) {
    let d: Vec<[f64; 3]> = points.iter().map(|p| p.derivative(x, dx)).collect();
    (d[1][0] - d[0][0], d[3][1] - d[2][1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_point_derivative_matches_finite_differences() {
        let x = vec![[1.0, 0.2, -0.5], [1.3, -0.1, 0.7]];
        let dx = vec![[0.3, -0.2, 0.1], [-0.4, 0.5, 0.25]];
        let z0 = 0.1;
        let point = |x: &[[f64; 3]]| {
            let t = (z0 - x[0][2]) / (x[1][2] - x[0][2]);
            SectionPoint::Edge { i: 0, j: 1, t }.position(x)
        };
        let t = (z0 - x[0][2]) / (x[1][2] - x[0][2]);
        let analytic = SectionPoint::Edge { i: 0, j: 1, t }.derivative(&x, &dx);
        // Central differences of a rational function: O(h²) truncation, h = 1e-6.
        let h = 1e-6;
        let shift = |s: f64| -> Vec<[f64; 3]> {
            x.iter()
                .zip(&dx)
                .map(|(p, d)| std::array::from_fn(|c| p[c] + s * d[c]))
                .collect()
        };
        let (pp, pm) = (point(&shift(h)), point(&shift(-h)));
        for c in 0..3 {
            let fd = (pp[c] - pm[c]) / (2.0 * h);
            assert!((fd - analytic[c]).abs() < 1e-8, "{c}: {fd} vs {}", analytic[c]);
        }
        // The point stays in the plane.
        assert!(analytic[2].abs() < 1e-14);
    }
}
