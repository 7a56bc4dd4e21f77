//! The four boundary-condition sets of thesis §4.3 with and without the liquid (issue 5), end to
//! end on a small network (ρ̄ = 13, box 2.5 L, l_b = 1e-2 L, the default mesh).

mod common;

use common::tiny as network;
use mikado::{BcSet, Liquid, NoObserver, Simulation, Stage};

/// (Γ, τ̄, ε1, ε2) of every converged step.
fn curve(seed: u64, lb: f64, bc: BcSet, liquid: Liquid, gamma: f64, steps: usize) -> Vec<[f64; 4]> {
    let mut sim = Simulation::builder(network(seed))
        .bending_length(lb)
        .stage(Stage::simple_shear(gamma, steps).bc(bc))
        .liquid(liquid)
        .build()
        .unwrap();
    sim.run(&mut NoObserver)
        .unwrap_or_else(|e| panic!("{bc:?} {liquid:?}: {e}"));
    sim.results()
        .rows()
        .map(|r| [r.gamma, r.tau, r.eps1, r.eps2])
        .collect()
}

/// With the incompressible liquid, the shear stress does not depend on the BC set:
/// - F1 = 0 with U2 = 0 (and U1 = 0 with F2 = 0): the area constraint lx·ly = lx0·ly0 with one
///   side held fixes the other, so the box cannot move and τ̄ equals the fixed-box value to the
///   solver tolerance (1e-8 EA on the residual; compared at 1e-6 relative);
/// - F1 = F2 = 0: the box may change its aspect ratio at constant area (ε1 = −ε2 ≈ 2.7e-3 at
///   Γ = 0.05 here). That changes the effective shear Γ = U12/ly and the filament orientations by
///   O(ε1), and τ̄ ∝ Γ^n with n ≤ 3 in this range, so τ̄ may differ from the fixed box by a few
///   |ε1|: bound 10 |ε1| (observed 1.0 % and 0.8 % at the two steps, against a 2.7 % bound).
///   Without the liquid τ̄ collapses instead (next test).
#[test]
fn with_the_liquid_shear_stress_does_not_depend_on_the_bc_set() {
    let liquid = Liquid::Incompressible { diameter: 1e-3 };
    let fixed = curve(3, 1e-2, BcSet::Fixed, liquid, 0.05, 2);
    for bc in [BcSet::FreeX, BcSet::FreeY] {
        let c = curve(3, 1e-2, bc, liquid, 0.05, 2);
        for (a, b) in c.iter().zip(&fixed) {
            assert!(
                (a[1] - b[1]).abs() <= 1e-6 * b[1].abs(),
                "{bc:?}: {a:?} vs {b:?}"
            );
            assert!(
                a[2].abs() < 1e-12 && a[3].abs() < 1e-12,
                "{bc:?}: box moved {a:?}"
            );
        }
    }
    let free = curve(3, 1e-2, BcSet::Free, liquid, 0.05, 2);
    for (a, b) in free.iter().zip(&fixed) {
        let rel = (a[1] - b[1]).abs() / b[1].abs();
        let bound = 10.0 * a[2].abs();
        assert!(
            rel < bound,
            "free: τ̄ {} vs fixed {} ({rel} > {bound})",
            a[1],
            b[1]
        );
        // Exact incompressibility: ε1 + ε2 = ln(lx ly / lx0 ly0) = 0 to round-off.
        assert!((a[2] + a[3]).abs() < 1e-12, "free: area changed {a:?}");
    }
}

/// Without a liquid, F1 = F2 = 0 lets the box contract (thesis §4.3, Fig. 4.4–4.6): the
/// network shears almost without stress. With l_b = 1e-3 L and Γ = 0.4 in 16 steps, every step
/// converges, both box strains are negative at the end (observed ε1 ≈ −0.3, ε2 ≈ −0.15), and τ̄
/// stays below 5 % of the fixed-box value (observed < 1 %: the fixed box has to stretch
/// filaments, the free one folds the network instead). The contracting box reaches Γ = U12/ly
/// = 0.4 before U12 = 0.4 ly0, and the stage ends there (`Stage::target`): the last row is the
/// first at Γ ≥ 0.4, within one step of it.
#[test]
fn without_a_liquid_a_free_box_contracts_and_carries_almost_no_shear_stress() {
    let free = curve(5, 1e-3, BcSet::Free, Liquid::None, 0.4, 16);
    assert!(free.len() < 16, "the stage ends on Γ: {free:?}");
    let n = free.len();
    assert!(free[n - 1][0] >= 0.4 && free[n - 2][0] < 0.4, "{free:?}");
    let fixed = curve(5, 1e-3, BcSet::Fixed, Liquid::None, 0.4, 8);
    assert_eq!(fixed.len(), 8);
    let (a, b) = (free.last().unwrap(), fixed.last().unwrap());
    assert!(a[2] < 0.0 && a[3] < 0.0, "the box contracts: {a:?}");
    assert!(
        a[1].abs() < 0.05 * b[1],
        "free τ̄ {} vs fixed {}",
        a[1],
        b[1]
    );
}
