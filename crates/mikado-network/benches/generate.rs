//! Generation plus crosslinking (grid crossing search, degeneracy policy, segments) at
//! N = 10³, 10⁴, 10⁵ filaments, ρ̄ = 38, square box of side `sqrt(N / ρ̄) L`.
//!
//! `cargo bench -p mikado-network --bench generate -- --warm-up-time 1 --measurement-time 3`
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mikado_network::{FilamentCount, GeneratorOptions, Network};

fn generate(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate_rho38");
    g.sample_size(10);
    for n in [1_000usize, 10_000, 100_000] {
        let side = (n as f64 / 38.0).sqrt();
        let opts = GeneratorOptions {
            box_size: [side, side],
            count: FilamentCount::Number(n),
            seed: 1,
            ..Default::default()
        };
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &opts, |b, o| {
            b.iter(|| Network::generate(o).expect("valid options"))
        });
    }
    g.finish();
}

criterion_group!(benches, generate);
criterion_main!(benches);
