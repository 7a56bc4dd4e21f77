//! The 2-DOF model problem of [`crate::conditioning`]: the liquid plus linear springs on U1 and
//! U2 (a stand-in for the network's box stiffness) under a prescribed shear-free force
//! F = [F1, F2, 0].
//!
//! `E(U) = E_liq(U) + ½ s1 U1² + ½ s2 U2² − F1 U1 − F2 U2`.
//!
//! The penalty solution is found by Newton with the solver's linear algebra (Jacobi scaling and
//! an unpivoted LDLᵀ), the exact incompressible solution by Newton on the reduced 1-DOF problem
//! U2 = g(U1), and the multiplier p* by [`incompressible_pressure`].

use crate::{
    area_error, incompressible_pressure, AreaConstraint, AxisBc, PenaltyLiquid, ReferenceBox,
    THESIS_BULK_MODULUS,
};

const S: [f64; 2] = [1.0, 0.5];
const F: [f64; 2] = [0.4, 0.1];
const F0: f64 = 0.01;

fn reference() -> ReferenceBox {
    ReferenceBox::new(4.0, 4.0).unwrap()
}

struct Solution {
    q: [f64; 3],
    iterations: usize,
    hessian: [[f64; 2]; 2],
    gradient: [f64; 2],
}

fn total(liq: &PenaltyLiquid, q: [f64; 3], f: [f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
    let e = liq.eval(q).unwrap();
    let g = [
        e.grad[0] + S[0] * q[0] - f[0],
        e.grad[1] + S[1] * q[1] - f[1],
    ];
    let h = [
        [e.hess[0][0] + S[0], e.hess[0][1]],
        [e.hess[1][0], e.hess[1][1] + S[1]],
    ];
    (g, h)
}

/// Newton from U = 0 with Jacobi scaling and LDLᵀ under the force F.
fn solve_penalty(k: f64) -> Solution {
    newton(k, [0.0; 3], F)
}

/// Newton from `q` under the force `f`, with Jacobi scaling and LDLᵀ, stopping when the update is
/// below 1e-15 of the box size (the displacements' own resolution is ε·|U| ≈ 1e-17 L).
fn newton(k: f64, mut q: [f64; 3], f: [f64; 2]) -> Solution {
    let liq = PenaltyLiquid::new(k, F0, reference()).unwrap();
    for it in 1..=50 {
        let (g, h) = total(&liq, q, f);
        let d = [1.0 / h[0][0].sqrt(), 1.0 / h[1][1].sqrt()];
        let a = [[1.0, d[0] * h[0][1] * d[1]], [d[1] * h[1][0] * d[0], 1.0]];
        let b = [-d[0] * g[0], -d[1] * g[1]];
        // LDLᵀ of the scaled 2 × 2.
        let d1 = a[0][0];
        let l10 = a[1][0] / d1;
        let d2 = a[1][1] - l10 * l10 * d1;
        assert!(d1 > 0.0 && d2 > 0.0, "k = {k}: pivots {d1} {d2}");
        let y1 = b[0];
        let y2 = b[1] - l10 * y1;
        let x2 = y2 / d2;
        let x1 = y1 / d1 - l10 * x2;
        let du = [d[0] * x1, d[1] * x2];
        q[0] += du[0];
        q[1] += du[1];
        if du[0].hypot(du[1]) <= 1e-15 * 4.0 {
            let (gradient, hessian) = total(&liq, q, f);
            return Solution {
                q,
                iterations: it,
                hessian,
                gradient,
            };
        }
    }
    panic!("k = {k}: Newton did not converge in 50 iterations");
}

/// The exact constrained minimiser and its multiplier p*.
fn solve_incompressible() -> ([f64; 3], f64) {
    let r = reference();
    let c = AreaConstraint::eliminate_u2(r);
    let mut x = 0.0;
    for _ in 0..50 {
        let [g, g1, g2] = c.derivatives(x).unwrap();
        let r1 = S[0] * x - F[0] + (S[1] * g - F[1]) * g1;
        let t = S[0] + S[1] * g1 * g1 + (S[1] * g - F[1]) * g2;
        let dx = -r1 / t;
        x += dx;
        if dx.abs() <= 1e-16 {
            break;
        }
    }
    let q = c.complete([x, 0.0, 0.0]).unwrap();
    let p = incompressible_pressure(
        q,
        r,
        [S[0] * q[0], S[1] * q[1]],
        AxisBc::Force(F[0]),
        AxisBc::Force(F[1]),
    )
    .unwrap()
    .pressure;
    (q, p)
}

fn eig2(h: [[f64; 2]; 2]) -> (f64, f64) {
    let m = 0.5 * (h[0][0] + h[1][1]);
    let r = (0.25 * (h[0][0] - h[1][1]).powi(2) + h[0][1] * h[1][0]).sqrt();
    (m - r, m + r)
}

/// The area error of the penalty solution falls as 1/k, towards the first-order prediction
/// εv ≈ −p* A0/c = −p*/(k(1 − f0)) with the exact multiplier p*.
///
/// Tolerances: the expansion εv(k) = a1/k + a2/k² + … makes r(k) = εv/(−p* A0/c) − 1 = O(1/k);
/// the test measures the constant at k = 1e4 (where rounding is negligible, |εv| ≈ 5e-6) and
/// checks that the ratio of errors one decade apart is 10 within 5 %, and that every k ≥ 1e3
/// obeys |r| ≤ 1.1 C/k + 1e-6. The 1e-6 is the rounding floor of εv at the largest k: |εv| ≈
/// 2e-11 while U1, U2 ≈ 0.1 are only resolved to ε|U| ≈ 2e-17, i.e. 1e-6 relative.
#[test]
fn penalty_area_error_falls_as_one_over_k() {
    let (q_exact, p_star) = solve_incompressible();
    assert!(area_error(q_exact, reference()).abs() <= 1e-15);
    // Outward pull on a liquid that resists: the liquid is in tension.
    assert!(p_star < 0.0, "p* = {p_star}");
    let r = reference();
    let ks = [1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, THESIS_BULK_MODULUS];
    let mut errs = Vec::new();
    for &k in &ks {
        let sol = solve_penalty(k);
        let liq = PenaltyLiquid::new(k, F0, r).unwrap();
        let ev = liq.volumetric_strain(sol.q).unwrap();
        let predicted = -p_star * r.area() / liq.coefficient();
        errs.push((k, ev / predicted - 1.0));
        // The penalty solution tends to the constrained one: |U − U*| = O(1/k).
        let du = (sol.q[0] - q_exact[0]).hypot(sol.q[1] - q_exact[1]);
        assert!(du <= 50.0 / k, "k = {k}: |U − U*| = {du}");
        // The penalty's pressure tends to p*.
        let p = liq.stress(sol.q).unwrap().pressure;
        assert!(
            (p - p_star).abs() <= 50.0 / k + 1e-6 * p_star.abs(),
            "k = {k}: p {p} vs {p_star}"
        );
    }
    let c = errs[1].1.abs() * errs[1].0;
    assert!(c > 0.0);
    for w in errs.windows(2).take(3) {
        let ratio = w[0].1 / w[1].1;
        let expected = w[1].0 / w[0].0;
        assert!(
            (ratio / expected - 1.0).abs() < 0.05,
            "error ratio {ratio} between k = {} and {}",
            w[0].0,
            w[1].0
        );
    }
    for &(k, e) in &errs {
        assert!(
            e.abs() <= 1.1 * c / k + 1e-6,
            "k = {k}: relative deviation {e}, C = {c}"
        );
    }
}

/// k = 2.15e9 breaks neither the conditioning nor the convergence: Newton with Jacobi scaling and
/// LDLᵀ converges from U = 0 (a cold start with a soft step of 0.28 L: 12 iterations measured,
/// because each soft update δ leaves an area error ≈ (δ/l)² that the next iteration removes;
/// 20 allowed), the soft-direction residual is at rounding level, and the condition number grows
/// linearly in k (κ ≈ λk/s_t with s_t the stiffness along the constant-area direction), not
/// faster.
#[test]
fn huge_bulk_modulus_converges_and_conditioning_is_linear_in_k() {
    let sol = solve_penalty(THESIS_BULK_MODULUS);
    assert!(sol.iterations <= 20, "{} iterations", sol.iterations);
    let (lx, ly) = (4.0 + sol.q[0], 4.0 + sol.q[1]);
    // Soft (constant-area) direction t ∝ [lx, −ly]: its residual is a sum of O(1) terms,
    // rounding ≈ 1e-15; the stiff direction's residual is at the floor c ε |εi| / l of
    // `conditioning` (≈ 3.4e10 · 1.1e-16 · 0.1 / 4 ≈ 1e-7).
    let tn = lx.hypot(ly);
    let soft = (sol.gradient[0] * lx - sol.gradient[1] * ly) / tn;
    assert!(soft.abs() <= 1e-12, "soft residual {soft}");
    assert!(
        sol.gradient[0].hypot(sol.gradient[1]) <= 1e-6,
        "residual {:?}",
        sol.gradient
    );
    // Area kept to ≈ |p*|/((1 − f)k) ≈ 5e-11 at this k (1/k law above).
    assert!(area_error(sol.q, reference()).abs() <= 1e-10);

    let kappa = |k: f64| {
        let s = solve_penalty(k);
        let (lo, hi) = eig2(s.hessian);
        assert!(lo > 0.0, "k = {k}: indefinite tangent");
        let d = [1.0 / s.hessian[0][0].sqrt(), 1.0 / s.hessian[1][1].sqrt()];
        let scaled = [
            [1.0, d[0] * s.hessian[0][1] * d[1]],
            [d[1] * s.hessian[1][0] * d[0], 1.0],
        ];
        let (slo, shi) = eig2(scaled);
        (hi / lo, shi / slo)
    };
    let (k6, k6s) = kappa(1e6);
    let (k9, k9s) = kappa(THESIS_BULK_MODULUS);
    let growth = THESIS_BULK_MODULUS / 1e6;
    // Linear growth in k, to O(1/k) and the rounding of the small eigenvalue of a matrix of
    // size k (relative ε κ ≈ 1e-6 at κ ≈ 1e10).
    assert!((k9 / k6 / growth - 1.0).abs() < 1e-3, "κ ratio {}", k9 / k6);
    // Jacobi scaling does not remove it (it is physical), it stays linear too.
    assert!(
        (k9s / k6s / growth - 1.0).abs() < 1e-3,
        "scaled κ ratio {}",
        k9s / k6s
    );
    // κ ≈ λk / s_t with s_t = tᵀ diag(s) t / |t|² (geometric terms O(p/l²) ≈ 1 %).
    let liq = PenaltyLiquid::new(THESIS_BULK_MODULUS, F0, reference()).unwrap();
    let s_t = (S[0] * lx * lx + S[1] * ly * ly) / (tn * tn);
    let predicted = liq.stiff_eigenvalue() / s_t;
    assert!(
        (k9 / predicted - 1.0).abs() < 0.1,
        "κ {k9} vs λk/s_t {predicted}"
    );
}

/// Quasi-static stepping (50 steps of the force up to 3 F, each from the last converged state, as
/// the load stepper does): every step converges, and the thesis's k costs at most twice the
/// Newton iterations of a moderate k = 1e4 (measured: 5 per step at k = 1e4, 6 at 1e6, 8 at
/// k = 2.15e9, with the 1e-15 L update criterion). The end states agree to O(1/k).
#[test]
fn stepping_at_huge_bulk_modulus_costs_few_extra_iterations() {
    let ramp = |k: f64| {
        let mut q = [0.0; 3];
        let mut iterations = 0;
        for step in 1..=50 {
            let t = 3.0 * step as f64 / 50.0;
            let sol = newton(k, q, [F[0] * t, F[1] * t]);
            q = sol.q;
            iterations += sol.iterations;
        }
        (q, iterations as f64 / 50.0)
    };
    let (q4, it4) = ramp(1e4);
    let (q9, it9) = ramp(THESIS_BULK_MODULUS);
    assert!(
        it9 <= 2.0 * it4,
        "mean iterations {it9} at k = 2.15e9 vs {it4} at k = 1e4"
    );
    // Large strains (ε1 ≈ 0.17, ε2 ≈ −0.17): the area is still kept to O(1/k).
    assert!(q9[0] > 0.7 && q9[1] < -0.6, "{q9:?}");
    assert!(area_error(q9, reference()).abs() <= 1e-9);
    assert!((q4[0] - q9[0]).abs() <= 50.0 / 1e4);
}
