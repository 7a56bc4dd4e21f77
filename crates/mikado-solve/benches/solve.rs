//! Benchmarks of the solver core on a synthetic frame-like problem with ~10⁴ blocks.
//!
//! The problem: a perturbed square lattice of 58 × 58 nodes (3 unknowns per node: ux, uy, θ)
//! with horizontal, vertical and diagonal members (9 861 blocks of 6 unknowns each), every member
//! a corotational Euler–Bernoulli beam (axial `½ EA/L (ℓ−L)²`, bending
//! `EI/L (2a² + 2ab + 2b²)` with end rotations `a, b` measured from the chord). The bottom row
//! is clamped, the top row displaced sideways; the state is a small random perturbation of that.
//!
//! Run: `cargo bench -p mikado-solve -- --warm-up-time 1 --measurement-time 3`.
//! The ratio of `newton_iteration` to `factorise` is the figure quoted in the docs.

// `criterion_group!` generates an undocumented function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use mikado_solve::{
    Assembler, Context, FaerLlt, LinearSolver, Newton, NoObserver, NonlinearSolver, Problem,
    System, Task,
};
use std::hint::black_box;

struct Frame {
    dofs: Vec<[usize; 6]>,
    x0: Vec<[f64; 2]>,
    ea: f64,
    ei: f64,
    n: usize,
}

fn mix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

impl Frame {
    fn new(m: usize) -> Self {
        let mut seed = 7u64;
        let mut pos = Vec::new();
        for j in 0..m {
            for i in 0..m {
                pos.push([
                    i as f64 + 0.2 * mix(&mut seed),
                    j as f64 + 0.2 * mix(&mut seed),
                ]);
            }
        }
        let id = |i: usize, j: usize| i + j * m;
        let mut edges = Vec::new();
        for j in 0..m {
            for i in 0..m {
                if i + 1 < m {
                    edges.push((id(i, j), id(i + 1, j)));
                }
                if j + 1 < m {
                    edges.push((id(i, j), id(i, j + 1)));
                }
                if i + 1 < m && j + 1 < m {
                    edges.push((id(i, j), id(i + 1, j + 1)));
                }
            }
        }
        let dofs = edges
            .iter()
            .map(|&(a, b)| [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2])
            .collect();
        let x0 = edges
            .iter()
            .map(|&(a, b)| [pos[b][0] - pos[a][0], pos[b][1] - pos[a][1]])
            .collect();
        Self {
            dofs,
            x0,
            ea: 100.0,
            ei: 1.0,
            n: 3 * m * m,
        }
    }
}

impl Problem for Frame {
    fn n_dofs(&self) -> usize {
        self.n
    }
    fn n_blocks(&self) -> usize {
        self.dofs.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        let d = &self.dofs[b];
        let r = self.x0[b];
        let l0 = (r[0] * r[0] + r[1] * r[1]).sqrt();
        let c = [r[0] + x[d[3]] - x[d[0]], r[1] + x[d[4]] - x[d[1]]];
        let l = (c[0] * c[0] + c[1] * c[1]).sqrt();
        let e = [c[0] / l, c[1] / l];
        let nrm = [-e[1], e[0]];
        let beta = (r[0] * c[1] - r[1] * c[0]).atan2(r[0] * c[0] + r[1] * c[1]);
        let (a, bb) = (x[d[2]] - beta, x[d[5]] - beta);
        let ka = self.ea / l0;
        let kb = self.ei / l0;
        let nf = ka * (l - l0);
        let m1 = kb * (4.0 * a + 2.0 * bb);
        let m2 = kb * (2.0 * a + 4.0 * bb);
        let energy =
            0.5 * ka * (l - l0).powi(2) + kb * (2.0 * a * a + 2.0 * a * bb + 2.0 * bb * bb);
        // Local variables (d_x, d_y, θ1, θ2) with d = chord change; node 1 enters d with −1.
        let gd = [
            nf * e[0] - (m1 + m2) * nrm[0] / l,
            nf * e[1] - (m1 + m2) * nrm[1] / l,
        ];
        if let Some(g) = g {
            g.copy_from_slice(&[-gd[0], -gd[1], m1, gd[0], gd[1], m2]);
        }
        if let Some(h) = h {
            let mut hd = [[0.0; 2]; 2];
            for p in 0..2 {
                for q in 0..2 {
                    hd[p][q] = ka * e[p] * e[q]
                        + nf * nrm[p] * nrm[q] / l
                        + 12.0 * kb * nrm[p] * nrm[q] / (l * l)
                        + (m1 + m2) * (nrm[p] * e[q] + e[p] * nrm[q]) / (l * l);
                }
            }
            let hdt = [-6.0 * kb * nrm[0] / l, -6.0 * kb * nrm[1] / l];
            // Map (d, θ1, θ2) to the 6 unknowns: sign s = −1 for node 1 translations.
            let map = [
                (0usize, -1.0),
                (1, -1.0),
                (2, 1.0),
                (0, 1.0),
                (1, 1.0),
                (3, 1.0),
            ];
            let kind = [0, 0, 1, 0, 0, 2]; // 0 = translation, 1 = θ1, 2 = θ2
            for col in 0..6 {
                for row in 0..6 {
                    let (pr, sr) = map[row];
                    let (pc, sc) = map[col];
                    let v = match (kind[row], kind[col]) {
                        (0, 0) => sr * sc * hd[pr][pc],
                        (0, _) => sr * hdt[pr],
                        (_, 0) => sc * hdt[pc],
                        (1, 1) | (2, 2) => 4.0 * kb,
                        _ => 2.0 * kb,
                    };
                    h[row + 6 * col] = v;
                }
            }
        }
        energy
    }
}

fn setup() -> (Frame, System, Vec<f64>) {
    let m = 58;
    let p = Frame::new(m);
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    let mut fixed = Vec::new();
    let mut x = vec![0.0; p.n];
    let mut seed = 11u64;
    for v in x.iter_mut() {
        *v = 1e-3 * mix(&mut seed);
    }
    for i in 0..m {
        let bottom = i;
        let top = i + (m - 1) * m;
        for k in 0..3 {
            fixed.push(3 * bottom + k);
            fixed.push(3 * top + k);
            x[3 * bottom + k] = 0.0;
            x[3 * top + k] = 0.0;
        }
        x[3 * top] = 0.5; // sideways displacement of the top row
    }
    sys.set_prescribed(&fixed).unwrap();
    (p, sys, x)
}

fn benches(c: &mut Criterion) {
    let (p, mut sys, x) = setup();
    println!(
        "frame: {} unknowns, {} blocks, {} non-zeros (upper triangle)",
        p.n_dofs(),
        p.n_blocks(),
        sys.pattern().nnz()
    );
    // Sanity check of the synthetic problem (its Hessian is analytic): a full Newton solve
    // from the benchmark state should converge quadratically in a handful of iterations.
    {
        let mut xs = x.clone();
        let out = Newton::default().solve(
            Task::new(&p, &mut sys, &mut NoObserver, Context::default()),
            &mut xs,
        );
        println!(
            "frame Newton solve: {:?} in {} iterations, residuals {:?}",
            out.status, out.iterations, out.residual_history
        );
    }
    // The pattern and scatter map, built once per network.
    c.bench_function("assembler_new_10k_blocks", |b| {
        b.iter(|| black_box(Assembler::new(&p).unwrap()))
    });
    let mut asm = Assembler::new(&p).unwrap();
    let mut g = vec![0.0; p.n_dofs()];
    let mut v = vec![0.0; asm.pattern().nnz()];
    c.bench_function("assembly_10k_blocks", |b| {
        b.iter(|| black_box(asm.assemble(&p, &x, &mut g, &mut v).unwrap()))
    });
    let mut par = asm.clone();
    par.set_parallel(true);
    c.bench_function("assembly_10k_blocks_parallel", |b| {
        b.iter(|| black_box(par.assemble(&p, &x, &mut g, &mut v).unwrap()))
    });
    c.bench_function("energy_only_10k_blocks", |b| {
        b.iter(|| black_box(asm.energy(&p, &x).unwrap()))
    });

    // The constrained, Jacobi-scaled matrix that Newton factorises.
    sys.assemble(&p, &x).unwrap();
    sys.factorise(0.0).unwrap();
    let mut lin = FaerLlt::new();
    lin.analyse(sys.pattern()).unwrap();
    let values = sys.matrix_values().to_vec();
    lin.factorise(&values).unwrap();
    println!(
        "factor: {} non-zeros in L, supernodal = {}",
        lin.factor_nnz(),
        lin.is_supernodal()
    );
    c.bench_function("factorise", |b| {
        b.iter(|| lin.factorise(black_box(&values)).unwrap())
    });
    let rhs: Vec<f64> = sys.residual().iter().map(|r| -r).collect();
    let mut y = rhs.clone();
    c.bench_function("factorise_and_solve", |b| {
        b.iter(|| {
            lin.factorise(&values).unwrap();
            y.copy_from_slice(&rhs);
            lin.solve_in_place(&mut y).unwrap();
            black_box(&y);
        })
    });

    // One full Newton iteration as `Newton` performs it: assemble (energy, gradient, Hessian),
    // constrain, scale, factorise, solve, one energy evaluation at the trial point.
    let mut d = vec![0.0; p.n_dofs()];
    let mut xt = x.clone();
    c.bench_function("newton_iteration", |b| {
        b.iter(|| {
            sys.assemble(&p, &x).unwrap();
            sys.factorise(0.0).unwrap();
            sys.newton_direction(&mut d).unwrap();
            for i in 0..xt.len() {
                xt[i] = x[i] + d[i];
            }
            black_box(sys.energy(&p, &xt).unwrap())
        })
    });
}

criterion_group!(solve, benches);
criterion_main!(solve);
