//! A vessel's lumen from an STL surface, and its wall by extrusion.
//!
//! Steps, each with its own error naming the facet (file line or index) and the place:
//! 1. Weld corners closer than `WELD_REL_TOL` × the bounding-box diagonal (STL repeats
//!    every vertex per facet; binary files round to f32, a relative 6e-8).
//! 2. Reject degenerate triangles: corners welded together, or area below
//!    `FLAT_REL` × (longest edge)².
//! 3. Topology of an open-ended tube: every edge in at most two triangles (manifold),
//!    shared edges run opposite ways (consistent winding), one connected piece, boundary
//!    edges chained into simple loops, exactly two loops (the held ends; any further loop
//!    is a hole, the smallest reported), Euler characteristic V − E + F = 0 (an annulus:
//!    no handles).
//! 4. Orientation: the surface closed by flat fans over its end loops encloses
//!    V = (1/6) Σ x₀·(x₁ × x₂); if V < 0 every triangle is reversed, so that normals point
//!    out of the lumen, into the wall.
//! 5. No self-intersection: pairs of triangles without a common vertex whose boxes share a
//!    cell of a uniform grid (broad phase) are tested for an edge of one piercing the
//!    other (every non-coplanar intersection has one); coplanar overlaps are not detected.
//! 6. Pair triangles into quads: first a triangle and the neighbour across its longest
//!    edge, when that edge is the neighbour's longest too and the quad is convex (every
//!    corner's sine, against the quad's normal, above `MIN_CORNER_SINE`); then each triangle left with
//!    its best-shaped convex neighbour within 60° (quads split along the shorter
//!    diagonal). A structured quad mesh split along diagonals pairs completely; any
//!    unpaired triangle is an error (the project's wall element is the hex8,
//!    notes/decisions.md).
//! 7. Extrude outward by the wall thickness in hex layers ([`solid::extrude::extrude_lumen`]),
//!    check the hexes, and test the outer surface for self-intersection as in 5.

use super::solid::{self, HexMesh};
use super::stl::{read_stl, At, Location, Soup, StlError};
use crate::vec3::{cross, dot, norm, sub};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Weld tolerance relative to the bounding-box diagonal: far above f32 rounding (6e-8 of
/// a coordinate, even 10 box sizes off the origin), far below any element (1e-5 × 50 mm
/// = 0.5 µm).
pub const WELD_REL_TOL: f64 = 1e-5;
/// Area / (longest edge)² below this is a flat triangle (an equilateral one has 0.43).
pub const FLAT_REL: f64 = 1e-6;
/// A paired quad's smallest corner sine must exceed this (corner angles within 6°–174°):
/// a flatter corner is no element to build a hex on, and a fan's straight corner, sine 0
/// up to rounding, must not pass by chance.
pub const MIN_CORNER_SINE: f64 = 0.1;

/// A welded, checked, outward-oriented lumen surface of quads.
#[derive(Debug, Clone, PartialEq)]
pub struct LumenQuads {
    pub nodes: Vec<[f64; 3]>,
    pub quads: Vec<[usize; 4]>,
    /// The facet of each quad's first triangle.
    pub locations: Vec<Location>,
}

struct Checker<'a> {
    path: &'a Path,
    nodes: Vec<[f64; 3]>,
    tris: Vec<[usize; 3]>,
    at: Vec<Location>,
}

fn centre(points: &[[f64; 3]]) -> At {
    At(std::array::from_fn(|c| {
        points.iter().map(|p| p[c]).sum::<f64>() / points.len() as f64
    }))
}

/// Read `path`, check it and pair it into quads.
pub fn read_lumen(path: &Path) -> Result<LumenQuads, StlError> {
    lumen_from_soup(&read_stl(path)?, path)
}

/// Read `path` and extrude the wall: `thickness` mm in `layers` hex layers, with the
/// node and face sets of [`solid::extrude::extrude_lumen`] ("held", "inner", ...).
pub fn read_lumen_wall(path: &Path, thickness: f64, layers: usize) -> Result<HexMesh, StlError> {
    let lumen = read_lumen(path)?;
    let wall_err = |source| StlError::Wall {
        path: path.to_path_buf(),
        source,
    };
    let mesh = solid::extrude::extrude_lumen(&lumen.nodes, &lumen.quads, thickness, layers).map_err(wall_err)?;
    solid::check_hex_mesh(&mesh).map_err(wall_err)?;
    // The outer surface, split into triangles, located by the lumen quad it grew from.
    let outer = &mesh.face_sets["outer"];
    let tris: Vec<[usize; 3]> = outer
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    let at: Vec<Location> = lumen.locations.iter().flat_map(|&l| [l, l]).collect();
    self_intersection(&mesh.nodes, &tris)
        .map_or(Ok(()), |(i, j, x)| Err(intersects(path, "outer wall", at[i], at[j], x)))?;
    Ok(mesh)
}

fn intersects(path: &Path, surface: &'static str, first: Location, second: Location, x: [f64; 3]) -> StlError {
    StlError::SelfIntersection {
        path: PathBuf::from(path),
        surface,
        first,
        second,
        at: At(x),
    }
}

/// Steps 1-6 on triangles already read.
pub fn lumen_from_soup(soup: &Soup, path: &Path) -> Result<LumenQuads, StlError> {
    let mut c = weld(soup, path);
    c.degenerate()?;
    let edges = c.edges()?;
    c.connected(&edges)?;
    let loops = c.loops(&edges)?;
    c.orient(&loops);
    let tris: Vec<[usize; 3]> = c.tris.clone();
    if let Some((i, j, x)) = self_intersection(&c.nodes, &tris) {
        return Err(intersects(path, "lumen", c.at[i], c.at[j], x));
    }
    c.pair(&edges)
}

fn weld<'a>(soup: &Soup, path: &'a Path) -> Checker<'a> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in soup.triangles.iter().flatten() {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let tol = WELD_REL_TOL * norm(sub(hi, lo)).max(f64::MIN_POSITIVE);
    let cell = |p: [f64; 3]| p.map(|c| (c / tol).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut nodes: Vec<[f64; 3]> = Vec::new();
    let mut index = |p: [f64; 3]| {
        let k = cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        if let Some(&n) = list.iter().find(|&&n| norm(sub(nodes[n], p)) <= tol) {
                            return n;
                        }
                    }
                }
            }
        }
        nodes.push(p);
        grid.entry(k).or_default().push(nodes.len() - 1);
        nodes.len() - 1
    };
    let tris = soup.triangles.iter().map(|t| t.map(&mut index)).collect();
    Checker {
        path,
        nodes,
        tris,
        at: soup.locations.clone(),
    }
}

type EdgeUses = HashMap<(usize, usize), Vec<(usize, bool)>>;

impl Checker<'_> {
    fn path(&self) -> PathBuf {
        self.path.to_path_buf()
    }

    fn points(&self, t: usize) -> [[f64; 3]; 3] {
        self.tris[t].map(|n| self.nodes[n])
    }

    fn degenerate(&self) -> Result<(), StlError> {
        for (t, tri) in self.tris.iter().enumerate() {
            let x = self.points(t);
            let reason = if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                Some("two corners coincide within the weld tolerance".to_string())
            } else {
                let area = 0.5 * norm(cross(sub(x[1], x[0]), sub(x[2], x[0])));
                let longest = (0..3).map(|k| norm(sub(x[(k + 1) % 3], x[k]))).fold(0.0, f64::max);
                (area < FLAT_REL * longest * longest)
                    .then(|| format!("area {area:.3e} mm² for a longest edge of {longest:.3} mm"))
            };
            if let Some(reason) = reason {
                return Err(StlError::Degenerate {
                    path: self.path(),
                    at: self.at[t],
                    reason,
                    centre: centre(&x),
                });
            }
        }
        Ok(())
    }

    /// Undirected edge → (triangle, runs from the smaller node to the larger).
    fn edges(&self) -> Result<EdgeUses, StlError> {
        let mut uses: EdgeUses = HashMap::new();
        for (t, tri) in self.tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                uses.entry((a.min(b), a.max(b))).or_default().push((t, a < b));
            }
        }
        let mut keys: Vec<_> = uses.keys().copied().collect();
        keys.sort_unstable();
        for key in keys {
            let u = &uses[&key];
            let (a, b) = (At(self.nodes[key.0]), At(self.nodes[key.1]));
            if u.len() > 2 {
                return Err(StlError::NonManifoldEdge {
                    path: self.path(),
                    a,
                    b,
                    count: u.len(),
                    first: self.at[u[0].0],
                    second: self.at[u[1].0],
                });
            }
            if u.len() == 2 && u[0].1 == u[1].1 {
                return Err(StlError::Winding {
                    path: self.path(),
                    first: self.at[u[0].0],
                    second: self.at[u[1].0],
                    at: centre(&[a.0, b.0]),
                });
            }
        }
        Ok(uses)
    }

    fn connected(&self, edges: &EdgeUses) -> Result<(), StlError> {
        let mut parent: Vec<usize> = (0..self.tris.len()).collect();
        fn root(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        for u in edges.values().filter(|u| u.len() == 2) {
            let (a, b) = (root(&mut parent, u[0].0), root(&mut parent, u[1].0));
            parent[a] = b;
        }
        let first = root(&mut parent, 0);
        if let Some(t) = (0..self.tris.len()).find(|&t| root(&mut parent, t) != first) {
            return Err(StlError::Topology {
                path: self.path(),
                message: format!(
                    "more than one separate piece ({} is not connected to {}); expected one tube",
                    self.at[t], self.at[0]
                ),
            });
        }
        Ok(())
    }

    /// Boundary loops, each as directed edges in its triangles' direction.
    fn loops(&self, edges: &EdgeUses) -> Result<Vec<Vec<usize>>, StlError> {
        let mut next: HashMap<usize, usize> = HashMap::new();
        let mut owner: HashMap<usize, usize> = HashMap::new();
        let mut boundary: Vec<_> = edges.iter().filter(|(_, u)| u.len() == 1).collect();
        boundary.sort_unstable_by_key(|(k, _)| **k);
        for (&(lo, hi), u) in &boundary {
            let (a, b) = if u[0].1 { (lo, hi) } else { (hi, lo) };
            if next.insert(a, b).is_some() {
                return Err(StlError::BranchingBoundary {
                    path: self.path(),
                    at: At(self.nodes[a]),
                });
            }
            owner.insert(a, u[0].0);
        }
        let mut starts: Vec<usize> = next.keys().copied().collect();
        starts.sort_unstable();
        let mut seen = HashSet::new();
        let mut loops = Vec::new();
        for s in starts {
            let mut ring = Vec::new();
            let mut n = s;
            while seen.insert(n) {
                ring.push(n);
                n = match next.get(&n) {
                    Some(&m) => m,
                    None => {
                        return Err(StlError::BranchingBoundary {
                            path: self.path(),
                            at: At(self.nodes[n]),
                        })
                    }
                };
            }
            if !ring.is_empty() {
                loops.push(ring);
            }
        }
        let perimeter = |r: &Vec<usize>| -> f64 {
            (0..r.len())
                .map(|k| norm(sub(self.nodes[r[(k + 1) % r.len()]], self.nodes[r[k]])))
                .sum()
        };
        loops.sort_by(|a, b| perimeter(b).total_cmp(&perimeter(a)));
        let topology = |message: String| StlError::Topology {
            path: self.path(),
            message,
        };
        match loops.len() {
            0 => {
                return Err(topology(
                    "closed surface; expected a tube open at its two held ends".into(),
                ))
            }
            1 => {
                return Err(topology(format!(
                    "one boundary loop (around {}); expected a tube open at both ends (two loops)",
                    centre(&loops[0].iter().map(|&n| self.nodes[n]).collect::<Vec<_>>())
                )))
            }
            2 => {}
            _ => {
                let hole = loops.last().expect("more than two loops");
                return Err(StlError::Hole {
                    path: self.path(),
                    edges: hole.len(),
                    at: centre(&hole.iter().map(|&n| self.nodes[n]).collect::<Vec<_>>()),
                    near: self.at[owner[&hole[0]]],
                });
            }
        }
        let used: HashSet<usize> = self.tris.iter().flatten().copied().collect();
        let chi = used.len() as i64 - edges.len() as i64 + self.tris.len() as i64;
        if chi != 0 {
            return Err(topology(format!(
                "Euler characteristic V - E + F = {chi} with two boundary loops; expected 0 (a tube without \
                 handles or pinched vertices)"
            )));
        }
        Ok(loops)
    }

    /// Reverse every triangle if the capped surface encloses a negative volume.
    fn orient(&mut self, loops: &[Vec<usize>]) {
        let x = &self.nodes;
        let det = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| dot(a, cross(b, c));
        let mut six_v: f64 = self.tris.iter().map(|t| det(x[t[0]], x[t[1]], x[t[2]])).sum();
        for ring in loops {
            let apex = centre(&ring.iter().map(|&n| x[n]).collect::<Vec<_>>()).0;
            for k in 0..ring.len() {
                // The cap runs against the boundary edge a→b: triangle (apex, b, a).
                six_v += det(apex, x[ring[(k + 1) % ring.len()]], x[ring[k]]);
            }
        }
        if six_v < 0.0 {
            for t in &mut self.tris {
                t.swap(1, 2);
            }
        }
    }

    /// The quad of triangle t and its neighbour across its edge k (from corner k), with
    /// its shape quality: the smallest corner sine measured against the quad's normal
    /// (1 for a rectangle, ≤ 0 when not convex), and the cosine between the two
    /// triangles' normals (1 when flat).
    fn quad_across(&self, edges: &EdgeUses, t: usize, k: usize) -> Option<(usize, [usize; 4], f64, f64)> {
        let x = &self.nodes;
        let tri = self.tris[t];
        let (a, b) = (tri[k], tri[(k + 1) % 3]);
        let &(u, _) = edges[&(a.min(b), a.max(b))].iter().find(|(u, _)| *u != t)?;
        // t = (p, q, r) with the diagonal r→p; u holds p→r and its third corner s.
        let (p, q, r) = (b, tri[(k + 2) % 3], a);
        let s = *self.tris[u].iter().find(|&&n| n != p && n != r)?;
        let quad = [p, q, r, s];
        let area = solid::hex::quad_vector_area(x, &quad);
        let n = area.map(|c| c / norm(area));
        let quality = (0..4)
            .map(|i| {
                let (o, b, c) = (x[quad[i]], x[quad[(i + 1) % 4]], x[quad[(i + 3) % 4]]);
                let (e, f) = (sub(b, o), sub(c, o));
                dot(cross(e, f), n) / (norm(e) * norm(f))
            })
            .fold(f64::INFINITY, f64::min);
        let normal = |t: &[usize; 3]| {
            let v = cross(sub(x[t[1]], x[t[0]]), sub(x[t[2]], x[t[0]]));
            v.map(|c| c / norm(v))
        };
        Some((u, quad, quality, dot(normal(&tri), normal(&self.tris[u]))))
    }

    fn pair(&self, edges: &EdgeUses) -> Result<LumenQuads, StlError> {
        let x = &self.nodes;
        let longest = |t: usize| {
            let tri = self.tris[t];
            (0..3)
                .max_by(|&i, &j| {
                    let l = |k: usize| norm(sub(x[tri[(k + 1) % 3]], x[tri[k]]));
                    l(i).total_cmp(&l(j))
                })
                .expect("three edges")
        };
        let key = |t: usize, k: usize| {
            let (a, b) = (self.tris[t][k], self.tris[t][(k + 1) % 3]);
            (a.min(b), a.max(b))
        };
        let mut partner = vec![usize::MAX; self.tris.len()];
        let mut quads = Vec::new();
        let mut locations = Vec::new();
        // Pass 1: mutual longest edges (the diagonals of a split quad mesh).
        for t in 0..self.tris.len() {
            let k = longest(t);
            let Some((u, quad, quality, _)) = self.quad_across(edges, t, k) else {
                continue;
            };
            if partner[t] == usize::MAX
                && partner[u] == usize::MAX
                && key(u, longest(u)) == key(t, k)
                && quality > MIN_CORNER_SINE
            {
                (partner[t], partner[u]) = (u, t);
                quads.push(quad);
                locations.push(self.at[t]);
            }
        }
        // Pass 2: what is left (quads split along their shorter diagonal), greedily with
        // the best-shaped convex partner whose normal is within 60°.
        for t in 0..self.tris.len() {
            if partner[t] != usize::MAX {
                continue;
            }
            let best = (0..3)
                .filter_map(|k| self.quad_across(edges, t, k))
                .filter(|&(u, _, quality, cos)| partner[u] == usize::MAX && quality > MIN_CORNER_SINE && cos > 0.5)
                .max_by(|a, b| a.2.total_cmp(&b.2));
            if let Some((u, quad, _, _)) = best {
                (partner[t], partner[u]) = (u, t);
                quads.push(quad);
                locations.push(self.at[t]);
            }
        }
        let unpaired: Vec<usize> = (0..self.tris.len()).filter(|&t| partner[t] == usize::MAX).collect();
        if let Some(&t) = unpaired.first() {
            return Err(StlError::Unpaired {
                path: self.path(),
                unpaired: unpaired.len(),
                total: self.tris.len(),
                first: self.at[t],
                at: centre(&self.points(t)),
            });
        }
        Ok(LumenQuads {
            nodes: self.nodes.clone(),
            quads,
            locations,
        })
    }
}

/// The first pair of triangles without a common vertex that intersect, with a point of
/// the intersection (step 5 of the module doc).
pub fn self_intersection(nodes: &[[f64; 3]], tris: &[[usize; 3]]) -> Option<(usize, usize, [f64; 3])> {
    let boxes: Vec<([f64; 3], [f64; 3])> = tris
        .iter()
        .map(|t| {
            let p = t.map(|n| nodes[n]);
            (
                std::array::from_fn(|c| p[0][c].min(p[1][c]).min(p[2][c])),
                std::array::from_fn(|c| p[0][c].max(p[1][c]).max(p[2][c])),
            )
        })
        .collect();
    // Cell size: the mean box diagonal, but at least 1/20 of the largest, so that one
    // huge triangle spans at most 21³ cells.
    let diag: Vec<f64> = boxes.iter().map(|(lo, hi)| norm(sub(*hi, *lo))).collect();
    let mean = diag.iter().sum::<f64>() / diag.len().max(1) as f64;
    let h = mean.max(diag.iter().copied().fold(0.0, f64::max) / 20.0);
    if h.is_nan() || h <= 0.0 {
        return None;
    }
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (t, (lo, hi)) in boxes.iter().enumerate() {
        let (a, b) = (lo.map(|c| (c / h).floor() as i64), hi.map(|c| (c / h).floor() as i64));
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for k in a[2]..=b[2] {
                    grid.entry([i, j, k]).or_default().push(t);
                }
            }
        }
    }
    let mut tested = HashSet::new();
    let mut cells: Vec<_> = grid.into_iter().collect();
    cells.sort_unstable_by_key(|(k, _)| *k);
    for (_, list) in cells {
        for (m, &i) in list.iter().enumerate() {
            for &j in &list[m + 1..] {
                let (ti, tj) = (tris[i], tris[j]);
                if ti.iter().any(|n| tj.contains(n)) || !tested.insert((i.min(j), i.max(j))) {
                    continue;
                }
                let (bi, bj) = (boxes[i], boxes[j]);
                if (0..3).any(|c| bi.1[c] < bj.0[c] || bj.1[c] < bi.0[c]) {
                    continue;
                }
                let (pi, pj) = (ti.map(|n| nodes[n]), tj.map(|n| nodes[n]));
                let hit = (0..3)
                    .find_map(|e| segment_hits(pi[e], pi[(e + 1) % 3], &pj))
                    .or_else(|| (0..3).find_map(|e| segment_hits(pj[e], pj[(e + 1) % 3], &pi)));
                if let Some(x) = hit {
                    return Some((i.min(j), i.max(j), x));
                }
            }
        }
    }
    None
}

/// Where segment p→q crosses the interior of triangle t, if it does (touching within a
/// relative 1e-9 does not count).
fn segment_hits(p: [f64; 3], q: [f64; 3], t: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let (dp, dq) = (dot(sub(p, t[0]), n), dot(sub(q, t[0]), n));
    let scale = 1e-9 * norm(n) * norm(sub(q, p));
    if !(dp > scale && dq < -scale || dp < -scale && dq > scale) {
        return None;
    }
    let s = dp / (dp - dq);
    let x: [f64; 3] = std::array::from_fn(|c| p[c] + s * (q[c] - p[c]));
    let inside = (0..3).all(|k| dot(cross(sub(t[(k + 1) % 3], t[k]), sub(x, t[k])), n) > 1e-9 * dot(n, n));
    inside.then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_split_along_its_short_diagonal_pairs_in_the_second_pass() {
        // Parallelogram (0,0) (4,0) (5,1) (1,1) split along the short diagonal b-d:
        // each triangle's longest edge (4 mm) is on the boundary, so the first pass
        // finds no partner; the second pairs them across b-d (corners 45° and 135°).
        let (a, b, c, d) = ([0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [5.0, 1.0, 0.0], [1.0, 1.0, 0.0]);
        let soup = Soup {
            triangles: vec![[a, b, d], [b, c, d]],
            locations: vec![Location::Line(2), Location::Line(9)],
        };
        let checker = weld(&soup, Path::new("p.stl"));
        let edges = checker.edges().unwrap();
        let lumen = checker.pair(&edges).unwrap();
        assert_eq!(lumen.quads.len(), 1);
        let q = lumen.quads[0];
        let mut corners = q.to_vec();
        corners.sort_unstable();
        assert_eq!(corners, [0, 1, 2, 3]);
        // Its normal keeps the triangles' orientation (+z).
        assert!(solid::hex::quad_vector_area(&lumen.nodes, &q)[2] > 0.0);
    }

    #[test]
    fn crossing_triangles_are_found_and_touching_ones_are_not() {
        let nodes = vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            // In the plane x = y, through the first triangle along (0.5, 0.5, 0)-(1, 1, 0).
            [0.5, 0.5, -1.0],
            [0.5, 0.5, 1.0],
            [3.0, 3.0, 1.0],
            // Lies above it, 1e-3 mm clear.
            [0.2, 0.2, 1e-3],
            [1.0, 0.2, 1e-3],
            [0.2, 1.0, 1e-3],
        ];
        let hit = self_intersection(&nodes, &[[0, 1, 2], [3, 4, 5]]).unwrap();
        assert_eq!((hit.0, hit.1), (0, 1));
        // On the intersection segment from (0.5, 0.5, 0) to (1, 1, 0).
        let x = hit.2;
        assert!(
            (x[0] - x[1]).abs() < 1e-12 && x[2].abs() < 1e-12 && (0.5..=1.0).contains(&x[0]),
            "{x:?}"
        );
        assert!(self_intersection(&nodes, &[[0, 1, 2], [6, 7, 8]]).is_none());
        // Neighbours sharing a vertex are not tested.
        assert!(self_intersection(&nodes, &[[0, 1, 2], [0, 4, 5]]).is_none());
    }
}
