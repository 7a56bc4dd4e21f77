//! The simulation: a network, a boundary model and stages, advanced one load step at a time.
//!
//! [`Simulation::builder`] takes a [`Network`] and typed options (see [`SimulationBuilder`]);
//! [`SimulationBuilder::build`] validates them ([`BuildError`]), prunes and meshes the network
//! for the boundary model, sets up the DOF map and the [`NetworkProblem`] (`mikado-rve`), the
//! liquid (`mikado-liquid`) and the load stepper (`mikado-solve`). Then a host either calls
//! [`Simulation::step`] repeatedly, reading and changing the state in between, or
//! [`Simulation::run`] to the end. Each converged step appends a [`StepRecord`] (the state and
//! its [`CurveRow`]) to the [`Results`]; a failed step returns a [`StepFailure`] naming the stage,
//! the step and the solver's [`Status`] and keeps every earlier record.
//!
//! # Embedding
//! A host with its own step loop can, between steps, save [`Simulation::state`] and
//! [`Simulation::restore`] it (the next step then repeats bit for bit what followed the state),
//! append stages ([`Simulation::push_stage`], also after the last one finished), put dead forces
//! on free nodes ([`Simulation::set_nodal_force`], units of `EA`), and read back node positions,
//! element forces ([`ElementForces`]: `N/EA`, `M/(EA·L)`) and the energy split ([`EnergySplit`],
//! units of `EA·L`). Every id is bounds-checked (`Option`, or [`StateError`]).
//! [`SimulationBuilder::keep_states`]`(false)` keeps only curve rows in the [`Results`].
//!
//! # Stress with a liquid
//! The curve's stresses are totals, network plus liquid. With the penalty liquid the liquid's
//! conjugate forces are its energy gradient (eq. 5.4). With the incompressible liquid one box DOF
//! is eliminated (`lx ly = lx0 ly0`, planned for all stages by `mikado_liquid::prepare_loading`);
//! its pressure is the constraint's multiplier `p` (`mikado_liquid::incompressible_pressure`,
//! `p = Σ_free ∇c_i F_net,i / Σ_free ∇c_i²` over the force-free box DOFs, `∇c = [ly, lx]`: with one
//! free DOF its network stress, with both their area-weighted mean, equal at equilibrium), and the
//! totals are `σ1 − p`, `σ2 − p`; in a stage that prescribes or holds both box sizes the
//! pressure is indeterminate (the box is held from outside) and is reported as 0. `energy_liquid` is the penalty energy,
//! and 0 for the incompressible liquid (it stores none). The network part alone is
//! [`Simulation::network_stress`].

use crate::config::{BuildError, Config};
use crate::curve::CurveRow;
use crate::options::{LinearSolverKind, Liquid, Model, SolverKind};
use crate::stage::Stage;
use mikado_core::{Dof, ElementId, MacroDof, NodeId};
use mikado_network::{Mesh, Network};
use mikado_rve::{MacroSet, MacroSlot, MacroTarget, NetworkProblem, NodeSlot};
use mikado_solve::{
    FaerLdlt, FaerLlt, Fire, FireSettings, Incremental, IterationInfo, LinearSolver, Newton,
    NewtonSettings, NonlinearSolver, Problem, Status, Stepper, StepperMemory, System,
};
use serde::{Deserialize, Serialize};

/// The state of a simulation after a converged step: everything needed to continue from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The solver unknowns (layout in `mikado_rve`'s crate docs: free node displacements, free
    /// rotations, macro unknowns), length units and radians.
    pub x: Vec<f64>,
    /// `[U1, U2, U12]` (length units of the network).
    pub macro_dofs: [f64; 3],
    /// Index of the stage the state belongs to.
    pub stage: usize,
    /// Steps of that stage done.
    pub stage_step: usize,
    /// Steps done over the whole simulation.
    pub step: usize,
    /// What [`Simulation::restore`] needs besides `x` to continue bit for bit (`None` in the
    /// records of a simulation that keeps only curve rows, and in states saved before it
    /// existed).
    #[serde(default)]
    pub memory: Option<StateMemory>,
}

/// The part of a [`State`] that is not the unknowns: the stage's start, the nodal forces in
/// effect and the stepper's and solver's memory ([`StepperMemory`]: load parameter, sub-step
/// fraction, secant history, Newton's last shift).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateMemory {
    /// `[U1, U2, U12]` at the start of the state's stage (network length units): the stage's
    /// load path starts there.
    pub stage_start: [f64; 3],
    /// Whether the stage had reached its `Γ` target early (see [`Stage::target`]).
    pub stage_reached: bool,
    /// The nodal forces in effect ([`Simulation::set_nodal_force`], units of EA).
    pub nodal_forces: Vec<(NodeId, [f64; 2])>,
    /// The stepper's memory.
    pub stepper: StepperMemory,
    /// The branch hints of the elements' chord rotations
    /// (`mikado_rve::NetworkProblem::branches`); empty in states saved before they existed,
    /// which take them from `x`.
    #[serde(default)]
    pub branches: Vec<Option<f64>>,
}

/// The forces in one beam element (thesis §2.2: the corotational Euler–Bernoulli element),
/// dimensionless like the curve.
///
/// Sign conventions: `axial` is the axial force `N = EA ε` (the element's axial strain measure),
/// positive in tension; `moment_a`, `moment_b` are the bending moments at the element's ends `a`
/// (`nodes[0]`) and `b` (`nodes[1]`), counter-clockwise positive, exerted on the element by its
/// nodes: `M_a = (EI/l0)(4φ_a + 2φ_b)`, `M_b = (EI/l0)(2φ_a + 4φ_b)` with `φ` the end rotations
/// from the current chord (`mikado_beam::BeamLocal`). A straight element bent into a
/// counter-clockwise arc has `M_a < 0 < M_b`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ElementForces {
    /// The element (index into [`Mesh::elements`]).
    pub element: ElementId,
    /// Axial force `N/EA` (tension positive).
    pub axial: f64,
    /// End moment at `a`, `M_a/(EA·L)` (counter-clockwise positive).
    pub moment_a: f64,
    /// End moment at `b`, `M_b/(EA·L)` (counter-clockwise positive).
    pub moment_b: f64,
}

/// The energy of the state split by kind, in units of `EA·L` (the curve's `energy_stretch`,
/// `energy_bend`, `energy_liquid`; all ≥ 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergySplit {
    /// Stretching energy `Σ ½ EA ε² l0` of the elements.
    pub stretch: f64,
    /// Bending energy of the elements.
    pub bend: f64,
    /// The penalty liquid's volume energy (eq. 5.4); 0 without a liquid and for the
    /// incompressible liquid, which stores none.
    pub liquid: f64,
}

/// The readings of the current state behind the readers that cannot fail
/// ([`Simulation::macro_dofs`], [`Simulation::energy_split`], [`Simulation::network_stress`],
/// [`Simulation::state`], [`Simulation::deformed_state`])
/// and the curve row: computed once, with the state's length checked (`mikado_rve`'s readers
/// return [`RveError::StateLength`](mikado_rve::RveError::StateLength)), wherever the state
/// changes (at build, after a converged step, in restore, set_unknowns and set_macro_dof), so
/// that those readers neither check nor panic. The per-element readers
/// ([`Simulation::element_forces`], [`Simulation::max_local_rotation`]) read the state on demand
/// instead: a step does not need them, and their state has been checked here.
#[derive(Clone, Debug, PartialEq)]
struct Readout {
    /// `[U1, U2, U12]`.
    q: [f64; 3],
    /// The current box `[lx, ly]`.
    box_size: [f64; 2],
    /// Stresses, conjugate forces, energies and strains (one gradient-only pass).
    report: mikado_rve::Report,
    /// The network stress made dimensionless, `σ̄ = σ L/EA`.
    network_stress_bar: mikado_rve::Stress,
    /// The state as `mikado-post`'s owned state ([`Simulation::deformed_state`]).
    owned: mikado_post::OwnedState,
}

impl Readout {
    /// The readings of `problem` at `x`, with stresses in units of `ea/l`.
    fn of(
        problem: &NetworkProblem,
        x: &[f64],
        ea: f64,
        l: f64,
    ) -> Result<Readout, mikado_rve::RveError> {
        let report = mikado_rve::Report::at(problem, x)?;
        Ok(Readout {
            q: problem.macro_values(x)?,
            box_size: problem.box_size(x)?,
            network_stress_bar: report.network_stress.dimensionless(l, ea)?,
            report,
            owned: crate::post::owned_state(problem, x)?,
        })
    }
}

/// Why a converged state could not be reported (its curve row); the step then fails
/// ([`StepFailure`] with `Status::InvalidInput` naming this) and the simulation goes back to the
/// state before it.
#[derive(Debug, thiserror::Error)]
enum ReportError {
    /// A reader of the state refused it.
    #[error("{0}")]
    Rve(#[from] mikado_rve::RveError),
    /// The incompressible liquid's pressure is not defined there (a collapsed box, or network
    /// forces that are not finite), where it once gave NaN stresses.
    #[error("the incompressible liquid's pressure: {0}")]
    Liquid(#[from] mikado_liquid::LiquidError),
    /// The box has collapsed through zero (`lx` or `ly` ≤ 0, units of L): its logarithmic
    /// strains (eq. 5.8) are not defined, where a row once reported `eps1 = NaN` (a force-free
    /// e1 with U2 held, `bc = "free-x"`, can shrink the box by more than 100 % past Γ ≈ 0.7).
    #[error("the box has collapsed: lx = {lx:e} L, ly = {ly:e} L (a box side must stay > 0)")]
    Collapsed {
        /// The box width, units of L.
        lx: f64,
        /// The box height, units of L.
        ly: f64,
    },
}

/// One converged step: its curve row and state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// The curve row.
    pub row: CurveRow,
    /// The state.
    pub state: State,
    /// Of the row's `newton_iterations`, those of a final Newton polish (`fire-newton`: the
    /// rest are FIRE's MD steps), in the last attempt of the step; 0 for the other solvers.
    #[serde(default)]
    pub polish_iterations: usize,
    /// Factorisations of the tangent spent on this step, over all its attempts (Newton
    /// iterations, predictors, failed pivots of a shifted tangent; `mikado_solve::StepReport`).
    /// A noise-free measure of cost next to the wall and CPU time.
    #[serde(default)]
    pub factorisations: usize,
}

/// Every converged step so far. With [`SimulationBuilder::keep_states`]`(false)` each record
/// keeps its curve row only: its `state.x` is empty and its `state.memory` is `None`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// Records in step order.
    pub steps: Vec<StepRecord>,
}

impl Results {
    /// The curve rows.
    pub fn rows(&self) -> impl Iterator<Item = &CurveRow> {
        self.steps.iter().map(|s| &s.row)
    }

    /// The curve as CSV (header included).
    pub fn to_csv(&self) -> String {
        crate::curve::to_csv(&self.rows().cloned().collect::<Vec<_>>())
    }

    /// The last record.
    pub fn last(&self) -> Option<&StepRecord> {
        self.steps.last()
    }
}

/// A load step that did not converge. The simulation keeps its state at the last converged
/// step; [`Simulation::step`] may be called again (e.g. after changing solver settings).
///
/// The stepper's `mikado_solve::StepReport` with the facade's stage name and index, the step
/// counted over the whole simulation and the failing equation located on a node.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("stage `{stage}` (index {stage_index}), step {stage_step} of the stage (step {step} overall) failed: {status}{} after {iterations} iterations, residual {residual:e}", at_text(.at))]
pub struct StepFailure {
    /// Why: the solver's status, typed (`MaxIterations`, `LineSearchFailed`,
    /// `SingularTangent`, …; `InvalidInput` with the message when a stage could not be set up).
    pub status: Status,
    /// Stage name.
    pub stage: String,
    /// Stage index (from 0).
    pub stage_index: usize,
    /// Step within the stage (from 1).
    pub stage_step: usize,
    /// Step over the whole simulation (from 1).
    pub step: usize,
    /// Iterations spent on the step.
    pub iterations: usize,
    /// Last residual norm, relative to EA (NaN when no iteration ran).
    pub residual: f64,
    /// Where the failure sits, when the status names an equation (a singular tangent: look for
    /// a mechanism there): the node and its DOF, through the DOF map (a rotation reports the
    /// node of the element end it belongs to, as `Dof::Rz`). `None` for a macro DOF or when
    /// the status names no equation.
    pub at: Option<(NodeId, Dof)>,
}

impl StepFailure {
    /// The status as text (what the `reason` field held before the status became the typed
    /// field; `mikado run` writes it as `reason` in `failure.json`).
    pub fn reason(&self) -> String {
        self.status.to_string()
    }
}

fn at_text(at: &Option<(NodeId, Dof)>) -> String {
    match at {
        Some((n, d)) => format!(" (at {n} {d:?})"),
        None => String::new(),
    }
}

/// Error of a state change or of reading back a saved state.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StateError {
    /// The state does not fit this simulation.
    #[error("state has {got} unknowns, this simulation has {expected}")]
    Length {
        /// Given.
        got: usize,
        /// Expected.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("state entry {index} = {value:?} is not finite")]
    NonFinite {
        /// Position.
        index: usize,
        /// Value.
        value: f64,
    },
    /// A post-processing quantity (`mikado-post`) could not be computed for the state.
    #[error("post-processing: {0}")]
    Post(#[from] mikado_post::PostError),
    /// The macro DOF is not an unknown of this simulation (held at 0 throughout, or eliminated
    /// by the incompressible liquid).
    #[error("{0} is not an unknown of this simulation")]
    NotAnUnknown(MacroDof),
    /// A prescribed macro DOF: its value is set by the stage's load path (change the load with
    /// [`Simulation::push_stage`]).
    #[error("{0} is prescribed in the current stage: its value is set by the load path; push a stage to change it")]
    Prescribed(MacroDof),
    /// A node id beyond the mesh.
    #[error("{node} is out of range: the mesh has {n_nodes} nodes")]
    NodeOutOfRange {
        /// The node given.
        node: NodeId,
        /// Nodes of the mesh.
        n_nodes: usize,
    },
    /// A node whose displacement is not an unknown (pinned, clamped to a plate, on no element):
    /// no force can act on it.
    #[error("{0} is not a free node (pinned, on a plate, or on no element): a nodal force needs both Ux and Uy free")]
    NotFree(NodeId),
    /// A force component is NaN or infinite.
    #[error("nodal force {force:?} on {node} is not finite")]
    NonFiniteForce {
        /// The node.
        node: NodeId,
        /// The force given (units of EA).
        force: [f64; 2],
    },
    /// A histogram with no bins.
    #[error("bins = 0 is not allowed: at least 1")]
    ZeroBins,
    /// The state carries no [`StateMemory`] (a record of a simulation that keeps only curve
    /// rows, or a state saved before the memory existed): it cannot be restored bit for bit;
    /// [`Simulation::set_unknowns`] puts back its `x` alone.
    #[error("the state carries no memory (stage start, stepper and solver memory): it cannot be restored; set_unknowns puts back x alone")]
    NoMemory,
    /// The state's stage or step does not exist in this simulation.
    #[error("the state's stage {stage}, step {stage_step} does not exist here: this simulation has {n_stages} stages{}", .stage_steps.map(|n| format!(", that one of {n} steps")).unwrap_or_default())]
    NoSuchStep {
        /// The state's stage index.
        stage: usize,
        /// The state's step within the stage.
        stage_step: usize,
        /// Stages of this simulation.
        n_stages: usize,
        /// Steps of the state's stage here, when it exists.
        stage_steps: Option<usize>,
    },
    /// The stepper rejected the state's memory, or the stage could not be re-installed.
    #[error("restore: {0}")]
    Solve(#[from] mikado_solve::SolveError),
    /// The stage's load path could not be rebuilt.
    #[error("restore: {0}")]
    Rve(#[from] mikado_rve::RveError),
}

/// Sees every step of [`Simulation::run`] (and of [`Simulation::step`] for observers given to the
/// builder). Both methods have no-op defaults.
///
/// Not `mikado_solve::Observer`, which sees the iterations only: this one also sees each
/// converged step's [`StepRecord`] (curve row and state) and can stop the run.
pub trait Observer {
    /// After each nonlinear iteration.
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        let _ = info;
    }
    /// After each converged step, with its record. Return `false` to stop [`Simulation::run`].
    fn on_step(&mut self, record: &StepRecord) -> bool {
        let _ = record;
        true
    }
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}

struct IterAdapter<'a> {
    outer: &'a mut dyn Observer,
    inner: &'a mut [Box<dyn Observer + Send>],
}

impl mikado_solve::Observer for IterAdapter<'_> {
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        for o in self.inner.iter_mut() {
            o.on_iteration(info);
        }
        self.outer.on_iteration(info);
    }
}

/// Builder of a [`Simulation`] (takes `self` by value). Defaults: RVE, rigid crosslinks,
/// `EA = 1`, `l_b = 1e-3`, as many elements as equal ones no longer than 0.0275 L take, graded
/// 0.5 toward the crosslinks, but not shorter than l_b (see
/// [`MeshOptions`](crate::MeshOptions)), no liquid, Newton with tolerance 1e-6 (see
/// [`SolverOptions`](crate::SolverOptions)), no stages (add at
/// least one).
pub struct SimulationBuilder {
    network: Network,
    config: Config,
    observers: Vec<Box<dyn Observer + Send>>,
    keep_states: bool,
    /// Segments meshed finer than the configuration's mesh, with their maximum element length
    /// as a fraction of the filament length ([`refine_segments`](Self::refine_segments)).
    refined: std::collections::BTreeMap<mikado_core::SegmentId, f64>,
    /// The first out-of-range value given to a setter that cannot keep it in the config
    /// (`bending_length`), reported by `build`.
    invalid: Option<BuildError>,
}

impl std::fmt::Debug for SimulationBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimulationBuilder")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl SimulationBuilder {
    /// Replaces the whole configuration (e.g. from [`Scene::config`](crate::Scene::config)).
    pub fn config(mut self, config: Config) -> Self {
        self.config = config;
        self
    }
    /// Boundary model.
    pub fn model(mut self, model: Model) -> Self {
        self.config.model = model;
        self
    }
    /// Crosslink kind.
    pub fn crosslinks(mut self, kind: crate::CrosslinkKind) -> Self {
        self.config.crosslinks = kind;
        self
    }
    /// Stretching and bending stiffness.
    pub fn stiffness(mut self, ea: f64, ei: f64) -> Self {
        self.config.material = crate::Material { ea, ei };
        self
    }
    /// Bending length `l_b = √(EI/EA)` (finite, > 0, network length units), keeping `EA`. A value
    /// out of range is reported by `build` as [`BuildError::Stiffness`] with field
    /// `bending_length`.
    pub fn bending_length(mut self, lb: f64) -> Self {
        if lb.is_finite() && lb > 0.0 {
            self.config.material =
                crate::Material::from_bending_length(self.config.material.ea, lb);
        } else if self.invalid.is_none() {
            self.invalid = Some(BuildError::Stiffness {
                field: "bending_length",
                value: lb,
            });
        }
        self
    }
    /// Minimum elements per segment.
    pub fn elements_per_segment(mut self, n: usize) -> Self {
        self.config.mesh.elements_per_segment = n;
        self
    }
    /// Maximum element length (network length units), on top of the fractional limit.
    pub fn max_element_length(mut self, h: f64) -> Self {
        self.config.mesh.max_element_length = Some(h);
        self
    }
    /// Maximum element length as a fraction of the filament length; `None` removes the limit
    /// (one element per segment unless `elements_per_segment` asks for more). Default
    /// `Some(0.0275)` ([`DEFAULT_MAX_ELEMENT_FRACTION`](crate::DEFAULT_MAX_ELEMENT_FRACTION)): see
    /// [`MeshOptions`](crate::MeshOptions) for why.
    pub fn max_element_fraction(mut self, fraction: Option<f64>) -> Self {
        self.config.mesh.max_element_fraction = fraction;
        self
    }
    /// Grading of each segment's elements toward its crosslinks, in `[0, 1)` (0: equal elements).
    /// Default [`DEFAULT_MESH_GRADING`](crate::DEFAULT_MESH_GRADING): see
    /// [`MeshOptions::grading`](crate::MeshOptions::grading). A value outside `[0, 1)` is reported
    /// by `build` as [`BuildError::Mesh`] with field `grading`.
    pub fn mesh_grading(mut self, grading: f64) -> Self {
        self.config.mesh.grading = grading;
        self
    }
    /// Shortest element that subdivision may create, in bending lengths (0: no floor). Default
    /// 1: see [`MeshOptions`](crate::MeshOptions) for why.
    pub fn min_element_bending_lengths(mut self, lengths: f64) -> Self {
        self.config.mesh.min_element_bending_lengths = lengths;
        self
    }
    /// Meshes the given segments finer than the rest: their elements are no longer than
    /// `max_element_fraction · L` (and no longer than the configuration's own limits allow),
    /// still not shorter than the floor of
    /// [`min_element_bending_lengths`](Self::min_element_bending_lengths). Segment ids are those
    /// of [`MeshElement::segment`](mikado_network::MeshElement) in any mesh of the same network
    /// (they do not depend on the mesh options); ids not in the network are ignored. Calls add
    /// up (a segment given twice keeps the smaller length). A fraction that is not finite and
    /// > 0 is reported by `build` as [`BuildError::Mesh`] with field `max_element_fraction`.
    ///
    /// For a mesh that refines only where the response needs it, e.g. the segments that buckle
    /// on a coarse mesh (`examples/adaptive.rs` measures what that saves).
    pub fn refine_segments(
        mut self,
        segments: impl IntoIterator<Item = mikado_core::SegmentId>,
        max_element_fraction: f64,
    ) -> Self {
        if !(max_element_fraction.is_finite() && max_element_fraction > 0.0) {
            if self.invalid.is_none() {
                self.invalid = Some(BuildError::Mesh {
                    field: "max_element_fraction",
                    value: max_element_fraction,
                    allowed: "finite and > 0 (a refined segment's maximum element length, in L)",
                });
            }
            return self;
        }
        for sg in segments {
            let h = self.refined.entry(sg).or_insert(max_element_fraction);
            *h = h.min(max_element_fraction);
        }
        self
    }
    /// The axial strain measure of the elements (default
    /// [`AxialStrain::ArcLength`](crate::AxialStrain)); see [`MeshOptions`](crate::MeshOptions).
    pub fn axial_strain(mut self, measure: crate::AxialStrain) -> Self {
        self.config.mesh.axial_strain = measure;
        self
    }
    /// Appends a stage.
    pub fn stage(mut self, stage: Stage) -> Self {
        self.config.stages.push(stage);
        self
    }
    /// Appends a simple-shear stage to `Γ = gamma_max` in `steps` steps at a fixed box.
    pub fn simple_shear(self, gamma_max: f64, steps: usize) -> Self {
        self.stage(Stage::simple_shear(gamma_max, steps))
    }
    /// Liquid cell.
    pub fn liquid(mut self, liquid: Liquid) -> Self {
        self.config.liquid = liquid;
        self
    }
    /// Solver kind.
    pub fn solver(mut self, kind: SolverKind) -> Self {
        self.config.solver.kind = kind;
        self
    }
    /// Residual tolerance relative to EA.
    pub fn tolerance(mut self, tol: f64) -> Self {
        self.config.solver.tolerance = tol;
        self
    }
    /// Iterations per (sub)step.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.config.solver.max_iterations = n;
        self
    }
    /// Step halvings before a step fails (0: no step cutting).
    pub fn max_step_cuts(mut self, n: usize) -> Self {
        self.config.solver.max_step_cuts = n;
        self
    }

    /// Continuations of a solve still minimising at its iteration limit
    /// ([`SolverOptions::max_continuations`](crate::SolverOptions::max_continuations)); default
    /// 10, 0 = off.
    pub fn max_continuations(mut self, n: usize) -> Self {
        self.config.solver.max_continuations = n;
        self
    }
    /// The tangent predictor's guard
    /// ([`SolverOptions::predictor_guard`](crate::SolverOptions::predictor_guard)); default true.
    pub fn predictor_guard(mut self, on: bool) -> Self {
        self.config.solver.predictor_guard = on;
        self
    }
    /// The linear solver (`Llt` or `Ldlt`; default: `Ldlt` for the incremental scheme, `Llt`
    /// otherwise, see [`LinearSolverKind`]).
    pub fn linear_solver(mut self, kind: LinearSolverKind) -> Self {
        self.config.solver.linear_solver = Some(kind);
        self
    }
    /// Newton's globalisation (line search, the default, or trust region).
    pub fn globalisation(mut self, g: crate::options::Globalisation) -> Self {
        self.config.solver.globalisation = g;
        self
    }
    /// Parallel assembly on the rayon pool (bit-identical results). Default off.
    pub fn parallel_assembly(mut self, on: bool) -> Self {
        self.config.solver.parallel_assembly = on;
        self
    }
    /// Whether Newton retracts its trial points (rotations applied as rotations; see
    /// [`SolverOptions::retraction`](crate::SolverOptions::retraction)). Default off.
    pub fn retraction(mut self, on: bool) -> Self {
        self.config.solver.retraction = on;
        self
    }
    /// Whether Newton relaxes the nodes inside segments by local solves (see
    /// [`SolverOptions::relaxation`](crate::SolverOptions::relaxation)).
    pub fn relaxation(mut self, on: bool) -> Self {
        self.config.solver.relaxation = on;
        self
    }
    /// How many crosslink patches Newton relaxes with the segments (see
    /// [`SolverOptions::patches`](crate::SolverOptions::patches)); 0 turns them off.
    pub fn patches(mut self, n: usize) -> Self {
        self.config.solver.patches = n;
        self
    }
    /// Which failing segments Newton relaxes (see
    /// [`SolverOptions::relaxation_threshold`](crate::SolverOptions::relaxation_threshold)); 0
    /// relaxes every failing segment.
    pub fn relaxation_threshold(mut self, t: f64) -> Self {
        self.config.solver.relaxation_threshold = t;
        self
    }
    /// Whether Newton relaxes each trial point before its chord corrections too (see
    /// [`SolverOptions::relax_before_corrections`](crate::SolverOptions::relax_before_corrections)).
    /// Default on.
    pub fn relax_before_corrections(mut self, on: bool) -> Self {
        self.config.solver.relax_before_corrections = on;
        self
    }
    /// All solver options at once (replaces every solver setting made before).
    pub fn solver_options(mut self, options: crate::SolverOptions) -> Self {
        self.config.solver = options;
        self
    }
    /// Whether each [`StepRecord`] keeps its state (`x` and the restore memory) besides its
    /// curve row. Default true; `false` keeps memory flat in long embedded runs (the records'
    /// `state.x` are empty then; [`Simulation::state`] still gives the current state in full).
    pub fn keep_states(mut self, keep: bool) -> Self {
        self.keep_states = keep;
        self
    }
    /// Adds an observer called on every step and iteration.
    pub fn observer(mut self, o: Box<dyn Observer + Send>) -> Self {
        self.observers.push(o);
        self
    }

    /// The linear moduli of the network at its reference state, as [`Simulation::moduli`] gives
    /// them before the first step, bit for bit, without setting up the load stepper: the
    /// options validated and the network pruned and meshed as [`build`](Self::build) does them,
    /// then one network problem with the moduli's macro DOFs and one factorised system. What
    /// `mikado moduli` runs without `--at-end`; on its built-in example the command takes 43 ms
    /// this way against 75 ms through `build` and [`Simulation::moduli`], which set up two
    /// problems and two systems.
    pub fn moduli(self) -> Result<mikado_rve::Moduli, ModuliSetupError> {
        use mikado_rve::ModuliError;
        let prepared = self.prepare()?;
        let full = moduli_problem(&prepared.config, &prepared.mesh, prepared.filament_length)
            .map_err(ModuliError::from)?;
        let x = full.zero_state();
        let m = mikado_rve::linear_moduli(&full, &x, Box::new(FaerLlt::new()))?;
        Ok(
            m.dimensionless(prepared.filament_length, prepared.config.material.ea)
                .map_err(ModuliError::from)?,
        )
    }

    /// Validates the options, prunes and meshes the network, and sets up the problem and the
    /// solver. Every inconsistency is a [`BuildError`] naming the field.
    pub fn build(self) -> Result<Simulation, BuildError> {
        Self::finish(self.prepare()?)
    }

    /// The first part of [`build`](Self::build) (and all of [`moduli`](Self::moduli)'s set-up
    /// but the problem): the options validated, the network checked, pruned and meshed.
    fn prepare(self) -> Result<Prepared, BuildError> {
        if let Some(e) = self.invalid {
            return Err(e);
        }
        let config = self.config;
        config.validate()?;
        let mut network = self.network;
        network.check()?;
        if network.filaments.is_empty() {
            return Err(BuildError::NoFilaments);
        }
        let filament_length = network
            .generator
            .as_ref()
            .map(|g| g.length)
            .unwrap_or_else(|| {
                network.filaments.iter().map(|f| f.length).sum::<f64>()
                    / network.filaments.len() as f64
            });
        let total_length: f64 = network.filaments.iter().map(|f| f.length).sum();
        let bm = config.model.boundary_model();
        let report = network.prune(bm)?.clone();
        let refined = self
            .refined
            .iter()
            .map(|(&sg, &f)| (sg, f * filament_length))
            .collect();
        let mesh = network.mesh_refined(
            &mikado_network::MeshOptions {
                model: bm,
                crosslinks: config.crosslinks,
                elements_per_segment: config.mesh.elements_per_segment,
                max_element_length: config.mesh.effective_max_length(filament_length),
                min_element_length: config.mesh.min_element_length(&config.material),
                grading: config.mesh.grading,
            },
            &refined,
        )?;
        if mesh.elements.is_empty() {
            return Err(BuildError::NotLoadBearing { report });
        }
        Ok(Prepared {
            config,
            network,
            mesh,
            filament_length,
            total_length,
            observers: self.observers,
            keep_states: self.keep_states,
        })
    }

    /// The set-up after [`prepare`](Self::prepare).
    fn finish(prepared: Prepared) -> Result<Simulation, BuildError> {
        let Prepared {
            config,
            network,
            mesh,
            filament_length,
            total_length,
            observers,
            keep_states,
        } = prepared;
        let [lx0, ly0] = mesh.box_size;
        let reference = mikado_liquid::ReferenceBox::new(lx0, ly0)?;

        // Which macro DOFs are unknowns (`Loading::macro_set`), and, with the incompressible
        // liquid, which box DOF its area constraint eliminates (`mikado_liquid::prepare_loading`).
        let plan = IncompressiblePlan::new(&config, [lx0, ly0], reference)?;
        let dependent = plan.constraint.map(|c| c.dependent());
        let mut pb = NetworkProblem::builder(&mesh, config.material.section())
            .macros(plan.macros)
            .filament_length(filament_length)
            .axial_strain(config.mesh.axial_strain);
        // The liquid crate builds the liquid (and checks `f = N L D/(lx0 ly0) < 1`).
        let liquid = config
            .liquid
            .spec()
            .build(total_length, reference)
            .map_err(|e| liquid_error(e, config.liquid.diameter(), total_length, lx0 * ly0))?;
        let area_fraction = match &liquid {
            mikado_liquid::Liquid::Penalty(p) => p.area_fraction(),
            mikado_liquid::Liquid::Incompressible(l) => l.area_fraction().unwrap_or(0.0),
            _ => 0.0,
        };
        if let Some(term) = liquid.macro_term() {
            pb = pb.macro_term(term);
        }
        if let Some(c) = plan.constraint {
            pb = pb.macro_constraint(c.boxed());
        }
        let mut problem = pb.build()?;
        // The branch of every chord rotation follows the converged states from the start
        // (`NetworkProblem::update_branches`).
        problem.update_branches(&problem.zero_state());
        let mut system = System::new(
            &problem,
            linear_solver(config.solver.effective_linear_solver()),
        )?;
        system.set_parallel(config.solver.parallel_assembly);
        let x0 = problem.zero_state();
        let force = vec![0.0; problem.n_dofs()];
        let (path, schedule) = stage_path(&config.stages[0], &problem, [0.0; 3], &force)?;
        let mut stepper = Stepper::new(
            system,
            nonlinear_solver(&config),
            x0,
            config.stages[0].name.clone(),
            Box::new(path),
            schedule,
        )?;
        stepper.settings.max_cuts = config.solver.max_step_cuts;
        stepper.settings.max_continuations = config.solver.max_continuations;
        stepper.settings.predictor = config.solver.predictor.to_solve();
        stepper.settings.predictor_guard = config.solver.predictor_guard;
        if config.solver.max_step_cuts == 0 {
            stepper.settings.min_step_fraction = 1.0;
        }
        let readout = Readout::of(
            &problem,
            stepper.state(),
            config.material.ea,
            filament_length,
        )?;
        Ok(Simulation {
            config,
            network,
            mesh,
            problem,
            stepper,
            results: Results::default(),
            stage: 0,
            stage_reached: false,
            step: 0,
            filament_length,
            area_fraction,
            dependent,
            axis_bcs: plan.axis_bcs,
            observers,
            stage_start: [0.0; 3],
            nodal_forces: Vec::new(),
            force,
            keep_states,
            readout,
        })
    }
}

/// Why [`SimulationBuilder::moduli`] gave no moduli: the set-up or the moduli themselves.
#[derive(Debug, thiserror::Error)]
pub enum ModuliSetupError {
    /// The options or the network (what [`SimulationBuilder::build`] would refuse).
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The moduli (a mechanism, a state that does not fit, the linear algebra).
    #[error(transparent)]
    Moduli(#[from] mikado_rve::ModuliError),
}

/// What [`SimulationBuilder::prepare`] gives: the validated options, the pruned network and
/// its mesh.
struct Prepared {
    config: Config,
    network: Network,
    mesh: Mesh,
    filament_length: f64,
    total_length: f64,
    observers: Vec<Box<dyn Observer + Send>>,
    keep_states: bool,
}

/// The network problem of [`Simulation::moduli`]: the mesh with `U12`, and for the RVE `U1`
/// and `U2` too, as unknowns, no liquid.
fn moduli_problem(
    config: &Config,
    mesh: &Mesh,
    filament_length: f64,
) -> Result<NetworkProblem, mikado_rve::RveError> {
    let mut macros = MacroSet::default();
    macros.set(MacroDof::U12, true);
    if config.model == Model::Rve {
        macros.set(MacroDof::U1, true);
        macros.set(MacroDof::U2, true);
    }
    NetworkProblem::builder(mesh, config.material.section())
        .macros(macros)
        .filament_length(filament_length)
        .axial_strain(config.mesh.axial_strain)
        .build()
}

fn liquid_error(
    e: mikado_liquid::LiquidError,
    diameter: f64,
    total_length: f64,
    area: f64,
) -> BuildError {
    let f = total_length * diameter / area;
    if f >= 1.0 {
        BuildError::AreaFraction {
            diameter,
            fraction: f,
        }
    } else {
        BuildError::LiquidSetup(e)
    }
}

/// The linear solver of `kind`. The defaults ([`LinearSolverKind::default_for`]): Cholesky
/// `LLᵀ` for Newton (which shifts the tangent until it is positive definite) and FIRE (whose mass
/// matrix is the tangent shifted the same way, and whose polish is a Newton solve), and `LDLᵀ`
/// for the incremental scheme, which has no shift: its one solve per step must go through the
/// indefinite tangent of a network with buckled filaments (with `LLᵀ` the built-in example
/// stopped at step 3 with a failed pivot).
fn linear_solver(kind: LinearSolverKind) -> Box<dyn LinearSolver> {
    match kind {
        LinearSolverKind::Ldlt => Box::new(FaerLdlt::new()),
        LinearSolverKind::Llt => Box::new(FaerLlt::new()),
    }
}

fn nonlinear_solver(config: &Config) -> Box<dyn NonlinearSolver> {
    let s = &config.solver;
    let newton = NewtonSettings {
        max_iterations: s.max_iterations,
        residual_tol: s.tolerance,
        globalisation: s.globalisation,
        retraction: s.retraction,
        backtrack_floor: s.backtrack_floor,
        relaxation: s.relaxation,
        patches: s.patches,
        relaxation_threshold: s.relaxation_threshold,
        relax_before_corrections: s.relax_before_corrections,
        shift_reach: s.shift_reach,
        ..NewtonSettings::default()
    };
    match s.kind {
        SolverKind::Newton => Box::new(Newton::new(newton)),
        SolverKind::Incremental => Box::new(Incremental::new()),
        SolverKind::Fire | SolverKind::FireNewton => Box::new(Fire::new(FireSettings {
            max_iterations: s.max_iterations.saturating_mul(2000),
            // FIRE's own test is absolute (relative to EA): 1e-2 of the tolerance, 1e-8 EA for
            // the default, where its curve agrees with Newton's to 1e-5 (see SolverOptions).
            residual_tol: 1e-2 * s.tolerance,
            polish: (s.kind == SolverKind::FireNewton).then(|| newton.clone()),
            ..FireSettings::default()
        })),
    }
}

/// The rve stage for `stage` started at macro values `start`, as a load path, with the dead
/// external force `force` (per unknown, force units) throughout.
/// The `mikado-rve` stage of a facade stage started at `start = [U1, U2, U12]` in a box of
/// reference size `[lx0, ly0]`: strain targets become displacement targets (see the
/// [stage module](crate::stage)); a force-free DOF, and one `is_dependent` says is eliminated by a
/// constraint, is `Free`; a DOF without a target is held.
fn rve_stage(
    stage: &Stage,
    [lx0, ly0]: [f64; 2],
    start: [f64; 3],
    is_dependent: impl Fn(MacroDof) -> bool,
) -> mikado_rve::Stage {
    let mut targets = [MacroTarget::Hold; 3];
    let mut end = start;
    for (i, (q, l0)) in [(MacroDof::U1, lx0), (MacroDof::U2, ly0)]
        .into_iter()
        .enumerate()
    {
        let s = stage.spec(q);
        targets[i] = if s.free || is_dependent(q) {
            MacroTarget::Free
        } else if let Some(eps) = s.target {
            end[i] = l0 * eps.exp_m1();
            MacroTarget::Prescribed(end[i])
        } else {
            MacroTarget::Hold
        };
    }
    let s12 = stage.spec(MacroDof::U12);
    targets[2] = if s12.free {
        MacroTarget::Free
    } else if let Some(g) = s12.target {
        end[2] = g * (ly0 + end[1]);
        MacroTarget::Prescribed(end[2])
    } else {
        MacroTarget::Hold
    };
    mikado_rve::Stage::new(stage.name.clone(), stage.steps, targets)
}

/// The macro unknowns of a configuration and, with the incompressible liquid, its elimination:
/// `mikado_rve::Loading::macro_set` of the stages, rewritten by
/// `mikado_liquid::prepare_loading` (which picks the eliminated box DOF for all stages).
struct IncompressiblePlan {
    macros: MacroSet,
    constraint: Option<mikado_liquid::AreaConstraint>,
    axis_bcs: Vec<(mikado_liquid::AxisBc, mikado_liquid::AxisBc)>,
}

impl IncompressiblePlan {
    fn new(
        config: &Config,
        reference_box: [f64; 2],
        reference: mikado_liquid::ReferenceBox,
    ) -> Result<IncompressiblePlan, BuildError> {
        // The targets' values matter only through being non-zero (macro set) and, for U1 and
        // U2, through the prescribed box edges (the liquid's checks), neither of which depends
        // on the stage start.
        let loading = mikado_rve::Loading {
            stages: config
                .stages
                .iter()
                .map(|s| rve_stage(s, reference_box, [0.0; 3], |_| false))
                .collect(),
        };
        if !matches!(config.liquid, Liquid::Incompressible { .. }) {
            return Ok(IncompressiblePlan {
                macros: loading.macro_set(),
                constraint: None,
                axis_bcs: Vec::new(),
            });
        }
        let out = mikado_liquid::prepare_loading(&loading, reference).map_err(|e| match e {
            mikado_liquid::LiquidError::IncompatibleStages {
                first_dependent,
                second,
                second_dependent,
                ..
            } => BuildError::IncompressibleDependent {
                stage: second,
                name: config.stages[second].name.clone(),
                eliminated: first_dependent,
                wanted: second_dependent,
            },
            e => BuildError::LiquidSetup(e),
        })?;
        Ok(IncompressiblePlan {
            macros: out.macros,
            constraint: out.constraint,
            axis_bcs: out.axis_bcs,
        })
    }
}

fn stage_path(
    stage: &Stage,
    problem: &NetworkProblem,
    start: [f64; 3],
    force: &[f64],
) -> Result<(mikado_solve::LinearLoadPath, mikado_solve::Schedule), mikado_rve::RveError> {
    let map = problem.dof_map();
    let rve_stage = rve_stage(stage, map.reference_box(), start, |q| {
        map.macro_slot(q) == MacroSlot::Dependent
    });
    let loading = mikado_rve::Loading {
        stages: vec![rve_stage],
    };
    let (path, schedule) = loading.load_path(0, map, start)?;
    let path = if force.iter().any(|&f| f != 0.0) {
        path.with_force(force.to_vec(), force.to_vec())
            .map_err(|e| mikado_rve::RveError::InvalidStage {
                stage: 0,
                reason: format!("stage '{}': nodal forces: {e}", stage.name),
            })?
    } else {
        path
    };
    Ok((path, schedule))
}

/// A simulation in progress. See the [module docs](self).
pub struct Simulation {
    config: Config,
    network: Network,
    mesh: Mesh,
    problem: NetworkProblem,
    stepper: Stepper,
    results: Results,
    stage: usize,
    step: usize,
    filament_length: f64,
    area_fraction: f64,
    dependent: Option<MacroDof>,
    /// Each stage's `(U1, U2)` boundary conditions as given, for the incompressible liquid's
    /// pressure (`mikado_liquid::IncompressibleLoading::axis_bcs`; empty without it).
    axis_bcs: Vec<(mikado_liquid::AxisBc, mikado_liquid::AxisBc)>,
    observers: Vec<Box<dyn Observer + Send>>,
    /// The current stage reached its shear target `Γ = U12/ly` before its last scheduled step
    /// (a stage in which `ly` is not prescribed; see [`Stage::target`]).
    stage_reached: bool,
    /// `[U1, U2, U12]` at the start of the current stage.
    stage_start: [f64; 3],
    /// The nodal forces set by the host (units of EA), sorted by node.
    nodal_forces: Vec<(NodeId, [f64; 2])>,
    /// The same as a dead external force per unknown (force units).
    force: Vec<f64>,
    /// Whether records keep their state.
    keep_states: bool,
    /// The readings of the current state (see [`Readout`]).
    readout: Readout,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("config", &self.config)
            .field("problem", &self.problem)
            .field("stage", &self.stage)
            .field("step", &self.step)
            .finish_non_exhaustive()
    }
}

impl Simulation {
    /// Starts a builder for `network` (generated, loaded or built in code; it is pruned and
    /// meshed by `build`).
    pub fn builder(network: Network) -> SimulationBuilder {
        SimulationBuilder {
            network,
            config: Config::default(),
            observers: Vec::new(),
            keep_states: true,
            refined: Default::default(),
            invalid: None,
        }
    }

    /// The validated configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The network, pruned for the boundary model.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// The mesh the problem was built on.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The network problem (expert tier: DOF map, energies, forces, virial stress, …).
    pub fn problem(&self) -> &NetworkProblem {
        &self.problem
    }

    /// The filament length `L` the reports are made dimensionless with (the generator's length,
    /// or the mean filament length of an imported network).
    pub fn filament_length(&self) -> f64 {
        self.filament_length
    }

    /// The network area fraction `f = N L D/(lx0 ly0)` (eq. 5.3), 0 without a liquid.
    pub fn area_fraction(&self) -> f64 {
        self.area_fraction
    }

    /// Results so far.
    pub fn results(&self) -> &Results {
        &self.results
    }

    /// Takes the results, leaving the simulation's empty.
    pub fn into_results(self) -> Results {
        self.results
    }

    /// Number of unknowns of the nonlinear system.
    pub fn n_unknowns(&self) -> usize {
        self.problem.n_dofs()
    }

    /// Total number of steps over all stages.
    pub fn total_steps(&self) -> usize {
        self.config.stages.iter().map(|s| s.steps).sum()
    }

    /// Steps done.
    pub fn steps_done(&self) -> usize {
        self.step
    }

    /// Whether every stage is done.
    pub fn is_finished(&self) -> bool {
        self.stage + 1 >= self.config.stages.len() && self.stage_done()
    }

    fn stage_done(&self) -> bool {
        self.stage_reached || self.stepper.is_finished()
    }

    /// Whether the current stage has reached its `Γ` target early: only a stage whose `ly` is
    /// not prescribed (U2 free, or eliminated by incompressibility) and that prescribes `U12`
    /// towards `Γ ≠ 0` ends on `Γ = U12/ly` itself (its `U12` schedule, `Γ · ly` at the stage
    /// start, would overshoot when the box contracts).
    fn gamma_reached(&self, gamma: f64) -> bool {
        let st = &self.config.stages[self.stage];
        let Some(target) = st.spec(MacroDof::U12).target else {
            return false;
        };
        let map = self.problem.dof_map();
        let ly_free = st.spec(MacroDof::U2).free
            || map.macro_slot(MacroDof::U2) == mikado_rve::MacroSlot::Dependent;
        if !ly_free || st.spec(MacroDof::U12).free || target == 0.0 {
            return false;
        }
        (gamma - target) * target.signum() >= -1e-12 * target.abs()
    }

    /// The current (last converged) unknowns.
    pub fn unknowns(&self) -> &[f64] {
        self.stepper.state()
    }

    /// `[U1, U2, U12]` now.
    pub fn macro_dofs(&self) -> [f64; 3] {
        self.readout.q
    }

    /// Current displacement `u` of a mesh node (network length units, `L` for a generated
    /// network; the total displacement, the affine part of the macroscopic strain included),
    /// `None` for an id beyond the mesh. A fixed node (pinned, clamped) has `u = 0`; a node on
    /// the unit cell's top plate moves with the plate.
    pub fn node_displacement(&self, node: NodeId) -> Option<[f64; 2]> {
        self.problem.node_displacement(self.stepper.state(), node)
    }

    /// Current position `X + u` of a mesh node (network length units, not wrapped into the
    /// periodic box), `None` for an id beyond the mesh.
    pub fn node_position(&self, node: NodeId) -> Option<[f64; 2]> {
        self.problem.node_position(self.stepper.state(), node)
    }

    /// Whether both displacement components of `node` are unknowns of the system (so that a
    /// nodal force can act on it): false for a node beyond the mesh, the pinned node of the
    /// periodic RVE, the unit cell's plate nodes and nodes on no element.
    pub fn is_free_node(&self, node: NodeId) -> bool {
        [Dof::Ux, Dof::Uy].into_iter().all(|d| {
            matches!(
                self.problem.dof_map().node_slot(node, d),
                Some(NodeSlot::Unknown(_))
            )
        })
    }

    /// The forces in every element now, in mesh element order (see [`ElementForces`] for units
    /// and signs).
    pub fn element_forces(&self) -> Vec<ElementForces> {
        let (ea, l) = (self.config.material.ea, self.filament_length);
        let x = self.stepper.state();
        // Read on demand (one pass over the elements, which a step does not need): the state
        // has the problem's length wherever it is set (checked by the readout then), and every
        // id below is in range, so no element is left out.
        (0..self.problem.n_elements())
            .filter_map(|e| {
                let id = ElementId::new(e);
                let b = self.problem.element_local(x, id).ok()?;
                Some(ElementForces {
                    element: id,
                    axial: b.axial_force / ea,
                    moment_a: b.moment_a / (ea * l),
                    moment_b: b.moment_b / (ea * l),
                })
            })
            .collect()
    }

    /// The energies now, in units of `EA·L` (the curve's `energy_*` columns).
    pub fn energy_split(&self) -> EnergySplit {
        let en = self.readout.report.energies;
        let scale = 1.0 / (self.config.material.ea * self.filament_length);
        EnergySplit {
            stretch: en.stretch * scale,
            bend: en.bend * scale,
            liquid: en.macro_term * scale,
        }
    }

    /// Sets a dead nodal force `[Fx, Fy]` on a free node, in units of `EA`, acting from the
    /// next step on (in every later stage too, until changed; `[0, 0]` removes it). Its
    /// potential is `−F·u`: a positive component pushes the node along the positive axis. In
    /// the periodic RVE the force acts on the node and all its periodic images alike (they
    /// share its unknowns). The curve's stresses stay those of the network (and the liquid),
    /// from the conjugate forces of the macroscopic DOFs; the net force is taken up by the fixed
    /// DOFs (the pinned node of the RVE, the unit cell's plates).
    ///
    /// Errors: a node beyond the mesh or not free ([`Simulation::is_free_node`]), a non-finite
    /// component.
    pub fn set_nodal_force(&mut self, node: NodeId, force: [f64; 2]) -> Result<(), StateError> {
        let n_nodes = self.mesh.nodes.len();
        if node.index() >= n_nodes {
            return Err(StateError::NodeOutOfRange { node, n_nodes });
        }
        if !self.is_free_node(node) {
            return Err(StateError::NotFree(node));
        }
        if !force.iter().all(|f| f.is_finite()) {
            return Err(StateError::NonFiniteForce { node, force });
        }
        let mut forces = self.nodal_forces.clone();
        match forces.binary_search_by_key(&node, |&(n, _)| n) {
            Ok(k) if force == [0.0, 0.0] => {
                forces.remove(k);
            }
            Ok(k) => forces[k].1 = force,
            Err(_) if force == [0.0, 0.0] => {}
            Err(k) => forces.insert(k, (node, force)),
        }
        self.install_forces(forces)?;
        let memory = self.stepper.memory();
        let x = self.stepper.state().to_vec();
        self.reinstall_stage(&x, &memory)
    }

    /// The nodal forces in effect (units of EA), sorted by node.
    pub fn nodal_forces(&self) -> &[(NodeId, [f64; 2])] {
        &self.nodal_forces
    }

    /// Sets the nodal forces and their vector per unknown (forces checked by the caller).
    fn install_forces(&mut self, forces: Vec<(NodeId, [f64; 2])>) -> Result<(), StateError> {
        let ea = self.config.material.ea;
        let mut f = vec![0.0; self.problem.n_dofs()];
        for &(node, v) in &forces {
            for (d, value) in [Dof::Ux, Dof::Uy].into_iter().zip(v) {
                let i = self
                    .problem
                    .dof_map()
                    .node_unknown(node, d)
                    .ok_or(StateError::NotFree(node))?;
                f[i] += value * ea;
            }
        }
        self.nodal_forces = forces;
        self.force = f;
        Ok(())
    }

    /// Re-installs the current stage's load path (from its start, with the current forces) and
    /// puts the stepper back at `x` with `memory`.
    fn reinstall_stage(&mut self, x: &[f64], memory: &StepperMemory) -> Result<(), StateError> {
        let stage = &self.config.stages[self.stage];
        let (path, schedule) = stage_path(stage, &self.problem, self.stage_start, &self.force)?;
        self.stepper
            .set_stage(stage.name.clone(), Box::new(path), schedule)?;
        self.stepper.restore(x, memory)?;
        Ok(())
    }

    /// Appends a stage that starts from wherever the simulation stands when it is reached: at
    /// once if every earlier stage is done, also after the last stage has finished (the next
    /// [`Simulation::step`] then begins it). Validated like the builder's stages, and against the
    /// built problem: a stage may only free or drive to a non-zero target a macroscopic DOF that
    /// is an unknown here ([`BuildError::StageNeedsUnknown`]), and with an incompressible liquid it
    /// must free the box DOF already eliminated ([`BuildError::IncompressibleDependent`]).
    pub fn push_stage(&mut self, stage: Stage) -> Result<(), BuildError> {
        let mut config = self.config.clone();
        config.stages.push(stage);
        config.validate()?;
        let index = config.stages.len() - 1;
        let stage = &config.stages[index];
        for q in MacroDof::ALL {
            let spec = stage.spec(q);
            let needs = spec.free || spec.target.is_some_and(|t| t != 0.0);
            let modelled = self.problem.dof_map().macro_slot(q) != MacroSlot::Zero;
            if needs && !modelled {
                return Err(BuildError::StageNeedsUnknown {
                    stage: index,
                    name: stage.name.clone(),
                    dof: q,
                });
            }
        }
        // The liquid plans the elimination for all stages again: it must be the one built.
        let [lx0, ly0] = self.problem.dof_map().reference_box();
        let plan = IncompressiblePlan::new(
            &config,
            [lx0, ly0],
            mikado_liquid::ReferenceBox::new(lx0, ly0)?,
        )?;
        if let Some(wanted) = plan.constraint.map(|c| c.dependent()) {
            if self.dependent != Some(wanted) {
                // No box DOF is eliminated: the area constraint was not built.
                return Err(BuildError::StageNeedsUnknown {
                    stage: index,
                    name: stage.name.clone(),
                    dof: wanted,
                });
            }
        }
        // A dry run of the load path catches what the rve loading rejects.
        stage_path(stage, &self.problem, self.macro_dofs(), &self.force)?;
        self.axis_bcs = plan.axis_bcs;
        self.config = config;
        Ok(())
    }

    /// Puts the simulation back at a saved `state` (from [`Simulation::state`] or a
    /// [`StepRecord`] of this simulation): the unknowns, the stage, the step counters, the load
    /// parameter, the nodal forces in effect then, the stepper's sub-step size and secant
    /// history and the solver's memory; the results are cut back to the records up to
    /// `state.step`. The next [`Simulation::step`] then does bit for bit what followed the state
    /// (same solver options assumed; a state saved under another nonlinear solver kind is
    /// refused when its solver memory does not fit, [`StateError::Solve`]). Stages pushed since
    /// stay.
    ///
    /// Errors (the simulation is unchanged): a state without memory
    /// ([`StateError::NoMemory`]), of the wrong length or not finite, of a stage or step that
    /// does not exist here, or with forces on nodes that are not free.
    pub fn restore(&mut self, state: &State) -> Result<(), StateError> {
        let memory = state.memory.as_ref().ok_or(StateError::NoMemory)?;
        let n = self.problem.n_dofs();
        if state.x.len() != n {
            return Err(StateError::Length {
                got: state.x.len(),
                expected: n,
            });
        }
        if let Some((index, &value)) = state.x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(StateError::NonFinite { index, value });
        }
        let stage_steps = self.config.stages.get(state.stage).map(|s| s.steps);
        if stage_steps.is_none_or(|steps| state.stage_step > steps) {
            return Err(StateError::NoSuchStep {
                stage: state.stage,
                stage_step: state.stage_step,
                n_stages: self.config.stages.len(),
                stage_steps,
            });
        }
        for &(node, force) in &memory.nodal_forces {
            if !self.is_free_node(node) {
                return Err(if node.index() >= self.mesh.nodes.len() {
                    StateError::NodeOutOfRange {
                        node,
                        n_nodes: self.mesh.nodes.len(),
                    }
                } else {
                    StateError::NotFree(node)
                });
            }
            if !force.iter().all(|f| f.is_finite()) {
                return Err(StateError::NonFiniteForce { node, force });
            }
        }
        if let Some((index, &value)) = memory
            .stage_start
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(StateError::NonFinite { index, value });
        }
        // Checked: from here on nothing fails but the stepper's own checks, which leave the
        // stepper's state unchanged; the previous stage is re-installed if they fail.
        let saved = (
            self.stage,
            self.stage_start,
            self.nodal_forces.clone(),
            self.force.clone(),
            self.stepper.memory(),
            self.stepper.state().to_vec(),
        );
        self.install_forces(memory.nodal_forces.clone())?;
        self.stage = state.stage;
        self.stage_start = memory.stage_start;
        if let Err(e) = self.reinstall_stage(&state.x, &memory.stepper) {
            let (stage, start, forces, force, mem, x) = saved;
            self.stage = stage;
            self.stage_start = start;
            self.nodal_forces = forces;
            self.force = force;
            let _ = self.reinstall_stage(&x, &mem);
            return Err(e);
        }
        self.step = state.step;
        self.stage_reached = memory.stage_reached;
        if memory.branches.is_empty() || !self.problem.set_branches(&memory.branches) {
            self.problem.update_branches(&state.x);
        }
        self.refresh_readout()?;
        let keep = self
            .results
            .steps
            .iter()
            .take_while(|r| r.row.step <= state.step)
            .count();
        self.results.steps.truncate(keep);
        Ok(())
    }

    /// Sets one macro DOF between steps: a force-free one starts the next step from this value.
    /// Errors: the DOF is not an unknown ([`StateError::NotAnUnknown`]), or it is prescribed in
    /// the current stage ([`StateError::Prescribed`]: its load path sets it; change the load
    /// with [`Simulation::push_stage`]); a non-finite value.
    pub fn set_macro_dof(&mut self, dof: MacroDof, value: f64) -> Result<(), StateError> {
        let i = self
            .problem
            .macro_unknown(dof)
            .ok_or(StateError::NotAnUnknown(dof))?;
        if self.stepper.load_path().prescribed().contains(&i) {
            return Err(StateError::Prescribed(dof));
        }
        if !value.is_finite() {
            return Err(StateError::NonFinite { index: i, value });
        }
        self.stepper.state_mut()[i] = value;
        self.refresh_readout()
    }

    /// The current state as `mikado-post`'s owned state (read with the state).
    pub(crate) fn current_owned_state(&self) -> &mikado_post::OwnedState {
        &self.readout.owned
    }

    /// Reads the current state again into [`Readout`] (after the state changed).
    fn refresh_readout(&mut self) -> Result<(), StateError> {
        self.readout = Readout::of(
            &self.problem,
            self.stepper.state(),
            self.config.material.ea,
            self.filament_length,
        )?;
        Ok(())
    }

    /// Replaces the unknowns between steps (e.g. to perturb the state). Length and finiteness
    /// are checked.
    pub fn set_unknowns(&mut self, x: &[f64]) -> Result<(), StateError> {
        crate::post::check_x(self, x)?;
        self.stepper.state_mut().copy_from_slice(x);
        self.problem.update_branches(x);
        self.refresh_readout()
    }

    /// Replaces the solver choice and tolerances between steps (validated like `build`). The
    /// state, the pattern and the factorisation's analysis are kept.
    pub fn set_solver_options(&mut self, options: crate::SolverOptions) -> Result<(), BuildError> {
        let mut config = self.config.clone();
        config.solver = options;
        config.validate()?;
        let linear = options.effective_linear_solver();
        if linear != self.config.solver.effective_linear_solver() {
            self.stepper
                .system_mut()
                .set_linear_solver(linear_solver(linear))?;
        }
        self.stepper
            .system_mut()
            .set_parallel(options.parallel_assembly);
        self.stepper.set_solver(nonlinear_solver(&config));
        self.stepper.settings.max_cuts = options.max_step_cuts;
        self.stepper.settings.max_continuations = options.max_continuations;
        self.stepper.settings.predictor = options.predictor.to_solve();
        self.stepper.settings.predictor_guard = options.predictor_guard;
        self.stepper.settings.min_step_fraction = if options.max_step_cuts == 0 {
            1.0
        } else {
            mikado_solve::StepperSettings::default().min_step_fraction
        };
        self.config = config;
        Ok(())
    }

    /// The current state, to save (serde) and later [`Simulation::restore`] (or
    /// [`Simulation::set_unknowns`]) from.
    pub fn state(&self) -> State {
        State {
            x: self.stepper.state().to_vec(),
            macro_dofs: self.macro_dofs(),
            stage: self.stage,
            stage_step: self.stepper.next_step() - 1,
            step: self.step,
            memory: Some(self.memory()),
        }
    }

    fn memory(&self) -> StateMemory {
        StateMemory {
            stage_start: self.stage_start,
            stage_reached: self.stage_reached,
            nodal_forces: self.nodal_forces.clone(),
            stepper: self.stepper.memory(),
            branches: self.problem.branches(),
        }
    }

    /// The largest local end rotation `|φ|` (radians, from the element chord) over the mesh now:
    /// whether the mesh resolves the deformation (see
    /// [`NetworkProblem::max_local_rotation`](mikado_rve::NetworkProblem::max_local_rotation);
    /// refine with a smaller `max_element_fraction` when it exceeds ≈ 1).
    pub fn max_local_rotation(&self) -> f64 {
        // On demand, like `element_forces` (the state's length is the problem's).
        self.problem
            .max_local_rotation(self.stepper.state())
            .map_or(0.0, |(m, _)| m)
    }

    /// The fraction of elements (0..=1) whose end rotation from the chord exceeds `threshold`
    /// radians now. On the built-in example at Γ = 0.5, one element per segment has 7.1 % of its
    /// elements beyond 1 rad (and τ̄ 16 % above a 4× finer mesh), the 0.1 L mesh 2.2 %
    /// (τ̄ within 3 %), the default 0.025 L mesh 0.03 %. `None` for a `threshold` that is NaN or negative.
    pub fn fraction_rotated_beyond(&self, threshold: f64) -> Option<f64> {
        self.problem
            .fraction_rotated_beyond(self.stepper.state(), threshold)
            .ok()
    }

    /// Network part of the stress `[σ̄1, σ̄2, τ̄]` now (dimensionless), without the liquid.
    pub fn network_stress(&self) -> [f64; 3] {
        let s = self.readout.network_stress_bar;
        [s.sigma1, s.sigma2, s.tau]
    }

    /// The discrete orientation distribution function (thesis eq. 6.1–6.3) of the element chords
    /// in state `x` (e.g. a [`StepRecord`]'s `state.x`): the chord angles, taken modulo π, in
    /// `bins` equal bins over `[0, π)`, each element counted once; `D_k = n_k / (2 N Δφ)` so that,
    /// continued π-periodically, `Σ_{[0, 2π)} D Δφ = 1` (eq. 6.3). This is half of
    /// `mikado-post`'s count-weighted DODF ([`mikado_post::orientation::dodf`], normalised over
    /// `[0, π)` as in the snapshot files), which it is computed from. Errors if `x` does not fit,
    /// `bins` is 0, or an element's chord has zero length.
    pub fn dodf(&self, x: &[f64], bins: usize) -> Result<Vec<f64>, StateError> {
        let state = self.deformed_state_at(x)?;
        let bins =
            mikado_post::orientation::AngleBins::new(bins).map_err(|_| StateError::ZeroBins)?;
        let view = state.view(self.mesh())?;
        let d = mikado_post::orientation::dodf(&view, bins, Default::default())?;
        Ok(d.count.into_iter().map(|v| 0.5 * v).collect())
    }

    /// The curve row of the state read into `readout`. Errors: the incompressible liquid's
    /// pressure is not defined there ([`ReportError::Liquid`]).
    fn row(
        &self,
        readout: &Readout,
        iterations: usize,
        residual: f64,
    ) -> Result<CurveRow, ReportError> {
        let p = &self.problem;
        let q = readout.q;
        let [lx, ly] = readout.box_size;
        if !(lx > 0.0 && ly > 0.0) {
            let l = self.filament_length;
            return Err(ReportError::Collapsed {
                lx: lx / l,
                ly: ly / l,
            });
        }
        // Stress, network stress, energies and strains from one gradient-only pass.
        let report = &readout.report;
        let strains = report.strains;
        let l = self.filament_length;
        let ea = self.config.material.ea;
        let mut stress = report.stress;
        if self.dependent.is_some() {
            // The incompressible liquid's pressure, the multiplier that holds the dependent box
            // DOF (`mikado_liquid::incompressible_pressure`, from the network's conjugate
            // forces); 0 in a stage that prescribes or holds both box DOFs (the box is held
            // from outside, the pressure is indeterminate).
            let [lx0, ly0] = p.dof_map().reference_box();
            let f = report.network_conjugate_forces;
            let (u1, u2) = self.axis_bcs[self.stage];
            // The liquid rejects a collapsed box and forces that are not finite: the total is
            // then not defined, and the step fails with that error.
            let reference = mikado_liquid::ReferenceBox::new(lx0, ly0)?;
            let liquid =
                mikado_liquid::incompressible_pressure(q, reference, [f[0], f[1]], u1, u2)?;
            let [s1, s2, _] = liquid.add_to([0.0; 3]);
            let net = report.network_stress;
            stress.sigma1 = net.sigma1 + s1;
            stress.sigma2 = net.sigma2 + s2;
        }
        let s = stress.dimensionless(l, ea)?;
        let en = report.energies;
        let e_scale = 1.0 / (ea * l);
        Ok(CurveRow {
            stage: self.config.stages[self.stage].name.clone(),
            step: self.step,
            gamma: strains.gamma,
            eps1: strains.eps1,
            eps2: strains.eps2,
            u1: q[0] / l,
            u2: q[1] / l,
            u12: q[2] / l,
            lx: lx / l,
            ly: ly / l,
            sigma1: s.sigma1,
            sigma2: s.sigma2,
            tau: s.tau,
            energy_stretch: en.stretch * e_scale,
            energy_bend: en.bend * e_scale,
            energy_liquid: en.macro_term * e_scale,
            newton_iterations: iterations,
            residual,
            differential_modulus: None,
        })
    }

    /// The differential shear modulus `dτ̄/dΓ` at the current (converged) state under the
    /// current stage's boundary conditions (see [`CurveRow::differential_modulus`]), from the
    /// tangent condensed on the prescribed unknowns. `None` when the stage does not prescribe
    /// `U12` or the tangent cannot be factorised there.
    fn differential_modulus(&mut self) -> Option<f64> {
        let p = &self.problem;
        let i12 = p.macro_unknown(MacroDof::U12)?;
        if !self.stepper.system().is_prescribed(i12) {
            return None;
        }
        let watch: Vec<usize> = MacroDof::ALL
            .iter()
            .filter_map(|&q| p.macro_unknown(q))
            .collect();
        let c = self.stepper.condensed_stiffness(p, &watch).ok()?;
        let x = self.stepper.state();
        let s = c.get(i12, i12)?;
        let dq = p
            .macro_rate(x, &|i| c.response_of(i, i12).unwrap_or(0.0))
            .ok()?;
        let q = self.readout.q;
        let f12 = self.readout.report.conjugate_forces[2];
        let [lx, ly] = self.readout.box_size;
        let dtau = s / lx - f12 * dq[0] / (lx * lx);
        let dgamma = dq[2] / ly - q[2] * dq[1] / (ly * ly);
        let k = dtau / dgamma * self.filament_length / self.config.material.ea;
        (dgamma != 0.0 && k.is_finite()).then_some(k)
    }

    /// The linear moduli `shear_modulus`, `c11`, `c22`, `c12`, `c16`, `c26` and `bulk_modulus`
    /// of the network at the current state (the reference state before the first step, or the
    /// last converged one), dimensionless (units of `EA/L`), straight from the Hessian: the
    /// tangent condensed on the macro DOFs `U1, U2, U12` (one factorisation, three solves; the
    /// formulas in [`mikado_rve::moduli`]). The shear modulus is `c66 = dτ̄/dΓ` at a fixed box.
    ///
    /// The network alone: a liquid cell is not included. The RVE gets all of `U1, U2, U12` as
    /// unknowns whatever the stages model; the unit cell shears only, so only
    /// `shear_modulus` (from the top plate's conjugate force, eq. 4.13) is defined and the
    /// other entries are `None`. A part that can move freely (a zero-energy mode among the node
    /// DOFs and rotations) is [`ModuliError::Mechanism`](mikado_rve::ModuliError::Mechanism),
    /// naming the unknown ([`Simulation::locate`] gives its node); a network floppy
    /// macroscopically has [`Moduli::zero_modes`](mikado_rve::Moduli::zero_modes) > 0 and
    /// modulus 0 in those directions.
    pub fn moduli(&self) -> Result<mikado_rve::Moduli, mikado_rve::ModuliError> {
        let full = moduli_problem(&self.config, &self.mesh, self.filament_length)?;
        // Same node and rotation numbering (the macro unknowns come last in both maps).
        let x = self.stepper.state();
        let q = self.readout.q;
        let mut y = full.zero_state();
        let (old, new) = (self.problem.dof_map(), full.dof_map());
        let mut k = 0;
        for (i, u) in new.unknowns().iter().enumerate() {
            match u {
                mikado_rve::Unknown::Macro(d) => y[i] = q[d.index()],
                _ => {
                    while matches!(old.unknown(k), Some(mikado_rve::Unknown::Macro(_))) {
                        k += 1;
                    }
                    if old.unknown(k) != Some(*u) {
                        return Err(mikado_rve::ModuliError::Solve(format!(
                            "the state does not map onto the moduli problem at unknown {i} ({u})"
                        )));
                    }
                    y[i] = x[k];
                    k += 1;
                }
            }
        }
        let m = mikado_rve::linear_moduli(&full, &y, Box::new(FaerLlt::new()))?;
        Ok(m.dimensionless(self.filament_length, self.config.material.ea)?)
    }

    /// Advances one load step. `Ok(None)` when every stage is done; `Ok(Some(record))` after a
    /// converged step; `Err` when the step failed (the state and results stay at the last
    /// converged step).
    pub fn step(&mut self) -> Result<Option<&StepRecord>, StepFailure> {
        self.step_observed(&mut NoObserver)
    }

    /// The node and DOF of global unknown `equation` (see [`StepFailure::at`]).
    pub fn locate(&self, equation: usize) -> Option<(mikado_core::NodeId, mikado_core::Dof)> {
        use mikado_rve::Unknown;
        match self.problem.dof_map().unknown(equation)? {
            Unknown::Node(n, d) | Unknown::ImageNode(n, _, d) => Some((n, d)),
            Unknown::Rotation(r) | Unknown::ImageRotation(r, _) => {
                self.mesh().elements.iter().find_map(|e| {
                    (0..2)
                        .find(|&k| e.rotations[k] == r)
                        .map(|k| (e.nodes[k], mikado_core::Dof::Rz))
                })
            }
            _ => None,
        }
    }

    fn step_observed(
        &mut self,
        observer: &mut dyn Observer,
    ) -> Result<Option<&StepRecord>, StepFailure> {
        if self.stage_done() && self.stage + 1 >= self.config.stages.len() {
            return Ok(None);
        }
        // Where to go back to should the converged state not be reportable.
        let before = self.state();
        if self.stage_done() {
            let start = self.macro_dofs();
            let next = self.stage + 1;
            let stage = &self.config.stages[next];
            let fail = |reason: String| StepFailure {
                stage: stage.name.clone(),
                stage_index: next,
                stage_step: 1,
                step: self.step + 1,
                status: Status::InvalidInput(reason),
                iterations: 0,
                residual: f64::NAN,
                at: None,
            };
            let (path, schedule) = stage_path(stage, &self.problem, start, &self.force)
                .map_err(|e| fail(e.to_string()))?;
            self.stepper
                .set_stage(stage.name.clone(), Box::new(path), schedule)
                .map_err(|e| fail(e.to_string()))?;
            self.stage = next;
            self.stage_start = start;
            self.stage_reached = false;
        }
        let mut adapter = IterAdapter {
            outer: observer,
            inner: &mut self.observers,
        };
        let report = self.stepper.step(&self.problem, &mut adapter);
        let ea = self.config.material.ea;
        let residual = report.outcome.residual_norm / ea;
        if !report.is_success() {
            let at = match report.status {
                Status::SingularTangent { equation } => self.locate(equation),
                _ => None,
            };
            return Err(StepFailure {
                stage: report.stage.clone(),
                stage_index: self.stage,
                stage_step: report.step,
                step: self.step + 1,
                iterations: report.iterations,
                residual,
                status: report.status.clone(),
                at,
            });
        }
        self.step += 1;
        // Chord rotations are taken near their converged values from now on.
        self.problem.update_branches(self.stepper.state());
        let read = Readout::of(
            &self.problem,
            self.stepper.state(),
            ea,
            self.filament_length,
        )
        .map_err(ReportError::from)
        .and_then(|readout| {
            let row = self.row(&readout, report.iterations, residual)?;
            Ok((readout, row))
        });
        let (readout, mut row) = match read {
            Ok(read) => read,
            Err(e) => {
                let stage_index = self.stage;
                self.step = before.step;
                let mut reason = format!("the converged state could not be reported: {e}");
                if let Err(back) = self.restore(&before) {
                    reason.push_str(&format!(
                        "; going back to the previous state failed: {back}"
                    ));
                }
                return Err(StepFailure {
                    stage: report.stage.clone(),
                    stage_index,
                    stage_step: report.step,
                    step: before.step + 1,
                    iterations: report.iterations,
                    residual,
                    status: Status::InvalidInput(reason),
                    at: None,
                });
            }
        };
        self.readout = readout;
        row.differential_modulus = self.differential_modulus();
        self.stage_reached = self.gamma_reached(row.gamma);
        let (x, memory) = if self.keep_states {
            (self.stepper.state().to_vec(), Some(self.memory()))
        } else {
            (Vec::new(), None)
        };
        let record = StepRecord {
            polish_iterations: report.outcome.polish_iterations,
            factorisations: report.factorisations,
            row,
            state: State {
                x,
                macro_dofs: self.macro_dofs(),
                stage: self.stage,
                stage_step: report.step,
                step: self.step,
                memory,
            },
        };
        for o in &mut self.observers {
            o.on_step(&record);
        }
        self.results.steps.push(record);
        Ok(self.results.steps.last())
    }

    /// Runs every remaining step, calling `observer` after each. Stops early (with `Ok`) when the
    /// observer returns `false`.
    pub fn run(&mut self, observer: &mut dyn Observer) -> Result<&Results, StepFailure> {
        loop {
            let rec = match self.step_observed(observer)? {
                None => break,
                Some(r) => r.clone(),
            };
            if !observer.on_step(&rec) {
                break;
            }
        }
        Ok(&self.results)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in-size network with the incompressible liquid and a force-free box, so that
    /// the row computes the liquid's pressure.
    fn incompressible() -> Simulation {
        Simulation::builder(mikado_testkit::network(13.0, 2.5, 3))
            .bending_length(1e-2)
            .stage(Stage::simple_shear(0.1, 2).bc(crate::BcSet::Free))
            .liquid(Liquid::Incompressible { diameter: 1e-3 })
            .build()
            .unwrap()
    }

    /// Issue 12: where the incompressible liquid's pressure is not defined (network forces that
    /// are not finite, a collapsed box), the row once reported NaN total stresses. It is now the
    /// typed error the liquid gives, and a reportable state still gives finite stresses.
    #[test]
    fn an_undefined_liquid_pressure_is_a_typed_error_not_nan() {
        let sim = incompressible();
        assert!(
            sim.dependent.is_some(),
            "the area constraint eliminates a box DOF"
        );
        let row = sim.row(&sim.readout, 0, 0.0).unwrap();
        assert!(row.sigma1.is_finite() && row.sigma2.is_finite());
        let mut nan_force = sim.readout.clone();
        nan_force.report.network_conjugate_forces[0] = f64::NAN;
        let e = sim.row(&nan_force, 0, 0.0).unwrap_err();
        assert!(
            matches!(
                e,
                ReportError::Liquid(mikado_liquid::LiquidError::OutOfRange {
                    field: "F1_net",
                    ..
                })
            ),
            "{e}"
        );
        let mut collapsed = sim.readout.clone();
        collapsed.q[0] = -sim.mesh.box_size[0];
        let e = sim.row(&collapsed, 0, 0.0).unwrap_err();
        assert!(matches!(e, ReportError::Liquid(_)), "{e}");
    }

    /// A box that has collapsed through zero (lx < 0, as `bc = "free-x"` reached past Γ ≈ 0.7
    /// in a 3L box, writing `eps1 = NaN`) is not reportable, with or without the liquid.
    #[test]
    fn a_collapsed_box_is_a_typed_error_not_nan() {
        let sim = Simulation::builder(mikado_testkit::network(13.0, 2.5, 3))
            .bending_length(1e-2)
            .stage(Stage::simple_shear(0.1, 2).bc(crate::BcSet::FreeX))
            .build()
            .unwrap();
        assert!(sim.row(&sim.readout, 0, 0.0).unwrap().eps1.is_finite());
        let mut collapsed = sim.readout.clone();
        collapsed.box_size[0] = -0.04;
        let e = sim.row(&collapsed, 0, 0.0).unwrap_err();
        assert!(matches!(e, ReportError::Collapsed { .. }), "{e}");
        assert!(e.to_string().contains("collapsed"), "{e}");
    }

    /// A converged step whose state cannot be read (here a filament length made NaN behind the
    /// builder's back, so that `σ̄ = σ L/EA` is refused) fails typed and leaves the simulation
    /// at the step before: same unknowns, steps and results; with the length put back the next
    /// step is bit for bit the one a simulation that never failed takes.
    #[test]
    fn an_unreportable_step_fails_and_goes_back() {
        let reference = {
            let mut s = incompressible();
            s.step().unwrap();
            s.step().unwrap().unwrap().row.clone()
        };
        let mut sim = incompressible();
        sim.step().unwrap();
        let x = sim.unknowns().to_vec();
        let l = sim.filament_length;
        sim.filament_length = f64::NAN;
        let failure = sim.step().unwrap_err();
        assert!(
            matches!(&failure.status, Status::InvalidInput(m) if m.contains("could not be reported")),
            "{failure}"
        );
        assert_eq!(
            (failure.stage_index, failure.stage_step, failure.step),
            (0, 2, 2)
        );
        assert_eq!(sim.steps_done(), 1);
        assert_eq!(sim.results().steps.len(), 1);
        assert_eq!(sim.unknowns(), &x[..]);
        sim.filament_length = l;
        let row = sim.step().unwrap().unwrap().row.clone();
        assert_eq!(
            serde_json::to_string(&row).unwrap(),
            serde_json::to_string(&reference).unwrap()
        );
    }
}
