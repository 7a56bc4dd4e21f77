//! The liquid inside `mikado-rve`'s network problem, on a hand-built periodic mesh of three
//! filaments (horizontal, vertical, diagonal) crossing at one rigid crosslink in a 1 × 1 box
//! (`mikado_testkit::three_filament_crossing`):
//! finite-difference checks of the total problem's gradient and Hessian including the liquid
//! block (penalty) or the chain rule through the constraint map (incompressible).

use crate::{AreaConstraint, PenaltyLiquid, ReferenceBox};
use mikado_core::{MacroDof, Section};
use mikado_rve::{BlockKind, MacroSet, NetworkProblem};
use mikado_solve::Problem;

fn section() -> Section {
    Section::new(1.0, 1e-3).unwrap()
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
    mikado_testkit::assert_fd_dense(p, x, 1e-6, 1e-7, 1e-6);
    // Block by block too, which also checks that the energy and gradient of each block (the
    // liquid's included) do not depend on whether its Hessian is asked for, bit for bit.
    mikado_testkit::check_blocks(p, x, |_| 1e-6, 1e-6, 1e-6).unwrap();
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
    let p = NetworkProblem::builder(&mikado_testkit::three_filament_crossing(), section())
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
    let f = p.conjugate_forces(&x).unwrap();
    let fnet = p.network_conjugate_forces(&x).unwrap();
    let fl = liq.eval(q).unwrap().grad;
    for i in 0..3 {
        assert!((f[i] - fnet[i] - fl[i]).abs() <= 1e-14 * (1.0 + fl[i].abs()));
    }
    let s = p.stress(&x).unwrap();
    let sn = p.network_stress(&x).unwrap();
    let sl = liq.stress(q).unwrap();
    assert!((s.sigma1 - sn.sigma1 - sl.sigma1).abs() <= 1e-13);
    assert!((s.sigma2 - sn.sigma2 - sl.sigma2).abs() <= 1e-13);
    assert_eq!(s.tau, sn.tau);
    assert_eq!(p.energies(&x).unwrap().macro_term, liq.energy(q));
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
        let p = NetworkProblem::builder(&mikado_testkit::three_filament_crossing(), section())
            .macros(macros)
            .macro_constraint(c.boxed())
            .build()
            .unwrap();
        assert!(p.macro_unknown(c.dependent()).is_none());
        let mut q = [0.0, 0.0, 0.15];
        q[c.independent().index()] = 0.08;
        let x = state(&p, q);
        let qv = p.macro_values(&x).unwrap();
        assert_eq!(qv[c.dependent().index()], c.value(0.08).unwrap());
        let [lx, ly] = p.box_size(&x).unwrap();
        assert!((lx * ly - 1.0).abs() <= 1e-15, "area {}", lx * ly);
        check_fd(&p, &x);
    }
}

/// Runs a loading with mikado-solve's Newton (LDLᵀ, residual tolerance `tol`) from the zero
/// state; the state after every step.
fn solve(p: &NetworkProblem, loading: &mikado_rve::Loading, tol: f64) -> Vec<Vec<f64>> {
    mikado_testkit::solve(p, loading, tol)
}

/// [`solve`], also returning the mean Newton iterations per step and the number of step cuts.
fn solve_counting(
    p: &NetworkProblem,
    loading: &mikado_rve::Loading,
    tol: f64,
) -> (Vec<Vec<f64>>, f64, usize) {
    let run = mikado_testkit::solve_counting(p, loading, mikado_testkit::stepping::settings(tol));
    let mean = run.mean_iterations();
    (run.states, mean, run.cuts)
}

/// Shear with F1 = F2 = 0 (thesis §4.3/§5.2) on the tiny network: exact incompressibility keeps
/// (1 + U1/lx0)(1 + U2/ly0) = 1 to 1e-12 at every step (the test; the map gives a few
/// ulps), the recovered pressure balances both free axes (total σ1 = σ2 = 0 to the Newton
/// tolerance 1e-10 EA over edges of length ≈ 1), and a penalty liquid with k = 1e4 reaches the
/// same pressure and shear stress to O(s/k), s ≲ 1 EA/L the network's box stiffness, i.e.
/// ≈ 1e-4 relative (measured 7.5e-5 for p, 4.5e-5 for τ); checked as ≤ 1e-3.
#[test]
fn free_box_shear_incompressible_and_penalty_agree() {
    use mikado_rve::{BcSet, Loading};
    let m = mikado_testkit::three_filament_crossing();
    let r = ReferenceBox::new(1.0, 1.0).unwrap();
    let loading = Loading::simple_shear(m.box_size, 0.3, 6, BcSet::Free).unwrap();
    let prep = crate::prepare_loading(&loading, r).unwrap();
    let c = prep.constraint.unwrap();
    assert_eq!(c.dependent(), MacroDof::U2);
    let p_inc = NetworkProblem::builder(&m, section())
        .macros(prep.macros)
        .macro_constraint(c.boxed())
        .build()
        .unwrap();
    let states = solve(&p_inc, &prep.loading, 1e-10);
    for x in &states {
        let q = p_inc.macro_values(x).unwrap();
        let e = (1.0 + q[0]) * (1.0 + q[1]) - 1.0;
        assert!(e.abs() <= 1e-12, "area error {e}");
    }
    let x = states.last().unwrap();
    let ls = crate::incompressible_stress(&p_inc, x, prep.axis_bcs[0]).unwrap();
    let total = ls.add_to({
        let s = p_inc.network_stress(x).unwrap();
        [s.sigma1, s.sigma2, s.tau]
    });
    assert!(
        total[0].abs() <= 1e-9 && total[1].abs() <= 1e-9,
        "total {total:?}"
    );

    let k = 1e4;
    let liq = PenaltyLiquid::new(k, 0.0, r).unwrap();
    let p_pen = NetworkProblem::builder(&m, section())
        .macros(loading.macro_set())
        .macro_term(Box::new(liq))
        .build()
        .unwrap();
    let xp = solve(&p_pen, &loading, 1e-10).pop().unwrap();
    let qp = p_pen.macro_values(&xp).unwrap();
    let pp = liq.stress(qp).unwrap().pressure;
    // Total stress on the free axes vanishes with the penalty too.
    let s = p_pen.stress(&xp).unwrap();
    assert!(s.sigma1.abs() <= 1e-9 && s.sigma2.abs() <= 1e-9, "{s:?}");
    assert!(
        ls.pressure.abs() > 1e-6,
        "a pressure to compare: {}",
        ls.pressure
    );
    assert!(
        (pp - ls.pressure).abs() <= 1e-3 * ls.pressure.abs(),
        "p: penalty {pp} vs multiplier {}",
        ls.pressure
    );
    assert!(
        (p_pen.stress(&xp).unwrap().tau - total[2]).abs() <= 1e-3 * total[2].abs(),
        "τ: penalty {} vs incompressible {}",
        p_pen.stress(&xp).unwrap().tau,
        total[2]
    );
}

/// Simple shear at a fixed box gives zero liquid energy (issue 5), at every step.
#[test]
fn fixed_box_shear_has_zero_liquid_energy() {
    use mikado_rve::{BcSet, Loading};
    let m = mikado_testkit::three_filament_crossing();
    let r = ReferenceBox::new(1.0, 1.0).unwrap();
    let liq = PenaltyLiquid::new(crate::THESIS_BULK_MODULUS, 0.0, r).unwrap();
    let loading = Loading::simple_shear(m.box_size, 0.3, 3, BcSet::Fixed).unwrap();
    let p = NetworkProblem::builder(&m, section())
        .macros(loading.macro_set())
        .macro_term(Box::new(liq))
        .build()
        .unwrap();
    for x in solve(&p, &loading, 1e-10) {
        assert_eq!(p.energies(&x).unwrap().macro_term, 0.0);
        assert_eq!(p.stress(&x).unwrap(), p.network_stress(&x).unwrap());
    }
}

/// The thesis's k = 2.15e9 through the real solver (Jacobi scaling + LDLᵀ + Newton with line
/// search) on shear to Γ = 0.5 in 25 steps, for the three BC sets with a free box DOF: every step
/// converges without a cut, and the penalty solution equals the exactly incompressible one to
/// the Newton tolerance (1e-8 EA on a network whose box stiffness is ≳ 1e-2 EA/L: |Δτ| ≲ 1e-6,
/// checked as 1e-6 |τ| + 1e-6). Measured mean Newton iterations per step (Free): 1.7 with the
/// elimination, 2.0 / 2.9 / 5.3 with the penalty at k = 1e4 / 1e6 / 2.15e9 (FreeX, FreeY:
/// 1.4 / 1.4 and 1.4 / 1.6 with elimination / penalty at 2.15e9). The residual
/// tolerance must sit above the penalty's rounding floor (`conditioning`, item 3): at 1e-10 EA
/// the k = 2.15e9 run stalls (line search failure at a residual of ≈ 2e-10 EA, step 6), while the
/// elimination has no such floor.
#[test]
fn thesis_bulk_modulus_converges_through_the_solver() {
    use mikado_rve::{BcSet, Loading};
    let m = mikado_testkit::three_filament_crossing();
    let r = ReferenceBox::new(1.0, 1.0).unwrap();
    for bc in [BcSet::Free, BcSet::FreeX, BcSet::FreeY] {
        let loading = Loading::simple_shear(m.box_size, 0.5, 25, bc).unwrap();
        let prep = crate::prepare_loading(&loading, r).unwrap();
        let p_inc = NetworkProblem::builder(&m, section())
            .macros(prep.macros)
            .macro_constraint(prep.constraint.unwrap().boxed())
            .build()
            .unwrap();
        let (xs, it_inc, cuts) = solve_counting(&p_inc, &prep.loading, 1e-8);
        assert_eq!(cuts, 0);
        let x = xs.last().unwrap();
        let tau_inc = p_inc.network_stress(x).unwrap().tau;

        let liq = PenaltyLiquid::new(crate::THESIS_BULK_MODULUS, 0.0, r).unwrap();
        let p = NetworkProblem::builder(&m, section())
            .macros(loading.macro_set())
            .macro_term(Box::new(liq))
            .build()
            .unwrap();
        let (xs, it_pen, cuts) = solve_counting(&p, &loading, 1e-8);
        assert_eq!(cuts, 0, "{bc:?}");
        assert!(
            it_pen <= 8.0 && it_inc <= 4.0,
            "{bc:?}: iterations {it_pen} / {it_inc}"
        );
        let x = xs.last().unwrap();
        let tau = p.stress(x).unwrap().tau;
        assert!(
            (tau - tau_inc).abs() <= 1e-6 * tau_inc.abs() + 1e-6,
            "{bc:?}: τ penalty {tau} vs incompressible {tau_inc}"
        );
        assert!(crate::area_error(p.macro_values(x).unwrap(), r).abs() <= 1e-8);
    }
}
