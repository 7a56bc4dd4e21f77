//! `mikado run [SCENE.toml] [--out DIR] [flags]`: run a scene (or the built-in example) and
//! write `DIR/curve.csv`, `DIR/scene.toml` (the resolved scene), `DIR/network.json` and the
//! marker `DIR/status.json`.
//!
//! Without a scene the built-in example runs: simple shear of an RVE at ρ̄ = 13 in a 4L × 4L box,
//! `l_b/L = 1e-3`, fixed box (`U1 = U2 = 0`), Γ from 0 to 0.5 in 50 steps, seed 1. Flags override
//! the scene (see `mikado run --help`); `--gamma-max`, `--steps` and `--bc` act on the last stage.
//! The output directory is `--out`, else the scene's `outputs.directory`, else `out/`.
//!
//! Every value flag takes negative numbers (`--gamma-max -0.5`). Warnings about physically
//! doubtful values (`mikado::Scene::warnings`: l_b, the diameter, the bulk modulus, a box shrunk
//! below the filament length) go to stderr before the run, and a box that shrinks below the
//! filament length during a stage is warned of at the step where it does.
//!
//! Progress goes to stderr (see [`crate::progress`]): a bar with the steps, Γ, the iterations and
//! the time left when stderr is a terminal; otherwise one line per step, and during a step that
//! runs longer than 5 s one heartbeat line every 5 s (iteration, residual; FIRE steps can take
//! thousands of iterations); nothing with `--quiet`. At the end one JSON line (serde) goes to
//! stdout:
//! `{"seconds", "steps", "mean_newton_iterations", "final_tau", "unknowns", "out",
//! "affine_shear_modulus", "small_strain_shear_modulus", "max_local_rotation",
//! "fraction_beyond_1rad", "solver", "equilibrium_checked", "polish_iterations"}` (the moduli side by side, see [`shear_moduli`]; `null` when not
//! computable; `max_local_rotation` is the largest element end rotation from its chord at the last
//! step, radians, and `fraction_beyond_1rad` the fraction of elements beyond 1 rad, with a warning
//! on stderr above 5 %, where the mesh no longer resolves the deformation). `curve.csv`
//! gets one flushed row per completed step (converged; for `--solver incremental`, which does not
//! iterate to equilibrium, taken, with its drift in the `residual` column and a note on each
//! progress line), so a failed step leaves every earlier row on disk;
//! the command then exits with status 1 and a message naming the stage, the step and the reason.
//!
//! Snapshots (thesis ch. 6): for each Γ of the scene's `outputs.snapshot_strains` (or of
//! `--snapshots G1,G2,...`, which replaces them), the converged step nearest that Γ (the last on
//! ties, so Γ = 0 is the end of a pre-strain, or the reference state, step 0, without one) gets
//! `DIR/orientation_<step>.csv` with columns `phi_lo,phi_hi,dodf_count,dodf_length,sof,codf`
//! (`outputs.orientation_bins` bins over [0, π), default 18) and `DIR/orientation_<step>.json`,
//! the summary (total slack, principal stretches and directions, affine stress,
//! non-affinity; see `mikado::post`). They are written at the end of the run, and also when a
//! step fails, from the converged steps; a Γ that the converged steps did not reach is skipped
//! with a note on stderr.
//!
//! VTK (`--vtk`, or the scene's `outputs.vtk`): `DIR/snapshot_<step>.vtp`, VTK XML PolyData of
//! the deformed network (forces, moments, energies, a buckled flag; see `mikado::vtk`), at the
//! steps of the snapshot strains and at the last converged step, also when a step fails.
//! `--vtk-periodic unwrap|cut` (default unwrap; implies `--vtk`) draws an element across the
//! periodic box to its node's image, or cuts it at the box edge.
//!
//! With `--seeds` the run is an ensemble, one run per seed in `DIR/seed_<s>/`: see
//! [`crate::ensemble`].
//!
//! After every converged step `DIR/checkpoint.json` is replaced (the state with the stepper's
//! and solver's memory), and `mikado run --resume DIR` continues a killed run from it, bit for
//! bit: see [`crate::checkpoint`].
//!
//! # `status.json` and a used output directory
//! An output directory that holds a file `mikado run` writes (`curve.csv`, `scene.toml`,
//! `network.json`, `status.json`, `checkpoint.json`, `orientation_<n>.csv`, `orientation_<n>.json`,
//! `snapshot_<n>.vtp`, an
//! ensemble's `ensemble.csv` / `ensemble.json`) or a `seed_<s>/` directory is refused, naming
//! them, and nothing is touched. With `--force` those files are removed first (inside
//! `seed_<s>/` too, and a seed directory left empty), so that no file of an older run survives
//! beside the new ones; any other file is left alone. Then `DIR/status.json` is written, replaced whole
//! (written beside and renamed) each time it changes:
//! `{"status": "running", "steps_total", "steps_done": 0, …}` at the start,
//! `"finished"` at the end, or `"failed"` with `"error"` (the message) and, for a step that did
//! not converge, `"failure": {"stage", "stage_index", "stage_step", "step", "reason",
//! "iterations", "residual"}` as [`mikado::StepFailure`] gives them. A `curve.csv` whose
//! `status.json` does not say `"finished"` is partial (a killed run stays at `"running"`). Every
//! status has `command`, `version`, `steps_done`, `steps_total` (`null` before the simulation is
//! set up) and `seconds`.

use crate::checkpoint::{Checkpoint, CHECKPOINT_FILE, CHECKPOINT_TEMP, CURVE_TEMP};
use crate::progress::Log;
use crate::CliResult;
use mikado::scene::LiquidKind;
use mikado::{BcSet, CrosslinkKind, CurveWriter, Model, Overrides, Scene, Simulation, SolverKind};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The name of the run marker in the output directory.
pub(crate) const STATUS_FILE: &str = "status.json";

/// The fixed file names `mikado run` writes into its output directory (the snapshots come on top,
/// see [`is_own_output`]).
const OWN_FILES: [&str; 4] = ["curve.csv", "scene.toml", "network.json", STATUS_FILE];

/// Whether `name` is a file that `mikado run` writes: one of [`OWN_FILES`], the marker's
/// temporary, or a snapshot `orientation_<n>.csv` / `orientation_<n>.json` / `snapshot_<n>.vtp`.
fn is_own_output(name: &str) -> bool {
    if OWN_FILES.contains(&name)
        || name == status_temp_name()
        || [CHECKPOINT_FILE, CHECKPOINT_TEMP, CURVE_TEMP].contains(&name)
    {
        return true;
    }
    let snapshot = |prefix: &str, ext: &str| {
        name.strip_prefix(prefix)
            .and_then(|rest| rest.strip_suffix(ext))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    snapshot("orientation_", ".csv")
        || snapshot("orientation_", ".json")
        || snapshot("snapshot_", ".vtp")
}

fn status_temp_name() -> String {
    format!("{STATUS_FILE}.tmp")
}

/// Removes the files of an earlier run from `dir` (only [`is_own_output`] names, only files)
/// and returns their names, sorted.
pub(crate) fn remove_stale_outputs(dir: &Path) -> Result<Vec<String>, String> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot list the output directory {}: {e}", dir.display()))?;
    let mut removed = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_file && is_own_output(&name) {
            std::fs::remove_file(entry.path()).map_err(|e| {
                format!(
                    "cannot remove the stale {} of an earlier run: {e}",
                    entry.path().display()
                )
            })?;
            removed.push(name);
        }
    }
    removed.sort();
    Ok(removed)
}

/// A step that did not converge, as [`mikado::StepFailure`] gives it.
#[derive(Clone, Debug, Serialize)]
struct FailureRecord {
    stage: String,
    stage_index: usize,
    stage_step: usize,
    step: usize,
    reason: String,
    iterations: usize,
    /// `null` when not finite.
    residual: f64,
    /// The node and DOF the failure names (a singular tangent), e.g. `{"node": 12, "dof":
    /// "Uy"}`; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    at: Option<Location>,
}

/// A node and one of its DOFs.
#[derive(Clone, Debug, Serialize)]
struct Location {
    node: usize,
    dof: String,
}

impl From<&mikado::StepFailure> for FailureRecord {
    fn from(f: &mikado::StepFailure) -> Self {
        FailureRecord {
            stage: f.stage.clone(),
            stage_index: f.stage_index,
            stage_step: f.stage_step,
            step: f.step,
            reason: f.reason(),
            iterations: f.iterations,
            residual: f.residual,
            at: f.at.map(|(n, d)| Location {
                node: n.index(),
                dof: format!("{d:?}"),
            }),
        }
    }
}

/// The content of `status.json` (see the module docs).
#[derive(Clone, Debug, Serialize)]
struct Status {
    status: &'static str,
    command: &'static str,
    version: &'static str,
    steps_done: usize,
    steps_total: Option<usize>,
    seconds: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    failure: Option<FailureRecord>,
}

/// Writes `status.json` in `dir`: to a temporary beside it, then renamed over it, so that a
/// reader sees the old or the new marker whole.
fn write_status(dir: &Path, status: &Status) -> Result<(), String> {
    let text = serde_json::to_string_pretty(status)
        .map_err(|e| format!("cannot serialise {STATUS_FILE}: {e}"))?;
    let tmp = dir.join(status_temp_name());
    let path = dir.join(STATUS_FILE);
    std::fs::write(&tmp, text + "\n")
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Marks the run in `dir` failed before its simulation was set up (its network could not be
/// loaded).
pub(crate) fn mark_failed(dir: &Path, error: &str, t0: Instant) -> Result<(), String> {
    write_status(
        dir,
        &Status {
            status: "failed",
            command: "mikado run",
            version: env!("CARGO_PKG_VERSION"),
            steps_done: 0,
            steps_total: None,
            seconds: t0.elapsed().as_secs_f64(),
            error: Some(error.to_string()),
            failure: None,
        },
    )
}

/// What the steps of a run left behind, for the marker.
#[derive(Default)]
struct Progress {
    steps_done: usize,
    steps_total: Option<usize>,
    failure: Option<FailureRecord>,
}

/// Arguments of `mikado run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML). Without one, the built-in example runs.
    pub scene: Option<PathBuf>,
    /// Output directory [default: the scene's outputs.directory, else `out`].
    #[arg(long, allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Load the network from a filament list `{"box":[lx,ly],"filaments":[{"x","y","theta","length"}]}`.
    #[arg(long, value_name = "FILE", allow_hyphen_values = true)]
    pub filaments: Option<PathBuf>,
    /// Density ρ̄ = N L²/(lx ly) of a generated network.
    #[arg(long, allow_hyphen_values = true)]
    pub density: Option<f64>,
    /// Box `LX[,LY]` in units of L (one value: square).
    #[arg(long = "box", value_name = "LX[,LY]", value_parser = crate::args::parse_box, allow_hyphen_values = true)]
    pub box_size: Option<[f64; 2]>,
    /// Seed of a generated network.
    #[arg(long, value_parser = crate::args::parse_seed, allow_hyphen_values = true, conflicts_with = "seeds")]
    pub seed: Option<u64>,
    /// Run an ensemble of generated networks, one per seed: `A..B` (inclusive), `S1,S2,...` or
    /// a mix (`1..4,9`). Each seed writes `DIR/seed_<s>/` (the files of a single run); `DIR`
    /// gets `ensemble.csv` (mean and standard error of every curve column per step, with the
    /// number `n` of seeds that reached it), `ensemble.json` (finished and failed seeds) and
    /// `status.json`.
    #[arg(long, value_name = "A..B|S1,S2,...", value_parser = crate::args::parse_seeds, allow_hyphen_values = true)]
    pub seeds: Option<std::vec::Vec<u64>>,
    /// Seeds run at once in an ensemble, at most 1024 [default, or 0: the available cores].
    /// Each seed's files are byte-identical whatever the number.
    #[arg(long, value_name = "N", requires = "seeds", value_parser = crate::args::parse_threads, allow_hyphen_values = true)]
    pub threads: Option<usize>,
    /// Run shard `k` of `n` of the ensemble (every n-th seed from the k-th), e.g. for a Slurm job
    /// array; `mikado merge` combines the shards' directories.
    #[arg(long, value_name = "K/N", requires = "seeds", value_parser = crate::args::parse_shard, allow_hyphen_values = true)]
    pub shard: Option<crate::args::Shard>,
    /// No progress bar or per-step lines (warnings and errors are still printed).
    #[arg(long)]
    pub quiet: bool,
    /// Run into an output directory that holds an earlier run's files: they are removed first
    /// (without it such a directory is refused).
    #[arg(long)]
    pub force: bool,
    /// Merge distance (units of L, in (0, 0.01], default 1e-4): crossings closer than this along
    /// a filament become one crosslink, for a generated network, a --filaments list or a network
    /// file (whose crosslinks are then built again).
    #[arg(long, allow_hyphen_values = true)]
    pub merge_distance: Option<f64>,
    /// Boundary model: `unit-cell` or `rve` (alias `periodic`).
    #[arg(long, allow_hyphen_values = true)]
    pub model: Option<Model>,
    /// Crosslinks: `rigid` or `hinged`.
    #[arg(long, value_parser = parse_crosslinks, allow_hyphen_values = true)]
    pub crosslinks: Option<CrosslinkKind>,
    /// Bending length l_b = √(EI/EA) in units of L.
    #[arg(long, allow_hyphen_values = true)]
    pub bending_length: Option<f64>,
    /// Minimum number of elements per segment.
    #[arg(long, allow_hyphen_values = true)]
    pub elements_per_segment: Option<usize>,
    /// Maximum element length in units of L (default 0.0275; with the default --mesh-grading
    /// 0.5 within 1 % of converged at l_b = 1e-3; 0.1 is the thesis's 10 elements per filament;
    /// 100 gives one element per segment). Graded, it bounds the equal length of a segment's
    /// elements.
    #[arg(long, allow_hyphen_values = true)]
    pub max_element_length: Option<f64>,
    /// Target shear strain Γ of the last stage.
    #[arg(long, allow_hyphen_values = true)]
    pub gamma_max: Option<f64>,
    /// Number of steps of the last stage.
    #[arg(long, allow_hyphen_values = true)]
    pub steps: Option<usize>,
    /// Nonlinear solver: `newton`, `incremental`, `fire` or `fire-newton` (FIRE, then a
    /// Newton polish whose iterations each progress line reports).
    #[arg(long, allow_hyphen_values = true)]
    pub solver: Option<SolverKind>,
    /// Liquid cell: `none`, `penalty` or `incompressible`.
    #[arg(long, allow_hyphen_values = true)]
    pub liquid: Option<LiquidKind>,
    /// Bulk modulus K of the penalty liquid, in units of EA/L.
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    pub bulk_modulus: Option<f64>,
    /// Filament diameter D in units of L (liquid area fraction).
    #[arg(long, value_name = "D", allow_hyphen_values = true)]
    pub diameter: Option<f64>,
    /// Boundary conditions of the last stage (thesis §4.3): `fixed`, `free`, `free-x`, `free-y`.
    #[arg(long, allow_hyphen_values = true)]
    pub bc: Option<BcSet>,
    /// Snapshot strains `G1,G2,...` (Γ values; replaces the scene's outputs.snapshot_strains).
    #[arg(long, value_name = "G1,G2,...", value_parser = parse_snapshots, allow_hyphen_values = true)]
    pub snapshots: Option<SnapshotStrains>,
    /// Axial strain measure of the elements: `chord`, `bowing` or `arc-length` (default).
    /// `--axial-strain chord --elements-per-segment 1 --max-element-length 100` is the
    /// discretisation of a corotational elasticBeamColumn with one element per segment.
    #[arg(long)]
    pub axial_strain: Option<mikado::AxialStrain>,
    /// Predictor of each step's first iterate: `tangent` (default), `hermite` (the tangent plus
    /// the curvature of the path over the last step, kept where it lowers the energy: fewer
    /// iterations where steps are smooth, more where nearly every step buckles something),
    /// `secant`, `auto` or `none`. Replaces the scene's solver.predictor.
    #[arg(long, allow_hyphen_values = true)]
    pub predictor: Option<mikado::PredictorKind>,
    /// Grading of each segment's elements toward its crosslinks, in [0, 1) (default 0.5; 0:
    /// equal elements; with A > 0 the elements next to a crosslink are about 1 − A times the
    /// equal length, the same number per segment). Replaces the scene's mesh.grading.
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    pub mesh_grading: Option<f64>,
    /// Continue the killed (or failed) run in DIR from its checkpoint.json, with DIR's own
    /// scene.toml and network.json: the resumed curve.csv equals an uninterrupted run's. Takes no
    /// scene and no other flag but --quiet; a finished run is left alone. On an ensemble's DIR:
    /// finished seeds are kept, the others resume, then ensemble.csv is written (--seeds and
    /// --shard may name the same ensemble, --threads is free).
    #[arg(long, value_name = "DIR", allow_hyphen_values = true)]
    pub resume: Option<PathBuf>,
    /// For tests: stop after this many converged steps of this invocation, as a kill would
    /// (status.json stays "running"; the checkpoint of the last step is written).
    #[arg(long, hide = true, value_name = "K")]
    pub stop_after_steps: Option<usize>,
    /// VTK snapshots `snapshot_<step>.vtp` at the snapshot strains and at the end (sets the
    /// scene's outputs.vtk).
    #[arg(long)]
    pub vtk: bool,
    /// How `--vtk` draws elements across the periodic box: `unwrap` (to the node's periodic
    /// image, default) or `cut` (at the box edge); implies `--vtk`.
    #[arg(long, value_name = "MODE")]
    pub vtk_periodic: Option<mikado::vtk::PeriodicImages>,
}

/// The Γ values of `--snapshots`, one argument (clap would read a bare `Vec<f64>` field as
/// repeated single values and panic on the list the parser returns).
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotStrains(pub Vec<f64>);

fn parse_snapshots(s: &str) -> Result<SnapshotStrains, String> {
    if s.trim().is_empty() {
        return Ok(SnapshotStrains(Vec::new()));
    }
    s.split(',')
        .map(|p| match p.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(format!(
                "--snapshots: `{v}` is not finite (finite Γ values)"
            )),
            Err(e) => Err(format!("--snapshots: `{p}` is not a number: {e}")),
        })
        .collect::<Result<_, _>>()
        .map(SnapshotStrains)
}
fn parse_crosslinks(s: &str) -> Result<CrosslinkKind, String> {
    match s {
        "rigid" => Ok(CrosslinkKind::Rigid),
        "hinged" => Ok(CrosslinkKind::Hinged),
        _ => Err(format!("crosslinks `{s}` is not one of: rigid, hinged")),
    }
}

impl Args {
    pub(crate) fn overrides(&self) -> Overrides {
        Overrides {
            filaments: self.filaments.clone(),
            density: self.density,
            box_size: self.box_size,
            seed: self.seed,
            merge_distance: self.merge_distance,
            model: self.model,
            crosslinks: self.crosslinks,
            bending_length: self.bending_length,
            elements_per_segment: self.elements_per_segment,
            max_element_length: self.max_element_length,
            gamma_max: self.gamma_max,
            steps: self.steps,
            solver: self.solver,
            liquid: self.liquid,
            bulk_modulus: self.bulk_modulus,
            diameter: self.diameter,
            bc: self.bc,
            axial_strain: self.axial_strain,
            mesh_grading: self.mesh_grading,
            predictor: self.predictor,
        }
    }
}

fn write_file(path: &Path, text: &str) -> Result<(), BoxError> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()).into())
}

/// Writes the snapshots of `snapshots` (Γ values) from `sim`'s converged steps into `out`:
/// `orientation_<step>.csv` and `orientation_<step>.json` per step named (see `mikado::post`
/// for the choice of step: the nearest converged step, the last on ties, the reference for
/// Γ = 0 without pre-strain; values not reached are skipped with a note on stderr).
pub(crate) fn write_orientation(
    sim: &Simulation,
    results: &mikado::Results,
    snapshots: &[f64],
    bins: usize,
    out: &Path,
    log: &Log,
) -> Result<mikado::post::WrittenSnapshots, BoxError> {
    let w = mikado::post::write_snapshots_of(sim, results, snapshots, bins, out)?;
    for r in &w.reports {
        log.note(&format!(
            "mikado run: snapshot Γ = {:?} -> step {} ({}, gamma={:.4}): {}, {}",
            r.requested_gamma,
            r.step,
            r.stage,
            r.gamma,
            mikado::post::orientation_file_name(r.step),
            mikado::post::summary_file_name(r.step)
        ));
    }
    if !w.skipped.is_empty() {
        log.note(&format!(
            "mikado run: snapshot strains {:?} not reached by the completed steps, not written",
            w.skipped
        ));
    }
    Ok(w)
}

/// An error that can cross threads (the seeds of an ensemble run on a rayon pool).
pub(crate) type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// The scene of `mikado run` with its flags applied and resolved, and the output directory.
pub(crate) fn resolve(args: &Args) -> Result<Scene, BoxError> {
    let (mut scene, base) = match &args.scene {
        Some(p) => (
            Scene::from_file(p)?,
            p.parent().map(Path::to_path_buf).unwrap_or_default(),
        ),
        None => (Scene::builtin_example(), PathBuf::new()),
    };
    // Flag paths are relative to the working directory, scene paths to the scene's directory.
    let mut o = args.overrides();
    if let Some(f) = o.filaments.take() {
        o.filaments = Some(std::path::absolute(&f).unwrap_or(f));
    }
    scene.apply(&o)?;
    let mut resolved = scene.resolved(&base)?;
    if let Some(out) = &args.out {
        resolved.outputs.directory = out.clone();
    }
    if let Some(g) = &args.snapshots {
        resolved.outputs.snapshot_strains = g.0.clone();
    }
    if args.vtk || args.vtk_periodic.is_some() {
        let mode = args.vtk_periodic.or(resolved.outputs.vtk);
        resolved.outputs.vtk = Some(mode.unwrap_or_default());
    }
    resolved.config()?;
    Ok(resolved)
}

/// Whether `name` in an output directory belongs to `mikado run`: a file of a single run
/// ([`is_own_output`]), an ensemble's `ensemble.csv` / `ensemble.json`, or a `seed_<s>`
/// directory.
fn is_run_entry(name: &str, is_dir: bool) -> bool {
    if is_dir {
        crate::ensemble::seed_of_dir(name).is_some()
    } else {
        is_own_output(name) || crate::ensemble::is_ensemble_file(name)
    }
}

/// The entries of an earlier run in `dir`, sorted (none if `dir` does not exist).
fn earlier_run_entries(dir: &Path) -> Result<Vec<String>, String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(Vec::new());
    };
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if is_run_entry(&name, is_dir) {
            found.push(name);
        }
    }
    found.sort();
    Ok(found)
}

/// Makes `out` ready for a new run: created if missing; if it holds an earlier run's files,
/// refused, or with `force` cleaned (mikado's own files removed, in `seed_<s>/` too, and a seed
/// directory left empty removed; any other file is kept).
pub(crate) fn prepare_output(out: &Path, force: bool, log: &Log) -> Result<(), BoxError> {
    let found = earlier_run_entries(out)?;
    if !found.is_empty() {
        if !force {
            return Err(format!(
                "the output directory {} holds the files of an earlier run ({}): choose another \
                 --out, or pass --force to remove them and start clean",
                out.display(),
                found.join(", ")
            )
            .into());
        }
        for name in &found {
            let path = out.join(name);
            if path.is_dir() {
                remove_stale_outputs(&path)?;
                let _ = std::fs::remove_dir(&path); // kept if other files remain
            } else {
                std::fs::remove_file(&path).map_err(|e| {
                    format!("cannot remove {} of an earlier run: {e}", path.display())
                })?;
            }
        }
        log.note(&format!(
            "mikado run: --force: removed the earlier run's {} from {}",
            found.join(", "),
            out.display()
        ));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| format!("cannot create the output directory {}: {e}", out.display()))?;
    Ok(())
}

/// Runs `mikado run`.
pub fn run(args: Args) -> CliResult {
    if let Some(dir) = &args.resume {
        return crate::checkpoint::resume(dir, &args);
    }
    let t0 = Instant::now();
    let resolved = resolve(&args)?;
    let log = Log::new(args.quiet);
    for w in resolved.warnings() {
        log.warn(&format!("mikado run: warning: {w}"));
    }
    let out = resolved.outputs.directory.clone();
    if let Some(seeds) = &args.seeds {
        let plan = crate::ensemble::Plan {
            seeds: seeds.clone(),
            shard: args.shard,
            threads: args.threads,
        };
        return crate::ensemble::run(
            &resolved,
            &out,
            &plan,
            &log,
            args.force,
            t0,
            args.stop_after_steps,
        );
    }
    // A single run: the network is loaded before the output directory is touched.
    let network = resolved.network.source(Path::new(""))?.load()?;
    prepare_output(&out, args.force, &log)?;
    let result = run_one_with(
        &resolved,
        network,
        &out,
        &log,
        t0,
        None,
        args.stop_after_steps,
    );
    log.finish();
    if let Some(summary) = result? {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

/// Runs one resolved scene into `out` (which [`prepare_output`] made ready) with `status.json`
/// kept up to date, and returns the summary line's content; continued `from` a checkpoint of
/// the run in `out` (`mikado run --resume`), or stopped after `stop_after` converged steps (then
/// `None`, and the marker stays "running").
pub(crate) fn run_one_with(
    resolved: &Scene,
    network: mikado::Network,
    out: &Path,
    log: &Log,
    t0: Instant,
    from: Option<&Checkpoint>,
    stop_after: Option<usize>,
) -> Result<Option<Summary>, BoxError> {
    let snapshots = resolved.outputs.snapshot_strains.clone();
    let bins = resolved.outputs.orientation_bins;
    let config = resolved.config()?;
    let status = |status: &'static str, p: &Progress, error: Option<String>| Status {
        status,
        command: "mikado run",
        version: env!("CARGO_PKG_VERSION"),
        steps_done: p.steps_done,
        steps_total: p.steps_total,
        seconds: t0.elapsed().as_secs_f64(),
        error,
        failure: p.failure.clone(),
    };
    let mut progress = Progress {
        steps_done: from.map_or(0, |c| c.state().step),
        ..Progress::default()
    };
    write_status(out, &status("running", &progress, None))?;
    let job = Job {
        resolved,
        config,
        out,
        snapshots: &snapshots,
        bins,
        t0,
        log,
        from,
        stop_after,
    };
    match execute(job, network, &mut progress) {
        Ok(None) => Ok(None),
        Ok(Some(summary)) => {
            write_status(out, &status("finished", &progress, None))?;
            Ok(Some(summary))
        }
        Err(e) => {
            if let Some(total) = progress.steps_total {
                log.skip(total.saturating_sub(progress.steps_done) as u64);
            }
            if let Err(w) = write_status(out, &status("failed", &progress, Some(e.to_string()))) {
                log.warn(&format!("mikado run: {w}"));
            }
            Err(e)
        }
    }
}

/// The one JSON line `mikado run` prints on stdout at the end (module docs); non-finite values
/// are `null`.
#[derive(Clone, Debug, Serialize)]
pub(crate) struct Summary {
    pub seconds: f64,
    pub steps: usize,
    pub mean_newton_iterations: f64,
    pub final_tau: Option<f64>,
    pub unknowns: usize,
    pub out: String,
    pub affine_shear_modulus: Option<f64>,
    pub small_strain_shear_modulus: Option<f64>,
    pub max_local_rotation: Option<f64>,
    pub fraction_beyond_1rad: Option<f64>,
    pub solver: &'static str,
    pub equilibrium_checked: bool,
    pub polish_iterations: usize,
}

/// `Some(v)` for a finite `v`.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// What [`execute`] needs besides the network.
struct Job<'a> {
    resolved: &'a Scene,
    config: mikado::Config,
    out: &'a Path,
    snapshots: &'a [f64],
    bins: usize,
    t0: Instant,
    log: &'a Log,
    from: Option<&'a Checkpoint>,
    stop_after: Option<usize>,
}

/// Sets up the simulation, runs its steps and writes every output but `status.json`, recording
/// in `progress` how far it got.
fn execute(
    job: Job<'_>,
    network: mikado::Network,
    progress: &mut Progress,
) -> Result<Option<Summary>, BoxError> {
    let Job {
        resolved,
        config,
        out,
        snapshots,
        bins,
        t0,
        log,
        from,
        stop_after,
    } = job;
    if from.is_none() {
        write_file(&out.join("scene.toml"), &resolved.to_toml()?)?;
    }
    let kind = config.solver.kind;
    let ea = config.material.ea;
    let mut sim = Simulation::builder(network)
        .config(config)
        .observer(Box::new(Heartbeat::new(ea, log.clone())))
        .build()?;
    progress.steps_total = Some(sim.total_steps());
    let prior = from.map_or(&[][..], Checkpoint::records);
    let mut checkpoints = crate::checkpoint::Writer::new(out, &sim, snapshots, prior);
    let curve_path = out.join("curve.csv");
    let mut curve = match from {
        None => {
            write_file(&out.join("network.json"), &sim.network().to_json())?;
            let file = std::fs::File::create(&curve_path)
                .map_err(|e| format!("cannot create {}: {e}", curve_path.display()))?;
            CurveWriter::new(std::io::BufWriter::new(file))?
        }
        Some(c) => {
            crate::checkpoint::restore(&mut sim, c, checkpoints.fingerprint(), out)?;
            CurveWriter::append(std::io::BufWriter::new(
                std::fs::OpenOptions::new()
                    .append(true)
                    .open(&curve_path)
                    .map_err(|e| format!("cannot open {}: {e}", curve_path.display()))?,
            ))
        }
    };
    log.add_steps((sim.total_steps() - sim.steps_done()) as u64);
    let total = sim.total_steps();
    log.note(&format!(
        "mikado run: {} filaments, {} elements, {} unknowns, {} steps -> {}",
        sim.network().filaments.len(),
        sim.mesh().elements.len(),
        sim.n_unknowns(),
        total,
        out.display()
    ));
    let length = sim.filament_length();
    let mut box_warned = false;
    let mut iterations: usize = prior.iter().map(|r| r.row.newton_iterations).sum();
    let mut polish: usize = prior.iter().map(|r| r.polish_iterations).sum();
    let mut last_tau = prior.last().map_or(f64::NAN, |r| r.row.tau);
    let mut taken = 0usize;
    loop {
        match sim.step() {
            Ok(None) => break,
            Ok(Some(rec)) => {
                let r = &rec.row;
                curve.write_row(r)?;
                iterations += r.newton_iterations;
                polish += rec.polish_iterations;
                last_tau = r.tau;
                let line = format!(
                    "[{}/{}] {} gamma={:.4} eps1={:.4} eps2={:.4} tau={:.4e} sigma2={:.4e} iterations={} residual={:.1e}{}",
                    r.step,
                    total,
                    r.stage,
                    r.gamma,
                    r.eps1,
                    r.eps2,
                    r.tau,
                    r.sigma2,
                    r.newton_iterations,
                    r.residual,
                    if !kind.checks_equilibrium() {
                        " (drift: equilibrium not iterated)".to_string()
                    } else if kind == SolverKind::FireNewton {
                        format!(" (of which Newton polish {})", rec.polish_iterations)
                    } else {
                        String::new()
                    }
                );
                let short = format!(
                    "{} Γ={:.4} τ̄={:.3e} iterations={}",
                    r.stage, r.gamma, r.tau, r.newton_iterations
                );
                log.step(&line, &short);
                if !box_warned && (r.lx < length || r.ly < length) {
                    box_warned = true;
                    log.warn(&format!(
                        "mikado run: warning: at step {} ({}) the box is {:.4} x {:.4}, smaller \
                         than the filament length {length} (eps1 = {:.4}, eps2 = {:.4}): \
                         filaments now span the periodic box",
                        r.step, r.stage, r.lx, r.ly, r.eps1, r.eps2
                    ));
                }
                progress.steps_done = sim.steps_done();
                checkpoints.write(&sim, log)?;
                taken += 1;
                if stop_after.is_some_and(|k| taken >= k) {
                    log.note(&format!(
                        "mikado run: stopped after {taken} steps (--stop-after-steps); continue \
                         with --resume {}",
                        out.display()
                    ));
                    return Ok(None);
                }
            }
            Err(failure) => {
                progress.steps_done = sim.steps_done();
                progress.failure = Some(FailureRecord::from(&failure));
                // The step failure is the error to report; a snapshot that cannot be written
                // is noted beside it.
                let results = crate::checkpoint::all_results(prior, &sim);
                if let Err(e) = write_orientation(&sim, &results, snapshots, bins, out, log)
                    .and_then(|_| {
                        crate::vtk::write_vtk(&sim, snapshots, resolved.outputs.vtk, out, log)
                    })
                {
                    log.warn(&format!("mikado run: snapshots not written: {e}"));
                }
                return Err(format!(
                    "{failure}; the {} {} are in {}",
                    sim.steps_done(),
                    steps_word(kind),
                    curve_path.display()
                )
                .into());
            }
        }
    }
    let results = crate::checkpoint::all_results(prior, &sim);
    write_orientation(&sim, &results, snapshots, bins, out, log)?;
    crate::vtk::write_vtk(&sim, snapshots, resolved.outputs.vtk, out, log)?;
    let steps = sim.steps_done();
    progress.steps_done = steps;
    let mean = if steps > 0 {
        iterations as f64 / steps as f64
    } else {
        0.0
    };
    let (affine, measured) = shear_moduli(&sim, &results);
    let beyond = sim
        .fraction_rotated_beyond(1.0)
        .expect("1 rad is a valid threshold");
    if beyond > MESH_WARNING_FRACTION {
        log.warn(&format!(
            "mikado run: warning: {:.1} % of the elements end more than 1 rad off their chord at \
             the last step; the mesh is coarse for this deformation (refine with \
             --max-element-length)",
            100.0 * beyond
        ));
    }
    Ok(Some(Summary {
        seconds: t0.elapsed().as_secs_f64(),
        steps,
        mean_newton_iterations: mean,
        final_tau: finite(last_tau),
        unknowns: sim.n_unknowns(),
        out: out.display().to_string(),
        affine_shear_modulus: affine.and_then(finite),
        small_strain_shear_modulus: measured.and_then(finite),
        max_local_rotation: finite(sim.max_local_rotation()),
        fraction_beyond_1rad: finite(beyond),
        solver: kind.name(),
        equilibrium_checked: kind.checks_equilibrium(),
        polish_iterations: polish,
    }))
}

/// Seconds between two heartbeat lines of one long step.
const HEARTBEAT_SECONDS: f64 = 5.0;

/// Shows life during a long step (FIRE takes thousands of iterations per step): a line on
/// stderr when a step has been iterating for [`HEARTBEAT_SECONDS`] since the step began or
/// since the last such line, with the iteration count, the residual relative to EA and the
/// solver's step length (FIRE: its time step; Newton: the line-search step). Quiet for steps
/// that finish sooner, so a fast Newton run prints only its per-step lines.
struct Heartbeat {
    ea: f64,
    step: Option<(usize, usize)>,
    last: Instant,
    log: Log,
}

impl Heartbeat {
    fn new(ea: f64, log: Log) -> Self {
        Self {
            ea,
            step: None,
            last: Instant::now(),
            log,
        }
    }
}

impl mikado::Observer for Heartbeat {
    fn on_iteration(&mut self, info: &mikado::IterationInfo<'_>) {
        let key = (info.context.stage_index, info.context.step);
        if self.step != Some(key) {
            self.step = Some(key);
            self.last = Instant::now();
            return;
        }
        if self.last.elapsed().as_secs_f64() >= HEARTBEAT_SECONDS {
            self.last = Instant::now();
            self.log.heartbeat(&format!(
                "  ... {} step {} at t = {:.4}: iteration {}, residual {:.2e} EA, step length {:.3e}",
                info.context.stage,
                info.context.step,
                info.context.t,
                info.iteration,
                info.residual_norm / self.ea,
                info.step_length
            ));
        }
    }
}

/// What the completed steps of `kind` are called: *converged* only for a solver that iterates
/// to equilibrium (the incremental scheme's steps are taken and carry their drift).
fn steps_word(kind: SolverKind) -> &'static str {
    if kind.checks_equilibrium() {
        "converged steps"
    } else {
        "steps taken (not iterated to equilibrium; their drift is the residual column)"
    }
}

/// Fraction of elements more than 1 rad off their chord above which `mikado run` warns that the
/// mesh is coarse: on the built-in example at Γ = 0.5 one element per segment has 7.1 % (τ̄ 16 %
/// too high), the 0.1 L mesh 2.2 % (τ̄ within 3 % of a 4× finer mesh).
const MESH_WARNING_FRACTION: f64 = 0.05;

/// The network's affine shear modulus beside the measured one (issue 6), both as Ḡ = G L/EA
/// (σ̄ per unit Γ): the affine modulus of its own straight segments under an infinitesimal shear,
/// all segments carrying load (`Buckling::Linear`: at Γ → 0 nothing has buckled yet,
/// `mikado_post::affine`), and the least-squares slope of τ̄ against Γ through the reference
/// state (0, 0) and the first three converged steps. `None` where either cannot be computed.
fn shear_moduli(sim: &Simulation, results: &mikado::Results) -> (Option<f64>, Option<f64>) {
    use mikado_post::affine::{affine_shear_modulus, small_strain_modulus, Buckling};
    let affine = mikado::post::segment_chains(sim.mesh())
        .ok()
        .and_then(|chains| {
            affine_shear_modulus(sim.mesh(), &chains, sim.filament_length(), Buckling::Linear).ok()
        });
    let (mut x, mut y) = (vec![0.0], vec![0.0]);
    for row in results.rows().take(3) {
        x.push(row.gamma);
        y.push(row.tau);
    }
    let measured = small_strain_modulus(&x, &y, x.len())
        .ok()
        .map(|fit| fit.slope)
        .filter(|g| g.is_finite());
    (affine, measured)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The incremental scheme's steps are never called converged in a failure message.
    #[test]
    fn only_iterating_solvers_report_converged_steps() {
        assert_eq!(steps_word(SolverKind::Newton), "converged steps");
        assert_eq!(steps_word(SolverKind::Fire), "converged steps");
        assert_eq!(steps_word(SolverKind::FireNewton), "converged steps");
        let w = steps_word(SolverKind::Incremental);
        assert!(!w.contains("converged") && w.contains("drift"), "{w}");
    }

    #[test]
    fn snapshot_flag_parses_lists_and_rejects_bad_values() {
        assert_eq!(parse_snapshots("0,0.3").unwrap().0, vec![0.0, 0.3]);
        assert_eq!(parse_snapshots(" 0.1 ").unwrap().0, vec![0.1]);
        assert_eq!(parse_snapshots("").unwrap().0, Vec::<f64>::new());
        assert!(parse_snapshots("0,x").unwrap_err().contains("--snapshots"));
        assert!(parse_snapshots("inf").unwrap_err().contains("not finite"));
        // Through clap, as the command line reads it (a list-valued field once panicked here).
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Wrapper {
            #[command(flatten)]
            args: Args,
        }
        let w = Wrapper::try_parse_from(["mikado", "--snapshots", "0,0.1,0.7"]).unwrap();
        assert_eq!(w.args.snapshots, Some(SnapshotStrains(vec![0.0, 0.1, 0.7])));
        assert!(Wrapper::try_parse_from(["mikado", "--snapshots", "0,x"]).is_err());
    }

    /// The arguments of `mikado run --out OUT` and nothing else.
    fn bare_args(out: &Path) -> Args {
        Args {
            scene: None,
            out: Some(out.to_path_buf()),
            filaments: None,
            density: None,
            box_size: None,
            seed: None,
            merge_distance: None,
            model: None,
            crosslinks: None,
            bending_length: None,
            elements_per_segment: None,
            max_element_length: None,
            gamma_max: None,
            steps: None,
            solver: None,
            liquid: None,
            bulk_modulus: None,
            diameter: None,
            bc: None,
            snapshots: None,
            seeds: None,
            threads: None,
            shard: None,
            quiet: true,
            force: false,
            axial_strain: None,
            mesh_grading: None,
            predictor: None,
            resume: None,
            stop_after_steps: None,
            vtk: false,
            vtk_periodic: None,
        }
    }

    /// A fresh, empty directory under the system's temporary one.
    fn temp_out(tag: &str) -> PathBuf {
        let out = std::env::temp_dir().join(format!("mikado-cli-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        out
    }

    fn read_status(out: &Path) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(STATUS_FILE)).unwrap()).unwrap()
    }

    /// `mikado run --density 13 --box 2.5 --gamma-max 0.1 --steps 2 --snapshots 0,0.1,0.7`
    /// on the built-in example: the snapshots of the reference and of step 2 are written, the
    /// unreached 0.7 is not, and the resolved scene records the flag's list.
    #[test]
    fn run_writes_orientation_files_for_the_snapshot_strains() {
        let out = std::env::temp_dir().join(format!("mikado-cli-run-{}", std::process::id()));
        let args = Args {
            density: Some(13.0),
            box_size: Some([2.5, 2.5]),
            bending_length: Some(1e-2),
            gamma_max: Some(0.1),
            steps: Some(2),
            snapshots: Some(SnapshotStrains(vec![0.0, 0.1, 0.7])),
            ..bare_args(&out)
        };
        run(args).unwrap();
        for step in [0, 2] {
            let csv =
                std::fs::read_to_string(out.join(mikado_post::output::orientation_file_name(step)))
                    .unwrap();
            assert_eq!(
                csv.lines().next(),
                Some("phi_lo,phi_hi,dodf_count,dodf_length,sof,codf")
            );
            // Default outputs.orientation_bins: 18 rows.
            assert_eq!(csv.lines().count(), 19);
            let json: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(out.join(format!("orientation_{step}.json"))).unwrap(),
            )
            .unwrap();
            assert_eq!(json["step"], step);
            assert!(json["total_slack"].as_f64().unwrap() >= 0.0);
        }
        assert!(!out.join("orientation_1.csv").exists());
        assert!(!out.join("orientation.csv").exists());
        let scene = Scene::from_file(&out.join("scene.toml")).unwrap();
        assert_eq!(scene.outputs.snapshot_strains, vec![0.0, 0.1, 0.7]);
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn own_outputs_are_recognised_and_nothing_else() {
        for own in [
            "curve.csv",
            "scene.toml",
            "network.json",
            "status.json",
            "status.json.tmp",
            "orientation_0.csv",
            "orientation_12.json",
            "snapshot_3.vtp",
        ] {
            assert!(is_own_output(own), "{own}");
        }
        for other in [
            "notes.txt",
            "curve.csv.bak",
            "orientation_.csv",
            "orientation_1a.csv",
            "orientation_3.png",
            "snapshot_3.vtk",
            "snapshot_.vtp",
            "my_scene.toml",
            "network.json~",
        ] {
            assert!(!is_own_output(other), "{other}");
        }
    }

    /// A run into a directory holding an older run's files is refused, naming them, and
    /// touches nothing; with `--force` mikado's own files of the old run are gone (a snapshot
    /// the new run does not write, the old curve), unknown files stay, and the marker ends at
    /// "finished" with every step counted.
    #[test]
    fn a_finished_run_replaces_the_old_files_and_marks_itself_finished() {
        let out = temp_out("rerun");
        let stale = "stale,from,an,older,run\n";
        for name in [
            "curve.csv",
            "network.json",
            "orientation_7.csv",
            "orientation_7.json",
        ] {
            std::fs::write(out.join(name), stale).unwrap();
        }
        std::fs::write(out.join(STATUS_FILE), r#"{"status": "finished"}"#).unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        std::fs::create_dir_all(out.join("orientation_9.csv")).unwrap(); // a directory: kept
        let args = || Args {
            density: Some(13.0),
            box_size: Some([2.5, 2.5]),
            bending_length: Some(1e-2),
            gamma_max: Some(0.02),
            steps: Some(2),
            ..bare_args(&out)
        };
        let refused = run(args()).unwrap_err().to_string();
        assert!(
            refused.contains("--force") && refused.contains("curve.csv"),
            "{refused}"
        );
        assert_eq!(
            std::fs::read_to_string(out.join("curve.csv")).unwrap(),
            stale
        );
        run(Args {
            force: true,
            ..args()
        })
        .unwrap();
        assert!(!out.join("orientation_7.csv").exists());
        assert!(!out.join("orientation_7.json").exists());
        assert!(out.join("orientation_9.csv").is_dir());
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "mine"
        );
        let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
        assert_eq!(curve.lines().next(), Some(mikado::CSV_HEADER));
        assert_eq!(curve.lines().count(), 1 + 2, "header and two steps");
        assert!(!std::fs::read_to_string(out.join("network.json"))
            .unwrap()
            .contains("stale"));
        assert!(!out.join(status_temp_name()).exists());
        let status = read_status(&out);
        assert_eq!(status["status"], "finished");
        assert_eq!(status["steps_done"], 2);
        assert_eq!(status["steps_total"], 2);
        assert_eq!(status["command"], "mikado run");
        assert!(status.get("failure").is_none() && status.get("error").is_none());
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// A step that cannot converge (one iteration allowed, no step cuts, Γ = 0.5 in one step)
    /// leaves the marker at "failed" with the step failure's stage, step, reason, iterations
    /// and residual, and a curve.csv with the header only.
    #[test]
    fn a_failed_step_marks_the_run_failed_with_the_failure() {
        let out = temp_out("failed-step");
        let scene_path = out.join("hard.toml");
        std::fs::write(
            &scene_path,
            r#"
[network]
density = 13.0
box = [2.5, 2.5]

[material]
bending_length = 1e-2

[solver]
max_iterations = 1
max_step_cuts = 0
max_continuations = 0

[[stages]]
name = "one-big-step"
steps = 1
gamma = 0.5
"#,
        )
        .unwrap();
        let args = Args {
            scene: Some(scene_path.clone()),
            ..bare_args(&out)
        };
        let err = run(args).unwrap_err().to_string();
        let status = read_status(&out);
        assert_eq!(status["status"], "failed");
        assert_eq!(status["steps_done"], 0);
        assert_eq!(status["steps_total"], 1);
        let f = &status["failure"];
        assert_eq!(f["stage"], "one-big-step");
        assert_eq!(
            (f["stage_index"].as_u64(), f["step"].as_u64()),
            (Some(0), Some(1))
        );
        assert_eq!(f["stage_step"], 1);
        assert!(f["iterations"].as_u64().is_some(), "{f}");
        assert!(!f["reason"].as_str().unwrap().is_empty());
        assert!(f["residual"].is_null() || f["residual"].as_f64().unwrap() > 0.0);
        assert_eq!(status["error"].as_str(), Some(err.as_str()));
        let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
        assert_eq!(curve.lines().collect::<Vec<_>>(), vec![mikado::CSV_HEADER]);
        // The scene file in the output directory is not one of mikado's names: kept.
        assert!(scene_path.exists());
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// A run that fails before its first step (nothing load-bearing at ρ̄ = 0.5) is marked
    /// "failed" with the error and no step failure.
    #[test]
    fn a_set_up_failure_marks_the_run_failed() {
        let out = temp_out("failed-setup");
        let args = Args {
            density: Some(0.5),
            box_size: Some([2.5, 2.5]),
            ..bare_args(&out)
        };
        let err = run(args).unwrap_err().to_string();
        let status = read_status(&out);
        assert_eq!(status["status"], "failed");
        assert_eq!(status["steps_done"], 0);
        assert!(status["steps_total"].is_null());
        assert!(status.get("failure").is_none());
        assert_eq!(status["error"].as_str(), Some(err.as_str()));
        assert!(err.contains("load-bearing"), "{err}");
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// The affine modulus of a network's own segments is an upper (Voigt) bound of its
    /// small-strain shear modulus: the affine field is kinematically admissible, so by minimum
    /// potential energy the equilibrium energy at a given Γ is no larger (up to the bending energy
    /// the affine trial field puts into rigid crosslinks, O(l_b²) relative). Both must be
    /// positive, and the affine one at most the isotropic continuum value ρ̄/8 times the fraction
    /// of length kept by pruning (≤ 1) with 30% room for the finite-N spread of the orientations.
    #[test]
    fn shear_moduli_are_side_by_side_and_ordered() {
        let mut scene = Scene::builtin_example();
        scene
            .apply(&Overrides {
                box_size: Some([2.5, 2.5]),
                gamma_max: Some(0.03),
                steps: Some(3),
                ..Overrides::default()
            })
            .unwrap();
        let config = scene.config().unwrap();
        let network = scene
            .network
            .source(Path::new("."))
            .unwrap()
            .load()
            .unwrap();
        let mut sim = Simulation::builder(network).config(config).build().unwrap();
        while !sim.is_finished() {
            sim.step().unwrap();
        }
        let (affine, measured) = shear_moduli(&sim, sim.results());
        let (affine, measured) = (affine.unwrap(), measured.unwrap());
        assert!(
            affine > 0.0 && affine <= 1.3 * 13.0 / 8.0,
            "affine {affine}"
        );
        assert!(
            measured > 0.0 && measured < affine,
            "measured {measured}, affine {affine}"
        );
    }
}
