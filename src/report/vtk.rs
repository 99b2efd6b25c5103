//! Unstructured-grid output for ParaView: one XML `.vtu` file per saved
//! increment and a `.pvd` collection that lists them with their time values.
//!
//! The `.vtu` files are produced by vtkio as uncompressed, inline base64
//! binary (`format="binary"`, `header_type="UInt64"`, little endian,
//! `Float64` coordinates and fields). Compression is deliberately not used:
//! vtkio 0.6 prefixes compressed arrays with a single size word instead of the
//! block table VTK expects, so ParaView could not read them.
//!
//! Node order inside a cell is VTK's (counter-clockwise quad and triangle;
//! hexahedron: bottom face 0-3 counter-clockwise seen from above, then the top
//! face 4-7 in the same order); nothing here reorders nodes.
//!
//! Files are written to a sibling `*.partial` file and renamed into place, so a
//! ParaView session that reloads while the simulation runs never sees a
//! truncated file.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

use super::ReportError;

/// Linear cell shapes the solver produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellKind {
    Quad,
    Triangle,
    Hexahedron,
}

impl CellKind {
    /// Number of node indices a cell of this kind must list.
    pub const fn node_count(self) -> usize {
        match self {
            CellKind::Quad => 4,
            CellKind::Triangle => 3,
            CellKind::Hexahedron => 8,
        }
    }

    fn vtk_type(self) -> CellType {
        match self {
            CellKind::Quad => CellType::Quad,
            CellKind::Triangle => CellType::Triangle,
            CellKind::Hexahedron => CellType::Hexahedron,
        }
    }
}

/// Values attached to every point or every cell of a piece.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    Scalars(Vec<f64>),
    Vectors(Vec<[f64; 3]>),
}

impl Field {
    /// Number of tuples (one per point or cell), not of scalar components.
    pub fn len(&self) -> usize {
        match self {
            Field::Scalars(v) => v.len(),
            Field::Vectors(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One mesh state: geometry, connectivity and named fields.
///
/// `cells[i].1` lists point indices into `points` in VTK node order.
/// `point_data` fields need one value per point, `cell_data` one per cell;
/// names must be non-empty and unique within each list.
#[derive(Debug, Clone)]
pub struct VtkPiece<'a> {
    pub points: &'a [[f64; 3]],
    pub cells: &'a [(CellKind, Vec<usize>)],
    pub point_data: Vec<(String, Field)>,
    pub cell_data: Vec<(String, Field)>,
}

/// Writes `piece` as an XML unstructured grid (`.vtu`) to `path`.
///
/// The piece is checked completely first (see [`VtkPiece`]; all coordinates
/// and field values must be finite); on a check failure no file is created.
/// The parent directory must exist.
pub fn write_vtu(path: &Path, piece: &VtkPiece) -> Result<(), ReportError> {
    validate(piece)?;
    let vtk = to_model(piece);
    write_replacing(path, |out| {
        // VTK's own writer starts with a declaration; vtkio does not add one.
        out.write_all(b"<?xml version=\"1.0\"?>\n")
            .map_err(|source| ReportError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        vtk.write_xml(&mut *out).map_err(|source| ReportError::Vtk {
            path: path.to_path_buf(),
            source,
        })?;
        out.write_all(b"\n").map_err(|source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Writes a ParaView collection (`.pvd`) listing `entries` as
/// `(time value, file name relative to the pvd's directory)`.
///
/// File names must be relative and non-empty, time values finite. Entries are
/// written in the given order; ParaView sorts them by time itself.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), ReportError> {
    for (index, (time, file)) in entries.iter().enumerate() {
        let problem = if !time.is_finite() {
            Some(format!("time value is {time}, expected a finite number"))
        } else if file.is_empty() {
            Some("file name is empty, expected a path relative to the pvd".to_string())
        } else if is_absolute_anywhere(file) {
            Some(format!(
                "file name `{file}` is absolute, expected a path relative to the pvd"
            ))
        } else if file.chars().any(char::is_control) {
            Some(format!("file name {file:?} contains control characters"))
        } else {
            None
        };
        if let Some(problem) = problem {
            return Err(ReportError::CollectionEntry { index, problem });
        }
    }

    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  \
         <Collection>\n",
    );
    for (time, file) in entries {
        // `{:?}` is the shortest text that parses back to the same f64 and
        // switches to exponent form for tiny or huge values, unlike `{}`.
        writeln!(
            xml,
            "    <DataSet timestep=\"{time:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
            escape_attribute(file)
        )
        .expect("formatting into a String cannot fail");
    }
    xml.push_str("  </Collection>\n</VTKFile>\n");

    write_replacing(path, |out| {
        out.write_all(xml.as_bytes()).map_err(|source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// A pvd written here may be read on another OS, so Windows-style absolute
/// names are refused too.
fn is_absolute_anywhere(file: &str) -> bool {
    let bytes = file.as_bytes();
    let drive_letter = bytes.len() >= 2 && bytes[0].is_ascii_alphabetic() && bytes[1] == b':';
    Path::new(file).is_absolute() || file.starts_with('/') || file.starts_with('\\') || drive_letter
}

fn escape_attribute(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\'' => escaped.push_str("&apos;"),
            c => escaped.push(c),
        }
    }
    escaped
}

fn validate(piece: &VtkPiece) -> Result<(), ReportError> {
    let num_points = piece.points.len();
    check_finite_vectors("points", piece.points)?;

    for (cell, (kind, nodes)) in piece.cells.iter().enumerate() {
        if nodes.len() != kind.node_count() {
            return Err(ReportError::NodeCount {
                cell,
                kind: *kind,
                expected: kind.node_count(),
                found: nodes.len(),
            });
        }
        if let Some(&node) = nodes.iter().find(|&&n| n >= num_points) {
            return Err(ReportError::NodeOutOfRange { cell, node, num_points });
        }
    }

    check_fields(&piece.point_data, "point", num_points)?;
    check_fields(&piece.cell_data, "cell", piece.cells.len())
}

fn check_fields(fields: &[(String, Field)], location: &'static str, expected: usize) -> Result<(), ReportError> {
    for (i, (name, field)) in fields.iter().enumerate() {
        if name.is_empty() {
            return Err(ReportError::FieldName {
                field: name.clone(),
                problem: "empty, expected a non-empty name",
            });
        }
        // ParaView selects arrays by name, so a second one would be unreachable.
        if fields[..i].iter().any(|(other, _)| other == name) {
            return Err(ReportError::FieldName {
                field: name.clone(),
                problem: "used twice, expected unique names per point/cell data",
            });
        }
        if field.len() != expected {
            return Err(ReportError::FieldLength {
                field: name.clone(),
                location,
                expected,
                found: field.len(),
            });
        }
        match field {
            Field::Scalars(values) => {
                if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(ReportError::NonFinite {
                        field: name.clone(),
                        index,
                        value,
                    });
                }
            }
            Field::Vectors(values) => check_finite_vectors(name, values)?,
        }
    }
    Ok(())
}

fn check_finite_vectors(name: &str, values: &[[f64; 3]]) -> Result<(), ReportError> {
    for (index, v) in values.iter().enumerate() {
        if let Some(&value) = v.iter().find(|c| !c.is_finite()) {
            return Err(ReportError::NonFinite {
                field: name.to_string(),
                index,
                value,
            });
        }
    }
    Ok(())
}

fn to_model(piece: &VtkPiece) -> Vtk {
    let points: Vec<f64> = piece.points.iter().flatten().copied().collect();

    let mut connectivity = Vec::with_capacity(piece.cells.iter().map(|(_, n)| n.len()).sum());
    let mut offsets = Vec::with_capacity(piece.cells.len());
    let mut types = Vec::with_capacity(piece.cells.len());
    for (kind, nodes) in piece.cells {
        connectivity.extend(nodes.iter().map(|&n| n as u64));
        // XML offsets mark where each cell ends, not where it starts.
        offsets.push(connectivity.len() as u64);
        types.push(kind.vtk_type());
    }

    Vtk {
        // 1.0 is the first XML version whose readers honour header_type="UInt64".
        version: Version::new((1, 0)),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML { connectivity, offsets },
                types,
            },
            data: Attributes {
                point: to_attributes(&piece.point_data),
                cell: to_attributes(&piece.cell_data),
            },
        }),
    }
}

fn to_attributes(fields: &[(String, Field)]) -> Vec<Attribute> {
    fields
        .iter()
        .map(|(name, field)| match field {
            Field::Scalars(values) => Attribute::scalars(name.as_str(), 1).with_data(values.clone()),
            Field::Vectors(values) => {
                Attribute::vectors(name.as_str()).with_data(values.iter().flatten().copied().collect::<Vec<f64>>())
            }
        })
        .collect()
}

/// Runs `write` against a temporary sibling of `path`, then renames it over
/// `path`; on failure the temporary file is removed and `path` is untouched.
fn write_replacing(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), ReportError>,
) -> Result<(), ReportError> {
    let io_error = |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let temp = partial_path(path).ok_or_else(|| {
        io_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "path does not name a file",
        ))
    })?;

    let result = File::create(&temp).map_err(io_error).and_then(|file| {
        let mut out = BufWriter::new(file);
        write(&mut out)?;
        // Dropping a BufWriter discards flush errors, so flush explicitly.
        out.flush().map_err(io_error)?;
        std::fs::rename(&temp, path).map_err(io_error)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

fn partial_path(path: &Path) -> Option<PathBuf> {
    let mut name = path.file_name()?.to_os_string();
    name.push(".partial");
    Some(path.with_file_name(name))
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtkio::model::{ElementType, Piece};

    /// A unit hexahedron with two quads and a triangle hanging off its
    /// bottom, sharing some of its nodes.
    type Mesh = (Vec<[f64; 3]>, Vec<(CellKind, Vec<usize>)>);

    fn mixed_mesh() -> Mesh {
        let points = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [3.0, 0.0, 0.0],
            [3.0, 1.0, 0.0],
            [0.125, -1.5e-7, 4.0e12],
        ];
        let cells = vec![
            (CellKind::Quad, vec![1, 8, 9, 2]),
            (CellKind::Quad, vec![8, 10, 11, 9]),
            (CellKind::Triangle, vec![0, 1, 12]),
            (CellKind::Hexahedron, vec![0, 1, 2, 3, 4, 5, 6, 7]),
        ];
        (points, cells)
    }

    fn displacement(points: &[[f64; 3]]) -> Vec<[f64; 3]> {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| [0.1 * i as f64, -p[0], p[2] * 1e-3 + 1.0 / 3.0])
            .collect()
    }

    fn piece<'a>(points: &'a [[f64; 3]], cells: &'a [(CellKind, Vec<usize>)]) -> VtkPiece<'a> {
        VtkPiece {
            points,
            cells,
            point_data: vec![
                ("displacement".to_string(), Field::Vectors(displacement(points))),
                (
                    "contact".to_string(),
                    Field::Scalars((0..points.len()).map(|i| i as f64).collect()),
                ),
            ],
            cell_data: vec![
                (
                    "pressure".to_string(),
                    Field::Scalars(vec![0.05, -0.25, 1.0 / 7.0, 3.5e-9]),
                ),
                ("stretch".to_string(), Field::Vectors(vec![[1.0, 2.0, 3.0]; 4])),
            ],
        }
    }

    fn read_grid(path: &Path) -> UnstructuredGridPiece {
        let vtk = Vtk::import(path).expect("vtkio reads the written file");
        let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else {
            panic!("expected an unstructured grid");
        };
        assert_eq!(pieces.len(), 1);
        match pieces.remove(0) {
            Piece::Inline(piece) => *piece,
            other => panic!("expected an inline piece, got {other:?}"),
        }
    }

    fn array<'a>(attributes: &'a [Attribute], name: &str) -> (&'a ElementType, Vec<f64>) {
        let found = attributes.iter().find_map(|a| match a {
            Attribute::DataArray(array) if array.name == name => Some(array),
            _ => None,
        });
        let array = found.unwrap_or_else(|| panic!("array `{name}` missing"));
        let values = array.data.clone().into_vec::<f64>().expect("Float64 data");
        (&array.elem, values)
    }

    #[test]
    fn mixed_mesh_round_trips_through_vtkio() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("inc_0001.vtu");
        let (points, cells) = mixed_mesh();
        let written = piece(&points, &cells);
        write_vtu(&path, &written).unwrap();

        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("<?xml version=\"1.0\"?>"));
        assert!(text.contains("type=\"UnstructuredGrid\""));
        assert!(text.contains("header_type=\"UInt64\""));
        assert!(!text.contains("compressor"));

        let grid = read_grid(&path);
        let read_points = grid.points.into_vec::<f64>().expect("Float64 points");
        let expected_points: Vec<f64> = points.iter().flatten().copied().collect();
        assert_eq!(read_points, expected_points);

        let (connectivity, offsets) = grid.cells.cell_verts.into_xml();
        let expected_connectivity: Vec<u64> = cells.iter().flat_map(|(_, n)| n.iter().map(|&i| i as u64)).collect();
        assert_eq!(connectivity, expected_connectivity);
        assert_eq!(offsets, vec![4, 8, 11, 19]);
        assert_eq!(
            grid.cells.types,
            vec![CellType::Quad, CellType::Quad, CellType::Triangle, CellType::Hexahedron]
        );

        for (name, field) in written.point_data.iter().chain(&written.cell_data) {
            let attributes = if written.point_data.iter().any(|(n, _)| n == name) {
                &grid.data.point
            } else {
                &grid.data.cell
            };
            let (elem, values) = array(attributes, name);
            match field {
                Field::Scalars(expected) => {
                    assert!(matches!(elem, ElementType::Scalars { num_comp: 1, .. }));
                    assert_eq!(&values, expected, "field {name}");
                }
                Field::Vectors(expected) => {
                    assert_eq!(elem, &ElementType::Vectors);
                    let flat: Vec<f64> = expected.iter().flatten().copied().collect();
                    assert_eq!(values, flat, "field {name}");
                }
            }
        }
    }

    #[test]
    fn rewriting_replaces_the_file_and_leaves_no_partial() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.vtu");
        let (points, cells) = mixed_mesh();
        write_vtu(&path, &piece(&points, &cells)).unwrap();
        // A rejected increment must leave the previous file readable.
        write_vtu(&path, &piece(&points, &cells[..1])).unwrap_err();
        assert_eq!(read_grid(&path).cells.types.len(), 4);
        let fewer = VtkPiece {
            points: &points,
            cells: &cells[..1],
            point_data: vec![],
            cell_data: vec![],
        };
        write_vtu(&path, &fewer).unwrap();
        assert_eq!(read_grid(&path).cells.types, vec![CellType::Quad]);
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("state.vtu")]);
    }

    #[test]
    fn empty_mesh_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty.vtu");
        let empty = VtkPiece {
            points: &[],
            cells: &[],
            point_data: vec![],
            cell_data: vec![],
        };
        write_vtu(&path, &empty).unwrap();
        let grid = read_grid(&path);
        assert_eq!(grid.num_points(), 0);
        assert_eq!(grid.cells.num_cells(), 0);
    }

    fn rejected(piece: &VtkPiece) -> ReportError {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.vtu");
        let err = write_vtu(&path, piece).unwrap_err();
        assert!(!path.exists(), "nothing is written for an invalid piece");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        err
    }

    #[test]
    fn mismatched_field_lengths_are_rejected() {
        let (points, cells) = mixed_mesh();

        let mut bad = piece(&points, &cells);
        bad.point_data[1].1 = Field::Scalars(vec![0.0; 5]);
        let err = rejected(&bad);
        assert!(matches!(
            &err,
            ReportError::FieldLength { field, location: "point", expected: 13, found: 5 }
                if field == "contact"
        ));
        assert_eq!(
            err.to_string(),
            "field `contact`: expected 13 values (one per point), got 5"
        );

        let mut bad = piece(&points, &cells);
        bad.cell_data[1].1 = Field::Vectors(vec![[0.0; 3]; 13]);
        assert!(matches!(
            rejected(&bad),
            ReportError::FieldLength { field, location: "cell", expected: 4, found: 13 }
                if field == "stretch"
        ));
    }

    #[test]
    fn out_of_range_node_index_is_rejected() {
        let (points, mut cells) = mixed_mesh();
        cells[2].1[2] = 13;
        let err = rejected(&piece(&points, &cells));
        assert!(matches!(
            err,
            ReportError::NodeOutOfRange {
                cell: 2,
                node: 13,
                num_points: 13
            }
        ));
        assert!(err.to_string().contains("node index 13 out of range"));
    }

    #[test]
    fn wrong_node_count_is_rejected() {
        let (points, mut cells) = mixed_mesh();
        cells[3].1.pop();
        assert!(matches!(
            rejected(&piece(&points, &cells)),
            ReportError::NodeCount {
                cell: 3,
                kind: CellKind::Hexahedron,
                expected: 8,
                found: 7
            }
        ));
    }

    #[test]
    fn non_finite_values_name_the_field() {
        let (mut points, cells) = mixed_mesh();

        let mut bad = piece(&points, &cells);
        let Field::Vectors(v) = &mut bad.point_data[0].1 else {
            unreachable!()
        };
        v[4][1] = f64::NAN;
        let err = rejected(&bad);
        assert!(matches!(
            &err,
            ReportError::NonFinite { field, index: 4, value } if field == "displacement" && value.is_nan()
        ));
        assert!(err.to_string().contains("`displacement`"));

        let mut bad = piece(&points, &cells);
        bad.cell_data[0].1 = Field::Scalars(vec![0.0, 0.0, f64::NEG_INFINITY, 0.0]);
        assert!(matches!(
            rejected(&bad),
            ReportError::NonFinite { field, index: 2, .. } if field == "pressure"
        ));

        points[7][2] = f64::INFINITY;
        assert!(matches!(
            rejected(&piece(&points, &cells)),
            ReportError::NonFinite { field, index: 7, .. } if field == "points"
        ));
    }

    #[test]
    fn bad_field_names_are_rejected() {
        let (points, cells) = mixed_mesh();
        let mut bad = piece(&points, &cells);
        bad.cell_data[1].0 = "pressure".to_string();
        assert!(matches!(
            rejected(&bad),
            ReportError::FieldName { field, .. } if field == "pressure"
        ));
        let mut bad = piece(&points, &cells);
        bad.point_data[0].0.clear();
        assert!(matches!(rejected(&bad), ReportError::FieldName { .. }));
    }

    #[test]
    fn io_failure_names_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("inc.vtu");
        let (points, cells) = mixed_mesh();
        let err = write_vtu(&path, &piece(&points, &cells)).unwrap_err();
        assert!(matches!(&err, ReportError::Io { path: p, .. } if p == &path));
        assert!(err.to_string().contains(&*path.to_string_lossy()));

        let pvd = dir.path().join("missing").join("run.pvd");
        let err = write_pvd(&pvd, &[]).unwrap_err();
        assert!(matches!(&err, ReportError::Io { path: p, .. } if p == &pvd));
    }

    /// Pulls `name="value"` out of one XML tag; enough for the pvd we write.
    fn attribute<'a>(tag: &'a str, name: &str) -> &'a str {
        let start = tag
            .find(&format!(" {name}=\""))
            .unwrap_or_else(|| panic!("attribute {name} missing in {tag}"))
            + name.len()
            + 3;
        let len = tag[start..].find('"').unwrap();
        &tag[start..start + len]
    }

    #[test]
    fn pvd_lists_entries_with_relative_paths() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.pvd");
        let entries = vec![
            (0.0, "run/inc_0000.vtu".to_string()),
            (0.1, "run/inc_0001.vtu".to_string()),
            (1.5e-9, "a&b <c>.vtu".to_string()),
        ];
        write_pvd(&path, &entries).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();

        assert!(text.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\""));
        assert!(text.contains("<Collection>") && text.trim_end().ends_with("</VTKFile>"));
        let tags: Vec<&str> = text.split('<').filter(|t| t.starts_with("DataSet ")).collect();
        assert_eq!(tags.len(), entries.len());
        for (tag, (time, file)) in tags.iter().zip(&entries) {
            assert!(tag.trim_end().ends_with("/>"));
            assert_eq!(attribute(tag, "timestep").parse::<f64>().unwrap(), *time);
            assert_eq!(attribute(tag, "part"), "0");
            let written = attribute(tag, "file");
            assert!(!written.starts_with('/'));
            assert!(!written.contains(&*dir.path().to_string_lossy()));
            let unescaped = written.replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&");
            assert_eq!(&unescaped, file);
        }
        assert_eq!(attribute(tags[2], "file"), "a&amp;b &lt;c&gt;.vtu");
    }

    #[test]
    fn pvd_rejects_bad_entries() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.pvd");
        let cases = [
            (f64::NAN, "a.vtu"),
            (0.0, ""),
            (0.0, "/tmp/a.vtu"),
            (0.0, "C:\\out\\a.vtu"),
            (0.0, "a\n.vtu"),
        ];
        for (time, file) in cases {
            let entries = [(0.0, "ok.vtu".to_string()), (time, file.to_string())];
            let err = write_pvd(&path, &entries).unwrap_err();
            assert!(
                matches!(err, ReportError::CollectionEntry { index: 1, .. }),
                "{file:?}: {err}"
            );
            assert!(!path.exists());
        }
    }

    #[test]
    fn report_error_can_cross_threads() {
        fn assert_send_sync<T: Send + Sync + 'static>() {}
        assert_send_sync::<ReportError>();
    }
}
