//! Equation numbering of a meshed network: which node DOFs, rotations and macro DOFs are
//! unknowns, and which are fixed or follow a macro DOF.
//!
//! # Layout of the unknown vector `x`
//! 1. For every node used by an element, in [`NodeId`] order: its `Ux`, then its `Uy`, each only
//!    if it is an unknown (not fixed, not following a macro DOF).
//! 2. For every rotation used by an element, in [`RotationId`] order, if it is not fixed.
//! 3. The macro unknowns, in the order `U1, U2, U12`, each only if it is modelled
//!    ([`MacroSet`]) and not the dependent DOF of a constraint.
//! 4. Only in the penalty-tie variant ([`Periodicity::PenaltyTie`](crate::Periodicity)): the
//!    `Ux`, `Uy` of every separate image node and the image rotations, in element order.
//!
//! # Boundary models
//! * [`BoundaryModel::UnitCell`] (thesis §3.1): left and right images are one node (the mesh's
//!   `shift[0]` elements close the loop; the box width is fixed, so shifts add nothing).
//!   [`NodeKind::Bottom`] nodes are clamped, `u = 0` (eq. 3.4): their `Ux`, `Uy` and rotations
//!   are not unknowns. [`NodeKind::Top`] nodes follow the plate, `u = [U12, U2, 0]` (eq. 3.5
//!   with `U2 = 0` unless modelled): their `Ux` is the single unknown `U12`, their `Uy` the
//!   unknown `U2` (an extension: vertical loading of the plate), their rotations are fixed.
//!   `U1` cannot be an unknown.
//! * [`BoundaryModel::Periodic`] (thesis §4.1): every node carries `Ux`, `Uy`; every rotation is
//!   an unknown; the macro DOFs enter through the image shifts (eq. 4.1–4.3). The rigid-body
//!   translation is removed by pinning `Ux`, `Uy` of the lowest-numbered node used by an
//!   element ([`DofMap::pinned_node`]). The pin loads no node: an element's energy depends on
//!   its nodes' translations only through `u_b − u_a`, so its translational node forces sum to
//!   zero, and so do the node forces of the whole network; at equilibrium every other node's
//!   force vanishes, so the pinned node's reaction vanishes too.

use crate::error::RveError;
use crate::MacroSet;
use mikado_core::{Dof, ElementId, MacroDof, NodeId, RotationId};
use mikado_network::{BoundaryModel, Mesh, NodeKind};

/// What an entry of the unknown vector stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Unknown {
    /// A node displacement (`Dof::Ux` or `Dof::Uy`).
    Node(NodeId, Dof),
    /// A rotation (radians, counter-clockwise positive).
    Rotation(RotationId),
    /// A macroscopic DOF.
    Macro(MacroDof),
    /// Penalty-tie variant only: a displacement of the separate image of `node` at the
    /// periodic image `shift`, tied to the node by a stiff spring.
    ImageNode(NodeId, [i32; 2], Dof),
    /// Penalty-tie variant only: the rotation of an image, tied to `RotationId`.
    ImageRotation(RotationId, [i32; 2]),
}

impl std::fmt::Display for Unknown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unknown::Node(n, d) => write!(f, "{n} {d:?}"),
            Unknown::Rotation(r) => write!(f, "{r}"),
            Unknown::Macro(q) => write!(f, "macro {q}"),
            Unknown::ImageNode(n, s, d) => write!(f, "image {s:?} of {n} {d:?}"),
            Unknown::ImageRotation(r, s) => write!(f, "image {s:?} of {r}"),
        }
    }
}

/// How a translational node DOF is represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeSlot {
    /// Not used by any element, pinned, or clamped: held at zero.
    Fixed,
    /// An unknown.
    Unknown(usize),
    /// Equal to a macro DOF (unit-cell top plate: `Ux = U12`, `Uy = U2`).
    Macro(MacroDof),
}

/// How a macro DOF is represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MacroSlot {
    /// Not modelled: held at zero throughout.
    Zero,
    /// An unknown.
    Unknown(usize),
    /// The dependent DOF of a [`MacroConstraint`](crate::MacroConstraint).
    Dependent,
}

/// A linear source of a local quantity: an unknown or the dependent macro DOF.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Source {
    Unknown(usize),
    Dependent,
}

/// Equation numbering of a meshed network (layout in the module docs).
#[derive(Clone, Debug)]
pub struct DofMap {
    model: BoundaryModel,
    reference_box: [f64; 2],
    node_slots: Vec<[NodeSlot; 2]>,
    rotation_slots: Vec<Option<usize>>,
    macro_slots: [MacroSlot; 3],
    independent: Option<MacroDof>,
    unknowns: Vec<Unknown>,
    pinned: Option<NodeId>,
}

fn model_name(m: BoundaryModel) -> String {
    match m {
        BoundaryModel::Periodic => "periodic".into(),
        BoundaryModel::UnitCell => "unit-cell".into(),
    }
}

/// Checks a mesh for everything a DOF map relies on.
pub(crate) fn validate_mesh(mesh: &Mesh) -> Result<(), RveError> {
    let [lx0, ly0] = mesh.box_size;
    if !(lx0.is_finite() && lx0 > 0.0 && ly0.is_finite() && ly0 > 0.0) {
        return Err(RveError::InvalidBox {
            value: mesh.box_size,
        });
    }
    if mesh.elements.is_empty() {
        return Err(RveError::EmptyMesh);
    }
    for (i, n) in mesh.nodes.iter().enumerate() {
        if !(n.position[0].is_finite() && n.position[1].is_finite()) {
            return Err(RveError::InvalidNode {
                node: NodeId::new(i),
                position: n.position,
            });
        }
        let bad_kind = matches!(
            (mesh.model, n.kind),
            (BoundaryModel::Periodic, NodeKind::Top | NodeKind::Bottom)
        );
        if bad_kind {
            return Err(RveError::NodeKindNotAllowed {
                node: NodeId::new(i),
                kind: format!("{:?}", n.kind),
                model: model_name(mesh.model),
            });
        }
    }
    let n_nodes = mesh.nodes.len();
    for (i, e) in mesh.elements.iter().enumerate() {
        let element = ElementId::new(i);
        let bad = |field, value: String, allowed: String| RveError::InvalidElement {
            element,
            field,
            value,
            allowed,
        };
        if e.nodes.iter().any(|n| n.index() >= n_nodes) {
            return Err(bad(
                "nodes",
                format!("{:?}", e.nodes),
                format!("node indices < {n_nodes}"),
            ));
        }
        if e.rotations.iter().any(|r| r.index() >= mesh.n_rotations) {
            return Err(bad(
                "rotations",
                format!("{:?}", e.rotations),
                format!("rotation indices < n_rotations = {}", mesh.n_rotations),
            ));
        }
        if !(e.length.is_finite() && e.length > 0.0) {
            return Err(bad("length", e.length.to_string(), "finite and > 0".into()));
        }
        if !e.angle.is_finite() {
            return Err(bad("angle", e.angle.to_string(), "finite".into()));
        }
        if mesh.model == BoundaryModel::UnitCell && e.shift[1] != 0 {
            return Err(bad(
                "shift",
                format!("{:?}", e.shift),
                "shift[1] = 0 in a unit-cell mesh (not periodic in e2)".into(),
            ));
        }
        if e.nodes[0] == e.nodes[1] && e.shift == [0, 0] {
            return Err(bad(
                "nodes",
                format!("{:?}", e.nodes),
                "two different nodes, or one node and a non-zero image shift".into(),
            ));
        }
        let from_nodes = mesh
            .reference_chord(e)
            .expect("the node ids were checked above");
        let from_length = [e.length * e.angle.cos(), e.length * e.angle.sin()];
        let tol = 1e-8 * (e.length + lx0.max(ly0));
        if (from_nodes[0] - from_length[0]).abs() > tol
            || (from_nodes[1] - from_length[1]).abs() > tol
        {
            return Err(RveError::InconsistentChord {
                element,
                from_nodes,
                from_length,
            });
        }
    }
    Ok(())
}

impl DofMap {
    /// Numbers the unknowns of `mesh` for its boundary model (`mesh.model`).
    ///
    /// `macros` says which macro DOFs are unknowns; `constraint` optionally names a macro DOF
    /// `(dependent, independent)` pair where the dependent one follows the independent one and
    /// is not an unknown (it must not be in `macros`; the independent one must be).
    pub fn new(
        mesh: &Mesh,
        macros: MacroSet,
        constraint: Option<(MacroDof, MacroDof)>,
    ) -> Result<DofMap, RveError> {
        validate_mesh(mesh)?;
        let model = mesh.model;
        if model == BoundaryModel::UnitCell && macros.u1 {
            return Err(RveError::MacroNotAllowed {
                dof: MacroDof::U1,
                model: model_name(model),
                reason: "the unit cell's box width is fixed (thesis §3.1)",
            });
        }
        if let Some((dep, ind)) = constraint {
            let err = |reason| RveError::InvalidConstraint {
                dependent: dep,
                independent: ind,
                reason,
            };
            if dep == ind {
                return Err(err("the two DOFs must differ"));
            }
            if macros.get(dep) {
                return Err(err(
                    "the dependent DOF must not be listed as an unknown in the MacroSet",
                ));
            }
            if !macros.get(ind) {
                return Err(err(
                    "the independent DOF must be listed as an unknown in the MacroSet",
                ));
            }
            if model == BoundaryModel::UnitCell && dep == MacroDof::U1 {
                return Err(err("the unit cell's box width U1 is fixed"));
            }
        }

        let n_nodes = mesh.nodes.len();
        let mut used = vec![false; n_nodes];
        let mut rot_used = vec![false; mesh.n_rotations];
        let mut rot_fixed = vec![false; mesh.n_rotations];
        for e in &mesh.elements {
            for end in 0..2 {
                let n = e.nodes[end].index();
                used[n] = true;
                rot_used[e.rotations[end].index()] = true;
                if matches!(mesh.nodes[n].kind, NodeKind::Top | NodeKind::Bottom) {
                    rot_fixed[e.rotations[end].index()] = true;
                }
            }
        }
        let pinned = match model {
            // The lowest-numbered node used by an element, the fixed point of affine states.
            BoundaryModel::Periodic => mesh.pinned_node(),
            BoundaryModel::UnitCell => None,
        };

        let mut unknowns = Vec::new();
        let mut node_slots = vec![[NodeSlot::Fixed; 2]; n_nodes];
        for (i, node) in mesh.nodes.iter().enumerate() {
            if !used[i] || pinned == Some(NodeId::new(i)) {
                continue;
            }
            node_slots[i] = match node.kind {
                NodeKind::Bottom => [NodeSlot::Fixed; 2],
                NodeKind::Top => [
                    NodeSlot::Macro(MacroDof::U12),
                    NodeSlot::Macro(MacroDof::U2),
                ],
                _ => {
                    let ux = unknowns.len();
                    unknowns.push(Unknown::Node(NodeId::new(i), Dof::Ux));
                    unknowns.push(Unknown::Node(NodeId::new(i), Dof::Uy));
                    [NodeSlot::Unknown(ux), NodeSlot::Unknown(ux + 1)]
                }
            };
        }
        let mut rotation_slots = vec![None; mesh.n_rotations];
        for r in 0..mesh.n_rotations {
            if rot_used[r] && !rot_fixed[r] {
                rotation_slots[r] = Some(unknowns.len());
                unknowns.push(Unknown::Rotation(RotationId::new(r)));
            }
        }
        let mut macro_slots = [MacroSlot::Zero; 3];
        for q in MacroDof::ALL {
            if macros.get(q) {
                macro_slots[q.index()] = MacroSlot::Unknown(unknowns.len());
                unknowns.push(Unknown::Macro(q));
            }
        }
        if let Some((dep, _)) = constraint {
            macro_slots[dep.index()] = MacroSlot::Dependent;
        }
        Ok(DofMap {
            model,
            reference_box: mesh.box_size,
            node_slots,
            rotation_slots,
            macro_slots,
            independent: constraint.map(|c| c.1),
            unknowns,
            pinned,
        })
    }

    /// Number of unknowns.
    pub fn n_unknowns(&self) -> usize {
        self.unknowns.len()
    }

    /// What unknown `i` stands for (for error messages naming a node and DOF).
    pub fn unknown(&self, i: usize) -> Option<Unknown> {
        self.unknowns.get(i).copied()
    }

    /// All unknowns in order.
    pub fn unknowns(&self) -> &[Unknown] {
        &self.unknowns
    }

    /// The boundary model.
    pub fn model(&self) -> BoundaryModel {
        self.model
    }

    /// Reference box `[lx0, ly0]`.
    pub fn reference_box(&self) -> [f64; 2] {
        self.reference_box
    }

    /// The unknown of a macro DOF, `None` if it is not an unknown (held at zero, or dependent).
    pub fn macro_unknown(&self, q: MacroDof) -> Option<usize> {
        match self.macro_slots[q.index()] {
            MacroSlot::Unknown(i) => Some(i),
            _ => None,
        }
    }

    /// How a macro DOF is represented.
    pub fn macro_slot(&self, q: MacroDof) -> MacroSlot {
        self.macro_slots[q.index()]
    }

    /// The independent DOF of the constraint, if there is one.
    pub fn constraint_independent(&self) -> Option<MacroDof> {
        self.independent
    }

    /// How a translational node DOF is represented (`dof` is `Ux` or `Uy`; `Rz` lives on
    /// rotations, see [`DofMap::rotation_unknown`], and gives `Fixed`); `None` for a node beyond
    /// the mesh.
    pub fn node_slot(&self, node: NodeId, dof: Dof) -> Option<NodeSlot> {
        let slots = self.node_slots.get(node.index())?;
        Some(match dof {
            Dof::Ux => slots[0],
            Dof::Uy => slots[1],
            Dof::Rz => NodeSlot::Fixed,
        })
    }

    /// The unknown of a translational node DOF, if it is one (`None` also beyond the mesh).
    pub fn node_unknown(&self, node: NodeId, dof: Dof) -> Option<usize> {
        match self.node_slot(node, dof)? {
            NodeSlot::Unknown(i) => Some(i),
            _ => None,
        }
    }

    /// The unknown of a rotation, `None` if it is fixed (a plate node) or unused.
    pub fn rotation_unknown(&self, r: RotationId) -> Option<usize> {
        self.rotation_slots.get(r.index()).copied().flatten()
    }

    /// The node whose `Ux`, `Uy` are pinned to remove the rigid translation (periodic RVE only).
    pub fn pinned_node(&self) -> Option<NodeId> {
        self.pinned
    }

    /// Number of nodes of the mesh.
    pub fn n_nodes(&self) -> usize {
        self.node_slots.len()
    }

    /// Number of rotations of the mesh.
    pub fn n_rotations(&self) -> usize {
        self.rotation_slots.len()
    }

    /// Appends an unknown (image DOFs of the penalty-tie variant) and returns its index.
    pub(crate) fn push_unknown(&mut self, u: Unknown) -> usize {
        self.unknowns.push(u);
        self.unknowns.len() - 1
    }

    pub(crate) fn macro_source(&self, q: MacroDof) -> Option<Source> {
        match self.macro_slots[q.index()] {
            MacroSlot::Zero => None,
            MacroSlot::Unknown(i) => Some(Source::Unknown(i)),
            MacroSlot::Dependent => Some(Source::Dependent),
        }
    }

    pub(crate) fn node_source(&self, node: NodeId, axis: usize) -> Option<Source> {
        match self.node_slots[node.index()][axis] {
            NodeSlot::Fixed => None,
            NodeSlot::Unknown(i) => Some(Source::Unknown(i)),
            NodeSlot::Macro(q) => self.macro_source(q),
        }
    }

    pub(crate) fn rotation_source(&self, r: RotationId) -> Option<Source> {
        self.rotation_unknown(r).map(Source::Unknown)
    }
}

impl MacroSet {
    /// All three macro DOFs are unknowns.
    pub const ALL: MacroSet = MacroSet {
        u1: true,
        u2: true,
        u12: true,
    };
    /// Only the shear displacement `U12` (a fixed box, eq. 4.11).
    pub const SHEAR: MacroSet = MacroSet {
        u1: false,
        u2: false,
        u12: true,
    };

    /// Whether `q` is in the set.
    pub fn get(&self, q: MacroDof) -> bool {
        match q {
            MacroDof::U1 => self.u1,
            MacroDof::U2 => self.u2,
            MacroDof::U12 => self.u12,
        }
    }

    /// Sets whether `q` is in the set.
    pub fn set(&mut self, q: MacroDof, on: bool) {
        match q {
            MacroDof::U1 => self.u1 = on,
            MacroDof::U2 => self.u2 = on,
            MacroDof::U12 => self.u12 = on,
        }
    }
}
