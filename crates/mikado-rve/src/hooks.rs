//! Hooks through which other crates (notably `mikado-liquid`) act on the macroscopic DOFs.
//!
//! * [`MacroTerm`]: an extra energy `E_Q(U1, U2, U12; lx0, ly0)` on the macroscopic state, with
//!   its gradient and Hessian. The [`NetworkProblem`](crate::NetworkProblem) adds it as one more
//!   block over the macro unknowns (the liquid cell's bulk term, thesis eq. 5.1–5.5, is one).
//! * [`MacroConstraint`]: one macro DOF as a nonlinear function of another,
//!   `Q_dep = g(Q_ind)` (exact incompressibility, `U2 = lx0 ly0/(lx0 + U1) − ly0`). The dependent
//!   DOF is then not an unknown at all; every block that touches it gets the chain rule
//!
//!   ```text
//!   grad_i += g'·grad_d
//!   hess_ii += g'²·H_dd + 2 g'·H_id + g''·grad_d
//!   hess_ij += g'·H_dj          (j ≠ i, and symmetrically hess_ji)
//!   ```
//!
//!   where `i` is the independent DOF's position in the block and `d` the dependent DOF.
//!
//! Both traits are object safe and `Send + Sync`, so a problem holding them can be evaluated in
//! parallel and moved between threads.

use mikado_core::MacroDof;

/// The macroscopic state seen by a [`MacroTerm`]: `Q = [U1, U2, U12]` and the reference box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacroState {
    /// `[U1, U2, U12]` (length units). A macro DOF that is not modelled is 0 here; a dependent
    /// DOF of a [`MacroConstraint`] holds `g(Q_ind)`.
    pub q: [f64; 3],
    /// Reference box `[lx0, ly0]`.
    pub reference_box: [f64; 2],
}

impl MacroState {
    /// Current box width `lx = lx0 + U1` (eq. 4.3).
    pub fn lx(&self) -> f64 {
        self.reference_box[0] + self.q[0]
    }

    /// Current box height `ly = ly0 + U2` (eq. 4.3).
    pub fn ly(&self) -> f64 {
        self.reference_box[1] + self.q[1]
    }

    /// The value of one macro DOF.
    pub fn get(&self, dof: MacroDof) -> f64 {
        self.q[dof.index()]
    }
}

/// Energy, gradient and Hessian of a [`MacroTerm`] with respect to `Q = [U1, U2, U12]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MacroEval {
    /// Energy (energy units of the network, i.e. force × length).
    pub energy: f64,
    /// `∂E/∂Q`, indexed by [`MacroDof::index`].
    pub grad: [f64; 3],
    /// `∂²E/∂Q²`, symmetric, `hess[i][j]` with `i, j` = [`MacroDof::index`].
    pub hess: [[f64; 3]; 3],
}

/// An extra energy on the macroscopic state (e.g. the liquid cell, thesis ch. 5).
///
/// It is added to the network energy as one block over the macro unknowns. Components of the
/// gradient and Hessian for macro DOFs that are not unknowns (held at zero throughout, see
/// [`MacroSet`](crate::MacroSet)) are ignored; for a dependent DOF of a [`MacroConstraint`] the
/// chain rule is applied. Its gradient enters the conjugate forces
/// ([`NetworkProblem::conjugate_forces`](crate::NetworkProblem::conjugate_forces)), hence the
/// reported total stress.
pub trait MacroTerm: Send + Sync {
    /// Energy, gradient and Hessian at `state`. Must be pure and finite for any state with
    /// `lx, ly > 0`.
    fn eval(&self, state: &MacroState) -> MacroEval;

    /// Energy only (for line searches). Defaults to `eval(state).energy`.
    fn energy(&self, state: &MacroState) -> f64 {
        self.eval(state).energy
    }

    /// A short name for reports (e.g. `"liquid"`).
    fn name(&self) -> &str {
        "macro term"
    }
}

/// `g(Q_ind)` and its first two derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacroMapValue {
    /// `g(Q_ind)`: the value of the dependent DOF.
    pub value: f64,
    /// `g'(Q_ind)`.
    pub d1: f64,
    /// `g''(Q_ind)`.
    pub d2: f64,
}

/// A macro DOF that is a nonlinear function of another: `Q_dep = g(Q_ind)`.
///
/// The dependent DOF is not a solver unknown; its value follows from the independent one, which
/// must be an unknown (listed in the [`MacroSet`](crate::MacroSet)). The dependent DOF must not
/// be listed. Example (exact incompressibility, thesis ch. 5): `dependent = U2`,
/// `independent = U1`, `g(U1) = lx0 ly0/(lx0 + U1) − ly0`.
pub trait MacroConstraint: Send + Sync {
    /// The DOF that is eliminated.
    fn dependent(&self) -> MacroDof;

    /// The DOF it depends on.
    fn independent(&self) -> MacroDof;

    /// `g`, `g'`, `g''` at the independent DOF's value `q_ind`. Must be pure and finite in the
    /// range of `q_ind` that keeps the box positive.
    fn map(&self, q_ind: f64) -> MacroMapValue;

    /// A short name for reports (e.g. `"incompressible"`).
    fn name(&self) -> &str {
        "macro constraint"
    }
}
