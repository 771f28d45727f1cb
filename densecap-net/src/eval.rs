//! Running a detector over labelled frames: caching training features and
//! scoring test frames with every metric of [`crate::metrics`].

use std::time::Instant;

use rgbd_fusion::proposals::{ProposalParams, rgbd_proposals};
use serde::Serialize;

use crate::boxes::BoxXyxy;
use crate::data::LabelledFrame;
use crate::detector::DenseCap;
use crate::error::DetectError;
use crate::features::FeatureExtractor;
use crate::metrics::{ApReading, Detection, F1Precision, coco_ap50, localization_f1, mean_average_precision};
use crate::train::{CachedFeatures, FeatureCache, TrainTarget};

/// Backbone features of `frames` (and their mirror images with `flips`),
/// `progress(done, total)` after each frame.
///
/// # Errors
/// Feature extraction errors.
pub fn cache_frames(
    extractor: &FeatureExtractor,
    frames: &[LabelledFrame],
    flips: bool,
    mut progress: impl FnMut(usize, usize),
) -> Result<FeatureCache, DetectError> {
    let mut cache = FeatureCache::default();
    for (i, f) in frames.iter().enumerate() {
        let mut views = vec![CachedFeatures::new(&extractor.extract(&f.rgb, f.hha.as_ref(), false)?)?];
        if flips {
            views.push(CachedFeatures::new(&extractor.extract(&f.rgb, f.hha.as_ref(), true)?)?);
        }
        cache.push(TrainTarget { image_id: f.image_id, objects: f.objects.clone() }, views);
        progress(i + 1, frames.len());
    }
    Ok(cache)
}

/// RGB-D segment proposals of a frame as boxes (image pixels), for
/// detectors with `depth.external_proposals`.
///
/// # Errors
/// [`DetectError::Rgbd`] for inconsistent sizes or no depth.
pub fn external_proposals(frame: &LabelledFrame, cam: &rgbd_fusion::CameraIntrinsics) -> Result<Vec<BoxXyxy>, DetectError> {
    let props = rgbd_proposals(&frame.rgb, &frame.depth, cam, &ProposalParams::default())?;
    Ok(props.iter().map(|p| BoxXyxy::from_pixel_range(p.bbox[0], p.bbox[1], p.bbox[2], p.bbox[3])).collect())
}

/// Every figure of one evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct EvalResult {
    /// Test frames.
    pub frames: usize,
    /// VOC mAP @ 0.5, uninformed, the paper's reading.
    pub uninformed_map: f32,
    /// VOC mAP @ 0.5, informed (classes known present), the paper's reading.
    pub informed_map: f32,
    /// The same two in the released code's reading.
    pub uninformed_map_released: f32,
    /// Informed, released reading.
    pub informed_map_released: f32,
    /// Localisation F1 (informed detections, precision = IoU).
    pub f1: f32,
    /// Localisation F1 with the released code's precision `|B∩G|/|B|`.
    pub f1_coverage: f32,
    /// COCO AP50 (uninformed), as pycocotools.
    pub coco_ap50: f32,
    /// Median detection time per image (features + heads, both settings counted once), ms.
    pub ms_per_image: f64,
    /// Per-class informed AP (paper reading; `None`: class absent from the test frames).
    pub informed_ap_per_class: Vec<Option<f32>>,
    /// All uninformed detections.
    #[serde(skip)]
    pub detections: Vec<Detection>,
    /// All informed detections.
    #[serde(skip)]
    pub informed_detections: Vec<Detection>,
}

/// Detects on every frame (uninformed and informed) and scores it.
/// `proposals(frame)` gives external proposals (image pixels) when the
/// detector uses them.
///
/// # Errors
/// Extraction and detection errors.
pub fn evaluate(
    extractor: &FeatureExtractor,
    model: &DenseCap,
    frames: &[LabelledFrame],
    mut proposals: impl FnMut(&LabelledFrame) -> Result<Vec<BoxXyxy>, DetectError>,
) -> Result<EvalResult, DetectError> {
    let classes = model.config.classes.len();
    let mut dets = Vec::new();
    let mut informed = Vec::new();
    let mut gts = Vec::new();
    let mut times = Vec::new();
    for f in frames {
        let external = if model.config.depth.external_proposals { proposals(f)? } else { Vec::new() };
        let t = Instant::now();
        let feats = extractor.extract(&f.rgb, f.hha.as_ref(), false)?;
        let d = model.detect(&feats, &external, None, f.image_id)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        dets.extend(d);
        informed.extend(model.detect(&feats, &external, Some(&f.known), f.image_id)?);
        gts.extend(f.ground_truth());
    }
    times.sort_by(f64::total_cmp);
    let inf_paper = mean_average_precision(&informed, &gts, classes, ApReading::Paper);
    Ok(EvalResult {
        frames: frames.len(),
        uninformed_map: mean_average_precision(&dets, &gts, classes, ApReading::Paper).map,
        informed_map: inf_paper.map,
        uninformed_map_released: mean_average_precision(&dets, &gts, classes, ApReading::Released).map,
        informed_map_released: mean_average_precision(&informed, &gts, classes, ApReading::Released).map,
        f1: localization_f1(&informed, &gts, classes, F1Precision::Iou).f1,
        f1_coverage: localization_f1(&informed, &gts, classes, F1Precision::Coverage).f1,
        coco_ap50: coco_ap50(&dets, &gts, classes).map,
        ms_per_image: times.get(times.len() / 2).copied().unwrap_or(0.0),
        informed_ap_per_class: inf_paper.per_class,
        detections: dets,
        informed_detections: informed,
    })
}
