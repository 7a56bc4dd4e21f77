//! [`Incremental`]: the thesis's incremental scheme (App. A).

use super::*;
use crate::error::LinearError;

/// The thesis's incremental scheme (App. A): one linear solve per load increment, no
/// equilibrium iterations.
///
/// - [`Incremental::new`] (the thesis's scheme): the increment is the tangent response to the
///   load change alone, `K_ff Δx_f = Δf_f − K_fp Δa_p` at the previous state. Inside a
///   [`Stepper`](crate::Stepper) this solve is the tangent predictor, which this solver
///   requests through [`NonlinearSolver::predictor`]; `solve` itself only evaluates and
///   reports the residual left at the new state (the drift, which grows at first order in the
///   step), with status [`Status::NotChecked`] and zero iterations.
/// - [`Incremental::with_correction`]: a single full Newton step `Δx = −K(x)⁻¹ r(x)` from the
///   given state (the previous equilibrium with the new prescribed values), so the current
///   out-of-balance force is removed linearly as well; the residual reported is the one the step
///   started from.
///
/// The tangent of a network whose filaments buckle is indefinite, and the drifted states of
/// this scheme (it never returns to equilibrium) have indefinite tangents well before Newton's
/// iterates would: give the [`System`] an `LDLᵀ` solver ([`FaerLdlt`](crate::FaerLdlt)), not
/// the Cholesky one, which stops at the first negative pivot (the facade does; with `LLᵀ` the
/// built-in example stopped at step 3).
///
/// What the drift does to the stress: the increment moves nodes along the tangent, so a
/// segment that rotates by `θ` is stretched by `≈ θ²/2` and the exact internal force at the new
/// state carries a spurious axial force `≈ EA θ²/2`. In a bending-dominated network the local
/// rotations are many times the applied shear, and these forces can outweigh the linear
/// response by far: on the built-in example (ρ̄ 13, l_b = 1e-3) the first step to Γ = 0.01 gives
/// τ̄ = −6.3e-4 against Newton's 2.54e-5, with a drift of 4.2e-3 EA. This is the scheme's
/// first-order error, not a sign error: with 4, 16, 64, 256 steps to Γ = 0.01 the error in τ̄
/// is 1.2e-4, 3.4e-5, 8.9e-6, 2.2e-6 (÷ ≈ 4 per 4× steps) and the drift 5.2e-4 … 1.3e-5.
#[derive(Debug, Clone, Default)]
pub struct Incremental {
    correction: bool,
    d: Vec<f64>,
}

impl Incremental {
    /// The thesis's scheme (pure incremental; needs the stepper's tangent predictor).
    pub fn new() -> Self {
        Self::default()
    }

    /// One Newton step per increment with the current residual.
    pub fn with_correction() -> Self {
        Self {
            correction: true,
            d: Vec::new(),
        }
    }
}

impl NonlinearSolver for Incremental {
    fn solve(&mut self, task: Task<'_>, x: &mut [f64]) -> Outcome {
        let (problem, system, observer, context) = task.into_parts();
        let mut out = Outcome::new(1);
        if let Err(st) = check_problem(problem, system, x) {
            return out.stop(st);
        }
        self.d.resize(x.len(), 0.0);
        let pi = match evaluate(problem, system, x, self.correction) {
            Ok(pi) => pi,
            Err(st) => return out.stop(st),
        };
        let rn = system.residual_norm();
        out.record(observer, IterationInfo::at(context, 0, pi, rn), true);
        if !self.correction {
            return out.stop(Status::NotChecked);
        }
        out.factorisations = 1;
        match system.factorise(0.0) {
            Ok(()) => {}
            Err(LinearError::NotPositiveDefinite { equation })
            | Err(LinearError::Singular { equation }) => {
                return out.stop(Status::SingularTangent { equation })
            }
            Err(LinearError::NonFinite { .. }) => return out.stop(Status::Diverged),
            Err(e) => return out.stop(Status::InvalidInput(e.to_string())),
        }
        if let Err(e) = system.newton_direction(&mut self.d) {
            return out.stop(Status::InvalidInput(e.to_string()));
        }
        if self.d.iter().any(|v| !v.is_finite()) {
            return out.stop(Status::Diverged);
        }
        for (xi, di) in x.iter_mut().zip(&self.d) {
            *xi += di;
        }
        out.iterations = 1;
        out.increment_norm = inf_norm(&self.d);
        out.status = Status::NotChecked;
        out
    }

    fn name(&self) -> &'static str {
        if self.correction {
            "incremental-corrected"
        } else {
            "incremental"
        }
    }

    fn predictor(&self) -> Option<crate::stepping::Predictor> {
        if self.correction {
            None
        } else {
            Some(crate::stepping::Predictor::Tangent)
        }
    }
}
