//! Prints the cost of one full evaluation of all element blocks (energy, gradient, Hessian) of a
//! ρ̄ = 13, 4L × 4L periodic RVE, of one energy-only pass, and of a step's report: `Report::at`
//! against the separate `stress`, `network_stress` and `energies` calls.
//!
//! `cargo run --release -p mikado-rve --example block_speed`
use mikado_core::Section;
use mikado_network::{BoundaryModel, FilamentCount, GeneratorOptions, MeshOptions, Network};
use mikado_rve::{MacroSet, NetworkProblem, Report};
use mikado_solve::Problem;

fn main() {
    let mut net = Network::generate(&GeneratorOptions::new(
        [4.0, 4.0],
        FilamentCount::Density(13.0),
        1,
    ))
    .expect("network");
    net.prune(BoundaryModel::Periodic).unwrap();
    let mesh = net.mesh(&MeshOptions::default()).expect("mesh");
    let section = Section::from_bending_length(1.0, 1e-3).expect("section");
    let p = NetworkProblem::new(&mesh, section, MacroSet::ALL).expect("problem");
    let x = p.affine_state([0.01, -0.01, 0.2]).expect("state");
    let mut g = [0.0; 9];
    let mut h = [0.0; 81];
    let reps = 200;
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..reps {
        for b in 0..p.n_blocks() {
            let k = p.block_dofs(b).len();
            acc += p.eval_block(b, &x, Some(&mut g[..k]), Some(&mut h[..k * k]));
        }
    }
    let full = t.elapsed().as_secs_f64() / reps as f64;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        for b in 0..p.n_blocks() {
            acc += p.eval_block(b, &x, None, None);
        }
    }
    let energy = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "{} unknowns, {} blocks: full pass {:.1} µs ({:.0} ns/block), energy-only {:.1} µs (checksum {acc:.3e})",
        p.n_dofs(),
        p.n_blocks(),
        full * 1e6,
        full * 1e9 / p.n_blocks() as f64,
        energy * 1e6
    );
    let t = std::time::Instant::now();
    for _ in 0..reps {
        let r = Report::at(&p, &x).unwrap();
        acc += r.stress.tau + r.network_stress.tau + r.energies.total();
    }
    let report = t.elapsed().as_secs_f64() / reps as f64;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        acc += p.stress(&x).unwrap().tau
            + p.network_stress(&x).unwrap().tau
            + p.energies(&x).unwrap().total();
    }
    let separate = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "report: Report::at {:.1} µs, stress + network_stress + energies {:.1} µs (checksum {acc:.3e})",
        report * 1e6,
        separate * 1e6
    );
}
