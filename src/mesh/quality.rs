//! Mesh checks: a balloon must be a closed, consistently oriented surface (each directed
//! edge used once, its reverse once), so that the enclosed volume is well defined; its
//! elements must not be degenerate (zero area) in the reference state.

use super::SurfaceMesh;
use std::collections::HashMap;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("bad balloon profile: {reason}")]
    BadProfile { reason: String },
    #[error("balloon surface is not closed: edge ({a}, {b}) has {count} facet(s) on one side and {reverse} on the other; expected one each")]
    NotClosed {
        a: usize,
        b: usize,
        count: usize,
        reverse: usize,
    },
    #[error("element {element} refers to node {node}, but the mesh has {n_nodes} nodes")]
    NodeOutOfRange {
        element: usize,
        node: usize,
        n_nodes: usize,
    },
    #[error(
        "element {element} is degenerate (reference area {area:.3e} mm² at a Gauss point); expected a positive area"
    )]
    Degenerate { element: usize, area: f64 },
}

/// Check that quads and cap rings form a closed, consistently oriented surface.
pub fn check_closed(mesh: &SurfaceMesh) -> Result<(), MeshError> {
    let n_nodes = mesh.nodes.len();
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for (e, quad) in mesh.quads.iter().enumerate() {
        for &node in quad {
            if node >= n_nodes {
                return Err(MeshError::NodeOutOfRange {
                    element: e,
                    node,
                    n_nodes,
                });
            }
        }
        for i in 0..4 {
            *directed.entry((quad[i], quad[(i + 1) % 4])).or_default() += 1;
        }
    }
    for cap in &mesh.caps {
        let n = cap.ring.len();
        for k in 0..n {
            *directed.entry((cap.ring[k], cap.ring[(k + 1) % n])).or_default() += 1;
        }
    }
    let mut keys: Vec<_> = directed.keys().copied().collect();
    keys.sort_unstable();
    for (a, b) in keys {
        let count = directed[&(a, b)];
        let reverse = directed.get(&(b, a)).copied().unwrap_or(0);
        if count != 1 || reverse != 1 {
            return Err(MeshError::NotClosed { a, b, count, reverse });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::revolve_profile;

    #[test]
    fn open_surface_is_rejected_with_the_edge() {
        let mut mesh = revolve_profile(&[[0.0, 5.0], [10.0, 5.0]], 12, 2.0).unwrap();
        mesh.caps.pop();
        let err = check_closed(&mesh).unwrap_err();
        assert!(matches!(err, MeshError::NotClosed { .. }));
        assert!(err.to_string().contains("not closed"));
    }

    #[test]
    fn flipped_quad_is_rejected() {
        let mut mesh = revolve_profile(&[[0.0, 5.0], [10.0, 5.0]], 12, 2.0).unwrap();
        mesh.quads[3].reverse();
        assert!(check_closed(&mesh).is_err());
    }
}
