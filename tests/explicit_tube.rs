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
/// α = 500 /s on the wall (the default 2600 /s, tuned to the balloon, costs ~5 mmHg on this
/// 30 times heavier wall). The balloon's α is left at 2600 /s: every moving node of the
/// lumen cavity is a wall node, so the damping pressure below tests that the wall's α is
/// the one applied.
fn coarse(overrides: &[&str]) -> Problem {
    let mut sets: Vec<String> = [
        "site.tube.n_radial=1",
        "site.tube.n_around=24",
        "site.tube.n_along=15",
        "explicit.fill_bulk_modulus=10",
        "explicit.damping=2600",
        "explicit.wall_damping=500",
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
    damped_mobility(model, settings, curve, |_| 1.0)
}

/// Σ_a α_a m_a |dx_a/dV|² (t/(mm⁴ s)), α_a the damping of node a: the fill pays α_a Q S_a.
fn damped_mobility(
    model: &Model,
    settings: &ExplicitSettings,
    curve: &Curve,
    alpha: impl Fn(usize) -> f64,
) -> Vec<f64> {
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
                    alpha(a) * mass[a] * d / (dv * dv)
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
        let p_d = mpa_to_mmhg(settings.wall_damping * settings.flow * 0.5 * (s[k - 1] + s[k]));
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
    // point (the first output point at 20 mmHg or above), where IE ≈ ∫p dV is smallest.
    // Predicted from S at the first intervals and IE at the taut volume (measured 0.032
    // against 0.033). The start-up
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

/// A stress-free PTS-X405 (16 × 17 quads) inside a 42 mm tube (1 × 16 × 15 hex8): the
/// balloon meets the lumen near 74 ml and presses the tube out to ~43 mm by 80 ml.
const BALLOON_IN_TUBE: &str = r#"
title = "PTS-X405 (stress-free) in a 42 mm tube, coarse"
[balloon]
thickness = 0.039857
profile = [[-34.05, 2.0], [-24.05, 20.0], [24.05, 20.0], [34.05, 2.0]]
n_around = 16
element_length = 6.0
relaxed = true
compression_stiffness = 1e-3
ends = "fixed"
[balloon.ogden]
mu = [-1183.29, 470.70, 789.63]
alpha = [-2.73, -0.74, -4.96]
d = [0.0056, 0.0, 0.0]
[site.tube]
inner_diameter = 42.0
thickness = 1.2
length = 90.0
n_radial = 1
n_around = 16
n_along = 15
[site.contact]
penalty = 10.0
search_radius = 3.0
[inflation]
cavity = "balloon"
v0_ml = 69.75
v_end_ml = 83.41666666666667
increments = 8
[explicit]
time_scale = 1e-5
fill_bulk_modulus = 50.0
"#;

/// Penalty contact against the implicit solver's augmented Lagrangian, at equal volume,
/// once the balloon presses on the tube. The explicit run carries the damping force
/// α m v of every moving node, now including the tube's, 30 times heavier per area than
/// the balloon: the fill pays p_d = α Q S (S over balloon and wall nodes, as in the tube
/// test), and in the contact band the wall's damping load α m_a v_a must come through the
/// contact, so the total contact force exceeds the implicit one by about
/// F_d = α Q Σ_wall m_a (dx_a/dV)·r̂_a (all wall nodes: outside the band they move much
/// less). Other differences: the penalty's penetration (≤ 0.01 mm, against 1e-3 mm for the
/// augmented Lagrangian) moves the balloon out by a few µm at equal volume, negligible
/// against the 1–3 mm of radial growth; inertia, 0.05 mmHg. Tolerances: 15 % of p_d on the
/// pressure and 30 % of F_d plus 0.5 N on the force (S and its wall part from differences
/// over 1.7 ml, where contact spreads along the body between points). Both solvers measure
/// the gap to the smoothed lumen; contact starts at 78.3 ml. Measured (session 3) at 81.7
/// and 83.4 ml: Δp 7.17, 7.21 mmHg against p_d 7.13, 7.35; ΔF 4.80, 4.77 N against F_d
/// 4.42, 4.56 N (the contact force itself: 10.5, 12.6 N explicit, 5.7, 7.9 N implicit).
#[test]
fn balloon_in_tube_contact_carries_the_pressure_and_the_wall_damping() {
    let problem = Problem::from_toml(BALLOON_IN_TUBE, "balloon_in_tube.toml", &[]).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let reference = implicit(&problem, &model);
    let settings = ExplicitSettings::from_problem(&problem);
    let run = explicit(&model, &settings);
    let curve = &run.curve;
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    assert_eq!(curve.points.len(), reference.points.len());
    let mass = Explicit::new(&model, &settings).mass().node.clone();
    let first_wall = model.wall.as_ref().unwrap().first_node;
    let (alpha, wall_alpha) = (settings.damping, settings.wall_damping);
    let s = damped_mobility(&model, &settings, &reference, |a| {
        if a < first_wall {
            alpha
        } else {
            wall_alpha
        }
    });
    let first_contact = reference
        .points
        .iter()
        .position(|p| p.contact.force_n > 0.0)
        .expect("the balloon reaches the tube");
    let mut checked = 0;
    for k in 1..curve.points.len() {
        let (e, i) = (&curve.points[k], &reference.points[k]);
        assert!((e.volume_ml - i.volume_ml).abs() < 1e-6);
        // The interval before point k (the last one's rate; the next is not there at the end).
        let (x0, x1) = (&reference.states[k - 1], &reference.states[k]);
        let dv = ml_to_mm3(i.volume_ml - reference.points[k - 1].volume_ml);
        let radial: f64 = (first_wall..mass.len())
            .map(|a| {
                let r = x1[a][0].hypot(x1[a][1]);
                let d = [x1[a][0] - x0[a][0], x1[a][1] - x0[a][1]];
                mass[a] * (d[0] * x1[a][0] + d[1] * x1[a][1]) / (r * dv)
            })
            .sum();
        let p_d = mpa_to_mmhg(settings.flow * s[k - 1]);
        let f_d = wall_alpha * settings.flow * radial;
        let dp = e.pressure_mmhg - i.pressure_mmhg;
        let df = e.contact.force_n - i.contact.force_n;
        eprintln!(
            "{:.3} ml: Δp {dp:.3} p_d {p_d:.3} mmHg; F {:.3} vs {:.3} N, ΔF {df:.3} F_d {f_d:.3} N; pen {:.2e} mm",
            i.volume_ml, e.contact.force_n, i.contact.force_n, e.contact.max_penetration_mm
        );
        // The balloon hits the wall at ~300 mm/s and the impact rings the tube (measured
        // here: Δp 7.2 and 4.0 mmHg at the first two contact points against p_d 0.4 and
        // 6.0); it decays at α/2 = 1300 /s, e^{−2.6} over the two 1 ms intervals to the
        // points that are checked.
        if k < first_contact + 2 {
            continue;
        }
        checked += 1;
        assert!(
            (dp - p_d).abs() < 0.15 * p_d,
            "at {:.3} ml: Δp {dp:.3}, p_d {p_d:.3}",
            i.volume_ml
        );
        assert!(
            (df - f_d).abs() < 0.3 * f_d + 0.5,
            "at {:.3} ml: ΔF {df:.3} N, F_d {f_d:.3} N",
            i.volume_ml
        );
        assert!(e.contact.max_penetration_mm < 0.02);
    }
    assert!(checked >= 2, "the balloon pressed on the tube at {checked} points");
}
