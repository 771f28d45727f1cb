//! The detector's last step, [`DenseCap::finish`]: candidate boxes from the
//! recognition head's regions, per-class NMS (and box voting), back to image
//! pixels — for one view of an image or for several merged
//! ([`crate::InferenceParams::flip_test`]: the image and its mirror).

use std::collections::BTreeSet;

use rgbd_fusion::RgbImage;

use crate::boxes::{BoxXyxy, nms, vote_box};
use crate::config::BOX_VOTE_IOU;
use crate::detector::{DenseCap, Regions, restrict_rows};
use crate::error::DetectError;
use crate::features::{FeatureExtractor, Features};
use crate::metrics::Detection;

/// One view's recognition output, ready for [`DenseCap::finish_views`].
#[derive(Debug, Clone, Copy)]
pub struct ScoredView<'a> {
    /// The view's features (mirrored or not).
    pub features: &'a Features,
    /// The recognition head's regions on them.
    pub regions: &'a Regions,
    /// `[r, classes + 1]` scores of the regions, background first (the
    /// softmax's, restricted or not, or another classifier's).
    pub probs: &'a [f32],
}

impl FeatureExtractor {
    /// The views of one image a detector runs on: its features, then with
    /// `flip_test` (a model's [`crate::InferenceParams::flip_test`]) those of its
    /// left–right mirror.
    ///
    /// # Errors
    /// As [`FeatureExtractor::extract`].
    pub fn extract_views(
        &self,
        rgb: &RgbImage,
        hha: Option<&RgbImage>,
        flip_test: bool,
    ) -> Result<Vec<Features>, DetectError> {
        let mut views = vec![self.extract(rgb, hha, false)?];
        if flip_test {
            views.push(self.extract(rgb, hha, true)?);
        }
        Ok(views)
    }
}

impl DenseCap {
    /// Detections in the original image's pixels.
    ///
    /// `external`: extra proposals in image pixels (see [`DenseCap::regions`]).
    /// `known`: the informed setting — only these classes compete for each
    /// box (class distribution renormalised over them and background).
    ///
    /// # Errors
    /// Features that do not fit; non-finite external boxes.
    pub fn detect(
        &self,
        features: &Features,
        external: &[BoxXyxy],
        known: Option<&BTreeSet<usize>>,
        image_id: u64,
    ) -> Result<Vec<Detection>, DetectError> {
        self.detect_views(std::slice::from_ref(features), external, known, image_id)
    }

    /// [`DenseCap::detect`] on several views of one image (from
    /// [`FeatureExtractor::extract_views`]), their candidates merged by
    /// [`DenseCap::finish_views`].
    ///
    /// # Errors
    /// No views, views of different images or input sizes, features that
    /// do not fit, non-finite external boxes.
    pub fn detect_views(
        &self,
        views: &[Features],
        external: &[BoxXyxy],
        known: Option<&BTreeSet<usize>>,
        image_id: u64,
    ) -> Result<Vec<Detection>, DetectError> {
        let mut scored = Vec::with_capacity(views.len());
        for f in views {
            let regions = self.regions(f, external)?;
            let mut probs = regions.probs.clone();
            if let Some(known) = known {
                restrict_rows(&mut probs, regions.classes, known);
            }
            scored.push((regions, probs));
        }
        let views: Vec<ScoredView<'_>> = views
            .iter()
            .zip(&scored)
            .map(|(features, (regions, probs))| ScoredView { features, regions, probs })
            .collect();
        self.finish_views(&views, image_id)
    }

    /// Detections from regions scored by `probs` (`[r, classes + 1]`,
    /// background first; the softmax's or another classifier's): box
    /// refinement, per-class NMS, back to image pixels, best first.
    pub fn finish(&self, features: &Features, regions: &Regions, probs: &[f32], image_id: u64) -> Vec<Detection> {
        self.merge(&[ScoredView { features, regions, probs }], image_id)
    }

    /// [`DenseCap::finish`] over several views of one image: every view's
    /// refined boxes, mirrored ones mirrored back, are one candidate set
    /// per class for the final NMS (and box voting), so an object both
    /// views find is one detection at the better view's score.
    ///
    /// # Errors
    /// [`DetectError::InvalidInput`] for no views, or views that disagree
    /// in image or network-input size or in their class count.
    pub fn finish_views(&self, views: &[ScoredView<'_>], image_id: u64) -> Result<Vec<Detection>, DetectError> {
        let Some(first) = views.first() else {
            return Err(DetectError::InvalidInput("no views to detect on".into()));
        };
        for v in views {
            let (f, g) = (v.features, first.features);
            if (f.image_size, f.input_size) != (g.image_size, g.input_size) {
                return Err(DetectError::InvalidInput(format!(
                    "views of different images: {:?} (input {:?}) and {:?} (input {:?})",
                    g.image_size, g.input_size, f.image_size, f.input_size
                )));
            }
            let rows = v.regions.boxes.len();
            if v.regions.classes != first.regions.classes
                || v.probs.len() != rows * (v.regions.classes + 1)
                || v.regions.deltas.len() != 4 * rows
            {
                return Err(DetectError::InvalidInput(format!(
                    "a view's scores do not fit its {rows} regions of {} classes",
                    v.regions.classes
                )));
            }
        }
        Ok(self.merge(views, image_id))
    }

    /// [`DenseCap::finish_views`] on views known to agree.
    fn merge(&self, views: &[ScoredView<'_>], image_id: u64) -> Vec<Detection> {
        let Some(first) = views.first() else { return Vec::new() };
        let classes = first.regions.classes;
        let (sx, sy) = first.features.scale_to_image();
        let (iw, ih) = (first.features.input_size.0 as u32, first.features.input_size.1 as u32);
        let image_size = first.features.image_size;
        let params = &self.config.inference;
        let mut dets: Vec<Detection> = Vec::new();
        for c in 0..classes {
            // Candidates in unmirrored network-input pixels, with their view and row.
            let (mut cand_boxes, mut cand_scores, mut cand_rows) = (Vec::new(), Vec::new(), Vec::new());
            for (v, view) in views.iter().enumerate() {
                let regions = view.regions;
                for (i, (b, d)) in regions.boxes.iter().zip(regions.deltas.chunks_exact(4)).enumerate() {
                    let p = view.probs[i * (classes + 1) + c + 1];
                    if p.is_nan() || p < params.min_score {
                        continue;
                    }
                    let b = BoxXyxy::decode(b, [d[0], d[1], d[2], d[3]]).clip(iw, ih);
                    if b.is_valid() {
                        cand_boxes.push(if view.features.flipped { b.flipped_x(iw) } else { b });
                        cand_scores.push(p);
                        cand_rows.push((v, i));
                    }
                }
            }
            for k in nms(&cand_boxes, &cand_scores, params.final_nms_iou, usize::MAX) {
                let (v, i) = cand_rows[k];
                let b = if params.box_voting {
                    vote_box(&cand_boxes, &cand_scores, k, BOX_VOTE_IOU)
                } else {
                    cand_boxes[k]
                };
                dets.push(Detection {
                    image_id,
                    class: c,
                    score: cand_scores[k],
                    bbox: b.scaled(sx, sy).clip(image_size.0, image_size.1),
                    class_probs: views[v].probs[i * (classes + 1) + 1..(i + 1) * (classes + 1)].to_vec(),
                });
            }
        }
        dets.sort_by(|a, b| b.score.total_cmp(&a.score));
        dets.truncate(params.max_detections);
        dets
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::{Device, Tensor};

    use super::*;
    use crate::config::{DenseCapConfig, InferenceParams};

    fn model_and_view(flipped: bool) -> (DenseCap, Features) {
        let device = Device::default();
        let mut config = DenseCapConfig::fast(vec!["a".into(), "b".into()]);
        config.longest_side_px = 160;
        let features = Features {
            tensor: Tensor::zeros([1, config.frozen_channels(), 8, 10], &device),
            fine: None,
            input_size: (160, 128),
            image_size: (320, 256),
            flipped,
        };
        (DenseCap::new(config, &device).unwrap(), features)
    }

    fn regions(boxes: Vec<BoxXyxy>, probs: Vec<f32>) -> Regions {
        let deltas = vec![0.0; 4 * boxes.len()];
        Regions { boxes, probs, deltas, features: Vec::new(), classes: 2 }
    }

    #[test]
    fn a_mirrored_view_merges_into_the_plain_one() {
        let (mut model, plain) = model_and_view(false);
        let (_, mirrored) = model_and_view(true);
        // Class a at x 20–60 in the plain view; the mirrored view sees it at
        // 159 − 60 … 159 − 20 = 99–139, shifted 8 px: 91–131 ↔ 28–68 unmirrored.
        let a = regions(vec![BoxXyxy::new(20.0, 20.0, 60.0, 60.0)], vec![0.4, 0.6, 0.0]);
        let b = regions(
            vec![BoxXyxy::new(91.0, 20.0, 131.0, 60.0), BoxXyxy::new(0.0, 80.0, 30.0, 120.0)],
            vec![0.8, 0.2, 0.0, 0.1, 0.0, 0.9],
        );
        let views = [
            ScoredView { features: &plain, regions: &a, probs: &a.probs },
            ScoredView { features: &mirrored, regions: &b, probs: &b.probs },
        ];
        let close = |b: BoxXyxy, want: [f32; 4]| b.to_array().iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-3);
        // Image pixels are twice the input's: x' = (x + 0.5)·2 − 0.5.
        let px = |v: [f32; 4]| v.map(|x| (x + 0.5) * 2.0 - 0.5);
        let merged = model.finish_views(&views, 7).unwrap();
        let got: Vec<(usize, f32)> = merged.iter().map(|d| (d.class, d.score)).collect();
        assert_eq!(got, [(1, 0.9), (0, 0.6)], "one class-a detection from two views");
        assert!(close(merged[1].bbox, px([20.0, 20.0, 60.0, 60.0])), "{:?}", merged[1].bbox);
        assert_eq!(merged[1].class_probs, [0.6, 0.0], "the kept candidate's own distribution");
        // The class-b box, mirrored back: 159 − 30 … 159 − 0 = 129–159.
        assert!(close(merged[0].bbox, px([129.0, 80.0, 159.0, 120.0])), "{:?}", merged[0].bbox);
        model.set_inference(InferenceParams { box_voting: true, ..model.config.inference }).unwrap();
        let voted = model.finish_views(&views, 7).unwrap();
        // (0.6·20 + 0.2·28) / 0.8 = 22: the mirrored view votes.
        assert!(close(voted[1].bbox, px([22.0, 20.0, 62.0, 60.0])), "{:?}", voted[1].bbox);
        // One view through finish_views is finish.
        let one = model.finish_views(&views[..1], 7).unwrap();
        assert_eq!(one, model.finish(&plain, &a, &a.probs, 7));
    }

    #[test]
    fn views_that_disagree_are_refused() {
        let (model, plain) = model_and_view(false);
        let a = regions(vec![BoxXyxy::new(20.0, 20.0, 60.0, 60.0)], vec![0.4, 0.6, 0.0]);
        assert!(matches!(model.finish_views(&[], 0), Err(DetectError::InvalidInput(_))));
        let other = Features { image_size: (640, 512), ..plain.clone() };
        let views = [
            ScoredView { features: &plain, regions: &a, probs: &a.probs },
            ScoredView { features: &other, regions: &a, probs: &a.probs },
        ];
        let e = model.finish_views(&views, 0).unwrap_err();
        assert!(e.to_string().contains("different images"), "{e}");
        let short = [ScoredView { features: &plain, regions: &a, probs: &a.probs[..2] }];
        assert!(matches!(model.finish_views(&short, 0), Err(DetectError::InvalidInput(_))));
        assert!(matches!(model.detect_views(&[], &[], None, 0), Err(DetectError::InvalidInput(_))));
    }
}
