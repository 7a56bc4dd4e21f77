//! Nonlinear solvers behind the [`NonlinearSolver`] trait, their [`Outcome`], and the
//! [`Observer`] that sees every iteration and every load step.
//!
//! ## Convergence (Newton)
//! A converged state is a promise that its reactions — the generalised forces on the
//! prescribed unknowns, which are the stresses of a network (thesis eq. 4.10) — and its free
//! unknowns are resolved, at any load level. [`Newton`] therefore judges an iterate `x_k` by the
//! correction still missing, `d = −K⁻¹ r`, and declares convergence only when all three hold:
//! 1. **Residual**, relative to the load, in Jacobi-scaled units: every free unknown has
//!    `|r_i| ≤ residual_tol · G · √K_ii`, with the load level `G = max_p |g_p|/√K_pp` over the
//!    reactions (and external forces) of the same assembly ([`System::load_level`]). `r_i²/2K_ii`
//!    is the energy released by relaxing unknown `i` alone, and `G²/2` the energy scale of the
//!    load, so the test means the same at Γ = 1e-7 as at Γ = 1, and for displacements as for
//!    rotations, whatever their stiffness. Two floors: an absolute `absolute_tol · F`
//!    (`F = Problem::force_scale()`, default 1e-15 EA, only for a step at zero load), and the
//!    round-off floor `roundoff_factor · ε · s_i · |K_ii|`, with `s_i` the unknown's round-off
//!    scale from [`crate::Problem::roundoff_scales`] — for a beam network the length of the
//!    shortest element at the node (a chord `d0 + Δu` is only known to `ε l0`), never the box or
//!    the coordinates. That floor is a displacement change of `roundoff_factor · ε · s_i`.
//! 2. **Increment**: `‖d‖_∞ ≤ increment_tol · L`, with `L = Problem::length_scale()`, unless
//!    the energy the correction would release, `|r·d|`, is below the round-off of the energy
//!    itself (`100 ε Σ_b |E_b|`, the threshold below which the line search cannot tell a step
//!    from its start either): such a correction runs along a mode so soft that no step can be
//!    validated along it (at l_b = 1e-4, up to 1e-4 L for 1e-15 EA·L), and the state is only
//!    determined to that extent there; the reaction test still guards the stresses.
//! 3. **Reactions**: the first-order change `|K_pf d_f|` that `d` would still make to each
//!    reaction is below `reaction_tol · max(|g_p|, reaction_floor · max_q |g_q|)`
//!    ([`System::reaction_change`]). This is what makes the stresses accurate to
//!    `reaction_tol` relative (1e-7 by default, well inside the promised 1e-6): the residual
//!    alone says nothing about the stress of a floppy network, where a tiny force imbalance
//!    still hides a large displacement error.
//!
//! `d` is the exact Newton correction at `x_k` (one factorisation — the same one the next
//! iteration would need, so nothing is wasted when the test fails), or, when the linear solver
//! holds an unshifted factorisation made during this load step (the previous iterate's, or the
//! tangent predictor's) at a state that itself passed the residual test, its chord estimate
//! `−K_{k−1}⁻¹ r_k` (one back-substitution; equal to the Newton correction to first order in
//! `‖x_k − x_{k−1}‖`). A factorisation of a state still far from equilibrium is not trusted
//! for this (`NewtonSettings::chord_check` gives the case that showed why). A predicted state is thus accepted
//! with zero iterations only after an accurate residual and a correction have been computed at
//! it: a predictor that is one unrefined solve of an ill-conditioned tangent is refined by the
//! iterations (iterative refinement) until the reactions stop moving.
//!
//! ## Relaxation of local unknowns (Newton)
//! With `NewtonSettings::relaxation`, unknowns that a problem marks as local
//! ([`Problem::local_unknowns`]: for beam networks the nodes inside segments) are brought to
//! equilibrium group by group, by small dense Newton solves with every other unknown held,
//! before each global direction (nonlinear elimination; the private `relax` module). It only
//! lowers `Π` and changes the path of the iterations, not the test above: a converged state
//! passes the same three criteria with or without it.
//!
//! FIRE keeps the absolute test `‖r‖_∞ ≤ residual_tol · F` and its last MD displacement.

use crate::error::SolveError;
use crate::system::System;
use crate::Problem;

/// Why a solver stopped. `Converged` (and `NotChecked` for the incremental scheme) are
/// successes; the others are failures that leave the caller's state unchanged when a stepper
/// runs the solver.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Status {
    /// Residual and increment criteria both met.
    Converged,
    /// The solver took its step(s) without checking equilibrium (the incremental scheme).
    NotChecked,
    /// The iteration limit was reached.
    MaxIterations,
    /// No step length along the search direction decreased the merit function.
    LineSearchFailed,
    /// Energy, gradient or Hessian became NaN/infinite, or the residual exploded.
    Diverged,
    /// The tangent could not be factorised even with the largest Levenberg shift; `equation` is
    /// the global unknown at which the pivot failed (look for a mechanism there).
    SingularTangent {
        /// Global unknown with the failed pivot.
        equation: usize,
    },
    /// An observer asked to stop.
    Stopped,
    /// Bad input (wrong lengths, a problem that changed size…), with the message.
    InvalidInput(String),
    /// The stepper has no step left in its schedule.
    ScheduleFinished,
}

impl Status {
    /// `Converged` or `NotChecked`.
    pub fn is_success(&self) -> bool {
        matches!(self, Status::Converged | Status::NotChecked)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Converged => write!(f, "converged"),
            Status::NotChecked => write!(f, "step taken without equilibrium check"),
            Status::MaxIterations => write!(f, "iteration limit reached"),
            Status::LineSearchFailed => write!(f, "line search failed"),
            Status::Diverged => write!(f, "diverged (non-finite or exploding residual)"),
            Status::SingularTangent { equation } => {
                write!(f, "singular tangent: pivot failed at equation {equation}")
            }
            Status::Stopped => write!(f, "stopped by the observer"),
            Status::InvalidInput(m) => write!(f, "invalid input: {m}"),
            Status::ScheduleFinished => write!(f, "schedule finished"),
        }
    }
}

/// The result of one nonlinear solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Outcome {
    /// Why the solver stopped.
    pub status: Status,
    /// Iterations performed (Newton: linear solves; FIRE: MD steps).
    pub iterations: usize,
    /// `‖r‖_∞` at the start of each iteration and at the end.
    pub residual_history: Vec<f64>,
    /// Final `‖r‖_∞`.
    pub residual_norm: f64,
    /// Final `‖Δx‖_∞` (last increment).
    pub increment_norm: f64,
    /// Final total energy `Π`.
    pub energy: f64,
    /// Total energy `Π` at the starting point (NaN when the solver did not evaluate it); with
    /// `energy` it tells a solve that was still minimising from one that stagnated.
    #[serde(default = "nan")]
    pub initial_energy: f64,
    /// Numerical factorisations used (including failed attempts).
    pub factorisations: usize,
    /// Of `iterations`, those of a final Newton polish (FIRE with
    /// [`FireSettings::polish`]; 0 for every other solver).
    #[serde(default)]
    pub polish_iterations: usize,
    /// Local Newton iterations of the relaxation of local unknowns (Newton with
    /// `relaxation`; each a dense solve of at most a few dozen unknowns, not a factorisation of
    /// the tangent).
    #[serde(default)]
    pub local_iterations: usize,
}

fn nan() -> f64 {
    f64::NAN
}

impl Outcome {
    fn new(capacity: usize) -> Self {
        Self {
            status: Status::MaxIterations,
            iterations: 0,
            residual_history: Vec::with_capacity(capacity.min(1024) + 1),
            residual_norm: f64::NAN,
            increment_norm: 0.0,
            energy: f64::NAN,
            initial_energy: f64::NAN,
            factorisations: 0,
            polish_iterations: 0,
            local_iterations: 0,
        }
    }

    /// Records iterate `info.iteration` (its energy and residual norm; the norm in the history
    /// only when `keep_history`) and shows it to the observer: the bookkeeping every solver does
    /// at each iterate, written once.
    fn record(&mut self, observer: &mut dyn Observer, info: IterationInfo<'_>, keep_history: bool) {
        if keep_history {
            self.residual_history.push(info.residual_norm);
        }
        self.residual_norm = info.residual_norm;
        self.energy = info.energy;
        self.iterations = info.iteration;
        observer.on_iteration(&info);
    }

    /// This outcome with its final `status` (the way every solver stops).
    fn stop(mut self, status: Status) -> Outcome {
        self.status = status;
        self
    }

    /// An outcome that failed before iterating.
    pub fn failed(status: Status) -> Self {
        let mut o = Self::new(0);
        o.status = status;
        o
    }
}

/// Where a solve happens, for messages and observers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Context<'a> {
    /// Stage label.
    pub stage: &'a str,
    /// Stage index (0-based).
    pub stage_index: usize,
    /// Scheduled step (1-based; 0 outside a stepper).
    pub step: usize,
    /// Load parameter being solved for.
    pub t: f64,
}

impl Default for Context<'_> {
    fn default() -> Self {
        Self {
            stage: "",
            stage_index: 0,
            step: 0,
            t: 0.0,
        }
    }
}

/// What one solve works on: the problem, its system (pattern, factorisation, scratch), the
/// observer that sees every iteration, and where in a load history the solve happens.
pub struct Task<'a> {
    /// The problem.
    pub problem: &'a dyn Problem,
    /// Its system, with the prescribed unknowns and the external force of this solve set.
    pub system: &'a mut System,
    /// Sees every iteration, and may stop the solve.
    pub observer: &'a mut dyn Observer,
    /// Where the solve happens.
    pub context: Context<'a>,
}

impl<'a> Task<'a> {
    /// A task from its parts.
    pub fn new(
        problem: &'a dyn Problem,
        system: &'a mut System,
        observer: &'a mut dyn Observer,
        context: Context<'a>,
    ) -> Self {
        Task {
            problem,
            system,
            observer,
            context,
        }
    }

    /// The parts: problem, system, observer, context.
    pub fn into_parts(
        self,
    ) -> (
        &'a dyn Problem,
        &'a mut System,
        &'a mut dyn Observer,
        Context<'a>,
    ) {
        (self.problem, self.system, self.observer, self.context)
    }
}

/// What an observer sees after each iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationInfo<'a> {
    /// Where.
    pub context: Context<'a>,
    /// Iteration number (0 = the starting point).
    pub iteration: usize,
    /// Total energy `Π` at the current point.
    pub energy: f64,
    /// `‖r‖_∞` at the current point.
    pub residual_norm: f64,
    /// `‖Δx‖_∞` of the increment that led here (0 at iteration 0).
    pub increment_norm: f64,
    /// Line-search step length of that increment (1 = full Newton step).
    pub step_length: f64,
    /// Levenberg shift μ used for that increment (0 = pure Newton).
    pub shift: f64,
}

impl<'a> IterationInfo<'a> {
    /// Iterate `iteration` of a solve at `context`, with its energy and residual norm; the
    /// increment, step length and shift are 0 (a starting point) until [`Self::after`] sets them.
    pub fn at(context: Context<'a>, iteration: usize, energy: f64, residual_norm: f64) -> Self {
        IterationInfo {
            context,
            iteration,
            energy,
            residual_norm,
            increment_norm: 0.0,
            step_length: 0.0,
            shift: 0.0,
        }
    }

    /// The same iterate, reached by an increment of `‖Δx‖_∞ = increment_norm` at line-search step
    /// length `step_length` and Levenberg shift `shift`.
    pub fn after(self, increment_norm: f64, step_length: f64, shift: f64) -> Self {
        IterationInfo {
            increment_norm,
            step_length,
            shift,
            ..self
        }
    }
}

/// What a host may answer after a load step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Control {
    /// Go on.
    #[default]
    Continue,
    /// Stop after this step (the state is kept).
    Stop,
}

/// Sees every iteration and every load step; all methods default to no-ops.
pub trait Observer {
    /// Called at the start and after every iteration of a nonlinear solve.
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        let _ = info;
    }
    /// Called after every scheduled load step, converged or not.
    fn on_step(&mut self, info: &crate::stepping::StepReport) -> Control {
        let _ = info;
        Control::Continue
    }
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// A nonlinear equilibrium solver: drives the free unknowns of `x` to a minimum (or
/// equilibrium) of `Π` with the prescribed unknowns held at their current values in `x`.
pub trait NonlinearSolver: Send {
    /// Solves in place. Never panics; failures are reported in the [`Outcome`]'s status. On
    /// failure `x` holds the last iterate (a stepper restores its own copy).
    fn solve(&mut self, task: Task<'_>, x: &mut [f64]) -> Outcome;

    /// A short name for reports.
    fn name(&self) -> &'static str;

    /// A predictor this solver needs, overriding the stepper's setting (the pure incremental
    /// scheme needs the tangent predictor). Default: none.
    fn predictor(&self) -> Option<crate::stepping::Predictor> {
        None
    }

    /// What the solver carries from one solve to the next (Newton: the Levenberg shift of its
    /// last direction, which seeds the next solve's first shift), so that a checkpoint
    /// ([`Stepper::memory`](crate::Stepper::memory)) can continue bit for bit. Default: nothing.
    fn memory(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Puts back what [`memory`](Self::memory) returned. Errors: a memory of the wrong length or
    /// with a value out of range (the solver is unchanged then). Default: accepts only the empty
    /// memory.
    fn set_memory(&mut self, memory: &[f64]) -> Result<(), crate::SolveError> {
        crate::assembly::check_len("solver memory", 0, memory.len())
    }
}

fn check_problem(problem: &dyn Problem, system: &System, x: &[f64]) -> Result<(), Status> {
    if x.len() != system.n() || problem.n_dofs() != system.n() {
        return Err(Status::InvalidInput(format!(
            "x has length {}, problem n_dofs {}, system built for {}",
            x.len(),
            problem.n_dofs(),
            system.n()
        )));
    }
    Ok(())
}

fn scales(problem: &dyn Problem) -> (f64, f64) {
    let f = problem.force_scale();
    let l = problem.length_scale();
    let f = if f.is_finite() && f > 0.0 { f } else { 1.0 };
    let l = if l.is_finite() && l > 0.0 { l } else { 1.0 };
    (f, l)
}

/// Evaluates `Π` and the residual at `x` — with the matrix when `with_matrix` — mapping a failed
/// evaluation to its status (the first thing every solver does in an iteration).
fn evaluate(
    problem: &dyn Problem,
    system: &mut System,
    x: &[f64],
    with_matrix: bool,
) -> Result<f64, Status> {
    let r = if with_matrix {
        system.assemble(problem, x)
    } else {
        system.assemble_gradient(problem, x)
    };
    r.map_err(|e| status_of(&e))
}

fn status_of(e: &SolveError) -> Status {
    match e {
        SolveError::NonFinite { .. } => Status::Diverged,
        other => Status::InvalidInput(other.to_string()),
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

mod fire;
mod incremental;
mod newton;
pub(crate) mod relax;

pub use fire::{Fire, FireMass, FireSettings};
pub use incremental::Incremental;
pub use newton::{Globalisation, Newton, NewtonSettings};
