//! The converged states of an implicit run (`states.json`), and a run resumed from them.
//!
//! A run keeps, for every curve point k (the seated state first), the node positions
//! x_k, the pressure p_k and the contact multiplier λ̂_k of each slave. Resumed
//! (`WarmStart::resume`, `sizing run --resume DIR`), the driver's warm stages use them:
//! stage 1 re-seats from x_0, each saved grid point k ≥ 1 is re-converged under volume
//! control from (x_k, p_k, λ̂_k), and past the last one volume control goes on cold with
//! the secant predictor, as if the run had never stopped. The problem is frictionless
//! and quasi-static, so a state re-converged from its own equilibrium is that
//! equilibrium (to the Newton tolerances), and a saved point costs a Newton iteration or
//! two instead of the path to it (on the 60k balloon-in-tube, the seating's 128 descent
//! trials; the unfolding's too once a grid point is saved, since the warm stages skip it
//! then). With `site.contact.sticking` the curve depends on the path, which a restart
//! changes: refused. The grid (V0 and the volume step) must be the saved run's,
//! since a saved point is matched to a target volume by its grid index; the end volume
//! may lie before or beyond the saved run's.

use super::driver::{grid_points, WarmPoint, WarmStart};
use crate::model::Model;
use crate::solve::Curve;
use crate::units::mmhg_to_mpa;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file a run writes its states to, beside `curve.csv`.
pub const STATES_FILE: &str = "states.json";

/// Relative agreement asked of the saved and the problem's grid (V0, step): both come
/// from the same problem-file numbers, so anything beyond rounding is another grid.
const GRID_MATCH: f64 = 1e-9;

/// What `states.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedStates {
    /// Nodes of the model (balloon and wall), the length of every `positions`.
    pub nodes: usize,
    /// The run's volume grid: V0 + k × step, ml.
    pub v0_ml: f64,
    pub grid_step_ml: f64,
    /// The curve's points in order, the first the seated (or start) state.
    pub points: Vec<SavedPoint>,
}

/// One converged curve point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedPoint {
    pub volume_ml: f64,
    #[serde(rename = "pressure_mmHg")]
    pub pressure_mmhg: f64,
    /// Node positions, mm.
    pub positions: Vec<[f64; 3]>,
    /// The augmented Lagrangian's multiplier estimate λ̂ of each slave, N, that the
    /// point was solved with (absent without wall contact). Not the contact forces
    /// max(0, λ̂ − k g): with those the saved positions are no equilibrium by the
    /// penalty times the penetration left (on the 60k balloon-in-tube: a residual of
    /// 1.7e-2 N against a scale of 2.9e-2 at the re-seated state).
    pub multipliers: Option<Vec<f64>>,
}

#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    #[error("cannot read `{}`", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("`{}` is not a states file of `sizing run`: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("the saved states hold no point")]
    Empty,
    #[error("the saved states are of a mesh with {saved} nodes, this problem's has {model}: resume with the saved run's problem file and --set overrides")]
    Mesh { saved: usize, model: usize },
    #[error("the saved point {point} has {found} node positions, expected {nodes}")]
    Positions { point: usize, found: usize, nodes: usize },
    #[error("the saved point {point} has a non-finite position or pressure")]
    NotFinite { point: usize },
    #[error("the saved point {point} has {found} contact multipliers, this problem has {slaves} slaves")]
    Multipliers { point: usize, found: usize, slaves: usize },
    #[error("the saved states are on the grid V0 = {saved_v0} ml + k × {saved_step} ml, this problem's is V0 = {v0} ml + k × {step} ml: keep inflation.v0_ml and the step (v_end_ml − v0_ml)/increments of the saved run (another v_end_ml with the increments of the same step is fine)")]
    Grid {
        saved_v0: f64,
        saved_step: f64,
        v0: f64,
        step: f64,
    },
    #[error("site.contact.sticking > 0: the curve depends on the path, which a resumed run would change; run it from the start")]
    Sticking,
}

impl SavedStates {
    /// The states of `curve` on the grid `v0_ml + k × step_ml`.
    pub fn from_curve(curve: &Curve, v0_ml: f64, grid_step_ml: f64) -> SavedStates {
        let has_multipliers = curve.contact_multipliers.len() == curve.points.len();
        let points = curve
            .points
            .iter()
            .zip(&curve.states)
            .enumerate()
            .map(|(k, (p, x))| SavedPoint {
                volume_ml: p.volume_ml,
                pressure_mmhg: p.pressure_mmhg,
                positions: x.clone(),
                multipliers: has_multipliers.then(|| curve.contact_multipliers[k].clone()),
            })
            .collect();
        SavedStates {
            nodes: curve.states.first().map_or(0, Vec::len),
            v0_ml,
            grid_step_ml,
            points,
        }
    }

    /// Write to `path` (JSON; f64 written to round-trip exactly).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let file = std::io::BufWriter::new(std::fs::File::create(path)?);
        serde_json::to_writer(file, self).map_err(std::io::Error::other)
    }

    /// Read `path`, or `path/states.json` when `path` is a directory (a run's `--out`).
    pub fn read(path: &Path) -> Result<SavedStates, ResumeError> {
        let path = if path.is_dir() {
            path.join(STATES_FILE)
        } else {
            path.to_path_buf()
        };
        let text = std::fs::read_to_string(&path).map_err(|source| ResumeError::Read {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| ResumeError::Parse {
            path,
            message: e.to_string(),
        })
    }

    /// Every point's positions, pressure and multipliers fit `model` (`slaves` contact
    /// slaves).
    fn check(&self, model: &Model, slaves: usize) -> Result<(), ResumeError> {
        if self.points.is_empty() {
            return Err(ResumeError::Empty);
        }
        let nodes = model.start.len();
        if self.nodes != nodes {
            return Err(ResumeError::Mesh {
                saved: self.nodes,
                model: nodes,
            });
        }
        for (point, p) in self.points.iter().enumerate() {
            if p.positions.len() != nodes {
                return Err(ResumeError::Positions {
                    point,
                    found: p.positions.len(),
                    nodes,
                });
            }
            if !p.pressure_mmhg.is_finite() || p.positions.iter().flatten().any(|c| !c.is_finite()) {
                return Err(ResumeError::NotFinite { point });
            }
            if let Some(f) = &p.multipliers {
                if f.len() != slaves {
                    return Err(ResumeError::Multipliers {
                        point,
                        found: f.len(),
                        slaves,
                    });
                }
            }
        }
        Ok(())
    }
}

impl WarmStart {
    /// The warm start that resumes a run of `model` on the grid `v0_ml + k × step_ml` from
    /// its saved states: the seated state and every saved grid point k ≥ 1 (cut-back
    /// points are left out; the solve recomputes them if it needs them).
    pub fn resume(saved: &SavedStates, model: &Model, v0_ml: f64, step_ml: f64) -> Result<WarmStart, ResumeError> {
        if model.sticks() {
            return Err(ResumeError::Sticking);
        }
        let slaves = model.wall_contact.as_ref().map_or(0, |c| c.slaves.len());
        saved.check(model, slaves)?;
        let close = |a: f64, b: f64| (a - b).abs() <= GRID_MATCH * a.abs().max(b.abs());
        if !close(saved.v0_ml, v0_ml) || !close(saved.grid_step_ml, step_ml) {
            return Err(ResumeError::Grid {
                saved_v0: saved.v0_ml,
                saved_step: saved.grid_step_ml,
                v0: v0_ml,
                step: step_ml,
            });
        }
        let at = |p: &SavedPoint| WarmPoint {
            index: 0,
            positions: p.positions.clone(),
            pressure_mpa: mmhg_to_mpa(p.pressure_mmhg),
            multipliers: p.multipliers.clone(),
        };
        let grid = grid_points(saved.points[1..].iter().map(|p| (p.volume_ml, at(p))), v0_ml, step_ml);
        Ok(WarmStart {
            seated: at(&saved.points[0]),
            grid,
            partial: true,
        })
    }

    /// Saved grid points this warm start re-converges (the seated state aside).
    pub fn grid_points(&self) -> usize {
        self.grid.len()
    }
}
