//! Helpers for the parts of the pipeline that run on rayon's threads.
//!
//! Each helper cuts the work into chunks of consecutive items whose size is a constant
//! ([`CHUNK`]), never a function of the number of threads, runs the chunks on rayon's threads,
//! and puts their results together in chunk order. Each item's result is computed by the same
//! code as in a serial loop, reading only shared input, so the whole is the serial result, bit
//! for bit, whatever the number of threads.

use rayon::prelude::*;
use std::ops::Range;

/// Items (filaments, crosslinks) per chunk.
pub(crate) const CHUNK: usize = 2048;

/// The chunks of `0..n`, in order.
fn chunks(n: usize) -> impl IndexedParallelIterator<Item = Range<usize>> {
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(move |k| k * CHUNK..((k + 1) * CHUNK).min(n))
}

/// Calls `f(i, row)` for every row `i` of the compressed rows `list`, row `i` being
/// `list[start[i]..start[i + 1]]` (`start` non-decreasing, `start.len() − 1` rows, the last
/// entry `list.len()`).
pub(crate) fn for_rows<T: Send>(
    list: &mut [T],
    start: &[usize],
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    let n = start.len() - 1;
    // The rows of each chunk, as disjoint slices of `list`.
    let mut parts = Vec::with_capacity(n.div_ceil(CHUNK));
    let mut rest = list;
    for k in 0..n.div_ceil(CHUNK) {
        let rows = k * CHUNK..((k + 1) * CHUNK).min(n);
        let (part, tail) = rest.split_at_mut(start[rows.end] - start[rows.start]);
        rest = tail;
        parts.push((rows, part));
    }
    parts.into_par_iter().for_each(|(rows, part)| {
        let base = start[rows.start];
        for i in rows {
            f(i, &mut part[start[i] - base..start[i + 1] - base]);
        }
    });
}

/// Whether `ok(i)` holds for every `i` in `0..n` (checked on rayon's threads, chunk by chunk).
pub(crate) fn all(n: usize, ok: impl Fn(usize) -> bool + Sync) -> bool {
    chunks(n).all(|r| r.into_iter().all(&ok))
}
