//! Where a `LiveDesign` change spends its time: the feather (or the demo when the shared
//! fixtures are absent) at 99 mm, a slider move and a stroke edit, each several times, with
//! the per-layer timings of the last report. `cargo run --release -p embroider-benches
//! --example live_timings`.

use embroider_cli::{LiveDesign, PipelineParams, demo_document};

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/feather/feather.json");
    let doc = embroider_fields::LabelmeDocument::from_path(&path)
        .unwrap_or_else(|_| demo_document().expect("the demo design builds"));
    let params = PipelineParams::default().with_size_mm(99.0);
    let mut live = LiveDesign::new(doc.clone(), params.clone()).expect("the design converts");
    for k in 0..10 {
        let t = if k % 2 == 0 { 0.3 } else { 0.5 };
        let r = live.set_params(params.clone().with_trade_off(t)).unwrap();
        println!(
            "slider {t}: {:.1} ms, {} layers re-solved",
            r.ms, r.resolved
        );
    }
    print_layers(&live);
    // The first stroke of each region, its start moved by 10 px and back.
    let mut seen = Vec::new();
    for (i, s) in doc.shapes.iter().enumerate() {
        if !s.label.starts_with("direction-") || seen.contains(&s.label) {
            continue;
        }
        seen.push(s.label.clone());
        let mut moved = doc.clone();
        moved.shapes[i].points[0][0] += 10.0;
        for k in 0..4 {
            let d = if k % 2 == 0 { &moved } else { &doc };
            let r = live.set_document(d.clone()).unwrap();
            println!(
                "stroke edit {}: {:.1} ms, regions {:?}",
                s.label, r.ms, r.traced
            );
        }
    }
    print_layers(&live);
}

fn print_layers(live: &LiveDesign) {
    let rep = &live.output().report;
    for r in &rep.regions {
        for l in &r.layers {
            let t = &l.timings;
            println!(
                "  {} {}: engine {:.1} regularize {:.1} join {:.1} plan {:.1} ms",
                r.label, l.layer, t.engine_ms, t.regularize_ms, t.join_ms, t.plan_ms
            );
        }
    }
    println!("  assemble {:.1} ms", rep.timings.assemble_ms);
}
