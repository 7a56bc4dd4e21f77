//! The typed errors of the crate.

use mikado_core::MacroDof;

/// Bad input to the liquid cell: an out-of-range parameter, an inverted box, or a boundary
/// condition set that contradicts exact incompressibility. Every message names the field and the
/// allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LiquidError {
    /// A scalar parameter is outside its allowed range.
    #[error("{field} = {value:?} is not allowed: it must be {allowed}")]
    OutOfRange {
        /// The offending field (`bulk_modulus`, `diameter`, `lx0`, `ly0`, `total_length`, ...).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },

    /// The network covers the whole cell or more: `f = N L D / (lx0 ly0) ≥ 1` (thesis eq. 5.3)
    /// leaves no liquid.
    #[error(
        "network area fraction f = (total filament length × diameter) / (lx0 ly0) = \
         {total_length} × {diameter} / {area} = {fraction} is not allowed: it must be < 1 \
         (0 ≤ diameter < {max_diameter})"
    )]
    AreaFractionTooLarge {
        /// The computed fraction `f`.
        fraction: f64,
        /// The filament diameter `D` given.
        diameter: f64,
        /// The total filament length `N L` used.
        total_length: f64,
        /// The reference cell area `lx0 ly0`.
        area: f64,
        /// The largest diameter that keeps `f < 1`.
        max_diameter: f64,
    },

    /// A macro displacement inverts or collapses the box: `lx = lx0 + U1 ≤ 0` or
    /// `ly = ly0 + U2 ≤ 0`, or it is not finite.
    #[error(
        "{dof} = {value} is not allowed: the box edge {reference} + {dof} must stay finite and > 0 \
         ({dof} > -{reference})"
    )]
    BoxNotPositive {
        /// The macro DOF whose value is wrong (`U1` or `U2`).
        dof: MacroDof,
        /// Its value.
        value: f64,
        /// The reference edge length it is added to (`lx0` or `ly0`).
        reference: f64,
    },

    /// Exact incompressibility with both `U1` and `U2` prescribed, at values that do not keep the
    /// area: `(1 + U1/lx0)(1 + U2/ly0)` differs from 1.
    #[error(
        "incompressible liquid with U1 = {u1} and U2 = {u2} both prescribed: the area ratio \
         (1 + U1/lx0)(1 + U2/ly0) = {ratio} must equal 1 within {tolerance}; prescribe only one \
         of U1, U2 (the other follows from lx·ly = lx0·ly0) or leave one force-free"
    )]
    InconsistentPrescription {
        /// Prescribed `U1`.
        u1: f64,
        /// Prescribed `U2`.
        u2: f64,
        /// `(1 + U1/lx0)(1 + U2/ly0)`.
        ratio: f64,
        /// The tolerance on `|ratio − 1|`.
        tolerance: f64,
    },

    /// A stage holds one box DOF and drives the other with exact incompressibility: the area
    /// would change.
    #[error(
        "stage {stage}: with an incompressible liquid one of U1, U2 is held while the other is \
         driven, which changes the area; leave one of them force-free (it then follows from \
         lx·ly = lx0·ly0)"
    )]
    HeldAndDriven {
        /// The stage index (from 0).
        stage: usize,
    },

    /// Two stages need different DOFs eliminated, but a problem has one constraint map.
    #[error(
        "stages {first} and {second} need different macro DOFs eliminated by incompressibility \
         ({first_dependent} and {second_dependent}); one constraint map must serve the whole \
         loading: free the same DOF in every stage that frees one"
    )]
    IncompatibleStages {
        /// The first stage that decided.
        first: usize,
        /// The DOF it needs eliminated.
        first_dependent: MacroDof,
        /// The conflicting stage.
        second: usize,
        /// The DOF it needs eliminated.
        second_dependent: MacroDof,
    },

    /// A liquid model name that is not one of `none`, `penalty`, `incompressible`.
    #[error("liquid = '{0}' is not allowed: it must be one of none, penalty, incompressible")]
    UnknownModel(String),

    /// A flag that does not apply to the chosen liquid model (e.g. `--bulk-modulus` without
    /// `--liquid penalty`).
    #[error("{flag} is not allowed with liquid = {model}: it applies only to {applies_to}")]
    FlagNotApplicable {
        /// The flag given (`bulk_modulus` or `diameter`).
        flag: &'static str,
        /// The chosen model.
        model: &'static str,
        /// The models the flag applies to.
        applies_to: &'static str,
    },

    /// A state that does not fit the network problem (its length is not the number of
    /// unknowns).
    #[error("network state: {0}")]
    State(#[from] mikado_rve::RveError),
}

/// `Ok` when `ok`, else [`LiquidError::OutOfRange`] of `field = value`.
pub(crate) fn in_range(
    ok: bool,
    field: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<(), LiquidError> {
    if ok {
        Ok(())
    } else {
        Err(LiquidError::OutOfRange {
            field,
            value,
            allowed,
        })
    }
}
