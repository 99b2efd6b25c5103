//! Tests of the contact module; helpers shared by them live here.
//!
//! Finite-difference checks follow one pattern: central differences of the gradient
//! (truncation O(h²), rounding O(ε/h): h = 1e-6 on unit-size patches gives agreement
//! near 1e-9) and second differences of the value (O(h²) against O(ε/h²): h = 1e-4
//! gives about 1e-7).

mod bench;
mod gap;
mod qp;
mod search;

use super::vec3::{add, cross, norm, scale, Vec3};

/// xorshift64* generator: reproducible random numbers without a dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) | 1)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        lo + (hi - lo) * (bits as f64 / (1u64 << 53) as f64)
    }

    pub fn vec3(&mut self, k: f64) -> Vec3 {
        [self.range(-k, k), self.range(-k, k), self.range(-k, k)]
    }
}

/// A warped unit-size quad: a rotated, sheared square with its corners lifted out of
/// plane by `twist` (the bilinear patch is then curved, b_12 = n·h ≠ 0).
pub fn curved_patch(rng: &mut Rng, twist: f64) -> [Vec3; 4] {
    let (e1, e2) = ([1.0, rng.range(-0.2, 0.2), 0.1], [rng.range(-0.2, 0.2), 1.0, -0.1]);
    let n = cross(e1, e2);
    let n = scale(1.0 / norm(n), n);
    let corners = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let lift = [twist, -twist, twist, -twist];
    let origin = rng.vec3(2.0);
    std::array::from_fn(|a| {
        let [s, t] = corners[a];
        let p = add(scale(0.5 * s, e1), scale(0.5 * t, e2));
        add(add(add(origin, p), scale(lift[a], n)), rng.vec3(0.05))
    })
}

/// u = (x_s, x0..x3) as a flat vector and back.
pub fn flatten(xs: Vec3, nodes: &[Vec3; 4]) -> [f64; 15] {
    std::array::from_fn(|j| if j < 3 { xs[j] } else { nodes[j / 3 - 1][j % 3] })
}

pub fn unflatten(u: &[f64; 15]) -> (Vec3, [Vec3; 4]) {
    let node = |k: usize| [u[3 * k], u[3 * k + 1], u[3 * k + 2]];
    (node(0), [node(1), node(2), node(3), node(4)])
}
