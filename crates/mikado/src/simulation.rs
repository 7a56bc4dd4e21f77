//! The simulation: a network, a boundary model and stages, advanced one load step at a time.
//!
//! [`Simulation::builder`] takes a [`Network`] and typed options (see [`SimulationBuilder`]);
//! [`SimulationBuilder::build`] validates them ([`BuildError`]), prunes and meshes the network
//! for the boundary model, sets up the DOF map and the [`NetworkProblem`] (`mikado-rve`), the
//! liquid (`mikado-liquid`) and the load stepper (`mikado-solve`). Then a host either calls
//! [`Simulation::step`] repeatedly, reading and changing the state in between, or
//! [`Simulation::run`] to the end. Each converged step appends a [`StepRecord`] (the state and
//! its [`CurveRow`]) to the [`Results`]; a failed step returns a [`StepFailure`] naming the stage,
//! the step and the reason and keeps every earlier record.
//!
//! # Stress with a liquid
//! The curve's stresses are totals, network plus liquid. With the penalty liquid the liquid's
//! conjugate forces are its energy gradient (eq. 5.4). With the incompressible liquid one box DOF
//! is eliminated (`lx ly = lx0 ly0`); its pressure is the multiplier `p` that holds the dependent
//! DOF, `p = σ_network` of that DOF (`F1/ly` for `U1`, `F2/lx` for `U2`), and the totals are
//! `σ1 − p`, `σ2 − p`; in a stage that prescribes both box sizes the pressure is indeterminate
//! (the box is held from outside) and is reported as 0. `energy_liquid` is the penalty energy,
//! and 0 for the incompressible liquid (it stores none). The network part alone is
//! [`Simulation::network_stress`].

use crate::config::{BuildError, Config};
use crate::curve::CurveRow;
use crate::options::{Liquid, Model, SolverKind};
use crate::stage::Stage;
use mikado_core::MacroDof;
use mikado_network::{Mesh, Network};
use mikado_rve::{MacroSet, MacroSlot, MacroTarget, NetworkProblem};
use mikado_solve::{
    FaerLdlt, FaerLlt, Fire, FireSettings, Incremental, IterationInfo, LinearSolver, Newton,
    NewtonSettings, NonlinearSolver, Problem, Status, Stepper, System,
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
}

/// Every converged step so far.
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
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("stage `{stage}` (index {stage_index}), step {stage_step} of the stage (step {step} overall) failed: {reason}{} after {iterations} iterations, residual {residual:e}", at_text(.at))]
pub struct StepFailure {
    /// Stage name.
    pub stage: String,
    /// Stage index (from 0).
    pub stage_index: usize,
    /// Step within the stage (from 1).
    pub stage_step: usize,
    /// Step over the whole simulation (from 1).
    pub step: usize,
    /// Why (the solver's status, as text).
    pub reason: String,
    /// Iterations spent on the step.
    pub iterations: usize,
    /// Last residual norm, relative to EA.
    pub residual: f64,
    /// The solver's status, typed (`InvalidInput` with the message when a stage could not be
    /// set up).
    pub status: Status,
    /// Where the failure sits, when the status names an equation (a singular tangent: look for
    /// a mechanism there): the node and its DOF, through the DOF map (a rotation reports the
    /// node of the element end it belongs to, as `Dof::Rz`). `None` for a macro DOF or when
    /// the status names no equation.
    pub at: Option<(mikado_core::NodeId, mikado_core::Dof)>,
}

fn at_text(at: &Option<(mikado_core::NodeId, mikado_core::Dof)>) -> String {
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
    #[error("state entry {index} = {value} is not finite")]
    NonFinite {
        /// Position.
        index: usize,
        /// Value.
        value: f64,
    },
    /// The macro DOF is not an unknown of this simulation (held at 0 throughout, or eliminated
    /// by the incompressible liquid).
    #[error("{0} is not an unknown of this simulation")]
    NotAnUnknown(MacroDof),
}

/// Sees every step of [`Simulation::run`] (and of [`Simulation::step`] for observers given to the
/// builder). Both methods have no-op defaults.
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
/// `EA = 1`, `l_b = 1e-3`, elements no longer than 0.1 L but not shorter than l_b (see
/// [`MeshOptions`](crate::MeshOptions)), no liquid, Newton with tolerance 1e-8, no stages (add at
/// least one).
pub struct SimulationBuilder {
    network: Network,
    config: Config,
    observers: Vec<Box<dyn Observer + Send>>,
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
    /// Bending length `l_b = √(EI/EA)`, keeping `EA`.
    pub fn bending_length(mut self, lb: f64) -> Self {
        self.config.material = crate::Material::from_bending_length(self.config.material.ea, lb);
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
    /// `Some(0.1)`: see [`MeshOptions`](crate::MeshOptions) for why.
    pub fn max_element_fraction(mut self, fraction: Option<f64>) -> Self {
        self.config.mesh.max_element_fraction = fraction;
        self
    }
    /// Shortest element that subdivision may create, in bending lengths (0: no floor). Default
    /// 1: see [`MeshOptions`](crate::MeshOptions) for why.
    pub fn min_element_bending_lengths(mut self, lengths: f64) -> Self {
        self.config.mesh.min_element_bending_lengths = lengths;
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
    /// Adds an observer called on every step and iteration.
    pub fn observer(mut self, o: Box<dyn Observer + Send>) -> Self {
        self.observers.push(o);
        self
    }

    /// Validates the options, prunes and meshes the network, and sets up the problem and the
    /// solver. Every inconsistency is a [`BuildError`] naming the field.
    pub fn build(self) -> Result<Simulation, BuildError> {
        let config = self.config;
        config.validate()?;
        let mut network = self.network;
        network
            .check()
            .map_err(|e| BuildError::Network(e.to_string()))?;
        if network.filaments.is_empty() {
            return Err(BuildError::Network("the network has no filaments".into()));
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
        network.prune(bm);
        let mesh = network
            .mesh(&mikado_network::MeshOptions {
                model: bm,
                crosslinks: config.crosslinks,
                elements_per_segment: config.mesh.elements_per_segment,
                max_element_length: config.mesh.effective_max_length(filament_length),
                min_element_length: config.mesh.min_element_length(&config.material),
            })
            .map_err(|e| BuildError::Network(e.to_string()))?;
        if mesh.elements.is_empty() {
            return Err(BuildError::Network(
                "no load-bearing part is left after pruning (density too low or box too small)"
                    .into(),
            ));
        }
        let [lx0, ly0] = mesh.box_size;
        let reference = mikado_liquid::ReferenceBox::new(lx0, ly0)
            .map_err(|e| BuildError::Network(e.to_string()))?;

        // Which macro DOFs are unknowns, and which is eliminated by incompressibility.
        let mut macros = MacroSet::default();
        for st in &config.stages {
            for q in MacroDof::ALL {
                let s = st.spec(q);
                if s.free || s.target.is_some_and(|t| t != 0.0) {
                    macros.set(q, true);
                }
            }
        }
        let mut dependent = None;
        if let Liquid::Incompressible { .. } = config.liquid {
            for (i, st) in config.stages.iter().enumerate() {
                let d = match (st.macro_dofs[0].free, st.macro_dofs[1].free) {
                    (true, false) => Some(MacroDof::U1),
                    (false, true) => Some(MacroDof::U2),
                    _ => None,
                };
                if let Some(d) = d {
                    match dependent {
                        Some(prev) if prev != d => {
                            return Err(BuildError::Setup(format!(
                                "stage {i} (`{}`): the incompressible liquid eliminates {prev} in an earlier stage and cannot eliminate {d} here; keep the same box DOF free in every stage",
                                st.name
                            )))
                        }
                        _ => dependent = Some(d),
                    }
                }
            }
            if dependent.is_none()
                && config
                    .stages
                    .iter()
                    .any(|s| s.bc_set() == crate::BcSet::Free)
            {
                dependent = Some(MacroDof::U2);
            }
            if let Some(d) = dependent {
                // The dependent DOF is not an unknown; the independent one must be.
                let ind = if d == MacroDof::U1 {
                    MacroDof::U2
                } else {
                    MacroDof::U1
                };
                macros.set(d, false);
                macros.set(ind, true);
            }
        }
        let mut pb = NetworkProblem::builder(&mesh, config.material.section())
            .macros(macros)
            .filament_length(filament_length);
        let mut area_fraction = 0.0;
        match config.liquid {
            Liquid::None => {}
            Liquid::Penalty {
                bulk_modulus,
                diameter,
            } => {
                let p = mikado_liquid::PenaltyLiquid::from_network(
                    bulk_modulus,
                    diameter,
                    total_length,
                    reference,
                )
                .map_err(|e| liquid_error(e, diameter, total_length, lx0 * ly0))?;
                area_fraction = p.area_fraction();
                pb = pb.macro_term(Box::new(p));
            }
            Liquid::Incompressible { diameter } => {
                area_fraction = total_length * diameter / (lx0 * ly0);
                if area_fraction >= 1.0 {
                    return Err(BuildError::AreaFraction {
                        diameter,
                        fraction: area_fraction,
                    });
                }
                match dependent {
                    Some(MacroDof::U1) => {
                        pb = pb.macro_constraint(
                            mikado_liquid::AreaConstraint::eliminate_u1(reference).boxed(),
                        )
                    }
                    Some(_) => {
                        pb = pb.macro_constraint(
                            mikado_liquid::AreaConstraint::eliminate_u2(reference).boxed(),
                        )
                    }
                    None => {}
                }
            }
        }
        let problem = pb.build().map_err(|e| BuildError::Setup(e.to_string()))?;
        let system = System::new(&problem, linear_solver(config.solver.kind))
            .map_err(|e| BuildError::Setup(e.to_string()))?;
        let x0 = problem.zero_state();
        let (path, schedule, _) = stage_path(&config.stages[0], &problem, [0.0; 3])?;
        let mut stepper = Stepper::new(
            system,
            nonlinear_solver(&config),
            x0,
            config.stages[0].name.clone(),
            Box::new(path),
            schedule,
        )
        .map_err(|e| BuildError::Setup(e.to_string()))?;
        stepper.settings.max_cuts = config.solver.max_step_cuts;
        stepper.settings.predictor = config.solver.predictor.to_solve();
        if config.solver.max_step_cuts == 0 {
            stepper.settings.min_step_fraction = 1.0;
        }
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
            observers: self.observers,
        })
    }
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
        BuildError::Setup(format!("liquid: {e}"))
    }
}

/// The linear solver of `kind`'s tangent: Cholesky `LLᵀ` for Newton (which shifts the tangent
/// until it is positive definite) and FIRE (whose mass matrix is the tangent shifted the same
/// way, and whose polish is a Newton solve), and
/// `LDLᵀ` for the incremental scheme, which has no shift: its one solve per step must go through
/// the indefinite tangent of a network with buckled filaments (with `LLᵀ` the built-in example
/// stopped at step 3 with a failed pivot).
fn linear_solver(kind: SolverKind) -> Box<dyn LinearSolver> {
    match kind {
        SolverKind::Incremental => Box::new(FaerLdlt::new()),
        SolverKind::Newton | SolverKind::Fire | SolverKind::FireNewton => Box::new(FaerLlt::new()),
    }
}

fn nonlinear_solver(config: &Config) -> Box<dyn NonlinearSolver> {
    let s = &config.solver;
    let newton = NewtonSettings {
        max_iterations: s.max_iterations,
        residual_tol: s.tolerance,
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

/// The rve stage for `stage` started at macro values `start`, as a load path.
fn stage_path(
    stage: &Stage,
    problem: &NetworkProblem,
    start: [f64; 3],
) -> Result<
    (
        mikado_solve::LinearLoadPath,
        mikado_solve::Schedule,
        [f64; 3],
    ),
    BuildError,
> {
    let map = problem.dof_map();
    let [lx0, ly0] = map.reference_box();
    let mut targets = [MacroTarget::Hold; 3];
    let mut end = start;
    for (i, (q, l0)) in [(MacroDof::U1, lx0), (MacroDof::U2, ly0)]
        .into_iter()
        .enumerate()
    {
        let s = stage.spec(q);
        targets[i] = if s.free || map.macro_slot(q) == MacroSlot::Dependent {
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
    let rve_stage = mikado_rve::Stage::new(stage.name.clone(), stage.steps, targets);
    let loading = mikado_rve::Loading {
        stages: vec![rve_stage],
    };
    let (path, schedule) = loading
        .load_path(0, map, start)
        .map_err(|e| BuildError::Setup(e.to_string()))?;
    Ok((path, schedule, end))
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
    observers: Vec<Box<dyn Observer + Send>>,
    /// The current stage reached its shear target `Γ = U12/ly` before its last scheduled step
    /// (a stage in which `ly` is not prescribed; see [`Stage::target`]).
    stage_reached: bool,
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
        self.problem.macro_values(self.stepper.state())
    }

    /// Current displacement of a node.
    pub fn node_displacement(&self, node: mikado_core::NodeId) -> [f64; 2] {
        self.problem.node_displacement(self.stepper.state(), node)
    }

    /// Sets one macro DOF between steps. A prescribed one is overwritten by its load path at the
    /// next step; a free one starts the next step from this value.
    pub fn set_macro_dof(&mut self, dof: MacroDof, value: f64) -> Result<(), StateError> {
        let i = self
            .problem
            .macro_unknown(dof)
            .ok_or(StateError::NotAnUnknown(dof))?;
        if !value.is_finite() {
            return Err(StateError::NonFinite { index: i, value });
        }
        self.stepper.state_mut()[i] = value;
        Ok(())
    }

    /// Replaces the unknowns between steps (e.g. to perturb the state). Length and finiteness
    /// are checked.
    pub fn set_unknowns(&mut self, x: &[f64]) -> Result<(), StateError> {
        let n = self.problem.n_dofs();
        if x.len() != n {
            return Err(StateError::Length {
                got: x.len(),
                expected: n,
            });
        }
        if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(StateError::NonFinite { index, value });
        }
        self.stepper.state_mut().copy_from_slice(x);
        Ok(())
    }

    /// Replaces the solver choice and tolerances between steps (validated like `build`). The
    /// state, the pattern and the factorisation's analysis are kept.
    pub fn set_solver_options(&mut self, options: crate::SolverOptions) -> Result<(), BuildError> {
        let mut config = self.config.clone();
        config.solver = options;
        config.validate()?;
        if options.kind != self.config.solver.kind {
            self.stepper
                .system_mut()
                .set_linear_solver(linear_solver(options.kind))
                .map_err(|e| BuildError::Setup(e.to_string()))?;
        }
        self.stepper.set_solver(nonlinear_solver(&config));
        self.stepper.settings.max_cuts = options.max_step_cuts;
        self.stepper.settings.predictor = options.predictor.to_solve();
        self.stepper.settings.min_step_fraction = if options.max_step_cuts == 0 {
            1.0
        } else {
            mikado_solve::StepperSettings::default().min_step_fraction
        };
        self.config = config;
        Ok(())
    }

    /// The current state, to save (serde) and later [`Simulation::set_unknowns`] from.
    pub fn state(&self) -> State {
        State {
            x: self.stepper.state().to_vec(),
            macro_dofs: self.macro_dofs(),
            stage: self.stage,
            stage_step: self.stepper.next_step() - 1,
            step: self.step,
        }
    }

    /// The largest local end rotation `|φ|` (radians, from the element chord) over the mesh now:
    /// whether the mesh resolves the deformation (see
    /// [`NetworkProblem::max_local_rotation`](mikado_rve::NetworkProblem::max_local_rotation);
    /// refine with a smaller `max_element_fraction` when it exceeds ≈ 1).
    pub fn max_local_rotation(&self) -> f64 {
        self.problem.max_local_rotation(self.stepper.state()).0
    }

    /// The fraction of elements (0..=1) whose end rotation from the chord exceeds `threshold`
    /// radians now. On the built-in example at Γ = 0.5, one element per segment has 7.1 % of its
    /// elements beyond 1 rad (and τ̄ 16 % above a 4× finer mesh), the default 0.1 L mesh 2.2 %
    /// (τ̄ within 3 %).
    pub fn fraction_rotated_beyond(&self, threshold: f64) -> f64 {
        self.problem
            .fraction_rotated_beyond(self.stepper.state(), threshold)
    }

    /// Network part of the stress `[σ̄1, σ̄2, τ̄]` now (dimensionless), without the liquid.
    pub fn network_stress(&self) -> [f64; 3] {
        let s = self
            .problem
            .network_stress(self.stepper.state())
            .dimensionless(self.filament_length, self.config.material.ea);
        [s.sigma1, s.sigma2, s.tau]
    }

    /// The discrete orientation distribution function (thesis eq. 6.1–6.3) of the element chords
    /// in state `x` (e.g. a [`StepRecord`]'s `state.x`): the chord angles, taken modulo π, in
    /// `bins` equal bins over `[0, π)`, each element counted once; `D_k = n_k / (2 N Δφ)` so that,
    /// continued π-periodically, `Σ_{[0, 2π)} D Δφ = 1` (eq. 6.3). Errors if `x` does not fit or
    /// `bins` is 0.
    pub fn dodf(&self, x: &[f64], bins: usize) -> Result<Vec<f64>, StateError> {
        let n = self.problem.n_dofs();
        if x.len() != n {
            return Err(StateError::Length {
                got: x.len(),
                expected: n,
            });
        }
        if bins == 0 {
            return Err(StateError::Length {
                got: 0,
                expected: 1,
            });
        }
        let pi = std::f64::consts::PI;
        let mut h = vec![0.0; bins];
        let n_el = self.mesh.elements.len();
        for e in 0..n_el {
            let d = self
                .problem
                .element_chord(x, mikado_core::ElementId::new(e));
            let a = d[1].atan2(d[0]).rem_euclid(pi);
            let k = ((a / pi * bins as f64) as usize).min(bins - 1);
            h[k] += 1.0;
        }
        let dphi = pi / bins as f64;
        for v in &mut h {
            *v /= 2.0 * n_el as f64 * dphi;
        }
        Ok(h)
    }

    fn row(&self, iterations: usize, residual: f64) -> CurveRow {
        let x = self.stepper.state();
        let p = &self.problem;
        let q = p.macro_values(x);
        let [lx, ly] = p.box_size(x);
        let strains = p.strains(x);
        let l = self.filament_length;
        let ea = self.config.material.ea;
        let mut s = p.stress(x).dimensionless(l, ea);
        if let Some(d) = self.dependent {
            // The incompressible liquid's pressure holds the dependent box DOF in a stage that
            // frees a box DOF; in a stage that prescribes both, the box is held from outside and
            // the pressure is indeterminate: reported as 0.
            let net = p.network_stress(x).dimensionless(l, ea);
            let st = &self.config.stages[self.stage];
            let frees_box = st.macro_dofs[0].free || st.macro_dofs[1].free;
            let pressure = match (frees_box, d) {
                (false, _) => 0.0,
                (true, MacroDof::U1) => net.sigma1,
                (true, _) => net.sigma2,
            };
            s.sigma1 = net.sigma1 - pressure;
            s.sigma2 = net.sigma2 - pressure;
        }
        let en = p.energies(x);
        let e_scale = 1.0 / (ea * l);
        CurveRow {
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
        }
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
        if self.stage_done() {
            if self.stage + 1 >= self.config.stages.len() {
                return Ok(None);
            }
            let start = self.macro_dofs();
            let next = self.stage + 1;
            let stage = &self.config.stages[next];
            let fail = |reason: String| StepFailure {
                stage: stage.name.clone(),
                stage_index: next,
                stage_step: 1,
                step: self.step + 1,
                status: Status::InvalidInput(reason.clone()),
                reason,
                iterations: 0,
                residual: f64::NAN,
                at: None,
            };
            let (path, schedule, _) =
                stage_path(stage, &self.problem, start).map_err(|e| fail(e.to_string()))?;
            self.stepper
                .set_stage(stage.name.clone(), Box::new(path), schedule)
                .map_err(|e| fail(e.to_string()))?;
            self.stage = next;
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
                reason: report.status.to_string(),
                iterations: report.iterations,
                residual,
                status: report.status.clone(),
                at,
            });
        }
        self.step += 1;
        let row = self.row(report.iterations, residual);
        let record = StepRecord {
            polish_iterations: report.outcome.polish_iterations,
            row,
            state: State {
                x: self.stepper.state().to_vec(),
                macro_dofs: self.macro_dofs(),
                stage: self.stage,
                stage_step: report.step,
                step: self.step,
            },
        };
        self.stage_reached = self.gamma_reached(record.row.gamma);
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
