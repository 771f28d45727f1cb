//! Labelled frames from folders in the APC 2016 vision-toolbox layout (the
//! shared real APC bin, `scene-sim` data sets, a user's own recordings):
//! `frame-N.color.png`, registered `frame-N.depth.png`, `cam.info.txt` and
//! `segm/frame-N.segm.png` (value = 6 × 1-based class index into the data
//! set's full class list, 0 = background). When an `instance/` folder
//! exists (scene-sim writes one), every instance is its own box; otherwise
//! all pixels of a class form one box (the toolbox's one-object-per-class
//! bins).

use std::collections::BTreeSet;
use std::path::Path;

use rgbd_fusion::datasets::apc::ApcScene;
use rgbd_fusion::hha::hha_gupta;
use rgbd_fusion::io::read_gray8_png;
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};

use crate::boxes::{BoxXyxy, boxes_of_labels};
use crate::error::DetectError;
use crate::metrics::GroundTruth;

pub use rgbd_fusion::datasets::apc::TOOLBOX_LABEL_SCALE;

/// One labelled frame.
#[derive(Debug, Clone)]
pub struct LabelledFrame {
    /// Id (running over everything loaded).
    pub image_id: u64,
    /// Frame name, e.g. `frame-000003`.
    pub name: String,
    /// Colour.
    pub rgb: RgbImage,
    /// Registered depth (metres, 0 = missing).
    pub depth: DepthImage,
    /// Colour camera intrinsics.
    pub cam: CameraIntrinsics,
    /// HHA of the registered depth, when asked for.
    pub hha: Option<RgbImage>,
    /// `(class id, box)` per object (class id = index into the class list).
    pub objects: Vec<(usize, BoxXyxy)>,
    /// Classes the container is known to hold (`cam.info.txt`'s object
    /// list, mapped to class ids), for the informed setting.
    pub known: BTreeSet<usize>,
    /// Indices into `objects` the metrics leave out
    /// ([`GroundTruth::difficult`], e.g. slivers of hidden objects); still
    /// trained on. [`load_toolbox_frames`] marks every object of a class
    /// listed in the frame's `segm/NAME.difficult.txt`
    /// ([`rgbd_fusion::datasets::apc::ApcScene::difficult_classes`]).
    pub difficult: BTreeSet<usize>,
}

impl LabelledFrame {
    /// The ground truth as metric input (the objects in `difficult` marked so).
    pub fn ground_truth(&self) -> Vec<GroundTruth> {
        self.objects
            .iter()
            .enumerate()
            .map(|(i, &(class, bbox))| GroundTruth {
                difficult: self.difficult.contains(&i),
                ..GroundTruth::new(self.image_id, class, bbox)
            })
            .collect()
    }
}

/// Reads a class list: one name per line, or the first column of a
/// tab-separated table with a header starting `object` (e.g. the shared
/// `apc2016-objects.tsv`). Blank lines and `#` comments are skipped.
///
/// # Errors
/// I/O errors; [`DetectError::InvalidInput`] for an empty list.
pub fn read_class_list(path: impl AsRef<Path>) -> Result<Vec<String>, DetectError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| DetectError::io(path, e))?;
    let names: Vec<String> = text
        .lines()
        .map(|l| l.split('\t').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty() && !l.starts_with('#') && *l != "object")
        .map(str::to_owned)
        .collect();
    if names.is_empty() {
        return Err(DetectError::InvalidInput(format!("{}: no class names", path.display())));
    }
    Ok(names)
}

/// Loads the frames `range` (indices into the folder's sorted frame list;
/// `None` = all) of a toolbox-layout folder. Frames whose label file is
/// missing are skipped (unlabelled). `first_id` is the first image id.
/// Objects of the classes a frame's `.difficult.txt` lists are
/// [`LabelledFrame::difficult`].
///
/// # Errors
/// Unreadable files, a label value that is not a multiple of 6 or names no
/// class of `classes`, an object of `cam.info.txt` or a `.difficult.txt`
/// not in `classes`, sizes that disagree.
pub fn load_toolbox_frames(
    dir: impl AsRef<Path>,
    classes: &[String],
    range: Option<std::ops::Range<usize>>,
    with_hha: bool,
    first_id: u64,
) -> Result<Vec<LabelledFrame>, DetectError> {
    let scene = ApcScene::open(dir.as_ref())?;
    let known: BTreeSet<usize> = scene.object_class_ids(classes)?.into_iter().collect();
    let range = range.unwrap_or(0..scene.frames().len());
    let mut out = Vec::new();
    for index in range {
        let Some(frame) = scene.labelled_frame(index, classes)? else { continue };
        let rgbd_fusion::datasets::apc::LabelledFrame { name, rgb, depth, labels, cam, difficult } = frame;
        let class_map: Vec<u32> = labels.as_slice().iter().map(|&v| v as u32).collect();
        let instance_path = scene.dir().join("instance").join(format!("{name}.instance.png"));
        let objects: Vec<(usize, BoxXyxy)> = if instance_path.is_file() {
            let inst = read_gray8_png(&instance_path)?;
            let ids: Vec<u32> =
                inst.data.iter().zip(&class_map).map(|(&i, &c)| if c == 0 { 0 } else { i as u32 }).collect();
            boxes_of_labels(&ids, rgb.width())
                .into_iter()
                .filter_map(|(id, b)| {
                    // The class of an instance: the class of its first labelled pixel.
                    let p = ids.iter().position(|&v| v == id)?;
                    Some((class_map[p] as usize - 1, b))
                })
                .collect()
        } else {
            boxes_of_labels(&class_map, rgb.width()).into_iter().map(|(c, b)| (c as usize - 1, b)).collect()
        };
        let hha = if with_hha { Some(hha_gupta(&depth, None, &cam)?) } else { None };
        let marked = objects.iter().enumerate().filter(|(_, (c, _))| difficult.contains(c)).map(|(i, _)| i).collect();
        out.push(LabelledFrame {
            image_id: first_id + out.len() as u64,
            name,
            rgb,
            depth,
            cam,
            hha,
            objects,
            known: known.clone(),
            difficult: marked,
        });
    }
    Ok(out)
}
