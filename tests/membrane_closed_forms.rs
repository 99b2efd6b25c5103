//! Verification of the membrane solver against closed-form inflations.
//!
//! Source: the closed forms of `sizing::closed_form` (derived in notes/verification.md).
//! Goal: the volume-controlled Newton solver, the membrane element, the Ogden law and
//! the enclosed-volume constraint together reproduce known pressure–stretch curves.

use sizing::closed_form::{cylinder_pressure, sphere_pressure};
use sizing::material::{MembraneOgden, Ogden};
use sizing::mesh::sphere::{cube_sphere, rigid_body_supports};
use sizing::problem::{EndCondition, Problem};
use sizing::solve::ImplicitSettings;
use sizing::units::mmhg_to_mpa;
use sizing::{solve_implicit, Model};

const H: f64 = 0.05;

fn settings(v_end_ml: f64, increments: usize) -> ImplicitSettings {
    ImplicitSettings::from_problem(&Problem {
        inflation: sizing::problem::InflationSpec {
            v0_ml: 1.0,
            v_end_ml,
            increments,
            ..Default::default()
        },
        ..Problem::default()
    })
}

/// Cube-sphere of radius `r` held against rigid motion only (3-2-1 supports at the
/// poles and the +x point, all compatible with a uniform expansion plus a translation).
fn sphere_model(r: f64, n: usize) -> Model {
    assert!(n.is_multiple_of(2), "the supports need nodes at the face centres");
    let mesh = cube_sphere(r, n);
    let held = rigid_body_supports(&mesh, r);
    let law = MembraneOgden::ptsx405();
    let v_ref_ml = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / 1000.0;
    Model::new(mesh, &held, law, H, v_ref_ml).unwrap()
}

/// Largest relative pressure error over the curve, with the stretch read off the volume.
fn sphere_error(n: usize, end_stretch: f64) -> f64 {
    let r = 10.0;
    let model = sphere_model(r, n);
    let v_end_ml = model.v0_ml * end_stretch.powi(3);
    let curve = solve_implicit(&model, &settings(v_end_ml, 5), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    let law = Ogden::ptsx405();
    curve.points[1..]
        .iter()
        .map(|p| {
            // Stretch of the sphere with the same volume ratio as the mesh.
            let delivered = (p.volume_ml - model.v0_ml) * 1000.0;
            let stretch = ((model.v_ref + delivered) / model.v_ref).cbrt();
            let exact = sphere_pressure(&law, H, r, stretch);
            (mmhg_to_mpa(p.pressure_mmhg) / exact - 1.0).abs()
        })
        .fold(0.0, f64::max)
}

/// Sphere (cube-sphere mesh) inflated to λ = 1.08 against p = 2 H W_1(λ,λ)/(R λ²).
/// Expected: second-order convergence of the pressure error with element size (bilinear
/// membrane on a faceted sphere); at n = 16 per cube edge the error is well under 1 %.
#[test]
fn sphere_pressure_stretch_converges_at_second_order() {
    let law = Ogden::ptsx405();
    // The test is only meaningful on the rising branch of the closed form.
    let p1 = sphere_pressure(&law, H, 10.0, 1.07);
    let p2 = sphere_pressure(&law, H, 10.0, 1.08);
    assert!(p2 > p1);
    let errors: Vec<f64> = [4, 8, 16].iter().map(|&n| sphere_error(n, 1.08)).collect();
    let order1 = (errors[0] / errors[1]).log2();
    let order2 = (errors[1] / errors[2]).log2();
    eprintln!("sphere errors {errors:?}, observed orders {order1:.2} {order2:.2}");
    assert!(errors[2] < 1e-2, "{errors:?}");
    // Second order in h, allowing for pre-asymptotic behaviour on the coarsest mesh.
    assert!(order2 > 1.7 && order2 < 2.5, "observed order {order2}");
}

fn cylinder_problem(n_around: usize) -> Problem {
    let mut p = Problem::default();
    p.balloon.profile = vec![[-30.0, 10.0], [30.0, 10.0]];
    p.balloon.n_around = n_around;
    p.balloon.element_length = 6.0;
    p.balloon.ends = EndCondition::Axial;
    p.balloon.thickness = H;
    p
}

/// Long cylinder with its end rings held axially only: the deformation is exactly a
/// uniform radial expansion of the N-gon prism, so the discrete solution must match
/// p = H W_1(λ, 1)/(λ R cos(π/N)) to the Newton tolerance at every increment.
#[test]
fn cylinder_with_axially_held_ends_matches_closed_form() {
    let n = 24;
    let mut problem = cylinder_problem(n);
    let model = Model::from_problem(&problem).unwrap();
    problem.inflation.v0_ml = model.v_ref / 1000.0;
    problem.inflation.v_end_ml = problem.inflation.v0_ml * 1.12_f64.powi(2);
    problem.inflation.increments = 4;
    let model = Model::from_problem(&problem).unwrap();
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(&problem), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    let law = Ogden::ptsx405();
    let apothem = 10.0 * (std::f64::consts::PI / n as f64).cos();
    for (point, x) in curve.points[1..].iter().zip(&curve.states[1..]) {
        let hoop = (point.volume_ml / model.v0_ml).sqrt();
        let exact = cylinder_pressure(&law, H, apothem, hoop, 1.0);
        let p = mmhg_to_mpa(point.pressure_mmhg);
        // Newton stops at a relative force residual of 1e-9; the pressure inherits an
        // error of that order, amplified by the conditioning of the bordered system.
        assert!((p / exact - 1.0).abs() < 1e-7, "p = {p}, exact {exact} at λ = {hoop}");
        // Uniform expansion: every node at the same radius.
        let radii: Vec<f64> = x.iter().map(|q| q[0].hypot(q[1])).collect();
        let (lo, hi) = radii
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(*r), b.max(*r)));
        assert!((hi - lo) / hi < 1e-7, "radii spread {lo}..{hi}");
    }
}
