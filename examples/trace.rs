//! A Newton trace of one hard case (`tests/support/hardcases.rs`): per step its iterations, and
//! for every step with more than `--over N` iterations (default 30) one line per iteration —
//! energy, ‖r‖∞, ‖Δx‖∞, line-search step length α and Levenberg shift μ — the data from which
//! the long steps of `docs/hardcases.md` are read (issue 10).
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example trace -- CASE [--over N] [--steps A..B] \
//!     [--locate E1,E2,...] [--retraction] [--no-relaxation] [--patches N] [--predictor KIND]
//!     [--relaxation-threshold T] [--relax-after-corrections]
//! ```
//!
//! `--locate` prints the node, DOF, node kind and elements of the given global equations
//! (the indices the iteration lines of a debugger or of `Status::SingularTangent` name).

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

const USAGE: &str = "usage: trace CASE [--over N] [--steps A..B] [--locate E1,E2,...] \
                     [--retraction] [--no-relaxation] [--patches N] \
                     [--predictor tangent|hermite|secant|auto|none] [--relaxation-threshold T] \
                     [--relax-after-corrections]";

/// Prints `message` and the usage, and exits with status 2.
fn fail(message: &str) -> ! {
    eprintln!("trace: {message}\n{USAGE}");
    std::process::exit(2);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(name) = args.first() else {
        fail("no case given (`hardcases --list` lists them)");
    };
    let mut over = 30usize;
    let mut locate: Vec<usize> = Vec::new();
    let mut range = (0usize, usize::MAX);
    let mut options = mikado::SolverOptions::default();
    let mut k = 1;
    let value = |k: usize, flag: &str| -> String {
        args.get(k)
            .cloned()
            .unwrap_or_else(|| fail(&format!("{flag} needs a value")))
    };
    while k < args.len() {
        let flag = args[k].as_str();
        match flag {
            "--over" => {
                k += 1;
                over = value(k, flag)
                    .parse()
                    .unwrap_or_else(|_| fail("--over: allowed a count of iterations"));
            }
            "--steps" => {
                k += 1;
                let v = value(k, flag);
                let parsed = v
                    .split_once("..")
                    .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)));
                range = parsed.unwrap_or_else(|| fail("--steps: allowed A..B (step numbers)"));
            }
            "--locate" => {
                k += 1;
                locate = value(k, flag)
                    .split(',')
                    .map(|v| {
                        v.parse().unwrap_or_else(|_| {
                            fail("--locate: allowed equation numbers E1,E2,...")
                        })
                    })
                    .collect();
            }
            "--retraction" => options.retraction = true,
            "--predictor" => {
                k += 1;
                options.predictor = value(k, flag)
                    .parse()
                    .unwrap_or_else(|e: String| fail(&format!("--predictor: {e}")));
            }
            "--no-relaxation" => options.relaxation = false,
            "--relax-after-corrections" => options.relax_before_corrections = false,
            "--patches" => {
                k += 1;
                options.patches = value(k, flag)
                    .parse()
                    .unwrap_or_else(|_| fail("--patches: allowed a count (0: off)"));
            }
            "--relaxation-threshold" => {
                k += 1;
                options.relaxation_threshold = value(k, flag)
                    .parse()
                    .ok()
                    .filter(|t: &f64| t.is_finite() && *t >= 0.0)
                    .unwrap_or_else(|| {
                        fail("--relaxation-threshold: allowed a finite number >= 0")
                    });
            }
            other => fail(&format!("unknown argument `{other}`")),
        }
        k += 1;
    }
    let Some(case) = hardcases::by_name(name) else {
        fail(&format!("no case `{name}` (`hardcases --list` lists them)"));
    };
    let (network, _) = hardcases::network(&case.network).unwrap_or_else(|e| fail(&e));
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
    let mut sim = builder
        .build()
        .unwrap_or_else(|e| fail(&format!("the case does not build: {e}")));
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
            .map(|o| o.map(|rec| (rec.row.newton_iterations, rec.row.gamma, rec.row.tau)));
        let dump = || {
            for l in lines.lock().expect("trace lock").iter() {
                println!("{l}");
            }
        };
        match r {
            Ok(None) => break,
            Ok(Some((it, gamma, tau))) => {
                println!("step {step}: gamma {gamma:.4} iterations {it} tau {tau:.12e}");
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
