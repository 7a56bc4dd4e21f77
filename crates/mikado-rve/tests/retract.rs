//! The rotation-aware retraction of trial points (`Problem::retract`, module docs of
//! `mikado_rve::problem`): it is the weighted least-squares fit of the element chords to their
//! exactly rotated and stretched targets, so
//! - it never increases the fit objective `J = Σ_e |c_e − c*_e|²/l0_e` (the unretracted trial
//!   is a candidate of the fit), and lowers it strictly for a step that turns chords;
//! - it moves only free translational unknowns (rotations and prescribed unknowns keep their
//!   trial values);
//! - it leaves a step that turns no chord (an isotropic affine stretch) alone, to round-off;
//! - it refuses states of the wrong length without touching them.
//!
//! Tolerances: the fit's normal matrix carries a relative diagonal shift of 1e-10 (a free rigid
//! translation of the periodic cell), so "unchanged" means to 1e-9 of the step.
use mikado_network::CrosslinkKind;
use mikado_rve::{MacroSet, NetworkProblem, Unknown};
use mikado_solve::Problem;
use mikado_testkit::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn problem(seed: u64) -> NetworkProblem {
    let mesh = rve_mesh(40, 2.0, seed, CrosslinkKind::Rigid, 2);
    assert!(mesh.elements.len() > 50, "fixture too small");
    NetworkProblem::new(&mesh, section(1e-3), MacroSet::ALL).unwrap()
}

/// Free: everything but the macro DOFs (a fixed box).
fn free_mask(p: &NetworkProblem) -> Vec<bool> {
    (0..p.n_dofs())
        .map(|i| !matches!(p.dof_map().unknown(i), Some(Unknown::Macro(_))))
        .collect()
}

fn random_step(p: &NetworkProblem, seed: u64, amp: f64, free: &[bool]) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..p.n_dofs())
        .map(|i| {
            if !free[i] {
                return 0.0;
            }
            let s = match p.dof_map().unknown(i) {
                Some(Unknown::Rotation(_)) => 0.3,
                _ => 1.0,
            };
            s * amp * (2.0 * rng.random::<f64>() - 1.0)
        })
        .collect()
}

fn chords(p: &NetworkProblem, x: &[f64]) -> Vec<[f64; 2]> {
    (0..p.n_elements())
        .map(|e| p.element_chord(x, mikado_core::ElementId::new(e)).unwrap())
        .collect()
}

/// The fit objective, with the targets written out independently of the crate.
fn objective(p: &NetworkProblem, c0: &[[f64; 2]], ct: &[[f64; 2]], x: &[f64]) -> f64 {
    let c = chords(p, x);
    let mut j = 0.0;
    for e in 0..c.len() {
        let l = c0[e][0].hypot(c0[e][1]);
        let t = [c0[e][0] / l, c0[e][1] / l];
        let n = [-t[1], t[0]];
        let dc = [ct[e][0] - c0[e][0], ct[e][1] - c0[e][1]];
        let dl = t[0] * dc[0] + t[1] * dc[1];
        let dpsi = (n[0] * dc[0] + n[1] * dc[1]) / l;
        let target = [
            (l + dl) * (dpsi.cos() * t[0] + dpsi.sin() * n[0]),
            (l + dl) * (dpsi.cos() * t[1] + dpsi.sin() * n[1]),
        ];
        let l0 = p
            .element_geometry(mikado_core::ElementId::new(e))
            .unwrap()
            .length;
        j += ((c[e][0] - target[0]).powi(2) + (c[e][1] - target[1]).powi(2)) / l0;
    }
    j
}

#[test]
fn retraction_is_a_descent_of_the_chord_fit_and_moves_only_free_translations() {
    for seed in 1..=3u64 {
        let p = problem(seed);
        let free = free_mask(&p);
        let x0 = p.zero_state();
        let d = random_step(&p, 100 + seed, 0.01, &free);
        let xt: Vec<f64> = x0.iter().zip(&d).map(|(a, b)| a + b).collect();
        let c0 = chords(&p, &x0);
        let ct = chords(&p, &xt);
        let mut xr = xt.clone();
        assert!(p.retract(&x0, &mut xr, &free), "seed {seed}: no retraction");
        assert!(xr.iter().all(|v| v.is_finite()));
        let before = objective(&p, &c0, &ct, &xt);
        let after = objective(&p, &c0, &ct, &xr);
        assert!(
            after < 0.5 * before,
            "seed {seed}: the fit objective went {before:e} -> {after:e}"
        );
        for i in 0..p.n_dofs() {
            let moved = xr[i] != xt[i];
            let translation = matches!(p.dof_map().unknown(i), Some(Unknown::Node(..)));
            assert!(
                !moved || (free[i] && translation),
                "seed {seed}: unknown {i} ({:?}) moved",
                p.dof_map().unknown(i)
            );
        }
    }
}

#[test]
fn a_step_that_turns_no_chord_is_left_alone() {
    // An isotropic affine stretch (box and nodes, `d = (1 + ε) d0` for every chord) turns no
    // chord, so every target is the trial chord itself.
    let p = problem(4);
    let free = vec![true; p.n_dofs()];
    let x0 = p.zero_state();
    let eps = 0.05;
    let xt = p.affine_state([eps * 2.0, eps * 2.0, 0.0]).unwrap();
    for e in 0..p.n_elements() {
        let id = mikado_core::ElementId::new(e);
        let (c0, c) = (
            p.element_chord(&x0, id).unwrap(),
            p.element_chord(&xt, id).unwrap(),
        );
        assert!(
            (c[0] - (1.0 + eps) * c0[0]).abs() < 1e-12
                && (c[1] - (1.0 + eps) * c0[1]).abs() < 1e-12
        );
    }
    let mut xr = xt.clone();
    p.retract(&x0, &mut xr, &free);
    for (a, b) in xr.iter().zip(&xt) {
        assert!((a - b).abs() <= 1e-9 * eps, "{a} vs {b}");
    }
}

#[test]
fn wrong_lengths_are_refused_untouched() {
    let p = problem(5);
    let free = free_mask(&p);
    let x0 = p.zero_state();
    let mut short = vec![0.1; p.n_dofs() - 1];
    assert!(!p.retract(&x0, &mut short, &free));
    assert!(short.iter().all(|&v| v == 0.1));
    let mut x = vec![0.1; p.n_dofs()];
    assert!(!p.retract(&x0, &mut x, &free[1..]));
    assert!(!p.retract(&x0[1..], &mut x, &free));
    assert!(x.iter().all(|&v| v == 0.1));
}
