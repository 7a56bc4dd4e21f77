//! Meshing a network into the [`Mesh`] of two-node beam elements.

use crate::error::NetworkError;
use crate::filament::wrap2;
use crate::mesh::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
use crate::options::MeshOptions;
use crate::topology::{self, image, Endpoint, Piece};
use crate::Network;
use mikado_core::{CrosslinkId, FilamentId, NodeId, RotationId};

pub(crate) fn mesh(net: &Network, opts: &MeshOptions) -> Result<Mesh, NetworkError> {
    opts.validate()?;
    let b = net.box_size;
    let tol = net.degeneracy.coincidence_tolerance;
    let owned;
    let pieces: Vec<&Piece> = match &net.pruning {
        Some(p) => {
            if p.model != opts.model {
                return Err(NetworkError::PruningModelMismatch {
                    pruned: p.model,
                    requested: opts.model,
                });
            }
            p.kept_pieces().collect()
        }
        None => {
            owned = topology::pieces(net, opts.model);
            owned.iter().collect()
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
    // Buffers reused from piece to piece: breakpoints, refined breakpoints, the unwrapped
    // position of each breakpoint, node ids.
    let mut fine: Vec<f64> = Vec::new();
    let mut refined: Vec<f64> = Vec::new();
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut ids: Vec<NodeId> = Vec::new();
    let mut node_pos: Vec<[f64; 2]> = Vec::new();
    for piece in pieces {
        let f = &net.filaments[piece.filament.index()];
        let [s0, s1] = piece.arcs;
        // Breakpoints: chain corners inside the piece and the equal subdivision points.
        arcs.clear();
        arcs.push((s0, true));
        for &a in &f.arcs[1..f.arcs.len() - 1] {
            if a > s0 + tol && a < s1 - tol {
                arcs.push((a, true));
            }
        }
        let m = opts.elements_per_segment.min(most_pieces(s1 - s0));
        for k in 1..m {
            arcs.push((s0 + (s1 - s0) * k as f64 / m as f64, false));
        }
        arcs.push((s1, true));
        arcs.sort_by(|x, y| crate::topology::cmp_arc(x.0, y.0));
        let gap = tol.max(floor);
        fine.clear();
        fine.push(s0);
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
        fine.push(s1);
        if let Some(h) = opts.max_element_length {
            refined.clear();
            refined.push(fine[0]);
            for w in fine.windows(2) {
                let d = w[1] - w[0];
                let n = ((d / h).ceil().max(1.0) as usize).min(most_pieces(d));
                for k in 1..n {
                    refined.push(w[0] + d * k as f64 / n as f64);
                }
                refined.push(w[1]);
            }
            std::mem::swap(&mut fine, &mut refined);
        }
        // Nodes.
        ids.clear();
        points.clear();
        node_pos.clear();
        let last = fine.len() - 1;
        for (i, &s) in fine.iter().enumerate() {
            let end = if i == 0 {
                Some(piece.ends[0])
            } else if i == last {
                Some(piece.ends[1])
            } else {
                None
            };
            let p = f.point_at(s);
            points.push(p);
            let id = match end {
                Some(Endpoint::Crosslink(c)) => match xl[c.index()] {
                    (Some(n), _) => n,
                    (None, position) => {
                        let n = new_node(
                            &mut nodes,
                            &mut node_rot,
                            position,
                            NodeKind::Crosslink(CrosslinkId(c.0)),
                        );
                        xl[c.index()].0 = Some(n);
                        n
                    }
                },
                Some(Endpoint::Bottom) => new_node(
                    &mut nodes,
                    &mut node_rot,
                    [wrap2(p, b)[0], 0.0],
                    NodeKind::Bottom,
                ),
                Some(Endpoint::Top) => new_node(
                    &mut nodes,
                    &mut node_rot,
                    [wrap2(p, b)[0], b[1]],
                    NodeKind::Top,
                ),
                Some(Endpoint::Free) | None => {
                    new_node(&mut nodes, &mut node_rot, wrap2(p, b), NodeKind::Interior)
                }
            };
            ids.push(id);
            node_pos.push(match end {
                Some(Endpoint::Crosslink(c)) => xl[c.index()].1,
                _ => nodes[id.index()].position,
            });
        }
        // Elements.
        for i in 0..last {
            let (na, nb) = (ids[i], ids[i + 1]);
            let (wa, wb) = (node_pos[i], node_pos[i + 1]);
            let ka = image(points[i], wa, b);
            let kb = image(points[i + 1], wb, b);
            let shift = [kb[0] - ka[0], kb[1] - ka[1]];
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
