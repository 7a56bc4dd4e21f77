//! The thesis's incremental scheme against the exact (Newton) method at equal load steps, on the
//! large-deflection cantilever (α = PL²/EI = 2, 8 elements, `EA L²/EI = 1e6`).
//!
//! Reference: the converged Newton solution of the same mesh (equal to the elastica within
//! `2e-6`, see `elastica_cantilever`), so that only the time-stepping error is measured.
//!
//! Findings asserted here (the comparison issue 3 asks for):
//! - the thesis's scheme — the linear stiffness rotated to the current chord (eqs. 3.11–3.15,
//!   `FrameTangent::ThesisLinear`), one linear solve per increment, no equilibrium iterations
//!   (`Incremental::new`) — converges at first order in the step, but to a *different* path:
//!   its stiffness has no geometric part (the axial force and the end moments turning with the
//!   chord), so the Richardson limit of its tip deflection is ~11% off at α = 2;
//! - one Newton step per increment with the consistent tangent (`Incremental::with_correction`)
//!   converges to the right answer as the steps shrink;
//! - Newton converges at any step count to the solver tolerance.
//!
//! Tolerances: Richardson ratios of successive differences of a first-order scheme are
//! `2 + O(Δt)`: asserted within [1.7, 2.3] over 20 … 160 steps; the corrected scheme's error
//! falls below 1e-3 at 160 steps (measured 1.7e-5: it is second order once the steps are small
//! enough to keep the axial drift `EA Δψ²` below the load).

use mikado_core::{Dof, NodeId, Section};
use mikado_frame::{Cantilever, Frame, FrameLoads, FrameTangent};
use mikado_solve::{FaerLlt, Incremental, NoObserver, NonlinearSolver, Schedule, Stepper, System};

const N: usize = 8;
const ALPHA: f64 = 2.0;

fn incremental(tangent: FrameTangent, corrected: bool, steps: usize) -> f64 {
    let section = Section::new(1e6, 1.0).unwrap();
    let mut f = Frame::straight([0.0, 0.0], 0.0, 1.0, N, section).unwrap();
    f.set_scales(1.0, 1.0).unwrap();
    f.tangent = tangent;
    let tip = NodeId::new(N);
    let loads = FrameLoads::new()
        .clamp(NodeId::new(0))
        .load(tip, Dof::Uy, -ALPHA);
    let path = loads.build(&f).unwrap();
    let system = System::new(&f, Box::new(FaerLlt::new())).unwrap();
    let solver: Box<dyn NonlinearSolver> = if corrected {
        Box::new(Incremental::with_correction())
    } else {
        Box::new(Incremental::new())
    };
    let mut stepper = Stepper::new(
        system,
        solver,
        vec![0.0; 3 * (N + 1)],
        "load",
        Box::new(path),
        Schedule::linear(0.0, 1.0, steps).unwrap(),
    )
    .unwrap();
    let summary = stepper.run(&f, &mut NoObserver);
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    -stepper.state()[Frame::dof(tip, Dof::Uy)]
}

fn newton(steps: usize) -> f64 {
    let mut c = Cantilever::new(ALPHA, N);
    c.steps = steps;
    let s = c.solve().unwrap();
    assert!(s.failure.is_none(), "{:?}", s.failure);
    s.tip_deflection
}

#[test]
fn thesis_scheme_converges_at_first_order_to_a_path_without_geometric_stiffness() {
    let exact = newton(10);
    // Newton: independent of the step count to solver accuracy.
    assert!((newton(4) - exact).abs() < 1e-7);
    let steps = [20, 40, 80, 160];
    let v: Vec<f64> = steps
        .iter()
        .map(|&s| incremental(FrameTangent::ThesisLinear, false, s))
        .collect();
    for (s, vi) in steps.iter().zip(&v) {
        eprintln!("thesis incremental, {s} steps: v/L = {vi:.6} (Newton {exact:.6})");
    }
    for k in 0..v.len() - 2 {
        let ratio = (v[k] - v[k + 1]) / (v[k + 1] - v[k + 2]);
        assert!((1.7..2.3).contains(&ratio), "Richardson ratio {ratio}");
    }
    let limit = 2.0 * v[3] - v[2];
    let off = (limit - exact) / exact;
    eprintln!(
        "thesis incremental limit v/L = {limit:.5}: {:.1}% off",
        100.0 * off
    );
    assert!(
        off > 0.05,
        "the thesis scheme's limit {limit} is within 5% of {exact}"
    );
}

#[test]
fn corrected_incremental_scheme_converges_to_the_exact_path() {
    let exact = newton(10);
    let e80 = (incremental(FrameTangent::Consistent, true, 80) - exact).abs();
    let e160 = (incremental(FrameTangent::Consistent, true, 160) - exact).abs();
    eprintln!("corrected incremental: errors {e80:.2e} (80 steps), {e160:.2e} (160 steps)");
    assert!(e160 < e80 && e160 < 1e-3, "errors {e80}, {e160}");
}
