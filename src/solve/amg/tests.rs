//! The multigrid route on the RVOT phantom's wall tangent (hex8, ν = 0.45, 1.2 mm wall,
//! ends held; `problems/rvot_phantom.toml`) at its unloaded start, where it is
//! positive definite: the matrix the route was built for.

use super::*;
use crate::problem::Problem;
use crate::solve::implicit::{Newton, State};
use crate::Model;

/// The phantom's wall tangent at u = 0: pattern, values, each equation's node and
/// component, the nodes' positions, and the lumen's volume gradient (a pressure load).
struct Tangent {
    pattern: LowerPattern,
    values: Vec<f64>,
    node_of: Vec<usize>,
    component_of: Vec<usize>,
    positions: Vec<[f64; 3]>,
    pressure_load: Vec<f64>,
}

fn phantom_tangent(n_around: usize, n_along: usize, layers: usize) -> Tangent {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/rvot_phantom.toml");
    let sets = vec![
        format!("site.rvot.n_around={n_around}"),
        format!("site.rvot.n_along={n_along}"),
        format!("site.wall_layers={layers}"),
    ];
    let problem = Problem::load(&path, &sets).unwrap();
    let model = Model::from_problem(&problem).unwrap();
    let mut newton = Newton::new(&model, problem.solver.regularisation);
    let state = State {
        u: vec![0.0; model.dofs.n_free],
        pressure: 0.0,
    };
    newton.factor_at(&state).unwrap();
    let (node_of, component_of) = model.dofs.equation_nodes();
    Tangent {
        pattern: newton.pattern().clone(),
        values: newton.assembled().matrix.clone(),
        node_of,
        component_of,
        positions: model.start.clone(),
        pressure_load: newton.assembled().grad_volume.clone(),
    }
}

/// Small enough that the 64 × 40 × 2 wall (22,464 unknowns) gets three levels or more
/// (asserted below), as the study-size wall does with the default coarse size.
fn settings(tol: f64) -> AmgSettings {
    AmgSettings {
        coarse_size: 500,
        tol,
        ..AmgSettings::default()
    }
}

fn hierarchy(t: &Tangent, tol: f64) -> Amg {
    Amg::new(
        &t.pattern,
        &t.values,
        &t.node_of,
        &t.component_of,
        &t.positions,
        settings(tol),
    )
    .unwrap()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// Goal: conjugate gradients preconditioned by the V-cycle solve the wall's tangent
/// system to the direct factor's answer. Set-up: the phantom at 64 × 40 × 2 hexes
/// (22,464 unknowns), the load the lumen's pressure puts on the wall. Expected: a
/// true residual at the asked 1e-12 (the recurrence's residual drifts from the true one
/// by rounding, ~1e-14 here), and the solution within κ · 1e-12 of the direct one; the
/// wall's κ ≤ 1e6 (thin hexes, ν = 0.45), so 1e-6.
#[test]
fn multigrid_conjugate_gradients_reproduce_the_direct_solve_of_the_phantom_wall() {
    let t = phantom_tangent(64, 40, 2);
    let mut amg = hierarchy(&t, 1e-12);
    assert!(amg.summary().unknowns.len() >= 3, "levels {:?}", amg.summary().unknowns);
    let (x, report) = amg.solve(&t.pressure_load).unwrap();
    assert!(report.converged, "{report:?}");
    let mut ax = vec![0.0; x.len()];
    t.pattern.symmetric_mul(&t.values, &x, &mut ax);
    let residual: Vec<f64> = ax.iter().zip(&t.pressure_load).map(|(a, b)| a - b).collect();
    let relative_residual = norm(&residual) / norm(&t.pressure_load);
    assert!(
        relative_residual < 2e-12,
        "true residual {relative_residual:e}, {report:?}"
    );
    let mut direct = t.pressure_load.clone();
    let mut cholesky = SparseCholesky::new(t.pattern.clone());
    cholesky.factor(&t.values).unwrap();
    cholesky.solve_in_place(&mut direct);
    let difference: Vec<f64> = x.iter().zip(&direct).map(|(a, b)| a - b).collect();
    let error = norm(&difference) / norm(&direct);
    eprintln!(
        "{report:?}, levels {:?}, error against the factor {error:e}",
        amg.summary().unknowns
    );
    assert!(error < 1e-6, "error {error:e}");
}

/// Conjugate gradients preconditioned by the diagonal alone, to `tol`: the iteration
/// count a preconditioner without a coarse space needs.
fn jacobi_iterations(t: &Tangent, tol: f64) -> usize {
    let a = Csr::from_lower(&t.pattern, &t.values);
    let inverse: Vec<f64> = a.diagonal().iter().map(|d| 1.0 / d).collect();
    let b = &t.pressure_load;
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(u, v)| u * v).sum::<f64>();
    let (mut x, mut r) = (vec![0.0; b.len()], b.to_vec());
    let mut z: Vec<f64> = r.iter().zip(&inverse).map(|(ri, d)| ri * d).collect();
    let (mut p, mut rz, mut ap) = (z.clone(), dot(&r, &z), vec![0.0; b.len()]);
    for iteration in 1..100_000 {
        a.mul(&p, &mut ap);
        let alpha = rz / dot(&p, &ap);
        x.iter_mut().zip(&p).for_each(|(xi, pi)| *xi += alpha * pi);
        r.iter_mut().zip(&ap).for_each(|(ri, api)| *ri -= alpha * api);
        if norm(&r) <= tol * norm(b) {
            return iteration;
        }
        z = r.iter().zip(&inverse).map(|(ri, d)| ri * d).collect();
        let rz_next = dot(&r, &z);
        p.iter_mut().zip(&z).for_each(|(pi, zi)| *pi = zi + rz_next / rz * *pi);
        rz = rz_next;
    }
    usize::MAX
}

/// Source: the defining property of multigrid (Hackbusch 1985; for smoothed aggregation
/// Vaněk, Mandel & Brezina 1996): the iteration count does not grow with the mesh.
/// Set-up: the phantom at 32 × 20 × 1 and 64 × 40 × 2 hexes around × along × through
/// (h halved in each direction, ~6× the unknowns), to 1e-8. Expected: diagonal-preconditioned CG needs ~2× the
/// iterations on the finer mesh (κ ∝ h⁻², iterations ∝ √κ); the V-cycle's count grows
/// by at most 1.4× (an extra level and the smoother's fixed interval allow some growth,
/// but not √κ's).
#[test]
fn multigrid_iterations_do_not_grow_with_the_mesh_as_a_diagonal_preconditioners_do() {
    let tol = 1e-8;
    let (coarse, fine) = (phantom_tangent(32, 20, 1), phantom_tangent(64, 40, 2));
    let amg: Vec<usize> = [&coarse, &fine]
        .iter()
        .map(|t| hierarchy(t, tol).solve(&t.pressure_load).unwrap().1.iterations)
        .collect();
    let jacobi: Vec<usize> = [&coarse, &fine].iter().map(|t| jacobi_iterations(t, tol)).collect();
    eprintln!("multigrid {amg:?}, diagonal {jacobi:?}");
    assert!(jacobi[1] as f64 > 1.7 * jacobi[0] as f64, "diagonal {jacobi:?}");
    assert!((amg[1] as f64) < 1.4 * amg[0] as f64, "multigrid {amg:?}");
    assert!(10 * amg[1] < jacobi[1], "multigrid {amg:?} against diagonal {jacobi:?}");
}

/// A matrix with a positive diagonal but a negative eigenvalue (each node's block
/// [[1, 2, 0], [2, 1, 0], [0, 0, 1]] has eigenvalue −1) must be reported, as the direct
/// factor reports its pivot, not solved into a meaningless answer.
#[test]
fn an_indefinite_matrix_with_a_positive_diagonal_is_reported() {
    let nodes = 40;
    let n = 3 * nodes;
    let mut entries = Vec::new();
    for node in 0..nodes {
        entries.push((3 * node + 1, 3 * node));
        if node > 0 {
            entries.push((3 * node, 3 * node - 3));
        }
    }
    let pattern = LowerPattern::from_entries(n, entries);
    let mut values = vec![0.0; pattern.row_idx.len()];
    for c in 0..n {
        for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
            let r = pattern.row_idx[k];
            values[k] = if r == c {
                1.0
            } else if r == c + 1 && c % 3 == 0 {
                2.0
            } else {
                0.1
            };
        }
    }
    let node_of: Vec<usize> = (0..n).map(|i| i / 3).collect();
    let component_of: Vec<usize> = (0..n).map(|i| i % 3).collect();
    let positions: Vec<[f64; 3]> = (0..nodes).map(|k| [k as f64, 0.0, 0.0]).collect();
    let small = AmgSettings {
        coarse_size: 10,
        ..AmgSettings::default()
    };
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
    let outcome = Amg::new(&pattern, &values, &node_of, &component_of, &positions, small).and_then(|mut a| a.solve(&b));
    assert!(
        outcome.is_err(),
        "solved an indefinite matrix: {:?}",
        outcome.map(|r| r.1)
    );
}

/// A system at most `coarse_size` is the coarse level itself and is solved exactly.
#[test]
fn a_small_matrix_is_solved_by_its_factor_alone() {
    let t = phantom_tangent(32, 20, 2);
    let mut amg = Amg::new(
        &t.pattern,
        &t.values,
        &t.node_of,
        &t.component_of,
        &t.positions,
        AmgSettings::default(),
    )
    .unwrap();
    assert_eq!(amg.summary().unknowns, vec![t.pattern.n]);
    let (x, report) = amg.solve(&t.pressure_load).unwrap();
    assert_eq!(report.iterations, 0);
    let mut ax = vec![0.0; x.len()];
    t.pattern.symmetric_mul(&t.values, &x, &mut ax);
    let residual: Vec<f64> = ax.iter().zip(&t.pressure_load).map(|(a, b)| a - b).collect();
    // A backward-stable factor: residual ~ κ-free rounding, 1e-15 relative here.
    assert!(norm(&residual) < 1e-10 * norm(&t.pressure_load));
}

/// Goal: a hierarchy refreshed for a new matrix (`Amg::refresh`: the old aggregates and
/// patterns, new values) serves it as well as one built anew. Set-up: the 64 × 40 × 2
/// phantom's tangent A (22,464 unknowns, three levels with the tests' coarse size), the
/// nodes moved by up to 0.5 mm, and (a) A again, (b) a matrix with A's pattern that is
/// positive definite but not a multiple of A: 0.9 A + diag(0.1 A_ii + 0.3 × the mean
/// diagonal), as a raised Newton shift makes one. Expected: (a) the aggregation is the
/// same (it reads the same values), so both routes do the same operations in the same
/// order: the same solution bit for bit; (b) the aggregates' second pass joins a block
/// to its strongest neighbour's aggregate, which the new values may change, so the
/// hierarchies differ; the refreshed one must still solve to the asked 1e-10 (true
/// residual within 2e-10: the recurrence drifts by rounding, ~1e-14) in at most 20 %
/// more iterations (plus one) than the new one.
#[test]
fn a_refreshed_hierarchy_serves_as_one_built_anew() {
    let t = phantom_tangent(64, 40, 2);
    let mut refreshed = hierarchy(&t, 1e-10);
    assert!(
        refreshed.summary().unknowns.len() >= 3,
        "levels {:?}",
        refreshed.summary().unknowns
    );
    let positions: Vec<[f64; 3]> = t
        .positions
        .iter()
        .enumerate()
        .map(|(v, x)| std::array::from_fn(|k| x[k] + 0.5 * ((3 * v + k) as f64).cos()))
        .collect();
    let moved = Tangent { positions, ..t };
    let refresh = |amg: &mut Amg, t: &Tangent| {
        let kept = amg
            .refresh(&t.pattern, &t.values, &t.node_of, &t.component_of, &t.positions)
            .unwrap();
        assert!(kept, "the patterns were kept");
    };
    refresh(&mut refreshed, &moved);
    let (x_refreshed, report_refreshed) = refreshed.solve(&moved.pressure_load).unwrap();
    let (x_anew, report_anew) = hierarchy(&moved, 1e-10).solve(&moved.pressure_load).unwrap();
    assert_eq!(report_refreshed, report_anew);
    assert_eq!(x_refreshed, x_anew, "(a): the same hierarchy");

    let n = moved.pattern.n;
    let mean_diagonal = (0..n).map(|c| moved.values[moved.pattern.col_ptr[c]]).sum::<f64>() / n as f64;
    let mut values: Vec<f64> = moved.values.iter().map(|v| 0.9 * v).collect();
    for c in 0..n {
        let diagonal = moved.pattern.col_ptr[c];
        values[diagonal] += 0.1 * moved.values[diagonal] + 0.3 * mean_diagonal;
    }
    let shifted = Tangent { values, ..moved };
    refresh(&mut refreshed, &shifted);
    let (x, report) = refreshed.solve(&shifted.pressure_load).unwrap();
    let (_, report_anew) = hierarchy(&shifted, 1e-10).solve(&shifted.pressure_load).unwrap();
    let mut ax = vec![0.0; n];
    shifted.pattern.symmetric_mul(&shifted.values, &x, &mut ax);
    let residual: Vec<f64> = ax.iter().zip(&shifted.pressure_load).map(|(a, b)| a - b).collect();
    let relative_residual = norm(&residual) / norm(&shifted.pressure_load);
    eprintln!("(b) refreshed {report:?}, anew {report_anew:?}, true residual {relative_residual:e}");
    assert!(
        report.converged && relative_residual < 2e-10,
        "{report:?}, {relative_residual:e}"
    );
    assert!(
        report.iterations as f64 <= 1.2 * report_anew.iterations as f64 + 1.0,
        "refreshed {report:?} against anew {report_anew:?}"
    );
}

/// Nodes all at one point have no rotations: the tentative prolongator loses three
/// columns per aggregate, its pattern changes, and `refresh` must say so (Ok(false)) so
/// that the caller builds anew rather than use stale patterns; so must a refresh or an
/// update of the finest level given another matrix pattern. Set-up: the 32 × 20 × 1
/// phantom (3,648 unknowns, two levels).
#[test]
fn a_refresh_that_would_change_the_patterns_declines() {
    let t = phantom_tangent(32, 20, 1);
    let mut amg = hierarchy(&t, 1e-10);
    let collapsed = vec![[1.0, 2.0, 3.0]; t.positions.len()];
    let kept = amg
        .refresh(&t.pattern, &t.values, &t.node_of, &t.component_of, &collapsed)
        .unwrap();
    assert!(
        !kept,
        "a refresh onto a rank-deficient near-null space kept the patterns"
    );
    // Another matrix pattern (the diagonal alone, same size) is declined by both the
    // refresh and the finest level's update, before any value is written.
    let diagonal = LowerPattern::from_entries(t.pattern.n, Vec::new());
    let ones = vec![1.0; diagonal.row_idx.len()];
    let refreshed = amg
        .refresh(&diagonal, &ones, &t.node_of, &t.component_of, &t.positions)
        .unwrap();
    assert!(!refreshed, "a refresh onto another pattern");
    assert!(
        !amg.update_finest(&diagonal, &ones).unwrap(),
        "an update onto another pattern"
    );
}
