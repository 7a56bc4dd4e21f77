//! A small plane frame: nodes joined by corotational beam elements, with supports, prescribed
//! displacements and dead nodal loads.
//!
//! This is the structural test bed of the beam element and the solver (issue 3): cantilevers,
//! columns, arches, rings. It is also a minimal example of how a mechanical model plugs into
//! `mikado-solve`: a [`Frame`] implements [`Problem`] (one block per element, six unknowns each)
//! and [`FrameLoads`] builds the [`LoadPath`](mikado_solve::LoadPath) (prescribed unknowns and
//! dead external forces, both proportional to the load parameter `t`).
//!
//! # Unknowns
//! Node `i` owns the unknowns `3i + 0` (`ux`), `3i + 1` (`uy`) and `3i + 2` (θ, radians,
//! counter-clockwise positive), see [`Frame::dof`]: displacements from the reference position and
//! the total rotation, as in `mikado-beam`. A dead load `(Fx, Fy, M)` on a node does the work
//! `Fx ux + Fy uy + M θ`.
//!
//! # Example: a cantilever under a small tip load
//! ```
//! use mikado_frame::{Frame, FrameLoads};
//! use mikado_core::{Dof, NodeId, Section};
//!
//! let section = Section::new(1e6, 1.0).unwrap();
//! let frame = Frame::straight([0.0, 0.0], 0.0, 1.0, 1, section).unwrap();
//! let tip = NodeId::new(1);
//! let loads = FrameLoads::new().clamp(NodeId::new(0)).load(tip, Dof::Uy, -1e-3);
//! let solution = frame.solve(&loads, 1).unwrap();
//! // PL³/(3EI), exact for the cubic element.
//! let v = solution.x[Frame::dof(tip, Dof::Uy)];
//! assert!((v + 1e-3 / 3.0).abs() < 1e-8);
//! ```

use mikado_beam::{
    energy_with, evaluate, linear_rotated, local_state_with, AxialStrain, BeamEnergy, BeamGeometry,
    BeamLocal, Need, Vector6,
};
use mikado_core::{Dof, ElementId, NodeId, Section};
use mikado_solve::{
    FaerLlt, LinearLoadPath, Newton, NewtonSettings, NoObserver, Problem, RunSummary, Schedule,
    Slot, SolveError, StepFailure, Stepper, System, MAX_SCHEDULE_STEPS,
};

/// Bad input to a [`Frame`] or [`FrameLoads`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// A coordinate or value is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// What.
        what: &'static str,
    },
    /// A node id does not exist.
    #[error("{node} does not exist: the frame has {n_nodes} nodes")]
    UnknownNode {
        /// The id.
        node: NodeId,
        /// Number of nodes.
        n_nodes: usize,
    },
    /// An element joins a node to itself or two coincident nodes.
    #[error("element from {a} to {b} has zero length; its nodes must be distinct points")]
    ZeroLength {
        /// First node.
        a: NodeId,
        /// Second node.
        b: NodeId,
    },
    /// A section stiffness is out of range.
    #[error("element section: {0}")]
    Section(#[from] mikado_core::SectionError),
    /// A parameter is out of range.
    #[error("{name} = {value:?} is not allowed: {allowed}")]
    OutOfRange {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The same unknown is supported (or prescribed) twice.
    #[error("{node} {dof:?} is prescribed twice")]
    PrescribedTwice {
        /// Node.
        node: NodeId,
        /// DOF.
        dof: Dof,
    },
    /// The solver rejected its input.
    #[error("solver setup: {0}")]
    Solve(#[from] SolveError),
}

/// `Ok` when `ok`, else [`FrameError::OutOfRange`] of `name = value`.
fn in_range(
    ok: bool,
    name: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<(), FrameError> {
    if ok {
        Ok(())
    } else {
        Err(FrameError::OutOfRange {
            name,
            value,
            allowed,
        })
    }
}

/// `value` must be finite and > 0.
fn positive(name: &'static str, value: f64) -> Result<(), FrameError> {
    in_range(
        value.is_finite() && value > 0.0,
        name,
        value,
        "finite and > 0",
    )
}

/// One beam element of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameElement {
    /// Start node.
    pub a: NodeId,
    /// End node.
    pub b: NodeId,
    /// Reference chord (length and angle), from the node positions.
    pub geometry: BeamGeometry,
    /// Section stiffnesses.
    pub section: Section,
}

/// Which matrix a [`Frame`] hands the solver as the block Hessian.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum FrameTangent {
    /// The consistent tangent of the corotational element (exact Hessian) \[default\].
    #[default]
    Consistent,
    /// The thesis's linear stiffness rotated to the current chord (eqs. 3.11–3.15,
    /// [`mikado_beam::linear_rotated`]); with `mikado_solve::Incremental` this is the thesis's
    /// incremental scheme (App. A). Energy and gradient stay the exact ones.
    ThesisLinear,
}

/// A plane frame of nodes and corotational beam elements; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    nodes: Vec<[f64; 2]>,
    elements: Vec<FrameElement>,
    dofs: Vec<[usize; 6]>,
    scales: Option<(f64, f64)>,
    /// The block Hessian handed to the solver.
    pub tangent: FrameTangent,
    /// The elements' axial strain measure \[`AxialStrain::ArcLength`, the default\].
    pub axial_strain: AxialStrain,
}

impl Default for Frame {
    fn default() -> Self {
        Self::new()
    }
}

impl Frame {
    /// An empty frame.
    pub fn new() -> Self {
        Self {
            nodes: Vec::new(),
            elements: Vec::new(),
            dofs: Vec::new(),
            scales: None,
            tangent: FrameTangent::Consistent,
            axial_strain: AxialStrain::default(),
        }
    }

    /// A straight beam of `length` from `start` along the angle `angle` (radians from e1), cut
    /// into `n_elements` equal elements: nodes `0..=n_elements` from the start to the end.
    pub fn straight(
        start: [f64; 2],
        angle: f64,
        length: f64,
        n_elements: usize,
        section: Section,
    ) -> Result<Self, FrameError> {
        positive("length", length)?;
        in_range(n_elements != 0, "n_elements", 0.0, ">= 1")?;
        if !angle.is_finite() {
            return Err(FrameError::NonFinite { what: "angle" });
        }
        let mut f = Frame::new();
        let (s, c) = angle.sin_cos();
        for i in 0..=n_elements {
            let r = length * i as f64 / n_elements as f64;
            f.add_node([start[0] + r * c, start[1] + r * s])?;
        }
        for i in 0..n_elements {
            f.add_element(NodeId::new(i), NodeId::new(i + 1), section)?;
        }
        Ok(f)
    }

    /// Adds a node at reference position `x`.
    pub fn add_node(&mut self, x: [f64; 2]) -> Result<NodeId, FrameError> {
        if !(x[0].is_finite() && x[1].is_finite()) {
            return Err(FrameError::NonFinite {
                what: "node position",
            });
        }
        self.nodes.push(x);
        Ok(NodeId::new(self.nodes.len() - 1))
    }

    /// Adds an element from node `a` to node `b`; its reference chord is the straight line
    /// between their positions.
    pub fn add_element(
        &mut self,
        a: NodeId,
        b: NodeId,
        section: Section,
    ) -> Result<ElementId, FrameError> {
        section.validate()?;
        let (pa, pb) = (self.position_of(a)?, self.position_of(b)?);
        let geometry = match BeamGeometry::from_points(pa, pb) {
            Ok(g) if a != b => g,
            _ => return Err(FrameError::ZeroLength { a, b }),
        };
        let (ia, ib) = (3 * a.index(), 3 * b.index());
        self.elements.push(FrameElement {
            a,
            b,
            geometry,
            section,
        });
        self.dofs.push([ia, ia + 1, ia + 2, ib, ib + 1, ib + 2]);
        Ok(ElementId::new(self.elements.len() - 1))
    }

    fn position_of(&self, n: NodeId) -> Result<[f64; 2], FrameError> {
        self.nodes
            .get(n.index())
            .copied()
            .ok_or(FrameError::UnknownNode {
                node: n,
                n_nodes: self.nodes.len(),
            })
    }

    /// Sets the force and length scales the solver's tolerances refer to (see
    /// [`Problem::force_scale`]). Default: with `Lc` the diagonal of the nodes' bounding box,
    /// `Lc` and `max EI / Lc²`.
    pub fn set_scales(&mut self, force: f64, length: f64) -> Result<(), FrameError> {
        for (name, value) in [("force scale", force), ("length scale", length)] {
            positive(name, value)?;
        }
        self.scales = Some((force, length));
        Ok(())
    }

    /// The global unknown of `dof` at `node`: `3 · node + {0, 1, 2}`.
    pub fn dof(node: NodeId, dof: Dof) -> usize {
        3 * node.index()
            + match dof {
                Dof::Ux => 0,
                Dof::Uy => 1,
                Dof::Rz => 2,
            }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// Reference position of a node (panics on an unknown id, like slice indexing).
    pub fn node(&self, n: NodeId) -> [f64; 2] {
        self.nodes[n.index()]
    }

    /// An element (panics on an unknown id, like slice indexing).
    pub fn element(&self, e: ElementId) -> &FrameElement {
        &self.elements[e.index()]
    }

    /// Current position `X + u` of a node in the state `x`.
    pub fn position(&self, x: &[f64], n: NodeId) -> [f64; 2] {
        let p = self.nodes[n.index()];
        let i = 3 * n.index();
        [p[0] + x[i], p[1] + x[i + 1]]
    }

    /// The six local DOFs of element `e` in the state `x`.
    pub fn element_dofs(&self, e: ElementId, x: &[f64]) -> Vector6 {
        let d = &self.dofs[e.index()];
        Vector6::from_fn(|i, _| x[d[i]])
    }

    /// Local quantities (axial force, end moments, …) of element `e` in the state `x`.
    pub fn element_local(&self, e: ElementId, x: &[f64]) -> BeamLocal {
        let el = &self.elements[e.index()];
        local_state_with(
            &el.geometry,
            &el.section,
            &self.element_dofs(e, x),
            self.axial_strain,
        )
    }

    /// Strain energy of the frame in the state `x`, split into stretching and bending.
    pub fn strain_energy(&self, x: &[f64]) -> BeamEnergy {
        let mut sum = BeamEnergy {
            stretch: 0.0,
            bend: 0.0,
        };
        for (k, el) in self.elements.iter().enumerate() {
            let en = energy_with(
                &el.geometry,
                &el.section,
                &self.element_dofs(ElementId::new(k), x),
                self.axial_strain,
            );
            sum.stretch += en.stretch;
            sum.bend += en.bend;
        }
        sum
    }

    /// A load stepper for `loads` along `schedule`, starting from the reference state, with
    /// sparse Cholesky (whose pivot failures detect indefinite tangents) and the given Newton
    /// settings.
    pub fn stepper(
        &self,
        loads: &FrameLoads,
        schedule: Schedule,
        newton: NewtonSettings,
    ) -> Result<Stepper, FrameError> {
        newton.validate()?;
        let path = loads.build(self)?;
        let system = System::new(self, Box::new(FaerLlt::new()))?;
        Ok(Stepper::new(
            system,
            Box::new(Newton::new(newton)),
            vec![0.0; self.n_dofs()],
            "load",
            Box::new(path),
            schedule,
        )?)
    }

    /// Applies `loads` in `steps` equal load steps (`t` from 0 to 1) with default Newton
    /// settings and returns the final state; a failed step is reported in
    /// [`FrameSolution::failure`] with the state kept at the last converged load.
    pub fn solve(&self, loads: &FrameLoads, steps: usize) -> Result<FrameSolution, FrameError> {
        let schedule = Schedule::linear(0.0, 1.0, steps)?;
        let mut stepper = self.stepper(loads, schedule, NewtonSettings::default())?;
        let summary = stepper.run(self, &mut NoObserver);
        Ok(FrameSolution {
            x: stepper.state().to_vec(),
            t: stepper.load_parameter(),
            failure: summary.failure.clone(),
            summary,
        })
    }
}

/// The result of [`Frame::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSolution {
    /// The last converged state (all unknowns; layout in the module docs).
    pub x: Vec<f64>,
    /// Its load parameter (1 when every step converged).
    pub t: f64,
    /// The failed step, if any.
    pub failure: Option<StepFailure>,
    /// Steps, Newton iterations and factorisations.
    pub summary: RunSummary,
}

impl Problem for Frame {
    fn n_dofs(&self) -> usize {
        3 * self.nodes.len()
    }

    fn n_blocks(&self) -> usize {
        self.elements.len()
    }

    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }

    fn eval_block(&self, b: usize, x: &[f64], grad: Slot<'_>, hess: Slot<'_>) -> f64 {
        let el = &self.elements[b];
        let u = self.element_dofs(ElementId::new(b), x);
        let need = Need::of(grad.is_some(), hess.is_some());
        let ev = evaluate(&el.geometry, &el.section, &u, self.axial_strain, need);
        if let (Some(g), Some(f)) = (grad, &ev.force) {
            g.copy_from_slice(f.as_slice());
        }
        if let (Some(h), Some(k)) = (hess, &ev.tangent) {
            match self.tangent {
                FrameTangent::Consistent => h.copy_from_slice(k.as_slice()),
                FrameTangent::ThesisLinear => {
                    h.copy_from_slice(linear_rotated(&el.geometry, &el.section, &u).as_slice())
                }
            }
        }
        ev.energy
    }

    fn force_scale(&self) -> f64 {
        match self.scales {
            Some((f, _)) => f,
            None => {
                let lc = self.characteristic_length();
                let ei = self
                    .elements
                    .iter()
                    .fold(0.0_f64, |m, e| m.max(e.section.ei));
                if ei > 0.0 {
                    ei / (lc * lc)
                } else {
                    1.0
                }
            }
        }
    }

    fn length_scale(&self) -> f64 {
        match self.scales {
            Some((_, l)) => l,
            None => self.characteristic_length(),
        }
    }
}

impl Frame {
    /// Diagonal of the bounding box of the nodes (1 for fewer than two distinct nodes).
    fn characteristic_length(&self) -> f64 {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &self.nodes {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let d = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        if d.is_finite() && d > 0.0 {
            d
        } else {
            1.0
        }
    }
}

/// Supports, prescribed displacements and dead nodal loads of a [`Frame`], all proportional to
/// the load parameter `t` (full value at `t = 1`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameLoads {
    prescribed: Vec<(NodeId, Dof, f64)>,
    loads: Vec<(NodeId, Dof, f64)>,
}

impl FrameLoads {
    /// No supports, no loads.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clamps a node: `ux = uy = θ = 0`.
    pub fn clamp(self, node: NodeId) -> Self {
        self.fix(node, Dof::Ux)
            .fix(node, Dof::Uy)
            .fix(node, Dof::Rz)
    }

    /// Pins a node: `ux = uy = 0`, θ free.
    pub fn pin(self, node: NodeId) -> Self {
        self.fix(node, Dof::Ux).fix(node, Dof::Uy)
    }

    /// Holds one DOF of a node at zero.
    pub fn fix(self, node: NodeId, dof: Dof) -> Self {
        self.prescribe(node, dof, 0.0)
    }

    /// Prescribes one DOF of a node to `t · value`.
    pub fn prescribe(mut self, node: NodeId, dof: Dof, value: f64) -> Self {
        self.prescribed.push((node, dof, value));
        self
    }

    /// A dead load `t · value` on one DOF of a node (a force along e1/e2 for `Ux`/`Uy`, a
    /// counter-clockwise moment for `Rz`). Several loads on one DOF add up.
    pub fn load(mut self, node: NodeId, dof: Dof, value: f64) -> Self {
        self.loads.push((node, dof, value));
        self
    }

    /// The load path for `frame`: checks the node ids, finiteness and that no DOF is
    /// prescribed twice.
    pub fn build(&self, frame: &Frame) -> Result<LinearLoadPath, FrameError> {
        let n = frame.n_dofs();
        let check = |node: NodeId, value: f64| {
            if node.index() >= frame.n_nodes() {
                return Err(FrameError::UnknownNode {
                    node,
                    n_nodes: frame.n_nodes(),
                });
            }
            if !value.is_finite() {
                return Err(FrameError::NonFinite {
                    what: "prescribed value or load",
                });
            }
            Ok(())
        };
        let mut seen = vec![false; n];
        let mut dofs = Vec::with_capacity(self.prescribed.len());
        let mut a1 = Vec::with_capacity(self.prescribed.len());
        for &(node, dof, value) in &self.prescribed {
            check(node, value)?;
            let i = Frame::dof(node, dof);
            if seen[i] {
                return Err(FrameError::PrescribedTwice { node, dof });
            }
            seen[i] = true;
            dofs.push(i);
            a1.push(value);
        }
        let mut f1 = vec![0.0; n];
        for &(node, dof, value) in &self.loads {
            check(node, value)?;
            f1[Frame::dof(node, dof)] += value;
        }
        let a0 = vec![0.0; dofs.len()];
        Ok(LinearLoadPath::new(n, dofs, a0, a1)?.with_force(vec![0.0; n], f1)?)
    }
}

/// The large-deflection cantilever of issue 3 (`mikado cantilever`): length `L = 1`, clamped at
/// the origin along e1, `EI = 1`, a dead downward tip load `P = α EI/L²` applied in `steps`
/// equal load steps, `elements` equal elements.
#[derive(Debug, Clone, PartialEq)]
pub struct Cantilever {
    /// Load parameter `α = PL²/EI` (finite, ≥ 0).
    pub alpha: f64,
    /// Number of elements (≥ 1).
    pub elements: usize,
    /// Number of equal load steps (≥ 1); the stepper cuts them further when Newton fails.
    pub steps: usize,
    /// Slenderness `EA L²/EI` (finite, > 0) \[1e6\]: the axial strain is at most `α/1e6`, so the
    /// tip is that of the inextensible elastica to about `α(1 + α)·1e-6`. (Stiffer is not more
    /// accurate: the round-off floor of the residual grows like `EA · ε_mach / l0`.)
    pub ea_over_ei: f64,
    /// The elements' axial strain measure \[`AxialStrain::ArcLength`\].
    pub axial_strain: AxialStrain,
    /// Newton settings \[residual 1e-8 EI/L², increment 1e-6 L\]: the residual tolerance sits a
    /// factor ≥ 10 above the round-off floor `EA ε_mach / l0` up to 64 elements; the increment
    /// tolerance only guards against stagnation (Newton's last increment is about the square
    /// root of the final error).
    pub newton: NewtonSettings,
}

/// The tip of a solved [`Cantilever`].
#[derive(Debug, Clone, PartialEq)]
pub struct CantileverSolution {
    /// Downward tip deflection `v/L` (positive downwards).
    pub tip_deflection: f64,
    /// Horizontal tip shortening `u/L` (positive when the tip moves toward the wall).
    pub tip_shortening: f64,
    /// Tip rotation, magnitude (radians).
    pub tip_rotation: f64,
    /// Newton iterations over all steps and sub-steps.
    pub newton_iterations: usize,
    /// Load parameter reached (1 on success).
    pub t: f64,
    /// The failed step, if any (the tip values are then those at `t`).
    pub failure: Option<StepFailure>,
}

impl Cantilever {
    /// Largest number of elements [`validate`](Self::validate) accepts (a memory guard: 3 × 10⁶
    /// unknowns, four orders of magnitude past the element's fourth-order convergence to
    /// round-off).
    pub const MAX_ELEMENTS: usize = 1_000_000;

    /// A cantilever with `α` and `elements`, 10 load steps and the defaults above.
    pub fn new(alpha: f64, elements: usize) -> Self {
        Self {
            alpha,
            elements,
            steps: 10,
            ea_over_ei: 1e6,
            axial_strain: AxialStrain::default(),
            newton: NewtonSettings {
                residual_tol: 1e-8,
                increment_tol: 1e-6,
                ..NewtonSettings::default()
            },
        }
    }

    /// Checks the ranges of all fields.
    pub fn validate(&self) -> Result<(), FrameError> {
        let alpha = self.alpha;
        in_range(
            alpha.is_finite() && alpha >= 0.0,
            "alpha",
            alpha,
            "finite and >= 0",
        )?;
        in_range(
            (1..=Self::MAX_ELEMENTS).contains(&self.elements),
            "elements",
            self.elements as f64,
            "an integer in 1..=1000000",
        )?;
        in_range(
            (1..=MAX_SCHEDULE_STEPS).contains(&self.steps),
            "steps",
            self.steps as f64,
            "an integer in 1..=10000000",
        )?;
        positive("ea_over_ei", self.ea_over_ei)?;
        self.newton.validate()?;
        Ok(())
    }

    /// Solves the load path; a step that finally fails is reported in the solution.
    pub fn solve(&self) -> Result<CantileverSolution, FrameError> {
        self.validate()?;
        let section = Section::new(self.ea_over_ei, 1.0)?;
        let mut frame = Frame::straight([0.0, 0.0], 0.0, 1.0, self.elements, section)?;
        frame.axial_strain = self.axial_strain;
        frame.set_scales(1.0, 1.0)?;
        let tip = NodeId::new(self.elements);
        let loads = FrameLoads::new()
            .clamp(NodeId::new(0))
            .load(tip, Dof::Uy, -self.alpha);
        let schedule = Schedule::linear(0.0, 1.0, self.steps)?;
        let mut stepper = frame.stepper(&loads, schedule, self.newton.clone())?;
        let summary = stepper.run(&frame, &mut NoObserver);
        let x = stepper.state();
        Ok(CantileverSolution {
            tip_deflection: -x[Frame::dof(tip, Dof::Uy)],
            tip_shortening: -x[Frame::dof(tip, Dof::Ux)],
            tip_rotation: x[Frame::dof(tip, Dof::Rz)].abs(),
            newton_iterations: summary.iterations,
            t: stepper.load_parameter(),
            failure: summary.failure,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mikado_beam::corotational;

    fn section() -> Section {
        Section::new(1e4, 1.0).unwrap()
    }

    #[test]
    fn cantilever_validates_its_input() {
        for (c, field) in [
            (Cantilever::new(-1.0, 4), "alpha"),
            (Cantilever::new(f64::NAN, 4), "alpha"),
            (Cantilever::new(1.0, 0), "elements"),
            (
                Cantilever {
                    steps: 0,
                    ..Cantilever::new(1.0, 4)
                },
                "steps",
            ),
            // The memory guards, checked before anything is allocated.
            (
                Cantilever::new(1.0, Cantilever::MAX_ELEMENTS + 1),
                "elements",
            ),
            (
                Cantilever {
                    steps: 1_000_000_000,
                    ..Cantilever::new(1.0, 4)
                },
                "steps",
            ),
        ] {
            let e = c.solve().unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
        }
        // Zero load: the straight beam.
        let s = Cantilever::new(0.0, 2).solve().unwrap();
        assert!(s.failure.is_none());
        assert_eq!(s.tip_deflection, 0.0);
    }

    #[test]
    fn bad_input_is_named() {
        let mut f = Frame::new();
        let a = f.add_node([0.0, 0.0]).unwrap();
        assert!(matches!(
            f.add_node([f64::NAN, 0.0]),
            Err(FrameError::NonFinite { .. })
        ));
        let b = f.add_node([0.0, 0.0]).unwrap();
        assert!(matches!(
            f.add_element(a, b, section()),
            Err(FrameError::ZeroLength { .. })
        ));
        assert!(matches!(
            f.add_element(a, NodeId::new(9), section()),
            Err(FrameError::UnknownNode { .. })
        ));
        let e = Frame::straight([0.0; 2], 0.0, 1.0, 0, section()).unwrap_err();
        assert!(e.to_string().contains("n_elements"));
        let frame = Frame::straight([0.0; 2], 0.0, 1.0, 2, section()).unwrap();
        let loads = FrameLoads::new().clamp(a).fix(a, Dof::Ux);
        assert!(matches!(
            loads.build(&frame),
            Err(FrameError::PrescribedTwice { dof: Dof::Ux, .. })
        ));
        let loads = FrameLoads::new().load(NodeId::new(3), Dof::Uy, 1.0);
        assert!(matches!(
            loads.build(&frame),
            Err(FrameError::UnknownNode { .. })
        ));
    }

    #[test]
    fn gradient_and_hessian_of_the_blocks_match_the_kernel() {
        let frame = Frame::straight([0.5, -0.2], 0.4, 2.0, 3, section()).unwrap();
        let x: Vec<f64> = (0..frame.n_dofs())
            .map(|i| 0.01 * (i as f64).sin())
            .collect();
        let mut g = [0.0; 6];
        let mut h = [0.0; 36];
        for b in 0..frame.n_blocks() {
            let e = frame.eval_block(b, &x, Some(&mut g), Some(&mut h));
            let el = frame.element(ElementId::new(b));
            let ev = corotational(
                &el.geometry,
                &el.section,
                &frame.element_dofs(ElementId::new(b), &x),
            );
            assert_eq!(e, ev.energy());
            assert_eq!(&g[..], ev.force.as_slice());
            assert_eq!(&h[..], ev.tangent.as_slice());
            assert_eq!(frame.eval_block(b, &x, None, None), ev.energy());
        }
    }

    /// Central differences with h = 1e-6 on elements of length 2/3 with EA = 1e4, EI = 1:
    /// truncation h²/6 · |E‴| ≲ 1e-12 · EA/l0² ≈ 2e-8, rounding ε |g|/h ≲ 1e-16 · 1e3/1e-6
    /// = 1e-7; accepted 1e-6 of the block's largest entry plus 1e-6. The thesis's rotated linear
    /// stiffness lacks the geometric part, so at this bent, stretched state the checker must
    /// reject it (the check is not vacuous).
    #[test]
    fn blocks_match_finite_differences_with_the_consistent_tangent_only() {
        let mut frame = Frame::straight([0.5, -0.2], 0.4, 2.0, 3, section()).unwrap();
        let x: Vec<f64> = (0..frame.n_dofs())
            .map(|i| 0.05 * (1.3 * i as f64).sin())
            .collect();
        mikado_testkit::check_blocks(&frame, &x, |_| 1e-6, 1e-6, 1e-6).unwrap();
        frame.tangent = FrameTangent::ThesisLinear;
        assert!(mikado_testkit::check_blocks(&frame, &x, |_| 1e-6, 1e-6, 1e-6).is_err());
    }

    #[test]
    fn rigid_rotation_of_a_frame_is_stress_free() {
        let frame = Frame::straight([0.0, 0.0], 0.3, 1.0, 4, section()).unwrap();
        let w = 2.5_f64;
        let (s, c) = w.sin_cos();
        let mut x = vec![0.0; frame.n_dofs()];
        for i in 0..frame.n_nodes() {
            let p = frame.node(NodeId::new(i));
            x[3 * i] = c * p[0] - s * p[1] - p[0];
            x[3 * i + 1] = s * p[0] + c * p[1] - p[1];
            x[3 * i + 2] = w;
        }
        // Round-off of the rotated positions (~1e-16) times EA/l0 = 4e4.
        assert!(frame.strain_energy(&x).total() < 1e-20);
    }
}
