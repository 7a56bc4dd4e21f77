//! Running an rve [`Loading`] with mikado-solve's Newton on LDLᵀ from the zero state, every
//! stage in turn, asserting that every step converges: the common driver of the tests that
//! need equilibrium states of a network problem.

use mikado_rve::{Loading, NetworkProblem};
use mikado_solve::{FaerLdlt, Newton, NewtonSettings, NoObserver, Stepper, System};

/// The converged states of a [`solve_counting`] run and what they cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The state after every step of every stage, in order.
    pub states: Vec<Vec<f64>>,
    /// Newton iterations over all steps.
    pub iterations: usize,
    /// Step cuts over all steps.
    pub cuts: usize,
}

impl Run {
    /// Mean Newton iterations per converged step.
    pub fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / self.states.len() as f64
    }
}

/// Newton with residual tolerance `tol` (units of the problem's force scale) and increment
/// tolerance 1e-6 L; returns the state after every step of every stage.
pub fn solve(p: &NetworkProblem, loading: &Loading, tol: f64) -> Vec<Vec<f64>> {
    solve_with(p, loading, settings(tol))
}

/// The Newton settings of [`solve`]: residual tolerance `tol`, increment tolerance 1e-6 L.
pub fn settings(tol: f64) -> NewtonSettings {
    NewtonSettings {
        residual_tol: tol,
        increment_tol: 1e-6,
        ..NewtonSettings::default()
    }
}

/// [`solve`] with explicit Newton settings (e.g. a tighter reaction tolerance).
pub fn solve_with(
    p: &NetworkProblem,
    loading: &Loading,
    settings: NewtonSettings,
) -> Vec<Vec<f64>> {
    solve_counting(p, loading, settings).states
}

/// [`solve_with`], also counting Newton iterations and step cuts. Panics on a step that fails,
/// with its failure.
pub fn solve_counting(p: &NetworkProblem, loading: &Loading, settings: NewtonSettings) -> Run {
    let system = System::new(p, Box::new(FaerLdlt::new())).expect("a valid problem");
    let x0 = p.zero_state();
    let (path, sched) = loading
        .load_path(
            0,
            p.dof_map(),
            p.macro_values(&x0).expect("the state fits the problem"),
        )
        .expect("a loading that fits the problem");
    let mut st = Stepper::new(
        system,
        Box::new(Newton::new(settings)),
        x0,
        loading.stages[0].label.clone(),
        Box::new(path),
        sched,
    )
    .expect("valid stepper input");
    let mut run = Run {
        states: Vec::new(),
        iterations: 0,
        cuts: 0,
    };
    for s in 0..loading.stages.len() {
        if s > 0 {
            let q = p
                .macro_values(st.state())
                .expect("the state fits the problem");
            let (path, sched) = loading
                .load_path(s, p.dof_map(), q)
                .expect("a loading that fits the problem");
            st.set_stage(loading.stages[s].label.clone(), Box::new(path), sched)
                .expect("a valid stage");
        }
        while !st.is_finished() {
            let r = st.step(p, &mut NoObserver);
            assert!(r.is_success(), "step failed: {:?}", r.failure());
            run.iterations += r.iterations;
            run.cuts += r.cuts;
            run.states.push(st.state().to_vec());
        }
    }
    run
}
