//! Linear solvers for the symmetric tangent system `K Δx = b`.
//!
//! A [`LinearSolver`] analyses a [`SparsePattern`] once (fill-reducing ordering and symbolic
//! factorisation), then factorises new values and solves as often as needed without
//! re-analysing. The values are the upper triangle of the symmetric matrix in the pattern's
//! order. The faer solvers also permute the pattern once: a factorisation scatters the values
//! into the permuted matrix through a precomputed map and calls faer's numeric kernel on it,
//! instead of faer permuting the matrix anew on every call. For the simplicial `LLᵀ` kernel
//! (faer's choice for the sparse factors of networks) it runs faer's own arithmetic with each
//! row's elimination reach found once at analysis (`simplicial.rs`): the same factor bit
//! for bit, about a quarter faster on the built-in example's tangent. Implementations:
//! - [`FaerLlt`]: faer's sparse Cholesky `LLᵀ` (AMD ordering by default, see [`FillOrdering`];
//!   simplicial or supernodal chosen by faer, or by [`FaerLlt::with_kernel`]). Fails with [`LinearError::NotPositiveDefinite`]
//!   naming the global equation whose pivot was not positive — this is how the Newton solver
//!   detects an indefinite tangent — and with [`LinearError::Singular`] when a pivot is positive
//!   but negligible against its diagonal entry (a mechanism; see
//!   [`FaerLlt::with_pivot_tolerance`]).
//! - [`FaerLdlt`]: faer's sparse `LDLᵀ` without pivoting, for symmetric indefinite tangents.
//! - [`DenseReference`]: a dense `LLᵀ` (or partially pivoted `LU`) written out plainly, for
//!   tests; `O(n³)`.

use crate::assembly::SparsePattern;
use crate::error::{check_linear_len, LinearError};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::supernodal::{self, SupernodalLltRef};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, simplicial, CholeskySymbolicParams, LdltRef, LltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Default relative pivot tolerance of [`FaerLlt`]: see [`FaerLlt::with_pivot_tolerance`].
///
/// 1e-14, about 45 ε. In the Jacobi-scaled matrix (unit diagonal) a pivot is `1 − Σ_k L_jk²`,
/// computed with an error of a few ε: a zero-energy mode (a floating cluster, a free hinge)
/// leaves a pivot at that noise level, while a stiff but regular system leaves the ratio of its
/// softest to its stiffest coupled stiffness — a crosslink pair 1.2e-6 L apart at l_b = 1e-2
/// (transverse stiffness 12 EI/h³ ≈ 7e14 EA/L beside O(10) of its neighbours) gives a ratio the
/// earlier 1e-12 called singular (Newton then shifted in nearly every iteration and took
/// thousands of them). That is the edge of `f64`: at 1.5e-6 L the same network gives a negative
/// pivot under either tolerance. The merge distance (1e-4 L) and the mesh floor at l_b keep
/// generated networks far from it.
pub const DEFAULT_PIVOT_TOL: f64 = 1e-14;

/// Fill-reducing ordering of the symbolic analysis of [`FaerLlt`] and [`FaerLdlt`]: the
/// orderings faer 0.24 offers for a symmetric matrix (`SymmetricOrdering`). It changes the fill
/// of the factor and so the cost of every factorisation, not the solution beyond round-off.
///
/// The default, [`FillOrdering::Amd`], was chosen from measurements on the shear-curve networks
/// (`cargo run --release -p mikado-workspace --example scaling`, `docs/scaling.md`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum FillOrdering {
    /// faer's approximate minimum degree with its default control: rows of degree above
    /// `10 √n` are ordered last as dense, aggressive absorption on. The default.
    #[default]
    Amd,
    /// Approximate minimum degree with explicit control: a row counts as dense when its degree
    /// exceeds `dense · √n` (`dense` > 0, `f64::INFINITY` for never); `aggressive` turns
    /// aggressive absorption of elements on or off.
    AmdWith {
        /// Dense-row threshold in units of `√n`.
        dense: f64,
        /// Aggressive absorption.
        aggressive: bool,
    },
    /// No reordering: the unknowns' own order (for comparison; fills badly on most networks).
    Natural,
}

/// Analyse once, factorise values, solve. Object safe; implementations are `Send` so that a
/// simulation can move to another thread.
pub trait LinearSolver: Send {
    /// Analyses the pattern: ordering and symbolic factorisation. Called once per topology.
    fn analyse(&mut self, pattern: &SparsePattern) -> Result<(), LinearError>;

    /// Numerically factorises the matrix whose upper-triangle values (in the analysed pattern's
    /// order) are `values`.
    fn factorise(&mut self, values: &[f64]) -> Result<(), LinearError>;

    /// Numerically factorises `S A S + shift · I`, `S = diag(scale)`, where `values` are the
    /// upper-triangle values of `A` in the order of `pattern` (the analysed one): the same as
    /// factorising the values `values[q] · scale[i] · scale[j]` of each entry `(i, j)`, plus
    /// `shift` on the diagonal, computed in that order. The default forms them in `work`
    /// (length `pattern.nnz()`) and calls [`factorise`](Self::factorise); a solver that copies
    /// the values anyway may scale them in that copy (the faer solvers do), bit for bit the same.
    fn factorise_scaled(
        &mut self,
        pattern: &SparsePattern,
        values: &[f64],
        scale: &[f64],
        shift: f64,
        work: &mut [f64],
    ) -> Result<(), LinearError> {
        check_linear_len("values", pattern.nnz(), values.len())?;
        check_linear_len("work", pattern.nnz(), work.len())?;
        check_linear_len("scale", pattern.n(), scale.len())?;
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        for j in 0..pattern.n() {
            let sj = scale[j];
            for q in cp[j]..cp[j + 1] {
                work[q] = values[q] * scale[ri[q]] * sj;
            }
        }
        if shift != 0.0 {
            for &q in pattern.diag() {
                work[q] += shift;
            }
        }
        self.factorise(work)
    }

    /// Solves `A y = rhs` with the last factorisation, overwriting `rhs` with `y`.
    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearError>;

    /// Whether a successful factorisation proves the matrix positive definite (true for
    /// Cholesky `LLᵀ`). The Newton solver uses this to decide whether a descent check is needed.
    fn proves_positive_definite(&self) -> bool;

    /// A short name for reports ("faer-llt", …).
    fn name(&self) -> &'static str;
}

/// Which of faer's two Cholesky kernels a faer-backed solver uses for the analysed pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum CholeskyKernel {
    /// faer's own choice from the flop count per factor entry (the default): simplicial for
    /// the sparse factors of networks and frames, supernodal for dense ones.
    #[default]
    Auto,
    /// The simplicial (up-looking, column by column) kernel.
    Simplicial,
    /// The supernodal (blocked, dense kernels on groups of columns) kernel.
    Supernodal,
}

/// Kind of factorisation of a faer-backed solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Llt,
    Ldlt,
}

/// State shared by the two faer-backed solvers.
struct FaerCore {
    kind: Kind,
    par: Par,
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: Option<SymbolicCholesky<usize>>,
    /// The fill-reducing permutation applied once: the pattern of `P A Pᵀ` in the triangle the
    /// chosen kernel reads (upper for simplicial, lower for supernodal), and for each entry of
    /// the input values its position there, so that a factorisation scatters the values in one
    /// pass instead of faer re-permuting the matrix (counting, sorting) every time.
    /// Checked once here (sorted rows), so that a factorisation does not check it again.
    perm_pattern: Option<SymbolicSparseColMat<usize>>,
    /// `perm_source[k]`: the input value position that goes to position `k` of `perm_values`.
    perm_source: Vec<usize>,
    /// The input row and column of `perm_source[k]` (for [`FaerCore::factorise_scaled`]).
    perm_source_row: Vec<usize>,
    perm_source_col: Vec<usize>,
    /// `perm_diag[j]`: the position in `perm_values` of the diagonal of permuted column `j`.
    perm_diag: Vec<usize>,
    perm_values: Vec<f64>,
    l_values: Vec<f64>,
    buffer: MemBuffer,
    factorised: bool,
    diag: Vec<usize>,
    pivot_tol: f64,
    ordering: FillOrdering,
    kernel: CholeskyKernel,
    /// For the simplicial `LLᵀ` kernel: the rows' elimination reaches, computed once, and the
    /// scratch of [`crate::simplicial::factorise`].
    reach: Option<crate::simplicial::Reach>,
    x_scratch: Vec<f64>,
    next_scratch: Vec<usize>,
    /// The permuted right-hand side of [`crate::simplicial::solve`].
    solve_scratch: Vec<f64>,
}

/// The failed pivot of a faer `LLᵀ` factorisation.
fn llt_pivot(e: faer::linalg::cholesky::llt::factor::LltError) -> usize {
    let faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } = e;
    index
}

/// The failed pivot of a faer `LDLᵀ` factorisation.
fn ldlt_pivot(e: faer::linalg::cholesky::ldlt::factor::LdltError) -> usize {
    let faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } = e;
    index
}

impl std::fmt::Debug for FaerCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaerCore")
            .field("kind", &self.kind)
            .field("n", &self.n)
            .field("nnz", &self.row_idx.len())
            .field("l_nnz", &self.l_values.len())
            .field("factorised", &self.factorised)
            .finish()
    }
}

impl FaerCore {
    fn new(kind: Kind, par: Par) -> Self {
        Self {
            kind,
            par,
            n: 0,
            col_ptr: Vec::new(),
            row_idx: Vec::new(),
            symbolic: None,
            perm_pattern: None,
            perm_source: Vec::new(),
            perm_source_row: Vec::new(),
            perm_source_col: Vec::new(),
            perm_diag: Vec::new(),
            perm_values: Vec::new(),
            l_values: Vec::new(),
            buffer: MemBuffer::new(StackReq::EMPTY),
            factorised: false,
            diag: Vec::new(),
            pivot_tol: DEFAULT_PIVOT_TOL,
            ordering: FillOrdering::Amd,
            kernel: CholeskyKernel::Auto,
            reach: None,
            x_scratch: Vec::new(),
            next_scratch: Vec::new(),
            solve_scratch: Vec::new(),
        }
    }

    fn analyse(&mut self, pattern: &SparsePattern) -> Result<(), LinearError> {
        self.n = pattern.n();
        self.col_ptr = pattern.col_ptr().to_vec();
        self.row_idx = pattern.row_idx().to_vec();
        self.diag = pattern.diag().to_vec();
        let a = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let mut params = CholeskySymbolicParams::default();
        let ordering = match self.ordering {
            FillOrdering::Amd => SymmetricOrdering::Amd,
            FillOrdering::AmdWith { dense, aggressive } => {
                if dense.is_nan() || dense <= 0.0 {
                    return Err(LinearError::InvalidOption {
                        option: "AMD dense-row threshold",
                        value: dense,
                        allowed: "> 0 (inf for never)",
                    });
                }
                params.amd_params = faer::sparse::linalg::amd::Control { dense, aggressive };
                SymmetricOrdering::Amd
            }
            FillOrdering::Natural => SymmetricOrdering::Identity,
        };
        params.supernodal_flop_ratio_threshold = match self.kernel {
            CholeskyKernel::Auto => SupernodalThreshold::AUTO,
            CholeskyKernel::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
            CholeskyKernel::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
        };
        let symbolic = factorize_symbolic_cholesky(a, Side::Upper, ordering, params)
            .map_err(|e| LinearError::Backend(format!("{e:?}")))?;
        let fact = match self.kind {
            Kind::Llt => {
                symbolic.factorize_numeric_llt_scratch::<f64>(self.par, Default::default())
            }
            Kind::Ldlt => {
                symbolic.factorize_numeric_ldlt_scratch::<f64>(self.par, Default::default())
            }
        };
        let req = fact.or(symbolic.solve_in_place_scratch::<f64>(1, self.par));
        self.buffer = MemBuffer::new(req);
        self.l_values = vec![0.0; symbolic.len_val()];
        self.permute_pattern(&symbolic);
        self.reach = None;
        if let (Kind::Llt, SymbolicCholeskyRaw::Simplicial(l), Some(a)) =
            (self.kind, symbolic.raw(), self.perm_pattern.as_ref())
        {
            self.reach = Some(crate::simplicial::Reach::new(
                a.col_ptr(),
                a.row_idx(),
                l.col_ptr(),
                l.row_idx(),
            ));
            self.x_scratch = vec![0.0; self.n];
            self.solve_scratch = vec![0.0; self.n];
            self.next_scratch = vec![0; self.n];
        }
        self.symbolic = Some(symbolic);
        self.factorised = false;
        Ok(())
    }

    /// Builds the permuted pattern `perm_pattern`, the map `perm_source` from its value
    /// positions to the input's (a gather: the writes of a factorisation's copy run in order) and
    /// the positions `perm_diag` of its diagonal (in column order, so that the pivot check reads
    /// them in order). faer's `P A Pᵀ` puts the original entry `(i, j)` at
    /// `(inv[i], inv[j])` (`inv` the inverse permutation, `fwd[new] = old`); the simplicial
    /// kernel reads the upper triangle, the supernodal one the lower. Within a column the
    /// entries keep the order in which faer's own `permute_self_adjoint_to_unsorted` (which
    /// `SymbolicCholesky::factorize_numeric_llt` calls every time) places them — input columns
    /// in turn, rows in input order, unsorted — because the simplicial kernel's elimination
    /// reach, hence the order of its updates and their round-off, follows that order: the
    /// factor is bit-identical to faer's own path.
    fn permute_pattern(&mut self, symbolic: &SymbolicCholesky<usize>) {
        let n = self.n;
        let lower = matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_));
        let identity: Vec<usize>;
        let inv: &[usize] = match symbolic.perm() {
            Some(p) => p.arrays().1,
            None => {
                identity = (0..n).collect();
                &identity
            }
        };
        let place = |i: usize, j: usize| {
            let (a, b) = (inv[i], inv[j]);
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            if lower {
                (hi, lo)
            } else {
                (lo, hi)
            }
        };
        let nnz = self.row_idx.len();
        let mut count = vec![0usize; n + 1];
        for j in 0..n {
            for q in self.col_ptr[j]..self.col_ptr[j + 1] {
                count[place(self.row_idx[q], j).1 + 1] += 1;
            }
        }
        for c in 0..n {
            count[c + 1] += count[c];
        }
        let mut next = count[..n].to_vec();
        let mut entries = vec![(0usize, 0usize); nnz];
        for j in 0..n {
            for q in self.col_ptr[j]..self.col_ptr[j + 1] {
                let (r, c) = place(self.row_idx[q], j);
                entries[next[c]] = (r, q);
                next[c] += 1;
            }
        }
        self.perm_source = entries.iter().map(|&(_, q)| q).collect();
        let mut col_of = vec![0usize; nnz];
        for j in 0..n {
            col_of[self.col_ptr[j]..self.col_ptr[j + 1]].fill(j);
        }
        self.perm_source_row = self.perm_source.iter().map(|&q| self.row_idx[q]).collect();
        self.perm_source_col = self.perm_source.iter().map(|&q| col_of[q]).collect();
        let mut target = vec![0; nnz];
        for (k, &(_, q)) in entries.iter().enumerate() {
            target[q] = k;
        }
        let fwd: Vec<usize> = match symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..n).collect(),
        };
        self.perm_diag = fwd.iter().map(|&e| target[self.diag[e]]).collect();
        let rows = entries.iter().map(|&(r, _)| r).collect();
        self.perm_pattern = Some(SymbolicSparseColMat::new_unsorted_checked(
            n, n, count, None, rows,
        ));
        self.perm_values = vec![0.0; nnz];
    }

    /// Maps a pivot index reported by faer back to the global equation. faer 0.24 reports the
    /// failed column of the *permuted* matrix, 1-based from the simplicial kernel and 0-based
    /// from the supernodal one (checked by the tests with a single negative diagonal entry).
    fn unpermute(symbolic: &SymbolicCholesky<usize>, index: usize) -> usize {
        let index = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(_) => index.saturating_sub(1),
            SymbolicCholeskyRaw::Supernodal(_) => index,
        };
        match symbolic.perm() {
            Some(p) => p.arrays().0.get(index).copied().unwrap_or(index),
            None => index,
        }
    }

    fn factorise(&mut self, values: &[f64]) -> Result<(), LinearError> {
        self.factorised = false;
        if self.symbolic.is_none() {
            return Err(LinearError::NotReady { missing: "analyse" });
        }
        check_linear_len("values", self.row_idx.len(), values.len())?;
        let mut finite = true;
        for (p, &q) in self.perm_values.iter_mut().zip(&self.perm_source) {
            let v = values[q];
            finite &= v.is_finite();
            *p = v;
        }
        if !finite {
            let index = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(LinearError::NonFinite { index });
        }
        self.factorise_permuted()
    }

    /// [`LinearSolver::factorise_scaled`] with the scaling done in the copy into the permuted
    /// values: each `values[q] · scale[i] · scale[j]` (plus `shift` on the diagonal) is formed
    /// exactly as the default forms it, so the factor is the same bit for bit.
    fn factorise_scaled(
        &mut self,
        values: &[f64],
        scale: &[f64],
        shift: f64,
    ) -> Result<(), LinearError> {
        self.factorised = false;
        if self.symbolic.is_none() {
            return Err(LinearError::NotReady { missing: "analyse" });
        }
        check_linear_len("values", self.row_idx.len(), values.len())?;
        check_linear_len("scale", self.n, scale.len())?;
        // The first non-finite scaled value in the input's order, as `factorise` names it.
        let mut first_bad = usize::MAX;
        for (k, p) in self.perm_values.iter_mut().enumerate() {
            let (q, i, j) = (
                self.perm_source[k],
                self.perm_source_row[k],
                self.perm_source_col[k],
            );
            let mut v = values[q] * scale[i] * scale[j];
            if i == j && shift != 0.0 {
                v += shift;
            }
            if !v.is_finite() {
                first_bad = first_bad.min(q);
            }
            *p = v;
        }
        if first_bad != usize::MAX {
            return Err(LinearError::NonFinite { index: first_bad });
        }
        self.factorise_permuted()
    }

    /// The numeric factorisation of `perm_values` (filled by the caller).
    fn factorise_permuted(&mut self) -> Result<(), LinearError> {
        let symbolic = self
            .symbolic
            .as_ref()
            .ok_or(LinearError::NotReady { missing: "analyse" })?;
        let sym = self
            .perm_pattern
            .as_ref()
            .ok_or(LinearError::NotReady { missing: "analyse" })?;
        let a = SparseColMatRef::new(sym.as_ref(), &self.perm_values);
        let stack = MemStack::new(&mut self.buffer);
        // One of faer's numeric kernels on `a` into the factor's values, with its default
        // regularisation (none), and its failure as the failed pivot (faer's 1-based index).
        macro_rules! faer_kernel {
            ($m:ident :: $f:ident, $reg:ident, $pivot:ident, $($rest:expr),+) => {
                $m::$f::<usize, f64>(&mut self.l_values, a, $reg::default(), $($rest),+)
                    .err()
                    .map($pivot)
            };
        }
        let failed = match (self.kind, symbolic.raw(), self.reach.as_ref()) {
            (Kind::Llt, SymbolicCholeskyRaw::Simplicial(s), Some(reach)) => {
                // faer's kernel with the reaches computed once (bit-identical factor).
                crate::simplicial::factorise(
                    reach,
                    sym.col_ptr(),
                    sym.row_idx(),
                    &self.perm_values,
                    s.col_ptr(),
                    s.row_idx(),
                    &mut self.l_values,
                    &mut self.x_scratch,
                    &mut self.next_scratch,
                )
                .err()
            }
            (Kind::Llt, SymbolicCholeskyRaw::Simplicial(s), None) => faer_kernel!(
                simplicial::factorize_simplicial_numeric_llt,
                LltRegularization,
                llt_pivot,
                s,
                stack
            ),
            (Kind::Llt, SymbolicCholeskyRaw::Supernodal(s), _) => faer_kernel!(
                supernodal::factorize_supernodal_numeric_llt,
                LltRegularization,
                llt_pivot,
                s,
                self.par,
                stack,
                Default::default()
            ),
            (Kind::Ldlt, SymbolicCholeskyRaw::Simplicial(s), _) => faer_kernel!(
                simplicial::factorize_simplicial_numeric_ldlt,
                LdltRegularization,
                ldlt_pivot,
                s,
                stack
            ),
            (Kind::Ldlt, SymbolicCholeskyRaw::Supernodal(s), _) => faer_kernel!(
                supernodal::factorize_supernodal_numeric_ldlt,
                LdltRegularization,
                ldlt_pivot,
                s,
                self.par,
                stack,
                Default::default()
            ),
        };
        if let Some(index) = failed {
            let equation = Self::unpermute(symbolic, index);
            return Err(match self.kind {
                Kind::Llt => LinearError::NotPositiveDefinite { equation },
                Kind::Ldlt => LinearError::Singular { equation },
            });
        }
        if self.kind == Kind::Llt && self.pivot_tol > 0.0 {
            if let Some((ratio, equation)) = self.min_pivot_ratio() {
                if ratio.is_nan() || ratio < self.pivot_tol {
                    return Err(LinearError::Singular { equation });
                }
            }
        }
        self.factorised = true;
        Ok(())
    }

    /// Smallest `pivot_j / A_jj` over all equations of the last `LLᵀ` factorisation (pivot =
    /// `L_jj²`), with the global equation where it occurs.
    fn min_pivot_ratio(&self) -> Option<(f64, usize)> {
        let symbolic = self.symbolic.as_ref()?;
        let fwd: Option<&[usize]> = symbolic.perm().map(|p| p.arrays().0);
        let orig = |j: usize| fwd.and_then(|f| f.get(j).copied()).unwrap_or(j);
        // The smallest ratio in permuted order, its equation mapped back once at the end: the
        // diagonal (`perm_diag`, increasing) and the factor's columns are both read in order.
        let mut best: Option<(f64, usize)> = None;
        let mut visit = |j: usize, ljj: f64| {
            let ajj = self.perm_values[self.perm_diag[j]];
            if ajj > 0.0 {
                let r = ljj * ljj / ajj;
                if best.is_none_or(|(b, _)| r < b) {
                    best = Some((r, j));
                }
            }
        };
        match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let cp = sym.col_ptr();
                for j in 0..self.n {
                    visit(j, self.l_values[cp[j]]);
                }
            }
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let l = SupernodalLltRef::new(sym, &self.l_values);
                for sn in 0..sym.n_supernodes() {
                    let node = l.supernode(sn);
                    let m = node.val();
                    for i in 0..m.ncols() {
                        visit(node.start() + i, m[(i, i)]);
                    }
                }
            }
        }
        best.map(|(r, j)| (r, orig(j)))
    }

    fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        let symbolic = self
            .symbolic
            .as_ref()
            .ok_or(LinearError::NotReady { missing: "analyse" })?;
        if !self.factorised {
            return Err(LinearError::NotReady {
                missing: "factorise",
            });
        }
        check_linear_len("rhs", self.n, rhs.len())?;
        let n = self.n;
        if let (Kind::Llt, SymbolicCholeskyRaw::Simplicial(s), Some(_), Some(perm)) = (
            self.kind,
            symbolic.raw(),
            self.reach.as_ref(),
            symbolic.perm(),
        ) {
            // faer's simplicial solve with plain slices (bit-identical solution).
            let (fwd, inv) = perm.arrays();
            self.solve_scratch.resize(n, 0.0);
            crate::simplicial::solve(
                s.col_ptr(),
                s.row_idx(),
                &self.l_values,
                fwd,
                inv,
                rhs,
                &mut self.solve_scratch,
            );
            return Ok(());
        }
        let rhs_mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.buffer);
        match self.kind {
            Kind::Llt => LltRef::new(symbolic, &self.l_values).solve_in_place_with_conj(
                Conj::No,
                rhs_mat,
                self.par,
                stack,
            ),
            Kind::Ldlt => LdltRef::new(symbolic, &self.l_values).solve_in_place_with_conj(
                Conj::No,
                rhs_mat,
                self.par,
                stack,
            ),
        }
        Ok(())
    }
}

/// faer sparse Cholesky `LLᵀ` with the symbolic factorisation computed once in
/// [`analyse`](LinearSolver::analyse) and all scratch memory allocated there.
#[derive(Debug)]
pub struct FaerLlt {
    core: FaerCore,
}

impl FaerLlt {
    /// Sequential factorisation (deterministic, the default).
    pub fn new() -> Self {
        Self {
            core: FaerCore::new(Kind::Llt, Par::Seq),
        }
    }

    /// Factorisation parallelised with faer's [`Par`] (e.g. `Par::rayon(0)` for all threads).
    pub fn with_par(par: Par) -> Self {
        Self {
            core: FaerCore::new(Kind::Llt, par),
        }
    }

    /// Number of stored entries of the factor `L` (after `analyse`).
    pub fn factor_nnz(&self) -> usize {
        self.core.l_values.len()
    }

    /// The values of the factor of the last factorisation (tests).
    #[cfg(test)]
    pub(crate) fn factor_values(&self) -> &[f64] {
        &self.core.l_values
    }

    /// Makes the analysed solver factorise with faer's own simplicial kernel, which finds the
    /// reaches at every call (tests: the reference of [`crate::simplicial`]).
    #[cfg(test)]
    pub(crate) fn use_faer_simplicial(&mut self) {
        self.core.reach = None;
    }

    /// Sets the fill-reducing ordering of the next [`analyse`](LinearSolver::analyse)
    /// \[[`FillOrdering::Amd`]\].
    pub fn with_ordering(mut self, ordering: FillOrdering) -> Self {
        self.core.ordering = ordering;
        self
    }

    /// Sets the relative pivot tolerance \[[`DEFAULT_PIVOT_TOL`] = 1e-14\]: a factorisation in
    /// which some pivot `L_jj²` is smaller than `tol · A_jj` is rejected as
    /// [`LinearError::Singular`] naming that equation — a mechanism (zero-energy mode) rather
    /// than a stiff-but-regular system, which would give round-off-sized pivots and huge
    /// increments. `0` disables the check.
    pub fn with_pivot_tolerance(mut self, tol: f64) -> Self {
        self.core.pivot_tol = if tol.is_finite() && tol > 0.0 {
            tol
        } else {
            0.0
        };
        self
    }

    /// Chooses faer's Cholesky kernel \[[`CholeskyKernel::Auto`]\]; takes effect at the next
    /// [`analyse`](LinearSolver::analyse).
    pub fn with_kernel(mut self, kernel: CholeskyKernel) -> Self {
        self.core.kernel = kernel;
        self
    }

    /// Whether faer chose its supernodal (blocked) kernel for the analysed pattern.
    pub fn is_supernodal(&self) -> bool {
        matches!(
            self.core.symbolic.as_ref().map(|s| s.raw()),
            Some(SymbolicCholeskyRaw::Supernodal(_))
        )
    }
}

/// `Default` and the [`LinearSolver`] impl of a faer wrapper holding a `FaerCore` in `core`:
/// every call goes to the core; `$pd` says whether a successful factorisation proves the matrix
/// positive definite.
macro_rules! faer_linear_solver {
    ($ty:ident, $name:literal, $pd:literal) => {
        impl Default for $ty {
            fn default() -> Self {
                Self::new()
            }
        }

        impl LinearSolver for $ty {
            fn analyse(&mut self, pattern: &SparsePattern) -> Result<(), LinearError> {
                self.core.analyse(pattern)
            }
            fn factorise(&mut self, values: &[f64]) -> Result<(), LinearError> {
                self.core.factorise(values)
            }
            fn factorise_scaled(
                &mut self,
                pattern: &SparsePattern,
                values: &[f64],
                scale: &[f64],
                shift: f64,
                _work: &mut [f64],
            ) -> Result<(), LinearError> {
                check_linear_len("pattern", self.core.row_idx.len(), pattern.nnz())?;
                self.core.factorise_scaled(values, scale, shift)
            }
            fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
                self.core.solve(rhs)
            }
            fn proves_positive_definite(&self) -> bool {
                $pd
            }
            fn name(&self) -> &'static str {
                $name
            }
        }
    };
}

faer_linear_solver!(FaerLlt, "faer-llt", true);

/// faer sparse `LDLᵀ` (no pivoting) for symmetric indefinite matrices; symbolic factorisation
/// reused. A zero pivot is reported as [`LinearError::Singular`].
#[derive(Debug)]
pub struct FaerLdlt {
    core: FaerCore,
}

impl FaerLdlt {
    /// Sequential factorisation.
    pub fn new() -> Self {
        Self {
            core: FaerCore::new(Kind::Ldlt, Par::Seq),
        }
    }

    /// Factorisation parallelised with faer's [`Par`].
    pub fn with_par(par: Par) -> Self {
        Self {
            core: FaerCore::new(Kind::Ldlt, par),
        }
    }
}

faer_linear_solver!(FaerLdlt, "faer-ldlt", false);

/// Which dense factorisation [`DenseReference`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DenseKind {
    /// Cholesky `LLᵀ`, natural order; reports the first non-positive pivot.
    Llt,
    /// `LU` with partial (row) pivoting; reports a zero pivot.
    Lu,
}

/// A plain dense reference solver for tests (`O(n³)` factorisation, `O(n²)` memory).
#[derive(Debug, Clone)]
pub struct DenseReference {
    kind: DenseKind,
    pattern: Option<SparsePattern>,
    a: Vec<f64>,
    piv: Vec<usize>,
    factorised: bool,
}

impl DenseReference {
    /// A dense reference of the given kind.
    pub fn new(kind: DenseKind) -> Self {
        Self {
            kind,
            pattern: None,
            a: Vec::new(),
            piv: Vec::new(),
            factorised: false,
        }
    }
}

impl LinearSolver for DenseReference {
    fn analyse(&mut self, pattern: &SparsePattern) -> Result<(), LinearError> {
        let n = pattern.n();
        self.pattern = Some(pattern.clone());
        self.a = vec![0.0; n * n];
        self.piv = (0..n).collect();
        self.factorised = false;
        Ok(())
    }

    fn factorise(&mut self, values: &[f64]) -> Result<(), LinearError> {
        self.factorised = false;
        let pattern = self
            .pattern
            .as_ref()
            .ok_or(LinearError::NotReady { missing: "analyse" })?;
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(LinearError::NonFinite { index });
        }
        let dense = pattern.to_dense(values).map_err(|_| LinearError::Length {
            what: "values",
            expected: pattern.nnz(),
            found: values.len(),
        })?;
        let n = pattern.n();
        self.a.copy_from_slice(&dense);
        let a = &mut self.a;
        match self.kind {
            DenseKind::Llt => {
                // Column-major, lower triangle: a[i + j n] = L_ij.
                for j in 0..n {
                    let mut d = a[j + j * n];
                    for k in 0..j {
                        d -= a[j + k * n] * a[j + k * n];
                    }
                    if d.is_nan() || d <= 0.0 {
                        return Err(LinearError::NotPositiveDefinite { equation: j });
                    }
                    let d = d.sqrt();
                    a[j + j * n] = d;
                    for i in j + 1..n {
                        let mut s = a[i + j * n];
                        for k in 0..j {
                            s -= a[i + k * n] * a[j + k * n];
                        }
                        a[i + j * n] = s / d;
                    }
                }
            }
            DenseKind::Lu => {
                for p in self.piv.iter_mut().enumerate() {
                    *p.1 = p.0;
                }
                for k in 0..n {
                    let (mut best, mut arg) = (0.0_f64, k);
                    for i in k..n {
                        if a[i + k * n].abs() > best {
                            best = a[i + k * n].abs();
                            arg = i;
                        }
                    }
                    if best == 0.0 {
                        return Err(LinearError::Singular { equation: k });
                    }
                    if arg != k {
                        for j in 0..n {
                            a.swap(k + j * n, arg + j * n);
                        }
                        self.piv.swap(k, arg);
                    }
                    let pivot = a[k + k * n];
                    for i in k + 1..n {
                        a[i + k * n] /= pivot;
                    }
                    for j in k + 1..n {
                        let akj = a[k + j * n];
                        if akj != 0.0 {
                            for i in k + 1..n {
                                a[i + j * n] -= a[i + k * n] * akj;
                            }
                        }
                    }
                }
            }
        }
        self.factorised = true;
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        let n = self.piv.len();
        if !self.factorised {
            return Err(LinearError::NotReady {
                missing: "factorise",
            });
        }
        check_linear_len("rhs", n, rhs.len())?;
        let a = &self.a;
        match self.kind {
            DenseKind::Llt => {
                for i in 0..n {
                    let mut s = rhs[i];
                    for k in 0..i {
                        s -= a[i + k * n] * rhs[k];
                    }
                    rhs[i] = s / a[i + i * n];
                }
                for i in (0..n).rev() {
                    let mut s = rhs[i];
                    for k in i + 1..n {
                        s -= a[k + i * n] * rhs[k];
                    }
                    rhs[i] = s / a[i + i * n];
                }
            }
            DenseKind::Lu => {
                let b: Vec<f64> = self.piv.iter().map(|&p| rhs[p]).collect();
                rhs.copy_from_slice(&b);
                for i in 0..n {
                    let mut s = rhs[i];
                    for k in 0..i {
                        s -= a[i + k * n] * rhs[k];
                    }
                    rhs[i] = s;
                }
                for i in (0..n).rev() {
                    let mut s = rhs[i];
                    for k in i + 1..n {
                        s -= a[i + k * n] * rhs[k];
                    }
                    rhs[i] = s / a[i + i * n];
                }
            }
        }
        Ok(())
    }

    fn proves_positive_definite(&self) -> bool {
        self.kind == DenseKind::Llt
    }

    fn name(&self) -> &'static str {
        match self.kind {
            DenseKind::Llt => "dense-llt",
            DenseKind::Lu => "dense-lu",
        }
    }
}
