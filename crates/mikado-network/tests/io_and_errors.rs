//! Determinism, exact JSON round trips, the filament-list path, and typed errors for bad input.

use mikado_network::{
    BoundaryModel, CrosslinkKind, FilamentCount, FilamentList, FilamentSpec, GeneratorOptions,
    MeshOptions, Network, NetworkDocument, NetworkError,
};

fn opts(seed: u64) -> GeneratorOptions {
    GeneratorOptions {
        box_size: [4.0, 3.0],
        count: FilamentCount::Density(13.0),
        seed,
        ..Default::default()
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_network() {
    let a = Network::generate(&opts(5)).unwrap().to_json();
    let b = Network::generate(&opts(5)).unwrap().to_json();
    let c = Network::generate(&opts(6)).unwrap().to_json();
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn seed_stream_is_pinned() {
    // Portability guard: the first centre of seed 1 (ChaCha8, rand 0.9 `random::<f64>()`).
    // If this changes, every stored network changes: bump it only on purpose.
    let net = Network::generate(&GeneratorOptions {
        count: FilamentCount::Number(1),
        seed: 1,
        ..Default::default()
    })
    .unwrap();
    let f = &net.filaments[0];
    assert_eq!(f.center, [1.6099426546593922, 0.3215348357191279]);
    assert_eq!(f.theta, 1.8741490818491378);
    let again = Network::generate(&GeneratorOptions {
        count: FilamentCount::Number(3),
        seed: 1,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(
        f, &again.filaments[0],
        "a prefix of the stream does not depend on N"
    );
}

#[test]
fn network_json_round_trip_is_exact() {
    for undulated in [false, true] {
        let mut o = opts(9);
        if undulated {
            o.persistence_length = Some(3.0);
        }
        let mut net = Network::generate(&o).unwrap();
        net.prune(BoundaryModel::Periodic).unwrap();
        let text = net.to_json();
        let back = Network::from_json(&text).unwrap();
        assert_eq!(back, net);
        assert_eq!(back.to_json(), text);
        // With its mesh.
        let mesh = net.mesh(&MeshOptions::default()).unwrap();
        let doc = NetworkDocument {
            network: net,
            mesh: Some(mesh),
        };
        let t = doc.to_json();
        let d2 = NetworkDocument::from_json(&t).unwrap();
        assert_eq!(d2, doc);
        assert_eq!(d2.to_json(), t);
    }
}

#[test]
fn filament_list_round_trip_rebuilds_the_same_network() {
    for lp in [None, Some(2.0)] {
        let mut o = opts(3);
        o.persistence_length = lp;
        let net = Network::generate(&o).unwrap();
        let list = net.filament_list();
        let text = list.to_json();
        let back = FilamentList::from_json(&text).unwrap();
        assert_eq!(back, list);
        let rebuilt = Network::from_filament_list(&back).unwrap();
        assert_eq!(rebuilt.filaments.len(), net.filaments.len());
        assert_eq!(rebuilt.crosslinks.len(), net.crosslinks.len());
        assert_eq!(rebuilt.segments.len(), net.segments.len());
        for (a, b) in rebuilt.crosslinks.iter().zip(&net.crosslinks) {
            assert_eq!(a.members.len(), b.members.len());
            for (ma, mb) in a.members.iter().zip(&b.members) {
                assert_eq!(ma.filament, mb.filament);
                // Straight filaments are rebuilt from centre and angle: rounding only.
                assert!((ma.arc - mb.arc).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn plain_filament_list_format() {
    let text = r#"{"box": [2, 2], "filaments": [
        {"x": 1.0, "y": 1.0, "theta": 0.0, "length": 1.0},
        {"x": 1.0, "y": 1.0, "theta": 1.5707963267948966, "length": 1.0}]}"#;
    let list = FilamentList::from_json(text).unwrap();
    let net = Network::from_filament_list(&list).unwrap();
    assert_eq!(net.crosslinks.len(), 1);
    assert_eq!(net.crosslinks[0].position, [1.0, 1.0]);
    let out = net.filament_list().to_json();
    assert!(out.contains("\"box\"") && out.contains("\"theta\"") && !out.contains("points"));
}

fn field_of(e: &NetworkError) -> String {
    match e {
        NetworkError::InvalidValue { field, .. }
        | NetworkError::InvalidCount { field, .. }
        | NetworkError::FilamentTooLong { field, .. } => field.clone(),
        other => panic!("unexpected variant {other:?}"),
    }
}

#[test]
fn bad_generator_options_name_the_field() {
    let cases: Vec<(GeneratorOptions, &str)> = vec![
        (
            GeneratorOptions {
                box_size: [0.0, 4.0],
                ..opts(0)
            },
            "box_size[0]",
        ),
        (
            GeneratorOptions {
                box_size: [4.0, -1.0],
                ..opts(0)
            },
            "box_size[1]",
        ),
        (
            GeneratorOptions {
                box_size: [f64::NAN, 4.0],
                ..opts(0)
            },
            "box_size[0]",
        ),
        (
            GeneratorOptions {
                count: FilamentCount::Density(0.0),
                ..opts(0)
            },
            "density",
        ),
        (
            GeneratorOptions {
                count: FilamentCount::Density(f64::NAN),
                ..opts(0)
            },
            "density",
        ),
        (
            GeneratorOptions {
                count: FilamentCount::Number(0),
                ..opts(0)
            },
            "count",
        ),
        (
            GeneratorOptions {
                count: FilamentCount::Density(1e-3),
                ..opts(0)
            },
            "density (N = round(density lx ly / L^2))",
        ),
        (
            GeneratorOptions {
                length: f64::INFINITY,
                ..opts(0)
            },
            "length",
        ),
        (
            GeneratorOptions {
                length: 1.6,
                ..opts(0)
            },
            "length",
        ),
        (
            GeneratorOptions {
                persistence_length: Some(0.0),
                ..opts(0)
            },
            "persistence_length",
        ),
        (
            GeneratorOptions {
                chain_pieces: 0,
                ..opts(0)
            },
            "chain_pieces",
        ),
    ];
    for (o, field) in cases {
        let e = Network::generate(&o).unwrap_err();
        assert_eq!(field_of(&e), field, "{e}");
        assert!(e.to_string().contains(field), "{e}");
    }
    let e = Network::generate(&GeneratorOptions {
        length: 1.6,
        ..opts(0)
    })
    .unwrap_err();
    assert!(matches!(e, NetworkError::FilamentTooLong { limit, .. } if limit == 1.5));
    // Allowed explicitly: accepted.
    assert!(Network::generate(&GeneratorOptions {
        length: 1.6,
        allow_long_filaments: true,
        count: FilamentCount::Number(20),
        ..opts(0)
    })
    .is_ok());
}

/// The crossing guard: Buffon's `N (N − 1) L² / (π lx ly)` above 1e8 is refused by `validate`
/// (before anything is allocated, so this test allocates nothing large), just below it is not,
/// and the estimate is within its statistical error of a generated network's crosslink count.
#[test]
fn a_density_with_more_expected_crossings_than_the_guard_is_refused_before_allocating() {
    // 4L x 4L: N = 16 ρ̄, crossings = N (N - 1) / (16 π); 1e8 is reached at ρ̄ ≈ 4431.
    let at = |rho: f64| GeneratorOptions {
        box_size: [4.0, 4.0],
        count: FilamentCount::Density(rho),
        ..opts(1)
    };
    let err = at(1e6).validate().unwrap_err();
    match &err {
        NetworkError::TooManyCrossings {
            filaments,
            crossings,
            ..
        } => {
            assert_eq!(*filaments, 16_000_000);
            let expect = 16e6 * (16e6 - 1.0) / (16.0 * std::f64::consts::PI);
            assert!((crossings / expect - 1.0).abs() < 1e-12);
        }
        other => panic!("unexpected {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("1e8") && text.contains("lower the density"),
        "{text}"
    );
    assert!(matches!(
        at(4500.0).validate(),
        Err(NetworkError::TooManyCrossings { .. })
    ));
    assert_eq!(at(4400.0).validate().unwrap(), 70_400);
    assert!(Network::generate(&at(1e6)).is_err());
    // The estimate against a generated network (ρ̄ 13, 4L x 3L): the crosslink count is a sum
    // of nearly independent pair events, Poisson-like, so its standard deviation is about √E
    // ≈ 25; 5 of them allow for that, and for crossings merged at the merge distance.
    let o = opts(3);
    let e = o.expected_crossings().unwrap();
    let net = Network::generate(&o).unwrap();
    let got = net.crosslinks.len() as f64;
    assert!(
        (got - e).abs() < 5.0 * e.sqrt(),
        "{got} crosslinks against {e} expected"
    );
}

#[test]
fn bad_filament_lists_and_json_give_typed_errors() {
    let e = FilamentList::from_json("{not json").unwrap_err();
    assert!(matches!(e, NetworkError::Json { .. }));
    let e = FilamentList::from_json(r#"{"box": [1, 1], "filaments": [{"x": 0.5}]}"#).unwrap_err();
    assert!(e.to_string().contains("missing field `y`"), "{e}");
    let e = Network::from_json(r#"{"box_size": [1, 1]}"#).unwrap_err();
    assert!(matches!(e, NetworkError::Json { .. }));

    let bad = |spec: FilamentSpec| Network::from_filaments([2.0, 2.0], vec![spec]).unwrap_err();
    assert_eq!(
        field_of(&bad(FilamentSpec::new(1.0, 1.0, 0.0, -1.0))),
        "filaments[0].length"
    );
    assert_eq!(
        field_of(&bad(FilamentSpec::new(f64::NAN, 1.0, 0.0, 1.0))),
        "filaments[0].x"
    );
    assert_eq!(
        field_of(&bad(FilamentSpec::new(1.0, 1.0, f64::INFINITY, 1.0))),
        "filaments[0].theta"
    );
    assert!(matches!(
        bad(FilamentSpec::new(1.0, 1.0, 0.0, 1.5)),
        NetworkError::FilamentTooLong { .. }
    ));
    let e = Network::from_filaments([0.0, 2.0], vec![]).unwrap_err();
    assert_eq!(field_of(&e), "box[0]");
    // An imported network that refers to a missing filament.
    let mut net = Network::generate(&opts(1)).unwrap();
    net.crosslinks[0].members[0].filament = mikado_core::FilamentId(1_000_000);
    let e = Network::from_json(&net.to_json()).unwrap_err();
    assert!(matches!(e, NetworkError::Inconsistent { .. }));
    let mut net = Network::generate(&opts(1)).unwrap();
    net.crosslinks[3].position[1] = 3.0; // ly = 3: outside [0, ly)
    let e = Network::from_json(&net.to_json()).unwrap_err();
    assert_eq!(field_of(&e), "crosslinks[3].position[1]");
    let mut net = Network::generate(&opts(1)).unwrap();
    net.filaments[2].arcs[1] = 0.0;
    let e = Network::from_json(&net.to_json()).unwrap_err();
    assert!(matches!(e, NetworkError::Inconsistent { .. }), "{e}");
}

#[test]
fn bad_mesh_options_and_model_mismatch() {
    let mut net = Network::generate(&opts(2)).unwrap();
    let e = net
        .mesh(&MeshOptions {
            elements_per_segment: 0,
            ..Default::default()
        })
        .unwrap_err();
    assert_eq!(field_of(&e), "elements_per_segment");
    let e = net
        .mesh(&MeshOptions {
            max_element_length: Some(-0.1),
            ..Default::default()
        })
        .unwrap_err();
    assert_eq!(field_of(&e), "max_element_length");
    net.prune(BoundaryModel::Periodic).unwrap();
    let e = net
        .mesh(&MeshOptions {
            model: BoundaryModel::UnitCell,
            crosslinks: CrosslinkKind::Rigid,
            ..Default::default()
        })
        .unwrap_err();
    assert!(matches!(e, NetworkError::PruningModelMismatch { .. }));
}

/// `Network::with_degeneracy` builds the crosslinks again: a merge distance above the gap
/// between two crossings on a filament makes them one crosslink of three filaments, the same
/// network as if it had been built with that policy; the generator record follows the new
/// policy and the pruning record is dropped. An invalid policy is refused.
#[test]
fn with_degeneracy_rebuilds_the_crosslinks() {
    use mikado_network::{DegeneracyPolicy, NetworkBuilder, DEFAULT_MERGE_DISTANCE};
    use std::f64::consts::FRAC_PI_2;
    let specs = vec![
        FilamentSpec::new(1.0, 1.0, 0.0, 1.0),
        FilamentSpec::new(0.8, 1.0, FRAC_PI_2, 1.0),
        FilamentSpec::new(0.8005, 1.2, FRAC_PI_2, 1.0),
        FilamentSpec::new(1.3, 1.0, FRAC_PI_2, 1.0),
    ];
    let mut net = Network::from_filaments([3.0, 3.0], specs.clone()).unwrap();
    assert_eq!(net.degeneracy.coincidence_tolerance, DEFAULT_MERGE_DISTANCE);
    assert_eq!(
        net.crosslinks.len(),
        3,
        "5e-4 apart, above the default 1e-4"
    );
    net.prune(BoundaryModel::Periodic).unwrap();
    let policy = DegeneracyPolicy {
        coincidence_tolerance: 1e-3,
        ..DegeneracyPolicy::default()
    };
    let merged = net.with_degeneracy(policy).unwrap();
    assert_eq!(merged.crosslinks.len(), 2);
    assert_eq!(merged.crosslinks[0].members.len(), 3);
    assert!(merged.pruning.is_none());
    let direct = NetworkBuilder::new([3.0, 3.0])
        .filaments(specs)
        .degeneracy(policy)
        .build()
        .unwrap();
    assert_eq!(merged, direct);

    let generated = Network::generate(&opts(5)).unwrap();
    let again = generated.with_degeneracy(policy).unwrap();
    assert_eq!(again.generator.as_ref().unwrap().degeneracy, policy);
    assert!(again.crosslinks.len() <= generated.crosslinks.len());
    let bad = DegeneracyPolicy {
        coincidence_tolerance: -1.0,
        ..DegeneracyPolicy::default()
    };
    let e = generated.with_degeneracy(bad).unwrap_err();
    assert!(e.to_string().contains("coincidence_tolerance"), "{e}");
}
