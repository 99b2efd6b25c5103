//! Import of a lumen surface from STL (src/mesh/stl.rs, src/mesh/stl_lumen.rs).
//!
//! Source: the tube generator as the reference. Goal: a straight tube's lumen written as
//! STL (ASCII, and binary with the opposite winding), imported and extruded, is the same
//! site as the generated tube: same lumen volume and same pressure-volume curve; bad
//! files give errors that name the problem and where it is.

mod common;
use sizing::mesh::solid::{tube, HexMesh, TubeSpec};
use sizing::mesh::stl::{write_ascii, write_binary};
use sizing::mesh::stl_lumen::read_lumen_wall;
use sizing::problem::Problem;
use sizing::Model;
use std::path::{Path, PathBuf};

const SPEC: TubeSpec = TubeSpec {
    inner_diameter: 20.0,
    thickness: 1.2,
    length: 60.0,
    n_radial: 2,
    n_around: 16,
    n_along: 8,
    z_center: 0.0,
};

/// The tube's lumen quads, each split along its diagonal 0-2, normals out of the lumen.
fn lumen_triangles(mesh: &HexMesh) -> Vec<[[f64; 3]; 3]> {
    let x = |n: usize| mesh.nodes[n];
    mesh.face_sets["inner"]
        .iter()
        .flat_map(|q| [[x(q[0]), x(q[1]), x(q[2])], [x(q[0]), x(q[2]), x(q[3])]])
        .collect()
}

fn tube_problem(extra: &[&str]) -> Problem {
    let mut sets = vec![
        format!("site.tube.n_around={}", SPEC.n_around),
        format!("site.tube.n_along={}", SPEC.n_along),
        format!("site.tube.n_radial={}", SPEC.n_radial),
        "output.vtk_every=0".into(),
        "inflation.v_end_ml=21.5".into(),
        "inflation.p_stop_mmhg=0".into(),
        "inflation.increments=3".into(),
    ];
    sets.extend(common::sets(extra));
    common::problem("tube_compliance.toml", &sets)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let file = dir.join(name);
    std::fs::write(&file, bytes).unwrap();
    file
}

#[test]
fn stl_tube_gives_the_generated_tubes_lumen_and_curve() {
    let mesh = tube(&SPEC).unwrap();
    let tris = lumen_triangles(&mesh);
    let reversed: Vec<_> = tris.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let dir = tempfile::tempdir().unwrap();
    let ascii = write(dir.path(), "tube.stl", write_ascii("lumen", &tris).as_bytes());
    let binary = write(dir.path(), "tube_bin.stl", &write_binary(&reversed));
    let generated = tube_problem(&[]);
    let (model_g, curve_g) = common::solve(&generated);
    // (file, relative tolerance on volume and pressure): ASCII carries the f64 digits in
    // full, so only the solver's 1e-9 residual and the cap apex (ring centroid vs. axis
    // point, rounding) differ; binary rounds coordinates to f32 (relative 6e-8, of
    // coordinates up to 30 mm against a 10 mm radius: 2e-7 of the radius), and p ∝ Δr/r
    // amplifies that by r/Δr ≈ 20 at these small strains: 1e-5.
    for (file, tol) in [(&ascii, 1e-8), (&binary, 1e-5)] {
        let mut problem = generated.clone();
        let site = problem.site.as_mut().unwrap();
        site.surface_file = file.display().to_string();
        site.wall_thickness = SPEC.thickness;
        site.wall_layers = SPEC.n_radial;
        let (model, curve) = common::solve(&problem);
        let wall = model.wall.as_ref().unwrap();
        assert_eq!(wall.hexes.len(), model_g.wall.as_ref().unwrap().hexes.len());
        assert_eq!(model.dofs.n_free, model_g.dofs.n_free, "the same end annuli are held");
        let dv = (model.v_ref / model_g.v_ref - 1.0).abs();
        let dw = (wall.mesh.volume() / model_g.wall.as_ref().unwrap().mesh.volume() - 1.0).abs();
        println!(
            "{}: lumen volume off by {dv:.1e}, wall volume by {dw:.1e}",
            file.display()
        );
        assert!(dv < tol && dw < tol, "{dv} {dw}");
        assert_eq!(curve.points.len(), curve_g.points.len());
        for (p, q) in curve.points.iter().zip(&curve_g.points) {
            let dp = (p.pressure_mmhg - q.pressure_mmhg).abs() / q.pressure_mmhg.max(1.0);
            println!(
                "  V {:.3} ml: p {:.6} vs {:.6} mmHg",
                q.volume_ml, p.pressure_mmhg, q.pressure_mmhg
            );
            assert!(dp < tol, "{p:?} vs {q:?}");
            assert!((p.diameter_mm - q.diameter_mm).abs() < 1e3 * tol);
        }
    }
}

#[test]
fn quads_split_along_their_shorter_diagonal_still_pair() {
    // A twisted tube: ring j turned by 0.6 j of the angular step, so the quads are
    // skewed, and each is split along its shorter diagonal, which is then not the
    // triangles' longest edge (7.66 mm against 7.86 mm): the triangles pair across
    // the long ring-to-ring edges instead, into a different tiling of valid quads.
    let mut mesh = tube(&SPEC).unwrap();
    let step = std::f64::consts::TAU / 16.0;
    for p in &mut mesh.nodes {
        let j = ((p[2] + 30.0) / 7.5).round();
        let (s, c) = (0.6 * j * step).sin_cos();
        *p = [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]];
    }
    let x = |n: usize| mesh.nodes[n];
    let tris: Vec<_> = mesh.face_sets["inner"]
        .iter()
        .flat_map(|q| [[x(q[0]), x(q[1]), x(q[3])], [x(q[1]), x(q[2]), x(q[3])]])
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "twisted.stl", write_ascii("twisted", &tris).as_bytes());
    let wall = read_lumen_wall(&file, 1.2, 2).unwrap();
    assert_eq!(wall.hexes.len(), 16 * 8 * 2);
    // Every triangle is in a quad, the hexes pass the quality check inside
    // read_lumen_wall, and the held ends are the two end annuli, 16 nodes × 3 layers each.
    assert_eq!(sizing::mesh::stl_lumen::read_lumen(&file).unwrap().quads.len(), 16 * 8);
    assert_eq!(wall.node_sets["held"].len(), 2 * 16 * 3);
}

/// The error of importing `tris` written as ASCII.
fn error_of(tris: &[[[f64; 3]; 3]]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "bad.stl", write_ascii("bad", tris).as_bytes());
    let err = read_lumen_wall(&file, 1.2, 1).unwrap_err().to_string();
    println!("{err}");
    assert!(err.contains("bad.stl"), "the file is named: {err}");
    err
}

/// ASCII line of triangle i's `facet` keyword (7 lines per facet after `solid`).
fn line_of(i: usize) -> String {
    format!("line {}", 2 + 7 * i)
}

fn at(p: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3}) mm", p[0], p[1], p[2])
}

#[test]
fn an_open_hole_is_named_with_its_place() {
    let mut tris = lumen_triangles(&tube(&SPEC).unwrap());
    // Remove one quad (two triangles) from the middle: a hole of four edges.
    let q = 16 * 4 + 3;
    let removed: Vec<_> = tris.drain(2 * q..2 * q + 2).collect();
    let corners = [removed[0][0], removed[0][1], removed[0][2], removed[1][2]];
    let c: [f64; 3] = std::array::from_fn(|i| corners.iter().map(|p| p[i]).sum::<f64>() / 4.0);
    let err = error_of(&tris);
    assert!(err.contains("open hole of 4 edges") && err.contains(&at(c)), "{err}");
}

#[test]
fn a_non_manifold_edge_is_named_with_its_ends() {
    let mut tris = lumen_triangles(&tube(&SPEC).unwrap());
    // A fin into the lumen on the edge 0-1 of triangle 40: three triangles share it.
    let [a, b, _] = tris[40];
    tris.push([b, a, [0.0, 0.0, a[2]]]);
    let err = error_of(&tris);
    assert!(err.contains("non-manifold edge"), "{err}");
    assert!(err.contains(&at(a)) || err.contains(&at(b)), "{err}");
    assert!(err.contains("shared by 3 triangles"), "{err}");
}

#[test]
fn a_nan_vertex_is_named_with_its_line() {
    let mut tris = lumen_triangles(&tube(&SPEC).unwrap());
    tris[17][2][1] = f64::NAN;
    let err = error_of(&tris);
    assert!(
        err.contains(&line_of(17)) && err.contains("vertex 3") && err.contains("finite"),
        "{err}"
    );
    // Binary files name the facet index and byte offset.
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "bad.stl", &write_binary(&tris));
    let err = read_lumen_wall(&file, 1.2, 1).unwrap_err().to_string();
    assert!(err.contains("facet 17 (byte 934)") && err.contains("NaN"), "{err}");
}

#[test]
fn a_degenerate_triangle_is_named_with_its_line() {
    let mut tris = lumen_triangles(&tube(&SPEC).unwrap());
    // Corner 2 on the midpoint of edge 0-1: a flat triangle.
    let t = tris[33];
    tris[33][2] = std::array::from_fn(|i| 0.5 * (t[0][i] + t[1][i]));
    let err = error_of(&tris);
    assert!(
        err.contains("degenerate") && err.contains(&line_of(33)) && err.contains("area"),
        "{err}"
    );
}

#[test]
fn winding_pairing_intersection_and_closure_errors() {
    let base = lumen_triangles(&tube(&SPEC).unwrap());
    // One triangle wound against its neighbours.
    let mut tris = base.clone();
    tris[50] = [tris[50][0], tris[50][2], tris[50][1]];
    let err = error_of(&tris);
    assert!(
        err.contains("inconsistent winding") && err.contains(&line_of(50)),
        "{err}"
    );
    // A quad split into four triangles about its centre: they cannot pair into quads.
    let mut tris = base.clone();
    let (t0, t1) = (tris[20], tris[21]);
    let quad = [t0[0], t0[1], t0[2], t1[2]];
    let c: [f64; 3] = std::array::from_fn(|i| quad.iter().map(|p| p[i]).sum::<f64>() / 4.0);
    tris.splice(20..22, (0..4).map(|k| [quad[k], quad[(k + 1) % 4], c]));
    let err = error_of(&tris);
    assert!(
        err.contains("cannot be paired into convex quads") && err.contains("4 of"),
        "{err}"
    );
    // A dent: the nodes of one ring within 45° of +x pushed 25 mm along −x, beyond the
    // opposite wall (x = −10 mm), which the dented strips then cross.
    let ring_z = -30.0 + 60.0 * 4.0 / 8.0;
    let flip = |p: [f64; 3]| {
        if (p[2] - ring_z).abs() < 1e-9 && p[0] > 7.0 {
            [p[0] - 25.0, p[1], p[2]]
        } else {
            p
        }
    };
    let tris: Vec<_> = base.iter().map(|t| t.map(flip)).collect();
    let err = error_of(&tris);
    assert!(
        err.contains("lumen surface intersects itself") && err.contains("crosses"),
        "{err}"
    );
    // One end capped: one boundary loop, not a tube.
    let mut tris = base.clone();
    let bottom: Vec<[f64; 3]> = base
        .iter()
        .flat_map(|t| t.iter().copied())
        .filter(|p| p[2] == -30.0)
        .fold(Vec::new(), |mut v, p| {
            if !v.contains(&p) {
                v.push(p);
            }
            v
        });
    let mut ring = bottom.clone();
    ring.sort_by(|a, b| a[1].atan2(a[0]).total_cmp(&b[1].atan2(b[0])));
    for k in 0..ring.len() {
        tris.push([[0.0, 0.0, -30.0], ring[(k + 1) % ring.len()], ring[k]]);
    }
    let err = error_of(&tris);
    assert!(err.contains("one boundary loop"), "{err}");
}

#[test]
fn surface_file_site_errors_reach_the_model_with_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "open.stl", b"solid x\nendsolid x\n");
    let mut problem = tube_problem(&[]);
    problem.site.as_mut().unwrap().surface_file = file.display().to_string();
    let err = Model::from_problem(&problem).unwrap_err().to_string();
    assert!(
        err.contains("site.surface_file") && err.contains("no triangles"),
        "{err}"
    );
    // A relative surface_file is relative to the problem file.
    let toml = "[site]\nsurface_file = \"open.stl\"\n[inflation]\ncavity = \"lumen\"\nv0_ml = 1\nv_end_ml = 2\n";
    let problem = Problem::load(&write(dir.path(), "p.toml", toml.as_bytes()), &[]).unwrap();
    assert_eq!(Path::new(&problem.site.unwrap().surface_file), file);
    // A surface file and a phantom together are ambiguous.
    let err = Problem::from_toml(
        "[site]\nsurface_file = \"a.stl\"\n[site.rvot]\n[inflation]\ncavity = \"lumen\"\nv0_ml = 1\nv_end_ml = 2\n",
        "p.toml",
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("at most one of"), "{err}");
}
