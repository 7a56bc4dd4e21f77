//! Property tests over random networks: periodic-shift invariance, idempotent pruning, load
//! paths after pruning (checked independently on the mesh graph), and the mesh geometry rule.
//!
//! Geometric tolerances are 1e-9 (absolute, lengths of order 1): the quantities compared are
//! recomputed from the same f64 inputs through different sequences of operations (a translated
//! copy of the network, or node positions wrapped into the box), which differ by rounding only.

mod common;

use mikado_network::{
    BoundaryModel, CrosslinkKind, FilamentSpec, Mesh, MeshOptions, Network, NodeKind,
};
use proptest::prelude::*;
use std::collections::VecDeque;

fn gen(lx: f64, ly: f64, rho: f64, seed: u64, lp: Option<f64>) -> Network {
    common::gen(lx, ly, rho, seed, lp, None)
}

fn crossing_set(net: &Network) -> Vec<(u32, u32, f64, f64)> {
    let mut v: Vec<_> = net
        .crosslinks
        .iter()
        .map(|c| {
            (
                c.members[0].filament.0,
                c.members[1].filament.0,
                c.members[0].arc,
                c.members[1].arc,
            )
        })
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v
}

/// Graph of the mesh: per node its incident (element, other node, shift seen from the node).
fn adjacency(mesh: &Mesh, skip: Option<usize>) -> Vec<Vec<(usize, [i32; 2])>> {
    let mut adj = vec![Vec::new(); mesh.nodes.len()];
    for e in &mesh.elements {
        let (a, b) = (e.nodes[0].index(), e.nodes[1].index());
        if Some(a) == skip || Some(b) == skip {
            continue;
        }
        adj[a].push((b, e.shift));
        adj[b].push((a, [-e.shift[0], -e.shift[1]]));
    }
    adj
}

/// Components of the mesh graph with the rank of their cycle shifts.
fn components(mesh: &Mesh, adj: &[Vec<(usize, [i32; 2])>]) -> Vec<(Vec<usize>, u8)> {
    let n = mesh.nodes.len();
    let mut off: Vec<Option<[i64; 2]>> = vec![None; n];
    let mut out = Vec::new();
    for r in 0..n {
        if off[r].is_some() || adj[r].is_empty() {
            continue;
        }
        off[r] = Some([0, 0]);
        let mut q = VecDeque::from([r]);
        let mut verts = vec![r];
        let mut cyc: Vec<[i64; 2]> = Vec::new();
        while let Some(v) = q.pop_front() {
            let ov = off[v].unwrap();
            for &(w, s) in &adj[v] {
                let ow = [ov[0] + i64::from(s[0]), ov[1] + i64::from(s[1])];
                match off[w] {
                    None => {
                        off[w] = Some(ow);
                        verts.push(w);
                        q.push_back(w);
                    }
                    Some(p) => {
                        let d = [ow[0] - p[0], ow[1] - p[1]];
                        if d != [0, 0] {
                            cyc.push(d);
                        }
                    }
                }
            }
        }
        let rank = if cyc.is_empty() {
            0
        } else if cyc.iter().any(|d| d[0] * cyc[0][1] - d[1] * cyc[0][0] != 0) {
            2
        } else {
            1
        };
        out.push((verts, rank));
    }
    out
}

/// Independent check of the pruned mesh (one element per piece): no crosslink of degree < 2,
/// every cluster carries load, and nothing hangs on a single node.
fn check_load_paths(mesh: &Mesh) {
    let unit = mesh.model == BoundaryModel::UnitCell;
    let adj = adjacency(mesh, None);
    for (i, node) in mesh.nodes.iter().enumerate() {
        if let NodeKind::Crosslink(_) = node.kind {
            assert!(
                adj[i].len() >= 2,
                "crosslink node {i} has degree {}",
                adj[i].len()
            );
        }
        assert!(
            !matches!(node.kind, NodeKind::Interior),
            "no free ends after pruning"
        );
    }
    let has = |verts: &[usize], k: NodeKind| verts.iter().any(|&v| mesh.nodes[v].kind == k);
    for (verts, rank) in components(mesh, &adj) {
        if unit {
            assert!(has(&verts, NodeKind::Top) && has(&verts, NodeKind::Bottom));
        } else {
            assert_eq!(rank, 2, "kept cluster must wrap in both directions");
        }
    }
    // Nothing hangs on a single node v: every part of the graph without v carries load.
    for v in 0..mesh.nodes.len() {
        if !matches!(mesh.nodes[v].kind, NodeKind::Crosslink(_)) {
            continue;
        }
        let cut = adjacency(mesh, Some(v));
        for (verts, _) in components(mesh, &cut) {
            if unit {
                let plate = verts
                    .iter()
                    .any(|&w| matches!(mesh.nodes[w].kind, NodeKind::Top | NodeKind::Bottom));
                assert!(plate, "a part without plates hangs on node {v}");
            } else {
                // Put v back as a separate copy for this part only and look for a wrapping cycle.
                let set: std::collections::HashSet<usize> = verts.iter().copied().collect();
                let mut sub = Mesh {
                    elements: Vec::new(),
                    ..mesh.clone()
                };
                sub.elements = mesh
                    .elements
                    .iter()
                    .filter(|e| {
                        let (a, b) = (e.nodes[0].index(), e.nodes[1].index());
                        (set.contains(&a) || a == v) && (set.contains(&b) || b == v)
                    })
                    .cloned()
                    .collect();
                let sadj = adjacency(&sub, None);
                let rank = components(&sub, &sadj)
                    .into_iter()
                    .find(|(vs, _)| vs.contains(&verts[0]))
                    .unwrap()
                    .1;
                assert!(rank >= 1, "a non-wrapping part hangs on node {v}");
            }
        }
    }
}

fn check_geometry(mesh: &Mesh) {
    let [lx, ly] = mesh.box_size;
    for n in &mesh.nodes {
        let [x, y] = n.position;
        assert!((0.0..lx).contains(&x), "x = {x}");
        match n.kind {
            NodeKind::Top => assert_eq!(y, ly),
            NodeKind::Bottom => assert_eq!(y, 0.0),
            _ => assert!((0.0..ly).contains(&y), "y = {y}"),
        }
    }
    for e in &mesh.elements {
        let d = mesh.reference_chord(e).unwrap();
        assert!(e.length > 1e-9, "zero-length element {e:?}");
        assert!(e.angle > -std::f64::consts::PI && e.angle <= std::f64::consts::PI);
        let (s, c) = e.angle.sin_cos();
        assert!((d[0] - e.length * c).abs() < 1e-12 && (d[1] - e.length * s).abs() < 1e-12);
        if mesh.model == BoundaryModel::UnitCell {
            assert_eq!(e.shift[1], 0);
        }
        assert!(e.rotations.iter().all(|r| r.index() < mesh.n_rotations));
    }
    if mesh.crosslinks == CrosslinkKind::Hinged {
        // At a crosslink node, two filaments never share a rotation; one filament always does.
        let mut seen: std::collections::HashMap<(usize, u32), usize> = Default::default();
        let mut owner: std::collections::HashMap<usize, u32> = Default::default();
        for e in &mesh.elements {
            for k in 0..2 {
                let (n, r) = (e.nodes[k].index(), e.rotations[k].index());
                if let Some(&prev) = seen.get(&(n, e.filament.0)) {
                    assert_eq!(prev, r);
                }
                seen.insert((n, e.filament.0), r);
                if let Some(&f) = owner.get(&r) {
                    assert_eq!(f, e.filament.0, "rotation shared by two filaments");
                }
                owner.insert(r, e.filament.0);
            }
        }
    } else {
        for e in &mesh.elements {
            assert_eq!(e.rotations[0].0, e.nodes[0].0);
            assert_eq!(e.rotations[1].0, e.nodes[1].0);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn periodic_shift_leaves_topology_unchanged(
        seed in any::<u64>(), lx in 2.0..4.0f64, ly in 2.0..4.0f64, rho in 4.0..12.0f64,
        ax in -5.0..5.0f64, ay in -5.0..5.0f64,
    ) {
        let mut net = gen(lx, ly, rho, seed, None);
        let specs: Vec<FilamentSpec> = net
            .filament_list()
            .filaments
            .into_iter()
            .map(|f| FilamentSpec { x: f.x + ax, y: f.y + ay, ..f })
            .collect();
        let mut moved = Network::from_filaments([lx, ly], specs).unwrap();
        let (a, b) = (crossing_set(&net), crossing_set(&moved));
        prop_assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(&b) {
            prop_assert_eq!((p.0, p.1), (q.0, q.1));
            prop_assert!((p.2 - q.2).abs() < 1e-9 && (p.3 - q.3).abs() < 1e-9);
        }
        prop_assert_eq!(net.segments.len(), moved.segments.len());
        prop_assert_eq!(net.stats().spanning, moved.stats().spanning);
        let r1 = net.prune(BoundaryModel::Periodic).unwrap().clone();
        let r2 = moved.prune(BoundaryModel::Periodic).unwrap().clone();
        prop_assert_eq!(r1.kept_pieces, r2.kept_pieces);
        prop_assert_eq!(r1.kept_crosslinks, r2.kept_crosslinks);
        prop_assert!((r1.kept_length - r2.kept_length).abs() < 1e-9);
    }

    #[test]
    fn pruning_is_idempotent_and_leaves_load_paths(
        seed in any::<u64>(), lx in 2.0..4.0f64, ly in 2.0..4.0f64, rho in 3.0..12.0f64,
        unit in any::<bool>(), undulated in any::<bool>(),
    ) {
        let model = if unit { BoundaryModel::UnitCell } else { BoundaryModel::Periodic };
        let mut net = gen(lx, ly, rho, seed, undulated.then_some(2.0));
        net.prune(model).unwrap();
        let first = net.pruning.clone().unwrap();
        let again = net.prune(model).unwrap().clone();
        for s in &again.steps {
            prop_assert_eq!(s.pieces, 0);
            prop_assert_eq!(s.crosslinks, 0);
        }
        prop_assert_eq!(&net.pruning.as_ref().unwrap().pieces, &first.pieces);
        // Removed length + kept length = total length.
        let removed: f64 = first.reports[0].steps.iter().map(|s| s.length).sum();
        let r = &first.reports[0];
        let dropped: f64 = net.stats().total_length - first.pieces.iter().map(|p| p.length()).sum::<f64>();
        prop_assert!((removed + r.kept_length + dropped - r.total_length).abs() < 1e-9);
        if !undulated {
            // One element per piece: the mesh graph is the pruned graph.
            let mesh = net.mesh(&MeshOptions { model, ..Default::default() }).unwrap();
            check_geometry(&mesh);
            check_load_paths(&mesh);
        }
    }

    #[test]
    fn mesh_geometry_rule_holds(
        seed in any::<u64>(), lx in 2.0..4.0f64, ly in 2.0..4.5f64, rho in 3.0..15.0f64,
        unit in any::<bool>(), hinged in any::<bool>(), prune in any::<bool>(),
        eps in 1usize..4, h in proptest::option::of(0.05..0.6f64), undulated in any::<bool>(),
        grading in prop_oneof![Just(0.0), 0.0..0.95f64],
    ) {
        let model = if unit { BoundaryModel::UnitCell } else { BoundaryModel::Periodic };
        let mut net = gen(lx, ly, rho, seed, undulated.then_some(1.0));
        if prune {
            net.prune(model).unwrap();
        }
        let mesh = net.mesh(&MeshOptions {
            model,
            crosslinks: if hinged { CrosslinkKind::Hinged } else { CrosslinkKind::Rigid },
            elements_per_segment: eps,
            max_element_length: h,
            min_element_length: None,
            grading,
        }).unwrap();
        check_geometry(&mesh);
        if let Some(h) = h {
            // Graded, the limit bounds the equal length d/n; a graded piece is at most
            // (1 + a) d/n, as g′(t) = 1 − a cos 2πt ≤ 1 + a.
            let most = h * (1.0 + grading) * (1.0 + 1e-9);
            prop_assert!(mesh.elements.iter().all(|e| e.length <= most));
        }
        // Element lengths add up to the meshed contour length for straight filaments.
        if !undulated {
            let meshed: f64 = mesh.elements.iter().map(|e| e.length).sum();
            let contour: f64 = match &net.pruning {
                Some(p) => p.kept_pieces().map(|p| p.length()).sum(),
                None => mikado_network::topology::pieces_for(&net, model).iter().map(|p| p.length()).sum(),
            };
            // A crosslink merged from several crossings (coincidence policy) sits at the first
            // of them, up to ~2 tolerances away from the other filaments' own points; one moved
            // onto a filament end (arc 0 or L) stays at the crossing, up to one tolerance from
            // that end's point.
            let tol = net.degeneracy.coincidence_tolerance;
            let merged_ends = mesh
                .elements
                .iter()
                .flat_map(|e| e.nodes)
                .filter(|n| match mesh.nodes[n.index()].kind {
                    NodeKind::Crosslink(c) => {
                        let x = &net.crosslinks[c.index()];
                        x.members.len() > 2
                            || x.members.iter().any(|m| {
                                m.arc == 0.0 || m.arc == net.filaments[m.filament.index()].length
                            })
                    }
                    _ => false,
                })
                .count();
            let allowed = 1e-9 * contour.max(1.0) + 4.0 * tol * merged_ends as f64;
            prop_assert!((meshed - contour).abs() < allowed, "{} vs {}", meshed, contour);
        }
    }
}

#[test]
fn unit_cell_cuts_at_the_plates() {
    // One vertical filament crossing y = 0 ≡ ly, crossed by two horizontal ones.
    let net = Network::from_filaments(
        [2.0, 2.0],
        vec![
            FilamentSpec::new(1.0, 0.1, 1.4, 1.0),
            FilamentSpec::new(1.0, 0.3, 0.0, 1.0),
            FilamentSpec::new(1.0, 1.85, 0.0, 1.0),
        ],
    )
    .unwrap();
    assert_eq!(net.crosslinks.len(), 2);
    let mesh = net
        .mesh(&MeshOptions {
            model: BoundaryModel::UnitCell,
            ..Default::default()
        })
        .unwrap();
    check_geometry(&mesh);
    let tops = mesh
        .nodes
        .iter()
        .filter(|n| n.kind == NodeKind::Top)
        .count();
    let bottoms = mesh
        .nodes
        .iter()
        .filter(|n| n.kind == NodeKind::Bottom)
        .count();
    assert_eq!((tops, bottoms), (1, 1));
    // The periodic mesh of the same network has one element crossing the edge instead.
    let p = net.mesh(&MeshOptions::default()).unwrap();
    assert!(p.elements.iter().any(|e| e.shift[1] != 0));
    assert_eq!(p.elements.len() + 1, mesh.elements.len());
}
