//! The serde schema of a problem file: plain data, no behaviour.
//!
//! Lengths in mm, moduli in MPa, volumes in ml (converted at the edge by `units`).
//! Every field has a default so that a file only states what differs from the study's
//! PTS-X405 balloon; unknown fields are rejected so that a typo is an error, not a
//! silently ignored setting.

use serde::{Deserialize, Serialize};

/// Wall density of a polyurethane-like balloon, t/mm³ (1100 kg/m³).
pub const DEFAULT_DENSITY: f64 = 1.1e-9;

/// A complete problem: balloon, inflation protocol, solver and output.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Problem {
    pub title: String,
    pub balloon: BalloonSpec,
    /// The implantation site (absent: free inflation).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub site: Option<SiteSpec>,
    pub inflation: InflationSpec,
    /// Contact with a rigid obstacle (verification of contact; the wall's comes later).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactSpec>,
    pub solver: SolverSpec,
    pub explicit: ExplicitSpec,
    pub output: OutputSpec,
    /// How the instruments relate the model to the recording (diagnosis candidates).
    pub observation: ObservationSpec,
}

/// The measurement chain between the balloon and the recording. The solver never reads
/// it; synthetic recordings and the diagnosis apply it to the model curve:
///   p_recorded = p(V_b) + p0,   V_recorded = V_b + C p(V_b),
///   d_AP,recorded = (1 + ε_AP) d_AP(V_b),   d_LAT,recorded = (1 + ε_LAT) d_LAT(V_b)
/// (a transducer zero error p0; a compliant filling line, e.g. trapped air, that takes up
/// C ml per mmHg before reaching the balloon; a fluoroscopic view calibrated at another
/// depth than the balloon's, which scales that view's distances by 1 + ε).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObservationSpec {
    /// Transducer zero offset p0, mmHg.
    pub pressure_offset_mmhg: f64,
    /// Filling-line compliance C, ml/mmHg.
    pub line_compliance_ml_per_mmhg: f64,
    /// Relative scale error ε_AP of the AP view's calibration.
    pub ap_scale_error: f64,
    /// Relative scale error ε_LAT of the LAT view's calibration.
    pub lat_scale_error: f64,
    /// Axial offset of the diameter section from its default plane (the balloon's
    /// reference centre, or a phantom's valve ring), mm: where the fluoroscopic diameter
    /// is read. A fixed choice of the set-up, not a fitted parameter.
    pub section_offset_mm: f64,
    /// Further sections whose mean diameters are recorded too (a second fluoroscopic
    /// reading, e.g. on a cone), as axial offsets from the same default plane, mm; the
    /// recording's columns `diameter_2_mm`, `diameter_3_mm`, … in this order. Each is
    /// read through both views' calibrations, like the main section's mean.
    pub extra_sections_mm: Vec<f64>,
}

/// How the end rings of the balloon are held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndCondition {
    /// Holders fix the end rings axially and radially (the study's set-up).
    Fixed,
    /// Only the axial position of the end rings is held (verification cases).
    Axial,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BalloonSpec {
    /// Wall thickness in mm (at the axial centre when `thickness_gradient` is not 0).
    pub thickness: f64,
    /// Linear thickness gradient along the axis: H(z) = H (1 + g ζ), ζ = −1 at the first
    /// end ring and +1 at the last (g = 0.1: ±10 % end to end). Dimensionless, |g| < 1.
    pub thickness_gradient: f64,
    /// Thicker cones (blow moulding stretches the parison least where the balloon is
    /// narrow): H(r) = H (R/r)^a with r an element's reference radius and R the body's,
    /// so the body keeps H; a = 1 is a thin parison's ideal moulding (thickness inverse to
    /// the hoop stretch), 0 a uniform wall. Dimensionless, |a| ≤ 2.
    pub cone_thickening: f64,
    /// Zero-pressure, stress-free meridian as (z, r) points in mm, z increasing.
    pub profile: Vec<[f64; 2]>,
    /// Number of elements around the circumference.
    pub n_around: usize,
    /// Target element length along the meridian in mm.
    pub element_length: f64,
    /// Tension-field (wrinkling) relaxation of the membrane energy.
    pub relaxed: bool,
    /// Fraction of the plane-stress energy kept in compression by the relaxed law.
    pub compression_stiffness: f64,
    pub ends: EndCondition,
    /// Deflated start (mm): nodes farther than this from the axis start on this radius,
    /// as a balloon folded into a smaller site; 0 starts from the stress-free shape.
    /// Experimental: Newton does not yet converge from such a start (notes/decisions.md).
    pub start_radius: f64,
    /// Wall density in t/mm³ (1.1e-9 t/mm³ = 1100 kg/m³); only explicit dynamics uses it.
    pub density: f64,
    pub ogden: OgdenSpec,
}

/// Compressible Ogden constants in the Abaqus form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OgdenSpec {
    /// mu_i in MPa.
    pub mu: Vec<f64>,
    /// alpha_i, dimensionless.
    pub alpha: Vec<f64>,
    /// D_i in 1/MPa (0 means the term is absent).
    pub d: Vec<f64>,
}

/// A rigid cylinder about z that the balloon's nodes may not leave, enforced by a
/// penalty on the penetration: energy ½ k_i g² for g = R − ρ < 0 at node i, with k_i = k
/// scaled by the node's reference area over the mean nodal area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactSpec {
    /// Radius of the rigid cylinder, mm.
    pub rigid_cylinder_radius: f64,
    /// Penalty stiffness of a node of mean area, N/mm.
    pub penalty: f64,
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            rigid_cylinder_radius: 14.0,
            penalty: 1e3,
        }
    }
}

/// What the pump fills, i.e. whose enclosed volume is controlled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cavity {
    /// The balloon (studies 1, 3, 4).
    Balloon,
    /// The site's lumen, closed by flat caps at its held ends (study 2: the tube alone).
    Lumen,
}

/// The site: a hex8 wall. Its geometry is the generated tube unless one of `mesh_file`,
/// `surface_file` or `[site.rvot]` is given (at most one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SiteSpec {
    pub wall: WallSpec,
    pub tube: TubeSpec,
    /// A Gmsh .msh 4.1 hexahedral wall instead of the generated tube (relative to the
    /// problem file). It needs a physical node group "held" and a physical surface
    /// "lumen" (quads of the wall's inner face); empty: the generated tube.
    pub mesh_file: String,
    /// An STL lumen surface (ASCII or binary, relative to the problem file), open at its
    /// two ends, whose triangles pair into quads; the wall is extruded outward from it by
    /// `wall_thickness` in `wall_layers` hex layers, and its end annuli are held.
    pub surface_file: String,
    /// The parametric RVOT phantom (notes/rvot.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rvot: Option<RvotSpec>,
    /// Wall thickness of the RVOT phantom and of an STL lumen's wall, mm.
    pub wall_thickness: f64,
    /// Hex8 layers through the wall of the RVOT phantom and of an STL lumen.
    pub wall_layers: usize,
    /// Contact of the balloon with the wall's lumen (inflation.cavity = "balloon").
    pub contact: WallContactSpec,
    /// Perivascular elastic foundation on the wall's outer surface (`site::support`).
    pub support: SupportSpec,
    /// A stiffer band of the wall along z (`site::band`).
    pub band: BandSpec,
    /// Axial pre-stretch λ_z of the site before inflation, ends held (`site::prestretch`).
    pub prestretch: f64,
}

impl Default for SiteSpec {
    fn default() -> Self {
        SiteSpec {
            wall: WallSpec::default(),
            tube: TubeSpec::default(),
            mesh_file: String::new(),
            surface_file: String::new(),
            rvot: None,
            wall_thickness: 1.2,
            wall_layers: 2,
            contact: WallContactSpec::default(),
            support: SupportSpec::default(),
            band: BandSpec::default(),
            prestretch: 1.0,
        }
    }
}

/// Normal springs on the wall's outer surface: stiffness per area k, MPa/mm (0: none).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupportSpec {
    pub k: f64,
}

/// E(z) = E (1 + factor s(z)), s a smooth plateau of centre `z_mm` and width `width_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BandSpec {
    pub factor: f64,
    pub z_mm: f64,
    pub width_mm: f64,
}

impl Default for BandSpec {
    fn default() -> Self {
        BandSpec {
            factor: 0.0,
            z_mm: 0.0,
            width_mm: 10.0,
        }
    }
}

/// The RVOT phantom: a lumen along a centreline through the stations outflow tract,
/// valve level and main pulmonary artery (MPA), elliptic sections with diameters `ap`
/// (along x at the valve) and `lat` (along y), smoothly interpolated; the valve level is
/// at z = 0 with the centreline along z there. Lengths in mm, angles in degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RvotSpec {
    pub outflow: RvotStation,
    pub valve: RvotValve,
    pub mpa: RvotStation,
    /// Turning of the centreline over the outflow tract (in the x-z plane), degrees.
    pub outflow_bend_deg: f64,
    /// Turning of the centreline over the MPA, degrees.
    pub mpa_bend_deg: f64,
    /// Plane of the MPA's bend rotated about z from the x-z plane (0: planar), degrees.
    pub mpa_bend_azimuth_deg: f64,
    /// Elements around (a multiple of 4, so that nodes lie on the AP and LAT axes).
    pub n_around: usize,
    /// Elements along the whole centreline.
    pub n_along: usize,
    /// Where a balloon inside the phantom is placed: a station name ("valve", "outflow",
    /// "mpa"); its centre goes on the centreline there, its axis along the local tangent.
    pub balloon_level: String,
    /// Shift of the balloon's centre along the centreline from `balloon_level`, mm
    /// (positive towards the MPA).
    pub balloon_offset: f64,
}

/// An end station of the phantom: its distance from the valve along the centreline and
/// its lumen diameters, mm. A station table states all three (no per-field defaults, so
/// that one end cannot silently take the other's values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RvotStation {
    pub distance: f64,
    pub ap_diameter: f64,
    pub lat_diameter: f64,
}

/// The valve level's lumen diameters, mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RvotValve {
    pub ap_diameter: f64,
    pub lat_diameter: f64,
}

impl Default for RvotSpec {
    /// The study's valve level unloaded (AP 23.26, LAT 21.96 mm); the outflow tract and
    /// the MPA are illustrative (the patient geometry is not published): a wider
    /// infundibulum 20 mm below, a widening MPA 30 mm above, an arch of 15° + 35°.
    fn default() -> Self {
        RvotSpec {
            outflow: RvotStation {
                distance: 20.0,
                ap_diameter: 25.0,
                lat_diameter: 23.5,
            },
            valve: RvotValve::default(),
            mpa: RvotStation {
                distance: 30.0,
                ap_diameter: 26.0,
                lat_diameter: 25.0,
            },
            outflow_bend_deg: 15.0,
            mpa_bend_deg: 35.0,
            mpa_bend_azimuth_deg: 0.0,
            n_around: 32,
            n_along: 20,
            balloon_level: "valve".into(),
            balloon_offset: 0.0,
        }
    }
}

impl Default for RvotValve {
    fn default() -> Self {
        RvotValve {
            ap_diameter: 23.26,
            lat_diameter: 21.96,
        }
    }
}

/// Frictionless balloon-wall contact by augmented Lagrangian: a penalty k per node of
/// mean area (scaled by each node's area) plus multiplier updates until the largest
/// penetration is below `penetration_tol`; the converged forces do not depend on k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WallContactSpec {
    /// Penalty stiffness of a balloon node of mean area, N/mm.
    pub penalty: f64,
    /// Lumen faces farther than this from a balloon node are not searched, mm.
    pub search_radius: f64,
    /// Largest penetration accepted at a converged point, mm.
    pub penetration_tol: f64,
    /// Most multiplier updates per increment.
    pub max_updates: usize,
    /// Lumen surface the gaps are measured to: "catmull_rom" (the default: the bicubic
    /// Catmull–Rom surface through the lumen's structured grid of nodes, tangent plane
    /// continuous across the faces, no normals held; `contact::spline`; a face whose
    /// vertices are not each shared by four faces keeps the "smooth" patch), "smooth"
    /// (bulged through the wall's nodal normals with parabolic edges, `contact::smooth`;
    /// the default before session 25), "hermite" (the same with cubic Hermite edges whose
    /// patches share the tangent plane at the vertices, notes/decisions.md), "spline"
    /// (the bicubic B-spline of that grid: curvature continuous too, but the lumen R θ²/6
    /// smaller at N nodes around, θ = 2π/N) or "faceted" (the flat faces).
    pub surface: String,
    /// Tangential sticking per increment (0: off, frictionless): each balloon node in
    /// contact at the last converged state is held there tangentially by a spring of
    /// this factor × μ0 H (per node of mean area). A regularisation of the slack
    /// balloon's near-mechanism in a non-circular lumen (notes/rvot.md): a friction-like
    /// drag that relaxes between increments, so the curve depends on it and on the
    /// increment size, and the sensitivities follow the path (`inverse::sensitivity::chain`).
    pub sticking: f64,
}

impl Default for WallContactSpec {
    fn default() -> Self {
        WallContactSpec {
            penalty: 10.0,
            search_radius: 3.0,
            penetration_tol: 1e-3,
            max_updates: 20,
            surface: "catmull_rom".to_string(),
            sticking: 0.0,
        }
    }
}

/// Wall material: `law` = "hencky" (default), "svk" or "neo_hookean".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WallSpec {
    /// Young's modulus, MPa.
    #[serde(rename = "E")]
    pub e: f64,
    pub nu: f64,
    pub law: String,
    /// Incompatible modes against bending locking.
    pub incompatible_modes: bool,
    /// Mean dilatation against volumetric locking.
    pub mean_dilatation: bool,
    /// Wall density in t/mm³; only explicit dynamics uses it (lumped wall mass).
    pub density: f64,
    /// Strain stiffening β: W += β E (tr E²)², E the Green–Lagrange strain (`site::stiffening`).
    pub stiffening: f64,
}

/// A straight tube along z, centred at z = 0, ends held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TubeSpec {
    pub inner_diameter: f64,
    pub thickness: f64,
    pub length: f64,
    pub n_radial: usize,
    pub n_around: usize,
    pub n_along: usize,
}

impl Default for WallSpec {
    /// TangoPlus FullCure 930 of the study: E = 0.55 MPa; ν is not given (0.45 assumed).
    fn default() -> Self {
        WallSpec {
            e: 0.55,
            nu: 0.45,
            law: "hencky".into(),
            incompatible_modes: true,
            mean_dilatation: false,
            // Cured acrylic photopolymers are ~1.1-1.2 g/cm³; 1100 kg/m³ as for the
            // balloon. The quasi-static curve does not depend on it (it sets the
            // explicit step, the damping lag and the inertia only).
            density: DEFAULT_DENSITY,
            stiffening: 0.0,
        }
    }
}

impl Default for TubeSpec {
    /// The study's test-2 tube: 20 mm × 60 mm × 1.2 mm.
    fn default() -> Self {
        TubeSpec {
            inner_diameter: 20.0,
            thickness: 1.2,
            length: 60.0,
            n_radial: 2,
            n_around: 48,
            n_along: 30,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InflationSpec {
    /// Recorded balloon volume at zero pressure, ml.
    pub v0_ml: f64,
    /// Final absolute balloon volume, ml.
    pub v_end_ml: f64,
    /// Number of equal volume increments to start with (the solver adapts them).
    pub increments: usize,
    /// What the pump fills.
    pub cavity: Cavity,
    /// Stop once the pressure exceeds this, mmHg (0: no pressure stop).
    pub p_stop_mmhg: f64,
    /// Seat a folded balloon at this pressure before the volume control starts, mmHg
    /// (0: start from the fold itself). The seated state is the curve's first point and
    /// carries the volume v0_ml.
    pub seat_pressure_mmhg: f64,
    /// Pump flow in ml/h (the study's syringe pump: 60 ml/h); sets the explicit run's time.
    pub flow_ml_per_h: f64,
}

impl InflationSpec {
    /// Step (ml) of the volume grid v0_ml + k·step on which the implicit solver's
    /// volume-controlled points fall (`Curve::on_grid` picks them out).
    pub fn grid_step_ml(&self) -> f64 {
        (self.v_end_ml - self.v0_ml) / self.increments as f64
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSpec {
    /// Newton stops when the force residual is below this fraction of the internal force.
    pub newton_tol: f64,
    /// ... and the volume error below this fraction of the target volume.
    pub volume_tol: f64,
    pub max_newton: usize,
    /// Halvings of a failed increment before the run stops with a partial curve.
    pub max_cutbacks: usize,
    /// Fixed diagonal regularisation, relative to the membrane's stiffness scale.
    pub regularisation: f64,
    /// Wall-time budget, s: past it the run stops before its next increment and returns
    /// the curve so far (status `time_limit`); 0: none.
    pub max_wall_s: f64,
    /// Fill-reducing ordering of the sparse Cholesky: "amd", "nested_dissection" (on the
    /// mesh's coordinates, `solve::ordering`) or "auto" (nested dissection from
    /// `solve::ordering::AUTO_NESTED_DISSECTION` unknowns up, where it factors faster).
    pub ordering: String,
    /// Newton directions by MINRES preconditioned with the last factor, refactoring only
    /// when that does not converge within a dozen iterations (volume-controlled steps).
    /// Off by default: it pays only where a factorisation costs many solve pairs (large
    /// walls); on the bundled meshes it is slower (notes/benchmarks.md). With
    /// `linear = "amg"`: the coarse levels are kept for the next matrices while their
    /// solves stay within 1.5× the iterations of a fresh hierarchy (the study-size wall
    /// is faster with it: notes/benchmarks.md, "Session 31").
    pub factor_reuse: bool,
    /// Solver of the Newton matrix: "cholesky" (a sparse factor, exact) or "amg"
    /// (conjugate gradients preconditioned by smoothed-aggregation multigrid,
    /// `solve::amg`: memory near the matrix's own, for walls whose factor does not fit;
    /// notes/benchmarks.md). Not for a folded balloon in contact: its slack membrane is
    /// not in the rigid motions the coarse levels carry (test 3's default mesh: 833 CG
    /// iterations per Newton iteration; 1,503 s to its second point, where the factor
    /// does the whole curve in ~540 s; benchmarks.md, "Session 32"). Identification's
    /// sensitivities always use the factor.
    pub linear: String,
    /// Identification and diagnosis: start each trial solve, stage by stage, from the
    /// last converged curve of the same mesh (`solve::WarmStart`; notes/decisions.md,
    /// "Warm-started trial solves"). Off: every trial from the start state.
    pub warm_start: bool,
}

/// Explicit dynamics (`--solver explicit`): central differences, lumped mass, the balloon
/// as a cavity of compressible fill fed at the pump's flow (notes/explicit.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplicitSpec {
    /// Simulated inflation time / physical inflation time ((v_end − v0) / flow); < 1
    /// compresses time (the pump runs faster by 1/time_scale).
    pub time_scale: f64,
    /// Bulk modulus K_f of the fill in MPa, p = K_f ln(V_fluid / V) (water ≈ 2200 MPa).
    pub fill_bulk_modulus: f64,
    /// Start-up of the pump (smoothstep from zero to full flow) as a fraction of the
    /// simulated inflation time.
    pub flow_ramp: f64,
    /// Mass-proportional damping coefficient α in 1/s (force α m v): critical for a mode
    /// of angular frequency α/2.
    pub damping: f64,
    /// α on the site's wall nodes, 1/s; −1 (the default): the same as `damping`. The wall
    /// is ~30× heavier per area than the balloon, so the same α costs it ~30× the damping
    /// pressure (notes/explicit.md, "Damping on the wall").
    pub wall_damping: f64,
    /// Uniform factor on the density (≥ 1): the stable step grows by its square root.
    pub mass_scale: f64,
    /// Selective mass scaling: elements whose stable step is below this (s) get mass
    /// until it is reached (0: off).
    pub target_dt: f64,
    /// Fraction of the stable time step used (Courant factor).
    pub courant: f64,
    /// Fill pressure (mmHg) at an output point from which the balloon counts as taut: the
    /// kinetic/internal energy ratio is judged from there on (at the stress-free start the
    /// internal energy is ~0; a start-up spike between output points does not count).
    pub taut_pressure_mmhg: f64,
    /// Number of equal cavity-volume intervals in the output curve (0: inflation.increments,
    /// so that the points fall on the implicit solver's volumes).
    pub output_points: usize,
    /// The run stops with a partial curve after this many time steps.
    pub max_steps: usize,
    /// Evaluate the wall's element tangents at every step (the condensation always
    /// current) instead of only when the stable step is refreshed (the default, false:
    /// gradient-only steps on frozen condensation matrices). For comparison.
    pub wall_tangent: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Write a VTK file every this many converged increments (0: none).
    pub vtk_every: usize,
}

impl Default for BalloonSpec {
    fn default() -> Self {
        BalloonSpec {
            thickness: 0.039857,
            thickness_gradient: 0.0,
            cone_thickening: 0.0,
            profile: vec![[-34.05, 2.0], [-24.05, 20.0], [24.05, 20.0], [34.05, 2.0]],
            n_around: 64,
            element_length: 1.55,
            relaxed: true,
            compression_stiffness: 1e-3,
            ends: EndCondition::Fixed,
            start_radius: 0.0,
            density: DEFAULT_DENSITY,
            ogden: OgdenSpec::default(),
        }
    }
}

impl Default for OgdenSpec {
    /// The study's Table 1 for the PTS-X405.
    fn default() -> Self {
        OgdenSpec {
            mu: vec![-1183.29, 470.70, 789.63],
            alpha: vec![-2.73, -0.74, -4.96],
            d: vec![0.0056, 0.0, 0.0],
        }
    }
}

impl Default for InflationSpec {
    fn default() -> Self {
        InflationSpec {
            v0_ml: 69.75,
            v_end_ml: 83.55,
            increments: 6,
            cavity: Cavity::Balloon,
            p_stop_mmhg: 0.0,
            seat_pressure_mmhg: 0.0,
            flow_ml_per_h: 60.0,
        }
    }
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            newton_tol: 1e-9,
            volume_tol: 1e-11,
            max_newton: 40,
            max_cutbacks: 10,
            regularisation: 1e-8,
            max_wall_s: 0.0,
            ordering: "auto".to_string(),
            factor_reuse: false,
            linear: "cholesky".to_string(),
            warm_start: true,
        }
    }
}

impl Default for ExplicitSpec {
    fn default() -> Self {
        ExplicitSpec {
            time_scale: 2e-5,
            fill_bulk_modulus: 2200.0,
            flow_ramp: 0.05,
            damping: 2600.0,
            wall_damping: -1.0,
            mass_scale: 1.0,
            target_dt: 0.0,
            courant: 0.8,
            taut_pressure_mmhg: 20.0,
            output_points: 0,
            max_steps: 20_000_000,
            wall_tangent: false,
        }
    }
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { vtk_every: 1 }
    }
}
