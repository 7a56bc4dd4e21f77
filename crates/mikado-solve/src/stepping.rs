//! Quasi-static load stepping with prediction, automatic step cutting and regrowth.
//!
//! A [`Stepper`] owns the [`System`], a [`NonlinearSolver`], the current [`LoadPath`] and
//! [`Schedule`] (a *stage*), and the state: the last converged unknowns `x` at load parameter
//! `t`. [`Stepper::step`] advances one scheduled step `t_{k−1} → t_k`:
//! 1. predict: prescribed unknowns take their values at the trial load; free unknowns are
//!    extrapolated ([`Predictor`]);
//! 2. correct with the nonlinear solver;
//! 3. on failure, halve the sub-step (up to `max_cuts` times, not below `min_step_fraction` of
//!    the scheduled step) and retry from the last converged state; after a success the sub-step
//!    grows again by `growth` up to the full scheduled step.
//!
//! When a step finally fails, the state stays at the last converged sub-step and the
//! [`StepReport`] names stage, step, load parameter and reason. Between steps the host may read
//! and modify the state ([`Stepper::state_mut`]) or start a new stage ([`Stepper::set_stage`]).

use crate::error::{check_setting, SolveError};
use crate::load::{LoadPath, Schedule};
use crate::nonlinear::{Context, Control, NonlinearSolver, Observer, Outcome, Status, Task};
use crate::system::System;
use crate::Problem;

/// How free unknowns are predicted at the start of a (sub-)step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Predictor {
    /// Keep the free unknowns at the last converged values.
    None,
    /// Secant extrapolation from the last two converged states (none when only one is known).
    Secant,
    /// First-order (tangent) increment from the stiffness at the last converged state: one extra
    /// factorisation per sub-step (none when the condensed stiffness of that state was computed
    /// already, as the facade does for the differential modulus), and no assembly when the
    /// solver's last assembly was at that state
    /// ([`System::tangent_increment`](crate::System::tangent_increment)).
    Tangent,
    /// Secant when two converged states are known, tangent otherwise \[default\].
    #[default]
    Auto,
    /// The tangent increment `h v` (as [`Tangent`](Self::Tangent), `v = dx/dt` at the last
    /// converged state `x_k`) plus the curvature of the path over the last converged step: with
    /// the secant `s = (x_k − x_{k−1})/Δt` of that step, the Hermite extrapolation
    /// `x_k + h v + (h²/Δt)(v − s)`, whose error is third order in the step where the path is
    /// smooth (the tangent's is second order). The curvature term is kept only when the energy
    /// `Π` at the new load is below the tangent prediction's (one more energy pass per
    /// step); without a previous converged state of the stage (its first step, after
    /// [`Stepper::state_mut`]) it is the tangent prediction. The
    /// [`predictor_guard`](StepperSettings::predictor_guard) then judges the kept prediction
    /// as it judges the tangent's.
    ///
    /// Measured on the full hard-case suite (`hardcases --predictor hermite`, in
    /// `docs/hardcases-hermite.md`, against the default tangent's `docs/hardcases.md`; the
    /// facade's defaults otherwise; box 4L, Γ to 0.5 in 50 steps), mean
    /// Newton iterations per step over the converged cases of each group, tangent → Hermite:
    ///
    /// | ρ̄ | l_b = 1e-2 | 1e-3 | 1e-4 |
    /// |---|---|---|---|
    /// | 7 | 1.70 → 1.16 | 3.16 → 2.62 | 7.12 → 5.29 |
    /// | 13 | 1.59 → 1.34 | 3.60 → 3.54 | 8.03 → 8.30 |
    /// | 20 | 1.72 → 1.51 | 3.64 → 3.58 | 7.50 → 7.52 |
    /// | 38 | 2.02 → 1.79 | 4.54 → 4.56 | 7.33 → 7.27 |
    ///
    /// Over all 125 converged cases the sum of the means falls from 541.7 to 510.5 (the
    /// built-in example 3.48 → 3.42, the 16L box 9.44 → 9.40), 7 cases have a step over 50
    /// either way, but the worst step rises from 118 to 119 and the 8L box from 6.04 to 6.42.
    /// The Hermite prediction is built beside the tangent one, so where its curvature term is
    /// dropped the trial is the tangent prediction bit for bit. Where almost every step
    /// holds buckling events (ρ̄ 13 at l_b = 1e-4) the last step's secant says little about
    /// the next, and the energy test keeps the curvature term where it lowers `Π`, which is
    /// not always where it saves iterations (a prediction of lower energy can sit deeper in an
    /// indefinite region: see `NewtonSettings::shift_reach`, before which the sum was
    /// 575.2 → 549.2 and 11 cases against 9 had a step over 50); so the facade's default stays
    /// the tangent predictor.
    Hermite,
}

/// Settings of a [`Stepper`]. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepperSettings {
    /// Maximum number of halvings within one scheduled step \[8\].
    pub max_cuts: usize,
    /// Smallest sub-step as a fraction of the scheduled step \[1e-4\].
    pub min_step_fraction: f64,
    /// Sub-step growth after a converged sub-step \[2\].
    pub growth: f64,
    /// Predictor \[Auto\].
    pub predictor: Predictor,
    /// Continuations of a solve that reached its iteration limit while still making progress
    /// \[10\]: the solve goes on from its last iterate, at the same load, with a fresh iteration
    /// budget, instead of the sub-step being cut. A solver whose energy fell by more than
    /// `100 ε Σ|E_b|` (the energy's own round-off) during the attempt is minimising, not
    /// stagnating; cutting the load step would throw that progress away and, past an
    /// instability (a cluster that slides to its new equilibrium), meet the same slide again
    /// from the start. Each continuation is one more attempt of `max_iterations`.
    #[serde(default = "default_continuations")]
    pub max_continuations: usize,
    /// Guard of the tangent predictor \[true\]: the predicted state is kept only when its energy
    /// `Π` (at the new load) is not above that of the plain prediction, the last converged state
    /// with the prescribed values moved (what [`Predictor::None`] gives). Otherwise its free
    /// increment is halved, up to [`PREDICTOR_GUARD_HALVINGS`] times, until it is not, and the
    /// plain prediction is taken when no halving is. Near a singular tangent the first-order
    /// increment can be arbitrarily large (a `ρ̄ = 13`, `l_b = 1e-4` unit cell predicted nodes
    /// 10 L away, at `Π = 3e4` against `1e-6`), and Newton then spent 729 iterations and
    /// converged on another branch, with τ̄ 30× too large. Costs two energy passes per tangent
    /// prediction; a kept prediction changes no bit of the path. Not applied for a solver that
    /// requires its predictor (the incremental scheme, whose step the prediction is).
    #[serde(default = "default_true")]
    pub predictor_guard: bool,
    /// Shifted predictions in the guard \[true\]: where the guard would otherwise take the plain
    /// prediction (no halving of the tangent increment is below its energy), and where the
    /// tangent of the last converged state cannot be factorised, the first-order increment is
    /// computed again through the tangent shifted by `μ I` in its Jacobi-scaled form
    /// ([`System::shifted_tangent_increment`](crate::System::shifted_tangent_increment)), for
    /// `μ` in [`PREDICTOR_SHIFTS`] from the smallest up. A soft mode of scaled stiffness `λ`
    /// (a mechanism just stiffened by bending, at an instability) then carries `λ/(λ + μ)` of
    /// the huge increment that made the prediction fail, and the network's response to the load
    /// keeps the rest. The prediction of least energy `Π` is kept when it is below the plain
    /// one's; the ladder stops at the first shift whose energy rises again after one was. Costs
    /// one factorisation and one energy pass per shift tried, only at the steps where the guard
    /// rejects the tangent prediction (2 of 1113 on the quick hard-case suite).
    ///
    /// Measured on `sweep/rho13/lb1e-4/seed2/unit-cell` of the hard-case suite (step 10, from
    /// Γ = 0.09 near a buckling instability): the tangent prediction had `Π = 3.1e4`, its fourth
    /// halving still above the plain one's 2.97; the shift `μ = 1e-7` predicts `Π = 6.8e-3`, and
    /// the step takes 21 Newton iterations instead of 84.
    #[serde(default = "default_true")]
    pub predictor_guard_shifts: bool,
}

/// The shifts `μ` of the guard's shifted predictions
/// ([`StepperSettings::predictor_guard_shifts`]), smallest first: a decade apart from 1e-10
/// (about where the Jacobi-scaled tangent's round-off lies) to 1.
pub const PREDICTOR_SHIFTS: [f64; 11] = [
    1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0,
];

/// What [`Stepper::judge_prediction`] checks of a prediction.
#[derive(Debug, Clone, Copy)]
struct Judge {
    /// The tangent predictor's guard applies.
    guard: bool,
    /// The Hermite predictor's curvature term (`Stepper::curvature`) is to be tried on top of
    /// the tangent prediction in the trial.
    curvature: bool,
    /// The tangent increment could not be computed (the trial is the plain prediction): with
    /// the guard, only the shifted predictions are tried.
    tangent_failed: bool,
}

/// Halvings of the tangent predictor's free increment that its guard tries
/// ([`StepperSettings::predictor_guard`]) before it takes the plain prediction.
pub const PREDICTOR_GUARD_HALVINGS: usize = 4;

fn default_continuations() -> usize {
    10
}

fn default_true() -> bool {
    true
}

impl Default for StepperSettings {
    fn default() -> Self {
        Self {
            max_cuts: 8,
            min_step_fraction: 1e-4,
            growth: 2.0,
            predictor: Predictor::Auto,
            max_continuations: default_continuations(),
            predictor_guard: true,
            predictor_guard_shifts: true,
        }
    }
}

impl StepperSettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), SolveError> {
        check_setting(
            self.min_step_fraction > 0.0 && self.min_step_fraction <= 1.0,
            "min_step_fraction",
            self.min_step_fraction,
            "in (0, 1]",
        )?;
        check_setting(
            self.growth >= 1.0 && self.growth.is_finite(),
            "growth",
            self.growth,
            "finite and >= 1",
        )?;
        Ok(())
    }
}

/// What happened in one scheduled load step. Also what [`Observer::on_step`] sees.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepReport {
    /// Stage label.
    pub stage: String,
    /// Stage index (0-based, incremented by [`Stepper::set_stage`]).
    pub stage_index: usize,
    /// Scheduled step (1-based: step `k` goes from `t_{k−1}` to `t_k`).
    pub step: usize,
    /// Load parameter of the state after the step (the target on success, the last converged
    /// value on failure).
    pub t: f64,
    /// The scheduled target `t_k`.
    pub target: f64,
    /// The load parameter of the last attempt (on failure: the one that failed).
    pub attempted: f64,
    /// `Converged`/`NotChecked` on success, else the reason of the last failed attempt.
    pub status: Status,
    /// Nonlinear iterations over all attempts of this step.
    pub iterations: usize,
    /// Converged sub-steps.
    pub substeps: usize,
    /// Step halvings.
    pub cuts: usize,
    /// Continuations of solves that reached their iteration limit while making progress
    /// ([`StepperSettings::max_continuations`]).
    pub continuations: usize,
    /// Factorisations over all attempts (including predictors and failed pivots).
    pub factorisations: usize,
    /// The last solver outcome.
    pub outcome: Outcome,
    /// What the observer answered.
    pub control: Control,
}

impl StepReport {
    /// Whether the step reached its target.
    pub fn is_success(&self) -> bool {
        self.status.is_success()
    }

    /// The failure as a typed error, when the step failed.
    pub fn failure(&self) -> Option<StepFailure> {
        if self.is_success() {
            None
        } else {
            Some(StepFailure {
                stage: self.stage.clone(),
                stage_index: self.stage_index,
                step: self.step,
                t: self.t,
                attempted: self.attempted,
                status: self.status.clone(),
                iterations: self.outcome.iterations,
                residual_norm: self.outcome.residual_norm,
            })
        }
    }
}

/// A load step that finally failed; the state is the last converged one (at `t`).
#[derive(Debug, Clone, PartialEq, thiserror::Error, serde::Serialize, serde::Deserialize)]
#[error("stage {stage_index} ({stage:?}), step {step}: failed at t = {attempted} ({status}; {iterations} iterations, residual {residual_norm:e}); state kept at t = {t}")]
#[non_exhaustive]
pub struct StepFailure {
    /// Stage label.
    pub stage: String,
    /// Stage index.
    pub stage_index: usize,
    /// Scheduled step (1-based).
    pub step: usize,
    /// Load parameter of the kept (last converged) state.
    pub t: f64,
    /// Load parameter of the failed attempt.
    pub attempted: f64,
    /// Why.
    pub status: Status,
    /// Iterations of the failed attempt.
    pub iterations: usize,
    /// Residual of the failed attempt.
    pub residual_norm: f64,
}

/// Summary of [`Stepper::run`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// Steps completed in this call.
    pub steps: usize,
    /// Nonlinear iterations in this call.
    pub iterations: usize,
    /// Factorisations in this call.
    pub factorisations: usize,
    /// The failure, if a step failed.
    pub failure: Option<StepFailure>,
    /// Whether the observer stopped the run.
    pub stopped: bool,
}

/// Everything a [`Stepper`] remembers between steps besides the state `x`, the load path and the
/// schedule: with it, [`Stepper::restore`] puts a stepper back at a converged state so that the
/// next [`Stepper::step`] repeats bit for bit what followed that state (given the same load
/// path and schedule, which the host re-installs with [`Stepper::set_stage`] first).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepperMemory {
    /// [`Stepper::stage_index`].
    pub stage_index: usize,
    /// [`Stepper::next_step`] (1-based).
    pub next: usize,
    /// Load parameter of the state.
    pub t: f64,
    /// Sub-step fraction the next step starts with (in `(0, 1]`; below 1 after step cuts).
    pub fraction: f64,
    /// The previous converged state and its load parameter, the secant's and the Hermite
    /// predictor's history; `None` when there is none or when no predictor that may use it is
    /// selected (the tangent and no-prediction predictors never read it, so it is not stored
    /// for them).
    pub previous: Option<(f64, Vec<f64>)>,
    /// [`NonlinearSolver::memory`].
    pub solver: Vec<f64>,
}

/// Load stepping over stages; see the module docs.
pub struct Stepper {
    system: System,
    solver: Box<dyn NonlinearSolver>,
    load: Box<dyn LoadPath>,
    schedule: Schedule,
    next: usize,
    /// Step-control settings.
    pub settings: StepperSettings,
    stage: String,
    stage_index: usize,
    x: Vec<f64>,
    t: f64,
    prev: Vec<f64>,
    prev_t: Option<f64>,
    fraction: f64,
    trial: Vec<f64>,
    values: Vec<f64>,
    force: Vec<f64>,
    force_now: Vec<f64>,
    delta_f: Vec<f64>,
    /// The plain prediction, for the tangent predictor's guard.
    plain: Vec<f64>,
    /// The Hermite predictor's curvature term, which `judge_prediction` adds to the tangent
    /// prediction in `trial` (in `spare`) and keeps where it lowers the energy.
    curvature: Vec<f64>,
    /// A second predicted state being judged against `trial`: the Hermite prediction, or one of
    /// the guard's shifted ones.
    spare: Vec<f64>,
}

impl std::fmt::Debug for Stepper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stepper")
            .field("system", &self.system)
            .field("solver", &self.solver.name())
            .field("stage", &self.stage)
            .field("stage_index", &self.stage_index)
            .field("next_step", &self.next)
            .field("t", &self.t)
            .finish()
    }
}

impl Stepper {
    /// A stepper starting from `x0` at `t = schedule.values()[0]`, stage label `stage`. `x0` is
    /// taken as is (it should be an equilibrium, or the first step will find one).
    pub fn new(
        system: System,
        solver: Box<dyn NonlinearSolver>,
        x0: Vec<f64>,
        stage: impl Into<String>,
        load: Box<dyn LoadPath>,
        schedule: Schedule,
    ) -> Result<Self, SolveError> {
        let n = system.n();
        crate::assembly::check_len("x0", n, x0.len())?;
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite { what: "x0" });
        }
        let mut s = Self {
            system,
            solver,
            load,
            next: 1,
            t: schedule.values()[0],
            schedule,
            settings: StepperSettings::default(),
            stage: stage.into(),
            stage_index: 0,
            prev: vec![0.0; n],
            prev_t: None,
            fraction: 1.0,
            trial: vec![0.0; n],
            values: Vec::new(),
            force: vec![0.0; n],
            force_now: vec![0.0; n],
            delta_f: vec![0.0; n],
            plain: vec![0.0; n],
            curvature: Vec::new(),
            spare: Vec::new(),
            x: x0,
        };
        s.install_load()?;
        Ok(s)
    }

    fn install_load(&mut self) -> Result<(), SolveError> {
        let dofs = self.load.prescribed().to_vec();
        self.system.set_prescribed(&dofs)?;
        self.values = vec![0.0; dofs.len()];
        self.force_now.iter_mut().for_each(|v| *v = 0.0);
        self.load.external_force(self.t, &mut self.force_now);
        if self.force_now.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "external force",
            });
        }
        self.system.set_external_force(&self.force_now)?;
        Ok(())
    }

    /// Starts a new stage: a new load path and schedule, from the current state. The pattern
    /// and symbolic factorisation are kept; the secant history is cleared.
    pub fn set_stage(
        &mut self,
        stage: impl Into<String>,
        load: Box<dyn LoadPath>,
        schedule: Schedule,
    ) -> Result<(), SolveError> {
        self.load = load;
        self.t = schedule.values()[0];
        self.schedule = schedule;
        self.next = 1;
        self.stage = stage.into();
        self.stage_index += 1;
        self.prev_t = None;
        self.fraction = 1.0;
        self.install_load()
    }

    /// The converged state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The stepper's memory at the current state (see [`StepperMemory`]).
    pub fn memory(&self) -> StepperMemory {
        let chosen = self.solver.predictor().unwrap_or(self.settings.predictor);
        let reads_previous = matches!(
            chosen,
            Predictor::Secant | Predictor::Auto | Predictor::Hermite
        );
        StepperMemory {
            stage_index: self.stage_index,
            next: self.next,
            t: self.t,
            fraction: self.fraction,
            previous: self
                .prev_t
                .filter(|_| reads_previous)
                .map(|tp| (tp, self.prev.clone())),
            solver: self.solver.memory(),
        }
    }

    /// Puts the stepper back at state `x` with `memory` (from [`Stepper::memory`]) within the
    /// current stage: the host installs that state's load path and schedule first
    /// ([`Stepper::set_stage`]). Errors (the stepper is unchanged): `x` or the previous state
    /// of the wrong length or not finite, `next` outside `1..=n_steps + 1`, a fraction outside
    /// `(0, 1]`, a non-finite load parameter, or a solver memory the solver rejects.
    pub fn restore(&mut self, x: &[f64], memory: &StepperMemory) -> Result<(), SolveError> {
        let n = self.x.len();
        crate::assembly::check_len("x", n, x.len())?;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite { what: "x" });
        }
        if let Some((tp, prev)) = &memory.previous {
            crate::assembly::check_len("previous state", n, prev.len())?;
            if !tp.is_finite() || prev.iter().any(|v| !v.is_finite()) {
                return Err(SolveError::NonFinite {
                    what: "previous state",
                });
            }
        }
        let steps = self.schedule.values().len();
        check_setting(
            (1..=steps).contains(&memory.next),
            "next",
            memory.next as f64,
            "a step in 1..=n_steps + 1 of the current schedule",
        )?;
        if !memory.t.is_finite() {
            return Err(SolveError::NonFinite {
                what: "load parameter",
            });
        }
        check_setting(
            memory.fraction > 0.0 && memory.fraction <= 1.0,
            "fraction",
            memory.fraction,
            "in (0, 1]",
        )?;
        self.solver.set_memory(&memory.solver)?;
        self.x.copy_from_slice(x);
        self.stage_index = memory.stage_index;
        self.next = memory.next;
        self.t = memory.t;
        self.fraction = memory.fraction;
        match &memory.previous {
            Some((tp, prev)) => {
                self.prev_t = Some(*tp);
                self.prev.copy_from_slice(prev);
            }
            None => self.prev_t = None,
        }
        self.install_load()
    }

    /// Mutable access to the state (between steps). Clears the secant history.
    pub fn state_mut(&mut self) -> &mut [f64] {
        self.prev_t = None;
        &mut self.x
    }

    /// Load parameter of the state.
    pub fn load_parameter(&self) -> f64 {
        self.t
    }

    /// Stage label.
    pub fn stage(&self) -> &str {
        &self.stage
    }

    /// Stage index.
    pub fn stage_index(&self) -> usize {
        self.stage_index
    }

    /// The next scheduled step (1-based); `> schedule.n_steps()` when finished.
    pub fn next_step(&self) -> usize {
        self.next
    }

    /// The load path of the current stage.
    pub fn load_path(&self) -> &dyn LoadPath {
        self.load.as_ref()
    }

    /// The schedule of the current stage.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// Whether every step of the current stage is done.
    pub fn is_finished(&self) -> bool {
        self.next >= self.schedule.values().len()
    }

    /// The system (pattern, last gradient — reactions on prescribed unknowns — and matrix).
    pub fn system(&self) -> &System {
        &self.system
    }

    /// Mutable access to the system (e.g. parallel assembly, scaling).
    pub fn system_mut(&mut self) -> &mut System {
        &mut self.system
    }

    /// Replaces the nonlinear solver.
    pub fn set_solver(&mut self, solver: Box<dyn NonlinearSolver>) {
        self.solver = solver;
    }

    /// Recomputes the gradient at the current state and returns it: on prescribed unknowns the
    /// reactions (generalised forces conjugate to them, `∂E/∂x_i − f_i`).
    pub fn reactions(&mut self, problem: &dyn Problem) -> Result<&[f64], SolveError> {
        self.system.assemble_gradient(problem, &self.x)?;
        Ok(self.system.gradient())
    }

    /// The tangent condensed on the prescribed unknowns at the current (last converged) state,
    /// [`System::condensed_stiffness`]: after a converged Newton step it reuses the last
    /// factorisation when that was made at this state unshifted, and a tangent predictor of the
    /// next step reuses the one it makes otherwise.
    pub fn condensed_stiffness(
        &mut self,
        problem: &dyn Problem,
        watch: &[usize],
    ) -> Result<crate::Condensed, crate::TangentError> {
        self.system.condensed_stiffness(problem, &self.x, watch)
    }

    /// Builds the trial state at load `t_new` into `self.trial`; returns factorisations used,
    /// the failure when a tangent predictor the solver depends on cannot be computed, and what
    /// [`judge_prediction`](Self::judge_prediction) is to check.
    fn predict(&mut self, problem: &dyn Problem, t_new: f64) -> (usize, Option<Status>, Judge) {
        let n = self.x.len();
        self.load.prescribed_values(t_new, &mut self.values);
        self.force.iter_mut().for_each(|v| *v = 0.0);
        self.load.external_force(t_new, &mut self.force);
        let required = self.solver.predictor();
        let chosen = required.unwrap_or(self.settings.predictor);
        let mut failure = None;
        let mode = match (chosen, self.prev_t) {
            (Predictor::Auto, Some(_)) => Predictor::Secant,
            (Predictor::Auto, None) => Predictor::Tangent,
            (p, _) => p,
        };
        self.trial.copy_from_slice(&self.x);
        let mut judge = Judge {
            guard: false,
            curvature: false,
            tangent_failed: false,
        };
        let mut facts = 0;
        match mode {
            Predictor::Secant => {
                if let Some(tp) = self.prev_t {
                    let dt = self.t - tp;
                    if dt != 0.0 {
                        let c = (t_new - self.t) / dt;
                        for i in 0..n {
                            self.trial[i] += c * (self.x[i] - self.prev[i]);
                        }
                    }
                }
            }
            Predictor::Tangent | Predictor::Hermite => {
                let mut delta = std::mem::take(&mut self.trial);
                self.prescribed_step(&mut delta);
                for i in 0..n {
                    self.delta_f[i] = self.force[i] - self.force_now[i];
                }
                // The external force at the current state is in the system already.
                facts += 1;
                let result =
                    self.system
                        .tangent_increment(problem, &self.x, &mut delta, &self.delta_f);
                let ok = result.is_ok() && delta.iter().all(|v| v.is_finite());
                if !ok && required.is_some() {
                    failure = Some(match result {
                        Err(crate::system::TangentError::Linear(
                            crate::error::LinearError::NotPositiveDefinite { equation }
                            | crate::error::LinearError::Singular { equation },
                        )) => Status::SingularTangent { equation },
                        Err(crate::system::TangentError::Solve(
                            crate::error::SolveError::NonFinite { .. },
                        ))
                        | Ok(()) => Status::Diverged,
                        Err(e) => Status::InvalidInput(e.to_string()),
                    });
                }
                // Hermite: the curvature term (h²/Δt)(v − s) = (hv − s h)(h/Δt), on the free
                // unknowns (the prescribed ones take their values below).
                let last = self.prev_t.map(|tp| self.t - tp).filter(|&dt| dt != 0.0);
                if let (Predictor::Hermite, true, Some(dt)) = (mode, ok, last) {
                    let c = (t_new - self.t) / dt;
                    self.curvature.resize(n, 0.0);
                    for i in 0..n {
                        self.curvature[i] = (delta[i] - (self.x[i] - self.prev[i]) * c) * c;
                    }
                    for &d in self.load.prescribed() {
                        if d < n {
                            self.curvature[d] = 0.0;
                        }
                    }
                    // Added to the tangent prediction by `judge_prediction`, which keeps it
                    // only where it lowers the energy.
                    judge.curvature = self.curvature.iter().all(|v| v.is_finite());
                }
                for i in 0..n {
                    let d = if ok { delta[i] } else { 0.0 };
                    delta[i] = self.x[i] + d;
                }
                self.trial = delta;
                // Not for a solver whose scheme the predictor is (the incremental one): only a
                // prediction that a solve then corrects is guarded. Without a tangent increment
                // the guard has only its shifted predictions to try.
                judge.guard = required.is_none()
                    && self.settings.predictor_guard
                    && (ok || self.settings.predictor_guard_shifts);
                judge.tangent_failed = !ok;
            }
            Predictor::None | Predictor::Auto => {}
        }
        for (k, &d) in self.load.prescribed().iter().enumerate() {
            if d < n {
                self.trial[d] = self.values[k];
            }
        }
        (facts, failure, judge)
    }

    /// With the new load's external force in the system: the Hermite predictor's choice (the
    /// curvature term stays only when it lowers `Π` below the tangent prediction's),
    /// then the tangent predictor's guard ([`StepperSettings::predictor_guard`]), which keeps the
    /// trial state when its energy is not above the plain prediction's, else halves its free
    /// increment until it is, or tries the shifted predictions
    /// ([`StepperSettings::predictor_guard_shifts`]), or takes the plain one. Returns the
    /// factorisations it made.
    fn judge_prediction(&mut self, problem: &dyn Problem, judge: Judge) -> usize {
        let n = self.x.len();
        // The energy of the trial state when known.
        let mut e_trial = None;
        if judge.curvature {
            // The Hermite prediction beside the tangent one in `trial` (the curvature term is 0
            // on the prescribed unknowns, which keep their values bit for bit).
            self.spare.resize(n, 0.0);
            for ((h, t), k) in self.spare.iter_mut().zip(&self.trial).zip(&self.curvature) {
                *h = t + k;
            }
            let e_hermite = self.system.energy(problem, &self.spare).ok();
            let e_tangent = self.system.energy(problem, &self.trial).ok();
            e_trial = e_tangent;
            let keep = match (e_hermite, e_tangent) {
                (Some(eh), Some(et)) => eh < et,
                (Some(_), None) => true,
                _ => false,
            };
            if keep {
                std::mem::swap(&mut self.trial, &mut self.spare);
                e_trial = e_hermite;
            }
        }
        if !judge.guard {
            return 0;
        }
        self.plain.copy_from_slice(&self.x);
        for (k, &d) in self.load.prescribed().iter().enumerate() {
            if d < n {
                self.plain[d] = self.values[k];
            }
        }
        // Without a finite plain energy there is nothing to compare with: the prediction stays.
        let Ok(e_plain) = self.system.energy(problem, &self.plain) else {
            return 0;
        };
        if !judge.tangent_failed {
            let e_trial = match e_trial {
                Some(e) => Ok(e),
                None => self.system.energy(problem, &self.trial),
            };
            if matches!(e_trial, Ok(e) if e <= e_plain) {
                return 0;
            }
            for _ in 0..PREDICTOR_GUARD_HALVINGS {
                for i in 0..n {
                    self.trial[i] = self.plain[i] + 0.5 * (self.trial[i] - self.plain[i]);
                }
                if matches!(self.system.energy(problem, &self.trial), Ok(e) if e <= e_plain) {
                    return 0;
                }
            }
        }
        self.trial.copy_from_slice(&self.plain);
        if self.settings.predictor_guard_shifts {
            self.shifted_prediction(problem, e_plain)
        } else {
            0
        }
    }

    /// `delta` zero on the free unknowns and, on the prescribed ones, the step to their values
    /// at the new load (new value − current), as a tangent increment starts.
    fn prescribed_step(&self, delta: &mut [f64]) {
        let n = self.x.len();
        delta.iter_mut().for_each(|v| *v = 0.0);
        for (k, &d) in self.load.prescribed().iter().enumerate() {
            if d < n {
                delta[d] = self.values[k] - self.x[d];
            }
        }
    }

    /// The guard's shifted predictions ([`StepperSettings::predictor_guard_shifts`]): the
    /// first-order increment from the last converged state through its tangent shifted by each
    /// `μ` of [`PREDICTOR_SHIFTS`] in turn; the one of least energy goes to `trial` when it is
    /// below `e_plain` (`trial` holds the plain prediction on entry and keeps it otherwise).
    /// Stops at the first shift whose energy is not below the best once one was. Returns the
    /// factorisations made.
    fn shifted_prediction(&mut self, problem: &dyn Problem, e_plain: f64) -> usize {
        let n = self.x.len();
        let mut delta = std::mem::take(&mut self.spare);
        delta.resize(n, 0.0);
        // A prediction is kept only below `e_plain`: one was found once `best` is below it.
        let (mut best, mut facts) = (e_plain, 0);
        for &mu in &PREDICTOR_SHIFTS {
            self.prescribed_step(&mut delta);
            facts += 1;
            let ok = self
                .system
                .shifted_tangent_increment(problem, &self.x, &mut delta, &self.delta_f, mu)
                .is_ok()
                && delta.iter().all(|v| v.is_finite());
            let energy = if ok {
                for (d, x) in delta.iter_mut().zip(&self.x) {
                    *d += x;
                }
                for (k, &d) in self.load.prescribed().iter().enumerate() {
                    if d < n {
                        delta[d] = self.values[k];
                    }
                }
                self.system.energy(problem, &delta).ok()
            } else {
                None
            };
            match energy {
                Some(e) if e < best => {
                    best = e;
                    std::mem::swap(&mut self.trial, &mut delta);
                }
                _ if best < e_plain => break,
                _ => {}
            }
        }
        self.spare = delta;
        facts
    }

    /// Solves for equilibrium at load `t_new` from the trial state, in place.
    fn solve_trial(
        &mut self,
        problem: &dyn Problem,
        observer: &mut dyn Observer,
        t_new: f64,
    ) -> Outcome {
        let context = Context {
            stage: &self.stage,
            stage_index: self.stage_index,
            step: self.next,
            t: t_new,
        };
        let task = Task::new(problem, &mut self.system, observer, context);
        self.solver.solve(task, &mut self.trial)
    }

    /// Advances one scheduled step (with sub-steps as needed) and reports it to the observer.
    pub fn step(&mut self, problem: &dyn Problem, observer: &mut dyn Observer) -> StepReport {
        let mut report = StepReport {
            stage: self.stage.clone(),
            stage_index: self.stage_index,
            step: self.next,
            t: self.t,
            target: self.t,
            attempted: self.t,
            status: Status::ScheduleFinished,
            iterations: 0,
            substeps: 0,
            cuts: 0,
            continuations: 0,
            factorisations: 0,
            outcome: Outcome::failed(Status::ScheduleFinished),
            control: Control::Continue,
        };
        if self.is_finished() {
            return report;
        }
        if let Err(e) = self.settings.validate() {
            report.status = Status::InvalidInput(e.to_string());
            report.outcome = Outcome::failed(report.status.clone());
            return report;
        }
        if problem.n_dofs() != self.x.len() {
            report.status = Status::InvalidInput(format!(
                "problem has n_dofs = {}, the stepper was built for {}",
                problem.n_dofs(),
                self.x.len()
            ));
            report.outcome = Outcome::failed(report.status.clone());
            return report;
        }
        let t_begin = self.schedule.values()[self.next - 1];
        let target = self.schedule.values()[self.next];
        report.target = target;
        let full = target - t_begin;
        let mut fraction = self.fraction;
        loop {
            let remaining = target - self.t;
            let mut h = fraction * full;
            if h.abs() >= remaining.abs() * (1.0 - 1e-12) {
                h = remaining;
            }
            let t_new = if h == remaining { target } else { self.t + h };
            report.attempted = t_new;
            self.system.begin_step();
            let (facts, predictor_failure, judge) = self.predict(problem, t_new);
            report.factorisations += facts;
            let f_ok = self.system.set_external_force(&self.force);
            if (judge.guard || judge.curvature) && f_ok.is_ok() && predictor_failure.is_none() {
                report.factorisations += self.judge_prediction(problem, judge);
            }
            let outcome = match (f_ok, predictor_failure) {
                (_, Some(status)) => Outcome::failed(status),
                (Ok(()), None) => self.solve_trial(problem, observer, t_new),
                (Err(e), None) => Outcome::failed(Status::InvalidInput(e.to_string())),
            };
            let mut outcome = outcome;
            let mut continued = 0;
            while outcome.status == Status::MaxIterations
                && continued < self.settings.max_continuations
                && outcome.initial_energy - outcome.energy > 100.0 * self.system.energy_roundoff()
            {
                continued += 1;
                // The factorisation held is the last iterate's, not the predictor's of a
                // converged state: it must not count as recent, so that the chord estimate of a
                // state far from equilibrium cannot decide convergence at the continuation's
                // first iterate (see `NewtonSettings::chord_check`).
                self.system.begin_step();
                report.continuations += 1;
                report.iterations += outcome.iterations;
                report.factorisations += outcome.factorisations;
                outcome = self.solve_trial(problem, observer, t_new);
            }
            report.iterations += outcome.iterations;
            report.factorisations += outcome.factorisations;
            let ok = outcome.status.is_success();
            report.status = outcome.status.clone();
            report.outcome = outcome;
            if ok {
                std::mem::swap(&mut self.prev, &mut self.x);
                self.x.copy_from_slice(&self.trial);
                self.prev_t = Some(self.t);
                self.t = t_new;
                self.force_now.copy_from_slice(&self.force);
                report.substeps += 1;
                fraction = (fraction * self.settings.growth).min(1.0);
                if t_new == target {
                    break;
                }
            } else {
                // Restore the external force of the kept state.
                let _ = self.system.set_external_force(&self.force_now);
                let terminal = matches!(report.status, Status::InvalidInput(_));
                if terminal
                    || report.cuts >= self.settings.max_cuts
                    || fraction * 0.5 < self.settings.min_step_fraction
                {
                    break;
                }
                report.cuts += 1;
                fraction *= 0.5;
            }
        }
        report.t = self.t;
        if report.is_success() {
            self.next += 1;
            self.fraction = fraction;
        }
        report.control = observer.on_step(&report);
        report
    }

    /// Runs the remaining steps of the stage until done, a failure, or the observer stops.
    pub fn run(&mut self, problem: &dyn Problem, observer: &mut dyn Observer) -> RunSummary {
        let mut sum = RunSummary {
            steps: 0,
            iterations: 0,
            factorisations: 0,
            failure: None,
            stopped: false,
        };
        while !self.is_finished() {
            let r = self.step(problem, observer);
            sum.iterations += r.iterations;
            sum.factorisations += r.factorisations;
            if let Some(f) = r.failure() {
                sum.failure = Some(f);
                break;
            }
            sum.steps += 1;
            if r.control == Control::Stop {
                sum.stopped = true;
                break;
            }
        }
        sum
    }
}
