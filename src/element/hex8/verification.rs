//! Locking checks against closed forms, at small loads (strains ≤ 1e-4, so the finite-strain
//! solution differs from linear elasticity by ~1e-4 relative).
//!
//! * Pure bending of a beam, length L, depth h (y), width b (z), end moment as the linear
//!   traction t_x = −E' κ y on x = L, u_x = 0 on x = 0. The elasticity solution is exact
//!   beam theory (y, z from the centroid): u_x = −κ x y and, with free width, E' = E,
//!   u_y = κ (x² + ν (y² − z²))/2, u_z = κ ν y z; in plane strain (u_z = 0 on all nodes,
//!   the wall in a tube), E' = E/(1 − ν²), u_y = κ (x² + ν/(1 − ν) y²)/2. Hence the
//!   relative deflection u_y(L, y, z) − u_y(0, y, z) = κ L²/2 at any (y, z). The supports
//!   (u_x on x = 0, u_y at two nodes of x = 0 differing only in z, u_z at one of them)
//!   admit these fields up to a rigid motion. In plane strain near incompressibility
//!   forces ε_yy = ν/(1 − ν) κ y, i.e. u_y ∝ y², which trilinear shape functions lack:
//!   plain Q1 locks volumetrically there.
//! * Thick-walled cylinder, radii a < b, internal pressure p, plane strain (u_z = 0 on both
//!   faces), quarter ring with symmetry supports (Lamé):
//!   u(r) = (1 + ν)/E · (A (1 − 2ν) r + B/r),  A = p a²/(b² − a²),  B = p a² b²/(b² − a²).

use super::testing::{box_mesh, Model};
use super::wall::{WallLaw, WallMaterial};
use super::Formulation;
use std::f64::consts::FRAC_PI_2;

/// Relative error of the tip deflection under pure bending. `lean`: interior node columns
/// tilt by ±lean element lengths over the depth, alternately (trapezoids).
fn bending_error(formulation: Formulation, nu: f64, n: [usize; 3], lean: f64, plane_strain: bool) -> f64 {
    let (l, h, b, e) = (12.0, 1.2, 1.2, 1.0);
    let e_eff = if plane_strain { e / (1.0 - nu * nu) } else { e };
    let kappa = 2e-5 / h;
    let dx = l / n[0] as f64;
    let mesh = box_mesh(n, |u| {
        let column = (u[0] * n[0] as f64).round() as usize;
        let shift = if column > 0 && column < n[0] {
            lean * dx * (u[1] - 0.5) * if column.is_multiple_of(2) { 1.0 } else { -1.0 }
        } else {
            0.0
        };
        [l * u[0] + shift, h * (u[1] - 0.5), b * u[2]]
    });
    let law = WallMaterial::new(WallLaw::Hencky, e, nu).unwrap();
    let mut model = Model::new(&mesh, law, formulation);
    let dofs = 3 * mesh.nodes.len();
    let mut fixed = vec![false; dofs];
    let mut force = vec![0.0; dofs];
    let node = |i: usize, j: usize, k: usize| mesh.grid.iter().position(|g| *g == [i, j, k]).unwrap();
    for (a, g) in mesh.grid.iter().enumerate() {
        fixed[3 * a] |= g[0] == 0;
        fixed[3 * a + 2] |= plane_strain;
    }
    fixed[3 * node(0, 0, 0) + 1] = true;
    fixed[3 * node(0, 0, 0) + 2] = true;
    fixed[3 * node(0, 0, n[2]) + 1] = true;
    // consistent forces of the linear traction q(y) = −E' κ y on each end-face rectangle:
    // ∫N q dy = Δy (2 q0 + q1)/6 at y0, Δy (q0 + 2 q1)/6 at y1; ∫N dz = Δz/2
    let dz = b / n[2] as f64;
    for j in 0..n[1] {
        for k in 0..n[2] {
            let (y0, y1) = (mesh.nodes[node(n[0], j, k)][1], mesh.nodes[node(n[0], j + 1, k)][1]);
            let (q0, q1) = (-e_eff * kappa * y0, -e_eff * kappa * y1);
            for kk in [k, k + 1] {
                force[3 * node(n[0], j, kk)] += (y1 - y0) * (2.0 * q0 + q1) / 6.0 * dz / 2.0;
                force[3 * node(n[0], j + 1, kk)] += (y1 - y0) * (q0 + 2.0 * q1) / 6.0 * dz / 2.0;
            }
        }
    }
    model.solve(&fixed, &force);
    let tip = node(n[0], 0, 0);
    let exact = kappa * l * l / 2.0;
    (model.x[tip][1] - mesh.nodes[tip][1] - exact) / exact
}

/// Relative error of the mean radial displacement of the inner surface of the pressurised
/// ring; `jitter` moves interior nodes by up to about a quarter element (times jitter).
fn lame_error(formulation: Formulation, nu: f64, jitter: f64) -> f64 {
    let (a, b, t, e) = (5.0, 10.0, 1.0, 1.0);
    let p = 1e-4 * e;
    let n = [4, 12, 1];
    let mesh = box_mesh(n, |u| {
        let j = if u[0] > 0.0 && u[0] < 1.0 && u[1] > 0.0 && u[1] < 1.0 {
            jitter
        } else {
            0.0
        };
        let r = a + (b - a) * (u[0] + j * 0.06 * (17.0 * u[1] + 5.0 * u[0]).sin());
        let th = FRAC_PI_2 * (u[1] + j * 0.02 * (13.0 * u[0] + 7.0 * u[1]).cos());
        [r * th.cos(), r * th.sin(), t * u[2]]
    });
    let law = WallMaterial::new(WallLaw::Hencky, e, nu).unwrap();
    let mut model = Model::new(&mesh, law, formulation);
    let dofs = 3 * mesh.nodes.len();
    let mut fixed = vec![false; dofs];
    let mut force = vec![0.0; dofs];
    for (k, g) in mesh.grid.iter().enumerate() {
        fixed[3 * k + 2] = true;
        fixed[3 * k + 1] |= g[1] == 0;
        fixed[3 * k] |= g[1] == n[1];
    }
    let node = |i: usize, j: usize, k: usize| mesh.grid.iter().position(|g| *g == [i, j, k]).unwrap();
    // a flat inner face (chord × t) under uniform pressure: p A/4 per node, along the
    // outward radial direction at the chord's middle
    for j in 0..n[1] {
        let th = FRAC_PI_2 * (j as f64 + 0.5) / n[1] as f64;
        let share = p * 2.0 * a * (0.5 * FRAC_PI_2 / n[1] as f64).sin() * t / 4.0;
        for k in 0..=1 {
            for jj in [j, j + 1] {
                force[3 * node(0, jj, k)] += share * th.cos();
                force[3 * node(0, jj, k) + 1] += share * th.sin();
            }
        }
    }
    model.solve(&fixed, &force);
    let inner: Vec<usize> = (0..mesh.nodes.len()).filter(|&k| mesh.grid[k][0] == 0).collect();
    let radial = |k: usize| {
        let (x0, x1) = (mesh.nodes[k], model.x[k]);
        ((x1[0] - x0[0]) * x0[0] + (x1[1] - x0[1]) * x0[1]) / a
    };
    let u = inner.iter().map(|&k| radial(k)).sum::<f64>() / inner.len() as f64;
    let big_a = p * a * a / (b * b - a * a);
    let exact = (1.0 + nu) / e * (big_a * (1.0 - 2.0 * nu) * a + big_a * b * b / a);
    (u - exact) / exact
}

const ALL: [(&str, Formulation); 3] = [
    ("plain Q1", Formulation::PLAIN),
    ("Q1/P0", Formulation::MEAN_DILATATION),
    ("modes", Formulation::INCOMPATIBLE_MODES),
];

#[test]
fn near_incompressible_bending_locks_plain_q1_but_not_the_default_element() {
    let nu = 0.4999;
    for plane_strain in [true, false] {
        for (n, lean) in [
            ([10, 1, 1], 0.0),
            ([10, 2, 1], 0.0),
            ([10, 2, 1], 0.1),
            ([10, 2, 1], 0.5),
        ] {
            let errors = ALL.map(|(_, f)| bending_error(f, nu, n, lean, plane_strain));
            println!(
                "bending ν = {nu}{}, mesh {n:?}, lean {lean}: {}",
                if plane_strain { " plane strain" } else { "" },
                ALL.iter()
                    .zip(&errors)
                    .map(|((name, _), e)| format!("{name} {:+.1} %", 100.0 * e))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            // plain Q1: volumetric locking under plane strain (u_y ∝ y² missing), shear
            // locking with free width (the width takes the Poisson strain, so only ~50 %)
            let locked = if plane_strain { -0.9 } else { -0.45 };
            assert!(errors[0] < locked, "{n:?} {lean}: plain {}", errors[0]);
            // Rectangles: the modes span the exact field (x², y², z² in u_y), so only the
            // 1e-5 nonlinearity remains. Trapezoids: the modes no longer span it; a tilt
            // of 0.1 element lengths over the depth costs a few per cent.
            let tolerance = if lean == 0.0 {
                1e-3
            } else if lean <= 0.1 {
                0.05
            } else {
                1.0
            };
            assert!(errors[2].abs() < tolerance, "{n:?} {lean}: modes {}", errors[2]);
        }
    }
}

#[test]
fn pressurised_thick_cylinder_matches_lame() {
    for nu in [0.3, 0.49, 0.4999] {
        for jitter in [0.0, 1.0] {
            let errors = ALL.map(|(_, f)| lame_error(f, nu, jitter));
            println!(
                "Lamé ν = {nu}, jitter {jitter}: {}",
                ALL.iter()
                    .zip(&errors)
                    .map(|((name, _), e)| format!("{name} {:+.2} %", 100.0 * e))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            // 4 × 12 elements on a quarter ring: polygonal boundary (chord sag 0.2 %) and
            // the 1/r field on four elements give about 1 %, independently of ν if nothing
            // locks.
            assert!(errors[1].abs() < 0.02 && errors[2].abs() < 0.02, "ν = {nu}: {errors:?}");
            if nu > 0.49 {
                assert!(errors[0] < -0.5, "plain Q1 should lock: {errors:?}");
            }
        }
    }
}

#[test]
fn modes_with_mean_dilatation_have_spurious_zero_energy_modes() {
    // θ only sees the element mean of the volume change and the isochoric part only C̄,
    // so a zero-mean local dilatation built from a bending field and the normal modes,
    // e.g. u = η (ξ, 0, ζ) with α_η = (0, η-mode, 0) (strain η I), costs nothing: three
    // such modes per element. On this beam they make Newton fail to converge or
    // produce a near-singular system; the default (modes without mean dilatation) is used.
    let both = Formulation {
        incompatible_modes: true,
        mean_dilatation: true,
    };
    let mesh = box_mesh([1, 1, 1], |u| u.map(|v| 1.2 * v));
    let law = WallMaterial::new(WallLaw::Hencky, 1.0, 0.3).unwrap();
    for (f, zeros) in [
        (Formulation::INCOMPATIBLE_MODES, 6),
        (Formulation::MEAN_DILATATION, 6),
        (both, 9),
    ] {
        let model = Model::new(&mesh, law, f);
        let hex = &model.hexes[0];
        let mut out = super::HexOut::default();
        hex.energy_grad_hess(&hex.gather(&model.x), &[0.0; 9], &law, &mut out)
            .unwrap();
        let k = nalgebra::DMatrix::from_fn(24, 24, |i, j| out.hess[i][j]);
        let eig = k.symmetric_eigenvalues();
        // rigid modes give |λ| ~ 1e-16; the softest physical mode is ~ μ V^(1/3) = 0.5
        let count = eig.iter().filter(|v| v.abs() < 1e-10).count();
        assert_eq!(count, zeros, "{f:?}: {eig}");
    }
}
