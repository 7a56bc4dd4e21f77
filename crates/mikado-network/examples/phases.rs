//! Times the generation pipeline phase by phase at ρ̄ = 38 (issue 11 item 6: 10⁵ filaments
//! generated, crosslinked, pruned and meshed in under 1 s), for straight filaments of the default
//! `L = 1` in a square box of side `sqrt(N / ρ̄) L`, seed 1, periodic model, the crate's default
//! mesh (one element per segment).
//!
//! Phases: `generate` is all of [`Network::generate`] (filaments, crossing search, degeneracy
//! policy, segments); `search` and `policy` are its crossing search
//! ([`crossing::find_crossings`]) and coincidence policy
//! ([`crossing::crosslinks_from_crossings`]) timed again on their own; `prune` is
//! [`Network::prune`] (periodic), `mesh` is [`Network::mesh`] of the pruned network; `total` is
//! generate + prune + mesh.
//!
//! Each N is run `repeats` times and the minimum of each phase is printed, as CPU seconds of this
//! process, all threads (from `/proc/self/task/*/schedstat`, so a loaded machine inflates them
//! less than wall time) and as wall seconds. The load average is printed with the figures.
//!
//! `cargo run --release -p mikado-network --example phases -- [N ...] [--repeats R]`
//! (default: `10000 100000 --repeats 3`).
use mikado_network::{crossing, BoundaryModel, FilamentCount, GeneratorOptions, Network};
use std::time::Instant;

/// CPU time of this process in seconds, summed over its threads (the crossing search and other
/// parts run on rayon's threads, which outlive the calls), 0 where unavailable.
fn cpu() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    let ns: f64 = tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum();
    ns * 1e-9
}

/// (CPU, wall) seconds of `f`, and its result.
fn timed<T>(f: impl FnOnce() -> T) -> ((f64, f64), T) {
    let (c0, t0) = (cpu(), Instant::now());
    let r = f();
    ((cpu() - c0, t0.elapsed().as_secs_f64()), r)
}

const PHASES: [&str; 6] = ["generate", "search", "policy", "prune", "mesh", "total"];

/// Minimum (CPU, wall) of every phase over `repeats` runs, and the sizes of the result.
fn measure(n: usize, repeats: usize) -> ([(f64, f64); 6], usize, usize) {
    let side = (n as f64 / 38.0).sqrt();
    let opts = GeneratorOptions::new([side, side], FilamentCount::Number(n), 1);
    let mut best = [(f64::INFINITY, f64::INFINITY); 6];
    let mut sizes = (0, 0);
    for _ in 0..repeats {
        let (g, mut net) = timed(|| Network::generate(&opts).expect("valid options"));
        let (s, raw) = timed(|| {
            crossing::find_crossings(net.box_size, &net.filaments, &net.degeneracy).expect("ok")
        });
        let (p, links) =
            timed(|| crossing::crosslinks_from_crossings(&raw, &net.filaments, &net.degeneracy));
        drop(raw);
        let (pr, _) = timed(|| {
            net.prune(BoundaryModel::Periodic)
                .expect("a generated network is consistent");
        });
        let (m, mesh) = timed(|| net.mesh(&Default::default()).expect("meshable"));
        let total = (g.0 + pr.0 + m.0, g.1 + pr.1 + m.1);
        for (b, t) in best.iter_mut().zip([g, s, p, pr, m, total]) {
            b.0 = b.0.min(t.0);
            b.1 = b.1.min(t.1);
        }
        sizes = (links.len(), mesh.elements.len());
    }
    (best, sizes.0, sizes.1)
}

fn main() {
    let mut ns = Vec::new();
    let mut repeats = 3usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--repeats" {
            repeats = args
                .next()
                .and_then(|r| r.parse().ok())
                .filter(|&r| r > 0)
                .expect("--repeats takes a positive integer");
        } else {
            ns.push(a.parse::<usize>().expect("N is a positive integer"));
        }
    }
    if ns.is_empty() {
        ns = vec![10_000, 100_000];
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average before: {}", load.trim());
    println!("rho 38, L = 1, seed 1, periodic, one element per segment; min of {repeats} runs");
    println!(
        "{:>8} {:>10} {:>10} {}",
        "N",
        "crosslinks",
        "elements",
        PHASES.map(|p| format!("{p:>17}")).join("")
    );
    let mut totals = Vec::new();
    for &n in &ns {
        let (best, links, elements) = measure(n, repeats);
        println!(
            "{n:>8} {links:>10} {elements:>10} {}",
            best.map(|(c, w)| format!("  {c:>6.3}/{w:>6.3} s")).join("")
        );
        totals.push((n, best[5]));
    }
    println!("(each phase: CPU s / wall s)");
    for w in totals.windows(2) {
        let ((n0, t0), (n1, t1)) = (w[0], w[1]);
        println!(
            "t({n1})/t({n0}) = {:.2} (CPU), {:.2} (wall)",
            t1.0 / t0.0,
            t1.1 / t0.1
        );
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("load average after: {}", load.trim());
}
