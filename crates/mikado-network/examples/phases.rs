//! Times the phases of generation (crossing search, crosslinks, segments), pruning and meshing
//! at ρ̄ = 38. Prints wall time and, on Linux, the CPU time of this thread (from
//! `/proc/thread-self/schedstat`), which is what to compare on a loaded machine.
//!
//! `cargo run --release -p mikado-network --example phases -- 100000`
use mikado_network::{crossing, DegeneracyPolicy, FilamentCount, GeneratorOptions, Network};
use std::time::Instant;

/// CPU time of this thread in seconds (0 where unavailable).
fn cpu() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-9)
}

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
    let (t, c0) = (Instant::now(), cpu());
    let net = Network::generate(&opts).expect("valid options");
    let total = t.elapsed().as_secs_f64();
    let total_cpu = cpu() - c0;
    let p = DegeneracyPolicy::default();
    let c0 = cpu();
    let raw = crossing::find_crossings(net.box_size, &net.filaments, &p).expect("ok");
    let search = cpu() - c0;
    let c0 = cpu();
    let links = crossing::crosslinks_from_crossings(&raw, &net.filaments, &p);
    let policy = cpu() - c0;
    let mut pruned = net.clone();
    let c0 = cpu();
    pruned
        .prune(mikado_network::BoundaryModel::Periodic)
        .unwrap();
    let prune = cpu() - c0;
    let c0 = cpu();
    let mesh = pruned.mesh(&Default::default()).expect("mesh");
    let mesh_t = cpu() - c0;
    println!(
        "N {n}: generate wall {total:.4} s, cpu {total_cpu:.4} s (cpu: search {search:.4}, \
         policy {policy:.4}); {} crosslinks; cpu: prune {prune:.4} s, mesh {mesh_t:.4} s \
         ({} elements)",
        links.len(),
        mesh.elements.len()
    );
}
