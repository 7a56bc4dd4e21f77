//! Loadings as stages: per stage and per macro DOF, a prescribed target (reached linearly over
//! the stage's steps from the value at the stage start) or free (conjugate force zero).
//!
//! A [`Loading`] tells which macro DOFs are ever unknowns ([`Loading::macro_set`]: "model only
//! what a scene needs") and turns each stage into a `mikado_solve` load path
//! ([`Loading::load_path`]) with load parameter `t ∈ [0, 1]` over the stage.
//!
//! Constructors: [`Loading::simple_shear`] with the four boundary-condition sets of thesis §4.3
//! ([`BcSet`]), [`Loading::uniaxial`] (tension or compression along e1 or e2),
//! [`Loading::pre_strain_then_shear`]. Log-strain targets follow eq. 5.8:
//! `ε = ln(l/l0)`, so `ε2 = −0.1` means `U2 = ly0 (e^{−0.1} − 1)`.

use crate::dofmap::{DofMap, MacroSlot};
use crate::error::RveError;
use crate::MacroSet;
use mikado_core::MacroDof;
use mikado_solve::{LinearLoadPath, Schedule};

/// What a stage does with one macro DOF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MacroTarget {
    /// Prescribed: goes linearly from its value at the stage start to this value (length
    /// units) over the stage.
    Prescribed(f64),
    /// Prescribed at its value at the stage start throughout the stage.
    Hold,
    /// Force-free: its conjugate force is zero and it is solved for.
    Free,
}

/// One loading stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// A label for reports (e.g. `"shear"`).
    pub label: String,
    /// Number of load steps (≥ 1).
    pub steps: usize,
    /// Targets for `[U1, U2, U12]`.
    pub targets: [MacroTarget; 3],
}

impl Stage {
    /// A stage with `steps` steps and the given targets.
    pub fn new(label: impl Into<String>, steps: usize, targets: [MacroTarget; 3]) -> Stage {
        Stage {
            label: label.into(),
            steps,
            targets,
        }
    }

    /// The target of one macro DOF.
    pub fn target(&self, q: MacroDof) -> MacroTarget {
        self.targets[q.index()]
    }
}

/// The four boundary-condition sets on `U1`, `U2` of thesis §4.3 (for shear, and for the
/// facade's stages). Serialised kebab-case (`fixed`, `free`, `free-x`, `free-y`), the names of
/// scene files and the command line.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum BcSet {
    /// `U1`, `U2` prescribed (held unless a stage gives a target): a fixed box, `U1 = U2 = 0`
    /// (eq. 4.11).
    #[default]
    Fixed,
    /// `F1 = F2 = 0`: both box sizes force-free.
    Free,
    /// `F1 = 0` with `U2` prescribed: free along e1.
    FreeX,
    /// `U1` prescribed with `F2 = 0`: free along e2.
    FreeY,
}

/// The former name of [`BcSet`] in this crate.
pub type ShearBc = BcSet;

impl BcSet {
    /// All four sets.
    pub const ALL: [BcSet; 4] = [BcSet::Fixed, BcSet::Free, BcSet::FreeX, BcSet::FreeY];

    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BcSet::Fixed => "fixed",
            BcSet::Free => "free",
            BcSet::FreeX => "free-x",
            BcSet::FreeY => "free-y",
        }
    }

    /// Whether `U1` and `U2` are force-free under this set.
    pub fn free(self) -> [bool; 2] {
        match self {
            BcSet::Fixed => [false, false],
            BcSet::Free => [true, true],
            BcSet::FreeX => [true, false],
            BcSet::FreeY => [false, true],
        }
    }

    /// Targets for `[U1, U2]` during shear: held (at their stage-start value) or free.
    fn lateral(self) -> [MacroTarget; 2] {
        self.free().map(|f| {
            if f {
                MacroTarget::Free
            } else {
                MacroTarget::Hold
            }
        })
    }
}

impl std::str::FromStr for BcSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        BcSet::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("bc `{s}` is not one of: fixed, free, free-x, free-y"))
    }
}

/// A box direction, for tension and compression. Serialised lowercase (`e1`, `e2`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Along e1 (drives `U1`).
    E1,
    /// Along e2 (drives `U2`).
    E2,
}

/// The lateral macro DOF during uniaxial loading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lateral {
    /// Held (not an unknown unless another stage needs it).
    Fixed,
    /// Force-free (thesis §5.3 uses `F1 = 0` for loading along e2).
    Free,
}

/// A sequence of loading stages.
#[derive(Clone, Debug, PartialEq)]
pub struct Loading {
    /// The stages, run in order.
    pub stages: Vec<Stage>,
}

fn check_finite(field: &'static str, v: f64) -> Result<(), RveError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(RveError::InvalidOption {
            field,
            value: v,
            allowed: "finite",
        })
    }
}

fn check_steps(steps: usize) -> Result<(), RveError> {
    if steps == 0 {
        Err(RveError::InvalidOption {
            field: "steps",
            value: 0.0,
            allowed: "at least 1",
        })
    } else {
        Ok(())
    }
}

fn log_strain_to_u(l0: f64, eps: f64) -> f64 {
    l0 * eps.exp_m1()
}

impl Loading {
    /// A validated loading: at least one stage, every stage with ≥ 1 step and finite targets.
    pub fn new(stages: Vec<Stage>) -> Result<Loading, RveError> {
        let l = Loading { stages };
        l.validate()?;
        Ok(l)
    }

    /// Checks the stages.
    pub fn validate(&self) -> Result<(), RveError> {
        if self.stages.is_empty() {
            return Err(RveError::InvalidStage {
                stage: 0,
                reason: "a loading needs at least one stage".into(),
            });
        }
        for (i, s) in self.stages.iter().enumerate() {
            if s.steps == 0 {
                return Err(RveError::InvalidStage {
                    stage: i,
                    reason: format!("stage '{}': steps = 0, must be at least 1", s.label),
                });
            }
            for q in MacroDof::ALL {
                if let MacroTarget::Prescribed(v) = s.target(q) {
                    if !v.is_finite() {
                        return Err(RveError::InvalidStage {
                            stage: i,
                            reason: format!("stage '{}': target {q} = {v} must be finite", s.label),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Simple shear: `U12` from its start value to `ly0 · gamma_max` in `steps` steps, with the
    /// lateral DOFs as in `bc` (thesis §4.2–4.3). `Γ = U12/ly` equals `gamma_max` at the end
    /// exactly when `U2` is held at 0.
    pub fn simple_shear(
        reference_box: [f64; 2],
        gamma_max: f64,
        steps: usize,
        bc: BcSet,
    ) -> Result<Loading, RveError> {
        check_finite("gamma_max", gamma_max)?;
        check_steps(steps)?;
        let [u1, u2] = bc.lateral();
        Loading::new(vec![Stage::new(
            "shear",
            steps,
            [
                u1,
                u2,
                MacroTarget::Prescribed(reference_box[1] * gamma_max),
            ],
        )])
    }

    /// Tension (`log_strain > 0`) or compression along `axis` to the logarithmic strain
    /// `log_strain` (eq. 5.8: `U = l0 (e^ε − 1)`), `U12` held at 0, the other box direction
    /// held or free.
    pub fn uniaxial(
        reference_box: [f64; 2],
        axis: Axis,
        log_strain: f64,
        steps: usize,
        lateral: Lateral,
    ) -> Result<Loading, RveError> {
        Loading::new(vec![uniaxial_stage(
            reference_box,
            axis,
            log_strain,
            steps,
            lateral,
        )?])
    }

    /// A pre-strain (uniaxial along `axis` to `log_strain`, the other direction as `lateral`),
    /// then simple shear to `Γ = gamma_max` with the box as in `bc` (two stages). The shear
    /// target is `U12 = ly_p · gamma_max` with `ly_p` the box height after the pre-strain if it
    /// is prescribed (`axis = E2`), else `ly0`.
    pub fn pre_strain_then_shear(
        reference_box: [f64; 2],
        axis: Axis,
        log_strain: f64,
        prestrain_steps: usize,
        lateral: Lateral,
        gamma_max: f64,
        shear_steps: usize,
        bc: BcSet,
    ) -> Result<Loading, RveError> {
        let first = uniaxial_stage(reference_box, axis, log_strain, prestrain_steps, lateral)?;
        check_finite("gamma_max", gamma_max)?;
        check_steps(shear_steps)?;
        let ly = match axis {
            Axis::E2 => reference_box[1] * log_strain.exp(),
            Axis::E1 => reference_box[1],
        };
        let [u1, u2] = bc.lateral();
        Loading::new(vec![
            first,
            Stage::new(
                "shear",
                shear_steps,
                [u1, u2, MacroTarget::Prescribed(ly * gamma_max)],
            ),
        ])
    }

    /// The macro DOFs that must be unknowns: those that some stage leaves free or prescribes
    /// to a non-zero value. A DOF held at zero throughout is left out.
    pub fn macro_set(&self) -> MacroSet {
        let mut set = MacroSet::default();
        for s in &self.stages {
            for q in MacroDof::ALL {
                match s.target(q) {
                    MacroTarget::Free => set.set(q, true),
                    MacroTarget::Prescribed(v) if v != 0.0 => set.set(q, true),
                    _ => {}
                }
            }
        }
        set
    }

    /// The load path of stage `stage` for the solver: every prescribed (or held) macro DOF that
    /// is an unknown goes linearly from `start[q]` (its value at the stage start, `[U1, U2,
    /// U12]`) at `t = 0` to its target at `t = 1`; free ones are not prescribed. With it, the
    /// schedule `Schedule::linear(0, 1, steps)`.
    ///
    /// Errors: a non-zero target or a `Free` on a DOF that is not modelled; a prescribed target
    /// on the dependent DOF of a constraint (it follows its independent DOF; give it `Free`).
    pub fn load_path(
        &self,
        stage: usize,
        map: &DofMap,
        start: [f64; 3],
    ) -> Result<(LinearLoadPath, Schedule), RveError> {
        let s = self
            .stages
            .get(stage)
            .ok_or_else(|| RveError::InvalidStage {
                stage,
                reason: format!("there are only {} stages", self.stages.len()),
            })?;
        let bad = |reason: String| RveError::InvalidStage { stage, reason };
        let (mut dofs, mut a0, mut a1) = (Vec::new(), Vec::new(), Vec::new());
        for q in MacroDof::ALL {
            let target = s.target(q);
            let v0 = start[q.index()];
            match (map.macro_slot(q), target) {
                (MacroSlot::Unknown(i), MacroTarget::Prescribed(v)) => {
                    dofs.push(i);
                    a0.push(v0);
                    a1.push(v);
                }
                (MacroSlot::Unknown(i), MacroTarget::Hold) => {
                    dofs.push(i);
                    a0.push(v0);
                    a1.push(v0);
                }
                (MacroSlot::Unknown(_), MacroTarget::Free) => {}
                (MacroSlot::Zero, MacroTarget::Prescribed(v)) if v != 0.0 => {
                    return Err(bad(format!(
                        "stage '{}': {q} is prescribed to {v} but is not modelled (held at 0); \
                         build the problem with Loading::macro_set()",
                        s.label
                    )))
                }
                (MacroSlot::Zero, MacroTarget::Free) => {
                    return Err(bad(format!(
                        "stage '{}': {q} is free but is not modelled (held at 0); build the \
                         problem with Loading::macro_set()",
                        s.label
                    )))
                }
                (MacroSlot::Zero, _) => {}
                (MacroSlot::Dependent, MacroTarget::Free) => {}
                (MacroSlot::Dependent, _) => {
                    return Err(bad(format!(
                        "stage '{}': {q} follows a macro constraint and cannot be prescribed; \
                         give it MacroTarget::Free",
                        s.label
                    )))
                }
            }
        }
        if a0.iter().any(|v| !v.is_finite()) {
            return Err(bad("stage start values must be finite".into()));
        }
        let path = LinearLoadPath::new(map.n_unknowns(), dofs, a0, a1)
            .map_err(|e| bad(format!("load path: {e}")))?;
        let schedule =
            Schedule::linear(0.0, 1.0, s.steps).map_err(|e| bad(format!("schedule: {e}")))?;
        Ok((path, schedule))
    }
}

fn uniaxial_stage(
    reference_box: [f64; 2],
    axis: Axis,
    log_strain: f64,
    steps: usize,
    lateral: Lateral,
) -> Result<Stage, RveError> {
    check_finite("log_strain", log_strain)?;
    check_steps(steps)?;
    let lat = match lateral {
        Lateral::Fixed => MacroTarget::Hold,
        Lateral::Free => MacroTarget::Free,
    };
    let (label, targets) = match axis {
        Axis::E1 => (
            if log_strain >= 0.0 {
                "tension-x"
            } else {
                "compression-x"
            },
            [
                MacroTarget::Prescribed(log_strain_to_u(reference_box[0], log_strain)),
                lat,
                MacroTarget::Hold,
            ],
        ),
        Axis::E2 => (
            if log_strain >= 0.0 {
                "tension-y"
            } else {
                "compression-y"
            },
            [
                lat,
                MacroTarget::Prescribed(log_strain_to_u(reference_box[1], log_strain)),
                MacroTarget::Hold,
            ],
        ),
    };
    Ok(Stage::new(label, steps, targets))
}
