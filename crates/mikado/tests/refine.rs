//! `SimulationBuilder::refine_segments`: a finer mesh on chosen segments only (issue 11 item 7;
//! `examples/adaptive.rs` measures whether it pays).

use mikado::{BuildError, NoObserver, SegmentId, Simulation};
use std::collections::BTreeSet;
mod common;

use common::tiny;

fn segments(sim: &Simulation) -> BTreeSet<SegmentId> {
    sim.mesh()
        .elements
        .iter()
        .filter_map(|e| e.segment)
        .collect()
}

#[test]
fn refining_every_segment_is_the_uniform_mesh_bit_for_bit() {
    let net = tiny(3);
    let build = |b: mikado::SimulationBuilder| b.bending_length(1e-3).simple_shear(0.05, 2).build();
    let coarse = build(Simulation::builder(net.clone()).max_element_fraction(None)).unwrap();
    let all = segments(&coarse);
    // The pruned RVE keeps no dangling end, so every element has a segment.
    assert!(coarse.mesh().elements.iter().all(|e| e.segment.is_some()));
    let mut uniform =
        build(Simulation::builder(net.clone()).max_element_fraction(Some(0.05))).unwrap();
    let mut refined = build(
        Simulation::builder(net.clone())
            .max_element_fraction(None)
            .refine_segments(all.iter().copied(), 0.05),
    )
    .unwrap();
    assert_eq!(refined.mesh(), uniform.mesh());
    let (a, b) = (
        uniform.run(&mut NoObserver).unwrap(),
        refined.run(&mut NoObserver).unwrap(),
    );
    assert_eq!(a.to_csv(), b.to_csv());
}

#[test]
fn only_the_chosen_segments_are_refined() {
    let net = tiny(3);
    // Equal elements (grading 0), for which the limit bounds every element.
    let coarse = Simulation::builder(net.clone())
        .mesh_grading(0.0)
        .max_element_fraction(None)
        .simple_shear(0.05, 2)
        .build()
        .unwrap();
    let half: Vec<SegmentId> = segments(&coarse).into_iter().step_by(2).collect();
    let refined = Simulation::builder(net.clone())
        .mesh_grading(0.0)
        .max_element_fraction(None)
        .refine_segments(half.iter().copied(), 0.02)
        .simple_shear(0.05, 2)
        .build()
        .unwrap();
    let fine = Simulation::builder(net)
        .mesh_grading(0.0)
        .max_element_fraction(Some(0.02))
        .simple_shear(0.05, 2)
        .build()
        .unwrap();
    assert!(coarse.n_unknowns() < refined.n_unknowns());
    assert!(refined.n_unknowns() < fine.n_unknowns());
    // Elements longer than 0.02 L are exactly those of the segments left out (the floor of
    // one l_b = 1e-3 L keeps nothing longer than the limit here).
    let chosen: BTreeSet<SegmentId> = half.into_iter().collect();
    for e in &refined.mesh().elements {
        let sg = e.segment.expect("no dangling ends in the pruned RVE");
        if chosen.contains(&sg) {
            assert!(e.length <= 0.02 + 1e-12, "{sg}: {}", e.length);
        }
    }
    assert!(refined
        .mesh()
        .elements
        .iter()
        .any(|e| e.length > 0.02 && !chosen.contains(&e.segment.unwrap())));
}

#[test]
fn a_bad_fraction_is_a_typed_error() {
    for f in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let e = Simulation::builder(tiny(3))
            .refine_segments([SegmentId(0)], f)
            .simple_shear(0.05, 2)
            .build()
            .unwrap_err();
        assert!(
            matches!(
                e,
                BuildError::Mesh {
                    field: "max_element_fraction",
                    ..
                }
            ),
            "{f}: {e:?}"
        );
    }
}
