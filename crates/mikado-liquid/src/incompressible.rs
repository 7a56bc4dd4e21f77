//! Exact incompressibility `lx ly = lx0 ly0` by eliminating one macro DOF, and the pressure as
//! the constraint's multiplier.
//!
//! # The constraint map
//! With `U1` independent, the area is kept by
//!
//! ```text
//! U2 = g(U1) = lx0 ly0 / (lx0 + U1) − ly0 = −ly0 U1 / (lx0 + U1)
//! g'(U1)  = −lx0 ly0 / lx²  = −ly / lx
//! g''(U1) = 2 lx0 ly0 / lx³
//! ```
//!
//! and symmetrically `U1 = h(U2) = −lx0 U2 / (ly0 + U2)` with `U2` independent. The form
//! `−ly0 U1/(lx0 + U1)` has no cancellation, so `(1 + U1/lx0)(1 + U2/ly0) = 1` holds to a few
//! ulps at any strain. No penalty, no extra unknown and no stiff term enter the system: the
//! assembly replaces the dependent DOF by `g` through the chain rule,
//! `∂E/∂x = ∂E/∂x + ∂E/∂U2 g'` and
//! `∂²E/∂x² = H_xx + H_x2 g' + g' H_2x + H_22 g'² + (∂E/∂U2) g''` for `x = U1`.
//!
//! # Which DOF is eliminated ([`plan_incompressible`])
//! | `U1`            | `U2`            | plan                                                   |
//! |-----------------|-----------------|--------------------------------------------------------|
//! | force-controlled | force-controlled | eliminate `U2 = g(U1)`, `U1` stays free              |
//! | prescribed      | force-controlled | eliminate `U2 = g(U1)`: the box is fully determined    |
//! | force-controlled | prescribed      | eliminate `U1 = h(U2)` (tension/compression along e2, §5.3) |
//! | prescribed      | prescribed      | nothing eliminated, allowed only if the values keep the area (the fixed box does) |
//!
//! ("prescribed" includes held at the stage-start value; [`plan_stages`] makes one choice that
//! suits every stage of a loading.)
//!
//! # The pressure
//! The constrained equilibrium is stationarity of `E_net − Σ F_ext,i Q_i + p c(Q)` with
//! `c(Q) = lx ly − lx0 ly0`, `∇c = [ly, lx, 0]`. The liquid's conjugate forces are
//! `F_liq = −p ∇c`, so its stress contribution is isotropic, `σ1 = F1/ly = σ2 = F2/lx = −p`
//! (tension positive, `p > 0` in compression) exactly as for the penalty liquid. On every
//! force-controlled axis `i ∈ {1, 2}` equilibrium reads `F_net,i − p ∇c_i = F_ext,i`, hence
//!
//! ```text
//! p = Σ_free ∇c_i (F_net,i − F_ext,i) / Σ_free ∇c_i²
//! ```
//!
//! (for one free axis simply `p = (F_net,i − F_ext,i)/∇c_i`; with both free the two equations
//! agree at equilibrium because `g' = −ly/lx`, and the least-squares form is the robust choice
//! away from it). `F_net` are the partial derivatives of the network energy with respect to `U1`
//! and `U2`, the dependent one treated as independent. If both `U1` and `U2` are prescribed the
//! reactions carry any pressure and `p` is undetermined; it is reported as 0 (the thesis's
//! fixed-box network "has nothing to do with the liquid", §5.2). The liquid stores no energy.

use crate::error::in_range;
use crate::{box_lengths, LiquidError, LiquidStress, ReferenceBox};
use mikado_core::MacroDof;
use serde::{Deserialize, Serialize};

/// The tolerance on `|(1 + U1/lx0)(1 + U2/ly0) − 1|` when both `U1` and `U2` are prescribed
/// together with exact incompressibility (the issue's area tolerance, a few hundred ulps).
pub const AREA_TOLERANCE: f64 = 1e-12;

/// The area constraint `lx ly = lx0 ly0` written as `dependent = g(independent)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AreaConstraint {
    reference: ReferenceBox,
    dependent: MacroDof,
}

impl AreaConstraint {
    /// `U2 = g(U1) = lx0 ly0/(lx0 + U1) − ly0`.
    pub fn eliminate_u2(reference: ReferenceBox) -> Self {
        Self {
            reference,
            dependent: MacroDof::U2,
        }
    }

    /// `U1 = h(U2) = lx0 ly0/(ly0 + U2) − lx0`.
    pub fn eliminate_u1(reference: ReferenceBox) -> Self {
        Self {
            reference,
            dependent: MacroDof::U1,
        }
    }

    /// The reference box.
    pub fn reference(&self) -> ReferenceBox {
        self.reference
    }

    /// The eliminated (dependent) DOF: `U1` or `U2`.
    pub fn dependent(&self) -> MacroDof {
        self.dependent
    }

    /// The DOF it is a function of: `U2` or `U1`.
    pub fn independent(&self) -> MacroDof {
        match self.dependent {
            MacroDof::U1 => MacroDof::U2,
            _ => MacroDof::U1,
        }
    }

    /// `(reference length of the independent DOF, reference length of the dependent DOF)`.
    fn lengths(&self) -> (f64, f64) {
        let r = self.reference;
        match self.dependent {
            MacroDof::U1 => (r.ly0, r.lx0),
            _ => (r.lx0, r.ly0),
        }
    }

    /// `[g(x), g'(x), g''(x)]` at the independent DOF's value `x`. Errors if `x` collapses or
    /// inverts the box (`l0 + x ≤ 0`) or is not finite.
    pub fn derivatives(&self, x: f64) -> Result<[f64; 3], LiquidError> {
        let (i0, d0) = self.lengths();
        let li = i0 + x;
        if !(x.is_finite() && li > 0.0) {
            return Err(LiquidError::BoxNotPositive {
                dof: self.independent(),
                value: x,
                reference: i0,
            });
        }
        Ok([
            -d0 * x / li,
            -i0 * d0 / (li * li),
            2.0 * i0 * d0 / (li * li * li),
        ])
    }

    /// `g(x)`, the dependent DOF's value.
    pub fn value(&self, x: f64) -> Result<f64, LiquidError> {
        Ok(self.derivatives(x)?[0])
    }

    /// The macro state `q = [U1, U2, U12]` with the dependent entry replaced by `g` of the
    /// independent one.
    pub fn complete(&self, mut q: [f64; 3]) -> Result<[f64; 3], LiquidError> {
        q[self.dependent.index()] = self.value(q[self.independent().index()])?;
        Ok(q)
    }

    /// The constraint residual `(1 + U1/lx0)(1 + U2/ly0) − 1` at `q` (0 on the constraint).
    pub fn area_error(&self, q: [f64; 3]) -> f64 {
        area_error(q, self.reference)
    }
}

/// `(1 + U1/lx0)(1 + U2/ly0) − 1 = A/A0 − 1`, the relative area error at `q = [U1, U2, U12]`.
pub fn area_error(q: [f64; 3], reference: ReferenceBox) -> f64 {
    let a = q[0] / reference.lx0;
    let b = q[1] / reference.ly0;
    a + b + a * b
}

/// How one box DOF (`U1` or `U2`) is driven in a loading stage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisBc {
    /// The displacement is driven to this value over the stage (units of length).
    Prescribed(f64),
    /// The displacement is held at its value at the stage start.
    Hold,
    /// The displacement is free and the conjugate external force is given (0 = force-free).
    Force(f64),
}

impl AxisBc {
    fn is_force(self) -> bool {
        matches!(self, AxisBc::Force(_))
    }
}

/// What exact incompressibility does to a loading's box boundary conditions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum IncompressiblePlan {
    /// `U1` and `U2` are prescribed or held in every stage, at area-preserving values (e.g. the
    /// fixed box): nothing is eliminated and the pressure is reported as 0.
    BoxPrescribed,
    /// One DOF is eliminated through the constraint map, for every stage. On a stage where the
    /// dependent DOF is prescribed or held too, its prescription is implied by the independent
    /// one (checked here) and must not be passed to the solver: it is not an unknown.
    Eliminate(AreaConstraint),
}

impl IncompressiblePlan {
    /// The constraint map, if a DOF is eliminated.
    pub fn constraint(&self) -> Option<AreaConstraint> {
        match self {
            IncompressiblePlan::BoxPrescribed => None,
            IncompressiblePlan::Eliminate(c) => Some(*c),
        }
    }
}

/// Decides, for the boundary conditions of `U1` and `U2` in one stage, which macro DOF exact
/// incompressibility eliminates (the table in the [module docs](self)); see [`plan_stages`].
pub fn plan_incompressible(
    u1: AxisBc,
    u2: AxisBc,
    reference: ReferenceBox,
) -> Result<IncompressiblePlan, LiquidError> {
    plan_stages(&[(u1, u2)], reference)
}

/// Decides which macro DOF exact incompressibility eliminates for a whole loading (one
/// `(U1, U2)` pair of boundary conditions per stage, in order), and checks that every stage is
/// consistent with `lx ly = lx0 ly0`. A network problem has one constraint map for all stages,
/// so the choice must suit each:
///
/// * `(prescribed or held, force)` needs `U2 = g(U1)`; `(force, prescribed or held)` needs
///   `U1 = h(U2)` (tension along e2 with `F1 = 0`, §5.3); `(force, force)` takes either
///   (`U2 = g(U1)` if nothing else decides);
/// * `(held, held)` keeps the area the previous stage left (the fixed box after a pre-strain);
/// * `(prescribed a, prescribed b)` is allowed only if `|(1 + a/lx0)(1 + b/ly0) − 1| ≤`
///   [`AREA_TOLERANCE`]; `(held, prescribed)` and `(prescribed, held)` change the area and are
///   rejected (free the other DOF instead);
/// * a stage needing `U1` eliminated and another needing `U2` eliminated cannot share one map:
///   [`LiquidError::IncompatibleStages`];
/// * a prescribed value must keep its box edge positive.
///
/// If no stage leaves `U1` or `U2` free, nothing is eliminated ([`IncompressiblePlan::BoxPrescribed`]).
pub fn plan_stages(
    stages: &[(AxisBc, AxisBc)],
    reference: ReferenceBox,
) -> Result<IncompressiblePlan, LiquidError> {
    let mut needs: Option<(MacroDof, usize)> = None;
    let mut any_free = false;
    for (stage, &(u1, u2)) in stages.iter().enumerate() {
        let p1 = if let AxisBc::Prescribed(v) = u1 {
            v
        } else {
            0.0
        };
        let p2 = if let AxisBc::Prescribed(v) = u2 {
            v
        } else {
            0.0
        };
        box_lengths([p1, p2, 0.0], reference)?;
        for (field, bc) in [("F1", u1), ("F2", u2)] {
            if let AxisBc::Force(f) = bc {
                in_range(f.is_finite(), field, f, "finite")?;
            }
        }
        let dependent = match (u1, u2) {
            (AxisBc::Prescribed(a), AxisBc::Prescribed(b)) => {
                let err = area_error([a, b, 0.0], reference);
                if err.abs() > AREA_TOLERANCE {
                    return Err(LiquidError::InconsistentPrescription {
                        u1: a,
                        u2: b,
                        ratio: 1.0 + err,
                        tolerance: AREA_TOLERANCE,
                    });
                }
                None
            }
            (AxisBc::Hold, AxisBc::Hold) => None,
            (AxisBc::Hold, AxisBc::Prescribed(_)) | (AxisBc::Prescribed(_), AxisBc::Hold) => {
                return Err(LiquidError::HeldAndDriven { stage });
            }
            (AxisBc::Force(_), AxisBc::Force(_)) => {
                any_free = true;
                None
            }
            (AxisBc::Force(_), _) => {
                any_free = true;
                Some(MacroDof::U1)
            }
            (_, AxisBc::Force(_)) => {
                any_free = true;
                Some(MacroDof::U2)
            }
        };
        if let Some(d) = dependent {
            match needs {
                Some((prev, first)) if prev != d => {
                    return Err(LiquidError::IncompatibleStages {
                        first,
                        first_dependent: prev,
                        second: stage,
                        second_dependent: d,
                    });
                }
                None => needs = Some((d, stage)),
                _ => {}
            }
        }
    }
    Ok(match needs {
        Some((MacroDof::U1, _)) => {
            IncompressiblePlan::Eliminate(AreaConstraint::eliminate_u1(reference))
        }
        Some(_) => IncompressiblePlan::Eliminate(AreaConstraint::eliminate_u2(reference)),
        None if any_free => IncompressiblePlan::Eliminate(AreaConstraint::eliminate_u2(reference)),
        None => IncompressiblePlan::BoxPrescribed,
    })
}

/// The incompressible liquid's pressure and stress contribution at a converged state, recovered
/// as the constraint's multiplier (see the [module docs](self)):
/// `p = Σ_free ∇c_i (F_net,i − F_ext,i) / Σ_free ∇c_i²` over the force-controlled axes, with
/// `∇c = [ly, lx]`; `p = 0` if both axes are prescribed or held.
///
/// `net_forces = [F1_net, F2_net]` are `∂E_net/∂U1` and `∂E_net/∂U2` at `q`, the dependent DOF
/// treated as independent (units of force).
pub fn incompressible_pressure(
    q: [f64; 3],
    reference: ReferenceBox,
    net_forces: [f64; 2],
    u1: AxisBc,
    u2: AxisBc,
) -> Result<LiquidStress, LiquidError> {
    let (lx, ly) = box_lengths(q, reference)?;
    for (field, value) in [("F1_net", net_forces[0]), ("F2_net", net_forces[1])] {
        in_range(value.is_finite(), field, value, "finite")?;
    }
    let grad_c = [ly, lx];
    let mut num = 0.0;
    let mut den = 0.0;
    for (i, bc) in [u1, u2].into_iter().enumerate() {
        if let AxisBc::Force(f_ext) = bc {
            in_range(
                f_ext.is_finite(),
                if i == 0 { "F1" } else { "F2" },
                f_ext,
                "finite",
            )?;
            num += grad_c[i] * (net_forces[i] - f_ext);
            den += grad_c[i] * grad_c[i];
        }
    }
    let p = if u1.is_force() || u2.is_force() {
        num / den
    } else {
        0.0
    };
    Ok(LiquidStress::from_pressure(p))
}
