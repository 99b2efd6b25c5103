//! A membrane cylinder inflated against a rigid cylinder: contact forces balance the
//! pressure on the contact band.
//!
//! Source: virtual work of the uniform radial expansion of the N-gon prism (the revolved
//! mesh): with vertex radius ρ, V = A(ρ) L, dV/dρ = 2V/ρ, and the free membrane's pressure
//! at hoop stretch λ = ρ/R is p_free = H W_1(λ, 1)/(λ R cos(π/N)) (closed_form). In contact
//!   p dV/dρ = dΠ/dρ + F_c   ⇒   F_c = (p − p_free(λ)) · 2V/ρ,
//! F_c the sum of the nodal contact forces. Set-up: R = 10 mm, L = 60 mm, 24 around, ends
//! held axially only, H = 0.05 mm; rigid cylinder through the vertices at R_c = 10.5 mm,
//! penalty 1e3 N/mm per node of mean area; inflated to λ_V = 1.051, just beyond first
//! contact at 1.05 (all further volume comes from penetration: the ends hold λz = 1).
//! Expected: the identity to the Newton tolerance, every node at the same radius (set by
//! the volume: 10.51 mm), and the pressure well above the free membrane's.

mod common;
use sizing::closed_form::cylinder_pressure;
use sizing::material::Ogden;
use sizing::units::mmhg_to_mpa;

#[test]
fn contact_force_balances_the_pressure_on_the_contact_band() {
    let base = common::problem(
        "ptsx405_free.toml",
        &common::sets(&[&common::CYLINDER_BALLOON[..], &["output.vtk_every=0"]].concat()),
    );
    let v_ref = sizing::Model::from_problem(&base).unwrap().v_ref / 1000.0;
    let mut problem = base.clone();
    problem.inflation.v0_ml = v_ref;
    problem.inflation.v_end_ml = v_ref * 1.051f64.powi(2);
    problem.inflation.increments = 6;
    problem.contact = Some(sizing::problem::ContactSpec {
        rigid_cylinder_radius: 10.5,
        penalty: 1e3,
    });
    let (model, curve) = common::solve(&problem);
    let end = curve.points.last().unwrap();
    let x = curve.states.last().unwrap();
    let radii: Vec<f64> = x.iter().map(|p| p[0].hypot(p[1])).collect();
    let rho = radii.iter().sum::<f64>() / radii.len() as f64;
    // Uniform by symmetry, to the solver's tolerance.
    let spread = radii.iter().fold(0.0f64, |m, r| m.max((r - rho).abs()));
    assert!(
        spread < 1e-7 * rho,
        "radius spread {spread} around {rho}, curve {:?}",
        curve.points.last()
    );
    // With both ends held axially the volume alone sets the radius (V = A(ρ) L): the
    // nodes are pushed 0.01 mm into the penalty, and the pressure carries the rest.
    assert!((rho / 10.51 - 1.0).abs() < 1e-9, "ρ = {rho}");
    let penalty = 1e3;
    let areas = model.nodal_areas();
    let mean_area = areas.iter().sum::<f64>() / areas.len() as f64;
    let contact_force: f64 = radii
        .iter()
        .zip(&areas)
        .map(|(r, a)| penalty * a / mean_area * (r - 10.5).max(0.0))
        .sum();
    let volume = model.enclosed_volume(x);
    let n = 24.0;
    let lambda = rho / 10.0;
    let p_free = cylinder_pressure(
        &Ogden::ptsx405(),
        0.05,
        10.0 * (std::f64::consts::PI / n).cos(),
        lambda,
        1.0,
    );
    let p = mmhg_to_mpa(end.pressure_mmhg);
    // A penetration of 0.01 mm at 1e3 N/mm per node gives p − p_free = F_c ρ/(2V) of
    // order 0.5 MPa, several times p_free; 1.5× only asserts that contact is active.
    assert!(
        p > 1.5 * p_free,
        "contact should carry a good part of the pressure: p {p}, free {p_free}"
    );
    let balance = (p - p_free) * 2.0 * volume / rho;
    // Newton's relative tolerance 1e-9 on forces of this size, amplified by the
    // subtraction p − p_free (about 2×): 1e-7 relative is a safe bound.
    assert!(
        (contact_force / balance - 1.0).abs() < 1e-7,
        "contact {contact_force} N vs {balance} N"
    );
}
