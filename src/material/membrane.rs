//! Plane-stress Ogden membrane with tension-field (wrinkling) relaxation.
//!
//! Input: c = (C11, C22, C12), the in-plane right Cauchy–Green tensor in an
//! orthonormal reference basis of the tangent plane, C21 = C12 (so the
//! gradient is (S11/2, S22/2, S12), see [`crate::material`]). C must be
//! positive definite; otherwise the results are NaN.
//!
//! With λ1 ≥ λ2 the in-plane principal stretches (λ1² = m + √q, λ2² = det C/λ1²):
//!
//! * plane stress (taut): W_ps(c) = U(λ1, λ2, λ3*), ∂U/∂λ3(λ1, λ2, λ3*) = 0;
//! * natural width: t(λ1) solves ∂U/∂λ2(λ1, t, t) = 0 (uniaxial tension; by
//!   isotropy both lateral stretches are equal), W_uni(λ1) = U(λ1, t, t);
//! * relaxed energy:
//!
//! ```text
//!   Slack     λ1² ≤ 1 + 1e-12:       W = 0   (the margin: see SLACK_MARGIN)
//!   Wrinkled  λ1 > 1, λ2 < t(λ1):    W = W_uni(λ1)
//!   Taut      otherwise:             W = W_ps(c)
//! ```
//!
//! λ2 < t(λ1) is a stress criterion: at λ2 = t the plane-stress state is the
//! uniaxial one (λ3* = t) with zero minor stress, and the minor stress
//! increases with λ2, so it is ≤ 0 exactly when λ2 ≤ t. Since ∂W_ps/∂λ2 = 0
//! and ∂W_ps/∂λ1 = dW_uni/dλ1 there (envelope theorem: U is stationary in λ3
//! and t), and W_uni(1) = W_uni'(1) = 0, the relaxed energy is C¹ across all
//! regime boundaries but not C² (the tangent jumps). W_uni(λ1) is the minimum
//! of W_ps(λ1, ·): relaxation replaces the compressive minor direction by
//! fine wrinkles that carry no stress. In the wrinkled regime λ1 > 1 > t ≥ λ2
//! keeps q > 0, so λ1 = √(m + √q) is smooth there.
//!
//! Residual compressive stiffness: with ε = `compression_stiffness` > 0 the law is
//!   W_ε = W_rel + ε (W_ps − W_rel)   (taut: W_ps; wrinkled: (1−ε) W_uni + ε W_ps;
//!   slack: ε W_ps),
//! still C¹, and a convex combination of tangents that are positive semi-definite in
//! the wrinkled and slack regimes. Pure tension-field theory (ε = 0) leaves the
//! stress-free reference C = I slack with a zero tangent, and whole families of
//! zero-energy, zero-pressure states of larger enclosed volume (the balloon's cones
//! can flatten towards the necks by compressing their meridians for free), on which
//! Newton's method has no direction. A small ε stands for the wall's bending and
//! compressive stiffness that a membrane lacks; notes/decisions.md gives the value
//! and shows that the curve does not depend on it.
//!
//! Regimes are chosen on f64 real parts, so all derivative orders of a dual
//! evaluation come from one branch.

use crate::material::reduced::Reduced;
use crate::material::spectral::principal_squares;
use crate::material::{DualScalar, Ogden};
use nalgebra::{U1, U3};
use num_dual::{Dual2SVec64, DualSVec64};

/// States with λ1² − 1 below this are slack. Without the margin, rounding in c = FᵀF
/// (a few 1e-16 at the stress-free reference) selects the wrinkled branch with a major
/// stress that is pure rounding noise, possibly negative, divided by √q of the same
/// size: an indefinite tangent of order E. The energy neglected is E(λ1−1)²/2 ≈ 1e-23 MPa
/// and the stress jump E(λ1−1) ≈ 1e-10 MPa, 1e-11 of the balloon's working stresses.
const SLACK_MARGIN: f64 = 1e-12;

/// Which branch of the relaxed energy applies at a given c.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// Both principal stresses non-negative: full plane-stress law.
    Taut,
    /// Major stress positive, minor would be compressive: uniaxial tension field.
    Wrinkled,
    /// No tension in any direction: W = 0.
    Slack,
}

/// A hyperelastic membrane law in terms of c = (C11, C22, C12).
pub trait MembraneLaw: Send + Sync {
    /// Energy per reference volume W, its gradient dW/dc and Hessian d2W/dc2 w.r.t. c = (C11, C22, C12).
    fn energy_grad_hess(&self, c: [f64; 3]) -> (f64, [f64; 3], [[f64; 3]; 3]);
    /// Energy and gradient only (explicit dynamics needs no tangent). The default takes
    /// them from [`Self::energy_grad_hess`]; laws override it with a cheaper first-order path.
    fn energy_grad(&self, c: [f64; 3]) -> (f64, [f64; 3]) {
        let (w, g, _) = self.energy_grad_hess(c);
        (w, g)
    }
    fn energy(&self, c: [f64; 3]) -> f64;
    fn regime(&self, c: [f64; 3]) -> Regime;
    /// Through-thickness stretch λ3 (for output; 1 if slack).
    fn thickness_stretch(&self, c: [f64; 3]) -> f64;
}

/// Ogden membrane; `relaxed` switches tension-field relaxation on (default)
/// or off (then every state is [`Regime::Taut`] and W = W_ps).
#[derive(Clone, Debug)]
pub struct MembraneOgden {
    pub ogden: Ogden,
    pub relaxed: bool,
    /// Fraction ε of the plane-stress energy kept where the relaxed law drops it:
    /// W_ε = W_rel + ε (W_ps − W_rel) (0: pure tension field). See the module doc.
    pub compression_stiffness: f64,
}

/// A regime with the f64 data its energy needs, found once per evaluation.
enum Branch {
    Taut,
    Wrinkled { ln_t: f64 },
    Slack,
}

impl From<Ogden> for MembraneOgden {
    fn from(ogden: Ogden) -> Self {
        MembraneOgden::new(ogden)
    }
}

impl MembraneOgden {
    /// Relaxed membrane.
    pub fn new(ogden: Ogden) -> Self {
        MembraneOgden {
            ogden,
            relaxed: true,
            compression_stiffness: 0.0,
        }
    }

    /// Relaxed PTS-X405 membrane.
    pub fn ptsx405() -> Self {
        MembraneOgden::new(Ogden::ptsx405())
    }

    /// Regime and, if wrinkled, ln t(λ1) from the squared principal stretches.
    fn branch(&self, l1sq: f64, l2sq: f64) -> Branch {
        if !self.relaxed {
            return Branch::Taut;
        }
        if l1sq <= 1.0 + SLACK_MARGIN {
            return Branch::Slack;
        }
        let uniaxial = Reduced::uniaxial(&self.ogden, 0.5 * l1sq.ln());
        // λ2 < t(λ1) ⇔ U_uni'(ln λ2) < 0, because U_uni' increases through its
        // single root (the assumption the root finder makes anyway); the sign
        // test spares taut states the solve for t
        if uniaxial.slope(0.5 * l2sq.ln()) < 0.0 {
            Branch::Wrinkled { ln_t: uniaxial.root() }
        } else {
            Branch::Taut
        }
    }

    fn branch_of(&self, c: [f64; 3]) -> Branch {
        let (l1sq, l2sq) = principal_squares(c);
        self.branch(l1sq, l2sq)
    }

    /// Relaxed (if `self.relaxed`) energy for any num-dual scalar.
    pub fn energy_dual<D: DualScalar>(&self, c: [D; 3]) -> D {
        let eps = self.compression_stiffness;
        match self.branch_of(c.map(|x| x.re())) {
            Branch::Slack if eps == 0.0 => D::from(0.0),
            Branch::Slack => self.ogden.plane_stress_energy(c) * eps,
            Branch::Taut => self.ogden.plane_stress_energy(c),
            Branch::Wrinkled { ln_t } if eps == 0.0 => self.wrinkled_energy_from(c, ln_t),
            Branch::Wrinkled { ln_t } => {
                self.wrinkled_energy_from(c, ln_t) * (1.0 - eps) + self.ogden.plane_stress_energy(c) * eps
            }
        }
    }

    /// W_uni(λ1(c)) regardless of the regime (continuity tests use it on the
    /// boundary from the taut side).
    pub fn wrinkled_energy<D: DualScalar>(&self, c: [D; 3]) -> D {
        let (l1sq, _) = principal_squares(c.map(|x| x.re()));
        let ln_t = Reduced::uniaxial(&self.ogden, 0.5 * l1sq.ln()).root();
        self.wrinkled_energy_from(c, ln_t)
    }

    fn wrinkled_energy_from<D: DualScalar>(&self, c: [D; 3], ln_t: f64) -> D {
        let m = (c[0] + c[1]) * 0.5;
        let h = (c[0] - c[1]) * 0.5;
        let ln_l1 = (m + (h * h + c[2] * c[2]).sqrt()).ln() * 0.5;
        let problem = Reduced::uniaxial(&self.ogden, ln_l1);
        problem.energy(problem.refine(ln_t))
    }

    /// Natural width t(λ1) in uniaxial tension (t(1) = 1).
    pub fn natural_width(&self, l1: f64) -> f64 {
        self.ogden.natural_width(l1)
    }

    /// Unrelaxed W_ps from principal in-plane stretches (closed-form solutions).
    pub fn plane_stress_principal<D: DualScalar>(&self, l1: D, l2: D) -> D {
        self.ogden.plane_stress_principal(l1, l2)
    }

    /// W_uni(λ1) = U(λ1, t(λ1), t(λ1)).
    pub fn uniaxial_energy<D: DualScalar>(&self, l1: D) -> D {
        self.ogden.uniaxial_energy(l1)
    }

    /// The relaxed (if `self.relaxed`) energy from principal stretches in
    /// either order: the closed-form counterpart of [`Self::energy_dual`].
    pub fn principal_energy<D: DualScalar>(&self, l1: D, l2: D) -> D {
        let (major, minor) = if l1.re() >= l2.re() { (l1, l2) } else { (l2, l1) };
        let (r1, r2) = (major.re(), minor.re());
        match self.branch(r1 * r1, r2 * r2) {
            Branch::Slack => D::from(0.0),
            Branch::Taut => self.ogden.plane_stress_principal(major, minor),
            Branch::Wrinkled { ln_t } => {
                let problem = Reduced::uniaxial(&self.ogden, major.ln());
                problem.energy(problem.refine(ln_t))
            }
        }
    }

    /// Principal in-plane stretches (λ1 ≥ λ2).
    pub fn principal_stretches(c: [f64; 3]) -> (f64, f64) {
        let (a, b) = principal_squares(c);
        (a.sqrt(), b.sqrt())
    }
}

impl MembraneLaw for MembraneOgden {
    fn energy_grad_hess(&self, c: [f64; 3]) -> (f64, [f64; 3], [[f64; 3]; 3]) {
        let x = [0, 1, 2].map(|i| Dual2SVec64::<3>::from_re(c[i]).derivative(i));
        let w = self.energy_dual(x);
        let g = w.v1.unwrap_generic(U1, U3);
        let h = w.v2.unwrap_generic(U3, U3);
        (
            w.re,
            [g[0], g[1], g[2]],
            [0, 1, 2].map(|i| [h[(i, 0)], h[(i, 1)], h[(i, 2)]]),
        )
    }

    /// First-order duals: the same branch and the same dual Newton refinement of λ3 as
    /// the Hessian path (one refinement step already gives exact gradients, see
    /// [`crate::material::reduced`]), with 3 derivative components instead of 3 + 9.
    fn energy_grad(&self, c: [f64; 3]) -> (f64, [f64; 3]) {
        let x = [0, 1, 2].map(|i| DualSVec64::<3>::from_re(c[i]).derivative(i));
        let w = self.energy_dual(x);
        let g = w.eps.unwrap_generic(U3, U1);
        (w.re, [g[0], g[1], g[2]])
    }

    fn energy(&self, c: [f64; 3]) -> f64 {
        self.energy_dual(c)
    }

    fn regime(&self, c: [f64; 3]) -> Regime {
        match self.branch_of(c) {
            Branch::Taut => Regime::Taut,
            Branch::Wrinkled { .. } => Regime::Wrinkled,
            Branch::Slack => Regime::Slack,
        }
    }

    fn thickness_stretch(&self, c: [f64; 3]) -> f64 {
        match self.branch_of(c) {
            Branch::Taut => self.ogden.plane_stress_stretch(c),
            Branch::Wrinkled { ln_t } => ln_t.exp(),
            Branch::Slack => 1.0,
        }
    }
}
