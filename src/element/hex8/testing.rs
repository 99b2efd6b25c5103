//! Test scaffolding: structured hexahedral meshes, dense assembly and a Newton loop that
//! follows the α protocol of the module doc,
//!
//!   K* δx = f − r*  (free unknowns),   x ← x + δx,   α_e ← α_e − (a_e + A_e δx_e),
//!
//! with prescribed unknowns kept at their current values (δx = 0 there).

use super::{Formulation, Hex8, HexOut, WallMaterial, ALPHA};
use nalgebra::{DMatrix, DVector};

pub struct Mesh {
    pub nodes: Vec<[f64; 3]>,
    pub elements: Vec<[usize; 8]>,
    /// Grid index (i, j, k) of each node.
    pub grid: Vec<[usize; 3]>,
}

/// n[0] × n[1] × n[2] elements; node (i, j, k) sits at map(i/n0, j/n1, k/n2).
pub fn box_mesh(n: [usize; 3], map: impl Fn([f64; 3]) -> [f64; 3]) -> Mesh {
    let id = |i: usize, j: usize, k: usize| i + (n[0] + 1) * (j + (n[1] + 1) * k);
    let mut nodes = Vec::new();
    let mut grid = Vec::new();
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                nodes.push(map([
                    i as f64 / n[0] as f64,
                    j as f64 / n[1] as f64,
                    k as f64 / n[2] as f64,
                ]));
                grid.push([i, j, k]);
            }
        }
    }
    let mut elements = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                elements.push([
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ]);
            }
        }
    }
    Mesh { nodes, elements, grid }
}

pub struct Model {
    pub hexes: Vec<Hex8>,
    pub law: WallMaterial,
    pub x: Vec<[f64; 3]>,
    pub alpha: Vec<[f64; ALPHA]>,
}

impl Model {
    pub fn new(mesh: &Mesh, law: WallMaterial, formulation: Formulation) -> Model {
        let hexes: Vec<Hex8> = mesh
            .elements
            .iter()
            .enumerate()
            .map(|(e, &nodes)| Hex8::with_formulation(e, nodes, &mesh.nodes, formulation).unwrap())
            .collect();
        let n = hexes.len();
        Model {
            hexes,
            law,
            x: mesh.nodes.clone(),
            alpha: vec![[0.0; ALPHA]; n],
        }
    }

    fn assemble(&self, outs: &mut [HexOut]) -> (DVector<f64>, DMatrix<f64>) {
        let n = 3 * self.x.len();
        let mut r = DVector::zeros(n);
        let mut k = DMatrix::zeros(n, n);
        for (e, hex) in self.hexes.iter().enumerate() {
            let out = &mut outs[e];
            hex.energy_grad_hess(&hex.gather(&self.x), &self.alpha[e], &self.law, out)
                .unwrap();
            for a in 0..8 {
                for i in 0..3 {
                    let p = 3 * hex.nodes[a] + i;
                    r[p] += out.grad[3 * a + i];
                    for b in 0..8 {
                        for j in 0..3 {
                            k[(p, 3 * hex.nodes[b] + j)] += out.hess[3 * a + i][3 * b + j];
                        }
                    }
                }
            }
        }
        (r, k)
    }

    /// Newton to equilibrium with external nodal forces `force` (dead loads) and the unknowns
    /// marked in `fixed` held; stops when a step is below 1e-13 of the model size.
    /// Returns the number of iterations and the final residual on the free unknowns.
    pub fn solve(&mut self, fixed: &[bool], force: &[f64]) -> (usize, f64) {
        let size = self.x.iter().flat_map(|p| p.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
        let free: Vec<usize> = (0..fixed.len()).filter(|&p| !fixed[p]).collect();
        let mut outs = vec![HexOut::default(); self.hexes.len()];
        for it in 1..=30 {
            let (r, k) = self.assemble(&mut outs);
            let rhs = DVector::from_iterator(free.len(), free.iter().map(|&p| force[p] - r[p]));
            let kff = DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]);
            let dx_free = kff.lu().solve(&rhs).expect("singular stiffness");
            let mut dx = vec![0.0; fixed.len()];
            for (i, &p) in free.iter().enumerate() {
                dx[p] = dx_free[i];
            }
            for (n, p) in self.x.iter_mut().enumerate() {
                for i in 0..3 {
                    p[i] += dx[3 * n + i];
                }
            }
            for (e, hex) in self.hexes.iter().enumerate() {
                for m in 0..ALPHA {
                    let mut step = outs[e].alpha_residual[m];
                    for a in 0..8 {
                        for i in 0..3 {
                            step += outs[e].alpha_coupling[m][3 * a + i] * dx[3 * hex.nodes[a] + i];
                        }
                    }
                    self.alpha[e][m] -= step;
                }
            }
            let step = dx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if step <= 1e-13 * size {
                let (r, _) = self.assemble(&mut outs);
                let res = free.iter().map(|&p| (force[p] - r[p]).abs()).fold(0.0, f64::max);
                return (it, res);
            }
        }
        panic!("Newton did not converge");
    }
}
