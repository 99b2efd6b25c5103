//! Explicit dynamics against the implicit quasi-static solver on a coarse free inflation.
//!
//! Source: study test 1 (free inflation, ends held) on the 16 × 17 mesh (272 quads). Goal:
//! the explicit run is quasi-static (its curve is the implicit one up to the damping
//! force it needs, and its kinetic energy is small against the internal energy once the
//! balloon is taut), its energy balance closes, and its stable step is sharp.

use sizing::problem::Problem;
use sizing::solve::{run_explicit, ExplicitRun, ExplicitSettings, Failure, ImplicitSettings};
use sizing::units::{ml_to_mm3, mpa_to_mmhg};
use sizing::{solve_implicit, Curve, Model};

/// The coarse balloon with an 8.3 ms inflation (time_scale 1e-5) and a 50 MPa fill.
/// K_f = 50 MPa is still 230 times the balloon's own volumetric stiffness
/// V dp/dV ≈ 0.22 MPa (330 mmHg over 13.8 ml of 70 ml), so the fill still imposes the
/// volume (it is compressed by p/K_f ≤ 0.09 %), and the curve p(V) compared at equal
/// cavity volume does not depend on K_f; it keeps the step at the membrane's limit.
fn coarse(overrides: &[&str]) -> Problem {
    let mut sets: Vec<String> = [
        "balloon.n_around=16",
        "balloon.element_length=6",
        "explicit.time_scale=1e-5",
        "explicit.fill_bulk_modulus=50",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend(overrides.iter().map(|s| s.to_string()));
    Problem::from_toml(
        include_str!("../problems/ptsx405_free.toml"),
        "ptsx405_free.toml",
        &sets,
    )
    .unwrap()
}

fn implicit(problem: &Problem, model: &Model) -> Curve {
    let curve = solve_implicit(model, &ImplicitSettings::from_problem(problem), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    curve
}

fn explicit(model: &Model, settings: &ExplicitSettings) -> ExplicitRun {
    run_explicit(model, settings, &mut |_| {})
}

/// The curves agree at equal cavity volume up to the damping force, which is physics, not
/// error: mass-proportional damping α m v on a wall moving outward at speed v costs the
/// fill a pressure ρ H α v on top of the quasi-static one, so the explicit pressure lies
/// *above* the implicit one by about ρ H α v̂ (v̂ the body's largest radial speed, from
/// the implicit curve's dD/dV and the pump's flow: 0.32 mmHg here; measured differences
/// 0.17–0.26 mmHg, less because the cones and necks move slower). The tolerance is twice
/// that (the wall speed varies over the surface and in time) plus 0.1 mmHg for what else
/// differs: inertia of the steady inflation ρ H dv/dt ≈ 0.01 mmHg, and the remains of the
/// start-up ringing (decayed by e^{−αt/2}). The diameter difference follows from a load
/// difference of order ρ H α v̂ / p ≈ 1e-3 of the pressure that widened the balloon by
/// 4.9 mm: ~0.005 mm; tolerance 0.02 mm.
#[test]
fn explicit_and_implicit_curves_agree_up_to_the_damping_force() {
    let problem = coarse(&[]);
    let model = Model::from_problem(&problem).unwrap();
    let reference = implicit(&problem, &model);
    let settings = ExplicitSettings::from_problem(&problem);
    let run = explicit(&model, &settings);
    let curve = &run.curve;
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    assert_eq!(curve.points.len(), reference.points.len());

    let max_dd_dv = reference
        .points
        .windows(2)
        .map(|w| (w[1].diameter_mm - w[0].diameter_mm) / ml_to_mm3(w[1].volume_ml - w[0].volume_ml))
        .fold(0.0, f64::max);
    let speed = 0.5 * max_dd_dv * settings.flow;
    let damping_pressure = mpa_to_mmhg(model.density * model.thickness * settings.damping * speed);
    assert!(damping_pressure > 0.2 && damping_pressure < 0.5, "{damping_pressure}");
    let tol_p = 2.0 * damping_pressure + 0.1;

    let mut sum_sq = 0.0;
    for (e, i) in curve.points.iter().zip(&reference.points).skip(1) {
        // Output points are interpolated onto the implicit volumes: equal to rounding.
        assert!(
            (e.volume_ml - i.volume_ml).abs() < 1e-6,
            "{} vs {}",
            e.volume_ml,
            i.volume_ml
        );
        let dp = e.pressure_mmhg - i.pressure_mmhg;
        assert!(
            dp > 0.0 && dp < tol_p,
            "at {:.2} ml: Δp = {dp:.3} mmHg (tolerance {tol_p:.3})",
            i.volume_ml
        );
        let dd = e.diameter_mm - i.diameter_mm;
        assert!(dd.abs() < 0.02, "at {:.2} ml: Δd = {dd:.4} mm", i.volume_ml);
        sum_sq += dp * dp;
    }
    let rms = (sum_sq / (curve.points.len() - 1) as f64).sqrt();
    assert!(
        rms <= 1.0,
        "RMS Δp {rms} mmHg above the issue's matched-accuracy target"
    );

    // Quasi-static: once taut (the first output point with the fill at 20 mmHg or above)
    // KE/IE stays below 10 %, the usual guideline for quasi-static explicit runs (measured
    // 0.012; 0.061 when the step that crossed 20 mmHg counted, before the test moved to
    // output points). Its largest value is at the taut point, where the steady inflation's
    // ½ m v̂² meets the smallest IE; IE then grows as p² while KE stays, so by the end KE/IE
    // is below 1e-3 (measured 3.6e-5).
    let stats = &curve.stats;
    eprintln!("KE/IE {:.4}", stats.max_kinetic_internal_ratio);
    assert!(run.taut_volume_ml.is_some());
    assert!(
        stats.max_kinetic_internal_ratio > 0.0 && stats.max_kinetic_internal_ratio < 0.1,
        "{}",
        stats.max_kinetic_internal_ratio
    );
    let last = run.history.last().unwrap();
    assert!(last.kinetic / last.internal < 1e-3, "{}", last.kinetic / last.internal);
    // Energy balance KE + IE + D = W: central differences with trapezoidal work are
    // second order, an error O((ωΔt)²/4) of the energy in each mode. The largest relative
    // error (0.3 % measured) comes in the first half millisecond, when the pump's start
    // has put a share of the small total energy into fast modes (wall against fill, and
    // the stiffest membrane modes, ωΔt up to 2 × 0.8); later the energy sits in the slow
    // inflation and the error falls to 2e-7 at the end. Tolerances: 2 % over the run (the
    // unstable mark is 5 %), 1e-3 at the end.
    assert!(stats.energy_balance_error < 0.02, "{}", stats.energy_balance_error);
    let end_balance = (last.kinetic + last.internal + last.damping - last.external_work) / last.external_work;
    assert!(end_balance.abs() < 1e-3, "{end_balance}");
    // Steps: the run lasts the inflation time (plus half the pump's start-up) at a step
    // between the smallest and the largest used.
    let time = stats.simulated_time_s;
    assert!(time / stats.dt_max_s <= stats.steps as f64 + 1.0 && stats.steps as f64 <= time / stats.dt_min_s + 1.0);
    assert!(stats.dt_min_s <= 0.8 * stats.dt_membrane_s.min(stats.dt_fill_s));
}

/// The stable step of the fill, λ_fill = (K_f/V) Σ (∂V/∂x_i)²/m_i, is an eigenvalue, not
/// an estimate: with water (K_f = 2200 MPa) it limits the step 5.7 times below the
/// membrane's, and a Courant factor of 1.1 on the combined bound (whose membrane part
/// adds 3 % to λ) makes the breathing mode of wall against fill unstable: ωΔt ≥ 2.17,
/// and central differences amplify such a mode by |g| = 2.26 per step
/// (g + 1/g = 2 − (ωΔt)²), so it breaks the energy balance within a few hundred steps
/// (the run stops as unstable), while 0.95 runs on.
#[test]
fn the_fill_step_limit_is_sharp() {
    let problem = coarse(&["explicit.fill_bulk_modulus=2200"]);
    let model = Model::from_problem(&problem).unwrap();
    let base = ExplicitSettings {
        max_steps: 3000,
        ..ExplicitSettings::from_problem(&problem)
    };
    let stable = explicit(
        &model,
        &ExplicitSettings {
            courant: 0.95,
            ..base.clone()
        },
    );
    let stats = &stable.curve.stats;
    assert!(stats.dt_membrane_s > 5.0 * stats.dt_fill_s, "{stats:?}");
    assert_eq!(stable.step_limit(), "fill");
    assert!(
        matches!(stable.curve.failure, Some(Failure::StepLimit { steps: 3000, .. })),
        "{:?}",
        stable.curve.failure
    );
    let last = stable.history.last().unwrap();
    assert!(last.kinetic.is_finite() && last.kinetic < last.external_work);
    let unstable = explicit(&model, &ExplicitSettings { courant: 1.1, ..base });
    assert!(
        matches!(unstable.curve.failure, Some(Failure::Unstable { .. })),
        "{:?}",
        unstable.curve.failure
    );
}

/// Selective mass scaling adds mass only where an element's own step is below the target,
/// reaches the target there, and reports the added mass.
#[test]
fn selective_mass_scaling_reaches_its_target_step() {
    let problem = coarse(&["explicit.fill_bulk_modulus=1"]);
    let model = Model::from_problem(&problem).unwrap();
    let plain = ExplicitSettings {
        max_steps: 1,
        ..ExplicitSettings::from_problem(&problem)
    };
    let before = explicit(&model, &plain).curve.stats;
    let target = 2.0 * before.dt_membrane_s * plain.courant;
    let scaled = explicit(
        &model,
        &ExplicitSettings {
            target_dt: target,
            ..plain
        },
    )
    .curve
    .stats;
    assert!(scaled.added_mass_fraction > 0.0, "{scaled:?}");
    // Element by element the scaled step is the target; the global membrane bound is the
    // largest element bound, so it reaches it too (to the rounding of the eigenvalues).
    assert!(
        (scaled.dt_membrane_s * plain.courant / target - 1.0).abs() < 1e-9,
        "{scaled:?}"
    );
}
