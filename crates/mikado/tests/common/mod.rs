//! Fixtures shared by the facade's integration tests.
// Each test crate uses only some of these helpers.
#![allow(dead_code)]

use mikado::Network;

/// ρ̄ = 13 in a 2.5 L × 2.5 L box: 81 filaments, a few thousand unknowns with the default mesh
/// (`mikado_testkit::network`, not pruned: the facade prunes).
pub fn tiny(seed: u64) -> Network {
    mikado_testkit::network(13.0, 2.5, seed)
}

/// The longest element of a simulation's mesh (network length units).
pub fn longest_element(sim: &mikado::Simulation) -> f64 {
    mikado_testkit::longest_element(sim.mesh())
}
