//! Small shared vocabulary of the mikado workspace.
//!
//! Every crate of mikado speaks in these types, so they are kept tiny and stable:
//!
//! * index newtypes for the index spaces of a network and of a linear system
//!   ([`NodeId`], [`FilamentId`], [`CrosslinkId`], [`SegmentId`], [`ElementId`],
//!   [`RotationId`], [`EquationId`]), so that a node index can never be used as an equation
//!   index by mistake;
//! * [`Dof`], the three degrees of freedom of a planar beam node, and [`MacroDof`], the three
//!   macroscopic degrees of freedom `Q = [U1, U2, U12]` of the periodic RVE (thesis eq. 4.10a);
//! * [`Section`], the independent stretching and bending stiffness of a filament (thesis §3.1).
//!
//! # Units and conventions
//! mikado is unit-agnostic, but all of its reports use the filament length `L` as the unit of
//! length and the stretching stiffness `EA` as the unit of force, as the thesis does
//! (σ̄ = σ L / EA, eq. 4.12). Rotations are in radians, counter-clockwise positive about e3.
#![warn(missing_docs)]

use serde::{Deserialize, Serialize};
use std::fmt;

macro_rules! index_newtype {
    ($(#[$meta:meta])* $name:ident, $prefix:literal) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub u32);

        impl $name {
            /// Creates the id from a `usize` index. Never panics: an index beyond `u32::MAX`
            /// gives the id `u32::MAX`, which lies past every table (no table of 4·10⁹ items is
            /// ever built), so a bounds-checked lookup with it finds nothing, as it should for
            /// the index given. [`try_new`](Self::try_new) reports the overflow instead.
            #[inline]
            pub fn new(index: usize) -> Self {
                Self(u32::try_from(index).unwrap_or(u32::MAX))
            }

            /// The id of `index`, `None` if it does not fit in a `u32`.
            #[inline]
            pub fn try_new(index: usize) -> Option<Self> {
                u32::try_from(index).ok().map(Self)
            }

            /// The id as a `usize` index into the table it belongs to.
            #[inline]
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, concat!($prefix, "{}"), self.0)
            }
        }
    };
}

index_newtype!(
    /// A node of the meshed network (a crosslink, an interior beam node, or a unit-cell plate node).
    NodeId, "node "
);
index_newtype!(
    /// A filament of the generated network.
    FilamentId, "filament "
);
index_newtype!(
    /// A crosslink: a crossing of two filaments, possibly through a periodic image.
    CrosslinkId, "crosslink "
);
index_newtype!(
    /// A segment: the section of one filament between two consecutive crosslinks.
    SegmentId, "segment "
);
index_newtype!(
    /// A beam element of the mesh.
    ElementId, "element "
);
index_newtype!(
    /// A rotational degree of freedom. With rigid crosslinks there is one per node; with hinged
    /// crosslinks a crosslink node carries one rotation per filament through it.
    RotationId, "rotation "
);
index_newtype!(
    /// An equation (an unknown) of an assembled linear or nonlinear system.
    EquationId, "equation "
);

/// A degree of freedom of a planar beam node: displacement along e1, along e2, and the rotation
/// about e3 (radians, counter-clockwise positive).
///
/// The thesis stores the rotation multiplied by the element length, `lφ` (eq. 3.3), to give all
/// entries the dimension of a length. mikado stores the plain angle φ in radians and scales the
/// linear system instead (see `mikado-solve`), because a network's elements have different
/// lengths and a node shared by several elements has no single `l`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Dof {
    /// Displacement along e1.
    Ux,
    /// Displacement along e2.
    Uy,
    /// Rotation about e3, radians, counter-clockwise positive.
    Rz,
}

impl Dof {
    /// All three node DOFs in storage order.
    pub const ALL: [Dof; 3] = [Dof::Ux, Dof::Uy, Dof::Rz];
}

/// A macroscopic degree of freedom of the periodic RVE (thesis §4.1, eq. 4.1–4.3, 4.10a).
///
/// * `U1`: the extension of the box along e1, `lx = lx0 + U1`; a node's right image is displaced
///   by `U1 e1` relative to the node (eq. 4.1).
/// * `U2`: the extension of the box along e2, `ly = ly0 + U2`.
/// * `U12`: the shear displacement of the top edge relative to the bottom edge; a node's top image
///   is displaced by `U12 e1 + U2 e2` (eq. 4.2). The shear strain is `Γ = U12 / ly`.
///
/// The conjugate forces are `F1 = ly σ1`, `F2 = lx σ2`, `F12 = lx τ` (eq. 4.10b).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum MacroDof {
    /// Box extension along e1.
    U1,
    /// Box extension along e2.
    U2,
    /// Shear displacement of the top edge along e1.
    U12,
}

impl MacroDof {
    /// All three macroscopic DOFs in storage order `[U1, U2, U12]`.
    pub const ALL: [MacroDof; 3] = [MacroDof::U1, MacroDof::U2, MacroDof::U12];

    /// Position in the storage order `[U1, U2, U12]`.
    pub fn index(self) -> usize {
        match self {
            MacroDof::U1 => 0,
            MacroDof::U2 => 1,
            MacroDof::U12 => 2,
        }
    }
}

impl fmt::Display for MacroDof {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MacroDof::U1 => "U1",
            MacroDof::U2 => "U2",
            MacroDof::U12 => "U12",
        })
    }
}

/// An invalid value in a [`Section`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SectionError {
    /// A stiffness was zero, negative or not finite.
    #[error("{field} = {value:?} is not allowed: it must be finite and > 0")]
    NotPositive {
        /// The offending field (`ea`, `ei` or `bending_length`).
        field: &'static str,
        /// The value given.
        value: f64,
    },
}

/// Cross-section stiffnesses of a filament, independent of each other (thesis §3.1).
///
/// `ea` is the stretching stiffness (force), `ei` the bending stiffness (force × length²). The
/// bending length `l_b = √(EI/EA)` measures their ratio.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// Stretching stiffness EA (force).
    pub ea: f64,
    /// Bending stiffness EI (force × length²).
    pub ei: f64,
}

impl Section {
    /// A validated section.
    pub fn new(ea: f64, ei: f64) -> Result<Self, SectionError> {
        let s = Section { ea, ei };
        s.validate()?;
        Ok(s)
    }

    /// A section with stretching stiffness `ea` and bending length `l_b`, so `EI = EA l_b²`.
    pub fn from_bending_length(ea: f64, bending_length: f64) -> Result<Self, SectionError> {
        if !(bending_length.is_finite() && bending_length > 0.0) {
            return Err(SectionError::NotPositive {
                field: "bending_length",
                value: bending_length,
            });
        }
        Self::new(ea, ea * bending_length * bending_length)
    }

    /// The bending length `l_b = √(EI/EA)`.
    pub fn bending_length(&self) -> f64 {
        (self.ei / self.ea).sqrt()
    }

    /// Checks that both stiffnesses are finite and strictly positive.
    pub fn validate(&self) -> Result<(), SectionError> {
        for (field, value) in [("ea", self.ea), ("ei", self.ei)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SectionError::NotPositive { field, value });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_display() {
        let n = NodeId::new(7);
        assert_eq!(n.index(), 7);
        assert_eq!(n.to_string(), "node 7");
        assert_eq!(serde_json::to_string(&n).unwrap(), "7");
    }

    /// A caller-passable index too large for a `u32` does not panic (issue 12): it maps to
    /// the id past every table, and `try_new` says it does not fit.
    #[test]
    fn an_oversized_index_saturates_instead_of_panicking() {
        let big = usize::MAX / 2;
        assert_eq!(NodeId::new(big), NodeId(u32::MAX));
        assert_eq!(NodeId::try_new(big), None);
        assert_eq!(ElementId::try_new(3), Some(ElementId(3)));
        assert_eq!(NodeId::new(u32::MAX as usize).index(), u32::MAX as usize);
    }

    #[test]
    fn section_validation_names_the_field() {
        assert!(Section::new(1.0, 1e-6).is_ok());
        let e = Section::new(1.0, -1.0).unwrap_err();
        assert!(e.to_string().contains("ei"));
        let e = Section::new(f64::NAN, 1.0).unwrap_err();
        assert!(e.to_string().contains("ea"));
        let s = Section::from_bending_length(2.0, 1e-3).unwrap();
        assert!((s.bending_length() - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn macro_dof_order() {
        for (i, q) in MacroDof::ALL.iter().enumerate() {
            assert_eq!(q.index(), i);
        }
    }
}
