//! Tiny hand-built networks whose every number can be checked by hand.

use mikado_core::{FilamentId, NodeId, RotationId};
use mikado_network::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};

/// A periodic 1 × 1 box with three filaments, horizontal, vertical and diagonal, crossing at one
/// rigid crosslink at (0.5, 0.5): node 0 is the crossing, nodes 1, 2 and 3 are interior nodes of
/// the three filaments; six elements, each filament closing on itself through the periodic
/// images (shifts (1, 0), (0, 1), (1, 1)).
pub fn three_filament_crossing() -> Mesh {
    let s2 = std::f64::consts::SQRT_2;
    let node = |x: f64, y: f64| MeshNode {
        position: [x, y],
        kind: NodeKind::Interior,
    };
    let el = |a: usize, b: usize, f: usize, length: f64, angle: f64, shift: [i32; 2]| MeshElement {
        nodes: [NodeId::new(a), NodeId::new(b)],
        rotations: [RotationId::new(a), RotationId::new(b)],
        filament: FilamentId::new(f),
        segment: None,
        length,
        angle,
        shift,
    };
    let q = std::f64::consts::FRAC_PI_4;
    Mesh {
        box_size: [1.0, 1.0],
        model: BoundaryModel::Periodic,
        crosslinks: CrosslinkKind::Rigid,
        // 0: the crossing; 1, 2, 3: interior nodes of the three filaments.
        nodes: vec![
            node(0.5, 0.5),
            node(0.9, 0.5),
            node(0.5, 0.8),
            node(0.8, 0.8),
        ],
        elements: vec![
            el(0, 1, 0, 0.4, 0.0, [0, 0]),
            el(1, 0, 0, 0.6, 0.0, [1, 0]),
            el(0, 2, 1, 0.3, 2.0 * q, [0, 0]),
            el(2, 0, 1, 0.7, 2.0 * q, [0, 1]),
            el(0, 3, 2, 0.3 * s2, q, [0, 0]),
            el(3, 0, 2, 0.7 * s2, q, [1, 1]),
        ],
        n_rotations: 4,
    }
}
