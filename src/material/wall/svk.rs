//! Saint Venant–Kirchhoff: the small-strain isotropic law written in Green–Lagrange strain,
//!
//!   W = (λ/2)(tr E)² + μ tr(E²),   E = (C − I)/2,   λ = 2μν/(1 − 2ν),
//!
//! so S = λ (tr E) I + 2μ E is linear in E. It stiffens in tension (nominal stress ~ λ³ in
//! uniaxial tension) and softens without bound in compression (the nominal stress returns
//! to zero as a stretch goes to 0), which is why it is not the default.

use num_dual::DualNum;

/// W(c) for c = (C11, C22, C33, C23, C13, C12).
pub fn energy<D: DualNum<Primitive = f64> + Copy>(lambda: f64, mu: f64, c: [D; 6]) -> D {
    let e = [(c[0] - 1.0) * 0.5, (c[1] - 1.0) * 0.5, (c[2] - 1.0) * 0.5];
    let tr = e[0] + e[1] + e[2];
    let shear = (c[3] * c[3] + c[4] * c[4] + c[5] * c[5]) * 0.25;
    let e_sq = e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + shear * 2.0;
    tr * tr * (0.5 * lambda) + e_sq * mu
}
