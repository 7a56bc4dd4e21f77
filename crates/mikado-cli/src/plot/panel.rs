//! Panels of lines with error bands, stacked vertically: the drawing behind `mikado plot curve`
//! and the thesis figures of `mikado figure`.
//!
//! A [`Panel`] holds [`Line`]s (points, an optional ± standard error band, a colour, solid or
//! dashed, an optional legend entry naming the run), legend-only entries for the line styles
//! (`τ̄` solid, `σ̄₂` dashed), optional vertical marker lines (principal directions) and a
//! caption. [`Panels`] stacks them into one figure of a journal column's width.

use super::{de, font, stroke, Area, DrawResult, Figure};
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One quantity against the abscissa: the points and, for an ensemble, the standard error at
/// each (the band is ± that).
#[derive(Clone, Debug, Default)]
pub(crate) struct Series {
    pub points: Vec<(f64, f64)>,
    pub se: Option<Vec<f64>>,
}

/// A text in two spellings: with combining marks (`τ̄`, for an SVG, whose viewer lays out the
/// text) and without (`τL/EA`, for the PNG renderer, which places glyphs one after another).
#[derive(Clone, Debug)]
pub(crate) struct Label {
    pub svg: String,
    pub png: String,
}

impl Label {
    /// The same text in both spellings.
    pub fn plain(s: impl Into<String>) -> Label {
        let s = s.into();
        Label {
            svg: s.clone(),
            png: s,
        }
    }

    /// Two spellings.
    pub fn marked(svg: impl Into<String>, png: impl Into<String>) -> Label {
        Label {
            svg: svg.into(),
            png: png.into(),
        }
    }

    pub(crate) fn get(&self, marks: bool) -> &str {
        if marks {
            &self.svg
        } else {
            &self.png
        }
    }
}

/// One drawn line.
#[derive(Clone, Debug)]
pub(crate) struct Line {
    pub series: Series,
    pub color: RGBColor,
    pub dashed: bool,
    /// A legend entry (a colour patch) naming what the colour is.
    pub legend: Option<String>,
}

/// Where a panel's legend goes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Corner {
    UpperLeft,
    LowerLeft,
    UpperRight,
}

/// One panel.
#[derive(Clone, Debug)]
pub(crate) struct Panel {
    pub x_desc: Label,
    pub y_desc: Label,
    pub lines: Vec<Line>,
    /// Legend-only entries in black: the style's name and whether it is dashed.
    pub styles: Vec<(Label, bool)>,
    /// Include x = 0 in the range (the reference state, which curve.csv does not list).
    pub x_from_zero: bool,
    /// Vertical grey dashed lines at these abscissae, each labelled.
    pub markers: Vec<(f64, Label)>,
    /// A caption above the panel.
    pub caption: Option<Label>,
    pub legend_at: Corner,
}

impl Panel {
    /// An empty panel with these axis descriptions.
    pub fn new(x_desc: Label, y_desc: Label) -> Panel {
        Panel {
            x_desc,
            y_desc,
            lines: Vec::new(),
            styles: Vec::new(),
            x_from_zero: false,
            markers: Vec::new(),
            caption: None,
            legend_at: Corner::UpperLeft,
        }
    }
}

/// Panels stacked vertically, each [`PANEL`] high (plus [`CAPTION`] when captioned).
pub(crate) struct Panels {
    pub panels: Vec<Panel>,
}

/// The height of one panel, SVG px.
pub(crate) const PANEL: f64 = 200.0;
/// The height of a panel's caption strip, SVG px.
pub(crate) const CAPTION: f64 = 16.0;

impl Panels {
    fn height(p: &Panel) -> f64 {
        PANEL + if p.caption.is_some() { CAPTION } else { 0.0 }
    }
}

impl Figure for Panels {
    fn size(&self) -> (f64, f64) {
        (super::WIDTH, self.panels.iter().map(Panels::height).sum())
    }

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, s: f64, marks: bool) -> DrawResult {
        let mut rest = root.clone();
        for p in &self.panels {
            let (mut area, below) = rest.split_vertically((Panels::height(p) * s).round() as i32);
            if let Some(c) = &p.caption {
                let (head, body) = area.split_vertically((CAPTION * s).round() as i32);
                let centre = Pos::new(HPos::Center, VPos::Center);
                head.draw_text(
                    c.get(marks),
                    &font(super::FONT_SIZE * 0.95, s).pos(centre),
                    (
                        (super::WIDTH * s / 2.0) as i32,
                        (CAPTION * s / 2.0) as i32 + 2,
                    ),
                )
                .map_err(de)?;
                area = body;
            }
            draw_panel(&area, s, p, marks)?;
            rest = below;
        }
        Ok(())
    }
}

/// Draws one panel on `area` (lengths in SVG px times `s`).
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    s: f64,
    p: &Panel,
    marks: bool,
) -> DrawResult {
    let all = || {
        p.lines.iter().flat_map(|l| {
            let ser = &l.series;
            ser.points.iter().enumerate().flat_map(move |(i, pt)| {
                let e = ser.se.as_ref().map_or(0.0, |e| e[i]);
                [(pt.0, pt.1 - e), (pt.0, pt.1 + e)]
            })
        })
    };
    let zero = p.x_from_zero.then_some(0.0);
    let x = super::range(all().map(|q| q.0).chain(zero), 0.0);
    let y = super::range(all().map(|q| q.1), 0.05);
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
        .x_label_formatter(&|v| short(*v))
        .y_label_formatter(&|v| short(*v))
        .label_style(font(fs * 0.9, s))
        .axis_desc_style(font(fs, s))
        .x_desc(p.x_desc.get(marks))
        .y_desc(p.y_desc.get(marks))
        .draw()
        .map_err(de)?;
    let grey = MARKER_GREY;
    for (k, (at, label)) in p.markers.iter().enumerate() {
        draw_marker(&mut chart, *at, y, s)?;
        let right = *at < x.0 + 0.7 * (x.1 - x.0);
        let dx = 0.01 * (x.1 - x.0);
        let (tx, pos) = if right {
            (at + dx, HPos::Left)
        } else {
            (at - dx, HPos::Right)
        };
        let style = font(fs * 0.8, s)
            .color(&grey)
            .pos(Pos::new(pos, VPos::Bottom));
        let ty = y.0 + (0.02 + 0.07 * k as f64) * (y.1 - y.0);
        chart
            .draw_series(std::iter::once(Text::new(
                label.get(marks).to_string(),
                (tx, ty),
                style,
            )))
            .map_err(de)?;
    }
    let w = 1.2;
    for line in &p.lines {
        let color = line.color;
        let ser = &line.series;
        if let Some(se) = &ser.se {
            let upper = ser.points.iter().zip(se).map(|(q, e)| (q.0, q.1 + e));
            let lower = ser.points.iter().zip(se).rev().map(|(q, e)| (q.0, q.1 - e));
            let band: Vec<_> = upper.chain(lower).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    color.mix(0.25).filled(),
                )))
                .map_err(de)?;
        }
        let drawn = if line.dashed {
            chart
                .draw_series(DashedLineSeries::new(
                    ser.points.iter().copied(),
                    (4.0 * s) as i32,
                    (3.0 * s) as i32,
                    stroke(color, w, s),
                ))
                .map_err(de)?
        } else {
            chart
                .draw_series(LineSeries::new(
                    ser.points.iter().copied(),
                    stroke(color, w, s),
                ))
                .map_err(de)?
        };
        if let Some(label) = &line.legend {
            let (len, half) = ((14.0 * s) as i32, (1.5 * s) as i32);
            drawn.label(label.clone()).legend(move |(x, y)| {
                Rectangle::new([(x, y - half), (x + len, y + half)], color.filled())
            });
        }
    }
    // Legend-only entries for the line styles.
    let black = stroke(BLACK, w, s);
    let dash = (3.0 * s) as i32;
    for (name, dashed) in &p.styles {
        let entry = chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(de)?
            .label(name.get(marks));
        if *dashed {
            entry.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (dash, 0)], black)
                    + PathElement::new(vec![(2 * dash, 0), (3 * dash, 0)], black)
                    + PathElement::new(vec![(4 * dash, 0), (5 * dash, 0)], black)
            });
        } else {
            entry.legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + (14.0 * s) as i32, y)], black)
            });
        }
    }
    if p.lines.iter().all(|l| l.legend.is_none()) && p.styles.is_empty() {
        return Ok(());
    }
    let position = match p.legend_at {
        Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        Corner::UpperRight => SeriesLabelPosition::UpperRight,
    };
    draw_legend(&mut chart, position, s)
}

/// A chart of every figure: x and y in `f64`.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The legend box of every chart, at `position` (lengths in SVG px times `s`).
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
    s: f64,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(position)
        .margin((4.0 * s) as i32)
        .legend_area_size((18.0 * s) as i32)
        .label_font(font(super::FONT_SIZE * 0.85, s))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .draw()
        .map_err(de)
}

/// A grey dashed vertical marker at `x` from `y.0` to `y.1` (a principal direction, a
/// theory's mark).
pub(crate) fn draw_marker<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x: f64,
    y: (f64, f64),
    s: f64,
) -> DrawResult {
    chart
        .draw_series(DashedLineSeries::new(
            [(x, y.0), (x, y.1)],
            (2.0 * s) as i32,
            (2.0 * s) as i32,
            stroke(MARKER_GREY, 0.8, s),
        ))
        .map_err(de)?;
    Ok(())
}

/// The colour of markers and their labels.
pub(crate) const MARKER_GREY: RGBColor = RGBColor(120, 120, 120);

/// Axis labels with 3 significant digits at most, exponent form outside [1e-3, 1e4); below
/// 1e-12 a tick is 0 (the round-off of a tick at zero, `-2.8e-17`).
pub(crate) fn short(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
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
        assert_eq!(super::short(-2.8e-17), "0");
    }
}
