//! `Network::mesh_refined`: a finer maximum element length on listed segments only.
//!
//! Element counts are exact (a segment of length `l` under a limit `h` is cut into `⌈l/h⌉`
//! equal elements); lengths are compared to 1e-12 absolute, the rounding of node positions
//! wrapped into a box of size 4 (a few ulps, see `mesh_floor.rs`).

use mikado_core::SegmentId;
use mikado_network::{BoundaryModel, Mesh, MeshOptions, Network, NetworkError};
use std::collections::{BTreeMap, BTreeSet};

mod common;

/// A ρ̄ = 10 network in a 3 × 3 box (seed 7).
fn network() -> Network {
    common::gen(3.0, 3.0, 10.0, 7, None, None)
}

fn options(max: Option<f64>) -> MeshOptions {
    MeshOptions {
        model: BoundaryModel::Periodic,
        max_element_length: max,
        ..Default::default()
    }
}

/// Per segment: its element count and its total length.
fn by_segment(mesh: &Mesh) -> BTreeMap<SegmentId, (usize, f64)> {
    let mut out: BTreeMap<SegmentId, (usize, f64)> = BTreeMap::new();
    for e in &mesh.elements {
        if let Some(sg) = e.segment {
            let v = out.entry(sg).or_insert((0, 0.0));
            v.0 += 1;
            v.1 += e.length;
        }
    }
    out
}

#[test]
fn only_the_listed_segments_get_the_finer_limit() {
    let net = network();
    let coarse = net.mesh(&options(None)).unwrap();
    let segs = by_segment(&coarse);
    assert!(
        segs.values().all(|v| v.0 == 1),
        "one element per segment without a limit"
    );
    // Every third segment at h = 0.02.
    let h = 0.02;
    let listed: BTreeMap<SegmentId, f64> = segs.keys().step_by(3).map(|&sg| (sg, h)).collect();
    let refined = net.mesh_refined(&options(None), &listed).unwrap();
    let after = by_segment(&refined);
    assert_eq!(after.len(), segs.len());
    let mut finer = 0;
    for (sg, &(n, l)) in &after {
        assert!(
            (l - segs[sg].1).abs() < 1e-12 * n as f64,
            "{sg}: the segment keeps its length"
        );
        let expected = if listed.contains_key(sg) {
            (l / h).ceil() as usize
        } else {
            1
        };
        assert_eq!(n, expected, "{sg}, length {l}");
        finer += usize::from(n > 1);
    }
    assert!(
        finer > 10,
        "the test network has long segments to refine ({finer})"
    );
    // The mesh outside the listed segments is the coarse one, element by element.
    let untouched = |m: &Mesh| -> Vec<(u32, f64, f64)> {
        m.elements
            .iter()
            .filter(|e| e.segment.is_none_or(|sg| !listed.contains_key(&sg)))
            .map(|e| (e.filament.0, e.length, e.angle))
            .collect()
    };
    assert_eq!(untouched(&coarse), untouched(&refined));
}

/// The elements of the segments (dangling ends, which have no segment, left out), as
/// (filament, length, angle); compared with `==` (a mismatch prints the first difference only).
fn segment_elements(m: &Mesh) -> Vec<(u32, f64, f64)> {
    m.elements
        .iter()
        .filter(|e| e.segment.is_some())
        .map(|e| (e.filament.0, e.length, e.angle))
        .collect()
}

fn same(a: &Mesh, b: &Mesh) -> bool {
    a.nodes == b.nodes && a.elements == b.elements
}

#[test]
fn the_smaller_of_the_two_limits_wins_and_an_empty_list_changes_nothing() {
    let net = network();
    let global = net.mesh(&options(Some(0.05))).unwrap();
    let empty = net
        .mesh_refined(&options(Some(0.05)), &BTreeMap::new())
        .unwrap();
    assert!(same(&empty, &global), "an empty list meshes as `mesh`");
    let segs: BTreeSet<SegmentId> = by_segment(&global).keys().copied().collect();
    // A coarser per-segment limit does not coarsen the global one.
    let all_coarser: BTreeMap<SegmentId, f64> = segs.iter().map(|&sg| (sg, 0.5)).collect();
    let coarser = net
        .mesh_refined(&options(Some(0.05)), &all_coarser)
        .unwrap();
    assert!(same(&coarser, &global), "the global limit still holds");
    // Every segment at the global limit meshes the segments as the global limit does (ids
    // outside the network are ignored; dangling ends have no segment and stay one element).
    let mut all: BTreeMap<SegmentId, f64> = segs.iter().map(|&sg| (sg, 0.05)).collect();
    all.insert(SegmentId(u32::MAX - 1), 0.001);
    let each = net.mesh_refined(&options(None), &all).unwrap();
    let (a, b) = (segment_elements(&each), segment_elements(&global));
    assert_eq!(a.len(), b.len());
    if let Some(k) = (0..a.len()).find(|&k| a[k] != b[k]) {
        panic!("segment element {k}: {:?} against {:?}", a[k], b[k]);
    }
}

#[test]
fn a_bad_length_is_a_typed_error() {
    let net = network();
    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let list: BTreeMap<SegmentId, f64> = [(SegmentId(0), h)].into_iter().collect();
        match net.mesh_refined(&options(None), &list) {
            Err(NetworkError::InvalidValue { field, .. }) => {
                assert!(field.contains("max_element_length"), "{field}")
            }
            other => panic!("h = {h}: {other:?}"),
        }
    }
}
