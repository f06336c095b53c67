//! Phase diagrams (the seed's Fig. 5/6): the body-shape class by the position of the moving
//! magnet, with the TDA as a second panel.
//!
//! For two-magnet families the first magnet stays at one position (as in the seed, where
//! one arm was fixed and the other swept); for hybrid families the electromagnet magnitude
//! is fixed. Cells are the grid positions; light grey cells are positions the sweep kept
//! out (too close to the robot, or no stable converged equilibrium).

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_hollow_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

use super::entry::{Entry, Family, Provenance};
use super::store::Database;

/// What slice of the database to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSettings {
    /// The family.
    pub family: Family,
    /// Electromagnet magnitude of the slice, mT (hybrid families; default 0 elsewhere).
    pub em_mt: f64,
    /// Position of the first (fixed) magnet, mm, for two-magnet families; `None` picks the
    /// one nearest the seed's fixed arm, (0, ±10) mm from the base.
    pub fixed_mm: Option<[f64; 2]>,
    /// Cell size, px.
    pub cell_px: u32,
}

impl Default for PhaseSettings {
    fn default() -> Self {
        Self {
            family: Family::OneMagnetPull,
            em_mt: 0.0,
            fixed_mm: None,
            cell_px: 28,
        }
    }
}

/// A slice of the database on the moving magnet's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseMap {
    /// The family drawn.
    pub family: Family,
    /// Grid x of the moving magnet, mm, ascending.
    pub xs_mm: Vec<f64>,
    /// Grid y, mm, ascending.
    pub ys_mm: Vec<f64>,
    /// (class, TDA in degrees) per cell, row-major from the lowest y; `None` = kept out.
    pub cells: Vec<Option<(u8, f64)>>,
    /// The fixed first magnet, mm (two-magnet families).
    pub fixed_mm: Option<[f64; 2]>,
    /// Free length, mm (drawn as the straight robot).
    pub free_length_mm: f64,
}

/// Why a phase diagram cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhaseError {
    /// The database has no simulated entries of the family.
    #[error(
        "the database has no simulated `{0}` entries; build it with a --strategy that sweeps that family, or pick another --family"
    )]
    NoEntries(Family),
    /// No entries match the electromagnet magnitude or fixed magnet asked for.
    #[error("no `{family}` entries at {what}; {hint}")]
    EmptySlice {
        /// The family.
        family: Family,
        /// The slice asked for.
        what: String,
        /// What exists.
        hint: String,
    },
}

const SAME: f64 = 1e-6;

/// The slice of `db` that `settings` asks for.
pub fn phase_map(db: &Database, settings: &PhaseSettings) -> Result<PhaseMap, PhaseError> {
    let family = settings.family;
    let of: Vec<&Entry> = db
        .entries
        .iter()
        .filter(|e| e.family == family && e.provenance != Provenance::Measured)
        .filter(|e| !e.actuation.magnets.is_empty())
        .collect();
    if of.is_empty() {
        return Err(PhaseError::NoEntries(family));
    }
    let em = |e: &Entry| e.actuation.em_field_mt[0].hypot(e.actuation.em_field_mt[1]);
    let mut slice: Vec<&Entry> = of
        .iter()
        .copied()
        .filter(|e| (em(e) - settings.em_mt).abs() < 1e-6)
        .collect();
    if slice.is_empty() {
        let mut have: Vec<f64> = of.iter().map(|e| em(e)).collect();
        have.sort_by(f64::total_cmp);
        have.dedup_by(|a, b| (*a - *b).abs() < SAME);
        return Err(PhaseError::EmptySlice {
            family,
            what: format!("{} mT", settings.em_mt),
            hint: format!("the database has {have:?} mT; pass one with --em-mT"),
        });
    }
    let mut fixed_mm = None;
    if family.magnet_count() == 2 {
        // Fixed positions of the swept (not mirrored) side, as the seed drew them.
        let firsts: Vec<[f64; 2]> = slice
            .iter()
            .filter(|e| e.provenance == Provenance::Simulated)
            .map(|e| e.actuation.magnets[0].position_mm)
            .collect();
        let want = settings.fixed_mm;
        let pick = match want {
            Some(p) => firsts
                .iter()
                .copied()
                .find(|q| (q[0] - p[0]).abs() < SAME && (q[1] - p[1]).abs() < SAME),
            None => firsts.iter().copied().min_by(|a, b| {
                let d = |q: &[f64; 2]| q[0].hypot(q[1].abs() - 10.0);
                d(a).total_cmp(&d(b))
                    .then(a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal))
            }),
        };
        let Some(f) = pick else {
            return Err(PhaseError::EmptySlice {
                family,
                what: format!("first magnet at {want:?} mm"),
                hint: "pass a grid position of the first magnet with --fixed X,Y".into(),
            });
        };
        slice.retain(|e| {
            let q = e.actuation.magnets[0].position_mm;
            (q[0] - f[0]).abs() < SAME && (q[1] - f[1]).abs() < SAME
        });
        fixed_mm = Some(f);
    }
    let moving = |e: &Entry| {
        *e.actuation
            .magnets
            .last()
            .map(|m| &m.position_mm)
            .expect("has a magnet")
    };
    // A uniform axis over the positions present (rows without any, such as y = 0 on the
    // robot's axis, stay as blank rows so the drawing keeps its scale).
    let grid = |coord: usize| {
        let mut v: Vec<f64> = of.iter().map(|e| moving(e)[coord]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < SAME);
        let step = v
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        if v.len() < 2 || !step.is_finite() {
            return v;
        }
        let n = ((v[v.len() - 1] - v[0]) / step).round() as usize + 1;
        (0..n).map(|i| v[0] + step * i as f64).collect::<Vec<f64>>()
    };
    let (xs_mm, ys_mm) = (grid(0), grid(1));
    let find = |v: &[f64], x: f64| v.iter().position(|g| (g - x).abs() < SAME);
    let mut cells = vec![None; xs_mm.len() * ys_mm.len()];
    for e in slice {
        let p = moving(e);
        if let (Some(i), Some(j)) = (find(&xs_mm, p[0]), find(&ys_mm, p[1])) {
            cells[j * xs_mm.len() + i] = Some((e.class, e.tda_deg));
        }
    }
    Ok(PhaseMap {
        family,
        xs_mm,
        ys_mm,
        cells,
        fixed_mm,
        free_length_mm: db.header.model.free_length_mm,
    })
}

/// Colour of a body-shape class (a 10-colour qualitative palette).
pub fn class_color(class: u8) -> Rgb<u8> {
    const PALETTE: [[u8; 3]; 10] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ];
    Rgb(PALETTE[usize::from(class.clamp(1, 10) - 1)])
}

/// Diverging colour of a TDA: blue (−max) through white (0) to red (+max).
pub fn tda_color(tda_deg: f64, max_abs_deg: f64) -> Rgb<u8> {
    let t = (tda_deg / max_abs_deg.max(1e-9)).clamp(-1.0, 1.0);
    let fade = |c: f64| (255.0 - (255.0 - c) * t.abs()).round() as u8;
    if t >= 0.0 {
        Rgb([fade(178.0), fade(24.0), fade(43.0)])
    } else {
        Rgb([fade(33.0), fade(102.0), fade(172.0)])
    }
}

const MARGIN: u32 = 36;
const LEGEND: u32 = 64;
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
/// Cells the sweep kept out (or never tried).
pub const KEPT_OUT: Rgb<u8> = Rgb([236, 236, 236]);

/// Draws the map: class panel (number in each cell) on the left, TDA panel on the right,
/// the straight robot and the fixed magnet over both, a class legend and a TDA scale below.
pub fn render_phase(map: &PhaseMap, cell_px: u32) -> RgbImage {
    let (nx, ny) = (map.xs_mm.len() as u32, map.ys_mm.len() as u32);
    let (pw, ph) = (nx * cell_px, ny * cell_px);
    let width = 3 * MARGIN + 2 * pw;
    let height = 2 * MARGIN + ph + LEGEND;
    let mut img = RgbImage::from_pixel(width, height, Rgb([255, 255, 255]));
    let max_tda = map
        .cells
        .iter()
        .flatten()
        .map(|c| c.1.abs())
        .fold(1.0, f64::max);
    let digit_scale = (cell_px / 10).max(1);
    for (panel, x0) in [(0, MARGIN), (1, 2 * MARGIN + pw)] {
        for j in 0..ny {
            for i in 0..nx {
                // Row 0 of the image is the highest y.
                let (cx, cy) = (x0 + i * cell_px, MARGIN + (ny - 1 - j) * cell_px);
                let rect = Rect::at(cx as i32, cy as i32).of_size(cell_px, cell_px);
                if let Some((class, tda)) = map.cells[(j * nx + i) as usize] {
                    let color = if panel == 0 {
                        class_color(class)
                    } else {
                        tda_color(tda, max_tda)
                    };
                    draw_filled_rect_mut(&mut img, rect, color);
                    if panel == 0 {
                        let text = class.to_string();
                        let (tw, th) = text_size(&text, digit_scale);
                        draw_number(
                            &mut img,
                            &text,
                            (cx + (cell_px - tw) / 2) as i32,
                            (cy + (cell_px - th) / 2) as i32,
                            digit_scale,
                            Rgb([255, 255, 255]),
                        );
                    }
                } else {
                    draw_filled_rect_mut(&mut img, rect, KEPT_OUT);
                }
                draw_hollow_rect_mut(&mut img, rect, Rgb([200, 200, 200]));
            }
        }
        let px = |x_mm: f64, y_mm: f64| {
            let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
            let (sx, sy) = (step(&map.xs_mm), step(&map.ys_mm));
            let u = x0 as f64 + ((x_mm - map.xs_mm[0]) / sx + 0.5) * cell_px as f64;
            let v = (MARGIN + ph) as f64 - ((y_mm - map.ys_mm[0]) / sy + 0.5) * cell_px as f64;
            (u as f32, v as f32)
        };
        // The straight free part, base at the origin.
        let (a, b) = (px(0.0, 0.0), px(map.free_length_mm, 0.0));
        for d in -1..=1 {
            let d = d as f32;
            draw_line_segment_mut(&mut img, (a.0, a.1 + d), (b.0, b.1 + d), BLACK);
        }
        if let Some(f) = map.fixed_mm {
            let (u, v) = px(f[0], f[1]);
            let r = Rect::at(u as i32 - 5, v as i32 - 5).of_size(11, 11);
            draw_filled_rect_mut(&mut img, r, BLACK);
        }
        draw_hollow_rect_mut(
            &mut img,
            Rect::at(x0 as i32, MARGIN as i32).of_size(pw, ph),
            BLACK,
        );
        // Axis labels: the grid's end values, mm.
        let s = 2;
        let label = |v: f64| format!("{}", v.round() as i64);
        let ylab = (MARGIN + ph + 4) as i32;
        draw_number(&mut img, &label(map.xs_mm[0]), x0 as i32, ylab, s, BLACK);
        let last = label(*map.xs_mm.last().expect("grid"));
        let (tw, _) = text_size(&last, s);
        draw_number(&mut img, &last, (x0 + pw - tw) as i32, ylab, s, BLACK);
        let top = label(*map.ys_mm.last().expect("grid"));
        draw_number(&mut img, &top, x0 as i32, (MARGIN - 14) as i32, s, BLACK);
    }
    // Legend: the ten classes, then the TDA scale with its end values.
    let ly = (2 * MARGIN + ph) as i32;
    for c in 1..=10u8 {
        let x = MARGIN as i32 + (i32::from(c) - 1) * 34;
        draw_filled_rect_mut(&mut img, Rect::at(x, ly).of_size(30, 22), class_color(c));
        let t = c.to_string();
        let (tw, th) = text_size(&t, 2);
        draw_number(
            &mut img,
            &t,
            x + (30 - tw as i32) / 2,
            ly + (22 - th as i32) / 2,
            2,
            Rgb([255, 255, 255]),
        );
    }
    let bar_x = (2 * MARGIN + pw) as i32;
    let bar_w = pw.max(100) as i32;
    for k in 0..bar_w {
        let t = (2.0 * k as f64 / (bar_w - 1).max(1) as f64 - 1.0) * max_tda;
        let col = tda_color(t, max_tda);
        draw_filled_rect_mut(&mut img, Rect::at(bar_x + k, ly).of_size(1, 22), col);
    }
    let m = format!("{}", max_tda.round() as i64);
    draw_number(&mut img, &format!("-{m}"), bar_x, ly + 26, 2, BLACK);
    let (tw, _) = text_size(&m, 2);
    draw_number(&mut img, &m, bar_x + bar_w - tw as i32, ly + 26, 2, BLACK);
    img
}

/// 3×5 bitmaps of 0-9 and '-', one row per `u8` (bit 2 = left column). Drawn by hand so
/// the diagram needs no font file.
const GLYPHS: [[u8; 5]; 11] = [
    [7, 5, 5, 5, 7],
    [2, 6, 2, 2, 7],
    [7, 1, 7, 4, 7],
    [7, 1, 7, 1, 7],
    [5, 5, 7, 1, 1],
    [7, 4, 7, 1, 7],
    [7, 4, 7, 5, 7],
    [7, 1, 1, 1, 1],
    [7, 5, 7, 5, 7],
    [7, 5, 7, 1, 7],
    [0, 0, 7, 0, 0],
];

fn text_size(text: &str, scale: u32) -> (u32, u32) {
    let n = text.chars().count() as u32;
    ((4 * n).saturating_sub(1) * scale, 5 * scale)
}

/// Draws digits and minus signs with their top-left corner at (x, y).
fn draw_number(img: &mut RgbImage, text: &str, x: i32, y: i32, scale: u32, color: Rgb<u8>) {
    for (k, ch) in text.chars().enumerate() {
        let glyph = match ch {
            '0'..='9' => GLYPHS[(ch as u8 - b'0') as usize],
            '-' => GLYPHS[10],
            _ => continue,
        };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    let r = Rect::at(
                        x + (k as i32 * 4 + col) * scale as i32,
                        y + row as i32 * scale as i32,
                    )
                    .of_size(scale, scale);
                    draw_filled_rect_mut(img, r, color);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::entry::{Actuation, MagnetPose};

    fn entry(x: f64, y: f64, class: u8, tda: f64) -> Entry {
        Entry {
            family: Family::OneMagnetPull,
            actuation: Actuation {
                magnets: vec![MagnetPose {
                    position_mm: [x, y],
                    direction_deg: -90.0,
                }],
                em_field_mt: [0.0, 0.0],
            },
            class,
            tda_deg: tda,
            tip_angle_deg: 0.0,
            centerline_mm: vec![],
            provenance: Provenance::Simulated,
        }
    }

    #[test]
    fn cells_sit_at_their_grid_positions_and_are_drawn_in_their_colours() {
        let mut db = crate::database::store::tests::sample();
        db.entries = vec![
            entry(0.0, -10.0, 2, 20.0),
            entry(5.0, -10.0, 3, -5.0),
            entry(5.0, -15.0, 4, 60.0),
        ];
        let map = phase_map(&db, &PhaseSettings::default()).unwrap();
        assert_eq!(map.xs_mm, vec![0.0, 5.0]);
        assert_eq!(map.ys_mm, vec![-15.0, -10.0]);
        assert_eq!(
            map.cells,
            vec![None, Some((4, 60.0)), Some((2, 20.0)), Some((3, -5.0))]
        );
        let img = render_phase(&map, 28);
        // Top-left cell (x = 0, y = −10) is class 2; sample a corner pixel away from the digit.
        assert_eq!(*img.get_pixel(MARGIN + 3, MARGIN + 3), class_color(2));
        // Bottom-left (x = 0, y = −15) was kept out.
        assert_eq!(*img.get_pixel(MARGIN + 3, MARGIN + 28 + 3), KEPT_OUT);
        // The TDA panel's bottom-right is the strongest positive TDA: full red.
        let tda_x = 2 * MARGIN + 2 * 28;
        assert_eq!(
            *img.get_pixel(tda_x + 28 + 3, MARGIN + 28 + 3),
            tda_color(60.0, 60.0)
        );
        let hybrid = PhaseSettings {
            family: Family::HybridEm0,
            ..PhaseSettings::default()
        };
        assert!(matches!(
            phase_map(&db, &hybrid),
            Err(PhaseError::NoEntries(_))
        ));
        let strong = PhaseSettings {
            em_mt: 3.0,
            ..PhaseSettings::default()
        };
        let err = phase_map(&db, &strong).unwrap_err().to_string();
        assert!(err.contains("[0.0] mT"), "{err}");
    }

    #[test]
    fn tda_colours_diverge_from_white() {
        assert_eq!(tda_color(0.0, 10.0), Rgb([255, 255, 255]));
        assert_eq!(tda_color(10.0, 10.0), Rgb([178, 24, 43]));
        assert_eq!(tda_color(-20.0, 10.0), Rgb([33, 102, 172]));
    }
}
