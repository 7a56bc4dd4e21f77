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
//! * Stretching: `E_s = l0 · EA ε²/2`, with the axial force `N = EA ε` (tension positive) and
//!   the axial strain (see [`AxialStrain`]; the default is the last below), e.g.
//!   `ε = (l − l0)/l0 + (2φ_a² − φ_a φ_b + 2φ_b²)/30`: the engineering (Biot) strain of the chord
//!   plus the *bowing* term, the element mean of `½ w'²` for the cubic local deflection `w` with
//!   end slopes φ_a, φ_b (Crisfield's "shallow-arch" local strain). Without the bowing term
//!   (`AxialStrain::Chord`, `E_s = EA/(2 l0)(l − l0)²`) a bent inextensible element would see its
//!   chord shorten and carry a spurious compression, and its geometric stiffness would be the
//!   string term `N/l` alone: buckling loads come out 5% (pinned) and 22% (clamped) high with 4
//!   elements, against 0.05% and 0.75% with the bowing term, which reproduces the consistent
//!   geometric stiffness of the cubic element. Both measures agree to first order, so the linear
//!   limit (eq. 3.11's `σ1 = (EA/l) ε1`) is the same.
//!
//!   **The default is `AxialStrain::ArcLength`**, `ε = (l/l0) A − 1` with
//!   `A = ∫₀¹ √(1 + w'²) dξ` the arc length of the same cubic per unit chord: equal to the bowing
//!   measure to second order (same geometric stiffness and buckling loads), but bounded in the
//!   way the chord may shorten. With the quadratic bowing term an element bent to `|φ| ≈ 2.4`
//!   folds its chord to zero at no stretching cost, a hairpin where the chord angle is undefined;
//!   in dense networks under large shear (ρ̄ = 38, Γ ≳ 0.3, free box) such elements appeared and
//!   Newton broke down. The arc length needs `|φ| ≈ 5` for a chord of a third of `l0`. On the
//!   large-deflection cantilever its worst tip error is smaller on every mesh tested.
//! * Bending: `E_b = (EI/l0)(2φ_a² + 2φ_a φ_b + 2φ_b²)`, the cubic Hermite element: eq. 3.11's
//!   `½ [ε2 ε3] (E/l³)[[12I, 6I], [6I, 4I]] [ε2 ε3]ᵀ` with `ε2 = l0 φ_a`,
//!   `ε3 = l0 (φ_b − φ_a)`. The bending moments are `M_a = ∂E_b/∂φ_a = (EI/l0)(4φ_a + 2φ_b)` and
//!   `M_b = (EI/l0)(2φ_a + 4φ_b)` (counter-clockwise positive, acting on the element).
//!
//! # Example
//! ```
//! use mikado_beam::{corotational, BeamGeometry, Vector6};
//! use mikado_core::Section;
//!
//! let geometry = BeamGeometry { length: 1.0, angle: 0.0, branch: None };
//! let section = Section::new(1.0, 1e-4).unwrap();
//! // Bend node b by a small rotation φ_b = 1e-3: bending energy 2 (EI/l0) φ_b², end moments
//! // M_b = 4 (EI/l0) φ_b and M_a = 2 (EI/l0) φ_b; the stretching energy is of order φ⁴.
//! let u = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1e-3);
//! let eval = corotational(&geometry, &section, &u);
//! assert!((eval.energy_bend - 2e-4 * 1e-6).abs() < 1e-18);
//! assert!(eval.energy_stretch < 1e-14);
//! assert!((eval.force[5] - 4e-4 * 1e-3).abs() < 1e-10);
//! assert!((eval.force[2] - 2e-4 * 1e-3).abs() < 1e-10);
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
    /// Which branch of the chord rotation ψ (defined modulo 2π) is taken: the one nearest
    /// `(θ_a + θ_b)/2 − branch`, i.e. the one that makes the mean local end rotation
    /// `(φ_a + φ_b)/2` nearest this value (radians); `None` is 0. The energy is smooth in `u`
    /// except where the chosen branch jumps, where `(φ_a + φ_b)/2` is π from this value: with 0,
    /// an element whose ends both turn π from its chord (a half-circle), which the networks at
    /// l_b = 1e-4 reach. With the mean local rotation of the last converged state
    /// (`NetworkProblem::update_branches`) that takes a change of π within one load step, while
    /// an element that spins as a whole (nodes and chord together) keeps its branch as before.
    /// Not part of the reference state: a state's energy is the same for any value that
    /// selects the same branch.
    pub branch: Option<f64>,
}

impl BeamGeometry {
    /// A validated geometry: `length` finite and > 0, `angle` finite.
    pub fn new(length: f64, angle: f64) -> Result<Self, BeamError> {
        let g = BeamGeometry {
            length,
            angle,
            branch: None,
        };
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

/// What the element kernels read of an element's reference state: its [`BeamGeometry`] and the
/// reference chord `d0 = l0 (cos α0, sin α0)` (units of length).
///
/// [`BeamGeometry`] computes `d0` on every call (one `sin_cos`); [`PreparedGeometry`] holds it,
/// computed once, for a problem that evaluates the same element many times (every Newton
/// iteration and line-search trial). Both give bit-identical results in every kernel.
pub trait Reference {
    /// The reference geometry (length, angle, branch hint).
    fn geometry(&self) -> &BeamGeometry;
    /// The reference chord `d0 = l0 (cos α0, sin α0)`.
    fn reference_chord(&self) -> [f64; 2];
}

impl BeamGeometry {
    /// The reference chord `d0 = l0 (cos α0, sin α0)` (units of length).
    #[inline]
    pub fn chord(&self) -> [f64; 2] {
        let (s0, c0) = self.angle.sin_cos();
        [self.length * c0, self.length * s0]
    }
}

impl Reference for BeamGeometry {
    #[inline]
    fn geometry(&self) -> &BeamGeometry {
        self
    }
    #[inline]
    fn reference_chord(&self) -> [f64; 2] {
        self.chord()
    }
}

/// A [`BeamGeometry`] with its reference chord [`BeamGeometry::chord`] computed once: the
/// element of a problem that is evaluated many times. Only the branch hint may change
/// ([`PreparedGeometry::set_branch`]); length and angle are fixed with the chord.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedGeometry {
    geometry: BeamGeometry,
    chord: [f64; 2],
}

impl PreparedGeometry {
    /// Prepares `geometry` (no validation: see [`BeamGeometry::validate`]).
    pub fn new(geometry: BeamGeometry) -> Self {
        Self {
            chord: geometry.chord(),
            geometry,
        }
    }

    /// The geometry it was prepared from, with the current branch hint.
    #[inline]
    pub fn geometry(&self) -> &BeamGeometry {
        &self.geometry
    }

    /// Sets the branch hint ([`BeamGeometry::branch`]).
    #[inline]
    pub fn set_branch(&mut self, branch: Option<f64>) {
        self.geometry.branch = branch;
    }
}

impl Reference for PreparedGeometry {
    #[inline]
    fn geometry(&self) -> &BeamGeometry {
        &self.geometry
    }
    #[inline]
    fn reference_chord(&self) -> [f64; 2] {
        self.chord
    }
}

/// Bad input to an element evaluation, or a state where the element is undefined.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BeamError {
    /// A field of the reference geometry is out of range.
    #[error("beam geometry: {field} = {value:?} is not allowed: length must be finite and > 0, angle finite")]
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
    #[error("beam DOF u[{index}] = {value:?} is not finite")]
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
    /// Stretching part `l0 EA ε²/2` (ε of the chosen [`AxialStrain`]).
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

/// The axial strain measure of the element (see the crate docs, "Energy").
///
/// Names in scene files and on the command line (serde, [`AxialStrain::name`],
/// [`FromStr`](std::str::FromStr)): `chord`, `bowing` ([`AxialStrain::ChordWithBowing`]) and
/// `arc-length`.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum AxialStrain {
    /// `ε = (l − l0)/l0 + (2φ_a² − φ_a φ_b + 2φ_b²)/30`: the chord strain plus the bowing term
    /// (the mean of `½ w'²` over the cubic local deflection). Its geometric stiffness is the
    /// consistent one of the cubic element, so buckling loads and post-buckling paths are
    /// accurate with few elements, and a bent inextensible element carries no spurious axial
    /// force; but see [`AxialStrain::ArcLength`] (the default) for why it is not the default.
    #[serde(rename = "bowing")]
    ChordWithBowing,
    /// `ε = (l − l0)/l0`, the strain of the chord alone, so `E_s = EA/(2 l0)(l − l0)²`. Its
    /// geometric stiffness is the string term `N/l` only, which overestimates buckling loads
    /// (5% for a pinned column with 4 elements, 22% for a clamped one). The measure of
    /// corotational frame codes (a corotational `elasticBeamColumn`: with one element per
    /// segment mikado is then the same discretisation), named `chord`.
    Chord,
    /// `ε = (l/l0) A(φ_a, φ_b) − 1` with `A = ∫₀¹ √(1 + w'²) dξ` the arc length of the cubic
    /// local deflection per unit chord (6-point Gauss–Legendre quadrature; `w'` as in the bowing
    /// term). It equals [`AxialStrain::ChordWithBowing`] to second order in `φ` (same geometric
    /// stiffness, so the same buckling loads), but the quadratic bowing term lets an element bent
    /// to `|φ| ≈ 2.4` fold its chord to zero length at no stretching cost (a hairpin a cubic
    /// cannot represent, where the chord angle is undefined), while the arc length keeps
    /// growing like `|φ|` and needs `|φ| ≈ 5` for a chord of a third of `l0`. The default.
    #[default]
    ArcLength,
}

impl AxialStrain {
    /// Every measure, in the order of the docs.
    pub const ALL: [AxialStrain; 3] = [
        AxialStrain::ChordWithBowing,
        AxialStrain::Chord,
        AxialStrain::ArcLength,
    ];

    /// The name used in scene files and on the command line: `bowing`, `chord`, `arc-length`.
    pub fn name(self) -> &'static str {
        match self {
            AxialStrain::ChordWithBowing => "bowing",
            AxialStrain::Chord => "chord",
            AxialStrain::ArcLength => "arc-length",
        }
    }

    #[inline]
    fn bowing(self) -> f64 {
        match self {
            AxialStrain::ChordWithBowing => 1.0,
            AxialStrain::Chord | AxialStrain::ArcLength => 0.0,
        }
    }
}

impl std::str::FromStr for AxialStrain {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        AxialStrain::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("axial strain `{s}` is not one of: chord, bowing, arc-length"))
    }
}

/// Gauss–Legendre points and weights on [0, 1] (6 points: exact for polynomials of degree 11, so
/// for the small-slope limit `½ w'²` of degree 4 exactly).
const GAUSS6: [(f64, f64); 6] = [
    (0.033_765_242_898_423_99, 0.085_662_246_189_585_17),
    (0.169_395_306_766_867_74, 0.180_380_786_524_069_3),
    (0.380_690_406_958_401_5, 0.233_956_967_286_345_5),
    (0.619_309_593_041_598_5, 0.233_956_967_286_345_5),
    (0.830_604_693_233_132_3, 0.180_380_786_524_069_3),
    (0.966_234_757_101_576, 0.085_662_246_189_585_17),
];

/// `A − 1`, `∂A/∂φ` and `∂²A/∂φ²` of the arc-length factor `A = ∫₀¹ √(1 + w'²) dξ` with
/// `w'(ξ) = φ_a (1 − ξ)(1 − 3ξ) + φ_b ξ(3ξ − 2)`. `A − 1` is summed as `w'²/(√(1+w'²) + 1)`,
/// without cancellation.
/// At the Gauss point `ξ`: the slope shape functions `p_a = ∂w'/∂φ_a`, `p_b = ∂w'/∂φ_b`, the
/// slope `w'` and `√(1 + w'²)`.
#[inline]
fn arc_point(xi: f64, phi_a: f64, phi_b: f64) -> (f64, f64, f64, f64) {
    let pa = (1.0 - xi) * (1.0 - 3.0 * xi);
    let pb = xi * (3.0 * xi - 2.0);
    let sl = phi_a * pa + phi_b * pb;
    (pa, pb, sl, (1.0 + sl * sl).sqrt())
}

#[inline]
fn arc_factor(phi_a: f64, phi_b: f64) -> (f64, [f64; 2], [[f64; 2]; 3]) {
    let mut am1 = 0.0;
    let mut d = [0.0; 2];
    // Upper triangle: [aa, ab], [bb, -], stored as [[aa, ab], [bb, 0], [0, 0]] for clarity.
    let mut h = [[0.0; 2]; 3];
    for &(xi, w) in &GAUSS6 {
        let (pa, pb, sl, root) = arc_point(xi, phi_a, phi_b);
        am1 += w * sl * sl / (root + 1.0);
        let inv = 1.0 / root;
        let g = w * sl * inv;
        d[0] += g * pa;
        d[1] += g * pb;
        let c = w * (inv * inv * inv);
        h[0][0] += c * pa * pa;
        h[0][1] += c * pa * pb;
        h[1][0] += c * pb * pb;
    }
    (am1, d, h)
}

/// Local (corotated) quantities of one element, for post-processing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamLocal {
    /// Current chord length `l`.
    pub length: f64,
    /// Current chord angle from e1, `α0 + ψ`, radians (on the branch chosen for ψ).
    pub angle: f64,
    /// Chord rotation ψ from the reference chord, radians, on the branch chosen by
    /// [`BeamGeometry::branch`] (default: nearest `(θ_a+θ_b)/2`).
    pub chord_rotation: f64,
    /// Axial strain ε of the chosen [`AxialStrain`] measure.
    pub strain: f64,
    /// Axial force `N = EA ε`, tension positive.
    pub axial_force: f64,
    /// Local rotation of end `a` from the chord, `φ_a = θ_a − ψ`.
    pub phi_a: f64,
    /// Local rotation of end `b` from the chord, `φ_b = θ_b − ψ`.
    pub phi_b: f64,
    /// Bending moment at end `a`, `M_a = (EI/l0)(4φ_a + 2φ_b)`, counter-clockwise positive,
    /// exerted on the element at `a` by the node (the `∂E_b/∂φ_a` of the bending energy alone).
    pub moment_a: f64,
    /// Bending moment at end `b`, `M_b = (EI/l0)(2φ_a + 4φ_b)`, counter-clockwise positive,
    /// exerted on the element at `b` by the node.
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
    /// Chord strain `(l − l0)/l0`.
    chord_strain: f64,
}

#[inline]
fn frame<G: Reference + ?Sized>(reference: &G, u: &Vector6) -> Frame {
    let geometry = reference.geometry();
    let l0 = geometry.length;
    let [d0x, d0y] = reference.reference_chord();
    let dx = d0x + u[3] - u[0];
    let dy = d0y + u[4] - u[1];
    // A plain square root: chords are O(l0), far from overflow or underflow (what `hypot`
    // guards against at several times the cost).
    let l = (dx * dx + dy * dy).sqrt();
    // (l − l0)/l0 without the cancellation of l − l0: with Δ = u_b − u_a,
    // l² − l0² = Δ·(2 d0 + Δ), so the strain keeps its relative accuracy when it is small
    // (stiff EA), instead of carrying an absolute round-off ε_mach.
    let (ddx, ddy) = (u[3] - u[0], u[4] - u[1]);
    let chord_strain = (ddx * (2.0 * d0x + ddx) + ddy * (2.0 * d0y + ddy)) / (l0 * (l + l0));
    // Angle from d0 to d in (−π, π], robust for any α0 (no difference of two atan2's). The
    // pure-Rust `libm` atan2 (musl's, error below 1 ulp) rather than the platform's: it does
    // not vary with the platform's libm, and against glibc's it takes 15 instead of 21 ns per
    // call (a micro-benchmark on this project's machine); it was the kernel's costliest call.
    let psi0 = libm::atan2(d0x * dy - d0y * dx, d0x * dx + d0y * dy);
    // The branch that puts the mean local rotation nearest the hint (0: ψ nearest the mean
    // nodal rotation).
    let centre = 0.5 * (u[2] + u[5]) - geometry.branch.unwrap_or(0.0);
    // |centre − ψ0| < 3 < π: the quotient is below 0.48 and rounds to 0 (the common case; the
    // same value as the general branch, without its `round` call).
    let psi = if (centre - psi0).abs() < 3.0 {
        psi0
    } else {
        psi0 + 2.0 * PI * ((centre - psi0) / (2.0 * PI)).round()
    };
    Frame {
        dx,
        dy,
        l,
        psi,
        phi_a: u[2] - psi,
        phi_b: u[5] - psi,
        chord_strain,
    }
}

/// `A − 1` alone, with the same arithmetic as [`arc_factor`] (bit-identical), for the energy.
#[inline]
fn arc_excess(phi_a: f64, phi_b: f64) -> f64 {
    let mut am1 = 0.0;
    for &(xi, w) in &GAUSS6 {
        let (_, _, sl, root) = arc_point(xi, phi_a, phi_b);
        am1 += w * sl * sl / (root + 1.0);
    }
    am1
}

#[inline]
fn strain_of(f: &Frame, measure: AxialStrain) -> f64 {
    let (a, b) = (f.phi_a, f.phi_b);
    if measure == AxialStrain::ArcLength {
        let am1 = arc_excess(a, b);
        // (l/l0) A − 1 = cs + (1 + cs)(A − 1).
        return f.chord_strain + (1.0 + f.chord_strain) * am1;
    }
    f.chord_strain + measure.bowing() * (2.0 * a * a - a * b + 2.0 * b * b) / 30.0
}

/// The energy gradient of the [`AxialStrain::ArcLength`] element in `z = (l, φ_a, φ_b)` and the
/// pieces of the chain rule to the local DOFs, shared by [`corotational_arc`] and
/// [`force_with`] so that both give bit-identical forces.
///
/// The strain depends on `u` only through the chord increment `Δ = u_b − u_a` and the two
/// rotations; in the chord frame (`e = d/l` along, `n = (−e_y, e_x)` across) `∂l/∂Δ = e` and
/// `∂ψ/∂Δ = n/l`, so `∂z/∂(Δ_e, Δ_n, θ_a, θ_b) = [[1, 0, 0, 0], [0, −1/l, 1, 0], [0, −1/l, 0, 1]]`:
/// the force and tangent are formed in these four coordinates and rotated back (the rows of
/// `u_a` are those of `u_b` negated).
struct ArcGradient {
    /// `ε`, `λ = l/l0`, `A − 1`, `∂A/∂φ`, `∂²A/∂φ²` (upper triangle as in [`arc_factor`]).
    eps: f64,
    lam: f64,
    am1: f64,
    da: [f64; 2],
    dda: [[f64; 2]; 3],
    /// `∂E/∂z`.
    gz: [f64; 3],
    inv_l: f64,
    /// Unit chord `e`.
    ex: f64,
    ey: f64,
    force: Vector6,
}

#[inline]
fn arc_gradient(geometry: &BeamGeometry, section: &Section, f: &Frame) -> ArcGradient {
    let l0 = geometry.length;
    let (pa_, pb_) = (f.phi_a, f.phi_b);
    let (am1, da, dda) = arc_factor(pa_, pb_);
    let lam = 1.0 + f.chord_strain;
    let eps = f.chord_strain + lam * am1;
    let kb = section.ei / l0;
    let ka = section.ea * l0;
    let ez = [(1.0 + am1) / l0, lam * da[0], lam * da[1]];
    let bend_g = [
        0.0,
        kb * (4.0 * pa_ + 2.0 * pb_),
        kb * (2.0 * pa_ + 4.0 * pb_),
    ];
    let mut gz = [0.0; 3];
    for p in 0..3 {
        gz[p] = ka * eps * ez[p] + bend_g[p];
    }
    let inv_l = 1.0 / f.l;
    let (ex, ey) = (f.dx * inv_l, f.dy * inv_l);
    // Local force (along, across); global Δ part = e f_e + n f_n.
    let fe = gz[0];
    let fn_ = -(gz[1] + gz[2]) * inv_l;
    let (fx, fy) = (ex * fe - ey * fn_, ey * fe + ex * fn_);
    let force = Vector6::new(-fx, -fy, gz[1], fx, fy, gz[2]);
    ArcGradient {
        eps,
        lam,
        am1,
        da,
        dda,
        gz,
        inv_l,
        ex,
        ey,
        force,
    }
}

/// Energy split of the arc-length element from its strain `ε` (the arithmetic of
/// [`energy_from_frame`], bit-identical to it).
#[inline]
fn arc_energy(l0: f64, section: &Section, f: &Frame, eps: f64) -> BeamEnergy {
    BeamEnergy {
        stretch: 0.5 * section.ea * l0 * eps * eps,
        bend: section.ei / l0 * 2.0 * (f.phi_a * f.phi_a + f.phi_a * f.phi_b + f.phi_b * f.phi_b),
    }
}

/// The corotational element with [`AxialStrain::ArcLength`]. With `z = (l, φ_a, φ_b)`,
/// `E(z) = ½ EA l0 ε² + (EI/l0)(2φ_a² + 2φ_aφ_b + 2φ_b²)`, `ε = (l/l0) A(φ) − 1`; the chain rule
/// through `∂l/∂u = b`, `∂φ_{a,b}/∂u = e_{3,6} − r/l`, `∂²l/∂u² = r rᵀ/l` and
/// `∂²φ/∂u² = (b rᵀ + r bᵀ)/l²` gives the force `Jᵀ ∂E/∂z` and the tangent
/// `Jᵀ (∂²E/∂z²) J + E_l r rᵀ/l + (E_{φa} + E_{φb})(b rᵀ + r bᵀ)/l²`, formed in the chord frame
/// (see [`ArcGradient`]).
fn corotational_arc(geometry: &BeamGeometry, section: &Section, f: &Frame) -> BeamEval {
    let l0 = geometry.length;
    let ag = arc_gradient(geometry, section, f);
    let (eps, lam, am1, da, dda) = (ag.eps, ag.lam, ag.am1, ag.da, ag.dda);
    let kb = section.ei / l0;
    let ka = section.ea * l0;
    // ε_z and ε_zz.
    let ez = [(1.0 + am1) / l0, lam * da[0], lam * da[1]];
    let ezz = [
        [0.0, da[0] / l0, da[1] / l0],
        [da[0] / l0, lam * dda[0][0], lam * dda[0][1]],
        [da[1] / l0, lam * dda[0][1], lam * dda[1][0]],
    ];
    let bend_h = [
        [0.0, 0.0, 0.0],
        [0.0, 4.0 * kb, 2.0 * kb],
        [0.0, 2.0 * kb, 4.0 * kb],
    ];
    let mut hz = [[0.0; 3]; 3];
    for p in 0..3 {
        for q in p..3 {
            hz[p][q] = ka * (ez[p] * ez[q] + eps * ezz[p][q]) + bend_h[p][q];
        }
    }
    let (gz, s) = (ag.gz, ag.inv_l);
    // Local tangent in (Δ_e, Δ_n, θ_a, θ_b): Jᵀ hz J plus the geometric terms
    // E_l/l on (n, n) and (E_φa + E_φb)/l² on (e, n).
    let crr = gz[0] * s;
    let cbr = (gz[1] + gz[2]) * s * s;
    let kee = hz[0][0];
    let ken = -s * (hz[0][1] + hz[0][2]) + cbr;
    let knn = s * s * (hz[1][1] + 2.0 * hz[1][2] + hz[2][2]) + crr;
    let (kea, keb) = (hz[0][1], hz[0][2]);
    let kna = -s * (hz[1][1] + hz[1][2]);
    let knb = -s * (hz[1][2] + hz[2][2]);
    // Rotate the Δ rows to global axes: Q = [e n], K_ΔΔ = Q T Qᵀ, K_Δθ = Q t.
    let (ex, ey) = (ag.ex, ag.ey);
    let (nx, ny) = (-ey, ex);
    // T Qᵀ columns, then Q (T Qᵀ).
    let (t0x, t0y) = (kee * ex + ken * nx, kee * ey + ken * ny);
    let (t1x, t1y) = (ken * ex + knn * nx, ken * ey + knn * ny);
    let kxx = ex * t0x + nx * t1x;
    let kxy = ex * t0y + nx * t1y;
    let kyy = ey * t0y + ny * t1y;
    let (kxa, kya) = (ex * kea + nx * kna, ey * kea + ny * kna);
    let (kxb, kyb) = (ex * keb + nx * knb, ey * keb + ny * knb);
    let tangent = Matrix6::new(
        kxx, kxy, -kxa, -kxx, -kxy, -kxb, //
        kxy, kyy, -kya, -kxy, -kyy, -kyb, //
        -kxa, -kya, hz[1][1], kxa, kya, hz[1][2], //
        -kxx, -kxy, kxa, kxx, kxy, kxb, //
        -kxy, -kyy, kya, kxy, kyy, kyb, //
        -kxb, -kyb, hz[1][2], kxb, kyb, hz[2][2],
    );
    let en = arc_energy(l0, section, f, eps);
    BeamEval {
        energy_stretch: en.stretch,
        energy_bend: en.bend,
        force: ag.force,
        tangent,
    }
}

/// Energy and internal force of one element, without the tangent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamForce {
    /// Stretching part of the strain energy.
    pub energy_stretch: f64,
    /// Bending part of the strain energy.
    pub energy_bend: f64,
    /// Internal force `∂E/∂u`.
    pub force: Vector6,
}

impl BeamForce {
    /// Total strain energy.
    pub fn energy(&self) -> f64 {
        self.energy_stretch + self.energy_bend
    }
}

/// Energy and internal force only (for gradient assemblies: line-search trials and
/// corrections), bit-identical to the corresponding parts of [`corotational_with`]; with the
/// arc-length measure it skips the tangent (about half the kernel's cost).
#[inline]
pub fn force_with<G: Reference + ?Sized>(
    reference: &G,
    section: &Section,
    u: &Vector6,
    measure: AxialStrain,
) -> BeamForce {
    if measure == AxialStrain::ArcLength {
        let f = frame(reference, u);
        let geometry = reference.geometry();
        let ag = arc_gradient(geometry, section, &f);
        let en = arc_energy(geometry.length, section, &f, ag.eps);
        return BeamForce {
            energy_stretch: en.stretch,
            energy_bend: en.bend,
            force: ag.force,
        };
    }
    let ev = corotational_with(reference, section, u, measure);
    BeamForce {
        energy_stretch: ev.energy_stretch,
        energy_bend: ev.energy_bend,
        force: ev.force,
    }
}

/// [`force_with`] with the default measure.
#[inline]
pub fn force<G: Reference + ?Sized>(reference: &G, section: &Section, u: &Vector6) -> BeamForce {
    force_with(reference, section, u, AxialStrain::default())
}

#[inline]
fn energy_from_frame(
    geometry: &BeamGeometry,
    section: &Section,
    f: &Frame,
    measure: AxialStrain,
) -> BeamEnergy {
    let l0 = geometry.length;
    let eps = strain_of(f, measure);
    BeamEnergy {
        stretch: 0.5 * section.ea * l0 * eps * eps,
        bend: section.ei / l0 * 2.0 * (f.phi_a * f.phi_a + f.phi_a * f.phi_b + f.phi_b * f.phi_b),
    }
}

/// Corotational element with the default strain measure ([`AxialStrain::ArcLength`]):
/// energy split, internal force `∂E/∂u` and consistent tangent `∂²E/∂u²` at the local DOFs `u`
/// (layout and formulas in the crate docs; derivation in [`corotational_with`]).
///
/// The inputs are not validated here (this is the hot kernel): a collapsed chord (`l = 0`) gives
/// non-finite force and tangent. Use [`try_corotational`] at a boundary where the input is not
/// already known to be good.
#[inline]
pub fn corotational<G: Reference + ?Sized>(
    reference: &G,
    section: &Section,
    u: &Vector6,
) -> BeamEval {
    corotational_with(reference, section, u, AxialStrain::default())
}

/// Corotational element with a chosen axial strain measure.
///
/// With `e = d/l` the unit chord and `z = (−e_y, e_x)` its normal, let
/// `b = [−e, 0, e, 0] = ∂l/∂u` and `r = [−z, 0, z, 0]`, so `∂ψ/∂u = g = r/l`,
/// `∂²l/∂u² = r rᵀ/l` and `∂²ψ/∂u² = −(b rᵀ + r bᵀ)/l²`; `∂φ_a/∂u = p_a = e₃ − g`,
/// `∂φ_b/∂u = p_b = e₆ − g`. With the bowing factor `β = (2φ_a² − φ_aφ_b + 2φ_b²)/30` (zero for
/// [`AxialStrain::Chord`]), `ε = (l − l0)/l0 + β`, `N = EA ε`, and the *effective* end moments
/// `M̃_a = M_a + N l0 ∂β/∂φ_a`, `M̃_b = M_b + N l0 ∂β/∂φ_b`:
///
/// * force `= N b + M̃_a e₃ + M̃_b e₆ − (M̃_a + M̃_b) g`,
/// * tangent `= EA l0 q qᵀ + Σ_ij c̃_ij p_i p_jᵀ + (N/l) r rᵀ + ((M̃_a + M̃_b)/l²)(b rᵀ + r bᵀ)`,
///
/// where `q = ∂ε/∂u = b/l0 + (∂β/∂φ_a) p_a + (∂β/∂φ_b) p_b` and
/// `c̃ = (EI/l0)[[4, 2], [2, 4]] + (N l0/30)[[4, −1], [−1, 4]]`. The first two terms with `N = 0`
/// are the material part, the rest the geometric part.
pub fn corotational_with<G: Reference + ?Sized>(
    reference: &G,
    section: &Section,
    u: &Vector6,
    measure: AxialStrain,
) -> BeamEval {
    let geometry = reference.geometry();
    let l0 = geometry.length;
    let f = frame(reference, u);
    if measure == AxialStrain::ArcLength {
        return corotational_arc(geometry, section, &f);
    }
    let bow = measure.bowing();
    let (pa_, pb_) = (f.phi_a, f.phi_b);
    let eps = strain_of(&f, measure);
    let kb = section.ei / l0;
    let n = section.ea * eps;
    let nl0 = n * l0;
    // ∂β/∂φ.
    let dba = bow * (4.0 * pa_ - pb_) / 30.0;
    let dbb = bow * (4.0 * pb_ - pa_) / 30.0;
    let ma = kb * (4.0 * pa_ + 2.0 * pb_) + nl0 * dba;
    let mb = kb * (2.0 * pa_ + 4.0 * pb_) + nl0 * dbb;
    let inv_l = 1.0 / f.l;
    let (ex, ey) = (f.dx * inv_l, f.dy * inv_l);
    let b = Vector6::new(-ex, -ey, 0.0, ex, ey, 0.0);
    let r = Vector6::new(ey, -ex, 0.0, -ey, ex, 0.0);
    let msum = ma + mb;

    let mut force = b * n - r * (msum * inv_l);
    force[2] += ma;
    force[5] += mb;

    // q = ∂ε/∂u.
    let mut q = b / l0 - r * ((dba + dbb) * inv_l);
    q[2] += dba;
    q[5] += dbb;

    // c̃ and its row sums; expanding Σ c̃_ij (e_i − g)(e_j − g)ᵀ with w = s_a e₃ + s_b e₆:
    //   c̃ on (θ_a, θ_b) − (w gᵀ + g wᵀ) + S g gᵀ,   S = Σ_ij c̃_ij.
    let cg = bow * nl0 / 30.0;
    let caa = 4.0 * kb + 4.0 * cg;
    let cab = 2.0 * kb - cg;
    let cbb = caa;
    let (sa, sb) = (caa + cab, cab + cbb);
    let ssum = sa + sb;
    let w = Vector6::new(0.0, 0.0, sa, 0.0, 0.0, sb);
    let ka = section.ea * l0;
    let crr = (n + ssum * inv_l) * inv_l;
    let cbr = msum * inv_l * inv_l;
    let mut tangent = Matrix6::zeros();
    for j in 0..6 {
        let (bj, rj, qj, wj) = (b[j], r[j], q[j], w[j]);
        for i in j..6 {
            let (bi, ri, qi, wi) = (b[i], r[i], q[i], w[i]);
            let v = ka * qi * qj + crr * ri * rj + cbr * (bi * rj + ri * bj)
                - inv_l * (wi * rj + ri * wj);
            tangent[(i, j)] = v;
            tangent[(j, i)] = v;
        }
    }
    tangent[(2, 2)] += caa;
    tangent[(5, 5)] += cbb;
    tangent[(2, 5)] += cab;
    tangent[(5, 2)] += cab;

    let en = energy_from_frame(geometry, section, &f, measure);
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
pub fn energy<G: Reference + ?Sized>(reference: &G, section: &Section, u: &Vector6) -> BeamEnergy {
    energy_with(reference, section, u, AxialStrain::default())
}

/// [`energy`] with a chosen axial strain measure (matches [`corotational_with`]).
pub fn energy_with<G: Reference + ?Sized>(
    reference: &G,
    section: &Section,
    u: &Vector6,
    measure: AxialStrain,
) -> BeamEnergy {
    energy_from_frame(reference.geometry(), section, &frame(reference, u), measure)
}

/// The corotational kinematics of one element at its local DOFs `u`: exactly the quantities the
/// energy, force and tangent are built from, for every reader of a state (the RVE's chords,
/// the post-processing's chords, local rotations and slack), so that they are derived once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Current chord `d = d0 + u_b − u_a`, `d0 = l0 (cos α0, sin α0)` (units of length; with
    /// `u_b` including the image shift, see the RVE).
    pub chord: [f64; 2],
    /// Current chord length `l = |d|`.
    pub length: f64,
    /// Chord rotation ψ from the reference chord, radians, on the branch nearest
    /// `(θ_a + θ_b)/2`.
    pub chord_rotation: f64,
    /// Local rotation of end `a` from the chord, `φ_a = θ_a − ψ`, radians.
    pub phi_a: f64,
    /// Local rotation of end `b` from the chord, `φ_b = θ_b − ψ`, radians.
    pub phi_b: f64,
}

/// The current chord `d = d0 + u_b − u_a` alone (units of length), bit-identical to
/// [`kinematics`]`(..).chord` without its chord rotation (an `atan2`): for readers that need
/// only the chord, such as the retraction of a trial point.
#[inline]
pub fn current_chord<G: Reference + ?Sized>(reference: &G, u: &Vector6) -> [f64; 2] {
    let [d0x, d0y] = reference.reference_chord();
    [d0x + u[3] - u[0], d0y + u[4] - u[1]]
}

/// The element's [`Kinematics`] at the local DOFs `u` (bit-identical to the kernels' own).
#[inline]
pub fn kinematics<G: Reference + ?Sized>(reference: &G, u: &Vector6) -> Kinematics {
    let f = frame(reference, u);
    Kinematics {
        chord: [f.dx, f.dy],
        length: f.l,
        chord_rotation: f.psi,
        phi_a: f.phi_a,
        phi_b: f.phi_b,
    }
}

/// The virial `W = (1/A) Σ_e d_e ⊗ f_e`, `W[i][j] = (1/A) Σ_e d_i f_j`, of element chords `d_e`
/// and the forces `f_e` each element transmits from its end `a` to its end `b` (its internal
/// force at `b`), over the area `A`. At equilibrium of a periodic cell this is the macroscopic
/// Cauchy stress (force per length; the RVE's derivation in `mikado_rve`). One sum for the RVE
/// and the post-processing.
pub fn virial(pairs: impl IntoIterator<Item = ([f64; 2], [f64; 2])>, area: f64) -> [[f64; 2]; 2] {
    let mut w = [[0.0; 2]; 2];
    for (d, f) in pairs {
        for i in 0..2 {
            for j in 0..2 {
                w[i][j] += d[i] * f[j];
            }
        }
    }
    for row in &mut w {
        for v in row {
            *v /= area;
        }
    }
    w
}

/// What a caller of [`evaluate`] needs of an element: the energy alone (line-search trials),
/// also the force (gradient assemblies), or also the tangent (Newton matrices).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    /// The strain energy only ([`energy_with`]).
    Energy,
    /// Energy and internal force ([`force_with`]).
    Force,
    /// Energy, internal force and consistent tangent ([`corotational_with`]).
    Tangent,
}

impl Need {
    /// What a `mikado_solve::Problem::eval_block` call asks for, from whether it passed a
    /// gradient and a Hessian buffer: a Hessian needs the tangent (its kernel gives the force
    /// too), a gradient alone the force, neither the energy.
    #[inline]
    pub fn of(gradient: bool, hessian: bool) -> Self {
        match (gradient, hessian) {
            (_, true) => Need::Tangent,
            (true, false) => Need::Force,
            (false, false) => Need::Energy,
        }
    }
}

/// The parts of one element evaluation a [`Need`] asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// Total strain energy (units of the section's EA times length).
    pub energy: f64,
    /// Internal force `∂E/∂u` (for [`Need::Force`] and [`Need::Tangent`]).
    pub force: Option<Vector6>,
    /// Consistent tangent `∂²E/∂u²` (for [`Need::Tangent`]).
    pub tangent: Option<Matrix6>,
}

/// The one dispatch from a [`Need`] to the cheapest kernel that meets it ([`energy_with`],
/// [`force_with`] or [`corotational_with`]); each part is bit-identical to that kernel's. This
/// is the block evaluation of every `Problem` built from these elements (the network RVE, plane
/// frames), written once.
#[inline]
pub fn evaluate<G: Reference + ?Sized>(
    geometry: &G,
    section: &Section,
    u: &Vector6,
    measure: AxialStrain,
    need: Need,
) -> Evaluation {
    match need {
        Need::Energy => Evaluation {
            energy: energy_with(geometry, section, u, measure).total(),
            force: None,
            tangent: None,
        },
        Need::Force => {
            let ev = force_with(geometry, section, u, measure);
            Evaluation {
                energy: ev.energy(),
                force: Some(ev.force),
                tangent: None,
            }
        }
        Need::Tangent => {
            let ev = corotational_with(geometry, section, u, measure);
            Evaluation {
                energy: ev.energy(),
                force: Some(ev.force),
                tangent: Some(ev.tangent),
            }
        }
    }
}

/// Local quantities (length, strain, axial force, chord rotation, end rotations and moments) for
/// post-processing. Conventions in [`BeamLocal`].
pub fn local_state<G: Reference + ?Sized>(
    reference: &G,
    section: &Section,
    u: &Vector6,
) -> BeamLocal {
    local_state_with(reference, section, u, AxialStrain::default())
}

/// [`local_state`] with a chosen axial strain measure (matches [`corotational_with`]).
pub fn local_state_with<G: Reference + ?Sized>(
    reference: &G,
    section: &Section,
    u: &Vector6,
    measure: AxialStrain,
) -> BeamLocal {
    let geometry = reference.geometry();
    let l0 = geometry.length;
    let f = frame(reference, u);
    let kb = section.ei / l0;
    let strain = strain_of(&f, measure);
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
    fn defaults_use_the_arc_length_measure() {
        let g = BeamGeometry::new(0.7, -2.0).unwrap();
        let s = Section::new(3.0, 0.2).unwrap();
        let u = Vector6::new(0.1, -0.2, 0.9, 0.05, 0.3, 1.4);
        let m = AxialStrain::ArcLength;
        assert_eq!(corotational(&g, &s, &u), corotational_with(&g, &s, &u, m));
        assert_eq!(energy(&g, &s, &u), energy_with(&g, &s, &u, m));
        assert_eq!(local_state(&g, &s, &u), local_state_with(&g, &s, &u, m));
        assert_ne!(
            energy(&g, &s, &u),
            energy_with(&g, &s, &u, AxialStrain::Chord)
        );
    }

    /// The arc-length measure is the bowing measure to second order: at end rotations of 1e-3
    /// and a chord strain of 1e-3 they differ by the cross term (l/l0 − 1) β plus O(φ⁴). Far from it, a C-shaped element with φ_a = −φ_b = 2.4 at
    /// zero axial strain keeps more than half its chord with the arc length but folds to a chord
    /// of 4 % with the bowing term (β = 5 · 2.4²/30 = 0.96).
    #[test]
    fn arc_length_is_bowing_to_second_order_and_does_not_fold() {
        let g = BeamGeometry::new(1.0, 0.0).unwrap();
        let s = Section::new(1.0, 1e-3).unwrap();
        let strain = |m, l: f64, pa: f64, pb: f64| {
            // Chord along e1 of length l, nodal rotations = local rotations (ψ = 0).
            let u = Vector6::new(0.0, 0.0, pa, l - 1.0, 0.0, pb);
            local_state_with(&g, &s, &u, m).strain
        };
        let (l, pa, pb) = (1.001, 1e-3, -0.7e-3);
        let d = strain(AxialStrain::ArcLength, l, pa, pb)
            - strain(AxialStrain::ChordWithBowing, l, pa, pb);
        // (l/l0) A − 1 − [(l − l0)/l0 + β] = (l/l0 − 1) β + O(φ⁴): 1e-3 β plus ~1e-13.
        let beta = (2.0 * pa * pa - pa * pb + 2.0 * pb * pb) / 30.0;
        assert!((d - (l - 1.0) * beta).abs() < 1e-12, "difference {d}");
        // Zero strain: l/l0 = 1/A for the arc length; 1 − β for the bowing term.
        let arc_chord = {
            let (am1, _, _) = arc_factor(2.4, -2.4);
            1.0 / (1.0 + am1)
        };
        assert!(arc_chord > 0.5, "arc-length chord {arc_chord}");
        assert!(strain(AxialStrain::ArcLength, arc_chord, 2.4, -2.4).abs() < 1e-14);
        let bow_chord = 1.0 - (2.0 * 2.4 * 2.4 + 2.4 * 2.4 + 2.0 * 2.4 * 2.4) / 30.0;
        assert!(bow_chord < 0.05, "bowing chord {bow_chord}");
        assert!(strain(AxialStrain::ChordWithBowing, bow_chord, 2.4, -2.4).abs() < 1e-14);
    }

    #[test]
    fn an_inextensible_arc_has_no_axial_strain_with_bowing() {
        // Nodes on a circular arc of length l0 and curvature κ, end slopes ∓κ l0/2 from the
        // chord: the arc is not stretched. The chord strain alone is −(κ l0)²/24 + O((κ l0)⁴);
        // with the bowing term the strain is O((κ l0)⁴) (the next term of the chord series is
        // (κ l0)⁴/1920).
        let g = BeamGeometry::new(1.0, 0.3).unwrap();
        let s = Section::new(1.0, 1.0).unwrap();
        for kl in [0.05_f64, 0.1, 0.2] {
            let chord = 2.0 / kl * (kl / 2.0).sin();
            let (sn, cs) = g.angle.sin_cos();
            let u = Vector6::new(
                0.0,
                0.0,
                -kl / 2.0,
                (chord - 1.0) * cs,
                (chord - 1.0) * sn,
                kl / 2.0,
            );
            let with = local_state_with(&g, &s, &u, AxialStrain::ChordWithBowing).strain;
            let without = local_state_with(&g, &s, &u, AxialStrain::Chord).strain;
            assert!(
                (without + kl * kl / 24.0).abs() < kl.powi(4) / 1000.0,
                "{without}"
            );
            assert!(with.abs() < kl.powi(4) / 1000.0, "{with}");
            // The arc length of the cubic (a parabola here, end slopes ∓θ, θ = κ l0/2) is
            // 1 + θ²/6 − θ⁴/40 + … per unit chord, the circle's chord ratio sin θ/θ, so
            // ε = −16 θ⁴/360 + O(θ⁶) = −(κ l0)⁴/360: also fourth order.
            let arc = local_state(&g, &s, &u).strain;
            assert!(
                (arc + kl.powi(4) / 360.0).abs() < kl.powi(4) / 3000.0,
                "{arc}"
            );
        }
    }

    #[test]
    fn tiny_strains_keep_their_relative_accuracy() {
        // A stretch of 1e-12 along an inclined chord: computing l − l0 by subtraction would
        // leave only ~2e-4 relative accuracy (ε_mach l0 / 1e-12 l0); the cancellation-free form
        // keeps it to a few ε_mach relative to the displacement.
        let g = BeamGeometry::new(3.0, 2.2).unwrap();
        let s = Section::new(1.0, 1.0).unwrap();
        let eps = 1e-12;
        let (sn, cs) = g.angle.sin_cos();
        let u = Vector6::new(0.0, 0.0, 0.0, eps * 3.0 * cs, eps * 3.0 * sn, 0.0);
        let strain = local_state_with(&g, &s, &u, AxialStrain::Chord).strain;
        assert!((strain - eps).abs() < 1e-6 * eps, "{strain}");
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

    /// Both ends turned about π from a straight chord, one slightly more than the other: the
    /// mean-rotation branch rule puts ψ's branch cut exactly there, so the internal force jumps
    /// (a kink of the energy where no Newton step can lower it); with a branch hint at the
    /// mean local rotation of a state just before, the force is continuous across.
    #[test]
    fn a_branch_hint_removes_the_kink_at_half_a_turn() {
        let g = BeamGeometry::new(1.0, 0.0).unwrap();
        let s = Section::new(1.0, 1e-2).unwrap();
        let at = |g: &BeamGeometry, t: f64| {
            let u = Vector6::new(0.0, 0.0, PI + 0.3 + t, 0.0, 0.0, PI - 0.3 + t);
            corotational_with(g, &s, &u, AxialStrain::ArcLength).force
        };
        let h = 1e-7;
        let jump = |g: &BeamGeometry| (at(g, h) - at(g, -h)).amax();
        // The moments are EI(4φ_a + 2φ_b)/l0 ~ 0.2 here: across the cut they change sign.
        assert!(jump(&g) > 0.1, "{}", jump(&g));
        // The hint of a converged state just before: mean local rotation π − 0.01.
        let hinted = BeamGeometry {
            branch: Some(PI - 0.01),
            ..g
        };
        // Continuous: the change is the tangent times 2h (|K| ~ 1 for EA = 1, l0 = 1).
        assert!(jump(&hinted) < 1e-5, "{}", jump(&hinted));
        // Away from the cut both rules pick the same branch: bit-identical forces.
        let u = Vector6::new(0.0, 0.0, 0.4, 1e-3, 0.0, -0.2);
        assert_eq!(
            corotational_with(&g, &s, &u, AxialStrain::ArcLength).force,
            corotational_with(&hinted, &s, &u, AxialStrain::ArcLength).force
        );
    }
}
