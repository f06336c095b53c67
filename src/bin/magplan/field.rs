//! `magplan field` (SPEC §7): the field, and optionally its gradient, of the sources at
//! every point of a CSV.
//!
//! The points file is read whole and cut at line boundaries into chunks; each chunk is
//! parsed, evaluated and formatted on its own rayon task, so a million points use both
//! cores end to end. Nothing is written until every line has parsed.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magplan::field::{FieldModel, FieldSource, Sources, SourcesSpec};
use magplan::report::{push_f64, write_atomic};
use magplan::units::{mm_to_m, t_to_mt};
use nalgebra::Point3;
use rayon::prelude::*;

use crate::exit::{Failure, bad_input, internal};

/// Arguments of `magplan field`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sources JSON: {"magnets": [...], "em_field_mT": [x, y, z]}, as in a plan step.
    #[arg(long, value_name = "FILE")]
    sources: PathBuf,
    /// Points CSV with the header x_mm,y_mm,z_mm (phantom frame, mm).
    #[arg(long, value_name = "FILE")]
    points: PathBuf,
    /// Output CSV; standard output when omitted.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Magnet model: `exact` (the cylinder, as plans report it) or `dipole` (a point
    /// dipole: faster, but poor within a few magnet lengths; to compare the two).
    #[arg(long, value_name = "MODEL", default_value_t = FieldModel::Exact)]
    model: FieldModel,
    /// Also write the nine gradient columns dbi_dj_T_per_m.
    #[arg(long)]
    gradient: bool,
}

const COLUMNS: [&str; 3] = ["x_mm", "y_mm", "z_mm"];
const FIELD_HEADER: &str = "x_mm,y_mm,z_mm,bx_mT,by_mT,bz_mT";
const GRADIENT_HEADER: &str = ",dbx_dx_T_per_m,dbx_dy_T_per_m,dbx_dz_T_per_m,\
dby_dx_T_per_m,dby_dy_T_per_m,dby_dz_T_per_m,dbz_dx_T_per_m,dbz_dy_T_per_m,dbz_dz_T_per_m";

/// Input bytes per parallel task.
const CHUNK_BYTES: usize = 1 << 18;

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let sources = read_sources(&args.sources, args.model)?;
    let text = std::fs::read(&args.points).map_err(|e| {
        bad_input(anyhow!(
            "cannot read points file {}: {e}",
            args.points.display()
        ))
    })?;
    let table = PointsTable::new(&text, &args.points)?;
    let rows = table.evaluate(&sources, args.gradient)?;

    let mut header = String::from(FIELD_HEADER);
    if args.gradient {
        header.push_str(GRADIENT_HEADER);
    }
    header.push('\n');
    let write = |w: &mut dyn Write| -> std::io::Result<()> {
        w.write_all(header.as_bytes())?;
        rows.chunks
            .iter()
            .try_for_each(|c| w.write_all(c.as_bytes()))
    };
    match &args.out {
        Some(path) => write_atomic(path, write).map_err(internal)?,
        None => {
            let stdout = std::io::stdout();
            let mut lock = std::io::BufWriter::with_capacity(1 << 16, stdout.lock());
            match write(&mut lock).and_then(|()| lock.flush()) {
                Ok(()) => {}
                // `magplan field ... | head` closes the pipe early: not a failure.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                Err(e) => return Err(internal(anyhow!("cannot write to standard output: {e}"))),
            }
        }
    }
    if rows.invalid > 0 {
        eprintln!(
            "warning: {} of {} points lie on a magnet's surface (or a dipole's centre), where \
             the field is discontinuous or infinite; see `CylinderMagnet` for the values written there",
            rows.invalid, rows.count
        );
    }
    Ok(())
}

fn read_sources(path: &Path, model: FieldModel) -> Result<Sources, Failure> {
    SourcesSpec::read(path)
        .and_then(|spec| spec.to_sources(model))
        .map_err(|e| match e {
            magplan::field::SourcesSpecError::Io { .. } => bad_input(e),
            other => bad_input(anyhow!("sources file {}: {other}", path.display())),
        })
}

/// The points file cut into line-aligned chunks, with the positions of its columns.
struct PointsTable<'a> {
    path: &'a Path,
    /// Index of x_mm, y_mm, z_mm among the header's columns.
    columns: [usize; 3],
    /// Number of columns the header names.
    width: usize,
    /// The header's line number is 1; the body starts on line 2.
    chunks: Vec<&'a [u8]>,
}

/// The formatted output rows, chunk by chunk.
struct Rows {
    chunks: Vec<String>,
    count: usize,
    invalid: usize,
}

/// A bad line, numbered within its chunk (1 = the chunk's first line).
struct LineError {
    line_in_chunk: usize,
    message: String,
}

impl<'a> PointsTable<'a> {
    fn new(text: &'a [u8], path: &'a Path) -> Result<Self, Failure> {
        let text = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(text);
        let header_end = text.iter().position(|&b| b == b'\n').unwrap_or(text.len());
        let header = std::str::from_utf8(&text[..header_end]).map_err(|_| {
            bad_input(anyhow!(
                "points file {}: line 1 is not UTF-8 text",
                path.display()
            ))
        })?;
        let names: Vec<&str> = header
            .trim_end_matches('\r')
            .split(',')
            .map(str::trim)
            .collect();
        let mut columns = [0; 3];
        let mut missing = Vec::new();
        for (slot, want) in columns.iter_mut().zip(COLUMNS) {
            match names.iter().position(|n| *n == want) {
                Some(i) => *slot = i,
                None => missing.push(format!("`{want}`")),
            }
        }
        if !missing.is_empty() {
            return Err(bad_input(anyhow!(
                "points file {}: the header `{header}` lacks the column(s) {}; the first line must \
                 name the columns x_mm,y_mm,z_mm",
                path.display(),
                missing.join(", ")
            )));
        }
        let body = text.get(header_end + 1..).unwrap_or(&[]);
        Ok(Self {
            path,
            columns,
            width: names.len(),
            chunks: split_lines(body, CHUNK_BYTES),
        })
    }

    /// Parses, evaluates and formats every chunk in parallel; the first bad line (in file
    /// order) is the error.
    fn evaluate(&self, sources: &Sources, gradient: bool) -> Result<Rows, Failure> {
        let progress = progress_bar(self.chunks.len());
        let results: Vec<Result<(String, usize, usize), LineError>> = self
            .chunks
            .par_iter()
            .map(|chunk| {
                let out = self.evaluate_chunk(chunk, sources, gradient);
                progress.inc(1);
                out
            })
            .collect();
        progress.finish_and_clear();
        let mut rows = Rows {
            chunks: Vec::with_capacity(results.len()),
            count: 0,
            invalid: 0,
        };
        for (i, result) in results.into_iter().enumerate() {
            match result {
                Ok((text, count, invalid)) => {
                    rows.chunks.push(text);
                    rows.count += count;
                    rows.invalid += invalid;
                }
                Err(e) => {
                    let before: usize = self.chunks[..i].iter().map(|c| line_count(c)).sum();
                    return Err(bad_input(anyhow!(
                        "points file {} line {}: {}",
                        self.path.display(),
                        1 + before + e.line_in_chunk,
                        e.message
                    )));
                }
            }
        }
        Ok(rows)
    }

    fn evaluate_chunk(
        &self,
        chunk: &[u8],
        sources: &Sources,
        gradient: bool,
    ) -> Result<(String, usize, usize), LineError> {
        let mut out = String::with_capacity(chunk.len() * if gradient { 12 } else { 4 });
        let (mut count, mut invalid) = (0, 0);
        for (n, line) in chunk.split(|&b| b == b'\n').enumerate() {
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            let p_mm = self.parse_line(line).map_err(|message| LineError {
                line_in_chunk: n + 1,
                message,
            })?;
            let p = Point3::from(p_mm.map(mm_to_m));
            count += 1;
            if !sources.is_valid_at(&p) {
                invalid += 1;
            }
            for x in p_mm {
                push_f64(&mut out, x);
                out.push(',');
            }
            if gradient {
                let s = sources.field_and_gradient(&p);
                push_row(&mut out, s.b.iter().map(|&b| t_to_mt(b)));
                out.push(',');
                // Row-major: dbx_dx, dbx_dy, dbx_dz, dby_dx, ...
                push_row(&mut out, s.gradient.transpose().iter().copied());
            } else {
                push_row(&mut out, sources.field(&p).iter().map(|&b| t_to_mt(b)));
            }
            out.push('\n');
        }
        Ok((out, count, invalid))
    }

    fn parse_line(&self, line: &[u8]) -> Result<[f64; 3], String> {
        let mut values = [f64::NAN; 3];
        let mut seen = 0;
        for (i, field) in line.split(|&b| b == b',').enumerate() {
            let Some(slot) = self.columns.iter().position(|&c| c == i) else {
                seen += 1;
                continue;
            };
            seen += 1;
            let text = std::str::from_utf8(field).unwrap_or("<not UTF-8>").trim();
            values[slot] = match text.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                Ok(_) => {
                    return Err(format!(
                        "column `{}` is `{text}`, not a finite number; give coordinates in mm",
                        COLUMNS[slot]
                    ));
                }
                Err(_) => {
                    return Err(format!(
                        "column `{}` is `{text}`, not a number; write decimal numbers in mm, such as 12.5",
                        COLUMNS[slot]
                    ));
                }
            };
        }
        if seen < self.width || values.iter().any(|v| v.is_nan()) {
            return Err(format!(
                "has {seen} comma-separated fields, the header has {}; give a value in every column",
                self.width
            ));
        }
        Ok(values)
    }
}

fn push_row(out: &mut String, values: impl Iterator<Item = f64>) {
    for (i, v) in values.enumerate() {
        if i > 0 {
            out.push(',');
        }
        push_f64(out, v);
    }
}

/// Cuts `text` into pieces of about `size` bytes that end at line ends (the newline
/// itself is dropped).
fn split_lines(text: &[u8], size: usize) -> Vec<&[u8]> {
    let mut chunks = Vec::new();
    let mut rest = text;
    while !rest.is_empty() {
        let cut = if rest.len() <= size {
            rest.len()
        } else {
            rest[size..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(rest.len(), |i| size + i)
        };
        chunks.push(&rest[..cut]);
        rest = rest.get(cut + 1..).unwrap_or(&[]);
    }
    chunks
}

/// Lines in a chunk (its last line has no newline of its own).
fn line_count(chunk: &[u8]) -> usize {
    chunk.iter().filter(|&&b| b == b'\n').count() + 1
}

/// A bar on a terminal for big files; hidden otherwise (indicatif checks the terminal).
fn progress_bar(chunks: usize) -> indicatif::ProgressBar {
    if chunks < 64 {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(chunks as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("field {bar:40} {percent}% ({eta} left)")
            .expect("static template"),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_lines_keeps_every_line_whole() {
        let text = b"1,2,3\n4,5,6\n7,8,9\n10,11,12";
        for size in 1..30 {
            let chunks = split_lines(text, size);
            let joined = chunks.join(&b'\n');
            assert_eq!(joined, text, "size {size}");
            let lines: usize = chunks.iter().map(|c| line_count(c)).sum();
            assert_eq!(lines, 4);
        }
    }
}
