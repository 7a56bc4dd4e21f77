//! One corotational planar Euler–Bernoulli beam element (thesis §3.2, App. A).
//!
//! (Being written: see issue 3.) The public contract below is fixed; `mikado-rve` and the
//! facade build on it.
//!
//! # DOF layout and conventions
//! Local DOF vector `u = [ux_a, uy_a, θ_a, ux_b, uy_b, θ_b]`: displacements of the two end nodes
//! from their reference positions, and their total rotations θ in radians (counter-clockwise
//! positive, **not** multiplied by a length as in thesis eq. 3.3). The reference chord from `a` to
//! `b` is `l0 (cos α0, sin α0)`.
//! The internal force is `∂E/∂u` (the force the element exerts *on* the nodes is its negative),
//! and the tangent is `∂²E/∂u²`.
#![warn(missing_docs)]

use mikado_core::Section;
use nalgebra::{SMatrix, SVector};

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

/// Corotational element (being written, issue 3): energy split, internal force and consistent
/// tangent at the local DOFs `u` (layout in the crate docs).
pub fn corotational(geometry: &BeamGeometry, section: &Section, u: &Vector6) -> BeamEval {
    let _ = (geometry, section, u);
    todo!("issue 3: corotational beam kernel")
}
