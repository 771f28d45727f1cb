//! [`DenseCapConfig`]: everything that defines a detector, serialised as
//! `config.json` in a model directory.

use serde::{Deserialize, Serialize};

use crate::anchors::scaled_anchors;
use crate::error::DetectError;
use crate::roi::DENSECAP_ROI_SIZE;

/// Which pretrained backbone extracts the stride-16 features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BackboneKind {
    /// EfficientNet-Lite0 to `stage4` (stride 16, 112 channels), ImageNet
    /// weights from `scripts/fetch-weights.sh`: the CPU default.
    EfficientNetLite0,
    /// VGG-16 to `conv5_3` (stride 16, 512 channels), the paper's network;
    /// weights are the user's torchvision `.pth` (not obtainable here).
    Vgg16,
}

impl BackboneKind {
    /// Channels of the stride-16 feature map.
    pub fn channels(self) -> usize {
        match self {
            Self::EfficientNetLite0 => cnn_backbones::STRIDE16_CHANNELS,
            Self::Vgg16 => 512,
        }
    }

    /// Channels of the deepest stride-8 feature map (EfficientNet-Lite0's
    /// stage 3, VGG-16's `conv4_3`), the fine level of
    /// [`DenseCapConfig::feature_stride`] 8.
    pub fn stride8_channels(self) -> usize {
        match self {
            Self::EfficientNetLite0 => cnn_backbones::STRIDE8_CHANNELS,
            Self::Vgg16 => 512,
        }
    }
}

/// How depth enters the detector (paper Fig. 4–5). The options combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DepthOptions {
    /// HHA average-pooled to the feature grid and concatenated to the
    /// features (3 more channels).
    pub hha_concat: bool,
    /// A second backbone on the HHA image (initialised from the RGB
    /// weights), its features concatenated (as many channels again).
    pub hha_cnn: bool,
    /// RGB-D segment proposals ([`rgbd_fusion::proposals::rgbd_proposals`]) added to the
    /// RPN's proposals at test time.
    pub external_proposals: bool,
}

impl DepthOptions {
    /// Whether the network needs an HHA image.
    pub fn needs_hha(&self) -> bool {
        self.hha_concat || self.hha_cnn
    }
}

/// Proposal and output limits (DenseCap's test-time defaults where named).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InferenceParams {
    /// RPN boxes kept by objectness before NMS.
    pub pre_nms_top: usize,
    /// RPN NMS IoU (DenseCap: 0.7).
    pub rpn_nms_iou: f32,
    /// Proposals passed to the recognition head (DenseCap: 1000).
    pub proposals: usize,
    /// Smallest proposal side in input pixels.
    pub min_box_px: f32,
    /// Final per-class NMS IoU (DenseCap: 0.3).
    pub final_nms_iou: f32,
    /// Detections returned per image at most.
    pub max_detections: usize,
    /// Detections below this score are dropped.
    pub min_score: f32,
    /// Box refinements by the recognition head: 1 (DenseCap) regresses
    /// each proposal once; 2 samples the features again at the refined box
    /// and applies the head's regression a second time (iterative
    /// localisation; classes stay those of the first pass). 1–4.
    #[serde(default = "one_refine_pass")]
    pub refine_passes: usize,
    /// Box voting (Gidaris and Komodakis, ICCV 2015): each box kept by the
    /// final NMS is replaced by the score-weighted mean of its class's
    /// candidate boxes that overlap it at IoU ≥ [`BOX_VOTE_IOU`] (itself
    /// included); scores and classes unchanged. Off (DenseCap) when absent.
    #[serde(default)]
    pub box_voting: bool,
    /// Test-time flip: the image and its left–right mirror both go through
    /// the network ([`crate::FeatureExtractor::extract_views`]) and the two
    /// views' candidate boxes meet in one per-class NMS (and vote together
    /// with [`InferenceParams::box_voting`]); twice the backbone and head
    /// time. Off (DenseCap) when absent.
    #[serde(default)]
    pub flip_test: bool,
}

/// The overlap from which a candidate box votes for a kept one
/// ([`InferenceParams::box_voting`]).
pub const BOX_VOTE_IOU: f32 = 0.5;

fn one_refine_pass() -> usize {
    1
}

/// The widest [`DenseCapConfig::box_branch`] (the shared layer's 1024 is
/// already DenseCap's; more would only slow the head).
pub const MAX_BOX_BRANCH: usize = 1024;

/// [`DenseCapConfig::fast`]'s box-branch width: on the synthetic shelf a
/// 256-wide branch lifted COCO AP75 by 0.11–0.13 and every figure the paper
/// reports over the shared layers (the crate README's tables), for ≈ 1.4 M
/// more multiply-adds per proposal at stride 16 (the shared layers: ≈ 13 M).
pub const DEFAULT_BOX_BRANCH: usize = 256;

/// The most [`InferenceParams::refine_passes`].
pub const MAX_REFINE_PASSES: usize = 4;

impl InferenceParams {
    /// `self` with `run`'s choices for the fields a trained model runs
    /// under any value of ([`InferenceParams::refine_passes`],
    /// [`InferenceParams::box_voting`], [`InferenceParams::flip_test`]):
    /// a caller's test-time choices over a loaded model's other limits.
    #[must_use]
    pub fn with_test_time_of(self, run: &InferenceParams) -> Self {
        Self { refine_passes: run.refine_passes, box_voting: run.box_voting, flip_test: run.flip_test, ..self }
    }

    /// Checks every field (IoUs in [0, 1], counts ≥ 1, `refine_passes` in
    /// 1–[`MAX_REFINE_PASSES`], finite thresholds).
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`] naming the field (`inference.…`).
    pub fn validate(&self) -> Result<(), DetectError> {
        let bad = |field, message: String| Err(DetectError::InvalidConfig { field, message });
        for (field, v) in [("inference.rpn_nms_iou", self.rpn_nms_iou), ("inference.final_nms_iou", self.final_nms_iou)]
        {
            if !(0.0..=1.0).contains(&v) {
                return bad(field, format!("{v} is not in [0, 1]"));
            }
        }
        if self.proposals == 0 || self.pre_nms_top == 0 || self.max_detections == 0 {
            return bad("inference", "proposals, pre_nms_top and max_detections must be ≥ 1".into());
        }
        if !(1..=MAX_REFINE_PASSES).contains(&self.refine_passes) {
            return bad("inference.refine_passes", format!("{} is not in 1–{MAX_REFINE_PASSES}", self.refine_passes));
        }
        if !self.min_box_px.is_finite() || !self.min_score.is_finite() {
            return bad("inference", "min_box_px and min_score must be finite".into());
        }
        Ok(())
    }
}

impl Default for InferenceParams {
    fn default() -> Self {
        Self {
            pre_nms_top: 6000,
            rpn_nms_iou: 0.7,
            proposals: 1000,
            min_box_px: 4.0,
            final_nms_iou: 0.3,
            max_detections: 100,
            min_score: 1e-3,
            refine_passes: 1,
            box_voting: false,
            flip_test: false,
        }
    }
}

/// A detector's definition: backbone, classes, input size, anchors, depth
/// use and inference limits. Saved as `config.json` of a model directory;
/// a model whose config differs from the one asked for is a typed error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DenseCapConfig {
    /// Feature extractor.
    pub backbone: BackboneKind,
    /// Object class names (class id = index); background is implicit.
    pub classes: Vec<String>,
    /// The input's longest side in pixels (the image is scaled to it; paper: 720).
    pub longest_side_px: usize,
    /// Anchor sizes `(w, h)` in input pixels.
    pub anchors: Vec<(f32, f32)>,
    /// RoI samples per side (DenseCap: 7).
    pub roi_size: usize,
    /// Dropout in the recognition head (released: 0.5).
    pub dropout: f64,
    /// Depth options.
    pub depth: DepthOptions,
    /// Test-time limits.
    pub inference: InferenceParams,
    /// How many of the RGB backbone's last stride-16 blocks train with the
    /// heads (EfficientNet-Lite0 only; 0 to [`MAX_TUNED_BLOCKS`]). 0 keeps
    /// the whole backbone frozen; 3 fine-tunes stage 4 from its ImageNet
    /// weights, and the cache then holds stage 4's input (80 channels).
    /// Models saved before this field existed read as 0.
    #[serde(default)]
    pub tuned_blocks: usize,
    /// Stride of the map the RPN and the RoI sampler work on:
    /// [`FEATURE_STRIDE`] (16, DenseCap's) or [`FINE_STRIDE`] (8: the
    /// backbone's deepest stride-8 RGB features with the stride-16 ones,
    /// HHA parts included, upsampled bilinearly and concatenated behind
    /// them — a one-step feature pyramid for objects a stride-16 cell
    /// cannot resolve; four times the anchors, a larger head input). Models
    /// saved before this field existed read as 16.
    #[serde(default = "default_feature_stride")]
    pub feature_stride: usize,
    /// Width of a separate box-refinement branch in the recognition head
    /// (fc on the RoI features → this many units → LeakyReLU → the 4
    /// deltas), so the final box loss trains layers of its own instead of
    /// the shared fc 2048 → 1024 the class scores use.
    /// [`DenseCapConfig::fast`] uses [`DEFAULT_BOX_BRANCH`]; 0 (DenseCap's,
    /// and [`DenseCapConfig::paper`]'s) refines boxes from the shared
    /// layers. Models saved before this field existed read as 0.
    #[serde(default)]
    pub box_branch: usize,
}

fn default_feature_stride() -> usize {
    FEATURE_STRIDE
}

/// Most blocks [`DenseCapConfig::tuned_blocks`] may fine-tune: the
/// EfficientNet-Lite0 blocks after the last stride change below stride 16
/// (stage 3's last two and stage 4's three).
pub const MAX_TUNED_BLOCKS: usize = 5;
/// EfficientNet-Lite0 blocks up to and including the last stride-16 and the
/// last stride-8 one (11 and 5; [`cnn_backbones::blocks_through_stride`]).
pub use cnn_backbones::{STRIDE8_BLOCKS, STRIDE16_BLOCKS};
// Every tunable block lies above the stride-8 level, so the frozen part still computes it.
const _: () = assert!(STRIDE16_BLOCKS - MAX_TUNED_BLOCKS >= STRIDE8_BLOCKS);

/// Feature stride of both backbones (DenseCap's).
pub const FEATURE_STRIDE: usize = 16;
/// The finer stride [`DenseCapConfig::feature_stride`] may take.
pub const FINE_STRIDE: usize = 8;
/// The paper's input size (longest side, px).
pub const PAPER_LONGEST_SIDE_PX: usize = 720;

impl DenseCapConfig {
    /// The CPU default: EfficientNet-Lite0, 720 px, DenseCap anchors, 300
    /// proposals into the head (a third of DenseCap's 1000, for speed on a
    /// CPU: the head costs ≈ 13 M multiply-adds per proposal), and a
    /// [`DEFAULT_BOX_BRANCH`]-wide box branch.
    pub fn fast(classes: Vec<String>) -> Self {
        Self {
            backbone: BackboneKind::EfficientNetLite0,
            classes,
            longest_side_px: PAPER_LONGEST_SIDE_PX,
            anchors: scaled_anchors(PAPER_LONGEST_SIDE_PX),
            roi_size: DENSECAP_ROI_SIZE,
            dropout: 0.5,
            depth: DepthOptions::default(),
            inference: InferenceParams { proposals: 300, ..InferenceParams::default() },
            tuned_blocks: 0,
            feature_stride: FEATURE_STRIDE,
            box_branch: DEFAULT_BOX_BRANCH,
        }
    }

    /// The paper's configuration: VGG-16 to conv5_3, 720 px, 1000 proposals,
    /// boxes refined from the shared head layers (DenseCap's).
    pub fn paper(classes: Vec<String>) -> Self {
        Self {
            backbone: BackboneKind::Vgg16,
            inference: InferenceParams::default(),
            box_branch: 0,
            ..Self::fast(classes)
        }
    }

    /// The same detector for inputs whose longest side is `px` (the
    /// disaster setup's 720, 1080, 1470): the anchors scale with it, as
    /// DenseCap's do.
    pub fn with_input_side(mut self, px: usize) -> Self {
        let s = px as f32 / self.longest_side_px.max(1) as f32;
        self.anchors.iter_mut().for_each(|a| *a = (a.0 * s, a.1 * s));
        self.longest_side_px = px;
        self
    }

    /// The same detector with one anchor octave below DenseCap's
    /// ([`crate::anchors::scaled_anchors_with_small`], 15 anchors) at its
    /// input size, in place of its anchors.
    pub fn with_small_anchors(mut self) -> Self {
        self.anchors = crate::anchors::scaled_anchors_with_small(self.longest_side_px);
        self
    }

    /// Channels of the features the RPN and the RoI sampler see: the
    /// fine level's ([`DenseCapConfig::fine_channels`]) and the stride-16
    /// ones (RGB, HHA CNN, pooled HHA).
    pub fn feature_channels(&self) -> usize {
        self.fine_channels() + self.coarse_channels()
    }

    /// Channels of the stride-16 features after the tuned blocks.
    fn coarse_channels(&self) -> usize {
        let c = self.backbone.channels();
        c + if self.depth.hha_cnn { c } else { 0 } + if self.depth.hha_concat { 3 } else { 0 }
    }

    /// Channels of the stride-8 RGB features ([`crate::Features::fine`]):
    /// 0 unless [`DenseCapConfig::feature_stride`] is 8.
    pub fn fine_channels(&self) -> usize {
        if self.feature_stride == FINE_STRIDE { self.backbone.stride8_channels() } else { 0 }
    }

    /// Channels of what the frozen part gives at stride 16
    /// ([`crate::Features::tensor`], the training cache): the stride-16
    /// part of [`DenseCapConfig::feature_channels`], with the RGB part
    /// taken below the tuned blocks when some are tuned.
    pub fn frozen_channels(&self) -> usize {
        self.coarse_channels() - self.backbone.channels() + self.tuned_input_channels()
    }

    /// Channels of the RGB part where the frozen part stops: the first
    /// tuned block's input (80 below stage 4, 112 inside it), or the
    /// backbone's stride-16 channels when nothing is tuned.
    pub fn tuned_input_channels(&self) -> usize {
        match self.tuned_blocks {
            0 => self.backbone.channels(),
            t => STRIDE16_BLOCKS
                .checked_sub(t)
                .and_then(cnn_backbones::block_geometry)
                .map_or(self.backbone.channels(), |g| g.c_in),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), DetectError> {
        let bad = |field, message: String| Err(DetectError::InvalidConfig { field, message });
        if self.classes.is_empty() {
            return bad("classes", "at least one class is needed".into());
        }
        if self.longest_side_px < 2 * FEATURE_STRIDE {
            return bad("longest_side_px", format!("{} is below {}", self.longest_side_px, 2 * FEATURE_STRIDE));
        }
        if self.anchors.is_empty()
            || self.anchors.iter().any(|&(w, h)| !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0))
        {
            return bad("anchors", "need at least one anchor with finite positive sizes".into());
        }
        if ![FEATURE_STRIDE, FINE_STRIDE].contains(&self.feature_stride) {
            return bad(
                "feature_stride",
                format!("{} is neither {FEATURE_STRIDE} nor {FINE_STRIDE}", self.feature_stride),
            );
        }
        if self.roi_size == 0 {
            return bad("roi_size", "must be ≥ 1".into());
        }
        if self.tuned_blocks > 0 && self.backbone != BackboneKind::EfficientNetLite0 {
            return bad(
                "tuned_blocks",
                format!("fine-tuning is built for EfficientNet-Lite0, not {:?}", self.backbone),
            );
        }
        if self.tuned_blocks > MAX_TUNED_BLOCKS {
            return bad("tuned_blocks", format!("{} is above {MAX_TUNED_BLOCKS}", self.tuned_blocks));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad("dropout", format!("{} is not in [0, 1)", self.dropout));
        }
        if self.box_branch > MAX_BOX_BRANCH {
            return bad("box_branch", format!("{} is above {MAX_BOX_BRANCH}", self.box_branch));
        }
        self.inference.validate()
    }

    /// The network input size `(w, h)` for an image of `width × height`.
    pub fn input_size(&self, width: u32, height: u32) -> (usize, usize) {
        cnn_backbones::size_with_longest_side(width, height, self.longest_side_px)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_side_scales_the_anchors_and_sizes() {
        let c = DenseCapConfig::fast(vec!["a".into()]).with_input_side(1440);
        assert_eq!(c.anchors, scaled_anchors(1440));
        assert_eq!(c.input_size(640, 480), (1440, 1080));
        assert_eq!(DenseCapConfig::fast(vec!["a".into()]).input_size(960, 540), (720, 405));
        assert_eq!(c.feature_channels(), 112);
        let mut bad = c.clone();
        bad.dropout = 1.0;
        assert!(matches!(bad.validate(), Err(DetectError::InvalidConfig { field: "dropout", .. })));
    }

    #[test]
    fn tuned_blocks_change_the_frozen_channels_and_are_checked() {
        let mut c = DenseCapConfig::fast(vec!["a".into()]);
        c.depth.hha_concat = true;
        assert_eq!((c.feature_channels(), c.frozen_channels()), (115, 115));
        c.tuned_blocks = 3;
        assert_eq!((c.feature_channels(), c.frozen_channels()), (115, 83));
        assert!(c.validate().is_ok());
        // Inside stage 4 the frozen part stops at 112 channels, below it at 80.
        let frozen = |t| DenseCapConfig { tuned_blocks: t, ..c.clone() }.frozen_channels();
        assert_eq!([1, 2, 3, 4, 5].map(frozen), [115, 115, 83, 83, 83]);
        // The block count matches the backbone: the last stride-16 block, then stride 32.
        assert_eq!(cnn_backbones::block_geometry(STRIDE16_BLOCKS - 1).unwrap().out_stride, 16);
        assert_eq!(cnn_backbones::block_geometry(STRIDE16_BLOCKS).unwrap().out_stride, 32);
        assert_eq!(cnn_backbones::block_geometry(STRIDE16_BLOCKS - MAX_TUNED_BLOCKS - 1).unwrap().stride, 2);
        c.tuned_blocks = MAX_TUNED_BLOCKS + 1;
        assert!(matches!(c.validate(), Err(DetectError::InvalidConfig { field: "tuned_blocks", .. })));
        let mut vgg = DenseCapConfig::paper(vec!["a".into()]);
        vgg.tuned_blocks = 1;
        assert!(matches!(vgg.validate(), Err(DetectError::InvalidConfig { field: "tuned_blocks", .. })));
        // A config written before the field existed reads as fully frozen.
        let mut json: serde_json::Value = serde_json::to_value(DenseCapConfig::fast(vec!["a".into()])).unwrap();
        json.as_object_mut().unwrap().remove("tuned_blocks");
        assert_eq!(serde_json::from_value::<DenseCapConfig>(json).unwrap().tuned_blocks, 0);
    }

    #[test]
    fn stride8_adds_the_fine_channels_and_is_checked() {
        let mut c = DenseCapConfig::fast(vec!["a".into()]);
        assert_eq!(c.fine_channels(), 0);
        c.feature_stride = FINE_STRIDE;
        c.depth.hha_concat = true;
        // 40 stride-8 channels before the 112 + 3 stride-16 ones; the cache keeps its stride-16 part apart.
        assert_eq!((c.fine_channels(), c.feature_channels(), c.frozen_channels()), (40, 155, 115));
        c.tuned_blocks = 3;
        assert_eq!((c.feature_channels(), c.frozen_channels()), (155, 83));
        assert!(c.validate().is_ok());
        assert_eq!(
            DenseCapConfig { feature_stride: 8, ..DenseCapConfig::paper(vec!["a".into()]) }.feature_channels(),
            1024
        );
        // The stride-8 level is the output of block STRIDE8_BLOCKS − 1; the next block halves it.
        assert_eq!(cnn_backbones::block_geometry(STRIDE8_BLOCKS - 1).unwrap().out_stride, 8);
        assert_eq!(cnn_backbones::block_geometry(STRIDE8_BLOCKS - 1).unwrap().c_out, 40);
        assert_eq!(cnn_backbones::block_geometry(STRIDE8_BLOCKS).unwrap().out_stride, 16);
        c.feature_stride = 4;
        assert!(matches!(c.validate(), Err(DetectError::InvalidConfig { field: "feature_stride", .. })));
        // A config written before the field existed reads as stride 16.
        let mut json: serde_json::Value = serde_json::to_value(DenseCapConfig::fast(vec!["a".into()])).unwrap();
        json.as_object_mut().unwrap().remove("feature_stride");
        assert_eq!(serde_json::from_value::<DenseCapConfig>(json).unwrap().feature_stride, FEATURE_STRIDE);
    }

    #[test]
    fn a_box_branch_is_bounded_and_absent_in_older_models() {
        let mut c = DenseCapConfig::fast(vec!["a".into()]);
        assert_eq!((c.box_branch, DenseCapConfig::paper(vec!["a".into()]).box_branch), (DEFAULT_BOX_BRANCH, 0));
        c.box_branch = MAX_BOX_BRANCH;
        assert!(c.validate().is_ok());
        c.box_branch = MAX_BOX_BRANCH + 1;
        assert!(matches!(c.validate(), Err(DetectError::InvalidConfig { field: "box_branch", .. })));
        let mut json: serde_json::Value = serde_json::to_value(DenseCapConfig::fast(vec!["a".into()])).unwrap();
        json.as_object_mut().unwrap().remove("box_branch");
        assert_eq!(serde_json::from_value::<DenseCapConfig>(json).unwrap().box_branch, 0);
    }

    #[test]
    fn voting_and_flip_are_off_by_default_and_in_older_models() {
        let c = DenseCapConfig::fast(vec!["a".into()]);
        let paper = DenseCapConfig::paper(vec!["a".into()]);
        assert!(!c.inference.box_voting && !paper.inference.box_voting);
        assert!(!c.inference.flip_test && !paper.inference.flip_test);
        for field in ["box_voting", "flip_test"] {
            let mut json: serde_json::Value = serde_json::to_value(&c).unwrap();
            json["inference"][field] = true.into();
            let on = serde_json::from_value::<DenseCapConfig>(json.clone()).unwrap().inference;
            assert_eq!((on.box_voting, on.flip_test), (field == "box_voting", field == "flip_test"));
            json["inference"].as_object_mut().unwrap().remove(field);
            assert_eq!(serde_json::from_value::<DenseCapConfig>(json).unwrap().inference, c.inference);
        }
    }

    #[test]
    fn test_time_choices_replace_only_their_fields() {
        let model = InferenceParams { proposals: 300, final_nms_iou: 0.4, ..InferenceParams::default() };
        let run = InferenceParams { refine_passes: 2, box_voting: true, flip_test: true, proposals: 7, ..model };
        let got = model.with_test_time_of(&run);
        assert_eq!((got.refine_passes, got.box_voting, got.flip_test), (2, true, true));
        assert_eq!((got.proposals, got.final_nms_iou), (300, 0.4), "the model's own limits stay");
    }
}
