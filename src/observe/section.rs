//! Balloon diameter at a section plane, as measured on two fluoroscopy views.
//!
//! The section is the spatial plane {x : (x − o)·n = 0} (not a material
//! ring), cut through the surface's edges. With signed distances
//! d_i = (x_i − o)·n̂, where values |d_i| ≤ tol count as zero:
//!
//! ```text
//! node i with d_i = 0                     →  point x_i
//! edge (i, j) with d_i d_j < 0            →  point x_i + t (x_j − x_i),  t = d_i / (d_i − d_j)
//! extent along an in-plane unit axis u    =  [min (x − o)·u, max (x − o)·u] over the points
//! ```
//!
//! Standard views: axis z, o = (0, 0, z0), n = e_z. The AP view looks along
//! y, so AP = extent along x; the LAT view looks along x, so LAT = extent
//! along y; the diameter is (AP + LAT) / 2.
//!
//! tol = [`SECTION_REL_TOL`] × L, L the largest side of the bounding box of
//! the edges' nodes. It must exceed the rounding in node coordinates (a ring
//! meant to lie at z0 is typically off by a few ulp, ~1e-15 L) and stay far
//! below any geometric length (1e-9 × 40 mm = 4e-8 mm, against elements of
//! ~0.5 mm and a fluoroscopic resolution of ~0.1 mm). Snapping a node to the
//! plane moves its point by at most tol / sin(angle between edge and plane).

/// Relative tolerance for a node to count as lying on the section plane.
pub const SECTION_REL_TOL: f64 = 1e-9;

/// Extent of a planar section. For [`section_extent`], x and y are the
/// spatial axes; for [`section_extent_in_plane`], x stands for `axis_u` and
/// y for `axis_v`, both measured from `origin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionExtent {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
    /// Number of section points: on-plane nodes plus crossed edges.
    pub points: usize,
}

impl SectionExtent {
    /// Diameter seen in the AP view (looking along y): extent along x.
    pub fn ap(&self) -> f64 {
        self.x_max - self.x_min
    }

    /// Diameter seen in the LAT view (looking along x): extent along y.
    pub fn lat(&self) -> f64 {
        self.y_max - self.y_min
    }

    /// The reported diameter, the mean of the two views.
    pub fn mean(&self) -> f64 {
        0.5 * (self.ap() + self.lat())
    }

    fn empty() -> Self {
        SectionExtent {
            x_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            y_min: f64::INFINITY,
            y_max: f64::NEG_INFINITY,
            points: 0,
        }
    }

    fn push(&mut self, u: f64, v: f64) {
        self.x_min = self.x_min.min(u);
        self.x_max = self.x_max.max(u);
        self.y_min = self.y_min.min(v);
        self.y_max = self.y_max.max(v);
        self.points += 1;
    }
}

use crate::vec3::{dot, sub, Vec3};

/// Intersect the surface's edges with the plane z = z0: an edge (i, j) with z_i - z0 and z_j - z0 of strictly opposite sign gives the interpolated point; a node lying within `tol` of the plane counts as a point itself. None if the plane misses the surface.
///
/// `tol` is [`SECTION_REL_TOL`] times the mesh's bounding-box size (see the
/// module doc); nodes within it are on the plane, and their edges are not
/// crossing ones.
pub fn section_extent(positions: &[[f64; 3]], edges: &[[usize; 2]], z0: f64) -> Option<SectionExtent> {
    let (ex, ey, ez) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    // With these axes (x − o)·e_x is exactly x, so the extents are the
    // spatial coordinates without rounding.
    section_extent_in_plane(positions, edges, [0.0, 0.0, z0], ez, ex, ey)
}

/// Section of the surface by the plane through `origin` with normal `normal`
/// (any length), with extents measured from `origin` along the in-plane unit
/// axes `axis_u` (reported as x) and `axis_v` (reported as y). Same rules and
/// tolerance as [`section_extent`].
///
/// # Panics
/// If `normal` is zero or the axes are not unit vectors orthogonal to it:
/// extents along such axes would not be lengths in the plane.
pub fn section_extent_in_plane(
    positions: &[[f64; 3]],
    edges: &[[usize; 2]],
    origin: [f64; 3],
    normal: [f64; 3],
    axis_u: [f64; 3],
    axis_v: [f64; 3],
) -> Option<SectionExtent> {
    let mut ext = SectionExtent::empty();
    for (u, v) in section_points_in_plane(positions, edges, origin, normal, axis_u, axis_v) {
        ext.push(u, v);
    }
    (ext.points > 0).then_some(ext)
}

/// The section's points (on-plane nodes and crossed edges) in the plane's (u, v)
/// coordinates, with the rules of [`section_extent_in_plane`] (which panics likewise).
pub fn section_points_in_plane(
    positions: &[[f64; 3]],
    edges: &[[usize; 2]],
    origin: [f64; 3],
    normal: [f64; 3],
    axis_u: [f64; 3],
    axis_v: [f64; 3],
) -> Vec<(f64, f64)> {
    let n = unit_normal(normal);
    check_axis(axis_u, n);
    check_axis(axis_v, n);
    let tol = SECTION_REL_TOL * mesh_size(positions, edges);
    // Distances within tol are snapped to zero so that a node counts once, as
    // itself, and never again as the end of a "crossing" edge.
    let dist = |i: usize| {
        let d = dot(sub(positions[i], origin), n);
        if d.abs() <= tol {
            0.0
        } else {
            d
        }
    };
    let coords = |i: usize| {
        let r = sub(positions[i], origin);
        (dot(r, axis_u), dot(r, axis_v))
    };
    let mut points = Vec::new();
    let mut counted = vec![false; positions.len()];
    for &[i, j] in edges {
        let (di, dj) = (dist(i), dist(j));
        for (k, dk) in [(i, di), (j, dj)] {
            if dk == 0.0 && !counted[k] {
                counted[k] = true;
                points.push(coords(k));
            }
        }
        if di * dj < 0.0 {
            let t = di / (di - dj);
            let ((ui, vi), (uj, vj)) = (coords(i), coords(j));
            points.push((ui + t * (uj - ui), vi + t * (vj - vi)));
        }
    }
    points
}

fn unit_normal(normal: Vec3) -> Vec3 {
    let len = dot(normal, normal).sqrt();
    assert!(len > 0.0 && len.is_finite(), "section normal {normal:?}");
    normal.map(|c| c / len)
}

fn check_axis(axis: Vec3, n: Vec3) {
    let ok = (dot(axis, axis) - 1.0).abs() < 1e-9 && dot(axis, n).abs() < 1e-9;
    assert!(ok, "section axis {axis:?} is not a unit vector in the plane");
}

/// Largest bounding-box side of the nodes the edges use: the length scale
/// for `tol`, insensitive to unused nodes in `positions`.
pub fn mesh_size(positions: &[[f64; 3]], edges: &[[usize; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &i in edges.iter().flatten() {
        for (k, &c) in positions[i].iter().enumerate() {
            lo[k] = lo[k].min(c);
            hi[k] = hi[k].max(c);
        }
    }
    (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max)
}

/// Unique undirected edges of a quad mesh (sorted, deterministic order).
///
/// Each edge is `[min, max]`; collapsed edges (a repeated node, as in a quad
/// degenerated to a triangle at a pole) are dropped.
pub fn quad_edges(quads: &[[usize; 4]]) -> Vec<[usize; 2]> {
    let mut edges: Vec<[usize; 2]> = quads
        .iter()
        .flat_map(|q| (0..4).map(move |k| (q[k], q[(k + 1) % 4])))
        .filter(|(a, b)| a != b)
        .map(|(a, b)| [a.min(b), a.max(b)])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Surface of revolution with elliptic rings: ring k at height z_k with
    /// semi-axes (a_k along x, b_k along y), nodes at θ_i = 2π i / n.
    fn revolved(rings: &[(f64, f64, f64)], n: usize) -> (Vec<Vec3>, Vec<[usize; 2]>) {
        let mut positions = Vec::new();
        for &(z, a, b) in rings {
            for i in 0..n {
                let (s, c) = (2.0 * PI * i as f64 / n as f64).sin_cos();
                positions.push([a * c, b * s, z]);
            }
        }
        let id = |k: usize, i: usize| k * n + i % n;
        let quads: Vec<[usize; 4]> = (0..rings.len() - 1)
            .flat_map(|k| (0..n).map(move |i| [id(k, i), id(k, i + 1), id(k + 1, i + 1), id(k + 1, i)]))
            .collect();
        (positions, quad_edges(&quads))
    }

    fn cylinder(r: f64, zs: &[f64], n: usize) -> (Vec<Vec3>, Vec<[usize; 2]>) {
        let rings: Vec<_> = zs.iter().map(|&z| (z, r, r)).collect();
        revolved(&rings, n)
    }

    // Tolerances: extents are differences of O(10 mm) coordinates produced
    // by sin/cos (≤ 1 ulp each) and one interpolation, so ~1e-14 mm; 1e-12
    // leaves margin.
    const EPS: f64 = 1e-12;

    #[test]
    fn ring_on_plane_gives_node_diameter() {
        let (p, e) = cylinder(10.0, &[0.0, 2.5, 5.0, 7.5, 10.0], 16);
        let s = section_extent(&p, &e, 5.0).unwrap();
        assert_eq!(s.points, 16, "ring nodes only, no crossing edges");
        // Nodes at 0°, 90°, 180°, 270° give the full diameter on both views.
        assert!((s.ap() - 20.0).abs() < EPS && (s.lat() - 20.0).abs() < EPS);
        assert!((s.mean() - 20.0).abs() < EPS);
    }

    /// Sphere of radius R with rings at polar angles φ_k = kπ / n_lat.
    fn sphere(big_r: f64, n_lat: usize, n: usize) -> (Vec<Vec3>, Vec<[usize; 2]>) {
        let rings: Vec<_> = (1..n_lat)
            .map(|k| {
                let (s, c) = (PI * k as f64 / n_lat as f64).sin_cos();
                (big_r * c, big_r * s, big_r * s)
            })
            .collect();
        revolved(&rings, n)
    }

    #[test]
    fn sphere_equator_off_by_rounding_is_on_plane() {
        let (p, e) = sphere(12.0, 10, 8);
        // Ring k = 5 is meant to lie at z = 0 but sits at R cos(π/2) ≈ 7e-16.
        assert_ne!(p[4 * 8][2], 0.0);
        let s = section_extent(&p, &e, 0.0).unwrap();
        assert_eq!(s.points, 8, "snapped ring nodes, no spurious crossings");
        assert!((s.ap() - 24.0).abs() < EPS && (s.lat() - 24.0).abs() < EPS);
    }

    #[test]
    fn sphere_between_rings_is_the_chord_polygon() {
        // Rings at 80° and 100° are mirror images about z = 0: t = 1/2 on
        // each meridian, so the section is their common ring, R sin 80°.
        let (p, e) = sphere(12.0, 9, 8);
        let s = section_extent(&p, &e, 0.0).unwrap();
        assert_eq!(s.points, 8);
        let d = 24.0 * (4.0 * PI / 9.0).sin();
        assert!((s.ap() - d).abs() < EPS && (s.lat() - d).abs() < EPS);
    }

    #[test]
    fn straddling_rings_interpolate_exactly_on_straight_generatrices() {
        let (p, e) = cylinder(10.0, &[0.0, 4.3, 5.7, 10.0], 12);
        let s = section_extent(&p, &e, 5.0).unwrap();
        assert_eq!(s.points, 12, "one crossing per axial edge");
        assert!((s.ap() - 20.0).abs() < EPS && (s.lat() - 20.0).abs() < EPS);

        // With 10 nodes no node sits at 90°: LAT is the polygon's, 2r sin 72°.
        let (p, e) = cylinder(10.0, &[0.0, 4.3, 5.7, 10.0], 10);
        let s = section_extent(&p, &e, 5.0).unwrap();
        assert!((s.ap() - 20.0).abs() < EPS);
        assert!((s.lat() - 20.0 * (0.4 * PI).sin()).abs() < EPS);

        // A frustum's generatrices are straight too: r(2.5) = 10 − 4 × 0.25.
        let (p, e) = revolved(&[(0.0, 10.0, 10.0), (10.0, 6.0, 6.0)], 8);
        let s = section_extent(&p, &e, 2.5).unwrap();
        assert!((s.ap() - 18.0).abs() < EPS && (s.lat() - 18.0).abs() < EPS);
    }

    #[test]
    fn elliptic_section_assigns_x_to_ap() {
        let rings = [(0.0, 12.0, 8.0), (3.0, 12.0, 8.0), (7.0, 12.0, 8.0)];
        let (p, e) = revolved(&rings, 16);
        let s = section_extent(&p, &e, 5.0).unwrap();
        assert!((s.ap() - 24.0).abs() < EPS, "AP looks along y, sees x");
        assert!((s.lat() - 16.0).abs() < EPS, "LAT looks along x, sees y");
        assert!((s.mean() - 20.0).abs() < EPS);
        assert!((s.x_min + 12.0).abs() < EPS && (s.y_max - 8.0).abs() < EPS);
    }

    #[test]
    fn translation_moves_extents_not_diameters() {
        let rings = [(0.0, 12.0, 8.0), (3.0, 11.0, 9.0), (7.0, 10.0, 7.0)];
        let (p, e) = revolved(&rings, 16);
        let t = [3.5, -2.0, 40.0];
        let moved: Vec<Vec3> = p.iter().map(|x| [x[0] + t[0], x[1] + t[1], x[2] + t[2]]).collect();
        let (s, m) = (
            section_extent(&p, &e, 5.0).unwrap(),
            section_extent(&moved, &e, 45.0).unwrap(),
        );
        // Shifting by 40 mm costs a few ulp of 50 mm in t: still ≪ 1e-12.
        assert!((s.ap() - m.ap()).abs() < EPS && (s.lat() - m.lat()).abs() < EPS);
        assert!((m.x_min - s.x_min - 3.5).abs() < EPS && (m.y_max - s.y_max + 2.0).abs() < EPS);
        assert_eq!(s.points, m.points);
    }

    #[test]
    fn plane_outside_the_surface_gives_none() {
        let (p, e) = cylinder(10.0, &[0.0, 5.0, 10.0], 8);
        assert!(section_extent(&p, &e, 10.5).is_none());
        assert!(section_extent(&p, &e, -0.1).is_none());
        assert!(section_extent(&p, &[], 5.0).is_none());
        // L = 20 mm, so tol = 2e-8 mm: the end ring counts just inside it.
        assert_eq!(section_extent(&p, &e, 10.0 + 1e-9).unwrap().points, 8);
        assert!(section_extent(&p, &e, 10.0 + 1e-7).is_none());
    }

    #[test]
    fn quad_edges_are_unique_sorted_and_order_independent() {
        let quads = [[0, 1, 2, 3], [1, 4, 5, 2]];
        let expect = [[0, 1], [0, 3], [1, 2], [1, 4], [2, 3], [2, 5], [4, 5]];
        assert_eq!(quad_edges(&quads), expect);
        assert_eq!(quad_edges(&[quads[1], quads[0]]), expect);
        assert_eq!(quad_edges(&[[0, 1, 2, 2]]), [[0, 1], [0, 2], [1, 2]]);
        // Revolved mesh, 4 rings of 12: 4 × 12 ring edges + 3 × 12 axial.
        let (_, e) = cylinder(1.0, &[0.0, 1.0, 2.0, 3.0], 12);
        assert_eq!(e.len(), 84);
    }

    /// Rotation by `angle` about the unit axis `k` (Rodrigues).
    fn rotate(k: Vec3, angle: f64, x: Vec3) -> Vec3 {
        let (s, c) = angle.sin_cos();
        let kx = [
            k[1] * x[2] - k[2] * x[1],
            k[2] * x[0] - k[0] * x[2],
            k[0] * x[1] - k[1] * x[0],
        ];
        let kd = dot(k, x) * (1.0 - c);
        [0, 1, 2].map(|i| x[i] * c + kx[i] * s + k[i] * kd)
    }

    #[test]
    fn general_plane_matches_axis_plane_and_is_rotation_invariant() {
        let rings = [(0.0, 12.0, 8.0), (3.0, 11.0, 9.0), (7.0, 10.0, 7.0)];
        let (p, e) = revolved(&rings, 16);
        let (ex, ey, ez) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let s = section_extent(&p, &e, 5.0).unwrap();
        let g = section_extent_in_plane(&p, &e, [0.0, 0.0, 5.0], [0.0, 0.0, 3.0], ex, ey);
        assert_eq!(g, Some(s), "same plane, normal length irrelevant");

        let k = {
            let l = 14f64.sqrt();
            [1.0 / l, 2.0 / l, 3.0 / l]
        };
        let rot = |x: Vec3| rotate(k, 0.7, x);
        let moved: Vec<Vec3> = p.iter().map(|&x| rot(x)).collect();
        let r = section_extent_in_plane(&moved, &e, rot([0.0, 0.0, 5.0]), rot(ez), rot(ex), rot(ey)).unwrap();
        // Rotation rounds each coordinate by ~1 ulp of 12 mm: ≪ 1e-12.
        assert_eq!(r.points, s.points);
        for (a, b) in [
            (r.x_min, s.x_min),
            (r.x_max, s.x_max),
            (r.y_min, s.y_min),
            (r.y_max, s.y_max),
        ] {
            assert!((a - b).abs() < EPS, "{a} {b}");
        }
    }

    #[test]
    fn longitudinal_plane_through_the_axis() {
        // Plane x = 0: nodes at 90° and 270° have x ≈ 6e-16 r, inside tol.
        let (p, e) = cylinder(10.0, &[0.0, 5.0, 10.0], 16);
        let s = section_extent_in_plane(&p, &e, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]).unwrap();
        assert_eq!(s.points, 6);
        assert!((s.ap() - 20.0).abs() < EPS && (s.lat() - 10.0).abs() < EPS);
    }

    #[test]
    #[should_panic(expected = "not a unit vector in the plane")]
    fn axis_out_of_plane_panics() {
        let (p, e) = cylinder(10.0, &[0.0, 5.0], 8);
        section_extent_in_plane(&p, &e, [0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8]);
    }
}
