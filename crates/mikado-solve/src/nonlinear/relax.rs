//! Local relaxation (nonlinear elimination) of the unknowns a problem marks as local
//! ([`Problem::local_unknowns`]): before a Newton direction is computed, every group of local
//! unknowns whose residual fails the Newton residual test is brought to equilibrium by a small
//! dense Newton solve of its own, with every other unknown held.
//!
//! **Why.** In a beam network the unknowns inside a segment (between two crosslinks) are shared
//! by the segment's own elements only. A segment that buckles or snaps through moves its interior
//! nodes by a large amount while its crosslinks hardly move; a global Newton iteration resolves
//! such an event only as fast as its line search lets the whole network follow, which took the
//! built-in example 10–20 iterations per event. Solved locally, the snap costs a few dense
//! solves of at most [`MAX_GROUP`] unknowns. After the relaxation the residual of the local
//! unknowns passes the test, so the global Newton step at that point is, on the other unknowns,
//! the Newton step of the problem with the local unknowns eliminated (the Schur complement of the
//! tangent is the condensed tangent there): the global iteration keeps its quadratic rate.
//!
//! **Groups.** The connected components of the local (and free, not prescribed) unknowns under
//! "appear in a common block"; each group's blocks are all the blocks that touch any of its
//! unknowns, so its local energy `Σ_b E_b − f·x` (over those blocks and unknowns) differs from
//! the total `Π` by terms that do not depend on the group. A local solve therefore never raises
//! `Π`: each local step is accepted by an Armijo test on the local energy. Groups larger than
//! [`MAX_GROUP`] unknowns are left to the global iteration.
//!
//! **Test.** A group is relaxed when one of its unknowns fails the residual test of the global
//! iteration (`|r_i| > residual_tol · G · √K_ii`, with its floors; see the parent module) by a
//! diagonal correction `|r_i| / |K_ii|` above `NewtonSettings::relaxation_threshold` times its
//! round-off scale `s_i` (the shortest element it belongs to, or 1 rad; default 1e-5), and its
//! local iteration stops once all of them pass the residual test at the same load level `G`.
//! A group whose every correction is smaller is in the linear range of its elements: the global
//! step removes its residual at the quadratic rate, and polishing it locally at every trial
//! point was most of the relaxation's work (built-in example: 504 000 local evaluations with
//! every failing group, 194 000 with the threshold, for 3.98 → 3.96 iterations per step). Its first local
//! step uses the system's residual and tangent rows of the group (assembled already); later ones
//! evaluate only the group's blocks. Newton then assembles the relaxed state once more (no extra
//! factorisation) before its direction.
//!
//! **When.** [`Newton`](crate::Newton) relaxes from the predicted state on, in at most
//! `relaxation_iterations` global iterations per load step ([`NewtonSettings`](crate::NewtonSettings)): before the direction, and at each
//! trial point of the line search, before its chord corrections (with
//! `NewtonSettings::relax_before_corrections`) and after them. At a trial point the residual is
//! fresh (the gradient pass of the trial) but the tangent rows of the first local step are those of the iterate the search
//! started from; the local Armijo test keeps that step safe, and a fresh local Hessian there
//! gave no fewer iterations (built-in example 266 both ways; l_b = 1e-4, seed 1, RVE: 808
//! against 803).
//!
//! **Patches.** A group never contains a crosslink: the unknowns of a crosslink node are shared
//! by the segments around it, so a crosslink that must move with its buckling segments is left
//! to the global iteration, which then crawls (on the quick hard case
//! `sweep/rho13/lb1e-4/seed2/unit-cell`, step 11: 65 iterations, the movers the rotations of
//! the segments at two crosslinks and the largest residual at one of them, 45 iterations at
//! full step length with the energy falling by 1e-9 each). [`Relaxer::relax_patches`] takes the
//! free unknowns outside every group that fail the test, worst first by `|r_i|/√K_ii`; a
//! patch is the seed, every free unknown of the blocks around it and the whole groups among
//! them (for a beam network: the crosslink, its neighbours and its segments), at most
//! [`MAX_PATCH`] unknowns, relaxed by the groups' dense local Newton from its own blocks.
//! Patches of one pass share no block. Newton relaxes `NewtonSettings::patches` of them after
//! the groups, before the direction and at every trial point. On the quick hard-case suite 16
//! patches lowered the sum of the mean iterations per step from 121.95 to 93.70 (that case
//! 15.24 → 10.38; built-in example 4.74 → 3.98); 4 and 64 patches did less well on
//! that case (10.92, 10.86).
//!
//! **Threads.** With parallel evaluation on ([`System::set_parallel`]), the failing groups are
//! split into two halves of about equal unknowns, relaxed by `rayon::join` on two threads, the
//! second half on a copy of `x` whose group unknowns are copied back. No block touches two groups
//! and no group moves an unknown that another group's blocks read (those are held), so the result
//! is the serial relaxation's bit for bit, whatever the thread count. Below
//! `PAR_MIN_UNKNOWNS` failing unknowns it stays serial.

use crate::system::System;
use crate::Problem;

/// Most unknowns in one group; larger groups are not relaxed.
pub const MAX_GROUP: usize = 96;

/// Most unknowns in one patch ([`Relaxer::relax_patches`]); a larger patch is not relaxed.
pub const MAX_PATCH: usize = 300;

/// Fewest unknowns in the failing groups of one relaxation for it to run on two threads: a few
/// small groups are not worth a fork (a guess, not tuned; a group has at most [`MAX_GROUP`]).
const PAR_MIN_UNKNOWNS: usize = 256;

/// Local Newton iterations per group and relaxation.
const MAX_LOCAL_ITERATIONS: usize = 30;

/// Step-length halvings per local iteration.
const MAX_LOCAL_BACKTRACKS: usize = 30;

/// What one relaxation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct RelaxStats {
    /// Groups whose unknowns moved.
    pub moved: usize,
    /// Local Newton iterations over all groups.
    pub iterations: usize,
}

#[derive(Debug, Clone, Default)]
struct Group {
    /// Global indices of the group's unknowns.
    unknowns: Vec<usize>,
    /// Blocks touching them.
    blocks: Vec<usize>,
    /// For each block of `blocks`, in order, for each of its DOFs: the local index in
    /// `unknowns`, or `usize::MAX` for an unknown held during the local solve.
    local: Vec<usize>,
    /// Position in the system matrix's values of each entry `(l1, l2)` of the group's
    /// Hessian (column-major, `m × m`; `usize::MAX` where the pattern has no entry).
    positions: Vec<usize>,
    /// Half-bandwidth of the group's Hessian in the order of `unknowns` (a Cuthill–McKee order:
    /// for a segment, node after node), so that its factorisation costs `m·band²`.
    band: usize,
}

/// The groups of one free mask and the scratch of the local solves.
#[derive(Debug, Clone)]
pub(crate) struct Relaxer {
    groups: Vec<Group>,
    /// One scratch per worker: the second works on the copy `x2` when the groups are relaxed on
    /// two threads.
    scratch: [Scratch; 2],
    /// The groups failing the test at this relaxation, in group order.
    failing: Vec<usize>,
    x2: Vec<f64>,
    /// The blocks of each unknown, `block_list[block_start[i]..block_start[i + 1]]`.
    block_start: Vec<usize>,
    block_list: Vec<usize>,
    /// Group of each unknown (`usize::MAX`: in none).
    group_of: Vec<usize>,
    /// The free unknowns.
    free: Vec<bool>,
    /// Work space of the patches: the patch being built, its membership mask, the blocks of
    /// the patches of this pass, and the ranked seeds.
    patch: Group,
    in_patch: Vec<bool>,
    block_used: Vec<bool>,
    used: Vec<usize>,
    seeds: Vec<(f64, usize)>,
    /// The patch of each seed once built: a patch depends only on its seed, the blocks and the
    /// free mask, all fixed for a relaxer, so it is gathered and band-ordered once, while the
    /// entries of the patches kept stay within `patch_budget` (then a patch is built each time,
    /// as the same patch).
    patch_of: Vec<KeptPatch>,
    patch_budget: usize,
    /// The seed under which each seed's patch is kept: the first unknown with the same blocks.
    patch_key: Vec<usize>,
}

/// What the relaxer keeps of one seed's patch.
#[derive(Debug, Clone)]
enum KeptPatch {
    /// Not built yet, or built but not kept (over the budget).
    None,
    /// More than [`MAX_PATCH`] unknowns: never relaxed.
    TooLarge,
    /// The patch and its largest block.
    Kept(Box<(Group, usize)>),
}

/// Entries (indices) of the cached patches per unknown of the problem, 128 bytes per unknown:
/// the patches of every crosslink of the built-in example take about 6 (the tangent's factor
/// about 10).
const PATCH_CACHE_PER_UNKNOWN: usize = 16;

/// The work space of one group's local solve (sized for the largest group).
#[derive(Debug, Clone)]
struct Scratch {
    g: Vec<f64>,
    h: Vec<f64>,
    l: Vec<f64>,
    d: Vec<f64>,
    y0: Vec<f64>,
    scale: Vec<f64>,
    bg: Vec<f64>,
    bh: Vec<f64>,
}

impl Relaxer {
    /// The unknowns of each group, in group order (tests).
    #[cfg(test)]
    pub fn group_unknowns(&self) -> Vec<Vec<usize>> {
        self.groups.iter().map(|g| g.unknowns.clone()).collect()
    }

    /// The same relaxer keeping no patch between passes (tests: the cache's fallback).
    #[cfg(test)]
    pub fn without_patch_cache(mut self) -> Self {
        self.patch_budget = 0;
        self
    }

    /// The number of seeds whose patch is kept (tests).
    #[cfg(test)]
    pub fn cached_patches(&self) -> usize {
        self.patch_of
            .iter()
            .filter(|p| matches!(p, KeptPatch::Kept(_)))
            .count()
    }

    /// The groups of the problem's local unknowns among the `free` ones (possibly none: the
    /// patches still work), and the block lists of the patches; `None` when `free` does not fit
    /// the problem.
    pub fn build(
        problem: &dyn Problem,
        pattern: &crate::SparsePattern,
        free: &[bool],
    ) -> Option<Relaxer> {
        let n = problem.n_dofs();
        if free.len() != n {
            return None;
        }
        let mut local = vec![false; n];
        problem.local_unknowns(&mut local);
        for (l, &f) in local.iter_mut().zip(free) {
            *l = *l && f;
        }
        // Union-find over the local unknowns, joined by the blocks.
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        let nb = problem.n_blocks();
        for b in 0..nb {
            let mut first = None;
            for &i in problem.block_dofs(b) {
                if i < n && local[i] {
                    match first {
                        None => first = Some(i),
                        Some(f) => {
                            let (a, c) = (find(&mut parent, f), find(&mut parent, i));
                            if a != c {
                                parent[a.max(c)] = a.min(c);
                            }
                        }
                    }
                }
            }
        }
        // Group index of each root, in order of the smallest unknown.
        let mut group_of = vec![usize::MAX; n];
        let mut groups: Vec<Group> = Vec::new();
        for i in 0..n {
            if !local[i] {
                continue;
            }
            let r = find(&mut parent, i);
            if group_of[r] == usize::MAX {
                group_of[r] = groups.len();
                groups.push(Group {
                    unknowns: Vec::new(),
                    blocks: Vec::new(),
                    local: Vec::new(),
                    positions: Vec::new(),
                    band: 0,
                });
            }
            let g = group_of[r];
            group_of[i] = g;
            groups[g].unknowns.push(i);
        }
        for b in 0..nb {
            let g = problem
                .block_dofs(b)
                .iter()
                .find(|&&i| i < n && local[i])
                .map(|&i| group_of[i]);
            if let Some(g) = g {
                groups[g].blocks.push(b);
            }
        }
        groups.retain(|g| g.unknowns.len() <= MAX_GROUP);
        let mut max_k = 0;
        for grp in &mut groups {
            max_k = max_k.max(grp.finish(problem, Some(pattern), &local));
        }
        let mut group_of = vec![usize::MAX; n];
        for (gi, g) in groups.iter().enumerate() {
            for &i in &g.unknowns {
                group_of[i] = gi;
            }
        }
        // The blocks of each unknown, in block order (CSR).
        let mut block_start = vec![0usize; n + 1];
        for b in 0..nb {
            for &i in problem.block_dofs(b) {
                if i < n {
                    block_start[i + 1] += 1;
                }
            }
        }
        for i in 0..n {
            block_start[i + 1] += block_start[i];
        }
        let mut fill = block_start.clone();
        let mut block_list = vec![0usize; block_start[n]];
        for b in 0..nb {
            for &i in problem.block_dofs(b) {
                if i < n {
                    block_list[fill[i]] = b;
                    fill[i] += 1;
                }
            }
        }
        // Unknowns with the same blocks (for a beam network: the DOFs of one node) seed the
        // same patch: each seed's patch is kept under the first of them.
        let mut patch_key: Vec<usize> = (0..n).collect();
        let mut first_with: std::collections::HashMap<&[usize], usize> =
            std::collections::HashMap::new();
        for (i, key) in patch_key.iter_mut().enumerate() {
            let blocks = &block_list[block_start[i]..block_start[i + 1]];
            *key = *first_with.entry(blocks).or_insert(i);
        }
        drop(first_with);
        let m = groups.iter().map(|g| g.unknowns.len()).max().unwrap_or(0);
        let scratch = Scratch {
            g: vec![0.0; m],
            h: vec![0.0; m * m],
            l: vec![0.0; m * m],
            d: vec![0.0; m],
            y0: vec![0.0; m],
            scale: vec![0.0; m],
            bg: vec![0.0; max_k],
            bh: vec![0.0; max_k * max_k],
        };
        let failing = Vec::with_capacity(groups.len());
        Some(Relaxer {
            groups,
            scratch: [scratch.clone(), scratch],
            failing,
            x2: Vec::new(),
            block_start,
            block_list,
            group_of,
            free: free.to_vec(),
            patch: Group::default(),
            in_patch: vec![false; n],
            block_used: vec![false; nb],
            used: Vec::new(),
            seeds: Vec::new(),
            patch_of: vec![KeptPatch::None; n],
            patch_key,
            patch_budget: PATCH_CACHE_PER_UNKNOWN * n,
        })
    }

    /// Relaxes the groups with an unknown that fails the residual `test` at the last assembly
    /// of `system` (at `x`) by a diagonal correction `|r_i| / |K_ii|` above `threshold` times
    /// its round-off scale `s_i` ([`Problem::roundoff_scales`]; 0: every failing group), each to
    /// the full `test`. Moves only the groups' unknowns of `x`.
    pub fn relax(
        &mut self,
        problem: &dyn Problem,
        system: &System,
        x: &mut [f64],
        test: ResidualTest,
        threshold: f64,
    ) -> RelaxStats {
        let diag = system.pattern().diag();
        let values = system.matrix_values();
        let residual = system.residual();
        let f_ext = system.external_force();
        let passes = test.passes(system);
        let scales = system.roundoff_scales();
        // The threshold first: it is cheaper than the test (no square root) and rejects most.
        let selected = |i: usize| {
            let (r, k) = (residual[i], values[diag[i]]);
            r.abs() > threshold * scales[i] * k.abs() && !passes(i, r, k)
        };
        self.failing.clear();
        for (gi, grp) in self.groups.iter().enumerate() {
            if grp.unknowns.iter().any(|&i| selected(i)) {
                self.failing.push(gi);
            }
        }
        // One group's relaxation from the system's residual and tangent rows (exactly its local
        // gradient and Hessian there) into `x`.
        let work = |sc: &mut Scratch, groups: &[usize], x: &mut [f64]| {
            let mut stats = RelaxStats::default();
            for &gi in groups {
                let grp = &self.groups[gi];
                sc.load_rows(grp, residual, values);
                let (moved, its) = sc.relax_group(problem, grp, x, f_ext, &passes, true);
                stats.iterations += its;
                if moved {
                    stats.moved += 1;
                }
            }
            stats
        };
        let [s0, s1] = &mut self.scratch;
        let failing = &self.failing[..];
        let total: usize = failing
            .iter()
            .map(|&gi| self.groups[gi].unknowns.len())
            .sum();
        if !system.is_parallel() || failing.len() < 2 || total < PAR_MIN_UNKNOWNS {
            return work(s0, failing, x);
        }
        // Two workers on halves of the failing groups (by unknowns). No block touches two
        // groups (a group is a connected component under "appear in a common block"), and the
        // unknowns a group holds are in no group, so a group's local solve reads only its own
        // unknowns and held ones: each half runs on its own copy of `x`, the result is the
        // serial one bit for bit, and the second half's unknowns are copied back.
        let mut acc = 0;
        let cut = failing
            .iter()
            .position(|&gi| {
                acc += self.groups[gi].unknowns.len();
                2 * acc >= total
            })
            .map_or(failing.len(), |p| p + 1)
            .min(failing.len() - 1);
        let (a, b) = failing.split_at(cut);
        self.x2.clear();
        self.x2.extend_from_slice(x);
        let x2 = &mut self.x2;
        let (sa, sb) = rayon::join(|| work(s0, a, x), || work(s1, b, x2));
        for &gi in b {
            for &i in &self.groups[gi].unknowns {
                x[i] = x2[i];
            }
        }
        RelaxStats {
            moved: sa.moved + sb.moved,
            iterations: sa.iterations + sb.iterations,
        }
    }

    /// Relaxes up to `count` patches around the free unknowns outside every group (the
    /// crosslinks of a beam network) that fail the residual `test` at the last assembly of
    /// `system` (at `x`), worst first by `|r_i|/√K_ii`. A patch is its seed's unknowns, every
    /// free unknown of the blocks around the seed, and the whole groups among them; the patches
    /// of one pass share no block, so each is relaxed from a residual that no earlier patch of
    /// the pass changed. Each is brought to equilibrium by the dense local Newton of the groups,
    /// from its own blocks. Serial, in a fixed order: the same result whatever the thread
    /// count. The buffers are the relaxer's and are reused. A seed's patch is built once (its
    /// unknowns, blocks, band ordering and index lookup: [`Group::finish`] allocates a few
    /// hundred entries) and kept for the next passes, up to [`PATCH_CACHE_PER_UNKNOWN`]
    /// entries per unknown of the problem in all; past that a new seed's patch is built at
    /// each pass. On the built-in example the building was about 4 % of the run.
    pub fn relax_patches(
        &mut self,
        problem: &dyn Problem,
        system: &System,
        x: &mut [f64],
        test: ResidualTest,
        count: usize,
    ) -> RelaxStats {
        let mut stats = RelaxStats::default();
        let n = x.len();
        if count == 0 || n != self.free.len() {
            return stats;
        }
        let diag = system.pattern().diag();
        let values = system.matrix_values();
        let residual = system.residual();
        let passes = test.passes(system);
        self.seeds.clear();
        for i in 0..n {
            if self.free[i] && self.group_of[i] == usize::MAX {
                let k = values[diag[i]];
                if !passes(i, residual[i], k) {
                    self.seeds.push((residual[i].abs() / k.abs().sqrt(), i));
                }
            }
        }
        self.seeds
            .sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut done = 0;
        for s in 0..self.seeds.len() {
            if done == count {
                break;
            }
            let seed = self.seeds[s].1;
            let key = self.patch_key[seed];
            // The largest block of a patch built (not cached) just now, in `self.patch`.
            let mut fresh = 0;
            if matches!(self.patch_of[key], KeptPatch::None) {
                match self.gather_patch(problem, seed) {
                    None => {
                        self.patch_of[key] = KeptPatch::TooLarge;
                        continue;
                    }
                    Some(k) => {
                        let p = &self.patch;
                        let size = p.unknowns.len() + p.blocks.len() + p.local.len();
                        if size <= self.patch_budget {
                            self.patch_budget -= size;
                            let g = std::mem::take(&mut self.patch);
                            self.patch_of[key] = KeptPatch::Kept(Box::new((g, k)));
                        } else {
                            fresh = k;
                        }
                    }
                }
            }
            let (patch, k) = match &self.patch_of[key] {
                KeptPatch::Kept(kept) => (&kept.0, kept.1),
                KeptPatch::TooLarge => continue,
                KeptPatch::None => (&self.patch, fresh),
            };
            // Patches of one pass share no block.
            if patch.blocks.iter().any(|&b| self.block_used[b]) {
                continue;
            }
            for &b in &patch.blocks {
                self.block_used[b] = true;
            }
            self.used.extend_from_slice(&patch.blocks);
            done += 1;
            let sc = &mut self.scratch[0];
            sc.fit(patch.unknowns.len(), k);
            let (moved, its) =
                sc.relax_group(problem, patch, x, system.external_force(), &passes, false);
            stats.iterations += its;
            stats.moved += usize::from(moved);
        }
        for &b in &self.used {
            self.block_used[b] = false;
        }
        self.used.clear();
        stats
    }

    /// Builds the patch of `seed` into `self.patch` and returns its largest block; `None` when
    /// it has more than [`MAX_PATCH`] unknowns.
    fn gather_patch(&mut self, problem: &dyn Problem, seed: usize) -> Option<usize> {
        let p = &mut self.patch;
        p.unknowns.clear();
        let blocks_of = |i: usize| &self.block_list[self.block_start[i]..self.block_start[i + 1]];
        for &b in blocks_of(seed) {
            for &i in problem.block_dofs(b) {
                if i < self.free.len() && self.free[i] && !self.in_patch[i] {
                    self.in_patch[i] = true;
                    p.unknowns.push(i);
                }
            }
        }
        for k in 0..p.unknowns.len() {
            let g = self.group_of[p.unknowns[k]];
            if g != usize::MAX {
                for &i in &self.groups[g].unknowns {
                    if !self.in_patch[i] {
                        self.in_patch[i] = true;
                        p.unknowns.push(i);
                    }
                }
            }
        }
        p.unknowns.sort_unstable();
        p.blocks.clear();
        for &i in &p.unknowns {
            p.blocks.extend_from_slice(blocks_of(i));
        }
        p.blocks.sort_unstable();
        p.blocks.dedup();
        let max_block = (p.unknowns.len() <= MAX_PATCH).then(|| {
            // A patch's local solve starts from its own blocks: no positions in the matrix.
            p.finish(problem, None, &self.in_patch)
        });
        for &i in &p.unknowns {
            self.in_patch[i] = false;
        }
        max_block
    }
}

impl Group {
    /// Orders the unknowns for a narrow band and fills `local`, `band` and, with a `pattern`,
    /// `positions` (for [`Scratch::load_rows`]) from the unknowns and blocks; `member` marks the
    /// group's unknowns. Returns the largest block.
    fn finish(
        &mut self,
        problem: &dyn Problem,
        pattern: Option<&crate::SparsePattern>,
        member: &[bool],
    ) -> usize {
        let n = member.len();
        order_for_band(problem, self, member);
        // Local index of each unknown, looked up through the sorted (global, local) pairs.
        let mut lookup: Vec<(usize, usize)> = self
            .unknowns
            .iter()
            .enumerate()
            .map(|(l, &i)| (i, l))
            .collect();
        lookup.sort_unstable();
        let m = self.unknowns.len();
        let mut band = 0;
        let mut max_k = 0;
        self.local.clear();
        for &b in &self.blocks {
            let dofs = problem.block_dofs(b);
            max_k = max_k.max(dofs.len());
            let first = self.local.len();
            for &i in dofs {
                let l = if i < n && member[i] {
                    lookup
                        .binary_search_by_key(&i, |&(g, _)| g)
                        .map_or(usize::MAX, |p| lookup[p].1)
                } else {
                    usize::MAX
                };
                self.local.push(l);
            }
            let ls = &self.local[first..];
            for &a in ls.iter().filter(|&&a| a != usize::MAX) {
                for &c in ls.iter().filter(|&&c| c != usize::MAX) {
                    band = band.max(a.abs_diff(c));
                }
            }
        }
        self.band = band;
        self.positions.clear();
        let Some(pattern) = pattern else {
            return max_k;
        };
        self.positions.extend((0..m * m).map(|k| {
            if (k % m).abs_diff(k / m) > band {
                return usize::MAX;
            }
            pattern
                .find(self.unknowns[k % m], self.unknowns[k / m])
                .unwrap_or(usize::MAX)
        }));
        max_k
    }
}

/// The residual test of the global iteration, per unknown: the arguments of
/// [`System::residual_converged`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ResidualTest {
    /// Relative tolerance (of the load level, in Jacobi-scaled units).
    pub rel: f64,
    /// Absolute floor.
    pub abs: f64,
    /// Round-off factor.
    pub roundoff: f64,
}

impl ResidualTest {
    /// Whether unknown `i` with residual `r` and diagonal `k` passes, at the load level and
    /// round-off scales of the last assembly of `system`.
    fn passes(self, system: &System) -> impl Fn(usize, f64, f64) -> bool + '_ {
        let level = system.load_level();
        let scales = system.roundoff_scales();
        move |i: usize, r: f64, k: f64| {
            let (r, k) = (r.abs(), k.abs());
            r <= self.abs
                || r <= self.rel * level * k.sqrt()
                || r <= self.roundoff * f64::EPSILON * scales[i] * k
        }
    }
}

impl Scratch {
    /// Local energy of the group `grp` at `x` (`Σ_b E_b − f·x` over its blocks and unknowns); with
    /// `derivatives`, its gradient into `self.g` and Hessian into `self.h` (`m × m`,
    /// column-major). Also returns `Σ_b |E_b| + |f·x|` (for the round-off of the energy).
    fn local_eval(
        &mut self,
        problem: &dyn Problem,
        grp: &Group,
        x: &[f64],
        f_ext: &[f64],
        derivatives: bool,
    ) -> (f64, f64) {
        let m = grp.unknowns.len();
        if derivatives {
            self.g[..m].iter_mut().for_each(|v| *v = 0.0);
            for j in 0..m {
                let lo = j.saturating_sub(grp.band);
                let hi = (j + grp.band + 1).min(m);
                self.h[lo + m * j..hi + m * j]
                    .iter_mut()
                    .for_each(|v| *v = 0.0);
            }
        }
        let mut e = 0.0;
        let mut mag = 0.0;
        let mut off = 0;
        for &b in &grp.blocks {
            let k = problem.block_dofs(b).len();
            let map = &grp.local[off..off + k];
            off += k;
            let eb = if derivatives {
                self.bg[..k].iter_mut().for_each(|v| *v = 0.0);
                self.bh[..k * k].iter_mut().for_each(|v| *v = 0.0);
                let eb =
                    problem.eval_block(b, x, Some(&mut self.bg[..k]), Some(&mut self.bh[..k * k]));
                for (p, &lp) in map.iter().enumerate() {
                    if lp == usize::MAX {
                        continue;
                    }
                    self.g[lp] += self.bg[p];
                    for (q, &lq) in map.iter().enumerate() {
                        if lq != usize::MAX {
                            self.h[lp + m * lq] += self.bh[p + k * q];
                        }
                    }
                }
                eb
            } else {
                problem.eval_block(b, x, None, None)
            };
            e += eb;
            mag += eb.abs();
        }
        let mut work = 0.0;
        for (l, &i) in grp.unknowns.iter().enumerate() {
            work += f_ext[i] * x[i];
            if derivatives {
                self.g[l] -= f_ext[i];
            }
        }
        (e - work, mag + work.abs())
    }

    /// The group's gradient and Hessian rows from the system's residual and matrix `values`
    /// (exactly its local gradient and Hessian at the state of the last assembly).
    fn load_rows(&mut self, grp: &Group, residual: &[f64], values: &[f64]) {
        for (l, &i) in grp.unknowns.iter().enumerate() {
            self.g[l] = residual[i];
        }
        let m = grp.unknowns.len();
        for j in 0..m {
            for i in j.saturating_sub(grp.band)..(j + grp.band + 1).min(m) {
                let q = grp.positions[i + m * j];
                self.h[i + m * j] = if q == usize::MAX { 0.0 } else { values[q] };
            }
        }
    }

    /// Grows the work space to groups of `m` unknowns and blocks of `k` (no change when large
    /// enough).
    fn fit(&mut self, m: usize, k: usize) {
        for v in [&mut self.g, &mut self.d, &mut self.y0, &mut self.scale] {
            if v.len() < m {
                v.resize(m, 0.0);
            }
        }
        for v in [&mut self.h, &mut self.l] {
            if v.len() < m * m {
                v.resize(m * m, 0.0);
            }
        }
        if self.bg.len() < k {
            self.bg.resize(k, 0.0);
            self.bh.resize(k * k, 0.0);
        }
    }

    /// Local Newton with backtracking on the group `grp`, its first step from the rows
    /// [`load_rows`](Self::load_rows) put in place when `preloaded` (else from its own blocks);
    /// returns whether `x` moved and the local iterations.
    fn relax_group(
        &mut self,
        problem: &dyn Problem,
        grp: &Group,
        x: &mut [f64],
        f_ext: &[f64],
        passes: &dyn Fn(usize, f64, f64) -> bool,
        preloaded: bool,
    ) -> (bool, usize) {
        let m = grp.unknowns.len();
        let mut moved = false;
        let mut its = 0;
        // The local energy, its magnitude and whether `g` and `h` hold the derivatives at `x`
        // already (a full step accepted below was evaluated with them).
        let mut known: Option<(f64, f64)> = None;
        for round in 0..MAX_LOCAL_ITERATIONS {
            let (e0, mag) = match known.take() {
                Some(k) => k,
                None => self.local_eval(problem, grp, x, f_ext, round > 0 || !preloaded),
            };
            if !e0.is_finite() {
                break;
            }
            let all_pass = grp
                .unknowns
                .iter()
                .enumerate()
                .all(|(l, &i)| passes(i, self.g[l], self.h[l + m * l]));
            if all_pass {
                break;
            }
            // Jacobi scaling by |K_ll| (a negative diagonal, an unknown past its own fold, is
            // handled by the shift); a zero one leaves the group to the global iteration.
            let mut ok = true;
            for l in 0..m {
                let k = self.h[l + m * l].abs();
                if !(k > 0.0 && k.is_finite()) {
                    ok = false;
                    break;
                }
                self.scale[l] = 1.0 / k.sqrt();
            }
            if !ok || !self.direction(m, grp.band) {
                break;
            }
            its += 1;
            let slope: f64 = (0..m).map(|l| self.g[l] * self.d[l]).sum();
            if slope.is_nan() || slope >= 0.0 {
                break;
            }
            let roundoff = 100.0 * f64::EPSILON * mag;
            for (l, &i) in grp.unknowns.iter().enumerate() {
                self.y0[l] = x[i];
            }
            if slope.abs() <= roundoff {
                // The energy cannot tell the full Newton step from the start: the group is at its
                // minimum to the energy's resolution and only its residual is left; one full step
                // (quadratically convergent there) removes it.
                for (l, &i) in grp.unknowns.iter().enumerate() {
                    x[i] = self.y0[l] + self.d[l];
                }
                moved = true;
                break;
            }
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..MAX_LOCAL_BACKTRACKS {
                if (alpha * slope).abs() <= roundoff {
                    break;
                }
                for (l, &i) in grp.unknowns.iter().enumerate() {
                    x[i] = self.y0[l] + alpha * self.d[l];
                }
                // The full step is usually accepted, and the next round needs the derivatives
                // there: evaluate them with its energy (the same energy bits as an energy-only
                // evaluation, since a block's energy does not depend on what else it returns).
                // The search below needs only `d`, `slope` and `e0`, which this keeps.
                let full = alpha == 1.0;
                let (et, mt) = self.local_eval(problem, grp, x, f_ext, full);
                if et.is_finite() && et <= e0 + 1e-4 * alpha * slope {
                    if full {
                        known = Some((et, mt));
                    }
                    accepted = true;
                    break;
                }
                let denom = 2.0 * (et - e0 - slope * alpha);
                let a_q = if et.is_finite() && denom > 0.0 {
                    -slope * alpha * alpha / denom
                } else {
                    0.25 * alpha
                };
                alpha = a_q.clamp(0.1 * alpha, 0.5 * alpha);
            }
            if !accepted {
                for (l, &i) in grp.unknowns.iter().enumerate() {
                    x[i] = self.y0[l];
                }
                break;
            }
            moved = true;
        }
        (moved, its)
    }

    /// `d = −H⁻¹ g` for the first `m` entries, by a dense Cholesky factorisation of the
    /// Jacobi-scaled `H` with a Levenberg shift grown from 0 while it is not positive definite;
    /// false when no shift up to 1e6 works.
    fn direction(&mut self, m: usize, band: usize) -> bool {
        let mut mu = 0.0;
        loop {
            if self.cholesky(m, band, mu) {
                break;
            }
            mu = if mu == 0.0 { 1e-8 } else { mu * 10.0 };
            if mu > 1e6 {
                return false;
            }
        }
        // Solve L Lᵀ z = −S g, d = S z.
        for l in 0..m {
            self.d[l] = -self.g[l] * self.scale[l];
        }
        for i in 0..m {
            let mut s = self.d[i];
            for k in i.saturating_sub(band)..i {
                s -= self.l[i + m * k] * self.d[k];
            }
            self.d[i] = s / self.l[i + m * i];
        }
        for i in (0..m).rev() {
            let mut s = self.d[i];
            for k in i + 1..(i + band + 1).min(m) {
                s -= self.l[k + m * i] * self.d[k];
            }
            self.d[i] = s / self.l[i + m * i];
        }
        for l in 0..m {
            self.d[l] *= self.scale[l];
        }
        self.d[..m].iter().all(|v| v.is_finite())
    }

    /// Lower Cholesky factor of `S H S + μ I` into `self.l` (entries within `band` of the
    /// diagonal: a band matrix keeps its band); false when not positive definite.
    fn cholesky(&mut self, m: usize, band: usize, mu: f64) -> bool {
        for j in 0..m {
            for i in j..(j + band + 1).min(m) {
                let mut s = self.h[i + m * j] * self.scale[i] * self.scale[j];
                if i == j {
                    s += mu;
                }
                for k in i.saturating_sub(band)..j {
                    s -= self.l[i + m * k] * self.l[j + m * k];
                }
                if i == j {
                    if s.is_nan() || s <= 1e-14 {
                        return false;
                    }
                    self.l[j + m * j] = s.sqrt();
                } else {
                    self.l[i + m * j] = s / self.l[j + m * j];
                }
            }
        }
        true
    }
}

/// Puts the unknowns of `grp` into a Cuthill–McKee order of their coupling graph (through the
/// group's blocks): breadth first from an unknown of least degree, neighbours by increasing
/// degree. For the interior of a segment this is node after node along the filament, which
/// makes the group's Hessian a band of half-width about 5.
fn order_for_band(problem: &dyn Problem, grp: &mut Group, local: &[bool]) {
    let m = grp.unknowns.len();
    let index = |i: usize| grp.unknowns.binary_search(&i).ok();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); m];
    for &b in &grp.blocks {
        let ls: Vec<usize> = problem
            .block_dofs(b)
            .iter()
            .filter(|&&i| i < local.len() && local[i])
            .filter_map(|&i| index(i))
            .collect();
        for &a in &ls {
            for &c in &ls {
                if a != c {
                    adj[a].push(c);
                }
            }
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    let mut order = Vec::with_capacity(m);
    let mut seen = vec![false; m];
    while order.len() < m {
        let start = (0..m)
            .filter(|&v| !seen[v])
            .min_by_key(|&v| (adj[v].len(), v))
            .unwrap_or(0);
        seen[start] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let v = order[head];
            head += 1;
            let mut next: Vec<usize> = adj[v].iter().copied().filter(|&w| !seen[w]).collect();
            next.sort_by_key(|&w| (adj[w].len(), w));
            for w in next {
                seen[w] = true;
                order.push(w);
            }
        }
    }
    grp.unknowns = order.iter().map(|&v| grp.unknowns[v]).collect();
}
