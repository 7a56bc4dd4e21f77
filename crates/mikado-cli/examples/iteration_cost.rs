//! The cost of a Newton iteration against one bare factorisation on the built-in example of
//! `mikado run` (periodic RVE, ρ̄ = 13, box 4L × 4L, l_b/L = 1e-3, fixed box, Γ from 0 to 0.5 in
//! 50 steps, seed 1), the DEVELOPERS.md target "a Newton iteration within 3× of one bare
//! factorisation" (issue 10).
//!
//! Each repetition times, in this process and back to back (the machine is shared, so only the
//! ratio within one repetition means much): the whole curve (`Simulation::build` plus the 50
//! steps, CPU time of the process from `/proc/self/stat` and wall time), and the mean CPU time
//! of 200 bare factorisations of the tangent at the undeformed state through `mikado-solve` on the
//! simulation's own problem. It prints the Newton iterations of the curve, τ̄ at the last step
//! (to check that a change kept the curve) and the ratio of the cost per Newton iteration
//! (everything included: predictors, line searches, assembly, post-processing) to the bare
//! factorisation; the best repetition is the least disturbed by other load. The first
//! repetition also times the bare factorisation with each of faer's kernels forced
//! (`mikado_solve::CholeskyKernel`), and the other pieces of an iteration alone at the final
//! state (a tangent assembly, a gradient assembly, an energy, a back-substitution), so that the
//! ratio can be read as a budget.
//!
//! ```sh
//! cargo run --release -p mikado-cli --example iteration_cost -- [REPETITIONS] [FRACTION] [BOX]
//! ```
//!
//! `FRACTION` is the mesh's maximum element length in filament lengths (default: the library
//! default, 0.0275, graded 0.5), or `none` for one element per segment; `BOX` the side of the square box in
//! filament lengths (default 4, the built-in example; 8 for the issue's 8L target).

use mikado::{NoObserver, Simulation};
use mikado_network::{FilamentCount, GeneratorOptions, Network};
use mikado_solve::{CholeskyKernel, FaerLlt, System};
use std::hint::black_box;
use std::time::Instant;

#[path = "../../../examples/support/report.rs"]
#[allow(dead_code)] // the workspace examples' report helpers; only the CPU clock is used here
mod report;
use report::cpu_seconds;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(3);
    let fail = |what: &str| -> ! {
        eprintln!(
            "iteration_cost: {what}\nusage: iteration_cost [REPETITIONS] [FRACTION|none] [BOX]"
        );
        std::process::exit(2)
    };
    let fraction: Option<f64> = match std::env::args().nth(2).as_deref() {
        None => Some(mikado::DEFAULT_MAX_ELEMENT_FRACTION),
        Some("none") => None,
        Some(a) => Some(
            a.parse()
                .unwrap_or_else(|_| fail("FRACTION: a number or `none`")),
        ),
    };
    let side: f64 = std::env::args().nth(3).map_or(4.0, |a| {
        a.parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v > 0.0)
            .unwrap_or_else(|| fail("BOX: a box side > 0 in filament lengths"))
    });
    let opts = GeneratorOptions {
        box_size: [side, side],
        count: FilamentCount::Density(13.0),
        length: 1.0,
        seed: mikado::scene::DEFAULT_SEED,
        degeneracy: mikado_network::DegeneracyPolicy {
            coincidence_tolerance: mikado::scene::DEFAULT_MERGE_DISTANCE,
            ..Default::default()
        },
        ..Default::default()
    };
    let network = Network::generate(&opts).unwrap_or_else(|e| fail(&e.to_string()));
    let build = || {
        Simulation::builder(network.clone())
            .bending_length(1e-3)
            .max_element_fraction(fraction)
            .simple_shear(0.5, 50)
            .build()
            .unwrap_or_else(|e| fail(&e.to_string()))
    };
    for rep in 0..reps {
        let (c0, t0) = (cpu_seconds(), Instant::now());
        let mut sim = build();
        let failed = sim.run(&mut NoObserver).err();
        let (cpu, wall) = (cpu_seconds() - c0, t0.elapsed().as_secs_f64());
        if let Some(e) = failed {
            println!("step failure: {e}");
        }
        let newton: usize = sim.results().rows().map(|r| r.newton_iterations).sum();
        let tau = sim.results().last().map_or(f64::NAN, |r| r.row.tau);
        let bare_with = |kernel: CholeskyKernel| {
            let problem = sim.problem();
            let linear = FaerLlt::new().with_kernel(kernel);
            let mut system = System::new(problem, Box::new(linear)).expect("system");
            system
                .assemble(problem, &problem.zero_state())
                .expect("assembles");
            let n = 200;
            let c = cpu_seconds();
            for _ in 0..n {
                system.factorise(black_box(0.0)).expect("factorises");
            }
            (cpu_seconds() - c) / n as f64
        };
        let bare = bare_with(CholeskyKernel::Auto);
        let per_iteration = cpu / newton.max(1) as f64;
        println!(
            "rep {rep}: {} unknowns, {newton} Newton iterations, tau(last) = {tau:.12e}, curve \
             {cpu:.2} s CPU / {wall:.3} s wall, {:.3} ms CPU per Newton iteration, bare \
             factorisation {:.3} ms, ratio {:.2}",
            sim.n_unknowns(),
            per_iteration * 1e3,
            bare * 1e3,
            per_iteration / bare
        );
        if rep == 0 {
            println!(
                "  bare factorisation by kernel: simplicial {:.3} ms, supernodal {:.3} ms",
                bare_with(CholeskyKernel::Simplicial) * 1e3,
                bare_with(CholeskyKernel::Supernodal) * 1e3
            );
            // The other pieces of an iteration, each alone at the final state: the budget an
            // iteration spends besides its factorisation.
            let problem = sim.problem();
            let x = sim.unknowns().to_vec();
            let mut system = System::new(problem, Box::new(FaerLlt::new())).expect("system");
            system.assemble(problem, &x).expect("assembles");
            system.factorise(0.0).expect("factorises");
            let mut d = vec![0.0; x.len()];
            let n = 200;
            let time = |f: &mut dyn FnMut()| {
                let c = cpu_seconds();
                for _ in 0..n {
                    f();
                }
                (cpu_seconds() - c) / n as f64 * 1e3
            };
            let tangent = time(&mut || {
                black_box(system.assemble(problem, &x).expect("assembles"));
            });
            let gradient = time(&mut || {
                black_box(system.assemble_gradient(problem, &x).expect("assembles"));
            });
            let energy = time(&mut || {
                black_box(system.energy(problem, &x).expect("evaluates"));
            });
            system.assemble(problem, &x).expect("assembles");
            system.factorise(0.0).expect("factorises");
            let solve = time(&mut || system.newton_direction(&mut d).expect("solves"));
            println!(
                "  bare pieces at the last state (ms): tangent assembly {tangent:.3}, gradient \
                 {gradient:.3}, energy {energy:.3}, back-substitution {solve:.3}"
            );
        }
    }
}
