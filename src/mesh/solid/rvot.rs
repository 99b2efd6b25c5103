//! A parametric phantom of the right ventricular outflow tract (RVOT): a lumen swept
//! along a curved centreline with elliptic cross-sections, and a hex8 wall of uniform
//! thickness extruded outward from it (see [`super::extrude`]).
//!
//! Arc length s runs from the outflow-tract end (s = −L_o) through the valve level
//! (s = 0) to the end of the main pulmonary artery (s = L_m). With the smoothstep
//! S(u) = 3u² − 2u³, the centreline's tangent turns by φ_o over the outflow tract and by φ_m
//! over the MPA, the latter in a plane rotated by ψ about z:
//!   θ(s) = −φ_o S(−s/L_o) (s ≤ 0),   θ(s) = φ_m S(s/L_m) (s ≥ 0)
//!   t(s) = (sin θ, 0, cos θ) (s ≤ 0),  t(s) = (sin θ cos ψ, sin θ sin ψ, cos θ) (s ≥ 0)
//!   c(s) = ∫₀ˢ t dσ  (composite Simpson, 16 panels per element)
//! so c(0) = 0 and t(0) = e_z exactly, and the curvature κ = |θ'| vanishes at the valve
//! and at both held ends. Cross-section axes (n₁, n₂) are a rotation-minimising frame
//! (double reflection, Wang et al. 2008) started at the valve with n₁ = e_x, n₂ = e_y
//! and carried both ways, so the sections do not twist about the centreline. The lumen is
//!   p(s, α) = c(s) + a(s) cos α n₁(s) + b(s) sin α n₂(s),
//! 2a the AP and 2b the LAT diameter (the design's frame: AP is the extent along x), each
//! interpolated by smoothstep between the stations outflow, valve and MPA, so that
//! da/ds = 0 at every station. Nodes sit at α_k = 2πk/n_around with n_around a multiple of
//! 4, so nodes lie on both axes and the meshed valve section's extents are 2a and 2b
//! exactly. A ring of nodes lies at s = 0, in the plane z = 0.
//!
//! Volume: the sections are normal to the centreline and centred on it, so the lumen
//! volume is ∫ A(s) ds (the section's first moment about the centreline vanishes); an
//! inscribed n-gon of an ellipse has area (n/2) sin(2π/n) a b, the affine image of the
//! regular polygon's.

use super::extrude::extrude_lumen;
use super::hex::{cross, dot, norm, sub};
use super::{HexMesh, SolidMeshError};
use std::f64::consts::TAU;

/// Simpson panels per element for the centreline integral and the frame transport.
const PANELS: usize = 16;

/// A station's lumen diameters (mm): `ap` along n₁ (x at the valve), `lat` along n₂ (y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diameters {
    pub ap: f64,
    pub lat: f64,
}

/// The phantom's geometry (mm, degrees) and mesh counts.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomSpec {
    /// Centreline length from the outflow-tract end to the valve level, mm.
    pub outflow_length: f64,
    /// Centreline length from the valve level to the MPA end, mm.
    pub mpa_length: f64,
    pub outflow: Diameters,
    pub valve: Diameters,
    pub mpa: Diameters,
    /// Turning of the centreline over the outflow tract, in the x-z plane, degrees.
    pub outflow_bend_deg: f64,
    /// Turning of the centreline over the MPA, degrees.
    pub mpa_bend_deg: f64,
    /// Plane of the MPA's bend, rotated about z from the x-z plane (0: a planar arch), degrees.
    pub mpa_bend_azimuth_deg: f64,
    pub thickness: f64,
    pub layers: usize,
    /// Elements around (a multiple of 4).
    pub n_around: usize,
    /// Elements along, split between the outflow tract and the MPA in proportion to length.
    pub n_along: usize,
}

/// A named station of the generated phantom: where it is and its section frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    pub name: &'static str,
    pub s: f64,
    pub centre: [f64; 3],
    pub tangent: [f64; 3],
    /// n₁: the AP axis of the section.
    pub ap_axis: [f64; 3],
    /// n₂ = t × n₁: the LAT axis.
    pub lat_axis: [f64; 3],
    pub diameters: Diameters,
    /// The lumen nodes of the station's ring, in increasing α.
    pub ring: Vec<usize>,
}

/// The generated wall and its stations (outflow, valve, mpa).
#[derive(Debug, Clone)]
pub struct Phantom {
    pub mesh: HexMesh,
    pub stations: Vec<Station>,
}

impl Phantom {
    pub fn station(&self, name: &str) -> Option<&Station> {
        self.stations.iter().find(|s| s.name == name)
    }
}

fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

impl PhantomSpec {
    fn bad(field: &str, value: impl std::fmt::Display, expected: &str) -> SolidMeshError {
        SolidMeshError::BadSpec {
            reason: format!("RVOT phantom {field} = {value}; expected {expected}"),
        }
    }

    pub fn validate(&self) -> Result<(), SolidMeshError> {
        let lengths = [
            ("outflow_length", self.outflow_length),
            ("mpa_length", self.mpa_length),
            ("thickness", self.thickness),
            ("outflow.ap_diameter", self.outflow.ap),
            ("outflow.lat_diameter", self.outflow.lat),
            ("valve.ap_diameter", self.valve.ap),
            ("valve.lat_diameter", self.valve.lat),
            ("mpa.ap_diameter", self.mpa.ap),
            ("mpa.lat_diameter", self.mpa.lat),
        ];
        for (name, v) in lengths {
            if !(v.is_finite() && v > 0.0) {
                return Err(Self::bad(name, v, "a finite length > 0 mm"));
            }
        }
        for (name, v) in [
            ("outflow_bend_deg", self.outflow_bend_deg),
            ("mpa_bend_deg", self.mpa_bend_deg),
        ] {
            if !(v.is_finite() && v.abs() < 90.0) {
                return Err(Self::bad(name, v, "a turning angle in (-90, 90) degrees"));
            }
        }
        if !self.mpa_bend_azimuth_deg.is_finite() {
            return Err(Self::bad(
                "mpa_bend_azimuth_deg",
                self.mpa_bend_azimuth_deg,
                "a finite angle",
            ));
        }
        if self.n_around < 8 || !self.n_around.is_multiple_of(4) {
            return Err(Self::bad(
                "n_around",
                self.n_around,
                "a multiple of 4, at least 8 (nodes on both section axes)",
            ));
        }
        if self.n_along < 2 || self.layers < 1 {
            return Err(Self::bad(
                "n_along / layers",
                format!("{} / {}", self.n_along, self.layers),
                "at least 2 elements along and 1 layer",
            ));
        }
        // Sections normal to the centreline overlap on the inside of a bend whose radius
        // is below the section's reach; the smoothstep's peak curvature is 1.5 φ / L.
        let reach = [self.outflow, self.valve, self.mpa]
            .iter()
            .map(|d| 0.5 * d.ap.max(d.lat))
            .fold(0.0, f64::max)
            + self.thickness;
        for (name, phi, len) in [
            ("outflow_bend_deg", self.outflow_bend_deg, self.outflow_length),
            ("mpa_bend_deg", self.mpa_bend_deg, self.mpa_length),
        ] {
            let kappa = 1.5 * phi.abs().to_radians() / len;
            if kappa * reach >= 0.8 {
                return Err(Self::bad(
                    name,
                    phi,
                    &format!(
                        "a bend whose radius ({:.1} mm) clearly exceeds the section's reach ({reach:.1} mm); \
                         lengthen the segment or bend less",
                        1.0 / kappa
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Elements in the outflow tract and in the MPA.
    fn split(&self) -> (usize, usize) {
        let total = self.outflow_length + self.mpa_length;
        let n_o = ((self.n_along as f64 * self.outflow_length / total).round() as usize).clamp(1, self.n_along - 1);
        (n_o, self.n_along - n_o)
    }

    /// The unit tangent at arc length s.
    pub fn tangent(&self, s: f64) -> [f64; 3] {
        if s <= 0.0 {
            let th = -self.outflow_bend_deg.to_radians() * smoothstep(-s / self.outflow_length);
            [th.sin(), 0.0, th.cos()]
        } else {
            let th = self.mpa_bend_deg.to_radians() * smoothstep(s / self.mpa_length);
            let psi = self.mpa_bend_azimuth_deg.to_radians();
            [th.sin() * psi.cos(), th.sin() * psi.sin(), th.cos()]
        }
    }

    /// Lumen diameters at arc length s, smoothstep between the stations.
    pub fn diameters(&self, s: f64) -> Diameters {
        let (end, u) = if s <= 0.0 {
            (self.outflow, -s / self.outflow_length)
        } else {
            (self.mpa, s / self.mpa_length)
        };
        let w = smoothstep(u);
        Diameters {
            ap: self.valve.ap + w * (end.ap - self.valve.ap),
            lat: self.valve.lat + w * (end.lat - self.valve.lat),
        }
    }

    /// The smooth lumen's volume ∫ π a b ds (mm³), by Simpson's rule on 4000 panels.
    pub fn smooth_lumen_volume(&self) -> f64 {
        let area = |s: f64| {
            let d = self.diameters(s);
            std::f64::consts::PI * 0.25 * d.ap * d.lat
        };
        simpson(&area, -self.outflow_length, 0.0, 2000) + simpson(&area, 0.0, self.mpa_length, 2000)
    }
}

/// A section frame on the centreline: centre, unit tangent, AP axis n₁ and LAT axis
/// n₂ = t × n₁ (the generator's frame at the rings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub centre: [f64; 3],
    pub tangent: [f64; 3],
    pub ap_axis: [f64; 3],
    pub lat_axis: [f64; 3],
}

/// Largest arc-length step of [`PhantomSpec::frame_at`], mm: the transport's error per
/// step is of order h⁵ κ⁴, far below rounding at this step.
const FRAME_STEP: f64 = 0.1;

impl PhantomSpec {
    /// Arc length of a named station ("outflow", "valve", "mpa"), mm.
    pub fn station_s(&self, name: &str) -> Option<f64> {
        match name {
            "outflow" => Some(-self.outflow_length),
            "valve" => Some(0.0),
            "mpa" => Some(self.mpa_length),
            _ => None,
        }
    }

    /// The rotation-minimising frame at arc length s (clamped to the phantom), carried from
    /// the valve's (c = 0, t = e_z, n₁ = e_x) in steps of at most [`FRAME_STEP`]. At the
    /// valve it is that frame exactly.
    pub fn frame_at(&self, s: f64) -> Frame {
        let s = s.clamp(-self.outflow_length, self.mpa_length);
        let steps = (s.abs() / FRAME_STEP).ceil() as usize;
        let mut f = [[0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
        for i in 0..steps {
            let (a, b) = (s * i as f64 / steps as f64, s * (i + 1) as f64 / steps as f64);
            f = transport(self, (f[0], f[1], f[2]), a, b);
        }
        Frame {
            centre: f[0],
            tangent: f[1],
            ap_axis: f[2],
            lat_axis: cross(f[1], f[2]),
        }
    }
}

fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, panels: usize) -> f64 {
    let h = (b - a) / panels as f64;
    let mut sum = f(a) + f(b);
    for i in 1..panels {
        sum += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

/// A frame (point, tangent, n₁) carried from s0 to s1 by one double reflection.
fn transport(spec: &PhantomSpec, from: ([f64; 3], [f64; 3], [f64; 3]), s0: f64, s1: f64) -> [[f64; 3]; 3] {
    let (x0, t0, r0) = from;
    // c(s1) = c(s0) + ∫ t ds; a step is 1/PANELS of an element, so two Simpson panels
    // leave an error of order (h/PANELS)⁵ κ⁴.
    let x1: [f64; 3] = std::array::from_fn(|k| x0[k] + simpson(&|s| spec.tangent(s)[k], s0, s1, 2));
    let t1 = spec.tangent(s1);
    let reflect = |v: [f64; 3], n: [f64; 3], c: f64| {
        let k = 2.0 * dot(n, v) / c;
        [v[0] - k * n[0], v[1] - k * n[1], v[2] - k * n[2]]
    };
    let v1 = sub(x1, x0);
    let c1 = dot(v1, v1);
    let (r_l, t_l) = (reflect(r0, v1, c1), reflect(t0, v1, c1));
    let v2 = sub(t1, t_l);
    let c2 = dot(v2, v2);
    let r1 = if c2 > 1e-30 { reflect(r_l, v2, c2) } else { r_l };
    // Re-orthonormalise against the exact tangent: the reflections keep it to rounding.
    let r1 = sub(r1, t1.map(|c| c * dot(r1, t1)));
    let l = norm(r1);
    [x1, t1, r1.map(|c| c / l)]
}

/// Generate the phantom. Node sets of the wall: "held" (both end annuli), "end_outflow",
/// "end_mpa", "inner", "outer", "valve" (the lumen ring at s = 0); face sets "inner"
/// (normals out of the lumen, as the tube's) and "outer".
pub fn phantom(spec: &PhantomSpec) -> Result<Phantom, SolidMeshError> {
    spec.validate()?;
    let (n_o, n_m) = spec.split();
    let na = spec.n_around;
    let s_of = |j: usize| {
        if j <= n_o {
            -spec.outflow_length * (n_o - j) as f64 / n_o as f64
        } else {
            spec.mpa_length * (j - n_o) as f64 / n_m as f64
        }
    };
    let n_rings = n_o + n_m + 1;
    // Frames at the rings, carried from the valve ring (j = n_o) both ways in PANELS
    // reflections per element.
    let mut frames = vec![[[0.0; 3]; 3]; n_rings];
    frames[n_o] = [[0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let mut walk = |range: Vec<usize>, step: isize| {
        for j in range {
            let prev = (j as isize - step) as usize;
            let (s0, s1) = (s_of(prev), s_of(j));
            let mut f = frames[prev];
            for p in 0..PANELS {
                let a = s0 + (s1 - s0) * p as f64 / PANELS as f64;
                let b = s0 + (s1 - s0) * (p + 1) as f64 / PANELS as f64;
                f = transport(spec, (f[0], f[1], f[2]), a, b);
            }
            frames[j] = f;
        }
    };
    walk((n_o + 1..n_rings).collect(), 1);
    walk((0..n_o).rev().collect(), -1);
    let mut nodes = Vec::with_capacity(n_rings * na);
    for (j, [c, t, n1]) in frames.iter().enumerate() {
        let n2 = cross(*t, *n1);
        let d = spec.diameters(s_of(j));
        for k in 0..na {
            let (sn, cs) = (TAU * k as f64 / na as f64).sin_cos();
            let (u, v) = (0.5 * d.ap * cs, 0.5 * d.lat * sn);
            nodes.push(std::array::from_fn(|i| c[i] + u * n1[i] + v * n2[i]));
        }
    }
    let id = |k: usize, j: usize| j * na + k % na;
    let mut quads = Vec::with_capacity(na * (n_rings - 1));
    for j in 0..n_rings - 1 {
        for k in 0..na {
            quads.push([id(k, j), id(k + 1, j), id(k + 1, j + 1), id(k, j + 1)]);
        }
    }
    let mut mesh = extrude_lumen(&nodes, &quads, spec.thickness, spec.layers)?;
    let per = spec.layers + 1;
    let ring = |j: usize| (0..na).map(|k| id(k, j) * per).collect::<Vec<usize>>();
    let annulus = |j: usize| {
        let mut v: Vec<usize> = ring(j).iter().flat_map(|&n| n..n + per).collect();
        v.sort_unstable();
        v
    };
    mesh.node_sets.insert("end_outflow".into(), annulus(0));
    mesh.node_sets.insert("end_mpa".into(), annulus(n_rings - 1));
    let mut valve_ring = ring(n_o);
    mesh.node_sets.insert("valve".into(), {
        valve_ring.sort_unstable();
        valve_ring
    });
    let station = |name: &'static str, j: usize, diameters: Diameters| {
        let [c, t, n1] = frames[j];
        Station {
            name,
            s: s_of(j),
            centre: c,
            tangent: t,
            ap_axis: n1,
            lat_axis: cross(t, n1),
            diameters,
            ring: ring(j),
        }
    };
    let stations = vec![
        station("outflow", 0, spec.outflow),
        station("valve", n_o, spec.valve),
        station("mpa", n_rings - 1, spec.mpa),
    ];
    Ok(Phantom { mesh, stations })
}
