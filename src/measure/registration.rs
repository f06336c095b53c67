//! Registration of a camera frame onto the phantom image's pixel grid by a plane
//! homography (four marked points, or a 3×3 matrix given in the frame's sidecar).

use image::GrayImage;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::MeasureError;

/// A plane projective map from phantom-image pixel coordinates to frame pixel coordinates
/// (continuous coordinates, pixel centres at integers; see [`super::PixelFrame`]).
///
/// ```
/// use magplan::measure::Homography;
/// let src = [[0.0, 0.0], [99.0, 0.0], [99.0, 49.0], [0.0, 49.0]];
/// let dst = [[10.0, 5.0], [210.0, 5.0], [210.0, 105.0], [10.0, 105.0]];
/// let h = Homography::from_points(&src, &dst).unwrap();
/// let q = h.apply([49.5, 24.5]);
/// assert!((q[0] - 110.0).abs() < 1e-9 && (q[1] - 55.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    /// Row-major matrix acting on (col, row, 1) of the phantom image.
    pub matrix: Matrix3<f64>,
}

/// Translation and scale taking points to mean 0 and mean distance √2 (Hartley), so the
/// 8×8 system is well conditioned at any image size.
fn normaliser(p: &[[f64; 2]; 4]) -> Matrix3<f64> {
    let c = p
        .iter()
        .fold([0.0, 0.0], |a, q| [a[0] + q[0] / 4.0, a[1] + q[1] / 4.0]);
    let d = p
        .iter()
        .map(|q| ((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)).sqrt())
        .sum::<f64>()
        / 4.0;
    let s = if d > 0.0 {
        std::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * c[0], 0.0, s, -s * c[1], 0.0, 0.0, 1.0)
}

fn transform(m: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let v = m * Vector3::new(p[0], p[1], 1.0);
    [v.x / v.z, v.y / v.z]
}

impl Homography {
    /// The identity (frame already in the phantom image's pixels).
    pub fn identity() -> Homography {
        Homography {
            matrix: Matrix3::identity(),
        }
    }

    /// A given matrix; it must be finite and invertible.
    pub fn from_matrix(matrix: Matrix3<f64>) -> Result<Homography, MeasureError> {
        let det = matrix.determinant();
        if !matrix.iter().all(|v| v.is_finite()) || det.abs() < 1e-12 * matrix.norm().powi(3) {
            return Err(MeasureError::Registration(
                "the homography is singular or not finite; give an invertible 3x3 matrix".into(),
            ));
        }
        Ok(Homography { matrix })
    }

    /// The homography taking each `src[i]` (phantom-image pixels) to `dst[i]` (frame
    /// pixels); no three of the points may be collinear.
    pub fn from_points(
        src: &[[f64; 2]; 4],
        dst: &[[f64; 2]; 4],
    ) -> Result<Homography, MeasureError> {
        for (name, p) in [("phantom", src), ("frame", dst)] {
            if !p.iter().flatten().all(|v| v.is_finite()) {
                return Err(MeasureError::Registration(format!(
                    "a {name} registration point is not a number"
                )));
            }
            let scale = p
                .iter()
                .flat_map(|a| p.iter().map(move |b| (a[0] - b[0]).hypot(a[1] - b[1])))
                .fold(0.0, f64::max);
            for (i, j, k) in [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)] {
                let area = (p[j][0] - p[i][0]) * (p[k][1] - p[i][1])
                    - (p[j][1] - p[i][1]) * (p[k][0] - p[i][0]);
                if area.abs() <= 1e-6 * scale * scale {
                    return Err(MeasureError::Registration(format!(
                        "the {name} registration points {i}, {j} and {k} are collinear (or coincide); \
                         mark four corners of a quadrilateral"
                    )));
                }
            }
        }
        let (ns, nd) = (normaliser(src), normaliser(dst));
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        for i in 0..4 {
            let [x, y] = transform(&ns, src[i]);
            let [u, v] = transform(&nd, dst[i]);
            a.set_row(
                2 * i,
                &nalgebra::RowSVector::<f64, 8>::from_row_slice(&[
                    x,
                    y,
                    1.0,
                    0.0,
                    0.0,
                    0.0,
                    -u * x,
                    -u * y,
                ]),
            );
            a.set_row(
                2 * i + 1,
                &nalgebra::RowSVector::<f64, 8>::from_row_slice(&[
                    0.0,
                    0.0,
                    0.0,
                    x,
                    y,
                    1.0,
                    -v * x,
                    -v * y,
                ]),
            );
            b[2 * i] = u;
            b[2 * i + 1] = v;
        }
        let h = a.lu().solve(&b).ok_or_else(|| {
            MeasureError::Registration(
                "the four registration points are degenerate (three are collinear or two coincide); mark four corners of a quadrilateral".into(),
            )
        })?;
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
        let inv = nd.try_inverse().expect("normaliser is invertible");
        Self::from_matrix(inv * hn * ns)
    }

    /// Frame pixel coordinates of phantom-image pixel coordinates `p`.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        transform(&self.matrix, p)
    }

    /// Resamples `frame` onto a `width` × `height` grid of phantom-image pixels (bilinear).
    /// Pixels that map outside the frame take the nearest edge value; the count of such
    /// pixels is returned beside the image.
    pub fn warp(&self, frame: &GrayImage, width: u32, height: u32) -> (GrayImage, usize) {
        let (fw, fh) = (frame.width() as f64, frame.height() as f64);
        let mut outside = 0;
        let out = GrayImage::from_fn(width, height, |c, r| {
            let [u, v] = self.apply([f64::from(c), f64::from(r)]);
            if !(u > -0.5 && v > -0.5 && u < fw - 0.5 && v < fh - 0.5) {
                outside += 1;
            }
            image::Luma([bilinear_u8(frame, u, v).round().clamp(0.0, 255.0) as u8])
        });
        (out, outside)
    }
}

/// Bilinear sample of a grey image at continuous coordinates, clamped to the image.
pub(crate) fn bilinear_u8(img: &GrayImage, u: f64, v: f64) -> f64 {
    super::pixels::bilinear(img.width(), img.height(), u, v, |c, r| {
        f64::from(img.get_pixel(c, r)[0])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_points_of_a_projective_map_recover_it() {
        let m = Matrix3::new(1.1, 0.05, 12.0, -0.03, 0.95, -7.0, 2e-5, -1e-5, 1.0);
        let truth = Homography { matrix: m };
        let src = [[0.0, 0.0], [1199.0, 0.0], [1199.0, 799.0], [0.0, 799.0]];
        let dst = src.map(|p| truth.apply(p));
        let h = Homography::from_points(&src, &dst).unwrap();
        for p in [[300.0, 200.0], [1000.5, 750.25], [-50.0, 900.0]] {
            let (a, b) = (h.apply(p), truth.apply(p));
            assert!(
                (a[0] - b[0]).abs() < 1e-8 && (a[1] - b[1]).abs() < 1e-8,
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn collinear_points_are_an_error() {
        let src = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 5.0]];
        let err = Homography::from_points(&src, &src).unwrap_err();
        assert!(err.to_string().contains("collinear"), "{err}");
    }

    #[test]
    fn warp_by_a_shift_moves_pixels() {
        let frame = GrayImage::from_fn(20, 10, |c, r| image::Luma([(c * 10 + r) as u8]));
        let h = Homography::from_matrix(Matrix3::new(1.0, 0.0, 3.0, 0.0, 1.0, 2.0, 0.0, 0.0, 1.0))
            .unwrap();
        let (out, outside) = h.warp(&frame, 10, 5);
        assert_eq!(outside, 0);
        assert_eq!(out.get_pixel(4, 1)[0], frame.get_pixel(7, 3)[0]);
    }
}
