use embroider_cli::{PipelineParams, convert};
use embroider_core::{Point, Vector};
use embroider_fields::LabelmeDocument;
use embroider_stitch::Command;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let radial = std::env::args().nth(2).as_deref() == Some("radial");
    let text = std::fs::read_to_string(&path).unwrap();
    let doc = LabelmeDocument::from_json(&text, &path).unwrap().with_base_dir(std::path::Path::new(&path).parent().unwrap().to_path_buf());
    let out = convert(&doc, &PipelineParams::default().with_size_mm(50.0).with_trade_off(std::env::var("TO").map_or(0.5, |v| v.parse().unwrap())), &mut |_| {}).unwrap();
    let conns = &out.connectors;
    let on_conn = |a: Point, b: Point| conns.iter().any(|c| {
        let d = |p: Point| { let (_, q) = embroider_core::closest_on_segment(p, c[0], c[1]); (p - q).norm() };
        d(a) < 0.06 && d(b) < 0.06
    });
    let blocks: Vec<_> = out.design.color_blocks().collect();
    let fg = &blocks[1];
    let (mut s_l, mut l_l, mut s_c, mut l_c) = (0.0, 0.0, 0.0, 0.0);
    let mut band = [(0.0f64, 0.0f64); 10];
    for w in fg.stitches.windows(2) {
        if w[0].command != Command::Stitch || w[1].command != Command::Stitch { continue; }
        let (a, b) = (w[0].pos(), w[1].pos());
        let d = b - a; let l = d.norm(); if l == 0.0 { continue; }
        let m = Point::from((a.coords + b.coords) * 0.5);
        let r = m.coords; if r.norm() < 1e-6 { continue; }
        let u = r / r.norm();
        let t = if radial { u } else { Vector::new(-u.y, u.x) };
        let ang = (d.dot(&t) / l).abs().min(1.0).acos().to_degrees();
        if on_conn(a, b) { s_c += ang * l; l_c += l; } else { s_l += ang * l; l_l += l; let k = ((r.norm() / 2.5) as usize).min(9); band[k].0 += ang * l; band[k].1 += l; }
    }
    {
        use embroider_core::DirectionField;
        let design = doc.to_design(&embroider_fields::DesignOptions::DEFAULT.with_size_mm(50.0)).unwrap();
        let r = &design.regions[0];
        let field = embroider_fields::StrokeField::build(&r.region, &r.strokes, &Default::default()).unwrap();
        let c = r.region.centroid();
        let (mut s, mut n) = (0.0, 0.0);
        let bb = r.region.bbox();
        let mut y = bb.min.y;
        while y < bb.max.y { let mut x = bb.min.x; while x < bb.max.x {
            let p = embroider_core::pt(x, y);
            if r.region.contains(p) && (p - c).norm() > 1.5 { if let Some(v) = field.direction(p) {
                let u = (p - c) / (p - c).norm(); let t = if radial { u } else { Vector::new(-u.y, u.x) };
                s += (v.dot(&t)).abs().min(1.0).acos().to_degrees(); n += 1.0; } }
            x += 0.25; } y += 0.25; }
        println!("field vs truth: {:.2} deg", s / n);
    }
    for (k, b) in band.iter().enumerate() { println!("r {:>4.1}-{:>4.1}: {:.2} deg over {:.0} mm", k as f64 * 2.5, k as f64 * 2.5 + 2.5, b.0 / b.1.max(1e-9), b.1); }
    println!("lines: {:.2} deg over {:.0} mm; connectors: {:.2} deg over {:.0} mm; all {:.2}", s_l / l_l, l_l, s_c / l_c.max(1e-9), l_c, (s_l + s_c) / (l_l + l_c));
}
#[allow(dead_code)]
fn unused() {}
