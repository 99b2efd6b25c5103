//! The RVOT phantom generator (src/mesh/solid/rvot.rs) and the lumen-filled phantom.
//!
//! Source: the study's test 4 (valve level unloaded: LAT 21.96, AP 23.26 mm) and the
//! generator's own equations (notes/rvot.md). Goal: the generated geometry is what the
//! problem file says (valve-level distances, wall thickness, no inverted hex, a closed
//! lumen whose volume converges to ∫ π a b ds at second order, untwisted sections), and
//! the lumen-filled phantom solves.

mod common;
use sizing::mesh::lumen::closed_lumen;
use sizing::mesh::solid::rvot::{phantom, Diameters, PhantomSpec};
use sizing::mesh::solid::{check_hex_mesh, closed_volume, LumenCap};
use sizing::observe::section::section_extent;
use sizing::Model;

fn spec(n_around: usize, n_along: usize, layers: usize) -> PhantomSpec {
    PhantomSpec {
        outflow_length: 20.0,
        mpa_length: 30.0,
        outflow: Diameters { ap: 25.0, lat: 23.5 },
        valve: Diameters { ap: 23.26, lat: 21.96 },
        mpa: Diameters { ap: 26.0, lat: 25.0 },
        outflow_bend_deg: 15.0,
        mpa_bend_deg: 35.0,
        mpa_bend_azimuth_deg: 0.0,
        thickness: 1.2,
        layers,
        n_around,
        n_along,
    }
}

fn lumen_volume(spec: &PhantomSpec) -> f64 {
    let m = phantom(spec).unwrap().mesh;
    let lumen = closed_lumen(&m.nodes, &m.face_sets["inner"]).unwrap();
    assert_eq!(lumen.caps.len(), 2, "a tube closes with two caps");
    let caps: Vec<LumenCap> = lumen
        .caps
        .iter()
        .map(|c| LumenCap {
            apex: c.apex,
            ring: c.ring.clone(),
        })
        .collect();
    closed_volume(&lumen.nodes, &lumen.quads, &caps)
}

#[test]
fn valve_level_distances_are_the_studys_unloaded_geometry() {
    // Through the problem file, as a run builds it: the section plane the curve reports.
    let problem = common::problem("rvot_phantom.toml", &[]);
    let model = Model::from_problem(&problem).unwrap();
    assert_eq!(model.section_z, 0.0, "the valve ring lies in z = 0 exactly");
    let ext = section_extent(&model.mesh.nodes, &model.edges, model.section_z).unwrap();
    println!("valve level: AP {:.6} mm, LAT {:.6} mm", ext.ap(), ext.lat());
    // Nodes lie on both axes (n_around a multiple of 4), so the meshed extents are the
    // diameters up to rounding of the frame (1e-12 mm).
    assert!((ext.ap() - 23.26).abs() < 1e-9, "AP {}", ext.ap());
    assert!((ext.lat() - 21.96).abs() < 1e-9, "LAT {}", ext.lat());
    // Symmetric about the centreline: the valve centre is the origin.
    assert!((ext.x_max + ext.x_min).abs() < 1e-9 && (ext.y_max + ext.y_min).abs() < 1e-9);
    // The file's v0_ml is this mesh's lumen volume (to its 0.01 ml rounding).
    println!("lumen volume {:.4} ml", model.v_ref / 1000.0);
    assert!((model.v_ref / 1000.0 - problem.inflation.v0_ml).abs() < 0.005);
    // The generator's station record says the same.
    let p = phantom(&spec(16, 10, 1)).unwrap();
    let valve = p.station("valve").unwrap();
    assert_eq!((valve.s, valve.centre, valve.tangent), (0.0, [0.0; 3], [0.0, 0.0, 1.0]));
    assert_eq!((valve.ap_axis, valve.lat_axis), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]));
    let x: Vec<[f64; 3]> = valve.ring.iter().map(|&n| p.mesh.nodes[n]).collect();
    assert!((x[0][0] - x[8][0] - 23.26).abs() < 1e-12 && (x[4][1] - x[12][1] - 21.96).abs() < 1e-12);
}

#[test]
fn wall_has_the_stated_thickness_and_no_inverted_hex() {
    let s = spec(32, 20, 2);
    let m = phantom(&s).unwrap().mesh;
    let report = check_hex_mesh(&m).unwrap();
    assert!(report.min_det_j > 0.0);
    // Trapezoids of a 32-gon tilted by the bend and taper: corners stay near 90°.
    assert!(report.min_scaled_jacobian > 0.95, "{report:?}");
    // Thickness as volume over mean area: between parallel surfaces V = ∫₀ᵗ A(h) dh with
    // A(h) = A (1 + 2H h + K h²), so V / ((A_in + A_out)/2) = t (1 − K t²/6 + …); with
    // K ≤ 1/(11 mm · 38 mm) (section and bend radii) that is below 6e-4 of t. Nodes are
    // offset by t along vertex normals (as the tube generator's r + t), which sit half
    // way between the faces' normals, 2π/n apart on average: the faces move apart by
    // t cos(π/n), 0.48 % less for n = 32, a discretisation error of O(h²).
    let area = |set: &str| -> f64 {
        m.face_sets[set]
            .iter()
            .map(|q| {
                let a = sizing::mesh::solid::hex::quad_vector_area(&m.nodes, q);
                (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
            })
            .sum()
    };
    let t_eff = m.volume() / (0.5 * (area("inner") + area("outer")));
    println!("effective wall thickness {t_eff:.5} mm");
    let expected = 1.2 * (std::f64::consts::PI / 32.0).cos();
    assert!((t_eff / expected - 1.0).abs() < 1e-3, "{t_eff} vs {expected}");
    // Wall volume against ∫ (P t + π t²) ds, P the ellipse perimeter (Ramanujan): the
    // offset area of a convex section, times the two polygon factors: the inscribed
    // 32-gon's perimeter, sin(π/n)/(π/n) of the curve's, and the offset's cos(π/n).
    let perim = |d: Diameters| {
        let (a, b) = (0.5 * d.ap, 0.5 * d.lat);
        let h = ((a - b) / (a + b)).powi(2);
        std::f64::consts::PI * (a + b) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()))
    };
    let n = 2000;
    let (lo, hi) = (-s.outflow_length, s.mpa_length);
    let ds = (hi - lo) / n as f64;
    let expected: f64 = (0..n)
        .map(|i| {
            let d = s.diameters(lo + (i as f64 + 0.5) * ds);
            (perim(d) * 1.2 + std::f64::consts::PI * 1.44) * ds
        })
        .sum();
    let x = std::f64::consts::PI / 32.0;
    let expected = expected * x.sin() / x * x.cos();
    let v = m.volume();
    println!("wall volume {v:.2} mm³, smooth {expected:.2} mm³");
    // What is left: the ellipse's uneven facet angles and the taper, both O(h²); 2e-3.
    assert!((v / expected - 1.0).abs() < 2e-3, "{v} vs {expected}");
}

#[test]
fn lumen_volume_converges_at_second_order() {
    let exact = spec(8, 4, 1).smooth_lumen_volume();
    let errors: Vec<f64> = [(8, 5), (16, 10), (32, 20), (64, 40)]
        .iter()
        .map(|&(na, nl)| (lumen_volume(&spec(na, nl, 1)) - exact) / exact)
        .collect();
    println!("smooth lumen {exact:.1} mm³, relative errors {errors:?}");
    // The inscribed polygon loses (2π²/3)/n² of the ellipse's area: halving h divides the
    // error by 4; allow 3.5 for the along-direction terms of the same order.
    for w in errors.windows(2) {
        assert!(w[0] < 0.0 && w[1] < 0.0 && w[0] / w[1] > 3.5, "{errors:?}");
    }
    assert!(errors[3].abs() < 2e-3);
}

#[test]
fn sections_do_not_twist_about_a_3d_centreline() {
    // A non-planar centreline (the MPA bends in a plane at 60° to the outflow's): a Frenet
    // frame would spin by the torsion there; the rotation-minimising frame carries n₁
    // with no component along n₂ to first order in the step.
    let s = PhantomSpec {
        mpa_bend_azimuth_deg: 60.0,
        ..spec(16, 40, 1)
    };
    let p = phantom(&s).unwrap();
    let per = s.layers + 1;
    let rings = s.n_along + 1;
    let axes: Vec<([f64; 3], [f64; 3])> = (0..rings)
        .map(|j| {
            let node = |k: usize| p.mesh.nodes[(j * 16 + k) * per];
            let c: [f64; 3] = std::array::from_fn(|i| (0..16).map(|k| node(k)[i]).sum::<f64>() / 16.0);
            let unit = |v: [f64; 3]| {
                let d = [v[0] - c[0], v[1] - c[1], v[2] - c[2]];
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                d.map(|x| x / l)
            };
            (unit(node(0)), unit(node(4)))
        })
        .collect();
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    // Twist per step: (n₁(j+1)·n₂(j) − n₂(j+1)·n₁(j)) / 2, antisymmetric so that the
    // symmetric O(h²) turning of the tangent cancels.
    let twist: f64 = axes
        .windows(2)
        .map(|w| 0.5 * (dot(w[1].0, w[0].1) - dot(w[1].1, w[0].0)))
        .map(f64::abs)
        .fold(0.0, f64::max);
    // Step 1.25 mm, peak curvature 0.031 /mm: a frame spinning at the curvature rate
    // would twist by ~0.04 per step; the transport leaves rounding-level twist.
    println!("largest twist per step {twist:.2e} rad");
    assert!(twist < 1e-6, "{twist}");
    let mpa = p.station("mpa").unwrap();
    assert!((dot(mpa.tangent, [0.0, 0.0, 1.0]) - 35f64.to_radians().cos()).abs() < 1e-12);
}

#[test]
fn tight_bends_and_bad_counts_are_rejected_with_the_field() {
    let cases = [
        (
            PhantomSpec {
                mpa_bend_deg: 80.0,
                mpa_length: 10.0,
                ..spec(16, 8, 1)
            },
            "mpa_bend_deg",
        ),
        (spec(18, 8, 1), "n_around"),
        (
            PhantomSpec {
                valve: Diameters {
                    ap: f64::NAN,
                    lat: 21.96,
                },
                ..spec(16, 8, 1)
            },
            "valve.ap_diameter",
        ),
    ];
    for (s, field) in cases {
        let err = phantom(&s).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    // Through the problem file the path is named.
    let err = sizing::problem::Problem::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/rvot_phantom.toml"),
        &["site.rvot.n_around=30".to_string()],
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("site.rvot.n_around") && err.contains("multiple of 4"),
        "{err}"
    );
}

#[test]
fn phantom_parameters_have_paths_and_units() {
    let problem = common::problem("rvot_phantom.toml", &[]);
    let params = problem.params();
    let unit = |path: &str| params.iter().find(|p| p.path == path).map(|p| p.unit);
    assert_eq!(unit("site.rvot.valve.ap_diameter"), Some("mm"));
    assert_eq!(unit("site.rvot.outflow.distance"), Some("mm"));
    assert_eq!(unit("site.rvot.mpa_bend_deg"), Some("deg"));
    assert_eq!(unit("site.wall_thickness"), Some("mm"));
    assert_eq!(unit("site.wall_layers"), Some("-"));
    let set = common::problem("rvot_phantom.toml", &common::sets(&["site.rvot.valve.lat_diameter=20"]));
    assert_eq!(set.site.unwrap().rvot.unwrap().valve.lat_diameter, 20.0);
}

/// The lumen-filled phantom (problems/rvot_phantom.toml on a coarse mesh) runs a few
/// increments: the pressure rises with volume, the valve section widens and rounds.
#[test]
fn rvot_phantom_lumen_runs_a_few_increments() {
    let coarse = [
        "site.rvot.n_around=16",
        "site.rvot.n_along=8",
        "site.wall_layers=1",
        "inflation.v_end_ml=24",
        "inflation.increments=3",
        "inflation.p_stop_mmhg=0",
        "output.vtk_every=0",
    ];
    let problem = common::problem("rvot_phantom.toml", &common::sets(&coarse));
    let (model, curve) = common::solve(&problem);
    assert_eq!(model.wall.as_ref().unwrap().hexes.len(), 16 * 8);
    for p in &curve.points {
        println!(
            "V {:.3} ml  p {:.3} mmHg  AP {:.3}  LAT {:.3} mm",
            p.volume_ml, p.pressure_mmhg, p.diameter_ap_mm, p.diameter_lat_mm
        );
    }
    let first = &curve.points[0];
    assert!((first.diameter_ap_mm - 23.26).abs() < 1e-9 && (first.diameter_lat_mm - 21.96).abs() < 1e-9);
    for w in curve.points.windows(2) {
        assert!(w[1].pressure_mmhg > w[0].pressure_mmhg, "{:?}", curve.points);
        assert!(w[1].diameter_mm > w[0].diameter_mm && w[1].diameter_lat_mm > w[0].diameter_lat_mm);
        // Pressure rounds the elliptic section: the short (LAT) axis grows faster than the
        // long one, which barely moves at first (measured: AP −0.01 mm, LAT +0.76 mm).
        let gap = |p: &sizing::CurvePoint| p.diameter_ap_mm - p.diameter_lat_mm;
        assert!(gap(&w[1]) < gap(&w[0]), "{:?}", curve.points);
    }
    // Order of magnitude from Laplace on the valve section: p ≈ E t ε / R with the hoop
    // strain ε from the diameter change; the held ends and the ellipse make it differ
    // by tens of per cent, not by a factor of two.
    let end = curve.points.last().unwrap();
    let (d0, d1) = (0.5 * (23.26 + 21.96), end.diameter_mm);
    let laplace = 0.55 * 1.2 * ((d1 / d0) - 1.0) / (0.5 * d0);
    let p = sizing::units::mmhg_to_mpa(end.pressure_mmhg);
    println!("end p {p:.3e} MPa, Laplace {laplace:.3e} MPa");
    assert!(p / laplace > 0.5 && p / laplace < 2.0, "{p} vs {laplace}");
}
