//! The grid crossing search against a brute-force O(N²) search over all pairs of pieces and
//! all periodic images within ±2 boxes, wrap-around and lx ≠ ly included.
//!
//! Arc lengths agree to 1e-9: both solve the same 2 × 2 system in f64 for pieces of length ≤ 1,
//! the brute force with Cramer's rule in unwrapped coordinates, so they differ only by rounding
//! of the image translation (≈ 1e-15 relative).

use mikado_network::{
    crossing::find_crossings, CoincidencePolicy, DegeneracyPolicy, Filament, FilamentCount,
    GeneratorOptions, Network, DEFAULT_MERGE_DISTANCE,
};

fn brute(box_size: [f64; 2], fs: &[Filament]) -> Vec<(u32, u32, f64, f64)> {
    let mut out = Vec::new();
    for i in 0..fs.len() {
        for j in i + 1..fs.len() {
            let (a, b) = (&fs[i], &fs[j]);
            for pa in 0..a.points.len() - 1 {
                for pb in 0..b.points.len() - 1 {
                    for kx in -2..=2 {
                        for ky in -2..=2 {
                            let o = [kx as f64 * box_size[0], ky as f64 * box_size[1]];
                            let p0 = a.points[pa];
                            let p1 = a.points[pa + 1];
                            let q0 = [b.points[pb][0] + o[0], b.points[pb][1] + o[1]];
                            let q1 = [b.points[pb + 1][0] + o[0], b.points[pb + 1][1] + o[1]];
                            // p0 + t (p1 − p0) = q0 + u (q1 − q0)
                            let (a11, a12) = (p1[0] - p0[0], -(q1[0] - q0[0]));
                            let (a21, a22) = (p1[1] - p0[1], -(q1[1] - q0[1]));
                            let (r1, r2) = (q0[0] - p0[0], q0[1] - p0[1]);
                            let det = a11 * a22 - a12 * a21;
                            if det.abs() < 1e-12 {
                                continue;
                            }
                            let t = (r1 * a22 - a12 * r2) / det;
                            let u = (a11 * r2 - r1 * a21) / det;
                            if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
                                let sa = a.arcs[pa] + t * (a.arcs[pa + 1] - a.arcs[pa]);
                                let sb = b.arcs[pb] + u * (b.arcs[pb + 1] - b.arcs[pb]);
                                out.push((i as u32, j as u32, sa, sb));
                            }
                        }
                    }
                }
            }
        }
    }
    out.sort_by(|x, y| x.partial_cmp(y).unwrap());
    out
}

/// Compares the searches on `opts`'s network, built with the default merge distance in units of
/// its filament length (the library default is absolute: `1e-4` would merge crossings on the
/// 0.01-long filaments below).
fn check(opts: &GeneratorOptions) -> usize {
    let policy = DegeneracyPolicy {
        coincidence_tolerance: DEFAULT_MERGE_DISTANCE * opts.length,
        ..DegeneracyPolicy::default()
    };
    let opts = &GeneratorOptions {
        degeneracy: policy,
        ..opts.clone()
    };
    let net = Network::generate(opts).expect("valid options");
    let raw = find_crossings(net.box_size, &net.filaments, &policy).unwrap();
    let mut got: Vec<(u32, u32, f64, f64)> = raw
        .iter()
        .map(|c| (c.filaments[0].0, c.filaments[1].0, c.arcs[0], c.arcs[1]))
        .collect();
    got.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let want = brute(net.box_size, &net.filaments);
    assert_eq!(got.len(), want.len(), "crossing count, {opts:?}");
    for (g, w) in got.iter().zip(&want) {
        assert_eq!((g.0, g.1), (w.0, w.1));
        assert!(
            (g.2 - w.2).abs() < 1e-9 && (g.3 - w.3).abs() < 1e-9,
            "{g:?} vs {w:?}"
        );
    }
    // Each crossing is also a crosslink (no coincidences at these sizes, checked by the count).
    assert_eq!(net.crosslinks.len(), raw.len());
    raw.len()
}

#[test]
fn grid_search_matches_brute_force_square_box() {
    let mut total = 0;
    for seed in 0..10 {
        total += check(&GeneratorOptions {
            box_size: [2.5, 2.5],
            count: FilamentCount::Number(40),
            seed,
            ..Default::default()
        });
    }
    assert!(
        total > 200,
        "enough crossings to make the test meaningful: {total}"
    );
}

#[test]
fn grid_search_matches_brute_force_rectangular_and_tiny_boxes() {
    for (seed, b) in [[2.0, 3.5], [5.0, 2.0], [2.0, 2.0], [2.1, 7.3]]
        .iter()
        .enumerate()
    {
        check(&GeneratorOptions::new(
            *b,
            FilamentCount::Density(10.0),
            seed as u64,
        ));
    }
}

#[test]
fn grid_search_matches_brute_force_undulated_chains() {
    for seed in 0..5 {
        check(&GeneratorOptions {
            box_size: [3.0, 2.0],
            count: FilamentCount::Number(30),
            seed,
            persistence_length: Some(0.5),
            chain_pieces: 6,
            ..Default::default()
        });
    }
}

#[test]
fn wrap_around_crossings_are_found() {
    // Two filaments crossing only through the right/left and top/bottom edges.
    let net = Network::from_filaments(
        [2.0, 2.0],
        vec![
            mikado_network::FilamentSpec::new(1.9, 1.0, 0.0, 1.0),
            mikado_network::FilamentSpec::new(0.1, 1.0, std::f64::consts::FRAC_PI_2, 1.0),
            mikado_network::FilamentSpec::new(1.0, 0.05, std::f64::consts::FRAC_PI_2, 1.0),
            mikado_network::FilamentSpec::new(1.0, 1.95, 0.3, 1.0),
        ],
    )
    .unwrap();
    assert_eq!(net.crosslinks.len(), 2);
    let c = &net.crosslinks[0];
    assert!((c.position[0] - 0.1).abs() < 1e-12 && (c.position[1] - 1.0).abs() < 1e-12);
    // The horizontal filament centred at x = 1.9 meets x = 0.1 ≡ 2.1 at arc 0.7.
    assert!((c.members[0].arc - 0.7).abs() < 1e-12);
    assert_eq!(net.segments.len(), 0);
}

#[test]
fn coincidence_policy_merges_or_rejects_a_triple_point() {
    // Three filaments through (1, 1): three raw crossings at the same point.
    let specs = vec![
        mikado_network::FilamentSpec::new(1.0, 1.0, 0.0, 1.0),
        mikado_network::FilamentSpec::new(1.0, 1.0, 1.0, 1.0),
        mikado_network::FilamentSpec::new(1.0, 1.0, 2.0, 1.0),
    ];
    let merged = Network::from_filaments([3.0, 3.0], specs.clone()).unwrap();
    assert_eq!(merged.crosslinks.len(), 1);
    assert_eq!(merged.crosslinks[0].members.len(), 3);
    let rejected = mikado_network::NetworkBuilder::new([3.0, 3.0])
        .filaments(specs)
        .degeneracy(DegeneracyPolicy {
            coincident: CoincidencePolicy::Reject,
            ..Default::default()
        })
        .build()
        .unwrap();
    assert_eq!(rejected.crosslinks.len(), 1);
    assert_eq!(rejected.crosslinks[0].members.len(), 2);
}

#[test]
fn crossing_at_a_filament_end_is_snapped_or_dropped() {
    // Filament 1 ends (within 1e-9) on filament 0.
    let specs = vec![
        mikado_network::FilamentSpec::new(1.0, 1.0, 0.0, 1.0),
        mikado_network::FilamentSpec::new(1.2, 1.5 - 1e-9, std::f64::consts::FRAC_PI_2, 1.0),
    ];
    let merged = Network::from_filaments([3.0, 3.0], specs.clone()).unwrap();
    assert_eq!(merged.crosslinks.len(), 1);
    let m = merged.crosslinks[0].members[1];
    assert_eq!(m.arc, 0.0, "snapped onto the end");
    let rejected = mikado_network::NetworkBuilder::new([3.0, 3.0])
        .filaments(specs)
        .degeneracy(DegeneracyPolicy {
            coincident: CoincidencePolicy::Reject,
            ..Default::default()
        })
        .build()
        .unwrap();
    assert_eq!(rejected.crosslinks.len(), 0);
}

#[test]
fn parallel_overlap_is_ignored_or_refused() {
    let specs = vec![
        mikado_network::FilamentSpec::new(1.0, 1.0, 0.0, 1.0),
        mikado_network::FilamentSpec::new(1.3, 1.0, 0.0, 1.0),
    ];
    let net = Network::from_filaments([3.0, 3.0], specs.clone()).unwrap();
    assert_eq!(net.crosslinks.len(), 0);
    let e = mikado_network::NetworkBuilder::new([3.0, 3.0])
        .filaments(specs)
        .degeneracy(DegeneracyPolicy {
            parallel: mikado_network::ParallelPolicy::Error,
            ..Default::default()
        })
        .build()
        .unwrap_err();
    assert!(matches!(
        e,
        mikado_network::NetworkError::ParallelOverlap { .. }
    ));
}

#[test]
fn sparse_short_filaments_in_a_huge_box() {
    // 200 filaments of length 1e-3 in a 10 × 10 box: the grid is capped at ~2 cells per piece
    // (not 10⁸ cells of width L) and the result still matches the brute force.
    let opts = GeneratorOptions {
        box_size: [10.0, 10.0],
        count: FilamentCount::Number(200),
        length: 1e-3,
        seed: 4,
        ..Default::default()
    };
    check(&opts);
    let dense_small = GeneratorOptions {
        box_size: [0.05, 0.03],
        count: FilamentCount::Number(60),
        length: 0.01,
        seed: 5,
        ..Default::default()
    };
    assert!(check(&dense_small) > 20);
}
