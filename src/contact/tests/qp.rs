//! The step QP: closed forms, KKT conditions, condensation and error statuses.

use super::super::condense::{condense, expand, Split};
use super::super::{
    gap_derivatives, solve_contact_qp, ContactError, ContactQp, ContactState, Equality, GapRow, QpSettings, QpSolution,
    UpperCsc,
};
use super::Rng;

/// An owned upper-triangle CSC matrix for building test problems.
pub struct Upper {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    pub values: Vec<f64>,
}

impl Upper {
    /// From symmetric triplets (either triangle; repeats summed).
    pub fn from_triplets(n: usize, trip: &[(usize, usize, f64)]) -> Self {
        let mut t: Vec<(usize, usize, f64)> = trip.iter().map(|&(i, j, v)| (j.max(i), i.min(j), v)).collect();
        t.sort_by_key(|&(c, r, _)| (c, r));
        let mut m = Upper {
            n,
            col_ptr: vec![0; n + 1],
            row_idx: vec![],
            values: vec![],
        };
        let mut last = None;
        for (c, r, v) in t {
            if last == Some((c, r)) {
                *m.values.last_mut().unwrap() += v;
                continue;
            }
            last = Some((c, r));
            m.row_idx.push(r);
            m.values.push(v);
            m.col_ptr[c + 1] += 1;
        }
        for j in 0..n {
            m.col_ptr[j + 1] += m.col_ptr[j];
        }
        m
    }

    pub fn view(&self) -> UpperCsc<'_> {
        UpperCsc {
            n: self.n,
            col_ptr: &self.col_ptr,
            row_idx: &self.row_idx,
            values: &self.values,
        }
    }

    pub fn mul(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for j in 0..self.n {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let (i, v) = (self.row_idx[k], self.values[k]);
                y[i] += v * x[j];
                if i != j {
                    y[j] += v * x[i];
                }
            }
        }
        y
    }

    pub fn dense(&self) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; self.n]; self.n];
        for j in 0..self.n {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                d[self.row_idx[k]][j] = self.values[k];
                d[j][self.row_idx[k]] = self.values[k];
            }
        }
        d
    }
}

/// Largest violation of the KKT conditions, each relative to its own scale.
pub fn kkt_violation(p: &Upper, qp: &ContactQp, sol: &QpSolution) -> f64 {
    let mut res: Vec<f64> = p.mul(&sol.delta).iter().zip(qp.q).map(|(a, b)| a + b).collect();
    let mut worst: f64 = 0.0;
    if let Some(eq) = qp.equality {
        res.iter_mut().zip(eq.a).for_each(|(r, a)| *r -= sol.multiplier * a);
        let lhs: f64 = eq.a.iter().zip(&sol.delta).map(|(a, d)| a * d).sum();
        worst = worst.max((lhs - eq.b).abs() / (1.0 + eq.b.abs()));
    }
    let fscale = 1.0 + sol.forces.iter().fold(0.0f64, |a, l| a.max(l.abs()));
    for (row, &lam) in qp.gaps.iter().zip(&sol.forces) {
        row.entries.iter().for_each(|&(j, v)| res[j] -= lam * v);
        let g = row.linearised(&sol.delta);
        worst = worst.max((-g).max(0.0)).max((-lam).max(0.0) / fscale);
        worst = worst.max((lam * g).abs() / fscale);
    }
    let qscale = 1.0 + qp.q.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    worst.max(res.iter().fold(0.0f64, |a, r| a.max(r.abs())) / qscale)
}

/// Independent springs k_i loaded by f_i, Σ a_i δ_i = b, and rigid stops δ_i ≤ c_i
/// (gap c_i − δ_i ≥ 0, ∇g = −e_i). For a guessed active set A:
/// δ_i = c_i on A, δ_i = (f_i + μ a_i)/k_i off it, μ from the equality, and
/// λ_i = f_i + μ a_i − k_i c_i on A. The one guess with λ ≥ 0 and δ ≤ c is the solution.
fn springs_closed_form(k: &[f64], f: &[f64], a: &[f64], c: &[f64], b: f64) -> (Vec<f64>, f64, Vec<f64>) {
    let n = k.len();
    for mask in 0u32..(1 << n) {
        let on = |i: usize| mask >> i & 1 == 1;
        let (mut rhs, mut den) = (b, 0.0);
        for i in 0..n {
            if on(i) {
                rhs -= a[i] * c[i];
            } else {
                rhs -= a[i] * f[i] / k[i];
                den += a[i] * a[i] / k[i];
            }
        }
        let mu = rhs / den;
        let delta: Vec<f64> = (0..n)
            .map(|i| if on(i) { c[i] } else { (f[i] + mu * a[i]) / k[i] })
            .collect();
        let lam: Vec<f64> = (0..n)
            .map(|i| if on(i) { f[i] + mu * a[i] - k[i] * c[i] } else { 0.0 })
            .collect();
        if (0..n).all(|i| lam[i] >= 0.0 && delta[i] <= c[i] + 1e-14) {
            return (delta, mu, lam);
        }
    }
    unreachable!("a strictly convex QP has a KKT point")
}

#[test]
fn springs_against_rigid_stops_match_the_closed_form() {
    let k = [2.0, 1.0, 4.0, 3.0, 0.5, 1.5];
    let f = [1.0, -0.5, 2.0, 0.3, 0.2, -1.0];
    let a = [1.0, 0.8, 1.2, 1.0, 0.6, 0.9];
    let c = [0.3, 0.5, 0.2, 1.0, 0.1, 2.0];
    let b = 1.1;
    let (delta, mu, lam) = springs_closed_form(&k, &f, &a, &c, b);
    assert!(
        lam.iter().filter(|&&l| l > 0.0).count() >= 2,
        "the case must press on some stops"
    );
    let p = Upper::from_triplets(6, &(0..6).map(|i| (i, i, k[i])).collect::<Vec<_>>());
    let q: Vec<f64> = f.iter().map(|v| -v).collect();
    let gaps: Vec<GapRow> = (0..6)
        .map(|i| GapRow {
            gap: c[i],
            entries: vec![(i, -1.0)],
        })
        .collect();
    let qp = ContactQp {
        p: p.view(),
        q: &q,
        equality: Some(Equality { a: &a, b }),
        gaps: &gaps,
    };
    let sol = solve_contact_qp(&qp, &QpSettings::default()).unwrap();
    for i in 0..6 {
        approx::assert_abs_diff_eq!(sol.delta[i], delta[i], epsilon = 1e-7);
        approx::assert_abs_diff_eq!(sol.forces[i], lam[i], epsilon = 1e-7);
    }
    approx::assert_abs_diff_eq!(sol.multiplier, mu, epsilon = 1e-7);
    assert!(kkt_violation(&p, &qp, &sol) < 1e-7);
    let states = sol.states(&gaps, 1e-6, 1e-6);
    for i in 0..6 {
        let want = if lam[i] > 0.0 {
            ContactState::Active
        } else {
            ContactState::Inactive
        };
        assert_eq!(states[i], want, "contact {i}");
    }
}

/// A slave node on springs pushed by F towards a flat supported face above it: the
/// face's four nodes sit on vertical springs k_m, so at the face centre (N_a = ¼) the
/// contact closes when F/k_s > d and then λ = (F/k_s − d)/(1/k_s + 1/(4k_m)).
#[test]
fn node_on_a_supported_face_matches_springs_in_series() {
    let (ks, km, force, d) = (2.0, 3.0, 5.0, 1.0);
    let nodes = [[-1.0, -1.0, d], [1.0, -1.0, d], [1.0, 1.0, d], [-1.0, 1.0, d]];
    let nts = gap_derivatives([0.0, 0.0, 0.0], &nodes).unwrap();
    approx::assert_relative_eq!(nts.gap, d, max_relative = 1e-14);
    // Dofs: slave x, y, z = 0, 1, 2; master node a, z only = 3 + a; master x, y prescribed.
    let dofs: Vec<Option<usize>> = (0..15)
        .map(|j| match (j / 3, j % 3) {
            (0, i) => Some(i),
            (a, 2) => Some(2 + a),
            _ => None,
        })
        .collect();
    let gaps = vec![GapRow::from_local(nts.gap, &nts.grad, &dofs)];
    let p = Upper::from_triplets(
        7,
        &(0..7).map(|i| (i, i, if i < 3 { ks } else { km })).collect::<Vec<_>>(),
    );
    let q = [0.0, 0.0, -force, 0.0, 0.0, 0.0, 0.0];
    let qp = ContactQp {
        p: p.view(),
        q: &q,
        equality: None,
        gaps: &gaps,
    };
    let sol = solve_contact_qp(&qp, &QpSettings::default()).unwrap();
    let lam = (force / ks - d) / (1.0 / ks + 0.25 / km);
    approx::assert_relative_eq!(sol.forces[0], lam, max_relative = 1e-7);
    approx::assert_relative_eq!(sol.delta[2], (force - lam) / ks, max_relative = 1e-7);
    for a in 0..4 {
        approx::assert_relative_eq!(sol.delta[3 + a], 0.25 * lam / km, max_relative = 1e-7);
    }
    assert!(kkt_violation(&p, &qp, &sol) < 1e-8);
}

/// A chain of nodes (3 dofs each) coupled by springs, with gap rows that touch a slave
/// and four "master" dofs: a sparse, coupled P as in a membrane step.
pub fn coupled_problem(rng: &mut Rng, nodes: usize, contacts: usize) -> (Upper, Vec<f64>, Vec<f64>, Vec<GapRow>) {
    let n = 3 * nodes;
    let mut trip = Vec::new();
    for a in 0..nodes {
        for i in 0..3 {
            trip.push((3 * a + i, 3 * a + i, 1e-3));
        }
        for b in [a + 1, a + 7] {
            if b < nodes {
                let k = rng.range(0.5, 2.0);
                for i in 0..3 {
                    let (u, v) = (3 * a + i, 3 * b + i);
                    trip.extend([(u, u, k), (v, v, k), (u, v, -k)]);
                }
            }
        }
    }
    let p = Upper::from_triplets(n, &trip);
    let q: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
    let a: Vec<f64> = (0..n)
        .map(|j| if j % 3 == 2 { rng.range(0.5, 1.5) } else { 0.0 })
        .collect();
    let gaps = (0..contacts)
        .map(|k| {
            let slave = 3 * (k * nodes / contacts) + 2;
            let mut entries = vec![(slave, -1.0)];
            for m in 0..4 {
                let master = 3 * ((k * 13 + 5 * m + 3) % nodes) + 2;
                entries.push((master, 0.25));
            }
            GapRow {
                gap: rng.range(0.0, 0.2),
                entries,
            }
        })
        .collect();
    (p, q, a, gaps)
}

#[test]
fn multipliers_are_nonnegative_and_complementary_on_a_coupled_problem() {
    let mut rng = Rng::new(41);
    let (p, q, a, gaps) = coupled_problem(&mut rng, 120, 25);
    let qp = ContactQp {
        p: p.view(),
        q: &q,
        equality: Some(Equality { a: &a, b: 4.0 }),
        gaps: &gaps,
    };
    let sol = solve_contact_qp(&qp, &QpSettings::default()).unwrap();
    let active = sol.forces.iter().filter(|&&l| l > 1e-6).count();
    assert!(active > 3 && active < gaps.len(), "active {active}");
    assert!(kkt_violation(&p, &qp, &sol) < 1e-6, "{}", kkt_violation(&p, &qp, &sol));
}

/// Dense Cholesky of a small SPD matrix, as a stand-in for the caller's faer factor.
fn cholesky_solver(m: Vec<Vec<f64>>) -> impl FnMut(&mut [f64]) {
    let n = m.len();
    let mut l = vec![vec![0.0; n]; n];
    for j in 0..n {
        let s: f64 = (0..j).map(|k| l[j][k] * l[j][k]).sum();
        l[j][j] = (m[j][j] - s).sqrt();
        for i in j + 1..n {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            l[i][j] = (m[i][j] - s) / l[j][j];
        }
    }
    move |x: &mut [f64]| {
        for i in 0..n {
            x[i] = (x[i] - (0..i).map(|k| l[i][k] * x[k]).sum::<f64>()) / l[i][i];
        }
        for i in (0..n).rev() {
            x[i] = (x[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
        }
    }
}

#[test]
fn condensed_qp_reproduces_the_full_solution() {
    let mut rng = Rng::new(43);
    let (p, q, a, gaps) = coupled_problem(&mut rng, 40, 6);
    let qp = ContactQp {
        p: p.view(),
        q: &q,
        equality: Some(Equality { a: &a, b: 2.0 }),
        gaps: &gaps,
    };
    let full = solve_contact_qp(&qp, &QpSettings::default()).unwrap();
    let split = Split::new(p.n, &gaps, &[]).unwrap();
    assert!(split.zone.len() < p.n / 2);
    let dense = p.dense();
    let rest_block = split
        .rest
        .iter()
        .map(|&i| split.rest.iter().map(|&j| dense[i][j]).collect())
        .collect();
    let mut solve = cholesky_solver(rest_block);
    let reduced = condense(&split, &qp, &mut solve).unwrap();
    let rsol = solve_contact_qp(&reduced.qp(), &QpSettings::default()).unwrap();
    let back = expand(&split, &qp, &rsol, &mut solve);
    approx::assert_relative_eq!(back.multiplier, full.multiplier, max_relative = 1e-6, epsilon = 1e-8);
    for (x, y) in back.forces.iter().zip(&full.forces) {
        approx::assert_abs_diff_eq!(x, y, epsilon = 1e-6);
    }
    for (x, y) in back.delta.iter().zip(&full.delta) {
        approx::assert_abs_diff_eq!(x, y, epsilon = 1e-6);
    }
    assert!(kkt_violation(&p, &qp, &back) < 1e-6);
}

fn one_dof(p: f64, q: f64, eq: Option<(f64, f64)>, gaps: &[GapRow]) -> Result<QpSolution, ContactError> {
    let m = Upper::from_triplets(2, &[(0, 0, p), (1, 1, 1.0)]);
    let a = eq.map(|(a, _)| [a, 0.0]);
    let qp = ContactQp {
        p: m.view(),
        q: &[q, 0.0],
        equality: a.as_ref().map(|a| Equality { a, b: eq.unwrap().1 }),
        gaps,
    };
    solve_contact_qp(&qp, &QpSettings::default())
}

#[test]
fn infeasible_and_unbounded_problems_are_errors() {
    let stop = [GapRow {
        gap: 1.0,
        entries: vec![(0, -1.0)],
    }];
    // δ0 = 5 against a stop at δ0 ≤ 1.
    assert_eq!(
        one_dof(1.0, 0.0, Some((1.0, 5.0)), &stop),
        Err(ContactError::Infeasible)
    );
    // No stiffness along δ0 and a load pulling away from the stop: a free rigid mode.
    let pull = [GapRow {
        gap: 1.0,
        entries: vec![(0, 1.0)],
    }];
    assert_eq!(one_dof(0.0, -1.0, None, &pull), Err(ContactError::Unbounded));
    // The same mode held by the stop is well posed: λ = 1 carries the load.
    let sol = one_dof(0.0, -1.0, None, &stop).unwrap();
    approx::assert_relative_eq!(sol.forces[0], 1.0, max_relative = 1e-7);
}

#[test]
fn malformed_input_is_rejected() {
    let lower = Upper {
        n: 2,
        col_ptr: vec![0, 2, 3],
        row_idx: vec![0, 1, 1],
        values: vec![1.0, 0.1, 1.0],
    };
    let ok = Upper::from_triplets(2, &[(0, 0, 1.0), (1, 1, 1.0)]);
    let bad_row = [GapRow {
        gap: 0.0,
        entries: vec![(5, 1.0)],
    }];
    type Case<'a> = (UpperCsc<'a>, &'a [f64], Option<Equality<'a>>, &'a [GapRow]);
    let cases: [Case; 5] = [
        (lower.view(), &[0.0, 0.0], None, &[]),
        (ok.view(), &[0.0], None, &[]),
        (ok.view(), &[0.0, f64::NAN], None, &[]),
        (ok.view(), &[0.0, 0.0], Some(Equality { a: &[0.0, 0.0], b: 1.0 }), &[]),
        (ok.view(), &[0.0, 0.0], None, &bad_row),
    ];
    for (p, q, equality, gaps) in cases {
        let qp = ContactQp { p, q, equality, gaps };
        assert!(matches!(
            solve_contact_qp(&qp, &QpSettings::default()),
            Err(ContactError::InvalidInput(_))
        ));
    }
}

#[test]
fn an_indefinite_matrix_is_an_error_unless_the_constraints_hold_it() {
    let stop = [GapRow {
        gap: 1.0,
        entries: vec![(0, -1.0)],
    }];
    // −½δ0² is unbounded below in the free direction δ0 → −∞: Clarabel stalls.
    assert!(matches!(
        one_dof(-1.0, 0.5, None, &stop),
        Err(ContactError::QpFailed { .. }) | Err(ContactError::Unbounded)
    ));
    // Fixed by the equality row, the same P leaves nothing to minimise.
    let sol = one_dof(-1.0, 0.5, Some((1.0, 0.5)), &stop).unwrap();
    approx::assert_abs_diff_eq!(sol.delta[0], 0.5, epsilon = 1e-9);
}
