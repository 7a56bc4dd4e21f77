//! The discrete equations at one load: assembly with external forces and prescribed unknowns,
//! Jacobi scaling, and the linear solve.
//!
//! ## Total energy and residual
//! With internal energy `E(x)` (the [`Problem`]) and dead external forces `f`, the total
//! potential is `Π(x) = E(x) − f·x`; its gradient `g = ∂E/∂x − f` is the out-of-balance force.
//! On a *prescribed* unknown `i`, `g_i` is the generalised force the support must supply to
//! hold it (the reaction, conjugate to `x_i`), see [`System::gradient`]; the *residual*
//! [`System::residual`] equals `g` on free unknowns and `0` on prescribed ones.
//!
//! ## Prescribed unknowns
//! The pattern spans all unknowns, so that it (and the symbolic factorisation) survive stage
//! changes in which an unknown switches between prescribed and free. After each assembly the
//! rows and columns of prescribed unknowns are zeroed and their diagonal set to a positive
//! value (the mean magnitude of the free diagonal, or 1 after scaling); with zero residual there
//! the solve returns a zero increment for them.
//!
//! ## Jacobi scaling
//! Displacements (lengths) and rotations (radians) have different units, so the entries of `K`
//! differ by powers of the element length. Before factorising, the system is scaled
//! symmetrically, `K̂ = S K S`, `S = diag(1/√|K_ii|)` (1 where `K_ii = 0`), so that `K̂` has a unit
//! diagonal; the increment is recovered as `Δx = S ŷ` with `K̂ ŷ = S b`. This leaves the exact
//! Newton step unchanged but makes pivots comparable, and makes the Levenberg shift
//! `K̂ + μ I` (i.e. `K + μ diag|K|`) act on all unknowns in proportion to their own stiffness.

use crate::assembly::{check_len, Assembler, EnergySum, SparsePattern};
use crate::error::{check_linear_len, LinearError, SolveError};
use crate::linear::LinearSolver;
use crate::Problem;

/// Assembler, constraint state, work vectors and linear solver of one problem topology.
///
/// Created once ([`System::new`]); everything afterwards reuses its buffers.
pub struct System {
    assembler: Assembler,
    linear: Box<dyn LinearSolver>,
    fixed: Vec<bool>,
    prescribed: Vec<usize>,
    bc_zero: Vec<usize>,
    /// (row, column) of each entry of `bc_zero`.
    bc_rc: Vec<(usize, usize)>,
    /// The values `bc_zero` held before the constraints zeroed them (the couplings `K_pf`).
    bc_saved: Vec<f64>,
    /// The unconstrained diagonal of each prescribed unknown (aligned with `prescribed`),
    /// magnitude and signed value.
    prescribed_diag: Vec<f64>,
    prescribed_diag_signed: Vec<f64>,
    /// The state of the last full assembly (matrix included) and whether `values` still belong
    /// to it under the current constraints.
    assembled_x: Vec<f64>,
    assembled_valid: bool,
    /// Whether the stored energy and gradient are no longer those of the last full assembly: a
    /// gradient pass at another state overwrote them, or the external force changed (bit for
    /// bit) since.
    gradient_stale: bool,
    /// Whether the factorisation the linear solver holds is of the current `values`.
    factor_current: bool,
    /// Round-off resolution scale of each unknown ([`Problem::roundoff_scales`]).
    roundoff: Vec<f64>,
    /// Shift of the factorisation the linear solver holds for the current constraints.
    held: Option<f64>,
    /// Step stamp ([`System::begin_step`]) and the stamp of the held factorisation.
    stamp: u64,
    factor_stamp: u64,
    f_ext: Vec<f64>,
    values: Vec<f64>,
    factor_values: Vec<f64>,
    gradient: Vec<f64>,
    residual: Vec<f64>,
    scale: Vec<f64>,
    work: Vec<f64>,
    /// Jacobi scaling of the linear system (on by default; see the module docs).
    pub jacobi_scaling: bool,
    energy: f64,
    energy_magnitude: f64,
    factorisations: usize,
}

impl std::fmt::Debug for System {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("System")
            .field("n", &self.n())
            .field("nnz", &self.pattern().nnz())
            .field("linear", &self.linear.name())
            .field("prescribed", &self.prescribed.len())
            .field("jacobi_scaling", &self.jacobi_scaling)
            .finish()
    }
}

impl System {
    /// Builds the pattern of `problem` and analyses it with `linear`.
    pub fn new(problem: &dyn Problem, linear: Box<dyn LinearSolver>) -> Result<Self, SolveError> {
        let assembler = Assembler::new(problem)?;
        let mut linear = linear;
        linear.analyse(assembler.pattern())?;
        let n = assembler.n_dofs();
        let nnz = assembler.pattern().nnz();
        let mut roundoff = vec![1.0; n];
        problem.roundoff_scales(&mut roundoff);
        for v in roundoff.iter_mut() {
            if !(v.is_finite() && *v > 0.0) {
                *v = 1.0;
            }
        }
        Ok(Self {
            assembler,
            linear,
            fixed: vec![false; n],
            prescribed: Vec::new(),
            bc_zero: Vec::new(),
            bc_rc: Vec::new(),
            bc_saved: Vec::new(),
            prescribed_diag: Vec::new(),
            prescribed_diag_signed: Vec::new(),
            assembled_x: vec![0.0; n],
            assembled_valid: false,
            gradient_stale: false,
            factor_current: false,
            roundoff,
            held: None,
            stamp: 0,
            factor_stamp: 0,
            f_ext: vec![0.0; n],
            values: vec![0.0; nnz],
            factor_values: vec![0.0; nnz],
            gradient: vec![0.0; n],
            residual: vec![0.0; n],
            scale: vec![1.0; n],
            work: vec![0.0; n],
            jacobi_scaling: true,
            energy: 0.0,
            energy_magnitude: 0.0,
            factorisations: 0,
        })
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.fixed.len()
    }

    /// The Hessian pattern.
    pub fn pattern(&self) -> &SparsePattern {
        self.assembler.pattern()
    }

    /// The assembler (e.g. to switch parallel evaluation).
    pub fn assembler_mut(&mut self) -> &mut Assembler {
        &mut self.assembler
    }

    /// Whether blocks are evaluated in parallel ([`set_parallel`](Self::set_parallel)); the
    /// Newton solver's local relaxation then also runs on two threads.
    pub fn is_parallel(&self) -> bool {
        self.assembler.is_parallel()
    }

    /// Evaluates blocks in parallel (bit-identical results) or serially.
    pub fn set_parallel(&mut self, on: bool) {
        self.assembler.set_parallel(on);
    }

    /// Name of the linear solver.
    pub fn linear_solver_name(&self) -> &'static str {
        self.linear.name()
    }

    /// Replaces the linear solver (analyses the pattern with it).
    pub fn set_linear_solver(&mut self, linear: Box<dyn LinearSolver>) -> Result<(), SolveError> {
        let mut linear = linear;
        linear.analyse(self.assembler.pattern())?;
        self.linear = linear;
        self.held = None;
        self.factor_current = false;
        Ok(())
    }

    /// Whether the linear solver's success proves positive definiteness.
    pub fn proves_positive_definite(&self) -> bool {
        self.linear.proves_positive_definite()
    }

    /// Sets the prescribed unknowns (each once, `< n`). The pattern is kept.
    pub fn set_prescribed(&mut self, dofs: &[usize]) -> Result<(), SolveError> {
        let n = self.n();
        let mut fixed = vec![false; n];
        for &d in dofs {
            if d >= n || fixed[d] {
                return Err(SolveError::BadPrescribed { dof: d, n_dofs: n });
            }
            fixed[d] = true;
        }
        let p = self.assembler.pattern();
        let mut bc_zero = Vec::new();
        let mut bc_rc = Vec::new();
        for j in 0..n {
            for q in p.col_ptr()[j]..p.col_ptr()[j + 1] {
                let i = p.row_idx()[q];
                if i != j && (fixed[i] || fixed[j]) {
                    bc_zero.push(q);
                    bc_rc.push((i, j));
                }
            }
        }
        self.fixed = fixed;
        self.prescribed = dofs.to_vec();
        self.bc_saved = vec![0.0; bc_zero.len()];
        self.bc_zero = bc_zero;
        self.bc_rc = bc_rc;
        self.prescribed_diag = vec![0.0; self.prescribed.len()];
        self.prescribed_diag_signed = vec![0.0; self.prescribed.len()];
        self.held = None;
        self.assembled_valid = false;
        self.factor_current = false;
        Ok(())
    }

    /// The prescribed unknowns.
    pub fn prescribed(&self) -> &[usize] {
        &self.prescribed
    }

    /// Whether unknown `i` is prescribed (false when out of range).
    pub fn is_prescribed(&self, i: usize) -> bool {
        self.fixed.get(i).copied().unwrap_or(false)
    }

    /// Sets the dead external force `f` (length `n`; entries on prescribed unknowns are kept but
    /// only matter through the reaction).
    pub fn set_external_force(&mut self, f: &[f64]) -> Result<(), SolveError> {
        check_len("external force", self.n(), f.len())?;
        if f.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "external force",
            });
        }
        if f.iter()
            .zip(&self.f_ext)
            .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            self.gradient_stale = true;
        }
        self.f_ext.copy_from_slice(f);
        Ok(())
    }

    /// The external force.
    pub fn external_force(&self) -> &[f64] {
        &self.f_ext
    }

    fn finish_gradient(&mut self, x: &[f64], e: f64) -> Result<f64, SolveError> {
        let mut work = 0.0;
        for i in 0..self.gradient.len() {
            work += self.f_ext[i] * x[i];
            self.gradient[i] -= self.f_ext[i];
            self.residual[i] = if self.fixed[i] { 0.0 } else { self.gradient[i] };
        }
        let pi = e - work;
        if !pi.is_finite() {
            return Err(SolveError::NonFinite { what: "energy" });
        }
        if self.gradient.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite { what: "gradient" });
        }
        self.energy = pi;
        self.energy_magnitude += work.abs();
        Ok(pi)
    }

    /// Total energy `Π(x) = E(x) − f·x` only (for line searches); does not touch the stored
    /// gradient or matrix. Errors when `Π` is not finite.
    pub fn energy(&mut self, problem: &dyn Problem, x: &[f64]) -> Result<f64, SolveError> {
        let s = self.assembler.energy(problem, x)?;
        self.total_energy(s, x)
    }

    /// [`energy`](Self::energy) through [`Assembler::energy_holding`]: with block reuse on,
    /// the blocks it evaluates are held with their Hessians for the assembly that is likely to
    /// follow at the same state. The same value as [`energy`](Self::energy), bit for bit.
    pub fn energy_holding(&mut self, problem: &dyn Problem, x: &[f64]) -> Result<f64, SolveError> {
        let s = self.assembler.energy_holding(problem, x)?;
        self.total_energy(s, x)
    }

    /// `Π = Σ_b E_b − f·x` from an energy pass at `x`; an error when it is not finite.
    fn total_energy(&self, s: EnergySum, x: &[f64]) -> Result<f64, SolveError> {
        let work: f64 = self.f_ext.iter().zip(x).map(|(f, x)| f * x).sum();
        let pi = s.total - work;
        if !pi.is_finite() {
            return Err(SolveError::NonFinite { what: "energy" });
        }
        Ok(pi)
    }

    /// Round-off scale of the last assembled energy: `ε (Σ_b |E_b| + |f·x|)`.
    pub fn energy_roundoff(&self) -> f64 {
        f64::EPSILON * self.energy_magnitude
    }

    /// Energy and gradient/residual at `x` (no matrix). Returns `Π(x)`.
    pub fn assemble_gradient(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
    ) -> Result<f64, SolveError> {
        self.gradient_stale = true;
        let s = self
            .assembler
            .energy_gradient(problem, x, &mut self.gradient)?;
        self.energy_magnitude = s.magnitude;
        self.finish_gradient(x, s.total)
    }

    /// [`assemble_gradient`](Self::assemble_gradient) through
    /// [`Assembler::energy_gradient_holding`]: with block reuse on, the blocks it evaluates are
    /// held as `hold` says, for a later pass. The same values, bit for bit.
    pub fn assemble_gradient_holding(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        hold: crate::Hold,
    ) -> Result<f64, SolveError> {
        self.gradient_stale = true;
        let s = self
            .assembler
            .energy_gradient_holding(problem, x, &mut self.gradient, hold)?;
        self.energy_magnitude = s.magnitude;
        self.finish_gradient(x, s.total)
    }

    /// Energy, gradient/residual and the constrained matrix at `x` in one pass. Returns `Π(x)`.
    pub fn assemble(&mut self, problem: &dyn Problem, x: &[f64]) -> Result<f64, SolveError> {
        self.assemble_raw(problem, x)?;
        self.apply_constraints();
        Ok(self.energy)
    }

    /// Like [`assemble`](Self::assemble) but leaves the matrix unconstrained (the full Hessian).
    fn assemble_raw(&mut self, problem: &dyn Problem, x: &[f64]) -> Result<f64, SolveError> {
        // The assembly is deterministic: at the same state (bit for bit) and constraints the
        // matrix comes out the same, and a factorisation of it stays current.
        let same = self.assembled_valid && self.assembled_at(x);
        self.assembled_valid = false;
        if !same {
            self.factor_current = false;
        }
        let s = match self
            .assembler
            .assemble(problem, x, &mut self.gradient, &mut self.values)
        {
            Ok(s) => s,
            Err(e) => {
                self.factor_current = false;
                return Err(e);
            }
        };
        self.energy_magnitude = s.magnitude;
        let pi = self.finish_gradient(x, s.total);
        if pi.is_err() || self.values.iter().any(|v| !v.is_finite()) {
            self.factor_current = false;
            pi?;
            return Err(SolveError::NonFinite { what: "Hessian" });
        }
        if x.len() == self.assembled_x.len() {
            self.assembled_x.copy_from_slice(x);
            self.assembled_valid = true;
            self.gradient_stale = false;
        }
        pi
    }

    /// Whether `x` is, bit for bit, the state of the last full assembly.
    fn assembled_at(&self, x: &[f64]) -> bool {
        x.len() == self.assembled_x.len()
            && x.iter()
                .zip(&self.assembled_x)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// Undoes [`apply_constraints`](Self::apply_constraints) on the values it left: the
    /// couplings of prescribed unknowns and their diagonals back from what it saved (the
    /// unconstrained matrix bit for bit).
    fn remove_constraints(&mut self) {
        if self.prescribed.is_empty() {
            return;
        }
        for (k, &q) in self.bc_zero.iter().enumerate() {
            self.values[q] = self.bc_saved[k];
        }
        let diag = self.assembler.pattern().diag();
        for (k, &i) in self.prescribed.iter().enumerate() {
            self.values[diag[i]] = self.prescribed_diag_signed[k];
        }
    }

    fn apply_constraints(&mut self) {
        if self.prescribed.is_empty() {
            return;
        }
        for (k, &q) in self.bc_zero.iter().enumerate() {
            self.bc_saved[k] = self.values[q];
            self.values[q] = 0.0;
        }
        let diag = self.assembler.pattern().diag();
        for (k, &i) in self.prescribed.iter().enumerate() {
            self.prescribed_diag_signed[k] = self.values[diag[i]];
            self.prescribed_diag[k] = self.values[diag[i]].abs();
        }
        let (mut sum, mut count) = (0.0, 0usize);
        for (i, &q) in diag.iter().enumerate() {
            if !self.fixed[i] {
                sum += self.values[q].abs();
                count += 1;
            }
        }
        let d = if count > 0 && sum > 0.0 {
            sum / count as f64
        } else {
            1.0
        };
        for &i in &self.prescribed {
            self.values[diag[i]] = d;
        }
    }

    /// `Π` at the last assembly.
    pub fn last_energy(&self) -> f64 {
        self.energy
    }

    /// `g = ∂E/∂x − f` at the last assembly, over all unknowns. On prescribed unknowns this is
    /// the reaction: the generalised force conjugate to `x_i` that holds it in place.
    pub fn gradient(&self) -> &[f64] {
        &self.gradient
    }

    /// The residual: `g` on free unknowns, `0` on prescribed ones.
    pub fn residual(&self) -> &[f64] {
        &self.residual
    }

    /// `max_i |residual_i|`.
    pub fn residual_norm(&self) -> f64 {
        self.residual.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Values of the constrained matrix (upper triangle) at the last assembly.
    pub fn matrix_values(&self) -> &[f64] {
        &self.values
    }

    /// Number of numerical factorisations attempted so far.
    pub fn factorisations(&self) -> usize {
        self.factorisations
    }

    /// Factorises `K̂ + shift · I` (the Jacobi-scaled matrix when scaling is on, else `K` itself
    /// with `shift · |K_ii|` added to the diagonal). Errors name the failing global equation.
    pub fn factorise(&mut self, shift: f64) -> Result<(), LinearError> {
        let pattern = self.assembler.pattern();
        let diag = pattern.diag();
        let n = self.fixed.len();
        if self.jacobi_scaling {
            for i in 0..n {
                let d = self.values[diag[i]].abs();
                self.scale[i] = if d > 0.0 && d.is_finite() {
                    1.0 / d.sqrt()
                } else {
                    1.0
                };
            }
        } else {
            self.scale.iter_mut().for_each(|s| *s = 1.0);
            self.factor_values.copy_from_slice(&self.values);
            if shift != 0.0 {
                for &q in diag {
                    let d = self.values[q].abs();
                    self.factor_values[q] += shift * if d > 0.0 { d } else { 1.0 };
                }
            }
        }
        self.factorisations += 1;
        let result = if self.jacobi_scaling {
            // The solver scales (in its own copy of the values, for the faer solvers).
            self.linear.factorise_scaled(
                pattern,
                &self.values,
                &self.scale,
                shift,
                &mut self.factor_values,
            )
        } else {
            self.linear.factorise(&self.factor_values)
        };
        self.held = result.as_ref().ok().map(|_| shift);
        self.factor_current = result.is_ok() && self.assembled_valid;
        self.factor_stamp = self.stamp;
        result
    }

    /// Marks the start of a new load (sub-)step: a factorisation held from an earlier step no
    /// longer counts as [`recent`](Self::recent_factorisation).
    pub fn begin_step(&mut self) {
        self.stamp += 1;
    }

    /// The shift of the factorisation the linear solver holds, when it was made for the current
    /// prescribed set during the current step ([`begin_step`](Self::begin_step)); `None` when
    /// there is none or it is older. A Newton solver may use a recent unshifted factorisation
    /// for a chord estimate `−K⁻¹ r` of the correction still missing.
    pub fn recent_factorisation(&self) -> Option<f64> {
        if self.factor_stamp == self.stamp {
            self.held
        } else {
            None
        }
    }

    /// The first-order change of the reactions caused by an increment `d` of the free unknowns:
    /// `change[p] = Σ_f K_pf d_f` for every prescribed `p` (0 elsewhere), with the couplings
    /// `K_pf` of the last assembly (saved before the constraints zeroed them). With `d` the
    /// Newton correction `−K⁻¹ r`, this is the error of the current reactions to first order: how
    /// far the generalised forces on the prescribed unknowns (the stresses of a network) still
    /// are from their equilibrium values. `resolution[p] = ε Σ_f |K_pf| s_f` is how well the
    /// reaction can be known at all when each free unknown is only resolved to `ε s_f`
    /// ([`Problem::roundoff_scales`]). Both slices have length `n`.
    pub fn reaction_change(&self, d: &[f64], change: &mut [f64], resolution: &mut [f64]) {
        change.iter_mut().for_each(|v| *v = 0.0);
        resolution.iter_mut().for_each(|v| *v = 0.0);
        for (k, &(i, j)) in self.bc_rc.iter().enumerate() {
            let v = self.bc_saved[k];
            let (p, f) = match (self.fixed[i], self.fixed[j]) {
                (true, false) => (i, j),
                (false, true) => (j, i),
                _ => continue,
            };
            change[p] += v * d[f];
            resolution[p] += f64::EPSILON * v.abs() * self.roundoff[f];
        }
    }

    /// The load level in Jacobi-scaled units, `G = max(max_p |g_p| / √K_pp, max_i |f_i| / √K_ii)`
    /// over the reactions `g_p` of the prescribed unknowns and the external forces `f_i` of
    /// the last assembly: `G²/2` is the energy scale of the current load. Needs the matrix of
    /// the last [`assemble`](Self::assemble).
    pub fn load_level(&self) -> f64 {
        let diag = self.assembler.pattern().diag();
        let mut g = 0.0_f64;
        for (k, &p) in self.prescribed.iter().enumerate() {
            let d = self.prescribed_diag[k];
            if d > 0.0 {
                g = g.max(self.gradient[p].abs() / d.sqrt());
            }
        }
        for (i, &f) in self.f_ext.iter().enumerate() {
            if f != 0.0 && !self.fixed[i] {
                let d = self.values[diag[i]].abs();
                if d > 0.0 {
                    g = g.max(f.abs() / d.sqrt());
                }
            }
        }
        g
    }

    /// The residual test of [`Newton`](crate::Newton) (see [`nonlinear`](crate::nonlinear)):
    /// every free unknown satisfies `|r_i| ≤ max(rel · G · √K_ii, abs, c · ε · s_i · |K_ii|)`
    /// with `G` the [`load_level`](Self::load_level), `abs` an absolute floor in force units
    /// and `s_i` the unknown's round-off scale ([`Problem::roundoff_scales`]). In words: the
    /// energy released by relaxing any one unknown alone, `r_i² / 2K_ii`, is below `rel²` times
    /// the energy scale of the load, unless the residual is within its absolute floor or within
    /// `c` units of round-off of the element the unknown belongs to (a displacement change of
    /// `c ε s_i`). Needs the matrix of the last [`assemble`](Self::assemble).
    pub fn residual_converged(&self, rel: f64, abs: f64, c: f64) -> bool {
        let g = self.load_level();
        let diag = self.assembler.pattern().diag();
        diag.iter().enumerate().all(|(i, &q)| {
            let r = self.residual[i].abs();
            if r <= abs {
                return true;
            }
            let k = self.values[q].abs();
            r <= rel * g * k.sqrt() || r <= c * f64::EPSILON * self.roundoff[i] * k
        })
    }

    /// The round-off resolution scales of the unknowns ([`Problem::roundoff_scales`]).
    pub fn roundoff_scales(&self) -> &[f64] {
        &self.roundoff
    }

    /// Solves `(K + shift) y = b` with the last factorisation, overwriting `b` (length `n`)
    /// with `y`; entries of `b` on prescribed unknowns should be zero.
    pub fn solve(&mut self, b: &mut [f64]) -> Result<(), LinearError> {
        check_linear_len("rhs", self.n(), b.len())?;
        for (v, s) in b.iter_mut().zip(&self.scale) {
            *v *= s;
        }
        self.linear.solve_in_place(b)?;
        for (v, s) in b.iter_mut().zip(&self.scale) {
            *v *= s;
        }
        Ok(())
    }

    /// The Newton direction `d = −K⁻¹ r` with the last factorisation, written into `d`.
    pub fn newton_direction(&mut self, d: &mut [f64]) -> Result<(), LinearError> {
        check_linear_len("direction", self.n(), d.len())?;
        for (o, r) in d.iter_mut().zip(&self.residual) {
            *o = -r;
        }
        self.solve(d)
    }

    /// The tangent stiffness condensed on the prescribed unknowns at state `x`: the Schur
    /// complement `S = K_pp − K_pf K_ff⁻¹ K_fp` of the Hessian `K = ∂²E/∂x²` (the external
    /// forces are dead and add nothing), i.e. `S_ij = ∂g_i/∂x_j` for prescribed unknowns `i`,
    /// `j` when every free unknown relaxes to stay in equilibrium (`∂g_f = 0`). For a network
    /// whose prescribed unknowns are macro DOFs, `S` is the derivative of the conjugate forces
    /// (the stresses) with respect to the macro DOFs: the incremental moduli.
    ///
    /// One factorisation of `K_ff` and `m` solves (`m` prescribed unknowns): a factorisation
    /// of this very matrix (unshifted, made since the last full assembly at `x` bit for bit,
    /// e.g. Newton's last one at a converged state) is reused, otherwise the matrix is assembled
    /// at `x` if needed and factorised once. Afterwards the system holds the assembly and the
    /// unshifted factorisation at `x` (a tangent predictor from `x` reuses it).
    ///
    /// `watch` lists unknowns whose response is wanted: [`Condensed::response`] gives
    /// `∂x_w/∂x_pj` (1 or 0 for a prescribed `w`).
    ///
    /// Fails with [`LinearError::NotPositiveDefinite`] (for `LLᵀ`) or [`LinearError::Singular`]
    /// naming an equation when `K_ff` cannot be factorised: the state is not a stable
    /// equilibrium, or it has a zero-energy mode (a mechanism) among the free unknowns.
    pub fn condensed_stiffness(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        watch: &[usize],
    ) -> Result<Condensed, TangentError> {
        check_len("x", self.n(), x.len())?;
        let n = self.n();
        if let Some(&w) = watch.iter().find(|&&w| w >= n) {
            return Err(TangentError::Solve(SolveError::BadPrescribed {
                dof: w,
                n_dofs: n,
            }));
        }
        if !(self.assembled_valid && self.assembled_at(x)) {
            self.assemble(problem, x)?;
        }
        let mut refactorised = false;
        if !(self.factor_current && self.held == Some(0.0)) {
            self.factorise(0.0)?;
            refactorised = true;
        }
        let m = self.prescribed.len();
        let mut position = vec![usize::MAX; n];
        for (k, &p) in self.prescribed.iter().enumerate() {
            position[p] = k;
        }
        // K_pp: the signed diagonal and the prescribed–prescribed couplings.
        let mut stiffness = vec![0.0; m * m];
        for k in 0..m {
            stiffness[k * m + k] = self.prescribed_diag_signed[k];
        }
        for (k, &(i, j)) in self.bc_rc.iter().enumerate() {
            if self.fixed[i] && self.fixed[j] {
                let (a, b) = (position[i], position[j]);
                stiffness[a * m + b] += self.bc_saved[k];
                stiffness[b * m + a] += self.bc_saved[k];
            }
        }
        let mut response = vec![0.0; watch.len() * m];
        let mut y = vec![0.0; n];
        for (col, &pj) in self.prescribed.clone().iter().enumerate() {
            y.iter_mut().for_each(|v| *v = 0.0);
            for (k, &(i, j)) in self.bc_rc.iter().enumerate() {
                if i == pj && !self.fixed[j] {
                    y[j] -= self.bc_saved[k];
                } else if j == pj && !self.fixed[i] {
                    y[i] -= self.bc_saved[k];
                }
            }
            self.solve(&mut y)?;
            for (k, &(i, j)) in self.bc_rc.iter().enumerate() {
                let (p, f) = match (self.fixed[i], self.fixed[j]) {
                    (true, false) => (i, j),
                    (false, true) => (j, i),
                    _ => continue,
                };
                stiffness[position[p] * m + col] += self.bc_saved[k] * y[f];
            }
            for (r, &w) in watch.iter().enumerate() {
                response[r * m + col] = if self.fixed[w] {
                    if w == pj {
                        1.0
                    } else {
                        0.0
                    }
                } else {
                    y[w]
                };
            }
        }
        if y.iter().any(|v| !v.is_finite()) || stiffness.iter().any(|v| !v.is_finite()) {
            return Err(TangentError::Solve(SolveError::NonFinite {
                what: "condensed stiffness",
            }));
        }
        // Symmetric up to round-off of the solves: report the symmetric part.
        for a in 0..m {
            for b in a + 1..m {
                let v = 0.5 * (stiffness[a * m + b] + stiffness[b * m + a]);
                stiffness[a * m + b] = v;
                stiffness[b * m + a] = v;
            }
        }
        Ok(Condensed {
            dofs: self.prescribed.clone(),
            unrelaxed_diagonal: self.prescribed_diag_signed.clone(),
            stiffness,
            watch: watch.to_vec(),
            response,
            refactorised,
        })
    }

    /// Tangent (first-order) increment at the equilibrium state `x` for a load change: the
    /// prescribed unknowns move by `delta[i]` (entries of `delta` on prescribed unknowns, input)
    /// and the external force changes by `delta_f`. Solves `K_ff Δx_f = Δf_f − K_fp Δa_p`
    /// (without the current residual) and writes `Δx_f` into the free entries of `delta`.
    /// Assembles at `x`, so the stored gradient and matrix afterwards belong to `x`; when the
    /// last assembly was at `x` already (bit for bit, as a converged solve leaves the system) and
    /// neither a gradient pass nor a new external force has replaced its gradient since, its
    /// matrix and gradient are reused instead, with the same values, and no block is evaluated.
    pub fn tangent_increment(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        delta: &mut [f64],
        delta_f: &[f64],
    ) -> Result<(), TangentError> {
        self.shifted_tangent_increment(problem, x, delta, delta_f, 0.0)
    }

    /// [`tangent_increment`](Self::tangent_increment) through the factorisation of the tangent
    /// shifted as [`factorise`](Self::factorise) shifts it (`shift · I` added to the
    /// Jacobi-scaled matrix): `(K̂_ff + shift I)` in place of `K_ff`, a Levenberg-damped first-order
    /// increment whose component along a soft mode of scaled stiffness `λ ≪ shift` is cut by
    /// `λ/shift`. A factorisation with this shift held of this very matrix is reused.
    pub fn shifted_tangent_increment(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        delta: &mut [f64],
        delta_f: &[f64],
        shift: f64,
    ) -> Result<(), TangentError> {
        check_len("delta", self.n(), delta.len())?;
        check_len("delta_f", self.n(), delta_f.len())?;
        if self.assembled_valid && !self.gradient_stale && self.assembled_at(x) {
            // The constrained matrix of this very state is held (the solver's last assembly, at
            // the converged state), with its gradient for the same external force: the
            // unconstrained matrix back from what the constraints saved, bit for bit the one
            // `assemble_raw` would give (the assembly is deterministic), without another Hessian
            // pass.
            self.remove_constraints();
        } else {
            self.assemble_raw(problem, x)?;
        }
        for i in 0..delta.len() {
            if !self.fixed[i] {
                delta[i] = 0.0;
            }
        }
        let mut kd = std::mem::take(&mut self.work);
        let r = self
            .assembler
            .pattern()
            .sym_matvec(&self.values, delta, &mut kd);
        self.apply_constraints();
        let result = r.map_err(TangentError::from).and_then(|_| {
            for i in 0..kd.len() {
                kd[i] = if self.fixed[i] {
                    0.0
                } else {
                    delta_f[i] - kd[i]
                };
            }
            // A factorisation of this very matrix with this shift may be held already, e.g.
            // the unshifted one from the condensed stiffness of the converged state: reuse it
            // (same values bit for bit).
            if self.factor_current && self.held == Some(shift) {
                self.factor_stamp = self.stamp;
            } else {
                self.factorise(shift)?;
            }
            self.solve(&mut kd)?;
            Ok(())
        });
        if result.is_ok() {
            for i in 0..delta.len() {
                if !self.fixed[i] {
                    delta[i] = kd[i];
                }
            }
        }
        self.work = kd;
        result
    }
}

/// The tangent stiffness condensed on the prescribed unknowns ([`System::condensed_stiffness`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Condensed {
    /// The prescribed unknowns, in the order of [`System::prescribed`] (`m` of them).
    pub dofs: Vec<usize>,
    /// `S`, row-major `m × m`: `stiffness[i * m + j] = ∂g_{dofs[i]}/∂x_{dofs[j]}` with the free
    /// unknowns relaxed (units: generalised force per unit of the prescribed unknown).
    /// Symmetrised, `(S + Sᵀ)/2`.
    pub stiffness: Vec<f64>,
    /// The diagonal `K_pp` of each prescribed unknown before relaxation (the free unknowns held):
    /// the stiffness scale `S` is a relaxed fraction of, e.g. to tell a zero of `S` from
    /// round-off.
    pub unrelaxed_diagonal: Vec<f64>,
    /// The watched unknowns, as given.
    pub watch: Vec<usize>,
    /// Row-major `watch.len() × m`: `response[r * m + j] = ∂x_{watch[r]}/∂x_{dofs[j]}`.
    pub response: Vec<f64>,
    /// Whether a factorisation had to be made (false: the one held was of this matrix).
    pub refactorised: bool,
}

impl Condensed {
    /// Number of prescribed unknowns `m`.
    pub fn len(&self) -> usize {
        self.dofs.len()
    }

    /// Whether there is no prescribed unknown.
    pub fn is_empty(&self) -> bool {
        self.dofs.is_empty()
    }

    /// `S` between prescribed unknowns `i` and `j` (global indices), `None` if either is not
    /// prescribed.
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        let a = self.dofs.iter().position(|&d| d == i)?;
        let b = self.dofs.iter().position(|&d| d == j)?;
        Some(self.stiffness[a * self.len() + b])
    }

    /// `∂x_w/∂x_p` for a watched `w` and prescribed `p` (global indices).
    pub fn response_of(&self, w: usize, p: usize) -> Option<f64> {
        let r = self.watch.iter().position(|&d| d == w)?;
        let b = self.dofs.iter().position(|&d| d == p)?;
        Some(self.response[r * self.len() + b])
    }
}

/// Failure of [`System::tangent_increment`] and [`System::condensed_stiffness`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TangentError {
    /// Bad input or non-finite evaluation.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The tangent could not be factorised.
    #[error(transparent)]
    Linear(#[from] LinearError),
}
