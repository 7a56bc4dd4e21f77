//! The embedding API of issue 12 beyond the contract program (`examples/embedding.rs`, run by
//! `cargo test` too): restore continues bit for bit from any saved state, the load changes at
//! run time, forces and energies read back consistently, and every bad id or value is a typed
//! error.

use mikado::{
    BuildError, CurveRow, LinearSolverKind, MacroDof, Network, NoObserver, NodeId, PredictorKind,
    Simulation, SolverKind, SolverOptions, Stage, StateError, Status,
};
mod common;

use common::tiny;

fn shear(net: Network, steps: usize) -> mikado::SimulationBuilder {
    Simulation::builder(net)
        .bending_length(1e-2)
        .simple_shear(0.2, steps)
}

fn rows(sim: &Simulation) -> Vec<CurveRow> {
    sim.results().rows().cloned().collect()
}

/// Bit for bit: every float of every row (serde_json writes the shortest round-trip text).
fn same_bits(a: &[CurveRow], b: &[CurveRow]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            serde_json::to_string(x).unwrap(),
            serde_json::to_string(y).unwrap()
        );
        assert_eq!(x.tau.to_bits(), y.tau.to_bits());
    }
}

/// From a record's state and from `state()`, with each predictor (the secant ones need the
/// stepper's history, Newton its last shift), the continued run equals the straight one.
#[test]
fn restore_continues_bit_for_bit_with_every_predictor() {
    for predictor in [
        PredictorKind::Tangent,
        PredictorKind::Secant,
        PredictorKind::Auto,
    ] {
        let options = SolverOptions {
            predictor,
            ..SolverOptions::default()
        };
        let build = || {
            let mut s = shear(tiny(3), 6).build().unwrap();
            s.set_solver_options(options).unwrap();
            s
        };
        let mut straight = build();
        straight.run(&mut NoObserver).unwrap();
        let want = rows(&straight);

        let mut sim = build();
        sim.run(&mut NoObserver).unwrap();
        let from_record = sim.results().steps[2].state.clone();
        sim.restore(&from_record).unwrap();
        assert_eq!((sim.steps_done(), sim.results().steps.len()), (3, 3));
        assert_eq!(sim.unknowns(), &from_record.x[..]);
        let mid = sim.state();
        sim.run(&mut NoObserver).unwrap();
        same_bits(&rows(&sim), &want);
        assert_eq!(sim.unknowns(), straight.unknowns());
        // `state()` taken after a restore restores as well, through serde.
        let text = serde_json::to_string(&mid).unwrap();
        sim.restore(&serde_json::from_str(&text).unwrap()).unwrap();
        sim.run(&mut NoObserver).unwrap();
        same_bits(&rows(&sim), &want);
    }
}

/// A failed step, new solver options, then a restore: the run goes on as if nothing had
/// happened; and a state inside a pushed stage restores into that stage.
#[test]
fn restore_after_a_failure_and_inside_a_pushed_stage() {
    let mut straight = shear(tiny(4), 4).build().unwrap();
    straight.run(&mut NoObserver).unwrap();
    straight
        .push_stage(Stage::simple_shear(0.05, 3).named("back"))
        .unwrap();
    straight.run(&mut NoObserver).unwrap();
    let want = rows(&straight);
    assert_eq!(want.len(), 7);
    assert_eq!(want[6].stage, "back");
    // Γ goes back linearly from 0.2 to 0.05 at the fixed box.
    assert!((want[6].gamma - 0.05).abs() < 1e-12);

    let mut sim = shear(tiny(4), 4).build().unwrap();
    sim.step().unwrap();
    sim.step().unwrap();
    let saved = sim.state();
    sim.set_solver_options(SolverOptions {
        max_iterations: 1,
        max_step_cuts: 0,
        tolerance: 1e-15,
        ..SolverOptions::default()
    })
    .unwrap();
    let failure = sim.step().unwrap_err();
    assert_eq!(failure.status, Status::MaxIterations);
    assert_eq!(failure.reason(), Status::MaxIterations.to_string());
    sim.set_solver_options(SolverOptions::default()).unwrap();
    sim.restore(&saved).unwrap();
    sim.run(&mut NoObserver).unwrap();
    sim.push_stage(Stage::simple_shear(0.05, 3).named("back"))
        .unwrap();
    sim.step().unwrap();
    let in_back = sim.state();
    assert_eq!((in_back.stage, in_back.stage_step), (1, 1));
    sim.run(&mut NoObserver).unwrap();
    same_bits(&rows(&sim), &want);
    sim.restore(&in_back).unwrap();
    assert_eq!(sim.results().steps.len(), 5);
    sim.run(&mut NoObserver).unwrap();
    same_bits(&rows(&sim), &want);
}

#[test]
fn restore_refuses_what_it_cannot_continue_and_changes_nothing() {
    let mut sim = shear(tiny(3), 4).keep_states(false).build().unwrap();
    sim.step().unwrap();
    sim.step().unwrap();
    let record = sim.results().steps[1].state.clone();
    assert!(record.x.is_empty() && record.memory.is_none());
    assert_eq!(sim.restore(&record), Err(StateError::NoMemory));
    let good = sim.state();
    let mut short = good.clone();
    short.x.pop();
    assert!(matches!(
        sim.restore(&short),
        Err(StateError::Length { .. })
    ));
    let mut nan = good.clone();
    nan.x[0] = f64::NAN;
    assert!(matches!(
        sim.restore(&nan),
        Err(StateError::NonFinite { index: 0, .. })
    ));
    let mut elsewhere = good.clone();
    elsewhere.stage = 5;
    assert!(matches!(
        sim.restore(&elsewhere),
        Err(StateError::NoSuchStep { stage: 5, .. })
    ));
    let mut too_far = good.clone();
    too_far.stage_step = 9;
    assert!(matches!(
        sim.restore(&too_far),
        Err(StateError::NoSuchStep { stage_step: 9, .. })
    ));
    assert_eq!(sim.state(), good, "a refused restore changes nothing");
}

/// Only curve rows: the same rows as a run that keeps its states.
#[test]
fn keeping_only_curve_rows_gives_the_same_curve() {
    let mut full = shear(tiny(5), 3).build().unwrap();
    full.run(&mut NoObserver).unwrap();
    let mut lean = shear(tiny(5), 3).keep_states(false).build().unwrap();
    lean.run(&mut NoObserver).unwrap();
    same_bits(&rows(&lean), &rows(&full));
    assert!(lean.results().steps.iter().all(|r| r.state.x.is_empty()));
    assert!(full
        .results()
        .steps
        .iter()
        .all(|r| r.state.x.len() == full.n_unknowns()));
}

#[test]
fn push_stage_is_checked_against_the_built_problem() {
    let mut sim = shear(tiny(3), 2).build().unwrap();
    sim.run(&mut NoObserver).unwrap();
    assert!(sim.is_finished());
    // The box sizes are no unknowns of a fixed-box shear: tension cannot be added.
    let e = sim
        .push_stage(Stage::uniaxial(mikado::Axis::E1, 0.1, 2))
        .unwrap_err();
    assert!(
        matches!(
            e,
            BuildError::StageNeedsUnknown {
                stage: 1,
                dof: MacroDof::U1,
                ..
            }
        ),
        "{e}"
    );
    assert!(matches!(
        sim.push_stage(Stage::hold("none", 0)).unwrap_err(),
        BuildError::ZeroSteps { stage: 1, .. }
    ));
    assert_eq!(sim.config().stages.len(), 1, "a refused stage is not added");
    sim.push_stage(Stage::hold("rest", 2)).unwrap();
    assert!(!sim.is_finished());
    sim.run(&mut NoObserver).unwrap();
    let last = sim.results().last().unwrap().row.clone();
    assert_eq!((last.stage.as_str(), last.step), ("rest", 4));
    // Held: Γ stays where the shear left it (round-off of U12/ly only).
    assert!((last.gamma - 0.2).abs() < 1e-12);
    // A prescribed macro DOF cannot be set by hand: its load path sets it.
    assert_eq!(
        sim.set_macro_dof(MacroDof::U12, 0.3),
        Err(StateError::Prescribed(MacroDof::U12))
    );
}

#[test]
fn nodal_forces_are_checked_and_push_the_node_along() {
    let mut sim = shear(tiny(3), 2).build().unwrap();
    sim.run(&mut NoObserver).unwrap();
    let n_nodes = sim.mesh().nodes.len();
    let out = NodeId::new(n_nodes);
    assert!(!sim.is_free_node(out));
    assert_eq!(sim.node_position(out), None);
    assert_eq!(sim.node_displacement(out), None);
    assert_eq!(
        sim.set_nodal_force(out, [1.0, 0.0]),
        Err(StateError::NodeOutOfRange { node: out, n_nodes })
    );
    let pinned = sim.problem().dof_map().pinned_node().unwrap();
    assert!(!sim.is_free_node(pinned));
    assert_eq!(
        sim.set_nodal_force(pinned, [1.0, 0.0]),
        Err(StateError::NotFree(pinned))
    );
    let node = (0..n_nodes)
        .map(NodeId::new)
        .find(|&n| sim.is_free_node(n))
        .unwrap();
    assert!(matches!(
        sim.set_nodal_force(node, [f64::NAN, 0.0]),
        Err(StateError::NonFiniteForce { .. })
    ));
    assert!(sim.nodal_forces().is_empty());
    // Position = reference position + displacement.
    let x0 = sim.mesh().nodes[node.index()].position;
    let u = sim.node_displacement(node).unwrap();
    let p = sim.node_position(node).unwrap();
    assert_eq!(p, [x0[0] + u[0], x0[1] + u[1]]);

    let saved = sim.state();
    let e0 = sim.energy_split();
    let force = [3e-5, -2e-5];
    sim.set_nodal_force(node, force).unwrap();
    assert_eq!(sim.nodal_forces(), &[(node, force)]);
    sim.push_stage(Stage::hold("motor", 1)).unwrap();
    sim.step().unwrap();
    let after = sim.node_position(node).unwrap();
    let du = [after[0] - p[0], after[1] - p[1]];
    // A dead load does positive work on its node, and from an equilibrium the stored energy
    // grows (by ½ Δuᵀ K Δu to second order).
    assert!(du[0] * force[0] + du[1] * force[1] > 0.0, "{du:?}");
    let e1 = sim.energy_split();
    assert!(e1.stretch + e1.bend > e0.stretch + e0.bend);
    // Restoring the state from before the force takes the force away too.
    sim.restore(&saved).unwrap();
    assert!(sim.nodal_forces().is_empty());
    // And [0, 0] removes a force.
    sim.set_nodal_force(node, force).unwrap();
    sim.set_nodal_force(node, [0.0, 0.0]).unwrap();
    assert!(sim.nodal_forces().is_empty());
}

/// The forces read back make up the energies: stretching `Σ ½ (N/EA)² l0/L` and bending
/// `Σ ½ (M_a φ_a + M_b φ_b)/(EA L)`. Tolerance 1e-12 relative: sums of ~10³ positive terms,
/// each with a few ε of rounding (≤ 10³ · 2.2e-16 ≈ 2e-13).
#[test]
fn element_forces_make_up_the_energy_split() {
    let mut sim = shear(tiny(6), 3).build().unwrap();
    sim.run(&mut NoObserver).unwrap();
    let forces = sim.element_forces();
    let l = sim.filament_length();
    let (mut stretch, mut bend) = (0.0, 0.0);
    for (k, f) in forces.iter().enumerate() {
        assert_eq!(f.element.index(), k);
        let l0 = sim.mesh().elements[k].length;
        stretch += 0.5 * f.axial * f.axial * l0 / l;
        let local = sim
            .problem()
            .element_local(sim.unknowns(), f.element)
            .unwrap();
        bend += 0.5 * (f.moment_a * local.phi_a + f.moment_b * local.phi_b);
    }
    let e = sim.energy_split();
    assert!(((stretch - e.stretch) / e.stretch).abs() < 1e-12);
    assert!(((bend - e.bend) / e.bend).abs() < 1e-12);
    assert_eq!(e.liquid, 0.0);
    let row = &sim.results().last().unwrap().row;
    assert_eq!(
        (e.stretch, e.bend, e.liquid),
        (row.energy_stretch, row.energy_bend, row.energy_liquid)
    );
}

#[test]
fn solver_options_and_bad_values_are_typed() {
    // FIRE's tangent masses need a Cholesky factorisation.
    let e = shear(tiny(3), 2)
        .solver(SolverKind::Fire)
        .linear_solver(LinearSolverKind::Ldlt)
        .build()
        .unwrap_err();
    assert!(matches!(e, BuildError::LinearSolver { .. }), "{e}");
    // Issue 12: bending_length(-1) once gave EI = 1.
    for lb in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
        let e = shear(tiny(3), 2).bending_length(lb).build().unwrap_err();
        assert!(
            matches!(
                e,
                BuildError::Stiffness {
                    field: "bending_length",
                    ..
                }
            ),
            "{e}"
        );
    }
    assert!(mikado::Material::from_bending_length(1.0, -1.0).ei < 0.0);
    // Old solver options (before linear_solver, globalisation, parallel_assembly) still load.
    let old = r#"{"kind":"Newton","tolerance":1e-6,"max_iterations":200,"max_step_cuts":6}"#;
    let old: SolverOptions = serde_json::from_str(&old.replace("Newton", "newton")).unwrap();
    assert_eq!(old, SolverOptions::default());
    // dodf with no bins.
    let sim = shear(tiny(3), 2).build().unwrap();
    assert_eq!(sim.dodf(sim.unknowns(), 0), Err(StateError::ZeroBins));
}

/// A network that does not percolate reports its pruning.
#[test]
fn a_network_without_a_load_bearing_part_carries_its_pruning_report() {
    let net = Network::from_filaments(
        [4.0, 4.0],
        vec![
            mikado::FilamentSpec::new(1.0, 1.0, 0.2, 1.0),
            mikado::FilamentSpec::new(1.0, 1.0, 1.4, 1.0),
        ],
    )
    .unwrap();
    let e = shear(net, 2).build().unwrap_err();
    match e {
        BuildError::NotLoadBearing { report } => {
            assert_eq!(report.kept_pieces, 0);
            assert!((report.total_length - 2.0).abs() < 1e-12);
            assert!(!report.steps.is_empty());
        }
        e => panic!("{e}"),
    }
}

/// The new `[solver]` keys of a scene reach the solver options; old scenes stay valid.
#[test]
fn scene_solver_keys_reach_the_options() {
    let text = r#"
[network]
density = 13.0

[[stages]]
steps = 2
gamma = 0.1

[solver]
linear_solver = "ldlt"
globalisation = "TrustRegion"
parallel_assembly = true
"#;
    let c = mikado::Scene::from_toml_str(text, "t.toml")
        .unwrap()
        .config()
        .unwrap();
    assert_eq!(c.solver.linear_solver, Some(LinearSolverKind::Ldlt));
    assert_eq!(c.solver.globalisation, mikado::Globalisation::TrustRegion);
    assert!(c.solver.parallel_assembly);
    let old = text.split("[solver]").next().unwrap();
    let c = mikado::Scene::from_toml_str(old, "t.toml")
        .unwrap()
        .config()
        .unwrap();
    assert_eq!(c.solver, SolverOptions::default());
    assert_eq!(c.solver.effective_linear_solver(), LinearSolverKind::Llt);
    let bad = format!("{old}[solver]\nlinear_solver = \"lu\"\n");
    assert!(mikado::Scene::from_toml_str(&bad, "t.toml").is_err());
}

/// Parallel assembly and the trust region run the same shear. Parallel: bit-identical (the
/// blocks are scattered in a fixed order). Trust region: the same equilibrium; each converged τ̄
/// is resolved to 1e-7 relative by the reaction test (README, "What converged means"), so 1e-6
/// leaves a margin of 5 for the two solves.
#[test]
fn parallel_assembly_and_trust_region_are_solver_options() {
    let mut serial = shear(tiny(3), 3).build().unwrap();
    serial.run(&mut NoObserver).unwrap();
    let mut parallel = shear(tiny(3), 3).parallel_assembly(true).build().unwrap();
    parallel.run(&mut NoObserver).unwrap();
    same_bits(&rows(&parallel), &rows(&serial));
    let mut tr = shear(tiny(3), 3)
        .globalisation(mikado::Globalisation::TrustRegion)
        .build()
        .unwrap();
    tr.run(&mut NoObserver).unwrap();
    let (a, b) = (
        serial.results().last().unwrap().row.tau,
        tr.results().last().unwrap().row.tau,
    );
    assert!(((a - b) / a).abs() < 1e-6, "{a} {b}");
}

/// Build errors wrap the lower crates' typed errors (`#[from]`), reachable through `source()`.
#[test]
fn build_errors_wrap_the_crates_errors() {
    use std::error::Error;
    let empty = Network::from_filaments([3.0, 3.0], vec![]).unwrap();
    assert!(matches!(
        shear(empty, 2).build().unwrap_err(),
        BuildError::NoFilaments
    ));
    let mut edited = tiny(3);
    edited.filaments[0].length = -1.0;
    let e = shear(edited, 2).build().unwrap_err();
    match &e {
        BuildError::Network(inner) => {
            assert!(matches!(inner, mikado::NetworkError::InvalidValue { .. }));
            assert!(e.source().is_some());
        }
        e => panic!("{e}"),
    }
}

/// With an incompressible liquid a pushed stage must free the box DOF that was eliminated at
/// build (the area constraint is built once).
#[test]
fn a_pushed_stage_keeps_the_incompressible_elimination() {
    use mikado::{BcSet, Liquid};
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .stage(Stage::simple_shear(0.05, 2).bc(BcSet::FreeX))
        .liquid(Liquid::Incompressible { diameter: 1e-3 })
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let e = sim
        .push_stage(Stage::simple_shear(0.0, 1).bc(BcSet::FreeY))
        .unwrap_err();
    assert!(
        matches!(
            e,
            BuildError::IncompressibleDependent {
                stage: 1,
                eliminated: MacroDof::U1,
                wanted: MacroDof::U2,
                ..
            }
        ),
        "{e}"
    );
    sim.push_stage(Stage::simple_shear(0.0, 2).bc(BcSet::FreeX).named("back"))
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let [u1, u2, _] = sim.macro_dofs();
    let [lx0, ly0] = sim.mesh().box_size;
    // The area is kept to round-off through the pushed stage too.
    assert!(((lx0 + u1) * (ly0 + u2) / (lx0 * ly0) - 1.0).abs() < 1e-12);
    assert_eq!(sim.results().last().unwrap().row.stage, "back");
}

/// `Simulation::dodf` is `mikado-post`'s count-weighted DODF normalised as thesis eq. 6.3
/// (`Σ_{[0, 2π)} D Δφ = 1`, so `Σ_{[0, π)} D Δφ = ½`), and each bin is a whole number of
/// elements, `D_k · 2 N Δφ = n_k`.
#[test]
fn dodf_is_normalised_as_eq_6_3_over_whole_elements() {
    let mut sim = shear(tiny(3), 2).build().unwrap();
    sim.run(&mut NoObserver).unwrap();
    let bins = 12;
    let d = sim.dodf(sim.unknowns(), bins).unwrap();
    let dphi = std::f64::consts::PI / bins as f64;
    let n = sim.mesh().elements.len() as f64;
    // Tolerance: a sum of 12 terms, each a few ulps off; 1e-12 is far above that round-off.
    let half: f64 = d.iter().map(|v| v * dphi).sum();
    assert!((half - 0.5).abs() < 1e-12, "Σ D Δφ over [0, π) = {half}");
    for (k, v) in d.iter().enumerate() {
        let count = v * 2.0 * n * dphi;
        assert!(
            (count - count.round()).abs() < 1e-9,
            "bin {k}: {count} elements"
        );
    }
    // A state of the wrong length is a typed error, not a panic.
    assert!(matches!(
        sim.dodf(&[0.0], bins),
        Err(StateError::Length { got: 1, .. })
    ));
}

/// The incompressible liquid is planned by `mikado_liquid::prepare_loading`: with both box DOFs
/// force-free its pressure is the least-squares multiplier, so both total normal stresses vanish
/// to the equilibrium residual; a stage that drives one box DOF and holds the other would change
/// the area and is a typed error; and a pushed stage that frees the box needs the constraint built.
#[test]
fn the_incompressible_liquid_is_planned_by_the_liquid_crate() {
    use mikado::{BcSet, Liquid};
    let liquid = Liquid::Incompressible { diameter: 1e-3 };
    let mut sim = shear(tiny(3), 2)
        .config(mikado::Config::default())
        .bending_length(1e-2)
        .stage(Stage::simple_shear(0.1, 2).bc(BcSet::Free))
        .liquid(liquid)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    for row in rows(&sim) {
        // σ_i = F_i/l · L/EA and the residual is the norm of all F/EA; the box edges are 2.5 L,
        // so |σ_i| ≤ residual/2.5 for a force-free box DOF; 1 × residual leaves round-off room.
        for s in [row.sigma1, row.sigma2] {
            assert!(s.abs() <= row.residual, "{s} vs residual {}", row.residual);
        }
        assert!(row.tau > 0.0);
    }
    // Drive U1, hold U2: the area changes, which no elimination can follow.
    let e = shear(tiny(3), 2)
        .config(mikado::Config::default())
        .stage(Stage::hold("stretch", 2).target(MacroDof::U1, 0.01))
        .liquid(liquid)
        .build()
        .unwrap_err();
    assert!(
        matches!(
            e,
            BuildError::LiquidSetup(mikado::LiquidError::HeldAndDriven { stage: 0 })
        ),
        "{e}"
    );
    // Built with a fixed box only, no box DOF is eliminated: a stage freeing the box is refused.
    let mut fixed = shear(tiny(3), 1).liquid(liquid).build().unwrap();
    let e = fixed
        .push_stage(Stage::simple_shear(0.2, 1).bc(BcSet::Free))
        .unwrap_err();
    assert!(
        matches!(e, BuildError::StageNeedsUnknown { stage: 1, .. }),
        "{e}"
    );
}

/// The chord-rotation branch of every element follows the converged states: each step stores
/// the elements' mean local end rotations as their hints, and restore puts back the hints of
/// the state it restores (so the continued step picks the same branches bit for bit).
#[test]
fn branch_hints_follow_the_converged_states_and_are_restored() {
    let mut sim = shear(tiny(1), 4).build().unwrap();
    let n_el = sim.mesh().elements.len();
    let mean_local = |sim: &Simulation| -> Vec<f64> {
        (0..n_el)
            .map(|e| {
                let l = sim
                    .problem()
                    .element_local(sim.unknowns(), mikado::ElementId::new(e))
                    .unwrap();
                0.5 * (l.phi_a + l.phi_b)
            })
            .collect()
    };
    sim.step().unwrap();
    let first = sim.state();
    let hints = first.memory.as_ref().unwrap().branches.clone();
    assert_eq!(hints.len(), n_el);
    // The hints are this state's mean local rotations, exactly (not the reference's zeros:
    // sheared elements bend).
    let means = mean_local(&sim);
    assert!(hints.iter().zip(&means).all(|(h, m)| *h == Some(*m)));
    assert!(means.iter().any(|m| *m != 0.0));
    sim.step().unwrap();
    let second = sim.state().memory.unwrap().branches;
    assert_ne!(second, hints, "a converged step moves the hints");
    sim.restore(&first).unwrap();
    assert_eq!(sim.problem().branches(), hints);
}

/// The readers that cannot fail (`macro_dofs`, `energy_split`, `element_forces`,
/// `network_stress`, `max_local_rotation`, `deformed_state`) return what was read from the
/// state when it last changed; after build, a step, `set_unknowns`, `set_macro_dof` and
/// `restore` they must equal, bit for bit, a fresh read of `unknowns()` through the problem.
#[test]
fn readers_follow_every_change_of_the_state() {
    use mikado::BcSet;
    fn fresh_read_matches(sim: &Simulation, when: &str) {
        let p = sim.problem();
        let x = sim.unknowns();
        let (ea, l) = (sim.config().material.ea, sim.filament_length());
        assert_eq!(sim.macro_dofs(), p.macro_values(x).unwrap(), "{when}");
        let en = p.energies(x).unwrap();
        let scale = 1.0 / (ea * l);
        let e = sim.energy_split();
        assert_eq!(
            [e.stretch, e.bend, e.liquid],
            [en.stretch * scale, en.bend * scale, en.macro_term * scale],
            "{when}"
        );
        for f in sim.element_forces() {
            let b = p.element_local(x, f.element).unwrap();
            assert_eq!(f.axial, b.axial_force / ea, "{when}");
            assert_eq!(f.moment_a, b.moment_a / (ea * l), "{when}");
        }
        let s = p.network_stress(x).unwrap().dimensionless(l, ea).unwrap();
        assert_eq!(sim.network_stress(), [s.sigma1, s.sigma2, s.tau], "{when}");
        assert_eq!(
            sim.max_local_rotation(),
            p.max_local_rotation(x).unwrap().0,
            "{when}"
        );
        assert_eq!(
            sim.deformed_state(),
            sim.deformed_state_at(x).unwrap(),
            "{when}"
        );
    }
    let mut sim = Simulation::builder(tiny(4))
        .bending_length(1e-2)
        .stage(Stage::simple_shear(0.1, 3).bc(BcSet::Free))
        .build()
        .unwrap();
    fresh_read_matches(&sim, "build");
    sim.step().unwrap();
    let saved = sim.state();
    sim.step().unwrap();
    fresh_read_matches(&sim, "step");
    assert!(
        sim.energy_split().stretch > 0.0,
        "not vacuous: a strained state"
    );
    let moved: Vec<f64> = sim.unknowns().iter().map(|v| v * 1.01).collect();
    sim.set_unknowns(&moved).unwrap();
    fresh_read_matches(&sim, "set_unknowns");
    let u1 = sim.macro_dofs()[0];
    sim.set_macro_dof(MacroDof::U1, u1 + 1e-3).unwrap();
    assert_eq!(sim.macro_dofs()[0], u1 + 1e-3);
    fresh_read_matches(&sim, "set_macro_dof");
    sim.restore(&saved).unwrap();
    assert_eq!(sim.macro_dofs(), saved.macro_dofs);
    fresh_read_matches(&sim, "restore");
}
