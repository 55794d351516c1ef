//! Round trips and hostile inputs of the PES writer and reader.

use super::pec::*;
use super::read::*;
use super::*;
use crate::Format;
use embroider_core::pt;

fn thread(rgb: [u8; 3]) -> Thread {
    Thread {
        brand: "custom".into(),
        code: String::new(),
        name: String::new(),
        rgb,
    }
}

#[test]
fn values_short_and_long() {
    let mut out = Vec::new();
    put_value(&mut out, 62, None);
    put_value(&mut out, -63, None);
    put_value(&mut out, 63, None);
    put_value(&mut out, -2047, None);
    put_value(&mut out, 5, Some(JUMP_FLAG));
    put_value(&mut out, -1, Some(TRIM_FLAG));
    assert_eq!(
        out,
        [0x3E, 0x41, 0x80, 0x3F, 0x88, 0x01, 0x90, 0x05, 0xAF, 0xFF]
    );
}

#[test]
fn frame_matches_the_pec_template() {
    let f = frame();
    // Rows 1 and 36 are the straight edges, rows 4..=33 the sides.
    assert_eq!(&f[6..12], &[0xF0, 0xFF, 0xFF, 0xFF, 0xFF, 0x0F]);
    assert_eq!(&f[12..18], &[0x08, 0, 0, 0, 0, 0x10]);
    assert_eq!(&f[18..24], &[0x04, 0, 0, 0, 0, 0x20]);
    assert_eq!(&f[24..30], &[0x02, 0, 0, 0, 0, 0x40]);
    assert_eq!(&f[33 * 6..34 * 6], &[0x02, 0, 0, 0, 0, 0x40]);
    assert_eq!(&f[36 * 6..37 * 6], &[0xF0, 0xFF, 0xFF, 0xFF, 0xFF, 0x0F]);
    assert!(f[..6].iter().chain(&f[37 * 6..]).all(|&b| b == 0));
}

#[test]
fn layout_palette_and_trims() {
    let mut d = Design::new(
        "a long design name",
        vec![thread([0, 0, 0]), thread([250, 250, 0])],
    );
    d.jump_to(pt(-10.0, -10.0));
    d.stitch_to(pt(10.0, -10.0));
    d.stitch_to(pt(10.0, 10.0));
    d.trim();
    d.color_change();
    d.trim();
    d.jump_to(pt(-10.0, 10.0));
    d.stitch_to(pt(-10.0, 0.0));
    d.trim();
    let mut out = Vec::new();
    write_pes(&d, &mut out).unwrap();
    assert_eq!(&out[..8], b"#PES0060");
    let pec = get_u32(&out, 8).unwrap() as usize;
    assert_eq!(&out[pec..pec + 20], b"LA:a long d        \r");
    assert_eq!(out[pec + 48], 1);
    // Brother palette: black is index 20, yellow 13.
    assert_eq!(&out[pec + 49..pec + 52], &[20, 13, b' ']);
    let block = pec + 512;
    let len = get_u32(&out, block + 2).unwrap() as usize & 0xFF_FFFF;
    let addendum = block + len + 3 * ICON_LEN;
    assert_eq!(out.len(), addendum + 128 + 2 * (0x90 + 3) + 2);
    let s = &out[block + 16..block + len];
    let expected: &[u8] = &[
        0x9F, 0x9C, 0x9F, 0x9C, // jump (-100, -100)
        0x80, 0xC8, 0x00, // stitch (200, 0): x long, y short
        0x00, 0x80, 0xC8, // stitch (0, 200)
        0xA0, 0x00, 0xA0, 0x00, // trim before the colour change: zero-length record
        0xFE, 0xB0, 0x02, // colour change
        0xAF, 0x38, 0xA0, 0x00, // trim merged into the jump (-200, 0)
        0x00, 0x8F, 0x9C, // stitch (0, -100)
        0xA0, 0x00, 0xA0, 0x00, // final trim
        0xFF,
    ];
    assert_eq!(s, expected);
    // The addendum: the PEC colour bytes padded to 128, zeros, then blue, green, red.
    assert_eq!(&out[addendum..addendum + 4], &[1, 20, 13, b' ']);
    assert!(
        out[addendum + 128..addendum + 128 + 2 * 0x90]
            .iter()
            .all(|&b| b == 0)
    );
    assert_eq!(
        &out[out.len() - 8..],
        &[0, 0, 0, 0, 250, 250, 0, 0],
        "black, yellow as b g r, then u16 0"
    );
    let r = read_pes(&out[..]).unwrap();
    assert_eq!(r.name, "a long design name");
    assert_eq!(r.threads, d.threads);
    assert_eq!(r.stitches, Format::Pes.quantize(&d).unwrap().stitches);
}

/// Offsets counted the way libpes' decoder counts them (its `init_version6`), not with
/// our reader: 12 + 4, the name, 8, the hoop, 59, the thread list, 6, then `CEmbOne`.
#[test]
fn header_fields_sit_where_other_readers_look() {
    let custom = Thread {
        brand: "Madeira Polyneon".into(),
        code: "1681".into(),
        name: "Crème".into(),
        rgb: [12, 200, 177],
    };
    let mut d = Design::new("tiny", vec![custom.clone(), thread([1, 2, 3])]);
    d.stitch_to(pt(1.0, 1.0));
    d.color_change();
    d.stitch_to(pt(2.0, 1.0));
    let mut out = Vec::new();
    write_pes(&d, &mut out).unwrap();
    let mut at = 12 + 4;
    assert_eq!(&out[at..at + 5], b"\x04tiny");
    at += 5 + 8;
    assert_eq!(
        &out[at..at + 4],
        &[130, 0, 180, 0],
        "hoop width, height in mm"
    );
    at += 4 + 59;
    assert_eq!(&out[at..at + 2], &[2, 0], "two threads");
    at += 2;
    let mut first = vec![4];
    first.extend_from_slice(b"1681");
    first.extend_from_slice(&[12, 200, 177, 0, 0x0A, 0, 0, 0, 6]);
    first.extend_from_slice("Crème".as_bytes());
    first.push(16);
    first.extend_from_slice(b"Madeira Polyneon");
    first.push(0);
    assert_eq!(&out[at..at + first.len()], &first[..]);
    at += first.len();
    let mut second = vec![0, 1, 2, 3, 0, 0x0A, 0, 0, 0, 0, 6];
    second.extend_from_slice(b"custom");
    second.push(0);
    assert_eq!(&out[at..at + second.len()], &second[..]);
    at += second.len();
    assert_eq!(&out[at..at + 6], &[1, 0, 0xFF, 0xFF, 0, 0]);
    at += 6;
    assert_eq!(&out[at..at + 9], b"\x07\x00CEmbOne");
    // CSewSeg 73 bytes on: its segments name threads 0 and 1 of the list, and so does
    // its colour log, followed by the version 6 object order.
    at += 73;
    assert_eq!(&out[at..at + 9], b"\x07\x00CSewSeg");
    at += 9;
    assert_eq!(&out[at..at + 10], &[0, 0, 0, 0, 1, 0, 0, 0, 0, 0]);
    at += 10;
    assert_eq!(&out[at..at + 2], &[0x03, 0x80]);
    at += 2;
    assert_eq!(&out[at..at + 6], &[0, 0, 1, 0, 1, 0]);
    at += 6 + 4;
    let rest: &[u8] = &[
        2, 0, 0, 0, 0, 0, 1, 0, 1, 0, // colour log: (segment 0, thread 0), (1, 1)
        0, 0, 0, 0, // end of the object
        0, 0, 0, 0, 0, 0, 0, 0, // object order
        0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0,
    ];
    assert_eq!(&out[at..at + rest.len()], rest);
    assert_eq!(get_u32(&out, 8).unwrap() as usize, at + rest.len());
    let r = read_pes(&out[..]).unwrap();
    assert_eq!(r.threads, d.threads);
}

/// A version 6 file whose list has `list` threads (and no objects) for the PEC block of
/// `d`.
fn with_thread_list(d: &Design, list: &[Thread]) -> Vec<u8> {
    let m = machine(d, &SPEC).unwrap();
    let chart = Catalogue::brother_pec();
    let palette = palette_indices(d, &chart, m.color_changes + 1);
    let mut out = b"#PES0060".to_vec();
    put_u32(&mut out, 0);
    write_design_header(&mut out, "listed", list);
    out.extend_from_slice(&[0; 6]);
    let pec = out.len() as u32;
    out[8..12].copy_from_slice(&pec.to_le_bytes());
    write_pec(&mut out, "listed", &m, &palette).unwrap();
    out
}

#[test]
fn short_thread_lists_go_to_distinct_palette_indices() {
    // Four blocks: black, yellow, black, red; the list has two threads.
    let rgb = [[0, 0, 0], [250, 250, 0], [0, 0, 0], [237, 23, 31]];
    let mut d = Design::new("", rgb.iter().map(|&c| thread(c)).collect());
    for k in 0..4 {
        if k > 0 {
            d.color_change();
        }
        d.stitch_to(pt(f64::from(k), 0.0));
    }
    let a = Thread {
        name: "a".into(),
        ..thread([1, 1, 1])
    };
    let b = Thread {
        name: "b".into(),
        ..thread([2, 2, 2])
    };
    let r = read_pes(&with_thread_list(&d, &[a.clone(), b.clone()])[..]).unwrap();
    let red = chart_thread(&Catalogue::brother_pec(), 5, 3);
    assert_eq!(r.threads, [a.clone(), b.clone(), a.clone(), red]);
    assert_eq!(r.name, "listed");
    // A full list is taken in block order, extra threads dropped.
    let list = [b.clone(), a.clone(), b.clone(), a.clone(), b.clone()];
    let r = read_pes(&with_thread_list(&d, &list)[..]).unwrap();
    assert_eq!(r.threads, list[..4]);
    // No list: the palette's threads.
    let r = read_pes(&with_thread_list(&d, &[])[..]).unwrap();
    assert_eq!(r.threads[1].name, "Yellow");
}

/// `v6` rewritten as another version: the 36 bytes after the metadata strings become
/// `before` zero bytes and the 24 after the image name `after` (a hoop name in versions
/// 9 and 10 is an empty string, a zero byte).
fn as_version(v6: &[u8], signature: &[u8; 8], before: usize, after: usize) -> Vec<u8> {
    let pec = get_u32(v6, 8).unwrap() as usize;
    let mut at = 16;
    for _ in 0..5 {
        at += 1 + usize::from(v6[at]);
    }
    let mut out = signature.to_vec();
    out.extend_from_slice(&[0; 4]);
    out.extend_from_slice(&v6[12..at]);
    out.resize(out.len() + before, 0);
    out.push(0); // image name
    out.resize(out.len() + after, 0);
    out.extend_from_slice(&v6[at + 36 + 1 + 24..]);
    let moved = pec + out.len() - v6.len();
    out[8..12].copy_from_slice(&(moved as u32).to_le_bytes());
    out
}

#[test]
fn versions_5_to_10_read_their_thread_lists() {
    let mut d = Design::new(
        "versions",
        vec![
            thread([10, 20, 30]),
            Thread {
                code: "7".into(),
                ..thread([40, 50, 60])
            },
        ],
    );
    d.stitch_to(pt(3.0, 4.0));
    d.color_change();
    d.stitch_to(pt(5.0, 4.0));
    let mut v6 = Vec::new();
    write_pes(&d, &mut v6).unwrap();
    assert_eq!(as_version(&v6, b"#PES0060", 36, 24).len(), v6.len());
    for (sig, before, after) in [
        (b"#PES0060", 36, 24),
        (b"#PES0050", 24, 24),
        (b"#PES0055", 24, 24),
        (b"#PES0056", 24, 24),
        (b"#PES0070", 36, 24),
        (b"#PES0080", 38, 26),
        (b"#PES0090", 45, 34),
        (b"#PES0100", 53, 34),
    ] {
        let f = as_version(&v6, sig, before, after);
        let r = read_pes(&f[..]).unwrap();
        assert_eq!(r.threads, d.threads, "{}", String::from_utf8_lossy(sig));
        assert_eq!(r.name, "versions");
    }
    // Version 4 has no thread list: the palette's threads.
    let mut v4 = v6.clone();
    v4[..8].copy_from_slice(b"#PES0040");
    let r = read_pes(&v4[..]).unwrap();
    assert_eq!(r.threads[0].brand, "Brother");
    assert_eq!(r.stitches, Format::Pes.quantize(&d).unwrap().stitches);
}

#[test]
fn thumbnails_show_the_stitches() {
    let mut d = Design::new("", vec![thread([0, 0, 0]), thread([255, 0, 0])]);
    d.jump_to(pt(0.0, 0.0));
    d.stitch_to(pt(0.0, 0.0));
    d.stitch_to(pt(40.0, 0.0));
    d.color_change();
    d.jump_to(pt(40.0, 30.0));
    d.stitch_to(pt(40.0, 30.0));
    d.stitch_to(pt(0.0, 30.0));
    let m = machine(&d, &SPEC).unwrap();
    let mut thumbs = Thumbnails::new(m.bounds, 2);
    encode_stitches(&mut Vec::new(), &m, &mut thumbs);
    let icons = thumbs.icons;
    let lit = |icon: &[u8; ICON_LEN], x: usize, y: usize| icon[y * 6 + x / 8] >> (x % 8) & 1;
    // The first block is the top edge, the second the bottom edge; the jump between
    // them is not drawn.
    for (x, y) in [(4, 4), (20, 4), (43, 4), (43, 33), (20, 33), (4, 33)] {
        assert_eq!(lit(&icons[0], x, y), 1, "{x} {y}");
    }
    assert_eq!((lit(&icons[1], 20, 4), lit(&icons[1], 20, 33)), (1, 0));
    assert_eq!((lit(&icons[2], 20, 4), lit(&icons[2], 20, 33)), (0, 1));
    assert_eq!(lit(&icons[0], 43, 20), 0);
    assert_eq!(lit(&icons[0], 20, 20), 0);
}

#[test]
fn reader_rejects_what_it_cannot_read() {
    assert!(matches!(
        read_pes(&b"#PES"[..]),
        Err(Error::Truncated { .. })
    ));
    let e = read_pes(&b"#XYZ0001abcd"[..]).unwrap_err();
    assert!(e.to_string().contains("neither #PES nor #PEC"), "{e}");
    let mut f = b"#PES0001".to_vec();
    f.extend_from_slice(&12u32.to_le_bytes());
    assert!(matches!(read_pes(&f[..]), Err(Error::Truncated { .. })));
    f.resize(12 + 600, 0);
    assert!(matches!(read_pes(&f[..]), Err(Error::BadHeader { .. })));
}

#[test]
fn hostile_thread_lists_are_errors() {
    let mut d = Design::new("h", vec![thread([1, 2, 3])]);
    d.stitch_to(pt(1.0, 1.0));
    let mut good = Vec::new();
    write_pes(&d, &mut good).unwrap();
    let count_at = 12 + 4 + 2 + 8 + 4 + 59;
    assert_eq!(&good[count_at..count_at + 2], &[1, 0]);
    // A count far beyond the bytes before the PEC block: rejected before allocating.
    let mut f = good.clone();
    f[count_at..count_at + 2].copy_from_slice(&u16::MAX.to_le_bytes());
    let e = read_pes(&f[..]).unwrap_err();
    assert!(matches!(e, Error::BadHeader { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        format!(
            "PES: PES thread list at byte {} runs past the PEC block at byte {}",
            count_at + 2,
            get_u32(&f, 8).unwrap()
        )
    );
    // The same count in a file cut inside the list: truncated.
    let e = read_pes(&f[..count_at + 20]).unwrap_err();
    let want = (count_at + 2 + MIN_THREAD_LEN * 65535) as u64;
    assert!(
        matches!(e, Error::Truncated { needed, .. } if needed == want),
        "{e}"
    );
    // A string longer than what is left of the section.
    let mut f = good.clone();
    f[count_at + 2] = 255;
    assert!(matches!(read_pes(&f[..]), Err(Error::BadHeader { .. })));
    // A PEC offset inside the header.
    let mut f = good.clone();
    f[8..12].copy_from_slice(&40u32.to_le_bytes());
    let e = read_pes(&f[..]).unwrap_err();
    assert!(
        e.to_string().contains("runs past the PEC block at byte 40"),
        "{e}"
    );
    // Programmable fills before the list: the PEC palette's threads.
    let mut f = good.clone();
    f[count_at - 6] = 1;
    let r = read_pes(&f[..]).unwrap();
    assert_eq!(r.threads[0].brand, "Brother");
    assert_eq!(r.name, "h");
}
