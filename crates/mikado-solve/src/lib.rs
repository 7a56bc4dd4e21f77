//! Fixed-pattern sparse assembly, linear solvers, nonlinear solvers and load stepping.
//!
//! This crate knows nothing about networks or beams: it solves any [`Problem`] that exposes its
//! energy, gradient and Hessian as a sum of small dense blocks over a fixed set of unknowns,
//! `E(x) = Σ_b E_b(x)`. It is the solver core of the thesis's quasi-static analyses (§3.3 and
//! App. A): the equilibrium `∂Π/∂x = 0` of the total potential `Π(x) = E(x) − f_ext·x` is found
//! at each load step with some unknowns prescribed.
//!
//! # Pieces
//! - [`Assembler`] / [`SparsePattern`]: the CSC pattern of the Hessian's upper triangle and a
//!   block → non-zero scatter map, built once; assembly of `E`, `∇E`, `∇²E` in one pass, or `E`
//!   alone (line searches), serial or parallel with bit-identical results.
//! - [`System`]: external forces, prescribed unknowns (rows/columns zeroed, positive diagonal,
//!   zero residual, so the pattern survives stage changes), Jacobi scaling, the linear solve.
//! - [`LinearSolver`]: [`FaerLlt`] (sparse Cholesky, symbolic factorisation reused; a failed
//!   pivot names its equation), [`FaerLdlt`] (indefinite), [`DenseReference`] (tests).
//! - [`NonlinearSolver`]: [`Newton`] (energy line search, Levenberg shift for indefinite
//!   tangents), [`Incremental`] (the thesis's scheme: one linear solve per load increment),
//!   [`Fire`] (Bitzek et al. 2006). Each returns an [`Outcome`] with a [`Status`].
//! - [`Stepper`]: load stepping along a [`LoadPath`] and [`Schedule`], with predictors, step
//!   cutting and regrowth, stages, one step at a time; an [`Observer`] sees every iteration and
//!   step.
//!
//! # Conventions
//! - Unknowns are plain `f64` indexed `0..n_dofs`; their meaning (displacement, rotation, macro
//!   strain) belongs to the caller. The gradient `∂E/∂x_i` is the internal generalised force
//!   conjugate to `x_i`; an external force component `f_i > 0` does work `f_i x_i` (pushes
//!   `x_i` up).
//! - The residual is `r = ∂E/∂x − f_ext` on free unknowns and `0` on prescribed ones. On a
//!   prescribed unknown, `∂E/∂x_i − f_i` is the *reaction* (the force the constraint applies to
//!   hold it, with the sign of a force acting on the system: see [`System::gradient`]).
//! - Convergence: `‖r‖_∞ ≤ residual_tol · Problem::force_scale()` **and** the estimated next
//!   increment `‖Δx‖_∞ ≤ increment_tol · Problem::length_scale()` (see [`nonlinear`]).
//! - Mixed units (lengths and radians) are put on one footing for the linear algebra by Jacobi
//!   scaling (see [`system`]); tolerances use the problem's stated scales.
//!
//! # Performance
//! `cargo bench -p mikado-solve -- --warm-up-time 1 --measurement-time 3` on a synthetic
//! corotational frame lattice (10 092 unknowns, 9 861 six-unknown blocks; 2 cores shared with
//! other jobs, so ±15 % between runs; faer sequential, supernodal, 8.3·10⁵ entries in `L`):
//! assembly of energy + gradient + Hessian 2.0–2.7 ms (parallel 1.9–2.2 ms), energy only
//! 0.45–0.7 ms, factorisation 17–29 ms, one full Newton iteration (assemble, constrain, scale,
//! factorise with the pivot check, solve, one line-search energy) 21–32 ms: **1.1–1.2× one bare
//! factorisation** of the same matrix (target ≤ 3×).
//!
//! # Example
//! Two nonlinear springs in series, `E = ½k(x₀)² + ¼c(x₁ − x₀)⁴ + ½k(x₁ − x₀)²`, with the left
//! end fixed (`x₀ = 0`) and a dead force `P` on the right end, ramped in 4 steps:
//! ```
//! use mikado_solve::*;
//!
//! struct Springs { dofs: [[usize; 2]; 2] }
//! impl Problem for Springs {
//!     fn n_dofs(&self) -> usize { 3 }
//!     fn n_blocks(&self) -> usize { 2 }
//!     fn block_dofs(&self, b: usize) -> &[usize] { &self.dofs[b] }
//!     fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
//!         let [i, j] = self.dofs[b];
//!         let u = x[j] - x[i];
//!         // E = u²/2 + u⁴/4: force u + u³, stiffness 1 + 3u².
//!         let (f, k) = (u + u * u * u, 1.0 + 3.0 * u * u);
//!         if let Some(g) = g { g[0] = -f; g[1] = f; }
//!         if let Some(h) = h { h.copy_from_slice(&[k, -k, -k, k]); }
//!         0.5 * u * u + 0.25 * u.powi(4)
//!     }
//! }
//!
//! let problem = Springs { dofs: [[0, 1], [1, 2]] };
//! let system = System::new(&problem, Box::new(FaerLlt::new())).unwrap();
//! // x0 = 0 held; force on x2 from 0 to P = 2 as t goes 0 → 1.
//! let load = LinearLoadPath::new(3, vec![0], vec![0.0], vec![0.0]).unwrap()
//!     .with_force(vec![0.0; 3], vec![0.0, 0.0, 2.0]).unwrap();
//! let mut stepper = Stepper::new(
//!     system, Box::new(Newton::default()), vec![0.0; 3], "load",
//!     Box::new(load), Schedule::linear(0.0, 1.0, 4).unwrap(),
//! ).unwrap();
//! let summary = stepper.run(&problem, &mut NoObserver);
//! assert!(summary.failure.is_none());
//! // Each spring carries P = 2: u + u³ = 2 gives u = 1, so x2 = 2. The default residual
//! // tolerance is 1e-8 relative to the load, so x2 is known to about 1e-8 relative.
//! assert!((stepper.state()[2] - 2.0).abs() < 1e-7);
//! // The reaction at the fixed end balances the load, to the reaction tolerance (1e-7 relative).
//! assert!((stepper.reactions(&problem).unwrap()[0] + 2.0).abs() < 2e-7);
//! ```
#![warn(missing_docs)]

pub mod assembly;
pub mod error;
pub mod linear;
pub mod load;
pub mod nonlinear;
mod simplicial;
pub mod stepping;
pub mod system;

pub use assembly::{Assembler, EnergySum, Hold, SparsePattern};
pub use error::{LinearError, SolveError};
pub use linear::{
    CholeskyKernel, DenseKind, DenseReference, FaerLdlt, FaerLlt, FillOrdering, LinearSolver,
    DEFAULT_PIVOT_TOL,
};
pub use load::{FnLoadPath, LinearLoadPath, LoadFn, LoadPath, Schedule, MAX_SCHEDULE_STEPS};
pub use nonlinear::{
    Context, Control, Fire, FireMass, FireSettings, Globalisation, Incremental, IterationInfo,
    Newton, NewtonSettings, NoObserver, NonlinearSolver, Observer, Outcome, Status, Task,
};
pub use stepping::{
    Predictor, RunSummary, StepFailure, StepReport, Stepper, StepperMemory, StepperSettings,
};
pub use system::{Condensed, System, TangentError};

/// What [`Observer::on_step`] sees (the same as a [`StepReport`]).
pub type StepInfo = StepReport;

/// An optional output buffer of [`Problem::eval_block`]: `None` when the caller does not need
/// that quantity (then it is not computed).
pub type Slot<'a> = Option<&'a mut [f64]>;

/// A nonlinear problem `min_x E(x)` written as a sum of blocks (elements):
/// `E(x) = Σ_b E_b(x)`, where block `b` depends only on the unknowns `block_dofs(b)`.
///
/// The sparsity pattern of the Hessian is the union of the blocks' dense `k × k` couplings; it is
/// built once from `block_dofs` and never changes. Unknowns may include DOFs that a load path
/// prescribes; the solver eliminates those itself.
pub trait Problem: Sync {
    /// Number of unknowns `n` (the length of `x`).
    fn n_dofs(&self) -> usize;

    /// Number of blocks.
    fn n_blocks(&self) -> usize;

    /// The global unknowns that block `b` depends on, in the order of its local vectors. The
    /// same unknown never appears twice in one block. Must not change between calls.
    fn block_dofs(&self, b: usize) -> &[usize];

    /// Evaluates block `b` at the full state `x`: returns its energy `E_b`, and, when given,
    /// writes its gradient `∂E_b/∂x_local` into `grad` (length `k`) and its Hessian into `hess`
    /// (`k × k`, column-major, symmetric). Must be pure (no interior mutability) so that blocks can
    /// be evaluated in parallel. The energy and gradient must not depend on which of `grad` and
    /// `hess` are asked for, bit for bit: block reuse ([`Assembler::set_reuse`]) serves energy
    /// and gradient passes from a block evaluated with its Hessian
    /// (`mikado_testkit::check_blocks` checks it).
    fn eval_block(&self, b: usize, x: &[f64], grad: Slot<'_>, hess: Slot<'_>) -> f64;

    /// A typical magnitude of the generalised forces of the problem (units of `∂E/∂x`), against
    /// which the residual tolerance is measured: converged means `‖r‖_∞ ≤ residual_tol ·
    /// force_scale()`. Default `1.0`. For beam networks, e.g. `EI/L²` or `EA` times a strain
    /// scale; with rotations stored as `L·θ` (thesis eq. 3.3) all components share one unit. A
    /// non-positive or non-finite value is treated as `1.0`.
    fn force_scale(&self) -> f64 {
        1.0
    }

    /// A typical magnitude of the unknowns (units of `x`), against which the increment
    /// tolerance is measured: `‖Δx‖_∞ ≤ increment_tol · length_scale()`. Default `1.0`. A
    /// non-positive or non-finite value is treated as `1.0`.
    fn length_scale(&self) -> f64 {
        1.0
    }

    /// Retraction of a trial point (optional): given the current iterate `x0` and a trial point
    /// `x = x0 + Δ` on a straight line, moves `x` (only its unknowns with `free[i]`) onto a
    /// nearby point that the linearisation of `Δ` describes better, e.g. by applying the
    /// rotations `Δ` implies as rotations rather than as straight-line displacements. Returns
    /// whether it changed `x`. The solver still judges the retracted point by its energy, so a
    /// retraction only has to be cheap and sensible, not exact. Default: none (`false`).
    fn retract(&self, x0: &[f64], x: &mut [f64], free: &[bool]) -> bool {
        let _ = (x0, x, free);
        false
    }

    /// Marks in `mask` (length `n_dofs`, all false on entry) the *local* unknowns: those that only
    /// a few blocks share and that a solver may bring to equilibrium by small local solves with
    /// every other unknown held (nonlinear elimination; see [`Newton`]'s `relaxation` setting).
    /// For a beam network, the unknowns of the nodes inside segments. The solver forms the
    /// groups itself (connected components under "appear in a common block") and relaxes a group
    /// only by lowering `Π`, so any marking is safe; a good one makes groups small. Default: none.
    fn local_unknowns(&self, mask: &mut [bool]) {
        let _ = mask;
    }

    /// The round-off resolution scale of each unknown, in the units of that unknown, written
    /// into `scales` (length `n_dofs`): the magnitude of the quantities from which the blocks
    /// compute their deformations, so that `ε · scales[i]` is the smallest change of `x_i` that
    /// a block evaluation still resolves. The residual test never asks an unknown for less than
    /// `roundoff_factor · ε · scales[i] · |K_ii|` (see [`nonlinear`]).
    ///
    /// For beam elements a chord is computed as `d0 + (u_b − u_a)` from the reference chord
    /// `d0` of length `l0`, so a displacement is resolved to `ε · l0` of the *shortest element*
    /// it belongs to (not to `ε` times the box or the coordinates), and a rotation (radians) to
    /// `ε`. Default: `length_scale()` for every unknown.
    fn roundoff_scales(&self, scales: &mut [f64]) {
        let l = self.length_scale();
        let l = if l.is_finite() && l > 0.0 { l } else { 1.0 };
        scales.iter_mut().for_each(|s| *s = l);
    }
}

#[cfg(test)]
mod tests;
