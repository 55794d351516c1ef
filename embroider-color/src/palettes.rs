//! User palettes: GIMP `.gpl` files (the form Inkscape and Ink/Stitch users exchange thread
//! charts in) and a simple CSV.
//!
//! GIMP palette: a first line `GIMP Palette`; optional `Name:` and `Columns:` lines; `#`
//! comments and blank lines anywhere; then one colour per line, `R G B name`, with `R G B`
//! integers 0 to 255 separated by whitespace. Following Ink/Stitch's palettes, when the
//! name has more than one word and its last word contains a digit, that word is the
//! thread's catalogue code ("Sugar Pink 1624"); otherwise the code is the entry's 1-based
//! number. The brand is the `Name:` value (without an "Ink/Stitch: " prefix), else the file
//! name.
//!
//! CSV: one thread per line, `code,name,color[,brand]`, where `color` is `#RRGGBB` (the `#`
//! is optional). A first line starting with `code,` is a header and skipped; `#` comments
//! and blank lines are ignored; a field may be double-quoted to hold commas (`""` inside
//! quotes is a quote). A missing brand is the file name.

use crate::error::Error;
use crate::threads::{Catalogue, Thread};
use std::io::Read;
use std::path::Path;

/// Reads a GIMP palette; `file` names the source in errors (and is the fallback name).
pub fn read_gpl(reader: impl Read, file: &str) -> Result<Catalogue, Error> {
    let lines = read_lines(reader, file)?;
    let syntax = |line: usize, reason: String| Error::PaletteSyntax {
        file: file.to_string(),
        line,
        reason,
    };
    let mut iter = lines.iter().enumerate().map(|(i, l)| (i + 1, l.as_str()));
    match iter.next() {
        Some((_, l)) if l.trim().eq_ignore_ascii_case("gimp palette") => {}
        _ => return Err(syntax(1, "missing the \"GIMP Palette\" header".to_string())),
    }
    let mut name: Option<String> = None;
    let mut threads = Vec::new();
    for (ln, line) in iter {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if let Some(v) = strip_prefix_ci(t, "name:") {
            let v = v.trim();
            let v = strip_prefix_ci(v, "ink/stitch:").map_or(v, str::trim);
            name = Some(v.to_string());
            continue;
        }
        if strip_prefix_ci(t, "columns:").is_some() {
            continue;
        }
        let mut rest = t;
        let mut rgb = [0u8; 3];
        for (k, ch) in ["red", "green", "blue"].iter().enumerate() {
            let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
            let word = &rest[..end];
            rgb[k] = word.parse::<u8>().map_err(|_| {
                syntax(
                    ln,
                    format!("{ch} value {word:?} is not an integer from 0 to 255"),
                )
            })?;
            rest = rest[end..].trim_start();
            if rest.is_empty() && k < 2 {
                return Err(syntax(ln, "expected \"R G B name\"".to_string()));
            }
        }
        let words: Vec<&str> = rest.split_whitespace().collect();
        let number = threads.len() + 1;
        let (tname, code) = match words.split_last() {
            Some((last, head)) if !head.is_empty() && last.chars().any(|c| c.is_ascii_digit()) => {
                (head.join(" "), (*last).to_string())
            }
            _ if words.is_empty() => (hex(rgb), number.to_string()),
            _ => (words.join(" "), number.to_string()),
        };
        threads.push(Thread {
            brand: String::new(),
            code,
            name: tname,
            rgb,
        });
    }
    finish(threads, name.unwrap_or_else(|| stem(file)), file)
}

/// Reads a CSV palette (`code,name,color[,brand]`); `file` names the source in errors.
pub fn read_csv(reader: impl Read, file: &str) -> Result<Catalogue, Error> {
    let lines = read_lines(reader, file)?;
    let name = stem(file);
    let mut threads = Vec::new();
    let mut first = true;
    for (i, line) in lines.iter().enumerate() {
        let ln = i + 1;
        let syntax = |reason: String| Error::PaletteSyntax {
            file: file.to_string(),
            line: ln,
            reason,
        };
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let header = first && t.to_ascii_lowercase().starts_with("code,");
        first = false;
        if header {
            continue;
        }
        let f = split_csv(t).map_err(|r| syntax(r.to_string()))?;
        if !(3..=4).contains(&f.len()) {
            return Err(syntax(format!(
                "expected 3 or 4 fields (code,name,color[,brand]), found {}",
                f.len()
            )));
        }
        let rgb =
            parse_hex(&f[2]).ok_or_else(|| syntax(format!("color {:?} is not #RRGGBB", f[2])))?;
        threads.push(Thread {
            brand: f.get(3).cloned().unwrap_or_default(),
            code: f[0].clone(),
            name: f[1].clone(),
            rgb,
        });
    }
    finish(threads, name, file)
}

/// [`read_gpl`] on a file.
pub fn read_gpl_path(path: impl AsRef<Path>) -> Result<Catalogue, Error> {
    let path = path.as_ref();
    read_gpl(open(path)?, &path.display().to_string())
}

/// [`read_csv`] on a file.
pub fn read_csv_path(path: impl AsRef<Path>) -> Result<Catalogue, Error> {
    let path = path.as_ref();
    read_csv(open(path)?, &path.display().to_string())
}

/// Reads a palette file, GIMP when it starts with the `GIMP Palette` header, CSV otherwise.
pub fn read_palette_path(path: impl AsRef<Path>) -> Result<Catalogue, Error> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let mut bytes = Vec::new();
    open(path)?
        .read_to_end(&mut bytes)
        .map_err(|source| Error::PaletteIo {
            file: file.clone(),
            source,
        })?;
    let head = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    let is_gpl = head.len() >= 12 && head[..12].eq_ignore_ascii_case(b"gimp palette");
    if is_gpl {
        read_gpl(bytes.as_slice(), &file)
    } else {
        read_csv(bytes.as_slice(), &file)
    }
}

fn open(path: &Path) -> Result<std::fs::File, Error> {
    std::fs::File::open(path).map_err(|source| Error::PaletteIo {
        file: path.display().to_string(),
        source,
    })
}

fn read_lines(mut reader: impl Read, file: &str) -> Result<Vec<String>, Error> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|source| Error::PaletteIo {
            file: file.to_string(),
            source,
        })?;
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    body.split(|&b| b == b'\n')
        .enumerate()
        .map(|(i, l)| {
            let l = l.strip_suffix(b"\r").unwrap_or(l);
            std::str::from_utf8(l)
                .map(str::to_string)
                .map_err(|_| Error::PaletteSyntax {
                    file: file.to_string(),
                    line: i + 1,
                    reason: "line is not valid UTF-8".to_string(),
                })
        })
        .collect()
}

fn finish(mut threads: Vec<Thread>, name: String, file: &str) -> Result<Catalogue, Error> {
    if threads.is_empty() {
        return Err(Error::EmptyCatalogue {
            name: file.to_string(),
        });
    }
    for t in &mut threads {
        if t.brand.is_empty() {
            t.brand = name.clone();
        }
    }
    Ok(Catalogue::new(name, threads))
}

fn strip_prefix_ci<'a>(s: &'a str, prefix: &str) -> Option<&'a str> {
    let head = s.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &s[prefix.len()..])
}

fn stem(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned())
}

fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02X}{:02X}{:02X}", rgb[0], rgb[1], rgb[2])
}

fn parse_hex(s: &str) -> Option<[u8; 3]> {
    let h = s.trim().strip_prefix('#').unwrap_or(s.trim());
    if h.len() != 6 || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let v = u32::from_str_radix(h, 16).ok()?;
    Some([(v >> 16) as u8, (v >> 8) as u8, v as u8])
}

/// Splits one CSV line; fields are trimmed unless quoted.
fn split_csv(line: &str) -> Result<Vec<String>, &'static str> {
    let mut out = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        while chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
            chars.next();
        }
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err("unterminated quoted field"),
                }
            }
            while chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
                chars.next();
            }
            match chars.next() {
                None => {
                    out.push(field);
                    return Ok(out);
                }
                Some(',') => out.push(field),
                Some(_) => return Err("text after a closing quote"),
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        out.push(field.trim().to_string());
                        return Ok(out);
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
            out.push(field.trim().to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpl_in_inkstitch_form() {
        let text = "GIMP Palette\nName: Ink/Stitch: Metro\nColumns: 4\n# RGB Value  Color Name Number\n\
                    240\t186\t212\tSugar Pink   1624\n237 171 194   Carnatio 1636\n  0   0   0\tBlack\n";
        let cat = read_gpl(text.as_bytes(), "metro.gpl").unwrap();
        assert_eq!(cat.name, "Metro");
        assert_eq!(cat.len(), 3);
        assert_eq!(cat.threads[0].name, "Sugar Pink");
        assert_eq!(cat.threads[0].code, "1624");
        assert_eq!(cat.threads[0].rgb, [240, 186, 212]);
        assert_eq!(cat.threads[0].brand, "Metro");
        assert_eq!(cat.threads[2].name, "Black");
        assert_eq!(cat.threads[2].code, "3");
        assert_eq!(cat.indices, vec![None; 3]);
    }

    #[test]
    fn gpl_errors_name_file_and_line() {
        let e = read_gpl("GIMP Palette\n1 2 3 ok\n1 2 300 bad\n".as_bytes(), "p.gpl").unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.gpl:3: blue value \"300\" is not an integer from 0 to 255"
        );
        let e = read_gpl("Palette\n".as_bytes(), "q.gpl").unwrap_err();
        assert!(e.to_string().starts_with("q.gpl:1: missing"), "{e}");
        let e = read_gpl("GIMP Palette\n# nothing\n".as_bytes(), "r.gpl").unwrap_err();
        assert!(matches!(e, Error::EmptyCatalogue { .. }));
        let e = read_gpl("GIMP Palette\r\n10 20\r\n".as_bytes(), "s.gpl").unwrap_err();
        assert_eq!(e.to_string(), "s.gpl:2: expected \"R G B name\"");
    }

    #[test]
    fn csv_with_header_quotes_and_brand() {
        let text = "code,name,color,brand\n# comment\n1001,White,#FFFFFF,Madeira\n\"18\",\"Red, dark\",8B0000\n";
        let cat = read_csv(text.as_bytes(), "dir/my threads.csv").unwrap();
        assert_eq!(cat.name, "my threads");
        assert_eq!(cat.threads[0].brand, "Madeira");
        assert_eq!(cat.threads[1].name, "Red, dark");
        assert_eq!(cat.threads[1].rgb, [0x8B, 0, 0]);
        assert_eq!(cat.threads[1].brand, "my threads");
        let e = read_csv("1,Red,#GG0000\n".as_bytes(), "x.csv").unwrap_err();
        assert_eq!(e.to_string(), "x.csv:1: color \"#GG0000\" is not #RRGGBB");
        let e = read_csv("1,Red\n".as_bytes(), "x.csv").unwrap_err();
        assert!(
            e.to_string().starts_with("x.csv:1: expected 3 or 4 fields"),
            "{e}"
        );
        let e = read_csv("1,\"Red,#FF0000\n".as_bytes(), "x.csv").unwrap_err();
        assert_eq!(e.to_string(), "x.csv:1: unterminated quoted field");
    }

    #[test]
    fn paths_sniff_the_format() {
        let dir = std::env::temp_dir().join(format!("embroider-color-pal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = dir.join("a.txt");
        std::fs::write(&g, "GIMP Palette\n1 2 3 A\n").unwrap();
        let c = dir.join("b.txt");
        std::fs::write(&c, "7,B,#010203\n").unwrap();
        assert_eq!(read_palette_path(&g).unwrap().threads[0].rgb, [1, 2, 3]);
        assert_eq!(read_palette_path(&c).unwrap().threads[0].code, "7");
        assert_eq!(read_gpl_path(&g).unwrap().len(), 1);
        assert_eq!(read_csv_path(&c).unwrap().len(), 1);
        let missing = dir.join("none.gpl");
        let e = read_gpl_path(&missing).unwrap_err().to_string();
        assert!(e.contains("none.gpl"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
