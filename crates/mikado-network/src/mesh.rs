//! The meshed network: nodes and two-node beam elements, ready for a DOF map.
//!
//! This is the contract between `mikado-network` (which builds it) and `mikado-rve` (which turns
//! it into equations). Its layout is fixed; add fields only with a default.
//!
//! # Geometry and periodicity
//! Node positions are reference positions inside the box `[0, lx0) × [0, ly0)` (for the unit
//! cell, plate nodes sit exactly on `y = 0` and `y = ly0`). An element runs from node `a` to node
//! `b`; its reference chord is
//!
//! ```text
//! d0 = x_b + (shift[0] · lx0, shift[1] · ly0) − x_a  =  length · (cos angle, sin angle)
//! ```
//!
//! so `shift` is the integer periodic image of `b` seen from `a`. In the deformed periodic RVE the
//! current chord is `d0 + u_b − u_a + shift[0] · (U1, 0) + shift[1] · (U12, U2)` (thesis
//! eq. 4.1–4.2). In the unit cell `shift[1]` is always 0.

use mikado_core::{CrosslinkId, ElementId, FilamentId, NodeId, RotationId, SegmentId};
use serde::{Deserialize, Serialize};

/// What a mesh node stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NodeKind {
    /// A crosslink between two filaments.
    Crosslink(CrosslinkId),
    /// A node inside a segment, added by meshing (or a kept filament end).
    Interior,
    /// Unit cell only: a node where a filament meets the bottom plate `y = 0` (clamped, eq. 3.4).
    Bottom,
    /// Unit cell only: a node where a filament meets the top plate `y = ly0` (driven, eq. 3.5).
    Top,
}

/// How crosslinks transmit rotation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CrosslinkKind {
    /// Shared displacement and rotation (the thesis default, §3.1).
    #[default]
    Rigid,
    /// Shared displacement; each filament keeps its own rotation.
    Hinged,
}

/// Which boundary model the mesh is built for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryModel {
    /// Fully periodic RVE (thesis ch. 4): periodic in e1 and e2.
    #[default]
    Periodic,
    /// Unit cell (thesis ch. 3): periodic in e1, filaments cut at the plates `y = 0`, `y = ly0`.
    UnitCell,
}

/// A node of the mesh.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshNode {
    /// Reference position, in the box (length units of the network).
    pub position: [f64; 2],
    /// What the node stands for.
    pub kind: NodeKind,
}

/// A two-node beam element.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshElement {
    /// Start node `a` and end node `b`.
    pub nodes: [NodeId; 2],
    /// The rotational DOF used at each end. With rigid crosslinks this is the node's only
    /// rotation; with hinged crosslinks each filament through a crosslink has its own.
    pub rotations: [RotationId; 2],
    /// The filament the element belongs to.
    pub filament: FilamentId,
    /// The inter-crosslink segment the element belongs to (`None` for a kept dangling end).
    pub segment: Option<SegmentId>,
    /// Reference length `|d0|` (> 0).
    pub length: f64,
    /// Reference angle of `d0` from e1, radians in (−π, π].
    pub angle: f64,
    /// Integer periodic image shift of node `b` as seen from node `a`.
    pub shift: [i32; 2],
}

/// Nodes and elements of a meshed network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    /// Reference box `[lx0, ly0]`.
    pub box_size: [f64; 2],
    /// The boundary model the mesh was built for.
    pub model: BoundaryModel,
    /// The crosslink kind the mesh was built for.
    pub crosslinks: CrosslinkKind,
    /// Nodes, indexed by [`NodeId`].
    pub nodes: Vec<MeshNode>,
    /// Elements, indexed by [`ElementId`].
    pub elements: Vec<MeshElement>,
    /// Number of rotational DOFs; [`RotationId`]s run over `0..n_rotations`.
    pub n_rotations: usize,
}

impl Mesh {
    /// The element with id `e`, `None` beyond the mesh.
    pub fn element(&self, e: ElementId) -> Option<&MeshElement> {
        self.elements.get(e.index())
    }

    /// The node with id `n`, `None` beyond the mesh.
    pub fn node(&self, n: NodeId) -> Option<&MeshNode> {
        self.nodes.get(n.index())
    }

    /// The node the periodic RVE pins against rigid translation, which is also the fixed point of
    /// its affine states ([`affine_displacement`]): the lowest-numbered node an element uses.
    /// `None` in the unit cell (its bottom plate is held; affine states fix the coordinate
    /// origin, on the plate's line) and for a mesh without elements.
    pub fn pinned_node(&self) -> Option<NodeId> {
        match self.model {
            BoundaryModel::Periodic => self
                .elements
                .iter()
                .flat_map(|e| e.nodes)
                .min_by_key(|n| n.index()),
            BoundaryModel::UnitCell => None,
        }
    }

    /// The fixed point `X_0` of the affine states: the reference position of
    /// [`pinned_node`](Self::pinned_node), else the origin; `None` if the pinned node's id is
    /// not a node of this mesh (a mesh that fails validation).
    pub fn affine_origin(&self) -> Option<[f64; 2]> {
        match self.pinned_node() {
            Some(n) => self.nodes.get(n.index()).map(|node| node.position),
            None => Some([0.0, 0.0]),
        }
    }

    /// Reference chord `d0` of an element, from its end nodes and image shift; `None` if an
    /// end node's id is not a node of this mesh (an element of another mesh, or an edited one).
    pub fn reference_chord(&self, e: &MeshElement) -> Option<[f64; 2]> {
        let a = self.nodes.get(e.nodes[0].index())?.position;
        let b = self.nodes.get(e.nodes[1].index())?.position;
        Some([
            b[0] + f64::from(e.shift[0]) * self.box_size[0] - a[0],
            b[1] + f64::from(e.shift[1]) * self.box_size[1] - a[1],
        ])
    }
}

/// `F − I` of the macro DOFs `q = [U1, U2, U12]` on the reference box `[lx0, ly0]`:
/// `[[U1/lx0, U12/ly0], [0, U2/ly0]]` (thesis eq. 4.1–4.3; `F d0` is every affine chord).
fn affine_gradient(reference_box: [f64; 2], q: [f64; 3]) -> [[f64; 2]; 2] {
    let [lx0, ly0] = reference_box;
    [[q[0] / lx0, q[2] / ly0], [0.0, q[1] / ly0]]
}

/// The affine displacement `u = (F − I)(X − X_0)` of the reference point `x` under the macro
/// DOFs `q = [U1, U2, U12]` (units of length) on the reference box, with `X_0 = origin`
/// ([`Mesh::affine_origin`]). Because `(F − I)(shift[0] lx0, shift[1] ly0) = shift[0] (U1, 0) +
/// shift[1] (U12, U2)`, every current chord of the affine state is exactly `F d0`. The one
/// formula of the RVE's and the post-processing's affine states.
pub fn affine_displacement(
    reference_box: [f64; 2],
    q: [f64; 3],
    origin: [f64; 2],
    x: [f64; 2],
) -> [f64; 2] {
    let fm = affine_gradient(reference_box, q);
    let dx = [x[0] - origin[0], x[1] - origin[1]];
    [
        fm[0][0] * dx[0] + fm[0][1] * dx[1],
        fm[1][0] * dx[0] + fm[1][1] * dx[1],
    ]
}

/// The rotation ψ ∈ (−π, π] (radians, counter-clockwise) of an element's reference chord
/// `d0 = length (cos angle, sin angle)` to its affine image `F d0` under the macro DOFs `q` on
/// the reference box: the rotation an affine state gives the element's rotational DOFs.
pub fn affine_chord_rotation(reference_box: [f64; 2], q: [f64; 3], length: f64, angle: f64) -> f64 {
    let fm = affine_gradient(reference_box, q);
    let (s, c) = angle.sin_cos();
    let d0 = [length * c, length * s];
    let d = [
        d0[0] + fm[0][0] * d0[0] + fm[0][1] * d0[1],
        d0[1] + fm[1][1] * d0[1],
    ];
    (d0[0] * d[1] - d0[1] * d[0]).atan2(d0[0] * d[0] + d0[1] * d[1])
}
