//! The segmentation net's configuration ([`SegNetConfig`]), serialised as a
//! model directory's `config.json`, with the presets [`SegNetConfig::fast`]
//! (EfficientNet-Lite0, the default), [`SegNetConfig::faithful`] (the
//! network the robot ran, after Husain et al. RA-L 2016) and
//! [`SegNetConfig::disaster`] (raw depth instead of HHA).
//!
//! | | fast (default) | faithful |
//! |---|---|---|
//! | frozen RGB front | EfficientNet-Lite0 to stride 16, ImageNet weights; stride-8 (40 ch) + stride-16 (112 ch, upsampled) | conv 3→96 11×11 + 2× pool, conv 96→256 5×5 + 2× pool (stride 4) |
//! | frozen depth front | the same network on HHA (152 ch) | conv 3→96 11×11 + 4× pool |
//! | front weights | real ImageNet weights | **random (He, seeded)**: the OverFeat weights the paper used cannot be had |
//! | fine-tuning | optionally the last 1–6 stride-16 blocks ([`SegNetConfig::tuned_blocks`]; 0 by default) | none |
//! | stride-32 context | optionally the last block (320 ch per branch) through a trained 1 × 1 conv ([`SegNetConfig::context`]; 0 by default: +0.02 uninformed F1 and IoU on the synthetic shelf for +17 % inference time) | none |
//! | trained layers | 3 × 3 (dilated 2) → 128, → 64, 3 × 3 → C, at stride 8 | 11 × 11 → 128, → 64, → C, at stride 4 |
//! | output | bilinear to the image | nearest-neighbour to the image (as published) |
//! | trained multiply-adds, 720 × 405 | ≈ 2 G | ≈ 120 G |
//! | 720 × 405 on 2 cores (README bench) | 481 ms | 4130 ms |
//!
//! The faithful front starting from random filters costs accuracy (random
//! 11 × 11 filters are edge/colour detectors of no learned selectivity)
//! and its 11 × 11 trained layers at stride 4 cost ≈ 120 G multiply-adds per
//! 720 × 405 frame; it is kept so the published architecture can be run and timed.

use serde::{Deserialize, Serialize};

use crate::error::SegError;

/// The frozen early layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrontKind {
    /// EfficientNet-Lite0 with its ImageNet weights (needs the weight file).
    EfficientNetLite0,
    /// The published OverFeat-shaped front, randomly initialised with `seed`.
    Faithful {
        /// Seed of the He initialisation.
        seed: u64,
    },
}

/// What the depth branch sees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum DepthInput {
    /// No depth branch (RGB only).
    None,
    /// HHA (Gupta et al. 2014) of the depth.
    Hha,
    /// Raw depth replicated to three channels, `min_m..max_m` mapped to
    /// 1..255 (0 = missing), as the disaster-response system ran.
    RawDepth {
        /// Depth mapped to 1.
        min_m: f32,
        /// Depth mapped to 255.
        max_m: f32,
    },
}

impl DepthInput {
    /// Whether a depth branch exists.
    pub fn is_used(&self) -> bool {
        !matches!(self, Self::None)
    }
}

/// How the stride-`s` class scores reach the image size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Upsample {
    /// Nearest neighbour (the published net).
    Nearest,
    /// Bilinear, half-pixel centres (smoother edges).
    Bilinear,
}

/// The three trained layers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeadConfig {
    /// Widths of the two hidden layers (paper: 128, 64).
    pub hidden: [usize; 2],
    /// Kernel of every layer (paper: 11; fast: 3).
    pub kernel: usize,
    /// Dilation of the first two layers (fast: 2, so a 3 × 3 reaches 5 × 5).
    pub dilation: usize,
    /// Dropout after the first and second hidden layer (paper 0.5 / 0.5;
    /// the released code 0.5 / 0.25).
    pub dropout: [f64; 2],
}

/// Everything that fixes the network's shape and input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegNetConfig {
    /// Object class names (background is implicit, class value 0).
    pub classes: Vec<String>,
    /// Frozen front.
    pub front: FrontKind,
    /// Depth branch input.
    pub depth: DepthInput,
    /// Trained layers.
    pub head: HeadConfig,
    /// Score upsampling.
    pub upsample: Upsample,
    /// Images whose longest side exceeds this are scaled down to it first.
    pub max_side_px: u32,
    /// The last blocks of the EfficientNet front's stride-16 part that are
    /// fine-tuned with the three layers (0, the default: the whole front
    /// frozen; at most [`MAX_TUNED_BLOCKS`]; the faithful front has none).
    /// They start from the ImageNet weights
    /// ([`crate::SegNet::from_pretrained`]) and are shared by the RGB and
    /// depth branches, as the frozen front is; the cache then holds the
    /// activations entering them ([`SegNetConfig::tuned_input_channels`]).
    #[serde(default)]
    pub tuned_blocks: usize,
    /// Width of the stride-32 context: EfficientNet-Lite0's last block (320
    /// channels per branch, [`SegNetConfig::context_channels`]) through a
    /// trained 1 × 1 conv + PReLU to this many channels at stride 32,
    /// resized bilinearly to the stride-8 grid and concatenated behind the
    /// other features. 0 (configs saved before the field) for none; at most
    /// [`MAX_CONTEXT`]; the faithful front has none. It comes from the
    /// frozen pretrained blocks even when some are fine-tuned.
    #[serde(default)]
    pub context: usize,
}

/// Stride of the fast front's output.
pub const FAST_STRIDE: usize = 8;
/// Stride of the faithful front's output.
pub const FAITHFUL_STRIDE: usize = 4;
/// Channels of one fast branch: EfficientNet stage 2 (40) + stage 4 (112).
pub const FAST_BRANCH_CHANNELS: usize = STRIDE8_CHANNELS + STRIDE16_CHANNELS;
/// Channels of the faithful RGB / depth branch.
pub const FAITHFUL_CHANNELS: [usize; 2] = [256, 96];
/// EfficientNet-Lite0 blocks up to the fast front's stride-8 level (5,
/// stage 2's output) and its stride-16 level (11, stage 4's output;
/// [`cnn_backbones::blocks_through_stride`]).
pub use cnn_backbones::{STRIDE8_BLOCKS, STRIDE16_BLOCKS, STRIDE32_BLOCKS};
use cnn_backbones::{STRIDE8_CHANNELS, STRIDE16_CHANNELS, STRIDE32_CHANNELS};
/// Widest stride-32 context projection ([`SegNetConfig::context`]).
pub const MAX_CONTEXT: usize = 1024;
/// Most fine-tunable blocks: every block between the stride-8 and the
/// stride-16 level (stages 3 and 4).
pub const MAX_TUNED_BLOCKS: usize = STRIDE16_BLOCKS - STRIDE8_BLOCKS;

impl SegNetConfig {
    /// The fast default: frozen EfficientNet-Lite0 on RGB and HHA, 3 × 3
    /// dilated trained layers, released dropout (0.5 / 0.25).
    pub fn fast(classes: Vec<String>) -> Self {
        Self {
            classes,
            front: FrontKind::EfficientNetLite0,
            depth: DepthInput::Hha,
            head: HeadConfig { hidden: [128, 64], kernel: 3, dilation: 2, dropout: [0.5, 0.25] },
            upsample: Upsample::Bilinear,
            max_side_px: 720,
            tuned_blocks: 0,
            context: 0,
        }
    }

    /// The published architecture (module doc), random frozen front.
    pub fn faithful(classes: Vec<String>) -> Self {
        Self {
            classes,
            front: FrontKind::Faithful { seed: 1 },
            depth: DepthInput::Hha,
            head: HeadConfig { hidden: [128, 64], kernel: 11, dilation: 1, dropout: [0.5, 0.5] },
            upsample: Upsample::Nearest,
            max_side_px: 720,
            tuned_blocks: 0,
            context: 0,
        }
    }

    /// The disaster-response configuration: the fast net on raw depth
    /// (0.3–3.0 m, a workbench seen from above) instead of HHA.
    pub fn disaster(classes: Vec<String>) -> Self {
        Self { depth: DepthInput::RawDepth { min_m: 0.3, max_m: 3.0 }, ..Self::fast(classes) }
    }

    /// Planes of the output: background + classes.
    pub fn planes(&self) -> usize {
        self.classes.len() + 1
    }

    /// Output stride of the front.
    pub fn stride(&self) -> usize {
        match self.front {
            FrontKind::EfficientNetLite0 => FAST_STRIDE,
            FrontKind::Faithful { .. } => FAITHFUL_STRIDE,
        }
    }

    /// Channels the trained layers' first conv sees: the front's stride-8
    /// features and the context projection.
    pub fn feature_channels(&self) -> usize {
        let branches = self.branches();
        match self.front {
            FrontKind::EfficientNetLite0 => branches * FAST_BRANCH_CHANNELS + self.context,
            FrontKind::Faithful { .. } => {
                FAITHFUL_CHANNELS[0] + if self.depth.is_used() { FAITHFUL_CHANNELS[1] } else { 0 }
            }
        }
    }

    /// Branches of the front: 2 with a depth branch, else 1.
    pub fn branches(&self) -> usize {
        if self.depth.is_used() { 2 } else { 1 }
    }

    /// Channels of the frozen stride-8 features the trained part takes
    /// directly ([`crate::FrontFeatures::tensor`]): all of the front's
    /// without fine-tuned blocks, the stride-8 part of each branch with them.
    pub fn frozen_channels(&self) -> usize {
        match self.front {
            FrontKind::EfficientNetLite0 if self.tuned_blocks > 0 => self.branches() * STRIDE8_CHANNELS,
            _ => self.feature_channels() - self.context,
        }
    }

    /// Channels of the frozen stride-32 features the context projection
    /// reads ([`crate::FrontFeatures::context`]: 320 per branch), or `None`
    /// without context ([`SegNetConfig::context`] 0).
    pub fn context_channels(&self) -> Option<usize> {
        (self.context > 0).then(|| self.branches() * STRIDE32_CHANNELS)
    }

    /// Channels entering the first fine-tuned block (per branch), or `None`
    /// without fine-tuned blocks (or with more than there are).
    pub fn tuned_input_channels(&self) -> Option<usize> {
        match self.tuned_blocks {
            0 => None,
            t if t <= MAX_TUNED_BLOCKS => cnn_backbones::block_geometry(STRIDE16_BLOCKS - t).map(|g| g.c_in),
            _ => None,
        }
    }

    /// The network input size `(w, h)` for a `width × height` image.
    pub fn input_size(&self, width: u32, height: u32) -> (usize, usize) {
        let longest = width.max(height);
        if longest <= self.max_side_px {
            return (width as usize, height as usize);
        }
        cnn_backbones::size_with_longest_side(width, height, self.max_side_px as usize)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SegError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), SegError> {
        let bad = |field, message: String| Err(SegError::InvalidConfig { field, message });
        if self.classes.is_empty() || self.classes.len() >= u16::MAX as usize {
            return bad("classes", format!("{} classes (need 1 … 65534)", self.classes.len()));
        }
        if self.head.hidden.contains(&0) {
            return bad("head.hidden", format!("{:?} (need ≥ 1)", self.head.hidden));
        }
        if self.head.kernel.is_multiple_of(2) || self.head.kernel > 15 {
            return bad("head.kernel", format!("{} (need odd, ≤ 15)", self.head.kernel));
        }
        if self.head.dilation == 0 || self.head.dilation > 8 {
            return bad("head.dilation", format!("{} (need 1 … 8)", self.head.dilation));
        }
        if self.head.dropout.iter().any(|p| !(0.0..1.0).contains(p)) {
            return bad("head.dropout", format!("{:?} (need [0, 1))", self.head.dropout));
        }
        if self.max_side_px < 32 {
            return bad("max_side_px", format!("{} (need ≥ 32)", self.max_side_px));
        }
        if self.tuned_blocks > 0 && self.front != FrontKind::EfficientNetLite0 {
            return bad(
                "tuned_blocks",
                format!("{} (the faithful front has no pretrained blocks to tune)", self.tuned_blocks),
            );
        }
        if self.tuned_blocks > MAX_TUNED_BLOCKS {
            return bad("tuned_blocks", format!("{} (need 0 … {MAX_TUNED_BLOCKS})", self.tuned_blocks));
        }
        if self.context > 0 && self.front != FrontKind::EfficientNetLite0 {
            return bad("context", format!("{} (the faithful front has no stride-32 features)", self.context));
        }
        if self.context > MAX_CONTEXT {
            return bad("context", format!("{} (need 0 … {MAX_CONTEXT})", self.context));
        }
        if let DepthInput::RawDepth { min_m, max_m } = self.depth
            && !(min_m.is_finite() && max_m.is_finite() && 0.0 <= min_m && min_m < max_m)
        {
            return bad("depth", format!("raw depth range {min_m}..{max_m} m (need 0 ≤ min < max)"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_report_their_shapes() {
        let c = vec!["a".to_owned(), "b".to_owned()];
        let fast = SegNetConfig::fast(c.clone());
        fast.validate().unwrap();
        assert_eq!((fast.feature_channels(), fast.stride(), fast.planes()), (304, 8, 3));
        let f = SegNetConfig::faithful(c.clone());
        f.validate().unwrap();
        assert_eq!(f.feature_channels(), 352);
        let rgb_only = SegNetConfig { depth: DepthInput::None, ..f };
        assert_eq!(rgb_only.feature_channels(), 256);
        SegNetConfig::disaster(c.clone()).validate().unwrap();
        assert_eq!(fast.input_size(640, 480), (640, 480));
        assert_eq!(fast.input_size(1470, 1035), (720, 507));
        let mut bad = SegNetConfig::fast(c);
        bad.head.kernel = 4;
        assert!(matches!(bad.validate(), Err(SegError::InvalidConfig { field: "head.kernel", .. })));
        bad = SegNetConfig::fast(vec![]);
        assert!(matches!(bad.validate(), Err(SegError::InvalidConfig { field: "classes", .. })));
        // Fine-tuning: stage 4 (3 blocks) starts at 80 channels, part of it at 112, stages 3–4 at 40.
        let tuned = |t| SegNetConfig { tuned_blocks: t, ..fast.clone() };
        assert_eq!(fast.tuned_input_channels(), None);
        assert_eq!(fast.frozen_channels(), 304);
        assert_eq!([1, 2, 3, 6].map(|t| tuned(t).tuned_input_channels()), [112, 112, 80, 40].map(Some));
        assert_eq!((tuned(3).frozen_channels(), tuned(3).feature_channels()), (80, 304));
        tuned(MAX_TUNED_BLOCKS).validate().unwrap();
        assert!(matches!(tuned(7).validate(), Err(SegError::InvalidConfig { field: "tuned_blocks", .. })));
        let faithful_tuned = SegNetConfig { tuned_blocks: 1, ..SegNetConfig::faithful(vec!["a".into()]) };
        assert!(matches!(faithful_tuned.validate(), Err(SegError::InvalidConfig { field: "tuned_blocks", .. })));
        // Context: 320 frozen channels per branch, the projection's width on top of the front's.
        let ctx = SegNetConfig { context: 64, ..SegNetConfig::fast(vec!["a".into()]) };
        ctx.validate().unwrap();
        assert_eq!((ctx.context_channels(), ctx.frozen_channels(), ctx.feature_channels()), (Some(640), 304, 368));
        let ctx_tuned = SegNetConfig { tuned_blocks: 3, ..ctx.clone() };
        assert_eq!((ctx_tuned.frozen_channels(), ctx_tuned.feature_channels()), (80, 368));
        let raw_ctx = SegNetConfig { depth: DepthInput::None, ..ctx.clone() };
        assert_eq!((raw_ctx.context_channels(), raw_ctx.feature_channels()), (Some(320), 216));
        assert_eq!(fast.context_channels(), None);
        let faithful_ctx = SegNetConfig { context: 8, ..SegNetConfig::faithful(vec!["a".into()]) };
        assert!(matches!(faithful_ctx.validate(), Err(SegError::InvalidConfig { field: "context", .. })));
        let wide = SegNetConfig { context: MAX_CONTEXT + 1, ..ctx };
        assert!(matches!(wide.validate(), Err(SegError::InvalidConfig { field: "context", .. })));
        // Older config files (no tuned_blocks, no context) read as frozen, without context.
        let mut json: serde_json::Value = serde_json::to_value(&fast).unwrap();
        json.as_object_mut().unwrap().remove("tuned_blocks");
        json.as_object_mut().unwrap().remove("context");
        assert_eq!(serde_json::from_value::<SegNetConfig>(json).unwrap(), fast);
    }
}
