//! `mikado run` (being written).

use crate::CliResult;

/// Arguments of `mikado run`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `mikado run`.
pub fn run(_args: Args) -> CliResult {
    Err("`mikado run` is not implemented yet".into())
}
