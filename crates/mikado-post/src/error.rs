//! The error type of `mikado-post`.

use mikado_core::{ElementId, SegmentId};

/// Bad input to a post-processing function. Every variant names what was wrong and what is
/// allowed; no function of this crate panics or returns NaN on bad input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PostError {
    /// A scalar parameter outside its allowed range.
    #[error("{field} = {value:?} is not allowed: {allowed}")]
    InvalidValue {
        /// The parameter.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A count parameter outside its allowed range.
    #[error("{field} = {value} is not allowed: {allowed}")]
    InvalidCount {
        /// The parameter.
        field: &'static str,
        /// The value given.
        value: usize,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A non-finite entry in an input array.
    #[error("{field}[{index}] = {value:?} is not allowed: every entry must be finite")]
    NotFinite {
        /// The array.
        field: &'static str,
        /// The index of the first bad entry.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// An input array of the wrong length.
    #[error("{field} has {actual} entries, expected {expected}")]
    LengthMismatch {
        /// The array.
        field: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// The macroscopic deformation gradient is not invertible or reverses orientation.
    #[error(
        "det F = {det} is not allowed: the macroscopic deformation F = [[1 + U1/lx0, U12/ly0], \
         [0, 1 + U2/ly0]] must have det F > 0 (that is lx = lx0 + U1 > 0 and ly = ly0 + U2 > 0)"
    )]
    NotOrientationPreserving {
        /// The determinant found.
        det: f64,
    },
    /// An element whose current chord has zero length, so it has no orientation.
    #[error("{element}: its current chord has zero length, so it has no orientation")]
    DegenerateElement {
        /// The element.
        element: ElementId,
    },
    /// The elements of a segment do not form a single chain of nodes.
    #[error("{segment}: its elements do not form one chain from crosslink to crosslink")]
    BrokenSegment {
        /// The segment.
        segment: SegmentId,
    },
    /// Nothing to average or bin (no elements, no sections, no realisations, all weights zero).
    #[error("{what} is empty: at least one item is needed")]
    Empty {
        /// What was empty.
        what: &'static str,
    },
    /// Abscissae of a curve that do not increase strictly.
    #[error("{field}[{index}] = {value:?} does not exceed the previous entry: abscissae must increase strictly")]
    NotIncreasing {
        /// The array.
        field: &'static str,
        /// The index of the first bad entry.
        index: usize,
        /// The value found.
        value: f64,
    },
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, PostError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PostError::InvalidValue {
            field,
            value,
            allowed: "it must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, PostError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PostError::InvalidValue {
            field,
            value,
            allowed: "it must be finite",
        })
    }
}

/// Checks that every entry of `values` is finite.
pub(crate) fn all_finite(field: &'static str, values: &[f64]) -> Result<(), PostError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(PostError::NotFinite {
            field,
            index,
            value: values[index],
        }),
    }
}
