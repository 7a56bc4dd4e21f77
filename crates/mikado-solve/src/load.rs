//! Load paths and load-step schedules.
//!
//! A [`LoadPath`] says, as functions of a scalar load parameter `t`, which unknowns are
//! prescribed and to what values, and which dead external forces `f_ext(t)` act (energy
//! contribution `−f_ext · x`, so a positive component pushes the unknown in its positive
//! direction). A [`Schedule`] lists the load parameters at which equilibrium is sought.

use crate::error::SolveError;

/// Prescribed unknowns and dead external forces as functions of the load parameter `t`.
pub trait LoadPath: Sync + Send {
    /// The prescribed unknowns (global indices, each once). Must not change while a stage runs.
    fn prescribed(&self) -> &[usize];

    /// Writes the prescribed values at `t` into `out`, in the order of [`prescribed`](Self::prescribed)
    /// (`out.len() == prescribed().len()`).
    fn prescribed_values(&self, t: f64, out: &mut [f64]);

    /// Adds nothing by default. Otherwise writes the full external force vector at `t` into `f`
    /// (length `n_dofs`, already zeroed by the caller). Entries on prescribed unknowns are
    /// ignored.
    fn external_force(&self, t: f64, f: &mut [f64]) {
        let _ = (t, f);
    }
}

/// A load path linear in `t`: prescribed value `i` goes from `a0[i]` at `t = 0` to `a1[i]` at
/// `t = 1`, and the external force from `f0` to `f1` (`a(t) = a0 + t (a1 − a0)`; `t` outside
/// `[0, 1]` extrapolates).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearLoadPath {
    dofs: Vec<usize>,
    a0: Vec<f64>,
    a1: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
}

impl LinearLoadPath {
    /// Prescribed unknowns `dofs` going linearly from `a0` to `a1`; no external force.
    /// Errors: lengths differ, an unknown listed twice or `≥ n_dofs`, a non-finite value.
    pub fn new(
        n_dofs: usize,
        dofs: Vec<usize>,
        a0: Vec<f64>,
        a1: Vec<f64>,
    ) -> Result<Self, SolveError> {
        crate::assembly::check_len("a0", dofs.len(), a0.len())?;
        crate::assembly::check_len("a1", dofs.len(), a1.len())?;
        let mut seen = vec![false; n_dofs];
        for &d in &dofs {
            if d >= n_dofs || seen[d] {
                return Err(SolveError::BadPrescribed { dof: d, n_dofs });
            }
            seen[d] = true;
        }
        if a0.iter().chain(&a1).any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "prescribed value",
            });
        }
        Ok(Self {
            dofs,
            a0,
            a1,
            f0: vec![0.0; n_dofs],
            f1: vec![0.0; n_dofs],
        })
    }

    /// Adds a dead external force going linearly from `f0` (t = 0) to `f1` (t = 1), both of
    /// length `n_dofs`.
    pub fn with_force(mut self, f0: Vec<f64>, f1: Vec<f64>) -> Result<Self, SolveError> {
        crate::assembly::check_len("f0", self.f0.len(), f0.len())?;
        crate::assembly::check_len("f1", self.f1.len(), f1.len())?;
        if f0.iter().chain(&f1).any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "external force",
            });
        }
        self.f0 = f0;
        self.f1 = f1;
        Ok(self)
    }
}

impl LoadPath for LinearLoadPath {
    fn prescribed(&self) -> &[usize] {
        &self.dofs
    }
    fn prescribed_values(&self, t: f64, out: &mut [f64]) {
        for ((o, a0), a1) in out.iter_mut().zip(&self.a0).zip(&self.a1) {
            *o = a0 + t * (a1 - a0);
        }
    }
    fn external_force(&self, t: f64, f: &mut [f64]) {
        for ((o, f0), f1) in f.iter_mut().zip(&self.f0).zip(&self.f1) {
            *o = f0 + t * (f1 - f0);
        }
    }
}

/// A scalar function of the load parameter.
pub type LoadFn = Box<dyn Fn(f64) -> f64 + Send + Sync>;

/// A load path given by closures: prescribed unknown `dofs[i]` takes the value `values[i](t)`,
/// external force component `forces[j].0` takes `forces[j].1(t)`.
pub struct FnLoadPath {
    dofs: Vec<usize>,
    values: Vec<LoadFn>,
    forces: Vec<(usize, LoadFn)>,
}

impl std::fmt::Debug for FnLoadPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnLoadPath")
            .field("dofs", &self.dofs)
            .field(
                "forces",
                &self.forces.iter().map(|p| p.0).collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl FnLoadPath {
    /// An empty path (nothing prescribed, no force) over `n_dofs` unknowns.
    pub fn new() -> Self {
        Self {
            dofs: Vec::new(),
            values: Vec::new(),
            forces: Vec::new(),
        }
    }

    /// Prescribes unknown `dof` to `value(t)`.
    pub fn prescribe(
        mut self,
        dof: usize,
        value: impl Fn(f64) -> f64 + Send + Sync + 'static,
    ) -> Self {
        self.dofs.push(dof);
        self.values.push(Box::new(value));
        self
    }

    /// Adds a dead external force `force(t)` on unknown `dof`.
    pub fn force(mut self, dof: usize, force: impl Fn(f64) -> f64 + Send + Sync + 'static) -> Self {
        self.forces.push((dof, Box::new(force)));
        self
    }
}

impl Default for FnLoadPath {
    fn default() -> Self {
        Self::new()
    }
}

impl LoadPath for FnLoadPath {
    fn prescribed(&self) -> &[usize] {
        &self.dofs
    }
    fn prescribed_values(&self, t: f64, out: &mut [f64]) {
        for (o, v) in out.iter_mut().zip(&self.values) {
            *o = v(t);
        }
    }
    fn external_force(&self, t: f64, f: &mut [f64]) {
        for (d, v) in &self.forces {
            if let Some(slot) = f.get_mut(*d) {
                *slot += v(t);
            }
        }
    }
}

/// The load parameters `t_0, t_1, …, t_n` of a stage: the stepper starts at `t_0` and seeks
/// equilibrium at `t_1 … t_n` (step `k` goes from `t_{k−1}` to `t_k`). Strictly monotone
/// (increasing or decreasing), finite. Serialises as the list of values; deserialising
/// validates it like [`Schedule::from_values`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
pub struct Schedule {
    values: Vec<f64>,
}

/// Largest number of steps [`Schedule::linear`] and [`Schedule::log`] make (a memory guard: the
/// schedule holds `n + 1` load parameters, and `n` steps are at least `n` solves); the facade's
/// stages allow the same.
pub const MAX_SCHEDULE_STEPS: usize = 10_000_000;

/// `n` in `1..=MAX_SCHEDULE_STEPS`.
fn check_step_count(n: usize) -> Result<(), SolveError> {
    if n == 0 {
        return Err(SolveError::BadSchedule {
            reason: "the number of steps n must be at least 1".into(),
        });
    }
    if n > MAX_SCHEDULE_STEPS {
        return Err(SolveError::BadSchedule {
            reason: format!("{n} steps are too many: at most {MAX_SCHEDULE_STEPS}"),
        });
    }
    Ok(())
}

impl Schedule {
    /// `n` equal steps from `t0` to `t1` (`t0 ≠ t1`), `1 ≤ n ≤` [`MAX_SCHEDULE_STEPS`].
    pub fn linear(t0: f64, t1: f64, n: usize) -> Result<Self, SolveError> {
        check_step_count(n)?;
        let values = (0..=n)
            .map(|k| {
                if k == n {
                    t1
                } else {
                    t0 + (t1 - t0) * (k as f64 / n as f64)
                }
            })
            .collect();
        Self::from_values(values)
    }

    /// `n` logarithmically spaced steps (`1 ≤ n ≤` [`MAX_SCHEDULE_STEPS`]) from `t0` to `t1`
    /// (both `> 0`, or both `< 0`):
    /// `t_k = t0 (t1/t0)^{k/n}`.
    pub fn log(t0: f64, t1: f64, n: usize) -> Result<Self, SolveError> {
        check_step_count(n)?;
        if t0.is_nan() || t1.is_nan() || t0 * t1 <= 0.0 {
            return Err(SolveError::BadSchedule {
                reason: format!(
                    "log spacing needs t0 and t1 of the same sign and non-zero, got t0 = {t0}, t1 = {t1}"
                ),
            });
        }
        let r = t1 / t0;
        let values = (0..=n)
            .map(|k| {
                if k == n {
                    t1
                } else {
                    t0 * r.powf(k as f64 / n as f64)
                }
            })
            .collect();
        Self::from_values(values)
    }

    /// An explicit list `t_0, …, t_n` (at least two values, finite, strictly monotone).
    pub fn from_values(values: Vec<f64>) -> Result<Self, SolveError> {
        if values.len() < 2 {
            return Err(SolveError::BadSchedule {
                reason: format!("need at least 2 load parameters, got {}", values.len()),
            });
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(SolveError::BadSchedule {
                reason: format!("load parameter {k} is not finite"),
            });
        }
        let up = values[1] > values[0];
        for k in 1..values.len() {
            let ok = if up {
                values[k] > values[k - 1]
            } else {
                values[k] < values[k - 1]
            };
            if !ok {
                return Err(SolveError::BadSchedule {
                    reason: format!(
                        "load parameters must be strictly monotone; t_{} = {} after t_{} = {}",
                        k,
                        values[k],
                        k - 1,
                        values[k - 1]
                    ),
                });
            }
        }
        Ok(Self { values })
    }

    /// All load parameters `t_0 … t_n`.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of steps `n`.
    pub fn n_steps(&self) -> usize {
        self.values.len() - 1
    }
}

impl TryFrom<Vec<f64>> for Schedule {
    type Error = SolveError;
    fn try_from(values: Vec<f64>) -> Result<Self, SolveError> {
        Self::from_values(values)
    }
}

impl From<Schedule> for Vec<f64> {
    fn from(s: Schedule) -> Vec<f64> {
        s.values
    }
}
