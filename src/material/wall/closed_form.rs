//! Closed-form energy, gradient and Hessian of the three wall laws in the c convention of
//! the parent module (c = (C11, C22, C33, C23, C13, C12), off-diagonal slots counted once).
//! Same functions as the generic `energy`, written out by the chain rule because the
//! six-variable second-order duals cost 3–12 µs per Gauss point, which dominated the hex8
//! element; the generic path stays as the reference the tests compare against.
//!
//! Building blocks, with d = det C and w = (1, 1, 1, 2, 2, 2), δ = (1, 1, 1, 0, 0, 0):
//! * ∂d/∂c, ∂²d/∂c² are polynomial ([`det_derivatives`]);
//! * s = d^(−1/3):  s_n = −s d_n/(3d),  s_np = (4/9) s d_n d_p/d² − s d_np/(3d);
//! * (κ/8)(ln d)²: gradient (κ/4) ln d · d_n/d, Hessian (κ/4)((1 − ln d) d_n d_p/d² + ln d · d_np/d).
//!
//! SVK: W = (λ/2)(tr E)² + μ tr E², polynomial in c. Neo-Hookean: W_iso = (μ/2)(s I1 − 3).
//!
//! Hencky: W_iso = μ φ(J1, J2, J3), φ the series of `hencky::dev_from_invariants` in the
//! invariants of B = C̄ − I, b_m = s (c_m − δ_m) + (s − 1) δ_m (the same rounding-safe
//! form as the generic path). With ∇_b J1 = δ, ∇_b J2 = J1 δ − w∘b, ∇²_b J2 = δδᵀ − diag w,
//! ∇_b J3 = ∂det/∂b, the gradient and Hessian in b are
//!   G = Σ_k φ_k ∇J_k,   H = Σ_kl φ_kl ∇J_k ∇J_lᵀ + φ_2 ∇²J2 + φ_3 ∇²J3,
//! and since ∂b_m/∂c_n = s δ_mn + c_m s_n, ∂²b_m/∂c_n∂c_p = δ_mn s_p + δ_mp s_n + c_m s_np,
//!   g_n = s G_n + (G·c) s_n,
//!   h_np = s² H_np + s ((Hc)_n s_p + s_n (Hc)_p) + (cᵀHc) s_n s_p + G_n s_p + G_p s_n + (G·c) s_np.
//! φ's own first and second derivatives come from a three-variable jet: the series
//! S(e) = Σ b_n p_n(e) is differentiated along Newton's recurrence in the elementary
//! symmetric functions e of Z = Y² (each e_k an independent variable, so every step costs
//! a few multiply-adds), then composed with e(J).

use super::hencky::{B, TERMS, Y_VALID};
use super::{sym, WallError, WallEval, WallLaw, WallMaterial};

type V6 = [f64; 6];
type M6 = [[f64; 6]; 6];

const DELTA: V6 = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
const MULT: V6 = [1.0, 1.0, 1.0, 2.0, 2.0, 2.0];

/// det A with its gradient and Hessian in the c convention.
pub fn det_derivatives(a: &V6) -> (f64, V6, M6) {
    let d = sym::det(*a);
    let g = [
        a[1] * a[2] - a[3] * a[3],
        a[0] * a[2] - a[4] * a[4],
        a[0] * a[1] - a[5] * a[5],
        2.0 * (a[4] * a[5] - a[0] * a[3]),
        2.0 * (a[3] * a[5] - a[1] * a[4]),
        2.0 * (a[3] * a[4] - a[2] * a[5]),
    ];
    let mut h = [[0.0; 6]; 6];
    let mut set = |i: usize, j: usize, v: f64| {
        h[i][j] = v;
        h[j][i] = v;
    };
    set(0, 1, a[2]);
    set(0, 2, a[1]);
    set(1, 2, a[0]);
    set(0, 3, -2.0 * a[3]);
    set(1, 4, -2.0 * a[4]);
    set(2, 5, -2.0 * a[5]);
    set(3, 3, -2.0 * a[0]);
    set(4, 4, -2.0 * a[1]);
    set(5, 5, -2.0 * a[2]);
    set(3, 4, 2.0 * a[5]);
    set(3, 5, 2.0 * a[4]);
    set(4, 5, 2.0 * a[3]);
    (d, g, h)
}

/// Value, gradient and Hessian of a scalar in three variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Jet3 {
    pub v: f64,
    pub g: [f64; 3],
    pub h: [[f64; 3]; 3],
}

impl Jet3 {
    fn constant(v: f64) -> Jet3 {
        Jet3 {
            v,
            g: [0.0; 3],
            h: [[0.0; 3]; 3],
        }
    }
    fn variable(v: f64, k: usize) -> Jet3 {
        let mut j = Jet3::constant(v);
        j.g[k] = 1.0;
        j
    }
    fn mul(&self, o: &Jet3) -> Jet3 {
        let mut r = Jet3::constant(self.v * o.v);
        for i in 0..3 {
            r.g[i] = self.v * o.g[i] + o.v * self.g[i];
            for j in 0..3 {
                r.h[i][j] = self.v * o.h[i][j] + o.v * self.h[i][j] + self.g[i] * o.g[j] + o.g[i] * self.g[j];
            }
        }
        r
    }
    /// a·self + b·o + c.
    fn lin(&self, a: f64, o: &Jet3, b: f64, c: f64) -> Jet3 {
        let mut r = Jet3::constant(a * self.v + b * o.v + c);
        for i in 0..3 {
            r.g[i] = a * self.g[i] + b * o.g[i];
            for j in 0..3 {
                r.h[i][j] = a * self.h[i][j] + b * o.h[i][j];
            }
        }
        r
    }
    fn recip(&self) -> Jet3 {
        let r = 1.0 / self.v;
        let (d1, d2) = (-r * r, 2.0 * r * r * r);
        let mut out = Jet3::constant(r);
        for i in 0..3 {
            out.g[i] = d1 * self.g[i];
            for j in 0..3 {
                out.h[i][j] = d1 * self.h[i][j] + d2 * self.g[i] * self.g[j];
            }
        }
        out
    }
}

/// Value, gradient and packed symmetric Hessian (00, 11, 22, 01, 02, 12) of one p_n.
#[derive(Clone, Copy)]
struct Power {
    v: f64,
    g: [f64; 3],
    h: [f64; 6],
}

/// Index pairs of the packed Hessian.
const PACKED: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// Truncation of the series where the state allows it: stop after term n once the tail's
/// Hessian bound is below this, relative to the deviatoric Hessian (see [`series_in_e`]).
const TAIL: f64 = 1e-18;

/// S(e) = Σ_{n=1}^{N} b_n p_n(e) with ∂S/∂e and ∂²S/∂e², p_n = tr Z^n from the elementary
/// symmetric functions e of Z, and the last p_n (for the validity bound).
///
/// Early truncation: every eigenvalue z_i of Z lies in [0, e1] (z_i ≥ 0, Σ z_i = e1), so
/// per eigenvalue the tail's second derivative (the bound of the `hencky` module doc,
/// relative to (artanh²)'' ≥ 2) is at most Σ_{m>n} b_m m(2m − 1) e1^(m−1); for m ≥ 4 the
/// ratio of successive terms is at most 1.61 e1 (b_m decreases), so the tail is at most
/// t_{n+1}/(1 − 1.61 e1) with t_m = b_m m (2m − 1) e1^(m−1). The series stops when that is
/// below [`TAIL`], which is allowed only for e1 ≤ Y_VALID² (then ρ² ≤ e1 is inside the
/// validity range and no check is needed); other states run all N terms and the check of
/// the generic path. At the tube's 30 % hoop strain this keeps ~16 of the 28 terms.
fn series_in_e(e: [f64; 3]) -> (Jet3, Option<f64>) {
    let zero = Power {
        v: 0.0,
        g: [0.0; 3],
        h: [0.0; 6],
    };
    // p0 = 3, p1 = e1, p2 = e1² − 2 e2; then p_n = e1 p_{n−1} − e2 p_{n−2} + e3 p_{n−3}
    let p0 = Power { v: 3.0, ..zero };
    let p1 = Power {
        v: e[0],
        g: [1.0, 0.0, 0.0],
        ..zero
    };
    let p2 = Power {
        v: e[0] * e[0] - 2.0 * e[1],
        g: [2.0 * e[0], -2.0, 0.0],
        h: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    let mut sum = Power {
        v: B[0] * p1.v + B[1] * p2.v,
        g: std::array::from_fn(|i| B[0] * p1.g[i] + B[1] * p2.g[i]),
        h: std::array::from_fn(|i| B[1] * p2.h[i]),
    };
    let early = e[0] <= Y_VALID * Y_VALID && 1.61 * e[0] < 1.0;
    let tail_scale = if early { 1.0 / (1.0 - 1.61 * e[0]) } else { 0.0 };
    let mut e1_pow = e[0] * e[0]; // e1^(n−1) for the next term n = 3
    let (mut q1, mut q2, mut q3) = (p0, p1, p2);
    let mut truncated = false;
    for (idx, &b) in B.iter().enumerate().skip(2) {
        // the factor multiplying e_k is q3, q2, q1 for k = 1, 2, 3, with signs +, −, +
        let f = [q3, q2, q1];
        let sg = [1.0, -1.0, 1.0];
        let lin = |a: f64, b2: f64, c: f64| e[0] * a - e[1] * b2 + e[2] * c;
        let mut p = Power {
            v: lin(q3.v, q2.v, q1.v),
            ..zero
        };
        for i in 0..3 {
            p.g[i] = sg[i] * f[i].v + lin(q3.g[i], q2.g[i], q1.g[i]);
        }
        for (m, &(i, j)) in PACKED.iter().enumerate() {
            p.h[m] = sg[i] * f[i].g[j] + sg[j] * f[j].g[i] + lin(q3.h[m], q2.h[m], q1.h[m]);
        }
        sum.v += b * p.v;
        for i in 0..3 {
            sum.g[i] += b * p.g[i];
        }
        for m in 0..6 {
            sum.h[m] += b * p.h[m];
        }
        (q1, q2, q3) = (q2, q3, p);
        if early {
            // t_{n+1} with n = idx + 1 the term just added
            let m = (idx + 2) as f64;
            if let Some(&b_next) = B.get(idx + 1) {
                e1_pow *= e[0];
                if b_next * m * (2.0 * m - 1.0) * e1_pow * tail_scale <= TAIL {
                    truncated = true;
                    break;
                }
            }
        }
    }
    let mut out = Jet3::constant(sum.v);
    out.g = sum.g;
    for (m, &(i, j)) in PACKED.iter().enumerate() {
        out.h[i][j] = sum.h[m];
        out.h[j][i] = sum.h[m];
    }
    (out, (!truncated).then_some(q3.v))
}

/// φ(J) = Σ b_n tr Z^n with its gradient and Hessian in (J1, J2, J3), the validity check of
/// the generic path included (module doc of `hencky`).
pub(crate) fn dev_series(j: [f64; 3]) -> Result<Jet3, WallError> {
    let jv: [Jet3; 3] = std::array::from_fn(|k| Jet3::variable(j[k], k));
    let k = Jet3 {
        v: 4.0 * j[0] + 2.0 * j[1] + j[2] + 8.0,
        g: [4.0, 2.0, 1.0],
        h: [[0.0; 3]; 3],
    };
    let inv_k = k.recip();
    let lin = |a: f64, b: f64, c: f64| Jet3 {
        v: a * j[0] + b * j[1] + c * j[2],
        g: [a, b, c],
        h: [[0.0; 3]; 3],
    };
    let s1 = lin(4.0, 4.0, 3.0).mul(&inv_k);
    let s2 = lin(0.0, 2.0, 3.0).mul(&inv_k);
    let s3 = jv[2].mul(&inv_k);
    let e1 = s1.mul(&s1).lin(1.0, &s2, -2.0, 0.0);
    let e2 = s2.mul(&s2).lin(1.0, &s1.mul(&s3), -2.0, 0.0);
    let e3 = s3.mul(&s3);
    let es = [e1, e2, e3];
    let (s, p_n) = series_in_e([e1.v, e2.v, e3.v]);
    if let Some(p_n) = p_n {
        let bound = p_n.abs().powf(0.5 / TERMS as f64);
        if bound > Y_VALID || bound.is_nan() {
            return Err(WallError::HenckyRange { bound });
        }
    }
    // chain rule S(e(J))
    let mut out = Jet3::constant(s.v);
    for a in 0..3 {
        for (k, ek) in es.iter().enumerate() {
            out.g[a] += s.g[k] * ek.g[a];
        }
        for b in 0..3 {
            let mut v = 0.0;
            for (k, ek) in es.iter().enumerate() {
                v += s.g[k] * ek.h[a][b];
                for (l, el) in es.iter().enumerate() {
                    v += s.h[k][l] * ek.g[a] * el.g[b];
                }
            }
            out.h[a][b] = v;
        }
    }
    Ok(out)
}

/// d, ∇d, ∇²d, s = d^(−1/3), ∇s, ∇²s.
struct Volume {
    d: f64,
    dg: V6,
    dh: M6,
    s: f64,
    sg: V6,
    sh: M6,
}

fn volume(c: &V6) -> Result<Volume, WallError> {
    let (d, dg, dh) = det_derivatives(c);
    // also rejects NaN, as the generic path does
    if d.is_nan() || d <= 0.0 {
        return Err(WallError::NotPositiveDefinite { det: d });
    }
    let s = d.cbrt().recip();
    let a = -s / (3.0 * d);
    let b = 4.0 * s / (9.0 * d * d);
    let sg = dg.map(|v| a * v);
    let sh = std::array::from_fn(|n| std::array::from_fn(|p| b * dg[n] * dg[p] + a * dh[n][p]));
    Ok(Volume { d, dg, dh, s, sg, sh })
}

impl WallMaterial {
    /// W, ∂W/∂c, ∂²W/∂c² by the closed forms of the module doc; with `hessian` false the
    /// costly Hessian loops (Hencky's, the volumetric term's) are skipped and `hess` is not
    /// to be read (the explicit solver's gradient-only path, `energy_grad`).
    pub(super) fn closed_form(&self, c: [f64; 6], hessian: bool) -> Result<WallEval<6>, WallError> {
        let vol = volume(&c)?;
        let mut out = WallEval {
            energy: 0.0,
            grad: [0.0; 6],
            hess: [[0.0; 6]; 6],
        };
        match self.law() {
            WallLaw::Svk => {
                let (lam, mu) = (self.lame_lambda(), self.shear_modulus());
                let e = [0.5 * (c[0] - 1.0), 0.5 * (c[1] - 1.0), 0.5 * (c[2] - 1.0)];
                let tr = e[0] + e[1] + e[2];
                let shear = 0.25 * (c[3] * c[3] + c[4] * c[4] + c[5] * c[5]);
                out.energy = 0.5 * lam * tr * tr + mu * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + 2.0 * shear);
                for i in 0..3 {
                    out.grad[i] = 0.5 * lam * tr + mu * e[i];
                    out.grad[i + 3] = mu * c[i + 3];
                    for j in 0..3 {
                        out.hess[i][j] = 0.25 * lam + if i == j { 0.5 * mu } else { 0.0 };
                    }
                    out.hess[i + 3][i + 3] = mu;
                }
                return Ok(out);
            }
            WallLaw::NeoHookean => {
                let half_mu = 0.5 * self.shear_modulus();
                let i1 = c[0] + c[1] + c[2];
                out.energy = half_mu * (vol.s * i1 - 3.0);
                for n in 0..6 {
                    out.grad[n] = half_mu * (vol.s * DELTA[n] + i1 * vol.sg[n]);
                    for p in 0..6 {
                        out.hess[n][p] = half_mu * (DELTA[n] * vol.sg[p] + vol.sg[n] * DELTA[p] + i1 * vol.sh[n][p]);
                    }
                }
            }
            WallLaw::Hencky => {
                let mu = self.shear_modulus();
                let s = vol.s;
                let s1 = s - 1.0;
                let b: V6 = std::array::from_fn(|m| (c[m] - DELTA[m]) * s + s1 * DELTA[m]);
                let j1 = sym::trace(b);
                let j = [j1, 0.5 * (j1 * j1 - sym::frobenius_sq(b)), sym::det(b)];
                let phi = dev_series(j)?;
                let (_, d3, h3) = det_derivatives(&b);
                let grads: [V6; 3] = [DELTA, std::array::from_fn(|m| j1 * DELTA[m] - MULT[m] * b[m]), d3];
                let mut gb = [0.0; 6];
                let mut hb = [[0.0; 6]; 6];
                for m in 0..6 {
                    gb[m] = (0..3).map(|k| phi.g[k] * grads[k][m]).sum();
                    if !hessian {
                        continue;
                    }
                    for q in 0..6 {
                        let mut v =
                            phi.g[1] * (DELTA[m] * DELTA[q] - if m == q { MULT[m] } else { 0.0 }) + phi.g[2] * h3[m][q];
                        for k in 0..3 {
                            for l in 0..3 {
                                v += phi.h[k][l] * grads[k][m] * grads[l][q];
                            }
                        }
                        hb[m][q] = v;
                    }
                }
                let gc: f64 = (0..6).map(|m| gb[m] * c[m]).sum();
                let hc: V6 = std::array::from_fn(|n| (0..6).map(|m| hb[n][m] * c[m]).sum());
                let chc: f64 = (0..6).map(|m| hc[m] * c[m]).sum();
                let sg = &vol.sg;
                out.energy = mu * phi.v;
                for n in 0..6 {
                    out.grad[n] = mu * (s * gb[n] + gc * sg[n]);
                    if !hessian {
                        continue;
                    }
                    for p in 0..6 {
                        out.hess[n][p] = mu
                            * (s * s * hb[n][p]
                                + s * (hc[n] * sg[p] + sg[n] * hc[p])
                                + chc * sg[n] * sg[p]
                                + gb[n] * sg[p]
                                + gb[p] * sg[n]
                                + gc * vol.sh[n][p]);
                    }
                }
            }
        }
        // (κ/8)(ln d)² for hencky and neo_hookean
        let q = 0.25 * self.bulk_modulus();
        let ln_d = vol.d.ln();
        out.energy += 0.5 * q * ln_d * ln_d;
        let inv_d = 1.0 / vol.d;
        for n in 0..6 {
            out.grad[n] += q * ln_d * vol.dg[n] * inv_d;
            if !hessian {
                continue;
            }
            for p in 0..6 {
                out.hess[n][p] +=
                    q * ((1.0 - ln_d) * vol.dg[n] * vol.dg[p] * inv_d * inv_d + ln_d * vol.dh[n][p] * inv_d);
            }
        }
        // the formulas are symmetric in (n, p) term by term; make it exact to the bit
        for n in 0..6 {
            for p in 0..n {
                let v = 0.5 * (out.hess[n][p] + out.hess[p][n]);
                out.hess[n][p] = v;
                out.hess[p][n] = v;
            }
        }
        Ok(out)
    }
}
