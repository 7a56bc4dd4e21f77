//! Assembly against a dense brute-force sum; parallel == serial bit for bit; input errors.

use super::problems::{bits, Mix, RandomBlocks, SpringChain};
use crate::{Assembler, Hold, Problem, SolveError, SparsePattern};

/// Dense brute force: `E`, `g`, `K` by looping over blocks and adding every local entry.
fn brute(p: &dyn Problem, x: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let n = p.n_dofs();
    let mut e = 0.0;
    let mut g = vec![0.0; n];
    let mut k = vec![0.0; n * n];
    for b in 0..p.n_blocks() {
        let d = p.block_dofs(b).to_vec();
        let m = d.len();
        let mut lg = vec![0.0; m];
        let mut lh = vec![0.0; m * m];
        e += p.eval_block(b, x, Some(&mut lg), Some(&mut lh));
        for a in 0..m {
            g[d[a]] += lg[a];
            for c in 0..m {
                k[d[a] + d[c] * n] += lh[a + c * m];
            }
        }
    }
    (e, g, k)
}

fn random_x(n: usize, seed: u64) -> Vec<f64> {
    let mut r = Mix(seed);
    (0..n).map(|_| 0.5 * r.sym()).collect()
}

#[test]
fn assembly_equals_dense_brute_force() {
    for seed in 0..5 {
        let p = RandomBlocks::new(40, 60, seed);
        let x = random_x(40, seed + 100);
        let mut asm = Assembler::new(&p).unwrap();
        let mut g = vec![0.0; 40];
        let mut v = vec![0.0; asm.pattern().nnz()];
        let s = asm.assemble(&p, &x, &mut g, &mut v).unwrap();
        let (e, gb, kb) = brute(&p, &x);
        let kd = asm.pattern().to_dense(&v).unwrap();
        // Same terms summed in a different order: agreement to a few ulps of the magnitudes
        // involved (entries are O(10), so 1e-12 is ~100 ulp).
        assert!(
            (s.total - e).abs() <= 1e-12 * e.abs().max(1.0),
            "energy {} vs {}",
            s.total,
            e
        );
        for i in 0..40 {
            assert!((g[i] - gb[i]).abs() <= 1e-12, "gradient {i}");
        }
        for i in 0..40 * 40 {
            assert!(
                (kd[i] - kb[i]).abs() <= 1e-12,
                "Hessian entry {i}: {} vs {}",
                kd[i],
                kb[i]
            );
        }
        // Every structural non-zero of the brute-force matrix is in the pattern.
        for j in 0..40 {
            for i in 0..=j {
                if kb[i + j * 40] != 0.0 {
                    assert!(asm.pattern().find(i, j).is_some(), "({i},{j}) missing");
                }
            }
        }
        // Energy-only and energy+gradient passes agree with the full pass.
        let s2 = asm.energy(&p, &x).unwrap();
        assert_eq!(s2.total.to_bits(), s.total.to_bits());
        let mut g2 = vec![0.0; 40];
        let s3 = asm.energy_gradient(&p, &x, &mut g2).unwrap();
        assert_eq!(s3.total.to_bits(), s.total.to_bits());
        assert_eq!(g2, g);
    }
}

#[test]
fn pattern_is_upper_triangle_with_sorted_rows_and_all_diagonals() {
    // Unknown 5 is in no block: it still gets a diagonal entry.
    let p = RandomBlocks::new(6, 0, 1);
    let asm = Assembler::new(&p).unwrap();
    assert_eq!(asm.pattern().nnz(), 6);
    let p = RandomBlocks::new(30, 25, 7);
    let asm = Assembler::new(&p).unwrap();
    let pat = asm.pattern();
    for j in 0..pat.n() {
        let rows = &pat.row_idx()[pat.col_ptr()[j]..pat.col_ptr()[j + 1]];
        assert!(
            rows.windows(2).all(|w| w[0] < w[1]),
            "column {j} not sorted"
        );
        assert!(rows.iter().all(|&i| i <= j));
        assert_eq!(pat.row_idx()[pat.diag()[j]], j);
    }
}

#[test]
fn sym_matvec_matches_dense() {
    let p = RandomBlocks::new(20, 30, 3);
    let mut asm = Assembler::new(&p).unwrap();
    let x = random_x(20, 9);
    let mut g = vec![0.0; 20];
    let mut v = vec![0.0; asm.pattern().nnz()];
    asm.assemble(&p, &x, &mut g, &mut v).unwrap();
    let kd = asm.pattern().to_dense(&v).unwrap();
    let z = random_x(20, 11);
    let mut y = vec![0.0; 20];
    asm.pattern().sym_matvec(&v, &z, &mut y).unwrap();
    for i in 0..20 {
        let yi: f64 = (0..20).map(|j| kd[i + j * 20] * z[j]).sum();
        assert!((y[i] - yi).abs() < 1e-12);
    }
    assert!(matches!(
        asm.pattern().sym_matvec(&v, &z[..3], &mut y),
        Err(SolveError::Length { what: "x", .. })
    ));
}

#[test]
fn parallel_assembly_is_bit_identical_to_serial() {
    // Enough blocks for several parallel leaves (128 blocks each).
    let p = RandomBlocks::new(500, 3000, 42);
    let x = random_x(500, 43);
    let mut ser = Assembler::new(&p).unwrap();
    let mut par = ser.clone();
    par.set_parallel(true);
    assert!(par.is_parallel());
    let nnz = ser.pattern().nnz();
    let (mut g1, mut g2) = (vec![0.0; 500], vec![0.0; 500]);
    let (mut v1, mut v2) = (vec![0.0; nnz], vec![0.0; nnz]);
    let s1 = ser.assemble(&p, &x, &mut g1, &mut v1).unwrap();
    let s2 = par.assemble(&p, &x, &mut g2, &mut v2).unwrap();
    assert_eq!(s1.total.to_bits(), s2.total.to_bits());
    assert_eq!(s1.magnitude.to_bits(), s2.magnitude.to_bits());
    assert!(g1.iter().zip(&g2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(v1.iter().zip(&v2).all(|(a, b)| a.to_bits() == b.to_bits()));
    let e1 = ser.energy(&p, &x).unwrap();
    let e2 = par.energy(&p, &x).unwrap();
    assert_eq!(e1.total.to_bits(), e2.total.to_bits());
    ser.energy_gradient(&p, &x, &mut g1).unwrap();
    par.energy_gradient(&p, &x, &mut g2).unwrap();
    assert!(g1.iter().zip(&g2).all(|(a, b)| a.to_bits() == b.to_bits()));
    // Same result on a dedicated pool with a different thread count.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let mut v3 = vec![0.0; nnz];
    let mut g3 = vec![0.0; 500];
    let s3 = pool.install(|| par.assemble(&p, &x, &mut g3, &mut v3).unwrap());
    assert_eq!(s3.total.to_bits(), s1.total.to_bits());
    assert!(v3.iter().zip(&v1).all(|(a, b)| a.to_bits() == b.to_bits()));
}

struct BadBlocks(Vec<Vec<usize>>);

impl Problem for BadBlocks {
    fn n_dofs(&self) -> usize {
        4
    }
    fn n_blocks(&self) -> usize {
        self.0.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.0[b]
    }
    fn eval_block(&self, _: usize, _: &[f64], _: Option<&mut [f64]>, _: Option<&mut [f64]>) -> f64 {
        0.0
    }
}

#[test]
fn bad_block_dofs_are_typed_errors() {
    let e = Assembler::new(&BadBlocks(vec![vec![0, 1], vec![2, 7]])).unwrap_err();
    assert_eq!(
        e,
        SolveError::DofOutOfRange {
            block: 1,
            dof: 7,
            n_dofs: 4
        }
    );
    assert!(e.to_string().contains("0..4"));
    let e = Assembler::new(&BadBlocks(vec![vec![3, 1, 3]])).unwrap_err();
    assert_eq!(e, SolveError::RepeatedDof { block: 0, dof: 3 });
    // Wrong state length and a problem of another size.
    let p = SpringChain::new(3, 1.0, 0.0);
    let mut asm = Assembler::new(&p).unwrap();
    assert!(matches!(
        asm.energy(&p, &[0.0; 2]),
        Err(SolveError::Length { .. })
    ));
    let q = SpringChain::new(4, 1.0, 0.0);
    assert!(matches!(
        asm.energy(&q, &[0.0; 5]),
        Err(SolveError::ProblemChanged { .. })
    ));
}

#[test]
fn dense_pattern_has_full_upper_triangle() {
    let p = SparsePattern::dense(5);
    assert_eq!(p.nnz(), 15);
    assert_eq!(p.find(4, 1), p.find(1, 4));
}

#[test]
fn block_reuse_is_bit_identical_and_evaluates_only_the_changed_blocks() {
    let p = RandomBlocks::new(500, 3000, 42);
    let mut x = random_x(500, 43);
    let mut fresh = Assembler::new(&p).unwrap();
    let nnz = fresh.pattern().nnz();
    for parallel in [false, true] {
        let mut reuse = Assembler::new(&p).unwrap();
        reuse.set_parallel(parallel);
        reuse.set_reuse(true);
        assert!(reuse.is_reuse());
        let (mut g1, mut g2) = (vec![0.0; 500], vec![0.0; 500]);
        let (mut v1, mut v2) = (vec![0.0; nnz], vec![0.0; nnz]);
        // A gradient pass holds nothing: the Hessian pass at the same state evaluates all.
        reuse.energy_gradient(&p, &x, &mut g2).unwrap();
        assert_eq!(reuse.block_counts(), (3000, 0));
        reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        assert_eq!(reuse.block_counts(), (6000, 0));
        // The same state again: everything reused, energy and gradient from the Hessian pass.
        let s2 = reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        let s1 = fresh.assemble(&p, &x, &mut g1, &mut v1).unwrap();
        assert_eq!(reuse.block_counts(), (6000, 3000));
        assert_eq!(s1.total.to_bits(), s2.total.to_bits());
        assert_eq!(s1.magnitude.to_bits(), s2.magnitude.to_bits());
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(bits(&v1), bits(&v2));
        // One unknown changed: only the blocks that name it are evaluated again.
        let touching = (0..p.n_blocks())
            .filter(|&b| p.block_dofs(b).contains(&7))
            .count() as u64;
        assert!(touching > 0 && touching < 3000);
        x[7] += 1e-3;
        let s2 = reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        let s1 = fresh.assemble(&p, &x, &mut g1, &mut v1).unwrap();
        assert_eq!(
            reuse.block_counts(),
            (6000 + touching, 3000 + 3000 - touching)
        );
        assert_eq!(s1.total.to_bits(), s2.total.to_bits());
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(bits(&v1), bits(&v2));
        // Energy and gradient passes at the held state add the held values (no evaluation, on
        // either path), leave the held blocks alone and give the bits of a pass without reuse.
        let e2 = reuse.energy(&p, &x).unwrap();
        let e1 = fresh.energy(&p, &x).unwrap();
        assert_eq!(e1.total.to_bits(), e2.total.to_bits());
        assert_eq!(e1.magnitude.to_bits(), e2.magnitude.to_bits());
        reuse.energy_gradient(&p, &x, &mut g2).unwrap();
        fresh.energy_gradient(&p, &x, &mut g1).unwrap();
        assert_eq!(bits(&g1), bits(&g2));
        let (ev, re) = reuse.block_counts();
        assert_eq!((ev, re), (6000 + touching, 6000 - touching + 6000));
        reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        assert_eq!(reuse.block_counts(), (ev, re + 3000));
        // A sign change of zero is a change (bits, not values, are compared).
        x[7] = 0.0;
        reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        let before = reuse.block_counts().0;
        x[7] = -0.0;
        reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        assert_eq!(reuse.block_counts().0, before + touching);
        // A gradient pass at another state, then the Hessian pass back at the held state: the
        // held blocks are reused, unspoilt by the passes between (which hold nothing: what they
        // evaluate goes to scratch buffers).
        let x_other: Vec<f64> = x.iter().map(|v| v + 0.1).collect();
        reuse.energy_gradient(&p, &x_other, &mut g2).unwrap();
        reuse.energy(&p, &x_other).unwrap();
        let (_, re) = reuse.block_counts();
        let s2 = reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        let s1 = fresh.assemble(&p, &x, &mut g1, &mut v1).unwrap();
        assert_eq!(reuse.block_counts().1, re + 3000);
        assert_eq!(s1.total.to_bits(), s2.total.to_bits());
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(bits(&v1), bits(&v2));
        // Switching forgets: the next pass evaluates every block.
        reuse.set_reuse(false);
        reuse.set_reuse(true);
        let before = reuse.block_counts().0;
        reuse.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        assert_eq!(reuse.block_counts().0, before + 3000);
    }
}

/// The holding passes (`energy_holding`, `energy_gradient_holding`) give the bits of the plain
/// passes; with reuse on (serial or parallel evaluation) they evaluate only the blocks not held
/// at the state and hold them with their Hessians, so that the Hessian pass at that state
/// evaluates nothing. Without reuse they are the plain passes.
#[test]
fn holding_passes_hold_their_blocks_for_the_assembly_at_the_same_state() {
    let p = RandomBlocks::new(500, 3000, 7);
    let mut x = random_x(500, 8);
    let mut fresh = Assembler::new(&p).unwrap();
    let nnz = fresh.pattern().nnz();
    let touching = (0..p.n_blocks())
        .filter(|&b| p.block_dofs(b).contains(&11))
        .count() as u64;
    assert!(touching > 0 && touching < 3000);
    for (reuse_on, parallel) in [(true, false), (true, true), (false, false)] {
        let mut asm = Assembler::new(&p).unwrap();
        asm.set_parallel(parallel);
        asm.set_reuse(reuse_on);
        let holds = reuse_on;
        let (mut g1, mut g2) = (vec![0.0; 500], vec![0.0; 500]);
        let (mut v1, mut v2) = (vec![0.0; nnz], vec![0.0; nnz]);
        // A holding gradient pass: the plain pass's bits, every block evaluated.
        let s2 = asm
            .energy_gradient_holding(&p, &x, &mut g2, Hold::Hessians)
            .unwrap();
        let s1 = fresh.energy_gradient(&p, &x, &mut g1).unwrap();
        assert_eq!(s1.total.to_bits(), s2.total.to_bits());
        assert_eq!(s1.magnitude.to_bits(), s2.magnitude.to_bits());
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(asm.block_counts(), (3000, 0));
        // The Hessian pass at that state: nothing left to evaluate when the pass held.
        asm.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        fresh.assemble(&p, &x, &mut g1, &mut v1).unwrap();
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(bits(&v1), bits(&v2));
        let expect = if holds { (3000, 3000) } else { (6000, 0) };
        assert_eq!(asm.block_counts(), expect);
        // One unknown moved (a relaxed segment): a holding energy pass evaluates only the
        // blocks that name it, then the gradient and Hessian passes there evaluate nothing.
        x[11] -= 2e-3;
        let (ev, re) = asm.block_counts();
        let e2 = asm.energy_holding(&p, &x).unwrap();
        let e1 = fresh.energy(&p, &x).unwrap();
        assert_eq!(e1.total.to_bits(), e2.total.to_bits());
        assert_eq!(e1.magnitude.to_bits(), e2.magnitude.to_bits());
        asm.energy_gradient(&p, &x, &mut g2).unwrap();
        fresh.energy_gradient(&p, &x, &mut g1).unwrap();
        assert_eq!(bits(&g1), bits(&g2));
        asm.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        fresh.assemble(&p, &x, &mut g1, &mut v1).unwrap();
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(bits(&v1), bits(&v2));
        let after = asm.block_counts();
        if holds {
            assert_eq!(after, (ev + touching, re + 3 * 3000 - touching));
        } else {
            assert_eq!(after, (ev + 9000, re));
        }
        // A plain gradient pass holds nothing: the Hessian pass at its state evaluates all.
        let x_other: Vec<f64> = x.iter().map(|v| v * 0.9).collect();
        asm.energy_gradient(&p, &x_other, &mut g2).unwrap();
        let (ev, _) = asm.block_counts();
        asm.assemble(&p, &x_other, &mut g2, &mut v2).unwrap();
        assert_eq!(asm.block_counts().0, ev + 3000);
    }
}

/// A pass holding gradients only serves the energy and gradient passes at its state, not the
/// Hessian pass, which evaluates every block (and then holds them with their Hessians).
#[test]
fn held_gradients_serve_gradient_passes_not_hessian_passes() {
    let p = RandomBlocks::new(300, 1500, 9);
    let mut fresh = Assembler::new(&p).unwrap();
    let nnz = fresh.pattern().nnz();
    // 1500 blocks: several parallel leaves (128 blocks each) on the parallel path.
    for parallel in [false, true] {
        let mut x = random_x(300, 10);
        let mut asm = Assembler::new(&p).unwrap();
        asm.set_parallel(parallel);
        asm.set_reuse(true);
        let (mut g1, mut g2) = (vec![0.0; 300], vec![0.0; 300]);
        let (mut v1, mut v2) = (vec![0.0; nnz], vec![0.0; nnz]);
        asm.energy_gradient_holding(&p, &x, &mut g2, Hold::Gradients)
            .unwrap();
        assert_eq!(asm.block_counts(), (1500, 0));
        // One unknown moves: the gradient pass evaluates only the blocks that name it.
        let touching = (0..p.n_blocks())
            .filter(|&b| p.block_dofs(b).contains(&5))
            .count() as u64;
        x[5] += 1e-2;
        let s2 = asm.energy_gradient(&p, &x, &mut g2).unwrap();
        let s1 = fresh.energy_gradient(&p, &x, &mut g1).unwrap();
        assert_eq!(s1.total.to_bits(), s2.total.to_bits());
        assert_eq!(s1.magnitude.to_bits(), s2.magnitude.to_bits());
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(asm.block_counts(), (1500 + touching, 1500 - touching));
        // The Hessian pass finds no Hessian held: it evaluates all.
        asm.assemble(&p, &x, &mut g2, &mut v2).unwrap();
        fresh.assemble(&p, &x, &mut g1, &mut v1).unwrap();
        assert_eq!(bits(&v1), bits(&v2));
        assert_eq!(asm.block_counts().0, 1500 + touching + 1500);
    }
}

/// The pattern holds exactly the pairs `i ≤ j` that share a block, and every diagonal, for
/// random blocks with repeated pairs and unknowns in no block (a set built here from the
/// blocks, independently of the assembler's flat fill).
#[test]
fn pattern_is_exactly_the_pairs_that_share_a_block() {
    for (n, nb, seed) in [
        (1, 0, 1),
        (6, 0, 2),
        (30, 25, 7),
        (200, 400, 11),
        (50, 3, 5),
    ] {
        let p = RandomBlocks::new(n, nb, seed);
        let asm = Assembler::new(&p).unwrap();
        let mut want = std::collections::BTreeSet::new();
        for j in 0..n {
            want.insert((j, j));
        }
        for b in 0..p.n_blocks() {
            for &gj in p.block_dofs(b) {
                for &gi in p.block_dofs(b) {
                    if gi <= gj {
                        want.insert((gi, gj));
                    }
                }
            }
        }
        let pat = asm.pattern();
        let mut got = std::collections::BTreeSet::new();
        for j in 0..n {
            for &i in &pat.row_idx()[pat.col_ptr()[j]..pat.col_ptr()[j + 1]] {
                assert!(got.insert((i, j)), "({i}, {j}) twice");
            }
        }
        assert_eq!(got, want, "n {n}, {nb} blocks");
        assert_eq!(pat.nnz(), want.len());
    }
}
