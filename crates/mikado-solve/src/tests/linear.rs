//! Each linear solver against the dense reference; failed pivots name their equation.

use super::problems::{bits, Mix, RandomBlocks};
use crate::{
    Assembler, CholeskyKernel, DenseKind, DenseReference, FaerLdlt, FaerLlt, FillOrdering,
    LinearError, LinearSolver, SparsePattern,
};

/// An SPD sparse matrix: the Hessian of the convex `RandomBlocks` (each block SPD).
fn spd(n: usize, nb: usize, seed: u64) -> (SparsePattern, Vec<f64>) {
    let p = RandomBlocks::new(n, nb, seed);
    let mut asm = Assembler::new(&p).unwrap();
    let mut g = vec![0.0; n];
    let mut v = vec![0.0; asm.pattern().nnz()];
    let x: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
    asm.assemble(&p, &x, &mut g, &mut v).unwrap();
    // Unknowns in no block have an empty diagonal: make it 1.
    for &q in asm.pattern().diag() {
        if v[q] == 0.0 {
            v[q] = 1.0;
        }
    }
    (asm.pattern().clone(), v)
}

fn solve_with(s: &mut dyn LinearSolver, p: &SparsePattern, v: &[f64], b: &[f64]) -> Vec<f64> {
    s.analyse(p).unwrap();
    s.factorise(v).unwrap();
    let mut y = b.to_vec();
    s.solve_in_place(&mut y).unwrap();
    y
}

fn residual(p: &SparsePattern, v: &[f64], y: &[f64], b: &[f64]) -> f64 {
    let mut ay = vec![0.0; p.n()];
    p.sym_matvec(v, y, &mut ay).unwrap();
    let bn = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    ay.iter()
        .zip(b)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
        / bn
}

#[test]
fn sparse_solvers_agree_with_dense_reference() {
    for seed in 0..4 {
        let n = 60;
        let (p, v) = spd(n, 90, seed);
        let mut r = Mix(seed + 7);
        let b: Vec<f64> = (0..n).map(|_| r.sym()).collect();
        let yd = solve_with(&mut DenseReference::new(DenseKind::Llt), &p, &v, &b);
        let yl = solve_with(&mut DenseReference::new(DenseKind::Lu), &p, &v, &b);
        let y1 = solve_with(&mut FaerLlt::new(), &p, &v, &b);
        let y2 = solve_with(&mut FaerLdlt::new(), &p, &v, &b);
        // Backward error of a stable factorisation is O(n ε ‖A‖‖y‖); 1e-10 leaves ample room
        // for the condition numbers here (diagonal shift 0.1 per block).
        for y in [&yd, &yl, &y1, &y2] {
            assert!(residual(&p, &v, y, &b) < 1e-10);
        }
        let ymax = yd.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        for i in 0..n {
            for y in [&yl, &y1, &y2] {
                assert!((y[i] - yd[i]).abs() <= 1e-8 * ymax, "entry {i}");
            }
        }
    }
}

/// Every fill-reducing ordering and kernel of `FaerLlt` gives the default's solution to
/// round-off: the ordering changes only the order of the floating-point operations.
#[test]
fn orderings_and_kernels_give_the_same_solution() {
    for seed in 0..3 {
        let n = 80;
        let (p, v) = spd(n, 130, seed);
        let mut r = Mix(seed + 11);
        let b: Vec<f64> = (0..n).map(|_| r.sym()).collect();
        let y0 = solve_with(&mut FaerLlt::new(), &p, &v, &b);
        let ymax = y0.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let orderings = [
            FillOrdering::Amd,
            FillOrdering::AmdWith {
                dense: f64::INFINITY,
                aggressive: false,
            },
            FillOrdering::AmdWith {
                dense: 1.0,
                aggressive: true,
            },
            FillOrdering::Natural,
        ];
        for o in orderings {
            for k in [
                CholeskyKernel::Auto,
                CholeskyKernel::Simplicial,
                CholeskyKernel::Supernodal,
            ] {
                let mut s = FaerLlt::new().with_ordering(o).with_kernel(k);
                let y = solve_with(&mut s, &p, &v, &b);
                match k {
                    CholeskyKernel::Simplicial => assert!(!s.is_supernodal(), "{o:?}"),
                    CholeskyKernel::Supernodal => assert!(s.is_supernodal(), "{o:?}"),
                    _ => {}
                }
                // Same tolerance and reasoning as the dense comparison above.
                assert!(residual(&p, &v, &y, &b) < 1e-10, "{o:?} {k:?}");
                for i in 0..n {
                    assert!((y[i] - y0[i]).abs() <= 1e-8 * ymax, "{o:?} {k:?} entry {i}");
                }
            }
        }
    }
}

#[test]
fn a_bad_amd_threshold_is_a_typed_error() {
    let (p, _) = spd(10, 12, 1);
    for dense in [0.0, -1.0, f64::NAN] {
        let mut s = FaerLlt::new().with_ordering(FillOrdering::AmdWith {
            dense,
            aggressive: true,
        });
        assert!(matches!(
            s.analyse(&p),
            Err(LinearError::InvalidOption { .. })
        ));
    }
}

#[test]
fn refactorisation_reuses_the_analysis() {
    let (p, v) = spd(50, 80, 3);
    let mut s = FaerLlt::new();
    s.analyse(&p).unwrap();
    for scale in [1.0, 2.0, 5.0] {
        let w: Vec<f64> = v.iter().map(|x| x * scale).collect();
        s.factorise(&w).unwrap();
        let b = vec![1.0; 50];
        let mut y = b.clone();
        s.solve_in_place(&mut y).unwrap();
        assert!(residual(&p, &w, &y, &b) < 1e-10);
    }
}

/// A block-diagonal matrix: SPD 2×2 blocks on (2i, 2i+1) except an indefinite one
/// `[[1, 2], [2, 1]]` (eigenvalues 3, −1) on unknowns (8, 9).
fn indefinite_blocks() -> (SparsePattern, Vec<f64>) {
    struct P;
    impl crate::Problem for P {
        fn n_dofs(&self) -> usize {
            16
        }
        fn n_blocks(&self) -> usize {
            8
        }
        fn block_dofs(&self, b: usize) -> &[usize] {
            const D: [[usize; 2]; 8] = [
                [0, 1],
                [2, 3],
                [4, 5],
                [6, 7],
                [8, 9],
                [10, 11],
                [12, 13],
                [14, 15],
            ];
            &D[b]
        }
        fn eval_block(
            &self,
            b: usize,
            _: &[f64],
            _: Option<&mut [f64]>,
            h: Option<&mut [f64]>,
        ) -> f64 {
            if let Some(h) = h {
                let o = if b == 4 { 2.0 } else { 0.5 };
                h.copy_from_slice(&[1.0, o, o, 1.0]);
            }
            0.0
        }
    }
    let mut asm = Assembler::new(&P).unwrap();
    let mut g = vec![0.0; 16];
    let mut v = vec![0.0; asm.pattern().nnz()];
    asm.assemble(&P, &[0.0; 16], &mut g, &mut v).unwrap();
    (asm.pattern().clone(), v)
}

#[test]
fn llt_on_indefinite_matrix_reports_the_failing_equation() {
    let (p, v) = indefinite_blocks();
    let mut s = FaerLlt::new();
    s.analyse(&p).unwrap();
    match s.factorise(&v) {
        // The pivot that fails is the second of the indefinite pair in elimination order.
        Err(LinearError::NotPositiveDefinite { equation }) => {
            assert!(equation == 8 || equation == 9, "equation {equation}")
        }
        other => panic!("expected NotPositiveDefinite, got {other:?}"),
    }
    let mut b = vec![1.0; 16];
    assert!(matches!(
        s.solve_in_place(&mut b),
        Err(LinearError::NotReady { .. })
    ));
    let mut d = DenseReference::new(DenseKind::Llt);
    d.analyse(&p).unwrap();
    assert_eq!(
        d.factorise(&v),
        Err(LinearError::NotPositiveDefinite { equation: 9 })
    );
    // A single negative diagonal entry: every ordering fails exactly there.
    let mut w = vec![0.0; p.nnz()];
    for (i, &q) in p.diag().iter().enumerate() {
        w[q] = if i == 11 { -1.0 } else { 1.0 + i as f64 };
    }
    assert_eq!(
        s.factorise(&w),
        Err(LinearError::NotPositiveDefinite { equation: 11 })
    );
    assert!(!s.is_supernodal());
    // The same on a dense pattern, where faer chooses its supernodal kernel.
    let dense = SparsePattern::dense(120);
    let mut s = FaerLlt::new();
    s.analyse(&dense).unwrap();
    assert!(s.is_supernodal());
    for bad in [0, 37, 119] {
        let mut w = vec![0.0; dense.nnz()];
        for (i, &q) in dense.diag().iter().enumerate() {
            w[q] = if i == bad { -2.0 } else { 1.0 + (i % 7) as f64 };
        }
        assert_eq!(
            s.factorise(&w),
            Err(LinearError::NotPositiveDefinite { equation: bad })
        );
    }
}

#[test]
fn ldlt_solves_an_indefinite_system() {
    let (p, v) = indefinite_blocks();
    let b: Vec<f64> = (0..16).map(|i| 1.0 + i as f64).collect();
    let y = solve_with(&mut FaerLdlt::new(), &p, &v, &b);
    let yl = solve_with(&mut DenseReference::new(DenseKind::Lu), &p, &v, &b);
    // Well conditioned (eigenvalues in [−1, 3]): agreement to round-off.
    for i in 0..16 {
        assert!((y[i] - yl[i]).abs() < 1e-12, "{i}: {} vs {}", y[i], yl[i]);
    }
    assert!(residual(&p, &v, &y, &b) < 1e-14);
}

#[test]
fn misuse_is_reported_not_panicking() {
    let (p, v) = spd(10, 10, 1);
    let mut s = FaerLlt::new();
    assert!(matches!(s.factorise(&v), Err(LinearError::NotReady { .. })));
    s.analyse(&p).unwrap();
    assert!(matches!(
        s.factorise(&v[1..]),
        Err(LinearError::Length { .. })
    ));
    let mut nan = v.clone();
    nan[3] = f64::NAN;
    assert_eq!(s.factorise(&nan), Err(LinearError::NonFinite { index: 3 }));
    s.factorise(&v).unwrap();
    let mut short = vec![0.0; 3];
    assert!(matches!(
        s.solve_in_place(&mut short),
        Err(LinearError::Length { .. })
    ));
    let mut z = vec![0.0; p.nnz()];
    z[p.diag()[0]] = 1.0;
    let mut d = DenseReference::new(DenseKind::Lu);
    d.analyse(&p).unwrap();
    assert!(matches!(d.factorise(&z), Err(LinearError::Singular { .. })));
}

#[test]
fn a_mechanism_is_reported_as_singular_with_its_equation() {
    // A free-floating chain of springs: rigid translation is a zero-energy mode, so the
    // Hessian is singular and the last pivot is round-off sized.
    use super::problems::SpringChain;
    let p = SpringChain::new(30, 1.0, 0.0);
    let mut asm = Assembler::new(&p).unwrap();
    let mut g = vec![0.0; 31];
    let mut v = vec![0.0; asm.pattern().nnz()];
    asm.assemble(&p, &[0.0; 31], &mut g, &mut v).unwrap();
    let mut s = FaerLlt::new();
    s.analyse(asm.pattern()).unwrap();
    match s.factorise(&v) {
        Err(LinearError::Singular { equation })
        | Err(LinearError::NotPositiveDefinite { equation }) => {
            assert!(equation < 31)
        }
        other => panic!("a mechanism must not factorise: {other:?}"),
    }
    // Holding one end removes the mode.
    let d0 = asm.pattern().diag()[0];
    let q01 = asm.pattern().find(0, 1).unwrap();
    v[q01] = 0.0;
    v[d0] = 1.0;
    // (Row/column 0 decoupled as System does for a prescribed unknown.)
    assert!(s.factorise(&v).is_ok());
}

/// faer's own numeric path (`SymbolicCholesky::factorize_numeric_llt`, which permutes the
/// matrix on every call) on the same symbolic analysis, then its solve.
fn faer_reference_solve(
    p: &SparsePattern,
    v: &[f64],
    b: &[f64],
    kernel: crate::CholeskyKernel,
) -> Vec<f64> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::sparse::linalg::cholesky::{
        factorize_symbolic_cholesky, CholeskySymbolicParams, SymmetricOrdering,
    };
    use faer::sparse::linalg::SupernodalThreshold;
    use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
    let n = p.n();
    let sym = SymbolicSparseColMatRef::new_checked(n, n, p.col_ptr(), None, p.row_idx());
    let threshold = match kernel {
        crate::CholeskyKernel::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
        _ => SupernodalThreshold::FORCE_SIMPLICIAL,
    };
    let symbolic = factorize_symbolic_cholesky(
        sym,
        faer::Side::Upper,
        SymmetricOrdering::Amd,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        },
    )
    .unwrap();
    let par = faer::Par::Seq;
    let req = symbolic
        .factorize_numeric_llt_scratch::<f64>(par, Default::default())
        .or(symbolic.solve_in_place_scratch::<f64>(1, par));
    let mut buf = MemBuffer::new(req);
    let mut l = vec![0.0; symbolic.len_val()];
    let llt = symbolic
        .factorize_numeric_llt::<f64>(
            &mut l,
            SparseColMatRef::new(sym, v),
            faer::Side::Upper,
            Default::default(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .unwrap();
    let mut y = b.to_vec();
    llt.solve_in_place_with_conj(
        faer::Conj::No,
        faer::MatMut::from_column_major_slice_mut(&mut y, n, 1),
        par,
        MemStack::new(&mut buf),
    );
    y
}

/// The pattern permuted once at analysis, with values scattered into it, gives the factor of
/// faer's own per-call permutation bit for bit (same entry order within each column, so the
/// same elimination order and round-off), with either kernel.
#[test]
fn the_permuted_pattern_gives_faer_s_own_factor_bit_for_bit() {
    use crate::CholeskyKernel;
    for (seed, kernel) in [
        (0, CholeskyKernel::Simplicial),
        (1, CholeskyKernel::Simplicial),
        (2, CholeskyKernel::Supernodal),
        (3, CholeskyKernel::Supernodal),
    ] {
        let n = 80;
        let (p, v) = spd(n, 150, seed);
        let mut r = Mix(seed + 11);
        let b: Vec<f64> = (0..n).map(|_| r.sym()).collect();
        let mut s = FaerLlt::new().with_kernel(kernel);
        let y = solve_with(&mut s, &p, &v, &b);
        assert_eq!(s.is_supernodal(), kernel == CholeskyKernel::Supernodal);
        assert_eq!(y, faer_reference_solve(&p, &v, &b, kernel), "{kernel:?}");
        // And a second factorisation of other values on the same analysis.
        let w: Vec<f64> = v.iter().map(|x| 2.0 * x).collect();
        s.factorise(&w).unwrap();
        let mut y2 = b.clone();
        s.solve_in_place(&mut y2).unwrap();
        assert_eq!(y2, faer_reference_solve(&p, &w, &b, kernel), "{kernel:?}");
    }
}

/// The simplicial `LLᵀ` with the reaches computed once (`crate::simplicial`) gives faer's own
/// simplicial factor and solution bit for bit, and fails at the same equation on indefinite matrices: random
/// SPD matrices, then the same with negative diagonal entries at random places (each run of the
/// kernel also leaves its scratch clean for the next).
#[test]
fn the_kept_reaches_give_faer_s_simplicial_factor_and_failures() {
    for seed in 0..6 {
        let n = 300;
        let (p, v) = spd(n, 700, seed);
        let mut ours = FaerLlt::new().with_kernel(CholeskyKernel::Simplicial);
        let mut faer = FaerLlt::new().with_kernel(CholeskyKernel::Simplicial);
        ours.analyse(&p).unwrap();
        faer.analyse(&p).unwrap();
        faer.use_faer_simplicial();
        let mut r = Mix(seed + 101);
        let mut failed = 0;
        for round in 0..8usize {
            let mut w = v.clone();
            // From round 2 on, a few diagonal entries pushed negative: indefinite.
            for _ in 0..round.saturating_sub(1) {
                let i = (r.sym().abs() * n as f64) as usize % n;
                w[p.diag()[i]] = -w[p.diag()[i]].abs() - 1.0;
            }
            let a = ours.factorise(&w);
            let b = faer.factorise(&w);
            assert_eq!(a, b, "seed {seed} round {round}");
            if a.is_ok() {
                assert_eq!(bits(ours.factor_values()), bits(faer.factor_values()));
                // The solve with plain slices (`simplicial::solve`) against faer's own.
                let rhs: Vec<f64> = (0..n).map(|_| r.sym()).collect();
                let (mut ya, mut yb) = (rhs.clone(), rhs);
                ours.solve_in_place(&mut ya).unwrap();
                faer.solve_in_place(&mut yb).unwrap();
                assert_eq!(bits(&ya), bits(&yb), "seed {seed} round {round}");
            } else {
                failed += 1;
            }
        }
        assert!(
            failed >= 5,
            "seed {seed}: {failed} indefinite rounds failed"
        );
        // Definite again after failures: the scratch was left clean.
        ours.factorise(&v).unwrap();
        faer.factorise(&v).unwrap();
        assert_eq!(bits(ours.factor_values()), bits(faer.factor_values()));
    }
}

/// The faer solvers scale the values in their own copy (`factorise_scaled`), with the factor
/// and the solution of the default (the scaled values formed first, then `factorise`) bit for
/// bit, with and without a shift, for both kernels and for `LDLᵀ`; and an indefinite matrix
/// fails at the same equation either way.
#[test]
fn scaling_in_the_solver_s_copy_gives_the_default_s_factor() {
    let n = 200;
    let (p, v) = spd(n, 500, 21);
    let mut r = Mix(22);
    let scale: Vec<f64> = (0..n).map(|_| 0.5 + r.sym().abs()).collect();
    let b: Vec<f64> = (0..n).map(|_| r.sym()).collect();
    let scaled = |v: &[f64], shift: f64| {
        let mut w = vec![0.0; p.nnz()];
        for j in 0..n {
            for q in p.col_ptr()[j]..p.col_ptr()[j + 1] {
                w[q] = v[q] * scale[p.row_idx()[q]] * scale[j];
            }
        }
        if shift != 0.0 {
            for &q in p.diag() {
                w[q] += shift;
            }
        }
        w
    };
    let mut work = vec![0.0; p.nnz()];
    for kernel in [CholeskyKernel::Simplicial, CholeskyKernel::Supernodal] {
        for shift in [0.0, 0.3] {
            let mut fused = FaerLlt::new().with_kernel(kernel);
            let mut plain = FaerLlt::new().with_kernel(kernel);
            fused.analyse(&p).unwrap();
            plain.analyse(&p).unwrap();
            fused
                .factorise_scaled(&p, &v, &scale, shift, &mut work)
                .unwrap();
            plain.factorise(&scaled(&v, shift)).unwrap();
            assert_eq!(bits(fused.factor_values()), bits(plain.factor_values()));
            let (mut y1, mut y2) = (b.clone(), b.clone());
            fused.solve_in_place(&mut y1).unwrap();
            plain.solve_in_place(&mut y2).unwrap();
            assert_eq!(bits(&y1), bits(&y2), "{kernel:?} shift {shift}");
        }
        // Indefinite: one diagonal entry made negative fails at the same equation.
        let mut w = v.clone();
        w[p.diag()[77]] = -5.0 * w[p.diag()[77]].abs() - 1.0;
        let mut fused = FaerLlt::new().with_kernel(kernel);
        let mut plain = FaerLlt::new().with_kernel(kernel);
        fused.analyse(&p).unwrap();
        plain.analyse(&p).unwrap();
        let e1 = fused.factorise_scaled(&p, &w, &scale, 0.0, &mut work);
        let e2 = plain.factorise(&scaled(&w, 0.0));
        assert!(e1.is_err());
        assert_eq!(e1, e2);
        // Non-finite values: the same first position of the input named, either way.
        let mut w = v.clone();
        let (q1, q2) = (p.col_ptr()[120] + 1, p.col_ptr()[40]);
        w[q1] = f64::NAN;
        w[q2] = f64::INFINITY;
        let e1 = fused.factorise_scaled(&p, &w, &scale, 0.2, &mut work);
        assert_eq!(e1, Err(LinearError::NonFinite { index: q1.min(q2) }));
        assert_eq!(e1, plain.factorise(&scaled(&w, 0.2)));
    }
    let mut fused = FaerLdlt::new();
    let mut plain = FaerLdlt::new();
    fused.analyse(&p).unwrap();
    plain.analyse(&p).unwrap();
    fused
        .factorise_scaled(&p, &v, &scale, 0.1, &mut work)
        .unwrap();
    plain.factorise(&scaled(&v, 0.1)).unwrap();
    let (mut y1, mut y2) = (b.clone(), b.clone());
    fused.solve_in_place(&mut y1).unwrap();
    plain.solve_in_place(&mut y2).unwrap();
    assert_eq!(bits(&y1), bits(&y2));
}
