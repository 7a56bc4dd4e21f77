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

use super::{de, font, render, run_dir, stroke, DrawResult, Figure, OutputArgs, PlotError, Table};
use plotters::coord::Shift;
use plotters::prelude::*;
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
    render(&CurveFigure { runs }, &path, format)?;
    Ok(path)
}

/// One quantity against Γ: the points and, for an ensemble, the standard error at each.
struct Series {
    points: Vec<(f64, f64)>,
    se: Option<Vec<f64>>,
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

struct CurveFigure {
    runs: Vec<Run>,
}

/// The height of one panel, SVG px.
const PANEL: f64 = 200.0;

impl Figure for CurveFigure {
    fn size(&self) -> (f64, f64) {
        (super::WIDTH, 2.0 * PANEL)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        s: f64,
        marks: bool,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(de)?;
        let (top, bottom) = root.split_vertically((PANEL * s).round() as i32);
        let stresses: Vec<_> = self.runs.iter().map(|r| [&r.tau, &r.sigma2]).collect();
        let (y_desc, names) = if marks {
            ("τ̄ = τL/EA,  σ̄₂ = σ₂L/EA", ["τ̄", "σ̄₂"])
        } else {
            ("stress  τL/EA,  σ₂L/EA", ["τL/EA", "σ₂L/EA"])
        };
        panel(&top, s, &stresses, y_desc, names, Some(&self.runs))?;
        let energies: Vec<_> = self.runs.iter().map(|r| [&r.stretch, &r.bend]).collect();
        panel(
            &bottom,
            s,
            &energies,
            "energy / (EA·L)",
            ["stretch", "bend"],
            None,
        )
    }
}

/// One panel: per run two series (solid, dashed) with their bands; the legend names the runs
/// (when `runs` is given) and the two line styles.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: f64,
    series: &[[&Series; 2]],
    y_desc: &str,
    names: [&str; 2],
    runs: Option<&[Run]>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let all = || {
        series.iter().flat_map(|pair| {
            pair.iter().flat_map(|ser| {
                ser.points.iter().enumerate().flat_map(move |(i, p)| {
                    let e = ser.se.as_ref().map_or(0.0, |e| e[i]);
                    [(p.0, p.1 - e), (p.0, p.1 + e)]
                })
            })
        })
    };
    // Γ from 0 (the reference state, which curve.csv does not list) when the curve is positive.
    let x = super::range(all().map(|p| p.0).chain([0.0]), 0.0);
    let y = super::range(all().map(|p| p.1), 0.05);
    let fs = super::FONT_SIZE;
    let mut chart = ChartBuilder::on(area)
        .margin((6.0 * s) as i32)
        .margin_right((10.0 * s) as i32)
        .x_label_area_size((30.0 * s) as i32)
        .y_label_area_size((48.0 * s) as i32)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(de)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(230, 230, 230).stroke_width(1))
        .x_labels(6)
        .y_labels(5)
        .y_label_formatter(&|v| short(*v))
        .label_style(font(fs * 0.9, s))
        .axis_desc_style(font(fs, s))
        .x_desc("shear strain Γ")
        .y_desc(y_desc)
        .draw()
        .map_err(de)?;
    let w = 1.2;
    for (k, pair) in series.iter().enumerate() {
        let color = super::PALETTE[k % super::PALETTE.len()];
        for ser in pair {
            if let Some(se) = &ser.se {
                let upper = ser.points.iter().zip(se).map(|(p, e)| (p.0, p.1 + e));
                let lower = ser.points.iter().zip(se).rev().map(|(p, e)| (p.0, p.1 - e));
                let band: Vec<_> = upper.chain(lower).collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        band,
                        color.mix(0.25).filled(),
                    )))
                    .map_err(de)?;
            }
        }
        let solid = chart
            .draw_series(LineSeries::new(
                pair[0].points.iter().copied(),
                stroke(color, w, s),
            ))
            .map_err(de)?;
        if let Some(runs) = runs {
            let (len, half) = ((14.0 * s) as i32, (1.5 * s) as i32);
            solid.label(runs[k].label.clone()).legend(move |(x, y)| {
                Rectangle::new([(x, y - half), (x + len, y + half)], color.filled())
            });
        }
        chart
            .draw_series(DashedLineSeries::new(
                pair[1].points.iter().copied(),
                (4.0 * s) as i32,
                (3.0 * s) as i32,
                stroke(color, w, s),
            ))
            .map_err(de)?;
    }
    // Legend-only entries for the two line styles.
    let black = stroke(BLACK, w, s);
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(de)?
        .label(names[0])
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + (14.0 * s) as i32, y)], black));
    let dash = (3.0 * s) as i32;
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(de)?
        .label(names[1])
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (dash, 0)], black)
                + PathElement::new(vec![(2 * dash, 0), (3 * dash, 0)], black)
                + PathElement::new(vec![(4 * dash, 0), (5 * dash, 0)], black)
        });
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .margin((4.0 * s) as i32)
        .legend_area_size((18.0 * s) as i32)
        .label_font(font(fs * 0.85, s))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .draw()
        .map_err(de)?;
    Ok(())
}

/// Axis labels with 3 significant digits at most, exponent form outside [1e-3, 1e4).
fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let t = format!("{v:.digits$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        format!("{v:.1e}")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn axis_labels_are_short() {
        assert_eq!(super::short(0.0), "0");
        assert_eq!(super::short(0.0025), "0.0025");
        assert_eq!(super::short(0.1), "0.1");
        assert_eq!(super::short(1.5e-5), "1.5e-5");
    }
}
