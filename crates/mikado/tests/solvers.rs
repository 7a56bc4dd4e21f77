//! The solver variants on a tiny network that buckles: the thesis incremental scheme (LDLᵀ,
//! drift reported, steps not called converged) and FIRE (converged to Newton's tolerance).

use mikado::{NoObserver, Simulation, SolverKind, SolverOptions};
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
    // Built for Newton and switched: `set_solver_options` must swap the linear solver too.
    let mut coarse = shear(SolverKind::Newton, 0.3, 12);
    coarse
        .set_solver_options(SolverOptions {
            kind: SolverKind::Incremental,
            ..SolverOptions::default()
        })
        .unwrap();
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
        assert!(
            (0.75..=1.25).contains(&order),
            "drift {drift:?}: order {order}"
        );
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

/// FIRE, alone and with the Newton polish, on the tiny network at l_b = 1e-2 to Γ = 0.1 in 4
/// steps: every step converges (the residual at most the 1e-8 EA tolerance, or, for the polish,
/// which decides by Newton's test, that test's round-off floor bounded as in `simulate.rs`), and
/// τ̄ agrees with Newton's to 1e-6 relative, the accuracy a converged state must have (issue 10;
/// on the built-in example the final τ̄ agrees to 1e-9; at Γ = 0.01, where τ̄ ≈ 2.5e-5, the
/// absolute 1e-8 EA tolerance lets FIRE differ by 8e-5 relative, the polish by 1e-5).
#[test]
fn fire_converges_every_step_to_newtons_tolerance_with_and_without_the_polish() {
    let mut newton = shear(SolverKind::Newton, 0.1, 4);
    newton.run(&mut NoObserver).unwrap();
    let l_min = newton
        .mesh()
        .elements
        .iter()
        .map(|e| e.length)
        .fold(f64::INFINITY, f64::min);
    let floor = 1000.0 * f64::EPSILON * (2.5 + 1.0 + 0.1 * 2.5) * 12.0 * 1e-4 / l_min.powi(3);
    for kind in [SolverKind::Fire, SolverKind::FireNewton] {
        let mut sim = shear(kind, 0.1, 4);
        sim.run(&mut NoObserver).unwrap();
        assert_eq!(sim.results().steps.len(), 4);
        for (f, n) in sim.results().steps.iter().zip(&newton.results().steps) {
            let bound = if kind == SolverKind::Fire {
                1e-8
            } else {
                floor.max(1e-8)
            };
            assert!(f.row.residual <= bound, "{kind:?}: {:?}", f.row);
            assert!(
                (f.row.tau - n.row.tau).abs() <= 1e-6 * n.row.tau.abs(),
                "{kind:?}: τ̄ {} against Newton's {}",
                f.row.tau,
                n.row.tau
            );
            assert!(f.row.newton_iterations > 0);
            if kind == SolverKind::Fire {
                assert_eq!(f.polish_iterations, 0);
            } else {
                assert!(f.polish_iterations < f.row.newton_iterations, "{f:?}");
            }
        }
    }
}

/// The curve of the tiny network sheared through its buckling events to Γ = 0.3 in 12 steps,
/// with an option of the builder `set` on and off.
fn curves_on_and_off(
    set: impl Fn(mikado::SimulationBuilder, bool) -> mikado::SimulationBuilder,
) -> [Vec<mikado::CurveRow>; 2] {
    [true, false].map(|on| {
        let builder = Simulation::builder(tiny(3))
            .bending_length(1e-2)
            .simple_shear(0.3, 12);
        let mut sim = set(builder, on).build().unwrap();
        sim.run(&mut NoObserver).unwrap();
        let rows = sim.results().rows().cloned().collect::<Vec<_>>();
        assert_eq!(rows.len(), 12);
        rows
    })
}

/// Both curves converged to the default tolerance 1e-6, which resolves τ̄ and σ̄2 to about 1e-7
/// of the load (`SolverOptions::tolerance`), must agree to 1e-5 of the largest |τ̄| (room for
/// one load level being met from either side); a different branch would differ by percent.
fn assert_same_curve(on: &[mikado::CurveRow], off: &[mikado::CurveRow]) {
    let scale = on.iter().map(|r| r.tau.abs()).fold(0.0, f64::max);
    assert!(scale > 0.0);
    for (a, b) in on.iter().zip(off) {
        assert_eq!(a.gamma, b.gamma);
        assert!((a.tau - b.tau).abs() <= 1e-5 * scale, "{a:?}\n{b:?}");
        assert!((a.sigma2 - b.sigma2).abs() <= 1e-5 * scale, "{a:?}\n{b:?}");
    }
}

/// The retraction changes the path of Newton's iterations, not where they end: the same states
/// with and without it.
#[test]
fn the_retraction_changes_iterations_not_the_converged_curve() {
    let [on, off] = curves_on_and_off(|b, on| b.retraction(on));
    assert_same_curve(&on, &off);
}

/// The relaxation of the nodes inside segments (`SolverOptions::relaxation`) is, like the
/// retraction, a change of path and not of the answer, and it takes no more Newton iterations
/// than without on this network's buckling events (it exists to remove them; on the built-in
/// example 401 → 293 at the default mesh).
#[test]
fn the_relaxation_changes_iterations_not_the_converged_curve() {
    let [on, off] = curves_on_and_off(|b, on| b.relaxation(on));
    assert_same_curve(&on, &off);
    let its = |rows: &[mikado::CurveRow]| rows.iter().map(|r| r.newton_iterations).sum::<usize>();
    assert!(its(&on) <= its(&off), "{} > {}", its(&on), its(&off));
}

/// The crosslink patches (`SolverOptions::patches`, relaxed with the segments) are a change of
/// path too: the same converged curve with 16 patches and with none, in no more Newton
/// iterations (on the built-in example 237 → 199).
#[test]
fn the_patches_change_iterations_not_the_converged_curve() {
    let [on, off] = curves_on_and_off(|b, on| b.patches(if on { 16 } else { 0 }));
    assert_same_curve(&on, &off);
    let its = |rows: &[mikado::CurveRow]| rows.iter().map(|r| r.newton_iterations).sum::<usize>();
    assert!(its(&on) <= its(&off), "{} > {}", its(&on), its(&off));
}

/// The relaxation threshold (`SolverOptions::relaxation_threshold`: segments whose own step
/// would be tiny are left to the global step) changes the path, not the converged curve: the
/// default 1e-5 against 0 (every failing segment relaxed). The two paths differ on this
/// network (checked below), so the agreement is not that of one computation twice.
#[test]
fn the_relaxation_threshold_changes_the_path_not_the_converged_curve() {
    let [on, off] = curves_on_and_off(|b, on| b.relaxation_threshold(if on { 1e-5 } else { 0.0 }));
    assert_same_curve(&on, &off);
    let bits = |rows: &[mikado::CurveRow]| rows.iter().map(|r| r.tau.to_bits()).collect::<Vec<_>>();
    assert_ne!(
        bits(&on),
        bits(&off),
        "the threshold relaxed the same groups"
    );
}

/// Relaxing each trial point before its chord corrections too
/// (`SolverOptions::relax_before_corrections`) changes the path of the iterations, not where
/// they end; the τ̄ bits differ, so the agreement is not that of one and the same run.
#[test]
fn relaxing_before_the_corrections_changes_the_path_not_the_converged_curve() {
    let [on, off] = curves_on_and_off(|b, on| b.relax_before_corrections(on));
    assert_same_curve(&on, &off);
    let bits = |rows: &[mikado::CurveRow]| rows.iter().map(|r| r.tau.to_bits()).collect::<Vec<_>>();
    assert_ne!(bits(&on), bits(&off), "the option changed nothing");
}

/// Every step record counts the factorisations of its step (`StepRecord::factorisations`, the
/// noise-free cost next to the CPU time in the Pareto report): the incremental scheme factorises
/// exactly once per step (its one linear solve, no predictor, no shift); Newton with the tangent
/// predictor at least once for the prediction and once per iteration.
#[test]
fn step_records_count_factorisations() {
    let mut inc = shear(SolverKind::Incremental, 0.1, 4);
    inc.run(&mut NoObserver).unwrap();
    assert_eq!(inc.results().steps.len(), 4);
    for s in &inc.results().steps {
        assert_eq!(s.factorisations, 1, "{:?}", s.row);
    }
    let mut newton = shear(SolverKind::Newton, 0.1, 4);
    newton.run(&mut NoObserver).unwrap();
    assert_eq!(newton.results().steps.len(), 4);
    for s in &newton.results().steps {
        assert!(s.row.newton_iterations >= 1, "{:?}", s.row);
        assert!(
            s.factorisations > s.row.newton_iterations,
            "{} factorisations for {} iterations",
            s.factorisations,
            s.row.newton_iterations
        );
    }
}
