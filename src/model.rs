//! The discrete model built once from a problem: mesh, elements with their reference
//! data, the membrane law, thickness, which degrees of freedom are held, and the
//! reference enclosed volume. Solvers take `&Model` and never change it.
//!
//! Enclosed volume: V(x) = Σ_quads V_q(x) + Σ_cap triangles V_t(apex, x_a, x_b), each the
//! exact (1/3)∮ x·n dA of its facet (`constraint::volume`).

use crate::constraint::volume::{quad_volume, triangle_volume};
use crate::element::MembraneQuad;
use crate::material::{MembraneOgden, Ogden};
use crate::mesh::{self, MeshError, SurfaceMesh};
use crate::observe::section::quad_edges;
use crate::problem::{EndCondition, Problem};

/// Bad model input: a mesh or material that cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("balloon.ogden: {0}")]
    Material(#[from] crate::material::MaterialError),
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
    /// Wall density, t/mm³ (explicit dynamics only; `balloon.density`).
    pub density: f64,
    pub dofs: DofMap,
    /// Enclosed volume of the reference (stress-free) surface, mm³.
    pub v_ref: f64,
    /// Recorded volume at zero pressure, ml: reported volume = v0 + (V − V_ref).
    pub v0_ml: f64,
    /// The spatial plane z = section_z where diameters are measured.
    pub section_z: f64,
    pub edges: Vec<[usize; 2]>,
}

impl Model {
    /// Build the balloon model of a problem.
    pub fn from_problem(problem: &Problem) -> Result<Model, ModelError> {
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
        Ok(model)
    }

    /// Build from parts (verification cases use their own meshes and supports).
    pub fn new(
        mesh: SurfaceMesh,
        held: &[bool],
        law: MembraneOgden,
        thickness: f64,
        v0_ml: f64,
    ) -> Result<Model, ModelError> {
        mesh::check_closed(&mesh)?;
        let elements = mesh
            .quads
            .iter()
            .enumerate()
            .map(|(e, &q)| MembraneQuad::new(e, q, &mesh.nodes))
            .collect::<Result<Vec<_>, _>>()?;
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
            density: crate::problem::DEFAULT_DENSITY,
            dofs: DofMap::new(held),
            v_ref: 0.0,
            v0_ml,
            section_z: 0.5 * (z_min + z_max),
            edges,
            mesh,
        };
        model.v_ref = model.enclosed_volume(&model.mesh.nodes);
        Ok(model)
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

    /// Total membrane energy at positions `x` (N·mm).
    pub fn membrane_energy(&self, x: &[[f64; 3]]) -> f64 {
        self.elements
            .iter()
            .map(|e| e.energy(&e.nodes.map(|n| x[n]), self.thickness, &self.law))
            .sum()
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

    /// Scale of the membrane's in-plane stiffness, μ0 H (N/mm): the unit of regularisation.
    pub fn stiffness_scale(&self) -> f64 {
        self.law.ogden.initial_shear_modulus() * self.thickness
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
