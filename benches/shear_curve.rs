//! End-to-end shear curves: the built-in example of `mikado run` (periodic RVE, ρ̄ = 13,
//! box 4L × 4L, l_b/L = 1e-3, fixed box U1 = U2 = 0, Γ from 0 to 0.5 in 50 steps, seed 1) and the
//! same at ρ̄ = 38; at ρ̄ = 13 with the default mesh (elements ≤ 0.025 L) and with one element per
//! segment (group `rho13_one_element_per_segment`).
//!
//! The timed part is the simulation, `Simulation::builder(network)…build()` plus the 50 steps,
//! from a pre-generated network (network generation is timed separately). Once per network the
//! bench prints the number of unknowns, the Newton iterations per step and the factorisations.
//! The facade does not expose the solver's factorisation counter, so factorisations are counted
//! from the iteration observer: one per nonlinear iteration, plus one for every iteration that
//! needed a Levenberg shift (a lower bound when a shift was retried more than once). A bare
//! factorisation of the tangent at the undeformed state is benched too, through `mikado-solve`
//! on the simulation's own problem, to compare a Newton iteration with it.
//!
//! Networks are generated as `mikado run` generates them: crossings closer than
//! `mikado::scene::DEFAULT_MERGE_DISTANCE` (1e-4 L) are merged. Both densities run at the
//! default residual tolerance (1e-8 EA).
//!
//! Targets (DEVELOPERS.md): ρ̄ = 13 in < 0.5 s, ρ̄ = 38 in < 10 s, ≤ 4 Newton iterations per step.
//!
//! Run: `cargo bench -p mikado-workspace --bench shear_curve -- --warm-up-time 1 --measurement-time 5`.

// `criterion_group!` generates an undocumented function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use mikado::{NoObserver, Observer, Simulation};
use mikado_network::{FilamentCount, GeneratorOptions, Network};
use mikado_solve::{FaerLlt, IterationInfo, System};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Seed of the built-in example.
const SEED: u64 = 1;

fn generator(density: f64) -> GeneratorOptions {
    GeneratorOptions {
        box_size: [4.0, 4.0],
        count: FilamentCount::Density(density),
        length: 1.0,
        seed: SEED,
        degeneracy: mikado_network::DegeneracyPolicy {
            coincidence_tolerance: mikado::scene::DEFAULT_MERGE_DISTANCE,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The two meshes compared: the default (elements ≤ 0.025 L) and one element per segment, the
/// coarse mesh the speed targets were set for (≈ 2.7k unknowns at ρ̄ = 13), whose τ̄ is 64 % /
/// 24 % / 16 % too high at Γ = 0.1 / 0.3 / 0.5 (`mikado::MeshOptions`).
#[derive(Clone, Copy)]
enum Mesh {
    Default,
    OneElementPerSegment,
}

impl Mesh {
    fn label(self) -> &'static str {
        match self {
            Mesh::Default => "",
            Mesh::OneElementPerSegment => "_one_element_per_segment",
        }
    }
}

fn simulation(network: Network, mesh: Mesh, tolerance: Option<f64>) -> Simulation {
    let mut b = Simulation::builder(network)
        .bending_length(1e-3)
        .simple_shear(0.5, 50);
    if let Mesh::OneElementPerSegment = mesh {
        b = b.max_element_fraction(None);
    }
    if let Some(t) = tolerance {
        b = b.tolerance(t);
    }
    b.build().expect("the built-in example builds")
}

/// Counts nonlinear iterations and (estimated) factorisations.
#[derive(Default)]
struct Counter {
    iterations: usize,
    factorisations: usize,
}

impl Observer for Counter {
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        if info.iteration > 0 {
            self.iterations += 1;
            self.factorisations += 1 + usize::from(info.shift > 0.0);
        }
    }
}

/// Runs the curve once, untimed by criterion, and prints its figures.
fn report(density: f64, network: &Network, mesh: Mesh, tolerance: Option<f64>) {
    let mut sim = simulation(network.clone(), mesh, tolerance);
    let n = sim.n_unknowns();
    let mut counter = Counter::default();
    let t = Instant::now();
    let failure = sim.run(&mut counter).err();
    let secs = t.elapsed().as_secs_f64();
    let steps = sim.results().steps.len();
    let newton: usize = sim.results().rows().map(|r| r.newton_iterations).sum();
    if let Some(e) = failure {
        println!(
            "rho = {density}{}: STEP FAILURE (the timed runs below time this failure too): {e}",
            mesh.label()
        );
    }
    let last_tau = sim.results().last().map(|r| r.row.tau).unwrap_or(f64::NAN);
    // One bare factorisation of the same pattern (the tangent at the undeformed state), timed
    // in this run so that the ratio below compares like with like on a shared machine.
    let bare = {
        let problem = sim.problem();
        let mut system = System::new(problem, Box::new(FaerLlt::new())).expect("system");
        system
            .assemble(problem, &problem.zero_state())
            .expect("assembles");
        let reps = 20;
        let t = Instant::now();
        for _ in 0..reps {
            system.factorise(black_box(0.0)).expect("factorises");
        }
        t.elapsed().as_secs_f64() / reps as f64
    };
    let per_iteration = secs / newton.max(1) as f64;
    println!(
        "rho = {density}{}: one bare factorisation {:.3} ms; the curve costs {:.3} ms per Newton \
         iteration (everything included: predictors, line searches, assembly, post-processing), \
         {:.2}x a bare factorisation",
        mesh.label(),
        bare * 1e3,
        per_iteration * 1e3,
        per_iteration / bare
    );
    println!(
        "rho = {density}{} (residual tolerance {}): {} filaments, {n} unknowns, {steps} steps, {:.2} Newton iterations/step \
         ({newton} total), ~{} factorisations (observer count), tau(last) = {last_tau:.6e}, \
         one untimed run {secs:.3} s wall",
        mesh.label(),
        tolerance.map_or("the facade default, 1e-6 relative".to_string(), |t| t.to_string()),
        network.filaments.len(),
        newton as f64 / steps.max(1) as f64,
        counter.factorisations,
    );
}

fn bench_density(
    c: &mut Criterion,
    density: f64,
    mesh: Mesh,
    measurement: Duration,
    tolerance: Option<f64>,
) {
    let opts = generator(density);
    let mut group = c.benchmark_group(format!("rho{density}{}", mesh.label()));
    group.sample_size(10);
    group.measurement_time(measurement);
    group.bench_function("generate", |b| {
        b.iter(|| Network::generate(black_box(&opts)).expect("generates"))
    });
    let network = Network::generate(&opts).expect("generates");
    // The untimed report and the factorisation set-up run only when their bench is selected
    // (a criterion filter such as `rho13` skips the rest).
    let mut system: Option<System> = None;
    group.bench_function("bare_factorisation", |b| {
        let system = system.get_or_insert_with(|| {
            // One bare factorisation of the tangent at the undeformed state.
            let sim = simulation(network.clone(), mesh, tolerance);
            let problem = sim.problem();
            let mut system = System::new(problem, Box::new(FaerLlt::new())).expect("system");
            system
                .assemble(problem, &problem.zero_state())
                .expect("assembles");
            system
        });
        b.iter(|| system.factorise(black_box(0.0)).expect("factorises"))
    });
    let mut reported = false;
    group.bench_function("shear_curve_50_steps", |b| {
        if !reported {
            report(density, &network, mesh, tolerance);
            reported = true;
        }
        b.iter(|| {
            let mut sim = simulation(network.clone(), mesh, tolerance);
            let failed = sim.run(&mut NoObserver).is_err();
            black_box((failed, sim.results().last().map(|r| r.row.tau)))
        })
    });
    group.finish();
}

fn shear_curves(c: &mut Criterion) {
    bench_density(c, 13.0, Mesh::Default, Duration::from_secs(5), None);
    bench_density(
        c,
        13.0,
        Mesh::OneElementPerSegment,
        Duration::from_secs(5),
        None,
    );
    // At ρ̄ = 38 (≈ 26k unknowns) a merge distance of 1e-6 L (the library's default before it
    // took the scene's, `mikado_network::DEFAULT_MERGE_DISTANCE`) leaves
    // segments of 3e-6 L and Newton stalls on step 1 at the default tolerance; with the scene
    // default 1e-4 L the curve converges all 50 steps at 1e-8 EA. One element per segment fails
    // there (step 34 of seed 2: folded elements), so only the default mesh is benched.
    bench_density(c, 38.0, Mesh::Default, Duration::from_secs(10), None);
}

criterion_group!(benches, shear_curves);
criterion_main!(benches);
