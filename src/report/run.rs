//! The files of a run: `curve.csv` (the contract's columns first), `summary.json`
//! (status, counts, time split) and a VTK series (`.vtu` per saved point, `.pvd` index).
//! Cell fields: wrinkling regime (0 taut, 1 wrinkled, 2 slack, the majority over Gauss
//! points) and mean thickness stretch λ3; point field: displacement.

use super::vtk::{write_pvd, write_vtu, CellKind, Field, VtkPiece};
use super::ReportError;
use crate::inverse::recording::extra_section_column;
use crate::material::{MembraneLaw, Regime};
use crate::model::Model;
use crate::problem::Problem;
use crate::solve::explicit::{EnergySample, ExplicitRun};
use crate::solve::{Curve, SolveStats};
use crate::units::mm3_to_ml;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    pub status: String,
    pub solver: String,
    pub increments: usize,
    pub newton_iterations: usize,
    pub factorisations: usize,
    pub cutbacks: usize,
    pub stalled_increments: usize,
    /// Descents accepted on a kink of the frozen contact patches (`SolveStats`).
    pub kink_accepted: usize,
    /// Descents from a pressure-route predictor retried from a quarter of it (`SolveStats`).
    pub predictor_retreats: usize,
    pub wall_s: f64,
    pub assembly_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    /// Largest number of entries in a Cholesky factor over the run (0 for explicit).
    pub factor_entries: usize,
    /// Newton directions by MINRES on an older factor, and attempts that refactored.
    pub reused_directions: usize,
    pub reuse_failures: usize,
    /// `solver.linear = "amg"`: conjugate-gradient iterations over the run, and solves
    /// that met non-positive curvature outside a Newton step (`SolveStats`).
    pub linear_iterations: usize,
    pub linear_failures: usize,
    /// Multigrid hierarchies built or refreshed, matrices that reused one, and the largest
    /// hierarchy's levels (`SolveStats`; 0 on the direct route).
    pub hierarchy_builds: usize,
    pub hierarchy_reuses: usize,
    pub multigrid_levels: usize,
    /// Contact pattern rebuilds, and of those the widenings inside an increment (`SolveStats`).
    pub pattern_rebuilds: usize,
    pub pattern_widenings: usize,
    /// Converged states settled onto their slaves' closest patches (`SolveStats`).
    pub patch_settles: usize,
    pub failure: Option<crate::solve::Failure>,
    pub title: String,
    pub elements: usize,
    pub unknowns: usize,
    /// Enclosed volume of the reference mesh, ml (the polygonal mesh is slightly smaller
    /// than the smooth profile).
    pub mesh_reference_volume_ml: f64,
    pub v0_ml: f64,
    pub end_volume_ml: f64,
    #[serde(rename = "end_pressure_mmHg")]
    pub end_pressure_mmhg: f64,
    pub end_diameter_mm: f64,
    /// A balloon inside a site: smallest start distance from a balloon node to the
    /// lumen, mm (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_gap_mm: Option<f64>,
    /// Enclosed volume of the start (fold) positions, ml.
    pub start_volume_ml: f64,
    /// Enclosed volume of the curve's first state, ml: the curve's volumes are
    /// V0 + V − this. The implicit solver's seated state (`inflation.seat_pressure_mmhg`)
    /// holds more than the fold; an explicit run starts at the fold.
    pub first_state_volume_ml: f64,
    /// Explicit runs only (absent from an implicit run's summary).
    #[serde(flatten)]
    pub explicit: Option<ExplicitSummary>,
}

/// The explicit run's step, scaling and quasi-static check, beside the common fields.
#[derive(Debug, Clone, Serialize)]
pub struct ExplicitSummary {
    pub steps: usize,
    /// Smallest and largest time step used, s.
    pub dt_s: f64,
    pub dt_max_s: f64,
    /// Stable step of the membrane alone and of the fill alone (smallest over the run), s.
    pub dt_membrane_s: f64,
    pub dt_fill_s: f64,
    /// The same for the site's wall and for penalty contact (null without them).
    pub dt_wall_s: Option<f64>,
    pub dt_contact_s: Option<f64>,
    /// "membrane", "fill", "wall" or "contact": the smallest of them.
    pub dt_limit: String,
    /// Textbook estimate L_min / c_d of the membrane's step, s (for comparison).
    pub dt_wave_s: f64,
    pub time_scale: f64,
    pub simulated_time_s: f64,
    pub mass_scale: f64,
    pub added_mass_fraction: f64,
    #[serde(rename = "fill_bulk_modulus_MPa")]
    pub fill_bulk_modulus_mpa: f64,
    pub damping_per_s: f64,
    /// Largest KE/IE once the balloon is taut (fill pressure at an output point at or
    /// above taut_pressure_mmHg).
    pub max_kinetic_internal_ratio: f64,
    #[serde(rename = "taut_pressure_mmHg")]
    pub taut_pressure_mmhg: f64,
    /// Volume at which the balloon became taut (null if it never did).
    pub taut_volume_ml: Option<f64>,
    /// Largest |KE + IE + D − W| / max(W, KE + IE + D) over the run.
    pub energy_balance_error: f64,
}

impl ExplicitSummary {
    pub fn new(run: &ExplicitRun, problem: &Problem) -> ExplicitSummary {
        let s = &run.curve.stats;
        let e = &problem.explicit;
        ExplicitSummary {
            steps: s.steps,
            dt_s: s.dt_min_s,
            dt_max_s: s.dt_max_s,
            dt_membrane_s: s.dt_membrane_s,
            dt_fill_s: s.dt_fill_s,
            dt_wall_s: s.dt_wall_s.is_finite().then_some(s.dt_wall_s),
            dt_contact_s: s.dt_contact_s.is_finite().then_some(s.dt_contact_s),
            dt_limit: run.step_limit().to_string(),
            dt_wave_s: run.dt_wave_s,
            time_scale: e.time_scale,
            simulated_time_s: s.simulated_time_s,
            mass_scale: s.mass_scale,
            added_mass_fraction: s.added_mass_fraction,
            fill_bulk_modulus_mpa: e.fill_bulk_modulus,
            damping_per_s: e.damping,
            max_kinetic_internal_ratio: s.max_kinetic_internal_ratio,
            taut_pressure_mmhg: e.taut_pressure_mmhg,
            taut_volume_ml: run.taut_volume_ml,
            energy_balance_error: s.energy_balance_error,
        }
    }
}

impl RunSummary {
    pub fn new(model: &Model, curve: &Curve, solver: &str, title: &str) -> RunSummary {
        let SolveStats {
            increments,
            newton_iterations,
            factorisations,
            cutbacks,
            stalled_increments,
            kink_accepted,
            predictor_retreats,
            wall_s,
            assembly_s,
            factor_s,
            solve_s,
            factor_entries,
            reused_directions,
            reuse_failures,
            linear_iterations,
            linear_failures,
            hierarchy_builds,
            hierarchy_reuses,
            multigrid_levels,
            pattern_rebuilds,
            pattern_widenings,
            patch_settles,
            ..
        } = curve.stats;
        let end = curve.points.last().cloned().expect("a curve has its start point");
        RunSummary {
            status: curve.status().to_string(),
            solver: solver.to_string(),
            increments,
            newton_iterations,
            factorisations,
            cutbacks,
            stalled_increments,
            kink_accepted,
            predictor_retreats,
            wall_s,
            assembly_s,
            factor_s,
            solve_s,
            factor_entries,
            reused_directions,
            reuse_failures,
            linear_iterations,
            linear_failures,
            hierarchy_builds,
            hierarchy_reuses,
            multigrid_levels,
            pattern_rebuilds,
            pattern_widenings,
            patch_settles,
            failure: curve.failure.clone(),
            title: title.to_string(),
            elements: model.elements.len(),
            unknowns: model.dofs.n_free,
            mesh_reference_volume_ml: model.v_ref / 1000.0,
            v0_ml: model.v0_ml,
            end_volume_ml: end.volume_ml,
            end_pressure_mmhg: end.pressure_mmhg,
            start_gap_mm: model.start_gap_mm,
            start_volume_ml: model.v_start / 1000.0,
            first_state_volume_ml: mm3_to_ml(curve.first_enclosed_volume(model)),
            end_diameter_mm: end.diameter_mm,
            explicit: None,
        }
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Write `curve.csv`; each further section adds `diameter_K_mm,diameter_K_ap_mm,
/// diameter_K_lat_mm` (K = 2, 3, …, the recording's column names for its mean).
pub fn write_curve_csv(path: &Path, curve: &Curve) -> Result<(), ReportError> {
    let mut text = String::from(
        "volume_ml,pressure_mmHg,diameter_mm,diameter_ap_mm,diameter_lat_mm,newton_iterations,\
         contact_force_N,contact_area_mm2,max_penetration_mm,diameter_min_mm,diameter_max_mm",
    );
    let extra = curve.points.first().map_or(0, |p| p.extra_sections.len());
    for k in 0..extra {
        let name = extra_section_column(k);
        text.push_str(&format!(",{name}_mm,{name}_ap_mm,{name}_lat_mm"));
    }
    text.push('\n');
    for p in &curve.points {
        let c = &p.contact;
        text.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6},{:.6},{},{:.6},{:.4},{:.3e},{:.6},{:.6}",
            p.volume_ml,
            p.pressure_mmhg,
            p.diameter_mm,
            p.diameter_ap_mm,
            p.diameter_lat_mm,
            p.newton_iterations,
            c.force_n,
            c.area_mm2,
            c.max_penetration_mm,
            p.diameter_min_mm,
            p.diameter_max_mm
        ));
        for section in &p.extra_sections {
            let (ap, lat) = (section.ap_mm, section.lat_mm);
            text.push_str(&format!(",{:.6},{ap:.6},{lat:.6}", section.mean_mm()));
        }
        text.push('\n');
    }
    std::fs::write(path, text).map_err(io_error(path))
}

/// Write `energies.csv` (explicit runs): the energy history, N·mm, s, ml, mmHg.
pub fn write_energies_csv(path: &Path, history: &[EnergySample]) -> Result<(), ReportError> {
    let mut text = String::from(
        "time_s,step,dt_s,volume_ml,fluid_volume_ml,pressure_mmHg,kinetic_Nmm,internal_Nmm,external_work_Nmm,damping_Nmm,fill_Nmm\n",
    );
    for h in history {
        text.push_str(&format!(
            "{:.9e},{},{:.6e},{:.6},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}\n",
            h.time_s,
            h.step,
            h.dt_s,
            h.volume_ml,
            h.fluid_volume_ml,
            h.pressure_mmhg,
            h.kinetic,
            h.internal,
            h.external_work,
            h.damping,
            h.fill
        ));
    }
    std::fs::write(path, text).map_err(io_error(path))
}

/// Write `summary.json`.
pub fn write_summary(path: &Path, summary: &RunSummary) -> Result<(), ReportError> {
    let mut file = std::fs::File::create(path).map_err(io_error(path))?;
    let text = serde_json::to_string_pretty(summary).expect("summary serialises");
    file.write_all(text.as_bytes()).map_err(io_error(path))?;
    file.write_all(b"\n").map_err(io_error(path))
}

fn regime_code(regime: Regime) -> f64 {
    match regime {
        Regime::Taut => 0.0,
        Regime::Wrinkled => 1.0,
        Regime::Slack => 2.0,
    }
}

/// Write `balloon_NNNN.vtu` (the cavity surface: the balloon, or the site's lumen) for
/// every `every`-th point (and the last) plus `balloon.pvd`, and with a site also
/// `wall_NNNN.vtu` (hexahedra) and `wall.pvd`; returns the file names written.
pub fn write_vtk_series(dir: &Path, model: &Model, curve: &Curve, every: usize) -> Result<Vec<String>, ReportError> {
    if every == 0 {
        return Ok(Vec::new());
    }
    let cells: Vec<(CellKind, Vec<usize>)> = model.mesh.quads.iter().map(|q| (CellKind::Quad, q.to_vec())).collect();
    let hex_cells: Vec<(CellKind, Vec<usize>)> = model
        .wall
        .as_ref()
        .map(|w| {
            w.hexes
                .iter()
                .map(|h| (CellKind::Hexahedron, h.nodes.to_vec()))
                .collect()
        })
        .unwrap_or_default();
    let mut entries = Vec::new();
    let mut wall_entries = Vec::new();
    let last = curve.states.len() - 1;
    for (k, x) in curve.states.iter().enumerate() {
        if k % every != 0 && k != last {
            continue;
        }
        let displacement: Vec<[f64; 3]> = x
            .iter()
            .zip(&model.mesh.nodes)
            .map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
            .collect();
        let piece = VtkPiece {
            points: x,
            cells: &cells,
            point_data: vec![("displacement".into(), Field::Vectors(displacement.clone()))],
            cell_data: membrane_fields(model, x),
        };
        let name = format!("balloon_{k:04}.vtu");
        write_vtu(&dir.join(&name), &piece)?;
        entries.push((curve.points[k].volume_ml, name));
        if !hex_cells.is_empty() {
            let piece = VtkPiece {
                points: x,
                cells: &hex_cells,
                point_data: vec![("displacement".into(), Field::Vectors(displacement))],
                cell_data: Vec::new(),
            };
            let name = format!("wall_{k:04}.vtu");
            write_vtu(&dir.join(&name), &piece)?;
            wall_entries.push((curve.points[k].volume_ml, name));
        }
    }
    write_pvd(&dir.join("balloon.pvd"), &entries)?;
    if !wall_entries.is_empty() {
        write_pvd(&dir.join("wall.pvd"), &wall_entries)?;
    }
    Ok(entries.into_iter().chain(wall_entries).map(|(_, n)| n).collect())
}

/// Wrinkling regime (majority over Gauss points) and mean thickness stretch per membrane
/// element; none when the cavity is not a membrane (a site's lumen).
fn membrane_fields(model: &Model, x: &[[f64; 3]]) -> Vec<(String, Field)> {
    if model.elements.is_empty() {
        return Vec::new();
    }
    let mut regime = Vec::with_capacity(model.elements.len());
    let mut thickness_stretch = Vec::with_capacity(model.elements.len());
    for e in &model.elements {
        let strains = e.gauss_strains(&e.nodes.map(|n| x[n]));
        let codes: Vec<f64> = strains.iter().map(|c| regime_code(model.law.regime(*c))).collect();
        let majority = [0.0, 1.0, 2.0]
            .into_iter()
            .max_by_key(|v| codes.iter().filter(|c| *c == v).count())
            .unwrap_or(0.0);
        regime.push(majority);
        thickness_stretch.push(strains.iter().map(|c| model.law.thickness_stretch(*c)).sum::<f64>() / 4.0);
    }
    vec![
        ("wrinkling_regime".into(), Field::Scalars(regime)),
        ("thickness_stretch".into(), Field::Scalars(thickness_stretch)),
    ]
}
