//! A scene folder of the APC 2016 vision toolbox layout:
//!
//! ```text
//! cam.info.txt
//! frame-000000.color.png      colour, colour camera
//! frame-000000.depth.png      depth registered to the colour camera (bit-rotated)
//! raw/frame-000000.depth.png  raw depth in the depth camera (bit-rotated, optional)
//! segm/frame-000000.segm.png  labels (optional)
//! segm/frame-000000.difficult.txt  classes to leave out of detection metrics (optional)
//! ```
//!
//! A `.difficult.txt` file lists, one name per line (blank lines and lines
//! starting with `#` skipped), the classes whose objects in that frame are
//! "difficult" in PASCAL VOC's sense — slivers, heavy occlusion: still
//! labelled and trained on, but neither counted nor penalised when
//! detections are scored. `clutter annotate` writes it.

use std::path::{Path, PathBuf};

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::{ClassMap, DepthImage, RgbImage};
use crate::io::{ApcCamInfo, DepthEncoding, GrayImage, read_depth_png, read_gray8_png, read_rgb};

/// Image size of the toolbox's RealSense F200/SR300 streams, used when a
/// scene has no image to read the size from.
pub const APC_IMAGE_SIZE: (u32, u32) = (640, 480);

/// The toolbox's label scale: a stored label value is 6 × the 1-based class index.
pub const TOOLBOX_LABEL_SCALE: u8 = 6;

/// An APC toolbox scene folder.
#[derive(Debug, Clone)]
pub struct ApcScene {
    dir: PathBuf,
    info: ApcCamInfo,
    frames: Vec<String>,
}

impl ApcScene {
    /// Opens a scene: parses `cam.info.txt` and lists the `frame-*.color.png`
    /// files (sorted by name).
    ///
    /// # Errors
    /// [`RgbdError::Io`] when the folder or `cam.info.txt` cannot be read,
    /// parse errors of [`ApcCamInfo::parse`], [`RgbdError::Missing`] when
    /// there are no frames.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        let info = ApcCamInfo::read(dir.join("cam.info.txt"))?;
        let mut frames: Vec<String> = std::fs::read_dir(&dir)
            .map_err(|e| RgbdError::io(&dir, e))?
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".color.png")).map(str::to_owned))
            .filter(|n| n.starts_with("frame-"))
            .collect();
        frames.sort();
        if frames.is_empty() {
            return Err(RgbdError::Missing { name: dir.display().to_string(), what: "frame-*.color.png files".into() });
        }
        Ok(ApcScene { dir, info, frames })
    }

    /// The scene folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
    /// The parsed calibration.
    pub fn info(&self) -> &ApcCamInfo {
        &self.info
    }
    /// Frame names (`frame-000000`, …) in order.
    pub fn frames(&self) -> &[String] {
        &self.frames
    }

    fn frame(&self, index: usize) -> Result<&str> {
        self.frames.get(index).map(String::as_str).ok_or_else(|| {
            RgbdError::InvalidArgument(format!("frame index {index} out of range (scene has {})", self.frames.len()))
        })
    }

    /// Colour image of frame `index`.
    ///
    /// # Errors
    /// Reader errors, or [`RgbdError::InvalidArgument`] for a bad index.
    pub fn color(&self, index: usize) -> Result<RgbImage> {
        read_rgb(self.dir.join(format!("{}.color.png", self.frame(index)?)))
    }

    /// Depth registered to the colour camera.
    ///
    /// # Errors
    /// Reader errors, or [`RgbdError::InvalidArgument`] for a bad index.
    pub fn registered_depth(&self, index: usize) -> Result<DepthImage> {
        read_depth_png(self.dir.join(format!("{}.depth.png", self.frame(index)?)), DepthEncoding::Apc2016BitRotated)
    }

    /// Raw depth in the depth camera (`raw/`).
    ///
    /// # Errors
    /// Reader errors (including [`RgbdError::Io`] when `raw/` is absent), or
    /// [`RgbdError::InvalidArgument`] for a bad index.
    pub fn raw_depth(&self, index: usize) -> Result<DepthImage> {
        read_depth_png(
            self.dir.join("raw").join(format!("{}.depth.png", self.frame(index)?)),
            DepthEncoding::Apc2016BitRotated,
        )
    }

    /// Label image (`segm/`): value / 6 = 1-based index into the
    /// alphabetical APC 2016 object list, 0 = background.
    ///
    /// # Errors
    /// Reader errors, or [`RgbdError::InvalidArgument`] for a bad index.
    pub fn labels(&self, index: usize) -> Result<GrayImage> {
        read_gray8_png(self.dir.join("segm").join(format!("{}.segm.png", self.frame(index)?)))
    }

    /// Class map of frame `index`: per pixel 0 for background or the
    /// 1-based index into a class list of `class_count` names (stored value
    /// / [`TOOLBOX_LABEL_SCALE`]), row-major with the label image's size.
    ///
    /// # Errors
    /// Reader errors; [`RgbdError::InvalidArgument`] for a bad index or a
    /// stored value that is not a multiple of 6 or names no class of the list.
    pub fn class_labels(&self, index: usize, class_count: usize) -> Result<ClassMap> {
        let labels = self.labels(index)?;
        let name = self.frame(index)?;
        let data = labels
            .data
            .iter()
            .map(|&v| {
                let class = (v / TOOLBOX_LABEL_SCALE) as usize;
                if !v.is_multiple_of(TOOLBOX_LABEL_SCALE) || class > class_count {
                    return Err(RgbdError::InvalidArgument(format!(
                        "{name}: label value {v} is not 6 × a class index of the {class_count} classes"
                    )));
                }
                Ok(class as u16)
            })
            .collect::<Result<Vec<u16>>>()?;
        ClassMap::new(labels.width, labels.height, data)
    }

    /// The 0-based indices into `classes` of the objects `cam.info.txt`
    /// lists for this scene (the container's known contents).
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] naming an object not in `classes`.
    pub fn object_class_ids(&self, classes: &[String]) -> Result<Vec<usize>> {
        self.info
            .objects
            .iter()
            .map(|o| {
                classes.iter().position(|c| c == o).ok_or_else(|| {
                    RgbdError::InvalidArgument(format!("{}: object {o} is not in the class list", self.dir.display()))
                })
            })
            .collect()
    }

    /// Whether frame `index` has a label file (`segm/NAME.segm.png`).
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a bad index.
    pub fn is_labelled(&self, index: usize) -> Result<bool> {
        Ok(self.dir.join("segm").join(format!("{}.segm.png", self.frame(index)?)).is_file())
    }

    /// Path of frame `index`'s list of difficult classes
    /// (`segm/NAME.difficult.txt`, present or not).
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a bad index.
    pub fn difficult_path(&self, index: usize) -> Result<PathBuf> {
        Ok(self.dir.join("segm").join(format!("{}.difficult.txt", self.frame(index)?)))
    }

    /// The 0-based indices into `classes` of frame `index`'s difficult
    /// classes (the module docs' `.difficult.txt`; none when the file is
    /// absent), sorted, without repeats.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a bad index, [`RgbdError::Io`] for
    /// an unreadable file, [`RgbdError::Parse`] naming file and line for a
    /// name not in `classes`.
    pub fn difficult_classes(&self, index: usize, classes: &[String]) -> Result<Vec<usize>> {
        let path = self.difficult_path(index)?;
        if !path.is_file() {
            return Ok(Vec::new());
        }
        let text = std::fs::read_to_string(&path).map_err(|e| RgbdError::io(&path, e))?;
        let mut out = Vec::new();
        for (line, name) in text.lines().map(str::trim).enumerate() {
            if name.is_empty() || name.starts_with('#') {
                continue;
            }
            let class = classes.iter().position(|c| c == name).ok_or_else(|| RgbdError::Parse {
                name: path.display().to_string(),
                line: line + 1,
                message: format!("{name} is not in the class list"),
            })?;
            out.push(class);
        }
        out.sort_unstable();
        out.dedup();
        Ok(out)
    }

    /// The text of a `.difficult.txt` listing `ids` (0-based indices into
    /// `classes`, in the given order) under a comment line:
    /// what [`difficult_classes`](Self::difficult_classes) reads back.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for an index outside `classes`.
    pub fn difficult_text(classes: &[String], ids: &[usize]) -> Result<String> {
        let mut text = String::from("# classes left out of detection metrics in this frame\n");
        for &k in ids {
            let name = classes.get(k).ok_or_else(|| {
                RgbdError::InvalidArgument(format!("class index {k} is outside the {} classes", classes.len()))
            })?;
            text.push_str(name);
            text.push('\n');
        }
        Ok(text)
    }

    /// Frame `index` with its colour, registered depth, class map (against
    /// `classes`, see [`class_labels`](Self::class_labels)), difficult
    /// classes ([`difficult_classes`](Self::difficult_classes)) and
    /// intrinsics; `None` for a frame without a label file.
    ///
    /// # Errors
    /// Reader errors; [`RgbdError::InvalidArgument`] for a bad index or a
    /// bad label value; [`RgbdError::SizeMismatch`] when the depth or labels
    /// differ in size from the colour image.
    pub fn labelled_frame(&self, index: usize, classes: &[String]) -> Result<Option<LabelledFrame>> {
        if !self.is_labelled(index)? {
            return Ok(None);
        }
        let name = self.frame(index)?.to_owned();
        let rgb = self.color(index)?;
        let depth = self.registered_depth(index)?;
        let labels = self.class_labels(index, classes.len())?;
        let size = (rgb.width(), rgb.height());
        crate::image::check_size(&format!("{name} depth vs colour"), size, (depth.width(), depth.height()))?;
        crate::image::check_size(&format!("{name} labels vs colour"), size, (labels.width(), labels.height()))?;
        let cam = self.color_intrinsics(rgb.width(), rgb.height())?;
        let difficult = self.difficult_classes(index, classes)?;
        Ok(Some(LabelledFrame { name, rgb, depth, labels, cam, difficult }))
    }

    /// Colour intrinsics with the size of `image`.
    ///
    /// # Errors
    /// [`RgbdError::InvalidIntrinsics`].
    pub fn color_intrinsics(&self, width: u32, height: u32) -> Result<CameraIntrinsics> {
        self.info.color_intrinsics(width, height)
    }

    /// Depth intrinsics for a `width × height` depth image.
    ///
    /// # Errors
    /// [`RgbdError::InvalidIntrinsics`].
    pub fn depth_intrinsics(&self, width: u32, height: u32) -> Result<CameraIntrinsics> {
        self.info.depth_intrinsics(width, height)
    }
}

/// One labelled frame of a toolbox folder, as the networks train on it.
#[derive(Debug, Clone)]
pub struct LabelledFrame {
    /// Frame name (`frame-000000`).
    pub name: String,
    /// Colour image.
    pub rgb: RgbImage,
    /// Depth registered to the colour camera, same size.
    pub depth: DepthImage,
    /// Class map ([`ApcScene::class_labels`]), same size.
    pub labels: ClassMap,
    /// Colour intrinsics at the image's size.
    pub cam: CameraIntrinsics,
    /// 0-based class indices whose objects are difficult in this frame
    /// ([`ApcScene::difficult_classes`]).
    pub difficult: Vec<usize>,
}

/// Result of [`reprojection_check`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReprojectionReport {
    /// Frames processed.
    pub frames: usize,
    /// Pooled error statistics over all frames.
    pub stats: crate::metrics::DepthErrorStats,
    /// Median wall time of the reprojection itself per frame, milliseconds
    /// (file decoding excluded).
    pub median_reproject_ms: f64,
    /// Median wall time per frame including reading both depth PNGs, ms.
    pub median_total_ms: f64,
}

/// Reprojects every frame's raw depth (`raw/`) into the colour camera with
/// the scene's calibration and compares it with the registered depth the
/// toolbox ships — an end-to-end check of intrinsics, extrinsics direction,
/// depth decoding and reprojection on real sensor data.
///
/// # Errors
/// Reader errors for any frame, or reprojection errors.
pub fn reprojection_check(scene: &ApcScene, options: &crate::ReprojectOptions) -> Result<ReprojectionReport> {
    let mut acc = crate::metrics::DepthErrorAccumulator::default();
    let (mut reproject_ms, mut total_ms) = (Vec::new(), Vec::new());
    for i in 0..scene.frames().len() {
        let t0 = std::time::Instant::now();
        let raw = scene.raw_depth(i)?;
        let reference = scene.registered_depth(i)?;
        let depth_cam = scene.depth_intrinsics(raw.width(), raw.height())?;
        let color_cam = scene.color_intrinsics(reference.width(), reference.height())?;
        let t1 = std::time::Instant::now();
        let out = crate::reproject_depth(&raw, &depth_cam, &color_cam, &scene.info().color_from_depth, options)?;
        let t2 = std::time::Instant::now();
        acc.add(&out, &reference)?;
        reproject_ms.push((t2 - t1).as_secs_f32() * 1e3);
        total_ms.push((t2 - t0).as_secs_f32() * 1e3);
    }
    Ok(ReprojectionReport {
        frames: scene.frames().len(),
        stats: acc.finish(),
        median_reproject_ms: crate::metrics::percentile(&mut reproject_ms, 0.5),
        median_total_ms: crate::metrics::percentile(&mut total_ms, 0.5),
    })
}
