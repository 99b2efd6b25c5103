//! STL triangle files, ASCII and binary: reading (with the line or facet of every
//! triangle kept for error messages), writing, and the errors of lumen-surface import.
//!
//! Binary layout: an 80-byte header, the facet count n (u32, little endian), then n
//! records of 50 bytes (normal and three vertices as 12 f32, a u16 attribute). A file is
//! binary when its length is exactly 84 + 50 n, whatever its header says (many binary
//! files start with "solid"); otherwise it must be ASCII ("solid … facet normal … outer
//! loop, three `vertex x y z`, endloop, endfacet … endsolid"). Stored normals are ignored:
//! orientation comes from the vertex order (counter-clockwise seen from outside).

use std::fmt;
use std::path::{Path, PathBuf};

/// Where a triangle came from in its file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// ASCII: the line of its `facet` keyword (from 1).
    Line(usize),
    /// Binary: the facet's index (from 0).
    Facet(usize),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, "facet at line {l}"),
            Location::Facet(i) => write!(f, "facet {i} (byte {})", 84 + 50 * i),
        }
    }
}

/// Triangles as read, each with its location.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Soup {
    pub triangles: Vec<[[f64; 3]; 3]>,
    pub locations: Vec<Location>,
}

/// A point, printed to 0.001 mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At(pub [f64; 3]);

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({:.3}, {:.3}, {:.3}) mm", self.0[0], self.0[1], self.0[2])
    }
}

/// Errors of reading an STL file and of checking it as a vessel's lumen.
#[derive(Debug, thiserror::Error)]
pub enum StlError {
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Syntax { path: PathBuf, message: String },
    #[error("{}: {at}: vertex {vertex} is {coords:?}; expected finite coordinates", path.display())]
    NonFinite {
        path: PathBuf,
        at: Location,
        vertex: usize,
        coords: [f64; 3],
    },
    #[error("{}: no triangles", path.display())]
    Empty { path: PathBuf },
    #[error("{}: {at} is degenerate ({reason}) at {centre}; expected a triangle of positive area", path.display())]
    Degenerate {
        path: PathBuf,
        at: Location,
        reason: String,
        centre: At,
    },
    #[error(
        "{}: non-manifold edge from {a} to {b}: shared by {count} triangles ({first}, {second}, ...); expected at \
         most 2",
        path.display()
    )]
    NonManifoldEdge {
        path: PathBuf,
        a: At,
        b: At,
        count: usize,
        first: Location,
        second: Location,
    },
    #[error(
        "{}: {first} and {second} run the same way along their shared edge at {at}: inconsistent winding; \
         expected every triangle counter-clockwise seen from the same side",
        path.display()
    )]
    Winding {
        path: PathBuf,
        first: Location,
        second: Location,
        at: At,
    },
    #[error("{}: surface boundary branches at vertex {at}; expected simple boundary loops (non-manifold vertex)", path.display())]
    BranchingBoundary { path: PathBuf, at: At },
    #[error("{}: {message}", path.display())]
    Topology { path: PathBuf, message: String },
    #[error("{}: open hole of {edges} edges around {at} (next to {near}); expected a surface open only at the two tube ends", path.display())]
    Hole {
        path: PathBuf,
        edges: usize,
        at: At,
        near: Location,
    },
    #[error("{}: {surface} surface intersects itself: {first} crosses {second} near {at}", path.display())]
    SelfIntersection {
        path: PathBuf,
        surface: &'static str,
        first: Location,
        second: Location,
        at: At,
    },
    #[error(
        "{}: {unpaired} of {total} triangles cannot be paired into convex quads, the first being the {first} at \
         {at}; the wall is built of hex8 layers, so the lumen must be quads split by a diagonal (a structured \
         or quad-dominant triangulation); remesh it, or give a hexahedral volume mesh as site.mesh_file",
        path.display()
    )]
    Unpaired {
        path: PathBuf,
        unpaired: usize,
        total: usize,
        first: Location,
        at: At,
    },
    #[error("{}: extruded wall: {source}", path.display())]
    Wall {
        path: PathBuf,
        #[source]
        source: crate::mesh::solid::SolidMeshError,
    },
}

/// Read an ASCII or binary STL file.
pub fn read_stl(path: &Path) -> Result<Soup, StlError> {
    let bytes = std::fs::read(path).map_err(|source| StlError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_stl(&bytes, path)
}

/// Parse STL bytes; `path` names the source in errors.
pub fn parse_stl(bytes: &[u8], path: &Path) -> Result<Soup, StlError> {
    let soup = if bytes.len() >= 84 && bytes.len() == 84 + 50 * u32_at(bytes, 80) as usize {
        parse_binary(bytes)
    } else if std::str::from_utf8(bytes).is_ok_and(|t| t.trim_start().starts_with("solid")) {
        parse_ascii(std::str::from_utf8(bytes).unwrap_or_default(), path)?
    } else {
        let message = if bytes.len() >= 84 {
            format!(
                "neither ASCII STL (starting with \"solid\") nor binary STL: a binary file of {} facets has {} bytes, \
                 this one {}",
                u32_at(bytes, 80),
                84 + 50 * u32_at(bytes, 80) as u64,
                bytes.len()
            )
        } else {
            format!("{} bytes: too short for binary STL and not ASCII STL", bytes.len())
        };
        return Err(StlError::Syntax {
            path: path.to_path_buf(),
            message,
        });
    };
    for (t, at) in soup.triangles.iter().zip(&soup.locations) {
        if let Some(v) = t.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(StlError::NonFinite {
                path: path.to_path_buf(),
                at: *at,
                vertex: v + 1,
                coords: t[v],
            });
        }
    }
    if soup.triangles.is_empty() {
        return Err(StlError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(soup)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn parse_binary(bytes: &[u8]) -> Soup {
    let n = u32_at(bytes, 80) as usize;
    let f = |at: usize| f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as f64;
    let mut soup = Soup::default();
    for i in 0..n {
        let base = 84 + 50 * i + 12;
        soup.triangles.push(std::array::from_fn(|v| {
            std::array::from_fn(|c| f(base + 12 * v + 4 * c))
        }));
        soup.locations.push(Location::Facet(i));
    }
    soup
}

fn parse_ascii(text: &str, path: &Path) -> Result<Soup, StlError> {
    let syntax = |line: usize, message: String| StlError::Syntax {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };
    let mut soup = Soup::default();
    let mut facet: Option<(usize, Vec<[f64; 3]>)> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let words: Vec<&str> = raw.split_whitespace().collect();
        match (words.first().copied(), facet.as_mut()) {
            (None, _) | (Some("solid" | "endsolid" | "outer" | "endloop"), _) => {}
            (Some("facet"), None) => facet = Some((line, Vec::with_capacity(3))),
            (Some("vertex"), Some((_, corners))) => {
                let coords: Vec<f64> = words[1..].iter().filter_map(|w| w.parse().ok()).collect();
                if words.len() != 4 || coords.len() != 3 {
                    return Err(syntax(line, format!("expected `vertex x y z`, found `{}`", raw.trim())));
                }
                if corners.len() == 3 {
                    return Err(syntax(line, "a fourth vertex; expected triangles (3 per facet)".into()));
                }
                corners.push([coords[0], coords[1], coords[2]]);
            }
            (Some("endfacet"), Some((start, corners))) => {
                if corners.len() != 3 {
                    return Err(syntax(
                        line,
                        format!("facet from line {start} has {} vertices; expected 3", corners.len()),
                    ));
                }
                soup.triangles.push([corners[0], corners[1], corners[2]]);
                soup.locations.push(Location::Line(*start));
                facet = None;
            }
            (Some(word), _) => {
                return Err(syntax(line, format!("unexpected `{word}` (`{}`)", raw.trim())));
            }
        }
    }
    if let Some((start, _)) = facet {
        return Err(syntax(start, "facet without `endfacet`".into()));
    }
    Ok(soup)
}

fn unit_normal(t: &[[f64; 3]; 3]) -> [f64; 3] {
    use crate::vec3::{cross, norm, sub};
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let l = norm(n);
    if l > 0.0 {
        n.map(|c| c / l)
    } else {
        [0.0; 3]
    }
}

/// ASCII STL text of `triangles` (solid name `name`).
pub fn write_ascii(name: &str, triangles: &[[[f64; 3]; 3]]) -> String {
    let mut out = format!("solid {name}\n");
    for t in triangles {
        let n = unit_normal(t);
        out += &format!("  facet normal {:e} {:e} {:e}\n    outer loop\n", n[0], n[1], n[2]);
        for v in t {
            out += &format!("      vertex {:e} {:e} {:e}\n", v[0], v[1], v[2]);
        }
        out += "    endloop\n  endfacet\n";
    }
    out + &format!("endsolid {name}\n")
}

/// Binary STL bytes of `triangles` (coordinates rounded to f32).
pub fn write_binary(triangles: &[[[f64; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out[..16].copy_from_slice(b"binary sizing   ");
    out.extend((triangles.len() as u32).to_le_bytes());
    for t in triangles {
        for v in std::iter::once(unit_normal(t)).chain(t.iter().copied()) {
            for c in v {
                out.extend((c as f32).to_le_bytes());
            }
        }
        out.extend(0u16.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tris() -> Vec<[[f64; 3]; 3]> {
        vec![
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[1.0, 0.0, 0.0], [1.0, 1.0, 0.5], [0.0, 1.0, 0.0]],
        ]
    }

    #[test]
    fn ascii_and_binary_round_trip() {
        let p = Path::new("t.stl");
        let a = parse_stl(write_ascii("x", &tris()).as_bytes(), p).unwrap();
        assert_eq!(a.triangles, tris());
        assert_eq!(a.locations[1], Location::Line(9));
        let b = parse_stl(&write_binary(&tris()), p).unwrap();
        assert_eq!(b.triangles, tris(), "these values are exact in f32");
        assert_eq!(b.locations[1], Location::Facet(1));
    }

    #[test]
    fn syntax_errors_name_the_line() {
        let p = Path::new("bad.stl");
        let text = write_ascii("x", &tris()).replace("vertex 1e0 1e0 5e-1", "vertex 1 1");
        let err = parse_stl(text.as_bytes(), p).unwrap_err().to_string();
        assert!(
            err.contains("bad.stl: line 12") && err.contains("vertex x y z"),
            "{err}"
        );
        let err = parse_stl(b"not an stl file at all", p).unwrap_err().to_string();
        assert!(err.contains("neither") || err.contains("too short"), "{err}");
        let mut bin = write_binary(&tris());
        bin.pop();
        let err = parse_stl(&bin, p).unwrap_err().to_string();
        assert!(err.contains("184 bytes, this one 183"), "{err}");
    }
}
