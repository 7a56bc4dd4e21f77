//! The liquid inside `mikado-rve`'s network problem, on a hand-built periodic mesh of three
//! filaments (horizontal, vertical, diagonal) crossing at one rigid crosslink in a 1 × 1 box:
//! finite-difference checks of the total problem's gradient and Hessian including the liquid
//! block (penalty) or the chain rule through the constraint map (incompressible).

use crate::{AreaConstraint, PenaltyLiquid, ReferenceBox};
use mikado_core::{FilamentId, MacroDof, NodeId, RotationId, Section};
use mikado_network::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
use mikado_rve::{BlockKind, MacroSet, NetworkProblem};
use mikado_solve::Problem;

fn mesh() -> Mesh {
    let s2 = std::f64::consts::SQRT_2;
    let node = |x: f64, y: f64| MeshNode {
        position: [x, y],
        kind: NodeKind::Interior,
    };
    let el = |a: usize, b: usize, f: usize, length: f64, angle: f64, shift: [i32; 2]| MeshElement {
        nodes: [NodeId::new(a), NodeId::new(b)],
        rotations: [RotationId::new(a), RotationId::new(b)],
        filament: FilamentId::new(f),
        segment: None,
        length,
        angle,
        shift,
    };
    let q = std::f64::consts::FRAC_PI_4;
    Mesh {
        box_size: [1.0, 1.0],
        model: BoundaryModel::Periodic,
        crosslinks: CrosslinkKind::Rigid,
        // 0: the crossing; 1, 2, 3: interior nodes of the three filaments.
        nodes: vec![
            node(0.5, 0.5),
            node(0.9, 0.5),
            node(0.5, 0.8),
            node(0.8, 0.8),
        ],
        elements: vec![
            el(0, 1, 0, 0.4, 0.0, [0, 0]),
            el(1, 0, 0, 0.6, 0.0, [1, 0]),
            el(0, 2, 1, 0.3, 2.0 * q, [0, 0]),
            el(2, 0, 1, 0.7, 2.0 * q, [0, 1]),
            el(0, 3, 2, 0.3 * s2, q, [0, 0]),
            el(3, 0, 2, 0.7 * s2, q, [1, 1]),
        ],
        n_rotations: 4,
    }
}

fn section() -> Section {
    Section::new(1.0, 1e-3).unwrap()
}

/// Total energy, gradient and dense Hessian assembled from the blocks.
fn assemble(p: &NetworkProblem, x: &[f64]) -> (f64, Vec<f64>, Vec<Vec<f64>>) {
    let n = p.n_dofs();
    let mut e = 0.0;
    let mut g = vec![0.0; n];
    let mut h = vec![vec![0.0; n]; n];
    for b in 0..p.n_blocks() {
        let dofs = p.block_dofs(b).to_vec();
        let k = dofs.len();
        let mut gl = vec![0.0; k];
        let mut hl = vec![0.0; k * k];
        e += p.eval_block(b, x, Some(&mut gl), Some(&mut hl));
        for (a, &i) in dofs.iter().enumerate() {
            g[i] += gl[a];
            for (c, &j) in dofs.iter().enumerate() {
                h[i][j] += hl[a + k * c];
            }
        }
    }
    (e, g, h)
}

fn energy(p: &NetworkProblem, x: &[f64]) -> f64 {
    (0..p.n_blocks())
        .map(|b| p.eval_block(b, x, None, None))
        .sum()
}

/// A deformed state: small nodal displacements and rotations (deterministic pseudo-random) and
/// the given macro values on the macro unknowns.
fn state(p: &NetworkProblem, q: [f64; 3]) -> Vec<f64> {
    let mut x = p.zero_state();
    for (i, v) in x.iter_mut().enumerate() {
        *v = 0.02 * ((i as f64 * 1.7 + 0.3).sin());
    }
    for d in MacroDof::ALL {
        if let Some(i) = p.macro_unknown(d) {
            x[i] = q[d.index()];
        }
    }
    x
}

/// Central differences with h = 1e-6: truncation h² E'''/6 with E''' ≲ EA/l_min² + c/l³ ≈ 10²
/// here, i.e. ≲ 2e-11; rounding ε|E|/h ≈ 1e-16·1/1e-6 = 1e-10 (the Hessian: ε|g|/h, same). The
/// tolerances 1e-7 (gradient) and 1e-6 (Hessian, in units of EA/L with entries up to ≈ 30) keep
/// a margin of ≥ 100.
fn check_fd(p: &NetworkProblem, x: &[f64]) {
    let (_, g, h) = assemble(p, x);
    let hstep = 1e-6;
    for i in 0..x.len() {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[i] += hstep;
        xm[i] -= hstep;
        let fd = (energy(p, &xp) - energy(p, &xm)) / (2.0 * hstep);
        assert!((fd - g[i]).abs() <= 1e-7, "dE/dx{i}: fd {fd} vs {}", g[i]);
        let (_, gp, _) = assemble(p, &xp);
        let (_, gm, _) = assemble(p, &xm);
        for j in 0..x.len() {
            let fd = (gp[j] - gm[j]) / (2.0 * hstep);
            assert!(
                (fd - h[j][i]).abs() <= 1e-6,
                "H[{j}][{i}]: fd {fd} vs {}",
                h[j][i]
            );
            assert_eq!(h[i][j], h[j][i]);
        }
    }
}

#[test]
fn penalty_liquid_block_in_the_network_problem() {
    let r = ReferenceBox::new(1.0, 1.0).unwrap();
    let liq = PenaltyLiquid::new(10.0, 0.05, r).unwrap();
    let all = MacroSet {
        u1: true,
        u2: true,
        u12: true,
    };
    let p = NetworkProblem::builder(&mesh(), section())
        .macros(all)
        .macro_term(Box::new(liq))
        .build()
        .unwrap();
    assert_eq!(p.n_blocks(), p.n_elements() + 1);
    assert_eq!(p.block_kind(p.n_blocks() - 1), BlockKind::MacroTerm);
    let q = [0.05, -0.03, 0.1];
    let x = state(&p, q);
    check_fd(&p, &x);
    // The liquid's forces enter the conjugate forces, hence the reported total stress.
    let f = p.conjugate_forces(&x);
    let fnet = p.network_conjugate_forces(&x);
    let fl = liq.eval(q).unwrap().grad;
    for i in 0..3 {
        assert!((f[i] - fnet[i] - fl[i]).abs() <= 1e-14 * (1.0 + fl[i].abs()));
    }
    let s = p.stress(&x);
    let sn = p.network_stress(&x);
    let sl = liq.stress(q).unwrap();
    assert!((s.sigma1 - sn.sigma1 - sl.sigma1).abs() <= 1e-13);
    assert!((s.sigma2 - sn.sigma2 - sl.sigma2).abs() <= 1e-13);
    assert_eq!(s.tau, sn.tau);
    assert_eq!(p.energies(&x).macro_term, liq.energy(q));
    // Pure shear at the reference box: the liquid block contributes nothing.
    let x0 = state(&p, [0.0, 0.0, 0.3]);
    let last = p.n_blocks() - 1;
    let k = p.block_dofs(last).len();
    let mut gl = vec![1.0; k];
    assert_eq!(p.eval_block(last, &x0, Some(&mut gl), None), 0.0);
    assert!(gl.iter().all(|&v| v == 0.0));
}

#[test]
fn incompressible_constraint_in_the_network_problem() {
    let r = ReferenceBox::new(1.0, 1.0).unwrap();
    for c in [
        AreaConstraint::eliminate_u2(r),
        AreaConstraint::eliminate_u1(r),
    ] {
        let mut macros = MacroSet {
            u1: true,
            u2: true,
            u12: true,
        };
        macros.set(c.dependent(), false);
        let p = NetworkProblem::builder(&mesh(), section())
            .macros(macros)
            .macro_constraint(c.boxed())
            .build()
            .unwrap();
        assert!(p.macro_unknown(c.dependent()).is_none());
        let mut q = [0.0, 0.0, 0.15];
        q[c.independent().index()] = 0.08;
        let x = state(&p, q);
        let qv = p.macro_values(&x);
        assert_eq!(qv[c.dependent().index()], c.value(0.08).unwrap());
        let [lx, ly] = p.box_size(&x);
        assert!((lx * ly - 1.0).abs() <= 1e-15, "area {}", lx * ly);
        check_fd(&p, &x);
    }
}
