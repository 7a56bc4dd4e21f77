//! The penalty liquid: a Hencky bulk-modulus energy on the cell area (thesis eq. 5.1–5.5, 5.8).
//!
//! With the logarithmic strains of eq. 5.8, `ε1 = ln(lx/lx0) = ln(1 + U1/lx0)`,
//! `ε2 = ln(ly/ly0) = ln(1 + U2/ly0)`, the volumetric strain is exactly
//! `εv = ε1 + ε2 = ln(A/A0)` with `A = lx ly` (the area of the sheared box does not depend on
//! `U12`), and the energy is
//!
//! ```text
//! E = c εv² / 2,     c = (1 − f0) k A0,     f0 = N L D / A0,     A0 = lx0 ly0
//! ∂E/∂U1 = c εv / lx                ∂E/∂U2 = c εv / ly               ∂E/∂U12 = 0
//! ∂²E/∂U1² = c (1 − εv) / lx²       ∂²E/∂U2² = c (1 − εv) / ly²      ∂²E/∂U1∂U2 = c / (lx ly)
//! ```
//!
//! At the reference box (`εv = 0`) the Hessian is exactly the thesis stiffness (5.5),
//! `(1 − f0) k [[ly/lx, 1], [1, lx/ly]]`, and to first order in `U` the force is (5.4). The
//! thesis code adds (5.5) at the current box as a tangent only; the energy form adds the `−εv`
//! diagonal terms (the geometric stiffness of the pressure) so that force and tangent stay
//! consistent at any strain.
//!
//! The liquid's contribution to the cell stresses (eq. 4.10, tension positive) is isotropic:
//! `σ1 = F1/ly = σ2 = F2/lx = c εv / A = (1 − f0) k εv A0/A`, and the pressure is
//! `p = −σ1` (positive in compression). Its Kirchhoff form `p A/A0 = −(1 − f0) k ln(A/A0)` is
//! linear in the logarithmic volumetric strain (a Hencky law).

use crate::error::in_range;
use crate::{box_lengths, LiquidError, LiquidStress, MacroEval, ReferenceBox};
use serde::{Deserialize, Serialize};

/// The penalty (compressible) liquid cell: bulk modulus `k` and network area fraction `f0`
/// evaluated at the reference box.
///
/// Units: `k` is a stress of the 2-D cell (force per length); in mikado's reports, which take `L`
/// as length unit and `EA` as force unit, `k` is in units of `EA/L`, and the energy is in units of
/// `EA·L`. The thesis code uses `k = 2.15·10⁹`
/// ([`THESIS_BULK_MODULUS`](crate::THESIS_BULK_MODULUS)).
///
/// Why `f` at the reference area: `(1 − f0) A0 = A0 − N L D` is the reference area of the
/// liquid alone, so `E = k (A0 − N L D) εv²/2` is the energy of a liquid body of fixed mass,
/// and the derivatives stay those of one energy. Evaluating `f = N L D/(lx ly)` at the current
/// area (as the thesis code does for its tangent) would either add `∂f/∂U` terms or break the
/// symmetry between force and tangent; the difference is `O(εv)` relative, i.e. `O(1/k)` for a
/// stiff liquid, and zero for exact incompressibility.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PenaltyLiquid {
    bulk_modulus: f64,
    area_fraction: f64,
    reference: ReferenceBox,
}

/// `bulk_modulus` (`k`, units of `EA/L`) must be finite and `> 0`.
pub(crate) fn check_bulk_modulus(bulk_modulus: f64) -> Result<(), LiquidError> {
    in_range(
        bulk_modulus.is_finite() && bulk_modulus > 0.0,
        "bulk_modulus",
        bulk_modulus,
        "finite and > 0 (units of EA/L)",
    )
}

/// The filament `diameter` (`D`, units of `L`) must be finite and `≥ 0`.
pub(crate) fn check_diameter(diameter: f64) -> Result<(), LiquidError> {
    in_range(
        diameter.is_finite() && diameter >= 0.0,
        "diameter",
        diameter,
        "finite and ≥ 0 (units of L)",
    )
}

impl PenaltyLiquid {
    /// A penalty liquid with bulk modulus `bulk_modulus` (`k`, units of `EA/L`, finite and `> 0`)
    /// and network area fraction `area_fraction` (`f0`, in `[0, 1)`) on the reference box.
    pub fn new(
        bulk_modulus: f64,
        area_fraction: f64,
        reference: ReferenceBox,
    ) -> Result<Self, LiquidError> {
        check_bulk_modulus(bulk_modulus)?;
        in_range(
            area_fraction.is_finite() && (0.0..1.0).contains(&area_fraction),
            "area_fraction",
            area_fraction,
            "in [0, 1)",
        )?;
        Ok(Self {
            bulk_modulus,
            area_fraction,
            reference,
        })
    }

    /// A penalty liquid around a network of total filament length `total_length` (`N L` of
    /// eq. 5.3) and filament diameter `diameter` (`D`, same length unit), so that
    /// `f0 = total_length · diameter / (lx0 ly0)`.
    pub fn from_network(
        bulk_modulus: f64,
        diameter: f64,
        total_length: f64,
        reference: ReferenceBox,
    ) -> Result<Self, LiquidError> {
        let f0 = area_fraction(total_length, diameter, reference)?;
        Self::new(bulk_modulus, f0, reference)
    }

    /// The bulk modulus `k` (units of `EA/L`).
    pub fn bulk_modulus(&self) -> f64 {
        self.bulk_modulus
    }

    /// The network area fraction `f0 = N L D / (lx0 ly0)` at the reference box.
    pub fn area_fraction(&self) -> f64 {
        self.area_fraction
    }

    /// The reference box `lx0 × ly0`.
    pub fn reference(&self) -> ReferenceBox {
        self.reference
    }

    /// The energy coefficient `c = (1 − f0) k lx0 ly0` (units of energy): `E = c εv²/2`.
    pub fn coefficient(&self) -> f64 {
        (1.0 - self.area_fraction) * self.bulk_modulus * self.reference.area()
    }

    /// The logarithmic volumetric strain `εv = ln(1 + U1/lx0) + ln(1 + U2/ly0) = ln(A/A0)`
    /// (eq. 5.8) at the macro state `q = [U1, U2, U12]`.
    pub fn volumetric_strain(&self, q: [f64; 3]) -> Result<f64, LiquidError> {
        volumetric_strain(q, self.reference)
    }

    /// The energy `E = c εv²/2` at `q = [U1, U2, U12]`. Returns `+∞` when the box is collapsed or
    /// inverted (`lx ≤ 0` or `ly ≤ 0`): the logarithmic measure makes `E → +∞` as `A → 0`, so
    /// `+∞` is its continuous extension and a line search simply backtracks. Returns NaN only if
    /// `q` holds a NaN.
    pub fn energy(&self, q: [f64; 3]) -> f64 {
        if q.iter().any(|v| v.is_nan()) {
            return f64::NAN;
        }
        match self.volumetric_strain(q) {
            Ok(ev) => 0.5 * self.coefficient() * ev * ev,
            Err(_) => f64::INFINITY,
        }
    }

    /// Energy, gradient `∂E/∂Q` (the liquid's conjugate forces `F_liq`) and Hessian at
    /// `q = [U1, U2, U12]`, in the order `[U1, U2, U12]`. The `U12` row and column are zero.
    pub fn eval(&self, q: [f64; 3]) -> Result<MacroEval, LiquidError> {
        let (lx, ly) = box_lengths(q, self.reference)?;
        let ev = volumetric_strain(q, self.reference)?;
        let c = self.coefficient();
        let mut out = MacroEval {
            energy: 0.5 * c * ev * ev,
            ..MacroEval::default()
        };
        out.grad[0] = c * ev / lx;
        out.grad[1] = c * ev / ly;
        out.hess[0][0] = c * (1.0 - ev) / (lx * lx);
        out.hess[1][1] = c * (1.0 - ev) / (ly * ly);
        out.hess[0][1] = c / (lx * ly);
        out.hess[1][0] = out.hess[0][1];
        Ok(out)
    }

    /// The liquid's stress contribution at `q` (eq. 4.10 applied to `F_liq = ∂E/∂Q`):
    /// `σ1 = F1/ly = σ2 = F2/lx = c εv / A`, `τ = 0`, pressure `p = −σ1`.
    pub fn stress(&self, q: [f64; 3]) -> Result<LiquidStress, LiquidError> {
        let (lx, ly) = box_lengths(q, self.reference)?;
        let ev = volumetric_strain(q, self.reference)?;
        Ok(LiquidStress::from_pressure(
            -self.coefficient() * ev / (lx * ly),
        ))
    }

    /// The thesis stiffness (5.5), `(1 − f0) k [[ly/lx, 1], [1, lx/ly]]`, at the box `lx × ly`.
    /// It equals [`eval`](Self::eval)'s Hessian at the reference box; elsewhere it is the
    /// thesis's small-strain tangent.
    pub fn thesis_stiffness(&self, lx: f64, ly: f64) -> [[f64; 2]; 2] {
        let s = (1.0 - self.area_fraction) * self.bulk_modulus;
        [[s * ly / lx, s], [s, s * lx / ly]]
    }

    /// The largest eigenvalue of the liquid's Hessian at the reference box,
    /// `(1 − f0) k (ly0/lx0 + lx0/ly0)`; the other one is 0 (the shape change at fixed area).
    /// Divided by the network's macro stiffness it estimates the condition number the penalty
    /// adds to the system (see [`crate::conditioning`]).
    pub fn stiff_eigenvalue(&self) -> f64 {
        let r = self.reference;
        (1.0 - self.area_fraction) * self.bulk_modulus * (r.ly0 / r.lx0 + r.lx0 / r.ly0)
    }
}

/// The network area fraction `f = N L D / (lx0 ly0)` (thesis eq. 5.3) for a network of total
/// filament length `total_length` (`N L`, `≥ 0`) and filament diameter `diameter` (`D ≥ 0`), both in
/// the length unit of the box. Errors unless `0 ≤ f < 1`.
pub fn area_fraction(
    total_length: f64,
    diameter: f64,
    reference: ReferenceBox,
) -> Result<f64, LiquidError> {
    check_diameter(diameter)?;
    in_range(
        total_length.is_finite() && total_length >= 0.0,
        "total_length",
        total_length,
        "finite and ≥ 0 (units of L)",
    )?;
    let area = reference.area();
    let f = total_length * diameter / area;
    if f.is_nan() || f >= 1.0 {
        return Err(LiquidError::AreaFractionTooLarge {
            fraction: f,
            diameter,
            total_length,
            area,
            max_diameter: if total_length > 0.0 {
                area / total_length
            } else {
                f64::INFINITY
            },
        });
    }
    Ok(f)
}

/// The logarithmic strains `[ε1, ε2] = [ln(1 + U1/lx0), ln(1 + U2/ly0)]` of eq. 5.8, computed with
/// `ln_1p` so that small strains keep full relative precision.
pub fn log_strains(q: [f64; 3], reference: ReferenceBox) -> Result<[f64; 2], LiquidError> {
    box_lengths(q, reference)?;
    Ok([
        (q[0] / reference.lx0).ln_1p(),
        (q[1] / reference.ly0).ln_1p(),
    ])
}

/// The logarithmic volumetric strain `εv = ε1 + ε2 = ln(lx ly / (lx0 ly0))`.
pub fn volumetric_strain(q: [f64; 3], reference: ReferenceBox) -> Result<f64, LiquidError> {
    let [e1, e2] = log_strains(q, reference)?;
    Ok(e1 + e2)
}
