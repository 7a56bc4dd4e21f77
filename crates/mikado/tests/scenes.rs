//! Every example scene under `scenes/` parses, validates, and runs its first step(s) on a tiny
//! network (the scene's options with `--density 13 --box 2.5` style overrides).

use mikado::scene::NetworkSource;
use mikado::{NoObserver, Overrides, Scene, Simulation};
use std::path::PathBuf;

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn scene_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("scenes/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn the_example_scenes_are_all_there() {
    let names: Vec<String> = scene_files()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "shear_fixed",
        "shear_free",
        "shear_free_x",
        "shear_free_y",
        "shear_fixed_liquid",
        "shear_free_liquid",
        "shear_free_x_liquid",
        "shear_free_y_liquid",
        "tension_liquid",
        "compression_liquid",
        "prestrain_shear",
        "prestrain_shear_liquid",
        "unit_cell_shear",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "scenes/{want}.toml is missing"
        );
    }
}

#[test]
fn shear_fixed_is_the_builtin_example() {
    let s = Scene::from_file(&scenes_dir().join("shear_fixed.toml")).unwrap();
    let b = Scene::builtin_example();
    assert_eq!(s.config().unwrap(), b.config().unwrap());
    assert_eq!(
        s.network.source(&scenes_dir()).unwrap(),
        b.network.source(&scenes_dir()).unwrap()
    );
}

#[test]
fn every_scene_parses_validates_and_takes_a_step() {
    for path in scene_files() {
        let name = path.display().to_string();
        let mut scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let resolved = scene
            .resolved(&scenes_dir())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // The resolved scene reads back to itself.
        assert_eq!(
            Scene::from_toml_str(&resolved.to_toml().unwrap(), &name).unwrap(),
            resolved,
            "{name}"
        );
        assert!(matches!(
            scene.network.source(&scenes_dir()).unwrap(),
            NetworkSource::Generate { .. }
        ));
        // Tiny override: ρ̄ = 13 in a 2.5 L box, and l_b = 1e-2 for a quick solve.
        scene
            .apply(&Overrides {
                box_size: Some([2.5, 2.5]),
                bending_length: Some(1e-2),
                ..Overrides::default()
            })
            .unwrap();
        let mut config = scene.config().unwrap_or_else(|e| panic!("{name}: {e}"));
        // Each stage shortened to its first step: 1/steps of its target.
        for st in &mut config.stages {
            let n = st.steps as f64;
            for spec in &mut st.macro_dofs {
                if let Some(t) = &mut spec.target {
                    *t /= n;
                }
            }
            st.steps = 1;
        }
        let network = scene.network.source(&scenes_dir()).unwrap().load().unwrap();
        let mut sim = Simulation::builder(network)
            .config(config)
            .build()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        sim.run(&mut NoObserver)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let n_stages = scene.stages.len();
        assert_eq!(sim.results().steps.len(), n_stages, "{name}");
        for r in sim.results().rows() {
            assert!(
                r.tau.is_finite() && r.sigma1.is_finite() && r.sigma2.is_finite(),
                "{name}: {r:?}"
            );
            if scene.liquid.kind == mikado::scene::LiquidKind::None {
                assert_eq!(r.energy_liquid, 0.0, "{name}");
            }
        }
    }
}

/// The built-in example of `mikado run` end to end (ρ̄ = 13, 4L × 4L, 50 steps to Γ = 0.5):
/// every step converges and τ̄ grows with Γ. Slow in the dev profile; run with
/// `cargo test --release -p mikado --test scenes -- --ignored builtin_example_runs`.
#[test]
#[ignore]
fn builtin_example_runs() {
    let scene = Scene::builtin_example();
    let network = scene.network.source(&scenes_dir()).unwrap().load().unwrap();
    let mut sim = Simulation::builder(network)
        .config(scene.config().unwrap())
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let rows: Vec<_> = sim.results().rows().cloned().collect();
    assert_eq!(rows.len(), 50);
    assert!((rows[49].gamma - 0.5).abs() < 1e-12);
    for w in rows.windows(2) {
        assert!(w[1].tau > w[0].tau, "{:?} then {:?}", w[0], w[1]);
    }
    for r in &rows {
        assert_eq!(r.energy_liquid, 0.0);
        assert!(r.residual <= 1e-8);
    }
}
