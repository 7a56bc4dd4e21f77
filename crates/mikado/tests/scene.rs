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

/// `solver.relax_before_corrections` reaches the solver options (default true, above).
#[test]
fn the_relaxation_order_is_a_scene_key() {
    let s = parse(&format!(
        "{MINIMAL}\n[solver]\nrelax_before_corrections = false\n"
    ))
    .unwrap();
    assert!(!s.config().unwrap().solver.relax_before_corrections);
}

/// `solver.shift_reach` reaches the solver options (default 10, as Newton's) and is refused
/// below 1, naming the key.
#[test]
fn the_shift_reach_is_a_scene_key() {
    let d = parse(MINIMAL).unwrap().config().unwrap().solver.shift_reach;
    assert_eq!(d, 10.0);
    assert_eq!(d, mikado_solve::NewtonSettings::default().shift_reach);
    let s = parse(&format!("{MINIMAL}\n[solver]\nshift_reach = 1.0\n")).unwrap();
    assert_eq!(s.config().unwrap().solver.shift_reach, 1.0);
    let again = parse(&s.to_toml().unwrap()).unwrap();
    assert_eq!(again.config().unwrap().solver.shift_reach, 1.0);
    let e = parse(&format!("{MINIMAL}\n[solver]\nshift_reach = 0.5\n"))
        .and_then(|s| s.config())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("solver.shift_reach") && e.contains(">= 1"),
        "{e}"
    );
}

/// `solver.predictor_guard` reaches the solver options (default true, as the stepper's).
#[test]
fn the_predictor_guard_is_a_scene_key() {
    assert!(
        parse(MINIMAL)
            .unwrap()
            .config()
            .unwrap()
            .solver
            .predictor_guard
    );
    assert!(mikado_solve::StepperSettings::default().predictor_guard);
    let s = parse(&format!("{MINIMAL}\n[solver]\npredictor_guard = false\n")).unwrap();
    assert!(!s.config().unwrap().solver.predictor_guard);
    let again = parse(&s.to_toml().unwrap()).unwrap();
    assert!(!again.config().unwrap().solver.predictor_guard);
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
    assert_eq!(c.mesh.max_element_fraction, Some(0.0275));
    assert_eq!(c.mesh.grading, 0.5);
    assert_eq!(c.mesh.max_element_length, None);
    assert_eq!(c.mesh.min_element_bending_lengths, 1.0);
    assert_eq!(c.liquid, Liquid::None);
    assert_eq!(c.solver.kind, SolverKind::Newton);
    assert!(c.solver.relax_before_corrections);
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

/// A scene without its `network` table or its stages says so at the top level instead of
/// blaming the table that opens the file ("solver: missing field `network`" before).
#[test]
fn a_missing_top_level_table_is_named_at_the_top_level() {
    for (text, missing) in [
        (
            "[solver]\ntolerance = 1e-6\n[[stages]]\nsteps = 1\n",
            "`network`",
        ),
        ("[network]\ndensity = 13.0\n", "`stages`"),
    ] {
        match parse(text) {
            Err(SceneError::Parse { message, .. }) => {
                assert!(
                    message.starts_with("the scene's top level: missing field")
                        && message.contains(missing),
                    "{message}"
                );
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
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
    assert_out_of_range(&with("[mesh]\ngrading = 1.0"), "mesh.grading");
    assert_out_of_range(&with("[mesh]\ngrading = -0.5"), "mesh.grading");
    assert_out_of_range(&with("[solver]\ntolerance = 2.0"), "solver.tolerance");
    assert_out_of_range(
        &with("[solver]\nbacktrack_floor = 0.6"),
        "solver.backtrack_floor",
    );
    assert_out_of_range(
        &with("[solver]\nmax_iterations = 0"),
        "solver.max_iterations",
    );
    assert_out_of_range(&with("[solver]\npatches = 10001"), "solver.patches");
    assert_out_of_range(
        &with("[solver]\nrelaxation_threshold = -1e-5"),
        "solver.relaxation_threshold",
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
    // A seed that a scene built in code may hold but `scene.toml` (signed 64-bit integers)
    // could not: refused with the key; the largest TOML integer is a valid seed.
    let mut s = parse("[network]\ndensity = 2.0\n[[stages]]\nsteps = 1\n").unwrap();
    s.network.seed = Some(u64::MAX);
    match s.network.source(Path::new(".")) {
        Err(SceneError::OutOfRange { key, .. }) => assert_eq!(key, "network.seed"),
        other => panic!("expected out of range `network.seed`, got {other:?}"),
    }
    s.network.seed = Some(i64::MAX as u64);
    assert!(s.network.source(Path::new(".")).is_ok());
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

/// `box = [4, 4, 4]` is an error naming network.box, not cut to [4, 4]; `model = "periodic"`
/// is the RVE.
#[test]
fn a_box_takes_exactly_two_values_and_periodic_is_the_rve() {
    let e = parse(&MINIMAL.replace("density = 13.0", "density = 13.0\nbox = [4.0, 4.0, 4.0]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("network.box") && e.contains("3 value"), "{e}");
    let s = parse(&format!("model = \"periodic\"\n{MINIMAL}")).unwrap();
    assert_eq!(s.model, Model::Rve);
    assert_eq!("periodic".parse::<Model>().unwrap(), Model::Rve);
}

/// The first line of a TOML error names the dotted key (with the stage index) and holds the
/// parser's expectation.
#[test]
fn toml_errors_name_the_key_first() {
    let text = format!("{MINIMAL}\n[[stages]]\nsteps = \"many\"\n");
    let e = parse(&text).unwrap_err().to_string();
    let first = e.lines().next().unwrap();
    assert!(
        first.contains("stages[1].steps")
            && first.contains("expected")
            && first.contains("line 10"),
        "{e}"
    );
    assert!(e.lines().any(|l| l.contains("steps = \"many\"")), "{e}");
}

/// A density that rounds to no filament names the density and the value given.
#[test]
fn a_density_giving_no_filament_is_out_of_range() {
    let s = parse(&MINIMAL.replace("13.0", "1e-6")).unwrap();
    match s.network.source(Path::new("")) {
        Err(SceneError::OutOfRange { key, value, .. }) => {
            assert_eq!(key, "network.density");
            assert!(value.starts_with("1e-6"), "{value}");
        }
        other => panic!("{other:?}"),
    }
}

/// An out-of-range float is shown in its shortest round-trip form: `1e300`, not the 301 digits
/// of its `Display`; the message of the facade's own range checks likewise.
#[test]
fn out_of_range_floats_are_shown_short() {
    let s = parse(&format!("{MINIMAL}\n").replace("13.0", "13.0\nmerge_distance = 1e300")).unwrap();
    match s.network.source(Path::new("")) {
        Err(SceneError::OutOfRange { key, value, .. }) => {
            assert_eq!(key, "network.merge_distance");
            assert_eq!(value, "1e300");
        }
        other => panic!("{other:?}"),
    }
    let s = parse(&format!("{MINIMAL}\n[material]\nea = 1e300\nei = -1e300\n")).unwrap();
    let e = s.config().unwrap_err().to_string();
    assert!(e.contains("-1e300") && e.len() < 200, "{e}");
}

/// Warnings at the edges of the physical ranges: inside is silent, outside names the key.
#[test]
fn physical_range_warnings() {
    use mikado::scene::{BENDING_LENGTH_RANGE, BULK_MODULUS_RANGE, DIAMETER_RANGE};
    assert!(parse(MINIMAL).unwrap().warnings().is_empty());
    let with = |extra: &str| {
        parse(&format!("{MINIMAL}\n{extra}"))
            .unwrap()
            .warnings()
            .join("\n")
    };
    let lb = |v: f64| with(&format!("[material]\nbending_length = {v:e}\n"));
    assert!(lb(BENDING_LENGTH_RANGE[1]).is_empty());
    assert!(lb(BENDING_LENGTH_RANGE[0]).is_empty());
    assert!(lb(10.0).contains("material.bending_length"));
    assert!(lb(1e-6).contains("material.bending_length"));
    let liquid = |k: f64, d: f64| {
        with(&format!(
            "[liquid]\nkind = \"penalty\"\nbulk_modulus = {k:e}\ndiameter = {d:e}\n"
        ))
    };
    assert!(liquid(BULK_MODULUS_RANGE[0], 7e-4).is_empty());
    assert!(liquid(BULK_MODULUS_RANGE[1], DIAMETER_RANGE[0]).is_empty());
    assert!(liquid(1.0, 7e-4).contains("liquid.bulk_modulus"));
    assert!(liquid(1e13, 7e-4).contains("liquid.bulk_modulus"));
    assert!(liquid(1e9, 0.2).contains("liquid.diameter"));
    // D = 0.04 L is slender, but at ρ̄ = 13 it covers f = 0.52 of the box.
    assert!(liquid(1e9, 0.04).contains("f = density D/L = 0.520"));
    // ε1 = −1.94 in a 4 L box: lx = 4 e^−1.94 = 0.5748 L < L.
    let shrink = parse(&MINIMAL.replace("gamma = 0.2", "eps1 = -1.94\nbc = \"free-y\""))
        .unwrap()
        .warnings()
        .join("\n");
    assert!(
        shrink.contains("stages[0].eps1") && shrink.contains("0.5748"),
        "{shrink}"
    );
    let fine = parse(&MINIMAL.replace("gamma = 0.2", "eps1 = -1.0\nbc = \"free-y\""))
        .unwrap()
        .warnings();
    assert!(fine.is_empty(), "{fine:?}");
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    /// A valid scene with every section, to be cut and spliced.
    const FULL: &str = r#"model = "rve"
crosslinks = "rigid"

[network]
density = 13.0
box = [4.0, 4.0]
seed = 1

[material]
bending_length = 1e-3

[liquid]
kind = "penalty"
bulk_modulus = 2.15e9
diameter = 7e-4

[[stages]]
name = "shear"
steps = 10
gamma = 0.2
bc = "free-x"
"#;

    /// Parsing, validating, resolving and warning about a scene never panics, whatever the
    /// text; every error displays (the TOML message's key and snippet are cut from the text by
    /// byte spans, so multi-byte characters are in the alphabet).
    fn never_panics(text: &str) {
        if let Ok(s) = Scene::from_toml_str(text, "fuzz.toml") {
            let _ = s.config();
            let _ = s.warnings();
            let _ = s.resolved(Path::new(""));
        } else if let Err(e) = Scene::from_toml_str(text, "fuzz.toml") {
            assert!(!e.to_string().is_empty());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// The full scene with a piece of it replaced by arbitrary text.
        #[test]
        fn spliced_scenes(at in 0usize..FULL.len(), cut in 0usize..12, insert in "[ -~é√Γ\n\"\\[\\]=,.]{0,12}") {
            let at = (0..=at).rev().find(|&i| FULL.is_char_boundary(i)).unwrap_or(0);
            let end = (at + cut..=FULL.len()).find(|&i| FULL.is_char_boundary(i)).unwrap_or(FULL.len());
            let text = format!("{}{insert}{}", &FULL[..at], &FULL[end..]);
            never_panics(&text);
        }

        /// Filament lists, valid ones spliced with arbitrary text: loading (parse, checks,
        /// crosslinking) never panics, and a list with an unknown key never loads.
        #[test]
        fn spliced_filament_lists(
            fil in proptest::collection::vec((-5.0f64..10.0, -5.0f64..10.0, -4.0f64..4.0, -0.5f64..1.5), 0..5),
            lx in -1.0f64..6.0,
            at in 0usize..400,
            cut in 0usize..8,
            insert in "[ -~\n]{0,10}",
        ) {
            let items: Vec<String> = fil
                .iter()
                .map(|(x, y, t, l)| format!(r#"{{"x":{x},"y":{y},"theta":{t},"length":{l}}}"#))
                .collect();
            let valid = format!(r#"{{"box":[{lx},4.0],"filaments":[{}]}}"#, items.join(","));
            let at = at.min(valid.len());
            let end = (at + cut).min(valid.len());
            let text = format!("{}{insert}{}", &valid[..at], &valid[end..]);
            let dir = mikado_testkit::TempDir::new("mikado-scene-fuzz", "list");
            let path = dir.join("list.json");
            for t in [valid.as_str(), text.as_str()] {
                std::fs::write(&path, t).unwrap();
                let source = NetworkSource::Filaments { path: path.clone(), merge_distance: 1e-4 };
                if let Err(e) = source.load() {
                    prop_assert!(!e.to_string().is_empty());
                }
            }
            let bogus = valid.replacen('{', r#"{"lenght":1,"#, 1);
            std::fs::write(&path, &bogus).unwrap();
            let source = NetworkSource::Filaments { path: path.clone(), merge_distance: 1e-4 };
            prop_assert!(source.load().is_err());
        }

        /// Arbitrary numbers in every numeric key.
        #[test]
        fn arbitrary_values(d in any::<f64>(), lx in any::<f64>(), lb in any::<f64>(), k in any::<f64>(), g in -1e3f64..1e3, steps in 0usize..4) {
            let fmt = |v: f64| if v.is_finite() { format!("{v:e}") } else if v.is_nan() { "nan".into() } else if v > 0.0 { "inf".into() } else { "-inf".into() };
            let text = FULL
                .replace("13.0", &fmt(d))
                .replace("[4.0, 4.0]", &format!("[{}, 4.0]", fmt(lx)))
                .replace("1e-3", &fmt(lb))
                .replace("2.15e9", &fmt(k))
                .replace("gamma = 0.2", &format!("gamma = {}", fmt(g)))
                .replace("steps = 10", &format!("steps = {steps}"));
            never_panics(&text);
        }
    }
}

/// `mesh.grading` defaults to 0 (equal elements), survives the TOML round trip, is replaced by
/// `--mesh-grading`, and reaches the mesh: the same element count, shorter elements at the ends.
#[test]
fn grading_is_a_mesh_key_and_an_override_that_reaches_the_mesh() {
    assert_eq!(
        parse(MINIMAL).unwrap().config().unwrap().mesh.grading,
        mikado::DEFAULT_MESH_GRADING
    );
    let s = parse(&format!("{MINIMAL}\n[mesh]\ngrading = 0.5\n")).unwrap();
    assert_eq!(s.config().unwrap().mesh.grading, 0.5);
    let again = parse(&s.to_toml().unwrap()).unwrap();
    assert_eq!(again.config().unwrap().mesh.grading, 0.5);
    let mut o = parse(MINIMAL).unwrap();
    o.apply(&Overrides {
        mesh_grading: Some(0.25),
        ..Overrides::default()
    })
    .unwrap();
    assert_eq!(o.config().unwrap().mesh.grading, 0.25);
    // The mesh: a generated network meshed equal and graded.
    let mesh_of = |grading: f64| {
        let mut sc = parse(MINIMAL).unwrap();
        sc.apply(&Overrides {
            mesh_grading: Some(grading),
            ..Overrides::default()
        })
        .unwrap();
        let config = sc.config().unwrap();
        let network = sc
            .network
            .source(std::path::Path::new("."))
            .unwrap()
            .load()
            .unwrap();
        let sim = mikado::Simulation::builder(network)
            .config(config)
            .build()
            .unwrap();
        let lengths: Vec<f64> = sim.mesh().elements.iter().map(|e| e.length).collect();
        lengths
    };
    let (equal, graded) = (mesh_of(0.0), mesh_of(0.5));
    assert_eq!(equal.len(), graded.len());
    // Elements under 0.6 × 0.0275 L: in the equal mesh only whole short segments (a segment cut
    // into n ≥ 2 has elements over half the limit), in the graded one also the end elements of
    // the segments cut into 3 or more (about (1 − 0.5) times their equal length).
    let short = |l: &[f64]| l.iter().filter(|&&x| x < 0.6 * 0.0275).count();
    assert!(
        short(&graded) > short(&equal) + 100,
        "{} vs {}",
        short(&graded),
        short(&equal)
    );
    let total = |l: &[f64]| l.iter().sum::<f64>();
    assert!((total(&graded) - total(&equal)).abs() < 1e-9 * total(&equal));
}

/// `mesh.axial_strain` takes the kebab-case names of `AxialStrain`, defaults to `arc-length`,
/// survives the TOML round trip, is replaced by `--axial-strain`, and a misspelt name is a parse
/// error that lists the allowed ones.
/// `solver.predictor` takes every `PredictorKind` by its name (round trip through TOML and
/// `FromStr`), refuses a misspelt one naming the choices, and `--predictor`'s override replaces
/// it; the default stays `tangent`.
#[test]
fn predictor_is_a_solver_key_and_an_override() {
    use mikado::PredictorKind;
    assert_eq!(
        parse(MINIMAL).unwrap().config().unwrap().solver.predictor,
        PredictorKind::Tangent
    );
    for p in PredictorKind::ALL {
        let name = p.name();
        let s = parse(&format!("{MINIMAL}\n[solver]\npredictor = \"{name}\"\n")).unwrap();
        assert_eq!(s.config().unwrap().solver.predictor, p);
        let again = parse(&s.to_toml().unwrap()).unwrap();
        assert_eq!(again.config().unwrap().solver.predictor, p);
        assert_eq!(name.parse::<PredictorKind>(), Ok(p));
    }
    assert!(parse(&format!("{MINIMAL}\n[solver]\npredictor = \"hermit\"\n")).is_err());
    let e = "hermit".parse::<PredictorKind>().unwrap_err();
    assert!(e.contains("tangent, hermite, secant, auto, none"), "{e}");
    let mut s = parse(MINIMAL).unwrap();
    s.apply(&Overrides {
        predictor: Some(PredictorKind::Hermite),
        ..Overrides::default()
    })
    .unwrap();
    assert_eq!(s.config().unwrap().solver.predictor, PredictorKind::Hermite);
}

#[test]
fn axial_strain_is_a_mesh_key_and_an_override() {
    use mikado::AxialStrain;
    assert_eq!(
        parse(MINIMAL).unwrap().config().unwrap().mesh.axial_strain,
        AxialStrain::ArcLength
    );
    for (name, a) in [
        ("chord", AxialStrain::Chord),
        ("bowing", AxialStrain::ChordWithBowing),
        ("arc-length", AxialStrain::ArcLength),
    ] {
        let s = parse(&format!("{MINIMAL}\n[mesh]\naxial_strain = \"{name}\"\n")).unwrap();
        assert_eq!(s.config().unwrap().mesh.axial_strain, a);
        let again = parse(&s.to_toml().unwrap()).unwrap();
        assert_eq!(again.config().unwrap().mesh.axial_strain, a);
        assert_eq!(name.parse::<AxialStrain>(), Ok(a));
        assert_eq!(a.name(), name);
    }
    match parse(&format!("{MINIMAL}\n[mesh]\naxial_strain = \"chrod\"\n")) {
        Err(SceneError::Parse { message, .. }) => {
            assert!(
                message.contains("chrod") && message.contains("arc-length"),
                "{message}"
            )
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    assert!("chrod"
        .parse::<AxialStrain>()
        .unwrap_err()
        .contains("chord, bowing, arc-length"));
    let mut s = parse(MINIMAL).unwrap();
    s.apply(&Overrides {
        axial_strain: Some(AxialStrain::Chord),
        ..Overrides::default()
    })
    .unwrap();
    assert_eq!(s.config().unwrap().mesh.axial_strain, AxialStrain::Chord);
}
