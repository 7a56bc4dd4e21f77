//! `mikado moduli [SCENE.toml] [flags of run] [--at-end]`: the linear moduli of a network
//! straight from the Hessian, with no load stepping, printed as one JSON object on stdout:
//!
//! `{"shear_modulus", "c11", "c22", "c12", "c16", "c26", "bulk_modulus", "unknowns", "zero_modes",
//! "seconds"}`
//!
//! dimensionless (units of `EA/L`, like σ̄ = σL/EA), in Voigt order (1 = xx, 2 = yy, 6 = shear):
//! `shear_modulus = c66 = dτ̄/dΓ` at a fixed box, `c11 = ∂σ̄1/∂ε1`, …, and the 2D bulk modulus
//! `(c11 + c22 + 2 c12)/4` (formulas in `mikado_rve::moduli`). They come from the Schur
//! complement of the tangent on the macro DOFs `U1, U2, U12`: one factorisation and three
//! solves ([`mikado::Simulation::moduli`]). The network alone: a liquid cell is not included.
//! With `--model unit-cell` the box only shears: `shear_modulus` comes from the top plate's
//! conjugate force and the other entries are `null`. `unknowns` counts the unknowns of the
//! factorised system, `seconds` the wall time of the whole command (network, mesh, moduli).
//!
//! At the unstrained state the moduli come from [`mikado::SimulationBuilder::moduli`], which
//! sets up one problem and one system and no load stepper. On the built-in example that takes
//! 43 ms (median of 10, against 75 ms through `build` and `Simulation::moduli`, which set up
//! two of each), against 2.5–2.6 s for the example's 50-step curve: about 60× (the shared
//! 2-core AMD EPYC VM, alternated runs of `mikado moduli`).
//!
//! The state is the unstrained one, or with `--at-end` the end state of the scene's stages (which
//! are run first, as `mikado run` would, without writing files). A part of the network that can
//! move freely (a zero-energy mode among the node DOFs) is an error naming the node and DOF; a
//! network that is floppy macroscopically gets `zero_modes` > 0 (the number of directions of
//! `U1, U2, U12` that cost no energy) and modulus 0 in those directions (exactly 0 when it is
//! floppy in all of them).

use crate::CliResult;
use mikado::{NoObserver, Simulation, SimulationBuilder};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Arguments of `mikado moduli`: those of `mikado run` (the scene and its overrides; the output
/// flags are accepted and unused), and `--at-end`.
#[derive(clap::Args, Debug)]
pub struct ModuliArgs {
    /// Scene and overrides, as for `mikado run`.
    #[command(flatten)]
    pub run: crate::run::Args,
    /// Compute the moduli at the end state of the scene's stages (run first) instead of the
    /// unstrained state.
    #[arg(long)]
    pub at_end: bool,
}

/// The printed object.
#[derive(Serialize)]
struct Output {
    #[serde(flatten)]
    moduli: mikado::Moduli,
    seconds: f64,
}

/// Runs `mikado moduli`.
pub fn run(args: ModuliArgs) -> CliResult {
    let t0 = Instant::now();
    if args.run.resume.is_some() || args.run.stop_after_steps.is_some() {
        return Err("mikado moduli takes no --resume (a flag of mikado run)".into());
    }
    let moduli = if args.at_end {
        let mut sim = simulation(&args.run)?.build()?;
        sim.run(&mut NoObserver)?;
        eprintln!(
            "mikado moduli: at the end of the stages, step {} (gamma = {})",
            sim.steps_done(),
            sim.results().last().map_or(0.0, |r| r.row.gamma)
        );
        sim.moduli().map_err(|e| match e {
            mikado::ModuliError::Mechanism { equation, .. } => match sim.locate(equation) {
                Some((n, d)) => format!("{e} (at {n} {d:?})"),
                None => e.to_string(),
            },
            e => e.to_string(),
        })?
    } else {
        // At the reference state the builder computes them without setting up the stepper.
        simulation(&args.run)?.moduli()?
    };
    println!("{}", output_json(moduli, t0.elapsed().as_secs_f64())?);
    Ok(())
}

/// The printed JSON object.
fn output_json(moduli: mikado::Moduli, seconds: f64) -> Result<String, serde_json::Error> {
    serde_json::to_string(&Output { moduli, seconds })
}

/// The simulation builder of a scene with the flags of `mikado run` applied (the scene
/// resolved as `mikado run` resolves it).
fn simulation(args: &crate::run::Args) -> Result<SimulationBuilder, crate::run::BoxError> {
    let resolved = crate::run::resolve(args)?;
    let config = resolved.config()?;
    let network = resolved.network.source(Path::new(""))?.load()?;
    Ok(Simulation::builder(network).config(config))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn args(extra: &[&str]) -> ModuliArgs {
        let mut v = vec!["mikado", "moduli", "--box", "2.5"];
        v.extend_from_slice(extra);
        match crate::Cli::try_parse_from(v).unwrap().command {
            crate::Command::Moduli(a) => a,
            other => panic!("parsed as {other:?}"),
        }
    }

    /// The contract: exactly these keys in this order, numbers for the RVE, `null` for what the
    /// unit cell does not define.
    #[test]
    fn prints_the_contracted_keys() {
        let keys = [
            "shear_modulus",
            "c11",
            "c22",
            "c12",
            "c16",
            "c26",
            "bulk_modulus",
            "unknowns",
            "zero_modes",
            "seconds",
        ];
        for (model, defined) in [("rve", true), ("unit-cell", false)] {
            let a = args(&["--model", model, "--axial-strain", "chord"]);
            assert_eq!(a.run.axial_strain, Some(mikado::AxialStrain::Chord));
            assert!(!a.at_end);
            let sim = simulation(&a.run).unwrap().build().unwrap();
            assert_eq!(sim.config().mesh.axial_strain, mikado::AxialStrain::Chord);
            // What the command prints: the builder's moduli, without a stepper, which are the
            // simulation's at its reference state bit for bit.
            let direct = simulation(&a.run).unwrap().moduli().unwrap();
            assert_eq!(direct, sim.moduli().unwrap(), "{model}");
            let text = output_json(direct, 0.5).unwrap();
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            let obj = v.as_object().unwrap();
            assert_eq!(obj.len(), keys.len(), "{text}");
            // In this order in the printed text (serde_json's Value sorts its keys).
            let at: Vec<usize> = keys
                .iter()
                .map(|k| text.find(&format!("\"{k}\":")).expect(k))
                .collect();
            assert!(at.windows(2).all(|w| w[0] < w[1]), "{text}");
            assert!(obj["shear_modulus"].as_f64().unwrap() > 0.0);
            assert_eq!(
                obj["unknowns"].as_u64(),
                Some(sim.moduli().unwrap().unknowns as u64)
            );
            for k in ["c11", "c22", "c12", "c16", "c26", "bulk_modulus"] {
                assert_eq!(obj[k].is_f64(), defined, "{model} {k}: {text}");
                assert_eq!(obj[k].is_null(), !defined, "{model} {k}: {text}");
            }
        }
        assert!(args(&["--at-end"]).at_end);
    }
}
