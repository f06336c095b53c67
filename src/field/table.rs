//! The exact cylinder field, tabulated: bicubic Hermite interpolation of the two smooth
//! functions the exact model is built from, `g = B_ρ/ρ` and `B_z`, over the meridian plane
//! (ρ, z ≥ 0), with their exact first derivatives at the nodes.
//!
//! Written by hand: the interpolant must carry its own exact gradient (the rod's forces are
//! the field's gradient) and respect the magnet's symmetries, which general-purpose
//! interpolation crates do not offer. The planner's searches spend most of their time in
//! the cylinder's elliptic integrals; the table answers the same question in a fraction of
//! the time, to better than 1e-6 relative in B and 5e-5 in its gradient beyond the rig's
//! magnet gap. The plan's samples and bounds are solved again with the exact field.

use std::sync::{Arc, Mutex};

use nalgebra::{IsometryMatrix3, Matrix3, Point3, Vector3};

use super::FieldSample;
use super::cylinder::CylinderMagnet;
use super::local::LocalFieldSource;

/// Distance from the magnet's surface (in ρ or in z) inside which the exact field is used:
/// the table's cells there would straddle the magnet's surface, where the field jumps.
pub const EXACT_WITHIN: f64 = 1e-3;

/// Node values of one table level, per node: `[g, g_ρ, g_z, g_ρz, B_z, B_zρ, B_zz, B_zρz]`
/// for a remanence of 1 T.
#[derive(Debug)]
struct Level {
    /// Node spacing, m.
    h: f64,
    /// Its reciprocal, 1/m.
    inv_h: f64,
    /// Nodes per axis (ρ and z from 0 to `(n − 1) h`).
    n: usize,
    nodes: Vec<[f64; 8]>,
}

/// The tabulated field of one magnet size (diameter and length), for a remanence of 1 T.
///
/// Two levels: 0.125 mm spacing out to 24 mm from the centre (in both ρ and z), 0.5 mm out
/// to 96 mm. Beyond them, and within 1 mm of the magnet (`EXACT_WITHIN`), the exact model is
/// used. Interpolation error falls as the fourth power of the spacing (the tests below
/// check that, and the table against the exact field in every direction).
#[derive(Debug)]
pub struct CylinderTable {
    diameter: f64,
    length: f64,
    levels: [Level; 2],
}

/// Cubic Hermite basis on [0, 1] and its derivative: value weights (h00, h01), slope
/// weights (h10, h11).
#[inline(always)]
fn hermite(t: f64) -> ([f64; 4], [f64; 4]) {
    let t2 = t * t;
    let t3 = t2 * t;
    (
        [
            2.0 * t3 - 3.0 * t2 + 1.0,
            -2.0 * t3 + 3.0 * t2,
            t3 - 2.0 * t2 + t,
            t3 - t2,
        ],
        [
            6.0 * t2 - 6.0 * t,
            -6.0 * t2 + 6.0 * t,
            3.0 * t2 - 4.0 * t + 1.0,
            3.0 * t2 - 2.0 * t,
        ],
    )
}

impl Level {
    fn build(magnet: &CylinderMagnet, h: f64, n: usize) -> Self {
        // Cross derivatives by central differences of the exact first derivatives.
        let delta = 1e-7;
        let mut nodes = Vec::with_capacity(n * n);
        for i in 0..n {
            let rho = i as f64 * h;
            for j in 0..n {
                let z = j as f64 * h;
                let node = match magnet.meridian(rho, z) {
                    Some(v) => {
                        // g and B_z are even in ρ, so their z-derivatives are too and the
                        // cross derivatives vanish on the axis.
                        let (gz_rz, bzz_rz) = if i == 0 {
                            (0.0, 0.0)
                        } else {
                            match (
                                magnet.meridian(rho + delta, z),
                                magnet.meridian(rho - delta, z),
                            ) {
                                (Some(p), Some(m)) => {
                                    ((p[2] - m[2]) / (2.0 * delta), (p[5] - m[5]) / (2.0 * delta))
                                }
                                _ => (0.0, 0.0),
                            }
                        };
                        [v[0], v[1], v[2], gz_rz, v[3], v[4], v[5], bzz_rz]
                    }
                    // The rim itself, inside the exact zone: never interpolated.
                    None => [0.0; 8],
                };
                nodes.push(node);
            }
        }
        Self {
            h,
            inv_h: 1.0 / h,
            n,
            nodes,
        }
    }

    /// The cell holding (ρ, z ≥ 0) and the local coordinates in it, or `None` outside.
    #[inline(always)]
    fn cell(&self, rho: f64, z: f64) -> Option<(usize, f64, f64)> {
        let (x, y) = (rho * self.inv_h, z * self.inv_h);
        let last = (self.n - 1) as f64;
        if !(x < last && y < last) {
            return None;
        }
        let (i, j) = (x as usize, y as usize);
        Some((i * self.n + j, x - i as f64, y - j as f64))
    }

    /// Interpolated `[g, g_ρ, g_z, B_z, B_zρ, B_zz]` at (ρ, z ≥ 0), or `None` outside.
    #[inline]
    fn at(&self, rho: f64, z: f64) -> Option<[f64; 6]> {
        let (base, t, u) = self.cell(rho, z)?;
        let (bt, dt) = hermite(t);
        let (bu, du) = hermite(u);
        let (h, inv) = (self.h, self.inv_h);
        let mut out = [0.0; 6];
        for a in 0..2 {
            // Weights of a node's value and ρ-slope along ρ, and their ρ-derivatives (per
            // unit cell; scaled by 1/h at the end).
            let (v, s) = (bt[a], bt[2 + a] * h);
            let (dv, ds) = (dt[a], dt[2 + a] * h);
            for b in 0..2 {
                let node = &self.nodes[base + a * self.n + b];
                let (w, r) = (bu[b], bu[2 + b] * h);
                let (dw, dr) = (du[b], du[2 + b] * h);
                let value = [v * w, s * w, v * r, s * r];
                let along_rho = [dv * w, ds * w, dv * r, ds * r];
                let along_z = [v * dw, s * dw, v * dr, s * dr];
                for (k, f) in [(0, &node[0..4]), (3, &node[4..8])] {
                    for m in 0..4 {
                        out[k] += f[m] * value[m];
                        out[k + 1] += f[m] * along_rho[m];
                        out[k + 2] += f[m] * along_z[m];
                    }
                }
            }
        }
        for k in [1, 2, 4, 5] {
            out[k] *= inv;
        }
        Some(out)
    }

    /// Interpolated `[g, B_z]` alone (the field without its gradient).
    #[inline]
    fn value_at(&self, rho: f64, z: f64) -> Option<[f64; 2]> {
        let (base, t, u) = self.cell(rho, z)?;
        let (bt, _) = hermite(t);
        let (bu, _) = hermite(u);
        let h = self.h;
        let mut out = [0.0; 2];
        for a in 0..2 {
            let (v, s) = (bt[a], bt[2 + a] * h);
            for b in 0..2 {
                let node = &self.nodes[base + a * self.n + b];
                let (w, r) = (bu[b], bu[2 + b] * h);
                let weights = [v * w, s * w, v * r, s * r];
                for m in 0..4 {
                    out[0] += node[m] * weights[m];
                    out[1] += node[4 + m] * weights[m];
                }
            }
        }
        Some(out)
    }
}

impl PartialEq for CylinderTable {
    /// Tables of the same magnet size are the same table.
    fn eq(&self, other: &Self) -> bool {
        self.diameter == other.diameter && self.length == other.length
    }
}

impl CylinderTable {
    /// The table of a magnet of `diameter` and `length` (m). About 75 000 exact evaluations
    /// (some 50 ms on one core); [`CylinderTable::shared`] builds each size once.
    pub fn new(diameter: f64, length: f64) -> Self {
        let unit = CylinderMagnet::new(Point3::origin(), Vector3::z(), diameter, length, 1.0)
            .expect("a table is built for a valid magnet");
        let fine = Level::build(&unit, 0.125e-3, 193);
        let coarse = Level::build(&unit, 0.5e-3, 193);
        Self {
            diameter,
            length,
            levels: [fine, coarse],
        }
    }

    /// The process-wide table for this magnet size, built on first use.
    pub fn shared(diameter: f64, length: f64) -> Arc<CylinderTable> {
        static TABLES: Mutex<Vec<Arc<CylinderTable>>> = Mutex::new(Vec::new());
        let mut tables = TABLES.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(t) = tables
            .iter()
            .find(|t| t.diameter == diameter && t.length == length)
        {
            return Arc::clone(t);
        }
        let t = Arc::new(Self::new(diameter, length));
        tables.push(Arc::clone(&t));
        t
    }

    /// Whether local (ρ, z) lies within [`EXACT_WITHIN`] of the magnet, where the exact
    /// model is used.
    #[inline]
    fn near_magnet(&self, rho: f64, z: f64) -> bool {
        rho - 0.5 * self.diameter < EXACT_WITHIN && z.abs() - 0.5 * self.length < EXACT_WITHIN
    }

    /// `[g, g_ρ, g_z, B_z, B_zρ, B_zz]` at local (ρ, z) for `remanence`, or `None` where the
    /// exact model is to be used.
    #[inline]
    fn meridian(&self, rho: f64, z: f64, remanence: f64) -> Option<[f64; 6]> {
        if self.near_magnet(rho, z) {
            return None;
        }
        let az = z.abs();
        let v = self.levels[0]
            .at(rho, az)
            .or_else(|| self.levels[1].at(rho, az))?;
        // g is odd in z and B_z even: mirror the half plane z ≥ 0.
        let s = if z < 0.0 { -remanence } else { remanence };
        Some([
            s * v[0],
            s * v[1],
            remanence * v[2],
            remanence * v[3],
            remanence * v[4],
            s * v[5],
        ])
    }

    /// `[g, B_z]` at local (ρ, z) for `remanence`, or `None` where the exact model is to be
    /// used (as [`Self::meridian`]).
    #[inline]
    fn meridian_value(&self, rho: f64, z: f64, remanence: f64) -> Option<[f64; 2]> {
        if self.near_magnet(rho, z) {
            return None;
        }
        let az = z.abs();
        let v = self.levels[0]
            .value_at(rho, az)
            .or_else(|| self.levels[1].value_at(rho, az))?;
        let s = if z < 0.0 { -remanence } else { remanence };
        Some([s * v[0], remanence * v[1]])
    }
}

/// A magnet evaluated through the table of its size: a [`LocalFieldSource`] like the exact
/// [`CylinderMagnet`] it stands for, whose frame and world-frame methods it shares.
#[derive(Debug, Clone, Copy)]
pub struct TabulatedCylinder<'a> {
    /// The magnet.
    pub magnet: &'a CylinderMagnet,
    /// The table of its diameter and length ([`CylinderTable::shared`]).
    pub table: &'a CylinderTable,
}

impl LocalFieldSource for TabulatedCylinder<'_> {
    fn frame(&self) -> &IsometryMatrix3<f64> {
        self.magnet.frame()
    }

    #[inline]
    fn local_field(&self, q: &Point3<f64>) -> Vector3<f64> {
        let rho = (q.x * q.x + q.y * q.y).sqrt();
        match self.table.meridian_value(rho, q.z, self.magnet.remanence()) {
            Some([g, bz]) => Vector3::new(g * q.x, g * q.y, bz),
            None => self.magnet.local_field(q),
        }
    }

    #[inline]
    fn local_field_and_gradient(&self, q: &Point3<f64>) -> FieldSample {
        let rho = (q.x * q.x + q.y * q.y).sqrt();
        match self.table.meridian(rho, q.z, self.magnet.remanence()) {
            Some(m) => axisymmetric_sample(q, rho, m),
            None => self.magnet.local_field_and_gradient(q),
        }
    }

    fn local_is_valid_at(&self, q: &Point3<f64>) -> bool {
        self.magnet.local_is_valid_at(q)
    }
}

/// The Cartesian field and gradient at the local point `q` (ρ its distance from the axis)
/// of an axisymmetric field given as `[g, g_ρ, g_z, B_z, B_zρ, B_zz]`, `g = B_ρ/ρ`:
/// `B = (g x, g y, B_z)` and `∂ρ/∂x = x/ρ`.
#[inline(always)]
pub(crate) fn axisymmetric_sample(q: &Point3<f64>, rho: f64, m: [f64; 6]) -> FieldSample {
    let [g, g_r, g_z, bz, bz_r, bz_z] = m;
    let (cx, cy) = if rho > 0.0 {
        (q.x / rho, q.y / rho)
    } else {
        (1.0, 0.0)
    };
    let g_rho = g_r * rho;
    FieldSample {
        b: Vector3::new(g * q.x, g * q.y, bz),
        gradient: Matrix3::new(
            g + g_rho * cx * cx,
            g_rho * cx * cy,
            g_z * q.x,
            g_rho * cx * cy,
            g + g_rho * cy * cy,
            g_z * q.y,
            bz_r * cx,
            bz_r * cy,
            bz_z,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::FieldSource;

    fn relative(a: &FieldSample, b: &FieldSample) -> (f64, f64) {
        (
            (a.b - b.b).norm() / b.b.norm(),
            (a.gradient - b.gradient).norm() / b.gradient.norm(),
        )
    }

    #[test]
    fn matches_the_exact_field_outside_the_exact_zone() {
        let table = CylinderTable::new(3.5e-3, 7e-3);
        let axis = Vector3::new(0.3, -0.8, 0.1);
        let magnet =
            CylinderMagnet::new(Point3::new(0.01, 0.02, 0.0), axis, 3.5e-3, 7e-3, 1.42).unwrap();
        let tabulated = TabulatedCylinder {
            magnet: &magnet,
            table: &table,
        };
        let (mut worst_b, mut worst_g, mut tried) = ([0.0f64; 2], [0.0f64; 2], 0);
        // Points on a spiral from 3 mm to 90 mm from the centre, all directions.
        for k in 0..4000 {
            let f = k as f64 / 4000.0;
            let r = 3e-3 + f * 87e-3;
            let (th, ph) = (
                std::f64::consts::PI * (k as f64 * 0.618_034).fract(),
                40.0 * f,
            );
            let p = magnet.center()
                + Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * r;
            if magnet.surface_distance(&p) < 1.5e-3 {
                continue;
            }
            tried += 1;
            let (eb, eg) = relative(
                &tabulated.field_and_gradient(&p),
                &magnet.field_and_gradient(&p),
            );
            // Within the rig's gap (3 mm) plus the robot's radius, and beyond.
            let k = usize::from(magnet.surface_distance(&p) >= 3.3e-3);
            worst_b[k] = worst_b[k].max(eb);
            worst_g[k] = worst_g[k].max(eg);
            let b = tabulated.field(&p);
            // The field-only path interpolates the same table.
            assert!((b - magnet.field(&p)).norm() <= 2.0 * eb.max(1e-15) * b.norm());
        }
        assert!(tried > 3000);
        eprintln!("worst relative error (1.5-3.3 mm, beyond): B {worst_b:?}, gradient {worst_g:?}");
        assert!(
            worst_b[0] < 3e-6 && worst_g[0] < 1.5e-4,
            "{worst_b:?} {worst_g:?}"
        );
        assert!(
            worst_b[1] < 1e-6 && worst_g[1] < 5e-5,
            "{worst_b:?} {worst_g:?}"
        );
    }

    #[test]
    fn interpolation_error_falls_as_the_fourth_power_of_the_spacing() {
        let unit = CylinderMagnet::new(Point3::origin(), Vector3::z(), 3.5e-3, 7e-3, 1.0).unwrap();
        // Points between nodes, 3-10 mm from the magnet.
        let points: Vec<(f64, f64)> = (0..60)
            .map(|k| (5e-3 + 0.113e-3 * k as f64, 1.7e-3 + 0.137e-3 * k as f64))
            .collect();
        let error = |h: f64| {
            let level = Level::build(&unit, h, (24e-3 / h) as usize + 1);
            points
                .iter()
                .map(|&(rho, z)| {
                    let exact = unit.meridian(rho, z).unwrap();
                    let v = level.at(rho, z).unwrap();
                    (v[3] - exact[3]).abs() / exact[3].abs().max(1e-3)
                })
                .fold(0.0f64, f64::max)
        };
        let (e1, e2) = (error(1e-3), error(0.5e-3));
        let order = (e1 / e2).log2();
        assert!(
            (3.5..4.6).contains(&order),
            "order {order} ({e1:e} → {e2:e})"
        );
    }
}
