//! Exact incompressibility: the constraint map and its derivatives, the BC plans, and the
//! pressure as the multiplier.

use super::{central_diff, square_box};
use crate::{
    area_error, incompressible_pressure, plan_incompressible, AreaConstraint, AxisBc,
    IncompressiblePlan, LiquidError, PenaltyLiquid, ReferenceBox, AREA_TOLERANCE,
};
use mikado_core::MacroDof;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// g' and g'' by central differences (h = 1e-5 l0): truncation h²|g'''|/6 with
    /// |g'''| = 6 i0 d0/li⁴ ≤ 6·16 d0/i0³ for li ≥ i0/2, i.e. ≲ 2e-9 d0/i0; rounding ≈
    /// ε|g|/h ≲ 1e-11 d0/i0. Tolerance 1e-7 d0/i0 (and d0/i0² for g'').
    /// The constraint holds to rounding: (1 + U1/lx0)(1 + U2/ly0) − 1 within 1e-15 (a few ulps;
    /// the issue asks for 1e-12 at every step).
    #[test]
    fn constraint_map_derivatives_and_area(
        lx0 in 0.5f64..8.0, ly0 in 0.5f64..8.0, s in -0.5f64..1.0, u12 in -3.0f64..3.0,
        eliminate_u1 in any::<bool>(),
    ) {
        let r = ReferenceBox::new(lx0, ly0).unwrap();
        let c = if eliminate_u1 { AreaConstraint::eliminate_u1(r) } else { AreaConstraint::eliminate_u2(r) };
        let (i0, d0) = if eliminate_u1 { (ly0, lx0) } else { (lx0, ly0) };
        prop_assert_eq!(c.independent().index() + c.dependent().index(), 1);
        let x = s * i0;
        let [g, g1, g2] = c.derivatives(x).unwrap();
        let h = 1e-5 * i0;
        let val = |q: [f64; 3]| c.value(q[0]).unwrap();
        let fd1 = central_diff(val, [x, 0.0, 0.0], 0, h);
        let fd2 = central_diff(|q| c.derivatives(q[0]).unwrap()[1], [x, 0.0, 0.0], 0, h);
        prop_assert!((fd1 - g1).abs() <= 1e-7 * d0 / i0, "g' {g1} fd {fd1}");
        prop_assert!((fd2 - g2).abs() <= 1e-7 * d0 / (i0 * i0), "g'' {g2} fd {fd2}");
        // g' = −l_dep / l_ind on the constraint.
        prop_assert!((g1 + (d0 + g) / (i0 + x)).abs() <= 1e-14 * d0 / i0);
        let mut q = [0.0, 0.0, u12];
        q[c.independent().index()] = x;
        let q = c.complete(q).unwrap();
        prop_assert_eq!(q[c.dependent().index()], g);
        prop_assert_eq!(q[2], u12);
        let product = (1.0 + q[0] / lx0) * (1.0 + q[1] / ly0) - 1.0;
        prop_assert!(product.abs() <= 1e-15, "area ratio − 1 = {product}");
        prop_assert!(area_error(q, r).abs() <= 1e-15);
    }

    /// The multiplier recovery on a model "network" E_net = ½ s1 U1² + ½ s2 U2² + a U1 U2 with
    /// applied forces on both axes: the constrained minimum (Newton on the reduced 1-DOF problem)
    /// satisfies F_net,i − p ∇c_i = F_ext,i on both axes with the recovered p (to the Newton
    /// tolerance, 1e-13 relative).
    #[test]
    fn pressure_is_the_multiplier(
        s1 in 0.5f64..3.0, s2 in 0.5f64..3.0, a in -0.05f64..0.05,
        f1 in -0.1f64..0.1, f2 in -0.1f64..0.1,
    ) {
        let r = ReferenceBox::new(2.0, 3.0).unwrap();
        let c = AreaConstraint::eliminate_u2(r);
        let net = |u1: f64, u2: f64| [s1 * u1 + a * u2, s2 * u2 + a * u1];
        let mut x = 0.0;
        for _ in 0..50 {
            let [g, g1, g2] = c.derivatives(x).unwrap();
            let fnet = net(x, g);
            let r1 = fnet[0] - f1 + (fnet[1] - f2) * g1;
            let t = s1 + 2.0 * a * g1 + s2 * g1 * g1 + (fnet[1] - f2) * g2;
            prop_assert!(t > 0.0);
            x -= r1 / t;
            if r1.abs() < 1e-15 { break; }
        }
        let q = c.complete([x, 0.0, 0.0]).unwrap();
        let fnet = net(q[0], q[1]);
        let s = incompressible_pressure(q, r, fnet, AxisBc::Force(f1), AxisBc::Force(f2)).unwrap();
        let (lx, ly) = (2.0 + q[0], 3.0 + q[1]);
        let scale = 1.0 + f1.abs() + f2.abs();
        prop_assert!((fnet[0] - s.pressure * ly - f1).abs() <= 1e-13 * scale);
        prop_assert!((fnet[1] - s.pressure * lx - f2).abs() <= 1e-13 * scale);
        // Total stress on a force-free axis is the applied stress: σ1_total = F1/ly.
        let total = s.add_to([fnet[0] / ly, fnet[1] / lx, 0.0]);
        prop_assert!((total[0] - f1 / ly).abs() <= 1e-13 * scale);
        prop_assert!((total[1] - f2 / lx).abs() <= 1e-13 * scale);
    }
}

#[test]
fn plans_for_the_four_bc_sets_of_section_4_3() {
    let r = square_box();
    let free = AxisBc::Force(0.0);
    let fixed = AxisBc::Prescribed(0.0);
    // fixed: U1 = U2 = 0 keeps the area by itself.
    assert_eq!(
        plan_incompressible(fixed, fixed, r).unwrap(),
        IncompressiblePlan::BoxPrescribed
    );
    // free: F1 = F2 = 0 → U2 = g(U1), U1 free.
    let p = plan_incompressible(free, free, r)
        .unwrap()
        .constraint()
        .unwrap();
    assert_eq!(
        (p.dependent(), p.independent()),
        (MacroDof::U2, MacroDof::U1)
    );
    // free-x: F1 = 0, U2 = 0 → U1 = h(U2); tension along e2 (§5.3) likewise.
    let p = plan_incompressible(free, fixed, r)
        .unwrap()
        .constraint()
        .unwrap();
    assert_eq!(p.dependent(), MacroDof::U1);
    let p = plan_incompressible(free, AxisBc::Prescribed(0.4), r)
        .unwrap()
        .constraint()
        .unwrap();
    assert_eq!(p.dependent(), MacroDof::U1);
    // free-y: U1 = 0, F2 = 0 → U2 = g(U1).
    let p = plan_incompressible(fixed, free, r)
        .unwrap()
        .constraint()
        .unwrap();
    assert_eq!(p.dependent(), MacroDof::U2);
    // Both prescribed: allowed only on the constraint.
    let u1 = 1.0;
    let u2 = AreaConstraint::eliminate_u2(r).value(u1).unwrap();
    assert_eq!(
        plan_incompressible(AxisBc::Prescribed(u1), AxisBc::Prescribed(u2), r).unwrap(),
        IncompressiblePlan::BoxPrescribed
    );
    let e = plan_incompressible(AxisBc::Prescribed(0.0), AxisBc::Prescribed(-0.4), r).unwrap_err();
    match e {
        LiquidError::InconsistentPrescription {
            ratio, tolerance, ..
        } => {
            assert!((ratio - 0.9).abs() < 1e-15);
            assert_eq!(tolerance, AREA_TOLERANCE);
        }
        other => panic!("unexpected {other}"),
    }
    assert!(e.to_string().contains("U1") && e.to_string().contains("U2"));
    // A prescribed value that inverts the box.
    let e = plan_incompressible(AxisBc::Prescribed(-4.0), free, r).unwrap_err();
    assert!(matches!(
        e,
        LiquidError::BoxNotPositive {
            dof: MacroDof::U1,
            ..
        }
    ));
    let e = AreaConstraint::eliminate_u2(r)
        .derivatives(f64::NAN)
        .unwrap_err();
    assert!(e.to_string().contains("U1"));
}

/// With the box prescribed the pressure is undetermined and reported as 0; with one free axis
/// it is the force balance of that axis.
#[test]
fn pressure_with_prescribed_axes() {
    let r = square_box();
    let s = incompressible_pressure(
        [0.0; 3],
        r,
        [0.3, 0.2],
        AxisBc::Prescribed(0.0),
        AxisBc::Prescribed(0.0),
    )
    .unwrap();
    assert_eq!(s.pressure, 0.0);
    assert_eq!(s.add_to([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
    // free-x: F1 = 0, U2 prescribed → p = F1_net/ly, and σ1_total = 0.
    let q = AreaConstraint::eliminate_u1(r)
        .complete([0.0, -0.4, 0.0])
        .unwrap();
    let ly = 3.6;
    let s = incompressible_pressure(
        q,
        r,
        [0.3, 0.2],
        AxisBc::Force(0.0),
        AxisBc::Prescribed(-0.4),
    )
    .unwrap();
    assert!((s.pressure - 0.3 / ly).abs() < 1e-16);
    assert!(s.add_to([0.3 / ly, 0.0, 0.0])[0].abs() < 1e-16);
    let e = incompressible_pressure(
        q,
        r,
        [f64::NAN, 0.0],
        AxisBc::Force(0.0),
        AxisBc::Force(0.0),
    )
    .unwrap_err();
    assert!(e.to_string().contains("F1_net"));
}

/// Cross-check of the two models: the penalty pressure at a state with a tiny volume change
/// equals c εv/A, and the incompressible multiplier of the same force balance equals it as k → ∞
/// (tested on the 2-DOF model in `model_problem`); here just the consistency of signs: a
/// network pulling inwards (F_net > 0) gives p > 0 in both.
#[test]
fn pressure_sign_agrees_between_models() {
    let r = square_box();
    let s = incompressible_pressure(
        [0.0; 3],
        r,
        [0.1, 0.1],
        AxisBc::Force(0.0),
        AxisBc::Force(0.0),
    )
    .unwrap();
    assert!(s.pressure > 0.0);
    let pen = PenaltyLiquid::new(1e6, 0.0, r).unwrap();
    // Equilibrium of the penalty with the same pull: c εv/l = −0.1 → εv < 0 → p > 0.
    let ev = -0.1 * 4.0 / pen.coefficient();
    let u = 4.0 * (ev / 2.0).exp_m1();
    assert!(pen.stress([u, u, 0.0]).unwrap().pressure > 0.0);
}

/// One constraint map for a whole loading (thesis ch. 6: pre-strain ε2 = −0.1 with F1 = 0, then
/// shear at a fixed box): U1 = h(U2) serves both stages.
#[test]
fn plans_for_multi_stage_loadings() {
    use crate::plan_stages;
    let r = square_box();
    let u2 = 4.0 * ((-0.1f64).exp() - 1.0);
    let pre_then_shear = [
        (AxisBc::Force(0.0), AxisBc::Prescribed(u2)),
        (AxisBc::Hold, AxisBc::Hold),
    ];
    let c = plan_stages(&pre_then_shear, r)
        .unwrap()
        .constraint()
        .unwrap();
    assert_eq!(c.dependent(), MacroDof::U1);
    // Shear at a free box only: U2 = g(U1).
    let free = [(AxisBc::Force(0.0), AxisBc::Force(0.0))];
    assert_eq!(
        plan_stages(&free, r)
            .unwrap()
            .constraint()
            .unwrap()
            .dependent(),
        MacroDof::U2
    );
    // Free-x (F1 = 0, U2 held) after free: U1 = h(U2) for both.
    let mixed = [
        (AxisBc::Force(0.0), AxisBc::Force(0.0)),
        (AxisBc::Force(0.0), AxisBc::Hold),
    ];
    assert_eq!(
        plan_stages(&mixed, r)
            .unwrap()
            .constraint()
            .unwrap()
            .dependent(),
        MacroDof::U1
    );
    // Free-x then free-y cannot share one map.
    let clash = [
        (AxisBc::Force(0.0), AxisBc::Hold),
        (AxisBc::Hold, AxisBc::Force(0.0)),
    ];
    let e = plan_stages(&clash, r).unwrap_err();
    assert!(
        matches!(
            e,
            LiquidError::IncompatibleStages {
                first: 0,
                second: 1,
                ..
            }
        ),
        "{e}"
    );
    // Holding one and driving the other changes the area.
    let e = plan_stages(&[(AxisBc::Hold, AxisBc::Prescribed(0.1))], r).unwrap_err();
    assert_eq!(e, LiquidError::HeldAndDriven { stage: 0 });
    assert!(e.to_string().contains("stage 0"));
    // A fixed box throughout: nothing to eliminate.
    let fixed = [
        (AxisBc::Hold, AxisBc::Hold),
        (AxisBc::Prescribed(0.0), AxisBc::Prescribed(0.0)),
    ];
    assert_eq!(
        plan_stages(&fixed, r).unwrap(),
        IncompressiblePlan::BoxPrescribed
    );
    let e = plan_stages(&[(AxisBc::Force(f64::NAN), AxisBc::Hold)], r).unwrap_err();
    assert!(e.to_string().contains("F1"));
}
