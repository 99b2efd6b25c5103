//! Helpers shared by the implicit-vs-explicit benchmarks: RMS differences at equal
//! volume, median explicit runs, table rows, and the implicit curve on fewer increments
//! read through its Hermite interpolant.
//!
//! The Hermite rows: the implicit curve solved with 1/k of the increments, the slopes
//! dp/dV and dd/dV at each solved point from its factored KKT system
//! (`curve_sensitivities` with no parameter: one factorisation and two solves per point),
//! and the cubic Hermite interpolant between points (`compare::ModelCurve`, the model
//! curve that identification and diagnosis compare with a recording) read at the full
//! curve's volumes. Its time is the solve's plus the slopes'; its error against the full
//! curve is O(h⁴) in the increment where the curve is smooth.

use sizing::inverse::compare::ModelCurve;
use sizing::inverse::sensitivity::curve_sensitivities;
use sizing::report::stats::median;
use sizing::solve::{run_explicit, ExplicitRun, ExplicitSettings};
use sizing::{Curve, CurvePoint, Model, Problem};
use std::time::Instant;

pub fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// Linear interpolation of `curve` in volume at `volume_ml`: (pressure, diameter).
pub fn at_volume(curve: &[CurvePoint], volume_ml: f64) -> (f64, f64) {
    let k = curve
        .windows(2)
        .position(|w| w[1].volume_ml >= volume_ml)
        .unwrap_or(curve.len() - 2);
    let (a, b) = (&curve[k], &curve[k + 1]);
    let t = (volume_ml - a.volume_ml) / (b.volume_ml - a.volume_ml);
    (
        a.pressure_mmhg + t * (b.pressure_mmhg - a.pressure_mmhg),
        a.diameter_mm + t * (b.diameter_mm - a.diameter_mm),
    )
}

/// RMS differences (pressure mmHg, diameter mm) of `other` against `reference`.
pub fn rms(reference: &Curve, other: &Curve) -> (f64, f64) {
    let (mut sp, mut sd) = (0.0, 0.0);
    // Only where both curves are: a run stopped at p_stop may end a point earlier.
    let end = other.points.last().map_or(0.0, |p| p.volume_ml) + 1e-9;
    let points: Vec<&CurvePoint> = reference.points[1..].iter().filter(|p| p.volume_ml <= end).collect();
    for p in &points {
        let (pe, de) = at_volume(&other.points, p.volume_ml);
        sp += (pe - p.pressure_mmhg).powi(2);
        sd += (de - p.diameter_mm).powi(2);
    }
    let n = points.len() as f64;
    ((sp / n).sqrt(), (sd / n).sqrt())
}

pub struct Measured {
    pub label: String,
    pub wall_s: f64,
    pub run: ExplicitRun,
    pub rms_p: f64,
    pub rms_d: f64,
}

pub fn explicit_runs(model: &Model, problem: &Problem, runs: usize, reference: &Curve, label: &str) -> Measured {
    let settings = ExplicitSettings::from_problem(problem);
    let all: Vec<ExplicitRun> = (0..runs).map(|_| run_explicit(model, &settings, &mut |_| {})).collect();
    let wall_s = median(all.iter().map(|r| r.curve.stats.wall_s).collect());
    let run = all.into_iter().next().expect("at least one run");
    let (rms_p, rms_d) = rms(reference, &run.curve);
    Measured {
        label: label.to_string(),
        wall_s,
        run,
        rms_p,
        rms_d,
    }
}

/// One explicit run's table row against the implicit wall time.
pub fn row(m: &Measured, implicit_wall: f64) {
    let s = &m.run.curve.stats;
    let dt = |v: f64| {
        if v.is_finite() {
            format!("{v:.3e}")
        } else {
            "–".into()
        }
    };
    println!(
        "| {} | {} | {:.2} | {:.1} | {:.3} | {:.4} | {} | {:.3e} | {} | {} | {} | {:.0} | {:.2e} | {:.1e} |",
        m.label,
        m.run.curve.status(),
        m.wall_s,
        m.wall_s / implicit_wall,
        m.rms_p,
        m.rms_d,
        s.steps,
        s.dt_min_s,
        dt(s.dt_wall_s),
        dt(s.dt_fill_s),
        m.run.step_limit(),
        1e6 * s.assembly_s / s.steps as f64,
        s.max_kinetic_internal_ratio,
        s.energy_balance_error
    );
}

/// The implicit curve of `problem` on `increments` increments with its Hermite slopes.
pub struct HermiteRun {
    pub increments: usize,
    pub curve: Curve,
    pub model_curve: ModelCurve,
    /// Solve and slopes together (median over runs), and the last run's slopes alone, s.
    pub wall_s: f64,
    pub slopes_s: f64,
}

/// `runs` solves of `problem` with `inflation.increments` set to `increments`, each with
/// its slopes; None if the model does not build or the slopes could not be taken (a
/// tangent indefinite beyond the shift ladder).
pub fn hermite_runs(problem: &Problem, increments: usize, runs: usize) -> Option<HermiteRun> {
    let mut problem = problem.clone();
    problem.inflation.increments = increments;
    let model = Model::from_problem(&problem).ok()?;
    let settings = sizing::ImplicitSettings::from_problem(&problem);
    let mut walls = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let curve = sizing::solve_implicit(&model, &settings, &mut |_| {});
        let t = Instant::now();
        let sens = curve_sensitivities(&problem, &model, &curve, &[]).ok()?;
        let slopes_s = t.elapsed().as_secs_f64();
        walls.push(curve.stats.wall_s + slopes_s);
        last = Some((curve, sens, slopes_s));
    }
    let (curve, sens, slopes_s) = last?;
    Some(HermiteRun {
        increments,
        model_curve: ModelCurve::new(&curve, &sens),
        curve,
        wall_s: median(walls),
        slopes_s,
    })
}

/// RMS differences (pressure mmHg, diameter mm) of the Hermite interpolant against
/// `reference` at its volumes after the first, where the interpolant reaches.
pub fn rms_hermite(reference: &Curve, hermite: &ModelCurve) -> (f64, f64) {
    let (mut sp, mut sd, mut n) = (0.0, 0.0, 0usize);
    for p in &reference.points[1..] {
        if let Some(m) = hermite.at(p.volume_ml) {
            sp += (m.pressure_mmhg - p.pressure_mmhg).powi(2);
            sd += (m.diameter_mm - p.diameter_mm).powi(2);
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    ((sp / n).sqrt(), (sd / n).sqrt())
}

/// The Hermite rows against the full implicit curve (`reference`, `implicit_wall` s).
pub fn print_hermite_rows(reference: &Curve, implicit_wall: f64, runs: &[HermiteRun]) {
    println!("| implicit run | increments used | Newton its | wall s (slopes s) | × full implicit | RMS Δp vs full mmHg | RMS Δd vs full mm |");
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| full | {} | {} | {implicit_wall:.3} | 1 | 0 | 0 |",
        reference.stats.increments, reference.stats.newton_iterations
    );
    for h in runs {
        let (p, d) = rms_hermite(reference, &h.model_curve);
        println!(
            "| {} increments + Hermite ({}) | {} | {} | {:.3} ({:.3}) | {:.2} | {p:.4} | {d:.5} |",
            h.increments,
            h.curve.status(),
            h.curve.stats.increments,
            h.curve.stats.newton_iterations,
            h.wall_s,
            h.slopes_s,
            h.wall_s / implicit_wall,
        );
    }
}

/// Each explicit run's time over each Hermite run's (the ratio the target is on,
/// at the explicit run's RMS against the full curve plus the Hermite row's own).
pub fn print_against_hermite(measured: &[Measured], runs: &[HermiteRun]) {
    for h in runs {
        let ratios: Vec<String> = measured
            .iter()
            .map(|m| format!("{} {:.1}x", m.label, m.wall_s / h.wall_s))
            .collect();
        println!(
            "explicit over implicit on {} increments + Hermite: {}",
            h.increments,
            ratios.join("; ")
        );
    }
}
