//! Post-processing of a simulation's states (thesis ch. 5–6) through `mikado-post`: the
//! snapshots that `mikado run` writes for the scene's `outputs.snapshot_strains`.
//!
//! `mikado-post` reads a [`DeformedState`](mikado_post::DeformedState) (mesh, node
//! displacements, rotations per `RotationId`, macro DOFs `[U1, U2, U12]`). This module fills it
//! from a [`Simulation`] and a state vector `x` (the current unknowns, a [`StepRecord`](crate::StepRecord)'s
//! `state.x`, or the reference `x = 0`) through the public accessors of the
//! [`NetworkProblem`](mikado_rve::NetworkProblem):
//!
//! * node displacements: [`NetworkProblem::node_displacement`](mikado_rve::NetworkProblem::node_displacement)
//!   (0 on fixed DOFs, the pinned node included; `[U12, U2]` on the unit cell's top plate);
//! * rotations: [`NetworkProblem::rotation`](mikado_rve::NetworkProblem::rotation) for every
//!   `RotationId` of the mesh (0 when fixed);
//! * macro DOFs: [`NetworkProblem::macro_values`](mikado_rve::NetworkProblem::macro_values). In
//!   the periodic RVE these are `U1, U2, U12` (eq. 4.1–4.3, the dependent one of an
//!   incompressible liquid included). In the unit cell `U1 = 0`, `U12 = Γ ly0` is the top
//!   plate's displacement and `U2` is 0 (or the plate's vertical displacement if a stage
//!   prescribes `eps2`); the unit cell's mesh has `shift[1] = 0`, so the chord formula of
//!   `mikado-post` holds, and its `F = [[1, U12/ly0], [0, 1 + U2/ly0]]` is the plate's
//!   macroscopic deformation.
//!
//! A snapshot ([`Snapshotter::snapshot`], [`snapshot`]) is `mikado-post`'s
//! [`output::snapshot`](mikado_post::output::snapshot): the count- and length-weighted DODF
//! (eq. 6.1–6.3, area 1 over [0, π)), the SOF and total slack (eq. 6.4–6.6), the bin-averaged
//! affine CODF of the macroscopic `F` (eq. 5.6), the principal stretches and directions
//! (eq. 6.7–6.14), the affine stress σ̄ of the network's own segments and of the continuum
//! (eq. 5.6–5.7) and the non-affinity, with lengths in units of the simulation's filament
//! length `L`.
//!
//! # Which step a snapshot strain names
//! [`pick_snapshots`]: the candidates are the reference state (step 0, `x = 0`, Γ = 0) and every
//! converged step of the [`Results`]. For each requested Γ the candidate with the nearest
//! `row.gamma` is taken, the *last* one on ties, so Γ = 0 names the end of a pre-strain stage
//! (its steps all have Γ = 0) or, with no pre-strain, the reference. A requested value farther
//! from every candidate than `max(1e-9, ½ max |ΔΓ|)` (half the largest Γ increment between
//! successive candidates) was not reached, e.g. after a failed step, and is skipped, not
//! replaced by the last step. Several values that name the same step give one snapshot.
//!
//! # Files
//! [`write_snapshot`] writes, for overall step `n` (0 for the reference),
//! `orientation_<n>.csv` (header exactly `phi_lo,phi_hi,dodf_count,dodf_length,sof,codf`, one
//! row per bin, see [`mikado_post::output`]) and `orientation_<n>.json`, one
//! [`SnapshotReport`] object: `requested_gamma`, `step`, `stage`, `gamma` and the fields of
//! [`Summary`] (`macro_q`, `bins`, `total_slack`, `slack_sum`, `mean_slack`, `sections`,
//! `principal`, `affine_stress`, `affine_stress_continuum`, `segment_density`, `non_affinity`,
//! `non_affinity_mean_square`).

use crate::simulation::{Results, Simulation, StateError};
use mikado_core::{NodeId, RotationId};
pub use mikado_post::output::{
    orientation_file_name, write_orientation_csv, OrientationRow, Snapshot, SnapshotOptions,
    Summary, ORIENTATION_COLUMNS,
};
pub use mikado_post::{OwnedState, SegmentChains};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Error of a snapshot.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SnapshotError {
    /// The state vector does not fit the simulation.
    #[error("snapshot state: {0}")]
    State(#[from] StateError),
    /// `mikado-post` rejected the state or the options (e.g. the bin count).
    #[error("post-processing: {0}")]
    Post(#[from] mikado_post::PostError),
    /// A requested record is not in the results, or a file could not be written.
    #[error("snapshot: {0}")]
    Output(#[from] OutputError),
}

/// Why the files of a snapshot (orientation or VTK) could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// A snapshot requested a record that is not in the results.
    #[error("record {index} is not in the results ({len} records)")]
    NoRecord {
        /// The record index.
        index: usize,
        /// Records available.
        len: usize,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl OutputError {
    /// The file `path` could not be written, because of `e`.
    pub(crate) fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        OutputError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// The state of a snapshot: record `record` of `results`, or `reference` for `None`.
pub(crate) fn record_state<'a>(
    results: &'a Results,
    record: Option<usize>,
    reference: &'a [f64],
) -> Result<&'a [f64], OutputError> {
    match record {
        None => Ok(reference),
        Some(index) => results
            .steps
            .get(index)
            .map(|r| r.state.x.as_slice())
            .ok_or(OutputError::NoRecord {
                index,
                len: results.steps.len(),
            }),
    }
}

impl Simulation {
    /// The current (last converged) state as `mikado-post`'s owned state (see the
    /// [module docs](crate::post) for how each field is filled).
    pub fn deformed_state(&self) -> OwnedState {
        self.current_owned_state().clone()
    }

    /// The state `x` (e.g. a [`StepRecord`](crate::StepRecord)'s `state.x`, or
    /// `problem().zero_state()` for the reference) as `mikado-post`'s owned state. Errors if `x`
    /// has the wrong length or a non-finite entry.
    pub fn deformed_state_at(&self, x: &[f64]) -> Result<OwnedState, StateError> {
        check_x(self, x)?;
        Ok(owned_state(self.problem(), x)?)
    }
}

/// Checks that `x` fits `sim`: its number of unknowns, every entry finite.
pub(crate) fn check_x(sim: &Simulation, x: &[f64]) -> Result<(), StateError> {
    let n = sim.n_unknowns();
    if x.len() != n {
        return Err(StateError::Length {
            got: x.len(),
            expected: n,
        });
    }
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(StateError::NonFinite { index, value });
    }
    Ok(())
}

/// The state `x` of `p` as `mikado-post`'s owned state. Errors: `x` of the wrong length
/// ([`RveError::StateLength`](mikado_rve::RveError::StateLength)).
pub(crate) fn owned_state(
    p: &mikado_rve::NetworkProblem,
    x: &[f64],
) -> Result<OwnedState, mikado_rve::RveError> {
    let macro_q = p.macro_values(x)?;
    let map = p.dof_map();
    let n_nodes = map.n_nodes();
    let node_displacements = (0..n_nodes)
        .map(NodeId::new)
        .map(|node| {
            p.node_displacement(x, node)
                .ok_or(mikado_rve::RveError::NodeOutOfRange { node, n_nodes })
        })
        .collect::<Result<_, _>>()?;
    let rotations = (0..map.n_rotations())
        .map(|r| p.rotation(x, RotationId::new(r)))
        .collect::<Result<_, _>>()?;
    Ok(OwnedState {
        node_displacements,
        rotations,
        macro_q,
    })
}

/// The snapshot options for `sim`: `bins` orientation bins, the simulation's filament length,
/// all elements in the DODF, all nodes in the non-affinity, the tension-only affine model
/// (`mikado-post`'s defaults otherwise).
pub fn snapshot_options(sim: &Simulation, bins: usize) -> SnapshotOptions {
    SnapshotOptions {
        bins,
        filament_length: sim.filament_length(),
        ..SnapshotOptions::default()
    }
}

/// Takes snapshots of one simulation: the segment chains are built once per mesh.
#[derive(Clone, Debug)]
pub struct Snapshotter {
    chains: SegmentChains,
    options: SnapshotOptions,
}

impl Snapshotter {
    /// A snapshotter for `sim` with `bins` orientation bins (1 to 100 000; checked here).
    pub fn new(sim: &Simulation, bins: usize) -> Result<Self, SnapshotError> {
        mikado_post::orientation::AngleBins::new(bins)?;
        Ok(Snapshotter {
            chains: segment_chains(sim.mesh())?,
            options: snapshot_options(sim, bins),
        })
    }

    /// The options used.
    pub fn options(&self) -> &SnapshotOptions {
        &self.options
    }

    /// The segment chains of the mesh ([`segment_chains`]).
    pub fn chains(&self) -> &SegmentChains {
        &self.chains
    }

    /// The snapshot (orientation rows and summary) of state `x` of `sim` (the simulation this
    /// snapshotter was made for).
    pub fn snapshot(&self, sim: &Simulation, x: &[f64]) -> Result<Snapshot, SnapshotError> {
        let state = sim.deformed_state_at(x)?;
        let view = state.view(sim.mesh())?;
        Ok(mikado_post::output::snapshot(
            &view,
            &self.chains,
            &self.options,
        )?)
    }
}

/// The segment chains of `mesh` ([`SegmentChains::new`]), with the sections that the unit cell's
/// plates cut taken apart.
///
/// In the unit cell (§3.1) a filament crossing the top/bottom boundary is cut by the plates: its
/// inter-crosslink section keeps one `SegmentId` but becomes two pieces, crosslink → top plate
/// and bottom plate → crosslink, that share no node, which `SegmentChains::new` rejects as a
/// broken segment. Here each connected piece of such a section becomes its own chain (labelled
/// with a fresh `SegmentId` above the mesh's largest); the plate is its anchor as a crosslink is
/// a section's. Meshes without cut sections (the periodic RVE) get `SegmentChains::new`'s
/// chains unchanged.
pub fn segment_chains(mesh: &mikado_network::Mesh) -> Result<SegmentChains, SnapshotError> {
    match SegmentChains::new(mesh) {
        Ok(c) => Ok(c),
        Err(mikado_post::PostError::BrokenSegment { .. }) => {
            Ok(SegmentChains::new(&split_segments(mesh))?)
        }
        Err(e) => Err(e.into()),
    }
}

/// A copy of `mesh` in which every segment whose elements form several node-connected pieces
/// has each piece after the first relabelled with a fresh segment id.
fn split_segments(mesh: &mikado_network::Mesh) -> mikado_network::Mesh {
    use mikado_core::SegmentId;
    use std::collections::BTreeMap;
    let mut out = mesh.clone();
    let mut groups: BTreeMap<SegmentId, Vec<usize>> = BTreeMap::new();
    for (i, el) in mesh.elements.iter().enumerate() {
        if let Some(sg) = el.segment {
            groups.entry(sg).or_default().push(i);
        }
    }
    let mut next = groups.keys().map(|k| k.index() + 1).max().unwrap_or(0);
    for elems in groups.values() {
        // Connected components of the group's elements through shared nodes.
        let mut comp: Vec<Option<usize>> = vec![None; elems.len()];
        let mut n_comp = 0;
        for start in 0..elems.len() {
            if comp[start].is_some() {
                continue;
            }
            comp[start] = Some(n_comp);
            let mut stack = vec![start];
            while let Some(a) = stack.pop() {
                let na = mesh.elements[elems[a]].nodes;
                for b in 0..elems.len() {
                    if comp[b].is_none()
                        && mesh.elements[elems[b]].nodes.iter().any(|n| na.contains(n))
                    {
                        comp[b] = Some(n_comp);
                        stack.push(b);
                    }
                }
            }
            n_comp += 1;
        }
        for c in 1..n_comp {
            let id = SegmentId::new(next);
            next += 1;
            for (k, &e) in elems.iter().enumerate() {
                if comp[k] == Some(c) {
                    out.elements[e].segment = Some(id);
                }
            }
        }
    }
    out
}

/// The snapshot of state `x` of `sim` with `bins` orientation bins (builds the segment chains;
/// use a [`Snapshotter`] for several states).
pub fn snapshot(sim: &Simulation, x: &[f64], bins: usize) -> Result<Snapshot, SnapshotError> {
    Snapshotter::new(sim, bins)?.snapshot(sim, x)
}

/// A step chosen for one or more snapshot strains (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotPick {
    /// The requested Γ values that name this step, in request order.
    pub requested_gamma: Vec<f64>,
    /// Overall step number, 0 for the reference state.
    pub step: usize,
    /// Index into [`Results::steps`], `None` for the reference state.
    pub record: Option<usize>,
    /// The step's Γ = U12/ly.
    pub gamma: f64,
    /// The step's stage name, `"reference"` for the reference state.
    pub stage: String,
}

/// The steps of `results` that the snapshot strains `gammas` name, in step order, and the
/// requested values that were not reached (see the [module docs](self)). Non-finite requests
/// are skipped.
pub fn pick_snapshots(results: &Results, gammas: &[f64]) -> (Vec<SnapshotPick>, Vec<f64>) {
    // Candidates: (record index, Γ); the reference first.
    let cands: Vec<(Option<usize>, f64)> = std::iter::once((None, 0.0))
        .chain(
            results
                .steps
                .iter()
                .enumerate()
                .map(|(i, r)| (Some(i), r.row.gamma)),
        )
        .collect();
    let max_inc = cands
        .windows(2)
        .map(|w| (w[1].1 - w[0].1).abs())
        .fold(0.0, f64::max);
    let tol = (0.5 * max_inc).max(1e-9);
    let mut picks: Vec<SnapshotPick> = Vec::new();
    let mut skipped = Vec::new();
    for &g in gammas {
        let mut best: Option<(usize, f64)> = None;
        for (k, &(_, gk)) in cands.iter().enumerate() {
            let d = (gk - g).abs();
            if d.is_finite() && best.is_none_or(|(_, bd)| d <= bd) {
                best = Some((k, d));
            }
        }
        match best {
            Some((k, d)) if d <= tol => {
                let (record, gamma) = cands[k];
                let (step, stage) = match record {
                    None => (0, "reference".to_string()),
                    Some(i) => (
                        results.steps[i].row.step,
                        results.steps[i].row.stage.clone(),
                    ),
                };
                if let Some(p) = picks.iter_mut().find(|p| p.step == step) {
                    p.requested_gamma.push(g);
                } else {
                    picks.push(SnapshotPick {
                        requested_gamma: vec![g],
                        step,
                        record,
                        gamma,
                        stage,
                    });
                }
            }
            _ => skipped.push(g),
        }
    }
    picks.sort_by_key(|p| p.step);
    (picks, skipped)
}

/// The JSON summary of one snapshot, `orientation_<step>.json`: where the snapshot was taken and
/// `mikado-post`'s [`Summary`] (its fields flattened into the same object).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotReport {
    /// The requested Γ values that named this step.
    pub requested_gamma: Vec<f64>,
    /// Overall step, 0 for the reference state.
    pub step: usize,
    /// Stage name, `"reference"` for the reference state.
    pub stage: String,
    /// Γ = U12/ly of the step.
    pub gamma: f64,
    /// The summary: total slack, principal stretches and directions, affine stress,
    /// non-affinity, …
    #[serde(flatten)]
    pub summary: Summary,
}

/// The JSON file name `orientation_<step>.json` beside [`orientation_file_name`].
pub fn summary_file_name(step: usize) -> String {
    format!("orientation_{step}.json")
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> SnapshotError {
    OutputError::io(path, e).into()
}

/// Writes `dir/orientation_<step>.csv` (the rows) and `dir/orientation_<step>.json` (the report,
/// pretty-printed) and returns the two paths.
pub fn write_snapshot(
    dir: &Path,
    rows: &[OrientationRow],
    report: &SnapshotReport,
) -> Result<[PathBuf; 2], SnapshotError> {
    let csv = dir.join(orientation_file_name(report.step));
    let mut buf = Vec::new();
    write_orientation_csv(&mut buf, rows).map_err(|e| io_err(&csv, e))?;
    std::fs::write(&csv, buf).map_err(|e| io_err(&csv, e))?;
    let json = dir.join(summary_file_name(report.step));
    let mut text = serde_json::to_string_pretty(report).map_err(|e| io_err(&json, e))?;
    text.push('\n');
    std::fs::write(&json, text).map_err(|e| io_err(&json, e))?;
    Ok([csv, json])
}

/// What [`write_snapshots`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WrittenSnapshots {
    /// The steps written, with their reports.
    pub reports: Vec<SnapshotReport>,
    /// Every file written (CSV and JSON of each step).
    pub files: Vec<PathBuf>,
    /// Requested Γ values not reached by the results (not written).
    pub skipped: Vec<f64>,
}

/// Picks the steps of `sim`'s results that `gammas` name ([`pick_snapshots`]) and writes their
/// snapshots with `bins` orientation bins into `dir` ([`write_snapshot`]). Call it after a run,
/// or after a failed step: it uses only the converged records (and the reference).
pub fn write_snapshots(
    sim: &Simulation,
    gammas: &[f64],
    bins: usize,
    dir: &Path,
) -> Result<WrittenSnapshots, SnapshotError> {
    write_snapshots_of(sim, sim.results(), gammas, bins, dir)
}

/// [`write_snapshots`] with the converged records taken from `results` instead of `sim`'s own:
/// for a simulation restored from a checkpoint (`mikado run --resume`), whose own results hold
/// only the steps since, `results` is the saved records followed by those. The records that a
/// snapshot picks must keep their states; the others may be curve rows only.
pub fn write_snapshots_of(
    sim: &Simulation,
    results: &Results,
    gammas: &[f64],
    bins: usize,
    dir: &Path,
) -> Result<WrittenSnapshots, SnapshotError> {
    let (picks, skipped) = pick_snapshots(results, gammas);
    let mut out = WrittenSnapshots {
        skipped,
        ..WrittenSnapshots::default()
    };
    if picks.is_empty() {
        return Ok(out);
    }
    let shooter = Snapshotter::new(sim, bins)?;
    let reference = sim.problem().zero_state();
    for p in picks {
        let x = record_state(results, p.record, &reference)?;
        let snap = shooter.snapshot(sim, x)?;
        let report = SnapshotReport {
            requested_gamma: p.requested_gamma,
            step: p.step,
            stage: p.stage,
            gamma: p.gamma,
            summary: snap.summary,
        };
        out.files.extend(write_snapshot(dir, &snap.rows, &report)?);
        out.reports.push(report);
    }
    Ok(out)
}
