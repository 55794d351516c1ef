//! Threads and thread catalogues: the charts shipped with the crate. Machine charts (Brother
//! PEC, Janome JEF, Husqvarna Viking HUS and SHV) come from pyembroidery's tables (MIT
//! licence); makers' thread lines (Madeira Polyneon, Isacord, Sulky Rayon) from Ink/Stitch's
//! transcriptions of the makers' published charts. The header of each `src/data/*.csv` names
//! its source, commit and the entries left out.

use crate::color::Color;

/// One embroidery thread: a brand's product with its colour.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Thread {
    /// Manufacturer or thread line ("Brother", "Janome", "Madeira Polyneon", "Isacord", or
    /// "custom").
    pub brand: String,
    /// The manufacturer's code or catalogue number.
    pub code: String,
    /// Human-readable colour name.
    pub name: String,
    /// The colour as 8-bit sRGB.
    pub rgb: [u8; 3],
}

/// A named set of threads. For machine charts (Brother PEC, Janome JEF), `indices[i]` is the
/// palette index the file formats store for `threads[i]`; makers' thread lines and user
/// palettes have no machine index (`None`).
#[derive(Debug, Clone, PartialEq)]
pub struct Catalogue {
    /// The catalogue's name ("brother", "janome", ...).
    pub name: String,
    /// The threads, in chart order.
    pub threads: Vec<Thread>,
    /// Machine palette index of each thread, where the chart has one.
    pub indices: Vec<Option<u8>>,
}

impl Thread {
    /// The thread's colour.
    pub fn color(&self) -> Color {
        Color::from_srgb8(self.rgb)
    }

    /// `#RRGGBB`.
    pub fn hex(&self) -> String {
        let [r, g, b] = self.rgb;
        format!("#{r:02X}{g:02X}{b:02X}")
    }
}

/// Names accepted by [`Catalogue::builtin`], in a stable order.
pub const BUILTIN_CATALOGUES: [&str; 7] = [
    "brother",
    "janome",
    "husqvarna-hus",
    "husqvarna-shv",
    "madeira-polyneon",
    "isacord",
    "sulky-rayon",
];

impl Catalogue {
    /// A catalogue without machine indices (a user palette).
    pub fn new(name: impl Into<String>, threads: Vec<Thread>) -> Catalogue {
        let indices = vec![None; threads.len()];
        Catalogue {
            name: name.into(),
            threads,
            indices,
        }
    }

    /// A built-in chart by name (see [`BUILTIN_CATALOGUES`]), or `None`.
    pub fn builtin(name: &str) -> Option<Catalogue> {
        match name {
            "brother" => Some(Catalogue::brother_pec()),
            "janome" => Some(Catalogue::janome_jef()),
            "husqvarna-hus" => Some(Catalogue::husqvarna_hus()),
            "husqvarna-shv" => Some(Catalogue::husqvarna_shv()),
            "madeira-polyneon" => Some(Catalogue::madeira_polyneon()),
            "isacord" => Some(Catalogue::isacord()),
            "sulky-rayon" => Some(Catalogue::sulky_rayon()),
            _ => None,
        }
    }

    /// Number of threads.
    pub fn len(&self) -> usize {
        self.threads.len()
    }

    /// Whether the catalogue holds no thread.
    pub fn is_empty(&self) -> bool {
        self.threads.is_empty()
    }

    /// The Husqvarna Viking HUS chart (29 colours); indices 0 to 28 as HUS files store them.
    pub fn husqvarna_hus() -> Catalogue {
        parse_builtin(
            "husqvarna-hus",
            "Husqvarna Viking",
            include_str!("data/husqvarna_hus.csv"),
        )
    }

    /// The Husqvarna Viking SHV chart (28 colours; the chart's unassigned slots left out);
    /// indices as SHV files store them.
    pub fn husqvarna_shv() -> Catalogue {
        parse_builtin(
            "husqvarna-shv",
            "Husqvarna Viking",
            include_str!("data/husqvarna_shv.csv"),
        )
    }

    /// The Brother PEC 64-colour chart; indices 1 to 64 as PES/PEC files store them.
    pub fn brother_pec() -> Catalogue {
        parse_builtin("brother", "Brother", include_str!("data/brother_pec.csv"))
    }

    /// The Janome JEF chart; indices as JEF files store them.
    pub fn janome_jef() -> Catalogue {
        parse_builtin("janome", "Janome", include_str!("data/janome_jef.csv"))
    }

    /// Madeira Polyneon (polyester), 337 colours without machine indices: Ink/Stitch's
    /// transcription of Madeira's chart (`palettes/Madeira Polyneon.gpl`), less 12 entries
    /// whose names contradict their colours (listed in `src/data/madeira_polyneon.csv`).
    pub fn madeira_polyneon() -> Catalogue {
        parse_builtin(
            "madeira-polyneon",
            "Madeira Polyneon",
            include_str!("data/madeira_polyneon.csv"),
        )
    }

    /// Isacord (polyester), 397 colours without machine indices: Ink/Stitch's transcription
    /// of Isacord's chart (`palettes/InkStitch Isacord Polyester.gpl`), less one entry whose
    /// name contradicts its colour (listed in `src/data/isacord.csv`).
    pub fn isacord() -> Catalogue {
        parse_builtin("isacord", "Isacord", include_str!("data/isacord.csv"))
    }

    /// Sulky Rayon, 286 colours without machine indices: Ink/Stitch's transcription of
    /// Sulky's chart (`palettes/InkStitch Sulky Rayon.gpl`), less 3 entries whose names
    /// contradict their colours (listed in `src/data/sulky_rayon.csv`).
    pub fn sulky_rayon() -> Catalogue {
        parse_builtin(
            "sulky-rayon",
            "Sulky Rayon",
            include_str!("data/sulky_rayon.csv"),
        )
    }

    /// The index of the thread nearest in colour to `rgb` (squared sRGB distance, the rule
    /// machine formats use when they map a colour to their chart), or `None` when empty.
    pub fn nearest_rgb(&self, rgb: [u8; 3]) -> Option<usize> {
        let d = |t: &Thread| {
            (0..3)
                .map(|k| {
                    let e = i32::from(t.rgb[k]) - i32::from(rgb[k]);
                    e * e
                })
                .sum::<i32>()
        };
        (0..self.threads.len()).min_by_key(|&i| (d(&self.threads[i]), i))
    }
}

/// Parses the built-in `index,code,name,#RRGGBB` tables (checked by the unit tests); an empty
/// index (makers' charts) gives `None`.
fn parse_builtin(name: &str, brand: &str, text: &str) -> Catalogue {
    let mut threads = Vec::new();
    let mut indices = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let f: Vec<&str> = line.split(',').collect();
        let hex = f[3].trim_start_matches('#');
        let v = u32::from_str_radix(hex, 16).expect("built-in table holds valid colours");
        threads.push(Thread {
            brand: brand.to_string(),
            code: f[1].to_string(),
            name: f[2].to_string(),
            rgb: [(v >> 16) as u8, (v >> 8) as u8, v as u8],
        });
        indices.push(
            (!f[0].is_empty()).then(|| f[0].parse().expect("built-in table holds valid indices")),
        );
    }
    Catalogue {
        name: name.to_string(),
        threads,
        indices,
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
                let lab = t.color().lab();
                let chroma = lab.a.hypot(lab.b);
                let hue = lab.b.atan2(lab.a).to_degrees().rem_euclid(360.0);
                let name = t.name.to_lowercase();
                let what = format!("{} {} {} {}", cat.name, t.code, t.name, t.hex());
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
                    && !tol.grey_exempt.contains(&t.code.as_str())
                {
                    // Warm and cool greys ("Beige Gray", "Warm Gray") carry some chroma.
                    assert!(chroma < 20.0, "{what}: C* {chroma}");
                }
                // "Dark X" is darker, "Light X" lighter and "Pale X" less saturated than "X"
                // in the same chart.
                let base = |prefix: &str| {
                    name.strip_prefix(prefix)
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
                let hue_in = |lo: f64, hi: f64| {
                    if lo <= hi {
                        (lo..=hi).contains(&hue)
                    } else {
                        hue >= lo || hue <= hi
                    }
                };
                let floor = |c: f64| c.min(tol.basic_min_chroma);
                match name.as_str() {
                    "red" => assert!(
                        hue_in(10.0, 50.0) && chroma > floor(50.0),
                        "{what}: h {hue} C* {chroma}"
                    ),
                    "yellow" => assert!(
                        hue_in(80.0, 110.0) && chroma > floor(50.0),
                        "{what}: h {hue} C* {chroma}"
                    ),
                    "green" => assert!(
                        hue_in(110.0, 180.0) && chroma > floor(30.0),
                        "{what}: h {hue} C* {chroma}"
                    ),
                    "blue" => assert!(
                        hue_in(230.0, 320.0) && chroma > floor(30.0),
                        "{what}: h {hue} C* {chroma}"
                    ),
                    _ => {}
                }
            }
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
