//! `mikado generate` (being written).

use crate::CliResult;

/// Arguments of `mikado generate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `mikado generate`.
pub fn run(_args: Args) -> CliResult {
    Err("`mikado generate` is not implemented yet".into())
}
