//! Checks of the wall laws against closed forms.
//!
//! * C = I: W = 0, ∂W/∂c = 0 and ∂²W/∂c² = the small-strain tensor, which in the c
//!   convention is h_ij = λ/4 + (μ/2) δ_ij (i, j ≤ 3), h_kk = μ (shear slots), 0 otherwise
//!   (W ≈ (λ/2)(tr ε)² + μ ε:ε with ε_ii = (c_i − 1)/2 and ε_23 = c4/2 counted twice).
//! * Hencky against its spectral form, S = Σ_i (2μ ln λ̄_i + κ ln J)/Λ_i N_i ⊗ N_i
//!   (Λ_i, N_i eigenpairs of C), which has no singularity at coincident Λ_i.
//! * Uniaxial tension (lateral stress zero, solved by Newton): nominal stress
//!   P = ∂W/∂λ = 2λ ∂W/∂c1, closed forms P = E ln λ/λ (Hencky: τ = E ln λ exactly, the
//!   logarithmic strains obey linear elasticity) and P = E λ (λ² − 1)/2 (SVK: S = E E11).

use super::*;
use nalgebra::{Matrix3, SymmetricEigen};

const E: f64 = 1.5;
const NU: f64 = 0.45;

fn laws() -> Vec<WallMaterial> {
    WallLaw::ALL
        .iter()
        .map(|&l| WallMaterial::new(l, E, NU).unwrap())
        .collect()
}

fn full(c: [f64; 6]) -> Matrix3<f64> {
    Matrix3::new(c[0], c[5], c[4], c[5], c[1], c[3], c[4], c[3], c[2])
}

fn voigt(m: &Matrix3<f64>) -> [f64; 6] {
    [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(1, 2)], m[(0, 2)], m[(0, 1)]]
}

/// Q diag(Λ) Qᵀ for a fixed general rotation Q.
fn rotated(lambda_sq: [f64; 3]) -> [f64; 6] {
    let q = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
    voigt(&(q * Matrix3::from_diagonal(&lambda_sq.into()) * q.transpose()))
}

/// Spectral Hencky S (test oracle, uses eigenvalues: only valid away from nothing, see doc).
fn hencky_stress(m: &WallMaterial, c: [f64; 6]) -> [f64; 6] {
    let eig = SymmetricEigen::new(full(c));
    let ln_j = 0.5 * eig.eigenvalues.iter().map(|v| v.ln()).sum::<f64>();
    let mut s = Matrix3::zeros();
    for i in 0..3 {
        let big = eig.eigenvalues[i];
        let ln_bar = 0.5 * big.ln() - ln_j / 3.0;
        let n = eig.eigenvectors.column(i);
        s += (2.0 * m.shear_modulus() * ln_bar + m.bulk_modulus() * ln_j) / big * n * n.transpose();
    }
    voigt(&s)
}

#[test]
fn constants_are_validated_with_the_configuration_keys() {
    for e in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = WallMaterial::new(WallLaw::Hencky, e, 0.3).unwrap_err();
        assert!(err.to_string().contains("site.wall.E"), "{err}");
    }
    for nu in [0.5, -1.0, 0.7, f64::NAN] {
        let err = WallMaterial::new(WallLaw::Svk, 1.0, nu).unwrap_err();
        assert!(err.to_string().contains("site.wall.nu"), "{err}");
    }
    let err = "linear".parse::<WallLaw>().unwrap_err().to_string();
    assert!(err.contains("site.wall.law"), "{err}");
    for law in WallLaw::ALL {
        assert!(err.contains(law.name()), "{err}");
        assert_eq!(law.name().parse::<WallLaw>().unwrap(), law);
        assert_eq!(law.to_string(), law.name());
    }
    assert_eq!(WallLaw::default(), WallLaw::Hencky);
}

#[test]
fn reference_state_gives_the_small_strain_tensor_exactly() {
    for m in laws() {
        let r = m.energy_grad_hess([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        let (lam, mu) = (m.lame_lambda(), m.shear_modulus());
        // At C = I every law reduces to a few rational operations on exact inputs:
        // only rounding of the moduli (≈ 1e-16 E) remains.
        assert!(r.energy.abs() < 1e-15 * E, "{}: W = {}", m.law(), r.energy);
        for i in 0..6 {
            assert!(r.grad[i].abs() < 1e-15 * E, "{} grad {i}", m.law());
            for j in 0..6 {
                let expect = match (i < 3, j < 3) {
                    (true, true) => 0.25 * lam + if i == j { 0.5 * mu } else { 0.0 },
                    (false, false) if i == j => mu,
                    _ => 0.0,
                };
                assert!(
                    (r.hess[i][j] - expect).abs() < 1e-13 * E,
                    "{} hess {i},{j}: {} vs {expect}",
                    m.law(),
                    r.hess[i][j]
                );
            }
        }
    }
}

#[test]
fn hencky_matches_its_spectral_form_also_at_coincident_eigenvalues() {
    let m = WallMaterial::new(WallLaw::Hencky, E, NU).unwrap();
    let cases = [
        [1.3, 0.8, 1.1],        // distinct
        [1.44, 0.9, 0.9],       // two coincident
        [1.1, 1.1, 1.1],        // three coincident, J ≠ 1
        [2.89, 1.0 / 1.7, 0.6], // at the design edge λ̄ ≈ 1.7
    ];
    for lsq in cases {
        let c = rotated(lsq);
        let r = m.energy_grad_hess(c).unwrap();
        let ln_j = 0.5 * lsq.iter().map(|v| v.ln()).sum::<f64>();
        let dev: f64 = lsq.iter().map(|v| (0.5 * v.ln() - ln_j / 3.0).powi(2)).sum();
        let w = m.shear_modulus() * dev + 0.5 * m.bulk_modulus() * ln_j * ln_j;
        // Truncation ≤ 1e-15 here; the rest is rounding of C = Q Λ Qᵀ and of the series.
        assert!(
            (r.energy - w).abs() < 1e-13 * w.max(1e-3),
            "{lsq:?}: {} vs {w}",
            r.energy
        );
        let s = hencky_stress(&m, c);
        let s_got = second_piola(&r.grad);
        for k in 0..6 {
            assert!(
                (s_got[k] - s[k]).abs() < 1e-12 * E,
                "{lsq:?} S{k}: {} vs {}",
                s_got[k],
                s[k]
            );
        }
        // Hessian against central differences of the spectral gradient (smooth in C even
        // where eigenvalues coincide): error O(h²) + O(ε/h) ≈ 1e-10 relative for h = 1e-6.
        let h = 1e-6;
        for j in 0..6 {
            let (mut cp, mut cm) = (c, c);
            cp[j] += h;
            cm[j] -= h;
            let (sp, sm) = (hencky_stress(&m, cp), hencky_stress(&m, cm));
            for i in 0..6 {
                // ∂W/∂c_i = S_i/2 on the diagonal slots, S_i on the shear slots
                let f = if i < 3 { 0.5 } else { 1.0 };
                let fd = f * (sp[i] - sm[i]) / (2.0 * h);
                assert!(
                    (fd - r.hess[i][j]).abs() < 1e-8 * E,
                    "{lsq:?} hess {i},{j}: {} vs {fd}",
                    r.hess[i][j]
                );
            }
        }
    }
}

#[test]
fn dilated_energy_is_w_at_the_modified_tensor_and_splits_for_hencky_and_neo_hookean() {
    let c = rotated([1.3, 0.8, 1.1]);
    let det = sym::det(c);
    let cbar = c.map(|v| v / det.cbrt());
    for m in laws() {
        // θ = J leaves C unchanged for every law
        let plain = m.energy_grad_hess(c).unwrap();
        let same = m.energy_grad_hess_dilated(c, det.sqrt()).unwrap();
        assert!((plain.energy - same.energy).abs() < 1e-14 * plain.energy);
        for theta in [0.95, 1.0, 1.07] {
            let r = m.energy_grad_hess_dilated(c, theta).unwrap();
            let x = [c[0], c[1], c[2], c[3], c[4], c[5], theta];
            let literal = evaluate(x, |v| m.energy_modified([v[0], v[1], v[2], v[3], v[4], v[5]], v[6])).unwrap();
            // the split and the literal W(C̃) differ by the rounding of C̃ = (θ²/det C)^(1/3) C
            assert!((r.energy - literal.energy).abs() < 1e-14 * E, "{}", m.law());
            for i in 0..7 {
                assert!((r.grad[i] - literal.grad[i]).abs() < 1e-13 * E, "{} grad {i}", m.law());
                for j in 0..7 {
                    assert!(
                        (r.hess[i][j] - literal.hess[i][j]).abs() < 1e-12 * E,
                        "{} hess {i},{j}: {} vs {}",
                        m.law(),
                        r.hess[i][j],
                        literal.hess[i][j]
                    );
                }
            }
            if m.law() == WallLaw::Svk {
                continue;
            }
            let iso = m.energy(cbar).unwrap();
            let vol = 0.5 * m.bulk_modulus() * theta.ln().powi(2);
            assert!((r.energy - iso - vol).abs() < 1e-14 * E, "{}", m.law());
            let dvol = m.bulk_modulus() * theta.ln() / theta;
            let d2vol = m.bulk_modulus() * (1.0 - theta.ln()) / (theta * theta);
            assert!((r.grad[6] - dvol).abs() < 1e-13 * E);
            assert!((r.hess[6][6] - d2vol).abs() < 1e-13 * E);
            // W_iso(C̄) is invariant under C → sC, hence independent of θ
            assert!(
                literal.hess[..6].iter().all(|row| row[6].abs() < 1e-13 * E),
                "{}",
                m.law()
            );
        }
    }
}

#[test]
fn fast_and_direct_hencky_series_agree() {
    // The Taylor composition (≤ second-order scalars) against the series run in D itself.
    for lsq in [
        [1.3, 0.8, 1.1],
        [1.44, 0.9, 0.9],
        [2.89, 1.0 / 1.7, 0.6],
        [1.0 + 1e-6, 1.0, 1.0],
    ] {
        let c = rotated(lsq);
        let fast = evaluate(c, |v| hencky::dev_log_norm_sq(v, sym::det(v))).unwrap();
        let direct = evaluate(c, |v| {
            let det = sym::det(v);
            hencky::dev_from_invariants(hencky::shifted_invariants(v, det))
        })
        .unwrap();
        let scale = direct.hess.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((fast.energy - direct.energy).abs() <= 1e-15 * direct.energy.abs());
        for i in 0..6 {
            assert!((fast.grad[i] - direct.grad[i]).abs() <= 1e-15 * scale);
            for j in 0..6 {
                assert!((fast.hess[i][j] - direct.hess[i][j]).abs() <= 1e-14 * scale);
            }
        }
    }
}

#[test]
fn closed_forms_match_the_dual_reference() {
    // Same functions by two routes (hand chain rule against second-order duals): agreement
    // to rounding. Scale: the largest Hessian entry; the series and the chain rule each
    // round at ~1e-16 relative per operation over a few hundred operations, so 1e-13 of
    // the scale separates rounding from any wrong term (a wrong term is O(1) of it).
    // States: general rotated stretches, the validity-range edge, coincident eigenvalues
    // (where eigenvalue-based forms would break), a tiny strain (cancellation) and C = I.
    let states = [
        rotated([1.3, 0.8, 1.1]),
        rotated([2.89, 1.0 / 1.7, 0.6]),
        rotated([1.44, 0.9, 0.9]),
        rotated([1.2, 1.2, 1.2]),
        rotated([1.0 + 1e-6, 1.0 - 3e-7, 1.0]),
        [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        [0.7, 1.4, 1.1, 0.2, -0.1, 0.15],
    ];
    for m in laws() {
        for c in states {
            let fast = m.energy_grad_hess(c).unwrap();
            let dual = m.energy_grad_hess_dual(c).unwrap();
            let scale = dual.hess.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            let tag = format!("{} at {c:?}", m.law());
            assert!(
                (fast.energy - dual.energy).abs() <= 1e-13 * dual.energy.abs() + 1e-16 * scale,
                "{tag}: W {} vs {}",
                fast.energy,
                dual.energy
            );
            for i in 0..6 {
                assert!(
                    (fast.grad[i] - dual.grad[i]).abs() <= 1e-13 * scale,
                    "{tag}: g{i} {} vs {}",
                    fast.grad[i],
                    dual.grad[i]
                );
                for j in 0..6 {
                    assert!(
                        (fast.hess[i][j] - dual.hess[i][j]).abs() <= 1e-13 * scale,
                        "{tag}: h{i}{j} {} vs {}",
                        fast.hess[i][j],
                        dual.hess[i][j]
                    );
                }
            }
        }
    }
    // the same domain errors as the generic path
    for m in laws() {
        let inverted = [1.0, 1.0, -1.0, 0.0, 0.0, 0.0];
        assert!(matches!(
            m.energy_grad_hess(inverted),
            Err(WallError::NotPositiveDefinite { .. })
        ));
    }
    let hencky = WallMaterial::new(WallLaw::Hencky, E, NU).unwrap();
    assert!(matches!(
        hencky.energy_grad_hess([4.0, 0.5, 0.5, 0.0, 0.0, 0.0]),
        Err(WallError::HenckyRange { .. })
    ));
}

/// (lateral stretch t, nominal stress P) in uniaxial tension at stretch `l`.
fn uniaxial(m: &WallMaterial, l: f64) -> (f64, f64) {
    let mut s = l.powf(-2.0 * m.poisson_ratio());
    for _ in 0..50 {
        let r = m.energy_grad_hess([l * l, s, s, 0.0, 0.0, 0.0]).unwrap();
        let step = r.grad[1] / (r.hess[1][1] + r.hess[1][2]);
        s -= step;
        if step.abs() < 1e-15 {
            break;
        }
    }
    let r = m.energy_grad_hess([l * l, s, s, 0.0, 0.0, 0.0]).unwrap();
    assert!(r.grad[1].abs() < 1e-12 * E, "lateral stress not zero");
    (s.sqrt(), 2.0 * l * r.grad[0])
}

#[test]
fn laws_agree_at_small_strain_and_differ_at_thirty_percent() {
    let ms = laws();
    // At λ = 1 + 1e-5, P/(λ − 1) = E (1 + O(1e-5)): the laws differ at second order in strain.
    for m in &ms {
        let l = 1.0 + 1e-5;
        let (t, p) = uniaxial(m, l);
        assert!((p / (l - 1.0) / E - 1.0).abs() < 1e-4, "{}: {}", m.law(), p / (l - 1.0));
        assert!(((1.0 - t) / (l - 1.0) - NU).abs() < 1e-4, "{}: lateral", m.law());
    }
    let l = 1.3;
    let p: Vec<f64> = ms.iter().map(|m| uniaxial(m, l).1).collect();
    let (hencky, svk, nh) = (p[0], p[1], p[2]);
    // Newton converges to 1e-15 in t²; the closed forms are exact.
    assert!((hencky - E * l.ln() / l).abs() < 1e-12 * E, "Hencky {hencky}");
    assert!((svk - E * l * (l * l - 1.0) / 2.0).abs() < 1e-12 * E, "SVK {svk}");
    // SVK is the stiffest in tension (P ~ λ³), Hencky the softest (P = E ln λ / λ)
    assert!(hencky < nh && nh < svk, "{hencky} {nh} {svk}");
    // and in compression the order reverses: SVK softens towards P → 0 as λ → 0
    let q: Vec<f64> = ms.iter().map(|m| uniaxial(m, 0.7).1).collect();
    assert!(q[1].abs() < q[2].abs() && q[2].abs() < q[0].abs(), "{q:?}");
    println!(
        "uniaxial P/E at 1.3 (nu = {NU}): hencky {:.4} svk {:.4} neo_hookean {:.4}",
        hencky / E,
        svk / E,
        nh / E
    );
    println!(
        "uniaxial P/E at 0.7 (nu = {NU}): hencky {:.4} svk {:.4} neo_hookean {:.4}",
        q[0] / E,
        q[1] / E,
        q[2] / E
    );
}

#[test]
fn states_outside_the_domain_are_errors_not_numbers() {
    let hencky = WallMaterial::new(WallLaw::Hencky, E, NU).unwrap();
    assert!(matches!(
        hencky.energy_grad_hess(rotated([4.5, 0.5, 0.5])),
        Err(WallError::HenckyRange { .. })
    ));
    // λ̄ = 1.8 (y = 0.528) is still inside the range
    assert!(hencky.energy_grad_hess(rotated([3.24, 1.0 / 1.8, 1.0 / 1.8])).is_ok());
    for m in laws() {
        assert!(matches!(
            m.energy([1.0, 1.0, -1.0, 0.0, 0.0, 0.0]),
            Err(WallError::NotPositiveDefinite { .. })
        ));
        assert!(m.energy([f64::NAN, 1.0, 1.0, 0.0, 0.0, 0.0]).is_err());
        assert!(matches!(
            m.energy_grad_hess_dilated([1.0, 1.0, 1.0, 0.0, 0.0, 0.0], 0.0),
            Err(WallError::NonPositiveDilatation { .. })
        ));
    }
}

/// Cost per call; run with `cargo test --release -- --ignored --nocapture cost`.
#[test]
#[ignore]
fn cost_per_call() {
    let c = rotated([1.3, 0.8, 1.1]);
    for m in laws() {
        let n = 200_000;
        let t = std::time::Instant::now();
        let mut acc = 0.0;
        for k in 0..n {
            let mut ck = c;
            ck[0] += 1e-9 * (k % 7) as f64;
            acc += m.energy_grad_hess(ck).unwrap().hess[0][0];
        }
        let plain = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        let t = std::time::Instant::now();
        for k in 0..n {
            let mut ck = c;
            ck[0] += 1e-9 * (k % 7) as f64;
            acc += m.energy_grad_hess_dual(ck).unwrap().hess[0][0];
        }
        let dual = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        let t = std::time::Instant::now();
        for k in 0..n {
            let mut ck = c;
            ck[0] += 1e-9 * (k % 7) as f64;
            acc += m.energy_grad_hess_dilated(ck, 1.01).unwrap().hess[0][0];
        }
        let dilated = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        println!(
            "{:12} energy_grad_hess {plain:.2} µs (duals {dual:.2} µs), dilated {dilated:.2} µs ({acc:.1})",
            m.law().name()
        );
    }
}
