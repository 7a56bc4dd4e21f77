//! VTK snapshots of the deformed network: `snapshot_<step>.vtp`, VTK XML PolyData (ASCII), for
//! ParaView or any VTK reader.
//!
//! # What a file holds
//! * **Points**: the deformed node positions `X + u` (network length units, `L` for a generated
//!   network; `z = 0`), mesh node `i` at point `i`. In [`PeriodicImages::Unwrap`] mode every
//!   element that crosses the periodic box (a nonzero `shift`) adds one point after the nodes, the
//!   image of its node `b`; in [`PeriodicImages::Cut`] mode every cut adds two points on the
//!   element's chord.
//! * **Lines** (one per element, in mesh element order; in cut mode a crossing element is several
//!   lines, one per periodic cell it passes through, the pieces after the nodes' lines).
//! * **Point data**: `displacement` (`u`, 3 components with `z = 0`; on an image point node
//!   `b`'s, on a cut point the linear interpolation along the element), `crosslink` (1 on a
//!   crosslink node and its images, 0 elsewhere), `node` (the mesh node index, −1 on a cut point).
//! * **Cell data**: `element` (mesh element index), `filament` (filament id), `axial_force`
//!   (`N/EA`, tension positive), `moment_a`, `moment_b` (end moments `M/(EA·L)`, counter-clockwise
//!   positive, exerted on the element by its nodes: the conventions of
//!   [`ElementForces`](crate::ElementForces)), `energy_stretch`, `energy_bend` (the element's
//!   energies in units of `EA·L`; their sums over the elements are the curve's `energy_stretch`,
//!   `energy_bend`), `max_end_rotation` (`max(|φ_a|, |φ_b|)`, radians, the end rotations from the
//!   current chord) and `buckled` (see below). A cut element's pieces repeat its values.
//! * **Field data**: `gamma` (Γ = U12/ly0), `step` (overall step, 0 the reference) and
//!   `macro_dofs` (`[U1, U2, U12]`).
//!
//! # The buckled flag
//! An element is flagged `buckled = 1` when it is in compression (`N < 0`) *and* bent:
//! `max(|φ_a|, |φ_b|) > ` [`VtkOptions::buckle_angle`] (default
//! [`DEFAULT_BUCKLE_ANGLE`] = 0.05 rad). A straight compressed element (below the Euler load of
//! its segment, thesis §3.2) has `φ ≈ 0`. `φ` is measured from the element's own chord, so it
//! measures the curvature inside the element: a segment of length `l_s` in its first Euler mode
//! `w = a sin(π s/l_s)`, meshed into `n` elements, has `φ ≈ κh/2 = π² a/(2 n l_s)` at its middle
//! (curvature `κ = π² a/l_s²`, element length `h = l_s/n`), so with `n = 4` the default marks an
//! amplitude `a ≈ 4%` of the segment. The flag is per element, not per segment: the elements
//! near a buckled segment's inflection points may stay unflagged. Bending under tension is not
//! flagged.
//!
//! # Periodic images
//! In the periodic RVE (and in e1 for the unit cell) an element's node `b` may be a periodic image
//! (`shift ≠ 0`, see [`mikado_network::Mesh`]). [`PeriodicImages::Unwrap`] draws the element from
//! `a` to `b`'s image, `x_b + shift[0]·(lx0 + U1, 0) + shift[1]·(U12, ly0 + U2)`, so each line is
//! the element's current chord. [`PeriodicImages::Cut`] splits the chord where the *reference*
//! chord crosses the reference box edges (`x = k·lx0`, `y = k·ly0`), at the same fractions of
//! the current chord, and draws each piece translated back by its cell's image shift, so that
//! every line lies in (the deformed image of) the box.

use crate::post::OutputError;
use crate::simulation::{Results, Simulation, StateError};
use crate::ElementId;
use mikado_network::mesh::NodeKind;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Default [`VtkOptions::buckle_angle`], radians.
pub const DEFAULT_BUCKLE_ANGLE: f64 = 0.05;

/// How elements that cross the periodic box are drawn (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PeriodicImages {
    /// From node `a` to node `b`'s periodic image (one line per element).
    #[default]
    Unwrap,
    /// Cut at the box edges, one line per periodic cell the element passes.
    Cut,
}

impl std::str::FromStr for PeriodicImages {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "unwrap" => Ok(PeriodicImages::Unwrap),
            "cut" => Ok(PeriodicImages::Cut),
            _ => Err(format!(
                "unknown periodic-image mode `{s}` (allowed: unwrap, cut)"
            )),
        }
    }
}

/// Options of a VTK snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VtkOptions {
    /// How periodic images are drawn.
    pub periodic: PeriodicImages,
    /// End rotation from the chord (radians, > 0) above which a compressed element counts as
    /// buckled (module docs).
    pub buckle_angle: f64,
}

impl Default for VtkOptions {
    fn default() -> Self {
        VtkOptions {
            periodic: PeriodicImages::Unwrap,
            buckle_angle: DEFAULT_BUCKLE_ANGLE,
        }
    }
}

/// Error of a VTK snapshot.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VtkError {
    /// The state vector does not fit the simulation.
    #[error("VTK snapshot state: {0}")]
    State(#[from] StateError),
    /// A state reader of the RVE problem refused the state.
    #[error("VTK snapshot: {0}")]
    Rve(#[from] mikado_rve::RveError),
    /// The buckle angle is not a positive finite number.
    #[error("VTK buckle_angle = {0}: must be a finite angle > 0 (radians)")]
    BuckleAngle(f64),
    /// A record index is not in the results, or a file could not be written.
    #[error("VTK snapshot: {0}")]
    Output(#[from] crate::post::OutputError),
    /// A file is not VTK PolyData as [`PolyData::to_xml`] writes it.
    #[error("not a VTK PolyData file as mikado writes it: {0}")]
    Parse(String),
}

/// A named data array: `components` values per tuple, flattened.
#[derive(Clone, Debug, PartialEq)]
pub struct DataArray {
    /// The array's name.
    pub name: String,
    /// Values per tuple (1 for a scalar, 3 for a vector).
    pub components: usize,
    /// Whether the values are integers (written as `Int64`, else `Float64`).
    pub integer: bool,
    /// The values, tuple by tuple.
    pub values: Vec<f64>,
}

impl DataArray {
    fn float(name: &str, components: usize, values: Vec<f64>) -> Self {
        DataArray {
            name: name.to_string(),
            components,
            integer: false,
            values,
        }
    }
    fn int(name: &str, values: Vec<f64>) -> Self {
        DataArray {
            name: name.to_string(),
            components: 1,
            integer: true,
            values,
        }
    }
}

/// VTK PolyData made of points and two-point lines, with point, cell and field data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolyData {
    /// Point coordinates `[x, y, z]`.
    pub points: Vec<[f64; 3]>,
    /// Lines as point-index pairs.
    pub lines: Vec<[usize; 2]>,
    /// One tuple per point each.
    pub point_data: Vec<DataArray>,
    /// One tuple per line each.
    pub cell_data: Vec<DataArray>,
    /// Free-size arrays describing the whole data set.
    pub field_data: Vec<DataArray>,
}

fn write_array(s: &mut String, a: &DataArray, indent: &str, tuples: bool) {
    let ty = if a.integer { "Int64" } else { "Float64" };
    let _ = write!(
        s,
        "{indent}<DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{}\"",
        a.name, a.components
    );
    if tuples {
        let _ = write!(
            s,
            " NumberOfTuples=\"{}\"",
            a.values.len() / a.components.max(1)
        );
    }
    s.push_str(" format=\"ascii\">\n");
    write_values(s, &a.values, a.integer, indent);
    let _ = writeln!(s, "{indent}</DataArray>");
}

fn write_values(s: &mut String, values: &[f64], integer: bool, indent: &str) {
    for chunk in values.chunks(6) {
        s.push_str(indent);
        s.push_str("  ");
        for (i, v) in chunk.iter().enumerate() {
            if i > 0 {
                s.push(' ');
            }
            if integer {
                let _ = write!(s, "{}", *v as i64);
            } else {
                // Rust's shortest round-trip digits: parsing gives the same f64 back.
                let _ = write!(s, "{v:e}");
            }
        }
        s.push('\n');
    }
}

impl PolyData {
    /// The VTK XML PolyData text (version 1.0, ASCII arrays, 64-bit offsets).
    pub fn to_xml(&self) -> String {
        let mut s = String::new();
        s.push_str("<?xml version=\"1.0\"?>\n");
        s.push_str(
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
             header_type=\"UInt64\">\n  <PolyData>\n",
        );
        if !self.field_data.is_empty() {
            s.push_str("    <FieldData>\n");
            for a in &self.field_data {
                write_array(&mut s, a, "      ", true);
            }
            s.push_str("    </FieldData>\n");
        }
        let _ = writeln!(
            s,
            "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
            self.points.len(),
            self.lines.len()
        );
        for (tag, arrays) in [
            ("PointData", &self.point_data),
            ("CellData", &self.cell_data),
        ] {
            let _ = writeln!(s, "      <{tag}>");
            for a in arrays {
                write_array(&mut s, a, "        ", false);
            }
            let _ = writeln!(s, "      </{tag}>");
        }
        s.push_str("      <Points>\n");
        let coords: Vec<f64> = self.points.iter().flatten().copied().collect();
        write_array(
            &mut s,
            &DataArray::float("Points", 3, coords),
            "        ",
            false,
        );
        s.push_str("      </Points>\n      <Lines>\n");
        let conn: Vec<f64> = self.lines.iter().flatten().map(|&i| i as f64).collect();
        let offsets: Vec<f64> = (1..=self.lines.len()).map(|k| (2 * k) as f64).collect();
        write_array(
            &mut s,
            &DataArray::int("connectivity", conn),
            "        ",
            false,
        );
        write_array(
            &mut s,
            &DataArray::int("offsets", offsets),
            "        ",
            false,
        );
        s.push_str("      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
        s
    }

    /// Reads back the text [`to_xml`](Self::to_xml) writes: a minimal reader of ASCII VTK
    /// PolyData with two-point lines (no binary or appended arrays), for tests and tools.
    /// Errors name what is missing or inconsistent.
    pub fn from_xml(text: &str) -> Result<PolyData, VtkError> {
        let err = |m: String| VtkError::Parse(m);
        if !text.contains("<VTKFile type=\"PolyData\"") {
            return Err(err("no <VTKFile type=\"PolyData\"> element".into()));
        }
        let n_points = piece_attr(text, "NumberOfPoints")?;
        let n_lines = piece_attr(text, "NumberOfLines")?;
        let mut out = PolyData::default();
        let mut conn = None;
        let mut offsets = None;
        let mut rest = text;
        let mut section = "";
        while let Some(lt) = rest.find('<') {
            let gt = rest[lt..]
                .find('>')
                .ok_or_else(|| err("unterminated tag".into()))?
                + lt;
            let tag = &rest[lt + 1..gt];
            rest = &rest[gt + 1..];
            let name = tag.split_whitespace().next().unwrap_or("");
            match name {
                "FieldData" | "PointData" | "CellData" | "Points" | "Lines" => section = name,
                n if n.starts_with('/') && n != "/DataArray" => section = "",
                "DataArray" => {
                    let end = rest
                        .find("</DataArray>")
                        .ok_or_else(|| err("DataArray without </DataArray>".into()))?;
                    let body = &rest[..end];
                    rest = &rest[end..];
                    let values = body
                        .split_whitespace()
                        .map(|v| v.parse::<f64>())
                        .collect::<Result<Vec<f64>, _>>()
                        .map_err(|e| err(format!("bad number in a DataArray: {e}")))?;
                    let array = DataArray {
                        name: attr(tag, "Name").unwrap_or_default().to_string(),
                        components: attr(tag, "NumberOfComponents")
                            .map_or(Ok(1), str::parse)
                            .map_err(|e| err(format!("NumberOfComponents: {e}")))?,
                        integer: attr(tag, "type").is_some_and(|t| t.contains("Int")),
                        values,
                    };
                    match (section, array.name.as_str()) {
                        ("Points", _) => {
                            if array.components != 3 || array.values.len() != 3 * n_points {
                                return Err(err(format!(
                                    "Points: {} values of {} components for {n_points} points",
                                    array.values.len(),
                                    array.components
                                )));
                            }
                            out.points =
                                array.values.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
                        }
                        ("Lines", "connectivity") => conn = Some(array.values),
                        ("Lines", "offsets") => offsets = Some(array.values),
                        ("FieldData", _) => out.field_data.push(array),
                        ("PointData", _) => out.point_data.push(array),
                        ("CellData", _) => out.cell_data.push(array),
                        (s, n) => return Err(err(format!("DataArray `{n}` in section `{s}`"))),
                    }
                }
                _ => {}
            }
        }
        let conn = conn.ok_or_else(|| err("no Lines connectivity".into()))?;
        let offsets = offsets.ok_or_else(|| err("no Lines offsets".into()))?;
        let want: Vec<f64> = (1..=n_lines).map(|k| (2 * k) as f64).collect();
        if offsets != want || conn.len() != 2 * n_lines {
            return Err(err(format!(
                "Lines: expected {n_lines} two-point lines (offsets 2, 4, …)"
            )));
        }
        for &c in &conn {
            if c < 0.0 || c >= n_points as f64 || c.fract() != 0.0 {
                return Err(err(format!("Lines: point index {c} not in 0..{n_points}")));
            }
        }
        out.lines = conn
            .chunks(2)
            .map(|c| [c[0] as usize, c[1] as usize])
            .collect();
        for (what, arrays, n) in [
            ("PointData", &out.point_data, n_points),
            ("CellData", &out.cell_data, n_lines),
        ] {
            for a in arrays {
                if a.values.len() != a.components * n {
                    return Err(err(format!(
                        "{what} `{}`: {} values for {n} tuples of {}",
                        a.name,
                        a.values.len(),
                        a.components
                    )));
                }
            }
        }
        Ok(out)
    }

    /// The point-data array `name`.
    pub fn point_array(&self, name: &str) -> Option<&DataArray> {
        self.point_data.iter().find(|a| a.name == name)
    }

    /// The cell-data array `name`.
    pub fn cell_array(&self, name: &str) -> Option<&DataArray> {
        self.cell_data.iter().find(|a| a.name == name)
    }

    /// The field-data array `name`.
    pub fn field_array(&self, name: &str) -> Option<&DataArray> {
        self.field_data.iter().find(|a| a.name == name)
    }
}

fn attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!(" {key}=\"");
    let start = tag.find(&pat)? + pat.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

fn piece_attr(text: &str, key: &str) -> Result<usize, VtkError> {
    let piece = text
        .find("<Piece ")
        .ok_or_else(|| VtkError::Parse("no <Piece>".into()))?;
    let end = text[piece..]
        .find('>')
        .ok_or_else(|| VtkError::Parse("unterminated <Piece>".into()))?;
    attr(&text[piece..piece + end], key)
        .ok_or_else(|| VtkError::Parse(format!("<Piece> without {key}")))?
        .parse()
        .map_err(|e| VtkError::Parse(format!("<Piece> {key}: {e}")))
}

/// Per-element values of the cell data, in mesh element order.
struct ElementValues {
    axial: f64,
    moment_a: f64,
    moment_b: f64,
    stretch: f64,
    bend: f64,
    phi: f64,
}

/// The PolyData of state `x` of `sim` (`x` a [`StepRecord`](crate::StepRecord)'s `state.x`,
/// [`Simulation::unknowns`], or `problem().zero_state()` for the reference) at overall step
/// `step` (module docs for the contents). Errors: `x` of the wrong length or not finite, a
/// buckle angle that is not finite and > 0.
pub fn polydata(
    sim: &Simulation,
    x: &[f64],
    step: usize,
    options: &VtkOptions,
) -> Result<PolyData, VtkError> {
    if !(options.buckle_angle.is_finite() && options.buckle_angle > 0.0) {
        return Err(VtkError::BuckleAngle(options.buckle_angle));
    }
    // Checks the length and finiteness of x, and reads its displacements and macro DOFs.
    let state = sim.deformed_state_at(x)?;
    let p = sim.problem();
    let mesh = sim.mesh();
    let ea = sim.config().material.ea;
    let l = sim.filament_length();
    let [u1, u2, u12] = state.macro_q;
    let [lx0, ly0] = mesh.box_size;
    let node_u = |i: usize| state.node_displacements[i];
    // X + u, as `NetworkProblem::node_position`.
    let node_x = |i: usize| {
        let (p, u) = (mesh.nodes[i].position, node_u(i));
        [p[0] + u[0], p[1] + u[1]]
    };
    let image = |s: [i32; 2]| {
        let (a, b) = (f64::from(s[0]), f64::from(s[1]));
        [a * (lx0 + u1) + b * u12, b * (ly0 + u2)]
    };
    let values: Vec<ElementValues> = (0..mesh.elements.len())
        .map(|e| {
            let id = ElementId::new(e);
            let b = p.element_local(x, id)?;
            let en = p.element_energy(x, id)?;
            Ok(ElementValues {
                axial: b.axial_force / ea,
                moment_a: b.moment_a / (ea * l),
                moment_b: b.moment_b / (ea * l),
                stretch: en.stretch / (ea * l),
                bend: en.bend / (ea * l),
                phi: b.phi_a.abs().max(b.phi_b.abs()),
            })
        })
        .collect::<Result<_, VtkError>>()?;

    let n = mesh.nodes.len();
    let mut points: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let q = node_x(i);
            [q[0], q[1], 0.0]
        })
        .collect();
    let mut disp: Vec<[f64; 2]> = (0..n).map(node_u).collect();
    let mut crosslink: Vec<f64> = mesh
        .nodes
        .iter()
        .map(|nd| f64::from(u8::from(matches!(nd.kind, NodeKind::Crosslink(_)))))
        .collect();
    let mut node_ids: Vec<f64> = (0..n).map(|i| i as f64).collect();
    // (line, element) pairs.
    let mut lines: Vec<([usize; 2], usize)> = Vec::with_capacity(mesh.elements.len());
    let mut extra: Vec<([usize; 2], usize)> = Vec::new();
    for (e, el) in mesh.elements.iter().enumerate() {
        let (a, b) = (el.nodes[0].index(), el.nodes[1].index());
        if el.shift == [0, 0] {
            lines.push(([a, b], e));
            continue;
        }
        match options.periodic {
            PeriodicImages::Unwrap => {
                let (xb, sh) = (node_x(b), image(el.shift));
                points.push([xb[0] + sh[0], xb[1] + sh[1], 0.0]);
                disp.push(disp[b]);
                crosslink.push(crosslink[b]);
                node_ids.push(b as f64);
                lines.push(([a, points.len() - 1], e));
            }
            PeriodicImages::Cut => {
                // Fractions where the reference chord crosses x = k lx0 or y = k ly0.
                let xa0 = mesh.nodes[a].position;
                let d0 = [el.length * el.angle.cos(), el.length * el.angle.sin()];
                let mut ts = vec![0.0, 1.0];
                for (axis, period) in [(0, lx0), (1, ly0)] {
                    if el.shift[axis] == 0 {
                        continue;
                    }
                    let (lo, hi) = if d0[axis] > 0.0 {
                        (xa0[axis], xa0[axis] + d0[axis])
                    } else {
                        (xa0[axis] + d0[axis], xa0[axis])
                    };
                    let mut k = (lo / period).floor() + 1.0;
                    while k * period < hi {
                        let t = (k * period - xa0[axis]) / d0[axis];
                        if t > 0.0 && t < 1.0 {
                            ts.push(t);
                        }
                        k += 1.0;
                    }
                }
                ts.sort_by(f64::total_cmp);
                ts.dedup();
                let xa = node_x(a);
                let ch = p.element_chord(x, ElementId::new(e))?;
                let (ua, ub) = (disp[a], disp[b]);
                // Pieces [t_k, t_k+1]; each is drawn in the cell of its reference midpoint.
                let mut first = true;
                for w in ts.windows(2) {
                    let (t0, t1) = (w[0], w[1]);
                    let tm = 0.5 * (t0 + t1);
                    // An axis the element does not cross stays in cell 0 (the unit cell's
                    // plates lie on y = 0 and y = ly0).
                    let cell_of = |axis: usize, period: f64| {
                        if el.shift[axis] == 0 {
                            0
                        } else {
                            ((xa0[axis] + tm * d0[axis]) / period).floor() as i32
                        }
                    };
                    let cell = [cell_of(0, lx0), cell_of(1, ly0)];
                    let sh = image(cell);
                    let mut end = |t: f64, pts: &mut Vec<[f64; 3]>| -> usize {
                        if t == 0.0 {
                            return a;
                        }
                        if t == 1.0 && el.shift == [cell[0], cell[1]] {
                            return b;
                        }
                        pts.push([xa[0] + t * ch[0] - sh[0], xa[1] + t * ch[1] - sh[1], 0.0]);
                        disp.push([ua[0] + t * (ub[0] - ua[0]), ua[1] + t * (ub[1] - ua[1])]);
                        crosslink.push(0.0);
                        node_ids.push(-1.0);
                        pts.len() - 1
                    };
                    let pa = end(t0, &mut points);
                    let pb = end(t1, &mut points);
                    if first {
                        lines.push(([pa, pb], e));
                        first = false;
                    } else {
                        extra.push(([pa, pb], e));
                    }
                }
            }
        }
    }
    lines.extend(extra);
    let cell = |f: &dyn Fn(&ElementValues) -> f64| -> Vec<f64> {
        lines.iter().map(|&(_, e)| f(&values[e])).collect()
    };
    let buckle = options.buckle_angle;
    let cell_data = vec![
        DataArray::int("element", lines.iter().map(|&(_, e)| e as f64).collect()),
        DataArray::int(
            "filament",
            lines
                .iter()
                .map(|&(_, e)| mesh.elements[e].filament.index() as f64)
                .collect(),
        ),
        DataArray::float("axial_force", 1, cell(&|v| v.axial)),
        DataArray::float("moment_a", 1, cell(&|v| v.moment_a)),
        DataArray::float("moment_b", 1, cell(&|v| v.moment_b)),
        DataArray::float("energy_stretch", 1, cell(&|v| v.stretch)),
        DataArray::float("energy_bend", 1, cell(&|v| v.bend)),
        DataArray::float("max_end_rotation", 1, cell(&|v| v.phi)),
        DataArray::int(
            "buckled",
            cell(&|v| f64::from(u8::from(v.axial < 0.0 && v.phi > buckle))),
        ),
    ];
    let point_data = vec![
        DataArray::float(
            "displacement",
            3,
            disp.iter().flat_map(|u| [u[0], u[1], 0.0]).collect(),
        ),
        DataArray::int("crosslink", crosslink),
        DataArray::int("node", node_ids),
    ];
    let gamma = u12 / ly0;
    Ok(PolyData {
        points,
        lines: lines.into_iter().map(|(l, _)| l).collect(),
        point_data,
        cell_data,
        field_data: vec![
            DataArray::float("gamma", 1, vec![gamma]),
            DataArray::int("step", vec![step as f64]),
            DataArray::float("macro_dofs", 3, vec![u1, u2, u12]),
        ],
    })
}

/// The file name `snapshot_<step>.vtp`.
pub fn vtk_file_name(step: usize) -> String {
    format!("snapshot_{step}.vtp")
}

/// Writes `dir/snapshot_<step>.vtp` for each step of `sim`'s results that the snapshot strains
/// `gammas` name ([`crate::post::pick_snapshots`]: the reference is step 0) and for the last
/// converged step (the reference when no step converged), each step once, in step order.
/// Returns the files written. Call it after a run or after a failed step: it uses only the
/// converged records.
pub fn write_vtk_snapshots(
    sim: &Simulation,
    gammas: &[f64],
    dir: &Path,
    options: &VtkOptions,
) -> Result<Vec<PathBuf>, VtkError> {
    let results: &Results = sim.results();
    let (picks, _) = crate::post::pick_snapshots(results, gammas);
    let mut wanted: Vec<(usize, Option<usize>)> =
        picks.iter().map(|p| (p.step, p.record)).collect();
    let end = results
        .steps
        .len()
        .checked_sub(1)
        .map_or((0, None), |i| (results.steps[i].row.step, Some(i)));
    if !wanted.iter().any(|w| w.0 == end.0) {
        wanted.push(end);
    }
    wanted.sort_by_key(|w| w.0);
    let reference = sim.problem().zero_state();
    let mut files = Vec::with_capacity(wanted.len());
    for (step, record) in wanted {
        let x = crate::post::record_state(results, record, &reference)?;
        let data = polydata(sim, x, step, options)?;
        let path = dir.join(vtk_file_name(step));
        std::fs::write(&path, data.to_xml()).map_err(|e| OutputError::io(&path, e))?;
        files.push(path);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FilamentCount, GeneratorOptions, Network, NoObserver, NodeId};

    /// The built-in example's network: ρ̄ 13 in a 2.5 L box, seed 1.
    fn example_network() -> Network {
        Network::generate(&GeneratorOptions::new(
            [2.5, 2.5],
            FilamentCount::Density(13.0),
            1,
        ))
        .unwrap()
    }

    /// The built-in example's network, sheared to Γ = 0.1 in two steps with l_b = 1e-2.
    fn sheared() -> Simulation {
        let mut sim = Simulation::builder(example_network())
            .bending_length(1e-2)
            .simple_shear(0.1, 2)
            .build()
            .unwrap();
        sim.run(&mut NoObserver).unwrap();
        sim
    }

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mikado-vtk-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn scalars(a: Option<&DataArray>) -> &[f64] {
        let a = a.expect("array present");
        assert_eq!(a.components, 1);
        &a.values
    }

    /// Round trip through the file: the parsed data equal the written data bit for bit (the
    /// writer prints shortest round-trip digits), and the values are the facade's.
    #[test]
    fn unwrapped_snapshot_round_trips_and_matches_the_facade() {
        let sim = sheared();
        let mesh = sim.mesh();
        let data = polydata(&sim, sim.unknowns(), 2, &VtkOptions::default()).unwrap();
        let back = PolyData::from_xml(&data.to_xml()).unwrap();
        assert_eq!(back, data);

        let crossing = mesh.elements.iter().filter(|e| e.shift != [0, 0]).count();
        assert!(crossing > 0, "the RVE example has elements across the box");
        assert_eq!(back.points.len(), mesh.nodes.len() + crossing);
        assert_eq!(back.lines.len(), mesh.elements.len());
        for i in 0..mesh.nodes.len() {
            let q = sim.node_position(NodeId::new(i)).unwrap();
            assert_eq!(back.points[i], [q[0], q[1], 0.0]);
            let u = sim.node_displacement(NodeId::new(i)).unwrap();
            let d = &back.point_array("displacement").unwrap().values[3 * i..3 * i + 3];
            assert_eq!(d, [u[0], u[1], 0.0]);
        }
        let forces = sim.element_forces();
        let axial = scalars(back.cell_array("axial_force"));
        let ma = scalars(back.cell_array("moment_a"));
        let mb = scalars(back.cell_array("moment_b"));
        let filament = scalars(back.cell_array("filament"));
        for (e, f) in forces.iter().enumerate() {
            assert_eq!((axial[e], ma[e], mb[e]), (f.axial, f.moment_a, f.moment_b));
            assert_eq!(filament[e], mesh.elements[e].filament.index() as f64);
        }
        // The energies sum to the facade's split; the terms are the same, scaled per element
        // instead of once, so they agree to rounding (a few ulp per element, ~1e-13 relative).
        let split = sim.energy_split();
        let stretch: f64 = scalars(back.cell_array("energy_stretch")).iter().sum();
        let bend: f64 = scalars(back.cell_array("energy_bend")).iter().sum();
        assert!((stretch - split.stretch).abs() <= 1e-12 * split.stretch);
        assert!((bend - split.bend).abs() <= 1e-12 * split.bend);
        assert!(split.stretch > 0.0 && split.bend > 0.0);
        // Each line is the element's current chord (positions are sums of O(1) lengths, so
        // the difference agrees to ~1e-15 absolute).
        for (e, line) in back.lines.iter().enumerate() {
            let ch = sim
                .problem()
                .element_chord(sim.unknowns(), ElementId::new(e))
                .unwrap();
            let (pa, pb) = (back.points[line[0]], back.points[line[1]]);
            assert!((pb[0] - pa[0] - ch[0]).abs() < 1e-12);
            assert!((pb[1] - pa[1] - ch[1]).abs() < 1e-12);
        }
        let crosslinks = mesh
            .nodes
            .iter()
            .filter(|n| matches!(n.kind, NodeKind::Crosslink(_)))
            .count();
        let flags = scalars(back.point_array("crosslink"));
        assert!(crosslinks > 0);
        assert_eq!(
            flags[..mesh.nodes.len()]
                .iter()
                .filter(|&&f| f == 1.0)
                .count(),
            crosslinks
        );
        // The buckled flag is its definition (module docs) on every element.
        let phi = scalars(back.cell_array("max_end_rotation"));
        let buckled = scalars(back.cell_array("buckled"));
        for e in 0..mesh.elements.len() {
            let want = axial[e] < 0.0 && phi[e] > DEFAULT_BUCKLE_ANGLE;
            assert_eq!(buckled[e], f64::from(u8::from(want)));
        }
        let gamma = scalars(back.field_array("gamma"))[0];
        assert_eq!(gamma, sim.macro_dofs()[2] / mesh.box_size[1]);
        assert!((gamma - 0.1).abs() < 1e-12);
        assert_eq!(scalars(back.field_array("step")), [2.0]);
    }

    /// Cut mode: every element's pieces add up to its chord (to rounding of O(1) lengths) and
    /// exactly the crossing elements become two lines or more.
    #[test]
    fn cut_snapshot_splits_crossing_elements_into_their_chord() {
        let sim = sheared();
        let mesh = sim.mesh();
        let options = VtkOptions {
            periodic: PeriodicImages::Cut,
            ..VtkOptions::default()
        };
        let data = polydata(&sim, sim.unknowns(), 2, &options).unwrap();
        let back = PolyData::from_xml(&data.to_xml()).unwrap();
        assert_eq!(back, data);
        let element = scalars(back.cell_array("element"));
        assert!(back.lines.len() > mesh.elements.len());
        let mut sum = vec![[0.0; 2]; mesh.elements.len()];
        let mut pieces = vec![0usize; mesh.elements.len()];
        for (line, &e) in back.lines.iter().zip(element) {
            let e = e as usize;
            let (pa, pb) = (back.points[line[0]], back.points[line[1]]);
            sum[e][0] += pb[0] - pa[0];
            sum[e][1] += pb[1] - pa[1];
            pieces[e] += 1;
        }
        for (e, el) in mesh.elements.iter().enumerate() {
            let ch = sim
                .problem()
                .element_chord(sim.unknowns(), ElementId::new(e))
                .unwrap();
            assert!((sum[e][0] - ch[0]).abs() < 1e-12 && (sum[e][1] - ch[1]).abs() < 1e-12);
            assert_eq!(pieces[e] >= 2, el.shift != [0, 0], "element {e}");
        }
        // The original nodes keep their points; cut points carry node = -1.
        let node = scalars(back.point_array("node"));
        assert!(node[..mesh.nodes.len()]
            .iter()
            .enumerate()
            .all(|(i, &v)| v == i as f64));
        assert!(node[mesh.nodes.len()..].iter().all(|&v| v == -1.0));
    }

    /// The unit cell (periodic in e1 only, plates at y = 0 and y = ly0): in both modes the
    /// lines add up to the elements' chords, and the plate nodes are drawn where the facade puts
    /// them (the top plate moved by U12 = Γ ly0).
    #[test]
    fn unit_cell_snapshots_follow_the_chords() {
        let mut sim = Simulation::builder(example_network())
            .model(crate::Model::UnitCell)
            .bending_length(1e-2)
            .simple_shear(0.05, 1)
            .build()
            .unwrap();
        sim.run(&mut NoObserver).unwrap();
        let mesh = sim.mesh();
        assert!(mesh.elements.iter().all(|e| e.shift[1] == 0));
        assert!(mesh.elements.iter().any(|e| e.shift[0] != 0));
        for periodic in [PeriodicImages::Unwrap, PeriodicImages::Cut] {
            let options = VtkOptions {
                periodic,
                ..VtkOptions::default()
            };
            let data = polydata(&sim, sim.unknowns(), 1, &options).unwrap();
            assert_eq!(PolyData::from_xml(&data.to_xml()).unwrap(), data);
            let element = scalars(data.cell_array("element"));
            let mut sum = vec![[0.0; 2]; mesh.elements.len()];
            for (line, &e) in data.lines.iter().zip(element) {
                let (pa, pb) = (data.points[line[0]], data.points[line[1]]);
                sum[e as usize][0] += pb[0] - pa[0];
                sum[e as usize][1] += pb[1] - pa[1];
            }
            for e in 0..mesh.elements.len() {
                let ch = sim
                    .problem()
                    .element_chord(sim.unknowns(), ElementId::new(e))
                    .unwrap();
                assert!((sum[e][0] - ch[0]).abs() < 1e-12 && (sum[e][1] - ch[1]).abs() < 1e-12);
            }
            for (i, node) in mesh.nodes.iter().enumerate() {
                let q = sim.node_position(NodeId::new(i)).unwrap();
                assert_eq!(data.points[i], [q[0], q[1], 0.0]);
                if node.kind == NodeKind::Top {
                    assert!((q[0] - node.position[0] - 0.05 * mesh.box_size[1]).abs() < 1e-12);
                }
            }
        }
    }

    /// Physics of the buckled flag: none in the unstrained network, and more elements flagged at
    /// Γ = 0.1 than at Γ = 0.05 (shear compresses the filaments near 135°, which buckle).
    #[test]
    fn buckled_elements_appear_and_grow_with_shear() {
        let sim = sheared();
        let count = |x: &[f64]| {
            let d = polydata(&sim, x, 0, &VtkOptions::default()).unwrap();
            scalars(d.cell_array("buckled")).iter().sum::<f64>()
        };
        let steps = &sim.results().steps;
        let (c0, c1, c2) = (
            count(&sim.problem().zero_state()),
            count(&steps[0].state.x),
            count(&steps[1].state.x),
        );
        assert_eq!(c0, 0.0);
        assert!(0.0 < c1 && c1 < c2, "buckled: {c0}, {c1}, {c2}");
    }

    /// `--vtk` with no snapshot strains writes only the end; snapshot strains add their steps,
    /// the end once.
    #[test]
    fn files_at_the_snapshot_strains_and_the_end() {
        let sim = sheared();
        let dir = temp_dir("files");
        let only_end = write_vtk_snapshots(&sim, &[], &dir, &VtkOptions::default()).unwrap();
        assert_eq!(only_end, vec![dir.join("snapshot_2.vtp")]);
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
        let files = write_vtk_snapshots(&sim, &[0.0, 0.05, 0.1, 0.7], &dir, &VtkOptions::default())
            .unwrap();
        let want: Vec<_> = [0, 1, 2].map(|s| dir.join(vtk_file_name(s))).into();
        assert_eq!(files, want);
        // The reference file holds the undeformed network: zero displacement everywhere.
        let reference = PolyData::from_xml(&std::fs::read_to_string(&want[0]).unwrap()).unwrap();
        assert!(reference
            .point_array("displacement")
            .unwrap()
            .values
            .iter()
            .all(|&u| u == 0.0));
        assert_eq!(scalars(reference.field_array("step")), [0.0]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let sim = sheared();
        let bad = VtkOptions {
            buckle_angle: f64::NAN,
            ..VtkOptions::default()
        };
        assert!(matches!(
            polydata(&sim, sim.unknowns(), 0, &bad),
            Err(VtkError::BuckleAngle(_))
        ));
        assert!(matches!(
            polydata(&sim, &[0.0; 3], 0, &VtkOptions::default()),
            Err(VtkError::State(_))
        ));
        let text = polydata(&sim, sim.unknowns(), 0, &VtkOptions::default())
            .unwrap()
            .to_xml();
        assert!(PolyData::from_xml(&text[..text.len() / 2]).is_err());
        assert!(PolyData::from_xml("<VTKFile type=\"UnstructuredGrid\">").is_err());
        assert!(
            PolyData::from_xml(&text.replace("NumberOfLines=\"", "NumberOfLines=\"1")).is_err()
        );
        assert_eq!("cut".parse::<PeriodicImages>(), Ok(PeriodicImages::Cut));
        assert!("wrap"
            .parse::<PeriodicImages>()
            .unwrap_err()
            .contains("unwrap, cut"));
    }
}
