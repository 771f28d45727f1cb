//! The perception step of both setups: the detector and the segmenter run
//! **in parallel** on one frame (the robot ran them on two GPUs; here they
//! share the CPU's threads), then their outputs are combined per pixel.

use std::collections::BTreeSet;
use std::time::Instant;

use rgbd_fusion::{CameraIntrinsics, ClassMap, RgbImage};
use seg_net::{ClassScores, CombineParams, Detection};

use crate::models::Models;
use crate::prepare::PreparedDepth;

/// What perception found in one frame.
#[derive(Debug, Clone)]
pub struct Perception {
    /// Detections, best first (informed when `known` was given).
    pub detections: Vec<Detection>,
    /// Segmentation class probabilities (background first), image size.
    pub segmentation: ClassScores,
    /// The combination of both (the setup's rule).
    pub combined: ClassScores,
    /// Per-pixel arg-max of `combined` (1-based class, 0 = background),
    /// over the known classes when they were given.
    pub labels: ClassMap,
    /// Detector time (backbone, proposals, head), ms.
    pub detector_ms: f64,
    /// Segmenter time (front, trained layers, upsampling), ms.
    pub segmenter_ms: f64,
    /// Wall time of both nets together (they overlap), ms.
    pub nets_ms: f64,
    /// Combination and arg-max, ms.
    pub combine_ms: f64,
}

impl Perception {
    /// The binary mask of 0-based `class` (1.0 on its pixels), row-major.
    pub fn mask(&self, class: usize) -> Vec<f32> {
        let label = class + 1;
        self.labels.as_slice().iter().map(|&v| f32::from(u8::from(usize::from(v) == label))).collect()
    }
}

fn detect(
    models: &Models,
    rgb: &RgbImage,
    depth: &PreparedDepth,
    cam: &CameraIntrinsics,
    known: Option<&[usize]>,
) -> anyhow::Result<Vec<Detection>> {
    let config = &models.detector.config;
    let hha = config.depth.needs_hha().then_some(&depth.image);
    let views = models.extractor.extract_views(rgb, hha, config.inference.flip_test)?;
    let external = if config.depth.external_proposals {
        densecap_net::eval::rgbd_proposal_boxes(rgb, &depth.depth, cam)?
    } else {
        Vec::new()
    };
    let known: Option<BTreeSet<usize>> = known.map(|k| k.iter().copied().collect());
    let dets = models.detector.detect_views(&views, &external, known.as_ref(), 0)?;
    Ok(dets
        .into_iter()
        .map(|d| Detection {
            bbox: d.bbox.to_array(),
            class: d.class,
            score: d.score.clamp(0.0, 1.0),
            class_probs: d.class_probs,
        })
        .collect())
}

impl Models {
    /// Runs both nets on `rgb` with its prepared depth
    /// ([`crate::prepare::prepare_depth`]) and combines them. `known`: the
    /// 0-based classes in the container (the informed setting), or `None`.
    ///
    /// # Errors
    /// Images of sizes that disagree, a known class outside the class list,
    /// network errors.
    pub fn perceive(
        &self,
        rgb: &RgbImage,
        depth: &PreparedDepth,
        cam: &CameraIntrinsics,
        known: Option<&[usize]>,
    ) -> anyhow::Result<Perception> {
        let classes = self.classes().len();
        if let Some(&bad) = known.and_then(|k| k.iter().find(|&&c| c >= classes)) {
            anyhow::bail!("known class {bad} is outside the model's {classes} classes");
        }
        let t = Instant::now();
        let (det, seg) = rayon::join(
            || {
                let t = Instant::now();
                detect(self, rgb, depth, cam, known).map(|d| (d, t.elapsed().as_secs_f64() * 1e3))
            },
            || {
                let t = Instant::now();
                self.segmenter.segment(rgb, Some(&depth.image)).map(|s| (s, t.elapsed().as_secs_f64() * 1e3))
            },
        );
        let nets_ms = t.elapsed().as_secs_f64() * 1e3;
        let ((detections, detector_ms), (segmentation, segmenter_ms)) = (det?, seg?);
        let t = Instant::now();
        let params = CombineParams { rule: self.manifest.setup.combine, ..CombineParams::default() };
        let combined = seg_net::combine::combine(&segmentation, &detections, &params)?;
        let labels = combined.labels(known)?;
        Ok(Perception {
            detections,
            segmentation,
            combined,
            labels,
            detector_ms,
            segmenter_ms,
            nets_ms,
            combine_ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }
}
