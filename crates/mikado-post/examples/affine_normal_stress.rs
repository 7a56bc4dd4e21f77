//! The affine model of thesis §5.2 (Fig. 5.2) beside its resolution: for simple shear of
//! isotropic straight filaments (tension only, ρ̄ = 13) prints, per Γ, the affine σ̄22 (what a
//! fixed box reports, tensile), σ̄22 − σ̄11 (the quantity of eq. 5.6, compressive), τ̄ and the
//! principal angle of v1.
//!
//! `cargo run -p mikado-post --example affine_normal_stress`

use mikado_post::affine::{affine_stress_continuum, Buckling};
use mikado_post::principal::principal;

fn main() -> Result<(), mikado_post::PostError> {
    let rho_bar = 13.0;
    println!("gamma,sigma22,sigma22_minus_sigma11,tau,angle1_deg,quadrature_error");
    for i in 0..=10 {
        let g = 0.05 * i as f64;
        let f = [[1.0, g], [0.0, 1.0]];
        let e = affine_stress_continuum(&f, rho_bar, Buckling::TensionOnly)?;
        let p = principal(&f)?;
        println!(
            "{g:.2},{:.6},{:.6},{:.6},{:.3},{:.1e}",
            e.stress.s22,
            e.stress.normal_difference(),
            e.stress.s12,
            p.angle1_deg,
            e.error_estimate
        );
    }
    Ok(())
}
