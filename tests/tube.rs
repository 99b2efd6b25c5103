//! The site's wall under volume-controlled filling of its lumen (study test 2 set-up).
//!
//! Source: Lamé's thick-walled cylinder in plane strain. Goal: the hex8 wall, the lumen
//! cavity closed by caps and the volume-controlled solver together give the right small-
//! strain compliance, and the three wall laws agree at small strain but not at large.
//! Set-up: 20 mm × 60 mm × 1.2 mm tube, E = 0.55 MPa, ν = 0.45, ends held; 24 around,
//! 20 along, 2 through the wall. Expected: at mid-length (30 mm from the held ends, far
//! beyond the bending decay length √(R t) ≈ 3.5 mm) the inner radius change follows
//!   u(r_i) = p r_i (1+ν)/E · ((1−2ν) r_i² + r_o²)/(r_o² − r_i²)
//! to a few per cent (the 24-gon and two elements through the wall).

mod common;
use common::solve as run;
use sizing::problem::Problem;
use sizing::units::mmhg_to_mpa;
use sizing::Model;

fn tube(extra: &[&str]) -> Problem {
    let mut sets = common::sets(&["site.tube.n_around=24", "site.tube.n_along=20", "output.vtk_every=0"]);
    sets.extend(common::sets(extra));
    common::problem("tube_compliance.toml", &sets)
}

#[test]
fn small_pressure_mid_section_follows_lame() {
    // 0.1 % more lumen volume: strains of 5e-4, linear regime.
    let base = tube(&[]);
    let v0 = Model::from_problem(&base).unwrap().v_ref / 1000.0;
    let problem = tube(&[
        &format!("inflation.v0_ml={v0}"),
        &format!("inflation.v_end_ml={}", v0 * 1.001),
        "inflation.increments=1",
        "inflation.p_stop_mmhg=0",
    ]);
    let (_, curve) = run(&problem);
    let end = curve.points.last().unwrap();
    let p = mmhg_to_mpa(end.pressure_mmhg);
    let (e, nu, ri, ro) = (0.55, 0.45, 10.0, 11.2);
    let u = p * ri * (1.0 + nu) / e * ((1.0 - 2.0 * nu) * ri * ri + ro * ro) / (ro * ro - ri * ri);
    // The section's diameter on a 24-gon with nodes at 0° and 90° is 2 r at the nodes.
    let du = 0.5 * (end.diameter_mm - curve.points[0].diameter_mm);
    assert!(
        (du / u - 1.0).abs() < 0.05,
        "u = {du:e} mm, Lamé {u:e} mm at p = {p:e} MPa"
    );
}

#[test]
fn wall_laws_agree_at_small_strain_and_differ_at_large() {
    let end = |law: &str, v_end: f64| {
        let (_, c) = run(&tube(&[
            &format!("site.wall.law={law}"),
            &format!("inflation.v_end_ml={v_end}"),
            "inflation.p_stop_mmhg=0",
            "inflation.increments=4",
        ]));
        c.points.last().unwrap().pressure_mmhg
    };
    let small: Vec<f64> = ["hencky", "svk", "neo_hookean"]
        .iter()
        .map(|l| end(l, 18.856))
        .collect();
    // 0.3 % more volume, strain 1.5e-3: the laws differ only at second order in strain.
    for p in &small[1..] {
        assert!((p / small[0] - 1.0).abs() < 1e-2, "{small:?}");
    }
    let large: Vec<f64> = ["hencky", "svk", "neo_hookean"].iter().map(|l| end(l, 26.0)).collect();
    // Hoop strain ≈ 18 %: SVK stiffens (its nominal stress grows like λ(λ²−1)/2), Hencky softens.
    assert!(large[1] > 1.2 * large[0], "{large:?}");
}

#[test]
fn balloon_outside_the_lumen_is_a_clear_error() {
    // The 40 mm balloon unfolded in the 20 mm tube: its nodes start inside the wall.
    let err = Model::from_problem(&tube(&["inflation.cavity=balloon"])).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("outside the site's lumen") && text.contains("balloon.start_radius"),
        "{text}"
    );
    // Folded onto 9.5 mm it fits the 10 mm lumen (faceted at 48 around: 9.98 mm).
    let model = Model::from_problem(&tube(&["inflation.cavity=balloon", "balloon.start_radius=9.5"])).unwrap();
    assert!(model.wall_contact.is_some() && model.stabiliser.is_some());
}

/// A site read from a Gmsh file (the generated tube written with groups "held" and
/// "lumen") gives the same curve as the generated tube: same nodes, elements, supports
/// and cavity, so equal to rounding of the cap apex (centroid vs. axis point).
#[test]
fn gmsh_site_gives_the_same_curve_as_the_generated_tube() {
    use sizing::mesh::solid::msh_write::write_msh;
    use sizing::mesh::solid::{boundary_faces, tube as make_tube, TubeSpec};
    let spec = TubeSpec {
        inner_diameter: 20.0,
        thickness: 1.2,
        length: 60.0,
        n_radial: 2,
        n_around: 24,
        n_along: 20,
        z_center: 0.0,
    };
    let mesh = make_tube(&spec).unwrap();
    let ends: Vec<[usize; 4]> = boundary_faces(&mesh)
        .unwrap()
        .iter()
        .map(|b| b.nodes)
        .filter(|f| f.iter().all(|&n| (mesh.nodes[n][2].abs() - 30.0).abs() < 1e-9))
        .collect();
    let bytes = write_msh(
        &mesh,
        "wall",
        &[("lumen", &mesh.face_sets["inner"]), ("held", &ends)],
        false,
        &|i| i as u64 + 1,
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tube.msh");
    std::fs::write(&file, bytes).unwrap();
    let sets = [
        "inflation.v_end_ml=22",
        "inflation.p_stop_mmhg=0",
        "inflation.increments=3",
    ];
    let generated = tube(&sets);
    let mut imported = generated.clone();
    imported.site.as_mut().unwrap().mesh_file = file.display().to_string();
    let (_, a) = run(&generated);
    let (_, b) = run(&imported);
    for (p, q) in a.points.iter().zip(&b.points) {
        // Both solves stop at 1e-9 relative residual.
        assert!(
            (p.pressure_mmhg - q.pressure_mmhg).abs() <= 1e-6 * p.pressure_mmhg.max(1.0),
            "{p:?} {q:?}"
        );
        assert!((p.diameter_mm - q.diameter_mm).abs() < 1e-6);
    }
    // A file without the groups is a clear error.
    let bare = write_msh(&mesh, "wall", &[], false, &|i| i as u64 + 1);
    std::fs::write(&file, bare).unwrap();
    let err = Model::from_problem(&imported).unwrap_err().to_string();
    assert!(err.contains("held") && err.contains("lumen"), "{err}");
}

/// Source: as the test below, for the descent at fixed pressure (the seating's, the
/// unfolding's and the pressure-driven increments' solver), which with
/// `solver.factor_reuse` takes its step by MINRES on the last factor first (session 16).
/// Goal: the reused steps change the path, not the equilibrium. Set-up: the coarse tube
/// (lumen filled) held at 60 mmHg from its unloaded state, reuse on and off. Expected:
/// some steps are reused; the lumen volumes agree to 1e-8 relative: both stop at force
/// residuals below newton_tol = 1e-9 of the internal force, and the tube at 60 mmHg is
/// stiff against volume (ΔV/V of order 0.1 for the whole load), so the volume's
/// difference is of that order times 1e-9 relative, 1e-8 with a margin for rounding.
#[test]
fn factor_reuse_gives_the_same_state_at_fixed_pressure() {
    use sizing::solve::implicit::{state_from_positions, Newton};
    use sizing::solve::ImplicitSettings;
    let problem = tube(&[]);
    let model = Model::from_problem(&problem).unwrap();
    let settings = ImplicitSettings::from_problem(&problem);
    let p = sizing::units::mmhg_to_mpa(60.0);
    let solve = |reuse: bool| {
        let mut newton = Newton::with_ordering(&model, settings.regularisation, settings.ordering);
        newton.set_factor_reuse(reuse);
        let mut state = state_from_positions(&model, &model.start, p);
        let result = newton.solve_at_pressure(&mut state, &settings);
        assert!(result.is_ok(), "reuse {reuse}: {result:?}");
        (newton.assembled().volume, newton.stats.reused_directions)
    };
    let ((v_on, reused_on), (v_off, reused_off)) = (solve(true), solve(false));
    eprintln!("reused {reused_on}; {v_on} vs {v_off} mm³");
    assert!(reused_on > 0, "no step was reused");
    assert_eq!(reused_off, 0);
    assert!((v_on / v_off - 1.0).abs() < 1e-8, "{v_on} vs {v_off} mm³");
    assert!(
        v_on > model.v_start,
        "the lumen did not fill: {v_on} vs {}",
        model.v_start
    );
}

/// Source: inexact Newton (Dembo, Eisenstat & Steihaug 1982): directions solved to a
/// relative residual η ≤ ρ (the iterate's relative force residual) converge to the same
/// equilibrium. Goal: `solver.factor_reuse` (MINRES on the last factor) changes how the
/// directions are solved, not the curve. Set-up: the coarse tube filled to 26 ml in 4
/// increments, reuse on and off. Expected: some directions are reused (the path is
/// exercised) and every point's pressure agrees to 1e-7 relative: both runs stop at
/// force residuals below newton_tol = 1e-9 of the internal force, which bounds the
/// pressure's difference at that order times the condition of the bordered system.
#[test]
fn factor_reuse_gives_the_same_curve() {
    let curve = |reuse: &str| {
        run(&tube(&[
            &format!("solver.factor_reuse={reuse}"),
            "inflation.v_end_ml=26.0",
            "inflation.p_stop_mmhg=0",
            "inflation.increments=4",
        ]))
        .1
    };
    let (on, off) = (curve("true"), curve("false"));
    assert!(on.stats.reused_directions > 0, "{:?}", on.stats);
    assert_eq!(off.stats.reused_directions, 0);
    assert_eq!(on.points.len(), off.points.len());
    for (a, b) in on.points.iter().zip(&off.points) {
        assert!(
            (a.pressure_mmhg - b.pressure_mmhg).abs() <= 1e-7 * b.pressure_mmhg.abs().max(1.0),
            "{} vs {} mmHg at {} ml",
            a.pressure_mmhg,
            b.pressure_mmhg,
            b.volume_ml
        );
    }
}

/// Source: the clamped edge of a long thin cylindrical shell under internal pressure
/// (Timoshenko & Woinowsky-Krieger, *Theory of plates and shells*, the long cylindrical
/// shell with a built-in edge): the radial
/// displacement rises from the held end as
///   w(x)/w∞ = 1 − e^(−βx) (cos βx + sin βx),   β⁴ = 3 (1 − ν²) / (R² t²),
/// R the mid-surface radius. Goal: a diameter section moved along the axis
/// (`observation.section_offset_mm`) reads the tube where it is, on both sides alike.
/// Set-up: the Lamé tube at 0.1 % more volume, 40 elements along (1.5 mm), sections at
/// the centre and 4.5 mm from either held end (offsets ±25.5 mm), the right one as the
/// moved main section, the others as further sections of the same solve.
/// Expected: the two off-centre sections equal (the mesh is mirror-symmetric: only the
/// solver's rounding, ≪ 1e-6 of the change), and their change over the centre's the
/// closed form's 0.791 within 5 %: which radius the thin-shell β takes is open by
/// t/R = 0.11 (inner 10 to outer 11.2 mm, β ∝ R^(−1/2): ±6 %), and at βx = 1.57 the
/// ratio moves by 2 e^(−βx) sin(βx) · βx δβ/β ≈ 0.04 for that, 5 % of 0.79; 1.5 mm
/// elements resolve the decay length 1/β ≈ 2.9 mm well within it (measured: 0.800).
#[test]
fn a_section_near_a_held_end_reads_the_clamped_shell_edge() {
    let base = tube(&[]);
    let v0 = Model::from_problem(&base).unwrap().v_ref / 1000.0;
    // One solve read three ways (a section does not enter the solve): the main section
    // moved to the right end, further sections at the left end and the centre.
    let problem = tube(&[
        "site.tube.n_along=40",
        &format!("inflation.v0_ml={v0}"),
        &format!("inflation.v_end_ml={}", v0 * 1.001),
        "inflation.increments=1",
        "inflation.p_stop_mmhg=0",
        "observation.section_offset_mm=25.5",
        "observation.extra_sections_mm=[-25.5, 0]",
    ]);
    let (_, curve) = run(&problem);
    let (first, last) = (&curve.points[0], curve.points.last().unwrap());
    let right = last.diameter_mm - first.diameter_mm;
    let extra_change = |k: usize| last.extra_sections[k].mean_mm() - first.extra_sections[k].mean_mm();
    let (left, centre) = (extra_change(0), extra_change(1));
    assert!(
        (left - right).abs() < 1e-6 * centre.abs(),
        "mirror sections differ: {left:e} against {right:e} mm (centre {centre:e} mm)"
    );
    let (nu, r, t, x) = (0.45f64, 10.6f64, 1.2f64, 4.5f64);
    let beta = (3.0 * (1.0 - nu * nu) / (r * r * t * t)).powf(0.25);
    let shell = 1.0 - (-beta * x).exp() * ((beta * x).cos() + (beta * x).sin());
    let ratio = right / centre;
    assert!(
        (ratio / shell - 1.0).abs() < 0.05,
        "w(4.5 mm)/w∞ = {ratio:.4}, clamped shell {shell:.4}"
    );
}

#[test]
fn a_section_outside_the_cavity_is_refused_with_its_path() {
    let problem = tube(&["observation.section_offset_mm=40"]);
    let err = Model::from_problem(&problem).expect_err("a section 40 mm off a 60 mm tube's centre");
    let text = err.to_string();
    assert!(
        text.contains("observation.section_offset_mm") && text.contains("misses"),
        "{text}"
    );
}
