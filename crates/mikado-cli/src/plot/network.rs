//! `mikado plot network DIR [--step K] [--force-limit F] [--out FILE] [--png]`: the deformed
//! network of the VTK snapshot `DIR/snapshot_<K>.vtp`.
//!
//! Each line of the snapshot (one per element; a cut element's pieces, with `--vtk-periodic
//! cut`) is drawn at its deformed points and coloured by its cell's `axial_force` `N/EA`
//! (tension positive) on a diverging blue–grey–red map symmetric about 0: blue compression, red
//! tension, grey ≈ 0. The map spans `±F`, `F = max |N/EA|` over the elements unless
//! `--force-limit F` sets it (beyond ±F the colour saturates); the colour bar beside the
//! network shows it. Elements are drawn in order of increasing `|N|`, so the force chains lie on
//! top. The box outline is the deformed periodic cell: the corners `(0, 0)`, `(lx0 + U1, 0)`,
//! `(lx0 + U1 + U12, ly0 + U2)`, `(U12, ly0 + U2)`, from the reference box `box_size` of
//! `DIR/network.json` and the snapshot's `macro_dofs` `[U1, U2, U12]`. Axes are `x/L`, `y/L`
//! at equal scale. The caption gives Γ and the step (the snapshot's `gamma` and `step`).
//!
//! Without `--step` the last step that has a snapshot is drawn. A step without a snapshot is an
//! error naming the steps that have one; a run without any was not run with `--vtk`.

use super::{
    de, font, render, run_dir, steps_with, stroke, Area, DrawResult, Figure, OutputArgs, PlotError,
};
use mikado::vtk::PolyData;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Arguments of `mikado plot network`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The run directory (`mikado run --vtk --out DIR`).
    pub dir: PathBuf,
    /// The step of the snapshot `snapshot_<step>.vtp` [default: the last one there].
    #[arg(long, value_name = "K")]
    pub step: Option<usize>,
    /// The axial force `N/EA` at the ends of the colour map (finite, > 0) [default: the largest
    /// |N/EA|]; larger forces saturate.
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    pub force_limit: Option<f64>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Runs `mikado plot network`; returns the figure's path.
pub fn run(args: &Args) -> Result<PathBuf, PlotError> {
    let dir = &args.dir;
    run_dir(dir)?;
    if let Some(f) = args.force_limit {
        if !(f.is_finite() && f > 0.0) {
            return Err(PlotError::Argument(format!(
                "--force-limit {f}: a finite axial force N/EA > 0 is expected"
            )));
        }
    }
    let steps = steps_with(dir, "snapshot_", ".vtp")?;
    let no_snapshots = || {
        super::not_here(
            dir,
            PlotError::NoSnapshots {
                dir: dir.clone(),
                what: "VTK snapshot (snapshot_<step>.vtp)",
                hint: "run it with `mikado run --vtk` (snapshots at the snapshot strains and at \
                       the end)",
            },
        )
    };
    let step = match args.step {
        Some(k) if steps.contains(&k) => k,
        Some(_) if steps.is_empty() => return Err(no_snapshots()),
        Some(k) => {
            return Err(PlotError::MissingStep {
                dir: dir.clone(),
                step: k,
                what: "VTK snapshot snapshot_<step>.vtp",
                available: steps,
            })
        }
        None => match steps.last() {
            Some(&k) => k,
            None => return Err(no_snapshots()),
        },
    };
    let fig = NetworkFigure::read(dir, step, args.force_limit)?;
    let (path, format) = super::output(&args.output, dir, &format!("network_{step}"))?;
    render(&fig, &path, format)?;
    Ok(path)
}

/// The network of one snapshot, ready to draw.
struct NetworkFigure {
    /// Deformed chords, with their axial force `N/EA`, sorted by increasing `|N|`.
    lines: Vec<([f64; 2], [f64; 2], f64)>,
    /// The deformed box, closed (5 corners).
    outline: Vec<(f64, f64)>,
    /// The colour map's limit `F`.
    limit: f64,
    gamma: Option<f64>,
    step: usize,
    x: (f64, f64),
    y: (f64, f64),
}

/// The caption height, the axes' label areas, the colour bar's width and the margin (SVG px).
const CAPTION: f64 = 18.0;
const X_LABELS: f64 = 30.0;
const Y_LABELS: f64 = 34.0;
const BAR: f64 = 60.0;
const MARGIN: f64 = 6.0;

impl NetworkFigure {
    fn read(dir: &Path, step: usize, limit: Option<f64>) -> Result<Self, PlotError> {
        let path = dir.join(mikado::vtk::vtk_file_name(step));
        let text = super::read_text(&path)?;
        let parse = |message: String| PlotError::Parse {
            path: path.clone(),
            message,
        };
        let data = PolyData::from_xml(&text).map_err(|e| parse(e.to_string()))?;
        let force = &data
            .cell_array("axial_force")
            .ok_or_else(|| parse("no cell array `axial_force`".into()))?
            .values;
        if force.len() != data.lines.len() {
            return Err(parse(format!(
                "axial_force has {} values for {} lines",
                force.len(),
                data.lines.len()
            )));
        }
        let mut lines = Vec::with_capacity(data.lines.len());
        for (&[a, b], &n) in data.lines.iter().zip(force) {
            let (Some(pa), Some(pb)) = (data.points.get(a), data.points.get(b)) else {
                return Err(parse(format!(
                    "a line joins points {a} and {b}, but there are {}",
                    data.points.len()
                )));
            };
            let finite = pa.iter().chain(pb).all(|v| v.is_finite()) && n.is_finite();
            if !finite {
                return Err(parse(format!(
                    "a line from point {a} to {b} has a non-finite position or axial force"
                )));
            }
            lines.push(([pa[0], pa[1]], [pb[0], pb[1]], n));
        }
        lines.sort_by(|p, q| p.2.abs().total_cmp(&q.2.abs()));
        let max_force = lines.iter().map(|l| l.2.abs()).fold(0.0, f64::max);
        let limit = limit.unwrap_or(if max_force > 0.0 { max_force } else { 1.0 });
        let q = match data.field_array("macro_dofs") {
            Some(a) if a.values.len() == 3 => [a.values[0], a.values[1], a.values[2]],
            Some(a) => {
                return Err(parse(format!(
                    "macro_dofs has {} values, [U1, U2, U12] expected",
                    a.values.len()
                )))
            }
            None => return Err(parse("no field array `macro_dofs`".into())),
        };
        let field = |name: &str| {
            data.field_array(name)
                .and_then(|a| a.values.first().copied())
        };
        let [lx, ly] = reference_box(&dir.join("network.json"))?;
        let outline = vec![
            (0.0, 0.0),
            (lx + q[0], 0.0),
            (lx + q[0] + q[2], ly + q[1]),
            (q[2], ly + q[1]),
            (0.0, 0.0),
        ];
        let xs = lines
            .iter()
            .flat_map(|l| [l.0[0], l.1[0]])
            .chain(outline.iter().map(|c| c.0));
        let ys = lines
            .iter()
            .flat_map(|l| [l.0[1], l.1[1]])
            .chain(outline.iter().map(|c| c.1));
        let (x, y) = (super::range(xs, 0.02), super::range(ys, 0.02));
        Ok(NetworkFigure {
            lines,
            outline,
            limit,
            gamma: field("gamma"),
            step,
            x,
            y,
        })
    }

    /// The plotting area's width (SVG px) and height (equal scale in x and y).
    fn plot_size(&self) -> (f64, f64) {
        let w = super::WIDTH - Y_LABELS - BAR - 3.0 * MARGIN;
        let h = w * (self.y.1 - self.y.0) / (self.x.1 - self.x.0);
        (w, h.clamp(0.3 * w, 3.0 * w))
    }
}

/// The reference box `box_size` `[lx0, ly0]` of a network file.
fn reference_box(path: &Path) -> Result<[f64; 2], PlotError> {
    let text = super::read_text(path)?;
    #[derive(serde::Deserialize)]
    struct BoxOnly {
        box_size: [f64; 2],
    }
    let b: BoxOnly = serde_json::from_str(&text).map_err(|e| PlotError::Parse {
        path: path.to_path_buf(),
        message: format!("no reference box `box_size`: {e}"),
    })?;
    if !b.box_size.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(PlotError::Parse {
            path: path.to_path_buf(),
            message: format!("box_size {:?} is not finite and > 0", b.box_size),
        });
    }
    Ok(b.box_size)
}

/// The diverging map at `t` in [−1, 1] (clamped): blue (59, 76, 192) at −1, grey (221, 221, 221)
/// at 0, red (180, 4, 38) at +1, linear in RGB on each side (the end and middle colours of
/// Moreland's cool–warm map).
pub(crate) fn diverging(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let mid = [221.0, 221.0, 221.0];
    let end = if t < 0.0 {
        [59.0, 76.0, 192.0]
    } else {
        [180.0, 4.0, 38.0]
    };
    let a = t.abs();
    let c = |i: usize| (mid[i] + a * (end[i] - mid[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// `n` in superscript digits.
fn superscript(n: i32) -> String {
    let digits = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut t: String = n
        .unsigned_abs()
        .to_string()
        .bytes()
        .map(|b| digits[(b - b'0') as usize])
        .collect();
    if n < 0 {
        t.insert(0, '⁻');
    }
    t
}

/// Tick labels with up to 3 significant digits.
fn sci(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-2..1e3).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.1e}")
    }
}

impl Figure for NetworkFigure {
    fn size(&self) -> (f64, f64) {
        let (_, h) = self.plot_size();
        (super::WIDTH, h + CAPTION + X_LABELS + 2.0 * MARGIN)
    }

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, s: f64, _marks: bool) -> DrawResult {
        let (w, _) = self.size();
        let (main, bar) = root.split_horizontally(((w - BAR) * s).round() as i32);
        let caption = match self.gamma {
            Some(g) => format!("Γ = {}, step {}", sci(g), self.step),
            None => format!("step {}", self.step),
        };
        let fs = super::FONT_SIZE;
        let mut chart = ChartBuilder::on(&main)
            .margin((MARGIN * s) as i32)
            .caption(caption, font(fs, s))
            .x_label_area_size((X_LABELS * s) as i32)
            .y_label_area_size((Y_LABELS * s) as i32)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)
            .map_err(de)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(5)
            .label_style(font(fs * 0.9, s))
            .axis_desc_style(font(fs, s))
            .x_desc("x / L")
            .y_desc("y / L")
            .draw()
            .map_err(de)?;
        let width = 0.8;
        chart
            .draw_series(self.lines.iter().map(|(a, b, n)| {
                PathElement::new(
                    vec![(a[0], a[1]), (b[0], b[1])],
                    stroke(diverging(n / self.limit), width, s),
                )
            }))
            .map_err(de)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                self.outline.clone(),
                stroke(RGBColor(40, 40, 40), 1.0, s),
            )))
            .map_err(de)?;

        // The colour bar: ±F, labelled N/EA.
        let f = self.limit;
        // Ticks in units of 10^p, so that they stay short: "N / EA (10⁻³)".
        let p = f.log10().floor();
        let unit = 10f64.powf(p);
        let desc = if p == 0.0 {
            "axial force N / EA".to_string()
        } else {
            format!("axial force N / EA (10{})", superscript(p as i32))
        };
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(((MARGIN + CAPTION) * s) as i32)
            .margin_bottom(((MARGIN + X_LABELS) * s) as i32)
            .margin_right((MARGIN * s) as i32)
            .y_label_area_size((36.0 * s) as i32)
            .build_cartesian_2d(0.0..1.0, -f..f)
            .map_err(de)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(5)
            .y_label_formatter(&|v| {
                let t = format!("{:.1}", v / unit);
                if t == "-0.0" {
                    "0.0".into()
                } else {
                    t
                }
            })
            .label_style(font(fs * 0.85, s))
            .axis_desc_style(font(fs * 0.9, s))
            .y_desc(desc)
            .draw()
            .map_err(de)?;
        let slices = 64;
        cb.draw_series((0..slices).map(|i| {
            let lo = -f + 2.0 * f * i as f64 / slices as f64;
            let hi = -f + 2.0 * f * (i + 1) as f64 / slices as f64;
            let mid = 0.5 * (lo + hi) / f;
            Rectangle::new([(0.0, lo), (1.0, hi)], diverging(mid).filled())
        }))
        .map_err(de)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_is_symmetric_about_zero() {
        assert_eq!(diverging(0.0), RGBColor(221, 221, 221));
        assert_eq!(diverging(-1.0), RGBColor(59, 76, 192));
        assert_eq!(diverging(1.0), RGBColor(180, 4, 38));
        assert_eq!(diverging(7.0), diverging(1.0));
        assert_eq!(diverging(f64::NAN), diverging(0.0));
        // Equal |t| is equally far from the middle grey on both sides.
        let dist = |c: RGBColor| {
            let d = [c.0 as f64 - 221.0, c.1 as f64 - 221.0, c.2 as f64 - 221.0];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        let (lo, hi) = (dist(diverging(-0.5)), dist(diverging(0.5)));
        let ends = (dist(diverging(-1.0)), dist(diverging(1.0)));
        // Each side is linear: half-way is half the end's distance (±1 from rounding to u8).
        assert!((lo - 0.5 * ends.0).abs() < 1.0 && (hi - 0.5 * ends.1).abs() < 1.0);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(sci(0.0), "0");
        assert_eq!(sci(0.25), "0.250");
        assert_eq!(sci(12.5), "12.5");
        assert_eq!(sci(-3.2e-4), "-3.2e-4");
        assert_eq!(superscript(-3), "⁻³");
        assert_eq!(superscript(12), "¹²");
    }
}
