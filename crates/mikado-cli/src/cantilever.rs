//! `mikado cantilever` (being written).

use crate::CliResult;

/// Arguments of `mikado cantilever`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `mikado cantilever`.
pub fn run(_args: Args) -> CliResult {
    Err("`mikado cantilever` is not implemented yet".into())
}
