//! The inverse problem: recordings, sensitivities of the simulated curve with respect to
//! named parameters, comparison metrics, identification with Gauss–Newton and profile
//! intervals, the fit mesh's discretisation error, and the site's pressure–diameter band.

pub mod band;
pub mod compare;
pub mod discretisation;
pub mod grid;
pub mod identify;
pub mod laplace;
pub mod levenberg;
pub use crate::solve::minres;
pub mod observation;
pub mod profile;
pub mod recording;
pub mod sensitivity;
pub mod synthetic;

pub use recording::{Recording, RecordingError, Sample};
pub use sensitivity::{curve_sensitivities, CurveSensitivities, ParamSensitivity, SensitivityError};
