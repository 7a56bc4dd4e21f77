//! Adapters from `mikado-liquid`'s liquid cell to `mikado-rve`'s macro hooks (thesis ch. 5).
//!
//! * [`PenaltyTerm`]: the bulk-modulus liquid (eq. 5.1–5.5) as a [`MacroTerm`] on `[U1, U2]`.
//! * [`AreaTie`]: exact incompressibility `lx ly = lx0 ly0` as a [`MacroConstraint`] that
//!   eliminates one box DOF.
//!
//! Both are thin newtypes so that the facade does not depend on which crate implements the
//! hooks.

use mikado_core::MacroDof;
use mikado_liquid::{AreaConstraint, PenaltyLiquid};
use mikado_rve::{MacroConstraint, MacroEval, MacroMapValue, MacroState, MacroTerm};

/// The penalty liquid as an energy on the macroscopic DOFs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PenaltyTerm(pub PenaltyLiquid);

impl MacroTerm for PenaltyTerm {
    /// A state with a collapsed box (`lx ≤ 0` or `ly ≤ 0`) has infinite energy, so that a line
    /// search backs off from it.
    fn eval(&self, state: &MacroState) -> MacroEval {
        match self.0.eval(state.q) {
            Ok(e) => MacroEval {
                energy: e.energy,
                grad: e.gradient,
                hess: e.hessian,
            },
            Err(_) => MacroEval {
                energy: f64::INFINITY,
                ..MacroEval::default()
            },
        }
    }

    fn energy(&self, state: &MacroState) -> f64 {
        self.0.energy(state.q)
    }

    fn name(&self) -> &str {
        "liquid (penalty)"
    }
}

/// Exact incompressibility as a macro constraint `Q_dep = g(Q_ind)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaTie(pub AreaConstraint);

impl MacroConstraint for AreaTie {
    fn dependent(&self) -> MacroDof {
        self.0.dependent()
    }

    fn independent(&self) -> MacroDof {
        self.0.independent()
    }

    /// Non-finite outside the range that keeps the box positive (the solver then rejects the
    /// trial state).
    fn map(&self, q_ind: f64) -> MacroMapValue {
        match self.0.derivatives(q_ind) {
            Ok([value, d1, d2]) => MacroMapValue { value, d1, d2 },
            Err(_) => MacroMapValue {
                value: f64::INFINITY,
                d1: f64::INFINITY,
                d2: f64::INFINITY,
            },
        }
    }

    fn name(&self) -> &str {
        "liquid (incompressible)"
    }
}
