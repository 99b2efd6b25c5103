//! Cross-module checks of the membrane law.
//!
//! Finite-difference checks: the gradient is compared with central differences
//! of `energy`, the Hessian with central differences of the dual gradient,
//! step h = 1e-5 in c, errors relative to s = max|H| + max|g| + 1 (≳ 50 MPa).
//! Budget: truncation h²|f'''|/6 with |W'''|, |W''''| ≲ 10⁴ MPa for stretches in
//! [0.5, 2] (≲ 2e-7 MPa), rounding ε·Σ|terms|/h with Σ|terms| ≲ 10⁴ MPa (the Ogden
//! terms are O(10³) and cancel) (≲ 2e-7 MPa for the Hessian), so ≲ 1e-8·s; the
//! observed worst case (308 states) is 2e-9·s (gradient) and 1e-8·s (Hessian),
//! the tolerance 1e-7·s. Dropping the λ3 coupling from the Hessian (no dual
//! Newton step) gives 4e-3·s to 0.6·s.

use crate::material::spectral::SERIES_THRESHOLD;
use crate::material::{MembraneLaw, MembraneOgden, Ogden, Regime};
use num_dual::{Dual2SVec64, Dual64, DualSVec64};

const H: f64 = 1e-5;

fn relaxed() -> MembraneOgden {
    MembraneOgden::ptsx405()
}

fn unrelaxed() -> MembraneOgden {
    MembraneOgden {
        ogden: Ogden::ptsx405(),
        relaxed: false,
        compression_stiffness: 0.0,
    }
}

/// c = R diag(l1², l2²) Rᵀ with R the rotation by θ.
fn c_from(l1: f64, l2: f64, theta: f64) -> [f64; 3] {
    let (s, co) = theta.sin_cos();
    let (a, b) = (l1 * l1, l2 * l2);
    [a * co * co + b * s * s, a * s * s + b * co * co, (a - b) * s * co]
}

/// R C Rᵀ in components.
fn rotate(c: [f64; 3], theta: f64) -> [f64; 3] {
    let (s, co) = theta.sin_cos();
    let m = nalgebra::Matrix2::new(co, -s, s, co);
    let r = m * nalgebra::Matrix2::new(c[0], c[2], c[2], c[1]) * m.transpose();
    [r[(0, 0)], r[(1, 1)], r[(0, 1)]]
}

/// S = 2 ∂W/∂C as a 2×2 matrix from the c-gradient (∂W/∂c3 is the full S12).
fn stress(g: [f64; 3]) -> nalgebra::Matrix2<f64> {
    nalgebra::Matrix2::new(2.0 * g[0], g[2], g[2], 2.0 * g[1])
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// Returns (gradient error, Hessian error), both relative to
/// max|H| + max|g| + 1, after asserting the stencil stays in one regime.
fn fd_errors(law: &MembraneOgden, c: [f64; 3]) -> (f64, f64) {
    let (_, g, hess) = law.energy_grad_hess(c);
    let regime = law.regime(c);
    let mut eg: f64 = 0.0;
    let mut eh: f64 = 0.0;
    for j in 0..3 {
        let (mut cp, mut cm) = (c, c);
        cp[j] += H;
        cm[j] -= H;
        assert_eq!(law.regime(cp), regime, "stencil leaves the regime at {c:?}");
        assert_eq!(law.regime(cm), regime, "stencil leaves the regime at {c:?}");
        let gfd = (law.energy(cp) - law.energy(cm)) / (2.0 * H);
        eg = eg.max((gfd - g[j]).abs());
        let (gp, gm) = (law.energy_grad_hess(cp).1, law.energy_grad_hess(cm).1);
        for i in 0..3 {
            eh = eh.max(((gp[i] - gm[i]) / (2.0 * H) - hess[i][j]).abs());
        }
    }
    let scale =
        1.0 + hess.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs())) + g.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    (eg / scale, eh / scale)
}

fn assert_fd(law: &MembraneOgden, c: [f64; 3]) {
    let (eg, eh) = fd_errors(law, c);
    // budget in the module doc
    assert!(eg < 1e-7 && eh < 1e-7, "FD mismatch at {c:?}: grad {eg:e}, hess {eh:e}");
    let (_, _, h) = law.energy_grad_hess(c);
    let hm = nalgebra::Matrix3::from(h);
    // the dual product rule builds v2 symmetrically; allow rounding
    assert!((hm - hm.transpose()).abs().max() <= 1e-12 * (1.0 + hm.abs().max()));
}

#[test]
fn fd_random_taut_states() {
    let mut rng = Lcg(7);
    let (rel, unrel) = (relaxed(), unrelaxed());
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..60 {
        // relaxed law, taut: λ2 at least 1% above the natural width
        let l1 = rng.range(1.02, 2.0);
        let t = rel.natural_width(l1);
        let l2 = rng.range(1.01 * t, l1);
        let c = c_from(l1, l2, rng.range(-3.2, 3.2));
        assert_eq!(rel.regime(c), Regime::Taut);
        assert_fd(&rel, c);
        // unrelaxed law anywhere in [0.5, 2]², including biaxial compression
        let c = c_from(rng.range(0.5, 2.0), rng.range(0.5, 2.0), rng.range(-3.2, 3.2));
        assert_fd(&unrel, c);
        let e = fd_errors(&unrel, c);
        worst = (worst.0.max(e.0), worst.1.max(e.1));
    }
    println!(
        "worst relative FD error (unrelaxed): grad {:e}, hess {:e}",
        worst.0, worst.1
    );
}

#[test]
fn fd_and_isotropy_at_coincident_stretches() {
    let unrel = unrelaxed();
    for a in [
        1.0,
        1.0 + 1e-6,
        1.0 - 1e-6,
        1.0 + 1e-3,
        1.0 - 1e-3,
        0.25,
        0.7,
        1.3,
        2.5,
        4.0,
    ] {
        let c = [a, a, 0.0];
        assert_fd(&unrel, c);
        // an isotropic tangent at C = aI: H11 = H22 = λ'+2μ', H12 = λ', H33 = 4μ'
        // (c3 feeds both C12 and C21), so H33 = 2(H11 − H12) and H13 = H23 = 0
        let (_, g, h) = unrel.energy_grad_hess(c);
        assert_eq!(g[2], 0.0);
        assert!((h[0][0] - h[1][1]).abs() <= 1e-13 * h[0][0].abs());
        assert!(h[0][2] == 0.0 && h[1][2] == 0.0);
        // rounding of O(1e3)-MPa terms in each entry
        assert!(
            (h[2][2] - 2.0 * (h[0][0] - h[0][1])).abs() <= 1e-11 * h[2][2].abs(),
            "a = {a}: {h:?}"
        );
    }
    // relaxed law: equibiaxial stretching is taut
    let rel = relaxed();
    for a in [1.0 + 1e-3, 1.3, 2.5] {
        assert_eq!(rel.regime([a, a, 0.0]), Regime::Taut);
        assert_fd(&rel, [a, a, 0.0]);
    }
}

#[test]
fn fd_nearly_coincident_both_sides_of_series_threshold() {
    let (rel, unrel) = (relaxed(), unrelaxed());
    for m in [0.8, 1.0, 1.25, 2.0] {
        for ratio in [0.3, 0.9, 0.999, 1.001, 1.1, 3.0] {
            let d = (ratio * SERIES_THRESHOLD).sqrt() * m;
            for phi in [0.0, 0.4, 1.2] {
                let c = [m + d * f64::cos(phi), m - d * f64::cos(phi), d * f64::sin(phi)];
                assert_fd(&unrel, c);
                if m > 1.0 {
                    assert_fd(&rel, c);
                }
            }
        }
    }
}

#[test]
fn fd_wrinkled_states() {
    let rel = relaxed();
    for l1 in [1.05, 1.1, 1.4, 2.0] {
        let t = rel.natural_width(l1);
        for frac in [0.6, 0.9, 0.98] {
            for theta in [0.0, 0.3, -1.1, 2.0] {
                let c = c_from(l1, frac * t, theta);
                assert_eq!(rel.regime(c), Regime::Wrinkled);
                assert_fd(&rel, c);
            }
        }
    }
}

#[test]
fn slack_states_are_exactly_zero() {
    let rel = relaxed();
    for c in [
        [1.0, 1.0, 0.0],
        [0.9, 0.8, 0.05],
        [0.3, 0.97, -0.1],
        c_from(1.0 - 1e-12, 0.6, 0.7),
        c_from(0.999, 0.999, 0.0),
    ] {
        assert_eq!(rel.regime(c), Regime::Slack);
        let (w, g, h) = rel.energy_grad_hess(c);
        assert_eq!(w, 0.0);
        assert_eq!(g, [0.0; 3]);
        assert_eq!(h, [[0.0; 3]; 3]);
        assert_eq!(rel.thickness_stretch(c), 1.0);
    }
}

#[test]
fn rotation_invariance() {
    let (rel, unrel) = (relaxed(), unrelaxed());
    let cases = [
        (&unrel, c_from(1.7, 0.6, 0.2)),
        (&unrel, [1.2, 1.2, 0.0]),
        (&rel, c_from(1.5, 1.3, 0.0)),
        (&rel, c_from(1.5, 0.8, 0.4)),                  // wrinkled
        (&rel, [1.0 + 1e-4, 1.0 + 1e-4 + 1e-9, 1e-10]), // series route
    ];
    for (law, c) in cases {
        let (w, g, _) = law.energy_grad_hess(c);
        let s = stress(g);
        for theta in [0.1, 0.785, 1.9, -2.6] {
            let cr = rotate(c, theta);
            assert_eq!(law.regime(cr), law.regime(c));
            let (wr, gr, _) = law.energy_grad_hess(cr);
            // the rotation itself rounds c at 1e-16, W is a few roundings of O(1e3) terms
            assert!((wr - w).abs() <= 1e-12 * (1.0 + w.abs()), "{w} {wr}");
            // S transforms as a tensor: S(R C Rᵀ) = R S(C) Rᵀ
            let (sn, co) = f64::sin_cos(theta);
            let r = nalgebra::Matrix2::new(co, -sn, sn, co);
            let expected = r * s * r.transpose();
            let diff = (stress(gr) - expected).abs().max();
            assert!(diff <= 1e-10 * (1.0 + s.abs().max()), "{diff:e}");
            assert_fd(law, cr);
        }
    }
}

#[test]
fn small_strain_tangent_is_plane_stress_hooke() {
    // At C = I, W = ½ eᵀ Q e + O(e³) with e = (E11, E22, 2E12) = ((c1−1)/2, (c2−1)/2, c3)
    // and Q the plane-stress Hooke matrix E/(1−ν²)[[1,ν,0],[ν,1,0],[0,0,(1−ν)/2]].
    // So ∂²W/∂c_a∂c_b = Q_ab s_a s_b with s = (1/2, 1/2, 1): the normal block is Q/4,
    // the shear entry is Q33 = E/(2(1+ν)) = μ0 itself, the coupling to shear is zero.
    let law = unrelaxed();
    let (k, mu0) = (law.ogden.bulk_modulus(), law.ogden.initial_shear_modulus());
    let e = 9.0 * k * mu0 / (3.0 * k + mu0);
    let nu = (3.0 * k - 2.0 * mu0) / (2.0 * (3.0 * k + mu0));
    let q = e / (1.0 - nu * nu);
    let expected = [
        [q / 4.0, q * nu / 4.0, 0.0],
        [q * nu / 4.0, q / 4.0, 0.0],
        [0.0, 0.0, mu0],
    ];
    let (w, g, h) = law.energy_grad_hess([1.0, 1.0, 0.0]);
    // W, S vanish up to rounding of O(1e3)-MPa terms that cancel exactly
    assert!(w.abs() < 1e-12 && g.iter().all(|x| x.abs() < 1e-11), "{w} {g:?}");
    for i in 0..3 {
        for j in 0..3 {
            // exact dual derivatives (series route, q = 0): rounding only
            assert!(
                (h[i][j] - expected[i][j]).abs() <= 1e-11 * q,
                "H[{i}][{j}] = {} vs {}",
                h[i][j],
                expected[i][j]
            );
        }
    }
    assert!((mu0 - 77.04).abs() < 1e-10);
    println!("E = {e} MPa, nu = {nu}, K = {k} MPa, mu0 = {mu0} MPa, H(I) = {h:?}");
}

#[test]
fn plane_stress_condition_holds() {
    let law = Ogden::ptsx405();
    let mut worst: f64 = 0.0;
    for i in 0..=15 {
        for j in 0..=15 {
            let l1 = 0.5 + 1.5 * i as f64 / 15.0;
            let l2 = 0.5 + 1.5 * j as f64 / 15.0;
            let c = [l1 * l1, l2 * l2, 0.0];
            let l3 = law.plane_stress_stretch(c);
            let du = law
                .energy_principal([Dual64::from(l1), Dual64::from(l2), Dual64::from(l3).derivative()])
                .eps;
            worst = worst.max(du.abs());
            // ∂U/∂λ3 is a sum of O(1e3)-MPa terms: rounding ~1e-13 once λ3 is converged
            assert!(du.abs() < 1e-10, "∂U/∂λ3 = {du} at ({l1}, {l2}, {l3})");
            // the root is a minimum in λ3 (stable plane-stress state)
            let d2 = law
                .energy_principal([
                    num_dual::Dual2_64::from(l1),
                    num_dual::Dual2_64::from(l2),
                    num_dual::Dual2_64::from(l3).derivative(),
                ])
                .v2;
            assert!(d2 > 0.0);
            // W_ps is U at that λ3, and the principal-stretch variant agrees
            let w = law.plane_stress_energy(c);
            let u = law.energy_principal([l1, l2, l3]);
            assert!((w - u).abs() <= 1e-12 * (1.0 + u.abs()));
            let wp = law.plane_stress_principal(l1, l2);
            assert!((w - wp).abs() <= 1e-12 * (1.0 + u.abs()));
        }
    }
    // at C = I the slope is a rounding-level residual of O(1e3) terms, so the
    // Newton root is 0 to within ~1e-16 in ln λ3
    assert!((law.plane_stress_stretch([1.0f64, 1.0, 0.0]) - 1.0).abs() <= 4.0 * f64::EPSILON);
    assert!((unrelaxed().thickness_stretch([1.0, 1.0, 0.0]) - 1.0).abs() <= 4.0 * f64::EPSILON);
    println!("max |dU/dl3| on the grid: {worst:e}");
}

#[test]
fn thickness_stretch_derivatives_are_exact() {
    // λ3(c) from two dual Newton steps vs central differences of the f64 λ3
    let law = Ogden::ptsx405();
    let c = [1.8, 1.1, 0.3];
    let x = [0, 1, 2].map(|i| Dual2SVec64::<3>::from_re(c[i]).derivative(i));
    let l3 = law.plane_stress_stretch(x);
    let g = l3.v1.unwrap_generic(nalgebra::U1, nalgebra::U3);
    let hs = l3.v2.unwrap_generic(nalgebra::U3, nalgebra::U3);
    for j in 0..3 {
        let (mut cp, mut cm) = (c, c);
        cp[j] += H;
        cm[j] -= H;
        let gfd = (law.plane_stress_stretch(cp) - law.plane_stress_stretch(cm)) / (2.0 * H);
        // λ3 = O(1) with O(1) derivatives: truncation ~1e-10, rounding ~1e-11
        assert!((gfd - g[j]).abs() < 1e-8);
        let dual = |c: [f64; 3]| [0, 1, 2].map(|i| DualSVec64::<3>::from_re(c[i]).derivative(i));
        let (gp, gm) = (law.plane_stress_stretch(dual(cp)), law.plane_stress_stretch(dual(cm)));
        let (gp, gm) = (
            gp.eps.unwrap_generic(nalgebra::U3, nalgebra::U1),
            gm.eps.unwrap_generic(nalgebra::U3, nalgebra::U1),
        );
        for i in 0..3 {
            // same budget one derivative higher
            assert!(((gp[i] - gm[i]) / (2.0 * H) - hs[(i, j)]).abs() < 1e-7);
        }
    }
}

#[test]
fn natural_width_values() {
    let law = relaxed();
    assert!((law.natural_width(1.0) - 1.0).abs() < 1e-15);
    let t = law.natural_width(1.10);
    // small-strain estimate 1.1^(−ν) with ν ≈ 0.40 gives 0.962
    assert!((0.95..0.97).contains(&t), "t(1.10) = {t}");
    // zero lateral stress: ∂U/∂λ2 = 0 at (λ1, t, t)
    for l1 in [0.6, 0.9, 1.1, 1.5, 2.0, 3.0] {
        let t = law.natural_width(l1);
        let du = law
            .ogden
            .energy_principal([Dual64::from(l1), Dual64::from(t).derivative(), Dual64::from(t)])
            .eps;
        // rounding of O(1e3)-MPa terms
        assert!(du.abs() < 1e-10, "l1 {l1}: {du}");
        // lateral contraction in tension, expansion in mild compression; below
        // λ1 ≈ 0.7 the Table 1 fit turns unphysical (t(0.6) ≈ 0.91 < 1), which the
        // relaxed law never sees (λ1 ≤ 1 is slack)
        if l1 > 1.0 {
            assert!(t < 1.0, "l1 {l1}: t {t}");
        } else if l1 >= 0.8 {
            assert!(t > 1.0, "l1 {l1}: t {t}");
        }
    }
    println!("t(1.10) = {t}");
}

#[test]
fn relaxed_energy_is_c1_across_taut_wrinkled_boundary() {
    let rel = relaxed();
    for l1 in [1.02, 1.1, 1.5, 2.0] {
        let t = rel.natural_width(l1);
        for theta in [0.0, 0.6] {
            // both formulas at the boundary itself: equal values and gradients
            let cb = c_from(l1, t, theta);
            let xb = [0, 1, 2].map(|i| DualSVec64::<3>::from_re(cb[i]).derivative(i));
            let (wt, wu) = (rel.ogden.plane_stress_energy(xb), rel.wrinkled_energy(xb));
            let (gt, gu) = (
                wt.eps.unwrap_generic(nalgebra::U3, nalgebra::U1),
                wu.eps.unwrap_generic(nalgebra::U3, nalgebra::U1),
            );
            // λ3* = t exactly in exact arithmetic; the energies are O(1) MPa sums of O(1e3) terms
            assert!((wt.re - wu.re).abs() < 1e-11, "{} {}", wt.re, wu.re);
            assert!((gt - gu).abs().max() < 1e-9 * (1.0 + gt.abs().max()), "{gt} {gu}");
            // straddling the boundary with the relaxed law itself
            let eps = 1e-6;
            let (ca, cb) = (c_from(l1, t * (1.0 + eps), theta), c_from(l1, t * (1.0 - eps), theta));
            assert_eq!(rel.regime(ca), Regime::Taut);
            assert_eq!(rel.regime(cb), Regime::Wrinkled);
            let (wa, ga, ha) = rel.energy_grad_hess(ca);
            let (wb, gb, _) = rel.energy_grad_hess(cb);
            let hmax = ha.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
            // ∂W/∂λ2 = 0 on the boundary: |ΔW| ≲ |H| (2ε)², plus rounding 1e-12
            assert!((wa - wb).abs() < hmax * 16.0 * eps * eps + 1e-12);
            // C¹: the gradient moves by at most |H|·|Δc| ≈ |H|·4ε
            for i in 0..3 {
                assert!((ga[i] - gb[i]).abs() < 8.0 * hmax * eps, "{ga:?} {gb:?}");
            }
        }
    }
}

#[test]
fn relaxed_energy_is_c1_across_slack_wrinkled_boundary() {
    let rel = relaxed();
    for eps in [1e-4, 1e-6] {
        let c = c_from(1.0 + eps, 0.8, 0.3);
        assert_eq!(rel.regime(c), Regime::Wrinkled);
        let (w, g, _) = rel.energy_grad_hess(c);
        // W_uni = ½ E (λ1−1)² + O(ε³) with E ≈ 216 MPa, gradient E(λ1−1)/(2λ1)·n1⊗n1
        assert!(w >= 0.0 && w < 200.0 * eps * eps, "{w}");
        assert!(g.iter().all(|x| x.abs() < 200.0 * eps), "{g:?}");
    }
}

#[test]
fn uniaxial_energy_is_the_minimum_over_the_minor_stretch() {
    let law = Ogden::ptsx405();
    for l1 in [0.7f64, 1.05, 1.1, 1.3, 1.6, 2.0] {
        let wu = law.uniaxial_energy(l1);
        let t = law.natural_width(l1);
        let wt = law.plane_stress_principal(l1, t);
        // equal at λ2 = t: same state, rounding of O(1e3) terms
        assert!((wu - wt).abs() < 1e-11, "{wu} {wt}");
        for i in 0..=120 {
            let l2 = 0.3 + 1.7 * i as f64 / 120.0;
            let w = law.plane_stress_principal(l1, l2);
            assert!(wu <= w + 1e-11, "l1 {l1} l2 {l2}: {wu} > {w}");
        }
    }
}

#[test]
fn wrinkled_stress_is_uniaxial_along_major_direction() {
    let rel = relaxed();
    for (l1, frac, theta) in [(1.1, 0.8, 0.0), (1.5, 0.5, 0.9), (2.0, 0.95, -2.2)] {
        let t = rel.natural_width(l1);
        let c = c_from(l1, frac * t, theta);
        assert_eq!(rel.regime(c), Regime::Wrinkled);
        let s = stress(rel.energy_grad_hess(c).1);
        let n2 = nalgebra::Vector2::new(-f64::sin(theta), f64::cos(theta));
        let n1 = nalgebra::Vector2::new(f64::cos(theta), f64::sin(theta));
        // n2 is the minor eigenvector: S n2 = 0 up to rounding of the rotation
        assert!((s * n2).norm() < 1e-12 * s.norm(), "{s}");
        assert!(n1.dot(&(s * n1)) > 0.0);
        assert!((rel.thickness_stretch(c) - t).abs() < 1e-15);
    }
}

#[test]
fn principal_energy_matches_tensor_form() {
    let rel = relaxed();
    for (l1, l2) in [(1.3, 1.2), (1.3, 0.8), (0.9, 0.95), (1.0, 1.0), (0.8, 1.6)] {
        let w = rel.principal_energy(l1, l2);
        let wc = rel.energy(c_from(l1, l2, 0.0));
        assert!((w - wc).abs() < 1e-12 * (1.0 + w.abs()), "{w} {wc}");
    }
    let unrel = unrelaxed();
    let w: f64 = unrel.principal_energy(0.8, 0.9);
    assert!(w > 0.0 && (w - unrel.plane_stress_principal(0.9, 0.8)).abs() < 1e-13);
}

#[test]
fn regime_follows_the_natural_width_definition() {
    // the membrane decides taut/wrinkled by the sign of U_uni'(ln λ2); check it
    // against the literal definition λ2 < t(λ1) away from the boundary
    let rel = relaxed();
    let mut rng = Lcg(11);
    for _ in 0..400 {
        let (l1, l2, theta) = (rng.range(0.5, 2.2), rng.range(0.3, 2.2), rng.range(-3.2, 3.2));
        let (major, minor) = (l1.max(l2), l1.min(l2));
        let t = rel.natural_width(major);
        if (minor / t - 1.0).abs() < 1e-9 || (major - 1.0).abs() < 1e-9 {
            continue;
        }
        let expected = if major <= 1.0 {
            Regime::Slack
        } else if minor < t {
            Regime::Wrinkled
        } else {
            Regime::Taut
        };
        let c = c_from(l1, l2, theta);
        assert_eq!(rel.regime(c), expected, "({l1}, {l2})");
        let l3 = rel.thickness_stretch(c);
        match expected {
            Regime::Slack => assert_eq!(l3, 1.0),
            Regime::Wrinkled => assert!((l3 - t).abs() < 1e-14),
            Regime::Taut => {
                // ∂U/∂λ3 = 0 at the reported λ3 (rounding of O(1e3)-MPa terms)
                let du = rel
                    .ogden
                    .energy_principal([Dual64::from(l1), Dual64::from(l2), Dual64::from(l3).derivative()])
                    .eps;
                assert!(du.abs() < 1e-10);
            }
        }
        // the unrelaxed law has a single regime
        assert_eq!(unrelaxed().regime(c), Regime::Taut);
    }
}

#[test]
fn invalid_tensors_give_nan() {
    for law in [relaxed(), unrelaxed()] {
        // det C < 0: not a deformation; NaN rather than a plausible number
        assert!(law.energy([1.0, 1.0, 2.0]).is_nan());
        let (w, g, _) = law.energy_grad_hess([2.0, 1.0, 3.0]);
        assert!(w.is_nan() && g[0].is_nan());
        assert!(law.energy([f64::NAN, 1.0, 0.0]).is_nan());
    }
}

#[test]
fn law_is_send_sync_clone_debug() {
    fn check<T: Send + Sync + Clone + std::fmt::Debug>() {}
    check::<MembraneOgden>();
    check::<Ogden>();
    let boxed: Box<dyn MembraneLaw> = Box::new(relaxed());
    assert_eq!(boxed.regime([1.2, 1.2, 0.0]), Regime::Taut);
    let _ = format!("{:?}", relaxed());
}

#[test]
#[ignore = "timing; run with --ignored --nocapture in release"]
fn timing_energy_grad_hess() {
    use std::hint::black_box;
    use std::time::Instant;
    let rel = relaxed();
    let t = rel.natural_width(1.3);
    let cases = [
        ("taut, sqrt route", c_from(1.3, 1.1, 0.4)),
        ("taut, series route", [1.2, 1.2, 0.0]),
        ("taut, large stretch", c_from(2.0, 1.9, 0.3)),
        ("wrinkled", c_from(1.3, 0.8 * t, 0.4)),
        ("slack", [0.9, 0.95, 0.01]),
    ];
    for (name, c) in cases {
        let mut samples = Vec::new();
        for _ in 0..101 {
            let n = 2000;
            let start = Instant::now();
            for k in 0..n {
                let mut ck = c;
                ck[0] += 1e-9 * k as f64;
                black_box(rel.energy_grad_hess(black_box(ck)));
            }
            samples.push(start.elapsed().as_secs_f64() / n as f64);
        }
        samples.sort_by(f64::total_cmp);
        let per_call = |f: &dyn Fn([f64; 3])| {
            let start = Instant::now();
            for _ in 0..20000 {
                f(black_box(c));
            }
            start.elapsed().as_secs_f64() / 20000.0
        };
        let f64_time = per_call(&|c| {
            black_box(rel.energy(c));
        });
        let grad_time = per_call(&|c| {
            black_box(rel.energy_grad(c));
        });
        println!(
            "{name:20}: energy_grad_hess median {:.3} µs (min {:.3}), energy_grad {:.3} µs, energy {:.3} µs",
            samples[50] * 1e6,
            samples[0] * 1e6,
            grad_time * 1e6,
            f64_time * 1e6
        );
    }
}

/// The law with residual compressive stiffness ε: derivatives exact in every regime,
/// taut states untouched, slack and wrinkled tangents positive semi-definite (the
/// reason for ε: no zero-energy mechanisms), and the energy between the relaxed and
/// the unrelaxed one.
#[test]
fn compression_stiffness_law_in_each_regime() {
    let eps = 1e-3;
    let law = MembraneOgden {
        compression_stiffness: eps,
        ..relaxed()
    };
    let (rel, unrel) = (relaxed(), unrelaxed());
    let taut = c_from(1.1, 1.05, 0.4);
    let wrinkled = c_from(1.1, 0.9 * rel.natural_width(1.1), -0.7);
    let slack = c_from(0.95, 0.9, 0.2);
    assert_eq!(law.regime(taut), Regime::Taut);
    assert_eq!(law.energy(taut), rel.energy(taut));
    for (c, regime) in [
        (taut, Regime::Taut),
        (wrinkled, Regime::Wrinkled),
        (slack, Regime::Slack),
    ] {
        assert_eq!(law.regime(c), regime);
        assert_fd(&law, c);
        let (w, _, h) = law.energy_grad_hess(c);
        // W_rel ≤ W_ε ≤ W_ps; the dual evaluation refines λ3 by two more Newton steps
        // than the f64 one, so values agree to ~1e-13 relative, not to the last ulp.
        let tol = 1e-12 * unrel.energy(c).abs();
        assert!(
            rel.energy(c) <= w + tol && w <= unrel.energy(c) + tol,
            "{regime:?} {} {w} {}",
            rel.energy(c),
            unrel.energy(c)
        );
        let min_eig = nalgebra::Matrix3::from(h).symmetric_eigen().eigenvalues.min();
        assert!(min_eig > 0.0, "{regime:?}: tangent not positive definite ({min_eig})");
    }
    let (w_slack, _, _) = law.energy_grad_hess(slack);
    assert!((w_slack / unrel.energy(slack) - eps).abs() < 1e-12);
}
