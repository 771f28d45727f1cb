//! EfficientNet-Lite0 (Tan & Le 2019, the "Lite" variant: no squeeze-excite,
//! ReLU6, fixed stem and head) in the layout of the PyTorch port
//! `efficientnet-lite0-57934424.pth` (keys `_conv_stem`, `_blocks.N.*`,
//! `_conv_head`, `_fc`), with TensorFlow "SAME" padding and BatchNorm eps 1e-3.

use std::path::Path;

use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor};

use crate::backbone::{Backbone, FeatureLevel, FeatureMap, InputNormalization, check_input, last_level};
use crate::error::{BackboneError, WeightsError};
use crate::layers::{
    BatchNormMode, ConvBn, ConvSpec, Pad, random_conv, receptive_field, relu6, take_conv_bn, take_linear,
};
use crate::weights::{StateDict, load_state_dict};

/// BatchNorm epsilon of the TF-trained weights.
pub const BN_EPS: f32 = 1e-3;

/// Stages as `(repeats, kernel, stride, expand ratio, in channels, out channels)`.
pub const STAGES: [(usize, usize, usize, usize, usize, usize); 7] = [
    (1, 3, 1, 1, 32, 16),
    (2, 3, 2, 6, 16, 24),
    (2, 5, 2, 6, 24, 40),
    (3, 3, 2, 6, 40, 80),
    (3, 5, 1, 6, 80, 112),
    (4, 5, 2, 6, 112, 192),
    (1, 3, 1, 6, 192, 320),
];

/// The stages whose output stride stays within `stride` (the stem is
/// stride 2), walked once: their block count and the last one's output
/// channels (the stem's for none).
const fn stages_within_stride(stride: usize) -> (usize, usize) {
    let (mut out_stride, mut blocks, mut channels, mut s) = (2, 0, STEM_CHANNELS, 0);
    while s < STAGES.len() {
        let (repeats, _, stage_stride, _, _, out) = STAGES[s];
        out_stride *= stage_stride;
        if out_stride > stride {
            break;
        }
        blocks += repeats;
        channels = out;
        s += 1;
    }
    (blocks, channels)
}

/// How many MBConv blocks run before the output stride first exceeds
/// `stride` (the stem is stride 2): the block count up to and including the
/// deepest level at that stride, e.g. 5 for 8 (stage 2's output, 40
/// channels) and 11 for 16 (stage 4's, 112 channels).
pub const fn blocks_through_stride(stride: usize) -> usize {
    stages_within_stride(stride).0
}

/// Output channels of the deepest block at `stride` (the last of
/// [`blocks_through_stride`]`(stride)` blocks): 40 for 8, 112 for 16; the
/// stem's 32 for a stride below the first stage's.
pub const fn channels_through_stride(stride: usize) -> usize {
    stages_within_stride(stride).1
}

/// Blocks up to and including the deepest stride-8 one ([`blocks_through_stride`]`(8)`).
pub const STRIDE8_BLOCKS: usize = blocks_through_stride(8);
/// Blocks up to and including the deepest stride-16 one ([`blocks_through_stride`]`(16)`).
pub const STRIDE16_BLOCKS: usize = blocks_through_stride(16);
/// Channels of the deepest stride-8 features ([`channels_through_stride`]`(8)`, 40).
pub const STRIDE8_CHANNELS: usize = channels_through_stride(8);
/// Channels of the deepest stride-16 features ([`channels_through_stride`]`(16)`, 112).
pub const STRIDE16_CHANNELS: usize = channels_through_stride(16);
/// Blocks up to and including the deepest stride-32 one, i.e. all 16
/// ([`blocks_through_stride`]`(32)`).
pub const STRIDE32_BLOCKS: usize = blocks_through_stride(32);
/// Channels of the deepest stride-32 features, the last block's output
/// ([`channels_through_stride`]`(32)`, 320).
pub const STRIDE32_CHANNELS: usize = channels_through_stride(32);

const STEM_CHANNELS: usize = 32;
const HEAD_CHANNELS: usize = 1280;
/// ImageNet classes of the classifier.
pub const NUM_CLASSES: usize = 1000;

/// A convolution with TensorFlow "SAME" padding, as every one of this net's.
fn same_spec(c_in: usize, c_out: usize, kernel: usize, stride: usize, groups: usize) -> ConvSpec {
    ConvSpec { c_in, c_out, kernel, stride, groups, padding: Pad::TfSame }
}

/// One inverted-residual (MBConv) block without squeeze-excite.
#[derive(Module, Debug)]
pub struct MbConvBlock {
    /// 1×1 expansion (absent for expand ratio 1).
    pub expand: Option<ConvBn>,
    /// k×k depthwise convolution.
    pub depthwise: ConvBn,
    /// 1×1 linear projection.
    pub project: ConvBn,
    /// Identity shortcut (stride 1 and equal channels).
    pub residual: bool,
}

impl MbConvBlock {
    /// Forward pass.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut y = match &self.expand {
            Some(e) => relu6(e.forward(x.clone())),
            None => x.clone(),
        };
        y = relu6(self.depthwise.forward(y));
        y = self.project.forward(y);
        if self.residual { y + x } else { y }
    }

    /// Input channels.
    pub fn in_channels(&self) -> usize {
        match &self.expand {
            Some(e) => e.conv.weight.dims()[1],
            None => self.depthwise.conv.weight.dims()[0],
        }
    }

    /// The block moved to `device` to be fine-tuned there: on an autodiff
    /// device its parameters are made trainable (a block loaded for
    /// inference tracks no gradient, so without this nothing in it learns).
    pub fn for_training(self, device: &Device) -> Self {
        let block = self.to_device(device);
        if device.is_autodiff() { block.train() } else { block }
    }

    /// A randomly initialised block of the `index`-th block's geometry
    /// ([`block_geometry`]; He-normal weights, zero biases, BatchNorm folded
    /// away), or `None` past the last block. A skeleton to load trained
    /// weights into; to fine-tune, start from the pretrained block
    /// ([`EfficientNetLite0::blocks`]) instead.
    pub fn random(index: usize, seed: u64, device: &Device) -> Option<Self> {
        let g = block_geometry(index)?;
        let mid = g.c_in * g.expand;
        let spec = same_spec;
        let conv_bn = |s: ConvSpec, k: u64| ConvBn { conv: random_conv(s, seed.wrapping_add(k), device), bn: None };
        Some(Self {
            expand: (g.expand != 1).then(|| conv_bn(spec(g.c_in, mid, 1, 1, 1), 0)),
            depthwise: conv_bn(spec(mid, mid, g.kernel, g.stride, mid), 1),
            project: conv_bn(spec(mid, g.c_out, 1, 1, 1), 2),
            residual: g.stride == 1 && g.c_in == g.c_out,
        })
    }
}

/// Shape of one MBConv block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockGeometry {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Depthwise kernel size.
    pub kernel: usize,
    /// Depthwise stride.
    pub stride: usize,
    /// Expansion ratio of the hidden width.
    pub expand: usize,
    /// Output stride relative to the input image.
    pub out_stride: usize,
}

/// The geometry of block `index` (0–15), or `None` past the last.
pub fn block_geometry(index: usize) -> Option<BlockGeometry> {
    let mut out_stride = 2; // the stem
    let mut i = 0;
    for &(repeats, kernel, stride, expand, c_in, c_out) in &STAGES {
        for r in 0..repeats {
            let s = if r == 0 { stride } else { 1 };
            out_stride *= s;
            if i == index {
                let c_in = if r == 0 { c_in } else { c_out };
                return Some(BlockGeometry { c_in, c_out, kernel, stride: s, expand, out_stride });
            }
            i += 1;
        }
    }
    None
}

/// Options for loading EfficientNet-Lite0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EfficientNetConfig {
    /// Fold BatchNorm (inference) or keep it frozen (fine-tuning).
    pub batch_norm: BatchNormMode,
    /// Load the 1000-class ImageNet classifier (`_fc`); without it the
    /// `_fc.*` keys are ignored.
    pub classifier: bool,
}

impl Default for EfficientNetConfig {
    fn default() -> Self {
        Self { batch_norm: BatchNormMode::Fold, classifier: true }
    }
}

/// EfficientNet-Lite0 with ImageNet weights.
#[derive(Module, Debug)]
pub struct EfficientNetLite0 {
    /// 3×3 stride-2 stem.
    pub stem: ConvBn,
    /// The 16 MBConv blocks.
    pub blocks: Vec<MbConvBlock>,
    /// 1×1 head to 1280 channels.
    pub head: ConvBn,
    /// ImageNet classifier (1280 → 1000), if loaded.
    pub fc: Option<Linear>,
    /// Number of leading units frozen: 0 none, 1 the stem, 1 + s the stem and stages `0..s`.
    pub frozen_units: usize,
}

/// Block index range of each stage.
fn stage_ranges() -> Vec<std::ops::Range<usize>> {
    let mut start = 0;
    STAGES
        .iter()
        .map(|s| {
            let r = start..start + s.0;
            start += s.0;
            r
        })
        .collect()
}

impl EfficientNetLite0 {
    /// Loads the weights from any supported file (the legacy `.pth` of the
    /// PyPI package, a zip `.pth`, safetensors).
    ///
    /// # Errors
    /// Any [`WeightsError`]; a file for another network is a
    /// [`WeightsError::Mismatch`] listing the differing keys.
    pub fn load(path: impl AsRef<Path>, config: EfficientNetConfig, device: &Device) -> Result<Self, WeightsError> {
        Self::from_state_dict(load_state_dict(path)?, config, device)
    }

    /// Builds the network from a state dict (consumed; every key must be used).
    ///
    /// # Errors
    /// [`WeightsError::Mismatch`] with every missing, unexpected or mis-shaped key.
    pub fn from_state_dict(
        mut sd: StateDict,
        config: EfficientNetConfig,
        device: &Device,
    ) -> Result<Self, WeightsError> {
        sd.ignore(|k| k.ends_with(".num_batches_tracked"));
        if !config.classifier {
            sd.ignore(|k| k.starts_with("_fc."));
        }
        let mode = config.batch_norm;
        let spec = same_spec;
        let stem =
            take_conv_bn(&mut sd, spec(3, STEM_CHANNELS, 3, 2, 1), "_conv_stem.weight", "_bn0", BN_EPS, mode, device);
        let mut blocks = Vec::new();
        let mut complete = stem.is_some();
        for (idx, g) in (0..).map_while(|i| block_geometry(i).map(|g| (i, g))) {
            let BlockGeometry { c_in, c_out, kernel: k, stride: s, expand, .. } = g;
            let mid = c_in * expand;
            let p = format!("_blocks.{idx}");
            let expand_layer = if expand != 1 {
                let e = take_conv_bn(
                    &mut sd,
                    spec(c_in, mid, 1, 1, 1),
                    &format!("{p}._expand_conv.weight"),
                    &format!("{p}._bn0"),
                    BN_EPS,
                    mode,
                    device,
                );
                complete &= e.is_some();
                e
            } else {
                None
            };
            let dw = take_conv_bn(
                &mut sd,
                spec(mid, mid, k, s, mid),
                &format!("{p}._depthwise_conv.weight"),
                &format!("{p}._bn1"),
                BN_EPS,
                mode,
                device,
            );
            let pr = take_conv_bn(
                &mut sd,
                spec(mid, c_out, 1, 1, 1),
                &format!("{p}._project_conv.weight"),
                &format!("{p}._bn2"),
                BN_EPS,
                mode,
                device,
            );
            if let (Some(depthwise), Some(project)) = (dw, pr) {
                blocks.push(MbConvBlock {
                    expand: expand_layer,
                    depthwise,
                    project,
                    residual: s == 1 && c_in == c_out,
                });
            } else {
                complete = false;
            }
        }
        let head =
            take_conv_bn(&mut sd, spec(320, HEAD_CHANNELS, 1, 1, 1), "_conv_head.weight", "_bn1", BN_EPS, mode, device);
        let fc = if config.classifier {
            let fc = take_linear(&mut sd, "_fc", HEAD_CHANNELS, NUM_CLASSES, device);
            complete &= fc.is_some();
            fc
        } else {
            None
        };
        sd.finish()?;
        match (stem, head, complete) {
            (Some(stem), Some(head), true) => Ok(Self { stem, blocks, head, fc, frozen_units: 0 }),
            _ => Err(WeightsError::Corrupt { offset: 0, message: "incomplete EfficientNet-Lite0 weights".into() }),
        }
    }

    /// Freezes the stem and the first `stages` stages (0–7; 8 also freezes
    /// the head), so an optimiser leaves them untouched. The frozen levels
    /// report `frozen: true` in [`Backbone::levels`].
    pub fn freeze_stages(mut self, stages: usize) -> Self {
        let stages = stages.min(STAGES.len() + 1);
        let frozen_blocks: usize = STAGES.iter().take(stages).map(|s| s.0).sum();
        self.stem = self.stem.no_grad();
        self.blocks =
            self.blocks.into_iter().enumerate().map(|(i, b)| if i < frozen_blocks { b.no_grad() } else { b }).collect();
        if stages > STAGES.len() {
            self.head = self.head.no_grad();
        }
        self.frozen_units = 1 + stages;
        self
    }

    /// The stem and the first `blocks` MBConv blocks on a normalised
    /// `[n, 3, h, w]` input (e.g. everything below the blocks a detector
    /// fine-tunes).
    ///
    /// # Errors
    /// [`BackboneError::InvalidInput`] for a bad input or more blocks than the net has.
    pub fn forward_blocks(&self, input: Tensor<4>, blocks: usize) -> Result<Tensor<4>, BackboneError> {
        check_input(&input)?;
        if blocks > self.blocks.len() {
            return Err(BackboneError::InvalidInput(format!(
                "{blocks} blocks asked for; the net has {}",
                self.blocks.len()
            )));
        }
        Ok(self.blocks[..blocks].iter().fold(relu6(self.stem.forward(input)), |x, b| b.forward(x)))
    }

    /// The activations after each of `taps` blocks (non-decreasing block
    /// counts, as [`EfficientNetLite0::forward_blocks`] takes one) in one
    /// pass: e.g. `[STRIDE8_BLOCKS, STRIDE16_BLOCKS]` gives the deepest
    /// stride-8 and stride-16 features.
    ///
    /// # Errors
    /// [`BackboneError::InvalidInput`] for a bad input, decreasing taps or
    /// more blocks than the net has.
    pub fn forward_taps<const N: usize>(
        &self,
        input: Tensor<4>,
        taps: [usize; N],
    ) -> Result<[Tensor<4>; N], BackboneError> {
        if taps.windows(2).any(|w| w[1] < w[0]) {
            return Err(BackboneError::InvalidInput(format!("taps {taps:?} decrease")));
        }
        let first = taps.first().copied().unwrap_or(0);
        let last = taps.last().copied().unwrap_or(0);
        if last > self.blocks.len() {
            return Err(BackboneError::InvalidInput(format!(
                "{last} blocks asked for; the net has {}",
                self.blocks.len()
            )));
        }
        let (mut x, mut done) = (self.forward_blocks(input, first)?, first);
        Ok(std::array::from_fn(|i| {
            x = self.blocks[done..taps[i]].iter().fold(x.clone(), |x, b| b.forward(x));
            done = taps[i];
            x.clone()
        }))
    }

    /// ImageNet logits `[n, 1000]`.
    ///
    /// # Errors
    /// [`BackboneError::InvalidInput`] for a bad input or when the classifier was not loaded.
    pub fn logits(&self, input: Tensor<4>) -> Result<Tensor<2>, BackboneError> {
        let fc =
            self.fc.as_ref().ok_or_else(|| BackboneError::InvalidInput("classifier (_fc) was not loaded".into()))?;
        let feats = self.forward_features(input, usize::MAX)?;
        let head = feats
            .into_iter()
            .last()
            .map(|f| f.tensor)
            .ok_or_else(|| BackboneError::InvalidInput("no features".into()))?;
        let [n, c, _, _] = head.dims();
        let pooled = head.mean_dims(&[2, 3]).reshape([n, c]);
        Ok(fc.forward(pooled))
    }
}

/// `(name, stride, channels, (kernel, stride) of every layer up to the end of the level)`.
type LevelRow = (&'static str, usize, usize, Vec<(usize, usize)>);

/// One [`LevelRow`] per feature level.
fn level_table() -> Vec<LevelRow> {
    const NAMES: [&str; 7] = ["stage0", "stage1", "stage2", "stage3", "stage4", "stage5", "stage6"];
    let mut layers = vec![(3, 2)];
    let mut stride = 2;
    let mut out = vec![("stem", stride, STEM_CHANNELS, layers.clone())];
    for (i, &(repeats, k, s, _, _, c_out)) in STAGES.iter().enumerate() {
        for r in 0..repeats {
            layers.push((k, if r == 0 { s } else { 1 }));
        }
        stride *= s;
        out.push((NAMES[i], stride, c_out, layers.clone()));
    }
    out.push(("head", stride, HEAD_CHANNELS, layers));
    out
}

impl Backbone for EfficientNetLite0 {
    fn name(&self) -> &'static str {
        "efficientnet-lite0"
    }

    fn normalization(&self) -> InputNormalization {
        InputNormalization::EFFICIENTNET_LITE
    }

    fn levels(&self) -> Vec<FeatureLevel> {
        level_table()
            .into_iter()
            .enumerate()
            .map(|(i, (name, stride, channels, layers))| FeatureLevel {
                name: name.to_owned(),
                stride,
                channels,
                receptive_field_px: receptive_field(&layers),
                frozen: i < self.frozen_units,
            })
            .collect()
    }

    fn forward_features(&self, input: Tensor<4>, max_stride: usize) -> Result<Vec<FeatureMap>, BackboneError> {
        check_input(&input)?;
        let levels = self.levels();
        let last = last_level(&levels, max_stride)?;
        let mut out = Vec::with_capacity(last + 1);
        let mut x = relu6(self.stem.forward(input));
        out.push(FeatureMap { level: levels[0].clone(), tensor: x.clone() });
        for (s, range) in stage_ranges().into_iter().enumerate() {
            if s + 1 > last {
                return Ok(out);
            }
            for b in &self.blocks[range] {
                x = b.forward(x);
            }
            out.push(FeatureMap { level: levels[s + 1].clone(), tensor: x.clone() });
        }
        if last == levels.len() - 1 {
            let y = relu6(self.head.forward(x));
            out.push(FeatureMap { level: levels[last].clone(), tensor: y });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_geometry_follows_the_stage_table() {
        let g = |i| block_geometry(i).unwrap();
        // Block 8 opens stage 4: 80 → 112, 5 × 5, stride 1 at stride 16.
        assert_eq!(g(8), BlockGeometry { c_in: 80, c_out: 112, kernel: 5, stride: 1, expand: 6, out_stride: 16 });
        assert_eq!(g(9).c_in, 112);
        assert_eq!(g(5), BlockGeometry { c_in: 40, c_out: 80, kernel: 3, stride: 2, expand: 6, out_stride: 16 });
        assert_eq!(g(0), BlockGeometry { c_in: 32, c_out: 16, kernel: 3, stride: 1, expand: 1, out_stride: 2 });
        assert_eq!(g(15).out_stride, 32);
        assert_eq!(block_geometry(16), None);
    }

    #[test]
    fn block_counts_per_stride_end_where_the_geometry_changes_stride() {
        for stride in [2, 4, 8, 16, 32] {
            let n = blocks_through_stride(stride);
            assert_eq!(block_geometry(n - 1).unwrap().out_stride, stride, "last block at stride {stride}");
            assert_eq!(
                block_geometry(n - 1).unwrap().c_out,
                channels_through_stride(stride),
                "width at stride {stride}"
            );
            if let Some(next) = block_geometry(n) {
                assert_eq!(next.out_stride, 2 * stride, "first block past stride {stride}");
            }
        }
        assert_eq!((STRIDE8_BLOCKS, STRIDE16_BLOCKS), (5, 11));
        assert_eq!((STRIDE8_CHANNELS, STRIDE16_CHANNELS), (40, 112));
        assert_eq!((STRIDE32_BLOCKS, STRIDE32_CHANNELS), (16, 320));
        assert_eq!(blocks_through_stride(1), 0);
        assert_eq!(channels_through_stride(1), STEM_CHANNELS);
    }

    #[test]
    fn taps_equal_separate_partial_passes() {
        let device = Device::default();
        let net = EfficientNetLite0 {
            stem: ConvBn { conv: random_conv(same_spec(3, STEM_CHANNELS, 3, 2, 1), 5, &device), bn: None },
            blocks: (0..STRIDE16_BLOCKS).map(|i| MbConvBlock::random(i, 7, &device).unwrap()).collect(),
            head: ConvBn { conv: random_conv(same_spec(320, 8, 1, 1, 1), 6, &device), bn: None },
            fc: None,
            frozen_units: 0,
        };
        let x = Tensor::<4>::random([1, 3, 32, 48], burn::tensor::Distribution::Uniform(-1.0, 1.0), &device);
        let taps = net.forward_taps(x.clone(), [STRIDE8_BLOCKS, 9, STRIDE16_BLOCKS]).unwrap();
        for (t, got) in [STRIDE8_BLOCKS, 9, STRIDE16_BLOCKS].into_iter().zip(&taps) {
            let want: Vec<f32> = net.forward_blocks(x.clone(), t).unwrap().into_data().try_to_vec().unwrap();
            let got: Vec<f32> = got.clone().into_data().try_to_vec().unwrap();
            assert_eq!(got, want, "tap after {t} blocks");
        }
        assert_eq!(taps[0].dims(), [1, 40, 4, 6]);
        assert_eq!(taps[2].dims(), [1, 112, 2, 3]);
        assert!(net.forward_taps(x.clone(), [9, 5]).is_err(), "decreasing taps");
        assert!(net.forward_taps(x, [5, 12]).is_err(), "past the last block");
    }

    #[test]
    fn a_random_block_has_the_shapes_and_output_of_its_geometry() {
        let device = Device::default();
        let b = MbConvBlock::random(9, 3, &device).unwrap();
        assert!(b.residual && b.depthwise.bn.is_none());
        assert_eq!(b.in_channels(), 112);
        assert_eq!(MbConvBlock::random(0, 3, &device).unwrap().in_channels(), 32);
        assert_eq!(b.expand.as_ref().unwrap().conv.weight.dims(), [672, 112, 1, 1]);
        assert_eq!(b.depthwise.conv.weight.dims(), [672, 1, 5, 5]);
        assert_eq!(b.project.conv.weight.dims(), [112, 672, 1, 1]);
        assert!(MbConvBlock::random(0, 3, &device).unwrap().expand.is_none());
        let y = MbConvBlock::random(5, 3, &device).unwrap().forward(Tensor::zeros([1, 40, 8, 12], &device));
        assert_eq!(y.dims(), [1, 80, 4, 6]);
        assert!(MbConvBlock::random(16, 3, &device).is_none());
    }
}
