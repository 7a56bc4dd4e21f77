//! `mikado cantilever`: the large-deflection cantilever against which the beam element is
//! validated (issue 3).
//!
//! ```text
//! mikado cantilever --alpha 5 --elements 16 [--steps 10]
//! ```
//!
//! A beam of length `L = 1` clamped at `x = 0` along e1, `EI = 1`, `EA L²/EI = 1e6`, cut into
//! `--elements` equal corotational elements, carries a dead vertical tip load `P = α EI/L²`
//! downwards, applied in `--steps` equal load steps (cut further when Newton fails). One JSON
//! object is printed on stdout with the keys `alpha`, `elements`, `steps`, `tip_deflection`
//! (`v/L`, positive downwards), `tip_shortening` (`u/L`, positive when the tip moves toward the
//! wall), `tip_rotation` (radians, magnitude), `newton_iterations` (over all steps),
//! `ea_over_ei` and `seconds` (wall time of the solve).
//!
//! The inextensible elastica gives for α = 1: `v/L = 0.30172`, `u/L = 0.05643`, `θ = 0.46135`;
//! for α = 10: `0.81061`, `0.55500`, `1.43029` (Mattiasson 1981). The element converges at
//! fourth order at the nodes; 16 elements are within ~2e-6 of the elastica up to α = 10.

use crate::CliResult;
use mikado_frame::Cantilever;
use std::time::Instant;

/// Arguments of `mikado cantilever`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Load parameter α = P L²/EI (finite, ≥ 0).
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    alpha: f64,
    /// Number of equal elements (≥ 1).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    elements: i64,
    /// Number of equal load steps (≥ 1).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 10,
        allow_negative_numbers = true
    )]
    steps: i64,
}

fn count(name: &str, value: i64) -> Result<usize, String> {
    if value >= 1 {
        usize::try_from(value).map_err(|_| format!("--{name} = {value} is too large"))
    } else {
        Err(format!(
            "--{name} = {value} is not allowed: it must be an integer >= 1"
        ))
    }
}

/// Runs `mikado cantilever`.
pub fn run(args: Args) -> CliResult {
    if !(args.alpha.is_finite() && args.alpha >= 0.0) {
        return Err(format!(
            "--alpha = {} is not allowed: it must be finite and >= 0",
            args.alpha
        )
        .into());
    }
    let elements = count("elements", args.elements)?;
    let steps = count("steps", args.steps)?;
    let mut problem = Cantilever::new(args.alpha, elements);
    problem.steps = steps;
    let start = Instant::now();
    let solution = problem.solve()?;
    let seconds = start.elapsed().as_secs_f64();
    if let Some(failure) = solution.failure {
        return Err(format!(
            "the cantilever did not reach the full load: {failure} \
             (try more --steps)"
        )
        .into());
    }
    let out = serde_json::json!({
        "alpha": args.alpha,
        "elements": elements,
        "steps": steps,
        "tip_deflection": solution.tip_deflection,
        "tip_shortening": solution.tip_shortening,
        "tip_rotation": solution.tip_rotation,
        "newton_iterations": solution.newton_iterations,
        "ea_over_ei": problem.ea_over_ei,
        "seconds": seconds,
    });
    println!("{out}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(alpha: f64, elements: i64, steps: i64) -> Args {
        Args {
            alpha,
            elements,
            steps,
        }
    }

    #[test]
    fn bad_input_names_the_flag() {
        for (a, field) in [
            (args(-1.0, 4, 10), "--alpha"),
            (args(f64::INFINITY, 4, 10), "--alpha"),
            (args(1.0, 0, 10), "--elements"),
            (args(1.0, -3, 10), "--elements"),
            (args(1.0, 4, 0), "--steps"),
        ] {
            let e = run(a).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
