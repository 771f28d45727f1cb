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
use crate::svm::{RegionSample, SvmClassifier, SvmParams, TailorCache, depth_primitives, region_input, region_owners};
use crate::train::{CachedFeatures, FeatureCache, TrainTarget};
use crate::views::ScoredView;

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
pub fn external_proposals(frame: &LabelledFrame) -> Result<Vec<BoxXyxy>, DetectError> {
    rgbd_proposal_boxes(&frame.rgb, &frame.depth, &frame.cam)
}

/// RGB-D segment proposals of colour `rgb` with registered `depth` as boxes
/// (image pixels), with the default proposal parameters.
///
/// # Errors
/// [`DetectError::Rgbd`] for inconsistent sizes or no depth.
pub fn rgbd_proposal_boxes(
    rgb: &rgbd_fusion::RgbImage,
    depth: &rgbd_fusion::DepthImage,
    cam: &rgbd_fusion::CameraIntrinsics,
) -> Result<Vec<BoxXyxy>, DetectError> {
    let props = rgbd_proposals(rgb, depth, cam, &ProposalParams::default())?;
    Ok(props.iter().map(|p| BoxXyxy::from_pixel_range(p.bbox[0], p.bbox[1], p.bbox[2], p.bbox[3])).collect())
}

/// Which classifier scores the regions.
#[derive(Debug, Clone, Copy)]
pub enum Classifier<'a> {
    /// The recognition head's softmax.
    Softmax,
    /// Plain one-vs-rest SVMs.
    Svm(&'a SvmClassifier),
    /// SVMs trained just in time per container on these samples.
    SvmTailor(&'a [RegionSample], SvmParams),
}

/// SVM training regions of `frames` (whose features are `cache`, in the
/// same order; unflipped views only): per object its ground-truth box and
/// up to `params.positives_per_object` RPN proposals that overlap it
/// best ([`region_owners`]), and up to `params.negatives_per_image` background
/// proposals per frame.
///
/// # Errors
/// Detection errors; a cache that does not match the frames.
pub fn svm_samples(
    model: &DenseCap,
    frames: &[LabelledFrame],
    cache: &FeatureCache,
    params: &SvmParams,
) -> Result<Vec<RegionSample>, DetectError> {
    use rand::seq::SliceRandom;
    use rand::{SeedableRng, rngs::StdRng};
    if frames.len() != cache.items.len() {
        return Err(DetectError::InvalidInput(format!("{} frames but {} cached", frames.len(), cache.items.len())));
    }
    let mut rng = StdRng::seed_from_u64(params.seed);
    let device = burn::tensor::Device::default();
    let mut out = Vec::new();
    for (f, (_, views)) in frames.iter().zip(&cache.items) {
        for v in views.iter().filter(|v| !v.is_flipped()) {
            let feats = v.to_features(&device);
            let (sx, sy) = feats.scale_to_image();
            let iw = feats.input_size.0 as u32;
            let mut boxes: Vec<BoxXyxy> = model.proposals(&feats)?.into_iter().map(|p| p.bbox).collect();
            for (_, g) in &f.objects {
                let g = g.scaled(1.0 / sx, 1.0 / sy);
                boxes.push(if feats.flipped { g.flipped_x(iw) } else { g });
            }
            let regions = model.regions_of(&feats, boxes)?;
            let image_boxes = regions.image_boxes(&feats);
            // The object each region overlaps best, if by at least the positive IoU.
            let owner = region_owners(&image_boxes, &f.objects, params.positive_min_iou);
            let k = regions.feature_len();
            let gt_start = owner.len() - f.objects.len();
            let mut negatives: Vec<usize> = (0..gt_start).filter(|&i| owner[i].is_none()).collect();
            negatives.shuffle(&mut rng);
            negatives.truncate(params.negatives_per_image);
            // Per object: its ground-truth box and a few proposals that overlap it.
            let mut keep: Vec<usize> = (gt_start..owner.len()).collect();
            for o in 0..f.objects.len() {
                let mut pos: Vec<usize> = (0..gt_start).filter(|&i| owner[i] == Some(o)).collect();
                pos.shuffle(&mut rng);
                pos.truncate(params.positives_per_object);
                keep.extend(pos);
            }
            keep.extend(negatives);
            for i in keep {
                let prim = depth_primitives(&image_boxes[i], &f.depth, &f.cam);
                let x = region_input(&regions.features[i * k..(i + 1) * k], prim);
                out.push(RegionSample { x, class: owner[i].map(|o| f.objects[o].0) });
            }
        }
    }
    Ok(out)
}

/// SVM inputs of every region of a frame.
fn svm_inputs(
    regions: &crate::detector::Regions,
    feats: &crate::features::Features,
    f: &LabelledFrame,
) -> Vec<Vec<f32>> {
    let k = regions.feature_len();
    regions
        .image_boxes(feats)
        .iter()
        .enumerate()
        .map(|(i, b)| region_input(&regions.features[i * k..(i + 1) * k], depth_primitives(b, &f.depth, &f.cam)))
        .collect()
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
    /// Share of the ground-truth objects (difficult ones left out) that
    /// some box the recognition head sees (RPN proposals plus external
    /// ones, before refinement) overlaps at IoU ≥ 0.5 and ≥ 0.7: what the
    /// head could find at best. `None` without such objects.
    pub proposal_recall: Option<[f32; 2]>,
    /// All uninformed detections.
    #[serde(skip)]
    pub detections: Vec<Detection>,
    /// All informed detections.
    #[serde(skip)]
    pub informed_detections: Vec<Detection>,
}

/// Detects on every frame (uninformed and informed) and scores it.
/// `proposals(frame)` gives external proposals (image pixels) when the
/// detector uses them. A tailored SVM has no uninformed reading (it is
/// trained for the container's objects): both readings then use it. With
/// the model's [`crate::InferenceParams::flip_test`] each frame's mirror
/// is a second view (timed with it; proposal recall counts the plain
/// view's proposals).
///
/// # Errors
/// Extraction and detection errors.
pub fn evaluate(
    extractor: &FeatureExtractor,
    model: &DenseCap,
    frames: &[LabelledFrame],
    classifier: Classifier<'_>,
    mut proposals: impl FnMut(&LabelledFrame) -> Result<Vec<BoxXyxy>, DetectError>,
) -> Result<EvalResult, DetectError> {
    let mut tailor = TailorCache::default();
    let classes = model.config.classes.len();
    let mut dets = Vec::new();
    let mut informed = Vec::new();
    let mut gts = Vec::new();
    let mut times = Vec::new();
    let (mut covered, mut regular) = ([0usize; 2], 0usize);
    for f in frames {
        let external = if model.config.depth.external_proposals { proposals(f)? } else { Vec::new() };
        let t = Instant::now();
        let views = extractor.extract_views(&f.rgb, f.hha.as_ref(), model.config.inference.flip_test)?;
        let mut scored = Vec::with_capacity(views.len());
        for feats in &views {
            let regions = model.regions(feats, &external)?;
            let probs = match classifier {
                Classifier::Softmax => regions.probs.clone(),
                Classifier::Svm(svm) => svm.score(&svm_inputs(&regions, feats, f)),
                Classifier::SvmTailor(samples, params) => {
                    tailor.get(samples, classes, &f.known, &params)?.score(&svm_inputs(&regions, feats, f))
                }
            };
            let mut known_probs = probs.clone();
            if !matches!(classifier, Classifier::SvmTailor(..)) {
                crate::detector::restrict_rows(&mut known_probs, classes, &f.known);
            }
            scored.push((regions, probs, known_probs));
        }
        let view = |i: usize, informed: bool| {
            let (regions, probs, known) = &scored[i];
            ScoredView { features: &views[i], regions, probs: if informed { known } else { probs } }
        };
        let plain: Vec<ScoredView<'_>> = (0..views.len()).map(|i| view(i, false)).collect();
        dets.extend(model.finish_views(&plain, f.image_id)?);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        let known: Vec<ScoredView<'_>> = (0..views.len()).map(|i| view(i, true)).collect();
        informed.extend(model.finish_views(&known, f.image_id)?);
        let seen = scored[0].0.image_boxes(&views[0]);
        for g in f.ground_truth() {
            if !g.difficult {
                let best = seen.iter().map(|b| b.iou(&g.bbox)).fold(0.0f32, f32::max);
                covered[0] += usize::from(best >= 0.5);
                covered[1] += usize::from(best >= 0.7);
                regular += 1;
            }
            gts.push(g);
        }
    }
    times.sort_by(f64::total_cmp);
    let proposal_recall = (regular > 0).then(|| covered.map(|c| c as f32 / regular as f32));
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
        proposal_recall,
        detections: dets,
        informed_detections: informed,
    })
}
