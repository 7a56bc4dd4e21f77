//! The floor `MeshOptions::min_element_length`: a piece shorter than twice the floor is never
//! subdivided, a longer one is cut into pieces no shorter than the floor, and a vanishing floor
//! meshes exactly as no floor.
//!
//! Length tolerances: element lengths are recomputed from node positions wrapped into a box of
//! size ≤ 4.5, so they carry rounding of a few ulps of 4.5 (~1e-15); 1e-12 absolute leaves room
//! for that and nothing else. The random networks are built with a merge distance of 1e-9: a
//! crosslink merged or moved onto a filament end sits up to ~2 merge distances from the arc the
//! mesher cut at, so their element lengths get [`MERGED`] = 4e-9 more room.

mod common;

use mikado_network::{
    BoundaryModel, CrosslinkKind, FilamentSpec, Mesh, MeshOptions, Network, NodeKind,
};
use proptest::prelude::*;
use std::f64::consts::FRAC_PI_2;

/// Rounding allowance on element lengths (see the module docs).
const ROUND: f64 = 1e-12;

/// Merge distance of the random networks.
const MERGE: f64 = 1e-9;

/// Allowance on element lengths of the random networks (see the module docs).
const MERGED: f64 = ROUND + 4.0 * MERGE;

/// The element lengths of each piece, in mesh order. A piece starts at element 0, wherever an
/// element does not continue from the previous one's end node, and at every crosslink node
/// (subdivision nodes are shared by the two elements of one piece only).
fn pieces(mesh: &Mesh) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for (i, e) in mesh.elements.iter().enumerate() {
        let start = i == 0 || {
            let prev = &mesh.elements[i - 1];
            prev.nodes[1] != e.nodes[0]
                || prev.filament != e.filament
                || matches!(mesh.nodes[e.nodes[0].index()].kind, NodeKind::Crosslink(_))
        };
        if start {
            out.push(Vec::new());
        }
        out.last_mut().expect("pushed above").push(e.length);
    }
    out
}

/// A horizontal filament crossed by three vertical ones at x = 0.5, 0.5 + `short` and 1.3: its
/// segments are `short` and `0.8 − short` long.
fn three_crossings(short: f64) -> Network {
    Network::from_filaments(
        [4.0, 4.0],
        vec![
            FilamentSpec::new(1.0, 1.0, 0.0, 1.4),
            FilamentSpec::new(0.5, 1.0, FRAC_PI_2, 1.0),
            FilamentSpec::new(0.5 + short, 1.0, FRAC_PI_2, 1.0),
            FilamentSpec::new(1.3, 1.0, FRAC_PI_2, 1.0),
        ],
    )
    .unwrap()
}

fn segment_elements(mesh: &Mesh, filament: u32) -> Vec<f64> {
    mesh.elements
        .iter()
        .filter(|e| e.filament.0 == filament && e.segment.is_some())
        .map(|e| e.length)
        .collect()
}

#[test]
fn a_segment_shorter_than_the_floor_stays_one_element() {
    // A 3e-3 segment at a floor of 1e-2 (the facade's l_b = 1e-2), asked for 4 elements per
    // segment and elements of at most 1e-3: one element. Without the floor: 4 × 7.5e-4.
    let net = three_crossings(3e-3);
    assert_eq!(net.crosslinks.len(), 3);
    let opts = MeshOptions {
        elements_per_segment: 4,
        max_element_length: Some(1e-3),
        ..MeshOptions::default()
    };
    let without = net.mesh(&opts).unwrap();
    let short: Vec<f64> = segment_elements(&without, 0)
        .into_iter()
        .filter(|&l| l < 9e-4)
        .collect();
    assert_eq!(short.len(), 4, "without a floor: {short:?}");
    let with = net
        .mesh(&MeshOptions {
            min_element_length: Some(1e-2),
            ..opts
        })
        .unwrap();
    let seg = segment_elements(&with, 0);
    // The 3e-3 segment is one element. The 0.797 one is first cut into the 4 asked for, then each
    // quarter into floor(0.19925 / 1e-2) = 19 pieces: the floor wins over max_element_length =
    // 1e-3, which asked for 200 per quarter.
    assert_eq!(seg.len(), 1 + 4 * 19, "{seg:?}");
    assert!((seg[0] - 3e-3).abs() < ROUND, "{}", seg[0]);
    for &l in &seg[1..] {
        assert!((1e-2 - ROUND..2e-2).contains(&l), "{l}");
    }
}

#[test]
fn a_longer_segment_is_split_into_pieces_no_shorter_than_the_floor() {
    // A 0.03 segment, floor 0.0099, 4 elements per segment asked for: 3 elements of 0.01, not 4
    // of 0.0075. With 2 asked for, 2 of 0.015 (the floor does not coarsen what it allows).
    let net = three_crossings(0.03);
    for (asked, expected) in [(4usize, 3usize), (2, 2), (3, 3)] {
        let mesh = net
            .mesh(&MeshOptions {
                elements_per_segment: asked,
                min_element_length: Some(0.0099),
                ..MeshOptions::default()
            })
            .unwrap();
        let seg = segment_elements(&mesh, 0);
        let first: Vec<f64> = seg[..expected].to_vec();
        for &l in &first {
            assert!(
                (l - 0.03 / expected as f64).abs() < ROUND,
                "{asked}: {first:?}"
            );
        }
        // The other segment (0.77) gets exactly what was asked.
        assert_eq!(seg.len(), expected + asked, "{asked}: {seg:?}");
    }
}

#[test]
fn the_floor_is_validated() {
    let net = three_crossings(0.03);
    for bad in [-1e-3, f64::NAN, f64::INFINITY] {
        let e = net
            .mesh(&MeshOptions {
                min_element_length: Some(bad),
                ..MeshOptions::default()
            })
            .unwrap_err();
        assert!(e.to_string().contains("min_element_length"), "{e}");
    }
}

fn gen(lx: f64, ly: f64, rho: f64, seed: u64, lp: Option<f64>) -> Network {
    common::gen(lx, ly, rho, seed, lp, Some(MERGE))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// On straight filaments: a piece of more than one element has every element at least the
    /// floor long; a piece shorter than twice the floor is one element; an element is longer than
    /// `max_element_length` only where the floor forbids a further cut (then shorter than
    /// twice the floor); and `elements_per_segment` holds as far as the floor allows.
    #[test]
    fn the_floor_bounds_every_subdivided_element(
        seed in any::<u64>(), lx in 2.0..4.0f64, ly in 2.0..4.5f64, rho in 3.0..15.0f64,
        unit in any::<bool>(), prune in any::<bool>(), eps in 1usize..6,
        h in proptest::option::of(0.005..0.3f64), floor in 1e-4..0.2f64,
    ) {
        let model = if unit { BoundaryModel::UnitCell } else { BoundaryModel::Periodic };
        let mut net = gen(lx, ly, rho, seed, None);
        if prune {
            net.prune(model).unwrap();
        }
        let mesh = net.mesh(&MeshOptions {
            model,
            elements_per_segment: eps,
            max_element_length: h,
            min_element_length: Some(floor),
            ..MeshOptions::default()
        }).unwrap();
        for p in pieces(&mesh) {
            let total: f64 = p.iter().sum();
            if p.len() > 1 {
                prop_assert!(p.iter().all(|&l| l >= floor - MERGED), "{:?} floor {}", p, floor);
            }
            if total < 2.0 * floor - MERGED {
                prop_assert_eq!(p.len(), 1, "piece {} floor {}", total, floor);
            }
            if let Some(h) = h {
                prop_assert!(p.iter().all(|&l| l <= h + MERGED || l < 2.0 * floor + MERGED));
            }
            let allowed = eps.min(((total - MERGED) / floor).floor().max(1.0) as usize);
            prop_assert!(p.len() >= allowed, "{} elements, {} allowed", p.len(), allowed);
        }
    }

    /// A floor below the coincidence tolerance (1e-12 against the networks' 1e-9) changes nothing: the
    /// mesh is identical, bit for bit, to the mesh without a floor; undulated filaments included.
    #[test]
    fn a_vanishing_floor_meshes_as_no_floor(
        seed in any::<u64>(), lx in 2.0..4.0f64, ly in 2.0..4.5f64, rho in 3.0..15.0f64,
        unit in any::<bool>(), hinged in any::<bool>(), prune in any::<bool>(),
        eps in 1usize..5, h in proptest::option::of(0.02..0.6f64), undulated in any::<bool>(),
    ) {
        let model = if unit { BoundaryModel::UnitCell } else { BoundaryModel::Periodic };
        let mut net = gen(lx, ly, rho, seed, undulated.then_some(1.0));
        if prune {
            net.prune(model).unwrap();
        }
        let opts = MeshOptions {
            model,
            crosslinks: if hinged { CrosslinkKind::Hinged } else { CrosslinkKind::Rigid },
            elements_per_segment: eps,
            max_element_length: h,
            min_element_length: None,
            grading: 0.0,
        };
        let plain = net.mesh(&opts).unwrap();
        let floored = net.mesh(&MeshOptions { min_element_length: Some(1e-12), ..opts }).unwrap();
        prop_assert!(plain == floored);
    }
}
