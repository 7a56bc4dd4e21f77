//! Scene files: parsing, unknown keys, out-of-range values, overrides, round trip through TOML.

use mikado::scene::{LiquidKind, NetworkSource};
use mikado::{
    BcSet, CrosslinkKind, Liquid, MacroDof, Model, Overrides, Scene, SceneError, SolverKind,
};
use std::path::{Path, PathBuf};

const MINIMAL: &str = r#"
[network]
density = 13.0

[[stages]]
steps = 10
gamma = 0.2
"#;

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_toml_str(text, "test.toml")
}

#[test]
fn minimal_scene_takes_the_documented_defaults() {
    let s = parse(MINIMAL).unwrap();
    let c = s.config().unwrap();
    assert_eq!(c.model, Model::Rve);
    assert_eq!(c.crosslinks, CrosslinkKind::Rigid);
    assert_eq!(c.material.ea, 1.0);
    assert!((c.material.bending_length() - 1e-3).abs() < 1e-15);
    assert_eq!(c.mesh.elements_per_segment, 1);
    assert_eq!(c.mesh.max_element_fraction, Some(0.1));
    assert_eq!(c.mesh.max_element_length, None);
    assert_eq!(c.mesh.min_element_bending_lengths, 1.0);
    assert_eq!(c.liquid, Liquid::None);
    assert_eq!(c.solver.kind, SolverKind::Newton);
    assert_eq!(c.stages.len(), 1);
    assert_eq!(c.stages[0].name, "stage1");
    assert_eq!(c.stages[0].spec(MacroDof::U12).target, Some(0.2));
    assert_eq!(c.stages[0].bc_set(), BcSet::Fixed);
    match s.network.source(Path::new(".")).unwrap() {
        NetworkSource::Generate {
            density,
            box_size,
            seed,
            length,
            merge_distance,
        } => {
            assert_eq!(
                (density, box_size, seed, length, merge_distance),
                (
                    13.0,
                    [4.0, 4.0],
                    1,
                    1.0,
                    mikado::scene::DEFAULT_MERGE_DISTANCE
                )
            );
        }
        other => panic!("expected a generated network, got {other:?}"),
    }
}

fn assert_parse_error_names(text: &str, key: &str) {
    match parse(text) {
        Err(SceneError::Parse { message, .. }) => {
            assert!(
                message.contains(key),
                "message `{message}` does not name `{key}`"
            )
        }
        other => panic!("expected a parse error naming `{key}`, got {other:?}"),
    }
}

#[test]
fn unknown_keys_are_errors_naming_the_key() {
    assert_parse_error_names(&format!("colour = 1\n{MINIMAL}"), "colour");
    assert_parse_error_names(
        "[network]\ndensity = 13.0\ndensitty = 3\n[[stages]]\nsteps = 1\n",
        "densitty",
    );
    assert_parse_error_names(
        "[network]\ndensity = 13.0\n[[stages]]\nsteps = 1\ngama = 0.5\n",
        "gama",
    );
    for section in ["material", "mesh", "liquid", "solver", "outputs"] {
        assert_parse_error_names(
            &format!("{MINIMAL}\n[{section}]\nbogus_key = 1\n"),
            "bogus_key",
        );
    }
}

fn assert_out_of_range(text: &str, key: &str) {
    let err = parse(text)
        .and_then(|s| s.config().map(|_| ()))
        .unwrap_err();
    match &err {
        SceneError::OutOfRange { key: k, .. } => assert_eq!(k, key, "{err}"),
        other => panic!("expected out of range `{key}`, got {other:?}"),
    }
    assert!(err.to_string().contains(key));
}

fn assert_network_out_of_range(text: &str, key: &str) {
    let s = parse(text).unwrap();
    match s.network.source(Path::new(".")) {
        Err(SceneError::OutOfRange { key: k, .. }) => assert_eq!(k, key),
        other => panic!("expected out of range `{key}`, got {other:?}"),
    }
}

#[test]
fn out_of_range_values_are_errors_naming_the_key() {
    let with = |extra: &str| format!("{MINIMAL}\n{extra}\n");
    assert_out_of_range(
        &with("[material]\nbending_length = -1e-3"),
        "material.bending_length",
    );
    assert_out_of_range(&with("[material]\nea = 0.0"), "material.ea");
    assert_out_of_range(&with("[material]\nei = nan"), "material.ei");
    assert_out_of_range(
        &with("[mesh]\nelements_per_segment = 0"),
        "mesh.elements_per_segment",
    );
    assert_out_of_range(
        &with("[mesh]\nmax_element_length = 0.0"),
        "mesh.max_element_length",
    );
    assert_out_of_range(
        &with("[mesh]\nmin_element_bending_lengths = -1.0"),
        "mesh.min_element_bending_lengths",
    );
    assert_out_of_range(&with("[solver]\ntolerance = 2.0"), "solver.tolerance");
    assert_out_of_range(
        &with("[solver]\nmax_iterations = 0"),
        "solver.max_iterations",
    );
    assert_out_of_range(
        &with("[liquid]\nkind = \"penalty\"\nbulk_modulus = -5.0"),
        "liquid.bulk_modulus",
    );
    assert_out_of_range(
        &with("[liquid]\nkind = \"incompressible\"\ndiameter = -1.0"),
        "liquid.diameter",
    );
    assert_out_of_range(
        "[network]\ndensity = 13.0\n[[stages]]\nsteps = 0\ngamma = 0.2\n",
        "stages[0].steps",
    );
    assert_out_of_range(
        "[network]\ndensity = 13.0\n[[stages]]\nsteps = 3\n[[stages]]\nsteps = 3\ngamma = inf\n",
        "stages[1].gamma",
    );
    assert_network_out_of_range(
        "[network]\ndensity = -2.0\n[[stages]]\nsteps = 1\n",
        "network.density",
    );
    assert_network_out_of_range(
        "[network]\ndensity = 2.0\nbox = [4.0, 0.0]\n[[stages]]\nsteps = 1\n",
        "network.box[1]",
    );
    // A negative count cannot even be parsed as an unsigned integer: a parse error naming it.
    assert_parse_error_names(
        "[network]\ndensity = 1.0\n[[stages]]\nsteps = -3\n",
        "steps",
    );
}

#[test]
fn conflicting_keys_are_errors() {
    let s = parse("[network]\ndensity = 13.0\nfile = \"n.json\"\n[[stages]]\nsteps = 1\n").unwrap();
    assert!(matches!(
        s.network.source(Path::new(".")),
        Err(SceneError::Conflict { .. })
    ));
    let s = parse(&format!(
        "{MINIMAL}\n[material]\nbending_length = 1e-3\nei = 1e-6\n"
    ))
    .unwrap();
    assert!(matches!(s.config(), Err(SceneError::Conflict { .. })));
    // A DOF both prescribed (eps2) and free (bc = free): the stage is named.
    let s = parse("[network]\ndensity = 13.0\n[[stages]]\nname = \"squash\"\nsteps = 2\neps2 = -0.1\nbc = \"free\"\n").unwrap();
    let e = s.config().unwrap_err().to_string();
    assert!(e.contains("squash") && e.contains("U2"), "{e}");
    // The unit cell only shears.
    let s = parse(
        "model = \"unit-cell\"\n[network]\ndensity = 13.0\n[[stages]]\nsteps = 2\neps1 = 0.1\n",
    )
    .unwrap();
    assert!(s
        .config()
        .unwrap_err()
        .to_string()
        .contains("unit cell only shears"));
    let s = parse(&format!("{MINIMAL}\n[liquid]\nbulk_modulus = 3.0\n")).unwrap();
    assert!(matches!(s.config(), Err(SceneError::Conflict { .. })));
}

#[test]
fn resolved_scene_round_trips_through_toml() {
    let s = parse(MINIMAL).unwrap();
    let r = s.resolved(Path::new(".")).unwrap();
    let text = r.to_toml().unwrap();
    let back = parse(&text).unwrap();
    assert_eq!(back, r);
    assert_eq!(back.config().unwrap(), s.config().unwrap());
    // Every default is written out.
    for key in [
        "bending_length",
        "box",
        "seed",
        "elements_per_segment",
        "tolerance",
        "name",
    ] {
        assert!(text.contains(key), "resolved scene lacks `{key}`:\n{text}");
    }
    let b = Scene::builtin_example();
    let back = parse(&b.to_toml().unwrap()).unwrap();
    assert_eq!(back, b);
}

#[test]
fn builtin_example_is_the_documented_one() {
    let b = Scene::builtin_example();
    let c = b.config().unwrap();
    assert_eq!(c.model, Model::Rve);
    assert!((c.material.bending_length() - 1e-3).abs() < 1e-15);
    assert_eq!(c.stages.len(), 1);
    assert_eq!(c.stages[0].steps, 50);
    assert_eq!(c.stages[0].spec(MacroDof::U12).target, Some(0.5));
    assert_eq!(c.stages[0].bc_set(), BcSet::Fixed);
    assert_eq!(
        b.network.source(Path::new(".")).unwrap(),
        NetworkSource::Generate {
            density: 13.0,
            box_size: [4.0, 4.0],
            seed: 1,
            length: 1.0,
            merge_distance: mikado::scene::DEFAULT_MERGE_DISTANCE,
        }
    );
}

/// The override logic of `mikado run`'s flags.
#[test]
fn overrides_replace_what_they_name() {
    let mut s = Scene::builtin_example();
    s.apply(&Overrides {
        density: Some(38.0),
        box_size: Some([3.0, 2.0]),
        seed: Some(9),
        model: Some(Model::UnitCell),
        crosslinks: Some(CrosslinkKind::Hinged),
        bending_length: Some(2e-3),
        elements_per_segment: Some(3),
        max_element_length: Some(0.05),
        gamma_max: Some(0.3),
        steps: Some(7),
        solver: Some(SolverKind::Fire),
        ..Overrides::default()
    })
    .unwrap();
    let c = s.config().unwrap();
    assert_eq!(c.mesh.max_element_fraction, Some(0.05));
    assert_eq!(c.model, Model::UnitCell);
    assert_eq!(c.crosslinks, CrosslinkKind::Hinged);
    assert!((c.material.bending_length() - 2e-3).abs() < 1e-15);
    assert_eq!(c.mesh.elements_per_segment, 3);
    assert_eq!(c.stages[0].steps, 7);
    assert_eq!(c.stages[0].spec(MacroDof::U12).target, Some(0.3));
    assert_eq!(c.solver.kind, SolverKind::Fire);
    assert_eq!(
        s.network.source(Path::new(".")).unwrap(),
        NetworkSource::Generate {
            density: 38.0,
            box_size: [3.0, 2.0],
            seed: 9,
            length: 1.0,
            merge_distance: mikado::scene::DEFAULT_MERGE_DISTANCE,
        }
    );

    // Liquid flags.
    let mut s = Scene::builtin_example();
    s.apply(&Overrides {
        liquid: Some(LiquidKind::Penalty),
        bulk_modulus: Some(1e4),
        diameter: Some(1e-3),
        bc: Some(BcSet::Free),
        ..Overrides::default()
    })
    .unwrap();
    let c = s.config().unwrap();
    assert_eq!(
        c.liquid,
        Liquid::Penalty {
            bulk_modulus: 1e4,
            diameter: 1e-3
        }
    );
    assert_eq!(c.stages[0].bc_set(), BcSet::Free);

    // --bulk-modulus without a penalty liquid, --filaments with --density: conflicts.
    let mut s = Scene::builtin_example();
    assert!(matches!(
        s.apply(&Overrides {
            bulk_modulus: Some(1.0),
            ..Overrides::default()
        }),
        Err(SceneError::Conflict { .. })
    ));
    assert!(matches!(
        s.apply(&Overrides {
            filaments: Some(PathBuf::from("f.json")),
            density: Some(3.0),
            ..Overrides::default()
        }),
        Err(SceneError::Conflict { .. })
    ));
    // --filaments replaces a generated network.
    let mut s = Scene::builtin_example();
    s.apply(&Overrides {
        filaments: Some(PathBuf::from("f.json")),
        ..Overrides::default()
    })
    .unwrap();
    assert_eq!(
        s.network.source(Path::new("/base")).unwrap(),
        NetworkSource::Filaments {
            path: PathBuf::from("/base/f.json"),
            merge_distance: mikado::scene::DEFAULT_MERGE_DISTANCE,
        }
    );
    // A flag value out of range is reported by the scene check, naming the key.
    let mut s = Scene::builtin_example();
    s.apply(&Overrides {
        steps: Some(0),
        ..Overrides::default()
    })
    .unwrap();
    assert!(s
        .config()
        .unwrap_err()
        .to_string()
        .contains("stages[0].steps"));
}

/// `network.merge_distance` reaches the generator (crossings closer than it along a filament
/// become one crosslink, so no element is shorter than it) and is range-checked with the key's
/// name, for a loaded network too.
#[test]
fn merge_distance_reaches_the_generator_and_is_range_checked() {
    use mikado::scene::NetworkSection;
    let section = NetworkSection {
        density: Some(38.0),
        box_size: Some([2.5, 2.5]),
        merge_distance: Some(1e-3),
        ..NetworkSection::default()
    };
    let net = section.source(Path::new(".")).unwrap().load().unwrap();
    assert_eq!(net.degeneracy.coincidence_tolerance, 1e-3);
    let mesh = net
        .mesh(&mikado_network::MeshOptions::default())
        .expect("mesh");
    let shortest = mikado_testkit::shortest_element(&mesh);
    assert!(
        shortest >= 1e-3 * (1.0 - 1e-9),
        "shortest element {shortest}"
    );

    for bad in [0.0, -1e-4, 0.5, f64::NAN] {
        for section in [
            NetworkSection {
                density: Some(13.0),
                merge_distance: Some(bad),
                ..NetworkSection::default()
            },
            NetworkSection {
                filaments: Some(PathBuf::from("f.json")),
                merge_distance: Some(bad),
                ..NetworkSection::default()
            },
        ] {
            let err = section.source(Path::new(".")).unwrap_err();
            assert!(err.to_string().contains("network.merge_distance"), "{err}");
        }
    }
}

/// A filament list of length-1 filaments: a horizontal one crossed by two vertical ones
/// `gap` apart (and a third far away, so that the horizontal one has a real segment too).
fn close_pair_list(gap: f64) -> mikado_network::FilamentList {
    use mikado_network::FilamentSpec;
    use std::f64::consts::FRAC_PI_2;
    mikado_network::FilamentList {
        box_size: [3.0, 3.0],
        filaments: vec![
            FilamentSpec::new(1.0, 1.0, 0.0, 1.0),
            FilamentSpec::new(0.8, 1.0, FRAC_PI_2, 1.0),
            FilamentSpec::new(0.8 + gap, 1.2, FRAC_PI_2, 1.0),
            FilamentSpec::new(1.3, 1.0, FRAC_PI_2, 1.0),
        ],
    }
}

/// `--merge-distance` and `network.merge_distance` apply to `--filaments` networks and to
/// network files: crossings 5e-4 L apart stay two crosslinks at the default 1e-4 and merge into
/// one at 1e-3, given as a flag or as the scene key; a file keeps its stored crosslinks unless
/// a merge distance is given.
#[test]
fn merge_distance_applies_to_loaded_networks() {
    use mikado::scene::NetworkSection;
    let dir = std::env::temp_dir().join(format!("mikado-scene-merge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let list_path = dir.join("list.json");
    std::fs::write(&list_path, close_pair_list(5e-4).to_json()).unwrap();
    let crosslinks = |s: &Scene| {
        s.network
            .source(Path::new("."))
            .unwrap()
            .load()
            .unwrap()
            .crosslinks
            .len()
    };

    // The flag on a generated scene that --filaments replaces.
    let mut s = Scene::builtin_example();
    s.apply(&Overrides {
        filaments: Some(list_path.clone()),
        ..Overrides::default()
    })
    .unwrap();
    assert_eq!(
        crosslinks(&s),
        3,
        "default 1e-4 < 5e-4: two close crosslinks"
    );
    s.apply(&Overrides {
        merge_distance: Some(1e-3),
        ..Overrides::default()
    })
    .unwrap();
    assert_eq!(crosslinks(&s), 2, "1e-3 > 5e-4: merged");
    let net = s.network.source(Path::new(".")).unwrap().load().unwrap();
    assert_eq!(net.degeneracy.coincidence_tolerance, 1e-3);
    assert!(net.crosslinks.iter().any(|c| c.members.len() == 3));
    // The resolved scene records the value and reads back to the same source.
    let resolved = s.resolved(Path::new(".")).unwrap();
    assert_eq!(resolved.network.merge_distance, Some(1e-3));
    let again = Scene::from_toml_str(&resolved.to_toml().unwrap(), "resolved").unwrap();
    assert_eq!(crosslinks(&again), 2);

    // The scene key, with a network file: stored crosslinks unless the key is given.
    let unmerged = mikado_network::Network::from_filament_list(&close_pair_list(5e-4)).unwrap();
    assert_eq!(unmerged.crosslinks.len(), 3);
    let file_path = dir.join("network.json");
    std::fs::write(&file_path, unmerged.to_json()).unwrap();
    let mut s = Scene::builtin_example();
    s.network = NetworkSection {
        file: Some(file_path.clone()),
        ..NetworkSection::default()
    };
    assert_eq!(crosslinks(&s), 3);
    s.network.merge_distance = Some(1e-3);
    assert_eq!(crosslinks(&s), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}
