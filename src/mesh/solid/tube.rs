//! A structured hexahedral tube: the vessel wall about the z axis, centred at `z_center`.
//!
//! Node (i, k, j) — i through the wall (0 at the lumen), k around, j along — sits at radius
//! r_i = r_in + i·t/n_radial, angle θ_k = 2πk/n_around, height z_j. Hex (i, k, j) has ξ
//! radial, η around (+θ) and ζ along +z; since e_r × e_θ = e_z, that order has det J > 0.
//! Every element is a straight prism over a planar trapezoid, so element volumes, and the
//! wall and lumen volumes, are those of the inscribed polygons exactly:
//! (n/2)·sin(2π/n)·r² per unit length for a polygon of n sides inscribed in radius r.

use super::hex::{cross, dot, sub};
use super::{HexMesh, SolidMeshError};
use std::collections::BTreeMap;
use std::f64::consts::TAU;

/// The tube's dimensions (mm) and element counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TubeSpec {
    pub inner_diameter: f64,
    pub thickness: f64,
    pub length: f64,
    /// Elements through the wall.
    pub n_radial: usize,
    pub n_around: usize,
    pub n_along: usize,
    pub z_center: f64,
}

/// A flat cap closing the lumen at one end: triangles (apex, ring[k], ring[k+1]) whose
/// normals point out of the lumen. The apex is a point on the axis, not a node.
#[derive(Debug, Clone, PartialEq)]
pub struct LumenCap {
    pub apex: [f64; 3],
    pub ring: Vec<usize>,
}

impl TubeSpec {
    pub fn validate(&self) -> Result<(), SolidMeshError> {
        let lengths = [
            ("inner_diameter", self.inner_diameter),
            ("thickness", self.thickness),
            ("length", self.length),
        ];
        for (name, v) in lengths {
            if !(v.is_finite() && v > 0.0) {
                return Err(SolidMeshError::BadSpec {
                    reason: format!("{name} = {v}; expected a finite length > 0 mm"),
                });
            }
        }
        if !self.z_center.is_finite() {
            return Err(SolidMeshError::BadSpec {
                reason: format!("z_center = {}; expected a finite height", self.z_center),
            });
        }
        if self.n_radial < 1 || self.n_along < 1 || self.n_around < 3 {
            return Err(SolidMeshError::BadSpec {
                reason: format!(
                    "n_radial = {}, n_around = {}, n_along = {}; expected at least 1, 3 and 1",
                    self.n_radial, self.n_around, self.n_along
                ),
            });
        }
        Ok(())
    }

    /// Index of node (i through the wall, k around, j along).
    pub fn node(&self, i: usize, k: usize, j: usize) -> usize {
        (j * self.n_around + k % self.n_around) * (self.n_radial + 1) + i
    }

    pub fn n_nodes(&self) -> usize {
        (self.n_radial + 1) * self.n_around * (self.n_along + 1)
    }

    pub fn inner_radius(&self) -> f64 {
        0.5 * self.inner_diameter
    }

    pub fn outer_radius(&self) -> f64 {
        0.5 * self.inner_diameter + self.thickness
    }

    pub fn z_bottom(&self) -> f64 {
        self.z_center - 0.5 * self.length
    }

    pub fn z_top(&self) -> f64 {
        self.z_center + 0.5 * self.length
    }

    /// Area of the n-gon inscribed in radius r.
    fn polygon_area(&self, r: f64) -> f64 {
        let n = self.n_around as f64;
        0.5 * n * (TAU / n).sin() * r * r
    }

    /// Lumen volume of the meshed (polygonal) tube, mm³; tends to π r² L as n_around grows.
    pub fn lumen_volume_reference(&self) -> f64 {
        self.polygon_area(self.inner_radius()) * self.length
    }

    /// Wall volume of the meshed tube, mm³.
    pub fn wall_volume_reference(&self) -> f64 {
        (self.polygon_area(self.outer_radius()) - self.polygon_area(self.inner_radius())) * self.length
    }

    /// The lumen's boundary rings at the bottom and top ends, in increasing θ.
    pub fn lumen_rings(&self) -> [Vec<usize>; 2] {
        [0, self.n_along].map(|j| (0..self.n_around).map(|k| self.node(0, k, j)).collect())
    }

    /// Flat caps that, with the "inner" face set, close the lumen with normals pointing out
    /// of it; seen from outside (below), the bottom ring runs clockwise in θ, so it is reversed.
    pub fn lumen_caps(&self) -> [LumenCap; 2] {
        let [bottom, top] = self.lumen_rings();
        [
            LumenCap {
                apex: [0.0, 0.0, self.z_bottom()],
                ring: bottom.into_iter().rev().collect(),
            },
            LumenCap {
                apex: [0.0, 0.0, self.z_top()],
                ring: top,
            },
        ]
    }
}

/// Generate the tube with node sets "end_bottom", "end_top" (every node of each end
/// annulus), "inner", "outer", and face sets "inner", "outer" whose normals both point away
/// from the axis (into the wall for "inner", out of it for "outer").
pub fn tube(spec: &TubeSpec) -> Result<HexMesh, SolidMeshError> {
    spec.validate()?;
    let (nr, na, nl) = (spec.n_radial, spec.n_around, spec.n_along);
    let mut nodes = Vec::with_capacity(spec.n_nodes());
    for j in 0..=nl {
        let z = spec.z_bottom() + spec.length * j as f64 / nl as f64;
        for k in 0..na {
            let (s, c) = (TAU * k as f64 / na as f64).sin_cos();
            for i in 0..=nr {
                let r = spec.inner_radius() + spec.thickness * i as f64 / nr as f64;
                nodes.push([r * c, r * s, z]);
            }
        }
    }
    // Exactly at the end planes, whatever the rounding of the sum above.
    for k in 0..na {
        for i in 0..=nr {
            nodes[spec.node(i, k, 0)][2] = spec.z_bottom();
            nodes[spec.node(i, k, nl)][2] = spec.z_top();
        }
    }
    let n = |i, k, j| spec.node(i, k, j);
    let mut hexes = Vec::with_capacity(nr * na * nl);
    for j in 0..nl {
        for k in 0..na {
            for i in 0..nr {
                hexes.push([
                    n(i, k, j),
                    n(i + 1, k, j),
                    n(i + 1, k + 1, j),
                    n(i, k + 1, j),
                    n(i, k, j + 1),
                    n(i + 1, k, j + 1),
                    n(i + 1, k + 1, j + 1),
                    n(i, k + 1, j + 1),
                ]);
            }
        }
    }
    // (i,k,j), (i,k+1,j), (i,k+1,j+1): e_θ × e_z = e_r, away from the axis.
    let surface_faces = |i| {
        let mut faces = Vec::with_capacity(na * nl);
        for j in 0..nl {
            for k in 0..na {
                faces.push([n(i, k, j), n(i, k + 1, j), n(i, k + 1, j + 1), n(i, k, j + 1)]);
            }
        }
        faces
    };
    let sorted = |mut v: Vec<usize>| {
        v.sort_unstable();
        v
    };
    let end = |j| sorted((0..na).flat_map(|k| (0..=nr).map(move |i| n(i, k, j))).collect());
    let surface_nodes = |i| sorted((0..=nl).flat_map(|j| (0..na).map(move |k| n(i, k, j))).collect());
    let node_sets = BTreeMap::from([
        ("end_bottom".to_string(), end(0)),
        ("end_top".to_string(), end(nl)),
        ("inner".to_string(), surface_nodes(0)),
        ("outer".to_string(), surface_nodes(nr)),
    ]);
    let face_sets = BTreeMap::from([
        ("inner".to_string(), surface_faces(0)),
        ("outer".to_string(), surface_faces(nr)),
    ]);
    Ok(HexMesh {
        nodes,
        hexes,
        node_sets,
        face_sets,
    })
}

/// Volume enclosed by quads and caps oriented outward, (1/3)∮ x·n dA, mm³. The 2×2 Gauss
/// rule is exact for bilinear quads (the integrand is of degree 2 in each coordinate), so
/// warped quads are handled too.
pub fn closed_volume(nodes: &[[f64; 3]], quads: &[[usize; 4]], caps: &[LumenCap]) -> f64 {
    let g = 1.0 / 3f64.sqrt();
    let mut flux = 0.0;
    let corners = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    for q in quads {
        for (s, t) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
            let (mut xp, mut xs, mut xt) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            for (a, [sa, ta]) in corners.into_iter().enumerate() {
                let x = nodes[q[a]];
                for c in 0..3 {
                    xp[c] += 0.25 * (1.0 + sa * s) * (1.0 + ta * t) * x[c];
                    xs[c] += 0.25 * sa * (1.0 + ta * t) * x[c];
                    xt[c] += 0.25 * (1.0 + sa * s) * ta * x[c];
                }
            }
            flux += dot(xp, cross(xs, xt));
        }
    }
    for cap in caps {
        let m = cap.ring.len();
        for k in 0..m {
            let (a, b) = (nodes[cap.ring[k]], nodes[cap.ring[(k + 1) % m]]);
            let centroid: [f64; 3] = std::array::from_fn(|c| (cap.apex[c] + a[c] + b[c]) / 3.0);
            let area = cross(sub(a, cap.apex), sub(b, cap.apex)).map(|c| 0.5 * c);
            flux += dot(centroid, area);
        }
    }
    flux / 3.0
}

#[cfg(test)]
mod tests {
    use super::super::hex::{norm, quad_vector_area};
    use super::super::{boundary_faces, check_hex_mesh};
    use super::*;
    use std::f64::consts::PI;

    fn spec() -> TubeSpec {
        TubeSpec {
            inner_diameter: 20.0,
            thickness: 1.5,
            length: 40.0,
            n_radial: 3,
            n_around: 24,
            n_along: 10,
            z_center: 5.0,
        }
    }

    #[test]
    fn counts_match_the_spec() {
        let s = spec();
        let m = tube(&s).unwrap();
        assert_eq!(m.nodes.len(), 4 * 24 * 11);
        assert_eq!(m.nodes.len(), s.n_nodes());
        assert_eq!(m.hexes.len(), 3 * 24 * 10);
        assert_eq!(m.node_sets["end_bottom"].len(), 4 * 24);
        assert_eq!(m.node_sets["end_top"].len(), 4 * 24);
        assert_eq!(m.node_sets["inner"].len(), 24 * 11);
        assert_eq!(m.node_sets["outer"].len(), 24 * 11);
        assert_eq!(m.face_sets["inner"].len(), 24 * 10);
        assert_eq!(m.face_sets["outer"].len(), 24 * 10);
        assert_eq!(m.node_sets.len(), 4);
        assert_eq!(m.face_sets.len(), 2);
    }

    #[test]
    fn node_sets_lie_on_their_surfaces() {
        let s = spec();
        let m = tube(&s).unwrap();
        let r = |p: [f64; 3]| p[0].hypot(p[1]);
        assert!(m.node_sets["end_bottom"].iter().all(|&n| m.nodes[n][2] == s.z_bottom()));
        assert!(m.node_sets["end_top"].iter().all(|&n| m.nodes[n][2] == s.z_top()));
        assert!(m.node_sets["inner"]
            .iter()
            .all(|&n| (r(m.nodes[n]) - 10.0).abs() < 1e-12));
        assert!(m.node_sets["outer"]
            .iter()
            .all(|&n| (r(m.nodes[n]) - 11.5).abs() < 1e-12));
        for (name, set) in &m.node_sets {
            assert!(set.windows(2).all(|w| w[0] < w[1]), "{name} not sorted and unique");
        }
        let [bottom, top] = s.lumen_rings();
        assert_eq!(bottom.len(), 24);
        for ring in [&bottom, &top] {
            // Increasing θ: each node's angle is the previous one's plus 2π/n.
            for w in ring.windows(2) {
                let (a, b) = (m.nodes[w[0]], m.nodes[w[1]]);
                let step = (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
                assert!((step - TAU / 24.0).abs() < 1e-12);
            }
        }
        assert!(bottom.iter().all(|&n| m.nodes[n][2] == s.z_bottom()));
        assert!(top.iter().all(|&n| m.nodes[n][2] == s.z_top()));
    }

    #[test]
    fn wall_volume_is_the_exact_polygon_annulus() {
        let s = spec();
        let m = tube(&s).unwrap();
        let exact = s.wall_volume_reference();
        assert!((m.volume() - exact).abs() < 1e-12 * exact, "{} vs {exact}", m.volume());
        // The polygon areas are below the circle's by the factor sin(2π/n)/(2π/n).
        let circle = PI * (11.5f64.powi(2) - 10f64.powi(2)) * 40.0;
        let factor = (TAU / 24.0).sin() / (TAU / 24.0);
        assert!((exact - circle * factor).abs() < 1e-9 * exact);
    }

    #[test]
    fn jacobians_are_positive_and_elements_near_rectangular() {
        let m = tube(&spec()).unwrap();
        let report = check_hex_mesh(&m).unwrap();
        assert!(report.min_det_j > 0.0);
        // Trapezoids of a 24-gon: corner angles 90° ± 7.5°, sin(82.5°) = 0.9914.
        assert!(report.min_scaled_jacobian > 0.99, "{report:?}");
        assert_eq!(report.unused_nodes, 0);
    }

    #[test]
    fn inner_and_outer_faces_point_away_from_the_axis() {
        let s = spec();
        let m = tube(&s).unwrap();
        for (name, r) in [("inner", s.inner_radius()), ("outer", s.outer_radius())] {
            let mut total_area = 0.0;
            for f in &m.face_sets[name] {
                let a = quad_vector_area(&m.nodes, f);
                let c: [f64; 3] = std::array::from_fn(|i| f.iter().map(|&n| m.nodes[n][i]).sum::<f64>() / 4.0);
                let radial = [c[0], c[1], 0.0].map(|v| v / c[0].hypot(c[1]));
                // Flat rectangles facing straight out: the vector area is along e_r.
                assert!((dot(a, radial) - norm(a)).abs() < 1e-12 * norm(a), "{name} {f:?}");
                total_area += norm(a);
            }
            let chord = 2.0 * r * (PI / 24.0).sin();
            assert!((total_area - 24.0 * chord * 40.0).abs() < 1e-10 * total_area);
        }
    }

    #[test]
    fn inner_face_set_is_a_boundary_face_seen_from_the_lumen() {
        // The hex's outward face on the lumen is the reverse of the "inner" face.
        let m = tube(&spec()).unwrap();
        let outward: Vec<[usize; 4]> = boundary_faces(&m).unwrap().into_iter().map(|b| b.nodes).collect();
        for f in &m.face_sets["inner"] {
            let rev = [f[0], f[3], f[2], f[1]];
            assert!(outward.iter().any(|o| super::super::hex::same_cycle(o, &rev)));
        }
        for f in &m.face_sets["outer"] {
            assert!(outward.iter().any(|o| super::super::hex::same_cycle(o, f)));
        }
    }

    #[test]
    fn lumen_closed_by_caps_has_the_polygon_volume() {
        for n_around in [3, 7, 24, 200] {
            let s = TubeSpec { n_around, ..spec() };
            let m = tube(&s).unwrap();
            let v = closed_volume(&m.nodes, &m.face_sets["inner"], &s.lumen_caps());
            let exact = s.lumen_volume_reference();
            assert!((v - exact).abs() < 1e-11 * exact, "n = {n_around}: {v} vs {exact}");
        }
        // And it converges to the circle's π r² L.
        let s = TubeSpec {
            n_around: 2000,
            ..spec()
        };
        let circle = PI * 100.0 * 40.0;
        assert!((s.lumen_volume_reference() - circle).abs() < 2e-6 * circle);
    }

    #[test]
    fn lumen_volume_does_not_depend_on_the_z_offset() {
        // (1/3)∮ x·n dA is translation invariant only for a closed, consistently oriented
        // surface, so this checks that caps and faces agree.
        let a = TubeSpec {
            z_center: 0.0,
            ..spec()
        };
        let b = TubeSpec {
            z_center: 123.0,
            ..spec()
        };
        let va = closed_volume(
            &tube(&a).unwrap().nodes,
            &tube(&a).unwrap().face_sets["inner"],
            &a.lumen_caps(),
        );
        let vb = closed_volume(
            &tube(&b).unwrap().nodes,
            &tube(&b).unwrap().face_sets["inner"],
            &b.lumen_caps(),
        );
        assert!((va - vb).abs() < 1e-9 * va);
    }

    #[test]
    fn bad_specs_are_rejected_with_the_field() {
        let cases = [
            TubeSpec {
                thickness: 0.0,
                ..spec()
            },
            TubeSpec {
                inner_diameter: f64::NAN,
                ..spec()
            },
            TubeSpec { n_around: 2, ..spec() },
            TubeSpec { n_radial: 0, ..spec() },
            TubeSpec {
                z_center: f64::INFINITY,
                ..spec()
            },
        ];
        let expected = ["thickness", "inner_diameter", "n_around", "n_radial", "z_center"];
        for (s, field) in cases.iter().zip(expected) {
            let err = tube(s).unwrap_err();
            assert!(matches!(err, SolidMeshError::BadSpec { .. }));
            assert!(err.to_string().contains(field), "{err}");
        }
    }
}
