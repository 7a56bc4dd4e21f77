//! DOF maps from a meshed network to equations: the unit cell (thesis §3.1) and the fully
//! periodic RVE with macroscopic DOFs `Q = [U1, U2, U12]` (ch. 4), and the stress from their
//! conjugate forces (eq. 4.10). (Being written: see issue 4.)
#![warn(missing_docs)]

pub mod hooks;

pub use hooks::{MacroConstraint, MacroEval, MacroMapValue, MacroState, MacroTerm};

/// Which macroscopic DOFs are solver unknowns ("model only what a scene needs").
///
/// A macro DOF is an unknown only if some loading stage prescribes it to a non-zero value or
/// leaves it free; a macro DOF held at zero throughout is not an unknown at all.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MacroSet {
    /// `U1` (box extension along e1) is an unknown.
    pub u1: bool,
    /// `U2` (box extension along e2) is an unknown.
    pub u2: bool,
    /// `U12` (shear displacement of the top edge) is an unknown.
    pub u12: bool,
}
