//! The trainable networks on top of the frozen backbone: the region
//! proposal network ([`Rpn`]) and the recognition head ([`RecognitionHead`]),
//! together [`DetectorHeads`] (with the backbone blocks fine-tuned, if any).

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Dropout, DropoutConfig, Initializer, Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::{leaky_relu, relu};
use burn::tensor::{Device, Tensor};
use cnn_backbones::MbConvBlock;

use crate::error::DetectError;

/// RPN hidden width (DenseCap: a 3 × 3 conv with 256 filters).
pub const RPN_HIDDEN: usize = 256;
/// Hidden widths of the released recognition head (fc → 2048 → 1024).
pub const HEAD_HIDDEN: [usize; 2] = [2048, 1024];
/// LeakyReLU slope of the released recognition head.
pub const LEAKY_SLOPE: f64 = 0.1;

/// Region proposal network: 3 × 3 conv (256) + ReLU, then per anchor an
/// objectness logit and an R-CNN box regression (both 1 × 1 convs; the box
/// conv starts at zero, so proposals start as the anchors).
#[derive(Module, Debug)]
pub struct Rpn {
    /// 3 × 3 conv, `c → 256`.
    pub conv: Conv2d,
    /// 1 × 1 conv, `256 → k` objectness logits.
    pub objectness: Conv2d,
    /// 1 × 1 conv, `256 → 4k` box regressions (zero-initialised).
    pub box_reg: Conv2d,
}

/// RPN outputs for one image.
#[derive(Debug, Clone)]
pub struct RpnOutput {
    /// `[k·h·w]` objectness logits (anchor order of [`crate::anchors::AnchorGrid::boxes`]).
    pub objectness: Tensor<1>,
    /// `[k·h·w, 4]` regressions `t` relative to the anchors.
    pub box_reg: Tensor<2>,
}

impl Rpn {
    /// A fresh RPN for `channels` input channels and `anchors` anchors per cell.
    pub fn new(channels: usize, anchors: usize, device: &Device) -> Self {
        let init = Initializer::Normal { mean: 0.0, std: 0.01 };
        let conv = Conv2dConfig::new([channels, RPN_HIDDEN], [3, 3])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .with_initializer(Initializer::KaimingNormal { gain: 2f64.sqrt(), fan_out_only: false })
            .init(device);
        let objectness = Conv2dConfig::new([RPN_HIDDEN, anchors], [1, 1]).with_initializer(init).init(device);
        let box_reg =
            Conv2dConfig::new([RPN_HIDDEN, 4 * anchors], [1, 1]).with_initializer(Initializer::Zeros).init(device);
        Self { conv, objectness, box_reg }
    }

    /// Anchors per cell.
    pub fn anchors(&self) -> usize {
        self.objectness.weight.dims()[0]
    }

    /// `features`: `[1, c, h, w]`.
    pub fn forward(&self, features: Tensor<4>) -> RpnOutput {
        let [_, _, h, w] = features.dims();
        let k = self.anchors();
        let x = relu(self.conv.forward(features)); // [1, 256, h, w]
        let objectness = self.objectness.forward(x.clone()).reshape([k * h * w]); // [k·h·w]
        let box_reg = self
            .box_reg
            .forward(x) // [1, 4k, h, w], channel = 4·anchor + coordinate
            .reshape([k, 4, h * w])
            .swap_dims(1, 2) // [k, h·w, 4]
            .reshape([k * h * w, 4]);
        RpnOutput { objectness, box_reg }
    }
}

/// The recognition head of the released classifier: the `7 × 7 × c` RoI
/// features → fc 2048 → LeakyReLU 0.1 → dropout → fc 1024 → LeakyReLU 0.1
/// → dropout, then class logits (`classes + 1`, index 0 = background), a
/// final box refinement (R-CNN `t` relative to the proposal) and an
/// objectness logit. With a box branch ([`RecognitionHead::box_fc`]) the
/// refinement comes from layers of its own on the RoI features instead of
/// the shared ones.
#[derive(Module, Debug)]
pub struct RecognitionHead {
    /// First fully connected layer.
    pub fc1: Linear,
    /// Second fully connected layer.
    pub fc2: Linear,
    /// Class logits (background first).
    pub classify: Linear,
    /// Final box refinement (zero-initialised), on the shared 1024 features
    /// or, with [`RecognitionHead::box_fc`], on that branch's.
    pub box_reg: Linear,
    /// The separate box branch's hidden layer (RoI features → its width,
    /// [`crate::DenseCapConfig::box_branch`]), when there is one.
    pub box_fc: Option<Linear>,
    /// Final objectness.
    pub objectness: Linear,
    /// Dropout after each hidden layer.
    pub dropout: Dropout,
}

/// Recognition head outputs for `r` regions.
#[derive(Debug, Clone)]
pub struct HeadOutput {
    /// `[r, classes + 1]` logits, background first.
    pub class_logits: Tensor<2>,
    /// `[r, 4]` box refinements.
    pub box_reg: Tensor<2>,
    /// `[r]` objectness logits.
    pub objectness: Tensor<1>,
    /// `[r, 1024]` region features (the SVM's input).
    pub features: Tensor<2>,
}

impl RecognitionHead {
    /// A fresh head for RoI features of `input` values and `classes` object
    /// classes; `box_branch` > 0 gives the box refinement a hidden layer of
    /// that width of its own (0: from the shared layers, DenseCap's).
    pub fn new(input: usize, classes: usize, dropout: f64, box_branch: usize, device: &Device) -> Self {
        let small = Initializer::Normal { mean: 0.0, std: 0.01 };
        let hidden = |i, o| {
            LinearConfig::new(i, o)
                .with_initializer(Initializer::KaimingNormal { gain: 2f64.sqrt(), fan_out_only: false })
                .init(device)
        };
        let fc1 = hidden(input, HEAD_HIDDEN[0]);
        let fc2 = hidden(HEAD_HIDDEN[0], HEAD_HIDDEN[1]);
        let classify = LinearConfig::new(HEAD_HIDDEN[1], classes + 1).with_initializer(small.clone()).init(device);
        let box_in = if box_branch > 0 { box_branch } else { HEAD_HIDDEN[1] };
        let box_reg = LinearConfig::new(box_in, 4).with_initializer(Initializer::Zeros).init(device);
        let objectness = LinearConfig::new(HEAD_HIDDEN[1], 1).with_initializer(small).init(device);
        // Drawn last, so a head without the branch is initialised as before.
        let box_fc = (box_branch > 0).then(|| hidden(input, box_branch));
        Self { fc1, fc2, classify, box_reg, box_fc, objectness, dropout: DropoutConfig::new(dropout).init() }
    }

    /// Object classes (without background).
    pub fn classes(&self) -> usize {
        self.classify.weight.dims()[1] - 1
    }

    /// `rois`: `[r, s·s, c]` from [`crate::roi::RoiSampler`].
    pub fn forward(&self, rois: Tensor<3>) -> HeadOutput {
        let [r, n, c] = rois.dims();
        let flat = rois.reshape([r, n * c]);
        let box_reg =
            self.box_fc.as_ref().map(|fc| self.box_reg.forward(leaky_relu(fc.forward(flat.clone()), LEAKY_SLOPE)));
        let x = self.dropout.forward(leaky_relu(self.fc1.forward(flat), LEAKY_SLOPE)); // [r, 2048]
        let features = leaky_relu(self.fc2.forward(x), LEAKY_SLOPE); // [r, 1024]
        let x = self.dropout.forward(features.clone());
        HeadOutput {
            class_logits: self.classify.forward(x.clone()),
            box_reg: box_reg.unwrap_or_else(|| self.box_reg.forward(x.clone())),
            objectness: self.objectness.forward(x).reshape([r]),
            features,
        }
    }
}

/// Everything trained on the cached backbone features.
#[derive(Module, Debug)]
pub struct DetectorHeads {
    /// The region proposal network.
    pub rpn: Rpn,
    /// The recognition head.
    pub head: RecognitionHead,
    /// The backbone's fine-tuned last blocks
    /// ([`crate::DenseCapConfig::tuned_blocks`]; empty when all is frozen),
    /// run on the RGB channels (the first block's input,
    /// [`crate::DenseCapConfig::tuned_input_channels`]) of the cached
    /// features before the RPN and the RoI sampler.
    pub tuned: Vec<MbConvBlock>,
}

impl DetectorHeads {
    /// The features the RPN and the RoI sampler see: `frozen` (`[1, c, h,
    /// w]`, [`crate::Features::tensor`]) with its RGB part passed through
    /// the tuned blocks, the rest (HHA parts) unchanged; with `fine`
    /// ([`crate::Features::fine`], `[1, c', h', w']` at stride 8) that
    /// result upsampled bilinearly to `h' × w'` and concatenated behind it
    /// ([`cnn_backbones::concat_upsampled`]).
    ///
    /// # Errors
    /// [`DetectError::InvalidInput`] when `fine` and `frozen` disagree in batch size.
    pub fn trunk(&self, frozen: Tensor<4>, fine: Option<Tensor<4>>) -> Result<Tensor<4>, DetectError> {
        let coarse = self.coarse(frozen);
        Ok(match fine {
            None => coarse,
            Some(fine) => cnn_backbones::concat_upsampled(fine, coarse)?,
        })
    }

    /// The stride-16 part of [`DetectorHeads::trunk`].
    fn coarse(&self, frozen: Tensor<4>) -> Tensor<4> {
        if self.tuned.is_empty() {
            return frozen;
        }
        let [_, c, _, _] = frozen.dims();
        let k = self.tuned[0].in_channels();
        let rgb = frozen.clone().narrow(1, 0, k);
        let rgb = self.tuned.iter().fold(rgb, |x, b| b.forward(x));
        if c == k { rgb } else { Tensor::cat(vec![rgb, frozen.narrow(1, k, c - k)], 1) }
    }
}
