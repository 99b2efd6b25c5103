//! The inverse problem: recordings, sensitivities of the simulated curve with respect to
//! named parameters, and (to come) comparison metrics and identification.

pub mod compare;
pub mod identify;
pub mod laplace;
pub mod minres;
pub mod observation;
pub mod recording;
pub mod sensitivity;
pub mod synthetic;

pub use recording::{Recording, RecordingError, Sample};
pub use sensitivity::{curve_sensitivities, CurveSensitivities, ParamSensitivity, SensitivityError};
