//! A site's lumen as a closed surface: the wall's lumen face set (normals out of the
//! lumen, into the wall) closed at each open end by a flat cap, a triangle fan from the
//! end loop's centroid. The end loops are the face set's boundary edges (edges used by
//! one lumen face), chained into cycles; a cap traverses its loop against the faces'
//! direction so that every edge of the closed surface is used once each way.

use super::{CapFan, MeshError, SurfaceMesh};
use std::collections::HashMap;

/// Close the lumen faces `quads` on `nodes` with flat caps over their boundary loops.
pub fn closed_lumen(nodes: &[[f64; 3]], quads: &[[usize; 4]]) -> Result<SurfaceMesh, MeshError> {
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for q in quads {
        for i in 0..4 {
            *directed.entry((q[i], q[(i + 1) % 4])).or_default() += 1;
        }
    }
    // Boundary edges, reversed: the direction the cap must run.
    let mut next: HashMap<usize, usize> = HashMap::new();
    let mut keys: Vec<(usize, usize)> = directed
        .keys()
        .copied()
        .filter(|&(a, b)| !directed.contains_key(&(b, a)))
        .collect();
    keys.sort_unstable();
    for (a, b) in keys {
        if next.insert(b, a).is_some() {
            return Err(MeshError::BadProfile {
                reason: format!("lumen boundary branches at node {b}: expected simple end loops"),
            });
        }
    }
    let mut caps = Vec::new();
    let mut rings = Vec::new();
    let mut starts: Vec<usize> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen = std::collections::HashSet::new();
    for start in starts {
        if seen.contains(&start) {
            continue;
        }
        let mut ring = vec![start];
        seen.insert(start);
        let mut node = next[&start];
        while node != start {
            if !seen.insert(node) {
                return Err(MeshError::BadProfile {
                    reason: format!("lumen boundary loop through node {node} does not close"),
                });
            }
            ring.push(node);
            node = *next.get(&node).ok_or_else(|| MeshError::BadProfile {
                reason: format!("lumen boundary open at node {node}"),
            })?;
        }
        let apex: [f64; 3] =
            std::array::from_fn(|c| ring.iter().map(|&n| nodes[n][c]).sum::<f64>() / ring.len() as f64);
        rings.push(ring.clone());
        caps.push(CapFan { apex, ring });
    }
    let mesh = SurfaceMesh {
        nodes: nodes.to_vec(),
        quads: quads.to_vec(),
        caps,
        rings,
    };
    super::check_closed(&mesh)?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::volume::{quad_volume, triangle_volume};
    use crate::mesh::solid::{tube, TubeSpec};

    #[test]
    fn tube_lumen_closes_to_the_polygon_cylinder_volume() {
        let spec = TubeSpec {
            inner_diameter: 20.0,
            thickness: 1.2,
            length: 60.0,
            n_radial: 1,
            n_around: 12,
            n_along: 5,
            z_center: 3.0,
        };
        let mesh = tube(&spec).unwrap();
        let lumen = closed_lumen(&mesh.nodes, &mesh.face_sets["inner"]).unwrap();
        assert_eq!(lumen.caps.len(), 2);
        let x = &lumen.nodes;
        let v: f64 = lumen.quads.iter().map(|q| quad_volume(&q.map(|n| x[n]))).sum::<f64>()
            + lumen
                .cap_triangles()
                .map(|(a, p, q)| triangle_volume(&[a, x[p], x[q]]))
                .sum::<f64>();
        // Flat facets: the polygon prism's volume exactly, up to rounding.
        assert!((v / spec.lumen_volume_reference() - 1.0).abs() < 1e-12, "{v}");
    }

    #[test]
    fn branching_boundary_is_an_error() {
        let nodes = vec![[0.0; 3]; 6];
        // Two quads sharing only a corner: the boundary branches there.
        let quads = [[0, 1, 2, 3], [2, 4, 5, 1]];
        assert!(closed_lumen(&nodes, &quads).is_err());
    }
}
