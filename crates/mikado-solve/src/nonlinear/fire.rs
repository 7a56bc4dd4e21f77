//! [`Fire`]: the fast inertial relaxation engine of Bitzek et al. (2006).

use super::*;

/// Masses used by [`Fire`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum FireMass {
    /// Unit mass on every unknown, as in Bitzek et al.; `dt` is then in units of
    /// `1/√(max_i K_ii)` (the fastest diagonal frequency at the start).
    Unit,
    /// Mass `m_i = K_ii` at the start (a diagonal preconditioner), so that rotations and
    /// displacements move on one time scale; `dt` is dimensionless.
    #[default]
    Diagonal,
}

/// Settings of [`Fire`] (Bitzek, Koskinen, Gähler, Moseler, Gumbsch, PRL 97 170201, 2006).
/// Defaults in brackets are the paper's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FireSettings {
    /// MD step limit \[100 000\].
    pub max_iterations: usize,
    /// Residual tolerance relative to `Problem::force_scale` \[1e-8\].
    pub residual_tol: f64,
    /// Increment tolerance relative to `Problem::length_scale` \[1e-6\].
    pub increment_tol: f64,
    /// Masses \[Diagonal\].
    pub mass: FireMass,
    /// Initial time step \[0.1\] (see [`FireMass`] for its unit).
    pub dt: f64,
    /// Largest time step \[1.0 = 10 dt\].
    pub dt_max: f64,
    /// Steps with `P > 0` before the time step may grow \[5\].
    pub n_min: usize,
    /// Time-step growth \[1.1\].
    pub f_inc: f64,
    /// Time-step reduction when `P ≤ 0` \[0.5\].
    pub f_dec: f64,
    /// Initial mixing parameter \[0.1\].
    pub alpha_start: f64,
    /// Mixing decay \[0.99\].
    pub f_alpha: f64,
}

impl Default for FireSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100_000,
            residual_tol: 1e-8,
            increment_tol: 1e-6,
            mass: FireMass::Diagonal,
            dt: 0.1,
            dt_max: 1.0,
            n_min: 5,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha_start: 0.1,
            f_alpha: 0.99,
        }
    }
}

/// FIRE: damped molecular dynamics with velocity mixing `v ← (1−α) v + α |v| F̂` and an
/// adaptive time step, restarting (`v = 0`) whenever the power `P = F·v` becomes non-positive.
/// Semi-implicit Euler integration with masses from [`FireMass`]. Uses only energy gradients
/// (plus one Hessian diagonal for the masses at the start).
#[derive(Debug, Clone)]
pub struct Fire {
    /// Settings.
    pub settings: FireSettings,
    v: Vec<f64>,
    m: Vec<f64>,
}

impl Fire {
    /// FIRE with the given settings.
    pub fn new(settings: FireSettings) -> Self {
        Self {
            settings,
            v: Vec::new(),
            m: Vec::new(),
        }
    }
}

impl Default for Fire {
    fn default() -> Self {
        Self::new(FireSettings::default())
    }
}

impl NonlinearSolver for Fire {
    fn solve(
        &mut self,
        problem: &dyn Problem,
        system: &mut System,
        x: &mut [f64],
        observer: &mut dyn Observer,
        context: Context<'_>,
    ) -> Outcome {
        let s = self.settings.clone();
        let mut out = Outcome::new(s.max_iterations.min(64));
        if let Err(st) = check_problem(problem, system, x) {
            out.status = st;
            return out;
        }
        if !(s.dt > 0.0 && s.dt_max >= s.dt && s.f_inc > 1.0 && s.f_dec > 0.0 && s.f_dec < 1.0) {
            out.status = Status::InvalidInput(
                "FIRE settings: need dt > 0, dt_max >= dt, f_inc > 1, 0 < f_dec < 1".into(),
            );
            return out;
        }
        let n = x.len();
        let (fs, ls) = scales(problem);
        // Masses from the Hessian diagonal at the start.
        if let Err(e) = system.assemble(problem, x) {
            out.status = status_of(&e);
            return out;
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
        match s.mass {
            FireMass::Unit => {
                self.m.resize(n, 1.0);
                time_unit = 1.0 / kmax.sqrt();
            }
            FireMass::Diagonal => {
                self.m
                    .extend(kd.iter().map(|&k| if k > 1e-12 * kmax { k } else { kmax }))
            }
        }
        self.v.clear();
        self.v.resize(n, 0.0);
        let mut dt = s.dt * time_unit;
        let dt_max = s.dt_max * time_unit;
        let mut alpha = s.alpha_start;
        let mut n_pos = 0usize;
        let mut last_inc = f64::INFINITY;
        let mut rn;
        for it in 0..=s.max_iterations {
            let pi = match system.assemble_gradient(problem, x) {
                Ok(pi) => pi,
                Err(e) => {
                    out.status = status_of(&e);
                    return out;
                }
            };
            rn = system.residual_norm();
            if it % 16 == 0 || out.residual_history.len() < 64 {
                out.residual_history.push(rn);
            }
            out.residual_norm = rn;
            out.energy = pi;
            out.iterations = it;
            observer.on_iteration(&IterationInfo {
                context,
                iteration: it,
                energy: pi,
                residual_norm: rn,
                increment_norm: if it == 0 { 0.0 } else { last_inc },
                step_length: dt,
                shift: 0.0,
            });
            if rn <= s.residual_tol * fs && (it == 0 || last_inc <= s.increment_tol * ls) {
                out.status = Status::Converged;
                out.increment_norm = if it == 0 { 0.0 } else { last_inc };
                return out;
            }
            if it == s.max_iterations {
                break;
            }
            let r = system.residual();
            // F = −r; power P = F·v.
            let p: f64 = r.iter().zip(&self.v).map(|(r, v)| -r * v).sum();
            if p > 0.0 {
                let vn = self
                    .v
                    .iter()
                    .zip(&self.m)
                    .map(|(v, m)| m * v * v)
                    .sum::<f64>()
                    .sqrt();
                let fn_ = r
                    .iter()
                    .zip(&self.m)
                    .map(|(r, m)| r * r / m)
                    .sum::<f64>()
                    .sqrt();
                if fn_ > 0.0 {
                    for i in 0..n {
                        // Mixing in the mass metric: v̂ along M⁻¹F.
                        self.v[i] =
                            (1.0 - alpha) * self.v[i] + alpha * vn * (-r[i] / self.m[i]) / fn_;
                    }
                }
                n_pos += 1;
                if n_pos > s.n_min {
                    dt = (dt * s.f_inc).min(dt_max);
                    alpha *= s.f_alpha;
                }
            } else {
                n_pos = 0;
                dt *= s.f_dec;
                alpha = s.alpha_start;
                self.v.iter_mut().for_each(|v| *v = 0.0);
            }
            let mut inc = 0.0_f64;
            for i in 0..n {
                if system.is_prescribed(i) {
                    self.v[i] = 0.0;
                    continue;
                }
                self.v[i] += dt * (-r[i]) / self.m[i];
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
        "fire"
    }
}
