//! The measurement chain between the simulated balloon and a recording, with exact
//! derivatives: a transducer zero error p0 and a compliant filling line C.
//!
//!   p_rec = p(V_b) + p0,   d_rec = d(V_b),   V_rec = V_b + C p(V_b)
//!
//! For a recorded volume V_rec the balloon volume V_b solves f(V) = V + C p(V) − V_rec = 0
//! (Newton on the Hermite model curve; f' = D = 1 + C p' ≥ 1 for C ≥ 0 on a rising curve).
//! Implicit differentiation of f(V_b; θ, C) = 0:
//!   ∂V_b/∂θ = −C (∂p/∂θ)/D,   ∂V_b/∂C = −p/D,
//! so that, with p' = dp/dV and d' = dd/dV at V_b,
//!   ∂p_rec/∂θ = (∂p/∂θ)/D,   ∂d_rec/∂θ = ∂d/∂θ + d' ∂V_b/∂θ,
//!   ∂p_rec/∂C = p' ∂V_b/∂C,  ∂d_rec/∂C = d' ∂V_b/∂C,   ∂p_rec/∂p0 = 1, ∂d_rec/∂p0 = 0.
//! Below the solved range (a recording that starts before the model's V0) the balloon is
//! slack: the values of the first solved point with zero slopes and zero derivatives,
//! so that every sample always contributes and residual vectors keep their length.

use super::compare::ModelCurve;
use crate::problem::ObservationSpec;

/// Observation parameter paths (`[observation]` in a problem file).
pub const OFFSET_PATH: &str = "observation.pressure_offset_mmhg";
pub const COMPLIANCE_PATH: &str = "observation.line_compliance_ml_per_mmhg";

/// The model seen through the measurement chain at one recorded volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// Balloon volume that corresponds to the recorded volume, ml.
    pub balloon_volume_ml: f64,
    pub pressure_mmhg: f64,
    pub diameter_mm: f64,
    /// ∂p_rec/∂θ for the model curve's parameters (in its order), then p0, then C.
    pub dp: Vec<f64>,
    /// ∂d_rec/∂θ likewise.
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
}

fn local(curve: &ModelCurve, v: f64) -> Local {
    let first = curve.volume_ml[0];
    let last = *curve.volume_ml.last().expect("a curve has a start point");
    let np = curve.params.len();
    if v < first {
        return Local {
            p: curve.pressure_mmhg[0],
            d: curve.diameter_mm[0],
            dp_dv: 0.0,
            dd_dv: 0.0,
            dp: vec![0.0; np],
            dd: vec![0.0; np],
        };
    }
    let at = curve.at(v.min(last)).expect("inside the solved range");
    let (dp_dv, dd_dv) = (at.dp_dv, at.dd_dv);
    let beyond = (v - last).max(0.0);
    Local {
        p: at.pressure_mmhg + dp_dv * beyond,
        d: at.diameter_mm + dd_dv * beyond,
        dp_dv,
        dd_dv,
        dp: at.dp,
        dd: at.dd,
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
    let mut dp = Vec::with_capacity(l.dp.len() + 2);
    let mut dd = Vec::with_capacity(l.dp.len() + 2);
    for (dpt, ddt) in l.dp.iter().zip(&l.dd) {
        let dvb = -c * dpt / big_d;
        dp.push(dpt / big_d);
        dd.push(ddt + l.dd_dv * dvb);
    }
    dp.push(1.0);
    dd.push(0.0);
    let dvb_dc = -l.p / big_d;
    dp.push(l.dp_dv * dvb_dc);
    dd.push(l.dd_dv * dvb_dc);
    Observed {
        balloon_volume_ml: v,
        pressure_mmhg: l.p + obs.pressure_offset_mmhg,
        diameter_mm: l.d,
        dp,
        dd,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth stiffening curve sampled at 7 points with exact slopes.
    fn curve(theta: f64) -> ModelCurve {
        let vs: Vec<f64> = (0..7).map(|i| 70.0 + 2.0 * i as f64).collect();
        let p = |v: f64| theta * (v - 70.0).powi(2);
        let d = |v: f64| 40.0 + 0.3 * (v - 70.0) + 0.001 * theta * (v - 70.0).powi(3);
        ModelCurve {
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

    #[test]
    fn below_the_solved_range_the_balloon_is_slack() {
        let o = observe(&curve(1.0), 65.0, &ObservationSpec::default());
        assert_eq!((o.pressure_mmhg, o.diameter_mm), (0.0, 40.0));
        assert!(o.dp.iter().chain(&o.dd).all(|v| *v == 0.0 || *v == 1.0));
    }
}
