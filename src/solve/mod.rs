//! Solvers and what they return. A solver takes `&Model` and returns a `Curve`: every
//! converged point, the reason it stopped, and where its time went. A failure keeps the
//! converged part of the curve.

pub mod implicit;
pub mod linear;

pub use implicit::{solve_implicit, ImplicitSettings};

use serde::Serialize;

/// One converged point of the inflation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Absolute balloon volume, ml (V0 plus what the pump delivered).
    pub volume_ml: f64,
    pub pressure_mmhg: f64,
    /// Mean of AP and LAT.
    pub diameter_mm: f64,
    /// Extent of the central section along x.
    pub diameter_ap_mm: f64,
    /// Extent of the central section along y.
    pub diameter_lat_mm: f64,
    /// Newton iterations that this point took (0 for the start).
    pub newton_iterations: usize,
}

/// Why a solve stopped before the end.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Failure {
    #[error("no convergence at {volume_ml:.4} ml after {cutbacks} cut-backs (increment {increment_ml:.3e} ml)")]
    IncrementTooSmall {
        volume_ml: f64,
        increment_ml: f64,
        cutbacks: usize,
    },
    #[error("non-finite residual at {volume_ml:.4} ml")]
    NonFinite { volume_ml: f64 },
}

impl Failure {
    /// Short machine-readable name (the `status` field of summary.json).
    pub fn code(&self) -> &'static str {
        match self {
            Failure::IncrementTooSmall { .. } => "increment_too_small",
            Failure::NonFinite { .. } => "non_finite",
        }
    }
}

/// Counts and wall time of a solve, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SolveStats {
    pub increments: usize,
    pub newton_iterations: usize,
    pub factorisations: usize,
    pub cutbacks: usize,
    /// Increments accepted at a stalled residual within 100× the tolerance.
    pub stalled_increments: usize,
    pub wall_s: f64,
    pub assembly_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
}

/// The result of a solve.
#[derive(Debug, Clone)]
pub struct Curve {
    pub points: Vec<CurvePoint>,
    /// Node positions at each point (same order as `points`).
    pub states: Vec<Vec<[f64; 3]>>,
    /// `None` when the whole requested range converged.
    pub failure: Option<Failure>,
    pub stats: SolveStats,
}

impl Curve {
    pub fn status(&self) -> &'static str {
        self.failure.as_ref().map_or("converged", Failure::code)
    }
}
