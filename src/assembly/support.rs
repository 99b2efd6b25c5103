//! Assembly of the perivascular springs (`site::support`): each spring's 3×3 block sits
//! on its node's diagonal block, which every wall node already has in the pattern.

use super::{local_dofs, scatter_map, Assembled, SKIP};
use crate::model::Model;
use crate::site::support::Support;
use crate::solve::linear::LowerPattern;

/// The springs' free dofs and the 9 matrix positions of each node's block.
pub(super) struct SupportBlocks {
    dofs: Vec<[Option<usize>; 3]>,
    blocks: Vec<[usize; 9]>,
}

impl SupportBlocks {
    pub(super) fn new(model: &Model, support: &Support, pattern: &LowerPattern) -> SupportBlocks {
        let dofs: Vec<[Option<usize>; 3]> = support.nodes.iter().map(|&n| local_dofs::<3>(model, &[n])).collect();
        let blocks = dofs
            .iter()
            .map(|d| {
                let mut map = Vec::with_capacity(9);
                scatter_map(pattern, d, &mut map);
                std::array::from_fn(|k| map[k])
            })
            .collect();
        SupportBlocks { dofs, blocks }
    }

    /// Add Π_s, ∇Π_s and ∇²Π_s at positions `x` (reference `model.mesh.nodes`).
    pub(super) fn add(&self, model: &Model, support: &Support, x: &[[f64; 3]], out: &mut Assembled) {
        for (i, &node) in support.nodes.iter().enumerate() {
            let (e, g, h) = support.node_terms(i, x[node], model.mesh.nodes[node]);
            out.energy += e;
            for (p, dof) in self.dofs[i].iter().enumerate() {
                let Some(row) = dof else { continue };
                out.grad_energy[*row] += g[p];
                for q in 0..3 {
                    let pos = self.blocks[i][3 * p + q];
                    if pos != SKIP {
                        out.matrix[pos] += h[p][q];
                    }
                }
            }
        }
    }
}
