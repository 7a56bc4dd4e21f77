//! Filaments: straight or undulated chains, their geometry along the arc length, and the plain
//! filament list used for import and export.

use crate::error::{finite, positive, NetworkError};
use serde::{Deserialize, Serialize};

/// Wraps `x` into `[0, l)`.
#[inline]
pub(crate) fn wrap(x: f64, l: f64) -> f64 {
    let w = x.rem_euclid(l);
    // rem_euclid can round up to exactly l for tiny negative x.
    if w >= l {
        0.0
    } else {
        w
    }
}

/// Wraps a point into the box.
#[inline]
pub(crate) fn wrap2(p: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [wrap(p[0], b[0]), wrap(p[1], b[1])]
}

/// A filament of the network.
///
/// Its geometry is the polyline `points` in *unwrapped* coordinates (the filament is one
/// continuous curve; it wraps across the periodic edges only when positions are reduced into the
/// box). `arcs[i]` is the arc length of `points[i]`; `arcs[0] = 0`, `arcs.last() = length`.
/// A straight filament has two points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Filament {
    /// Position at arc length `L/2`, inside the box.
    pub center: [f64; 2],
    /// Angle of the end-to-end chord from e1, radians in `[0, π)` for generated filaments (any
    /// finite value for imported ones).
    pub theta: f64,
    /// Contour length `L` (> 0).
    pub length: f64,
    /// Polyline vertices, unwrapped, from arc 0 to arc `length`.
    pub points: Vec<[f64; 2]>,
    /// Arc length of each vertex.
    pub arcs: Vec<f64>,
}

impl Filament {
    /// A straight filament of length `length` centred at `center` (already in the box) at angle
    /// `theta`.
    pub fn straight(center: [f64; 2], theta: f64, length: f64) -> Self {
        let (s, c) = theta.sin_cos();
        let h = 0.5 * length;
        Filament {
            center,
            theta,
            length,
            points: vec![
                [center[0] - h * c, center[1] - h * s],
                [center[0] + h * c, center[1] + h * s],
            ],
            arcs: vec![0.0, length],
        }
    }

    /// A chain from its piece angles (relative, any origin): rotated so that the end-to-end
    /// chord has angle `theta` and translated so that arc length `L/2` sits at `center`.
    pub(crate) fn chain(center: [f64; 2], theta: f64, length: f64, angles: &[f64]) -> Self {
        let n = angles.len();
        let ds = length / n as f64;
        let mut pts = Vec::with_capacity(n + 1);
        let mut p = [0.0f64, 0.0];
        pts.push(p);
        for &a in angles {
            p = [p[0] + ds * a.cos(), p[1] + ds * a.sin()];
            pts.push(p);
        }
        let chord = p[1].atan2(p[0]);
        let rot = theta - chord;
        let (sr, cr) = rot.sin_cos();
        for q in pts.iter_mut() {
            *q = [cr * q[0] - sr * q[1], sr * q[0] + cr * q[1]];
        }
        let arcs: Vec<f64> = (0..=n).map(|i| i as f64 * ds).collect();
        let mut f = Filament {
            center,
            theta,
            length,
            points: pts,
            arcs,
        };
        let m = f.point_at(0.5 * length);
        for q in f.points.iter_mut() {
            *q = [q[0] - m[0] + center[0], q[1] - m[1] + center[1]];
        }
        // Pin the last arc exactly.
        if let Some(last) = f.arcs.last_mut() {
            *last = length;
        }
        f
    }

    /// Number of straight pieces.
    pub fn n_pieces(&self) -> usize {
        self.points.len() - 1
    }

    /// Index of the piece containing arc length `s` (clamped to the filament).
    pub fn piece_at(&self, s: f64) -> usize {
        let n = self.n_pieces();
        // partition_point: first i with arcs[i] > s.
        let i = self.arcs.partition_point(|&a| a <= s);
        i.saturating_sub(1).min(n - 1)
    }

    /// Unwrapped position at arc length `s` (clamped to `[0, L]`).
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        let i = self.piece_at(s);
        let (a0, a1) = (self.arcs[i], self.arcs[i + 1]);
        let t = if a1 > a0 {
            ((s - a0) / (a1 - a0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (p, q) = (self.points[i], self.points[i + 1]);
        [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
    }

    /// Unit tangent at arc length `s`.
    pub fn tangent_at(&self, s: f64) -> [f64; 2] {
        let i = self.piece_at(s);
        let (p, q) = (self.points[i], self.points[i + 1]);
        let d = [q[0] - p[0], q[1] - p[1]];
        let n = d[0].hypot(d[1]);
        [d[0] / n, d[1] / n]
    }

    /// `true` if the filament is a single straight piece.
    pub fn is_straight(&self) -> bool {
        self.points.len() == 2
    }
}

/// One filament as given by a host code or a filament list: centre `(x, y)` (position at arc
/// length `L/2`), angle `theta` of the end-to-end chord from e1 in radians, and length.
///
/// If `points` is given (an undulated filament, unwrapped polyline from one end to the other) it
/// defines the shape; its contour length must equal `length` to 1e-9 relative, and `x`, `y`,
/// `theta` are then informative only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilamentSpec {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Angle from e1, radians.
    pub theta: f64,
    /// Contour length (> 0).
    pub length: f64,
    /// Optional polyline of an undulated filament (unwrapped coordinates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
}

impl FilamentSpec {
    /// A straight filament.
    pub fn new(x: f64, y: f64, theta: f64, length: f64) -> Self {
        FilamentSpec {
            x,
            y,
            theta,
            length,
            points: None,
        }
    }

    /// Validates the spec (field names `filaments[i].…`) and builds the filament in `box_size`.
    pub(crate) fn build(&self, i: usize, box_size: [f64; 2]) -> Result<Filament, NetworkError> {
        let name = |f: &str| format!("filaments[{i}].{f}");
        finite(name("x"), self.x)?;
        finite(name("y"), self.y)?;
        finite(name("theta"), self.theta)?;
        positive(name("length"), self.length)?;
        let center = wrap2([self.x, self.y], box_size);
        match &self.points {
            None => Ok(Filament::straight(center, self.theta, self.length)),
            Some(pts) => {
                if pts.len() < 2 {
                    return Err(NetworkError::InvalidCount {
                        field: name("points"),
                        value: pts.len() as u64,
                        allowed: ">= 2 points",
                    });
                }
                let mut arcs = Vec::with_capacity(pts.len());
                arcs.push(0.0);
                let mut s = 0.0;
                for (k, w) in pts.windows(2).enumerate() {
                    for c in 0..2 {
                        finite(format!("filaments[{i}].points[{}][{c}]", k + 1), w[1][c])?;
                        finite(format!("filaments[{i}].points[{k}][{c}]"), w[0][c])?;
                    }
                    let d = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                    positive(
                        format!("filaments[{i}].points[{k}..{}] piece length", k + 1),
                        d,
                    )?;
                    s += d;
                    arcs.push(s);
                }
                if ((s - self.length) / self.length).abs() > 1e-9 {
                    return Err(NetworkError::value(
                        name("length"),
                        self.length,
                        "equal to the contour length of `points` (to 1e-9 relative)",
                    ));
                }
                // Rescale arcs so the last one is exactly `length`.
                let k = self.length / s;
                for a in arcs.iter_mut() {
                    *a *= k;
                }
                *arcs.last_mut().expect("non-empty") = self.length;
                // Translate so that the point at L/2 lies at the wrapped centre image.
                let mut f = Filament {
                    center,
                    theta: self.theta,
                    length: self.length,
                    points: pts.clone(),
                    arcs,
                };
                let m = f.point_at(0.5 * self.length);
                let c = wrap2(m, box_size);
                let d = [c[0] - m[0], c[1] - m[1]];
                for q in f.points.iter_mut() {
                    *q = [q[0] + d[0], q[1] + d[1]];
                }
                f.center = c;
                Ok(f)
            }
        }
    }

    /// The spec of an existing filament (points included only for undulated ones).
    pub fn from_filament(f: &Filament) -> Self {
        FilamentSpec {
            x: f.center[0],
            y: f.center[1],
            theta: f.theta,
            length: f.length,
            points: if f.is_straight() {
                None
            } else {
                Some(f.points.clone())
            },
        }
    }
}

/// The plain filament list `{"box": [lx, ly], "filaments": [{"x", "y", "theta", "length"}, …]}`
/// with which networks from other codes are imported and exported.
/// Unknown keys (a misspelt `"lenght"`, a top-level `"bogus"`) are errors, at both levels, as
/// in scene files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilamentList {
    /// Box `[lx, ly]`.
    #[serde(rename = "box")]
    pub box_size: [f64; 2],
    /// The filaments.
    pub filaments: Vec<FilamentSpec>,
}

impl FilamentList {
    /// Parses a filament list from JSON text.
    pub fn from_json(text: &str) -> Result<Self, NetworkError> {
        serde_json::from_str(text).map_err(|e| NetworkError::Json {
            message: e.to_string(),
        })
    }

    /// The list as pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a filament list always serialises")
    }
}
