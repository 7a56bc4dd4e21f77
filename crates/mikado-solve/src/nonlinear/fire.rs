//! [`Fire`]: the fast inertial relaxation engine (Bitzek et al. 2006) with the FIRE 2.0 details
//! of Guénolé et al. (2020), masses up to the factorised tangent, and an optional Newton polish.
//!
//! What was measured on the built-in example (ρ̄ 13, 4 L box, l_b = 1e-3, 50 steps to Γ = 0.5,
//! 5525 unknowns, residual tolerance 1e-8 EA), and kept or dropped:
//! - diagonal masses (the former default, Bitzek's settings): no step converged in 240 s; the
//!   first step's residual stalls near 1e-5 EA after 50 000 MD steps. Dropped as default.
//! - tangent masses factorised once per load step: all 50 steps, but single steps through
//!   buckling events took 30 000–200 000 MD steps (about 10 minutes in all).
//! - tangent masses refreshed every 10 MD steps, FIRE 2.0's half step back and initial delay,
//!   `α_start` = 0.25: 5053 MD steps (at most 460 in one step), ≈ 6 s, final τ̄ 0.15052051826
//!   against Newton's 0.15052051813. Kept (defaults).
//! - a larger `dt_max` (2): no change. FIRE 2.0's `N_delay` = 20 instead of 5: 45 % more steps.
//! - with the polish at 1e-6 EA: 3902 iterations of which 1–2 per step are Newton's, ≈ 4.3 s.

use super::*;
use crate::error::LinearError;

/// Masses (the metric of the dynamics) used by [`Fire`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum FireMass {
    /// Unit mass on every unknown, as in Bitzek et al.; `dt` is then in units of
    /// `1/√(max_i K_ii)` (the fastest diagonal frequency at the start).
    Unit,
    /// Mass `m_i = K_ii` at the start (a diagonal preconditioner), so that rotations and
    /// displacements move on one time scale; `dt` is dimensionless.
    Diagonal,
    /// Mass matrix `M = K + μ diag|K|`, the tangent at the start of the solve, shifted until its
    /// Cholesky factorisation succeeds (as Newton shifts it) \[default\]. Every MD step then
    /// solves `M a = F` with that one factorisation (two triangular solves, no new
    /// factorisation), so that the dynamics sees `M⁻¹K ≈ I` instead of the 10⁶–10¹⁰ spread of
    /// frequencies of a bending-dominated network under diagonal masses: on the built-in example
    /// (ρ̄ 13, l_b = 1e-3) diagonal masses leave the residual at ≈ 1e-5 EA after 50 000 MD steps
    /// of the first load step. `dt` is dimensionless (1 ≈ a Newton step). Needs a linear solver
    /// whose success proves positive definiteness (`LLᵀ`); with another one the solve reports
    /// `InvalidInput`.
    #[default]
    Tangent,
}

/// Settings of [`Fire`] (Bitzek, Koskinen, Gähler, Moseler, Gumbsch, PRL 97 170201, 2006;
/// Guénolé, Nöhring, Vaid, Houllé, Xie, Prakash, Bitzek, Comput. Mater. Sci. 175 109584, 2020).
/// Defaults in brackets.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FireSettings {
    /// MD step limit \[100 000\].
    pub max_iterations: usize,
    /// Residual tolerance relative to `Problem::force_scale` \[1e-8\].
    pub residual_tol: f64,
    /// Increment tolerance relative to `Problem::length_scale` \[1e-6\].
    pub increment_tol: f64,
    /// Masses \[Tangent\].
    pub mass: FireMass,
    /// Initial time step \[0.1\] (see [`FireMass`] for its unit).
    pub dt: f64,
    /// Largest time step \[1.0 = 10 dt\]. With tangent masses the step is rarely limited by it:
    /// 2.0 gave the same iterations on the built-in example.
    pub dt_max: f64,
    /// Smallest time step: `P ≤ 0` does not shrink `dt` below it \[0.002 = dt/50, FIRE 2.0's
    /// 0.02 dt is for atomistic time steps\].
    #[serde(default = "default_dt_min")]
    pub dt_min: f64,
    /// Steps with `P > 0` before the time step may grow \[5\] (FIRE 2.0's `N_delay`; 20 took
    /// 8144 MD steps on the built-in example against 5630 for 5).
    pub n_min: usize,
    /// FIRE 2.0's initial delay \[20\]: during the first this many MD steps, `P ≤ 0` restarts the
    /// velocities but keeps `dt` and `α`, so that a bad start does not shrink the time step
    /// (built-in example, refresh 20: 0 → 6982 MD steps, 20 → 6676).
    #[serde(default = "default_initial_delay")]
    pub initial_delay: usize,
    /// FIRE 2.0's correction of the overshoot \[true\]: on `P ≤ 0`, step back by `dt v / 2`
    /// before setting `v = 0` (built-in example, refresh 20: off → 7691 MD steps, on → 6676).
    #[serde(default = "default_true")]
    pub half_step_back: bool,
    /// Time-step growth \[1.1\].
    pub f_inc: f64,
    /// Time-step reduction when `P ≤ 0` \[0.5\].
    pub f_dec: f64,
    /// Initial mixing parameter \[0.25, FIRE 2.0's; Bitzek et al. used 0.1\] (built-in example,
    /// refresh 10: 0.1 → 5630 MD steps, 0.25 → 5053).
    pub alpha_start: f64,
    /// Mixing decay \[0.99\].
    pub f_alpha: f64,
    /// With [`FireMass::Tangent`]: MD steps between refactorisations of the mass matrix at the
    /// current state \[50\]; 0 = only at the start. The tangent changes along a buckling event,
    /// and a stale mass matrix slows the dynamics down to the diagonal case: on the built-in
    /// example, one factorisation per load step left single steps at 30 000–200 000 MD steps.
    /// A refresh costs one assembly and one factorisation (about a Newton iteration) and keeps
    /// the velocity (its `M v` is recomputed with the new matrix). Measured on the built-in
    /// example (50 steps, total MD steps / largest per step / CPU s): 50 → 8875 / 1094 / 7.0;
    /// 20 → 6676 / 365 / 6.6; 10 → 5630 / 493 / 6.3; 5 → 5835 / 539 / 9.5.
    #[serde(default = "default_refresh")]
    pub refresh: usize,
    /// Newton polish \[None\]: with `Some(settings)`, FIRE hands over to [`Newton`] (those
    /// settings, with this solver's `residual_tol` and `increment_tol`) once its residual is
    /// below `polish_below · F`, and Newton decides convergence. The outcome reports the Newton
    /// iterations in [`Outcome::polish_iterations`].
    #[serde(default)]
    pub polish: Option<NewtonSettings>,
    /// Residual (relative to `Problem::force_scale`) below which the polish takes over \[1e-6\].
    #[serde(default = "default_polish_below")]
    pub polish_below: f64,
}

fn default_refresh() -> usize {
    10
}

fn default_dt_min() -> f64 {
    0.002
}

fn default_initial_delay() -> usize {
    20
}

fn default_true() -> bool {
    true
}

fn default_polish_below() -> f64 {
    1e-6
}

impl Default for FireSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100_000,
            residual_tol: 1e-8,
            increment_tol: 1e-6,
            mass: FireMass::Tangent,
            dt: 0.1,
            dt_max: 1.0,
            dt_min: default_dt_min(),
            n_min: 5,
            initial_delay: default_initial_delay(),
            refresh: default_refresh(),
            half_step_back: true,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha_start: 0.25,
            f_alpha: 0.99,
            polish: None,
            polish_below: default_polish_below(),
        }
    }
}

impl FireSettings {
    fn check(&self) -> Result<(), String> {
        let ok = self.dt > 0.0
            && self.dt_max >= self.dt
            && self.dt_min > 0.0
            && self.dt_min <= self.dt
            && self.f_inc > 1.0
            && self.f_dec > 0.0
            && self.f_dec < 1.0
            && self.alpha_start > 0.0
            && self.alpha_start < 1.0
            && self.f_alpha > 0.0
            && self.f_alpha <= 1.0
            && self.residual_tol > 0.0
            && self.increment_tol > 0.0
            && self.polish_below > 0.0;
        if !ok {
            return Err(
                "FIRE settings: need 0 < dt_min <= dt <= dt_max, f_inc > 1, \
                 0 < f_dec < 1, 0 < alpha_start < 1, 0 < f_alpha <= 1, and positive \
                 residual_tol, increment_tol and polish_below"
                    .into(),
            );
        }
        if let Some(p) = &self.polish {
            p.validate().map_err(|e| format!("FIRE polish: {e}"))?;
        }
        Ok(())
    }
}

/// FIRE: damped molecular dynamics `M v̇ = F = −r` with velocity mixing
/// `v ← (1−α) v + α |v|_M â` (`â` the unit acceleration `M⁻¹F` in the mass metric) and an
/// adaptive time step, restarting (`v = 0`, after FIRE 2.0's half step back) whenever the power
/// `P = F·v` becomes non-positive. Semi-implicit Euler (FIRE 2.0's order: velocity, mixing,
/// position), masses from [`FireMass`]. Optionally finished by a Newton polish
/// ([`FireSettings::polish`]); without it, converged means the residual and increment tests of
/// the [module docs](super) on the MD state.
#[derive(Debug, Clone)]
pub struct Fire {
    /// Settings.
    pub settings: FireSettings,
    v: Vec<f64>,
    m: Vec<f64>,
    a: Vec<f64>,
    p: Vec<f64>,
}

impl Fire {
    /// FIRE with the given settings.
    pub fn new(settings: FireSettings) -> Self {
        Self {
            settings,
            v: Vec::new(),
            m: Vec::new(),
            a: Vec::new(),
            p: Vec::new(),
        }
    }
}

impl Default for Fire {
    fn default() -> Self {
        Self::new(FireSettings::default())
    }
}

/// Passes the polish's iterations on, numbered after FIRE's.
struct Offset<'a> {
    inner: &'a mut dyn Observer,
    by: usize,
}

impl Observer for Offset<'_> {
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        let mut i = *info;
        i.iteration += self.by;
        self.inner.on_iteration(&i);
    }
}

impl Fire {
    /// Factorises the mass matrix `K + μ diag|K|` (the assembled tangent), growing `μ` from 0
    /// like Newton's shift until Cholesky succeeds. Returns the factorisations used and `μ`.
    fn factorise_mass(system: &mut System) -> Result<(usize, f64), Status> {
        let mut shift = 0.0;
        let mut count = 0;
        loop {
            count += 1;
            match system.factorise(shift) {
                Ok(()) => return Ok((count, shift)),
                Err(LinearError::NotPositiveDefinite { equation })
                | Err(LinearError::Singular { equation }) => {
                    shift = if shift == 0.0 { 1e-6 } else { shift * 10.0 };
                    if shift > 1e8 {
                        return Err(Status::SingularTangent { equation });
                    }
                }
                Err(LinearError::NonFinite { .. }) => return Err(Status::Diverged),
                Err(e) => return Err(Status::InvalidInput(e.to_string())),
            }
        }
    }
}

impl NonlinearSolver for Fire {
    fn solve(&mut self, task: Task<'_>, x: &mut [f64]) -> Outcome {
        let (problem, system, observer, context) = task.into_parts();
        let s = self.settings.clone();
        let mut out = Outcome::new(s.max_iterations.min(64));
        if let Err(st) = check_problem(problem, system, x) {
            return out.stop(st);
        }
        if let Err(m) = s.check() {
            return out.stop(Status::InvalidInput(m));
        }
        if s.mass == FireMass::Tangent && !system.proves_positive_definite() {
            return out.stop(Status::InvalidInput(format!(
                "FIRE with tangent masses needs a Cholesky (LLᵀ) linear solver, not {}",
                system.linear_solver_name()
            )));
        }
        let n = x.len();
        let (fs, ls) = scales(problem);
        // Masses from the tangent at the start.
        if let Err(st) = evaluate(problem, system, x, true) {
            return out.stop(st);
        }
        let diag = system.pattern().diag().to_vec();
        let kd: Vec<f64> = diag
            .iter()
            .map(|&q| system.matrix_values()[q].abs())
            .collect();
        let kmax = kd.iter().fold(0.0_f64, |m, v| m.max(*v));
        let kmax = if kmax > 0.0 { kmax } else { 1.0 };
        self.m.clear();
        let mut time_unit = 1.0;
        let tangent = s.mass == FireMass::Tangent;
        match s.mass {
            FireMass::Unit => {
                self.m.resize(n, 1.0);
                time_unit = 1.0 / kmax.sqrt();
            }
            FireMass::Diagonal | FireMass::Tangent => {
                self.m
                    .extend(kd.iter().map(|&k| if k > 1e-12 * kmax { k } else { kmax }))
            }
        }
        if tangent {
            match Self::factorise_mass(system) {
                Ok((c, _)) => out.factorisations += c,
                Err(st) => return out.stop(st),
            }
        }
        self.v.clear();
        self.v.resize(n, 0.0);
        // p = M v, kept alongside v so that |v|_M² = v·p needs no matrix product.
        self.p.clear();
        self.p.resize(n, 0.0);
        self.a.resize(n, 0.0);
        let mut dt = s.dt * time_unit;
        let dt_max = s.dt_max * time_unit;
        let dt_min = s.dt_min * time_unit;
        let mut alpha = s.alpha_start;
        let mut n_pos = 0usize;
        let mut last_inc = f64::INFINITY;
        for it in 0..=s.max_iterations {
            let refresh = tangent && s.refresh > 0 && it > 0 && it % s.refresh == 0;
            let pi = match evaluate(problem, system, x, refresh) {
                Ok(pi) => pi,
                Err(st) => return out.stop(st),
            };
            if refresh {
                let mass_shift = match Self::factorise_mass(system) {
                    Ok((c, mu)) => {
                        out.factorisations += c;
                        mu
                    }
                    Err(st) => return out.stop(st),
                };
                // p = M v with the new M = K + μ diag|K|.
                if system
                    .pattern()
                    .sym_matvec(system.matrix_values(), &self.v, &mut self.p)
                    .is_err()
                {
                    return out.stop(Status::InvalidInput("matrix-vector product failed".into()));
                }
                let values = system.matrix_values();
                for (i, &q) in diag.iter().enumerate() {
                    self.p[i] += mass_shift * values[q].abs() * self.v[i];
                }
            }
            let rn = system.residual_norm();
            let keep = it % 16 == 0 || out.residual_history.len() < 64;
            out.record(
                observer,
                IterationInfo::at(context, it, pi, rn).after(
                    if it == 0 { 0.0 } else { last_inc },
                    dt / time_unit,
                    0.0,
                ),
                keep,
            );
            if !rn.is_finite() {
                return out.stop(Status::Diverged);
            }
            if let Some(ps) = &s.polish {
                if rn <= s.polish_below * fs {
                    let task = Task::new(problem, system, observer, context);
                    return self.polish(task, x, ps, out);
                }
            } else if rn <= s.residual_tol * fs && (it == 0 || last_inc <= s.increment_tol * ls) {
                out.status = Status::Converged;
                out.increment_norm = if it == 0 { 0.0 } else { last_inc };
                return out;
            }
            if it == s.max_iterations {
                break;
            }
            // F = −r; power P = F·v.
            let r = system.residual();
            let power: f64 = r.iter().zip(&self.v).map(|(r, v)| -r * v).sum();
            if power > 0.0 {
                n_pos += 1;
                if n_pos > s.n_min {
                    dt = (dt * s.f_inc).min(dt_max);
                    alpha *= s.f_alpha;
                }
            } else {
                n_pos = 0;
                if it >= s.initial_delay {
                    dt = (dt * s.f_dec).max(dt_min);
                    alpha = s.alpha_start;
                }
                if s.half_step_back {
                    for i in 0..n {
                        x[i] -= 0.5 * dt * self.v[i];
                    }
                }
                self.v.iter_mut().for_each(|v| *v = 0.0);
                self.p.iter_mut().for_each(|v| *v = 0.0);
            }
            // Acceleration a = M⁻¹F.
            for i in 0..n {
                self.a[i] = if system.is_prescribed(i) { 0.0 } else { -r[i] };
            }
            if tangent {
                if let Err(e) = system.solve(&mut self.a) {
                    return out.stop(Status::InvalidInput(e.to_string()));
                }
                if self.a.iter().any(|v| !v.is_finite()) {
                    return out.stop(Status::Diverged);
                }
            } else {
                for i in 0..n {
                    self.a[i] /= self.m[i];
                }
            }
            let r = system.residual();
            // |â|_M = √(F·M⁻¹F) = √(−r·a).
            let fnorm = r
                .iter()
                .zip(&self.a)
                .map(|(r, a)| -r * a)
                .sum::<f64>()
                .max(0.0)
                .sqrt();
            // Semi-implicit Euler with FIRE 2.0's order: v += dt a, mix, x += dt v.
            for i in 0..n {
                self.v[i] += dt * self.a[i];
                self.p[i] += dt * (-r[i]);
            }
            let vnorm = self
                .v
                .iter()
                .zip(&self.p)
                .map(|(v, p)| v * p)
                .sum::<f64>()
                .max(0.0)
                .sqrt();
            if fnorm > 0.0 {
                let c = alpha * vnorm / fnorm;
                for i in 0..n {
                    self.v[i] = (1.0 - alpha) * self.v[i] + c * self.a[i];
                    self.p[i] = (1.0 - alpha) * self.p[i] + c * (-r[i]);
                }
            }
            let mut inc = 0.0_f64;
            for i in 0..n {
                if system.is_prescribed(i) {
                    self.v[i] = 0.0;
                    self.p[i] = 0.0;
                    continue;
                }
                let dx = dt * self.v[i];
                x[i] += dx;
                inc = inc.max(dx.abs());
            }
            last_inc = inc;
            out.increment_norm = inc;
        }
        out.status = Status::MaxIterations;
        out
    }

    fn name(&self) -> &'static str {
        if self.settings.polish.is_some() {
            "fire+newton"
        } else {
            "fire"
        }
    }
}

impl Fire {
    /// Newton from the relaxed FIRE state; merges its outcome into `out`.
    fn polish(
        &mut self,
        task: Task<'_>,
        x: &mut [f64],
        settings: &NewtonSettings,
        mut out: Outcome,
    ) -> Outcome {
        let md = out.iterations;
        let mut newton = Newton::new(NewtonSettings {
            residual_tol: self.settings.residual_tol,
            increment_tol: self.settings.increment_tol,
            ..settings.clone()
        });
        let mut offset = Offset {
            inner: task.observer,
            by: md,
        };
        let polished = newton.solve(
            Task {
                observer: &mut offset,
                ..task
            },
            x,
        );
        out.status = polished.status;
        out.iterations = md + polished.iterations;
        out.polish_iterations = polished.iterations;
        out.residual_history
            .extend_from_slice(polished.residual_history.get(1..).unwrap_or(&[]));
        out.residual_norm = polished.residual_norm;
        out.increment_norm = polished.increment_norm;
        out.energy = polished.energy;
        out.factorisations += polished.factorisations;
        out
    }
}
