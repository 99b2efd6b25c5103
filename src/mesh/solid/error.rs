//! Errors of solid-mesh generation, import and checking. Each names where the problem is
//! (file and line, element or node index) and what was expected, so that a bad mesh can be
//! fixed without a debugger.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SolidMeshError {
    #[error("bad tube specification: {reason}")]
    BadSpec { reason: String },

    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: not a Gmsh MSH file: {reason}", path.display())]
    NotMsh { path: PathBuf, reason: String },

    #[error(
        "{}: MSH format version {found}, expected 4.1 (export with Gmsh option Mesh.MshFileVersion = 4.1)",
        path.display()
    )]
    UnsupportedVersion { path: PathBuf, found: String },

    /// A syntax error found while parsing: at a line (from 1) of a text file, or only at a
    /// byte offset in a binary one, whose lines mean nothing.
    #[error("{}: {message}", location(path, *line, *byte))]
    MshSyntax {
        path: PathBuf,
        line: Option<usize>,
        byte: usize,
        message: String,
    },

    /// A file that parses but whose content is inconsistent (dangling node tags and the like).
    #[error("{}: {message}", path.display())]
    MshContent { path: PathBuf, message: String },

    #[error("{}: no 8-node hexahedra (Gmsh element type 5) found; the file has {found}", path.display())]
    NoHexes { path: PathBuf, found: String },

    #[error("the mesh has no hexes; expected at least one")]
    EmptyMesh,

    #[error("node {node} has a non-finite coordinate {coords:?}")]
    NonFiniteNode { node: usize, coords: [f64; 3] },

    #[error("hex {element} refers to node {node}, but the mesh has {n_nodes} nodes")]
    NodeOutOfRange {
        element: usize,
        node: usize,
        n_nodes: usize,
    },

    #[error("hex {element} uses node {node} twice ({nodes:?}); expected 8 distinct nodes")]
    RepeatedNode {
        element: usize,
        node: usize,
        nodes: [usize; 8],
    },

    #[error("hex {element} has the same nodes as hex {first}; expected each element once")]
    DuplicateHex { element: usize, first: usize },

    #[error(
        "hex {element} is inverted: det J = {min_det_j:.3e} mm³ at {location}; expected det J > 0 \
         (VTK_HEXAHEDRON order: nodes 0-3 counter-clockwise seen from the face 4-7)"
    )]
    Inverted {
        element: usize,
        min_det_j: f64,
        location: String,
    },

    #[error(
        "hex {element} is degenerate: det J = {min_det_j:.3e} mm³ at {location}, {relative:.1e} of a cube \
         of its mean edge length; expected a non-flat element"
    )]
    Degenerate {
        element: usize,
        min_det_j: f64,
        relative: f64,
        location: String,
    },

    #[error("face {nodes:?} is shared by {count} hexes; expected at most 2 (a manifold mesh)")]
    NonManifoldFace { nodes: [usize; 4], count: usize },

    #[error("node set '{set}' has node {node}, but the mesh has {n_nodes} nodes")]
    SetNodeOutOfRange { set: String, node: usize, n_nodes: usize },

    #[error("face {index} {nodes:?} of face set '{set}' is {problem}")]
    BadSetFace {
        set: String,
        index: usize,
        nodes: [usize; 4],
        problem: &'static str,
    },

    #[error("no face set named '{set}'")]
    NoSuchFaceSet { set: String },
}

fn location(path: &std::path::Path, line: Option<usize>, byte: usize) -> String {
    match line {
        Some(line) => format!("{}:{line}", path.display()),
        None => format!("{}, byte {byte}", path.display()),
    }
}
