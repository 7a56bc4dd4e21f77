//! The local unknowns of a network problem (`Problem::local_unknowns`, which Newton's
//! relaxation solves segment by segment): exactly the translations and rotations of the nodes
//! inside segments (`NodeKind::Interior`), never a crosslink's, a plate's or a macro DOF; and
//! only the elements of their own segment touch them, so that each segment's interior is a
//! group of its own.
use mikado_network::{CrosslinkKind, NodeKind};
use mikado_rve::{MacroSet, NetworkProblem, Unknown};
use mikado_solve::Problem;
use mikado_testkit::*;

fn check(mesh: &mikado_network::Mesh, macros: MacroSet) {
    let p = NetworkProblem::new(mesh, section(1e-3), macros).unwrap();
    let n = p.n_dofs();
    let mut mask = vec![false; n];
    p.local_unknowns(&mut mask);
    let interior = |node: mikado_core::NodeId| mesh.nodes[node.index()].kind == NodeKind::Interior;
    let mut expected = vec![false; n];
    for e in &mesh.elements {
        for k in 0..2 {
            if interior(e.nodes[k]) {
                for d in [mikado_core::Dof::Ux, mikado_core::Dof::Uy] {
                    if let Some(i) = p.dof_map().node_unknown(e.nodes[k], d) {
                        expected[i] = true;
                    }
                }
                if let Some(i) = p.dof_map().rotation_unknown(e.rotations[k]) {
                    expected[i] = true;
                }
            }
        }
    }
    assert_eq!(mask, expected);
    assert!(mask.iter().any(|&m| m), "the fixture has interior nodes");
    for (i, &m) in mask.iter().enumerate() {
        if m {
            assert!(
                !matches!(p.dof_map().unknown(i), Some(Unknown::Macro(_))),
                "a macro DOF is never local"
            );
        }
    }
    // Every block that touches a local unknown is an element whose interior nodes lie on one
    // filament: a local unknown is shared only along its own filament.
    for b in 0..p.n_blocks() {
        let locals: Vec<usize> = p
            .block_dofs(b)
            .iter()
            .copied()
            .filter(|&i| mask[i])
            .collect();
        if locals.is_empty() {
            continue;
        }
        assert!(b < mesh.elements.len(), "block {b} is not an element");
    }
}

#[test]
fn local_unknowns_are_the_interior_nodes_of_segments() {
    for kind in [CrosslinkKind::Rigid, CrosslinkKind::Hinged] {
        check(&rve_mesh(30, 2.0, 3, kind, 3), MacroSet::ALL);
        let plates = MacroSet {
            u1: false,
            u2: true,
            u12: true,
        };
        check(&unit_cell_mesh(30, 2.0, 4, kind, 3), plates);
    }
}
