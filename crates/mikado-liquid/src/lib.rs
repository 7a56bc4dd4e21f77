//! The liquid cell of thesis ch. 5: a network immersed in a liquid that resists changes of the
//! cell area, either as a bulk-modulus penalty or exactly.
//!
//! The liquid acts only on the macroscopic DOFs `Q = [U1, U2, U12]` of the periodic RVE
//! (`lx = lx0 + U1`, `ly = ly0 + U2`, the top edge sheared by `U12`, see
//! [`mikado_core::MacroDof`]); it adds no unknown of its own and has no shear stiffness, so the
//! area `A = lx ly` of the sheared box is all it sees.
//!
//! # The thesis's model (eq. 5.1–5.5)
//! The liquid carries a uniform hydrostatic stress `σm = ½(σ1 + σ2) = k εv = k(ε1 + ε2)` (5.1),
//! weighted by the liquid's share `1 − f` of the cell, with the network area fraction
//! `f = N L D/(lx ly)` (5.3, `D` the filament diameter). Its virtual work
//! `δw = lx ly (1 − f) k εv δεv` (5.2) gives the force (5.4) and the stiffness (5.5)
//! `(1 − f) k [[ly/lx, 1], [1, lx/ly]]` on `[U1, U2]`. The strains are logarithmic (5.8):
//! `ε1 = ln(1 + U1/lx0)`, `ε2 = ln(1 + U2/ly0)`.
//!
//! # What this crate implements
//! * [`PenaltyLiquid`]: the energy `E = (1 − f0) k A0 εv²/2` with the volume measure
//!   `εv = ln(A/A0) = ε1 + ε2` (exactly the thesis's `ε1 + ε2` with the strains of 5.8), its
//!   gradient and Hessian. At the reference box the Hessian is exactly (5.5) and the force is
//!   (5.4) to first order; away from it they stay the exact derivatives of one energy (a Hencky
//!   bulk law), so force and tangent are consistent at any strain (the thesis code's tangent
//!   (5.5) at the current box is not the derivative of any force it applies). The logarithm also makes
//!   `E → ∞` as `A → 0`, a barrier against the collapse of §4.3. `f0 = N L D/(lx0 ly0)` is taken
//!   at the **reference** area: `(1 − f0) A0 = A0 − N L D` is the liquid's own reference area,
//!   which keeps the term one energy (see [`PenaltyLiquid`]).
//! * [`incompressible`]: exact incompressibility `lx ly = lx0 ly0` by eliminating `U2 = g(U1)`
//!   (or `U1 = h(U2)`) with exact `g'`, `g''`; [`plan_incompressible`] says which DOF a BC set
//!   eliminates and rejects inconsistent sets; [`incompressible_pressure`] recovers the pressure
//!   as the multiplier from the network forces.
//! * [`hooks`]: the liquid inside `mikado-rve`: [`PenaltyLiquid`] is a
//!   [`MacroTerm`](mikado_rve::MacroTerm), [`AreaConstraint`] a
//!   [`MacroConstraint`](mikado_rve::MacroConstraint); [`prepare_loading`] adapts a loading to
//!   exact incompressibility and [`incompressible_stress`] gives the pressure at a converged
//!   state. The hooks' module docs say how total and network stresses and `energy_liquid` are
//!   read.
//! * [`LiquidSpec`]: the serde scene type (`model = "none" | "penalty" | "incompressible"`),
//!   validated, built into a [`Liquid`].
//! * [`conditioning`]: why a huge `k` (2.15·10⁹, the thesis code's value) breaks neither the
//!   conditioning nor the convergence, and where its limits are.
//!
//! # Units and signs
//! Lengths in units of the filament length `L`, forces in units of `EA`: the bulk modulus `k`
//! is a 2-D stress, in units of `EA/L`; energies are in `EA·L`; `D` is in units of `L`.
//! Stresses are tension positive. The liquid's conjugate forces are `F_liq = ∂E_liq/∂Q` and its
//! stress contribution follows eq. 4.10, `σ1 = F1/ly`, `σ2 = F2/lx`, `τ = F12/lx = 0`; it is
//! isotropic, `σ1 = σ2 = −p`, with the **pressure `p` positive in compression**. Reported
//! stresses add it to the network's: `σ1_total = σ1_network + σ1_liquid` (and so for `σ2`; `τ`
//! is the network's alone), see [`LiquidStress::add_to`]. A network that wants to shrink
//! (`F_net > 0`) compresses the liquid (`p > 0`).
//!
//! # Example
//! ```
//! use mikado_liquid::{PenaltyLiquid, ReferenceBox, THESIS_BULK_MODULUS};
//! let cell = ReferenceBox::new(4.0, 4.0)?;
//! // 208 filaments of length 1 (ρ̄ = 13 in a 4 × 4 box), diameter 7e-4 L.
//! let liquid = PenaltyLiquid::from_network(THESIS_BULK_MODULUS, 7e-4, 208.0, cell)?;
//! // Pure shear at a fixed box: no volume change, no energy, no force.
//! let e = liquid.eval([0.0, 0.0, 1.2])?;
//! assert_eq!(e.energy, 0.0);
//! assert_eq!(e.grad, [0.0; 3]);
//! // An isochoric stretch costs nothing either: (4 + 1)(4 − 0.8) = 16.
//! assert!(liquid.energy([1.0, -0.8, 0.0]) < 1e-12 * liquid.coefficient());
//! # Ok::<(), mikado_liquid::LiquidError>(())
//! ```
#![warn(missing_docs)]

mod error;
pub mod hooks;
pub mod incompressible;
pub mod penalty;
mod spec;

pub use error::LiquidError;
pub use hooks::{incompressible_stress, prepare_loading, IncompressibleLoading};
pub use incompressible::{
    area_error, incompressible_pressure, plan_incompressible, plan_stages, AreaConstraint, AxisBc,
    IncompressiblePlan, AREA_TOLERANCE,
};
pub use penalty::{area_fraction, log_strains, volumetric_strain, PenaltyLiquid};
pub use spec::{IncompressibleLiquid, Liquid, LiquidModel, LiquidSpec, DEFAULT_DIAMETER};

/// The energy/gradient/Hessian triple of a term on `Q = [U1, U2, U12]` (fields `energy`,
/// `grad`, `hess`), shared with `mikado-rve`'s [`MacroTerm`](mikado_rve::MacroTerm) hook.
pub use mikado_rve::MacroEval;

use error::in_range;
use mikado_core::MacroDof;
use serde::{Deserialize, Serialize};

/// The bulk modulus of the thesis code (App. A, `liquid.f`: `k = 2.15D9`), in units of `EA/L`.
pub const THESIS_BULK_MODULUS: f64 = 2.15e9;

/// The reference (undeformed) box `lx0 × ly0` of the periodic cell, units of `L`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceBox {
    /// Reference width along e1.
    pub lx0: f64,
    /// Reference height along e2.
    pub ly0: f64,
}

impl ReferenceBox {
    /// A validated box: both lengths finite and `> 0`.
    pub fn new(lx0: f64, ly0: f64) -> Result<Self, LiquidError> {
        for (field, value) in [("lx0", lx0), ("ly0", ly0)] {
            in_range(
                value.is_finite() && value > 0.0,
                field,
                value,
                "finite and > 0 (units of L)",
            )?;
        }
        Ok(Self { lx0, ly0 })
    }

    /// The reference area `A0 = lx0 ly0`.
    pub fn area(&self) -> f64 {
        self.lx0 * self.ly0
    }
}

/// The current box edges `(lx, ly) = (lx0 + U1, ly0 + U2)` at `q = [U1, U2, U12]`; errors if
/// either is not finite or `≤ 0`.
pub fn box_lengths(q: [f64; 3], reference: ReferenceBox) -> Result<(f64, f64), LiquidError> {
    let lx = reference.lx0 + q[0];
    let ly = reference.ly0 + q[1];
    if !(q[0].is_finite() && lx > 0.0) {
        return Err(LiquidError::BoxNotPositive {
            dof: MacroDof::U1,
            value: q[0],
            reference: reference.lx0,
        });
    }
    if !(q[1].is_finite() && ly > 0.0) {
        return Err(LiquidError::BoxNotPositive {
            dof: MacroDof::U2,
            value: q[1],
            reference: reference.ly0,
        });
    }
    Ok((lx, ly))
}

/// The liquid's hydrostatic pressure and its contribution to the cell stresses.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct LiquidStress {
    /// Hydrostatic pressure `p`, positive in compression, per unit cell area (the `1 − f`
    /// weighting of eq. 5.2 included), units of `EA/L`.
    pub pressure: f64,
    /// Contribution to `σ1` (`F1_liq/ly`), tension positive: `−p`.
    pub sigma1: f64,
    /// Contribution to `σ2` (`F2_liq/lx`), tension positive: `−p`.
    pub sigma2: f64,
}

impl LiquidStress {
    /// The isotropic stress of pressure `p`: `σ1 = σ2 = −p`.
    pub fn from_pressure(p: f64) -> Self {
        Self {
            pressure: p,
            sigma1: -p,
            sigma2: -p,
        }
    }

    /// The total stresses `[σ1, σ2, τ]` from the network's `[σ1, σ2, τ]`:
    /// `σ1 + σ1_liq`, `σ2 + σ2_liq`, `τ` unchanged (the liquid has no shear stiffness).
    pub fn add_to(&self, network: [f64; 3]) -> [f64; 3] {
        [
            network[0] + self.sigma1,
            network[1] + self.sigma2,
            network[2],
        ]
    }
}

pub mod conditioning {
    //! Why a huge bulk modulus breaks neither the conditioning nor the convergence.
    //!
    //! The thesis code uses `k = 2.15·10⁹ EA/L` ([`THESIS_BULK_MODULUS`](crate::THESIS_BULK_MODULUS)).
    //! Three ways keep that harmless; the first avoids it altogether.
    //!
    //! 1. **Exact elimination** ([`crate::incompressible`]): `U2 = g(U1)` replaces the penalty.
    //!    The reduced tangent contains only the network's terms, chained through `g'` and `g''`,
    //!    which are `O(1)` (`g' = −ly/lx`, `g'' = 2 lx0 ly0/lx³`): no `k` appears, the condition
    //!    number is the network's, and the area is kept to rounding, for any BC set. This is the
    //!    recommended model when the liquid is meant to be incompressible.
    //!
    //! 2. **The penalty, and what its stiffness does.** The liquid's 2 × 2 Hessian on
    //!    `[U1, U2]` has, at the reference box, the eigenvalues `0` (shape change at fixed area)
    //!    and `λk = (1 − f0) k (ly/lx + lx/ly)` (≈ `2k` for a square cell) along the single
    //!    direction `∇εv ∝ [1/lx, 1/ly]`. Added to a network tangent whose softest macro
    //!    stiffness is `s`, the condition number grows like `κ ≈ λk/s`, i.e. linearly in `k`
    //!    divided by the network stiffness (checked in the tests on a 2-DOF model).
    //!    * *Jacobi scaling* (`D^{-1/2} K D^{-1/2}`, done by `mikado-solve`) removes the
    //!      ill-conditioning that comes from units (rotations next to displacements, short next to
    //!      long elements, `k` next to `EA/L` on the diagonal); it cannot remove `λk/s`, which is
    //!      physical, but it makes the stiff direction a unit-scale rank-one term.
    //!    * *A Cholesky factorisation* (`LLᵀ`, or `LDLᵀ` when a shift is not wanted) is backward
    //!      stable, and this ill-conditioning is of the benign, structured kind of penalty
    //!      methods: the large eigenvalue belongs to one known direction. With `K = s I + k a aᵀ`
    //!      on `[U1, U2]`, the second pivot `d2 = s + k a2² − (k a1 a2)²/(k a1² + s) =
    //!      s (1 + a2²/a1²)·(1 + O(s/k))` is a difference of `O(k)` numbers and carries a relative
    //!      error `≈ ε_machine k/s`: it stays positive and meaningful as long as
    //!      `k/s ≪ 1/ε_machine ≈ 10¹⁶`. The error one solve leaves is then `≈ ε_machine κ` in the
    //!      soft directions (2–3 digits left at `κ ≈ 10¹³`, e.g. `k = 2.15·10⁹` against network
    //!      stiffnesses of `10⁻⁴ EA/L`) and is removed by the next Newton iterations, because the
    //!      residual is evaluated exactly from the energy's gradient. The 2-DOF model test does
    //!      precisely this (Jacobi scaling + `LDLᵀ` + Newton) at `k = 2.15·10⁹`.
    //!    * *Newton's convergence.* The constant-area set `lx ly = A0` is curved in `(U1, U2)`,
    //!      so a Newton update `δ` along it leaves an area error `≈ (δ/l)²`, which the penalty
    //!      turns into a force `≈ c (δ/l)²/l`; the next iteration removes it. The quadratic basin
    //!      in the stiff direction thus shrinks like `1/k`, and a huge `k` costs a few extra
    //!      iterations per load step, not divergence: measured 5 → 8 per step (k = 10⁴ → 2.15·10⁹)
    //!      on the 2-DOF model ramped in 50 steps, and 2.0 / 2.9 / 5.3 (k = 10⁴ / 10⁶ / 2.15·10⁹)
    //!      against 1.7 with the exact elimination for shear at a free box on a small network
    //!      through `mikado-solve` (tests `stepping_at_huge_bulk_modulus_costs_few_extra_iterations`
    //!      and `thesis_bulk_modulus_converges_through_the_solver`). The issue's target of ≤ 4
    //!      iterations per step is met by the elimination; with the penalty use a moderate `k`
    //!      (the area error is `≈ |p|/k` anyway) or accept the extra iterations.
    //!
    //! 3. **The residual floor — the real limit.** The liquid's force `c εv/lx` is a product of
    //!    a huge `c = (1 − f0) k A0` and a tiny `εv = O(p/k)`. `εv` is evaluated with `ln_1p` from
    //!    `U1`, `U2`, whose own rounding is `ε_machine |U|`, so its absolute error is about
    //!    `ε_machine (|ε1| + |ε2|)` and the liquid force is only known to
    //!    `≈ c ε_machine (|ε1| + |ε2|)/l`. For `k = 2.15·10⁹`, a 4L × 4L cell and strains of
    //!    30 %, that is `≈ 3.4·10¹⁰ · 1.1·10⁻¹⁶ · 0.6 / 4 ≈ 6·10⁻⁷ EA`. A Newton force tolerance
    //!    (`mikado-solve`'s `residual_tol · EA`) must sit above that floor (at a fixed box,
    //!    `ε1 = ε2 = 0`, the floor is 0); this is an upper estimate — on the small test network
    //!    at `k = 2.15·10⁹` a tolerance of `10⁻⁸ EA` converges and `10⁻¹⁰ EA` stalls at
    //!    `2·10⁻¹⁰ EA`. The exact elimination has no such floor.
    //!
    //! Penalty accuracy: the area error is `εv ≈ −p A0/((1 − f0) k A0)·(A/A0) ≈ −p/((1 − f0) k)`,
    //! i.e. it falls as `1/k` (tested on the 2-DOF model of a liquid plus linear springs): with
    //! network stresses `p ~ 10⁻³ EA/L` and `k = 2.15·10⁹` the area is kept to `≈ 5·10⁻¹³`.
}

#[cfg(test)]
mod tests;
