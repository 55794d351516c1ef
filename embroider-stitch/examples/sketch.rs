//! A sketch of the whole-design pipeline, stage by stage, for checking the stages together
//! on a real design before the `pipeline` module and the CLI exist (issue 7):
//! `cargo run --release -p embroider-stitch --example sketch -- DESIGN.json OUT_DIR [SIZE_MM]`.
//! Writes OUT_DIR/sketch.dst and OUT_DIR/sketch.png and prints per-stage timings.

use embroider_color::{Thread, ToneParams, decode_image, extract_tone};
use embroider_core::{
    DensityField, DirectionField, EngineParams, Point, Region, RegularizeParams, Regularizer,
    Rotated, streamlines,
};
use embroider_fields::{
    DesignOptions, LabelmeDocument, RasterDensity, StrokeField, StrokeFieldParams,
};
use embroider_stitch::{
    Design, Format, JoinParams, LayerParams, PlanParams, PreviewParams, add_layer, join_lines,
    plan_stitches, write_png,
};
use std::time::Instant;

fn thread(name: &str, rgb: [u8; 3]) -> Thread {
    Thread {
        brand: "exact".into(),
        code: String::new(),
        name: name.into(),
        rgb,
    }
}

fn layer<V: DirectionField + ?Sized, A: DensityField + ?Sized>(
    region: &Region,
    dir: &V,
    den: &A,
) -> Result<(Vec<Point>, String), Box<dyn std::error::Error>> {
    let t = Instant::now();
    let s = streamlines(region, dir, den, &EngineParams::default())?;
    let t1 = t.elapsed();
    let lines: Vec<Vec<Point>> = s.lines.iter().map(|l| l.points.clone()).collect();
    let reg = Regularizer::new(region, &lines, dir, den, &RegularizeParams::default())?.solve();
    let t2 = t.elapsed();
    let joined = join_lines(region, &reg.lines, den, &JoinParams::default())?;
    let t3 = t.elapsed();
    let needles = plan_stitches(&joined.points, &PlanParams::default())?;
    let t4 = t.elapsed();
    let info = format!(
        "{} lines ({} int src, {} bdry src, {} sinks), engine {:?}, regularise {:?}, join {:?} ({} jumps), plan {:?}, {} stitches",
        s.lines.len(),
        s.stats.interior_sources,
        s.stats.boundary_sources,
        s.stats.sinks,
        t1,
        t2 - t1,
        t3 - t2,
        joined.jumps,
        t4 - t3,
        needles.len()
    );
    Ok((needles, info))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (json, out) = (&args[1], std::path::Path::new(&args[2]));
    let size: f64 = args.get(3).map_or(Ok(100.0), |s| s.parse())?;
    std::fs::create_dir_all(out)?;
    let t = Instant::now();
    let doc = LabelmeDocument::from_path(json)?;
    let design = doc.to_design(&DesignOptions { size_mm: size })?;
    let img = decode_image(&design.image_bytes()?)?;
    println!("read {:?}", t.elapsed());
    let b = 0.4;
    let mut out_design = Design::new("sketch", Vec::new());
    for r in &design.regions {
        let t = Instant::now();
        let field = StrokeField::build(&r.region, &r.strokes, &StrokeFieldParams::default())?;
        let px: Vec<Point> = r
            .region
            .vertices()
            .iter()
            .map(|&p| design.transform.to_px(p))
            .collect();
        let tone = extract_tone(&img, &Region::new(px)?, &ToneParams::default())?;
        let mut grid = tone.tone.clone();
        grid.spec.origin = design.transform.to_mm(grid.spec.origin);
        grid.spec.spacing *= design.transform.mm_per_px;
        let density = RasterDensity::from_tone(grid, b)?;
        println!(
            "region {}: fields + tone {:?}, flat {}",
            r.number,
            t.elapsed(),
            tone.is_flat()
        );
        let bg_dir = Rotated::new(field.clone(), std::f64::consts::FRAC_PI_2);
        let bg_den = |_: Point| Some(1.0 / b);
        let (needles, info) = layer(&r.region, &bg_dir, &bg_den)?;
        println!("  background: {info}");
        add_layer(
            &mut out_design,
            &needles,
            &thread("s1", tone.s1.srgb8()),
            &LayerParams::default(),
        )?;
        if let Some(s2) = tone.s2 {
            let (needles, info) = layer(&r.region, &field, &density)?;
            println!("  foreground: {info}");
            add_layer(
                &mut out_design,
                &needles,
                &thread("s2", s2.srgb8()),
                &LayerParams::default(),
            )?;
        }
    }
    out_design.end();
    let centred = out_design.centered();
    Format::Dst.write(&centred, std::fs::File::create(out.join("sketch.dst"))?)?;
    write_png(
        &out_design,
        &PreviewParams::default(),
        std::fs::File::create(out.join("sketch.png"))?,
    )?;
    println!(
        "total {:?}, {} records",
        t.elapsed(),
        out_design.stitches.len()
    );
    Ok(())
}
