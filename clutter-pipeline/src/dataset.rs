//! Labelled frames of a data set folder: one APC-toolbox-layout folder
//! (`cam.info.txt`, `frame-N.*`, `segm/`), or a scene-sim data set root
//! (`dataset.json` and `scene-NNNN/UNIT/` toolbox folders; the first unit
//! folder of each scene, `upper` or `kinect` by preference).

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use rgbd_fusion::datasets::apc::{ApcScene, TOOLBOX_LABEL_SCALE};
use scene_sim::reader::{DatasetDir, MANIFEST_FILE};
use serde::Serialize;

use crate::split::{Split, grouped_iterative_stratification, iterative_stratification};

/// One labelled frame of a data set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameRef {
    /// The toolbox folder.
    pub dir: PathBuf,
    /// Index into that folder's sorted frame list.
    pub index: usize,
    /// Frame name, e.g. `frame-000003`.
    pub name: String,
}

/// How [`DataSet::folds`] keeps frames together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FoldGrouping {
    /// Every scene's frames (views of one arrangement) in one fold: no test
    /// frame shows an arrangement seen in training.
    Scene,
    /// Frames split one by one (views of one scene may be on both sides).
    Frame,
}

/// The labelled frames of a folder, in order, and its class list if it names one.
#[derive(Debug, Clone)]
pub struct DataSet {
    /// Frames with a label file.
    pub frames: Vec<FrameRef>,
    /// `dataset.json`'s class list (scene-sim), if any.
    pub classes: Option<Vec<String>>,
}

impl DataSet {
    /// Opens `root` (module doc).
    ///
    /// # Errors
    /// A folder that is neither layout, unreadable files, no labelled frame.
    pub fn open(root: &Path) -> anyhow::Result<Self> {
        let mut dirs = Vec::new();
        let mut classes = None;
        if root.join("cam.info.txt").is_file() {
            dirs.push(root.to_owned());
        } else if root.join(MANIFEST_FILE).is_file() {
            let data = DatasetDir::open(root)?;
            for s in data.scenes()? {
                dirs.push(data.unit_dir(s, None)?);
            }
            classes = Some(data.classes().to_vec());
        } else {
            bail!(
                "{} is neither a toolbox folder (cam.info.txt) nor a scene-sim data set (dataset.json)",
                root.display()
            );
        }
        let mut frames = Vec::new();
        for dir in dirs {
            let scene = ApcScene::open(&dir).with_context(|| format!("opening {}", dir.display()))?;
            for (index, name) in scene.frames().iter().enumerate() {
                if dir.join("segm").join(format!("{name}.segm.png")).is_file() {
                    frames.push(FrameRef { dir: dir.clone(), index, name: name.clone() });
                }
            }
        }
        if frames.is_empty() {
            bail!("{}: no labelled frame (segm/frame-N.segm.png)", root.display());
        }
        Ok(Self { frames, classes })
    }

    /// A scene id per frame (0, 1, …): the frames of one folder — one
    /// scene-sim scene, one recording of one container — share it.
    pub fn frame_scenes(&self) -> Vec<usize> {
        let mut dirs: Vec<&Path> = Vec::new();
        self.frames
            .iter()
            .map(|f| {
                dirs.iter().position(|d| *d == f.dir).unwrap_or_else(|| {
                    dirs.push(&f.dir);
                    dirs.len() - 1
                })
            })
            .collect()
    }

    /// Stratified `k`-fold split of the frames with label sets
    /// `frame_labels` (from [`DataSet::frame_labels`]; `labels`: class
    /// count), keeping each scene's frames in one fold
    /// (`FoldGrouping::Scene`), or not; `None` picks by scene when the set
    /// has at least `k` scenes and by frame otherwise (a single recording).
    /// Returns the grouping used.
    ///
    /// # Errors
    /// Too few frames or scenes for `k` folds; labels outside the class
    /// list; not one label set per frame.
    pub fn folds(
        &self,
        frame_labels: &[Vec<usize>],
        labels: usize,
        k: usize,
        seed: u64,
        grouping: Option<FoldGrouping>,
    ) -> anyhow::Result<(Split, FoldGrouping)> {
        let scenes = self.frame_scenes();
        let count = scenes.iter().max().map_or(0, |m| m + 1);
        let grouping = grouping.unwrap_or(if count >= k { FoldGrouping::Scene } else { FoldGrouping::Frame });
        let split = match grouping {
            FoldGrouping::Scene => grouped_iterative_stratification(frame_labels, &scenes, labels, k, seed)?,
            FoldGrouping::Frame => {
                anyhow::ensure!(
                    frame_labels.len() == self.frames.len(),
                    "{} label sets for {} frames",
                    frame_labels.len(),
                    self.frames.len()
                );
                iterative_stratification(frame_labels, labels, k, seed)?
            }
        };
        Ok((split, grouping))
    }

    /// The 0-based classes present in each frame's label image (value / 6 − 1).
    ///
    /// # Errors
    /// Unreadable label files or values that are not 6 × a class index.
    pub fn frame_labels(&self) -> anyhow::Result<Vec<Vec<usize>>> {
        let count = self.classes.as_ref().map_or((u8::MAX / TOOLBOX_LABEL_SCALE) as usize, Vec::len);
        let mut scene: Option<ApcScene> = None;
        self.frames
            .iter()
            .map(|f| {
                if scene.as_ref().is_none_or(|s| s.dir() != f.dir) {
                    scene = Some(ApcScene::open(&f.dir)?);
                }
                let s = scene.as_ref().expect("opened");
                let map = s.class_labels(f.index, count).with_context(|| format!("{}/{}", f.dir.display(), f.name))?;
                let mut present = vec![false; map.max_class() as usize + 1];
                map.as_slice().iter().for_each(|&v| present[v as usize] = true);
                Ok((1..present.len()).filter(|&v| present[v]).map(|v| v - 1).collect())
            })
            .collect()
    }
}

/// Parses a frame selection such as `0-6`, `7,9` or `0-2,5` (0-based
/// indices into a data set's `count` labelled frames, ranges inclusive).
///
/// # Errors
/// Malformed text, an empty or inverted range, an index ≥ `count`.
pub fn parse_frame_list(text: &str, count: usize) -> anyhow::Result<Vec<usize>> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim) {
        let (a, b) = part.split_once('-').unwrap_or((part, part));
        let parse = |s: &str| -> anyhow::Result<usize> {
            s.trim().parse().with_context(|| format!("frame list {text:?}: {s:?} is not a frame index"))
        };
        let (a, b) = (parse(a)?, parse(b)?);
        if b < a {
            bail!("frame list {text:?}: range {part} is inverted");
        }
        if b >= count {
            bail!(
                "frame list {text:?}: index {b} but the data set has {count} labelled frames (0–{})",
                count.max(1) - 1
            );
        }
        out.extend(a..=b);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_lists() {
        assert_eq!(parse_frame_list("0-2,5", 10).unwrap(), vec![0, 1, 2, 5]);
        assert_eq!(parse_frame_list("7, 3-4,4", 10).unwrap(), vec![3, 4, 7]);
        assert!(parse_frame_list("3-1", 10).unwrap_err().to_string().contains("inverted"));
        assert!(parse_frame_list("0-10", 10).unwrap_err().to_string().contains("10 labelled frames"));
        assert!(parse_frame_list("a", 10).is_err());
    }

    #[test]
    fn frames_of_one_folder_share_a_scene_id() {
        let frame = |dir: &str, index| FrameRef { dir: PathBuf::from(dir), index, name: format!("frame-{index:06}") };
        let set = DataSet {
            frames: vec![frame("s0/upper", 0), frame("s0/upper", 1), frame("s1/upper", 0), frame("s0/upper", 2)],
            classes: None,
        };
        assert_eq!(set.frame_scenes(), [0, 0, 1, 0]);
    }
}
