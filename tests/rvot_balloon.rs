//! The PTS-X405 balloon placed in the RVOT phantom (issue 6, study test 4):
//! `problems/rvot_balloon.toml` on a coarse mesh (balloon 32 around × 3 mm, phantom
//! 32 × 35 × 1 hexes) unless a test says otherwise.

mod common;
use sizing::problem::Problem;
use sizing::Model;

/// Coarse overrides: 32 × 23 balloon quads, 32 × 35 × 1 phantom hexes.
const COARSE: [&str; 5] = [
    "balloon.n_around=32",
    "balloon.element_length=3",
    "site.rvot.n_around=32",
    "site.rvot.n_along=35",
    "site.wall_layers=1",
];

fn coarse(extra: &[&str]) -> Problem {
    let mut items = COARSE.to_vec();
    items.extend_from_slice(extra);
    common::problem("rvot_balloon.toml", &common::sets(&items))
}

/// The same balloon alone (no site): revolved about z, centred at z = 0, folded about z.
fn unplaced(problem: &Problem) -> Model {
    let mut alone = problem.clone();
    alone.site = None;
    Model::from_problem(&alone).unwrap()
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Source: placement is a rigid motion x = c + X n₁ + Y n₂ + Z t (`mesh::placement`).
/// Goal: the placed balloon's enclosed volume, reference and folded, equals the unplaced
/// balloon's, on the curved stretch of the phantom where the frame is turned. Set-up:
/// centre 15 mm above the valve (tangent turned by 6.4° there towards +x), fold 8 mm.
/// Expected: equal volumes and node distances; tolerance 1e-12 relative, since both are
/// sums over ~1,000 facets of O(10 mm) coordinates rotated by an orthonormal frame
/// (rounding ~1e-15 each).
#[test]
fn placement_on_the_curved_centreline_keeps_the_enclosed_volume() {
    let problem = coarse(&["site.rvot.balloon_offset=15", "balloon.start_radius=8"]);
    let placed = Model::from_problem(&problem).unwrap();
    let alone = unplaced(&problem);
    let n = alone.mesh.nodes.len();
    // The frame is turned: the balloon's axis is not z, its centre not the origin.
    let (a, b) = (placed.mesh.nodes[0], placed.mesh.nodes[n - 1]);
    let axis: Vec<f64> = (0..3).map(|i| (b[i] - a[i]) / distance(a, b)).collect();
    let tilt = axis[2].acos().to_degrees();
    assert!(tilt > 3.0, "axis tilt {tilt:.2}°: the placement is not a rotation here");
    for (v_placed, v_alone, what) in [
        (placed.v_ref, alone.v_ref, "reference"),
        (placed.v_start, alone.v_start, "folded start"),
    ] {
        let rel = (v_placed / v_alone - 1.0).abs();
        assert!(rel < 1e-12, "{what}: {v_placed} vs {v_alone} mm³ ({rel:.1e})");
    }
    for k in (0..n).step_by(37) {
        let (dp, da) = (
            distance(placed.start[k], placed.start[0]),
            distance(alone.start[k], alone.start[0]),
        );
        assert!((dp - da).abs() < 1e-12 * da.max(1.0), "node {k}: {dp} vs {da}");
    }
}

/// Source: the start-gap check of `Model::balloon_in_site`. Goal: at the default level
/// (the valve) the balloon is not moved (the frame there is the identity) and its fold
/// starts inside the lumen with a positive smallest gap, reported by the model. Set-up:
/// the problem's defaults on the coarse mesh. Expected: identical node positions to the
/// unplaced balloon (exact: no arithmetic at the valve), a gap in (0, 1.5) mm: the
/// valve's smaller semi-axis 10.98 mm minus the 10 mm fold, less the bend's shift at the
/// balloon's ends and the facets' sag.
#[test]
fn default_placement_is_at_the_valve_with_a_positive_start_gap() {
    let problem = coarse(&[]);
    let model = Model::from_problem(&problem).unwrap();
    let alone = unplaced(&problem);
    let n = alone.mesh.nodes.len();
    assert_eq!(&model.mesh.nodes[..n], &alone.mesh.nodes[..]);
    assert_eq!(model.section_z, 0.0, "diameters measured at the valve ring");
    let gap = model.start_gap_mm.unwrap();
    println!(
        "smallest start gap {gap:.4} mm, fold volume {:.3} ml",
        model.v_start / 1e3
    );
    assert!(gap > 0.0 && gap < 1.5, "start gap {gap} mm");
}

/// Source: `mesh::placement::check_fold_fits` and the start-gap check. Goal: a fold that
/// does not fit, a balloon longer than the phantom and an unknown level give errors that
/// name the parameter to change, not panics. Set-up: fold 11.5 mm (> the valve's LAT
/// semi-axis 10.98 mm), no fold at all (the 20 mm reference radius), an MPA of 30 mm
/// (the balloon reaches 34.05 mm), a level "aorta". Expected: the named paths in the text.
#[test]
fn bad_placements_give_errors_naming_the_parameter() {
    let message = |extra: &[&str]| match Model::from_problem(&coarse(extra)) {
        Ok(_) => panic!("{extra:?} was accepted"),
        Err(e) => e.to_string(),
    };
    let too_wide = message(&["balloon.start_radius=11.5"]);
    assert!(too_wide.contains("balloon.start_radius = 11.5"), "{too_wide}");
    assert!(too_wide.contains("21.96"), "names the narrow LAT: {too_wide}");
    let unfolded = message(&["balloon.start_radius=0"]);
    assert!(unfolded.contains("balloon.start_radius"), "{unfolded}");
    let short = message(&["site.rvot.mpa.distance=30"]);
    assert!(short.contains("site.rvot.mpa.distance"), "{short}");
    let bent = message(&["site.rvot.mpa.distance=55", "site.rvot.outflow.distance=45"]);
    assert!(
        bent.contains("outside the site's lumen") && bent.contains("bend"),
        "{bent}"
    );
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/rvot_balloon.toml");
    let level = Problem::load(&path, &common::sets(&["site.rvot.balloon_level=aorta"])).unwrap_err();
    assert!(level.to_string().contains("site.rvot.balloon_level"), "{level}");
}

/// Source: frictionless contact (λ ≥ 0), a rising P–V curve under volume control, and the
/// section observables (`observe::section`, `observe::widths`). Goal: a balloon inside
/// the curved phantom, inflated well into contact, behaves physically and converges.
/// Set-up: the contact tests' membrane cylinder (R = 10 mm, 60 mm long, 6 mm elements,
/// H = 0.05 mm; tests/common) with 16 around and its end rings held (ends "fixed": with
/// ends held only axially the balloon's rotation about its own axis is a zero-energy mode
/// of the frictionless problem, which a non-circular lumen then excites), placed at the
/// valve unfolded (10 mm < the valve's LAT semi-axis 10.98 mm), phantom 16 × 20 × 1,
/// 4.6 ml in 4 increments: the straight cylinder is in contact with the bent lumen by
/// 21.8 ml and ends with 0.73 N of contact force (measured). Its nodes on the AP and LAT
/// axes lie level with the lumen's vertex lines, where the parabolic lumen edges meet
/// with a kink, and the contact force flipped patch across the edges: before session 5
/// this case stalled past 21.76 ml (0.003 ml steps of 100–250 Newton iterations, ends held
/// axially, notes/rvot.md). Expected: every
/// contact force ≥ 0; contact at the end; pressure strictly rising; at most 100 Newton
/// iterations in all (39–76 measured; a stall takes thousands); the valve-level AP and LAT
/// growing; min ≤ AP, LAT ≤ max; the section's AP and LAT equal to the x and y extents of
/// the cylinder's ring at z = 0 (its nodes lie on the AP and LAT axes) within 1e-3: the
/// ring leaves the plane only by the bend's small asymmetry, and the section interpolates
/// along nearly axial edges.
#[test]
fn cylinder_pressed_on_the_valve_level_is_physical() {
    // The default lumen and both smoothed ones (site.contact.surface): 39, 76 and 43
    // Newton iterations measured (session 25; 47 and 43 on the smoothed in session 5).
    let surfaces = ["catmull_rom", "smooth", "hermite"];
    for surface in surfaces.map(|s| format!("site.contact.surface={s}")) {
        cylinder_in_phantom(&surface);
    }
}

/// The membrane cylinder placed at the valve level of a coarse phantom, filled 4.6 ml
/// from its reference volume in 4 increments; `extra` overrides on top.
fn cylinder_problem(surface: &str, extra: &[&str]) -> Problem {
    let mut items = common::CYLINDER_BALLOON.to_vec();
    items.push(surface);
    items.extend_from_slice(&[
        "balloon.start_radius=0",
        "balloon.ends=fixed",
        "balloon.n_around=16",
        "site.rvot.n_around=16",
        "site.rvot.n_along=20",
        "site.wall_layers=1",
        "site.contact.penetration_tol=1e-4",
        "solver.max_wall_s=120",
        "solver.newton_tol=1e-9",
        "solver.max_newton=40",
        "inflation.seat_pressure_mmhg=0",
        "inflation.increments=4",
        "output.vtk_every=0",
    ]);
    items.extend_from_slice(extra);
    let base = common::problem("rvot_balloon.toml", &common::sets(&items));
    let v_ref = Model::from_problem(&base).unwrap().v_ref / 1000.0;
    let mut problem = base;
    problem.inflation.v0_ml = v_ref;
    problem.inflation.v_end_ml = v_ref + 4.6;
    problem
}

/// Source: DESIGN.md's views (AP: extent along x, LAT: along y) and issue 7's per-view
/// localisation. Goal: the exact per-view sensitivities ∂d_AP/∂E and ∂d_LAT/∂E at the end
/// point, through contact with the elliptic valve section, equal central differences of
/// whole solves at E(1 ± 1e-2), and the two views differ (so the check can tell them
/// apart, which the round balloon cannot). A step of 1e-2: d moves by only ~3e-5 mm, and
/// the differences at 1e-3 and 1e-2 agree to 1e-4 on the smoothed lumen (at 3e-2 the LAT
/// one jumps by 3 %: the contact set changes). On the default Catmull–Rom lumen, which
/// holds no normals: measured (session 25), the exact AP derivative 3.0e-6 from the
/// difference, the LAT one 7e-7 (on the smoothed lumen, session 15: 4.3e-3 and 1.0e-3,
/// its held normals, which move more on this elliptic, bent lumen than on the round
/// tube). The bound, 3e-5 (10× the larger), fails the smoothed lumen's error, a swapped
/// view (a factor of 2 here) or a missing term.
#[test]
fn per_view_diameter_sensitivities_in_the_phantom_match_finite_differences() {
    let surface = "site.contact.surface=catmull_rom";
    let tight = "site.contact.penetration_tol=1e-10";
    let problem = cylinder_problem(surface, &[tight]);
    let (model, curve) = common::solve(&problem);
    let e = problem.site.as_ref().unwrap().wall.e;
    let h = 1e-2 * e;
    let end = |value: f64| {
        let set = format!("site.wall.E={value}");
        let (_, c) = common::solve(&cylinder_problem(surface, &[tight, &set]));
        let p = c.points.last().unwrap().clone();
        (p.diameter_ap_mm, p.diameter_lat_mm)
    };
    let s = sizing::inverse::curve_sensitivities(&problem, &model, &curve, &["site.wall.E".to_string()]).unwrap();
    let last = curve.points.len() - 1;
    let ((ap_p, lat_p), (ap_m, lat_m)) = (end(e + h), end(e - h));
    let fd = [(ap_p - ap_m) / (2.0 * h), (lat_p - lat_m) / (2.0 * h)];
    let exact = [s.params[0].diameter_ap_mm[last], s.params[0].diameter_lat_mm[last]];
    println!("d(AP, LAT)/dE exact {exact:?}, FD {fd:?}");
    for (x, f) in exact.iter().zip(&fd) {
        assert!((x / f - 1.0).abs() < 3e-5, "exact {x} vs FD {f}");
    }
    assert!(
        (exact[0] / exact[1] - 1.0).abs() > 1e-2,
        "the views coincide: {exact:?}"
    );
    let mean = s.params[0].diameter_mm[last];
    assert!((mean - 0.5 * (exact[0] + exact[1])).abs() < 1e-12 * mean.abs());
}

fn cylinder_in_phantom(surface: &str) {
    let problem = cylinder_problem(surface, &[]);
    let t = std::time::Instant::now();
    let model = Model::from_problem(&problem).unwrap();
    let curve = sizing::solve_implicit(
        &model,
        &sizing::solve::ImplicitSettings::from_problem(&problem),
        &mut |_| {},
    );
    println!("{:.1} s, {:?}", t.elapsed().as_secs_f64(), curve.failure);
    for p in &curve.points {
        println!(
            "{:.3} ml {:.3} mmHg AP {:.3} LAT {:.3} min {:.3} max {:.3} force {:.4} N, {} its",
            p.volume_ml,
            p.pressure_mmhg,
            p.diameter_ap_mm,
            p.diameter_lat_mm,
            p.diameter_min_mm,
            p.diameter_max_mm,
            p.contact.force_n,
            p.newton_iterations
        );
    }
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    assert!(curve.contact_forces.iter().flatten().all(|f| *f >= 0.0));
    assert!(
        curve.stats.newton_iterations <= 100,
        "{} Newton iterations",
        curve.stats.newton_iterations
    );
    let (first, last) = (&curve.points[0], curve.points.last().unwrap());
    assert!(last.contact.force_n > 0.0, "no contact at the end: {last:?}");
    for w in curve.points.windows(2) {
        assert!(w[1].pressure_mmhg > w[0].pressure_mmhg, "{:?}", w);
    }
    assert!(last.diameter_ap_mm > first.diameter_ap_mm && last.diameter_lat_mm > first.diameter_lat_mm);
    let ring: Vec<usize> = (0..model.wall.as_ref().unwrap().first_node)
        .filter(|&n| model.mesh.nodes[n][2].abs() < 1e-9)
        .collect();
    assert_eq!(ring.len(), 16, "the cylinder's ring at z = 0");
    for (p, x) in curve.points.iter().zip(&curve.states) {
        let eps = 1e-9;
        assert!(p.diameter_min_mm <= p.diameter_ap_mm.min(p.diameter_lat_mm) + eps);
        assert!(p.diameter_max_mm + eps >= p.diameter_ap_mm.max(p.diameter_lat_mm));
        let extent = |k: usize| {
            let (lo, hi) = ring.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &n| {
                (a.min(x[n][k]), b.max(x[n][k]))
            });
            hi - lo
        };
        let (ex, ey) = (extent(0), extent(1));
        assert!(
            (p.diameter_ap_mm / ex - 1.0).abs() < 1e-3,
            "AP {} vs ring {ex}",
            p.diameter_ap_mm
        );
        assert!(
            (p.diameter_lat_mm / ey - 1.0).abs() < 1e-3,
            "LAT {} vs ring {ey}",
            p.diameter_lat_mm
        );
    }
}

/// Source: `PhantomSpec::frame_at` (transport from the valve in ≤ 0.1 mm steps) against
/// the generator's own frames at its stations (16 steps per element). Goal: the placement
/// uses the frame the mesh was built on. Set-up: the problem's phantom (60 + 80 mm,
/// 64 × 50 rings). Expected: the same centre, tangent and AP axis at the outflow and MPA
/// stations within 1e-6 (mm and unit vectors): both are double-reflection transports with
/// errors of order h⁴ κ³ per unit length, ~1e-9 at these steps and curvatures ≤ 0.01/mm.
#[test]
fn frame_at_matches_the_generated_stations() {
    let r = coarse(&[]).site.unwrap().rvot.unwrap();
    let d = |s: &sizing::problem::RvotStation| sizing::mesh::solid::rvot::Diameters {
        ap: s.ap_diameter,
        lat: s.lat_diameter,
    };
    let spec = sizing::mesh::solid::rvot::PhantomSpec {
        outflow_length: r.outflow.distance,
        mpa_length: r.mpa.distance,
        outflow: d(&r.outflow),
        valve: sizing::mesh::solid::rvot::Diameters {
            ap: r.valve.ap_diameter,
            lat: r.valve.lat_diameter,
        },
        mpa: d(&r.mpa),
        outflow_bend_deg: r.outflow_bend_deg,
        mpa_bend_deg: r.mpa_bend_deg,
        mpa_bend_azimuth_deg: r.mpa_bend_azimuth_deg,
        thickness: 1.2,
        layers: 1,
        n_around: 64,
        n_along: 50,
    };
    let phantom = sizing::mesh::solid::rvot::phantom(&spec).unwrap();
    for name in ["outflow", "valve", "mpa"] {
        let st = phantom.station(name).unwrap();
        let f = spec.frame_at(spec.station_s(name).unwrap());
        for (a, b) in [(st.centre, f.centre), (st.tangent, f.tangent), (st.ap_axis, f.ap_axis)] {
            assert!(distance(a, b) < 1e-6, "{name}: {a:?} vs {b:?}");
        }
    }
}

/// Source: session 15's test-4 fits, where the seating at 1 mmHg failed at 5 of 17
/// moduli on this mesh (E = 0.5712 among them: 294 trial steps, stopped at |r| 1.2e-2 N
/// against a scale of 2.5e-2 N). Cause (session 16, decisions.md "A refused step's
/// re-assembly"): after a refused trial the state is re-assembled, and a slave that the
/// trial had moved to the neighbouring patch of the smoothed lumen stays there
/// (`STICKY_OVERSHOOT`), so the state's energy and residual change (|r| 2.4e-4 became
/// 1.3e-2); the next step was compared with the stale energy and refused although it took
/// |r| to 3.6e-6. Goal: the folded balloon seats at that modulus. Set-up: coarse phantom,
/// E = 0.5712 MPa, seat pressure 1 mmHg from the folded start, the file's solver settings.
/// Expected: the descent converges (`Ok`) within the file's newton_tol; the fold opens
/// (enclosed volume above the folded start's); the contact's largest penetration is within
/// the file's penetration_tol (the multiplier updates' stopping rule); the pressure stays
/// 1 mmHg (pressure control). Checked to fail without the fix: with the stale energy the
/// descent ends in `NoConvergence` here (session 16). ~1 min here.
#[test]
fn folded_balloon_seats_in_the_phantom_at_a_modulus_where_it_failed() {
    use sizing::solve::implicit::{state_from_positions, Newton};
    use sizing::solve::ImplicitSettings;
    let problem = coarse(&["site.wall.E=0.5712", "output.vtk_every=0"]);
    let model = Model::from_problem(&problem).unwrap();
    let settings = ImplicitSettings::from_problem(&problem);
    let p_seat = sizing::units::mmhg_to_mpa(settings.seat_pressure_mmhg);
    let mut newton = Newton::with_ordering(&model, settings.regularisation, settings.ordering);
    let mut state = state_from_positions(&model, &model.start, p_seat);
    let seated = newton.solve_at_pressure(&mut state, &settings);
    assert!(seated.is_ok(), "seating at 1 mmHg: {seated:?}");
    assert_eq!(state.pressure, p_seat);
    let volume = newton.assembled().volume;
    assert!(
        volume > model.v_start,
        "seated {volume:.1} mm³, folded start {:.1} mm³",
        model.v_start
    );
    let contact = newton.contact_summary().expect("the balloon touches the phantom");
    let tol = problem.site.as_ref().unwrap().contact.penetration_tol;
    assert!(contact.max_penetration_mm <= tol, "{contact:?}");
}

/// Source: study test 4 (the folded PTS-X405 in the RVOT phantom, 31.00 → 50.44 ml) and
/// notes/rvot.md, "Session 14". Goal: with `site.contact.sticking` the implicit solver
/// gets through the folded balloon in the phantom (on the smoothed lumen, frictionless,
/// it stalls in the last increment), and its curve meets the explicit solver's
/// (frictionless, damped) at equal enclosed volume. Set-up: the coarse mesh; implicit with
/// sticking 0.1 and the file's solver settings; explicit with the settings of
/// notes/rvot.md (10 MPa fill, 5 µs target step, wall damping 500 /s) and no sticking.
/// The explicit curve starts at the fold, the implicit one at the state seated at 1 mmHg,
/// so the comparison is at the explicit end's enclosed volume. Expected: the implicit run
/// converges; its pressure there is within 5 % of the explicit one. Why 5 %: measured
/// (session 14, smoothed lumen), sticking 0.05 / 0.1 / 0.3 gave 63.5 / 65.4 / 66.0 mmHg
/// against the explicit 63.29 (the frictionless curve is not pinned down by the fold's
/// flat valley, so the factor moves it by a few per cent), and the explicit damping put
/// test 3 1.3 % above the implicit curve. On the Catmull–Rom lumen (session 25): 65.19
/// against 63.15 mmHg, +3.2 %. ~5 min implicit and ~7 min explicit on this machine (both
/// tests: `cargo test --release --test rvot_balloon -- --ignored study_test_4`).
#[test]
#[ignore]
fn study_test_4_converges_implicitly_with_sticking_and_meets_the_explicit_curve() {
    implicit_meets_explicit_in_test_4(&["site.contact.sticking=0.1"], 0.05);
}

/// Source: study test 4 as the study ran it (frictionless contact) and notes/rvot.md,
/// "Session 25". Goal: on the default (Catmull–Rom) lumen the implicit solver gets
/// through the folded balloon in the phantom frictionless, and its curve meets the
/// explicit solver's, now the same model on both sides. Set-up: as the sticking test
/// above, without the sticking. Expected: the implicit run converges (633 Newton
/// iterations measured, 184 s; on the smoothed lumen it stalls at 48.01 ml); at the
/// explicit end's enclosed volume (39.05 ml) the two pressures agree within 3 %:
/// measured (session 25) implicit 62.02 mmHg against explicit 63.15, −1.8 % (with
/// sticking 0.1: +3.2 %). The explicit damping's bias on test 3 was 1.3 % above the
/// implicit curve, and the fold's flat valley lets the two paths (seated at 1 mmHg
/// against inflated from the fold) settle the fold differently by a little more; 3 %
/// covers both and fails the sticking curve.
#[test]
#[ignore]
fn study_test_4_converges_implicitly_frictionless_and_meets_the_explicit_curve() {
    implicit_meets_explicit_in_test_4(&[], 0.03);
}

/// Test 4 on the coarse mesh, implicit with `implicit_sets` against explicit (frictionless),
/// compared at the explicit end's enclosed volume within `tol` relative.
fn implicit_meets_explicit_in_test_4(implicit_sets: &[&str], tol: f64) {
    use sizing::solve::{run_explicit, ExplicitSettings, ImplicitSettings};
    let mut sets = implicit_sets.to_vec();
    sets.push("output.vtk_every=0");
    let implicit = coarse(&sets);
    let model = Model::from_problem(&implicit).unwrap();
    let curve = sizing::solve_implicit(&model, &ImplicitSettings::from_problem(&implicit), &mut |_| {});
    assert!(curve.failure.is_none(), "{:?}", curve.failure);
    let explicit = coarse(&[
        "explicit.fill_bulk_modulus=10",
        "explicit.target_dt=5e-6",
        "explicit.wall_damping=500",
        "output.vtk_every=0",
    ]);
    let explicit_model = Model::from_problem(&explicit).unwrap();
    let run = run_explicit(&explicit_model, &ExplicitSettings::from_problem(&explicit), &mut |_| {});
    assert!(run.curve.failure.is_none(), "{:?}", run.curve.failure);
    // Enclosed volume (ml) of each point: recorded volume − V0 + the first state's.
    let enclosed = |c: &sizing::Curve, m: &Model| {
        let first = c.first_enclosed_volume(m) / 1000.0;
        c.points
            .iter()
            .map(|p| (p.volume_ml - implicit.inflation.v0_ml + first, p.pressure_mmhg))
            .collect::<Vec<_>>()
    };
    let (imp, exp) = (enclosed(&curve, &model), enclosed(&run.curve, &explicit_model));
    let (v_end, p_explicit) = *exp.last().unwrap();
    let k = imp
        .windows(2)
        .position(|w| w[0].0 <= v_end && v_end <= w[1].0)
        .expect("volume inside the implicit curve");
    let ((v0, p0), (v1, p1)) = (imp[k], imp[k + 1]);
    let p_implicit = p0 + (p1 - p0) * (v_end - v0) / (v1 - v0);
    println!("at {v_end:.2} ml enclosed: implicit {p_implicit:.3} mmHg, explicit {p_explicit:.3} mmHg");
    assert!(
        (p_implicit / p_explicit - 1.0).abs() < tol,
        "at {v_end:.2} ml enclosed: implicit {p_implicit:.2} mmHg, explicit {p_explicit:.2} mmHg"
    );
}
