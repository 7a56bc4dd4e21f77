//! Tests at equilibrium states found with mikado-solve's Newton: the conjugate-force stress
//! equals the virial stress (crate docs: W_yy = σ2, W_yx = W_xy = τ, W_xx = σ1 + U12 τ/ly), the
//! pinned node carries no reaction, free macro DOFs carry no conjugate force, the condensed
//! linear macro stiffness is symmetric and equals the finite-difference slope of the
//! equilibrium reactions, σ̄(Γ) is scale invariant, and the unit cell and the RVE give shear
//! stresses of the same order.
//!
//! Tolerances: Newton converges to ‖r‖_∞ ≤ 1e-7·EA (tighter stalls at round-off, ~1e-16·EA·|x|/l_min, for the
//! shortest elements). The virial identities hold up to exactly (1/A) Σ_n x_n ⊗ r_n, with r_n
//! the residual force on node n; the tests compute that bound from the state
//! ([`residual_bound`]) and accept twice it plus 1e-12 relative.
use mikado_core::{MacroDof, NodeId};
use mikado_network::{BoundaryModel, CrosslinkKind};
use mikado_rve::{Axis, BcSet, Lateral, Loading, MacroSet, NetworkProblem};
use mikado_testkit::*;

const TOL: f64 = 1e-7;

/// (1/A) Σ_n |x_n| |r_n| over the nodes (r_n = ∂E/∂u_n; the pinned node's included): bounds
/// the deviation of the virial stress from the conjugate-force formulas.
fn residual_bound(p: &NetworkProblem, x: &[f64]) -> f64 {
    let f = p.node_forces(x).unwrap();
    let [lx, ly] = p.box_size(x).unwrap();
    let mut s = 0.0;
    for (n, r) in f.iter().enumerate() {
        let pos = p.node_position(x, NodeId::new(n)).unwrap();
        s += pos[0].hypot(pos[1]) * r[0].hypot(r[1]);
    }
    s / (lx * ly)
}

fn max3(a: [f64; 3]) -> f64 {
    a.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

#[test]
fn virial_equals_conjugate_force_stress_at_equilibrium() {
    let mesh = rve_mesh(40, 2.0, 1, CrosslinkKind::Rigid, 2);
    assert!(
        mesh.elements.len() > 50,
        "fixture too small: {}",
        mesh.elements.len()
    );
    let loading = Loading::simple_shear(mesh.box_size, 0.3, 6, BcSet::Fixed).unwrap();
    assert_eq!(loading.macro_set(), MacroSet::SHEAR);
    let p = NetworkProblem::new(&mesh, section(0.02), loading.macro_set()).unwrap();
    let states = solve(&p, &loading, TOL);
    let x = states.last().unwrap();
    let [lx, ly] = p.box_size(x).unwrap();
    let q = p.macro_values(x).unwrap();
    assert!((q[2] / ly - 0.3).abs() < 1e-12);
    let f = p.conjugate_forces(x).unwrap();
    let s = p.stress(x).unwrap();
    let w = p.virial_stress(x).unwrap();
    let scale = s.sigma1.abs().max(s.sigma2.abs()).max(s.tau.abs());
    assert!(
        s.tau > 0.0 && scale > 1e-6,
        "a sheared network resists: {s:?}"
    );
    let tol = 2.0 * residual_bound(&p, x) + 1e-12 * scale;
    assert!(
        tol < 1e-5 * scale,
        "equilibrium too loose for the test: {tol}"
    );
    assert!(
        (w[1][1] - s.sigma2).abs() < tol,
        "W_yy {} vs σ2 {}",
        w[1][1],
        s.sigma2
    );
    assert!(
        (w[1][0] - s.tau).abs() < tol,
        "W_yx {} vs τ {}",
        w[1][0],
        s.tau
    );
    assert!(
        (w[0][1] - s.tau).abs() < tol,
        "W_xy {} vs τ {}",
        w[0][1],
        s.tau
    );
    let wxx = f[0] / ly + q[2] * f[2] / (lx * ly);
    assert!((w[0][0] - wxx).abs() < tol, "W_xx {} vs {}", w[0][0], wxx);
    // σ1 alone is not W_xx under shear (the U12 F12 term is not small here).
    assert!((w[0][0] - s.sigma1).abs() > 1e3 * tol);
    // The pin loads no node.
    let forces = p.node_forces(x).unwrap();
    let pin = p.dof_map().pinned_node().unwrap();
    let fmax = forces
        .iter()
        .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
    let fp = forces[pin.index()];
    // Σ_n r_n = 0 exactly, so the pinned node's reaction is minus the free nodes' residuals.
    let rsum: f64 = forces
        .iter()
        .enumerate()
        .filter(|(n, _)| *n != pin.index())
        .map(|(_, r)| r[0].abs() + r[1].abs())
        .sum();
    // Each free residual component is within the solver tolerance (TOL · EA, EA = 1): the
    // node residuals sum to at most 2 TOL per node.
    let n_nodes = forces.len() as f64;
    assert!(
        rsum <= 2.0 * TOL * n_nodes,
        "residual sum {rsum} over {n_nodes} nodes (largest node force {fmax})"
    );
    assert!(
        fp[0].abs() <= rsum + 1e-12 && fp[1].abs() <= rsum + 1e-12,
        "pinned reaction {fp:?} (residual sum {rsum}, largest node force {fmax})"
    );
}

#[test]
fn free_macro_dofs_carry_no_conjugate_force() {
    let mesh = rve_mesh(40, 2.0, 2, CrosslinkKind::Rigid, 2);
    // Tension along e2 with F1 = 0 (thesis §5.3 without the liquid).
    let loading = Loading::uniaxial(mesh.box_size, Axis::E2, 0.02, 4, Lateral::Free).unwrap();
    let set = loading.macro_set();
    assert_eq!(
        set,
        MacroSet {
            u1: true,
            u2: true,
            u12: false
        }
    );
    let p = NetworkProblem::new(&mesh, section(0.02), set).unwrap();
    let x = solve(&p, &loading, TOL).pop().unwrap();
    let f = p.conjugate_forces(&x).unwrap();
    assert!(f[1] > 0.0, "tension needs a positive F2: {f:?}");
    // Free U1: F1 is its residual, ≤ TOL·EA.
    assert!(f[0].abs() <= TOL, "free U1: F1 = {}", f[0]);
    let st = p.strains(&x).unwrap();
    assert!((st.eps2 - 0.02).abs() < 1e-12, "eps2 = {}", st.eps2);
    assert!(st.eps1 < 0.0, "lateral contraction: eps1 = {}", st.eps1);
    // Virial with U12 = 0: W_xx = σ1 = 0, W_yy = σ2.
    let w = p.virial_stress(&x).unwrap();
    let s = p.stress(&x).unwrap();
    let tol = 2.0 * residual_bound(&p, &x) + 1e-12 * s.sigma2.abs();
    assert!((w[1][1] - s.sigma2).abs() < tol);
    assert!(w[0][0].abs() < tol);
}

/// Condensed linear macro stiffness K_c = K_QQ − K_Qu K_uu⁻¹ K_uQ at Q = 0 (dense, small
/// network): symmetric, positive semi-definite, and equal to the slope dF/dQ of the
/// equilibrium reactions found by the nonlinear solver at Q = δ e_j (δ = 1e-6: the
/// nonlinearity adds O(δ) relative error, the solve 1e-11·EA/(δ K) ≲ 1e-4; we accept 1e-3).
#[test]
fn condensed_macro_stiffness_is_symmetric_and_is_the_reaction_slope() {
    let mesh = rve_mesh(12, 1.5, 4, CrosslinkKind::Rigid, 1);
    let p = NetworkProblem::new(&mesh, section(0.05), MacroSet::ALL).unwrap();
    let n = p.dof_map().n_unknowns();
    let (_, _, h) = dense(&p, &p.zero_state());
    let qi: Vec<usize> = MacroDof::ALL
        .iter()
        .map(|&q| p.macro_unknown(q).unwrap())
        .collect();
    let ui: Vec<usize> = (0..n).filter(|i| !qi.contains(i)).collect();
    let m = ui.len();
    let kuu = nalgebra::DMatrix::from_fn(m, m, |i, j| h[ui[i]][ui[j]]);
    let kuq = nalgebra::DMatrix::from_fn(m, 3, |i, j| h[ui[i]][qi[j]]);
    let kqq = nalgebra::DMatrix::from_fn(3, 3, |i, j| h[qi[i]][qi[j]]);
    let sol = kuu.clone().lu().solve(&kuq).expect("K_uu is regular");
    let kc = &kqq - kuq.transpose() * sol;
    let scale = kc.amax();
    assert!(scale > 0.0);
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (kc[(i, j)] - kc[(j, i)]).abs() < 1e-9 * scale,
                "K_c not symmetric: {kc}"
            );
        }
    }
    let eig = kc.clone().symmetric_eigen().eigenvalues;
    assert!(eig.min() > -1e-9 * scale, "K_c not PSD: {eig}");
    // Slope of the equilibrium reactions.
    let delta = 1e-6;
    for j in 0..3 {
        let mut stage = [mikado_rve::MacroTarget::Hold; 3];
        stage[j] = mikado_rve::MacroTarget::Prescribed(delta);
        let loading = Loading::new(vec![mikado_rve::Stage::new("probe", 1, stage)]).unwrap();
        let x = solve(&p, &loading, 1e-13).pop().unwrap();
        let f = p.conjugate_forces(&x).unwrap();
        for i in 0..3 {
            let slope = f[i] / delta;
            assert!(
                (slope - kc[(i, j)]).abs() < 1e-3 * scale,
                "dF{i}/dQ{j} = {slope} vs K_c = {}",
                kc[(i, j)]
            );
        }
    }
}

/// σ̄ = σL/EA at the same Γ is unchanged when L, lx, ly are scaled by s and EI by s².
#[test]
fn dimensionless_stress_is_scale_invariant() {
    let mesh = rve_mesh(20, 2.0, 5, CrosslinkKind::Rigid, 2);
    let s = 2.5;
    let big = scaled(&mesh, s);
    let sec = section(0.02);
    let sec_big = mikado_core::Section::new(sec.ea, sec.ei * s * s).unwrap();
    let run = |m: &mikado_network::Mesh, sec, l| {
        let loading = Loading::simple_shear(m.box_size, 0.2, 4, BcSet::Fixed).unwrap();
        let p = NetworkProblem::builder(m, sec)
            .macros(loading.macro_set())
            .filament_length(l)
            .build()
            .unwrap();
        let x = solve(&p, &loading, TOL).pop().unwrap();
        (
            p.stress_bar(&x).unwrap(),
            p.energy(&x).unwrap(),
            p.strains(&x).unwrap().gamma,
        )
    };
    let (a, ea, ga) = run(&mesh, sec, 1.0);
    let (b, eb, gb) = run(&big, sec_big, s);
    assert!((ga - gb).abs() < 1e-14);
    let scale = max3([a.sigma1, a.sigma2, a.tau]);
    for (x, y) in [(a.sigma1, b.sigma1), (a.sigma2, b.sigma2), (a.tau, b.tau)] {
        assert!((x - y).abs() < 1e-7 * scale, "σ̄ {x} vs scaled {y}");
    }
    // Energies scale with s (EA·length).
    assert!((eb / ea - s).abs() < 1e-7 * s);
}

/// The unit cell and the RVE on the same filaments give shear stresses of the same order at
/// small Γ (thesis §4.2; the ensemble comparison is `unit_cell_vs_rve_ensemble`).
#[test]
fn unit_cell_and_rve_shear_stress_are_of_the_same_order() {
    let b = 2.0;
    let fils = random_filaments(28, 1.0, [b, b], 9);
    let rve = build_mesh(
        &fils,
        [b, b],
        BoundaryModel::Periodic,
        CrosslinkKind::Rigid,
        2,
    );
    let uc = build_mesh(
        &fils,
        [b, b],
        BoundaryModel::UnitCell,
        CrosslinkKind::Rigid,
        2,
    );
    let loading = Loading::simple_shear([b, b], 0.05, 2, BcSet::Fixed).unwrap();
    let tau = |m: &mikado_network::Mesh| {
        let p = NetworkProblem::new(m, section(0.02), loading.macro_set()).unwrap();
        let x = solve(&p, &loading, TOL).pop().unwrap();
        let s = p.stress_bar(&x).unwrap();
        if let Some(top) = p.top_plate_stress(&x).unwrap() {
            let top = top.dimensionless(1.0, 1.0).unwrap();
            assert!((top.tau - s.tau).abs() < 1e-9 * s.tau.abs());
        }
        s.tau
    };
    let (t_rve, t_uc) = (tau(&rve), tau(&uc));
    assert!(t_rve > 0.0 && t_uc > 0.0, "{t_rve} {t_uc}");
    let ratio = t_uc / t_rve;
    assert!(
        (0.2..5.0).contains(&ratio),
        "τ̄ unit cell {t_uc} vs RVE {t_rve}"
    );
}

/// Exact incompressibility by a macro constraint under shear with F1 = 0: the box area stays
/// lx0·ly0, and the reduced conjugate force F1 + g'(U1) F2 vanishes.
#[test]
fn incompressibility_constraint_with_the_solver() {
    use mikado_rve::{MacroConstraint, MacroMapValue, MacroTarget, Stage};
    struct Inc([f64; 2]);
    impl MacroConstraint for Inc {
        fn dependent(&self) -> MacroDof {
            MacroDof::U2
        }
        fn independent(&self) -> MacroDof {
            MacroDof::U1
        }
        fn map(&self, u1: f64) -> MacroMapValue {
            let a = self.0[0] * self.0[1];
            let lx = self.0[0] + u1;
            MacroMapValue {
                value: a / lx - self.0[1],
                d1: -a / (lx * lx),
                d2: 2.0 * a / (lx * lx * lx),
            }
        }
    }
    let mesh = rve_mesh(40, 2.0, 6, CrosslinkKind::Rigid, 2);
    let loading = Loading::new(vec![Stage::new(
        "shear",
        5,
        [
            MacroTarget::Free,
            MacroTarget::Free,
            MacroTarget::Prescribed(0.4),
        ],
    )])
    .unwrap();
    let p = NetworkProblem::builder(&mesh, section(0.02))
        .macros(MacroSet {
            u1: true,
            u2: false,
            u12: true,
        })
        .macro_constraint(Box::new(Inc(mesh.box_size)))
        .build()
        .unwrap();
    let x = solve(&p, &loading, TOL).pop().unwrap();
    let [lx, ly] = p.box_size(&x).unwrap();
    assert!((lx * ly / 4.0 - 1.0).abs() < 1e-12);
    let f = p.conjugate_forces(&x).unwrap();
    let g1 = -4.0 / (lx * lx);
    assert!((f[0] + g1 * f[1]).abs() <= TOL, "{f:?}");
}

#[test]
fn generated_network_shear_converges_and_satisfies_the_virial_identities() {
    let mesh = generated(
        8.0,
        2.0,
        3,
        BoundaryModel::Periodic,
        CrosslinkKind::Rigid,
        2,
    );
    let loading = Loading::simple_shear(mesh.box_size, 0.2, 4, BcSet::Fixed).unwrap();
    let p = NetworkProblem::new(&mesh, section(1e-2), loading.macro_set()).unwrap();
    // Round-off floor of this mesh's shortest elements is ~1e-8·EA.
    let x = solve(&p, &loading, 1e-7).pop().unwrap();
    let s = p.stress(&x).unwrap();
    let w = p.virial_stress(&x).unwrap();
    let tol = 2.0 * residual_bound(&p, &x) + 1e-12 * s.tau.abs();
    assert!(s.tau > 0.0);
    assert!((w[1][0] - s.tau).abs() < tol);
    assert!((w[1][1] - s.sigma2).abs() < tol);
    let uc = generated(
        8.0,
        2.0,
        3,
        BoundaryModel::UnitCell,
        CrosslinkKind::Rigid,
        2,
    );
    let pu = NetworkProblem::new(&uc, section(1e-2), loading.macro_set()).unwrap();
    let xu = solve(&pu, &loading, 1e-7).pop().unwrap();
    let top = pu.top_plate_stress(&xu).unwrap().expect("a unit cell");
    assert!(top.tau > 0.0);
    let _ = NodeId::new(0);
}

/// The thesis's penalty tie (§3.1) against exact elimination on the unit cell: the shear
/// stress converges as O(1/k) and the drift stays below L/10³. The relative difference is at
/// most of order (element stiffness)/k ≲ EA/(l_min k) (measured 7e-6 at k = 1e4 EA/L and 7e-8 at
/// 1e6 on this mesh); it must drop by ~100× from k = 1e4 to k = 1e6. At k = 1e8 it would be
/// 7e-10, below the round-off of the tie forces (ε |u| k ≈ 4e-9 EA): measured 5e-9. The solves
/// resolve τ to 1e-10 relative (`reaction_tol`), below both differences.
#[test]
fn penalty_tie_converges_to_exact_elimination() {
    use mikado_rve::Periodicity;
    let uc = unit_cell_mesh(40, 2.0, 3, CrosslinkKind::Rigid, 2);
    let loading = Loading::simple_shear(uc.box_size, 0.1, 2, BcSet::Fixed).unwrap();
    let run = |per| {
        let p = NetworkProblem::builder(&uc, section(0.02))
            .macros(loading.macro_set())
            .periodicity(per)
            .build()
            .unwrap();
        let settings = mikado_solve::NewtonSettings {
            reaction_tol: 1e-10,
            ..mikado_solve::NewtonSettings::default()
        };
        let x = solve_with(&p, &loading, settings).pop().unwrap();
        (
            p.stress(&x).unwrap().tau,
            p.check_tie_drift(&x).unwrap(),
            p.energies(&x).unwrap().tie,
        )
    };
    let (exact, d0, t0) = run(Periodicity::Exact);
    assert_eq!((d0, t0), (0.0, 0.0));
    let (k4, d4, _) = run(Periodicity::PenaltyTie { stiffness: 1e4 });
    let (k6, d6, _) = run(Periodicity::PenaltyTie { stiffness: 1e6 });
    let (e4, e6) = ((k4 - exact).abs() / exact, (k6 - exact).abs() / exact);
    assert!(e4 < 1e-2, "k = 1e4: τ {k4} vs exact {exact}");
    assert!(
        e6 < 1e-4 && e6 < e4 / 20.0,
        "k = 1e6: rel. error {e6} (k = 1e4: {e4})"
    );
    assert!(d4 > d6 && d6 < 1e-3, "drifts {d4} {d6}");
}
