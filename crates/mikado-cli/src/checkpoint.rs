//! `checkpoint.json` and `mikado run --resume DIR` (issue 13, item 2).
//!
//! After every converged step `mikado run` replaces `DIR/checkpoint.json` whole (written to
//! `checkpoint.json.tmp` beside it, then renamed, after `curve.csv` got the step's row):
//! `{"format": 1, "curve_rows", "mesh_fingerprint", "state", "records"}`, where `state` is
//! [`mikado::State`] with its `memory` (the stepper's and solver's memory and the branch hints,
//! so that [`mikado::Simulation::restore`] continues bit for bit), `records` every converged
//! step's [`mikado::StepRecord`] (the curve row; the state only of the steps that are, so far,
//! the nearest to a snapshot strain, which the snapshots at the end may need) and
//! `curve_rows` their number. Floats are written in serde_json's round-trip form, so a
//! checkpoint reads back bit for bit when all its floats are finite; that is checked on the
//! value before it replaces the previous one ([`crate::finite`]), and one that would not read
//! back (a float that is not finite, which JSON writes as `null`) is skipped with a warning
//! (the older checkpoint stays valid). A test reads a run's checkpoint back and compares it.
//!
//! `mikado run --resume DIR` (with no scene and no flag but `--quiet`) reads `DIR/scene.toml`
//! (the resolved scene), `DIR/network.json` and `DIR/checkpoint.json`, builds the simulation
//! from the network file as the run did (the mesh must give the checkpoint's fingerprint),
//! restores the state, writes `curve.csv` again from the checkpoint's rows (a kill may have left
//! a partial line or the row of a step whose checkpoint was not written) and runs the remaining
//! steps; `status.json` goes back to `running`, then `finished` or `failed`. A kill thus loses
//! at most the step in progress, and the resumed `curve.csv` equals an uninterrupted run's byte
//! for byte. A finished run is left alone (exit status 0); a directory without a checkpoint
//! (a run killed before its first step) is an error. Do not resume a run that is still running.
//!
//! Each seed of an ensemble writes its own checkpoints in `DIR/seed_<s>/`. `mikado run --resume
//! DIR` on the ensemble's directory (its `status.json` names `seeds`; `--seeds`, `--shard` and
//! `--threads` may be given, the first two naming the same ensemble) resumes the ensemble: see
//! [`crate::ensemble::resume`]. A single seed can also be resumed alone with `--resume
//! DIR/seed_<s>` (then `mikado merge DIR`, or the ensemble's `--resume DIR`, writes
//! `ensemble.csv`).

use crate::progress::Log;
use crate::run::{Args, BoxError};
use mikado::{Results, Simulation, State, StepRecord};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// The checkpoint's file name in the run's directory.
pub(crate) const CHECKPOINT_FILE: &str = "checkpoint.json";

/// The temporary a checkpoint is written to before it is renamed over [`CHECKPOINT_FILE`].
pub(crate) const CHECKPOINT_TEMP: &str = "checkpoint.json.tmp";

/// The temporary `curve.csv` is written to again on a resume.
pub(crate) const CURVE_TEMP: &str = "curve.csv.tmp";

/// The version of the checkpoint layout.
const FORMAT: u32 = 1;

/// The content of `checkpoint.json` (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Checkpoint {
    format: u32,
    /// The rows of `curve.csv` this checkpoint accounts for (= `records.len()`).
    curve_rows: usize,
    /// FNV-1a hash of the mesh's JSON: the rebuilt simulation must have the same mesh.
    mesh_fingerprint: String,
    /// The state after the last converged step.
    state: State,
    /// Every converged step (module docs: states kept for the snapshot candidates only).
    records: Vec<StepRecord>,
}

impl Checkpoint {
    /// The converged records of the run before the resume.
    pub(crate) fn records(&self) -> &[StepRecord] {
        &self.records
    }

    /// The saved state.
    pub(crate) fn state(&self) -> &State {
        &self.state
    }
}

/// FNV-1a (64 bit) of the mesh's JSON, as 16 hex digits.
pub(crate) fn mesh_fingerprint(sim: &Simulation) -> String {
    let text = serde_json::to_string(sim.mesh()).unwrap_or_default();
    let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{hash:016x}")
}

/// `record` with its state cut to the step counters (no unknowns, no memory).
fn row_only(record: &StepRecord) -> StepRecord {
    let s = &record.state;
    StepRecord {
        row: record.row.clone(),
        state: State {
            x: Vec::new(),
            macro_dofs: s.macro_dofs,
            stage: s.stage,
            stage_step: s.stage_step,
            step: s.step,
            memory: None,
        },
        polish_iterations: record.polish_iterations,
        factorisations: record.factorisations,
    }
}

/// The indices of the records whose Γ are `record_gammas` nearest each of `gammas` (the last on
/// ties, as `mikado::post::pick_snapshots` breaks them): the only records whose states a
/// snapshot can pick once more steps follow, since a later step can only take a pick over.
fn snapshot_candidates(record_gammas: &[f64], gammas: &[f64]) -> Vec<usize> {
    let mut keep = Vec::new();
    for &g in gammas {
        let mut best: Option<(usize, f64)> = None;
        for (i, rg) in record_gammas.iter().enumerate() {
            let d = (rg - g).abs();
            if d.is_finite() && best.is_none_or(|(_, bd)| d <= bd) {
                best = Some((i, d));
            }
        }
        keep.extend(best.map(|(i, _)| i));
    }
    keep
}

/// The converged records of a resumed run: the checkpoint's, then the simulation's own (all of
/// `sim`'s results when nothing was resumed).
pub(crate) fn all_results<'a>(
    prior: &[StepRecord],
    sim: &'a Simulation,
) -> std::borrow::Cow<'a, Results> {
    if prior.is_empty() {
        return std::borrow::Cow::Borrowed(sim.results());
    }
    let steps = prior.iter().chain(&sim.results().steps).cloned().collect();
    std::borrow::Cow::Owned(Results { steps })
}

/// Writes the checkpoints of one run.
///
/// A checkpoint holds every converged step's record, so a run of `n` steps writes `O(n²)`
/// records in all. The records without a state never change once written: their JSON is kept
/// ([`Writer::rows`]) and only the new steps', the snapshot candidates' and the state's are
/// formatted at each step. The text is byte for byte what `serde_json::to_string` gives for the
/// whole [`Checkpoint`] (a test compares them); formatting the floats of all the rows again had
/// made the checkpoints about 10 % of an 800-step run.
pub(crate) struct Writer<'a> {
    dir: &'a Path,
    fingerprint: String,
    snapshots: &'a [f64],
    prior: &'a [StepRecord],
    warned: bool,
    /// The JSON of each record so far without its state ([`row_only`]), in step order.
    rows: Vec<String>,
    /// Whether every float of `rows` is finite (reads back bit for bit).
    rows_finite: bool,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(
        dir: &'a Path,
        sim: &Simulation,
        snapshots: &'a [f64],
        prior: &'a [StepRecord],
    ) -> Self {
        Writer {
            dir,
            fingerprint: mesh_fingerprint(sim),
            snapshots,
            prior,
            warned: false,
            rows: Vec::new(),
            rows_finite: true,
        }
    }

    /// The fingerprint of the simulation's mesh.
    pub(crate) fn fingerprint(&self) -> &str {
        &self.fingerprint
    }

    /// The text of the checkpoint after `sim`'s last converged step, or `None` when it would
    /// not read back bit for bit (a float that is not finite, checked on the values, without
    /// parsing the text again).
    fn text(&mut self, sim: &Simulation) -> Result<Option<String>, BoxError> {
        let all: Vec<&StepRecord> = self.prior.iter().chain(&sim.results().steps).collect();
        for r in &all[self.rows.len()..] {
            let row = row_only(r);
            self.rows_finite &= crate::finite::all_finite(&row);
            self.rows.push(serde_json::to_string(&row)?);
        }
        let state = sim.state();
        let gammas: Vec<f64> = all.iter().map(|r| r.row.gamma).collect();
        let candidates = snapshot_candidates(&gammas, self.snapshots);
        let mut full: Vec<(usize, String)> = Vec::with_capacity(candidates.len());
        let mut finite = self.rows_finite && crate::finite::all_finite(&state);
        for i in candidates {
            if full.iter().any(|(j, _)| *j == i) {
                continue;
            }
            finite &= crate::finite::all_finite(all[i]);
            full.push((i, serde_json::to_string(all[i])?));
        }
        if !finite {
            return Ok(None);
        }
        let n = all.len();
        let mut text = format!(
            "{{\"format\":{FORMAT},\"curve_rows\":{n},\"mesh_fingerprint\":{},\"state\":{},\"records\":[",
            serde_json::to_string(&self.fingerprint)?,
            serde_json::to_string(&state)?,
        );
        for (i, row) in self.rows[..n].iter().enumerate() {
            if i > 0 {
                text.push(',');
            }
            match full.iter().find(|(j, _)| *j == i) {
                Some((_, with_state)) => text.push_str(with_state),
                None => text.push_str(row),
            }
        }
        text.push_str("]}");
        Ok(Some(text))
    }

    /// Replaces `checkpoint.json` with `sim`'s state after its last converged step. A
    /// checkpoint that would not read back bit for bit is skipped, with one warning per run.
    pub(crate) fn write(&mut self, sim: &Simulation, log: &Log) -> Result<(), BoxError> {
        let Some(text) = self.text(sim)? else {
            if !self.warned {
                self.warned = true;
                log.warn(&format!(
                    "mikado run: warning: the state after step {} does not read back bit for bit \
                     from JSON (a value that is not finite?): its checkpoint is not written, an \
                     older one stays",
                    sim.state().step
                ));
            }
            return Ok(());
        };
        let tmp = self.dir.join(CHECKPOINT_TEMP);
        let path = self.dir.join(CHECKPOINT_FILE);
        std::fs::write(&tmp, text)
            .and_then(|()| std::fs::rename(&tmp, &path))
            .map_err(|e| format!("cannot write {}: {e}", path.display()).into())
    }
}

/// Reads and checks `dir/checkpoint.json`.
fn read_checkpoint(dir: &Path) -> Result<Checkpoint, BoxError> {
    let path = dir.join(CHECKPOINT_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if let Some(advice) = ensemble_advice(dir) {
                return Err(advice.into());
            }
            return Err(format!(
                "{} holds no {CHECKPOINT_FILE}: nothing to resume (a run writes one after each \
                 converged step, so a run stopped before its first step has none, and an \
                 ensemble's directory keeps them in its seed_<s>/ directories); start the run \
                 again with --force",
                dir.display()
            )
            .into());
        }
        Err(e) => return Err(format!("cannot read {}: {e}", path.display()).into()),
    };
    let c: Checkpoint = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a mikado checkpoint: {e}", path.display()))?;
    let steps_in_order = c
        .records
        .iter()
        .enumerate()
        .all(|(i, r)| r.row.step == i + 1);
    if c.format != FORMAT
        || c.curve_rows != c.records.len()
        || c.state.step != c.records.len()
        || !steps_in_order
    {
        return Err(format!(
            "{} is inconsistent (format {}, {} curve rows, {} records, state at step {}; \
             expected format {FORMAT}, records numbered 1.. up to the state's step)",
            path.display(),
            c.format,
            c.curve_rows,
            c.records.len(),
            c.state.step
        )
        .into());
    }
    Ok(c)
}

/// For an ensemble's directory (`seed_<s>/` inside): how to resume its unfinished seeds.
fn ensemble_advice(dir: &Path) -> Option<String> {
    let mut seeds: Vec<(u64, bool)> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| {
            let e = e.ok()?;
            let seed = crate::ensemble::seed_of_dir(&e.file_name().to_string_lossy())?;
            let status = std::fs::read_to_string(e.path().join(crate::run::STATUS_FILE)).ok();
            let finished = status
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .is_some_and(|v| v["status"] == "finished");
            Some((seed, finished))
        })
        .collect();
    if seeds.is_empty() {
        return None;
    }
    seeds.sort_unstable();
    let open: Vec<String> = seeds
        .iter()
        .filter(|(_, finished)| !finished)
        .map(|(s, _)| crate::ensemble::seed_dir_name(*s))
        .collect();
    Some(format!(
        "{} is an ensemble's directory, which has no {CHECKPOINT_FILE} of its own: resume each \
         unfinished seed with `mikado run --resume {}/seed_<s>` (unfinished: {}), then \
         `mikado merge {}` writes ensemble.csv and ensemble.json again",
        dir.display(),
        dir.display(),
        if open.is_empty() {
            "none".to_string()
        } else {
            open.join(", ")
        },
        dir.display()
    ))
}

/// The flags given beside `--resume` that it cannot honour (it runs the directory's own scene);
/// for an `ensemble`, `--seeds`, `--shard` and `--threads` are honoured (the first two must name
/// the ensemble's own seeds, which [`crate::ensemble::resume`] checks).
pub(crate) fn conflicting_flags(args: &Args, ensemble: bool) -> Vec<&'static str> {
    let mut v = Vec::new();
    if args.scene.is_some() {
        v.push("a scene file");
    }
    if args.out.is_some() {
        v.push("--out");
    }
    if args.overrides() != mikado::Overrides::default() || args.snapshots.is_some() {
        v.push("a flag that changes the scene");
    }
    if !ensemble && (args.seeds.is_some() || args.threads.is_some() || args.shard.is_some()) {
        v.push("--seeds/--threads/--shard (this is not an ensemble's directory)");
    }
    if args.force {
        v.push("--force");
    }
    v
}

/// `mikado run --resume DIR` (module docs): an ensemble's directory goes to
/// [`crate::ensemble::resume`].
pub(crate) fn resume(dir: &Path, args: &Args) -> crate::CliResult {
    let t0 = Instant::now();
    if let Some(record) = crate::ensemble::EnsembleRecordOnDisk::read(dir)? {
        return crate::ensemble::resume(dir, &record, args, t0);
    }
    let conflicts = conflicting_flags(args, false);
    if !conflicts.is_empty() {
        return Err(format!(
            "--resume DIR continues the run in DIR with its own scene.toml, so it takes no {} \
             (only --quiet)",
            conflicts.join(", ")
        )
        .into());
    }
    let log = Log::new(args.quiet);
    let status_path = dir.join(crate::run::STATUS_FILE);
    if run_status(dir).as_deref() == Some("finished") {
        log.warn(&format!(
            "mikado run --resume: the run in {} is finished ({}): nothing to do",
            dir.display(),
            status_path.display()
        ));
        return Ok(());
    }
    let result = continue_run(dir, &log, t0, args.stop_after_steps);
    log.finish();
    if let Some(summary) = result? {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

/// The `status` of the run marker in `dir` (`running`, `finished`, `failed`), if it reads.
pub(crate) fn run_status(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(crate::run::STATUS_FILE)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["status"].as_str().map(str::to_string)
}

/// Continues the unfinished run in `dir` from its checkpoint, with its own `scene.toml` and
/// `network.json`; `None` when stopped after `stop_after` steps (the test flag).
pub(crate) fn continue_run(
    dir: &Path,
    log: &Log,
    t0: Instant,
    stop_after: Option<usize>,
) -> Result<Option<crate::run::Summary>, BoxError> {
    let checkpoint = read_checkpoint(dir)?;
    let mut scene = mikado::Scene::from_file(&dir.join("scene.toml"))?;
    scene.outputs.directory = dir.to_path_buf();
    let network_path = dir.join("network.json");
    let text = std::fs::read_to_string(&network_path)
        .map_err(|e| format!("cannot read {}: {e}", network_path.display()))?;
    let network = mikado::Network::from_json(&text)
        .map_err(|e| format!("{}: {e}", network_path.display()))?;
    log.note(&format!(
        "mikado run --resume: {} from step {} ({})",
        dir.display(),
        checkpoint.state.step,
        run_status(dir).as_deref().unwrap_or("no status.json")
    ));
    crate::run::run_one_with(&scene, network, dir, log, t0, Some(&checkpoint), stop_after)
}

/// Puts `sim` (built from the run's network and scene) back at the checkpoint and writes
/// `dir/curve.csv` again with the checkpoint's rows (replaced whole: written beside, renamed).
pub(crate) fn restore(
    sim: &mut Simulation,
    checkpoint: &Checkpoint,
    fingerprint: &str,
    dir: &Path,
) -> Result<(), BoxError> {
    if checkpoint.mesh_fingerprint != fingerprint {
        return Err(format!(
            "the network and scene in {} give another mesh than the checkpoint's (fingerprint \
             {fingerprint}, checkpoint {}): cannot resume",
            dir.display(),
            checkpoint.mesh_fingerprint
        )
        .into());
    }
    sim.restore(&checkpoint.state).map_err(|e| {
        format!(
            "cannot restore {}: {e}",
            dir.join(CHECKPOINT_FILE).display()
        )
    })?;
    let rows: Vec<mikado::CurveRow> = checkpoint.records.iter().map(|r| r.row.clone()).collect();
    let path = dir.join("curve.csv");
    let tmp = dir.join(CURVE_TEMP);
    std::fs::write(&tmp, mikado::curve::to_csv(&rows))
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()).into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Six steps to Γ = 0.1 of a 2.5 L box at ρ̄ = 13, l_b = 1e-2 (about 0.2 s in debug).
    fn six_steps() -> Simulation {
        let mut sim = six_steps_unstepped();
        while !sim.is_finished() {
            sim.step().unwrap();
        }
        sim
    }

    /// The simulation of [`six_steps`] before its first step.
    fn six_steps_unstepped() -> Simulation {
        let mut scene = mikado::Scene::builtin_example();
        scene
            .apply(&mikado::Overrides {
                box_size: Some([2.5, 2.5]),
                bending_length: Some(1e-2),
                gamma_max: Some(0.1),
                steps: Some(6),
                ..mikado::Overrides::default()
            })
            .unwrap();
        let network = scene.network.source(Path::new("")).unwrap().load().unwrap();
        Simulation::builder(network)
            .config(scene.config().unwrap())
            .build()
            .unwrap()
    }

    /// What makes keeping only the candidates' states enough: every record that
    /// `pick_snapshots` picks from the whole run is, at every earlier checkpoint that holds it,
    /// one of that checkpoint's candidates (requests between, on and beyond the steps).
    #[test]
    fn every_final_snapshot_pick_was_a_candidate_of_each_checkpoint() {
        let sim = six_steps();
        let records = &sim.results().steps;
        let gammas = [0.0, 0.02, 0.05, 0.06, 0.1, 0.3, -1.0];
        let (picks, _) = mikado::post::pick_snapshots(sim.results(), &gammas);
        let picked: Vec<usize> = picks.iter().filter_map(|p| p.record).collect();
        assert!(picked.len() >= 4, "{picked:?}");
        let record_gammas: Vec<f64> = records.iter().map(|r| r.row.gamma).collect();
        for k in 1..=records.len() {
            let kept = snapshot_candidates(&record_gammas[..k], &gammas);
            for &i in picked.iter().filter(|&&i| i < k) {
                assert!(kept.contains(&i), "record {i} not kept after {k} steps");
            }
        }
    }

    /// The checkpoint as serde writes the whole value: the text [`Writer`] assembles from kept
    /// rows must be this, byte for byte.
    fn whole_value_text(all: &[StepRecord], sim: &Simulation, gammas: &[f64]) -> String {
        let mut records: Vec<StepRecord> = all.iter().map(row_only).collect();
        let record_gammas: Vec<f64> = all.iter().map(|r| r.row.gamma).collect();
        for i in snapshot_candidates(&record_gammas, gammas) {
            records[i] = all[i].clone();
        }
        serde_json::to_string(&Checkpoint {
            format: FORMAT,
            curve_rows: records.len(),
            mesh_fingerprint: mesh_fingerprint(sim),
            state: sim.state(),
            records,
        })
        .unwrap()
    }

    /// The writer's text after each step, with and without records of a resumed run before
    /// them, and with snapshot requests that move between steps (two nearest the same record
    /// too), equals the whole value's serialisation byte for byte.
    #[test]
    fn the_assembled_checkpoint_is_the_whole_values_serialisation() {
        let done = six_steps();
        let prior = done.results().steps[..2].to_vec();
        let gammas = [0.0, 0.031, 0.034, 0.07, 1.0];
        for prior in [&[][..], &prior[..]] {
            let mut sim = six_steps_unstepped();
            let mut w = Writer::new(Path::new("."), &sim, &gammas, prior);
            while !sim.is_finished() {
                sim.step().unwrap();
                let all: Vec<StepRecord> =
                    prior.iter().chain(&sim.results().steps).cloned().collect();
                let text = w.text(&sim).unwrap().expect("finite");
                assert_eq!(text, whole_value_text(&all, &sim, &gammas));
            }
        }
    }

    /// A written checkpoint reads back whole, keeps states for the candidates only, and one
    /// whose counts disagree or that has a key it does not know is refused.
    #[test]
    fn checkpoints_read_back_and_inconsistent_ones_are_refused() {
        let sim = six_steps();
        let dir = std::env::temp_dir().join(format!("mikado-checkpoint-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gammas = [0.05];
        Writer::new(&dir, &sim, &gammas, &[])
            .write(&sim, &Log::new(true))
            .unwrap();
        assert!(!dir.join(CHECKPOINT_TEMP).exists());
        let c = read_checkpoint(&dir).unwrap();
        assert_eq!(c.state, sim.state());
        assert_eq!(c.curve_rows, 6);
        let with_states: Vec<usize> = (0..6)
            .filter(|&i| !c.records[i].state.x.is_empty())
            .collect();
        assert_eq!(
            with_states,
            vec![2],
            "only step 3 (Γ = 0.05) keeps its state"
        );
        assert_eq!(c.records[2], sim.results().steps[2]);
        let text = std::fs::read_to_string(dir.join(CHECKPOINT_FILE)).unwrap();
        let cut = text.replace("\"curve_rows\":6", "\"curve_rows\":5");
        std::fs::write(dir.join(CHECKPOINT_FILE), cut).unwrap();
        let e = read_checkpoint(&dir).unwrap_err().to_string();
        assert!(
            e.contains("inconsistent") && e.contains("5 curve rows"),
            "{e}"
        );
        let extra = text.replacen('{', "{\"bogus\":1,", 1);
        std::fs::write(dir.join(CHECKPOINT_FILE), extra).unwrap();
        let e = read_checkpoint(&dir).unwrap_err().to_string();
        assert!(
            e.contains("not a mikado checkpoint") && e.contains("bogus"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
