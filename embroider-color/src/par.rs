//! Deterministic parallelism over the rows of a region's box.
//!
//! Work is cut into blocks of rows whose bounds depend only on the data and the block size
//! the caller picks, and results come back in row order, so a floating-point reduction
//! over the blocks (summed in that order) gives the same bits whatever the number of
//! threads. Callers that merge exactly (integer counts, minima) may pick the block size
//! from the number of threads.

use std::ops::Range;
use std::sync::Mutex;

/// Boxes with fewer pixels run on one thread: spawning would cost more than it saves.
const MIN_PARALLEL_PIXELS: usize = 1 << 16;

/// Rows per block for floating-point reductions (fixed, so that the partial sums do not
/// depend on the number of threads).
pub(crate) const BLOCK_ROWS: usize = 16;

/// The number of threads for a box of `pixels` pixels: one per core, or one for a small
/// box.
pub(crate) fn threads_for(pixels: usize) -> usize {
    if pixels < MIN_PARALLEL_PIXELS {
        return 1;
    }
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `f` on the row ranges `0..block`, `block..2 block`, ... of `0..h`, each with its
/// rows of `data` (`row_len` entries per row, `data.len() == h * row_len`), and returns
/// the results in row order.
///
/// The calling thread and up to `threads - 1` helpers take the blocks one at a time from
/// a shared queue, so a helper that the scheduler starts late (the machine may be busy)
/// delays nothing: the calling thread goes on with the remaining blocks. Which thread
/// runs a block does not change its result.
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
    let blocks = h.div_ceil(block);
    let queue = Mutex::new(data.chunks_mut(block * row_len).enumerate());
    let work = || -> Vec<(usize, T)> {
        let mut done = Vec::new();
        loop {
            // A panic in `f` is a bug of this crate; the queue itself stays consistent.
            let next = queue.lock().unwrap_or_else(|e| e.into_inner()).next();
            let Some((k, rows)) = next else {
                return done;
            };
            let a = k * block;
            done.push((k, f(a..(a + block).min(h), rows)));
        }
    };
    let mut slots: Vec<Option<T>> = (0..blocks).map(|_| None).collect();
    std::thread::scope(|s| {
        let helpers: Vec<_> = (1..threads.clamp(1, blocks.max(1)))
            .map(|_| s.spawn(work))
            .collect();
        let mut parts = vec![work()];
        for helper in helpers {
            match helper.join() {
                Ok(part) => parts.push(part),
                Err(e) => std::panic::resume_unwind(e),
            }
        }
        for (k, t) in parts.into_iter().flatten() {
            slots[k] = Some(t);
        }
    });
    // Every block was taken from the queue exactly once.
    slots.into_iter().flatten().collect()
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
}
