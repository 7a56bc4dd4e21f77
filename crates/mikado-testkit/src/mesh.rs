//! Test meshes: hand-built meshes of random straight filaments in a periodic box (RVE) or a box
//! periodic in e1 with plates at y = 0, ly (unit cell), with crosslinks at every crossing,
//! dangling ends trimmed and only the largest (RVE) or plate-connected (unit cell) cluster kept
//! ([`build_mesh`], independent of `mikado-network`'s generator and pruning, so that the tests
//! of the crates above it do not test the network crate through themselves); and networks from
//! that generator ([`network`], [`generated_network`], [`generated`]).

use mikado_core::{FilamentId, NodeId, RotationId, Section};
use mikado_network::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
use mikado_network::{FilamentCount, GeneratorOptions, MeshOptions, Network};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A straight filament in unwrapped coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Fil {
    /// Start point (units of L).
    pub start: [f64; 2],
    /// Direction, radians from e1.
    pub angle: f64,
    /// Length (units of L).
    pub length: f64,
}

impl Fil {
    fn point(&self, t: f64) -> [f64; 2] {
        [
            self.start[0] + t * self.length * self.angle.cos(),
            self.start[1] + t * self.length * self.angle.sin(),
        ]
    }
}

/// `n` filaments of `length` with starts uniform in the box `bx` and angles uniform in [0, π),
/// from a ChaCha8 stream seeded with `seed` (the same filaments for the same seed).
pub fn random_filaments(n: usize, length: f64, bx: [f64; 2], seed: u64) -> Vec<Fil> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| Fil {
            start: [rng.random::<f64>() * bx[0], rng.random::<f64>() * bx[1]],
            angle: rng.random::<f64>() * std::f64::consts::PI,
            length,
        })
        .collect()
}

/// Anchor on a piece: parameter t and the anchor's key.
#[derive(Clone, Copy, Debug)]
struct Anchor {
    t: f64,
    node: usize,
    /// Unwrapped point on this piece.
    p: [f64; 2],
}

fn seg_intersect(p: [f64; 2], r: [f64; 2], q: [f64; 2], s: [f64; 2]) -> Option<(f64, f64)> {
    let cross = r[0] * s[1] - r[1] * s[0];
    if cross.abs() < 1e-12 {
        return None;
    }
    let qp = [q[0] - p[0], q[1] - p[1]];
    let t = (qp[0] * s[1] - qp[1] * s[0]) / cross;
    let u = (qp[0] * r[1] - qp[1] * r[0]) / cross;
    if t > 1e-9 && t < 1.0 - 1e-9 && u > 1e-9 && u < 1.0 - 1e-9 {
        Some((t, u))
    } else {
        None
    }
}

fn wrap(v: f64, l: f64) -> f64 {
    let w = v.rem_euclid(l);
    if w >= l {
        0.0
    } else {
        w
    }
}

/// Builds a mesh of `fils` in the box `bx` (see the module docs): a crosslink of `kind` at every
/// crossing, `elements_per_segment` ≥ 1 equal elements between consecutive anchors.
pub fn build_mesh(
    fils: &[Fil],
    bx: [f64; 2],
    model: BoundaryModel,
    kind: CrosslinkKind,
    elements_per_segment: usize,
) -> Mesh {
    // Pieces: for the unit cell, cut each filament at y = k ly and move the piece into the band.
    struct Piece {
        a: [f64; 2],
        b: [f64; 2],
        plate_a: Option<NodeKind>,
        plate_b: Option<NodeKind>,
        filament: usize,
    }
    let mut pieces = Vec::new();
    for (fi, f) in fils.iter().enumerate() {
        let (p0, p1) = (f.point(0.0), f.point(1.0));
        match model {
            BoundaryModel::Periodic => pieces.push(Piece {
                a: p0,
                b: p1,
                plate_a: None,
                plate_b: None,
                filament: fi,
            }),
            BoundaryModel::UnitCell => {
                let ly = bx[1];
                let (ylo, yhi) = (p0[1].min(p1[1]), p0[1].max(p1[1]));
                let mut cuts = vec![0.0];
                let k0 = (ylo / ly).floor() as i64;
                let k1 = (yhi / ly).floor() as i64;
                for k in (k0 + 1)..=k1 {
                    let y = k as f64 * ly;
                    cuts.push((y - p0[1]) / (p1[1] - p0[1]));
                }
                cuts.push(1.0);
                cuts.sort_by(|a, b| a.partial_cmp(b).unwrap());
                for w in cuts.windows(2) {
                    let (ta, tb) = (w[0], w[1]);
                    if tb - ta < 1e-9 {
                        continue;
                    }
                    let (a, b) = (f.point(ta), f.point(tb));
                    let band = ((0.5 * (a[1] + b[1])) / ly).floor();
                    let off = band * ly;
                    let a = [a[0], a[1] - off];
                    let b = [b[0], b[1] - off];
                    let plate = |y: f64| {
                        if y.abs() < 1e-9 {
                            Some(NodeKind::Bottom)
                        } else if (y - ly).abs() < 1e-9 {
                            Some(NodeKind::Top)
                        } else {
                            None
                        }
                    };
                    let snap = |y: f64| {
                        if plate(y).is_some() {
                            y.round_ties_even_to(ly)
                        } else {
                            y
                        }
                    };
                    pieces.push(Piece {
                        a: [a[0], snap(a[1])],
                        b: [b[0], snap(b[1])],
                        plate_a: plate(a[1]),
                        plate_b: plate(b[1]),
                        filament: fi,
                    });
                }
            }
        }
    }
    // Crossings.
    let mut anchors: Vec<Vec<Anchor>> = pieces.iter().map(|_| Vec::new()).collect();
    let mut node_pos: Vec<[f64; 2]> = Vec::new();
    let mut node_kind: Vec<NodeKind> = Vec::new();
    let ky_range: Vec<i32> = match model {
        BoundaryModel::Periodic => (-2..=2).collect(),
        BoundaryModel::UnitCell => vec![0],
    };
    let mut n_xl = 0u32;
    for i in 0..pieces.len() {
        for j in (i + 1)..pieces.len() {
            for kx in -2..=2 {
                for &ky in &ky_range {
                    let off = [kx as f64 * bx[0], ky as f64 * bx[1]];
                    let (pi, pj) = (&pieces[i], &pieces[j]);
                    let r = [pi.b[0] - pi.a[0], pi.b[1] - pi.a[1]];
                    let q = [pj.a[0] + off[0], pj.a[1] + off[1]];
                    let s = [pj.b[0] - pj.a[0], pj.b[1] - pj.a[1]];
                    if let Some((t, u)) = seg_intersect(pi.a, r, q, s) {
                        let p = [pi.a[0] + t * r[0], pi.a[1] + t * r[1]];
                        let pj_pt = [p[0] - off[0], p[1] - off[1]];
                        let id = node_pos.len();
                        node_pos.push([wrap(p[0], bx[0]), wrap(p[1], bx[1])]);
                        node_kind.push(NodeKind::Crosslink(mikado_core::CrosslinkId(n_xl)));
                        n_xl += 1;
                        anchors[i].push(Anchor { t, node: id, p });
                        anchors[j].push(Anchor {
                            t: u,
                            node: id,
                            p: pj_pt,
                        });
                    }
                }
            }
        }
    }
    // Plate anchors.
    for (i, pc) in pieces.iter().enumerate() {
        for (t, p, pl) in [(0.0, pc.a, pc.plate_a), (1.0, pc.b, pc.plate_b)] {
            if let Some(k) = pl {
                let id = node_pos.len();
                let y = if k == NodeKind::Top { bx[1] } else { 0.0 };
                node_pos.push([wrap(p[0], bx[0]), y]);
                node_kind.push(k);
                anchors[i].push(Anchor {
                    t,
                    node: id,
                    p: [p[0], y],
                });
            }
        }
    }
    // Segments between consecutive anchors (dangling ends dropped).
    struct Seg {
        a: Anchor,
        b: Anchor,
        filament: usize,
    }
    let mut segs = Vec::new();
    for (i, an) in anchors.iter_mut().enumerate() {
        an.sort_by(|x, y| x.t.partial_cmp(&y.t).unwrap());
        for w in an.windows(2) {
            segs.push(Seg {
                a: w[0],
                b: w[1],
                filament: pieces[i].filament,
            });
        }
    }
    // Prune dangling segments repeatedly: a crosslink node of degree 1 is a free end.
    loop {
        let mut deg = vec![0usize; node_pos.len()];
        for s in &segs {
            deg[s.a.node] += 1;
            deg[s.b.node] += 1;
        }
        let before = segs.len();
        segs.retain(|s| {
            let plate = |n: usize| matches!(node_kind[n], NodeKind::Top | NodeKind::Bottom);
            (deg[s.a.node] > 1 || plate(s.a.node)) && (deg[s.b.node] > 1 || plate(s.b.node))
        });
        if segs.len() == before {
            break;
        }
    }
    // Keep the cluster(s): RVE the largest; unit cell those touching a plate.
    let nn = node_pos.len();
    let mut parent: Vec<usize> = (0..nn).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while p[r] != r {
            r = p[r];
        }
        let mut y = x;
        while p[y] != r {
            let n = p[y];
            p[y] = r;
            y = n;
        }
        r
    }
    for s in &segs {
        let (ra, rb) = (find(&mut parent, s.a.node), find(&mut parent, s.b.node));
        if ra != rb {
            parent[ra] = rb;
        }
    }
    let mut keep_root = vec![false; nn];
    match model {
        BoundaryModel::Periodic => {
            let mut count = vec![0usize; nn];
            for s in &segs {
                count[find(&mut parent, s.a.node)] += 1;
            }
            if let Some((r, _)) = count.iter().enumerate().max_by_key(|(_, c)| **c) {
                keep_root[r] = true;
            }
        }
        BoundaryModel::UnitCell => {
            for n in 0..nn {
                if matches!(node_kind[n], NodeKind::Top | NodeKind::Bottom) {
                    let r = find(&mut parent, n);
                    keep_root[r] = true;
                }
            }
        }
    }
    segs.retain(|s| keep_root[find(&mut parent, s.a.node)]);

    // Renumber nodes; rotations; elements.
    let mut new_id = vec![usize::MAX; nn];
    let mut nodes = Vec::new();
    for s in &segs {
        for n in [s.a.node, s.b.node] {
            if new_id[n] == usize::MAX {
                new_id[n] = nodes.len();
                nodes.push(MeshNode {
                    position: node_pos[n],
                    kind: node_kind[n],
                });
            }
        }
    }
    let mut n_rot = 0usize;
    let mut node_rot: Vec<Option<usize>> = vec![None; nodes.len()];
    let mut hinge_rot: std::collections::HashMap<(usize, usize), usize> = Default::default();
    let mut rot_of = |node: usize,
                      filament: usize,
                      nodes: &[MeshNode],
                      node_rot: &mut Vec<Option<usize>>|
     -> usize {
        let hinged =
            kind == CrosslinkKind::Hinged && matches!(nodes[node].kind, NodeKind::Crosslink(_));
        if node_rot.len() < nodes.len() {
            node_rot.resize(nodes.len(), None);
        }
        if hinged {
            *hinge_rot.entry((node, filament)).or_insert_with(|| {
                n_rot += 1;
                n_rot - 1
            })
        } else {
            *node_rot[node].get_or_insert_with(|| {
                n_rot += 1;
                n_rot - 1
            })
        }
    };
    let mut elements = Vec::new();
    for s in &segs {
        let (na, nb) = (new_id[s.a.node], new_id[s.b.node]);
        let m = elements_per_segment;
        let mut prev = (na, s.a.p);
        for k in 1..=m {
            let t = k as f64 / m as f64;
            let p = [
                s.a.p[0] + t * (s.b.p[0] - s.a.p[0]),
                s.a.p[1] + t * (s.b.p[1] - s.a.p[1]),
            ];
            let cur = if k == m {
                nb
            } else {
                nodes.push(MeshNode {
                    position: [wrap(p[0], bx[0]), wrap(p[1], bx[1])],
                    kind: NodeKind::Interior,
                });
                nodes.len() - 1
            };
            let pos = |n: usize| nodes[n].position;
            let d = [p[0] - prev.1[0], p[1] - prev.1[1]];
            let shift = [
                ((d[0] - (pos(cur)[0] - pos(prev.0)[0])) / bx[0]).round() as i32,
                ((d[1] - (pos(cur)[1] - pos(prev.0)[1])) / bx[1]).round() as i32,
            ];
            let ra = rot_of(prev.0, s.filament, &nodes, &mut node_rot);
            let rb = rot_of(cur, s.filament, &nodes, &mut node_rot);
            elements.push(MeshElement {
                nodes: [NodeId::new(prev.0), NodeId::new(cur)],
                rotations: [RotationId::new(ra), RotationId::new(rb)],
                filament: FilamentId::new(s.filament),
                segment: None,
                length: d[0].hypot(d[1]),
                angle: d[1].atan2(d[0]),
                shift,
            });
            prev = (cur, p);
        }
    }
    Mesh {
        box_size: bx,
        model,
        crosslinks: kind,
        nodes,
        elements,
        n_rotations: n_rot,
    }
}

trait RoundPlate {
    fn round_ties_even_to(self, ly: f64) -> f64;
}
impl RoundPlate for f64 {
    /// Snap a plate coordinate to exactly 0 or ly.
    fn round_ties_even_to(self, ly: f64) -> f64 {
        if (self - ly).abs() < 1e-9 {
            ly
        } else {
            0.0
        }
    }
}

/// A small periodic RVE mesh: `n` filaments of length 1 in a `b × b` box ([`build_mesh`] of
/// [`random_filaments`]).
pub fn rve_mesh(n: usize, b: f64, seed: u64, kind: CrosslinkKind, eps: usize) -> Mesh {
    random_mesh(BoundaryModel::Periodic, n, b, seed, kind, eps)
}

/// A small unit-cell mesh: as [`rve_mesh`], with plates at `y = 0, b`.
pub fn unit_cell_mesh(n: usize, b: f64, seed: u64, kind: CrosslinkKind, eps: usize) -> Mesh {
    random_mesh(BoundaryModel::UnitCell, n, b, seed, kind, eps)
}

/// A `model` mesh: [`build_mesh`] of `n` [`random_filaments`] of length 1 in a `b × b` box.
fn random_mesh(
    model: BoundaryModel,
    n: usize,
    b: f64,
    seed: u64,
    kind: CrosslinkKind,
    eps: usize,
) -> Mesh {
    let bx = [b, b];
    build_mesh(&random_filaments(n, 1.0, bx, seed), bx, model, kind, eps)
}

/// The same mesh scaled by `s` (positions, lengths, box).
pub fn scaled(mesh: &Mesh, s: f64) -> Mesh {
    let mut m = mesh.clone();
    m.box_size = [mesh.box_size[0] * s, mesh.box_size[1] * s];
    for n in &mut m.nodes {
        n.position = [n.position[0] * s, n.position[1] * s];
    }
    for e in &mut m.elements {
        e.length *= s;
    }
    m
}

/// A network from mikado-network's generator at density `density` (ρ̄ = N L²/A) in a `b × b`
/// box, seeded with `seed`, default generator options otherwise; not pruned.
pub fn network(density: f64, b: f64, seed: u64) -> Network {
    Network::generate(&GeneratorOptions {
        box_size: [b, b],
        count: FilamentCount::Density(density),
        seed,
        ..GeneratorOptions::default()
    })
    .expect("the generator accepts a finite positive density and box")
}

/// [`network`], pruned for `model`.
pub fn generated_network(density: f64, b: f64, seed: u64, model: BoundaryModel) -> Network {
    let mut net = network(density, b, seed);
    net.prune(model)
        .expect("a generated network has finite arcs");
    net
}

/// [`generated_network`], meshed with `eps` elements per segment and crosslinks of `kind`.
pub fn generated(
    density: f64,
    b: f64,
    seed: u64,
    model: BoundaryModel,
    kind: CrosslinkKind,
    eps: usize,
) -> Mesh {
    generated_network(density, b, seed, model)
        .mesh(&MeshOptions {
            model,
            crosslinks: kind,
            elements_per_segment: eps,
            ..MeshOptions::default()
        })
        .unwrap()
}

/// The section of a filament with `EA = 1` and bending length `l_b = √(EI/EA)` (units of L).
pub fn section(lb: f64) -> Section {
    Section::from_bending_length(1.0, lb).expect("a finite positive bending length")
}

/// The length of the shortest element of `mesh` (∞ without elements).
pub fn shortest_element(mesh: &Mesh) -> f64 {
    mesh.elements
        .iter()
        .map(|e| e.length)
        .fold(f64::INFINITY, f64::min)
}

/// The length of the longest element of `mesh` (0 without elements).
pub fn longest_element(mesh: &Mesh) -> f64 {
    mesh.elements.iter().map(|e| e.length).fold(0.0, f64::max)
}
