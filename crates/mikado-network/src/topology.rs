//! Topology of a network: segments, pieces, the crosslink graph, and pruning.
//!
//! # Segments and pieces
//! A [`Segment`] is the section of a filament between two consecutive crosslinks; the sections
//! before the first and after the last crosslink are the *dangling ends*. A [`Piece`] is what
//! the mesher turns into elements: in the periodic model the segments and dangling ends; in the
//! unit-cell model these are further cut where the filament crosses the plate line `y = 0 ≡ ly`,
//! with a [`Endpoint::Top`] end on the side below the cut and a [`Endpoint::Bottom`] end on the
//! side above it. Fragments shorter than the coincidence tolerance between a cut and a free end
//! are dropped.
//!
//! # The graph
//! Vertices are the crosslinks, plus (unit cell) one vertex for the bottom plate and one for the
//! top plate, both rigid. Edges are the pieces between two such vertices; each carries the
//! integer image shift between its ends (`shift` of the far end seen from the near end).
//!
//! # Pruning (in this order, each step reported)
//! 1. [`PruneStep::DanglingEnds`]: every piece with a free end.
//! 2. [`PruneStep::Hanging`]: repeatedly, whatever hangs on a single node: first vertices of
//!    degree one (the plates excepted) with their edge; then every leaf block of the
//!    block–cut-vertex tree (a biconnected part attached to the rest through one cut vertex)
//!    that cannot carry load through that single node: in the periodic model a block none of
//!    whose cycles wraps the torus (all cycle image shifts zero); in the unit cell a block that
//!    touches no plate other than through its cut vertex. Repeated until nothing changes.
//! 3. [`PruneStep::Clusters`]: whole connected clusters that cannot carry load. Periodic: a
//!    cluster is kept only if the image shifts of its cycles span both directions (rank 2, which
//!    implies that some cycle has a non-zero net shift in x and some in y; a cluster that wraps
//!    only along one line, even a diagonal one, is a loose strand and is removed). Unit cell: the
//!    cluster must contain both plates.
//!
//! The result is a fixed point of the three steps, so pruning is idempotent; every kept crosslink
//! has degree ≥ 2 in the kept graph. Because in 2-D every crossing is a crosslink, two disjoint
//! clusters cannot both wrap with rank 2, so the periodic model keeps at most one cluster (unless
//! the degeneracy policy dropped crossings).

use crate::filament::{wrap2, Filament};
use crate::graph;
use crate::mesh::BoundaryModel;
use crate::{Crosslink, Network};
use mikado_core::{CrosslinkId, FilamentId, SegmentId};
use serde::{Deserialize, Serialize};

/// A section of a filament between two consecutive crosslinks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// The filament.
    pub filament: FilamentId,
    /// Arc lengths of its two ends, increasing.
    pub arcs: [f64; 2],
    /// Crosslinks at its two ends.
    pub crosslinks: [CrosslinkId; 2],
    /// Contour length (`arcs[1] − arcs[0]`, > 0).
    pub length: f64,
    /// Integer periodic image of the end crosslink seen from the start crosslink.
    pub shift: [i32; 2],
}

/// An end of a [`Piece`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Endpoint {
    /// A crosslink.
    Crosslink(CrosslinkId),
    /// A free filament end.
    Free,
    /// Unit cell: the filament meets the bottom plate `y = 0`.
    Bottom,
    /// Unit cell: the filament meets the top plate `y = ly`.
    Top,
}

/// Why a piece or crosslink was removed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PruneStep {
    /// Step 1: dangling ends.
    DanglingEnds,
    /// Step 2: parts hanging on a single node.
    Hanging,
    /// Step 3: clusters that cannot carry load.
    Clusters,
}

/// A piece of filament between two [`Endpoint`]s, the unit of pruning and meshing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// The filament.
    pub filament: FilamentId,
    /// Arc lengths of its two ends, increasing.
    pub arcs: [f64; 2],
    /// Its two ends.
    pub ends: [Endpoint; 2],
    /// The segment it belongs to (`None` for a dangling end).
    pub segment: Option<SegmentId>,
    /// Integer periodic image of the end seen from the start (periodic model; in the unit cell
    /// only the x component is meaningful and the y component is 0).
    pub shift: [i32; 2],
    /// The pruning step that removed it, or `None` if kept.
    pub removed: Option<PruneStep>,
}

impl Piece {
    /// Contour length.
    pub fn length(&self) -> f64 {
        self.arcs[1] - self.arcs[0]
    }
}

/// Counts of one pruning step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PruneStepReport {
    /// The step.
    pub step: PruneStep,
    /// Pieces removed by this step.
    pub pieces: usize,
    /// Crosslinks left without any kept piece by this step.
    pub crosslinks: usize,
    /// Filament length removed by this step.
    pub length: f64,
}

/// Report of one pruning pass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PruningReport {
    /// The boundary model.
    pub model: BoundaryModel,
    /// One entry per step, in order.
    pub steps: Vec<PruneStepReport>,
    /// Pieces kept after the pass.
    pub kept_pieces: usize,
    /// Crosslinks kept after the pass.
    pub kept_crosslinks: usize,
    /// Filament length kept after the pass.
    pub kept_length: f64,
    /// Total filament length of the network.
    pub total_length: f64,
}

/// The pruning record: every piece (kept or removed, with the step that removed it), the state
/// of every crosslink, and the report of every pass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pruning {
    /// The boundary model pruned for.
    pub model: BoundaryModel,
    /// All pieces of the network for this model, by filament then arc length.
    pub pieces: Vec<Piece>,
    /// Per crosslink: the step that removed it, or `None` if kept.
    pub crosslinks: Vec<Option<PruneStep>>,
    /// One report per call of [`Network::prune`] for this model.
    pub reports: Vec<PruningReport>,
}

/// Per filament, the crosslinks on it as `(arc, id, position)` sorted by arc (then id), in
/// compressed rows: one allocation instead of one per filament, and the crosslink positions read
/// in crosslink order here instead of at random by every user. The id is a plain `u32` (the
/// [`CrosslinkId`]'s), so that the list is allocated zeroed instead of written twice.
pub(crate) struct Stations {
    start: Vec<usize>,
    list: Vec<(f64, u32, [f64; 2])>,
}

impl Stations {
    /// The stations of filament `f`.
    #[inline]
    pub(crate) fn on(&self, f: usize) -> &[(f64, u32, [f64; 2])] {
        &self.list[self.start[f]..self.start[f + 1]]
    }

    /// Number of stations in all.
    pub(crate) fn len(&self) -> usize {
        self.list.len()
    }
}

/// The [`Stations`] of `nf` filaments.
pub(crate) fn stations(crosslinks: &[Crosslink], nf: usize) -> Stations {
    let mut start = vec![0usize; nf + 1];
    for c in crosslinks {
        for m in &c.members {
            start[m.filament.index() + 1] += 1;
        }
    }
    for f in 0..nf {
        start[f + 1] += start[f];
    }
    let mut fill = start.clone();
    let mut list = vec![(0.0f64, 0u32, [0.0f64; 2]); start[nf]];
    for (i, c) in crosslinks.iter().enumerate() {
        for m in &c.members {
            let f = m.filament.index();
            list[fill[f]] = (m.arc, CrosslinkId::new(i).0, c.position);
            fill[f] += 1;
        }
    }
    // Ids are distinct on a filament, so the order is total and any sort gives it (on rayon's
    // threads, filament by filament).
    crate::par::for_rows(&mut list, &start, |_, row| {
        row.sort_unstable_by_key(|a| (arc_key(a.0), a.1));
    });
    Stations { start, list }
}

/// Integer image `k` with `p ≈ w + k · box` (rounded, so robust to rounding of `w`).
#[inline]
pub(crate) fn image(p: [f64; 2], w: [f64; 2], b: [f64; 2]) -> [i32; 2] {
    [
        round_i32((p[0] - w[0]) / b[0]),
        round_i32((p[1] - w[1]) / b[1]),
    ]
}

/// `x.round() as i32` (half away from zero, saturating, NaN to 0) without the call to `round`
/// that `f64::round` is on x86-64 without SSE4.1: truncate, then step by the exact fraction.
#[inline]
pub(crate) fn round_i32(x: f64) -> i32 {
    // Beyond ±1e12 both saturate; inside, the truncation is exact in i64 and `x − t` is exact.
    let x = x.clamp(-1e12, 1e12);
    let t = x as i64;
    let frac = x - t as f64;
    let r = if frac >= 0.5 {
        t + 1
    } else if frac <= -0.5 {
        t - 1
    } else {
        t
    };
    r.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// The segments of a network, by filament then arc.
pub(crate) fn segments(
    box_size: [f64; 2],
    filaments: &[Filament],
    crosslinks: &[Crosslink],
) -> Vec<Segment> {
    let on = stations(crosslinks, filaments.len());
    let mut out = Vec::with_capacity(on.len().saturating_sub(filaments.len()));
    for (fi, f) in filaments.iter().enumerate() {
        let st = on.on(fi);
        // The image of each station, computed once for the segment before and after it.
        let mut kb = match st.first() {
            Some(&(s, _, p)) => image(f.point_at(s), p, box_size),
            None => continue,
        };
        for w in st.windows(2) {
            let (sa, ca, _) = w[0];
            let (sb, cb, pb) = w[1];
            let ka = kb;
            kb = image(f.point_at(sb), pb, box_size);
            out.push(Segment {
                filament: FilamentId::new(fi),
                arcs: [sa, sb],
                crosslinks: [CrosslinkId(ca), CrosslinkId(cb)],
                length: sb - sa,
                shift: [kb[0] - ka[0], kb[1] - ka[1]],
            });
        }
    }
    out
}

/// A station along a filament: the end seen by the piece before it and by the piece after it.
#[derive(Clone, Copy)]
struct Station {
    arc: f64,
    before: Endpoint,
    after: Endpoint,
    /// The crosslink's position, for a crosslink station.
    position: [f64; 2],
    /// The integer image of the filament's point here, seen from the end's position (the
    /// crosslink's, else the point wrapped into the box), the same for the piece before and the
    /// piece after, so computed once.
    image: [i32; 2],
}

/// Arcs where the unwrapped filament crosses `y = m ly`, with `true` if it goes upward.
fn plate_cuts(f: &Filament, ly: f64) -> Vec<(f64, bool)> {
    let mut cuts: Vec<(f64, bool)> = Vec::new();
    for k in 0..f.n_pieces() {
        let (p, q) = (f.points[k], f.points[k + 1]);
        let (a0, a1) = (f.arcs[k], f.arcs[k + 1]);
        if q[1] == p[1] {
            continue;
        }
        let up = q[1] > p[1];
        let (lo, hi) = if up { (p[1], q[1]) } else { (q[1], p[1]) };
        // Cut lines strictly inside (lo, hi], counted once at a chain corner.
        let m0 = (lo / ly).floor() as i64 + 1;
        let m1 = (hi / ly).floor() as i64;
        let mut ms: Vec<i64> = (m0..=m1).collect();
        if !up {
            ms.reverse();
        }
        for m in ms {
            let y = m as f64 * ly;
            if (up && y == lo) || (!up && y == hi) {
                continue;
            }
            let t = ((y - p[1]) / (q[1] - p[1])).clamp(0.0, 1.0);
            cuts.push((a0 + t * (a1 - a0), up));
        }
    }
    cuts
}

impl Pruning {
    /// All pieces of `net` for `model`, none removed yet.
    pub(crate) fn new(net: &Network, model: BoundaryModel) -> Pruning {
        Pruning {
            model,
            pieces: pieces(net, model),
            crosslinks: vec![None; net.crosslinks.len()],
            reports: Vec::new(),
        }
    }

    /// Kept pieces.
    pub fn kept_pieces(&self) -> impl Iterator<Item = &Piece> {
        self.pieces.iter().filter(|p| p.removed.is_none())
    }

    /// Removed pieces, with the step that removed them.
    pub fn removed_pieces(&self) -> impl Iterator<Item = (&Piece, PruneStep)> {
        self.pieces.iter().filter_map(|p| p.removed.map(|s| (p, s)))
    }

    /// `true` if crosslink `c` is kept.
    pub fn is_kept(&self, c: CrosslinkId) -> bool {
        self.crosslinks.get(c.index()).is_some_and(|s| s.is_none())
    }

    pub(crate) fn run(&mut self, net: &Network) {
        let nc = net.crosslinks.len();
        let unit = self.model == BoundaryModel::UnitCell;
        let nv = nc + if unit { 2 } else { 0 };
        let vertex = |e: Endpoint| -> Option<usize> {
            match e {
                Endpoint::Crosslink(c) => Some(c.index()),
                Endpoint::Free => None,
                Endpoint::Bottom => Some(nc),
                Endpoint::Top => Some(nc + 1),
            }
        };
        let mut steps = Vec::new();

        // The graph of step 2 (the pieces left by step 1) in a cache-friendly vertex numbering
        // (see `crate::graph`; every result is a set, so the numbering does not change them).
        let positions = net.crosslinks.iter().map(|c| c.position);
        let new_id = graph::spatial_order(positions, net.box_size, nv - nc);
        // One pass over the pieces: the dangling ends, and the edges of the graph with their
        // new end vertices.
        let np = self.pieces.len();
        let mut removed_now = Vec::new();
        let mut edges: Vec<[u32; 2]> = Vec::with_capacity(np);
        for (i, p) in self.pieces.iter().enumerate() {
            let kept = p.removed.is_none();
            let dangling = kept && p.ends.contains(&Endpoint::Free);
            if dangling {
                removed_now.push(i);
            }
            edges.push(
                match (kept && !dangling, vertex(p.ends[0]), vertex(p.ends[1])) {
                    (true, Some(a), Some(b)) => [new_id[a], new_id[b]],
                    _ => [graph::NONE; 2],
                },
            );
        }
        let all = &self.pieces;
        let mut g = graph::Graph::new(nv, &edges, |e| all[e].shift);
        drop(edges);
        // Per crosslink the number of kept pieces ending at it after step 1, its degree in the
        // graph (so that a step finds the crosslinks it leaves without kept pieces from the
        // pieces it removes, not from another pass over all pieces).
        let degree = g.degrees();
        let mut uses: Vec<u32> = new_id[..nc].iter().map(|&v| degree[v as usize]).collect();
        drop((degree, new_id));

        // Step 1: dangling ends (`uses` already counts without them).
        steps.push(self.remove(PruneStep::DanglingEnds, &removed_now, None));
        self.mark_crosslinks(steps.last_mut().expect("just pushed"), &uses);

        // Step 2: hanging parts.
        let is_plate = |v: usize| unit && v >= nc;
        let mut hanging: Vec<usize> = Vec::new();
        // 2a: peel vertices of degree one.
        graph::peel(&mut g, is_plate, &mut hanging);
        // 2b: leaf blocks that cannot carry load through their single cut vertex.
        let clusters = graph::remove_leaf_blocks(&mut g, unit, nc, &mut hanging);
        hanging.sort_unstable();
        steps.push(self.remove(PruneStep::Hanging, &hanging, Some(&mut uses)));
        self.mark_crosslinks(steps.last_mut().expect("just pushed"), &uses);

        // Step 3: clusters.
        let cluster_edges = graph::unloaded_edges(&g, &clusters);
        steps.push(self.remove(PruneStep::Clusters, &cluster_edges, Some(&mut uses)));
        self.mark_crosslinks(steps.last_mut().expect("just pushed"), &uses);

        let (kept_pieces, kept_length) = self
            .kept_pieces()
            .fold((0, 0.0), |(n, a), p| (n + 1, a + p.length()));
        let report = PruningReport {
            model: self.model,
            steps,
            kept_pieces,
            kept_crosslinks: self.crosslinks.iter().filter(|c| c.is_none()).count(),
            kept_length,
            total_length: net.filaments.iter().fold(0.0, |a, f| a + f.length),
        };
        self.reports.push(report);
    }

    /// Marks `pieces` removed by `step` (and counts them off `uses`, the kept pieces ending at
    /// each crosslink, if given); the report's crosslink count is left for
    /// [`Pruning::mark_crosslinks`].
    fn remove(
        &mut self,
        step: PruneStep,
        pieces: &[usize],
        mut uses: Option<&mut [u32]>,
    ) -> PruneStepReport {
        let mut length = 0.0;
        let mut count = 0;
        for &i in pieces {
            let p = &mut self.pieces[i];
            if p.removed.is_none() {
                p.removed = Some(step);
                length += p.arcs[1] - p.arcs[0];
                count += 1;
                if let Some(uses) = uses.as_deref_mut() {
                    for e in p.ends {
                        if let Endpoint::Crosslink(c) = e {
                            uses[c.index()] -= 1;
                        }
                    }
                }
            }
        }
        PruneStepReport {
            step,
            pieces: count,
            crosslinks: 0,
            length,
        }
    }

    /// Marks every crosslink left without kept pieces (`uses[c] == 0`) removed by the step of
    /// `report`, and counts them there.
    fn mark_crosslinks(&mut self, report: &mut PruneStepReport, uses: &[u32]) {
        for (state, &n) in self.crosslinks.iter_mut().zip(uses) {
            if state.is_none() && n == 0 {
                *state = Some(report.step);
                report.crosslinks += 1;
            }
        }
    }
}

/// All pieces of a network for a boundary model (none removed), by filament then arc length.
pub fn pieces_for(net: &Network, model: BoundaryModel) -> Vec<Piece> {
    pieces(net, model)
}

/// All pieces of a network for a boundary model, by filament then arc length.
pub(crate) fn pieces(net: &Network, model: BoundaryModel) -> Vec<Piece> {
    let b = net.box_size;
    let tol = net.degeneracy.coincidence_tolerance;
    let on = stations(&net.crosslinks, net.filaments.len());
    let mut seg_start = vec![0usize; net.filaments.len() + 1];
    for s in &net.segments {
        seg_start[s.filament.index() + 1] += 1;
    }
    for i in 0..net.filaments.len() {
        seg_start[i + 1] += seg_start[i];
    }
    let mut out = Vec::with_capacity(on.len() + net.filaments.len());
    let mut st: Vec<Station> = Vec::new();
    let station = |arc: f64, before: Endpoint, after: Endpoint, position: [f64; 2]| Station {
        arc,
        before,
        after,
        position,
        image: [0; 2],
    };
    for (fi, f) in net.filaments.iter().enumerate() {
        st.clear();
        st.push(station(0.0, Endpoint::Free, Endpoint::Free, [0.0; 2]));
        for &(s, c, position) in on.on(fi) {
            let e = Endpoint::Crosslink(CrosslinkId(c));
            st.push(station(s, e, e, position));
        }
        if model == BoundaryModel::UnitCell {
            for (s, up) in plate_cuts(f, b[1]) {
                let (before, after) = if up {
                    (Endpoint::Top, Endpoint::Bottom)
                } else {
                    (Endpoint::Bottom, Endpoint::Top)
                };
                st.push(station(s, before, after, [0.0; 2]));
            }
            // Stable sort: a cut at the same arc as a crosslink comes after it.
            st[1..].sort_by(|x, y| cmp_arc(x.arc, y.arc));
        }
        st.push(station(f.length, Endpoint::Free, Endpoint::Free, [0.0; 2]));
        for x in st.iter_mut() {
            let p = f.point_at(x.arc);
            let w = match x.after {
                Endpoint::Crosslink(_) => x.position,
                _ => wrap2(p, b),
            };
            x.image = image(p, w, b);
        }
        let mut crossed = 0usize;
        let ncross = on.on(fi).len();
        for w in st.windows(2) {
            let (a, z) = (w[0], w[1]);
            if matches!(a.after, Endpoint::Crosslink(_)) {
                crossed += 1;
            }
            let ends = [a.after, z.before];
            let len = z.arc - a.arc;
            let free = ends.contains(&Endpoint::Free);
            if free && len < tol {
                continue;
            }
            let segment = if crossed >= 1 && crossed < ncross {
                Some(SegmentId::new(seg_start[fi] + crossed - 1))
            } else {
                None
            };
            let mut shift = [z.image[0] - a.image[0], z.image[1] - a.image[1]];
            if model == BoundaryModel::UnitCell {
                shift[1] = 0;
            }
            out.push(Piece {
                filament: FilamentId::new(fi),
                arcs: [a.arc, z.arc],
                ends,
                segment,
                shift,
                removed: None,
            });
        }
    }
    out
}

/// Adjacency in compressed rows: for each vertex its incident `(edge, other vertex)`.
struct Csr {
    start: Vec<usize>,
    list: Vec<(usize, usize)>,
}

impl Csr {
    /// From the alive edges with both ends `< nv`; self-loops are listed once, or skipped if
    /// `loops` is false.
    fn new(nv: usize, edges: &[(usize, usize)], alive: &[bool], loops: bool) -> Csr {
        let ok = |e: usize, a: usize, b: usize| alive[e] && a < nv && b < nv && (loops || a != b);
        let mut start = vec![0usize; nv + 1];
        for (e, &(a, b)) in edges.iter().enumerate() {
            if ok(e, a, b) {
                start[a + 1] += 1;
                if a != b {
                    start[b + 1] += 1;
                }
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut list = vec![(0usize, 0usize); start[nv]];
        for (e, &(a, b)) in edges.iter().enumerate() {
            if ok(e, a, b) {
                list[fill[a]] = (e, b);
                fill[a] += 1;
                if a != b {
                    list[fill[b]] = (e, a);
                    fill[b] += 1;
                }
            }
        }
        Csr { start, list }
    }

    #[inline]
    fn row(&self, v: usize) -> &[(usize, usize)] {
        &self.list[self.start[v]..self.start[v + 1]]
    }
}

/// A connected cluster of the graph.
pub(crate) struct Component {
    pub vertices: Vec<usize>,
    pub edges: Vec<usize>,
    /// Rank (0, 1, 2) of the lattice spanned by the cycle image shifts.
    pub rank: u8,
    /// Whether some cycle has a non-zero net shift in x, resp. y.
    pub wraps: [bool; 2],
}

/// The lattice rank (0, 1, 2) of cycle image shifts added one by one, and whether some shift
/// is non-zero in x, resp. y (shared with the pruning graph's block decomposition).
pub(crate) struct Wrap {
    pub(crate) rank: u8,
    wraps: [bool; 2],
    first: [i32; 2],
}

impl Wrap {
    pub(crate) fn new() -> Self {
        Wrap {
            rank: 0,
            wraps: [false; 2],
            first: [0; 2],
        }
    }
    #[inline]
    pub(crate) fn add(&mut self, v: [i32; 2]) {
        if v == [0, 0] {
            return;
        }
        self.wraps[0] |= v[0] != 0;
        self.wraps[1] |= v[1] != 0;
        match self.rank {
            0 => {
                self.rank = 1;
                self.first = v;
            }
            1 => {
                let c = i64::from(self.first[0]) * i64::from(v[1])
                    - i64::from(self.first[1]) * i64::from(v[0]);
                if c != 0 {
                    self.rank = 2;
                }
            }
            _ => {}
        }
    }
}

/// Connected components of the alive edges (`usize::MAX` endpoints are ignored), with wrapping.
pub(crate) fn components(
    nv: usize,
    edges: &[(usize, usize)],
    shifts: &[[i32; 2]],
    alive: &[bool],
) -> Vec<Component> {
    let adj = Csr::new(nv, edges, alive, true);
    let mut off: Vec<Option<[i32; 2]>> = vec![None; nv];
    let mut edge_seen = vec![false; edges.len()];
    let mut out = Vec::new();
    for root in 0..nv {
        if off[root].is_some() || adj.row(root).is_empty() {
            continue;
        }
        let mut comp = Component {
            vertices: vec![root],
            edges: Vec::new(),
            rank: 0,
            wraps: [false; 2],
        };
        let mut wrap = Wrap::new();
        off[root] = Some([0, 0]);
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(v) = queue.pop_front() {
            let ov = off[v].expect("visited");
            for &(e, w) in adj.row(v) {
                if edge_seen[e] {
                    continue;
                }
                edge_seen[e] = true;
                comp.edges.push(e);
                // Offset of w reached through e from v.
                let s = shifts[e];
                let s = if edges[e].0 == v { s } else { [-s[0], -s[1]] };
                let ow = [ov[0] + s[0], ov[1] + s[1]];
                match off[w] {
                    None => {
                        off[w] = Some(ow);
                        comp.vertices.push(w);
                        queue.push_back(w);
                    }
                    Some(prev) => wrap.add([ow[0] - prev[0], ow[1] - prev[1]]),
                }
            }
        }
        comp.rank = wrap.rank;
        comp.wraps = wrap.wraps;
        comp.vertices.sort_unstable();
        comp.edges.sort_unstable();
        out.push(comp);
    }
    out
}

/// A key whose integer order is the order of [`cmp_arc`] on every pair of arcs (both zeros map to
/// the key of `+0.0`; otherwise the usual total-order key of the bits, which is `total_cmp`'s
/// order and, between numbers, `partial_cmp`'s), so that sorting by it makes the same
/// comparisons come out the same and gives the same permutation, with integer compares.
#[inline]
pub(crate) fn arc_key(a: f64) -> u64 {
    let a = if a == 0.0 { 0.0 } else { a };
    let b = a.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | 1 << 63
    }
}

/// The order of two arc lengths: `partial_cmp` (so `-0.0 == 0.0`, as before), and for a NaN,
/// which a checked network never has, `total_cmp` instead of a panic. A total preorder, as
/// `sort_by` needs.
pub(crate) fn cmp_arc(a: f64, b: f64) -> std::cmp::Ordering {
    a.partial_cmp(&b).unwrap_or_else(|| a.total_cmp(&b))
}

#[cfg(test)]
mod tests {
    use super::{arc_key, cmp_arc, round_i32};

    /// `arc_key` orders every pair as `cmp_arc` does: signed zeros, NaNs of both signs and
    /// payloads, infinities, subnormals, negatives and ordinary arcs.
    #[test]
    fn arc_key_orders_as_cmp_arc() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff0_0000_0000_0001),
            f64::from_bits(0xfff8_0000_0000_0005),
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            1.0,
            -1.0,
            1e-4,
            0.5,
            0.5f64.next_up(),
            f64::MAX,
            f64::MIN,
        ];
        let mut state = 7u64;
        for _ in 0..200 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            xs.push((state >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.0);
        }
        for &a in &xs {
            for &b in &xs {
                assert_eq!(arc_key(a).cmp(&arc_key(b)), cmp_arc(a, b), "{a:e} {b:e}");
            }
        }
    }

    /// `round_i32` is `f64::round` then a saturating cast, on halves, neighbours of halves,
    /// signed zeros, huge values, infinities and NaN.
    #[test]
    fn round_i32_is_round_as_i32() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
        ];
        for k in -5..=5 {
            let h = f64::from(k) + 0.5;
            xs.extend([h, h.next_up(), h.next_down(), f64::from(k)]);
        }
        for m in [
            2f64.powi(31),
            2f64.powi(52),
            2f64.powi(53),
            2f64.powi(63),
            1e12,
        ] {
            xs.extend([
                m,
                m - 0.5,
                m + 1.0,
                -m,
                -m - 0.5,
                m.next_down(),
                -m.next_up(),
            ]);
        }
        let mut state = 1u64;
        for _ in 0..10_000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            xs.push(((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 20.0);
        }
        for x in xs {
            assert_eq!(round_i32(x), x.round() as i32, "x = {x:e}");
        }
    }
}
