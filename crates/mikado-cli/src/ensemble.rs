//! Ensembles of seeds: `mikado run … --seeds 1..R [--threads N] [--shard k/n]` and
//! `mikado merge DIR… [--out DIR]`.
//!
//! # Layout
//! `DIR/seed_<s>/` holds each seed's files, exactly those of a single `mikado run` (`curve.csv`,
//! `scene.toml` with `network.seed = s`, `network.json`, `status.json`, snapshots). Seeds run
//! in parallel on a rayon pool of `--threads` threads; each seed's simulation is serial and its
//! own, so its files do not depend on the thread count (only the `seconds` of its
//! `status.json` do). Beside them:
//!
//! - `ensemble.csv`: per load step `step` (1 to the longest run's total, the grid that every
//!   seed of one scene shares: step `k` is the same prescribed strain in each), the `stage`,
//!   `n` (the seeds whose curve reached the step), then `<column>_mean,<column>_se` for every
//!   curve.csv column after `stage,step` (`gamma_mean,gamma_se,eps1_mean,…,residual_se`), as
//!   `mikado_post::stats::ensemble_curve` gives them: the mean over the `n` seeds and the standard
//!   error `s/√n` (sample deviation, divisor `n − 1`). An empty field is no value (`n = 0`; the
//!   standard error for `n < 2`). Floats in Rust's shortest round-trip form (with an exponent
//!   outside [1e-5, 1e16): `2.6e-18`). The seeds are
//!   summed in increasing order, so the file is byte-identical however the seeds were run,
//!   sharded and merged.
//! - `ensemble.json`: `{"seeds", "finished", "failed": [{"seed", "status", "error",
//!   "steps_done"}], "missing"}`. A seed that failed (or never finished: `status` `running`)
//!   keeps its converged steps in the mean up to where it stopped, as `n` shows, and is listed
//!   here and on stderr; the command then exits with status 1.
//! - `status.json` (of `mikado run --seeds`): `status` (`running`, `finished`, or `failed` when a
//!   seed failed), `command`, `version`, `seeds` (the whole ensemble), `shard` (`"k/n"` or
//!   `null`), `shard_seeds` (the seeds this run took), `finished`, `failed` (seeds), `threads`
//!   and `seconds`.
//!
//! `--shard k/n` runs the seeds at positions `k, k+n, …` (from 1) of the sorted seed list; give
//! each shard its own `--out` (a used directory is refused), e.g.
//! `mikado run scene.toml --seeds 1..64 --shard $SLURM_ARRAY_TASK_ID/16 --out runs/$SLURM_ARRAY_TASK_ID`
//! and then `mikado merge runs/* --out runs`.
//! `mikado merge` reads the `seed_<s>/` directories of every `DIR` given, checks that no seed is
//! there twice and that every seed of the ensembles named in their `status.json` is present (a
//! missing one is listed in `missing` and fails the command), and writes `ensemble.csv` and
//! `ensemble.json` into `--out` (default: the one `DIR` given).
//!
//! - `scene.toml`: the ensemble's resolved scene (each seed's own has its `network.seed`), from
//!   which `--resume` starts a seed that had not begun.
//!
//! `mikado run --resume DIR` continues a killed ensemble in `DIR` ([`resume`]): finished seeds
//! are kept, the others continue from their checkpoints, and `ensemble.csv` is then the
//! uninterrupted ensemble's byte for byte.
//!
//! One JSON line goes to stdout at the end: `{"seconds", "seeds", "finished", "failed", "out"}`
//! (and `threads` for a run).

use crate::args::Shard;
use crate::progress::Log;
use crate::run::{run_one_with, BoxError, STATUS_FILE};
use crate::CliResult;
use mikado::scene::NetworkSource;
use mikado::Scene;
use mikado_post::stats::{ensemble_curve, Curve, PointStat};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The ensemble statistics file.
pub(crate) const ENSEMBLE_CSV: &str = "ensemble.csv";
/// The list of finished and failed seeds.
pub(crate) const ENSEMBLE_JSON: &str = "ensemble.json";

/// The seed of a directory named `seed_<s>`.
pub(crate) fn seed_of_dir(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("seed_")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The directory name of seed `s`.
pub(crate) fn seed_dir_name(s: u64) -> String {
    format!("seed_{s}")
}

/// Whether `name` is a file that an ensemble writes beside its seed directories.
pub(crate) fn is_ensemble_file(name: &str) -> bool {
    name == ENSEMBLE_CSV || name == ENSEMBLE_JSON
}

/// Which seeds to run, and how.
#[derive(Clone, Debug)]
pub(crate) struct Plan {
    /// The whole ensemble, sorted.
    pub seeds: Vec<u64>,
    /// The shard of it this run takes.
    pub shard: Option<Shard>,
    /// Seeds at once (`None`: rayon's default, the available cores).
    pub threads: Option<usize>,
}

/// `status.json` of an ensemble run.
#[derive(Serialize)]
struct EnsembleStatus<'a> {
    status: &'static str,
    command: &'static str,
    version: &'static str,
    seeds: &'a [u64],
    shard: Option<String>,
    shard_seeds: &'a [u64],
    finished: Vec<u64>,
    failed: Vec<u64>,
    threads: usize,
    seconds: f64,
}

/// Runs the seeds of `plan` for the resolved scene into `out` (refused if used, unless `force`);
/// each seed stops after `stop_after` converged steps if given (the hidden test flag, as a kill
/// would: the ensemble then writes no `ensemble.csv` and its marker stays `running`).
pub(crate) fn run(
    resolved: &Scene,
    out: &Path,
    plan: &Plan,
    log: &Log,
    force: bool,
    t0: Instant,
    stop_after: Option<usize>,
) -> CliResult {
    match resolved.network.source(Path::new(""))? {
        NetworkSource::Generate { .. } => {}
        _ => {
            return Err(
                "--seeds needs a generated network (network.density, or --density): \
                        a network file or a filament list has no seed"
                    .into(),
            )
        }
    }
    crate::run::prepare_output(out, force, log)?;
    let here = match plan.shard {
        Some(shard) => shard.select(&plan.seeds),
        None => plan.seeds.clone(),
    };
    // The ensemble's resolved scene, from which `--resume` starts the seeds not yet begun.
    write_text(&out.join(SCENE_FILE), &resolved.to_toml()?)?;
    let ensemble = Ensemble {
        out,
        seeds: &plan.seeds,
        shard: plan.shard,
        here: &here,
        threads: plan.threads,
    };
    ensemble.run(log, t0, stop_after, |seed, log| {
        run_seed(resolved, out, seed, log, stop_after)
    })
}

/// The ensemble's own scene file (the resolved scene before a seed is set), beside the seeds.
const SCENE_FILE: &str = "scene.toml";

/// An ensemble being run or resumed into `out`.
struct Ensemble<'a> {
    out: &'a Path,
    /// The whole ensemble.
    seeds: &'a [u64],
    shard: Option<Shard>,
    /// The seeds this run takes.
    here: &'a [u64],
    threads: Option<usize>,
}

impl Ensemble<'_> {
    /// Runs `seed_run` for every seed of `here` on a pool of `threads`, then (unless a seed was
    /// stopped by `stop_after`) writes `ensemble.csv`, `ensemble.json` and the marker, and prints
    /// the summary line. `seed_run` returns whether the seed stopped before its end.
    fn run(
        &self,
        log: &Log,
        t0: Instant,
        stop_after: Option<usize>,
        seed_run: impl Fn(u64, &Log) -> Result<bool, BoxError> + Sync,
    ) -> CliResult {
        let (out, here) = (self.out, self.here);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads.unwrap_or(0))
            .build()
            .map_err(|e| match self.threads {
                Some(n) if n > 0 => format!("cannot start {n} threads: {e}"),
                _ => format!("cannot start a thread per available core: {e}"),
            })?;
        let threads = pool.current_num_threads();
        let status = |status, finished: Vec<u64>, failed: Vec<u64>| EnsembleStatus {
            status,
            command: "mikado run",
            version: env!("CARGO_PKG_VERSION"),
            seeds: self.seeds,
            shard: self.shard.map(|s| s.to_string()),
            shard_seeds: here,
            finished,
            failed,
            threads,
            seconds: t0.elapsed().as_secs_f64(),
        };
        write_json(
            &out.join(STATUS_FILE),
            &status("running", Vec::new(), Vec::new()),
        )?;
        log.note(&format!(
            "mikado run: {} seed(s) {}on {threads} thread(s) -> {}/seed_<s>/",
            here.len(),
            self.shard
                .map(|s| format!("(shard {s} of {} seeds) ", self.seeds.len()))
                .unwrap_or_default(),
            out.display()
        ));
        // One queue of seeds, each taken by the next thread that is free. rayon's `par_iter`
        // splits the list into chunks (of two seeds for 8 seeds on 2 threads) that a thread
        // runs back to back unless they are stolen, so near the end one thread can still hold
        // two seeds while the other idles; seeds differ by up to 1.6x in CPU time at ρ̄ = 13
        // (2.3 to 3.7 s for seeds 1..8 of the built-in scene, see scripts/ensemble_speedup.sh).
        let next = AtomicUsize::new(0);
        let slots: Vec<Mutex<Option<Result<bool, String>>>> =
            here.iter().map(|_| Mutex::new(None)).collect();
        pool.broadcast(|_| loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(&seed) = here.get(i) else { break };
            let log = log.with_prefix(format!("seed {seed}: "));
            let r = seed_run(seed, &log).map_err(|e| e.to_string());
            *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
        });
        let results: Vec<(u64, Result<bool, String>)> = here
            .iter()
            .zip(slots)
            .map(|(&seed, slot)| {
                let r = slot.into_inner().unwrap_or_else(|e| e.into_inner());
                (
                    seed,
                    r.unwrap_or_else(|| Err("the seed's thread stopped".into())),
                )
            })
            .collect();
        log.finish();
        let (mut finished, mut failed) = (Vec::new(), Vec::new());
        let mut stopped = false;
        for (seed, r) in &results {
            match r {
                Ok(false) => finished.push(*seed),
                Ok(true) => stopped = true,
                Err(e) => {
                    failed.push(*seed);
                    log.warn(&format!("mikado run: seed {seed} failed: {e}"));
                }
            }
        }
        if stopped && stop_after.is_some() {
            // As a kill would leave it: no ensemble files, the marker still "running".
            return Ok(());
        }
        let merged = match write_ensemble(&[out.to_path_buf()], out, Some(here)) {
            Ok(m) => m,
            Err(e) => {
                let mut all_failed = failed.clone();
                all_failed.extend(finished.iter().copied());
                all_failed.sort_unstable();
                write_json(
                    &out.join(STATUS_FILE),
                    &status("failed", Vec::new(), all_failed),
                )?;
                return Err(e);
            }
        };
        let state = if failed.is_empty() {
            "finished"
        } else {
            "failed"
        };
        write_json(
            &out.join(STATUS_FILE),
            &status(state, finished.clone(), failed.clone()),
        )?;
        println!(
            "{}",
            serde_json::json!({
                "seconds": t0.elapsed().as_secs_f64(),
                "seeds": here,
                "finished": finished,
                "failed": failed,
                "out": out.display().to_string(),
                "threads": threads,
            })
        );
        merged.into_result(out)
    }
}

/// Runs one seed into `out/seed_<s>/` (created, or cleaned of an earlier start's files); a
/// failure to load its network is recorded in its `status.json` too. Returns whether it stopped
/// after `stop_after` steps.
fn run_seed(
    resolved: &Scene,
    out: &Path,
    seed: u64,
    log: &Log,
    stop_after: Option<usize>,
) -> Result<bool, BoxError> {
    let t0 = Instant::now();
    let dir = out.join(seed_dir_name(seed));
    let mut scene = resolved.clone();
    scene.network.seed = Some(seed);
    scene.outputs.directory = dir.clone();
    if dir.is_dir() {
        crate::run::remove_stale_outputs(&dir)?;
    }
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let network = match scene.network.source(Path::new("")).and_then(|s| s.load()) {
        Ok(n) => n,
        Err(e) => {
            crate::run::mark_failed(&dir, &e.to_string(), t0)?;
            return Err(e.into());
        }
    };
    let summary = run_one_with(&scene, network, &dir, log, t0, None, stop_after)?;
    Ok(summary.is_none())
}

/// The marker `status.json` of an ensemble run (`mikado run --seeds`), as `--resume` reads it.
#[derive(Clone, Debug, Deserialize)]
pub(crate) struct EnsembleRecordOnDisk {
    pub(crate) status: String,
    pub(crate) seeds: Vec<u64>,
    pub(crate) shard: Option<String>,
    pub(crate) shard_seeds: Vec<u64>,
    /// The seeds that failed (absent from markers written before the field).
    #[serde(default)]
    pub(crate) failed: Vec<u64>,
}

impl EnsembleRecordOnDisk {
    /// The ensemble marker in `dir`; `None` when `dir` holds none (no `status.json`, or a single
    /// run's, which names no `seeds`).
    pub(crate) fn read(dir: &Path) -> Result<Option<Self>, BoxError> {
        let path = dir.join(STATUS_FILE);
        let Ok(text) = std::fs::read_to_string(&path) else {
            return Ok(None);
        };
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
        if v.get("seeds").is_none() {
            return Ok(None);
        }
        serde_json::from_value(v)
            .map(Some)
            .map_err(|e| format!("{}: not an ensemble's status.json: {e}", path.display()).into())
    }
}

/// `mikado run --resume DIR [--seeds …] [--shard k/n] [--threads N]` on an ensemble's
/// directory: finished seeds are kept as they are, a seed with a checkpoint continues from it
/// ([`crate::checkpoint::continue_run`]), a seed not begun (or stopped before its first
/// converged step) starts again from the ensemble's `scene.toml`; then `ensemble.csv`,
/// `ensemble.json` and the marker are written as by an uninterrupted run, byte for byte the
/// same but for the times. `--seeds` and `--shard`, if given, must name the ensemble's own
/// seeds; `--threads` may differ from the run's (the files do not depend on it).
pub(crate) fn resume(
    dir: &Path,
    record: &EnsembleRecordOnDisk,
    args: &crate::run::Args,
    t0: Instant,
) -> CliResult {
    let conflicts = crate::checkpoint::conflicting_flags(args, true);
    if !conflicts.is_empty() {
        return Err(format!(
            "--resume DIR continues the ensemble in DIR with its own scene.toml, so it takes no \
             {} (only --seeds, --shard and --threads naming the same ensemble, and --quiet)",
            conflicts.join(", ")
        )
        .into());
    }
    let shard = record
        .shard
        .as_deref()
        .map(crate::args::parse_shard)
        .transpose()
        .map_err(|e| format!("{}: {e}", dir.join(STATUS_FILE).display()))?;
    if let Some(seeds) = &args.seeds {
        if *seeds != record.seeds || (args.shard.is_some() && args.shard != shard) {
            return Err(format!(
                "--resume {}: the ensemble there runs seeds {:?}{}; --seeds/--shard name {:?}{}",
                dir.display(),
                record.seeds,
                shard.map(|s| format!(" (shard {s})")).unwrap_or_default(),
                seeds,
                args.shard
                    .map(|s| format!(" (shard {s})"))
                    .unwrap_or_default(),
            )
            .into());
        }
    }
    let log = Log::new(args.quiet);
    if record.status == "finished" {
        log.warn(&format!(
            "mikado run --resume: the ensemble in {} is finished ({}): nothing to do",
            dir.display(),
            dir.join(STATUS_FILE).display()
        ));
        return Ok(());
    }
    let scene = ensemble_scene(dir, &record.shard_seeds)?;
    log.note(&format!(
        "mikado run --resume: the ensemble in {} ({})",
        dir.display(),
        record.status
    ));
    let ensemble = Ensemble {
        out: dir,
        seeds: &record.seeds,
        shard,
        here: &record.shard_seeds,
        threads: args.threads,
    };
    let stop_after = args.stop_after_steps;
    ensemble.run(&log, t0, stop_after, |seed, log| {
        let seed_dir = dir.join(seed_dir_name(seed));
        match crate::checkpoint::run_status(&seed_dir).as_deref() {
            Some("finished") => Ok(false),
            _ if seed_dir.join(crate::checkpoint::CHECKPOINT_FILE).is_file() => {
                let summary =
                    crate::checkpoint::continue_run(&seed_dir, log, Instant::now(), stop_after)?;
                Ok(summary.is_none())
            }
            _ => run_seed(&scene, dir, seed, log, stop_after),
        }
    })
}

/// The resolved scene of the ensemble in `dir`: its `scene.toml`, or (for an ensemble written
/// before that file) a seed's, whose seed is replaced by each seed's own when it runs.
fn ensemble_scene(dir: &Path, seeds: &[u64]) -> Result<Scene, BoxError> {
    let own = dir.join(SCENE_FILE);
    let path = std::iter::once(own.clone())
        .chain(
            seeds
                .iter()
                .map(|&s| dir.join(seed_dir_name(s)).join(SCENE_FILE)),
        )
        .find(|p| p.is_file())
        .ok_or_else(|| {
            format!(
                "cannot resume the ensemble in {}: it holds no {SCENE_FILE}, nor does any seed_<s>/",
                dir.display()
            )
        })?;
    let mut scene = Scene::from_file(&path)?;
    scene.outputs.directory = dir.to_path_buf();
    Ok(scene)
}

/// Arguments of `mikado merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Directories holding `seed_<s>/` runs (the `--out` of each shard).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Where `ensemble.csv` and `ensemble.json` go [default: the DIR, when one is given].
    #[arg(long, value_name = "DIR", allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
}

/// Runs `mikado merge`.
pub fn merge(args: MergeArgs) -> CliResult {
    let t0 = Instant::now();
    let out = match (&args.out, args.dirs.as_slice()) {
        (Some(o), _) => o.clone(),
        (None, [one]) => one.clone(),
        (None, _) => {
            return Err(
                "mikado merge with several directories needs --out DIR for the \
                        ensemble.csv"
                    .into(),
            )
        }
    };
    std::fs::create_dir_all(&out)
        .map_err(|e| format!("cannot create the output directory {}: {e}", out.display()))?;
    let merged = write_ensemble(&args.dirs, &out, None)?;
    for f in &merged.record.failed {
        eprintln!(
            "mikado merge: seed {} {}: {}",
            f.seed,
            f.status,
            f.error.as_deref().unwrap_or("no error recorded")
        );
    }
    println!(
        "{}",
        serde_json::json!({
            "seconds": t0.elapsed().as_secs_f64(),
            "seeds": merged.record.seeds,
            "finished": merged.record.finished,
            "failed": merged.record.failed.iter().map(|f| f.seed).collect::<Vec<_>>(),
            "out": out.display().to_string(),
        })
    );
    merged.into_result(&out)
}

/// A seed that did not finish, in `ensemble.json`.
#[derive(Clone, Debug, Serialize)]
struct FailedSeed {
    seed: u64,
    /// Its `status.json` status (`failed`, `running` for a killed run), or `missing`.
    status: String,
    error: Option<String>,
    steps_done: usize,
}

/// `ensemble.json`.
#[derive(Clone, Debug, Serialize)]
struct EnsembleRecord {
    seeds: Vec<u64>,
    finished: Vec<u64>,
    failed: Vec<FailedSeed>,
    missing: Vec<u64>,
}

/// What [`write_ensemble`] found.
struct Merged {
    record: EnsembleRecord,
}

impl Merged {
    /// `Ok` when every seed finished, else an error naming the failed and missing ones.
    fn into_result(self, out: &Path) -> CliResult {
        let r = &self.record;
        if r.failed.is_empty() {
            return Ok(());
        }
        let list = |f: &dyn Fn(&FailedSeed) -> bool| {
            r.failed
                .iter()
                .filter(|s| f(s))
                .map(|s| s.seed.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let failed = list(&|s| s.status != "missing");
        let missing = list(&|s| s.status == "missing");
        let mut parts = Vec::new();
        if !failed.is_empty() {
            parts.push(format!("seed(s) {failed} did not finish"));
        }
        if !missing.is_empty() {
            parts.push(format!("seed(s) {missing} are missing"));
        }
        Err(format!(
            "{} of {} seeds: {}; their converged steps count in {} up to where they stopped \
             (column n), see {}",
            r.failed.len(),
            r.seeds.len(),
            parts.join("; "),
            out.join(ENSEMBLE_CSV).display(),
            out.join(ENSEMBLE_JSON).display()
        )
        .into())
    }
}

/// One seed's curve.csv: the column names after `stage,step`, and per row the stage, the step
/// and the values.
struct SeedCurve {
    columns: Vec<String>,
    stages: Vec<String>,
    steps: Vec<f64>,
    /// `values[j][i]`: column `j` at row `i`.
    values: Vec<Vec<f64>>,
}

/// What a seed directory holds.
struct SeedRun {
    seed: u64,
    status: String,
    error: Option<String>,
    steps_done: usize,
    steps_total: Option<usize>,
    curve: Option<SeedCurve>,
}

/// Reads every `seed_<s>/` of `dirs` (only the seeds of `only`, if given), computes the
/// ensemble and writes `out/ensemble.csv` and `out/ensemble.json`.
fn write_ensemble(dirs: &[PathBuf], out: &Path, only: Option<&[u64]>) -> Result<Merged, BoxError> {
    let mut found: BTreeMap<u64, PathBuf> = BTreeMap::new();
    let mut expected: Vec<u64> = Vec::new();
    for dir in dirs {
        let entries =
            std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
        for entry in entries {
            let entry = entry.map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let Some(seed) = seed_of_dir(&name) else {
                continue;
            };
            if !entry.file_type().is_ok_and(|t| t.is_dir())
                || only.is_some_and(|o| !o.contains(&seed))
            {
                continue;
            }
            if let Some(first) = found.insert(seed, entry.path()) {
                return Err(format!(
                    "seed {seed} is in two directories: {} and {}",
                    first.display(),
                    entry.path().display()
                )
                .into());
            }
        }
        if only.is_none() {
            expected.extend(ensemble_seeds(dir)?);
        }
    }
    if let Some(o) = only {
        expected.extend_from_slice(o);
    }
    expected.extend(found.keys().copied());
    expected.sort_unstable();
    expected.dedup();
    if expected.is_empty() {
        return Err(format!(
            "no seed_<s> directory in {}",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
        .into());
    }
    let mut runs = Vec::new();
    let mut record = EnsembleRecord {
        seeds: expected.clone(),
        finished: Vec::new(),
        failed: Vec::new(),
        missing: Vec::new(),
    };
    for &seed in &expected {
        let Some(dir) = found.get(&seed) else {
            record.missing.push(seed);
            record.failed.push(FailedSeed {
                seed,
                status: "missing".into(),
                error: Some(format!("no {} directory found", seed_dir_name(seed))),
                steps_done: 0,
            });
            continue;
        };
        let run = read_seed(seed, dir)?;
        if run.status == "finished" {
            record.finished.push(seed);
        } else {
            record.failed.push(FailedSeed {
                seed,
                status: run.status.clone(),
                error: run.error.clone(),
                steps_done: run.steps_done,
            });
        }
        runs.push(run);
    }
    let csv = ensemble_csv(&runs)?;
    write_text(&out.join(ENSEMBLE_CSV), &csv)?;
    write_json(&out.join(ENSEMBLE_JSON), &record)?;
    Ok(Merged { record })
}

/// The `seeds` an ensemble run's `status.json` in `dir` names (none without one).
fn ensemble_seeds(dir: &Path) -> Result<Vec<u64>, BoxError> {
    let path = dir.join(STATUS_FILE);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(Vec::new());
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
    Ok(v["seeds"]
        .as_array()
        .map(|a| a.iter().filter_map(|s| s.as_u64()).collect())
        .unwrap_or_default())
}

/// Reads a seed's `status.json` and `curve.csv`.
fn read_seed(seed: u64, dir: &Path) -> Result<SeedRun, BoxError> {
    let status_path = dir.join(STATUS_FILE);
    let (status, error, steps_done, steps_total) = match std::fs::read_to_string(&status_path) {
        Ok(text) => {
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not JSON: {e}", status_path.display()))?;
            (
                v["status"].as_str().unwrap_or("unknown").to_string(),
                v["error"].as_str().map(str::to_string),
                v["steps_done"].as_u64().unwrap_or(0) as usize,
                v["steps_total"].as_u64().map(|n| n as usize),
            )
        }
        Err(_) => (
            "unknown".to_string(),
            Some(format!("no {STATUS_FILE}")),
            0,
            None,
        ),
    };
    let curve_path = dir.join("curve.csv");
    let curve = match std::fs::read_to_string(&curve_path) {
        Ok(text) => Some(parse_curve(&text).map_err(|e| format!("{}: {e}", curve_path.display()))?),
        Err(_) => None,
    };
    Ok(SeedRun {
        seed,
        status,
        error,
        steps_done,
        steps_total,
        curve,
    })
}

/// Splits one CSV line, with `"…"` quoting (`""` inside for a quote), as `CurveRow::to_csv`
/// writes stage names.
pub(crate) fn split_csv(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                fields.last_mut().expect("non-empty").push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(String::new()),
            (c, _) => fields.last_mut().expect("non-empty").push(c),
        }
    }
    fields
}

/// A CSV field, quoted when it needs to be.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Parses a curve.csv whose header begins `stage,step`.
fn parse_curve(text: &str) -> Result<SeedCurve, String> {
    let mut lines = text.lines();
    let header = split_csv(lines.next().ok_or("empty file")?);
    if header.len() < 3 || header[0] != "stage" || header[1] != "step" {
        return Err(format!(
            "the header {:?} does not begin with stage,step",
            header.join(",")
        ));
    }
    let columns = header[2..].to_vec();
    let mut curve = SeedCurve {
        values: vec![Vec::new(); columns.len()],
        columns,
        stages: Vec::new(),
        steps: Vec::new(),
    };
    for (i, line) in lines.enumerate() {
        let f = split_csv(line);
        if f.len() != header.len() {
            return Err(format!(
                "row {} has {} fields, the header {}",
                i + 1,
                f.len(),
                header.len()
            ));
        }
        let step: u64 = f[1]
            .parse()
            .map_err(|_| format!("row {}: step `{}` is not an integer", i + 1, f[1]))?;
        curve.stages.push(f[0].clone());
        curve.steps.push(step as f64);
        for (j, v) in f[2..].iter().enumerate() {
            // An empty field is no value (`differential_modulus` where the stage does not
            // prescribe U12, e.g. tension or a pre-strain): NaN here, left out of the ensemble.
            if v.is_empty() {
                curve.values[j].push(f64::NAN);
                continue;
            }
            let x: f64 = v
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| {
                    format!(
                        "row {}: {} = `{v}` is not a finite number",
                        i + 1,
                        curve.columns[j]
                    )
                })?;
            curve.values[j].push(x);
        }
    }
    Ok(curve)
}

/// The text of `ensemble.csv` over `runs` (sorted by seed).
fn ensemble_csv(runs: &[SeedRun]) -> Result<String, BoxError> {
    let curves: Vec<(&SeedRun, &SeedCurve)> = runs
        .iter()
        .filter_map(|r| r.curve.as_ref().map(|c| (r, c)))
        .collect();
    let columns: Vec<String> = match curves.first() {
        Some((_, c)) => c.columns.clone(),
        None => mikado::CSV_HEADER
            .split(',')
            .skip(2)
            .map(str::to_string)
            .collect(),
    };
    for (r, c) in &curves {
        if c.columns != columns {
            return Err(format!(
                "seed {}'s curve.csv has other columns than seed {}'s: the seeds come from \
                 different versions of mikado",
                r.seed, curves[0].0.seed
            )
            .into());
        }
    }
    let last = runs
        .iter()
        .map(|r| {
            let reached = r
                .curve
                .as_ref()
                .and_then(|c| c.steps.last())
                .map_or(0, |&s| s as usize);
            r.steps_total.unwrap_or(0).max(reached)
        })
        .max()
        .unwrap_or(0);
    let grid: Vec<f64> = (1..=last).map(|k| k as f64).collect();
    // Seeds with at least one row; a seed without any reaches no step.
    let with_rows: Vec<&(&SeedRun, &SeedCurve)> =
        curves.iter().filter(|(_, c)| !c.steps.is_empty()).collect();
    let stats: Vec<Vec<PointStat>> = if with_rows.is_empty() || grid.is_empty() {
        Vec::new()
    } else {
        (0..columns.len())
            .map(|j| {
                // Per seed the runs of consecutive steps where the column has a value (an empty
                // field has none), each its own curve: a seed counts only at its steps with a
                // value (n says how many), and nothing is interpolated across a gap.
                let mut present: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
                for (_, c) in &with_rows {
                    let mut last: Option<f64> = None;
                    for (&x, &y) in c.steps.iter().zip(&c.values[j]) {
                        if y.is_nan() {
                            last = None;
                            continue;
                        }
                        if last != Some(x - 1.0) {
                            present.push((Vec::new(), Vec::new()));
                        }
                        let seg = present.last_mut().expect("pushed");
                        seg.0.push(x);
                        seg.1.push(y);
                        last = Some(x);
                    }
                }
                if present.is_empty() {
                    return Ok(grid
                        .iter()
                        .map(|&x| PointStat {
                            x,
                            n: 0,
                            mean: None,
                            std_error: None,
                        })
                        .collect());
                }
                let cs: Vec<Curve<'_>> = present.iter().map(|(x, y)| Curve { x, y }).collect();
                ensemble_curve(&cs, &grid).map_err(|e| format!("ensemble of {}: {e}", columns[j]))
            })
            .collect::<Result<_, _>>()?
    };
    let mut text = String::from("step,stage,n");
    for c in &columns {
        text.push_str(&format!(",{c}_mean,{c}_se"));
    }
    text.push('\n');
    let opt = |v: Option<f64>| v.map_or_else(String::new, number);
    for (i, &k) in grid.iter().enumerate() {
        let stage = with_rows
            .iter()
            .find_map(|(_, c)| {
                c.steps
                    .iter()
                    .position(|&s| s == k)
                    .map(|p| c.stages[p].as_str())
            })
            .unwrap_or("");
        let n = stats.first().map_or(0, |col| col[i].n);
        text.push_str(&format!("{},{},{n}", i + 1, csv_field(stage)));
        for j in 0..columns.len() {
            let p = stats.get(j).map(|col| col[i]);
            text.push_str(&format!(
                ",{},{}",
                opt(p.and_then(|p| p.mean)),
                opt(p.and_then(|p| p.std_error))
            ));
        }
        text.push('\n');
    }
    Ok(text)
}

/// A float in its shortest round-trip form: plain for magnitudes in [1e-5, 1e16) and zero,
/// else with an exponent (`2.6e-18`, where plain notation would print eighteen zeros).
fn number(x: f64) -> String {
    if x == 0.0 || (1e-5..1e16).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn write_text(path: &Path, text: &str) -> Result<(), BoxError> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()).into())
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), BoxError> {
    let text = serde_json::to_string_pretty(value)?;
    write_text(path, &(text + "\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_directories_are_recognised() {
        assert_eq!(seed_of_dir("seed_12"), Some(12));
        for other in ["seed_", "seed_1a", "seed12", "seeds_1"] {
            assert_eq!(seed_of_dir(other), None, "{other}");
        }
    }

    #[test]
    fn numbers_round_trip_and_stay_short() {
        for x in [
            0.0,
            1.0,
            0.05,
            -3.5e-3,
            2.6226553776572348e-18,
            1e300,
            -1e-5,
            1e16,
        ] {
            let s = number(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        assert_eq!(number(2.6226553776572348e-18), "2.6226553776572348e-18");
        assert_eq!(number(0.05), "0.05");
    }

    #[test]
    fn csv_lines_split_with_quotes() {
        assert_eq!(split_csv("a,\"b,c\",\"d\"\"e\""), vec!["a", "b,c", "d\"e"]);
        assert_eq!(split_csv(&csv_field("x,\"y")), vec!["x,\"y"]);
    }

    /// Two seeds by hand: the second stops after step 1 (failed). Step 1 has n = 2, the mean
    /// and s/√n of the two values; step 2 has n = 1 and no standard error; step 3 (the total)
    /// has n = 0.
    /// An empty field (differential_modulus of a stage that does not prescribe U12) is no
    /// value: that column counts no seed at that step and nothing is interpolated across the
    /// gap, while the other columns are unaffected; a written NaN is an error, not a gap.
    #[test]
    fn empty_fields_are_left_out_of_the_ensemble() {
        let text = "stage,step,gamma,dm\npre,1,0,\nshear,2,0.1,4\nshear,3,0.2,\nshear,4,0.3,8\n";
        let c = parse_curve(text).unwrap();
        let c2 = parse_curve(&text.replace(",4\n", ",6\n")).unwrap();
        let run = |seed, c| SeedRun {
            seed,
            status: "finished".into(),
            error: None,
            steps_done: 4,
            steps_total: Some(4),
            curve: Some(c),
        };
        let out = ensemble_csv(&[run(1, c), run(2, c2)]).unwrap();
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], "step,stage,n,gamma_mean,gamma_se,dm_mean,dm_se");
        assert_eq!(lines[1], "1,pre,2,0,0,,");
        assert_eq!(lines[2], "2,shear,2,0.1,0,5,1");
        // Step 3 has no dm in either seed: no value, not the 6 or 7 of interpolation.
        assert_eq!(lines[3], "3,shear,2,0.2,0,,");
        assert_eq!(lines[4], "4,shear,2,0.3,0,8,0");
        let e = parse_curve("stage,step,gamma\nshear,1,NaN\n")
            .err()
            .unwrap();
        assert!(e.contains("not a finite number"), "{e}");
    }

    #[test]
    fn ensemble_rows_count_the_seeds_that_reached_each_step() {
        let curve = |rows: &[(f64, f64)]| {
            let mut text = String::from("stage,step,gamma,tau\n");
            for (k, (g, t)) in rows.iter().enumerate() {
                text.push_str(&format!("\"sh,ear\",{},{g},{t}\n", k + 1));
            }
            parse_curve(&text).unwrap()
        };
        let run = |seed, status: &str, c| SeedRun {
            seed,
            status: status.into(),
            error: None,
            steps_done: 0,
            steps_total: Some(3),
            curve: Some(c),
        };
        let runs = [
            run(1, "finished", curve(&[(0.1, 1.0), (0.2, 2.0)])),
            run(2, "failed", curve(&[(0.1, 3.0)])),
        ];
        let text = ensemble_csv(&runs).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "step,stage,n,gamma_mean,gamma_se,tau_mean,tau_se");
        // tau at step 1: mean 2, s = √2, s/√2 = 1.
        assert_eq!(lines[1], "1,\"sh,ear\",2,0.1,0,2,1");
        assert_eq!(lines[2], "2,\"sh,ear\",1,0.2,,2,");
        assert_eq!(lines[3], "3,,0,,,,");
        assert_eq!(lines.len(), 4);
    }
}
