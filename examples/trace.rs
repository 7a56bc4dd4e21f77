//! A Newton trace of one hard case (`tests/support/hardcases.rs`): per step its iterations, and
//! for every step with more than `--over N` iterations (default 30) one line per iteration —
//! energy, ‖r‖∞, ‖Δx‖∞, line-search step length α and Levenberg shift μ — the data from which
//! the long steps of `docs/hardcases.md` are read (issue 10).
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example trace -- CASE [--over N] [--steps A..B] [--no-relaxation]
//! ```

#[allow(dead_code)]
#[path = "../tests/support/hardcases.rs"]
mod hardcases;

use mikado::{IterationInfo, Observer, Simulation};

use std::sync::{Arc, Mutex};

struct Trace {
    lines: Arc<Mutex<Vec<String>>>,
}

impl Observer for Trace {
    fn on_iteration(&mut self, i: &IterationInfo<'_>) {
        self.lines.lock().expect("trace lock").push(format!(
            "  it {:4}  E {:+.15e}  |r| {:.3e}  |dx| {:.3e}  a {:.3}  mu {:.1e}",
            i.iteration, i.energy, i.residual_norm, i.increment_norm, i.step_length, i.shift
        ));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(name) = args.first() else {
        eprintln!("usage: trace CASE [--over N] [--steps A..B] [--no-relaxation]");
        std::process::exit(2);
    };
    let mut over = 30usize;
    let mut locate: Vec<usize> = Vec::new();
    let mut range = (0usize, usize::MAX);
    let mut options = mikado::SolverOptions::default();
    let mut k = 1;
    while k < args.len() {
        match args[k].as_str() {
            "--over" => {
                k += 1;
                over = args[k].parse().expect("--over N");
            }
            "--steps" => {
                k += 1;
                let (a, b) = args[k].split_once("..").expect("--steps A..B");
                range = (a.parse().expect("A"), b.parse().expect("B"));
            }
            "--no-relaxation" => options.relaxation = false,
            "--locate" => {
                k += 1;
                locate = args[k]
                    .split(',')
                    .map(|v| v.parse().expect("equation"))
                    .collect();
            }
            other => panic!("unknown argument {other}"),
        }
        k += 1;
    }
    let case = hardcases::by_name(name).unwrap_or_else(|| panic!("no case {name}"));
    let (network, _) = hardcases::network(&case.network).expect("network");
    let lines = Arc::new(Mutex::new(Vec::new()));
    let mut builder = Simulation::builder(network)
        .observer(Box::new(Trace {
            lines: lines.clone(),
        }))
        .model(case.model)
        .crosslinks(case.crosslinks)
        .bending_length(case.bending_length)
        .solver_options(options);
    for s in &case.stages {
        builder = builder.stage(s.clone());
    }
    let mut sim = builder.build().expect("builds");
    for &e in &locate {
        let at = sim.locate(e);
        let kind = at.and_then(|(n, _)| sim.mesh().node(n)).map(|n| n.kind);
        let elems: Vec<usize> = at
            .map(|(n, _)| {
                (0..sim.mesh().elements.len())
                    .filter(|&k| sim.mesh().elements[k].nodes.contains(&n))
                    .collect()
            })
            .unwrap_or_default();
        let lens: Vec<String> = elems
            .iter()
            .map(|&k| format!("{:.2e}", sim.mesh().elements[k].length))
            .collect();
        println!("equation {e}: {at:?} {kind:?} elements {elems:?} lengths {lens:?}");
    }
    let mut step = 0usize;
    loop {
        lines.lock().expect("trace lock").clear();
        step += 1;
        let r = sim
            .step()
            .map(|o| o.map(|rec| (rec.row.newton_iterations, rec.row.gamma)));
        let dump = || {
            for l in lines.lock().expect("trace lock").iter() {
                println!("{l}");
            }
        };
        match r {
            Ok(None) => break,
            Ok(Some((it, gamma))) => {
                println!("step {step}: gamma {gamma:.4} iterations {it}");
                if it > over && step >= range.0 && step <= range.1 {
                    dump();
                }
            }
            Err(e) => {
                println!("step {step} failed: {e}");
                dump();
                break;
            }
        }
    }
}
