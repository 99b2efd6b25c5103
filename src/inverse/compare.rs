//! Model and recording at equal volumes: interpolation of the solved curve, the study's
//! RMS errors, and the weighted least-squares residuals of identification.
//!
//! Between solved volumes V_k < V < V_{k+1} the model's pressure and diameter are cubic
//! Hermite interpolants of the values and the slopes dp/dV, dd/dV that the factored KKT
//! system gives at each solved point (`sensitivity`); the error is O(h⁴) in the increment.
//! Parameter sensitivities are interpolated linearly (O(h²); they enter only the
//! Gauss–Newton Jacobian), except d/dV0 = −d/dV, which is the Hermite slope itself.
//!   Err_p = √(mean (p_model − p_rec)²),  Err_d likewise over samples with a diameter;
//!   residual_i = (model_i − rec_i)/σ, with σ_p, σ_d given or estimated from the
//!   recording's own scatter (second differences: for white noise of std σ on a smooth
//!   curve, Var(x_{i−1} − 2x_i + x_{i+1}) ≈ 6σ²).

use super::recording::Recording;
use super::sensitivity::CurveSensitivities;
use crate::solve::Curve;

/// The model's curve with slopes, ready to be read at any volume within its range.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCurve {
    pub volume_ml: Vec<f64>,
    pub pressure_mmhg: Vec<f64>,
    pub diameter_mm: Vec<f64>,
    pub dp_dv: Vec<f64>,
    pub dd_dv: Vec<f64>,
    /// Per parameter: (path, dp/dθ, dd/dθ) at each solved point.
    pub params: Vec<(String, Vec<f64>, Vec<f64>)>,
    /// The two fluoroscopic views (AP, LAT) whose mean `diameter_mm` is; None for a
    /// curve made without them (unit tests' closed forms).
    pub views: Option<[ViewCurve; 2]>,
    /// The further sections' two views (`observation.extra_sections_mm`, in its order).
    pub extra_sections: Vec<[ViewCurve; 2]>,
}

/// One view's diameter along the curve: values, slopes dd/dV, and dd/dθ per parameter
/// (in the order of `ModelCurve::params`).
#[derive(Debug, Clone, PartialEq)]
pub struct ViewCurve {
    pub diameter_mm: Vec<f64>,
    pub dd_dv: Vec<f64>,
    pub params: Vec<Vec<f64>>,
}

/// One view's diameter at a volume: value, slope in V, derivatives per parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewValue {
    pub diameter_mm: f64,
    pub dd_dv: f64,
    pub dd: Vec<f64>,
}

/// A model value at one volume: value, slope in V, and derivatives per parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Interpolated {
    pub pressure_mmhg: f64,
    pub diameter_mm: f64,
    /// Slopes of the Hermite interpolants, mmHg/ml and mm/ml.
    pub dp_dv: f64,
    pub dd_dv: f64,
    pub dp: Vec<f64>,
    pub dd: Vec<f64>,
    /// (AP, LAT), when the curve has them.
    pub views: Option<[ViewValue; 2]>,
    /// (AP, LAT) of each further section.
    pub extra_sections: Vec<[ViewValue; 2]>,
}

fn hermite(v: f64, v0: f64, v1: f64, (f0, f1): (f64, f64), (s0, s1): (f64, f64)) -> (f64, f64) {
    let h = v1 - v0;
    let t = (v - v0) / h;
    let (t2, t3) = (t * t, t * t * t);
    let value = (2.0 * t3 - 3.0 * t2 + 1.0) * f0
        + (t3 - 2.0 * t2 + t) * h * s0
        + (-2.0 * t3 + 3.0 * t2) * f1
        + (t3 - t2) * h * s1;
    let slope = ((6.0 * t2 - 6.0 * t) * f0
        + (3.0 * t2 - 4.0 * t + 1.0) * h * s0
        + (-6.0 * t2 + 6.0 * t) * f1
        + (3.0 * t2 - 2.0 * t) * h * s1)
        / h;
    (value, slope)
}

impl ModelCurve {
    pub fn new(curve: &Curve, sens: &CurveSensitivities) -> ModelCurve {
        ModelCurve {
            volume_ml: curve.points.iter().map(|p| p.volume_ml).collect(),
            pressure_mmhg: curve.points.iter().map(|p| p.pressure_mmhg).collect(),
            diameter_mm: curve.points.iter().map(|p| p.diameter_mm).collect(),
            dp_dv: sens.dp_dv.clone(),
            dd_dv: sens.dd_dv.clone(),
            params: sens
                .params
                .iter()
                .map(|s| (s.path.clone(), s.pressure_mmhg.clone(), s.diameter_mm.clone()))
                .collect(),
            views: Some([
                ViewCurve {
                    diameter_mm: curve.points.iter().map(|p| p.diameter_ap_mm).collect(),
                    dd_dv: sens.dd_ap_dv.clone(),
                    params: sens.params.iter().map(|s| s.diameter_ap_mm.clone()).collect(),
                },
                ViewCurve {
                    diameter_mm: curve.points.iter().map(|p| p.diameter_lat_mm).collect(),
                    dd_dv: sens.dd_lat_dv.clone(),
                    params: sens.params.iter().map(|s| s.diameter_lat_mm.clone()).collect(),
                },
            ]),
            extra_sections: (0..sens.dd_extra_dv.len())
                .map(|k| {
                    [0, 1].map(|v| ViewCurve {
                        diameter_mm: (curve.points.iter())
                            .map(|p| p.extra_sections.get(k).map_or(f64::NAN, |d| [d.ap_mm, d.lat_mm][v]))
                            .collect(),
                        dd_dv: sens.dd_extra_dv[k][v].clone(),
                        params: sens.params.iter().map(|s| s.extra_sections[k][v].clone()).collect(),
                    })
                })
                .collect(),
        }
    }

    /// Whether parameter `j` is V0, whose derivative is −d/dV (the Hermite slope).
    fn is_v0(&self, j: usize) -> bool {
        self.params[j].0 == "inflation.v0_ml"
    }

    /// Model at `volume_ml`; None outside the solved range.
    pub fn at(&self, volume_ml: f64) -> Option<Interpolated> {
        let v = &self.volume_ml;
        let last = v.len() - 1;
        if volume_ml < v[0] - 1e-9 || volume_ml > v[last] + 1e-9 {
            return None;
        }
        let k = v.partition_point(|&x| x <= volume_ml).clamp(1, last) - 1;
        let (v0, v1) = (v[k], v[k + 1]);
        let (p, dp_dv) = hermite(
            volume_ml,
            v0,
            v1,
            (self.pressure_mmhg[k], self.pressure_mmhg[k + 1]),
            (self.dp_dv[k], self.dp_dv[k + 1]),
        );
        let (d, dd_dv) = hermite(
            volume_ml,
            v0,
            v1,
            (self.diameter_mm[k], self.diameter_mm[k + 1]),
            (self.dd_dv[k], self.dd_dv[k + 1]),
        );
        let w = (volume_ml - v0) / (v1 - v0);
        let lerp = |a: &[f64]| a[k] + w * (a[k + 1] - a[k]);
        let (dp, dd) = self
            .params
            .iter()
            .enumerate()
            .map(|(j, (_, sp, sd))| {
                if self.is_v0(j) {
                    (-dp_dv, -dd_dv)
                } else {
                    (lerp(sp), lerp(sd))
                }
            })
            .unzip();
        let view = |c: &ViewCurve| {
            let (d, dd_dv) = hermite(
                volume_ml,
                v0,
                v1,
                (c.diameter_mm[k], c.diameter_mm[k + 1]),
                (c.dd_dv[k], c.dd_dv[k + 1]),
            );
            let dd = (0..c.params.len())
                .map(|j| if self.is_v0(j) { -dd_dv } else { lerp(&c.params[j]) })
                .collect();
            ViewValue {
                diameter_mm: d,
                dd_dv,
                dd,
            }
        };
        Some(Interpolated {
            pressure_mmhg: p,
            diameter_mm: d,
            dp_dv,
            dd_dv,
            dp,
            dd,
            views: self.views.as_ref().map(|[ap, lat]| [view(ap), view(lat)]),
            extra_sections: self
                .extra_sections
                .iter()
                .map(|[ap, lat]| [view(ap), view(lat)])
                .collect(),
        })
    }
}

/// RMS errors of the study and the residual vector with its Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub err_p_mmhg: f64,
    pub err_d_mm: f64,
    /// Weighted residuals: pressures first, then diameters.
    pub residuals: Vec<f64>,
    /// ∂residual/∂θ_j (rows as residuals).
    pub jacobian: Vec<Vec<f64>>,
    pub samples_outside: usize,
}

/// Noise levels used to weight the residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    pub pressure_mmhg: f64,
    pub diameter_mm: f64,
}

fn second_difference_sigma(values: &[f64]) -> Option<f64> {
    if values.len() < 5 {
        return None;
    }
    let d2: Vec<f64> = values.windows(3).map(|w| w[0] - 2.0 * w[1] + w[2]).collect();
    let mean_sq = d2.iter().map(|d| d * d).sum::<f64>() / d2.len() as f64;
    Some((mean_sq / 6.0).sqrt())
}

impl Noise {
    /// Estimate from the recording's scatter; floors keep the weights finite for a
    /// noise-free (synthetic) recording: 0.01 mmHg and 0.001 mm, far below any transducer.
    pub fn estimate(rec: &Recording) -> Noise {
        let p: Vec<f64> = rec.samples.iter().map(|s| s.pressure_mmhg).collect();
        let d: Vec<f64> = rec.samples.iter().filter_map(|s| s.diameter_mm).collect();
        Noise {
            pressure_mmhg: second_difference_sigma(&p).unwrap_or(1.0).max(0.01),
            diameter_mm: second_difference_sigma(&d).unwrap_or(0.2).max(0.001),
        }
    }

    /// As `estimate`, with the diameter's σ that of one view: the two views' variances
    /// pooled (the mean column's scatter is smaller by √2 and is not what a view's
    /// residual carries). Falls back to `estimate` without views.
    pub fn estimate_views(rec: &Recording) -> Noise {
        let mut noise = Noise::estimate(rec);
        let view = |f: fn(&super::recording::Sample) -> Option<f64>| {
            second_difference_sigma(&rec.samples.iter().filter_map(f).collect::<Vec<_>>())
        };
        if let (Some(ap), Some(lat)) = (view(|s| s.diameter_ap_mm), view(|s| s.diameter_lat_mm)) {
            noise.diameter_mm = (0.5 * (ap * ap + lat * lat)).sqrt().max(0.001);
        }
        noise
    }
}

/// Compare at equal volumes. Samples outside the model's range are skipped and counted.
/// A further section's reading is one more diameter residual (weighted by σ_d), after
/// its sample's mean diameter; sections the model does not place are not compared
/// (`Recording::check_sections` refuses them first).
pub fn compare(model: &ModelCurve, rec: &Recording, noise: Noise) -> Comparison {
    let mut res_p = Vec::new();
    let mut res_d = Vec::new();
    let mut jac_p = Vec::new();
    let mut jac_d = Vec::new();
    let (mut sp, mut sd) = (0.0, 0.0);
    let mut outside = 0;
    for s in &rec.samples {
        let Some(m) = model.at(s.volume_ml) else {
            outside += 1;
            continue;
        };
        let e = m.pressure_mmhg - s.pressure_mmhg;
        sp += e * e;
        res_p.push(e / noise.pressure_mmhg);
        jac_p.push(m.dp.iter().map(|v| v / noise.pressure_mmhg).collect::<Vec<_>>());
        if let Some(d) = s.diameter_mm {
            let e = m.diameter_mm - d;
            sd += e * e;
            res_d.push(e / noise.diameter_mm);
            jac_d.push(m.dd.iter().map(|v| v / noise.diameter_mm).collect::<Vec<_>>());
        }
        for (recorded, section) in s.extra_diameters_mm.iter().zip(&m.extra_sections) {
            if let Some(d) = recorded {
                // The mean of the section's views, as `Interpolated::diameter_mm` is.
                let [ap, lat] = section;
                let e = 0.5 * (ap.diameter_mm + lat.diameter_mm) - d;
                sd += e * e;
                res_d.push(e / noise.diameter_mm);
                jac_d.push(
                    ap.dd
                        .iter()
                        .zip(&lat.dd)
                        .map(|(a, b)| 0.5 * (a + b) / noise.diameter_mm)
                        .collect(),
                );
            }
        }
    }
    let (np, nd) = (res_p.len().max(1) as f64, res_d.len().max(1) as f64);
    res_p.extend(res_d.iter());
    jac_p.extend(jac_d);
    Comparison {
        err_p_mmhg: (sp / np).sqrt(),
        err_d_mm: if nd > 0.0 { (sd / nd).sqrt() } else { f64::NAN },
        residuals: res_p,
        jacobian: jac_p,
        samples_outside: outside,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::recording::Sample;

    #[test]
    fn hermite_reproduces_cubics_exactly() {
        // A cubic is in the Hermite space: value and slope exact up to rounding.
        let f = |v: f64| 2.0 + 0.5 * v - 0.3 * v * v + 0.07 * v * v * v;
        let df = |v: f64| 0.5 - 0.6 * v + 0.21 * v * v;
        let (a, b) = (1.0, 2.5);
        for v in [1.0, 1.3, 1.9, 2.5] {
            let (value, slope) = hermite(v, a, b, (f(a), f(b)), (df(a), df(b)));
            assert!((value - f(v)).abs() < 1e-13 && (slope - df(v)).abs() < 1e-12);
        }
    }

    /// Goal: a further section adds one diameter residual per sample that reads it, with
    /// the mean of its views as value and Jacobian row. Set-up: a flat curve in one
    /// parameter whose further section has views 25 ± 1 mm and derivatives 2 and 4 mm per
    /// unit θ; a recording 0.1 mm above the section at the first sample and without it
    /// at the second. Expected: residuals p, p, then d and the section's at the first
    /// sample, (25 − 25.1)/σ_d = −0.5 with the row (2 + 4)/2/σ_d = 15, then d.
    #[test]
    fn a_further_section_adds_its_own_residual_rows() {
        let flat = |v: f64| vec![v; 3];
        let view = |d: f64, dtheta: f64| ViewCurve {
            diameter_mm: flat(d),
            dd_dv: flat(0.0),
            params: vec![flat(dtheta)],
        };
        let model = ModelCurve {
            volume_ml: vec![70.0, 71.0, 72.0],
            pressure_mmhg: flat(10.0),
            diameter_mm: flat(40.0),
            dp_dv: flat(0.0),
            dd_dv: flat(0.0),
            params: vec![("theta".into(), flat(1.0), flat(0.5))],
            views: None,
            extra_sections: vec![[view(26.0, 2.0), view(24.0, 4.0)]],
        };
        let sample = |v: f64, d2: Option<f64>| Sample {
            time_s: v,
            volume_ml: v,
            pressure_mmhg: 10.0,
            diameter_mm: Some(40.0),
            diameter_ap_mm: None,
            diameter_lat_mm: None,
            extra_diameters_mm: vec![d2],
        };
        let rec = Recording {
            source: "r.csv".into(),
            samples: vec![sample(70.5, Some(25.1)), sample(71.5, None)],
        };
        let noise = Noise {
            pressure_mmhg: 1.0,
            diameter_mm: 0.2,
        };
        let c = compare(&model, &rec, noise);
        assert_eq!(c.residuals.len(), 5);
        assert!((c.residuals[3] - (-0.1 / 0.2)).abs() < 1e-12, "{:?}", c.residuals);
        assert!((c.jacobian[3][0] - 3.0 / 0.2).abs() < 1e-12, "{:?}", c.jacobian);
        assert_eq!([c.residuals[2], c.residuals[4]], [0.0, 0.0]);
        assert!((c.err_d_mm - (0.01f64 / 3.0).sqrt()).abs() < 1e-12, "{}", c.err_d_mm);
    }

    #[test]
    fn noise_estimate_recovers_white_noise_on_a_smooth_curve() {
        // Deterministic pseudo-noise of std 1: the estimate is within 10 % for 2,000
        // samples (the sampling error of a variance over n is about √(2/n) ≈ 3 %,
        // correlations of the second differences widen it).
        let mut state = 12345u64;
        let mut gauss = || {
            let mut u = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (u1, u2) = (u(), u());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let values: Vec<f64> = (0..2000)
            .map(|i| 100.0 * (i as f64 / 2000.0).powi(2) + gauss())
            .collect();
        let sigma = second_difference_sigma(&values).unwrap();
        assert!((sigma - 1.0).abs() < 0.1, "{sigma}");
    }
}
