//! Typed simulation options: boundary model, material, mesh, liquid and solver.
//!
//! Every option has a documented default and is validated in
//! `SimulationBuilder::build`. Units: lengths in units of the
//! filament length `L` where a network is generated with `L = 1` (the default), forces in units of
//! `EA`.

use serde::{Deserialize, Serialize};

pub use mikado_network::CrosslinkKind;
pub use mikado_rve::AxialStrain;

/// The boundary model (thesis ch. 3 and ch. 4).
///
/// Not `mikado_network::BoundaryModel` itself ([`Model::boundary_model`] converts): the scene
/// and command-line spelling is `rve` (with `periodic` as an alias) and the variant `Model::Rve`,
/// where the mesh contract names the same model `Periodic`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Unit cell (thesis §3.1): periodic in e1, bottom plate clamped (eq. 3.4), top plate driven
    /// by `U12` (eq. 3.5). It only shears: `U1 = U2 = 0` always.
    UnitCell,
    /// Fully periodic representative volume element with the macroscopic DOFs
    /// `Q = [U1, U2, U12]` (thesis §4.1, eq. 4.1–4.3). Named `rve`; `periodic` (the name
    /// `mikado generate` used) is accepted as an alias in scene files and on the command line.
    #[default]
    #[serde(alias = "periodic")]
    Rve,
}

impl Model {
    /// The name used in scene files and on the command line (`unit-cell`, `rve`).
    pub fn name(self) -> &'static str {
        match self {
            Model::UnitCell => "unit-cell",
            Model::Rve => "rve",
        }
    }

    /// The mesh contract's boundary model.
    pub fn boundary_model(self) -> mikado_network::BoundaryModel {
        match self {
            Model::UnitCell => mikado_network::BoundaryModel::UnitCell,
            Model::Rve => mikado_network::BoundaryModel::Periodic,
        }
    }
}

impl std::str::FromStr for Model {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "unit-cell" => Ok(Model::UnitCell),
            "rve" | "periodic" => Ok(Model::Rve),
            _ => Err(format!(
                "model `{s}` is not one of: unit-cell, rve (alias: periodic)"
            )),
        }
    }
}

/// Filament material: stretching stiffness `EA` and bending stiffness `EI`, independent of
/// each other (thesis §3.1). The default is `EA = 1`, `l_b = √(EI/EA) = 10⁻³ L`.
///
/// Not `mikado_core::Section` itself ([`Material::section`] converts): a `Material` is the
/// option as given, with a default and an infallible [`Material::from_bending_length`], checked
/// by `build` (which names the field), while a `Section` is validated when made
/// (`Section::from_bending_length` returns a `Result`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Stretching stiffness EA (force). Reports divide forces by it.
    pub ea: f64,
    /// Bending stiffness EI (force × length²).
    pub ei: f64,
}

impl Default for Material {
    fn default() -> Self {
        Material { ea: 1.0, ei: 1e-6 }
    }
}

impl Material {
    /// `EA = ea` and `EI = EA l_b |l_b|`: `EA l_b²` for the allowed `l_b > 0`, while a
    /// negative (or NaN) `l_b` gives a negative (NaN) `EI`, which validation rejects, instead of
    /// the `EI` of `|l_b|` (`bending_length(-1.0)` once gave `EI = 1`).
    pub fn from_bending_length(ea: f64, bending_length: f64) -> Self {
        Material {
            ea,
            ei: ea * bending_length * bending_length.abs(),
        }
    }

    /// The bending length `l_b = √(EI/EA)`.
    pub fn bending_length(&self) -> f64 {
        self.section().bending_length()
    }

    /// The section used by the beam elements.
    pub fn section(&self) -> mikado_core::Section {
        mikado_core::Section {
            ea: self.ea,
            ei: self.ei,
        }
    }
}

/// Default of [`MeshOptions::max_element_fraction`]: as many elements per segment as equal
/// elements no longer than `0.0275 L` take, graded with [`DEFAULT_MESH_GRADING`]: with it, the
/// fastest mesh within 1 % of a converged reference at l_b = 1e-3 at both ρ̄ = 13 and 38, on
/// every seed (`docs/performance.md`, issue 11; the table in [`MeshOptions`]). The thesis's
/// "10 elements per filament" (§3.2), `0.1`, is 6–13 % off the reference there.
pub const DEFAULT_MAX_ELEMENT_FRACTION: f64 = 0.0275;

/// Default of [`MeshOptions::grading`]: elements next to a crosslink about half the equal length
/// (see [`MeshOptions`] for the measurements).
pub const DEFAULT_MESH_GRADING: f64 = 0.5;

/// Default of [`MeshOptions::min_element_bending_lengths`]: subdivision never makes an element
/// shorter than one bending length `l_b`.
pub const DEFAULT_MIN_ELEMENT_BENDING_LENGTHS: f64 = 1.0;

/// Meshing of the inter-crosslink segments into beam elements.
///
/// Each segment (the part of a filament between two consecutive crosslinks) gets at least
/// `elements_per_segment` equal elements, and more if needed so that no element is longer than
/// `max_element_fraction · L` (with `L` the filament length) nor `max_element_length`, but
/// never elements shorter than `min_element_bending_lengths · l_b`, the floor. With
/// [`grading`](MeshOptions::grading) `a > 0` the segment keeps that count of elements, graded
/// toward its crosslinks: the limits then bound the equal length, and an element is between
/// about `1 − a` and `1 + a` times it.
///
/// **The floor: no elements shorter than `l_b`.** A segment shorter than twice the floor stays
/// one element whatever the other options ask, and a longer one is cut into fewer, longer
/// pieces rather than pieces shorter than the floor (the floor wins over the maximum lengths;
/// see `mikado_network::MeshOptions`). Such short elements buy no accuracy: a clamped–clamped
/// segment of length `l` buckles at the axial strain `4π² (l_b/l)²`, which is above 1 for
/// `l < 2π l_b`, so one cubic element (exact for an end-loaded straight beam) already describes a
/// segment of a few `l_b`; but they cost conditioning, the bending stiffness of an element
/// growing as `12 EI / h³` (at `l_b = 1e-2 L`, 4 elements on a `3e-6 L` segment put diagonal
/// entries of `≈ 5e17 EA/L` beside `EA/L`). The default floor is `1 · l_b`; `0` restores the
/// unfloored mesh.
///
/// **Why the default is `0.0275 L`, graded 0.5.** Measured against a reference of 16 equal
/// elements per segment at tolerance 1e-8 in 200 steps (`cargo run --release -p
/// mikado-workspace --example pareto`, `docs/performance.md`; the error is the largest relative
/// τ̄ or σ̄2 error over Γ = 0.05 … 0.5), mean and worst of 3 seeds, with the mean CPU seconds:
///
/// | mesh | ρ̄ 13: error mean / worst, CPU s | ρ̄ 38: error mean / worst, CPU s |
/// |---|---|---|
/// | equal, `0.025 L` (the default until 2026-12-18) | 0.73 % / 0.88 %, 2.64 | 0.58 % / 0.61 %, 22.7 |
/// | graded 0.5, `0.025 L` | 0.27 % / 0.41 %, 2.54 | 0.49 % / 0.53 %, 22.0 |
/// | graded 0.5, `0.0275 L` (default) | 0.40 % / 0.63 %, 2.34 | 0.58 % / 0.60 %, 21.9 |
/// | graded 0.5, `0.03 L` | 0.65 % / 1.06 %, 2.22 | 0.67 % / 0.70 %, 21.2 |
/// | graded 0.5, `0.05 L` | 2.31 % / 3.11 %, 1.48 | 1.68 % / 1.78 %, 14.1 |
/// | graded 0.5, `0.1 L` | 9.59 % / 11.89 %, 0.96 | 6.77 % / 7.76 %, 12.4 |
///
/// (l_b = 1e-3 L, box 4L, 50 steps, 98ea36f with the grading of a32f24a; CPU seconds on the
/// shared 2-core machine under load 1–3.) Graded 0.5 at `0.0275 L` is the fastest within 1 %
/// on every seed at both densities. Grading 0.8 at `0.025 L` gives 0.27 % / 0.47 % and
/// 0.53 % / 0.63 %: no better than 0.5. Equal elements measured earlier: `0.1 L` (the thesis's
/// 10 per filament, the default until 2026-12) 10.9 % at ρ̄ 13 and 6.1 % at ρ̄ 38, `0.05 L`
/// 3.4 % and 1.6 %, 8 equal elements per segment 0.84 % at ρ̄ 13. The largest errors of coarser
/// meshes sit where many segments buckle (Γ ≈ 0.2 at ρ̄ 13). At ρ̄ 38 the error is about 0.5 %
/// already at Γ = 0.05 for every fine mesh: within the reference's own uncertainty there (its
/// half-refined mesh differs from it by 0.75 % at ρ̄ 13).
///
/// **Why not one element per segment.** A single cubic element
/// cannot buckle between two clamped crosslinks, and at large strain its end rotations relative
/// to its chord leave the range where the element is accurate. On the built-in example (ρ̄ = 13,
/// box 4L, l_b = 1e-3 L, seed 1), τ̄ at Γ = 0.1 / 0.3 / 0.5 is
///
/// | mesh | unknowns | τ̄(0.1) | τ̄(0.3) | τ̄(0.5) |
/// |---|---|---|---|---|
/// | 1 element per segment | 2 684 | 7.96e-4 | 4.20e-2 | 0.1701 |
/// | `0.1 L` | 5 525 | 4.90e-4 | 3.51e-2 | 0.1505 |
/// | 2 per segment | 7 430 | 5.09e-4 | 3.52e-2 | 0.1500 |
/// | `0.05 L` | 10 118 | 4.82e-4 | 3.38e-2 | 0.1466 |
/// | 4 per segment | 16 898 | 4.86e-4 | 3.38e-2 | 0.1461 |
///
/// (default `AxialStrain::ArcLength` elements), so one element per segment overestimates the
/// stress by 64 % / 24 % / 16 % against the finest of these meshes. One element per segment
/// remains available (`max_element_fraction: None`) for speed studies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshOptions {
    /// Minimum number of elements per segment (≥ 1). Default 1.
    pub elements_per_segment: usize,
    /// Optional maximum element length (> 0, in network length units). Default none.
    pub max_element_length: Option<f64>,
    /// Optional maximum element length as a fraction of the filament length `L` (> 0).
    /// Default `Some(0.0275)` ([`DEFAULT_MAX_ELEMENT_FRACTION`]); `None` = no limit.
    #[serde(default = "default_fraction")]
    pub max_element_fraction: Option<f64>,
    /// Shortest element that subdivision may create, in bending lengths `l_b = √(EI/EA)`
    /// (finite, ≥ 0; 0: no floor). Default [`DEFAULT_MIN_ELEMENT_BENDING_LENGTHS`] = 1.
    #[serde(default = "default_min_bending_lengths")]
    pub min_element_bending_lengths: f64,
    /// The axial strain measure of the elements (`chord`, `bowing`, `arc-length`; see
    /// [`AxialStrain`]). Default [`AxialStrain::ArcLength`]. With `Chord`, one element per
    /// segment and no length limit (`elements_per_segment: 1`, `max_element_fraction: None`)
    /// the mesh is the discretisation of a corotational `elasticBeamColumn` code with one
    /// element per segment.
    #[serde(default)]
    pub axial_strain: AxialStrain,
    /// Grading of each segment's elements toward its ends (finite, in `[0, 1)`; 0: equal
    /// elements). Default [`DEFAULT_MESH_GRADING`]. With `a > 0` a segment keeps its number of
    /// elements, but those next to its crosslinks are about `1 − a` times the equal length and
    /// those in its middle `1 + a` times (node `k` of `n` at `g(k/n)` of the segment,
    /// `g(t) = t − a sin(2πt)/(2π)`; `mikado_network::MeshOptions::grading`, which also says how
    /// the floor lowers `a` on short segments). It resolves the bending boundary layer of width
    /// `√(EI/P)` that a tensioned filament has at each crosslink.
    #[serde(default = "default_grading")]
    pub grading: f64,
}

fn default_grading() -> f64 {
    DEFAULT_MESH_GRADING
}

fn default_min_bending_lengths() -> f64 {
    DEFAULT_MIN_ELEMENT_BENDING_LENGTHS
}

fn default_fraction() -> Option<f64> {
    Some(DEFAULT_MAX_ELEMENT_FRACTION)
}

impl MeshOptions {
    /// The effective maximum element length for filaments of length `filament_length`
    /// (network length units): the smaller of the two limits, or none.
    pub fn effective_max_length(&self, filament_length: f64) -> Option<f64> {
        let frac = self.max_element_fraction.map(|f| f * filament_length);
        match (self.max_element_length, frac) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The floor on element lengths for `material` (network length units):
    /// `min_element_bending_lengths · l_b`, or `None` without a floor.
    pub fn min_element_length(&self, material: &Material) -> Option<f64> {
        let h = self.min_element_bending_lengths * material.bending_length();
        (h > 0.0).then_some(h)
    }
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            elements_per_segment: 1,
            max_element_length: None,
            max_element_fraction: default_fraction(),
            min_element_bending_lengths: DEFAULT_MIN_ELEMENT_BENDING_LENGTHS,
            axial_strain: AxialStrain::ArcLength,
            grading: DEFAULT_MESH_GRADING,
        }
    }
}

/// The liquid cell of thesis ch. 5, acting on the macroscopic DOFs `U1`, `U2` only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Liquid {
    /// No liquid: the box is empty between the filaments (thesis ch. 4).
    #[default]
    None,
    /// The bulk-modulus volume term (eq. 5.1–5.5) with bulk modulus `bulk_modulus` (units of
    /// EA/L) and filament diameter `diameter` (units of L), which sets the network area fraction
    /// `f = N L D/(lx ly)` (eq. 5.3).
    Penalty {
        /// Bulk modulus k (> 0, units of EA/L).
        bulk_modulus: f64,
        /// Filament diameter D (≥ 0, units of L).
        diameter: f64,
    },
    /// Exact incompressibility `lx ly = lx0 ly0`, with no stiff penalty.
    Incompressible {
        /// Filament diameter D (≥ 0, units of L); only reported (area fraction).
        diameter: f64,
    },
}

impl Liquid {
    /// The name used in scene files and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Liquid::None => "none",
            Liquid::Penalty { .. } => "penalty",
            Liquid::Incompressible { .. } => "incompressible",
        }
    }

    /// The filament diameter `D` (units of L), 0 without a liquid.
    pub fn diameter(&self) -> f64 {
        match *self {
            Liquid::None => 0.0,
            Liquid::Penalty { diameter, .. } | Liquid::Incompressible { diameter } => diameter,
        }
    }

    /// The liquid crate's description of this liquid, which builds it
    /// ([`LiquidSpec::build`](mikado_liquid::LiquidSpec::build)): this serde enum of the scenes
    /// converts to it here, and only here.
    pub fn spec(&self) -> mikado_liquid::LiquidSpec {
        match *self {
            Liquid::None => mikado_liquid::LiquidSpec::none(),
            Liquid::Penalty {
                bulk_modulus,
                diameter,
            } => mikado_liquid::LiquidSpec::penalty(bulk_modulus, diameter),
            Liquid::Incompressible { diameter } => mikado_liquid::LiquidSpec {
                model: mikado_liquid::LiquidModel::Incompressible {
                    diameter: Some(diameter),
                },
            },
        }
    }
}

/// Which nonlinear solver equilibrates each load step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Newton–Raphson with line search (the default).
    #[default]
    Newton,
    /// The thesis's incremental linear scheme: one linear solve per step, no equilibrium
    /// iterations (thesis §3.2, App. A).
    Incremental,
    /// FIRE, the fast inertial relaxation engine (FIRE 2.0, masses from the factorised tangent;
    /// see `mikado_solve::Fire`), converged by itself to the same residual tolerance as Newton.
    Fire,
    /// FIRE until the residual is below 1e-6 EA, then a Newton polish to the tolerance; each
    /// step's polish iterations are reported ([`StepRecord::polish_iterations`](crate::StepRecord)).
    FireNewton,
}

impl SolverKind {
    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Newton => "newton",
            SolverKind::Incremental => "incremental",
            SolverKind::Fire => "fire",
            SolverKind::FireNewton => "fire-newton",
        }
    }

    /// Whether this solver iterates each step to equilibrium (Newton, FIRE), so that a step
    /// it completes is *converged*. The incremental scheme does not: its steps are taken, not
    /// converged, and the curve's `residual` column is its drift from equilibrium.
    pub fn checks_equilibrium(self) -> bool {
        !matches!(self, SolverKind::Incremental)
    }
}

impl std::str::FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "newton" => Ok(SolverKind::Newton),
            "incremental" => Ok(SolverKind::Incremental),
            "fire" => Ok(SolverKind::Fire),
            "fire-newton" => Ok(SolverKind::FireNewton),
            _ => Err(format!(
                "solver `{s}` is not one of: newton, incremental, fire, fire-newton"
            )),
        }
    }
}

/// How the free unknowns are predicted at the start of each (sub)step.
///
/// The same five choices as `mikado_solve::Predictor`, but not that type: the facade's default
/// is `Tangent` (fewest Newton iterations on the built-in example, below) where the stepper's
/// is `Auto`, and scenes spell the names kebab-case.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PredictorKind {
    /// First-order increment from the tangent at the last converged state (one extra
    /// factorisation per step). The default: on the built-in example it needs the fewest Newton
    /// iterations (8.0 per step against 9.9 for `auto` and 14.7 for `secant`).
    #[default]
    Tangent,
    /// Secant extrapolation from the last two converged states.
    Secant,
    /// Secant when two converged states are known, tangent otherwise.
    Auto,
    /// No prediction: free unknowns start from the last converged values.
    None,
    /// The tangent increment plus the curvature of the path over the last step (a Hermite
    /// extrapolation, `mikado_solve::Predictor::Hermite`), kept where it lowers the energy of
    /// the prediction. Fewer Newton iterations where the path is smooth between steps (stiff
    /// filaments, sparse networks), more where nearly every step buckles something (ρ̄ 13 at
    /// l_b = 1e-4); the figures are in `mikado_solve::Predictor::Hermite`'s docs.
    Hermite,
}

impl PredictorKind {
    /// Every choice, in the order of the docs.
    pub const ALL: [PredictorKind; 5] = [
        PredictorKind::Tangent,
        PredictorKind::Hermite,
        PredictorKind::Secant,
        PredictorKind::Auto,
        PredictorKind::None,
    ];

    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PredictorKind::Tangent => "tangent",
            PredictorKind::Hermite => "hermite",
            PredictorKind::Secant => "secant",
            PredictorKind::Auto => "auto",
            PredictorKind::None => "none",
        }
    }

    pub(crate) fn to_solve(self) -> mikado_solve::Predictor {
        match self {
            PredictorKind::Tangent => mikado_solve::Predictor::Tangent,
            PredictorKind::Secant => mikado_solve::Predictor::Secant,
            PredictorKind::Auto => mikado_solve::Predictor::Auto,
            PredictorKind::None => mikado_solve::Predictor::None,
            PredictorKind::Hermite => mikado_solve::Predictor::Hermite,
        }
    }
}

impl std::str::FromStr for PredictorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
                format!("predictor `{s}` is not one of: {}", names.join(", "))
            })
    }
}

/// The sparse factorisation of the tangent (faer's, analysed once per network).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinearSolverKind {
    /// Cholesky `LLᵀ` (`mikado_solve::FaerLlt`): needs a positive definite matrix, which Newton
    /// ensures by shifting the tangent; FIRE's tangent masses need it. Default of Newton and FIRE.
    Llt,
    /// `LDLᵀ` with pivot checks (`mikado_solve::FaerLdlt`): factorises indefinite tangents too.
    /// Default of the incremental scheme, whose one solve per step must go through the
    /// indefinite tangent of a network with buckled filaments.
    Ldlt,
}

impl LinearSolverKind {
    /// The name used in scene files (`llt`, `ldlt`).
    pub fn name(self) -> &'static str {
        match self {
            LinearSolverKind::Llt => "llt",
            LinearSolverKind::Ldlt => "ldlt",
        }
    }

    /// The default of a nonlinear solver: `Ldlt` for the incremental scheme, `Llt` otherwise.
    pub fn default_for(kind: SolverKind) -> Self {
        match kind {
            SolverKind::Incremental => LinearSolverKind::Ldlt,
            SolverKind::Newton | SolverKind::Fire | SolverKind::FireNewton => LinearSolverKind::Llt,
        }
    }
}

/// Newton's globalisation (from `mikado-solve`): line search (default) or trust region.
pub use mikado_solve::Globalisation;

/// Solver choice and tolerances.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// The nonlinear solver. Default Newton.
    pub kind: SolverKind,
    /// Residual tolerance (> 0, < 1). Newton: relative to the load level in Jacobi-scaled units
    /// (`mikado_solve::NewtonSettings::residual_tol`; the stresses are resolved to 1e-7 relative
    /// by the reaction test whatever this is). FIRE: its absolute test `‖r‖_∞ ≤ 1e-2 ·
    /// tolerance · EA` (1e-8 EA for the default); `fire-newton` ends with Newton's test.
    /// Default 1e-6.
    pub tolerance: f64,
    /// Maximum iterations per (sub)step (≥ 1). Default 200: most steps converge in a handful, but
    /// a step through a buckling event can need tens of line-searched Newton iterations (FIRE:
    /// multiplied by 2000).
    pub max_iterations: usize,
    /// How many times a failing step may be halved before the failure is reported. 0 turns step
    /// cutting off. Default 6.
    pub max_step_cuts: usize,
    /// How many times a solve that reaches `max_iterations` while its energy still falls is
    /// continued from its last iterate at the same load before the step is cut
    /// (`mikado_solve::StepperSettings::max_continuations`): past an instability at small l_b a
    /// loose cluster can slide for hundreds of iterations, and a cut would meet the same slide
    /// again from the start. 0 turns it off. Default 10.
    #[serde(default = "default_max_continuations")]
    pub max_continuations: usize,
    /// Predictor of each step. Default tangent.
    #[serde(default)]
    pub predictor: PredictorKind,
    /// Guard of the tangent predictor (`mikado_solve::StepperSettings::predictor_guard`): a
    /// prediction whose energy is above the plain one's (the last state with only the prescribed
    /// unknowns moved) is halved, then replaced by the tangent increment through a shifted
    /// tangent when one has a lower energy (`StepperSettings::predictor_guard_shifts`), then
    /// dropped. Default true.
    #[serde(default = "default_predictor_guard")]
    pub predictor_guard: bool,
    /// The linear solver; `None` (the default) takes [`LinearSolverKind::default_for`] the
    /// nonlinear solver. FIRE needs `Llt`.
    #[serde(default)]
    pub linear_solver: Option<LinearSolverKind>,
    /// Newton's globalisation (also the polish of `fire-newton`). Default line search.
    #[serde(default)]
    pub globalisation: Globalisation,
    /// Evaluates the element blocks on the rayon pool, and relaxes Newton's segment groups on two
    /// threads (both bit-identical to the serial run). Default false.
    #[serde(default)]
    pub parallel_assembly: bool,
    /// Newton retracts every trial point (`mikado_solve::NewtonSettings::retraction`): the
    /// rotations of a Newton step are applied as rotations of the element chords instead of
    /// straight-line moves that stretch stiff segments, so that slides after an instability take
    /// longer steps. Default false: with the relaxation of segment interiors at every trial
    /// point (below) it no longer pays. On the quick hard-case suite (`docs/hardcases.md`, both
    /// with relaxation) it raised the sum of the mean Newton iterations per step from 131.1 to
    /// 140.8 and the CPU time from 160 s to 264 s, most at l_b = 1e-4 (11.5–15.5 against
    /// 14.8–18.7 iterations per step, worst steps 28–65 against 72–95); at l_b = 1e-3 it saves
    /// about 5 % of the iterations and costs more time (built-in example in the Pareto report:
    /// 5.25 CPU s without, 6.15 s with). Without the relaxation it helps (built-in example at
    /// 0.1 L: 8.80 → 7.40 iterations per step).
    #[serde(default)]
    pub retraction: bool,
    /// Smallest reduction of one backtracking step of Newton's line search, in (0, 0.5]
    /// (`mikado_solve::NewtonSettings::backtrack_floor`). Default 0.4.
    #[serde(default = "default_backtrack_floor")]
    pub backtrack_floor: f64,
    /// Newton relaxes the nodes inside segments by local solves before each direction
    /// (`mikado_solve::NewtonSettings::relaxation`): a segment that buckles or snaps through
    /// between its crosslinks finds its new shape in one global iteration instead of the
    /// network following it over many. Default true: on the built-in example 6.90 → 5.34 Newton
    /// iterations per step at equal CPU time, and fewer on every quick hard case at l_b ≤ 1e-3
    /// but the free box (see `docs/hardcases.md`); the converged curve is the same to the
    /// tolerance.
    #[serde(default = "default_relaxation")]
    pub relaxation: bool,
    /// With `relaxation`: how many patches Newton relaxes before each direction and at each
    /// trial point (`mikado_solve::NewtonSettings::patches`), 0..=10 000; 0 turns them off. A
    /// patch is a crosslink node whose residual fails the test, with the elements around it and
    /// the whole segments among them, brought to equilibrium by a small local solve, worst
    /// first. Default 16: on the quick hard-case suite it lowered the sum of the mean Newton
    /// iterations per step from 121.95 to 93.70 (built-in example 4.74 → 3.98; see
    /// `docs/hardcases.md`).
    #[serde(default = "default_patches")]
    pub patches: usize,
    /// With `relaxation`: a segment failing the residual test is relaxed only when one of its
    /// unknowns would move by more than this fraction of its shortest element (or this many
    /// radians) in a step of its own, `|r_i|/|K_ii|` (`mikado_solve::NewtonSettings::
    /// relaxation_threshold`); finite and ≥ 0, 0 relaxes every failing segment. Default 1e-5:
    /// smaller corrections are in the linear range of the elements and the global Newton step
    /// removes them. Against 0, on the quick hard-case suite (each binary alone, one sitting)
    /// it cut the wall time by 6.4 % and the worst step from 49 to 41 iterations, for 2.7 %
    /// more Newton iterations (see `docs/hardcases.md`); the converged curve is the same to the
    /// tolerance.
    #[serde(default = "default_relaxation_threshold")]
    pub relaxation_threshold: f64,
    /// With `relaxation`: at each trial point of Newton's line search the segments are relaxed
    /// before the chord corrections as well as after them
    /// (`mikado_solve::NewtonSettings::relax_before_corrections`), so that the corrections
    /// carry the forces of a segment's new shape to the whole network within the iteration.
    /// Default true: on the quick hard-case suite 96.19 → 87.25 for the sum of the mean Newton
    /// iterations per step (every case lower, worst step 41 → 38; built-in example 3.96 → 3.46,
    /// its 8L box 6.82 → 6.36) for 3–4 % more wall time at 4L and 2–7 % less at 8L; the
    /// converged curve is the same to the tolerance.
    #[serde(default = "default_relax_before_corrections")]
    pub relax_before_corrections: bool,
    /// How much further below the tracked Levenberg shift Newton's first retry goes after a
    /// failed factorisation (`mikado_solve::NewtonSettings::shift_reach`); finite and ≥ 1.
    /// Default 10: on the full hard-case suite 5.7 % fewer Newton iterations than 1 (the search
    /// before this option), the worst step 146 → 118 (figures in that field's docs).
    #[serde(default = "default_shift_reach")]
    pub shift_reach: f64,
}

fn default_patches() -> usize {
    mikado_solve::NewtonSettings::default().patches
}

fn default_relaxation_threshold() -> f64 {
    mikado_solve::NewtonSettings::default().relaxation_threshold
}

fn default_relaxation() -> bool {
    RELAX_DEFAULT
}

fn default_shift_reach() -> f64 {
    mikado_solve::NewtonSettings::default().shift_reach
}

fn default_relax_before_corrections() -> bool {
    mikado_solve::NewtonSettings::default().relax_before_corrections
}

/// Default of [`SolverOptions::relaxation`].
const RELAX_DEFAULT: bool = true;

fn default_backtrack_floor() -> f64 {
    mikado_solve::NewtonSettings::default().backtrack_floor
}

fn default_predictor_guard() -> bool {
    mikado_solve::StepperSettings::default().predictor_guard
}

fn default_max_continuations() -> usize {
    mikado_solve::StepperSettings::default().max_continuations
}

impl SolverOptions {
    /// The linear solver in effect: [`linear_solver`](Self::linear_solver), or the default of
    /// [`kind`](Self::kind).
    pub fn effective_linear_solver(&self) -> LinearSolverKind {
        self.linear_solver
            .unwrap_or(LinearSolverKind::default_for(self.kind))
    }
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            kind: SolverKind::Newton,
            tolerance: 1e-6,
            max_iterations: 200,
            max_step_cuts: 6,
            max_continuations: default_max_continuations(),
            predictor: PredictorKind::Tangent,
            predictor_guard: default_predictor_guard(),
            linear_solver: None,
            globalisation: Globalisation::LineSearch,
            parallel_assembly: false,
            retraction: false,
            backtrack_floor: default_backtrack_floor(),
            relaxation: default_relaxation(),
            patches: default_patches(),
            relaxation_threshold: default_relaxation_threshold(),
            relax_before_corrections: default_relax_before_corrections(),
            shift_reach: default_shift_reach(),
        }
    }
}
