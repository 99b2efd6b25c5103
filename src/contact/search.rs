//! Broad phase: for each slave node, the nearest master face within a search radius ρ.
//!
//! A bilinear patch lies in the convex hull of its nodes (N_a ≥ 0, Σ N_a = 1), so in
//! their axis-aligned box B; every point within ρ of the patch lies in B grown by ρ.
//! Each face is registered in the cells of a uniform grid that its grown box touches,
//! so a query reads one cell, keeps the faces whose grown box holds the point, and
//! projects onto them nearest box first, stopping once a box is farther than the best
//! distance found. The narrow phase is the exact projection, so the answer equals a
//! brute-force search over all faces (ties between faces that share the closest point
//! are broken in favour of an interior projection).
//!
//! The cell edge is the mean edge of the grown boxes: on meshes of even element size
//! (balloon, wall) each face then lands in a few cells and each cell holds a few faces.
//! The grid borrows the current coordinates: rebuild it when the master moves.

use std::collections::HashMap;

use super::patch::Patch;
use super::projection::{project, Projection, Region};
use super::vec3::Vec3;
use super::ContactError;

/// Ties within this fraction of the patch size count as the same distance.
const TIE_TOL: f64 = 1e-12;

#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: Vec3,
    hi: Vec3,
}

impl Aabb {
    fn grown(nodes: &[Vec3; 4], r: f64) -> Self {
        let mut b = Aabb {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for x in nodes {
            for i in 0..3 {
                b.lo[i] = b.lo[i].min(x[i] - r);
                b.hi[i] = b.hi[i].max(x[i] + r);
            }
        }
        b
    }

    fn contains(&self, x: Vec3) -> bool {
        (0..3).all(|i| self.lo[i] <= x[i] && x[i] <= self.hi[i])
    }

    /// Distance from x to the box the face's nodes span (the grown box shrunk by r).
    fn distance_inside(&self, x: Vec3, r: f64) -> f64 {
        let d: Vec3 = std::array::from_fn(|i| (self.lo[i] + r - x[i]).max(x[i] - self.hi[i] + r).max(0.0));
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }
}

/// The nearest face of a slave node and the projection onto it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    pub face: usize,
    pub projection: Projection,
}

/// Uniform grid over the master faces' grown boxes.
#[derive(Debug, Clone)]
pub struct FaceGrid<'a> {
    nodes: &'a [Vec3],
    faces: &'a [[usize; 4]],
    radius: f64,
    cell: f64,
    boxes: Vec<Aabb>,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl<'a> FaceGrid<'a> {
    /// Builds the grid; faces must index `nodes`, and the radius must be positive.
    pub fn new(nodes: &'a [Vec3], faces: &'a [[usize; 4]], radius: f64) -> Result<Self, ContactError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(ContactError::InvalidInput(format!(
                "search radius must be positive and finite, got {radius}"
            )));
        }
        if let Some((f, _)) = faces
            .iter()
            .enumerate()
            .find(|(_, q)| q.iter().any(|&n| n >= nodes.len()))
        {
            return Err(ContactError::InvalidInput(format!(
                "face {f} names a node beyond the {} given",
                nodes.len()
            )));
        }
        let boxes: Vec<Aabb> = faces
            .iter()
            .map(|q| Aabb::grown(&q.map(|n| nodes[n]), radius))
            .collect();
        let mean_edge = boxes
            .iter()
            .map(|b| (0..3).map(|i| b.hi[i] - b.lo[i]).fold(0.0, f64::max))
            .sum::<f64>()
            / boxes.len().max(1) as f64;
        let mut grid = FaceGrid {
            nodes,
            faces,
            radius,
            cell: mean_edge.max(radius),
            boxes,
            cells: HashMap::new(),
        };
        for f in 0..faces.len() {
            let (lo, hi) = (grid.key(grid.boxes[f].lo), grid.key(grid.boxes[f].hi));
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        grid.cells.entry([i, j, k]).or_default().push(f as u32);
                    }
                }
            }
        }
        Ok(grid)
    }

    fn key(&self, x: Vec3) -> [i64; 3] {
        x.map(|v| (v / self.cell).floor() as i64)
    }

    /// Faces whose grown box holds x: a superset of the faces within the radius.
    pub fn candidates(&self, x: Vec3) -> impl Iterator<Item = usize> + '_ {
        self.cells
            .get(&self.key(x))
            .into_iter()
            .flatten()
            .map(|&f| f as usize)
            .filter(move |&f| self.boxes[f].contains(x))
    }

    /// The nearest face within the radius, or None when there is none.
    pub fn nearest(&self, x: Vec3) -> Result<Option<Nearest>, ContactError> {
        let mut cand: Vec<(f64, usize)> = self
            .candidates(x)
            .map(|f| (self.boxes[f].distance_inside(x, self.radius), f))
            .collect();
        cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut best: Option<Nearest> = None;
        for (box_distance, f) in cand {
            let bound = best.map_or(self.radius, |b| b.projection.distance);
            if box_distance > bound * (1.0 + TIE_TOL) {
                break;
            }
            let patch = Patch::new(&self.faces[f].map(|n| self.nodes[n]));
            let pr = project(x, &patch)?;
            if pr.distance <= self.radius && better(&pr, best.as_ref(), TIE_TOL * patch.size()) {
                best = Some(Nearest {
                    face: f,
                    projection: pr,
                });
            }
        }
        Ok(best)
    }
}

fn better(pr: &Projection, best: Option<&Nearest>, tie: f64) -> bool {
    let Some(b) = best else { return true };
    let d = pr.distance - b.projection.distance;
    d < -tie || (d <= tie && pr.region == Region::Interior && b.projection.region != Region::Interior)
}

/// Nearest face within `radius` of each slave node (one grid, many queries).
pub fn nearest_faces(
    nodes: &[Vec3],
    faces: &[[usize; 4]],
    slaves: &[Vec3],
    radius: f64,
) -> Result<Vec<Option<Nearest>>, ContactError> {
    let grid = FaceGrid::new(nodes, faces, radius)?;
    slaves.iter().map(|&x| grid.nearest(x)).collect()
}
