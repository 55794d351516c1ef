//! Seeded input generators for embroider's criterion benches.
