//! Hexahedral solid meshes of the vessel wall: a structured tube generator, the RVOT
//! phantom, extrusion of a lumen surface into wall layers, a Gmsh MSH 4.1 reader, and
//! quality checks.
//!
//! Conventions (shared by every producer of a [`HexMesh`]):
//! - Hex node order is VTK_HEXAHEDRON, the same as Gmsh's 8-node hexahedron: nodes 0-3 the
//!   face ζ = −1, counter-clockwise seen from +ζ, nodes 4-7 above them. A valid element has
//!   det J > 0 everywhere (see [`hex`]).
//! - A face is a 4-node quad whose normal is (node 0→1) × (node 0→3): counter-clockwise
//!   seen from the side it points to, as for the balloon's membrane quads.
//! - Node sets are sorted and free of duplicates. A face set's orientation is stated by
//!   its producer: the tube's "inner" faces point away from the axis, into the wall (the
//!   outward normal of the lumen, which a solver closes with caps to measure the lumen
//!   volume); faces read from a file keep the file's order, and
//!   [`orient_face_set`] sets either side explicitly.
//!
//! Nothing here refers outside this module, so it can be mounted anywhere.

pub mod error;
pub mod extrude;
pub mod hex;
pub mod msh;
pub mod msh_write;
pub mod quality;
pub mod rvot;
pub mod tube;

use std::collections::BTreeMap;

pub use error::SolidMeshError;
pub use msh::{parse_msh, read_msh, read_msh_with_report, MshReport};
pub use quality::{boundary_faces, check_hex_mesh, orient_face_set, BoundaryFace, FaceSide, QualityReport};
pub use tube::{closed_volume, tube, LumenCap, TubeSpec};

/// A hexahedral solid mesh (VTK_HEXAHEDRON node order: bottom face 0-3 counter-clockwise
/// seen from +ζ, top 4-7). Coordinates in mm.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HexMesh {
    pub nodes: Vec<[f64; 3]>,
    pub hexes: Vec<[usize; 8]>,
    /// Named node sets (supports, surfaces), sorted node indices.
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// Named sets of 4-node faces (loaded or contact surfaces).
    pub face_sets: BTreeMap<String, Vec<[usize; 4]>>,
}

impl HexMesh {
    /// Total volume, element by element with the exact 2×2×2 rule, mm³.
    pub fn volume(&self) -> f64 {
        self.hexes
            .iter()
            .map(|h| hex::hex_volume(&hex::corner_coords(&self.nodes, h)))
            .sum()
    }
}
