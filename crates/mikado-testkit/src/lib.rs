//! Shared test fixtures for mikado (not published), so that the crates' tests use one copy:
//!
//! * [`mesh`]: the test mesh builder (random straight filaments, crosslinks at every crossing,
//!   in a periodic RVE or a unit cell, independent of `mikado-network`'s generator) and networks
//!   from that generator;
//! * [`tiny`]: hand-built networks small enough to check by hand;
//! * [`fd`]: dense assembly of a `mikado_solve::Problem` and the central-difference check of
//!   its gradient and Hessian;
//! * [`stepping`]: running an rve `Loading` to equilibrium with Newton;
//! * [`dir`]: scratch directories that tests leave behind only when they fail.
//!
//! Everything is re-exported at the top, so `use mikado_testkit::*;` brings in the lot.
//! Fixtures panic on bad input (they are test code): a failing fixture is a failing test.
#![warn(missing_docs)]

pub mod dir;
pub mod fd;
pub mod mesh;
pub mod stepping;
pub mod tiny;

pub use dir::TempDir;
pub use fd::{assert_fd_dense, check_blocks, dense, total_energy};
pub use mesh::{
    build_mesh, generated, generated_network, longest_element, network, random_filaments, rve_mesh,
    scaled, section, shortest_element, unit_cell_mesh, Fil,
};
pub use stepping::{solve, solve_counting, solve_with, Run};
pub use tiny::three_filament_crossing;
