//! The straight column shared by the two Euler buckling tests: the mesh, and the critical load
//! of the discrete column by bisection on the loss of positive definiteness of the tangent at the
//! straight equilibrium (`LLᵀ` pivot failure).

use mikado_core::{Dof, NodeId, Section};
use mikado_frame::{Frame, FrameLoads};
use mikado_solve::{FaerLlt, LinearError, System};

/// `EA` of the columns (`EI = 1`, length 1).
pub const EA: f64 = 1e6;

/// A column of length 1 along e1 with `n` elements, node `i` offset laterally by
/// `offset(x_i)` (the imperfection).
pub fn column(n: usize, offset: impl Fn(f64) -> f64) -> Frame {
    let section = Section::new(EA, 1.0).unwrap();
    let mut f = Frame::new();
    for i in 0..=n {
        let x = i as f64 / n as f64;
        f.add_node([x, offset(x)]).unwrap();
    }
    for i in 0..n {
        f.add_element(NodeId::new(i), NodeId::new(i + 1), section)
            .unwrap();
    }
    f.set_scales(1.0, 1.0).unwrap();
    f
}

/// Whether the tangent at the straight equilibrium under the compression `p` (on node `n`) is
/// positive definite on the free unknowns.
fn stable(frame: &Frame, n: usize, p: f64, system: &mut System) -> bool {
    // The straight state: uniform strain −p/EA (no bending, so the bowing term vanishes).
    let mut x = vec![0.0; 3 * (n + 1)];
    for i in 0..=n {
        x[Frame::dof(NodeId::new(i), Dof::Ux)] = -p / EA * frame.node(NodeId::new(i))[0];
    }
    let mut f = vec![0.0; x.len()];
    f[Frame::dof(NodeId::new(n), Dof::Ux)] = -p;
    system.set_external_force(&f).unwrap();
    system.assemble(frame, &x).unwrap();
    // It is an equilibrium: the residual is round-off of EA·strain.
    assert!(system.residual_norm() < 1e-9 * p.max(1.0));
    match system.factorise(0.0) {
        Ok(()) => true,
        // At the critical load itself a pivot vanishes: singular counts as not stable.
        Err(LinearError::NotPositiveDefinite { .. } | LinearError::Singular { .. }) => false,
        Err(e) => panic!("unexpected factorisation failure: {e}"),
    }
}

/// Critical load of the straight `n`-element column under `supports`, bisected to 1e-10
/// relative inside `[0.5, 2] · pcr` (`pcr`: the continuum value, which must bracket it).
pub fn critical_load(n: usize, supports: &FrameLoads, pcr: f64) -> f64 {
    let frame = column(n, |_| 0.0);
    let path = supports.build(&frame).unwrap();
    let prescribed = mikado_solve::LoadPath::prescribed(&path).to_vec();
    let mut system = System::new(&frame, Box::new(FaerLlt::new())).unwrap();
    system.set_prescribed(&prescribed).unwrap();
    let (mut lo, mut hi) = (0.5 * pcr, 2.0 * pcr);
    assert!(stable(&frame, n, lo, &mut system) && !stable(&frame, n, hi, &mut system));
    while hi - lo > 1e-10 * pcr {
        let mid = 0.5 * (lo + hi);
        if stable(&frame, n, mid, &mut system) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
