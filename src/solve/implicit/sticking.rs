//! Tangential sticking (`site.contact.sticking`): each balloon node closed at the last
//! converged state is held there tangentially by
//!   Ψ_t = ½ k_t (x − a)ᵀ P (x − a),   P = I − n nᵀ,
//! a and n its position and contact normal at that state (held fixed until the next
//! anchoring), so Ψ_t is an exact quadratic potential within a solve:
//!   ∇Ψ_t = k_t P (x − a),   ∇²Ψ_t = k_t P.
//! For the path sensitivities the normals' change with the anchoring state is needed too:
//! `normal_derivatives` takes it by a central difference of the contact assembly along
//! the state's sensitivity direction.

use super::{Newton, State};

/// A closed slave held tangentially to where it was at the last anchor:
/// ½ k (x − a)ᵀ (I − n nᵀ) (x − a), n the contact normal there (held fixed).
#[derive(Debug, Clone, PartialEq)]
pub struct StickSpring {
    pub(crate) dofs: [Option<usize>; 3],
    pub(crate) node: usize,
    /// Index in `WallContact::slaves` (whose `sticking` gives k).
    pub(crate) slave: usize,
    pub(crate) anchor: [f64; 3],
    /// The contact normal n at the anchor (P = I − n nᵀ).
    pub(crate) normal: [f64; 3],
    pub(crate) k: f64,
}

impl StickSpring {
    /// k P d: the spring's force for a displacement d from the anchor (or its change for
    /// a change d of the node less the anchor's).
    pub(crate) fn force(&self, d: [f64; 3]) -> [f64; 3] {
        let n = self.normal;
        let n_d = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
        std::array::from_fn(|r| self.k * (d[r] - n[r] * n_d))
    }

    /// P's entry (r, c).
    fn projector(&self, r: usize, c: usize) -> f64 {
        f64::from(u8::from(r == c)) - self.normal[r] * self.normal[c]
    }
}

impl Newton<'_> {
    /// Hold every slave closed at the last assembly tangentially where it is at `state`
    /// (`site.contact.sticking`; none when it is 0): the springs of the next increment.
    pub fn anchor_sticking(&mut self, state: &State) {
        let (Some(term), Some(c)) = (&self.assembler.contact, &self.model.wall_contact) else {
            return;
        };
        if !c.sticks() {
            return;
        }
        let x = self.model.positions(&state.u);
        let model = self.model;
        self.sticking = term
            .slave_normals()
            .iter()
            .zip(&c.slaves)
            .zip(&c.sticking)
            .enumerate()
            .filter_map(|(slave, ((n, &s), &k))| {
                let n = (*n)?;
                Some(StickSpring {
                    dofs: std::array::from_fn(|a| model.dofs.equation[3 * s + a]),
                    node: s,
                    slave,
                    anchor: x[s],
                    normal: n,
                    k,
                })
            })
            .collect();
    }

    /// The springs anchored last (`anchor_sticking`), which act in the next solve.
    pub fn sticking_springs(&self) -> &[StickSpring] {
        &self.sticking
    }

    /// Install `springs` (anchored at an earlier state of a path) for the next assembly:
    /// the sensitivities replay a sticking path with the springs each state was solved with.
    pub fn set_sticking(&mut self, springs: Vec<StickSpring>) {
        self.sticking = springs;
    }

    /// Add Σ ½ k (x − a)ᵀ P (x − a) of the sticking springs (P = I − n nᵀ, held fixed, so
    /// the term is an exact quadratic potential) to the last assembly.
    pub(super) fn add_sticking(&mut self, x: &[[f64; 3]]) {
        let pattern = self.assembler.pattern();
        let a = &mut self.assembled;
        for s in &self.sticking {
            let d: [f64; 3] = std::array::from_fn(|c| x[s.node][c] - s.anchor[c]);
            let f = s.force(d);
            a.energy += 0.5 * (0..3).map(|c| f[c] * d[c]).sum::<f64>();
            for r in 0..3 {
                let Some(i) = s.dofs[r] else { continue };
                a.grad_energy[i] += f[r];
                for c in 0..3 {
                    let Some(j) = s.dofs[c] else { continue };
                    if i >= j {
                        if let Some(pos) = pattern.position(i, j) {
                            a.matrix[pos] += s.k * s.projector(r, c);
                        }
                    }
                }
            }
        }
    }

    /// Directional derivative of the closed slaves' contact normals at `state` (contact
    /// forces `forces`) along `direction` (free dofs), per slave (None where open): a
    /// central difference of the contact assembly at u ± ε·direction, the lumen's normals
    /// retaken at each, as the solver takes them at a converged state. ε moves no node by
    /// more than 1e-6 mm: truncation ~ε² of the normals' curvature scale, rounding
    /// ~1e-16/1e-6 of a unit vector. Leaves the assembler as a factor at `state` needs it
    /// re-made (`factor_at_with_contact` retakes everything).
    pub fn normal_derivatives(&mut self, state: &State, forces: &[f64], direction: &[f64]) -> Vec<Option<[f64; 3]>> {
        let largest = direction.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let n_slaves = forces.len();
        let slaves = self.assembler.contact.as_ref().map(|t| t.multipliers.len());
        if largest == 0.0 || slaves != Some(n_slaves) {
            return vec![None; n_slaves];
        }
        let eps = 1e-6 / largest;
        let mut normals_at = |sign: f64| {
            let moved = State {
                u: state.u.iter().zip(direction).map(|(u, d)| u + sign * eps * d).collect(),
                pressure: state.pressure,
            };
            if let Some(term) = &mut self.assembler.contact {
                term.multipliers.copy_from_slice(forces);
            }
            self.refresh_contact_pattern(&moved);
            self.assemble(&moved);
            self.assembler
                .contact
                .as_ref()
                .map(|t| t.slave_normals())
                .unwrap_or_default()
        };
        // The closed faces (a slave keeps its last patch near edges) are those of `state`.
        normals_at(0.0);
        let plus = normals_at(1.0);
        normals_at(0.0);
        let minus = normals_at(-1.0);
        plus.iter()
            .zip(&minus)
            .map(|(p, m)| {
                let (p, m) = (p.as_ref()?, m.as_ref()?);
                Some(std::array::from_fn(|c| (p[c] - m[c]) / (2.0 * eps)))
            })
            .collect()
    }
}
