//! The typed error of `mikado-network`.

use crate::mesh::BoundaryModel;
use mikado_core::FilamentId;

/// Everything that can go wrong while generating, importing, pruning or meshing a network.
///
/// Every variant names the offending field (or item) and, where it applies, the allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NetworkError {
    /// A numeric input outside its allowed range (zero, negative, NaN, infinite, …).
    #[error("{field} = {value:?} is not allowed: it must be {allowed}")]
    InvalidValue {
        /// The offending field, e.g. `box_size[0]`, `density`, `filaments[3].length`.
        field: String,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A count outside its allowed range (e.g. zero filaments, zero elements per segment).
    #[error("{field} = {value} is not allowed: it must be {allowed}")]
    InvalidCount {
        /// The offending field.
        field: String,
        /// The value given (or derived, for a count computed from a density).
        value: u64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The generator's options imply more crossings than
    /// [`MAX_EXPECTED_CROSSINGS`](crate::MAX_EXPECTED_CROSSINGS) (a memory guard).
    #[error(
        "{filaments} filaments at density {density} would cross about {crossings:.2e} times \
         (N (N - 1) L^2 / (pi lx ly)); at most {max:e} crossings are allowed (about 0.5 kB \
         each): lower the density or the box",
        max = crate::MAX_EXPECTED_CROSSINGS
    )]
    TooManyCrossings {
        /// `N`.
        filaments: usize,
        /// `ρ̄ = N L² / (lx ly)`.
        density: f64,
        /// The expected number of crossings.
        crossings: f64,
    },
    /// Two filaments of a list are the same filament (the same length and the same points,
    /// bit for bit, in either direction). A duplicate would double the stiffness of its
    /// crosslinks silently (a list of every filament twice gives exactly twice τ̄); set
    /// `NetworkBuilder::allow_duplicate_filaments` to accept it.
    #[error(
        "filaments[{first}] and filaments[{second}] are the same filament (same length and \
         points); remove one, or set allow_duplicate_filaments to accept duplicates"
    )]
    DuplicateFilament {
        /// Index of the first occurrence.
        first: usize,
        /// Index of the repeat.
        second: usize,
    },
    /// A filament longer than half the smaller box edge, without `allow_long_filaments`; with
    /// it, longer than `MAX_LONG_FILAMENT_WRAPS` (100) times the smaller edge.
    #[error(
        "{field} = {length} is not allowed: it must be <= {limit} (min(lx, ly)/2, since a pair \
         could otherwise cross twice through the periodic images, unless allow_long_filaments is \
         set; with it, at most 100 min(lx, ly))"
    )]
    FilamentTooLong {
        /// The offending field, e.g. `length` or `filaments[3].length`.
        field: String,
        /// The filament length.
        length: f64,
        /// `min(lx, ly) / 2`.
        limit: f64,
    },
    /// The JSON text could not be parsed or does not have the expected shape.
    #[error("malformed JSON: {message}")]
    Json {
        /// The parser's message, with line and column.
        message: String,
    },
    /// Two filament pieces are (nearly) parallel and overlap, and the policy says
    /// [`ParallelPolicy::Error`](crate::ParallelPolicy::Error).
    #[error(
        "{} and {} overlap while (nearly) parallel (sin of the angle <= parallel_tolerance); \
         the degeneracy policy is `error`",
        filaments[0],
        filaments[1]
    )]
    ParallelOverlap {
        /// The two filaments.
        filaments: [FilamentId; 2],
    },
    /// Meshing would create an element of (nearly) zero length or, in the unit cell, an element
    /// crossing the plates; happens only when a crosslink lies within rounding of a plate or of
    /// another node that the degeneracy policy could not merge.
    #[error(
        "meshing {filament} at arc length {arc} would create a degenerate element ({reason}); \
         move the filaments or change the degeneracy tolerances"
    )]
    DegenerateElement {
        /// The filament being meshed.
        filament: FilamentId,
        /// Arc length along the filament where the element starts.
        arc: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// The network was pruned for one boundary model and meshed for another.
    #[error(
        "the network was pruned for the {pruned:?} model and cannot be meshed for {requested:?}; \
         prune it again for {requested:?} (or mesh an unpruned copy)"
    )]
    PruningModelMismatch {
        /// The model the pruning record was made for.
        pruned: BoundaryModel,
        /// The model asked for.
        requested: BoundaryModel,
    },
    /// An imported network refers to a crosslink or filament that does not exist, or is
    /// otherwise inconsistent.
    #[error("inconsistent network: {what}")]
    Inconsistent {
        /// What is inconsistent.
        what: String,
    },
}

impl NetworkError {
    pub(crate) fn value(field: impl Into<String>, value: f64, allowed: &'static str) -> Self {
        NetworkError::InvalidValue {
            field: field.into(),
            value,
            allowed,
        }
    }
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(field: impl Into<String>, value: f64) -> Result<f64, NetworkError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(NetworkError::value(field, value, "finite and > 0"))
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: impl Into<String>, value: f64) -> Result<f64, NetworkError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(NetworkError::value(field, value, "finite"))
    }
}
