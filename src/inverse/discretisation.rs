//! The fit mesh's discretisation error as a model error in the intervals.
//!
//! At the optimum θ̂ the model is solved once more on a control mesh refined by r
//! (`CONTROL_RATIO` = 1.5, or `FALLBACK_RATIO` = 4/3 when that mesh does not solve). For
//! a method of order q, the fit mesh's error at each recorded sample is estimated by
//! Richardson as
//!   e = (y_h − y_c) r^q/(r^q − 1),
//! (q = 2 for the membrane, measured 2.05 in pressure; q = 1.44 for the hex8 tube, its
//! measured order in ΔV: notes/verification.md). Weighted like the residuals,
//! e_w = e/σ = (r_h − r_c) r^q/(r^q − 1) (same recording, so the data cancel).
//! Fitting the data with a model that is off by e shifts the estimate, to first order, by
//!   b = −(JᵀJ)⁻¹ Jᵀ e_w        (in φ: log θ, V0 additive),
//! the bias of θ̂ (reported as `discretisation_bias`). The intervals take it as a model
//! error whose standard uncertainty is the estimate itself (a GUM type-B term, fully
//! correlated across samples): C_m = b bᵀ, added to the noise covariance. The 1.96 that
//! multiplies √C_m then plays the role of the safety factor of a grid-convergence index
//! (1.25–3), which the Richardson estimate needs on pre-asymptotic meshes. Why a
//! variance and not a bias bound (or a bias correction): notes/decisions.md.
//!
//! The control also has r times as many volume increments when that solves (the Hermite
//! interpolation between solved volumes is the curve's other discretisation), except with
//! `site.contact.sticking`, whose springs re-anchor per increment: there the increments
//! are part of the model and the control keeps the fit's.
//! Control meshes exist for the free balloon (n_around and element length refined), for
//! the generated tube with the lumen as the cavity (n_around, n_along, n_radial), and for
//! a balloon inside the generated tube (both refined, q the wall's 1.44), and for the RVOT
//! phantom, lumen-filled or with the balloon (n_around, n_along, wall_layers, as the tube;
//! the hex wall's order assumed the tube's); imported sites are not refined.

use super::identify::{EvaluationRecord, Evaluator, IdentifyError, Optimum};
use crate::problem::{Cavity, Problem};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Control mesh: elements this much shorter than the fit mesh's.
pub const CONTROL_RATIO: f64 = 1.5;
/// The control's refinement when the first control mesh does not solve.
pub const FALLBACK_RATIO: f64 = 4.0 / 3.0;
/// Convergence order of the membrane balloon (pressure 2.05, notes/verification.md).
pub const MEMBRANE_ORDER: f64 = 2.0;
/// Convergence order of the hex8 tube (ΔV 1.44, notes/tube.md); the lower order gives
/// the larger (safer) Richardson factor.
pub const TUBE_ORDER: f64 = 1.44;

#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error("no control mesh for this problem: {0}")]
    Unsupported(&'static str),
    #[error("the control mesh ({mesh}) did not solve: {source}")]
    Solve {
        mesh: String,
        #[source]
        source: Box<IdentifyError>,
    },
    #[error("the control covers {control} residuals, the fit {fit}: the volume ranges differ")]
    Mismatch { control: usize, fit: usize },
}

/// The fit mesh's estimated discretisation error and what it does to the estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelError {
    /// The control mesh, e.g. "balloon 72 around, element 1.38 mm".
    pub control_mesh: String,
    pub ratio: f64,
    pub order: f64,
    /// RMS of the estimated error over σ, pressure and diameter samples.
    pub rms_pressure_sigma: f64,
    pub rms_diameter_sigma: f64,
    pub forward_solves: usize,
    /// b (φ), the first-order shift of the estimate.
    #[serde(skip)]
    pub bias_phi: Vec<f64>,
    /// C_m = b bᵀ (φ).
    #[serde(skip)]
    pub cov_phi: DMatrix<f64>,
}

/// n·ratio rounded to a multiple of `multiple`, and at least one more element.
fn refined(n: usize, ratio: f64, multiple: usize) -> usize {
    let scaled = multiple * (n as f64 * ratio / multiple as f64).round() as usize;
    scaled.max(n + 1).next_multiple_of(multiple)
}

/// The problem on a mesh refined by `ratio`, its convergence order and a description.
pub fn control_problem(problem: &Problem, ratio: f64) -> Result<(Problem, f64, String), ControlError> {
    let mut p = problem.clone();
    let balloon_mesh = |p: &mut Problem| {
        // n_around kept even (the mesh generator's symmetry).
        p.balloon.n_around = refined(p.balloon.n_around, ratio, 2);
        p.balloon.element_length /= ratio;
        format!(
            "balloon {} around, element {:.3} mm",
            p.balloon.n_around, p.balloon.element_length
        )
    };
    let Some(site) = &mut p.site else {
        let mesh = balloon_mesh(&mut p);
        return Ok((p, MEMBRANE_ORDER, mesh));
    };
    if !site.mesh_file.is_empty() || !site.surface_file.is_empty() {
        return Err(ControlError::Unsupported(
            "only generated sites (tube, RVOT phantom) are refined",
        ));
    }
    // n_around a multiple of 4, so that nodes stay on the AP and LAT axes.
    let wall_mesh = if let Some(rvot) = &mut site.rvot {
        rvot.n_around = refined(rvot.n_around, ratio, 4);
        rvot.n_along = refined(rvot.n_along, ratio, 1);
        site.wall_layers = refined(site.wall_layers, ratio, 1);
        format!("phantom {} × {} × {}", rvot.n_around, rvot.n_along, site.wall_layers)
    } else {
        let t = &mut site.tube;
        t.n_around = refined(t.n_around, ratio, 4);
        t.n_along = refined(t.n_along, ratio, 1);
        t.n_radial = refined(t.n_radial, ratio, 1);
        format!("tube {} × {} × {}", t.n_around, t.n_along, t.n_radial)
    };
    match problem.inflation.cavity {
        Cavity::Lumen => Ok((p, TUBE_ORDER, wall_mesh)),
        // Both meshes refined by the same ratio; the wall's lower order bounds the pair's.
        Cavity::Balloon => {
            let mesh = format!("{}, {wall_mesh}", balloon_mesh(&mut p));
            Ok((p, TUBE_ORDER.min(MEMBRANE_ORDER), mesh))
        }
    }
}

/// The (ratio, increments) pairs a control tries in turn: each ratio with r times the
/// fit's increments, then with the fit's. With sticking the springs re-anchor at every
/// increment, so the increments are part of the model, not of its discretisation: only
/// the fit's (r times as many would count the sticking's path dependence as mesh error).
fn control_attempts(ratios: &[f64], increments: usize, sticks: bool) -> Vec<(f64, usize)> {
    ratios
        .iter()
        .flat_map(|&r| {
            let more = (increments as f64 * r).ceil() as usize;
            if sticks {
                vec![(r, increments)]
            } else {
                vec![(r, more), (r, increments)]
            }
        })
        .collect()
}

/// Weighted residuals of the control at θ̂, with its ratio, order and mesh. The control
/// first has r times the increments too (the Hermite interpolation between solved
/// volumes is part of the curve's discretisation; it is O(h⁴), so the order-q factor
/// overestimates it); when that does not solve (the slack start stalls on some
/// mesh/increment pairs, notes/status.md), the fit's increments, then the fallback ratio
/// (only the given ratio when the caller names one); with sticking, the fit's increments
/// only (`control_attempts`).
fn control_residuals(
    ev: &mut Evaluator,
    theta: &[f64],
    ratio: Option<f64>,
) -> Result<(Vec<f64>, f64, f64, String), ControlError> {
    let mut last = None;
    let increments = ev.problem.inflation.increments;
    let ratios = match ratio {
        Some(r) => vec![r],
        None => vec![CONTROL_RATIO, FALLBACK_RATIO],
    };
    let sticks = ev.problem.site.as_ref().is_some_and(|s| s.contact.sticking > 0.0);
    for (ratio, steps) in control_attempts(&ratios, increments, sticks) {
        let (mut control, order, mesh) = control_problem(ev.problem, ratio)?;
        control.inflation.increments = steps;
        let mesh = format!("{mesh}, {steps} increments");
        let mut c = Evaluator::new(&control, ev.recording, ev.paths.clone(), Some(ev.noise()));
        let result = c.evaluate(theta, false);
        ev.forward_solves += c.forward_solves;
        ev.history.extend(c.history.into_iter().map(|r| EvaluationRecord {
            stage: format!("control ({mesh})"),
            ..r
        }));
        match result {
            Ok(e) => return Ok((e.comparison.residuals, ratio, order, mesh)),
            Err(source) => {
                last = Some(ControlError::Solve {
                    mesh,
                    source: Box::new(source),
                })
            }
        }
    }
    Err(last.expect("a control was tried"))
}

/// The fit mesh's model error at the optimum (one or two forward solves on a finer mesh).
pub(crate) fn model_error(ev: &mut Evaluator, opt: &Optimum, ratio: Option<f64>) -> Result<ModelError, ControlError> {
    if ratio.is_some_and(|r| !(r.is_finite() && r > 1.0)) {
        return Err(ControlError::Unsupported("a control ratio must be a number above 1"));
    }
    let before = ev.forward_solves;
    let (fine, ratio, order, control_mesh) = control_residuals(ev, &opt.best.theta, ratio)?;
    let coarse = &opt.best.comparison.residuals;
    if fine.len() != coarse.len() {
        return Err(ControlError::Mismatch {
            control: fine.len(),
            fit: coarse.len(),
        });
    }
    let rq = ratio.powf(order);
    let e_w = DVector::from_iterator(
        coarse.len(),
        coarse.iter().zip(&fine).map(|(h, c)| (h - c) * rq / (rq - 1.0)),
    );
    let bias = bias_phi(&opt.jacobian, &e_w);
    let n_p = ev.recording.samples.len().min(e_w.len());
    let rms = |r: &[f64]| (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt();
    Ok(ModelError {
        control_mesh,
        ratio,
        order,
        rms_pressure_sigma: rms(&e_w.as_slice()[..n_p]),
        rms_diameter_sigma: rms(&e_w.as_slice()[n_p..]),
        forward_solves: ev.forward_solves - before,
        cov_phi: &bias * bias.transpose(),
        bias_phi: bias.iter().copied().collect(),
    })
}

/// b = −(JᵀJ)⁻¹ Jᵀ e_w: the least-squares shift that a model error e_w causes (NaN when
/// JᵀJ is singular).
pub fn bias_phi(j: &DMatrix<f64>, e_w: &DVector<f64>) -> DVector<f64> {
    let jtj = j.transpose() * j;
    match jtj.cholesky() {
        Some(c) => -c.solve(&(j.transpose() * e_w)),
        None => DVector::from_element(j.ncols(), f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frictionless: 8 increments at 1.5 become 12, then the fit's 8, then 11 and 8 at 4/3;
    /// with sticking only the fit's 8 at each ratio.
    #[test]
    fn control_keeps_the_fits_increments_with_sticking() {
        let ratios = [CONTROL_RATIO, FALLBACK_RATIO];
        assert_eq!(
            control_attempts(&ratios, 8, false),
            vec![(1.5, 12), (1.5, 8), (FALLBACK_RATIO, 11), (FALLBACK_RATIO, 8)]
        );
        assert_eq!(control_attempts(&ratios, 8, true), vec![(1.5, 8), (FALLBACK_RATIO, 8)]);
    }

    #[test]
    fn bias_is_zero_without_mesh_difference_and_linear_in_it() {
        // Two parameters, five residuals: J of full rank.
        let j = DMatrix::from_row_slice(5, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0, 1.0, 4.0]);
        let zero = bias_phi(&j, &DVector::zeros(5));
        assert!(zero.iter().all(|b| *b == 0.0));
        // An error in the column space of J is absorbed exactly: e = J·(0.2, −0.1)
        // gives b = −(0.2, −0.1); doubling e doubles b (rounding only: 1e-14).
        let e = &j * DVector::from_vec(vec![0.2, -0.1]);
        let b = bias_phi(&j, &e);
        assert!((b[0] + 0.2).abs() < 1e-14 && (b[1] - 0.1).abs() < 1e-14, "{b}");
        let b2 = bias_phi(&j, &(&e * 2.0));
        assert!((&b2 - &b * 2.0).amax() < 1e-14);
        // An error orthogonal to J moves nothing.
        let ortho = DVector::from_vec(vec![1.0, -2.0, 1.0, 0.0, 0.0]);
        assert!(bias_phi(&j, &ortho).amax() < 1e-14);
    }

    #[test]
    fn control_meshes_refine_the_balloon_the_tube_and_both_and_refuse_the_rest() {
        let free = Problem::from_toml(
            include_str!("../../problems/ptsx405_free.toml"),
            "ptsx405_free.toml",
            &[],
        )
        .unwrap();
        let (c, order, _) = control_problem(&free, CONTROL_RATIO).unwrap();
        assert_eq!(c.balloon.n_around, 96);
        assert!((c.balloon.element_length * 1.5 - free.balloon.element_length).abs() < 1e-12);
        assert_eq!(order, MEMBRANE_ORDER);
        let tube = Problem::from_toml(
            include_str!("../../problems/tube_compliance.toml"),
            "tube_compliance.toml",
            &[],
        )
        .unwrap();
        let (c, order, _) = control_problem(&tube, CONTROL_RATIO).unwrap();
        let t = &c.site.as_ref().unwrap().tube;
        assert_eq!((t.n_around, t.n_along, t.n_radial), (72, 45, 3));
        assert_eq!(order, TUBE_ORDER);
        let mut imported = tube.clone();
        imported.site.as_mut().unwrap().surface_file = "lumen.stl".into();
        assert!(matches!(
            control_problem(&imported, CONTROL_RATIO),
            Err(ControlError::Unsupported(_))
        ));
        let in_tube = Problem::from_toml(
            include_str!("../../problems/ptsx405_tube28.toml"),
            "ptsx405_tube28.toml",
            &[],
        )
        .unwrap();
        let (c, order, mesh) = control_problem(&in_tube, CONTROL_RATIO).unwrap();
        let t = &c.site.as_ref().unwrap().tube;
        assert_eq!((c.balloon.n_around, t.n_around, t.n_along, t.n_radial), (96, 96, 68, 3));
        assert!((c.balloon.element_length * 1.5 - in_tube.balloon.element_length).abs() < 1e-12);
        assert_eq!(order, TUBE_ORDER);
        assert!(
            mesh.contains("balloon 96 around") && mesh.contains("tube 96 × 68 × 3"),
            "{mesh}"
        );
        // The coarse test-3 mesh at r = 1.25: one hex layer becomes two (at least one more
        // element), 32 around becomes 40 for both (even, and a multiple of 4 for the tube).
        let coarse = in_tube
            .with_overrides(
                &[
                    "balloon.n_around=32".into(),
                    "site.tube.n_around=32".into(),
                    "site.tube.n_along=30".into(),
                    "site.tube.n_radial=1".into(),
                ],
                "coarse",
            )
            .unwrap();
        let (c, _, _) = control_problem(&coarse, 1.25).unwrap();
        let t = &c.site.as_ref().unwrap().tube;
        assert_eq!((c.balloon.n_around, t.n_around, t.n_along, t.n_radial), (40, 40, 38, 2));
    }

    /// The phantom with the balloon (study test 4) on session 15's coarse fit mesh: the
    /// balloon and the phantom refined together, n_around of the phantom a multiple of 4
    /// (nodes on the AP and LAT axes), one hex layer becoming two; the default at 1.5;
    /// the same phantom with an imported mesh is refused.
    #[test]
    fn control_mesh_refines_the_phantom_and_its_balloon() {
        let coarse = Problem::from_toml(
            include_str!("../../problems/rvot_balloon.toml"),
            "rvot_balloon.toml",
            &[
                "balloon.n_around=32".into(),
                "balloon.element_length=3".into(),
                "site.rvot.n_around=32".into(),
                "site.rvot.n_along=35".into(),
                "site.wall_layers=1".into(),
            ],
        )
        .unwrap();
        let counts = |c: &Problem| {
            let site = c.site.as_ref().unwrap();
            let r = site.rvot.as_ref().unwrap();
            (c.balloon.n_around, r.n_around, r.n_along, site.wall_layers)
        };
        let (c, order, mesh) = control_problem(&coarse, CONTROL_RATIO).unwrap();
        assert_eq!(counts(&c), (48, 48, 53, 2));
        assert!((c.balloon.element_length - 2.0).abs() < 1e-12);
        assert_eq!(order, TUBE_ORDER);
        assert!(
            mesh.contains("balloon 48 around") && mesh.contains("phantom 48 × 53 × 2"),
            "{mesh}"
        );
        let (c, _, _) = control_problem(&coarse, FALLBACK_RATIO).unwrap();
        assert_eq!(counts(&c), (42, 44, 47, 2));
        let mut imported = coarse.clone();
        imported.site.as_mut().unwrap().mesh_file = "wall.msh".into();
        assert!(matches!(
            control_problem(&imported, CONTROL_RATIO),
            Err(ControlError::Unsupported(_))
        ));
    }
}
