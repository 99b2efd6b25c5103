//! Patch test: x = F X prescribed on the boundary of a distorted 3×3×3 patch, interior
//! nodes and all modes free and started away from the solution. The exact discrete solution
//! is x = F X, α = 0 with the uniform Cauchy stress σ = F S(C) Fᵀ/J, C = FᵀF, at every
//! Gauss point: with α = 0 and uniform F the mode residuals are P : Σ_g s_g ∇̃φ_k = 0
//! (Taylor's correction), θ = J, and the interior nodal forces of a uniform stress cancel.

use super::testing::{box_mesh, Model};
use super::wall::{second_piola, WallLaw, WallMaterial};
use super::Formulation;

const F: [[f64; 3]; 3] = [[1.08, 0.06, -0.03], [0.02, 0.94, 0.05], [0.04, -0.02, 1.03]];

fn apply(f: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|j| f[i][j] * p[j]).sum())
}

/// Uniform Cauchy stress of the law at F.
fn exact_stress(law: &WallMaterial) -> [f64; 6] {
    let col = |j: usize| [F[0][j], F[1][j], F[2][j]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let pairs = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
    let c = pairs.map(|(i, j)| dot(col(i), col(j)));
    let s = second_piola(&law.energy_grad_hess(c).unwrap().grad);
    let sm = [[s[0], s[5], s[4]], [s[5], s[1], s[3]], [s[4], s[3], s[2]]];
    let det = F[0][0] * (F[1][1] * F[2][2] - F[1][2] * F[2][1]) - F[0][1] * (F[1][0] * F[2][2] - F[1][2] * F[2][0])
        + F[0][2] * (F[1][0] * F[2][1] - F[1][1] * F[2][0]);
    let sigma = |i: usize, j: usize| {
        let mut v = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                v += F[i][a] * sm[a][b] * F[j][b];
            }
        }
        v / det
    };
    pairs.map(|(i, j)| sigma(i, j))
}

#[test]
fn distorted_patch_reproduces_a_uniform_finite_stress() {
    let n = 3;
    // Every node displaced by up to 0.15 of the spacing, boundary nodes included.
    let mesh = box_mesh([n; 3], |u| {
        let p = u.map(|v| 3.0 * v);
        let s = (1.7 * p[0] + 2.3 * p[1] + 0.9 * p[2]).sin();
        let t = (0.8 * p[0] - 1.9 * p[1] + 2.6 * p[2]).cos();
        [p[0] + 0.15 * s, p[1] + 0.12 * t, p[2] + 0.1 * s * t]
    });
    let boundary: Vec<bool> = mesh.grid.iter().map(|g| g.iter().any(|&i| i == 0 || i == n)).collect();
    let fixed: Vec<bool> = (0..3 * mesh.nodes.len()).map(|p| boundary[p / 3]).collect();
    for law in WallLaw::ALL {
        let wall = WallMaterial::new(law, 2.0, 0.45).unwrap();
        let sigma = exact_stress(&wall);
        for mean_dilatation in [true, false] {
            let formulation = Formulation {
                incompatible_modes: true,
                mean_dilatation,
            };
            let mut model = Model::new(&mesh, wall, formulation);
            for (a, p) in model.x.iter_mut().enumerate() {
                *p = apply(&F, mesh.nodes[a]);
                if !boundary[a] {
                    p[0] += 0.05;
                    p[1] -= 0.03;
                }
            }
            for (e, alpha) in model.alpha.iter_mut().enumerate() {
                *alpha = std::array::from_fn(|m| 0.01 * ((e + m) as f64).sin());
            }
            let force = vec![0.0; fixed.len()];
            let (_, residual) = model.solve(&fixed, &force);
            let tag = format!("{law}, mean dilatation {mean_dilatation}");
            // Newton converged to rounding: forces ~ E·area = 2 N, rounding ~ 1e-15 of that
            assert!(residual < 1e-11, "{tag}: residual {residual}");
            for (a, p) in model.x.iter().enumerate() {
                let exact = apply(&F, mesh.nodes[a]);
                for i in 0..3 {
                    assert!((p[i] - exact[i]).abs() < 1e-12, "{tag}: node {a}: {p:?} vs {exact:?}");
                }
            }
            for (e, hex) in model.hexes.iter().enumerate() {
                assert!(
                    model.alpha[e].iter().all(|v| v.abs() < 1e-12),
                    "{tag}: α {:?}",
                    model.alpha[e]
                );
                let got = hex
                    .cauchy_stress(&hex.gather(&model.x), &model.alpha[e], &wall)
                    .unwrap();
                for s in got {
                    for k in 0..6 {
                        // stresses ~ 0.1 MPa from O(1) cancellations of terms ~ E: 1e-12 E
                        assert!(
                            (s[k] - sigma[k]).abs() < 2e-12,
                            "{tag}: element {e}: {s:?} vs {sigma:?}"
                        );
                    }
                }
            }
        }
    }
}
