//! The embedding contract of the facade: one dependency (`mikado`), own step loop, restore, load changed at run time,
//! read-back, a nodal force, a linear-solver choice, and typed failures.
use mikado::{
    FilamentCount, GeneratorOptions, LinearSolverKind, Network, NodeId, Simulation, Stage, Status,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let network = Network::generate(&GeneratorOptions::new(
        [3.0, 3.0],
        FilamentCount::Density(13.0),
        2,
    ))?;
    let mut sim = Simulation::builder(network.clone())
        .bending_length(1e-2)
        .simple_shear(0.1, 6)
        .build()?;

    // An own loop; a saved state; restore continues bit for bit.
    for _ in 0..3 {
        sim.step()?;
    }
    let saved = sim.state();
    while sim.step()?.is_some() {}
    let tau_a = sim.results().last().unwrap().row.tau;
    sim.restore(&saved)?;
    assert_eq!(sim.steps_done(), 3);
    assert_eq!(sim.results().steps.len(), 3);
    while sim.step()?.is_some() {}
    let tau_b = sim.results().last().unwrap().row.tau;
    assert_eq!(
        tau_a.to_bits(),
        tau_b.to_bits(),
        "restore must continue bit for bit"
    );

    // The load changed at run time: shear back to zero from where the run stands.
    sim.push_stage(Stage::simple_shear(0.0, 4).named("back"))?;
    while sim.step()?.is_some() {}
    let last = &sim.results().last().unwrap().row;
    assert!(last.gamma.abs() < 1e-12 && last.stage == "back");

    // Read-back, bounds-checked.
    let forces = sim.element_forces();
    assert_eq!(forces.len(), sim.mesh().elements.len());
    assert!(forces
        .iter()
        .all(|f| f.axial.is_finite() && f.moment_a.is_finite() && f.moment_b.is_finite()));
    assert!(sim.node_position(NodeId::new(usize::MAX / 2)).is_none());
    let energy = sim.energy_split();
    assert!(energy.stretch >= 0.0 && energy.bend >= 0.0 && energy.liquid == 0.0);

    // A motor: a nodal force (units of EA) on a free node, then a hold stage: the node moves along the force.
    let node = (0..sim.mesh().nodes.len())
        .map(NodeId::new)
        .find(|&n| sim.is_free_node(n))
        .expect("a free node");
    let before = sim.node_position(node).unwrap();
    sim.set_nodal_force(node, [1e-5, 0.0])?;
    sim.push_stage(Stage::hold("motor", 1))?;
    sim.step()?;
    let after = sim.node_position(node).unwrap();
    assert!(after[0] > before[0], "the node must move along its force");

    // The linear solver is a solver option.
    let mut ldlt = Simulation::builder(network)
        .bending_length(1e-2)
        .simple_shear(0.1, 6)
        .linear_solver(LinearSolverKind::Ldlt)
        .build()?;
    while ldlt.step()?.is_some() {}
    let tau_ldlt = ldlt.results().last().unwrap().row.tau;
    assert!(
        ((tau_ldlt - tau_a) / tau_a).abs() < 1e-6,
        "LDLT and LLT agree"
    );

    // A failure is typed: one iteration allowed and no step cuts cannot converge a large step.
    let mut hard = Simulation::builder(Network::generate(&GeneratorOptions::new(
        [3.0, 3.0],
        FilamentCount::Density(13.0),
        3,
    ))?)
    .bending_length(1e-3)
    .simple_shear(0.5, 1)
    .max_iterations(1)
    .max_step_cuts(0)
    .build()?;
    match hard.step() {
        Err(failure) => assert!(matches!(
            failure.status,
            Status::MaxIterations | Status::LineSearchFailed
        )),
        Ok(_) => panic!("one iteration cannot converge Gamma = 0.5 in one step"),
    }
    println!(
        "embedding contract holds: tau {tau_a:.6e}, {} elements",
        forces.len()
    );
    Ok(())
}
