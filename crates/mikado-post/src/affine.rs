//! The affine model (thesis §5.2, eq. 5.6), the affine stress of a network's own segments, the
//! virial stress of a state, and shear moduli.
//!
//! # Affine stress of straight filaments
//! Under the affine assumption a straight filament (segment) of rest length `l0` and reference
//! direction `n0` becomes `F n0 l0`: stretch `λ = |F n0|`, current direction `n = F n0 / λ`,
//! current length `λ l0`. It carries the axial force `T = EA (λ − 1)`, except that in the
//! thesis' model ([`Buckling::TensionOnly`]) compressed filaments buckle and carry nothing
//! (`T = 0` for `λ < 1`). The Cauchy stress of such a set of force-carrying lines in the current
//! area `A = det F · A0` is the virial `σ = (1/A) Σ T (λ l0) n⊗n`. Writing `λ n⊗n λ = F n0 n0ᵀ Fᵀ`,
//!
//! ```text
//! σ = (EA / (det F A0)) Σ_seg l0 (T/EA)/λ · (F n0)(F n0)ᵀ              (discrete)
//! σ̄ = σ L/EA = ρ̄ / (π det F) ∫_0^π (T/EA)/λ · (F n0)(F n0)ᵀ dφ0        (continuum)
//! ```
//!
//! where the continuum limit takes isotropic reference orientations (`C0 = 1/π`) and the
//! dimensionless length density `ρ̄ = L Σ l0 / A0` (for a network of whole filaments without
//! dangling ends, `ρ̄ = N L²/A0`, eq. 4.12). In terms of the current angle φ and the CODF C(φ)
//! of [`crate::orientation`] the continuum integral reads `ρ̄ ∫ (T/EA) λ C(φ) n⊗n dφ / det F`,
//! which is eq. 5.6's integrand.
//!
//! The integral is evaluated by composite 8-point Gauss–Legendre quadrature on the pieces of
//! [0, π) between the reference angles where `λ = 1` (the roots of `n0ᵀ FᵀF n0 = 1`, found in
//! closed form), so the integrand is analytic on each piece and the quadrature converges
//! spectrally; the result carries an error estimate (the difference between 8 and 16 panels per
//! piece), below 1e-13 for `|F − I| ≤ 1`.
//!
//! # Why the thesis found the affine σ2 compressive (§5.2, Fig. 5.2, §7.2)
//! Eq. 5.6 integrates `λ f_c C {sin²φ − cos²φ}`: with `n = (cos φ, sin φ)` that is
//! `σ22 − σ11`, not `σ22`. It is the normal stress on the top plate when a hydrostatic pressure
//! `p` makes the lateral stress vanish, `σ11 − p = 0`, so that `σ22 − p = σ22 − σ11` — the
//! liquid-cell situation with `F1 = 0` the thesis states as the "boundary condition σ1 = 0". The
//! network curve it was compared with is the fixed-box (`U1 = U2 = 0`) reference network, which
//! reports `σ22` itself. In the affine model
//!
//! * `σ22 = Σ T λ l0 sin²φ / A ≥ 0` whenever only tensile filaments carry force: tensile, the same
//!   sign as the fixed-box network;
//! * `σ22 − σ11 = Σ T λ l0 (sin²φ − cos²φ) / A < 0` in simple shear, because the stretched
//!   filaments are those with current angle in `(0, arctan(2/Γ))` (the thesis' Φ), and they
//!   gather around the major principal direction `v1`, at 41° < 45° at Γ = 0.3 (tending to 45°
//!   only as Γ → 0): `cos²φ > sin²φ` for most of the force. (Simple shear also rotates the
//!   filaments towards e1, so the stretched ones lean below 45°.)
//!
//! So the sign discrepancy is a comparison of two different stress components, not a failure of
//! the affine model: the affine `σ22` at fixed box is tensile like the network's, and the affine
//! `σ22 − σ11` is compressive. With tension only, σ11 and σ22 are both of first order in Γ and
//! equal to that order, while `σ22 − σ11` is of second order — consistent with the near-zero
//! normal stress the thesis measured in the liquid cell with `F1 = 0`, `U2 = 0` (where the
//! network's `σ2 ≈ σ1`). At ρ̄ = 13 the affine model gives
//!
//! | Γ | σ̄22 | σ̄22 − σ̄11 | τ̄ | angle of v1 |
//! |---|---|---|---|---|
//! | 0.1 | 0.1094 | −0.0092 | 0.0920 | 43.6° |
//! | 0.3 | 0.3618 | −0.1039 | 0.3463 | 40.7° |
//! | 0.5 | 0.6508 | −0.3524 | 0.7048 | 38.0° |
//!
//! (`cargo run -p mikado-post --example affine_normal_stress`); the force-weighted mean current
//! angle of the stretched filaments at Γ = 0.3 is 40.73°, the angle of `v1`. The tests
//! `affine_normal_stress_sign_resolution` (signs, quadrature against a brute-force rule, the mean
//! angle) and `generated_network_affine_checks` (the discrete sum over a generated network
//! against the integral) check this.
//!
//! # Affine shear modulus
//! For simple shear `F = [[1, Γ], [0, 1]]` and small Γ, `λ = 1 + Γ c s + O(Γ²)` with
//! `(c, s) = n0`, and `σ12 = (1/A0) Σ T l0 c s + O(Γ²)`, so
//!
//! ```text
//! G_aff = dτ/dΓ|₀ = (EA/A0) Σ_seg l0 cos²α sin²α,         Ḡ = G L/EA,
//! ```
//!
//! with α the segment's reference angle ([`Buckling::Linear`]); with [`Buckling::TensionOnly`]
//! only the segments with `cos α sin α > 0` (stretched for Γ > 0) count, giving the right
//! derivative at Γ = 0⁺. For isotropic orientations `Ḡ = ρ̄/8` (linear) and `ρ̄/16`
//! (tension only). The measured modulus [`small_strain_modulus`] fits the first points of a
//! computed τ(Γ) curve, to put beside it.

use crate::error::{all_finite, positive, PostError};
use crate::principal::{apply, det, mul, transpose, validate_gradient, Mat2};
use crate::slack::gauss;
use crate::state::{DeformedState, SegmentChains};
use mikado_core::ElementId;
use mikado_network::Mesh;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Whether compressed straight filaments carry force in the affine model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Buckling {
    /// Compressed filaments buckle and carry nothing: `T = EA max(λ − 1, 0)` (the thesis' model,
    /// eq. 5.6: "undulated filaments have almost no contribution").
    #[default]
    TensionOnly,
    /// Every filament carries `T = EA (λ − 1)`, tension or compression (no buckling).
    Linear,
}

impl Buckling {
    /// `T/EA` at stretch `λ`.
    pub fn force_over_ea(self, lambda: f64) -> f64 {
        match self {
            Buckling::TensionOnly => (lambda - 1.0).max(0.0),
            Buckling::Linear => lambda - 1.0,
        }
    }
}

/// A symmetric 2D stress tensor (Cauchy, current configuration), tension positive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StressTensor {
    /// σ11 (σ1 in the thesis): normal stress along e1.
    pub s11: f64,
    /// σ22 (σ2): normal stress along e2.
    pub s22: f64,
    /// σ12 (τ): shear stress.
    pub s12: f64,
}

impl StressTensor {
    /// `σ22 − σ11`: the normal stress on the top plate when a hydrostatic pressure makes the
    /// lateral stress zero, the quantity of thesis eq. 5.6 (module docs).
    pub fn normal_difference(&self) -> f64 {
        self.s22 - self.s11
    }

    /// Every component multiplied by `factor` (e.g. `L/EA` to get σ̄ of eq. 4.12).
    pub fn scaled(&self, factor: f64) -> Self {
        StressTensor {
            s11: self.s11 * factor,
            s22: self.s22 * factor,
            s12: self.s12 * factor,
        }
    }

    fn add_outer(&mut self, w: f64, m: [f64; 2]) {
        self.s11 += w * m[0] * m[0];
        self.s22 += w * m[1] * m[1];
        self.s12 += w * m[0] * m[1];
    }
}

/// A quadrature result with its error estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AffineStressEstimate {
    /// The dimensionless affine stress σ̄ = σ L/EA.
    pub stress: StressTensor,
    /// Estimated absolute quadrature error of each component (difference of two resolutions).
    pub error_estimate: f64,
}

/// Reference angles in [0, π) where `|F n0| = 1` (at most two), sorted.
fn unit_stretch_angles(f: &Mat2) -> Vec<f64> {
    let c = mul(&transpose(f), f);
    let a = 0.5 * (c[0][0] + c[1][1]);
    let h = 0.5 * (c[0][0] - c[1][1]);
    let b = h.hypot(c[0][1]);
    let mut roots = Vec::new();
    if b > 0.0 {
        let x = (1.0 - a) / b;
        if x.abs() < 1.0 {
            let delta = c[0][1].atan2(h);
            let om = x.acos();
            for r in [0.5 * (delta + om), 0.5 * (delta - om)] {
                let r = r.rem_euclid(PI);
                if r > 0.0 && r < PI {
                    roots.push(r);
                }
            }
        }
    }
    roots.sort_by(f64::total_cmp);
    roots
}

fn continuum_integral(f: &Mat2, buckling: Buckling, panels: usize) -> StressTensor {
    let mut edges = vec![0.0];
    edges.extend(unit_stretch_angles(f));
    edges.push(PI);
    let mut s = StressTensor::default();
    for w in edges.windows(2) {
        let comp = |k: usize| {
            gauss(w[0], w[1], panels, |p| {
                let m = apply(f, [p.cos(), p.sin()]);
                let lam = m[0].hypot(m[1]);
                let t = buckling.force_over_ea(lam) / lam;
                t * match k {
                    0 => m[0] * m[0],
                    1 => m[1] * m[1],
                    _ => m[0] * m[1],
                }
            })
        };
        s.s11 += comp(0);
        s.s22 += comp(1);
        s.s12 += comp(2);
    }
    s
}

/// The continuum affine stress σ̄ = σL/EA of isotropic straight filaments of density `rho_bar`
/// under `F` (module docs), with its quadrature error estimate.
///
/// Errors if `rho_bar` is not finite and > 0 or `F` is invalid.
pub fn affine_stress_continuum(
    f: &Mat2,
    rho_bar: f64,
    buckling: Buckling,
) -> Result<AffineStressEstimate, PostError> {
    validate_gradient(f)?;
    positive("rho_bar", rho_bar)?;
    let scale = rho_bar / (PI * det(f));
    let coarse = continuum_integral(f, buckling, 8).scaled(scale);
    let fine = continuum_integral(f, buckling, 16).scaled(scale);
    let err = (fine.s11 - coarse.s11)
        .abs()
        .max((fine.s22 - coarse.s22).abs())
        .max((fine.s12 - coarse.s12).abs());
    Ok(AffineStressEstimate {
        stress: fine,
        error_estimate: err,
    })
}

/// Rest length and unit reference direction of each segment of `chains`.
fn segment_directions(
    mesh: &Mesh,
    chains: &SegmentChains,
) -> Result<Vec<(f64, [f64; 2])>, PostError> {
    crate::state::validate_mesh_ids(mesh)?;
    let mut out = Vec::with_capacity(chains.chains.len());
    for c in &chains.chains {
        let mut l0 = 0.0;
        let mut d0 = [0.0; 2];
        for &(e, sign) in &c.elements {
            let el = mesh
                .elements
                .get(e.index())
                .ok_or(PostError::BrokenSegment { segment: c.segment })?;
            let d = mesh
                .reference_chord(el)
                .ok_or(PostError::BrokenSegment { segment: c.segment })?;
            l0 += el.length;
            d0[0] += sign * d[0];
            d0[1] += sign * d[1];
        }
        let n = d0[0].hypot(d0[1]);
        if n.is_nan() || n <= 0.0 {
            return Err(PostError::BrokenSegment { segment: c.segment });
        }
        out.push((l0, [d0[0] / n, d0[1] / n]));
    }
    if out.is_empty() {
        return Err(PostError::Empty {
            what: "the set of segments",
        });
    }
    Ok(out)
}

/// The dimensionless density of the segments, `ρ̄_seg = L Σ l0 / A0` (`l0` rest lengths;
/// dangling ends excluded), the `rho_bar` that makes [`affine_stress_continuum`] the expectation
/// of [`affine_stress_discrete`].
pub fn segment_density(
    mesh: &Mesh,
    chains: &SegmentChains,
    filament_length: f64,
) -> Result<f64, PostError> {
    let l = positive("filament_length", filament_length)?;
    let a0 = positive("box area lx0·ly0", mesh.box_size[0] * mesh.box_size[1])?;
    let segs = segment_directions(mesh, chains)?;
    Ok(l * segs.iter().map(|s| s.0).sum::<f64>() / a0)
}

/// The exact discrete affine stress σ̄ = σL/EA of a network's own segments under `F`, each
/// segment treated as a straight filament from its reference end-to-end direction (module docs).
///
/// Errors if `F` or `filament_length` is invalid or there are no segments.
pub fn affine_stress_discrete(
    mesh: &Mesh,
    chains: &SegmentChains,
    f: &Mat2,
    filament_length: f64,
    buckling: Buckling,
) -> Result<StressTensor, PostError> {
    validate_gradient(f)?;
    let l = positive("filament_length", filament_length)?;
    let a0 = positive("box area lx0·ly0", mesh.box_size[0] * mesh.box_size[1])?;
    let mut s = StressTensor::default();
    for (l0, n0) in segment_directions(mesh, chains)? {
        let m = apply(f, n0);
        let lam = m[0].hypot(m[1]);
        s.add_outer(l0 * buckling.force_over_ea(lam) / lam, m);
    }
    Ok(s.scaled(l / (a0 * det(f))))
}

/// The affine shear modulus Ḡ = G L/EA of a network's own segments (module docs):
/// `(L/A0) Σ l0 cos²α sin²α`, over all segments ([`Buckling::Linear`]) or those stretched by a
/// positive shear ([`Buckling::TensionOnly`]).
pub fn affine_shear_modulus(
    mesh: &Mesh,
    chains: &SegmentChains,
    filament_length: f64,
    buckling: Buckling,
) -> Result<f64, PostError> {
    let l = positive("filament_length", filament_length)?;
    let a0 = positive("box area lx0·ly0", mesh.box_size[0] * mesh.box_size[1])?;
    let mut g = 0.0;
    for (l0, [c, s]) in segment_directions(mesh, chains)? {
        if buckling == Buckling::Linear || c * s > 0.0 {
            g += l0 * c * c * s * s;
        }
    }
    Ok(g * l / a0)
}

/// The virial stress of a state from the force each element transmits:
/// `σ = (1/A) Σ_e sym(f_e ⊗ d_e)`, with `d_e` the current chord, `A = lx ly` the current area and
/// `f_e` the force the element exerts on its node `a` reversed, i.e. the force transmitted from
/// `a` to `b` (for an axial force `N`, `f_e = N d_e/|d_e|`, tension positive). Units: force per
/// length; multiply by `L/EA` for σ̄. At equilibrium this is the macroscopic stress of the RVE.
pub fn virial_stress(
    state: &DeformedState<'_>,
    element_forces: &[[f64; 2]],
) -> Result<StressTensor, PostError> {
    state.validate()?;
    if element_forces.len() != state.mesh.elements.len() {
        return Err(PostError::LengthMismatch {
            field: "element_forces",
            expected: state.mesh.elements.len(),
            actual: element_forces.len(),
        });
    }
    all_finite("element_forces", element_forces.as_flattened())?;
    let [lx, ly] = state.current_box();
    let pairs = element_forces
        .iter()
        .enumerate()
        .map(|(i, &f)| (state.current_chord(ElementId::new(i)), f));
    let w = mikado_beam::virial(pairs, lx * ly);
    Ok(StressTensor {
        s11: w[0][0],
        s22: w[1][1],
        s12: 0.5 * (w[0][1] + w[1][0]),
    })
}

/// [`virial_stress`] for purely axial element forces `N_e` (tension positive).
pub fn virial_stress_axial(
    state: &DeformedState<'_>,
    axial_forces: &[f64],
) -> Result<StressTensor, PostError> {
    state.validate()?;
    all_finite("axial_forces", axial_forces)?;
    if axial_forces.len() != state.mesh.elements.len() {
        return Err(PostError::LengthMismatch {
            field: "axial_forces",
            expected: state.mesh.elements.len(),
            actual: axial_forces.len(),
        });
    }
    let mut forces = Vec::with_capacity(axial_forces.len());
    for (i, &n) in axial_forces.iter().enumerate() {
        let e = ElementId::new(i);
        let d = state.current_chord(e);
        let len = d[0].hypot(d[1]);
        if len <= 0.0 {
            return Err(PostError::DegenerateElement { element: e });
        }
        forces.push([n * d[0] / len, n * d[1] / len]);
    }
    virial_stress(state, &forces)
}

/// A least-squares straight line `y = intercept + slope x` through the first points of a curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearFit {
    /// The slope (for τ against Γ: the measured small-strain shear modulus).
    pub slope: f64,
    /// The intercept.
    pub intercept: f64,
    /// Standard error of the slope from the residuals; `None` with only two points.
    pub slope_std_error: Option<f64>,
    /// How many points were fitted.
    pub points: usize,
}

/// The measured small-strain modulus: the least-squares slope of `y` against `x` over the first
/// `n_points` points (for example τ̄ against Γ of a shear curve, starting at Γ = 0).
///
/// Errors if `n_points < 2`, the arrays are shorter than `n_points` or of different lengths, a
/// value is not finite, or the fitted `x` are all equal.
pub fn small_strain_modulus(x: &[f64], y: &[f64], n_points: usize) -> Result<LinearFit, PostError> {
    if n_points < 2 {
        return Err(PostError::InvalidCount {
            field: "n_points",
            value: n_points,
            allowed: "at least 2 points are needed for a slope",
        });
    }
    if x.len() != y.len() {
        return Err(PostError::LengthMismatch {
            field: "y",
            expected: x.len(),
            actual: y.len(),
        });
    }
    if x.len() < n_points {
        return Err(PostError::LengthMismatch {
            field: "x (fewer points than n_points)",
            expected: n_points,
            actual: x.len(),
        });
    }
    let (x, y) = (&x[..n_points], &y[..n_points]);
    all_finite("x", x)?;
    all_finite("y", y)?;
    let n = n_points as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return Err(PostError::InvalidValue {
            field: "spread of x",
            value: sxx,
            allowed: "the fitted x must not all be equal",
        });
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let slope_std_error = (n_points > 2).then(|| {
        let ss: f64 = x
            .iter()
            .zip(y)
            .map(|(a, b)| {
                let r = b - intercept - slope * a;
                r * r
            })
            .sum();
        (ss / (n - 2.0) / sxx).sqrt()
    });
    Ok(LinearFit {
        slope,
        intercept,
        slope_std_error,
        points: n_points,
    })
}
