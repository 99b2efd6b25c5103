//! Helpers shared by the implicit-vs-explicit benchmarks: RMS differences at equal
//! volume, median explicit runs, table rows.

use sizing::report::stats::median;
use sizing::solve::{run_explicit, ExplicitRun, ExplicitSettings};
use sizing::{Curve, CurvePoint, Model, Problem};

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
