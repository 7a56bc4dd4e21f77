//! Slack of inter-crosslink sections and the slack orientation function (thesis eq. 6.4–6.6,
//! 7.1).
//!
//! # Contour length
//! Each element's deformed shape is the corotational cubic Hermite interpolation the beam uses:
//! in the frame of its current chord (length `l`), the deflection `w(x)` has `w(0) = w(l) = 0`
//! and end slopes equal to the local end rotations `φa = θa − ψ`, `φb = θb − ψ` (see
//! [`crate::state`]):
//!
//! ```text
//! w'(ξ) = φa (1 − 4ξ + 3ξ²) + φb (3ξ² − 2ξ),      ξ = x / l ∈ [0, 1],
//! l_e   = l ∫_0^1 √(1 + w'(ξ)²) dξ,
//! ```
//!
//! evaluated by 2 × 8-point Gauss–Legendre quadrature (the integrand is analytic on [0, 1]; for
//! `|φ| ≤ 0.5` the quadrature error is below 1e-14 relative). The contour length of a section is
//! `l_c = Σ_e l_e` over its elements. With several elements per section this converges to the
//! true contour of the deformed filament: a circular arc of angle β split into `n` elements is
//! reproduced with a relative error of `(2/45) (β/2n)⁴` per element (the arc's parabolic
//! Hermite approximation), so the slack error falls as `n⁻⁴`.
//!
//! # End-to-end distance
//! `r = |Σ_e ± d_e|`, the sum of the current chords of the section's elements in the order of
//! the chain (the sign is −1 for an element traversed from `b` to `a`). Summing chords makes `r`
//! the distance between the section's two crosslinks in the unfolded, periodic sense: a section
//! that leaves the box through one side and enters through the other is measured correctly.
//!
//! # Slack and SOF
//! `s = (l_c − r)/l_c` (6.4), zero for a straight section. The SOF is
//! `S_k = Σ_{sections in bin k} s` (6.5), binned by the orientation of the section's end-to-end
//! vector, not normalised; the total slack is `S̄ = Σ_k S_k Δφ = Δφ Σ s` (6.6), which, as defined
//! in the thesis, scales with the bin width; [`Sof::slack_sum`] and [`Sof::mean`] are bin-free.
//! The §7.3 variant replaces `s` by `(r/l_c)^n` (7.1), close to 1 for a taut section and close to
//! 0 for an undulated one when `n` is large: it counts straight (load-bearing) sections.

use crate::error::PostError;
use crate::orientation::AngleBins;
use crate::state::{orientation_angle, DeformedState, SegmentChains};
use mikado_core::SegmentId;
use serde::{Deserialize, Serialize};

/// 8-point Gauss–Legendre nodes and weights on [−1, 1].
pub(crate) const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Composite Gauss–Legendre integral of `g` over `[a, b]` with `panels` panels of 8 points.
pub(crate) fn gauss(a: f64, b: f64, panels: usize, mut g: impl FnMut(f64) -> f64) -> f64 {
    let h = (b - a) / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = a + (p as f64 + 0.5) * h;
        for &(x, w) in &GL8 {
            sum += w * g(mid + 0.5 * h * x);
        }
    }
    0.5 * h * sum
}

/// Arc length of a deformed element's cubic Hermite shape (module docs): chord length `chord`,
/// local end rotations `phi_a`, `phi_b` (radians). Equals `chord` when both rotations vanish.
pub fn element_arc_length(chord: f64, phi_a: f64, phi_b: f64) -> f64 {
    if phi_a == 0.0 && phi_b == 0.0 {
        return chord;
    }
    chord
        * gauss(0.0, 1.0, 2, |xi| {
            let wp = phi_a * (1.0 - 4.0 * xi + 3.0 * xi * xi) + phi_b * (3.0 * xi * xi - 2.0 * xi);
            (1.0 + wp * wp).sqrt()
        })
}

/// The deformed shape measures of one inter-crosslink section.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SectionShape {
    /// The segment.
    pub segment: SegmentId,
    /// Rest length: the sum of the reference lengths of its elements.
    pub reference_length: f64,
    /// Reference end-to-end vector `Σ ± d0_e`.
    pub reference_end_to_end: [f64; 2],
    /// Deformed contour length `l_c` (module docs).
    pub contour_length: f64,
    /// Current end-to-end vector `Σ ± d_e`, from the chain's start to its end.
    pub end_to_end: [f64; 2],
}

impl SectionShape {
    /// End-to-end distance `r`.
    pub fn distance(&self) -> f64 {
        self.end_to_end[0].hypot(self.end_to_end[1])
    }

    /// Slack `s = (l_c − r)/l_c` (eq. 6.4), in [0, 1).
    pub fn slack(&self) -> f64 {
        ((self.contour_length - self.distance()) / self.contour_length).max(0.0)
    }

    /// The §7.3 straightness `(r/l_c)^n` (eq. 7.1).
    pub fn straightness(&self, exponent: f64) -> f64 {
        (self.distance() / self.contour_length)
            .min(1.0)
            .powf(exponent)
    }

    /// Orientation of the end-to-end vector in [0, π).
    pub fn orientation(&self) -> f64 {
        orientation_angle(self.end_to_end)
    }
}

/// The shapes of all sections of `state` (one per chain of `chains`, which must be built from the
/// same mesh).
///
/// Errors if the state is invalid or a section has zero contour length.
pub fn sections(
    state: &DeformedState<'_>,
    chains: &SegmentChains,
) -> Result<Vec<SectionShape>, PostError> {
    state.validate()?;
    let mut out = Vec::with_capacity(chains.chains.len());
    for c in &chains.chains {
        let mut lc = 0.0;
        let mut l0 = 0.0;
        let mut r = [0.0; 2];
        let mut r0 = [0.0; 2];
        for &(e, sign) in &c.elements {
            if e.index() >= state.mesh.elements.len() {
                return Err(PostError::BrokenSegment { segment: c.segment });
            }
            let el = &state.mesh.elements[e.index()];
            let d = state.current_chord(e);
            let d0 = state
                .mesh
                .reference_chord(el)
                .ok_or(PostError::BrokenSegment { segment: c.segment })?;
            let len = d[0].hypot(d[1]);
            if len <= 0.0 {
                return Err(PostError::DegenerateElement { element: e });
            }
            let (pa, pb) = state.local_end_rotations(e);
            lc += element_arc_length(len, pa, pb);
            l0 += el.length;
            for k in 0..2 {
                r[k] += sign * d[k];
                r0[k] += sign * d0[k];
            }
        }
        out.push(SectionShape {
            segment: c.segment,
            reference_length: l0,
            reference_end_to_end: r0,
            contour_length: lc,
            end_to_end: r,
        });
    }
    Ok(out)
}

/// What the SOF sums per section.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum SectionMeasure {
    /// The slack `s = (l_c − r)/l_c` (eq. 6.4).
    #[default]
    Slack,
    /// The §7.3 straightness `(r/l_c)^n` (eq. 7.1) with the given exponent `n`.
    Straightness {
        /// The exponent `n` (> 0; the thesis suggests a large number).
        exponent: f64,
    },
}

/// A slack orientation function (eq. 6.5), not normalised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sof {
    /// The bins (by end-to-end orientation).
    pub bins: AngleBins,
    /// `S_k`: the sum of the measure over the sections in bin `k`.
    pub values: Vec<f64>,
    /// The number of sections.
    pub sections: usize,
}

impl Sof {
    /// The total slack `S̄ = Σ_k S_k Δφ` (eq. 6.6).
    pub fn total(&self) -> f64 {
        self.values.iter().sum::<f64>() * self.bins.width()
    }

    /// The bin-free sum `Σ s` over all sections.
    pub fn slack_sum(&self) -> f64 {
        self.values.iter().sum()
    }

    /// The mean of the measure per section.
    pub fn mean(&self) -> f64 {
        self.slack_sum() / self.sections as f64
    }
}

/// The SOF of a set of sections (module docs).
///
/// Errors if `sections` is empty or the exponent of [`SectionMeasure::Straightness`] is not
/// finite and > 0.
pub fn sof(
    sections: &[SectionShape],
    bins: AngleBins,
    measure: SectionMeasure,
) -> Result<Sof, PostError> {
    if sections.is_empty() {
        return Err(PostError::Empty {
            what: "the set of sections",
        });
    }
    if let SectionMeasure::Straightness { exponent } = measure {
        crate::error::positive("exponent", exponent)?;
    }
    let mut values = vec![0.0; bins.len()];
    for s in sections {
        let v = match measure {
            SectionMeasure::Slack => s.slack(),
            SectionMeasure::Straightness { exponent } => s.straightness(exponent),
        };
        values[bins.index(s.orientation())] += v;
    }
    Ok(Sof {
        bins,
        values,
        sections: sections.len(),
    })
}
