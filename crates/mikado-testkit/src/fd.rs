//! Dense evaluation of a [`Problem`] through its blocks, and the central-difference check of its
//! gradient and Hessian. Each caller states its own step and tolerances (and where they come
//! from); this module only does the arithmetic.

use mikado_solve::Problem;

/// Total energy `Σ_b E_b(x)` through the Problem trait (energy-only evaluations).
pub fn total_energy(p: &dyn Problem, x: &[f64]) -> f64 {
    (0..p.n_blocks())
        .map(|b| p.eval_block(b, x, None, None))
        .sum()
}

/// Energy, dense gradient and dense Hessian (`h[i][j]`) assembled from every block.
pub fn dense(p: &dyn Problem, x: &[f64]) -> (f64, Vec<f64>, Vec<Vec<f64>>) {
    let n = p.n_dofs();
    let mut g = vec![0.0; n];
    let mut h = vec![vec![0.0; n]; n];
    let mut e = 0.0;
    for b in 0..p.n_blocks() {
        let dofs = p.block_dofs(b).to_vec();
        let k = dofs.len();
        let mut gb = vec![0.0; k];
        let mut hb = vec![0.0; k * k];
        e += p.eval_block(b, x, Some(&mut gb), Some(&mut hb));
        for i in 0..k {
            g[dofs[i]] += gb[i];
            for j in 0..k {
                h[dofs[i]][dofs[j]] += hb[i + j * k];
            }
        }
    }
    (e, g, h)
}

/// Checks the gradient and Hessian of `p` at `x` against central differences with step `h` on
/// every unknown: `|fd − g_i| ≤ grad_tol`, `|fd − H_ji| ≤ hess_tol` (the difference of the
/// gradients), and that the assembled Hessian is exactly symmetric. Panics with the entry that
/// fails.
pub fn assert_fd_dense(p: &dyn Problem, x: &[f64], h: f64, grad_tol: f64, hess_tol: f64) {
    let (_, g, hess) = dense(p, x);
    for i in 0..x.len() {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[i] += h;
        xm[i] -= h;
        let fd = (total_energy(p, &xp) - total_energy(p, &xm)) / (2.0 * h);
        assert!(
            (fd - g[i]).abs() <= grad_tol,
            "dE/dx{i}: fd {fd} vs {}",
            g[i]
        );
        let (_, gp, _) = dense(p, &xp);
        let (_, gm, _) = dense(p, &xm);
        for j in 0..x.len() {
            let fd = (gp[j] - gm[j]) / (2.0 * h);
            assert!(
                (fd - hess[j][i]).abs() <= hess_tol,
                "H[{j}][{i}]: fd {fd} vs {}",
                hess[j][i]
            );
            assert_eq!(hess[i][j], hess[j][i], "H[{i}][{j}] is not symmetric");
        }
    }
}

/// Checks every block of `p` at `x` on its own: its unknowns are distinct, the energy-only and
/// gradient-only evaluations give the full one's energy and gradient bit for bit (which block
/// reuse in the assembly relies on), and the block gradient and Hessian
/// match central differences with the step `step(b)` on each of its unknowns to
/// `rel · (largest entry of the block's gradient, resp. Hessian) + abs`; the block Hessian is
/// symmetric to `1e-12` of its largest entry. The Hessian is differenced through gradient-only
/// evaluations, so those are checked too. Returns the first failure, in words (for
/// `proptest`'s `TestCaseError::fail` or a plain `unwrap`).
pub fn check_blocks(
    p: &dyn Problem,
    x: &[f64],
    step: impl Fn(usize) -> f64,
    rel: f64,
    abs: f64,
) -> Result<(), String> {
    let mut xp = x.to_vec();
    for b in 0..p.n_blocks() {
        let dofs = p.block_dofs(b).to_vec();
        let k = dofs.len();
        let mut sorted = dofs.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != k {
            return Err(format!("block {b} lists an unknown twice: {dofs:?}"));
        }
        let mut g = vec![0.0; k];
        let mut hm = vec![0.0; k * k];
        let e = p.eval_block(b, x, Some(&mut g), Some(&mut hm));
        let e_only = p.eval_block(b, x, None, None);
        let mut g_only = vec![0.0; k];
        let e_grad = p.eval_block(b, x, Some(&mut g_only), None);
        // Bit for bit: the assembler's block reuse serves energy and gradient passes from a
        // block evaluated with its Hessian (`Problem::eval_block`).
        if e.to_bits() != e_only.to_bits() || e.to_bits() != e_grad.to_bits() {
            return Err(format!(
                "block {b}: energy {e:e} with derivatives, {e_grad:e} with the gradient only, \
                 {e_only:e} without (must be the same bits)"
            ));
        }
        if g.iter()
            .zip(&g_only)
            .any(|(a, c)| a.to_bits() != c.to_bits())
        {
            return Err(format!(
                "block {b}: gradient {g:?} with the Hessian, {g_only:?} without (must be the \
                 same bits)"
            ));
        }
        let h = step(b);
        let gscale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let hscale = hm.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..k {
            let d = dofs[i];
            xp[d] = x[d] + h;
            let ep = p.eval_block(b, &xp, None, None);
            let mut gp = vec![0.0; k];
            p.eval_block(b, &xp, Some(&mut gp), None);
            xp[d] = x[d] - h;
            let em = p.eval_block(b, &xp, None, None);
            let mut gm = vec![0.0; k];
            p.eval_block(b, &xp, Some(&mut gm), None);
            xp[d] = x[d];
            let fd = (ep - em) / (2.0 * h);
            if (fd - g[i]).abs() > rel * gscale + abs {
                return Err(format!("block {b} grad[{i}] = {} vs FD {fd}", g[i]));
            }
            for j in 0..k {
                let fdh = (gp[j] - gm[j]) / (2.0 * h);
                let hji = hm[j + i * k];
                if (fdh - hji).abs() > rel * hscale + abs {
                    return Err(format!("block {b} hess[{j},{i}] = {hji} vs FD {fdh}"));
                }
                if (hji - hm[i + j * k]).abs() > 1e-12 * hscale + 1e-14 {
                    return Err(format!("block {b} hess[{j},{i}] ≠ hess[{i},{j}]"));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mikado_solve::Slot;

    /// One block `E = x0² x1` on two unknowns, with a Hessian entry off by `err`.
    struct Cubic {
        err: f64,
    }

    impl Problem for Cubic {
        fn n_dofs(&self) -> usize {
            2
        }
        fn n_blocks(&self) -> usize {
            1
        }
        fn block_dofs(&self, _b: usize) -> &[usize] {
            &[0, 1]
        }
        fn eval_block(&self, _b: usize, x: &[f64], grad: Slot<'_>, hess: Slot<'_>) -> f64 {
            let (a, b) = (x[0], x[1]);
            if let Some(g) = grad {
                g.copy_from_slice(&[2.0 * a * b, a * a]);
            }
            if let Some(h) = hess {
                h.copy_from_slice(&[2.0 * b + self.err, 2.0 * a, 2.0 * a, 0.0]);
            }
            a * a * b
        }
    }

    /// Central differences of a cubic with h = 1e-4: truncation h² E'''/6 ≈ 2e-9 for the
    /// gradient and exact (E'''' = 0) for the Hessian from gradients, plus rounding ≈ 1e-12; so
    /// 1e-6 passes the right derivatives, and a Hessian error of 1e-3 must be caught.
    #[test]
    fn the_checkers_pass_right_derivatives_and_catch_a_wrong_hessian() {
        let x = [0.7, -1.3];
        assert_eq!(
            check_blocks(&Cubic { err: 0.0 }, &x, |_| 1e-4, 0.0, 1e-6),
            Ok(())
        );
        let e = check_blocks(&Cubic { err: 1e-3 }, &x, |_| 1e-4, 0.0, 1e-6).unwrap_err();
        assert!(e.contains("hess[0,0]"), "{e}");
        assert_fd_dense(&Cubic { err: 0.0 }, &x, 1e-4, 1e-6, 1e-6);
        let wrong = std::panic::catch_unwind(|| {
            assert_fd_dense(&Cubic { err: 1e-3 }, &x, 1e-4, 1e-6, 1e-6)
        });
        assert!(wrong.is_err());
        assert!((total_energy(&Cubic { err: 0.0 }, &x) - 0.49 * -1.3).abs() < 1e-15);
    }
}
