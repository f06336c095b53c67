//! `magplan centerline IMAGE [--out FILE]` (SPEC §7): the phantom's centerline and
//! half-width as CSV `s_mm,x_mm,y_mm,half_width_mm`, entry to target.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::report::{push_f64_mm_from_m, write_atomic_bytes, write_png};

use crate::exit::{Failure, bad_input, internal};
use crate::inputs::parse_point_mm;

/// Arguments of `magplan centerline`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Phantom image (PNG or JPEG); a sidecar `IMAGE.json` beside it is read if present.
    pub image: PathBuf,
    /// Output CSV; standard output if omitted.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Image scale, mm per pixel (overrides the sidecar; default: the image is 120 mm wide).
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub mm_per_px: Option<f64>,
    /// Entry point X,Y in mm, phantom frame (default: the leftmost border opening).
    #[arg(long, value_name = "X,Y", value_parser = parse_point_mm, allow_hyphen_values = true)]
    pub entry: Option<[f64; 2]>,
    /// Target point X,Y in mm, phantom frame (default: the opening farthest along the lumen).
    #[arg(long, value_name = "X,Y", value_parser = parse_point_mm, allow_hyphen_values = true)]
    pub target: Option<[f64; 2]>,
    /// Also write a PNG of the image with lumen, skeleton, path and walls drawn over it.
    #[arg(long, value_name = "PNG")]
    pub picture: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let overrides = PhantomOverrides {
        mm_per_px: args.mm_per_px,
        entry_mm: args.entry,
        target_mm: args.target,
    };
    let phantom = Phantom::load(&args.image, &overrides).map_err(bad_input)?;
    let csv = centerline_csv(&phantom);
    match &args.out {
        Some(path) => write_atomic_bytes(path, csv.as_bytes()).map_err(internal)?,
        None => std::io::stdout()
            .lock()
            .write_all(csv.as_bytes())
            .context("writing to standard output")
            .map_err(internal)?,
    }
    if let Some(path) = &args.picture {
        let pic = phantom.picture();
        write_png(path, &pic).map_err(internal)?;
    }
    Ok(())
}

/// The CSV text, full precision.
fn centerline_csv(phantom: &Phantom) -> String {
    let c = phantom.centerline();
    let mut out = String::with_capacity(80 * c.len());
    out.push_str("s_mm,x_mm,y_mm,half_width_mm\n");
    for ((s, p), w) in c.s().iter().zip(c.points()).zip(c.half_width()) {
        push_f64_mm_from_m(&mut out, *s);
        out.push(',');
        push_f64_mm_from_m(&mut out, p.x);
        out.push(',');
        push_f64_mm_from_m(&mut out, p.y);
        out.push(',');
        push_f64_mm_from_m(&mut out, *w);
        out.push('\n');
    }
    out
}
