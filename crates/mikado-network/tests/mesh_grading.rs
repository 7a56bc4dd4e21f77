//! `MeshOptions::grading`: subdivision points at `g(k/n)` of each interval,
//! `g(t) = t − a sin(2πt)/(2π)`, and equal pieces where the graded end pieces would fall below
//! the floor.
//!
//! Element lengths are compared to 1e-12 absolute: they come from node positions wrapped into a
//! box of size 3, whose rounding is a few ulps (see `mesh_floor.rs`).

use mikado_core::SegmentId;
use mikado_network::{BoundaryModel, Mesh, MeshOptions, Network, NetworkError};
use std::collections::BTreeMap;
use std::f64::consts::TAU;

mod common;

/// A ρ̄ = 10 network in a 3 × 3 box (seed 7).
fn network() -> Network {
    common::gen(3.0, 3.0, 10.0, 7, None, None)
}

fn options(max: f64, grading: f64, floor: Option<f64>) -> MeshOptions {
    MeshOptions {
        model: BoundaryModel::Periodic,
        max_element_length: Some(max),
        min_element_length: floor,
        grading,
        ..Default::default()
    }
}

/// Per segment, the lengths of its elements in the order along the filament.
fn lengths(mesh: &Mesh) -> BTreeMap<SegmentId, Vec<f64>> {
    let mut out: BTreeMap<SegmentId, Vec<f64>> = BTreeMap::new();
    for e in &mesh.elements {
        if let Some(sg) = e.segment {
            out.entry(sg).or_default().push(e.length);
        }
    }
    out
}

fn g(t: f64, a: f64) -> f64 {
    t - a * (TAU * t).sin() / TAU
}

#[test]
fn graded_segments_keep_their_element_count_and_follow_the_map() {
    let net = network();
    let (h, a) = (0.04, 0.6);
    let equal = lengths(&net.mesh(&options(h, 0.0, None)).unwrap());
    let graded = lengths(&net.mesh(&options(h, a, None)).unwrap());
    assert_eq!(equal.len(), graded.len());
    let mut checked = 0;
    for (sg, eq) in &equal {
        let gr = &graded[sg];
        assert_eq!(gr.len(), eq.len(), "segment {sg:?}: the same element count");
        let d: f64 = eq.iter().sum();
        assert!((gr.iter().sum::<f64>() - d).abs() < 1e-12 * eq.len() as f64);
        let n = eq.len();
        for (k, &l) in gr.iter().enumerate() {
            // One or two pieces are not graded (g(1/2) = 1/2).
            let want = if n <= 2 {
                d / n as f64
            } else {
                d * (g((k + 1) as f64 / n as f64, a) - g(k as f64 / n as f64, a))
            };
            assert!(
                (l - want).abs() < 1e-12,
                "segment {sg:?} piece {k}/{n}: {l} vs {want}"
            );
            // Symmetric about the middle.
            assert!((l - gr[n - 1 - k]).abs() < 1e-12);
        }
        if n >= 3 {
            // Shortest at the ends, longest in the middle.
            assert!(gr[0] < d / n as f64 && gr[n / 2] > d / n as f64);
            checked += 1;
        }
    }
    assert!(
        checked > 100,
        "only {checked} segments with 3 or more elements"
    );
}

#[test]
fn the_floor_keeps_equal_pieces_where_grading_would_breach_it() {
    let net = network();
    let (h, a, floor) = (0.04, 0.9, 0.012);
    let mesh = net.mesh(&options(h, a, Some(floor))).unwrap();
    let (mut bound, mut free) = (0, 0);
    for (sg, ls) in lengths(&mesh) {
        let n = ls.len();
        if n <= 2 {
            continue;
        }
        let d: f64 = ls.iter().sum();
        let full = d * g(1.0 / n as f64, a);
        if full < floor {
            // Equal pieces (each at least the floor, as n <= d / floor).
            let equal = d / n as f64;
            assert!(
                (ls[0] - equal).abs() < 1e-12,
                "segment {sg:?}: {} vs {equal}",
                ls[0]
            );
            bound += 1;
        } else {
            assert!(
                (ls[0] - full).abs() < 1e-12,
                "segment {sg:?}: {} vs {full}",
                ls[0]
            );
            free += 1;
        }
        for &l in &ls {
            assert!(
                l >= floor - 1e-12,
                "segment {sg:?}: a piece of {l} below the floor"
            );
        }
    }
    assert!(bound > 10 && free > 10, "bound {bound}, free {free}");
}

#[test]
fn an_ungraded_mesh_is_the_equal_mesh_bit_for_bit() {
    let net = network();
    // The options of a document written before `grading` existed read as grading 0.
    let mut json = serde_json::to_value(options(0.04, 0.0, Some(1e-3))).unwrap();
    json.as_object_mut().unwrap().remove("grading");
    let old: MeshOptions = serde_json::from_value(json).unwrap();
    assert_eq!(old.grading, 0.0);
    let a = net.mesh(&old).unwrap();
    let b = net.mesh(&options(0.04, 0.0, Some(1e-3))).unwrap();
    assert!(a == b);
    // Every subdivision point is the equal one: `s0 + d · k / n` on each segment.
    for ls in lengths(&a).values() {
        let d: f64 = ls.iter().sum();
        for &l in ls {
            assert!((l - d / ls.len() as f64).abs() < 1e-12);
        }
    }
    // The `elements_per_segment` subdivision is graded too, and ungraded it is unchanged.
    let per = |grading| MeshOptions {
        model: BoundaryModel::Periodic,
        elements_per_segment: 5,
        grading,
        ..Default::default()
    };
    let graded = lengths(&net.mesh(&per(0.5)).unwrap());
    let equal = lengths(&net.mesh(&per(0.0)).unwrap());
    let mut five = 0;
    // (Segments within a few coincidence tolerances keep fewer points, graded or not.)
    for (sg, ls) in equal.iter().filter(|(_, ls)| ls.len() == 5) {
        let d: f64 = ls.iter().sum();
        assert!(
            ls.iter().all(|l| (l - d / 5.0).abs() < 1e-12),
            "{sg:?} {ls:?}"
        );
        let gr = &graded[sg];
        if gr.len() == 5 {
            assert!((gr[0] - d * g(0.2, 0.5)).abs() < 1e-12, "{sg:?} {gr:?}");
            five += 1;
        }
    }
    assert!(
        five * 10 > equal.len() * 9,
        "{five} of {} segments",
        equal.len()
    );
}

#[test]
fn a_grading_outside_zero_to_one_is_an_error_naming_it() {
    let net = network();
    for a in [-0.1, 1.0, 1.5, f64::NAN, f64::INFINITY] {
        match net.mesh(&options(0.04, a, None)) {
            Err(NetworkError::InvalidValue { field, .. }) => assert_eq!(field, "grading"),
            other => panic!("grading {a}: {other:?}"),
        }
    }
    assert!(net.mesh(&options(0.04, 0.99, None)).is_ok());
}
