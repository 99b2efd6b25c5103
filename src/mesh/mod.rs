//! Meshes: the balloon surface revolved from an axisymmetric profile, verification
//! surfaces (cube-sphere), STL import of a vessel's lumen, and mesh quality checks.
//!
//! A balloon surface is a set of 4-node quads whose node order (0,1,2,3) runs
//! counter-clockwise seen from outside, so that x_ξ × x_η (ξ from node 0 to 1, η from
//! node 0 to 3) points outward. Where the surface is open (the balloon's ends) it is
//! closed by flat caps: triangle fans from a fixed apex to the boundary ring, which
//! close the enclosed volume V = (1/3)∮ x·n dA without adding nodes.

pub mod balloon;
pub mod lumen;
pub mod placement;
pub mod quality;
pub mod solid;
pub mod sphere;
pub mod stl;
pub mod stl_lumen;

pub use balloon::revolve_profile;
pub use quality::{check_closed, MeshError};

/// A closing cap: triangles (apex, ring[k], ring[k+1]) oriented outward; the apex is a
/// fixed point in space, not a node.
#[derive(Debug, Clone, PartialEq)]
pub struct CapFan {
    pub apex: [f64; 3],
    pub ring: Vec<usize>,
}

/// A membrane surface: reference node positions, quads, caps and the boundary rings.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMesh {
    pub nodes: Vec<[f64; 3]>,
    pub quads: Vec<[usize; 4]>,
    pub caps: Vec<CapFan>,
    /// Boundary rings where the balloon is held (empty for a closed surface).
    pub rings: Vec<Vec<usize>>,
}

impl SurfaceMesh {
    /// Triangles of all caps as node-or-apex corners: (apex, a, b).
    pub fn cap_triangles(&self) -> impl Iterator<Item = ([f64; 3], usize, usize)> + '_ {
        self.caps.iter().flat_map(|cap| {
            let n = cap.ring.len();
            (0..n).map(move |k| (cap.apex, cap.ring[k], cap.ring[(k + 1) % n]))
        })
    }
}
