//! Rotation-aware retraction of Newton trial points ([`mikado_solve::Problem::retract`]).
//!
//! A Newton step `Δ` is linear in the displacements, so an element whose chord it turns by
//! `Δψ` is also stretched, by `l (√(1+Δψ²) − 1) ≈ l Δψ²/2`: at `EA ≫ EI/l²` (l_b ≪ L) that
//! spurious stretch dominates the energy of the trial point as soon as a soft mode turns stiff
//! segments by more than a few degrees, and the line search has to cut the step to a fraction
//! of what the quadratic model asked for (observed: α ≈ 0.1 for tens of iterations while a
//! cluster slides after an instability).
//!
//! The retraction keeps the step's rotations and stretches but applies them exactly: every
//! element chord `c` becomes `c* = (l + Δl)(cos Δψ t + sin Δψ n)` with `Δl = t·Δc` and
//! `Δψ = n·Δc / l` the linearised stretch and rotation of its straight-line change `Δc`, and the
//! free translational unknowns are then moved by the least-squares fit
//! `min Σ_e w_e |c_e(x) − c*_e|²`, `w_e = 1/l0_e` (the axial stiffnesses over `EA`). The
//! normal matrix `L = Σ_e w_e B_eᵀB_e` of that fit is constant (the chords are linear in the
//! unknowns), so it is assembled and factorised once per set of free unknowns; a retraction is
//! one right-hand side and one back-substitution. A rigid rotation of a cluster is reproduced
//! exactly; rotations rotate the nodal rotation unknowns additively as before.

use mikado_solve::{Assembler, FaerLlt, LinearSolver, Problem, Slot};

/// One element's chord as a linear function of the unknowns: `c = d0 + Σ_j (ax_j, ay_j) x_j`.
#[derive(Clone, Debug, Default)]
pub(crate) struct ChordMap {
    /// `(unknown, ax, ay)`; the dependent macro DOF of a constraint is left out (held at its
    /// trial value).
    pub(crate) terms: Vec<(usize, f64, f64)>,
}

/// The normal matrix `L` of the fit, as a [`Problem`] so that the crate's assembler builds its
/// pattern and values: one block per element over its free chord unknowns, with Hessian
/// `w (a aᵀ + b bᵀ)`.
struct Normal<'a> {
    n: usize,
    blocks: Vec<Vec<usize>>,
    coefs: Vec<Vec<(f64, f64)>>,
    weights: &'a [f64],
}

impl Problem for Normal<'_> {
    fn n_dofs(&self) -> usize {
        self.n
    }
    fn n_blocks(&self) -> usize {
        self.blocks.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.blocks[b]
    }
    fn eval_block(&self, b: usize, _x: &[f64], grad: Slot<'_>, hess: Slot<'_>) -> f64 {
        let c = &self.coefs[b];
        let k = c.len();
        if let Some(g) = grad {
            g.iter_mut().for_each(|v| *v = 0.0);
        }
        if let Some(h) = hess {
            let w = self.weights[b];
            for j in 0..k {
                for i in 0..k {
                    h[i + j * k] = w * (c[i].0 * c[j].0 + c[i].1 * c[j].1);
                }
            }
        }
        0.0
    }
}

/// The factorised fit for one set of free unknowns.
pub(crate) struct Retraction {
    free: Vec<bool>,
    solver: FaerLlt,
    rhs: Vec<f64>,
}

impl std::fmt::Debug for Retraction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Retraction")
            .field("n", &self.free.len())
            .finish()
    }
}

impl Retraction {
    /// Assembles and factorises `L` over the unknowns with `free[i]`; `None` when the
    /// factorisation fails (the retraction is then simply not used).
    ///
    /// `fixed` are further chord-like maps (the translation gaps of penalty ties) whose value the
    /// fit keeps: they enter `L` with the weights `fixed_weights` and the right-hand side with a
    /// zero target change.
    pub(crate) fn build(
        chords: &[ChordMap],
        weights: &[f64],
        fixed: &[ChordMap],
        fixed_weights: &[f64],
        free: &[bool],
    ) -> Option<Self> {
        let n = free.len();
        let mut blocks = Vec::with_capacity(chords.len() + fixed.len());
        let mut coefs = Vec::with_capacity(chords.len() + fixed.len());
        let all_weights: Vec<f64> = weights.iter().chain(fixed_weights).copied().collect();
        for c in chords.iter().chain(fixed) {
            let (b, k): (Vec<usize>, Vec<(f64, f64)>) = c
                .terms
                .iter()
                .filter(|t| t.0 < n && free[t.0])
                .map(|t| (t.0, (t.1, t.2)))
                .unzip();
            blocks.push(b);
            coefs.push(k);
        }
        let normal = Normal {
            n,
            blocks,
            coefs,
            weights: &all_weights,
        };
        let mut assembler = Assembler::new(&normal).ok()?;
        let pattern = assembler.pattern().clone();
        let mut values = vec![0.0; pattern.nnz()];
        let mut grad = vec![0.0; n];
        let x = vec![0.0; n];
        assembler
            .assemble(&normal, &x, &mut grad, &mut values)
            .ok()?;
        // Unknowns outside the fit (rotations, prescribed, unused) get a unit diagonal and a zero
        // right-hand side; a tiny relative shift keeps a free rigid translation (a fully periodic
        // cell) harmless, since the right-hand side has no component along it.
        let dmax = pattern
            .diag()
            .iter()
            .fold(0.0_f64, |m, &p| m.max(values[p].abs()));
        if !(dmax.is_finite() && dmax > 0.0) {
            return None;
        }
        for &p in pattern.diag() {
            if values[p] == 0.0 {
                values[p] = dmax;
            } else {
                values[p] += 1e-10 * dmax;
            }
        }
        let mut solver = FaerLlt::new();
        solver.analyse(&pattern).ok()?;
        solver.factorise(&values).ok()?;
        Some(Self {
            free: free.to_vec(),
            solver,
            rhs: vec![0.0; n],
        })
    }

    /// Whether this fit was built for `free`.
    pub(crate) fn matches(&self, free: &[bool]) -> bool {
        self.free == free
    }

    /// The fit's correction of a straight-line trial point: `current(e)` and `trial(e)` are
    /// element `e`'s chords at the iterate `x0` and at the trial `x`. Returns the correction of
    /// every unknown (zero outside the free chord unknowns), or `None` when the back-substitution
    /// fails or is not finite. Allocates nothing.
    pub(crate) fn correction(
        &mut self,
        chords: &[ChordMap],
        weights: &[f64],
        current: impl Fn(usize) -> [f64; 2],
        trial: impl Fn(usize) -> [f64; 2],
    ) -> Option<&[f64]> {
        self.rhs.iter_mut().for_each(|v| *v = 0.0);
        for (e, c) in chords.iter().enumerate() {
            let c0 = current(e);
            let ct = trial(e);
            let delta = rotated_chord_defect(c0, ct);
            let w = weights[e];
            for &(j, ax, ay) in &c.terms {
                if j < self.free.len() && self.free[j] {
                    self.rhs[j] += w * (ax * delta[0] + ay * delta[1]);
                }
            }
        }
        if self.solver.solve_in_place(&mut self.rhs).is_err()
            || self.rhs.iter().any(|v| !v.is_finite())
        {
            return None;
        }
        Some(&self.rhs)
    }
}

/// `c* − c_t`: how far the straight-line trial chord `ct` is from the chord `c*` that turns the
/// current chord `c0` by the linearised rotation `Δψ = n·Δc/l` and stretches it by
/// `Δl = t·Δc` exactly (`Δc = ct − c0`, `t`, `n` the unit chord and its normal). Second order
/// in `Δc`; zero for a degenerate current chord.
pub(crate) fn rotated_chord_defect(c0: [f64; 2], ct: [f64; 2]) -> [f64; 2] {
    let l = (c0[0] * c0[0] + c0[1] * c0[1]).sqrt();
    if !(l.is_finite() && l > 0.0) {
        return [0.0; 2];
    }
    let t = [c0[0] / l, c0[1] / l];
    let nrm = [-t[1], t[0]];
    let dc = [ct[0] - c0[0], ct[1] - c0[1]];
    let dl = t[0] * dc[0] + t[1] * dc[1];
    let dpsi = (nrm[0] * dc[0] + nrm[1] * dc[1]) / l;
    let (s, co) = dpsi.sin_cos();
    let lt = l + dl;
    [
        lt * (co * t[0] + s * nrm[0]) - ct[0],
        lt * (co * t[1] + s * nrm[1]) - ct[1],
    ]
}

#[cfg(test)]
mod tests {
    use super::rotated_chord_defect;

    /// A linearised rotation `Δc = φ n l` of a chord is retracted onto the exactly rotated chord
    /// (to round-off), for small and for large angles.
    #[test]
    fn linearised_rotation_becomes_exact_rotation() {
        for &(c0, phi) in &[([0.3, 0.1], 0.05), ([-0.02, 0.07], 0.8), ([1.0, 0.0], -1.3)] {
            let c0: [f64; 2] = c0;
            let ct = [c0[0] - phi * c0[1], c0[1] + phi * c0[0]];
            let d = rotated_chord_defect(c0, ct);
            let got = [ct[0] + d[0], ct[1] + d[1]];
            let (s, c) = f64::sin_cos(phi);
            let want = [c * c0[0] - s * c0[1], s * c0[0] + c * c0[1]];
            let l = c0[0].hypot(c0[1]);
            for k in 0..2 {
                assert!(
                    (got[k] - want[k]).abs() <= 1e-15 * l * 4.0,
                    "{got:?} {want:?}"
                );
            }
            // Second order: the defect is `c0 (cos φ − 1) + n l (sin φ − φ)`, O(φ²) l.
            let bound = l * ((1.0 - c).abs() + (phi - s).abs());
            assert!(d[0].hypot(d[1]) <= bound * (1.0 + 1e-12) + 1e-16);
            assert!(d[0].hypot(d[1]) >= 0.5 * l * (1.0 - c));
        }
    }

    /// A step along the chord (pure stretch) needs no retraction; a degenerate chord none either.
    #[test]
    fn stretch_and_degenerate_chords_have_no_defect() {
        let c0 = [0.3, -0.4];
        let ct = [0.3 * 1.1, -0.4 * 1.1];
        let d = rotated_chord_defect(c0, ct);
        assert!(d[0].abs() < 1e-16 && d[1].abs() < 1e-16, "{d:?}");
        assert_eq!(rotated_chord_defect([0.0, 0.0], [0.1, 0.0]), [0.0, 0.0]);
    }
}
