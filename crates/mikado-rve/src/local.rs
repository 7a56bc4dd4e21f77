//! The sparse linear map `u_local = B · y` from a block's unknowns (plus, optionally, the
//! dependent macro DOF) to its local DOFs, and the scatter of a local gradient and Hessian back
//! through `Bᵀ(·)` and `Bᵀ(·)B` with the chain rule for the dependent DOF.
//!
//! Nothing here allocates after setup: local vectors live in fixed-size stack arrays.

use crate::dofmap::Source;
use crate::hooks::MacroMapValue;

/// At most 9 unknowns touch one element (`ux, uy, θ` at both ends and `U1, U2, U12`), plus one
/// column for the dependent macro DOF of a constraint.
pub(crate) const MAX_COLS: usize = 10;
/// At most 4 terms per local row (`ux_b` gets the node, `U1`, `U12`; merged duplicates).
const MAX_TERMS: usize = 4;

#[derive(Clone, Copy, Debug, Default)]
struct Term {
    col: u8,
    coef: f64,
}

/// `R` local rows, each a short list of `(column, coefficient)` terms.
#[derive(Clone, Debug)]
pub(crate) struct LocalMap<const R: usize> {
    terms: [[Term; MAX_TERMS]; R],
    n_terms: [u8; R],
    /// Number of unknown columns (the block's `k`).
    k: usize,
    /// Whether column `k` is the dependent macro DOF.
    has_dep: bool,
    /// Column of the independent macro DOF (meaningful only with `has_dep`).
    indep_col: usize,
    /// When `B` only selects (every row has no term or one term of coefficient 1, the columns
    /// all different, no dependent DOF: an element away from the periodic boundary), the
    /// column of each row ([`NO_COL`] for none), for the copy-only gather and scatter that give
    /// the same values as the general sums.
    select: Option<[u8; R]>,
}

/// No column, in [`LocalMap`]'s `select`.
const NO_COL: u8 = u8::MAX;

impl<const R: usize> LocalMap<R> {
    /// Builds the map from, per local row, its linear sources; appends the block's unknowns to
    /// `dofs`. `independent` is the unknown of the constraint's independent DOF, which joins the
    /// block whenever the dependent DOF appears in it.
    pub(crate) fn build(
        rows: &[Vec<(Source, f64)>; R],
        independent: Option<usize>,
        dofs: &mut Vec<usize>,
    ) -> LocalMap<R> {
        let mut cols: Vec<usize> = Vec::with_capacity(MAX_COLS);
        let mut has_dep = false;
        for row in rows {
            for &(s, c) in row {
                if c == 0.0 {
                    continue;
                }
                match s {
                    Source::Unknown(i) => {
                        if !cols.contains(&i) {
                            cols.push(i);
                        }
                    }
                    Source::Dependent => has_dep = true,
                }
            }
        }
        let mut indep_col = 0;
        if has_dep {
            let ind = independent.expect("a dependent macro DOF always has an independent one");
            indep_col = match cols.iter().position(|&c| c == ind) {
                Some(p) => p,
                None => {
                    cols.push(ind);
                    cols.len() - 1
                }
            };
        }
        let k = cols.len();
        assert!(
            k + usize::from(has_dep) <= MAX_COLS,
            "block has {k} unknowns, more than the element layout allows"
        );
        let mut terms = [[Term::default(); MAX_TERMS]; R];
        let mut n_terms = [0u8; R];
        for (r, row) in rows.iter().enumerate() {
            for &(s, c) in row {
                if c == 0.0 {
                    continue;
                }
                let col = match s {
                    Source::Unknown(i) => cols.iter().position(|&x| x == i).unwrap(),
                    Source::Dependent => k,
                };
                let n = usize::from(n_terms[r]);
                if let Some(t) = terms[r][..n].iter_mut().find(|t| usize::from(t.col) == col) {
                    t.coef += c;
                } else {
                    assert!(n < MAX_TERMS, "too many terms in one local row");
                    terms[r][n] = Term {
                        col: col as u8,
                        coef: c,
                    };
                    n_terms[r] += 1;
                }
            }
        }
        dofs.extend_from_slice(&cols);
        let mut select = Some([NO_COL; R]);
        let mut used = [false; MAX_COLS];
        for r in 0..R {
            match &terms[r][..usize::from(n_terms[r])] {
                [] => {}
                [t] if t.coef == 1.0 && !has_dep && !used[usize::from(t.col)] => {
                    used[usize::from(t.col)] = true;
                    if let Some(sel) = select.as_mut() {
                        sel[r] = t.col;
                    }
                }
                _ => select = None,
            }
        }
        LocalMap {
            terms,
            n_terms,
            k,
            has_dep,
            indep_col,
            select,
        }
    }

    /// Whether the block involves the dependent macro DOF.
    pub(crate) fn has_dep(&self) -> bool {
        self.has_dep
    }

    /// Local values `u = B y`, with `y = [x[dofs[0..k]], dep]`.
    #[inline]
    pub(crate) fn gather(&self, dofs: &[usize], x: &[f64], dep: f64) -> [f64; R] {
        if let Some(sel) = &self.select {
            let mut u = [0.0; R];
            for (ur, &c) in u.iter_mut().zip(sel) {
                if c != NO_COL {
                    *ur = x[dofs[usize::from(c)]];
                }
            }
            return u;
        }
        let mut y = [0.0; MAX_COLS];
        for c in 0..self.k {
            y[c] = x[dofs[c]];
        }
        if self.has_dep {
            y[self.k] = dep;
        }
        let mut u = [0.0; R];
        for r in 0..R {
            let mut s = 0.0;
            for t in &self.terms[r][..usize::from(self.n_terms[r])] {
                s += t.coef * y[usize::from(t.col)];
            }
            u[r] = s;
        }
        u
    }

    /// Writes `Bᵀ f` into `grad` and `Bᵀ K B` into `hess` (column-major `k × k`), with the chain
    /// rule for the dependent DOF (`g` its map value at the state). `kmat` is `R × R`
    /// column-major.
    #[inline]
    pub(crate) fn scatter(
        &self,
        f: &[f64],
        kmat: &[f64],
        g: MacroMapValue,
        grad: Option<&mut [f64]>,
        hess: Option<&mut [f64]>,
    ) {
        let k = self.k;
        if let Some(sel) = &self.select {
            // Every block unknown is the image of exactly one row: copies (the general sums
            // below add each value once to 0).
            if let Some(grad) = grad {
                for (r, &c) in sel.iter().enumerate() {
                    if c != NO_COL {
                        grad[usize::from(c)] = f[r];
                    }
                }
            }
            if let Some(hess) = hess {
                for (r2, &c2) in sel.iter().enumerate() {
                    if c2 == NO_COL {
                        continue;
                    }
                    for (r1, &c1) in sel.iter().enumerate() {
                        if c1 != NO_COL {
                            hess[usize::from(c1) + usize::from(c2) * k] = kmat[r1 + r2 * R];
                        }
                    }
                }
            }
            return;
        }
        let mut gy = [0.0; MAX_COLS];
        for r in 0..R {
            for t in &self.terms[r][..usize::from(self.n_terms[r])] {
                gy[usize::from(t.col)] += t.coef * f[r];
            }
        }
        if let Some(grad) = grad {
            grad[..k].copy_from_slice(&gy[..k]);
            if self.has_dep {
                grad[self.indep_col] += g.d1 * gy[k];
            }
        }
        if let Some(hess) = hess {
            let mut hy = [[0.0; MAX_COLS]; MAX_COLS];
            for r2 in 0..R {
                let t2s = &self.terms[r2][..usize::from(self.n_terms[r2])];
                for r1 in 0..R {
                    let kv = kmat[r1 + r2 * R];
                    if kv == 0.0 {
                        continue;
                    }
                    for t1 in &self.terms[r1][..usize::from(self.n_terms[r1])] {
                        let a = t1.coef * kv;
                        for t2 in t2s {
                            hy[usize::from(t1.col)][usize::from(t2.col)] += a * t2.coef;
                        }
                    }
                }
            }
            if self.has_dep {
                let (i, d) = (self.indep_col, k);
                let (hid, hdd) = (hy[i][d], hy[d][d]);
                for j in 0..k {
                    if j != i {
                        hy[i][j] += g.d1 * hy[d][j];
                        hy[j][i] = hy[i][j];
                    }
                }
                hy[i][i] += g.d1 * g.d1 * hdd + 2.0 * g.d1 * hid + g.d2 * gy[d];
            }
            for c2 in 0..k {
                for c1 in 0..k {
                    hess[c1 + c2 * k] = hy[c1][c2];
                }
            }
        }
    }
}

impl<const R: usize> LocalMap<R> {
    /// The terms `(column, coefficient)` of local row `r` (columns index the block's unknowns,
    /// column `k` the dependent macro DOF).
    pub(crate) fn row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.terms[r][..usize::from(self.n_terms[r])]
            .iter()
            .map(|t| (usize::from(t.col), t.coef))
    }

    /// The block's number of unknown columns.
    pub(crate) fn n_cols(&self) -> usize {
        self.k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_dep() -> MacroMapValue {
        MacroMapValue {
            value: 0.0,
            d1: 0.0,
            d2: 0.0,
        }
    }

    /// The copy-only path of a selecting map (an interior element: rows 0..6 from six
    /// unknowns, one row without an unknown as for a fixed DOF of the unit cell) gives exactly
    /// the values of the general `B y`, `Bᵀ f`, `Bᵀ K B` sums.
    #[test]
    fn a_selecting_map_gathers_and_scatters_as_the_general_sums() {
        let unknowns = [7usize, 3, 0, 5, 2];
        let mut rows: [Vec<(Source, f64)>; 6] = Default::default();
        for (r, &i) in unknowns.iter().enumerate() {
            rows[if r < 2 { r } else { r + 1 }].push((Source::Unknown(i), 1.0));
        }
        let mut dofs = Vec::new();
        let map = LocalMap::build(&rows, None, &mut dofs);
        assert!(map.select.is_some(), "a plain selection is detected");
        let general = LocalMap {
            select: None,
            ..map.clone()
        };
        let x: Vec<f64> = (0..8).map(|i| 0.37 * i as f64 - 1.1).collect();
        assert_eq!(map.gather(&dofs, &x, 0.0), general.gather(&dofs, &x, 0.0));
        let f: Vec<f64> = (0..6).map(|i| (i as f64).sin()).collect();
        let kmat: Vec<f64> = (0..36).map(|i| (0.1 * i as f64).cos()).collect();
        let k = map.n_cols();
        let (mut g1, mut h1) = (vec![0.0; k], vec![0.0; k * k]);
        let (mut g2, mut h2) = (vec![9.0; k], vec![9.0; k * k]);
        map.scatter(&f, &kmat, no_dep(), Some(&mut g1), Some(&mut h1));
        general.scatter(&f, &kmat, no_dep(), Some(&mut g2), Some(&mut h2));
        assert_eq!(g1, g2);
        assert_eq!(h1, h2);
    }

    /// A row with two terms (an image shift), a coefficient other than 1 or the dependent DOF
    /// keeps the general path.
    #[test]
    fn shifts_and_scaled_rows_are_not_selections() {
        let mut rows: [Vec<(Source, f64)>; 6] = Default::default();
        for (r, row) in rows.iter_mut().enumerate() {
            row.push((Source::Unknown(r), 1.0));
        }
        let mut dofs = Vec::new();
        assert!(LocalMap::build(&rows, None, &mut dofs).select.is_some());
        let mut shifted = rows.clone();
        shifted[3].push((Source::Unknown(9), 4.0));
        assert!(LocalMap::build(&shifted, None, &mut Vec::new())
            .select
            .is_none());
        let mut scaled = rows.clone();
        scaled[1][0].1 = -1.0;
        assert!(LocalMap::build(&scaled, None, &mut Vec::new())
            .select
            .is_none());
        let mut dep = rows;
        dep[4].push((Source::Dependent, 1.0));
        assert!(LocalMap::build(&dep, Some(9), &mut Vec::new())
            .select
            .is_none());
    }
}
