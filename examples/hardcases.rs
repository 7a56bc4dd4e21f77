//! The hard-case suite of issue 10 (part 6): runs every case of `tests/support/hardcases.rs`
//! through the public facade, one after another on one thread, and writes a Markdown report
//! (default `docs/hardcases.md` of the workspace) with one row per case: unknowns, converged
//! steps of those scheduled, the status (converged, the solver's typed step failure, a timeout,
//! or a non-solver status such as "no load-bearing part after pruning"), mean and worst Newton
//! iterations per step, wall and CPU seconds. A header gives the machine, the date, the git
//! commit and the command; a summary line at the end counts the outcomes.
//!
//! The report is rewritten after every case, so an interrupted run keeps the rows it has.
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example hardcases            # the full suite (~17 min)
//! cargo run --release -p mikado-workspace --example hardcases -- --quick # the ρ̄ 13 subset
//! # options: --filter SUBSTR (repeatable: a case runs if its name contains any of them)
//! #          --out FILE (default docs/hardcases.md)  --max-seconds-per-case S (default 600)
//! #          --list (print the selected case names and exit)
//! #          --retraction, --no-retraction, --no-relaxation, --relaxation, --backtrack-floor F,
//! #          --patches N, --relaxation-threshold T, --relax-after-corrections,
//! #          --predictor tangent|hermite|secant|auto|none, --shift-reach R (solver variants;
//! #          the report's solver line says which)
//! ```

#[path = "support/report.rs"]
#[allow(dead_code)] // each example uses part of it
mod report;
use report::cpu_seconds;

// The tests use helpers (`by_name`, `Case::kind`) that the report does not.
#[allow(dead_code)]
#[path = "../tests/support/hardcases.rs"]
mod hardcases;

use hardcases::{Case, Category, Kind, Outcome};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

const USAGE: &str = "usage: hardcases [--quick] [--filter SUBSTR]... [--out FILE] [--max-seconds-per-case S] [--retraction] [--no-retraction] [--no-relaxation] [--relaxation] [--backtrack-floor F] [--patches N] [--relaxation-threshold T] [--relax-after-corrections] [--predictor KIND] [--shift-reach R] [--list]";

struct Args {
    quick: bool,
    filters: Vec<String>,
    out: PathBuf,
    max_seconds: f64,
    list: bool,
    /// Solver options of every case (the facade's defaults unless a flag below changes them).
    solver: mikado::SolverOptions,
    /// The arguments as given, for the report's command line.
    raw: Vec<String>,
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args {
        quick: false,
        filters: Vec::new(),
        out: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/hardcases.md"),
        max_seconds: 600.0,
        list: false,
        solver: mikado::SolverOptions::default(),
        raw: raw.clone(),
    };
    let mut it = raw.into_iter();
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--quick" => a.quick = true,
            "--list" => a.list = true,
            "--filter" => a.filters.push(value("--filter")?),
            "--out" => a.out = PathBuf::from(value("--out")?),
            "--max-seconds-per-case" => {
                let v = value("--max-seconds-per-case")?;
                a.max_seconds = v
                    .parse::<f64>()
                    .ok()
                    .filter(|s| *s > 0.0 && !s.is_nan())
                    .ok_or(format!(
                        "--max-seconds-per-case `{v}`: allowed a number of seconds > 0 (inf for no cap)"
                    ))?;
            }
            "--no-retraction" => a.solver.retraction = false,
            "--retraction" => a.solver.retraction = true,
            "--no-relaxation" => a.solver.relaxation = false,
            "--relax-after-corrections" => a.solver.relax_before_corrections = false,
            "--relaxation" => a.solver.relaxation = true,
            "--predictor" => a.solver.predictor = value("--predictor")?.parse()?,
            "--shift-reach" => {
                let v = value("--shift-reach")?;
                a.solver.shift_reach = v
                    .parse::<f64>()
                    .ok()
                    .filter(|r| r.is_finite() && *r >= 1.0)
                    .ok_or(format!("--shift-reach `{v}`: allowed a finite number >= 1"))?;
            }
            "--patches" => {
                let v = value("--patches")?;
                a.solver.patches = v
                    .parse::<usize>()
                    .ok()
                    .filter(|&n| n <= 10_000)
                    .ok_or(format!("--patches `{v}`: allowed an integer in 0..=10000"))?;
            }
            "--relaxation-threshold" => {
                let v = value("--relaxation-threshold")?;
                a.solver.relaxation_threshold = v
                    .parse::<f64>()
                    .ok()
                    .filter(|t| t.is_finite() && *t >= 0.0)
                    .ok_or(format!(
                        "--relaxation-threshold `{v}`: allowed a finite number >= 0"
                    ))?;
            }
            "--backtrack-floor" => {
                let v = value("--backtrack-floor")?;
                a.solver.backtrack_floor = v
                    .parse::<f64>()
                    .ok()
                    .filter(|f| *f > 0.0 && *f <= 0.5)
                    .ok_or(format!(
                        "--backtrack-floor `{v}`: allowed a number in (0, 0.5]"
                    ))?;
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

fn machine() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "?".into());
    let cpu = report::cpu_model();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{host}, {cpu}, {cores} cores available (the suite runs on one)")
}

struct Row {
    case: Case,
    outcome: Outcome,
    cpu: f64,
}

struct Header {
    command: String,
    machine: String,
    date: String,
    commit: String,
    load_start: String,
    max_seconds: f64,
    solver: mikado::SolverOptions,
    quick: bool,
    selected: usize,
    total: usize,
}

fn report(h: &Header, rows: &[Row], elapsed: f64, done: bool) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Hard-case suite (issue 10, part 6)\n");
    if h.quick {
        let _ = writeln!(
            md,
            "> **This is the quick subset** (`--quick`: {} of the suite's {} cases, all at ρ̄ 13 in a 4L box, \
             so the 8L and 16L boxes are not in it). The full suite is `cargo run --release -p mikado-workspace --example hardcases` and takes about 17 minutes on one core (996 s wall on 2026-12-18).\n",
            h.selected, h.total
        );
    }
    let _ = writeln!(md, "- command: `{}`", h.command);
    let _ = writeln!(
        md,
        "- machine: {}; load average at start {}",
        h.machine, h.load_start
    );
    let _ = writeln!(md, "- date: {}", h.date);
    let _ = writeln!(md, "- git commit: {}", h.commit);
    let _ = writeln!(
        md,
        "- solver: `mikado::SolverOptions` retraction = {}, relaxation = {}, patches = {}, relaxation_threshold = {:e}, relax_before_corrections = {}, backtrack_floor = {}, predictor = {}, shift_reach = {} (the facade's defaults otherwise), serial; per-case cap {} s of wall clock, checked between steps",
        h.solver.retraction, h.solver.relaxation, h.solver.patches, h.solver.relaxation_threshold, h.solver.relax_before_corrections, h.solver.backtrack_floor, h.solver.predictor.name(), h.solver.shift_reach, h.max_seconds
    );
    let _ = writeln!(
        md,
        "- cases: defined in `tests/support/hardcases.rs`; generated networks use `mikado run`'s merge distance ({} L)\n",
        mikado::scene::DEFAULT_MERGE_DISTANCE
    );
    let _ = writeln!(md, "## Kinds\n");
    for k in Kind::ALL {
        let _ = writeln!(md, "- `{}`: {}", k.name(), k.description());
    }
    let _ = writeln!(
        md,
        "\nColumns: converged steps of those scheduled; Newton iterations per converged step, all step cuts of a step included \
         (a failed step's iterations are in its status); τ̄ = τL/EA of the last converged step (to compare solver versions); \
         seconds of wall clock for the whole case (network, build, steps) and process CPU seconds.\n"
    );
    let _ = writeln!(
        md,
        "| case | unknowns | converged steps | status | mean it./step | worst it./step | τ̄ (last step) | s (wall) | s (CPU) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let o = &r.outcome;
        let mut status = o.status.describe();
        if o.status == hardcases::Status::Converged && o.iterations.len() < o.scheduled {
            status.push_str(" (the stage reached its Γ target early)");
        }
        let _ = writeln!(
            md,
            "| {} | {} | {} of {} | {} | {} | {} | {} | {:.1} | {:.1} |",
            r.case.name,
            o.unknowns.map_or("–".into(), |n| n.to_string()),
            o.iterations.len(),
            o.scheduled,
            status.replace('|', "\\|"),
            o.mean_iterations()
                .map_or("–".into(), |m| format!("{m:.2}")),
            o.worst_iterations().map_or("–".into(), |w| w.to_string()),
            o.last_tau.map_or("–".into(), |t| format!("{t:.10e}")),
            o.seconds,
            r.cpu,
        );
    }
    let notes: Vec<_> = rows.iter().filter(|r| !r.outcome.note.is_empty()).collect();
    if !notes.is_empty() {
        let _ = writeln!(md, "\n## Notes\n");
        for r in notes {
            let _ = writeln!(md, "- `{}`: {}", r.case.name, r.outcome.note);
        }
    }
    let count = |c: Category| {
        rows.iter()
            .filter(|r| r.outcome.status.category() == c)
            .count()
    };
    let over = rows
        .iter()
        .filter(|r| {
            r.outcome
                .worst_iterations()
                .is_some_and(|w| w > hardcases::MAX_ITERATIONS_PER_STEP)
        })
        .count();
    let _ = writeln!(md);
    if !done {
        let _ = writeln!(
            md,
            "**Running**: {} of {} cases done, {elapsed:.0} s so far.",
            rows.len(),
            h.selected
        );
    } else {
        let _ = writeln!(
            md,
            "**Summary**: {} cases: {} converged, {} failed by the solver, {} timed out, {} ended with a non-solver status; \
             {} with a step over {} Newton iterations; {elapsed:.0} s wall in all.",
            rows.len(),
            count(Category::Converged),
            count(Category::SolverFailure),
            count(Category::Timeout),
            count(Category::NonSolver),
            over,
            hardcases::MAX_ITERATIONS_PER_STEP,
        );
    }
    md
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("hardcases: {e}");
            std::process::exit(2);
        }
    };
    let all = hardcases::all();
    let total = all.len();
    let cases: Vec<Case> = all
        .into_iter()
        .filter(|c| !args.quick || c.quick)
        .filter(|c| args.filters.is_empty() || args.filters.iter().any(|f| c.name.contains(f)))
        .collect();
    if args.list {
        for c in &cases {
            println!("{}", c.name);
        }
        return;
    }
    if cases.is_empty() {
        eprintln!("hardcases: no case matches the filters {:?}", args.filters);
        std::process::exit(2);
    }
    let mut command = "cargo run --release -p mikado-workspace --example hardcases".to_string();
    if !args.raw.is_empty() {
        command.push_str(" --");
        for a in &args.raw {
            command.push(' ');
            command.push_str(a);
        }
    }
    let header = Header {
        command,
        machine: machine(),
        date: report::utc_now(),
        commit: report::commit(&[":!docs/hardcases.md"]),
        load_start: report::load_average(),
        max_seconds: args.max_seconds,
        solver: args.solver,
        quick: args.quick,
        selected: cases.len(),
        total,
    };
    let write = report::report_writer("hardcases", &args.out);
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let n = cases.len();
    for (i, case) in cases.into_iter().enumerate() {
        eprint!("[{}/{n}] {} ... ", i + 1, case.name);
        let cpu0 = cpu_seconds();
        let outcome = hardcases::run_with(&case, args.max_seconds, &args.solver);
        let cpu = cpu_seconds() - cpu0;
        eprintln!(
            "{} steps of {}, {}, mean {} worst {} it./step, {:.1} s",
            outcome.iterations.len(),
            outcome.scheduled,
            outcome.status.describe(),
            outcome
                .mean_iterations()
                .map_or("–".into(), |m| format!("{m:.2}")),
            outcome
                .worst_iterations()
                .map_or("–".into(), |w| w.to_string()),
            outcome.seconds
        );
        rows.push(Row { case, outcome, cpu });
        write(&report(&header, &rows, t0.elapsed().as_secs_f64(), false));
    }
    let text = report(&header, &rows, t0.elapsed().as_secs_f64(), true);
    write(&text);
    if let Some(summary) = text.lines().last() {
        println!("{summary}");
    }
    println!("report written to {}", args.out.display());
}
