//! Typed errors of the solve crate: bad input at setup ([`SolveError`]) and breakdown of a linear
//! factorisation ([`LinearError`]). Non-convergence is not an error: it is a
//! [`Status`](crate::Status) inside an [`Outcome`](crate::Outcome).

use thiserror::Error;

/// Bad input or an inconsistent problem, detected at a public boundary.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SolveError {
    /// A block names an unknown outside `0..n_dofs`.
    #[error("block {block} names unknown {dof}, but the problem has n_dofs = {n_dofs} (allowed 0..{n_dofs})")]
    DofOutOfRange {
        /// Block index.
        block: usize,
        /// The offending global unknown.
        dof: usize,
        /// Number of unknowns of the problem.
        n_dofs: usize,
    },
    /// A block names the same unknown twice.
    #[error("block {block} names unknown {dof} twice; each unknown may appear once per block")]
    RepeatedDof {
        /// Block index.
        block: usize,
        /// The repeated global unknown.
        dof: usize,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    Length {
        /// Which vector.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// The problem's size changed after the pattern was built.
    #[error("the problem changed size after setup: n_dofs {n_dofs} / n_blocks {n_blocks}, pattern built for {pattern_dofs} / {pattern_blocks}")]
    ProblemChanged {
        /// Current `n_dofs`.
        n_dofs: usize,
        /// Current `n_blocks`.
        n_blocks: usize,
        /// `n_dofs` at setup.
        pattern_dofs: usize,
        /// `n_blocks` at setup.
        pattern_blocks: usize,
    },
    /// A prescribed unknown is out of range or listed twice.
    #[error("prescribed unknown {dof} is invalid: must be in 0..{n_dofs} and listed once")]
    BadPrescribed {
        /// The offending unknown.
        dof: usize,
        /// Number of unknowns.
        n_dofs: usize,
    },
    /// A numerical value is not finite (NaN or infinite).
    #[error("{what} is not finite (NaN or infinite)")]
    NonFinite {
        /// What was not finite.
        what: &'static str,
    },
    /// A setting is outside its allowed range.
    #[error("setting `{name}` = {value:?} is invalid: {allowed}")]
    BadSetting {
        /// Name of the field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A load-step schedule is invalid.
    #[error("invalid schedule: {reason}")]
    BadSchedule {
        /// Why.
        reason: String,
    },
    /// The linear solver failed at setup (symbolic analysis).
    #[error("linear solver setup failed: {0}")]
    Linear(#[from] LinearError),
}

/// `Ok` when `ok`, else [`SolveError::BadSetting`] of `name = value`.
pub(crate) fn check_setting(
    ok: bool,
    name: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<(), SolveError> {
    if ok {
        Ok(())
    } else {
        Err(SolveError::BadSetting {
            name,
            value,
            allowed,
        })
    }
}

/// Breakdown of a linear factorisation or solve. Equation indices are global unknowns
/// (the solver maps fill-reducing permutations back).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LinearError {
    /// A Cholesky (`LLᵀ`) pivot was not positive: the matrix is not positive definite. The
    /// equation is the global unknown whose pivot failed.
    #[error("matrix is not positive definite: the pivot of equation {equation} is not positive")]
    NotPositiveDefinite {
        /// Global unknown at which the pivot failed.
        equation: usize,
    },
    /// A zero pivot in `LDLᵀ`/`LU`: the matrix is (numerically) singular.
    #[error("matrix is singular: zero pivot at equation {equation}")]
    Singular {
        /// Global unknown at which the pivot vanished.
        equation: usize,
    },
    /// `factorise` or `solve` called before `analyse`/`factorise`.
    #[error("linear solver used before {missing}")]
    NotReady {
        /// The missing step: "analyse" or "factorise".
        missing: &'static str,
    },
    /// Values or right-hand side of the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    Length {
        /// Which vector.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// A value passed to the factorisation is NaN or infinite.
    #[error("matrix value {index} is not finite")]
    NonFinite {
        /// Index into the values array.
        index: usize,
    },
    /// An option of the solver is out of range (e.g. the AMD dense-row threshold of
    /// [`FillOrdering::AmdWith`](crate::FillOrdering::AmdWith)).
    #[error("linear solver option {option} = {value:?}: allowed {allowed}")]
    InvalidOption {
        /// The option.
        option: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// Any other failure reported by the backend.
    #[error("linear solver backend failed: {0}")]
    Backend(String),
}

/// `Ok` when `found == expected`, else [`LinearError::Length`] of `what`.
pub(crate) fn check_linear_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), LinearError> {
    if found == expected {
        Ok(())
    } else {
        Err(LinearError::Length {
            what,
            expected,
            found,
        })
    }
}
