//! Shared test fixtures for mikado (not published): tiny networks, analytic references and
//! finite-difference checkers.
#![warn(missing_docs)]
