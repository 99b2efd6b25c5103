//! Element checks: reference data, derivatives against central differences of the
//! energy (uncondensed and condensed), rigid motion, and the error cases.
//!
//! Central differences: truncation O(h²)·|third derivative| and rounding O(ε Π/h); with
//! h = 1e-5 mm on a unit element and strains ~0.1, both are near 1e-10 of the entries,
//! so 1e-6 of the largest entry leaves a wide margin while catching any missing term
//! (a wrong term is O(1) of its block).

use super::wall::{WallLaw, WallMaterial};
use super::{Formulation, Hex8, HexError, HexFull, HexOut, ALPHA, NODES};

fn reference() -> Vec<[f64; 3]> {
    // A distorted unit cube: no two faces parallel, corners displaced by up to 0.2.
    let base = super::reference::CORNERS;
    let shift = [
        [0.0, 0.0, 0.0],
        [0.1, -0.05, 0.08],
        [0.2, 0.1, -0.06],
        [-0.08, 0.15, 0.05],
        [0.05, -0.1, 0.12],
        [0.15, 0.05, 0.2],
        [-0.1, 0.12, 0.0],
        [0.07, -0.06, -0.1],
    ];
    (0..8)
        .map(|a| std::array::from_fn(|i| 0.5 * (base[a][i] + 1.0) + shift[a][i]))
        .collect()
}

/// A general finite deformation: stretch, shear, rotation and a non-affine part.
fn deformed(reference: &[[f64; 3]]) -> [[f64; 3]; NODES] {
    let f = [[1.15, 0.08, -0.05], [-0.04, 0.92, 0.1], [0.06, 0.03, 1.04]];
    std::array::from_fn(|a| {
        let p = reference[a];
        std::array::from_fn(|i| (0..3).map(|j| f[i][j] * p[j]).sum::<f64>() + 0.04 * ((a * 3 + i) as f64).sin() + 0.3)
    })
}

fn alpha0() -> [f64; ALPHA] {
    std::array::from_fn(|m| 0.03 * ((2 * m + 1) as f64).cos())
}

fn formulations() -> Vec<Formulation> {
    [(true, true), (true, false), (false, true), (false, false)]
        .map(|(incompatible_modes, mean_dilatation)| Formulation {
            incompatible_modes,
            mean_dilatation,
        })
        .to_vec()
}

fn laws() -> Vec<WallMaterial> {
    WallLaw::ALL
        .iter()
        .map(|&l| WallMaterial::new(l, 1.0, 0.45).unwrap())
        .collect()
}

fn max_abs<'a>(v: impl IntoIterator<Item = &'a f64>) -> f64 {
    v.into_iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// q → (x, α) with q = (x node-major, α).
fn split(q: &[f64; 33]) -> ([[f64; 3]; NODES], [f64; ALPHA]) {
    (
        std::array::from_fn(|a| [q[3 * a], q[3 * a + 1], q[3 * a + 2]]),
        std::array::from_fn(|m| q[24 + m]),
    )
}

#[test]
fn reference_data_integrate_volume_and_mode_gradients_exactly() {
    let hex = Hex8::new(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference()).unwrap();
    // v(X) = V: the polynomial volume at the reference positions is the reference volume
    let x: [[f64; 3]; NODES] = std::array::from_fn(|a| reference()[a]);
    assert!((hex.current_volume(&x) - hex.volume).abs() < 1e-14);
    // Taylor's correction: Σ_g s_g ∇̃φ_k = 0 (rounding of sums of O(1) terms)
    for k in 8..11 {
        for i in 0..3 {
            let s: f64 = hex.gauss.iter().map(|g| g.weight * g.b[k][i]).sum();
            assert!(s.abs() < 1e-15, "mode {k}: {s}");
        }
    }
    // Σ_a ∇N_a = 0 (partition of unity)
    for g in &hex.gauss {
        for i in 0..3 {
            assert!((0..8).map(|a| g.b[a][i]).sum::<f64>().abs() < 1e-14);
        }
    }
}

#[test]
fn dilatation_derivatives_match_central_differences() {
    let reference = reference();
    let hex = Hex8::new(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference).unwrap();
    let x = deformed(&reference);
    let d = hex.dilatation_derivatives(&x);
    assert!((d.theta - hex.dilatation(&x)).abs() < 1e-15);
    // θ is cubic in x, so the central difference of θ is exact up to h² θ'''/6 ~ 1e-11.
    let h = 1e-5;
    for p in 0..24 {
        let (mut xp, mut xm) = (x, x);
        xp[p / 3][p % 3] += h;
        xm[p / 3][p % 3] -= h;
        let fd = (hex.dilatation(&xp) - hex.dilatation(&xm)) / (2.0 * h);
        assert!((fd - d.grad[p]).abs() < 1e-9, "grad {p}");
        let (dp, dm) = (hex.dilatation_derivatives(&xp), hex.dilatation_derivatives(&xm));
        for q in 0..24 {
            let fd = (dp.grad[q] - dm.grad[q]) / (2.0 * h);
            assert!((fd - d.hess[q][p]).abs() < 1e-9, "hess {q},{p}");
        }
    }
}

#[test]
fn full_gradient_and_tangent_match_central_differences_for_every_law_and_formulation() {
    let reference = reference();
    let x = deformed(&reference);
    let mut q0 = [0.0; 33];
    for a in 0..8 {
        q0[3 * a..3 * a + 3].copy_from_slice(&x[a]);
    }
    q0[24..].copy_from_slice(&alpha0());
    for law in laws() {
        for formulation in formulations() {
            let hex = Hex8::with_formulation(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference, formulation).unwrap();
            let n = if formulation.incompatible_modes { 33 } else { 24 };
            let (x, alpha) = split(&q0);
            let mut out = HexFull::default();
            hex.energy_grad_hess_full(&x, &alpha, &law, &mut out).unwrap();
            let tag = format!("{} {formulation:?}", law.law());
            assert!((out.energy - hex.energy(&x, &alpha, &law).unwrap()).abs() < 1e-14 * out.energy.abs());
            let gscale = max_abs(&out.grad[..n]);
            let hscale = max_abs(out.hess.iter().flatten());
            let h = 1e-5;
            for p in 0..n {
                let (mut qp, mut qm) = (q0, q0);
                qp[p] += h;
                qm[p] -= h;
                let (xp, ap) = split(&qp);
                let (xm, am) = split(&qm);
                let fd = (hex.energy(&xp, &ap, &law).unwrap() - hex.energy(&xm, &am, &law).unwrap()) / (2.0 * h);
                assert!(
                    (fd - out.grad[p]).abs() < 1e-6 * gscale,
                    "{tag}: grad {p}: {fd} vs {}",
                    out.grad[p]
                );
                let (mut op, mut om) = (HexFull::default(), HexFull::default());
                hex.energy_grad_hess_full(&xp, &ap, &law, &mut op).unwrap();
                hex.energy_grad_hess_full(&xm, &am, &law, &mut om).unwrap();
                for r in 0..n {
                    let fd = (op.grad[r] - om.grad[r]) / (2.0 * h);
                    assert!(
                        (fd - out.hess[r][p]).abs() < 1e-6 * hscale,
                        "{tag}: hess {r},{p}: {fd} vs {}",
                        out.hess[r][p]
                    );
                }
            }
            for r in 0..n {
                for p in 0..n {
                    assert_eq!(out.hess[r][p], out.hess[p][r], "{tag}: asymmetric");
                }
            }
        }
    }
}

#[test]
fn condensed_gradient_and_tangent_are_those_of_the_reduced_potential() {
    // Π*(x) = Π(x, α*(x)) with r_α(x, α*) = 0: r* is its gradient and K* its Hessian.
    let reference = reference();
    let x0 = deformed(&reference);
    let tol = 1e-14;
    for law in laws() {
        for mean_dilatation in [true, false] {
            let formulation = Formulation {
                incompatible_modes: true,
                mean_dilatation,
            };
            let hex = Hex8::with_formulation(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference, formulation).unwrap();
            let relaxed = |x: &[[f64; 3]; NODES]| {
                let mut alpha = alpha0();
                hex.relax_alpha(x, &mut alpha, &law, tol).unwrap();
                let mut out = HexOut::default();
                hex.energy_grad_hess(x, &alpha, &law, &mut out).unwrap();
                out
            };
            let out = relaxed(&x0);
            assert!(max_abs(&out.alpha_residual) < 1e-13, "not relaxed");
            let gscale = max_abs(&out.grad);
            let hscale = max_abs(out.hess.iter().flatten());
            // Stationarity in α makes Π* insensitive to the α error to first order.
            let h = 1e-5;
            for p in 0..24 {
                let (mut xp, mut xm) = (x0, x0);
                xp[p / 3][p % 3] += h;
                xm[p / 3][p % 3] -= h;
                let (op, om) = (relaxed(&xp), relaxed(&xm));
                let fd = (op.energy - om.energy) / (2.0 * h);
                assert!(
                    (fd - out.grad[p]).abs() < 1e-6 * gscale,
                    "grad {p}: {fd} vs {}",
                    out.grad[p]
                );
                for r in 0..24 {
                    let fd = (op.grad[r] - om.grad[r]) / (2.0 * h);
                    assert!((fd - out.hess[r][p]).abs() < 1e-6 * hscale, "hess {r},{p}");
                }
            }
        }
    }
}

#[test]
fn linear_alpha_update_is_the_newton_step_of_the_full_system() {
    // After a step δx, α − (a + A δx) agrees with the relaxed α*(x + δx) to O(|δx|²).
    let reference = reference();
    let x0 = deformed(&reference);
    let law = WallMaterial::new(WallLaw::Hencky, 1.0, 0.45).unwrap();
    let hex = Hex8::new(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference).unwrap();
    let mut alpha = alpha0();
    hex.relax_alpha(&x0, &mut alpha, &law, 1e-14).unwrap();
    let mut out = HexOut::default();
    hex.energy_grad_hess(&x0, &alpha, &law, &mut out).unwrap();
    let mut errors = Vec::new();
    for scale in [1e-3, 1e-4] {
        let dx: [f64; 24] = std::array::from_fn(|p| scale * ((p as f64) * 0.7).sin());
        let x1: [[f64; 3]; NODES] = std::array::from_fn(|a| std::array::from_fn(|i| x0[a][i] + dx[3 * a + i]));
        let predicted: [f64; ALPHA] = std::array::from_fn(|m| {
            alpha[m] - out.alpha_residual[m] - (0..24).map(|p| out.alpha_coupling[m][p] * dx[p]).sum::<f64>()
        });
        let mut exact = predicted;
        hex.relax_alpha(&x1, &mut exact, &law, 1e-14).unwrap();
        errors.push(max_abs(&std::array::from_fn::<f64, ALPHA, _>(|m| {
            predicted[m] - exact[m]
        })));
    }
    // second order: ten times smaller step, about a hundred times smaller error
    assert!(errors[1] < 0.02 * errors[0], "{errors:?}");
}

#[test]
fn rigid_motion_carries_no_energy_or_force() {
    let reference = reference();
    let rot = nalgebra::Rotation3::from_euler_angles(0.4, -1.1, 2.0);
    let x: [[f64; 3]; NODES] = std::array::from_fn(|a| {
        let p = rot * nalgebra::Vector3::from(reference[a]);
        [p[0] + 3.0, p[1] - 1.0, p[2] + 0.5]
    });
    for law in laws() {
        for formulation in formulations() {
            let hex = Hex8::with_formulation(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference, formulation).unwrap();
            let mut out = HexOut::default();
            hex.energy_grad_hess(&x, &[0.0; ALPHA], &law, &mut out).unwrap();
            // C = FᵀF = I up to rounding ε ≈ 1e-16: energy ≤ E·ε·V (neo-Hookean's Ī1 − 3 is
            // linear in the rounding; the other laws are quadratic), forces E·ε·area
            assert!(
                out.energy.abs() < 1e-15,
                "{} {formulation:?}: {}",
                law.law(),
                out.energy
            );
            assert!(max_abs(&out.grad) < 1e-13, "{} {formulation:?}", law.law());
            assert!(max_abs(&out.alpha_residual) < 1e-13);
        }
    }
}

#[test]
fn inverted_and_degenerate_elements_are_errors_naming_the_element() {
    let reference = reference();
    // top and bottom faces swapped: det J < 0 everywhere
    let inverted = [4, 5, 6, 7, 0, 1, 2, 3];
    let err = Hex8::new(7, inverted, &reference).unwrap_err();
    assert!(matches!(err, HexError::Degenerate { element: 7, .. }), "{err}");
    assert!(err.to_string().contains("element 7"));
    let mut flat = reference.clone();
    for p in flat.iter_mut().skip(4) {
        p[2] = 0.0;
    }
    for p in flat.iter_mut().take(4) {
        p[2] = 0.0;
    }
    assert!(matches!(
        Hex8::new(3, [0, 1, 2, 3, 4, 5, 6, 7], &flat),
        Err(HexError::Degenerate { element: 3, .. })
    ));
    // a deformation that turns the element inside out
    let hex = Hex8::new(5, [0, 1, 2, 3, 4, 5, 6, 7], &reference).unwrap();
    let law = WallMaterial::new(WallLaw::Hencky, 1.0, 0.3).unwrap();
    let mirrored: [[f64; 3]; NODES] = std::array::from_fn(|a| [reference[a][0], reference[a][1], -reference[a][2]]);
    let err = hex.energy(&mirrored, &[0.0; ALPHA], &law).unwrap_err();
    assert!(matches!(err, HexError::Inverted { element: 5, .. }), "{err}");
    // a stretch beyond the Hencky series' range is reported with element and Gauss point
    let stretched: [[f64; 3]; NODES] =
        std::array::from_fn(|a| [3.0 * reference[a][0], reference[a][1], reference[a][2]]);
    let err = hex.energy(&stretched, &[0.0; ALPHA], &law).unwrap_err();
    assert!(matches!(err, HexError::Material { element: 5, .. }), "{err}");
}

/// Cost per element; run with `cargo test --release -- --ignored --nocapture cost`.
#[test]
#[ignore]
fn cost_per_element() {
    let reference = reference();
    let x = deformed(&reference);
    for law in laws() {
        for formulation in formulations() {
            let hex = Hex8::with_formulation(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference, formulation).unwrap();
            let mut out = HexOut::default();
            let n = 2000;
            let t = std::time::Instant::now();
            let mut acc = 0.0;
            for _ in 0..n {
                hex.energy_grad_hess(&x, &alpha0(), &law, &mut out).unwrap();
                acc += out.hess[0][0];
            }
            let us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
            let t = std::time::Instant::now();
            for _ in 0..n {
                acc += hex.energy_grad_full(&x, &alpha0(), &law).unwrap().1[0];
            }
            let us_grad = t.elapsed().as_secs_f64() / n as f64 * 1e6;
            println!(
                "{:12} {formulation:?}: {us:.1} µs per element with the tangent, {us_grad:.2} µs gradient only ({acc:.1})",
                law.law().name()
            );
        }
    }
}

#[test]
fn vector_and_portable_kernels_agree_bit_for_bit() {
    // The public entry takes the AVX2 path where the CPU has it; the portable body must
    // give the same bits (same operations in the same order, no fused multiply-add), so
    // results do not depend on the machine. Exact equality is the claim being tested.
    let reference = reference();
    let x = deformed(&reference);
    for law in laws() {
        for formulation in formulations() {
            let hex = Hex8::with_formulation(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference, formulation).unwrap();
            let (mut fast, mut plain) = (HexFull::default(), HexFull::default());
            hex.energy_grad_hess_full(&x, &alpha0(), &law, &mut fast).unwrap();
            hex.full_body(&x, &alpha0(), &law, &mut plain).unwrap();
            assert_eq!(fast.energy.to_bits(), plain.energy.to_bits());
            assert!(fast
                .grad
                .iter()
                .zip(&plain.grad)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            assert!(fast
                .hess
                .iter()
                .flatten()
                .zip(plain.hess.iter().flatten())
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}

#[test]
fn gradient_only_path_gives_the_tangent_paths_energy_and_gradient() {
    // The same sums in the same order: equal to rounding, for every law and formulation.
    let reference = reference();
    let x = deformed(&reference);
    for law in laws() {
        for formulation in formulations() {
            let hex = Hex8::with_formulation(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference, formulation).unwrap();
            let mut full = HexFull::default();
            hex.energy_grad_hess_full(&x, &alpha0(), &law, &mut full).unwrap();
            let (energy, grad) = hex.energy_grad_full(&x, &alpha0(), &law).unwrap();
            let scale = max_abs(&full.grad);
            assert!(
                (energy - full.energy).abs() <= 1e-14 * full.energy.abs(),
                "{formulation:?}"
            );
            for p in 0..33 {
                assert!((grad[p] - full.grad[p]).abs() <= 1e-13 * scale, "{formulation:?} {p}");
            }
        }
    }
}

/// The reduced force r*(x) at the relaxed modes, from `alpha` as the start.
fn reduced_force(hex: &Hex8, x: &[[f64; 3]; NODES], alpha: &[f64; ALPHA], law: &WallMaterial) -> [f64; 24] {
    let mut relaxed = *alpha;
    hex.relax_alpha(x, &mut relaxed, law, 1e-15).unwrap();
    let mut out = HexOut::default();
    hex.energy_grad_hess(x, &relaxed, law, &mut out).unwrap();
    out.grad
}

/// The distorted Hencky element at its deformed state with relaxed modes, and the
/// condensation frozen there.
fn frozen_at_a_relaxed_state() -> (Hex8, WallMaterial, [[f64; 3]; NODES], [f64; ALPHA], super::FrozenModes) {
    let reference = reference();
    let x0 = deformed(&reference);
    let law = WallMaterial::new(WallLaw::Hencky, 1.0, 0.45).unwrap();
    let hex = Hex8::new(0, [0, 1, 2, 3, 4, 5, 6, 7], &reference).unwrap();
    let mut alpha0 = alpha0();
    hex.relax_alpha(&x0, &mut alpha0, &law, 1e-15).unwrap();
    let mut out = HexOut::default();
    let frozen = hex.energy_grad_hess_frozen(&x0, &alpha0, &law, &mut out).unwrap();
    (hex, law, x0, alpha0, frozen)
}

#[test]
fn frozen_condensation_force_is_second_order_in_the_step() {
    // One step δx from a relaxed state with the matrices frozen there: α_p is the
    // linearised α* (error O(δx²)), so r* = r_x − Aᵀ r_α is the reduced force to O(δx²)
    // at least: a ten times smaller step, at least a hundred times smaller error. (It is
    // O(δx³) here, 1.0e-8 → 1.0e-11: the matrices are exact at x0, and Π is stationary
    // in α, so the error enters as (A(x1) − A(x0))ᵀ r_α.)
    let (hex, law, x0, alpha0, frozen) = frozen_at_a_relaxed_state();
    let mut errors = Vec::new();
    for scale in [1e-3, 1e-4] {
        let x1: [[f64; 3]; NODES] =
            std::array::from_fn(|a| std::array::from_fn(|i| x0[a][i] + scale * ((3 * a + i) as f64 * 0.7).sin()));
        let mut alpha = alpha0;
        let (_, force) = hex.condensed_grad_frozen(&x1, &x0, &mut alpha, &frozen, &law).unwrap();
        let exact = reduced_force(&hex, &x1, &alpha0, &law);
        errors.push(max_abs(&std::array::from_fn::<f64, 24, _>(|p| force[p] - exact[p])));
    }
    assert!(errors[1] < 0.02 * errors[0], "{errors:?}");
}

#[test]
fn frozen_condensation_tracks_the_modes_along_a_path() {
    // N steps δ = D/N along a path that changes the strain by ~5 % (D), all on the
    // matrices of its start. With A frozen a step's prediction misses α* by
    // (A − A_frozen) δ = O(D δ), and the frozen correction contracts the modes' error by
    // q = ‖I − K_αα,frozen⁻¹ K_αα‖ = O(D) < 1; so the error stays at O(D δ) = O(D²/N)
    // instead of accumulating, and halves when N doubles (measured 4.5e-4 → 2.2e-4 of
    // the force). An error that did not contract would grow with N.
    let (hex, law, x0, alpha0, frozen) = frozen_at_a_relaxed_state();
    let path = |t: f64| -> [[f64; 3]; NODES] {
        std::array::from_fn(|a| std::array::from_fn(|i| x0[a][i] * (1.0 + 0.05 * t * ((a + 2 * i) as f64).cos())))
    };
    let end = path(1.0);
    let exact = reduced_force(&hex, &end, &alpha0, &law);
    let scale = max_abs(&exact);
    let mut errors = Vec::new();
    for steps in [50, 100] {
        let (mut alpha, mut last) = (alpha0, x0);
        let mut force = [0.0; 24];
        for k in 1..=steps {
            let x = path(k as f64 / steps as f64);
            force = hex
                .condensed_grad_frozen(&x, &last, &mut alpha, &frozen, &law)
                .unwrap()
                .1;
            last = x;
        }
        errors.push(max_abs(&std::array::from_fn::<f64, 24, _>(|p| force[p] - exact[p])) / scale);
    }
    assert!(errors[1] < 0.6 * errors[0] && errors[0] < 1e-3, "{errors:?}");
}
