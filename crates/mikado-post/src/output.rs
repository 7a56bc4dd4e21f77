//! Output files: `orientation_<step>.csv` and the JSON summary of a snapshot.
//!
//! # `orientation_<step>.csv`
//! One row per orientation bin, columns exactly `phi_lo,phi_hi,dodf_count,dodf_length,sof,codf`:
//! the bin edges (radians, [0, π)), the count- and length-weighted DODF (per radian, area 1),
//! the SOF (sum of section slack in the bin, not normalised) and the exact bin average of the
//! affine CODF under the snapshot's macroscopic `F` (per radian, area 1).

use crate::affine::{affine_stress_continuum, affine_stress_discrete, Buckling, StressTensor};
use crate::energy::{non_affinity, NodeSelection};
use crate::error::PostError;
use crate::orientation::{codf_bins, dodf, AngleBins, ElementSelection};
use crate::principal::{principal, Principal};
use crate::slack::{sections, sof, SectionMeasure};
use crate::state::{DeformedState, SegmentChains};
use serde::{Deserialize, Serialize};
use std::io::Write;

/// The CSV header of `orientation_<step>.csv`.
pub const ORIENTATION_COLUMNS: &str = "phi_lo,phi_hi,dodf_count,dodf_length,sof,codf";

/// The file name `orientation_<step>.csv`.
pub fn orientation_file_name(step: usize) -> String {
    format!("orientation_{step}.csv")
}

/// One row of `orientation_<step>.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrientationRow {
    /// Lower bin edge (radians).
    pub phi_lo: f64,
    /// Upper bin edge (radians).
    pub phi_hi: f64,
    /// Count-weighted DODF (per radian).
    pub dodf_count: f64,
    /// Length-weighted DODF (per radian).
    pub dodf_length: f64,
    /// SOF: the sum of section slack in the bin.
    pub sof: f64,
    /// Bin average of the affine CODF (per radian).
    pub codf: f64,
}

/// Options of a snapshot analysis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotOptions {
    /// Number of orientation bins over [0, π).
    pub bins: usize,
    /// Filament length `L` (scales σ̄ and the non-affinity).
    pub filament_length: f64,
    /// Which elements the DODF counts.
    pub elements: ElementSelection,
    /// Which nodes the non-affinity averages over.
    pub nodes: NodeSelection,
    /// Buckling model of the affine stress.
    pub buckling: Buckling,
}

impl Default for SnapshotOptions {
    /// 36 bins (5° each), `L = 1`, all elements, all nodes, tension-only affine model.
    fn default() -> Self {
        SnapshotOptions {
            bins: 36,
            filament_length: 1.0,
            elements: ElementSelection::All,
            nodes: NodeSelection::All,
            buckling: Buckling::TensionOnly,
        }
    }
}

/// The JSON summary of one snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Macro DOFs `[U1, U2, U12]`.
    pub macro_q: [f64; 3],
    /// Number of orientation bins used.
    pub bins: usize,
    /// Total slack `S̄ = Σ S Δφ` (eq. 6.6, depends on the bin width).
    pub total_slack: f64,
    /// Bin-free `Σ s` over the sections.
    pub slack_sum: f64,
    /// Mean slack per section.
    pub mean_slack: f64,
    /// Number of sections.
    pub sections: usize,
    /// Principal stretches and directions of the macroscopic `F`.
    pub principal: Principal,
    /// Affine stress σ̄ of the network's own segments under `F`.
    pub affine_stress: StressTensor,
    /// Continuum affine stress σ̄ at the segments' density `ρ̄_seg`.
    pub affine_stress_continuum: StressTensor,
    /// The segments' density `ρ̄_seg = L Σ l0 / A0`.
    pub segment_density: f64,
    /// Non-affinity: mean squared deviation from the affine field over `(εL)²`; `None` at F = I.
    pub non_affinity: Option<f64>,
    /// The raw mean squared deviation from the affine field (length²).
    pub non_affinity_mean_square: f64,
}

/// The orientation table and summary of one snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// One row per bin.
    pub rows: Vec<OrientationRow>,
    /// The summary.
    pub summary: Summary,
}

/// Analyses one snapshot: DODF, SOF, CODF, principal directions, affine stress, non-affinity.
pub fn snapshot(
    state: &DeformedState<'_>,
    chains: &SegmentChains,
    options: &SnapshotOptions,
) -> Result<Snapshot, PostError> {
    state.validate()?;
    let bins = AngleBins::new(options.bins)?;
    let f = state.deformation_gradient()?;
    let d = dodf(state, bins, options.elements)?;
    let secs = sections(state, chains)?;
    let s = sof(&secs, bins, SectionMeasure::Slack)?;
    let c = codf_bins(&f, bins)?;
    let rows = (0..bins.len())
        .map(|k| {
            let (phi_lo, phi_hi) = bins.edges(k);
            OrientationRow {
                phi_lo,
                phi_hi,
                dodf_count: d.count[k],
                dodf_length: d.length[k],
                sof: s.values[k],
                codf: c[k],
            }
        })
        .collect();
    let rho = crate::affine::segment_density(state.mesh, chains, options.filament_length)?;
    let na = non_affinity(state, options.filament_length, options.nodes)?;
    let summary = Summary {
        macro_q: state.macro_q,
        bins: bins.len(),
        total_slack: s.total(),
        slack_sum: s.slack_sum(),
        mean_slack: s.mean(),
        sections: s.sections,
        principal: principal(&f)?,
        affine_stress: affine_stress_discrete(
            state.mesh,
            chains,
            &f,
            options.filament_length,
            options.buckling,
        )?,
        affine_stress_continuum: affine_stress_continuum(&f, rho, options.buckling)?.stress,
        segment_density: rho,
        non_affinity: na.normalized,
        non_affinity_mean_square: na.mean_square,
    };
    Ok(Snapshot { rows, summary })
}

/// Writes the rows as `orientation_<step>.csv` content (header [`ORIENTATION_COLUMNS`], floats
/// in Rust's shortest round-trip form).
pub fn write_orientation_csv<W: Write>(mut w: W, rows: &[OrientationRow]) -> std::io::Result<()> {
    writeln!(w, "{ORIENTATION_COLUMNS}")?;
    for r in rows {
        writeln!(
            w,
            "{},{},{},{},{},{}",
            r.phi_lo, r.phi_hi, r.dodf_count, r.dodf_length, r.sof, r.codf
        )?;
    }
    Ok(())
}
