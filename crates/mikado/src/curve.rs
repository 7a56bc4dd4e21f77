//! The stress–strain curve: one [`CurveRow`] per converged step, and its CSV form.
//!
//! Columns, in this order (a contract of `mikado run`'s `curve.csv`):
//! `stage,step,gamma,eps1,eps2,U1,U2,U12,lx,ly,sigma1,sigma2,tau,energy_stretch,energy_bend,energy_liquid,newton_iterations,residual,differential_modulus`.
//!
//! `differential_modulus` is the differential shear modulus `K̄ = dτ̄/dΓ` at the step's state
//! ([`CurveRow::differential_modulus`]); the field is empty where it is not defined.
//!
//! Units: lengths (`U1`, `U2`, `U12`, `lx`, `ly`) in units of the filament length `L`; stresses
//! dimensionless, `σ̄ = σ L/EA` (eq. 4.12), with `σ1 = F1/ly`, `σ2 = F2/lx`, `τ = F12/lx`
//! (eq. 4.10b); energies in units of `EA·L`. `gamma = U12/ly`; `eps1 = ln(lx/lx0)`,
//! `eps2 = ln(ly/ly0)`, the logarithmic strains of eq. 5.8 (the integral of `dU/l`, eq. 5.7).
//! Stresses are totals: network plus liquid pressure; [`CurveRow::energy_liquid`] is 0 without a
//! liquid.

use serde::{Deserialize, Serialize};
use std::io::{self, Write};

/// The CSV header of `curve.csv`, exactly.
pub const CSV_HEADER: &str = "stage,step,gamma,eps1,eps2,U1,U2,U12,lx,ly,sigma1,sigma2,tau,energy_stretch,energy_bend,energy_liquid,newton_iterations,residual,differential_modulus";

/// One converged step of the curve. Units and sign conventions in the [module docs](self).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// Stage name.
    pub stage: String,
    /// Step number, counted from 1 over the whole simulation (not reset per stage).
    pub step: usize,
    /// Shear strain `Γ = U12/ly`.
    pub gamma: f64,
    /// Logarithmic strain `ε1 = ln(lx/lx0)`.
    pub eps1: f64,
    /// Logarithmic strain `ε2 = ln(ly/ly0)`.
    pub eps2: f64,
    /// Box extension along e1 (units of L).
    pub u1: f64,
    /// Box extension along e2 (units of L).
    pub u2: f64,
    /// Shear displacement of the top edge (units of L).
    pub u12: f64,
    /// Current box width `lx = lx0 + U1` (units of L).
    pub lx: f64,
    /// Current box height `ly = ly0 + U2` (units of L).
    pub ly: f64,
    /// Normal stress `σ̄1 = σ1 L/EA`, tension positive (total: network + liquid).
    pub sigma1: f64,
    /// Normal stress `σ̄2 = σ2 L/EA`, tension positive (total: network + liquid).
    pub sigma2: f64,
    /// Shear stress `τ̄ = τ L/EA`.
    pub tau: f64,
    /// Stretching energy of the filaments (units of EA·L).
    pub energy_stretch: f64,
    /// Bending energy of the filaments (units of EA·L).
    pub energy_bend: f64,
    /// Energy of the liquid cell (units of EA·L); 0 without a liquid.
    pub energy_liquid: f64,
    /// Nonlinear iterations spent on this step (all substeps).
    pub newton_iterations: usize,
    /// Final residual norm, relative to the force scale EA.
    pub residual: f64,
    /// The differential shear modulus `K̄ = dτ̄/dΓ` (dimensionless like τ̄) at this state,
    /// under the stage's boundary conditions: the response to an increment of `U12` with the
    /// other prescribed macro DOFs held and every free unknown (free box DOFs included)
    /// relaxed, from the tangent condensed on the prescribed unknowns
    /// (`mikado_solve::System::condensed_stiffness`: the step's last factorisation and one solve
    /// per prescribed unknown). With a free box it includes the change of `lx` and `ly`:
    /// `K = (dF12/lx − F12 dlx/lx²) / (dU12/ly − U12 dly/ly²)`. `None` (an empty CSV field) when
    /// the stage does not prescribe `U12` (free shear, or no shear DOF) or when the tangent at
    /// the state is not positive definite (a mechanism, or an unstable state).
    #[serde(default)]
    pub differential_modulus: Option<f64>,
}

impl CurveRow {
    /// The row as one CSV line (no newline). Floats in Rust's shortest round-trip form, so the
    /// file reads back bit for bit.
    pub fn to_csv(&self) -> String {
        let f = [
            self.gamma,
            self.eps1,
            self.eps2,
            self.u1,
            self.u2,
            self.u12,
            self.lx,
            self.ly,
            self.sigma1,
            self.sigma2,
            self.tau,
            self.energy_stretch,
            self.energy_bend,
            self.energy_liquid,
        ];
        let mut s = format!("{},{}", csv_field(&self.stage), self.step);
        for v in f {
            s.push(',');
            s.push_str(&v.to_string());
        }
        s.push_str(&format!(",{},{}", self.newton_iterations, self.residual));
        s.push(',');
        if let Some(k) = self.differential_modulus {
            s.push_str(&k.to_string());
        }
        s
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Writes `curve.csv`: the header at creation, then one flushed line per row, so that a file
/// read while a simulation runs (or after it failed) holds every converged step.
#[derive(Debug)]
pub struct CurveWriter<W: Write> {
    out: W,
}

impl<W: Write> CurveWriter<W> {
    /// Writes the header to `out`.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "{CSV_HEADER}")?;
        out.flush()?;
        Ok(CurveWriter { out })
    }

    /// Continues `out`, which already holds the header and earlier rows (a resumed run):
    /// nothing is written now.
    pub fn append(out: W) -> Self {
        CurveWriter { out }
    }

    /// Appends one row and flushes.
    pub fn write_row(&mut self, row: &CurveRow) -> io::Result<()> {
        writeln!(self.out, "{}", row.to_csv())?;
        self.out.flush()
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}

/// The whole curve as CSV text, header included.
pub fn to_csv(rows: &[CurveRow]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.to_csv());
        s.push('\n');
    }
    s
}
