//! Typed errors of `mikado-rve`.

use mikado_core::{ElementId, MacroDof, NodeId, RotationId};

/// Bad input to a DOF map, a problem or a loading.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RveError {
    /// The reference box is not finite and positive.
    #[error("mesh box_size = {value:?} is not allowed: both lx0 and ly0 must be finite and > 0")]
    InvalidBox {
        /// The box given.
        value: [f64; 2],
    },
    /// The mesh has no elements.
    #[error("mesh has no elements: a DOF map needs at least one beam element")]
    EmptyMesh,
    /// A node position is not finite.
    #[error("{node}: position {position:?} is not finite")]
    InvalidNode {
        /// The node.
        node: NodeId,
        /// Its position.
        position: [f64; 2],
    },
    /// An element refers to a node or rotation that does not exist, or has bad geometry.
    #[error("{element}: {field} = {value} is not allowed: {allowed}")]
    InvalidElement {
        /// The element.
        element: ElementId,
        /// The offending field (`nodes`, `rotations`, `length`, `angle`, `shift`).
        field: &'static str,
        /// The value, printed.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// An element's `length`/`angle` disagree with its end nodes and image shift.
    #[error(
        "{element}: reference chord from node positions and shift {from_nodes:?} disagrees with \
         length·(cos angle, sin angle) = {from_length:?} (allowed difference 1e-8·(length + box))"
    )]
    InconsistentChord {
        /// The element.
        element: ElementId,
        /// `x_b + shift·box − x_a`.
        from_nodes: [f64; 2],
        /// `length (cos angle, sin angle)`.
        from_length: [f64; 2],
    },
    /// A node kind that the mesh's boundary model does not allow.
    #[error("{node}: node kind {kind} is not allowed in a {model} mesh")]
    NodeKindNotAllowed {
        /// The node.
        node: NodeId,
        /// The kind, printed.
        kind: String,
        /// The boundary model, printed.
        model: String,
    },
    /// A macro DOF that the boundary model cannot have as an unknown.
    #[error("macro DOF {dof} is not allowed as an unknown in the {model} model: {reason}")]
    MacroNotAllowed {
        /// The macro DOF.
        dof: MacroDof,
        /// The boundary model, printed.
        model: String,
        /// Why.
        reason: &'static str,
    },
    /// An inconsistent [`MacroConstraint`](crate::MacroConstraint).
    #[error("macro constraint {dependent} = g({independent}) is not allowed: {reason}")]
    InvalidConstraint {
        /// The dependent DOF.
        dependent: MacroDof,
        /// The independent DOF.
        independent: MacroDof,
        /// Why.
        reason: &'static str,
    },
    /// A section stiffness is out of range.
    #[error("section: {0}")]
    InvalidSection(#[from] mikado_core::SectionError),
    /// A scalar option is out of range.
    #[error("{field} = {value:?} is not allowed: {allowed}")]
    InvalidOption {
        /// The option.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A state vector of the wrong length.
    #[error("state has length {got}, the problem has {expected} unknowns")]
    StateLength {
        /// Length given.
        got: usize,
        /// Number of unknowns.
        expected: usize,
    },
    /// An element id beyond the mesh.
    #[error("{element} is out of range (the mesh has {n_elements} elements)")]
    ElementOutOfRange {
        /// The element.
        element: ElementId,
        /// The number of elements.
        n_elements: usize,
    },
    /// A node id beyond the mesh.
    #[error("{node} is out of range (the mesh has {n_nodes} nodes)")]
    NodeOutOfRange {
        /// The node.
        node: NodeId,
        /// The number of nodes.
        n_nodes: usize,
    },
    /// A rotation id with no element using it.
    #[error("{rotation} is out of range (the mesh has {n_rotations} rotations)")]
    RotationOutOfRange {
        /// The rotation.
        rotation: RotationId,
        /// `mesh.n_rotations`.
        n_rotations: usize,
    },
    /// A value was given for a macro DOF that the problem does not model.
    #[error("macro DOF {dof} is not modelled (held at zero): it cannot take a non-zero value; add it to the MacroSet")]
    MacroNotModelled {
        /// The macro DOF.
        dof: MacroDof,
    },
    /// Penalty-tie variant: a node drifted too far from its image.
    #[error("penalty tie drift {drift} exceeds the limit {limit} (thesis §3.1: L/10³); increase the tie stiffness")]
    TieDrift {
        /// Largest drift.
        drift: f64,
        /// The limit.
        limit: f64,
    },
    /// A loading stage is invalid.
    #[error("loading stage {stage}: {reason}")]
    InvalidStage {
        /// Index of the stage (0-based).
        stage: usize,
        /// What is wrong and what is allowed.
        reason: String,
    },
}

/// `Ok` when `value` is finite and `> 0`, else [`RveError::InvalidOption`] of `field`.
pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), RveError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(RveError::InvalidOption {
            field,
            value,
            allowed: "finite and > 0",
        })
    }
}
