//! Options of the generator, the crossing search and the mesher.

use crate::error::{positive, NetworkError};
use crate::mesh::{BoundaryModel, CrosslinkKind};
use serde::{Deserialize, Serialize};

/// Largest number of filaments the generator accepts (memory guard).
pub const MAX_FILAMENTS: usize = 20_000_000;

/// Largest expected number of crossings the generator accepts (memory guard): `N (N − 1) L² /
/// (π lx ly)`, Buffon's count for `N` curves of length `L` (straight or undulated) in the box,
/// about `N ρ̄ / π`. The network and its one-element-per-segment mesh take about 0.5 kB per
/// crossing (1.2e7 crossings, ρ̄ = 38 in a 162 L box, took 5.5 GB and 39 s with `mikado
/// generate`), so 1e8 crossings is about 50 GB: a density or a count above it could only end in
/// an allocation failure, and is refused before anything is allocated.
pub const MAX_EXPECTED_CROSSINGS: f64 = 1e8;

/// Buffon's expected crossing count of `n` curves of length `l` in a periodic box of area
/// `area`: each pair crosses `2 l² / (π area)` times on average.
fn expected_crossings(n: usize, l: f64, area: f64) -> f64 {
    let n = n as f64;
    n * (n - 1.0) * l * l / (std::f64::consts::PI * area)
}

/// How many filaments to place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FilamentCount {
    /// Exactly this many filaments (≥ 1).
    Number(usize),
    /// The density `ρ̄ = N L² / (lx ly)` (dimensionless, > 0). `N` is
    /// `round(ρ̄ lx ly / L²)`, rounding half away from zero ([`f64::round`]); the realised density
    /// is reported by [`NetworkStats::density`](crate::NetworkStats::density).
    Density(f64),
}

/// What to do with two filament pieces that are (nearly) parallel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParallelPolicy {
    /// No crosslink between them (the default): a crossing at a grazing angle is ill-defined.
    #[default]
    Ignore,
    /// Refuse the network with [`NetworkError::ParallelOverlap`] if two such pieces overlap.
    Error,
}

/// What to do with crossings closer than [`DegeneracyPolicy::coincidence_tolerance`] (in arc
/// length) to each other on the same filament, or to a filament end.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoincidencePolicy {
    /// Merge close crossings into one crosslink (which may then join three or more filaments);
    /// move a crossing close to a filament end onto the end. The default.
    #[default]
    Merge,
    /// Keep the first crossing (in the canonical order: by lower filament id, then arc length)
    /// and drop any later one that is too close to it; drop a crossing close to a filament end.
    Reject,
}

/// Default merge distance: [`DegeneracyPolicy::coincidence_tolerance`], `1e-4` in the network's
/// length unit (`1e-4 L` for the generator's default `L = 1`).
///
/// The one default of the network library, `mikado generate` and `mikado run` (scene key
/// `network.merge_distance`, flag `--merge-distance`, both in units of L). Why `1e-4` and not
/// the exact geometry's round-off: a segment shorter than this is far below a filament's
/// diameter and `(l_typ / l)³ > 10⁶` times stiffer in bending than a typical segment
/// (`l_typ ≈ 0.1 L` at ρ̄ ≈ 13), so it only worsens the conditioning of the tangent (at ρ̄ = 38 a
/// tolerance of `1e-6` leaves segments of `3e-6 L`, and Newton stalled on step 1); merging moves a
/// crosslink by less than `1e-4 L`, which changes no network statistic beyond its own noise.
pub const DEFAULT_MERGE_DISTANCE: f64 = 1e-4;

/// The documented policy for near-degenerate crossings.
///
/// Two pieces count as parallel when `|sin angle| ≤ parallel_tolerance`. Crossings closer than
/// `coincidence_tolerance` (absolute arc length, in the network's length unit) to each other on
/// one filament, or to one of its ends, are handled by `coincident`. Together they guarantee that
/// no two distinct nodes on a filament are closer than `coincidence_tolerance` in arc length, so
/// no zero-length element is ever produced.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DegeneracyPolicy {
    /// Sine of the angle below which two pieces are parallel. Default `1e-9`; range `[0, 1)`.
    pub parallel_tolerance: f64,
    /// Arc-length distance below which two crossings, or a crossing and an end, coincide.
    /// Default [`DEFAULT_MERGE_DISTANCE`] (`1e-4`); must be finite and > 0.
    pub coincidence_tolerance: f64,
    /// What to do with parallel pieces. Default [`ParallelPolicy::Ignore`].
    pub parallel: ParallelPolicy,
    /// What to do with coincident crossings. Default [`CoincidencePolicy::Merge`].
    pub coincident: CoincidencePolicy,
}

impl Default for DegeneracyPolicy {
    fn default() -> Self {
        DegeneracyPolicy {
            parallel_tolerance: 1e-9,
            coincidence_tolerance: DEFAULT_MERGE_DISTANCE,
            parallel: ParallelPolicy::Ignore,
            coincident: CoincidencePolicy::Merge,
        }
    }
}

impl DegeneracyPolicy {
    /// Checks the tolerances.
    pub fn validate(&self) -> Result<(), NetworkError> {
        let p = self.parallel_tolerance;
        if !(p.is_finite() && (0.0..1.0).contains(&p)) {
            return Err(NetworkError::value(
                "degeneracy.parallel_tolerance",
                p,
                "finite and in [0, 1)",
            ));
        }
        positive(
            "degeneracy.coincidence_tolerance",
            self.coincidence_tolerance,
        )?;
        Ok(())
    }
}

/// Options of the random generator (thesis §3.1).
///
/// ```
/// use mikado_network::{FilamentCount, GeneratorOptions, Network};
/// let opts = GeneratorOptions {
///     box_size: [4.0, 4.0],
///     count: FilamentCount::Density(13.0),
///     seed: 1,
///     ..GeneratorOptions::default()
/// };
/// let net = Network::generate(&opts).unwrap();
/// assert_eq!(net.filaments.len(), 208);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GeneratorOptions {
    /// Box `[lx, ly]`, each finite and > 0. Default `[4, 4]`.
    pub box_size: [f64; 2],
    /// Number of filaments or density. Default `Density(13)`.
    pub count: FilamentCount,
    /// Filament length `L`, finite and > 0. Default `1`.
    pub length: f64,
    /// Seed of the `ChaCha8Rng` stream (portable: same seed, same network on every platform).
    pub seed: u64,
    /// Persistence length `l_p` of the initial undulation (> 0). `None` or `+∞`: straight
    /// filaments (the default). Otherwise each filament is a chain of [`Self::chain_pieces`]
    /// straight pieces of length `Δs = L / n` whose successive angles differ by a normal random
    /// increment of variance `Δs / l_p`.
    pub persistence_length: Option<f64>,
    /// Number of straight pieces of an undulated filament (≥ 1). Default 10. Ignored for straight
    /// filaments.
    pub chain_pieces: usize,
    /// Policy for near-degenerate crossings.
    pub degeneracy: DegeneracyPolicy,
    /// Accept `L > min(lx, ly)/2`. Crossings through every periodic image are then still found
    /// (the search enumerates all images within reach), but a pair may cross more than once.
    pub allow_long_filaments: bool,
}

impl Default for GeneratorOptions {
    fn default() -> Self {
        GeneratorOptions {
            box_size: [4.0, 4.0],
            count: FilamentCount::Density(13.0),
            length: 1.0,
            seed: 0,
            persistence_length: None,
            chain_pieces: 10,
            degeneracy: DegeneracyPolicy::default(),
            allow_long_filaments: false,
        }
    }
}

impl GeneratorOptions {
    /// Straight filaments of length 1 in the box `box_size = [lx, ly]` (units of L), as many as
    /// `count` says, from the stream `seed`; every other field at its default. Checked by
    /// [`validate`](Self::validate) when the network is generated, not here.
    pub fn new(box_size: [f64; 2], count: FilamentCount, seed: u64) -> Self {
        Self {
            box_size,
            count,
            seed,
            ..Self::default()
        }
    }

    /// Checks every field and returns the number of filaments `N` it implies.
    pub fn validate(&self) -> Result<usize, NetworkError> {
        let lx = positive("box_size[0]", self.box_size[0])?;
        let ly = positive("box_size[1]", self.box_size[1])?;
        let l = positive("length", self.length)?;
        check_length("length", l, self.box_size, self.allow_long_filaments)?;
        if let Some(lp) = self.persistence_length {
            if lp.is_nan() || lp <= 0.0 {
                return Err(NetworkError::value(
                    "persistence_length",
                    lp,
                    "> 0 (use +inf or None for straight filaments)",
                ));
            }
        }
        if self.chain_pieces == 0 || self.chain_pieces > 100_000 {
            return Err(NetworkError::InvalidCount {
                field: "chain_pieces".into(),
                value: self.chain_pieces as u64,
                allowed: "in 1..=100000",
            });
        }
        self.degeneracy.validate()?;
        let n = match self.count {
            FilamentCount::Number(n) => n,
            FilamentCount::Density(rho) => {
                positive("density", rho)?;
                let n = (rho * lx * ly / (l * l)).round();
                if n > MAX_FILAMENTS as f64 {
                    return Err(NetworkError::InvalidCount {
                        field: "density (N = round(density lx ly / L^2))".into(),
                        value: n as u64,
                        allowed: "at most 20000000 filaments",
                    });
                }
                if n < 1.0 {
                    return Err(NetworkError::InvalidCount {
                        field: "density (N = round(density lx ly / L^2))".into(),
                        value: 0,
                        allowed: ">= 1 filament: raise the density or the box",
                    });
                }
                n as usize
            }
        };
        if n == 0 || n > MAX_FILAMENTS {
            return Err(NetworkError::InvalidCount {
                field: "count".into(),
                value: n as u64,
                allowed: "in 1..=20000000",
            });
        }
        let crossings = expected_crossings(n, l, lx * ly);
        if crossings > MAX_EXPECTED_CROSSINGS {
            return Err(NetworkError::TooManyCrossings {
                filaments: n,
                density: n as f64 * l * l / (lx * ly),
                crossings,
            });
        }
        Ok(n)
    }

    /// The expected number of crossings of the network these options generate,
    /// `N (N − 1) L² / (π lx ly)` (see [`MAX_EXPECTED_CROSSINGS`]), or `None` when the options
    /// are not valid.
    pub fn expected_crossings(&self) -> Option<f64> {
        let n = self.validate().ok()?;
        Some(expected_crossings(
            n,
            self.length,
            self.box_size[0] * self.box_size[1],
        ))
    }

    /// `true` if the options ask for undulated filaments (finite persistence length).
    pub fn is_undulated(&self) -> bool {
        matches!(self.persistence_length, Some(lp) if lp.is_finite())
    }
}

/// With `allow_long_filaments`, a filament may still be at most this many times the smaller box
/// edge: a filament of length 1 in a box 1e-300 wide would wind round it 1e300 times, and the
/// crossing search ran out of memory on it (found by the no-panic property test, issue 12).
pub const MAX_LONG_FILAMENT_WRAPS: f64 = 100.0;

pub(crate) fn check_length(
    field: &str,
    length: f64,
    box_size: [f64; 2],
    allow_long: bool,
) -> Result<(), NetworkError> {
    let limit = if allow_long {
        MAX_LONG_FILAMENT_WRAPS * box_size[0].min(box_size[1])
    } else {
        0.5 * box_size[0].min(box_size[1])
    };
    if length > limit {
        return Err(NetworkError::FilamentTooLong {
            field: field.into(),
            length,
            limit,
        });
    }
    Ok(())
}

/// Options of [`Network::mesh`](crate::Network::mesh).
///
/// # Element sizes and the thesis's "10 elements per filament"
/// Every *piece* (a segment between two crosslinks, a kept dangling end, or, in the unit cell, a
/// part of a segment between a crosslink and a plate) is cut into
/// `max(elements_per_segment, ceil(piece_length / max_element_length))` equal elements (graded
/// ones with [`grading`](MeshOptions#grading-toward-the-crosslinks) > 0, which keeps the count,
/// so that the limit then bounds the equal length and a graded element is at most `1 + grading`
/// times it); for an undulated filament the chain corners inside the piece are nodes as well. The thesis meshes each
/// filament (length `L`) into 10 equal elements; the same resolution is obtained here with
/// `max_element_length = Some(L / 10)` (every element at most `L/10`, crosslinks still exactly
/// at nodes), which gives about `10 + (number of crosslinks on the filament)` elements per
/// filament. This crate's default, one element per segment, is the coarsest mesh that keeps a node
/// at every crosslink; the facade (`mikado::MeshOptions`) defaults to `L/10` with the floor `l_b`.
///
/// # The floor `min_element_length`
/// With `min_element_length = Some(h_min)` no subdivision makes an element shorter than `h_min`:
/// a piece shorter than `2 h_min` stays one element, whatever `elements_per_segment` and
/// `max_element_length` ask, and a longer one is cut into at most `floor(piece / h_min)` pieces
/// (fewer pieces instead of shorter ones; the floor wins over `max_element_length`). Nodes that
/// the geometry needs (crosslinks, plate and free ends, chain corners) are kept even when they
/// are closer than the floor; only the added subdivision points are dropped. The facade sets the
/// floor to the bending length `l_b = √(EI/EA)` (see `mikado::MeshOptions`); `None` (the
/// default) and any floor below the coincidence tolerance mesh exactly as without one.
///
/// # Grading toward the crosslinks
/// With `grading = a > 0` each equal subdivision above (the `elements_per_segment` one of a
/// piece, and the `max_element_length` one of each interval between the nodes placed before it)
/// puts its point `k` of `n` at `g(k/n)` of the interval instead of `k/n`, with
/// `g(t) = t − a sin(2πt)/(2π)`: the same number of elements, about `1 − a` times the equal
/// length at both ends of the interval and `1 + a` times it in the middle, symmetric about the
/// middle. It is for tensioned filaments, which bend in a boundary layer of width `√(EI/P)` next
/// to each crosslink (about `0.03 L` at `l_b = 1e-3 L` and an axial strain of `1e-3`), where the
/// equal elements of a `0.025 L` mesh are too coarse. The floor still holds: an interval whose
/// graded end pieces would fall below `min_element_length` keeps equal pieces; an interval cut
/// into one or two pieces is not changed. `a = 0` (the default) is the equal subdivision, bit
/// for bit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MeshOptions {
    /// Boundary model; must match the pruning record if the network was pruned.
    pub model: BoundaryModel,
    /// Rigid or hinged crosslinks.
    pub crosslinks: CrosslinkKind,
    /// Minimum number of elements per piece (≥ 1). Default 1.
    pub elements_per_segment: usize,
    /// Maximum element length (finite, > 0), or `None` (default) for no limit.
    pub max_element_length: Option<f64>,
    /// Shortest element that subdivision may create (finite, ≥ 0, network length units), or
    /// `None` (default) for no floor. See [the floor](MeshOptions#the-floor-min_element_length).
    pub min_element_length: Option<f64>,
    /// Grading of the subdivisions toward the ends of each interval they cut (finite, in
    /// `[0, 1)`; default 0, equal elements). See [grading](MeshOptions#grading-toward-the-crosslinks).
    #[serde(default)]
    pub grading: f64,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            model: BoundaryModel::Periodic,
            crosslinks: CrosslinkKind::Rigid,
            elements_per_segment: 1,
            max_element_length: None,
            min_element_length: None,
            grading: 0.0,
        }
    }
}

impl MeshOptions {
    /// What [`grading`](MeshOptions::grading) allows, as error messages say it.
    pub const GRADING_ALLOWED: &'static str = "finite and in [0, 1) (0: equal elements)";

    /// Whether `a` is an allowed [`grading`](MeshOptions::grading): in `[0, 1)` (so finite).
    pub fn valid_grading(a: f64) -> bool {
        (0.0..1.0).contains(&a)
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), NetworkError> {
        if self.elements_per_segment == 0 || self.elements_per_segment > 1_000_000 {
            return Err(NetworkError::InvalidCount {
                field: "elements_per_segment".into(),
                value: self.elements_per_segment as u64,
                allowed: "in 1..=1000000",
            });
        }
        if let Some(h) = self.max_element_length {
            positive("max_element_length", h)?;
        }
        if !Self::valid_grading(self.grading) {
            return Err(NetworkError::value(
                "grading",
                self.grading,
                Self::GRADING_ALLOWED,
            ));
        }
        if let Some(h) = self.min_element_length {
            if !(h.is_finite() && h >= 0.0) {
                return Err(NetworkError::value(
                    "min_element_length",
                    h,
                    "finite and >= 0 (or None for no floor)",
                ));
            }
        }
        Ok(())
    }
}
