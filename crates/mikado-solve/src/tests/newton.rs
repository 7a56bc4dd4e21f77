//! Newton (convergence order, line search, Levenberg shift), FIRE, the incremental scheme,
//! prescribed unknowns and reactions, non-finite evaluation.

use super::problems::{
    DoubleWells, NanBeyondOne, Overshoot, RandomBlocks, Rosenbrock, SpringChain, StiffRing,
    WeakSaddle,
};
use crate::{
    Context, DenseKind, DenseReference, FaerLdlt, FaerLlt, Fire, Globalisation, Incremental,
    IterationInfo, Newton, NewtonSettings, NoObserver, NonlinearSolver, Observer, Outcome, Problem,
    Status, System, Task,
};

fn run(p: &dyn Problem, s: &mut dyn NonlinearSolver, sys: &mut System, x: &mut [f64]) -> Outcome {
    s.solve(Task::new(p, sys, &mut NoObserver, Context::default()), x)
}

/// Chain of 8 stiffening springs, node 0 fixed, dead force P on the last node: every spring
/// carries P, so u solves k u + c u³ = P and x_i = i u.
fn chain_setup(p: &dyn Problem, force: f64) -> System {
    let mut sys = System::new(p, Box::new(FaerLlt::new())).unwrap();
    sys.set_prescribed(&[0]).unwrap();
    let n = p.n_dofs();
    let mut f = vec![0.0; n];
    f[n - 1] = force;
    sys.set_external_force(&f).unwrap();
    sys
}

fn cubic_root(k: f64, c: f64, p: f64) -> f64 {
    // Newton on a scalar, to round-off; k u + c u³ is monotone for k, c > 0.
    let mut u = p / k;
    for _ in 0..100 {
        u -= (k * u + c * u * u * u - p) / (k + 3.0 * c * u * u);
    }
    u
}

#[test]
fn newton_converges_quadratically_on_a_smooth_problem() {
    let p = SpringChain::new(8, 1.0, 1.0);
    let mut sys = chain_setup(&p, 10.0);
    let mut x = vec![0.0; 9];
    // Plain Newton (the second-order correction makes each iteration two chord-Newton steps).
    let mut newton = Newton::new(NewtonSettings {
        residual_tol: 1e-13,
        corrections: 0,
        ..Default::default()
    });
    let out = run(&p, &mut newton, &mut sys, &mut x);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    let u = cubic_root(1.0, 1.0, 10.0);
    for i in 0..9 {
        assert!((x[i] - i as f64 * u).abs() < 1e-10 * 8.0 * u);
    }
    // Order estimate p = log(r_{k+1}/r_k) / log(r_k/r_{k−1}) on consecutive residuals in the
    // asymptotic range (below 1e-1 and well above round-off 1e-14·P): quadratic means p ≈ 2.
    let h = &out.residual_history;
    let mut orders = Vec::new();
    for k in 1..h.len() - 1 {
        if h[k - 1] < 1.0 && h[k + 1] > 1e-12 {
            orders.push((h[k + 1] / h[k]).ln() / (h[k] / h[k - 1]).ln());
        }
    }
    assert!(!orders.is_empty(), "history {h:?}");
    for o in orders {
        assert!(o > 1.8, "convergence order {o}, history {h:?}");
    }
}

#[test]
fn line_search_saves_an_overshooting_newton_step() {
    // E = √(1+x²): from x = 1.5 pure Newton maps x → −x³ and blows up.
    let mut sys = System::new(&Overshoot, Box::new(FaerLlt::new())).unwrap();
    let mut x = [1.5];
    let mut pure = Newton::new(NewtonSettings {
        line_search: false,
        ..Default::default()
    });
    let out = run(&Overshoot, &mut pure, &mut sys, &mut x);
    assert!(!out.status.is_success(), "{out:?}");
    let mut x = [1.5];
    let out = run(&Overshoot, &mut Newton::default(), &mut sys, &mut x);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    // Residual tol 1e-8 on g = x/√(1+x²) ≈ x near 0.
    assert!(x[0].abs() < 1e-8);
}

#[test]
fn levenberg_shift_handles_an_indefinite_start() {
    // At x ≈ 0 the Hessian −1 + κ L is indefinite (κ = 0.1).
    let p = DoubleWells::new(20, 0.1);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut x: Vec<f64> = (0..20).map(|i| 0.01 * (i as f64 - 9.5)).collect();
    let e0 = sys.energy(&p, &x).unwrap();
    assert!(sys.assemble(&p, &x).is_ok());
    assert!(sys.factorise(0.0).is_err(), "start must be indefinite");
    let out = run(&p, &mut Newton::default(), &mut sys, &mut x);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    assert!(out.energy < e0);
    // A minimum: the tangent there is positive definite.
    sys.assemble(&p, &x).unwrap();
    assert!(sys.factorise(0.0).is_ok());
    // Every well is near ±1 (coupling shifts them by O(κ)).
    assert!(x.iter().all(|v| (v.abs() - 1.0).abs() < 0.3), "{x:?}");
}

/// Newton from 1e-3 of the way between the saddle and a minimum of [`WeakSaddle`] at
/// `η = 1e-9` (and `c = η`, so that the minima are at `t = ±1` and the forces far above the
/// absolute floor), with the given shift settings: its outcome and the final `t`.
fn escape_weak_saddle(settings: NewtonSettings) -> (Outcome, f64) {
    let p = WeakSaddle { eta: 1e-9, c: 1e-9 };
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut x = WeakSaddle::at(1e-3 * p.t_min()).to_vec();
    sys.assemble(&p, &x).unwrap();
    assert!(sys.factorise(0.0).is_err(), "the start must be indefinite");
    let out = run(&p, &mut Newton::new(settings), &mut sys, &mut x);
    (out, std::f64::consts::FRAC_1_SQRT_2 * (x[0] - x[1]))
}

/// The Levenberg shift tracks a weakly negative curvature instead of staying at
/// `shift_initial`. With `μ` fixed at 1e-6 above the curvature `−1e-9` (what the search did
/// before `shift_decay`: `shift_min = shift_initial` emulates it), the unstable component grows
/// by `μ/(μ − η) ≈ 1 + 1e-3` per iteration and 2000 iterations are not enough to leave the
/// saddle (about 7000 are needed); tracked, the shift reaches the order of `η` in about
/// `log₃(1e3)` iterations and the escape takes a few more. The minimum is exact to the
/// tolerance: `t = √(η/c) = 1` to 1e-6 (the increment test; the root is simple).
#[test]
fn the_shift_tracks_a_weakly_negative_curvature() {
    let settings = NewtonSettings {
        max_iterations: 2000,
        ..Default::default()
    };
    let (out, t) = escape_weak_saddle(settings.clone());
    assert_eq!(out.status, Status::Converged, "{out:?}");
    let t_min = 1.0;
    assert!(
        (t - t_min).abs() < 1e-6 * t_min,
        "t = {t:e}, expected {t_min:e}"
    );
    assert!(out.iterations < 60, "{} iterations", out.iterations);
    let fixed = NewtonSettings {
        shift_min: settings.shift_initial,
        shift_decay: 10.0,
        ..settings
    };
    let (stuck, _) = escape_weak_saddle(fixed);
    assert_eq!(stuck.status, Status::MaxIterations, "{stuck:?}");
}

/// `shift_reach` > 1 (a first retry further below the tracked shift): from the weak saddle the
/// shift reaches the curvature sooner, so the escape takes fewer iterations (measured: 5
/// against 11) to the same minimum; the indefinite start of [`DoubleWells`] ends in the same
/// wells; 10 is the default.
#[test]
fn a_deeper_first_retry_of_the_shift_converges_to_the_same_minima() {
    assert_eq!(NewtonSettings::default().shift_reach, 10.0);
    let base = NewtonSettings {
        max_iterations: 2000,
        shift_reach: 1.0,
        ..Default::default()
    };
    let (tracked, t1) = escape_weak_saddle(base.clone());
    let (reached, t10) = escape_weak_saddle(NewtonSettings {
        shift_reach: 10.0,
        ..base.clone()
    });
    assert_eq!(reached.status, Status::Converged, "{reached:?}");
    assert!((t10 - 1.0).abs() < 1e-6, "t = {t10:e}");
    assert!((t1 - 1.0).abs() < 1e-6, "t = {t1:e}");
    assert!(
        reached.iterations < tracked.iterations,
        "reach 10: {} iterations, tracked: {}",
        reached.iterations,
        tracked.iterations
    );

    let p = DoubleWells::new(20, 0.1);
    let start: Vec<f64> = (0..20).map(|i| 0.01 * (i as f64 - 9.5)).collect();
    let solve = |reach: f64| {
        let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
        let mut x = start.clone();
        let mut newton = Newton::new(NewtonSettings {
            shift_reach: reach,
            ..Default::default()
        });
        let out = run(&p, &mut newton, &mut sys, &mut x);
        assert_eq!(out.status, Status::Converged, "reach {reach}: {out:?}");
        sys.assemble(&p, &x).unwrap();
        assert!(sys.factorise(0.0).is_ok(), "reach {reach}: a minimum");
        (out.iterations, x)
    };
    let (i1, x1) = solve(1.0);
    let (i10, x10) = solve(10.0);
    // In a well: the two springs pull an unknown with at most 2κ·2 = 0.4 against the well's
    // curvature 2 at ±1, so it sits within about 0.2 of ±1.
    assert!(x10.iter().all(|v| (v.abs() - 1.0).abs() < 0.3), "{x10:?}");
    let wells = |x: &[f64]| x.iter().map(|v| v.is_sign_positive()).collect::<Vec<_>>();
    assert_eq!(wells(&x1), wells(&x10), "{i1} / {i10} iterations");
}

#[test]
fn newton_minimises_rosenbrock() {
    // The classic start (−1.2, 1) crosses the region where the Hessian is indefinite.
    // (For n ≥ 4 the chained function also has a local minimum near (−1, 1, …, 1), so the
    // larger chain starts at 0, from where the descent leads to all ones.)
    for (n, start) in [(2, vec![-1.2, 1.0]), (6, vec![0.0; 6])] {
        let p = Rosenbrock::new(n);
        for linear in [true, false] {
            let mut sys = if linear {
                System::new(&p, Box::new(FaerLlt::new())).unwrap()
            } else {
                System::new(&p, Box::new(FaerLdlt::new())).unwrap()
            };
            let mut x = start.clone();
            let mut newton = Newton::new(NewtonSettings {
                max_iterations: 200,
                ..Default::default()
            });
            let out = run(&p, &mut newton, &mut sys, &mut x);
            assert_eq!(out.status, Status::Converged, "{out:?}");
            // Residual 1e-8 with Hessian eigenvalues ≥ ~0.4 at the minimum: error ≲ 1e-7.
            assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-6), "n = {n}: {x:?}");
        }
    }
}

#[test]
fn fire_converges_to_the_newton_solution() {
    let p = SpringChain::new(8, 1.0, 0.5);
    let mut sys = chain_setup(&p, 2.0);
    let mut xn = vec![0.0; 9];
    assert_eq!(
        run(&p, &mut Newton::default(), &mut sys, &mut xn).status,
        Status::Converged
    );
    let mut xf = vec![0.0; 9];
    let out = run(&p, &mut Fire::default(), &mut sys, &mut xf);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    assert!(out.iterations > 10, "FIRE is an MD scheme, not a one-shot");
    // Both stop at residual 1e-8 with chain compliance ≤ 8: states within ~1e-7.
    for i in 0..9 {
        assert!((xf[i] - xn[i]).abs() < 1e-6, "{i}: {} vs {}", xf[i], xn[i]);
    }
}

#[test]
fn fire_with_unit_masses_converges() {
    let p = RandomBlocks::new(30, 40, 5);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut xn = vec![0.0; 30];
    assert_eq!(
        run(&p, &mut Newton::default(), &mut sys, &mut xn).status,
        Status::Converged
    );
    let mut xf = vec![0.0; 30];
    let mut fire = Fire::default();
    fire.settings.mass = crate::FireMass::Unit;
    fire.settings.residual_tol = 1e-7;
    let out = run(&p, &mut fire, &mut sys, &mut xf);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    let err = xf
        .iter()
        .zip(&xn)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    // Residual 1e-7 and smallest Hessian eigenvalue ≥ 0.1·(min block count) ~ O(0.1): ≲ 1e-5.
    assert!(err < 1e-4, "{err}");
}

#[test]
fn incremental_step_is_exact_for_a_linear_problem() {
    let p = SpringChain::new(5, 2.0, 0.0);
    let mut sys = chain_setup(&p, 3.0);
    let mut x = vec![0.0; 6];
    let out = run(&p, &mut Incremental::with_correction(), &mut sys, &mut x);
    assert_eq!(out.status, Status::NotChecked);
    assert_eq!(out.iterations, 1);
    for i in 0..6 {
        assert!((x[i] - 1.5 * i as f64).abs() < 1e-12);
    }
}

#[test]
fn prescribed_dofs_give_the_known_reaction() {
    // Both ends held: x0 = 0, x8 = 4 → every spring stretched u = 0.5, force k u + c u³.
    let p = SpringChain::new(8, 1.0, 2.0);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    sys.set_prescribed(&[0, 8]).unwrap();
    let mut x = vec![0.0; 9];
    x[8] = 4.0;
    let out = run(&p, &mut Newton::default(), &mut sys, &mut x);
    assert_eq!(out.status, Status::Converged);
    let f = p.force(0.5);
    assert_eq!(x[8], 4.0, "prescribed value untouched");
    // Reaction = ∂E/∂x at the held unknowns; the residual there is zero.
    assert!((sys.gradient()[8] - f).abs() < 1e-9);
    assert!((sys.gradient()[0] + f).abs() < 1e-9);
    assert_eq!(sys.residual()[8], 0.0);
    for i in 0..9 {
        assert!((x[i] - 0.5 * i as f64).abs() < 1e-9);
    }
    // Matrix rows of held unknowns are decoupled.
    let pat = sys.pattern().clone();
    assert_eq!(sys.matrix_values()[pat.find(7, 8).unwrap()], 0.0);
    assert!(sys.matrix_values()[pat.diag()[8]] > 0.0);
    // The dense reference gives the same state (pattern over all unknowns, same constraints).
    let mut sd = System::new(&p, Box::new(DenseReference::new(DenseKind::Llt))).unwrap();
    sd.set_prescribed(&[0, 8]).unwrap();
    let mut y = vec![0.0; 9];
    y[8] = 4.0;
    assert_eq!(
        run(&p, &mut Newton::default(), &mut sd, &mut y).status,
        Status::Converged
    );
    assert!(x.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-10));
}

#[test]
fn jacobi_scaling_does_not_change_the_solution() {
    let p = RandomBlocks::new(40, 60, 8);
    let mut a = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut b = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    b.jacobi_scaling = false;
    let mut xa = vec![0.0; 40];
    let mut xb = vec![0.0; 40];
    assert_eq!(
        run(&p, &mut Newton::default(), &mut a, &mut xa).status,
        Status::Converged
    );
    assert_eq!(
        run(&p, &mut Newton::default(), &mut b, &mut xb).status,
        Status::Converged
    );
    assert!(xa.iter().zip(&xb).all(|(u, v)| (u - v).abs() < 1e-7));
}

#[test]
fn non_finite_energy_is_diverged_not_a_panic() {
    let mut sys = System::new(&NanBeyondOne, Box::new(FaerLlt::new())).unwrap();
    let mut x = [0.0];
    let mut pure = Newton::new(NewtonSettings {
        line_search: false,
        ..Default::default()
    });
    let out = run(&NanBeyondOne, &mut pure, &mut sys, &mut x);
    assert_eq!(out.status, Status::Diverged);
    // With the line search the NaN region is avoided, but the minimiser (x = 3) is unreachable:
    // a failure status, a finite state.
    let mut x = [0.0];
    let out = run(&NanBeyondOne, &mut Newton::default(), &mut sys, &mut x);
    assert!(!out.status.is_success(), "{out:?}");
    assert!(x[0].is_finite() && x[0] <= 1.0);
    // FIRE too.
    let mut x = [0.0];
    let mut fire = Fire::default();
    fire.settings.max_iterations = 1000;
    let out = run(&NanBeyondOne, &mut fire, &mut sys, &mut x);
    assert!(!out.status.is_success());
}

#[test]
fn wrong_state_length_is_invalid_input() {
    let p = SpringChain::new(3, 1.0, 0.0);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut x = vec![0.0; 2];
    for s in [
        &mut Newton::default() as &mut dyn NonlinearSolver,
        &mut Fire::default(),
        &mut Incremental::new(),
    ] {
        assert!(matches!(
            run(&p, s, &mut sys, &mut x).status,
            Status::InvalidInput(_)
        ));
    }
    let mut bad = Newton::new(NewtonSettings {
        armijo: 0.7,
        ..Default::default()
    });
    let mut x = vec![0.0; 4];
    assert!(
        matches!(run(&p, &mut bad, &mut sys, &mut x).status, Status::InvalidInput(m) if m.contains("armijo"))
    );
    // The tracked shift's settings: a decay that does not lower the shift, a floor that is not
    // a shift.
    for (name, settings) in [
        (
            "shift_decay",
            NewtonSettings {
                shift_decay: 1.0,
                ..Default::default()
            },
        ),
        (
            "shift_min",
            NewtonSettings {
                shift_min: 0.0,
                ..Default::default()
            },
        ),
        (
            "shift_reach",
            NewtonSettings {
                shift_reach: 0.5,
                ..Default::default()
            },
        ),
        (
            "shift_reach",
            NewtonSettings {
                shift_reach: f64::NAN,
                ..Default::default()
            },
        ),
        // The relaxation's threshold: a move, not a sign or a NaN.
        (
            "relaxation_threshold",
            NewtonSettings {
                relaxation_threshold: -1e-5,
                ..Default::default()
            },
        ),
        (
            "relaxation_threshold",
            NewtonSettings {
                relaxation_threshold: f64::NAN,
                ..Default::default()
            },
        ),
    ] {
        let status = run(&p, &mut Newton::new(settings), &mut sys, &mut x).status;
        assert!(
            matches!(&status, Status::InvalidInput(m) if m.contains(name)),
            "{status:?}"
        );
    }
}

#[derive(Default)]
struct Count {
    iterations: Vec<usize>,
    shifts: usize,
}

impl Observer for Count {
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        self.iterations.push(info.iteration);
        if info.shift > 0.0 {
            self.shifts += 1;
        }
    }
}

#[test]
fn observer_sees_every_iteration() {
    let p = DoubleWells::new(10, 0.1);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut x: Vec<f64> = (0..10).map(|i| 0.02 * (i as f64 - 4.5)).collect();
    let mut obs = Count::default();
    let out = Newton::default().solve(
        Task::new(&p, &mut sys, &mut obs, Context::default()),
        &mut x,
    );
    assert_eq!(out.status, Status::Converged);
    assert_eq!(obs.iterations, (0..=out.iterations).collect::<Vec<_>>());
    assert!(obs.shifts > 0, "the indefinite start needs a shift");
    assert_eq!(out.residual_history.len(), out.iterations + 1);
}

#[test]
fn newton_regularises_a_mechanism_with_the_shift() {
    // Free-floating chain under self-equilibrated end forces ±P: the translation mode carries
    // no force, so the shifted Newton converges to an equilibrium (stretch u = P/k per spring).
    let p = SpringChain::new(10, 2.0, 0.0);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut f = vec![0.0; 11];
    f[0] = -1.0;
    f[10] = 1.0;
    sys.set_external_force(&f).unwrap();
    let mut x = vec![0.0; 11];
    let mut obs = Count::default();
    let out = Newton::default().solve(
        Task::new(&p, &mut sys, &mut obs, Context::default()),
        &mut x,
    );
    assert_eq!(out.status, Status::Converged, "{out:?}");
    assert!(obs.shifts > 0);
    for i in 0..10 {
        assert!((x[i + 1] - x[i] - 0.5).abs() < 1e-7);
    }
}

/// Adds a constant `offset` and a deterministic "round-off noise" `1e-9 sin(1e12 Σ x_local + b)` to
/// every block energy, leaving the gradient and Hessian exact: as in a real element whose
/// energy is a difference of large terms, the energy is only known to ~ε·offset.
struct Noisy<P>(P, f64);

impl<P: Problem> Problem for Noisy<P> {
    fn n_dofs(&self) -> usize {
        self.0.n_dofs()
    }
    fn n_blocks(&self) -> usize {
        self.0.n_blocks()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        self.0.block_dofs(b)
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        let s: f64 = self.0.block_dofs(b).iter().map(|&i| x[i]).sum();
        self.1 + 1e-9 * (1e12 * s + b as f64).sin() + self.0.eval_block(b, x, g, h)
    }
}

#[test]
fn line_search_falls_back_to_the_residual_when_energy_is_round_off() {
    // Offset 1e6 per block: the round-off scale 100 ε Σ|E_b| ≈ 2e-7 exceeds the 1e-9 noise,
    // while the last Newton steps change the energy by ~r²/k ≪ 1e-9: an Armijo test on the
    // noisy energy rejects about half of them, and the search must judge them by the residual.
    // Twenty loads, so that the outcome does not hinge on one lucky noise sample.
    let p = Noisy(SpringChain::new(8, 1.0, 1.0), 1e6);
    for k in 0..20 {
        let load = 0.5 + 0.125 * k as f64;
        let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
        sys.set_prescribed(&[0]).unwrap();
        let mut f = vec![0.0; 9];
        f[8] = load;
        sys.set_external_force(&f).unwrap();
        let mut x = vec![0.0; 9];
        let mut newton = Newton::new(NewtonSettings {
            residual_tol: 1e-12,
            ..Default::default()
        });
        let out = run(&p, &mut newton, &mut sys, &mut x);
        assert_eq!(out.status, Status::Converged, "load {load}: {out:?}");
        let u = cubic_root(1.0, 1.0, load);
        // Residual ≤ 1e-12 and tangent stiffness ≥ 1 per spring: error ≤ 8e-12.
        assert!(
            (x[8] - 8.0 * u).abs() < 8e-12 + 1e-14 * u,
            "{} vs {}",
            x[8],
            8.0 * u
        );
    }
}

/// The second-order correction (a chord step with the same factorisation after each trial
/// point) reaches the same solution of the smooth spring chain in fewer factorisations than
/// plain Newton: Newton + chord step is a third-order method (Traub), so it cannot need more.
#[test]
fn second_order_correction_saves_factorisations() {
    let p = SpringChain::new(8, 1.0, 1.0);
    let u = cubic_root(1.0, 1.0, 10.0);
    let mut facts = Vec::new();
    for correction in [0, 1] {
        let mut sys = chain_setup(&p, 10.0);
        let mut x = vec![0.0; 9];
        let mut newton = Newton::new(NewtonSettings {
            residual_tol: 1e-13,
            corrections: correction,
            ..Default::default()
        });
        let out = run(&p, &mut newton, &mut sys, &mut x);
        assert_eq!(out.status, Status::Converged, "{out:?}");
        // Tolerance: the residual test 1e-13·P with stiffness ≥ 1 bounds the error by ~1e-12.
        for (i, xi) in x.iter().enumerate() {
            assert!((xi - i as f64 * u).abs() < 1e-10 * 8.0 * u);
        }
        facts.push(out.factorisations);
    }
    assert!(
        facts[1] < facts[0],
        "factorisations plain/corrected {facts:?}"
    );
}

/// The trust-region globalisation reaches the same minimum as the line search on an
/// overshooting start (the stiffening spring chain under a large load, from zero).
#[test]
fn trust_region_converges_to_the_line_search_solution() {
    let p = SpringChain::new(8, 1.0, 1.0);
    let u = cubic_root(1.0, 1.0, 100.0);
    for glob in [Globalisation::LineSearch, Globalisation::TrustRegion] {
        let mut sys = chain_setup(&p, 100.0);
        let mut x = vec![0.0; 9];
        let mut newton = Newton::new(NewtonSettings {
            residual_tol: 1e-12,
            globalisation: glob,
            ..Default::default()
        });
        let out = run(&p, &mut newton, &mut sys, &mut x);
        assert_eq!(out.status, Status::Converged, "{glob:?}: {out:?}");
        // Tolerance as above, scaled by the load 100.
        for (i, xi) in x.iter().enumerate() {
            assert!((xi - i as f64 * u).abs() < 1e-9 * 8.0 * u, "{glob:?}");
        }
    }
}

/// The spring chain with absolute coordinates: its springs compute `x_j − x_i` from values of
/// about `coordinates`, so an unknown is only resolved to `ε · coordinates`, which it declares.
struct AbsoluteChain {
    chain: SpringChain,
    coordinates: f64,
}

impl Problem for AbsoluteChain {
    fn n_dofs(&self) -> usize {
        self.chain.n_dofs()
    }
    fn n_blocks(&self) -> usize {
        self.chain.n_blocks()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        self.chain.block_dofs(b)
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        self.chain.eval_block(b, x, g, h)
    }
    fn roundoff_scales(&self, scales: &mut [f64]) {
        scales.iter_mut().for_each(|s| *s = self.coordinates);
    }
}

/// A residual below round-off cannot be asked for: four stiff linear springs (k = 1e9) at
/// coordinates ~1e3 carry a dead force P = 1. Each spring force `k (x_{j} − x_i)` is computed
/// from coordinates known to ε·1e3 ≈ 2e-13, so the residual cannot drop below ≈ k·2e-13 = 2e-4.
/// The problem declares that resolution ([`Problem::roundoff_scales`] = 1e3); with the default
/// allowance (100 units of ε · 1e3 · K_ii ≈ 0.04) Newton stops at the floor with the exact
/// solution to a few ulp of the coordinates. The floor comes from the declared scale only, never
/// from the size of `x`: the same chain declaring a resolution of 1e-3 (as a problem computing
/// from displacements of that size would) is not accepted at that residual (its floor is then
/// 100 ε 1e-3 K_ii ≈ 4e-8), although its coordinates are still 1e3.
#[test]
fn newton_stops_at_the_round_off_floor_the_problem_declares() {
    let x_start: Vec<f64> = (0..5).map(|i| 1000.0 + i as f64).collect();
    // Zero rest length: every spring ends at u = P/k = 1e-9.
    let exact: Vec<f64> = (0..5).map(|i| 1000.0 + i as f64 * 1e-9).collect();
    let chain = |coordinates| AbsoluteChain {
        chain: SpringChain::new(4, 1e9, 0.0),
        coordinates,
    };

    let p = chain(1e3);
    let mut sys = chain_setup(&p, 1.0);
    let mut x = x_start.clone();
    let out = run(&p, &mut Newton::default(), &mut sys, &mut x);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    for (a, b) in x.iter().zip(&exact) {
        // A few ulp of 1e3 (2.3e-13 each).
        assert!((a - b).abs() < 2e-12, "{a} vs {b}");
    }

    let p = chain(1e-3);
    let mut sys = chain_setup(&p, 1.0);
    let mut x = x_start.clone();
    let mut strict = Newton::new(NewtonSettings {
        max_iterations: 20,
        ..Default::default()
    });
    let out = run(&p, &mut strict, &mut sys, &mut x);
    assert_ne!(out.status, Status::Converged, "{out:?}");
    assert!(out.residual_norm > 1e-8, "{out:?}");
}

/// FIRE from an indefinite start (double wells at x ≈ 0, Hessian −I + κL) with each mass and with
/// and without the Newton polish: it must converge to the tolerance (1e-8 · force scale 1, checked
/// on an independent gradient evaluation), to a minimum (the Hessian there passes Cholesky), and
/// report polish iterations exactly when it polishes.
#[test]
fn fire_converges_an_indefinite_start_with_each_mass_and_with_the_polish() {
    use crate::{FireMass, FireSettings};
    let p = DoubleWells::new(6, 0.1);
    let start: Vec<f64> = (0..6).map(|i| 0.05 * ((i + 1) as f64).sin()).collect();
    for mass in [FireMass::Unit, FireMass::Diagonal, FireMass::Tangent] {
        for polish in [None, Some(NewtonSettings::default())] {
            let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
            let mut fire = Fire::new(FireSettings {
                mass,
                polish: polish.clone(),
                ..FireSettings::default()
            });
            let mut x = start.clone();
            let out = run(&p, &mut fire, &mut sys, &mut x);
            assert_eq!(
                out.status,
                Status::Converged,
                "{mass:?}, polish {polish:?}: {out:?}"
            );
            sys.assemble(&p, &x).unwrap();
            assert!(
                sys.residual_norm() <= 1e-8,
                "{mass:?}: {}",
                sys.residual_norm()
            );
            assert!(sys.factorise(0.0).is_ok(), "{mass:?}: not a minimum: {x:?}");
            if polish.is_some() {
                assert!(
                    out.polish_iterations >= 1 && out.polish_iterations < out.iterations,
                    "{out:?}"
                );
            } else {
                assert_eq!(out.polish_iterations, 0);
            }
        }
    }
}

/// Tangent masses are a Cholesky factorisation: with an `LDLᵀ` system FIRE refuses with a
/// message naming what it needs, instead of running on an indefinite metric.
#[test]
fn fire_with_tangent_masses_needs_a_cholesky_solver() {
    let p = DoubleWells::new(4, 0.1);
    let mut sys = System::new(&p, Box::new(FaerLdlt::new())).unwrap();
    let mut x = vec![0.1; 4];
    let out = run(&p, &mut Fire::default(), &mut sys, &mut x);
    assert!(
        matches!(&out.status, Status::InvalidInput(m) if m.contains("LLᵀ")),
        "{out:?}"
    );
}

/// `System::reaction_change` is `K_pf d` with the couplings of the last assembly (saved before
/// the constraints zero them), and `load_level` is `max_p |g_p| / √K_pp`: checked on a
/// stiffening chain with node 0 held, where `K_01 = −(k + 3c u₀²)` for the first spring's
/// stretch `u₀` and the reaction is `g_0 = −(k u₀ + c u₀³)`. Exact up to round-off (1e-12).
#[test]
fn reaction_change_and_load_level_are_the_constrained_couplings() {
    let p = SpringChain::new(3, 2.0, 0.5);
    let mut sys = chain_setup(&p, 0.0);
    let x = [0.0, 0.3, 0.5, 0.9];
    sys.assemble(&p, &x).unwrap();
    let u0: f64 = 0.3;
    let k01 = -(2.0 + 3.0 * 0.5 * u0 * u0);
    let d = [0.0, 1e-3, -2e-3, 5e-4];
    let (mut change, mut res) = (vec![0.0; 4], vec![0.0; 4]);
    sys.reaction_change(&d, &mut change, &mut res);
    assert!((change[0] - k01 * d[1]).abs() < 1e-12, "{change:?}");
    assert!(
        change[1..].iter().all(|&c| c == 0.0),
        "free unknowns have no reaction"
    );
    assert!(res[0] > 0.0 && res[0] < 1e-12, "resolution {res:?}");
    let g0 = -(2.0 * u0 + 0.5 * u0 * u0 * u0);
    assert!((sys.gradient()[0] - g0).abs() < 1e-12);
    let level = sys.load_level();
    assert!((level - g0.abs() / (-k01).sqrt()).abs() < 1e-12, "{level}");
}

/// The retraction hook: on a point of a stiff ring pushed 1.2 rad round it, Newton's straight
/// trial points stretch the ring (`K t²/(2R)` against `s`), so the line search cuts every step;
/// with the problem's retraction (`p ↦ p |p₀|/|p|`, a rotation) the same solver takes nearly
/// full steps. Both reach the closed-form minimum; the retraction needs fewer iterations, and
/// switching `NewtonSettings::retraction` off gives back the unretracted iteration count.
#[test]
fn the_retraction_turns_cut_steps_into_full_rotations() {
    let solve = |retract: bool, setting: bool| {
        let p = StiffRing {
            k: 1e6,
            r: 1.0,
            s: 1.0,
            target: 1.2,
            retract,
        };
        let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
        let mut x = vec![1.0, 0.0];
        let mut newton = Newton::new(NewtonSettings {
            residual_tol: 1e-10,
            max_iterations: 500,
            retraction: setting,
            ..Default::default()
        });
        let out = run(&p, &mut newton, &mut sys, &mut x);
        assert_eq!(out.status, Status::Converged, "{out:?}");
        // Converged to the closed form: the residual test (1e-10 of the load level, here s/R)
        // leaves the angle to ~1e-10 and the radius to s/K.
        assert!(
            (x[0] - 1.2f64.cos()).abs() < 1e-6 && (x[1] - 1.2f64.sin()).abs() < 1e-6,
            "{x:?}"
        );
        out.iterations
    };
    let plain = solve(false, true);
    let retracted = solve(true, true);
    let off = solve(true, false);
    assert_eq!(off, plain, "retraction off must be the plain solver");
    assert!(
        2 * retracted <= plain,
        "retraction {retracted} iterations against {plain} without"
    );
}
