//! Property tests of the compressed-sparse-row helper: it groups like a `Vec` per row
//! filled in order (the counting sort is stable), whatever the offset type, and its other
//! constructors and the per-row dedup agree with the same naive model.

use embroider_core::internals::Csr;
use proptest::prelude::*;

/// The naive model: one `Vec` per row, pushed in order.
fn naive(n_rows: usize, pairs: &[(usize, u16)]) -> Vec<Vec<u16>> {
    let mut rows = vec![Vec::new(); n_rows];
    for &(r, v) in pairs {
        rows[r].push(v);
    }
    rows
}

fn rows_of<O: embroider_core::internals::Offset>(c: &Csr<u16, O>) -> Vec<Vec<u16>> {
    (0..c.n_rows()).map(|r| c.row(r).to_vec()).collect()
}

/// Up to 40 rows and 300 pairs, values from a small range so rows repeat values.
fn table() -> impl Strategy<Value = (usize, Vec<(usize, u16)>)> {
    (1usize..40).prop_flat_map(|n| (Just(n), prop::collection::vec((0..n, 0u16..6), 0..300)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0xC5A), ..ProptestConfig::default() })]

    #[test]
    fn from_pairs_is_a_stable_grouping((n, pairs) in table()) {
        let c: Csr<u16> = Csr::from_pairs(n, pairs.iter().copied());
        prop_assert_eq!(rows_of(&c), naive(n, &pairs));
        let offsets = c.offsets();
        prop_assert_eq!(offsets.len(), n + 1);
        prop_assert_eq!(offsets[0], 0);
        prop_assert_eq!(offsets[n], pairs.len());
        prop_assert!(offsets.windows(2).all(|w| w[0] <= w[1]));
        let small: Csr<u16, u32> = Csr::from_pairs(n, pairs.iter().copied());
        prop_assert_eq!(small.values(), c.values());
        prop_assert!(small.offsets().iter().zip(offsets).all(|(&a, &b)| a as usize == b));
    }

    #[test]
    fn from_sorted_agrees_on_sorted_pairs((n, mut pairs) in table()) {
        // A stable sort by row keeps the order within rows, as the counting sort does.
        pairs.sort_by_key(|&(r, _)| r);
        let s: Csr<u16, u32> = Csr::from_sorted(n, pairs.iter().copied());
        prop_assert_eq!(&s, &Csr::from_pairs(n, pairs.iter().copied()));
        prop_assert_eq!(rows_of(&s), naive(n, &pairs));
    }

    #[test]
    fn dedup_rows_is_dedup_per_row((n, pairs) in table()) {
        let mut c: Csr<u16> = Csr::from_pairs(n, pairs.iter().copied());
        c.dedup_rows();
        let mut want = naive(n, &pairs);
        want.iter_mut().for_each(Vec::dedup);
        prop_assert_eq!(rows_of(&c), want);
        prop_assert_eq!(c.offsets()[n], c.len());
    }
}
