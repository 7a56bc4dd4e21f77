//! `mikado plot orientation DIR --step K [--out FILE] [--png]`: the orientation distributions of
//! a snapshot (thesis ch. 6), from `DIR/orientation_<K>.csv` and `DIR/orientation_<K>.json`
//! (written by `mikado run` at the snapshot strains, see [`mikado::post`]).
//!
//! Cartesian, against the current element angle φ in degrees over [0°, 180°), per bin:
//! * top: the DODF, length-weighted (solid) and count-weighted (dashed), beside the affine CODF
//!   under the snapshot's macroscopic `F` (black), all per radian with area 1;
//! * bottom: the SOF, the sum of section slack in each bin (units of L).
//!
//! Both panels mark the principal directions of the stretch, `v1` (λ1, the largest) and `v2`,
//! at their angles from e1 (`principal.angle1_deg`, `angle2_deg` of the JSON, taken modulo 180°),
//! when the JSON is there and has them; the caption gives Γ and the step.

use super::panel::{draw_legend, draw_marker, MARKER_GREY};
use super::{
    de, font, render, run_dir, steps_with, stroke, Area, DrawResult, Figure, OutputArgs, PlotError,
    Table,
};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::PathBuf;

/// Arguments of `mikado plot orientation`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The run directory (with `orientation_<step>.csv`: `mikado run --snapshots G1,...`).
    pub dir: PathBuf,
    /// The step of the snapshot `orientation_<step>.csv`.
    #[arg(long, value_name = "K")]
    pub step: usize,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// A principal direction: its angle in [0°, 180°) and stretch.
struct Direction {
    angle_deg: f64,
    lambda: f64,
}

struct OrientationFigure {
    /// Bin edges, degrees.
    edges: Vec<(f64, f64)>,
    dodf_length: Vec<f64>,
    dodf_count: Vec<f64>,
    codf: Vec<f64>,
    sof: Vec<f64>,
    principal: Vec<Direction>,
    gamma: Option<f64>,
    step: usize,
}

/// Runs `mikado plot orientation`; returns the figure's path.
pub fn run(args: &Args) -> Result<PathBuf, PlotError> {
    let dir = &args.dir;
    run_dir(dir)?;
    let csv = dir.join(mikado::post::orientation_file_name(args.step));
    if !csv.is_file() {
        let available = steps_with(dir, "orientation_", ".csv")?;
        if available.is_empty() {
            return Err(super::not_here(
                dir,
                PlotError::NoSnapshots {
                    dir: dir.clone(),
                    what: "orientation snapshot (orientation_<step>.csv)",
                    hint: "give the run snapshot strains: `mikado run --snapshots G1,G2,...` or \
                           the scene's outputs.snapshot_strains",
                },
            ));
        }
        return Err(PlotError::MissingStep {
            dir: dir.clone(),
            step: args.step,
            what: "orientation snapshot orientation_<step>.csv",
            available,
        });
    }
    let t = Table::read(&csv)?;
    let col = |name: &str| -> Result<Vec<f64>, PlotError> {
        t.column(name)?
            .into_iter()
            .enumerate()
            .map(|(i, v)| {
                v.ok_or_else(|| PlotError::Parse {
                    path: csv.clone(),
                    message: format!("row {}: {name} is empty", i + 1),
                })
            })
            .collect()
    };
    let (lo, hi) = (col("phi_lo")?, col("phi_hi")?);
    if t.len() == 0 {
        return Err(PlotError::Parse {
            path: csv.clone(),
            message: "no bins".into(),
        });
    }
    let edges = lo
        .iter()
        .zip(&hi)
        .map(|(a, b)| (a.to_degrees(), b.to_degrees()))
        .collect();
    let summary = dir.join(mikado::post::summary_file_name(args.step));
    let (principal, gamma) = if summary.is_file() {
        read_summary(&summary)?
    } else {
        (Vec::new(), None)
    };
    let fig = OrientationFigure {
        edges,
        dodf_length: col("dodf_length")?,
        dodf_count: col("dodf_count")?,
        codf: col("codf")?,
        sof: col("sof")?,
        principal,
        gamma,
        step: args.step,
    };
    let (path, format) = super::output(&args.output, dir, &format!("orientation_{}", args.step))?;
    render(&fig, &path, format)?;
    Ok(path)
}

/// The principal directions and Γ of `orientation_<step>.json` (either may be absent).
fn read_summary(path: &std::path::Path) -> Result<(Vec<Direction>, Option<f64>), PlotError> {
    let text = super::read_text(path)?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| PlotError::Parse {
        path: path.to_path_buf(),
        message: format!("not JSON: {e}"),
    })?;
    let num = |v: &serde_json::Value| v.as_f64().filter(|x| x.is_finite());
    let mut dirs = Vec::new();
    let p = &v["principal"];
    for (a, l) in [("angle1_deg", "lambda1"), ("angle2_deg", "lambda2")] {
        if let (Some(a), Some(l)) = (num(&p[a]), num(&p[l])) {
            dirs.push(Direction {
                angle_deg: a.rem_euclid(180.0),
                lambda: l,
            });
        }
    }
    Ok((dirs, num(&v["gamma"])))
}

/// The height of one panel, SVG px.
const PANEL: f64 = 190.0;
const CAPTION: f64 = 20.0;

impl OrientationFigure {
    /// A per-bin value as a step line over the bin edges.
    fn steps(&self, values: &[f64]) -> Vec<(f64, f64)> {
        self.edges
            .iter()
            .zip(values)
            .flat_map(|(&(a, b), &v)| [(a, v), (b, v)])
            .collect()
    }

    #[allow(clippy::type_complexity)]
    fn panel<DB: DrawingBackend>(
        &self,
        area: &Area<DB>,
        s: f64,
        y_desc: &str,
        lines: &[(&[f64], &str, RGBColor, bool)],
    ) -> DrawResult {
        let fs = super::FONT_SIZE;
        let ymax = lines
            .iter()
            .flat_map(|l| l.0.iter().copied())
            .fold(0.0, f64::max);
        let ymax = if ymax > 0.0 { 1.15 * ymax } else { 1.0 };
        let mut chart = ChartBuilder::on(area)
            .margin((6.0 * s) as i32)
            .margin_right((10.0 * s) as i32)
            .x_label_area_size((30.0 * s) as i32)
            .y_label_area_size((44.0 * s) as i32)
            .build_cartesian_2d(0.0..180.0, 0.0..ymax)
            .map_err(de)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .bold_line_style(RGBColor(230, 230, 230).stroke_width(1))
            .x_labels(7)
            .y_labels(5)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .label_style(font(fs * 0.9, s))
            .axis_desc_style(font(fs, s))
            .x_desc("element angle φ (degrees)")
            .y_desc(y_desc)
            .draw()
            .map_err(de)?;
        let w = 1.2;
        for (k, d) in self.principal.iter().enumerate() {
            let grey = MARKER_GREY;
            draw_marker(&mut chart, d.angle_deg, (0.0, ymax), s)?;
            let sub = ["₁", "₂"][k.min(1)];
            let label = format!("v{sub} (λ{sub} = {:.3})", d.lambda);
            // Labels inside the plot, to the right of the line unless near the right edge.
            let right = d.angle_deg < 120.0;
            let x = if right {
                d.angle_deg + 2.0
            } else {
                d.angle_deg - 2.0
            };
            let pos = if right { HPos::Left } else { HPos::Right };
            let style = font(fs * 0.8, s).color(&grey).pos(Pos::new(pos, VPos::Top));
            chart
                .draw_series(std::iter::once(Text::new(
                    label,
                    (x, ymax * (0.98 - 0.07 * k as f64)),
                    style,
                )))
                .map_err(de)?;
        }
        for &(values, name, color, dashed) in lines {
            let points = self.steps(values);
            let style = stroke(color, w, s);
            let legend = move |(x, y): (i32, i32)| {
                PathElement::new(vec![(x, y), (x + (14.0 * s) as i32, y)], style)
            };
            if dashed {
                chart
                    .draw_series(DashedLineSeries::new(
                        points,
                        (4.0 * s) as i32,
                        (2.0 * s) as i32,
                        style,
                    ))
                    .map_err(de)?
                    .label(name)
                    .legend(legend);
            } else {
                chart
                    .draw_series(LineSeries::new(points, style))
                    .map_err(de)?
                    .label(name)
                    .legend(legend);
            }
        }
        if lines.len() < 2 {
            return Ok(());
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight, s)
    }
}

impl Figure for OrientationFigure {
    fn size(&self) -> (f64, f64) {
        (super::WIDTH, CAPTION + 2.0 * PANEL)
    }

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, s: f64, _marks: bool) -> DrawResult {
        let caption = match self.gamma {
            Some(g) => format!("Γ = {g:.3}, step {}", self.step),
            None => format!("step {}", self.step),
        };
        let (head, body) = root.split_vertically((CAPTION * s).round() as i32);
        let centre = Pos::new(HPos::Center, VPos::Center);
        head.draw_text(
            &caption,
            &font(super::FONT_SIZE, s).pos(centre),
            (
                (super::WIDTH * s / 2.0) as i32,
                (CAPTION * s / 2.0) as i32 + 2,
            ),
        )
        .map_err(de)?;
        let (top, bottom) = body.split_vertically((PANEL * s).round() as i32);
        let p = super::PALETTE;
        self.panel(
            &top,
            s,
            "distribution (1/rad)",
            &[
                (&self.dodf_length, "DODF, length", p[0], false),
                (&self.dodf_count, "DODF, count", p[1], true),
                (&self.codf, "CODF (affine)", BLACK, false),
            ],
        )?;
        self.panel(
            &bottom,
            s,
            "SOF: slack in the bin (L)",
            &[(&self.sof, "SOF", p[2], false)],
        )
    }
}
