//! Issue 12: `prune` and `mesh` validate the network they are given (its fields are public),
//! and a filament given twice is an error naming both indices unless allowed.

use mikado_network::{
    BoundaryModel, FilamentCount, FilamentSpec, GeneratorOptions, MeshOptions, Network,
    NetworkBuilder, NetworkError,
};

fn generated() -> Network {
    Network::generate(&GeneratorOptions::new(
        [3.0, 3.0],
        FilamentCount::Density(13.0),
        4,
    ))
    .unwrap()
}

/// A NaN arc once reached `partial_cmp().expect("finite arcs")` in the pruning and meshing
/// sorts; now both refuse the network with the check's error and leave it unchanged.
#[test]
fn prune_and_mesh_refuse_an_edited_network_instead_of_panicking() {
    for edit in [
        |n: &mut Network| n.crosslinks[0].members[0].arc = f64::NAN,
        |n: &mut Network| n.filaments[1].arcs[1] = f64::NAN,
        |n: &mut Network| n.filaments[0].length = -1.0,
        |n: &mut Network| n.crosslinks[2].members[1].filament = mikado_core::FilamentId(1 << 30),
    ] {
        let mut net = generated();
        edit(&mut net);
        let before = net.clone();
        for model in [BoundaryModel::Periodic, BoundaryModel::UnitCell] {
            let e = net.prune(model).unwrap_err();
            assert!(
                matches!(
                    e,
                    NetworkError::InvalidValue { .. } | NetworkError::Inconsistent { .. }
                ),
                "{e}"
            );
            // (Compared as JSON: the edit may be a NaN, which is not equal to itself.)
            assert_eq!(
                net.to_json(),
                before.to_json(),
                "a refused prune leaves it unchanged"
            );
            assert!(net.mesh(&MeshOptions::default()).is_err());
        }
    }
}

#[test]
fn a_filament_given_twice_is_an_error_naming_both() {
    let a = FilamentSpec::new(1.0, 1.0, 0.3, 1.0);
    let b = FilamentSpec::new(1.5, 0.7, 1.9, 1.0);
    let c = FilamentSpec::new(0.6, 1.4, 2.6, 1.0);
    let e =
        Network::from_filaments([3.0, 3.0], vec![a.clone(), b.clone(), c, b.clone()]).unwrap_err();
    assert_eq!(
        e,
        NetworkError::DuplicateFilament {
            first: 1,
            second: 3
        }
    );
    assert!(
        e.to_string().contains("filaments[1] and filaments[3]"),
        "{e}"
    );
    // The same filament given as a polyline run backwards is the same filament.
    let pts = vec![[0.5, 0.5], [1.0, 0.9], [1.4, 0.7]];
    let len = (0.5f64).hypot(0.4) + (0.4f64).hypot(0.2);
    let fwd = FilamentSpec {
        points: Some(pts.clone()),
        ..FilamentSpec::new(1.0, 0.9, 0.0, len)
    };
    let back = FilamentSpec {
        points: Some(pts.into_iter().rev().collect()),
        ..fwd.clone()
    };
    let e = Network::from_filaments([3.0, 3.0], vec![fwd.clone(), a.clone(), back.clone()])
        .unwrap_err();
    assert!(
        matches!(
            e,
            NetworkError::DuplicateFilament {
                first: 0,
                second: 2
            }
        ),
        "{e}"
    );
    // The documented opt-in accepts them, each copy a filament of its own.
    let net = NetworkBuilder::new([3.0, 3.0])
        .filaments([a.clone(), b.clone(), b])
        .allow_duplicate_filaments(true)
        .build()
        .unwrap();
    assert_eq!(net.filaments.len(), 3);
    // Distinct filaments are never taken for duplicates.
    assert!(Network::from_filaments(
        [3.0, 3.0],
        vec![a.clone(), FilamentSpec::new(1.0, 1.0, 0.3, 0.9)]
    )
    .is_ok());
}

/// `Mesh::node` and `Mesh::element` are bounds-checked (issue 12: they indexed out of bounds).
#[test]
fn mesh_lookups_are_bounds_checked() {
    let mut net = generated();
    net.prune(BoundaryModel::Periodic).unwrap();
    let mesh = net.mesh(&MeshOptions::default()).unwrap();
    let last = mikado_core::NodeId::new(mesh.nodes.len() - 1);
    assert_eq!(mesh.node(last), mesh.nodes.last());
    assert!(mesh
        .node(mikado_core::NodeId::new(mesh.nodes.len()))
        .is_none());
    assert!(mesh
        .node(mikado_core::NodeId::new(usize::MAX / 2))
        .is_none());
    let e = mikado_core::ElementId::new(mesh.elements.len());
    assert!(mesh.element(e).is_none());
    assert_eq!(
        mesh.element(mikado_core::ElementId::new(0)),
        mesh.elements.first()
    );
}

/// The duplicate check also guards the paths that skip the builder (issue 12): a network whose
/// public filament list was given a copy, or JSON with a filament twice, is refused by
/// `check`, `from_json`, `prune` and `mesh`; a network built with the opt-in keeps it through
/// JSON and pruning.
#[test]
fn duplicates_are_checked_outside_the_builder() {
    let mut net = generated();
    let copy = net.filaments[3].clone();
    net.filaments.push(copy);
    let last = net.filaments.len() - 1;
    let dup = |e: &NetworkError| matches!(e, NetworkError::DuplicateFilament { first: 3, second } if *second == last);
    assert!(dup(&net.check().unwrap_err()));
    assert!(dup(&Network::from_json(&net.to_json()).unwrap_err()));
    assert!(dup(&net.mesh(&MeshOptions::default()).unwrap_err()));
    let before = net.clone();
    assert!(dup(&net.prune(BoundaryModel::Periodic).unwrap_err()));
    assert_eq!(net, before);

    let a = FilamentSpec::new(1.0, 1.0, 0.2, 1.0);
    let mut allowed = NetworkBuilder::new([3.0, 3.0])
        .filaments([a.clone(), a, FilamentSpec::new(1.0, 1.0, 1.4, 1.0)])
        .allow_duplicate_filaments(true)
        .build()
        .unwrap();
    assert!(allowed.allow_duplicate_filaments);
    let back = Network::from_json(&allowed.to_json()).unwrap();
    assert_eq!(back, allowed);
    allowed.prune(BoundaryModel::Periodic).unwrap();
    // Without the flag (JSON from before it existed), the same list is refused.
    let mut text = allowed.to_json();
    text = text.replace(",\"allow_duplicate_filaments\":true", "");
    assert!(matches!(
        Network::from_json(&text).unwrap_err(),
        NetworkError::DuplicateFilament {
            first: 0,
            second: 1
        }
    ));
}

/// `Mesh::reference_chord` and `Mesh::affine_origin` are bounds-checked: an element of another
/// mesh whose node ids are out of range gives `None` instead of indexing out of bounds.
#[test]
fn reference_chord_is_bounds_checked() {
    let mut net = generated();
    net.prune(BoundaryModel::Periodic).unwrap();
    let mesh = net.mesh(&MeshOptions::default()).unwrap();
    let e = mesh.elements[0].clone();
    assert!(mesh.reference_chord(&e).is_some());
    let mut foreign = e.clone();
    foreign.nodes[1] = mikado_core::NodeId::new(mesh.nodes.len());
    assert_eq!(mesh.reference_chord(&foreign), None);
    assert!(mesh.affine_origin().is_some());
    let mut broken = mesh.clone();
    for el in &mut broken.elements {
        el.nodes = [mikado_core::NodeId::new(usize::MAX / 2); 2];
    }
    assert_eq!(broken.affine_origin(), None);
}

/// With `allow_long_filaments`, a filament is still at most `MAX_LONG_FILAMENT_WRAPS` times the
/// smaller box edge: a filament of length 1 in a box 1e-300 wide once made the crossing search
/// run out of memory (the no-panic property test found it).
#[test]
fn long_filaments_are_bounded_even_when_allowed() {
    let e = NetworkBuilder::new([1e-300, 3.0])
        .filament(FilamentSpec::new(0.0, 1.0, 0.3, 1.0))
        .allow_long_filaments(true)
        .build()
        .unwrap_err();
    assert!(matches!(e, NetworkError::FilamentTooLong { .. }), "{e}");
    // Twice the box is still allowed.
    assert!(NetworkBuilder::new([3.0, 3.0])
        .filament(FilamentSpec::new(1.0, 1.0, 0.3, 6.0))
        .allow_long_filaments(true)
        .build()
        .is_ok());
    assert_eq!(mikado_network::MAX_LONG_FILAMENT_WRAPS, 100.0);
}

/// `Network::crosslinks_on` checks its filament id (it indexed out of bounds), and
/// `Network::check` bounds a filament's length by `MAX_LONG_FILAMENT_WRAPS` box edges also for a
/// network that did not come through the builder.
#[test]
fn crosslinks_on_and_check_refuse_what_does_not_fit() {
    let net = generated();
    let f = mikado_core::FilamentId::new(0);
    let on = net.crosslinks_on(f).unwrap();
    assert!(on.windows(2).all(|w| w[0].0 <= w[1].0));
    let beyond = mikado_core::FilamentId::new(net.filaments.len());
    assert!(matches!(
        net.crosslinks_on(beyond),
        Err(NetworkError::Inconsistent { .. })
    ));
    let mut tiny = net.clone();
    tiny.box_size = [1e-300, 3.0];
    assert!(matches!(
        tiny.check(),
        Err(NetworkError::FilamentTooLong { .. })
    ));
}
