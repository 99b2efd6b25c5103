//! The measurement chain between the simulated balloon and a recording, with exact
//! derivatives: a transducer zero error p0, a compliant filling line C, and a scale
//! error of each fluoroscopic view's calibration ε_AP, ε_LAT.
//!
//!   p_rec = p(V_b) + p0,   V_rec = V_b + C p(V_b),
//!   d_v,rec = (1 + ε_v) d_v(V_b) for the views v = AP, LAT,
//!   d_rec = d(V_b) + (ε_AP d_AP + ε_LAT d_LAT)/2, their mean (d = (d_AP + d_LAT)/2),
//!
//! For a recorded volume V_rec the balloon volume V_b solves f(V) = V + C p(V) − V_rec = 0
//! (Newton on the Hermite model curve; f' = D = 1 + C p' ≥ 1 for C ≥ 0 on a rising curve).
//! Implicit differentiation of f(V_b; θ, C) = 0:
//!   ∂V_b/∂θ = −C (∂p/∂θ)/D,   ∂V_b/∂C = −p/D,
//! so that, with p' = dp/dV and d' = dd/dV at V_b,
//!   ∂p_rec/∂θ = (∂p/∂θ)/D,   ∂d_rec/∂θ = ∂d/∂θ + d' ∂V_b/∂θ,
//!   ∂p_rec/∂C = p' ∂V_b/∂C,  ∂d_rec/∂C = d' ∂V_b/∂C,   ∂p_rec/∂p0 = 1, ∂d_rec/∂p0 = 0,
//!   ∂d_v,rec/∂ε_v = d_v,   ∂d_rec/∂ε_v = d_v/2,   and each view's θ and C derivatives
//!   are the mean's with d_v, d_v' in place of d, d', times (1 + ε_v).
//! A further section s is read through the same views: d_s,rec = ((1 + ε_AP) d_s,AP +
//! (1 + ε_LAT) d_s,LAT)/2, its derivatives the mean of its two views'.
//! A model curve without views (closed-form test curves) reads d_v = d.
//! Below the solved range (a recording that starts before the model's V0) the balloon is
//! slack: the values of the first solved point with zero slopes and zero derivatives,
//! so that every sample always contributes and residual vectors keep their length.

use super::compare::ModelCurve;
use crate::problem::ObservationSpec;

/// Observation parameter paths (`[observation]` in a problem file), in the order of
/// their derivative columns after the model's parameters.
pub const OFFSET_PATH: &str = "observation.pressure_offset_mmhg";
pub const COMPLIANCE_PATH: &str = "observation.line_compliance_ml_per_mmhg";
pub const AP_SCALE_PATH: &str = "observation.ap_scale_error";
pub const LAT_SCALE_PATH: &str = "observation.lat_scale_error";
pub const OBSERVATION_PATHS: [&str; 4] = [OFFSET_PATH, COMPLIANCE_PATH, AP_SCALE_PATH, LAT_SCALE_PATH];

/// The model seen through the measurement chain at one recorded volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// Balloon volume that corresponds to the recorded volume, ml.
    pub balloon_volume_ml: f64,
    pub pressure_mmhg: f64,
    pub diameter_mm: f64,
    /// ∂p_rec/∂θ for the model curve's parameters (in its order), then p0, C, ε_AP, ε_LAT.
    pub dp: Vec<f64>,
    /// ∂d_rec/∂θ likewise.
    pub dd: Vec<f64>,
    /// The recorded views (AP, LAT), columns as `dd`.
    pub views: [ObservedView; 2],
    /// Each further section's recorded mean diameter, columns as `dd`.
    pub extra_sections: Vec<ObservedView>,
}

/// One view's recorded diameter and its derivatives (columns as `Observed::dd`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObservedView {
    pub diameter_mm: f64,
    pub dd: Vec<f64>,
}

/// Model values at a balloon volume, clamped below the solved range (slack balloon) and
/// extended linearly above it (only reached transiently inside the volume iteration).
struct Local {
    p: f64,
    d: f64,
    dp_dv: f64,
    dd_dv: f64,
    dp: Vec<f64>,
    dd: Vec<f64>,
    /// (value, slope, derivatives) of each view.
    views: [(f64, f64, Vec<f64>); 2],
    /// Those of each further section's views.
    extra: Vec<[(f64, f64, Vec<f64>); 2]>,
}

fn local(curve: &ModelCurve, v: f64) -> Local {
    let first = curve.volume_ml[0];
    let last = *curve.volume_ml.last().expect("a curve has a start point");
    let np = curve.params.len();
    if v < first {
        let view = |k: usize| {
            let d = curve
                .views
                .as_ref()
                .map_or(curve.diameter_mm[0], |w| w[k].diameter_mm[0]);
            (d, 0.0, vec![0.0; np])
        };
        return Local {
            p: curve.pressure_mmhg[0],
            d: curve.diameter_mm[0],
            dp_dv: 0.0,
            dd_dv: 0.0,
            dp: vec![0.0; np],
            dd: vec![0.0; np],
            views: [view(0), view(1)],
            extra: (curve.extra_sections.iter())
                .map(|views| views.each_ref().map(|w| (w.diameter_mm[0], 0.0, vec![0.0; np])))
                .collect(),
        };
    }
    let at = curve.at(v.min(last)).expect("inside the solved range");
    let (dp_dv, dd_dv) = (at.dp_dv, at.dd_dv);
    let beyond = (v - last).max(0.0);
    let d = at.diameter_mm + dd_dv * beyond;
    let views = match at.views {
        Some([ap, lat]) => [ap, lat].map(|w| (w.diameter_mm + w.dd_dv * beyond, w.dd_dv, w.dd)),
        None => [(d, dd_dv, at.dd.clone()), (d, dd_dv, at.dd.clone())],
    };
    let extra = (at.extra_sections.into_iter())
        .map(|views| views.map(|w| (w.diameter_mm + w.dd_dv * beyond, w.dd_dv, w.dd)))
        .collect();
    Local {
        p: at.pressure_mmhg + dp_dv * beyond,
        d,
        dp_dv,
        dd_dv,
        dp: at.dp,
        dd: at.dd,
        views,
        extra,
    }
}

/// The model curve observed at recorded volume `v_rec` through `obs`.
pub fn observe(curve: &ModelCurve, v_rec: f64, obs: &ObservationSpec) -> Observed {
    let c = obs.line_compliance_ml_per_mmhg;
    let mut v = v_rec;
    if c != 0.0 {
        v = v_rec - c * local(curve, v_rec).p;
        for _ in 0..30 {
            let l = local(curve, v);
            let f = v + c * l.p - v_rec;
            let df = (1.0 + c * l.dp_dv).max(1e-3);
            let step = f / df;
            v -= step;
            if step.abs() < 1e-13 * v_rec.abs().max(1.0) {
                break;
            }
        }
    }
    let l = local(curve, v);
    let big_d = (1.0 + c * l.dp_dv).max(1e-3);
    // ∂V_b/∂θ per model parameter, then ∂V_b/∂C.
    let dvb: Vec<f64> = l.dp.iter().map(|dpt| -c * dpt / big_d).collect();
    let dvb_dc = -l.p / big_d;
    let eps = [obs.ap_scale_error, obs.lat_scale_error];
    let (d_ap, d_lat) = (l.views[0].0, l.views[1].0);
    // A diameter through the chain: model derivatives `d_theta`, slope `slope`, times
    // `scale`; then p0 (0), C, and the two views' ε columns.
    let chain = |d_theta: &[f64], slope: f64, scale: f64, d_eps: [f64; 2]| -> Vec<f64> {
        let mut out: Vec<f64> = d_theta
            .iter()
            .zip(&dvb)
            .map(|(dt, dv)| scale * (dt + slope * dv))
            .collect();
        out.extend([0.0, scale * slope * dvb_dc, d_eps[0], d_eps[1]]);
        out
    };
    let mut dp: Vec<f64> = l.dp.iter().map(|dpt| dpt / big_d).collect();
    dp.extend([1.0, l.dp_dv * dvb_dc, 0.0, 0.0]);
    let dd = chain(&l.dd, l.dd_dv, 1.0, [0.0, 0.0]);
    // The mean's view terms (ε_v d_v/2) carry the views' own derivatives.
    let dd: Vec<f64> = {
        let ap = chain(&l.views[0].2, l.views[0].1, 0.5 * eps[0], [0.5 * d_ap, 0.0]);
        let lat = chain(&l.views[1].2, l.views[1].1, 0.5 * eps[1], [0.0, 0.5 * d_lat]);
        dd.iter()
            .zip(ap.iter().zip(&lat))
            .map(|(m, (a, b))| m + a + b)
            .collect()
    };
    let view = |views: &[(f64, f64, Vec<f64>); 2], k: usize| {
        let (d, slope, d_theta) = &views[k];
        let mut d_eps = [0.0; 2];
        d_eps[k] = *d;
        ObservedView {
            diameter_mm: (1.0 + eps[k]) * d,
            dd: chain(d_theta, *slope, 1.0 + eps[k], d_eps),
        }
    };
    let extra_section = |views: &[(f64, f64, Vec<f64>); 2]| {
        let (ap, lat) = (view(views, 0), view(views, 1));
        ObservedView {
            diameter_mm: 0.5 * (ap.diameter_mm + lat.diameter_mm),
            dd: ap.dd.iter().zip(&lat.dd).map(|(a, b)| 0.5 * (a + b)).collect(),
        }
    };
    Observed {
        balloon_volume_ml: v,
        pressure_mmhg: l.p + obs.pressure_offset_mmhg,
        diameter_mm: l.d + 0.5 * (eps[0] * d_ap + eps[1] * d_lat),
        dp,
        dd,
        views: [view(&l.views, 0), view(&l.views, 1)],
        extra_sections: l.extra.iter().map(extra_section).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::compare::ViewCurve;

    /// A smooth stiffening curve sampled at 7 points with exact slopes.
    fn curve(theta: f64) -> ModelCurve {
        let vs: Vec<f64> = (0..7).map(|i| 70.0 + 2.0 * i as f64).collect();
        let p = |v: f64| theta * (v - 70.0).powi(2);
        let d = |v: f64| 40.0 + 0.3 * (v - 70.0) + 0.001 * theta * (v - 70.0).powi(3);
        // The views straddle the mean: AP = d + δ, LAT = d − δ, δ = 0.5 + 0.02 θ (V − 70)².
        let view = |sign: f64| ViewCurve {
            diameter_mm: vs
                .iter()
                .map(|&v| d(v) + sign * (0.5 + 0.02 * theta * (v - 70.0).powi(2)))
                .collect(),
            dd_dv: vs
                .iter()
                .map(|&v| 0.3 + 0.003 * theta * (v - 70.0).powi(2) + sign * 0.04 * theta * (v - 70.0))
                .collect(),
            params: vec![vs
                .iter()
                .map(|&v| 0.001 * (v - 70.0).powi(3) + sign * 0.02 * (v - 70.0).powi(2))
                .collect()],
        };
        ModelCurve {
            views: Some([view(1.0), view(-1.0)]),
            extra_sections: Vec::new(),
            pressure_mmhg: vs.iter().map(|&v| p(v)).collect(),
            diameter_mm: vs.iter().map(|&v| d(v)).collect(),
            dp_dv: vs.iter().map(|&v| 2.0 * theta * (v - 70.0)).collect(),
            dd_dv: vs.iter().map(|&v| 0.3 + 0.003 * theta * (v - 70.0).powi(2)).collect(),
            params: vec![(
                "theta".into(),
                vs.iter().map(|&v| (v - 70.0).powi(2)).collect(),
                vs.iter().map(|&v| 0.001 * (v - 70.0).powi(3)).collect(),
            )],
            volume_ml: vs,
        }
    }

    #[test]
    fn observation_derivatives_match_central_differences() {
        let obs = |p0: f64, c: f64| ObservationSpec {
            pressure_offset_mmhg: p0,
            line_compliance_ml_per_mmhg: c,
            ..ObservationSpec::default()
        };
        let (theta, p0, c, v) = (1.7, 2.5, 0.01, 79.3);
        let o = observe(&curve(theta), v, &obs(p0, c));
        // The balloon volume solves V + C p(V) = V_rec.
        assert!((o.balloon_volume_ml + c * (o.pressure_mmhg - p0) - v).abs() < 1e-10);
        let fd = |f: &dyn Fn(f64) -> Observed, x: f64, h: f64| {
            let (a, b) = (f(x + h), f(x - h));
            (
                (a.pressure_mmhg - b.pressure_mmhg) / (2.0 * h),
                (a.diameter_mm - b.diameter_mm) / (2.0 * h),
            )
        };
        let by_theta = fd(&|t| observe(&curve(t), v, &obs(p0, c)), theta, 1e-5);
        let by_p0 = fd(&|x| observe(&curve(theta), v, &obs(x, c)), p0, 1e-5);
        let by_c = fd(&|x| observe(&curve(theta), v, &obs(p0, x)), c, 1e-7);
        // The θ derivative of the model curve is interpolated linearly between solved
        // points (compare.rs); on this curve ∂p/∂θ = (V − 70)² is quadratic, so
        // compare the exact chain rule with its interpolated factor instead: that
        // part is checked where the interpolation is exact, at a solved volume.
        let at_node = observe(&curve(theta), 80.0 + c * 0.0, &obs(p0, 0.0));
        let fd_node = fd(&|t| observe(&curve(t), 80.0, &obs(p0, 0.0)), theta, 1e-5);
        assert!(
            (at_node.dp[0] - fd_node.0).abs() < 1e-6 * fd_node.0.abs(),
            "{at_node:?} {fd_node:?}"
        );
        assert!((at_node.dd[0] - fd_node.1).abs() < 1e-6, "{at_node:?} {fd_node:?}");
        assert!((o.dp[1] - by_p0.0).abs() < 1e-8 && o.dd[1] == 0.0);
        assert!((o.dp[2] - by_c.0).abs() < 1e-5 * by_c.0.abs(), "{} {}", o.dp[2], by_c.0);
        assert!(
            (o.dd[2] - by_c.1).abs() < 1e-5 * by_c.1.abs().max(1e-3),
            "{} {}",
            o.dd[2],
            by_c.1
        );
        // θ with the line compliance on: the interpolated ∂p/∂θ differs from the true
        // one by the linear-interpolation error only (O(h²) of the 2 ml spacing).
        assert!(
            (o.dp[0] - by_theta.0).abs() < 0.05 * by_theta.0.abs(),
            "{} {:?}",
            o.dp[0],
            by_theta
        );
    }

    /// Goal: the views' chain (ε_AP, ε_LAT with the line compliance on) against central
    /// differences, each view and the mean, in every column. At a solved volume the
    /// interpolated θ factor is exact (see above), so every column is held to 1e-6 of
    /// its scale (differences with h = 1e-6 on values ~40 mm: rounding ~1e-10).
    #[test]
    fn view_calibration_derivatives_match_central_differences() {
        let obs = |p0: f64, c: f64, ap: f64, lat: f64| ObservationSpec {
            pressure_offset_mmhg: p0,
            line_compliance_ml_per_mmhg: c,
            ap_scale_error: ap,
            lat_scale_error: lat,
            ..ObservationSpec::default()
        };
        let (theta, p0, c, ap, lat) = (1.7, 2.5, 0.0, 0.03, -0.02);
        let v = 80.0;
        let o = observe(&curve(theta), v, &obs(p0, c, ap, lat));
        let (d, delta) = (40.0 + 3.0 + 0.001 * theta * 1000.0, 0.5 + 0.02 * theta * 100.0);
        assert!((o.views[0].diameter_mm - 1.03 * (d + delta)).abs() < 1e-12);
        assert!((o.views[1].diameter_mm - 0.98 * (d - delta)).abs() < 1e-12);
        assert!((o.diameter_mm - 0.5 * (o.views[0].diameter_mm + o.views[1].diameter_mm)).abs() < 1e-12);
        let values = |o: &Observed| [o.diameter_mm, o.views[0].diameter_mm, o.views[1].diameter_mm];
        let columns = |o: &Observed, j: usize| [o.dd[j], o.views[0].dd[j], o.views[1].dd[j]];
        let h = 1e-6;
        let shifted: [Box<dyn Fn(f64) -> Observed>; 4] = [
            Box::new(|x| observe(&curve(theta + x), v, &obs(p0, c, ap, lat))),
            Box::new(|x| observe(&curve(theta), v, &obs(p0 + x, c, ap, lat))),
            Box::new(|x| observe(&curve(theta), v, &obs(p0, c, ap + x, lat))),
            Box::new(|x| observe(&curve(theta), v, &obs(p0, c, ap, lat + x))),
        ];
        for (f, j) in shifted.iter().zip([0, 1, 3, 4]) {
            let (plus, minus) = (values(&f(h)), values(&f(-h)));
            for (k, exact) in columns(&o, j).iter().enumerate() {
                let fd = (plus[k] - minus[k]) / (2.0 * h);
                assert!(
                    (exact - fd).abs() < 1e-6 * fd.abs().max(1.0),
                    "column {j}, signal {k}: {exact} vs {fd}"
                );
            }
        }
        // The compliance column, off a solved volume (the chain moves V_b off it).
        let o = observe(&curve(theta), 79.3, &obs(p0, 0.01, ap, lat));
        let f = |x: f64| values(&observe(&curve(theta), 79.3, &obs(p0, 0.01 + x, ap, lat)));
        let (plus, minus) = (f(1e-7), f(-1e-7));
        for (k, exact) in columns(&o, 2).iter().enumerate() {
            let fd = (plus[k] - minus[k]) / 2e-7;
            assert!(
                (exact - fd).abs() < 1e-5 * fd.abs().max(1e-3),
                "C, signal {k}: {exact} vs {fd}"
            );
        }
    }

    #[test]
    fn below_the_solved_range_the_balloon_is_slack() {
        let o = observe(&curve(1.0), 65.0, &ObservationSpec::default());
        assert_eq!((o.pressure_mmhg, o.diameter_mm), (0.0, 40.0));
        // θ and C move nothing there, p0 moves p one for one; ε_v moves the mean by d_v/2.
        let n = o.dp.len();
        assert!(o.dp[..n - 2]
            .iter()
            .chain(&o.dd[..n - 2])
            .all(|v| *v == 0.0 || *v == 1.0));
        assert_eq!((o.dd[n - 2], o.dd[n - 1]), (0.5 * 40.5, 0.5 * 39.5));
    }
}
