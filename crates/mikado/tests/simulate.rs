//! Small simulations end to end: shear stress grows with Γ, no liquid energy without a liquid,
//! stepping equals running, failures keep earlier rows.

use mikado::{
    BcSet, Liquid, MacroDof, Network, NoObserver, Simulation, SolverKind, Stage, StepFailure,
};
mod common;

use common::tiny;

#[test]
fn tiny_shear_stress_is_positive_and_grows() {
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.2, 8)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    // The residual test: 1e-8 EA, or the round-off floor of the stiffest unknown
    // (`NewtonSettings::roundoff_factor` = 1000 units of ε (‖x‖ + L) K_ii), bounded here by the
    // bending stiffness 12 EI/l³ of the shortest element (EI = 1e-4 EA L² at l_b = 1e-2).
    let l_min = sim
        .mesh()
        .elements
        .iter()
        .map(|e| e.length)
        .fold(f64::INFINITY, f64::min);
    let floor = 1000.0 * f64::EPSILON * (2.5 + 1.0 + 0.2 * 2.5) * 12.0 * 1e-4 / l_min.powi(3);
    let residual_bound = floor.max(1e-8);
    let rows: Vec<_> = sim.results().rows().cloned().collect();
    assert_eq!(rows.len(), 8);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.step, k + 1);
        // Γ = U12/ly with a fixed box: exactly the schedule (round-off only).
        assert!(
            (r.gamma - 0.2 * (k + 1) as f64 / 8.0).abs() < 1e-12,
            "{r:?}"
        );
        assert_eq!(r.energy_liquid, 0.0);
        assert_eq!((r.u1, r.u2, r.eps1, r.eps2), (0.0, 0.0, 0.0, 0.0));
        assert!(r.tau > 0.0, "{r:?}");
        assert!(
            r.residual <= residual_bound,
            "{r:?} (bound {residual_bound})"
        );
    }
    for w in rows.windows(2) {
        assert!(
            w[1].tau > w[0].tau,
            "τ must grow with Γ: {:?} then {:?}",
            w[0],
            w[1]
        );
    }
}

#[test]
fn stepping_equals_running_bit_for_bit() {
    let build = || {
        Simulation::builder(tiny(5))
            .bending_length(1e-2)
            .stage(Stage::simple_shear(0.1, 3).bc(BcSet::FreeX))
            .stage(Stage::simple_shear(0.15, 2))
            .build()
            .unwrap()
    };
    let mut a = build();
    a.run(&mut NoObserver).unwrap();
    let mut b = build();
    let mut n = 0;
    while let Some(rec) = b.step().unwrap() {
        n += 1;
        assert_eq!(rec.row.step, n);
        // State readable between steps.
        assert_eq!(b.macro_dofs(), b.results().last().unwrap().state.macro_dofs);
    }
    assert_eq!(n, 5);
    assert!(b.is_finished());
    assert_eq!(a.results(), b.results());
    assert_eq!(b.results().steps[4].row.stage, "shear");
}

#[test]
fn a_failing_step_names_stage_and_step_and_keeps_earlier_rows() {
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.3, 6)
        .build()
        .unwrap();
    sim.step().unwrap().unwrap();
    sim.step().unwrap().unwrap();
    let before = sim.results().clone();
    // One Newton iteration, no step cutting or continuation and a tolerance below round-off:
    // step 3 cannot converge.
    sim.set_solver_options(mikado::SolverOptions {
        max_iterations: 1,
        max_step_cuts: 0,
        max_continuations: 0,
        tolerance: 1e-15,
        ..mikado::SolverOptions::default()
    })
    .unwrap();
    let err: StepFailure = sim.run(&mut NoObserver).unwrap_err();
    assert_eq!(err.stage, "shear");
    assert_eq!(err.stage_index, 0);
    assert_eq!((err.stage_step, err.step), (3, 3));
    assert_eq!(err.iterations, 1);
    assert_eq!(err.status, mikado::Status::MaxIterations);
    assert_eq!(err.at, None, "an iteration limit names no equation");
    let msg = err.to_string();
    assert!(
        msg.contains("`shear`") && msg.contains("step 3") && msg.contains("iteration limit"),
        "{msg}"
    );
    // Everything before the failure is kept, and the state is the last converged one.
    assert_eq!(sim.results(), &before);
    assert_eq!(sim.unknowns(), &before.steps[1].state.x[..]);
    // Back to the default settings, the run continues from there.
    sim.set_solver_options(mikado::SolverOptions::default())
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    assert_eq!(sim.results().steps.len(), 6);
}

#[test]
fn liquid_and_solver_variants_build_and_step() {
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .stage(Stage::simple_shear(0.05, 2).bc(BcSet::Free))
        .liquid(Liquid::Incompressible { diameter: 1e-3 })
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let [u1, u2, _] = sim.macro_dofs();
    let [lx0, ly0] = sim.mesh().box_size;
    // Exact incompressibility by elimination: area kept to round-off.
    assert!(((lx0 + u1) * (ly0 + u2) / (lx0 * ly0) - 1.0).abs() < 1e-12);
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.05, 2)
        .solver(SolverKind::Incremental)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    assert_eq!(sim.results().steps.len(), 2);
    assert!(sim.set_macro_dof(MacroDof::U1, 0.1).is_err());
}

/// Every public type can move to another thread.
#[test]
fn public_types_are_send() {
    fn send<T: Send>() {}
    send::<Simulation>();
    send::<mikado::SimulationBuilder>();
    send::<mikado::Results>();
    send::<mikado::State>();
    send::<mikado::StepRecord>();
    send::<mikado::StepFailure>();
    send::<mikado::Config>();
    send::<mikado::Scene>();
    send::<mikado::BuildError>();
    send::<mikado::SceneError>();
    send::<mikado::CurveRow>();
    send::<mikado::CurveWriter<std::fs::File>>();
    send::<Network>();
}

#[test]
fn states_results_and_networks_round_trip_through_serde() {
    let net = tiny(7);
    let net_back = Network::from_json(&net.to_json()).unwrap();
    assert_eq!(net_back, net);
    let mut sim = Simulation::builder(net_back)
        .bending_length(1e-2)
        .simple_shear(0.05, 2)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let state = sim.state();
    let text = serde_json::to_string(&state).unwrap();
    let back: mikado::State = serde_json::from_str(&text).unwrap();
    assert_eq!(back, state);
    let results: mikado::Results =
        serde_json::from_str(&serde_json::to_string(sim.results()).unwrap()).unwrap();
    assert_eq!(&results, sim.results());
    // A saved state can be put back.
    sim.set_unknowns(&back.x).unwrap();
    assert_eq!(sim.unknowns(), &state.x[..]);
    assert!(sim.set_unknowns(&back.x[1..]).is_err());
}

#[test]
fn liquid_at_a_fixed_box_stores_no_energy_and_unit_cell_shears() {
    // Fixed box: εv = 0 exactly, so the penalty energy is exactly 0 (issue 5).
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.05, 2)
        .liquid(Liquid::Penalty {
            bulk_modulus: 2.15e9,
            diameter: 7e-4,
        })
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    assert!(sim.area_fraction() > 0.0);
    for r in sim.results().rows() {
        assert_eq!(r.energy_liquid, 0.0);
        assert!(r.tau > 0.0);
    }
    let mut uc = Simulation::builder(tiny(3))
        .model(mikado::Model::UnitCell)
        .bending_length(1e-2)
        .simple_shear(0.05, 2)
        .build()
        .unwrap();
    uc.run(&mut NoObserver).unwrap();
    let rows: Vec<_> = uc.results().rows().cloned().collect();
    assert!(rows[1].tau > rows[0].tau && rows[0].tau > 0.0, "{rows:?}");
    assert!((rows[1].gamma - 0.05).abs() < 1e-12);
}

/// The builder passes the floor `min_element_bending_lengths · l_b` to the mesher: at
/// `l_b = 1e-2` and 4 elements per segment, no subdivided element is shorter than `l_b` and every
/// segment shorter than `2 l_b` is one element; without the floor (0) the same options make
/// elements below `l_b` (the network has segments shorter than `4 l_b`) and more of them.
#[test]
fn the_mesh_floor_follows_the_bending_length() {
    let build = |floor: f64| {
        Simulation::builder(tiny(3))
            .bending_length(1e-2)
            .elements_per_segment(4)
            .min_element_bending_lengths(floor)
            .simple_shear(0.01, 1)
            .build()
            .unwrap()
    };
    let floored = build(1.0);
    let plain = build(0.0);
    // Per segment, its element lengths (straight filaments: pieces are whole segments in the RVE).
    let per_segment = |sim: &Simulation| {
        let mut m: std::collections::BTreeMap<usize, Vec<f64>> = Default::default();
        for e in &sim.mesh().elements {
            if let Some(s) = e.segment {
                m.entry(s.index()).or_default().push(e.length);
            }
        }
        m
    };
    let lb = 1e-2;
    // Rounding of lengths recomputed from wrapped positions in a 2.5 box: ~1e-15.
    let round = 1e-12;
    let mut short_segments = 0;
    for (_, lengths) in per_segment(&floored) {
        let total: f64 = lengths.iter().sum();
        if lengths.len() > 1 {
            assert!(lengths.iter().all(|&l| l >= lb - round), "{lengths:?}");
        }
        if total < 2.0 * lb - round {
            assert_eq!(lengths.len(), 1, "{lengths:?}");
            short_segments += 1;
        }
    }
    assert!(
        short_segments > 0,
        "the fixture has segments shorter than 2 l_b"
    );
    let shortest = plain
        .mesh()
        .elements
        .iter()
        .map(|e| e.length)
        .fold(f64::INFINITY, f64::min);
    assert!(shortest < lb, "without the floor: shortest {shortest}");
    assert!(floored.n_unknowns() < plain.n_unknowns());
}

/// The default mesh keeps every element at most `(1 + DEFAULT_MESH_GRADING) ·
/// DEFAULT_MAX_ELEMENT_FRACTION · L` = 1.5 × 0.0275 L long (graded elements are at most `1 + a`
/// times the equal length the limit bounds), and equal elements (grading 0) at most 0.0275 L;
/// `max_element_fraction(None)` gives one element per segment, so fewer elements, each as long
/// as its segment; and a straight reference state has no local rotation.
#[test]
fn default_mesh_limits_element_length_to_the_default_fraction() {
    let fine = Simulation::builder(tiny(3))
        .simple_shear(0.1, 1)
        .build()
        .unwrap();
    let longest = common::longest_element(&fine);
    assert_eq!(mikado::DEFAULT_MAX_ELEMENT_FRACTION, 0.0275);
    assert_eq!(mikado::DEFAULT_MESH_GRADING, 0.5);
    assert!(
        longest <= 1.5 * 0.0275 * (1.0 + 1e-12),
        "longest element {longest}"
    );
    // Equal subdivision of each segment: at most 0.0275 L up to round-off of the division.
    let equal = Simulation::builder(tiny(3))
        .mesh_grading(0.0)
        .simple_shear(0.1, 1)
        .build()
        .unwrap();
    assert_eq!(equal.n_unknowns(), fine.n_unknowns());
    let longest_equal = common::longest_element(&equal);
    assert!(
        longest_equal <= 0.0275 * (1.0 + 1e-12) && longest_equal < longest,
        "longest equal element {longest_equal}, graded {longest}"
    );
    assert_eq!(fine.max_local_rotation(), 0.0);
    // A NaN or negative threshold has no fraction (it gave 0, issue 12); +inf has none beyond.
    assert_eq!(fine.fraction_rotated_beyond(f64::NAN), None);
    assert_eq!(fine.fraction_rotated_beyond(-1.0), None);
    assert_eq!(fine.fraction_rotated_beyond(f64::INFINITY), Some(0.0));
    assert_eq!(fine.fraction_rotated_beyond(0.0), Some(0.0));
    let coarse = Simulation::builder(tiny(3))
        .max_element_fraction(None)
        .simple_shear(0.1, 1)
        .build()
        .unwrap();
    let coarse_longest = common::longest_element(&coarse);
    assert!(coarse.mesh().elements.len() < fine.mesh().elements.len());
    assert!(coarse_longest > 0.1, "longest segment {coarse_longest}");
}

/// A failure that names an equation (a singular tangent) is located through the DOF map: every
/// node unknown maps back to its node and DOF, every rotation to a node at an end of one of its
/// elements as `Dof::Rz`, and out-of-range equations to nothing.
#[test]
fn equations_are_located_as_node_and_dof() {
    use mikado::{Dof, NodeId};
    let sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.1, 1)
        .build()
        .unwrap();
    let map = sim.problem().dof_map();
    let mut nodes = 0;
    for n in 0..sim.mesh().nodes.len() {
        for d in [Dof::Ux, Dof::Uy] {
            if let Some(i) = map.node_unknown(NodeId::new(n), d) {
                assert_eq!(sim.locate(i), Some((NodeId::new(n), d)));
                nodes += 1;
            }
        }
    }
    assert!(nodes > 0);
    for e in &sim.mesh().elements {
        for k in 0..2 {
            if let Some(i) = map.rotation_unknown(e.rotations[k]) {
                let (n, d) = sim.locate(i).expect("a rotation is located");
                assert_eq!(d, Dof::Rz);
                assert!(sim
                    .mesh()
                    .elements
                    .iter()
                    .any(|f| (0..2).any(|m| f.rotations[m] == e.rotations[k] && f.nodes[m] == n)));
            }
        }
    }
    assert_eq!(sim.locate(sim.n_unknowns() + 5), None);
}
