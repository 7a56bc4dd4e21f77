//! The figures of issues 4 and 5 ("To report in the closing note"), as a Markdown table and as
//! JSON lines.
//!
//! * Issue 4: for each density (box 4L × 4L, l_b/L = 1e-3, seeds 1..=n), the unit cell and the
//!   periodic RVE at a fixed box (U1 = U2 = 0) in simple shear to Γ = 0.5: τ̄ at Γ = 0.1, 0.3 and
//!   0.5, σ̄2 at Γ = 0.3, seconds per curve and Newton iterations per step.
//! * Issue 5: τ̄ at Γ = 0.3 for the four boundary-condition sets of §4.3 with the exact
//!   incompressible liquid (and with the penalty liquid, k = 2.15e9, with `--penalty`), and ε1, ε2
//!   (and τ̄) at Γ = 0.8 without the liquid for F1 = F2 = 0 (bc free).
//!
//! Every figure is given as mean ± standard error over the seeds that reached it, with the
//! number of seeds. A figure at a Γ between two converged steps is interpolated linearly in Γ;
//! when a free box height makes the final Γ = U12/ly differ from the target and the target is
//! not reached, the last converged step is used if its Γ is within 0.02 of the target
//! (the JSON line gives `gamma_end`). A step failure is printed (stage, step, reason) and the
//! study goes on with the next case; figures beyond the failure are missing.
//!
//! Cases run one after another on one thread, so the figures do not depend on any thread count.
//! Times: wall clock per curve and the process CPU time (utime + stime from `/proc/self/stat`,
//! 100 ticks/s assumed), since the machine may be shared; the load average is printed.
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example study -- --densities 13 --seeds 3
//! # options: --densities 13,38  --seeds N  --quick (half the steps)  --penalty
//! #          --issue 4|5|all  --no-unit-cell  --tolerance T (residual, relative to EA)
//! ```

#[path = "support/report.rs"]
#[allow(dead_code)] // each example uses part of it
mod report;
use report::cpu_seconds;

use mikado::{BcSet, CurveRow, Liquid, Model, NoObserver, Simulation, Stage};
use mikado_network::{FilamentCount, GeneratorOptions, Network};
use std::fmt::Write as _;
use std::time::Instant;

/// Diameter of an actin filament in units of L (the facade's scene default).
const DIAMETER: f64 = 7e-4;
/// The thesis code's bulk modulus (units of EA/L).
const BULK_MODULUS: f64 = 2.15e9;

struct Args {
    densities: Vec<f64>,
    seeds: u64,
    quick: bool,
    penalty: bool,
    issue4: bool,
    issue5: bool,
    unit_cell: bool,
    tolerance: Option<f64>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        densities: vec![13.0, 38.0],
        seeds: 3,
        quick: false,
        penalty: false,
        issue4: true,
        issue5: true,
        unit_cell: true,
        tolerance: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--densities" => {
                a.densities = value("--densities")?
                    .split(',')
                    .map(|s| {
                        s.trim()
                            .parse::<f64>()
                            .map_err(|e| format!("--densities: `{s}`: {e}"))
                    })
                    .collect::<Result<_, _>>()?;
            }
            "--seeds" => {
                a.seeds = value("--seeds")?
                    .parse()
                    .map_err(|e| format!("--seeds: {e}"))?;
                if a.seeds == 0 {
                    return Err("--seeds must be >= 1".into());
                }
            }
            "--tolerance" => {
                a.tolerance = Some(
                    value("--tolerance")?
                        .parse()
                        .map_err(|e| format!("--tolerance: {e}"))?,
                );
            }
            "--quick" => a.quick = true,
            "--penalty" => a.penalty = true,
            "--no-unit-cell" => a.unit_cell = false,
            "--issue" => match value("--issue")?.as_str() {
                "4" => a.issue5 = false,
                "5" => a.issue4 = false,
                "all" => {}
                other => return Err(format!("--issue `{other}` is not one of: 4, 5, all")),
            },
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(a)
}

/// One simulation of the study.
#[derive(Clone)]
struct Case {
    issue: u8,
    density: f64,
    seed: u64,
    model: Model,
    bc: BcSet,
    liquid: Liquid,
    gamma_max: f64,
    steps: usize,
}

impl Case {
    fn label(&self) -> String {
        format!(
            "issue {} rho {} seed {} {} bc {} liquid {} gamma {} in {} steps",
            self.issue,
            self.density,
            self.seed,
            self.model.name(),
            self.bc.name(),
            self.liquid.name(),
            self.gamma_max,
            self.steps
        )
    }
}

struct Outcome {
    rows: Vec<CurveRow>,
    failure: Option<String>,
    build_error: Option<String>,
    unknowns: usize,
    wall: f64,
    cpu: f64,
}

impl Outcome {
    fn iterations_per_step(&self) -> Option<f64> {
        if self.rows.is_empty() {
            return None;
        }
        let n: usize = self.rows.iter().map(|r| r.newton_iterations).sum();
        Some(n as f64 / self.rows.len() as f64)
    }

    /// The value `f(row)` at shear strain `gamma`: interpolated between the converged steps that
    /// bracket it, or the last step if it is within 0.02 of `gamma`.
    fn at(&self, gamma: f64, f: impl Fn(&CurveRow) -> f64) -> Option<f64> {
        let mut prev: Option<(f64, f64)> = None;
        for r in &self.rows {
            let (g, v) = (r.gamma, f(r));
            if (g - gamma).abs() <= 1e-12 {
                return Some(v);
            }
            if let Some((g0, v0)) = prev {
                if (g0 - gamma) * (g - gamma) < 0.0 {
                    return Some(v0 + (v - v0) * (gamma - g0) / (g - g0));
                }
            }
            prev = Some((g, v));
        }
        // Before any step: the undeformed state has zero stress and strain in every figure here.
        let last = self.rows.last()?;
        if self.failure.is_none() && (last.gamma - gamma).abs() <= 0.02 {
            return Some(f(last));
        }
        None
    }
}

fn run_case(case: &Case, network: &Network, tolerance: Option<f64>) -> Outcome {
    let stage = Stage::simple_shear(case.gamma_max, case.steps).bc(case.bc);
    let mut builder = Simulation::builder(network.clone())
        .model(case.model)
        .bending_length(1e-3)
        .liquid(case.liquid)
        .stage(stage);
    if let Some(t) = tolerance {
        builder = builder.tolerance(t);
    }
    let built = builder.build();
    let wall0 = Instant::now();
    let cpu0 = cpu_seconds();
    let mut sim = match built {
        Ok(s) => s,
        Err(e) => {
            return Outcome {
                rows: Vec::new(),
                failure: None,
                build_error: Some(e.to_string()),
                unknowns: 0,
                wall: 0.0,
                cpu: 0.0,
            }
        }
    };
    let unknowns = sim.n_unknowns();
    let failure = sim.run(&mut NoObserver).err().map(|e| e.to_string());
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    Outcome {
        rows: sim.into_results().rows().cloned().collect(),
        failure,
        build_error: None,
        unknowns,
        wall,
        cpu,
    }
}

fn json_num(v: Option<f64>) -> serde_json::Value {
    match v {
        Some(x) if x.is_finite() => serde_json::json!(x),
        _ => serde_json::Value::Null,
    }
}

/// mean ± standard error (n) of the values present.
#[derive(Clone, Copy)]
struct Stat {
    mean: f64,
    se: f64,
    n: usize,
    of: usize,
}

fn stat(values: &[Option<f64>]) -> Stat {
    let v: Vec<f64> = values.iter().flatten().copied().collect();
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n.max(1) as f64;
    let se = if n >= 2 {
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (var / n as f64).sqrt()
    } else {
        f64::NAN
    };
    Stat {
        mean,
        se,
        n,
        of: values.len(),
    }
}

fn cell(s: Stat, digits: usize) -> String {
    if s.n == 0 {
        return format!("missing (0/{})", s.of);
    }
    let base = if s.se.is_finite() {
        format!("{:.*e} ± {:.1e}", digits, s.mean, s.se)
    } else {
        format!("{:.*e}", digits, s.mean)
    };
    if s.n < s.of {
        format!("{base} ({}/{})", s.n, s.of)
    } else {
        base
    }
}

fn cell_plain(s: Stat, digits: usize) -> String {
    if s.n == 0 {
        return format!("missing (0/{})", s.of);
    }
    let base = if s.se.is_finite() {
        format!("{:.*} ± {:.*}", digits, s.mean, digits, s.se)
    } else {
        format!("{:.*}", digits, s.mean)
    };
    if s.n < s.of {
        format!("{base} ({}/{})", s.n, s.of)
    } else {
        base
    }
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("study: {e}");
            std::process::exit(2);
        }
    };
    let scale = if args.quick { 2 } else { 1 };
    let steps_for = |gamma: f64| ((gamma * 100.0).round() as usize / scale).max(1);
    let study_wall = Instant::now();
    let study_cpu = cpu_seconds();
    println!(
        "# load average at start: {}; residual tolerance {}",
        report::load_average(),
        args.tolerance
            .map_or("default (facade, 1e-8 of EA)".to_string(), |t| t
                .to_string())
    );

    let mut cases = Vec::new();
    for &density in &args.densities {
        for seed in 1..=args.seeds {
            if args.issue4 {
                let models: &[Model] = if args.unit_cell {
                    &[Model::UnitCell, Model::Rve]
                } else {
                    &[Model::Rve]
                };
                for &model in models {
                    cases.push(Case {
                        issue: 4,
                        density,
                        seed,
                        model,
                        bc: BcSet::Fixed,
                        liquid: Liquid::None,
                        gamma_max: 0.5,
                        steps: steps_for(0.5),
                    });
                }
            }
            if args.issue5 {
                let mut liquids = vec![Liquid::Incompressible { diameter: DIAMETER }];
                if args.penalty {
                    liquids.push(Liquid::Penalty {
                        bulk_modulus: BULK_MODULUS,
                        diameter: DIAMETER,
                    });
                }
                for liquid in liquids {
                    for bc in BcSet::ALL {
                        cases.push(Case {
                            issue: 5,
                            density,
                            seed,
                            model: Model::Rve,
                            bc,
                            liquid,
                            gamma_max: 0.3,
                            steps: steps_for(0.3),
                        });
                    }
                }
                cases.push(Case {
                    issue: 5,
                    density,
                    seed,
                    model: Model::Rve,
                    bc: BcSet::Free,
                    liquid: Liquid::None,
                    gamma_max: 0.8,
                    steps: steps_for(0.8),
                });
            }
        }
    }

    // Networks, generated once per (density, seed).
    let mut results: Vec<(Case, Outcome)> = Vec::new();
    let mut network: Option<(f64, u64, Network)> = None;
    for case in cases {
        let fresh = !matches!(&network, Some((d, s, _)) if *d == case.density && *s == case.seed);
        if fresh {
            let t = Instant::now();
            let generated = Network::generate(&GeneratorOptions {
                box_size: [4.0, 4.0],
                count: FilamentCount::Density(case.density),
                length: 1.0,
                seed: case.seed,
                // As `mikado run` generates networks (see `network.merge_distance`).
                degeneracy: mikado_network::DegeneracyPolicy {
                    coincidence_tolerance: mikado::scene::DEFAULT_MERGE_DISTANCE,
                    ..Default::default()
                },
                ..Default::default()
            });
            match generated {
                Ok(n) => {
                    eprintln!(
                        "generated rho {} seed {}: {} filaments in {:.3} s",
                        case.density,
                        case.seed,
                        n.filaments.len(),
                        t.elapsed().as_secs_f64()
                    );
                    network = Some((case.density, case.seed, n));
                }
                Err(e) => {
                    eprintln!(
                        "FAILED generating rho {} seed {}: {e}",
                        case.density, case.seed
                    );
                    network = None;
                }
            }
        }
        let Some((_, _, net)) = &network else {
            let out = Outcome {
                rows: Vec::new(),
                failure: None,
                build_error: Some("network generation failed".into()),
                unknowns: 0,
                wall: 0.0,
                cpu: 0.0,
            };
            results.push((case, out));
            continue;
        };
        let out = run_case(&case, net, args.tolerance);
        if let Some(e) = &out.build_error {
            eprintln!("FAILED to build {}: {e}", case.label());
        }
        if let Some(e) = &out.failure {
            eprintln!(
                "STEP FAILURE in {} ({} steps converged): {e}",
                case.label(),
                out.rows.len()
            );
        }
        let last = out.rows.last();
        let line = serde_json::json!({
            "issue": case.issue,
            "density": case.density,
            "seed": case.seed,
            "model": case.model.name(),
            "bc": case.bc.name(),
            "liquid": case.liquid.name(),
            "gamma_max": case.gamma_max,
            "steps": case.steps,
            "unknowns": out.unknowns,
            "converged_steps": out.rows.len(),
            "failure": out.failure.clone().or(out.build_error.clone()),
            "seconds_wall": out.wall,
            "seconds_cpu": json_num(Some(out.cpu)),
            "newton_iterations_per_step": json_num(out.iterations_per_step()),
            "gamma_end": json_num(last.map(|r| r.gamma)),
            "eps1_end": json_num(last.map(|r| r.eps1)),
            "eps2_end": json_num(last.map(|r| r.eps2)),
            "tau_end": json_num(last.map(|r| r.tau)),
            "sigma1_end": json_num(last.map(|r| r.sigma1)),
            "sigma2_end": json_num(last.map(|r| r.sigma2)),
            "tau_0.1": json_num(out.at(0.1, |r| r.tau)),
            "tau_0.3": json_num(out.at(0.3, |r| r.tau)),
            "tau_0.5": json_num(out.at(0.5, |r| r.tau)),
            "sigma2_0.3": json_num(out.at(0.3, |r| r.sigma2)),
            "eps1_0.8": json_num(out.at(0.8, |r| r.eps1)),
            "eps2_0.8": json_num(out.at(0.8, |r| r.eps2)),
            "tau_0.8": json_num(out.at(0.8, |r| r.tau)),
        });
        println!("{line}");
        results.push((case, out));
    }

    // Tables.
    let mut md = String::new();
    let group = |issue: u8, density: f64, pred: &dyn Fn(&Case) -> bool| {
        results
            .iter()
            .filter(|(c, _)| c.issue == issue && c.density == density && pred(c))
            .map(|(_, o)| o)
            .collect::<Vec<_>>()
    };
    if args.issue4 {
        let _ = writeln!(
            md,
            "\n## Issue 4: simple shear, fixed box (U1 = U2 = 0), box 4L, l_b/L = 1e-3, {} seeds\n",
            args.seeds
        );
        let _ = writeln!(md, "| ρ̄ | model | unknowns | τ̄(Γ=0.1) | τ̄(Γ=0.3) | τ̄(Γ=0.5) | σ̄2(Γ=0.3) | s/curve (wall) | s/curve (CPU) | Newton it./step |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
        for &d in &args.densities {
            for model in [Model::UnitCell, Model::Rve] {
                let g = group(4, d, &|c| c.model == model);
                if g.is_empty() {
                    continue;
                }
                let s = |f: &dyn Fn(&Outcome) -> Option<f64>| {
                    stat(&g.iter().map(|o| f(o)).collect::<Vec<_>>())
                };
                let _ = writeln!(
                    md,
                    "| {d} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    model.name(),
                    cell_plain(s(&|o| Some(o.unknowns as f64)), 0),
                    cell(s(&|o| o.at(0.1, |r| r.tau)), 3),
                    cell(s(&|o| o.at(0.3, |r| r.tau)), 3),
                    cell(s(&|o| o.at(0.5, |r| r.tau)), 3),
                    cell(s(&|o| o.at(0.3, |r| r.sigma2)), 3),
                    cell_plain(s(&|o| Some(o.wall)), 2),
                    cell_plain(s(&|o| Some(o.cpu)), 2),
                    cell_plain(s(&|o| o.iterations_per_step()), 2),
                );
            }
        }
    }
    if args.issue5 {
        let _ = writeln!(
            md,
            "\n## Issue 5: τ̄ at Γ = 0.3 with the liquid, four BC sets of §4.3, {} seeds\n",
            args.seeds
        );
        let _ = writeln!(md, "| ρ̄ | liquid | bc | τ̄(Γ=0.3) | Γ at end | ε1 at end | ε2 at end | s/curve (wall) | Newton it./step |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
        for &d in &args.densities {
            for lname in ["incompressible", "penalty"] {
                for bc in BcSet::ALL {
                    let g = group(5, d, &|c| c.liquid.name() == lname && c.bc == bc);
                    if g.is_empty() {
                        continue;
                    }
                    let s = |f: &dyn Fn(&Outcome) -> Option<f64>| {
                        stat(&g.iter().map(|o| f(o)).collect::<Vec<_>>())
                    };
                    let end = |f: fn(&CurveRow) -> f64| move |o: &Outcome| o.rows.last().map(f);
                    let _ = writeln!(
                        md,
                        "| {d} | {lname} | {} | {} | {} | {} | {} | {} | {} |",
                        bc.name(),
                        cell(s(&|o| o.at(0.3, |r| r.tau)), 3),
                        cell_plain(s(&end(|r| r.gamma)), 4),
                        cell(s(&end(|r| r.eps1)), 3),
                        cell(s(&end(|r| r.eps2)), 3),
                        cell_plain(s(&|o| Some(o.wall)), 2),
                        cell_plain(s(&|o| o.iterations_per_step()), 2),
                    );
                }
            }
        }
        let _ = writeln!(
            md,
            "\n## Issue 5: no liquid, F1 = F2 = 0 (bc free), simple shear to Γ = 0.8, {} seeds\n",
            args.seeds
        );
        let _ = writeln!(md, "| ρ̄ | ε1(Γ=0.8) | ε2(Γ=0.8) | τ̄(Γ=0.8) | Γ at end | converged steps | s/curve (wall) | Newton it./step |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for &d in &args.densities {
            let g = group(5, d, &|c| matches!(c.liquid, Liquid::None));
            if g.is_empty() {
                continue;
            }
            let s = |f: &dyn Fn(&Outcome) -> Option<f64>| {
                stat(&g.iter().map(|o| f(o)).collect::<Vec<_>>())
            };
            let _ = writeln!(
                md,
                "| {d} | {} | {} | {} | {} | {} | {} | {} |",
                cell(s(&|o| o.at(0.8, |r| r.eps1)), 3),
                cell(s(&|o| o.at(0.8, |r| r.eps2)), 3),
                cell(s(&|o| o.at(0.8, |r| r.tau)), 3),
                cell_plain(s(&|o| o.rows.last().map(|r| r.gamma)), 4),
                cell_plain(s(&|o| Some(o.rows.len() as f64)), 1),
                cell_plain(s(&|o| Some(o.wall)), 2),
                cell_plain(s(&|o| o.iterations_per_step()), 2),
            );
        }
    }
    let failures: Vec<String> = results
        .iter()
        .filter_map(|(c, o)| {
            o.failure
                .as_ref()
                .or(o.build_error.as_ref())
                .map(|e| format!("- {}: {e}", c.label()))
        })
        .collect();
    if !failures.is_empty() {
        let _ = writeln!(md, "\n## Failures\n");
        for f in failures {
            let _ = writeln!(md, "{f}");
        }
    }
    let _ = writeln!(
        md,
        "\nStudy: {:.1} s wall, {:.1} s CPU; load average at end: {}",
        study_wall.elapsed().as_secs_f64(),
        cpu_seconds() - study_cpu,
        report::load_average()
    );
    println!("{md}");
}
