//! The route: the coarse path along the pruned skeleton of the lumen from the entry to
//! the target (given, or the border opening farthest along the lumen), run on into the
//! padding at both ends.

use nalgebra::Point2;

use super::distance::NearestWall;
use super::lumen::Lumen;
use super::mask::{clear_outside, d2};
use super::raster::{Frame, Grid};
use super::walls::WallSegments;
use super::{PhantomError, skeleton};

/// What the route is found in: the earlier stages' results.
pub(super) struct Ground<'a> {
    /// The image's name, for errors.
    pub name: &'a str,
    pub frame: &'a Frame,
    pub lumen: &'a Lumen,
    pub segs: &'a WallSegments,
    pub nearest: &'a NearestWall,
    /// The border openings, working pixel coordinates.
    pub openings: &'a [[f64; 2]],
}

/// The route and the skeleton it runs along.
pub(super) struct Route {
    /// Skeleton pixels after pruning, row-major indices of the working raster.
    pub skeleton: Vec<usize>,
    /// The coarse path, working pixel coordinates.
    pub coarse: Vec<[f64; 2]>,
    /// The target, working pixel coordinates.
    pub target_px: [f64; 2],
}

/// The `NoPath` errors of one image and entry.
pub(super) struct NoPath<'a> {
    /// The image's name.
    pub image: &'a str,
    /// The entry, m.
    pub entry: Point2<f64>,
}

impl NoPath<'_> {
    /// There is no path to `t` (m), for the reason `detail`.
    pub fn to(&self, t: Point2<f64>, detail: &str) -> PhantomError {
        PhantomError::NoPath {
            image: self.image.to_string(),
            entry_x_mm: self.entry.x * 1e3,
            entry_y_mm: self.entry.y * 1e3,
            target_x_mm: t.x * 1e3,
            target_y_mm: t.y * 1e3,
            detail: detail.to_string(),
        }
    }
}

impl Ground<'_> {
    /// Distance from skeleton pixel `i` to the walls, pixels (0 beyond the fast band).
    fn radius(&self, i: usize) -> f64 {
        let pw = self.lumen.mask.width;
        self.nearest
            .distance_px(self.segs, [(i % pw) as f64, (i / pw) as f64])
            .unwrap_or(0.0)
    }

    /// The lumen's skeleton, spurs pruned; ends in the padding are protected (they run
    /// out of openings).
    fn pruned_skeleton(&self, spur_factor: f64) -> Grid<u8> {
        let f = self.frame;
        let (w, h, pad) = (f.width, f.height, f.pad);
        let pw = self.lumen.mask.width;
        let in_image = |i: usize| {
            let (x, y) = (i % pw, i / pw);
            x >= pad && y >= pad && x < pad + w && y < pad + h
        };
        let radius = |i: usize| self.radius(i);
        let mut skel = skeleton::thin(&self.lumen.mask);
        let margin = 6usize;
        clear_outside(
            &mut skel,
            (pad.saturating_sub(margin), pad + w + margin),
            (pad.saturating_sub(margin), pad + h + margin),
        );
        if skeleton::prune_spurs(&mut skel, radius, |i| !in_image(i), spur_factor) > 0 {
            // Thin again: a pruned spur can leave a clump of pixels at its junction.
            skel = skeleton::thin(&skel);
            skeleton::prune_spurs(&mut skel, radius, |i| !in_image(i), spur_factor);
        }
        skel
    }

    /// The border opening farthest from skeleton pixel `start` along the skeleton
    /// (`geo`, from `start`), not within twice the radius there, and the skeleton pixel
    /// it snaps to.
    fn farthest_opening(
        &self,
        skel_px: &[usize],
        start: usize,
        geo: &skeleton::Geodesic,
    ) -> Result<([f64; 2], usize), PhantomError> {
        let pw = self.lumen.mask.width;
        let reachable = |i: usize| geo.dist.contains_key(&i);
        let entry_snap_d = |o: &[f64; 2]| d2(*o, start, pw);
        let far = self
            .openings
            .iter()
            .filter(|o| entry_snap_d(o).sqrt() > 2.0 * self.radius(start) + 2.0)
            .filter_map(|o| snap(skel_px, pw, *o, &reachable).map(|e| (*o, e, geo.dist[&e])))
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .ok_or_else(|| PhantomError::NoTarget {
                image: self.name.to_string(),
            })?;
        Ok((far.0, far.1))
    }

    /// The route from `entry_px` to the given target `target_img` (image pixels) or,
    /// without one, to the border opening farthest along the skeleton.
    pub fn route(
        &self,
        entry_px: [f64; 2],
        target_img: Option<[f64; 2]>,
        spur_factor: f64,
    ) -> Result<Route, PhantomError> {
        let (frame, lumen) = (self.frame, self.lumen);
        let (pad, pw) = (frame.pad, lumen.mask.width);
        let skel = self.pruned_skeleton(spur_factor);
        let skel_px = skeleton::nonzero_indices(&skel.data);
        let snap = |p: [f64; 2], among: &dyn Fn(usize) -> bool| snap(&skel_px, pw, p, among);
        let entry_m = frame.to_m(entry_px[0], entry_px[1]);
        let no_path = NoPath {
            image: self.name,
            entry: entry_m,
        };
        let start = snap(entry_px, &|i| {
            lumen.comps.label_of(i) == lumen.label || lumen.mask.data[i] != 0
        })
        .ok_or_else(|| {
            no_path.to(
                entry_m,
                "the lumen has no centerline (it is too thin); give a sharper image",
            )
        })?;
        let geo = skeleton::Geodesic::from(&skel, start);
        let reachable = |i: usize| geo.dist.contains_key(&i);
        let (target_px, end) = match target_img {
            Some(t) => {
                let t = [t[0] + pad as f64, t[1] + pad as f64];
                let end = snap(t, &reachable).ok_or_else(|| {
                    no_path.to(frame.to_m(t[0], t[1]), "the lumen is not connected")
                })?;
                (t, end)
            }
            None => self.farthest_opening(&skel_px, start, &geo)?,
        };
        let target_m = frame.to_m(target_px[0], target_px[1]);
        if end == start {
            return Err(no_path.to(
                target_m,
                "entry and target snap to the same centerline point; give a target farther along the lumen",
            ));
        }
        let mut path = geo
            .path_to(end)
            .ok_or_else(|| no_path.to(target_m, "they lie in different vessels"))?;
        skeleton::extend_path(&skel, &mut path, pad);
        path.reverse();
        skeleton::extend_path(&skel, &mut path, pad);
        path.reverse();
        let coarse = path
            .iter()
            .map(|&i| [(i % pw) as f64, (i / pw) as f64])
            .collect();
        Ok(Route {
            skeleton: skel_px,
            coarse,
            target_px,
        })
    }
}

/// The skeleton pixel (of `skel_px`, row-major indices of a raster `pw` wide) nearest
/// to `p` among those for which `among` holds.
fn snap(skel_px: &[usize], pw: usize, p: [f64; 2], among: &dyn Fn(usize) -> bool) -> Option<usize> {
    skel_px
        .iter()
        .copied()
        .filter(|&i| among(i))
        .min_by(|&a, &b| d2(p, a, pw).total_cmp(&d2(p, b, pw)))
}
