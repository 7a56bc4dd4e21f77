//! [`Newton`]: Newton–Raphson with a line search or trust region, chord corrections and the
//! convergence test described in the parent module.

use super::*;
use crate::error::{LinearError, SolveError};
use crate::Hold;

/// Settings of [`Newton`]. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NewtonSettings {
    /// Iteration limit \[50\].
    pub max_iterations: usize,
    /// Residual tolerance relative to the load level, in Jacobi-scaled units \[1e-6\]: a free
    /// unknown passes when `|r_i| ≤ residual_tol · G · √K_ii` with `G` the
    /// [`System::load_level`] (see the [`nonlinear`](crate::nonlinear) docs). Relaxing any one
    /// unknown alone then releases less than `1e-12` of the load's energy scale; the stresses are
    /// guarded separately by `reaction_tol`. 1e-8 is within reach of Newton on most states, but a
    /// near-critical soft mode can stall the line search just above it (a step of the built-in
    /// example then took 65 iterations instead of 8, for a τ̄ change of 2e-7).
    pub residual_tol: f64,
    /// Increment tolerance relative to `Problem::length_scale` \[1e-6\]: the correction still
    /// missing, `‖K⁻¹ r‖_∞`, must be below `increment_tol · L`.
    pub increment_tol: f64,
    /// Reaction tolerance \[1e-7\]: the first-order change `|K_pf d_f|` that the missing
    /// correction `d` would still make to each reaction `g_p` (the generalised force on a
    /// prescribed unknown — a stress of a network) must be below
    /// `reaction_tol · max(|g_p|, reaction_floor · max_q |g_q|)`.
    #[serde(default = "default_reaction_tol")]
    pub reaction_tol: f64,
    /// Relative floor of the reaction test \[1e-3\]: reactions smaller than this fraction of the
    /// largest one are resolved relative to the largest (a plate node that carries almost
    /// nothing, a normal stress that is second order in a small shear).
    #[serde(default = "default_reaction_floor")]
    pub reaction_floor: f64,
    /// Absolute floor of the residual and reaction tests, relative to `Problem::force_scale`
    /// \[1e-15\]: far below any generalised force of a loaded state; it only lets a step at
    /// (numerically) zero load pass.
    #[serde(default = "default_absolute_tol")]
    pub absolute_tol: f64,
    /// Energy-based backtracking line search \[true\]; off = always full steps.
    pub line_search: bool,
    /// Armijo constant `c₁` in `Π(x+αd) ≤ Π(x) + c₁ α ∇Π·d` \[1e-4\].
    pub armijo: f64,
    /// Maximum number of step-length reductions \[30\].
    pub max_backtracks: usize,
    /// First Levenberg shift tried when the tangent is indefinite \[1e-6\], in units of the
    /// Jacobi-scaled diagonal (i.e. relative to each unknown's own stiffness).
    pub shift_initial: f64,
    /// Growth factor of the shift after each failed factorisation \[10\].
    pub shift_growth: f64,
    /// When a pure Newton factorisation fails, how far below the last accepted shift the search
    /// goes on \[3\]; on failure it retries the last accepted shift, then grows by
    /// `shift_growth` (with no shift accepted yet it starts at `shift_initial`). With a
    /// Levenberg shift `μ` above the most negative curvature `λ < 0` of the scaled tangent, the
    /// component of the iterate along that mode grows by `μ/(μ + λ)` per iteration: with `μ`
    /// fixed at `shift_initial` = 1e-6 and `λ ≈ −1e-9` (a segment buckling at l_b = 1e-4) that
    /// is 1.001, and Newton crawled away from the saddle for about 900 iterations (issue 10,
    /// `sweep/rho13/lb1e-4/seed1/rve`, step 9). Tracking keeps `μ` within `shift_decay` of
    /// `−λ`, mostly at two factorisations per iteration (the failed pure one and the tracked
    /// one). The value hardly matters beyond that: 2, 3 and 10 gave sums of the mean iterations
    /// per step of 131.1, 131.1 and 130.1 over the quick hard-case suite (facade defaults);
    /// 3 bounds the overshoot `μ/(−λ)` more tightly than 10.
    #[serde(default = "default_shift_decay")]
    pub shift_decay: f64,
    /// Smallest shift the tracked search tries \[1e-12\], in units of the Jacobi-scaled
    /// diagonal: far above the round-off of the scaled tangent (ε·cond), so that a shift this
    /// small still changes the factorisation.
    #[serde(default = "default_shift_min")]
    pub shift_min: f64,
    /// How much further below the tracked shift the first retry after a failed pure Newton
    /// factorisation goes \[10\]: with `R > 1` it tries `last/(shift_decay · R)` first, then
    /// `last/shift_decay`, then `last`, then growth (one more factorisation when the first retry
    /// fails); 1 tries `last/shift_decay` first, the search before this setting. A step that
    /// starts far inside an indefinite region needs a large shift once (μ = 13 in units of the
    /// diagonal at a prediction of `sweep/rho13/lb1e-4/seed1/unit-cell`, step 9);
    /// `shift_decay` alone then lowers it by 3
    /// per iteration, so that the step crawls for a dozen damped iterations after the negative
    /// curvature has gone. Finite and ≥ 1. On the full hard-case suite (`docs/hardcases.md`,
    /// 125 converged cases), 1 → 10: the sum of the mean iterations per step 575.2 → 542.5, the
    /// worst step 146 → 118, cases with a step over 50 9 → 8; at l_b = 1e-4 ρ̄ 13 8.68 → 8.10,
    /// ρ̄ 20 8.43 → 7.50, ρ̄ 38 9.91 → 7.33; the 8L box 6.42 → 6.04 and 16L 9.96 → 9.44; no group
    /// higher but the built-in example's seed, 3.46 → 3.48.
    #[serde(default = "default_shift_reach")]
    pub shift_reach: f64,
    /// Largest shift before giving up with `SingularTangent` \[1e8\].
    pub shift_max: f64,
    /// `Diverged` when `‖r‖_∞ > divergence_factor · F` \[1e14\].
    pub divergence_factor: f64,
    /// How a Newton step is made safe far from the solution \[`LineSearch`\]; see
    /// [`Globalisation`].
    #[serde(default)]
    pub globalisation: Globalisation,
    /// Chord estimate of the next increment \[true\]: when the residual test already passes
    /// but the contraction estimate of the increment does not, the next increment is estimated
    /// as `‖K_{k−1}⁻¹ r_k‖_∞` with the previous (unshifted) factorisation — one back-substitution
    /// instead of another assembly and factorisation. This is the next Newton increment to
    /// first order in `‖Δx_{k−1}‖`. It is used only when the factorisation is of a state that
    /// passed the residual test itself (the previous iterate, or the last converged state for
    /// the tangent predictor's): a factorisation of a state far from equilibrium can misjudge
    /// the missing correction. With the thesis's penalty liquid (k = 2.15e9 EA/L) the tangent at
    /// the predicted state differs from the next iterate's by the penalty's geometric term
    /// `k (A − A₀) ∂²A`, and the estimate from it accepted a state whose τ was 1.5e-5 off
    /// (`mikado-liquid`'s `thesis_bulk_modulus_converges_through_the_solver`, found with two
    /// corrections per trial point).
    #[serde(default = "default_true")]
    pub chord_check: bool,
    /// Second-order (chord) corrections per trial point \[2\]; 0 = off. Every trial point
    /// `x + αd` of the line search (or `x + d` of the trust region) is followed by up to this
    /// many chord steps `c = −(K+μ)⁻¹ r` with the same factorisation, each kept only when it
    /// lowers `Π` (the search then judges the corrected point). One correction makes an
    /// iteration a third-order (Traub) step near the solution and removes most of the axial
    /// force that a linearised rotation of a stiff segment creates (`≈ EA Δψ²/2`). Each costs
    /// one gradient assembly and one back-substitution. On the ρ̄ = 13 shear curve
    /// (50 steps, before the segment relaxation): 0 → 8.00 iterations/step, 1 → 6.62,
    /// 3 → 5.90, 8 → 5.44, with roughly equal CPU time for 0 and 1 and more for 8. With the
    /// relaxation and the tracked shift (the built-in example of `mikado run`): 1 → 5.30,
    /// 2 → 4.74 at the same CPU time; the quick hard-case suite's sum of mean iterations per
    /// step 0 → 139.6, 1 → 131.1, 2 → 121.9.
    #[serde(default = "default_corrections")]
    pub corrections: usize,
    /// With [`relaxation`](Self::relaxation) and [`corrections`](Self::corrections) > 0: at a
    /// trial point of the line search, relax the failing segment groups and patches *before*
    /// the corrections as well as after them \[true\]. A segment that the linearised step sent
    /// past a fold finds its new shape first; the chord corrections then carry the forces that
    /// shape puts on its crosslinks to the whole network (one back-substitution each, a linear
    /// response of the network), and the relaxation after them re-balances the segments to the
    /// corrected crosslinks. With `false` the corrections come first and see the unrelaxed
    /// segments, so the network's response to an event waits for the next global iteration.
    /// Each trial point costs one more relaxation and, when it moved something, one more
    /// gradient assembly. On the quick hard-case suite the sum of the mean iterations per step
    /// fell from 96.19 to 87.25 (every one of the 20 cases lower; worst step 41 → 38;
    /// l_b = 1e-4: 9.0–10.6 → 7.7–9.6 per step), for 3–4 % more wall time in two alternating
    /// runs at 4L (134 → 138 s, 120 → 125 s on a shared machine). The built-in example went
    /// from 3.96 to 3.46 iterations per step and its 8L box from 6.82 to 6.36, where an
    /// iteration's factorisation outweighs the extra passes more: 34.1 → 31.7 s and
    /// 31.6 → 31.0 s in two alternating pairs. Relaxing only before the corrections (none
    /// after) cost no more than `false` but saved only 3 % of the iterations and raised the
    /// worst step to 48 (see `docs/growth.md`).
    #[serde(default = "default_true")]
    pub relax_before_corrections: bool,
    /// Round-off allowance of the residual test \[100\]: an unknown also passes when
    /// `|r_i| ≤ roundoff_factor · ε · s_i · |K_ii|`, with `s_i` its round-off scale
    /// ([`crate::Problem::roundoff_scales`]: the length of the shortest element it belongs to, or
    /// 1 rad), i.e. when relaxing it would move it by less than `roundoff_factor` units of
    /// round-off of its own element; 0 = off. It matters only for very stiff unknowns (a
    /// crosslink on a segment of 1e-6 L), whose force cannot be resolved better in `f64`; the
    /// reaction test still guards the stresses there.
    #[serde(default = "default_roundoff_factor")]
    pub roundoff_factor: f64,
    /// Retract every trial point \[true\]: `x₀ + αd` (line search) or `x₀ + d` (trust region)
    /// is handed to [`Problem::retract`](crate::Problem::retract) before it is judged, e.g. to
    /// apply the rotations of `d` as rotations (for beams, `mikado-rve`'s chord fit). A problem
    /// without a retraction is unaffected. On the ρ̄ = 13 shear curve (50 steps, l_b = 1e-3):
    /// 8.80 → 7.40 iterations/step.
    #[serde(default = "default_true")]
    pub retraction: bool,
    /// Smallest reduction of a backtracking step, in (0, 0.5] \[0.4\]: a rejected step length
    /// `α` is replaced by the minimiser of the quadratic interpolation of `Π` along `d`, kept in
    /// `[backtrack_floor·α, 0.5·α]`. Past an instability the energy along `d` grows like `α⁴`
    /// (stiff segments stretched by a straight-line rotation), so the interpolation from a
    /// failed full step suggests far too short a step. Measured on the quick hard-case suite
    /// (20 cases at ρ̄ 13, with the retraction): 0.4 instead of the former 0.1 lowers the mean
    /// iterations per step in 18 cases (built-in 7.42 → 6.90, l_b = 1e-3 unit cell 9.42 → 8.32),
    /// leaves one unchanged and one within 0.2 %. Re-checked with the facade's later defaults
    /// (relaxation at trial points, no retraction): 0.1, 0.25 and 0.4 give sums of the mean
    /// iterations per step of 137.5, 131.7 and 131.1 over that suite. 0.5 (plain halving) on
    /// the full suite, at the graded default mesh: the sum over the 125 converged cases
    /// 575.2 → 565.4, the worst step 146 → 118, 8 cases with a step over 50 instead of 9, and
    /// l_b = 1e-4 8.36 → 8.11 per step; but the built-in example 3.46 → 3.50 and its 8L box
    /// 6.42 → 6.46, so 0.4 stays (`hardcases --backtrack-floor 0.5`).
    #[serde(default = "default_backtrack_floor")]
    pub backtrack_floor: f64,
    /// Relax local unknowns \[false\]: before each direction, every group of the problem's local
    /// unknowns ([`Problem::local_unknowns`](crate::Problem::local_unknowns); for beams the
    /// nodes inside segments) whose residual fails the residual test is brought to
    /// equilibrium by its own small dense Newton solve, with all other unknowns held, and the
    /// state is assembled again (no extra factorisation). A segment that snaps through then
    /// does so in one iteration of the global solve. The same relaxation runs at every trial
    /// point of the line search (after its second-order correction, from the gradient of that
    /// pass), so that the search judges the energy with the interiors eliminated: a segment
    /// that the linearised step sent past a fold no longer cuts the step of the whole network.
    /// The relaxation starts at the predicted state. On the quick hard-case suite the trial
    /// points lowered the sum of the mean iterations per step from 178.0 to 152.7 (built-in
    /// example 5.98 → 5.32, l_b = 1e-4: 19.8–24.0 → 15.6–21.3), starting at the predicted state
    /// instead of the second iterate to 140.8 (built-in 5.02, l_b = 1e-4: 14.8–18.7).
    #[serde(default)]
    pub relaxation: bool,
    /// Global iterations per load step in which the relaxation runs \[200\] (continuations of
    /// the step included); the rest of the step iterates without it. A guard: with a fixed
    /// Levenberg shift the relaxation once held a network near a saddle, where every iteration
    /// lowered `Π` by almost nothing (the free box of the hard-case suite, ρ̄ 13, seed 1,
    /// step 35: over 15 000 iterations), and the budget was 30. The shift now tracks the
    /// negative curvature ([`shift_decay`](Self::shift_decay)); that step converges without a
    /// budget, and 30 instead of 200 costs iterations at l_b = 1e-4 (seed 1, RVE: 18.1 against
    /// 16.1 per step). No step of the quick suite reaches 200.
    #[serde(default = "default_relaxation_iterations")]
    pub relaxation_iterations: usize,
    /// With [`relaxation`](Self::relaxation): how many patches are relaxed after the groups,
    /// before each direction and at each trial point of the line search \[16\]; 0 turns them
    /// off. A patch is a free unknown outside every group that fails the residual test (a
    /// crosslink of a beam network), the unknowns of the blocks around it and the whole groups
    /// among them, brought to equilibrium by the same
    /// dense local Newton (see the private module `relax` of `mikado_solve::nonlinear`),
    /// worst seed first, patches sharing no block. A crosslink whose segments buckle then moves
    /// with them in one local solve instead of over many global iterations.
    #[serde(default = "default_patches")]
    pub patches: usize,
    /// With [`relaxation`](Self::relaxation): which failing groups are relaxed \[1e-5\]. A group
    /// is relaxed only when one of its unknowns fails the residual test by a diagonal
    /// correction `|r_i| / |K_ii|` above `relaxation_threshold · s_i`, with `s_i` its round-off
    /// scale ([`crate::Problem::roundoff_scales`]: for beams the length of the shortest element
    /// it belongs to, or 1 rad); it is then relaxed to the full residual test. 0 relaxes every
    /// failing group. An unknown that a step of its own would move by a few 1e-5 of its element
    /// is in the linear range of its elements, and the global Newton step, which couples it to
    /// everything, removes that residual at its quadratic rate; the local solve pays where the
    /// correction is large (a segment past a fold), not in polishing every segment of the
    /// network at every trial point. Against 0, 1e-5 cut the local evaluations of the built-in
    /// example from 504 000 to 194 000 and its time by 10 % (alternating runs); on the quick
    /// hard-case suite (20 cases, each binary alone in one sitting) the wall time fell by 6.4 %
    /// and the worst step from 49 to 41 iterations, for 2.7 % more global iterations (sum of
    /// the mean iterations per step 93.70 → 96.19; see `docs/hardcases.md`).
    #[serde(default = "default_relaxation_threshold")]
    pub relaxation_threshold: f64,
    /// Reuse the blocks whose unknowns did not change within one solve \[true\]
    /// ([`Assembler::set_reuse`](crate::Assembler::set_reuse)): after a local relaxation, the
    /// assembly of the state evaluates only the blocks of the relaxed groups and patches. The
    /// results are bit-identical either way
    /// ([`Problem::eval_block`](crate::Problem::eval_block) is pure); switched on at the start
    /// of [`solve`](crate::NonlinearSolver::solve) and off at its end, so it never reaches
    /// across a change of the problem between solves.
    #[serde(default = "default_true")]
    pub reuse_blocks: bool,
}

fn default_relaxation_threshold() -> f64 {
    1e-5
}

fn default_patches() -> usize {
    16
}

fn default_relaxation_iterations() -> usize {
    200
}

fn default_shift_decay() -> f64 {
    3.0
}

fn default_shift_reach() -> f64 {
    10.0
}

fn default_shift_min() -> f64 {
    1e-12
}

fn default_backtrack_floor() -> f64 {
    0.4
}

fn default_roundoff_factor() -> f64 {
    100.0
}

fn default_reaction_tol() -> f64 {
    1e-7
}

fn default_reaction_floor() -> f64 {
    1e-3
}

fn default_absolute_tol() -> f64 {
    1e-15
}

fn default_true() -> bool {
    true
}

fn default_corrections() -> usize {
    2
}

/// Globalisation of [`Newton`]: what is done when the full Newton step is not acceptable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Globalisation {
    /// Backtracking line search on `Π` along the (possibly shifted) Newton direction, with
    /// the Armijo condition; the Levenberg shift only grows while the factorisation fails
    /// \[default: on the ρ̄ = 13 shear curve it needs fewer iterations than the trust region\].
    #[default]
    LineSearch,
    /// Levenberg–Marquardt trust region: the shift `μ` (in units of the Jacobi-scaled
    /// diagonal) is the trust-region parameter, chosen from the ratio
    /// `ρ = ΔΠ_actual / ΔΠ_model` of the actual energy change to the one predicted by the
    /// quadratic model `m(d) = r·d + ½ dᵀK d`. A step is accepted when `ρ > armijo`; `μ` is
    /// divided by `shift_growth` when `ρ > 0.75` (set to 0 below `shift_initial`, which
    /// restores pure Newton steps and quadratic convergence), multiplied by it when
    /// `ρ < 0.25`, and a rejected step is retried from the same point with a larger `μ` (one
    /// more factorisation, no assembly), at most `max_backtracks` times per iteration.
    TrustRegion,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            residual_tol: 1e-6,
            increment_tol: 1e-6,
            reaction_tol: default_reaction_tol(),
            reaction_floor: default_reaction_floor(),
            absolute_tol: default_absolute_tol(),
            line_search: true,
            armijo: 1e-4,
            max_backtracks: 30,
            shift_initial: 1e-6,
            shift_growth: 10.0,
            shift_decay: default_shift_decay(),
            shift_min: default_shift_min(),
            shift_reach: default_shift_reach(),
            shift_max: 1e8,
            divergence_factor: 1e14,
            globalisation: Globalisation::LineSearch,
            chord_check: true,
            corrections: default_corrections(),
            relax_before_corrections: true,
            roundoff_factor: default_roundoff_factor(),
            retraction: true,
            backtrack_floor: default_backtrack_floor(),
            relaxation: false,
            relaxation_iterations: default_relaxation_iterations(),
            patches: default_patches(),
            relaxation_threshold: default_relaxation_threshold(),
            reuse_blocks: true,
        }
    }
}

impl NewtonSettings {
    /// Checks the ranges of all fields.
    pub fn validate(&self) -> Result<(), SolveError> {
        use crate::error::check_setting;
        let pos = |name, v: f64| check_setting(v.is_finite() && v > 0.0, name, v, "finite and > 0");
        pos("residual_tol", self.residual_tol)?;
        pos("increment_tol", self.increment_tol)?;
        pos("reaction_tol", self.reaction_tol)?;
        pos("absolute_tol", self.absolute_tol)?;
        let f = self.reaction_floor;
        check_setting(
            f.is_finite() && (0.0..=1.0).contains(&f),
            "reaction_floor",
            f,
            "in [0, 1]",
        )?;
        pos("shift_initial", self.shift_initial)?;
        pos("shift_min", self.shift_min)?;
        pos("shift_max", self.shift_max)?;
        pos("divergence_factor", self.divergence_factor)?;
        let nonneg =
            |name, v: f64| check_setting(v.is_finite() && v >= 0.0, name, v, "finite and >= 0");
        nonneg("roundoff_factor", self.roundoff_factor)?;
        nonneg("relaxation_threshold", self.relaxation_threshold)?;
        let a = self.armijo;
        check_setting(a > 0.0 && a < 0.5, "armijo", a, "in (0, 0.5)")?;
        let r = self.shift_reach;
        check_setting(
            r.is_finite() && r >= 1.0,
            "shift_reach",
            r,
            "finite and >= 1",
        )?;
        for (name, v) in [
            ("shift_decay", self.shift_decay),
            ("shift_growth", self.shift_growth),
        ] {
            check_setting(v > 1.0 && v.is_finite(), name, v, "finite and > 1")?;
        }
        let b = self.backtrack_floor;
        check_setting(b > 0.0 && b <= 0.5, "backtrack_floor", b, "in (0, 0.5]")?;
        check_setting(
            self.max_iterations > 0,
            "max_iterations",
            self.max_iterations as f64,
            ">= 1",
        )?;
        Ok(())
    }
}

/// Newton–Raphson with an energy-based backtracking line search and a Levenberg-type shift.
///
/// Each iteration: assemble `Π`, `r`, `K` in one pass; factorise `K̂ + μI` (Jacobi-scaled,
/// see [`System`]), starting from `μ = 0` (or a fraction of the last shift that worked) and
/// growing `μ` while the factorisation reports an indefinite matrix (or, for solvers that do not
/// prove definiteness, while `d` is not a descent direction); `d = −(K̂+μI)⁻¹ r`; then a
/// backtracking line search on `Π` with the Armijo condition. When the predicted energy change
/// is below round-off (`|α ∇Π·d| ≤ 100 ε Σ|E_b|`), energy cannot discriminate and the search
/// falls back to requiring a smaller residual norm.
///
/// Options (see [`NewtonSettings`]): a retraction of every trial point by the problem
/// ([`Problem::retract`](crate::Problem::retract)), a second-order (chord) correction of it, a
/// chord estimate of the last increment that saves the final iteration, and a
/// Levenberg–Marquardt trust region instead of the line search ([`Globalisation`]).
#[derive(Debug, Clone)]
pub struct Newton {
    /// Settings (validated at the start of each solve).
    pub settings: NewtonSettings,
    d: Vec<f64>,
    x0: Vec<f64>,
    kd: Vec<f64>,
    r0: Vec<f64>,
    dg: Vec<f64>,
    free: Vec<bool>,
    last_shift: f64,
    /// The relaxation groups for the free mask they were built for (`None` inside: the problem
    /// has no local unknowns).
    relaxer: Option<(Vec<bool>, Option<super::relax::Relaxer>)>,
    /// The load step (stage index, step, load parameter bits) whose iterations `relaxed`
    /// counts: continuations of one step share the budget.
    relax_key: Option<(usize, usize, u64)>,
    relaxed: usize,
}

impl Newton {
    /// Newton with the given settings.
    pub fn new(settings: NewtonSettings) -> Self {
        Self {
            settings,
            d: Vec::new(),
            x0: Vec::new(),
            kd: Vec::new(),
            r0: Vec::new(),
            dg: Vec::new(),
            free: Vec::new(),
            last_shift: 0.0,
            relaxer: None,
            relax_key: None,
            relaxed: 0,
        }
    }
}

impl Default for Newton {
    fn default() -> Self {
        Self::new(NewtonSettings::default())
    }
}

/// Result of computing a search direction.
enum Direction {
    Ok { shift: f64 },
    Fail(Status),
}

impl Newton {
    /// Whether the relaxation may run once more in the load step of `context` (and counts it).
    fn relax_budget(&mut self, context: &Context<'_>) -> bool {
        let key = (context.stage_index, context.step, context.t.to_bits());
        if self.relax_key != Some(key) {
            self.relax_key = Some(key);
            self.relaxed = 0;
        }
        if self.relaxed >= self.settings.relaxation_iterations {
            return false;
        }
        self.relaxed += 1;
        true
    }

    /// Relaxes the groups of local unknowns that fail the residual test at the state of the
    /// system's last gradient (`x`), then up to `patches` patches around the failing unknowns
    /// outside the groups (seeded from that same residual: each patch's local solve starts
    /// from its own blocks), counting the local iterations in `out`; whether `x` moved.
    fn relax_local(
        &mut self,
        problem: &dyn Problem,
        system: &System,
        x: &mut [f64],
        fs: f64,
        out: &mut Outcome,
    ) -> bool {
        let s = &self.settings;
        let Some((_, Some(r))) = self.relaxer.as_mut() else {
            return false;
        };
        let test = super::relax::ResidualTest {
            rel: s.residual_tol,
            abs: s.absolute_tol * fs,
            roundoff: s.roundoff_factor,
        };
        let groups = r.relax(problem, system, x, test, s.relaxation_threshold);
        let patches = r.relax_patches(problem, system, x, test, s.patches);
        out.local_iterations += groups.iterations + patches.iterations;
        groups.moved + patches.moved > 0
    }

    fn direction(&mut self, system: &mut System, out: &mut Outcome) -> Direction {
        let s = &self.settings;
        // A pure Newton step first; when the tangent is indefinite, a factor `shift_decay`
        // below the last accepted shift, so that the shift tracks the most negative curvature
        // from iterate to iterate (see `NewtonSettings::shift_decay`).
        let mut shift = 0.0;
        let check_descent = !system.proves_positive_definite();
        let mut last_eq = 0usize;
        loop {
            out.factorisations += 1;
            match system.factorise(shift) {
                Ok(()) => match system.newton_direction(&mut self.d) {
                    Ok(()) => {
                        let slope: f64 = self
                            .d
                            .iter()
                            .zip(system.residual())
                            .map(|(d, r)| d * r)
                            .sum();
                        let finite = self.d.iter().all(|v| v.is_finite());
                        if finite && (!check_descent || slope <= 0.0) {
                            if shift > 0.0 {
                                self.last_shift = shift;
                            }
                            return Direction::Ok { shift };
                        }
                        if !finite && !check_descent {
                            return Direction::Fail(Status::Diverged);
                        }
                    }
                    Err(e) => return Direction::Fail(Status::InvalidInput(e.to_string())),
                },
                Err(LinearError::NotPositiveDefinite { equation })
                | Err(LinearError::Singular { equation }) => {
                    last_eq = equation;
                }
                Err(LinearError::NonFinite { .. }) => return Direction::Fail(Status::Diverged),
                Err(e) => return Direction::Fail(Status::InvalidInput(e.to_string())),
            }
            // After a failed pure Newton factorisation: `shift_decay · shift_reach` below the
            // last nonzero shift accepted, then `shift_decay` below it (neither below
            // `shift_min`), then that shift (it held at an earlier iterate), then growth by
            // `shift_growth`; with none yet, `shift_initial`.
            let last = self.last_shift;
            let tracked = (last / s.shift_decay).max(s.shift_min);
            let reach = (last / (s.shift_decay * s.shift_reach)).max(s.shift_min);
            let reaching = s.shift_reach > 1.0 && reach < tracked;
            shift = if shift == 0.0 {
                if last <= 0.0 {
                    s.shift_initial
                } else if reaching {
                    reach
                } else {
                    tracked
                }
            } else if reaching && shift == reach {
                tracked
            } else if shift == tracked && last > shift {
                last
            } else {
                shift * s.shift_growth
            };
            if shift > s.shift_max {
                return Direction::Fail(Status::SingularTangent { equation: last_eq });
            }
        }
    }
}

/// Whether the correction `d` still missing at the current iterate is negligible: `‖d‖_∞ ≤
/// increment_tol · L` and every reaction changes by less than its tolerance (see
/// [`NewtonSettings::reaction_tol`]), or by less than `roundoff_factor` units of its own
/// resolution ([`System::reaction_change`]); `dg` and `res` are scratch of length `n`.
fn correction_resolved(
    s: &NewtonSettings,
    system: &System,
    d: &[f64],
    dg: &mut [f64],
    res: &mut [f64],
    fs: f64,
    ls: f64,
) -> bool {
    if !d.iter().all(|v| v.is_finite()) {
        return false;
    }
    if inf_norm(d) > s.increment_tol * ls {
        // A correction along a mode so soft that the energy it releases, |r·d|, is below the
        // energy's own round-off (the line search's threshold, 100 ε Σ|E_b|) can be neither
        // taken nor refused by any step: the state is determined along it only to that extent
        // (at l_b = 1e-4 such corrections reach 1e-4 L for 1e-15 EA·L). The reactions below
        // still decide.
        let released: f64 = d.iter().zip(system.residual()).map(|(a, b)| a * b).sum();
        if released.abs() > 100.0 * system.energy_roundoff() {
            return false;
        }
    }
    system.reaction_change(d, dg, res);
    let g = system.gradient();
    let gmax = system
        .prescribed()
        .iter()
        .fold(0.0_f64, |m, &p| m.max(g[p].abs()));
    let floor = s.reaction_floor * gmax;
    system.prescribed().iter().all(|&p| {
        dg[p].abs()
            <= s.reaction_tol * g[p].abs().max(floor)
                + s.absolute_tol * fs
                + s.roundoff_factor * res[p]
    })
}

impl Newton {
    /// One Levenberg–Marquardt trust-region step from `x` (assembled: `Π = pi`, `r`, `K` in
    /// `system`). On success `x` holds the accepted point; returns `(‖Δx‖_∞, μ used)` and
    /// updates `mu` for the next iteration.
    fn trust_region_step(
        &mut self,
        problem: &dyn Problem,
        system: &mut System,
        x: &mut [f64],
        pi: f64,
        mu: &mut f64,
        out: &mut Outcome,
    ) -> Result<(f64, f64), Status> {
        let s = self.settings.clone();
        let n = x.len();
        let check_descent = !system.proves_positive_definite();
        let roundoff = 100.0 * system.energy_roundoff();
        let r0 = system.residual_norm();
        let grow = |m: f64| {
            if m < s.shift_initial {
                s.shift_initial
            } else {
                m * s.shift_growth
            }
        };
        self.x0.copy_from_slice(x);
        self.r0.clear();
        self.r0.extend_from_slice(system.residual());
        let mut rejections = 0usize;
        let mut last_eq = 0usize;
        loop {
            if *mu > s.shift_max {
                return Err(if rejections == 0 {
                    Status::SingularTangent { equation: last_eq }
                } else {
                    Status::LineSearchFailed
                });
            }
            out.factorisations += 1;
            match system.factorise(*mu) {
                Ok(()) => {}
                Err(LinearError::NotPositiveDefinite { equation })
                | Err(LinearError::Singular { equation }) => {
                    last_eq = equation;
                    *mu = grow(*mu);
                    continue;
                }
                Err(LinearError::NonFinite { .. }) => return Err(Status::Diverged),
                Err(e) => return Err(Status::InvalidInput(e.to_string())),
            }
            // d = −(K+μ)⁻¹ r(x₀) (the system's residual may belong to a rejected trial).
            for (d, r) in self.d.iter_mut().zip(&self.r0) {
                *d = -r;
            }
            if let Err(e) = system.solve(&mut self.d) {
                return Err(Status::InvalidInput(e.to_string()));
            }
            if self.d.iter().any(|v| !v.is_finite()) {
                if check_descent {
                    *mu = grow(*mu);
                    continue;
                }
                return Err(Status::Diverged);
            }
            // Quadratic model m(d) = r·d + ½ dᵀK d with the unshifted constrained K.
            let slope: f64 = self.d.iter().zip(&self.r0).map(|(d, r)| d * r).sum();
            if system
                .pattern()
                .sym_matvec(system.matrix_values(), &self.d, &mut self.kd)
                .is_err()
            {
                return Err(Status::InvalidInput("matrix-vector product failed".into()));
            }
            let curv: f64 = self.d.iter().zip(&self.kd).map(|(d, k)| d * k).sum();
            let model = slope + 0.5 * curv;
            if check_descent && !(slope < 0.0 && model < 0.0) {
                *mu = grow(*mu);
                continue;
            }
            let used = *mu;
            for i in 0..n {
                x[i] = self.x0[i] + self.d[i];
            }
            if s.retraction {
                problem.retract(&self.x0, x, &self.free);
            }
            let trial = if s.corrections > 0 {
                self.corrected_trial(problem, system, x, false, None)
            } else {
                system.energy(problem, x)
            };
            let rho = match trial {
                Ok(pt) if model.abs() <= roundoff => {
                    // Energy cannot discriminate: accept when the residual norm decreases.
                    let _ = pt;
                    match system.assemble_gradient(problem, x) {
                        Ok(_) if system.residual_norm() < r0 => 1.0,
                        _ => f64::NEG_INFINITY,
                    }
                }
                Ok(pt) => (pt - pi) / model,
                Err(_) => f64::NEG_INFINITY,
            };
            if rho > 0.75 {
                let m = *mu / s.shift_growth;
                *mu = if m < s.shift_initial { 0.0 } else { m };
            } else if rho < 0.25 {
                *mu = grow(*mu);
            }
            if rho > s.armijo {
                let inc = x
                    .iter()
                    .zip(&self.x0)
                    .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
                return Ok((inc, used));
            }
            x.copy_from_slice(&self.x0);
            rejections += 1;
            if rejections > s.max_backtracks {
                return Err(Status::LineSearchFailed);
            }
        }
    }
}

impl Newton {
    /// Second-order correction of the trial point `x = x₀ + d`: with the factorisation that
    /// gave `d`, the chord step `c = −(K+μ)⁻¹ r(x₀+d)` removes the out-of-balance force the
    /// linearised step created (for beams mostly the axial force from rotating stiff segments
    /// along a straight line, `≈ EA Δψ²/2`). Up to `settings.corrections` such steps, each
    /// kept only while it lowers the energy; returns the energy of the point kept in `x`. With
    /// `gradient`, the system's gradient is that of the point kept on return (the last
    /// evaluation is a gradient pass instead of an energy pass). `assembled`: the energy at `x`
    /// when the system's gradient is that of `x` already (no first gradient pass).
    fn corrected_trial(
        &mut self,
        problem: &dyn Problem,
        system: &mut System,
        x: &mut [f64],
        gradient: bool,
        assembled: Option<f64>,
    ) -> Result<f64, SolveError> {
        let mut p = match assembled {
            Some(p) => p,
            None => system.assemble_gradient(problem, x)?,
        };
        let rounds = self.settings.corrections;
        for round in 0..rounds {
            if system.newton_direction(&mut self.kd).is_err()
                || self.kd.iter().any(|v| !v.is_finite())
            {
                break;
            }
            for (xi, ci) in x.iter_mut().zip(&self.kd) {
                *xi += ci;
            }
            // The last point is held for what follows it at the same state: the relaxation
            // (gradient) and the next iterate's assembly.
            let last = round + 1 == rounds;
            let pt = if gradient && last {
                system.assemble_gradient_holding(problem, x, Hold::Hessians)
            } else if gradient || !last {
                system.assemble_gradient(problem, x)
            } else {
                system.energy(problem, x)
            };
            match pt {
                Ok(v) if v < p => p = v,
                _ => {
                    for (xi, ci) in x.iter_mut().zip(&self.kd) {
                        *xi -= ci;
                    }
                    if gradient {
                        // The gradient of the point kept again.
                        p = system.assemble_gradient_holding(problem, x, Hold::Hessians)?;
                    }
                    break;
                }
            }
        }
        Ok(p)
    }
}

impl Newton {
    /// The solve itself ([`NonlinearSolver::solve`] switches block reuse around it).
    fn solve_inner(
        &mut self,
        problem: &dyn Problem,
        system: &mut System,
        observer: &mut dyn Observer,
        context: Context<'_>,
        x: &mut [f64],
    ) -> Outcome {
        let mut out = Outcome::new(self.settings.max_iterations);
        if let Err(e) = self.settings.validate() {
            return out.stop(Status::InvalidInput(e.to_string()));
        }
        if let Err(st) = check_problem(problem, system, x) {
            return out.stop(st);
        }
        let n = x.len();
        self.d.resize(n, 0.0);
        self.x0.resize(n, 0.0);
        self.dg.resize(n, 0.0);
        self.r0.resize(n, 0.0);
        let (fs, ls) = scales(problem);
        let s = self.settings.clone();
        let retract = s.retraction;
        self.free.clear();
        self.free.resize(n, true);
        for &p in system.prescribed() {
            if p < n {
                self.free[p] = false;
            }
        }
        let mut last_inc = 0.0;
        let mut step_length = 0.0;
        let mut shift = 0.0;
        // Whether the factorisation held was made at a state that passed the residual test (the
        // tangent predictor's: the last converged state), so that its chord estimate of the
        // missing correction can be trusted at the next iterate (see `chord_check`).
        let mut factor_near = true;
        // Trust-region parameter (kept between iterations of one solve).
        let mut mu = 0.0;
        self.kd.resize(n, 0.0);
        for it in 0..=s.max_iterations {
            let pi = match evaluate(problem, system, x, true) {
                Ok(pi) => pi,
                Err(st) => return out.stop(st),
            };
            let rn = system.residual_norm();
            out.record(
                observer,
                IterationInfo::at(context, it, pi, rn).after(last_inc, step_length, shift),
                true,
            );
            if it == 0 {
                out.initial_energy = pi;
            }
            if !rn.is_finite() || rn > s.divergence_factor * fs {
                return out.stop(Status::Diverged);
            }
            let residual_ok =
                system.residual_converged(s.residual_tol, s.absolute_tol * fs, s.roundoff_factor);
            // The correction still missing, from a recent unshifted factorisation (the previous
            // iterate's, or the tangent predictor's): one back-substitution.
            if residual_ok
                && s.chord_check
                && factor_near
                && system.recent_factorisation() == Some(0.0)
                && system.newton_direction(&mut self.kd).is_ok()
                && correction_resolved(&s, system, &self.kd, &mut self.dg, &mut self.r0, fs, ls)
            {
                out.status = Status::Converged;
                out.increment_norm = inf_norm(&self.kd);
                return out;
            }
            if it == s.max_iterations {
                break;
            }
            let (mut pi, mut rn, mut residual_ok) = (pi, rn, residual_ok);
            // From the predicted state on: with the shift fixed at `shift_initial`, relaxing
            // the predicted state once held a step near a saddle (unit cell, l_b = 1e-2, seed 1,
            // step 35: 98 iterations instead of 6); with the tracked shift it lowers the
            // iterations of every quick hard case (sum 152.7 → 140.8 against the second iterate).
            let relax_now = s.relaxation && !residual_ok && self.relax_budget(&context);
            if relax_now {
                if self.relaxer.as_ref().is_none_or(|(f, _)| *f != self.free) {
                    let r = super::relax::Relaxer::build(problem, system.pattern(), &self.free);
                    self.relaxer = Some((self.free.clone(), r));
                }
                // The groups and the patches, then one assembly.
                if self.relax_local(problem, system, x, fs, &mut out) {
                    pi = match evaluate(problem, system, x, true) {
                        Ok(pi) => pi,
                        Err(st) => return out.stop(st),
                    };
                    rn = system.residual_norm();
                    residual_ok = system.residual_converged(
                        s.residual_tol,
                        s.absolute_tol * fs,
                        s.roundoff_factor,
                    );
                }
            }
            // The factorisation made below is of this iterate.
            factor_near = residual_ok;
            let direction_known = if residual_ok {
                // Without a usable chord estimate, the Newton correction at this iterate decides;
                // if it is not negligible it is also the next search direction.
                match self.direction(system, &mut out) {
                    Direction::Ok { shift: m } => {
                        if correction_resolved(
                            &s,
                            system,
                            &self.d,
                            &mut self.dg,
                            &mut self.r0,
                            fs,
                            ls,
                        ) {
                            out.status = Status::Converged;
                            out.increment_norm = inf_norm(&self.d);
                            return out;
                        }
                        shift = m;
                        true
                    }
                    Direction::Fail(st) => return out.stop(st),
                }
            } else {
                false
            };
            if s.globalisation == Globalisation::TrustRegion {
                match self.trust_region_step(problem, system, x, pi, &mut mu, &mut out) {
                    Ok((inc, mu_used)) => {
                        shift = mu_used;
                        step_length = 1.0;
                        last_inc = inc;
                        out.increment_norm = inc;
                        continue;
                    }
                    Err(st) => return out.stop(st),
                }
            }
            if !direction_known {
                match self.direction(system, &mut out) {
                    Direction::Ok { shift: m } => shift = m,
                    Direction::Fail(st) => return out.stop(st),
                }
            }
            // Line search along d.
            let slope: f64 = self
                .d
                .iter()
                .zip(system.residual())
                .map(|(d, r)| d * r)
                .sum();
            let dn = inf_norm(&self.d);
            self.x0.copy_from_slice(x);
            if !s.line_search || slope >= 0.0 {
                for i in 0..n {
                    x[i] = self.x0[i] + self.d[i];
                }
                step_length = 1.0;
            } else {
                let roundoff = 100.0 * system.energy_roundoff();
                let r0 = rn;
                let mut alpha = 1.0;
                let mut accepted = false;
                for _ in 0..=s.max_backtracks {
                    for i in 0..n {
                        x[i] = self.x0[i] + alpha * self.d[i];
                    }
                    if retract {
                        problem.retract(&self.x0, x, &self.free);
                    }
                    let mut trial = if s.corrections > 0 {
                        // The segments first, so that the corrections carry the forces of their
                        // new shapes to the network (see `relax_before_corrections`); when they
                        // did not move, the gradient at x is assembled already. Its blocks'
                        // gradients are held: the relaxation moves a few segments, and the
                        // gradient after it then evaluates only their blocks.
                        let first = if relax_now && s.relax_before_corrections {
                            system
                                .assemble_gradient_holding(problem, x, Hold::Gradients)
                                .map(|p| {
                                    (!self.relax_local(problem, system, x, fs, &mut out))
                                        .then_some(p)
                                })
                        } else {
                            Ok(None)
                        };
                        match first {
                            Ok(known) => self.corrected_trial(problem, system, x, relax_now, known),
                            Err(e) => Err(e),
                        }
                    } else if relax_now {
                        system.assemble_gradient(problem, x)
                    } else {
                        system.energy(problem, x)
                    };
                    // The trial point with its segments relaxed (the same groups, patches and test as
                    // before the direction), after the corrections: the search then judges the
                    // energy with the interiors eliminated, so a segment that the linearised step
                    // sent past a fold does not cut the step of the whole network.
                    if trial.is_ok()
                        && relax_now
                        && self.relax_local(problem, system, x, fs, &mut out)
                    {
                        // Held for the assembly of the next iterate, which is this point when
                        // the search accepts it (as it mostly does).
                        trial = system.energy_holding(problem, x);
                    }
                    match trial {
                        Ok(pt) => {
                            if (alpha * slope).abs() <= roundoff {
                                // Energy cannot discriminate: compare residual norms.
                                match system.assemble_gradient(problem, x) {
                                    Ok(_) if system.residual_norm() < r0 => {
                                        accepted = true;
                                        break;
                                    }
                                    _ => {}
                                }
                                alpha *= 0.5;
                                continue;
                            }
                            if pt <= pi + s.armijo * alpha * slope {
                                accepted = true;
                                break;
                            }
                            // Quadratic interpolation of Π along d, safeguarded to [backtrack_floor, 0.5] α.
                            let denom = 2.0 * (pt - pi - slope * alpha);
                            let a_q = if denom > 0.0 {
                                -slope * alpha * alpha / denom
                            } else {
                                0.5 * alpha
                            };
                            alpha = a_q.clamp(s.backtrack_floor * alpha, 0.5 * alpha);
                        }
                        Err(_) => alpha *= 0.25,
                    }
                }
                if !accepted {
                    x.copy_from_slice(&self.x0);
                    return out.stop(Status::LineSearchFailed);
                }
                step_length = alpha;
            }
            // The actual increment (the retraction and the second-order correction may have moved
            // x off the line).
            last_inc = if s.corrections > 0 || retract {
                x.iter()
                    .zip(&self.x0)
                    .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
            } else {
                step_length * dn
            };
            out.increment_norm = last_inc;
        }
        out.status = Status::MaxIterations;
        out
    }
}

impl NonlinearSolver for Newton {
    fn solve(&mut self, task: Task<'_>, x: &mut [f64]) -> Outcome {
        let (problem, system, observer, context) = task.into_parts();
        let reuse = self.settings.reuse_blocks;
        system.assembler_mut().set_reuse(reuse);
        let out = self.solve_inner(problem, system, observer, context, x);
        if reuse {
            system.assembler_mut().set_reuse(false);
        }
        out
    }

    fn name(&self) -> &'static str {
        "newton"
    }

    /// `[last_shift]`: the last nonzero Levenberg shift accepted (≥ 0, scaled units; 0 before
    /// any), from which the search of the next indefinite tangent starts.
    fn memory(&self) -> Vec<f64> {
        vec![self.last_shift]
    }

    fn set_memory(&mut self, memory: &[f64]) -> Result<(), crate::SolveError> {
        crate::assembly::check_len("Newton memory", 1, memory.len())?;
        let shift = memory[0];
        if !(shift.is_finite() && shift >= 0.0) {
            return Err(crate::SolveError::BadSetting {
                name: "last_shift",
                value: shift,
                allowed: "finite and >= 0",
            });
        }
        self.last_shift = shift;
        Ok(())
    }
}
