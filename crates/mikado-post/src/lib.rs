//! Post-processing of networks and deformed states (thesis ch. 5–6): orientation distributions,
//! slack, principal directions, the affine model, energies, non-affinity and ensemble
//! statistics. It only reads: it depends on `mikado-core` and the [`Mesh`] contract of
//! `mikado-network`, never on the solver or the RVE. The facade fills a [`DeformedState`] from
//! its RVE state and calls the functions here.
//!
//! # Conventions
//! * Angles are in radians from e1, counter-clockwise. Orientations of elements and sections are
//!   π-periodic (eq. 6.2) and reduced to [0, π); the `n` orientation bins are
//!   `[kπ/n, (k+1)π/n)`. Principal-axis angles are reported in degrees in (−90°, 90°].
//! * The macroscopic deformation of the periodic RVE with reference box `lx0 × ly0` and macro
//!   DOFs `Q = [U1, U2, U12]` (eq. 4.1–4.3) is `F = [[1 + U1/lx0, U12/ly0], [0, 1 + U2/ly0]]`;
//!   simple shear `Γ = U12/ly0` gives eq. 6.7. Current chord of an element `a → b`:
//!   `d = d0 + u_b − u_a + shift[0]·(U1, 0) + shift[1]·(U12, U2)`.
//! * Stresses are Cauchy stresses in the current configuration, tension positive, reported
//!   dimensionless as σ̄ = σL/EA (eq. 4.12) where noted; `ρ̄ = ρL` with ρ the filament length
//!   per reference area.
//!
//! # What is implemented, by equation
//! | module | quantity | thesis |
//! |---|---|---|
//! | [`orientation`] | DODF `D(φ, Γ)`, count- and length-weighted, area 1; affine CODF `C(φ) = λ²/(π det F)` | 6.1–6.3, 5.6 |
//! | [`slack`] | section slack `s = (l_c − r)/l_c`, SOF `S(φ, Γ)`, total slack `S̄ = Σ S Δφ`; straightness `(r/l_c)^n` | 6.4–6.6, 7.1 |
//! | [`principal`] | `F = RU = VR`, `λ1 ≥ λ2`, `u_i`, `v_i = R u_i` for any U1, U2, U12 | 6.7–6.14 |
//! | [`affine`] | affine stress of straight filaments (continuum and a network's own segments), the sign of eq. 5.6 explained, affine and measured shear moduli, virial stress | 5.6 |
//! | [`energy`] | stretch/bend energy per element, per segment and per step; non-affinity | §4.2, ch. 6 |
//! | [`stats`] | mean and standard error of curves on a strain grid and of histograms | Fig. 4.2, 6.2–6.4 |
//! | [`output`] | `orientation_<step>.csv` (`phi_lo,phi_hi,dodf_count,dodf_length,sof,codf`) and the JSON [`output::Summary`] | — |
//!
//! # The affine σ2 of §5.2
//! The thesis found the affine normal stress compressive while the network's is tensile and left
//! it unexplained (§5.2, Fig. 5.2, §7.2). Eq. 5.6's `{sin²φ − cos²φ}` makes it `σ22 − σ11`, the
//! top-plate stress once a hydrostatic pressure cancels σ11; the fixed-box network reports σ22.
//! The affine σ22 is tensile; the affine σ22 − σ11 is compressive because the stretched filaments
//! gather around `v1` at 41° < 45°. See [`affine`] for the derivation.
//!
//! # Example
//! ```
//! use mikado_post::principal::principal_of_macro;
//! // Simple shear Γ = 0.3 of a unit box (thesis eq. 6.14).
//! let p = principal_of_macro([1.0, 1.0], [0.0, 0.0, 0.3]).unwrap();
//! assert!((p.v1[0] - 0.758).abs() < 5e-4 && (p.v1[1] - 0.653).abs() < 5e-4);
//! assert!((p.angle1_deg - 40.7).abs() < 0.1 && (p.angle2_deg + 49.3).abs() < 0.1);
//! ```
#![warn(missing_docs)]

pub mod affine;
pub mod energy;
mod error;
pub mod orientation;
pub mod output;
pub mod principal;
pub mod slack;
pub mod state;
pub mod stats;

pub use error::PostError;
pub use mikado_network::Mesh;
pub use state::{DeformedState, OwnedState, SegmentChains};

#[cfg(test)]
mod tests;
