//! A wall made by extruding a lumen surface of quads outward into hex8 layers.
//!
//! Lumen node p with unit normal n̂_p (out of the lumen, into the wall) gets layer nodes
//!   x_{p,i} = x_p + (i t / n_layers) n̂_p,   i = 0 … n_layers,
//! n̂_p the normalised sum of the vector areas A_q = ½ (x_2 − x_0) × (x_3 − x_1) of the
//! quads around p (area weighting, so that a fine face does not outvote a coarse one).
//! On a polygonal cylinder this is the radial direction at every node, end rings
//! included, so an extruded tube lumen reproduces the tube generator's nodes exactly.
//!
//! Lumen quad q = [a, b, c, d] (normal (b − a) × (d − a) into the wall) gives, per layer
//! i, the hex [a_i, a_{i+1}, b_{i+1}, b_i, d_i, d_{i+1}, c_{i+1}, c_i]: ξ through the wall,
//! η along a→b, ζ along a→d, so det J ≈ n̂ · ((b − a) × (d − a)) > 0 — the tube
//! generator's order (ξ radial, η around, ζ along). Node (i, p) has index p (n + 1) + i.
//! A surface curved more tightly than 1/t on its concave side folds the outer layer: the
//! caller's quality check ([`super::check_hex_mesh`]) reports that element.

use super::hex::{norm, quad_vector_area};
use super::{HexMesh, SolidMeshError};
use std::collections::{BTreeMap, HashMap};

/// Extrude `quads` (oriented with normals out of the lumen) on `nodes` by `thickness`
/// (mm) in `layers` hex layers. Node sets: "inner", "outer", "held" (every node over the
/// lumen's boundary loops, through the wall: the held ends); face sets "inner" (the
/// lumen quads, normals into the wall, as the tube's) and "outer" (out of the wall).
pub fn extrude_lumen(
    nodes: &[[f64; 3]],
    quads: &[[usize; 4]],
    thickness: f64,
    layers: usize,
) -> Result<HexMesh, SolidMeshError> {
    if !(thickness.is_finite() && thickness > 0.0) || layers < 1 {
        return Err(SolidMeshError::BadSpec {
            reason: format!(
                "wall thickness {thickness} mm in {layers} layers; expected a finite thickness > 0 and at least 1 layer"
            ),
        });
    }
    if quads.is_empty() {
        return Err(SolidMeshError::EmptyMesh);
    }
    let mut normal = vec![[0.0; 3]; nodes.len()];
    let mut used = vec![false; nodes.len()];
    for q in quads {
        if let Some(&n) = q.iter().find(|&&n| n >= nodes.len()) {
            return Err(SolidMeshError::BadSpec {
                reason: format!("lumen quad {q:?} refers to node {n} of {}", nodes.len()),
            });
        }
        let a = quad_vector_area(nodes, q);
        for &n in q {
            used[n] = true;
            for c in 0..3 {
                normal[n][c] += a[c];
            }
        }
    }
    let per = layers + 1;
    let mut out = Vec::with_capacity(nodes.len() * per);
    for (p, x) in nodes.iter().enumerate() {
        let len = norm(normal[p]);
        if used[p] && !(len > 0.0 && len.is_finite()) {
            return Err(SolidMeshError::BadSpec {
                reason: format!(
                    "lumen node {p} at {x:?}: its quads' areas cancel, so it has no outward normal; expected a \
                     consistently oriented surface"
                ),
            });
        }
        let n = if used[p] { normal[p].map(|c| c / len) } else { [0.0; 3] };
        for i in 0..per {
            let h = thickness * i as f64 / layers as f64;
            out.push([x[0] + h * n[0], x[1] + h * n[1], x[2] + h * n[2]]);
        }
    }
    let id = |i: usize, p: usize| p * per + i;
    let mut hexes = Vec::with_capacity(quads.len() * layers);
    for &[a, b, c, d] in quads {
        for i in 0..layers {
            let j = i + 1;
            hexes.push([
                id(i, a),
                id(j, a),
                id(j, b),
                id(i, b),
                id(i, d),
                id(j, d),
                id(j, c),
                id(i, c),
            ]);
        }
    }
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for q in quads {
        for k in 0..4 {
            *directed.entry((q[k], q[(k + 1) % 4])).or_default() += 1;
        }
    }
    let mut boundary: Vec<usize> = directed
        .keys()
        .filter(|&&(a, b)| !directed.contains_key(&(b, a)))
        .flat_map(|&(a, b)| [a, b])
        .collect();
    boundary.sort_unstable();
    boundary.dedup();
    let mut surface: Vec<usize> = (0..nodes.len()).filter(|&p| used[p]).collect();
    surface.sort_unstable();
    let layer_set = |i: usize, set: &[usize]| -> Vec<usize> { set.iter().map(|&p| id(i, p)).collect() };
    let mut held: Vec<usize> = (0..per).flat_map(|i| layer_set(i, &boundary)).collect();
    held.sort_unstable();
    let shift = |i: usize| -> Vec<[usize; 4]> { quads.iter().map(|q| q.map(|p| id(i, p))).collect() };
    Ok(HexMesh {
        nodes: out,
        hexes,
        node_sets: BTreeMap::from([
            ("inner".to_string(), layer_set(0, &surface)),
            ("outer".to_string(), layer_set(layers, &surface)),
            ("held".to_string(), held),
        ]),
        face_sets: BTreeMap::from([("inner".to_string(), shift(0)), ("outer".to_string(), shift(layers))]),
    })
}

#[cfg(test)]
mod tests {
    use super::super::{check_hex_mesh, tube, TubeSpec};
    use super::*;

    #[test]
    fn extruding_the_tube_lumen_reproduces_the_tube() {
        let spec = TubeSpec {
            inner_diameter: 20.0,
            thickness: 1.2,
            length: 30.0,
            n_radial: 2,
            n_around: 12,
            n_along: 4,
            z_center: 0.0,
        };
        let t = tube(&spec).unwrap();
        // The lumen's own nodes, renumbered 0.., and its quads on them.
        let inner = &t.node_sets["inner"];
        let index: HashMap<usize, usize> = inner.iter().enumerate().map(|(k, &n)| (n, k)).collect();
        let nodes: Vec<[f64; 3]> = inner.iter().map(|&n| t.nodes[n]).collect();
        let quads: Vec<[usize; 4]> = t.face_sets["inner"].iter().map(|q| q.map(|n| index[&n])).collect();
        let m = extrude_lumen(&nodes, &quads, 1.2, 2).unwrap();
        check_hex_mesh(&m).unwrap();
        // Same node count and the same positions, node for node (both number i fastest).
        assert_eq!(m.nodes.len(), t.nodes.len());
        let order: Vec<usize> = inner.iter().flat_map(|&n| (0..3).map(move |i| n + i)).collect();
        for (k, &n) in order.iter().enumerate() {
            let d = (0..3)
                .map(|c| (m.nodes[k][c] - t.nodes[n][c]).abs())
                .fold(0.0, f64::max);
            // Radial normals up to rounding of the summed vector areas.
            assert!(d < 1e-12, "node {k}: {:?} vs {:?}", m.nodes[k], t.nodes[n]);
        }
        assert!((m.volume() / t.volume() - 1.0).abs() < 1e-12);
        // Held: both end annuli, 12 nodes × 3 layers each.
        assert_eq!(m.node_sets["held"].len(), 2 * 12 * 3);
    }

    #[test]
    fn bad_thickness_and_cancelling_normals_are_errors() {
        let nodes = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        assert!(extrude_lumen(&nodes, &[[0, 1, 2, 3]], 0.0, 1).is_err());
        assert!(extrude_lumen(&nodes, &[[0, 1, 2, 3]], 1.0, 0).is_err());
        let err = extrude_lumen(&nodes, &[[0, 1, 2, 3], [0, 3, 2, 1]], 1.0, 1).unwrap_err();
        assert!(err.to_string().contains("outward normal"), "{err}");
    }
}
