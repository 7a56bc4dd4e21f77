//! Periodic Mikado networks: generation, crosslinking, pruning, meshing and JSON I/O
//! (thesis §3.1).
//!
//! (Being written: see issue 2.) The [`mesh`] module holds the fixed contract with `mikado-rve`.
#![warn(missing_docs)]

pub mod mesh;

pub use mesh::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
