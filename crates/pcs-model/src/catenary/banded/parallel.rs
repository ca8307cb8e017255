//! The parallel phases on the rayon pool. Called from inside a rayon worker (a sweep's case
//! building its catenary), the work joins that pool instead of starting threads of its own, so
//! a sweep never runs more threads than the pool has. Every helper returns its results in item
//! order and each item's result depends on the item alone, so the output is the same bits
//! whatever the pool's size and scheduling.

use rayon::prelude::*;

/// Pieces per pool thread in [`parallel_pieces`] (small pieces, so uneven ones do not leave a
/// thread idle).
const PIECES_PER_THREAD: usize = 6;

/// Maps `f` over small contiguous pieces of `items` on the pool, with one workspace from `init`
/// per rayon job, and concatenates the results in item order. `f` must give each item a result
/// that depends on the item alone (not on the piece it came in or the workspace's history).
pub(super) fn parallel_pieces<T: Sync, R: Send, W>(
    items: &[T],
    init: impl Fn() -> W + Sync + Send,
    f: impl Fn(&mut W, &[T]) -> Vec<R> + Sync + Send,
) -> Vec<R> {
    let threads = rayon::current_num_threads().min(items.len().max(1));
    if threads <= 1 {
        return f(&mut init(), items);
    }
    let size = items.len().div_ceil(threads * PIECES_PER_THREAD).max(1);
    let done: Vec<Vec<R>> = items
        .par_chunks(size)
        .map_init(init, |w, piece| f(w, piece))
        .collect();
    done.into_iter().flatten().collect()
}

/// Maps `f` over one contiguous chunk of `items` per pool thread and concatenates in order.
pub(super) fn parallel_chunks<T: Sync, R: Send>(
    items: &[T],
    f: impl Fn(&[T]) -> Vec<R> + Sync + Send,
) -> Vec<R> {
    let threads = rayon::current_num_threads().min(items.len().max(1));
    if threads <= 1 {
        return f(items);
    }
    let chunk = items.len().div_ceil(threads).max(1);
    let done: Vec<Vec<R>> = items.par_chunks(chunk).map(f).collect();
    done.into_iter().flatten().collect()
}

/// Runs `f(first_row, block)` on blocks of whole rows (`row_len` values each) of `rows`, one
/// block per pool thread.
pub(super) fn parallel_row_blocks(
    rows: &mut [f64],
    row_len: usize,
    f: impl Fn(usize, &mut [f64]) + Sync + Send,
) {
    let n = rows.len() / row_len.max(1);
    let threads = rayon::current_num_threads().clamp(1, n.max(1));
    let per = n.div_ceil(threads).max(1);
    rows.par_chunks_mut(per * row_len.max(1))
        .enumerate()
        .for_each(|(t, block)| f(t * per, block));
}
