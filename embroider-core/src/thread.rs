//! Threads and thread catalogues: the charts shipped with the crate, the vocabulary that
//! `embroider-color` (choosing threads) and `embroider-stitch` (the machine formats' charts)
//! share. Colour science on them (CIE Lab, CIEDE2000) is `embroider-color`'s. Machine charts (Brother
//! PEC, Janome JEF, Husqvarna Viking HUS and SHV) come from pyembroidery's tables (MIT
//! licence); makers' thread lines (Madeira Polyneon, Isacord, Sulky Rayon) from Ink/Stitch's
//! transcriptions of the makers' published charts. The header of each `src/data/*.csv` names
//! its source, commit and the entries left out.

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
