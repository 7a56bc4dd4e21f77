//! Cantilever under a small tip load: deflection `PL³/(3EI)` and rotation `PL²/(2EI)` with one
//! element.
//!
//! Reference: linear Euler–Bernoulli beam theory (e.g. Timoshenko & Gere). The cubic Hermite
//! element reproduces the exact cubic deflection of a tip-loaded cantilever, so one element is
//! exact in the linear limit; what remains is
//! - the geometric nonlinearity: relative `O(α²)` with `α = PL²/EI = 1e-4`, i.e. `~1e-9`
//!   (the elastica's first correction to `v` is `−(α²/…)`, a few percent of `α²`);
//! - extensibility: the axial force is `O(α²)` as well, and with `EA L²/EI = 1e6` its shortening
//!   is negligible;
//! - the solver tolerance: residual `≤ 1e-12 EI/L²` over a stiffness `≥ 3EI/L³` gives an error
//!   `≤ 1e-12 L`, i.e. `3e-8` relative to `v = α L/3`.
//!
//! Hence the relative tolerance 1e-6 (the sum of the above, with margin).

use mikado_core::{Dof, NodeId, Section};
use mikado_frame::{Frame, FrameLoads, FrameTangent};
use mikado_solve::{
    FaerLlt, Incremental, LinearLoadPath, NewtonSettings, NoObserver, Schedule, Stepper, System,
};

const ALPHA: f64 = 1e-4;

fn frame() -> Frame {
    let section = Section::new(1e6, 1.0).unwrap();
    let mut f = Frame::straight([0.0, 0.0], 0.0, 1.0, 1, section).unwrap();
    f.set_scales(1.0, 1.0).unwrap();
    f
}

fn loads() -> FrameLoads {
    FrameLoads::new()
        .clamp(NodeId::new(0))
        .load(NodeId::new(1), Dof::Uy, -ALPHA)
}

#[test]
fn one_element_gives_pl3_over_3ei() {
    let f = frame();
    let newton = NewtonSettings {
        residual_tol: 1e-12,
        ..NewtonSettings::default()
    };
    let mut stepper = f
        .stepper(&loads(), Schedule::linear(0.0, 1.0, 1).unwrap(), newton)
        .unwrap();
    let summary = stepper.run(&f, &mut NoObserver);
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let x = stepper.state();
    let tip = NodeId::new(1);
    let v = -x[Frame::dof(tip, Dof::Uy)];
    let theta = -x[Frame::dof(tip, Dof::Rz)];
    let (v_ref, theta_ref) = (ALPHA / 3.0, ALPHA / 2.0);
    assert!(
        ((v - v_ref) / v_ref).abs() < 1e-6,
        "v = {v}, PL³/3EI = {v_ref}"
    );
    assert!(
        ((theta - theta_ref) / theta_ref).abs() < 1e-6,
        "θ = {theta}, PL²/2EI = {theta_ref}"
    );
    // Newton on a nearly linear problem: one or two iterations.
    assert!(summary.iterations <= 3, "{} iterations", summary.iterations);
}

/// The thesis's incremental scheme (linear stiffness rotated to the current chord, one linear
/// solve, no equilibrium iterations) is exactly the linear solution in one step: same reference,
/// tolerance from round-off of one 6×6 solve (1e-12 relative, with margin).
#[test]
fn thesis_incremental_scheme_gives_the_linear_solution() {
    let mut f = frame();
    f.tangent = FrameTangent::ThesisLinear;
    let path: LinearLoadPath = loads().build(&f).unwrap();
    let system = System::new(&f, Box::new(FaerLlt::new())).unwrap();
    let mut stepper = Stepper::new(
        system,
        Box::new(Incremental::new()),
        vec![0.0; 6],
        "load",
        Box::new(path),
        Schedule::linear(0.0, 1.0, 1).unwrap(),
    )
    .unwrap();
    stepper.settings.predictor = mikado_solve::Predictor::None;
    let summary = stepper.run(&f, &mut NoObserver);
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let v = -stepper.state()[Frame::dof(NodeId::new(1), Dof::Uy)];
    let v_ref = ALPHA / 3.0;
    assert!(
        ((v - v_ref) / v_ref).abs() < 1e-12,
        "v = {v}, PL³/3EI = {v_ref}"
    );
}
