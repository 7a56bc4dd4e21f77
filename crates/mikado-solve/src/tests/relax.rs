//! Newton's relaxation of local unknowns (nonlinear elimination, `nonlinear/relax.rs`): the
//! groups it forms, that it moves only local unknowns and never raises the energy, and that a
//! local snap-through costs fewer global iterations with it than without, landing on the same
//! state.

use super::problems::{bits, SnappingArms, SpringChain};
use crate::nonlinear::relax::{Relaxer, ResidualTest};
use crate::{
    Context, FaerLlt, IterationInfo, Newton, NewtonSettings, NonlinearSolver, Observer, Outcome,
    Status, System, Task,
};

/// The arm's equilibrium `z³ − z + κ (z − y) = 0` in the left well (from `z = −1`), by scalar
/// Newton to round-off; `y` below the fold (≈ 3.29 for κ = 0.1).
fn left_arm(kappa: f64, y: f64) -> f64 {
    let mut z = -1.0;
    for _ in 0..100 {
        z -= (z * z * z - z + kappa * (z - y)) / (3.0 * z * z - 1.0 + kappa);
    }
    z
}

/// The residual test of the relaxation tests: 1e-10 of the load, the default floors.
const TEST: ResidualTest = ResidualTest {
    rel: 1e-10,
    abs: 1e-15,
    roundoff: 100.0,
};

struct Energies(Vec<f64>);

impl Observer for Energies {
    fn on_iteration(&mut self, info: &IterationInfo<'_>) {
        self.0.push(info.energy);
    }
}

fn system(p: &SnappingArms) -> System {
    let mut sys = System::new(p, Box::new(FaerLlt::new())).unwrap();
    sys.set_prescribed(&[0]).unwrap();
    sys
}

/// Five arms in their left well at hub position 3, the driver then moved to 4: every arm must
/// snap to its right well.
fn snap(relaxation: bool) -> (Outcome, Vec<f64>, Vec<f64>) {
    let p = SnappingArms::new(5, 1e3, 0.1);
    let mut sys = system(&p);
    let z = left_arm(0.1, 3.0);
    let mut x = vec![4.0, 3.0, z, z, z, z, z];
    let mut newton = Newton::new(NewtonSettings {
        relaxation,
        residual_tol: 1e-10,
        ..Default::default()
    });
    let mut e = Energies(Vec::new());
    let out = newton.solve(Task::new(&p, &mut sys, &mut e, Context::default()), &mut x);
    (out, x, e.0)
}

#[test]
fn a_local_snap_through_takes_fewer_global_iterations_and_lands_on_the_same_state() {
    let (on, x_on, e_on) = snap(true);
    let (off, x_off, _) = snap(false);
    assert_eq!(on.status, Status::Converged, "{on:?}");
    assert_eq!(off.status, Status::Converged, "{off:?}");
    // The only minimum at this load: every arm in its right well.
    for j in 2..7 {
        assert!(x_on[j] > 0.9, "{x_on:?}");
    }
    // Both resolve the state to the residual tolerance 1e-10 of the load (forces of order 1,
    // stiffnesses of order 1 to 1e3): 1e-8 leaves room for the Jacobi scaling.
    for (a, b) in x_on.iter().zip(&x_off) {
        assert!((a - b).abs() < 1e-8, "{x_on:?}\n{x_off:?}");
    }
    assert!(on.local_iterations > 0, "{on:?}");
    assert_eq!(off.local_iterations, 0);
    assert!(
        on.iterations < off.iterations,
        "relaxation {} iterations, without {}",
        on.iterations,
        off.iterations
    );
    // Relaxation and line search only ever lower Π.
    for w in e_on.windows(2) {
        assert!(w[1] <= w[0] + 1e-12 * w[0].abs().max(1.0), "{e_on:?}");
    }
}

#[test]
fn groups_are_the_local_free_unknowns_joined_by_their_blocks() {
    let p = SnappingArms::new(3, 1e3, 0.1);
    let free = [false, true, true, true, true];
    let r = Relaxer::build(
        &p,
        &System::new(&p, Box::new(FaerLlt::new()))
            .unwrap()
            .pattern()
            .clone(),
        &free,
    )
    .expect("three arms are local");
    assert_eq!(r.group_unknowns(), vec![vec![2], vec![3], vec![4]]);
    // An arm that is prescribed is not relaxed; a problem without local unknowns has none.
    let held = [false, true, true, false, true];
    let pattern = System::new(&p, Box::new(FaerLlt::new()))
        .unwrap()
        .pattern()
        .clone();
    let r = Relaxer::build(&p, &pattern, &held).unwrap();
    assert_eq!(r.group_unknowns(), vec![vec![2], vec![4]]);
    // A problem without local unknowns has no groups (its patches still work).
    let chain = SpringChain::new(3, 1.0, 1.0);
    let cp = System::new(&chain, Box::new(FaerLlt::new()))
        .unwrap()
        .pattern()
        .clone();
    let r = Relaxer::build(&chain, &cp, &[false, true, true, true]).unwrap();
    assert!(r.group_unknowns().is_empty());
    assert!(
        Relaxer::build(&chain, &cp, &[false, true]).is_none(),
        "free of the wrong length"
    );
}

/// A hub held by a soft spring (`K = 0.05`) to a driver far from it: the hub is no local
/// unknown, so the groups alone relax the arms against a hub that is out of balance too. Its patch is the hub, the driver's spring and the arms (the driver is prescribed), and
/// one local solve brings all of them to equilibrium at once.
#[test]
fn a_patch_relaxes_a_failing_hub_with_its_arms_and_lowers_the_energy() {
    let p = SnappingArms::new(3, 0.05, 0.1);
    let mut sys = system(&p);
    let z = left_arm(0.1, 3.0);
    let mut x = vec![6.0, 3.0, z, z, z];
    let before = sys.assemble(&p, &x).unwrap();
    let free = [false, true, true, true, true];
    let mut r = Relaxer::build(&p, sys.pattern(), &free).unwrap();
    let stats = r.relax_patches(&p, &sys, &mut x, TEST, 4);
    // One patch: every arm shares the hub's blocks, so no second patch is disjoint from it.
    assert_eq!(stats.moved, 1, "{stats:?}");
    assert!(stats.iterations > 0);
    assert_eq!(x[0], 6.0, "the prescribed driver is held");
    let after = sys.assemble(&p, &x).unwrap();
    assert!(after < before, "{after} !< {before}");
    // Hub and arms in balance (the local test is the global one: residuals of order 1e-10 of
    // unit forces, with diagonals of order 1). Which minimum the local solve finds is not
    // asserted: with the hub this compliant, the arms' left wells pull it back to y ≈ 0.05.
    for (i, g) in sys.gradient().iter().enumerate().skip(1) {
        assert!(g.abs() < 1e-8, "unknown {i}: {g} ({x:?})");
    }
    assert!(
        (x[1] - 3.0).abs() > 0.1,
        "the hub moved with its arms: {x:?}"
    );
    // Nothing fails the test any more: a second pass does nothing.
    let again = r.relax_patches(&p, &sys, &mut x, TEST, 4);
    assert_eq!(again.moved, 0, "{again:?}");
}

/// A seed's patch is built once and kept: passes with the kept patches move the state exactly
/// as passes that build every patch again (the fallback once the cache is full), bit for bit.
#[test]
fn kept_patches_relax_exactly_as_patches_built_at_each_pass() {
    let p = SnappingArms::new(3, 0.05, 0.1);
    let z = left_arm(0.1, 3.0);
    let free = [false, true, true, true, true];
    let run = |cache: bool| {
        let mut sys = system(&p);
        let mut x = vec![6.0, 3.0, z, z, z];
        let r = Relaxer::build(&p, sys.pattern(), &free).unwrap();
        let mut r = if cache { r } else { r.without_patch_cache() };
        let mut moves = Vec::new();
        // The driver steps on between passes, so that the hub fails the test at each pass.
        for k in 0..4 {
            x[0] = 6.0 + 0.5 * k as f64;
            sys.assemble(&p, &x).unwrap();
            let stats = r.relax_patches(&p, &sys, &mut x, TEST, 4);
            moves.push((stats.moved, stats.iterations));
        }
        (x, moves, r.cached_patches())
    };
    let (x_c, moves_c, kept_c) = run(true);
    let (x_u, moves_u, kept_u) = run(false);
    assert!(moves_c.iter().all(|&(m, _)| m == 1), "{moves_c:?}");
    assert_eq!(moves_c, moves_u);
    assert_eq!(bits(&x_c), bits(&x_u));
    assert!(kept_c >= 1, "the hub's patch is kept");
    assert_eq!(kept_u, 0, "nothing is kept without a budget");
}

/// A chain of 2D nodes (unknowns `2j, 2j + 1`) joined by nonlinear springs: both unknowns of a
/// node lie in the same blocks, as the DOFs of a beam network's crosslink do.
struct NodeChain(Vec<[usize; 4]>);

impl crate::Problem for NodeChain {
    fn n_dofs(&self) -> usize {
        2 * (self.0.len() + 1)
    }
    fn n_blocks(&self) -> usize {
        self.0.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.0[b]
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        // E = ½|Δ|² + ¼|Δ|⁴ of the difference Δ of the two nodes, at rest length 0.
        let d = &self.0[b];
        let (dx, dy) = (x[d[2]] - x[d[0]], x[d[3]] - x[d[1]]);
        let q = dx * dx + dy * dy;
        if let Some(g) = g {
            let f = 1.0 + q;
            g.copy_from_slice(&[-f * dx, -f * dy, f * dx, f * dy]);
        }
        if let Some(h) = h {
            let (a, c) = (1.0 + q, 2.0);
            let k = [
                [a + c * dx * dx, c * dx * dy],
                [c * dx * dy, a + c * dy * dy],
            ];
            for (i, row) in [(0, 1.0), (1, 1.0), (2, -1.0), (3, -1.0)] {
                for (j, col) in [(0, 1.0), (1, 1.0), (2, -1.0), (3, -1.0)] {
                    h[i + 4 * j] = row * col * k[i % 2][j % 2];
                }
            }
        }
        0.5 * q + 0.25 * q * q
    }
}

/// The unknowns of one node seed the same patch, which is kept once: after a pass in which
/// every free unknown fails, the relaxer keeps at most one patch per node.
#[test]
fn the_unknowns_of_one_node_share_one_kept_patch() {
    let nodes = 6;
    let p = NodeChain(
        (0..nodes - 1)
            .map(|j| [2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3])
            .collect(),
    );
    let mut sys = System::new(&p, Box::new(FaerLlt::new())).unwrap();
    sys.set_prescribed(&[0, 1]).unwrap();
    let mut x: Vec<f64> = (0..2 * nodes)
        .map(|i| 0.3 * ((i * 7 % 5) as f64 - 2.0))
        .collect();
    x[0] = 0.0;
    x[1] = 0.0;
    sys.assemble(&p, &x).unwrap();
    let mut free = vec![true; 2 * nodes];
    free[0] = false;
    free[1] = false;
    let mut r = Relaxer::build(&p, sys.pattern(), &free).unwrap();
    let stats = r.relax_patches(&p, &sys, &mut x, TEST, 2 * nodes);
    assert!(stats.moved >= 1, "{stats:?}");
    let kept = r.cached_patches();
    assert!(
        (1..nodes).contains(&kept),
        "{kept} patches kept for {} free nodes",
        nodes - 1
    );
}

/// Newton with `settings` (relaxation on, residual tolerance 1e-10) on the arms `p` from the
/// hub at 3 with every arm in its left well and the driver at `driver`: the outcome, the state
/// and the energy of every iterate, after checking that it converged and that the energy never
/// rose.
fn solve_arms(
    p: &SnappingArms,
    driver: f64,
    settings: NewtonSettings,
) -> (Outcome, Vec<f64>, Vec<f64>) {
    let z = left_arm(0.1, 3.0);
    let mut sys = system(p);
    let mut x = vec![driver, 3.0, z, z, z, z, z];
    let mut newton = Newton::new(NewtonSettings {
        relaxation: true,
        residual_tol: 1e-10,
        ..settings
    });
    let mut e = Energies(Vec::new());
    let out = newton.solve(Task::new(p, &mut sys, &mut e, Context::default()), &mut x);
    assert_eq!(
        out.status,
        Status::Converged,
        "{:?}: {out:?}",
        newton.settings
    );
    for w in e.0.windows(2) {
        assert!(w[1] <= w[0] + 1e-12 * w[0].abs().max(1.0), "{:?}", e.0);
    }
    (out, x, e.0)
}

/// Two states resolved to the residual tolerance 1e-10 of [`solve_arms`] (see the snap test
/// above) agree to 1e-8.
fn assert_same_state(a: &[f64], b: &[f64]) {
    for (u, v) in a.iter().zip(b) {
        assert!((u - v).abs() < 1e-8, "{a:?}\n{b:?}");
    }
}

/// Newton with the groups and the patches against the groups alone on the soft hub, from the
/// same start: the same minimum (of several at this load: see above), in fewer global
/// iterations.
#[test]
fn patches_take_fewer_global_iterations_to_the_same_state() {
    let p = SnappingArms::new(5, 0.05, 0.1);
    let run = |patches: usize| {
        solve_arms(
            &p,
            6.0,
            NewtonSettings {
                patches,
                ..Default::default()
            },
        )
    };
    let (with, x_with, _) = run(16);
    let (without, x_without, _) = run(0);
    assert_same_state(&x_with, &x_without);
    assert!(
        with.iterations < without.iterations,
        "patches {} iterations, without {}",
        with.iterations,
        without.iterations
    );
}

/// Relaxing the trial points before the chord corrections too
/// (`NewtonSettings::relax_before_corrections`) is a change of path: the five arms of the stiff
/// hub snap (driver moved from 3 to 4, as in the snap test above; no patches, every failing arm
/// relaxed), and both orders reach the same state with an energy that never rises, by different
/// iterates. Relaxed first, the snapped arms' new forces on the hub enter the corrections of the
/// same trial point, which saves a global iteration here (2 against 3).
#[test]
fn the_relaxation_order_changes_the_path_not_the_state() {
    let p = SnappingArms::new(5, 1e3, 0.1);
    let run = |before: bool| {
        let settings = NewtonSettings {
            relax_before_corrections: before,
            relaxation_threshold: 0.0,
            patches: 0,
            ..Default::default()
        };
        solve_arms(&p, 4.0, settings)
    };
    let (first, x_first, e_first) = run(true);
    let (after, x_after, e_after) = run(false);
    assert_same_state(&x_first, &x_after);
    assert_ne!(e_first, e_after, "the order changed no iterate");
    assert!(
        first.iterations < after.iterations,
        "relaxed first {} iterations, after only {}",
        first.iterations,
        after.iterations
    );
}

#[test]
fn a_relaxation_moves_only_local_unknowns_and_lowers_the_energy() {
    let p = SnappingArms::new(4, 1e3, 0.1);
    let mut sys = system(&p);
    let z = left_arm(0.1, 3.0);
    // Hub past the fold: the arms are out of balance (and their left well is gone).
    let mut x = vec![4.0, 4.0, z, z + 0.3, z, -0.2];
    let before = sys.assemble(&p, &x).unwrap();
    let x0 = x.clone();
    let free = [false, true, true, true, true, true];
    let mut r = Relaxer::build(&p, sys.pattern(), &free).unwrap();
    let stats = r.relax(&p, &sys, &mut x, TEST, 0.0);
    assert_eq!(stats.moved, 4, "{stats:?}");
    assert_eq!(x[0].to_bits(), x0[0].to_bits());
    assert_eq!(x[1].to_bits(), x0[1].to_bits());
    let after = sys.assemble(&p, &x).unwrap();
    assert!(after < before, "{after} !< {before}");
    // Each arm is now in balance with the held hub: z³ − z + κ (z − y) = 0 to the tolerance.
    for &zj in &x[2..] {
        let r = zj * zj * zj - zj + 0.1 * (zj - 4.0);
        assert!(r.abs() < 1e-9, "{x:?}");
        assert!(zj > 0.9);
    }
}

/// The threshold picks the groups: a failing group is relaxed only when one of its unknowns'
/// diagonal correction `|r_i| / |K_ii|` exceeds `threshold · s_i` (its round-off scale), and
/// then to the full test; the others are left, bit for bit, to the global step.
#[test]
fn the_relaxation_threshold_leaves_small_corrections_to_the_global_step() {
    let p = SnappingArms::new(4, 1e3, 0.1);
    let mut sys = system(&p);
    let z = left_arm(0.1, 3.0);
    let x0 = vec![4.0, 4.0, z, z + 0.3, z, -0.2];
    sys.assemble(&p, &x0).unwrap();
    let free = [false, true, true, true, true, true];
    let diag = sys.pattern().diag();
    let corr: Vec<f64> = (2..6)
        .map(|i| {
            sys.residual()[i].abs()
                / (sys.roundoff_scales()[i] * sys.matrix_values()[diag[i]].abs())
        })
        .collect();
    let mut sorted = corr.clone();
    sorted.sort_by(f64::total_cmp);
    // The arms at z, z + 0.3, z, −0.2 have corrections 0.214, 0.241, 0.214, 0.292 (in units of
    // their scale): a threshold between the second and third smallest takes two arms.
    assert!(sorted[1] < sorted[2], "{corr:?}");
    let t = (sorted[1] * sorted[2]).sqrt();
    let mut r = Relaxer::build(&p, sys.pattern(), &free).unwrap();
    let mut x = x0.clone();
    let stats = r.relax(&p, &sys, &mut x, TEST, t);
    assert_eq!(stats.moved, 2, "{stats:?}");
    for (k, i) in (2..6).enumerate() {
        if corr[k] > t {
            // Relaxed to the full test: in balance with the held hub.
            let zj = x[i];
            assert!((zj * zj * zj - zj + 0.1 * (zj - 4.0)).abs() < 1e-9, "{x:?}");
        } else {
            assert_eq!(x[i].to_bits(), x0[i].to_bits(), "arm {k} moved: {x:?}");
        }
    }
    // Above every correction nothing is relaxed; at 0 every failing arm is.
    let mut x = x0.clone();
    assert_eq!(r.relax(&p, &sys, &mut x, TEST, 2.0 * sorted[3]).moved, 0);
    assert_eq!(x, x0);
    assert_eq!(r.relax(&p, &sys, &mut x, TEST, 0.0).moved, 4);
}

/// With parallel evaluation on, the failing groups are relaxed on two threads, each half on its
/// own copy of `x`; groups share no block, so the state, the energies of every iterate and the
/// counts are those of the serial relaxation bit for bit. 400 arms of one unknown each are over
/// the two-thread threshold (256 unknowns), and their arms all snap, so every group relaxes.
#[test]
fn two_thread_relaxation_is_bit_identical_to_serial() {
    let m = 400;
    let run = |parallel: bool| {
        let p = SnappingArms::new(m, 1e3, 0.1);
        let mut sys = system(&p);
        sys.set_parallel(parallel);
        let z = left_arm(0.1, 3.0);
        let mut x = vec![4.0, 3.0];
        x.extend(std::iter::repeat_n(z, m));
        let mut newton = Newton::new(NewtonSettings {
            relaxation: true,
            residual_tol: 1e-10,
            ..Default::default()
        });
        let mut e = Energies(Vec::new());
        let out = newton.solve(Task::new(&p, &mut sys, &mut e, Context::default()), &mut x);
        (out, x, e.0)
    };
    let (serial, x_s, e_s) = run(false);
    let (parallel, x_p, e_p) = run(true);
    assert_eq!(serial.status, Status::Converged, "{serial:?}");
    assert!(serial.local_iterations >= m, "{serial:?}");
    assert!(x_s[2..].iter().all(|&z| z > 0.9), "every arm snapped");
    assert_eq!(serial.iterations, parallel.iterations);
    assert_eq!(serial.local_iterations, parallel.local_iterations);
    assert_eq!(bits(&x_s), bits(&x_p));
    assert_eq!(bits(&e_s), bits(&e_p));
}

#[test]
fn block_reuse_changes_the_cost_not_one_bit_of_the_solve() {
    let m = 40;
    let run = |reuse_blocks: bool| {
        let p = SnappingArms::new(m, 1e3, 0.1);
        let mut sys = system(&p);
        // Every other arm starts in its right well, where the global step leaves it in the
        // linear range (under the relaxation threshold): the relaxation then moves only the
        // snapping arms, and the blocks of the others can be reused.
        let z = left_arm(0.1, 3.0);
        let mut x = vec![4.0, 3.0];
        x.extend((0..m).map(|j| if j % 2 == 0 { z } else { 1.2 }));
        let mut newton = Newton::new(NewtonSettings {
            relaxation: true,
            relaxation_threshold: 1e-2,
            // No patches: one patch around the hub would take in the whole problem.
            patches: 0,
            reuse_blocks,
            residual_tol: 1e-10,
            ..Default::default()
        });
        let mut e = Energies(Vec::new());
        let out = newton.solve(Task::new(&p, &mut sys, &mut e, Context::default()), &mut x);
        // Reuse is scoped to the solve.
        assert!(!sys.assembler_mut().is_reuse());
        (out, x, e.0, sys.assembler_mut().block_counts())
    };
    let (off, x_off, e_off, (eval_off, reused_off)) = run(false);
    let (on, x_on, e_on, (eval_on, reused_on)) = run(true);
    assert_eq!(off.status, Status::Converged, "{off:?}");
    assert_eq!(off.iterations, on.iterations);
    assert_eq!(off.local_iterations, on.local_iterations);
    assert_eq!(bits(&x_off), bits(&x_on));
    assert_eq!(bits(&e_off), bits(&e_on));
    assert_eq!(reused_off, 0);
    assert!(reused_on > 0, "{reused_on} {on:?} {eval_on}");
    assert_eq!(
        eval_on + reused_on,
        eval_off,
        "the same passes, fewer evaluations"
    );
}
