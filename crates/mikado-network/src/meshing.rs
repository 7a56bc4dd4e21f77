//! Meshing a network into the [`Mesh`] of two-node beam elements.

use crate::error::NetworkError;
use crate::filament::wrap2;
use crate::mesh::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
use crate::options::MeshOptions;
use crate::topology::{self, image, Endpoint, Piece};
use crate::Network;
use mikado_core::{CrosslinkId, FilamentId, NodeId, RotationId, SegmentId};
use std::f64::consts::TAU;

/// A node of the piece being meshed: its id, its position (wrapped into the box), and the
/// integer image of the piece's unwrapped point there.
#[derive(Clone, Copy)]
struct NodeRec {
    id: NodeId,
    position: [f64; 2],
    image: [i32; 2],
}

/// Meshes `net`; `segment_limits` (sorted by segment, lengths finite and > 0, checked by the caller)
/// lowers the maximum element length of the segments it lists.
pub(crate) fn mesh(
    net: &Network,
    opts: &MeshOptions,
    segment_limits: &[(SegmentId, f64)],
) -> Result<Mesh, NetworkError> {
    opts.validate()?;
    let b = net.box_size;
    let tol = net.degeneracy.coincidence_tolerance;
    let owned;
    // All pieces; the removed ones (of a pruned network) are skipped below.
    let pieces: &[Piece] = match &net.pruning {
        Some(p) => {
            if p.model != opts.model {
                return Err(NetworkError::PruningModelMismatch {
                    pruned: p.model,
                    requested: opts.model,
                });
            }
            &p.pieces
        }
        None => {
            owned = topology::pieces(net, opts.model);
            &owned
        }
    };
    // Typical size: a node per crosslink and one element per piece (the default mesh).
    let mut nodes: Vec<MeshNode> = Vec::with_capacity(net.crosslinks.len());
    let mut elements: Vec<MeshElement> = Vec::with_capacity(pieces.len());
    // Per crosslink its node (once made) and its position, side by side: read together at
    // random (pieces come by filament), they cost one cache miss instead of two.
    let mut xl: Vec<(Option<NodeId>, [f64; 2])> =
        net.crosslinks.iter().map(|c| (None, c.position)).collect();
    // Per node, the rotations handed out (hinged: one per filament at a crosslink; left empty
    // for rigid crosslinks, whose rotation is the node's).
    let mut node_rot: Vec<Vec<(FilamentId, RotationId)>> = Vec::new();
    let mut n_rot = 0usize;
    let hinged = opts.crosslinks == CrosslinkKind::Hinged;

    let new_node = |nodes: &mut Vec<MeshNode>,
                    node_rot: &mut Vec<Vec<(FilamentId, RotationId)>>,
                    position: [f64; 2],
                    kind: NodeKind|
     -> NodeId {
        let id = NodeId::new(nodes.len());
        nodes.push(MeshNode { position, kind });
        if hinged {
            node_rot.push(Vec::new());
        }
        id
    };
    let mut rotation = |node_rot: &mut Vec<Vec<(FilamentId, RotationId)>>,
                        nodes: &[MeshNode],
                        n: NodeId,
                        f: FilamentId|
     -> RotationId {
        if !hinged {
            return RotationId(n.0);
        }
        let per_filament = matches!(nodes[n.index()].kind, NodeKind::Crosslink(_));
        let list = &mut node_rot[n.index()];
        if let Some(&(_, r)) = list.iter().find(|(g, _)| !per_filament || *g == f) {
            return r;
        }
        let r = RotationId::new(n_rot);
        n_rot += 1;
        list.push((f, r));
        r
    };

    // The floor on subdivided elements (0: none), and the most pieces it lets a length `d` be
    // cut into (at least one; `as` saturates for a vanishing floor).
    let floor = opts.min_element_length.unwrap_or(0.0);
    let most_pieces = |d: f64| -> usize {
        if floor > 0.0 {
            (d / floor).floor().max(1.0) as usize
        } else {
            usize::MAX
        }
    };
    // Breakpoints as (arc, needed): needed ones are the geometry's (piece ends, chain corners),
    // the others subdivision points that the floor may drop.
    let mut arcs: Vec<(f64, bool)> = Vec::new();
    // Buffers reused from piece to piece: breakpoints, refined breakpoints, and per node of the
    // piece its record (computed once, although an element end and the next element's start
    // share it).
    let mut fine: Vec<f64> = Vec::new();
    let mut refined: Vec<f64> = Vec::new();
    let mut recs: Vec<NodeRec> = Vec::new();
    // The last node of the previous piece, with its filament and arc: the next piece on the
    // same filament starts at the same crosslink, whose node, position and image are the same.
    let mut last: Option<(FilamentId, u64, CrosslinkId, NodeRec)> = None;
    // The crosslink entries of the pieces ahead are loaded in a tight loop a batch at a time, so
    // that their cache misses overlap instead of stalling the piece loop one by one (the
    // values are only combined into `warm`, which keeps the loads).
    const AHEAD: usize = 32;
    let mut warm = 0u64;
    for (pi, piece) in pieces.iter().enumerate() {
        if pi % AHEAD == 0 {
            for q in pieces.iter().skip(pi + AHEAD).take(AHEAD) {
                for e in q.ends {
                    if let Endpoint::Crosslink(c) = e {
                        // No branch on the loaded value, so that nothing waits for it.
                        warm ^= xl[c.index()].1[0].to_bits();
                    }
                }
            }
        }
        if piece.removed.is_some() {
            continue;
        }
        let f = &net.filaments[piece.filament.index()];
        let [s0, s1] = piece.arcs;
        // Breakpoints: chain corners inside the piece and the equal subdivision points.
        let m = opts.elements_per_segment.min(most_pieces(s1 - s0));
        fine.clear();
        fine.push(s0);
        if f.arcs.len() > 2 || m > 1 {
            arcs.clear();
            arcs.push((s0, true));
            for &a in &f.arcs[1..f.arcs.len() - 1] {
                if a > s0 + tol && a < s1 - tol {
                    arcs.push((a, true));
                }
            }
            let a = window_grading(opts.grading, s1 - s0, m, floor);
            for k in 1..m {
                arcs.push((subdivision_point(s0, s1 - s0, k, m, a), false));
            }
            arcs.push((s1, true));
            arcs.sort_by(|x, y| crate::topology::cmp_arc(x.0, y.0));
            let gap = tol.max(floor);
            for (i, &(a, needed)) in arcs.iter().enumerate().take(arcs.len() - 1).skip(1) {
                let kept = if needed {
                    a - fine[fine.len() - 1] >= tol && s1 - a >= tol
                } else {
                    // The next needed breakpoint (s1 at the latest) must stay `floor` away too.
                    let next = arcs[i + 1..].iter().find(|x| x.1).map_or(s1, |x| x.0);
                    a - fine[fine.len() - 1] >= gap && s1 - a >= tol && next - a >= floor
                };
                if kept {
                    fine.push(a);
                }
            }
        }
        // (A straight piece without subdivision points has only its ends, in this order.)
        fine.push(s1);
        let own = piece.segment.and_then(|sg| {
            segment_limits
                .binary_search_by_key(&sg, |r| r.0)
                .ok()
                .map(|k| segment_limits[k].1)
        });
        let limit = match (opts.max_element_length, own) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        if let Some(h) = limit {
            refined.clear();
            refined.push(fine[0]);
            for w in fine.windows(2) {
                let d = w[1] - w[0];
                let n = ((d / h).ceil().max(1.0) as usize).min(most_pieces(d));
                let a = window_grading(opts.grading, d, n, floor);
                for k in 1..n {
                    refined.push(subdivision_point(w[0], d, k, n, a));
                }
                refined.push(w[1]);
            }
            std::mem::swap(&mut fine, &mut refined);
        }
        // Nodes.
        recs.clear();
        let last_i = fine.len() - 1;
        for (i, &s) in fine.iter().enumerate() {
            let end = if i == 0 {
                Some(piece.ends[0])
            } else if i == last_i {
                Some(piece.ends[1])
            } else {
                None
            };
            if let (0, Some(Endpoint::Crosslink(c)), Some((lf, ls, lc, rec))) = (i, end, &last) {
                if *lf == piece.filament && *ls == s.to_bits() && *lc == c {
                    recs.push(*rec);
                    continue;
                }
            }
            let p = f.point_at(s);
            let (id, position) = match end {
                Some(Endpoint::Crosslink(c)) => match xl[c.index()] {
                    (Some(n), position) => (n, position),
                    (None, position) => {
                        let n = new_node(
                            &mut nodes,
                            &mut node_rot,
                            position,
                            NodeKind::Crosslink(CrosslinkId(c.0)),
                        );
                        xl[c.index()].0 = Some(n);
                        (n, position)
                    }
                },
                Some(Endpoint::Bottom) => {
                    let position = [wrap2(p, b)[0], 0.0];
                    let n = new_node(&mut nodes, &mut node_rot, position, NodeKind::Bottom);
                    (n, position)
                }
                Some(Endpoint::Top) => {
                    let position = [wrap2(p, b)[0], b[1]];
                    let n = new_node(&mut nodes, &mut node_rot, position, NodeKind::Top);
                    (n, position)
                }
                Some(Endpoint::Free) | None => {
                    let position = wrap2(p, b);
                    let n = new_node(&mut nodes, &mut node_rot, position, NodeKind::Interior);
                    (n, position)
                }
            };
            recs.push(NodeRec {
                id,
                position,
                image: image(p, position, b),
            });
        }
        last = match piece.ends[1] {
            Endpoint::Crosslink(c) => Some((piece.filament, s1.to_bits(), c, recs[last_i])),
            _ => None,
        };
        // Elements.
        for i in 0..last_i {
            let (ra, rb) = (recs[i], recs[i + 1]);
            let (na, nb) = (ra.id, rb.id);
            let (wa, wb) = (ra.position, rb.position);
            let shift = [rb.image[0] - ra.image[0], rb.image[1] - ra.image[1]];
            if opts.model == BoundaryModel::UnitCell && shift[1] != 0 {
                return Err(NetworkError::DegenerateElement {
                    filament: piece.filament,
                    arc: fine[i],
                    reason: "a unit-cell element would cross the plates (a crosslink lies within \
                             rounding of y = 0)",
                });
            }
            let d = [
                wb[0] + f64::from(shift[0]) * b[0] - wa[0],
                wb[1] + f64::from(shift[1]) * b[1] - wa[1],
            ];
            let length = d[0].hypot(d[1]);
            if length.is_nan() || length <= 1e-12 * f.length || (na == nb && shift == [0, 0]) {
                return Err(NetworkError::DegenerateElement {
                    filament: piece.filament,
                    arc: fine[i],
                    reason: "zero-length element",
                });
            }
            let mut angle = d[1].atan2(d[0]);
            if angle <= -std::f64::consts::PI {
                angle = std::f64::consts::PI;
            }
            let ra = rotation(&mut node_rot, &nodes, na, piece.filament);
            let rb = rotation(&mut node_rot, &nodes, nb, piece.filament);
            elements.push(MeshElement {
                nodes: [na, nb],
                rotations: [ra, rb],
                filament: piece.filament,
                segment: piece.segment,
                length,
                angle,
                shift,
            });
        }
    }
    std::hint::black_box(warm);
    let n_rotations = if hinged { n_rot } else { nodes.len() };
    Ok(Mesh {
        box_size: b,
        model: opts.model,
        crosslinks: opts.crosslinks,
        nodes,
        elements,
        n_rotations,
    })
}

/// Point `k` of the subdivision of the interval `[w0, w0 + d]` into `n` pieces with the grading
/// `a` ([`MeshOptions::grading`]): `w0 + d · g(k/n)`, `g(t) = t − a sin(2πt)/(2π)`. With `a = 0`
/// it is the equal subdivision, computed as it always was (`w0 + d · k / n`), so that an ungraded
/// mesh is the same bit for bit.
fn subdivision_point(w0: f64, d: f64, k: usize, n: usize, a: f64) -> f64 {
    if a == 0.0 {
        w0 + d * k as f64 / n as f64
    } else {
        let t = k as f64 / n as f64;
        w0 + d * (t - a * (TAU * t).sin() / TAU)
    }
}

/// The grading used on an interval of length `d` cut into `n` pieces: `a`, or 0 (equal pieces)
/// when the shortest graded pieces (the first and the last: `g′(t) = 1 − a cos 2πt` is smallest
/// at the ends) would be shorter than `floor`, which the equal pieces `d/n` respect; 0 for
/// `n ≤ 2`, where grading moves no point (`g(1/2) = 1/2`). (Not a grading lowered until the end
/// pieces equal the floor: a crosslink merged from nearby crossings sits up to the merge distance
/// from the filament's own point, which would put such end elements below the floor.)
fn window_grading(a: f64, d: f64, n: usize, floor: f64) -> f64 {
    if a == 0.0 || n <= 2 {
        return 0.0;
    }
    let t = 1.0 / n as f64;
    if d * (t - a * (TAU * t).sin() / TAU) < floor {
        0.0
    } else {
        a
    }
}
