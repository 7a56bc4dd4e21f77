//! The solver variants on a tiny network that buckles: the thesis incremental scheme (LDLᵀ,
//! drift reported, steps not called converged) and FIRE (converged to Newton's tolerance).

use mikado::{NoObserver, Simulation, SolverKind};
mod common;

use common::tiny;

fn shear(kind: SolverKind, gamma: f64, steps: usize) -> Simulation {
    Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(gamma, steps)
        .solver(kind)
        .build()
        .unwrap()
}

/// The thesis's incremental scheme on a tiny network (ρ̄ 13, 2.5 L box, l_b = 1e-2) sheared to
/// Γ = 0.3: its drifted states have indefinite tangents (with the Cholesky solver it used before,
/// the 12-step run stopped at step 7 with a failed pivot), so it runs only with `LDLᵀ`. Every row
/// reports its drift, the residual at the new state, relative to EA.
///
/// First order: the drift at Γ = 0.05 (before the first events, where one step's drift is
/// `O(h²)` and `1/h` of them accumulate) must halve with the step; the observed order
/// `log2(d(h)/d(h/2))` must lie within 0.75..1.25 (measured 1.19 and 1.14). The stress error
/// against Newton's converged τ̄ there must also shrink with the step, by a factor within
/// `2^0.5 .. 2^1.5` per halving (measured 1.6 and 1.8: first order, with the next term visible),
/// and so must the largest drift over the whole run, through the buckling events (measured 1.68
/// and 1.76).
#[test]
fn incremental_runs_through_buckling_with_ldlt_and_drifts_at_first_order() {
    let mut newton = shear(SolverKind::Newton, 0.3, 12);
    newton.run(&mut NoObserver).unwrap();
    // Row 2 of 12 is Γ = 0.05.
    let tau_ref = newton.results().steps[1].row.tau;
    let mut coarse = shear(SolverKind::Incremental, 0.3, 12);
    coarse.run(&mut NoObserver).unwrap();
    assert_eq!(coarse.results().steps.len(), 12);
    assert!(coarse.results().rows().all(|r| r.residual.is_finite()));
    let mut worst = Vec::new();
    let mut drift = Vec::new();
    let mut error = Vec::new();
    for n in [24, 48, 96] {
        let mut sim = shear(SolverKind::Incremental, 0.3, n);
        sim.run(&mut NoObserver).unwrap();
        let rows: Vec<_> = sim.results().rows().cloned().collect();
        assert_eq!(rows.len(), n, "all {n} steps taken");
        for r in &rows {
            assert!(r.residual.is_finite() && r.residual > 0.0, "{r:?}");
            assert_eq!(r.newton_iterations, 0, "{r:?}");
        }
        let at = &rows[n / 6 - 1];
        assert!((at.gamma - 0.05).abs() < 1e-12, "{at:?}");
        drift.push(at.residual);
        worst.push(rows.iter().map(|r| r.residual).fold(0.0, f64::max));
        error.push((at.tau - tau_ref).abs());
    }
    for k in 0..2 {
        let order = (drift[k] / drift[k + 1]).log2();
        assert!((0.75..=1.25).contains(&order), "drift {drift:?}: order {order}");
        let ratio = error[k] / error[k + 1];
        assert!(
            (2f64.sqrt()..=2f64.powf(1.5)).contains(&ratio),
            "τ errors {error:?} against Newton's {tau_ref}"
        );
        let ratio = worst[k] / worst[k + 1];
        assert!(
            (2f64.sqrt()..=2f64.powf(1.5)).contains(&ratio),
            "largest drifts {worst:?}"
        );
    }
}

/// Only solvers that iterate to equilibrium have converged steps.
#[test]
fn only_iterating_solvers_check_equilibrium() {
    assert!(SolverKind::Newton.checks_equilibrium());
    assert!(SolverKind::Fire.checks_equilibrium());
    assert!(SolverKind::FireNewton.checks_equilibrium());
    assert!(!SolverKind::Incremental.checks_equilibrium());
}
