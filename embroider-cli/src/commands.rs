//! The subcommands.

use std::path::{Path, PathBuf};

use anyhow::Context;

use embroider_cli::{
    PipelineOutput, PipelineParams, Progress, StitchHistogram, convert, demo_document,
};
use embroider_color::{BUILTIN_CATALOGUES, Catalogue};
use embroider_fields::{DesignOptions, LabelmeDocument};
use embroider_stitch::{
    Design, Format, PreviewParams, encode_png, render_compare, render_svg_with_connectors,
    write_png,
};
use serde_json::json;

use crate::args::{
    Cli, Command, ConvertArgs, DemoArgs, InspectArgs, PalettesArgs, ServeArgs, usage,
};
use crate::output::{
    MAX_DESIGN_BYTES, MAX_MACHINE_BYTES, Outputs, check_folder, check_input, outln,
};
use embroider_cli::paths::{Role, find_conflict};

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Convert(a) => run_convert(&a),
        Command::Demo(a) => run_demo(&a),
        Command::Inspect(a) => run_inspect(&a),
        Command::Palettes(a) => run_palettes(&a),
        Command::Serve(a) => run_serve(&a),
    }
}

/// What to write besides the machine files.
/// `--preview-compare`: the file, the decoded image and the regions' pixel box
/// `(x0, y0, x1, y1)`.
type Compare<'a> = (&'a Path, embroider_color::RgbImage, (u32, u32, u32, u32));

struct Extras<'a> {
    preview: Option<&'a Path>,
    compare: Option<Compare<'a>>,
    svg: Option<&'a Path>,
    report: Option<&'a Path>,
}

fn output_format(path: &Path) -> anyhow::Result<Format> {
    Format::from_path(path).ok_or_else(|| {
        usage(format!(
            "{}: unknown output format (use .dst, .exp, .pes or .jef)",
            path.display()
        ))
    })
}

fn require_extension(path: &Path, ext: &str, option: &str) -> anyhow::Result<()> {
    let ok = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext));
    if ok {
        Ok(())
    } else {
        Err(usage(format!(
            "{}: {option} needs a .{ext} file",
            path.display()
        )))
    }
}

fn run_convert(a: &ConvertArgs) -> anyhow::Result<()> {
    // Usage errors first, then missing folders, then the work: nothing is written unless
    // everything succeeds.
    let formats = a
        .outputs
        .iter()
        .map(|p| output_format(p).map(|f| (p.clone(), f)))
        .collect::<anyhow::Result<Vec<(PathBuf, Format)>>>()?;
    if let Some(p) = &a.preview {
        require_extension(p, "png", "--preview")?;
    }
    if let Some(p) = &a.svg {
        require_extension(p, "svg", "--svg")?;
    }
    if let Some(p) = &a.preview_compare {
        require_extension(p, "png", "--preview-compare")?;
    }
    if let Some(p) = &a.report {
        require_extension(p, "json", "--report")?;
    }
    // No output may be an input or another output (docs/cli.md, "Paths and outputs"): the
    // design and a palette file first, before anything is read; the image once the design
    // says where it is.
    let outputs = convert_outputs(a);
    let mut inputs = vec![Role::new("the input design", &a.design)];
    if let Some(p) = a.palette_file() {
        inputs.push(Role::new("the --palette file", p));
    }
    refuse_conflicts(&inputs, &outputs)?;
    let params = a.params()?;
    check_input(&a.design, MAX_DESIGN_BYTES, "a design")?;
    let doc = LabelmeDocument::from_path(&a.design)?;
    // The file `imagePath` names is protected even when `imageData` is embedded (and so is
    // the image read): it is still the user's picture. Found without decoding anything.
    if let Some(image) = doc.existing_image_file() {
        inputs.push(Role::new("the design's image", image));
        refuse_conflicts(&inputs, &outputs)?;
    }
    for out in &outputs {
        check_folder(&out.path)?;
    }
    let compare = match &a.preview_compare {
        None => None,
        Some(p) => {
            let design = doc.to_design(&DesignOptions::DEFAULT.with_size_mm(params.size_mm))?;
            let image = embroider_color::decode_image(&design.image_bytes()?)?;
            let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for r in &design.regions {
                for &v in r.region.vertices() {
                    let q = design.transform.to_px(v);
                    (x0, y0, x1, y1) = (x0.min(q.x), y0.min(q.y), x1.max(q.x), y1.max(q.y));
                }
            }
            let px = |v: f64| v.max(0.0).min(f64::from(u32::MAX)) as u32;
            Some((
                p.as_path(),
                image,
                (px(x0.floor()), px(y0.floor()), px(x1.ceil()), px(y1.ceil())),
            ))
        }
    };
    let extras = Extras {
        preview: a.preview.as_deref(),
        compare,
        svg: a.svg.as_deref(),
        report: a.report.as_deref(),
    };
    let out = run_pipeline(&doc, &params, a.quiet)?;
    warn(&out, a.quiet);
    write_all(&out, &formats, &extras)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&out.report)?)?;
    } else if !a.quiet {
        summary(&out, &formats, &extras)?;
    }
    Ok(())
}

/// Every file `convert` writes, with the option that names it.
fn convert_outputs(a: &ConvertArgs) -> Vec<Role> {
    let mut v: Vec<Role> = a.outputs.iter().map(|p| Role::new("-o", p)).collect();
    for (option, path) in [
        ("--preview", &a.preview),
        ("--preview-compare", &a.preview_compare),
        ("--svg", &a.svg),
        ("--report", &a.report),
    ] {
        if let Some(p) = path {
            v.push(Role::new(option, p));
        }
    }
    v
}

/// A usage error when an output is an input or another output.
fn refuse_conflicts(inputs: &[Role], outputs: &[Role]) -> anyhow::Result<()> {
    match find_conflict(inputs, outputs) {
        Some(c) => Err(usage(c.to_string())),
        None => Ok(()),
    }
}

fn run_pipeline(
    doc: &LabelmeDocument,
    params: &PipelineParams,
    quiet: bool,
) -> anyhow::Result<PipelineOutput> {
    // indicatif hides the bar by itself when stderr is not a terminal.
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} regions")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut progress = |p: Progress| match p {
        Progress::Started { regions } => {
            bar.set_length(regions as u64);
            bar.set_message("converting");
        }
        Progress::RegionDone { number, done, .. } => {
            bar.set_position(done as u64);
            bar.set_message(format!("region-{number} done"));
        }
        Progress::ThreadsChosen { threads } => bar.set_message(format!("{threads} threads chosen")),
        Progress::Finished => bar.finish_and_clear(),
        _ => {}
    };
    Ok(convert(doc, params, &mut progress)?)
}

/// The report's warnings on stderr, `embroider: warning: <file>: <warning>`, unless `--quiet`.
fn warn(out: &PipelineOutput, quiet: bool) {
    if quiet {
        return;
    }
    for w in &out.report.warnings {
        eprintln!("embroider: warning: {}: {w}", out.report.source);
    }
}

fn write_all(
    out: &PipelineOutput,
    formats: &[(PathBuf, Format)],
    extras: &Extras<'_>,
) -> anyhow::Result<()> {
    // Each output is encoded on its own thread (the PNG preview takes longest), then all are
    // staged and renamed in order.
    type Job<'a> = (
        &'a Path,
        Box<dyn Fn() -> anyhow::Result<Vec<u8>> + Send + Sync + 'a>,
    );
    let design = &out.design;
    // Previews draw threads as wide as the design was planned for (--thread-mm).
    let preview = PreviewParams::DEFAULT.with_thread_width_mm(out.report.thread_mm);
    let preview = &preview;
    let mut jobs: Vec<Job<'_>> = Vec::new();
    if let Some(p) = extras.preview {
        jobs.push((
            p,
            Box::new(move || {
                let mut bytes = Vec::new();
                write_png(design, preview, &mut bytes)?;
                Ok(bytes)
            }),
        ));
    }
    if let Some((p, image, crop)) = &extras.compare {
        jobs.push((
            p,
            Box::new(move || {
                let img = render_compare(design, image, *crop, preview)?;
                let mut bytes = Vec::new();
                encode_png(&img, &mut bytes)?;
                Ok(bytes)
            }),
        ));
    }
    for (path, format) in formats {
        let format = *format;
        jobs.push((
            path,
            Box::new(move || {
                let mut bytes = Vec::new();
                format.write(design, &mut bytes)?;
                Ok(bytes)
            }),
        ));
    }
    if let Some(p) = extras.svg {
        jobs.push((
            p,
            Box::new(move || {
                let mut bytes = Vec::new();
                render_svg_with_connectors(design, &out.connectors, preview, &mut bytes)?;
                Ok(bytes)
            }),
        ));
    }
    if let Some(p) = extras.report {
        jobs.push((p, Box::new(|| Ok(serde_json::to_vec_pretty(&out.report)?))));
    }
    let encoded: Vec<anyhow::Result<Vec<u8>>> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs.iter().map(|(_, job)| s.spawn(job)).collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("internal error: encoder panicked")))
            })
            .collect()
    });
    let mut staged = Outputs::default();
    for ((path, _), bytes) in jobs.iter().zip(encoded) {
        let bytes = bytes.with_context(|| path.display().to_string())?;
        staged.stage(path, &bytes)?;
    }
    staged.commit()
}

fn summary(
    out: &PipelineOutput,
    formats: &[(PathBuf, Format)],
    extras: &Extras<'_>,
) -> anyhow::Result<()> {
    let r = &out.report;
    outln!(
        "{}: {} regions, {:.1} x {:.1} mm, {} stitches, {} threads, {} colour changes, {} trims, {:.0} ms",
        r.source,
        r.regions.len(),
        r.size_mm[0],
        r.size_mm[1],
        r.counts.stitches,
        r.threads.len(),
        r.counts.color_changes,
        r.counts.trims,
        r.timings.total_ms
    )?;
    let thread = |i: usize| {
        let t = &r.threads[i];
        format!("{} {} {} {}", t.brand, t.code, t.name, t.hex)
    };
    for g in &r.regions {
        let fg = g.foreground_thread.map_or_else(
            || "one thread".to_owned(),
            |f| format!("{} at {:.0} %", thread(f), 100.0 * g.foreground_share),
        );
        // Listed only where there are some, so designs without them print as before.
        let singular: String = g
            .singular_points
            .iter()
            .map(|s| {
                format!(
                    "; {} ({:+}) at ({:.1}, {:.1}) mm",
                    s.kind, s.index, s.position_mm[0], s.position_mm[1]
                )
            })
            .collect();
        outln!(
            "  {}{}: predicted dE00 {:.1} (p90 {:.1}); {} under {}{}",
            g.label,
            holes_note(g.holes),
            g.predicted_delta_e,
            g.predicted_delta_e_p90,
            thread(g.background_thread),
            fg,
            singular
        )?;
    }
    for p in formats
        .iter()
        .map(|(p, _)| p.as_path())
        .chain(extras.preview)
        .chain(extras.compare.as_ref().map(|c| c.0))
        .chain(extras.svg)
        .chain(extras.report)
    {
        outln!("  wrote {}", p.display())?;
    }
    Ok(())
}

fn run_demo(a: &DemoArgs) -> anyhow::Result<()> {
    let params = a.params()?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create folder", a.out.display()))?;
    let doc = demo_document()?;
    let image = doc
        .to_design(&DesignOptions::default())?
        .image_bytes()?
        .into_owned();
    let json_path = a.out.join("demo.json");
    let names = [
        "demo.json",
        "demo.png",
        "demo.dst",
        "demo.pes",
        "demo-preview.png",
    ];
    let outputs: Vec<Role> = names
        .iter()
        .map(|n| Role::new("demo output", a.out.join(n)))
        .collect();
    refuse_conflicts(&[], &outputs)?;
    for out in &outputs {
        check_folder(&out.path)?;
    }
    let out = run_pipeline(&doc, &params, a.quiet)?;
    warn(&out, a.quiet);
    let mut staged = Outputs::default();
    staged.stage(&json_path, doc.to_json_string()?.as_bytes())?;
    staged.stage(&a.out.join("demo.png"), &image)?;
    staged.commit()?;
    let formats = [
        (a.out.join("demo.dst"), Format::Dst),
        (a.out.join("demo.pes"), Format::Pes),
    ];
    let preview = a.out.join("demo-preview.png");
    let extras = Extras {
        preview: Some(&preview),
        compare: None,
        svg: None,
        report: None,
    };
    write_all(&out, &formats, &extras)?;
    if !a.quiet {
        summary(&out, &formats, &extras)?;
        outln!(
            "  design {} (convert it with: embroider convert)",
            json_path.display()
        )?;
    }
    Ok(())
}

fn run_inspect(a: &InspectArgs) -> anyhow::Result<()> {
    let ext = a
        .file
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "json" {
        return inspect_labelme(a);
    }
    let format = Format::from_extension(&ext).ok_or_else(|| {
        usage(format!(
            "{}: unknown file type (use .dst, .exp, .pes, .jef or .json)",
            a.file.display()
        ))
    })?;
    let name = a.file.display().to_string();
    check_input(&a.file, MAX_MACHINE_BYTES, "a machine file")?;
    let file = std::fs::File::open(&a.file).with_context(|| format!("{name}: cannot read"))?;
    // The size was checked; the cap also holds if the file grows meanwhile.
    let design = format
        .read(std::io::BufReader::new(std::io::Read::take(
            file,
            MAX_MACHINE_BYTES,
        )))
        .with_context(|| name.clone())?;
    if a.json {
        // Built only when asked for: the tree costs a few KB per colour block.
        let value = design_json(&name, format, &design);
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        let c = design.counts();
        outln!(
            "{name}: {} \"{}\", {} stitches, {} jumps, {} trims, {} colour changes",
            format.name(),
            design.name,
            c.stitches,
            c.jumps,
            c.trims,
            c.color_changes
        )?;
        if let Some(b) = design.bounds() {
            outln!(
                "  extent ({:.1}, {:.1}) to ({:.1}, {:.1}) mm: {:.1} x {:.1} mm",
                b.min.x,
                b.min.y,
                b.max.x,
                b.max.y,
                b.max.x - b.min.x,
                b.max.y - b.min.y
            )?;
        }
        if let Some(l) = design.stitch_lengths() {
            let h = StitchHistogram::from_design(&design);
            outln!(
                "  stitch length {:.2} to {:.2} mm, mean {:.2} mm, {} under 0.3 mm, {} over 7 mm, thread {:.0} mm",
                l.min,
                l.max,
                l.mean,
                h.below_0_3_mm,
                h.above_7_mm,
                l.total
            )?;
        }
        for b in design.color_blocks() {
            let n = b
                .stitches
                .iter()
                .filter(|s| s.command == embroider_stitch::Command::Stitch)
                .count();
            match b.thread {
                Some(t) => outln!(
                    "  block {}: {} {} {} {}, {n} stitches",
                    b.index + 1,
                    t.brand,
                    t.code,
                    t.name,
                    t.hex()
                )?,
                None => outln!("  block {}: {n} stitches", b.index + 1)?,
            }
        }
    }
    Ok(())
}

fn design_json(name: &str, format: Format, design: &Design) -> serde_json::Value {
    let c = design.counts();
    let bounds = design
        .bounds()
        .map(|b| json!({"min": [b.min.x, b.min.y], "max": [b.max.x, b.max.y]}));
    let lengths = design.stitch_lengths().map(|l| {
        json!({"count": l.count, "min_mm": l.min, "max_mm": l.max, "mean_mm": l.mean, "total_mm": l.total})
    });
    let blocks: Vec<serde_json::Value> = design
        .color_blocks()
        .map(|b| {
            json!({
                "index": b.index,
                "thread": b.thread.map(|t| json!({"brand": t.brand, "code": t.code, "name": t.name, "hex": t.hex()})),
                "records": b.stitches.len(),
            })
        })
        .collect();
    json!({
        "file": name,
        "format": format.name(),
        "name": design.name,
        "counts": {"stitches": c.stitches, "jumps": c.jumps, "trims": c.trims, "color_changes": c.color_changes},
        "bounds_mm": bounds,
        "stitch_lengths": lengths,
        "histogram": StitchHistogram::from_design(design),
        "color_blocks": blocks,
    })
}

fn inspect_labelme(a: &InspectArgs) -> anyhow::Result<()> {
    check_input(&a.file, MAX_DESIGN_BYTES, "a design")?;
    let doc = LabelmeDocument::from_path(&a.file)?;
    let design = doc.to_design(&DesignOptions::default())?;
    let image = match &design.image {
        embroider_fields::ImageSource::File(p) => format!("file {}", p.display()),
        embroider_fields::ImageSource::Embedded(b) => format!("embedded ({} bytes)", b.len()),
        embroider_fields::ImageSource::None => "missing".to_owned(),
    };
    let regions: Vec<serde_json::Value> = design
        .regions
        .iter()
        .map(|r| {
            json!({
                "number": r.number,
                "label": r.label,
                "vertices": r.region.vertices().len(),
                "holes": r.region.hole_count(),
                "area_mm2": r.region.area(),
                "strokes": r.strokes.len(),
            })
        })
        .collect();
    let overlaps: Vec<String> = design.overlaps().iter().map(ToString::to_string).collect();
    if a.json {
        let v = json!({
            "file": a.file.display().to_string(),
            "format": "labelme",
            "size_mm": DesignOptions::default().size_mm,
            "mm_per_px": design.transform.mm_per_px,
            "image": image,
            "regions": regions,
            "ignored_shapes": design.ignored.len(),
            "overlaps": overlaps,
            "dropped_strokes": design.dropped_strokes.iter().map(|d| d.to_string()).collect::<Vec<_>>(),
        });
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        outln!(
            "{}: labelme design, {} regions, image {image}, {:.4} mm/px at 100 mm",
            a.file.display(),
            design.regions.len(),
            design.transform.mm_per_px
        )?;
        for r in &design.regions {
            outln!(
                "  {}{}: {} vertices, {:.0} mm^2, {} strokes",
                r.label,
                holes_note(r.region.hole_count()),
                r.region.vertices().len(),
                r.region.area(),
                r.strokes.len()
            )?;
        }
        for d in &design.dropped_strokes {
            outln!("  {d}")?;
        }
        for s in &design.ignored {
            outln!("  {s}")?;
        }
        for o in &overlaps {
            println!("  warning: {o}");
        }
    }
    Ok(())
}

fn run_palettes(a: &PalettesArgs) -> anyhow::Result<()> {
    let catalogues: Vec<Catalogue> = BUILTIN_CATALOGUES
        .iter()
        .filter_map(|n| Catalogue::builtin(n))
        .collect();
    if a.json {
        let v: Vec<serde_json::Value> = catalogues
            .iter()
            .map(|c| {
                json!({
                    "name": c.name,
                    "threads": c.threads.iter().zip(&c.indices).map(|(t, i)| json!({
                        "brand": t.brand, "code": t.code, "name": t.name, "hex": t.hex(), "index": i,
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        for c in &catalogues {
            let brand = c.threads.first().map_or("", |t| t.brand.as_str());
            outln!("{:<18} {:>3} threads  {brand}", c.name, c.len())?;
        }
        outln!("also: exact (the image's own colours) or a palette file (.gpl or .csv)")?;
    }
    Ok(())
}

fn run_serve(a: &ServeArgs) -> anyhow::Result<()> {
    use embroider_cli::serve::{ServeOptions, Server};
    let params = a.params()?;
    check_input(&a.design, MAX_DESIGN_BYTES, "a design")?;
    let server = Server::open(
        ServeOptions::new(&a.design)
            .with_port(a.port)
            .with_params(params),
    )?;
    let url = server.url();
    outln!("{url}")?;
    crate::output::flush_stdout()?;
    if !a.quiet {
        eprintln!(
            "embroider: serving {} at {url} (only from this machine); Ctrl-C stops",
            a.design.display()
        );
    }
    if a.open
        && let Err(e) = open_browser(&url)
    {
        eprintln!("embroider: could not open a browser ({e}); open {url} yourself");
    }
    Ok(server.run()?)
}

/// Starts the system's browser on `url`, without waiting for it.
fn open_browser(url: &str) -> std::io::Result<()> {
    let mut cmd = if cfg!(target_os = "macos") {
        std::process::Command::new("open")
    } else if cfg!(windows) {
        let mut c = std::process::Command::new("cmd");
        c.args(["/C", "start", ""]);
        c
    } else {
        std::process::Command::new("xdg-open")
    };
    cmd.arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .map(drop)
}

/// ` (1 hole)`, ` (3 holes)` after a region's label; nothing without holes, so designs
/// without them print as before.
fn holes_note(holes: usize) -> String {
    match holes {
        0 => String::new(),
        1 => " (1 hole)".to_owned(),
        n => format!(" ({n} holes)"),
    }
}
