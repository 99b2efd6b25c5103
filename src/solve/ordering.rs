//! Fill-reducing ordering for the Cholesky factor: geometric nested dissection on the
//! mesh nodes.
//!
//! **Why.** The wall is a thin sheet (a tube, an outflow tract) and the balloon a second
//! sheet inside it, joined by contact. AMD's factor of the 60,000-hex tube holds 609
//! entries per column (notes/benchmarks.md). Nested dissection (George 1973) cuts the
//! sheet into halves by a small separator, orders the halves first and the separator
//! last, and recurses; on a 2-D sheet of N nodes the work is O(N^1.5), against N² for a
//! band of width √N. Measured: this simple version holds 16 % more entries than AMD at
//! 60k but in larger supernodes, and factors 1.8× faster (`AUTO_NESTED_DISSECTION`).
//!
//! **Cut.** A node set is split at the median of its coordinate along the axis of its
//! bounding box's largest extent (positions of the nodes at the start); the separator is
//! the smaller of the two sides' boundary sets {v on one side with a graph neighbour on
//! the other}. Graph: nodes joined by an off-diagonal entry of the matrix pattern
//! (elements and contact couplings). Sets of at most `LEAF_NODES` nodes are not cut.
//!
//! **Unknowns** are ordered node by node (the 3 dofs of a node stay together, so the
//! factor's supernodes follow the mesh); the result is a permutation `new → old` of the
//! equations with its inverse.

use crate::model::Model;
use crate::solve::linear::LowerPattern;

/// `OrderingChoice::Auto` takes nested dissection from this many unknowns up. Measured
/// (notes/benchmarks.md): on the 60,000-hex tube (223,500 unknowns) its numeric factor is
/// 1.8× faster than AMD's in the same run (13.4 against 24.3 s; the factor holds 16 % more
/// entries, but in larger supernodes); on the 2,880-hex tube (13,000) and the coarse
/// test 3 (8,448) AMD is as fast or faster.
pub const AUTO_NESTED_DISSECTION: usize = 50_000;

/// Which ordering the solver uses (`solver.ordering`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrderingChoice {
    #[default]
    Auto,
    Amd,
    NestedDissection,
}

impl OrderingChoice {
    /// From the problem file's name for it (validated there).
    pub fn from_name(name: &str) -> Option<OrderingChoice> {
        match name {
            "auto" => Some(OrderingChoice::Auto),
            "amd" => Some(OrderingChoice::Amd),
            "nested_dissection" => Some(OrderingChoice::NestedDissection),
            _ => None,
        }
    }

    /// Whether `n` unknowns get nested dissection.
    pub fn nested_dissection(self, n: usize) -> bool {
        match self {
            OrderingChoice::Auto => n >= AUTO_NESTED_DISSECTION,
            OrderingChoice::Amd => false,
            OrderingChoice::NestedDissection => true,
        }
    }
}

/// Node sets up to this size are ordered as they come (the dense leaf blocks are small
/// against the separators above them).
const LEAF_NODES: usize = 24;

/// A permutation of the equations: `forward[new] = old`, `inverse[old] = new`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ordering {
    pub forward: Vec<usize>,
    pub inverse: Vec<usize>,
}

/// Nested-dissection ordering of a model's equations, its nodes at their start positions.
pub fn for_model(model: &Model, pattern: &LowerPattern) -> Ordering {
    let mut node_of = vec![0; pattern.n];
    for (dof, eq) in model.dofs.equation.iter().enumerate() {
        if let Some(i) = eq {
            node_of[*i] = dof / 3;
        }
    }
    nested_dissection(pattern, &node_of, &model.start)
}

/// Nested-dissection ordering of the equations of `pattern`; `node_of[eq]` is the mesh
/// node of each equation and `coordinates[node]` its position.
pub fn nested_dissection(pattern: &LowerPattern, node_of: &[usize], coordinates: &[[f64; 3]]) -> Ordering {
    let graph = NodeGraph::new(pattern, node_of, coordinates.len());
    let nodes: Vec<usize> = (0..coordinates.len())
        .filter(|&v| !graph.equations[v].is_empty())
        .collect();
    let mut order = Vec::with_capacity(nodes.len());
    let mut side = vec![Side::None; coordinates.len()];
    dissect(&graph, coordinates, nodes, &mut side, &mut order);
    let forward: Vec<usize> = order.iter().flat_map(|&v| graph.equations[v].iter().copied()).collect();
    let mut inverse = vec![0; forward.len()];
    for (new, &old) in forward.iter().enumerate() {
        inverse[old] = new;
    }
    Ordering { forward, inverse }
}

/// Node adjacency and the equations of each node.
struct NodeGraph {
    neighbours: Vec<Vec<usize>>,
    equations: Vec<Vec<usize>>,
}

impl NodeGraph {
    fn new(pattern: &LowerPattern, node_of: &[usize], n_nodes: usize) -> NodeGraph {
        let mut neighbours = vec![Vec::new(); n_nodes];
        let mut equations = vec![Vec::new(); n_nodes];
        for (eq, &v) in node_of.iter().enumerate() {
            equations[v].push(eq);
        }
        for c in 0..pattern.n {
            for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
                let (a, b) = (node_of[r], node_of[c]);
                if a != b {
                    neighbours[a].push(b);
                    neighbours[b].push(a);
                }
            }
        }
        for list in &mut neighbours {
            list.sort_unstable();
            list.dedup();
        }
        NodeGraph { neighbours, equations }
    }
}

/// Which half of the current cut a node is in (scratch, reset after each cut).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    None,
    Low,
    High,
}

/// Append the order of `nodes` to `order`: low half, high half, then their separator.
fn dissect(graph: &NodeGraph, x: &[[f64; 3]], mut nodes: Vec<usize>, side: &mut [Side], order: &mut Vec<usize>) {
    if nodes.len() <= LEAF_NODES {
        order.extend(nodes);
        return;
    }
    let axis = widest_axis(x, &nodes);
    nodes.sort_unstable_by(|&a, &b| x[a][axis].total_cmp(&x[b][axis]).then(a.cmp(&b)));
    let (low, high) = nodes.split_at(split_index(x, &nodes, axis));
    low.iter().for_each(|&v| side[v] = Side::Low);
    high.iter().for_each(|&v| side[v] = Side::High);
    let boundary = |set: &[usize], other: Side| -> Vec<bool> {
        set.iter()
            .map(|&v| graph.neighbours[v].iter().any(|&w| side[w] == other))
            .collect()
    };
    let (low_boundary, high_boundary) = (boundary(low, Side::High), boundary(high, Side::Low));
    let count = |b: &[bool]| b.iter().filter(|&&on| on).count();
    let (cut_low, flags) = if count(&low_boundary) <= count(&high_boundary) {
        (true, low_boundary)
    } else {
        (false, high_boundary)
    };
    let cut_set = if cut_low { low } else { high };
    let separator: Vec<usize> = cut_set
        .iter()
        .zip(&flags)
        .filter(|(_, &f)| f)
        .map(|(&v, _)| v)
        .collect();
    let rest: Vec<usize> = cut_set
        .iter()
        .zip(&flags)
        .filter(|(_, &f)| !f)
        .map(|(&v, _)| v)
        .collect();
    let (low, high) = if cut_low {
        (rest, high.to_vec())
    } else {
        (low.to_vec(), rest)
    };
    nodes.iter().for_each(|&v| side[v] = Side::None);
    // Each half holds at most ⌈n/2⌉ < n nodes, so the recursion ends; an empty separator
    // (halves not joined) or an empty half (a strip one node thick) needs no special case.
    dissect(graph, x, low, side, order);
    dissect(graph, x, high, side, order);
    order.extend(separator);
}

/// Where to cut `nodes` (sorted along `axis`): at the median, moved to the edge of the
/// median's plane, so that a layer of nodes at one coordinate (a ring of a generated
/// tube) is not split between the halves; each half of such a layer would make the other
/// half's boundary two layers thick.
fn split_index(x: &[[f64; 3]], nodes: &[usize], axis: usize) -> usize {
    let coordinate = |k: usize| x[nodes[k]][axis];
    let n = nodes.len();
    let tol = 1e-9 * (coordinate(n - 1) - coordinate(0)).abs().max(f64::MIN_POSITIVE);
    let median = coordinate(n / 2);
    let below = nodes.partition_point(|&v| x[v][axis] < median - tol);
    if below > 0 {
        return below;
    }
    let through = nodes.partition_point(|&v| x[v][axis] <= median + tol);
    if through < n {
        through
    } else {
        n / 2
    }
}

/// The axis (0, 1, 2) along which the nodes' bounding box is widest.
fn widest_axis(x: &[[f64; 3]], nodes: &[usize]) -> usize {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in nodes {
        for c in 0..3 {
            lo[c] = lo[c].min(x[v][c]);
            hi[c] = hi[c].max(x[v][c]);
        }
    }
    (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::linear::SparseCholesky;

    /// The 9-point graph of a k × k grid of nodes with 3 unknowns each (a sheet of
    /// membrane elements), unit spacing, plus its nodes' coordinates.
    fn grid(k: usize) -> (LowerPattern, Vec<usize>, Vec<[f64; 3]>) {
        let node = |i: usize, j: usize| i * k + j;
        let mut entries = Vec::new();
        for i in 0..k {
            for j in 0..k {
                for (di, dj) in [(0, 1), (1, 0), (1, 1), (1, usize::MAX)] {
                    let (ni, nj) = (i + di, j.wrapping_add(dj));
                    if ni < k && nj < k {
                        let (a, b) = (node(i, j), node(ni, nj));
                        for c in 0..3 {
                            for d in 0..3 {
                                let (r, s) = (3 * a + c, 3 * b + d);
                                entries.push((r.max(s), r.min(s)));
                            }
                        }
                    }
                }
                for c in 0..3 {
                    for d in 0..c {
                        entries.push((3 * node(i, j) + c, 3 * node(i, j) + d));
                    }
                }
            }
        }
        let x = (0..k * k).map(|v| [(v / k) as f64, (v % k) as f64, 0.0]).collect();
        (
            LowerPattern::from_entries(3 * k * k, entries),
            (0..3 * k * k).map(|e| e / 3).collect(),
            x,
        )
    }

    /// Source: definition of a permutation. Goal: every equation appears once, `inverse`
    /// inverts `forward`, and the unknowns of a node stay consecutive.
    #[test]
    fn nested_dissection_is_a_permutation_keeping_nodes_together() {
        let (pattern, node_of, x) = grid(20);
        let o = nested_dissection(&pattern, &node_of, &x);
        let mut seen = vec![false; pattern.n];
        for (new, &old) in o.forward.iter().enumerate() {
            assert!(!seen[old], "equation {old} twice");
            seen[old] = true;
            assert_eq!(o.inverse[old], new);
        }
        assert!(seen.iter().all(|&s| s));
        for chunk in o.forward.chunks(3) {
            assert!(chunk.iter().all(|&e| node_of[e] == node_of[chunk[0]]), "{chunk:?}");
        }
    }

    /// Source: George (1973), nested dissection of a k × k grid: separators of O(k) nodes
    /// ordered last give O(N^1.5) work, against O(N²) for the row-by-row band.
    /// Goal: the factor's size with this ordering stays near AMD's (both near-optimal on
    /// grids) and far below a band's. Set-up: 40 × 40 grid, 9-point, 3 unknowns per node.
    /// Expected: within 1.5× of AMD (measured 1.06×; the band 1.86×); a separator ordered first, or a cut
    /// that misses the grid's lines, makes the factor several times larger.
    #[test]
    fn nested_dissection_fill_on_a_grid_is_near_amd() {
        let (pattern, node_of, x) = grid(40);
        let o = nested_dissection(&pattern, &node_of, &x);
        let nd = SparseCholesky::with_ordering(pattern.clone(), Some(&o)).factor_nnz();
        let amd = SparseCholesky::new(pattern.clone()).factor_nnz();
        let natural: Vec<usize> = (0..pattern.n).collect();
        let band = SparseCholesky::with_ordering(
            pattern,
            Some(&Ordering {
                forward: natural.clone(),
                inverse: natural,
            }),
        )
        .factor_nnz();
        eprintln!("nnz(L): nested dissection {nd}, AMD {amd}, band {band}");
        assert!(
            (nd as f64) < 1.5 * amd as f64,
            "nested dissection {nd} against AMD {amd}"
        );
    }

    /// Source: a factorisation's ordering changes its fill, never its solution. Goal: the
    /// solve with the nested-dissection factor reproduces A x = b. Expected: 1e-12 (an
    /// SPD grid Laplacian plus 4 I, condition number below 10).
    #[test]
    fn solve_with_nested_dissection_reproduces_the_right_hand_side() {
        let (pattern, node_of, x) = grid(15);
        let mut values = vec![0.0; pattern.row_idx.len()];
        for c in 0..pattern.n {
            for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                let r = pattern.row_idx[k];
                values[k] = if r == c {
                    12.0
                } else if node_of[r] != node_of[c] && r % 3 == c % 3 {
                    -1.0
                } else {
                    0.0
                };
            }
        }
        let truth: Vec<f64> = (0..pattern.n).map(|i| (0.3 * i as f64).cos()).collect();
        let mut b = vec![0.0; pattern.n];
        pattern.symmetric_mul(&values, &truth, &mut b);
        let o = nested_dissection(&pattern, &node_of, &x);
        let mut chol = SparseCholesky::with_ordering(pattern, Some(&o));
        chol.factor(&values).unwrap();
        chol.solve_in_place(&mut b);
        for (got, want) in b.iter().zip(&truth) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }
}
