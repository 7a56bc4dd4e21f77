//! Loading stages: which macroscopic DOF is driven to which target, and which is force-free
//! (thesis §4.2–4.3, §5.3, ch. 6).
//!
//! A simulation runs its stages in order; a stage is `steps` equal load steps. In each stage every
//! macroscopic DOF `U1`, `U2`, `U12` is either
//!
//! * **prescribed**: driven linearly, in the strain measure below, from its value at the stage
//!   start to a target, or held at its stage-start value when no target is given; or
//! * **force-free**: its conjugate force (`F1 = ly σ1`, `F2 = lx σ2`, `F12 = lx τ`, eq. 4.10b)
//!   is zero and it is solved for.
//!
//! Targets are given as strains, the quantities the curve reports:
//! `ε1 = ln(lx/lx0)`, `ε2 = ln(ly/ly0)` (the logarithmic strains of eq. 5.8) and the shear strain
//! `Γ = U12/ly`. At the stage start they are turned into displacement targets,
//! `U1 = lx0 (e^{ε1} − 1)`, `U2 = ly0 (e^{ε2} − 1)` and `U12 = Γ ly_end`, where `ly_end` is the
//! box height at the stage end when `U2` is prescribed, and the box height at the stage start when
//! `U2` is force-free; the displacements then go linearly from their stage-start values to these
//! targets over the stage's steps. So with a prescribed box height the reported `Γ = U12/ly` is
//! exactly the target at the stage end (and, at a fixed box, linear in the step); with a free one it
//! is the actual shear strain, which differs from the target as the box height changes.
//!
//! The four boundary-condition sets of thesis §4.3 are [`BcSet`].

use mikado_core::MacroDof;
use serde::{Deserialize, Serialize};

/// The four boundary-condition sets of §4.3 and the box axes are `mikado-rve`'s: the facade's
/// stages and rve's loadings share one type each (same names, same serde spelling in scenes:
/// `fixed`/`free`/`free-x`/`free-y`, `e1`/`e2`).
pub use mikado_rve::{Axis, BcSet};

/// How one macroscopic DOF is treated in a stage.
///
/// Both a target and `free = true` is an inconsistency that
/// `SimulationBuilder::build` reports; it is representable so that scene files
/// and hosts get a clear error instead of a silent choice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MacroSpec {
    /// Target strain at the stage end (`ε1`, `ε2` or `Γ`, see the module docs); `None` holds the
    /// DOF at its stage-start value (unless it is free).
    pub target: Option<f64>,
    /// Force-free: the conjugate force is zero and the DOF is solved for.
    pub free: bool,
}

/// One loading stage: `steps` equal load steps with a [`MacroSpec`] per macroscopic DOF.
///
/// Not `mikado_rve::Stage`: this stage gives strain targets (`ε1`, `ε2`, `Γ`, the curve's
/// quantities; the scene's `[[stages]]`), which become rve's displacement targets only at the
/// stage start, from the box there (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Name, reported in the curve's `stage` column and in failures.
    pub name: String,
    /// Number of load steps (≥ 1).
    pub steps: usize,
    /// Treatment of `[U1, U2, U12]`, in [`MacroDof::index`] order.
    pub macro_dofs: [MacroSpec; 3],
}

impl Stage {
    /// A stage named `name` of `steps` steps that holds all three macroscopic DOFs.
    pub fn hold(name: impl Into<String>, steps: usize) -> Self {
        Stage {
            name: name.into(),
            steps,
            macro_dofs: [MacroSpec::default(); 3],
        }
    }

    /// Simple shear to `Γ = gamma_max` in `steps` steps in a fixed box (`U1`, `U2` held);
    /// combine with [`Stage::bc`] for the other sets of §4.3.
    pub fn simple_shear(gamma_max: f64, steps: usize) -> Self {
        Stage::hold("shear", steps).target(MacroDof::U12, gamma_max)
    }

    /// Tension (`strain > 0`) or compression (`strain < 0`) to the logarithmic strain `strain`
    /// along `axis` in `steps` steps, with the other box size force-free and `U12` held, as in
    /// thesis §5.3.
    pub fn uniaxial(axis: Axis, strain: f64, steps: usize) -> Self {
        let name = if strain >= 0.0 {
            "tension"
        } else {
            "compression"
        };
        let (driven, other) = match axis {
            Axis::E1 => (MacroDof::U1, MacroDof::U2),
            Axis::E2 => (MacroDof::U2, MacroDof::U1),
        };
        Stage::hold(name, steps).target(driven, strain).free(other)
    }

    /// Renames the stage.
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// Sets the target strain of `dof` (`ε1`, `ε2` or `Γ`).
    ///
    /// `U12` is prescribed along `Γ · ly` with `ly` the box height at the stage start. When `ly`
    /// is not prescribed in the stage (U2 free, or eliminated by incompressibility) the box
    /// height changes on the way, so the stage also ends as soon as `Γ = U12/ly` itself reaches
    /// the target, possibly before its last scheduled step (a contracting box would otherwise
    /// overshoot: without a liquid at ρ̄ = 13 `U12 = 0.8 ly0` is `Γ ≈ 1.4`). A box that grows
    /// ends the stage at the schedule's end with `Γ` slightly below the target.
    pub fn target(mut self, dof: MacroDof, strain: f64) -> Self {
        self.macro_dofs[dof.index()].target = Some(strain);
        self
    }

    /// Makes `dof` force-free.
    pub fn free(mut self, dof: MacroDof) -> Self {
        self.macro_dofs[dof.index()].free = true;
        self
    }

    /// Applies one of the four boundary-condition sets of §4.3 to `U1`, `U2` (their targets are
    /// kept; a target on a DOF the set frees is reported by `build`).
    pub fn bc(mut self, set: BcSet) -> Self {
        let [f1, f2] = set.free();
        self.macro_dofs[0].free = f1;
        self.macro_dofs[1].free = f2;
        self
    }

    /// The spec of one macroscopic DOF.
    pub fn spec(&self, dof: MacroDof) -> MacroSpec {
        self.macro_dofs[dof.index()]
    }

    /// The §4.3 set that `U1`, `U2` follow in this stage.
    pub fn bc_set(&self) -> BcSet {
        match (self.macro_dofs[0].free, self.macro_dofs[1].free) {
            (false, false) => BcSet::Fixed,
            (true, true) => BcSet::Free,
            (true, false) => BcSet::FreeX,
            (false, true) => BcSet::FreeY,
        }
    }
}
