//! Eight-node hexahedron (trilinear, 2×2×2 Gauss) for the vessel wall: incompatible modes
//! (default) against shear and volumetric locking, mean dilatation (Q1/P0) as an option,
//! each written as a potential so that the tangent is exact and symmetric.
//!
//! Nodes in VTK_HEXAHEDRON order: bottom face 0-3 counter-clockwise seen from above (from
//! +ζ), top face 4-7 above 0-3; node a sits at ξ_a ∈ {±1}³ and
//!   N_a = ⅛ (1 + ξ_a ξ)(1 + η_a η)(1 + ζ_a ζ),   X = Σ N_a X_a,  J0 = ∂X/∂ξ,  j = det J0.
//! Gauss points are the corners scaled by 1/√3 (same order), weights 1.
//!
//! Deformation gradient at a Gauss point (Wilson–Taylor incompatible modes, 9 parameters
//! α = (α_1, α_2, α_3), α_k ∈ ℝ³, φ_k = 1 − ξ_k²):
//!   F = Σ_a x_a ⊗ ∇N_a + Σ_k α_k ⊗ ∇̃φ_k,   ∇̃φ_k = (j_c/j) J_c^(−T) ∂φ_k/∂ξ,
//! with J_c, j_c at the element centre (Taylor's correction). Since ∂φ_k/∂ξ = −2ξ_k e_k is
//! odd, Σ_g w_g j_g ∇̃φ_k = j_c J_c^(−T) Σ_g w_g ∂φ_k/∂ξ = 0 exactly: a uniform stress does
//! no work on the modes, so a linear displacement field (uniform F) with α = 0 is an
//! equilibrium and the patch test passes on distorted meshes.
//!
//! Mean dilatation (Q1/P0 as a potential): θ = v(x)/V with v = ∫ det F_c dV0 = Σ_g w_g det(∂x/∂ξ)_g,
//! the exact current volume (det(∂x/∂ξ) has degree ≤ 2 in each ξ_i, which 2-point Gauss
//! integrates exactly), F_c the compatible part of F. Its derivatives are polynomial:
//!   ∂v/∂x_a = Σ_g w_g j_g cof(F_c) ∇N_a,   ∂²v/∂x_ai ∂x_bk = Σ_g w_g j_g ε_ikm (F_c (∇N_a × ∇N_b))_m.
//! The energy is
//!   Π(x, α) = Σ_g w_g j_g W(C_g)                                (default, modes only)
//!   Π(x, α) = Σ_g w_g j_g W(C̃_g),  C̃ = (θ/J)^(2/3) C            (mean dilatation)
//! with C = FᵀF, J = det F, i.e. the wall laws' `energy_dilated(c, θ)`; for hencky and
//! neo_hookean the latter is exactly Σ_g w_g j_g W_iso(C̄_g) + V (κ/2)(ln θ)²: one volume
//! constraint per element.
//!
//! Locking. Plain Q1 locks in bending twice: parasitic shear, and (plane strain, ν → ½) the
//! volume constraint at the Gauss points, which needs u ∝ y² across the depth. The modes
//! supply exactly the missing x², y², z² terms, so on rectangles they reproduce pure bending
//! and meet the constraint pointwise; they remove both kinds (tests: plane-strain bending at
//! ν = 0.4999 exact vs −99.7 % for Q1, Lamé ring −1.2 % vs −94 %). Mean dilatation removes
//! only the volumetric kind, and it must not be combined with the modes: θ sees only the
//! element mean of the volume change and W_iso only C̄, so a zero-mean local dilatation
//! (e.g. u = η (ξ, 0, ζ) with the η mode's normal component, strain ∝ η I) costs nothing —
//! three zero-energy modes per element (test), on which Newton fails for the bending beam;
//! dropping the normal modes instead leaves, with one element through the thickness, a
//! beam three times too soft (the free linear dilatation across the depth lets bending
//! strain relax to ε ∝ diag(−1, 0, −½) y). Both remedies stay available, the combination
//! for comparison only.
//!
//! Chain rule (q = the 33 unknowns x, α; B_A = ∇N_a or ∇̃φ_k; f_I = the columns of F):
//!   ∂C_IJ/∂q_Ai = B_AI f_J,i + B_AJ f_I,i =: D_IJ,Ai,   ∂²C_IJ/∂q_Ai∂q_Bk = δ_ik (B_AI B_BJ + B_AJ B_BI),
//!   ∇Π = Σ_g s_g Dᵀ w_c + W̄_θ ∇θ,
//!   ∇²Π = Σ_g s_g (Dᵀ w_cc D + δ_ik Σ_IJ w_c,IJ (B_AI B_BJ + B_AJ B_BI))
//!         + u ∇θᵀ + ∇θ uᵀ + W̄_θθ ∇θ ∇θᵀ + W̄_θ ∇²θ,
//! s_g = w_g j_g, u = Σ_g s_g Dᵀ w_cθ, W̄_θ = Σ_g s_g w_θ, W̄_θθ = Σ_g s_g w_θθ.
//!
//! Static condensation (the modes are element-internal): with r = ∇Π and K = ∇²Π split
//! into x (24) and α (9) blocks,
//!   r* = r_x − K_xα K_αα⁻¹ r_α,   K* = K_xx − K_xα K_αα⁻¹ K_αx  (symmetric, as K is).
//!
//! Solver protocol (α is a Newton unknown, not material history: for given x the
//! converged α solves r_α = 0, so any α, e.g. 0, is a valid start):
//! 1. assemble `energy_grad_hess(x_e, α_e)` → `grad`, `hess` (24), keep the element's
//!    `alpha_residual` a = K_αα⁻¹ r_α and `alpha_coupling` A = K_αα⁻¹ K_αx;
//! 2. solve for δx, take x ← x + s δx (s = 1 or a line-search fraction) and, at the next
//!    assembly, α_e ← α_e − a − A (x_e − x_e,last) ([`Hex8::predict_alpha`]): with s = 1
//!    the α part of the same Newton direction, otherwise the linearised relaxed α at the
//!    trial x. This is what `Assembler` does by default (Simo–Rifai: one element
//!    evaluation per assembly). r* is then the gradient of Π*(x) only up to O(|r_α|²),
//!    and K* its Hessian up to O(|r_α|), so the assembled tangent is not the exact
//!    derivative of the assembled residual at every iterate; but each global iteration
//!    is a full Newton step of the coupled (x, α) system, which converges quadratically
//!    (tests/newton_convergence.rs, the tube), and at convergence r_α → 0 as well;
//! 3. optionally `relax_alpha` (local Newton on r_α = 0 at fixed x) so that Π_e(x, α_e) is
//!    the reduced potential Π*_e(x) = stat_α Π_e and `grad` its exact gradient: use it
//!    when a line search or convergence test reads the energy, or to run statelessly
//!    from α = 0 each time (sensitivities: `Assembler::set_relax_modes`); K* is the exact
//!    Hessian of Π* at relaxed α.

mod frozen;
mod kernel;
mod reference;
mod volume;

#[cfg(test)]
mod patch;
#[cfg(test)]
mod testing;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod verification;

pub use frozen::FrozenModes;
pub use volume::Dilatation;

// The one path into the wall laws, as the main crate mounts them (the scratch crate
// aliases it); submodules reach them through `super::wall`.
use crate::material::wall;
use wall::{second_piola, WallError, WallEval, WallMaterial};

/// Nodes per element.
pub const NODES: usize = 8;
/// Incompatible-mode parameters per element (3 modes × 3 components).
pub const ALPHA: usize = 9;
/// Generalised nodes: 8 nodes and 3 modes, each with a vector unknown.
const GEN: usize = 11;
/// All unknowns: 24 nodal coordinates, then the 9 mode parameters.
const DOFS: usize = 3 * GEN;

/// Which locking remedies are on. Default: incompatible modes only (module doc, "Locking").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Formulation {
    pub incompatible_modes: bool,
    /// Mean dilatation; combined with the modes it has three zero-energy modes per element
    /// (module doc), so that combination is for comparison only.
    pub mean_dilatation: bool,
}

impl Default for Formulation {
    fn default() -> Self {
        Formulation::INCOMPATIBLE_MODES
    }
}

impl Formulation {
    /// Plain full-integration Q1 (locks; for comparison).
    pub const PLAIN: Formulation = Formulation {
        incompatible_modes: false,
        mean_dilatation: false,
    };
    /// Q1/P0: mean dilatation without modes (no volumetric locking, shear locking in bending).
    pub const MEAN_DILATATION: Formulation = Formulation {
        incompatible_modes: false,
        mean_dilatation: true,
    };
    /// Q1 with the 9 Wilson–Taylor modes and the pointwise law (the default).
    pub const INCOMPATIBLE_MODES: Formulation = Formulation {
        incompatible_modes: true,
        mean_dilatation: false,
    };
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HexError {
    #[error(
        "element {element}: reference det J = {det:.3e} <= 0 at Gauss point {gauss} (8: centre); the element \
         is inverted or degenerate (VTK_HEXAHEDRON order: bottom face 0-3 counter-clockwise seen from above, \
         top face 4-7)"
    )]
    Degenerate { element: usize, gauss: usize, det: f64 },
    #[error("element {element}: det F = {det:.3e} <= 0 at Gauss point {gauss} (inverted by the deformation)")]
    Inverted { element: usize, gauss: usize, det: f64 },
    #[error("element {element}, Gauss point {gauss}: {source}")]
    Material {
        element: usize,
        gauss: usize,
        #[source]
        source: WallError,
    },
    #[error("element {element}: the incompatible-mode block K_αα is singular")]
    SingularModes { element: usize },
    #[error("element {element}: incompatible modes not relaxed after {iterations} local Newton steps (last step {step:.3e})")]
    ModesNotConverged {
        element: usize,
        iterations: usize,
        step: f64,
    },
}

/// Reference data of one Gauss point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HexGauss {
    /// ∂N_a/∂X for the 8 nodes, then the corrected mode gradients ∇̃φ_k.
    pub b: [[f64; 3]; GEN],
    /// w_g det J0 (mm³).
    pub weight: f64,
}

/// A hexahedron with its reference data.
#[derive(Debug, Clone, PartialEq)]
pub struct Hex8 {
    pub element: usize,
    pub nodes: [usize; NODES],
    pub gauss: [HexGauss; 8],
    /// Reference volume V (mm³).
    pub volume: f64,
    pub formulation: Formulation,
}

/// Condensed element output: energy Π(x, α), gradient r* (node-major, 24), tangent K*
/// (24×24), and the α update data a = K_αα⁻¹ r_α, A = K_αα⁻¹ K_αx (zero without modes).
#[derive(Debug, Clone)]
pub struct HexOut {
    pub energy: f64,
    pub grad: [f64; 24],
    pub hess: [[f64; 24]; 24],
    pub alpha_residual: [f64; ALPHA],
    pub alpha_coupling: [[f64; 24]; ALPHA],
}

impl Default for HexOut {
    fn default() -> Self {
        HexOut {
            energy: 0.0,
            grad: [0.0; 24],
            hess: [[0.0; 24]; 24],
            alpha_residual: [0.0; ALPHA],
            alpha_coupling: [[0.0; 24]; ALPHA],
        }
    }
}

/// Uncondensed output over (x, α): 33 unknowns (the α rows are zero without modes).
#[derive(Debug, Clone)]
pub struct HexFull {
    pub energy: f64,
    pub grad: [f64; DOFS],
    pub hess: [[f64; DOFS]; DOFS],
}

impl Default for HexFull {
    fn default() -> Self {
        HexFull {
            energy: 0.0,
            grad: [0.0; DOFS],
            hess: [[0.0; DOFS]; DOFS],
        }
    }
}
