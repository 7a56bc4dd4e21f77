//! The crossing search (uniform cell grid, all periodic images) and the degeneracy policy that
//! turns raw crossings into crosslinks.

use crate::error::NetworkError;
use crate::filament::{wrap2, Filament};
use crate::options::{CoincidencePolicy, DegeneracyPolicy, ParallelPolicy};
use crate::{Crosslink, CrosslinkMember};
use mikado_core::FilamentId;

/// One crossing of two pieces of two different filaments, before the degeneracy policy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawCrossing {
    /// The two filaments, `filaments[0] < filaments[1]`.
    pub filaments: [FilamentId; 2],
    /// Arc length of the crossing along each filament.
    pub arcs: [f64; 2],
    /// Position of the crossing, wrapped into the box.
    pub position: [f64; 2],
}

/// A straight piece of a filament, placed in the box frame.
#[derive(Clone, Copy)]
struct Piece {
    filament: u32,
    arc0: f64,
    len: f64,
    /// Start point, translated by the image that puts the midpoint into the box.
    p0: [f64; 2],
    /// Direction vector (end − start).
    d: [f64; 2],
    /// Midpoint, in the box.
    mid: [f64; 2],
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Outcome of intersecting two straight pieces.
pub(crate) enum Hit {
    /// No intersection.
    None,
    /// Intersection at parameters `(t, u)` in `[0, 1]²`.
    At(f64, f64),
    /// (Nearly) parallel pieces that overlap.
    ParallelOverlap,
}

/// Exact f64 intersection of `p + t r` and `q + u s`, `t, u ∈ [0, 1]`.
///
/// Parallel when `|r × s| ≤ parallel_tol |r| |s|`; then they "overlap" when `q` lies within
/// `dist_tol` of the line through `p` and the projections overlap.
pub(crate) fn intersect(
    p: [f64; 2],
    r: [f64; 2],
    q: [f64; 2],
    s: [f64; 2],
    parallel_tol: f64,
    dist_tol: f64,
) -> Hit {
    let denom = cross(r, s);
    let qp = [q[0] - p[0], q[1] - p[1]];
    let rr = r[0] * r[0] + r[1] * r[1];
    let ss = s[0] * s[0] + s[1] * s[1];
    if denom * denom <= parallel_tol * parallel_tol * rr * ss {
        let dist = cross(qp, r).abs() / rr.sqrt();
        if dist > dist_tol {
            return Hit::None;
        }
        // Projections of q and q + s on r, in units of |r|².
        let t0 = (qp[0] * r[0] + qp[1] * r[1]) / rr;
        let t1 = t0 + (s[0] * r[0] + s[1] * r[1]) / rr;
        let (lo, hi) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        return if hi >= 0.0 && lo <= 1.0 {
            Hit::ParallelOverlap
        } else {
            Hit::None
        };
    }
    let t = cross(qp, s) / denom;
    let u = cross(qp, r) / denom;
    // A tiny slack so that a crossing through a chain corner is found by at least one of the two
    // pieces; the duplicates are merged by the coincidence policy.
    const SLACK: f64 = 1e-12;
    if (-SLACK..=1.0 + SLACK).contains(&t) && (-SLACK..=1.0 + SLACK).contains(&u) {
        Hit::At(t.clamp(0.0, 1.0), u.clamp(0.0, 1.0))
    } else {
        Hit::None
    }
}

/// All crossings between pieces of different filaments, through every periodic image, found
/// with a uniform grid of cells at least as wide as the longest piece: O(N ρ̄) expected time.
///
/// The result is sorted canonically (by first filament, its arc, second filament, its arc).
/// A filament never crosslinks with itself (possible only for undulated or long filaments).
pub fn find_crossings(
    box_size: [f64; 2],
    filaments: &[Filament],
    policy: &DegeneracyPolicy,
) -> Result<Vec<RawCrossing>, NetworkError> {
    let [lx, ly] = box_size;
    let mut pieces = Vec::new();
    let mut max_len = 0.0f64;
    for (fi, f) in filaments.iter().enumerate() {
        for k in 0..f.n_pieces() {
            let a = f.points[k];
            let b = f.points[k + 1];
            let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
            let mw = wrap2(m, box_size);
            let off = [mw[0] - m[0], mw[1] - m[1]];
            let len = f.arcs[k + 1] - f.arcs[k];
            max_len = max_len.max((b[0] - a[0]).hypot(b[1] - a[1]));
            pieces.push(Piece {
                filament: fi as u32,
                arc0: f.arcs[k],
                len,
                p0: [a[0] + off[0], a[1] + off[1]],
                d: [b[0] - a[0], b[1] - a[1]],
                mid: mw,
            });
        }
    }
    if pieces.is_empty() {
        return Ok(Vec::new());
    }
    // Grid: cells at least max_len wide, so intersecting pieces have midpoints in neighbouring
    // cells (their midpoints differ by at most max_len per component).
    // Never more than about two cells per piece (sparse networks of short filaments in a huge
    // box would otherwise allocate a huge empty grid); larger cells stay correct.
    let cell = max_len
        .max((lx * ly / (2.0 * pieces.len() as f64)).sqrt())
        .max(1e-300);
    let nx = ((lx / cell).floor() as usize).clamp(1, 1 << 15);
    let ny = ((ly / cell).floor() as usize).clamp(1, 1 << 15);
    let cx = lx / nx as f64;
    let cy = ly / ny as f64;
    let cell_of = |p: [f64; 2]| -> usize {
        let i = ((p[0] / cx) as usize).min(nx - 1);
        let j = ((p[1] / cy) as usize).min(ny - 1);
        j * nx + i
    };
    let ncell = nx * ny;
    let mut start = vec![0usize; ncell + 1];
    let cells: Vec<usize> = pieces.iter().map(|p| cell_of(p.mid)).collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    // The pieces copied into cell order (by index within a cell), so that the pairs of a cell
    // and its neighbours are read from contiguous memory; the loops below visit the pairs in
    // the same order as over the pieces in filament order, so the raw crossings come out in the
    // same order too (which the stable sort below keeps for equal keys).
    let mut fill = start.clone();
    let mut sorted: Vec<(u32, Piece)> = vec![(0, pieces[0]); pieces.len()];
    for (i, (&c, p)) in cells.iter().zip(&pieces).enumerate() {
        sorted[fill[c]] = (i as u32, *p);
        fill[c] += 1;
    }
    drop((fill, cells));
    let pieces = sorted;

    let mut out = Vec::new();
    let mut neigh: Vec<usize> = Vec::with_capacity(9);
    for c in 0..ncell {
        let (ci, cj) = ((c % nx) as isize, (c / nx) as isize);
        neigh.clear();
        for dj in -1..=1isize {
            for di in -1..=1isize {
                let ni = (ci + di).rem_euclid(nx as isize) as usize;
                let nj = (cj + dj).rem_euclid(ny as isize) as usize;
                let n = nj * nx + ni;
                if !neigh.contains(&n) {
                    neigh.push(n);
                }
            }
        }
        for (ia, a) in &pieces[start[c]..start[c + 1]] {
            for &n in &neigh {
                // A cell's pieces are sorted by index: those after `a` are a suffix.
                let cell = &pieces[start[n]..start[n + 1]];
                let from = cell.partition_point(|(ib, _)| ib <= ia);
                for (_, b) in &cell[from..] {
                    if a.filament == b.filament {
                        continue;
                    }
                    test_pair(a, b, box_size, policy, &mut out)?;
                }
            }
        }
    }
    for x in out.iter_mut() {
        if x.filaments[0] > x.filaments[1] {
            x.filaments.swap(0, 1);
            x.arcs.swap(0, 1);
        }
    }
    Ok(canonical_order(out, filaments.len()))
}

/// The raw crossings stably sorted by (first filament, its arc, second filament, its arc): a
/// stable counting sort by the first filament, then a stable sort of each filament's few.
fn canonical_order(raw: Vec<RawCrossing>, nf: usize) -> Vec<RawCrossing> {
    use crate::topology::cmp_arc;
    let mut start = vec![0usize; nf + 1];
    for x in &raw {
        start[x.filaments[0].index() + 1] += 1;
    }
    for f in 0..nf {
        start[f + 1] += start[f];
    }
    // Scattered writes in input order (they do not stall as gathered reads would).
    let mut fill = start.clone();
    let mut out = vec![
        RawCrossing {
            filaments: [FilamentId(0); 2],
            arcs: [0.0; 2],
            position: [0.0; 2],
        };
        raw.len()
    ];
    for x in &raw {
        let f = x.filaments[0].index();
        out[fill[f]] = *x;
        fill[f] += 1;
    }
    drop((fill, raw));
    for f in 0..nf {
        out[start[f]..start[f + 1]].sort_by(|p, q| {
            cmp_arc(p.arcs[0], q.arcs[0])
                .then(p.filaments[1].cmp(&q.filaments[1]))
                .then(cmp_arc(p.arcs[1], q.arcs[1]))
        });
    }
    out
}

fn test_pair(
    a: &Piece,
    b: &Piece,
    box_size: [f64; 2],
    policy: &DegeneracyPolicy,
    out: &mut Vec<RawCrossing>,
) -> Result<(), NetworkError> {
    let [lx, ly] = box_size;
    let reach_x = 0.5 * (a.d[0].abs() + b.d[0].abs()) + 1e-12 * lx;
    let reach_y = 0.5 * (a.d[1].abs() + b.d[1].abs()) + 1e-12 * ly;
    let dx = b.mid[0] - a.mid[0];
    let dy = b.mid[1] - a.mid[1];
    // Fast rejection by bounding boxes when at most one image can be within reach (always so
    // for L <= min(lx, ly)/2): both midpoints lie in the box, so |d| < l and the nearest image
    // is d or d ∓ l.
    if 2.0 * reach_x < lx {
        let m = dx.abs().min(lx - dx.abs());
        if m > reach_x {
            return Ok(());
        }
    }
    if 2.0 * reach_y < ly {
        let m = dy.abs().min(ly - dy.abs());
        if m > reach_y {
            return Ok(());
        }
    }
    let kx0 = ceil_i64((-reach_x - dx) / lx);
    let kx1 = floor_i64((reach_x - dx) / lx);
    let ky0 = ceil_i64((-reach_y - dy) / ly);
    let ky1 = floor_i64((reach_y - dy) / ly);
    for kx in kx0..=kx1 {
        for ky in ky0..=ky1 {
            let ox = kx as f64 * lx;
            let oy = ky as f64 * ly;
            let q = [b.p0[0] + ox, b.p0[1] + oy];
            match intersect(
                a.p0,
                a.d,
                q,
                b.d,
                policy.parallel_tolerance,
                policy.coincidence_tolerance,
            ) {
                Hit::None => {}
                Hit::ParallelOverlap => {
                    if policy.parallel == ParallelPolicy::Error {
                        return Err(NetworkError::ParallelOverlap {
                            filaments: [
                                FilamentId(a.filament.min(b.filament)),
                                FilamentId(a.filament.max(b.filament)),
                            ],
                        });
                    }
                }
                Hit::At(t, u) => {
                    let p = [a.p0[0] + t * a.d[0], a.p0[1] + t * a.d[1]];
                    out.push(RawCrossing {
                        filaments: [FilamentId(a.filament), FilamentId(b.filament)],
                        arcs: [a.arc0 + t * a.len, b.arc0 + u * b.len],
                        position: wrap2(p, box_size),
                    });
                }
            }
        }
    }
    Ok(())
}

/// `x.floor() as i64` without the libm call `floor` is on x86-64 without SSE4.1 (exact: the
/// truncation of a float below 2⁵² in magnitude is exact; beyond ±2⁶² both saturate alike for
/// the purposes here, image ranges of at most a few boxes).
#[inline]
fn floor_i64(x: f64) -> i64 {
    let x = x.clamp(-4.0e18, 4.0e18);
    let t = x as i64;
    if (t as f64) > x {
        t - 1
    } else {
        t
    }
}

/// `x.ceil() as i64`, as [`floor_i64`].
#[inline]
fn ceil_i64(x: f64) -> i64 {
    -floor_i64(-x)
}

struct Dsu(Vec<usize>);
impl Dsu {
    fn find(&mut self, mut x: usize) -> usize {
        while self.0[x] != x {
            self.0[x] = self.0[self.0[x]];
            x = self.0[x];
        }
        x
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // Keep the smaller index as the root: the group is named after its first crossing.
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi] = lo;
        }
    }
}

/// Applies the coincidence policy to the raw crossings and returns the crosslinks, in the
/// canonical order of their first raw crossing.
pub fn crosslinks_from_crossings(
    raw: &[RawCrossing],
    filaments: &[Filament],
    policy: &DegeneracyPolicy,
) -> Vec<Crosslink> {
    let tol = policy.coincidence_tolerance;
    // Per filament: (arc, raw index), sorted (a total order: indices are distinct), in
    // compressed rows.
    let nf = filaments.len();
    let mut start = vec![0usize; nf + 1];
    for x in raw {
        for k in 0..2 {
            start[x.filaments[k].index() + 1] += 1;
        }
    }
    for f in 0..nf {
        start[f + 1] += start[f];
    }
    let mut fill = start.clone();
    let mut list = vec![(0.0f64, 0usize); start[nf]];
    for (i, x) in raw.iter().enumerate() {
        for k in 0..2 {
            let f = x.filaments[k].index();
            list[fill[f]] = (x.arcs[k], i);
            fill[f] += 1;
        }
    }
    drop(fill);
    for f in 0..nf {
        list[start[f]..start[f + 1]]
            .sort_unstable_by(|a, b| crate::topology::cmp_arc(a.0, b.0).then(a.1.cmp(&b.1)));
    }
    let on = (0..nf).map(|f| &list[start[f]..start[f + 1]]);
    let mut keep = vec![true; raw.len()];
    let mut groups: Vec<usize> = (0..raw.len()).collect();
    match policy.coincident {
        CoincidencePolicy::Merge => {
            let mut dsu = Dsu((0..raw.len()).collect());
            for v in on {
                for w in v.windows(2) {
                    if w[1].0 - w[0].0 < tol {
                        dsu.union(w[0].1, w[1].1);
                    }
                }
            }
            for (i, g) in groups.iter_mut().enumerate() {
                *g = dsu.find(i);
            }
        }
        CoincidencePolicy::Reject => {
            // Accept in canonical order; reject a crossing within tol of an accepted one on a
            // shared filament.
            let mut accepted: Vec<Vec<f64>> = vec![Vec::new(); filaments.len()];
            for (i, x) in raw.iter().enumerate() {
                let clash = (0..2).any(|k| {
                    accepted[x.filaments[k].index()]
                        .iter()
                        .any(|&s| (s - x.arcs[k]).abs() < tol)
                });
                if clash {
                    keep[i] = false;
                } else {
                    for k in 0..2 {
                        accepted[x.filaments[k].index()].push(x.arcs[k]);
                    }
                }
            }
        }
    }
    // Build the crosslinks, one per group root, in root order; the raw crossings of each group
    // in compressed rows, in increasing index (the order in which their arcs are summed).
    let mut slot = vec![usize::MAX; raw.len()];
    let mut links: Vec<Crosslink> = Vec::new();
    let mut count: Vec<usize> = Vec::new();
    for i in 0..raw.len() {
        if !keep[i] {
            continue;
        }
        let g = groups[i];
        if slot[g] == usize::MAX {
            slot[g] = links.len();
            links.push(Crosslink {
                position: raw[g].position,
                members: Vec::new(),
            });
            count.push(0);
        }
        count[slot[g]] += 1;
    }
    let mut gstart = vec![0usize; links.len() + 1];
    for (k, &n) in count.iter().enumerate() {
        gstart[k + 1] = gstart[k] + n;
    }
    drop(count);
    let mut gfill = gstart.clone();
    let mut members_of = vec![0usize; gstart[links.len()]];
    for i in 0..raw.len() {
        if keep[i] {
            let k = slot[groups[i]];
            members_of[gfill[k]] = i;
            gfill[k] += 1;
        }
    }
    drop((gfill, slot));
    let mut acc: Vec<(FilamentId, f64, u32)> = Vec::new();
    let mut out = Vec::with_capacity(links.len());
    // The lengths alone (8 bytes a filament, not 80), read at random below.
    let lengths: Vec<f64> = filaments.iter().map(|f| f.length).collect();
    'links: for (k, mut link) in links.into_iter().enumerate() {
        acc.clear();
        for &i in &members_of[gstart[k]..gstart[k + 1]] {
            for m in 0..2 {
                let f = raw[i].filaments[m];
                match acc.iter_mut().find(|e| e.0 == f) {
                    Some(e) => {
                        e.1 += raw[i].arcs[m];
                        e.2 += 1;
                    }
                    None => acc.push((f, raw[i].arcs[m], 1)),
                }
            }
        }
        link.members.reserve_exact(acc.len());
        for &(f, sum, n) in &acc {
            let len = lengths[f.index()];
            let mut s = if n == 1 { sum } else { sum / f64::from(n) };
            if s < tol || s > len - tol {
                match policy.coincident {
                    CoincidencePolicy::Merge => s = if s < tol { 0.0 } else { len },
                    CoincidencePolicy::Reject => continue 'links,
                }
            }
            link.members.push(CrosslinkMember {
                filament: f,
                arc: s,
            });
        }
        link.members.sort_by_key(|m| m.filament);
        out.push(link);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{ceil_i64, floor_i64};

    /// `floor_i64` and `ceil_i64` are `floor() as i64` and `ceil() as i64` on integers, their
    /// neighbours, signed zeros, small fractions and large values (NaN never reaches them: the
    /// inputs are finite).
    #[test]
    fn floor_and_ceil_as_libm() {
        let mut xs = vec![
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            0.5,
            -0.5,
            1e15 + 0.5,
            -1e15 - 0.5,
        ];
        for k in -6..=6 {
            let x = f64::from(k);
            xs.extend([x, x.next_up(), x.next_down(), x + 0.25, x - 0.75]);
        }
        for m in [2f64.powi(52), 2f64.powi(53), 1e18] {
            xs.extend([m, -m, m.next_up(), m.next_down(), -m.next_down()]);
        }
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "floor {x:e}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "ceil {x:e}");
        }
    }
}
