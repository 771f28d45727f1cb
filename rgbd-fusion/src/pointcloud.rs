//! Organised depth → 3-D point clouds.

use nalgebra::{Isometry3, Point2, Point3};

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::{DepthImage, RgbImage, check_size};
use crate::transform::check_isometry;

/// An unorganised point cloud with optional per-point colour.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// Points in metres.
    pub points: Vec<Point3<f32>>,
    /// One colour per point, or empty.
    pub colors: Vec<[u8; 3]>,
}

impl PointCloud {
    /// Back-projects every valid depth pixel; optionally colours each point
    /// from a colour image registered to the depth image (same size), and
    /// transforms the points with `frame_from_camera` (identity keeps them in
    /// the camera frame).
    ///
    /// # Errors
    /// [`RgbdError::SizeMismatch`] if the depth or colour image does not match
    /// the intrinsics, [`RgbdError::NonFinite`] for a NaN transform.
    pub fn from_depth(
        depth: &DepthImage,
        intrinsics: &CameraIntrinsics,
        color: Option<&RgbImage>,
        frame_from_camera: &Isometry3<f64>,
    ) -> Result<Self> {
        depth.check_size(intrinsics.width(), intrinsics.height(), "depth image vs intrinsics")?;
        if let Some(c) = color {
            check_size("colour image vs depth image", (depth.width(), depth.height()), (c.width(), c.height()))?;
        }
        check_isometry(frame_from_camera, "frame_from_camera")?;
        let mut cloud = PointCloud::default();
        let w = depth.width() as usize;
        for (i, &z) in depth.as_slice().iter().enumerate() {
            if z <= 0.0 {
                continue;
            }
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            let p = intrinsics.back_project(Point2::new(x as f64, y as f64), z as f64);
            if !p.x.is_finite() {
                continue;
            }
            cloud.points.push((frame_from_camera * p).cast::<f32>());
            if let Some(c) = color.and_then(|c| c.pixel(x, y)) {
                cloud.colors.push(c);
            }
        }
        Ok(cloud)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Checks that colours are either absent or one per point.
    ///
    /// # Errors
    /// [`RgbdError::BufferLength`] otherwise.
    pub fn validate(&self) -> Result<()> {
        if !self.colors.is_empty() && self.colors.len() != self.points.len() {
            return Err(RgbdError::BufferLength {
                what: "point colours".into(),
                expected: self.points.len(),
                found: self.colors.len(),
            });
        }
        Ok(())
    }
}
