//! Issue 12: no public function panics on input a caller can pass. Random filament lists
//! (40 to 159 filaments in a 3 × 3 box, so that many percolate; in 3 of 10 lists one field of
//! one filament is degenerate: zero, negative, NaN, infinite, huge or tiny; in 1 of 5 a
//! filament is duplicated) and random, sometimes degenerate, bending lengths and loads go
//! through `Network::from_filaments` and `Simulation::builder(..).build()`; errors are fine, a
//! panic fails the test. 64 cases (each builds a mesh and a problem; stepping is not part of it;
//! 19 of the 64 built a simulation on one run, the rest failed typed).
//! The network side alone has 256 cases in mikado-network's tests/no_panic.rs.

use mikado::{FilamentSpec, Network, Simulation};
use proptest::prelude::*;

/// A degenerate value for one field of one filament.
fn bad() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-1.0),
        Just(1e300),
        Just(1e-300),
    ]
}

fn small() -> impl Strategy<Value = f64> {
    prop_oneof![
        24 => 1e-3f64..0.2,
        1 => Just(0.0),
        1 => Just(-0.1),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ]
}

/// How many cases built a simulation (printed with `--nocapture`).
static BUILT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn degenerate_inputs_to_the_facade_give_errors_not_panics(
        specs in prop::collection::vec((0.0f64..3.0, 0.0f64..3.0, 0.0f64..3.2, 0.8f64..1.2), 40..160),
        corrupt in prop::option::weighted(0.3, (any::<prop::sample::Index>(), 0usize..4, bad())),
        duplicate in prop::bool::weighted(0.2),
        lb in small(),
        gamma in small(),
        steps in 0usize..6,
    ) {
        let mut specs: Vec<FilamentSpec> = specs
            .into_iter()
            .map(|(x, y, theta, l)| FilamentSpec::new(x, y, theta, l))
            .collect();
        if let (Some((i, field, v)), false) = (corrupt, specs.is_empty()) {
            let k = i.index(specs.len());
            let f = &mut specs[k];
            match field {
                0 => f.x = v,
                1 => f.y = v,
                2 => f.theta = v,
                _ => f.length = v,
            }
        }
        if duplicate && !specs.is_empty() {
            let copy = specs[0].clone();
            specs.push(copy);
        }
        let Ok(network) = Network::from_filaments([3.0, 3.0], specs) else {
            return Ok(());
        };
        let result = Simulation::builder(network)
            .bending_length(lb)
            .simple_shear(gamma, steps)
            .build();
        if let Ok(sim) = result {
            // A simulation that builds reads back finite numbers before its first step.
            prop_assert!(sim.max_local_rotation().is_finite());
            prop_assert_eq!(sim.fraction_rotated_beyond(f64::NAN), None);
            prop_assert!(sim.energy_split().stretch == 0.0);
            let built = 1 + BUILT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            eprintln!("built {built} simulations so far");
        }
    }
}
