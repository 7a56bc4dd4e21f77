//! The hard cases of issue 10 ("Nonlinear solve through buckling", part 6): what each case is
//! and how one is run through the public facade.
//!
//! This file is the one definition of the suite. Two targets include it with `#[path]`:
//! `examples/hardcases.rs` (runs the suite, writes `docs/hardcases.md`) and `tests/hardcases.rs`
//! (a few cases as `#[ignore]`d tests). Neither keeps a copy.
//!
//! A case is a network recipe ([`NetworkSpec`]), a boundary model, a crosslink kind, a bending
//! length and its loading stages. [`run`] generates the network, builds the [`Simulation`] with
//! the facade's default solver settings (so the suite measures whatever the solver does today)
//! and steps it one load step at a time with [`Simulation::step`], checking a wall-clock cap
//! between steps. Every case ends in one [`Status`]:
//!
//! * converged: every stage finished (a stage with a free box height may end early, once
//!   `Γ = U12/ly` reaches its target; see `mikado::Stage::target`);
//! * a step failure of the solver (the facade's typed `StepFailure`: stage, step, reason);
//! * a timeout (the cap was exceeded between two steps; the converged steps are kept);
//! * a non-solver status: the network could not be generated, or the simulation could not be
//!   built (the facade's typed `BuildError`, e.g. "no load-bearing part is left after pruning"
//!   for a sparse network near percolation).
//!
//! The cap is checked between steps, so a case can overrun it by at most one step; one step is
//! itself bounded by the solver's iteration limit times the number of step cuts it may take.

use mikado::{Axis, BcSet, CrosslinkKind, Model, Network, Simulation, Stage};
use mikado_network::{DegeneracyPolicy, FilamentCount, FilamentSpec, GeneratorOptions};
use std::time::Instant;

/// Densities ρ̄ of the sweep.
pub const SWEEP_DENSITIES: [f64; 4] = [7.0, 13.0, 20.0, 38.0];
/// Bending lengths `l_b/L` of the sweep.
pub const SWEEP_BENDING_LENGTHS: [f64; 3] = [1e-2, 1e-3, 1e-4];
/// Box side of every case except the box-size cases, units of L.
pub const BOX: f64 = 4.0;
/// Bending length of the cases outside the sweep (the facade's default), units of L.
pub const DEFAULT_BENDING_LENGTH: f64 = 1e-3;
/// The distance along a filament between the placed crossing and an existing one, units of L.
pub const CLOSE_OFFSET: f64 = 1e-6;
/// The merge distance (crossing coincidence tolerance) of the close-crossings case, units of L.
pub const CLOSE_MERGE_DISTANCE: f64 = 1e-6;
/// The iteration bound the targets set for any single step.
pub const MAX_ITERATIONS_PER_STEP: usize = 50;

/// The kind of a hard case (one line of the list each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// ρ̄ × l_b × seed × model, box 4L, Γ to 0.5 in 50 steps.
    Sweep,
    /// RVE with a free box (F1 = F2 = 0) and no liquid, to Γ = 0.8.
    FreeBox,
    /// Hinged crosslinks (shared displacement, own rotations).
    Hinged,
    /// Large strain: Γ to 1.5.
    LargeStrain,
    /// Pre-compression by 5 % along e2 (F1 = 0), then shear at a fixed box.
    Precompression,
    /// A filament placed so that it crosses another 1e-6 L from an existing crossing.
    CloseCrossings,
    /// Larger boxes, 8L and 16L.
    LargeBox,
}

impl Kind {
    /// Every kind, in the order of the report.
    pub const ALL: [Kind; 7] = [
        Kind::Sweep,
        Kind::FreeBox,
        Kind::Hinged,
        Kind::LargeStrain,
        Kind::Precompression,
        Kind::CloseCrossings,
        Kind::LargeBox,
    ];

    /// One-line description for the report.
    pub fn description(self) -> &'static str {
        match self {
            Kind::Sweep => "ρ̄ ∈ {7, 13, 20, 38} × l_b ∈ {1e-2, 1e-3, 1e-4} L × seeds 1–6 (1–2 at ρ̄ 38) × {unit cell, RVE}; box 4L, fixed box, Γ to 0.5 in 50 steps",
            Kind::FreeBox => "RVE, F1 = F2 = 0 (bc free), no liquid, Γ to 0.8 in 80 steps (the stage ends once Γ = U12/ly reaches 0.8); ρ̄ 13, l_b 1e-3, box 4L",
            Kind::Hinged => "hinged crosslinks, RVE, fixed box, Γ to 0.5 in 50 steps; ρ̄ 13 and 20, l_b 1e-3, box 4L",
            Kind::LargeStrain => "RVE, fixed box, Γ to 1.5 in 150 steps; ρ̄ 13, l_b 1e-3, box 4L",
            Kind::Precompression => "RVE, compression ε2 = ln 0.95 (box height −5 %) with F1 = 0 in 10 steps, then Γ to 0.5 in 50 steps at that fixed box; ρ̄ 13, l_b 1e-3, box 4L",
            Kind::CloseCrossings => "the generated ρ̄ 13 network (box 4L, merge distance 1e-6 L) plus one filament perpendicular to filament A, placed to cross A 1e-6 L from A's crossing with B (so three crossings lie within about 2e-6 L); RVE, fixed box, Γ to 0.5 in 50 steps, l_b 1e-3",
            Kind::LargeBox => "RVE, fixed box, Γ to 0.5 in 50 steps; ρ̄ 13, l_b 1e-3, boxes 8L and 16L",
        }
    }

    /// Short name, the first component of the case names.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Sweep => "sweep",
            Kind::FreeBox => "free-box",
            Kind::Hinged => "hinged",
            Kind::LargeStrain => "large-strain",
            Kind::Precompression => "precompression",
            Kind::CloseCrossings => "close-crossings",
            Kind::LargeBox => "box",
        }
    }
}

/// How a case's network is made.
#[derive(Clone, Debug, PartialEq)]
pub enum NetworkSpec {
    /// A generated network (straight filaments of length 1), with the merge distance that
    /// `mikado run` uses for generated networks (`mikado::scene::DEFAULT_MERGE_DISTANCE`).
    Generated {
        /// ρ̄ = N L²/(lx ly).
        density: f64,
        /// Box side (square box), units of L.
        box_side: f64,
        /// Generator seed.
        seed: u64,
    },
    /// A generated network plus one filament placed to cross a filament `offset` from one of its
    /// crossings, built as a filament list with merge distance `merge_distance`
    /// (see [`close_crossings_network`]).
    CloseCrossings {
        /// ρ̄ of the generated part.
        density: f64,
        /// Box side, units of L.
        box_side: f64,
        /// Generator seed.
        seed: u64,
        /// Arc distance along the crossed filament from the existing crossing, units of L.
        offset: f64,
        /// Crossing coincidence tolerance, units of L.
        merge_distance: f64,
    },
}

/// One hard case.
#[derive(Clone, Debug)]
pub struct Case {
    /// Unique name, `/`-separated components (kind first), e.g. `sweep/rho13/lb1e-3/seed1/rve`.
    pub name: String,
    /// Its kind.
    pub kind: Kind,
    /// Its network.
    pub network: NetworkSpec,
    /// Boundary model.
    pub model: Model,
    /// Crosslink kind.
    pub crosslinks: CrosslinkKind,
    /// `l_b/L`.
    pub bending_length: f64,
    /// Loading stages, in order.
    pub stages: Vec<Stage>,
    /// Part of the `--quick` subset.
    pub quick: bool,
}

impl Case {
    /// Load steps scheduled over all stages.
    pub fn scheduled_steps(&self) -> usize {
        self.stages.iter().map(|s| s.steps).sum()
    }
}

fn lb_name(lb: f64) -> String {
    format!("{lb:e}")
}

fn rho_name(rho: f64) -> String {
    format!("{rho}")
}

/// Every case of the suite, in report order.
pub fn all() -> Vec<Case> {
    let shear = |g: f64, steps: usize| vec![Stage::simple_shear(g, steps)];
    let generated = |density: f64, box_side: f64, seed: u64| NetworkSpec::Generated {
        density,
        box_side,
        seed,
    };
    let mut cases = Vec::new();
    for &rho in &SWEEP_DENSITIES {
        let seeds = if rho >= 38.0 { 2 } else { 6 };
        for &lb in &SWEEP_BENDING_LENGTHS {
            for seed in 1..=seeds {
                for model in [Model::UnitCell, Model::Rve] {
                    cases.push(Case {
                        name: format!(
                            "sweep/rho{}/lb{}/seed{seed}/{}",
                            rho_name(rho),
                            lb_name(lb),
                            model.name()
                        ),
                        kind: Kind::Sweep,
                        network: generated(rho, BOX, seed),
                        model,
                        crosslinks: CrosslinkKind::Rigid,
                        bending_length: lb,
                        stages: shear(0.5, 50),
                        quick: rho == 13.0 && seed <= 2,
                    });
                }
            }
        }
    }
    let rve =
        |name: String, kind: Kind, network: NetworkSpec, stages: Vec<Stage>, quick: bool| Case {
            name,
            kind,
            network,
            model: Model::Rve,
            crosslinks: CrosslinkKind::Rigid,
            bending_length: DEFAULT_BENDING_LENGTH,
            stages,
            quick,
        };
    for seed in 1..=2 {
        cases.push(rve(
            format!("free-box/rho13/seed{seed}"),
            Kind::FreeBox,
            generated(13.0, BOX, seed),
            vec![Stage::simple_shear(0.8, 80).bc(BcSet::Free)],
            true,
        ));
    }
    for rho in [13.0, 20.0] {
        for seed in 1..=2 {
            let mut c = rve(
                format!("hinged/rho{}/seed{seed}", rho_name(rho)),
                Kind::Hinged,
                generated(rho, BOX, seed),
                shear(0.5, 50),
                rho == 13.0 && seed == 1,
            );
            c.crosslinks = CrosslinkKind::Hinged;
            cases.push(c);
        }
    }
    for seed in 1..=2 {
        cases.push(rve(
            format!("large-strain/rho13/seed{seed}"),
            Kind::LargeStrain,
            generated(13.0, BOX, seed),
            shear(1.5, 150),
            seed == 1,
        ));
    }
    for seed in 1..=2 {
        cases.push(rve(
            format!("precompression/rho13/seed{seed}"),
            Kind::Precompression,
            generated(13.0, BOX, seed),
            vec![
                Stage::uniaxial(Axis::E2, 0.95_f64.ln(), 10).named("precompression"),
                Stage::simple_shear(0.5, 50),
            ],
            true,
        ));
    }
    for seed in 1..=2 {
        cases.push(rve(
            format!("close-crossings/rho13/seed{seed}"),
            Kind::CloseCrossings,
            NetworkSpec::CloseCrossings {
                density: 13.0,
                box_side: BOX,
                seed,
                offset: CLOSE_OFFSET,
                merge_distance: CLOSE_MERGE_DISTANCE,
            },
            shear(0.5, 50),
            true,
        ));
    }
    for side in [8.0, 16.0] {
        cases.push(rve(
            format!("box/{side}L/rho13/seed1"),
            Kind::LargeBox,
            generated(13.0, side, 1),
            shear(0.5, 50),
            false,
        ));
    }
    cases
}

/// The case called `name`, if there is one.
pub fn by_name(name: &str) -> Option<Case> {
    all().into_iter().find(|c| c.name == name)
}

/// A generated network with crossing coincidence tolerance `merge_distance` (units of L).
fn generate(
    density: f64,
    box_side: f64,
    seed: u64,
    merge_distance: f64,
) -> Result<Network, String> {
    Network::generate(&GeneratorOptions {
        box_size: [box_side, box_side],
        count: FilamentCount::Density(density),
        length: 1.0,
        seed,
        degeneracy: DegeneracyPolicy {
            coincidence_tolerance: merge_distance,
            ..DegeneracyPolicy::default()
        },
        ..GeneratorOptions::default()
    })
    .map_err(|e| format!("generating ρ̄ {density}, box {box_side}L, seed {seed}: {e}"))
}

/// The network of a [`NetworkSpec::CloseCrossings`] case, and a note on what was built.
///
/// The generated network (merge distance `merge_distance`) is turned into its filament list.
/// Its first two-filament crossing (in crosslink order) that lies in the middle half of both
/// filaments, at an angle φ between them with 0.5 ≤ |cos φ| ≤ 0.87 (30°–60°), is the anchor:
/// filament A, B cross at P. A new filament of length 1 is centred at `P + offset · t_A` and
/// perpendicular to A, so it crosses A `offset` along A from P, and crosses B about
/// `offset · |tan φ|` along itself from there. The list is built again with the same merge
/// distance, the path of a `--filaments` network.
pub fn close_crossings_network(
    density: f64,
    box_side: f64,
    seed: u64,
    offset: f64,
    merge_distance: f64,
) -> Result<(Network, String), String> {
    let base = generate(density, box_side, seed, merge_distance)?;
    let anchor = base.crosslinks.iter().find_map(|c| {
        let [a, b] = c.members.as_slice() else {
            return None;
        };
        let fa = &base.filaments[a.filament.index()];
        let fb = &base.filaments[b.filament.index()];
        let mid = |s: f64, l: f64| (0.25 * l..=0.75 * l).contains(&s);
        if !(mid(a.arc, fa.length) && mid(b.arc, fb.length)) {
            return None;
        }
        let (ta, tb) = (fa.tangent_at(a.arc), fb.tangent_at(b.arc));
        let cos = (ta[0] * tb[0] + ta[1] * tb[1]).abs();
        (0.5..=0.87)
            .contains(&cos)
            .then(|| (fa.point_at(a.arc), ta, cos, a.filament, b.filament))
    });
    let Some((p, ta, cos, fa, fb)) = anchor else {
        return Err("no crossing of the generated network fits the close-crossings recipe".into());
    };
    let q = [p[0] + offset * ta[0], p[1] + offset * ta[1]];
    let theta = ta[1].atan2(ta[0]) + std::f64::consts::FRAC_PI_2;
    let mut list = base.filament_list();
    list.filaments
        .push(FilamentSpec::new(q[0], q[1], theta, 1.0));
    let net = mikado_network::NetworkBuilder::new(list.box_size)
        .filaments(list.filaments)
        .degeneracy(DegeneracyPolicy {
            coincidence_tolerance: merge_distance,
            ..DegeneracyPolicy::default()
        })
        .build()
        .map_err(|e| format!("building the close-crossings filament list: {e}"))?;
    let shortest = net
        .segments
        .iter()
        .map(|s| s.length)
        .fold(f64::INFINITY, f64::min);
    let tan = (1.0 - cos * cos).sqrt() / cos;
    let merged = net
        .crosslinks
        .iter()
        .filter(|c| c.members.len() > 2)
        .count();
    let note = format!(
        "filament {} placed across filament {} (A) {offset:e} L from its crossing with {} (B), |tan φ| = {tan:.2}; merge distance {merge_distance:e} L; {} crosslinks, {merged} of them joining 3 or more filaments (merged crossings); shortest segment {shortest:.3e} L (before pruning)",
        net.filaments.len() - 1,
        fa.index(),
        fb.index(),
        net.crosslinks.len(),
    );
    Ok((net, note))
}

/// The network of a spec, with a note (empty for a plain generated network).
pub fn network(spec: &NetworkSpec) -> Result<(Network, String), String> {
    match *spec {
        NetworkSpec::Generated {
            density,
            box_side,
            seed,
        } => generate(
            density,
            box_side,
            seed,
            mikado::scene::DEFAULT_MERGE_DISTANCE,
        )
        .map(|n| (n, String::new())),
        NetworkSpec::CloseCrossings {
            density,
            box_side,
            seed,
            offset,
            merge_distance,
        } => close_crossings_network(density, box_side, seed, offset, merge_distance),
    }
}

/// How a case ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Every stage finished.
    Converged,
    /// A load step failed in the solver (the facade's `StepFailure`, displayed).
    StepFailed(String),
    /// The wall-clock cap was exceeded between two steps.
    Timeout {
        /// The cap, seconds.
        cap: f64,
    },
    /// The network could not be generated or built.
    Network(String),
    /// The simulation could not be built (the facade's `BuildError`, displayed), e.g. no
    /// load-bearing part after pruning.
    Build(String),
}

/// The three counts of the report's summary line, plus timeouts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    /// Converged.
    Converged,
    /// Failed by the solver.
    SolverFailure,
    /// Stopped by the time cap.
    Timeout,
    /// A status that is not the solver's (network or build).
    NonSolver,
}

impl Status {
    /// The summary category.
    pub fn category(&self) -> Category {
        match self {
            Status::Converged => Category::Converged,
            Status::StepFailed(_) => Category::SolverFailure,
            Status::Timeout { .. } => Category::Timeout,
            Status::Network(_) | Status::Build(_) => Category::NonSolver,
        }
    }

    /// Text for the report's status column.
    pub fn describe(&self) -> String {
        match self {
            Status::Converged => "converged".into(),
            Status::StepFailed(m) => format!("solver failure: {m}"),
            Status::Timeout { cap } => format!("timeout (cap {cap} s, checked between steps)"),
            Status::Network(m) => format!("network: {m}"),
            Status::Build(m) => format!("not built: {m}"),
        }
    }
}

/// What one case gave.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Unknowns of the nonlinear system, once built.
    pub unknowns: Option<usize>,
    /// Steps scheduled over all stages.
    pub scheduled: usize,
    /// Newton iterations of each converged step (all step cuts of the step included).
    pub iterations: Vec<usize>,
    /// Γ of the last converged step.
    pub last_gamma: Option<f64>,
    /// τ̄ = τL/EA of the last converged step (to compare solver versions: a converged state is
    /// right to the reaction tolerance, so two solvers agree on it to about 1e-7 relative
    /// unless they land on different branches).
    pub last_tau: Option<f64>,
    /// How it ended.
    pub status: Status,
    /// Wall clock of the whole case (network, build, steps), seconds.
    pub seconds: f64,
    /// A note on the network (close-crossings case), or empty.
    pub note: String,
}

impl Outcome {
    /// Mean Newton iterations per converged step.
    pub fn mean_iterations(&self) -> Option<f64> {
        (!self.iterations.is_empty())
            .then(|| self.iterations.iter().sum::<usize>() as f64 / self.iterations.len() as f64)
    }

    /// The most Newton iterations of any converged step.
    pub fn worst_iterations(&self) -> Option<usize> {
        self.iterations.iter().copied().max()
    }
}

/// Runs `case`, stopping with [`Status::Timeout`] once more than `max_seconds` of wall clock
/// have passed after a step (`f64::INFINITY`: no cap). The simulation uses the facade's
/// default solver settings, serially.
pub fn run(case: &Case, max_seconds: f64) -> Outcome {
    run_with(case, max_seconds, &mikado::SolverOptions::default())
}

/// [`run`] with the given solver options (the report's `--solver-option` variants).
pub fn run_with(case: &Case, max_seconds: f64, options: &mikado::SolverOptions) -> Outcome {
    let t0 = Instant::now();
    let mut out = Outcome {
        unknowns: None,
        scheduled: case.scheduled_steps(),
        iterations: Vec::new(),
        last_gamma: None,
        last_tau: None,
        status: Status::Converged,
        seconds: 0.0,
        note: String::new(),
    };
    let finish = |mut out: Outcome, status: Status| {
        out.status = status;
        out.seconds = t0.elapsed().as_secs_f64();
        out
    };
    let network = match network(&case.network) {
        Ok((n, note)) => {
            out.note = note;
            n
        }
        Err(e) => return finish(out, Status::Network(e)),
    };
    let mut builder = Simulation::builder(network)
        .model(case.model)
        .crosslinks(case.crosslinks)
        .bending_length(case.bending_length)
        .solver_options(*options);
    for s in &case.stages {
        builder = builder.stage(s.clone());
    }
    let mut sim = match builder.build() {
        Ok(s) => s,
        Err(e) => return finish(out, Status::Build(e.to_string())),
    };
    out.unknowns = Some(sim.n_unknowns());
    loop {
        match sim.step() {
            Ok(None) => return finish(out, Status::Converged),
            Ok(Some(record)) => {
                out.iterations.push(record.row.newton_iterations);
                out.last_gamma = Some(record.row.gamma);
                out.last_tau = Some(record.row.tau);
            }
            Err(failure) => return finish(out, Status::StepFailed(failure.to_string())),
        }
        if !sim.is_finished() && t0.elapsed().as_secs_f64() > max_seconds {
            return finish(out, Status::Timeout { cap: max_seconds });
        }
    }
}
