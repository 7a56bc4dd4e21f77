//! Generation plus crosslinking (grid crossing search, degeneracy policy, segments) at
//! N = 10³, 10⁴, 10⁵ filaments, ρ̄ = 38, square box of side `sqrt(N / ρ̄) L`; and the whole
//! pipeline of issue 11 item 6 (generate, prune periodic, mesh one element per segment) at 10⁴
//! and 10⁵. The `phases` example prints the phases one by one.
//!
//! `cargo bench -p mikado-network --bench generate -- --warm-up-time 1 --measurement-time 3`
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mikado_network::{BoundaryModel, FilamentCount, GeneratorOptions, MeshOptions, Network};

fn generate(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate_rho38");
    g.sample_size(10);
    for n in [1_000usize, 10_000, 100_000] {
        let side = (n as f64 / 38.0).sqrt();
        let opts = GeneratorOptions::new([side, side], FilamentCount::Number(n), 1);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &opts, |b, o| {
            b.iter(|| Network::generate(o).expect("valid options"))
        });
    }
    g.finish();
}

fn pipeline(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate_prune_mesh_rho38");
    g.sample_size(10);
    for n in [10_000usize, 100_000] {
        let side = (n as f64 / 38.0).sqrt();
        let opts = GeneratorOptions::new([side, side], FilamentCount::Number(n), 1);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &opts, |b, o| {
            b.iter(|| {
                let mut net = Network::generate(o).expect("valid options");
                net.prune(BoundaryModel::Periodic).expect("consistent");
                net.mesh(&MeshOptions::default()).expect("meshable")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, generate, pipeline);
criterion_main!(benches);
