//! [`System::condensed_stiffness`]: the Schur complement on the prescribed unknowns, against the
//! closed form of a spring chain in series and a dense Schur complement of random SPD blocks.

use super::problems::{bits, Mix, RandomBlocks, SpringChain};
use crate::{FaerLdlt, FaerLlt, LinearError, Problem, System, TangentError};

/// A stretched chain of `n` equal stiffening springs held at both ends: in series its end
/// stiffness is `k_t/n` with the tangent `k_t = k + 3 c u²` of each spring, so
/// `S = (k_t/n) [[1, −1], [−1, 1]]`, and node `i` follows the far end with `∂x_i/∂x_n = i/n`.
/// Exact up to the round-off of one factorisation (1e-12 relative on 20 unknowns).
#[test]
fn spring_chain_in_series_has_the_closed_form_end_stiffness() {
    let (n, k, c, u) = (20, 2.0, 5.0, 0.3);
    let p = SpringChain::new(n, k, c);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    sys.set_prescribed(&[0, n]).unwrap();
    let x: Vec<f64> = (0..=n).map(|i| i as f64 * u).collect();
    let watch = [5, n, 0];
    let s = sys.condensed_stiffness(&p, &x, &watch).unwrap();
    let kt = k + 3.0 * c * u * u;
    let expected = kt / n as f64;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(s.get(n, n).unwrap(), expected) < 1e-12, "{s:?}");
    assert!(rel(s.get(0, 0).unwrap(), expected) < 1e-12);
    assert!(rel(s.get(0, n).unwrap(), -expected) < 1e-12);
    assert!((s.response_of(5, n).unwrap() - 5.0 / n as f64).abs() < 1e-12);
    assert!((s.response_of(5, 0).unwrap() - 15.0 / n as f64).abs() < 1e-12);
    assert_eq!(s.response_of(n, n), Some(1.0));
    assert_eq!(s.response_of(0, n), Some(0.0));
    assert!(s.refactorised);
    // The factorisation held is of this matrix: a second call and a tangent predictor from the
    // same state reuse it.
    let f0 = sys.factorisations();
    let again = sys.condensed_stiffness(&p, &x, &[]).unwrap();
    assert!(!again.refactorised);
    assert_eq!(again.stiffness, s.stiffness);
    let mut delta = vec![0.0; n + 1];
    delta[n] = 1e-3;
    sys.tangent_increment(&p, &x, &mut delta, &vec![0.0; n + 1])
        .unwrap();
    assert_eq!(sys.factorisations(), f0);
    assert!((delta[5] - 5e-3 / n as f64).abs() < 1e-15);
    // At another state the matrix is assembled and factorised anew.
    let x2: Vec<f64> = x.iter().map(|v| 1.1 * v).collect();
    let s2 = sys.condensed_stiffness(&p, &x2, &[]).unwrap();
    assert!(s2.refactorised);
    let kt2 = k + 3.0 * c * (1.1 * u) * (1.1 * u);
    assert!(rel(s2.get(n, n).unwrap(), kt2 / n as f64) < 1e-12);
}

/// Dense Gauss–Jordan inverse (partial pivoting) of an SPD matrix, column-major `n × n`.
fn dense_inverse(a: &[f64], n: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i + i * n] = 1.0;
    }
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&i, &j| m[i + col * n].abs().total_cmp(&m[j + col * n].abs()))
            .unwrap();
        for j in 0..n {
            m.swap(col + j * n, piv + j * n);
            inv.swap(col + j * n, piv + j * n);
        }
        let d = m[col + col * n];
        for j in 0..n {
            m[col + j * n] /= d;
            inv[col + j * n] /= d;
        }
        for i in 0..n {
            if i != col {
                let f = m[i + col * n];
                for j in 0..n {
                    m[i + j * n] -= f * m[col + j * n];
                    inv[i + j * n] -= f * inv[col + j * n];
                }
            }
        }
    }
    inv
}

/// On random SPD blocks the condensed stiffness is the inverse of the prescribed block of
/// `K⁻¹` (the Schur complement identity `S = ((K⁻¹)_pp)⁻¹`), with `K` assembled densely from the
/// blocks here, independently of the sparse pattern. Both are exact in exact arithmetic; the
/// tolerance 1e-9 relative allows the condition number of `K` (≈ 1e3 for these blocks) times the
/// round-off of two different elimination orders.
#[test]
fn random_blocks_match_the_dense_schur_complement() {
    let n = 30;
    let p = RandomBlocks::new(n, 45, 7);
    let mut r = Mix(3);
    let x: Vec<f64> = (0..n).map(|_| 0.3 * r.sym()).collect();
    // Dense Hessian.
    let mut k = vec![0.0; n * n];
    for b in 0..p.n_blocks() {
        let d = p.block_dofs(b).to_vec();
        let m = d.len();
        let mut g = vec![0.0; m];
        let mut h = vec![0.0; m * m];
        p.eval_block(b, &x, Some(&mut g), Some(&mut h));
        for i in 0..m {
            for j in 0..m {
                k[d[i] + d[j] * n] += h[i + j * m];
            }
        }
    }
    let kinv = dense_inverse(&k, n);
    let pres = [3, 17, 25];
    let mut kpp = vec![0.0; 9];
    for a in 0..3 {
        for b in 0..3 {
            kpp[a + 3 * b] = kinv[pres[a] + pres[b] * n];
        }
    }
    let s_dense = dense_inverse(&kpp, 3);
    for linear in [
        Box::new(FaerLlt::new()) as Box<dyn crate::LinearSolver>,
        Box::new(FaerLdlt::new()),
    ] {
        let mut sys = System::new(&p, linear).unwrap();
        sys.set_prescribed(&pres).unwrap();
        let s = sys.condensed_stiffness(&p, &x, &[]).unwrap();
        let scale = s_dense.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for a in 0..3 {
            for b in 0..3 {
                let got = s.get(pres[a], pres[b]).unwrap();
                let want = s_dense[a + 3 * b];
                assert!(
                    (got - want).abs() < 1e-9 * scale,
                    "S[{a}][{b}] = {got}, dense {want}"
                );
            }
        }
    }
}

/// Springs of zero stiffness leave the free nodes floating (zero-energy modes): the condensed
/// stiffness is undefined and the failure names an equation, instead of returning a number.
#[test]
fn a_mechanism_among_the_free_unknowns_is_a_typed_error() {
    let p = SpringChain::new(10, 1.0, 0.0);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    // Node 10 held: the springs tie every other node to it. With k = 0 (p0) nothing does.
    let p0 = SpringChain::new(10, 0.0, 0.0);
    sys.set_prescribed(&[10]).unwrap();
    let x = vec![0.0; 11];
    assert!(sys.condensed_stiffness(&p, &x, &[]).is_ok());
    let mut sys0 = System::new(&p0, Box::new(FaerLlt::new())).unwrap();
    sys0.set_prescribed(&[10]).unwrap();
    match sys0.condensed_stiffness(&p0, &x, &[]) {
        Err(TangentError::Linear(
            LinearError::Singular { equation } | LinearError::NotPositiveDefinite { equation },
        )) => assert!(equation < 10),
        other => panic!("expected a singular tangent, got {other:?}"),
    }
    assert!(matches!(
        sys.condensed_stiffness(&p, &x, &[11]),
        Err(TangentError::Solve(_))
    ));
}

/// A tangent predictor at the state the system last assembled (the solver's converged state)
/// takes the unconstrained matrix back from what the constraints saved instead of assembling it
/// again: no block is evaluated, and the increment, the matrix left behind and a factorisation
/// of it are those of a system that assembles afresh, bit for bit (random blocks, two prescribed
/// sets, LLᵀ on a shifted SPD sum). After the external force changed, or a gradient pass at
/// another state replaced the stored gradient, it assembles again.
#[test]
fn a_tangent_predictor_at_the_assembled_state_assembles_nothing_and_changes_no_bit() {
    for (seed, prescribed) in [(3u64, vec![0usize, 7]), (4, vec![2, 5, 11])] {
        let n = 16;
        let p = RandomBlocks::new(n, 40, seed);
        let mut r = Mix(seed + 50);
        let x: Vec<f64> = (0..n).map(|_| 0.1 * r.sym()).collect();
        let mut delta0 = vec![0.0; n];
        for &d in &prescribed {
            delta0[d] = 1e-3 * (1.0 + d as f64);
        }
        let df: Vec<f64> = (0..n).map(|_| 1e-4 * r.sym()).collect();
        let mut held = System::new(&p, Box::new(FaerLlt::new())).unwrap();
        let mut fresh = System::new(&p, Box::new(FaerLlt::new())).unwrap();
        held.set_prescribed(&prescribed).unwrap();
        fresh.set_prescribed(&prescribed).unwrap();
        // The held system has assembled (and factorised) at x, as a converged solve leaves it.
        held.assemble(&p, &x).unwrap();
        held.factorise(0.0).unwrap();
        let before = held.assembler_mut().block_counts();
        let (mut a, mut b) = (delta0.clone(), delta0.clone());
        held.tangent_increment(&p, &x, &mut a, &df).unwrap();
        assert_eq!(
            held.assembler_mut().block_counts(),
            before,
            "seed {seed}: no block evaluated"
        );
        fresh.tangent_increment(&p, &x, &mut b, &df).unwrap();
        assert_eq!(bits(&a), bits(&b), "seed {seed}: the increment");
        assert_eq!(
            bits(held.matrix_values()),
            bits(fresh.matrix_values()),
            "seed {seed}: the constrained matrix left behind"
        );
        // Both hold a factorisation of that matrix: the same solution.
        let (mut ya, mut yb) = (df.clone(), df.clone());
        held.solve(&mut ya).unwrap();
        fresh.solve(&mut yb).unwrap();
        assert_eq!(bits(&ya), bits(&yb), "seed {seed}: the factorisation");
        // A new external force since that assembly: the gradient stored with it is stale, so the
        // predictor assembles again (and its gradient is the fresh system's).
        let f: Vec<f64> = (0..n).map(|_| 1e-2 * r.sym()).collect();
        held.set_external_force(&f).unwrap();
        fresh.set_external_force(&f).unwrap();
        let mut predict_both = |held: &mut System, what: &str| {
            let before = held.assembler_mut().block_counts();
            let (mut a, mut b) = (delta0.clone(), delta0.clone());
            held.tangent_increment(&p, &x, &mut a, &df).unwrap();
            assert!(
                held.assembler_mut().block_counts().0 > before.0,
                "seed {seed}, {what}"
            );
            fresh.tangent_increment(&p, &x, &mut b, &df).unwrap();
            assert_eq!(bits(&a), bits(&b), "seed {seed}, {what}: the increment");
            assert_eq!(
                bits(held.gradient()),
                bits(fresh.gradient()),
                "seed {seed}, {what}: the gradient at x"
            );
        };
        predict_both(&mut held, "a new force");
        // A gradient pass at another state since the assembly at x: likewise.
        let y: Vec<f64> = x.iter().map(|v| v + 1e-3).collect();
        held.assemble_gradient(&p, &y).unwrap();
        predict_both(&mut held, "a gradient pass at y");
    }
}
