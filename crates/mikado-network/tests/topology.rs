//! Hand-made networks whose segments, dangling length and pruning report are known exactly.

use mikado_network::{BoundaryModel, FilamentSpec, Network, PruneStep};
use std::f64::consts::FRAC_PI_2;

/// A closed square of four filaments (side 0.4, each filament of length 1 sticking out by 0.3
/// at both ends): 4 crosslinks, 4 segments of length 0.4, dangling fraction 2.4 / 4 = 0.6.
fn square() -> Network {
    Network::from_filaments(
        [3.0, 3.0],
        vec![
            FilamentSpec::new(1.0, 1.0, 0.0, 1.0),
            FilamentSpec::new(1.0, 1.4, 0.0, 1.0),
            FilamentSpec::new(0.8, 1.2, FRAC_PI_2, 1.0),
            FilamentSpec::new(1.2, 1.2, FRAC_PI_2, 1.0),
        ],
    )
    .unwrap()
}

#[test]
fn square_segments_and_dangling_length() {
    let net = square();
    let s = net.stats();
    assert_eq!((s.crosslinks, s.segments), (4, 4));
    // Lengths from sums of a few f64 products of order 1: rounding only.
    assert!((s.dangling_length_fraction - 0.6).abs() < 1e-12);
    assert!((s.crossings_per_filament - 2.0).abs() < 1e-15);
    assert_eq!((s.spanning.x, s.spanning.y), (false, false));
    for seg in &net.segments {
        assert!((seg.length - 0.4).abs() < 1e-12);
        assert_eq!(seg.shift, [0, 0]);
    }
}

#[test]
fn square_is_pruned_as_a_cluster_that_cannot_carry_load() {
    for model in [BoundaryModel::Periodic, BoundaryModel::UnitCell] {
        let mut net = square();
        let r = net.prune(model).unwrap().clone();
        assert_eq!(r.steps[0].step, PruneStep::DanglingEnds);
        assert_eq!((r.steps[0].pieces, r.steps[0].crosslinks), (8, 0));
        assert!((r.steps[0].length - 2.4).abs() < 1e-12);
        assert_eq!(
            (r.steps[1].pieces, r.steps[1].crosslinks),
            (0, 0),
            "a loop hangs on nothing"
        );
        assert_eq!((r.steps[2].pieces, r.steps[2].crosslinks), (4, 4));
        assert!((r.steps[2].length - 1.6).abs() < 1e-12);
        assert_eq!((r.kept_pieces, r.kept_crosslinks), (0, 0));
        // The removed parts are kept for drawing.
        let p = net.pruning.as_ref().unwrap();
        assert_eq!(p.removed_pieces().count(), 12);
        let mesh = net.mesh(&mikado_network::MeshOptions {
            model,
            ..Default::default()
        });
        assert!(mesh.unwrap().elements.is_empty());
    }
}

#[test]
fn a_tail_hanging_on_the_square_is_removed_in_step_two() {
    // A fifth filament crossing only the top side of the square, and a sixth crossing only the
    // fifth: the fifth's segment to the sixth hangs on a single node.
    let mut specs = square().filament_list().filaments;
    specs.push(FilamentSpec::new(1.1, 1.6, FRAC_PI_2, 1.0));
    specs.push(FilamentSpec::new(1.1, 1.9, 0.0, 1.0));
    let mut net = Network::from_filaments([3.0, 3.0], specs).unwrap();
    assert_eq!(net.crosslinks.len(), 6);
    let r = net.prune(BoundaryModel::Periodic).unwrap().clone();
    assert_eq!(r.steps[1].step, PruneStep::Hanging);
    assert_eq!((r.steps[1].pieces, r.steps[1].crosslinks), (1, 1));
    assert!((r.steps[1].length - 0.5).abs() < 1e-12);
}

#[test]
fn two_loops_joined_by_a_bridge_hang_on_single_nodes() {
    // Square 1 (as above) and square 2 (x = 1.1 and 1.5, y = 2.0 and 2.2), joined by the part
    // of the filament x = 1.1 between (1.1, 1.4) on square 1 and (1.1, 2.0) on square 2.
    // Block–cut tree: square 1 —(1.1, 1.4)— bridge —(1.1, 2.0)— square 2. The two squares are
    // leaf blocks without a wrapping cycle: step 2 removes them (5 + 4 pieces, and every
    // crosslink but the two bridge ends); step 3 removes the bridge.
    let mut specs = square().filament_list().filaments;
    specs.push(FilamentSpec::new(1.1, 1.85, FRAC_PI_2, 1.0));
    specs.push(FilamentSpec::new(1.5, 2.1, FRAC_PI_2, 1.0));
    specs.push(FilamentSpec::new(1.3, 2.0, 0.0, 1.0));
    specs.push(FilamentSpec::new(1.3, 2.2, 0.0, 1.0));
    let mut net = Network::from_filaments([3.0, 3.0], specs).unwrap();
    assert_eq!(net.crosslinks.len(), 9);
    let r = net.prune(BoundaryModel::Periodic).unwrap().clone();
    assert_eq!((r.steps[1].pieces, r.steps[1].crosslinks), (9, 7), "{r:?}");
    assert_eq!((r.steps[2].pieces, r.steps[2].crosslinks), (1, 2), "{r:?}");
    assert!((r.steps[2].length - 0.6).abs() < 1e-12);
}
