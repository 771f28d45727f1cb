//! The three trained layers ([`SegHead`]), and the front's fine-tuned
//! blocks when the config has them.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Dropout, DropoutConfig, Initializer, PRelu, PReluConfig, PaddingConfig2d};
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor};
use cnn_backbones::MbConvBlock;

use crate::config::HeadConfig;

/// conv → PReLU → dropout → conv → PReLU → dropout → conv to class logits
/// (background first); every layer keeps the spatial size ("same" padding).
#[derive(Module, Debug)]
pub struct SegHead {
    /// First trained conv, `c → hidden[0]`.
    pub conv1: Conv2d,
    /// Its PReLU (one slope per channel).
    pub act1: PRelu,
    /// Second trained conv, `hidden[0] → hidden[1]`.
    pub conv2: Conv2d,
    /// Its PReLU.
    pub act2: PRelu,
    /// Last conv to `planes` logits.
    pub classify: Conv2d,
    /// Dropout after the first layer.
    pub dropout1: Dropout,
    /// Dropout after the second layer.
    pub dropout2: Dropout,
    /// The front's fine-tuned blocks, shared by the branches (empty when
    /// the whole front is frozen).
    pub tuned: Vec<MbConvBlock>,
}

fn conv(c_in: usize, c_out: usize, k: usize, dilation: usize, init: Initializer, device: &Device) -> Conv2d {
    let p = dilation * (k - 1) / 2;
    Conv2dConfig::new([c_in, c_out], [k, k])
        .with_dilation([dilation, dilation])
        .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
        .with_initializer(init)
        .init(device)
}

impl SegHead {
    /// A fresh head on `channels` input channels with `planes` outputs.
    pub fn new(channels: usize, planes: usize, c: &HeadConfig, device: &Device) -> Self {
        let he = Initializer::KaimingNormal { gain: 2f64.sqrt(), fan_out_only: false };
        let small = Initializer::Normal { mean: 0.0, std: 0.01 };
        Self {
            conv1: conv(channels, c.hidden[0], c.kernel, c.dilation, he.clone(), device),
            act1: PReluConfig::new().with_num_parameters(c.hidden[0]).init(device),
            conv2: conv(c.hidden[0], c.hidden[1], c.kernel, c.dilation, he, device),
            act2: PReluConfig::new().with_num_parameters(c.hidden[1]).init(device),
            classify: conv(c.hidden[1], planes, c.kernel, 1, small, device),
            dropout1: DropoutConfig::new(c.dropout[0]).init(),
            dropout2: DropoutConfig::new(c.dropout[1]).init(),
            tuned: Vec::new(),
        }
    }

    /// Input channels.
    pub fn channels(&self) -> usize {
        self.conv1.weight.dims()[1]
    }

    /// Output planes (background + classes).
    pub fn planes(&self) -> usize {
        self.classify.weight.dims()[0]
    }

    /// The three layers' input from a front's output: `frozen` itself
    /// without tuned blocks; with them, `tuned_input` (`[b, c, h', w']`, one
    /// item per branch) through the blocks, resized (bilinear) to `frozen`'s
    /// stride-8 grid and placed after each branch's stride-8 channels —
    /// the frozen front's layout, `[1, 152·b, h/8, w/8]`. Shapes are the
    /// caller's to check ([`crate::SegNet::check_features`]).
    pub fn trunk(&self, frozen: Tensor<4>, tuned_input: Option<Tensor<4>>) -> Tensor<4> {
        let Some(x) = tuned_input.filter(|_| !self.tuned.is_empty()) else {
            return frozen;
        };
        let y = self.tuned.iter().fold(x, |x, b| b.forward(x)); // [b, 112, h/16, w/16]
        let [b, _, _, _] = y.dims();
        let [_, c, h, w] = frozen.dims();
        let y = interpolate(
            y,
            InterpolateOptions::new(InterpolateMode::Bilinear).with_align_corners(false).with_output_size([h, w]),
        );
        let x = Tensor::cat(vec![frozen.reshape([b, c / b, h, w]), y], 1); // [b, 152, h/8, w/8]
        let [_, cb, _, _] = x.dims();
        x.reshape([1, b * cb, h, w])
    }

    /// `features`: `[n, c, h, w]` → logits `[n, planes, h, w]`.
    pub fn forward(&self, features: Tensor<4>) -> Tensor<4> {
        let x = self.dropout1.forward(self.act1.forward(self.conv1.forward(features))); // [n, 128, h, w]
        let x = self.dropout2.forward(self.act2.forward(self.conv2.forward(x))); // [n, 64, h, w]
        self.classify.forward(x) // [n, planes, h, w]
    }
}
