//! mikado: mechanics of two-dimensional cross-linked semiflexible biopolymer networks.
//!
//! The facade: a typed simulation builder, scenes and results. (Being written: see issue 4.)
#![warn(missing_docs)]

pub mod config;
pub mod curve;
pub mod options;
pub mod scene;
pub mod stage;

pub use config::{BuildError, Config};
pub use curve::{CurveRow, CurveWriter, CSV_HEADER};
pub use mikado_core::{MacroDof, Section};
pub use options::{CrosslinkKind, Liquid, Material, MeshOptions, Model, SolverKind, SolverOptions};
pub use scene::{Overrides, Scene, SceneError};
pub use stage::{Axis, BcSet, MacroSpec, Stage};
