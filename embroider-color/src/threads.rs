//! Threads and thread catalogues.

/// One embroidery thread: a brand's product with its colour.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Thread {
    /// Manufacturer or chart name ("Brother", "Janome", or "custom").
    pub brand: String,
    /// The manufacturer's code or catalogue number.
    pub code: String,
    /// Human-readable colour name.
    pub name: String,
    /// The colour as 8-bit sRGB.
    pub rgb: [u8; 3],
}

/// A named set of threads. For machine charts (Brother PEC, Janome JEF), `indices[i]` is the
/// palette index the file formats store for `threads[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Catalogue {
    /// The catalogue's name ("brother", "janome", ...).
    pub name: String,
    /// The threads, in chart order.
    pub threads: Vec<Thread>,
    /// Machine palette index of each thread, where the chart has one.
    pub indices: Vec<Option<u8>>,
}

impl Catalogue {
    /// The Brother PEC 64-colour chart; indices 1 to 64 as PES/PEC files store them.
    pub fn brother_pec() -> Catalogue {
        parse_builtin("brother", "Brother", include_str!("data/brother_pec.csv"))
    }

    /// The Janome JEF chart; indices as JEF files store them.
    pub fn janome_jef() -> Catalogue {
        parse_builtin("janome", "Janome", include_str!("data/janome_jef.csv"))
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

/// Parses the built-in `index,code,name,#RRGGBB` tables (checked by the unit tests).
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
        indices.push(Some(
            f[0].parse().expect("built-in table holds valid indices"),
        ));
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

    #[test]
    fn builtin_charts_parse() {
        let pec = Catalogue::brother_pec();
        assert_eq!(pec.threads.len(), 64);
        assert_eq!(pec.indices[0], Some(1));
        assert_eq!(pec.indices[63], Some(64));
        let black = pec.threads.iter().find(|t| t.name == "Black").unwrap();
        assert_eq!(black.rgb, [0, 0, 0]);
        let jef = Catalogue::janome_jef();
        assert_eq!(jef.threads.len(), 78);
        assert_eq!(
            jef.nearest_rgb([250, 250, 250]).map(|i| jef.indices[i]),
            Some(Some(2))
        );
    }
}
