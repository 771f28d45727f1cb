//! Pinhole camera intrinsics with optional Brown–Conrady distortion.
//!
//! # Pixel convention
//! Pixel coordinates `(u, v)` are continuous, with the **centre** of the pixel
//! in column `i`, row `j` at exactly `(i, j)` (the OpenCV / ROS convention;
//! the top-left pixel covers `[-0.5, 0.5)²`). A continuous coordinate maps to
//! the pixel index `floor(u + 0.5)`, see [`CameraIntrinsics::pixel_index`].

use nalgebra::{Matrix3, Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, RgbdError};

/// Brown–Conrady ("plumb bob") lens distortion, as in OpenCV and ROS:
/// radial `k1, k2, k3` and tangential `p1, p2`, acting on normalised image
/// coordinates `(x, y) = (X/Z, Y/Z)`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BrownConrady {
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
}

impl BrownConrady {
    /// Coefficients in OpenCV order `[k1, k2, p1, p2, k3]`.
    pub fn to_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Builds from coefficients in OpenCV order `[k1, k2, p1, p2, k3]`.
    pub fn from_array(c: [f64; 5]) -> Self {
        BrownConrady { k1: c[0], k2: c[1], p1: c[2], p2: c[3], k3: c[4] }
    }

    /// True when every coefficient is exactly zero.
    pub fn is_zero(&self) -> bool {
        self.to_array().iter().all(|&c| c == 0.0)
    }

    /// Applies the distortion to undistorted normalised coordinates.
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }

    /// Inverts [`distort`](Self::distort) by Newton's method.
    ///
    /// Returns `None` when the iteration does not converge to 1e-12 within
    /// 30 steps (far outside the calibrated field of view, where the
    /// polynomial is not invertible).
    pub fn undistort(&self, xd: f64, yd: f64) -> Option<(f64, f64)> {
        let (mut x, mut y) = (xd, yd);
        for _ in 0..30 {
            let (fx, fy) = self.distort(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex * ex + ey * ey < 1e-24 {
                return Some((x, y));
            }
            // Jacobian of distort at (x, y).
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            let dradial_dr2 = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
            let j11 = radial + 2.0 * x * x * dradial_dr2 + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
            let j12 = 2.0 * x * y * dradial_dr2 + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let j21 = 2.0 * x * y * dradial_dr2 + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let j22 = radial + 2.0 * y * y * dradial_dr2 + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
            let det = j11 * j22 - j12 * j21;
            if det.abs() < 1e-12 || !det.is_finite() {
                return None;
            }
            x -= (j22 * ex - j12 * ey) / det;
            y -= (-j21 * ex + j11 * ey) / det;
        }
        let (fx, fy) = self.distort(x, y);
        ((fx - xd).hypot(fy - yd) < 1e-10).then_some((x, y))
    }
}

/// Pinhole intrinsics of one camera: focal lengths and principal point in
/// pixels, image size, and optional lens distortion.
///
/// Always valid once constructed: focal lengths are finite and positive,
/// the principal point is finite, the size is non-zero. See the module docs
/// for the pixel-centre convention.
///
/// ```
/// use rgbd_fusion::CameraIntrinsics;
/// use nalgebra::{Point2, Point3};
/// let cam = CameraIntrinsics::new(525.0, 525.0, 319.5, 239.5, 640, 480)?;
/// let p = cam.back_project(Point2::new(100.0, 50.0), 1.5);
/// let uv = cam.project(&p).unwrap();
/// assert!((uv - Point2::new(100.0, 50.0)).norm() < 1e-9);
/// assert_eq!(cam.pixel_index(uv), Some((100, 50)));
/// # Ok::<(), rgbd_fusion::RgbdError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "IntrinsicsRepr", into = "IntrinsicsRepr")]
pub struct CameraIntrinsics {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
    distortion: Option<BrownConrady>,
}

/// Serialised form of [`CameraIntrinsics`] (validated on deserialisation).
#[derive(Serialize, Deserialize)]
struct IntrinsicsRepr {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    distortion: Option<BrownConrady>,
}

impl TryFrom<IntrinsicsRepr> for CameraIntrinsics {
    type Error = RgbdError;
    fn try_from(r: IntrinsicsRepr) -> Result<Self> {
        let cam = CameraIntrinsics::new(r.fx, r.fy, r.cx, r.cy, r.width, r.height)?;
        match r.distortion {
            Some(d) => cam.with_distortion(d),
            None => Ok(cam),
        }
    }
}

impl From<CameraIntrinsics> for IntrinsicsRepr {
    fn from(c: CameraIntrinsics) -> Self {
        IntrinsicsRepr {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
            distortion: c.distortion,
        }
    }
}

impl CameraIntrinsics {
    /// Creates distortion-free intrinsics.
    ///
    /// # Errors
    /// [`RgbdError::InvalidIntrinsics`] if a focal length is not finite and
    /// positive, the principal point is not finite, or a dimension is 0.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Result<Self> {
        if !(fx.is_finite() && fx > 0.0 && fy.is_finite() && fy > 0.0) {
            return Err(RgbdError::InvalidIntrinsics(format!(
                "focal lengths must be finite and positive, got fx={fx}, fy={fy}"
            )));
        }
        if !(cx.is_finite() && cy.is_finite()) {
            return Err(RgbdError::InvalidIntrinsics(format!("principal point must be finite, got ({cx}, {cy})")));
        }
        if width == 0 || height == 0 {
            return Err(RgbdError::InvalidIntrinsics(format!("image size must be non-zero, got {width}x{height}")));
        }
        Ok(CameraIntrinsics { fx, fy, cx, cy, width, height, distortion: None })
    }

    /// Builds intrinsics from a 3×3 camera matrix `K = [fx 0 cx; 0 fy cy; 0 0 1]`.
    ///
    /// # Errors
    /// [`RgbdError::NonFinite`] for NaN/inf entries, and
    /// [`RgbdError::InvalidIntrinsics`] when `K` has skew or is not of the
    /// form above (tolerance 1e-9).
    pub fn from_matrix(k: &Matrix3<f64>, width: u32, height: u32) -> Result<Self> {
        if k.iter().any(|v| !v.is_finite()) {
            return Err(RgbdError::NonFinite { what: "camera matrix".into() });
        }
        let zeros = [k[(1, 0)], k[(2, 0)], k[(2, 1)]];
        if zeros.iter().any(|z| z.abs() > 1e-9) || (k[(2, 2)] - 1.0).abs() > 1e-9 {
            return Err(RgbdError::InvalidIntrinsics(format!(
                "camera matrix must be [fx 0 cx; 0 fy cy; 0 0 1], got {k}"
            )));
        }
        if k[(0, 1)].abs() > 1e-9 {
            return Err(RgbdError::InvalidIntrinsics(format!(
                "skewed camera matrices are not supported (skew {})",
                k[(0, 1)]
            )));
        }
        Self::new(k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)], width, height)
    }

    /// Returns a copy with lens distortion. All-zero coefficients are stored
    /// as "no distortion".
    ///
    /// # Errors
    /// [`RgbdError::NonFinite`] if a coefficient is NaN or infinite.
    pub fn with_distortion(mut self, d: BrownConrady) -> Result<Self> {
        if d.to_array().iter().any(|c| !c.is_finite()) {
            return Err(RgbdError::NonFinite { what: "distortion coefficients".into() });
        }
        self.distortion = (!d.is_zero()).then_some(d);
        Ok(self)
    }

    /// Focal length along x, pixels.
    pub fn fx(&self) -> f64 {
        self.fx
    }
    /// Focal length along y, pixels.
    pub fn fy(&self) -> f64 {
        self.fy
    }
    /// Principal point x, pixels (pixel-centre convention).
    pub fn cx(&self) -> f64 {
        self.cx
    }
    /// Principal point y, pixels (pixel-centre convention).
    pub fn cy(&self) -> f64 {
        self.cy
    }
    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Lens distortion, if any.
    pub fn distortion(&self) -> Option<&BrownConrady> {
        self.distortion.as_ref()
    }

    /// The 3×3 camera matrix `K`.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Projects a point in this camera's frame (metres, z forward) to
    /// continuous pixel coordinates, applying distortion if present.
    ///
    /// Returns `None` for points at or behind the camera (`z <= 0`) or
    /// non-finite points. The result may lie outside the image; use
    /// [`pixel_index`](Self::pixel_index) to get an in-bounds pixel.
    pub fn project(&self, p_camera: &Point3<f64>) -> Option<Point2<f64>> {
        if p_camera.z.is_nan() || p_camera.z <= 0.0 || !p_camera.x.is_finite() || !p_camera.y.is_finite() {
            return None;
        }
        let (mut x, mut y) = (p_camera.x / p_camera.z, p_camera.y / p_camera.z);
        if let Some(d) = &self.distortion {
            (x, y) = d.distort(x, y);
        }
        Some(Point2::new(self.fx * x + self.cx, self.fy * y + self.cy))
    }

    /// Normalised ray `(x, y, 1)` through a continuous pixel position
    /// (undistorted if the camera has distortion), so that the 3-D point at
    /// depth `z` is `z * ray`.
    ///
    /// Returns `None` only when distortion cannot be inverted there.
    pub fn ray(&self, pixel: Point2<f64>) -> Option<Vector3<f64>> {
        let (mut x, mut y) = ((pixel.x - self.cx) / self.fx, (pixel.y - self.cy) / self.fy);
        if let Some(d) = &self.distortion {
            (x, y) = d.undistort(x, y)?;
        }
        Some(Vector3::new(x, y, 1.0))
    }

    /// Back-projects a pixel with depth `depth_m` (distance along the optical
    /// axis, i.e. the z coordinate) to a 3-D point in this camera's frame.
    ///
    /// For cameras with distortion, pixels where the distortion model cannot
    /// be inverted yield NaN coordinates; use [`ray`](Self::ray) to detect
    /// that case.
    pub fn back_project(&self, pixel: Point2<f64>, depth_m: f64) -> Point3<f64> {
        match self.ray(pixel) {
            Some(r) => Point3::from(r * depth_m),
            None => Point3::new(f64::NAN, f64::NAN, f64::NAN),
        }
    }

    /// The pixel `(column, row)` containing a continuous position, i.e.
    /// `(floor(u + 0.5), floor(v + 0.5))`, or `None` if outside the image.
    pub fn pixel_index(&self, uv: Point2<f64>) -> Option<(u32, u32)> {
        let (u, v) = ((uv.x + 0.5).floor(), (uv.y + 0.5).floor());
        (u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64).then_some((u as u32, v as u32))
    }

    /// Intrinsics for the same camera resampled to `width × height` pixels
    /// (e.g. a half-resolution stream). Pixel edges are kept aligned: with
    /// `s = new / old`, `f' = s f` and `c' = s (c + 0.5) − 0.5`.
    ///
    /// Distortion coefficients act on normalised coordinates and are kept.
    ///
    /// # Errors
    /// [`RgbdError::InvalidIntrinsics`] for a zero size.
    pub fn scaled(&self, width: u32, height: u32) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(RgbdError::InvalidIntrinsics(format!("cannot scale to {width}x{height}")));
        }
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Ok(CameraIntrinsics {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: sx * (self.cx + 0.5) - 0.5,
            cy: sy * (self.cy + 0.5) - 0.5,
            width,
            height,
            distortion: self.distortion,
        })
    }

    /// Intrinsics of the sub-image with top-left pixel `(x0, y0)` and size
    /// `width × height`.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] if the crop is empty or leaves the image.
    pub fn cropped(&self, x0: u32, y0: u32, width: u32, height: u32) -> Result<Self> {
        let fits = width > 0
            && height > 0
            && x0.checked_add(width).is_some_and(|e| e <= self.width)
            && y0.checked_add(height).is_some_and(|e| e <= self.height);
        if !fits {
            return Err(RgbdError::InvalidArgument(format!(
                "crop {width}x{height}+{x0}+{y0} does not fit in {}x{}",
                self.width, self.height
            )));
        }
        Ok(CameraIntrinsics { cx: self.cx - x0 as f64, cy: self.cy - y0 as f64, width, height, ..*self })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraIntrinsics {
        CameraIntrinsics::new(600.0, 610.0, 320.3, 241.7, 640, 480).unwrap()
    }

    #[test]
    fn project_back_project_round_trip() {
        let c = cam();
        for &(u, v, z) in &[(0.0, 0.0, 0.3), (639.0, 479.0, 2.0), (320.3, 241.7, 1.0), (12.25, 400.5, 0.75)] {
            let p = c.back_project(Point2::new(u, v), z);
            assert!((p.z - z).abs() < 1e-12);
            let uv = c.project(&p).unwrap();
            assert!((uv.x - u).abs() < 1e-9 && (uv.y - v).abs() < 1e-9, "{uv} vs ({u},{v})");
        }
        // A known analytic point: X = (u - cx) z / fx.
        let p = c.back_project(Point2::new(320.3 + 60.0, 241.7 - 61.0), 2.0);
        assert!((p.x - 0.2).abs() < 1e-12 && (p.y + 0.2).abs() < 1e-12);
    }

    #[test]
    fn distortion_round_trip() {
        let d = BrownConrady { k1: -0.28, k2: 0.09, p1: 0.001, p2: -0.0015, k3: -0.01 };
        let c = cam().with_distortion(d).unwrap();
        for v in (0..480).step_by(53) {
            for u in (0..640).step_by(61) {
                let px = Point2::new(u as f64, v as f64);
                let p = c.back_project(px, 1.3);
                let back = c.project(&p).unwrap();
                assert!((back - px).norm() < 1e-8, "{px} -> {back}");
            }
        }
        // Distortion changes the ray away from the centre.
        let undist = cam().ray(Point2::new(10.0, 10.0)).unwrap();
        let dist = c.ray(Point2::new(10.0, 10.0)).unwrap();
        assert!((undist - dist).norm() > 1e-3);
    }

    #[test]
    fn points_behind_camera_do_not_project() {
        assert!(cam().project(&Point3::new(0.0, 0.0, -1.0)).is_none());
        assert!(cam().project(&Point3::new(0.0, 0.0, 0.0)).is_none());
        assert!(cam().project(&Point3::new(f64::NAN, 0.0, 1.0)).is_none());
    }

    #[test]
    fn pixel_index_rounds_to_containing_pixel() {
        let c = cam();
        assert_eq!(c.pixel_index(Point2::new(-0.5, -0.5)), Some((0, 0)));
        assert_eq!(c.pixel_index(Point2::new(-0.51, 0.0)), None);
        assert_eq!(c.pixel_index(Point2::new(10.49, 3.5)), Some((10, 4)));
        assert_eq!(c.pixel_index(Point2::new(639.49, 479.49)), Some((639, 479)));
        assert_eq!(c.pixel_index(Point2::new(639.5, 0.0)), None);
    }

    #[test]
    fn scaling_keeps_rays_of_pixel_corners() {
        let c = cam();
        let half = c.scaled(320, 240).unwrap();
        // The top-left corner of the image (-0.5, -0.5) has the same ray.
        let r0 = c.ray(Point2::new(-0.5, -0.5)).unwrap();
        let r1 = half.ray(Point2::new(-0.5, -0.5)).unwrap();
        assert!((r0 - r1).norm() < 1e-12);
        // Bottom-right corner too.
        let r0 = c.ray(Point2::new(639.5, 479.5)).unwrap();
        let r1 = half.ray(Point2::new(319.5, 239.5)).unwrap();
        assert!((r0 - r1).norm() < 1e-12);
        assert!(c.scaled(0, 10).is_err());
    }

    #[test]
    fn cropping_shifts_principal_point() {
        let c = cam().cropped(100, 50, 200, 100).unwrap();
        assert_eq!((c.cx(), c.cy(), c.width(), c.height()), (220.3, 191.7, 200, 100));
        assert!(cam().cropped(600, 0, 100, 10).is_err());
        assert!(cam().cropped(0, 0, 0, 10).is_err());
    }

    #[test]
    fn invalid_intrinsics_are_rejected() {
        assert!(CameraIntrinsics::new(0.0, 1.0, 0.0, 0.0, 1, 1).is_err());
        assert!(CameraIntrinsics::new(f64::NAN, 1.0, 0.0, 0.0, 1, 1).is_err());
        assert!(CameraIntrinsics::new(1.0, 1.0, f64::INFINITY, 0.0, 1, 1).is_err());
        assert!(CameraIntrinsics::new(1.0, 1.0, 0.0, 0.0, 0, 1).is_err());
        let mut k = cam().matrix();
        k[(0, 1)] = 0.5;
        assert!(CameraIntrinsics::from_matrix(&k, 640, 480).is_err());
        k[(0, 1)] = f64::NAN;
        assert!(matches!(CameraIntrinsics::from_matrix(&k, 640, 480), Err(RgbdError::NonFinite { .. })));
        let d = BrownConrady { k1: f64::NAN, ..Default::default() };
        assert!(cam().with_distortion(d).is_err());
    }

    #[test]
    fn serde_validates() {
        let json = serde_json::to_string(&cam()).unwrap();
        let back: CameraIntrinsics = serde_json::from_str(&json).unwrap();
        assert_eq!(back, cam());
        let bad = json.replace("600.0", "-600.0");
        assert!(serde_json::from_str::<CameraIntrinsics>(&bad).is_err());
    }
}
