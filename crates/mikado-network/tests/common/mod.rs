//! The generator call shared by this crate's property tests.

use mikado_network::{DegeneracyPolicy, FilamentCount, GeneratorOptions, Network};

/// A network at density `rho` in an `lx × ly` box from `seed`; undulated filaments of
/// persistence length `lp` (5 chain pieces each) when given; crossings closer than
/// `coincidence` merged (the library default when `None`).
pub fn gen(
    lx: f64,
    ly: f64,
    rho: f64,
    seed: u64,
    lp: Option<f64>,
    coincidence: Option<f64>,
) -> Network {
    let mut opts = GeneratorOptions {
        box_size: [lx, ly],
        count: FilamentCount::Density(rho),
        seed,
        persistence_length: lp,
        chain_pieces: 5,
        ..Default::default()
    };
    if let Some(c) = coincidence {
        opts.degeneracy = DegeneracyPolicy {
            coincidence_tolerance: c,
            ..DegeneracyPolicy::default()
        };
    }
    Network::generate(&opts).expect("valid options")
}
