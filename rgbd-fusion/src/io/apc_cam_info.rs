//! The APC 2016 vision toolbox's `cam.info.txt` (Princeton/MIT, "3DMatch /
//! APC vision toolbox" layout).
//!
//! The file is a sequence of `# Title` lines, each followed by the rows of a
//! matrix (tab or space separated):
//!
//! ```text
//! # Environment: shelf
//! # Bin ID: B
//! # Objects: ["kleenex_tissue_box","i_am_a_bunny_book"]
//! # Color camera intrinsic matrix            (3 rows)
//! # Depth camera intrinsic matrix            (3 rows)
//! # Depth-to-color camera extrinsic matrix   (4 rows, maps depth-camera points to colour-camera points)
//! # Bin-to-world transformation matrix       (4 rows, optional)
//! # Camera-to-world extrinsic matrix (camera pose) for frame-000000   (4 rows, one per frame)
//! ```

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Matrix4};

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::transform::isometry_from_matrix;

/// Contents of a `cam.info.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct ApcCamInfo {
    /// `shelf` or `tote`, if given.
    pub environment: Option<String>,
    /// Shelf bin letter (`A`–`L`), if given.
    pub bin_id: Option<String>,
    /// Names of the objects in the scene.
    pub objects: Vec<String>,
    /// Colour camera matrix `K`.
    pub color_k: Matrix3<f64>,
    /// Depth camera matrix `K`.
    pub depth_k: Matrix3<f64>,
    /// The "depth-to-color" extrinsics: maps depth-camera points into the
    /// colour camera.
    pub color_from_depth: Isometry3<f64>,
    /// Pose of the container's "bin" frame in the world, if given: for a
    /// shelf bin the centre of the opening's bottom edge, x into the bin, z up
    /// (the APC 2016 toolbox's convention); `scene-sim` writes the floor
    /// centre for containers open at the top.
    pub world_from_bin: Option<Isometry3<f64>>,
    /// Colour camera pose per frame, in file order: (`frame-000000`, pose).
    pub world_from_camera: Vec<(String, Isometry3<f64>)>,
}

const COLOR_K: &str = "color camera intrinsic matrix";
const DEPTH_K: &str = "depth camera intrinsic matrix";
const EXTRINSIC: &str = "depth-to-color camera extrinsic matrix";
const BIN: &str = "bin-to-world transformation matrix";
const POSE: &str = "camera-to-world extrinsic matrix (camera pose) for ";

/// `k` with an image size, refused when its principal point is outside the
/// middle half of that image.
fn sized(k: &Matrix3<f64>, width: u32, height: u32, which: &str) -> Result<CameraIntrinsics> {
    let cam = CameraIntrinsics::from_matrix(k, width, height)?;
    let inside = |c: f64, n: u32| (0.25 * n as f64..=0.75 * n as f64).contains(&c);
    if !(inside(k[(0, 2)], width) && inside(k[(1, 2)], height)) {
        return Err(RgbdError::InvalidArgument(format!(
            "a {width} × {height} {which} image does not fit cam.info.txt's {which} intrinsics \
             (principal point ({:.1}, {:.1}) is not near its centre): an image of another size than the calibration's",
            k[(0, 2)],
            k[(1, 2)]
        )));
    }
    Ok(cam)
}

impl ApcCamInfo {
    /// Reads and parses a `cam.info.txt`.
    ///
    /// # Errors
    /// [`RgbdError::Io`], or as [`parse`](Self::parse).
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| RgbdError::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the text of a `cam.info.txt`; `name` is used in error messages.
    ///
    /// # Errors
    /// [`RgbdError::Parse`] for a short or malformed matrix row or a bad
    /// object list, [`RgbdError::NonFinite`] for NaN/inf entries,
    /// [`RgbdError::NotRigid`] for a transform that is not rigid,
    /// [`RgbdError::Missing`] when a camera matrix or the extrinsics are
    /// absent.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        let lines: Vec<&str> = text.lines().collect();
        let mut environment = None;
        let mut bin_id = None;
        let mut objects = Vec::new();
        let (mut color_k, mut depth_k, mut extr, mut bin) = (None, None, None, None);
        let mut poses = Vec::new();
        let mut i = 0;
        while i < lines.len() {
            let line = lines[i].trim();
            i += 1;
            let Some(title) = line.strip_prefix('#') else {
                if line.is_empty() {
                    continue;
                }
                return Err(RgbdError::parse(name, i, format!("unexpected line outside a matrix: {line:?}")));
            };
            let title = title.trim();
            let lower = title.to_ascii_lowercase();
            if let Some(v) = lower.strip_prefix("environment:") {
                environment = Some(title[title.len() - v.len()..].trim().to_owned());
            } else if let Some(v) = lower.strip_prefix("bin id:") {
                bin_id = Some(title[title.len() - v.len()..].trim().to_owned());
            } else if lower.starts_with("objects:") {
                let list = title["objects:".len()..].trim();
                objects = serde_json::from_str(list)
                    .map_err(|e| RgbdError::parse(name, i, format!("object list is not a JSON string array: {e}")))?;
            } else if lower == COLOR_K {
                color_k = Some(read_matrix(&lines, &mut i, name, title)?);
            } else if lower == DEPTH_K {
                depth_k = Some(read_matrix(&lines, &mut i, name, title)?);
            } else if lower == EXTRINSIC {
                extr = Some(read_rigid(&lines, &mut i, name, title)?);
            } else if lower == BIN {
                bin = Some(read_rigid(&lines, &mut i, name, title)?);
            } else if lower.starts_with(POSE) {
                let frame = title[POSE.len()..].trim().to_owned();
                poses.push((frame, read_rigid(&lines, &mut i, name, title)?));
            }
            // Any other comment line is ignored.
        }
        let missing = |what: &str| RgbdError::Missing { name: name.to_owned(), what: what.to_owned() };
        let color_k = color_k.ok_or_else(|| missing(COLOR_K))?;
        let depth_k = depth_k.ok_or_else(|| missing(DEPTH_K))?;
        // Validate the camera matrices' form now (size is not in the file).
        for (k, title) in [(&color_k, COLOR_K), (&depth_k, DEPTH_K)] {
            CameraIntrinsics::from_matrix(k, 1, 1)
                .map_err(|e| RgbdError::InvalidIntrinsics(format!("{name}: {title}: {e}")))?;
        }
        Ok(ApcCamInfo {
            environment,
            bin_id,
            objects,
            color_k,
            depth_k,
            color_from_depth: extr.ok_or_else(|| missing(EXTRINSIC))?,
            world_from_bin: bin,
            world_from_camera: poses,
        })
    }

    /// Colour intrinsics for images of `width × height` (the file has no size;
    /// the toolbox's images are 640 × 480).
    ///
    /// # Errors
    /// [`RgbdError::InvalidIntrinsics`] for a zero size;
    /// [`RgbdError::InvalidArgument`] for a size the matrix cannot belong to
    /// (see [`depth_intrinsics`](Self::depth_intrinsics)).
    pub fn color_intrinsics(&self, width: u32, height: u32) -> Result<CameraIntrinsics> {
        sized(&self.color_k, width, height, "colour")
    }

    /// Depth intrinsics for images of `width × height`.
    ///
    /// # Errors
    /// [`RgbdError::InvalidIntrinsics`] for a zero size;
    /// [`RgbdError::InvalidArgument`] when the principal point falls outside
    /// the middle half of such an image (a real camera's lies near the
    /// centre), i.e. an image of another size than the calibration's, such as
    /// a 320 × 240 or 1 × 1 frame for a 640 × 480 camera.
    pub fn depth_intrinsics(&self, width: u32, height: u32) -> Result<CameraIntrinsics> {
        sized(&self.depth_k, width, height, "depth")
    }

    /// Colour-camera pose of a frame (e.g. `frame-000003`), if listed.
    pub fn camera_pose(&self, frame: &str) -> Option<&Isometry3<f64>> {
        self.world_from_camera.iter().find(|(f, _)| f == frame).map(|(_, p)| p)
    }

    /// Formats in the toolbox layout (readable by [`parse`](Self::parse)).
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        if let Some(e) = &self.environment {
            let _ = writeln!(s, "# Environment: {e}");
        }
        if let Some(b) = &self.bin_id {
            let _ = writeln!(s, "# Bin ID: {b}");
        }
        let objects = serde_json::to_string(&self.objects).unwrap_or_else(|_| "[]".into());
        let _ = writeln!(s, "# Objects: {objects}\n");
        let mut block = |title: &str, rows: usize, m: &dyn Fn(usize, usize) -> f64| {
            let _ = writeln!(s, "# {title}");
            for r in 0..rows {
                for c in 0..rows {
                    let _ = write!(s, " {:.8e}\t", m(r, c));
                }
                s.push('\n');
            }
            s.push('\n');
        };
        block("Color camera intrinsic matrix", 3, &|r, c| self.color_k[(r, c)]);
        block("Depth camera intrinsic matrix", 3, &|r, c| self.depth_k[(r, c)]);
        let e = self.color_from_depth.to_homogeneous();
        block("Depth-to-color camera extrinsic matrix", 4, &|r, c| e[(r, c)]);
        if let Some(b) = &self.world_from_bin {
            let b = b.to_homogeneous();
            block("Bin-to-world transformation matrix", 4, &|r, c| b[(r, c)]);
        }
        for (frame, pose) in &self.world_from_camera {
            let p = pose.to_homogeneous();
            block(&format!("Camera-to-world extrinsic matrix (camera pose) for {frame}"), 4, &|r, c| p[(r, c)]);
        }
        s
    }

    /// Writes the file.
    ///
    /// # Errors
    /// [`RgbdError::Io`].
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_text()).map_err(|e| RgbdError::io(path, e))
    }
}

/// Reads `N` rows of `N` numbers after a title line, skipping blank lines.
fn read_rows<const N: usize>(lines: &[&str], i: &mut usize, name: &str, title: &str) -> Result<[[f64; N]; N]> {
    let mut m = [[0.0; N]; N];
    let mut row = 0;
    while row < N {
        let Some(line) = lines.get(*i).map(|l| l.trim()) else {
            return Err(RgbdError::parse(
                name,
                *i,
                format!("{title}: expected {N} rows, found {row} before the end of the file"),
            ));
        };
        if line.is_empty() {
            *i += 1;
            continue;
        }
        if line.starts_with('#') {
            return Err(RgbdError::parse(name, *i + 1, format!("{title}: expected {N} rows, found {row}")));
        }
        *i += 1;
        let values: Vec<&str> = line.split_whitespace().collect();
        if values.len() != N {
            return Err(RgbdError::parse(
                name,
                *i,
                format!("{title}: row {} has {} values, expected {N}", row + 1, values.len()),
            ));
        }
        for (c, v) in values.iter().enumerate() {
            let x: f64 =
                v.parse().map_err(|_| RgbdError::parse(name, *i, format!("{title}: {v:?} is not a number")))?;
            if !x.is_finite() {
                return Err(RgbdError::NonFinite { what: format!("{title} ({name}:{})", *i) });
            }
            m[row][c] = x;
        }
        row += 1;
    }
    Ok(m)
}

fn read_matrix(lines: &[&str], i: &mut usize, name: &str, title: &str) -> Result<Matrix3<f64>> {
    let m = read_rows::<3>(lines, i, name, title)?;
    Ok(Matrix3::from_fn(|r, c| m[r][c]))
}

fn read_rigid(lines: &[&str], i: &mut usize, name: &str, title: &str) -> Result<Isometry3<f64>> {
    let m = read_rows::<4>(lines, i, name, title)?;
    isometry_from_matrix(&Matrix4::from_fn(|r, c| m[r][c]), &format!("{name}: {title}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "# Environment: shelf\n# Bin ID: B\n# Objects: [\"a\",\"b\"]\n\n\
# Color camera intrinsic matrix\n 6.1e+02\t0\t2.98e+02\n0 6.1e+02 2.47e+02\n0 0 1\n\n\
# Depth camera intrinsic matrix\n4.7e+02 0 3.1e+02\n0 4.7e+02 2.4e+02\n0 0 1\n\n\
# Depth-to-color camera extrinsic matrix\n1 0 0 0.0257\n0 1 0 -0.0007\n0 0 1 0.004\n0 0 0 1\n\n\
# Camera-to-world extrinsic matrix (camera pose) for frame-000000\n0 0 1 1.1\n-1 0 0 -0.1\n0 -1 0 1.15\n0 0 0 1\n";

    #[test]
    fn an_image_of_another_size_than_the_calibration_is_refused() {
        let info = ApcCamInfo::parse(SAMPLE, "sample").unwrap();
        assert!(info.depth_intrinsics(640, 480).is_ok() && info.color_intrinsics(640, 480).is_ok());
        for (w, h) in [(1, 1), (320, 240), (1920, 1080)] {
            let e = info.depth_intrinsics(w, h).unwrap_err().to_string();
            assert!(e.contains(&format!("{w} × {h} depth image")), "{e}");
            assert!(info.color_intrinsics(w, h).is_err());
        }
    }

    #[test]
    fn parses_and_round_trips() {
        let info = ApcCamInfo::parse(SAMPLE, "sample").unwrap();
        assert_eq!(info.environment.as_deref(), Some("shelf"));
        assert_eq!(info.bin_id.as_deref(), Some("B"));
        assert_eq!(info.objects, vec!["a", "b"]);
        assert_eq!(info.color_k[(0, 2)], 298.0);
        assert_eq!(info.color_from_depth.translation.vector.x, 0.0257);
        assert_eq!(info.world_from_camera.len(), 1);
        assert!(info.camera_pose("frame-000000").is_some());
        let again = ApcCamInfo::parse(&info.to_text(), "again").unwrap();
        assert_eq!(again.objects, info.objects);
        assert!((again.color_k - info.color_k).abs().max() < 1e-9);
        let d = again.world_from_camera[0].1.to_homogeneous() - info.world_from_camera[0].1.to_homogeneous();
        assert!(d.abs().max() < 1e-8);
    }

    #[test]
    fn missing_row_is_a_parse_error() {
        let text = SAMPLE.replace("0 0 1\n\n# Depth camera", "\n# Depth camera");
        match ApcCamInfo::parse(&text, "short") {
            Err(RgbdError::Parse { message, .. }) => assert!(message.contains("expected 3 rows, found 2"), "{message}"),
            other => panic!("{other:?}"),
        }
        // A missing last row at the end of the file.
        let cut = SAMPLE.trim_end().rsplit_once('\n').unwrap().0;
        assert!(matches!(ApcCamInfo::parse(cut, "cut"), Err(RgbdError::Parse { .. })));
    }

    #[test]
    fn nan_and_garbage_are_errors() {
        let nan = SAMPLE.replace("0.0257", "NaN");
        assert!(matches!(ApcCamInfo::parse(&nan, "nan"), Err(RgbdError::NonFinite { .. })));
        let garbage = SAMPLE.replace("0.0257", "abc");
        assert!(matches!(ApcCamInfo::parse(&garbage, "g"), Err(RgbdError::Parse { .. })));
        let short_row = SAMPLE.replace("0 1 0 -0.0007", "0 1 0");
        assert!(matches!(ApcCamInfo::parse(&short_row, "s"), Err(RgbdError::Parse { .. })));
        let not_rigid = SAMPLE.replace("1 0 0 0.0257", "2 0 0 0.0257");
        let e = ApcCamInfo::parse(&not_rigid, "r/cam.info.txt").unwrap_err();
        assert!(matches!(e, RgbdError::NotRigid { .. }) && e.to_string().contains("r/cam.info.txt"), "{e}");
        let singular = SAMPLE.replace("4.7e+02 0 3.1e+02\n0 4.7e+02", "0 0 3.1e+02\n0 4.7e+02");
        let e = ApcCamInfo::parse(&singular, "k/cam.info.txt").unwrap_err();
        assert!(matches!(e, RgbdError::InvalidIntrinsics(_)) && e.to_string().contains("k/cam.info.txt"), "{e}");
        let no_depth =
            SAMPLE.replace("# Depth camera intrinsic matrix\n4.7e+02 0 3.1e+02\n0 4.7e+02 2.4e+02\n0 0 1\n", "");
        assert!(matches!(ApcCamInfo::parse(&no_depth, "m"), Err(RgbdError::Missing { .. })));
        let bad_objects = SAMPLE.replace("[\"a\",\"b\"]", "[a, b");
        assert!(matches!(ApcCamInfo::parse(&bad_objects, "o"), Err(RgbdError::Parse { .. })));
    }
}
