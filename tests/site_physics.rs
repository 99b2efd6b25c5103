//! Site physics (issue 7's site candidates) on the lumen-filled tube of study test 2.
//!
//! Source: issue 7; closed forms: Lamé's thick-walled cylinder in plane strain with a
//! Winkler foundation on its outer surface; uniaxial Hencky tension. Goals: each term is
//! the physics it claims, vanishes at its null, and rejects bad input by name.
//! Set-up: 20 mm × 60 mm × 1.2 mm tube, E = 0.55 MPa, ν = 0.45, ends held, 24 around,
//! 20 along, 2 through the wall (tests/tube.rs' mesh, ~0.5 s a curve).

mod common;
use common::solve as run;
use sizing::assembly::Assembler;
use sizing::problem::Problem;
use sizing::units::mmhg_to_mpa;
use sizing::{Curve, Model};

fn tube(extra: &[String]) -> Problem {
    let mut sets = common::sets(&["site.tube.n_around=24", "site.tube.n_along=20", "output.vtk_every=0"]);
    sets.extend(extra.iter().cloned());
    common::problem("tube_compliance.toml", &sets)
}

/// A curve to 0.1 % more lumen volume in one increment (strains ~5e-4: linear regime).
fn small_step(extra: &[String]) -> (Model, Curve) {
    let v0 = Model::from_problem(&tube(extra)).unwrap().v_ref / 1000.0;
    let mut sets = vec![
        format!("inflation.v0_ml={v0}"),
        format!("inflation.v_end_ml={}", v0 * 1.001),
        "inflation.increments=1".into(),
        "inflation.p_stop_mmhg=0".into(),
    ];
    sets.extend(extra.iter().cloned());
    run(&tube(&sets))
}

/// Inner radius change per pressure (mm/MPa) of a small step.
fn compliance(curve: &Curve) -> f64 {
    let end = curve.points.last().unwrap();
    0.5 * (end.diameter_mm - curve.points[0].diameter_mm) / mmhg_to_mpa(end.pressure_mmhg)
}

/// Lamé, plane strain, u = A r + B/r, σ_r = 2(λ+μ)A − 2μB/r²: σ_r(r_i) = −p and
/// σ_r(r_o) = −k u(r_o) (the foundation pushes back on the outer surface). u(r_i)/p.
fn lame_winkler(e: f64, nu: f64, ri: f64, ro: f64, k: f64) -> f64 {
    let (lam, mu) = (e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu)));
    let (a11, a12) = (2.0 * (lam + mu), -2.0 * mu / (ri * ri));
    let (a21, a22) = (2.0 * (lam + mu) + k * ro, -2.0 * mu / (ro * ro) + k / ro);
    let det = a11 * a22 - a12 * a21;
    let (a, b) = (-a22 / det, a21 / det); // p = 1
    a * ri + b / ri
}

#[test]
fn support_matches_a_thick_tube_on_a_winkler_foundation() {
    let (e, nu, ri, ro) = (0.55, 0.45, 10.0, 11.2);
    // k = 0 is Lamé's own formula (tests/tube.rs).
    let lame = ri * (1.0 + nu) / e * ((1.0 - 2.0 * nu) * ri * ri + ro * ro) / (ro * ro - ri * ri);
    assert!((lame_winkler(e, nu, ri, ro, 0.0) / lame - 1.0).abs() < 1e-12);
    // k of the order of the wall's own E h/R² = 0.0066 MPa/mm: the support carries about
    // half the pressure, so the test sees it at full strength.
    let k = 0.0066;
    let free = compliance(&small_step(&[]).1);
    let held = compliance(&small_step(&[format!("site.support.k={k}")]).1);
    let expected = lame_winkler(e, nu, ri, ro, k);
    eprintln!("u/p: k=0 {free:e} (Lamé {lame:e}), k={k} {held:e} (closed form {expected:e}) mm/MPa");
    // Absolute: the 24-gon and two elements through the wall, as tests/tube.rs (5 %).
    assert!(
        (held / expected - 1.0).abs() < 0.05,
        "u/p = {held:e}, closed form {expected:e}"
    );
    // Relative to k = 0 the mesh's own error mostly cancels: if the wall is x too soft
    // the ratio moves by about x k/(S + k) ≈ x/2; with x ≤ 3 % (tests/tube.rs) 2 % holds.
    let ratio = held / free;
    let expected_ratio = expected / lame_winkler(e, nu, ri, ro, 0.0);
    assert!(
        (ratio / expected_ratio - 1.0).abs() < 0.02,
        "compliance ratio {ratio:.4}, closed form {expected_ratio:.4}"
    );
    // Thin-tube check of the story's closed form 1/(E h/R² + k), h = 1.2, R = mid radius
    // ... as orders of magnitude only: it ignores the wall's thickness (12 % of R).
    let thin = 1.0 / (e * 1.2 / (10.6f64 * 10.6) / (1.0 - nu * nu) + k);
    assert!((held / thin - 1.0).abs() < 0.25, "{held} vs thin {thin}");
}

#[test]
fn stiffening_vanishes_at_zero_and_grows_with_strain() {
    let curve_at = |beta: f64| {
        run(&tube(&[
            format!("site.wall.stiffening={beta}"),
            "inflation.v_end_ml=30".into(),
            "inflation.p_stop_mmhg=0".into(),
            "inflation.increments=6".into(),
        ]))
        .1
    };
    let (zero, plain, stiff) = (
        curve_at(0.0),
        run(&tube(&[
            "inflation.v_end_ml=30".into(),
            "inflation.p_stop_mmhg=0".into(),
            "inflation.increments=6".into(),
        ]))
        .1,
        curve_at(2.0),
    );
    for (a, b) in zero.points.iter().zip(&plain.points) {
        assert_eq!(a.pressure_mmhg, b.pressure_mmhg, "β = 0 is the plain law exactly");
    }
    // W_s = β E (tr E²)² is quartic in the strain: its share of the pressure grows like
    // ε², so the relative increase must rise along the curve and stay tiny at the start.
    let rel: Vec<f64> = stiff
        .points
        .iter()
        .zip(&plain.points)
        .skip(1)
        .map(|(s, p)| s.pressure_mmhg / p.pressure_mmhg - 1.0)
        .collect();
    eprintln!("relative pressure increase at β = 2: {rel:?}");
    assert!(rel.windows(2).all(|w| w[1] > w[0]), "{rel:?}");
    assert!(rel[0] < 0.1 * rel[rel.len() - 1], "{rel:?}");
    assert!(rel[rel.len() - 1] > 0.02, "{rel:?}");
}

#[test]
fn a_wide_stiff_band_stiffens_its_middle_like_a_uniformly_stiffer_tube() {
    // Band of factor 1 over 24 mm at the section: the hoop ring at its centre is 12 mm
    // from the band's edges, beyond the bending decay length √(R h) ≈ 3.5 mm, where
    // s(z) > 0.99 (tanh edges of δ = 6 mm: s(±6 mm) = 0.97): its radial compliance is
    // the uniform 2E tube's, up to the edges' ~2 % and the mesh's common error.
    let band = compliance(&small_step(&common::sets(&["site.band.factor=1", "site.band.width_mm=24"])).1);
    let uniform2 = compliance(&small_step(&common::sets(&["site.wall.E=1.1"])).1);
    let uniform = compliance(&small_step(&[]).1);
    eprintln!("u/p: band {band:e}, uniform 2E {uniform2:e}, uniform E {uniform:e} mm/MPa");
    assert!((band / uniform2 - 1.0).abs() < 0.05, "band {band:e}, 2E {uniform2:e}");
    assert!(band < 0.7 * uniform, "band {band:e}, E {uniform:e}");
    // A band far from the section (its centre 20 mm away, edges 8 mm from it) leaves the
    // section's compliance within a few per cent.
    let far = compliance(
        &small_step(&common::sets(&[
            "site.band.factor=1",
            "site.band.z_mm=20",
            "site.band.width_mm=12",
        ]))
        .1,
    );
    eprintln!("far band {far:e}");
    assert!((far / uniform - 1.0).abs() < 0.05, "far band {far:e}, E {uniform:e}");
    // Factor 0 is the uniform model (no per-element laws at all).
    let m = Model::from_problem(&tube(&common::sets(&["site.band.z_mm=5"]))).unwrap();
    assert!(m.wall.unwrap().element_materials.is_empty());
}

#[test]
fn prestretched_tube_is_in_equilibrium_and_pulls_its_ends_with_the_uniaxial_force() {
    let lambda: f64 = 1.1;
    let problem = tube(&[format!("site.prestretch={lambda}")]);
    let model = Model::from_problem(&problem).unwrap();
    let mut asm = Assembler::new(&model);
    asm.set_relax_modes(true);
    let mut out = asm.new_output();
    let x = model.start.clone();
    asm.assemble(&model, &x, 0.0, &mut out).unwrap();
    // The meshed state is a homogeneous uniaxial state: no out-of-balance free force.
    let g_max = out.grad_energy.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    let (e, nu) = (0.55, 0.45);
    let gt = lambda.powf(-nu);
    let j = lambda * gt * gt;
    let stress = e * lambda.ln() / j; // Cauchy σ_zz of uniaxial Hencky tension
    let node_force = stress * 1.2 * 2.5; // σ × a nodal area of the wall's section scale
    assert!(
        g_max < 1e-9 * node_force,
        "residual {g_max:e} N against {node_force:e} N"
    );
    // Axial force: dΠ/dL under a uniform axial stretch of the whole tube (ends included);
    // first order in δ, lateral stresses are zero so only σ_zz works.
    let energy_at = |d: f64, asm: &mut Assembler| {
        let xd: Vec<[f64; 3]> = x.iter().map(|p| [p[0], p[1], p[2] * (1.0 + d)]).collect();
        let mut o = asm.new_output();
        asm.assemble(&model, &xd, 0.0, &mut o).unwrap();
        o.energy
    };
    let d = 1e-6;
    let length = 60.0;
    let force = (energy_at(d, &mut asm) - energy_at(-d, &mut asm)) / (2.0 * d * length);
    // Section of the meshed 24-gon annulus: ½ n sin(2π/n) (r_o² − r_i²).
    let n = 24.0;
    let area = 0.5 * n * (2.0 * std::f64::consts::PI / n).sin() * (11.2f64.powi(2) - 100.0);
    let expected = stress * area;
    eprintln!("axial force {force} N, uniaxial {expected} N; max residual {g_max:e}");
    assert!(
        (force / expected - 1.0).abs() < 1e-6,
        "N = {force} N, uniaxial {expected} N"
    );
    // λ = 1 is the plain model.
    let plain = Model::from_problem(&tube(&["site.prestretch=1".into()])).unwrap();
    assert!(plain.wall.unwrap().element_materials.is_empty());
}

#[test]
fn bad_site_terms_name_their_field() {
    let err_of = |set: &str| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
        match Problem::load(&path, &[set.to_string()]) {
            Err(e) => e.to_string(),
            Ok(p) => Model::from_problem(&p).err().map(|e| e.to_string()).unwrap_or_default(),
        }
    };
    for (set, field) in [
        ("site.support.k=-0.01", "site.support.k"),
        ("site.wall.stiffening=-1", "site.wall.stiffening"),
        ("site.band.factor=-1", "site.band.factor"),
        ("site.band.width_mm=0", "site.band.width_mm"),
        ("site.prestretch=0", "site.prestretch"),
        ("site.support.kk=1", "site.support.k"),
    ] {
        let err = err_of(set);
        assert!(err.contains(field), "{set}: {err}");
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
    let p = Problem::load(&path, &["site.band.factor=0.5".into(), "site.band.z_mm=45".into()]).unwrap();
    let err = Model::from_problem(&p).unwrap_err().to_string();
    assert!(err.contains("site.band.z_mm") && err.contains("outside"), "{err}");
}
