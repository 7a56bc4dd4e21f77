//! Post reads the RVE's kinematics, not its own: a view of an RVE state has the RVE's chords
//! (both are `mikado_beam::kinematics` of the same local DOFs), the virial of the view equals
//! the RVE's, and `OwnedState::affine` is the RVE's `affine_state` (same origin, the pinned
//! node; same formulas, `mikado_network::affine_displacement` / `affine_chord_rotation`).
//!
//! Tolerances: the chords and the affine state are computed by the same functions from the same
//! numbers, so they must agree bit for bit. The view's image shift is added in post's own gather
//! (`u_b + s0 (U1, 0) + s1 (U12, U2)`), which the test requires to be the RVE's to the letter as
//! well. The virial sums the same products in the same order; only post's symmetrisation
//! `½(W12 + W21)` is a further operation, compared to one rounding (2 ulp of the largest entry).
use mikado_core::{ElementId, NodeId, RotationId};
use mikado_network::{CrosslinkKind, Mesh};
use mikado_post::affine::virial_stress;
use mikado_post::OwnedState;
use mikado_rve::{MacroSet, NetworkProblem};
use mikado_testkit::{rve_mesh, section, unit_cell_mesh};

/// The post view's data of an RVE state `x`.
fn view_of(p: &NetworkProblem, mesh: &Mesh, x: &[f64]) -> OwnedState {
    OwnedState {
        node_displacements: (0..mesh.nodes.len())
            .map(|n| {
                p.node_displacement(x, NodeId::new(n))
                    .expect("a node of the mesh")
            })
            .collect(),
        rotations: (0..mesh.n_rotations)
            .map(|r| p.rotation(x, RotationId::new(r)).unwrap())
            .collect(),
        macro_q: p.macro_values(x).unwrap(),
    }
}

/// A deformed state: the affine state of `q` plus deterministic pseudo-random node
/// displacements (≤ 0.01 L) and rotations (≤ 0.2 rad) on the unknowns.
fn deformed(p: &NetworkProblem, q: [f64; 3]) -> Vec<f64> {
    let mut x = p.affine_state(q).unwrap();
    for (i, v) in x.iter_mut().enumerate() {
        if let Some(mikado_rve::Unknown::Node(..)) = p.dof_map().unknown(i) {
            *v += 0.01 * (1.7 * i as f64 + 0.3).sin();
        } else if let Some(mikado_rve::Unknown::Rotation(_)) = p.dof_map().unknown(i) {
            *v += 0.2 * (0.9 * i as f64).cos();
        }
    }
    x
}

#[test]
fn a_view_of_an_rve_state_has_the_rve_chords_and_virial() {
    let periodic = rve_mesh(30, 2.0, 1, CrosslinkKind::Rigid, 2);
    let cell = unit_cell_mesh(30, 2.0, 2, CrosslinkKind::Hinged, 2);
    for (mesh, macros, q) in [
        (&periodic, MacroSet::ALL, [0.1, -0.05, 0.3]),
        (
            &cell,
            MacroSet {
                u1: false,
                u2: false,
                u12: true,
            },
            [0.0, 0.0, 0.4],
        ),
    ] {
        assert!(mesh.elements.len() > 20);
        let p = NetworkProblem::new(mesh, section(1e-2), macros).unwrap();
        let x = deformed(&p, q);
        let st = view_of(&p, mesh, &x);
        let view = st.view(mesh).unwrap();
        let mut forces = Vec::new();
        for e in 0..mesh.elements.len() {
            let id = ElementId::new(e);
            let u = p.element_local_dofs(&x, id).unwrap();
            assert_eq!(view.element_dofs(id), u, "element {e}: local DOFs");
            assert_eq!(
                view.current_chord(id),
                p.element_chord(&x, id).unwrap(),
                "element {e}"
            );
            let f = mikado_beam::force(&p.element_geometry(id).unwrap(), &p.section(), &u).force;
            forces.push([f[3], f[4]]);
        }
        let w = p.virial_stress(&x).unwrap();
        let s = virial_stress(&view, &forces).unwrap();
        assert_eq!(s.s11, w[0][0]);
        assert_eq!(s.s22, w[1][1]);
        let scale = w.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            (s.s12 - 0.5 * (w[0][1] + w[1][0])).abs() <= 2.0 * f64::EPSILON * scale,
            "{} vs {:?}",
            s.s12,
            w
        );
    }
}

#[test]
fn the_affine_state_of_post_is_the_rve_one() {
    let mesh = rve_mesh(30, 2.0, 3, CrosslinkKind::Hinged, 2);
    let p = NetworkProblem::new(&mesh, section(1e-2), MacroSet::ALL).unwrap();
    let q = [0.1, -0.05, 0.3];
    let rve = view_of(&p, &mesh, &p.affine_state(q).unwrap());
    let post = OwnedState::affine(&mesh, q).unwrap();
    // The pinned node stays in place in both.
    let pinned = mesh.pinned_node().unwrap();
    assert_eq!(post.node_displacements[pinned.index()], [0.0, 0.0]);
    assert_eq!(post.node_displacements, rve.node_displacements);
    assert_eq!(post.rotations, rve.rotations);
    assert_eq!(post.macro_q, rve.macro_q);
}
