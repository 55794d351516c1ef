//! Singular fields end to end (issue 16): a disc whose strokes whirl round its centre and
//! one whose strokes radiate from it (a flower centre), through [`convert`]: the singular
//! point is found and reported, the foreground follows the true field, no stitch is too
//! short and nothing piles up at the centre.

use embroider_cli::{
    DiscFlow as Flow, PipelineOutput, PipelineParams, convert, flow_disc_document,
};
use embroider_core::{Point, pt};
use embroider_stitch::Command;

const RADIUS_PX: f64 = 90.0;
const SIZE_MM: f64 = 50.0;

fn run(flow: Flow) -> PipelineOutput {
    let params = PipelineParams::default().with_size_mm(SIZE_MM);
    convert(&flow_disc_document(flow).unwrap(), &params, &mut |_| {}).unwrap()
}

/// The stitch segments of each colour block, in design coordinates.
fn blocks(out: &PipelineOutput) -> Vec<Vec<[Point; 2]>> {
    out.design
        .color_blocks()
        .map(|b| {
            b.stitches
                .windows(2)
                .filter(|w| w[0].command == Command::Stitch && w[1].command == Command::Stitch)
                .map(|w| [w[0].pos(), w[1].pos()])
                .collect()
        })
        .collect()
}

/// The singular point in the design's coordinates, as reported.
fn singular_point(out: &PipelineOutput) -> (Point, &'static str) {
    let points = &out.report.regions[0].singular_points;
    assert_eq!(points.len(), 1, "{points:?}");
    let p = points[0].position_mm;
    (pt(p[0], p[1]) + out.shift, points[0].kind)
}

#[test]
fn whirl_and_flower_centre_sew_cleanly() {
    for (flow, kind, max_dir) in [(Flow::Whirl, "vortex", 3.0), (Flow::Radial, "source", 4.5)] {
        let out = run(flow);
        let (centre, found) = singular_point(&out);
        assert_eq!(found, kind);
        // The disc's centre: the design is centred on the regions' box, the disc's.
        assert!(centre.coords.norm() < 0.5, "{flow:?}: {centre:?}");

        let blocks = blocks(&out);
        assert_eq!(blocks.len(), 2, "background and foreground");
        let all: Vec<[Point; 2]> = blocks.iter().flatten().copied().collect();
        let shortest = all
            .iter()
            .map(|s| (s[1] - s[0]).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(shortest >= 0.3, "{flow:?}: shortest stitch {shortest} mm");

        // The foreground against the true field, weighted by length (connectors included).
        let (mut sum, mut len) = (0.0, 0.0);
        for s in &blocks[1] {
            let d = s[1] - s[0];
            let l = d.norm();
            let m = Point::from((s[0].coords + s[1].coords) * 0.5);
            if l == 0.0 || m.coords.norm() < 1e-6 {
                continue;
            }
            let cos = (d.dot(&flow.direction(m.coords)) / l).abs().min(1.0);
            sum += cos.acos().to_degrees() * l;
            len += l;
        }
        let dir = sum / len;
        assert!(dir <= max_dir, "{flow:?}: direction error {dir:.2} deg");

        // No pile-up: within 1 mm of the singular point, thread per area and needle points
        // per area at most twice the layer's average, for each layer.
        let area = std::f64::consts::PI * (RADIUS_PX * SIZE_MM / (2.0 * RADIUS_PX - 1.0)).powi(2);
        for (k, segs) in blocks.iter().enumerate() {
            let near = |p: Point| (p - centre).norm() <= 1.0;
            let (mut thread_near, mut thread) = (0.0, 0.0);
            for s in segs {
                let l = (s[1] - s[0]).norm();
                thread += l;
                let n = (l / 0.01).ceil().max(1.0) as usize;
                thread_near += (0..n)
                    .filter(|&i| near(s[0] + (s[1] - s[0]) * ((i as f64 + 0.5) / n as f64)))
                    .count() as f64
                    * l
                    / n as f64;
            }
            let needles_near = segs.iter().filter(|s| near(s[1])).count() as f64;
            let disc = std::f64::consts::PI;
            let ratio_thread = (thread_near / disc) / (thread / area);
            let ratio_needles = (needles_near / disc) / (segs.len() as f64 / area);
            assert!(
                ratio_thread <= 2.0 && ratio_needles <= 2.0,
                "{flow:?} block {k}: thread x{ratio_thread:.2}, needles x{ratio_needles:.2}"
            );
        }
    }
}

/// Without the disc cut round it, the whirl's centre had no line of its own and tone
/// correlation 0.57 (the figure); with it, the foreground has closed laps round the
/// centre and the engine reports them.
#[test]
fn a_whirl_is_sewn_in_laps() {
    let out = run(Flow::Whirl);
    let fg = &out.report.regions[0].layers[1];
    assert_eq!(fg.layer, "foreground");
    assert!(fg.lap_lines >= 1, "{} laps", fg.lap_lines);
    let bg = &out.report.regions[0].layers[0];
    assert_eq!(bg.lap_lines, 0, "the background is radial: no laps");
}

/// The same input gives the same file, discs, laps and dots included.
#[test]
fn singular_handling_is_deterministic() {
    let dst = |out: &PipelineOutput| {
        let mut bytes = Vec::new();
        embroider_stitch::Format::Dst
            .write(&out.design, &mut bytes)
            .unwrap();
        bytes
    };
    let a = run(Flow::Radial);
    let b = run(Flow::Radial);
    assert_eq!(dst(&a), dst(&b));
    assert!(a.report.regions[0].layers.iter().all(|l| l.dots <= 1));
}
