//! Large-deflection cantilever under a vertical dead tip load, `α = PL²/EI` from 1 to 10:
//! tip deflection, axial shortening and tip rotation against the elastica, and the rate at which
//! the finite-element error falls with the number of elements.
//!
//! Reference: the elastica `EI φ'' = −P x'`, `φ(0) = 0`, `φ'(L) = 0`, solved independently by
//! shooting with RK4 in [`crate::elastica`] (checked there against Mattiasson 1981).
//!
//! Extensibility: the beam has `EA L²/EI = 1e6` (inextensible for practical purposes). The
//! convergence study compares with the *extensible* elastica of the same `EA` (stretch
//! `1 + P sin φ/EA`), so that no modelling floor hides the discretisation error; the
//! extensible and inextensible references differ by at most `α c (1 + α)` with `c = EI/(EA L²)`
//! (the stretch itself moves the tip by `≤ ∫ε ≤ αc`; it lengthens the moment arm by as much,
//! which turns the tip by `≤ α · αc`), i.e. `≤ 1.1e-4` at α = 10 — asserted below.
//!
//! Tolerances: solver residual `1e-8 EI/L²` over a softest stiffness `~EI/L³` gives `≲ 1e-8` on
//! the tip. With the bowing measure (`AxialStrain::ChordWithBowing`) the element converges at
//! *fourth* order at the nodes (the cubic Hermite element is nodally exact in the linear theory,
//! and the bowing term keeps the chord-to-arc relation exact to `O(h⁴)`), measured slopes
//! 3.9–5.5; the order is asserted for it. The default arc-length measure has smaller errors on
//! every mesh (asserted), whose slope is not yet asymptotic on these meshes (2.6 at α = 5 from
//! n = 4 to 16, because its n = 4 error is already 15× smaller). The issue asks for second order or better; the
//! test asserts a slope ≥ 3.5, which a regression to the chord-only strain or an inconsistent
//! tangent would fail, and only over meshes whose errors are ≥ 100× the solver's error bound.
//!
//! The fast test covers α = 1 (n = 2, 4, 8), α = 5 and 10 (n = 4, 8, 16). The full study
//! (α = 1, 2, 5, 10 up to n = 32) runs with
//! `cargo test --release -p mikado-workspace --test reference -- --ignored elastica_cantilever`.

use crate::elastica::{cantilever_tip_load, cantilever_tip_load_extensible, CantileverTip};
use mikado_beam::AxialStrain;
use mikado_frame::{Cantilever, CantileverSolution};

fn fe(alpha: f64, n: usize) -> CantileverSolution {
    fe_with(alpha, n, AxialStrain::ChordWithBowing)
}

fn fe_with(alpha: f64, n: usize, measure: AxialStrain) -> CantileverSolution {
    let mut c = Cantilever::new(alpha, n);
    c.axial_strain = measure;
    c.steps = (alpha.ceil() as usize).max(4);
    let s = c.solve().unwrap();
    assert!(s.failure.is_none(), "α = {alpha}, n = {n}: {:?}", s.failure);
    s
}

/// The three tip errors.
fn error(s: &CantileverSolution, r: &CantileverTip) -> [f64; 3] {
    [
        (s.tip_deflection - r.deflection).abs(),
        (s.tip_shortening - r.shortening).abs(),
        (s.tip_rotation - r.rotation).abs(),
    ]
}

/// Least-squares slope of `log e` against `log n`.
fn slope(ns: &[usize], es: &[f64]) -> f64 {
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = es.iter().map(|e| e.ln()).collect();
    let m = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / m, ys.iter().sum::<f64>() / m);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

const C: f64 = 1e-6; // EI/(EA L²) of the default Cantilever

fn study(cases: &[(f64, &[usize])]) {
    for &(alpha, ns) in cases {
        let r = cantilever_tip_load_extensible(alpha, C);
        let inext = cantilever_tip_load(alpha);
        let bound = alpha * C * (1.0 + alpha);
        let d = error_tip(&r, &inext);
        assert!(
            d.iter().all(|&e| e <= bound),
            "α = {alpha}: extensibility {d:?} > {bound}"
        );
        let mut errs = [Vec::new(), Vec::new(), Vec::new()];
        for &n in ns {
            let s = fe(alpha, n);
            let e = error(&s, &r);
            // The default arc-length measure equals the bowing term to second order; they differ
            // at O(φ⁴) per element. Its worst tip error is no larger than the bowing term's on
            // every mesh (observed 0.7× at α = 1 down to 1/15 at α = 5, n = 4), and each tip
            // quantity is within 3× of it (the shortening at α = 1 is 2.0–2.4× larger: the
            // deflection and the rotation gain more). Slack 1e-8: the solver's tip error bound.
            let arc = error(&fe_with(alpha, n, AxialStrain::ArcLength), &r);
            let worst = |v: &[f64; 3]| v.iter().fold(0.0_f64, |m, x| m.max(*x));
            assert!(
                worst(&arc) <= worst(&e) + 1e-8,
                "α = {alpha}, n = {n}: arc-length error {arc:?} vs bowing {e:?}"
            );
            for k in 0..3 {
                assert!(
                    arc[k] <= 3.0 * e[k] + 1e-8,
                    "α = {alpha}, n = {n}: arc-length error {arc:?} vs bowing {e:?}"
                );
            }
            eprintln!(
                "α = {alpha:4}, n = {n:3}: v/L = {:.8} (ref {:.8}), u/L = {:.8} (ref {:.8}), \
                 θ = {:.8} (ref {:.8}), errors {:.2e} {:.2e} {:.2e}, {} Newton iterations",
                s.tip_deflection,
                r.deflection,
                s.tip_shortening,
                r.shortening,
                s.tip_rotation,
                r.rotation,
                e[0],
                e[1],
                e[2],
                s.newton_iterations
            );
            for k in 0..3 {
                errs[k].push(e[k]);
            }
        }
        for (k, name) in ["deflection", "shortening", "rotation"].iter().enumerate() {
            // Fit only meshes whose error is ≥ 100 × the solver's tip error bound (residual
            // 1e-8 EI/L² over the softest stiffness 3EI/L³), so that the slope measures
            // discretisation, not solver tolerance; at least two of them.
            let (fit_n, fit_e): (Vec<usize>, Vec<f64>) = ns
                .iter()
                .zip(&errs[k])
                .filter(|(_, &e)| e > 3e-7)
                .map(|(&n, &e)| (n, e))
                .unzip();
            assert!(
                fit_n.len() >= 2,
                "α = {alpha}: {name} errors {:?} at the solver floor",
                errs[k]
            );
            let p = slope(&fit_n, &fit_e);
            eprintln!("α = {alpha}: {name} error slope {p:.3}");
            assert!(
                p <= -3.5,
                "α = {alpha}: {name} converges at order {} < 3.5",
                -p
            );
        }
    }
}

fn error_tip(a: &CantileverTip, b: &CantileverTip) -> [f64; 3] {
    [
        (a.deflection - b.deflection).abs(),
        (a.shortening - b.shortening).abs(),
        (a.rotation - b.rotation).abs(),
    ]
}

/// Fast subset: α = 1 with 2, 4, 8 elements; α = 5, 10 with 4, 8, 16.
#[test]
fn tip_converges_to_the_elastica_at_fourth_order() {
    study(&[(1.0, &[2, 4, 8]), (5.0, &[4, 8, 16]), (10.0, &[4, 8, 16])]);
}

/// Full study: α = 1, 2, 5, 10 up to 32 elements.
/// `cargo test --release -p mikado-workspace --test reference -- --ignored elastica_cantilever`
#[test]
#[ignore]
fn elastica_cantilever_full_convergence_study() {
    study(&[
        (1.0, &[2, 4, 8]),
        (2.0, &[2, 4, 8, 16]),
        (5.0, &[4, 8, 16, 32]),
        (10.0, &[4, 8, 16, 32]),
    ]);
}
