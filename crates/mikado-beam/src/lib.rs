//! One corotational planar Euler–Bernoulli beam element (thesis §3.2, App. A).
//!
//! A filament of an actin network is a chain of these elements. The element is *pure*: it maps a
//! reference geometry ([`BeamGeometry`]), a [`Section`] (independent `EA` and `EI`) and the six
//! nodal DOFs to the strain energy (split into stretching and bending), the internal force and
//! the consistent tangent. It knows nothing of global numbering, boundary conditions or
//! periodicity, and it allocates nothing (nalgebra fixed-size types only).
//!
//! Two formulations are provided:
//!
//! * [`corotational`] (and [`energy`], [`local_state`]): the exact large-rotation element. The
//!   axial strain comes from the current chord, the end rotations are measured from the chord,
//!   and the local law is the linear Euler–Bernoulli stiffness of thesis eq. 3.11. Its force is
//!   the exact gradient of its energy and its tangent the exact Hessian (material plus geometric
//!   part), so Newton's method converges quadratically on it.
//! * [`linear_rotated`] and [`linear_force_increment`]: the thesis's own scheme, the linear
//!   stiffness `S = Tᵀ Ŝ T` of eqs. 3.11–3.15 rotated to the *current* element angle β, for an
//!   incremental update without equilibrium iterations (§3.2, last paragraph; App. A). It has no
//!   energy of its own; it exists to compare that scheme with the exact method at equal steps.
//!
//! # DOF layout and conventions
//! Local DOF vector `u = [ux_a, uy_a, θ_a, ux_b, uy_b, θ_b]`: displacements of the two end nodes
//! from their reference positions, and their total rotations θ in radians (counter-clockwise
//! positive, **not** multiplied by a length as in thesis eq. 3.3). The reference chord from `a` to
//! `b` is `l0 (cos α0, sin α0)`.
//! The internal force is `∂E/∂u` (the force the element exerts *on* the nodes is its negative),
//! and the tangent is `∂²E/∂u²`.
//!
//! The rotations are stored as plain angles because a node shared by elements of different
//! lengths (every crosslink of a network) has no single `l` to scale its rotation with; the
//! solver scales the assembled system instead (see `mikado-solve`).
//!
//! # Kinematics
//! With `d0 = l0 (cos α0, sin α0)` and the current chord `d = d0 + (u_b − u_a)` (displacement
//! parts only), the current length is `l = |d|` and the chord rotation ψ is the angle from `d0`
//! to `d`. ψ is defined up to `2πk`; the branch nearest to the mean nodal rotation
//! `(θ_a + θ_b)/2` is taken, so that a filament may roll up through a full circle and beyond
//! (total rotations past π) without a jump of `2π` in its local rotations. The local (deformation)
//! rotations are `φ_a = θ_a − ψ`, `φ_b = θ_b − ψ`.
//!
//! # Energy
//! * Stretching: `E_s = EA/(2 l0) (l − l0)²`, i.e. `l0 · EA ε²/2` with the engineering (Biot)
//!   strain of the chord `ε = (l − l0)/l0`; the axial force is `N = EA ε` (tension positive).
//!   This is eq. 3.11's `σ1 = (EA/l) ε1` with `ε1 = l − l0` measured on the rotated chord.
//! * Bending: `E_b = (EI/l0)(2φ_a² + 2φ_a φ_b + 2φ_b²)`, the cubic Hermite element: eq. 3.11's
//!   `½ [ε2 ε3] (E/l³)[[12I, 6I], [6I, 4I]] [ε2 ε3]ᵀ` with `ε2 = l0 φ_a`,
//!   `ε3 = l0 (φ_b − φ_a)`. The end moments are `M_a = ∂E_b/∂φ_a = (EI/l0)(4φ_a + 2φ_b)` and
//!   `M_b = (EI/l0)(2φ_a + 4φ_b)` (counter-clockwise positive, acting on the element).
//!
//! # Example
//! ```
//! use mikado_beam::{corotational, BeamGeometry, Vector6};
//! use mikado_core::Section;
//!
//! let geometry = BeamGeometry { length: 1.0, angle: 0.0 };
//! let section = Section::new(1.0, 1e-4).unwrap();
//! // Bend node b by a small rotation: only bending energy, force = the end moments.
//! let u = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1e-3);
//! let eval = corotational(&geometry, &section, &u);
//! assert_eq!(eval.energy_stretch, 0.0);
//! assert!((eval.energy_bend - 2e-4 * 1e-6).abs() < 1e-18);
//! assert!((eval.force[5] - 4e-4 * 1e-3).abs() < 1e-15);
//! ```
#![warn(missing_docs)]

use mikado_core::Section;
use nalgebra::{SMatrix, SVector};
use std::f64::consts::PI;

mod linear;

pub use linear::{linear_force_increment, linear_rotated};

/// 6-vector of element DOFs or forces.
pub type Vector6 = SVector<f64, 6>;
/// 6×6 element matrix.
pub type Matrix6 = SMatrix<f64, 6, 6>;

/// Reference geometry of an element: straight, stress-free chord.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamGeometry {
    /// Reference length `l0` (> 0).
    pub length: f64,
    /// Reference angle α0 of the chord from e1, radians.
    pub angle: f64,
}

impl BeamGeometry {
    /// A validated geometry: `length` finite and > 0, `angle` finite.
    pub fn new(length: f64, angle: f64) -> Result<Self, BeamError> {
        let g = BeamGeometry { length, angle };
        g.validate()?;
        Ok(g)
    }

    /// The geometry of the straight chord from point `a` to point `b`.
    pub fn from_points(a: [f64; 2], b: [f64; 2]) -> Result<Self, BeamError> {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        Self::new(dx.hypot(dy), dy.atan2(dx))
    }

    /// Checks that the length is finite and > 0 and the angle finite.
    pub fn validate(&self) -> Result<(), BeamError> {
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(BeamError::InvalidGeometry {
                field: "length",
                value: self.length,
            });
        }
        if !self.angle.is_finite() {
            return Err(BeamError::InvalidGeometry {
                field: "angle",
                value: self.angle,
            });
        }
        Ok(())
    }
}

/// Bad input to an element evaluation, or a state where the element is undefined.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BeamError {
    /// A field of the reference geometry is out of range.
    #[error("beam geometry: {field} = {value} is not allowed: length must be finite and > 0, angle finite")]
    InvalidGeometry {
        /// `length` or `angle`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A section stiffness is out of range.
    #[error("beam section: {0}")]
    InvalidSection(#[from] mikado_core::SectionError),
    /// A DOF is NaN or infinite.
    #[error("beam DOF u[{index}] = {value} is not finite")]
    NonFiniteDof {
        /// Position in `[ux_a, uy_a, θ_a, ux_b, uy_b, θ_b]`.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// The two nodes coincide (current chord length ≤ 1e-12 · l0): the chord direction, hence the
    /// corotational frame, is undefined.
    #[error("beam chord collapsed: current length {length} with reference length {reference}")]
    CollapsedChord {
        /// Current chord length `l`.
        length: f64,
        /// Reference length `l0`.
        reference: f64,
    },
}

/// Energy, internal force and tangent of one element at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamEval {
    /// Stretching part of the strain energy.
    pub energy_stretch: f64,
    /// Bending part of the strain energy.
    pub energy_bend: f64,
    /// Internal force `∂E/∂u`.
    pub force: Vector6,
    /// Consistent tangent `∂²E/∂u²` (material plus geometric part), symmetric.
    pub tangent: Matrix6,
}

impl BeamEval {
    /// Total strain energy.
    pub fn energy(&self) -> f64 {
        self.energy_stretch + self.energy_bend
    }
}

/// Strain energy of one element, split into its two parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamEnergy {
    /// Stretching part `EA/(2 l0)(l − l0)²`.
    pub stretch: f64,
    /// Bending part `(EI/l0)(2φ_a² + 2φ_a φ_b + 2φ_b²)`.
    pub bend: f64,
}

impl BeamEnergy {
    /// Total strain energy.
    pub fn total(&self) -> f64 {
        self.stretch + self.bend
    }
}

/// Local (corotated) quantities of one element, for post-processing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamLocal {
    /// Current chord length `l`.
    pub length: f64,
    /// Current chord angle from e1, `α0 + ψ`, radians (on the branch chosen for ψ).
    pub angle: f64,
    /// Chord rotation ψ from the reference chord, radians, on the branch nearest `(θ_a+θ_b)/2`.
    pub chord_rotation: f64,
    /// Engineering axial strain `ε = (l − l0)/l0`.
    pub strain: f64,
    /// Axial force `N = EA ε`, tension positive.
    pub axial_force: f64,
    /// Local rotation of end `a` from the chord, `φ_a = θ_a − ψ`.
    pub phi_a: f64,
    /// Local rotation of end `b` from the chord, `φ_b = θ_b − ψ`.
    pub phi_b: f64,
    /// End moment `M_a = (EI/l0)(4φ_a + 2φ_b)`, counter-clockwise positive, exerted on the
    /// element at `a` by the node.
    pub moment_a: f64,
    /// End moment `M_b = (EI/l0)(2φ_a + 4φ_b)`, counter-clockwise positive, exerted on the
    /// element at `b` by the node.
    pub moment_b: f64,
}

/// The corotational frame at a state: everything the energy, force and tangent are built from.
#[derive(Clone, Copy, Debug)]
struct Frame {
    /// Current chord `d`.
    dx: f64,
    dy: f64,
    /// Current length `l`.
    l: f64,
    /// Chord rotation ψ (branch-corrected).
    psi: f64,
    phi_a: f64,
    phi_b: f64,
}

#[inline]
fn frame(geometry: &BeamGeometry, u: &Vector6) -> Frame {
    let (s0, c0) = geometry.angle.sin_cos();
    let l0 = geometry.length;
    let (d0x, d0y) = (l0 * c0, l0 * s0);
    let dx = d0x + u[3] - u[0];
    let dy = d0y + u[4] - u[1];
    let l = dx.hypot(dy);
    // Angle from d0 to d in (−π, π], robust for any α0 (no difference of two atan2's).
    let psi0 = (d0x * dy - d0y * dx).atan2(d0x * dx + d0y * dy);
    // Branch nearest to the mean nodal rotation.
    let mean = 0.5 * (u[2] + u[5]);
    let k = ((mean - psi0) / (2.0 * PI)).round();
    let psi = psi0 + 2.0 * PI * k;
    Frame {
        dx,
        dy,
        l,
        psi,
        phi_a: u[2] - psi,
        phi_b: u[5] - psi,
    }
}

#[inline]
fn energy_from_frame(geometry: &BeamGeometry, section: &Section, f: &Frame) -> BeamEnergy {
    let l0 = geometry.length;
    let dl = f.l - l0;
    BeamEnergy {
        stretch: 0.5 * section.ea / l0 * dl * dl,
        bend: section.ei / l0 * 2.0 * (f.phi_a * f.phi_a + f.phi_a * f.phi_b + f.phi_b * f.phi_b),
    }
}

/// Corotational element: energy split, internal force `∂E/∂u` and consistent tangent `∂²E/∂u²`
/// at the local DOFs `u` (layout and formulas in the crate docs).
///
/// With `e = d/l` the unit chord and `z = (−e_y, e_x)` its normal, let
/// `b = [−e, 0, e, 0] = ∂l/∂u` and `r = [−z, 0, z, 0]`, so `∂ψ/∂u = r/l`,
/// `∂²l/∂u² = r rᵀ/l` and `∂²ψ/∂u² = −(b rᵀ + r bᵀ)/l²`. Then
///
/// * force `= N b + M_a e₃ + M_b e₆ − (M_a + M_b) r/l`,
/// * tangent `= (EA/l0) b bᵀ + (EI/l0) Σ_ij c_ij p_i p_jᵀ + (N/l) r rᵀ
///   + ((M_a + M_b)/l²)(b rᵀ + r bᵀ)`,
///
/// with `p_a = e₃ − r/l`, `p_b = e₆ − r/l`, `c = [[4, 2], [2, 4]]`. The first two terms are the
/// material part, the last two the geometric part.
///
/// The inputs are not validated here (this is the hot kernel): a collapsed chord (`l = 0`) gives
/// non-finite force and tangent. Use [`try_corotational`] at a boundary where the input is not
/// already known to be good.
pub fn corotational(geometry: &BeamGeometry, section: &Section, u: &Vector6) -> BeamEval {
    let l0 = geometry.length;
    let f = frame(geometry, u);
    let en = energy_from_frame(geometry, section, &f);
    let kb = section.ei / l0;
    let ka = section.ea / l0;
    let n = ka * (f.l - l0);
    let ma = kb * (4.0 * f.phi_a + 2.0 * f.phi_b);
    let mb = kb * (2.0 * f.phi_a + 4.0 * f.phi_b);
    let inv_l = 1.0 / f.l;
    let (ex, ey) = (f.dx * inv_l, f.dy * inv_l);
    // z = (−ey, ex).
    let b = Vector6::new(-ex, -ey, 0.0, ex, ey, 0.0);
    let r = Vector6::new(ey, -ex, 0.0, -ey, ex, 0.0);
    let g = r * inv_l; // ∂ψ/∂u
    let msum = ma + mb;

    let mut force = b * n - g * msum;
    force[2] += ma;
    force[5] += mb;

    // Expanding Σ c_ij p_i p_jᵀ with p_a = e₃ − g, p_b = e₆ − g, g = r/l and w = e₃ + e₆:
    //   (EI/l0)[C on (θ_a, θ_b)] − (6EI/(l0 l))(w rᵀ + r wᵀ) + (12EI/(l0 l²)) r rᵀ,
    // so the tangent is a few symmetric rank-one/two terms in b, r, w:
    //   ka b bᵀ + crr r rᵀ + cbr (b rᵀ + r bᵀ) − cwr (w rᵀ + r wᵀ) + kb C.
    let crr = (n + 12.0 * kb * inv_l) * inv_l;
    let cbr = msum * inv_l * inv_l;
    let cwr = 6.0 * kb * inv_l;
    let mut tangent = Matrix6::zeros();
    for j in 0..6 {
        let (bj, rj) = (b[j], r[j]);
        let wj = if j == 2 || j == 5 { 1.0 } else { 0.0 };
        for i in j..6 {
            let (bi, ri) = (b[i], r[i]);
            let wi = if i == 2 || i == 5 { 1.0 } else { 0.0 };
            let v = ka * bi * bj + crr * ri * rj + cbr * (bi * rj + ri * bj)
                - cwr * (wi * rj + ri * wj);
            tangent[(i, j)] = v;
            tangent[(j, i)] = v;
        }
    }
    tangent[(2, 2)] += 4.0 * kb;
    tangent[(5, 5)] += 4.0 * kb;
    tangent[(2, 5)] += 2.0 * kb;
    tangent[(5, 2)] += 2.0 * kb;

    BeamEval {
        energy_stretch: en.stretch,
        energy_bend: en.bend,
        force,
        tangent,
    }
}

/// [`corotational`] with its input checked: the geometry and section valid, the DOFs finite and
/// the current chord not collapsed (`l > 1e-12 l0`).
pub fn try_corotational(
    geometry: &BeamGeometry,
    section: &Section,
    u: &Vector6,
) -> Result<BeamEval, BeamError> {
    check(geometry, section, u)?;
    Ok(corotational(geometry, section, u))
}

fn check(geometry: &BeamGeometry, section: &Section, u: &Vector6) -> Result<(), BeamError> {
    geometry.validate()?;
    section.validate()?;
    if let Some((index, &value)) = u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(BeamError::NonFiniteDof { index, value });
    }
    let f = frame(geometry, u);
    if f.l <= 1e-12 * geometry.length {
        return Err(BeamError::CollapsedChord {
            length: f.l,
            reference: geometry.length,
        });
    }
    Ok(())
}

/// Strain energy only (for line searches): the same value as [`corotational`]`(..).energy()`,
/// at a fraction of the cost. Finite for any finite input, including a collapsed chord.
pub fn energy(geometry: &BeamGeometry, section: &Section, u: &Vector6) -> BeamEnergy {
    energy_from_frame(geometry, section, &frame(geometry, u))
}

/// Local quantities (length, strain, axial force, chord rotation, end rotations and moments) for
/// post-processing. Conventions in [`BeamLocal`].
pub fn local_state(geometry: &BeamGeometry, section: &Section, u: &Vector6) -> BeamLocal {
    let l0 = geometry.length;
    let f = frame(geometry, u);
    let kb = section.ei / l0;
    let strain = (f.l - l0) / l0;
    BeamLocal {
        length: f.l,
        angle: geometry.angle + f.psi,
        chord_rotation: f.psi,
        strain,
        axial_force: section.ea * strain,
        phi_a: f.phi_a,
        phi_b: f.phi_b,
        moment_a: kb * (4.0 * f.phi_a + 2.0 * f.phi_b),
        moment_b: kb * (2.0 * f.phi_a + 4.0 * f.phi_b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_field() {
        let e = BeamGeometry::new(0.0, 0.0).unwrap_err();
        assert!(e.to_string().contains("length"));
        let e = BeamGeometry::new(1.0, f64::NAN).unwrap_err();
        assert!(e.to_string().contains("angle"));
        let g = BeamGeometry::new(1.0, 0.3).unwrap();
        let s = Section { ea: 1.0, ei: -1.0 };
        assert!(matches!(
            try_corotational(&g, &s, &Vector6::zeros()),
            Err(BeamError::InvalidSection(_))
        ));
        let s = Section::new(1.0, 1.0).unwrap();
        let mut u = Vector6::zeros();
        u[4] = f64::INFINITY;
        assert!(matches!(
            try_corotational(&g, &s, &u),
            Err(BeamError::NonFiniteDof { index: 4, .. })
        ));
        // Move b onto a.
        let (sn, cs) = g.angle.sin_cos();
        let u = Vector6::new(0.0, 0.0, 0.0, -cs, -sn, 0.0);
        assert!(matches!(
            try_corotational(&g, &s, &u),
            Err(BeamError::CollapsedChord { .. })
        ));
        assert!(energy(&g, &s, &u).total().is_finite());
    }

    #[test]
    fn from_points_gives_length_and_angle() {
        let g = BeamGeometry::from_points([1.0, 1.0], [0.0, 0.0]).unwrap();
        assert!((g.length - 2f64.sqrt()).abs() < 1e-15);
        assert!((g.angle + 0.75 * PI).abs() < 1e-15);
    }

    #[test]
    fn full_circle_roll_up_keeps_local_rotations_small() {
        // Both ends rotated by 2π + small bend, chord unchanged: ψ must be taken as 2π.
        let g = BeamGeometry::new(1.0, 0.0).unwrap();
        let s = Section::new(1.0, 1.0).unwrap();
        let u = Vector6::new(0.0, 0.0, 2.0 * PI - 0.01, 0.0, 0.0, 2.0 * PI + 0.01);
        let loc = local_state(&g, &s, &u);
        assert!((loc.chord_rotation - 2.0 * PI).abs() < 1e-14);
        assert!((loc.phi_a + 0.01).abs() < 1e-13 && (loc.phi_b - 0.01).abs() < 1e-13);
    }
}
