//! Element kinematics: energy, gradient and tangent of one element, written into
//! caller-owned buffers so that the parallel assembly lives in one place.

pub mod hex8;
pub mod membrane;

pub use membrane::{MembraneQuad, QuadOut};
