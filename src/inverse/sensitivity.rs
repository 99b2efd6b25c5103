//! Sensitivities of pressure and diameter at every converged curve point with respect to
//! parameters addressed by path, from the factored KKT system of the final state.
//!
//! At an equilibrium r(x, p; θ) = ∇Π − p∇V = 0, V(x) = V̄(θ), differentiating gives
//!   K̃ dx − ∇V dp = −∂r/∂θ,   ∇Vᵀ dx = dV̄/dθ,
//! solved with one Cholesky factor of K̃ (the solver's, fixed floor shift) and two solves:
//! b = K̃⁻¹∇V (shared by all parameters) and a = −K̃⁻¹ ∂r/∂θ, then
//!   dp/dθ = (dV̄/dθ − ∇Vᵀa)/(∇Vᵀb),  dx/dθ = a + (dp/dθ) b.
//! The same factor gives dp/dV = 1/(∇Vᵀb) and dx/dV = b/(∇Vᵀb) (for Hermite
//! interpolation between solved volumes). ∂r/∂θ is the partial derivative at fixed
//! (x, p): by central differences of the assembled residual in θ (step 1e-6 relative,
//! truncation ~1e-12 relative; exact for the thickness, on which r is linear). A parameter
//! at the lower end of its valid range (a support k = 0, stiffening β = 0) takes the
//! forward difference (r(θ + h) − r(θ))/h instead: exact for those, on which r is linear.
//! `inflation.v0_ml` only moves the target: V̄ = V_ref + (V_recorded − V0), so
//! dV̄/dV0 = −1 ml and ∂r/∂θ = 0. The diameter derivative follows the current extreme
//! points of the section (`observe::extreme`). At the start point (p = 0, slack) all
//! sensitivities are reported as zero.
//!
//! With balloon–wall contact, the closed contacts of the converged point are held as
//! equality constraints g = 0 (the converged augmented-Lagrangian state has g ≈ 0 on
//! them whatever θ does): K̃ gains the constraint rows as a stiff penalty
//! (`Newton::factor_at_with_contact`), valid while the active set does not change
//! (strict complementarity); nodes with small forces are counted in `weakly_active`.
//!
//! Where K̃ is indefinite (a tube past its pressure-control limit point: the bordered
//! system is still regular under volume control; a balloon free to turn in a tube) the
//! Cholesky factor needs a shift larger than the floor; the solves with K̃ are then MINRES
//! iterations preconditioned by that shifted factor (`minres`), so the sensitivities stay
//! exact.

use super::minres::minres;
use crate::assembly::{Assembler, ContactTerm};
use crate::model::Model;
use crate::observe::extreme::{diameter_derivatives, extreme_points};
use crate::observe::section::{mesh_size, SECTION_REL_TOL};
use crate::problem::{Problem, ProblemError};
use crate::solve::implicit::{state_from_positions, Newton};
use crate::solve::linear::LowerPattern;
use crate::solve::ordering::OrderingChoice;
use crate::solve::Curve;
use crate::units::{mmhg_to_mpa, mpa_to_mmhg, MM3_PER_ML};

/// Derivatives of one parameter at each curve point.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSensitivity {
    pub path: String,
    /// ∂p/∂θ, mmHg per unit of θ.
    pub pressure_mmhg: Vec<f64>,
    /// ∂d/∂θ (mean diameter), mm per unit of θ.
    pub diameter_mm: Vec<f64>,
    /// ∂d_AP/∂θ and ∂d_LAT/∂θ, the two views whose mean `diameter_mm` is.
    pub diameter_ap_mm: Vec<f64>,
    pub diameter_lat_mm: Vec<f64>,
}

/// Sensitivities of a curve.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSensitivities {
    pub params: Vec<ParamSensitivity>,
    /// dp/dV along the curve, mmHg per ml.
    pub dp_dv: Vec<f64>,
    /// dd/dV along the curve, mm per ml.
    pub dd_dv: Vec<f64>,
    /// d(d_AP)/dV and d(d_LAT)/dV, mm per ml.
    pub dd_ap_dv: Vec<f64>,
    pub dd_lat_dv: Vec<f64>,
    /// Balloon nodes in contact with less than `WEAK_CONTACT` of the largest nodal force,
    /// per point: where these are many, the active set may change within a small
    /// parameter change and the derivative is one-sided.
    pub weakly_active: Vec<usize>,
}

/// Contacts below this fraction of the largest nodal force count as weakly active.
pub const WEAK_CONTACT: f64 = 1e-3;

#[derive(Debug, thiserror::Error)]
pub enum SensitivityError {
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error("parameter `{path}` changes the mesh; sensitivities need the same reference geometry")]
    ChangesMesh { path: String },
    #[error("parameter `{path}` is not a number")]
    NotNumeric { path: String },
    #[error("the tangent is not positive definite at curve point {point}")]
    Indefinite { point: usize },
    #[error("building the perturbed model for `{path}`: {message}")]
    Model { path: String, message: String },
    #[error("site.contact.sticking = {sticking}: the curve depends on the path through the sticking springs, and exact sensitivities of such a curve are not built; set it to 0 for identification and diagnosis")]
    PathDependent { sticking: f64 },
}

const V0_PATH: &str = "inflation.v0_ml";

/// A parameter's perturbed models for the central difference of the residual.
struct Perturbed {
    /// The difference's denominator: 2h central, h forward.
    step: f64,
    models: Option<(Model, Model, Assembler, Assembler)>,
}

fn perturbed(problem: &Problem, base: &Model, path: &str) -> Result<Perturbed, SensitivityError> {
    if path == V0_PATH {
        return Ok(Perturbed {
            step: 1.0,
            models: None,
        });
    }
    let entry = problem.params().into_iter().find(|e| e.path == path);
    let value: f64 = match entry {
        Some(e) => e
            .value
            .parse()
            .map_err(|_| SensitivityError::NotNumeric { path: path.into() })?,
        None => {
            // Let the override report the unknown path with the valid ones.
            problem.with_overrides(&[format!("{path}=0")], "problem")?;
            return Err(SensitivityError::NotNumeric { path: path.into() });
        }
    };
    let step = 1e-6 * value.abs().max(1e-3);
    let build = |v: f64| -> Result<Model, SensitivityError> {
        let p = problem.with_overrides(&[format!("{path}={v:e}")], "problem")?;
        Model::from_problem(&p).map_err(|e| SensitivityError::Model {
            path: path.into(),
            message: e.to_string(),
        })
    };
    // Below the valid range (θ − h rejected as input): forward difference from θ.
    let (plus, (minus, span)) = (
        build(value + step)?,
        match build(value - step) {
            Ok(m) => (m, 2.0 * step),
            Err(SensitivityError::Problem(_)) => (build(value)?, step),
            Err(e) => return Err(e),
        },
    );
    if plus.mesh.nodes != base.mesh.nodes || minus.mesh.nodes != base.mesh.nodes {
        return Err(SensitivityError::ChangesMesh { path: path.into() });
    }
    let (mut ap, mut am) = (Assembler::new(&plus), Assembler::new(&minus));
    // assembled at converged states of the curve, far apart: relaxed modes make each
    // residual the exact reduced gradient at that state
    ap.set_relax_modes(true);
    am.set_relax_modes(true);
    Ok(Perturbed {
        step: span,
        models: Some((plus, minus, ap, am)),
    })
}

/// Residual derivative ∂r/∂θ at fixed positions and pressure (free dofs).
fn residual_derivative(p: &mut Perturbed, x: &[[f64; 3]], pressure: f64) -> Result<Vec<f64>, SensitivityError> {
    let (plus, minus, ap, am) = p.models.as_mut().expect("not the V0 parameter");
    let mut out_p = ap.new_output();
    let mut out_m = am.new_output();
    let inverted = |e: crate::assembly::AssemblyError| SensitivityError::Model {
        path: "-".into(),
        message: e.to_string(),
    };
    ap.assemble(plus, x, pressure, &mut out_p).map_err(inverted)?;
    am.assemble(minus, x, pressure, &mut out_m).map_err(inverted)?;
    Ok((0..out_p.grad_energy.len())
        .map(|i| {
            let rp = out_p.grad_energy[i] - pressure * out_p.grad_volume[i];
            let rm = out_m.grad_energy[i] - pressure * out_m.grad_volume[i];
            (rp - rm) / p.step
        })
        .collect())
}

fn nodal(model: &Model, free: &[f64]) -> Vec<[f64; 3]> {
    let mut out = vec![[0.0; 3]; model.mesh.nodes.len()];
    for (dof, eq) in model.dofs.equation.iter().enumerate() {
        if let Some(i) = eq {
            out[dof / 3][dof % 3] = free[*i];
        }
    }
    out
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// K̃⁻¹ rhs in place at the last factor: directly when it is K̃'s own (floor shift), else
/// by MINRES preconditioned with the shifted factor (K̃ indefinite), with `unshifted` the
/// point's K̃ (the Newton's own pattern, rebuilt with contact for each point's neighbours).
fn solve_tangent(newton: &mut Newton, unshifted: &Option<(LowerPattern, Vec<f64>)>, rhs: &mut [f64]) {
    let Some((pattern, matrix)) = unshifted else {
        newton.solve_factored(rhs);
        return;
    };
    let x = minres(
        rhs,
        &mut |v: &[f64], out: &mut [f64]| pattern.symmetric_mul(matrix, v, out),
        &mut |r: &mut [f64]| newton.solve_factored(r),
        MINRES_TOL,
        MINRES_MAX_ITER,
    );
    rhs.copy_from_slice(&x);
}

/// MINRES stops at this relative preconditioned residual (the solves' own accuracy).
const MINRES_TOL: f64 = 1e-13;
const MINRES_MAX_ITER: usize = 200;

/// Sensitivities of every point of `curve` (solved on `model`, built from `problem`).
pub fn curve_sensitivities(
    problem: &Problem,
    model: &Model,
    curve: &Curve,
    paths: &[String],
) -> Result<CurveSensitivities, SensitivityError> {
    if model.sticks() {
        return Err(SensitivityError::PathDependent {
            sticking: problem.site.as_ref().map_or(0.0, |s| s.contact.sticking),
        });
    }
    let mut params: Vec<Perturbed> = paths
        .iter()
        .map(|p| perturbed(problem, model, p))
        .collect::<Result<_, _>>()?;
    let n_points = curve.points.len();
    let mut result = CurveSensitivities {
        params: paths
            .iter()
            .map(|p| ParamSensitivity {
                path: p.clone(),
                pressure_mmhg: vec![0.0; n_points],
                diameter_mm: vec![0.0; n_points],
                diameter_ap_mm: vec![0.0; n_points],
                diameter_lat_mm: vec![0.0; n_points],
            })
            .collect(),
        dp_dv: vec![0.0; n_points],
        dd_dv: vec![0.0; n_points],
        dd_ap_dv: vec![0.0; n_points],
        dd_lat_dv: vec![0.0; n_points],
        weakly_active: vec![0; n_points],
    };
    let mut newton = Newton::with_ordering(
        model,
        problem.solver.regularisation,
        OrderingChoice::from_name(&problem.solver.ordering).unwrap_or_default(),
    );
    let tol = SECTION_REL_TOL * mesh_size(&model.mesh.nodes, &model.edges);
    for k in 1..n_points {
        let x = &curve.states[k];
        let pressure = mmhg_to_mpa(curve.points[k].pressure_mmhg);
        let state = state_from_positions(model, x, pressure);
        let factored = match curve.contact_forces.get(k) {
            Some(forces) => {
                result.weakly_active[k] = ContactTerm::weakly_active(forces, WEAK_CONTACT);
                newton.factor_at_with_contact(&state, forces)
            }
            None => newton.factor_at(&state),
        };
        let shift = factored.map_err(|_| SensitivityError::Indefinite { point: k })?;
        let unshifted = (shift > problem.solver.regularisation)
            .then(|| (newton.pattern().clone(), newton.assembled().matrix.clone()));
        let grad_v = newton.assembled().grad_volume.clone();
        let mut b = grad_v.clone();
        solve_tangent(&mut newton, &unshifted, &mut b);
        let gb = dot(&grad_v, &b);
        let extremes = extreme_points(x, &model.edges, model.section_z, tol);
        // (AP, LAT) change for a change of the free positions.
        let diameter_change = |dx_free: &[f64]| -> (f64, f64) {
            extremes.as_ref().map_or((f64::NAN, f64::NAN), |points| {
                diameter_derivatives(points, x, &nodal(model, dx_free))
            })
        };
        // Per ml of delivered volume.
        result.dp_dv[k] = mpa_to_mmhg(MM3_PER_ML / gb);
        let (ap, lat) = diameter_change(&b.iter().map(|v| v * MM3_PER_ML / gb).collect::<Vec<_>>());
        (result.dd_dv[k], result.dd_ap_dv[k], result.dd_lat_dv[k]) = (0.5 * (ap + lat), ap, lat);
        for (param, out) in params.iter_mut().zip(result.params.iter_mut()) {
            let (a, target_change) = if param.models.is_none() {
                (vec![0.0; b.len()], -MM3_PER_ML)
            } else {
                let mut a: Vec<f64> = residual_derivative(param, x, pressure)?.iter().map(|v| -v).collect();
                solve_tangent(&mut newton, &unshifted, &mut a);
                (a, 0.0)
            };
            let dp = (target_change - dot(&grad_v, &a)) / gb;
            let dx: Vec<f64> = a.iter().zip(&b).map(|(ai, bi)| ai + dp * bi).collect();
            out.pressure_mmhg[k] = mpa_to_mmhg(dp);
            let (ap, lat) = diameter_change(&dx);
            (out.diameter_mm[k], out.diameter_ap_mm[k], out.diameter_lat_mm[k]) = (0.5 * (ap + lat), ap, lat);
        }
    }
    Ok(result)
}
