//! Tests of the solve crate on small analytic problems defined here.

mod assembly;
mod condensed;
mod linear;
mod newton;
mod problems;
mod relax;
mod stepping;
