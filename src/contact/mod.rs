//! Contact of the balloon (slave nodes) with the vessel wall (master faces) or a rigid
//! tube: proximity search, gap linearisation and the contact step as a QP.
//!
//! **Conventions.** Master faces are bilinear quads numbered so that y_ξ × y_η points
//! into the wall, away from the lumen. The gap g = (y(ζ*) − x_s)·n is positive when the
//! slave node is separated (in the lumen) and negative when it has penetrated; the
//! constraint is g ≥ 0. Gradients and Hessians of a node-to-surface gap run over
//! u = (x_s, x0, x1, x2, x3), node-major (15 entries). A contact force λ ≥ 0 (N) acts
//! as λ∇g: on the slave node −λν (ν = n for an interior closest point), on master node
//! a +λN_aν. In the Newton matrix it adds −λ∇²g (see `qp`).
//!
//! Submodules: `patch` (bilinear geometry), `projection` (closest point), `gap`
//! (node-to-surface gap and derivatives), `cylinder` (rigid tube, closed form),
//! `search` (uniform-grid broad phase), `qp` (the step QP with Clarabel), `condense`
//! (the QP reduced to the contact zone), `smooth` (the lumen smoothed through its nodal
//! normals), `spline` (the lumen as a bicubic spline over its node grid).

pub mod condense;
pub mod cylinder;
pub mod gap;
pub mod patch;
pub mod projection;
pub mod qp;
pub mod search;
pub mod smooth;
pub mod spline;
use crate::vec3;

#[cfg(test)]
mod tests;

pub use cylinder::{PointGap, RigidCylinder};
pub use gap::{gap, gap_derivatives, gap_derivatives_at, NodeGap};
pub use patch::Patch;
pub use projection::{project, project_from, Projection, Region};
pub use qp::{solve_contact_qp, Accuracy, ContactQp, ContactState, Equality, GapRow, QpSettings, QpSolution, UpperCsc};
pub use search::{nearest_faces, FaceGrid, Nearest};

/// Errors of the contact kernels and the step QP.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContactError {
    #[error("degenerate master patch: {reason}")]
    DegeneratePatch { reason: &'static str },
    #[error("closest-point projection did not converge in {iterations} iterations")]
    ProjectionNotConverged { iterations: u32 },
    #[error("point {point:?} lies on the cylinder axis, where the contact normal is undefined")]
    OnAxis { point: [f64; 3] },
    #[error("invalid contact input: {0}")]
    InvalidInput(String),
    #[error("contact QP is infeasible: the gaps cannot all be closed while meeting the equality row")]
    Infeasible,
    #[error("contact QP is unbounded: P is singular along a direction the constraints leave free")]
    Unbounded,
    #[error("contact QP solver stopped with status {status} after {iterations} iterations")]
    QpFailed { status: String, iterations: u32 },
}
