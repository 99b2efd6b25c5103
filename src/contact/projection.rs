//! Closest-point projection of a slave point x_s onto a bilinear patch.
//!
//! Minimise φ(ζ) = ½|r|², r = y(ζ) − x_s, over the box ζ = (ξ, η) ∈ [−1,1]²:
//!
//! ```text
//! ∂φ/∂ζ_α = r·y_α,    ∂²φ/∂ζ_α∂ζ_β = y_α·y_β + r·y_αβ    (y_ξη = h is the only y_αβ ≠ 0)
//! ```
//!
//! Projected Newton: a coordinate on a bound whose descent direction leaves the box is
//! held; the free block takes a Newton step, or a Gauss–Newton step (the metric
//! a_αβ = y_α·y_β alone, positive definite on a sound patch) where r·h makes it
//! indefinite, which happens beyond the centre of curvature. The step is clamped to the
//! box and halved until φ decreases (Armijo); Newton steps shorter than 1e-4 in ζ are
//! taken whole, since there φ's decrease is below its own rounding. φ has degree four in
//! ζ and can have more than one local minimum on a strongly curved patch, so Newton
//! starts from the best point of a 3×3 sample (or from the caller's warm start).
//!
//! At the solution an interior point has r·y_α = 0, i.e. r ∥ n. A held coordinate puts the
//! closest point on an edge (one held: a straight segment) or at a node (both held).

use super::patch::Patch;
use super::vec3::{dot, norm, sub, Vec3};
use super::ContactError;

/// Newton stops once a step moves ζ by less than this (ζ is O(1)); quadratic
/// convergence then leaves ζ accurate to rounding.
const STEP_TOL: f64 = 1e-12;
const MAX_ITER: u32 = 50;
/// Newton steps shorter than this (in ζ) are taken without a line search.
const LOCAL_STEP: f64 = 1e-4;
/// A held coordinate counts as an edge only if its outward pull exceeds this
/// fraction of |y_α|(|r| + size): below it the interior and edge formulas agree.
const HELD_TOL: f64 = 1e-9;

/// Where on the patch the closest point lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    Interior,
    /// On the edge where coordinate `held` (0 = ξ, 1 = η) sits at ±1.
    Edge {
        held: usize,
    },
    Corner,
}

/// Result of a projection: local coordinates, the closest point and its distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    pub xi: [f64; 2],
    pub point: Vec3,
    pub distance: f64,
    pub region: Region,
    pub iterations: u32,
}

/// Closest point on the patch, Newton started from the best of a 3×3 sample.
pub fn project(xs: Vec3, patch: &Patch) -> Result<Projection, ContactError> {
    let mut best = ([0.0, 0.0], f64::INFINITY);
    for xi in [-1.0, 0.0, 1.0] {
        for eta in [-1.0, 0.0, 1.0] {
            let r = sub(patch.point(xi, eta), xs);
            let d2 = dot(r, r);
            if d2 < best.1 {
                best = ([xi, eta], d2);
            }
        }
    }
    project_from(xs, patch, best.0)
}

fn held(z: f64, f: f64) -> bool {
    (z >= 1.0 && f < 0.0) || (z <= -1.0 && f > 0.0)
}

fn phi(xs: Vec3, patch: &Patch, z: [f64; 2]) -> f64 {
    let r = sub(patch.point(z[0], z[1]), xs);
    0.5 * dot(r, r)
}

fn clamp_box(z: [f64; 2]) -> [f64; 2] {
    z.map(|v| v.clamp(-1.0, 1.0))
}

/// Step on the free block (zero in held coordinates), and whether it is a full Newton
/// step rather than the Gauss–Newton fallback.
fn newton_step(f: [f64; 2], a: [[f64; 2]; 2], rh: f64, hold: [bool; 2]) -> Result<([f64; 2], bool), ContactError> {
    let degenerate = || ContactError::DegeneratePatch {
        reason: "a tangent vanishes (zero-length edge or collapsed patch)",
    };
    match hold {
        [true, true] => Ok(([0.0, 0.0], true)),
        [false, true] | [true, false] => {
            let k = if hold[0] { 1 } else { 0 };
            if a[k][k] <= 0.0 {
                return Err(degenerate());
            }
            let mut d = [0.0; 2];
            // Along an edge y_αα = 0, so the metric is the exact Hessian.
            d[k] = -f[k] / a[k][k];
            Ok((d, true))
        }
        [false, false] => {
            let det_a = a[0][0] * a[1][1] - a[0][1] * a[0][1];
            if det_a <= 1e-14 * a[0][0] * a[1][1] {
                return Err(degenerate());
            }
            let off = a[0][1] + rh;
            let det_h = a[0][0] * a[1][1] - off * off;
            // Gauss–Newton where the full Hessian is not safely positive definite.
            let newton = det_h > 1e-8 * a[0][0] * a[1][1];
            let (off, det) = if newton { (off, det_h) } else { (a[0][1], det_a) };
            let d = [
                -(a[1][1] * f[0] - off * f[1]) / det,
                -(-off * f[0] + a[0][0] * f[1]) / det,
            ];
            Ok((d, newton))
        }
    }
}

/// Closest point on the patch by projected Newton from `start`. A warm start from the
/// previous iterate saves the sampling and most iterations, but it returns the local
/// minimum nearest the start, which on a strongly curved patch need not be the global one.
pub fn project_from(xs: Vec3, patch: &Patch, start: [f64; 2]) -> Result<Projection, ContactError> {
    let mut z = clamp_box(start);
    let mut value = phi(xs, patch, z);
    for it in 1..=MAX_ITER {
        let r = sub(patch.point(z[0], z[1]), xs);
        let t = patch.tangents(z[0], z[1]);
        let f = [dot(r, t[0]), dot(r, t[1])];
        let a = [[dot(t[0], t[0]), dot(t[0], t[1])], [dot(t[0], t[1]), dot(t[1], t[1])]];
        let hold = [held(z[0], f[0]), held(z[1], f[1])];
        let (d, newton) = newton_step(f, a, dot(r, patch.h), hold)?;
        let size = d[0].abs().max(d[1].abs());
        if size <= STEP_TOL {
            return finish(xs, patch, clamp_box([z[0] + d[0], z[1] + d[1]]), it);
        }
        if newton && size <= LOCAL_STEP {
            // Inside Newton's quadratic basin φ's decrease falls below its own rounding
            // (|r|·|x|·ε), so Armijo would stall ζ some 1e-9 short: take the full step.
            z = clamp_box([z[0] + d[0], z[1] + d[1]]);
            value = phi(xs, patch, z);
            continue;
        }
        let mut s = 1.0;
        loop {
            let zt = clamp_box([z[0] + s * d[0], z[1] + s * d[1]]);
            let vt = phi(xs, patch, zt);
            let decrease = f[0] * (zt[0] - z[0]) + f[1] * (zt[1] - z[1]);
            if vt <= value + 1e-4 * decrease {
                z = zt;
                value = vt;
                break;
            }
            s *= 0.5;
            if s * size <= STEP_TOL {
                // No decrease is measurable: φ is flat to rounding here, so z is the minimiser.
                return finish(xs, patch, z, it);
            }
        }
    }
    Err(ContactError::ProjectionNotConverged { iterations: MAX_ITER })
}

fn finish(xs: Vec3, patch: &Patch, z: [f64; 2], iterations: u32) -> Result<Projection, ContactError> {
    let size = patch.size();
    let area = patch.normal(z[0], z[1]).1;
    if area.is_nan() || area <= 1e-12 * size * size {
        return Err(ContactError::DegeneratePatch {
            reason: "no normal at the closest point (collapsed corner or edge)",
        });
    }
    let point = patch.point(z[0], z[1]);
    let r = sub(point, xs);
    let t = patch.tangents(z[0], z[1]);
    let scale = norm(r) + size;
    let pulled = |k: usize| {
        let f = dot(r, t[k]);
        held(z[k], f) && f.abs() > HELD_TOL * norm(t[k]) * scale
    };
    let region = match (pulled(0), pulled(1)) {
        (false, false) => Region::Interior,
        (true, false) => Region::Edge { held: 0 },
        (false, true) => Region::Edge { held: 1 },
        (true, true) => Region::Corner,
    };
    Ok(Projection {
        xi: z,
        point,
        distance: norm(r),
        region,
        iterations,
    })
}
