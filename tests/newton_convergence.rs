//! Newton's method converges quadratically near a solution on a case that stays taut.
//!
//! Source: the relaxed membrane energy is C¹ but not C², so quadratic convergence can
//! only be expected where no Gauss point changes regime: an inflated sphere is taut
//! everywhere. Goal: the tangent assembled from element, material and volume Hessians
//! is the exact Jacobian of the bordered KKT residual. Set-up: cube-sphere R = 10 mm,
//! n = 8, inflated to λ = 1.04, then a fresh 2 % volume step with no predictor.
//! Expected: once the normalised residual e_k is below 1e-2, e_{k+1} ≤ C e_k² with C
//! of order one, i.e. the number of correct digits doubles.

use sizing::material::MembraneOgden;
use sizing::mesh::sphere::{cube_sphere, rigid_body_supports};
use sizing::problem::Problem;
use sizing::solve::implicit::{Newton, State};
use sizing::solve::ImplicitSettings;
use sizing::Model;

fn sphere_model() -> Model {
    let r = 10.0;
    let mesh = cube_sphere(r, 8);
    let held = rigid_body_supports(&mesh, r);
    Model::new(mesh, &held, MembraneOgden::ptsx405(), 0.05, 4.0).unwrap()
}

#[test]
fn newton_residuals_converge_quadratically_on_a_taut_sphere() {
    let model = sphere_model();
    let mut settings = ImplicitSettings::from_problem(&Problem::default());
    // Push to the rounding floor so that several quadratic steps are visible.
    settings.newton_tol = 1e-13;
    settings.volume_tol = 1e-14;
    let mut newton = Newton::new(&model, settings.regularisation);
    let mut state = State {
        u: vec![0.0; model.dofs.n_free],
        pressure: 0.0,
    };
    let v1 = model.v_ref * 1.04f64.powi(3);
    // The first increment leaves the slack reference; its history is not asymptotic.
    let _ = newton.solve_increment(&mut state, v1, v1 - model.v_ref, &settings);
    let v2 = v1 * 1.02;
    let _ = newton.solve_increment(&mut state, v2, v2 - v1, &settings);
    let e: Vec<f64> = newton
        .history
        .iter()
        .map(|h| h.force_residual / h.force_scale)
        .collect();
    eprintln!("normalised residuals {e:?}");
    // e[0] is the previous equilibrium (only the volume is off); skip it.
    let pairs: Vec<(f64, f64)> = e[1..]
        .windows(2)
        .filter(|w| w[0] < 1e-2)
        .map(|w| (w[0], w[1]))
        .collect();
    assert!(pairs.len() >= 2, "too few iterations in the asymptotic range: {e:?}");
    assert!(e.len() <= 6, "converged in {} iterations: {e:?}", e.len() - 1);
    for (a, b) in pairs {
        // C = 10 allows for the fixed 1e-8 shift and the volume row without hiding a
        // linear rate (which would give b ≈ ρ a with ρ ≫ a).
        assert!(b <= 10.0 * a * a, "not quadratic: {a:e} -> {b:e} in {e:?}");
    }
}

/// The wall's incompatible modes are updated once per assembly (α ← α − a − A δx, the
/// Simo–Rifai static-condensation update, `hex8` module doc) instead of being relaxed to
/// r_α = 0: the assembled residual r* = r_x − K_xα K_αα⁻¹ r_α is then not the gradient of
/// a function of x at every iterate, but each global iteration is a full Newton step of
/// the coupled (x, α) system, so the rate must stay quadratic. Set-up: the study's tube
/// (24 × 10 × 2 hexes, Hencky, ν = 0.45) filled by 30 % of its lumen, large strain where
/// the modes carry the bending at the held ends, then a fresh 3 % volume step.
/// Expected: as for the sphere, once e_k < 1e-2, e_{k+1} ≤ C e_k².
#[test]
fn newton_with_one_mode_update_per_iteration_converges_quadratically_on_the_tube() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
    let sets: Vec<String> = ["site.tube.n_around=24", "site.tube.n_along=10", "output.vtk_every=0"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let problem = Problem::load(&path, &sets).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let mut settings = ImplicitSettings::from_problem(&problem);
    // the residual's rounding floor here is ~4e-13 of the internal force (measured), so
    // 2e-12 still leaves two quadratic steps below 1e-2 visible
    settings.newton_tol = 2e-12;
    settings.volume_tol = 1e-14;
    let mut newton = Newton::new(&model, settings.regularisation);
    let mut state = State {
        u: vec![0.0; model.dofs.n_free],
        pressure: 0.0,
    };
    let mut v = model.v_ref;
    for _ in 0..3 {
        let next = v + 0.1 * model.v_ref;
        newton.solve_increment(&mut state, next, next - v, &settings).unwrap();
        v = next;
    }
    let v2 = v * 1.03;
    newton.solve_increment(&mut state, v2, v2 - v, &settings).unwrap();
    let e: Vec<f64> = newton
        .history
        .iter()
        .map(|h| h.force_residual / h.force_scale)
        .collect();
    eprintln!("tube: normalised residuals {e:?}");
    let pairs: Vec<(f64, f64)> = e[1..]
        .windows(2)
        .filter(|w| w[0] < 1e-2 && w[0] > 2e-12)
        .map(|w| (w[0], w[1]))
        .collect();
    assert!(pairs.len() >= 2, "too few iterations in the asymptotic range: {e:?}");
    assert!(e.len() <= 8, "converged in {} iterations: {e:?}", e.len() - 1);
    for (a, b) in pairs {
        // Same C as the sphere: a linear rate from a stale α (b ≈ ρ a) would exceed it
        // as soon as a < ρ/10; the floor term admits the residual's rounding level
        // (~4e-13, measured), which the last step may reach.
        assert!(b <= 10.0 * a * a + 1e-12, "not quadratic: {a:e} -> {b:e} in {e:?}");
    }
}
