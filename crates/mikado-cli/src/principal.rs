//! `mikado principal`: principal stretches and directions of the macroscopic deformation of the
//! periodic RVE (thesis §6.1.3, eq. 6.7–6.14), printed as one JSON object.
//!
//! `F = [[1 + U1/lx0, U12/ly0], [0, 1 + U2/ly0]]`, polar decomposition `F = R U = V R`,
//! `λ1 ≥ λ2`, `v_i = R u_i`. Output keys: `lambda1`, `lambda2`, `v1`, `v2` (unit vectors in the
//! deformed configuration, `v2 = e3 × v1`), `angle1_deg`, `angle2_deg` (axis angles from e1 in
//! (−90°, 90°]), plus `u1`, `u2` (reference directions), `rotation` (R by rows) and `det_f`.
//!
//! Example: `mikado principal --u1 0 --u2 0 --u12 0.3` gives v1 = (0.758, 0.653), 40.7°.

use crate::CliResult;
use mikado_post::principal::{deformation_gradient, det, principal};
use serde::Serialize;

/// Arguments of `mikado principal`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Macro DOF U1: extension of the box along e1 (length units of the box).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub u1: f64,
    /// Macro DOF U2: extension of the box along e2.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub u2: f64,
    /// Macro DOF U12: shear displacement of the top edge along e1 (Γ = U12 / LY).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub u12: f64,
    /// Reference box LX[,LY] (each finite and > 0; one value: a square).
    #[arg(long = "box", value_name = "LX[,LY]", default_value = "1,1", value_parser = crate::args::parse_box, allow_hyphen_values = true)]
    pub box_size: [f64; 2],
}

#[derive(Serialize)]
struct Output {
    lambda1: f64,
    lambda2: f64,
    v1: [f64; 2],
    v2: [f64; 2],
    angle1_deg: f64,
    angle2_deg: f64,
    u1: [f64; 2],
    u2: [f64; 2],
    rotation: [[f64; 2]; 2],
    det_f: f64,
}

/// The JSON object `mikado principal` prints.
fn compute(args: &Args) -> Result<String, Box<dyn std::error::Error + Send + Sync>> {
    let f = deformation_gradient(args.box_size, [args.u1, args.u2, args.u12])?;
    let p = principal(&f)?;
    let out = Output {
        lambda1: p.lambda1,
        lambda2: p.lambda2,
        v1: p.v1,
        v2: p.v2,
        angle1_deg: p.angle1_deg,
        angle2_deg: p.angle2_deg,
        u1: p.u1,
        u2: p.u2,
        rotation: p.rotation,
        det_f: det(&f),
    };
    Ok(serde_json::to_string(&out)?)
}

/// Runs `mikado principal`.
pub fn run(args: Args) -> CliResult {
    println!("{}", compute(&args)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(u1: f64, u2: f64, u12: f64, box_size: [f64; 2]) -> Args {
        Args {
            u1,
            u2,
            u12,
            box_size,
        }
    }

    /// Thesis eq. 6.14 (three printed decimals: tolerance 5e-4).
    #[test]
    fn simple_shear_0_3() {
        let v: serde_json::Value =
            serde_json::from_str(&compute(&args(0.0, 0.0, 0.3, [1.0, 1.0])).unwrap()).unwrap();
        let g = |k: &str, i: usize| v[k][i].as_f64().unwrap();
        assert!((g("v1", 0) - 0.758).abs() < 5e-4 && (g("v1", 1) - 0.653).abs() < 5e-4);
        assert!((g("v2", 0) + 0.653).abs() < 5e-4 && (g("v2", 1) - 0.758).abs() < 5e-4);
        assert!((v["angle1_deg"].as_f64().unwrap() - 41.0).abs() < 0.5);
        assert!((v["angle2_deg"].as_f64().unwrap() + 49.0).abs() < 0.5);
        let l1 = 0.15 + (0.0225f64 + 1.0).sqrt();
        assert!((v["lambda1"].as_f64().unwrap() - l1).abs() < 1e-12);
    }

    #[test]
    fn det_is_validated() {
        let e = compute(&args(-2.0, 0.0, 0.0, [1.0, 1.0])).unwrap_err();
        assert!(e.to_string().contains("det F"), "{e}");
        let e = compute(&args(f64::NAN, 0.0, 0.0, [1.0, 1.0])).unwrap_err();
        assert!(e.to_string().contains("U1"), "{e}");
    }
}
