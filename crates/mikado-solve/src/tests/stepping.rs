//! Load stepping: predictors, step cutting and regrowth, clean final failure, stages, observer
//! control, determinism, schedules.

use super::problems::{Softening, SpringChain};
use crate::{
    Control, FaerLlt, FnLoadPath, Incremental, LinearLoadPath, Newton, NewtonSettings, NoObserver,
    Observer, Predictor, Problem, Schedule, SolveError, Status, StepReport, Stepper, System,
};

fn chain_force_stepper(p: &SpringChain, force: f64, steps: usize) -> Stepper {
    let n = p.n_dofs();
    let mut f1 = vec![0.0; n];
    f1[n - 1] = force;
    let load = LinearLoadPath::new(n, vec![0], vec![0.0], vec![0.0])
        .unwrap()
        .with_force(vec![0.0; n], f1)
        .unwrap();
    let system = System::new(p, Box::new(FaerLlt::new())).unwrap();
    Stepper::new(
        system,
        Box::new(Newton::default()),
        vec![0.0; n],
        "force",
        Box::new(load),
        Schedule::linear(0.0, 1.0, steps).unwrap(),
    )
    .unwrap()
}

fn cubic_root(k: f64, c: f64, p: f64) -> f64 {
    let mut u = p / k;
    for _ in 0..100 {
        u -= (k * u + c * u * u * u - p) / (k + 3.0 * c * u * u);
    }
    u
}

#[test]
fn smooth_path_needs_few_newton_iterations_per_step() {
    let p = SpringChain::new(10, 1.0, 1.0);
    let mut s = chain_force_stepper(&p, 20.0, 20);
    let sum = s.run(&p, &mut NoObserver);
    assert!(sum.failure.is_none());
    assert_eq!(sum.steps, 20);
    let avg = sum.iterations as f64 / sum.steps as f64;
    // The project target: ≤ 4 Newton iterations per step on a smooth path.
    assert!(avg <= 4.0, "average {avg} iterations per step");
    let u = cubic_root(1.0, 1.0, 20.0);
    assert!((s.state()[10] - 10.0 * u).abs() < 1e-8 * 10.0 * u);
    assert_eq!(s.load_parameter(), 1.0);
    assert!(s.is_finished());
    assert_eq!(s.step(&p, &mut NoObserver).status, Status::ScheduleFinished);
}

#[test]
fn tangent_predictor_is_exact_on_a_linear_problem() {
    let p = SpringChain::new(6, 3.0, 0.0);
    let mut s = chain_force_stepper(&p, 6.0, 3);
    s.settings.predictor = Predictor::Tangent;
    let r = s.step(&p, &mut NoObserver);
    assert_eq!(r.status, Status::Converged);
    // The predicted state is already in equilibrium: zero Newton iterations.
    assert_eq!(r.iterations, 0, "{r:?}");
    assert!((s.state()[6] - 6.0 * (2.0 / 3.0)).abs() < 1e-12);
}

#[test]
fn step_cutting_recovers_from_a_step_that_is_too_large() {
    // One step to a large stiffening load with a Newton that gives up early and takes no line
    // search: the full step fails, halved steps succeed, then the step regrows.
    let p = SpringChain::new(4, 1.0, 5.0);
    let mut s = chain_force_stepper(&p, 200.0, 1);
    s.settings.predictor = Predictor::None;
    s.set_solver(Box::new(Newton::new(NewtonSettings {
        max_iterations: 6,
        line_search: false,
        ..Default::default()
    })));
    let r = s.step(&p, &mut NoObserver);
    assert_eq!(r.status, Status::Converged, "{r:?}");
    assert!(r.cuts >= 1, "{r:?}");
    assert!(r.substeps >= 2);
    // Regrowth: after the cuts the sub-step doubles again, so fewer sub-steps are needed than
    // the 2^cuts of the smallest sub-step size.
    if r.cuts >= 2 {
        assert!(r.substeps < 1 << r.cuts, "{r:?}");
    }
    assert_eq!(r.t, 1.0);
    let u = cubic_root(1.0, 5.0, 200.0);
    assert!((s.state()[4] - 4.0 * u).abs() < 1e-8 * u);
}

#[derive(Default)]
struct Log {
    steps: Vec<StepReport>,
    iterations: usize,
    stop_after: Option<usize>,
}

impl Observer for Log {
    fn on_iteration(&mut self, _: &crate::IterationInfo<'_>) {
        self.iterations += 1;
    }
    fn on_step(&mut self, info: &StepReport) -> Control {
        self.steps.push(info.clone());
        match self.stop_after {
            Some(k) if self.steps.len() >= k => Control::Stop,
            _ => Control::Continue,
        }
    }
}

#[test]
fn final_failure_names_step_and_reason_and_keeps_the_last_converged_state() {
    // Softening spring (peak force 1/e at u = 1) under a dead force ramped to P = 0.5: no
    // equilibrium beyond t* = 1/(0.5 e) ≈ 0.7358, so step 8 (t: 0.7 → 0.8) cannot finish.
    let load = FnLoadPath::new()
        .prescribe(0, |_| 0.0)
        .force(1, |t| 0.5 * t);
    let system = System::new(&Softening, Box::new(FaerLlt::new())).unwrap();
    let mut s = Stepper::new(
        system,
        Box::new(Newton::default()),
        vec![0.0; 2],
        "pull",
        Box::new(load),
        Schedule::linear(0.0, 1.0, 10).unwrap(),
    )
    .unwrap();
    s.settings.max_cuts = 6;
    let mut log = Log::default();
    let sum = s.run(&Softening, &mut log);
    let f = sum.failure.expect("must fail");
    assert_eq!(sum.steps, 7);
    assert_eq!(f.step, 8);
    assert_eq!(f.stage, "pull");
    assert!(!f.status.is_success());
    let t_star = 1.0 / (0.5 * std::f64::consts::E);
    assert!(f.t >= 0.7 && f.t < t_star, "kept t = {}", f.t);
    assert!(f.attempted > f.t);
    let msg = f.to_string();
    assert!(msg.contains("step 8") && msg.contains("pull"), "{msg}");
    // The kept state is the equilibrium at the kept load: u e^{-u} = 0.5 t with u < 1.
    let u = s.state()[1];
    assert!(u < 1.0);
    assert!((u * (-u).exp() - 0.5 * s.load_parameter()).abs() < 1e-8);
    assert_eq!(s.load_parameter(), f.t);
    // The observer saw every step, the failed one last.
    assert_eq!(log.steps.len(), 8);
    assert!(!log.steps[7].is_success());
    assert!(log.iterations > 0);
    // Not finished; the host may retry or change course.
    assert!(!s.is_finished());
    assert_eq!(s.next_step(), 8);
}

#[test]
fn observer_can_stop_and_host_advances_one_step_at_a_time() {
    let p = SpringChain::new(5, 1.0, 1.0);
    let mut s = chain_force_stepper(&p, 5.0, 10);
    let mut log = Log {
        stop_after: Some(3),
        ..Default::default()
    };
    let sum = s.run(&p, &mut log);
    assert!(sum.stopped);
    assert_eq!(sum.steps, 3);
    assert!((s.load_parameter() - 0.3).abs() < 1e-15);
    // One step at a time, reading and changing the state in between.
    let r = s.step(&p, &mut NoObserver);
    assert_eq!(r.step, 4);
    assert!(r.is_success());
    let before = s.state()[5];
    s.state_mut()[5] += 0.1; // a perturbation the next step must remove
    let r = s.step(&p, &mut NoObserver);
    assert!(r.is_success());
    let u = cubic_root(1.0, 1.0, 5.0 * 0.5);
    assert!(
        (s.state()[5] - 5.0 * u).abs() < 1e-8,
        "{} vs {}",
        s.state()[5],
        before
    );
}

#[test]
fn stages_switch_a_dof_between_prescribed_and_free() {
    // Stage 0: pull the end to x8 = 2 by displacement; stage 1: release it and apply the
    // reaction it had as a dead force: the state must stay put.
    let p = SpringChain::new(8, 1.0, 1.0);
    let load = LinearLoadPath::new(9, vec![0, 8], vec![0.0, 0.0], vec![0.0, 2.0]).unwrap();
    let system = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut s = Stepper::new(
        system,
        Box::new(Newton::default()),
        vec![0.0; 9],
        "pull",
        Box::new(load),
        Schedule::linear(0.0, 1.0, 4).unwrap(),
    )
    .unwrap();
    assert!(s.run(&p, &mut NoObserver).failure.is_none());
    let reaction = s.reactions(&p).unwrap()[8];
    assert!((reaction - p.force(0.25)).abs() < 1e-9);
    let x_before = s.state().to_vec();
    let mut f = vec![0.0; 9];
    f[8] = reaction;
    let hold = LinearLoadPath::new(9, vec![0], vec![0.0], vec![0.0])
        .unwrap()
        .with_force(f.clone(), f)
        .unwrap();
    s.set_stage(
        "hold",
        Box::new(hold),
        Schedule::linear(0.0, 1.0, 2).unwrap(),
    )
    .unwrap();
    let r = s.step(&p, &mut NoObserver);
    assert!(r.is_success());
    assert_eq!(r.stage_index, 1);
    assert_eq!(r.stage, "hold");
    for i in 0..9 {
        assert!((s.state()[i] - x_before[i]).abs() < 1e-8);
    }
}

#[test]
fn incremental_schemes_drift_at_first_and_second_order() {
    // Without equilibrium iterations the end-of-path error is O(Δt) for the thesis's pure
    // incremental scheme; with the residual correction (one Newton step per increment) O(Δt²).
    let p = SpringChain::new(4, 1.0, 1.0);
    let u = cubic_root(1.0, 1.0, 4.0);
    for (corrected, order) in [(false, 1), (true, 2)] {
        let mut errs = Vec::new();
        for steps in [20, 40, 80] {
            let mut s = chain_force_stepper(&p, 4.0, steps);
            s.set_solver(Box::new(if corrected {
                Incremental::with_correction()
            } else {
                Incremental::new()
            }));
            s.settings.predictor = Predictor::None;
            let sum = s.run(&p, &mut NoObserver);
            assert!(sum.failure.is_none());
            // One linear solve per step either way.
            assert_eq!(sum.factorisations, steps);
            errs.push((s.state()[4] - 4.0 * u).abs());
        }
        let expected = (2.0_f64).powi(order);
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            // Halving the step divides the error by 2^order; ±20 % allows the next-order term.
            assert!(
                (0.8 * expected..1.2 * expected).contains(&ratio),
                "order {order}: errors {errs:?}"
            );
        }
    }
}

#[test]
fn stepping_is_deterministic_and_parallel_matches_serial() {
    let p = SpringChain::new(300, 1.0, 1.0);
    let runs: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            let mut s = chain_force_stepper(&p, 3.0, 5);
            if k == 2 {
                s.system_mut().set_parallel(true);
            }
            assert!(s.run(&p, &mut NoObserver).failure.is_none());
            s.state().to_vec()
        })
        .collect();
    for r in &runs[1..] {
        assert!(r
            .iter()
            .zip(&runs[0])
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn schedules_are_validated() {
    let s = Schedule::log(1e-3, 1.0, 3).unwrap();
    let v = s.values();
    assert_eq!(v.len(), 4);
    assert!((v[1] - 1e-2).abs() < 1e-15 && v[3] == 1.0);
    assert_eq!(Schedule::linear(0.0, 2.0, 4).unwrap().values()[2], 1.0);
    assert!(Schedule::linear(0.0, 1.0, 0).is_err());
    // The memory guard: refused before the n + 1 values are allocated (1e9 steps would be 8 GB).
    for e in [
        Schedule::linear(0.0, 1.0, 1_000_000_000).unwrap_err(),
        Schedule::log(1e-3, 1.0, crate::MAX_SCHEDULE_STEPS + 1).unwrap_err(),
    ] {
        assert!(
            matches!(&e, SolveError::BadSchedule { reason } if reason.contains("at most 10000000")),
            "{e}"
        );
    }
    assert!(Schedule::log(0.0, 1.0, 3).is_err());
    assert!(Schedule::from_values(vec![0.0, 0.5, 0.5]).is_err());
    assert!(Schedule::from_values(vec![0.0, f64::NAN]).is_err());
    assert!(Schedule::from_values(vec![1.0, 0.5, 0.0]).is_ok());
    // The serde path (try_from/into a list of values) validates as well.
    assert!(Schedule::try_from(vec![0.0, 0.0]).is_err());
    let v: Vec<f64> = Schedule::linear(0.0, 1.0, 2).unwrap().into();
    assert_eq!(v, vec![0.0, 0.5, 1.0]);
    assert!(matches!(
        LinearLoadPath::new(3, vec![0, 5], vec![0.0; 2], vec![0.0; 2]),
        Err(SolveError::BadPrescribed { dof: 5, .. })
    ));
    let p = SpringChain::new(2, 1.0, 0.0);
    let sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let load = FnLoadPath::new();
    assert!(matches!(
        Stepper::new(
            sys,
            Box::new(Newton::default()),
            vec![0.0; 2],
            "x",
            Box::new(load),
            Schedule::linear(0.0, 1.0, 1).unwrap()
        ),
        Err(SolveError::Length { .. })
    ));
}

#[test]
fn public_types_are_send() {
    fn send<T: Send>() {}
    send::<Stepper>();
    send::<System>();
    send::<crate::Assembler>();
    send::<crate::FaerLlt>();
    send::<crate::FaerLdlt>();
    send::<crate::Newton>();
    send::<crate::Fire>();
    send::<StepReport>();
    send::<crate::Outcome>();
    // A whole simulation runs on another thread.
    let h = std::thread::spawn(|| {
        let p = SpringChain::new(3, 1.0, 0.0);
        let mut s = chain_force_stepper(&p, 1.0, 2);
        s.run(&p, &mut NoObserver).failure.is_none()
    });
    assert!(h.join().unwrap());
    let _ = <SpringChain as Problem>::force_scale;
}

#[test]
fn secant_predictor_saves_iterations_on_a_log_spaced_path() {
    // Displacement-controlled stretch of a stiffening chain, log-spaced steps.
    let p = SpringChain::new(6, 1.0, 1.0);
    let mut counts = Vec::new();
    for predictor in [Predictor::None, Predictor::Secant, Predictor::Auto] {
        let load = FnLoadPath::new()
            .prescribe(0, |_| 0.0)
            .prescribe(6, |t| 3.0 * t);
        let system = System::new(&p, Box::new(FaerLlt::new())).unwrap();
        let mut s = Stepper::new(
            system,
            Box::new(Newton::default()),
            vec![0.0; 7],
            "stretch",
            Box::new(load),
            Schedule::log(0.01, 1.0, 12).unwrap(),
        )
        .unwrap();
        s.settings.predictor = predictor;
        let sum = s.run(&p, &mut NoObserver);
        assert!(sum.failure.is_none());
        // Uniform stretch: x_i = 0.5 i at t = 1, reaction k u + c u³ with u = 0.5. Held to what
        // the converged state promises (`NewtonSettings` docs): the correction still missing
        // is below `increment_tol · length_scale` (1 here) and the reaction is resolved to
        // `reaction_tol` relative. (Newton with two chord corrections stops 1.5e-8 and 4.3e-8 relative away.)
        let promise = NewtonSettings::default();
        for i in 0..7 {
            assert!((s.state()[i] - 0.5 * i as f64).abs() < promise.increment_tol);
        }
        let g = p.force(0.5);
        assert!((s.reactions(&p).unwrap()[6] - g).abs() < promise.reaction_tol * g.abs());
        counts.push(sum.iterations);
    }
    assert!(
        counts[1] < counts[0],
        "secant {} vs none {}",
        counts[1],
        counts[0]
    );
    assert!(
        counts[2] <= counts[1],
        "auto {} vs secant {}",
        counts[2],
        counts[1]
    );
}

#[test]
fn pure_incremental_reports_a_singular_tangent_instead_of_a_silent_zero_step() {
    // Nothing held: the tangent has a rigid-translation mechanism. The thesis scheme's one
    // linear solve must fail loudly, naming an equation.
    let p = SpringChain::new(4, 1.0, 0.0);
    let load = FnLoadPath::new().force(4, |t| t).force(0, |t| -t);
    let system = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut s = Stepper::new(
        system,
        Box::new(Incremental::new()),
        vec![0.0; 5],
        "free",
        Box::new(load),
        Schedule::linear(0.0, 1.0, 2).unwrap(),
    )
    .unwrap();
    s.settings.max_cuts = 1;
    let r = s.step(&p, &mut NoObserver);
    assert!(
        matches!(r.status, Status::SingularTangent { equation } if equation < 5),
        "{r:?}"
    );
    assert_eq!(s.state(), &[0.0; 5]);
    assert_eq!(s.load_parameter(), 0.0);
}

#[test]
fn a_solve_still_minimising_at_its_iteration_limit_is_continued_not_cut() {
    // A stiffening chain pulled to a large load from no prediction: Newton with a line search
    // needs more than 2 iterations. Each attempt lowers the energy, so the stepper continues
    // it at the same load instead of halving the step.
    let p = SpringChain::new(4, 1.0, 5.0);
    let newton = || {
        Box::new(Newton::new(NewtonSettings {
            max_iterations: 2,
            ..Default::default()
        }))
    };
    let mut s = chain_force_stepper(&p, 200.0, 1);
    s.settings.predictor = Predictor::None;
    s.set_solver(newton());
    let r = s.step(&p, &mut NoObserver);
    assert_eq!(r.status, Status::Converged, "{r:?}");
    assert_eq!(r.cuts, 0, "{r:?}");
    assert!(r.continuations >= 1, "{r:?}");
    assert!(r.iterations > 2, "{r:?}");
    let u = cubic_root(1.0, 5.0, 200.0);
    // Newton's residual tolerance 1e-6 relative to the load on a well-conditioned chain.
    assert!((s.state()[4] - 4.0 * u).abs() < 1e-6 * 4.0 * u);

    // Without continuations the same attempt is cut (and the step may still converge in
    // halves, but it is no longer one solve at the target load).
    let mut s = chain_force_stepper(&p, 200.0, 1);
    s.settings.predictor = Predictor::None;
    s.settings.max_continuations = 0;
    s.set_solver(newton());
    let r = s.step(&p, &mut NoObserver);
    assert!(r.cuts >= 1, "{r:?}");
    assert_eq!(r.continuations, 0);
}

/// `Stepper::memory` / `restore` (issue 12): from a state saved after a cut step (sub-step
/// fraction below 1) with the secant history in use, the continued steps repeat bit for bit;
/// a bad memory is refused and leaves the stepper as it was.
#[test]
fn restore_repeats_the_steps_after_a_saved_state_bit_for_bit() {
    let p = SpringChain::new(4, 1.0, 5.0);
    let make = || {
        let mut s = chain_force_stepper(&p, 200.0, 3);
        s.settings.predictor = Predictor::Secant;
        s.settings.growth = 1.25;
        s.set_solver(Box::new(Newton::new(NewtonSettings {
            max_iterations: 6,
            line_search: false,
            ..Default::default()
        })));
        s
    };
    let mut s = make();
    let first = s.step(&p, &mut NoObserver);
    assert_eq!(first.status, Status::Converged);
    assert!(first.cuts >= 1, "{first:?}");
    let (x1, m1) = (s.state().to_vec(), s.memory());
    assert!(m1.previous.is_some(), "the secant history is kept");
    assert!(
        m1.fraction < 1.0,
        "slow regrowth leaves the sub-step cut: {m1:?}"
    );
    let mut after = Vec::new();
    while !s.is_finished() {
        assert!(s.step(&p, &mut NoObserver).is_success());
        after.push(s.state().to_vec());
    }
    // Back to the saved state, then the same steps again.
    s.restore(&x1, &m1).unwrap();
    assert_eq!((s.next_step(), s.load_parameter()), (m1.next, m1.t));
    let mut again = Vec::new();
    while !s.is_finished() {
        assert!(s.step(&p, &mut NoObserver).is_success());
        again.push(s.state().to_vec());
    }
    let bits = |v: &[Vec<f64>]| -> Vec<Vec<u64>> {
        v.iter()
            .map(|x| x.iter().map(|f| f.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&again), bits(&after));
    // A fresh stepper restored to the saved state does the same.
    let mut fresh = make();
    fresh.restore(&x1, &m1).unwrap();
    fresh.step(&p, &mut NoObserver);
    assert_eq!(bits(&[fresh.state().to_vec()]), bits(&after[..1]));
    // Refused memories change nothing.
    let before = (s.state().to_vec(), s.memory());
    let bad = |f: &dyn Fn(&mut crate::StepperMemory)| {
        let mut m = m1.clone();
        f(&mut m);
        m
    };
    for m in [
        bad(&|m| m.next = 0),
        bad(&|m| m.next = 9),
        bad(&|m| m.fraction = 0.0),
        bad(&|m| m.t = f64::NAN),
        bad(&|m| m.solver = vec![-1.0]),
        bad(&|m| m.previous = Some((0.0, vec![0.0; 2]))),
    ] {
        assert!(s.restore(&x1, &m).is_err(), "{m:?}");
        assert_eq!((s.state().to_vec(), s.memory()), before);
    }
    assert!(matches!(
        s.restore(&x1[1..], &m1),
        Err(SolveError::Length { .. })
    ));
}

/// The tangent predictor's guard (`StepperSettings::predictor_guard`): a chain of springs whose
/// linear stiffness is 1e-6 of its cubic one predicts, from its unloaded state, an increment of
/// 1e6 per spring for a unit force; the guard drops it (its energy ~1e24 is far above the plain
/// prediction's 0) and Newton starts from the plain state. Both ways the step converges to the
/// same equilibrium; the guarded one needs fewer iterations (3 against 28). On a path where the prediction is
/// good (the smooth chain above), the guard keeps it and changes no bit.
#[test]
fn the_predictor_guard_drops_a_prediction_above_the_plain_one_and_keeps_a_good_one() {
    let p = SpringChain::new(4, 1e-6, 1.0);
    let run = |guard: bool| {
        let mut s = chain_force_stepper(&p, 1.0, 1);
        s.settings.predictor = Predictor::Tangent;
        s.settings.predictor_guard = guard;
        let r = s.step(&p, &mut NoObserver);
        assert_eq!(r.status, Status::Converged, "guard {guard}: {r:?}");
        (r.iterations, s.state().to_vec())
    };
    assert!(crate::StepperSettings::default().predictor_guard);
    let (it_on, x_on) = run(true);
    let (it_off, x_off) = run(false);
    let u = cubic_root(1e-6, 1.0, 1.0);
    for x in [&x_on, &x_off] {
        assert!(
            (x[4] - 4.0 * u).abs() < 1e-8 * 4.0 * u,
            "{x:?} vs {}",
            4.0 * u
        );
    }
    assert!(
        it_on < it_off,
        "guarded {it_on} iterations, unguarded {it_off}"
    );

    let smooth = SpringChain::new(10, 1.0, 1.0);
    let path = |guard: bool| {
        let mut s = chain_force_stepper(&smooth, 20.0, 20);
        s.settings.predictor = Predictor::Tangent;
        s.settings.predictor_guard = guard;
        let sum = s.run(&smooth, &mut NoObserver);
        assert!(sum.failure.is_none());
        (sum.iterations, super::problems::bits(s.state()))
    };
    assert_eq!(path(true), path(false));
}

/// The guard's shifted predictions (`StepperSettings::predictor_guard_shifts`) on a soft mode
/// at its instability (`SoftMode`, soft eigenvalue `ε = 1e-9` of a unit diagonal, `c = 0.01`):
/// the tangent increment `2c/ε = 2e7` of the sum `s` has `Π ≈ 4e28`, and its fourth halving is
/// still far above the plain prediction's `½`. Through the tangent shifted by `μ = 0.1` the sum
/// is predicted at `2c/(ε + μ) ≈ 0.2`, 7 % below the equilibrium's 0.215, where the residual
/// `|s³ − c| = 0.002` is a fifth of the plain state's `c` (the next shift, 1, predicts
/// `s = 0.02` at a higher energy and ends the ladder). The step then converges in no more
/// iterations than from the plain state, to the same equilibrium (to 1e-6 relative, what
/// Newton's reaction test promises of the stresses). On one unknown the line search finds the
/// tiny step along the huge direction at once, so the iterations do not show the gain that a
/// network does (`tests/hardcases.rs`: `sweep/rho13/lb1e-4/seed2/unit-cell`, 84 → 21 at its
/// step 10). The shifts cost factorisations, which the report counts. With `ε = 0` the tangent
/// at the start cannot be factorised at all: the shifted predictions are then the guard's only
/// ones, and they predict the same.
#[test]
fn the_guard_shifts_the_tangent_of_a_soft_mode_instead_of_dropping_its_prediction() {
    assert!(crate::StepperSettings::default().predictor_guard_shifts);
    for eps in [1e-9, 0.0] {
        let p = super::problems::SoftMode {
            k: 1.0,
            eps,
            a: 1.0,
            c: 0.01,
        };
        let run = |shifts: bool| {
            let load = LinearLoadPath::new(3, vec![2], vec![0.0], vec![1.0]).unwrap();
            let system = System::new(&p, Box::new(FaerLlt::new())).unwrap();
            let mut s = Stepper::new(
                system,
                Box::new(Newton::default()),
                vec![0.0; 3],
                "soft",
                Box::new(load),
                Schedule::linear(0.0, 1.0, 1).unwrap(),
            )
            .unwrap();
            s.settings.predictor = Predictor::Tangent;
            s.settings.predictor_guard_shifts = shifts;
            let mut first = Initial(Vec::new());
            let r = s.step(&p, &mut first);
            assert_eq!(
                r.status,
                Status::Converged,
                "eps {eps}, shifts {shifts}: {r:?}"
            );
            (r, s.state().to_vec(), first.0[0])
        };
        let (on, x_on, r0_on) = run(true);
        let (off, x_off, r0_off) = run(false);
        let s_eq = p.s_eq(1.0);
        for x in [&x_on, &x_off] {
            assert!(
                (x[0] + x[1] - s_eq).abs() < 1e-6 * s_eq && (x[0] - x[1]).abs() < 1e-6 * s_eq,
                "eps {eps}: {x:?} against s = {s_eq}"
            );
        }
        assert!(
            on.iterations <= off.iterations,
            "eps {eps}: {} iterations with the shifted prediction, {} without",
            on.iterations,
            off.iterations
        );
        assert!(
            (r0_on - 0.2 * r0_off).abs() < 1e-3 * r0_on,
            "eps {eps}: predicted residual {r0_on:e} with shifts, {r0_off:e} without"
        );
        assert!(
            on.factorisations > off.factorisations,
            "eps {eps}: {on:?} / {off:?}"
        );
    }
}

/// The residual norm at each solve's first iterate (the predicted state).
struct Initial(Vec<f64>);

impl Observer for Initial {
    fn on_iteration(&mut self, info: &crate::IterationInfo<'_>) {
        if info.iteration == 0 {
            self.0.push(info.residual_norm);
        }
    }
}

/// The largest residual norm at the predicted states of the steps that end at t = 0.5, 0.75
/// and 1 of a force-controlled path of the stiffening chain (`steps` a multiple of 4), and the
/// Newton iterations of the path.
fn predicted_residual(predictor: Predictor, steps: usize) -> (f64, usize) {
    let p = SpringChain::new(10, 1.0, 1.0);
    let mut s = chain_force_stepper(&p, 20.0, steps);
    s.settings.predictor = predictor;
    let mut seen = Initial(Vec::new());
    let sum = s.run(&p, &mut seen);
    assert!(sum.failure.is_none(), "{predictor:?}: {:?}", sum.failure);
    assert_eq!(seen.0.len(), steps, "one solve per step");
    let worst = [steps / 2, 3 * steps / 4, steps]
        .iter()
        .fold(0.0_f64, |m, &k| m.max(seen.0[k - 1]));
    (worst, sum.iterations)
}

/// `Predictor::Hermite` on a smooth path: the tangent prediction's error is second order in the
/// step and the Hermite extrapolation's third order, so halving the step divides the residual
/// at the predicted state by about 4 and 8 (the residual is linear in the prediction error,
/// the chain's tangent being regular). Measured from 40 to 80 steps: 4.12 and 8.61; the bounds
/// 3–5 and 6–10 leave room for the next-order terms at these step sizes. The Hermite residual
/// is also far below the tangent's (6.0e-4 against 9.4e-3 at 40 steps), and the path takes
/// fewer Newton iterations (43 against 44).
#[test]
fn hermite_prediction_is_third_order_on_a_smooth_path() {
    let (t40, it_t) = predicted_residual(Predictor::Tangent, 40);
    let (t80, _) = predicted_residual(Predictor::Tangent, 80);
    let (h40, it_h) = predicted_residual(Predictor::Hermite, 40);
    let (h80, _) = predicted_residual(Predictor::Hermite, 80);
    let (rt, rh) = (t40 / t80, h40 / h80);
    assert!(
        (3.0..5.0).contains(&rt),
        "tangent: halving the step divides by {rt}"
    );
    assert!(
        (6.0..10.0).contains(&rh),
        "Hermite: halving the step divides by {rh}"
    );
    assert!(h40 < 0.2 * t40, "Hermite {h40:e} against tangent {t40:e}");
    assert!(it_h < it_t, "Hermite {it_h} iterations, tangent {it_t}");
}

/// The Hermite predictor keeps its curvature term only where it lowers the energy: on a linear
/// chain whose prescribed end reverses direction at t = 0.5, the tangent prediction is exact
/// at every step (no Newton iteration), and the curvature of the last step (the reversal
/// step's `v − s = 2v`) would put the first step after the reversal off equilibrium by `2hv`.
/// The energy test drops it there, so every step still needs no iteration.
#[test]
fn hermite_predictor_drops_a_curvature_term_that_raises_the_energy() {
    let p = SpringChain::new(6, 3.0, 0.0);
    let load = FnLoadPath::new()
        .prescribe(0, |_| 0.0)
        .prescribe(6, |t: f64| 2.0 * t.min(1.0 - t));
    let system = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut s = Stepper::new(
        system,
        Box::new(Newton::default()),
        vec![0.0; 7],
        "there and back",
        Box::new(load),
        Schedule::linear(0.0, 1.0, 8).unwrap(),
    )
    .unwrap();
    s.settings.predictor = Predictor::Hermite;
    while !s.is_finished() {
        let r = s.step(&p, &mut NoObserver);
        assert_eq!(r.status, Status::Converged, "{r:?}");
        assert_eq!(r.iterations, 0, "step {}: {r:?}", r.step);
    }
    let end = s.state()[6];
    assert!(end.abs() < 1e-12, "back at the start: {end:e}");
}

/// The Hermite predictor reads the previous converged state, so the stepper's memory keeps it
/// and a restore continues bit for bit; the curvature term is in use on this path (its states
/// differ from the tangent predictor's).
#[test]
fn hermite_restore_repeats_the_steps_bit_for_bit() {
    let p = SpringChain::new(10, 1.0, 1.0);
    let path = |predictor: Predictor, restore_after: Option<usize>| {
        let mut s = chain_force_stepper(&p, 20.0, 8);
        s.settings.predictor = predictor;
        let mut states = Vec::new();
        let mut saved = None;
        while !s.is_finished() {
            assert!(s.step(&p, &mut NoObserver).is_success());
            states.push(super::problems::bits(s.state()));
            if Some(states.len()) == restore_after {
                let m = s.memory();
                assert!(m.previous.is_some(), "the Hermite history is kept");
                saved = Some((s.state().to_vec(), m));
            }
        }
        if let Some((x, m)) = saved {
            s.restore(&x, &m).unwrap();
            let mut again = Vec::new();
            while !s.is_finished() {
                assert!(s.step(&p, &mut NoObserver).is_success());
                again.push(super::problems::bits(s.state()));
            }
            assert_eq!(again, states[restore_after.unwrap()..]);
        }
        states
    };
    let hermite = path(Predictor::Hermite, Some(3));
    assert_ne!(hermite, path(Predictor::Tangent, None));
}
