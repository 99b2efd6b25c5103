//! Where a fit's residuals are more than noise: per signal, which volume range, which
//! sign and shape, with tests.
//!
//! For each signal s (pressure; diameter) the weighted residuals r_i = (model − rec)/σ_s
//! at recorded volumes V_i, in volume order, are tested two ways:
//! - χ²: Σ r_i² against χ²_n (the signal's share of the fitted parameters is ignored:
//!   conservative by at most k degrees of freedom); it needs σ right.
//! - Runs (Wald–Wolfowitz) on the signs: with n₊, n₋ signs and n = n₊ + n₋,
//!   E R = 2n₊n₋/n + 1, Var R = 2n₊n₋(2n₊n₋ − n)/(n²(n − 1)); too few runs (z ≪ 0) means
//!   structure. It does not depend on σ.
//!
//! The shape is the least-squares fit of r on Legendre polynomials of the scaled volume
//! x ∈ [−1, 1]: r ≈ c₀ + c₁x + c₂(3x² − 1)/2 (offset, slope, curvature); each coefficient's
//! t = c_j/√[(AᵀA)⁻¹]_jj for unit-variance residuals. The range is the contiguous run of
//! samples with the largest |Σ r_i| (Kadane on r and −r), with z = Σ r_i/√m.
//!
//! A signal's mismatch is significant when the smaller of its two p-values is below
//! α/(2 × number of signals) (Bonferroni over both tests and all signals).

use super::stats::{chi2_sf, normal_cdf};
use crate::inverse::compare::Noise;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// Family-wise level of the mismatch tests.
pub const MISMATCH_ALPHA: f64 = 0.01;

/// One weighted residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    pub signal: Signal,
    pub volume_ml: f64,
    /// (model − recorded)/σ.
    pub weighted: f64,
    /// σ of the signal (mmHg or mm).
    pub sigma: f64,
}

/// A fitted signal; serialised as `pressure`, `diameter`, `diameter_ap`, `diameter_lat`,
/// and `diameter_2`, `diameter_3`, … for the further sections (the recording's columns
/// without their unit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Signal {
    Pressure,
    /// The mean of the two views (a recording without them).
    Diameter,
    /// The AP view's diameter (the section's extent along x).
    DiameterAp,
    /// The LAT view's diameter (extent along y).
    DiameterLat,
    /// The mean diameter of further section k (0-based; `observation.extra_sections_mm[k]`).
    Section(usize),
}

impl Serialize for Signal {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.key())
    }
}

impl Signal {
    /// The distinct signals among `signals`, in the residual vector's order (the main
    /// section's, then the further sections').
    pub fn distinct(signals: impl IntoIterator<Item = Signal>) -> Vec<Signal> {
        let mut out: Vec<Signal> = signals.into_iter().collect();
        out.sort();
        out.dedup();
        out
    }

    /// The machine name (`diagnosis.json`).
    pub fn key(self) -> String {
        match self {
            Signal::Pressure => "pressure".into(),
            Signal::Diameter => "diameter".into(),
            Signal::DiameterAp => "diameter_ap".into(),
            Signal::DiameterLat => "diameter_lat".into(),
            Signal::Section(k) => crate::inverse::recording::extra_section_column(k),
        }
    }

    /// The name a reader sees.
    pub fn name(self) -> String {
        match self {
            Signal::Pressure => "pressure".into(),
            Signal::Diameter => "diameter".into(),
            Signal::DiameterAp => "AP diameter".into(),
            Signal::DiameterLat => "LAT diameter".into(),
            Signal::Section(k) => format!("diameter at section {}", k + 2),
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            Signal::Pressure => "mmHg",
            _ => "mm",
        }
    }
    /// The noise σ that weights this signal (each view, and each further section's one
    /// reading, has the diameter's σ).
    pub fn sigma(self, noise: Noise) -> f64 {
        match self {
            Signal::Pressure => noise.pressure_mmhg,
            _ => noise.diameter_mm,
        }
    }
}

/// A shape term of the residual of one signal, in the signal's unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapeTerm {
    pub value: f64,
    pub t: f64,
}

/// The mismatch of one signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalMismatch {
    pub signal: Signal,
    pub n: usize,
    pub rms_sigma: f64,
    pub chi2: f64,
    pub chi2_p: f64,
    pub runs: usize,
    pub runs_expected: f64,
    pub runs_z: f64,
    pub runs_p: f64,
    /// Model minus recording: c₀ (offset), c₁ (slope over the half range), c₂ (curvature).
    pub offset: ShapeTerm,
    pub slope: ShapeTerm,
    pub curvature: ShapeTerm,
    /// "offset", "slope", "curvature" (largest |t|), or "none".
    pub shape: String,
    /// Volume range (ml) with the largest |Σ r|, its mean residual (signal unit) and z.
    pub range_ml: [f64; 2],
    pub range_mean: f64,
    pub range_z: f64,
    pub significant: bool,
}

/// The mismatch of a fit over all signals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mismatch {
    pub signals: Vec<SignalMismatch>,
    /// Whether any signal's residuals are more than noise (family-wise α).
    pub present: bool,
    pub summary: String,
}

fn runs_test(r: &[f64]) -> (usize, f64, f64, f64) {
    let plus = r.iter().filter(|v| **v > 0.0).count() as f64;
    let minus = r.len() as f64 - plus;
    let n = plus + minus;
    let runs = 1 + r.windows(2).filter(|w| (w[0] > 0.0) != (w[1] > 0.0)).count();
    if plus == 0.0 || minus == 0.0 || n < 3.0 {
        // All one sign: as few runs as possible.
        let p = 0.5f64.powf(n - 1.0);
        return (runs, 1.0, f64::NEG_INFINITY, p);
    }
    let mean = 2.0 * plus * minus / n + 1.0;
    let var = 2.0 * plus * minus * (2.0 * plus * minus - n) / (n * n * (n - 1.0));
    let z = (runs as f64 - mean) / var.max(1e-12).sqrt();
    (runs, mean, z, normal_cdf(z))
}

/// Contiguous range with the largest |Σ r| (start, end inclusive, sum).
fn worst_range(r: &[f64]) -> (usize, usize, f64) {
    let mut best = (0, 0, 0.0f64);
    for sign in [1.0, -1.0] {
        let (mut start, mut sum) = (0, 0.0);
        for (i, v) in r.iter().enumerate() {
            if sum <= 0.0 {
                start = i;
                sum = 0.0;
            }
            sum += sign * v;
            if sum > best.2.abs() {
                best = (start, i, sign * sum);
            }
        }
    }
    best
}

fn shape_fit(volumes: &[f64], r: &[f64], sigma: f64) -> Option<[ShapeTerm; 3]> {
    let (lo, hi) = volumes
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if r.len() < 4 || hi <= lo {
        return None;
    }
    let basis = |v: f64| {
        let x = 2.0 * (v - lo) / (hi - lo) - 1.0;
        Vector3::new(1.0, x, 0.5 * (3.0 * x * x - 1.0))
    };
    let mut ata = Matrix3::zeros();
    let mut atr = Vector3::zeros();
    for (v, ri) in volumes.iter().zip(r) {
        let a = basis(*v);
        ata += a * a.transpose();
        atr += a * *ri;
    }
    let inv = ata.try_inverse()?;
    let c = inv * atr;
    Some(std::array::from_fn(|j| ShapeTerm {
        value: c[j] * sigma,
        t: c[j] / inv[(j, j)].max(1e-300).sqrt(),
    }))
}

fn signal_mismatch(signal: Signal, res: &[&Residual], alpha_each: f64) -> Option<SignalMismatch> {
    if res.is_empty() {
        return None;
    }
    let r: Vec<f64> = res.iter().map(|x| x.weighted).collect();
    let volumes: Vec<f64> = res.iter().map(|x| x.volume_ml).collect();
    let sigma = res[0].sigma;
    let n = r.len();
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    let chi2_p = chi2_sf(chi2, n);
    let (runs, runs_expected, runs_z, runs_p) = runs_test(&r);
    let zero = || ShapeTerm { value: 0.0, t: 0.0 };
    let [offset, slope, curvature] = shape_fit(&volumes, &r, sigma).unwrap_or_else(|| [zero(), zero(), zero()]);
    let significant = chi2_p.min(runs_p) < alpha_each;
    let shape = if significant {
        let named = [("offset", offset.t), ("slope", slope.t), ("curvature", curvature.t)];
        named
            .iter()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map_or("none", |x| x.0)
            .to_string()
    } else {
        "none".into()
    };
    let (a, b, sum) = worst_range(&r);
    let m = (b - a + 1) as f64;
    Some(SignalMismatch {
        signal,
        n,
        rms_sigma: (chi2 / n as f64).sqrt(),
        chi2,
        chi2_p,
        runs,
        runs_expected,
        runs_z,
        runs_p,
        offset,
        slope,
        curvature,
        shape,
        range_ml: [volumes[a], volumes[b]],
        range_mean: sum / m * sigma,
        range_z: sum / m.sqrt(),
        significant,
    })
}

/// Locate the mismatch of residuals (any order; sorted by volume per signal here).
pub fn locate(residuals: &[Residual]) -> Mismatch {
    let mut per_signal = Vec::new();
    for signal in Signal::distinct(residuals.iter().map(|r| r.signal)) {
        let mut res: Vec<&Residual> = residuals.iter().filter(|r| r.signal == signal).collect();
        res.sort_by(|a, b| a.volume_ml.total_cmp(&b.volume_ml));
        per_signal.push((signal, res));
    }
    let n_signals = per_signal.iter().filter(|(_, r)| !r.is_empty()).count().max(1);
    let alpha_each = MISMATCH_ALPHA / (2 * n_signals) as f64;
    let signals: Vec<SignalMismatch> = per_signal
        .iter()
        .filter_map(|(s, r)| signal_mismatch(*s, r, alpha_each))
        .collect();
    let present = signals.iter().any(|s| s.significant);
    let summary = if present {
        signals
            .iter()
            .filter(|s| s.significant)
            .map(|s| {
                let term = match s.shape.as_str() {
                    "offset" => &s.offset,
                    "slope" => &s.slope,
                    _ => &s.curvature,
                };
                format!(
                    "{}: model {} the recording, largest over {:.2}–{:.2} ml (mean {:+.3} {}); shape {} {:+.3} {} (t = {:.1}); runs z = {:.1}, χ²/n = {:.2}",
                    s.signal.name(),
                    if s.range_mean > 0.0 { "above" } else { "below" },
                    s.range_ml[0],
                    s.range_ml[1],
                    s.range_mean,
                    s.signal.unit(),
                    s.shape,
                    term.value,
                    s.signal.unit(),
                    term.t,
                    s.runs_z,
                    s.chi2 / s.n as f64
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    } else {
        "residuals are consistent with the noise in every signal".into()
    };
    Mismatch {
        signals,
        present,
        summary,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residuals(f: impl Fn(f64) -> f64) -> Vec<Residual> {
        // Deterministic ±1 alternation stands in for noise: many runs, χ²/n ≈ 1.
        (0..80)
            .map(|i| {
                let v = 70.0 + 0.15 * i as f64;
                Residual {
                    signal: Signal::Pressure,
                    volume_ml: v,
                    weighted: if i % 2 == 0 { 1.0 } else { -1.0 } + f(v),
                    sigma: 2.0,
                }
            })
            .collect()
    }

    #[test]
    fn noise_is_not_a_mismatch_and_an_offset_is_named() {
        assert!(!locate(&residuals(|_| 0.0)).present);
        let m = locate(&residuals(|_| 1.5));
        let s = &m.signals[0];
        assert!(m.present && s.shape == "offset", "{m:?}");
        assert!(
            (s.offset.value - 3.0).abs() < 1e-9,
            "offset in mmHg: {}",
            s.offset.value
        );
        let m = locate(&residuals(|v| 2.0 * (v - 76.0)));
        assert_eq!(m.signals[0].shape, "slope", "{m:?}");
        let m = locate(&residuals(|v| 1.0 - ((v - 76.0) / 6.0).powi(2) * 3.0));
        assert_eq!(m.signals[0].shape, "curvature", "{m:?}");
    }

    #[test]
    fn the_worst_range_is_where_the_residual_sits() {
        let m = locate(&residuals(|v| if v > 79.0 { -3.0 } else { 0.0 }));
        let s = &m.signals[0];
        assert!(s.range_ml[0] > 78.8 && s.range_mean < 0.0, "{s:?}");
    }
}
