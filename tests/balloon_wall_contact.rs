//! Balloon–wall contact: node-to-surface augmented Lagrangian against a hex8 tube.
//!
//! Set-up shared by the tests: a membrane cylinder (R = 10 mm, 60 mm long, 24 around,
//! ends held axially only, H = 0.05 mm, PTS-X405 law) inside a hex8 tube of 21 mm inner
//! diameter, 1.2 mm wall, 70 mm long, 48 around so that every balloon node faces a lumen
//! vertex (radial contact by symmetry), E = 0.55 MPa (the study's material). Gaps are
//! measured to the Catmull–Rom lumen (`site.contact.surface = "catmull_rom"`, the
//! default since session 25) unless a test says otherwise.

mod common;
use sizing::assembly::Assembler;
use sizing::problem::Problem;
use sizing::units::mmhg_to_mpa;
use sizing::Model;

fn cylinder_in_tube(extra: &[&str]) -> Problem {
    common::cylinder_in_tube(extra)
}

/// The cylinder in the tube at the defaults, solved once for the tests that share it.
fn base_solve() -> &'static (Model, sizing::Curve) {
    static BASE: std::sync::OnceLock<(Model, sizing::Curve)> = std::sync::OnceLock::new();
    BASE.get_or_init(|| common::solve(&cylinder_in_tube(&[])))
}

/// Source: the contact conditions g ≥ 0, λ ≥ 0, λg = 0 that the multiplier updates
/// enforce. Goal: at the converged end point every multiplier is non-negative, every
/// closed node sits within the penetration tolerance (1e-6 mm) and every node with a gap
/// larger than that carries no force; the middle ring, pressed on the wall, carries less
/// than the pressure's share p ∂V/∂ρ (the taut membrane carries the rest).
/// Not asserted (measured, unexplained): the per-node identity λ = (p − p_free(ρ/R)) ∂V/∂ρ
/// of a uniform prism is off by 10 % here (0.0202 vs 0.0225 N at the middle ring);
/// p − p_free is 2 % of p, so a 0.2 % error in the closed-form membrane share (e.g. an axial
/// stretch not exactly 1 in the middle) would explain it, but that is not checked.
#[test]
fn contact_multipliers_are_nonnegative_and_complementary() {
    let (model, curve) = base_solve();
    let end = curve.points.last().unwrap();
    let x = curve.states.last().unwrap();
    let contact = model.wall_contact.as_ref().unwrap();
    let forces = curve.contact_forces.last().unwrap();
    assert!(end.contact.closed_nodes > 0, "no contact: {end:?}");
    assert!(end.contact.max_penetration_mm <= 1e-6, "{:?}", end.contact);
    assert!(forces.iter().all(|f| *f >= 0.0));
    let total: f64 = forces.iter().sum();
    assert!((total / end.contact.force_n - 1.0).abs() < 1e-12);
    let p = mmhg_to_mpa(end.pressure_mmhg);
    let mut assembler = Assembler::new(model);
    let mut out = assembler.new_output();
    assembler.assemble(model, x, p, &mut out).unwrap();
    for (k, &s) in contact.slaves.iter().enumerate() {
        if x[s][2].abs() > 1.0 {
            continue;
        }
        let rho = x[s][0].hypot(x[s][1]);
        let e_r = [x[s][0] / rho, x[s][1] / rho, 0.0];
        let share: f64 = (0..3)
            .map(|c| model.dofs.equation[3 * s + c].map_or(0.0, |i| p * out.grad_volume[i] * e_r[c]))
            .sum();
        assert!(
            forces[k] > 0.0 && forces[k] < share,
            "node {s}: {} N of {share} N",
            forces[k]
        );
    }
}

/// Source: augmented Lagrangian contact converges to the constrained solution, whatever
/// the penalty. Goal: pressure and diameter at the end do not depend on the penalty (10
/// and 100 N/mm) nor on the regularisation (1e-8 and 1e-6). Expected: equal to the
/// penetration tolerance's effect, δp/p ≈ (dp/dV) A_contact δg / p < 1e-4 with δg = 1e-6 mm.
/// (On the faceted lumen the 100 N/mm run stalls at 21.18 ml: notes/status.md.)
#[test]
fn pressure_does_not_depend_on_penalty_or_regularisation() {
    let end_of = |curve: &sizing::Curve| {
        let end = curve.points.last().unwrap();
        (end.pressure_mmhg, end.diameter_mm)
    };
    // The base run has the defaults: penalty 10 N/mm, regularisation 1e-8.
    let mut runs = vec![end_of(&base_solve().1)];
    for sets in [["site.contact.penalty=100"], ["solver.regularisation=1e-6"]] {
        runs.push(end_of(&common::solve(&cylinder_in_tube(&sets)).1));
    }
    for (p, d) in &runs[1..] {
        assert!((p / runs[0].0 - 1.0).abs() < 1e-4, "{runs:?}");
        assert!((d / runs[0].1 - 1.0).abs() < 1e-6, "{runs:?}");
    }
}

/// Source: the Hessian of the assembled energy is the derivative of its gradient. Goal:
/// the contact tangent k∇g∇gᵀ − λ∇²g over slave and face nodes, with the wall and
/// membrane parts, matches central differences. Set-up: the balloon pushed radially to
/// 10.6 mm (0.1 mm into the lumen's vertices), multipliers λ̂ = 0.02 N. Expected: the
/// directional derivative to 1e-6 relative (central differences at h = 1e-6 mm have
/// O(h²) truncation ~1e-12 and rounding ~1e-16/h ~ 1e-10 of the forces), on the smoothed
/// on the faceted lumen, and on the B-spline and Catmull–Rom lumens (whose patches couple
/// 16 lumen nodes, which the pattern must hold: no entry dropped).
#[test]
fn contact_tangent_matches_finite_differences() {
    for surface in [
        "site.contact.surface=smooth",
        "site.contact.surface=faceted",
        "site.contact.surface=spline",
        "site.contact.surface=catmull_rom",
    ] {
        check_contact_tangent(surface);
    }
}

fn check_contact_tangent(surface: &str) {
    let problem = cylinder_in_tube(&[surface]);
    let model = Model::from_problem(&problem).unwrap();
    let contact = model.wall_contact.as_ref().unwrap();
    let mut x = model.start.clone();
    for &s in &contact.slaves {
        let r = x[s][0].hypot(x[s][1]);
        // Shifted off the lumen's rings and twisted: a slave exactly level with a lumen
        // ring projects onto a face corner that lies on a straight edge, where the
        // corner formula holds from one side only (the tangent jumps there; see
        // notes/decisions.md), which a central difference straddles.
        let scale = 10.6 / r;
        x[s] = [
            x[s][0] * scale + 0.05 * x[s][2].sin(),
            x[s][1] * scale,
            x[s][2] * 1.001 + 0.37,
        ];
    }
    let mut assembler = Assembler::new(&model);
    if let Some(term) = &mut assembler.contact {
        term.multipliers.iter_mut().for_each(|l| *l = 0.02);
    }
    let mut out = assembler.new_output();
    assembler.assemble(&model, &x, 0.0, &mut out).unwrap();
    let closed = assembler
        .contact
        .as_ref()
        .unwrap()
        .forces()
        .iter()
        .filter(|f| **f > 0.0)
        .count();
    assert!(closed > 20, "only {closed} slaves closed");
    let n = model.dofs.n_free;
    let direction: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5).collect();
    let mut product = vec![0.0; n];
    assembler.pattern().symmetric_mul(&out.matrix, &direction, &mut product);
    let h = 1e-6;
    let shifted = |sign: f64, assembler: &mut Assembler| {
        let mut y = x.clone();
        for (dof, eq) in model.dofs.equation.iter().enumerate() {
            if let Some(i) = eq {
                y[dof / 3][dof % 3] += sign * h * direction[*i];
            }
        }
        let mut o = assembler.new_output();
        assembler.assemble(&model, &y, 0.0, &mut o).unwrap();
        o.grad_energy
    };
    let plus = shifted(1.0, &mut assembler);
    let minus = shifted(-1.0, &mut assembler);
    let fd: Vec<f64> = plus.iter().zip(&minus).map(|(a, b)| (a - b) / (2.0 * h)).collect();
    let err = fd
        .iter()
        .zip(&product)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let size = product.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(err < 1e-6 * size, "{surface}: tangent error {err:e} of {size:e}");
    assert_eq!(assembler.contact.as_ref().unwrap().pattern_misses, 0);
}

/// Source: issue 4 (sensitivities with the active contact gaps as equality rows). Goal:
/// ∂p/∂E and ∂d/∂E of the wall at the end point, from the factored tangent with the
/// closed set held, against central differences of converged solves at E(1 ± 1e-3).
/// Expected: agreement to 5e-4 relative. Truncation (1e-3)² ~ 1e-6, the solves'
/// residual 1e-9 × p over the 0.01 mmHg that the step changes p ~ 1e-4 × 1e-3, the
/// stiffened penalty's k_wall/(1e4 k) ~ 1e-7 — and the smoothed lumen's normals, which
/// the solves retake at their end state (the surface moves with the wall) while the
/// tangent holds them fixed: measured, ∂p/∂E is 1.4e-4 low here, whereas on the faceted
/// lumen (no normals) it agrees to better than 1e-4 (session 3, notes/status.md). The penetration tolerance is 1e-10 mm
/// here: a leftover gap δg moves p by (dp/dV) A δg ≈ 0.2 mmHg/mm³ × 3770 mm² × δg, which
/// at the default 1e-6 mm could be up to 7 % of the difference (a bound: the actual
/// penetrations were far below the tolerance, and the finite difference did not change). No contact is weakly active
/// (all 312 nodes press on the wall). On the smoothed lumen, the one with held normals
/// (the default Catmull–Rom lumen is checked to 5e-5 below).
#[test]
fn wall_modulus_sensitivity_in_contact_matches_finite_differences() {
    const TIGHT: &str = "site.contact.penetration_tol=1e-10";
    const SMOOTH: &str = "site.contact.surface=smooth";
    let e = 0.55;
    let h = 1e-3 * e;
    let end = |value: f64| {
        let set = format!("site.wall.E={value}");
        let (_, curve) = common::solve(&cylinder_in_tube(&[&set, TIGHT, SMOOTH]));
        let p = curve.points.last().unwrap();
        (p.pressure_mmhg, p.diameter_mm)
    };
    let problem = cylinder_in_tube(&[TIGHT, SMOOTH]);
    let (model, curve) = common::solve(&problem);
    let s = sizing::inverse::sensitivity::curve_sensitivities(&problem, &model, &curve, &["site.wall.E".to_string()])
        .unwrap();
    let last = curve.points.len() - 1;
    assert_eq!(s.weakly_active[last], 0);
    let ((pp, dp), (pm, dm)) = (end(e + h), end(e - h));
    let fd_p = (pp - pm) / (2.0 * h);
    let fd_d = (dp - dm) / (2.0 * h);
    let (an_p, an_d) = (s.params[0].pressure_mmhg[last], s.params[0].diameter_mm[last]);
    assert!((an_p / fd_p - 1.0).abs() < 5e-4, "dp/dE {an_p} vs FD {fd_p}");
    assert!((an_d / fd_d - 1.0).abs() < 5e-4, "dd/dE {an_d} vs FD {fd_d}");
}

/// Source: issue 7 (site candidates with the balloon inside the site). Goal: the exact
/// end-point sensitivities of p and d to the site candidates' paths, through contact,
/// against differences of converged solves: `site.support.k` and `site.wall.stiffening`
/// at their null (0, the lower end of their range: second-order forward differences),
/// `site.band.factor` at 0 and `site.prestretch` at 1 (central). Set-up: the shared
/// cylinder in the tube with the penetration tolerance of the E check above, on the
/// default (Catmull–Rom) lumen, which holds no normals. Expected: 5e-5 of the end point's
/// sensitivity scale, the bound of the spline-lumen check below: measured (session 25)
/// at most 1.3e-5 (∂d/∂k), the others 3e-7 to 9e-6; truncation O(h²) of the steps below
/// is ~1e-6 and the solves' residuals below that. On the smoothed lumen (session 24) the
/// held normals cost 1.4e-4 and the pre-stretch 1.0e-3, which this bound fails.
/// The scale is the larger of |∂p/∂θ| relative to p and |∂d/∂θ| relative to d, so that
/// a signal the path barely moves (the band's diameter) is not held to its own size.
#[test]
fn site_candidate_sensitivities_in_contact_match_finite_differences() {
    const TIGHT: &str = "site.contact.penetration_tol=1e-10";
    let base = cylinder_in_tube(&[TIGHT]);
    let (model, curve) = common::solve(&base);
    let end = |curve: &sizing::Curve| {
        let p = curve.points.last().unwrap();
        (p.pressure_mmhg, p.diameter_mm)
    };
    let (p0, d0) = end(&curve);
    let at = |path: &str, value: f64| end(&common::solve(&cylinder_in_tube(&[TIGHT, &format!("{path}={value}")])).1);
    // (path, value at the base, step, forward): steps ~1e-3 of the scale over which p bends
    // in each path (k against the wall's E h/R² ≈ 0.006 MPa/mm; β, a and λ − 1 against 1).
    let cases = [
        ("site.support.k", 0.0, 1e-5, true, 5e-5),
        ("site.wall.stiffening", 0.0, 1e-3, true, 5e-5),
        ("site.band.factor", 0.0, 1e-3, false, 5e-5),
        ("site.prestretch", 1.0, 1e-4, false, 5e-5),
    ];
    let paths: Vec<String> = cases.iter().map(|c| c.0.to_string()).collect();
    let s = sizing::inverse::sensitivity::curve_sensitivities(&base, &model, &curve, &paths).unwrap();
    let last = curve.points.len() - 1;
    assert_eq!(s.weakly_active[last], 0);
    for (k, &(path, value, h, forward, tol)) in cases.iter().enumerate() {
        let (fd_p, fd_d) = if forward {
            let ((p1, d1), (p2, d2)) = (at(path, value + h), at(path, value + 2.0 * h));
            (
                (-3.0 * p0 + 4.0 * p1 - p2) / (2.0 * h),
                (-3.0 * d0 + 4.0 * d1 - d2) / (2.0 * h),
            )
        } else {
            let ((pp, dp), (pm, dm)) = (at(path, value + h), at(path, value - h));
            ((pp - pm) / (2.0 * h), (dp - dm) / (2.0 * h))
        };
        let (an_p, an_d) = (s.params[k].pressure_mmhg[last], s.params[k].diameter_mm[last]);
        let scale = (an_p / p0).abs().max((an_d / d0).abs());
        eprintln!("{path}: dp exact {an_p:e} FD {fd_p:e}; dd exact {an_d:e} FD {fd_d:e}");
        assert!(scale > 0.0, "{path}: no effect at all");
        assert!(
            ((an_p - fd_p) / p0).abs() < tol * scale,
            "dp/d{path} {an_p} vs FD {fd_p}"
        );
        assert!(
            ((an_d - fd_d) / d0).abs() < tol * scale,
            "dd/d{path} {an_d} vs FD {fd_d}"
        );
    }
}

/// Source: `site.contact.sticking` (solve::implicit, notes/rvot.md "Session 14"). Goal: the
/// regularisation acts tangentially only and relaxes between increments, so on a case
/// that converges frictionless it changes the curve by little; a curve of a sticking
/// model without its path cannot have sensitivities (they depend on the path). Set-up: the shared cylinder in
/// the circular tube with sticking 0.1 and 1 (k_t = factor × μ0 H per node of mean
/// area). Expected: both converge; the end pressure and diameter stay within 1e-3 of
/// the frictionless ones. Why that bound: by symmetry the frictionless nodes slide only
/// axially; the springs hold that slide per increment, and their force k_t δ against the
/// membrane's axial force is what moves p and d. Measured: factor 0.1 → |Δp|/p 4e-6,
/// |Δd|/d 2e-5; factor 1 → 2e-5 and 6e-5. The bound leaves a factor 15 at the factor 1
/// and still fails if the springs acted along the normal (they would then take part of
/// the pressure's load on a closed node: a change of order 1). That they act at all is
/// asserted too: |Δp|/p above 1e-7 (40× below the smaller measured change, 100× above the
/// solves' own scatter at newton_tol 1e-9) and larger at the larger factor.
#[test]
fn sticking_changes_a_frictionless_contact_by_little() {
    let (_, free) = base_solve();
    let end = free.points.last().unwrap();
    let mut previous = 0.0;
    for factor in ["0.1", "1"] {
        let problem = cylinder_in_tube(&[&format!("site.contact.sticking={factor}")]);
        let (model, curve) = common::solve(&problem);
        let last = curve.points.last().unwrap();
        let dp = (last.pressure_mmhg / end.pressure_mmhg - 1.0).abs();
        let dd = (last.diameter_mm / end.diameter_mm - 1.0).abs();
        assert!(dp < 1e-3 && dd < 1e-3, "sticking {factor}: Δp/p {dp:e}, Δd/d {dd:e}");
        assert!(
            dp > 1e-7 && dp > previous,
            "sticking {factor}: Δp/p {dp:e} (previous factor {previous:e})"
        );
        previous = dp;
        assert_eq!(
            curve.sticking_path.len(),
            curve.points.len() - 1,
            "one anchoring per increment"
        );
        let mut pathless = curve.clone();
        pathless.sticking_path.clear();
        let err = sizing::inverse::sensitivity::curve_sensitivities(&problem, &model, &pathless, &[])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("site.contact.sticking") && err.contains("sticking path"),
            "{err}"
        );
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/ptsx405_tube28_coarse.toml");
    let message = Problem::load(&path, &["site.contact.sticking=-0.1".to_string()])
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("site.contact.sticking") && message.contains("[0, 10]"),
        "{message}"
    );
}

/// Source: the path sensitivities of `inverse::sensitivity::chain` (each state solved with
/// springs anchored at the one before: K̃_j dx_j − ∇V dp_j = −∂r_j/∂θ + k P dx_(j−1)
/// − (∂k/∂θ) P d + k (dn (n·d) + n (dn·d)), d = x_j − a) and the seated state's volume,
/// which every later target counts from. Goal: the end point's ∂p and ∂d against central
/// differences of whole sticking solves. Set-up: the shared cylinder with sticking 10 (the
/// top of its range, where the springs' terms are largest) on the faceted lumen (the
/// smoothed lumen's held normals, the known inexactness of the frictionless checks above,
/// are amplified along the chain: measured 2.6e-3 on ∂d/∂E there, from 3e-4 frictionless;
/// faceted is a clean check of the chain itself). A: 4 increments from the unloaded
/// cylinder, θ = E and the balloon's thickness H (k ∝ μ0 H, so ∂k/∂θ ≠ 0). B: seated at
/// 450 mmHg, already pressed on the wall, then 0.6 ml in 2 increments, θ = E. Steps 1e-3
/// relative (at 1e-4 the difference of d for H is 6.6e-7 mm and scatters by percents).
/// Expected: measured agreement within 3e-6 everywhere. Bound 2e-5: truncation h² ~ 1e-6,
/// the solves' residuals (1e-9) over a change of 1e-3 ~ 1e-6. Leaving out a term fails it,
/// measured: the anchors' motion makes ∂d/∂E and ∂d/∂H 9 % low; the normals' change moves
/// ∂d/∂E by 0.5 %, ∂p/∂E by 4.6e-4; ∂k/∂H moves ∂p/∂H by 4.2e-5 and ∂d/∂H by 1.9 %;
/// the seated volume's change moves ∂p/∂E in B by 33 %.
#[test]
fn sticking_path_sensitivities_match_whole_solves() {
    let base = [
        "site.contact.sticking=10",
        "site.contact.surface=faceted",
        "site.contact.penetration_tol=1e-10",
    ];
    let seated = ["inflation.seat_pressure_mmhg=450", "inflation.increments=2"];
    let build = |extra: &[&str], value: Option<(&str, f64)>| {
        let set = value.map(|(path, v)| format!("{path}={v:e}"));
        let mut items: Vec<&str> = base.iter().chain(extra).copied().collect();
        items.extend(set.as_deref());
        let mut problem = cylinder_in_tube(&items);
        if !extra.is_empty() {
            problem.inflation.v_end_ml = problem.inflation.v0_ml + 0.6;
        }
        problem
    };
    let end = |problem: &Problem| {
        let (_, curve) = common::solve(problem);
        let p = curve.points.last().unwrap().clone();
        (p.pressure_mmhg, p.diameter_mm)
    };
    for (extra, paths) in [
        (&[][..], &["site.wall.E", "balloon.thickness"][..]),
        (&seated[..], &["site.wall.E"][..]),
    ] {
        let problem = build(extra, None);
        let (model, curve) = common::solve(&problem);
        assert!(!curve.sticking_path.is_empty());
        let names: Vec<String> = paths.iter().map(|p| p.to_string()).collect();
        let s = sizing::inverse::curve_sensitivities(&problem, &model, &curve, &names).unwrap();
        let last = curve.points.len() - 1;
        for (k, path) in paths.iter().enumerate() {
            let value: f64 = problem
                .params()
                .into_iter()
                .find(|e| e.path == *path)
                .unwrap()
                .value
                .parse()
                .unwrap();
            let h = 1e-3 * value;
            let ((pp, dp), (pm, dm)) = (
                end(&build(extra, Some((path, value + h)))),
                end(&build(extra, Some((path, value - h)))),
            );
            let fd = [(pp - pm) / (2.0 * h), (dp - dm) / (2.0 * h)];
            let exact = [s.params[k].pressure_mmhg[last], s.params[k].diameter_mm[last]];
            println!("seated {}: {path}: exact {exact:?} FD {fd:?}", !extra.is_empty());
            for (x, f) in exact.iter().zip(&fd) {
                assert!((x / f - 1.0).abs() < 2e-5, "{path}: exact {x} vs FD {f}");
            }
        }
    }
}

/// The cylinder's slaves put on the circle of `radius` at `turn` (rad) past the lumen
/// vertex each faces (48 around, wherever the generator starts them), axially shifted a
/// little so that no slave sits on a ring of lumen nodes.
fn slaves_past_lumen_vertices(model: &Model, turn: f64, radius: f64) -> Vec<[f64; 3]> {
    let contact = model.wall_contact.as_ref().unwrap();
    let lumen_angles: Vec<f64> = contact
        .faces
        .iter()
        .flatten()
        .map(|&n| model.start[n][1].atan2(model.start[n][0]))
        .collect();
    let mut x = model.start.clone();
    for &s in &contact.slaves {
        let own = x[s][1].atan2(x[s][0]);
        let gap = |a: &f64| (a - own + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let vertex = own
            + lumen_angles
                .iter()
                .map(gap)
                .min_by(|p, q| p.abs().total_cmp(&q.abs()))
                .unwrap();
        let angle = vertex + turn;
        x[s] = [radius * angle.cos(), radius * angle.sin(), x[s][2] * 1.001 + 0.37];
    }
    x
}

/// Source: `ContactTerm::restore_patches` (decisions.md, "A refused trial's contact
/// patches are not kept"). Goal: a state re-assembled after a trial that moved slaves
/// across lumen edges has its own energy back when its patches are restored, and another
/// one when they are not (what made the 60k descent cycle). Set-up: the cylinder in the
/// tube, every slave pressed 0.1 mm into the (default) lumen with λ̂ = 0.02 N; state A puts
/// it 4 % of a half-face past the lumen vertex it faces (ζ ≈ −0.96 on the face after the
/// vertex), trial B at the middle of the face before it. Expected: A after B with A's
/// patches restored equals A bit for bit (the same positions, patches and multipliers);
/// without the restore the slaves stay on B's patch, A lying only 0.04 past its edge
/// (within `STICKY_OVERSHOOT` = 0.1), and the energy differs.
#[test]
fn a_state_reassembled_on_its_own_patches_keeps_its_energy() {
    let model = Model::from_problem(&cylinder_in_tube(&[])).unwrap();
    let half_face = std::f64::consts::PI / 48.0;
    let placed = |turn: f64| slaves_past_lumen_vertices(&model, turn, 10.6);
    let (a, b) = (placed(0.04 * half_face), placed(-half_face));
    let mut assembler = Assembler::new(&model);
    if let Some(term) = &mut assembler.contact {
        term.multipliers.iter_mut().for_each(|l| *l = 0.02);
    }
    let mut out = assembler.new_output();
    let mut energy_at = |x: &Vec<[f64; 3]>, restore: Option<Vec<Option<usize>>>| {
        if let (Some(p), Some(term)) = (restore, assembler.contact.as_mut()) {
            term.restore_patches(p);
        }
        assembler.assemble(&model, x, 0.0, &mut out).unwrap();
        let patches = assembler.contact.as_ref().unwrap().patches();
        (out.energy, patches)
    };
    let (e_a, patches_a) = energy_at(&a, None);
    let closed = patches_a.iter().flatten().count();
    assert!(closed > 20, "only {closed} slaves closed");
    let (_, patches_b) = energy_at(&b, None);
    let moved = patches_a.iter().zip(&patches_b).filter(|(p, q)| p != q).count();
    assert!(moved > 20, "trial B moved only {moved} slaves to another patch");
    let (e_stale, _) = energy_at(&a, None);
    energy_at(&b, None);
    let (e_restored, patches_restored) = energy_at(&a, Some(patches_a.clone()));
    eprintln!("energy A {e_a:.12e}, after B on B's patches {e_stale:.12e}, restored {e_restored:.12e}");
    assert_eq!(e_restored, e_a);
    assert_eq!(patches_restored, patches_a);
    assert!((e_stale - e_a).abs() > 1e-12 * e_a.abs(), "{e_stale} vs {e_a}");
}

/// Source: `ContactTerm::patch_switches_only`, the trigger of the descent's patch freeze
/// (decisions.md, "Frozen contact patches after a refused patch switch"). Goal: a trial
/// that only moves closed slaves across lumen edges counts its switches; one that opens
/// or closes contacts is told apart (None), so a wild trial never freezes the patches.
/// Set-up: the placements of the test above (radius 10.6 mm, 0.1 mm into the lumen):
/// state A 4 % of a half-face past the vertex, trial B at the middle of the face before
/// it; trial C as A but at radius 9.5 mm, 1 mm clear of the lumen. Expected: B against A
/// Some(the number of slaves whose patch differs, > 20); C against A None; A against
/// itself Some(0).
#[test]
fn a_patch_switch_is_told_from_contacts_opening_or_closing() {
    let model = Model::from_problem(&cylinder_in_tube(&[])).unwrap();
    let half_face = std::f64::consts::PI / 48.0;
    let a = slaves_past_lumen_vertices(&model, 0.04 * half_face, 10.6);
    let b = slaves_past_lumen_vertices(&model, -half_face, 10.6);
    let c = slaves_past_lumen_vertices(&model, 0.04 * half_face, 9.5);
    let mut assembler = Assembler::new(&model);
    let mut out = assembler.new_output();
    let mut patches_after = |x: &Vec<[f64; 3]>, assembler: &mut Assembler| {
        assembler.assemble(&model, x, 0.0, &mut out).unwrap();
        assembler.contact.as_ref().unwrap().patches()
    };
    let patches_a = patches_after(&a, &mut assembler);
    let closed = patches_a.iter().flatten().count();
    assert!(closed > 20, "only {closed} slaves closed in A");
    let term = |assembler: &Assembler| assembler.contact.as_ref().unwrap().patch_switches_only(&patches_a);
    assert_eq!(term(&assembler), Some(0), "A against itself");
    let patches_b = patches_after(&b, &mut assembler);
    let moved = patches_a.iter().zip(&patches_b).filter(|(p, q)| p != q).count();
    assert!(moved > 20, "trial B moved only {moved} slaves");
    assert_eq!(patches_b.iter().flatten().count(), closed, "B closes what A closes");
    assert_eq!(term(&assembler), Some(moved));
    let patches_c = patches_after(&c, &mut assembler);
    assert!(patches_c.iter().flatten().count() < closed, "C opens contacts");
    assert_eq!(term(&assembler), None, "a trial that opens contacts is no patch switch");
}

/// Source: issue 4 and the spline lumens (`contact::spline`), whose surfaces are functions
/// of the wall's positions alone (no nodal normals held in the tangent and retaken by the
/// solves). Goal: the end-point sensitivities to E and to the pre-stretch through contact
/// on those lumens, against central differences of converged solves, separate the held
/// normals from the rest of the pre-stretch's shortfall (see the test above). Expected:
/// 5e-5 of the sensitivity scale (defined as in the site-candidate check). Measured, B-spline: E 4.2e-6, pre-stretch
/// 1.0e-5; Catmull–Rom: 3.6e-6 and 7.4e-6 (on the smoothed lumen 1.4e-4 and 1.0e-3): the
/// pre-stretch's shortfall goes with the held normals (the surfaces differ in shape too).
/// The bound is 5× the larger measured error and fails at either of the
/// smoothed lumen's; truncation at these steps is O(h²) ~ 1e-7, the solves' residual
/// (newton_tol 1e-9) and penetration (1e-10 mm) below that.
///
/// The Catmull–Rom lumen is the default, whose pre-stretch difference
/// `site_candidate_sensitivities_in_contact_match_finite_differences` already makes with
/// the same problem and steps: here it checks E only.
#[test]
fn sensitivities_on_the_spline_lumens_match_finite_differences() {
    let e = ("site.wall.E", 0.55, 5.5e-4);
    let prestretch = ("site.prestretch", 1.0, 1e-4);
    check_sensitivities_without_normals("site.contact.surface=spline", &[e, prestretch]);
    check_sensitivities_without_normals("site.contact.surface=catmull_rom", &[e]);
}

fn check_sensitivities_without_normals(surface: &str, cases: &[(&str, f64, f64)]) {
    const TIGHT: &str = "site.contact.penetration_tol=1e-10";
    let base = cylinder_in_tube(&[TIGHT, surface]);
    let (model, curve) = common::solve(&base);
    let end = |curve: &sizing::Curve| {
        let p = curve.points.last().unwrap();
        (p.pressure_mmhg, p.diameter_mm)
    };
    let (p0, d0) = end(&curve);
    let at = |path: &str, value: f64| {
        end(&common::solve(&cylinder_in_tube(&[TIGHT, surface, &format!("{path}={value}")])).1)
    };
    let paths: Vec<String> = cases.iter().map(|c| c.0.to_string()).collect();
    let s = sizing::inverse::sensitivity::curve_sensitivities(&base, &model, &curve, &paths).unwrap();
    let last = curve.points.len() - 1;
    assert_eq!(s.weakly_active[last], 0);
    for (k, &(path, value, h)) in cases.iter().enumerate() {
        let ((pp, dp), (pm, dm)) = (at(path, value + h), at(path, value - h));
        let (fd_p, fd_d) = ((pp - pm) / (2.0 * h), (dp - dm) / (2.0 * h));
        let (an_p, an_d) = (s.params[k].pressure_mmhg[last], s.params[k].diameter_mm[last]);
        let scale = (an_p / p0).abs().max((an_d / d0).abs());
        let (error_p, error_d) = (((an_p - fd_p) / p0).abs() / scale, ((an_d - fd_d) / d0).abs() / scale);
        eprintln!("{surface}, {path}: errors {error_p:e} (p), {error_d:e} (d) of the scale");
        assert!(scale > 0.0, "{path}: no effect at all");
        assert!(
            error_p < 5e-5,
            "{surface}: dp/d{path} {an_p} vs FD {fd_p}: {error_p:e} of the scale"
        );
        assert!(
            error_d < 5e-5,
            "{surface}: dd/d{path} {an_d} vs FD {fd_d}: {error_d:e} of the scale"
        );
    }
}
