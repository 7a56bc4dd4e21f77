//! Does refining only the segments that buckle pay (issue 11 item 7, "model only what a scene
//! needs")? On the built-in example of `mikado run` (RVE, ρ̄ 13, box 4L, l_b 1e-3 L, seed 1,
//! simple shear to Γ = 0.5 in 50 steps), this measures the error and the cost of meshes that
//! are fine (equal elements ≤ 0.025 L, the default until 2026-12-18) only on chosen segments and coarse elsewhere
//! (one element per segment, or ≤ 0.1 L), built with `SimulationBuilder::refine_segments`.
//!
//! Which segments: those whose compressive axial force reaches `c · P_E` at some step, with
//! `P_E = π² EI / l²` the pinned Euler load of the whole segment (length `l`), or whose end
//! moments reach `|M| l / EI ≥ c` (about the end rotation relative to the chord, in radians,
//! that one cubic element would have to carry), for several `c`. Two sources of that flag:
//! * **oracle**: the default (fine) run itself, so the flags are the best this criterion can
//!   do; the cost of that run is not counted (a bound on what adaptivity could save);
//! * **pilot**: a run on the coarse mesh first (its cost counted), then the refined run. A
//!   single cubic element cannot buckle between clamped ends, so a coarse segment carries more
//!   compression than a fine one: the pilot flags at least what the fine mesh would at the
//!   same `c`, roughly.
//!
//! The error is that of `examples/pareto.rs` (its module docs): against the cached converged
//! reference of `docs/pareto-reference/` (16 elements per segment, tolerance 1e-8, 200 steps),
//! the largest of `|v − v_ref| / max(|v_ref|, 5 % of the reference's largest |v| on the grid)`
//! over Γ = 0.05, 0.1, …, 0.5 for v = τ̄ and σ̄2. Every run here has a step on each grid point.
//! CPU seconds are those of this process (build and steps, generation excluded); Newton
//! iterations are noise-free.
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example adaptive
//! ```

use mikado::{Simulation, SimulationBuilder};
use mikado_core::SegmentId;
use mikado_network::Network;
use std::collections::BTreeMap;

#[path = "support/report.rs"]
#[allow(dead_code)] // the shared report helpers; only the CPU clock is used here
mod report;
use report::cpu_seconds;

/// The fine mesh of this study: equal elements ≤ 0.025 L (the default until 2026-12-18, when the
/// default became graded; every run here has grading 0).
const FINE: f64 = 0.025;
const REFERENCE: &str = "docs/pareto-reference/rho13_lb1e-3_seed1_d3d97ce0fde691c8.json";

/// One finished run: τ̄ and σ̄2 per step, the per-segment peaks of `−N l² / (π² EI)` and of
/// `|M| l / EI` (end moments), and costs.
struct Run {
    gamma: Vec<f64>,
    tau: Vec<f64>,
    sigma2: Vec<f64>,
    compression: BTreeMap<SegmentId, f64>,
    bending: BTreeMap<SegmentId, f64>,
    unknowns: usize,
    iterations: usize,
    cpu: f64,
}

/// The built-in example's network and configuration (`mikado::Scene::builtin_example`).
fn builtin() -> (Network, mikado::Config) {
    let scene = mikado::Scene::builtin_example();
    let net = scene
        .network
        .source(std::path::Path::new("."))
        .and_then(|src| src.load())
        .unwrap_or_else(|e| fail(&e.to_string()));
    let config = scene.config().unwrap_or_else(|e| fail(&e.to_string()));
    (net, config)
}

fn fail(what: &str) -> ! {
    eprintln!("adaptive: {what}");
    std::process::exit(1)
}

fn run(builder: SimulationBuilder) -> Run {
    let c0 = cpu_seconds();
    let mut sim = builder
        .keep_states(false)
        .build()
        .unwrap_or_else(|e| fail(&e.to_string()));
    // Segment lengths (the sum of their elements' reference lengths).
    let mut length: BTreeMap<SegmentId, f64> = BTreeMap::new();
    for e in &sim.mesh().elements {
        if let Some(sg) = e.segment {
            *length.entry(sg).or_insert(0.0) += e.length;
        }
    }
    let segment: Vec<Option<(SegmentId, f64)>> = sim
        .mesh()
        .elements
        .iter()
        .map(|e| e.segment.map(|sg| (sg, length[&sg])))
        .collect();
    let lb = sim.config().material.bending_length();
    let euler = std::f64::consts::PI.powi(2) * lb * lb; // P_E l² / EA with L = 1
    let mut compression: BTreeMap<SegmentId, f64> = BTreeMap::new();
    let mut bending: BTreeMap<SegmentId, f64> = BTreeMap::new();
    let (mut gamma, mut tau, mut sigma2) = (Vec::new(), Vec::new(), Vec::new());
    let mut iterations = 0;
    while !sim.is_finished() {
        let rec = match sim.step() {
            Ok(Some(r)) => r,
            Ok(None) => break,
            Err(e) => fail(&e.to_string()),
        };
        iterations += rec.row.newton_iterations;
        gamma.push(rec.row.gamma);
        tau.push(rec.row.tau);
        sigma2.push(rec.row.sigma2);
        for f in sim.element_forces() {
            if let Some((sg, l)) = segment[f.element.index()] {
                let r = -f.axial * l * l / euler;
                let v = compression.entry(sg).or_insert(f64::NEG_INFINITY);
                *v = v.max(r);
                let m = f.moment_a.abs().max(f.moment_b.abs()) * l / (lb * lb);
                let w = bending.entry(sg).or_insert(0.0);
                *w = w.max(m);
            }
        }
    }
    Run {
        gamma,
        tau,
        sigma2,
        compression,
        bending,
        unknowns: sim.n_unknowns(),
        iterations,
        cpu: cpu_seconds() - c0,
    }
}

/// The reference curve: (Γ, τ̄, σ̄2) per step.
fn reference() -> Vec<[f64; 3]> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(REFERENCE);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        fail(&format!(
            "{}: {e} (run the pareto example once)",
            path.display()
        ))
    });
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| fail(&e.to_string()));
    let steps = v["steps"]
        .as_array()
        .unwrap_or_else(|| fail("reference: no `steps`"));
    steps
        .iter()
        .map(|s| {
            let g = |k: usize| s[k].as_f64().unwrap_or_else(|| fail("reference: bad step"));
            [g(0), g(1), g(2)]
        })
        .collect()
}

/// The scaled error of the pareto example (largest over the grid and both quantities).
fn error(r: &Run, reference: &[[f64; 3]]) -> f64 {
    let at = |g: f64, col: usize| -> f64 {
        reference
            .iter()
            .min_by(|a, b| (a[0] - g).abs().total_cmp(&(b[0] - g).abs()))
            .map_or(f64::NAN, |s| s[col])
    };
    let grid: Vec<f64> = (1..=10).map(|k| 0.05 * k as f64).collect();
    let mut worst: f64 = 0.0;
    for (col, run) in [(1, &r.tau), (2, &r.sigma2)] {
        let floor = 0.05 * grid.iter().map(|&g| at(g, col).abs()).fold(0.0, f64::max);
        for &g in &grid {
            let k = r
                .gamma
                .iter()
                .position(|&x| (x - g).abs() < 1e-9)
                .unwrap_or_else(|| fail("a run has no step on a grid point"));
            let v_ref = at(g, col);
            worst = worst.max((run[k] - v_ref).abs() / v_ref.abs().max(floor));
        }
    }
    worst
}

fn flagged(peaks: &BTreeMap<SegmentId, f64>, threshold: f64) -> Vec<SegmentId> {
    peaks
        .iter()
        .filter(|(_, &r)| r >= threshold)
        .map(|(&sg, _)| sg)
        .collect()
}

/// Which per-segment peaks of a run a criterion reads.
type Peaks = fn(&Run) -> &BTreeMap<SegmentId, f64>;

struct Row {
    name: String,
    refined: usize,
    unknowns: usize,
    iterations: usize,
    cpu: f64,
    error: f64,
}

fn main() {
    let mut out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/adaptive.md");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => {
                out = args
                    .next()
                    .map(Into::into)
                    .unwrap_or_else(|| fail("--out needs a file"))
            }
            _ => fail(&format!(
                "unknown argument `{a}`; usage: adaptive [--out FILE]"
            )),
        }
    }
    let (date, commit, load0) = (
        report::utc_now(),
        report::commit(&[":!docs/adaptive.md"]),
        report::load_average(),
    );
    let (net, config) = builtin();
    let reference = reference();
    // Every run is the built-in scene with its mesh changed.
    let base = |fraction: Option<f64>| {
        Simulation::builder(net.clone())
            .config(config.clone())
            .max_element_fraction(fraction)
            .mesh_grading(0.0)
    };
    let mut rows: Vec<Row> = Vec::new();
    let push = |rows: &mut Vec<Row>, name: String, refined: usize, r: &Run, cpu: f64| {
        let row = Row {
            name,
            refined,
            unknowns: r.unknowns,
            iterations: r.iterations,
            cpu,
            error: error(r, &reference),
        };
        eprintln!(
            "{:<52} {:>5} {:>6} {:>4} {:>6.2} s {:>6.2} %",
            row.name,
            row.refined,
            row.unknowns,
            row.iterations,
            row.cpu,
            100.0 * row.error
        );
        rows.push(row);
    };
    let fine = run(base(Some(FINE)));
    let n_seg = fine.compression.len();
    push(
        &mut rows,
        "fine everywhere (equal 0.025 L, the default until 2026-12-18; CPU: the smaller of two runs)".into(),
        n_seg,
        &fine,
        fine.cpu,
    );
    for (coarse_name, coarse) in [("1 per segment", None), ("0.1 L", Some(0.1))] {
        let pilot = run(base(coarse));
        push(
            &mut rows,
            format!("coarse everywhere ({coarse_name})"),
            0,
            &pilot,
            pilot.cpu,
        );
        let criteria: [(&str, Peaks, &[f64]); 2] = [
            ("P ≥ {c} P_E", |r| &r.compression, &[0.05, 0.25]),
            ("\\|M\\| l/EI ≥ {c}", |r| &r.bending, &[0.3, 1.0, 3.0]),
        ];
        for (label, peaks, thresholds) in criteria {
            for &c in thresholds {
                for (source, flags_from, extra) in
                    [("oracle", &fine, 0.0), ("pilot", &pilot, pilot.cpu)]
                {
                    let segs = flagged(peaks(flags_from), c);
                    let n = segs.len();
                    let r = run(base(coarse).refine_segments(segs, FINE));
                    let what = label.replace("{c}", &c.to_string());
                    push(
                        &mut rows,
                        format!("{coarse_name}, 0.025 L where {what} ({source})"),
                        n,
                        &r,
                        r.cpu + extra,
                    );
                }
            }
        }
    }
    // The default again, last: the first run of the process also pays for its cold start, so
    // the default's time is the smaller of its two runs.
    let again = run(base(Some(FINE)));
    rows[0].cpu = rows[0].cpu.min(again.cpu);
    eprintln!("fine everywhere, again: {:.2} s", again.cpu);
    let md = markdown(&rows, n_seg, &date, &commit, &load0);
    if let Err(e) = std::fs::write(&out, md) {
        fail(&format!("{}: {e}", out.display()));
    }
    eprintln!("adaptive: wrote {}", out.display());
}

fn markdown(rows: &[Row], n_seg: usize, date: &str, commit: &str, load0: &str) -> String {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Refining only where the response needs it (issue 11 item 7)\n"
    );
    let _ = writeln!(
        md,
        "Regenerate with `cargo run --release -p mikado-workspace --example adaptive` (about two \
         minutes). This file is written by `examples/adaptive.rs`; its module docs define the \
         criteria, the oracle and the pilot. The error is that of [performance.md](performance.md) \
         (largest scaled τ̄ and σ̄2 error over Γ = 0.05 … 0.5 against the cached 16-per-segment \
         reference).\n"
    );
    let _ = writeln!(md, "- date: {date}\n- commit: {commit}");
    let _ = writeln!(
        md,
        "- machine: {}, one run at a time in this process; load average at the start / end: {load0} / {}",
        report::cpu_model(),
        report::load_average()
    );
    let _ = writeln!(
        md,
        "- scene: the built-in example of `mikado run` (RVE, ρ̄ 13, box 4L, l_b 1e-3 L, seed 1, \
         50 steps to Γ = 0.5), {n_seg} segments\n"
    );
    let _ = writeln!(
        md,
        "Each row meshes the listed segments at ≤ 0.025 L (`SimulationBuilder::refine_segments`) \
         and the others coarse. *oracle*: the segments flagged by the default (fine) run, whose \
         cost is not counted (a bound on what any adaptive scheme with that criterion could \
         save). *pilot*: flagged by the coarse run, whose CPU time is included.\n"
    );
    let _ = writeln!(
        md,
        "| mesh | refined segments | unknowns | Newton it. | CPU s | error |\n|---|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2} | {:.2} % |",
            r.name,
            r.refined,
            r.unknowns,
            r.iterations,
            r.cpu,
            100.0 * r.error
        );
    }
    let default = &rows[0];
    let within: Vec<&Row> = rows[1..].iter().filter(|r| r.error <= 0.01).collect();
    let best = within.iter().min_by(|a, b| a.cpu.total_cmp(&b.cpu));
    let _ = writeln!(md, "\n## Does it pay?\n");
    match best {
        Some(b) => {
            let _ = writeln!(
                md,
                "The cheapest refined mesh within 1 % is **{}**: {} unknowns, {:.2} CPU s at \
                 {:.2} %, against the default's {} unknowns and {:.2} s at {:.2} % \
                 ({:.0} % of its time).",
                b.name,
                b.unknowns,
                b.cpu,
                100.0 * b.error,
                default.unknowns,
                default.cpu,
                100.0 * default.error,
                100.0 * b.cpu / default.cpu
            );
        }
        None => {
            let _ = writeln!(md, "No refined mesh is within 1 %.");
        }
    }
    let pilots: Vec<&Row> = within
        .iter()
        .copied()
        .filter(|r| r.name.contains("pilot"))
        .collect();
    match pilots.iter().min_by(|a, b| a.cpu.total_cmp(&b.cpu)) {
        Some(p) => {
            let _ = writeln!(
                md,
                "The cheapest within 1 % that a run can find for itself (a pilot) is **{}** at \
                 {:.2} s ({:.0} % of the default's time).",
                p.name,
                p.cpu,
                100.0 * p.cpu / default.cpu
            );
        }
        None => {
            let _ = writeln!(
                md,
                "No pilot-flagged mesh is within 1 %: the coarse run flags the wrong segments."
            );
        }
    }
    let best_of = |key: &str| {
        rows.iter()
            .filter(|r| r.name.contains(key))
            .map(|r| r.error)
            .fold(f64::INFINITY, f64::min)
    };
    let _ = writeln!(
        md,
        "\nRefining the segments in compression gets the error down to {:.2} % at best (the \
         buckling criterion); refining by end moments, to {:.2} %. The error sits in segments \
         that bend through large end rotations (for which one cubic element's rotation \
         relative to its chord leaves its range of accuracy), not only in those that buckle. \
         The default mesh stays uniform unless a row above beats it within 1 % by a margin \
         worth a second run.",
        100.0 * best_of("P_E"),
        100.0 * best_of("l/EI"),
    );
    md
}
