//! Regions with holes end to end: the ring design (`ring_document`, an annulus with a white
//! hole) through [`convert`], straight strokes and strokes round the ring. No needle
//! position and no thread segment of the whole design (every layer, connectors and travel)
//! lies in the hole beyond half a thread width; the threads ignore the hole's pixels; the
//! report counts the hole; two runs give the same bytes.

use embroider_cli::{PipelineOutput, PipelineParams, RingMiddle, convert, ring_document_with};
use embroider_core::{Point, Region};
use embroider_fields::{DesignOptions, LabelmeDocument};
use embroider_stitch::{Command, Format};

const SIZE_MM: f64 = 60.0;

fn params() -> PipelineParams {
    PipelineParams::default().with_size_mm(SIZE_MM)
}

fn run(doc: &LabelmeDocument) -> PipelineOutput {
    convert(doc, &params(), &mut |_| {}).expect("the ring converts")
}

fn dst(out: &PipelineOutput) -> Vec<u8> {
    let mut bytes = Vec::new();
    Format::Dst.write(&out.design, &mut bytes).unwrap();
    bytes
}

/// The hole of the ring, in the design's (centred) coordinates, as a region of its own.
fn hole_of(doc: &LabelmeDocument, out: &PipelineOutput) -> Region {
    let design = doc
        .to_design(&DesignOptions::DEFAULT.with_size_mm(SIZE_MM))
        .unwrap();
    let ring = &design.regions[0].region;
    assert_eq!(ring.hole_count(), 1);
    let hole: Vec<Point> = ring
        .holes()
        .next()
        .unwrap()
        .iter()
        .map(|&p| p + out.shift)
        .collect();
    Region::new(hole).unwrap()
}

/// How far the thread goes into the hole: the deepest needle position, and the deepest
/// point of any thread segment, sampled every 0.05 mm, in mm (0 when nothing enters). A
/// thread segment joins consecutive moves (stitches, and jumps that drag the thread) while
/// the thread is attached: a trim or a colour change cuts it, so the travel after one lays
/// no thread.
fn deepest_into(hole: &Region, out: &PipelineOutput) -> (f64, f64) {
    let depth = |p: Point| (-hole.signed_distance(p)).max(0.0);
    let (mut points, mut segments) = (0.0f64, 0.0f64);
    let mut last: Option<Point> = None;
    let mut attached = false;
    for s in &out.design.stitches {
        let p = s.pos();
        match s.command {
            Command::Stitch | Command::Jump => {
                if let (true, Some(a)) = (attached, last) {
                    let n = ((p - a).norm() / 0.05).ceil().max(1.0) as usize;
                    for k in 0..=n {
                        segments = segments.max(depth(a + (p - a) * (k as f64 / n as f64)));
                    }
                }
                if s.command == Command::Stitch {
                    points = points.max(depth(p));
                    attached = true;
                }
                last = Some(p);
            }
            Command::Trim | Command::ColorChange => attached = false,
            _ => {}
        }
    }
    (points, segments)
}

fn check_ring(round: bool) {
    let doc = ring_document_with(round, RingMiddle::WhiteHole).unwrap();
    let out = run(&doc);
    let hole = hole_of(&doc, &out);
    let tolerance = params().thread_mm / 2.0;
    let (points, segments) = deepest_into(&hole, &out);
    assert!(
        points <= tolerance,
        "round {round}: a stitch {points:.3} mm into the hole"
    );
    assert!(
        segments <= tolerance,
        "round {round}: a thread segment {segments:.3} mm into the hole"
    );
    assert!(
        out.report.counts.stitches > 200,
        "{}",
        out.report.counts.stitches
    );
    assert_eq!(out.report.regions[0].holes, 1);

    // The hole's pixels, white or black, are not the region's: the same threads, the same
    // tone, the same stitches.
    let black = run(&ring_document_with(round, RingMiddle::BlackHole).unwrap());
    let threads = |o: &PipelineOutput| {
        let r = &o.report.regions[0];
        let code = |i: usize| o.report.threads[i].code.clone();
        (code(r.background_thread), r.foreground_thread.map(code))
    };
    assert_eq!(threads(&out), threads(&black), "round {round}");
    let (a, b) = (&out.report.regions[0], &black.report.regions[0]);
    assert_eq!(a.foreground_share, b.foreground_share);
    assert_eq!(a.predicted_delta_e, b.predicted_delta_e);
    assert!(
        dst(&out) == dst(&black),
        "round {round}: black hole sews differently"
    );

    // Deterministic.
    assert!(
        dst(&out) == dst(&run(&doc)),
        "round {round}: two runs differ"
    );
}

#[test]
fn straight_strokes_keep_out_of_the_hole() {
    check_ring(false);
}

#[test]
fn round_strokes_keep_out_of_the_hole() {
    check_ring(true);
}

#[test]
fn the_disc_covers_the_middle() {
    // The same ring without its hole sews the middle: the test above can fail.
    let doc = ring_document_with(false, RingMiddle::Disc).unwrap();
    let out = run(&doc);
    assert_eq!(out.report.regions[0].holes, 0);
    // The ring's outline is the disc's, so its transform too.
    let ring = ring_document_with(false, RingMiddle::WhiteHole).unwrap();
    let hole = hole_of(&ring, &out);
    let (points, _) = deepest_into(&hole, &out);
    assert!(points > 5.0, "{points}");
}
