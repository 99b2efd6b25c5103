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
use crate::mesh::placement::{check_fold_fits, Placement};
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
    #[error("site.surface_file: {0}")]
    Stl(#[from] crate::mesh::stl::StlError),
    #[error("{0}")]
    Placement(#[from] crate::mesh::placement::PlacementError),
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
    /// Global number of the mesh's node 0 (the balloon's nodes come first when the
    /// balloon is inside the site; 0 when the lumen is the cavity). `hexes` carry global
    /// node numbers, `mesh` its own.
    pub first_node: usize,
    /// Wall density, t/mm³ (explicit dynamics only; `site.wall.density`).
    pub density: f64,
    /// Per-hex law with site terms (`site`), empty: `material` everywhere.
    pub element_materials: Vec<WallMaterial>,
}

impl Wall {
    /// The law of hex `k`.
    pub fn material_of(&self, k: usize) -> &WallMaterial {
        self.element_materials.get(k).unwrap_or(&self.material)
    }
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

    /// Each equation's node and component (x, y, z = 0, 1, 2): the blocks and the rigid
    /// motions of the multigrid route's aggregation.
    pub fn equation_nodes(&self) -> (Vec<usize>, Vec<usize>) {
        let (mut node_of, mut component_of) = (vec![0; self.n_free], vec![0; self.n_free]);
        for (dof, eq) in self.equation.iter().enumerate() {
            if let Some(i) = eq {
                (node_of[*i], component_of[*i]) = (dof / 3, dof % 3);
            }
        }
        (node_of, component_of)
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
    /// Per-element factor on `thickness` (empty: uniform), from `balloon.thickness_gradient`
    /// and `balloon.cone_thickening`.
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
    /// Further planes whose diameters are recorded too (`observation.extra_sections_mm`).
    pub extra_section_z: Vec<f64>,
    pub edges: Vec<[usize; 2]>,
    /// The site's wall, if any.
    pub wall: Option<Wall>,
    /// A rigid cylinder with its penalty stiffness (N/mm), if any.
    pub rigid_cylinder: Option<(crate::contact::RigidCylinder, f64)>,
    /// The compressive stiffness of a deflated start, referred to the start state.
    pub stabiliser: Option<Stabiliser>,
    /// Balloon-wall contact (a balloon inside a site).
    pub wall_contact: Option<WallContact>,
    /// Perivascular springs on the wall's outer surface (`site::support`).
    pub support: Option<crate::site::support::Support>,
    /// A balloon inside a site: the smallest distance from a start node to the lumen
    /// (positive inside), mm.
    pub start_gap_mm: Option<f64>,
}

/// The residual stiffness ε W_ps of the relaxed law, referred to the start state of a
/// deflated balloon instead of its stress-free reference.
///
/// The law is W_ε = (1 − ε) W_rel(C) + ε W_ps(C) (module `material::membrane`). Folded
/// into a smaller site, C of the reference is compressed and ε W_ps(C) pushes the fold
/// open with a compressive stress, whose geometric stiffness is negative for every
/// out-of-plane mode of a membrane (no bending to stop it): K̃ turns indefinite at the
/// mesh scale. Here the split is (1 − ε) W_rel(C) + ε W_ps(C_s), with C_s the Cauchy–Green
/// tensor relative to the start positions: the start is stress-free, its tangent is
/// ε times a taut membrane's, and the stabiliser's stress grows only with the stretch
/// from the start. Where the start is the reference the law is unchanged. Its effect on
/// pressure is measured by varying ε (notes/verification.md).
#[derive(Debug, Clone)]
pub struct Stabiliser {
    /// Elements with the start positions as their reference, one per membrane quad.
    pub elements: Vec<MembraneQuad>,
    /// Unrelaxed plane-stress law (relaxed = false).
    pub law: MembraneOgden,
    /// ε H, mm.
    pub thickness: f64,
    /// ε.
    pub fraction: f64,
}

/// Frictionless contact between the balloon's nodes (slaves) and the wall's lumen faces
/// (masters, oriented into the wall), by augmented Lagrangian (see `assembly::contact`).
#[derive(Debug, Clone)]
pub struct WallContact {
    /// Master faces: the lumen quads, global node numbers, normals into the wall.
    pub faces: Vec<[usize; 4]>,
    /// The face across each local edge of every face (`contact::smooth::face_neighbours`).
    pub neighbours: Vec<[Option<usize>; 4]>,
    /// The faces around each lumen node (`contact::smooth::faces_by_node`); the topology
    /// never changes, so the pattern builds read it rather than rebuild it.
    pub faces_of_node: std::collections::HashMap<usize, Vec<usize>>,
    /// Slave nodes: free balloon nodes.
    pub slaves: Vec<usize>,
    /// Penalty of each slave (N/mm): the penalty of a node of mean area × area / mean.
    pub penalty: Vec<f64>,
    /// Reference (tributary) area of each slave, mm².
    pub areas: Vec<f64>,
    /// Only faces within this distance of a slave are searched (mm).
    pub search_radius: f64,
    /// Largest penetration accepted after the multiplier updates (mm).
    pub penetration_tol: f64,
    pub max_updates: usize,
    /// Gaps to the lumen smoothed through its nodal normals (else to the flat faces).
    pub smooth: bool,
    /// The smoothed lumen's edge curves (`site.contact.surface` "smooth" or "hermite").
    pub edges: crate::contact::smooth::Edges,
    /// The spline patch of each lumen face (`site.contact.surface = "spline"` or
    /// `"catmull_rom"`; empty otherwise, and None at a face outside a regular grid, which
    /// keeps the Coons patch).
    pub spline: Vec<Option<crate::contact::spline::SplineStencil>>,
    /// Tangential sticking stiffness of each slave (N/mm; all 0 when frictionless,
    /// `site.contact.sticking`): `solve::implicit` holds the slaves closed at the last
    /// converged state there, tangentially.
    pub sticking: Vec<f64>,
}

impl WallContact {
    /// The lumen at the wall's positions `x`, with the Coons patches' nodal `normals`
    /// (unused where every face has a spline patch).
    pub fn lumen<'a>(&'a self, normals: &'a [[f64; 3]], x: &'a [[f64; 3]]) -> crate::contact::smooth::Lumen<'a> {
        crate::contact::smooth::Lumen {
            faces: &self.faces,
            neighbours: &self.neighbours,
            stencils: &self.spline,
            edges: self.edges,
            normals,
            x,
        }
    }

    /// The spline patch of lumen face `face`, if it has one.
    pub fn stencil(&self, face: usize) -> Option<&crate::contact::spline::SplineStencil> {
        self.spline.get(face).and_then(Option::as_ref)
    }

    /// Whether every lumen face has a spline patch: the gaps then need no nodal normals.
    pub fn spline_everywhere(&self) -> bool {
        !self.spline.is_empty() && self.spline.iter().all(Option::is_some)
    }

    /// Whether the implicit solver holds closed slaves tangentially (`site.contact.sticking`).
    pub fn sticks(&self) -> bool {
        self.sticking.iter().any(|&k| k > 0.0)
    }
}

/// The wall of a tube site, with its lumen as a closed surface (the cavity of test 2).
///
/// `half_facet_turn` turns the generated tube about its axis by half a lumen facet, so that
/// a balloon revolved from θ = 0 faces the lumen's face centres rather than its vertex
/// lines: a node level with a vertex of a faceted lumen is the one place where the
/// node-to-surface gap is not twice differentiable (notes/decisions.md).
fn tube_site(site: &SiteSpec, half_facet_turn: bool) -> Result<(Wall, SurfaceMesh, Vec<bool>), ModelError> {
    if !site.mesh_file.is_empty() {
        return mesh_file_site(site);
    }
    if let Some(r) = &site.rvot {
        return extruded_site(site, solid::rvot::phantom(&phantom_spec(site, r))?.mesh);
    }
    if !site.surface_file.is_empty() {
        let file = std::path::Path::new(&site.surface_file);
        let mesh = mesh::stl_lumen::read_lumen_wall(file, site.wall_thickness, site.wall_layers)?;
        return extruded_site(site, mesh);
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
    let mut hex_mesh = solid::tube(&spec)?;
    if half_facet_turn {
        let (sin, cos) = (std::f64::consts::PI / t.n_around as f64).sin_cos();
        for p in &mut hex_mesh.nodes {
            *p = [cos * p[0] - sin * p[1], sin * p[0] + cos * p[1], p[2]];
        }
    }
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

/// The phantom generator's input from `[site.rvot]` and the wall settings.
fn phantom_spec(site: &SiteSpec, r: &crate::problem::RvotSpec) -> solid::rvot::PhantomSpec {
    let station = |s: &crate::problem::RvotStation| solid::rvot::Diameters {
        ap: s.ap_diameter,
        lat: s.lat_diameter,
    };
    solid::rvot::PhantomSpec {
        outflow_length: r.outflow.distance,
        mpa_length: r.mpa.distance,
        outflow: station(&r.outflow),
        valve: solid::rvot::Diameters {
            ap: r.valve.ap_diameter,
            lat: r.valve.lat_diameter,
        },
        mpa: station(&r.mpa),
        outflow_bend_deg: r.outflow_bend_deg,
        mpa_bend_deg: r.mpa_bend_deg,
        mpa_bend_azimuth_deg: r.mpa_bend_azimuth_deg,
        thickness: site.wall_thickness,
        layers: site.wall_layers,
        n_around: r.n_around,
        n_along: r.n_along,
    }
}

/// A wall extruded from its lumen (the RVOT phantom, an STL lumen): node set "held" and
/// face set "inner" oriented out of the lumen, closed by caps over its end loops.
fn extruded_site(site: &SiteSpec, hex_mesh: HexMesh) -> Result<(Wall, SurfaceMesh, Vec<bool>), ModelError> {
    let lumen = mesh::lumen::closed_lumen(&hex_mesh.nodes, &hex_mesh.face_sets["inner"])?;
    let mut held = vec![false; 3 * hex_mesh.nodes.len()];
    for &n in &hex_mesh.node_sets["held"] {
        held[3 * n..3 * n + 3].fill(true);
    }
    Ok((wall_from_mesh(site, hex_mesh, site.wall_thickness)?, lumen, held))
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
        first_node: 0,
        density: site.wall.density,
        element_materials: Vec::new(),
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

/// Nodes before this number are the balloon's (or the cavity's); a site's follow.
fn first_wall_node(model: &Model) -> usize {
    model
        .wall
        .as_ref()
        .filter(|w| w.first_node > 0)
        .map_or(model.mesh.nodes.len(), |w| w.first_node)
}

/// Largest semi-axis of the phantom's stations plus the wall: every lumen point is
/// within this of the centreline.
fn spec_reach(spec: &solid::rvot::PhantomSpec) -> f64 {
    [spec.outflow, spec.valve, spec.mpa]
        .iter()
        .map(|d| 0.5 * d.ap.max(d.lat))
        .fold(0.0, f64::max)
        + spec.thickness
}

/// Per-quad thickness factor of the revolved balloon (axis z, before any placement):
/// (1 + g ζ)(R/r)^a, ζ ∈ [−1, 1] the quad centroid's axial position between the end
/// planes, r its distance from the axis and R the largest node radius (the body).
/// Empty when both are off (uniform wall).
fn balloon_thickness_factor(b: &crate::problem::BalloonSpec, surface: &SurfaceMesh) -> Vec<f64> {
    let (g, a) = (b.thickness_gradient, b.cone_thickening);
    if g == 0.0 && a == 0.0 {
        return Vec::new();
    }
    let nodes = &surface.nodes;
    let (z_min, z_max) = nodes.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p[2]), hi.max(p[2]))
    });
    let (mid, half) = (0.5 * (z_min + z_max), (0.5 * (z_max - z_min)).max(f64::MIN_POSITIVE));
    let radius = |p: [f64; 3]| p[0].hypot(p[1]);
    let body = nodes.iter().map(|&p| radius(p)).fold(0.0, f64::max);
    surface
        .quads
        .iter()
        .map(|q| {
            let z = 0.25 * q.iter().map(|&n| nodes[n][2]).sum::<f64>();
            let r = 0.25 * q.iter().map(|&n| radius(nodes[n])).sum::<f64>();
            (1.0 + g * (z - mid) / half) * (body / r.max(f64::MIN_POSITIVE)).powf(a)
        })
        .collect()
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Model {
    /// Build the balloon model of a problem.
    pub fn from_problem(problem: &Problem) -> Result<Model, ModelError> {
        let mut model = Model::without_site_terms(problem)?;
        if let Some(site) = &problem.site {
            let straight = site.mesh_file.is_empty() && site.surface_file.is_empty() && site.rvot.is_none();
            crate::site::apply(&mut model, site, straight)?;
        }
        let observation = &problem.observation;
        // The further planes first: their offsets count from the default plane, which
        // the main section's own offset then replaces.
        model.extra_section_z = (observation.extra_sections_mm.iter().enumerate())
            .map(|(k, &offset)| model.section_plane(offset, &format!("observation.extra_sections_mm[{k}]")))
            .collect::<Result<_, _>>()?;
        model.section_z = model.section_plane(observation.section_offset_mm, "observation.section_offset_mm")?;
        Ok(model)
    }

    /// The plane `offset` mm along the axis from the default section (parameter `path`);
    /// it must cut the cavity's surface in its reference state, else no diameter could
    /// be read there.
    fn section_plane(&self, offset: f64, path: &str) -> Result<f64, ModelError> {
        if offset == 0.0 {
            return Ok(self.section_z);
        }
        let z = self.section_z + offset;
        let cavity = self.edges.iter().flatten().map(|&n| self.mesh.nodes[n][2]);
        let (lo, hi) = cavity.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| (lo.min(z), hi.max(z)));
        if !(z > lo && z < hi) {
            return Err(ModelError::Unsupported(format!(
                "{path} = {offset}: the section z = {z:.3} mm misses the cavity's surface \
                 (z from {lo:.3} to {hi:.3} mm); expected an offset between {:.3} and {:.3} mm",
                lo - self.section_z,
                hi - self.section_z
            )));
        }
        Ok(z)
    }

    fn without_site_terms(problem: &Problem) -> Result<Model, ModelError> {
        match (&problem.site, problem.inflation.cavity) {
            (None, _) => Model::balloon_alone(problem),
            (Some(site), Cavity::Lumen) => {
                let (wall, lumen, held) = tube_site(site, false)?;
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
                // A phantom's valve ring lies in the plane z = const (notes/rvot.md):
                // diameters are measured there.
                if let Some(ring) = wall.mesh.node_sets.get("valve") {
                    model.section_z = ring.iter().map(|&n| wall.mesh.nodes[n][2]).sum::<f64>() / ring.len() as f64;
                }
                model.wall = Some(wall);
                Ok(model)
            }
            (Some(site), Cavity::Balloon) => Model::balloon_in_site(problem, site),
        }
    }

    /// The balloon (nodes first) inside the site's wall (nodes after), with contact
    /// between the balloon's nodes and the wall's lumen faces. In the RVOT phantom the
    /// balloon is placed at `site.rvot.balloon_level` (`mesh::placement`) and folded about
    /// its placed axis.
    fn balloon_in_site(problem: &Problem, site: &SiteSpec) -> Result<Model, ModelError> {
        let (mut wall, lumen, held_wall) = tube_site(site, true)?;
        let (mut surface, held_balloon) = Model::balloon_surface(problem)?;
        let thickness_factor = balloon_thickness_factor(&problem.balloon, &surface);
        let placed = match &site.rvot {
            Some(r) => Some(Model::place_in_phantom(problem, site, r, &mut surface)?),
            None => None,
        };
        let first = surface.nodes.len();
        surface.nodes.extend_from_slice(&wall.mesh.nodes);
        for h in &mut wall.hexes {
            h.nodes.iter_mut().for_each(|n| *n += first);
        }
        wall.first_node = first;
        let held: Vec<bool> = held_balloon.into_iter().chain(held_wall).collect();
        let mut model = Model::balloon_from_surface(problem, surface, &held, thickness_factor)?;
        let faces: Vec<[usize; 4]> = lumen.quads.iter().map(|q| q.map(|n| n + first)).collect();
        model.wall_contact = Some(model.balloon_contact(faces, &site.contact));
        if let Some(ring) = wall.mesh.node_sets.get("valve") {
            // The phantom's diameters are measured at its valve ring, which lies in z = 0.
            model.section_z = ring.iter().map(|&n| wall.mesh.nodes[n][2]).sum::<f64>() / ring.len() as f64;
        }
        model.wall = Some(wall);
        let mut reach = site.contact.search_radius;
        if let Some((placement, spec)) = &placed {
            // A node deep inside the lumen is farther than the contact search radius from
            // every face: search as far as the widest section.
            reach = reach.max(spec_reach(spec));
            if problem.balloon.start_radius > 0.0 {
                let f = placement.frame;
                model.deflate_about(problem.balloon.start_radius, f.centre, f.tangent)?;
            }
        } else if problem.balloon.start_radius > 0.0 {
            model.deflate_to(problem.balloon.start_radius)?;
        }
        model.start_gap_mm = Some(model.check_start_inside_lumen(reach)?);
        Ok(model)
    }

    /// Place the revolved balloon at the phantom's named level after checking that its
    /// fold fits the sections it spans.
    fn place_in_phantom(
        problem: &Problem,
        site: &SiteSpec,
        r: &crate::problem::RvotSpec,
        surface: &mut SurfaceMesh,
    ) -> Result<(Placement, solid::rvot::PhantomSpec), ModelError> {
        let spec = phantom_spec(site, r);
        let placement = Placement::at_level(&spec, &r.balloon_level, r.balloon_offset)?;
        check_fold_fits(&spec, &placement, &surface.nodes, problem.balloon.start_radius)?;
        placement.apply(surface);
        Ok((placement, spec))
    }

    /// Contact data of the free balloon nodes against `faces`.
    fn balloon_contact(&self, faces: Vec<[usize; 4]>, spec: &crate::problem::WallContactSpec) -> WallContact {
        let areas = self.nodal_areas();
        let slaves: Vec<usize> = (0..first_wall_node(self))
            .filter(|&n| areas[n] > 0.0 && (0..3).any(|c| self.dofs.equation[3 * n + c].is_some()))
            .collect();
        let mean = slaves.iter().map(|&n| areas[n]).sum::<f64>() / slaves.len().max(1) as f64;
        let sticking = spec.sticking * self.law.ogden.initial_shear_modulus() * self.thickness;
        let neighbours = crate::contact::smooth::face_neighbours(&faces);
        use crate::contact::spline::{spline_stencils, SplineKind};
        let spline = match spec.surface.as_str() {
            "spline" => spline_stencils(&faces, &neighbours, SplineKind::BSpline),
            "catmull_rom" => spline_stencils(&faces, &neighbours, SplineKind::CatmullRom),
            _ => Vec::new(),
        };
        WallContact {
            sticking: slaves.iter().map(|&n| sticking * areas[n] / mean).collect(),
            faces_of_node: crate::contact::smooth::faces_by_node(&faces),
            neighbours,
            spline,
            faces,
            penalty: slaves.iter().map(|&n| spec.penalty * areas[n] / mean).collect(),
            areas: slaves.iter().map(|&n| areas[n]).collect(),
            slaves,
            search_radius: spec.search_radius,
            penetration_tol: spec.penetration_tol,
            max_updates: spec.max_updates,
            smooth: spec.surface != "faceted",
            edges: if spec.surface == "hermite" {
                crate::contact::smooth::Edges::Hermite
            } else {
                crate::contact::smooth::Edges::Quadratic
            },
        }
    }

    /// Every balloon node must start inside the lumen (no initial penetration); returns
    /// the smallest gap (mm) over the nodes with a lumen face within `reach` mm (∞ if
    /// none is).
    fn check_start_inside_lumen(&self, reach: f64) -> Result<f64, ModelError> {
        let Some(c) = &self.wall_contact else {
            return Ok(f64::INFINITY);
        };
        let unsupported = |e: crate::contact::ContactError| ModelError::Unsupported(format!("site lumen: {e}"));
        let grid = crate::contact::FaceGrid::new(&self.start, &c.faces, reach).map_err(unsupported)?;
        let mut smallest = f64::INFINITY;
        for &s in &c.slaves {
            let Some(near) = grid.nearest(self.start[s]).map_err(unsupported)? else {
                continue;
            };
            let face = c.faces[near.face];
            let patch = crate::contact::Patch::new(&face.map(|n| self.start[n]));
            let g = crate::contact::gap_derivatives_at(self.start[s], &patch, near.projection).gap;
            smallest = smallest.min(g);
            if g < 0.0 {
                let p = self.start[s];
                return Err(ModelError::Unsupported(format!(
                    "balloon node {s} at ({:.3}, {:.3}, {:.3}) mm starts {:.3} mm outside the site's lumen; \
                     fold the balloon into the lumen with balloon.start_radius (mm) below the lumen's radius \
                     (in a bent site the straight fold must also clear the bend: a smaller radius, or a gentler bend)",
                    p[0], p[1], p[2], -g
                )));
            }
        }
        Ok(smallest)
    }

    /// The balloon's surface and its held dofs (the holders' rings).
    fn balloon_surface(problem: &Problem) -> Result<(SurfaceMesh, Vec<bool>), ModelError> {
        let b = &problem.balloon;
        let surface = mesh::revolve_profile(&b.profile, b.n_around, b.element_length)?;
        let mut held = vec![false; 3 * surface.nodes.len()];
        for ring in &surface.rings {
            for &node in ring {
                match b.ends {
                    EndCondition::Fixed => held[3 * node..3 * node + 3].fill(true),
                    EndCondition::Axial => held[3 * node + 2] = true,
                }
            }
        }
        Ok((surface, held))
    }

    /// The balloon model on `surface` (which may carry further nodes after the balloon's).
    /// `thickness_factor`: per quad of the balloon (`balloon_thickness_factor`, taken before
    /// any placement moved the balloon off its own axis).
    fn balloon_from_surface(
        problem: &Problem,
        surface: SurfaceMesh,
        held: &[bool],
        thickness_factor: Vec<f64>,
    ) -> Result<Model, ModelError> {
        let b = &problem.balloon;
        let ogden = Ogden::new(b.ogden.mu.clone(), b.ogden.alpha.clone(), b.ogden.d.clone())?;
        let law = MembraneOgden {
            ogden,
            relaxed: b.relaxed,
            compression_stiffness: b.compression_stiffness,
        };
        let mut model = Model::new(surface, held, law, b.thickness, problem.inflation.v0_ml)?;
        model.density = b.density;
        model.thickness_factor = thickness_factor;
        Ok(model)
    }

    fn balloon_alone(problem: &Problem) -> Result<Model, ModelError> {
        let b = &problem.balloon;
        let (surface, held) = Model::balloon_surface(problem)?;
        let thickness_factor = balloon_thickness_factor(&problem.balloon, &surface);
        let mut model = Model::balloon_from_surface(problem, surface, &held, thickness_factor)?;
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

    /// The deflated start: every balloon node farther than `radius` from the axis moved
    /// radially onto it (a site's nodes stay). With the tension-field law this folded state
    /// stores no energy (the residual stiffness is referred to it, see [`Stabiliser`]), so
    /// no crimp simulation is needed.
    pub fn deflate_to(&mut self, radius: f64) -> Result<(), ModelError> {
        self.deflate_about(radius, [0.0; 3], [0.0, 0.0, 1.0])
    }

    /// As [`Model::deflate_to`] about the line through `centre` along the unit `axis`: a
    /// node at p = centre + z axis + r (r ⊥ axis) with |r| > radius moves to
    /// centre + z axis + radius r / |r|.
    pub fn deflate_about(&mut self, radius: f64, centre: [f64; 3], axis: [f64; 3]) -> Result<(), ModelError> {
        let mut start = self.mesh.nodes.clone();
        let balloon_nodes = first_wall_node(self);
        for (n, p) in start.iter_mut().enumerate().take(balloon_nodes) {
            let d: [f64; 3] = std::array::from_fn(|i| p[i] - centre[i]);
            let z = d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2];
            let radial: [f64; 3] = std::array::from_fn(|i| d[i] - z * axis[i]);
            let r = norm3(radial);
            if r > radius {
                let held = (0..3).any(|c| self.dofs.equation[3 * n + c].is_none());
                if held {
                    return Err(ModelError::Unsupported(format!(
                        "balloon.start_radius = {radius} mm: held node {n} lies at r = {r:.3} mm; the holders cannot move"
                    )));
                }
                *p = std::array::from_fn(|i| centre[i] + z * axis[i] + radial[i] * radius / r);
            }
        }
        self.v_start = self.enclosed_volume(&start);
        let fraction = self.law.compression_stiffness;
        if fraction > 0.0 && !self.elements.is_empty() {
            let elements = self
                .elements
                .iter()
                .enumerate()
                .map(|(e, q)| MembraneQuad::new(e, q.nodes, &start))
                .collect::<Result<Vec<_>, _>>()?;
            let mut law = self.law.clone();
            law.relaxed = false;
            law.compression_stiffness = 0.0;
            self.law.compression_stiffness = 0.0;
            self.stabiliser = Some(Stabiliser {
                elements,
                law,
                thickness: fraction * self.thickness,
                fraction,
            });
        }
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
            extra_section_z: Vec::new(),
            edges,
            mesh,
            wall: None,
            rigid_cylinder: None,
            stabiliser: None,
            wall_contact: None,
            support: None,
            start_gap_mm: None,
        };
        model.v_ref = model.enclosed_volume(&model.mesh.nodes);
        model.start = model.mesh.nodes.clone();
        model.v_start = model.v_ref;
        Ok(model)
    }

    /// Thickness of membrane element `k`, mm.
    pub fn element_thickness(&self, k: usize) -> f64 {
        self.thickness * self.thickness_factor.get(k).copied().unwrap_or(1.0)
    }

    /// Whether the implicit solver holds closed balloon nodes tangentially
    /// (`site.contact.sticking` > 0), which makes its curve depend on the path.
    pub fn sticks(&self) -> bool {
        self.wall_contact.as_ref().is_some_and(|c| c.sticks())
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
