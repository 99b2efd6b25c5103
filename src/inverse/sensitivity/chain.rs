//! The states a curve's sensitivities are taken at, in the order the solve reached them.
//!
//! Without sticking every curve point is an equilibrium of its own parameters and its
//! volume target only, so the points are independent, except through V_first: after a
//! seating at p_s the targets are V_first + delivered, with V_first the seated state's
//! volume, so dV̄/dθ = ∇V(x₀)ᵀ dx₀ from the seated state's pressure-controlled solve
//!   K̃₀ dx₀ = −∂r₀/∂θ.
//! With `site.contact.sticking` the state j is solved with springs anchored at state j − 1,
//! r_j = r(x_j, p_j; θ) + Σ k P (x_j − a), a = x_(j−1), P = I − n nᵀ with n the contact
//! normal at the anchor, so with d = x_j − a and dP = −(dn nᵀ + n dnᵀ)
//!   K̃_j dx_j − ∇V dp_j = −∂r_j/∂θ + k P dx_(j−1) − (∂k/∂θ) P d + k (dn (n·d) + n (dn·d)):
//! a chain over every anchoring state (`Curve::sticking_path`: the seating, the
//! unfolding's doublings at fixed pressure, every accepted increment), the closed set
//! held as it was anchored; dn is the normal's change at state j − 1 along dx_(j−1)
//! (`Newton::normal_derivatives`).

use super::SensitivityError;
use crate::model::Model;
use crate::solve::{Curve, StickSpring};
use crate::units::mmhg_to_mpa;

/// One converged state of the chain.
pub(super) struct ChainState<'c> {
    /// The curve point it is, if it is one.
    pub point: Option<usize>,
    /// Volume control (dp free, the target fixed) or a fixed pressure (dp = 0).
    pub volume_controlled: bool,
    pub x: &'c [[f64; 3]],
    pub pressure: f64,
    pub forces: Option<&'c [f64]>,
    /// The springs this state was solved with (anchored at the one before).
    pub springs: &'c [StickSpring],
}

/// The chain of `curve`: its sticking path when the model sticks, else its points (the
/// first one at a fixed pressure when it was seated, left out when it is the slack start).
pub(super) fn chain_states<'c>(model: &Model, curve: &'c Curve) -> Result<Vec<ChainState<'c>>, SensitivityError> {
    if !model.sticks() {
        let forces = |k: usize| curve.contact_forces.get(k).map(Vec::as_slice);
        return Ok((0..curve.points.len())
            .filter(|&k| k > 0 || curve.points[0].pressure_mmhg > 0.0)
            .map(|k| ChainState {
                point: Some(k),
                volume_controlled: k > 0,
                x: &curve.states[k],
                pressure: mmhg_to_mpa(curve.points[k].pressure_mmhg),
                forces: forces(k),
                springs: &[],
            })
            .collect());
    }
    let path = &curve.sticking_path;
    let missing = (1..curve.points.len()).find(|k| !path.iter().any(|s| s.point == Some(*k)));
    if let Some(point) = missing {
        return Err(SensitivityError::PathMissing { point });
    }
    Ok(path
        .iter()
        .enumerate()
        .map(|(j, step)| ChainState {
            point: step.point,
            volume_controlled: step.volume_controlled,
            x: &step.positions,
            pressure: step.pressure_mpa,
            forces: (!step.forces.is_empty()).then_some(step.forces.as_slice()),
            springs: if j == 0 { &[] } else { &path[j - 1].springs },
        })
        .collect())
}

/// The springs' part of the right-hand side at a state, per spring (d = x − a):
///   k P dx_prev − (∂k/∂θ) P d + k (dn (n·d) + n (dn·d)),
/// the anchors' motion (dx_prev, free dofs, of the state that anchored them), the springs'
/// own change with θ (`rate(slave)` = ∂k/∂θ) and their normals' change (`dn` per slave,
/// `Newton::normal_derivatives`; r = k P d with dP = −(dn nᵀ + n dnᵀ)).
pub(super) fn add_spring_terms(
    springs: &[StickSpring],
    x: &[[f64; 3]],
    dx_prev: &[f64],
    rate: impl Fn(usize) -> f64,
    dn: &[Option<[f64; 3]>],
    rhs: &mut [f64],
) {
    for s in springs {
        let anchor_motion = s.force(s.dofs.map(|i| i.map_or(0.0, |i| dx_prev[i])));
        let d: [f64; 3] = std::array::from_fn(|c| x[s.node][c] - s.anchor[c]);
        let stiffness = if s.k == 0.0 { 0.0 } else { rate(s.slave) / s.k };
        let held = s.force(d);
        let (dn, n) = (dn.get(s.slave).copied().flatten().unwrap_or([0.0; 3]), s.normal);
        let (n_d, dn_d) = (dot3(n, d), dot3(dn, d));
        for (c, i) in s.dofs.iter().enumerate() {
            if let Some(i) = i {
                rhs[*i] += anchor_motion[c] - stiffness * held[c] + s.k * (dn[c] * n_d + n[c] * dn_d);
            }
        }
    }
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
