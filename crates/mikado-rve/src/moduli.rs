//! Linear (incremental) moduli of a network state straight from the Hessian, with no load
//! stepping: the Schur complement of the tangent on the macro DOFs `Q = [U1, U2, U12]`.
//!
//! With every node DOF and rotation relaxed to stay in equilibrium, the tangent condensed on
//! the macro unknowns is `S = ∂F/∂Q`, the derivative of the conjugate forces `F = ∂E/∂Q`
//! (eq. 4.10b) — one factorisation of the tangent and one solve per macro unknown
//! ([`mikado_solve::System::condensed_stiffness`]). The moduli follow from the stresses of
//! eq. 4.10, `σ1 = F1/ly`, `σ2 = F2/lx`, `τ = F12/lx`, and the strain increments
//! `dε1 = dU1/lx`, `dε2 = dU2/ly`, `dΓ = dU12/ly` at the current box `lx × ly`: with
//! `D = diag(lx, ly, ly)` and the area `A = lx ly`,
//!
//! ```text
//! C = D S D / A,    i.e.  c11 = S11 lx/ly,  c22 = S22 ly/lx,  c66 = S33 ly/lx,
//!                         c12 = S12,        c16 = S13,        c26 = S23 ly/lx,
//! ```
//!
//! in Voigt order (1 = xx, 2 = yy, 6 = the engineering shear Γ), `C = (1/A) ∂²E/∂ε∂ε` for the
//! relaxed energy `E`. At the reference state this is the linear elasticity tensor of the
//! network; at a strained state the incremental one (`c66 = dτ/dΓ` at a fixed box,
//! `c11 = ∂σ1/∂ε1` at fixed `U2`, `U12`, …). The shear modulus is `c66`, at a fixed box
//! (`U1`, `U2` held), as in a simple-shear curve at a fixed box. The 2D bulk modulus is the
//! mean stress per unit area strain under a uniform dilation `ε1 = ε2`,
//! `K = (c11 + c22 + 2 c12)/4` (`= λ + μ` for an isotropic network).
//!
//! Which entries are defined depends on the macro unknowns of the problem: the RVE with all of
//! `U1, U2, U12` gives all of them; the unit cell (thesis §3.1), whose box width is fixed and
//! whose top plate carries `U12` (and `U2` if modelled), gives the shear modulus from the top
//! plate's conjugate force `F12 = Σ_top F1^(i)` (eq. 4.13) and `c22`, `c26` only with `U2`.
//! The others are `None`.
//!
//! **Floppy networks.** A zero-energy mode among the node DOFs and rotations (a part that can
//! move freely) leaves the tangent singular: [`ModuliError::Mechanism`] names the unknown. A
//! network that is floppy *macroscopically* (a hinged square lattice in shear; a hinged network
//! just above percolation in every direction) has a regular tangent but a condensed stiffness
//! `S` that vanishes in some directions of `Q`: the eigenvalues of `S` scaled by its unrelaxed
//! diagonal, `Ŝ = Δ^{-1/2} S Δ^{-1/2}` (`Δ = K_pp` with every node held), are compared with
//! [`ZERO_MODE_TOL`]; each below it is a zero mode, counted in [`Moduli::zero_modes`] and
//! removed from `S`: a network floppy in every direction gets moduli of exactly 0, one floppy
//! in some gets 0 there up to the round-off of the others (1e-16 of them) instead of the
//! round-off of the Schur complement (≈ 1e-13 of the unrelaxed stiffness).
//!
//! Units: `C` in force per length (divide by `EA/L` with [`Moduli::dimensionless`]).

use crate::problem::NetworkProblem;
use mikado_core::MacroDof;
use mikado_solve::{LinearError, LinearSolver, Problem, System, TangentError};
use serde::{Deserialize, Serialize};

/// Relative size below which an eigenvalue of the scaled condensed stiffness
/// `Ŝ = Δ^{-1/2} S Δ^{-1/2}` is a zero mode (see the [module docs](self)): 1e-11. `S` is the
/// difference `K_pp − K_pf K_ff⁻¹ K_fp` of terms of size `Δ` (the stiffness with every node
/// held, hundreds of `EA/L` for these networks), so it is known to about `ε · cond(K_ff)` of
/// `Δ`. Measured: a hinged network floppy in every direction (ρ̄ = 7, 3 L box) gives eigenvalues
/// of at most 2.4e-13; the softest rigid networks give at least 4e-7 at `l_b = 1e-4 L` (the
/// built-in example) and 1e-9 at `l_b = 1e-5 L` with 0.02 L elements (the bending stiffness
/// goes as `l_b²`). The threshold sits 40× above the first and 100× below the last.
pub const ZERO_MODE_TOL: f64 = 1e-11;

/// The linear moduli of a state (see the [module docs](self) for the formulas). Voigt order:
/// 1 = xx, 2 = yy, 6 = shear. `None`: not defined for the macro DOFs of the problem.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Moduli {
    /// `c66 = dτ/dΓ` at a fixed box.
    pub shear_modulus: f64,
    /// `c11 = ∂σ1/∂ε1` (needs `U1`).
    pub c11: Option<f64>,
    /// `c22 = ∂σ2/∂ε2` (needs `U2`).
    pub c22: Option<f64>,
    /// `c12 = ∂σ1/∂ε2 = ∂σ2/∂ε1` (needs `U1` and `U2`).
    pub c12: Option<f64>,
    /// `c16 = ∂σ1/∂Γ = ∂τ/∂ε1` (needs `U1`).
    pub c16: Option<f64>,
    /// `c26 = ∂σ2/∂Γ = ∂τ/∂ε2` (needs `U2`).
    pub c26: Option<f64>,
    /// The 2D bulk modulus `(c11 + c22 + 2 c12)/4` (needs `U1` and `U2`).
    pub bulk_modulus: Option<f64>,
    /// Unknowns of the system that was factorised.
    pub unknowns: usize,
    /// Macroscopic zero modes: combinations of the modelled macro DOFs that cost no energy once
    /// the nodes relax (0 for a rigid network, 1 for a hinged square lattice, as many as there
    /// are modelled macro DOFs for a network floppy in every direction). Their part of the
    /// moduli is removed (see the [module docs](self)).
    pub zero_modes: usize,
}

impl Moduli {
    /// The moduli made dimensionless, `C̄ = C L/EA` (like the stresses, eq. 4.12).
    ///
    /// Errors: [`RveError::InvalidOption`](crate::RveError::InvalidOption) unless
    /// `filament_length` and `ea` are finite and > 0.
    pub fn dimensionless(self, filament_length: f64, ea: f64) -> Result<Moduli, crate::RveError> {
        let s = crate::problem::dimensionless_scale(filament_length, ea)?;
        let f = |v: Option<f64>| v.map(|v| v * s);
        Ok(Moduli {
            shear_modulus: self.shear_modulus * s,
            c11: f(self.c11),
            c22: f(self.c22),
            c12: f(self.c12),
            c16: f(self.c16),
            c26: f(self.c26),
            bulk_modulus: f(self.bulk_modulus),
            unknowns: self.unknowns,
            zero_modes: self.zero_modes,
        })
    }
}

/// Why the moduli of a state could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModuliError {
    /// `U12` is not an unknown of the problem.
    #[error("the moduli need U12 as an unknown of the problem (add it to the MacroSet)")]
    NoShearDof,
    /// The problem eliminates a macro DOF through a constraint.
    #[error(
        "the moduli are defined on independent macro DOFs: build the problem without a macro \
         constraint (the incompressible liquid)"
    )]
    Constrained,
    /// The tangent on the node DOFs and rotations cannot be factorised.
    #[error(
        "the tangent at this state is singular or not positive definite at unknown {equation} \
         ({unknown}): a zero-energy mode (a floppy network, or a floppy part of one) or an \
         unstable state. The linear moduli are not defined there; a network that is floppy \
         as a whole has zero moduli"
    )]
    Mechanism {
        /// The global unknown whose pivot failed.
        equation: usize,
        /// What that unknown stands for.
        unknown: String,
    },
    /// The state does not fit the problem, or is not finite.
    #[error(transparent)]
    State(#[from] crate::RveError),
    /// Another failure of the linear algebra.
    #[error("linear algebra failed: {0}")]
    Solve(String),
}

/// The linear moduli of `problem` at state `x` (an equilibrium state: the reference state,
/// or a converged step), from one factorisation of the tangent with `linear` and one solve per
/// macro unknown. Units: force per length; see the [module docs](self).
pub fn linear_moduli(
    problem: &NetworkProblem,
    x: &[f64],
    linear: Box<dyn LinearSolver>,
) -> Result<Moduli, ModuliError> {
    problem.check_state(x)?;
    let map = problem.dof_map();
    if map.constraint_independent().is_some() {
        return Err(ModuliError::Constrained);
    }
    let idx = MacroDof::ALL.map(|q| problem.macro_unknown(q));
    if idx[2].is_none() {
        return Err(ModuliError::NoShearDof);
    }
    let prescribed: Vec<usize> = idx.iter().flatten().copied().collect();
    let fail = |e: TangentError| match e {
        TangentError::Linear(
            LinearError::NotPositiveDefinite { equation } | LinearError::Singular { equation },
        ) => ModuliError::Mechanism {
            equation,
            unknown: map
                .unknown(equation)
                .map_or_else(|| "?".to_string(), |u| u.to_string()),
        },
        other => ModuliError::Solve(other.to_string()),
    };
    let mut system = System::new(problem, linear).map_err(|e| ModuliError::Solve(e.to_string()))?;
    system
        .set_prescribed(&prescribed)
        .map_err(|e| ModuliError::Solve(e.to_string()))?;
    let cond = system.condensed_stiffness(problem, x, &[]).map_err(fail)?;
    let (stiffness, zero_modes) = without_zero_modes(&cond.stiffness, &cond.unrelaxed_diagonal);
    let m = cond.len();
    let s = |a: usize, b: usize| -> Option<f64> {
        let (ia, ib) = (idx[a]?, idx[b]?);
        let i = cond.dofs.iter().position(|&d| d == ia)?;
        let j = cond.dofs.iter().position(|&d| d == ib)?;
        Some(stiffness[i * m + j])
    };
    let [lx, ly] = problem.box_size(x)?;
    let d = [lx, ly, ly];
    let area = lx * ly;
    let c = |a: usize, b: usize| s(a, b).map(|v| v * d[a] * d[b] / area);
    let shear_modulus = c(2, 2).ok_or(ModuliError::NoShearDof)?;
    let (c11, c22, c12) = (c(0, 0), c(1, 1), c(0, 1));
    let bulk_modulus = match (c11, c22, c12) {
        (Some(a), Some(b), Some(m)) => Some(0.25 * (a + b + 2.0 * m)),
        _ => None,
    };
    Ok(Moduli {
        shear_modulus,
        c11,
        c22,
        c12,
        c16: c(0, 2),
        c26: c(1, 2),
        bulk_modulus,
        unknowns: problem.n_dofs(),
        zero_modes,
    })
}

/// The symmetric `m × m` stiffness `s` (row-major) with its zero modes removed, and their count:
/// the eigenpairs of `Ŝ = Δ^{-1/2} S Δ^{-1/2}` (`Δ = |diag|`, 1 where it is 0) with
/// `|λ| ≤ ZERO_MODE_TOL` are dropped. Without a zero mode `s` is returned unchanged.
fn without_zero_modes(s: &[f64], diag: &[f64]) -> (Vec<f64>, usize) {
    let m = diag.len();
    let root: Vec<f64> = diag
        .iter()
        .map(|d| if *d != 0.0 { d.abs().sqrt() } else { 1.0 })
        .collect();
    let scaled = nalgebra::DMatrix::from_fn(m, m, |i, j| s[i * m + j] / (root[i] * root[j]));
    let eig = nalgebra::SymmetricEigen::new(scaled);
    let zero = eig
        .eigenvalues
        .iter()
        .filter(|l| l.abs() <= ZERO_MODE_TOL)
        .count();
    if zero == 0 {
        return (s.to_vec(), 0);
    }
    let mut out = vec![0.0; m * m];
    for (k, &l) in eig.eigenvalues.iter().enumerate() {
        if l.abs() <= ZERO_MODE_TOL {
            continue;
        }
        let v = eig.eigenvectors.column(k);
        for i in 0..m {
            for j in 0..m {
                out[i * m + j] += l * v[i] * v[j] * root[i] * root[j];
            }
        }
    }
    (out, zero)
}
