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
            let dir = other.file_name().unwrap().to_string_lossy();
            let ours = reference.file_name().unwrap().to_string_lossy();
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

/// An ensemble killed while both seeds run: `--resume` on its directory says how to go on
/// (naming the unfinished seeds), and resuming each seed then `mikado merge` gives the
/// uninterrupted ensemble's `ensemble.csv` byte for byte.
#[test]
fn a_killed_ensemble_resumes_seed_by_seed() {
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
    let o = mikado(&dir, &["run", "--resume", "part"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("ensemble") && err.contains("seed_1, seed_2") && err.contains("mikado merge"),
        "{err}"
    );
    for s in seeds {
        assert_eq!(
            status(&dir.join(s))["status"],
            "running",
            "{s}: the kill came too late"
        );
        ok(&mikado(&dir, &["run", "--resume", s, "--quiet"]));
    }
    ok(&mikado(&dir, &["merge", "part"]));
    assert!(read(dir.join("part/ensemble.csv")) == read(dir.join("ref/ensemble.csv")));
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
