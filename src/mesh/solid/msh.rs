//! Gmsh MSH 4.1 import (ASCII and binary) of 8-node hexahedra with their physical groups.
//!
//! `mshio` parses the sections it knows ($Entities, $Nodes, $Elements); $PhysicalNames,
//! which it skips, is always text and is read here. The mapping:
//! - every Hex8 element (type 5) becomes a hex; Gmsh's node order is VTK's.
//! - every physical group, of any dimension, becomes a node set of its elements' nodes,
//!   named by $PhysicalNames or, failing that, `physical_{dim}_{tag}`.
//! - the 4-node quads (type 3) of a 2-D physical group also become a face set, in the
//!   file's node order (Gmsh orients them with the geometric surface, not with the solid;
//!   use `orient_face_set` to choose a side).
//! - other elements are counted by type in the report; nodes no hex uses are dropped, so
//!   the solver sees no free, stiffness-less nodes.
//!
//! mshio keeps node tags only when they are sparse; dense tags (max − min = n − 1) are
//! taken to run in file order, which is how Gmsh writes them.

use super::{HexMesh, SolidMeshError};
use mshio::{ElementType, MshParserError};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// What an import kept and left out.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MshReport {
    pub binary: bool,
    pub n_hexes: usize,
    /// Elements imported neither as hexes nor as face-set quads, by mshio's type name
    /// ("Tet4", "Lin2", ...). Those in physical groups still added their nodes to node sets.
    pub ignored_elements: BTreeMap<String, usize>,
    /// Nodes of the file that no hex uses.
    pub dropped_nodes: usize,
    /// Physical groups (dim, tag) absent from $PhysicalNames.
    pub unnamed_groups: Vec<(i32, i32)>,
}

/// Read a hexahedral mesh from a Gmsh MSH 4.1 file.
pub fn read_msh(path: impl AsRef<Path>) -> Result<HexMesh, SolidMeshError> {
    read_msh_with_report(path).map(|(mesh, _)| mesh)
}

/// [`read_msh`] with the report of what was ignored.
pub fn read_msh_with_report(path: impl AsRef<Path>) -> Result<(HexMesh, MshReport), SolidMeshError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| SolidMeshError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_msh(&bytes, path)
}

/// Parse the bytes of an MSH 4.1 file; `path` only names it in errors.
pub fn parse_msh(bytes: &[u8], path: &Path) -> Result<(HexMesh, MshReport), SolidMeshError> {
    let binary = check_header(bytes, path)?;
    let names = physical_names(bytes, binary, path)?;
    // mshio panics on some malformed input (e.g. an empty $Nodes section underflows); turn
    // that into an error rather than abort the caller.
    let parsed = std::panic::catch_unwind(|| mshio::parse_msh_bytes(bytes)).map_err(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        SolidMeshError::MshContent {
            path: path.to_path_buf(),
            message: format!("the MSH parser failed ({what}); expected a well-formed MSH 4.1 file"),
        }
    })?;
    let msh = parsed.map_err(|e| syntax_error(path, bytes, binary, &e))?;
    build(msh, names, binary, path)
}

fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset.min(bytes.len())].iter().filter(|&&b| b == b'\n').count()
}

fn syntax(path: &Path, line: Option<usize>, byte: usize, message: String) -> SolidMeshError {
    SolidMeshError::MshSyntax {
        path: path.to_path_buf(),
        line,
        byte,
        message,
    }
}

/// Line 1 `$MeshFormat`, line 2 `4.1 file-type data-size`; returns whether it is binary.
fn check_header(bytes: &[u8], path: &Path) -> Result<bool, SolidMeshError> {
    let not_msh = |reason: String| SolidMeshError::NotMsh {
        path: path.to_path_buf(),
        reason,
    };
    let mut lines = bytes.split(|&b| b == b'\n').map(|l| l.strip_suffix(b"\r").unwrap_or(l));
    let first = lines.next().unwrap_or_default();
    if bytes.is_empty() {
        return Err(not_msh("the file is empty; expected `$MeshFormat` on line 1".into()));
    }
    if first != b"$MeshFormat" {
        let shown: String = String::from_utf8_lossy(&first[..first.len().min(40)]).into();
        return Err(not_msh(format!("line 1 is `{shown}`; expected `$MeshFormat`")));
    }
    let second = String::from_utf8_lossy(lines.next().unwrap_or_default()).into_owned();
    let fields: Vec<&str> = second.split_whitespace().collect();
    let byte = first.len() + 1;
    if fields.len() != 3 {
        return Err(syntax(
            path,
            Some(2),
            byte,
            format!("format line is `{second}`; expected `version file-type data-size`, e.g. `4.1 0 8`"),
        ));
    }
    if fields[0].parse::<f64>().ok() != Some(4.1) {
        return Err(SolidMeshError::UnsupportedVersion {
            path: path.to_path_buf(),
            found: fields[0].to_string(),
        });
    }
    let binary = match fields[1] {
        "0" => false,
        "1" => true,
        other => {
            return Err(syntax(
                path,
                Some(2),
                byte,
                format!("file type `{other}`; expected 0 (ASCII) or 1 (binary)"),
            ))
        }
    };
    if !matches!(fields[2], "4" | "8") {
        return Err(syntax(
            path,
            Some(2),
            byte,
            format!("data size `{}`; expected 8 (or 4) bytes for size_t", fields[2]),
        ));
    }
    Ok(binary)
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// The $PhysicalNames section: `(dim, tag) → name`.
fn physical_names(bytes: &[u8], binary: bool, path: &Path) -> Result<HashMap<(i32, i32), String>, SolidMeshError> {
    // In a binary file only the part before the first binary section is known to be text;
    // Gmsh writes $PhysicalNames there.
    let text = if binary {
        let end = [&b"\n$Entities"[..], b"\n$Nodes"]
            .iter()
            .filter_map(|tag| find(bytes, tag))
            .min()
            .unwrap_or(bytes.len());
        &bytes[..end]
    } else {
        bytes
    };
    let mut names = HashMap::new();
    let Some(start) = find(text, b"\n$PhysicalNames") else {
        return Ok(names);
    };
    let mut offset = start + 1;
    let mut lines = text[offset..].split(|&b| b == b'\n').map(|l| {
        let at = offset;
        offset += l.len() + 1;
        (
            at,
            String::from_utf8_lossy(l.strip_suffix(b"\r").unwrap_or(l)).into_owned(),
        )
    });
    lines.next();
    let bad = |at: usize, found: &str, expected: &str| {
        syntax(
            path,
            Some(line_of(bytes, at)),
            at,
            format!("in $PhysicalNames: found `{found}`; expected {expected}"),
        )
    };
    let (at, count_line) = lines.next().unwrap_or((text.len(), String::new()));
    let count: usize = count_line
        .trim()
        .parse()
        .map_err(|_| bad(at, &count_line, "the number of physical names"))?;
    for _ in 0..count {
        let (at, line) = lines.next().unwrap_or((text.len(), String::new()));
        let expected = "`dim tag \"name\"`";
        let mut fields = line.trim().splitn(3, char::is_whitespace);
        let dim = fields.next().and_then(|s| s.parse::<i32>().ok());
        let tag = fields.next().and_then(|s| s.parse::<i32>().ok());
        let name = fields.next().map(str::trim);
        let name = name.and_then(|n| n.strip_prefix('"')).and_then(|n| n.strip_suffix('"'));
        match (dim, tag, name) {
            (Some(dim), Some(tag), Some(name)) => {
                names.insert((dim, tag), name.to_string());
            }
            _ => return Err(bad(at, &line, expected)),
        }
    }
    let (at, end) = lines.next().unwrap_or((text.len(), String::new()));
    if end.trim() != "$EndPhysicalNames" {
        return Err(bad(at, &end, &format!("`$EndPhysicalNames` after {count} names")));
    }
    Ok(names)
}

/// Every section ends with `$End<Section>`, so a complete file's last line is one.
fn ends_with_end_tag(bytes: &[u8]) -> bool {
    let trimmed = bytes.trim_ascii_end();
    let last = trimmed.rsplit(|&b| b == b'\n').next().unwrap_or_default();
    last.starts_with(b"$End")
}

/// mshio's backtrace (innermost first) as `file:line: outer > … > inner: what`.
fn syntax_error(path: &Path, bytes: &[u8], binary: bool, e: &MshParserError<&[u8]>) -> SolidMeshError {
    // Every slice in the trace points into `bytes`; the innermost is where parsing stopped.
    let offset = e.backtrace.first().map_or(bytes.len(), |(at, _)| {
        (at.as_ptr() as usize)
            .saturating_sub(bytes.as_ptr() as usize)
            .min(bytes.len())
    });
    let trace = e.filtered_backtrace();
    let contexts: Vec<&str> = trace.iter().rev().filter_map(|(_, k)| k.context()).collect();
    let what = trace
        .iter()
        .find(|(_, k)| k.context().is_none())
        .map_or_else(|| "unexpected content".to_string(), |(_, k)| k.to_string());
    let mut message = String::new();
    if !contexts.is_empty() {
        message = format!("in {}: ", contexts.join(" > "));
    }
    message.push_str(&what);
    if offset == bytes.len() || !ends_with_end_tag(bytes) {
        message.push_str(" (the file does not end with an `$End…` line: is it truncated?)");
    } else if !binary {
        let line = bytes[offset..].split(|&b| b == b'\n').next().unwrap_or_default();
        let shown = String::from_utf8_lossy(&line[..line.len().min(40)])
            .trim_end()
            .to_string();
        message.push_str(&format!(" (found `{shown}`)"));
    }
    let line = (!binary).then(|| line_of(bytes, offset));
    syntax(path, line, offset, message)
}

fn group_name(names: &HashMap<(i32, i32), String>, dim: i32, tag: i32) -> String {
    names
        .get(&(dim, tag))
        .cloned()
        .unwrap_or_else(|| format!("physical_{dim}_{tag}"))
}

fn build(
    msh: mshio::MshFile<u64, i32, f64>,
    names: HashMap<(i32, i32), String>,
    binary: bool,
    path: &Path,
) -> Result<(HexMesh, MshReport), SolidMeshError> {
    let content = |message: String| SolidMeshError::MshContent {
        path: PathBuf::from(path),
        message,
    };
    let mut report = MshReport {
        binary,
        ..Default::default()
    };

    let mut element_counts: BTreeMap<String, usize> = BTreeMap::new();
    for (ty, n) in msh.count_element_types() {
        *element_counts.entry(format!("{ty:?}")).or_default() += n;
    }
    let hex_count = element_counts.get("Hex8").copied().unwrap_or(0);
    if hex_count == 0 {
        let found = if msh.data.elements.is_none() {
            "no $Elements section".to_string()
        } else if element_counts.is_empty() {
            "no elements".to_string()
        } else {
            element_counts
                .iter()
                .map(|(ty, n)| format!("{n} {ty}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(SolidMeshError::NoHexes {
            path: path.to_path_buf(),
            found,
        });
    }

    let nodes_section = msh
        .data
        .nodes
        .as_ref()
        .ok_or_else(|| content("hexahedra but no $Nodes section".into()))?;
    let mut file_nodes: Vec<[f64; 3]> = Vec::new();
    let mut index_of_tag: HashMap<u64, usize> = HashMap::new();
    let mut next_dense_tag = nodes_section.min_node_tag;
    for block in &nodes_section.node_blocks {
        let tags: Vec<u64> = match &block.node_tags {
            Some(map) => {
                if map.len() != block.nodes.len() {
                    return Err(content(format!(
                        "node block of entity ({}, {}) repeats a node tag; expected distinct tags",
                        block.entity_dim, block.entity_tag
                    )));
                }
                let mut tags = vec![0; block.nodes.len()];
                for (&tag, &i) in map {
                    tags[i] = tag;
                }
                tags
            }
            None => (0..block.nodes.len() as u64).map(|i| next_dense_tag + i).collect(),
        };
        next_dense_tag += block.nodes.len() as u64;
        for (tag, node) in tags.into_iter().zip(&block.nodes) {
            if index_of_tag.insert(tag, file_nodes.len()).is_some() {
                return Err(content(format!("node tag {tag} is defined twice; expected each once")));
            }
            file_nodes.push([node.x, node.y, node.z]);
        }
    }

    let mut groups_of_entity: HashMap<(i32, i32), Vec<i32>> = HashMap::new();
    if let Some(entities) = &msh.data.entities {
        for p in &entities.points {
            groups_of_entity.insert((0, p.tag), p.physical_tags.clone());
        }
        for c in &entities.curves {
            groups_of_entity.insert((1, c.tag), c.physical_tags.clone());
        }
        for s in &entities.surfaces {
            groups_of_entity.insert((2, s.tag), s.physical_tags.clone());
        }
        for v in &entities.volumes {
            groups_of_entity.insert((3, v.tag), v.physical_tags.clone());
        }
    }
    let mut unnamed: BTreeSet<(i32, i32)> = BTreeSet::new();
    for (&(dim, _), groups) in &groups_of_entity {
        for &g in groups {
            if !names.contains_key(&(dim, g)) {
                unnamed.insert((dim, g));
            }
        }
    }
    report.unnamed_groups = unnamed.into_iter().collect();

    // Connectivity in file node indices until unused nodes are dropped.
    let mut hexes: Vec<[usize; 8]> = Vec::with_capacity(hex_count);
    let mut set_nodes: BTreeMap<String, BTreeSet<usize>> = BTreeMap::new();
    let mut set_faces: BTreeMap<String, Vec<[usize; 4]>> = BTreeMap::new();
    let empty = Vec::new();
    for block in msh.data.elements.iter().flat_map(|e| &e.element_blocks) {
        let (dim, entity) = (block.entity_dim, block.entity_tag);
        let groups = groups_of_entity.get(&(dim, entity)).unwrap_or(&empty);
        let ty = block.element_type;
        for element in &block.elements {
            let resolved: Vec<usize> = element
                .nodes
                .iter()
                .map(|tag| {
                    index_of_tag.get(tag).copied().ok_or_else(|| {
                        content(format!(
                            "element {} ({ty:?}) refers to node tag {tag}, which no $Nodes block defines",
                            element.element_tag
                        ))
                    })
                })
                .collect::<Result<_, _>>()?;
            let is_face = ty == ElementType::Qua4 && dim == 2 && !groups.is_empty();
            match ty {
                ElementType::Hex8 => hexes.push(std::array::from_fn(|a| resolved[a])),
                _ if is_face => {
                    for &g in groups {
                        let face = [resolved[0], resolved[1], resolved[2], resolved[3]];
                        set_faces.entry(group_name(&names, dim, g)).or_default().push(face);
                    }
                }
                _ => *report.ignored_elements.entry(format!("{ty:?}")).or_default() += 1,
            }
            for &g in groups {
                set_nodes
                    .entry(group_name(&names, dim, g))
                    .or_default()
                    .extend(resolved.iter().copied());
            }
        }
    }

    // Keep the file's node order among the nodes hexes use.
    let mut used = vec![false; file_nodes.len()];
    hexes.iter().flatten().for_each(|&n| used[n] = true);
    let mut new_index = vec![usize::MAX; file_nodes.len()];
    let mut nodes = Vec::with_capacity(file_nodes.len());
    for (i, p) in file_nodes.iter().enumerate() {
        if used[i] {
            new_index[i] = nodes.len();
            nodes.push(*p);
        }
    }
    report.dropped_nodes = file_nodes.len() - nodes.len();
    let tag_of_index: HashMap<usize, u64> = index_of_tag.iter().map(|(&t, &i)| (i, t)).collect();
    let remap = |set: &str, i: usize| {
        if used[i] {
            Ok(new_index[i])
        } else {
            Err(content(format!(
                "physical group '{set}' has node tag {}, which no hexahedron uses; expected groups on the solid",
                tag_of_index[&i]
            )))
        }
    };
    for h in &mut hexes {
        *h = h.map(|n| new_index[n]);
    }
    let mut node_sets = BTreeMap::new();
    for (name, set) in set_nodes {
        // Renumbering keeps the order, so the BTreeSet's order stays sorted.
        let mapped: Vec<usize> = set.iter().map(|&i| remap(&name, i)).collect::<Result<_, _>>()?;
        node_sets.insert(name, mapped);
    }
    let mut face_sets = BTreeMap::new();
    for (name, faces) in set_faces {
        let mut mapped = Vec::with_capacity(faces.len());
        for f in faces {
            mapped.push([
                remap(&name, f[0])?,
                remap(&name, f[1])?,
                remap(&name, f[2])?,
                remap(&name, f[3])?,
            ]);
        }
        face_sets.insert(name, mapped);
    }
    report.n_hexes = hexes.len();
    Ok((
        HexMesh {
            nodes,
            hexes,
            node_sets,
            face_sets,
        },
        report,
    ))
}

#[cfg(test)]
mod tests {
    use super::super::msh_write::write_msh;
    use super::super::tube::{tube, TubeSpec};
    use super::super::{boundary_faces, check_hex_mesh};
    use super::*;

    fn spec() -> TubeSpec {
        TubeSpec {
            inner_diameter: 8.0,
            thickness: 0.75,
            length: 12.0,
            n_radial: 2,
            n_around: 12,
            n_along: 4,
            z_center: -1.0,
        }
    }

    /// The tube with its end annuli as quads too, as a Gmsh user would tag them.
    fn tube_file(binary: bool, node_tag: &dyn Fn(usize) -> u64) -> (HexMesh, Vec<u8>) {
        let s = spec();
        let m = tube(&s).unwrap();
        let boundary = boundary_faces(&m).unwrap();
        let end = |z: f64| -> Vec<[usize; 4]> {
            boundary
                .iter()
                .map(|b| b.nodes)
                .filter(|f| f.iter().all(|&n| m.nodes[n][2] == z))
                .collect()
        };
        let (bottom, top) = (end(s.z_bottom()), end(s.z_top()));
        let surfaces: [(&str, &[[usize; 4]]); 4] = [
            ("inner", &m.face_sets["inner"]),
            ("outer", &m.face_sets["outer"]),
            ("end_bottom", &bottom),
            ("end_top", &top),
        ];
        let bytes = write_msh(&m, "wall", &surfaces, binary, node_tag);
        (m, bytes)
    }

    fn parse(bytes: &[u8]) -> Result<(HexMesh, MshReport), SolidMeshError> {
        parse_msh(bytes, Path::new("tube.msh"))
    }

    #[test]
    fn tube_round_trips_through_ascii_and_binary_with_dense_and_sparse_tags() {
        let dense = |i: usize| i as u64 + 1;
        let sparse = |i: usize| 3 * i as u64 + 7;
        for binary in [false, true] {
            for node_tag in [&dense as &dyn Fn(usize) -> u64, &sparse] {
                let (m, bytes) = tube_file(binary, node_tag);
                let (r, report) = parse(&bytes).unwrap();
                assert_eq!(r.nodes, m.nodes, "coordinates exact (binary = {binary})");
                assert_eq!(r.hexes, m.hexes);
                for name in ["inner", "outer", "end_bottom", "end_top"] {
                    assert_eq!(r.node_sets[name], m.node_sets[name], "node set {name}");
                }
                assert_eq!(r.node_sets["wall"], (0..m.nodes.len()).collect::<Vec<_>>());
                assert_eq!(r.face_sets["inner"], m.face_sets["inner"]);
                assert_eq!(r.face_sets["outer"], m.face_sets["outer"]);
                assert_eq!(r.face_sets["end_bottom"].len(), 12 * 2);
                assert_eq!(
                    report,
                    MshReport {
                        binary,
                        n_hexes: m.hexes.len(),
                        ..Default::default()
                    }
                );
                check_hex_mesh(&r).unwrap();
            }
        }
    }

    #[test]
    fn read_msh_reads_a_file_and_names_a_missing_one() {
        let (m, bytes) = tube_file(false, &|i| i as u64 + 1);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tube.msh");
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(read_msh(&path).unwrap().hexes, m.hexes);
        let missing = dir.path().join("nope.msh");
        let err = read_msh(&missing).unwrap_err();
        assert!(matches!(err, SolidMeshError::Io { .. }));
        assert!(err.to_string().contains("nope.msh"), "{err}");
    }

    const ONE_HEX: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
0 7 \"corner point\"
3 1 \"wall\"
$EndPhysicalNames
$Entities
1 1 0 2
1 0 0 0 1 7
1 0 0 0 1 0 0 1 5 1 1
1 0 0 0 1 1 1 1 1 0
2 0 0 0 2 2 2 0 0
$EndEntities
$Nodes
1 9 1 9
3 1 0 9
1
2
3
4
5
6
7
8
9
0 0 0
1 0 0
1 1 0
0 1 0
0 0 1
1 0 1
1 1 1
0 1 1
2 2 2
$EndNodes
$Elements
4 4 1 4
0 1 15 1
1 1
1 1 1 1
2 1 2
3 1 5 1
3 1 2 3 4 5 6 7 8
3 2 4 1
4 2 3 6 9
$EndElements
";

    #[test]
    fn other_elements_are_counted_and_groups_become_node_sets() {
        let (m, report) = parse(ONE_HEX.as_bytes()).unwrap();
        assert_eq!(m.hexes, vec![[0, 1, 2, 3, 4, 5, 6, 7]]);
        assert_eq!(m.nodes.len(), 8);
        assert_eq!(m.node_sets["corner point"], vec![0]);
        assert_eq!(m.node_sets["physical_1_5"], vec![0, 1]);
        assert_eq!(m.node_sets["wall"], (0..8).collect::<Vec<_>>());
        assert!(m.face_sets.is_empty());
        let ignored: Vec<(&str, usize)> = report.ignored_elements.iter().map(|(k, &v)| (k.as_str(), v)).collect();
        assert_eq!(ignored, vec![("Lin2", 1), ("Pnt", 1), ("Tet4", 1)]);
        assert_eq!(report.dropped_nodes, 1);
        assert_eq!(report.unnamed_groups, vec![(1, 5)]);
        assert!((check_hex_mesh(&m).unwrap().volume - 1.0).abs() < 1e-15);
    }

    fn syntax_line(err: &SolidMeshError) -> usize {
        match err {
            SolidMeshError::MshSyntax { line: Some(line), .. } => *line,
            SolidMeshError::MshSyntax { line: None, .. } => 0,
            e => panic!("expected a syntax error, got {e}"),
        }
    }

    #[test]
    fn truncated_files_give_a_located_error() {
        for binary in [false, true] {
            let (_, bytes) = tube_file(binary, &|i| i as u64 + 1);
            for fraction in [0.3, 0.6, 0.95] {
                let cut = &bytes[..(fraction * bytes.len() as f64) as usize];
                let err = parse(cut).unwrap_err();
                let text = err.to_string();
                assert!(matches!(err, SolidMeshError::MshSyntax { .. }), "{text}");
                assert!(text.contains("is it truncated?"), "{text}");
                if binary {
                    assert!(text.starts_with("tube.msh, byte "), "{text}");
                } else {
                    assert!(text.starts_with("tube.msh:") && syntax_line(&err) > 1, "{text}");
                }
            }
        }
    }

    #[test]
    fn a_bad_number_is_reported_on_its_line() {
        let text = ONE_HEX.replace("1 1 0\n0 1 0", "1 1 0\n0 x 0");
        let err = parse(text.as_bytes()).unwrap_err();
        let line = 1 + ONE_HEX.lines().position(|l| l == "0 1 0").unwrap();
        assert_eq!(syntax_line(&err), line, "{err}");
        assert!(err.to_string().contains("node"), "{err}");
    }

    #[test]
    fn wrong_version_and_non_msh_files_are_rejected() {
        let old = ONE_HEX.replace("4.1 0 8", "2.2 0 8");
        let err = parse(old.as_bytes()).unwrap_err();
        assert!(matches!(&err, SolidMeshError::UnsupportedVersion { found, .. } if found == "2.2"));
        assert!(err.to_string().contains("expected 4.1"), "{err}");
        let v4 = ONE_HEX.replace("4.1 0 8", "4 0 8");
        assert!(matches!(
            parse(v4.as_bytes()),
            Err(SolidMeshError::UnsupportedVersion { .. })
        ));
        for junk in ["", "solid cube\nfacet normal 0 0 1\n"] {
            let err = parse(junk.as_bytes()).unwrap_err();
            assert!(matches!(err, SolidMeshError::NotMsh { .. }), "{err}");
        }
        let err = parse(ONE_HEX.replace("4.1 0 8", "4.1 2 8").as_bytes()).unwrap_err();
        assert_eq!(syntax_line(&err), 2);
    }

    #[test]
    fn bad_physical_names_are_reported_on_their_line() {
        let text = ONE_HEX.replace("3 1 \"wall\"", "3 1 wall");
        let err = parse(text.as_bytes()).unwrap_err();
        assert_eq!(syntax_line(&err), 7, "{err}");
        assert!(err.to_string().contains("dim tag \"name\""), "{err}");
    }

    #[test]
    fn inconsistent_content_is_named() {
        let dangling = ONE_HEX.replace("3 1 2 3 4 5 6 7 8", "3 1 2 3 4 5 6 7 42");
        let err = parse(dangling.as_bytes()).unwrap_err();
        assert!(matches!(err, SolidMeshError::MshContent { .. }), "{err}");
        assert!(
            err.to_string().contains("element 3 (Hex8) refers to node tag 42"),
            "{err}"
        );
        // The tet's group would hold node 9, which belongs to no hex.
        let tet_in_group = ONE_HEX.replace("2 0 0 0 2 2 2 0 0", "2 0 0 0 2 2 2 1 1 0");
        let err = parse(tet_in_group.as_bytes()).unwrap_err();
        assert!(err.to_string().contains("'wall' has node tag 9"), "{err}");
    }

    #[test]
    fn an_empty_node_section_is_an_error_not_a_panic() {
        // mshio computes num_nodes − 1 unchecked: with overflow checks (debug builds) that
        // panics, without them the elements are left with undefined node tags.
        let start = ONE_HEX.find("$Nodes").unwrap();
        let end = ONE_HEX.find("$Elements").unwrap();
        let empty = format!("{}$Nodes\n0 0 1 1\n$EndNodes\n{}", &ONE_HEX[..start], &ONE_HEX[end..]);
        let err = parse(empty.as_bytes()).unwrap_err();
        assert!(matches!(err, SolidMeshError::MshContent { .. }), "{err}");
    }

    #[test]
    fn a_file_without_hexes_says_what_it_has() {
        let tets = ONE_HEX.replace("3 1 5 1\n3 1 2 3 4 5 6 7 8", "3 1 4 1\n3 1 2 3 5");
        let err = parse(tets.as_bytes()).unwrap_err();
        assert!(matches!(err, SolidMeshError::NoHexes { .. }), "{err}");
        assert!(err.to_string().contains("2 Tet4"), "{err}");
    }
}
