//! Compressed sparse rows: many short lists in one flat array, row `r` being
//! `values[offsets[r]..offsets[r + 1]]`.
//!
//! An internal building block (reached as `embroider_core::internals`) shared with
//! embroider-stitch: grid buckets, adjacency lists, the sparse solver's counting sorts. It
//! carries no stability promise: it may change or move without notice. It depends on nothing
//! else in the crate.
//!
//! ```
//! use embroider_core::internals::Csr;
//!
//! // Values grouped by row, in the order they came within each row.
//! let c: Csr<char> = Csr::from_pairs(3, [(2, 'a'), (0, 'b'), (2, 'c')]);
//! assert_eq!(c.row(0), &['b']);
//! assert!(c.row(1).is_empty());
//! assert_eq!(c.row(2), &['a', 'c']);
//! ```

/// The integer type of [`Csr`]'s offsets: `u32` halves the offsets of tables with many
/// rows (grid cells), `usize` is what slices and faer take.
pub trait Offset: Copy + PartialEq + std::fmt::Debug {
    /// Zero.
    const ZERO: Self;
    /// As an index.
    fn to_usize(self) -> usize;
    /// From an index (which must fit).
    fn from_usize(n: usize) -> Self;
}

impl Offset for usize {
    const ZERO: usize = 0;
    #[inline]
    fn to_usize(self) -> usize {
        self
    }
    #[inline]
    fn from_usize(n: usize) -> usize {
        n
    }
}

impl Offset for u32 {
    const ZERO: u32 = 0;
    #[inline]
    fn to_usize(self) -> usize {
        self as usize
    }
    #[inline]
    fn from_usize(n: usize) -> u32 {
        debug_assert!(u32::try_from(n).is_ok(), "{n} values overflow u32 offsets");
        n as u32
    }
}

/// Rows of values in one flat array (see the module documentation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Csr<T, O = usize> {
    /// `n_rows + 1` offsets, non-decreasing, from 0 to `values.len()`.
    offsets: Vec<O>,
    values: Vec<T>,
}

impl<T, O: Offset> Default for Csr<T, O> {
    /// No rows.
    fn default() -> Self {
        Csr {
            offsets: vec![O::ZERO],
            values: Vec::new(),
        }
    }
}

impl<T: Copy, O: Offset> Csr<T, O> {
    /// Groups `(row, value)` pairs by row, keeping their order within each row: a stable
    /// counting sort, linear in the pairs. `pairs` is iterated up to three times (count,
    /// first value, fill) and must yield the same pairs each time; every row is below
    /// `n_rows`. Where making the pairs costs more than counting them, [`CsrCounter`] takes
    /// the two passes from the caller.
    pub fn from_pairs<I>(n_rows: usize, pairs: I) -> Csr<T, O>
    where
        I: IntoIterator<Item = (usize, T)>,
        I::IntoIter: Clone,
    {
        let pairs = pairs.into_iter();
        let mut counter = CsrCounter::new(n_rows);
        for (r, _) in pairs.clone() {
            counter.count(r);
        }
        // The first value stands in for the places not written yet.
        let Some((_, first)) = pairs.clone().next() else {
            return Csr {
                offsets: vec![O::ZERO; n_rows + 1],
                values: Vec::new(),
            };
        };
        let mut filler = counter.filler(first);
        for (r, v) in pairs {
            filler.put(r, v);
        }
        filler.finish()
    }

    /// Rows from `(row, value)` pairs already in row order (rows non-decreasing, each below
    /// `n_rows`), in one pass.
    pub fn from_sorted(n_rows: usize, pairs: impl IntoIterator<Item = (usize, T)>) -> Csr<T, O> {
        let pairs = pairs.into_iter();
        let (lower, upper) = pairs.size_hint();
        let mut values = Vec::with_capacity(upper.unwrap_or(lower));
        let mut offsets = vec![O::ZERO; n_rows + 1];
        let mut last = 0;
        for (r, v) in pairs {
            debug_assert!(r >= last, "row {r} after row {last}");
            last = r;
            bump(&mut offsets[r + 1]);
            values.push(v);
        }
        prefix_sums(&mut offsets);
        Csr { offsets, values }
    }

    /// Removes consecutive repeats within each row (as [`Vec::dedup`] does), in place.
    pub fn dedup_rows(&mut self)
    where
        T: PartialEq,
    {
        let mut kept = 0;
        let mut from = 0;
        for r in 0..self.n_rows() {
            let to = self.offsets[r + 1].to_usize();
            let row_start = kept;
            for k in from..to {
                if kept == row_start || self.values[k] != self.values[kept - 1] {
                    self.values[kept] = self.values[k];
                    kept += 1;
                }
            }
            from = to;
            self.offsets[r + 1] = O::from_usize(kept);
        }
        self.values.truncate(kept);
    }
}

impl<T, O: Offset> Csr<T, O> {
    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Row `r`'s values.
    #[inline]
    pub fn row(&self, r: usize) -> &[T] {
        &self.values[self.offsets[r].to_usize()..self.offsets[r + 1].to_usize()]
    }

    /// Row `r`'s values, to reorder or change in place.
    #[inline]
    pub fn row_mut(&mut self, r: usize) -> &mut [T] {
        &mut self.values[self.offsets[r].to_usize()..self.offsets[r + 1].to_usize()]
    }

    /// Every value, row after row.
    pub fn values(&self) -> &[T] {
        &self.values
    }

    /// The `n_rows + 1` offsets.
    pub fn offsets(&self) -> &[O] {
        &self.offsets
    }

    /// Number of values in all rows.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether every row is empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The offsets and the values.
    pub fn into_parts(self) -> (Vec<O>, Vec<T>) {
        (self.offsets, self.values)
    }
}

/// The counting pass of a [`Csr`] built in two passes that the caller writes: count every
/// value's row, then [`CsrCounter::filler`] and put the values, rows in the same order as
/// counted (their order within each row is kept).
///
/// ```
/// use embroider_core::internals::{Csr, CsrCounter};
///
/// let edges = [(0, 2), (1, 2)];
/// let mut counter: CsrCounter<u32> = CsrCounter::new(3);
/// for &(a, b) in &edges {
///     counter.count(a);
///     counter.count(b);
/// }
/// let mut filler = counter.filler(0);
/// for &(a, b) in &edges {
///     filler.put(a, b);
///     filler.put(b, a);
/// }
/// let neighbours: Csr<usize, u32> = filler.finish();
/// assert_eq!(neighbours.row(2), &[0, 1]);
/// ```
#[derive(Debug, Clone)]
pub struct CsrCounter<O = usize> {
    /// Row `r`'s count at `r + 1`.
    offsets: Vec<O>,
}

impl<O: Offset> CsrCounter<O> {
    /// No values yet in `n_rows` rows.
    pub fn new(n_rows: usize) -> CsrCounter<O> {
        CsrCounter {
            offsets: vec![O::ZERO; n_rows + 1],
        }
    }

    /// One more value in row `row`.
    #[inline]
    pub fn count(&mut self, row: usize) {
        bump(&mut self.offsets[row + 1]);
    }

    /// The filling pass; `stand_in` holds the places until their values are put.
    pub fn filler<T: Copy>(mut self, stand_in: T) -> CsrFiller<T, O> {
        // Prefix sums of the counts: offsets[r] is where row r starts.
        prefix_sums(&mut self.offsets);
        let total = self.offsets[self.offsets.len() - 1].to_usize();
        CsrFiller {
            next: self.offsets.clone(),
            csr: Csr {
                offsets: self.offsets,
                values: vec![stand_in; total],
            },
        }
    }
}

/// The filling pass of a [`CsrCounter`].
#[derive(Debug, Clone)]
pub struct CsrFiller<T, O = usize> {
    csr: Csr<T, O>,
    /// The next free place of each row.
    next: Vec<O>,
}

impl<T, O: Offset> CsrFiller<T, O> {
    /// Puts `value` at the next free place of row `row`.
    #[inline]
    pub fn put(&mut self, row: usize, value: T) {
        self.csr.values[self.next[row].to_usize()] = value;
        bump(&mut self.next[row]);
    }

    /// The table; every counted place must have been put.
    pub fn finish(self) -> Csr<T, O> {
        debug_assert!(
            self.next[..self.csr.n_rows()] == self.csr.offsets[1..],
            "as many values put as counted in every row"
        );
        self.csr
    }
}

#[inline]
fn bump<O: Offset>(o: &mut O) {
    *o = O::from_usize(o.to_usize() + 1);
}

/// Turns per-row counts (row `r`'s at `offsets[r + 1]`) into offsets.
fn prefix_sums<O: Offset>(offsets: &mut [O]) {
    for r in 1..offsets.len() {
        offsets[r] = O::from_usize(offsets[r].to_usize() + offsets[r - 1].to_usize());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_keep_their_order_within_rows() {
        let c: Csr<u32, u32> = Csr::from_pairs(4, [(3, 7), (1, 5), (3, 2), (1, 9), (3, 7)]);
        assert_eq!(c.n_rows(), 4);
        assert_eq!(c.offsets(), &[0, 0, 2, 2, 5]);
        assert_eq!(c.values(), &[5, 9, 7, 2, 7]);
        assert_eq!(c.row(3), &[7, 2, 7]);
        assert_eq!(c.len(), 5);
    }

    #[test]
    fn two_passes_by_the_caller() {
        // Each edge in both rows, as an adjacency list is built.
        let edges = [(0usize, 3u32), (2, 3), (0, 2)];
        let mut counter: CsrCounter<u32> = CsrCounter::new(4);
        for &(a, b) in &edges {
            counter.count(a);
            counter.count(b as usize);
        }
        let mut filler = counter.filler(u32::MAX);
        for &(a, b) in &edges {
            filler.put(a, b);
            filler.put(b as usize, a as u32);
        }
        let c = filler.finish();
        let pairs = edges
            .iter()
            .flat_map(|&(a, b)| [(a, b), (b as usize, a as u32)]);
        assert_eq!(c, Csr::from_pairs(4, pairs));
        assert_eq!(c.row(3), &[0, 2]);
        assert_eq!(c.row(1), &[] as &[u32]);
    }

    #[test]
    fn empty_tables() {
        let c: Csr<u8> = Csr::from_pairs(3, std::iter::empty());
        assert!(c.is_empty());
        assert_eq!(c.offsets(), &[0, 0, 0, 0]);
        let d: Csr<u8> = Csr::default();
        assert_eq!((d.n_rows(), d.len()), (0, 0));
        let s: Csr<u8> = Csr::from_sorted(0, std::iter::empty());
        assert_eq!(s, d);
    }

    #[test]
    fn sorted_pairs_in_one_pass() {
        let pairs = [(0, 'a'), (0, 'b'), (2, 'c')];
        let s: Csr<char> = Csr::from_sorted(4, pairs);
        assert_eq!(s, Csr::from_pairs(4, pairs));
        assert_eq!(s.row(3), &[] as &[char]);
    }

    #[test]
    fn dedup_keeps_rows_apart() {
        // Row 1 starts with the value row 0 ends with: both stay.
        let mut c: Csr<u32> = Csr::from_pairs(3, [(0, 1), (0, 1), (0, 2), (1, 2), (1, 2), (2, 3)]);
        c.dedup_rows();
        assert_eq!(c.offsets(), &[0, 2, 3, 4]);
        assert_eq!(c.values(), &[1, 2, 2, 3]);
        c.row_mut(0).reverse();
        assert_eq!(c.row(0), &[2, 1]);
        assert_eq!(c.into_parts(), (vec![0, 2, 3, 4], vec![2, 1, 2, 3]));
    }
}
