//! Camera calibration files of other tools: ROS `CameraInfo` YAML (as
//! written by `camera_calibration` / `camera_info_manager`) and Open3D's
//! `PinholeCameraIntrinsic` JSON.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::camera::{BrownConrady, CameraIntrinsics};
use crate::error::{Result, RgbdError};

#[derive(Serialize, Deserialize)]
struct RosMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct RosCameraInfo {
    image_width: u32,
    image_height: u32,
    #[serde(default)]
    camera_name: String,
    camera_matrix: RosMatrix,
    #[serde(default = "plumb_bob")]
    distortion_model: String,
    distortion_coefficients: Option<RosMatrix>,
    rectification_matrix: Option<RosMatrix>,
    projection_matrix: Option<RosMatrix>,
}

fn plumb_bob() -> String {
    "plumb_bob".into()
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| RgbdError::io(path, e))
}

fn check_matrix(m: &RosMatrix, rows: usize, cols: usize, what: &str, name: &str) -> Result<()> {
    if m.rows != rows || m.cols != cols || m.data.len() != rows * cols {
        return Err(RgbdError::parse(
            name,
            0,
            format!(
                "{what} must be {rows}x{cols} with {} values, got {}x{} with {}",
                rows * cols,
                m.rows,
                m.cols,
                m.data.len()
            ),
        ));
    }
    if m.data.iter().any(|v| !v.is_finite()) {
        return Err(RgbdError::NonFinite { what: format!("{what} in {name}") });
    }
    Ok(())
}

/// Parses a ROS `CameraInfo` YAML text (fields `image_width`,
/// `image_height`, `camera_matrix`, `distortion_model`,
/// `distortion_coefficients`). Returns the intrinsics and the camera name.
///
/// # Errors
/// [`RgbdError::Parse`] for malformed YAML or wrongly sized matrices,
/// [`RgbdError::NonFinite`] for NaN entries, [`RgbdError::InvalidArgument`]
/// for a distortion model other than `plumb_bob` (5 coefficients).
pub fn parse_ros_camera_info(text: &str, name: &str) -> Result<(CameraIntrinsics, String)> {
    let info: RosCameraInfo = serde_yaml_ng::from_str(text).map_err(|e| {
        let line = e.location().map_or(0, |l| l.line());
        RgbdError::parse(name, line, e.to_string())
    })?;
    check_matrix(&info.camera_matrix, 3, 3, "camera_matrix", name)?;
    let k = nalgebra::Matrix3::from_row_slice(&info.camera_matrix.data);
    let mut cam = CameraIntrinsics::from_matrix(&k, info.image_width, info.image_height)?;
    if let Some(d) = info.distortion_coefficients.as_ref().filter(|d| !d.data.is_empty()) {
        if info.distortion_model != "plumb_bob" {
            return Err(RgbdError::InvalidArgument(format!(
                "{name}: distortion model {:?} is not supported (only plumb_bob)",
                info.distortion_model
            )));
        }
        check_matrix(d, 1, 5, "distortion_coefficients", name)?;
        let c = &d.data;
        cam = cam.with_distortion(BrownConrady::from_array([c[0], c[1], c[2], c[3], c[4]]))?;
    }
    for (m, r, c, what) in [
        (&info.rectification_matrix, 3, 3, "rectification_matrix"),
        (&info.projection_matrix, 3, 4, "projection_matrix"),
    ] {
        if let Some(m) = m {
            check_matrix(m, r, c, what, name)?;
        }
    }
    Ok((cam, info.camera_name))
}

/// Reads a ROS `CameraInfo` YAML file, see [`parse_ros_camera_info`].
///
/// # Errors
/// As [`parse_ros_camera_info`], plus [`RgbdError::Io`].
pub fn read_ros_camera_info(path: impl AsRef<Path>) -> Result<(CameraIntrinsics, String)> {
    let path = path.as_ref();
    parse_ros_camera_info(&read_text(path)?, &path.display().to_string())
}

/// Formats intrinsics as a ROS `CameraInfo` YAML text (identity
/// rectification, projection `[K | 0]`).
pub fn ros_camera_info_yaml(cam: &CameraIntrinsics, camera_name: &str) -> String {
    let k = cam.matrix();
    let info = RosCameraInfo {
        image_width: cam.width(),
        image_height: cam.height(),
        camera_name: camera_name.to_owned(),
        camera_matrix: RosMatrix { rows: 3, cols: 3, data: k.transpose().iter().copied().collect() },
        distortion_model: plumb_bob(),
        distortion_coefficients: Some(RosMatrix {
            rows: 1,
            cols: 5,
            data: cam.distortion().copied().unwrap_or_default().to_array().to_vec(),
        }),
        rectification_matrix: Some(RosMatrix {
            rows: 3,
            cols: 3,
            data: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        }),
        projection_matrix: Some(RosMatrix {
            rows: 3,
            cols: 4,
            data: vec![cam.fx(), 0.0, cam.cx(), 0.0, 0.0, cam.fy(), cam.cy(), 0.0, 0.0, 0.0, 1.0, 0.0],
        }),
    };
    serde_yaml_ng::to_string(&info).expect("serialising plain numbers to YAML cannot fail")
}

/// Writes a ROS `CameraInfo` YAML file.
///
/// # Errors
/// [`RgbdError::Io`].
pub fn write_ros_camera_info(path: impl AsRef<Path>, cam: &CameraIntrinsics, camera_name: &str) -> Result<()> {
    let path = path.as_ref();
    std::fs::write(path, ros_camera_info_yaml(cam, camera_name)).map_err(|e| RgbdError::io(path, e))
}

#[derive(Serialize, Deserialize)]
struct Open3dIntrinsic {
    width: u32,
    height: u32,
    /// Column-major 3×3.
    intrinsic_matrix: Vec<f64>,
}

/// Parses Open3D's `PinholeCameraIntrinsic` JSON
/// (`{"width", "height", "intrinsic_matrix": [9 values, column-major]}`).
///
/// # Errors
/// [`RgbdError::Parse`] for malformed JSON or a matrix without 9 values,
/// [`RgbdError::NonFinite`], [`RgbdError::InvalidIntrinsics`].
pub fn parse_open3d_intrinsic(text: &str, name: &str) -> Result<CameraIntrinsics> {
    let j: Open3dIntrinsic = serde_json::from_str(text).map_err(|e| RgbdError::parse(name, e.line(), e.to_string()))?;
    if j.intrinsic_matrix.len() != 9 {
        return Err(RgbdError::parse(
            name,
            0,
            format!("intrinsic_matrix must have 9 values, got {}", j.intrinsic_matrix.len()),
        ));
    }
    let k = nalgebra::Matrix3::from_column_slice(&j.intrinsic_matrix);
    CameraIntrinsics::from_matrix(&k, j.width, j.height)
}

/// Reads an Open3D intrinsic JSON file, see [`parse_open3d_intrinsic`].
///
/// # Errors
/// As [`parse_open3d_intrinsic`], plus [`RgbdError::Io`].
pub fn read_open3d_intrinsic(path: impl AsRef<Path>) -> Result<CameraIntrinsics> {
    let path = path.as_ref();
    parse_open3d_intrinsic(&read_text(path)?, &path.display().to_string())
}

/// Formats intrinsics as Open3D JSON. Distortion is not representable there.
///
/// # Errors
/// [`RgbdError::InvalidArgument`] if the camera has lens distortion (Open3D's
/// pinhole model would silently drop it).
pub fn open3d_intrinsic_json(cam: &CameraIntrinsics) -> Result<String> {
    if cam.distortion().is_some() {
        return Err(RgbdError::InvalidArgument(
            "Open3D pinhole intrinsics cannot store lens distortion; undistort first".into(),
        ));
    }
    let j = Open3dIntrinsic {
        width: cam.width(),
        height: cam.height(),
        intrinsic_matrix: cam.matrix().iter().copied().collect(),
    };
    Ok(serde_json::to_string_pretty(&j).expect("plain numbers serialise"))
}

/// Writes an Open3D intrinsic JSON file.
///
/// # Errors
/// As [`open3d_intrinsic_json`], plus [`RgbdError::Io`].
pub fn write_open3d_intrinsic(path: impl AsRef<Path>, cam: &CameraIntrinsics) -> Result<()> {
    let path = path.as_ref();
    std::fs::write(path, open3d_intrinsic_json(cam)?).map_err(|e| RgbdError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROS: &str = "image_width: 640
image_height: 480
camera_name: sr300_upper
camera_matrix:
  rows: 3
  cols: 3
  data: [615.19519, 0, 298.442688, 0, 615.195251, 247.519196, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1, -0.2, 0.001, 0.002, 0.05]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [615.19519, 0, 298.442688, 0, 0, 615.195251, 247.519196, 0, 0, 0, 1, 0]
";

    #[test]
    fn ros_yaml_round_trip() {
        let (cam, name) = parse_ros_camera_info(ROS, "ros").unwrap();
        assert_eq!(name, "sr300_upper");
        assert_eq!((cam.fx(), cam.cy(), cam.width()), (615.19519, 247.519196, 640));
        assert_eq!(cam.distortion().unwrap().k3, 0.05);
        let (again, _) = parse_ros_camera_info(&ros_camera_info_yaml(&cam, "x"), "again").unwrap();
        assert_eq!(again, cam);
    }

    #[test]
    fn ros_yaml_errors() {
        let short = ROS.replace(
            "data: [615.19519, 0, 298.442688, 0, 615.195251, 247.519196, 0, 0, 1]",
            "data: [615.19519, 0, 298.442688, 0, 615.195251, 247.519196]",
        );
        assert!(matches!(parse_ros_camera_info(&short, "s"), Err(RgbdError::Parse { .. })));
        let nan = ROS.replace("-0.2", ".nan");
        assert!(matches!(parse_ros_camera_info(&nan, "n"), Err(RgbdError::NonFinite { .. })));
        let model = ROS.replace("plumb_bob", "equidistant");
        assert!(matches!(parse_ros_camera_info(&model, "m"), Err(RgbdError::InvalidArgument(_))));
        assert!(matches!(parse_ros_camera_info("image_width: [", "y"), Err(RgbdError::Parse { .. })));
        assert!(parse_ros_camera_info(&ROS.replace("image_width: 640", "image_width: 0"), "z").is_err());
    }

    #[test]
    fn open3d_round_trip_and_errors() {
        let cam = CameraIntrinsics::new(525.0, 526.0, 319.5, 239.5, 640, 480).unwrap();
        let text = open3d_intrinsic_json(&cam).unwrap();
        assert_eq!(parse_open3d_intrinsic(&text, "o3d").unwrap(), cam);
        // Column-major: cx is the 7th value.
        let j = r#"{"width": 640, "height": 480, "intrinsic_matrix": [525.0, 0.0, 0.0, 0.0, 525.0, 0.0, 319.5, 239.5, 1.0]}"#;
        assert_eq!(parse_open3d_intrinsic(j, "j").unwrap().cx(), 319.5);
        let bad = r#"{"width": 640, "height": 480, "intrinsic_matrix": [525.0, 0.0]}"#;
        assert!(matches!(parse_open3d_intrinsic(bad, "b"), Err(RgbdError::Parse { .. })));
        assert!(parse_open3d_intrinsic("{", "t").is_err());
        let distorted = cam.with_distortion(BrownConrady { k1: 0.1, ..Default::default() }).unwrap();
        assert!(open3d_intrinsic_json(&distorted).is_err());
    }
}
