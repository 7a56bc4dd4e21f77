//! Unit tests of the liquid cell. Finite-difference tolerances are derived in each test.

mod incompressible;
mod model_problem;
mod penalty;
mod rve;
mod spec;

use crate::ReferenceBox;

/// Central difference of a scalar function of the macro state along DOF `i` with step `h`.
pub(crate) fn central_diff(f: impl Fn([f64; 3]) -> f64, q: [f64; 3], i: usize, h: f64) -> f64 {
    let mut qp = q;
    let mut qm = q;
    qp[i] += h;
    qm[i] -= h;
    (f(qp) - f(qm)) / (2.0 * h)
}

pub(crate) fn square_box() -> ReferenceBox {
    ReferenceBox::new(4.0, 4.0).unwrap()
}
