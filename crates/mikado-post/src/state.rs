//! The read-only view of a deformed network that every analysis takes, and the segment chains.
//!
//! # Current chord
//! In the periodic RVE the current chord of element `e = (a → b)` is (mesh docs, eq. 4.1–4.2)
//!
//! ```text
//! d = d0 + u_b − u_a + shift[0] · (U1, 0) + shift[1] · (U12, U2),   d0 = l0 (cos α0, sin α0)
//! ```
//!
//! and in the unit cell the same formula holds with `shift[1] = 0`. It is the element kernel's
//! own chord ([`mikado_beam::kinematics`] of [`DeformedState::element_dofs`]), so a view of an
//! RVE state has the RVE's chords.
//!
//! # Local end rotations
//! The chord rotates by ψ, the angle from `d0` to `d` (α0 the reference angle of the element).
//! The nodes rotate by their total rotations θ (radians, counter-clockwise). The local end
//! rotations of the corotational element are `φa = θa − ψ`, `φb = θb − ψ` (the kernel's), here
//! each reduced to (−π, π]: they are the slopes of the element's deflection relative to its
//! chord.

use crate::error::{all_finite, PostError};
use crate::principal::{deformation_gradient, Mat2};
use mikado_beam::{BeamGeometry, Kinematics, Vector6};
use mikado_core::{ElementId, NodeId, SegmentId};
use mikado_network::{affine_chord_rotation, affine_displacement, Mesh, NodeKind};
use std::f64::consts::PI;

/// A deformed state of a meshed network, borrowed from whoever owns it (the facade fills it from
/// the RVE state). The fields are public; every analysis validates the view first.
#[derive(Clone, Copy, Debug)]
pub struct DeformedState<'a> {
    /// The meshed network (reference geometry and topology).
    pub mesh: &'a Mesh,
    /// Displacement of each node from its reference position, indexed by `NodeId`.
    pub node_displacements: &'a [[f64; 2]],
    /// Total rotation of each rotational DOF, radians, counter-clockwise, indexed by
    /// `RotationId`.
    pub rotations: &'a [f64],
    /// Macro DOFs `[U1, U2, U12]` (thesis eq. 4.10a). Zero for an undeformed box; in the unit
    /// cell `U1 = U2 = 0` and `U12 = Γ ly0` is the plate displacement.
    pub macro_q: [f64; 3],
}

/// Reduces an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut x = a % (2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    } else if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

/// Reduces an orientation angle to the π-periodic range [0, π).
pub fn orientation_angle(v: [f64; 2]) -> f64 {
    let mut a = v[1].atan2(v[0]);
    if a < 0.0 {
        a += PI;
    }
    if a >= PI {
        a -= PI;
    }
    // atan2 returns exactly -0.0 or π for vectors on the negative e1 axis.
    if !(0.0..PI).contains(&a) {
        a = 0.0;
    }
    a
}

impl<'a> DeformedState<'a> {
    /// A validated view.
    pub fn new(
        mesh: &'a Mesh,
        node_displacements: &'a [[f64; 2]],
        rotations: &'a [f64],
        macro_q: [f64; 3],
    ) -> Result<Self, PostError> {
        let s = DeformedState {
            mesh,
            node_displacements,
            rotations,
            macro_q,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks lengths and finiteness of the arrays and that `det F > 0`.
    pub fn validate(&self) -> Result<(), PostError> {
        if self.node_displacements.len() != self.mesh.nodes.len() {
            return Err(PostError::LengthMismatch {
                field: "node_displacements",
                expected: self.mesh.nodes.len(),
                actual: self.node_displacements.len(),
            });
        }
        if self.rotations.len() != self.mesh.n_rotations {
            return Err(PostError::LengthMismatch {
                field: "rotations",
                expected: self.mesh.n_rotations,
                actual: self.rotations.len(),
            });
        }
        all_finite("node_displacements", self.node_displacements.as_flattened())?;
        all_finite("rotations", self.rotations)?;
        deformation_gradient(self.mesh.box_size, self.macro_q)?;
        validate_mesh_ids(self.mesh)
    }

    /// The macroscopic deformation gradient `F` (see [`crate::principal`]).
    pub fn deformation_gradient(&self) -> Result<Mat2, PostError> {
        deformation_gradient(self.mesh.box_size, self.macro_q)
    }

    /// Current box `[lx, ly] = [lx0 + U1, ly0 + U2]` (eq. 4.3).
    pub fn current_box(&self) -> [f64; 2] {
        [
            self.mesh.box_size[0] + self.macro_q[0],
            self.mesh.box_size[1] + self.macro_q[1],
        ]
    }

    /// The local DOFs `[ux_a, uy_a, θ_a, ux_b, uy_b, θ_b]` of element `e`, node `b`'s
    /// displacement including the image shift `shift[0]·(U1, 0) + shift[1]·(U12, U2)` (module
    /// docs): the input of the element kernel, as the RVE gathers it. Panics if `e` is out of
    /// range.
    pub fn element_dofs(&self, e: ElementId) -> Vector6 {
        let el = &self.mesh.elements[e.index()];
        let ua = self.node_displacements[el.nodes[0].index()];
        let ub = self.node_displacements[el.nodes[1].index()];
        let (s0, s1) = (f64::from(el.shift[0]), f64::from(el.shift[1]));
        let [u1, u2, u12] = self.macro_q;
        Vector6::new(
            ua[0],
            ua[1],
            self.rotations[el.rotations[0].index()],
            ub[0] + s0 * u1 + s1 * u12,
            ub[1] + s1 * u2,
            self.rotations[el.rotations[1].index()],
        )
    }

    /// The corotational kinematics of element `e` (chord, chord rotation, local end rotations),
    /// from the element kernel itself ([`mikado_beam::kinematics`]), so that the analyses read
    /// the chords the energies were computed with. Panics if `e` is out of range.
    pub fn kinematics(&self, e: ElementId) -> Kinematics {
        let el = &self.mesh.elements[e.index()];
        let geometry = BeamGeometry {
            length: el.length,
            angle: el.angle,
            branch: None,
        };
        mikado_beam::kinematics(&geometry, &self.element_dofs(e))
    }

    /// Current chord of element `e` (module docs). Panics if `e` is out of range.
    pub fn current_chord(&self, e: ElementId) -> [f64; 2] {
        self.kinematics(e).chord
    }

    /// Local end rotations `(φa, φb)` of element `e` relative to its current chord, each
    /// reduced to (−π, π] (module docs).
    pub fn local_end_rotations(&self, e: ElementId) -> (f64, f64) {
        let k = self.kinematics(e);
        (wrap_angle(k.phi_a), wrap_angle(k.phi_b))
    }
}

/// Checks that every element's node and rotation ids are in range, so that no analysis can
/// index out of bounds on a malformed mesh.
pub fn validate_mesh_ids(mesh: &Mesh) -> Result<(), PostError> {
    for (i, el) in mesh.elements.iter().enumerate() {
        for n in el.nodes {
            if n.index() >= mesh.nodes.len() {
                return Err(PostError::InvalidCount {
                    field: "element node id",
                    value: n.index(),
                    allowed: "node ids must be below the number of mesh nodes",
                });
            }
        }
        for r in el.rotations {
            if r.index() >= mesh.n_rotations {
                return Err(PostError::InvalidCount {
                    field: "element rotation id",
                    value: r.index(),
                    allowed: "rotation ids must be below mesh.n_rotations",
                });
            }
        }
        if !(el.length.is_finite() && el.length > 0.0) {
            return Err(PostError::NotFinite {
                field: "element length (must be finite and > 0)",
                index: i,
                value: el.length,
            });
        }
    }
    Ok(())
}

/// An owned deformed state (displacements, rotations, macro DOFs), for building states in code.
#[derive(Clone, Debug, PartialEq)]
pub struct OwnedState {
    /// Node displacements, indexed by `NodeId`.
    pub node_displacements: Vec<[f64; 2]>,
    /// Total rotations, indexed by `RotationId`.
    pub rotations: Vec<f64>,
    /// Macro DOFs `[U1, U2, U12]`.
    pub macro_q: [f64; 3],
}

impl OwnedState {
    /// The affine state of `mesh` under the macro DOFs `macro_q`, the same as the RVE's
    /// (`mikado_rve::NetworkProblem::affine_state`): every node displaced by
    /// `u = (F − I)(X − X_0)` ([`mikado_network::affine_displacement`], `X_0` the RVE's pinned
    /// node, [`Mesh::affine_origin`]) and every rotation set to the chord rotation of the first
    /// element (in element order) that uses it ([`mikado_network::affine_chord_rotation`]).
    ///
    /// Because `(F − I)(shift[0] lx0, shift[1] ly0) = shift[0] (U1, 0) + shift[1] (U12, U2)`,
    /// every current chord is exactly `F d0`. If each rotation DOF belongs to one straight
    /// filament (hinged crosslinks), all local end rotations vanish; with rigid crosslinks the
    /// second filament through a crosslink sees a local rotation, the mismatch of the two affine
    /// chord rotations.
    pub fn affine(mesh: &Mesh, macro_q: [f64; 3]) -> Result<Self, PostError> {
        validate_mesh_ids(mesh)?;
        deformation_gradient(mesh.box_size, macro_q)?;
        let origin = mesh
            .affine_origin()
            .expect("validate_mesh_ids checked every node id");
        let node_displacements = mesh
            .nodes
            .iter()
            .map(|n| affine_displacement(mesh.box_size, macro_q, origin, n.position))
            .collect();
        let mut rotations = vec![0.0; mesh.n_rotations];
        let mut set = vec![false; mesh.n_rotations];
        for el in &mesh.elements {
            let psi = affine_chord_rotation(mesh.box_size, macro_q, el.length, el.angle);
            for r in el.rotations {
                let i = r.index();
                if i < rotations.len() && !set[i] {
                    rotations[i] = psi;
                    set[i] = true;
                }
            }
        }
        Ok(OwnedState {
            node_displacements,
            rotations,
            macro_q,
        })
    }

    /// The undeformed state of `mesh` (all zero).
    pub fn undeformed(mesh: &Mesh) -> Self {
        OwnedState {
            node_displacements: vec![[0.0; 2]; mesh.nodes.len()],
            rotations: vec![0.0; mesh.n_rotations],
            macro_q: [0.0; 3],
        }
    }

    /// A validated borrowed view on `mesh`.
    pub fn view<'a>(&'a self, mesh: &'a Mesh) -> Result<DeformedState<'a>, PostError> {
        DeformedState::new(
            mesh,
            &self.node_displacements,
            &self.rotations,
            self.macro_q,
        )
    }
}

/// The elements of one inter-crosslink section (segment), in order along the filament.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentChain {
    /// The segment.
    pub segment: SegmentId,
    /// Its elements in order from `start` to `end`, with `+1.0` if the element runs `a → b` in
    /// the direction of travel and `−1.0` if it runs backwards.
    pub elements: Vec<(ElementId, f64)>,
    /// First node (a crosslink, or a plate node in the unit cell).
    pub start: NodeId,
    /// Last node.
    pub end: NodeId,
}

/// The segments of a mesh as ordered chains of elements: topology only, built once per mesh and
/// reused for every state.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentChains {
    /// One chain per segment that has elements, ordered by `SegmentId`.
    pub chains: Vec<SegmentChain>,
}

impl SegmentChains {
    /// Groups the elements of `mesh` by `MeshElement::segment` and orders each group into a
    /// chain. Elements without a segment (kept dangling ends) are left out.
    ///
    /// The chain starts at a node that only one element of the group touches (or, for a section
    /// that closes on itself through a periodic image, at a crosslink node of the group).
    /// Errors with [`PostError::BrokenSegment`] if a group is not one simple chain.
    pub fn new(mesh: &Mesh) -> Result<Self, PostError> {
        use std::collections::BTreeMap;
        let mut groups: BTreeMap<SegmentId, Vec<ElementId>> = BTreeMap::new();
        for (i, el) in mesh.elements.iter().enumerate() {
            if let Some(s) = el.segment {
                groups.entry(s).or_default().push(ElementId::new(i));
            }
        }
        let mut chains = Vec::with_capacity(groups.len());
        for (segment, elems) in groups {
            chains.push(order_chain(mesh, segment, &elems)?);
        }
        Ok(SegmentChains { chains })
    }
}

fn order_chain(
    mesh: &Mesh,
    segment: SegmentId,
    elems: &[ElementId],
) -> Result<SegmentChain, PostError> {
    use std::collections::BTreeMap;
    let broken = PostError::BrokenSegment { segment };
    let mut degree: BTreeMap<NodeId, usize> = BTreeMap::new();
    for &e in elems {
        for n in mesh.elements[e.index()].nodes {
            if n.index() >= mesh.nodes.len() {
                return Err(broken);
            }
            *degree.entry(n).or_default() += 1;
        }
    }
    let ends: Vec<NodeId> = degree
        .iter()
        .filter(|(_, &d)| d == 1)
        .map(|(&n, _)| n)
        .collect();
    let start = match ends.len() {
        2 => {
            // Prefer the end that the first element starts from, so that a chain meshed a → b
            // keeps its orientation.
            let first_a = mesh.elements[elems[0].index()].nodes[0];
            if ends.contains(&first_a) && first_a == ends[1] {
                ends[1]
            } else {
                ends[0]
            }
        }
        0 => {
            // A closed section: start at a crosslink node.
            *degree
                .keys()
                .find(|n| matches!(mesh.nodes[n.index()].kind, NodeKind::Crosslink(_)))
                .unwrap_or(&mesh.elements[elems[0].index()].nodes[0])
        }
        _ => return Err(broken),
    };
    let mut used = vec![false; elems.len()];
    let mut current = start;
    let mut ordered = Vec::with_capacity(elems.len());
    for _ in 0..elems.len() {
        let next = elems
            .iter()
            .enumerate()
            .find(|(i, &e)| !used[*i] && mesh.elements[e.index()].nodes.contains(&current));
        let Some((i, &e)) = next else {
            return Err(broken);
        };
        used[i] = true;
        let [a, b] = mesh.elements[e.index()].nodes;
        if a == current {
            ordered.push((e, 1.0));
            current = b;
        } else {
            ordered.push((e, -1.0));
            current = a;
        }
    }
    Ok(SegmentChain {
        segment,
        elements: ordered,
        start,
        end: current,
    })
}
