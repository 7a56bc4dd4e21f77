//! The crosslink graph that pruning ([`crate::topology`]) works on, laid out for cache locality.
//!
//! Vertices are the crosslinks (plus, in the unit cell, the two plates), renumbered in the
//! row-major order of a coarse spatial grid of their positions, so that the neighbours of a
//! vertex are close to it in memory: a crosslink's id follows the order of its first filament,
//! which is random in space, and traversals in that numbering miss the cache at almost every step
//! once the network outgrows it (t(10⁵)/t(10⁴) was 27 for pruning). Edges keep their piece index.
//! Every result of this module is a set (peeled edges, edges of removable leaf blocks, edges of
//! clusters that cannot carry load), independent of the numbering and of the traversal order, so
//! the renumbering cannot change a pruned network.
//!
//! Index types are `u32`: a network needs far more memory than a machine has (≈ 50 bytes per
//! piece) before it has 2³² pieces or crosslinks.

use crate::topology::Wrap;

/// No vertex: the end of a piece that is not part of the graph.
pub(crate) const NONE: u32 = u32::MAX;

/// Adjacency in compressed rows over the new vertex numbering: for each vertex its incident
/// `(edge, other vertex)`, a self-loop listed once. Edges are renumbered too, by their lower
/// end vertex, so that the per-edge arrays are read in the same local order as the vertices.
#[derive(Clone)]
pub(crate) struct Graph {
    /// Number of vertices.
    pub nv: usize,
    /// Per edge its two end vertices.
    ends: Vec<[u32; 2]>,
    /// Per edge its image shift (end seen from start).
    shifts: Vec<[i32; 2]>,
    /// Per edge whether it is still in the graph.
    pub alive: Vec<bool>,
    /// Per edge its piece index.
    pub old_edge: Vec<u32>,
    start: Vec<u32>,
    list: Vec<(u32, u32)>,
}

impl Graph {
    /// The graph of the edges `edges[e]` (their end vertices in the new numbering, or
    /// [`NONE`] for a piece that is not part of the graph), `shift(e)` their image shifts (read
    /// once per edge, in increasing `e`).
    pub fn new(nv: usize, edges: &[[u32; 2]], shift: impl Fn(usize) -> [i32; 2]) -> Graph {
        debug_assert!(nv < u32::MAX as usize && edges.len() < u32::MAX as usize);
        // Edges by their lower end vertex (a stable counting sort).
        let mut start = vec![0u32; nv + 1];
        for &[a, b] in edges {
            if a != NONE {
                start[a.min(b) as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let m = start[nv] as usize;
        let mut ends = vec![[0u32; 2]; m];
        let mut new_shifts = vec![[0i32; 2]; m];
        let mut old_edge = vec![0u32; m];
        for (e, &[a, b]) in edges.iter().enumerate() {
            if a != NONE {
                let k = &mut start[a.min(b) as usize];
                let n = *k as usize;
                *k += 1;
                ends[n] = [a, b];
                new_shifts[n] = shift(e);
                old_edge[n] = e as u32;
            }
        }
        // Rows.
        let mut start = vec![0u32; nv + 1];
        for &[a, b] in &ends {
            start[a as usize + 1] += 1;
            if a != b {
                start[b as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut list = vec![(0u32, 0u32); start[nv] as usize];
        for (e, &[a, b]) in ends.iter().enumerate() {
            let e = e as u32;
            list[fill[a as usize] as usize] = (e, b);
            fill[a as usize] += 1;
            if a != b {
                list[fill[b as usize] as usize] = (e, a);
                fill[b as usize] += 1;
            }
        }
        Graph {
            nv,
            ends,
            shifts: new_shifts,
            alive: vec![true; m],
            old_edge,
            start,
            list,
        }
    }

    #[inline]
    fn row(&self, v: usize) -> &[(u32, u32)] {
        &self.list[self.start[v] as usize..self.start[v + 1] as usize]
    }

    /// Shift of edge `e` traversed from vertex `v`.
    #[inline]
    fn oriented(&self, e: usize, v: u32) -> [i32; 2] {
        let s = self.shifts[e];
        if self.ends[e][0] == v {
            s
        } else {
            [-s[0], -s[1]]
        }
    }

    /// Per vertex the number of alive edge ends at it (a loop counts twice).
    pub fn degrees(&self) -> Vec<u32> {
        let mut deg = vec![0u32; self.nv];
        for (&[a, b], &alive) in self.ends.iter().zip(&self.alive) {
            if alive {
                deg[a as usize] += 1;
                deg[b as usize] += 1;
            }
        }
        deg
    }

    /// Marks the edges `es` (new ids) dead and appends their piece indices to `out`.
    pub fn kill(&mut self, es: &[usize], out: &mut Vec<usize>) {
        for &e in es {
            self.alive[e] = false;
            out.push(self.old_edge[e] as usize);
        }
    }
}

/// The new numbering: `new_id[old]` for the `nc` crosslinks at `positions` in the box `b`,
/// row-major by cells holding about 32 crosslinks each (stable within a cell), followed by
/// `extra` vertices (the plates) that keep their ids `nc, nc + 1, …`.
pub(crate) fn spatial_order(
    positions: impl ExactSizeIterator<Item = [f64; 2]>,
    b: [f64; 2],
    extra: usize,
) -> Vec<u32> {
    let nc = positions.len();
    let cells = (nc / 32).max(1) as f64;
    let nx = ((cells * b[0] / b[1]).sqrt().ceil() as usize).clamp(1, 1 << 12);
    let ny = ((cells / nx as f64).ceil() as usize).clamp(1, 1 << 12);
    let cell = |p: [f64; 2]| -> usize {
        let i = ((p[0] / b[0] * nx as f64) as usize).min(nx - 1);
        let j = ((p[1] / b[1] * ny as f64) as usize).min(ny - 1);
        j * nx + i
    };
    let mut start = vec![0u32; nx * ny + 1];
    let of: Vec<u32> = positions.map(|p| cell(p) as u32).collect();
    for &c in &of {
        start[c as usize + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut new_id = vec![0u32; nc + extra];
    for (old, &c) in of.iter().enumerate() {
        new_id[old] = start[c as usize];
        start[c as usize] += 1;
    }
    for k in 0..extra {
        new_id[nc + k] = (nc + k) as u32;
    }
    new_id
}

/// Step 2a: peels vertices of degree one (plates excepted, `is_plate` in the new numbering) with
/// their edge, repeatedly; marks the peeled edges dead and appends their piece indices to `out`.
pub(crate) fn peel(g: &mut Graph, is_plate: impl Fn(usize) -> bool, out: &mut Vec<usize>) {
    let mut deg = vec![0u32; g.nv];
    for &[a, b] in &g.ends {
        deg[a as usize] += 1;
        deg[b as usize] += 1;
    }
    let mut stack: Vec<usize> = (0..g.nv).filter(|&v| deg[v] == 1 && !is_plate(v)).collect();
    let mut peeled = Vec::new();
    while let Some(v) = stack.pop() {
        if deg[v] != 1 {
            continue;
        }
        let Some(&(e, w)) = g.row(v).iter().find(|&&(e, _)| g.alive[e as usize]) else {
            continue;
        };
        let e = e as usize;
        g.alive[e] = false;
        peeled.push(e);
        deg[v] -= 1;
        deg[w as usize] -= 1;
        let w = w as usize;
        if deg[w] == 1 && !is_plate(w) {
            stack.push(w);
        }
    }
    out.extend(peeled.iter().map(|&e| g.old_edge[e] as usize));
}

/// The connected clusters of the graph as step 3 sees them, found by the depth-first search of
/// [`blocks`] before step 2b: per vertex its cluster, per cluster whether it can carry load.
///
/// Step 2b removes only leaf blocks (one cut vertex, so the rest stays connected) whose cycles
/// do not wrap, and self-loops with zero shift (periodic), or blocks that touch no plate but
/// through their cut vertex (unit cell, where a path between the plates runs through blocks
/// that are never leaves without a plate of their own). So it changes neither which edges are
/// connected, nor the lattice of a cluster's cycle shifts, nor which clusters hold both plates:
/// the clusters before step 2b decide step 3 exactly as the clusters after it (the breadth-first
/// search after step 2b, kept in the tests, is the reference).
pub(crate) struct Clusters {
    /// Per vertex its cluster (every vertex has one, an isolated vertex its own).
    comp: Vec<u32>,
    /// Per cluster whether it can carry load.
    keep: Vec<bool>,
}

/// The biconnected blocks of the alive non-loop edges (iterative Hopcroft–Tarjan), each a range
/// `block_start[k]..block_start[k + 1]` of `block_edges`, with per block whether its cycles
/// wrap (some cycle has a non-zero net shift), and the clusters of the alive edges (loops
/// included) with their load-bearing verdict ([`Clusters`]; `unit`, `nc` as in
/// [`unloaded_edges`]).
///
/// A block's cycles wrap exactly when one of its back edges closes a cycle with a non-zero
/// shift: the cycle of a back edge with the tree path it spans lies in the back edge's block,
/// and these cycles generate the block's cycle space, on which the net shift is linear (the
/// breadth-first search of the tests, `cycles_wrap`, is the reference).
fn blocks(g: &Graph, unit: bool, nc: usize) -> (Vec<u32>, Vec<usize>, Vec<bool>, Clusters) {
    let nv = g.nv;
    let alive = &g.alive;
    // Per vertex its cluster and image offset along the search tree; per cluster the rank of
    // its cycle shifts (a back edge closes a cycle; a loop is one).
    let mut comp = vec![0u32; nv];
    let mut off = vec![[0i32; 2]; nv];
    let mut wraps: Vec<Wrap> = Vec::new();
    // Iterative Hopcroft–Tarjan over the alive non-loop edges; each block is recorded as a
    // range of `block_edges`.
    let mut disc = vec![NONE; nv];
    let mut low = vec![0u32; nv];
    let mut block_edges: Vec<u32> = Vec::new();
    let mut block_start: Vec<usize> = vec![0];
    let mut block_wraps: Vec<bool> = Vec::new();
    // Per edge whether it is a back edge closing a cycle with a non-zero shift.
    let mut wrapping_back = vec![false; g.ends.len()];
    let mut estack: Vec<u32> = Vec::new();
    let mut stack: Vec<(u32, u32, u32)> = Vec::new(); // (vertex, parent edge, next adj)
    let mut time = 0u32;
    for root in 0..nv {
        if disc[root] != NONE {
            continue;
        }
        let id = wraps.len() as u32;
        wraps.push(Wrap::new());
        let wrap = wraps.last_mut().expect("just pushed");
        comp[root] = id;
        off[root] = [0, 0];
        disc[root] = time;
        low[root] = time;
        time += 1;
        stack.push((root as u32, NONE, 0));
        while let Some(&(v, pe, pos)) = stack.last() {
            let row = g.row(v as usize);
            if (pos as usize) < row.len() {
                stack.last_mut().expect("non-empty").2 += 1;
                let (e, w) = row[pos as usize];
                if e == pe || !alive[e as usize] {
                    continue;
                }
                if w == v {
                    // A loop (listed once): a cycle of its own.
                    wrap.add(g.shifts[e as usize]);
                    continue;
                }
                if disc[w as usize] == NONE {
                    estack.push(e);
                    disc[w as usize] = time;
                    low[w as usize] = time;
                    time += 1;
                    comp[w as usize] = id;
                    let s = g.oriented(e as usize, v);
                    let ov = off[v as usize];
                    off[w as usize] = [ov[0] + s[0], ov[1] + s[1]];
                    stack.push((w, e, 0));
                } else if disc[w as usize] < disc[v as usize] {
                    estack.push(e);
                    low[v as usize] = low[v as usize].min(disc[w as usize]);
                    let s = g.oriented(e as usize, v);
                    let (ov, ow) = (off[v as usize], off[w as usize]);
                    let cycle = [ov[0] + s[0] - ow[0], ov[1] + s[1] - ow[1]];
                    wrap.add(cycle);
                    wrapping_back[e as usize] = cycle != [0, 0];
                }
            } else {
                stack.pop();
                if let Some(&(u, _, _)) = stack.last() {
                    let (u, v) = (u as usize, v as usize);
                    low[u] = low[u].min(low[v]);
                    if low[v] >= disc[u] {
                        let mut wraps = false;
                        while let Some(x) = estack.pop() {
                            block_edges.push(x);
                            wraps |= wrapping_back[x as usize];
                            if x == pe {
                                break;
                            }
                        }
                        block_start.push(block_edges.len());
                        block_wraps.push(wraps);
                    }
                }
            }
        }
    }
    let keep = if unit {
        (0..wraps.len() as u32)
            .map(|id| comp[nc] == id && comp[nc + 1] == id)
            .collect()
    } else {
        wraps.iter().map(|w| w.rank == 2).collect()
    };
    (
        block_edges,
        block_start,
        block_wraps,
        Clusters { comp, keep },
    )
}

/// The vertices of each block, in compressed rows like the blocks.
fn block_vertices(g: &Graph, block_edges: &[u32], block_start: &[usize]) -> Vec<Vec<u32>> {
    let mut mark = vec![false; g.nv];
    let mut out = Vec::with_capacity(block_start.len() - 1);
    for k in 0..block_start.len() - 1 {
        let mut verts = Vec::new();
        for &e in &block_edges[block_start[k]..block_start[k + 1]] {
            for v in g.ends[e as usize] {
                if !mark[v as usize] {
                    mark[v as usize] = true;
                    verts.push(v);
                }
            }
        }
        for &v in &verts {
            mark[v as usize] = false;
        }
        out.push(verts);
    }
    out
}

/// Scratch for [`cycles_wrap`].
#[cfg(test)]
struct WrapScratch {
    in_block: Vec<bool>,
    off: Vec<Option<[i32; 2]>>,
    queue: Vec<u32>,
}

#[cfg(test)]
impl WrapScratch {
    fn new(g: &Graph) -> Self {
        WrapScratch {
            in_block: vec![false; g.ends.len()],
            off: vec![None; g.nv],
            queue: Vec::new(),
        }
    }
}

/// Whether some cycle of the block (edges `block`, vertices `verts`) has a non-zero net shift,
/// by a breadth-first search of the block: the reference of [`blocks`]'s verdict in the tests.
#[cfg(test)]
fn cycles_wrap(g: &Graph, block: &[u32], verts: &[u32], sc: &mut WrapScratch) -> bool {
    for &e in block {
        sc.in_block[e as usize] = true;
    }
    let mut rank = Wrap::new();
    sc.off[verts[0] as usize] = Some([0, 0]);
    sc.queue.clear();
    sc.queue.push(verts[0]);
    let mut head = 0;
    while head < sc.queue.len() {
        let v = sc.queue[head];
        head += 1;
        let ov = sc.off[v as usize].expect("visited");
        for &(e, w) in g.row(v as usize) {
            if !sc.in_block[e as usize] {
                continue;
            }
            sc.in_block[e as usize] = false;
            let s = g.oriented(e as usize, v);
            let ow = [ov[0] + s[0], ov[1] + s[1]];
            match sc.off[w as usize] {
                None => {
                    sc.off[w as usize] = Some(ow);
                    sc.queue.push(w);
                }
                Some(prev) => rank.add([ow[0] - prev[0], ow[1] - prev[1]]),
            }
        }
    }
    for &v in verts {
        sc.off[v as usize] = None;
    }
    rank.rank != 0
}

/// Whether a leaf block with cut vertex `cut` cannot carry load: in the unit cell when it
/// touches no plate (vertices `≥ nc`) other than through `cut`, periodic when its cycles do not
/// wrap (`wraps()`).
fn leaf_removable(
    verts: &[u32],
    cut: u32,
    unit: bool,
    nc: usize,
    wraps: impl FnOnce() -> bool,
) -> bool {
    if unit {
        !verts.iter().any(|&v| v as usize >= nc && v != cut)
    } else {
        !wraps()
    }
}

/// The self-loops that cannot carry load (every loop in the unit cell, a loop with zero shift
/// periodic), and per vertex whether it has a loop that can (which makes it a cut vertex).
fn loops(g: &Graph, unit: bool) -> (Vec<usize>, Vec<bool>) {
    let mut out = Vec::new();
    let mut wrapping = vec![false; g.nv];
    for (e, &[a, b]) in g.ends.iter().enumerate() {
        if g.alive[e] && a == b {
            if unit || g.shifts[e] == [0, 0] {
                out.push(e);
            } else {
                wrapping[a as usize] = true;
            }
        }
    }
    (out, wrapping)
}

/// Step 2b: removes, round after round until a round removes nothing, the leaf blocks (exactly
/// one cut vertex) of the alive non-loop edges that cannot carry load ([`leaf_removable`]),
/// and in the first round the self-loops that cannot; a vertex with a wrapping self-loop counts
/// as a cut vertex. Appends the piece indices to `out`.
///
/// The rounds are those of recomputing the blocks on the graph left by the previous round, but
/// run on one block decomposition: removing whole blocks leaves every other block as it was,
/// and only changes which vertices are cut vertices (a vertex in at least two remaining blocks,
/// or with a wrapping loop), so a round's candidates are the blocks whose count of cut vertices
/// has just dropped to one (the reference, a fresh decomposition per round, is kept in the
/// tests).
///
/// Returns the clusters that decide step 3 ([`Clusters`]), from the same search.
pub(crate) fn remove_leaf_blocks(
    g: &mut Graph,
    unit: bool,
    nc: usize,
    out: &mut Vec<usize>,
) -> Clusters {
    let (dead_loops, wrapping) = loops(g, unit);
    let (block_edges, block_start, block_wraps, clusters) = blocks(g, unit, nc);
    let nb = block_start.len() - 1;
    let verts = block_vertices(g, &block_edges, &block_start);
    // Per vertex the number of remaining blocks it is in, and the blocks (compressed rows).
    let mut nblocks = vec![0u32; g.nv];
    for vs in &verts {
        for &v in vs {
            nblocks[v as usize] += 1;
        }
    }
    let mut vstart = vec![0usize; g.nv + 1];
    for v in 0..g.nv {
        vstart[v + 1] = vstart[v] + nblocks[v] as usize;
    }
    let mut vfill = vstart.clone();
    let mut vblocks = vec![0u32; vstart[g.nv]];
    for (k, vs) in verts.iter().enumerate() {
        for &v in vs {
            vblocks[vfill[v as usize]] = k as u32;
            vfill[v as usize] += 1;
        }
    }
    drop(vfill);
    let is_cut = |nblocks: &[u32], v: u32| nblocks[v as usize] >= 2 || wrapping[v as usize];
    let mut cuts: Vec<u32> = verts
        .iter()
        .map(|vs| vs.iter().filter(|&&v| is_cut(&nblocks, v)).count() as u32)
        .collect();
    let mut removed = vec![false; nb];
    let mut candidates: Vec<u32> = (0..nb as u32).collect();
    let mut round: Vec<u32> = Vec::new();
    let mut first = true;
    loop {
        round.clear();
        for &k in &candidates {
            let k = k as usize;
            if removed[k] || cuts[k] != 1 {
                continue;
            }
            let cut = *verts[k]
                .iter()
                .find(|&&v| is_cut(&nblocks, v))
                .expect("one cut vertex");
            if leaf_removable(&verts[k], cut, unit, nc, || block_wraps[k]) {
                removed[k] = true;
                round.push(k as u32);
            }
        }
        let mut edges: Vec<usize> = Vec::new();
        if first {
            edges.extend_from_slice(&dead_loops);
            first = false;
        }
        if edges.is_empty() && round.is_empty() {
            break;
        }
        candidates.clear();
        for &k in &round {
            let k = k as usize;
            edges.extend(
                block_edges[block_start[k]..block_start[k + 1]]
                    .iter()
                    .map(|&e| e as usize),
            );
            for &v in &verts[k] {
                let was = is_cut(&nblocks, v);
                nblocks[v as usize] -= 1;
                if was && !is_cut(&nblocks, v) {
                    for &b in &vblocks[vstart[v as usize]..vstart[v as usize + 1]] {
                        if !removed[b as usize] {
                            cuts[b as usize] -= 1;
                            candidates.push(b);
                        }
                    }
                }
            }
        }
        g.kill(&edges, out);
    }
    clusters
}

/// Step 2b, one round, as pruning did it before [`remove_leaf_blocks`]: the edges (new ids,
/// sorted) of the removable leaf blocks of a fresh block decomposition and the removable
/// self-loops. The reference of the tests.
#[cfg(test)]
fn removable_leaf_blocks(g: &Graph, unit: bool, nc: usize) -> Vec<usize> {
    let (mut out, wrapping) = loops(g, unit);
    let (block_edges, block_start, block_wraps, _) = blocks(g, unit, nc);
    let verts = block_vertices(g, &block_edges, &block_start);
    let mut nblocks = vec![0u32; g.nv];
    for vs in &verts {
        for &v in vs {
            nblocks[v as usize] += 1;
        }
    }
    let mut sc = WrapScratch::new(g);
    // The search's verdict on every block's cycles is the breadth-first one.
    for (k, vs) in verts.iter().enumerate() {
        let block = &block_edges[block_start[k]..block_start[k + 1]];
        assert_eq!(
            block_wraps[k],
            cycles_wrap(g, block, vs, &mut sc),
            "block {k}"
        );
    }
    for (k, vs) in verts.iter().enumerate() {
        let mut cuts = vs
            .iter()
            .filter(|&&v| nblocks[v as usize] >= 2 || wrapping[v as usize]);
        let (Some(&cut), None) = (cuts.next(), cuts.next()) else {
            continue;
        };
        let block = &block_edges[block_start[k]..block_start[k + 1]];
        if leaf_removable(vs, cut, unit, nc, || cycles_wrap(g, block, vs, &mut sc)) {
            out.extend(block.iter().map(|&e| e as usize));
        }
    }
    out.sort_unstable();
    out
}

/// Step 3: the piece indices (sorted) of the alive edges in the clusters that cannot carry load,
/// as found before step 2b by [`remove_leaf_blocks`] (see [`Clusters`]).
pub(crate) fn unloaded_edges(g: &Graph, clusters: &Clusters) -> Vec<usize> {
    let mut out: Vec<usize> = g
        .ends
        .iter()
        .enumerate()
        .filter(|&(e, &[a, _])| g.alive[e] && !clusters.keep[clusters.comp[a as usize] as usize])
        .map(|(e, _)| g.old_edge[e] as usize)
        .collect();
    out.sort_unstable();
    out
}

/// Step 3 as pruning did it before [`unloaded_edges`], a breadth-first search after step 2b:
/// the piece indices (sorted) of the connected clusters of alive edges that cannot carry load:
/// periodic, a cluster whose cycle shifts have rank < 2; unit cell, a cluster without both
/// plates (vertices `nc` and `nc + 1`, which keep their ids). The reference of the tests.
#[cfg(test)]
fn unloaded_clusters(g: &Graph, unit: bool, nc: usize) -> Vec<usize> {
    let alive = &g.alive;
    let nv = g.nv;
    let mut comp = vec![NONE; nv];
    let mut off = vec![[0i32; 2]; nv];
    let mut seen = vec![false; g.ends.len()];
    let mut keep: Vec<bool> = Vec::new();
    let mut queue: Vec<u32> = Vec::new();
    for root in 0..nv {
        if comp[root] != NONE || !g.row(root).iter().any(|&(e, _)| alive[e as usize]) {
            continue;
        }
        let id = keep.len() as u32;
        let mut rank = Wrap::new();
        comp[root] = id;
        off[root] = [0, 0];
        queue.clear();
        queue.push(root as u32);
        let mut head = 0;
        while head < queue.len() {
            let v = queue[head];
            head += 1;
            let ov = off[v as usize];
            for &(e, w) in g.row(v as usize) {
                let e = e as usize;
                if seen[e] || !alive[e] {
                    continue;
                }
                seen[e] = true;
                let s = g.oriented(e, v);
                let ow = [ov[0] + s[0], ov[1] + s[1]];
                if comp[w as usize] == NONE {
                    comp[w as usize] = id;
                    off[w as usize] = ow;
                    queue.push(w);
                } else {
                    let prev = off[w as usize];
                    rank.add([ow[0] - prev[0], ow[1] - prev[1]]);
                }
            }
        }
        keep.push(if unit {
            comp[nc] == id && comp[nc + 1] == id
        } else {
            rank.rank == 2
        });
    }
    let mut out: Vec<usize> = g
        .ends
        .iter()
        .enumerate()
        .filter(|&(e, &[a, _])| alive[e] && !keep[comp[a as usize] as usize])
        .map(|(e, _)| g.old_edge[e] as usize)
        .collect();
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{pieces, Endpoint};
    use crate::{BoundaryModel, FilamentCount, GeneratorOptions, Network};

    /// The graph of a network's pieces without free ends, peeled (steps 1 and 2a).
    fn peeled(net: &Network, model: BoundaryModel) -> (Graph, usize) {
        let nc = net.crosslinks.len();
        let unit = model == BoundaryModel::UnitCell;
        let ps = pieces(net, model);
        let vertex = |e: Endpoint| match e {
            Endpoint::Crosslink(c) => c.index(),
            Endpoint::Free => usize::MAX,
            Endpoint::Bottom => nc,
            Endpoint::Top => nc + 1,
        };
        let nv = nc + if unit { 2 } else { 0 };
        let positions = net.crosslinks.iter().map(|c| c.position);
        let new_id = spatial_order(positions, net.box_size, nv - nc);
        let edges: Vec<[u32; 2]> = ps
            .iter()
            .map(|p| {
                if p.ends.contains(&Endpoint::Free) {
                    [NONE; 2]
                } else {
                    [new_id[vertex(p.ends[0])], new_id[vertex(p.ends[1])]]
                }
            })
            .collect();
        let shifts: Vec<[i32; 2]> = ps.iter().map(|p| p.shift).collect();
        let mut g = Graph::new(nv, &edges, |e| shifts[e]);
        peel(&mut g, |v| unit && v >= nc, &mut Vec::new());
        (g, nc)
    }

    /// All rounds of step 2b on one block decomposition remove what a fresh decomposition per
    /// round removes, on sparse networks near the rigidity threshold (where leaf blocks appear
    /// round after round), periodic and unit cell; and step 3 from the clusters of that
    /// decomposition's search removes what a search after step 2b removes.
    #[test]
    fn one_decomposition_removes_what_fresh_rounds_remove() {
        let mut rounds_seen = 0;
        let mut removed_seen = 0;
        let mut clusters_seen = 0;
        for seed in 0..40u64 {
            let density = [4.5, 5.5, 6.5, 8.0][seed as usize % 4];
            let net = Network::generate(&GeneratorOptions {
                box_size: [6.0, 5.0],
                count: FilamentCount::Density(density),
                seed,
                ..Default::default()
            })
            .expect("valid options");
            for model in [BoundaryModel::Periodic, BoundaryModel::UnitCell] {
                let unit = model == BoundaryModel::UnitCell;
                let (g, nc) = peeled(&net, model);
                let mut reference = g.clone();
                let mut expected = Vec::new();
                let mut rounds = 0;
                loop {
                    let r = removable_leaf_blocks(&reference, unit, nc);
                    if r.is_empty() {
                        break;
                    }
                    rounds += 1;
                    reference.kill(&r, &mut expected);
                }
                let mut fast = g.clone();
                let mut got = Vec::new();
                let clusters = remove_leaf_blocks(&mut fast, unit, nc, &mut got);
                expected.sort_unstable();
                got.sort_unstable();
                assert_eq!(got, expected, "seed {seed}, {model:?}");
                assert_eq!(fast.alive, reference.alive);
                // Step 3 from the clusters found before step 2b is the search after it.
                let unloaded = unloaded_edges(&fast, &clusters);
                assert_eq!(unloaded, unloaded_clusters(&fast, unit, nc), "seed {seed}");
                clusters_seen += unloaded.len();
                rounds_seen = rounds_seen.max(rounds);
                removed_seen += got.len();
            }
        }
        // The cases do exercise several rounds.
        assert!(
            rounds_seen >= 2 && removed_seen > 0 && clusters_seen > 0,
            "{rounds_seen} {removed_seen} {clusters_seen}"
        );
    }
}
