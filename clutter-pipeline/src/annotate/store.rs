//! The labelled folder behind `clutter annotate`: frames, versioned label
//! files written atomically with a backup, the COCO annotations, segments
//! and carried labels.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Context;
use nalgebra::Isometry3;
use rgbd_fusion::carry::{CarryParams, SnapParams, SourceView, carry_labels, snap_to_edges};
use rgbd_fusion::datasets::apc::{ApcScene, TOOLBOX_LABEL_SCALE};
use rgbd_fusion::icp::{IcpFrame, IcpParams, align_frames};
use rgbd_fusion::io::{GrayImage, decode_gray8_png, encode_gray8_png, encode_gray16_png, encode_rgb_png};
use rgbd_fusion::proposals::{ProposalParams, rgbd_proposals};
use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, ReprojectOptions, RgbImage, reproject_depth, viz};
use serde_json::{Value, json};

/// An API failure: HTTP status and a one-line reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    /// HTTP status code.
    pub status: u16,
    /// One line for the client.
    pub message: String,
}

impl ApiError {
    pub(crate) fn new(status: u16, message: impl Into<String>) -> Self {
        ApiError { status, message: message.into() }
    }
}

/// The version tag of an unlabelled frame.
pub const EMPTY_VERSION: &str = "empty";

/// One frame, loaded for carrying labels.
struct Loaded {
    color: RgbImage,
    depth: DepthImage,
    cam: CameraIntrinsics,
    world_from_camera: Option<Isometry3<f64>>,
}

/// A toolbox-layout folder opened for labelling.
pub struct FrameStore {
    dir: PathBuf,
    scene: ApcScene,
    ids: Vec<String>,
    classes: Vec<String>,
    size: (u32, u32),
    /// Serialises saves.
    write_lock: Mutex<()>,
    /// Carried labels per frame id (toolbox-encoded PNG).
    proposed: Mutex<HashMap<String, Vec<u8>>>,
    /// Segment maps per frame id.
    segments: Mutex<HashMap<String, std::sync::Arc<Vec<u16>>>>,
}

impl FrameStore {
    /// Opens `dir` (cam.info.txt, frame-*.color.png, depth, optional `raw/`
    /// and `segm/`) with `classes` as the class list (label value = 6 × the
    /// 1-based index into it).
    ///
    /// # Errors
    /// An unreadable folder or `cam.info.txt`, no frames, a class list that
    /// is empty or too long for the toolbox encoding.
    pub fn open(dir: &Path, classes: Vec<String>) -> anyhow::Result<Self> {
        let scene = ApcScene::open(dir).with_context(|| format!("cannot open {}", dir.display()))?;
        let max = usize::from(u8::MAX / TOOLBOX_LABEL_SCALE);
        anyhow::ensure!(
            !classes.is_empty() && classes.len() <= max,
            "the class list has {} names; the toolbox label encoding holds 1 to {max}",
            classes.len()
        );
        let ids: Vec<String> =
            scene.frames().iter().map(|f| f.strip_prefix("frame-").unwrap_or(f).to_owned()).collect();
        let first = scene.color(0).with_context(|| format!("cannot read the first frame of {}", dir.display()))?;
        std::fs::create_dir_all(dir.join("segm")).with_context(|| format!("cannot create {}/segm", dir.display()))?;
        Ok(FrameStore {
            dir: dir.to_path_buf(),
            scene,
            ids,
            classes,
            size: (first.width(), first.height()),
            write_lock: Mutex::new(()),
            proposed: Mutex::new(HashMap::new()),
            segments: Mutex::new(HashMap::new()),
        })
    }

    /// The class list.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    fn index(&self, id: &str) -> Result<usize, ApiError> {
        self.ids.iter().position(|f| f == id).ok_or_else(|| ApiError::new(404, format!("no frame {id:?}")))
    }

    fn label_path(&self, i: usize) -> PathBuf {
        self.dir.join("segm").join(format!("{}.segm.png", self.scene.frames()[i]))
    }

    /// `{"frames": [{"id", "labelled", "difficult"}], "classes", "objects",
    /// "width", "height"}` (`difficult`: the frame's difficult class names).
    ///
    /// # Errors
    /// 500 naming the file when a frame's `.difficult.txt` cannot be read or
    /// names a class outside the list.
    pub fn frames_json(&self) -> Result<Value, ApiError> {
        let frames = (0..self.ids.len())
            .map(|i| {
                Ok(json!({"id": self.ids[i], "labelled": self.label_path(i).is_file(),
                          "difficult": self.difficult_names(i)?}))
            })
            .collect::<Result<Vec<Value>, ApiError>>()?;
        Ok(json!({"frames": frames, "classes": self.classes, "objects": self.scene.info().objects,
                  "width": self.size.0, "height": self.size.1}))
    }

    /// The difficult class names of frame `i` (its `.difficult.txt`).
    fn difficult_names(&self, i: usize) -> Result<Vec<String>, ApiError> {
        let ids = self.scene.difficult_classes(i, &self.classes).map_err(internal)?;
        Ok(ids.into_iter().map(|k| self.classes[k].clone()).collect())
    }

    /// Sets frame `id`'s difficult classes (objects still labelled and
    /// trained on, left out of detection metrics; `iscrowd` in the COCO
    /// file): writes `segm/NAME.difficult.txt` atomically, or removes it for
    /// an empty list, then the COCO annotations. Returns the names stored
    /// (sorted by class index, without repeats).
    ///
    /// # Errors
    /// 404 for an unknown frame, 400 for a name outside the class list, 500
    /// when writing fails.
    pub fn put_difficult(&self, id: &str, names: &[String]) -> Result<Vec<String>, ApiError> {
        let i = self.index(id)?;
        let mut ks = names
            .iter()
            .map(|n| {
                self.classes
                    .iter()
                    .position(|c| c == n)
                    .ok_or_else(|| ApiError::new(400, format!("{n:?} is not a class")))
            })
            .collect::<Result<Vec<usize>, ApiError>>()?;
        ks.sort_unstable();
        ks.dedup();
        let _guard = self.write_lock.lock().unwrap_or_else(|p| p.into_inner());
        let path = self.scene.difficult_path(i).map_err(internal)?;
        let failed = |e: &dyn std::fmt::Display| {
            ApiError::new(500, format!("cannot save the difficult classes of frame {id}: {e}"))
        };
        if ks.is_empty() {
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(failed(&e)),
                _ => {}
            }
        } else {
            let text = ApcScene::difficult_text(&self.classes, &ks).map_err(internal)?;
            write_atomic(&path, text.as_bytes(), false).map_err(|e| failed(&format!("{e:#}")))?;
        }
        self.write_coco().map_err(|e| ApiError::new(500, format!("saved, but annotations.json failed: {e:#}")))?;
        Ok(ks.into_iter().map(|k| self.classes[k].clone()).collect())
    }

    /// The colour PNG as stored.
    pub fn color_png(&self, id: &str) -> Result<Vec<u8>, ApiError> {
        let i = self.index(id)?;
        let path = self.dir.join(format!("{}.color.png", self.scene.frames()[i]));
        std::fs::read(&path).map_err(|e| ApiError::new(500, format!("cannot read the colour of frame {id}: {e}")))
    }

    /// The depth as a false-colour PNG (0.3–1.5 m).
    pub fn depth_png(&self, id: &str) -> Result<Vec<u8>, ApiError> {
        let f = self.load(self.index(id)?)?;
        encode_rgb_png(&viz::colorize_depth(&f.depth, 0.3, 1.5)).map_err(internal)
    }

    /// The label PNG and its version (a content hash; [`EMPTY_VERSION`]
    /// and an all-background image for an unlabelled frame).
    pub fn labels(&self, id: &str) -> Result<(Vec<u8>, String), ApiError> {
        match self.stored_labels(self.index(id)?)? {
            Some(bytes) => {
                let v = version(&bytes);
                Ok((bytes, v))
            }
            None => {
                let (w, h) = self.size;
                let empty = GrayImage { width: w, height: h, data: vec![0; (w * h) as usize] };
                Ok((encode_gray8_png(&empty).map_err(internal)?, EMPTY_VERSION.to_owned()))
            }
        }
    }

    /// The label file of frame `i` as stored, `None` when there is none.
    fn stored_labels(&self, i: usize) -> Result<Option<Vec<u8>>, ApiError> {
        match std::fs::read(self.label_path(i)) {
            Ok(bytes) => Ok(Some(bytes)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(ApiError::new(500, format!("cannot read the labels of frame {}: {e}", self.ids[i]))),
        }
    }

    /// Saves `body` (an 8-bit label PNG of the frame's size, values 6 × a
    /// class index) as the frame's labels when `if_match` is the version on
    /// disk: temporary file, the old file copied to `.bak`, rename; then the
    /// COCO annotations. Returns the new version.
    ///
    /// # Errors
    /// 404 for an unknown frame, 400 for a bad PNG, size or value, 409 when
    /// the file on disk has another version, 500 when writing fails (the
    /// old file is then untouched).
    pub fn put_labels(&self, id: &str, body: &[u8], if_match: &str) -> Result<String, ApiError> {
        let i = self.index(id)?;
        let image = decode_gray8_png(body, "label PNG", Some(self.size))
            .map_err(|e| ApiError::new(400, format!("bad label PNG: {e}")))?;
        let n = self.classes.len();
        if let Some(v) = image
            .data
            .iter()
            .find(|&&v| !v.is_multiple_of(TOOLBOX_LABEL_SCALE) || usize::from(v / TOOLBOX_LABEL_SCALE) > n)
        {
            return Err(ApiError::new(400, format!("label value {v} is not 6 × a class index of the {n} classes")));
        }
        let _guard = self.write_lock.lock().unwrap_or_else(|p| p.into_inner());
        let current = self.stored_labels(i)?.map_or_else(|| EMPTY_VERSION.to_owned(), |b| version(&b));
        if if_match.trim_matches('"') != current {
            return Err(ApiError::new(
                409,
                format!("the labels of frame {id} changed on disk (version {current}); reload before saving"),
            ));
        }
        let path = self.label_path(i);
        let bytes = encode_gray8_png(&image).map_err(internal)?;
        write_atomic(&path, &bytes, true).map_err(|e| ApiError::new(500, format!("cannot save frame {id}: {e:#}")))?;
        self.write_coco().map_err(|e| ApiError::new(500, format!("saved, but annotations.json failed: {e:#}")))?;
        Ok(version(&bytes))
    }

    /// All label files as COCO `annotations.json` (RLE masks, one
    /// annotation per class present in a frame; `iscrowd` 1 for the frame's
    /// difficult classes).
    fn write_coco(&self) -> anyhow::Result<()> {
        let (w, h) = self.size;
        let (mut images, mut annotations) = (Vec::new(), Vec::new());
        for (i, name) in self.scene.frames().iter().enumerate() {
            let path = self.label_path(i);
            if !path.is_file() {
                continue;
            }
            let labels = rgbd_fusion::io::read_gray8_png(&path)?;
            images.push(json!({"id": i + 1, "file_name": format!("{name}.color.png"), "width": w, "height": h}));
            let difficult = self.scene.difficult_classes(i, &self.classes)?;
            let mut present: Vec<u8> = labels.data.iter().map(|v| v / TOOLBOX_LABEL_SCALE).filter(|&k| k > 0).collect();
            present.sort_unstable();
            present.dedup();
            for k in present {
                let mask: Vec<bool> = labels.data.iter().map(|v| v / TOOLBOX_LABEL_SCALE == k).collect();
                let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
                for (p, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
                    let (x, y) = (p as u32 % w, p as u32 / w);
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                }
                let area = mask.iter().filter(|m| **m).count();
                annotations.push(json!({
                    "id": annotations.len() + 1, "image_id": i + 1, "category_id": k,
                    "iscrowd": u8::from(difficult.contains(&(usize::from(k) - 1))), "area": area,
                    "bbox": [x0, y0, x1 - x0 + 1, y1 - y0 + 1],
                    "segmentation": {"size": [h, w], "counts": scene_sim::dataset::coco_rle(&mask, w as usize, h as usize)},
                }));
            }
        }
        let categories: Vec<Value> =
            self.classes.iter().enumerate().map(|(i, n)| json!({"id": i + 1, "name": n})).collect();
        let coco = json!({"images": images, "annotations": annotations, "categories": categories});
        write_atomic(&self.dir.join("annotations.json"), serde_json::to_string(&coco)?.as_bytes(), false)
    }

    /// The RGB-D proposals of a frame as a 16-bit PNG of segment ids (0 =
    /// none; larger segments first, so a smaller one inside wins), or with
    /// `rgb` as an RGB PNG with id = R + 256 · G (browsers decode 16-bit PNGs
    /// to 8 bits).
    pub fn segments_png(&self, id: &str, rgb: bool) -> Result<Vec<u8>, ApiError> {
        let map = self.segment_map(id)?;
        let (w, h) = self.size;
        if rgb {
            let data: Vec<u8> = map.iter().flat_map(|&s| [(s & 0xff) as u8, (s >> 8) as u8, 0]).collect();
            let image = RgbImage::from_vec(w, h, data).map_err(internal)?;
            return encode_rgb_png(&image).map_err(internal);
        }
        encode_gray16_png(w, h, &map).map_err(internal)
    }

    fn segment_map(&self, id: &str) -> Result<std::sync::Arc<Vec<u16>>, ApiError> {
        if let Some(m) = self.segments.lock().unwrap_or_else(|p| p.into_inner()).get(id) {
            return Ok(std::sync::Arc::clone(m));
        }
        let f = self.load(self.index(id)?)?;
        let mut proposals = rgbd_proposals(&f.color, &f.depth, &f.cam, &ProposalParams::default())
            .map_err(|e| ApiError::new(422, format!("no segments for frame {id}: {e}")))?;
        proposals.sort_by_key(|p| std::cmp::Reverse(p.pixels.len()));
        let (w, h) = self.size;
        let mut map = vec![0u16; (w * h) as usize];
        for (k, p) in proposals.iter().enumerate().take(usize::from(u16::MAX)) {
            for &px in &p.pixels {
                map[px as usize] = k as u16 + 1;
            }
        }
        let map = std::sync::Arc::new(map);
        self.segments.lock().unwrap_or_else(|p| p.into_inner()).insert(id.to_owned(), std::sync::Arc::clone(&map));
        Ok(map)
    }

    /// Carries the labels of the labelled frames `from` into `to` (poses
    /// refined by ICP, edges snapped); the results are kept for
    /// [`FrameStore::proposed_png`]. Returns the frames done and the
    /// milliseconds taken.
    ///
    /// # Errors
    /// 404 for an unknown frame, 400 for an unlabelled source, an empty
    /// list or a frame without a camera pose in `cam.info.txt`.
    pub fn propagate(&self, from: &[String], to: &[String]) -> Result<(Vec<String>, f64), ApiError> {
        let start = Instant::now();
        if from.is_empty() || to.is_empty() {
            return Err(ApiError::new(400, "\"from\" and \"to\" must name frames"));
        }
        let mut sources = Vec::new();
        for id in from {
            let i = self.index(id)?;
            let path = self.label_path(i);
            if !path.is_file() {
                return Err(ApiError::new(400, format!("frame {id} has no labels to carry")));
            }
            let labels = rgbd_fusion::io::read_gray8_png(&path).map_err(internal)?;
            let f = self.load(i)?;
            let pose = f.world_from_camera.ok_or_else(|| no_pose(id))?;
            let classes = ClassMap::new(
                labels.width,
                labels.height,
                labels.data.iter().map(|v| u16::from(v / TOOLBOX_LABEL_SCALE)).collect(),
            )
            .map_err(internal)?;
            sources.push((f, classes, pose));
        }
        let icp = IcpParams::default();
        let source_frames: Vec<IcpFrame> = sources
            .iter()
            .map(|(f, _, _)| IcpFrame::new(&f.depth, &f.cam, icp.normal_radius))
            .collect::<Result<_, _>>()
            .map_err(internal)?;
        let mut done = Vec::new();
        for id in to {
            let t = self.load(self.index(id)?)?;
            let world_from_target = t.world_from_camera.ok_or_else(|| no_pose(id))?;
            let target_frame = IcpFrame::new(&t.depth, &t.cam, icp.normal_radius).map_err(internal)?;
            let mut views = Vec::new();
            for ((f, labels, world_from_source), frame) in sources.iter().zip(&source_frames) {
                let initial = world_from_target.inverse() * world_from_source;
                // Too little overlap for ICP: the recorded pose as it is.
                let pose = align_frames(frame, &target_frame, &initial, &icp).map_or(initial, |r| r.target_from_source);
                views.push(SourceView { labels, depth: &f.depth, cam: &f.cam, target_from_source: pose });
            }
            let carried = carry_labels(&views, &t.depth, &t.cam, &CarryParams::default()).map_err(internal)?;
            let snapped = snap_to_edges(&carried, &t.color, &t.depth, &SnapParams::default()).map_err(internal)?;
            let data: Vec<u8> =
                snapped.as_slice().iter().map(|&k| (k as u8).saturating_mul(TOOLBOX_LABEL_SCALE)).collect();
            let png = encode_gray8_png(&GrayImage { width: snapped.width(), height: snapped.height(), data })
                .map_err(internal)?;
            self.proposed.lock().unwrap_or_else(|p| p.into_inner()).insert(id.clone(), png);
            done.push(id.clone());
        }
        Ok((done, start.elapsed().as_secs_f64() * 1e3))
    }

    /// The carried labels of a frame (toolbox-encoded PNG).
    ///
    /// # Errors
    /// 404 for an unknown frame or one nothing was carried into.
    pub fn proposed_png(&self, id: &str) -> Result<Vec<u8>, ApiError> {
        self.index(id)?;
        self.proposed
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(id)
            .cloned()
            .ok_or_else(|| ApiError::new(404, format!("nothing carried into frame {id} yet (POST /api/propagate)")))
    }

    /// Colour, the densest depth available (the raw depth reprojected with
    /// crack filling when `raw/` has it, else the registered depth), the
    /// colour camera and the recorded pose.
    fn load(&self, i: usize) -> Result<Loaded, ApiError> {
        let what = |e: rgbd_fusion::RgbdError| ApiError::new(500, format!("frame {}: {e}", self.ids[i]));
        let color = self.scene.color(i).map_err(what)?;
        let cam = self.scene.color_intrinsics(color.width(), color.height()).map_err(what)?;
        let depth = match self.scene.raw_depth(i) {
            Ok(raw) => {
                let depth_cam = self.scene.depth_intrinsics(raw.width(), raw.height()).map_err(what)?;
                reproject_depth(
                    &raw,
                    &depth_cam,
                    &cam,
                    &self.scene.info().color_from_depth,
                    &ReprojectOptions::default(),
                )
                .map_err(what)?
            }
            Err(_) => self.scene.registered_depth(i).map_err(what)?,
        };
        let world_from_camera = self.scene.info().camera_pose(&self.scene.frames()[i]).copied();
        Ok(Loaded { color, depth, cam, world_from_camera })
    }
}

fn no_pose(id: &str) -> ApiError {
    ApiError::new(400, format!("cam.info.txt has no camera pose for frame {id}, so labels cannot be carried"))
}

fn internal(e: impl std::fmt::Display) -> ApiError {
    ApiError::new(500, e.to_string())
}

/// FNV-1a 64 of the bytes, as hex: the version tag of a label file.
fn version(bytes: &[u8]) -> String {
    use std::hash::Hasher as _;
    let mut h = fnv::FnvHasher::default();
    h.write(bytes);
    format!("{:016x}", h.finish())
}

/// Writes `bytes` to a temporary file beside `path`, syncs it, keeps the
/// old file as `path.bak` when `backup`, and renames the temporary file
/// over `path`, so `path` always holds either the old or the new content.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8], backup: bool) -> anyhow::Result<()> {
    use std::io::Write;
    let name = path.file_name().and_then(|n| n.to_str()).context("a file name")?;
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let mut f = std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    f.write_all(bytes).and_then(|()| f.sync_all()).with_context(|| format!("cannot write {}", tmp.display()))?;
    drop(f);
    if backup && path.is_file() {
        let bak = path.with_file_name(format!("{name}.bak"));
        std::fs::copy(path, &bak).with_context(|| format!("cannot keep the backup {}", bak.display()))?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
}
