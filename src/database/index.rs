//! Queries the planner needs: entries of a class within a TDA range, and the entries whose
//! shape is nearest a wanted free-part centerline.
//!
//! Shape distance: the RMS over the stored points (all but the base, which every entry
//! shares) of the distance between corresponding arc-length points, mm. The nearest
//! search uses a k-d tree ([kiddo]'s immutable tree, a maintained and benchmarked
//! implementation) over a 9-D descriptor: the projection of a shape's 40 coordinates
//! onto the 8 principal directions of the indexed shapes, and the norm of what is left.
//! The projection is orthonormal and |‖r_a‖ − ‖r_b‖| ≤ ‖r_a − r_b‖ for the residuals, so
//! descriptor distance never exceeds the full one and the search is *exact*: it
//! fetches candidates in descriptor order, ranks them by the full distance, and widens
//! until no unfetched entry can beat the k-th best. Body shapes are smooth, so 8
//! principal directions hold nearly all their variation and few candidates are needed.

use std::num::NonZero;
use std::ops::RangeInclusive;

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use nalgebra::{DMatrix, Point2, Rotation2, SymmetricEigen};

use super::entry::{CENTERLINE_POINTS, Entry, resample_m};

/// Dimension of the shape descriptor: 8 principal components and the residual norm.
pub const DESCRIPTOR_DIM: usize = PRINCIPAL + 1;

/// Principal directions kept.
const PRINCIPAL: usize = 8;

/// Coordinates of a stored shape without its base point.
const COORDS: usize = 2 * (CENTERLINE_POINTS - 1);

/// Entries sampled (every `PCA_STRIDE`-th) to find the principal directions.
const PCA_STRIDE: usize = 8;

/// Mean shape and orthonormal principal directions (rows) of the indexed shapes.
struct Projection {
    mean: [f64; COORDS],
    basis: [[f64; COORDS]; PRINCIPAL],
}

impl Projection {
    /// Principal directions of `shapes` (identity-like axes when there are too few).
    fn fit(shapes: &[[[f64; 2]; CENTERLINE_POINTS - 1]]) -> Projection {
        let sample: Vec<&[[f64; 2]; CENTERLINE_POINTS - 1]> =
            shapes.iter().step_by(PCA_STRIDE).collect();
        let mut mean = [0.0; COORDS];
        for s in &sample {
            for (m, v) in mean.iter_mut().zip(s.as_flattened()) {
                *m += v / sample.len() as f64;
            }
        }
        let mut cov = DMatrix::<f64>::zeros(COORDS, COORDS);
        for s in &sample {
            let d: Vec<f64> = s
                .as_flattened()
                .iter()
                .zip(&mean)
                .map(|(v, m)| v - m)
                .collect();
            for i in 0..COORDS {
                for j in i..COORDS {
                    cov[(i, j)] += d[i] * d[j];
                }
            }
        }
        for i in 0..COORDS {
            for j in 0..i {
                cov[(i, j)] = cov[(j, i)];
            }
        }
        let eig = SymmetricEigen::new(cov);
        let mut order: Vec<usize> = (0..COORDS).collect();
        order.sort_by(|&a, &b| {
            eig.eigenvalues[b]
                .total_cmp(&eig.eigenvalues[a])
                .then(a.cmp(&b))
        });
        let mut basis = [[0.0; COORDS]; PRINCIPAL];
        for (row, &k) in basis.iter_mut().zip(&order) {
            for (b, v) in row.iter_mut().zip(eig.eigenvectors.column(k).iter()) {
                *b = *v;
            }
        }
        Projection { mean, basis }
    }

    fn descriptor(&self, points: &[[f64; 2]; CENTERLINE_POINTS - 1]) -> [f64; DESCRIPTOR_DIM] {
        let flat = points.as_flattened();
        let mut d = [0.0; DESCRIPTOR_DIM];
        let total: f64 = flat
            .iter()
            .zip(&self.mean)
            .map(|(v, m)| (v - m).powi(2))
            .sum();
        for (out, row) in d.iter_mut().zip(&self.basis) {
            *out = row
                .iter()
                .zip(flat.iter().zip(&self.mean))
                .map(|(b, (v, m))| b * (v - m))
                .sum();
        }
        let in_plane: f64 = d[..PRINCIPAL].iter().map(|c| c * c).sum();
        d[PRINCIPAL] = (total - in_plane).max(0.0).sqrt();
        d
    }
}

/// A query answer: an entry and its shape distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Index of the entry in the database.
    pub entry: usize,
    /// RMS point distance to the wanted shape, mm.
    pub rms_mm: f64,
}

/// The query structures over a database's entries (built once, then read-only).
pub struct ShapeIndex {
    projection: Projection,
    tree: ImmutableKdTree<f64, u32, DESCRIPTOR_DIM, 32>,
    /// Entry index of each tree item.
    items: Vec<u32>,
    /// Stored points (without the base) of each tree item, mm.
    shapes: Vec<[[f64; 2]; CENTERLINE_POINTS - 1]>,
    /// Per class 1..=10: (TDA, entry), sorted by TDA.
    by_class: Vec<Vec<(f64, u32)>>,
}

impl ShapeIndex {
    /// Indexes the entries. Entries without a full centerline (measurements) are found by
    /// class and TDA but not by shape.
    pub fn new(entries: &[Entry]) -> ShapeIndex {
        let mut by_class = vec![Vec::new(); 10];
        let mut items = Vec::new();
        let mut shapes = Vec::new();
        for (i, e) in entries.iter().enumerate() {
            if (1..=10).contains(&e.class) && e.tda_deg.is_finite() {
                by_class[usize::from(e.class - 1)].push((e.tda_deg, i as u32));
            }
            if e.centerline_mm.len() == CENTERLINE_POINTS {
                let mut pts = [[0.0; 2]; CENTERLINE_POINTS - 1];
                for (p, q) in pts.iter_mut().zip(&e.centerline_mm[1..]) {
                    *p = [f64::from(q[0]), f64::from(q[1])];
                }
                shapes.push(pts);
                items.push(i as u32);
            }
        }
        for list in &mut by_class {
            list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        let projection = Projection::fit(&shapes);
        let descriptors: Vec<[f64; DESCRIPTOR_DIM]> =
            shapes.iter().map(|s| projection.descriptor(s)).collect();
        ShapeIndex {
            projection,
            tree: ImmutableKdTree::new_from_slice(&descriptors),
            items,
            shapes,
            by_class,
        }
    }

    /// Entries of `class` (1-10) whose TDA lies in `tda_deg`, in increasing TDA.
    ///
    /// ```
    /// # use magplan::database::*;
    /// let e = |class, tda_deg| Entry { family: Family::EmOnly, actuation: Actuation {
    ///     magnets: vec![], em_field_mt: [0.0, 0.0] }, class, tda_deg, tip_angle_deg: 0.0,
    ///     centerline_mm: vec![], provenance: Provenance::Simulated };
    /// let index = ShapeIndex::new(&[e(2, 10.0), e(2, 30.0), e(3, 20.0), e(2, 20.0)]);
    /// assert_eq!(index.by_class(2, 15.0..=35.0), vec![3, 1]);
    /// ```
    pub fn by_class(&self, class: u8, tda_deg: RangeInclusive<f64>) -> Vec<usize> {
        let Some(list) = class
            .checked_sub(1)
            .and_then(|c| self.by_class.get(usize::from(c)))
        else {
            return Vec::new();
        };
        let lo = list.partition_point(|(t, _)| *t < *tda_deg.start());
        let hi = list.partition_point(|(t, _)| *t <= *tda_deg.end());
        list[lo..hi.max(lo)]
            .iter()
            .map(|(_, i)| *i as usize)
            .collect()
    }

    /// How many entries can be found by shape.
    pub fn shape_count(&self) -> usize {
        self.items.len()
    }

    /// The `k` entries whose shape is nearest `centerline` (m, any frame, base first, with
    /// the base tangent at `base_heading_rad`), nearest first. The wanted centerline is
    /// moved to the base frame and resampled by arc fraction like the stored ones.
    pub fn nearest(
        &self,
        centerline: &[Point2<f64>],
        base_heading_rad: f64,
        k: usize,
    ) -> Vec<Neighbour> {
        if centerline.len() < 2 || k == 0 || self.items.is_empty() {
            return Vec::new();
        }
        let to_base = Rotation2::new(-base_heading_rad);
        let local: Vec<Point2<f64>> = centerline
            .iter()
            .map(|p| Point2::from(to_base * (p - centerline[0]) * 1e3))
            .collect();
        let sampled = resample_m(&local, CENTERLINE_POINTS);
        let mut wanted = [[0.0; 2]; CENTERLINE_POINTS - 1];
        for (w, p) in wanted.iter_mut().zip(&sampled[1..]) {
            *w = [p.x, p.y];
        }
        self.nearest_sampled(&wanted, k)
    }

    /// [`ShapeIndex::nearest`] for a shape already sampled at the stored points (mm).
    fn nearest_sampled(
        &self,
        wanted: &[[f64; 2]; CENTERLINE_POINTS - 1],
        k: usize,
    ) -> Vec<Neighbour> {
        let query = self.projection.descriptor(wanted);
        let k = k.min(self.items.len());
        let n_points = (CENTERLINE_POINTS - 1) as f64;
        let mut fetch = (8 * k).max(64);
        loop {
            let fetch_n = fetch.min(self.items.len());
            let found = self
                .tree
                .nearest_n::<SquaredEuclidean>(&query, NonZero::new(fetch_n).expect("k ≥ 1"));
            let mut ranked: Vec<Neighbour> = found
                .iter()
                .map(|nb| {
                    let item = nb.item as usize;
                    Neighbour {
                        entry: self.items[item] as usize,
                        rms_mm: rms(&self.shapes[item], wanted),
                    }
                })
                .collect();
            ranked.sort_by(|a, b| a.rms_mm.total_cmp(&b.rms_mm).then(a.entry.cmp(&b.entry)));
            ranked.truncate(k);
            // Any entry not fetched has descriptor distance ≥ the last fetched one, and the
            // orthonormal projection only shortens distances, so its RMS is at least
            // sqrt(d²/n): stop when that cannot beat the k-th best.
            let bound = found
                .last()
                .map_or(0.0, |nb| (nb.distance / n_points).sqrt());
            let kth = ranked.last().map_or(f64::INFINITY, |nb| nb.rms_mm);
            if fetch_n == self.items.len() || bound >= kth {
                return ranked;
            }
            fetch *= 4;
        }
    }
}

fn rms(a: &[[f64; 2]; CENTERLINE_POINTS - 1], b: &[[f64; 2]; CENTERLINE_POINTS - 1]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum();
    (sum / (CENTERLINE_POINTS - 1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::entry::{Actuation, Family, Provenance, resample_mm};
    use proptest::prelude::*;

    /// A circular-arc free part of 25 mm with curvature `k` (1/mm) then a kink `bend`.
    fn arc_entry(k: f64, bend: f64) -> Entry {
        let pts: Vec<Point2<f64>> = (0..=100)
            .map(|i| {
                let s = 25.0 * i as f64 / 100.0;
                let kk = if s < 12.5 { k } else { k + bend };
                // Integrate the tangent angle in closed form piecewise.
                let (x, y) = if s < 12.5 || kk == k {
                    arc(k, s)
                } else {
                    let (x0, y0) = arc(k, 12.5);
                    let th0 = k * 12.5;
                    let (dx, dy) = arc(kk, s - 12.5);
                    let (sn, cs) = th0.sin_cos();
                    (x0 + cs * dx - sn * dy, y0 + sn * dx + cs * dy)
                };
                Point2::new(x * 1e-3, y * 1e-3)
            })
            .collect();
        Entry {
            family: Family::EmOnly,
            actuation: Actuation {
                magnets: vec![],
                em_field_mt: [k, bend],
            },
            class: 2,
            tda_deg: k * 1000.0,
            tip_angle_deg: 0.0,
            centerline_mm: resample_mm(&pts, CENTERLINE_POINTS),
            provenance: Provenance::Simulated,
        }
    }

    fn arc(k: f64, s: f64) -> (f64, f64) {
        if k.abs() < 1e-12 {
            (s, 0.0)
        } else {
            ((k * s).sin() / k, (1.0 - (k * s).cos()) / k)
        }
    }

    fn brute(
        entries: &[Entry],
        wanted: &[[f64; 2]; CENTERLINE_POINTS - 1],
        k: usize,
    ) -> Vec<usize> {
        let mut all: Vec<(f64, usize)> = entries
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let mut pts = [[0.0; 2]; CENTERLINE_POINTS - 1];
                for (p, q) in pts.iter_mut().zip(&e.centerline_mm[1..]) {
                    *p = [f64::from(q[0]), f64::from(q[1])];
                }
                (rms(&pts, wanted), i)
            })
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.into_iter().take(k).map(|x| x.1).collect()
    }

    fn library() -> Vec<Entry> {
        let mut v = Vec::new();
        for i in -20..=20 {
            for j in -10..=10 {
                v.push(arc_entry(i as f64 * 0.004, j as f64 * 0.01));
            }
        }
        v
    }

    #[test]
    fn a_stored_shape_is_its_own_nearest_in_any_frame() {
        let entries = library();
        let index = ShapeIndex::new(&entries);
        let target = &entries[300];
        // Move the wanted shape to another base pose: the query undoes it.
        let h = 0.7_f64;
        let rot = Rotation2::new(h);
        let moved: Vec<Point2<f64>> = target
            .centerline_mm
            .iter()
            .map(|p| {
                let q = rot * nalgebra::Vector2::new(f64::from(p[0]), f64::from(p[1])) * 1e-3;
                Point2::new(0.03 + q.x, -0.01 + q.y)
            })
            .collect();
        let found = index.nearest(&moved, h, 3);
        assert_eq!(found[0].entry, 300);
        // Re-sampling the 21-point polyline by its own chords shifts points by < 1 µm.
        assert!(found[0].rms_mm < 2e-3, "{found:?}");
        assert!(found[1].rms_mm > found[0].rms_mm);
    }

    proptest! {
        /// Against the slow reference (a scan ranking every entry by the full distance).
        #[test]
        fn nearest_is_exact(k in 0.0f64..0.08, bend in -0.1f64..0.1, count in 1usize..12) {
            let entries = library();
            let index = ShapeIndex::new(&entries);
            let wanted_entry = arc_entry(k - 0.04, bend);
            let mut wanted = [[0.0; 2]; CENTERLINE_POINTS - 1];
            for (w, p) in wanted.iter_mut().zip(&wanted_entry.centerline_mm[1..]) {
                *w = [f64::from(p[0]), f64::from(p[1])];
            }
            let fast: Vec<usize> = index.nearest_sampled(&wanted, count).iter().map(|n| n.entry).collect();
            prop_assert_eq!(fast, brute(&entries, &wanted, count));
        }
    }

    #[test]
    fn class_and_tda_ranges_are_inclusive_and_sorted() {
        let entries = library();
        let index = ShapeIndex::new(&entries);
        let got = index.by_class(2, -20.0..=-8.0);
        assert!(!got.is_empty());
        let tdas: Vec<f64> = got.iter().map(|&i| entries[i].tda_deg).collect();
        assert!(tdas.windows(2).all(|w| w[0] <= w[1]));
        assert!(tdas.iter().all(|t| (-20.0..=-8.0).contains(t)));
        let scan = entries
            .iter()
            .filter(|e| e.class == 2 && (-20.0..=-8.0).contains(&e.tda_deg))
            .count();
        assert_eq!(got.len(), scan);
        assert!(index.by_class(0, -180.0..=180.0).is_empty());
        assert!(index.by_class(11, -180.0..=180.0).is_empty());
        assert!(index.by_class(3, -180.0..=180.0).is_empty());
    }
}
