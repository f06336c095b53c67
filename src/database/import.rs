//! Rig measurements (`magplan db import`, `magplan calibrate`): a CSV of magnetic
//! conditions and the TDA and class measured under each.
//!
//! Header (order free; unknown columns are refused so a typo is not silently ignored):
//!
//! ```text
//! family,m1_x_mm,m1_y_mm,m1_direction_deg,m2_x_mm,m2_y_mm,m2_direction_deg,em_bx_mT,em_by_mT,tda_deg,shape_class[,free_length_mm]
//! ```
//!
//! Magnet poses and the field are in the robot's base frame (base at the origin, heading
//! +x) unless the importer is given the base pose they were measured at; magnet columns
//! are empty where the family has fewer magnets; `free_length_mm` defaults to the
//! database's free length.

use std::path::Path;

use nalgebra::{Point2, Rotation2, Vector2};

use super::entry::{Actuation, Entry, Family, MagnetPose, Provenance, normalise_deg};

/// One measured condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// 1-based line in the CSV (the header is line 1).
    pub line: usize,
    /// Family of the condition.
    pub family: Family,
    /// Magnet poses and field, base frame.
    pub actuation: Actuation,
    /// Measured TDA, degrees.
    pub tda_deg: f64,
    /// Measured body-shape class 1-10.
    pub class: u8,
    /// Free length during the measurement, mm (`None`: the database's).
    pub free_length_mm: Option<f64>,
}

impl Measurement {
    /// The measurement as a database entry (no centerline, no tip angle).
    pub fn to_entry(&self) -> Entry {
        Entry {
            family: self.family,
            actuation: self.actuation.clone(),
            class: self.class,
            tda_deg: self.tda_deg,
            tip_angle_deg: f64::NAN,
            centerline_mm: Vec::new(),
            provenance: Provenance::Measured,
        }
    }

    /// Moves phantom-frame poses into the base frame of a robot clamped at `base_mm` with
    /// heading `heading_deg` (the field and magnet directions rotate with it).
    pub fn into_base_frame(mut self, base_mm: [f64; 2], heading_deg: f64) -> Measurement {
        let r = Rotation2::new(-heading_deg.to_radians());
        for m in &mut self.actuation.magnets {
            let p = r * (Point2::from(m.position_mm) - Point2::from(base_mm));
            m.position_mm = [p.x, p.y];
            m.direction_deg = normalise_deg(m.direction_deg - heading_deg);
        }
        let b = r * Vector2::from(self.actuation.em_field_mt);
        self.actuation.em_field_mt = [b.x, b.y];
        self
    }
}

/// A measurement file that cannot be used: where, what and the fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}, line {line}, column `{column}`: {problem}; {fix}")]
pub struct ImportError {
    /// The file.
    pub origin: String,
    /// 1-based line (1 = header).
    pub line: usize,
    /// The column at fault.
    pub column: String,
    /// What is wrong.
    pub problem: String,
    /// How to fix it.
    pub fix: String,
}

const REQUIRED: [&str; 5] = ["family", "em_bx_mT", "em_by_mT", "tda_deg", "shape_class"];
const MAGNET: [&str; 6] = [
    "m1_x_mm",
    "m1_y_mm",
    "m1_direction_deg",
    "m2_x_mm",
    "m2_y_mm",
    "m2_direction_deg",
];
const OPTIONAL: [&str; 1] = ["free_length_mm"];

/// Reads a measurement CSV file.
pub fn read_measurements(path: &Path) -> Result<Vec<Measurement>, ImportError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ImportError {
        origin: origin.clone(),
        line: 0,
        column: String::new(),
        problem: format!("cannot read the file ({e})"),
        fix: "give the path of a readable CSV file".into(),
    })?;
    parse_measurements(&text, &origin)
}

/// Parses measurement CSV text; `origin` names it in errors.
///
/// ```
/// use magplan::database::{Family, parse_measurements};
/// let csv = "family,m1_x_mm,m1_y_mm,m1_direction_deg,em_bx_mT,em_by_mT,tda_deg,shape_class\n\
///            one-magnet-pull,20,-15,-90,0,0,-12.5,3\n";
/// let m = parse_measurements(csv, "rig.csv").unwrap();
/// assert_eq!(m[0].family, Family::OneMagnetPull);
/// assert_eq!(m[0].actuation.magnets[0].position_mm, [20.0, -15.0]);
/// ```
pub fn parse_measurements(text: &str, origin: &str) -> Result<Vec<Measurement>, ImportError> {
    let err = Blame { origin };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| {
            err.at(
                1,
                "",
                format!("cannot read the header ({e})"),
                "start with the header line",
            )
        })?
        .clone();
    check_header(&headers, &err)?;
    let mut out = Vec::new();
    for (k, record) in reader.records().enumerate() {
        let line = k + 2;
        let record = record.map_err(|e| {
            err.at(
                line,
                "",
                format!("is not a CSV row ({e})"),
                "give one value per header column",
            )
        })?;
        let row = Row {
            headers: &headers,
            record: &record,
            line,
            err: &err,
        };
        out.push(row.measurement()?);
    }
    if out.is_empty() {
        return Err(err.at(
            1,
            "",
            "has no measurements".into(),
            "add one row per measured condition",
        ));
    }
    Ok(out)
}

/// Builds the [`ImportError`]s of one file.
struct Blame<'a> {
    origin: &'a str,
}

impl Blame<'_> {
    fn at(&self, line: usize, column: &str, problem: String, fix: &str) -> ImportError {
        ImportError {
            origin: self.origin.to_string(),
            line,
            column: column.to_string(),
            problem,
            fix: fix.to_string(),
        }
    }
}

/// Every column known, every required one present.
fn check_header(headers: &csv::StringRecord, err: &Blame) -> Result<(), ImportError> {
    for h in headers.iter() {
        if !REQUIRED.contains(&h) && !MAGNET.contains(&h) && !OPTIONAL.contains(&h) {
            return Err(err.at(
                1,
                h,
                "is not a known column".into(),
                "use the columns family, m1_x_mm, m1_y_mm, m1_direction_deg, m2_x_mm, m2_y_mm, m2_direction_deg, em_bx_mT, em_by_mT, tda_deg, shape_class, free_length_mm",
            ));
        }
    }
    for r in REQUIRED {
        if !headers.iter().any(|h| h == r) {
            return Err(err.at(1, r, "is missing".into(), "add the column to the header"));
        }
    }
    Ok(())
}

/// One data row of the CSV, read cell by cell with errors that name its line and column.
struct Row<'a> {
    headers: &'a csv::StringRecord,
    record: &'a csv::StringRecord,
    line: usize,
    err: &'a Blame<'a>,
}

impl Row<'_> {
    fn fail(&self, column: &str, problem: String, fix: &str) -> ImportError {
        self.err.at(self.line, column, problem, fix)
    }

    /// The cell under `name`, empty where the column or the cell is absent.
    fn cell(&self, name: &str) -> &str {
        self.headers
            .iter()
            .position(|h| h == name)
            .and_then(|i| self.record.get(i))
            .unwrap_or("")
    }

    /// The finite number under `name`, `None` where the cell is empty.
    fn number(&self, name: &str) -> Result<Option<f64>, ImportError> {
        let s = self.cell(name);
        if s.is_empty() {
            return Ok(None);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(self.fail(
                name,
                format!("`{s}` is not a finite number"),
                "write a number like 12.5",
            )),
        }
    }

    /// The number under `name`, which must be given.
    fn needed(&self, name: &str) -> Result<f64, ImportError> {
        self.number(name)?
            .ok_or_else(|| self.fail(name, "is empty".into(), "give a value"))
    }

    fn measurement(&self) -> Result<Measurement, ImportError> {
        let family = self.family()?;
        let magnets = self.magnets(family)?;
        let tda_deg = self.needed("tda_deg")?;
        if !(-180.0..=180.0).contains(&tda_deg) {
            return Err(self.fail(
                "tda_deg",
                format!("{tda_deg} is outside [-180, 180]"),
                "give the TDA in degrees",
            ));
        }
        let class = self.class()?;
        let free_length_mm = self.number("free_length_mm")?;
        if let Some(l) = free_length_mm
            && l <= 0.0
        {
            return Err(self.fail(
                "free_length_mm",
                format!("{l} is not a length"),
                "give a positive free length in mm",
            ));
        }
        Ok(Measurement {
            line: self.line,
            family,
            actuation: Actuation {
                magnets,
                em_field_mt: [self.needed("em_bx_mT")?, self.needed("em_by_mT")?],
            },
            tda_deg,
            class,
            free_length_mm,
        })
    }

    fn family(&self) -> Result<Family, ImportError> {
        Family::from_name(self.cell("family")).ok_or_else(|| {
            self.fail(
                "family",
                format!("`{}` is not a family", self.cell("family")),
                "use one of one-magnet-pull, one-magnet-push, push-pull, pull-pull, push-push, hybrid-em0, hybrid-em90, em-only",
            )
        })
    }

    /// The magnets given (each wholly or not at all), as many as `family` has.
    fn magnets(&self, family: Family) -> Result<Vec<MagnetPose>, ImportError> {
        let mut magnets = Vec::new();
        for slot in 1..=2 {
            let names = [
                format!("m{slot}_x_mm"),
                format!("m{slot}_y_mm"),
                format!("m{slot}_direction_deg"),
            ];
            let values = [
                self.number(&names[0])?,
                self.number(&names[1])?,
                self.number(&names[2])?,
            ];
            match values {
                [Some(x), Some(y), Some(d)] => magnets.push(MagnetPose {
                    position_mm: [x, y],
                    direction_deg: normalise_deg(d),
                }),
                [None, None, None] => {}
                _ => {
                    let missing = names
                        .iter()
                        .zip(&values)
                        .find(|(_, v)| v.is_none())
                        .map(|(n, _)| n.clone());
                    return Err(self.fail(
                        &missing.unwrap_or_default(),
                        format!("magnet {slot} is given in part"),
                        "give x, y and direction of the magnet, or leave all three empty",
                    ));
                }
            }
        }
        if magnets.len() != family.magnet_count() {
            return Err(self.fail(
                "family",
                format!(
                    "`{family}` has {} magnet(s) but the row gives {}",
                    family.magnet_count(),
                    magnets.len()
                ),
                "fill the m1_/m2_ columns for exactly the family's magnets",
            ));
        }
        Ok(magnets)
    }

    fn class(&self) -> Result<u8, ImportError> {
        let class = self.cell("shape_class");
        match class.parse::<u8>() {
            Ok(c @ 1..=10) => Ok(c),
            _ => Err(self.fail(
                "shape_class",
                format!("`{class}` is not a class"),
                "give the body-shape class, 1 to 10",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "family,m1_x_mm,m1_y_mm,m1_direction_deg,m2_x_mm,m2_y_mm,m2_direction_deg,em_bx_mT,em_by_mT,tda_deg,shape_class,free_length_mm";

    #[test]
    fn reads_every_family_shape() {
        let csv = format!(
            "{HEADER}\nem-only,,,,,,,5,0,0.0,1,\npush-pull,-5,10,-90,20,-15,-90,0,0,-30.5,7,30\nhybrid-em90,20,-20,270,,,,0,1,18.2,2,\n"
        );
        let m = parse_measurements(&csv, "rig.csv").unwrap();
        assert_eq!(m.len(), 3);
        assert_eq!(m[1].actuation.magnets.len(), 2);
        assert_eq!(m[1].free_length_mm, Some(30.0));
        assert_eq!(m[2].actuation.magnets[0].direction_deg, -90.0);
        assert_eq!(m[2].line, 4);
        let e = m[1].to_entry();
        assert_eq!((e.class, e.provenance), (7, Provenance::Measured));
    }

    #[test]
    fn errors_name_line_and_column() {
        let cases = [
            (
                format!("{HEADER}\nem-only,,,,,,,x,0,0,1,\n"),
                "line 2, column `em_bx_mT`",
            ),
            (
                format!("{HEADER}\nem-only,1,2,,,,,0,0,0,1,\n"),
                "column `m1_direction_deg`",
            ),
            (
                format!("{HEADER}\none-magnet-pull,,,,,,,0,0,0,1,\n"),
                "has 1 magnet(s) but the row gives 0",
            ),
            (
                format!("{HEADER}\nem-only,,,,,,,0,0,0,11,\n"),
                "column `shape_class`",
            ),
            (
                format!("{HEADER}\nthree-magnets,,,,,,,0,0,0,1,\n"),
                "is not a family",
            ),
            (
                "family,tda_deg\nem-only,1\n".to_string(),
                "column `em_bx_mT`: is missing",
            ),
            (
                format!("{HEADER},colour\n"),
                "column `colour`: is not a known column",
            ),
            (format!("{HEADER}\n"), "has no measurements"),
        ];
        for (csv, want) in cases {
            let e = parse_measurements(&csv, "rig.csv").unwrap_err().to_string();
            assert!(e.contains(want), "{e} (wanted {want})");
            assert!(e.starts_with("rig.csv"), "{e}");
        }
    }

    #[test]
    fn phantom_frame_poses_move_into_the_base_frame() {
        let csv = format!("{HEADER}\nhybrid-em0,10,20,90,,,,0,2,5,2,\n");
        let m = parse_measurements(&csv, "rig.csv").unwrap().remove(0);
        // Robot clamped at (10, 0) heading +y: the magnet 20 mm ahead, pointing forward.
        let b = m.into_base_frame([10.0, 0.0], 90.0);
        let p = b.actuation.magnets[0].position_mm;
        assert!((p[0] - 20.0).abs() < 1e-12 && p[1].abs() < 1e-12);
        assert_eq!(b.actuation.magnets[0].direction_deg, 0.0);
        let f = b.actuation.em_field_mt;
        assert!((f[0] - 2.0).abs() < 1e-12 && f[1].abs() < 1e-12);
    }
}
