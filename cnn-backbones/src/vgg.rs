//! VGG-16 (torchvision layout: `features.{0,2,5,…,28}`, optional
//! `classifier.{0,3}` as fc6/fc7) and an OverFeat-shaped front end.

use std::path::Path;

use burn::module::Module;
use burn::nn::Linear;
use burn::nn::conv::Conv2d;
use burn::tensor::activation::relu;
use burn::tensor::module::max_pool2d;
use burn::tensor::ops::MaxPoolOptions;
use burn::tensor::{Device, Tensor};

use crate::backbone::{Backbone, FeatureLevel, FeatureMap, InputNormalization, check_input, last_level};
use crate::error::{BackboneError, WeightsError};
use crate::layers::{ConvSpec, Pad, random_conv, receptive_field, take_conv, take_linear};
use crate::weights::{StateDict, load_state_dict};

/// Convolutions per block of VGG-16.
const BLOCK_CONVS: [usize; 5] = [2, 2, 3, 3, 3];
/// Names of the block outputs.
const LEVEL_NAMES: [&str; 6] = ["conv1_2", "conv2_2", "conv3_3", "conv4_3", "conv5_3", "pool5"];

/// Shape options of VGG-16.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vgg16Config {
    /// Channels of the five conv blocks (torchvision: 64, 128, 256, 512, 512).
    pub widths: [usize; 5],
    /// Load fc6/fc7 (`classifier.0`, `classifier.3`) as the DenseCap
    /// recognition base; without it every `classifier.*` key is ignored.
    pub fc: bool,
    /// Width of fc6/fc7 (4096).
    pub fc_width: usize,
}

impl Default for Vgg16Config {
    fn default() -> Self {
        Self { widths: [64, 128, 256, 512, 512], fc: false, fc_width: 4096 }
    }
}

/// fc6 and fc7 of VGG-16, applied to 7 × 7 RoI features.
#[derive(Module, Debug)]
pub struct Vgg16Fc {
    /// `classifier.0`: (c·7·7) → fc_width.
    pub fc6: Linear,
    /// `classifier.3`: fc_width → fc_width.
    pub fc7: Linear,
}

impl Vgg16Fc {
    /// `[n, c, 7, 7]` → `[n, fc_width]` (ReLU after both; dropout is a
    /// training-time choice of the caller).
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let [n, c, h, w] = x.dims();
        let flat = x.reshape([n, c * h * w]);
        relu(self.fc7.forward(relu(self.fc6.forward(flat))))
    }
}

/// The VGG-16 convolution stack.
#[derive(Module, Debug)]
pub struct Vgg16 {
    /// The 13 3×3 convolutions, in order.
    pub convs: Vec<Conv2d>,
    /// fc6/fc7 if loaded.
    pub fc: Option<Vgg16Fc>,
    /// Channel widths of the blocks.
    pub widths: [usize; 5],
    /// Number of leading conv blocks frozen.
    pub frozen_blocks: usize,
}

impl Vgg16 {
    /// Loads torchvision VGG-16 weights from a `.pth` (zip or legacy) or safetensors file.
    ///
    /// # Errors
    /// Any [`WeightsError`]; wrong keys or shapes are a [`WeightsError::Mismatch`].
    pub fn load(path: impl AsRef<Path>, config: Vgg16Config, device: &Device) -> Result<Self, WeightsError> {
        Self::from_state_dict(load_state_dict(path)?, config, device)
    }

    /// Builds the network from a torchvision state dict. `classifier.6`
    /// (the ImageNet fc8) is always ignored.
    ///
    /// # Errors
    /// [`WeightsError::Mismatch`] with every missing, unexpected or mis-shaped key.
    pub fn from_state_dict(mut sd: StateDict, config: Vgg16Config, device: &Device) -> Result<Self, WeightsError> {
        sd.ignore(|k| k.starts_with("classifier.6.") || (!config.fc && k.starts_with("classifier.")));
        let mut convs = Vec::new();
        let (mut index, mut c_in, mut complete) = (0, 3, true);
        for (block, &n) in BLOCK_CONVS.iter().enumerate() {
            let c_out = config.widths[block];
            for _ in 0..n {
                let spec = ConvSpec { c_in, c_out, kernel: 3, stride: 1, groups: 1, padding: Pad::Explicit(1) };
                let w = format!("features.{index}.weight");
                let b = format!("features.{index}.bias");
                match take_conv(&mut sd, spec, &w, &b, device) {
                    Some(c) => convs.push(c),
                    None => complete = false,
                }
                c_in = c_out;
                index += 2; // conv, relu
            }
            index += 1; // max pool
        }
        let fc = if config.fc {
            let last = config.widths[4];
            let fc6 = take_linear(&mut sd, "classifier.0", last * 49, config.fc_width, device);
            let fc7 = take_linear(&mut sd, "classifier.3", config.fc_width, config.fc_width, device);
            match (fc6, fc7) {
                (Some(fc6), Some(fc7)) => Some(Vgg16Fc { fc6, fc7 }),
                _ => {
                    complete = false;
                    None
                }
            }
        } else {
            None
        };
        sd.finish()?;
        if !complete {
            return Err(WeightsError::Corrupt { offset: 0, message: "incomplete VGG-16 weights".into() });
        }
        Ok(Self { convs, fc, widths: config.widths, frozen_blocks: 0 })
    }

    /// He-initialised convolutions (no fc6/fc7), for benchmarks and for
    /// training from scratch.
    pub fn random(widths: [usize; 5], seed: u64, device: &Device) -> Self {
        let mut convs = Vec::new();
        let mut c_in = 3;
        for (block, &n) in BLOCK_CONVS.iter().enumerate() {
            for _ in 0..n {
                let spec =
                    ConvSpec { c_in, c_out: widths[block], kernel: 3, stride: 1, groups: 1, padding: Pad::Explicit(1) };
                convs.push(random_conv(spec, seed.wrapping_add(convs.len() as u64), device));
                c_in = widths[block];
            }
        }
        Self { convs, fc: None, widths, frozen_blocks: 0 }
    }

    /// Freezes the first `blocks` conv blocks (0–5).
    pub fn freeze_blocks(mut self, blocks: usize) -> Self {
        let blocks = blocks.min(5);
        let n: usize = BLOCK_CONVS[..blocks].iter().sum();
        self.convs = self.convs.into_iter().enumerate().map(|(i, c)| if i < n { c.no_grad() } else { c }).collect();
        self.frozen_blocks = blocks;
        self
    }
}

fn pool2(x: Tensor<4>) -> Tensor<4> {
    max_pool2d(x, MaxPoolOptions::new([2, 2]))
}

impl Backbone for Vgg16 {
    fn name(&self) -> &'static str {
        "vgg16"
    }

    fn normalization(&self) -> InputNormalization {
        InputNormalization::IMAGENET
    }

    fn levels(&self) -> Vec<FeatureLevel> {
        let mut layers = Vec::new();
        let mut out = Vec::new();
        for (block, &n) in BLOCK_CONVS.iter().enumerate() {
            layers.extend(std::iter::repeat_n((3, 1), n));
            out.push(FeatureLevel {
                name: LEVEL_NAMES[block].to_owned(),
                stride: 1 << block,
                channels: self.widths[block],
                receptive_field_px: receptive_field(&layers),
                frozen: block < self.frozen_blocks,
            });
            layers.push((2, 2));
        }
        out.push(FeatureLevel {
            name: LEVEL_NAMES[5].to_owned(),
            stride: 32,
            channels: self.widths[4],
            receptive_field_px: receptive_field(&layers),
            frozen: self.frozen_blocks >= 5,
        });
        out
    }

    fn forward_features(&self, input: Tensor<4>, max_stride: usize) -> Result<Vec<FeatureMap>, BackboneError> {
        check_input(&input)?;
        let levels = self.levels();
        let last = last_level(&levels, max_stride)?;
        let [_, _, h, w] = input.dims();
        let need = levels[last].stride;
        if h < need || w < need {
            return Err(BackboneError::InvalidInput(format!(
                "VGG-16 to stride {need} needs at least {need}×{need} input, got {w}×{h}"
            )));
        }
        let mut out = Vec::new();
        let mut x = input;
        let mut conv = self.convs.iter();
        for (block, &n) in BLOCK_CONVS.iter().enumerate() {
            if block > 0 {
                x = pool2(x);
            }
            for c in conv.by_ref().take(n) {
                x = relu(c.forward(x));
            }
            out.push(FeatureMap { level: levels[block].clone(), tensor: x.clone() });
            if block == last {
                return Ok(out);
            }
        }
        out.push(FeatureMap { level: levels[5].clone(), tensor: pool2(x) });
        Ok(out)
    }
}

/// The OverFeat ("fast") front end the paper's segmentation net used:
/// conv 3→96 11×11 stride 4 + ReLU + 2×2 max-pool, conv 96→256 5×5 + ReLU +
/// 2×2 max-pool. Keys `features.0.*` and `features.3.*`.
#[derive(Module, Debug)]
pub struct OverFeatFront {
    /// 11×11 stride-4 convolution.
    pub conv1: Conv2d,
    /// 5×5 convolution.
    pub conv2: Conv2d,
}

const OVERFEAT_CONV1: ConvSpec =
    ConvSpec { c_in: 3, c_out: 96, kernel: 11, stride: 4, groups: 1, padding: Pad::Explicit(0) };
const OVERFEAT_CONV2: ConvSpec =
    ConvSpec { c_in: 96, c_out: 256, kernel: 5, stride: 1, groups: 1, padding: Pad::Explicit(0) };

impl OverFeatFront {
    /// Loads the two layers from a weight file.
    ///
    /// # Errors
    /// Any [`WeightsError`].
    pub fn load(path: impl AsRef<Path>, device: &Device) -> Result<Self, WeightsError> {
        Self::from_state_dict(load_state_dict(path)?, device)
    }

    /// Builds the two layers from a state dict.
    ///
    /// # Errors
    /// [`WeightsError::Mismatch`] for wrong keys or shapes.
    pub fn from_state_dict(mut sd: StateDict, device: &Device) -> Result<Self, WeightsError> {
        let c1 = take_conv(&mut sd, OVERFEAT_CONV1, "features.0.weight", "features.0.bias", device);
        let c2 = take_conv(&mut sd, OVERFEAT_CONV2, "features.3.weight", "features.3.bias", device);
        sd.finish()?;
        match (c1, c2) {
            (Some(conv1), Some(conv2)) => Ok(Self { conv1, conv2 }),
            _ => Err(WeightsError::Corrupt { offset: 0, message: "incomplete OverFeat weights".into() }),
        }
    }

    /// He-initialised layers (the OverFeat weights are not distributable).
    pub fn random(seed: u64, device: &Device) -> Self {
        Self {
            conv1: random_conv(OVERFEAT_CONV1, seed, device),
            conv2: random_conv(OVERFEAT_CONV2, seed ^ 0x5eed, device),
        }
    }
}

impl Backbone for OverFeatFront {
    fn name(&self) -> &'static str {
        "overfeat-front"
    }

    fn normalization(&self) -> InputNormalization {
        InputNormalization::IMAGENET
    }

    fn levels(&self) -> Vec<FeatureLevel> {
        vec![
            FeatureLevel {
                name: "pool1".into(),
                stride: 8,
                channels: 96,
                receptive_field_px: receptive_field(&[(11, 4), (2, 2)]),
                frozen: false,
            },
            FeatureLevel {
                name: "pool2".into(),
                stride: 16,
                channels: 256,
                receptive_field_px: receptive_field(&[(11, 4), (2, 2), (5, 1), (2, 2)]),
                frozen: false,
            },
        ]
    }

    fn forward_features(&self, input: Tensor<4>, max_stride: usize) -> Result<Vec<FeatureMap>, BackboneError> {
        check_input(&input)?;
        let [_, _, h, w] = input.dims();
        if h < 23 || w < 23 {
            return Err(BackboneError::InvalidInput(format!("OverFeat front needs at least 23×23 input, got {w}×{h}")));
        }
        let levels = self.levels();
        let last = last_level(&levels, max_stride)?;
        let p1 = pool2(relu(self.conv1.forward(input)));
        let mut out = vec![FeatureMap { level: levels[0].clone(), tensor: p1.clone() }];
        if last >= 1 {
            let [_, _, h1, w1] = p1.dims();
            if h1 < 6 || w1 < 6 {
                return Err(BackboneError::InvalidInput("input too small for the OverFeat pool2 level".into()));
            }
            out.push(FeatureMap { level: levels[1].clone(), tensor: pool2(relu(self.conv2.forward(p1))) });
        }
        Ok(out)
    }
}
