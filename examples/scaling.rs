//! The scaling study of issue 11 (item 5, "Scale"): how the cost of a shear curve grows with the
//! size of the network, and what a network of 10⁶ unknowns would take. Writes a Markdown report
//! (default `docs/scaling.md` of the workspace; `docs/performance.md` links to it).
//!
//! Every case is the built-in example scene of `mikado run` (periodic RVE, fixed box, rigid
//! crosslinks, l_b = 1e-3 L, the default mesh (graded 0.5, the count of elements ≤ 0.0275 L), Newton with `LLᵀ`, simple
//! shear to Γ = 0.5 in 50 steps, seed 1) with another box and density: boxes of 4, 8, 16 and 32 L
//! at ρ̄ 13 and 4, 8 and 16 L at ρ̄ 38. Each case runs in a child process (this binary with
//! `--child`), so that its peak memory (`VmHWM` of `/proc/self/status`, read right after the
//! curve) is its own, and a wall-clock cap stops a curve between two steps: a capped curve
//! reports the steps done, seconds and iterations per step and an extrapolated time, labelled as
//! such. After the curve the child measures, on the tangent assembled at the unstrained state:
//! - one bare numeric factorisation (`FaerLlt::factorise` on the assembled values: the median
//!   of repeats), the non-zeros of `L` and the time of the symbolic analysis, for each of the
//!   fill-reducing orderings and kernels that faer 0.24 offers (`mikado_solve::FillOrdering`,
//!   `CholeskyKernel`), and the default on 2 threads (`Par::rayon(2)`);
//! - one assembly (energy, gradient, tangent) serial and on the rayon pool
//!   (`System::set_parallel`), the median of repeats.
//!
//! One further child runs a whole curve with `SolverOptions::parallel_assembly` to give the
//! ratio on a curve (and checks that τ̄ is bit-identical). Growth exponents are fitted by least
//! squares on log-log axes (`loglog_fit`), and the 10⁶-unknown curve is extrapolated from them.
//!
//! The machine is shared, so the report gives CPU seconds beside wall seconds, ratios measured
//! within one child, and the load average at the start and the end. Run it at low priority:
//!
//! ```sh
//! nice -n 15 cargo run --release -p mikado-workspace --example scaling                # ~1 h
//! nice -n 15 cargo run --release -p mikado-workspace --example scaling -- --quick     # < 3 min
//! # options: --out FILE (default docs/scaling.md)  --max-seconds-per-case S (default 1200)
//! #          --only BOX@RHO (repeatable, e.g. --only 8@13: run just those cases)
//! #          --results FILE.jsonl (append each child's result; reuse those already there)
//! ```

#[path = "support/report.rs"]
#[allow(dead_code)] // each example uses part of it
mod report;

use mikado::scene::Scene;
use mikado::Simulation;
use mikado_solve::{CholeskyKernel, FaerLlt, FillOrdering, LinearSolver, System};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const USAGE: &str = "usage: scaling [--quick] [--out FILE] [--max-seconds-per-case S] [--only BOX@RHO]... [--results FILE.jsonl]";

/// Prefix of the child's one result line on its standard output.
const RESULT_TAG: &str = "SCALING_RESULT ";

/// Steps of a full curve (the built-in example) and of a `--quick` one.
const STEPS: usize = 50;
const QUICK_STEPS: usize = 10;

/// Unknowns of the goal of issue 11.
const GOAL_UNKNOWNS: f64 = 1e6;

// ---------------------------------------------------------------------------------------------
// The log-log fit.

/// A least-squares fit `ln y = ln c + p ln x`, i.e. `y ≈ c x^p`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PowerFit {
    /// The exponent `p`.
    exponent: f64,
    /// The prefactor `c` (units of y per unit of x^p).
    prefactor: f64,
    /// Coefficient of determination of the fit in log space (1 for exact data; 1 also for two
    /// points).
    r2: f64,
    /// Number of points.
    n: usize,
}

impl PowerFit {
    /// The fitted value at `x`.
    fn at(&self, x: f64) -> f64 {
        self.prefactor * x.powf(self.exponent)
    }
}

/// Why a log-log fit could not be made.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FitError {
    /// Fewer than two points.
    TooFewPoints(usize),
    /// A coordinate is not finite and positive (point index).
    NotPositive(usize),
    /// All x are equal: the slope is undefined.
    DegenerateX,
}

impl std::fmt::Display for FitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitError::TooFewPoints(n) => write!(f, "{n} point(s): at least 2 needed"),
            FitError::NotPositive(i) => {
                write!(
                    f,
                    "point {i} is not finite and positive in both coordinates"
                )
            }
            FitError::DegenerateX => write!(f, "all x are equal"),
        }
    }
}

/// Least squares of `ln y` against `ln x` over the points `(x, y)`, both finite and > 0.
fn loglog_fit(points: &[(f64, f64)]) -> Result<PowerFit, FitError> {
    if points.len() < 2 {
        return Err(FitError::TooFewPoints(points.len()));
    }
    if let Some(i) = points
        .iter()
        .position(|&(x, y)| !(x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0))
    {
        return Err(FitError::NotPositive(i));
    }
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let syy: f64 = ly.iter().map(|y| (y - my) * (y - my)).sum();
    // Relative to the spread of the abscissae: equal x up to round-off have no slope.
    let scale = lx.iter().fold(0.0_f64, |m, x| m.max(x.abs())).max(1.0);
    if sxx <= (1e-12 * scale).powi(2) * n {
        return Err(FitError::DegenerateX);
    }
    let p = sxy / sxx;
    let c = (my - p * mx).exp();
    let sse: f64 = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| {
            let r = y - (my + p * (x - mx));
            r * r
        })
        .sum();
    let r2 = if syy > 0.0 { 1.0 - sse / syy } else { 1.0 };
    Ok(PowerFit {
        exponent: p,
        prefactor: c,
        r2,
        n: points.len(),
    })
}

// ---------------------------------------------------------------------------------------------
// Small system helpers (as in the hardcases example).

/// Process CPU time in seconds: the sum over the process's threads of the run time the
/// scheduler accounts in nanoseconds (`/proc/self/task/*/schedstat`, first field), or, where that
/// is unavailable, utime + stime of `/proc/self/stat` (10 ms ticks, 100 ticks/s assumed).
fn cpu_seconds() -> f64 {
    if let Ok(dir) = std::fs::read_dir("/proc/self/task") {
        let mut ns = 0u64;
        let mut any = false;
        for t in dir.flatten() {
            if let Some(v) = std::fs::read_to_string(t.path().join("schedstat"))
                .ok()
                .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
            {
                ns += v;
                any = true;
            }
        }
        if any && ns > 0 {
            return ns as f64 * 1e-9;
        }
    }
    report::cpu_seconds()
}

/// Peak resident memory of this process so far (`VmHWM`), in MiB, or NaN.
fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn machine() -> String {
    let cpu = report::cpu_model();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mem = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or("? GiB".into(), |kb| {
            format!("{:.0} GiB", kb / 1024.0 / 1024.0)
        });
    format!("{cpu}, {cores} cores, {mem} RAM")
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

// ---------------------------------------------------------------------------------------------
// The child: one case.

/// What one child measures, as given on its command line.
#[derive(Debug, Clone, Copy)]
struct CaseSpec {
    box_size: f64,
    density: f64,
    steps: usize,
    cap: f64,
    parallel_assembly: bool,
    /// Measure the orderings, kernels and the parallel factorisation (off for the parallel
    /// assembly curve, which repeats a case).
    linear: bool,
}

impl CaseSpec {
    fn args(&self) -> Vec<String> {
        vec![
            "--child".into(),
            self.box_size.to_string(),
            self.density.to_string(),
            self.steps.to_string(),
            self.cap.to_string(),
            u8::from(self.parallel_assembly).to_string(),
            u8::from(self.linear).to_string(),
        ]
    }

    fn parse(a: &[String]) -> Result<CaseSpec, String> {
        let num = |i: usize| -> Result<f64, String> {
            a.get(i)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or(format!("--child: argument {i} missing or not a number"))
        };
        Ok(CaseSpec {
            box_size: num(0)?,
            density: num(1)?,
            steps: num(2)? as usize,
            cap: num(3)?,
            parallel_assembly: num(4)? != 0.0,
            linear: num(5)? != 0.0,
        })
    }
}

/// The orderings and kernels measured: (label, ordering, kernel). The first is the default.
fn variants() -> Vec<(&'static str, FillOrdering, CholeskyKernel)> {
    vec![
        (
            "AMD (default), faer's kernel",
            FillOrdering::Amd,
            CholeskyKernel::Auto,
        ),
        (
            "AMD, simplicial",
            FillOrdering::Amd,
            CholeskyKernel::Simplicial,
        ),
        (
            "AMD, supernodal",
            FillOrdering::Amd,
            CholeskyKernel::Supernodal,
        ),
        (
            "AMD without aggressive absorption",
            FillOrdering::AmdWith {
                dense: 10.0,
                aggressive: false,
            },
            CholeskyKernel::Auto,
        ),
        (
            "AMD without dense rows",
            FillOrdering::AmdWith {
                dense: f64::INFINITY,
                aggressive: true,
            },
            CholeskyKernel::Auto,
        ),
        ("natural order", FillOrdering::Natural, CholeskyKernel::Auto),
    ]
}

/// Largest factor the natural ordering is allowed to allocate (entries; 8 bytes each), and the
/// largest system it is tried on (it fills ~100× more than AMD already at 5.5k unknowns).
const NATURAL_MAX_NNZ: usize = 50_000_000;
const NATURAL_MAX_N: usize = 10_000;

/// Median of the wall seconds and mean of the process CPU seconds of `f` over repeats (the
/// scheduler's CPU accounting is updated in steps of up to a few ms, so the mean, not the
/// median, of short calls is right): at least 3 repeats, more while the total wall time stays
/// under `budget` seconds, at most `max`. Returns (wall, CPU, repeats).
fn time_median(budget: f64, max: usize, mut f: impl FnMut()) -> (f64, f64, usize) {
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    let t0 = Instant::now();
    while wall.len() < 3 || (wall.len() < max && t0.elapsed().as_secs_f64() < budget) {
        let c = cpu_seconds();
        let t = Instant::now();
        f();
        wall.push(t.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - c);
    }
    let n = wall.len();
    (median(&mut wall), cpu.iter().sum::<f64>() / n as f64, n)
}

fn child(spec: CaseSpec) -> Result<Value, String> {
    let t_all = Instant::now();
    let mut scene = Scene::builtin_example();
    scene.network.box_size = Some([spec.box_size, spec.box_size]);
    scene.network.density = Some(spec.density);
    scene.stages[0].steps = spec.steps;
    let mut config = scene.config().map_err(|e| e.to_string())?;
    config.solver.parallel_assembly = spec.parallel_assembly;
    let t = Instant::now();
    let network = scene
        .network
        .source(Path::new(""))
        .and_then(|s| s.load())
        .map_err(|e| e.to_string())?;
    let generate_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cpu_build0 = cpu_seconds();
    let mut sim = Simulation::builder(network)
        .config(config)
        .keep_states(false)
        .build()
        .map_err(|e| e.to_string())?;
    let build_s = t.elapsed().as_secs_f64();
    let build_cpu = cpu_seconds() - cpu_build0;
    let unknowns = sim.n_unknowns();
    eprintln!(
        "  [child {}L ρ̄{}] {unknowns} unknowns, generated in {generate_s:.2} s, built in {build_s:.2} s",
        spec.box_size, spec.density
    );

    // The curve, capped between steps.
    let cpu0 = cpu_seconds();
    let t = Instant::now();
    let mut iterations = 0usize;
    let mut failure: Option<String> = None;
    let mut capped = false;
    while !sim.is_finished() {
        match sim.step() {
            Ok(Some(rec)) => iterations += rec.row.newton_iterations,
            Ok(None) => break,
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
        if t.elapsed().as_secs_f64() > spec.cap && !sim.is_finished() {
            capped = true;
            break;
        }
    }
    let steps_s = t.elapsed().as_secs_f64();
    let steps_cpu = cpu_seconds() - cpu0;
    let steps_done = sim.steps_done();
    let peak = peak_memory_mib();
    let last_tau = sim.results().last().map_or(f64::NAN, |r| r.row.tau);
    eprintln!(
        "  [child] {steps_done} of {} steps in {steps_s:.1} s ({iterations} Newton iterations){}; peak {peak:.0} MiB",
        spec.steps,
        if capped { ", capped" } else { "" }
    );

    let mut out = json!({
        "box": spec.box_size,
        "density": spec.density,
        "unknowns": unknowns,
        "filaments": sim.network().filaments.len(),
        "elements": sim.mesh().elements.len(),
        "steps_scheduled": spec.steps,
        "steps_done": steps_done,
        "iterations": iterations,
        "capped": capped,
        "failure": failure,
        "generate_s": generate_s,
        "build_s": build_s,
        "build_cpu_s": build_cpu,
        "steps_s": steps_s,
        "steps_cpu_s": steps_cpu,
        "peak_mib": peak,
        "last_tau_bits": last_tau.to_bits(),
        "parallel_assembly": spec.parallel_assembly,
        "cap": spec.cap,
    });

    // The tangent at the unstrained state, assembled once.
    let problem = sim.problem();
    let mut system =
        System::new(problem, Box::new(FaerLlt::new())).map_err(|e| format!("system: {e}"))?;
    let x0 = problem.zero_state();
    system
        .assemble(problem, &x0)
        .map_err(|e| format!("assembly: {e}"))?;
    let pattern = system.pattern().clone();
    let values = system.matrix_values().to_vec();
    out["nnz_a"] = json!(pattern.nnz());

    // Assembly, serial and parallel: medians within this child.
    let (asm_serial, asm_serial_cpu, _) = time_median(2.0, 20, || {
        system.set_parallel(false);
        system.assemble(problem, &x0).expect("assembled once above");
    });
    let (asm_parallel, asm_parallel_cpu, _) = time_median(2.0, 20, || {
        system.set_parallel(true);
        system.assemble(problem, &x0).expect("assembled once above");
    });
    out["assembly_serial_s"] = json!(asm_serial);
    out["assembly_serial_cpu_s"] = json!(asm_serial_cpu);
    out["assembly_parallel_s"] = json!(asm_parallel);
    out["assembly_parallel_cpu_s"] = json!(asm_parallel_cpu);

    // The reference solution of the default ordering, to check the others against.
    let rhs: Vec<f64> = (0..pattern.n())
        .map(|i| 1.0 + 0.5 * ((i % 7) as f64 - 3.0) / 3.0)
        .collect();
    let mut reference: Option<Vec<f64>> = None;
    // ‖A‖∞: the largest absolute row sum of the symmetric matrix.
    let a_norm = {
        let abs: Vec<f64> = values.iter().map(|v| v.abs()).collect();
        let mut rows = vec![0.0; pattern.n()];
        pattern
            .sym_matvec(&abs, &vec![1.0; pattern.n()], &mut rows)
            .map_err(|e| e.to_string())?;
        rows.iter().fold(0.0_f64, |m, v| m.max(*v))
    };
    let mut rows = Vec::new();
    let list = if spec.linear {
        variants()
    } else {
        variants().into_iter().take(1).collect()
    };
    let mut runs: Vec<(String, FaerLlt)> = list
        .into_iter()
        .map(|(label, o, k)| {
            (
                label.to_string(),
                FaerLlt::new().with_ordering(o).with_kernel(k),
            )
        })
        .collect();
    if spec.linear {
        runs.insert(
            1,
            (
                "AMD (default), 2 threads (Par::rayon(2))".to_string(),
                FaerLlt::with_par(faer::Par::rayon(2)),
            ),
        );
    }
    for (label, mut solver) in runs {
        // The natural order's symbolic analysis alone allocates its factor's structure (28 GB
        // were asked for at 103k unknowns): only small systems try it.
        if label.starts_with("natural") && pattern.n() > NATURAL_MAX_N {
            rows.push(json!({"label": label,
                "error": format!("not tried: {} unknowns > {NATURAL_MAX_N}", pattern.n())}));
            continue;
        }
        let t = Instant::now();
        if let Err(e) = solver.analyse(&pattern) {
            rows.push(json!({"label": label, "error": format!("analyse: {e}")}));
            continue;
        }
        let analyse_s = t.elapsed().as_secs_f64();
        let nnz_l = solver.factor_nnz();
        if label.starts_with("natural") && nnz_l > NATURAL_MAX_NNZ {
            rows.push(
                json!({"label": label, "analyse_s": analyse_s, "nnz_l": nnz_l,
                "error": format!("not factorised: nnz(L) = {nnz_l} > {NATURAL_MAX_NNZ}")}),
            );
            continue;
        }
        let mut err = None;
        let (fact_s, fact_cpu, reps) =
            time_median(if reference.is_none() { 6.0 } else { 3.0 }, 15, || {
                if let Err(e) = solver.factorise(&values) {
                    err = Some(e.to_string());
                }
            });
        if let Some(e) = err {
            rows.push(json!({"label": label, "error": format!("factorise: {e}")}));
            continue;
        }
        let mut y = rhs.clone();
        let t = Instant::now();
        if let Err(e) = solver.solve_in_place(&mut y) {
            rows.push(json!({"label": label, "error": format!("solve: {e}")}));
            continue;
        }
        let solve_s = t.elapsed().as_secs_f64();
        // Normwise backward error ‖A y − b‖∞ / (‖A‖∞ ‖y‖∞ + ‖b‖∞): the round-off of the
        // solve whatever the conditioning (the forward difference below is amplified by the
        // condition number, ~1e10 here with EI/EA = 1e-6 L² and elements down to l_b).
        let mut ay = vec![0.0; y.len()];
        pattern
            .sym_matvec(&values, &y, &mut ay)
            .map_err(|e| e.to_string())?;
        let inf = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let r = ay
            .iter()
            .zip(&rhs)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        let backward = r / (a_norm * inf(&y) + inf(&rhs));
        let diff = match &reference {
            None => 0.0,
            Some(r) => {
                let ymax = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                r.iter()
                    .zip(&y)
                    .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
                    / ymax
            }
        };
        if reference.is_none() {
            reference = Some(y);
        }
        rows.push(json!({
            "label": label,
            "analyse_s": analyse_s,
            "nnz_l": nnz_l,
            "supernodal": solver.is_supernodal(),
            "factorise_s": fact_s,
            "factorise_cpu_s": fact_cpu,
            "repeats": reps,
            "solve_s": solve_s,
            "max_rel_diff": diff,
            "backward_error": backward,
        }));
        eprintln!(
            "  [child] {label}: nnz(L) {nnz_l}, factorisation {fact_s:.4} s wall {fact_cpu:.4} s CPU (median of {reps}), analysis {analyse_s:.3} s, backward error {backward:.1e}"
        );
    }
    out["linear"] = Value::Array(rows);
    out["total_s"] = json!(t_all.elapsed().as_secs_f64());
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// The parent.

struct Args {
    quick: bool,
    out: PathBuf,
    cap: f64,
    only: Vec<(f64, f64)>,
    /// JSON lines of child results: appended to, and a result already in it for the same case
    /// is reused instead of run again (to resume an interrupted study).
    results: Option<PathBuf>,
    raw: Vec<String>,
}

fn parse_args(raw: Vec<String>) -> Result<Args, String> {
    let mut a = Args {
        quick: false,
        out: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/scaling.md"),
        cap: 1200.0,
        only: Vec::new(),
        results: None,
        raw: raw.clone(),
    };
    let mut it = raw.into_iter();
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--quick" => a.quick = true,
            "--out" => a.out = PathBuf::from(value("--out")?),
            "--results" => a.results = Some(PathBuf::from(value("--results")?)),
            "--max-seconds-per-case" => {
                let v = value("--max-seconds-per-case")?;
                a.cap = v
                    .parse::<f64>()
                    .ok()
                    .filter(|s| *s > 0.0)
                    .ok_or(format!("--max-seconds-per-case `{v}`: allowed seconds > 0"))?;
            }
            "--only" => {
                let v = value("--only")?;
                let parsed = v
                    .split_once('@')
                    .and_then(|(b, r)| Some((b.parse::<f64>().ok()?, r.parse::<f64>().ok()?)))
                    .filter(|(b, r)| *b > 0.0 && *r > 0.0);
                a.only
                    .push(parsed.ok_or(format!("--only `{v}`: allowed BOX@RHO, e.g. 8@13"))?);
            }
            "--help" | "-h" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
    }
    Ok(a)
}

/// A result of `spec` already in the results file, if any.
fn stored_result(file: Option<&Path>, spec: &CaseSpec) -> Option<Value> {
    let text = std::fs::read_to_string(file?).ok()?;
    text.lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .find(|v| {
            v["box"].as_f64() == Some(spec.box_size)
                && v["density"].as_f64() == Some(spec.density)
                && v["steps_scheduled"].as_u64() == Some(spec.steps as u64)
                && v["cap"].as_f64() == Some(spec.cap)
                && v["parallel_assembly"].as_bool() == Some(spec.parallel_assembly)
                && v["linear"].as_array().map(Vec::len) != Some(0)
        })
}

/// Runs one child (or reuses its stored result) and appends a new result to the results file.
fn run_or_reuse(file: Option<&Path>, spec: CaseSpec) -> Result<Value, String> {
    if let Some(mut v) = stored_result(file, &spec) {
        eprintln!("    (reusing the stored result)");
        v["reused"] = json!(true);
        return Ok(v);
    }
    let v = run_child(spec)?;
    if let Some(f) = file {
        use std::io::Write as _;
        let mut h = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(f)
            .map_err(|e| format!("{}: {e}", f.display()))?;
        writeln!(h, "{v}").map_err(|e| format!("{}: {e}", f.display()))?;
    }
    Ok(v)
}

/// Runs one child; `Err` with what went wrong when it gave no result (crash, kill at the hard
/// limit).
fn run_child(spec: CaseSpec) -> Result<Value, String> {
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let mut cmd = Command::new(exe);
    cmd.args(spec.args())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    let mut child = cmd.spawn().map_err(|e| format!("spawn: {e}"))?;
    let stdout = child.stdout.take().ok_or("no stdout")?;
    let reader = std::thread::spawn(move || {
        BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
            .find_map(|l| l.strip_prefix(RESULT_TAG).map(str::to_string))
    });
    // The cap is checked between steps; a step, the set-up and the linear measurements come on
    // top, so the hard limit is generous.
    let hard = Duration::from_secs_f64(3.0 * spec.cap + 600.0);
    let t = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) if t.elapsed() > hard => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(200)),
            Err(e) => return Err(format!("wait: {e}")),
        }
    };
    let line = reader.join().ok().flatten();
    match (status, line) {
        (_, Some(l)) => serde_json::from_str(&l).map_err(|e| format!("bad result line: {e}")),
        (None, None) => Err(format!(
            "killed at the hard limit of {:.0} s",
            hard.as_secs_f64()
        )),
        (Some(s), None) => Err(format!("child ended with {s} and no result")),
    }
}

/// One case's figures, read back from the child's JSON.
struct Case {
    box_size: f64,
    density: f64,
    v: Value,
}

impl Case {
    fn f(&self, key: &str) -> f64 {
        self.v[key].as_f64().unwrap_or(f64::NAN)
    }
    fn u(&self, key: &str) -> usize {
        self.v[key].as_u64().unwrap_or(0) as usize
    }
    fn unknowns(&self) -> f64 {
        self.f("unknowns")
    }
    fn complete(&self) -> bool {
        !self.v["capped"].as_bool().unwrap_or(true)
            && self.v["failure"].is_null()
            && self.u("steps_done") == self.u("steps_scheduled")
    }
    fn it_per_step(&self) -> f64 {
        self.f("iterations") / self.f("steps_done")
    }
    fn s_per_step(&self) -> f64 {
        self.f("steps_s") / self.f("steps_done")
    }
    /// Seconds per curve: build + steps, measured, or for a capped curve extrapolated as build
    /// + (seconds per step done) × steps scheduled.
    fn curve_s(&self) -> f64 {
        if self.complete() {
            self.f("build_s") + self.f("steps_s")
        } else {
            self.f("build_s") + self.s_per_step() * self.f("steps_scheduled")
        }
    }
    /// CPU seconds per curve (extrapolated likewise).
    fn curve_cpu(&self) -> f64 {
        if self.complete() {
            self.f("build_cpu_s") + self.f("steps_cpu_s")
        } else {
            self.f("build_cpu_s")
                + self.f("steps_cpu_s") / self.f("steps_done") * self.f("steps_scheduled")
        }
    }
    /// CPU seconds of one Newton iteration: the CPU seconds of all steps / iterations.
    fn per_iteration_cpu(&self) -> f64 {
        self.f("steps_cpu_s") / self.f("iterations")
    }
    fn cpu_per_step(&self) -> f64 {
        self.f("steps_cpu_s") / self.f("steps_done")
    }
    fn linear(&self, prefix: &str) -> Option<&Value> {
        self.v["linear"]
            .as_array()?
            .iter()
            .find(|r| r["label"].as_str().is_some_and(|l| l.starts_with(prefix)))
    }
    fn default_linear(&self) -> Option<&Value> {
        self.v["linear"].as_array()?.first()
    }
    /// CPU seconds of one bare factorisation with the default ordering (median).
    fn factorise_cpu(&self) -> f64 {
        self.default_linear()
            .and_then(|r| r["factorise_cpu_s"].as_f64())
            .unwrap_or(f64::NAN)
    }
    fn nnz_l(&self) -> f64 {
        self.default_linear()
            .and_then(|r| r["nnz_l"].as_f64())
            .unwrap_or(f64::NAN)
    }
}

struct Header {
    command: String,
    machine: String,
    date: String,
    commit: String,
    load_start: String,
    cap: f64,
    quick: bool,
    steps: usize,
}

fn fmt_s(s: f64) -> String {
    if !s.is_finite() {
        "–".into()
    } else if s >= 100.0 {
        format!("{s:.0}")
    } else if s >= 1.0 {
        format!("{s:.2}")
    } else if s >= 1e-3 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{:.1} µs", s * 1e6)
    }
}

fn fmt_fit(f: &Result<PowerFit, FitError>) -> String {
    match f {
        Ok(f) => format!("{:.2} (R² {:.3}, {} points)", f.exponent, f.r2, f.n),
        Err(e) => format!("– ({e})"),
    }
}

fn fmt_hms(s: f64) -> String {
    if !s.is_finite() {
        return "–".into();
    }
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

const CURVE_CPU: &str = "CPU s per curve (capped extrapolated)";
const ITERATION_CPU: &str = "CPU s of one Newton iteration";
const FACT_CPU: &str = "CPU s of one bare factorisation";

type Fits = Vec<(String, Vec<(String, Result<PowerFit, FitError>)>)>;

/// The fits per density and pooled: (group label, [(quantity, fit)]).
fn fits(cases: &[Case]) -> Fits {
    let mut groups: Vec<(String, Vec<&Case>)> = Vec::new();
    for rho in [13.0, 38.0] {
        let g: Vec<&Case> = cases.iter().filter(|c| c.density == rho).collect();
        if !g.is_empty() {
            groups.push((format!("ρ̄ {rho}"), g));
        }
    }
    groups.push(("both densities".into(), cases.iter().collect()));
    groups
        .into_iter()
        .map(|(label, g)| {
            let pts = |f: &dyn Fn(&Case) -> f64| -> Vec<(f64, f64)> {
                g.iter().map(|c| (c.unknowns(), f(c))).collect()
            };
            let done: Vec<(f64, f64)> = g
                .iter()
                .filter(|c| c.complete())
                .map(|c| (c.unknowns(), c.curve_cpu()))
                .collect();
            let rows = vec![
                (CURVE_CPU.to_string(), loglog_fit(&pts(&|c| c.curve_cpu()))),
                (
                    "CPU s per curve, complete curves only".to_string(),
                    loglog_fit(&done),
                ),
                (
                    "wall s per curve (capped extrapolated)".to_string(),
                    loglog_fit(&pts(&|c| c.curve_s())),
                ),
                (
                    ITERATION_CPU.to_string(),
                    loglog_fit(&pts(&|c| c.per_iteration_cpu())),
                ),
                (
                    FACT_CPU.to_string(),
                    loglog_fit(&pts(&|c| c.factorise_cpu())),
                ),
                ("nnz(L)".to_string(), loglog_fit(&pts(&|c| c.nnz_l()))),
                (
                    "CPU s of one assembly (serial)".to_string(),
                    loglog_fit(&pts(&|c| c.f("assembly_serial_cpu_s"))),
                ),
                (
                    "Newton iterations per step".to_string(),
                    loglog_fit(&pts(&|c| c.it_per_step())),
                ),
                (
                    "peak memory".to_string(),
                    loglog_fit(&pts(&|c| c.f("peak_mib"))),
                ),
            ];
            (label, rows)
        })
        .collect()
}

fn find<'a>(fits: &'a Fits, group: &str, what: &str) -> Option<&'a PowerFit> {
    fits.iter()
        .find(|(g, _)| g == group)?
        .1
        .iter()
        .find(|(w, _)| w == what)?
        .1
        .as_ref()
        .ok()
}

fn report(
    h: &Header,
    cases: &[Case],
    failures: &[String],
    par_curve: Option<&(Case, Case)>,
    load_end: Option<&str>,
    elapsed: f64,
) -> String {
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Scaling (issue 11, item 5)\n");
    let _ = writeln!(
        w,
        "The cost of a shear curve against the size of the network, the fill-reducing orderings, \
         parallel assembly and factorisation, and what a network of 10⁶ unknowns would take. \
         `docs/performance.md` links here; `docs/growth.md` is about why the Newton iterations \
         per step grow with the box. Regenerate with \
         `nice -n 15 cargo run --release -p mikado-workspace --example scaling` \
         (`-- --quick` for a check in under 3 minutes).\n"
    );
    if h.quick {
        let _ = writeln!(
            w,
            "> **This is the quick mode** (`--quick`: 4L and 8L at ρ̄ 13, {} steps to Γ = 0.5). \
             Its exponents come from two points and say little.\n",
            h.steps
        );
    }
    let _ = writeln!(w, "- command: `{}`", h.command);
    let _ = writeln!(w, "- machine: {} (shared with other jobs)", h.machine);
    let _ = writeln!(
        w,
        "- load average (1, 5, 15 min) at start {}, at end {}",
        h.load_start,
        load_end.unwrap_or("(running)")
    );
    let _ = writeln!(w, "- date: {}; git commit: {}", h.date, h.commit);
    let _ = writeln!(
        w,
        "- scene: the built-in example (periodic RVE, fixed box, rigid crosslinks, l_b = 1e-3 L, \
         the element count of equal elements ≤ {} L graded {} toward the crosslinks, arc-length \
         axial strain, Newton with faer `LLᵀ`, seed 1), box and ρ̄ as given, simple shear to \
         Γ = 0.5 in {} steps; serial unless said; each case in its own child process; cap {:.0} s \
         of wall clock per curve, checked between steps",
        Scene::builtin_example().mesh.max_element_length,
        Scene::builtin_example().mesh.grading,
        h.steps,
        h.cap
    );
    let _ = writeln!(w);
    let _ = writeln!(w, "## The table\n");
    let _ = writeln!(
        w,
        "Unknowns of the RVE; nnz(A), nnz(L): stored entries of the tangent's upper triangle and of \
         its Cholesky factor with the default ordering (AMD, faer's kernel choice); \
         *factorisation*: CPU time of one bare numeric `LLᵀ` of the tangent assembled at the \
         unstrained state (median of repeats, serial); *Newton it.*: the CPU seconds of all the \
         steps divided by the Newton iterations (everything included: assembly, factorisations, \
         line search, retraction, post-processing of each step); *curve*: set-up (mesh, DOF map, \
         pattern, symbolic analysis) plus all steps, wall and CPU; peak memory: `VmHWM` of the \
         child after the curve. The machine is shared, so CPU time is the measure and wall time is \
         what this run got. A capped curve shows the steps done and its seconds per curve are \
         extrapolated as set-up + (seconds per step so far) × steps, marked *extrap.*; its steps \
         come from the start of the curve, where steps may be cheaper than past the first \
         bucklings, so the extrapolation is a lower estimate.\n"
    );
    let _ = writeln!(
        w,
        "| box | ρ̄ | unknowns | nnz(A) | nnz(L) | factorisation (CPU) | Newton it. (CPU) | it./fact. | it./step | steps | CPU s/step | curve (CPU) | curve (wall) | peak memory |"
    );
    let _ = writeln!(
        w,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in cases {
        let steps = if c.complete() {
            format!("{}", c.u("steps_done"))
        } else {
            format!(
                "{} of {}{}",
                c.u("steps_done"),
                c.u("steps_scheduled"),
                if c.v["failure"].is_null() {
                    " (capped)"
                } else {
                    " (failed)"
                }
            )
        };
        let tag = if c.complete() { "" } else { " *extrap.*" };
        let _ = writeln!(
            w,
            "| {}L | {} | {} | {} | {:.3e} | {} | {} | {:.1} | {:.2} | {} | {} | {}{tag} | {}{tag} | {:.0} MiB |",
            c.box_size,
            c.density,
            c.u("unknowns"),
            c.u("nnz_a"),
            c.nnz_l(),
            fmt_s(c.factorise_cpu()),
            fmt_s(c.per_iteration_cpu()),
            c.per_iteration_cpu() / c.factorise_cpu(),
            c.it_per_step(),
            steps,
            fmt_s(c.cpu_per_step()),
            fmt_s(c.curve_cpu()),
            fmt_s(c.curve_s()),
            c.f("peak_mib"),
        );
    }
    for f in failures {
        let _ = writeln!(w, "\n- no result: {f}");
    }
    let failed: Vec<_> = cases
        .iter()
        .filter_map(|c| c.v["failure"].as_str().map(|f| (c, f)))
        .collect();
    for (c, f) in failed {
        let _ = writeln!(
            w,
            "\n- {}L ρ̄ {}: step failure: {}",
            c.box_size,
            c.density,
            f.replace('|', "\\|")
        );
    }

    // Fits.
    let fits = fits(cases);
    let _ = writeln!(w, "\n## Growth exponents\n");
    let _ = writeln!(
        w,
        "Least squares of ln(quantity) against ln(unknowns) (`loglog_fit` in the example, \
         unit-tested to recover a known exponent): quantity ∝ unknowns^p.\n"
    );
    let _ = write!(w, "| quantity |");
    for (g, _) in &fits {
        let _ = write!(w, " p, {g} |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(fits.len()));
    if let Some((_, first)) = fits.first() {
        for (i, (what, _)) in first.iter().enumerate() {
            let _ = write!(w, "| {what} |");
            for (_, rows) in &fits {
                let _ = write!(w, " {} |", fmt_fit(&rows[i].1));
            }
            let _ = writeln!(w);
        }
    }
    let main_group = "ρ̄ 13";
    let curve = find(&fits, main_group, CURVE_CPU);
    let fact = find(&fits, main_group, FACT_CPU);
    if let (Some(c), Some(f)) = (curve, fact) {
        let d = c.exponent - f.exponent;
        let _ = writeln!(
            w,
            "\nAt ρ̄ 13 the CPU seconds per curve grow with exponent {:.2}, one bare factorisation with {:.2}: \
             a difference of {:+.2} ({} the issue's target of 0.2).",
            c.exponent,
            f.exponent,
            d,
            if d.abs() <= 0.2 { "within" } else { "outside" }
        );
    }

    // Orderings.
    let _ = writeln!(w, "\n## Fill-reducing orderings and kernels\n");
    let _ = writeln!(
        w,
        "faer 0.24 offers for a symmetric matrix its approximate minimum degree (AMD, with two \
         controls: the dense-row threshold and aggressive absorption), the natural order, or a \
         custom permutation; and a simplicial or a supernodal kernel (it picks one from the flop \
         count). There is no nested-dissection ordering in faer, and no pure-Rust, well-kept \
         nested-dissection crate among the allowed dependencies (the `metis` crate binds the C \
         library). Each was measured on the same assembled tangent in the same child; the \
         solution of one right-hand side is checked by its normwise backward error \
         ‖Ay − b‖∞ / (‖A‖∞‖y‖∞ + ‖b‖∞) and compared with the default's (max. relative \
         difference, amplified by the condition number of the unscaled tangent). Natural order is not factorised when its factor would exceed {NATURAL_MAX_NNZ} entries.\n"
    );
    let _ = writeln!(
        w,
        "| box | ρ̄ | variant | nnz(L) | supernodal | analysis (wall) | factorisation (CPU) | vs default | factorisation (wall) | backward error | solution diff. |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|");
    for c in cases {
        let base = c.factorise_cpu();
        if let Some(rows) = c.v["linear"].as_array() {
            for r in rows {
                let label = r["label"].as_str().unwrap_or("?");
                if let Some(e) = r["error"].as_str() {
                    let _ = writeln!(
                        w,
                        "| {}L | {} | {label} | {} | – | {} | {e} | – | – | – | – |",
                        c.box_size,
                        c.density,
                        r["nnz_l"]
                            .as_f64()
                            .map_or("–".into(), |v| format!("{v:.3e}")),
                        r["analyse_s"].as_f64().map_or("–".into(), fmt_s),
                    );
                    continue;
                }
                let get = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
                let _ = writeln!(
                    w,
                    "| {}L | {} | {label} | {:.3e} | {} | {} | {} | {:.2}× | {} | {:.1e} | {:.1e} |",
                    c.box_size,
                    c.density,
                    get("nnz_l"),
                    if r["supernodal"].as_bool().unwrap_or(false) {
                        "yes"
                    } else {
                        "no"
                    },
                    fmt_s(get("analyse_s")),
                    fmt_s(get("factorise_cpu_s")),
                    get("factorise_cpu_s") / base,
                    fmt_s(get("factorise_s")),
                    get("backward_error"),
                    get("max_rel_diff"),
                );
            }
        }
    }

    let _ = writeln!(w, "\n{ORDERING_DECISION}");

    // Parallel.
    let _ = writeln!(w, "\n## Parallel assembly and factorisation (2 threads)\n");
    let _ = writeln!(
        w,
        "Ratios of medians measured in the same child, one after the other (serial time / \
         parallel time: above 1 means the parallel one is faster). On a machine shared with other \
         jobs the second core is not always free, so these are what this run got, not what an idle \
         machine gives.\n"
    );
    let _ = writeln!(
        w,
        "| box | ρ̄ | assembly serial (wall / CPU) | parallel (wall / CPU) | wall speed-up | factorisation serial (wall / CPU) | 2 threads (wall / CPU) | wall speed-up |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for c in cases {
        let a_s = c.f("assembly_serial_s");
        let a_p = c.f("assembly_parallel_s");
        let lin = |k: &str, key: &str| {
            c.linear(k)
                .and_then(|r| r[key].as_f64())
                .unwrap_or(f64::NAN)
        };
        let f_s = lin("AMD (default), faer", "factorise_s");
        let f_p = lin("AMD (default), 2 threads", "factorise_s");
        let _ = writeln!(
            w,
            "| {}L | {} | {} / {} | {} / {} | {:.2}× | {} / {} | {} / {} | {:.2}× |",
            c.box_size,
            c.density,
            fmt_s(a_s),
            fmt_s(c.f("assembly_serial_cpu_s")),
            fmt_s(a_p),
            fmt_s(c.f("assembly_parallel_cpu_s")),
            a_s / a_p,
            fmt_s(f_s),
            fmt_s(lin("AMD (default), faer", "factorise_cpu_s")),
            fmt_s(f_p),
            fmt_s(lin("AMD (default), 2 threads", "factorise_cpu_s")),
            f_s / f_p
        );
    }
    if let Some((serial, par)) = par_curve {
        let same = serial.v["last_tau_bits"] == par.v["last_tau_bits"]
            && serial.u("steps_done") == par.u("steps_done");
        let _ = writeln!(
            w,
            "\nA whole curve with `SolverOptions::parallel_assembly` ({}L, ρ̄ {}, {} steps), run right \
             after the serial one: steps {} s wall / {} s CPU against {} s / {} s serial, a wall \
             speed-up of {:.2}×; τ̄ of the last step {} the serial run's.",
            par.box_size,
            par.density,
            par.u("steps_done"),
            fmt_s(par.f("steps_s")),
            fmt_s(par.f("steps_cpu_s")),
            fmt_s(serial.f("steps_s")),
            fmt_s(serial.f("steps_cpu_s")),
            serial.f("steps_s") / par.f("steps_s"),
            if same {
                "is bit-identical to"
            } else {
                "DIFFERS from"
            }
        );
    }

    // The goal.
    let _ = writeln!(w, "\n## 10⁶ unknowns sheared to Γ = 0.5 in under 1 hour?\n");
    let g = GOAL_UNKNOWNS;
    let pick = |what: &str| find(&fits, main_group, what);
    if let (Some(cf), Some(ff), Some(nf), Some(itf)) = (
        pick(CURVE_CPU),
        pick(FACT_CPU),
        pick("nnz(L)"),
        pick(ITERATION_CPU),
    ) {
        let mem = pick("peak memory").map_or(f64::NAN, |m| m.at(g));
        let its = pick("Newton iterations per step").map_or(f64::NAN, |m| m.at(g));
        let biggest = cases
            .iter()
            .filter(|c| c.density == 13.0)
            .max_by(|a, b| a.unknowns().total_cmp(&b.unknowns()));
        let _ = writeln!(
            w,
            "Extrapolated from the ρ̄ 13 fits to {g:.0e} unknowns (ρ̄ 13 in a box of about {:.0} L; \
             the fits are only as good as their range{}):\n",
            biggest.map_or(f64::NAN, |b| b.box_size * (g / b.unknowns()).sqrt()),
            biggest.map_or(String::new(), |b| format!(
                ", which ends at {} unknowns",
                b.u("unknowns")
            ))
        );
        let _ = writeln!(
            w,
            "- CPU seconds per curve (on an idle core, the wall time of a serial run): {} (exponent {:.2});",
            fmt_hms(cf.at(g)),
            cf.exponent
        );
        let _ = writeln!(
            w,
            "- built up from its parts: one Newton iteration {} × {:.1} iterations per step × 50 \
             steps = {};",
            fmt_s(itf.at(g)),
            its,
            fmt_hms(itf.at(g) * its * 50.0)
        );
        let _ = writeln!(
            w,
            "- one bare factorisation {} (exponent {:.2}), nnz(L) {:.2e} ({:.1} GiB of factor, \
             exponent {:.2}); peak memory {:.1} GiB.",
            fmt_s(ff.at(g)),
            ff.exponent,
            nf.at(g),
            nf.at(g) * 8.0 / 1024f64.powi(3),
            nf.exponent,
            mem / 1024.0
        );
        let budget = 3600.0;
        let _ = writeln!(
            w,
            "\nThe hour allows {:.0} Newton iterations at that size, {:.1} per step over 50 steps.",
            budget / itf.at(g),
            budget / itf.at(g) / 50.0
        );
        if let Some(small) = cases
            .iter()
            .filter(|c| c.density == 13.0 && c.complete())
            .min_by(|a, b| a.unknowns().total_cmp(&b.unknowns()))
        {
            let frozen = itf.at(g) * small.it_per_step() * 50.0;
            let _ = writeln!(
                w,
                "With the {:.1} iterations per step of the {}L box instead, the same curve would \
                 take {} ({}), and on two cores with perfect parallel speed-up at best half that.",
                small.it_per_step(),
                small.box_size,
                fmt_hms(frozen),
                if frozen < budget {
                    "under the hour"
                } else {
                    "still over the hour"
                }
            );
        }
        let total_mib = std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("MemTotal:"))
                    .and_then(|l| l.split_whitespace().nth(1))
                    .and_then(|v| v.parse::<f64>().ok())
            })
            .map_or(f64::NAN, |kb| kb / 1024.0);
        let _ = writeln!(
            w,
            "The extrapolated peak memory is {:.1} GiB of this machine's {:.0} GiB: memory {} the limit.",
            mem / 1024.0,
            total_mib / 1024.0,
            if mem < 0.5 * total_mib { "is not" } else { "may be" }
        );
        let verdict = cf.at(g).min(itf.at(g) * its * 50.0);
        let _ = writeln!(
            w,
            "\n**Verdict of this run:** {} (the lower of the two estimates above is {}).",
            if verdict < budget {
                "10⁶ unknowns in under an hour is within reach by extrapolation"
            } else {
                "10⁶ unknowns in under an hour is not reached"
            },
            fmt_hms(verdict)
        );
    } else {
        let _ = writeln!(w, "Not enough ρ̄ 13 points for the fits.");
    }
    // A complete curve at the goal's size answers the question without a fit.
    if let Some(c) = cases
        .iter()
        .filter(|c| c.complete() && c.unknowns() >= GOAL_UNKNOWNS)
        .min_by(|a, b| a.unknowns().total_cmp(&b.unknowns()))
    {
        let _ = writeln!(
            w,
            "\n**Measured:** the {}L box at ρ̄ {} ({} unknowns) was sheared to Γ = 0.5 in {} steps \
             in {} wall / {} CPU (set-up included; {} Newton iterations, {:.1} per step, peak \
             memory {:.1} GiB): {} on this 2-core machine, serial.",
            c.box_size,
            c.density,
            c.u("unknowns"),
            c.u("steps_done"),
            fmt_hms(c.curve_s()),
            fmt_hms(c.curve_cpu()),
            c.u("iterations"),
            c.it_per_step(),
            c.f("peak_mib") / 1024.0,
            if c.curve_s() < 3600.0 {
                "under the hour"
            } else {
                "over the hour"
            }
        );
    }
    let _ = writeln!(w, "\n{}", GOAL_NOTES);
    let _ = writeln!(
        w,
        "\n_{elapsed:.0} s wall for this invocation (results reused from `--results` take none)._"
    );
    md
}

/// The ordering decision recorded in the report (the measurements are in the table above it).
const ORDERING_DECISION: &str =
    "**Chosen: AMD with faer's kernel choice, the default, unchanged.** \
Natural order fills about two orders of magnitude more at the smallest box and is not an option; \
AMD without aggressive absorption fills a few per cent more and is no faster; without dense rows \
AMD gives the same factor (no row of these tangents is dense by AMD's test). The one variant \
that wins is the supernodal kernel forced where faer still picks the simplicial one (the ρ̄ 13 \
boxes up to 16L): its factor stores more entries (the supernodes' padding) but its numeric \
factorisation takes less CPU; where faer already picks supernodal (ρ̄ 38, 32L) the two are the \
same. That is not changed here: a Newton iteration is several factorisations' worth of work, \
so the curve gains less than the bare factorisation, and the change moves the solution of the \
unscaled tangent by its condition number times round-off, so it needs a curve-level \
comparison (τ̄ unchanged within the solver tolerance) before it becomes the default. \
`FaerLlt::with_kernel(CholeskyKernel::Supernodal)` selects it.

**A nested dissection of our own, tried and dropped (2026-12-18, not in this table).** A \
graph nested dissection was written as a `FillOrdering` and measured on these tangents with a \
temporary probe (the patch did not land): unknowns with the same couplings grouped into node \
supervariables, George's level-structure separators from a pseudo-peripheral node (the \
lightest level boundary that leaves each side at least 30 % of the weight), each part ordered \
before its separator, parts of at most `leaf` unknowns ordered by faer's AMD. It filled more \
than AMD and factorised slower on every network: 4L ρ̄ 13 (18 035 unknowns), nnz(L) 2.8–3.0e5 \
against 1.80e5, the fastest kernel 4.5 ms against 2.35 ms; 4L ρ̄ 38 (64 238), 3.4–3.7e6 against \
2.11e6, 52–53 ms against 24–27 ms (more even parts, 45 %, filled 3.9–4.2e6); 16L ρ̄ 13 \
(280 577), 9.6e6–1.09e7 against 2.96e6 (simplicial) and 6.1e6 (supernodal), 144–153 ms against \
57–66 ms. The separators were not the trouble: the first one of the 4L ρ̄ 38 torus held 489 \
unknowns (163 nodes), below the ≈ 2 × 97 crossings of two straight cuts through the box. One \
such separator alone, with AMD on both halves, already filled 2.74e6 (38 ms): on these networks, \
chains of segments between sparse crosslinks, AMD's local choices beat eliminating a separator \
last. AMD on the grouped graph (no separator) gave 2.08e6 and 24.3 ms, the same as AMD on the \
unknowns.";

/// The written analysis of the goal, beside the numbers of the run (kept in sync with the
/// numbers by whoever regenerates the report).
const GOAL_NOTES: &str = "### What stops it, and what would help\n\n\
- **Iterations per step grow with the box.** A load step of a bigger box holds more buckling \
  and snap-through events (they are spread over the area), and one Newton solve with one global \
  line search must resolve them all: the step length is cut for the worst event, so the other \
  regions wait, and slides past an instability are serial in the iterations. The exponent of \
  the iterations per step above is the gap between the curve's exponent and the factorisation's. \
  Remedies: localise the globalisation (nonlinear elimination or a nonlinear Schwarz / ASPIN \
  preconditioner that relaxes each unstable cluster on its own before the global Newton \
  step), or pseudo-transient continuation (a mass or viscous term per unknown, so that each \
  region relaxes on its own time scale); more load steps do not help while the events are \
  resolved one after the other.\n\
- **Each iteration refactorises.** A Newton iteration costs a few bare factorisations (column \
  it./fact. of the table: assembly, line search and retraction come on top). Reusing one \
  factorisation over several iterations (modified Newton, or the old factor as the \
  preconditioner of conjugate gradients on the new tangent) would make most iterations cost a \
  back-substitution, which grows like nnz(L), instead of a factorisation; forcing faer's \
  supernodal kernel where it still picks the simplicial one (see the orderings) makes the \
  factorisations themselves cheaper.\n\
- **Fill and memory.** The line above the verdict says whether the extrapolated peak memory \
  fits this machine. AMD keeps nnz(L) close to linear in the unknowns on these 2D networks; \
  theory (nested dissection on planar graphs) bounds it by n log n and the factorisation by \
  n^1.5.\n\
- **Two cores give at most 2×.** faer's `Par::rayon(2)` factorisation and the parallel assembly \
  are measured above; on this shared machine their wall-clock ratios say more about the share of \
  the CPU the run got than about the speed-up, and their CPU ratios give the overhead.";

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    if argv.first().map(String::as_str) == Some("--child") {
        let spec = match CaseSpec::parse(&argv[1..]) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("scaling: {e}");
                std::process::exit(2);
            }
        };
        match child(spec) {
            Ok(v) => println!("{RESULT_TAG}{v}"),
            Err(e) => {
                eprintln!("scaling child: {e}");
                std::process::exit(1);
            }
        }
        return;
    }
    let args = match parse_args(argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("scaling: {e}");
            std::process::exit(2);
        }
    };
    let steps = if args.quick { QUICK_STEPS } else { STEPS };
    let mut list: Vec<(f64, f64)> = if args.quick {
        vec![(4.0, 13.0), (8.0, 13.0)]
    } else {
        vec![
            (4.0, 13.0),
            (8.0, 13.0),
            (4.0, 38.0),
            (8.0, 38.0),
            (16.0, 13.0),
            (16.0, 38.0),
            (32.0, 13.0),
        ]
    };
    if !args.only.is_empty() {
        list = args.only.clone();
    }
    let mut command = "cargo run --release -p mikado-workspace --example scaling".to_string();
    if !args.raw.is_empty() {
        command.push_str(" --");
        for a in &args.raw {
            command.push(' ');
            command.push_str(a);
        }
    }
    // With a results file, the study's start (date, load) is the first one recorded there, so
    // that a report regenerated from stored results keeps the figures of the run that measured
    // them.
    let events = |kind: &str| -> Vec<Value> {
        args.results
            .as_deref()
            .and_then(|f| std::fs::read_to_string(f).ok())
            .map(|t| {
                t.lines()
                    .filter_map(|l| serde_json::from_str::<Value>(l).ok())
                    .filter(|v| v["event"].as_str() == Some(kind))
                    .collect()
            })
            .unwrap_or_default()
    };
    let append_event = |kind: &str| {
        if let Some(f) = args.results.as_deref() {
            use std::io::Write as _;
            let line =
                json!({"event": kind, "load": report::load_average(), "date": report::utc_now()});
            let ok = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(f)
                .and_then(|mut h| writeln!(h, "{line}"));
            if let Err(e) = ok {
                eprintln!("scaling: cannot append to {}: {e}", f.display());
            }
        }
    };
    let start = events("start").into_iter().next();
    if start.is_none() {
        append_event("start");
    }
    let field =
        |v: &Option<Value>, k: &str| v.as_ref().and_then(|v| v[k].as_str().map(String::from));
    let header = Header {
        command,
        machine: machine(),
        date: field(&start, "date").unwrap_or_else(report::utc_now),
        commit: report::commit(&[":!docs/scaling.md"]),
        load_start: field(&start, "load").unwrap_or_else(report::load_average),
        cap: args.cap,
        quick: args.quick,
        steps,
    };
    let write = report::report_writer("scaling", &args.out);
    let t0 = Instant::now();
    let mut cases: Vec<Case> = Vec::new();
    let mut failures = Vec::new();
    let mut par_curve: Option<(Case, Case)> = None;
    // The curve repeated with parallel assembly: the first case of the list (4L at ρ̄ 13, the
    // built-in example itself).
    let par_case = list.first().copied();
    let stored_failures = events("failure");
    for (i, &(b, rho)) in list.iter().enumerate() {
        eprintln!("[{}/{}] {b}L at ρ̄ {rho} ...", i + 1, list.len());
        // A case that gave no result in an earlier run of this results file (a kill at the
        // hard limit) is reported as such, not run again.
        if let Some(f) = stored_failures.iter().find(|f| {
            f["box"].as_f64() == Some(b)
                && f["density"].as_f64() == Some(rho)
                && f["cap"].as_f64() == Some(args.cap)
        }) {
            eprintln!("    (stored: no result)");
            failures.push(format!(
                "{b}L ρ̄ {rho}: {}",
                f["error"].as_str().unwrap_or("?")
            ));
            continue;
        }
        let spec = CaseSpec {
            box_size: b,
            density: rho,
            steps,
            cap: args.cap,
            parallel_assembly: false,
            linear: true,
        };
        match run_or_reuse(args.results.as_deref(), spec) {
            Ok(v) => {
                let c = Case {
                    box_size: b,
                    density: rho,
                    v,
                };
                if Some((b, rho)) == par_case {
                    eprintln!("    ... and again with parallel assembly");
                    match run_or_reuse(
                        args.results.as_deref(),
                        CaseSpec {
                            parallel_assembly: true,
                            linear: false,
                            ..spec
                        },
                    ) {
                        Ok(pv) => {
                            par_curve = Some((
                                Case {
                                    box_size: b,
                                    density: rho,
                                    v: c.v.clone(),
                                },
                                Case {
                                    box_size: b,
                                    density: rho,
                                    v: pv,
                                },
                            ))
                        }
                        Err(e) => failures.push(format!("{b}L ρ̄ {rho} (parallel assembly): {e}")),
                    }
                }
                cases.push(c);
            }
            Err(e) => {
                if let Some(f) = args.results.as_deref() {
                    use std::io::Write as _;
                    let line = json!({"event": "failure", "box": b, "density": rho,
                        "cap": args.cap, "error": e});
                    let _ = std::fs::OpenOptions::new()
                        .create(true)
                        .append(true)
                        .open(f)
                        .and_then(|mut h| writeln!(h, "{line}"));
                }
                failures.push(format!("{b}L ρ̄ {rho}: {e}"))
            }
        }
        write(&report(
            &header,
            &cases,
            &failures,
            par_curve.as_ref(),
            None,
            t0.elapsed().as_secs_f64(),
        ));
    }
    let stored_end = events("end").into_iter().last();
    let end = match field(&stored_end, "load") {
        Some(l) if cases.iter().all(|c| c.v["reused"].as_bool() == Some(true)) => l,
        _ => {
            append_event("end");
            report::load_average()
        }
    };
    let text = report(
        &header,
        &cases,
        &failures,
        par_curve.as_ref(),
        Some(&end),
        t0.elapsed().as_secs_f64(),
    );
    write(&text);
    println!("report written to {}", args.out.display());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact power laws are recovered to round-off (the log-log least squares is exact on
    /// them; 1e-12 is a few thousand ε of the logs involved).
    #[test]
    fn loglog_fit_recovers_a_known_exponent() {
        for (c, p) in [(3.0e-6, 1.5), (2.0, -0.5), (0.7, 1.0), (1e-9, 2.25)] {
            let pts: Vec<(f64, f64)> = [2.6e3, 1.1e4, 4.2e4, 1.7e5, 6.8e5]
                .iter()
                .map(|&x| (x, c * f64::powf(x, p)))
                .collect();
            let f = loglog_fit(&pts).unwrap();
            assert!((f.exponent - p).abs() < 1e-12, "{p}: {}", f.exponent);
            assert!((f.prefactor / c - 1.0).abs() < 1e-9, "{c}: {}", f.prefactor);
            assert!((f.r2 - 1.0).abs() < 1e-12);
            assert!((f.at(1e6) / (c * 1e6f64.powf(p)) - 1.0).abs() < 1e-9);
        }
    }

    /// Multiplicative noise that is symmetric in log space about the law leaves the slope:
    /// factors e^{±0.1} alternating on equally spaced ln x cancel in the slope exactly when the
    /// pattern is antisymmetric about the mean of ln x (here + − − + on four points).
    #[test]
    fn loglog_fit_is_unbiased_by_symmetric_scatter() {
        let xs: [f64; 4] = [1e3, 1e4, 1e5, 1e6];
        let noise = [0.1, -0.1, -0.1, 0.1];
        let pts: Vec<(f64, f64)> = xs
            .iter()
            .zip(noise)
            .map(|(&x, e)| (x, 5.0 * x.powf(1.3) * f64::exp(e)))
            .collect();
        let f = loglog_fit(&pts).unwrap();
        assert!((f.exponent - 1.3).abs() < 1e-12, "{}", f.exponent);
        assert!(f.r2 < 1.0 && f.r2 > 0.9, "{}", f.r2);
    }

    #[test]
    fn loglog_fit_rejects_bad_input() {
        assert_eq!(loglog_fit(&[]), Err(FitError::TooFewPoints(0)));
        assert_eq!(loglog_fit(&[(1.0, 1.0)]), Err(FitError::TooFewPoints(1)));
        assert_eq!(
            loglog_fit(&[(1.0, 1.0), (2.0, 0.0)]),
            Err(FitError::NotPositive(1))
        );
        assert_eq!(
            loglog_fit(&[(1.0, 1.0), (f64::NAN, 2.0)]),
            Err(FitError::NotPositive(1))
        );
        assert_eq!(
            loglog_fit(&[(-1.0, 1.0), (2.0, 2.0)]),
            Err(FitError::NotPositive(0))
        );
        assert_eq!(
            loglog_fit(&[(3.0, 1.0), (3.0, 2.0)]),
            Err(FitError::DegenerateX)
        );
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }
}
