//! Explicit dynamics of the compliant tube (study test 2, lumen cavity) against the
//! implicit quasi-static solver, on a coarse wall (1 × 24 × 15 hex8 with incompatible
//! modes, 360 elements).
//!
//! The fill is pushed into the lumen; the wall's lumped mass, its hex8 forces and its
//! stable step are the explicit solver's. Goal: the curves agree at equal volume up to the
//! damping pressure, which is predicted here from the implicit solution itself; the
//! kinetic energy once taut is that of the steady inflation; the energy balance closes;
//! and the wall's stable step is sharp.

use sizing::problem::Problem;
use sizing::solve::explicit::Explicit;
use sizing::solve::{run_explicit, ExplicitRun, ExplicitSettings, Failure, ImplicitSettings};
use sizing::units::{ml_to_mm3, mpa_to_mmhg};
use sizing::{solve_implicit, Curve, Model};

/// The coarse tube, default time scale (a 31 ms pump run to 45 ml, stopped at 99.24 mmHg
/// after ~16 ms), a 10 MPa fill (500 times the tube's own volumetric stiffness
/// V dp/dV ≤ 0.02 MPa, so it still imposes the volume, and the curve compared at equal
/// cavity volume does not depend on it; it keeps the step at the wall's limit) and
/// α = 500 /s (the default 2600 /s, tuned to the balloon, costs ~5 mmHg on this 30 times
/// heavier wall).
fn coarse(overrides: &[&str]) -> Problem {
    let mut sets: Vec<String> = [
        "site.tube.n_radial=1",
        "site.tube.n_around=24",
        "site.tube.n_along=15",
        "explicit.fill_bulk_modulus=10",
        "explicit.damping=500",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend(overrides.iter().map(|s| s.to_string()));
    Problem::from_toml(
        include_str!("../problems/tube_compliance.toml"),
        "tube_compliance.toml",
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

/// S(V) = Σ_a m_a |dx_a/dV|² (t/mm⁴) on each interval of the implicit curve, from the
/// difference of its states: the steady inflation at flow Q moves node a at Q dx_a/dV,
/// so its kinetic energy is ½ Q² S and the damping dissipates α Q² S per unit time.
fn mobility(model: &Model, settings: &ExplicitSettings, curve: &Curve) -> Vec<f64> {
    let mass = Explicit::new(model, settings).mass().node.clone();
    curve
        .states
        .windows(2)
        .zip(curve.points.windows(2))
        .map(|(x, p)| {
            let dv = ml_to_mm3(p[1].volume_ml - p[0].volume_ml);
            let free = |a: usize| (0..3).any(|i| model.dofs.equation[3 * a + i].is_some());
            (0..mass.len())
                .filter(|&a| free(a))
                .map(|a| {
                    let d: f64 = (0..3).map(|i| (x[1][a][i] - x[0][a][i]).powi(2)).sum();
                    mass[a] * d / (dv * dv)
                })
                .sum()
        })
        .collect()
}

/// The explicit pressure lies above the implicit one by the damping pressure: the power
/// α Σ m v² that damping takes from the steady inflation must come from the fill,
/// p_d Q = α Q² S, so p_d = α Q S(V) — an energy identity, with S from the implicit
/// solution (`mobility`; at a point, the mean of the two intervals beside it). Predicted
/// 0.7–1.1 mmHg here. What else differs: the inertia of the steady inflation, ρ t dv/dt
/// with the wall slowing from ~200 to ~150 mm/s over 16 ms, 0.03 mmHg; the remains of the
/// start-up (the first two points, within the pump's 1.6 ms start-up and a few decay
/// times 2/α = 4 ms of it, are skipped); S from differences over 0.655 ml where the
/// deformation rate changes by a few % between intervals. Tolerance 0.1 mmHg + 10 % of
/// p_d (measured: Δp within 0.06 mmHg of p_d at every point). The diameter at equal volume is smaller by the share of the damping load the
/// middle carries: of order (p_d/p)(D − D₀) ≤ 0.1 mm; tolerance that bound.
#[test]
fn explicit_and_implicit_tube_curves_differ_by_the_damping_pressure() {
    let problem = coarse(&[]);
    let model = Model::from_problem(&problem).unwrap();
    let reference = implicit(&problem, &model);
    let settings = ExplicitSettings::from_problem(&problem);
    let run = explicit(&model, &settings);
    let curve = &run.curve;
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    assert_eq!(run.step_limit(), "wall");
    // Both stop at the first point at or above 99.24 mmHg.
    let n = curve.points.len().min(reference.points.len());
    assert!(n >= 18 && curve.points.len().abs_diff(reference.points.len()) <= 1);
    let s = mobility(&model, &settings, &reference);
    let mut sum_sq = 0.0;
    for k in 3..n - 1 {
        let (e, i) = (&curve.points[k], &reference.points[k]);
        assert!((e.volume_ml - i.volume_ml).abs() < 1e-6);
        let p_d = mpa_to_mmhg(settings.damping * settings.flow * 0.5 * (s[k - 1] + s[k]));
        let dp = e.pressure_mmhg - i.pressure_mmhg;
        let tol = 0.1 + 0.1 * p_d;
        assert!(
            (dp - p_d).abs() < tol,
            "at {:.3} ml: Δp {dp:.3} mmHg, damping pressure {p_d:.3} (tolerance {tol:.3})",
            i.volume_ml
        );
        let dd = e.diameter_mm - i.diameter_mm;
        eprintln!("{:.3} ml: Δp {dp:.3} p_d {p_d:.3} mmHg, Δd {dd:.4} mm", i.volume_ml);
        let bound = p_d / i.pressure_mmhg * (i.diameter_mm - reference.points[0].diameter_mm);
        assert!(
            dd <= 0.0 && -dd < bound,
            "at {:.3} ml: Δd {dd:.4} mm (bound {bound:.4})",
            i.volume_ml
        );
        sum_sq += dp * dp;
    }
    let rms = (sum_sq / (n - 4) as f64).sqrt();
    assert!(
        rms <= 1.0,
        "RMS Δp {rms} mmHg above the issue's matched-accuracy target"
    );

    // KE once taut is the steady inflation's ½ Q² S; its ratio to IE is largest at the taut
    // threshold (20 mmHg), where IE ≈ ∫p dV is smallest. Predicted from S at the first
    // intervals and IE at the taut volume (measured 0.070 against 0.072). The start-up
    // ringing adds to KE, decayed by e^{−αt/2} ≈ 0.5 by then, and S varies over the first
    // interval by a few %: bounds 0.8 and 1.25 × the prediction.
    let stats = &curve.stats;
    let taut = run.taut_volume_ml.expect("taut");
    let at_taut = run.history.iter().find(|h| h.volume_ml >= taut).unwrap();
    let ke_steady = 0.5 * settings.flow * settings.flow * s[0];
    let predicted = ke_steady / at_taut.internal;
    eprintln!(
        "KE/IE {:.4} (predicted {predicted:.4}), balance {:.2e}, RMS Δp {rms:.3} mmHg",
        stats.max_kinetic_internal_ratio, stats.energy_balance_error
    );
    assert!(
        stats.max_kinetic_internal_ratio < 1.25 * predicted && stats.max_kinetic_internal_ratio > 0.8 * predicted,
        "KE/IE {} against the steady inflation's {predicted}",
        stats.max_kinetic_internal_ratio
    );
    // Energy balance KE + IE + D = W (second order in Δt): largest in the first steps,
    // when the pump's start accelerates the whole wall from rest and the stiffest modes
    // (ωΔt up to 2 × 0.8) hold a share of the small total (1 % measured); then 1e-5.
    // Tolerances: 2 % over the run (the unstable mark is 5 %), 1e-3 at the end.
    assert!(stats.energy_balance_error < 0.02, "{}", stats.energy_balance_error);
    let last = run.history.last().unwrap();
    let end_balance = (last.kinetic + last.internal + last.damping - last.external_work) / last.external_work;
    assert!(end_balance.abs() < 1e-3, "{end_balance}");
}

/// The wall's step bound, max_h λ_max(K*_h)/(m_h/8) by the element eigenvalue theorem, is
/// sharp: with a 1 MPa fill the wall limits the step (10 times below the fill's bound), a
/// Courant factor of 0.95 runs stably, and 1.1 — ωΔt up to 2.2 if the bound is attained,
/// amplified by |g| = 2.4 per step (g + 1/g = 2 − (ωΔt)²) — breaks the energy balance
/// within a few tens of steps. (Measured: even c = 1.0 goes unstable in 16 steps, since
/// the wall stiffens as it thins, so the highest element mode is a global mode to
/// within a few %.)
#[test]
fn the_wall_step_limit_is_sharp() {
    let problem = coarse(&["explicit.fill_bulk_modulus=1"]);
    let model = Model::from_problem(&problem).unwrap();
    let base = ExplicitSettings {
        max_steps: 300,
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
    assert_eq!(stable.step_limit(), "wall");
    assert!(stats.dt_fill_s > 5.0 * stats.dt_wall_s, "{stats:?}");
    assert!(
        matches!(stable.curve.failure, Some(Failure::StepLimit { steps: 300, .. })),
        "{:?}",
        stable.curve.failure
    );
    let unstable = explicit(&model, &ExplicitSettings { courant: 1.1, ..base });
    assert!(
        matches!(unstable.curve.failure, Some(Failure::Unstable { .. })),
        "{:?}",
        unstable.curve.failure
    );
}
