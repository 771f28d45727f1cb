//! Labelled frames from folders in the APC 2016 vision-toolbox layout (the
//! shared real APC bin, `scene-sim` data sets, a user's own recordings):
//! `frame-N.color.png`, registered `frame-N.depth.png`, `cam.info.txt` and
//! `segm/frame-N.segm.png` (value = 6 × 1-based class index into the data
//! set's class list, 0 = background).

use std::path::Path;

use rgbd_fusion::datasets::apc::ApcScene;
use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, RgbImage};

use crate::error::SegError;

/// One labelled frame.
#[derive(Debug, Clone)]
pub struct SegFrame {
    /// Frame name, e.g. `frame-000003`.
    pub name: String,
    /// Colour.
    pub rgb: RgbImage,
    /// Registered depth (metres, 0 = missing).
    pub depth: DepthImage,
    /// Colour camera intrinsics.
    pub cam: CameraIntrinsics,
    /// Per-pixel classes (1-based into the class list, 0 = background).
    pub labels: ClassMap,
    /// 0-based classes the container is known to hold (`cam.info.txt`), for
    /// the informed setting.
    pub known: Vec<usize>,
}

/// Loads the frames `range` (indices into the folder's sorted frame list;
/// `None` = all) of a toolbox-layout folder; frames without a label file
/// are skipped.
///
/// # Errors
/// Unreadable files, label values that name no class of `classes`, an
/// object of `cam.info.txt` not in `classes`, sizes that disagree.
pub fn load_toolbox_frames(
    dir: impl AsRef<Path>,
    classes: &[String],
    range: Option<std::ops::Range<usize>>,
) -> Result<Vec<SegFrame>, SegError> {
    let scene = ApcScene::open(dir.as_ref())?;
    let known = scene.object_class_ids(classes)?;
    let range = range.unwrap_or(0..scene.frames().len());
    let mut out = Vec::new();
    for index in range {
        let Some(frame) = scene.labelled_frame(index, classes)? else { continue };
        let rgbd_fusion::datasets::apc::LabelledFrame { name, rgb, depth, labels, cam, .. } = frame;
        out.push(SegFrame { name, rgb, depth, cam, labels, known: known.clone() });
    }
    Ok(out)
}
