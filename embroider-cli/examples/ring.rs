//! Writes the ring designs of `embroider_cli::ring_document_with` to a folder, each as a
//! Labelme JSON with its image beside it, for `embroider convert` and outside scorers:
//! `ring.json` (straight strokes, white hole), `ring-round.json` (strokes round the ring),
//! `disc.json` (the same outline and strokes without the hole, the gradient through the
//! middle); and the singular-point discs of `embroider_cli::flow_disc_document`:
//! `whirl.json` (strokes round the centre) and `flower.json` (strokes out of it).
//!
//! ```sh
//! cargo run -p embroider-cli --example ring -- OUT_DIR
//! ```

use std::path::PathBuf;

use embroider_cli::{DiscFlow, RingMiddle, flow_disc_document, ring_document_with};
use embroider_fields::{DesignOptions, LabelmeDocument};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "ring".to_owned()));
    std::fs::create_dir_all(&dir)?;
    for (name, round, middle) in [
        ("ring", false, RingMiddle::WhiteHole),
        ("ring-round", true, RingMiddle::WhiteHole),
        ("disc", false, RingMiddle::Disc),
    ] {
        write(&dir, name, ring_document_with(round, middle)?)?;
    }
    write(&dir, "whirl", flow_disc_document(DiscFlow::Whirl)?)?;
    write(&dir, "flower", flow_disc_document(DiscFlow::Radial)?)?;
    Ok(())
}

/// `DIR/NAME.json` with its image beside it as `NAME.png`.
fn write(
    dir: &std::path::Path,
    name: &str,
    mut doc: LabelmeDocument,
) -> Result<(), Box<dyn std::error::Error>> {
    let image = doc
        .to_design(&DesignOptions::default())?
        .image_bytes()?
        .into_owned();
    let png = format!("{name}.png");
    std::fs::write(dir.join(&png), image)?;
    doc.image_path = png;
    doc.image_data = None;
    doc.write_json(std::fs::File::create(dir.join(format!("{name}.json")))?)?;
    Ok(())
}
