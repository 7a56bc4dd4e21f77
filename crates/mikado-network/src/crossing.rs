//! The crossing search (uniform cell grid, all periodic images) and the degeneracy policy that
//! turns raw crossings into crosslinks.

use crate::error::NetworkError;
use crate::filament::{wrap2, Filament};
use crate::options::{CoincidencePolicy, DegeneracyPolicy, ParallelPolicy};
use crate::{Crosslink, CrosslinkMember};
use mikado_core::FilamentId;
use rayon::prelude::*;
use std::ops::Range;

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
///
/// On grids of at least 4 × 4 cells (all but tiny boxes) the search runs on rayon's threads in
/// strips of cell rows fixed by the grid; the strips are merged in order, so the result (and
/// the error, if any) does not depend on the number of threads.
pub fn find_crossings(
    box_size: [f64; 2],
    filaments: &[Filament],
    policy: &DegeneracyPolicy,
) -> Result<Vec<RawCrossing>, NetworkError> {
    let Some(grid) = Grid::new(box_size, filaments) else {
        return Ok(Vec::new());
    };
    if grid.dims[0] >= 4 && grid.dims[1] >= 4 {
        search_fast(&grid, filaments.len(), box_size, policy)
    } else {
        let raw = search_general(&grid, box_size, policy)?;
        Ok(canonical_order(raw, filaments.len()))
    }
}

/// The pieces of all filaments on the grid of the crossing search.
struct Grid {
    /// The pieces in cell order (by index within a cell), with their index in filament order, so
    /// that the pairs of a cell and its neighbours are read from contiguous memory; the loops
    /// visit the pairs in the same order as over the pieces in filament order.
    pieces: Vec<(u32, Piece)>,
    /// Cell `c` holds `pieces[start[c]..start[c + 1]]`; cells row-major.
    start: Vec<usize>,
    /// Cells along x and y.
    dims: [usize; 2],
}

impl Grid {
    /// The grid of the pieces of `filaments`, `None` if there are none.
    fn new(box_size: [f64; 2], filaments: &[Filament]) -> Option<Grid> {
        let [lx, ly] = box_size;
        let mut pieces = Vec::with_capacity(filaments.len());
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
            return None;
        }
        // Grid: cells at least max_len wide, so intersecting pieces have midpoints in
        // neighbouring cells (their midpoints differ by at most max_len per component).
        // Never more than about two cells per piece (sparse networks of short filaments in a
        // huge box would otherwise allocate a huge empty grid); larger cells stay correct.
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
        let mut fill = start.clone();
        let mut sorted: Vec<(u32, Piece)> = vec![(0, pieces[0]); pieces.len()];
        for (i, (&c, p)) in cells.iter().zip(&pieces).enumerate() {
            sorted[fill[c]] = (i as u32, *p);
            fill[c] += 1;
        }
        Some(Grid {
            pieces: sorted,
            start,
            dims: [nx, ny],
        })
    }
}

/// The pair loop of the crossing search on any grid: the raw crossings in the order the loops
/// find them, each with its lower filament first (to be put in canonical order).
fn search_general(
    grid: &Grid,
    box_size: [f64; 2],
    policy: &DegeneracyPolicy,
) -> Result<Vec<RawCrossing>, NetworkError> {
    let (pieces, start) = (&grid.pieces, &grid.start);
    let [nx, ny] = grid.dims;
    let mut out = Vec::new();
    let mut neigh: Vec<usize> = Vec::with_capacity(9);
    for c in 0..nx * ny {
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
    Ok(out)
}

/// The crossing search on a grid of at least 4 × 4 cells: the result of [`search_general`] in
/// canonical order, bit for bit, the same error included, from [`search_prefiltered`]. For
/// straight filaments (piece `i` is filament `i`), the canonical order is the concatenation of
/// the sorted groups in filament order (the lower piece of a pair is its first filament, and
/// within a group the pairs come in the general loop's order, which the stable sort keeps for
/// equal keys, as the stable counting sort of [`canonical_order`] does); chains go through
/// `canonical_order`, from the strips' crossings concatenated in strip order (the serial loop's
/// order).
fn search_fast(
    grid: &Grid,
    nf: usize,
    box_size: [f64; 2],
    policy: &DegeneracyPolicy,
) -> Result<Vec<RawCrossing>, NetworkError> {
    let straight = grid.pieces.len() == nf;
    let strips = search_prefiltered(grid, box_size, policy, straight)?;
    let total = strips.iter().map(|(raw, _)| raw.len()).sum();
    let mut out = Vec::with_capacity(total);
    if !straight {
        for (raw, _) in &strips {
            out.extend_from_slice(raw);
        }
        drop(strips);
        return Ok(canonical_order(out, nf));
    }
    // Per filament its strip and its group there.
    let mut group_of = vec![(0u32, 0..0); nf];
    let mut pieces = grid.pieces.iter();
    for (k, (_, groups)) in strips.iter().enumerate() {
        // The groups first: `zip` takes a piece only when there is a group for it.
        for (g, &(ia, _)) in groups.iter().zip(pieces.by_ref()) {
            group_of[ia as usize] = (k as u32, g.clone());
        }
    }
    for (k, g) in group_of {
        out.extend_from_slice(&strips[k as usize].0[g]);
    }
    Ok(out)
}

/// Rows of cells per strip of the parallel crossing search: a fixed number, so that the strips
/// (and with them the order in which crossings are merged) do not depend on the thread count.
const STRIP_ROWS: usize = 4;

/// The pair loop of [`find_crossings`] for a grid of at least 4 × 4 cells (`dims`), over the
/// pieces in cell order (`start` the cell ranges): the pairs of the general loop, in the same
/// order, with the same raw crossings in the same order. Also returns, per piece in cell order,
/// the range of the crossings found with it as the lower piece of the pair (a contiguous group,
/// since the loops visit the pairs of a piece one after the other); with `sort_groups`, each
/// group is stably sorted by (its arc, second filament, its arc) while still in cache, which for
/// straight filaments (piece `i` is filament `i`, the lower piece of a pair its first filament)
/// makes the canonical order a concatenation of the groups in filament order.
///
/// Each of the 9 neighbours of a cell is a different cell, seen through one known image, and a
/// pair first goes through a cheap bounding-box test on the midpoints in that image (contiguous
/// arrays, no periodic minimum); only the pairs that pass it reach [`test_pair_in_image`], which
/// decides exactly as [`test_pair`]. The prefilter never drops a pair that `test_pair` would
/// accept: with cells at least as wide as the longest piece and at least 4 per period, the image
/// of the neighbour cell is the only one within the reach of `test_pair`'s own bounding-box
/// test, and the prefilter's margin (1e-9 of the period on top of `test_pair`'s 1e-12) exceeds
/// the rounding in which the two ways of forming the midpoint distance differ (a few ulps of the
/// period).
///
/// The lower piece of a pair (by index in filament order) has the lower filament, so no
/// crossing needs its filaments swapped.
///
/// The rows of cells are cut into strips of [`STRIP_ROWS`] rows, searched on rayon's threads;
/// the result is one `(crossings, groups)` per strip, in strip order, the groups' ranges into
/// the strip's own crossings. A strip depends only on the grid (it reads its cells and their
/// neighbours, and writes only its own vectors), so the strips, concatenated in order, are the
/// serial loop's crossings and groups whatever the thread count; the error returned is that of
/// the first strip with one, the one the serial loop (which stops at its first) would return.
fn search_prefiltered(
    grid: &Grid,
    box_size: [f64; 2],
    policy: &DegeneracyPolicy,
    sort_groups: bool,
) -> Result<Vec<Strip>, NetworkError> {
    let (pieces, start) = (&grid.pieces, &grid.start);
    let [nx, ny] = grid.dims;
    debug_assert!(nx >= 4 && ny >= 4);
    let [lx, ly] = box_size;
    // Midpoints and half extents side by side (32 bytes a piece), and the filaments.
    let geo: Vec<[f64; 4]> = pieces
        .iter()
        .map(|(_, p)| [p.mid[0], p.mid[1], 0.5 * p.d[0].abs(), 0.5 * p.d[1].abs()])
        .collect();
    let fil: Vec<u32> = pieces.iter().map(|(_, p)| p.filament).collect();
    let index: Vec<u32> = pieces.iter().map(|&(i, _)| i).collect();
    let (mx, my) = (1e-9 * lx + 1e-12 * lx, 1e-9 * ly + 1e-12 * ly);
    // Expected crossings of randomly placed straight pieces: Σ_{i<j} 2 L_i L_j / (π lx ly);
    // reserved with a little more, so that they rarely outgrow it, but never more than 32 per
    // piece (filaments given in code need not be random: parallel ones do not cross at all).
    let (s1, s2) = pieces.iter().fold((0.0, 0.0), |(s1, s2), (_, p)| {
        (s1 + p.len, s2 + p.len * p.len)
    });
    let expected = (s1 * s1 - s2) / (std::f64::consts::PI * lx * ly);
    let per_piece = (1.05 * expected / pieces.len() as f64).min(32.0);
    let ctx = StripSearch {
        grid,
        geo: &geo,
        fil: &fil,
        index: &index,
        margin: [mx, my],
        box_size,
        policy,
        sort_groups,
    };
    let strips: Vec<Range<usize>> = (0..ny)
        .step_by(STRIP_ROWS)
        .map(|j| j * nx..(j + STRIP_ROWS).min(ny) * nx)
        .collect();
    let found: Vec<Result<Strip, NetworkError>> = strips
        .into_par_iter()
        .map(|cells| {
            let n = start[cells.end] - start[cells.start];
            ctx.cells(cells, (per_piece * n as f64) as usize + 64)
        })
        .collect();
    found.into_iter().collect()
}

/// The crossings found in a strip of cells, and per piece of the strip (in cell order) the range
/// of its group among them.
type Strip = (Vec<RawCrossing>, Vec<Range<usize>>);

/// What the strips of [`search_prefiltered`] share.
struct StripSearch<'a> {
    grid: &'a Grid,
    /// Per piece in cell order: midpoint and half extents.
    geo: &'a [[f64; 4]],
    /// Per piece in cell order: its filament.
    fil: &'a [u32],
    /// Per piece in cell order: its index in filament order.
    index: &'a [u32],
    /// The prefilter's margin in x and y.
    margin: [f64; 2],
    box_size: [f64; 2],
    policy: &'a DegeneracyPolicy,
    sort_groups: bool,
}

impl StripSearch<'_> {
    /// The serial loop of [`search_prefiltered`] over the cells `cells`, with room for
    /// `reserve` crossings.
    fn cells(&self, cells: Range<usize>, reserve: usize) -> Result<Strip, NetworkError> {
        let StripSearch {
            grid,
            geo,
            fil,
            index,
            margin: [mx, my],
            box_size,
            policy,
            sort_groups,
        } = *self;
        let (pieces, start, [nx, ny]) = (&grid.pieces, &grid.start, grid.dims);
        let [lx, ly] = box_size;
        let mut out = Vec::with_capacity(reserve);
        let mut groups = Vec::with_capacity(start[cells.end] - start[cells.start]);
        // The image of cell index `i` (possibly one period outside) seen from the period `0..n`.
        let image = |i: isize, n: usize| -> i64 {
            if i < 0 {
                -1
            } else if i >= n as isize {
                1
            } else {
                0
            }
        };
        // Per neighbour: its cell, its image, and the image's offset.
        let mut neigh = [(0usize, [0i64; 2], 0.0f64, 0.0f64); 9];
        for c in cells {
            let (ci, cj) = ((c % nx) as isize, (c / nx) as isize);
            let mut k = 0;
            for dj in -1..=1isize {
                for di in -1..=1isize {
                    let (i, j) = (ci + di, cj + dj);
                    let im = [image(i, nx), image(j, ny)];
                    let ni = i.rem_euclid(nx as isize) as usize;
                    let nj = j.rem_euclid(ny as isize) as usize;
                    neigh[k] = (nj * nx + ni, im, im[0] as f64 * lx, im[1] as f64 * ly);
                    k += 1;
                }
            }
            // A cell's pieces are sorted by index: those after `a` are a suffix, which only
            // shrinks as `a` advances; `from[k]` is where it starts in neighbour `k`.
            let mut from = neigh.map(|(nc, ..)| start[nc]);
            for ka in start[c]..start[c + 1] {
                let (ia, a) = &pieces[ka];
                let group = out.len();
                let [ax, ay, ahx, ahy] = geo[ka];
                let (rx, ry) = (ahx + mx, ahy + my);
                for (&(nc, im, ox, oy), from) in neigh.iter().zip(&mut from) {
                    let hi = start[nc + 1];
                    while *from < hi && index[*from] <= *ia {
                        *from += 1;
                    }
                    let (ax, ay) = (ax - ox, ay - oy);
                    for kb in *from..hi {
                        let [bx, by, bhx, bhy] = geo[kb];
                        let near = ((bx - ax).abs() <= rx + bhx) & ((by - ay).abs() <= ry + bhy);
                        if near && fil[kb] != a.filament {
                            test_pair_in_image(a, &pieces[kb].1, im, box_size, policy, &mut out)?;
                        }
                    }
                }
                if sort_groups {
                    out[group..].sort_by_key(canonical_key);
                }
                groups.push(group..out.len());
            }
        }
        Ok((out, groups))
    }
}

/// The key of the canonical order among the crossings of one first filament: (its arc, second
/// filament, its arc), with [`crate::topology::arc_key`] for the arcs, so that each comparison
/// comes out as with `cmp_arc` (and the stable sort gives the same order).
#[inline]
fn canonical_key(x: &RawCrossing) -> (u64, FilamentId, u64) {
    use crate::topology::arc_key;
    (arc_key(x.arcs[0]), x.filaments[1], arc_key(x.arcs[1]))
}

/// The raw crossings stably sorted by (first filament, its arc, second filament, its arc): a
/// stable counting sort by the first filament, then a stable sort of each filament's few.
fn canonical_order(raw: Vec<RawCrossing>, nf: usize) -> Vec<RawCrossing> {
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
        out[start[f]..start[f + 1]].sort_by_key(canonical_key);
    }
    out
}

/// The images `[kx0, kx1, ky0, ky1]` (inclusive ranges, possibly empty) of `b` within reach of
/// `a`'s bounding box, or `None` when the bounding boxes rule the pair out.
#[inline]
fn image_range(a: &Piece, b: &Piece, box_size: [f64; 2]) -> Option<[i64; 4]> {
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
            return None;
        }
    }
    if 2.0 * reach_y < ly {
        let m = dy.abs().min(ly - dy.abs());
        if m > reach_y {
            return None;
        }
    }
    Some([
        ceil_i64((-reach_x - dx) / lx),
        floor_i64((reach_x - dx) / lx),
        ceil_i64((-reach_y - dy) / ly),
        floor_i64((reach_y - dy) / ly),
    ])
}

/// The crossing of pieces `a` and `b` at parameters `t` along `a` and `u` along `b` (each in
/// [0, 1] of the piece), with its position wrapped into the box.
#[inline]
fn crossing_at(a: &Piece, b: &Piece, t: f64, u: f64, box_size: [f64; 2]) -> RawCrossing {
    let p = [a.p0[0] + t * a.d[0], a.p0[1] + t * a.d[1]];
    RawCrossing {
        filaments: [FilamentId(a.filament), FilamentId(b.filament)],
        arcs: [a.arc0 + t * a.len, b.arc0 + u * b.len],
        position: wrap2(p, box_size),
    }
}

/// [`test_pair`] for a pair whose only image that can be within reach is `k` (the neighbour
/// cell's, see [`search_prefiltered`]): the pieces are intersected in that image first, and only
/// a hit (or a parallel overlap) goes through `test_pair`'s bounding-box and image-range
/// decisions, so that the outcome is `test_pair`'s bit for bit. Without a hit in image `k` there
/// is none in any image `test_pair` would try (it tries `k` or nothing).
#[inline]
fn test_pair_in_image(
    a: &Piece,
    b: &Piece,
    k: [i64; 2],
    box_size: [f64; 2],
    policy: &DegeneracyPolicy,
    out: &mut Vec<RawCrossing>,
) -> Result<(), NetworkError> {
    let [lx, ly] = box_size;
    let q = [b.p0[0] + k[0] as f64 * lx, b.p0[1] + k[1] as f64 * ly];
    match hit(a, b, q, policy) {
        Hit::None => Ok(()),
        Hit::ParallelOverlap => test_pair(a, b, box_size, policy, out),
        Hit::At(t, u) => {
            let within = image_range(a, b, box_size).is_some_and(|[kx0, kx1, ky0, ky1]| {
                (kx0..=kx1).contains(&k[0]) && (ky0..=ky1).contains(&k[1])
            });
            if within {
                out.push(crossing_at(a, b, t, u, box_size));
            }
            Ok(())
        }
    }
}

/// Where piece `a` meets piece `b` moved to start at `q` (an image of `b.p0`), with the
/// policy's tolerances.
fn hit(a: &Piece, b: &Piece, q: [f64; 2], policy: &DegeneracyPolicy) -> Hit {
    intersect(
        a.p0,
        a.d,
        q,
        b.d,
        policy.parallel_tolerance,
        policy.coincidence_tolerance,
    )
}

fn test_pair(
    a: &Piece,
    b: &Piece,
    box_size: [f64; 2],
    policy: &DegeneracyPolicy,
    out: &mut Vec<RawCrossing>,
) -> Result<(), NetworkError> {
    let [lx, ly] = box_size;
    let Some([kx0, kx1, ky0, ky1]) = image_range(a, b, box_size) else {
        return Ok(());
    };
    for kx in kx0..=kx1 {
        for ky in ky0..=ky1 {
            let ox = kx as f64 * lx;
            let oy = ky as f64 * ly;
            let q = [b.p0[0] + ox, b.p0[1] + oy];
            match hit(a, b, q, policy) {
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
                Hit::At(t, u) => out.push(crossing_at(a, b, t, u, box_size)),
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
    // Filament by filament on rayon's threads (a total order: any sort gives it).
    crate::par::for_rows(&mut list, &start, |_, row| {
        row.sort_unstable_by_key(|a| (crate::topology::arc_key(a.0), a.1));
    });
    let on = (0..nf).map(|f| &list[start[f]..start[f + 1]]);
    let mut keep = vec![true; raw.len()];
    // Per raw crossing its group's root (its smallest index), and per root the group's size;
    // singletons unless the merge policy joins some.
    let mut groups: Vec<usize> = (0..raw.len()).collect();
    let mut size = vec![1u32; raw.len()];
    match policy.coincident {
        CoincidencePolicy::Merge => {
            let mut dsu = Dsu((0..raw.len()).collect());
            let mut joined = false;
            for v in on {
                for w in v.windows(2) {
                    if w[1].0 - w[0].0 < tol {
                        dsu.union(w[0].1, w[1].1);
                        joined = true;
                    }
                }
            }
            if joined {
                size.fill(0);
                for (i, g) in groups.iter_mut().enumerate() {
                    *g = dsu.find(i);
                    size[*g] += 1;
                }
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
    drop(list);
    // The members of the groups of more than one crossing, as (root, index) sorted: each
    // group's crossings in increasing index (the order in which their arcs are summed).
    let mut multi: Vec<(usize, usize)> = (0..raw.len())
        .filter(|&i| size[groups[i]] > 1)
        .map(|i| (groups[i], i))
        .collect();
    multi.sort_unstable();
    let mut next_multi = 0;
    // One crosslink per group, at its root (a group's smallest index, so in root order), kept
    // unless the reject policy drops it.
    let mut acc: Vec<(FilamentId, f64, u32)> = Vec::new();
    let mut out = Vec::with_capacity(raw.len());
    // The lengths alone (8 bytes a filament, not 80), read at random below.
    let lengths: Vec<f64> = filaments.iter().map(|f| f.length).collect();
    for (i, x) in raw.iter().enumerate() {
        if !keep[i] || groups[i] != i {
            continue;
        }
        acc.clear();
        if size[i] == 1 {
            // A crossing of its own; its members are its two filaments, unless they coincide.
            let [f0, f1] = x.filaments;
            if f0 == f1 {
                acc.push((f0, x.arcs[0] + x.arcs[1], 2));
            } else {
                acc.push((f0, x.arcs[0], 1));
                acc.push((f1, x.arcs[1], 1));
            }
        } else {
            while multi[next_multi].0 < i {
                next_multi += 1;
            }
            while next_multi < multi.len() && multi[next_multi].0 == i {
                let y = &raw[multi[next_multi].1];
                next_multi += 1;
                for m in 0..2 {
                    let f = y.filaments[m];
                    match acc.iter_mut().find(|e| e.0 == f) {
                        Some(e) => {
                            e.1 += y.arcs[m];
                            e.2 += 1;
                        }
                        None => acc.push((f, y.arcs[m], 1)),
                    }
                }
            }
        }
        let mut members = Vec::with_capacity(acc.len());
        let mut dropped = false;
        for &(f, sum, n) in &acc {
            let len = lengths[f.index()];
            let mut s = if n == 1 { sum } else { sum / f64::from(n) };
            if s < tol || s > len - tol {
                match policy.coincident {
                    CoincidencePolicy::Merge => s = if s < tol { 0.0 } else { len },
                    CoincidencePolicy::Reject => {
                        dropped = true;
                        break;
                    }
                }
            }
            members.push(CrosslinkMember {
                filament: f,
                arc: s,
            });
        }
        if dropped {
            continue;
        }
        members.sort_by_key(|m| m.filament);
        out.push(Crosslink {
            position: x.position,
            members,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{canonical_order, ceil_i64, floor_i64, search_fast, search_general, Grid};
    use super::{DegeneracyPolicy, NetworkError, ParallelPolicy, RawCrossing};
    use crate::{Filament, FilamentCount, GeneratorOptions, Network};

    /// The bits of a search result, so that equality is bit for bit.
    fn bits(r: Result<Vec<RawCrossing>, NetworkError>) -> Result<Vec<[u64; 6]>, NetworkError> {
        r.map(|raw| {
            raw.iter()
                .map(|x| {
                    [
                        u64::from(x.filaments[0].0),
                        u64::from(x.filaments[1].0),
                        x.arcs[0].to_bits(),
                        x.arcs[1].to_bits(),
                        x.position[0].to_bits(),
                        x.position[1].to_bits(),
                    ]
                })
                .collect()
        })
    }

    /// The prefiltered search gives the general loop's crossings in canonical order bit for bit
    /// (or its first error), on grids of at least 4 × 4 cells: straight filaments and chains,
    /// square and rectangular boxes, the default policy, coarse tolerances, and parallel pieces
    /// refused with a wide coincidence tolerance (several overlapping pairs, so which one is
    /// reported first matters).
    #[test]
    fn fast_search_is_the_general_one() {
        let mut compared = 0;
        let mut errors = 0;
        for seed in 0..24u64 {
            let undulated = seed % 3 == 2;
            let opts = GeneratorOptions {
                box_size: [[6.0, 6.0], [9.0, 4.5], [4.0, 7.0]][seed as usize % 3],
                count: FilamentCount::Density([6.0, 13.0, 38.0][seed as usize % 3]),
                seed,
                persistence_length: undulated.then_some(0.5),
                chain_pieces: 6,
                ..Default::default()
            };
            let net = Network::generate(&opts).expect("valid options");
            let mut filaments: Vec<Filament> = net.filaments.clone();
            // Parallel copies shifted along themselves and sideways by less than the tolerance.
            for (k, f) in net.filaments.iter().take(4).enumerate() {
                let mut g = f.clone();
                let (dx, dy) = (0.3 * f.theta.cos(), 0.3 * f.theta.sin());
                let side = 1e-3 * (k as f64 + 1.0);
                for p in g.points.iter_mut() {
                    *p = [p[0] + dx - side * dy, p[1] + dy + side * dx];
                }
                filaments.push(g);
            }
            for policy in [
                DegeneracyPolicy::default(),
                DegeneracyPolicy {
                    coincidence_tolerance: 2e-2,
                    parallel_tolerance: 1e-3,
                    ..Default::default()
                },
                DegeneracyPolicy {
                    coincidence_tolerance: 1e-2,
                    parallel: ParallelPolicy::Error,
                    ..Default::default()
                },
            ] {
                let grid = Grid::new(opts.box_size, &filaments).expect("pieces");
                assert!(grid.dims[0] >= 4 && grid.dims[1] >= 4, "{:?}", grid.dims);
                let nf = filaments.len();
                let fast = bits(search_fast(&grid, nf, opts.box_size, &policy));
                let general = bits(
                    search_general(&grid, opts.box_size, &policy)
                        .map(|raw| canonical_order(raw, nf)),
                );
                assert_eq!(fast, general, "seed {seed}, {policy:?}");
                compared += fast.as_ref().map_or(0, Vec::len);
                errors += usize::from(fast.is_err());
            }
        }
        assert!(compared > 10_000 && errors > 0, "{compared} {errors}");
    }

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
