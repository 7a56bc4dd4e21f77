//! Ensemble statistics over random realisations: mean and standard error of curves on a common
//! strain grid, and of distributions (histograms), for error bars.
//!
//! The standard error at a point is `s / √n` with `s` the sample standard deviation (divisor
//! `n − 1`) of the `n` realisations that cover the point; it is `None` for `n < 2`. A curve is
//! sampled on the grid by linear interpolation between its own points and covers only the grid
//! points inside its `[x_first, x_last]` (a realisation whose run stopped early does not
//! contribute beyond its last point: the count `n` per grid point says how many did).

use crate::error::{all_finite, PostError};
use serde::{Deserialize, Serialize};

/// Mean and standard error at one point (a grid strain or a histogram bin).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointStat {
    /// The abscissa (grid strain, or bin index for histograms).
    pub x: f64,
    /// Number of realisations that contribute.
    pub n: usize,
    /// Their mean, `None` if `n = 0`.
    pub mean: Option<f64>,
    /// Standard error of the mean `s/√n`, `None` if `n < 2`.
    pub std_error: Option<f64>,
}

fn stat(x: f64, values: &[f64]) -> PointStat {
    let n = values.len();
    let mean = (n > 0).then(|| values.iter().sum::<f64>() / n as f64);
    let std_error = match (n, mean) {
        (2.., Some(m)) => {
            let var = values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n as f64 - 1.0);
            Some((var / n as f64).sqrt())
        }
        _ => None,
    };
    PointStat {
        x,
        n,
        mean,
        std_error,
    }
}

/// A curve of one realisation: strictly increasing `x` with values `y`.
#[derive(Clone, Copy, Debug)]
pub struct Curve<'a> {
    /// Abscissae (e.g. the applied shear strain Γ), strictly increasing.
    pub x: &'a [f64],
    /// Values (e.g. τ̄).
    pub y: &'a [f64],
}

impl Curve<'_> {
    fn validate(&self) -> Result<(), PostError> {
        if self.x.len() != self.y.len() {
            return Err(PostError::LengthMismatch {
                field: "curve y",
                expected: self.x.len(),
                actual: self.y.len(),
            });
        }
        if self.x.is_empty() {
            return Err(PostError::Empty { what: "a curve" });
        }
        all_finite("curve x", self.x)?;
        all_finite("curve y", self.y)?;
        increasing("curve x", self.x)
    }

    /// Linear interpolation at `x`, `None` outside `[x_first, x_last]`.
    pub fn sample(&self, x: f64) -> Option<f64> {
        let (xs, ys) = (self.x, self.y);
        let last = *xs.last()?;
        if x < xs[0] || x > last {
            return None;
        }
        let k = xs.partition_point(|&v| v <= x);
        if k == 0 {
            return Some(ys[0]);
        }
        if k == xs.len() {
            return Some(ys[xs.len() - 1]);
        }
        let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
        Some(y0 + (y1 - y0) * (x - x0) / (x1 - x0))
    }
}

fn increasing(field: &'static str, x: &[f64]) -> Result<(), PostError> {
    for i in 1..x.len() {
        if x[i].partial_cmp(&x[i - 1]) != Some(std::cmp::Ordering::Greater) {
            return Err(PostError::NotIncreasing {
                field,
                index: i,
                value: x[i],
            });
        }
    }
    Ok(())
}

/// Mean and standard error of `curves` at each point of `grid` (module docs).
///
/// Errors if there are no curves, the grid is empty or not strictly increasing, or a curve is
/// invalid.
pub fn ensemble_curve(curves: &[Curve<'_>], grid: &[f64]) -> Result<Vec<PointStat>, PostError> {
    if curves.is_empty() {
        return Err(PostError::Empty {
            what: "the set of curves",
        });
    }
    if grid.is_empty() {
        return Err(PostError::Empty { what: "the grid" });
    }
    all_finite("grid", grid)?;
    increasing("grid", grid)?;
    for c in curves {
        c.validate()?;
    }
    let mut buf = Vec::with_capacity(curves.len());
    Ok(grid
        .iter()
        .map(|&x| {
            buf.clear();
            buf.extend(curves.iter().filter_map(|c| c.sample(x)));
            stat(x, &buf)
        })
        .collect())
}

/// `n` equally spaced grid points from `start` to `end` inclusive (`n ≥ 2`, `end > start`).
pub fn linear_grid(start: f64, end: f64, n: usize) -> Result<Vec<f64>, PostError> {
    crate::error::finite("start", start)?;
    crate::error::finite("end", end)?;
    if end <= start {
        return Err(PostError::InvalidValue {
            field: "end",
            value: end,
            allowed: "it must exceed start",
        });
    }
    if n < 2 {
        return Err(PostError::InvalidCount {
            field: "n",
            value: n,
            allowed: "a grid needs at least 2 points",
        });
    }
    let h = (end - start) / (n - 1) as f64;
    Ok((0..n)
        .map(|i| {
            if i + 1 == n {
                end
            } else {
                start + i as f64 * h
            }
        })
        .collect())
}

/// Mean and standard error of each bin over realisations of a distribution (DODF, SOF, …); all
/// histograms must have the same number of bins. `x` of each result is the bin index.
pub fn ensemble_histogram(histograms: &[&[f64]]) -> Result<Vec<PointStat>, PostError> {
    let first = histograms.first().ok_or(PostError::Empty {
        what: "the set of histograms",
    })?;
    for h in histograms {
        if h.len() != first.len() {
            return Err(PostError::LengthMismatch {
                field: "histogram",
                expected: first.len(),
                actual: h.len(),
            });
        }
        all_finite("histogram", h)?;
    }
    let mut buf = Vec::with_capacity(histograms.len());
    Ok((0..first.len())
        .map(|k| {
            buf.clear();
            buf.extend(histograms.iter().map(|h| h[k]));
            stat(k as f64, &buf)
        })
        .collect())
}
