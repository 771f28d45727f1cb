//! The three trained layers ([`SegHead`]), and the front's fine-tuned
//! blocks when the config has them.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Dropout, DropoutConfig, Initializer, PRelu, PReluConfig, PaddingConfig2d};
use burn::tensor::{Device, Tensor};
use cnn_backbones::{MbConvBlock, resize_bilinear};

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
    /// The stride-32 context projection ([`crate::SegNetConfig::context`]).
    pub context: Option<ContextProjection>,
}

/// 1 × 1 conv + PReLU from the front's stride-32 features to the context
/// channels ([`crate::SegNetConfig::context`]).
#[derive(Module, Debug)]
pub struct ContextProjection {
    /// `context_channels → context`, 1 × 1.
    pub conv: Conv2d,
    /// Its PReLU.
    pub act: PRelu,
}

impl ContextProjection {
    /// A fresh projection `c_in → width` (He-initialised).
    pub fn new(c_in: usize, width: usize, device: &Device) -> Self {
        let he = Initializer::KaimingNormal { gain: 2f64.sqrt(), fan_out_only: false };
        Self {
            conv: conv(c_in, width, 1, 1, he, device),
            act: PReluConfig::new().with_num_parameters(width).init(device),
        }
    }

    /// `[1, c_in, h', w']` → `[1, width, h, w]`: projected at stride 32,
    /// then resized bilinearly (half-pixel centres) to `[h, w]`.
    pub fn forward(&self, x: Tensor<4>, [h, w]: [usize; 2]) -> Tensor<4> {
        let y = self.act.forward(self.conv.forward(x)); // [1, width, h/32, w/32]
        resize_bilinear(y, [h, w])
    }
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
            context: None,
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
    /// the frozen front's layout, `[1, 152·b, h/8, w/8]`; with a context
    /// projection, `context` (`[1, 320·b, h/32, w/32]`) projected and
    /// resized behind all of that. Shapes are the caller's to check
    /// ([`crate::SegNet::check_features`]).
    pub fn trunk(&self, frozen: Tensor<4>, tuned_input: Option<Tensor<4>>, context: Option<Tensor<4>>) -> Tensor<4> {
        let x = match tuned_input.filter(|_| !self.tuned.is_empty()) {
            None => frozen,
            Some(x) => {
                let y = self.tuned.iter().fold(x, |x, b| b.forward(x)); // [b, 112, h/16, w/16]
                let [b, _, _, _] = y.dims();
                let [_, c, h, w] = frozen.dims();
                let y = resize_bilinear(y, [h, w]);
                let x = Tensor::cat(vec![frozen.reshape([b, c / b, h, w]), y], 1); // [b, 152, h/8, w/8]
                let [_, cb, _, _] = x.dims();
                x.reshape([1, b * cb, h, w])
            }
        };
        match (&self.context, context) {
            (Some(p), Some(ctx)) => {
                let [_, _, h, w] = x.dims();
                Tensor::cat(vec![x, p.forward(ctx, [h, w])], 1) // [1, 152·b + context, h/8, w/8]
            }
            _ => x,
        }
    }

    /// `features`: `[n, c, h, w]` → logits `[n, planes, h, w]`.
    pub fn forward(&self, features: Tensor<4>) -> Tensor<4> {
        let x = self.dropout1.forward(self.act1.forward(self.conv1.forward(features))); // [n, 128, h, w]
        let x = self.dropout2.forward(self.act2.forward(self.conv2.forward(x))); // [n, 64, h, w]
        self.classify.forward(x) // [n, planes, h, w]
    }
}
