//! Fixed-pattern sparse assembly.
//!
//! [`SparsePattern`] is the compressed-sparse-column (CSC) pattern of the **upper triangle**
//! (row ≤ column, diagonal included) of the symmetric Hessian over *all* unknowns. Every diagonal
//! entry is present, even for an unknown that no block touches, so that a prescribed unknown
//! always has a diagonal slot. [`Assembler`] builds the pattern once from
//! [`Problem::block_dofs`] together with a block → non-zero scatter map; an assembly afterwards
//! only refills values, without allocating.
//!
//! Parallel assembly ([`Assembler::set_parallel`]) evaluates the blocks on the rayon pool into
//! per-block buffers, then scatters them serially in block order. Because the additions into each
//! global entry happen in exactly the same order as in the serial path, the two give
//! bit-identical results at any thread count.
//!
//! Block reuse ([`Assembler::set_reuse`]) keeps each block's last Hessian, gradient and energy
//! together with the unknowns they were computed from, and a Hessian pass evaluates a block again
//! only when one of its unknowns changed (bit for bit). [`Problem`] promises that a block is a
//! pure function of its own unknowns, so a reused block is exactly what a new evaluation would
//! give, and the sums (always taken over all blocks in block order) are bit-identical to an
//! assembly without reuse. A nonlinear solver switches it on for the length of one solve, during
//! which the problem cannot change: after a local relaxation that moved the unknowns of a few
//! segments, the assembly of the state evaluates only the blocks of those segments. Serial
//! energy and gradient passes read the held blocks (a block held at the state adds its held
//! energy and gradient, the same bits as a new evaluation) but write them only when asked
//! ([`Assembler::energy_holding`], [`Assembler::energy_gradient_holding`], which keep the
//! blocks' gradients or also their Hessians, see [`Hold`]): most passes follow a global step
//! that moved every unknown, and holding all of them cost more (a second pass over the blocks
//! and their buffers) than it saved on the hard-case suite. A solver holds the passes at the
//! states where a relaxation or the next Hessian pass follows: the trial point of a line search
//! before its segments are relaxed (gradients), and its last point (Hessians); on the built-in
//! example the run took about 10 % less CPU for the same bits. The parallel path reads and holds
//! blocks as the serial one does (it decides which blocks are held, and records the others, in
//! block order before it evaluates them on the pool), so the two make the same evaluations and
//! give the same bits.

use crate::error::SolveError;
use crate::Problem;

/// Blocks per leaf task in the parallel evaluation.
const PAR_LEAF: usize = 128;

/// CSC pattern of the upper triangle (row ≤ column) of a symmetric `n × n` matrix, with sorted
/// row indices and every diagonal entry present.
#[derive(Debug, Clone, PartialEq)]
pub struct SparsePattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    diag: Vec<usize>,
}

impl SparsePattern {
    /// Builds the pattern from per-column row lists (`rows[j]` = rows `i ≤ j` of column `j`).
    /// Diagonals are added, rows sorted and deduplicated.
    fn from_columns(mut rows: Vec<Vec<usize>>) -> Self {
        let n = rows.len();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut diag = Vec::with_capacity(n);
        col_ptr.push(0);
        for (j, r) in rows.iter_mut().enumerate() {
            r.push(j);
            r.sort_unstable();
            r.dedup();
            row_idx.extend_from_slice(r);
            diag.push(row_idx.len() - 1); // the diagonal is the largest row of an upper column
            col_ptr.push(row_idx.len());
        }
        Self {
            n,
            col_ptr,
            row_idx,
            diag,
        }
    }

    /// The pattern of the blocks `dofs[dof_ptr[b]..dof_ptr[b + 1]]` over `n` unknowns, with
    /// `count[j]` the upper entries they give column `j` (repeats included) plus one for its
    /// diagonal: every column's rows in one flat array, then sorted and deduplicated in place
    /// (the same pattern as [`from_columns`](Self::from_columns) of the per-column lists, without
    /// a list per column).
    fn from_blocks(n: usize, dofs: &[usize], dof_ptr: &[usize], count: &[usize]) -> Self {
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for &c in count {
            start.push(start.last().copied().unwrap_or(0) + c);
        }
        let mut rows = vec![0usize; start[n]];
        let mut fill: Vec<usize> = start[..n].to_vec();
        for (j, f) in fill.iter_mut().enumerate() {
            rows[*f] = j;
            *f += 1;
        }
        for b in 0..dof_ptr.len().saturating_sub(1) {
            let bd = &dofs[dof_ptr[b]..dof_ptr[b + 1]];
            for &gj in bd {
                for &gi in bd {
                    if gi < gj {
                        rows[fill[gj]] = gi;
                        fill[gj] += 1;
                    }
                }
            }
        }
        drop(fill);
        // Sorted and deduplicated column by column, compacted towards the front (a column's
        // kept rows never start after its own slice, so the copy reads before it writes over).
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut diag = Vec::with_capacity(n);
        col_ptr.push(0);
        let mut w = 0;
        for j in 0..n {
            rows[start[j]..start[j + 1]].sort_unstable();
            let mut last = usize::MAX;
            for r in start[j]..start[j + 1] {
                let i = rows[r];
                if i != last {
                    rows[w] = i;
                    w += 1;
                    last = i;
                }
            }
            diag.push(w - 1); // the diagonal is the largest row of an upper column
            col_ptr.push(w);
        }
        rows.truncate(w);
        rows.shrink_to_fit();
        Self {
            n,
            col_ptr,
            row_idx: rows,
            diag,
        }
    }

    /// Builds the pattern of a dense symmetric `n × n` matrix (used by tests and references).
    pub fn dense(n: usize) -> Self {
        Self::from_columns((0..n).map(|j| (0..j).collect()).collect())
    }

    /// Matrix dimension `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries (upper triangle including the diagonal).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Column pointers, length `n + 1`.
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row indices, sorted within each column, length `nnz`.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// Position of the diagonal entry of each column in the values array, length `n`.
    pub fn diag(&self) -> &[usize] {
        &self.diag
    }

    /// Position of entry `(i, j)` (either order) in the values array, if it is in the pattern.
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        if c >= self.n {
            return None;
        }
        let lo = self.col_ptr[c];
        let hi = self.col_ptr[c + 1];
        self.row_idx[lo..hi].binary_search(&r).ok().map(|p| lo + p)
    }

    /// `y = A x` for the symmetric matrix whose upper triangle is `values`.
    ///
    /// Lengths must match (`values.len() == nnz`, `x.len() == y.len() == n`); otherwise
    /// [`SolveError::Length`].
    pub fn sym_matvec(&self, values: &[f64], x: &[f64], y: &mut [f64]) -> Result<(), SolveError> {
        check_len("values", self.nnz(), values.len())?;
        check_len("x", self.n, x.len())?;
        check_len("y", self.n, y.len())?;
        y.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..self.n {
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[p];
                let a = values[p];
                y[i] += a * x[j];
                if i != j {
                    y[j] += a * x[i];
                }
            }
        }
        Ok(())
    }

    /// The full symmetric matrix as a dense column-major `n × n` array (for tests and small
    /// references; allocates `n²`).
    pub fn to_dense(&self, values: &[f64]) -> Result<Vec<f64>, SolveError> {
        check_len("values", self.nnz(), values.len())?;
        let n = self.n;
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[p];
                a[i + j * n] = values[p];
                a[j + i * n] = values[p];
            }
        }
        Ok(a)
    }
}

pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), SolveError> {
    if expected == found {
        Ok(())
    } else {
        Err(SolveError::Length {
            what,
            expected,
            found,
        })
    }
}

/// Per-block values: energies (one per block), gradients (laid out as the block dofs) and
/// Hessians (each block's `k × k`, column-major, at `hess_ptr[b]`).
#[derive(Debug, Clone, Default)]
struct BlockValues {
    energy: Vec<f64>,
    grad: Vec<f64>,
    hess: Vec<f64>,
}

impl BlockValues {
    fn allocate(&mut self, n_blocks: usize, n_grad: usize, n_hess: usize) {
        if self.energy.len() != n_blocks {
            self.energy = vec![0.0; n_blocks];
            self.grad = vec![0.0; n_grad];
            self.hess = vec![0.0; n_hess];
        }
    }
}

/// What a block holds (`Assembler::held`): nothing, its energy and gradient, or those and its
/// Hessian.
const NOTHING: u8 = 0;
const GRADIENT: u8 = 1;
const HESSIAN: u8 = 2;

/// What an energy or gradient pass with block reuse keeps of the blocks it evaluates
/// ([`Assembler::energy_gradient_holding`]), for a later pass at a state where most blocks are
/// unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Energy and gradient (for an energy or gradient pass to come; a Hessian pass evaluates
    /// the block again).
    Gradients,
    /// Energy, gradient and Hessian (for any pass to come, a Hessian pass included); costs a
    /// Hessian evaluation of every block the pass evaluates.
    Hessians,
}

/// What an assembly pass evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Want {
    Energy,
    Gradient,
    Hessian,
}

/// How a reading pass takes a block ([`Assembler::take`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Take {
    /// From its held values.
    Held,
    /// Evaluated into its held buffers, held as given.
    Holding(Hold),
    /// Evaluated, not held.
    Plain,
}

impl Want {
    /// Whether a pass of this kind computes the gradients and the Hessians of its blocks.
    fn parts(self) -> [bool; 2] {
        [self != Want::Energy, self == Want::Hessian]
    }
}

/// Energy of an assembly pass: the sum `Σ_b E_b` and the sum of magnitudes `Σ_b |E_b|` (an
/// estimate of the round-off scale of the sum, used by line searches).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergySum {
    /// `Σ_b E_b`.
    pub total: f64,
    /// `Σ_b |E_b|`.
    pub magnitude: f64,
}

/// Builds and refills the sparse Hessian, the gradient and the energy of a [`Problem`].
///
/// Created once per problem topology ([`Assembler::new`]); all buffers live inside, so an
/// assembly allocates nothing. The assembled quantities are the *internal* ones of the problem,
/// `E = Σ_b E_b`, `g = ∂E/∂x`, `K = ∂²E/∂x²` (upper triangle); external forces and prescribed
/// unknowns are applied by [`System`](crate::System).
#[derive(Debug, Clone)]
pub struct Assembler {
    pattern: SparsePattern,
    n_blocks: usize,
    dof_ptr: Vec<usize>,
    dofs: Vec<usize>,
    hess_ptr: Vec<usize>,
    /// The stored (upper-triangle) entries of each block's local Hessian, in local order:
    /// `stored_local[q]` (column-major local index) goes to `stored_pos[q]` of the values, for
    /// `q` in `stored_ptr[b]..stored_ptr[b + 1]`: the block → non-zero scatter map.
    stored_ptr: Vec<usize>,
    stored_local: Vec<u32>,
    stored_pos: Vec<usize>,
    local_grad: Vec<f64>,
    local_hess: Vec<f64>,
    parallel: bool,
    /// The parallel path's per-block results of the current pass (of the blocks it evaluates
    /// without holding them, with reuse).
    scratch: BlockValues,
    reuse: bool,
    /// Per block with `reuse`: what `held_values` holds of it, computed from the unknowns
    /// `block_x` (laid out as `dofs`): [`NOTHING`], [`GRADIENT`] (energy and gradient) or
    /// [`HESSIAN`] (with the Hessian too). Apart from `scratch`, so that a parallel energy or
    /// gradient pass does not overwrite them.
    held: Vec<u8>,
    held_values: BlockValues,
    block_x: Vec<f64>,
    /// Per block: whether this pass evaluates it (reuse only).
    stale: Vec<bool>,
    evaluated: u64,
    reused: u64,
}

impl Assembler {
    /// Builds the pattern and the scatter map from the problem's `block_dofs`.
    ///
    /// Errors: a block that names an unknown outside `0..n_dofs` or the same unknown twice.
    pub fn new(problem: &dyn Problem) -> Result<Self, SolveError> {
        let n = problem.n_dofs();
        let nb = problem.n_blocks();
        let mut dof_ptr = Vec::with_capacity(nb + 1);
        let mut dofs = Vec::new();
        let mut hess_ptr = Vec::with_capacity(nb + 1);
        dof_ptr.push(0);
        hess_ptr.push(0);
        let mut seen = vec![usize::MAX; n];
        // Per column, the number of upper entries the blocks give (repeats included) and its
        // diagonal: the pattern is filled in one flat array, with no list per column.
        let mut count = vec![1usize; n];
        let mut kmax = 0;
        for b in 0..nb {
            let bd = problem.block_dofs(b);
            for &d in bd {
                if d >= n {
                    return Err(SolveError::DofOutOfRange {
                        block: b,
                        dof: d,
                        n_dofs: n,
                    });
                }
                if seen[d] == b {
                    return Err(SolveError::RepeatedDof { block: b, dof: d });
                }
                seen[d] = b;
            }
            for &gj in bd {
                count[gj] += bd.iter().filter(|&&gi| gi < gj).count();
            }
            dofs.extend_from_slice(bd);
            dof_ptr.push(dofs.len());
            hess_ptr.push(hess_ptr[b] + bd.len() * bd.len());
            kmax = kmax.max(bd.len());
        }
        let pattern = SparsePattern::from_blocks(n, &dofs, &dof_ptr, &count);
        // The stored entries (row ≤ column, present by construction) of each block's local
        // Hessian, which is column-major: local entry (a, c) at a + c k.
        let mut stored_ptr = Vec::with_capacity(nb + 1);
        let mut stored_local = Vec::new();
        let mut stored_pos = Vec::new();
        stored_ptr.push(0);
        for b in 0..nb {
            let bd = &dofs[dof_ptr[b]..dof_ptr[b + 1]];
            let k = bd.len();
            for (c, &gc) in bd.iter().enumerate() {
                for (a, &ga) in bd.iter().enumerate() {
                    if let Some(p) = (ga <= gc).then(|| pattern.find(ga, gc)).flatten() {
                        stored_local.push((a + c * k) as u32);
                        stored_pos.push(p);
                    }
                }
            }
            stored_ptr.push(stored_pos.len());
        }
        Ok(Self {
            pattern,
            n_blocks: nb,
            dof_ptr,
            dofs,
            hess_ptr,
            stored_ptr,
            stored_local,
            stored_pos,
            local_grad: vec![0.0; kmax],
            local_hess: vec![0.0; kmax * kmax],
            parallel: false,
            scratch: BlockValues::default(),
            reuse: false,
            held: Vec::new(),
            held_values: BlockValues::default(),
            block_x: Vec::new(),
            stale: Vec::new(),
            evaluated: 0,
            reused: 0,
        })
    }

    /// The pattern of the Hessian's upper triangle.
    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }

    /// Number of unknowns.
    pub fn n_dofs(&self) -> usize {
        self.pattern.n
    }

    /// Number of blocks.
    pub fn n_blocks(&self) -> usize {
        self.n_blocks
    }

    /// Whether blocks are evaluated in parallel.
    pub fn is_parallel(&self) -> bool {
        self.parallel
    }

    /// Switches parallel block evaluation on or off. Switching on allocates the per-block
    /// buffers (once); results are bit-identical to the serial path.
    pub fn set_parallel(&mut self, on: bool) {
        self.parallel = on;
        if on {
            let (nb, ng, nh) = (self.n_blocks, self.dofs.len(), self.hess_ptr[self.n_blocks]);
            self.scratch.allocate(nb, ng, nh);
        }
    }

    /// Switches block reuse on or off (see the module docs); either way every block's held
    /// values are forgotten, so reuse never reaches across a switch. Switching on allocates the
    /// per-block buffers (once): about `Σ_b (k_b² + 2 k_b + 1)` values, as many again as
    /// parallel evaluation holds. Hessian passes ([`assemble`](Self::assemble)) and the
    /// holding passes write held blocks; energy and gradient passes read them. Results
    /// are bit-identical with and without reuse, provided the problem is not
    /// changed while reuse is on; whoever switches it on (a solver, for one solve) must switch
    /// it off before the problem may change.
    pub fn set_reuse(&mut self, on: bool) {
        self.reuse = on;
        if on {
            let (nb, ng, nh) = (self.n_blocks, self.dofs.len(), self.hess_ptr[self.n_blocks]);
            self.held_values.allocate(nb, ng, nh);
            if self.held.len() != self.n_blocks {
                self.held = vec![NOTHING; self.n_blocks];
                self.block_x = vec![0.0; self.dofs.len()];
                self.stale = vec![true; self.n_blocks];
            }
        }
        self.held.iter_mut().for_each(|h| *h = NOTHING);
    }

    /// Whether block reuse is on.
    pub fn is_reuse(&self) -> bool {
        self.reuse
    }

    /// Block evaluations made and reused since the assembler was built: `(evaluated, reused)`.
    pub fn block_counts(&self) -> (u64, u64) {
        (self.evaluated, self.reused)
    }

    fn check(&self, problem: &dyn Problem, x: &[f64]) -> Result<(), SolveError> {
        if problem.n_dofs() != self.pattern.n || problem.n_blocks() != self.n_blocks {
            return Err(SolveError::ProblemChanged {
                n_dofs: problem.n_dofs(),
                n_blocks: problem.n_blocks(),
                pattern_dofs: self.pattern.n,
                pattern_blocks: self.n_blocks,
            });
        }
        check_len("x", self.pattern.n, x.len())
    }

    /// Energy only: `Σ_b E_b(x)` (for line searches).
    pub fn energy(&mut self, problem: &dyn Problem, x: &[f64]) -> Result<EnergySum, SolveError> {
        self.check(problem, x)?;
        Ok(self.run(problem, x, Want::Energy, None, None, None))
    }

    /// [`energy`](Self::energy), and with reuse on, every block not held at `x` is evaluated
    /// with its gradient and Hessian and held: for a state whose Hessian pass is likely to
    /// follow (the last point of a line search's trial), which then evaluates only the blocks
    /// that changed in between. Without reuse, the same as [`energy`](Self::energy).
    pub fn energy_holding(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
    ) -> Result<EnergySum, SolveError> {
        self.check(problem, x)?;
        Ok(self.run(problem, x, Want::Energy, Some(Hold::Hessians), None, None))
    }

    /// Energy and gradient: writes `∂E/∂x` into `grad` (length `n`, overwritten).
    pub fn energy_gradient(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        grad: &mut [f64],
    ) -> Result<EnergySum, SolveError> {
        self.check(problem, x)?;
        check_len("grad", self.pattern.n, grad.len())?;
        Ok(self.run(problem, x, Want::Gradient, None, Some(grad), None))
    }

    /// [`energy_gradient`](Self::energy_gradient), holding what `hold` says of the blocks it
    /// evaluates (with reuse on; otherwise the plain pass): with
    /// [`Hold::Hessians`] as [`energy_holding`](Self::energy_holding) does, with
    /// [`Hold::Gradients`] only their energies and gradients, for a gradient pass to come at a
    /// state where a few blocks changed (a trial point before its local relaxation).
    pub fn energy_gradient_holding(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        grad: &mut [f64],
        hold: Hold,
    ) -> Result<EnergySum, SolveError> {
        self.check(problem, x)?;
        check_len("grad", self.pattern.n, grad.len())?;
        Ok(self.run(problem, x, Want::Gradient, Some(hold), Some(grad), None))
    }

    /// Energy, gradient and Hessian in one pass: writes `∂E/∂x` into `grad` (length `n`) and the
    /// upper triangle of `∂²E/∂x²` into `values` (length `pattern().nnz()`), both overwritten.
    pub fn assemble(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        grad: &mut [f64],
        values: &mut [f64],
    ) -> Result<EnergySum, SolveError> {
        self.check(problem, x)?;
        check_len("grad", self.pattern.n, grad.len())?;
        check_len("values", self.pattern.nnz(), values.len())?;
        Ok(self.run(
            problem,
            x,
            Want::Hessian,
            Some(Hold::Hessians),
            Some(grad),
            Some(values),
        ))
    }

    fn run(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        want: Want,
        hold: Option<Hold>,
        mut grad: Option<&mut [f64]>,
        mut values: Option<&mut [f64]>,
    ) -> EnergySum {
        if let Some(g) = grad.as_deref_mut() {
            g.iter_mut().for_each(|v| *v = 0.0);
        }
        if let Some(v) = values.as_deref_mut() {
            v.iter_mut().for_each(|v| *v = 0.0);
        }
        let mut sum = EnergySum::default();
        if self.reuse && want == Want::Hessian {
            if self.parallel && self.n_blocks > PAR_LEAF {
                self.mark_stale(x);
                self.par_eval_blocks(problem, x, true, true, [true, true]);
                self.scatter_blocks(&self.held_values, &mut sum, grad, values);
            } else {
                self.run_reusing(problem, x, &mut sum, grad, values);
            }
        } else if self.reuse && !(self.parallel && self.n_blocks > PAR_LEAF) {
            self.run_reading(problem, x, hold, &mut sum, grad);
        } else if self.reuse {
            self.par_run_reading(problem, x, want, hold, &mut sum, grad);
        } else if self.parallel && self.n_blocks > PAR_LEAF {
            self.par_eval_blocks(problem, x, false, false, want.parts());
            self.evaluated += self.n_blocks as u64;
            self.scatter_blocks(&self.scratch, &mut sum, grad, values);
        } else {
            for b in 0..self.n_blocks {
                let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
                let k = d1 - d0;
                let lg = &mut self.local_grad[..k];
                let lh = &mut self.local_hess[..k * k];
                let e = match want {
                    Want::Energy => problem.eval_block(b, x, None, None),
                    Want::Gradient => {
                        lg.iter_mut().for_each(|v| *v = 0.0);
                        problem.eval_block(b, x, Some(lg), None)
                    }
                    Want::Hessian => {
                        lg.iter_mut().for_each(|v| *v = 0.0);
                        lh.iter_mut().for_each(|v| *v = 0.0);
                        problem.eval_block(b, x, Some(lg), Some(lh))
                    }
                };
                self.evaluated += 1;
                sum.total += e;
                sum.magnitude += e.abs();
                if let Some(g) = grad.as_deref_mut() {
                    for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                        g[d] += self.local_grad[a];
                    }
                }
                if let Some(v) = values.as_deref_mut() {
                    self.add_hessian(b, &self.local_hess, v);
                }
            }
        }
        sum
    }

    /// Evaluates the blocks on the rayon pool (with `only_stale`, those that `stale` marks) into
    /// `held_values` (`into_held`) or `scratch`, with their gradients and Hessians as asked.
    fn par_eval_blocks(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        into_held: bool,
        only_stale: bool,
        [with_grad, with_hess]: [bool; 2],
    ) {
        let Self {
            n_blocks,
            dof_ptr,
            hess_ptr,
            scratch,
            held_values,
            stale,
            ..
        } = self;
        let BlockValues { energy, grad, hess } = if into_held { held_values } else { scratch };
        let stale = only_stale.then_some(&stale[..]);
        par_eval(
            problem,
            x,
            0,
            *n_blocks,
            dof_ptr,
            hess_ptr,
            stale,
            energy,
            with_grad.then_some(&mut grad[..]),
            with_hess.then_some(&mut hess[..]),
        );
    }

    /// Whether block `b` holds its Hessian-pass values at `x` (unknowns compared bit for bit, so
    /// that `-0.0` and `0.0` differ); if not, records `x` as the state it is about to be
    /// evaluated at, with its Hessian.
    fn hold(&mut self, b: usize, x: &[f64]) -> bool {
        let fresh = self.held_at(b, x, HESSIAN);
        if fresh {
            self.reused += 1;
        } else {
            self.record(b, x, HESSIAN);
        }
        fresh
    }

    /// Records that block `b` is about to be evaluated at `x` into its held buffers, keeping
    /// `what` (counted as an evaluation).
    fn record(&mut self, b: usize, x: &[f64], what: u8) {
        let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
        self.evaluated += 1;
        for (&d, v) in self.dofs[d0..d1].iter().zip(&mut self.block_x[d0..d1]) {
            *v = x[d];
        }
        self.held[b] = what;
    }

    /// Whether block `b` holds at least `what` at `x` (recording nothing).
    fn held_at(&self, b: usize, x: &[f64], what: u8) -> bool {
        let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
        self.held[b] >= what
            && self.dofs[d0..d1]
                .iter()
                .zip(&self.block_x[d0..d1])
                .all(|(&d, v)| x[d].to_bits() == v.to_bits())
    }

    /// The serial energy or gradient pass (`grad` given) with reuse: a block held at `x` adds its
    /// held values; another is evaluated, with `hold` into its held buffers (with its Hessian
    /// for [`Hold::Hessians`]), else into scratch without its Hessian. A block's energy and
    /// gradient do not depend on whether its Hessian is asked for ([`Problem::eval_block`]), so
    /// the sums are bit-identical to a pass without reuse.
    fn run_reading(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        hold: Option<Hold>,
        sum: &mut EnergySum,
        mut grad: Option<&mut [f64]>,
    ) {
        let with_grad = grad.is_some();
        for b in 0..self.n_blocks {
            let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
            let take = self.take(b, x, hold);
            let e = if take == Take::Held {
                if let Some(g) = grad.as_deref_mut() {
                    for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                        g[d] += self.held_values.grad[d0 + a];
                    }
                }
                self.held_values.energy[b]
            } else if let Take::Holding(hold) = take {
                let with_hess = hold == Hold::Hessians;
                let (h0, h1) = (self.hess_ptr[b], self.hess_ptr[b + 1]);
                let held = &mut self.held_values;
                let g = &mut held.grad[d0..d1];
                g.iter_mut().for_each(|v| *v = 0.0);
                let e = if with_hess {
                    let h = &mut held.hess[h0..h1];
                    h.iter_mut().for_each(|v| *v = 0.0);
                    problem.eval_block(b, x, Some(g), Some(h))
                } else {
                    problem.eval_block(b, x, Some(g), None)
                };
                held.energy[b] = e;
                if let Some(gr) = grad.as_deref_mut() {
                    for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                        gr[d] += held.grad[d0 + a];
                    }
                }
                e
            } else {
                let lg = &mut self.local_grad[..d1 - d0];
                let e = if with_grad {
                    lg.iter_mut().for_each(|v| *v = 0.0);
                    problem.eval_block(b, x, Some(lg), None)
                } else {
                    problem.eval_block(b, x, None, None)
                };
                if let Some(g) = grad.as_deref_mut() {
                    for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                        g[d] += self.local_grad[a];
                    }
                }
                e
            };
            sum.total += e;
            sum.magnitude += e.abs();
        }
    }

    /// [`run_reading`](Self::run_reading) with the evaluations on the rayon pool: which blocks
    /// are held at `x` (and, with `hold`, the recording of the others) is decided first, in
    /// block order; the blocks not held are evaluated in parallel, into their held buffers with
    /// `hold`, else into `scratch`; the sums are then taken in block order from whichever buffer
    /// has each block. The same evaluations, counts and bits as the serial pass.
    fn par_run_reading(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        want: Want,
        hold: Option<Hold>,
        sum: &mut EnergySum,
        mut grad: Option<&mut [f64]>,
    ) {
        for b in 0..self.n_blocks {
            self.stale[b] = self.take(b, x, hold) != Take::Held;
        }
        let parts = match hold {
            Some(h) => [true, h == Hold::Hessians],
            None => [want == Want::Gradient, false],
        };
        self.par_eval_blocks(problem, x, hold.is_some(), true, parts);
        let own = if hold.is_some() {
            &self.held_values
        } else {
            &self.scratch
        };
        for b in 0..self.n_blocks {
            let vals = if self.stale[b] {
                own
            } else {
                &self.held_values
            };
            let e = vals.energy[b];
            sum.total += e;
            sum.magnitude += e.abs();
            if let Some(g) = grad.as_deref_mut() {
                let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
                for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                    g[d] += vals.grad[d0 + a];
                }
            }
        }
    }

    /// How an energy or gradient pass with reuse takes block `b` at `x`, counted: from its held
    /// values, or evaluated and held as `hold` says (recorded here), or evaluated plainly. The
    /// one decision of [`run_reading`](Self::run_reading) and
    /// [`par_run_reading`](Self::par_run_reading).
    fn take(&mut self, b: usize, x: &[f64], hold: Option<Hold>) -> Take {
        if self.held_at(b, x, GRADIENT) {
            self.reused += 1;
            Take::Held
        } else if let Some(h) = hold {
            let level = if h == Hold::Hessians {
                HESSIAN
            } else {
                GRADIENT
            };
            self.record(b, x, level);
            Take::Holding(h)
        } else {
            self.evaluated += 1;
            Take::Plain
        }
    }

    /// Adds the stored entries of block `b`'s local Hessian `h` (column-major, from its first
    /// entry) into `values`, in local order.
    #[inline]
    fn add_hessian(&self, b: usize, h: &[f64], values: &mut [f64]) {
        let (q0, q1) = (self.stored_ptr[b], self.stored_ptr[b + 1]);
        for (&l, &p) in self.stored_local[q0..q1]
            .iter()
            .zip(&self.stored_pos[q0..q1])
        {
            values[p] += h[l as usize];
        }
    }

    /// Marks in `stale` the blocks that a Hessian pass at `x` must evaluate.
    fn mark_stale(&mut self, x: &[f64]) {
        for b in 0..self.n_blocks {
            self.stale[b] = !self.hold(b, x);
        }
    }

    /// The serial Hessian pass with reuse, in one sweep over the blocks: each is evaluated into
    /// its buffers unless it holds its values at `x`, then added in block order.
    fn run_reusing(
        &mut self,
        problem: &dyn Problem,
        x: &[f64],
        sum: &mut EnergySum,
        mut grad: Option<&mut [f64]>,
        mut values: Option<&mut [f64]>,
    ) {
        for b in 0..self.n_blocks {
            let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
            let (h0, h1) = (self.hess_ptr[b], self.hess_ptr[b + 1]);
            if !self.hold(b, x) {
                let held = &mut self.held_values;
                let g = &mut held.grad[d0..d1];
                let h = &mut held.hess[h0..h1];
                g.iter_mut().for_each(|v| *v = 0.0);
                h.iter_mut().for_each(|v| *v = 0.0);
                held.energy[b] = problem.eval_block(b, x, Some(g), Some(h));
            }
            let held = &self.held_values;
            let e = held.energy[b];
            sum.total += e;
            sum.magnitude += e.abs();
            if let Some(g) = grad.as_deref_mut() {
                for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                    g[d] += held.grad[d0 + a];
                }
            }
            if let Some(v) = values.as_deref_mut() {
                self.add_hessian(b, &held.hess[h0..h1], v);
            }
        }
    }

    /// Sums the per-block buffers into the energy, `grad` and `values`, in block order (the
    /// order of the serial path, so the sums are bit-identical to it).
    fn scatter_blocks(
        &self,
        vals: &BlockValues,
        sum: &mut EnergySum,
        mut grad: Option<&mut [f64]>,
        mut values: Option<&mut [f64]>,
    ) {
        for b in 0..self.n_blocks {
            let e = vals.energy[b];
            sum.total += e;
            sum.magnitude += e.abs();
            let (d0, d1) = (self.dof_ptr[b], self.dof_ptr[b + 1]);
            if let Some(g) = grad.as_deref_mut() {
                for (a, &d) in self.dofs[d0..d1].iter().enumerate() {
                    g[d] += vals.grad[d0 + a];
                }
            }
            if let Some(v) = values.as_deref_mut() {
                let (h0, h1) = (self.hess_ptr[b], self.hess_ptr[b + 1]);
                self.add_hessian(b, &vals.hess[h0..h1], v);
            }
        }
    }
}

/// Evaluates blocks `lo..hi` into the per-block buffers, splitting recursively with
/// `rayon::join` (no allocation, deterministic placement); with `stale`, only the blocks it
/// marks.
#[allow(clippy::too_many_arguments)]
fn par_eval(
    problem: &dyn Problem,
    x: &[f64],
    lo: usize,
    hi: usize,
    dof_ptr: &[usize],
    hess_ptr: &[usize],
    stale: Option<&[bool]>,
    energy: &mut [f64],
    grad: Option<&mut [f64]>,
    hess: Option<&mut [f64]>,
) {
    if hi - lo <= PAR_LEAF {
        let mut grad = grad;
        let mut hess = hess;
        for b in lo..hi {
            if stale.is_some_and(|s| !s[b]) {
                continue;
            }
            let g = grad.as_deref_mut().map(|g| {
                let s = &mut g[dof_ptr[b] - dof_ptr[lo]..dof_ptr[b + 1] - dof_ptr[lo]];
                s.iter_mut().for_each(|v| *v = 0.0);
                s
            });
            let h = hess.as_deref_mut().map(|h| {
                let s = &mut h[hess_ptr[b] - hess_ptr[lo]..hess_ptr[b + 1] - hess_ptr[lo]];
                s.iter_mut().for_each(|v| *v = 0.0);
                s
            });
            energy[b - lo] = problem.eval_block(b, x, g, h);
        }
        return;
    }
    let mid = lo + (hi - lo) / 2;
    let (e0, e1) = energy.split_at_mut(mid - lo);
    let (g0, g1) = match grad {
        Some(g) => {
            let (a, b) = g.split_at_mut(dof_ptr[mid] - dof_ptr[lo]);
            (Some(a), Some(b))
        }
        None => (None, None),
    };
    let (h0, h1) = match hess {
        Some(h) => {
            let (a, b) = h.split_at_mut(hess_ptr[mid] - hess_ptr[lo]);
            (Some(a), Some(b))
        }
        None => (None, None),
    };
    rayon::join(
        || par_eval(problem, x, lo, mid, dof_ptr, hess_ptr, stale, e0, g0, h0),
        || par_eval(problem, x, mid, hi, dof_ptr, hess_ptr, stale, e1, g1, h1),
    );
}
