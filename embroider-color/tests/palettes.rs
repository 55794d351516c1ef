//! Reading the palette fixtures from disk, and matching against a user palette.

use embroider_color::{
    Color, MatchParams, Matcher, read_csv_path, read_gpl_path, read_palette_path,
};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/palettes")
        .join(name)
}

#[test]
fn gpl_fixture() {
    let cat = read_gpl_path(fixture("sample-rayon.gpl")).unwrap();
    assert_eq!(cat.name, "Sample Rayon");
    let got: Vec<(&str, &str, [u8; 3])> = cat
        .threads
        .iter()
        .map(|t| (t.code.as_str(), t.name.as_str(), t.rgb))
        .collect();
    assert_eq!(
        got,
        vec![
            ("1001", "White", [255, 255, 255]),
            ("1000", "Black", [0, 0, 0]),
            ("1624", "Sugar Pink", [240, 186, 212]),
            ("1147", "Red", [200, 16, 46]),
            ("5", "Deep Blue", [20, 60, 160]),
        ]
    );
    assert!(cat.threads.iter().all(|t| t.brand == "Sample Rayon"));
    assert_eq!(read_palette_path(fixture("sample-rayon.gpl")).unwrap(), cat);
}

#[test]
fn csv_fixture() {
    let cat = read_csv_path(fixture("sample.csv")).unwrap();
    assert_eq!(cat.name, "sample");
    assert_eq!(cat.len(), 4);
    assert_eq!(cat.threads[2].name, "Pink, sugar");
    assert_eq!(cat.threads[2].brand, "sample");
    assert_eq!(cat.threads[3].rgb, [0xC8, 0x10, 0x2E]);
    assert_eq!(read_palette_path(fixture("sample.csv")).unwrap(), cat);
}

#[test]
fn user_palette_matching() {
    let cat = read_gpl_path(fixture("sample-rayon.gpl")).unwrap();
    let m = Matcher::new(&cat).unwrap();
    let best = m
        .best_pair(
            Color::from_srgb8([235, 180, 205]),
            Color::from_srgb8([252, 252, 252]),
            &MatchParams::default(),
        )
        .unwrap();
    assert_eq!(cat.threads[best.background].name, "Sugar Pink");
    assert_eq!(cat.threads[best.foreground].name, "White");
}
