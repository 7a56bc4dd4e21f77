//! `mikado principal` (being written).

use crate::CliResult;

/// Arguments of `mikado principal`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `mikado principal`.
pub fn run(_args: Args) -> CliResult {
    Err("`mikado principal` is not implemented yet".into())
}
