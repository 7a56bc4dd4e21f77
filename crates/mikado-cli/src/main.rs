//! The `mikado` command: generate networks, run scenes, and small verification tools.
//!
//! Each subcommand lives in its own module with a `clap` argument struct and a `run` function.
#![warn(missing_docs)]

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod args;
mod cantilever;
mod checkpoint;
mod ensemble;
mod figure;
mod finite;
mod generate;
mod moduli;
mod plot;
mod principal;
mod progress;
mod run;
mod vtk;

/// Mechanics of two-dimensional cross-linked semiflexible biopolymer networks.
#[derive(Parser, Debug)]
#[command(name = "mikado", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene file (or the built-in example) and write curve.csv, scene.toml, network.json
    /// and the run marker status.json; with --seeds, an ensemble with ensemble.csv.
    Run(run::Args),
    /// Combine the seed_<s>/ directories of ensemble shards into ensemble.csv and ensemble.json.
    Merge(ensemble::MergeArgs),
    /// Generate a periodic Mikado network and print its statistics as JSON.
    Generate(generate::Args),
    /// Large-deflection cantilever under a dead tip load, against which the beam is validated.
    Cantilever(cantilever::Args),
    /// Principal stretches and directions of the macroscopic deformation (U1, U2, U12).
    Principal(principal::Args),
    /// Linear moduli (shear, c11 … c26, bulk) from the Hessian, with no load stepping, as JSON.
    Moduli(moduli::ModuliArgs),
    /// Figures of a run directory (SVG, or PNG with --png): the network coloured by axial
    /// force, the curves with error bands, the orientation distributions.
    Plot(plot::Args),
    /// A figure of the thesis (4.2, 4.4, 4.5, 5.1, 5.2, 5.3, 6.1, 6.2, 6.3, 6.4): runs its
    /// ensembles and writes DIR/figure_<a>_<b>.svg and .csv; --quick in under 2 minutes.
    Figure(figure::Args),
}

/// The error every subcommand returns: printed as `error: …`, exit code 1.
pub type CliResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run::run(a),
        Command::Merge(a) => ensemble::merge(a),
        Command::Generate(a) => generate::run(a),
        Command::Cantilever(a) => cantilever::run(a),
        Command::Principal(a) => principal::run(a),
        Command::Moduli(a) => moduli::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Figure(a) => figure::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    /// clap's own consistency checks of every subcommand (unique argument and group names:
    /// `moduli` flattens the arguments of `run`).
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
