//! Point clouds to PLY (ASCII or binary little-endian), readable by
//! MeshLab, CloudCompare, Open3D and PCL.

use std::io::Write;
use std::path::Path;

use crate::error::{Result, RgbdError};
use crate::pointcloud::PointCloud;

/// PLY body encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyFormat {
    /// Human-readable text.
    Ascii,
    /// `binary_little_endian 1.0`: compact and fast.
    BinaryLittleEndian,
}

/// Writes a point cloud as PLY to any writer: `float x y z` and, when the
/// cloud has colours, `uchar red green blue`.
///
/// # Errors
/// [`RgbdError::BufferLength`] when colours do not match points, or the
/// writer's I/O error as [`RgbdError::Io`] (path `<writer>`).
pub fn write_ply_to(mut w: impl Write, cloud: &PointCloud, format: PlyFormat) -> Result<()> {
    cloud.validate()?;
    let io = |e| RgbdError::io("<writer>", e);
    let fmt = match format {
        PlyFormat::Ascii => "ascii",
        PlyFormat::BinaryLittleEndian => "binary_little_endian",
    };
    let colored = !cloud.colors.is_empty();
    let mut header = format!(
        "ply\nformat {fmt} 1.0\ncomment written by rgbd-fusion\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        cloud.len()
    );
    if colored {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    header.push_str("end_header\n");
    w.write_all(header.as_bytes()).map_err(io)?;
    let mut buf = Vec::with_capacity(64 * 1024);
    for (i, p) in cloud.points.iter().enumerate() {
        match format {
            PlyFormat::Ascii => {
                let _ = write!(buf, "{} {} {}", p.x, p.y, p.z);
                if colored {
                    let c = cloud.colors[i];
                    let _ = write!(buf, " {} {} {}", c[0], c[1], c[2]);
                }
                buf.push(b'\n');
            }
            PlyFormat::BinaryLittleEndian => {
                for v in [p.x, p.y, p.z] {
                    buf.extend_from_slice(&v.to_le_bytes());
                }
                if colored {
                    buf.extend_from_slice(&cloud.colors[i]);
                }
            }
        }
        if buf.len() > 60 * 1024 {
            w.write_all(&buf).map_err(io)?;
            buf.clear();
        }
    }
    w.write_all(&buf).map_err(io)?;
    w.flush().map_err(io)
}

/// Writes a point cloud to a PLY file, see [`write_ply_to`].
///
/// # Errors
/// As [`write_ply_to`], with the file's path in I/O errors.
pub fn write_ply(path: impl AsRef<Path>, cloud: &PointCloud, format: PlyFormat) -> Result<()> {
    let path = path.as_ref();
    let file = std::fs::File::create(path).map_err(|e| RgbdError::io(path, e))?;
    write_ply_to(std::io::BufWriter::new(file), cloud, format).map_err(|e| match e {
        RgbdError::Io { source, .. } => RgbdError::io(path, source),
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CameraIntrinsics, DepthImage, RgbImage};
    use nalgebra::{Isometry3, Point3};

    fn cloud() -> PointCloud {
        let cam = CameraIntrinsics::new(2.0, 2.0, 0.5, 0.5, 2, 2).unwrap();
        let depth = DepthImage::from_vec(2, 2, vec![1.0, 0.0, 2.0, 4.0]).unwrap();
        let color = RgbImage::from_vec(2, 2, (0..12).collect()).unwrap();
        PointCloud::from_depth(&depth, &cam, Some(&color), &Isometry3::identity()).unwrap()
    }

    #[test]
    fn depth_to_cloud_is_analytic() {
        let c = cloud();
        assert_eq!(c.len(), 3);
        // Pixel (0,0) at 1 m: x = (0 - 0.5) * 1 / 2.
        assert_eq!(c.points[0], Point3::new(-0.25, -0.25, 1.0));
        assert_eq!(c.points[2], Point3::new(1.0, 1.0, 4.0));
        assert_eq!(c.colors[1], [6, 7, 8]);
    }

    #[test]
    fn ascii_and_binary_bodies() {
        let c = cloud();
        let mut ascii = Vec::new();
        write_ply_to(&mut ascii, &c, PlyFormat::Ascii).unwrap();
        let text = String::from_utf8(ascii).unwrap();
        let body: Vec<&str> = text.split("end_header\n").nth(1).unwrap().lines().collect();
        assert!(text.contains("element vertex 3"));
        assert_eq!(body, vec!["-0.25 -0.25 1 0 1 2", "-0.5 0.5 2 6 7 8", "1 1 4 9 10 11"]);

        let mut bin = Vec::new();
        write_ply_to(&mut bin, &c, PlyFormat::BinaryLittleEndian).unwrap();
        let split = bin.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let body = &bin[split..];
        assert_eq!(body.len(), 3 * 15);
        assert_eq!(f32::from_le_bytes(body[30..34].try_into().unwrap()), 1.0);
        assert_eq!(&body[42..45], &[9, 10, 11]);
    }

    #[test]
    fn mismatched_colours_are_rejected() {
        let mut c = cloud();
        c.colors.pop();
        assert!(matches!(write_ply_to(Vec::new(), &c, PlyFormat::Ascii), Err(RgbdError::BufferLength { .. })));
    }
}
