//! Writing rendered scenes as a data set: one folder per scene and unit in
//! the APC 2016 vision-toolbox layout (readable by
//! `rgbd_fusion::datasets::apc::ApcScene`), a `dataset.json` manifest and a
//! COCO-style `annotations.json` (boxes and RLE masks).
//!
//! ```text
//! OUT/dataset.json
//! OUT/annotations.json
//! OUT/scene-0000/upper/cam.info.txt
//! OUT/scene-0000/upper/frame-000000.color.png       colour
//! OUT/scene-0000/upper/frame-000000.depth.png       sensor depth registered to colour (bit-rotated, 0.1 mm)
//! OUT/scene-0000/upper/raw/frame-000000.depth.png   sensor depth in the depth camera
//! OUT/scene-0000/upper/segm/frame-000000.segm.png   class id × 6 (APC convention)
//! OUT/scene-0000/upper/instance/frame-000000.instance.png   instance id
//! OUT/scene-0000/upper/gt/frame-000000.depth.png    exact depth in the colour camera
//! OUT/scene-0000/upper/gt/raw-frame-000000.depth.png exact depth in the depth camera
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Isometry3;
use rayon::prelude::*;
use rgbd_fusion::io::{ApcCamInfo, DepthEncoding, GrayImage, write_depth_png, write_gray8_png, write_rgb_png};
use rgbd_fusion::{DepthImage, ReprojectOptions, reproject_depth};
use serde_json::{Value, json};

use crate::objects::{APC2016_CLASSES, WORKBENCH_CLASSES};
use crate::render::{Frame, Rig, render, sample_view};
use crate::scene::{Scene, SceneKind};
use crate::sensor::SensorParams;

/// Errors of the data set writer and reader.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// File system or encoding failure.
    #[error(transparent)]
    Rgbd(#[from] rgbd_fusion::RgbdError),
    /// Could not create a folder or write a file.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// Bad options.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A `dataset.json` that is not JSON or lacks a field.
    #[error("{path}: {message}")]
    Manifest {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A data set folder without the scene or unit folder asked for.
    #[error("{0}")]
    Layout(String),
}

/// What to generate.
#[derive(Debug, Clone)]
pub struct DatasetOptions {
    /// Scene kind.
    pub kind: SceneKind,
    /// Total frames.
    pub frames: usize,
    /// Viewpoints rendered per scene (a new scene every this many frames).
    pub views_per_scene: usize,
    /// Base seed: scene `k` uses `seed + k`.
    pub seed: u64,
    /// Sensor rig (default: [`Rig::default_for`] the kind).
    pub rig: Rig,
}

impl DatasetOptions {
    /// Defaults for a kind: 5 views per scene, the kind's rig, realistic sensors.
    pub fn new(kind: SceneKind, frames: usize, seed: u64) -> Self {
        DatasetOptions { kind, frames, views_per_scene: 5, seed, rig: Rig::default_for(kind, SensorParams::default()) }
    }
}

/// What was written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DatasetSummary {
    /// Frames written.
    pub frames: usize,
    /// Scenes generated.
    pub scenes: usize,
    /// Output folder.
    pub out: PathBuf,
}

/// 4 × 4 row-major matrix of an isometry, for JSON.
pub fn matrix(iso: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = iso.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn mkdir(p: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(p).map_err(|e| SimError::Io { path: p.to_owned(), source: e })
}

fn write_text(p: &Path, text: &str) -> Result<(), SimError> {
    std::fs::write(p, text).map_err(|e| SimError::Io { path: p.to_owned(), source: e })
}

/// Depths beyond the 16-bit range of the toolbox encoding (6.5535 m) are
/// written as missing.
fn encodable(d: &DepthImage) -> DepthImage {
    DepthImage::from_fn(d.width(), d.height(), |x, y| d.get(x, y).filter(|&z| z < 6.5).unwrap_or(0.0))
}

/// Class names of a kind (class id = index + 1).
pub fn class_names(kind: SceneKind) -> Vec<&'static str> {
    match kind {
        SceneKind::Workbench => WORKBENCH_CLASSES.iter().map(|c| c.name).collect(),
        _ => APC2016_CLASSES.iter().map(|c| c.name).collect(),
    }
}

/// COCO run-length encoding (column-major, starting with a run of zeros).
pub fn coco_rle(mask: &[bool], width: usize, height: usize) -> Vec<u32> {
    let mut counts = Vec::new();
    let (mut current, mut run) = (false, 0u32);
    for x in 0..width {
        for y in 0..height {
            let m = mask[y * width + x];
            if m != current {
                counts.push(run);
                run = 0;
                current = m;
            }
            run += 1;
        }
    }
    counts.push(run);
    counts
}

struct SceneOutput {
    frames: Vec<Value>,
    images: Vec<Value>,
    annotations: Vec<Value>,
}

fn write_scene(
    out: &Path,
    opts: &DatasetOptions,
    scene_index: usize,
    first_frame: usize,
    n_frames: usize,
    done: &AtomicUsize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<SceneOutput, SimError> {
    let scene = Scene::generate(opts.kind, opts.seed.wrapping_add(scene_index as u64));
    let scene_name = crate::reader::scene_folder_name(scene_index);
    let names = class_names(opts.kind);
    let mut frames_json = Vec::new();
    let mut images = Vec::new();
    let mut annotations = Vec::new();
    let mut rendered: Vec<(String, Frame)> = Vec::new();
    for v in 0..n_frames {
        let view = sample_view(&scene, opts.seed.wrapping_mul(1_000_003).wrapping_add((scene_index * 1000 + v) as u64));
        let frame =
            render(&scene, &opts.rig, &view, opts.seed ^ ((scene_index * 1000 + v) as u64).wrapping_mul(0x2545_F491));
        rendered.push((format!("frame-{v:06}"), frame));
    }
    for (u, unit) in opts.rig.units.iter().enumerate() {
        let dir = out.join(&scene_name).join(&unit.name);
        for sub in ["raw", "segm", "instance", "gt"] {
            mkdir(&dir.join(sub))?;
        }
        let mut info = ApcCamInfo {
            environment: Some(format!("{:?}", opts.kind).to_lowercase()),
            bin_id: None,
            objects: scene.objects.iter().filter(|o| o.class_id > 0).map(|o| o.class_name.to_owned()).collect(),
            color_k: unit.color.matrix(),
            depth_k: unit.depth.matrix(),
            color_from_depth: unit.color_from_depth,
            world_from_bin: Some(toolbox_bin_frame(&scene.container)),
            world_from_camera: Vec::new(),
        };
        for (fname, frame) in &rendered {
            let uf = &frame.units[u];
            info.world_from_camera.push((fname.clone(), uf.world_from_color));
            write_rgb_png(dir.join(format!("{fname}.color.png")), &uf.color)?;
            let registered = reproject_depth(
                &uf.depth_sensor,
                &unit.depth,
                &unit.color,
                &unit.color_from_depth,
                &ReprojectOptions::default(),
            )?;
            let enc = DepthEncoding::Apc2016BitRotated;
            write_depth_png(dir.join(format!("{fname}.depth.png")), &encodable(&registered), enc)?;
            write_depth_png(dir.join("raw").join(format!("{fname}.depth.png")), &encodable(&uf.depth_sensor), enc)?;
            write_depth_png(dir.join("gt").join(format!("{fname}.depth.png")), &encodable(&uf.depth_exact_color), enc)?;
            write_depth_png(dir.join("gt").join(format!("raw-{fname}.depth.png")), &encodable(&uf.depth_exact), enc)?;
            let (w, h) = (unit.color.width(), unit.color.height());
            write_gray8_png(
                dir.join("segm").join(format!("{fname}.segm.png")),
                &GrayImage { width: w, height: h, data: uf.class.iter().map(|&c| c.saturating_mul(6)).collect() },
            )?;
            write_gray8_png(
                dir.join("instance").join(format!("{fname}.instance.png")),
                &GrayImage { width: w, height: h, data: uf.instance.iter().map(|&i| i.min(255) as u8).collect() },
            )?;
            let image_id = (first_frame + rendered.iter().position(|(n, _)| n == fname).unwrap_or(0))
                * opts.rig.units.len()
                + u
                + 1;
            images.push(json!({"id": image_id, "file_name": format!("{scene_name}/{}/{fname}.color.png", unit.name), "width": w, "height": h}));
            for t in &uf.objects {
                let (Some(b), true) = (t.visible_box, t.class_id > 0) else { continue };
                let mask: Vec<bool> = uf.instance.iter().map(|&i| i == t.instance_id).collect();
                annotations.push(json!({
                    "image_id": image_id,
                    "category_id": t.class_id,
                    "instance_id": t.instance_id,
                    "bbox": [b[0], b[1], b[2] - b[0] + 1, b[3] - b[1] + 1],
                    "area": t.visible_pixels,
                    "iscrowd": 0,
                    "visible_fraction": t.visible_fraction,
                    "segmentation": {"size": [h, w], "counts": coco_rle(&mask, w as usize, h as usize)},
                }));
            }
        }
        info.write(dir.join("cam.info.txt"))?;
    }
    for (fname, frame) in &rendered {
        let objects: Vec<Value> = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let per_unit: Vec<Value> = frame.units.iter().map(|u| json!({"unit": u.name, "visible_fraction": u.objects[i].visible_fraction, "visible_box": u.objects[i].visible_box, "visible_pixels": u.objects[i].visible_pixels})).collect();
                json!({"instance_id": o.instance_id, "class_id": o.class_id, "class_name": if o.class_id > 0 { names[o.class_id as usize - 1] } else { "distractor" }, "world_from_object": matrix(&o.world_from_object), "views": per_unit})
            })
            .collect();
        frames_json.push(json!({"scene": scene_name, "frame": fname, "world_from_reference": matrix(&frame.world_from_reference), "objects": objects}));
        progress(done.fetch_add(1, Ordering::SeqCst) + 1);
    }
    Ok(SceneOutput { frames: frames_json, images, annotations })
}

/// Generates and writes a data set; `progress` is called with the number of
/// frames done so far (from worker threads).
///
/// # Errors
/// [`SimError`] on I/O failure or invalid options.
pub fn write_dataset(
    out: &Path,
    opts: &DatasetOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<DatasetSummary, SimError> {
    if opts.frames == 0 || opts.views_per_scene == 0 {
        return Err(SimError::InvalidOption("frames and views_per_scene must be positive".into()));
    }
    mkdir(out)?;
    let scenes = opts.frames.div_ceil(opts.views_per_scene);
    let done = AtomicUsize::new(0);
    let parts: Vec<SceneOutput> = (0..scenes)
        .into_par_iter()
        .map(|s| {
            let first = s * opts.views_per_scene;
            let n = opts.views_per_scene.min(opts.frames - first);
            write_scene(out, opts, s, first, n, &done, progress)
        })
        .collect::<Result<_, _>>()?;
    let names = class_names(opts.kind);
    let units: Vec<Value> = opts
        .rig
        .units
        .iter()
        .map(|u| {
            json!({"name": u.name, "technology": u.technology, "color_intrinsics": u.color, "depth_intrinsics": u.depth,
                   "color_from_depth": matrix(&u.color_from_depth), "reference_from_color": matrix(&u.reference_from_color)})
        })
        .collect();
    let mut frames = Vec::new();
    let mut images = Vec::new();
    let mut annotations = Vec::new();
    for p in parts {
        frames.extend(p.frames);
        images.extend(p.images);
        annotations.extend(p.annotations);
    }
    for (i, a) in annotations.iter_mut().enumerate() {
        a["id"] = json!(i + 1);
    }
    let manifest = json!({
        "kind": opts.kind, "seed": opts.seed, "frames": frames.len(), "classes": names,
        "units": units, "sensor": opts.rig.sensor, "frame_list": frames,
    });
    write_text(&out.join(crate::reader::MANIFEST_FILE), &serde_json::to_string_pretty(&manifest).expect("json"))?;
    let categories: Vec<Value> = names.iter().enumerate().map(|(i, n)| json!({"id": i + 1, "name": n})).collect();
    let coco = json!({"images": images, "annotations": annotations, "categories": categories});
    write_text(&out.join("annotations.json"), &serde_json::to_string(&coco).expect("json"))?;
    Ok(DatasetSummary { frames: opts.frames, scenes, out: out.to_owned() })
}

/// The toolbox's "bin" frame of a container: for a shelf bin the centre of
/// the opening's bottom edge (x into the bin, z up; the APC 2016 toolbox's
/// and `ur10-kinematics`' `ShelfBin` convention), for a container open at
/// the top the centre of its floor.
fn toolbox_bin_frame(c: &crate::scene::Container) -> Isometry3<f64> {
    match c.open_side {
        crate::scene::OpenSide::Front => {
            c.world_from_container * nalgebra::Translation3::new(-0.5 * c.size_m.x, 0.0, 0.0)
        }
        crate::scene::OpenSide::Top => c.world_from_container,
    }
}
