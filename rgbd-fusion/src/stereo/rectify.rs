//! Rectification of two calibrated pinhole cameras with arbitrary relative
//! pose (Fusiello-style: both cameras rotated to a common orientation whose
//! x axis is the baseline), including a unit rotated 180° about its optical
//! axis; bilinear remapping; disparity back to depth in the original left
//! camera.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::DisparityMap;
use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::DepthImage;
use crate::io::GrayImage;
use crate::reproject::{ReprojectOptions, reproject_depth};
use crate::transform::check_isometry;

/// Two calibrated cameras.
#[derive(Debug, Clone)]
pub struct StereoRig {
    /// The reference ("left") camera.
    pub left: CameraIntrinsics,
    /// The second camera (its centre anywhere off the left camera's optical axis).
    pub right: CameraIntrinsics,
    /// Pose of the left camera in the right camera's frame.
    pub right_from_left: Isometry3<f64>,
}

/// Rectifying rotations, the common rectified intrinsics and remapping tables.
#[derive(Debug, Clone)]
pub struct Rectification {
    /// Intrinsics of both rectified images (no distortion).
    pub intrinsics: CameraIntrinsics,
    /// Rotation from the original left camera frame to the rectified left frame.
    pub rect_left_from_left: Rotation3<f64>,
    /// Rotation from the original right camera frame to the rectified right frame.
    pub rect_right_from_right: Rotation3<f64>,
    /// Baseline, metres (rectified right camera at `(+baseline_m, 0, 0)`).
    pub baseline_m: f64,
    left: CameraIntrinsics,
    right: CameraIntrinsics,
    map_left: Vec<[f32; 2]>,
    map_right: Vec<[f32; 2]>,
}

fn rotation_from_rows(r1: Vector3<f64>, r2: Vector3<f64>, r3: Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[r1.transpose(), r2.transpose(), r3.transpose()]))
}

/// Computes the rectification of `rig` into images of `width × height`.
///
/// The rectified x axis points from the left camera's centre to the right
/// one's, so disparities are positive whatever the rig's layout: for a
/// second camera on the left the rectified images are turned 180°, for one
/// below them 90° (then pass the size swapped, `height × width`).
///
/// # Errors
/// A non-rigid `right_from_left`, a zero baseline, or a baseline within 45°
/// of the left camera's optical axis.
pub fn rectify(rig: &StereoRig, width: u32, height: u32) -> Result<Rectification> {
    check_isometry(&rig.right_from_left, "right_from_left")?;
    if width == 0 || height == 0 {
        return Err(RgbdError::InvalidArgument("rectified image size must be positive".into()));
    }
    let left_from_right = rig.right_from_left.inverse();
    let c_right = left_from_right.translation.vector;
    let baseline_m = c_right.norm();
    if baseline_m < 1e-9 {
        return Err(RgbdError::InvalidArgument("stereo baseline is zero".into()));
    }
    let e1 = c_right / baseline_m;
    if e1.z.abs() > std::f64::consts::FRAC_1_SQRT_2 {
        return Err(RgbdError::InvalidArgument(format!(
            "the baseline {c_right:?} (left frame) runs within 45° of the optical axis; such a pair cannot be rectified usefully"
        )));
    }
    let z_right = left_from_right.rotation * Vector3::z();
    let k = (Vector3::z() + z_right).normalize();
    let e2 = k.cross(&e1).normalize();
    let e3 = e1.cross(&e2);
    let rect_left_from_left = rotation_from_rows(e1, e2, e3);
    let rect_right_from_right = rect_left_from_left * left_from_right.rotation.to_rotation_matrix();
    // Common focal length; principal point centring the left image.
    let f = 0.25 * (rig.left.fx() + rig.left.fy() + rig.right.fx() + rig.right.fy());
    let corners = |cam: &CameraIntrinsics, rot: &Rotation3<f64>| -> Vec<(f64, f64)> {
        let (w, h) = (cam.width() as f64 - 1.0, cam.height() as f64 - 1.0);
        [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .iter()
            .filter_map(|&(x, y)| cam.ray(Point2::new(x, y)))
            .map(|r| rot * r)
            .filter(|r| r.z > 1e-6)
            .map(|r| (f * r.x / r.z, f * r.y / r.z))
            .collect()
    };
    let cl = corners(&rig.left, &rect_left_from_left);
    let cr = corners(&rig.right, &rect_right_from_right);
    if cl.len() < 4 || cr.len() < 4 {
        return Err(RgbdError::InvalidArgument("a camera looks more than 90° away from the rectified axis".into()));
    }
    let span = |pts: &[(f64, f64)], ix: bool| {
        let vals = pts.iter().map(|p| if ix { p.0 } else { p.1 });
        let (lo, hi) = vals.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        0.5 * (lo + hi)
    };
    let cx = 0.5 * (width as f64 - 1.0) - span(&cl, true);
    let all: Vec<(f64, f64)> = cl.iter().chain(&cr).copied().collect();
    let cy = 0.5 * (height as f64 - 1.0) - span(&all, false);
    let intrinsics = CameraIntrinsics::new(f, f, cx, cy, width, height)?;
    let map = |cam: &CameraIntrinsics, rot: &Rotation3<f64>| -> Vec<[f32; 2]> {
        let inv = rot.inverse();
        let mut out = Vec::with_capacity(width as usize * height as usize);
        for v in 0..height {
            for u in 0..width {
                let ray = Vector3::new((u as f64 - cx) / f, (v as f64 - cy) / f, 1.0);
                let p = Point3::from(inv * ray);
                out.push(match cam.project(&p) {
                    Some(q) => [q.x as f32, q.y as f32],
                    None => [f32::NAN; 2],
                });
            }
        }
        out
    };
    let map_left = map(&rig.left, &rect_left_from_left);
    let map_right = map(&rig.right, &rect_right_from_right);
    Ok(Rectification {
        intrinsics,
        rect_left_from_left,
        rect_right_from_right,
        baseline_m,
        left: rig.left,
        right: rig.right,
        map_left,
        map_right,
    })
}

fn remap(img: &GrayImage, cam: &CameraIntrinsics, map: &[[f32; 2]], out: &CameraIntrinsics) -> Result<GrayImage> {
    if (img.width, img.height) != (cam.width(), cam.height())
        || img.data.len() != img.width as usize * img.height as usize
    {
        return Err(RgbdError::SizeMismatch {
            what: "image vs its camera".into(),
            expected_width: cam.width(),
            expected_height: cam.height(),
            found_width: img.width,
            found_height: img.height,
        });
    }
    let (w, h) = (img.width as usize, img.height as usize);
    let data = map
        .iter()
        .map(|&[x, y]| {
            if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f32 && y <= (h - 1) as f32) {
                return 0u8;
            }
            let (x0, y0) = (x.floor() as usize, y.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
            let (fx, fy) = (x - x0 as f32, y - y0 as f32);
            let p = |xx: usize, yy: usize| img.data[yy * w + xx] as f32;
            let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
            let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
            (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    Ok(GrayImage { width: out.width(), height: out.height(), data })
}

impl Rectification {
    /// Remaps the original left image into the rectified left image (bilinear; black outside).
    ///
    /// # Errors
    /// [`RgbdError::SizeMismatch`] if the image does not match the left camera.
    pub fn rectify_left(&self, img: &GrayImage) -> Result<GrayImage> {
        remap(img, &self.left, &self.map_left, &self.intrinsics)
    }

    /// Remaps the original right image into the rectified right image.
    ///
    /// # Errors
    /// [`RgbdError::SizeMismatch`] if the image does not match the right camera.
    pub fn rectify_right(&self, img: &GrayImage) -> Result<GrayImage> {
        remap(img, &self.right, &self.map_right, &self.intrinsics)
    }

    fn point(&self, cam: &CameraIntrinsics, rot: &Rotation3<f64>, pixel: Point2<f64>) -> Option<Point2<f64>> {
        let r = rot * cam.ray(pixel)?;
        (r.z > 1e-9).then(|| self.intrinsics.project(&Point3::from(r))).flatten()
    }

    /// Where an original left-image pixel lands in the rectified left image.
    pub fn rectify_point_left(&self, pixel: Point2<f64>) -> Option<Point2<f64>> {
        self.point(&self.left, &self.rect_left_from_left, pixel)
    }

    /// Where an original right-image pixel lands in the rectified right image.
    pub fn rectify_point_right(&self, pixel: Point2<f64>) -> Option<Point2<f64>> {
        self.point(&self.right, &self.rect_right_from_right, pixel)
    }

    /// Pose of the rectified left camera in the original left camera frame.
    pub fn left_from_rect_left(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_rotation_matrix(&self.rect_left_from_left.inverse()),
        )
    }

    /// Depth `f · B / d` of a rectified left disparity map, z-buffered into
    /// the original left camera (invalid disparities stay missing).
    ///
    /// # Errors
    /// A disparity map of another size than the rectified images.
    pub fn disparity_to_depth(&self, disparity: &DisparityMap) -> Result<DepthImage> {
        let (w, h) = (self.intrinsics.width(), self.intrinsics.height());
        if (disparity.width(), disparity.height()) != (w, h) {
            return Err(RgbdError::SizeMismatch {
                what: "disparity map vs rectified images".into(),
                expected_width: w,
                expected_height: h,
                found_width: disparity.width(),
                found_height: disparity.height(),
            });
        }
        let fb = self.intrinsics.fx() * self.baseline_m;
        let depth_rect = DepthImage::from_fn(w, h, |x, y| match disparity.get(x, y) {
            Some(d) if d > 0.0 => (fb / d as f64) as f32,
            _ => 0.0,
        });
        reproject_depth(
            &depth_rect,
            &self.intrinsics,
            &self.left,
            &self.left_from_rect_left(),
            &ReprojectOptions::default(),
        )
    }
}
