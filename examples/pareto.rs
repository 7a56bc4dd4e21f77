//! The Pareto report of issue 11 (items 2 and 3): seconds per curve against error, for the
//! element and solver variants, measured against a converged reference per test network, written
//! to `docs/performance.md`.
//!
//! **Scene.** The built-in example of `mikado run` (RVE, rigid crosslinks, fixed box
//! `U1 = U2 = 0`, simple shear to Γ = 0.5, 4L × 4L box) at the test network's density ρ̄, bending
//! length l_b and seed. Every variant changes one or two options of that scene's configuration
//! ([`mikado::Scene::config`]); the unchanged configuration is the `default` variant (the
//! element count of equal elements ≤ 0.0275 L, graded 0.5 toward the crosslinks, arc-length
//! axial strain, Newton with `LLᵀ` and the relaxation of segment
//! interiors (no retraction of trial points), tolerance 1e-6, 50 steps).
//!
//! **Reference.** The same scene at `--reference-elements` (16) equal elements per segment (and
//! no element over 0.025 L, the default limit when the cached curves were computed), Newton at
//! the tolerance `--reference-tolerance` (1e-8) in `--reference-steps` (200) steps. The element
//! floor of one bending length stays (`MeshOptions::min_element_bending_lengths`), so a segment
//! shorter than 2 l_b stays one element. The curve is cached as JSON under
//! `--cache-dir` (default `docs/pareto-reference/`), one file per network and scene, named by the
//! network and a hash of the key string that lists every setting the curve depends on (density,
//! box, seed, l_b, model, stage, the reference mesh and solver settings); a file whose key does
//! not match is recomputed, and `--recompute-reference` forces it.
//!
//! **Error of a run** ([`curve_error`]): at each Γ of [`GRID`] (0.05, 0.1, …, 0.5), the run's τ̄ and
//! σ̄2 (linear interpolation between its steps, from the unstrained state at Γ = 0) are compared
//! with the reference's: `|v − v_ref| / max(|v_ref|, 5 % · max over the grid of |v_ref|)`; a
//! point's error is the larger of the τ̄ and σ̄2 errors, the run's error the largest over the
//! grid. A run that does not reach Γ = 0.5 (step failure, time cap) has no error (incomplete).
//!
//! **Branch flags** ([`flag_branches`]): past an instability two methods can land on different
//! branches. A grid point is flagged when (a) the reference has passed an instability by then
//! (a step where its τ̄ falls, or where its differential modulus is not positive), and (b) the
//! point's error exceeds both [`BRANCH_MIN`] (1 %) and [`BRANCH_JUMP`] (3) times the largest
//! unflagged error at the grid points before it (the discretisation trend). The first grid point
//! is never flagged. The report gives the error over all points and over the unflagged ones; the
//! Pareto front and the "fastest within 1 %" use the error over unflagged points averaged over
//! the seeds (the ensemble), and the flagged count is shown next to it.
//!
//! **Timing.** Every run (and the reference) is a child process (this program with `--child`), so
//! runs do not share allocator state and a run past its time cap is killed. The seconds per curve
//! are the child's CPU time (utime + stime of `/proc/self/stat`, 100 ticks/s assumed) from the
//! start of `build` (prune, mesh, symbolic analysis) to the last step; network generation is
//! excluded (the same for every variant). The machine may be shared, so Newton iterations and
//! factorisations, which are noise-free, are given too, and the load average is recorded.
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example pareto -- --quick   # < 5 min (reference cached)
//! cargo run --release -p mikado-workspace --example pareto              # the full set (hours)
//! # options: --densities 13,38  --bending-lengths 1e-3,1e-4  --seeds 1,2,3
//! #          --variants SUBSTR[,SUBSTR..] (run the variants whose name contains one of them)
//! #          --max-seconds-per-run S (default 600; quick 120)  --fire-seconds S (default 600; quick 60)
//! #          --reference-elements N (16)  --reference-steps N (200)  --reference-tolerance T (1e-8)
//! #          --reference-seconds S (default 7200)  --recompute-reference  --cache-dir DIR
//! #          --no-refinement-check (skip the reference at half the elements per segment)
//! #          --out FILE (default docs/performance.md)  --list (print the variants and exit)
//! ```

#[path = "support/report.rs"]
#[allow(dead_code)] // each example uses part of it
mod report;
use report::cpu_seconds;

use mikado::{
    AxialStrain, Config, Globalisation, LinearSolverKind, Overrides, PredictorKind, Scene,
    Simulation, SolverKind,
};
use std::fmt::Write as _;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The shear strains at which a run is compared with the reference.
pub const GRID: [f64; 10] = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5];
/// The floor of the error's scale, as a fraction of the reference curve's largest |value| on the
/// grid (issue 11: "so that tiny values early on do not dominate").
pub const FLOOR_FRACTION: f64 = 0.05;
/// A point past an instability is flagged when its error exceeds this many times the trend.
pub const BRANCH_JUMP: f64 = 3.0;
/// … and this absolute error (relative units).
pub const BRANCH_MIN: f64 = 0.01;
/// The box edge of the test networks (units of L), as in the built-in example.
const BOX: f64 = 4.0;

// ---------------------------------------------------------------------------------------------
// The error metric.

/// A sampled curve: `(Γ, τ̄, σ̄2)` per converged step, Γ increasing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    /// `(Γ, τ̄, σ̄2)` per converged step.
    pub points: Vec<(f64, f64, f64)>,
}

impl Curve {
    /// `(τ̄, σ̄2)` at `gamma`, linearly interpolated between the steps that bracket it, the
    /// unstrained state (Γ = 0, no stress) counting as the first point. `None` beyond the last
    /// step (a step closer than 1e-9 in Γ counts as reaching it).
    pub fn at(&self, gamma: f64) -> Option<(f64, f64)> {
        let mut prev = (0.0, 0.0, 0.0);
        for &p in &self.points {
            if (p.0 - gamma).abs() <= 1e-9 {
                return Some((p.1, p.2));
            }
            if prev.0 < gamma && gamma < p.0 {
                let w = (gamma - prev.0) / (p.0 - prev.0);
                return Some((prev.1 + w * (p.1 - prev.1), prev.2 + w * (p.2 - prev.2)));
            }
            prev = p;
        }
        None
    }
}

/// Per grid point of [`GRID`]: the τ̄ and σ̄2 errors of `run` against `reference`, each scaled by
/// `max(|ref|, FLOOR_FRACTION · max over the grid of |ref|)`, `None` where the run has no value.
/// `None` for every point if the reference misses a grid point.
pub fn point_errors_split(run: &Curve, reference: &Curve) -> Vec<Option<(f64, f64)>> {
    let refs: Option<Vec<(f64, f64)>> = GRID.iter().map(|&g| reference.at(g)).collect();
    let Some(refs) = refs else {
        return vec![None; GRID.len()];
    };
    let floor_t = FLOOR_FRACTION * refs.iter().map(|r| r.0.abs()).fold(0.0, f64::max);
    let floor_s = FLOOR_FRACTION * refs.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    let rel = |v: f64, r: f64, floor: f64| {
        let scale = r.abs().max(floor);
        if scale > 0.0 {
            (v - r).abs() / scale
        } else if v == r {
            0.0
        } else {
            f64::INFINITY
        }
    };
    GRID.iter()
        .zip(&refs)
        .map(|(&g, &(rt, rs))| {
            run.at(g)
                .map(|(t, s)| (rel(t, rt, floor_t), rel(s, rs, floor_s)))
        })
        .collect()
}

/// Per grid point: the point's error, the larger of its τ̄ and σ̄2 errors
/// ([`point_errors_split`]).
pub fn point_errors(run: &Curve, reference: &Curve) -> Vec<Option<f64>> {
    point_errors_split(run, reference)
        .into_iter()
        .map(|e| e.map(|(t, s)| t.max(s)))
        .collect()
}

/// The run's error: the largest point error, `None` if any grid point is missing.
pub fn curve_error(run: &Curve, reference: &Curve) -> Option<f64> {
    max_of(&point_errors(run, reference), &[false; GRID.len()])
}

/// The error at the run's own steps: the largest error (same scales as [`point_errors_split`])
/// over the run's steps with Γ in `[GRID[0], GRID[last]]`, against the reference interpolated
/// there. It leaves out the error of interpolating the run between its steps, which the grid
/// error includes (a 25-step run has no step at Γ = 0.05). `None` if the run has no such step or
/// the reference misses a grid point.
pub fn own_step_error(run: &Curve, reference: &Curve) -> Option<f64> {
    let refs: Vec<(f64, f64)> = GRID
        .iter()
        .map(|&g| reference.at(g))
        .collect::<Option<_>>()?;
    let floor_t = FLOOR_FRACTION * refs.iter().map(|r| r.0.abs()).fold(0.0, f64::max);
    let floor_s = FLOOR_FRACTION * refs.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    let (lo, hi) = (GRID[0] - 1e-9, GRID[GRID.len() - 1] + 1e-9);
    let mut worst: Option<f64> = None;
    for &(g, t, s) in run.points.iter().filter(|p| p.0 >= lo && p.0 <= hi) {
        let (rt, rs) = reference.at(g)?;
        let e =
            ((t - rt).abs() / rt.abs().max(floor_t)).max((s - rs).abs() / rs.abs().max(floor_s));
        worst = Some(worst.map_or(e, |w: f64| w.max(e)));
    }
    worst
}

/// The largest of `errors` over the points not `excluded`; `None` if one is missing.
fn max_of(errors: &[Option<f64>], excluded: &[bool]) -> Option<f64> {
    let mut m = 0.0f64;
    for (e, &x) in errors.iter().zip(excluded) {
        let e = (*e)?;
        if !x {
            m = m.max(e);
        }
    }
    Some(m)
}

/// The branch flags of the points (see the module docs): `past_instability[i]` says whether the
/// reference has passed an instability at grid point `i`.
pub fn flag_branches(errors: &[Option<f64>], past_instability: &[bool]) -> Vec<bool> {
    let mut trend: Option<f64> = None;
    errors
        .iter()
        .zip(past_instability)
        .map(|(e, &past)| {
            let Some(e) = *e else { return false };
            let jump = match trend {
                None => false,
                Some(t) => past && e > BRANCH_MIN && e > BRANCH_JUMP * t,
            };
            if !jump {
                trend = Some(trend.map_or(e, |t| t.max(e)));
            }
            jump
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Networks, variants and runs.

/// A test network and its scene.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Net {
    density: f64,
    bending_length: f64,
    seed: u64,
}

impl Net {
    fn scene(&self) -> Result<Scene, String> {
        let mut s = Scene::builtin_example();
        s.apply(&Overrides {
            density: Some(self.density),
            box_size: Some([BOX, BOX]),
            seed: Some(self.seed),
            bending_length: Some(self.bending_length),
            ..Default::default()
        })
        .map_err(|e| e.to_string())?;
        Ok(s)
    }

    fn label(&self) -> String {
        format!(
            "rho{}_lb{:e}_seed{}",
            self.density, self.bending_length, self.seed
        )
    }
}

/// Settings of the reference curve.
#[derive(Clone, Copy, Debug)]
struct RefSettings {
    elements: usize,
    steps: usize,
    tolerance: f64,
}

/// A variant: a name, the group it is reported in, and the change to the scene's configuration.
struct Variant {
    name: String,
    group: &'static str,
    apply: Box<dyn Fn(&mut Config)>,
    /// In the `--quick` selection.
    quick: bool,
    /// FIRE: capped by `--fire-seconds`.
    fire: bool,
}

fn variant(
    name: impl Into<String>,
    group: &'static str,
    quick: bool,
    apply: impl Fn(&mut Config) + 'static,
) -> Variant {
    Variant {
        name: name.into(),
        group,
        apply: Box::new(apply),
        quick,
        fire: false,
    }
}

/// `n` equal elements per segment.
fn per_segment(c: &mut Config, n: usize) {
    c.mesh.grading = 0.0;
    c.mesh.elements_per_segment = n;
    c.mesh.max_element_fraction = None;
    c.mesh.max_element_length = None;
}

/// Equal elements no longer than `h` L.
fn max_length(c: &mut Config, h: f64) {
    c.mesh.grading = 0.0;
    c.mesh.elements_per_segment = 1;
    c.mesh.max_element_fraction = Some(h);
    c.mesh.max_element_length = None;
}

fn steps(c: &mut Config, n: usize) {
    if let Some(s) = c.stages.last_mut() {
        s.steps = n;
    }
}

/// Every variant, in report order. The name is the key of `--variants` and of the child runs.
fn variants() -> Vec<Variant> {
    let mut v = vec![variant(
        "default (graded 0.5, 0.0275 L, arc-length, Newton LLT, tol 1e-6, 50 steps)",
        "default",
        true,
        |_| {},
    )];
    for n in [1, 2, 4, 8] {
        v.push(variant(
            format!("{n} per segment"),
            "mesh",
            true,
            move |c| per_segment(c, n),
        ));
    }
    // (0.025 L: the default until 2026-12-18.)
    for h in [0.2, 0.1, 0.05, 0.025] {
        v.push(variant(format!("max {h} L"), "mesh", true, move |c| {
            max_length(c, h)
        }));
    }
    // Elements graded toward the crosslinks (`MeshOptions::grading`): the same counts as the
    // equal mesh of the same maximum length, shorter next to the crosslinks.
    // (Graded 0.5 at 0.0275 L is the default.)
    for (a, h, quick) in [
        (0.5, 0.025, true),
        (0.8, 0.025, false),
        (0.5, 0.03, true),
        (0.5, 0.05, true),
        (0.5, 0.1, false),
    ] {
        v.push(variant(
            format!("graded {a}, max {h} L"),
            "mesh",
            quick,
            move |c| {
                max_length(c, h);
                c.mesh.grading = a;
            },
        ));
    }
    for a in [AxialStrain::Chord, AxialStrain::ChordWithBowing] {
        let s = a.name();
        v.push(variant(
            format!("{s}, default mesh"),
            "axial strain",
            true,
            move |c| c.mesh.axial_strain = a,
        ));
        for n in [1, 2, 4] {
            v.push(variant(
                format!("{s}, {n} per segment"),
                "axial strain",
                n <= 2,
                move |c| {
                    per_segment(c, n);
                    c.mesh.axial_strain = a;
                },
            ));
        }
        v.push(variant(
            format!("{s}, max 0.05 L"),
            "axial strain",
            false,
            move |c| {
                max_length(c, 0.05);
                c.mesh.axial_strain = a;
            },
        ));
    }
    v.push(variant("Newton LDLT", "linear solver", true, |c| {
        c.solver.linear_solver = Some(LinearSolverKind::Ldlt)
    }));
    for n in [50, 200, 1000] {
        v.push(variant(
            format!("incremental, {n} steps"),
            "scheme",
            n <= 200,
            move |c| {
                c.solver.kind = SolverKind::Incremental;
                steps(c, n);
            },
        ));
    }
    for (name, kind, quick) in [
        ("FIRE", SolverKind::Fire, true),
        ("FIRE + Newton polish", SolverKind::FireNewton, false),
    ] {
        let mut f = variant(name, "scheme", quick, move |c| c.solver.kind = kind);
        f.fire = true;
        v.push(f);
    }
    for n in [25, 100] {
        v.push(variant(format!("{n} steps"), "steps", true, move |c| {
            steps(c, n)
        }));
    }
    for (name, p) in [
        ("hermite predictor", PredictorKind::Hermite),
        ("secant predictor", PredictorKind::Secant),
        ("auto predictor", PredictorKind::Auto),
        ("no predictor", PredictorKind::None),
    ] {
        v.push(variant(
            name,
            "solver options",
            matches!(p, PredictorKind::Secant | PredictorKind::Hermite),
            move |c| c.solver.predictor = p,
        ));
    }
    // The solver issue's choices that are options: the retraction of trial points (off by
    // default since the relaxation runs at trial points). `NewtonSettings::backtrack_floor` is
    // not an option of the scene or the facade.
    v.push(variant("retraction on", "solver options", true, |c| {
        c.solver.retraction = true
    }));
    v.push(variant("relaxation off", "solver options", true, |c| {
        c.solver.relaxation = false
    }));
    // Newton's crosslink patches and the relaxation threshold (the segments whose own step is
    // below it are left to the global step): each against its off setting.
    v.push(variant("no patches", "solver options", true, |c| {
        c.solver.patches = 0
    }));
    v.push(variant(
        "relaxation threshold 0 (every failing segment)",
        "solver options",
        true,
        |c| c.solver.relaxation_threshold = 0.0,
    ));
    v.push(variant("trust region", "solver options", false, |c| {
        c.solver.globalisation = Globalisation::TrustRegion
    }));
    v.push(variant("parallel assembly", "solver options", false, |c| {
        c.solver.parallel_assembly = true
    }));
    for t in [1e-4, 1e-8] {
        v.push(variant(
            format!("tol {t:e}"),
            "solver options",
            t > 1e-5,
            move |c| c.solver.tolerance = t,
        ));
    }
    // Combinations the single-option variants point at: the step count does not change a
    // converged Newton curve where it does not cross an instability, so the finer meshes at 25
    // steps.
    for (name, h, s, quick) in [
        ("8 per segment, 25 steps", None, 25, true),
        ("max 0.05 L, 25 steps", Some(0.05), 25, true),
        ("max 0.1 L, 25 steps", Some(0.1), 25, true),
        ("8 per segment, tol 1e-4, 25 steps", None, 25, false),
    ] {
        v.push(variant(name, "combinations", quick, move |c| {
            match h {
                Some(h) => max_length(c, h),
                None => per_segment(c, 8),
            }
            steps(c, s);
            if name.contains("tol 1e-4") {
                c.solver.tolerance = 1e-4;
            }
        }));
    }
    for (name, n, a, s, quick) in [
        (
            "chord, 1 per segment, 25 steps",
            1,
            AxialStrain::Chord,
            25,
            true,
        ),
        (
            "chord, 2 per segment, 25 steps",
            2,
            AxialStrain::Chord,
            25,
            true,
        ),
        (
            "arc-length, 2 per segment, 25 steps",
            2,
            AxialStrain::ArcLength,
            25,
            false,
        ),
    ] {
        v.push(variant(name, "combinations", quick, move |c| {
            per_segment(c, n);
            c.mesh.axial_strain = a;
            steps(c, s);
        }));
    }
    v
}

/// Variants the issue asks for that are not options of the facade.
const SKIPPED: &[(&str, &str)] = &[
    (
        "exact periodic ties against penalty ties",
        "`mikado_rve::Periodicity::PenaltyTie` exists in mikado-rve, but neither `SimulationBuilder` nor the scene can select it",
    ),
    (
        "the line search's backtracking floor",
        "`mikado_solve::NewtonSettings::backtrack_floor` exists in mikado-solve, but neither `SolverOptions` nor the scene can set it",
    ),
];

/// The reference's configuration change.
fn reference_apply(c: &mut Config, r: RefSettings) {
    c.mesh.elements_per_segment = r.elements;
    // Equal elements no longer than 0.025 L, whatever the defaults: the cached curves were
    // computed so, and the cache key names neither.
    c.mesh.grading = 0.0;
    c.mesh.max_element_fraction = Some(0.025);
    c.solver.tolerance = r.tolerance;
    // Named in the cache key: the retraction changes the reference's iteration counts (not its
    // converged curve), so a cached file says which it was computed with.
    c.solver.retraction = true;
    steps(c, r.steps);
}

/// The child: runs one variant (or the reference) of one network and prints JSON lines:
/// `{"start":…}`, one `{"step":…}` per converged step, `{"end":…}`.
fn child(net: Net, which: &str, r: RefSettings) -> Result<(), String> {
    let scene = net.scene()?;
    let network = scene
        .network
        .source(std::path::Path::new("."))
        .and_then(|s| s.load())
        .map_err(|e| format!("network: {e}"))?;
    let mut config = scene.config().map_err(|e| e.to_string())?;
    if which == "reference" {
        reference_apply(&mut config, r);
    } else {
        let vs = variants();
        let v = vs
            .iter()
            .find(|v| v.name == which)
            .ok_or(format!("no variant named `{which}`"))?;
        (v.apply)(&mut config);
    }
    let wall0 = Instant::now();
    let cpu0 = cpu_seconds();
    let built = Simulation::builder(network)
        .config(config)
        .keep_states(false)
        .build();
    let mut sim = match built {
        Ok(s) => s,
        Err(e) => {
            println!(
                "{}",
                serde_json::json!({"end": {"failure": format!("build: {e}")}})
            );
            return Ok(());
        }
    };
    println!(
        "{}",
        serde_json::json!({"start": {"unknowns": sim.n_unknowns()}})
    );
    let failure = loop {
        match sim.step() {
            Ok(None) => break None,
            Ok(Some(rec)) => {
                let r = &rec.row;
                println!(
                    "{}",
                    serde_json::json!({"step": {
                        "gamma": r.gamma, "tau": r.tau, "sigma2": r.sigma2,
                        "differential_modulus": r.differential_modulus.filter(|k| k.is_finite()),
                        "iterations": r.newton_iterations, "factorisations": rec.factorisations,
                        "cpu": cpu_seconds() - cpu0, "wall": wall0.elapsed().as_secs_f64(),
                    }})
                );
            }
            Err(e) => break Some(e.to_string()),
        }
    };
    println!(
        "{}",
        serde_json::json!({"end": {
            "failure": failure, "cpu": cpu_seconds() - cpu0, "wall": wall0.elapsed().as_secs_f64()
        }})
    );
    Ok(())
}

/// One converged step of a run.
#[derive(Clone, Debug)]
struct StepLine {
    gamma: f64,
    tau: f64,
    sigma2: f64,
    differential_modulus: Option<f64>,
    iterations: usize,
    factorisations: usize,
}

/// What a run gave.
#[derive(Clone, Debug, Default)]
struct RunResult {
    unknowns: usize,
    steps: Vec<StepLine>,
    failure: Option<String>,
    /// Killed at the time cap (seconds).
    capped: Option<f64>,
    cpu: f64,
    wall: f64,
}

impl RunResult {
    fn curve(&self) -> Curve {
        Curve {
            points: self
                .steps
                .iter()
                .map(|s| (s.gamma, s.tau, s.sigma2))
                .collect(),
        }
    }
    fn iterations(&self) -> usize {
        self.steps.iter().map(|s| s.iterations).sum()
    }
    fn factorisations(&self) -> usize {
        self.steps.iter().map(|s| s.factorisations).sum()
    }
    fn gamma_end(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.gamma)
    }
}

fn parse_line(line: &str, out: &mut RunResult) -> bool {
    let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
        return false;
    };
    let f = |o: &serde_json::Value, k: &str| o.get(k).and_then(|x| x.as_f64());
    let u =
        |o: &serde_json::Value, k: &str| o.get(k).and_then(|x| x.as_u64()).unwrap_or(0) as usize;
    if let Some(s) = v.get("start") {
        out.unknowns = u(s, "unknowns");
    } else if let Some(s) = v.get("step") {
        out.steps.push(StepLine {
            gamma: f(s, "gamma").unwrap_or(f64::NAN),
            tau: f(s, "tau").unwrap_or(f64::NAN),
            sigma2: f(s, "sigma2").unwrap_or(f64::NAN),
            differential_modulus: f(s, "differential_modulus"),
            iterations: u(s, "iterations"),
            factorisations: u(s, "factorisations"),
        });
        out.cpu = f(s, "cpu").unwrap_or(out.cpu);
        out.wall = f(s, "wall").unwrap_or(out.wall);
    } else if let Some(e) = v.get("end") {
        out.failure = e.get("failure").and_then(|x| x.as_str()).map(String::from);
        out.cpu = f(e, "cpu").unwrap_or(out.cpu);
        out.wall = f(e, "wall").unwrap_or(out.wall);
        return true;
    }
    false
}

/// Runs `which` on `net` in a child process, killed after `cap` seconds of wall time.
fn run_child(net: Net, which: &str, r: RefSettings, cap: f64) -> RunResult {
    let mut out = RunResult::default();
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            out.failure = Some(format!("current_exe: {e}"));
            return out;
        }
    };
    let spawned = Command::new(exe)
        .args([
            "--child".to_string(),
            which.to_string(),
            "--densities".into(),
            net.density.to_string(),
            "--bending-lengths".into(),
            net.bending_length.to_string(),
            "--seeds".into(),
            net.seed.to_string(),
            "--reference-elements".into(),
            r.elements.to_string(),
            "--reference-steps".into(),
            r.steps.to_string(),
            "--reference-tolerance".into(),
            r.tolerance.to_string(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn();
    let mut childp = match spawned {
        Ok(c) => c,
        Err(e) => {
            out.failure = Some(format!("spawn: {e}"));
            return out;
        }
    };
    let Some(stdout) = childp.stdout.take() else {
        out.failure = Some("no stdout".into());
        let _ = childp.kill();
        let _ = childp.wait();
        return out;
    };
    let (tx, rx) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs_f64(cap.min(1e7));
    let mut ended = false;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        match rx.recv_timeout(left.min(Duration::from_millis(500))) {
            Ok(line) => {
                if parse_line(&line, &mut out) {
                    ended = true;
                    break;
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    if !ended {
        if Instant::now() >= deadline {
            out.capped = Some(cap);
            out.cpu = out.cpu.max(cap);
            let _ = childp.kill();
        } else if out.failure.is_none() {
            out.failure = Some("the child ended without a result".into());
        }
    }
    let _ = childp.wait();
    let _ = reader.join();
    out
}

// ---------------------------------------------------------------------------------------------
// The reference cache.

fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The cache key: every setting the reference curve depends on.
fn reference_key(net: Net, r: RefSettings) -> String {
    format!(
        "builtin scene (rve, rigid, fixed box, simple shear to 0.5), box {BOX}x{BOX}, rho {}, seed {}, l_b {:e}, \
         merge distance default; reference: {} elements per segment (floor 1 l_b), newton llt tangent predictor \
         retraction on, tolerance {:e}, {} steps",
        net.density, net.seed, net.bending_length, r.elements, r.tolerance, r.steps
    )
}

/// The reference of `net`: from the cache, or computed (and cached when complete). Returns the
/// result and whether it came from the cache.
fn reference(
    net: Net,
    r: RefSettings,
    dir: &std::path::Path,
    recompute: bool,
    cap: f64,
) -> (RunResult, bool, PathBuf) {
    let key = reference_key(net, r);
    let path = dir.join(format!("{}_{:016x}.json", net.label(), fnv(&key)));
    if !recompute {
        if let Some(res) = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .filter(|v| v.get("key").and_then(|k| k.as_str()) == Some(key.as_str()))
            .and_then(|v| {
                let mut res = RunResult {
                    unknowns: v.get("unknowns")?.as_u64()? as usize,
                    cpu: v.get("cpu_seconds")?.as_f64()?,
                    wall: v.get("wall_seconds")?.as_f64()?,
                    ..Default::default()
                };
                for s in v.get("steps")?.as_array()? {
                    let a = s.as_array()?;
                    res.steps.push(StepLine {
                        gamma: a.first()?.as_f64()?,
                        tau: a.get(1)?.as_f64()?,
                        sigma2: a.get(2)?.as_f64()?,
                        differential_modulus: a.get(3).and_then(|x| x.as_f64()),
                        iterations: a.get(4)?.as_u64()? as usize,
                        factorisations: a.get(5)?.as_u64()? as usize,
                    });
                }
                Some(res)
            })
        {
            return (res, true, path);
        }
    }
    eprintln!("pareto: computing the reference of {} ({key})", net.label());
    let res = run_child(net, "reference", r, cap);
    if res.failure.is_none() && res.capped.is_none() {
        let doc = serde_json::json!({
            "key": key,
            "unknowns": res.unknowns,
            "cpu_seconds": res.cpu,
            "wall_seconds": res.wall,
            "load_average": report::load_average(),
            "columns": ["gamma", "tau", "sigma2", "differential_modulus", "newton_iterations", "factorisations"],
            "steps": res.steps.iter().map(|s| serde_json::json!([
                s.gamma, s.tau, s.sigma2, s.differential_modulus, s.iterations, s.factorisations
            ])).collect::<Vec<_>>(),
        });
        if let Err(e) = std::fs::create_dir_all(dir).and_then(|()| {
            std::fs::write(
                &path,
                serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n",
            )
        }) {
            eprintln!(
                "pareto: could not cache the reference at {}: {e}",
                path.display()
            );
        }
    }
    (res, false, path)
}

/// Per grid point: whether the reference has passed an instability by then (a step where its τ̄
/// falls, or whose differential modulus is not positive or not defined).
fn past_instability(reference: &RunResult) -> (Vec<bool>, Option<f64>) {
    let mut first: Option<f64> = None;
    let mut prev_tau = 0.0;
    for s in &reference.steps {
        let unstable = s.tau < prev_tau || !s.differential_modulus.is_some_and(|k| k > 0.0);
        if unstable && first.is_none() {
            first = Some(s.gamma);
        }
        prev_tau = s.tau;
    }
    let flags = GRID
        .iter()
        .map(|&g| first.is_some_and(|f| f <= g + 1e-12))
        .collect();
    (flags, first)
}

// ---------------------------------------------------------------------------------------------
// Arguments, report.

struct Args {
    quick: bool,
    densities: Vec<f64>,
    bending_lengths: Vec<f64>,
    seeds: Vec<u64>,
    filters: Vec<String>,
    max_seconds: f64,
    fire_seconds: f64,
    reference: RefSettings,
    reference_seconds: f64,
    recompute: bool,
    check_refinement: bool,
    cache: PathBuf,
    out: PathBuf,
    list: bool,
    child: Option<String>,
    raw: Vec<String>,
}

const USAGE: &str =
    "usage: pareto [--quick] [--densities D,..] [--bending-lengths LB,..] [--seeds S,..] \
[--variants SUBSTR,..] [--max-seconds-per-run S] [--fire-seconds S] [--reference-elements N] \
[--reference-steps N] [--reference-tolerance T] [--reference-seconds S] [--recompute-reference] \
[--no-refinement-check] \
[--cache-dir DIR] [--out FILE] [--list]";

fn list<T: std::str::FromStr>(name: &str, v: &str) -> Result<Vec<T>, String>
where
    T::Err: std::fmt::Display,
{
    v.split(',')
        .map(|s| {
            s.trim()
                .parse::<T>()
                .map_err(|e| format!("{name}: `{s}`: {e}"))
        })
        .collect()
}

fn positive(name: &str, v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|x| *x > 0.0)
        .ok_or(format!("{name} `{v}`: allowed a number > 0"))
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let quick = raw.iter().any(|a| a == "--quick");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut a = Args {
        quick,
        densities: if quick { vec![13.0] } else { vec![13.0, 38.0] },
        bending_lengths: if quick { vec![1e-3] } else { vec![1e-3, 1e-4] },
        seeds: if quick { vec![1] } else { vec![1, 2, 3] },
        filters: Vec::new(),
        max_seconds: if quick { 120.0 } else { 600.0 },
        fire_seconds: if quick { 60.0 } else { 600.0 },
        reference: RefSettings {
            elements: 16,
            steps: 200,
            tolerance: 1e-8,
        },
        reference_seconds: 7200.0,
        recompute: false,
        check_refinement: true,
        cache: root.join("docs/pareto-reference"),
        out: root.join("docs/performance.md"),
        list: false,
        child: None,
        raw: raw.clone(),
    };
    let mut it = raw.into_iter();
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--quick" => {}
            "--list" => a.list = true,
            "--recompute-reference" => a.recompute = true,
            "--no-refinement-check" => a.check_refinement = false,
            "--child" => a.child = Some(value("--child")?),
            "--densities" => a.densities = list("--densities", &value("--densities")?)?,
            "--bending-lengths" => {
                a.bending_lengths = list("--bending-lengths", &value("--bending-lengths")?)?
            }
            "--seeds" => a.seeds = list("--seeds", &value("--seeds")?)?,
            "--variants" => {
                a.filters = value("--variants")?
                    .split(',')
                    .map(|s| s.trim().to_string())
                    .collect()
            }
            "--max-seconds-per-run" => {
                a.max_seconds = positive(&arg, &value(&arg)?)?;
            }
            "--fire-seconds" => a.fire_seconds = positive(&arg, &value(&arg)?)?,
            "--reference-seconds" => a.reference_seconds = positive(&arg, &value(&arg)?)?,
            "--reference-tolerance" => {
                a.reference.tolerance = positive(&arg, &value(&arg)?)?;
            }
            "--reference-elements" | "--reference-steps" => {
                let v = value(&arg)?;
                let n = v
                    .parse::<usize>()
                    .ok()
                    .filter(|n| *n >= 1)
                    .ok_or(format!("{arg} `{v}`: allowed an integer >= 1"))?;
                if arg == "--reference-elements" {
                    a.reference.elements = n;
                } else {
                    a.reference.steps = n;
                }
            }
            "--cache-dir" => a.cache = PathBuf::from(value("--cache-dir")?),
            "--out" => a.out = PathBuf::from(value("--out")?),
            "--help" | "-h" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
    }
    Ok(a)
}

fn machine() -> String {
    let cpu = report::cpu_model();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores available (runs are sequential, one at a time)")
}

/// One variant's run on one network, scored.
struct Scored {
    variant: usize,
    net: Net,
    run: RunResult,
    errors: Vec<Option<f64>>,
    /// [`own_step_error`] (complete runs only).
    own: Option<f64>,
    /// The τ̄ and σ̄2 parts of `errors`.
    split: Vec<Option<(f64, f64)>>,
    flags: Vec<bool>,
}

impl Scored {
    /// The largest τ̄ and σ̄2 errors over the unflagged points, when complete.
    fn split_unflagged(&self) -> Option<(f64, f64)> {
        self.error_unflagged()?;
        let mut m = (0.0f64, 0.0f64);
        for (e, &f) in self.split.iter().zip(&self.flags) {
            if let (Some((t, s)), false) = (e, f) {
                m = (m.0.max(*t), m.1.max(*s));
            }
        }
        Some(m)
    }
    fn error(&self) -> Option<f64> {
        if self.run.failure.is_some() || self.run.capped.is_some() {
            return None;
        }
        max_of(&self.errors, &[false; GRID.len()])
    }
    fn error_unflagged(&self) -> Option<f64> {
        if self.run.failure.is_some() || self.run.capped.is_some() {
            return None;
        }
        max_of(&self.errors, &self.flags)
    }
}

/// The refinement check of a reference: the elements per segment of the coarser reference, its
/// largest τ̄ and σ̄2 errors against the reference (`None` if incomplete), and whether it came
/// from the cache.
type Refinement = (usize, Option<(f64, f64)>, bool);

/// One reference, for the report.
struct RefInfo {
    net: Net,
    run: RunResult,
    cached: bool,
    path: PathBuf,
    first_instability: Option<f64>,
    /// The check of the refinement: the reference at half the elements per segment, its error
    /// against this one (τ̄ and σ̄2 parts), and whether it came from the cache.
    refinement: Option<Refinement>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn pct(e: Option<f64>) -> String {
    e.map_or("incomplete".into(), |e| {
        if e.is_finite() {
            format!("{:.2} %", 100.0 * e)
        } else {
            "∞".into()
        }
    })
}

/// The indices of `points` (seconds, error) on the Pareto front: no other point is at least as
/// fast and at least as accurate, and strictly better in one.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            !points
                .iter()
                .any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

struct Header {
    command: String,
    date: String,
    commit: String,
    machine: String,
    load_start: String,
    uptime_start: String,
}

fn uptime() -> String {
    Command::new("uptime")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| format!("load average {}", report::load_average()))
}

fn report(
    h: &Header,
    args: &Args,
    vs: &[Variant],
    refs: &[RefInfo],
    scored: &[Scored],
    elapsed: (f64, f64),
    done: bool,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Speed against error (issue 11)\n");
    if !done {
        let _ = writeln!(
            md,
            "> **Incomplete: the run is still going or was interrupted.**\n"
        );
    }
    let _ = writeln!(
        md,
        "Regenerate with `{}`{}. This file is written by `examples/pareto.rs`; its module docs define the \
         reference, the error, the branch flags and the timing in full. The scaling table (boxes of 4 to 32 L, \
         growth exponents, orderings) is in [scaling.md](scaling.md), written by `examples/scaling.rs`.\n",
        h.command,
        if args.quick {
            let networks =
                args.densities.len() * args.bending_lengths.len() * args.seeds.len();
            format!(
                " (the quick selection of the most informative variants, here on {} network{}; \
                 the full set is the same command without `--quick`)",
                networks,
                if networks == 1 { "" } else { "s" }
            )
        } else {
            String::new()
        }
    );
    let _ = writeln!(md, "- date: {}", h.date);
    let _ = writeln!(md, "- commit: {}", h.commit);
    let _ = writeln!(md, "- machine: {}", h.machine);
    let _ = writeln!(md, "- `uptime` at the start: {}", h.uptime_start);
    let _ = writeln!(
        md,
        "- load average at the start / end: {} / {}",
        h.load_start,
        report::load_average()
    );
    let _ = writeln!(
        md,
        "- total: {:.0} s wall, {:.0} s CPU of the children\n",
        elapsed.0, elapsed.1
    );
    let r = args.reference;
    let _ = writeln!(md, "## Method\n");
    let _ = writeln!(
        md,
        "- **Scene:** the built-in example of `mikado run` (RVE, rigid crosslinks, fixed box U1 = U2 = 0, simple shear \
         to Γ = 0.5, box {BOX}L × {BOX}L) at each network's ρ̄, l_b and seed. The `default` variant is that scene \
         unchanged: the element count of equal elements ≤ 0.0275 L, graded 0.5 toward the crosslinks (not shorter than l_b), arc-length axial strain, Newton with LLᵀ and \
         relaxation of segment interiors (no retraction), tangent predictor, tolerance 1e-6, 50 steps. Every other variant changes what its name says."
    );
    let _ = writeln!(
        md,
        "- **Reference:** {} elements per segment (the floor of one l_b per element stays: a segment under 2 l_b \
         stays one element), Newton at tolerance {:e}, {} steps (ΔΓ = {}). Cached in `{}` (one JSON file per network \
         and scene, keyed by a string of every setting; reruns read it, `--recompute-reference` recomputes). \
         The refinement check is the same reference at half the elements per segment (cached too): its error \
         against the reference, in the references table, bounds how far the reference itself is from converged \
         (issue 11 asks for 16 per segment or a τ̄ change below 1e-4 between refinements).",
        r.elements,
        r.tolerance,
        r.steps,
        0.5 / r.steps as f64,
        args.cache
            .strip_prefix(env!("CARGO_MANIFEST_DIR"))
            .unwrap_or(&args.cache)
            .display()
    );
    let _ = writeln!(
        md,
        "- **Error:** at Γ = 0.05, 0.1, …, 0.5, |v − v_ref| / max(|v_ref|, {} % of the reference's largest |v| on \
         the grid) for v = τ̄ and v = σ̄2 (runs interpolated linearly between their steps); the largest over both and \
         the grid. Incomplete runs (a step failure or the time cap) have none. The grid error includes the \
         error of interpolating a run between its steps (a 25-step run has no step at Γ = 0.05, 0.15, …); \
         *error at own steps* leaves it out: the same scaled error at the run's own steps in [0.05, 0.5], \
         against the reference (ΔΓ = 0.0025) interpolated there.",
        100.0 * FLOOR_FRACTION
    );
    let _ = writeln!(
        md,
        "- **Branch flags:** a grid point is flagged when the reference has passed an instability by then (a \
         reference step where τ̄ falls or the differential modulus is not positive) and the point's error exceeds \
         {} % and {}× the largest unflagged error at the earlier grid points (the discretisation trend); the first \
         grid point is never flagged. Flagged points are where the run and the reference may sit on different \
         branches; judge them by the seed ensemble.",
        100.0 * BRANCH_MIN,
        BRANCH_JUMP
    );
    let _ = writeln!(
        md,
        "- **Front:** per (ρ̄, l_b), on the mean over seeds of the CPU seconds and of the error over unflagged points \
         (incomplete runs are not on it). `*` marks the front.\n- **Time:** CPU seconds of the child process from \
         `build` (prune, mesh, analyse) to the last step, network generation excluded; cap per run {} s, FIRE {} s \
         (a capped run is killed and reported as such). Newton iterations and factorisations are summed over the \
         steps (noise-free).\n",
        args.max_seconds, args.fire_seconds
    );

    let mut groups: Vec<(f64, f64)> = Vec::new();
    for n in refs.iter().map(|r| r.net) {
        if !groups.contains(&(n.density, n.bending_length)) {
            groups.push((n.density, n.bending_length));
        }
    }
    let mut summary = String::new();
    for &(d, lb) in &groups {
        let _ = writeln!(md, "## ρ̄ {d}, l_b {lb:e} L\n");
        let _ = writeln!(md, "References:\n");
        let _ = writeln!(
            md,
            "| seed | unknowns | CPU s | Newton it. | factorisations | τ̄(0.5) | σ̄2(0.5) | first instability Γ | refinement check: error of half the elements (τ̄ / σ̄2) | file |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
        for ri in refs
            .iter()
            .filter(|r| r.net.density == d && r.net.bending_length == lb)
        {
            let last = ri.run.curve().at(0.5);
            let _ = writeln!(
                md,
                "| {} | {} | {:.1}{} | {} | {} | {} | {} | {} | {} | `{}` |",
                ri.net.seed,
                ri.run.unknowns,
                ri.run.cpu,
                if ri.cached { " (cached)" } else { "" },
                ri.run.iterations(),
                ri.run.factorisations(),
                last.map_or("-".into(), |v| format!("{:.5e}", v.0)),
                last.map_or("-".into(), |v| format!("{:.5e}", v.1)),
                ri.first_instability
                    .map_or("none".into(), |g| format!("{g:.4}")),
                match ri.refinement {
                    None => "not run".to_string(),
                    Some((n, None, _)) => format!("{n} per segment: incomplete"),
                    Some((n, Some((t, s)), c)) => format!(
                        "{n} per segment: {} / {}{}",
                        pct(Some(t)),
                        pct(Some(s)),
                        if c { " (cached)" } else { "" }
                    ),
                },
                ri.path
                    .file_name()
                    .map_or(String::new(), |f| f.to_string_lossy().into_owned()),
            );
            if let Some(f) = &ri.run.failure {
                let _ = writeln!(md, "\nReference failed: {f}\n");
            }
            if let Some(c) = ri.run.capped {
                let _ = writeln!(md, "\nReference capped at {c} s.\n");
            }
        }
        let _ = writeln!(md);
        // Aggregate per variant.
        struct Agg {
            v: usize,
            seeds: usize,
            complete: usize,
            unknowns: f64,
            cpu: f64,
            wall: f64,
            iterations: f64,
            factorisations: f64,
            err_all: Option<f64>,
            err_unflagged: Option<f64>,
            err_unflagged_max: Option<f64>,
            split: Option<(f64, f64)>,
            own: Option<f64>,
            flagged: usize,
            note: String,
        }
        let mut aggs: Vec<Agg> = Vec::new();
        for (vi, _) in vs.iter().enumerate() {
            let runs: Vec<&Scored> = scored
                .iter()
                .filter(|s| s.variant == vi && s.net.density == d && s.net.bending_length == lb)
                .collect();
            if runs.is_empty() {
                continue;
            }
            let all_complete = runs.iter().all(|s| s.error().is_some());
            let f =
                |g: &dyn Fn(&Scored) -> f64| mean(&runs.iter().map(|s| g(s)).collect::<Vec<_>>());
            let errs = |g: &dyn Fn(&Scored) -> Option<f64>| -> Option<Vec<f64>> {
                runs.iter().map(|s| g(s)).collect()
            };
            let mut note = Vec::new();
            for s in &runs {
                if let Some(c) = s.run.capped {
                    note.push(format!(
                        "seed {}: capped at {c} s, Γ reached {:.3}",
                        s.net.seed,
                        s.run.gamma_end()
                    ));
                } else if let Some(e) = &s.run.failure {
                    note.push(format!(
                        "seed {}: failed at Γ {:.3}: {e}",
                        s.net.seed,
                        s.run.gamma_end()
                    ));
                }
            }
            aggs.push(Agg {
                v: vi,
                seeds: runs.len(),
                complete: runs.iter().filter(|s| s.error().is_some()).count(),
                unknowns: f(&|s| s.run.unknowns as f64),
                cpu: f(&|s| s.run.cpu),
                wall: f(&|s| s.run.wall),
                iterations: f(&|s| s.run.iterations() as f64),
                factorisations: f(&|s| s.run.factorisations() as f64),
                err_all: all_complete
                    .then(|| errs(&|s| s.error()).map(|e| mean(&e)))
                    .flatten(),
                err_unflagged: all_complete
                    .then(|| errs(&|s| s.error_unflagged()).map(|e| mean(&e)))
                    .flatten(),
                err_unflagged_max: all_complete
                    .then(|| {
                        errs(&|s| s.error_unflagged()).map(|e| e.into_iter().fold(0.0, f64::max))
                    })
                    .flatten(),
                split: all_complete
                    .then(|| {
                        runs.iter()
                            .map(|s| s.split_unflagged())
                            .collect::<Option<Vec<_>>>()
                            .map(|v| {
                                (
                                    mean(&v.iter().map(|x| x.0).collect::<Vec<_>>()),
                                    mean(&v.iter().map(|x| x.1).collect::<Vec<_>>()),
                                )
                            })
                    })
                    .flatten(),
                own: all_complete
                    .then(|| errs(&|s| s.own).map(|e| mean(&e)))
                    .flatten(),
                flagged: runs
                    .iter()
                    .map(|s| s.flags.iter().filter(|&&x| x).count())
                    .sum(),
                note: note.join("; "),
            });
        }
        aggs.sort_by(|a, b| a.cpu.total_cmp(&b.cpu));
        let pts: Vec<(f64, f64)> = aggs
            .iter()
            .map(|a| (a.cpu, a.err_unflagged.unwrap_or(f64::INFINITY)))
            .collect();
        let front = pareto_front(&pts);
        let _ = writeln!(
            md,
            "Variants, fastest first (means over {} seed(s); `*` = on the Pareto front of CPU seconds against the \
             error over unflagged points):\n",
            args.seeds.len()
        );
        let _ = writeln!(
            md,
            "| front | variant | group | unknowns | CPU s | wall s | Newton it. | factorisations | error (unflagged) | of which τ̄ / σ̄2 | max over seeds | error (all points) | error at own steps | flagged points | note |"
        );
        let _ = writeln!(
            md,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for (a, &on) in aggs.iter().zip(&front) {
            let on = on && a.err_unflagged.is_some();
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.0} | {:.2} | {:.2} | {:.0} | {:.0} | {} | {} | {} | {} | {} | {} | {} |",
                if on { "*" } else { "" },
                vs[a.v].name,
                vs[a.v].group,
                a.unknowns,
                a.cpu,
                a.wall,
                a.iterations,
                a.factorisations,
                pct(a.err_unflagged),
                a.split.map_or("-".into(), |(t, s)| format!(
                    "{} / {}",
                    pct(Some(t)),
                    pct(Some(s))
                )),
                pct(a.err_unflagged_max),
                pct(a.err_all),
                pct(a.own),
                if a.complete < a.seeds {
                    format!("{} ({} of {} complete)", a.flagged, a.complete, a.seeds)
                } else {
                    a.flagged.to_string()
                },
                a.note
            );
        }
        let within = |e: Option<f64>| e.is_some_and(|e| e <= 0.01);
        let best = aggs.iter().find(|a| within(a.err_unflagged_max));
        let best_all = aggs.iter().find(|a| within(a.err_all));
        let default = aggs.iter().find(|a| vs[a.v].group == "default");
        let mut line = format!("**ρ̄ {d}, l_b {lb:e}:** ");
        match best {
            Some(b) => {
                let _ = write!(
                    line,
                    "the fastest variant within 1 % of the reference (unflagged points, every seed) is **{}**: \
                     {:.2} CPU s, {:.0} Newton iterations, {:.0} factorisations, error {}",
                    vs[b.v].name,
                    b.cpu,
                    b.iterations,
                    b.factorisations,
                    pct(b.err_unflagged_max)
                );
            }
            None => line.push_str("no variant is within 1 % of the reference on every seed"),
        }
        if let Some(b) = best_all {
            let _ = write!(
                line,
                "; counting flagged points too: **{}** ({:.2} CPU s, error {})",
                vs[b.v].name,
                b.cpu,
                pct(b.err_all)
            );
        }
        if let Some(a) = default {
            let _ = write!(
                line,
                ". The default takes {:.2} CPU s at error {} (unflagged, worst seed) / {} (unflagged, mean over \
                 seeds) / {} (all points, mean over seeds)",
                a.cpu,
                pct(a.err_unflagged_max),
                pct(a.err_unflagged),
                pct(a.err_all)
            );
            let on = aggs
                .iter()
                .zip(&front)
                .any(|(b, &f)| f && b.v == a.v && b.err_unflagged.is_some());
            let dominating: Vec<String> = aggs
                .iter()
                .filter(|b| match (b.err_unflagged, a.err_unflagged) {
                    (Some(eb), Some(ea)) => {
                        b.cpu <= a.cpu && eb <= ea && (b.cpu < a.cpu || eb < ea)
                    }
                    (Some(_), None) => b.cpu <= a.cpu,
                    _ => false,
                })
                .map(|b| {
                    format!(
                        "{} ({:.2} CPU s, {})",
                        vs[b.v].name,
                        b.cpu,
                        pct(b.err_unflagged)
                    )
                })
                .collect();
            if on {
                line.push_str(", on the Pareto front.");
            } else {
                let _ = write!(
                    line,
                    ", not on the Pareto front: dominated by {}.",
                    dominating.join(", ")
                );
            }
        }
        let checks: Vec<f64> = refs
            .iter()
            .filter(|r| r.net.density == d && r.net.bending_length == lb)
            .filter_map(|r| r.refinement.and_then(|(_, e, _)| e.map(|(t, s)| t.max(s))))
            .collect();
        if !checks.is_empty() {
            let _ = write!(
                line,
                " Read the 1 % against the reference's own uncertainty: the reference at half the elements per \
                 segment differs from it by {} (mean over {} seed(s)); at second order in the element length the \
                 reference is about a third of that from converged.",
                pct(Some(mean(&checks))),
                checks.len()
            );
        }
        // A blank line ends the table (GFM would take the paragraph as a row).
        let _ = writeln!(md, "\n{line}\n");
        summary.push_str(&line);
        summary.push('\n');
        // Per-point errors of each run, for the branch flags.
        let _ = writeln!(
            md,
            "<details><summary>Errors per grid point (%, `!` = flagged)</summary>\n"
        );
        let _ = write!(md, "| variant | seed |");
        for g in GRID {
            let _ = write!(md, " {g} |");
        }
        let _ = writeln!(md);
        let _ = writeln!(md, "|---|---|{}", "---|".repeat(GRID.len()));
        for a in &aggs {
            for s in scored
                .iter()
                .filter(|s| s.variant == a.v && s.net.density == d && s.net.bending_length == lb)
            {
                let _ = write!(md, "| {} | {} |", vs[a.v].name, s.net.seed);
                for (e, f) in s.errors.iter().zip(&s.flags) {
                    let _ = write!(
                        md,
                        " {}{} |",
                        e.map_or("-".into(), |e| format!("{:.2}", 100.0 * e)),
                        if *f { "!" } else { "" }
                    );
                }
                let _ = writeln!(md);
            }
        }
        let _ = writeln!(md, "\n</details>\n");
    }
    let _ = writeln!(md, "## Summary\n");
    if summary.is_empty() {
        let _ = writeln!(md, "No network has a reference yet.\n");
    } else {
        let _ = writeln!(md, "{summary}");
        let _ = writeln!(
            md,
            "The defaults of `mikado run` are not changed by this report; the lead decides from these figures.\n"
        );
    }
    let _ = writeln!(md, "## Variants not run\n");
    for (name, why) in SKIPPED {
        let _ = writeln!(md, "- {name}: not an option ({why}).");
    }
    let run_names: Vec<&str> = scored.iter().map(|s| vs[s.variant].name.as_str()).collect();
    let not_selected: Vec<&str> = vs
        .iter()
        .map(|v| v.name.as_str())
        .filter(|n| !run_names.contains(n))
        .collect();
    if !not_selected.is_empty() {
        let _ = writeln!(
            md,
            "- not in this selection (run without `--quick`, or with `--variants`): {}.",
            not_selected.join("; ")
        );
    }
    md
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("pareto: {e}");
            std::process::exit(2);
        }
    };
    if let Some(which) = &args.child {
        let (Some(&density), Some(&bending_length), Some(&seed)) = (
            args.densities.first(),
            args.bending_lengths.first(),
            args.seeds.first(),
        ) else {
            eprintln!("pareto --child: needs one density, bending length and seed");
            std::process::exit(2);
        };
        let net = Net {
            density,
            bending_length,
            seed,
        };
        if let Err(e) = child(net, which, args.reference) {
            println!("{}", serde_json::json!({"end": {"failure": e}}));
        }
        return;
    }
    let vs = variants();
    let selected: Vec<usize> = (0..vs.len())
        .filter(|&i| {
            if args.filters.is_empty() {
                !args.quick || vs[i].quick
            } else {
                args.filters.iter().any(|f| vs[i].name.contains(f.as_str()))
            }
        })
        .collect();
    if args.list {
        for &i in &selected {
            println!("{} [{}]", vs[i].name, vs[i].group);
        }
        return;
    }
    let header = Header {
        command: format!(
            "cargo run --release -p mikado-workspace --example pareto{}{}",
            if args.raw.is_empty() { "" } else { " -- " },
            args.raw.join(" ")
        ),
        date: report::utc_now(),
        commit: report::commit(&[":!docs/performance.md", ":!docs/pareto-reference"]),
        machine: machine(),
        load_start: report::load_average(),
        uptime_start: uptime(),
    };
    let t0 = Instant::now();
    let mut child_cpu = 0.0;
    let mut refs: Vec<RefInfo> = Vec::new();
    let mut scored: Vec<Scored> = Vec::new();
    let write = |refs: &[RefInfo], scored: &[Scored], cpu: f64, done: bool| {
        let md = report(
            &header,
            &args,
            &vs,
            refs,
            scored,
            (t0.elapsed().as_secs_f64(), cpu),
            done,
        );
        if let Err(e) = args
            .out
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| std::fs::write(&args.out, md))
        {
            eprintln!("pareto: could not write {}: {e}", args.out.display());
        }
    };
    // Seeds outermost: an interrupted run has every (ρ̄, l_b) at the first seeds.
    for &seed in &args.seeds {
        for &density in &args.densities {
            for &bending_length in &args.bending_lengths {
                let net = Net {
                    density,
                    bending_length,
                    seed,
                };
                let (rr, cached, path) = reference(
                    net,
                    args.reference,
                    &args.cache,
                    args.recompute,
                    args.reference_seconds,
                );
                if !cached {
                    child_cpu += rr.cpu;
                }
                let (past, first) = past_instability(&rr);
                eprintln!(
                    "pareto: reference {}: {} unknowns, {:.1} CPU s{}{}",
                    net.label(),
                    rr.unknowns,
                    rr.cpu,
                    if cached { " (cached)" } else { "" },
                    rr.failure
                        .as_ref()
                        .map_or(String::new(), |f| format!(", FAILED: {f}"))
                );
                let ref_curve = rr.curve();
                let ok = rr.failure.is_none() && rr.capped.is_none();
                // The refinement check: the same reference at half the elements per segment.
                let half = args.reference.elements / 2;
                let refinement = (ok && half >= 1 && args.check_refinement).then(|| {
                    let hr = RefSettings {
                        elements: half,
                        ..args.reference
                    };
                    let (h, hc, _) =
                        reference(net, hr, &args.cache, args.recompute, args.reference_seconds);
                    if !hc {
                        child_cpu += h.cpu;
                    }
                    let split = point_errors_split(&h.curve(), &ref_curve);
                    let m = split.iter().try_fold((0.0f64, 0.0f64), |m, e| {
                        e.map(|(t, s)| (m.0.max(t), m.1.max(s)))
                    });
                    (
                        half,
                        m.filter(|_| h.failure.is_none() && h.capped.is_none()),
                        hc,
                    )
                });
                refs.push(RefInfo {
                    net,
                    run: rr,
                    cached,
                    path,
                    first_instability: first,
                    refinement,
                });
                if !ok {
                    write(&refs, &scored, child_cpu, false);
                    continue;
                }
                for &vi in &selected {
                    let cap = if vs[vi].fire {
                        args.fire_seconds
                    } else {
                        args.max_seconds
                    };
                    let run = run_child(net, &vs[vi].name, args.reference, cap);
                    child_cpu += run.cpu;
                    let split = point_errors_split(&run.curve(), &ref_curve);
                    let errors = point_errors(&run.curve(), &ref_curve);
                    let flags = flag_branches(&errors, &past);
                    let complete = run.failure.is_none() && run.capped.is_none();
                    let own = own_step_error(&run.curve(), &ref_curve).filter(|_| complete);
                    let s = Scored {
                        variant: vi,
                        net,
                        run,
                        errors,
                        own,
                        split,
                        flags,
                    };
                    eprintln!(
                        "pareto: {} | {}: {:.2} CPU s, {} it., {} fact., error {} (unflagged {}){}",
                        net.label(),
                        vs[vi].name,
                        s.run.cpu,
                        s.run.iterations(),
                        s.run.factorisations(),
                        pct(s.error()),
                        pct(s.error_unflagged()),
                        s.run
                            .failure
                            .as_ref()
                            .map(|f| format!(", FAILED: {f}"))
                            .or(s.run.capped.map(|c| format!(", capped at {c} s")))
                            .unwrap_or_default()
                    );
                    scored.push(s);
                    write(&refs, &scored, child_cpu, false);
                }
            }
        }
    }
    write(&refs, &scored, child_cpu, true);
    eprintln!("pareto: wrote {}", args.out.display());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth stiffening curve `τ̄ = a Γ + b Γ³`, `σ̄2 = −c Γ²`, at `n` equal steps to 0.5.
    fn curve(n: usize, a: f64, b: f64, c: f64) -> Curve {
        Curve {
            points: (1..=n)
                .map(|k| {
                    let g = 0.5 * k as f64 / n as f64;
                    (g, a * g + b * g.powi(3), -c * g * g)
                })
                .collect(),
        }
    }

    #[test]
    fn a_curve_against_itself_has_no_error() {
        let c = curve(200, 1e-3, 1.0, 0.3);
        assert_eq!(curve_error(&c, &c), Some(0.0));
        assert!(point_errors(&c, &c).iter().all(|e| *e == Some(0.0)));
    }

    /// A uniform 2 % scaling of τ̄ and σ̄2 is a 2 % error at every point where |ref| is above the
    /// floor; exact up to rounding (1e-12 covers a few ulps of the divisions).
    #[test]
    fn a_known_perturbation_gives_its_relative_error() {
        let r = curve(200, 1e-1, 1.0, 0.3);
        let mut p = r.clone();
        for q in &mut p.points {
            q.1 *= 1.02;
            q.2 *= 1.02;
        }
        let e = curve_error(&p, &r).unwrap();
        assert!((e - 0.02).abs() < 1e-12, "{e}");
    }

    /// Where |ref| is below 5 % of the curve's largest |value|, the error is scaled by that
    /// floor: an offset δ at Γ = 0.05 on a curve whose τ̄ ends at τ_max gives δ / (0.05 τ_max).
    #[test]
    fn the_five_percent_floor_applies() {
        // τ̄ = Γ³: τ̄(0.05) = 1.25e-4, far below 5 % of τ̄(0.5) = 0.125 (6.25e-3). σ̄2 = 0.
        let r = curve(10, 0.0, 1.0, 0.0);
        let mut p = r.clone();
        let delta = 1e-4;
        p.points[0].1 += delta;
        let errs = point_errors(&p, &r);
        let floor = FLOOR_FRACTION * 0.125;
        assert!((errs[0].unwrap() - delta / floor).abs() < 1e-12, "{errs:?}");
        // Without the floor it would be 0.8 (delta / 1.25e-4): the floor cuts it to 0.016.
        assert!(errs[0].unwrap() < 0.02);
        assert!(errs[1..].iter().all(|e| *e == Some(0.0)));
    }

    /// Linear interpolation between steps: a run at 25 steps of a linear curve matches the
    /// reference exactly at grid points between its steps; a run that stops early is incomplete.
    #[test]
    fn interpolation_and_incomplete_runs() {
        let r = curve(200, 0.2, 0.0, 0.0);
        let p = curve(25, 0.2, 0.0, 0.0);
        let e = curve_error(&p, &r).unwrap();
        assert!(e < 1e-12, "{e}");
        let mut short = p.clone();
        short.points.truncate(20); // Γ = 0.4
        assert_eq!(curve_error(&short, &r), None);
        let errs = point_errors(&short, &r);
        assert_eq!(errs.iter().filter(|e| e.is_none()).count(), 2);
    }

    /// A curve sampled at 25 steps of a convex reference: the grid error includes the chord's
    /// interpolation error at Γ = 0.05 (between steps at 0.04 and 0.06), the error at its own
    /// steps does not (there it is exact).
    #[test]
    fn own_step_error_leaves_out_interpolation() {
        let r = curve(200, 0.0, 1.0, 0.0);
        let p = curve(25, 0.0, 1.0, 0.0);
        let own = own_step_error(&p, &r).unwrap();
        assert!(own < 1e-12, "{own}");
        // τ̄ = Γ³ interpolated between 0.04 and 0.06 at 0.05: (0.04³ + 0.06³)/2 − 0.05³ = 1.5e-5,
        // scaled by the floor 5 % of 0.125.
        let grid = point_errors(&p, &r)[0].unwrap();
        assert!(
            (grid - 1.5e-5 / (FLOOR_FRACTION * 0.125)).abs() < 1e-9,
            "{grid}"
        );
    }

    #[test]
    fn branch_flags_need_a_jump_past_an_instability() {
        let e = |v: &[f64]| v.iter().map(|&x| Some(x)).collect::<Vec<_>>();
        let errs = e(&[
            0.002, 0.003, 0.003, 0.004, 0.05, 0.06, 0.004, 0.004, 0.005, 0.005,
        ]);
        // No instability in the reference: nothing is flagged.
        assert!(flag_branches(&errs, &[false; 10]).iter().all(|f| !f));
        // Instability from the start: the jump at 0.25 and 0.3 is flagged, the rest not.
        let f = flag_branches(&errs, &[true; 10]);
        let expected = [
            false, false, false, false, true, true, false, false, false, false,
        ];
        assert_eq!(f, expected);
        // A steadily growing discretisation error is not a jump.
        let smooth = e(&[0.01, 0.02, 0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.15, 0.17]);
        assert!(flag_branches(&smooth, &[true; 10]).iter().all(|f| !f));
        // The first point is never flagged.
        assert!(!flag_branches(&e(&[0.5, 0.5]), &[true, true])[0]);
    }

    #[test]
    fn pareto_front_keeps_the_undominated() {
        let pts = [
            (1.0, 0.10),
            (2.0, 0.05),
            (3.0, 0.06),
            (0.5, 0.5),
            (2.0, 0.05),
        ];
        assert_eq!(pareto_front(&pts), vec![true, true, false, true, true]);
    }
}
