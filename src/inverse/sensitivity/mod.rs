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
//! points of each section, the main one and any further ones (`observe::extreme`). At
//! a start point at p = 0 the parameters' sensitivities are zero (the reference, at p = 0
//! whatever θ); its dp/dV and dd/dV are taken where K̃ is positive definite there without a
//! shift (a stress-free wall) and are zero at a slack start (`start_slopes`). A first
//! point seated at fixed pressure has the slopes of the volume-controlled path that
//! leaves it (the Hermite interpolant's first interval).
//!
//! With balloon–wall contact, the closed contacts of the converged point are held as
//! equality constraints g = 0 (the converged augmented-Lagrangian state has g ≈ 0 on
//! them whatever θ does): K̃ gains the constraint rows as a stiff penalty
//! (`Newton::factor_at_with_contact`), valid while the active set does not change
//! (strict complementarity); nodes with small forces are counted in `weakly_active`.
//!
//! With `site.contact.sticking` the curve depends on the path: each state was solved with
//! springs anchored at the state before, and the sensitivities are a chain over every
//! anchoring state (`chain`), the fixed-pressure states among them (seating, doublings)
//! with dp = 0. Without sticking the chain still carries the seated state, whose volume
//! V_first every later target counts from.
//!
//! Where K̃ is indefinite (a tube past its pressure-control limit point: the bordered
//! system is still regular under volume control; a balloon free to turn in a tube) the
//! Cholesky factor needs a shift larger than the floor; the solves with K̃ are then MINRES
//! iterations preconditioned by that shifted factor (`minres`), so the sensitivities stay
//! exact.

mod chain;
mod perturbed;

use super::minres::minres;
use crate::assembly::ContactTerm;
use crate::model::Model;
use crate::observe::extreme::{diameter_derivatives, extreme_points, SectionPoint};
use crate::observe::section::{mesh_size, SECTION_REL_TOL};
use crate::problem::{Problem, ProblemError};
use crate::solve::implicit::{state_from_positions, Newton};
use crate::solve::linear::LowerPattern;
use crate::solve::ordering::OrderingChoice;
use crate::solve::Curve;
use crate::units::{mpa_to_mmhg, MM3_PER_ML};
use chain::{add_spring_terms, chain_states, ChainState};
use perturbed::{perturbed, Perturbed};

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
    /// Per further section (`Model::extra_section_z`): ∂d_AP/∂θ and ∂d_LAT/∂θ.
    pub extra_sections: Vec<[Vec<f64>; 2]>,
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
    /// Per further section: d(d_AP)/dV and d(d_LAT)/dV, mm per ml.
    pub dd_extra_dv: Vec<[Vec<f64>; 2]>,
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
    #[error("parameter `{path}` moves the diameter section; it is a choice of the measurement, not a parameter with a derivative")]
    MovesSection { path: String },
    #[error("parameter `{path}` is not a number")]
    NotNumeric { path: String },
    #[error("the tangent is not positive definite at curve point {point}")]
    Indefinite { point: usize },
    #[error("building the perturbed model for `{path}`: {message}")]
    Model { path: String, message: String },
    #[error("the model sticks (site.contact.sticking > 0), and curve point {point} is not on the curve's sticking path: its sensitivities depend on the path, so the curve must come from the implicit solver of this model")]
    PathMissing { point: usize },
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
    let mut params: Vec<Perturbed> = paths
        .iter()
        .map(|p| perturbed(problem, model, p))
        .collect::<Result<_, _>>()?;
    let states = chain_states(model, curve)?;
    let mut result = CurveSensitivities::zero(paths, curve.points.len(), model.extra_section_z.len());
    let mut newton = Newton::with_ordering(
        model,
        problem.solver.regularisation,
        OrderingChoice::from_name(&problem.solver.ordering).unwrap_or_default(),
    );
    let tol = SECTION_REL_TOL * mesh_size(&model.mesh.nodes, &model.edges);
    start_slopes(&mut newton, problem, model, curve, tol, &mut result);
    let mut chains = vec![ParamChain::new(model.dofs.n_free); params.len()];
    for (j, s) in states.iter().enumerate() {
        let normal_changes = normal_changes(&mut newton, model, j.checked_sub(1).map(|i| &states[i]), s, &chains);
        let factor = StateFactor::new(&mut newton, problem, model, s, j)?;
        // Only a curve point reads its sections.
        let sections = Sections::at(model, s.x, s.point.map(|_| tol));
        if let (Some(k), true) = (s.point, s.volume_controlled) {
            if let Some(forces) = s.forces {
                result.weakly_active[k] = ContactTerm::weakly_active(forces, WEAK_CONTACT);
            }
        }
        // The seated first point was solved at fixed pressure, but the curve leaves it
        // under volume control: its slopes are those of the volume-controlled path.
        if let Some(k) = s.point.filter(|&k| s.volume_controlled || k == 0) {
            result.write_slopes(k, &factor, &sections);
        }
        for ((param, chain), (out, dn)) in params
            .iter_mut()
            .zip(chains.iter_mut())
            .zip(result.params.iter_mut().zip(&normal_changes))
        {
            let dp = chain.step(&mut newton, &factor, param, s, dn)?;
            if let Some(k) = s.point {
                out.pressure_mmhg[k] = mpa_to_mmhg(dp);
                let changes = sections.change(&chain.previous);
                let (ap, lat) = changes[0];
                (out.diameter_mm[k], out.diameter_ap_mm[k], out.diameter_lat_mm[k]) = (0.5 * (ap + lat), ap, lat);
                for (section, &(ap, lat)) in out.extra_sections.iter_mut().zip(&changes[1..]) {
                    (section[0][k], section[1][k]) = (ap, lat);
                }
            }
        }
    }
    Ok(result)
}

/// dp/dV and dd/dV at a start point at zero pressure (every parameter's derivative there
/// stays zero: the start is the reference, at p = 0 whatever θ), the slopes of the Hermite
/// interpolant's first interval. Taken only where the start's K̃ is positive definite at
/// the floor shift (a stress-free wall, the lumen's cavity); a slack start (a folded or
/// relaxed balloon, K̃ singular but for its stabiliser) keeps slope zero, the limit of
/// dp/dV = 1/(∇Vᵀ K̃⁻¹ ∇V) as K̃ loses its stiffness along ∇V.
fn start_slopes(
    newton: &mut Newton,
    problem: &Problem,
    model: &Model,
    curve: &Curve,
    tol: f64,
    result: &mut CurveSensitivities,
) {
    if model.sticks() || curve.points.first().is_none_or(|p| p.pressure_mmhg != 0.0) {
        return;
    }
    let start = ChainState {
        point: Some(0),
        volume_controlled: true,
        x: &curve.states[0],
        pressure: 0.0,
        forces: None,
        springs: &[],
    };
    let factor = StateFactor::new(newton, problem, model, &start, 0);
    // A slack start's shift says nothing of the first point's K̃.
    newton.forget_opening_shift();
    let Ok(factor) = factor else {
        return;
    };
    if factor.unshifted.is_some() || factor.gb <= 0.0 {
        return;
    }
    result.write_slopes(0, &factor, &Sections::at(model, start.x, Some(tol)));
}

/// The extreme points of every diameter section at positions `x`, the main one then the
/// further ones (`Model::extra_section_z`); none where no tolerance is given (a state
/// that is not a curve point).
struct Sections<'a> {
    model: &'a Model,
    x: &'a [[f64; 3]],
    extremes: Vec<Option<[SectionPoint; 4]>>,
}

impl<'a> Sections<'a> {
    fn at(model: &'a Model, x: &'a [[f64; 3]], tol: Option<f64>) -> Sections<'a> {
        let extremes = std::iter::once(model.section_z)
            .chain(model.extra_section_z.iter().copied())
            .map(|z| tol.and_then(|tol| extreme_points(x, &model.edges, z, tol)))
            .collect();
        Sections { model, x, extremes }
    }

    /// (AP, LAT) change of each section for a change `dx_free` of the free positions.
    fn change(&self, dx_free: &[f64]) -> Vec<(f64, f64)> {
        let dx = nodal(self.model, dx_free);
        (self.extremes.iter())
            .map(|e| {
                e.as_ref()
                    .map_or((f64::NAN, f64::NAN), |points| diameter_derivatives(points, self.x, &dx))
            })
            .collect()
    }
}

/// One state's factor of K̃ (springs and held contacts included) and b = K̃⁻¹∇V.
struct StateFactor {
    /// K̃ itself when the factor needed a shift above the floor (solves by MINRES).
    unshifted: Option<(LowerPattern, Vec<f64>)>,
    grad_v: Vec<f64>,
    b: Vec<f64>,
    gb: f64,
}

impl StateFactor {
    fn new(
        newton: &mut Newton,
        problem: &Problem,
        model: &Model,
        s: &ChainState,
        j: usize,
    ) -> Result<StateFactor, SensitivityError> {
        let state = state_from_positions(model, s.x, s.pressure);
        newton.set_sticking(s.springs.to_vec());
        let factored = match s.forces {
            Some(forces) => newton.factor_at_with_contact(&state, forces),
            None => newton.factor_at(&state),
        };
        let shift = factored.map_err(|_| SensitivityError::Indefinite {
            point: s.point.unwrap_or(j),
        })?;
        let unshifted = (shift > problem.solver.regularisation)
            .then(|| (newton.pattern().clone(), newton.assembled().matrix.clone()));
        let grad_v = newton.assembled().grad_volume.clone();
        let mut b = grad_v.clone();
        solve_tangent(newton, &unshifted, &mut b);
        let gb = dot(&grad_v, &b);
        Ok(StateFactor {
            unshifted,
            grad_v,
            b,
            gb,
        })
    }
}

/// What one parameter carries along the chain: dx of the last state (the anchors' motion
/// of the next) and dV_first/dθ (the seated volume that every later target counts from).
#[derive(Clone)]
struct ParamChain {
    previous: Vec<f64>,
    first_volume_change: f64,
}

impl ParamChain {
    fn new(n_free: usize) -> ParamChain {
        ParamChain {
            previous: vec![0.0; n_free],
            first_volume_change: 0.0,
        }
    }

    /// dx and dp at state `s` (chain.rs's equation), dx kept as `previous`; returns dp.
    fn step(
        &mut self,
        newton: &mut Newton,
        factor: &StateFactor,
        param: &mut Perturbed,
        s: &ChainState,
        normal_change: &[Option<[f64; 3]>],
    ) -> Result<f64, SensitivityError> {
        let mut a = if param.is_v0() {
            vec![0.0; factor.b.len()]
        } else {
            param.residual_derivative(s.x, s.pressure)?.iter().map(|v| -v).collect()
        };
        let rate = |slave| param.sticking_rate(slave);
        add_spring_terms(s.springs, s.x, &self.previous, rate, normal_change, &mut a);
        solve_tangent(newton, &factor.unshifted, &mut a);
        let dp = if s.volume_controlled {
            let target_change = self.first_volume_change - if param.is_v0() { MM3_PER_ML } else { 0.0 };
            (target_change - dot(&factor.grad_v, &a)) / factor.gb
        } else {
            0.0
        };
        self.previous = a.iter().zip(&factor.b).map(|(ai, bi)| ai + dp * bi).collect();
        if s.point == Some(0) && !s.volume_controlled {
            self.first_volume_change = dot(&factor.grad_v, &self.previous);
        }
        Ok(dp)
    }
}

/// Per parameter, the change of the normals of the springs that `s` was solved with,
/// taken at the state `before` that anchored them along that parameter's dx there.
fn normal_changes(
    newton: &mut Newton,
    model: &Model,
    before: Option<&ChainState>,
    s: &ChainState,
    chains: &[ParamChain],
) -> Vec<Vec<Option<[f64; 3]>>> {
    match before {
        Some(before) if !s.springs.is_empty() => {
            let at = state_from_positions(model, before.x, before.pressure);
            let forces = before.forces.unwrap_or_default();
            chains
                .iter()
                .map(|c| newton.normal_derivatives(&at, forces, &c.previous))
                .collect()
        }
        _ => vec![Vec::new(); chains.len()],
    }
}

impl CurveSensitivities {
    /// dp/dV and dd/dV (per ml of delivered volume) at point `k` from its factor, the
    /// diameters read on the point's `sections`.
    fn write_slopes(&mut self, k: usize, factor: &StateFactor, sections: &Sections) {
        self.dp_dv[k] = mpa_to_mmhg(MM3_PER_ML / factor.gb);
        let per_ml: Vec<f64> = factor.b.iter().map(|v| v * MM3_PER_ML / factor.gb).collect();
        let changes = sections.change(&per_ml);
        let (ap, lat) = changes[0];
        (self.dd_dv[k], self.dd_ap_dv[k], self.dd_lat_dv[k]) = (0.5 * (ap + lat), ap, lat);
        for (out, &(ap, lat)) in self.dd_extra_dv.iter_mut().zip(&changes[1..]) {
            (out[0][k], out[1][k]) = (ap, lat);
        }
    }

    fn zero(paths: &[String], n_points: usize, n_extra: usize) -> CurveSensitivities {
        let extra = || vec![[vec![0.0; n_points], vec![0.0; n_points]]; n_extra];
        CurveSensitivities {
            params: paths
                .iter()
                .map(|p| ParamSensitivity {
                    path: p.clone(),
                    pressure_mmhg: vec![0.0; n_points],
                    diameter_mm: vec![0.0; n_points],
                    diameter_ap_mm: vec![0.0; n_points],
                    diameter_lat_mm: vec![0.0; n_points],
                    extra_sections: extra(),
                })
                .collect(),
            dp_dv: vec![0.0; n_points],
            dd_dv: vec![0.0; n_points],
            dd_ap_dv: vec![0.0; n_points],
            dd_lat_dv: vec![0.0; n_points],
            dd_extra_dv: extra(),
            weakly_active: vec![0; n_points],
        }
    }
}
