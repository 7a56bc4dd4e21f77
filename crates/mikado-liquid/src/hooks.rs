//! The liquid plugged into `mikado-rve`: [`PenaltyLiquid`] as a [`MacroTerm`] and
//! [`AreaConstraint`] as a [`MacroConstraint`].
//!
//! Both use the reference box the problem passes in ([`MacroState::reference_box`]) rather than
//! their own copy, so a problem can never see two different boxes; the facade builds both from
//! the same mesh.
//!
//! # Wiring a liquid into a simulation (what the facade does)
//! * **Penalty**: `NetworkProblem::builder(..).macros(loading.macro_set())` plus
//!   `.macro_term(liquid.macro_term())`. The problem then reports the total stress
//!   (`stress()`: network + liquid, since the liquid's gradient is part of the conjugate
//!   forces), the network part (`network_stress()`), and `energies().macro_term` is
//!   `energy_liquid`. [`PenaltyLiquid::stress`] gives the liquid part alone.
//! * **Incompressible**: [`prepare_loading`] picks the eliminated DOF for the whole loading,
//!   frees it in every stage and fixes the macro set; build with `.macros(out.macros)` and
//!   `.macro_constraint(c.boxed())`. The problem's `stress()` is then the network's only (the
//!   constraint has no energy); the total is `incompressible_stress(..).add_to(network)`, with
//!   the pressure recovered as the multiplier ([`incompressible_stress`]). `energy_liquid` is 0.

use crate::incompressible::{incompressible_pressure, plan_stages, AreaConstraint, AxisBc};
use crate::penalty::PenaltyLiquid;
use crate::spec::Liquid;
use crate::{LiquidError, LiquidStress, ReferenceBox};
use mikado_core::MacroDof;
use mikado_rve::{
    Loading, MacroConstraint, MacroEval, MacroMapValue, MacroSet, MacroState, MacroTarget,
    MacroTerm, NetworkProblem,
};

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

/// A loading made ready for exact incompressibility ([`prepare_loading`]).
#[derive(Clone, Debug, PartialEq)]
pub struct IncompressibleLoading {
    /// The loading with the dependent DOF's target set to `Free` in every stage (it follows the
    /// independent one; `mikado-rve` rejects a prescription on it).
    pub loading: Loading,
    /// The macro unknowns: the loading's own set, without the dependent DOF and with the
    /// independent one (an unknown even when it is only held, as the constraint map requires).
    pub macros: MacroSet,
    /// The constraint map, `None` when both box DOFs are prescribed or held in every stage.
    pub constraint: Option<AreaConstraint>,
    /// Each stage's `(U1, U2)` boundary conditions as given (before the dependent DOF was
    /// freed), for [`incompressible_stress`].
    pub axis_bcs: Vec<(AxisBc, AxisBc)>,
}

fn axis_bc(t: MacroTarget) -> AxisBc {
    match t {
        MacroTarget::Prescribed(v) => AxisBc::Prescribed(v),
        MacroTarget::Hold => AxisBc::Hold,
        MacroTarget::Free => AxisBc::Force(0.0),
    }
}

/// Plans exact incompressibility for a `mikado-rve` loading ([`plan_stages`] on its stages'
/// `U1`, `U2` targets, `Free` meaning force-free) and rewrites the loading and macro set to
/// match. Build the problem with `.macros(out.macros)` and, if there is one,
/// `.macro_constraint(out.constraint.boxed())`, and run `out.loading`.
pub fn prepare_loading(
    loading: &Loading,
    reference: ReferenceBox,
) -> Result<IncompressibleLoading, LiquidError> {
    let axis_bcs: Vec<(AxisBc, AxisBc)> = loading
        .stages
        .iter()
        .map(|s| {
            (
                axis_bc(s.target(MacroDof::U1)),
                axis_bc(s.target(MacroDof::U2)),
            )
        })
        .collect();
    let constraint = plan_stages(&axis_bcs, reference)?.constraint();
    let mut out = loading.clone();
    let mut macros = loading.macro_set();
    if let Some(c) = constraint {
        for s in &mut out.stages {
            s.targets[c.dependent().index()] = MacroTarget::Free;
        }
        macros.set(c.dependent(), false);
        macros.set(c.independent(), true);
    }
    Ok(IncompressibleLoading {
        loading: out,
        macros,
        constraint,
        axis_bcs,
    })
}

/// The incompressible liquid's pressure and stress contribution at a converged state `x` of
/// `problem` ([`incompressible_pressure`] with the network's conjugate forces
/// `NetworkProblem::network_conjugate_forces`), for a stage with box boundary conditions
/// `bcs = (U1, U2)` (from [`IncompressibleLoading::axis_bcs`]). Add it to the network stress
/// with [`LiquidStress::add_to`] for the reported total.
pub fn incompressible_stress(
    problem: &NetworkProblem,
    x: &[f64],
    bcs: (AxisBc, AxisBc),
) -> Result<LiquidStress, LiquidError> {
    let [lx0, ly0] = problem.dof_map().reference_box();
    let reference = ReferenceBox::new(lx0, ly0)?;
    let q = problem.macro_values(x)?;
    let f = problem.network_conjugate_forces(x)?;
    incompressible_pressure(q, reference, [f[0], f[1]], bcs.0, bcs.1)
}
