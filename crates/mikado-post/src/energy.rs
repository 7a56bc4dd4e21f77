//! Energy split per element and per step, and the non-affinity of a state.
//!
//! # Energies
//! The caller (the facade, from the beam kernel) gives each element's stretching and bending
//! energy; [`EnergySplit`] sums them per step, per segment, and reports the bending fraction.
//!
//! # Non-affinity
//! The affine displacement field is `u_aff(X) = (F − I) X`. Because
//! `(F − I)(shift[0] lx0, shift[1] ly0) = shift[0] (U1, 0) + shift[1] (U12, U2)`, the deviation
//! `δ_i = u_i − (F − I) X_i` of the box nodes is a periodic field: every current chord is
//! `F d0 + δ_b − δ_a`, whatever image an element crosses. A uniform δ is a rigid translation and
//! is removed (δ̄, the mean over the selected nodes). The measure is
//!
//! ```text
//! NA = (1/N) Σ_i |δ_i − δ̄|² / (ε L)²,        ε = |F − I|  (Frobenius norm)
//! ```
//!
//! the mean squared non-affine displacement in units of the affine displacement scale over one
//! filament length `L` (for simple shear ε = Γ, so the scale is (Γ L)², as in Head, Levine and
//! MacKintosh, PRE 68 061907). It is 0 for an affine state and not defined at `F = I`
//! (`normalized` is then `None`; the raw mean square is always given).

use crate::error::{all_finite, positive, PostError};
use crate::principal::apply;
use crate::state::{DeformedState, SegmentChains};
use mikado_core::SegmentId;
use mikado_network::NodeKind;
use serde::{Deserialize, Serialize};

/// Stretching and bending energies of a state, per element and summed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergySplit {
    /// Stretching energy of each element (indexed by `ElementId`).
    pub stretch: Vec<f64>,
    /// Bending energy of each element.
    pub bend: Vec<f64>,
    /// Σ stretching energy.
    pub total_stretch: f64,
    /// Σ bending energy.
    pub total_bend: f64,
}

impl EnergySplit {
    /// Validates (equal lengths, finite, ≥ 0) and sums per-element energies.
    pub fn new(stretch: Vec<f64>, bend: Vec<f64>) -> Result<Self, PostError> {
        if stretch.len() != bend.len() {
            return Err(PostError::LengthMismatch {
                field: "bend",
                expected: stretch.len(),
                actual: bend.len(),
            });
        }
        for (field, v) in [("stretch", &stretch), ("bend", &bend)] {
            all_finite(field, v)?;
            if let Some(i) = v.iter().position(|&x| x < 0.0) {
                return Err(PostError::InvalidValue {
                    field,
                    value: v[i],
                    allowed: "element energies must be ≥ 0",
                });
            }
        }
        let total_stretch = stretch.iter().sum();
        let total_bend = bend.iter().sum();
        Ok(EnergySplit {
            stretch,
            bend,
            total_stretch,
            total_bend,
        })
    }

    /// Total energy.
    pub fn total(&self) -> f64 {
        self.total_stretch + self.total_bend
    }

    /// Fraction of the energy stored in bending, `None` if the total is zero.
    pub fn bend_fraction(&self) -> Option<f64> {
        let t = self.total();
        (t > 0.0).then(|| self.total_bend / t)
    }

    /// Fraction of the energy stored in stretching, `None` if the total is zero.
    pub fn stretch_fraction(&self) -> Option<f64> {
        let t = self.total();
        (t > 0.0).then(|| self.total_stretch / t)
    }

    /// `(segment, stretch, bend)` summed over the elements of each segment of `chains`.
    pub fn per_segment(
        &self,
        chains: &SegmentChains,
    ) -> Result<Vec<(SegmentId, f64, f64)>, PostError> {
        chains
            .chains
            .iter()
            .map(|c| {
                let mut s = 0.0;
                let mut b = 0.0;
                for &(e, _) in &c.elements {
                    let i = e.index();
                    if i >= self.stretch.len() {
                        return Err(PostError::LengthMismatch {
                            field: "stretch (fewer entries than the mesh has elements)",
                            expected: i + 1,
                            actual: self.stretch.len(),
                        });
                    }
                    s += self.stretch[i];
                    b += self.bend[i];
                }
                Ok((c.segment, s, b))
            })
            .collect()
    }
}

/// Which nodes the non-affinity averages over.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum NodeSelection {
    /// Every node of the mesh.
    #[default]
    All,
    /// Crosslink nodes only.
    Crosslinks,
}

/// The non-affinity of a state (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NonAffinity {
    /// Mean squared deviation `(1/N) Σ |δ_i − δ̄|²` (length²).
    pub mean_square: f64,
    /// `mean_square / (ε L)²`, `None` at `F = I`.
    pub normalized: Option<f64>,
    /// The strain scale ε = |F − I| (Frobenius).
    pub strain_scale: f64,
    /// Number of nodes averaged.
    pub nodes: usize,
}

/// The non-affinity of `state` over the selected nodes, normalised with the filament length `L`
/// (module docs).
pub fn non_affinity(
    state: &DeformedState<'_>,
    filament_length: f64,
    selection: NodeSelection,
) -> Result<NonAffinity, PostError> {
    state.validate()?;
    let l = positive("filament_length", filament_length)?;
    let f = state.deformation_gradient()?;
    let mut devs = Vec::new();
    for (i, n) in state.mesh.nodes.iter().enumerate() {
        if selection == NodeSelection::Crosslinks && !matches!(n.kind, NodeKind::Crosslink(_)) {
            continue;
        }
        let fx = apply(&f, n.position);
        let u = state.node_displacements[i];
        devs.push([
            u[0] - (fx[0] - n.position[0]),
            u[1] - (fx[1] - n.position[1]),
        ]);
    }
    if devs.is_empty() {
        return Err(PostError::Empty {
            what: "the set of selected nodes",
        });
    }
    let n = devs.len() as f64;
    let mean = [
        devs.iter().map(|d| d[0]).sum::<f64>() / n,
        devs.iter().map(|d| d[1]).sum::<f64>() / n,
    ];
    let mean_square = devs
        .iter()
        .map(|d| (d[0] - mean[0]).powi(2) + (d[1] - mean[1]).powi(2))
        .sum::<f64>()
        / n;
    let strain_scale =
        ((f[0][0] - 1.0).powi(2) + f[0][1].powi(2) + f[1][0].powi(2) + (f[1][1] - 1.0).powi(2))
            .sqrt();
    let normalized = (strain_scale > 0.0).then(|| mean_square / (strain_scale * l).powi(2));
    Ok(NonAffinity {
        mean_square,
        normalized,
        strain_scale,
        nodes: devs.len(),
    })
}
