//! mikado: mechanics of two-dimensional cross-linked semiflexible biopolymer networks.
//!
//! This is the facade. It wires the expert crates (`mikado-network`: generation, pruning,
//! meshing; `mikado-rve`: DOF maps, macroscopic DOFs, stress; `mikado-liquid`: the liquid cell;
//! `mikado-solve`: assembly, Newton, load stepping) into
//!
//! * [`Simulation::builder`]: a typed builder whose [`build`](SimulationBuilder::build)
//!   validates every option ([`BuildError`] names the field);
//! * [`Simulation`]: advanced one load step at a time ([`Simulation::step`]) or to the end
//!   ([`Simulation::run`]), with the state readable and changeable between steps: the embedding
//!   API ([`Simulation::state`] / [`Simulation::restore`] bit for bit,
//!   [`Simulation::push_stage`], [`Simulation::set_nodal_force`], [`Simulation::node_position`],
//!   [`Simulation::element_forces`], [`Simulation::energy_split`]; the contract program is
//!   `examples/embedding.rs`), failures typed ([`StepFailure`], [`BuildError`], [`StateError`]);
//! * [`Results`]: per converged step the state and its [`CurveRow`] (the columns of
//!   `curve.csv`, [`CSV_HEADER`]);
//! * [`Scene`]: TOML scene files, the input of `mikado run`;
//! * [`vtk`]: VTK PolyData snapshots of the deformed network (`snapshot_<step>.vtp`).
//!
//! Thesis equations: the unit cell (§3.1, eq. 3.2–3.5) and the periodic RVE (§4.1, eq. 4.1–4.3)
//! are the [`Model`]s; stresses from the conjugate forces, `σ1 = F1/ly`, `σ2 = F2/lx`,
//! `τ = F12/lx` (eq. 4.10), reported dimensionless as `σ̄ = σL/EA` (eq. 4.12); strains
//! `Γ = U12/ly` and the logarithmic `ε = ln(l/l0)` (eq. 5.7–5.8); the four boundary-condition sets
//! of §4.3 ([`BcSet`]); the liquid cell of ch. 5 ([`Liquid`]); loading stages of §5.3 and ch. 6
//! ([`Stage`]).
//!
//! Units: lengths in units of the filament length `L`, forces in units of `EA`, energies in
//! units of `EA·L`.
//!
//! # Example: a small shear simulation
//! ```
//! use mikado::{FilamentCount, GeneratorOptions, Network, NoObserver, Simulation};
//!
//! let network = Network::generate(&GeneratorOptions {
//!     box_size: [2.5, 2.5],
//!     count: FilamentCount::Density(13.0),
//!     seed: 1,
//!     ..Default::default()
//! })?;
//! let mut sim = Simulation::builder(network)
//!     .bending_length(1e-2) // l_b/L
//!     .simple_shear(0.1, 5) // Γ to 0.1 in 5 steps, fixed box (U1 = U2 = 0)
//!     .build()?;
//! let results = sim.run(&mut NoObserver)?;
//! let last = &results.last().unwrap().row;
//! assert!((last.gamma - 0.1).abs() < 1e-12);
//! assert!(last.tau > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod config;
pub mod curve;
pub mod options;
pub mod post;
pub mod scene;
pub mod simulation;
pub mod stage;
pub mod vtk;

pub use config::{BuildError, Config};
pub use curve::{CurveRow, CurveWriter, CSV_HEADER};
pub use mikado_core::{Dof, ElementId, MacroDof, NodeId, Section, SegmentId};
/// The lower crates' errors that [`BuildError`] and [`StateError`] wrap, so that a host can match
/// them with `mikado` as its only dependency.
pub use mikado_liquid::LiquidError;
pub use mikado_network::{
    FilamentCount, FilamentList, FilamentSpec, GeneratorOptions, Network, NetworkError,
    PruningReport,
};
pub use mikado_rve::RveError;
/// Linear moduli of a state from the Hessian ([`Simulation::moduli`], from `mikado-rve`).
pub use mikado_rve::{Moduli, ModuliError};
pub use mikado_solve::SolveError;
/// The stepper's part of a [`StateMemory`] (from `mikado-solve`).
pub use mikado_solve::StepperMemory;
/// What an [`Observer`] sees after each nonlinear iteration, and why a solve stopped (from
/// `mikado-solve`).
pub use mikado_solve::{IterationInfo, Status};
pub use options::{
    AxialStrain, CrosslinkKind, Globalisation, LinearSolverKind, Liquid, Material, MeshOptions,
    Model, PredictorKind, SolverKind, SolverOptions, DEFAULT_MAX_ELEMENT_FRACTION,
    DEFAULT_MESH_GRADING, DEFAULT_MIN_ELEMENT_BENDING_LENGTHS,
};
pub use post::{OutputError, SnapshotError, SnapshotReport, Snapshotter};
pub use scene::{Overrides, Scene, SceneError};
pub use simulation::{
    ElementForces, EnergySplit, ModuliSetupError, NoObserver, Observer, Results, Simulation,
    SimulationBuilder, State, StateError, StateMemory, StepFailure, StepRecord,
};
pub use stage::{Axis, BcSet, MacroSpec, Stage};
