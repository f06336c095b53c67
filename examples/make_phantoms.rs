//! Writes the shipped phantoms and their sidecars into `phantoms/` from the analytic
//! geometries in `magplan::phantom::synthetic::shipped` (run from the crate root):
//!
//! ```text
//! cargo run --release --example make_phantoms
//! ```

use std::path::Path;

use magplan::phantom::synthetic::{PhotoLook, photo_of_print, shipped};

fn write_sidecar(path: &Path, json: serde_json::Value) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(&json)? + "\n";
    magplan::report::write_atomic_bytes(path, text.as_bytes())?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let dir = Path::new("phantoms");
    std::fs::create_dir_all(dir)?;

    // Default phantom: entry and target where the centerline crosses the border.
    let serp = shipped::serpentine();
    let tube = &serp.tubes[0];
    let first = tube.centerline_mm[0];
    let last = *tube.centerline_mm.last().unwrap();
    serp.render().save(dir.join("serpentine.png"))?;
    write_sidecar(
        &dir.join("serpentine.json"),
        serde_json::json!({ "mm_per_px": 0.1, "entry_mm": [-59.95, first[1]], "target_mm": [59.95, last[1]] }),
    )?;

    // Bifurcation: the target is on the narrow side branch, not the default (farthest) one.
    let bif = shipped::bifurcation();
    let side_target = bif.tubes[2]
        .centerline_mm
        .iter()
        .copied()
        .find(|p| p[1] <= -39.5)
        .expect("side branch reaches the bottom border");
    bif.render().save(dir.join("bifurcation.png"))?;
    write_sidecar(
        &dir.join("bifurcation.json"),
        serde_json::json!({ "mm_per_px": 0.1, "target_mm": [side_target[0], -39.95] }),
    )?;

    // Tortuous, narrowing lumen; dark on white; scale from the default (120 mm wide).
    shipped::narrowing()
        .render()
        .save(dir.join("narrowing.png"))?;
    write_sidecar(
        &dir.join("narrowing.json"),
        serde_json::json!({ "mm_per_px": 0.1 }),
    )?;

    // A short tortuous segment that lies inside the electromagnet's sphere; entry and
    // target where the centerline crosses the left and right borders.
    let tort = shipped::tortuous();
    let first = tort.tubes[0].centerline_mm[0];
    let last = *tort.tubes[0].centerline_mm.last().unwrap();
    tort.render().save(dir.join("tortuous.png"))?;
    write_sidecar(
        &dir.join("tortuous.json"),
        serde_json::json!({ "mm_per_px": 0.1, "entry_mm": [-19.95, first[1]], "target_mm": [19.95, last[1]] }),
    )?;

    // Camera photo of the printed serpentine: ink lumen on paper, lamp falloff, blur,
    // noise, JPEG.
    let print = shipped::photo_print().render();
    let photo = photo_of_print(&print, &PhotoLook::default(), true);
    let file = std::fs::File::create(dir.join("photo.jpg"))?;
    let mut enc =
        image::codecs::jpeg::JpegEncoder::new_with_quality(std::io::BufWriter::new(file), 85);
    enc.encode_image(&photo)?;
    write_sidecar(
        &dir.join("photo.json"),
        serde_json::json!({ "mm_per_px": 0.125 }),
    )?;
    println!(
        "wrote phantoms/{{serpentine.png,bifurcation.png,narrowing.png,tortuous.png,photo.jpg}} and sidecars"
    );
    Ok(())
}
