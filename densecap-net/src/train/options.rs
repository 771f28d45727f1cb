//! Training options: loss weights, samplers, the schedule (see the parent
//! module for what each stage does with them).

use serde::{Deserialize, Serialize};

use crate::error::DetectError;
use crate::schedule::LrSchedule;

/// Loss weights (DenseCap's released defaults; classification 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossWeights {
    /// RPN box regression ("mid box-reg", 0.05).
    pub mid_box: f32,
    /// RPN objectness ("mid objectness", 0.1).
    pub mid_objectness: f32,
    /// Final box refinement ("end box-reg", 0.1).
    pub end_box: f32,
    /// Final objectness ("end objectness", 0.1).
    pub end_objectness: f32,
    /// Classification (1).
    pub classification: f32,
    /// L2 weight decay on the box-regression layers (5e-5).
    pub box_weight_decay: f32,
}

impl Default for LossWeights {
    fn default() -> Self {
        Self {
            mid_box: 0.05,
            mid_objectness: 0.1,
            end_box: 0.1,
            end_objectness: 0.1,
            classification: 1.0,
            box_weight_decay: 5e-5,
        }
    }
}

impl LossWeights {
    /// Multiplies both box-regression weights ([`LossWeights::mid_box`],
    /// [`LossWeights::end_box`]) by `factor`, the examples'
    /// `--box-loss-scale`; the other weights and the weight decay stay.
    pub fn scale_box(&mut self, factor: f32) {
        self.mid_box *= factor;
        self.end_box *= factor;
    }
}

/// Training options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Passes over the training images.
    pub epochs: usize,
    /// Learning-rate schedule.
    pub lr: LrSchedule,
    /// Also train on the mirrored images (a second cached feature map per image).
    pub flips: bool,
    /// Seed of the sampling and dropout.
    pub seed: u64,
    /// RPN boxes sampled per image (DenseCap: 256).
    pub rpn_samples: usize,
    /// Largest positive share of them (0.5).
    pub rpn_positive_fraction: f32,
    /// Anchor IoU above which an anchor is positive (0.7).
    pub rpn_positive_iou: f32,
    /// Anchor IoU below which an anchor is negative (0.3).
    pub rpn_negative_iou: f32,
    /// Each ground truth's best anchor is positive whatever its IoU;
    /// `true` makes every anchor tied with it positive too (Faster R-CNN's
    /// rule: a box smaller than the anchors lies inside several of one
    /// shape, all with the same IoU), `false` only one (DenseCap's).
    #[serde(default)]
    pub rpn_tied_positives: bool,
    /// Regions sampled for the recognition head per image
    /// ([`TrainConfig::short`]: 128).
    pub head_samples: usize,
    /// Largest positive share of them ([`TrainConfig::short`]: 0.5,
    /// DenseCap's).
    pub head_positive_fraction: f32,
    /// IoU at which a proposal takes a ground truth's class (0.5).
    pub head_positive_iou: f32,
    /// RPN proposals offered to the head sampler.
    pub head_proposals: usize,
    /// Loss weights.
    pub weights: LossWeights,
}

impl TrainConfig {
    /// Defaults for a short CPU run of `epochs` epochs: Adam at 1e-4 (the
    /// paper's 1e-5 fine-tunes a pretrained head; these heads start from
    /// scratch) on the paper's schedule compressed to `epochs`
    /// (`epoch_scale = epochs / 100`: the decay to a tenth ends with the run).
    /// The head sees 128 regions per image, up to half of them positive
    /// (DenseCap's share): on the scene-sim shelf that beat 64 regions with
    /// ≤ 25 % positives by +0.015 / +0.039 informed mAP over two seeds, for
    /// 1.06–1.3 × the epoch time (the densecap-net README).
    pub fn short(epochs: usize) -> Self {
        Self {
            epochs,
            lr: LrSchedule { base: 1e-4, epoch_scale: epochs as f64 / 100.0 },
            flips: true,
            seed: 1,
            rpn_samples: 256,
            rpn_positive_fraction: 0.5,
            rpn_positive_iou: 0.7,
            rpn_negative_iou: 0.3,
            rpn_tied_positives: false,
            head_samples: 128,
            head_positive_fraction: 0.5,
            head_positive_iou: 0.5,
            head_proposals: 300,
            weights: LossWeights::default(),
        }
    }
}

impl TrainConfig {
    /// Checks every option [`super::train`] relies on: at least one epoch and one
    /// sample per stage, positive shares in (0, 1], IoU thresholds in
    /// [0, 1] with the RPN's negative one below its positive one, a
    /// positive finite learning rate and epoch scale, finite non-negative
    /// loss weights.
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), DetectError> {
        let bad = |field, message: String| Err(DetectError::InvalidConfig { field, message });
        for (field, n) in [
            ("epochs", self.epochs),
            ("rpn_samples", self.rpn_samples),
            ("head_samples", self.head_samples),
            ("head_proposals", self.head_proposals),
        ] {
            if n == 0 {
                return bad(field, "must be ≥ 1".into());
            }
        }
        for (field, f) in [
            ("rpn_positive_fraction", self.rpn_positive_fraction),
            ("head_positive_fraction", self.head_positive_fraction),
        ] {
            if !(f > 0.0 && f <= 1.0) {
                return bad(field, format!("{f} is not in (0, 1]"));
            }
        }
        for (field, v) in [
            ("rpn_positive_iou", self.rpn_positive_iou),
            ("rpn_negative_iou", self.rpn_negative_iou),
            ("head_positive_iou", self.head_positive_iou),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(field, format!("{v} is not in [0, 1]"));
            }
        }
        if self.rpn_negative_iou > self.rpn_positive_iou {
            return bad(
                "rpn_negative_iou",
                format!("{} is above rpn_positive_iou {}", self.rpn_negative_iou, self.rpn_positive_iou),
            );
        }
        for (field, v) in [("lr.base", self.lr.base), ("lr.epoch_scale", self.lr.epoch_scale)] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(field, format!("{v} is not a positive finite number"));
            }
        }
        let w = &self.weights;
        for (field, v) in [
            ("weights.mid_box", w.mid_box),
            ("weights.mid_objectness", w.mid_objectness),
            ("weights.end_box", w.end_box),
            ("weights.end_objectness", w.end_objectness),
            ("weights.classification", w.classification),
            ("weights.box_weight_decay", w.box_weight_decay),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(field, format!("{v} is not a finite weight ≥ 0"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(tc: &TrainConfig) -> &'static str {
        match tc.validate() {
            Err(DetectError::InvalidConfig { field, .. }) => field,
            other => panic!("expected InvalidConfig, got {other:?}"),
        }
    }

    #[test]
    fn scaling_the_box_weights_leaves_the_others() {
        let mut w = LossWeights::default();
        w.scale_box(10.0);
        let paper = LossWeights::default();
        assert_eq!((w.mid_box, w.end_box), (0.5, 1.0));
        assert_eq!(LossWeights { mid_box: paper.mid_box, end_box: paper.end_box, ..w }, paper);
    }

    #[test]
    fn the_defaults_pass_and_each_bad_option_is_named() {
        let ok = TrainConfig::short(8);
        assert!(ok.validate().is_ok());
        assert!(TrainConfig { lr: LrSchedule::paper(), ..ok.clone() }.validate().is_ok());
        let cases: [(&str, TrainConfig); 9] = [
            ("epochs", TrainConfig { epochs: 0, ..ok.clone() }),
            ("head_samples", TrainConfig { head_samples: 0, ..ok.clone() }),
            ("head_positive_fraction", TrainConfig { head_positive_fraction: 0.0, ..ok.clone() }),
            ("rpn_positive_fraction", TrainConfig { rpn_positive_fraction: 1.5, ..ok.clone() }),
            ("head_positive_iou", TrainConfig { head_positive_iou: f32::NAN, ..ok.clone() }),
            ("rpn_negative_iou", TrainConfig { rpn_negative_iou: 0.8, ..ok.clone() }),
            ("lr.base", TrainConfig { lr: LrSchedule { base: 0.0, epoch_scale: 1.0 }, ..ok.clone() }),
            ("weights.end_box", TrainConfig { weights: LossWeights { end_box: -0.1, ..ok.weights }, ..ok.clone() }),
            (
                "weights.classification",
                TrainConfig { weights: LossWeights { classification: f32::INFINITY, ..ok.weights }, ..ok.clone() },
            ),
        ];
        for (field, tc) in &cases {
            assert_eq!(refused(tc), *field);
        }
    }
}
