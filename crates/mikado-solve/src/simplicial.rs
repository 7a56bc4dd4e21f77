//! The numeric simplicial `LLᵀ` factorisation of faer 0.24
//! (`factorize_simplicial_numeric_llt`, up-looking: row `k` of `L` by a sparse triangular solve
//! over the elimination reach of column `k`), with each row's reach computed once per pattern
//! instead of at every factorisation.
//!
//! faer finds the reach of row `k` (`ereach`: the columns `j < k` with `L_kj ≠ 0`, walked up the
//! elimination tree from the entries of `A(:, k)`) anew in every numeric factorisation; on the
//! built-in example that walk and its stack copies were a quarter of the factorisation's time.
//! [`Reach::new`] records the reaches once, in faer's own order, from the permuted pattern and the
//! factor's structure, and [`factorise`] runs faer's arithmetic in faer's order on them, so the
//! factor is faer's bit for bit (checked against faer in the tests) and a failed pivot is the
//! same.

/// The elimination reach of every row of the factor, in the order of faer's `ereach`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Reach {
    ptr: Vec<usize>,
    cols: Vec<usize>,
}

impl Reach {
    /// The reaches for the upper triangle `a_col_ptr`/`a_row_idx` of the permuted matrix (rows
    /// in the order the numeric kernel reads them) and the factor structure
    /// `l_col_ptr`/`l_row_idx` (each column's diagonal first, then its rows increasing, as faer
    /// builds it).
    pub(crate) fn new(
        a_col_ptr: &[usize],
        a_row_idx: &[usize],
        l_col_ptr: &[usize],
        l_row_idx: &[usize],
    ) -> Self {
        let n = a_col_ptr.len() - 1;
        // The elimination tree: the parent of `j` is the first row below the diagonal of
        // column `j` of `L`.
        let parent: Vec<usize> = (0..n)
            .map(|j| {
                let p = l_col_ptr[j] + 1;
                if p < l_col_ptr[j + 1] {
                    l_row_idx[p]
                } else {
                    usize::MAX
                }
            })
            .collect();
        let mut visited = vec![usize::MAX; n];
        let mut stack = vec![0usize; n];
        let mut ptr = Vec::with_capacity(n + 1);
        let mut cols = Vec::with_capacity(l_row_idx.len().saturating_sub(n));
        ptr.push(0);
        for k in 0..n {
            // faer's `ereach`: each path up the tree is pushed, then moved below the paths
            // found before it; the reach is the stack from `top` on.
            let mut top = n;
            visited[k] = k;
            for &i0 in &a_row_idx[a_col_ptr[k]..a_col_ptr[k + 1]] {
                if i0 >= k {
                    continue;
                }
                let mut i = i0;
                let mut len = 0;
                while visited[i] != k {
                    stack[len] = i;
                    len += 1;
                    visited[i] = k;
                    i = parent[i];
                }
                stack.copy_within(..len, top - len);
                top -= len;
            }
            cols.extend_from_slice(&stack[top..]);
            ptr.push(cols.len());
        }
        Reach { ptr, cols }
    }
}

/// Fills `l_values` (the factor's structure `l_col_ptr`/`l_row_idx`) with the Cholesky factor of
/// the matrix whose upper triangle is `a_*` (as given to [`Reach::new`]), using the scratch `x`
/// (length `n`, all zero; left zero) and `next` (length `n`). `Err(k + 1)` for the first column
/// `k` whose pivot is not positive (faer's 1-based index).
#[allow(clippy::too_many_arguments)]
pub(crate) fn factorise(
    reach: &Reach,
    a_col_ptr: &[usize],
    a_row_idx: &[usize],
    a_values: &[f64],
    l_col_ptr: &[usize],
    l_row_idx: &[usize],
    l_values: &mut [f64],
    x: &mut [f64],
    next: &mut [usize],
) -> Result<(), usize> {
    let n = a_col_ptr.len() - 1;
    next[..n].copy_from_slice(&l_col_ptr[..n]);
    for k in 0..n {
        for q in a_col_ptr[k]..a_col_ptr[k + 1] {
            x[a_row_idx[q]] += a_values[q];
        }
        let mut d = x[k];
        x[k] = 0.0;
        for &j in &reach.cols[reach.ptr[k]..reach.ptr[k + 1]] {
            let j_start = l_col_ptr[j];
            next[j] += 1;
            let row = next[j];
            let xj = x[j];
            x[j] = 0.0;
            let lkj = xj * l_values[j_start].recip();
            for p in j_start + 1..row {
                x[l_row_idx[p]] -= l_values[p] * lkj;
            }
            d -= lkj * lkj;
            l_values[row] = lkj;
        }
        if d.is_nan() || d <= 0.0 {
            // Leave the scratch zero for the next call.
            x.iter_mut().for_each(|v| *v = 0.0);
            return Err(k + 1);
        }
        l_values[l_col_ptr[k]] = d.sqrt();
    }
    Ok(())
}

/// Solves `A y = rhs` in place with the factor of [`factorise`] of the permuted matrix
/// `P A Pᵀ = L Lᵀ`: `rhs` is gathered through `perm_fwd` (`work[i] = rhs[perm_fwd[i]]`), solved
/// with `L` and then `Lᵀ`, and scattered back through `perm_inv`. faer's simplicial solve
/// (`LltRef::solve_in_place_with_conj`) with its arithmetic in its order, so the solution is
/// faer's bit for bit (checked in the tests): the forward solve scales column `j` by the
/// reciprocal of its diagonal and updates the rows below it; the transposed solve accumulates
/// each column's products from its last row up, from zero. `work` has length `n`.
pub(crate) fn solve(
    l_col_ptr: &[usize],
    l_row_idx: &[usize],
    l_values: &[f64],
    perm_fwd: &[usize],
    perm_inv: &[usize],
    rhs: &mut [f64],
    work: &mut [f64],
) {
    let n = l_col_ptr.len() - 1;
    let work = &mut work[..n];
    for (w, &f) in work.iter_mut().zip(perm_fwd) {
        *w = rhs[f];
    }
    for j in 0..n {
        let (start, end) = (l_col_ptr[j], l_col_ptr[j + 1]);
        let xj = work[j] * l_values[start].recip();
        work[j] = xj;
        for (&i, &lij) in l_row_idx[start + 1..end]
            .iter()
            .zip(&l_values[start + 1..end])
        {
            work[i] -= lij * xj;
        }
    }
    for j in (0..n).rev() {
        let (start, end) = (l_col_ptr[j], l_col_ptr[j + 1]);
        let mut acc = 0.0;
        for (&i, &lij) in l_row_idx[start + 1..end]
            .iter()
            .zip(&l_values[start + 1..end])
            .rev()
        {
            acc += lij * work[i];
        }
        work[j] = (work[j] - acc) * l_values[start].recip();
    }
    for (r, &i) in rhs.iter_mut().zip(perm_inv) {
        *r = work[i];
    }
}
