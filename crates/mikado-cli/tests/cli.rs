//! The `mikado` binary as a new user meets it (issue 13): flags, scene and filament-list
//! errors, warnings, ensembles, shards and merges. Every run is tiny (a 2.5 L box, l_b = 1e-2,
//! two steps to Γ = 0.02) so that the file runs in seconds in a debug build.

mod common;
use common::{mikado, read, temp_dir};
use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The first line of stderr that is not a progress line.
fn first_error_line(o: &Output) -> String {
    stderr(o)
        .lines()
        .find(|l| l.starts_with("error"))
        .unwrap_or_default()
        .to_string()
}

/// The flags of a tiny run.
const TINY: [&str; 8] = [
    "--box",
    "2.5",
    "--bending-length",
    "1e-2",
    "--gamma-max",
    "0.02",
    "--steps",
    "2",
];

fn run_tiny(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run"];
    args.extend(TINY);
    args.extend(extra);
    mikado(dir, &args)
}

/// `--gamma-max -0.5 --density -13` reaches the scene checks (which name the density), not
/// clap's "unexpected argument '-0'"; so do negative values of generate and principal.
#[test]
fn negative_numbers_are_values() {
    let dir = temp_dir("it", "negative");
    let o = mikado(
        &dir,
        &[
            "run",
            "--gamma-max",
            "-0.5",
            "--density",
            "-13",
            "--out",
            "o",
        ],
    );
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(!e.contains("unexpected argument"), "{e}");
    assert!(e.contains("network.density") && e.contains("-13"), "{e}");
    let o = mikado(
        &dir,
        &["generate", "--box", "4", "--density", "-13", "--seed", "1"],
    );
    assert!(
        !stderr(&o).contains("unexpected argument"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("density"), "{}", stderr(&o));
    let o = mikado(&dir, &["principal", "--u1", "-0.1", "--u12", "-0.3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["det_f"].as_f64().unwrap() > 0.0);
    // A negative snapshot strain and a negative shear target are taken as values: the run
    // shears the other way.
    let o = mikado(
        &dir,
        &[
            "run",
            "--box",
            "2.5",
            "--bending-length",
            "1e-2",
            "--gamma-max",
            "-0.02",
            "--steps",
            "2",
            "--snapshots",
            "-0.02",
            "--out",
            "neg",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let curve = String::from_utf8(read(dir.join("neg/curve.csv"))).unwrap();
    assert!(
        curve.lines().nth(2).unwrap().starts_with("shear,2,-0.02,"),
        "{curve}"
    );
    assert!(dir.join("neg/orientation_2.csv").exists());
}

/// `box = [4.0, 4.0, 4.0]` is an error naming network.box (as `--box 2.5,2.5,2.5` is).
#[test]
fn a_box_of_three_is_an_error() {
    let dir = temp_dir("it", "box3");
    std::fs::write(
        dir.join("s.toml"),
        "[network]\ndensity = 13.0\nbox = [4.0, 4.0, 4.0]\n\n[[stages]]\nsteps = 1\ngamma = 0.01\n",
    )
    .unwrap();
    let o = mikado(&dir, &["run", "s.toml", "--out", "o"]);
    assert!(!o.status.success());
    let first = first_error_line(&o);
    assert!(
        first.contains("network.box") && first.contains("3 value"),
        "{first}"
    );
    let o = mikado(&dir, &["run", "--box", "2.5,2.5,2.5", "--out", "o"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("3 values"), "{}", stderr(&o));
    assert!(!dir.join("o").exists(), "nothing written for a bad scene");
}

/// Unknown keys in a filament list are errors at both levels.
#[test]
fn filament_lists_reject_unknown_keys() {
    let dir = temp_dir("it", "filaments");
    for (name, text, key) in [
        (
            "inner.json",
            r#"{"box":[4,4],"filaments":[{"x":1,"y":1,"theta":0,"lenght":1}]}"#,
            "lenght",
        ),
        (
            "outer.json",
            r#"{"box":[4,4],"filaments":[{"x":1,"y":1,"theta":0,"length":1}],"bogus":1}"#,
            "bogus",
        ),
        (
            "box.json",
            r#"{"box":[4,4,4],"filaments":[{"x":1,"y":1,"theta":0,"length":1}]}"#,
            "box",
        ),
    ] {
        std::fs::write(dir.join(name), text).unwrap();
        let o = mikado(&dir, &["run", "--filaments", name, "--out", "o"]);
        assert!(!o.status.success(), "{name}");
        let e = stderr(&o);
        if key == "box" {
            assert!(
                e.contains("invalid length") || e.contains("trailing"),
                "{e}"
            );
        } else {
            assert!(e.contains("unknown field") && e.contains(key), "{e}");
        }
    }
}

/// The first stderr line of a TOML error names the key and the allowed values.
#[test]
fn toml_errors_lead_with_the_key_and_the_allowed_values() {
    let dir = temp_dir("it", "toml");
    let base = "[network]\ndensity = 13.0\n\n[[stages]]\nsteps = 1\ngamma = 0.01\n";
    for (text, key, allowed) in [
        (
            format!("crosslinks = \"glued\"\n{base}"),
            "crosslinks",
            "hinged",
        ),
        (
            base.replace("density = 13.0", "density = \"x\""),
            "network.density",
            "f64",
        ),
        (
            format!("{base}\n[solver]\nbogus = 1\n"),
            "solver.bogus",
            "tolerance",
        ),
        (
            format!("{base}\n[[stages]]\nsteps = 1\nbc = \"loose\"\n"),
            "stages[1].bc",
            "free-x",
        ),
    ] {
        std::fs::write(dir.join("s.toml"), &text).unwrap();
        let o = mikado(&dir, &["run", "s.toml", "--out", "o"]);
        assert!(!o.status.success());
        let first = first_error_line(&o);
        assert!(
            first.contains(key) && first.contains(allowed) && first.contains("line"),
            "{first}\n{}",
            stderr(&o)
        );
    }
}

/// `--box 1.5` names network.box and advice that exists (no allow_long_filaments key).
#[test]
fn a_small_box_gives_advice_that_exists() {
    let dir = temp_dir("it", "smallbox");
    let o = mikado(&dir, &["run", "--box", "1.5", "--out", "o"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("network.box") && e.contains("--box"), "{e}");
    assert!(!e.contains("allow_long_filaments"), "{e}");
}

/// A density that gives no filament names the density and the value.
#[test]
fn a_tiny_density_names_itself() {
    let dir = temp_dir("it", "tinydensity");
    let o = mikado(&dir, &["run", "--density", "1e-6", "--out", "o"]);
    assert!(!o.status.success());
    let e = first_error_line(&o);
    assert!(e.contains("network.density") && e.contains("1e-6"), "{e}");
}

/// l_b = 10 L, a 0.2 L diameter and a bulk modulus of 1 EA/L are accepted with a warning each
/// (physical ranges in `mikado::scene`).
#[test]
fn unphysical_material_values_warn() {
    let dir = temp_dir("it", "warn");
    // The liquid warnings come from the scene checks, before the network is built; the run
    // itself may then fail at l_b = 10 (it is not the point here).
    let o = mikado(
        &dir,
        &[
            "run",
            "--box",
            "2.5",
            "--bending-length",
            "10",
            "--liquid",
            "penalty",
            "--bulk-modulus",
            "1",
            "--diameter",
            "0.2",
            "--steps",
            "1",
            "--gamma-max",
            "0.001",
            "--out",
            "o",
            "--quiet",
        ],
    );
    let e = stderr(&o);
    for key in [
        "material.bending_length",
        "liquid.bulk_modulus",
        "liquid.diameter",
    ] {
        assert!(
            e.lines().any(|l| l.contains("warning") && l.contains(key)),
            "{key}: {e}"
        );
    }
}

/// A stage that compresses the box below the filament length (ε1 = −1.94 in a 4 L box:
/// lx = 0.57 L) is warned of before the run starts.
#[test]
fn a_box_shrinking_below_the_filament_length_warns() {
    let dir = temp_dir("it", "shrink");
    std::fs::write(
        dir.join("s.toml"),
        "[network]\ndensity = 0.5\nbox = [4.0, 4.0]\n\n[[stages]]\nsteps = 1\neps1 = -1.94\nbc = \"free-y\"\n",
    )
    .unwrap();
    // ρ̄ = 0.5 fails at set-up (nothing load-bearing): the warning comes first.
    let o = mikado(&dir, &["run", "s.toml", "--out", "o"]);
    let e = stderr(&o);
    assert!(
        e.lines()
            .any(|l| l.contains("warning") && l.contains("stages[0].eps1") && l.contains("lx")),
        "{e}"
    );
}

/// `--predictor hermite` reaches the run (its scene.toml records it), and a misspelt predictor
/// is refused before anything runs, naming the choices.
#[test]
fn the_predictor_is_a_run_flag() {
    let dir = temp_dir("it", "predictor");
    let o = run_tiny(&dir, &["--predictor", "hermite", "--out", "o", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let scene = String::from_utf8(read(dir.join("o/scene.toml"))).unwrap();
    assert!(scene.contains("predictor = \"hermite\""), "{scene}");
    let o = run_tiny(&dir, &["--predictor", "hermit", "--out", "p"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("hermit") && e.contains("tangent, hermite, secant"),
        "{e}"
    );
    assert!(!dir.join("p").exists(), "nothing ran");
}

/// `--model periodic` is accepted by run (the scene records `rve`), and `--model rve` by
/// generate; the stdout line of a run is JSON with every documented key.
#[test]
fn one_model_name_with_the_old_spelling_as_an_alias() {
    let dir = temp_dir("it", "model");
    let o = run_tiny(&dir, &["--model", "periodic", "--out", "o", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "--quiet: {}", stderr(&o));
    let scene = String::from_utf8(read(dir.join("o/scene.toml"))).unwrap();
    assert!(scene.contains("model = \"rve\""), "{scene}");
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    for key in [
        "seconds",
        "steps",
        "mean_newton_iterations",
        "final_tau",
        "unknowns",
        "out",
        "affine_shear_modulus",
        "small_strain_shear_modulus",
        "max_local_rotation",
        "fraction_beyond_1rad",
        "solver",
        "equilibrium_checked",
        "polish_iterations",
    ] {
        assert!(v.get(key).is_some(), "{key} missing from {v}");
    }
    assert_eq!(v["steps"], 2);
    assert_eq!(v["out"], "o");
    for model in ["rve", "periodic", "unit-cell"] {
        let o = mikado(
            &dir,
            &[
                "generate",
                "--box",
                "4",
                "--density",
                "5",
                "--seed",
                "1",
                "--model",
                model,
                "--stats",
            ],
        );
        assert!(o.status.success(), "{model}: {}", stderr(&o));
    }
}

/// A used output directory is refused (naming --force); --force starts clean; status.json ends
/// at finished; without a terminal each step is one line on stderr.
#[test]
fn a_used_directory_is_refused_unless_forced() {
    let dir = temp_dir("it", "used");
    let o = run_tiny(&dir, &["--out", "o"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).lines().filter(|l| l.starts_with("[")).count(),
        2,
        "one line per step: {}",
        stderr(&o)
    );
    let first = read(dir.join("o/curve.csv"));
    let one_step = [
        "run",
        "--box",
        "2.5",
        "--bending-length",
        "1e-2",
        "--gamma-max",
        "0.01",
    ];
    let o = mikado(
        &dir,
        &[&one_step[..], &["--steps", "1", "--out", "o"]].concat(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(read(dir.join("o/curve.csv")), first, "untouched");
    let o = mikado(
        &dir,
        &[&one_step[..], &["--steps", "1", "--out", "o", "--force"]].concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let curve = String::from_utf8(read(dir.join("o/curve.csv"))).unwrap();
    assert_eq!(curve.lines().count(), 2, "header and the one new step");
    let status: serde_json::Value =
        serde_json::from_slice(&read(dir.join("o/status.json"))).unwrap();
    assert_eq!(status["status"], "finished");
}

/// The files each seed's run writes and that do not hold a time.
const SEED_FILES: [&str; 3] = ["curve.csv", "scene.toml", "network.json"];

/// An ensemble of three seeds on one thread and on three: every seed's files and ensemble.csv
/// are byte-identical. Run in two shards and merged, ensemble.csv is byte-identical again; the
/// shards' own status lists their seeds.
#[test]
fn ensembles_are_byte_identical_across_threads_and_shards() {
    let dir = temp_dir("it", "ensemble");
    // Into the same --out (each seed's scene.toml records its directory), moved aside after.
    for (out, threads) in [("t1", "1"), ("t3", "3")] {
        let o = run_tiny(
            &dir,
            &["--seeds", "1..3", "--threads", threads, "--out", "e"],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
        assert_eq!(v["finished"], serde_json::json!([1, 2, 3]));
        assert_eq!(v["threads"].as_u64(), Some(threads.parse().unwrap()));
        std::fs::rename(dir.join("e"), dir.join(out)).unwrap();
    }
    for seed in 1..=3 {
        for f in SEED_FILES {
            let a = read(dir.join(format!("t1/seed_{seed}/{f}")));
            assert_eq!(
                a,
                read(dir.join(format!("t3/seed_{seed}/{f}"))),
                "seed {seed} {f}"
            );
        }
        let scene =
            String::from_utf8(read(dir.join(format!("t1/seed_{seed}/scene.toml")))).unwrap();
        assert!(scene.contains(&format!("seed = {seed}")), "{scene}");
    }
    let ensemble = read(dir.join("t1/ensemble.csv"));
    assert_eq!(ensemble, read(dir.join("t3/ensemble.csv")));
    let text = String::from_utf8(ensemble.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("step,stage,n,gamma_mean,gamma_se,"));
    assert!(lines[0].contains(",tau_mean,tau_se,"));
    assert_eq!(lines.len(), 3);
    assert!(lines[2].starts_with("2,shear,3,0.02,0,"), "{}", lines[2]);
    // Two shards, merged.
    for k in ["1/2", "2/2"] {
        let out = format!("shard{}", &k[..1]);
        let o = run_tiny(
            &dir,
            &["--seeds", "1..3", "--shard", k, "--out", &out, "--quiet"],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(dir.join("shard1/seed_1").is_dir() && dir.join("shard1/seed_3").is_dir());
    assert!(dir.join("shard2/seed_2").is_dir() && !dir.join("shard2/seed_1").exists());
    let status: serde_json::Value =
        serde_json::from_slice(&read(dir.join("shard2/status.json"))).unwrap();
    assert_eq!(status["shard"], "2/2");
    assert_eq!(status["shard_seeds"], serde_json::json!([2]));
    assert_eq!(status["seeds"], serde_json::json!([1, 2, 3]));
    let o = mikado(&dir, &["merge", "shard1", "shard2", "--out", "merged"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(dir.join("merged/ensemble.csv")), ensemble);
    // One shard alone: seed 2 is missing, listed, and the merge fails.
    let o = mikado(&dir, &["merge", "shard1", "--out", "half"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("seed(s) 2 are missing"),
        "{}",
        stderr(&o)
    );
    let record: serde_json::Value =
        serde_json::from_slice(&read(dir.join("half/ensemble.json"))).unwrap();
    assert_eq!(record["missing"], serde_json::json!([2]));
    // The same seed in two directories is an error.
    let o = mikado(&dir, &["merge", "t1", "t3", "--out", "dup"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("two directories"), "{}", stderr(&o));
}

/// At ρ̄ = 6 in a 2.5 L box seed 1 leaves nothing load-bearing and seed 2 runs: the failure is
/// reported, listed in ensemble.json and status.json, the command fails, and ensemble.csv
/// counts only seed 2 (n = 1).
#[test]
fn a_failed_seed_is_listed_and_never_silently_dropped() {
    let dir = temp_dir("it", "failedseed");
    let o = run_tiny(&dir, &["--density", "6", "--seeds", "1,2", "--out", "o"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("seed 1 failed") && e.contains("load-bearing"),
        "{e}"
    );
    assert!(e.contains("seed(s) 1 did not finish"), "{e}");
    let record: serde_json::Value =
        serde_json::from_slice(&read(dir.join("o/ensemble.json"))).unwrap();
    assert_eq!(record["finished"], serde_json::json!([2]));
    assert_eq!(record["failed"][0]["seed"], 1);
    assert_eq!(record["failed"][0]["status"], "failed");
    assert!(record["failed"][0]["error"]
        .as_str()
        .unwrap()
        .contains("load-bearing"));
    let status: serde_json::Value =
        serde_json::from_slice(&read(dir.join("o/status.json"))).unwrap();
    assert_eq!(status["status"], "failed");
    assert_eq!(status["failed"], serde_json::json!([1]));
    let seed1: serde_json::Value =
        serde_json::from_slice(&read(dir.join("o/seed_1/status.json"))).unwrap();
    assert_eq!(seed1["status"], "failed");
    let csv = String::from_utf8(read(dir.join("o/ensemble.csv"))).unwrap();
    for line in csv.lines().skip(1) {
        assert_eq!(line.split(',').nth(2), Some("1"), "{line}");
    }
    // --seeds with a filament list is refused: it has no seed.
    std::fs::write(
        dir.join("list.json"),
        r#"{"box":[4,4],"filaments":[{"x":1,"y":1,"theta":0,"length":1}]}"#,
    )
    .unwrap();
    let o = mikado(
        &dir,
        &[
            "run",
            "--filaments",
            "list.json",
            "--seeds",
            "1,2",
            "--out",
            "f",
        ],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("generated network"), "{}", stderr(&o));
}

/// A free-x compression to ε2 = −0.95 of a 2.5 L box (ly = 0.967 L at step 2): warned of
/// before the run (the prescribed target) and at the step where the box gets smaller than L.
#[test]
fn a_box_shrinking_during_a_stage_warns_at_the_step() {
    let dir = temp_dir("it", "shrinkrun");
    std::fs::write(
        dir.join("s.toml"),
        "[network]\ndensity = 13.0\nbox = [2.5, 2.5]\n\n[material]\nbending_length = 1e-2\n\n\
         [[stages]]\nsteps = 2\neps2 = -0.95\nbc = \"free-x\"\n",
    )
    .unwrap();
    let o = mikado(&dir, &["run", "s.toml", "--out", "o", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("warning: stages[0].eps2 = -0.95"), "{e}");
    let at_step: Vec<&str> = e.lines().filter(|l| l.contains("at step")).collect();
    assert_eq!(at_step.len(), 1, "warned once: {e}");
    assert!(
        at_step[0].contains("at step 2") && at_step[0].contains("x 0.96"),
        "{e}"
    );
}
