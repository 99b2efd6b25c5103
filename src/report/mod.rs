//! Output of simulation results for inspection outside the program.
//!
//! [`vtk`] writes meshes and fields for ParaView. Every failure is reported as a
//! [`ReportError`]; input checks run before any file is touched, so a rejected
//! increment never leaves a half-written file behind.

use std::path::PathBuf;

pub mod pressure_diameter;
pub mod run;
pub mod stats;
pub mod vtk;

/// Why a report could not be written.
///
/// Following the usual Rust convention, the messages do not repeat the
/// underlying cause; it is available through [`std::error::Error::source`]
/// (`{:#}` / `{:?}` with anyhow print the whole chain).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("cannot write `{}`", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("cannot encode VTK file `{}`", path.display())]
    Vtk {
        path: PathBuf,
        #[source]
        source: vtkio::Error,
    },

    #[error("field `{field}`: expected {expected} values (one per {location}), got {found}")]
    FieldLength {
        field: String,
        /// `"point"` or `"cell"`.
        location: &'static str,
        expected: usize,
        found: usize,
    },

    #[error("field `{field}`: value {index} is {value}, expected a finite number")]
    NonFinite {
        field: String,
        /// Index of the offending point, cell or vector (not of the scalar component).
        index: usize,
        value: f64,
    },

    #[error("field name `{field}`: {problem}")]
    FieldName { field: String, problem: &'static str },

    #[error("cell {cell} ({kind:?}): expected {expected} node indices, got {found}")]
    NodeCount {
        cell: usize,
        kind: vtk::CellKind,
        expected: usize,
        found: usize,
    },

    #[error("cell {cell}: node index {node} out of range, expected below {num_points} (the point count)")]
    NodeOutOfRange {
        cell: usize,
        node: usize,
        num_points: usize,
    },

    #[error("collection entry {index}: {problem}")]
    CollectionEntry { index: usize, problem: String },
}
