//! Explicit dynamics of a model filled by the pump: central differences, lumped mass,
//! a cavity of compressible fill (notes/explicit.md has the choices and the numbers). The
//! cavity is the balloon (free, or inside a site with penalty contact against the lumen)
//! or a site's lumen filled directly.
//!
//! Equations of motion, M the lumped mass (`mass`: membrane and wall), α the
//! mass-proportional damping (diagonal like M: `explicit.damping` on the balloon's nodes,
//! `explicit.wall_damping` on the wall's):
//!
//! ```text
//!   M ẍ + α M ẋ = p ∇V(x) − ∇Π(x) + f_other(x),    p = K_f ln(V_f(t) / V(x)),
//! ```
//!
//! V_f(t) the fill delivered by the pump (`cavity`), Π the membrane energy (with a deflated
//! start's stabiliser, `forces`) plus the hex8 wall's (`wall`), f_other the added forces
//! ([`forces::NodalForce`]: penalty contact, `contact`). The run starts at rest from the
//! model's start positions (the reference, or the deflated start). Central differences with
//! velocities at half steps and a step Δt_{n+1/2} that may change between steps:
//!
//! ```text
//!   h_n       = (Δt_{n−1/2} + Δt_{n+1/2}) / 2            (Δt_{−1/2} = 0: start at rest)
//!   v_{n+1/2} = [(1 − α h_n/2) v_{n−1/2} + h_n M⁻¹ f_n] / (1 + α h_n/2)
//!   x_{n+1}   = x_n + Δt_{n+1/2} v_{n+1/2}
//! ```
//!
//! (the damping force at step n uses v_n = (v_{n−1/2} + v_{n+1/2})/2; M is diagonal, so the
//! update stays explicit). Mass-proportional damping decays every under-damped mode at the
//! same rate α/2 and leaves an over-damped mode of frequency ω < α/2 a lag time α/ω²; its
//! force α M ẋ on the steadily inflating wall (speed u̇) costs a pressure of about
//! ρ H α u̇ (about 0.1 mmHg at the defaults), which is the price of quasi-static runs.
//!
//! Energies at step n, v_n as above:
//!
//! ```text
//!   KE = ½ v_nᵀ M v_n,   IE = Π(x_n) + Σ E_other(x_n),
//!   W  = Σ_k ½ (p_k + p_{k+1}) (V_{k+1} − V_k)   (work of the fill pressure on the wall),
//!   D  = Σ_k h_k v_kᵀ α M v_k                     (dissipated by damping),
//! ```
//!
//! and the balance KE + IE + D = W holds to O(Δt²); its largest relative error is reported, and
//! an error above `UNSTABLE_BALANCE` stops the run as unstable (a mode growing past the
//! stable step draws energy from nowhere; the positions would otherwise run through the
//! remaining output volumes in a few steps and report them as converged). The
//! fill's own stored energy is recorded beside them. KE/IE is the quasi-static check;
//! it is judged only once the balloon is taut, taken as the fill pressure at an output
//! point having reached `taut_pressure` (default 20 mmHg): before that the wall is being
//! accelerated from rest, IE ≈ 0 and KE/IE is of order one whatever the time scale. The
//! test is made at output points, not at every step, because the pump's start-up drives a
//! short pressure spike through a folded balloon (a 40-around test-3 run crossed 20 mmHg
//! at 36.95 ml, 0.5 ml into the fold, and its KE/IE of 16 from there was that spike, not a
//! dynamic run); an output point's pressure is interpolated at a cavity volume, where the
//! spike has long gone. A regime count does not serve: the pressure stretches every Gauss
//! point of the stress-free wall at once, so they are "taut" from the first steps at
//! strains of 1e-6.
//!
//! Output: the curve at equal steps of the cavity volume V(x), so that the points fall on
//! the implicit solver's volumes: when V crosses a target between steps n and n+1, the
//! positions and the pressure are interpolated linearly in between. The reported volume
//! is V0 + (V(x) − V_ref) as for the implicit solver; the pump has then delivered slightly
//! more, V(x) (e^{p/K_f} − 1) of fill compression (0.0014 ml for water at 330 mmHg).
//!
//! The stable step (`stable`; the wall's in `wall`, contact's in `contact`) is recomputed
//! every 2 % of the delivered volume, since the membrane stiffens, the hex wall thins and
//! the cavity grows as the balloon inflates.

pub mod cavity;
pub mod contact;
pub mod forces;
pub mod mass;
pub mod stable;
pub mod wall;

use self::cavity::Cavity;
use self::contact::PenaltyContact;
use self::forces::{MembraneForces, NodalForce};
use self::mass::LumpedMass;
use self::stable::{element_bounds, step_of, wave_speed_step};
use self::wall::{wall_wave_step, WallForces};
use super::{Curve, Failure, SolveStats};
use crate::model::Model;
use crate::observe::observe_point;
use crate::problem::Problem;
use crate::units::{ml_to_mm3, mm3_to_ml, mmhg_to_mpa, mpa_to_mmhg};
use serde::Serialize;
use std::time::Instant;

/// Stable-step bounds are refreshed each time this fraction of the volume is delivered.
const RECOMPUTE_FRACTION: f64 = 0.02;
/// Energy balance error (relative to the larger of W and KE + IE + D) that marks a run as
/// unstable: stable runs stay below 1 % (the largest errors come in the first steps above
/// the floor, 1e-7 by the end), an unstable mode grows by a factor > 2 a step.
const UNSTABLE_BALANCE: f64 = 0.05;
/// The balance test waits until the energies exceed the work of 1 mmHg on this fraction
/// of the reference volume: in the first steps from rest every energy grows as a high
/// power of t (the pump starts as t³) and the O(Δt²) balance is O(1) relative, while an
/// unstable mode passes the floor within a few steps of growing by > 2 per step.
const ENERGY_FLOOR_VOLUME: f64 = 1e-3;

/// Settings of the explicit solver (internal units: mm, mm³, s, MPa).
#[derive(Debug, Clone, PartialEq)]
pub struct ExplicitSettings {
    /// The run ends when the cavity holds this absolute volume, ml.
    pub v_end_ml: f64,
    /// Equal cavity-volume intervals of the output curve.
    pub output_points: usize,
    /// Simulated pump flow, mm³/s (the physical flow divided by the time scale).
    pub flow: f64,
    /// Start-up time of the pump, s.
    pub flow_ramp: f64,
    /// K_f, MPa.
    pub fill_bulk_modulus: f64,
    /// α on the balloon's nodes, 1/s.
    pub damping: f64,
    /// α on the wall's nodes, 1/s.
    pub wall_damping: f64,
    /// Uniform factor on the density.
    pub mass_scale: f64,
    /// Selective mass scaling target, s (0: off).
    pub target_dt: f64,
    /// Fraction of the stable step used.
    pub courant: f64,
    pub max_steps: usize,
    /// Energy samples kept over the run (for energies.csv).
    pub samples: usize,
    /// Fill pressure (MPa) from which the balloon counts as taut and KE/IE is judged.
    pub taut_pressure: f64,
    /// The run ends at the first output point at or above this pressure (MPa; 0: none),
    /// as the implicit solver's `inflation.p_stop_mmhg`.
    pub p_stop: f64,
    /// The wall's element tangent at every step, not only at the bound's refreshes
    /// (`explicit.wall_tangent`; `wall` module doc).
    pub wall_tangent: bool,
}

impl ExplicitSettings {
    pub fn from_problem(problem: &Problem) -> ExplicitSettings {
        let (inf, e) = (&problem.inflation, &problem.explicit);
        let flow_physical = ml_to_mm3(inf.flow_ml_per_h) / 3600.0;
        let flow = flow_physical / e.time_scale;
        let inflation_time = ml_to_mm3(inf.v_end_ml - inf.v0_ml) / flow;
        ExplicitSettings {
            v_end_ml: inf.v_end_ml,
            output_points: if e.output_points == 0 {
                inf.increments
            } else {
                e.output_points
            },
            flow,
            flow_ramp: e.flow_ramp * inflation_time,
            fill_bulk_modulus: e.fill_bulk_modulus,
            damping: e.damping,
            wall_damping: if e.wall_damping < 0.0 {
                e.damping
            } else {
                e.wall_damping
            },
            mass_scale: e.mass_scale,
            target_dt: e.target_dt,
            courant: e.courant,
            max_steps: e.max_steps,
            samples: 400,
            taut_pressure: mmhg_to_mpa(e.taut_pressure_mmhg),
            p_stop: mmhg_to_mpa(inf.p_stop_mmhg),
            wall_tangent: e.wall_tangent,
        }
    }
}

/// Energies and state of the run at one time (N·mm, s, ml, mmHg).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnergySample {
    pub time_s: f64,
    pub step: usize,
    pub dt_s: f64,
    pub volume_ml: f64,
    /// Fill delivered by the pump (its zero-pressure volume), absolute, ml.
    pub fluid_volume_ml: f64,
    #[serde(rename = "pressure_mmHg")]
    pub pressure_mmhg: f64,
    pub kinetic: f64,
    pub internal: f64,
    pub external_work: f64,
    pub damping: f64,
    pub fill: f64,
}

/// The curve and what the explicit run recorded beside it.
#[derive(Debug, Clone)]
pub struct ExplicitRun {
    pub curve: Curve,
    pub history: Vec<EnergySample>,
    /// Textbook membrane step L_min/c_d at the start (s), for comparison with the bound used.
    pub dt_wave_s: f64,
    /// Absolute volume (ml) at which the balloon counted as taut, if it did.
    pub taut_volume_ml: Option<f64>,
}

impl ExplicitRun {
    /// Which bound limits the step: "membrane", "fill", "wall" or "contact" (the smallest
    /// stable step of one part alone over the run).
    pub fn step_limit(&self) -> &'static str {
        let s = &self.curve.stats;
        [
            (s.dt_membrane_s, "membrane"),
            (s.dt_fill_s, "fill"),
            (s.dt_wall_s, "wall"),
            (s.dt_contact_s, "contact"),
        ]
        .into_iter()
        .fold(
            (f64::INFINITY, "membrane"),
            |best, c| if c.0 < best.0 { c } else { best },
        )
        .1
    }
}

/// Eigenvalue bounds (1/s²) of the stiffness parts at one state (`other`: the added
/// forces, penalty contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub membrane: f64,
    pub fill: f64,
    pub wall: f64,
    pub other: f64,
}

impl Limits {
    /// The step used: Courant factor × 2/√(λ_membrane + λ_fill + λ_wall + λ_other).
    pub fn step(&self, courant: f64) -> f64 {
        courant * step_of(self.membrane + self.fill + self.wall + self.other)
    }
}

/// Smallest stable step of each part alone and the range of steps used, over a run (s).
struct StepRecord {
    membrane: f64,
    fill: f64,
    wall: f64,
    other: f64,
    min: f64,
    max: f64,
}

impl StepRecord {
    fn new(limits: &Limits, dt: f64) -> StepRecord {
        StepRecord {
            membrane: step_of(limits.membrane),
            fill: step_of(limits.fill),
            wall: step_of(limits.wall),
            other: step_of(limits.other),
            min: dt,
            max: dt,
        }
    }

    fn note(&mut self, limits: &Limits, dt: f64) {
        self.membrane = self.membrane.min(step_of(limits.membrane));
        self.fill = self.fill.min(step_of(limits.fill));
        self.wall = self.wall.min(step_of(limits.wall));
        self.other = self.other.min(step_of(limits.other));
        self.min = self.min.min(dt);
        self.max = self.max.max(dt);
    }

    fn write(&self, stats: &mut SolveStats) {
        stats.dt_min_s = self.min;
        stats.dt_max_s = self.max;
        stats.dt_membrane_s = self.membrane;
        stats.dt_fill_s = self.fill;
        stats.dt_wall_s = self.wall;
        stats.dt_contact_s = self.other;
    }
}

/// The explicit solver of one model: masses, buffers and the force terms.
pub struct Explicit<'m> {
    model: &'m Model,
    settings: ExplicitSettings,
    cavity: Cavity,
    mass: LumpedMass,
    forces: MembraneForces,
    wall: Option<WallForces>,
    extra: Vec<Box<dyn NodalForce + 'm>>,
}

impl<'m> Explicit<'m> {
    /// Masses (with selective scaling, if asked) and buffers of `model`.
    pub fn new(model: &'m Model, settings: &ExplicitSettings) -> Explicit<'m> {
        let uniform = LumpedMass::new(model, settings.mass_scale, &[]);
        let mass = if settings.target_dt > 0.0 {
            // Each element's own step at the stress-free start, scaled up to the target.
            let bounds = element_bounds(model, &model.mesh.nodes, &uniform.element);
            let factors: Vec<f64> = bounds
                .iter()
                .map(|&l| {
                    let dt = settings.courant * step_of(l);
                    if dt < settings.target_dt {
                        (settings.target_dt / dt).powi(2)
                    } else {
                        1.0
                    }
                })
                .collect();
            LumpedMass::new(model, settings.mass_scale, &factors)
        } else {
            uniform
        };
        Explicit {
            model,
            settings: settings.clone(),
            cavity: Cavity {
                bulk_modulus: settings.fill_bulk_modulus,
                v_ref: model.v_ref,
                flow: settings.flow,
                ramp: settings.flow_ramp,
            },
            mass,
            forces: MembraneForces::new(model),
            wall: model
                .wall
                .as_ref()
                .map(|w| WallForces::new(w, &model.start, settings.wall_tangent)),
            extra: model
                .wall_contact
                .iter()
                .map(|c| Box::new(PenaltyContact::new(c)) as Box<dyn NodalForce + 'm>)
                .collect(),
        }
    }

    /// Add a force term (penalty contact, later); its stiffness bound enters the step.
    pub fn add_force(&mut self, force: Box<dyn NodalForce + 'm>) {
        self.extra.push(force);
    }

    pub fn mass(&self) -> &LumpedMass {
        &self.mass
    }

    /// Stable-step eigenvalue bounds at positions `x` with volume `volume` and gradient
    /// `grad_v`; the wall's from the tangents of its last refresh (`WallForces::refresh`
    /// at `x` before this call, or the first evaluation).
    pub fn limits(&self, x: &[[f64; 3]], volume: f64, grad_v: &[[f64; 3]]) -> Limits {
        let membrane = element_bounds(self.model, x, &self.mass.element)
            .into_iter()
            .fold(0.0, f64::max);
        let wall = match (&self.wall, &self.model.wall) {
            (Some(forces), Some(w)) => forces.stiffness_bound(self.model, w, &self.mass.hex),
            _ => 0.0,
        };
        Limits {
            membrane,
            wall,
            fill: self.cavity.stiffness_bound(volume, grad_v, &self.mass.inverse),
            other: self
                .extra
                .iter()
                .map(|f| f.stiffness_bound(x, &self.mass.inverse))
                .sum(),
        }
    }

    /// Membrane and wall energy, volume and all gradients at `x`; extra forces into
    /// `other`. An inverted wall element makes the energy NaN (the run stops as non-finite).
    fn evaluate(
        &mut self,
        x: &[[f64; 3]],
        grad_energy: &mut [[f64; 3]],
        grad_volume: &mut [[f64; 3]],
        other: &mut [[f64; 3]],
    ) -> (f64, f64) {
        let mut eval = self.forces.evaluate(self.model, x, grad_energy, grad_volume);
        if let (Some(forces), Some(w)) = (&mut self.wall, &self.model.wall) {
            eval.energy += forces.evaluate(w, x, grad_energy).unwrap_or(f64::NAN);
        }
        other.fill([0.0; 3]);
        let extra: f64 = self.extra.iter_mut().map(|f| f.add_force(x, other)).sum();
        (eval.energy + extra, eval.volume)
    }

    /// Inflate from rest at the stress-free reference until the cavity holds `v_end_ml`.
    pub fn run(mut self, progress: &mut dyn FnMut(f64)) -> ExplicitRun {
        let start = Instant::now();
        let model = self.model;
        let s = self.settings.clone();
        let n = model.mesh.nodes.len();
        // The start: the stress-free reference, or a deflated start whose stabiliser is
        // referred to it (its membrane law stores no energy there).
        let mut x = model.start.clone();
        let mut v = vec![[0.0; 3]; n];
        let (mut ge, mut gv, mut fo) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        let mut stats = SolveStats {
            mass_scale: s.mass_scale,
            added_mass_fraction: self.mass.added_fraction(),
            ..SolveStats::default()
        };
        let clock = Instant::now();
        let (mut internal, mut volume) = self.evaluate(&x, &mut ge, &mut gv, &mut fo);
        stats.assembly_s += clock.elapsed().as_secs_f64();
        // The fill starts at the enclosed volume as this evaluation sums it: p(0) = 0 exactly.
        self.cavity.v_ref = volume;
        let cavity = self.cavity;
        let mut time = 0.0;
        let mut pressure = 0.0;
        let p0 = observe_point(model, &x, 0.0, 0);
        let mut curve = Curve {
            points: vec![p0],
            states: vec![x.clone()],
            failure: None,
            stats: SolveStats::default(),
            contact_forces: Vec::new(),
            contact_multipliers: Vec::new(),
            sticking_path: Vec::new(),
        };
        if let Some((_, forces)) = self.contact() {
            curve.contact_forces.push(vec![0.0; forces.len()]);
        }
        let delivered_end = ml_to_mm3(s.v_end_ml - model.v0_ml);
        let target = |k: usize| cavity.v_ref + delivered_end * k as f64 / s.output_points as f64;
        let mut next_point = 1;

        let limits = self.limits(&x, volume, &gv);
        let mut dt = limits.step(s.courant);
        let mut record = StepRecord::new(&limits, dt);
        let dt_wave_s = self.wave_step();
        let expected_steps = cavity.time_for(delivered_end) / dt;
        let sample_every = ((expected_steps / s.samples as f64) as usize).max(1);
        let mut next_recompute = cavity.v_ref + RECOMPUTE_FRACTION * delivered_end;

        let alpha = node_damping(model, &s);
        let energy_floor = mmhg_to_mpa(1.0) * ENERGY_FLOOR_VOLUME * model.v_ref;
        let (mut work, mut dissipated) = (0.0, 0.0);
        let mut history = Vec::new();
        let mut taut_volume_ml = None;
        let mut max_ratio: f64 = 0.0;
        let mut max_balance: f64 = 0.0;
        let mut dt_prev = 0.0;
        let mut steps = 0usize;
        loop {
            if steps >= s.max_steps {
                curve.failure = Some(Failure::StepLimit {
                    volume_ml: model.v0_ml + mm3_to_ml(volume - model.v_start),
                    steps,
                });
                break;
            }
            // Velocities from v_{n−1/2} to v_{n+1/2}; KE and damping at step n.
            let h = 0.5 * (dt_prev + dt);
            let (mut twice_kinetic, mut twice_damped) = (0.0, 0.0);
            for a in 0..n {
                let w = self.mass.inverse[a];
                let m = self.mass.node[a];
                let (keep, gain) = (1.0 - 0.5 * alpha[a] * h, 1.0 / (1.0 + 0.5 * alpha[a] * h));
                let before = twice_kinetic;
                for i in 0..3 {
                    if w[i] == 0.0 {
                        continue;
                    }
                    let f = pressure * gv[a][i] - ge[a][i] + fo[a][i];
                    let next = (keep * v[a][i] + h * w[i] * f) * gain;
                    let mid = 0.5 * (v[a][i] + next);
                    twice_kinetic += m * mid * mid;
                    v[a][i] = next;
                }
                twice_damped += alpha[a] * (twice_kinetic - before);
            }
            let kinetic = 0.5 * twice_kinetic;
            dissipated += h * twice_damped;
            let balance = kinetic + internal + dissipated - work;
            let scale = work.max(kinetic + internal + dissipated);
            // During the pump's start-up the mark is ten times higher: energies growing as
            // t³ and up are integrated with an O(1) relative error in the first steps of a
            // short start-up (a 4 ms tube run reached 0.12 at its 4th step), while an
            // unstable mode, growing by > 2 a step, passes 0.5 a few steps later.
            if scale > energy_floor {
                let error = balance.abs() / scale;
                max_balance = max_balance.max(error);
                let mark = if time < cavity.ramp {
                    10.0 * UNSTABLE_BALANCE
                } else {
                    UNSTABLE_BALANCE
                };
                if error > mark {
                    curve.failure = Some(Failure::Unstable {
                        volume_ml: model.v0_ml + mm3_to_ml(volume - model.v_start),
                        time_s: time,
                        error,
                    });
                    break;
                }
            }
            if taut_volume_ml.is_some() && internal > 0.0 {
                max_ratio = max_ratio.max(kinetic / internal);
            }
            if steps.is_multiple_of(sample_every) {
                progress((volume - cavity.v_ref) / delivered_end);
                let fluid = cavity.fluid_volume(time);
                history.push(EnergySample {
                    time_s: time,
                    step: steps,
                    dt_s: dt,
                    volume_ml: model.v0_ml + mm3_to_ml(volume - model.v_start),
                    fluid_volume_ml: model.v0_ml + mm3_to_ml(fluid - cavity.v_ref),
                    pressure_mmhg: mpa_to_mmhg(pressure),
                    kinetic,
                    internal,
                    external_work: work,
                    damping: dissipated,
                    fill: cavity.energy(volume, fluid),
                });
            }
            // Positions to step n+1 and the forces there.
            for (xa, va) in x.iter_mut().zip(&v) {
                for i in 0..3 {
                    xa[i] += dt * va[i];
                }
            }
            time += dt;
            steps += 1;
            dt_prev = dt;
            let clock = Instant::now();
            let (internal_next, volume_next) = self.evaluate(&x, &mut ge, &mut gv, &mut fo);
            stats.assembly_s += clock.elapsed().as_secs_f64();
            let pressure_next = cavity.pressure(volume_next, cavity.fluid_volume(time));
            if !(volume_next.is_finite() && internal_next.is_finite() && pressure_next.is_finite()) {
                curve.failure = Some(Failure::NonFinite {
                    volume_ml: model.v0_ml + mm3_to_ml(volume - model.v_start),
                });
                break;
            }
            work += 0.5 * (pressure + pressure_next) * (volume_next - volume);
            while next_point <= s.output_points && volume_next >= target(next_point) {
                // Linear in time between steps n and n+1: x_n = x_{n+1} − Δt v_{n+1/2}.
                let theta = (target(next_point) - volume) / (volume_next - volume);
                let ps = pressure + theta * (pressure_next - pressure);
                self.record_point(&mut curve, &x, &v, (1.0 - theta) * dt, ps);
                if taut_volume_ml.is_none() && ps >= s.taut_pressure {
                    taut_volume_ml = Some(model.v0_ml + mm3_to_ml(target(next_point) - model.v_start));
                }
                next_point += 1;
                if s.p_stop > 0.0 && ps >= s.p_stop {
                    // As the implicit solver: the first point at or above p_stop ends the run.
                    next_point = s.output_points + 1;
                }
            }
            internal = internal_next;
            volume = volume_next;
            pressure = pressure_next;
            if next_point > s.output_points {
                break;
            }
            if volume >= next_recompute {
                if let (Some(forces), Some(w)) = (&mut self.wall, &model.wall) {
                    if forces.refresh(w, &x).is_err() {
                        curve.failure = Some(Failure::NonFinite {
                            volume_ml: model.v0_ml + mm3_to_ml(volume - model.v_start),
                        });
                        break;
                    }
                }
                let limits = self.limits(&x, volume, &gv);
                dt = limits.step(s.courant);
                record.note(&limits, dt);
                while next_recompute <= volume {
                    next_recompute += RECOMPUTE_FRACTION * delivered_end;
                }
            }
        }
        stats.increments = curve.points.len() - 1;
        stats.steps = steps;
        record.write(&mut stats);
        stats.simulated_time_s = time;
        stats.max_kinetic_internal_ratio = max_ratio;
        stats.energy_balance_error = max_balance;
        stats.wall_s = start.elapsed().as_secs_f64();
        curve.stats = stats;
        ExplicitRun {
            curve,
            history,
            dt_wave_s,
            taut_volume_ml,
        }
    }
}

impl Explicit<'_> {
    /// Add the curve point at positions `x` − `back` `v` (linear in time between two steps)
    /// with pressure `pressure` (MPa).
    fn record_point(&self, curve: &mut Curve, x: &[[f64; 3]], v: &[[f64; 3]], back: f64, pressure: f64) {
        let xs: Vec<[f64; 3]> = x
            .iter()
            .zip(v)
            .map(|(xa, va)| std::array::from_fn(|i| xa[i] - back * va[i]))
            .collect();
        let mut point = observe_point(self.model, &xs, pressure, 0);
        // Contact at step n+1 (not interpolated: a node closes within a step).
        if let Some((summary, forces)) = self.contact() {
            point.contact = summary;
            curve.contact_forces.push(forces.to_vec());
        }
        curve.points.push(point);
        curve.states.push(xs);
    }

    /// Contact totals and per-slave forces of the last evaluation, if the model has contact.
    fn contact(&self) -> Option<(crate::assembly::ContactSummary, &[f64])> {
        self.extra.iter().find_map(|f| f.contact())
    }

    /// Textbook step of the membrane (L_min/c_d) and of the wall (L_min/c_p), the smaller.
    fn wave_step(&self) -> f64 {
        let model = self.model;
        let s = self.settings.mass_scale;
        let membrane = if model.elements.is_empty() {
            f64::INFINITY
        } else {
            wave_speed_step(model, s)
        };
        let wall = model
            .wall
            .as_ref()
            .map_or(f64::INFINITY, |w| wall_wave_step(w, &model.mesh.nodes, s));
        membrane.min(wall)
    }
}

/// α per node: the wall's on the nodes of its hexes, the balloon's elsewhere.
fn node_damping(model: &Model, settings: &ExplicitSettings) -> Vec<f64> {
    let mut alpha = vec![settings.damping; model.mesh.nodes.len()];
    if let Some(w) = &model.wall {
        for h in &w.hexes {
            for &a in &h.nodes {
                alpha[a] = settings.wall_damping;
            }
        }
    }
    alpha
}

/// Inflate `model` by explicit dynamics; the curve and the run's records.
pub fn run_explicit(model: &Model, settings: &ExplicitSettings, progress: &mut dyn FnMut(f64)) -> ExplicitRun {
    Explicit::new(model, settings).run(progress)
}

/// Inflate `model` by explicit dynamics; the curve only (the solver interface).
pub fn solve_explicit(model: &Model, settings: &ExplicitSettings, progress: &mut dyn FnMut(f64)) -> Curve {
    run_explicit(model, settings, progress).curve
}
