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
    /// `n_rows`.
    pub fn from_pairs<I>(n_rows: usize, pairs: I) -> Csr<T, O>
    where
        I: IntoIterator<Item = (usize, T)>,
        I::IntoIter: Clone,
    {
        let pairs = pairs.into_iter();
        // Count each row into the slot after it, then prefix sums: offsets[r] is where row r
        // starts.
        let mut offsets = vec![O::ZERO; n_rows + 1];
        for (r, _) in pairs.clone() {
            bump(&mut offsets[r + 1]);
        }
        prefix_sums(&mut offsets);
        // Fill: each pair goes to the next free place of its row. The first value stands in
        // for the places not written yet (all are written by the end).
        let total = offsets[n_rows].to_usize();
        let mut values = match pairs.clone().next() {
            Some((_, first)) => vec![first; total],
            None => Vec::new(),
        };
        let mut next = offsets.clone();
        for (r, v) in pairs {
            values[next[r].to_usize()] = v;
            bump(&mut next[r]);
        }
        Csr { offsets, values }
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
