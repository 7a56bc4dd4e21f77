//! Finite-difference checks of every block's gradient and Hessian (element blocks with node,
//! rotation, macro and unit-cell top-plate DOFs; the macro-term block; the chain rule of a
//! macro constraint), and of the conjugate forces F = ∂E/∂Q.
//!
//! Tolerances: central differences with step h have truncation error h²/6·|E'''|. Random
//! crossings make elements as short as ~1e-3 (|E'''| ≲ EA/l² ~ 1e6), so with h = 1e-6 that is
//! ≲ 2e-7 against gradients of order EA·strain/… ≥ 1e-2; rounding is ~1e-16·|g|/h ≲ 1e-7.
//! We accept 1e-5 relative to the largest entry of the block plus 1e-7. For an element block
//! the step is h·min(1, l0), since random crossings can make an element as short as 1e-8.
use mikado_core::MacroDof;
use mikado_network::{CrosslinkKind, Mesh};
use mikado_rve::{
    MacroConstraint, MacroEval, MacroMapValue, MacroSet, MacroState, MacroTerm, NetworkProblem,
};
use mikado_solve::Problem;
use mikado_testkit::*;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const H: f64 = 1e-6;

fn random_state(p: &NetworkProblem, seed: u64, amp: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = p.zero_state();
    for (i, v) in x.iter_mut().enumerate() {
        let scale = match p.dof_map().unknown(i).unwrap() {
            mikado_rve::Unknown::Node(..) | mikado_rve::Unknown::ImageNode(..) => 0.02 * amp,
            mikado_rve::Unknown::Rotation(_) | mikado_rve::Unknown::ImageRotation(..) => 0.3 * amp,
            _ => 0.2 * amp, // macro DOFs
        };
        *v = scale * (2.0 * rng.random::<f64>() - 1.0);
    }
    x
}

fn check_blocks(p: &NetworkProblem, x: &[f64]) -> Result<(), TestCaseError> {
    for b in 0..p.n_blocks() {
        let k = p.block_dofs(b).len();
        prop_assert!(k <= 9, "block {b} has {k} unknowns");
    }
    // Step relative to the element length (random crossings can be 1e-8 apart).
    let step = |b| match p.block_kind(b) {
        mikado_rve::BlockKind::Element(e) => H * p.element_geometry(e).unwrap().length.min(1.0),
        _ => H,
    };
    mikado_testkit::check_blocks(p, x, step, 1e-5, 1e-7).map_err(TestCaseError::fail)
}

/// A smooth test energy on the macro state (not the liquid: any C² function will do).
struct TestTerm;
impl MacroTerm for TestTerm {
    fn eval(&self, s: &MacroState) -> MacroEval {
        let (lx, ly, u12) = (s.lx(), s.ly(), s.q[2]);
        let [lx0, ly0] = s.reference_box;
        // E = a (ln(lx ly/(lx0 ly0)))² + b u12² lx
        let (a, b) = (0.7, 0.3);
        let v = (lx * ly / (lx0 * ly0)).ln();
        let energy = a * v * v + b * u12 * u12 * lx;
        let grad = [
            2.0 * a * v / lx + b * u12 * u12,
            2.0 * a * v / ly,
            2.0 * b * u12 * lx,
        ];
        let hess = [
            [
                2.0 * a * (1.0 - v) / (lx * lx),
                2.0 * a / (lx * ly),
                2.0 * b * u12,
            ],
            [2.0 * a / (lx * ly), 2.0 * a * (1.0 - v) / (ly * ly), 0.0],
            [2.0 * b * u12, 0.0, 2.0 * b * lx],
        ];
        MacroEval { energy, grad, hess }
    }
}

/// Exact incompressibility as a constraint: U2 = lx0 ly0/(lx0 + U1) − ly0.
struct Incompressible([f64; 2]);
impl MacroConstraint for Incompressible {
    fn dependent(&self) -> MacroDof {
        MacroDof::U2
    }
    fn independent(&self) -> MacroDof {
        MacroDof::U1
    }
    fn map(&self, u1: f64) -> MacroMapValue {
        let [lx0, ly0] = self.0;
        let a = lx0 * ly0;
        let lx = lx0 + u1;
        MacroMapValue {
            value: a / lx - ly0,
            d1: -a / (lx * lx),
            d2: 2.0 * a / (lx * lx * lx),
        }
    }
}

fn rve(seed: u64, kind: CrosslinkKind) -> Mesh {
    rve_mesh(7, 1.2, seed, kind, 2)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

    #[test]
    fn rve_blocks_match_finite_differences(seed in 0u64..1000, amp in 0.1f64..1.0) {
        let mesh = rve(seed % 5, CrosslinkKind::Rigid);
        prop_assume!(!mesh.elements.is_empty());
        let p = NetworkProblem::new(&mesh, section(0.05), MacroSet::ALL).unwrap();
        let x = random_state(&p, seed, amp);
        check_blocks(&p, &x)?;
    }

    #[test]
    fn unit_cell_blocks_match_finite_differences(seed in 0u64..1000, amp in 0.1f64..1.0) {
        let mesh = unit_cell_mesh(7, 1.2, seed % 5, CrosslinkKind::Rigid, 2);
        prop_assume!(!mesh.elements.is_empty());
        let set = MacroSet { u1: false, u2: true, u12: true };
        let p = NetworkProblem::new(&mesh, section(0.05), set).unwrap();
        let x = random_state(&p, seed, amp);
        check_blocks(&p, &x)?;
    }

    #[test]
    fn constrained_blocks_and_macro_term_match_finite_differences(
        seed in 0u64..1000, amp in 0.1f64..1.0
    ) {
        let mesh = rve(seed % 5, CrosslinkKind::Hinged);
        prop_assume!(!mesh.elements.is_empty());
        let set = MacroSet { u1: true, u2: false, u12: true };
        let p = NetworkProblem::builder(&mesh, section(0.05))
            .macros(set)
            .macro_constraint(Box::new(Incompressible(mesh.box_size)))
            .macro_term(Box::new(TestTerm))
            .build()
            .unwrap();
        prop_assert!(p.macro_unknown(MacroDof::U2).is_none());
        let x = random_state(&p, seed, amp);
        check_blocks(&p, &x)?;
        // The constraint holds in the reported macro values.
        let q = p.macro_values(&x).unwrap();
        let [lx, ly] = p.box_size(&x).unwrap();
        prop_assert!((lx * ly - mesh.box_size[0] * mesh.box_size[1]).abs() < 1e-12);
        prop_assert!((q[1] - (ly - mesh.box_size[1])).abs() < 1e-15);
    }

    #[test]
    fn penalty_tie_blocks_match_finite_differences(seed in 0u64..1000, amp in 0.1f64..1.0) {
        let tie = mikado_rve::Periodicity::PenaltyTie { stiffness: 50.0 };
        let mesh = rve(seed % 5, CrosslinkKind::Rigid);
        let p = NetworkProblem::builder(&mesh, section(0.05))
            .macros(MacroSet::ALL)
            .periodicity(tie)
            .build()
            .unwrap();
        let wraps = mesh.elements.iter().any(|e| e.shift != [0, 0]);
        prop_assert_eq!(p.n_blocks() > p.n_elements(), wraps);
        let x = random_state(&p, seed, amp);
        check_blocks(&p, &x)?;
        // F = ∂E/∂Q holds in the tie variant too (the ties carry the shifts).
        let f = p.conjugate_forces(&x).unwrap();
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for q in MacroDof::ALL {
            let i = p.macro_unknown(q).unwrap();
            let mut xp = x.clone();
            xp[i] += H;
            let ep = total_energy(&p, &xp);
            xp[i] -= 2.0 * H;
            let em = total_energy(&p, &xp);
            let fd = (ep - em) / (2.0 * H);
            prop_assert!((fd - f[q.index()]).abs() <= 1e-5 * scale + 1e-7);
        }
        let uc = unit_cell_mesh(7, 1.2, seed % 5, CrosslinkKind::Hinged, 2);
        let p = NetworkProblem::builder(&uc, section(0.05))
            .macros(MacroSet { u1: false, u2: true, u12: true })
            .periodicity(tie)
            .build()
            .unwrap();
        let x = random_state(&p, seed, amp);
        check_blocks(&p, &x)?;
    }

    /// F = ∂E/∂Q by central differences of the total energy, with every macro DOF an unknown;
    /// and the same F from a problem where none is an unknown (F does not depend on the roles).
    #[test]
    fn conjugate_forces_are_energy_derivatives(seed in 0u64..1000, amp in 0.1f64..1.0) {
        let mesh = rve(seed % 5, CrosslinkKind::Rigid);
        prop_assume!(!mesh.elements.is_empty());
        let p = NetworkProblem::builder(&mesh, section(0.05))
            .macros(MacroSet::ALL)
            .macro_term(Box::new(TestTerm))
            .build()
            .unwrap();
        let x = random_state(&p, seed, amp);
        let f = p.conjugate_forces(&x).unwrap();
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for q in MacroDof::ALL {
            let i = p.macro_unknown(q).unwrap();
            let mut xp = x.clone();
            xp[i] += H;
            let ep = total_energy(&p, &xp);
            xp[i] -= 2.0 * H;
            let em = total_energy(&p, &xp);
            let fd = (ep - em) / (2.0 * H);
            prop_assert!((fd - f[q.index()]).abs() <= 1e-5 * scale + 1e-7, "{q}: {} vs {fd}", f[q.index()]);
        }
        // Same node state in a problem without macro unknowns, at Q = 0.
        let mut x0 = x.clone();
        for q in MacroDof::ALL {
            x0[p.macro_unknown(q).unwrap()] = 0.0;
        }
        let f_all = p.network_conjugate_forces(&x0).unwrap();
        let p_none = NetworkProblem::new(&mesh, section(0.05), MacroSet::default()).unwrap();
        let n = p_none.dof_map().n_unknowns();
        prop_assert_eq!(n + 3, p.dof_map().n_unknowns());
        let f_none = p_none.network_conjugate_forces(&x0[..n]).unwrap();
        for k in 0..3 {
            prop_assert!((f_all[k] - f_none[k]).abs() <= 1e-12 * (1.0 + f_all[k].abs()));
        }
    }
}

/// The unit cell's top-plate stresses (eq. 4.13, assembled node forces) equal F/lx.
#[test]
fn unit_cell_top_plate_forces_are_the_conjugate_forces() {
    let mesh = unit_cell_mesh(8, 1.2, 3, CrosslinkKind::Rigid, 2);
    let set = MacroSet {
        u1: false,
        u2: true,
        u12: true,
    };
    let p = NetworkProblem::new(&mesh, section(0.05), set).unwrap();
    let x = random_state(&p, 11, 1.0);
    let top = p.top_plate_stress(&x).unwrap().expect("a unit cell");
    let s = p.network_stress(&x).unwrap();
    assert!((top.tau - s.tau).abs() < 1e-12 * (1.0 + s.tau.abs()));
    assert!((top.sigma2 - s.sigma2).abs() < 1e-12 * (1.0 + s.sigma2.abs()));
    // The same from the FD of the energy in U12.
    let i = p.macro_unknown(MacroDof::U12).unwrap();
    let mut xp = x.clone();
    xp[i] += H;
    let ep = total_energy(&p, &xp);
    xp[i] -= 2.0 * H;
    let em = total_energy(&p, &xp);
    let lx = p.box_size(&x).unwrap()[0];
    assert!(((ep - em) / (2.0 * H) / lx - top.tau).abs() < 1e-6 * (1.0 + top.tau.abs()));
}
