//! Solid-mesh checks and the boundary surface.
//!
//! A mesh is accepted when its connectivity is sound (indices in range, 8 distinct nodes
//! per hex, no element twice, no face shared by more than two hexes, set entries that
//! exist) and every element has det J > 0 at its 8 corners and 8 Gauss points. Corners
//! catch concave elements that Gauss points miss; Gauss points are where a solver evaluates
//! the element. det J is judged relative to (h/2)³, the det J of a cube of the element's
//! mean edge length h, so the test does not depend on the unit or on the element's size.
//!
//! Quality measures, reported but not enforced: the scaled Jacobian (per element, the
//! minimum over the corners of det J / (|x_ξ| |x_η| |x_ζ|); 1 for a box, 0 for a flat
//! corner) and the aspect ratio (longest over shortest edge).

use super::hex::{self, corner_coords, det, face_key, gauss_points, jacobian_columns, norm, same_cycle, sub};
use super::{HexMesh, SolidMeshError};
use std::collections::HashMap;

/// det J / (h/2)³ at or below this is a flat element: a 1:10⁶ sliver still passes.
pub const DEGENERATE_RELATIVE_DET: f64 = 1e-8;

#[derive(Debug, Clone, PartialEq)]
pub struct QualityReport {
    pub n_nodes: usize,
    pub n_hexes: usize,
    /// Sum of element volumes, mm³.
    pub volume: f64,
    /// Smallest det J over all corners and Gauss points, mm³ (J maps [−1, 1]³).
    pub min_det_j: f64,
    pub min_scaled_jacobian: f64,
    pub max_scaled_jacobian: f64,
    /// The element with the smallest scaled Jacobian.
    pub worst_element: usize,
    pub min_aspect_ratio: f64,
    pub max_aspect_ratio: f64,
    pub n_boundary_faces: usize,
    /// Nodes that no hex uses; a solver must hold or drop them (their stiffness is zero).
    pub unused_nodes: usize,
}

/// A face used by one hex only, with its nodes ordered so that its normal points out of
/// that hex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoundaryFace {
    pub hex: usize,
    /// Index into [`hex::FACES`].
    pub local: usize,
    pub nodes: [usize; 4],
}

/// Which side of the solid a face set's normals should point to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaceSide {
    OutOfSolid,
    IntoSolid,
}

struct FaceUse {
    count: usize,
    hex: usize,
    local: usize,
}

fn face_uses(mesh: &HexMesh) -> Result<HashMap<[usize; 4], FaceUse>, SolidMeshError> {
    let mut uses: HashMap<[usize; 4], FaceUse> = HashMap::with_capacity(3 * mesh.hexes.len());
    for (e, h) in mesh.hexes.iter().enumerate() {
        for (local, f) in hex::FACES.iter().enumerate() {
            let nodes = f.map(|a| h[a]);
            let entry = uses.entry(face_key(&nodes)).or_insert(FaceUse {
                count: 0,
                hex: e,
                local,
            });
            entry.count += 1;
            if entry.count > 2 {
                return Err(SolidMeshError::NonManifoldFace {
                    nodes,
                    count: entry.count,
                });
            }
        }
    }
    Ok(uses)
}

fn outward_face(mesh: &HexMesh, hex: usize, local: usize) -> [usize; 4] {
    hex::FACES[local].map(|a| mesh.hexes[hex][a])
}

fn reversed(f: &[usize; 4]) -> [usize; 4] {
    [f[0], f[3], f[2], f[1]]
}

/// Faces used by exactly one hex, oriented out of the solid, in element order.
pub fn boundary_faces(mesh: &HexMesh) -> Result<Vec<BoundaryFace>, SolidMeshError> {
    let uses = face_uses(mesh)?;
    let mut out = Vec::new();
    for (e, h) in mesh.hexes.iter().enumerate() {
        for (local, f) in hex::FACES.iter().enumerate() {
            let nodes = f.map(|a| h[a]);
            if uses[&face_key(&nodes)].count == 1 {
                out.push(BoundaryFace { hex: e, local, nodes });
            }
        }
    }
    Ok(out)
}

/// Re-orient the faces of a face set so that their normals point out of (or into) the hex
/// that owns each; every face must be a boundary face. Returns how many were flipped.
pub fn orient_face_set(mesh: &mut HexMesh, name: &str, side: FaceSide) -> Result<usize, SolidMeshError> {
    let uses = face_uses(mesh)?;
    let faces = mesh
        .face_sets
        .get(name)
        .ok_or_else(|| SolidMeshError::NoSuchFaceSet { set: name.to_string() })?;
    let bad = |index: usize, nodes: [usize; 4], problem| SolidMeshError::BadSetFace {
        set: name.to_string(),
        index,
        nodes,
        problem,
    };
    let mut oriented = Vec::with_capacity(faces.len());
    let mut flipped = 0;
    for (index, f) in faces.iter().enumerate() {
        let owner = uses
            .get(&face_key(f))
            .ok_or_else(|| bad(index, *f, "not a face of any hex"))?;
        if owner.count != 1 {
            return Err(bad(
                index,
                *f,
                "an interior face (shared by two hexes), so it has no outside",
            ));
        }
        let out = outward_face(mesh, owner.hex, owner.local);
        let want = match side {
            FaceSide::OutOfSolid => out,
            FaceSide::IntoSolid => reversed(&out),
        };
        if same_cycle(f, &want) {
            oriented.push(*f);
        } else if same_cycle(&reversed(f), &want) {
            oriented.push(reversed(f));
            flipped += 1;
        } else {
            return Err(bad(index, *f, "crossed: its nodes do not run around the hex face"));
        }
    }
    mesh.face_sets.insert(name.to_string(), oriented);
    Ok(flipped)
}

/// Check a mesh (see the module doc) and report its quality.
pub fn check_hex_mesh(mesh: &HexMesh) -> Result<QualityReport, SolidMeshError> {
    let n_nodes = mesh.nodes.len();
    if mesh.hexes.is_empty() {
        return Err(SolidMeshError::EmptyMesh);
    }
    if let Some(node) = mesh.nodes.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(SolidMeshError::NonFiniteNode {
            node,
            coords: mesh.nodes[node],
        });
    }
    let mut used = vec![false; n_nodes];
    let mut seen: HashMap<[usize; 8], usize> = HashMap::with_capacity(mesh.hexes.len());
    for (element, h) in mesh.hexes.iter().enumerate() {
        if let Some(&node) = h.iter().find(|&&n| n >= n_nodes) {
            return Err(SolidMeshError::NodeOutOfRange { element, node, n_nodes });
        }
        let mut key = *h;
        key.sort_unstable();
        if let Some(w) = key.windows(2).find(|w| w[0] == w[1]) {
            return Err(SolidMeshError::RepeatedNode {
                element,
                node: w[0],
                nodes: *h,
            });
        }
        if let Some(&first) = seen.get(&key) {
            return Err(SolidMeshError::DuplicateHex { element, first });
        }
        seen.insert(key, element);
        h.iter().for_each(|&n| used[n] = true);
    }

    let gauss = gauss_points();
    let mut report = QualityReport {
        n_nodes,
        n_hexes: mesh.hexes.len(),
        volume: 0.0,
        min_det_j: f64::INFINITY,
        min_scaled_jacobian: f64::INFINITY,
        max_scaled_jacobian: f64::NEG_INFINITY,
        worst_element: 0,
        min_aspect_ratio: f64::INFINITY,
        max_aspect_ratio: f64::NEG_INFINITY,
        n_boundary_faces: 0,
        unused_nodes: used.iter().filter(|&&u| !u).count(),
    };
    for (element, h) in mesh.hexes.iter().enumerate() {
        let x = corner_coords(&mesh.nodes, h);
        let edges = hex::EDGES.map(|[a, b]| norm(sub(x[a], x[b])));
        let h_mean = edges.iter().sum::<f64>() / 12.0;
        let mut min_det = f64::INFINITY;
        let mut location = String::new();
        let mut scaled = f64::INFINITY;
        for (a, &p) in hex::CORNERS.iter().enumerate() {
            let cols = jacobian_columns(&x, p);
            let d = det(&cols);
            if d < min_det {
                min_det = d;
                location = format!("corner {a}");
            }
            scaled = scaled.min(d / (norm(cols[0]) * norm(cols[1]) * norm(cols[2])));
        }
        let mut volume = 0.0;
        for (g, &p) in gauss.iter().enumerate() {
            let d = det(&jacobian_columns(&x, p));
            volume += d;
            if d < min_det {
                min_det = d;
                location = format!("Gauss point {g}");
            }
        }
        let relative = min_det / (0.5 * h_mean).powi(3);
        if relative < -DEGENERATE_RELATIVE_DET {
            return Err(SolidMeshError::Inverted {
                element,
                min_det_j: min_det,
                location,
            });
        }
        // NaN: every corner at one point (h = 0), the flattest element of all.
        if relative.is_nan() || relative <= DEGENERATE_RELATIVE_DET {
            return Err(SolidMeshError::Degenerate {
                element,
                min_det_j: min_det,
                relative,
                location,
            });
        }
        let aspect = edges.iter().cloned().fold(0.0, f64::max) / edges.iter().cloned().fold(f64::INFINITY, f64::min);
        report.volume += volume;
        report.min_det_j = report.min_det_j.min(min_det);
        if scaled < report.min_scaled_jacobian {
            report.min_scaled_jacobian = scaled;
            report.worst_element = element;
        }
        report.max_scaled_jacobian = report.max_scaled_jacobian.max(scaled);
        report.min_aspect_ratio = report.min_aspect_ratio.min(aspect);
        report.max_aspect_ratio = report.max_aspect_ratio.max(aspect);
    }

    let uses = face_uses(mesh)?;
    report.n_boundary_faces = uses.values().filter(|u| u.count == 1).count();
    for (set, nodes) in &mesh.node_sets {
        if let Some(&node) = nodes.iter().find(|&&n| n >= n_nodes) {
            return Err(SolidMeshError::SetNodeOutOfRange {
                set: set.clone(),
                node,
                n_nodes,
            });
        }
    }
    for (set, faces) in &mesh.face_sets {
        for (index, f) in faces.iter().enumerate() {
            let bad = |problem| SolidMeshError::BadSetFace {
                set: set.clone(),
                index,
                nodes: *f,
                problem,
            };
            let owner = uses.get(&face_key(f)).ok_or_else(|| bad("not a face of any hex"))?;
            let out = outward_face(mesh, owner.hex, owner.local);
            if !same_cycle(f, &out) && !same_cycle(&reversed(f), &out) {
                return Err(bad("crossed: its nodes do not run around the hex face"));
            }
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::super::hex::{dot, quad_vector_area, CORNERS};
    use super::super::tube::{closed_volume, tube, TubeSpec};
    use super::*;

    fn unit_cube() -> HexMesh {
        HexMesh {
            nodes: CORNERS.map(|c| c.map(|s| 0.5 * (s + 1.0))).to_vec(),
            hexes: vec![[0, 1, 2, 3, 4, 5, 6, 7]],
            ..Default::default()
        }
    }

    fn spec() -> TubeSpec {
        TubeSpec {
            inner_diameter: 12.0,
            thickness: 1.0,
            length: 20.0,
            n_radial: 2,
            n_around: 16,
            n_along: 5,
            z_center: 0.0,
        }
    }

    #[test]
    fn unit_cube_is_perfect() {
        let r = check_hex_mesh(&unit_cube()).unwrap();
        assert!((r.volume - 1.0).abs() < 1e-15);
        assert!((r.min_det_j - 0.125).abs() < 1e-15);
        assert!((r.min_scaled_jacobian - 1.0).abs() < 1e-15);
        assert!((r.max_aspect_ratio - 1.0).abs() < 1e-15);
        assert_eq!(r.n_boundary_faces, 6);
        assert_eq!(r.unused_nodes, 0);
    }

    #[test]
    fn stretched_box_reports_its_aspect_ratio() {
        let mut m = unit_cube();
        m.nodes.iter_mut().for_each(|p| p[2] *= 0.01);
        let r = check_hex_mesh(&m).unwrap();
        assert!((r.max_aspect_ratio - 100.0).abs() < 1e-9);
        assert!((r.min_scaled_jacobian - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tube_boundary_is_inner_outer_and_two_end_annuli() {
        let s = spec();
        let m = tube(&s).unwrap();
        let faces = boundary_faces(&m).unwrap();
        assert_eq!(faces.len(), 2 * 16 * 5 + 2 * 16 * 2);
        let inner: Vec<_> = m.face_sets["inner"].iter().map(face_key).collect();
        let outer: Vec<_> = m.face_sets["outer"].iter().map(face_key).collect();
        let (mut n_inner, mut n_outer, mut n_bottom, mut n_top) = (0, 0, 0, 0);
        for b in &faces {
            let a = quad_vector_area(&m.nodes, &b.nodes);
            let c: [f64; 3] = std::array::from_fn(|i| b.nodes.iter().map(|&n| m.nodes[n][i]).sum::<f64>() / 4.0);
            let radial = dot(a, [c[0], c[1], 0.0]);
            if inner.contains(&face_key(&b.nodes)) {
                assert!(radial < 0.0, "lumen faces point to the axis out of the wall");
                n_inner += 1;
            } else if outer.contains(&face_key(&b.nodes)) {
                assert!(radial > 0.0);
                n_outer += 1;
            } else if b.nodes.iter().all(|&n| m.nodes[n][2] == s.z_bottom()) {
                assert!(a[2] < 0.0 && a[0].abs() + a[1].abs() < 1e-12 * a[2].abs());
                n_bottom += 1;
            } else if b.nodes.iter().all(|&n| m.nodes[n][2] == s.z_top()) {
                assert!(a[2] > 0.0 && a[0].abs() + a[1].abs() < 1e-12 * a[2].abs());
                n_top += 1;
            } else {
                panic!("unexpected boundary face {b:?}");
            }
        }
        assert_eq!((n_inner, n_outer, n_bottom, n_top), (80, 80, 32, 32));
        // Outward throughout: the boundary encloses exactly the wall volume.
        let quads: Vec<_> = faces.iter().map(|b| b.nodes).collect();
        let v = closed_volume(&m.nodes, &quads, &[]);
        assert!((v - s.wall_volume_reference()).abs() < 1e-10 * v);
    }

    #[test]
    fn orient_face_set_flips_to_the_requested_side() {
        let mut m = tube(&spec()).unwrap();
        let original = m.face_sets["inner"].clone();
        // Scramble: flip every other face and rotate another's start node.
        let faces = m.face_sets.get_mut("inner").unwrap();
        for (i, f) in faces.iter_mut().enumerate() {
            if i % 2 == 0 {
                *f = reversed(f);
            } else if i % 3 == 0 {
                f.rotate_left(1);
            }
        }
        let flipped = orient_face_set(&mut m, "inner", FaceSide::IntoSolid).unwrap();
        assert_eq!(flipped, original.len() / 2);
        for (a, b) in m.face_sets["inner"].iter().zip(&original) {
            assert!(same_cycle(a, b));
        }
        assert_eq!(
            orient_face_set(&mut m, "inner", FaceSide::OutOfSolid).unwrap(),
            original.len()
        );
        assert!(matches!(
            orient_face_set(&mut m, "nope", FaceSide::OutOfSolid),
            Err(SolidMeshError::NoSuchFaceSet { .. })
        ));
    }

    #[test]
    fn interior_face_in_a_set_cannot_be_oriented() {
        let mut m = tube(&spec()).unwrap();
        // Between radial layers 0 and 1 of the first element column.
        let h = m.hexes[0];
        m.face_sets.insert("mid".into(), vec![[h[1], h[2], h[6], h[5]]]);
        let err = orient_face_set(&mut m, "mid", FaceSide::OutOfSolid).unwrap_err();
        assert!(err.to_string().contains("interior"), "{err}");
        check_hex_mesh(&m).unwrap();
    }

    #[test]
    fn inverted_element_is_named_with_its_det_j() {
        let mut m = tube(&spec()).unwrap();
        let h = &mut m.hexes[37];
        // Swapping bottom and top mirrors the element.
        *h = [h[4], h[5], h[6], h[7], h[0], h[1], h[2], h[3]];
        let err = check_hex_mesh(&m).unwrap_err();
        match &err {
            SolidMeshError::Inverted { element, min_det_j, .. } => {
                assert_eq!(*element, 37);
                assert!(*min_det_j < 0.0);
            }
            e => panic!("{e}"),
        }
        assert!(err.to_string().contains("hex 37 is inverted"), "{err}");
    }

    #[test]
    fn concave_element_is_caught_at_its_corner() {
        let mut m = unit_cube();
        // Corner 6 pulled in past the centre: the element folds over at that corner.
        m.nodes[6] = [0.2, 0.2, 0.2];
        let err = check_hex_mesh(&m).unwrap_err();
        assert!(matches!(err, SolidMeshError::Inverted { .. }), "{err}");
        assert!(err.to_string().contains("corner 6"), "{err}");
        // Milder: det J < 0 at corner 6 only, while every Gauss point is still positive.
        m.nodes[6] = [0.55, 0.55, 0.55];
        let x = corner_coords(&m.nodes, &m.hexes[0]);
        assert!(gauss_points().iter().all(|&p| det(&jacobian_columns(&x, p)) > 0.0));
        assert!(det(&jacobian_columns(&x, CORNERS[6])) < 0.0);
        let err = check_hex_mesh(&m).unwrap_err();
        assert!(err.to_string().contains("corner 6"), "{err}");
    }

    #[test]
    fn flat_element_is_degenerate() {
        let mut m = unit_cube();
        for n in 4..8 {
            m.nodes[n][2] = 1e-12;
        }
        let err = check_hex_mesh(&m).unwrap_err();
        assert!(matches!(err, SolidMeshError::Degenerate { element: 0, .. }), "{err}");
        // A thin but honest sliver passes.
        for n in 4..8 {
            m.nodes[n][2] = 1e-5;
        }
        check_hex_mesh(&m).unwrap();
    }

    #[test]
    fn connectivity_errors_are_named() {
        let mut m = unit_cube();
        m.hexes[0][3] = 8;
        assert!(matches!(
            check_hex_mesh(&m),
            Err(SolidMeshError::NodeOutOfRange {
                element: 0,
                node: 8,
                ..
            })
        ));
        let mut m = unit_cube();
        m.hexes[0][3] = 0;
        assert!(matches!(
            check_hex_mesh(&m),
            Err(SolidMeshError::RepeatedNode { node: 0, .. })
        ));
        let mut m = unit_cube();
        m.hexes.push([1, 2, 3, 0, 5, 6, 7, 4]);
        assert!(matches!(
            check_hex_mesh(&m),
            Err(SolidMeshError::DuplicateHex { element: 1, first: 0 })
        ));
        let mut m = unit_cube();
        m.nodes[2][1] = f64::NAN;
        assert!(matches!(
            check_hex_mesh(&m),
            Err(SolidMeshError::NonFiniteNode { node: 2, .. })
        ));
        let mut m = unit_cube();
        m.node_sets.insert("fixed".into(), vec![0, 9]);
        assert!(matches!(
            check_hex_mesh(&m),
            Err(SolidMeshError::SetNodeOutOfRange { node: 9, .. })
        ));
        let mut m = unit_cube();
        m.face_sets.insert("load".into(), vec![[0, 1, 2, 4]]);
        let err = check_hex_mesh(&m).unwrap_err();
        assert!(err.to_string().contains("not a face of any hex"), "{err}");
        let mut m = unit_cube();
        m.face_sets.insert("load".into(), vec![[4, 6, 5, 7]]);
        let err = check_hex_mesh(&m).unwrap_err();
        assert!(err.to_string().contains("crossed"), "{err}");
        assert!(matches!(
            check_hex_mesh(&HexMesh::default()),
            Err(SolidMeshError::EmptyMesh)
        ));
    }

    #[test]
    fn unused_nodes_are_counted() {
        let mut m = unit_cube();
        m.nodes.push([5.0, 5.0, 5.0]);
        assert_eq!(check_hex_mesh(&m).unwrap().unused_nodes, 1);
    }

    #[test]
    fn three_hexes_on_one_face_are_non_manifold() {
        let mut m = unit_cube();
        // Two more hexes glued onto the top face, overlapping: the face 4-7 has three users.
        let n = m.nodes.len();
        m.nodes
            .extend([[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [1.0, 1.0, 2.0], [0.0, 1.0, 2.0]]);
        m.nodes
            .extend([[0.0, 0.0, 3.0], [1.0, 0.0, 3.0], [1.0, 1.0, 3.0], [0.0, 1.0, 3.0]]);
        m.hexes.push([4, 5, 6, 7, n, n + 1, n + 2, n + 3]);
        m.hexes.push([4, 5, 6, 7, n + 4, n + 5, n + 6, n + 7]);
        assert!(matches!(
            boundary_faces(&m),
            Err(SolidMeshError::NonManifoldFace { count: 3, .. })
        ));
        assert!(check_hex_mesh(&m).is_err());
    }
}
