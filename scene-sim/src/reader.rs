//! Reading back a data set that [`crate::dataset::write_dataset`] wrote:
//! its class list, its scene folders and their sensor unit folders, and
//! scene selections such as `0-199,300-599` for training and test splits.
//!
//! ```
//! use scene_sim::reader::SceneSelection;
//!
//! let train: SceneSelection = "0-3,8,2".parse()?;
//! let test: SceneSelection = "4-7".parse()?;
//! assert_eq!(train.indices(), &[0, 1, 2, 3, 8]);
//! assert_eq!(train.shared_with(&test), None);
//! assert_eq!(train.shared_with(&"8-9".parse()?), Some(8));
//! assert!("5-2".parse::<SceneSelection>().is_err());
//! # Ok::<(), scene_sim::dataset::SimError>(())
//! ```

use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde_json::Value;

use crate::dataset::SimError;

/// The manifest's file name in a data set root.
pub const MANIFEST_FILE: &str = "dataset.json";

/// The folder name of scene `index` in a data set root (`scene-0042`).
pub fn scene_folder_name(index: usize) -> String {
    format!("scene-{index:04}")
}

/// The unit folders looked for first when none is named: the dual-SR300
/// rig's upper unit, then the workbench's Kinect.
pub const PREFERRED_UNITS: [&str; 2] = ["upper", "kinect"];

/// A data set root on disk: `dataset.json` and `scene-NNNN/UNIT/` toolbox
/// folders (the [`crate::dataset`] layout).
#[derive(Debug, Clone)]
pub struct DatasetDir {
    root: PathBuf,
    manifest: Value,
    classes: Vec<String>,
}

impl DatasetDir {
    /// Reads `root/dataset.json`.
    ///
    /// # Errors
    /// [`SimError::Io`] when it cannot be read, [`SimError::Manifest`] when
    /// it is not JSON or has no `classes` list of names.
    pub fn open(root: &Path) -> Result<Self, SimError> {
        let path = root.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path).map_err(|source| SimError::Io { path: path.clone(), source })?;
        let manifest: Value = serde_json::from_str(&text)
            .map_err(|e| SimError::Manifest { path: path.clone(), message: e.to_string() })?;
        let classes = manifest["classes"]
            .as_array()
            .and_then(|names| names.iter().map(|c| c.as_str().map(str::to_owned)).collect::<Option<Vec<_>>>())
            .ok_or_else(|| SimError::Manifest { path, message: "no \"classes\" list of names".into() })?;
        Ok(Self { root: root.to_owned(), manifest, classes })
    }

    /// The root folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The class names, in id order (class id `k` is `classes()[k - 1]`;
    /// 0 is background).
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// The parsed `dataset.json`, for the fields without an accessor (per
    /// frame objects, poses, visible fractions).
    pub fn manifest(&self) -> &Value {
        &self.manifest
    }

    /// The folder of scene `index` (whether or not it exists).
    pub fn scene_dir(&self, index: usize) -> PathBuf {
        self.root.join(scene_folder_name(index))
    }

    /// The indices of the scene folders present, ascending (folders named
    /// `scene-` and a number).
    ///
    /// # Errors
    /// [`SimError::Io`] when the root cannot be listed.
    pub fn scenes(&self) -> Result<Vec<usize>, SimError> {
        let io = |source| SimError::Io { path: self.root.clone(), source };
        let mut out = Vec::new();
        for entry in std::fs::read_dir(&self.root).map_err(io)? {
            let entry = entry.map_err(io)?;
            let name = entry.file_name();
            let index = name.to_str().and_then(|n| n.strip_prefix("scene-")).and_then(|n| n.parse().ok());
            if let (Some(index), true) = (index, entry.path().is_dir()) {
                out.push(index);
            }
        }
        out.sort_unstable();
        Ok(out)
    }

    /// The sensor unit folder of scene `index`: `unit` when named, else the
    /// first of [`PREFERRED_UNITS`] present, else the first folder (by
    /// name) with a `cam.info.txt`.
    ///
    /// # Errors
    /// [`SimError::Layout`] when the scene or the named unit is missing, or
    /// the scene has no unit folder with a `cam.info.txt`.
    pub fn unit_dir(&self, index: usize, unit: Option<&str>) -> Result<PathBuf, SimError> {
        let scene = self.scene_dir(index);
        let is_unit = |p: &Path| p.join("cam.info.txt").is_file();
        if let Some(u) = unit {
            let dir = scene.join(u);
            return if is_unit(&dir) {
                Ok(dir)
            } else {
                Err(SimError::Layout(format!("{} has no unit folder {u} with a cam.info.txt", scene.display())))
            };
        }
        if let Some(dir) = PREFERRED_UNITS.iter().map(|u| scene.join(u)).find(|d| is_unit(d)) {
            return Ok(dir);
        }
        let listing = std::fs::read_dir(&scene)
            .map_err(|e| SimError::Layout(format!("scene {index}: cannot list {}: {e}", scene.display())))?;
        let mut dirs: Vec<PathBuf> = listing.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| is_unit(p)).collect();
        dirs.sort();
        dirs.into_iter().next().ok_or_else(|| {
            SimError::Layout(format!("{} has no sensor unit folder with a cam.info.txt", scene.display()))
        })
    }
}

/// Scene indices, ascending, without repeats: what `--train-scenes` and
/// `--test-scenes` take. Parsed from `A-B` (inclusive) parts and single
/// numbers joined by commas (`0-199,300-599`, `4,7`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneSelection(Vec<usize>);

impl SceneSelection {
    /// The indices, ascending.
    pub fn indices(&self) -> &[usize] {
        &self.0
    }

    /// The lowest index in both selections, if any (a test scene that is
    /// also a training scene).
    pub fn shared_with(&self, other: &SceneSelection) -> Option<usize> {
        self.0.iter().copied().find(|s| other.0.binary_search(s).is_ok())
    }
}

impl FromStr for SceneSelection {
    type Err = SimError;

    fn from_str(s: &str) -> Result<Self, SimError> {
        let bad = |why: &str| SimError::InvalidOption(format!("scene selection {s:?}: {why}"));
        let number = |x: &str| x.trim().parse::<usize>().map_err(|_| bad(&format!("{x:?} is not a scene number")));
        let mut out = Vec::new();
        for part in s.split(',') {
            match part.split_once('-') {
                Some((a, b)) => {
                    let (a, b) = (number(a)?, number(b)?);
                    if b < a {
                        return Err(bad(&format!("{part} is empty")));
                    }
                    out.extend(a..=b);
                }
                None => out.push(number(part)?),
            }
        }
        out.sort_unstable();
        out.dedup();
        Ok(Self(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("scene-sim-reader-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn unit(root: &Path, scene: &str, unit: &str) {
        std::fs::create_dir_all(root.join(scene).join(unit)).unwrap();
        std::fs::write(root.join(scene).join(unit).join("cam.info.txt"), "").unwrap();
    }

    #[test]
    fn selections_parse_sort_and_refuse_bad_parts() {
        let s: SceneSelection = "5,0-2,1, 9".parse().unwrap();
        assert_eq!(s.indices(), &[0, 1, 2, 5, 9]);
        assert_eq!("3-3".parse::<SceneSelection>().unwrap().indices(), &[3]);
        for bad in ["", "3-1", "a-4", "1,,2", "-2", "1-"] {
            let e = bad.parse::<SceneSelection>().unwrap_err();
            assert!(matches!(e, SimError::InvalidOption(_)), "{bad}: {e}");
        }
        assert_eq!(s.shared_with(&"3-4,9".parse().unwrap()), Some(9));
        assert_eq!(s.shared_with(&"3-4".parse().unwrap()), None);
    }

    #[test]
    fn a_data_set_root_lists_scenes_and_picks_unit_folders() {
        let root = scratch("root");
        std::fs::write(root.join("dataset.json"), r#"{"classes": ["a", "b"], "frames": []}"#).unwrap();
        unit(&root, "scene-0000", "upper");
        unit(&root, "scene-0000", "lower");
        unit(&root, "scene-0002", "kinect");
        unit(&root, "scene-0003", "zeta");
        unit(&root, "scene-0003", "alpha");
        std::fs::create_dir_all(root.join("scene-0004/upper")).unwrap(); // no cam.info.txt
        std::fs::create_dir_all(root.join("scene-notes")).unwrap();
        std::fs::write(root.join("scene-0005"), "a file").unwrap();
        let d = DatasetDir::open(&root).unwrap();
        assert_eq!(d.classes(), &["a".to_owned(), "b".to_owned()]);
        assert_eq!(d.scenes().unwrap(), vec![0, 2, 3, 4]);
        assert_eq!(d.unit_dir(0, None).unwrap(), root.join("scene-0000/upper"));
        assert_eq!(d.unit_dir(0, Some("lower")).unwrap(), root.join("scene-0000/lower"));
        assert_eq!(d.unit_dir(2, None).unwrap(), root.join("scene-0002/kinect"));
        assert_eq!(d.unit_dir(3, None).unwrap(), root.join("scene-0003/alpha"));
        for (scene, unit) in [(0, Some("kinect")), (1, None), (4, None)] {
            assert!(matches!(d.unit_dir(scene, unit), Err(SimError::Layout(_))), "scene {scene} unit {unit:?}");
        }
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_bad_manifest_is_a_typed_error() {
        let root = scratch("manifest");
        assert!(matches!(DatasetDir::open(&root), Err(SimError::Io { .. })));
        for text in ["not json", r#"{"frames": []}"#, r#"{"classes": ["a", 3]}"#] {
            std::fs::write(root.join("dataset.json"), text).unwrap();
            let e = DatasetDir::open(&root).unwrap_err();
            assert!(matches!(&e, SimError::Manifest { path, .. } if path.ends_with("dataset.json")), "{text}: {e}");
        }
        std::fs::remove_dir_all(&root).unwrap();
    }
}
