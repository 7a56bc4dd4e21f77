//! Summary statistics of a network, as printed by `mikado generate --stats`.

use crate::topology::components;
use crate::Network;
use serde::{Deserialize, Serialize};

/// Whether the network percolates through the periodic box in each direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Spanning {
    /// Some cluster has a cycle with a non-zero net image shift along e1.
    pub x: bool,
    /// Some cluster has a cycle with a non-zero net image shift along e2.
    pub y: bool,
}

/// Statistics of a network before pruning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkStats {
    /// Number of filaments `N`.
    pub filaments: usize,
    /// Number of crosslinks.
    pub crosslinks: usize,
    /// Number of segments (sections between consecutive crosslinks).
    pub segments: usize,
    /// Dangling length (before the first and after the last crosslink of each filament) over
    /// the total filament length.
    pub dangling_length_fraction: f64,
    /// `2 · crosslinks / filaments`.
    pub crossings_per_filament: f64,
    /// `2 / (N π lx ly) · ((Σ L_i)² − Σ L_i²)`, which is `2 (N − 1) L² / (π lx ly)` for equal
    /// lengths: the expectation for straight filaments placed uniformly at random.
    pub expected_crossings_per_filament: f64,
    /// Percolation of the crosslink graph (segments as edges), per direction.
    pub spanning: Spanning,
    /// Realised density `Σ L_i² / (lx ly)` (= `N L² / (lx ly)`).
    pub density: f64,
    /// Total filament length.
    pub total_length: f64,
    /// Box `[lx, ly]`.
    pub box_size: [f64; 2],
}

pub(crate) fn stats(net: &Network) -> NetworkStats {
    let n = net.filaments.len();
    let [lx, ly] = net.box_size;
    let area = lx * ly;
    let total: f64 = net.filaments.iter().fold(0.0, |a, f| a + f.length);
    let sum_sq: f64 = net
        .filaments
        .iter()
        .fold(0.0, |a, f| a + f.length * f.length);
    let in_segments: f64 = net.segments.iter().fold(0.0, |a, s| a + s.length);
    let nc = net.crosslinks.len();
    let edges: Vec<(usize, usize)> = net
        .segments
        .iter()
        .map(|s| (s.crosslinks[0].index(), s.crosslinks[1].index()))
        .collect();
    let shifts: Vec<[i32; 2]> = net.segments.iter().map(|s| s.shift).collect();
    let alive = vec![true; edges.len()];
    let comps = components(nc, &edges, &shifts, &alive);
    let spanning = Spanning {
        x: comps.iter().any(|c| c.wraps[0]),
        y: comps.iter().any(|c| c.wraps[1]),
    };
    let nf = n.max(1) as f64;
    NetworkStats {
        filaments: n,
        crosslinks: nc,
        segments: net.segments.len(),
        dangling_length_fraction: if total > 0.0 {
            ((total - in_segments) / total).max(0.0)
        } else {
            0.0
        },
        crossings_per_filament: 2.0 * nc as f64 / nf,
        expected_crossings_per_filament: 2.0 / (nf * std::f64::consts::PI * area)
            * (total * total - sum_sq),
        spanning,
        density: sum_sq / area,
        total_length: total,
        box_size: net.box_size,
    }
}
