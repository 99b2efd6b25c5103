//! Preconditioned MINRES (Paige & Saunders) for a symmetric, possibly indefinite K̃ with
//! a symmetric positive definite preconditioner M (here: the shifted Cholesky factor,
//! M = K̃ + s W). It minimises |K̃ y − b| in the M⁻¹ norm over the Krylov space of
//! M⁻¹K̃; with M⁻¹K̃ = I except for the few modes the shift moved (eigenvalues λ/(λ + s w)),
//! it converges in a handful of iterations to the exact K̃⁻¹ b.

/// Solve K̃ y = b; `apply` computes K̃ v, `precondition` replaces its argument by M⁻¹ of
/// it. Stops at a relative preconditioned residual `tol` or after `max_iter`.
pub fn minres(
    b: &[f64],
    apply: &mut dyn FnMut(&[f64], &mut [f64]),
    precondition: &mut dyn FnMut(&mut [f64]),
    tol: f64,
    max_iter: usize,
) -> Vec<f64> {
    let n = b.len();
    let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
    let mut x = vec![0.0; n];
    let mut r1 = b.to_vec();
    let mut y = b.to_vec();
    precondition(&mut y);
    let beta1 = dot(&r1, &y).max(0.0).sqrt();
    if beta1 == 0.0 {
        return x;
    }
    let mut r2 = r1.clone();
    let (mut oldb, mut beta, mut dbar, mut epsln, mut phibar) = (0.0, beta1, 0.0, 0.0, beta1);
    let (mut cs, mut sn) = (-1.0f64, 0.0f64);
    let (mut w, mut w2) = (vec![0.0; n], vec![0.0; n]);
    let mut v = vec![0.0; n];
    for itn in 1..=max_iter {
        v.iter_mut().zip(&y).for_each(|(vi, yi)| *vi = yi / beta);
        apply(&v, &mut y);
        if itn >= 2 {
            y.iter_mut().zip(&r1).for_each(|(yi, ri)| *yi -= beta / oldb * ri);
        }
        let alfa = dot(&v, &y);
        y.iter_mut().zip(&r2).for_each(|(yi, ri)| *yi -= alfa / beta * ri);
        std::mem::swap(&mut r1, &mut r2);
        r2.copy_from_slice(&y);
        precondition(&mut y);
        oldb = beta;
        beta = dot(&r2, &y).max(0.0).sqrt();
        let oldeps = epsln;
        let delta = cs * dbar + sn * alfa;
        let gbar = sn * dbar - cs * alfa;
        epsln = sn * beta;
        dbar = -cs * beta;
        let gamma = gbar.hypot(beta).max(f64::EPSILON);
        (cs, sn) = (gbar / gamma, beta / gamma);
        let phi = cs * phibar;
        phibar *= sn;
        for i in 0..n {
            let w1 = w2[i];
            w2[i] = w[i];
            w[i] = (v[i] - oldeps * w1 - delta * w2[i]) / gamma;
            x[i] += phi * w[i];
        }
        if phibar <= tol * beta1 || beta == 0.0 {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::minres;

    #[test]
    fn solves_an_indefinite_system_preconditioned_by_a_shifted_diagonal() {
        // K = diag(−0.5, 1, 2, …, 9) + a coupling; M = |diag| + 1 (SPD).
        let n = 10;
        let k = |i: usize, j: usize| {
            let d = if i == 0 { -0.5 } else { i as f64 };
            if i == j {
                d
            } else if i.abs_diff(j) == 1 {
                0.1
            } else {
                0.0
            }
        };
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let mut apply = |v: &[f64], out: &mut [f64]| {
            for i in 0..n {
                out[i] = (0..n).map(|j| k(i, j) * v[j]).sum();
            }
        };
        let mut pre = |r: &mut [f64]| r.iter_mut().enumerate().for_each(|(i, x)| *x /= k(i, i).abs() + 1.0);
        let x = minres(&b, &mut apply, &mut pre, 1e-14, 100);
        let mut kx = vec![0.0; n];
        apply(&x, &mut kx);
        for i in 0..n {
            assert!((kx[i] - b[i]).abs() < 1e-10, "row {i}: {} vs {}", kx[i], b[i]);
        }
    }
}
