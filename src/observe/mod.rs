//! Observables: the central-section diameters in named views and the curve point of a
//! converged state.

pub mod extreme;
pub mod point;
pub mod section;

pub use point::observe_point;
