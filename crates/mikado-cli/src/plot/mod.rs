//! `mikado plot network|curve|orientation`: figures of a run directory, drawn with `plotters`,
//! from the files the run wrote (nothing is simulated again).
//!
//! * `mikado plot network DIR [--step K]`: the deformed network of `DIR/snapshot_<K>.vtp` (the
//!   VTK snapshot of `mikado run --vtk`, read back with [`mikado::vtk::PolyData::from_xml`]),
//!   each element coloured by its axial force `N/EA` on a diverging map symmetric about 0, with
//!   the deformed box outline. Default: the last step with a snapshot. See [`network`].
//! * `mikado plot curve DIR…`: τ̄ and σ̄2 (top) and the stretch and bend energies (bottom) against
//!   Γ from each `DIR/curve.csv`, or, for an ensemble directory, from its `ensemble.csv`
//!   (mean, with a band of ± one standard error). One colour per `DIR`, with a legend.
//!   See [`curve`].
//! * `mikado plot orientation DIR --step K`: the DODF (length- and count-weighted) beside the
//!   affine CODF, and the SOF, against φ, from `DIR/orientation_<K>.csv`, with the principal
//!   directions of `DIR/orientation_<K>.json`. See [`orientation`].
//!
//! # Output
//! SVG by default, PNG with `--png`. The figure goes into the (first) run directory,
//! `network_<K>.svg`, `curve.svg` or `orientation_<K>.svg` (`.png`), unless `--out FILE` names
//! another file; an `--out` ending in `.png` or `.svg` sets the format by itself (`--png` with an
//! `.svg` name is refused). One JSON line goes to stdout: `{"out": FILE}`.
//!
//! Figures are sized for a journal column: 3.4 in wide (326 SVG px at 96 px/in, 8.5 pt text);
//! a PNG is the same figure at 300 dpi (tick labels 7.6 pt). Text is laid out (and, in a PNG, drawn) with the
//! DejaVu Sans font embedded in the binary (`assets/DejaVuSans.ttf`, its licence beside it), so
//! no system font is needed.
//!
//! Every failure is a [`PlotError`] naming the file and what was expected: a missing or
//! non-run directory, a step that has no snapshot (with the steps that have one), a file that
//! does not parse.

pub mod curve;
pub mod network;
pub mod orientation;
pub(crate) mod panel;

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The embedded font (DejaVu Sans 2.37, unmodified; licence in `assets/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family every figure's text uses (registered to [`FONT`]).
const FAMILY: &str = "sans-serif";

/// Figure width, SVG px (1/96 in): 3.4 in, a journal column.
pub(crate) const WIDTH: f64 = 326.0;

/// Base font size in `plotters`' unit, 1.24 × the em in SVG px: 14 gives 11.3 px = 8.5 pt.
pub(crate) const FONT_SIZE: f64 = 14.0;

/// The PNG scale: 300 dpi over the SVG's 96 px/in.
const PNG_SCALE: f64 = 300.0 / 96.0;

/// Arguments of `mikado plot`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    kind: Kind,
}

#[derive(clap::Subcommand, Debug)]
enum Kind {
    /// The deformed network of a VTK snapshot (`mikado run --vtk`), coloured by axial force,
    /// with the box outline: DIR/network_<step>.svg.
    Network(network::Args),
    /// τ̄, σ̄2 and the energies against Γ of one or more runs or ensembles (error bands), with a
    /// legend: DIR/curve.svg (the first DIR).
    Curve(curve::Args),
    /// DODF, CODF and SOF against φ of a snapshot, with the principal directions:
    /// DIR/orientation_<step>.svg.
    Orientation(orientation::Args),
}

/// The output flags every `mikado plot` subcommand takes.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct OutputArgs {
    /// The figure's file [default: in the run directory, `network_<step>.svg`, `curve.svg` or
    /// `orientation_<step>.svg`]; a name ending in `.png` writes a PNG.
    #[arg(long, value_name = "FILE", allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Write a PNG (300 dpi) instead of an SVG.
    #[arg(long)]
    pub png: bool,
}

/// Runs `mikado plot`.
pub fn run(args: Args) -> crate::CliResult {
    let out = match args.kind {
        Kind::Network(a) => network::run(&a)?,
        Kind::Curve(a) => curve::run(&a)?,
        Kind::Orientation(a) => orientation::run(&a)?,
    };
    println!("{}", serde_json::json!({ "out": out }));
    Ok(())
}

/// What went wrong in `mikado plot`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The run directory does not exist (or is not a directory).
    #[error("{}: no such directory (give the output directory of a `mikado run`)", .0.display())]
    NoDirectory(PathBuf),
    /// The directory holds none of the files of a run.
    #[error(
        "{}: not a mikado run directory (it holds neither curve.csv nor ensemble.csv; give the \
         --out directory of a `mikado run`)",
        .0.display()
    )]
    NotARun(PathBuf),
    /// A per-run figure was asked of an ensemble directory.
    #[error(
        "{}: an ensemble directory (ensemble.csv); plot one seed's run, e.g. {}, or the \
         ensemble's curve with `mikado plot curve`",
        .dir.display(),
        .example.display()
    )]
    Ensemble {
        /// The ensemble directory.
        dir: PathBuf,
        /// One of its seed directories (or `DIR/seed_<s>` when it has none).
        example: PathBuf,
    },
    /// The run holds no file of the kind a figure needs.
    #[error("{}: no {what} in this run; {hint}", .dir.display())]
    NoSnapshots {
        /// The run directory.
        dir: PathBuf,
        /// What is missing, e.g. `VTK snapshot (snapshot_<step>.vtp)`.
        what: &'static str,
        /// How to get them.
        hint: &'static str,
    },
    /// The step asked for has no file; `available` are the steps that have one.
    #[error(
        "{}: step {step} has no {what}; the steps that have one: {}",
        .dir.display(),
        list(available)
    )]
    MissingStep {
        /// The run directory.
        dir: PathBuf,
        /// The step asked for.
        step: usize,
        /// What is missing.
        what: &'static str,
        /// The steps that have the file, sorted.
        available: Vec<usize>,
    },
    /// A file could not be read.
    #[error("cannot read {}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file does not hold what it should.
    #[error("{}: {message}", .path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What was wrong, and what was expected.
        message: String,
    },
    /// The output name and `--png` disagree, or the figure cannot be written there.
    #[error("--out {}: {message}", .path.display())]
    Output {
        /// The output file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A flag's value is out of range.
    #[error("{0}")]
    Argument(String),
    /// The embedded font was refused by the text renderer.
    #[error("the embedded font DejaVuSans.ttf cannot be loaded by the text renderer")]
    Font,
    /// Drawing failed.
    #[error("cannot draw the figure {}: {message}", .path.display())]
    Draw {
        /// The output file.
        path: PathBuf,
        /// The renderer's message.
        message: String,
    },
}

fn list(steps: &[usize]) -> String {
    if steps.is_empty() {
        "none".to_string()
    } else {
        steps
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The renderer's error, as a message (drawing is into memory or a temporary file).
pub(crate) type DrawResult = Result<(), String>;

/// Converts a `plotters` drawing error.
pub(crate) fn de<E: std::error::Error + Send + Sync>(
    e: plotters::drawing::DrawingAreaErrorKind<E>,
) -> String {
    e.to_string()
}

/// The drawing area of a figure, or a part of it, on any backend.
pub(crate) type Area<DB> = DrawingArea<DB, Shift>;

/// A figure: its size and how to draw it on any backend.
pub(crate) trait Figure {
    /// Width and height in SVG px (1/96 in).
    fn size(&self) -> (f64, f64);
    /// Draws the figure on `root` (filled white by [`render`]), every length in SVG px times `s`. `marks`: the text may
    /// use combining marks (τ̄): true in an SVG, whose viewer lays out the text; the PNG's
    /// renderer places glyphs one after another, so there the labels spell `τL/EA` instead.
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, s: f64, marks: bool) -> DrawResult;
}

/// The output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Format {
    Svg,
    Png,
}

impl Format {
    fn ext(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
        }
    }
}

/// The output file and format: `--out` (its extension `.png` / `.svg` decides, else `--png`), or
/// `dir/<stem>.svg|png`.
pub(crate) fn output(
    args: &OutputArgs,
    dir: &Path,
    stem: &str,
) -> Result<(PathBuf, Format), PlotError> {
    let flag = if args.png { Format::Png } else { Format::Svg };
    let Some(out) = &args.out else {
        return Ok((dir.join(format!("{stem}.{}", flag.ext())), flag));
    };
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format = match ext.as_deref() {
        Some("png") => Format::Png,
        Some("svg") if args.png => {
            return Err(PlotError::Output {
                path: out.clone(),
                message: "--png writes a PNG, but the name ends in .svg (drop --png, or name \
                          a .png file)"
                    .into(),
            })
        }
        Some("svg") => Format::Svg,
        _ => flag,
    };
    if out.file_name().is_none() {
        return Err(PlotError::Output {
            path: out.clone(),
            message: "is not a file name".into(),
        });
    }
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            return Err(PlotError::Output {
                path: out.clone(),
                message: format!(
                    "cannot write the figure: the directory {} does not exist",
                    parent.display()
                ),
            });
        }
    }
    Ok((out.clone(), format))
}

/// Registers [`FONT`] once as the family [`FAMILY`].
fn register_font() -> Result<(), PlotError> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Draws `fig` into `path`: an SVG is drawn into memory and written whole; a PNG is drawn into a
/// temporary file beside `path` and renamed over it, so that a failed figure leaves no partial
/// file.
pub(crate) fn render(fig: &impl Figure, path: &Path, format: Format) -> Result<(), PlotError> {
    register_font()?;
    let (w, h) = fig.size();
    let draw_err = |message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let write_err = |e: std::io::Error| PlotError::Output {
        path: path.to_path_buf(),
        message: format!("cannot write the figure: {e}"),
    };
    match format {
        Format::Svg => {
            let mut text = String::new();
            {
                let size = (w.round() as u32, h.round() as u32);
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                root.fill(&WHITE).map_err(|e| draw_err(de(e)))?;
                fig.draw(&root, 1.0, true).map_err(draw_err)?;
                root.present().map_err(|e| draw_err(de(e)))?;
            }
            std::fs::write(path, text).map_err(write_err)
        }
        Format::Png => {
            let s = PNG_SCALE;
            let size = ((w * s).round() as u32, (h * s).round() as u32);
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            let tmp = path.with_file_name(format!(
                ".{}.partial.png",
                name.unwrap_or_else(|| "figure".into())
            ));
            let result = (|| {
                let root = BitMapBackend::new(&tmp, size).into_drawing_area();
                root.fill(&WHITE).map_err(de)?;
                fig.draw(&root, s, false)?;
                root.present().map_err(de)
            })();
            match result {
                Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
                    let _ = std::fs::remove_file(&tmp);
                    write_err(e)
                }),
                Err(message) => {
                    let _ = std::fs::remove_file(&tmp);
                    // The bitmap backend reports a file it cannot create as a drawing error.
                    Err(draw_err(message))
                }
            }
        }
    }
}

/// The text style of size `px` SVG px, scaled by `s`.
pub(crate) fn font(px: f64, s: f64) -> TextStyle<'static> {
    (FAMILY, px * s).into_font().color(&BLACK)
}

/// A checked run directory: exists and is a directory.
pub(crate) fn run_dir(dir: &Path) -> Result<(), PlotError> {
    if dir.is_dir() {
        Ok(())
    } else {
        Err(PlotError::NoDirectory(dir.to_path_buf()))
    }
}

/// The steps `k` of the files `<prefix><k><suffix>` in `dir`, sorted.
pub(crate) fn steps_with(dir: &Path, prefix: &str, suffix: &str) -> Result<Vec<usize>, PlotError> {
    let entries = std::fs::read_dir(dir).map_err(|source| PlotError::Read {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut steps: Vec<usize> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let k = name.strip_prefix(prefix)?.strip_suffix(suffix)?;
            if k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            k.parse().ok()
        })
        .collect();
    steps.sort_unstable();
    steps.dedup();
    Ok(steps)
}

/// The error for a directory without the files a per-run figure needs: an ensemble, a run
/// without them (`missing`), or not a run at all.
pub(crate) fn not_here(dir: &Path, missing: PlotError) -> PlotError {
    if dir.join(crate::ensemble::ENSEMBLE_CSV).is_file() {
        let mut seeds: Vec<u64> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .filter_map(|e| crate::ensemble::seed_of_dir(&e.ok()?.file_name().to_string_lossy()))
            .collect();
        seeds.sort_unstable();
        let example = match seeds.first() {
            Some(&s) => dir.join(crate::ensemble::seed_dir_name(s)),
            None => dir.join("seed_<s>"),
        };
        return PlotError::Ensemble {
            dir: dir.to_path_buf(),
            example,
        };
    }
    if dir.join("curve.csv").is_file() {
        missing
    } else {
        PlotError::NotARun(dir.to_path_buf())
    }
}

/// Reads a text file.
pub(crate) fn read_text(path: &Path) -> Result<String, PlotError> {
    std::fs::read_to_string(path).map_err(|source| PlotError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// A CSV file with a header: its column names and, per row, the raw fields.
pub(crate) struct Table {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// Reads `path` (fields split as `curve.csv` quotes them; every row as long as the header).
    pub(crate) fn read(path: &Path) -> Result<Table, PlotError> {
        let text = read_text(path)?;
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = crate::ensemble::split_csv(lines.next().ok_or_else(|| PlotError::Parse {
            path: path.to_path_buf(),
            message: "empty file (a CSV header was expected)".into(),
        })?);
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let f = crate::ensemble::split_csv(line);
            if f.len() != header.len() {
                return Err(PlotError::Parse {
                    path: path.to_path_buf(),
                    message: format!(
                        "row {} has {} fields, the header {}",
                        i + 1,
                        f.len(),
                        header.len()
                    ),
                });
            }
            rows.push(f);
        }
        Ok(Table {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// The number of rows.
    pub(crate) fn len(&self) -> usize {
        self.rows.len()
    }

    /// Column `name` as text.
    pub(crate) fn text_column(&self, name: &str) -> Result<Vec<String>, PlotError> {
        let j = self.index(name)?;
        Ok(self.rows.iter().map(|r| r[j].clone()).collect())
    }

    fn index(&self, name: &str) -> Result<usize, PlotError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| PlotError::Parse {
                path: self.path.clone(),
                message: format!(
                    "no column `{name}` (the header is {})",
                    self.header.join(",")
                ),
            })
    }

    /// Column `name` as numbers; an empty field is `None` (no value), anything else that is not
    /// a finite number is an error.
    pub(crate) fn column(&self, name: &str) -> Result<Vec<Option<f64>>, PlotError> {
        let j = self.index(name)?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let v = r[j].trim();
                if v.is_empty() {
                    return Ok(None);
                }
                match v.parse::<f64>() {
                    Ok(x) if x.is_finite() => Ok(Some(x)),
                    _ => Err(PlotError::Parse {
                        path: self.path.clone(),
                        message: format!("row {}: {name} = `{v}` is not a finite number", i + 1),
                    }),
                }
            })
            .collect()
    }
}

/// `[lo, hi]` of the finite `values` widened by `pad` of the span each side (a flat or empty
/// range becomes ±0.5 about its value, or [−1, 1]).
pub(crate) fn range(values: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.5 * lo.abs() };
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}

/// A line style of width `w` SVG px in `color`, scaled by `s`.
pub(crate) fn stroke(color: RGBColor, w: f64, s: f64) -> ShapeStyle {
    color.stroke_width(((w * s).round() as u32).max(1))
}

/// The colours of successive runs (Okabe–Ito, distinguishable with colour-vision deficiency).
pub(crate) const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names_follow_out_and_png() {
        let dir = Path::new("run");
        let a = OutputArgs::default();
        assert_eq!(
            output(&a, dir, "curve").unwrap(),
            (dir.join("curve.svg"), Format::Svg)
        );
        let png = OutputArgs {
            png: true,
            ..a.clone()
        };
        assert_eq!(
            output(&png, dir, "network_4").unwrap(),
            (dir.join("network_4.png"), Format::Png)
        );
        let named = OutputArgs {
            out: Some("fig.PNG".into()),
            png: false,
        };
        assert_eq!(output(&named, dir, "curve").unwrap().1, Format::Png);
        let clash = OutputArgs {
            out: Some("fig.svg".into()),
            png: true,
        };
        let e = output(&clash, dir, "curve").unwrap_err().to_string();
        assert!(e.contains("--png") && e.contains(".svg"), "{e}");
    }

    #[test]
    fn ranges_are_padded_and_never_empty() {
        assert_eq!(range([0.0, 1.0], 0.1), (-0.1, 1.1));
        assert_eq!(range([2.0, 2.0], 0.1), (1.0, 3.0));
        assert_eq!(range([0.0], 0.1), (-1.0, 1.0));
        assert_eq!(range([f64::NAN], 0.1), (-1.0, 1.0));
    }

    /// The embedded font loads into the renderer, and a figure with text draws into a PNG.
    #[test]
    fn the_embedded_font_loads() {
        register_font().unwrap();
        let mut buf = vec![0u8; 40 * 20 * 3];
        let root = BitMapBackend::with_buffer(&mut buf, (40, 20)).into_drawing_area();
        root.fill(&WHITE).unwrap();
        root.draw_text("Γ τ̄", &font(12.0, 1.0), (2, 2)).unwrap();
        root.present().unwrap();
        drop(root);
        assert!(buf.iter().any(|&b| b < 128), "some text pixels are dark");
    }
}
