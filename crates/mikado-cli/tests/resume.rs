//! `mikado run --resume DIR` (issue 13, item 2): a run stopped after a converged step (by the
//! hidden test flag `--stop-after-steps`, or killed) continues from `checkpoint.json`, and its
//! `curve.csv` and snapshot files equal an uninterrupted run's byte for byte. Runs are small (a
//! 2.5 L box, l_b = 1e-2) so that the file takes seconds in a debug build.

mod common;
use common::{mikado, read, temp_dir};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

fn status(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(dir.join("status.json"))).unwrap()
}

/// Six steps to Γ = 0.1 with three snapshot strains, one of them (0.05) at step 3, before
/// the stops below, so that the resumed run needs a state from before the interruption.
const SIX: [&str; 11] = [
    "run",
    "--box",
    "2.5",
    "--bending-length",
    "1e-2",
    "--gamma-max",
    "0.1",
    "--steps",
    "6",
    "--snapshots",
    "0.02,0.05,0.1",
];

fn run(dir: &Path, out: &str, extra: &[&str]) -> Output {
    let mut args: Vec<&str> = SIX.to_vec();
    args.extend(["--quiet", "--out", out]);
    args.extend(extra);
    mikado(dir, &args)
}

/// Every file of `reference` but the marker (which holds times) is in `other`, and nothing
/// more, with the same bytes (`scene.toml` up to its output directory; `checkpoint.json` too,
/// so the final states and the snapshot records agree bit for bit).
fn assert_same_outputs(reference: &Path, other: &Path) {
    let dir = other.file_name().unwrap().to_string_lossy().into_owned();
    let ours = reference
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert_same_outputs_as(reference, other, (&ours, &dir));
}

/// [`assert_same_outputs`] with the output directories that the two `scene.toml` name given.
fn assert_same_outputs_as(reference: &Path, other: &Path, (ours, dir): (&str, &str)) {
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "status.json")
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(reference), names(other));
    for name in names(reference) {
        let mut theirs = read(other.join(&name));
        if name == "scene.toml" {
            // The resolved scene names its own output directory.
            let text = String::from_utf8(theirs).unwrap();
            theirs = text
                .replace(
                    &format!("directory = \"{dir}\""),
                    &format!("directory = \"{ours}\""),
                )
                .into_bytes();
        }
        assert!(
            read(reference.join(&name)) == theirs,
            "{name} differs between {} and {}",
            reference.display(),
            other.display()
        );
    }
}

/// Stopped after step 2, resumed and stopped again after step 4 (one more partial line of a
/// kill appended each time), resumed to the end: the curve, the snapshots, scene and network
/// equal the uninterrupted run's byte for byte, and the marker goes back to "running", then
/// "finished" with all six steps. The summary line's step count and iterations are the run's.
#[test]
fn a_stopped_run_resumes_to_the_uninterrupted_files() {
    let dir = temp_dir("resume", "stopped");
    let reference = run(&dir, "ref", &[]);
    ok(&reference);
    let o = run(&dir, "part", &["--stop-after-steps", "2"]);
    ok(&o);
    assert!(o.stdout.is_empty(), "a stopped run prints no summary");
    let part = dir.join("part");
    assert_eq!(status(&part)["status"], "running");
    let curve = String::from_utf8(read(part.join("curve.csv"))).unwrap();
    assert_eq!(curve.lines().count(), 1 + 2);
    use std::io::Write;
    let append = |text: &str| {
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(part.join("curve.csv"))
            .unwrap();
        f.write_all(text.as_bytes()).unwrap();
    };
    append("shear,3,0.05,0,0,0,0,0.12"); // a row cut by a kill
    let o = mikado(
        &dir,
        &[
            "run",
            "--resume",
            "part",
            "--stop-after-steps",
            "2",
            "--quiet",
        ],
    );
    ok(&o);
    assert_eq!(status(&part)["status"], "running");
    assert!(!part.join("orientation_6.csv").exists());
    append("shear,5,0.0833,0,0,0,0,0.2083,2.5,2.5,1e-3\n"); // a whole row beyond the checkpoint
    let resumed = mikado(&dir, &["run", "--resume", "part", "--quiet"]);
    ok(&resumed);
    assert_same_outputs(&dir.join("ref"), &part);
    let s = status(&part);
    assert_eq!(s["status"], "finished");
    assert_eq!(
        (s["steps_done"].as_u64(), s["steps_total"].as_u64()),
        (Some(6), Some(6))
    );
    let summary = |o: &Output| -> serde_json::Value { serde_json::from_slice(&o.stdout).unwrap() };
    let (a, b) = (summary(&reference), summary(&resumed));
    for key in [
        "steps",
        "mean_newton_iterations",
        "final_tau",
        "small_strain_shear_modulus",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// With `--predictor hermite` the prediction reads the previous converged state too: the
/// checkpoint keeps it (the stepper's memory), so the resumed run's files still equal the
/// uninterrupted run's byte for byte.
#[test]
fn a_stopped_hermite_run_resumes_to_the_uninterrupted_files() {
    let dir = temp_dir("resume", "hermite");
    ok(&run(&dir, "ref", &["--predictor", "hermite"]));
    ok(&run(
        &dir,
        "part",
        &["--predictor", "hermite", "--stop-after-steps", "3"],
    ));
    assert_eq!(status(&dir.join("part"))["status"], "running");
    ok(&mikado(&dir, &["run", "--resume", "part", "--quiet"]));
    assert_same_outputs(&dir.join("ref"), &dir.join("part"));
    let checkpoint: serde_json::Value =
        serde_json::from_slice(&read(dir.join("part/checkpoint.json"))).unwrap();
    assert!(
        checkpoint.to_string().contains("\"previous\":["),
        "the checkpoint holds the previous state"
    );
}

/// A run killed (SIGKILL) as soon as its checkpoint of step 2 is on disk, wherever it then
/// is (writing a row, a checkpoint, or inside a step), resumes to the uninterrupted run's
/// curve byte for byte. Forty steps take the debug build well over a second, so the kill comes
/// first; the test checks that it did (the marker still says "running").
#[test]
fn a_killed_run_resumes_to_the_uninterrupted_curve() {
    let dir = temp_dir("resume", "killed");
    let forty = |out: &str| {
        let mut v: Vec<String> = SIX[..6].iter().map(|s| s.to_string()).collect();
        v.extend(["0.2", "--steps", "40", "--quiet", "--out", out].map(String::from));
        v
    };
    ok(&mikado(
        &dir,
        &forty("ref").iter().map(String::as_str).collect::<Vec<_>>(),
    ));
    let mut child = Command::new(env!("CARGO_BIN_EXE_mikado"))
        .current_dir(&dir)
        .args(forty("part"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    kill_after_step_2(&mut child, &[dir.join("part/checkpoint.json")]);
    let part = dir.join("part");
    assert_eq!(status(&part)["status"], "running", "the kill came too late");
    let curve_before = read(part.join("curve.csv"));
    assert!(curve_before != read(dir.join("ref/curve.csv")));
    ok(&mikado(&dir, &["run", "--resume", "part", "--quiet"]));
    assert!(read(part.join("curve.csv")) == read(dir.join("ref/curve.csv")));
    assert_eq!(status(&part)["status"], "finished");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Kills `child` as soon as each of `checkpoints` holds step 2 or later.
fn kill_after_step_2(child: &mut std::process::Child, checkpoints: &[PathBuf]) {
    let start = std::time::Instant::now();
    let rows = |p: &PathBuf| {
        std::fs::read(p)
            .ok()
            .and_then(|t| serde_json::from_slice::<serde_json::Value>(&t).ok())
            .and_then(|v| v["curve_rows"].as_u64())
    };
    while !checkpoints.iter().all(|p| rows(p).is_some_and(|r| r >= 2)) {
        assert!(start.elapsed().as_secs() < 120, "no checkpoint of step 2");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before step 2"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

/// An ensemble killed while both seeds run: one seed resumed alone (`--resume DIR/seed_1`, the
/// single-run path), then `mikado run --seeds 1,2 --resume DIR` keeps that finished seed as it
/// is, continues the other from its checkpoint and writes the uninterrupted ensemble's
/// `ensemble.csv` and `ensemble.json` byte for byte, on another thread count.
#[test]
fn a_killed_ensemble_resumes_from_its_directory() {
    let dir = temp_dir("resume", "ensemble");
    let args = |out: &str| {
        let mut v: Vec<String> = SIX[..6].iter().map(|s| s.to_string()).collect();
        v.extend(
            [
                "0.2",
                "--steps",
                "40",
                "--seeds",
                "1,2",
                "--threads",
                "2",
                "--quiet",
                "--out",
                out,
            ]
            .map(String::from),
        );
        v
    };
    let reference = args("ref");
    ok(&mikado(
        &dir,
        &reference.iter().map(String::as_str).collect::<Vec<_>>(),
    ));
    let mut child = Command::new(env!("CARGO_BIN_EXE_mikado"))
        .current_dir(&dir)
        .args(args("part"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let seeds = ["part/seed_1", "part/seed_2"];
    kill_after_step_2(
        &mut child,
        &seeds.map(|s| dir.join(s).join("checkpoint.json")),
    );
    for s in seeds {
        assert_eq!(
            status(&dir.join(s))["status"],
            "running",
            "{s}: the kill came too late"
        );
    }
    assert_eq!(status(&dir.join("part"))["status"], "running");
    ok(&mikado(
        &dir,
        &["run", "--resume", "part/seed_1", "--quiet"],
    ));
    let seed_1 = read(dir.join("part/seed_1/status.json"));
    let o = mikado(
        &dir,
        &[
            "run",
            "--seeds",
            "1,2",
            "--resume",
            "part",
            "--threads",
            "1",
            "--quiet",
        ],
    );
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["finished"], serde_json::json!([1, 2]));
    assert!(
        read(dir.join("part/seed_1/status.json")) == seed_1,
        "the finished seed was run again"
    );
    for f in ["ensemble.csv", "ensemble.json", "seed_2/curve.csv"] {
        assert!(
            read(dir.join("part").join(f)) == read(dir.join("ref").join(f)),
            "{f} differs from the uninterrupted ensemble's"
        );
    }
    assert_eq!(status(&dir.join("part"))["status"], "finished");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Three seeds stopped after two steps (the hidden `--stop-after-steps`, as a kill: no
/// ensemble.csv, the markers "running"), then seed 3's directory removed (a seed the kill came
/// before) and a partial row appended to seed 2's curve: `--resume` on the ensemble's
/// directory gives every seed's files and the ensemble's the uninterrupted run's bytes; a
/// second resume finds the ensemble finished and changes nothing; `--seeds` naming another
/// ensemble, or a flag that changes the scene, is refused.
#[test]
fn a_stopped_ensemble_resumes_to_the_uninterrupted_files() {
    let dir = temp_dir("resume", "ensemble-stopped");
    ok(&run(&dir, "ref", &["--seeds", "1..3", "--threads", "1"]));
    let o = run(
        &dir,
        "part",
        &[
            "--seeds",
            "1..3",
            "--threads",
            "2",
            "--stop-after-steps",
            "2",
        ],
    );
    ok(&o);
    let part = dir.join("part");
    assert!(!part.join("ensemble.csv").exists());
    assert_eq!(status(&part)["status"], "running");
    std::fs::remove_dir_all(part.join("seed_3")).unwrap();
    use std::io::Write;
    std::fs::OpenOptions::new()
        .append(true)
        .open(part.join("seed_2/curve.csv"))
        .unwrap()
        .write_all(b"shear,3,0.05,0,0")
        .unwrap();
    for (flags, message) in [
        (&["--seeds", "1..4"][..], "runs seeds [1, 2, 3]"),
        (&["--steps", "9"][..], "only --seeds, --shard and --threads"),
    ] {
        let mut a = vec!["run", "--resume", "part"];
        a.extend(flags);
        let o = mikado(&dir, &a);
        assert_eq!(o.status.code(), Some(1), "{flags:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(message), "{flags:?}: {err}");
    }
    let o = mikado(&dir, &["run", "--resume", "part", "--quiet"]);
    ok(&o);
    for f in ["ensemble.csv", "ensemble.json", "scene.toml"] {
        let theirs = String::from_utf8(read(part.join(f)))
            .unwrap()
            .replace("directory = \"part\"", "directory = \"ref\"");
        assert!(
            read(dir.join("ref").join(f)) == theirs.into_bytes(),
            "{f} differs from the uninterrupted ensemble's"
        );
    }
    for seed in ["seed_1", "seed_2", "seed_3"] {
        assert_same_outputs_as(
            &dir.join("ref").join(seed),
            &part.join(seed),
            (&format!("ref/{seed}"), &format!("part/{seed}")),
        );
        assert_eq!(status(&part.join(seed))["status"], "finished");
    }
    assert_eq!(status(&part)["status"], "finished");
    assert_eq!(status(&part)["shard_seeds"], serde_json::json!([1, 2, 3]));
    let before = read(part.join("status.json"));
    let o = mikado(&dir, &["run", "--resume", "part"]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("nothing to do"));
    assert!(read(part.join("status.json")) == before);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Resuming a finished run says so, exits 0 and changes nothing; a directory without a
/// checkpoint (the checkpoint removed, or nothing there) is an error that names the file; a
/// flag beside --resume is refused.
#[test]
fn finished_runs_are_left_alone_and_missing_checkpoints_are_errors() {
    let dir = temp_dir("resume", "edges");
    ok(&run(&dir, "done", &[]));
    let done = dir.join("done");
    let before: Vec<Vec<u8>> = ["curve.csv", "status.json", "checkpoint.json"]
        .iter()
        .map(|n| read(done.join(n)))
        .collect();
    let o = mikado(&dir, &["run", "--resume", "done"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("finished") && err.contains("nothing to do"),
        "{err}"
    );
    assert!(o.stdout.is_empty());
    let after: Vec<Vec<u8>> = ["curve.csv", "status.json", "checkpoint.json"]
        .iter()
        .map(|n| read(done.join(n)))
        .collect();
    assert!(before == after, "a finished run was changed");

    ok(&run(&dir, "cut", &["--stop-after-steps", "1"]));
    std::fs::remove_file(dir.join("cut/checkpoint.json")).unwrap();
    for target in ["cut", "nowhere"] {
        let o = mikado(&dir, &["run", "--resume", target]);
        assert_eq!(o.status.code(), Some(1), "{target}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("error:") && err.contains("no checkpoint.json"),
            "{target}: {err}"
        );
    }
    let o = mikado(&dir, &["run", "--resume", "done", "--steps", "9"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("only --quiet"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
