//! Snap-through of a shallow von Mises truss built of beams: displacement control passes the
//! limit point on the analytic curve; load control beyond the limit load either fails with a
//! status naming the step, or lands on an equilibrium of the far branch — never on a wrong
//! answer.
//!
//! Reference: the two-bar (von Mises) truss, modelled by symmetry as one bar from a pin at
//! `(0, 0)` to the apex at `(1, h)`, `h = 0.1`, the apex sliding vertically (`ux = 0`) and free to
//! rotate (a hinge). With the apex displaced down by `w`, the bar length is
//! `l(w) = √(1 + (h − w)²)`, the axial force `N = EA (l − l0)/l0` and the vertical load on the
//! apex `P(w) = −N (h − w)/l`: it rises to a limit `P_max` at `w_lim ≈ h (1 − 1/√3)`, falls to 0
//! at `w = h`, is negative until `w = 2h` (the mirrored position), then grows again.
//!
//! The bar is two beam elements with `EI/EA = 1e-2`: its Euler load `π² EI/l² ≈ 0.1 EA` is 20
//! times the largest compression `≈ 0.005 EA`, so it stays straight (no bending, no bowing) and
//! the beam model reproduces the truss exactly. Tolerances are the solver's: residual
//! `1e-12 EA`, so loads agree to `1e-10 EA`, i.e. `≲ 1e-6 P_max` with `P_max ≈ 2·10⁻⁴ EA`.

use mikado_core::{Dof, NodeId, Section};
use mikado_frame::{Frame, FrameLoads};
use mikado_solve::{NewtonSettings, NoObserver, Schedule, Status};

const H: f64 = 0.1;

fn truss() -> Frame {
    let section = Section::new(1.0, 1e-2).unwrap();
    let mut f = Frame::straight([0.0, 0.0], H.atan(), (1.0 + H * H).sqrt(), 2, section).unwrap();
    f.set_scales(1e-2, 1.0).unwrap();
    f
}

fn apex() -> NodeId {
    NodeId::new(2)
}

fn supports() -> FrameLoads {
    FrameLoads::new().pin(NodeId::new(0)).fix(apex(), Dof::Ux)
}

/// The truss's load–deflection curve.
fn p_of_w(w: f64) -> f64 {
    let l0 = (1.0 + H * H).sqrt();
    let l = (1.0 + (H - w) * (H - w)).sqrt();
    let n = (l - l0) / l0;
    -n * (H - w) / l
}

/// The limit point by golden-section search on `[0, h]` (P is unimodal there).
fn limit() -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (0.0, H);
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if p_of_w(c) > p_of_w(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let w = 0.5 * (a + b);
    (w, p_of_w(w))
}

fn newton() -> NewtonSettings {
    NewtonSettings {
        residual_tol: 1e-10,
        increment_tol: 1e-10,
        ..NewtonSettings::default()
    }
}

#[test]
fn displacement_control_passes_the_limit_point() {
    let frame = truss();
    let (w_lim, p_max) = limit();
    let w_end = 2.5 * H;
    let loads = supports().prescribe(apex(), Dof::Uy, -w_end);
    let mut stepper = frame
        .stepper(&loads, Schedule::linear(0.0, 1.0, 25).unwrap(), newton())
        .unwrap();
    let uy = Frame::dof(apex(), Dof::Uy);
    let (mut p_seen_max, mut p_seen_min) = (f64::NEG_INFINITY, f64::INFINITY);
    while !stepper.is_finished() {
        let report = stepper.step(&frame, &mut NoObserver);
        assert!(report.is_success(), "{:?}", report.failure());
        let w = -stepper.state()[uy];
        // The load that holds the apex: P = −∂E/∂uy (no external force there).
        let p = -stepper.reactions(&frame).unwrap()[uy];
        assert!(
            (p - p_of_w(w)).abs() < 1e-6 * p_max,
            "w = {w}: P = {p}, truss {}",
            p_of_w(w)
        );
        // The bar stays straight: the mid node is on the chord.
        let x = stepper.state();
        let (a, m, b) = (
            frame.position(x, NodeId::new(0)),
            frame.position(x, NodeId::new(1)),
            frame.position(x, apex()),
        );
        let cross = (b[0] - a[0]) * (m[1] - a[1]) - (b[1] - a[1]) * (m[0] - a[0]);
        assert!(cross.abs() < 1e-9, "bar bent at w = {w}");
        if w <= 2.0 * H {
            p_seen_max = p_seen_max.max(p);
            p_seen_min = p_seen_min.min(p);
        }
    }
    eprintln!("P range seen: {p_seen_min:e} .. {p_seen_max:e}, P_max = {p_max:e}");
    // Between the two stress-free positions the path went over the limit load and into the
    // negative (snapping) branch.
    assert!(p_seen_max <= p_max * (1.0 + 1e-6) && p_seen_max > 0.9 * p_max);
    assert!(p_seen_min < -0.9 * p_max, "min P = {p_seen_min}");
    eprintln!("limit point: w = {w_lim:.6}, P_max = {p_max:.6e}; min P = {p_seen_min:.3e}");
}

#[test]
fn load_control_beyond_the_limit_fails_clearly_or_lands_on_the_far_branch() {
    let frame = truss();
    let (w_lim, p_max) = limit();
    let factor = 1.2;
    let loads = supports().load(apex(), Dof::Uy, -factor * p_max);
    let mut stepper = frame
        .stepper(&loads, Schedule::linear(0.0, 1.0, 10).unwrap(), newton())
        .unwrap();
    let uy = Frame::dof(apex(), Dof::Uy);
    // The first step whose load exceeds the limit load: t = 0.9 > 1/1.2.
    let first_beyond = 9;
    while !stepper.is_finished() {
        let report = stepper.step(&frame, &mut NoObserver);
        let w = -stepper.state()[uy];
        let t = stepper.load_parameter();
        // Whatever happened, the kept state is an equilibrium at its load.
        assert!(
            (p_of_w(w) - t * factor * p_max).abs() < 1e-6 * p_max,
            "state at t = {t} (w = {w}) is not on the truss curve"
        );
        if let Some(failure) = report.failure() {
            eprintln!("load control: {failure}");
            assert_eq!(failure.step, first_beyond, "{failure}");
            assert!(!matches!(failure.status, Status::Converged));
            // Kept at the last converged load, below the limit, on the near branch.
            assert!(
                failure.t * factor <= 1.0 + 1e-9 && w < w_lim + 1e-9,
                "{failure}"
            );
            assert!(failure.to_string().contains("step 9"), "{failure}");
            return;
        }
        if report.step < first_beyond {
            assert!(
                w < w_lim,
                "step {}: w = {w} beyond the limit point",
                report.step
            );
        } else {
            // A converged step beyond the limit load can only be on the far branch.
            assert!(
                w > 2.0 * H,
                "step {}: converged to w = {w} below the far branch",
                report.step
            );
            eprintln!(
                "load control: step {} snapped to the far branch, w = {w}",
                report.step
            );
        }
    }
}
