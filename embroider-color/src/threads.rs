//! Threads as colours. [`Thread`] and [`Catalogue`] (with the built-in charts) are
//! `embroider-core`'s vocabulary, shared with the machine formats of `embroider-stitch`, and
//! re-exported here; [`ThreadColor`] gives a thread's [`Color`]. The tests check the charts'
//! names against their colours in CIE Lab.

pub use embroider_core::{BUILTIN_CATALOGUES, Catalogue, Thread};

use crate::color::Color;

/// A thread's colour: `thread.color()` once this trait is in scope.
pub trait ThreadColor {
    /// The thread's colour.
    fn color(&self) -> Color;
}

impl ThreadColor for Thread {
    fn color(&self) -> Color {
        Color::from_srgb8(self.rgb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_builtins() -> Vec<Catalogue> {
        BUILTIN_CATALOGUES
            .iter()
            .map(|n| Catalogue::builtin(n).unwrap())
            .collect()
    }

    /// Bounds of `names_agree_with_colours` that a maker's chart needs looser than the
    /// machine charts.
    struct Tolerance {
        /// Upper bound on L* for threads named Black.
        black_max_l: f64,
        /// Floor on C* for threads named exactly Red, Yellow, Green or Blue, applied where it
        /// is below the per-name floor (50, 50, 30, 30); the hue ranges stay.
        basic_min_chroma: f64,
        /// Codes exempt from the grey check.
        grey_exempt: &'static [&'static str],
    }

    const STRICT: Tolerance = Tolerance {
        black_max_l: 15.0,
        basic_min_chroma: f64::INFINITY,
        grey_exempt: &[],
    };

    fn tolerance(chart: &str) -> Tolerance {
        match chart {
            // The transcription gives Madeira's blacks as very dark greys (1800 #2F3032 is
            // L* 20, 1641 L* 24, 1997 L* 22), and the chart uses the bare family names for
            // dull shades (Blue 1776 #1C4E68 has C* 21, Green 1985 #005B4F C* 27).
            "madeira-polyneon" => Tolerance {
                black_max_l: 25.0,
                basic_min_chroma: 20.0,
                ..STRICT
            },
            // Sulky's plain Blue 1196 is a light sky blue (#96C3E1, C* 21).
            "sulky-rayon" => Tolerance {
                basic_min_chroma: 20.0,
                ..STRICT
            },
            // Isacord's Silver Sage 5220 (#A0CCB4, C* 20.6) is a pale grey-green, a sage
            // rather than a grey.
            "isacord" => Tolerance {
                grey_exempt: &["5220"],
                ..STRICT
            },
            _ => STRICT,
        }
    }

    #[test]
    fn names_agree_with_colours() {
        for cat in all_builtins() {
            let tol = tolerance(&cat.name);
            for t in &cat.threads {
                let n = Named::new(&cat, t);
                n.check_words(&tol, &t.code);
                n.check_relative(&cat);
                n.check_basic_hue(&tol);
            }
        }
    }

    /// A thread's lower-case name and its colour in CIE Lab, for the name checks; `what`
    /// names it in failures.
    struct Named {
        name: String,
        lab: palette::Lab<palette::white_point::D65, f64>,
        chroma: f64,
        hue: f64,
        what: String,
    }

    impl Named {
        fn new(cat: &Catalogue, t: &Thread) -> Named {
            let lab = t.color().lab();
            Named {
                name: t.name.to_lowercase(),
                lab,
                chroma: lab.a.hypot(lab.b),
                hue: lab.b.atan2(lab.a).to_degrees().rem_euclid(360.0),
                what: format!("{} {} {} {}", cat.name, t.code, t.name, t.hex()),
            }
        }

        /// Black is dark, White light and neutral, the greys (Gray, Grey, Silver, Pewter,
        /// Black Chrome) nearly neutral, unless `code` is exempt.
        fn check_words(&self, tol: &Tolerance, code: &str) {
            let (name, lab, chroma, what) = (&self.name, self.lab, self.chroma, &self.what);
            // "Black" as a word: makers' charts also have Blackberry (a fruit colour) and
            // Black Chrome (a metallic grey, checked with the greys below).
            let black_chrome = name.contains("black chrome");
            if name
                .split(|c: char| !c.is_alphanumeric())
                .any(|w| w == "black")
                && !black_chrome
            {
                assert!(lab.l < tol.black_max_l, "{what}: L* {}", lab.l);
            }
            if name.contains("white") {
                assert!(
                    lab.l > 90.0 && chroma < 12.0,
                    "{what}: L* {} C* {chroma}",
                    lab.l
                );
            }
            if (black_chrome
                || ["gray", "grey", "silver", "pewter"]
                    .iter()
                    .any(|g| name.contains(g)))
                && !tol.grey_exempt.contains(&code)
            {
                // Warm and cool greys ("Beige Gray", "Warm Gray") carry some chroma.
                assert!(chroma < 20.0, "{what}: C* {chroma}");
            }
        }

        /// "Dark X" is darker, "Light X" lighter and "Pale X" less saturated than "X" in
        /// the same chart.
        fn check_relative(&self, cat: &Catalogue) {
            let (lab, chroma, what) = (self.lab, self.chroma, &self.what);
            let base = |prefix: &str| {
                self.name
                    .strip_prefix(prefix)
                    .and_then(|b| cat.threads.iter().find(|u| u.name.to_lowercase() == b))
                    .map(|u| u.color().lab())
            };
            if let Some(u) = base("dark ") {
                assert!(lab.l < u.l, "{what}: L* {} not below {}", lab.l, u.l);
            }
            if let Some(u) = base("light ") {
                assert!(lab.l > u.l, "{what}: L* {} not above {}", lab.l, u.l);
            }
            if let Some(u) = base("pale ") {
                let cu = u.a.hypot(u.b);
                assert!(chroma < cu, "{what}: C* {chroma} not below {cu}");
            }
        }

        /// Plain Red, Yellow, Green and Blue have their hue and enough chroma.
        fn check_basic_hue(&self, tol: &Tolerance) {
            let (hue, chroma, what) = (self.hue, self.chroma, &self.what);
            let hue_in = |lo: f64, hi: f64| {
                if lo <= hi {
                    (lo..=hi).contains(&hue)
                } else {
                    hue >= lo || hue <= hi
                }
            };
            // Hue range in degrees and chroma floor per name.
            let (lo, hi, min_chroma): (f64, f64, f64) = match self.name.as_str() {
                "red" => (10.0, 50.0, 50.0),
                "yellow" => (80.0, 110.0, 50.0),
                "green" => (110.0, 180.0, 30.0),
                "blue" => (230.0, 320.0, 30.0),
                _ => return,
            };
            assert!(
                hue_in(lo, hi) && chroma > min_chroma.min(tol.basic_min_chroma),
                "{what}: h {hue} C* {chroma}"
            );
        }
    }

    #[test]
    fn no_duplicates() {
        for cat in all_builtins() {
            assert_eq!(cat.threads.len(), cat.indices.len());
            let mut codes: Vec<&str> = cat.threads.iter().map(|t| t.code.as_str()).collect();
            codes.sort_unstable();
            let n = codes.len();
            codes.dedup();
            assert_eq!(codes.len(), n, "{}: repeated code", cat.name);
            // Machine charts index every thread; makers' charts none.
            let mut idx: Vec<u8> = cat.indices.iter().flatten().copied().collect();
            assert!(
                idx.is_empty() || idx.len() == n,
                "{}: some threads lack an index",
                cat.name
            );
            let m = idx.len();
            idx.sort_unstable();
            idx.dedup();
            assert_eq!(idx.len(), m, "{}: repeated index", cat.name);
            for (i, a) in cat.threads.iter().enumerate() {
                for b in &cat.threads[i + 1..] {
                    assert!(
                        !(a.name == b.name && a.rgb == b.rgb),
                        "{}: {} listed twice",
                        cat.name,
                        a.name
                    );
                }
            }
        }
    }

    #[test]
    fn builtin_charts_parse() {
        let pec = Catalogue::brother_pec();
        assert_eq!(pec.threads.len(), 64);
        assert_eq!(pec.indices[0], Some(1));
        assert_eq!(pec.indices[63], Some(64));
        let black = pec.threads.iter().find(|t| t.name == "Black").unwrap();
        assert_eq!(black.rgb, [0, 0, 0]);
        assert_eq!(Catalogue::husqvarna_hus().len(), 29);
        assert_eq!(Catalogue::husqvarna_shv().len(), 28);
        assert!(Catalogue::builtin("nope").is_none());
        let jef = Catalogue::janome_jef();
        assert_eq!(jef.threads.len(), 78);
        assert_eq!(
            jef.nearest_rgb([250, 250, 250]).map(|i| jef.indices[i]),
            Some(Some(2))
        );
        for (name, brand, n, code, rgb) in [
            (
                "madeira-polyneon",
                "Madeira Polyneon",
                337,
                "1800",
                [47, 48, 50],
            ),
            ("isacord", "Isacord", 397, "0020", [0, 0, 0]),
            ("sulky-rayon", "Sulky Rayon", 286, "1005", [0, 0, 0]),
        ] {
            let cat = Catalogue::builtin(name).unwrap();
            assert_eq!(cat.name, name);
            assert_eq!(cat.len(), n, "{name}");
            assert!(cat.indices.iter().all(Option::is_none), "{name}");
            assert!(cat.threads.iter().all(|t| t.brand == brand), "{name}");
            let black = cat.threads.iter().find(|t| t.code == code).unwrap();
            assert_eq!((black.name.as_str(), black.rgb), ("Black", rgb), "{name}");
        }
        // Codes keep their leading zeros; names keep their punctuation.
        let isacord = Catalogue::isacord();
        assert_eq!(isacord.threads[0].code, "0003");
        assert!(
            isacord
                .threads
                .iter()
                .any(|t| t.name == "Strawberries n' Cream")
        );
    }
}
