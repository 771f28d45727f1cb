//! `clutter run`: a setup's perception over every frame of a recording
//! (the disaster-response workbench, or any toolbox-layout folder): depth
//! fill and encoding, detector ∥ segmenter, combination; per frame the
//! label image (toolbox encoding, value = 6 × (class + 1)), an overlay
//! picture and the detections; when the recording has labels, the paper's
//! figures on it.

use std::path::Path;

use anyhow::Context as _;
use rgbd_fusion::datasets::apc::{ApcScene, TOOLBOX_LABEL_SCALE};
use rgbd_fusion::io::{GrayImage, write_gray8_png};
use serde::Serialize;

use crate::dataset::DataSet;
use crate::eval::{Figures, Scorer};
use crate::models::{Models, load_frames};
use crate::prepare::{crop_view, prepare_depth};
use crate::recording::{RecordedView, Recording};
use crate::report::{detections_picture, labels_picture, save};

/// One detection in `detections.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunDetection {
    /// Frame name.
    pub frame: String,
    /// Class name.
    pub class: String,
    /// Score.
    pub score: f32,
    /// `[x0, y0, x1, y1]`, colour-image pixels.
    pub bbox: [f32; 4],
}

/// What [`run_recording`] did.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Frames processed.
    pub frames: usize,
    /// Median wall time per stage over the frames, ms.
    pub median_ms: std::collections::BTreeMap<String, f64>,
    /// The figures, when the recording has labels.
    pub figures: Option<Figures>,
}

/// Runs `models`' setup over every frame of the recording `dir`, writing
/// `out/segm/frame-N.segm.png`, `out/overlay/frame-N.png` and
/// `out/detections.json`, and each frame's perception to `recording` when
/// one is given (at its frame number; the camera at its `cam.info.txt`
/// pose, else at the world origin); `progress(done, total)`.
///
/// # Errors
/// An unreadable recording or frame, objects the model does not know, I/O errors.
pub fn run_recording(
    models: &Models,
    dir: &Path,
    out: &Path,
    mut recording: Option<&mut Recording>,
    mut progress: impl FnMut(usize, usize),
) -> anyhow::Result<RunSummary> {
    let setup = &models.manifest.setup;
    let scene = ApcScene::open(dir).with_context(|| format!("opening the recording {}", dir.display()))?;
    for sub in ["segm", "overlay"] {
        std::fs::create_dir_all(out.join(sub)).with_context(|| format!("creating {}", out.join(sub).display()))?;
    }
    let known = scene.object_class_ids(&setup.classes)?;
    let mut times: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    let mut detections = Vec::new();
    let n = scene.frames().len();
    for (i, name) in scene.frames().iter().enumerate() {
        let what = || format!("{}/{name}", dir.display());
        let t = std::time::Instant::now();
        let rgb = scene.color(i).with_context(what)?;
        let depth = scene.registered_depth(i).with_context(what)?;
        let cam = scene.color_intrinsics(rgb.width(), rgb.height())?;
        let (rgb, depth, cam) = crop_view(setup, rgb, depth, cam)?;
        let prepared = prepare_depth(setup, &rgb, &depth, None, &cam).with_context(what)?;
        let p = models.perceive(&rgb, &prepared, &cam, setup.informed.then_some(known.as_slice()))?;
        for (k, v) in [
            ("fill", prepared.fill_ms),
            ("encode", prepared.encode_ms),
            ("detector", p.detector_ms),
            ("segmenter", p.segmenter_ms),
            ("nets_parallel", p.nets_ms),
            ("combine", p.combine_ms),
            ("total", t.elapsed().as_secs_f64() * 1e3),
        ] {
            times.entry(k.to_owned()).or_default().push(v);
        }
        let labels = GrayImage {
            width: rgb.width(),
            height: rgb.height(),
            data: p.labels.as_slice().iter().map(|&v| (v as u8).saturating_mul(TOOLBOX_LABEL_SCALE)).collect(),
        };
        write_gray8_png(out.join("segm").join(format!("{name}.segm.png")), &labels)?;
        if let Some(r) = recording.as_deref_mut() {
            let pose = scene.info().camera_pose(name).copied();
            let view = RecordedView {
                title: format!("{}/{name}", dir.display()),
                rgb: &rgb,
                cam: &cam,
                world_from_camera: pose.unwrap_or_else(nalgebra::Isometry3::identity),
                sensors: vec![],
            };
            let number: i64 = name.trim_start_matches("frame-").parse().unwrap_or(i as i64);
            r.log_frame(&view, number, &prepared, &p)?;
        }
        let overlay =
            detections_picture(&labels_picture(&rgb, &p.labels), &p.detections, crate::report::MIN_DETECTION_SCORE);
        save(&out.join("overlay"), &format!("{name}.png"), &overlay)?;
        detections.extend(p.detections.iter().map(|d| RunDetection {
            frame: name.clone(),
            class: setup.classes[d.class].clone(),
            score: d.score,
            bbox: d.bbox,
        }));
        progress(i + 1, n);
    }
    let path = out.join("detections.json");
    std::fs::write(&path, serde_json::to_string_pretty(&detections)?)
        .with_context(|| format!("writing {}", path.display()))?;
    let median_ms = times.into_iter().map(|(k, mut v)| (k, rgbd_fusion::metrics::percentile(&mut v, 0.5))).collect();
    let figures = match DataSet::open(dir) {
        Ok(set) => {
            let mut scorer = Scorer::default();
            let all: Vec<usize> = (0..set.frames.len()).collect();
            scorer.add(models, &load_frames(setup, &set, &all, 0, |_, _| {})?)?;
            Some(scorer.figures(&setup.classes))
        }
        Err(_) => None,
    };
    Ok(RunSummary { frames: n, median_ms, figures })
}
