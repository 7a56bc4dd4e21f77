//! DOF maps from a meshed network to equations — the unit cell (thesis §3.1) and the fully
//! periodic RVE with macroscopic DOFs `Q = [U1, U2, U12]` (ch. 4) — and the stresses and strains
//! read from a state (eq. 4.10, 4.13, 5.8).
//!
//! The pieces:
//! * [`DofMap`]: which node DOFs, rotations and macro DOFs are unknowns; fixed DOFs are left
//!   out of the numbering (exact elimination, no penalty springs).
//! * [`NetworkProblem`]: the network as a [`mikado_solve::Problem`], one block per beam element
//!   (and one for an optional [`MacroTerm`]), plus accessors for displacements, box size,
//!   energies, conjugate forces, stresses, the virial stress and strains.
//! * [`Loading`]: loading stages, each macro DOF prescribed or free per stage, turned into a
//!   `mikado_solve` load path.
//! * [`hooks`]: [`MacroTerm`] (an energy on `Q`, e.g. the liquid cell) and [`MacroConstraint`]
//!   (one macro DOF a function of another, e.g. exact incompressibility).
//!
//! # DOF layout (see [`dofmap`] for details)
//! `x = [Ux, Uy of each free node (NodeId order)] ++ [free rotations (RotationId order)] ++
//! [macro unknowns among U1, U2, U12, in that order]`. Displacements in length units,
//! rotations in radians counter-clockwise, `U1, U2, U12` in length units.
//!
//! * **Unit cell** (§3.1): periodic in e1 through the mesh's `shift[0]` elements; the box
//!   width is fixed (`U1` is never an unknown), so a shift adds nothing to a chord. Bottom
//!   plate nodes are clamped, `u(x, 0) = 0` (eq. 3.4); top plate nodes follow the plate,
//!   `u(x, ly) = [U12, 0, 0]` (eq. 3.5): their `Ux` all map to the single unknown `U12`, their
//!   `Uy` to `U2` (0 unless modelled), their rotations are fixed.
//! * **Periodic RVE** (§4.1): a node's images are displaced by the macro DOFs, eq. 4.1–4.2:
//!   for an element `a → b` with image shift `s = (s1, s2)` (the integer image of `b` seen
//!   from `a`), node `b`'s displacement seen by the element is
//!   `u_b + s1 (U1, 0) + s2 (U12, U2)`, and the box is `lx = lx0 + U1`, `ly = ly0 + U2`
//!   (eq. 4.3). The rigid translation is removed by pinning one node (its `Ux`, `Uy` are not
//!   unknowns); the pin loads no node, because an element's translational node forces sum to
//!   zero (its energy depends on translations only through `u_b − u_a`), so at equilibrium
//!   the reaction on the pinned node is minus the sum of the (zero) forces on all others.
//!
//! *Penalty-tie variant* ([`Periodicity::PenaltyTie`], for comparison with the thesis's own
//! code): instead of eliminating the image, each element end reached through a periodic image
//! gets a separate image node tied to the node by a stiff spring `k` (§3.1, eq. 4.6–4.9);
//! [`NetworkProblem::check_tie_drift`] applies the thesis's drift limit `L/10³`. Exact
//! elimination ([`Periodicity::Exact`]) is the default and has no stiff penalty at all.
//!
//! *Model only what a scene needs:* a macro DOF is an unknown only if it is listed in the
//! [`MacroSet`] (use [`Loading::macro_set`]: the DOFs some stage frees or prescribes to a
//! non-zero value); one held at zero throughout does not exist in the system.
//!
//! # Sign conventions and formulas
//! * Element forces are internal forces `∂E/∂u`; a node's "force" ([`NetworkProblem::node_forces`])
//!   is `∂E/∂u_n`, on a fixed DOF the reaction (the external force holding it).
//! * Conjugate forces (eq. 4.10b): `F = ∂E/∂Q` at fixed node DOFs,
//!   `F1 = Σ_e s1 f_bx`, `F2 = Σ_e s2 f_by`, `F12 = Σ_e s2 f_bx` (RVE; `f_b` the element's
//!   internal force at node `b`), for every macro DOF whether or not it is an unknown. At
//!   equilibrium this is the reaction on a prescribed macro DOF and zero on a free one. In the
//!   unit cell `F12 = Σ_top F1^(i)` and `F2 = Σ_top F2^(i)`, the plate forces of eq. 4.13.
//! * Stress (eq. 4.10): `σ1 = F1/ly`, `σ2 = F2/lx`, `τ = F12/lx`; dimensionless
//!   `σ̄ = σ L/EA` (eq. 4.12, [`NetworkProblem::stress_bar`], `L` given to the builder,
//!   default 1). Unit cell (eq. 4.13): `τ = (1/lx) Σ_top F1^(i)`, `σ2 = (1/lx) Σ_top F2^(i)`
//!   ([`NetworkProblem::top_plate_stress`]).
//! * Strains (eq. 5.8): `Γ = U12/ly`, `ε1 = ln(lx/lx0)`, `ε2 = ln(ly/ly0)`.
//!
//! # Virial stress and what σ1 means
//! The virial stress is `W = (1/A) Σ_e d_e ⊗ f_e` with `A = lx ly`, `d_e` the current chord
//! and `f_e` the element's translational internal force at node `b` (its force at `a` is
//! `−f_e`). Write `d_e = x_b − x_a + s1 a1 + s2 a2` with the current node positions `x` and
//! the box vectors `a1 = (lx, 0)`, `a2 = (U12, ly)`. Then
//! `Σ_e (x_b − x_a) ⊗ f_e = Σ_n x_n ⊗ (∂E/∂u_n)`, which vanishes at node equilibrium (the
//! pinned node included, see above), so
//!
//! ```text
//! W = (1/A) [ a1 ⊗ Σ s1 f_e + a2 ⊗ Σ s2 f_e ]
//! W_yy = ly F2 / A = F2/lx = σ2
//! W_yx = ly F12 / A = F12/lx = τ          (= W_xy by moment equilibrium)
//! W_xx = (lx F1 + U12 F12) / A = F1/ly + U12 F12/(lx ly) = σ1 + Γ τ
//! ```
//!
//! So the thesis's `σ1 = F1/ly` is the Cauchy `σ_xx` only when `U12 = 0`; under shear the
//! Cauchy normal stress along e1 is `σ1 + Γ τ`. [`NetworkProblem::stress`] reports the
//! thesis's `σ1`; [`NetworkProblem::virial_stress`] gives the Cauchy tensor.
//!
//! # Threads
//! [`NetworkProblem`] is `Send + Sync` (its hooks are `Send + Sync` trait objects) and holds no
//! global state; block evaluation is pure and allocation-free (fixed-size stack arrays), so the
//! solver may evaluate blocks in parallel and many problems may run on threads.
//!
//! # Example
//! ```
//! use mikado_core::{ElementId, NodeId, RotationId, FilamentId, MacroDof, Section};
//! use mikado_network::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
//! use mikado_rve::{MacroSet, NetworkProblem};
//!
//! // One horizontal filament wrapping around a 1 × 1 periodic box, in two elements.
//! let node = |x: f64| MeshNode { position: [x, 0.5], kind: NodeKind::Interior };
//! let element = |a: usize, b: usize, shift: [i32; 2]| MeshElement {
//!     nodes: [NodeId::new(a), NodeId::new(b)],
//!     rotations: [RotationId::new(a), RotationId::new(b)],
//!     filament: FilamentId::new(0),
//!     segment: None,
//!     length: 0.5,
//!     angle: 0.0,
//!     shift,
//! };
//! let mesh = Mesh {
//!     box_size: [1.0, 1.0],
//!     model: BoundaryModel::Periodic,
//!     crosslinks: CrosslinkKind::Rigid,
//!     nodes: vec![node(0.25), node(0.75)],
//!     elements: vec![element(0, 1, [0, 0]), element(1, 0, [1, 0])],
//!     n_rotations: 2,
//! };
//! let section = Section::new(1.0, 1e-4).unwrap();
//! let problem = NetworkProblem::new(&mesh, section, MacroSet { u1: true, u2: false, u12: false })
//!     .unwrap();
//! // Stretch the box by 1 %: the affine state stretches both elements by 1 %.
//! let x = problem.affine_state([0.01, 0.0, 0.0]).unwrap();
//! let f = problem.conjugate_forces(&x).unwrap();
//! // F1 = ∂E/∂U1 = N = EA ε (one filament crosses the vertical edge once).
//! assert!((f[MacroDof::U1.index()] - 0.01).abs() < 1e-12);
//! assert!((problem.stress(&x).unwrap().sigma1 - 0.01).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

pub mod dofmap;
pub mod error;
pub mod hooks;
pub mod loading;
mod local;
pub mod moduli;
pub mod problem;
mod retract;

pub use dofmap::{DofMap, MacroSlot, NodeSlot, Unknown};
pub use error::RveError;
pub use hooks::{MacroConstraint, MacroEval, MacroMapValue, MacroState, MacroTerm};
pub use loading::{Axis, BcSet, Lateral, Loading, MacroTarget, ShearBc, Stage};
/// The element's axial strain measure (from `mikado-beam`), a setting of the RVE problem.
pub use mikado_beam::AxialStrain;
pub use moduli::{linear_moduli, Moduli, ModuliError, ZERO_MODE_TOL};
pub use problem::{
    BlockKind, Energies, NetworkProblem, NetworkProblemBuilder, Periodicity, Report, Strains,
    Stress, TIE_DRIFT_LIMIT,
};

/// Which macroscopic DOFs are solver unknowns ("model only what a scene needs").
///
/// A macro DOF is an unknown only if some loading stage prescribes it to a non-zero value or
/// leaves it free ([`Loading::macro_set`]); a macro DOF held at zero throughout is not an
/// unknown at all.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MacroSet {
    /// `U1` (box extension along e1) is an unknown.
    pub u1: bool,
    /// `U2` (box extension along e2) is an unknown.
    pub u2: bool,
    /// `U12` (shear displacement of the top edge) is an unknown.
    pub u12: bool,
}
