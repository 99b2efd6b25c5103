//! Observables: the central-section diameters in named views, the smallest and largest
//! distances across that section, and the curve point of a converged state.

pub mod extreme;
pub mod point;
pub mod section;
pub mod widths;

pub use point::observe_point;
