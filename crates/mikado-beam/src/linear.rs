//! The thesis's incremental scheme: the linear Euler–Bernoulli stiffness (eqs. 3.11–3.15) rotated
//! to the current element angle.
//!
//! The original code (§3.2, last paragraph; App. A) assembles, at every time step, the linear
//! stiffness `S = Tᵀ Ŝ T` of each element with the *current* node-to-node length `l` (eq. 3.14)
//! and angle β (eq. 3.13), solves `A ΔU = ΔF` for the increment, and updates the geometry — no
//! equilibrium iterations. This module gives that `S` in mikado's DOF layout (plain rotations, not
//! `lφ`), so the solver can run the scheme and compare it with Newton on [`crate::corotational`]
//! at equal steps.
//!
//! In closed form, with `e = d/l` the unit current chord, `z = (−e_y, e_x)`, `b = [−e, 0, e, 0]`,
//! `r = [−z, 0, z, 0]`, `p_a = e₃ − r/l`, `p_b = e₆ − r/l`:
//! `S = (EA/l) b bᵀ + (EI/l)(4 p_a p_aᵀ + 2 p_a p_bᵀ + 2 p_b p_aᵀ + 4 p_b p_bᵀ)`.
//! At `u = 0` this equals the material tangent of the corotational element; it has no geometric
//! part, which is why the incremental scheme drifts from equilibrium at large rotations.

use crate::{BeamGeometry, Matrix6, Vector6};
use mikado_core::Section;

/// The linear stiffness `S = Tᵀ Ŝ T` (eqs. 3.11–3.15) of the element in its current
/// configuration: local stiffness of the current length `l = |d|` (eq. 3.14), rotated by the
/// current chord angle β (eq. 3.13), in the DOF layout `[ux_a, uy_a, θ_a, ux_b, uy_b, θ_b]` with
/// plain rotations (radians). Symmetric, positive semi-definite with the three rigid motions of
/// the current configuration in its null space.
///
/// Not validated (hot kernel): a collapsed chord gives non-finite entries.
pub fn linear_rotated(geometry: &BeamGeometry, section: &Section, u: &Vector6) -> Matrix6 {
    let (s0, c0) = geometry.angle.sin_cos();
    let l0 = geometry.length;
    let dx = l0 * c0 + u[3] - u[0];
    let dy = l0 * s0 + u[4] - u[1];
    let l = dx.hypot(dy);
    let inv_l = 1.0 / l;
    let (ex, ey) = (dx * inv_l, dy * inv_l);
    let b = Vector6::new(-ex, -ey, 0.0, ex, ey, 0.0);
    let g = Vector6::new(ey, -ex, 0.0, -ey, ex, 0.0) * inv_l;
    let mut pa = -g;
    pa[2] += 1.0;
    let mut pb = -g;
    pb[5] += 1.0;
    let ka = section.ea * inv_l;
    let kb = section.ei * inv_l;
    b * b.transpose() * ka
        + (pa * pa.transpose() * 4.0
            + (pa * pb.transpose() + pb * pa.transpose()) * 2.0
            + pb * pb.transpose() * 4.0)
            * kb
}

/// The internal force increment `Δf = S(u) Δu` of the incremental scheme, with `S` from
/// [`linear_rotated`] at the state `u` at the start of the increment.
pub fn linear_force_increment(
    geometry: &BeamGeometry,
    section: &Section,
    u: &Vector6,
    du: &Vector6,
) -> Vector6 {
    linear_rotated(geometry, section, u) * du
}
