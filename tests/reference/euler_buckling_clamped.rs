//! Euler buckling of a clamped–clamped column: the critical load `P_cr = 4π² EI/L²` within 1%
//! with 4 elements, and the post-buckling path from a tiny imperfection along the elastica.
//!
//! References: Euler; the post-buckled elastica (Timoshenko & Gere, *Theory of Elastic
//! Stability*, §2.7): the clamped column is four quarter-waves of the pinned one, so with
//! `k = sin(θ0/2)`, θ0 the rotation at the inflection points `x = L/4, 3L/4`,
//! `P/P_cr = (2K(k)/π)²` and the mid-span deflection (relative to the ends) is `δ = kL/K(k)`
//! ([`crate::elastica`]).
//!
//! Critical load: as for the pinned column, bisection on `P` for the loss of positive
//! definiteness of the tangent at the straight equilibrium (`LLᵀ` pivot failure). Four elements
//! resolve the symmetric mode with two elements per half-wave; the cubic element's estimate is
//! `1.0075 P_cr` (an `O(h⁴)` error with `h = L/4`), within the 1%.

use crate::elastica::buckled_column;
use mikado_core::{Dof, NodeId};
use mikado_frame::{Frame, FrameLoads};
use mikado_solve::{NewtonSettings, NoObserver, Schedule};
use std::f64::consts::PI;

use crate::column;

/// A column with node positions offset laterally by `imperfection · (1 − cos 2πx)/2` (the first
/// clamped mode).
fn column(n: usize, imperfection: f64) -> Frame {
    column::column(n, |x| imperfection * 0.5 * (1.0 - (2.0 * PI * x).cos()))
}

fn supports(n: usize) -> FrameLoads {
    FrameLoads::new()
        .clamp(NodeId::new(0))
        .fix(NodeId::new(n), Dof::Uy)
        .fix(NodeId::new(n), Dof::Rz)
}

fn critical_load(n: usize) -> f64 {
    column::critical_load(n, &supports(n), 4.0 * PI * PI)
}

#[test]
fn critical_load_within_one_percent_with_four_elements() {
    let pcr = 4.0 * PI * PI;
    let p4 = critical_load(4);
    let ratio = p4 / pcr;
    eprintln!("clamped, 4 elements: P_cr,h / P_cr = {ratio:.6}");
    assert!((ratio - 1.0).abs() < 0.01, "P_cr,4/P_cr = {ratio}");
    // Upper bound (Rayleigh–Ritz) improving with refinement at O(h⁴): 8 elements are 16× closer.
    let p8 = critical_load(8);
    assert!(p4 > p8 && p8 > pcr * (1.0 - 1e-6), "P4 = {p4}, P8 = {p8}");
    assert!(
        (p8 / pcr - 1.0) < (ratio - 1.0) / 8.0,
        "P8/Pcr = {}",
        p8 / pcr
    );
}

/// Post-buckling path from an imperfection `1e-5 L`, 16 elements, under displacement control
/// of the end shortening up to `0.3 L` (through the bifurcation at `P_cr L/EA ≈ 1e-5 L` and far
/// into the post-buckled range, θ0 up to ≈ 90°). At each checkpoint the rotation at the quarter point (an inflection point) θ0 gives the
/// elastica's load ratio, end shortening and mid-span deflection, which are compared with the
/// reaction, the prescribed shortening and the computed deflection.
///
/// Tolerances (per half-wave the mesh is 8 elements in both column tests): discretisation
/// `O(h⁴)` at the nodes (see `elastica_cantilever`), measured ≲ 1e-4; imperfection
/// `O(δ0/δ) ≤ 1e-5/0.1`; extensibility: the axial strain `P/EA ≤ 1e-4` adds that much
/// shortening and changes `P` by a relative `O(P/EA)`. Asserted: 2e-3 on the load ratio and the
/// shortening, 2e-3 on `δ/L`.
#[test]
fn post_buckling_follows_the_elastica() {
    let n = 16;
    let frame = column(n, 1e-5);
    let pcr = 4.0 * PI * PI;
    let d_max = 0.3;
    let end_ux = Frame::dof(NodeId::new(n), Dof::Ux);
    let loads = supports(n).prescribe(NodeId::new(n), Dof::Ux, -d_max);
    let shortenings = [
        0.0, 1e-5, 2e-5, 5e-5, 1e-4, 3e-4, 1e-3, 3e-3, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3,
    ];
    let ts: Vec<f64> = shortenings.iter().map(|d| d / d_max).collect();
    let newton = NewtonSettings {
        residual_tol: 1e-8,
        increment_tol: 1e-6,
        max_iterations: 100,
        ..NewtonSettings::default()
    };
    let mut stepper = frame
        .stepper(&loads, Schedule::from_values(ts).unwrap(), newton)
        .unwrap();
    let mut checked = 0;
    while !stepper.is_finished() {
        let report = stepper.step(&frame, &mut NoObserver);
        assert!(report.is_success(), "{:?}", report.failure());
        let x = stepper.state().to_vec();
        let delta = -x[end_ux];
        if delta < 0.01 {
            continue;
        }
        let p = -stepper.reactions(&frame).unwrap()[end_ux];
        let theta0 = x[Frame::dof(NodeId::new(n / 4), Dof::Rz)].abs();
        let mid = x[Frame::dof(NodeId::new(n / 2), Dof::Uy)].abs();
        let r = buckled_column(theta0);
        eprintln!(
            "Δ/L = {delta:.3}: θ0 = {theta0:.5}, P/Pcr = {:.6} (elastica {:.6}), Δ elastica {:.6}, \
             δ/L = {mid:.6} (elastica {:.6})",
            p / pcr,
            r.load_ratio,
            r.shortening,
            r.deflection
        );
        assert!(
            (r.load_ratio - p / pcr).abs() < 2e-3,
            "at Δ = {delta}: P/Pcr = {}",
            p / pcr
        );
        assert!((r.shortening - delta).abs() < 2e-3, "at Δ = {delta}: {r:?}");
        assert!(
            (r.deflection - mid).abs() < 2e-3,
            "at Δ = {delta}: δ = {mid}"
        );
        checked += 1;
    }
    assert_eq!(checked, 7);
}
