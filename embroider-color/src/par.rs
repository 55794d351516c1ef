//! Deterministic parallelism over the rows of a region's box, on rayon.
//!
//! Work is cut into blocks of rows whose bounds depend only on the data and the block size
//! the caller picks, and results come back in row order, so a floating-point reduction
//! over the blocks (summed in that order) gives the same bits whatever the number of
//! threads. Callers that merge exactly (integer counts, minima) may pick the block size
//! from the number of threads. The blocks run on the caller's rayon pool (the global one,
//! sized by `RAYON_NUM_THREADS`, or the pool a caller `install`s): nested inside the
//! pipeline's per-region tasks they share its workers instead of spawning more.

use rayon::prelude::*;
use std::ops::Range;

/// Boxes with fewer pixels run on one thread: splitting would cost more than it saves.
const MIN_PARALLEL_PIXELS: usize = 1 << 16;

/// Rows per block for floating-point reductions (fixed, so that the partial sums do not
/// depend on the number of threads).
pub(crate) const BLOCK_ROWS: usize = 16;

/// The number of threads for a box of `pixels` pixels: the current rayon pool's, or one
/// for a small box.
pub(crate) fn threads_for(pixels: usize) -> usize {
    if pixels < MIN_PARALLEL_PIXELS {
        return 1;
    }
    rayon::current_num_threads()
}

/// Runs `f` on the row ranges `0..block`, `block..2 block`, ... of `0..h`, each with its
/// rows of `data` (`row_len` entries per row, `data.len() == h * row_len`), and returns
/// the results in row order: on the calling thread when `threads` is 1, else as rayon
/// tasks (idle workers steal blocks, so a busy machine delays nothing). Which thread runs
/// a block does not change its result.
pub(crate) fn map_blocks_mut<E, T, F>(
    data: &mut [E],
    row_len: usize,
    h: usize,
    block: usize,
    threads: usize,
    f: F,
) -> Vec<T>
where
    E: Send,
    T: Send,
    F: Fn(Range<usize>, &mut [E]) -> T + Sync,
{
    let block = block.max(1);
    let row_len = row_len.max(1);
    let range = |k: usize| k * block..((k + 1) * block).min(h);
    let chunk = block * row_len;
    if threads <= 1 || h <= block {
        return data
            .chunks_mut(chunk)
            .enumerate()
            .map(|(k, rows)| f(range(k), rows))
            .collect();
    }
    // `collect` on an indexed parallel iterator keeps the blocks' order.
    data.par_chunks_mut(chunk)
        .enumerate()
        .map(|(k, rows)| f(range(k), rows))
        .collect()
}

/// [`map_blocks_mut`] without data.
pub(crate) fn map_blocks<T, F>(h: usize, block: usize, threads: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(Range<usize>) -> T + Sync,
{
    let mut rows = vec![(); h];
    map_blocks_mut(&mut rows, 1, h, block, threads, |r, _| f(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_rows_in_order_whatever_the_threads() {
        for threads in [1, 2, 3, 8] {
            let mut data: Vec<usize> = vec![0; 37 * 3];
            let ranges = map_blocks_mut(&mut data, 3, 37, 5, threads, |r, rows| {
                for (k, v) in rows.iter_mut().enumerate() {
                    *v = r.start * 3 + k;
                }
                r
            });
            assert_eq!(ranges.len(), 8);
            assert_eq!(ranges[0], 0..5);
            assert_eq!(ranges[7], 35..37);
            assert!(data.iter().enumerate().all(|(i, &v)| v == i));
            assert_eq!(
                map_blocks(37, 5, threads, |r| r.len())
                    .iter()
                    .sum::<usize>(),
                37
            );
        }
        assert!(map_blocks(0, 5, 2, |r| r.len()).is_empty());
    }

    #[test]
    fn threads_follow_the_callers_pool() {
        for n in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap();
            assert_eq!(pool.install(|| threads_for(MIN_PARALLEL_PIXELS)), n);
        }
        assert_eq!(threads_for(MIN_PARALLEL_PIXELS - 1), 1);
    }
}
