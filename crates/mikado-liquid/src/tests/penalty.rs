//! The penalty liquid: derivatives by finite differences (style habit 5), the small-strain limit
//! (thesis eq. 5.4/5.5), and the zero-energy states.

use super::{central_diff, square_box};
use crate::{
    area_fraction, AreaConstraint, LiquidError, PenaltyLiquid, ReferenceBox, THESIS_BULK_MODULUS,
};
use mikado_core::MacroDof;
use proptest::prelude::*;

fn liquid(k: f64, f0: f64, lx0: f64, ly0: f64) -> PenaltyLiquid {
    PenaltyLiquid::new(k, f0, ReferenceBox::new(lx0, ly0).unwrap()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Force = ∂E/∂Q and tangent = ∂F/∂Q by central differences, over random boxes and strains
    /// of up to ±50 %. Step h = 1e-5·l. Truncation error of a central difference is
    /// h²|f'''|/6 with |E'''| ≲ 10 c/l³ here (strains ≥ −50 %, so l ≥ l0/2), i.e. ≲ 2e-9 c/l;
    /// rounding is ≈ ε|E|/h ≲ 1e-16 · c / 1e-5 l = 1e-11 c/l. Tolerance 1e-7 of the scale c/l
    /// (and c/l² for the tangent) leaves a margin of 50×.
    #[test]
    fn force_and_tangent_match_finite_differences(
        lx0 in 0.5f64..8.0, ly0 in 0.5f64..8.0,
        e1 in -0.5f64..0.5, e2 in -0.5f64..0.5, u12 in -3.0f64..3.0,
        logk in -2.0f64..9.5, f0 in 0.0f64..0.5,
    ) {
        let liq = liquid(10f64.powf(logk), f0, lx0, ly0);
        let q = [lx0 * e1, ly0 * e2, u12];
        let l = lx0.min(ly0) * 0.5;
        let c = liq.coefficient();
        let ev = liq.eval(q).unwrap();
        for i in 0..3 {
            let h = 1e-5 * l;
            let fd = central_diff(|x| liq.energy(x), q, i, h);
            prop_assert!((fd - ev.grad[i]).abs() <= 1e-7 * c / l,
                "dE/dQ{i}: fd {fd} vs {}", ev.grad[i]);
            for j in 0..3 {
                let fd = central_diff(|x| liq.eval(x).unwrap().grad[j], q, i, h);
                prop_assert!((fd - ev.hess[i][j]).abs() <= 1e-7 * c / (l * l),
                    "d2E/dQ{i}dQ{j}: fd {fd} vs {}", ev.hess[i][j]);
            }
        }
        // Symmetric (exactly, by construction), and U12 plays no role.
        for i in 0..3 {
            for j in 0..3 {
                prop_assert_eq!(ev.hess[i][j], ev.hess[j][i]);
            }
            prop_assert_eq!(ev.hess[2][i], 0.0);
        }
        prop_assert_eq!(ev.grad[2], 0.0);
        // The reported stress is eq. 4.10 applied to the liquid's conjugate forces.
        let s = liq.stress(q).unwrap();
        let (lx, ly) = (lx0 + q[0], ly0 + q[1]);
        prop_assert!((s.sigma1 - ev.grad[0] / ly).abs() <= 1e-13 * c / (lx * ly));
        prop_assert!((s.sigma2 - ev.grad[1] / lx).abs() <= 1e-13 * c / (lx * ly));
        prop_assert_eq!(s.pressure, -s.sigma1);
    }

    /// Shape changes at constant area cost nothing: pure shear at a fixed box (U12 arbitrary)
    /// gives exactly zero, and any isochoric stretch U2 = g(U1) gives zero to rounding: εv is a
    /// sum of two logarithms of size ≤ 0.7 whose arguments carry a few roundings each, so
    /// |εv| ≲ 8ε ≈ 2e-15 and |F| = c|εv|/l.
    #[test]
    fn zero_energy_and_force_at_constant_area(
        lx0 in 0.5f64..8.0, ly0 in 0.5f64..8.0, e1 in -0.5f64..0.5, u12 in -5.0f64..5.0,
        logk in -2.0f64..9.5,
    ) {
        let liq = liquid(10f64.powf(logk), 0.1, lx0, ly0);
        let e = liq.eval([0.0, 0.0, u12]).unwrap();
        prop_assert_eq!(e.energy, 0.0);
        prop_assert_eq!(e.grad, [0.0; 3]);
        let q = AreaConstraint::eliminate_u2(liq.reference()).complete([lx0 * e1, 0.0, u12]).unwrap();
        let e = liq.eval(q).unwrap();
        let c = liq.coefficient();
        prop_assert!(liq.volumetric_strain(q).unwrap().abs() <= 2e-15);
        prop_assert!(e.energy <= 2e-30 * c);
        let l = lx0.min(ly0) * 0.5;
        prop_assert!(e.grad[0].abs() <= 2e-15 * c / l && e.grad[1].abs() <= 2e-15 * c / l);
    }
}

/// At the reference box the Hessian is exactly the thesis stiffness (5.5), and the force is the
/// thesis force (5.4), K0·U, up to O(|U|²): the error must fall by 4 when U is halved.
#[test]
fn small_strain_limit_is_thesis_eq_5_4_and_5_5() {
    let liq = liquid(3.0, 0.2, 2.0, 5.0);
    let h0 = liq.eval([0.0, 0.0, 0.7]).unwrap().hess;
    let k0 = liq.thesis_stiffness(2.0, 5.0);
    for i in 0..2 {
        for j in 0..2 {
            // Same formula up to the order of the floating-point operations: a few ulps.
            assert!((h0[i][j] - k0[i][j]).abs() <= 4.0 * f64::EPSILON * k0[i][j].abs());
        }
    }
    let dir = [0.3, -0.1];
    let err = |t: f64| {
        let u = [t * dir[0], t * dir[1]];
        let g = liq.eval([u[0], u[1], 0.0]).unwrap().grad;
        let lin = [
            k0[0][0] * u[0] + k0[0][1] * u[1],
            k0[1][0] * u[0] + k0[1][1] * u[1],
        ];
        (g[0] - lin[0]).hypot(g[1] - lin[1])
    };
    let (e1, e2, e3) = (err(1e-2), err(5e-3), err(2.5e-3));
    // Second-order remainder: ratios → 4 (to O(t) relative).
    assert!((e1 / e2 - 4.0).abs() < 0.1, "ratio {}", e1 / e2);
    assert!((e2 / e3 - 4.0).abs() < 0.05, "ratio {}", e2 / e3);
}

/// A compressed cell has a positive pressure (compression positive) and a tensile one negative.
#[test]
fn pressure_sign_convention() {
    let liq = liquid(10.0, 0.0, 1.0, 1.0);
    let s = liq.stress([-0.01, -0.01, 0.0]).unwrap();
    assert!(s.pressure > 0.0 && s.sigma1 < 0.0 && s.sigma2 < 0.0);
    // Small strain: σm = (1 − f)k εv (eq. 5.1 with the 5.2 weighting), εv ≈ −0.0201.
    let ev = (0.99f64).ln() * 2.0;
    assert!((s.sigma1 - 10.0 * ev / 0.99f64.powi(2)).abs() < 1e-12);
    let s = liq.stress([0.02, 0.0, 0.0]).unwrap();
    assert!(s.pressure < 0.0);
    let total = s.add_to([0.1, 0.2, 0.3]);
    assert_eq!(total, [0.1 - s.pressure, 0.2 - s.pressure, 0.3]);
}

/// The thesis's k = 2.15e9 gives a well-formed 2 × 2 Hessian: finite, symmetric, positive
/// semi-definite at the reference with eigenvalues 0 and λk = (1 − f)k(ly/lx + lx/ly).
#[test]
fn huge_bulk_modulus_hessian_is_well_formed() {
    let liq = liquid(THESIS_BULK_MODULUS, 0.009, 4.0, 4.0);
    let h = liq.eval([0.0, 0.0, 2.0]).unwrap().hess;
    assert!(h.iter().flatten().all(|v| v.is_finite()));
    assert_eq!(h[0][1], h[1][0]);
    let tr = h[0][0] + h[1][1];
    let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
    // Rank one: det is cancellation of two terms of size (tr/2)²; rounding ≤ a few ε·tr².
    assert!(det.abs() <= 4.0 * f64::EPSILON * tr * tr, "det {det}");
    assert!((tr - liq.stiff_eigenvalue()).abs() <= 4.0 * f64::EPSILON * tr);
    assert!(h[0][0] > 0.0 && h[1][1] > 0.0);
    // Near the reference (|εv| = 1e-10, the size reached at equilibrium) it stays finite and
    // its diagonal changes by the relative amount εv only.
    let q = [4.0 * 1e-10, 0.0, 0.0];
    let h2 = liq.eval(q).unwrap().hess;
    assert!(h2.iter().flatten().all(|v| v.is_finite()));
    assert!((h2[0][0] / h[0][0] - 1.0).abs() < 1e-9);
}

#[test]
fn bad_parameters_and_states_are_errors() {
    let r = square_box();
    for k in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = PenaltyLiquid::new(k, 0.0, r).unwrap_err();
        assert!(e.to_string().contains("bulk_modulus"), "{e}");
    }
    let e = PenaltyLiquid::new(1.0, 1.0, r).unwrap_err();
    assert!(e.to_string().contains("area_fraction"));
    // f = N L D / A0 ≥ 1: 160 filaments of length 1 and D = 0.1 in a 4 × 4 cell.
    let e = area_fraction(160.0, 0.1, r).unwrap_err();
    assert!(matches!(e, LiquidError::AreaFractionTooLarge { .. }));
    assert!(e.to_string().contains("diameter"), "{e}");
    assert!((area_fraction(160.0, 0.05, r).unwrap() - 0.5).abs() < 1e-15);
    let e = area_fraction(160.0, -0.1, r).unwrap_err();
    assert!(e.to_string().contains("diameter"));
    // An inverted box is an error for eval and +∞ energy (continuous extension of the barrier).
    let liq = PenaltyLiquid::new(1.0, 0.0, r).unwrap();
    let e = liq.eval([-4.0, 0.0, 0.0]).unwrap_err();
    assert_eq!(
        e,
        LiquidError::BoxNotPositive {
            dof: MacroDof::U1,
            value: -4.0,
            reference: 4.0
        }
    );
    assert!(e.to_string().contains("U1"));
    assert_eq!(liq.energy([0.0, -5.0, 0.0]), f64::INFINITY);
    assert!(liq.energy([f64::NAN, 0.0, 0.0]).is_nan());
    assert!(liq.eval([f64::NAN, 0.0, 0.0]).is_err());
    // The barrier: E grows without bound as the area goes to 0.
    assert!(liq.energy([-3.999, 0.0, 0.0]) > liq.energy([-3.9, 0.0, 0.0]));
}
