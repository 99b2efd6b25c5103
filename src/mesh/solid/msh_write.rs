//! A minimal MSH 4.1 writer (site meshes for Gmsh/ParaView, and the import tests), written from the format specification
//! rather than with the reader's library, so that a round trip checks the reader against
//! the format and not against itself.
//!
//! Layout: one volume entity (tag 1, physical group 3/1 named by `volume`) holding every
//! node and hex, one surface entity per named face list (tag and 2-D physical group s + 1),
//! quads in the surface blocks. Binary files use little-endian 8-byte size_t, 4-byte int.

use super::HexMesh;

struct Writer {
    out: Vec<u8>,
    binary: bool,
    // Whether the current ASCII line already has a field (and the next needs a space).
    started: bool,
}

impl Writer {
    fn text(&mut self, s: &str) {
        self.out.extend_from_slice(s.as_bytes());
    }

    fn field(&mut self, ascii: String, raw: &[u8]) {
        if self.binary {
            self.out.extend_from_slice(raw);
        } else {
            if self.started {
                self.out.push(b' ');
            }
            self.text(&ascii);
            self.started = true;
        }
    }

    fn size(&mut self, v: u64) {
        self.field(v.to_string(), &v.to_le_bytes());
    }

    fn int(&mut self, v: i32) {
        self.field(v.to_string(), &v.to_le_bytes());
    }

    fn float(&mut self, v: f64) {
        // Display is the shortest text that reads back to the same f64.
        self.field(format!("{v}"), &v.to_le_bytes());
    }

    fn end_line(&mut self) {
        if !self.binary {
            self.out.push(b'\n');
        }
        self.started = false;
    }

    fn begin(&mut self, name: &str) {
        self.text(&format!("${name}\n"));
    }

    fn end(&mut self, name: &str) {
        if self.binary {
            self.out.push(b'\n');
        }
        self.text(&format!("$End{name}\n"));
    }

    fn bbox(&mut self, points: impl Iterator<Item = [f64; 3]>) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        lo.into_iter().chain(hi).for_each(|v| self.float(v));
    }
}

/// The mesh as MSH 4.1 bytes; `node_tag` numbers the nodes (sparse tags exercise the
/// reader's tag map).
pub fn write_msh(
    mesh: &HexMesh,
    volume: &str,
    surfaces: &[(&str, &[[usize; 4]])],
    binary: bool,
    node_tag: &dyn Fn(usize) -> u64,
) -> Vec<u8> {
    let mut w = Writer {
        out: Vec::new(),
        binary,
        started: false,
    };
    w.begin("MeshFormat");
    if binary {
        w.text("4.1 1 8\n");
        w.out.extend_from_slice(&1i32.to_le_bytes());
        w.text("\n");
    } else {
        w.text("4.1 0 8\n");
    }
    w.end("MeshFormat");
    // Always text, even in a binary file.
    w.text(&format!("$PhysicalNames\n{}\n3 1 \"{volume}\"\n", surfaces.len() + 1));
    for (s, (name, _)) in surfaces.iter().enumerate() {
        w.text(&format!("2 {} \"{name}\"\n", s + 1));
    }
    w.text("$EndPhysicalNames\n");

    w.begin("Entities");
    for n in [0, 0, surfaces.len() as u64, 1] {
        w.size(n);
    }
    w.end_line();
    for (s, (_, faces)) in surfaces.iter().enumerate() {
        w.int(s as i32 + 1);
        w.bbox(faces.iter().flatten().map(|&n| mesh.nodes[n]));
        w.size(1);
        w.int(s as i32 + 1);
        w.size(0);
        w.end_line();
    }
    w.int(1);
    w.bbox(mesh.nodes.iter().copied());
    w.size(1);
    w.int(1);
    w.size(surfaces.len() as u64);
    for s in 0..surfaces.len() {
        w.int(s as i32 + 1);
    }
    w.end_line();
    w.end("Entities");

    let n = mesh.nodes.len();
    let tags: Vec<u64> = (0..n).map(node_tag).collect();
    w.begin("Nodes");
    for v in [1, n as u64, *tags.iter().min().unwrap(), *tags.iter().max().unwrap()] {
        w.size(v);
    }
    w.end_line();
    w.int(3);
    w.int(1);
    w.int(0);
    w.size(n as u64);
    w.end_line();
    for &t in &tags {
        w.size(t);
        w.end_line();
    }
    for p in &mesh.nodes {
        p.iter().for_each(|&c| w.float(c));
        w.end_line();
    }
    w.end("Nodes");

    let total = mesh.hexes.len() + surfaces.iter().map(|(_, f)| f.len()).sum::<usize>();
    w.begin("Elements");
    for v in [surfaces.len() as u64 + 1, total as u64, 1, total as u64] {
        w.size(v);
    }
    w.end_line();
    let mut element_tag = 1u64;
    let mut block = |w: &mut Writer, dim: i32, entity: i32, ty: i32, elements: &mut dyn Iterator<Item = &[usize]>| {
        let elements: Vec<&[usize]> = elements.collect();
        w.int(dim);
        w.int(entity);
        w.int(ty);
        w.size(elements.len() as u64);
        w.end_line();
        for e in elements {
            w.size(element_tag);
            element_tag += 1;
            e.iter().for_each(|&a| w.size(tags[a]));
            w.end_line();
        }
    };
    for (s, (_, faces)) in surfaces.iter().enumerate() {
        block(&mut w, 2, s as i32 + 1, 3, &mut faces.iter().map(|f| &f[..]));
    }
    block(&mut w, 3, 1, 5, &mut mesh.hexes.iter().map(|h| &h[..]));
    w.end("Elements");
    w.out
}
