//! The network as a [`mikado_solve::Problem`]: one block per beam element (plus one for a
//! [`MacroTerm`]), and the post-processing that reads a state: displacements, box size, energies,
//! conjugate forces, stresses (eq. 4.10, 4.13), the virial stress and strains (eq. 5.8).

use crate::dofmap::{DofMap, MacroSlot, NodeSlot, Source, Unknown};
use crate::error::{check_positive, RveError};
use crate::hooks::{MacroConstraint, MacroMapValue, MacroState, MacroTerm};
use crate::local::LocalMap;
use crate::retract::{ChordMap, Retraction};
use crate::MacroSet;
use mikado_beam::{
    evaluate, AxialStrain, BeamEnergy, BeamGeometry, Need, PreparedGeometry, Vector6,
};
use mikado_core::{Dof, ElementId, MacroDof, NodeId, RotationId, Section};
use mikado_network::{affine_chord_rotation, affine_displacement, BoundaryModel, Mesh, NodeKind};
use mikado_solve::Slot;
use std::sync::Mutex;

/// Stress components (force per length in 2D), from the conjugate forces (eq. 4.10):
/// `σ1 = F1/ly`, `σ2 = F2/lx`, `τ = F12/lx`. Tension positive; `τ > 0` resists `U12 > 0`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stress {
    /// `σ1 = F1/ly`. This is the Cauchy `σ_xx` only when `U12 = 0` (see the crate docs).
    pub sigma1: f64,
    /// `σ2 = F2/lx` (= Cauchy `σ_yy`).
    pub sigma2: f64,
    /// `τ = F12/lx` (= Cauchy `σ_yx`).
    pub tau: f64,
}

impl Stress {
    /// The dimensionless stress `σ̄ = σ L/EA` (eq. 4.12).
    ///
    /// Errors: [`RveError::InvalidOption`] unless `filament_length` and `ea` are finite and > 0
    /// (`EA = 0` once gave NaN stresses).
    pub fn dimensionless(self, filament_length: f64, ea: f64) -> Result<Stress, RveError> {
        let s = dimensionless_scale(filament_length, ea)?;
        Ok(Stress {
            sigma1: self.sigma1 * s,
            sigma2: self.sigma2 * s,
            tau: self.tau * s,
        })
    }
}

/// The factor `L/EA` of the dimensionless stresses and moduli (eq. 4.12), with both checked
/// finite and > 0.
pub(crate) fn dimensionless_scale(filament_length: f64, ea: f64) -> Result<f64, RveError> {
    for (field, value) in [("filament length L", filament_length), ("EA", ea)] {
        check_positive(field, value)?;
    }
    Ok(filament_length / ea)
}

/// Macroscopic strains: `Γ = U12/ly`, `ε1 = ln(lx/lx0)`, `ε2 = ln(ly/ly0)` (eq. 5.8, the
/// integral of `dε = dU/l`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Strains {
    /// Shear strain `Γ = U12/ly`.
    pub gamma: f64,
    /// Logarithmic strain along e1.
    pub eps1: f64,
    /// Logarithmic strain along e2.
    pub eps2: f64,
}

/// The energy of a state, split.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// Total stretching energy of the beams.
    pub stretch: f64,
    /// Total bending energy of the beams.
    pub bend: f64,
    /// Energy of the [`MacroTerm`], 0 without one.
    pub macro_term: f64,
    /// Energy of the penalty ties ([`Periodicity::PenaltyTie`]), 0 with exact periodicity.
    pub tie: f64,
}

impl Energies {
    /// The sum of all parts.
    pub fn total(&self) -> f64 {
        self.stretch + self.bend + self.macro_term + self.tie
    }
}

/// Everything a converged step reports, from one gradient-only pass over the elements
/// ([`Report::at`]): the same numbers as [`NetworkProblem::stress`],
/// [`NetworkProblem::network_stress`], [`NetworkProblem::energies`],
/// [`NetworkProblem::conjugate_forces`] and [`NetworkProblem::strains`] bit for bit, which take
/// one pass over the elements each.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Report {
    /// Total stress (network plus macro term), force per length (eq. 4.10).
    pub stress: Stress,
    /// The network's part of the stress (beams and ties, without the macro term).
    pub network_stress: Stress,
    /// Total conjugate forces `F = ∂E/∂Q`, `[F1, F2, F12]`.
    pub conjugate_forces: [f64; 3],
    /// The network's conjugate forces.
    pub network_conjugate_forces: [f64; 3],
    /// The energy split.
    pub energies: Energies,
    /// Macroscopic strains.
    pub strains: Strains,
}

impl Report {
    /// The report of `problem` at the state `x`: one energy-and-force evaluation per element
    /// (no tangent), the ties and the macro term once.
    ///
    /// Errors: [`RveError::StateLength`] for a state `x` of the wrong length.
    pub fn at(problem: &NetworkProblem, x: &[f64]) -> Result<Report, RveError> {
        let p = problem;
        p.check_len(x)?;
        let mut energies = Energies::default();
        let mut network = [0.0; 3];
        for e in 0..p.geometry.len() {
            let ev = p.element_force_eval(x, e);
            energies.stretch += ev.energy_stretch;
            energies.bend += ev.energy_bend;
            p.add_element_conjugate_forces(e, &ev.force, &mut network);
        }
        p.add_tie_conjugate_forces(x, &mut network);
        for i in 0..p.ties.len() {
            energies.tie += p.tie_eval(i, x, None, None);
        }
        let mut total = network;
        if let Some(t) = &p.macro_term {
            let state = p.macro_state_of(x);
            let ev = t.eval(&state);
            energies.macro_term = t.energy(&state);
            for i in 0..3 {
                total[i] += ev.grad[i];
            }
        }
        Ok(Report {
            stress: p.stress_from(x, total),
            network_stress: p.stress_from(x, network),
            conjugate_forces: total,
            network_conjugate_forces: network,
            energies,
            strains: p.strains_of(x),
        })
    }
}

/// What a block stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum BlockKind {
    /// A beam element.
    Element(ElementId),
    /// A penalty tie between a node and its image at `shift` ([`Periodicity::PenaltyTie`]).
    Tie(NodeId, [i32; 2]),
    /// The [`MacroTerm`] block over the macro unknowns.
    MacroTerm,
}

/// Builder of a [`NetworkProblem`] (taken by value; `build` validates everything).
pub struct NetworkProblemBuilder<'a> {
    mesh: &'a Mesh,
    section: Section,
    macros: MacroSet,
    filament_length: f64,
    term: Option<Box<dyn MacroTerm>>,
    constraint: Option<Box<dyn MacroConstraint>>,
    periodicity: Periodicity,
    axial_strain: AxialStrain,
}

/// How periodic images are joined.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Periodicity {
    /// Exact elimination: a node and its images are one set of DOFs (the default).
    #[default]
    Exact,
    /// The thesis's tie (§3.1, eq. 4.6–4.9): every element end that reaches a node through a
    /// periodic image gets a separate image node (and image rotation), tied to the node by a
    /// stiff spring,
    ///
    /// ```text
    /// E_tie = k/2 |u_img − u_node − s1 (U1, 0) − s2 (U12, U2)|²  +  k L²/2 (θ_img − θ_node)²
    /// ```
    ///
    /// (`L` the filament length). For comparison with the exact map; check the drift with
    /// [`NetworkProblem::tie_drift`] (the thesis allows `L/10³`). Plate nodes of the unit cell
    /// are never split (their displacement is prescribed).
    PenaltyTie {
        /// Spring stiffness `k` (force/length, finite and > 0; e.g. `1e6 EA/L`).
        stiffness: f64,
    },
}

/// A penalty tie between a node and its image (see [`Periodicity::PenaltyTie`]).
#[derive(Clone, Debug)]
struct Tie {
    node: NodeId,
    map: LocalMap<3>,
    shift: [i32; 2],
}

/// The largest tie drift the thesis allows, relative to the filament length (§3.1: `l/10³`).
pub const TIE_DRIFT_LIMIT: f64 = 1e-3;

impl<'a> NetworkProblemBuilder<'a> {
    /// Exact periodicity (default) or the penalty-tie variant.
    pub fn periodicity(mut self, periodicity: Periodicity) -> Self {
        self.periodicity = periodicity;
        self
    }

    /// The axial strain measure of every element (default [`AxialStrain::ArcLength`]; see
    /// [`mikado_beam::AxialStrain`]).
    pub fn axial_strain(mut self, measure: AxialStrain) -> Self {
        self.axial_strain = measure;
        self
    }

    /// Which macro DOFs are unknowns (default: none).
    pub fn macros(mut self, macros: MacroSet) -> Self {
        self.macros = macros;
        self
    }

    /// The filament length `L` used for dimensionless stresses (default 1, i.e. lengths are in
    /// units of `L`).
    pub fn filament_length(mut self, length: f64) -> Self {
        self.filament_length = length;
        self
    }

    /// Adds an energy on the macro state (e.g. the liquid cell).
    pub fn macro_term(mut self, term: Box<dyn MacroTerm>) -> Self {
        self.term = Some(term);
        self
    }

    /// Eliminates one macro DOF through `dependent = g(independent)`.
    pub fn macro_constraint(mut self, constraint: Box<dyn MacroConstraint>) -> Self {
        self.constraint = Some(constraint);
        self
    }

    /// Validates the input and sets up the DOF map, the blocks and their local maps.
    pub fn build(self) -> Result<NetworkProblem, RveError> {
        self.section.validate()?;
        check_positive("filament_length", self.filament_length)?;
        let pair = self
            .constraint
            .as_ref()
            .map(|c| (c.dependent(), c.independent()));
        let tie_k = match self.periodicity {
            Periodicity::Exact => None,
            Periodicity::PenaltyTie { stiffness } => {
                check_positive("tie stiffness", stiffness)?;
                Some(stiffness)
            }
        };
        let mut map = DofMap::new(self.mesh, self.macros, pair)?;
        let mesh = self.mesh;
        let independent = map
            .constraint_independent()
            .and_then(|q| map.macro_unknown(q));

        let n_el = mesh.elements.len();
        let mut geometry = Vec::with_capacity(n_el);
        let mut shifts = Vec::with_capacity(n_el);
        let mut ends = Vec::with_capacity(n_el);
        let mut maps = Vec::with_capacity(n_el);
        let mut dofs = Vec::new();
        let mut offsets = vec![0usize];
        let top: Vec<bool> = mesh.nodes.iter().map(|n| n.kind == NodeKind::Top).collect();
        let u1 = map.macro_source(MacroDof::U1);
        let u2 = map.macro_source(MacroDof::U2);
        let u12 = map.macro_source(MacroDof::U12);
        let mut image_nodes: std::collections::HashMap<(NodeId, [i32; 2]), [usize; 2]> =
            Default::default();
        let mut image_rots: std::collections::HashMap<(RotationId, [i32; 2]), Option<usize>> =
            Default::default();
        let mut ties = Vec::new();
        for e in &mesh.elements {
            geometry.push(PreparedGeometry::new(BeamGeometry {
                length: e.length,
                angle: e.angle,
                branch: None,
            }));
            shifts.push(e.shift);
            ends.push((e.nodes, e.rotations));
            let [a, b] = e.nodes;
            let (s0, s1) = (f64::from(e.shift[0]), f64::from(e.shift[1]));
            let plate_b = matches!(mesh.nodes[b.index()].kind, NodeKind::Top | NodeKind::Bottom);
            let tied = tie_k.is_some() && e.shift != [0, 0] && !plate_b;
            let mut rows: [Vec<(Source, f64)>; 6] = Default::default();
            let push = |rows: &mut [Vec<(Source, f64)>], r: usize, s: Option<Source>, c: f64| {
                if let Some(s) = s {
                    rows[r].push((s, c));
                }
            };
            push(&mut rows, 0, map.node_source(a, 0), 1.0);
            push(&mut rows, 1, map.node_source(a, 1), 1.0);
            push(&mut rows, 2, map.rotation_source(e.rotations[0]), 1.0);
            if tied {
                let key = (b, e.shift);
                let img = match image_nodes.get(&key) {
                    Some(&i) => i,
                    None => {
                        let i = [
                            map.push_unknown(Unknown::ImageNode(b, e.shift, Dof::Ux)),
                            map.push_unknown(Unknown::ImageNode(b, e.shift, Dof::Uy)),
                        ];
                        image_nodes.insert(key, i);
                        // The tie: image − node − macro image displacement.
                        let mut trows: [Vec<(Source, f64)>; 3] = Default::default();
                        trows[0].push((Source::Unknown(i[0]), 1.0));
                        trows[1].push((Source::Unknown(i[1]), 1.0));
                        push(&mut trows, 0, map.node_source(b, 0), -1.0);
                        push(&mut trows, 1, map.node_source(b, 1), -1.0);
                        if mesh.model == BoundaryModel::Periodic {
                            push(&mut trows, 0, u1, -s0);
                            push(&mut trows, 0, u12, -s1);
                            push(&mut trows, 1, u2, -s1);
                        }
                        ties.push((b, e.shift, trows));
                        i
                    }
                };
                let rkey = (e.rotations[1], e.shift);
                let rimg = match image_rots.get(&rkey) {
                    Some(&r) => r,
                    None => {
                        let r = map.rotation_source(e.rotations[1]).map(|_| {
                            map.push_unknown(Unknown::ImageRotation(e.rotations[1], e.shift))
                        });
                        image_rots.insert(rkey, r);
                        if let (Some(ri), Some(orig)) = (r, map.rotation_unknown(e.rotations[1])) {
                            let mut trows: [Vec<(Source, f64)>; 3] = Default::default();
                            trows[2].push((Source::Unknown(ri), 1.0));
                            trows[2].push((Source::Unknown(orig), -1.0));
                            ties.push((b, e.shift, trows));
                        }
                        r
                    }
                };
                push(&mut rows, 3, Some(Source::Unknown(img[0])), 1.0);
                push(&mut rows, 4, Some(Source::Unknown(img[1])), 1.0);
                push(&mut rows, 5, rimg.map(Source::Unknown), 1.0);
            } else {
                push(&mut rows, 3, map.node_source(b, 0), 1.0);
                push(&mut rows, 4, map.node_source(b, 1), 1.0);
                push(&mut rows, 5, map.rotation_source(e.rotations[1]), 1.0);
                if mesh.model == BoundaryModel::Periodic {
                    push(&mut rows, 3, u1, s0);
                    push(&mut rows, 3, u12, s1);
                    push(&mut rows, 4, u2, s1);
                }
            }
            maps.push(LocalMap::<6>::build(&rows, independent, &mut dofs));
            offsets.push(dofs.len());
        }
        let mut tie_blocks = Vec::with_capacity(ties.len());
        for (node, shift, trows) in &ties {
            let m = LocalMap::<3>::build(trows, independent, &mut dofs);
            offsets.push(dofs.len());
            tie_blocks.push(Tie {
                node: *node,
                map: m,
                shift: *shift,
            });
        }
        let mut problem = NetworkProblem {
            map,
            section: self.section,
            filament_length: self.filament_length,
            reference_positions: mesh.nodes.iter().map(|n| n.position).collect(),
            plate: mesh
                .nodes
                .iter()
                .map(|n| matches!(n.kind, NodeKind::Top | NodeKind::Bottom))
                .collect(),
            top,
            geometry,
            shifts,
            ends,
            maps,
            dofs,
            offsets,
            macro_map: None,
            macro_term: None,
            constraint: self.constraint,
            ties: tie_blocks,
            tie_k: tie_k.unwrap_or(0.0),
            axial_strain: self.axial_strain,
            chords: Vec::new(),
            chord_weights: Vec::new(),
            tie_chords: Vec::new(),
            tie_weights: Vec::new(),
            retraction: Mutex::new(None),
            local: Vec::new(),
        };
        problem.local = local_unknowns_of(mesh, &problem.map);
        problem.build_chords();
        if let Some(t) = self.term {
            problem = problem.with_macro_term(t);
        }
        Ok(problem)
    }
}

/// A meshed network under a boundary model, as a [`mikado_solve::Problem`].
///
/// Blocks `0..n_elements` are the beam elements (block `e` is element `e`); if a
/// [`MacroTerm`] is present and at least one macro DOF is an unknown, one more block follows
/// over the macro unknowns. Each element block's local DOFs are `u = B y` with `B` a 6 × k
/// matrix of 0/±1/shift entries fixed at setup (`y` = the block's unknowns, and the dependent
/// macro DOF of a constraint when present); its gradient is `Bᵀ f`, its Hessian `Bᵀ K B`, with
/// `f`, `K` from [`mikado_beam::corotational_with`] with the problem's [`AxialStrain`].
///
/// Every accessor taking a state `x` panics if `x.len() != n_dofs()`, like slice indexing.
pub struct NetworkProblem {
    map: DofMap,
    section: Section,
    filament_length: f64,
    reference_positions: Vec<[f64; 2]>,
    top: Vec<bool>,
    plate: Vec<bool>,
    /// Each element's reference geometry with its reference chord computed once.
    geometry: Vec<PreparedGeometry>,
    shifts: Vec<[i32; 2]>,
    ends: Vec<([NodeId; 2], [RotationId; 2])>,
    maps: Vec<LocalMap<6>>,
    dofs: Vec<usize>,
    offsets: Vec<usize>,
    macro_map: Option<LocalMap<3>>,
    macro_term: Option<Box<dyn MacroTerm>>,
    constraint: Option<Box<dyn MacroConstraint>>,
    ties: Vec<Tie>,
    tie_k: f64,
    axial_strain: AxialStrain,
    /// Each element's chord as a linear map of the unknowns, and its fit weight `1/l0`
    /// (the private `retract` module).
    chords: Vec<ChordMap>,
    chord_weights: Vec<f64>,
    /// The penalty ties' translation gaps as linear maps, kept by the fit, and their weights.
    tie_chords: Vec<ChordMap>,
    tie_weights: Vec<f64>,
    /// The factorised fit of the retraction for the last set of free unknowns it was asked for.
    retraction: Mutex<Option<Retraction>>,
    /// The unknowns of the nodes inside segments ([`mikado_solve::Problem::local_unknowns`]),
    /// ascending.
    local: Vec<usize>,
}

/// The unknowns of the mesh's interior nodes (inside a segment, or a kept filament end): their
/// translations and the rotations their elements use there. Only the elements of their own
/// segment depend on them (penalty ties join an image to its node; the solver's grouping follows
/// the blocks, so that is safe too).
fn local_unknowns_of(mesh: &Mesh, map: &DofMap) -> Vec<usize> {
    let interior = |n: NodeId| mesh.nodes[n.index()].kind == NodeKind::Interior;
    let mut out = Vec::new();
    for (i, node) in mesh.nodes.iter().enumerate() {
        if node.kind == NodeKind::Interior {
            for d in [Dof::Ux, Dof::Uy] {
                out.extend(map.node_unknown(NodeId::new(i), d));
            }
        }
    }
    for e in &mesh.elements {
        for k in 0..2 {
            if interior(e.nodes[k]) {
                out.extend(map.rotation_unknown(e.rotations[k]));
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

impl std::fmt::Debug for NetworkProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NetworkProblem")
            .field("model", &self.map.model())
            .field("n_unknowns", &self.map.n_unknowns())
            .field("n_elements", &self.geometry.len())
            .field("axial_strain", &self.axial_strain)
            .field("macro_term", &self.macro_term.as_ref().map(|t| t.name()))
            .field("constraint", &self.constraint.as_ref().map(|c| c.name()))
            .finish()
    }
}

impl NetworkProblem {
    /// A problem with the given macro unknowns, no macro term and no constraint, `L = 1`.
    pub fn new(mesh: &Mesh, section: Section, macros: MacroSet) -> Result<Self, RveError> {
        Self::builder(mesh, section).macros(macros).build()
    }

    /// A builder (macro unknowns, filament length, macro term, constraint).
    pub fn builder(mesh: &Mesh, section: Section) -> NetworkProblemBuilder<'_> {
        NetworkProblemBuilder {
            mesh,
            section,
            macros: MacroSet::default(),
            filament_length: 1.0,
            term: None,
            constraint: None,
            periodicity: Periodicity::Exact,
            axial_strain: AxialStrain::default(),
        }
    }

    /// Adds (or replaces) the energy term on the macro state, as one more block over the macro
    /// unknowns. Call before handing the problem to a solver (the block list must then stay
    /// fixed).
    pub fn with_macro_term(mut self, term: Box<dyn MacroTerm>) -> Self {
        let n_fixed = self.geometry.len() + self.ties.len();
        self.dofs.truncate(self.offsets[n_fixed]);
        self.offsets.truncate(n_fixed + 1);
        self.macro_map = None;
        let independent = self
            .map
            .constraint_independent()
            .and_then(|q| self.map.macro_unknown(q));
        let mut rows: [Vec<(Source, f64)>; 3] = Default::default();
        for q in MacroDof::ALL {
            if let Some(s) = self.map.macro_source(q) {
                rows[q.index()].push((s, 1.0));
            }
        }
        let start = self.dofs.len();
        let m = LocalMap::<3>::build(&rows, independent, &mut self.dofs);
        if self.dofs.len() > start {
            self.offsets.push(self.dofs.len());
            self.macro_map = Some(m);
        }
        self.macro_term = Some(term);
        self
    }

    /// The DOF map.
    pub fn dof_map(&self) -> &DofMap {
        &self.map
    }

    /// The section (EA, EI) of every element.
    pub fn section(&self) -> Section {
        self.section
    }

    /// The axial strain measure of the elements.
    pub fn axial_strain(&self) -> AxialStrain {
        self.axial_strain
    }

    /// The filament length `L` used for dimensionless stresses.
    pub fn filament_length(&self) -> f64 {
        self.filament_length
    }

    /// Number of beam elements.
    pub fn n_elements(&self) -> usize {
        self.geometry.len()
    }

    /// What block `b` stands for.
    pub fn block_kind(&self, b: usize) -> BlockKind {
        if b < self.geometry.len() {
            BlockKind::Element(ElementId::new(b))
        } else if b < self.geometry.len() + self.ties.len() {
            let t = &self.ties[b - self.geometry.len()];
            BlockKind::Tie(t.node, t.shift)
        } else {
            BlockKind::MacroTerm
        }
    }

    /// The macro term, if any.
    pub fn macro_term(&self) -> Option<&dyn MacroTerm> {
        self.macro_term.as_deref()
    }

    /// The unknown of a macro DOF (`None`: held at zero, or the dependent DOF of a constraint).
    pub fn macro_unknown(&self, q: MacroDof) -> Option<usize> {
        self.map.macro_unknown(q)
    }

    /// A zero state (the reference configuration).
    pub fn zero_state(&self) -> Vec<f64> {
        vec![0.0; self.map.n_unknowns()]
    }

    /// Checks a state's length and finiteness.
    pub fn check_state(&self, x: &[f64]) -> Result<(), RveError> {
        if x.len() != self.map.n_unknowns() {
            return Err(RveError::StateLength {
                got: x.len(),
                expected: self.map.n_unknowns(),
            });
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(RveError::InvalidOption {
                field: "state entry",
                value: x[i],
                allowed: "finite",
            });
        }
        Ok(())
    }

    /// [`RveError::StateLength`] unless `x` has one entry per unknown.
    fn check_len(&self, x: &[f64]) -> Result<(), RveError> {
        if x.len() == self.map.n_unknowns() {
            Ok(())
        } else {
            Err(RveError::StateLength {
                got: x.len(),
                expected: self.map.n_unknowns(),
            })
        }
    }

    /// The index of element `e`, [`RveError::ElementOutOfRange`] beyond the mesh.
    fn element_index(&self, e: ElementId) -> Result<usize, RveError> {
        if e.index() < self.geometry.len() {
            Ok(e.index())
        } else {
            Err(RveError::ElementOutOfRange {
                element: e,
                n_elements: self.geometry.len(),
            })
        }
    }

    /// The unknown of a constraint's independent macro DOF (`None` without a constraint; the
    /// builder makes the independent DOF an unknown).
    #[inline]
    fn independent_unknown(&self) -> Option<usize> {
        self.map
            .constraint_independent()
            .and_then(|q| self.map.macro_unknown(q))
    }

    #[inline]
    fn dep_value(&self, x: &[f64]) -> MacroMapValue {
        match (&self.constraint, self.independent_unknown()) {
            (Some(c), Some(i)) => c.map(x[i]),
            _ => MacroMapValue {
                value: 0.0,
                d1: 0.0,
                d2: 0.0,
            },
        }
    }

    /// [`dep_value`](Self::dep_value) for a block whose map uses the dependent macro DOF
    /// (`has_dep`), zero otherwise.
    fn dep_if(&self, has_dep: bool, x: &[f64]) -> MacroMapValue {
        if has_dep {
            self.dep_value(x)
        } else {
            MacroMapValue {
                value: 0.0,
                d1: 0.0,
                d2: 0.0,
            }
        }
    }

    /// Tie `i`'s gap `[Δx, Δy, Δθ]` (image minus node minus image shift) at `x`, and the
    /// dependent macro value its map used.
    fn tie_gap(&self, i: usize, x: &[f64]) -> ([f64; 3], MacroMapValue) {
        let t = &self.ties[i];
        let b = self.geometry.len() + i;
        let g = self.dep_if(t.map.has_dep(), x);
        let d = t
            .map
            .gather(&self.dofs[self.offsets[b]..self.offsets[b + 1]], x, g.value);
        (d, g)
    }

    /// `Q = [U1, U2, U12]` at state `x` (0 for a DOF not modelled, `g(Q_ind)` for a dependent).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn macro_values(&self, x: &[f64]) -> Result<[f64; 3], RveError> {
        self.check_len(x)?;
        Ok(self.q_values(x))
    }

    /// [`macro_values`](Self::macro_values) for a state of the right length.
    fn q_values(&self, x: &[f64]) -> [f64; 3] {
        let dep = self.dep_value(x).value;
        let mut q = [0.0; 3];
        for d in MacroDof::ALL {
            q[d.index()] = match self.map.macro_slot(d) {
                MacroSlot::Zero => 0.0,
                MacroSlot::Unknown(i) => x[i],
                MacroSlot::Dependent => dep,
            };
        }
        q
    }

    /// The first-order change of `Q = [U1, U2, U12]` for an increment of the unknowns, given
    /// as the increment `rate(i)` of each macro unknown `i` (node DOFs do not enter `Q`): a
    /// macro unknown changes by its own increment, the dependent DOF of a constraint by
    /// `g'(Q_ind) · rate(ind)`, a DOF not modelled not at all.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn macro_rate(&self, x: &[f64], rate: &dyn Fn(usize) -> f64) -> Result<[f64; 3], RveError> {
        self.check_len(x)?;
        let mut dq = [0.0; 3];
        for d in MacroDof::ALL {
            dq[d.index()] = match self.map.macro_slot(d) {
                MacroSlot::Zero => 0.0,
                MacroSlot::Unknown(i) => rate(i),
                MacroSlot::Dependent => self
                    .independent_unknown()
                    .map_or(0.0, |i| self.dep_value(x).d1 * rate(i)),
            };
        }
        Ok(dq)
    }

    /// Current box `[lx, ly] = [lx0 + U1, ly0 + U2]` (eq. 4.3).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn box_size(&self, x: &[f64]) -> Result<[f64; 2], RveError> {
        self.check_len(x)?;
        Ok(self.box_of(x))
    }

    /// [`box_size`](Self::box_size) for a state of the right length.
    fn box_of(&self, x: &[f64]) -> [f64; 2] {
        let s = self.macro_state_of(x);
        [s.lx(), s.ly()]
    }

    /// Macro state (for [`MacroTerm`]s and reports).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn macro_state(&self, x: &[f64]) -> Result<MacroState, RveError> {
        self.check_len(x)?;
        Ok(self.macro_state_of(x))
    }

    /// [`macro_state`](Self::macro_state) for a state of the right length.
    fn macro_state_of(&self, x: &[f64]) -> MacroState {
        MacroState {
            q: self.q_values(x),
            reference_box: self.map.reference_box(),
        }
    }

    /// Displacement `[ux, uy]` of a node (0 for fixed DOFs, `[U12, U2]` on the unit cell's top
    /// plate); `None` for a node beyond the mesh or a state `x` of the wrong length.
    pub fn node_displacement(&self, x: &[f64], node: NodeId) -> Option<[f64; 2]> {
        if x.len() != self.map.n_unknowns() || node.index() >= self.map.n_nodes() {
            return None;
        }
        let q = self.q_values(x);
        let mut u = [0.0; 2];
        for (axis, dof) in [(0, Dof::Ux), (1, Dof::Uy)] {
            u[axis] = match self.map.node_slot(node, dof)? {
                NodeSlot::Fixed => 0.0,
                NodeSlot::Unknown(i) => x[i],
                NodeSlot::Macro(m) => q[m.index()],
            };
        }
        Some(u)
    }

    /// Current position `X + u` of a node (not wrapped into the box); `None` as for
    /// [`node_displacement`](Self::node_displacement).
    pub fn node_position(&self, x: &[f64], node: NodeId) -> Option<[f64; 2]> {
        let u = self.node_displacement(x, node)?;
        let p = self.reference_positions.get(node.index())?;
        Some([p[0] + u[0], p[1] + u[1]])
    }

    /// A rotation (radians, counter-clockwise positive; 0 when fixed).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length,
    /// [`RveError::RotationOutOfRange`] for a rotation beyond the mesh.
    pub fn rotation(&self, x: &[f64], r: RotationId) -> Result<f64, RveError> {
        self.check_len(x)?;
        if r.index() >= self.map.n_rotations() {
            return Err(RveError::RotationOutOfRange {
                rotation: r,
                n_rotations: self.map.n_rotations(),
            });
        }
        Ok(self.map.rotation_unknown(r).map_or(0.0, |i| x[i]))
    }

    /// The element's local DOFs `[ux_a, uy_a, θ_a, ux_b, uy_b, θ_b]`, with node `b`'s
    /// displacement including its image shift (`shift[0]·(U1, 0) + shift[1]·(U12, U2)`).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length,
    /// [`RveError::ElementOutOfRange`] for an element beyond the mesh.
    pub fn element_local_dofs(&self, x: &[f64], e: ElementId) -> Result<Vector6, RveError> {
        self.check_len(x)?;
        Ok(self.local_dofs(x, self.element_index(e)?))
    }

    /// [`element_local_dofs`](Self::element_local_dofs) of element index `b` (in range) for a
    /// state of the right length.
    fn local_dofs(&self, x: &[f64], b: usize) -> Vector6 {
        let dep = self.dep_if(self.maps[b].has_dep(), x).value;
        let dofs = &self.dofs[self.offsets[b]..self.offsets[b + 1]];
        Vector6::from(self.maps[b].gather(dofs, x, dep))
    }

    /// From now on, takes the branch of every element's chord rotation ψ (defined modulo 2π)
    /// that keeps its mean local end rotation `(φ_a + φ_b)/2` nearest its value at `x`
    /// ([`BeamGeometry::branch`]); call it with each converged state. The energy is then smooth
    /// along a load path unless that mean changes by π within one step, whereas the default
    /// (mean 0) has a kink where an element's ends both turn π from its chord, which stalled
    /// the line search at l_b = 1e-4 (ρ̄ 13, seed 4, step 50: an element at 3.1408 rad). An
    /// element that spins as a whole keeps its branch either way. Energies and forces of a
    /// state are unchanged wherever both choices pick the same branch. Returns false (and changes nothing) when `x`
    /// has the wrong length or a non-finite chord rotation.
    pub fn update_branches(&mut self, x: &[f64]) -> bool {
        if x.len() != mikado_solve::Problem::n_dofs(self) {
            return false;
        }
        let mut psi = Vec::with_capacity(self.geometry.len());
        for e in 0..self.geometry.len() {
            let l = self.kinematics_of(x, e);
            let p = 0.5 * (l.phi_a + l.phi_b);
            if !p.is_finite() {
                return false;
            }
            psi.push(p);
        }
        for (g, p) in self.geometry.iter_mut().zip(psi) {
            g.set_branch(Some(p));
        }
        true
    }

    /// The branch hints of the elements (see [`NetworkProblem::update_branches`]), in element
    /// order; `None` until the first update.
    pub fn branches(&self) -> Vec<Option<f64>> {
        self.geometry.iter().map(|g| g.geometry().branch).collect()
    }

    /// Puts back branch hints saved with [`NetworkProblem::branches`]; false (and nothing
    /// changed) when their number is not the number of elements or one is not finite.
    pub fn set_branches(&mut self, branches: &[Option<f64>]) -> bool {
        if branches.len() != self.geometry.len()
            || branches.iter().any(|b| b.is_some_and(|v| !v.is_finite()))
        {
            return false;
        }
        for (g, &b) in self.geometry.iter_mut().zip(branches) {
            g.set_branch(b);
        }
        true
    }

    /// The element's reference geometry; `None` beyond the mesh.
    pub fn element_geometry(&self, e: ElementId) -> Option<BeamGeometry> {
        self.geometry.get(e.index()).map(|g| *g.geometry())
    }

    /// The element's current chord `d = d0 + u_b − u_a` (including the image shift).
    ///
    /// Errors as [`element_local_dofs`](Self::element_local_dofs).
    pub fn element_chord(&self, x: &[f64], e: ElementId) -> Result<[f64; 2], RveError> {
        let u = self.element_local_dofs(x, e)?;
        Ok(mikado_beam::current_chord(&self.geometry[e.index()], &u))
    }

    /// One element's local (corotated) quantities: chord, axial strain (the problem's
    /// [`AxialStrain`] measure) and force `N` (tension positive), end rotations from the chord
    /// and end moments (counter-clockwise positive, exerted on the element by its nodes);
    /// conventions in [`mikado_beam::BeamLocal`].
    ///
    /// Errors as [`element_local_dofs`](Self::element_local_dofs).
    pub fn element_local(
        &self,
        x: &[f64],
        e: ElementId,
    ) -> Result<mikado_beam::BeamLocal, RveError> {
        self.check_len(x)?;
        Ok(self.local_of(x, self.element_index(e)?))
    }

    /// [`element_local`](Self::element_local) of element index `e` (in range) for a state of
    /// the right length.
    fn local_of(&self, x: &[f64], e: usize) -> mikado_beam::BeamLocal {
        let u = self.local_dofs(x, e);
        mikado_beam::local_state_with(&self.geometry[e], &self.section, &u, self.axial_strain)
    }

    /// The corotational kinematics (chord, chord rotation, end rotations) of element index `e`
    /// (in range) for a state of the right length: the rotations of [`local_of`](Self::local_of)
    /// bit for bit, without the axial strain and moments.
    fn kinematics_of(&self, x: &[f64], e: usize) -> mikado_beam::Kinematics {
        mikado_beam::kinematics(&self.geometry[e], &self.local_dofs(x, e))
    }

    /// One element's energy split.
    ///
    /// Errors as [`element_local_dofs`](Self::element_local_dofs).
    pub fn element_energy(&self, x: &[f64], e: ElementId) -> Result<BeamEnergy, RveError> {
        let u = self.element_local_dofs(x, e)?;
        Ok(self.energy_of(e.index(), &u))
    }

    /// Element `e`'s energy split at its local DOFs `u`.
    fn energy_of(&self, e: usize, u: &Vector6) -> BeamEnergy {
        mikado_beam::energy_with(&self.geometry[e], &self.section, u, self.axial_strain)
    }

    /// The largest local end rotation `max(|φ_a|, |φ_b|)` over all elements (radians, the end
    /// rotation from the element's chord; see [`mikado_beam::BeamLocal`]) and the element where it
    /// occurs (`None` without elements). A measure of whether the mesh resolves the deformation:
    /// the cubic element (and its bowing term) is accurate for `|φ| ≲ 0.5`; beyond `≈ 1` an
    /// element stands for a strongly curved piece of filament and the mesh should be refined.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn max_local_rotation(&self, x: &[f64]) -> Result<(f64, Option<ElementId>), RveError> {
        self.check_len(x)?;
        let mut best = (0.0, None);
        for e in 0..self.geometry.len() {
            let id = ElementId::new(e);
            let l = self.kinematics_of(x, e);
            let m = l.phi_a.abs().max(l.phi_b.abs());
            if best.1.is_none() || m > best.0 {
                best = (m, Some(id));
            }
        }
        Ok(best)
    }

    /// The fraction of elements (0..=1) with an end rotation from the chord above `threshold`
    /// radians (0 without elements). See [`max_local_rotation`](Self::max_local_rotation).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length,
    /// [`RveError::InvalidOption`] for a `threshold` that is NaN or negative (a NaN once gave 0).
    pub fn fraction_rotated_beyond(&self, x: &[f64], threshold: f64) -> Result<f64, RveError> {
        self.check_len(x)?;
        if threshold.is_nan() || threshold < 0.0 {
            return Err(RveError::InvalidOption {
                field: "rotation threshold",
                value: threshold,
                allowed: ">= 0 radians (not NaN)",
            });
        }
        let n = self.geometry.len();
        if n == 0 {
            return Ok(0.0);
        }
        let count = (0..n)
            .filter(|&e| {
                let l = self.kinematics_of(x, e);
                l.phi_a.abs().max(l.phi_b.abs()) > threshold
            })
            .count();
        Ok(count as f64 / n as f64)
    }

    /// Energy of every element, in element order.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn element_energies(&self, x: &[f64]) -> Result<Vec<BeamEnergy>, RveError> {
        self.check_len(x)?;
        Ok((0..self.geometry.len())
            .map(|e| self.energy_of(e, &self.local_dofs(x, e)))
            .collect())
    }

    /// Total energies: stretching, bending and the macro term.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn energies(&self, x: &[f64]) -> Result<Energies, RveError> {
        self.check_len(x)?;
        Ok(self.energies_of(x))
    }

    /// [`energies`](Self::energies) for a state of the right length.
    fn energies_of(&self, x: &[f64]) -> Energies {
        let mut out = Energies::default();
        for e in 0..self.geometry.len() {
            let en = self.energy_of(e, &self.local_dofs(x, e));
            out.stretch += en.stretch;
            out.bend += en.bend;
        }
        if let Some(t) = &self.macro_term {
            out.macro_term = t.energy(&self.macro_state_of(x));
        }
        for i in 0..self.ties.len() {
            out.tie += self.tie_eval(i, x, None, None);
        }
        out
    }

    /// Tie block `i`: energy, and optionally gradient/Hessian.
    fn tie_eval(
        &self,
        i: usize,
        x: &[f64],
        grad: Option<&mut [f64]>,
        hess: Option<&mut [f64]>,
    ) -> f64 {
        let t = &self.ties[i];
        let (d, g) = self.tie_gap(i, x);
        let k = self.tie_k;
        let kr = k * self.filament_length * self.filament_length;
        let energy = 0.5 * k * (d[0] * d[0] + d[1] * d[1]) + 0.5 * kr * d[2] * d[2];
        if grad.is_some() || hess.is_some() {
            let f = [k * d[0], k * d[1], kr * d[2]];
            let km = [k, 0.0, 0.0, 0.0, k, 0.0, 0.0, 0.0, kr];
            t.map.scatter(&f, &km, g, grad, hess);
        }
        energy
    }

    /// Penalty-tie variant: the largest distance `|u_img − u_node − image shift|` between a node
    /// and its tied image (0 with exact periodicity).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn tie_drift(&self, x: &[f64]) -> Result<f64, RveError> {
        self.check_len(x)?;
        let mut m = 0.0f64;
        for i in 0..self.ties.len() {
            let (d, _) = self.tie_gap(i, x);
            m = m.max(d[0].hypot(d[1]));
        }
        Ok(m)
    }

    /// Penalty-tie variant: checks the drift against the thesis's limit
    /// `TIE_DRIFT_LIMIT · L` (§3.1); returns the drift.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length,
    /// [`RveError::TieDrift`] for a drift at or above the limit (or not finite).
    pub fn check_tie_drift(&self, x: &[f64]) -> Result<f64, RveError> {
        let drift = self.tie_drift(x)?;
        let limit = TIE_DRIFT_LIMIT * self.filament_length;
        if drift.is_finite() && drift < limit {
            Ok(drift)
        } else {
            Err(RveError::TieDrift { drift, limit })
        }
    }

    /// Total energy `E(x)` (beams, penalty ties and the macro term).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn energy(&self, x: &[f64]) -> Result<f64, RveError> {
        Ok(self.energies(x)?.total())
    }

    /// Internal force `∂E/∂u_n` of every node (translational part, assembled from the elements),
    /// indexed by [`NodeId`]. It is zero at equilibrium on a free node; on a fixed node (pinned,
    /// clamped, or following a plate) it is the reaction, i.e. the external force needed to
    /// hold the node.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn node_forces(&self, x: &[f64]) -> Result<Vec<[f64; 2]>, RveError> {
        self.check_len(x)?;
        Ok(self.node_forces_of(x))
    }

    /// [`node_forces`](Self::node_forces) for a state of the right length.
    fn node_forces_of(&self, x: &[f64]) -> Vec<[f64; 2]> {
        let mut out = vec![[0.0; 2]; self.reference_positions.len()];
        for e in 0..self.geometry.len() {
            let f = self.element_force(x, e);
            let ([a, b], _) = self.ends[e];
            out[a.index()][0] += f[0];
            out[a.index()][1] += f[1];
            out[b.index()][0] += f[3];
            out[b.index()][1] += f[4];
        }
        out
    }

    fn element_force(&self, x: &[f64], e: usize) -> Vector6 {
        self.element_force_eval(x, e).force
    }

    /// Element index `e`'s energies and internal force at `x` (right length), with the
    /// problem's axial strain measure.
    fn element_force_eval(&self, x: &[f64], e: usize) -> mikado_beam::BeamForce {
        let u = self.local_dofs(x, e);
        mikado_beam::force_with(&self.geometry[e], &self.section, &u, self.axial_strain)
    }

    /// Conjugate forces of the beams alone, `F = ∂E_beams/∂Q` with all node DOFs held fixed, for
    /// every macro DOF whether or not it is an unknown (eq. 4.10b). For a prescribed macro DOF
    /// at equilibrium this is its reaction; for a free one it is zero. In the unit cell,
    /// `F12 = Σ_top F1^(i)` and `F2 = Σ_top F2^(i)` (the top-plate forces of eq. 4.13) and
    /// `F1 = Σ_e shift[0] f_bx` is the derivative with respect to the (fixed) box width.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn network_conjugate_forces(&self, x: &[f64]) -> Result<[f64; 3], RveError> {
        self.check_len(x)?;
        Ok(self.network_conjugate_of(x))
    }

    /// [`network_conjugate_forces`](Self::network_conjugate_forces) for a state of the right
    /// length.
    fn network_conjugate_of(&self, x: &[f64]) -> [f64; 3] {
        let mut big_f = [0.0; 3];
        for e in 0..self.geometry.len() {
            self.add_element_conjugate_forces(e, &self.element_force(x, e), &mut big_f);
        }
        self.add_tie_conjugate_forces(x, &mut big_f);
        big_f
    }

    /// Element `e`'s part of [`network_conjugate_forces`](Self::network_conjugate_forces), from
    /// its internal force `f`.
    fn add_element_conjugate_forces(&self, e: usize, f: &Vector6, big_f: &mut [f64; 3]) {
        let [s0, s1] = self.shifts[e];
        let (s0, s1) = (f64::from(s0), f64::from(s1));
        let ([a, b], _) = self.ends[e];
        let tied = !self.ties.is_empty() && self.shifts[e] != [0, 0] && !self.plate[b.index()];
        if !tied {
            big_f[0] += s0 * f[3];
            big_f[1] += s1 * f[4];
            big_f[2] += s1 * f[3];
        }
        if self.top[a.index()] {
            big_f[2] += f[0];
            big_f[1] += f[1];
        }
        if self.top[b.index()] {
            big_f[2] += f[3];
            big_f[1] += f[4];
        }
    }

    /// The penalty ties' part of [`network_conjugate_forces`](Self::network_conjugate_forces):
    /// they carry the image shifts instead, `∂E_tie/∂Q = −s·(k Δ)`.
    fn add_tie_conjugate_forces(&self, x: &[f64], big_f: &mut [f64; 3]) {
        for (i, t) in self.ties.iter().enumerate() {
            let (d, _) = self.tie_gap(i, x);
            let (s0, s1) = (f64::from(t.shift[0]), f64::from(t.shift[1]));
            if self.map.model() == BoundaryModel::Periodic {
                big_f[0] -= s0 * self.tie_k * d[0];
                big_f[2] -= s1 * self.tie_k * d[0];
                big_f[1] -= s1 * self.tie_k * d[1];
            } else {
                big_f[0] -= s0 * self.tie_k * d[0];
            }
        }
    }

    /// Total conjugate forces `F = ∂E/∂Q` (beams plus the macro term's gradient), each taken as a
    /// partial derivative with the node DOFs held fixed and, under a constraint, the dependent
    /// DOF treated as an independent variable (so its entry is the constraint's reaction).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn conjugate_forces(&self, x: &[f64]) -> Result<[f64; 3], RveError> {
        self.check_len(x)?;
        Ok(self.conjugate_of(x))
    }

    /// [`conjugate_forces`](Self::conjugate_forces) for a state of the right length.
    fn conjugate_of(&self, x: &[f64]) -> [f64; 3] {
        let mut f = self.network_conjugate_of(x);
        if let Some(t) = &self.macro_term {
            let g = t.eval(&self.macro_state_of(x)).grad;
            for i in 0..3 {
                f[i] += g[i];
            }
        }
        f
    }

    /// The stress of conjugate forces `f` in the box of `x` (right length), eq. 4.10.
    fn stress_from(&self, x: &[f64], f: [f64; 3]) -> Stress {
        let [lx, ly] = self.box_of(x);
        Stress {
            sigma1: f[0] / ly,
            sigma2: f[1] / lx,
            tau: f[2] / lx,
        }
    }

    /// Total stress from the conjugate forces (eq. 4.10): `σ1 = F1/ly`, `σ2 = F2/lx`,
    /// `τ = F12/lx` (force/length), including the macro term.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn stress(&self, x: &[f64]) -> Result<Stress, RveError> {
        Ok(self.stress_from(x, self.conjugate_forces(x)?))
    }

    /// The network's part of [`NetworkProblem::stress`] (without the macro term).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn network_stress(&self, x: &[f64]) -> Result<Stress, RveError> {
        Ok(self.stress_from(x, self.network_conjugate_forces(x)?))
    }

    /// [`NetworkProblem::stress`] made dimensionless, `σ̄ = σ L/EA` (eq. 4.12).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length. (`L` and `EA` are
    /// checked finite and > 0 by the builder, so [`Stress::dimensionless`] does not fail here.)
    pub fn stress_bar(&self, x: &[f64]) -> Result<Stress, RveError> {
        self.stress(x)?
            .dimensionless(self.filament_length, self.section.ea)
    }

    /// Unit cell only: the top-plate reaction stresses of eq. 4.13, `τ = (1/lx) Σ_top F1^(i)`,
    /// `σ2 = (1/lx) Σ_top F2^(i)`, assembled from the element forces on the top nodes
    /// (`sigma1` is `F1/ly` as in [`NetworkProblem::network_stress`]). `Ok(None)` for the RVE.
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length (for either model).
    pub fn top_plate_stress(&self, x: &[f64]) -> Result<Option<Stress>, RveError> {
        self.check_len(x)?;
        if self.map.model() != BoundaryModel::UnitCell {
            return Ok(None);
        }
        let forces = self.node_forces_of(x);
        let (mut fx, mut fy) = (0.0, 0.0);
        for (n, f) in forces.iter().enumerate() {
            if self.top[n] {
                fx += f[0];
                fy += f[1];
            }
        }
        let [lx, ly] = self.box_of(x);
        Ok(Some(Stress {
            sigma1: self.network_conjugate_of(x)[0] / ly,
            sigma2: fy / lx,
            tau: fx / lx,
        }))
    }

    /// Virial stress `W = (1/A) Σ_e d_e ⊗ f_e`, `W[i][j] = (1/A) Σ_e d_i f_j`, with `d_e` the
    /// current chord (image shift included), `f_e` the element's translational internal force
    /// at node `b` and `A = lx ly`. At equilibrium of a periodic RVE, `W_yy = σ2`,
    /// `W_yx = W_xy = τ` and `W_xx = σ1 + U12 τ/ly` (derivation in the crate docs).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn virial_stress(&self, x: &[f64]) -> Result<[[f64; 2]; 2], RveError> {
        self.check_len(x)?;
        let pairs = (0..self.geometry.len()).map(|e| {
            let u = self.local_dofs(x, e);
            let g = &self.geometry[e];
            let f = mikado_beam::force_with(g, &self.section, &u, self.axial_strain).force;
            (mikado_beam::current_chord(g, &u), [f[3], f[4]])
        });
        let [lx, ly] = self.box_of(x);
        Ok(mikado_beam::virial(pairs, lx * ly))
    }

    /// Strains `Γ = U12/ly`, `ε1 = ln(lx/lx0)`, `ε2 = ln(ly/ly0)` (eq. 5.8).
    ///
    /// Errors: [`RveError::StateLength`] for a state of the wrong length.
    pub fn strains(&self, x: &[f64]) -> Result<Strains, RveError> {
        self.check_len(x)?;
        Ok(self.strains_of(x))
    }

    /// [`strains`](Self::strains) for a state of the right length.
    fn strains_of(&self, x: &[f64]) -> Strains {
        let q = self.q_values(x);
        let [lx0, ly0] = self.map.reference_box();
        let (lx, ly) = (lx0 + q[0], ly0 + q[1]);
        Strains {
            gamma: q[2] / ly,
            eps1: (lx / lx0).ln(),
            eps2: (ly / ly0).ln(),
        }
    }

    /// The affine state for macro values `q = [U1, U2, U12]`: every node at
    /// `x_n = F X_n` relative to the pinned node (the origin for the unit cell), with
    /// `F = [[lx/lx0, U12/ly0], [0, ly/ly0]]`, so that every element chord is `d = F d0`; every
    /// free rotation set to the chord rotation of the first element that uses it (exact for
    /// hinged crosslinks on straight filaments). Under a constraint the dependent entry of `q`
    /// is replaced by `g(q_ind)`.
    ///
    /// Fails if `q` is non-zero in a macro DOF that is not modelled.
    pub fn affine_state(&self, q: [f64; 3]) -> Result<Vec<f64>, RveError> {
        let mut q = q;
        for d in MacroDof::ALL {
            if !q[d.index()].is_finite() {
                return Err(RveError::InvalidOption {
                    field: "affine macro value",
                    value: q[d.index()],
                    allowed: "finite",
                });
            }
            if self.map.macro_slot(d) == MacroSlot::Zero && q[d.index()] != 0.0 {
                return Err(RveError::MacroNotModelled { dof: d });
            }
        }
        let mut x = self.zero_state();
        for d in MacroDof::ALL {
            if let Some(i) = self.map.macro_unknown(d) {
                x[i] = q[d.index()];
            }
        }
        if let Some(c) = &self.constraint {
            q[c.dependent().index()] = c.map(q[c.independent().index()]).value;
        }
        let reference_box = self.map.reference_box();
        let origin = self
            .map
            .pinned_node()
            .map_or([0.0, 0.0], |n| self.reference_positions[n.index()]);
        for (n, &p) in self.reference_positions.iter().enumerate() {
            let u = affine_displacement(reference_box, q, origin, p);
            for (axis, dof) in [(0, Dof::Ux), (1, Dof::Uy)] {
                if let Some(i) = self.map.node_unknown(NodeId::new(n), dof) {
                    x[i] = u[axis];
                }
            }
        }
        let mut done = vec![false; self.map.n_rotations()];
        for e in 0..self.geometry.len() {
            let g = self.geometry[e].geometry();
            let psi = affine_chord_rotation(reference_box, q, g.length, g.angle);
            for r in self.ends[e].1 {
                if !done[r.index()] {
                    done[r.index()] = true;
                    if let Some(i) = self.map.rotation_unknown(r) {
                        x[i] = psi;
                    }
                }
            }
        }
        Ok(x)
    }

    /// A natural force scale of the problem, `EA` (used by solvers to make residual tolerances
    /// dimensionless).
    pub fn ea(&self) -> f64 {
        self.section.ea
    }
}

impl NetworkProblem {
    /// The chord maps of the retraction from the elements' local maps: `c = d0 + (u_b − u_a)`
    /// with the translation rows 0, 1 (`a`) and 3, 4 (`b`).
    fn build_chords(&mut self) {
        let ne = self.geometry.len();
        self.chords = (0..ne)
            .map(|b| {
                let dofs = &self.dofs[self.offsets[b]..self.offsets[b + 1]];
                let rows = [(0, -1.0, 0.0), (1, 0.0, -1.0), (3, 1.0, 0.0), (4, 0.0, 1.0)];
                chord_map(&self.maps[b], dofs, &rows)
            })
            .collect();
        self.chord_weights = self
            .geometry
            .iter()
            .map(|g| 1.0 / g.geometry().length)
            .collect();
        // A tie's gap rows 0, 1 (image − node − shift) are kept, as stiff as the stiffest element.
        let stiffest = self.chord_weights.iter().fold(0.0_f64, |m, &w| m.max(w));
        self.tie_chords = (0..self.ties.len())
            .map(|i| {
                let b = ne + i;
                let dofs = &self.dofs[self.offsets[b]..self.offsets[b + 1]];
                chord_map(&self.ties[i].map, dofs, &[(0, 1.0, 0.0), (1, 0.0, 1.0)])
            })
            .collect();
        self.tie_weights = vec![stiffest; self.ties.len()];
    }
}

/// The linear map `Σ_rows (sx, sy) · row` of a block's local rows onto a 2-vector, over the
/// block's unknowns (the dependent macro DOF left out), merged per unknown.
fn chord_map<const R: usize>(
    m: &LocalMap<R>,
    dofs: &[usize],
    rows: &[(usize, f64, f64)],
) -> ChordMap {
    let mut terms: Vec<(usize, f64, f64)> = Vec::new();
    for &(r, sx, sy) in rows {
        for (col, coef) in m.row(r) {
            if col >= m.n_cols() {
                continue;
            }
            let j = dofs[col];
            match terms.iter_mut().find(|t| t.0 == j) {
                Some(t) => {
                    t.1 += sx * coef;
                    t.2 += sy * coef;
                }
                None => terms.push((j, sx * coef, sy * coef)),
            }
        }
    }
    terms.retain(|t| t.1 != 0.0 || t.2 != 0.0);
    ChordMap { terms }
}

impl mikado_solve::Problem for NetworkProblem {
    /// The rotation-aware retraction of the private `retract` module: the free translational unknowns of
    /// `x` move by the least-squares fit of the element chords to their exactly rotated and
    /// stretched targets; penalty ties keep their gaps. False (and `x` unchanged) on a wrong
    /// length or when the fit cannot be factorised or solved.
    fn retract(&self, x0: &[f64], x: &mut [f64], free: &[bool]) -> bool {
        let n = mikado_solve::Problem::n_dofs(self);
        if x0.len() != n || x.len() != n || free.len() != n || self.chords.is_empty() {
            return false;
        }
        let Ok(mut guard) = self.retraction.lock() else {
            return false;
        };
        if !guard.as_ref().is_some_and(|r| r.matches(free)) {
            *guard = Retraction::build(
                &self.chords,
                &self.chord_weights,
                &self.tie_chords,
                &self.tie_weights,
                free,
            );
        }
        let Some(r) = guard.as_mut() else {
            return false;
        };
        let chord = |y: &[f64], e: usize| {
            mikado_beam::current_chord(&self.geometry[e], &self.local_dofs(y, e))
        };
        let xr: &[f64] = x;
        let Some(dx) = r.correction(
            &self.chords,
            &self.chord_weights,
            |e| chord(x0, e),
            |e| chord(xr, e),
        ) else {
            return false;
        };
        for (xi, d) in x.iter_mut().zip(dx) {
            *xi += d;
        }
        true
    }

    /// The unknowns of the nodes inside segments (and of kept filament ends): translations and
    /// rotations of [`NodeKind::Interior`] nodes.
    fn local_unknowns(&self, mask: &mut [bool]) {
        for &i in &self.local {
            if let Some(m) = mask.get_mut(i) {
                *m = true;
            }
        }
    }

    fn n_dofs(&self) -> usize {
        self.map.n_unknowns()
    }

    fn n_blocks(&self) -> usize {
        self.offsets.len() - 1
    }

    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[self.offsets[b]..self.offsets[b + 1]]
    }

    /// `EA`: residuals are measured against the stretching stiffness.
    fn force_scale(&self) -> f64 {
        self.section.ea
    }

    /// The filament length `L`.
    fn length_scale(&self) -> f64 {
        self.filament_length
    }

    /// Rotations: 1 rad. Displacements and macro DOFs: the reference length of the shortest
    /// element whose chord they enter (the chord `d0 + Δu` is known to `ε l0`), `L` for an
    /// unknown no element uses.
    fn roundoff_scales(&self, scales: &mut [f64]) {
        for (i, v) in scales.iter_mut().enumerate() {
            *v = match self.map.unknown(i) {
                Some(Unknown::Rotation(_)) | Some(Unknown::ImageRotation(..)) => 1.0,
                _ => self.filament_length,
            };
        }
        for b in 0..self.geometry.len() {
            let l0 = self.geometry[b].geometry().length;
            for &i in &self.dofs[self.offsets[b]..self.offsets[b + 1]] {
                let rotation = matches!(
                    self.map.unknown(i),
                    Some(Unknown::Rotation(_)) | Some(Unknown::ImageRotation(..))
                );
                if !rotation && i < scales.len() {
                    scales[i] = scales[i].min(l0);
                }
            }
        }
    }

    fn eval_block(&self, b: usize, x: &[f64], grad: Slot<'_>, hess: Slot<'_>) -> f64 {
        let dofs = &self.dofs[self.offsets[b]..self.offsets[b + 1]];
        if b < self.geometry.len() {
            let m = &self.maps[b];
            let g = self.dep_if(m.has_dep(), x);
            let u = Vector6::from(m.gather(dofs, x, g.value));
            let need = Need::of(grad.is_some(), hess.is_some());
            let ev = evaluate(
                &self.geometry[b],
                &self.section,
                &u,
                self.axial_strain,
                need,
            );
            if let Some(f) = &ev.force {
                let k = ev.tangent.as_ref().map_or(&[][..], |k| k.as_slice());
                m.scatter(f.as_slice(), k, g, grad, hess);
            }
            ev.energy
        } else if b < self.geometry.len() + self.ties.len() {
            self.tie_eval(b - self.geometry.len(), x, grad, hess)
        } else {
            let (Some(m), Some(t)) = (&self.macro_map, &self.macro_term) else {
                return 0.0;
            };
            let g = self.dep_if(m.has_dep(), x);
            let q = m.gather(dofs, x, g.value);
            let state = MacroState {
                q,
                reference_box: self.map.reference_box(),
            };
            if grad.is_none() && hess.is_none() {
                return t.energy(&state);
            }
            let ev = t.eval(&state);
            let mut h = [0.0; 9];
            for j in 0..3 {
                for i in 0..3 {
                    h[i + 3 * j] = ev.hess[i][j];
                }
            }
            m.scatter(&ev.grad, &h, g, grad, hess);
            ev.energy
        }
    }
}
