//! `mikado plot curve DIR… [--out FILE] [--png]`: the stress–strain curves of one or more runs.
//!
//! Top panel: the shear stress `τ̄ = τL/EA` (solid) and the normal stress `σ̄2 = σ2 L/EA`
//! (dashed, tension positive) against the shear strain `Γ = U12/ly`; bottom panel: the stretching
//! (solid) and bending (dashed) energies in units of `EA·L`, against Γ. Each `DIR` is one colour
//! and one legend entry, labelled with `DIR` as given:
//!
//! * a run directory (`curve.csv`, columns `gamma`, `tau`, `sigma2`, `energy_stretch`,
//!   `energy_bend`) is drawn as lines through its converged steps;
//! * an ensemble directory (`ensemble.csv` of `mikado run --seeds` or `mikado merge`, columns
//!   `n`, `<col>_mean`, `<col>_se`) is drawn as the mean with a band of ± one standard error,
//!   over the steps that at least one seed reached (`n ≥ 1`; where `n < 2` the standard error is
//!   empty and the band has zero width there). Its legend entry says how many seeds (the largest
//!   `n`).
//!
//! A directory whose `status.json` does not say `finished` (a killed run stays `running`, a
//! failed one says `failed`) has that status after its label: its curve is partial.
//!
//! The figure goes to the first `DIR`'s `curve.svg` unless `--out` names a file.

use super::panel::{Label, Line, Panel, Panels, Series};
use super::{render, run_dir, OutputArgs, PlotError, Table};
use std::path::{Path, PathBuf};

/// Arguments of `mikado plot curve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run or ensemble directories (each holds curve.csv or ensemble.csv); one legend entry each.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Runs `mikado plot curve`; returns the figure's path.
pub fn run(args: &Args) -> Result<PathBuf, PlotError> {
    let runs = args
        .dirs
        .iter()
        .map(|d| Run::read(d))
        .collect::<Result<Vec<_>, _>>()?;
    let (path, format) = super::output(&args.output, &args.dirs[0], "curve")?;
    render(&curve_figure(runs), &path, format)?;
    Ok(path)
}

/// The curves of one directory.
struct Run {
    label: String,
    tau: Series,
    sigma2: Series,
    stretch: Series,
    bend: Series,
}

/// The quantities drawn, by their curve.csv column.
const COLUMNS: [&str; 4] = ["tau", "sigma2", "energy_stretch", "energy_bend"];

impl Run {
    fn read(dir: &Path) -> Result<Run, PlotError> {
        run_dir(dir)?;
        let ensemble = dir.join(crate::ensemble::ENSEMBLE_CSV);
        let single = dir.join("curve.csv");
        let label = dir.display().to_string();
        let mut label = label.trim_end_matches('/').to_string();
        if let Some(status) = run_status(dir) {
            if status != "finished" {
                label.push_str(&format!(" ({status})"));
            }
        }
        let (series, label, path, rows) = if ensemble.is_file() {
            let t = Table::read(&ensemble)?;
            let n = t.column("n")?;
            let gamma = t.column("gamma_mean")?;
            let keep: Vec<bool> = n
                .iter()
                .zip(&gamma)
                .map(|(n, g)| n.is_some_and(|n| n >= 1.0) && g.is_some())
                .collect();
            let seeds = n.iter().flatten().fold(0.0, |a: f64, &b| a.max(b));
            let mut series = Vec::new();
            for c in COLUMNS {
                let mean = t.column(&format!("{c}_mean"))?;
                let se = t.column(&format!("{c}_se"))?;
                let mut points = Vec::new();
                let mut err = Vec::new();
                for i in 0..t.len() {
                    if let (true, Some(g), Some(m)) = (keep[i], gamma[i], mean[i]) {
                        points.push((g, m));
                        err.push(se[i].unwrap_or(0.0));
                    }
                }
                series.push(Series {
                    points,
                    se: Some(err),
                });
            }
            let label = format!("{label} ({seeds} seeds, ± s.e.)");
            (series, label, ensemble, t.len())
        } else if single.is_file() {
            let t = Table::read(&single)?;
            let gamma = t.column("gamma")?;
            let mut series = Vec::new();
            for c in COLUMNS {
                let v = t.column(c)?;
                let points = gamma
                    .iter()
                    .zip(&v)
                    .filter_map(|(g, v)| Some(((*g)?, (*v)?)))
                    .collect();
                series.push(Series { points, se: None });
            }
            (series, label, single, t.len())
        } else {
            return Err(PlotError::NotARun(dir.to_path_buf()));
        };
        if series[0].points.is_empty() {
            return Err(PlotError::Parse {
                path,
                message: format!(
                    "no step to draw ({rows} rows; the run has not converged a step yet)"
                ),
            });
        }
        let mut it = series.into_iter();
        let mut next = || it.next().expect("one series per column");
        Ok(Run {
            label,
            tau: next(),
            sigma2: next(),
            stretch: next(),
            bend: next(),
        })
    }
}

/// The `status` of `dir/status.json` (`running`, `finished`, `failed`), if it is there.
fn run_status(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(crate::run::STATUS_FILE)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["status"].as_str().map(str::to_string)
}

/// The figure of `mikado plot curve`: τ̄ and σ̄2 (top), the energies (bottom), one colour per
/// run, drawn by [`super::panel`].
fn curve_figure(runs: Vec<Run>) -> Panels {
    let gamma = || Label::plain("shear strain Γ");
    let mut top = Panel::new(
        gamma(),
        Label::marked("τ̄ = τL/EA,  σ̄₂ = σ₂L/EA", "stress  τL/EA,  σ₂L/EA"),
    );
    top.x_from_zero = true;
    top.styles = vec![
        (Label::marked("τ̄", "τL/EA"), false),
        (Label::marked("σ̄₂", "σ₂L/EA"), true),
    ];
    let mut bottom = Panel::new(gamma(), Label::plain("energy / (EA·L)"));
    bottom.x_from_zero = true;
    bottom.styles = vec![
        (Label::plain("stretch"), false),
        (Label::plain("bend"), true),
    ];
    for (k, run) in runs.into_iter().enumerate() {
        let color = super::PALETTE[k % super::PALETTE.len()];
        let line = |series, dashed, legend| Line {
            series,
            color,
            dashed,
            legend,
        };
        top.lines.push(line(run.tau, false, Some(run.label)));
        top.lines.push(line(run.sigma2, true, None));
        bottom.lines.push(line(run.stretch, false, None));
        bottom.lines.push(line(run.bend, true, None));
    }
    Panels {
        panels: vec![top, bottom],
    }
}
