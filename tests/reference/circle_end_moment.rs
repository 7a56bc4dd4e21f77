//! An end moment `M = 2π EI/L` rolls a cantilever into a full circle: the tip returns to the
//! root with a tip rotation of `2π`.
//!
//! Reference: pure bending of the inextensible elastica; the curvature is `M/EI = 2π/L`
//! everywhere, so the beam is a circle of radius `R = L/(2π)` centred at `(0, R)`.
//!
//! What the elements must get right: total rotations beyond π (the chord-rotation branch follows
//! the nodal rotations), and the kinematics of a constant-moment state. With a constant moment
//! every element carries the same local rotations `φ_b = −φ_a` and no axial force, so the chords
//! form a regular polygon whose turning angles add up to exactly `2π`: the tip closes onto the
//! root to solver accuracy for any `n`. The nodes lie on a circle whose radius differs from `R`
//! by the chord-to-arc ratio: `O(1/n²)` with the chord strain alone, `O(1/n⁴)` with the bowing
//! term of the default strain measure (`l = l0 (1 − φ²/6 + …)` with `φ = π/n`).
//!
//! Tolerances: solver residual `1e-8 EI/L²` over the softest stiffness `~EI/L³` → tip closure
//! and rotations `≲ 1e-7`; asserted `1e-6`. Radius: with `x = π/n`, each chord is `l = l0 (1 − x²/6)` (zero axial force), so the
//! polygon's circumradius is `R_n = l/(2 sin x) = R (1 − x²/6) x/sin x = R (1 − x⁴/120 + …)`, with
//! its centre at `(0, R_n)`; a node's distance from `(0, R)` is then within `2|R_n − R| ≈ R x⁴/60`
//! of `R`. The bound used, `R x⁴/10`, leaves room for the next terms.

use mikado_core::{Dof, NodeId, Section};
use mikado_frame::{Frame, FrameLoads};
use mikado_solve::{NewtonSettings, NoObserver, Schedule};
use std::f64::consts::PI;

fn roll_up(n: usize, steps: usize) -> (Frame, Vec<f64>, usize) {
    let section = Section::new(1e6, 1.0).unwrap();
    let mut frame = Frame::straight([0.0, 0.0], 0.0, 1.0, n, section).unwrap();
    frame.set_scales(1.0, 1.0).unwrap();
    let tip = NodeId::new(n);
    let loads = FrameLoads::new()
        .clamp(NodeId::new(0))
        .load(tip, Dof::Rz, 2.0 * PI);
    let newton = NewtonSettings {
        residual_tol: 1e-8,
        increment_tol: 1e-6,
        ..NewtonSettings::default()
    };
    let mut stepper = frame
        .stepper(&loads, Schedule::linear(0.0, 1.0, steps).unwrap(), newton)
        .unwrap();
    let summary = stepper.run(&frame, &mut NoObserver);
    assert!(summary.failure.is_none(), "n = {n}: {:?}", summary.failure);
    let x = stepper.state().to_vec();
    (frame, x, summary.iterations)
}

fn check(n: usize) {
    let (frame, x, iterations) = roll_up(n, 8);
    let tip = NodeId::new(n);
    let p = frame.position(&x, tip);
    let theta = x[Frame::dof(tip, Dof::Rz)];
    eprintln!(
        "n = {n}: tip at ({:.3e}, {:.3e}), θ = {theta:.12}, {iterations} Newton iterations",
        p[0], p[1]
    );
    assert!(p[0].hypot(p[1]) < 1e-6, "tip not back at the root: {p:?}");
    assert!((theta - 2.0 * PI).abs() < 1e-6, "tip rotation {theta}");
    let r = 1.0 / (2.0 * PI);
    let mut worst: f64 = 0.0;
    for i in 0..=n {
        let q = frame.position(&x, NodeId::new(i));
        worst = worst.max((q[0].hypot(q[1] - r) - r).abs());
        // Node rotations follow the tangent of the circle: θ_i = 2π s_i / L.
        let th = x[Frame::dof(NodeId::new(i), Dof::Rz)];
        assert!(
            (th - 2.0 * PI * i as f64 / n as f64).abs() < 1e-6,
            "node {i}: θ = {th}"
        );
    }
    let bound = (PI / n as f64).powi(4) / 10.0 * r;
    eprintln!("n = {n}: radius error {worst:.3e} (bound {bound:.3e})");
    assert!(
        worst <= bound,
        "n = {n}: radius error {worst:e} > {bound:e}"
    );
}

#[test]
fn end_moment_rolls_a_full_circle() {
    for n in [4, 8, 16] {
        check(n);
    }
}
