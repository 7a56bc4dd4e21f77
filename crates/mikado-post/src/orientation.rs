//! Orientation distributions: the DODF of a network (thesis eq. 6.1–6.3) and the CODF of the
//! affine model.
//!
//! # Bins
//! Orientations are π-periodic (eq. 6.2): an element and its reverse have the same orientation.
//! Angles are measured in radians from e1 and reduced to [0, π); the `n` bins are
//! `[k π/n, (k+1) π/n)`, `k = 0..n`, of width `Δφ = π/n`.
//!
//! # DODF
//! `D_k = Σ_{e: φ_e ∈ bin k} w_e / (Δφ Σ_e w_e)`, so that `Σ_k D_k Δφ = 1` (eq. 6.3), with
//! `w_e = 1` (count-weighted, as in the thesis) or `w_e = |d_e|`, the current chord length
//! (length-weighted). `φ_e` is the orientation of the element's current chord.
//!
//! # CODF
//! Straight filaments with isotropic reference orientations (density `1/π` over φ0 ∈ [0, π)) are
//! mapped by `F`: the unit vector `n0 = (cos φ0, sin φ0)` becomes `F n0 = λ n` with stretch
//! `λ = |F n0|`. Differentiating the angle of `F n0` gives `dφ/dφ0 = det F / λ²`, and
//! `n0 = F⁻¹ n / |F⁻¹ n|`, `λ = 1 / |F⁻¹ n|`. The pushed-forward density of the current angle φ is
//! therefore
//!
//! ```text
//! C(φ) = (1/π) dφ0/dφ = λ(φ)² / (π det F) = 1 / (π det F |F⁻¹ n(φ)|²),
//! ```
//!
//! π-periodic with `∫_0^π C dφ = 1`. For simple shear, `|F⁻¹ n|² = 1 − Γ sin 2φ + Γ² sin²φ`.
//! Its exact bin average is `(φ0(φ_hi) − φ0(φ_lo)) / (π Δφ)`, the reference-angle span of the
//! bin, which is what [`codf_bins`] returns (a histogram of an affinely deformed isotropic
//! network tends to it as the number of elements grows).

use crate::error::PostError;
use crate::principal::{apply, inverse, validate_gradient, Mat2};
use crate::state::{orientation_angle, DeformedState};
use mikado_core::ElementId;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Equal-width orientation bins over [0, π).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AngleBins {
    n: usize,
}

impl AngleBins {
    /// `n` bins of width π/n; errors unless `1 ≤ n ≤ 100 000`.
    pub fn new(n: usize) -> Result<Self, PostError> {
        if (1..=100_000).contains(&n) {
            Ok(AngleBins { n })
        } else {
            Err(PostError::InvalidCount {
                field: "bins",
                value: n,
                allowed: "it must be between 1 and 100000",
            })
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (there is at least one bin); present for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Bin width Δφ = π/n (radians).
    pub fn width(&self) -> f64 {
        PI / self.n as f64
    }

    /// Lower and upper edge of bin `k` (radians).
    pub fn edges(&self, k: usize) -> (f64, f64) {
        let w = self.width();
        (
            k as f64 * w,
            if k + 1 == self.n {
                PI
            } else {
                (k + 1) as f64 * w
            },
        )
    }

    /// Bin of an orientation angle already reduced to [0, π).
    pub fn index(&self, angle: f64) -> usize {
        let k = (angle / self.width()).floor();
        if k <= 0.0 {
            0
        } else {
            (k as usize).min(self.n - 1)
        }
    }

    /// Bin of a direction vector (its orientation reduced to [0, π)).
    pub fn index_of(&self, v: [f64; 2]) -> usize {
        self.index(orientation_angle(v))
    }
}

/// Normalised histogram of `(orientation angle in [0, π), weight)` pairs: `Σ D_k Δφ = 1`.
///
/// Errors if a weight is negative or not finite or the total weight is zero.
pub fn normalized_histogram(
    bins: AngleBins,
    items: impl IntoIterator<Item = (f64, f64)>,
) -> Result<Vec<f64>, PostError> {
    let mut h = vec![0.0; bins.len()];
    let mut total = 0.0;
    for (i, (angle, w)) in items.into_iter().enumerate() {
        if !(w.is_finite() && w >= 0.0) {
            return Err(PostError::NotFinite {
                field: "histogram weights (must be finite and ≥ 0)",
                index: i,
                value: w,
            });
        }
        h[bins.index(angle)] += w;
        total += w;
    }
    if total <= 0.0 {
        return Err(PostError::Empty {
            what: "the set of weighted orientations",
        });
    }
    let scale = 1.0 / (total * bins.width());
    h.iter_mut().for_each(|x| *x *= scale);
    Ok(h)
}

/// Which elements the DODF counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ElementSelection {
    /// Every element of the mesh.
    #[default]
    All,
    /// Only elements that belong to an inter-crosslink segment (leaves out kept dangling ends,
    /// which carry no load).
    Segments,
}

/// The count- and length-weighted DODF of a state (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dodf {
    /// The bins.
    pub bins: AngleBins,
    /// Count-weighted DODF (thesis eq. 6.1), per radian.
    pub count: Vec<f64>,
    /// Length-weighted DODF (weights: current chord lengths), per radian.
    pub length: Vec<f64>,
}

/// The DODF of the elements of `state` (module docs).
///
/// Errors if the state is invalid, an element has a zero-length chord, or no element is selected.
pub fn dodf(
    state: &DeformedState<'_>,
    bins: AngleBins,
    selection: ElementSelection,
) -> Result<Dodf, PostError> {
    state.validate()?;
    let mut items = Vec::with_capacity(state.mesh.elements.len());
    for (i, el) in state.mesh.elements.iter().enumerate() {
        if selection == ElementSelection::Segments && el.segment.is_none() {
            continue;
        }
        let e = ElementId::new(i);
        let d = state.current_chord(e);
        let len = d[0].hypot(d[1]);
        if len <= 0.0 {
            return Err(PostError::DegenerateElement { element: e });
        }
        items.push((orientation_angle(d), len));
    }
    let count = normalized_histogram(bins, items.iter().map(|&(a, _)| (a, 1.0)))?;
    let length = normalized_histogram(bins, items.iter().copied())?;
    Ok(Dodf {
        bins,
        count,
        length,
    })
}

/// The CODF density `C(φ) = 1 / (π det F |F⁻¹ n(φ)|²)` at current angle `phi` (module docs).
pub fn codf_density(f: &Mat2, phi: f64) -> Result<f64, PostError> {
    validate_gradient(f)?;
    let fi = inverse(f);
    let m = apply(&fi, [phi.cos(), phi.sin()]);
    Ok(1.0 / (PI * crate::principal::det(f) * (m[0] * m[0] + m[1] * m[1])))
}

/// Exact bin averages of the CODF (module docs): `Σ_k C_k Δφ = 1` to rounding.
pub fn codf_bins(f: &Mat2, bins: AngleBins) -> Result<Vec<f64>, PostError> {
    validate_gradient(f)?;
    if bins.len() == 1 {
        return Ok(vec![1.0 / PI]);
    }
    let fi = inverse(f);
    let back = |phi: f64| apply(&fi, [phi.cos(), phi.sin()]);
    Ok((0..bins.len())
        .map(|k| {
            let (lo, hi) = bins.edges(k);
            let (a, b) = (back(lo), back(hi));
            // F⁻¹ preserves orientation (det > 0) and the bin spans less than π, so the signed
            // angle from F⁻¹n(lo) to F⁻¹n(hi) is the reference span, in (0, π).
            let span = (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
            span / (PI * (hi - lo))
        })
        .collect())
}

/// The L1 distance `Σ_k |a_k − b_k| Δφ` between two distributions on the same bins.
pub fn l1_distance(bins: AngleBins, a: &[f64], b: &[f64]) -> Result<f64, PostError> {
    for (field, v) in [("a", a), ("b", b)] {
        if v.len() != bins.len() {
            return Err(PostError::LengthMismatch {
                field,
                expected: bins.len(),
                actual: v.len(),
            });
        }
    }
    Ok(a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() * bins.width())
}

/// The area `Σ_k h_k Δφ` of a binned function.
pub fn area(bins: AngleBins, h: &[f64]) -> f64 {
    h.iter().sum::<f64>() * bins.width()
}
