//! The liquid plugged into `mikado-rve`: [`PenaltyLiquid`] as a [`MacroTerm`] and
//! [`AreaConstraint`] as a [`MacroConstraint`].
//!
//! Both use the reference box the problem passes in ([`MacroState::reference_box`]) rather than
//! their own copy, so a problem can never see two different boxes; the facade builds both from
//! the same mesh.

use crate::incompressible::AreaConstraint;
use crate::penalty::PenaltyLiquid;
use crate::spec::Liquid;
use crate::ReferenceBox;
use mikado_core::MacroDof;
use mikado_rve::{MacroConstraint, MacroEval, MacroMapValue, MacroState, MacroTerm};

impl PenaltyLiquid {
    /// The same liquid (same `k` and `f0`) on the problem's reference box.
    fn on(&self, state: &MacroState) -> Option<PenaltyLiquid> {
        let [lx0, ly0] = state.reference_box;
        let r = ReferenceBox::new(lx0, ly0).ok()?;
        PenaltyLiquid::new(self.bulk_modulus(), self.area_fraction(), r).ok()
    }
}

impl MacroTerm for PenaltyLiquid {
    /// Energy, gradient and Hessian on `[U1, U2, U12]` ([`PenaltyLiquid::eval`]). For a collapsed
    /// or inverted box (`lx ≤ 0` or `ly ≤ 0`, outside the hook's domain) the energy is `+∞`
    /// (the barrier's limit) and the derivatives are 0, so a line search backtracks.
    fn eval(&self, state: &MacroState) -> MacroEval {
        match self.on(state).map(|l| l.eval(state.q)) {
            Some(Ok(e)) => e,
            _ => MacroEval {
                energy: f64::INFINITY,
                ..MacroEval::default()
            },
        }
    }

    fn energy(&self, state: &MacroState) -> f64 {
        match self.on(state) {
            Some(l) => l.energy(state.q),
            None => f64::INFINITY,
        }
    }

    fn name(&self) -> &str {
        "liquid (penalty)"
    }
}

impl MacroConstraint for AreaConstraint {
    fn dependent(&self) -> MacroDof {
        AreaConstraint::dependent(self)
    }

    fn independent(&self) -> MacroDof {
        AreaConstraint::independent(self)
    }

    /// `g`, `g'`, `g''` ([`AreaConstraint::derivatives`]). Outside the domain (`l0 + q_ind ≤ 0`,
    /// a collapsed box, or a non-finite `q_ind`) all three are `+∞`, so every energy that uses
    /// them is non-finite and the step is rejected, never silently accepted.
    fn map(&self, q_ind: f64) -> MacroMapValue {
        match self.derivatives(q_ind) {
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

impl Liquid {
    /// The energy term to add to the network problem (`mikado-rve`'s
    /// `NetworkProblemBuilder::macro_term`): the penalty liquid, `None` otherwise.
    pub fn macro_term(&self) -> Option<Box<dyn MacroTerm>> {
        match self {
            Liquid::Penalty(p) => Some(Box::new(*p)),
            _ => None,
        }
    }
}

impl AreaConstraint {
    /// This constraint boxed for `mikado-rve`'s `NetworkProblemBuilder::macro_constraint`.
    pub fn boxed(self) -> Box<dyn MacroConstraint> {
        Box::new(self)
    }
}
