//! The balloon as a cavity of compressible fill fed by the pump.
//!
//! The pump has delivered V_f(t) = V_ref + Q g(t) of fill by time t, counted at zero
//! pressure (the fill's own reference volume; V_ref is the stress-free balloon's enclosed
//! volume). The flow Q g'(t) rises from 0 to Q over a start-up time τ by a smoothstep,
//! g'(t) = 3u² − 2u³ (u = t/τ), so g(t) = τ (u³ − u⁴/2) for t < τ and t − τ/2 after:
//! a pump that starts at full flow against a wall at rest rings the fill at its own
//! frequency ω_fill with pressure amplitude (K_f/V) Q/ω_fill (85 mmHg for water and the
//! default 16.6 ms inflation), while a start over τ ≫ 1/ω_fill excites it by a factor
//! of order 1/(ω_fill τ)² less.
//! The fill has a constant bulk modulus K_f, −V dp/dV = K_f, hence
//!
//!   p(V; V_f) = K_f ln(V_f / V),
//!   U(V; V_f) = K_f [V ln(V / V_f) − V + V_f]   (stored energy: U ≥ 0, U = 0 at V = V_f,
//!                                                 −∂U/∂V = p),
//!
//! with V = V(x) the enclosed volume of the membrane. The force on the nodes is p ∇V(x),
//! and its stiffness is −∂(p∇V)/∂x = (K_f / V) ∇V ∇Vᵀ − p ∇²V. The rank-one part is the
//! fill's: for lumped masses m_i its only non-zero eigenvalue of M⁻¹(K_f/V)∇V∇Vᵀ is
//!
//!   λ_fill = (K_f / V) Σ_i (∂V/∂x_i)² / m_i,
//!
//! exactly (the eigenvector is M⁻¹∇V). With ∂V/∂x_a ≈ the nodal vector area A_a n_a and
//! m_a = ρ H A_a, λ_fill ≈ K_f A / (ρ H V): the whole wall breathing against the fill, a
//! frequency independent of the mesh. −p∇²V is smaller by p/K_f (1e-5 for water at
//! 330 mmHg) and is left to the Courant factor.
//!
//! Why ln rather than p = K_f (V_f/V − 1): both are K_f (V_f − V)/V to first order and
//! differ by O((p/K_f)²), but the logarithmic law has the same tangent bulk modulus at
//! every state, so λ_fill does not drift with the pressure.

/// The fill and the pump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cavity {
    /// K_f, MPa.
    pub bulk_modulus: f64,
    /// Fill volume at t = 0 (the stress-free enclosed volume), mm³.
    pub v_ref: f64,
    /// Simulated pump flow Q, mm³/s.
    pub flow: f64,
    /// Start-up time τ of the flow, s (0: full flow from t = 0).
    pub ramp: f64,
}

impl Cavity {
    /// Reference volume of the fill delivered by time `t` (s), mm³.
    pub fn fluid_volume(&self, t: f64) -> f64 {
        let g = if t >= self.ramp {
            t - 0.5 * self.ramp
        } else {
            let u = t / self.ramp;
            self.ramp * u * u * u * (1.0 - 0.5 * u)
        };
        self.v_ref + self.flow * g
    }

    /// Time at which the pump has delivered `delivered` mm³ (after the start-up).
    pub fn time_for(&self, delivered: f64) -> f64 {
        delivered / self.flow + 0.5 * self.ramp
    }

    /// Pressure (MPa) of fill of reference volume `v_fluid` held in volume `v`:
    /// −K_f ln(1 + d), d = (V − V_f)/V_f.
    pub fn pressure(&self, v: f64, v_fluid: f64) -> f64 {
        -self.bulk_modulus * ((v - v_fluid) / v_fluid).ln_1p()
    }

    /// Stored energy (N·mm) of the fill, U = K_f V_f [(1 + d) ln(1 + d) − d]. Written in d
    /// because the textbook form cancels terms of size K_f V ≈ 1e8 N·mm down to U ≈ 1e-3.
    pub fn energy(&self, v: f64, v_fluid: f64) -> f64 {
        let d = (v - v_fluid) / v_fluid;
        self.bulk_modulus * v_fluid * ((1.0 + d) * d.ln_1p() - d)
    }

    /// λ_fill (1/s²) from the volume gradient `grad_v` (per node) and inverse lumped masses
    /// `inverse_mass` (per dof, 0 where held).
    pub fn stiffness_bound(&self, v: f64, grad_v: &[[f64; 3]], inverse_mass: &[[f64; 3]]) -> f64 {
        let s: f64 = grad_v
            .iter()
            .zip(inverse_mass)
            .map(|(g, w)| g[0] * g[0] * w[0] + g[1] * g[1] * w[1] + g[2] * g[2] * w[2])
            .sum();
        self.bulk_modulus / v * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_is_minus_the_energy_slope_and_the_bulk_modulus_is_constant() {
        let cavity = Cavity {
            bulk_modulus: 2200.0,
            v_ref: 7.0e4,
            flow: 1.0e6,
            ramp: 0.0,
        };
        let vf = cavity.fluid_volume(0.01);
        assert_eq!(vf, 8.0e4);
        assert_eq!(cavity.pressure(vf, vf), 0.0);
        assert_eq!(cavity.energy(vf, vf), 0.0);
        // Central differences of U with h = 0.1 mm³: truncation h² |U'''|/6, U''' = −K/V²,
        // is 6e-10 MPa, 3e-7 of the smaller pressure (0.0022 MPa at d = −1e-6); rounding of
        // U (relative ε/d ≈ 1e-10 in the d form) is far below. Same budget for dp/dV.
        for v in [vf * (1.0 - 2e-5), vf * (1.0 - 1e-6)] {
            let h = 0.1;
            let slope = (cavity.energy(v + h, vf) - cavity.energy(v - h, vf)) / (2.0 * h);
            let p = cavity.pressure(v, vf);
            assert!(p > 0.0 && (slope + p).abs() < 1e-6 * p, "{slope} {p}");
            // −V dp/dV = K_f exactly in the logarithmic law.
            let dp = (cavity.pressure(v + h, vf) - cavity.pressure(v - h, vf)) / (2.0 * h);
            assert!((-v * dp / 2200.0 - 1.0).abs() < 1e-6);
            assert!(cavity.energy(v, vf) > 0.0);
        }
    }

    #[test]
    fn flow_starts_smoothly_and_then_runs_at_the_pump_rate() {
        let cavity = Cavity {
            bulk_modulus: 2200.0,
            v_ref: 100.0,
            flow: 10.0,
            ramp: 2.0,
        };
        assert_eq!(cavity.fluid_volume(0.0), 100.0);
        // Flow by central differences (the delivered volume is a polynomial of degree 4
        // in the start-up: h = 1e-4 s leaves truncation ~1e-8, rounding ~1e-14/1e-4).
        let flow = |t: f64| (cavity.fluid_volume(t + 1e-4) - cavity.fluid_volume(t - 1e-4)) / 2e-4;
        assert!(flow(1e-4).abs() < 1e-6);
        assert!((flow(1.0) - 5.0).abs() < 1e-6, "half flow half way: {}", flow(1.0));
        assert!((flow(2.0) - 10.0).abs() < 1e-6 && (flow(5.0) - 10.0).abs() < 1e-6);
        // Continuous at the end of the start-up; the start-up costs τ/2 of pump time.
        assert!((cavity.fluid_volume(2.0) - 110.0).abs() < 1e-12);
        assert!((cavity.fluid_volume(cavity.time_for(50.0)) - 150.0).abs() < 1e-12);
    }

    #[test]
    fn fill_bound_is_the_rank_one_eigenvalue() {
        // Two free dofs with masses 2 and 3 and ∇V = (1, 2): M⁻¹ K ∇V ∇Vᵀ has eigenvalue
        // K/V (1/2 + 4/3) = (K/V) 11/6 on M⁻¹∇V; checked by applying the matrix.
        let cavity = Cavity {
            bulk_modulus: 6.0,
            v_ref: 1.0,
            flow: 0.0,
            ramp: 0.0,
        };
        let g = [[1.0, 2.0, 0.0]];
        let w = [[0.5, 1.0 / 3.0, 0.0]];
        let lambda = cavity.stiffness_bound(3.0, &g, &w);
        assert!((lambda - 2.0 * 11.0 / 6.0).abs() < 1e-14);
        let u = [0.5, 2.0 / 3.0];
        let gu = g[0][0] * u[0] + g[0][1] * u[1];
        let ku = [w[0][0] * 2.0 * g[0][0] * gu, w[0][1] * 2.0 * g[0][1] * gu];
        assert!((ku[0] - lambda * u[0]).abs() < 1e-14 && (ku[1] - lambda * u[1]).abs() < 1e-14);
    }
}
