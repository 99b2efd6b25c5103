//! The discrete model built once from a problem: mesh, elements with their reference
//! data, the membrane law, thickness, which degrees of freedom are held, and the
//! reference enclosed volume. Solvers take `&Model` and never change it.
//!
//! Enclosed volume: V(x) = Σ_quads V_q(x) + Σ_cap triangles V_t(apex, x_a, x_b), each the
//! exact (1/3)∮ x·n dA of its facet (`constraint::volume`).

use crate::constraint::volume::{quad_volume, triangle_volume};
use crate::element::hex8::{Formulation, Hex8, HexError};
use crate::element::MembraneQuad;
use crate::material::wall::{WallError, WallLaw, WallMaterial};
use crate::material::{MembraneOgden, Ogden};
use crate::mesh::solid::{self, HexMesh, SolidMeshError};
use crate::mesh::{self, CapFan, MeshError, SurfaceMesh};
use crate::observe::section::quad_edges;
use crate::problem::{Cavity, EndCondition, Problem, SiteSpec};

/// Bad model input: a mesh or material that cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("balloon.ogden: {0}")]
    Material(#[from] crate::material::MaterialError),
    #[error(transparent)]
    Wall(#[from] WallError),
    #[error("site mesh: {0}")]
    SolidMesh(#[from] SolidMeshError),
    #[error("site mesh: {0}")]
    Hex(#[from] HexError),
    #[error("{0}")]
    Unsupported(String),
}

/// The site's wall: hex8 elements on the global nodes.
#[derive(Debug, Clone)]
pub struct Wall {
    pub mesh: HexMesh,
    pub hexes: Vec<Hex8>,
    pub material: WallMaterial,
    /// Wall thickness (mm), for the regularisation scale.
    pub thickness: f64,
}

/// Which degrees of freedom (3 per node) are unknowns, and their equation numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    pub equation: Vec<Option<usize>>,
    pub n_free: usize,
}

impl DofMap {
    /// From a per-dof "held" flag.
    pub fn new(held: &[bool]) -> DofMap {
        let mut n_free = 0;
        let equation = held
            .iter()
            .map(|&h| {
                (!h).then(|| {
                    n_free += 1;
                    n_free - 1
                })
            })
            .collect();
        DofMap { equation, n_free }
    }
}

/// The balloon model.
#[derive(Debug, Clone)]
pub struct Model {
    pub mesh: SurfaceMesh,
    pub elements: Vec<MembraneQuad>,
    pub law: MembraneOgden,
    /// Reference wall thickness, mm.
    pub thickness: f64,
    /// Per-element factor on `thickness` (empty: uniform), from `balloon.thickness_gradient`.
    pub thickness_factor: Vec<f64>,
    /// Wall density, t/mm³ (explicit dynamics only; `balloon.density`).
    pub density: f64,
    pub dofs: DofMap,
    /// Enclosed volume of the reference (stress-free) surface, mm³.
    pub v_ref: f64,
    /// Recorded volume at zero pressure, ml: reported volume = v0 + (V − V_start).
    pub v0_ml: f64,
    /// Positions the inflation starts from (the reference, or a deflated start).
    pub start: Vec<[f64; 3]>,
    /// Enclosed volume of the start positions, mm³.
    pub v_start: f64,
    /// The spatial plane z = section_z where diameters are measured.
    pub section_z: f64,
    pub edges: Vec<[usize; 2]>,
    /// The site's wall, if any.
    pub wall: Option<Wall>,
    /// A rigid cylinder with its penalty stiffness (N/mm), if any.
    pub rigid_cylinder: Option<(crate::contact::RigidCylinder, f64)>,
}

/// The wall of a tube site, with its lumen as a closed surface (the cavity of test 2).
fn tube_site(site: &SiteSpec) -> Result<(Wall, SurfaceMesh, Vec<bool>), ModelError> {
    if !site.mesh_file.is_empty() {
        return mesh_file_site(site);
    }
    let t = &site.tube;
    let spec = solid::TubeSpec {
        inner_diameter: t.inner_diameter,
        thickness: t.thickness,
        length: t.length,
        n_radial: t.n_radial,
        n_around: t.n_around,
        n_along: t.n_along,
        z_center: 0.0,
    };
    let hex_mesh = solid::tube(&spec)?;
    let mut held = vec![false; 3 * hex_mesh.nodes.len()];
    for set in ["end_bottom", "end_top"] {
        for &n in &hex_mesh.node_sets[set] {
            held[3 * n..3 * n + 3].fill(true);
        }
    }
    let lumen = SurfaceMesh {
        nodes: hex_mesh.nodes.clone(),
        quads: hex_mesh.face_sets["inner"].clone(),
        caps: spec
            .lumen_caps()
            .into_iter()
            .map(|c| CapFan {
                apex: c.apex,
                ring: c.ring,
            })
            .collect(),
        rings: spec.lumen_rings().to_vec(),
    };
    Ok((wall_from_mesh(site, hex_mesh, t.thickness)?, lumen, held))
}

fn wall_from_mesh(site: &SiteSpec, hex_mesh: HexMesh, thickness: f64) -> Result<Wall, ModelError> {
    solid::check_hex_mesh(&hex_mesh)?;
    let law: WallLaw = site.wall.law.parse()?;
    let material = WallMaterial::new(law, site.wall.e, site.wall.nu)?;
    let formulation = Formulation {
        incompatible_modes: site.wall.incompatible_modes,
        mean_dilatation: site.wall.mean_dilatation,
    };
    let hexes = hex_mesh
        .hexes
        .iter()
        .enumerate()
        .map(|(e, &nodes)| Hex8::with_formulation(e, nodes, &hex_mesh.nodes, formulation))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Wall {
        mesh: hex_mesh,
        hexes,
        material,
        thickness,
    })
}

/// A wall read from a Gmsh file: node group "held", surface "lumen" (oriented here into
/// the wall), the lumen closed by caps over its end loops.
fn mesh_file_site(site: &SiteSpec) -> Result<(Wall, SurfaceMesh, Vec<bool>), ModelError> {
    let mut hex_mesh = solid::read_msh(&site.mesh_file)?;
    let missing = |what: &str| {
        ModelError::Unsupported(format!(
            "{}: no physical group \"{what}\" (expected a node group \"held\" and a surface \"lumen\")",
            site.mesh_file
        ))
    };
    let held_nodes = hex_mesh.node_sets.get("held").cloned().ok_or_else(|| missing("held"))?;
    if !hex_mesh.face_sets.contains_key("lumen") {
        return Err(missing("lumen"));
    }
    solid::orient_face_set(&mut hex_mesh, "lumen", solid::FaceSide::IntoSolid)?;
    let lumen = mesh::lumen::closed_lumen(&hex_mesh.nodes, &hex_mesh.face_sets["lumen"])?;
    let mut held = vec![false; 3 * hex_mesh.nodes.len()];
    for n in held_nodes {
        held[3 * n..3 * n + 3].fill(true);
    }
    // Thickness for the regularisation scale only: volume over lumen area.
    let area: f64 = lumen
        .quads
        .iter()
        .map(|q| norm3(solid::hex::quad_vector_area(&hex_mesh.nodes, q)))
        .sum();
    let thickness = hex_mesh.volume() / area.max(f64::MIN_POSITIVE);
    Ok((wall_from_mesh(site, hex_mesh, thickness)?, lumen, held))
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Model {
    /// Build the balloon model of a problem.
    pub fn from_problem(problem: &Problem) -> Result<Model, ModelError> {
        match (&problem.site, problem.inflation.cavity) {
            (None, _) => Model::balloon_alone(problem),
            (Some(site), Cavity::Lumen) => {
                let (wall, lumen, held) = tube_site(site)?;
                // The lumen is a cavity, not a membrane: no membrane elements; the law
                // and thickness are unused placeholders.
                let law = MembraneOgden::ptsx405();
                let mut model = Model::with_membranes(
                    lumen,
                    &held,
                    law,
                    problem.balloon.thickness,
                    problem.inflation.v0_ml,
                    false,
                )?;
                model.wall = Some(wall);
                Ok(model)
            }
            (Some(_), Cavity::Balloon) => Err(ModelError::Unsupported(
                "a balloon inside a site needs balloon-wall contact, which is not built yet (issue 3); \
                 set inflation.cavity = \"lumen\" to fill the site alone"
                    .into(),
            )),
        }
    }

    fn balloon_alone(problem: &Problem) -> Result<Model, ModelError> {
        let b = &problem.balloon;
        let surface = mesh::revolve_profile(&b.profile, b.n_around, b.element_length)?;
        let ogden = Ogden::new(b.ogden.mu.clone(), b.ogden.alpha.clone(), b.ogden.d.clone())?;
        let law = MembraneOgden {
            ogden,
            relaxed: b.relaxed,
            compression_stiffness: b.compression_stiffness,
        };
        let mut held = vec![false; 3 * surface.nodes.len()];
        for ring in &surface.rings {
            for &node in ring {
                match b.ends {
                    EndCondition::Fixed => held[3 * node..3 * node + 3].fill(true),
                    EndCondition::Axial => held[3 * node + 2] = true,
                }
            }
        }
        let mut model = Model::new(surface, &held, law, b.thickness, problem.inflation.v0_ml)?;
        model.density = b.density;
        if b.thickness_gradient != 0.0 {
            model.thickness_factor = model.linear_thickness_factor(b.thickness_gradient);
        }
        model.rigid_cylinder = problem.contact.as_ref().map(|c| {
            (
                crate::contact::RigidCylinder {
                    radius: c.rigid_cylinder_radius,
                },
                c.penalty,
            )
        });
        if b.start_radius > 0.0 {
            model.deflate_to(b.start_radius)?;
        }
        Ok(model)
    }

    /// The deflated start: every node farther than `radius` from the axis moved radially
    /// onto it. With the tension-field law this folded state costs only the residual
    /// compressive energy (ε W_ps of compressed states), so no crimp simulation is needed;
    /// the first increments re-establish equilibrium at near-zero pressure.
    pub fn deflate_to(&mut self, radius: f64) -> Result<(), ModelError> {
        let mut start = self.mesh.nodes.clone();
        for (n, p) in start.iter_mut().enumerate() {
            let r = p[0].hypot(p[1]);
            if r > radius {
                let held = (0..3).any(|c| self.dofs.equation[3 * n + c].is_none());
                if held {
                    return Err(ModelError::Unsupported(format!(
                        "balloon.start_radius = {radius} mm: held node {n} lies at r = {r:.3} mm; the holders cannot move"
                    )));
                }
                p[0] *= radius / r;
                p[1] *= radius / r;
            }
        }
        self.v_start = self.enclosed_volume(&start);
        self.start = start;
        Ok(())
    }

    /// Build from parts (verification cases use their own meshes and supports).
    pub fn new(
        mesh: SurfaceMesh,
        held: &[bool],
        law: MembraneOgden,
        thickness: f64,
        v0_ml: f64,
    ) -> Result<Model, ModelError> {
        Model::with_membranes(mesh, held, law, thickness, v0_ml, true)
    }

    /// As `new`; with `membranes = false` the cavity surface carries no membrane
    /// elements (a site's lumen).
    fn with_membranes(
        mesh: SurfaceMesh,
        held: &[bool],
        law: MembraneOgden,
        thickness: f64,
        v0_ml: f64,
        membranes: bool,
    ) -> Result<Model, ModelError> {
        mesh::check_closed(&mesh)?;
        let elements = if membranes {
            mesh.quads
                .iter()
                .enumerate()
                .map(|(e, &q)| MembraneQuad::new(e, q, &mesh.nodes))
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let (z_min, z_max) = mesh
            .nodes
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[2]), hi.max(p[2]))
            });
        let edges = quad_edges(&mesh.quads);
        let mut model = Model {
            elements,
            law,
            thickness,
            thickness_factor: Vec::new(),
            density: crate::problem::DEFAULT_DENSITY,
            dofs: DofMap::new(held),
            v_ref: 0.0,
            start: Vec::new(),
            v_start: 0.0,
            v0_ml,
            section_z: 0.5 * (z_min + z_max),
            edges,
            mesh,
            wall: None,
            rigid_cylinder: None,
        };
        model.v_ref = model.enclosed_volume(&model.mesh.nodes);
        model.start = model.mesh.nodes.clone();
        model.v_start = model.v_ref;
        Ok(model)
    }

    /// Factor 1 + g ζ per membrane element, ζ ∈ [−1, 1] the reference centroid's axial
    /// position between the mesh's end planes (a thickness gradient along the axis).
    pub fn linear_thickness_factor(&self, g: f64) -> Vec<f64> {
        let (z_min, z_max) = self
            .mesh
            .nodes
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[2]), hi.max(p[2]))
            });
        let (mid, half) = (0.5 * (z_min + z_max), (0.5 * (z_max - z_min)).max(f64::MIN_POSITIVE));
        self.elements
            .iter()
            .map(|e| {
                let z = 0.25 * e.nodes.iter().map(|&n| self.mesh.nodes[n][2]).sum::<f64>();
                1.0 + g * (z - mid) / half
            })
            .collect()
    }

    /// Thickness of membrane element `k`, mm.
    pub fn element_thickness(&self, k: usize) -> f64 {
        self.thickness * self.thickness_factor.get(k).copied().unwrap_or(1.0)
    }

    /// Enclosed volume of the surface at node positions `x` (mm³).
    pub fn enclosed_volume(&self, x: &[[f64; 3]]) -> f64 {
        let quads: f64 = self.mesh.quads.iter().map(|q| quad_volume(&q.map(|n| x[n]))).sum();
        let caps: f64 = self
            .mesh
            .cap_triangles()
            .map(|(apex, a, b)| triangle_volume(&[apex, x[a], x[b]]))
            .sum();
        quads + caps
    }

    /// Reference area per node (a quarter of each adjacent quad), mm².
    pub fn nodal_areas(&self) -> Vec<f64> {
        let mut areas = vec![0.0; self.mesh.nodes.len()];
        for e in &self.elements {
            let quarter = 0.25 * e.reference_area();
            for &n in &e.nodes {
                areas[n] += quarter;
            }
        }
        areas
    }

    /// Scale of the structure's in-plane stiffness (N/mm): μ0 H of the balloon, or the
    /// wall's shear modulus times its thickness when there is no balloon; the unit of
    /// the regularisation.
    pub fn stiffness_scale(&self) -> f64 {
        match (&self.wall, self.elements.is_empty()) {
            (Some(w), true) => w.material.shear_modulus() * w.thickness,
            _ => self.law.ogden.initial_shear_modulus() * self.thickness,
        }
    }

    /// Regularisation weight per node: nodal reference area over the mean for membrane
    /// nodes, nodal reference volume over the mean for wall nodes (dimensionless).
    pub fn shift_weights(&self) -> Vec<f64> {
        let area = self.nodal_areas();
        let mut volume = vec![0.0; self.mesh.nodes.len()];
        if let Some(w) = &self.wall {
            for h in &w.hexes {
                for &n in &h.nodes {
                    volume[n] += h.volume / 8.0;
                }
            }
        }
        let mean = |v: &[f64]| {
            let (sum, count) = v
                .iter()
                .filter(|x| **x > 0.0)
                .fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
            if count == 0 {
                1.0
            } else {
                sum / count as f64
            }
        };
        let (ma, mv) = (mean(&area), mean(&volume));
        area.iter()
            .zip(&volume)
            .map(|(a, v)| (a / ma + v / mv).max(1e-3))
            .collect()
    }

    /// Positions from the reference plus the free unknowns `u` (displacements).
    pub fn positions(&self, u: &[f64]) -> Vec<[f64; 3]> {
        let mut x = self.mesh.nodes.clone();
        for (dof, eq) in self.dofs.equation.iter().enumerate() {
            if let Some(i) = eq {
                x[dof / 3][dof % 3] += u[*i];
            }
        }
        x
    }
}
