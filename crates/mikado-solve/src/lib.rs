//! Fixed-pattern sparse assembly, linear solvers, nonlinear solvers and load stepping.
//!
//! (Being written: see issue 3.) This crate knows nothing about networks: it solves any
//! [`Problem`] that exposes its energy, gradient and Hessian as a sum of small dense blocks over
//! a fixed set of unknowns. The [`Problem`] trait below is the fixed contract with `mikado-rve`
//! and the facade.
#![warn(missing_docs)]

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
    /// be evaluated in parallel.
    fn eval_block(
        &self,
        b: usize,
        x: &[f64],
        grad: Option<&mut [f64]>,
        hess: Option<&mut [f64]>,
    ) -> f64;
}
