//! Loading stages (macro sets of the four §4.3 BC sets, log-strain targets, load paths) and the
//! typed errors for bad input.
use mikado_core::{MacroDof, NodeId, Section};
use mikado_network::{BoundaryModel, CrosslinkKind};
use mikado_rve::{
    Axis, BcSet, Lateral, Loading, MacroConstraint, MacroMapValue, MacroSet, MacroTarget,
    NetworkProblem, RveError, Stage,
};
use mikado_solve::LoadPath;
use mikado_testkit::*;

#[test]
fn shear_bc_sets_model_only_what_they_need() {
    let b = [2.0, 3.0];
    let set = |bc| Loading::simple_shear(b, 0.5, 10, bc).unwrap().macro_set();
    assert_eq!(
        set(BcSet::Fixed),
        MacroSet {
            u1: false,
            u2: false,
            u12: true
        }
    );
    assert_eq!(set(BcSet::Free), MacroSet::ALL);
    assert_eq!(
        set(BcSet::FreeX),
        MacroSet {
            u1: true,
            u2: false,
            u12: true
        }
    );
    assert_eq!(
        set(BcSet::FreeY),
        MacroSet {
            u1: false,
            u2: true,
            u12: true
        }
    );
    let l = Loading::simple_shear(b, 0.5, 10, BcSet::Fixed).unwrap();
    assert_eq!(l.stages[0].targets[2], MacroTarget::Prescribed(1.5));
}

#[test]
fn log_strain_targets_and_pre_strain_then_shear() {
    let b = [2.0, 3.0];
    let l =
        Loading::pre_strain_then_shear(b, Axis::E2, -0.1, 5, Lateral::Free, 0.4, 20, BcSet::Fixed)
            .unwrap();
    assert_eq!(l.stages.len(), 2);
    let MacroTarget::Prescribed(u2) = l.stages[0].targets[1] else {
        panic!()
    };
    assert!((u2 - 3.0 * ((-0.1f64).exp() - 1.0)).abs() < 1e-15);
    assert!(((3.0 + u2) / 3.0).ln() + 0.1 < 1e-15);
    assert_eq!(l.stages[0].targets[0], MacroTarget::Free);
    let MacroTarget::Prescribed(u12) = l.stages[1].targets[2] else {
        panic!()
    };
    assert!((u12 - (3.0 + u2) * 0.4).abs() < 1e-14);
    assert_eq!(l.stages[1].targets[1], MacroTarget::Hold);
    assert_eq!(l.macro_set(), MacroSet::ALL);
    let t = Loading::uniaxial(b, Axis::E1, 0.2, 3, Lateral::Fixed).unwrap();
    assert_eq!(
        t.macro_set(),
        MacroSet {
            u1: true,
            u2: false,
            u12: false
        }
    );
}

#[test]
fn load_path_prescribes_held_and_targeted_unknowns_only() {
    let mesh = rve_mesh(30, 2.0, 1, CrosslinkKind::Rigid, 1);
    let l = Loading::pre_strain_then_shear(
        mesh.box_size,
        Axis::E2,
        -0.1,
        5,
        Lateral::Free,
        0.4,
        20,
        BcSet::Fixed,
    )
    .unwrap();
    let p = NetworkProblem::new(&mesh, section(0.01), l.macro_set()).unwrap();
    let m = p.dof_map();
    let (path, sched) = l.load_path(0, m, [0.0; 3]).unwrap();
    assert_eq!(sched.n_steps(), 5);
    // Stage 1: U2 and U12 (held) prescribed, U1 free.
    let u2 = m.macro_unknown(MacroDof::U2).unwrap();
    let u12 = m.macro_unknown(MacroDof::U12).unwrap();
    assert_eq!(path.prescribed(), &[u2, u12]);
    let mut v = [0.0; 2];
    path.prescribed_values(0.5, &mut v);
    assert!((v[0] - 0.5 * 2.0 * ((-0.1f64).exp() - 1.0)).abs() < 1e-15 && v[1] == 0.0);
    // Stage 2 from a given start: U1 and U2 held at their start values.
    let start = [-0.05, -0.19, 0.0];
    let (path, _) = l.load_path(1, m, start).unwrap();
    let u1 = m.macro_unknown(MacroDof::U1).unwrap();
    assert_eq!(path.prescribed(), &[u1, u2, u12]);
    let mut v = [0.0; 3];
    path.prescribed_values(1.0, &mut v);
    assert_eq!(&v[..2], &start[..2]);
    // A free DOF that the problem does not model is an error naming the DOF.
    let p_fixed = NetworkProblem::new(&mesh, section(0.01), MacroSet::SHEAR).unwrap();
    let e = l.load_path(0, p_fixed.dof_map(), [0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("U1"), "{e}");
    assert!(matches!(e, RveError::InvalidStage { stage: 0, .. }));
}

#[test]
fn bad_loadings_are_typed_errors() {
    assert!(matches!(
        Loading::simple_shear([1.0, 1.0], 0.5, 0, BcSet::Fixed),
        Err(RveError::InvalidOption { field: "steps", .. })
    ));
    assert!(matches!(
        Loading::simple_shear([1.0, 1.0], f64::NAN, 3, BcSet::Fixed),
        Err(RveError::InvalidOption {
            field: "gamma_max",
            ..
        })
    ));
    assert!(Loading::new(vec![]).is_err());
    let e = Loading::new(vec![Stage::new(
        "s",
        2,
        [
            MacroTarget::Prescribed(f64::INFINITY),
            MacroTarget::Hold,
            MacroTarget::Hold,
        ],
    )])
    .unwrap_err();
    assert!(e.to_string().contains("U1"), "{e}");
}

#[test]
fn bad_meshes_and_options_are_typed_errors() {
    let mesh = rve_mesh(20, 2.0, 1, CrosslinkKind::Rigid, 1);
    let sec = section(0.01);
    let mut m = mesh.clone();
    m.box_size = [0.0, 1.0];
    assert!(matches!(
        NetworkProblem::new(&m, sec, MacroSet::ALL),
        Err(RveError::InvalidBox { .. })
    ));
    let mut m = mesh.clone();
    m.elements[0].length *= 1.5;
    assert!(matches!(
        NetworkProblem::new(&m, sec, MacroSet::ALL),
        Err(RveError::InconsistentChord { .. })
    ));
    let mut m = mesh.clone();
    m.elements[0].nodes[1] = NodeId::new(m.nodes.len());
    let e = NetworkProblem::new(&m, sec, MacroSet::ALL).unwrap_err();
    assert!(e.to_string().contains("nodes"), "{e}");
    let mut m = mesh.clone();
    m.elements.clear();
    assert!(matches!(
        NetworkProblem::new(&m, sec, MacroSet::ALL),
        Err(RveError::EmptyMesh)
    ));
    let bad = Section { ea: -1.0, ei: 1.0 };
    assert!(matches!(
        NetworkProblem::new(&mesh, bad, MacroSet::ALL),
        Err(RveError::InvalidSection(_))
    ));
    let e = NetworkProblem::builder(&mesh, sec)
        .filament_length(0.0)
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("filament_length"));
    // The unit cell's box width is fixed.
    let uc = unit_cell_mesh(20, 2.0, 1, CrosslinkKind::Rigid, 1);
    assert_eq!(uc.model, BoundaryModel::UnitCell);
    assert!(matches!(
        NetworkProblem::new(&uc, sec, MacroSet::ALL),
        Err(RveError::MacroNotAllowed {
            dof: MacroDof::U1,
            ..
        })
    ));
    // Affine values on a DOF that is not modelled.
    let p = NetworkProblem::new(&mesh, sec, MacroSet::SHEAR).unwrap();
    assert!(matches!(
        p.affine_state([0.1, 0.0, 0.0]),
        Err(RveError::MacroNotModelled { dof: MacroDof::U1 })
    ));
    assert!(p.check_state(&[0.0]).is_err());
    // Constraint consistency.
    struct G(MacroDof, MacroDof);
    impl MacroConstraint for G {
        fn dependent(&self) -> MacroDof {
            self.0
        }
        fn independent(&self) -> MacroDof {
            self.1
        }
        fn map(&self, q: f64) -> MacroMapValue {
            MacroMapValue {
                value: q,
                d1: 1.0,
                d2: 0.0,
            }
        }
    }
    for (dep, ind, set) in [
        (
            MacroDof::U2,
            MacroDof::U2,
            MacroSet {
                u1: true,
                u2: false,
                u12: false,
            },
        ),
        (MacroDof::U2, MacroDof::U1, MacroSet::ALL),
        (
            MacroDof::U2,
            MacroDof::U1,
            MacroSet {
                u1: false,
                u2: false,
                u12: true,
            },
        ),
    ] {
        let e = NetworkProblem::builder(&mesh, sec)
            .macros(set)
            .macro_constraint(Box::new(G(dep, ind)))
            .build()
            .unwrap_err();
        assert!(matches!(e, RveError::InvalidConstraint { .. }), "{e}");
    }
}

#[test]
fn dof_layout_of_the_unit_cell() {
    let uc = unit_cell_mesh(20, 2.0, 2, CrosslinkKind::Rigid, 1);
    let p = NetworkProblem::new(&uc, section(0.01), MacroSet::SHEAR).unwrap();
    let m = p.dof_map();
    let u12 = m.macro_unknown(MacroDof::U12).unwrap();
    assert_eq!(u12, m.n_unknowns() - 1);
    assert!(m.pinned_node().is_none());
    let mut x = p.zero_state();
    x[u12] = 0.3;
    let (mut n_top, mut n_bottom) = (0, 0);
    for (i, n) in uc.nodes.iter().enumerate() {
        let id = NodeId::new(i);
        match n.kind {
            mikado_network::NodeKind::Top => {
                n_top += 1;
                assert_eq!(p.node_displacement(&x, id), Some([0.3, 0.0]));
                assert!(m.node_unknown(id, mikado_core::Dof::Ux).is_none());
            }
            mikado_network::NodeKind::Bottom => {
                n_bottom += 1;
                assert_eq!(p.node_displacement(&x, id), Some([0.0, 0.0]));
            }
            _ => assert!(m.node_unknown(id, mikado_core::Dof::Ux).is_some()),
        }
    }
    // Bounds-checked (issue 12): a node beyond the mesh or a state of the wrong length.
    let beyond = NodeId::new(uc.nodes.len());
    assert_eq!(m.node_slot(beyond, mikado_core::Dof::Ux), None);
    assert_eq!(m.node_unknown(beyond, mikado_core::Dof::Uy), None);
    assert_eq!(p.node_displacement(&x, beyond), None);
    assert_eq!(p.node_position(&x, beyond), None);
    assert_eq!(p.node_displacement(&x[1..], NodeId::new(0)), None);
    assert!(n_top > 0 && n_bottom > 0);
    // Fixed plate rotations: no unknown for a rotation used at a plate node.
    for e in &uc.elements {
        for end in 0..2 {
            let k = uc.nodes[e.nodes[end].index()].kind;
            if matches!(
                k,
                mikado_network::NodeKind::Top | mikado_network::NodeKind::Bottom
            ) {
                assert!(m.rotation_unknown(e.rotations[end]).is_none());
            }
        }
    }
    // Γ = U12/ly and σ̄ scale.
    assert!((p.strains(&x).unwrap().gamma - 0.15).abs() < 1e-15);
}

#[test]
fn problem_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<NetworkProblem>();
    check::<Loading>();
    check::<mikado_rve::DofMap>();
}

/// Issue 12: the state readers that took `x` indexed it unchecked and panicked on a state of
/// the wrong length (and on an element beyond the mesh); `Stress::dimensionless` divided by
/// `EA = 0` into NaN; a NaN rotation threshold counted nothing and reported 0. Each is now a
/// typed error (or `None`), and the right inputs still give the same numbers.
#[test]
fn state_readers_refuse_a_state_or_id_that_does_not_fit() {
    use mikado_core::{ElementId, RotationId};
    use mikado_rve::{Report, Stress};
    let mesh = rve_mesh(20, 2.0, 1, CrosslinkKind::Rigid, 1);
    let p = NetworkProblem::new(&mesh, section(0.01), MacroSet::ALL).unwrap();
    let x = p.affine_state([0.0, 0.0, 0.05]).unwrap();
    let n = x.len();
    let short = &x[..n - 1];
    let long: Vec<f64> = x.iter().copied().chain([0.0]).collect();
    let e0 = ElementId::new(0);
    for bad in [short, &long[..], &[][..]] {
        let len = |r: RveError| matches!(r, RveError::StateLength { got, expected } if got == bad.len() && expected == n);
        assert!(len(p.macro_values(bad).unwrap_err()));
        assert!(len(p.element_local_dofs(bad, e0).unwrap_err()));
        assert!(len(p.element_chord(bad, e0).unwrap_err()));
        assert!(len(p.element_local(bad, e0).unwrap_err()));
        assert!(len(p.element_energy(bad, e0).unwrap_err()));
        assert!(len(p.element_energies(bad).unwrap_err()));
        assert!(len(p.energies(bad).unwrap_err()));
        assert!(len(p.max_local_rotation(bad).unwrap_err()));
        assert!(len(p.fraction_rotated_beyond(bad, 1.0).unwrap_err()));
        assert!(len(p.rotation(bad, RotationId::new(0)).unwrap_err()));
        assert!(len(Report::at(&p, bad).unwrap_err()));
    }
    let beyond = ElementId::new(p.n_elements());
    assert!(matches!(
        p.element_chord(&x, beyond),
        Err(RveError::ElementOutOfRange { element, n_elements }) if element == beyond && n_elements == p.n_elements()
    ));
    assert!(p.element_local_dofs(&x, beyond).is_err());
    assert!(p.element_energy(&x, beyond).is_err());
    assert_eq!(p.element_geometry(beyond), None);
    assert!(matches!(
        p.rotation(&x, RotationId::new(mesh.n_rotations)),
        Err(RveError::RotationOutOfRange { .. })
    ));
    // A NaN or negative threshold is an error, not a fraction of 0.
    for t in [f64::NAN, -0.1] {
        assert!(matches!(
            p.fraction_rotated_beyond(&x, t),
            Err(RveError::InvalidOption {
                field: "rotation threshold",
                ..
            })
        ));
    }
    assert_eq!(p.fraction_rotated_beyond(&x, f64::INFINITY).unwrap(), 0.0);
    // The checked readers agree with the report of the same state.
    let r = Report::at(&p, &x).unwrap();
    assert_eq!(r.energies, p.energies(&x).unwrap());
    assert_eq!(p.macro_values(&x).unwrap(), [0.0, 0.0, 0.05]);
    // Stress::dimensionless and Moduli::dimensionless check L and EA.
    let s = Stress {
        sigma1: 1.0,
        sigma2: 2.0,
        tau: 3.0,
    };
    assert_eq!(s.dimensionless(2.0, 4.0).unwrap().tau, 1.5);
    for (l, ea) in [
        (1.0, 0.0),
        (1.0, -1.0),
        (0.0, 1.0),
        (f64::NAN, 1.0),
        (1.0, f64::INFINITY),
    ] {
        assert!(
            matches!(s.dimensionless(l, ea), Err(RveError::InvalidOption { .. })),
            "L = {l}, EA = {ea}"
        );
    }
}
