//! Times the phases of generation (crossing search, crosslinks, segments) at ρ̄ = 38.
//!
//! `cargo run --release -p mikado-network --example phases -- 100000`
use mikado_network::{crossing, DegeneracyPolicy, FilamentCount, GeneratorOptions, Network};
use std::time::Instant;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let side = (n as f64 / 38.0).sqrt();
    let opts = GeneratorOptions {
        box_size: [side, side],
        count: FilamentCount::Number(n),
        seed: 1,
        ..Default::default()
    };
    let t = Instant::now();
    let net = Network::generate(&opts).expect("valid options");
    let total = t.elapsed().as_secs_f64();
    let p = DegeneracyPolicy::default();
    let t = Instant::now();
    let raw = crossing::find_crossings(net.box_size, &net.filaments, &p).expect("ok");
    let search = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let links = crossing::crosslinks_from_crossings(&raw, &net.filaments, &p);
    let policy = t.elapsed().as_secs_f64();
    let mut pruned = net.clone();
    let t = Instant::now();
    pruned.prune(mikado_network::BoundaryModel::Periodic);
    let prune = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mesh = pruned.mesh(&Default::default()).expect("mesh");
    let mesh_t = t.elapsed().as_secs_f64();
    println!(
        "N {n}: generate {total:.4} s (search {search:.4}, policy {policy:.4}); {} crosslinks; \
         prune {prune:.4} s; mesh {mesh_t:.4} s ({} elements)",
        links.len(),
        mesh.elements.len()
    );
}
