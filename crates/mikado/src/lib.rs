//! mikado: mechanics of two-dimensional cross-linked semiflexible biopolymer networks.
//!
//! The facade: a typed simulation builder, scenes and results. (Being written: see issue 4.)
#![warn(missing_docs)]
