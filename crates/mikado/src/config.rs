//! The validated configuration of a simulation, and the errors of
//! `SimulationBuilder::build`.

use crate::options::{
    CrosslinkKind, Liquid, Material, MeshOptions, Model, SolverKind, SolverOptions,
};
use crate::stage::Stage;
use mikado_core::MacroDof;
use serde::{Deserialize, Serialize};

/// Everything a simulation needs besides its network. Built by the builder or from a
/// [`Scene`](crate::scene::Scene); checked by [`Config::validate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Boundary model. Default RVE.
    pub model: Model,
    /// Crosslink kind. Default rigid.
    pub crosslinks: CrosslinkKind,
    /// Filament material. Default `EA = 1`, `l_b = 1e-3`.
    pub material: Material,
    /// Meshing. Default: elements no longer than 0.1 L
    /// ([`DEFAULT_MAX_ELEMENT_FRACTION`](crate::DEFAULT_MAX_ELEMENT_FRACTION)), subdivision
    /// never below l_b (README "Accuracy of the mesh", [`MeshOptions`]).
    pub mesh: MeshOptions,
    /// Loading stages, run in order. Default none (a build without stages is an error).
    pub stages: Vec<Stage>,
    /// Liquid cell. Default none.
    pub liquid: Liquid,
    /// Solver choice and tolerances.
    pub solver: SolverOptions,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            model: Model::Rve,
            crosslinks: CrosslinkKind::Rigid,
            material: Material::default(),
            mesh: MeshOptions::default(),
            stages: Vec::new(),
            liquid: Liquid::None,
            solver: SolverOptions::default(),
        }
    }
}

/// An inconsistent or out-of-range option, found by
/// `SimulationBuilder::build`. Every variant names the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// A stiffness is zero, negative or not finite.
    #[error("material.{field} = {value:?} is not allowed: it must be finite and > 0")]
    Stiffness {
        /// `ea`, `ei` or `bending_length`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A mesh option is out of range.
    #[error("mesh.{field} = {value:?} is not allowed: {allowed}")]
    Mesh {
        /// `elements_per_segment`, `max_element_length`, `max_element_fraction` or
        /// `min_element_bending_lengths`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        allowed: &'static str,
    },
    /// No stage was given.
    #[error("stages: at least one loading stage is required")]
    NoStages,
    /// A stage has zero steps.
    #[error("stage {stage} (`{name}`): steps = 0 is not allowed: at least 1")]
    ZeroSteps {
        /// Stage index (from 0).
        stage: usize,
        /// Stage name.
        name: String,
    },
    /// A target strain is NaN or infinite.
    #[error("stage {stage} (`{name}`): the target of {dof} is {value:?}: it must be finite")]
    NonFiniteTarget {
        /// Stage index.
        stage: usize,
        /// Stage name.
        name: String,
        /// The macroscopic DOF.
        dof: MacroDof,
        /// The value given.
        value: f64,
    },
    /// A target strain would collapse the box (`ε ≤ −20`, i.e. a box size below `e^−20 l0`) or
    /// is absurdly large (`|s| > 100`).
    #[error("stage {stage} (`{name}`): the target of {dof} is {value:?}: allowed {allowed}")]
    TargetOutOfRange {
        /// Stage index.
        stage: usize,
        /// Stage name.
        name: String,
        /// The macroscopic DOF.
        dof: MacroDof,
        /// The value given.
        value: f64,
        /// The allowed range.
        allowed: &'static str,
    },
    /// A macroscopic DOF is both given a target and force-free in one stage.
    #[error(
        "stage {stage} (`{name}`): {dof} is both prescribed (a target is given) and force-free"
    )]
    PrescribedAndFree {
        /// Stage index.
        stage: usize,
        /// Stage name.
        name: String,
        /// The macroscopic DOF.
        dof: MacroDof,
    },
    /// The unit cell has no force-free macroscopic DOF: its top plate is driven (eq. 3.5) and its
    /// box is fixed.
    #[error("stage {stage} (`{name}`): {dof} is force-free, but the unit-cell model only has a prescribed U12 (use model = rve)")]
    UnitCellFreeDof {
        /// Stage index.
        stage: usize,
        /// Stage name.
        name: String,
        /// The macroscopic DOF.
        dof: MacroDof,
    },
    /// The unit cell only shears: a target on `U1` or `U2` (tension, compression) needs the RVE.
    #[error("stage {stage} (`{name}`): a target on {dof} (tension/compression) needs model = rve: the unit cell only shears")]
    UnitCellNormalStrain {
        /// Stage index.
        stage: usize,
        /// Stage name.
        name: String,
        /// The macroscopic DOF.
        dof: MacroDof,
    },
    /// A liquid option is out of range.
    #[error("liquid.{field} = {value:?} is not allowed: {allowed}")]
    Liquid {
        /// `bulk_modulus` or `diameter`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        allowed: &'static str,
    },
    /// The liquid acts on the box sizes `U1`, `U2`, which the unit cell does not have.
    #[error("liquid: a liquid cell needs model = rve (the unit cell has a fixed box)")]
    LiquidNeedsRve,
    /// Exact incompressibility cannot hold: a stage prescribes targets on both `U1` and `U2`
    /// whose area `lx ly` differs from `lx0 ly0`.
    #[error("stage {stage} (`{name}`): with an incompressible liquid, targets eps1 = {eps1} and eps2 = {eps2} change the area (eps1 + eps2 must be 0); free one of U1, U2")]
    IncompressibleOverconstrained {
        /// Stage index.
        stage: usize,
        /// Stage name.
        name: String,
        /// Target ε1.
        eps1: f64,
        /// Target ε2.
        eps2: f64,
    },
    /// The network area fraction `f = N L D/(lx ly)` (eq. 5.3) is not below 1.
    #[error("liquid.diameter = {diameter}: the network area fraction f = N L D/(lx ly) = {fraction} must be < 1")]
    AreaFraction {
        /// The diameter.
        diameter: f64,
        /// The area fraction it gives.
        fraction: f64,
    },
    /// A solver option is out of range.
    #[error("solver.{field} = {value:?} is not allowed: {allowed}")]
    Solver {
        /// `tolerance`, `max_iterations` or `max_step_cuts`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        allowed: &'static str,
    },
    /// A linear solver the nonlinear solver cannot work with: FIRE's tangent masses need the
    /// Cholesky factorisation.
    #[error("solver.linear_solver = {} is not allowed with solver.kind = {}: FIRE needs llt", .linear.name(), .solver.name())]
    LinearSolver {
        /// The nonlinear solver.
        solver: SolverKind,
        /// The linear solver given.
        linear: crate::options::LinearSolverKind,
    },
    /// The network is invalid (its own check, `Network::check`) or could not be meshed.
    #[error("network: {0}")]
    Network(#[from] mikado_network::NetworkError),
    /// The network has no filaments.
    #[error("network: it has no filaments (at least one is needed)")]
    NoFilaments,
    /// Pruning left no load-bearing part: no filament cluster connects the boundaries
    /// (percolates) for the boundary model. The report says what each pruning step removed.
    #[error(
        "network: no load-bearing part is left after pruning for the {:?} model ({:.4} of {:.4} filament length kept; density too low or box too small)",
        .report.model,
        .report.kept_length,
        .report.total_length
    )]
    NotLoadBearing {
        /// The pruning report of the pass that left nothing.
        report: mikado_network::PruningReport,
    },
    /// The DOF map, the problem or a stage's load path could not be set up (`mikado-rve`).
    #[error("setup: {0}")]
    Rve(#[from] mikado_rve::RveError),
    /// The liquid could not be set up (`mikado-liquid`).
    #[error("liquid: {0}")]
    LiquidSetup(#[from] mikado_liquid::LiquidError),
    /// The solver could not be set up (`mikado-solve`: pattern, analysis, load path).
    #[error("solver setup: {0}")]
    Solve(#[from] mikado_solve::SolveError),
    /// The incompressible liquid eliminates one box DOF for the whole simulation: the stages
    /// must free the same one.
    #[error("stage {stage} (`{name}`): the incompressible liquid eliminates {eliminated} (chosen by an earlier stage, or as U2 for a stage freeing both) and cannot eliminate {wanted} here; keep the same box DOF free in every stage")]
    IncompressibleDependent {
        /// Stage index (from 0).
        stage: usize,
        /// Stage name.
        name: String,
        /// The DOF eliminated.
        eliminated: MacroDof,
        /// The DOF this stage frees alone.
        wanted: MacroDof,
    },
    /// A stage added with `Simulation::push_stage` drives or frees a macroscopic DOF that is
    /// not an unknown of the built simulation (the unknowns are chosen at `build` from the
    /// stages given then).
    #[error("stage {stage} (`{name}`): {dof} is not an unknown of this simulation (no stage given to the builder frees it or drives it to a non-zero target); add such a stage before build")]
    StageNeedsUnknown {
        /// Stage index (from 0).
        stage: usize,
        /// Stage name.
        name: String,
        /// The macroscopic DOF.
        dof: MacroDof,
    },
}

impl Config {
    /// Checks every option and their consistency; the same checks as
    /// `SimulationBuilder::build` before it touches the
    /// network.
    pub fn validate(&self) -> Result<(), BuildError> {
        let m = &self.material;
        for (field, value) in [("ea", m.ea), ("ei", m.ei)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(BuildError::Stiffness { field, value });
            }
        }
        if self.mesh.elements_per_segment == 0 {
            return Err(BuildError::Mesh {
                field: "elements_per_segment",
                value: 0.0,
                allowed: "an integer >= 1",
            });
        }
        if let Some(h) = self.mesh.max_element_length {
            if !(h.is_finite() && h > 0.0) {
                return Err(BuildError::Mesh {
                    field: "max_element_length",
                    value: h,
                    allowed: "finite and > 0",
                });
            }
        }
        if let Some(f) = self.mesh.max_element_fraction {
            if !(f.is_finite() && f > 0.0) {
                return Err(BuildError::Mesh {
                    field: "max_element_fraction",
                    value: f,
                    allowed: "finite and > 0 (a fraction of the filament length)",
                });
            }
        }
        if !mikado_network::MeshOptions::valid_grading(self.mesh.grading) {
            return Err(BuildError::Mesh {
                field: "grading",
                value: self.mesh.grading,
                allowed: mikado_network::MeshOptions::GRADING_ALLOWED,
            });
        }
        let f = self.mesh.min_element_bending_lengths;
        if !(f.is_finite() && f >= 0.0) {
            return Err(BuildError::Mesh {
                field: "min_element_bending_lengths",
                value: f,
                allowed: "finite and >= 0 (bending lengths; 0: no floor)",
            });
        }
        let s = &self.solver;
        if !(s.tolerance.is_finite() && s.tolerance > 0.0 && s.tolerance < 1.0) {
            return Err(BuildError::Solver {
                field: "tolerance",
                value: s.tolerance,
                allowed: "in (0, 1)",
            });
        }
        if s.max_iterations == 0 {
            return Err(BuildError::Solver {
                field: "max_iterations",
                value: 0.0,
                allowed: "an integer >= 1",
            });
        }
        if s.effective_linear_solver() == crate::options::LinearSolverKind::Ldlt
            && matches!(s.kind, SolverKind::Fire | SolverKind::FireNewton)
        {
            return Err(BuildError::LinearSolver {
                solver: s.kind,
                linear: crate::options::LinearSolverKind::Ldlt,
            });
        }
        if !(s.backtrack_floor > 0.0 && s.backtrack_floor <= 0.5) {
            return Err(BuildError::Solver {
                field: "backtrack_floor",
                value: s.backtrack_floor,
                allowed: "in (0, 0.5]",
            });
        }
        if !(s.shift_reach.is_finite() && s.shift_reach >= 1.0) {
            return Err(BuildError::Solver {
                field: "shift_reach",
                value: s.shift_reach,
                allowed: "finite and >= 1",
            });
        }
        let t = s.relaxation_threshold;
        if !(t.is_finite() && t >= 0.0) {
            return Err(BuildError::Solver {
                field: "relaxation_threshold",
                value: t,
                allowed: "finite and >= 0",
            });
        }
        if s.patches > 10_000 {
            return Err(BuildError::Solver {
                field: "patches",
                value: s.patches as f64,
                allowed: "an integer in 0..=10000",
            });
        }
        if s.max_step_cuts > 60 {
            return Err(BuildError::Solver {
                field: "max_step_cuts",
                value: s.max_step_cuts as f64,
                allowed: "an integer in 0..=60",
            });
        }
        match self.liquid {
            Liquid::None => {}
            Liquid::Penalty {
                bulk_modulus,
                diameter,
            } => {
                if !(bulk_modulus.is_finite() && bulk_modulus > 0.0) {
                    return Err(BuildError::Liquid {
                        field: "bulk_modulus",
                        value: bulk_modulus,
                        allowed: "finite and > 0 (units of EA/L)",
                    });
                }
                check_diameter(diameter)?;
            }
            Liquid::Incompressible { diameter } => check_diameter(diameter)?,
        }
        if self.liquid != Liquid::None && self.model == Model::UnitCell {
            return Err(BuildError::LiquidNeedsRve);
        }
        if self.stages.is_empty() {
            return Err(BuildError::NoStages);
        }
        for (i, st) in self.stages.iter().enumerate() {
            let name = || st.name.clone();
            if st.steps == 0 {
                return Err(BuildError::ZeroSteps {
                    stage: i,
                    name: name(),
                });
            }
            for dof in MacroDof::ALL {
                let spec = st.spec(dof);
                if let Some(t) = spec.target {
                    if !t.is_finite() {
                        return Err(BuildError::NonFiniteTarget {
                            stage: i,
                            name: name(),
                            dof,
                            value: t,
                        });
                    }
                    let ok = match dof {
                        MacroDof::U12 => t.abs() <= 100.0,
                        _ => (-20.0..=100.0).contains(&t),
                    };
                    if !ok {
                        return Err(BuildError::TargetOutOfRange {
                            stage: i,
                            name: name(),
                            dof,
                            value: t,
                            allowed: "eps in [-20, 100], gamma in [-100, 100]",
                        });
                    }
                    if spec.free {
                        return Err(BuildError::PrescribedAndFree {
                            stage: i,
                            name: name(),
                            dof,
                        });
                    }
                }
                if self.model == Model::UnitCell {
                    if spec.free {
                        return Err(BuildError::UnitCellFreeDof {
                            stage: i,
                            name: name(),
                            dof,
                        });
                    }
                    if dof != MacroDof::U12 && spec.target.is_some_and(|t| t != 0.0) {
                        return Err(BuildError::UnitCellNormalStrain {
                            stage: i,
                            name: name(),
                            dof,
                        });
                    }
                }
            }
            if matches!(self.liquid, Liquid::Incompressible { .. }) {
                if let (Some(e1), Some(e2)) = (st.macro_dofs[0].target, st.macro_dofs[1].target) {
                    // Tolerance: the area is lx0 ly0 e^(e1+e2); 1e-12 is round-off of the sum.
                    if (e1 + e2).abs() > 1e-12 {
                        return Err(BuildError::IncompressibleOverconstrained {
                            stage: i,
                            name: name(),
                            eps1: e1,
                            eps2: e2,
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

fn check_diameter(d: f64) -> Result<(), BuildError> {
    if !(d.is_finite() && d >= 0.0) {
        return Err(BuildError::Liquid {
            field: "diameter",
            value: d,
            allowed: "finite and >= 0 (units of L)",
        });
    }
    Ok(())
}
