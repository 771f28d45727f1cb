//! The frozen early layers ([`FrozenFront`]) and the depth encodings they
//! read ([`encode_depth`]).
//!
//! Nothing here is trained: on two CPU cores a backward pass through a
//! pretrained network at full resolution costs far more than the three
//! trained layers, so the front's output is computed once per frame (and
//! per mirror image) and cached for training ([`crate::train`]). A config
//! that fine-tunes the last blocks ([`SegNetConfig::tuned_blocks`]) stops
//! the frozen pass below them and hands over the activations entering
//! them ([`FrontFeatures::tuned_input`]); the blocks train with the head.

use std::path::Path;

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::MaxPool2dConfig;
use burn::nn::{Initializer, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use cnn_backbones::{
    Backbone, EfficientNetConfig, EfficientNetLite0, InputNormalization, MbConvBlock, concat_upsampled,
};
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};

use crate::config::{
    DepthInput, FAITHFUL_CHANNELS, FrontKind, MAX_TUNED_BLOCKS, STRIDE8_BLOCKS, STRIDE16_BLOCKS, STRIDE32_BLOCKS,
    SegNetConfig,
};
use crate::error::SegError;

/// The 3-channel depth image a configuration's depth branch reads: HHA
/// (from `depth` and `cam`) or raw depth replicated (module doc of
/// [`crate::config`]); `None` without a depth branch.
///
/// # Errors
/// HHA errors (sizes that disagree).
pub fn encode_depth(
    input: DepthInput,
    depth: &DepthImage,
    cam: &CameraIntrinsics,
) -> Result<Option<RgbImage>, SegError> {
    Ok(match input {
        DepthInput::None => None,
        DepthInput::Hha => Some(rgbd_fusion::hha::hha_gupta(depth, None, cam)?),
        DepthInput::RawDepth { min_m, max_m } => {
            let data = depth
                .as_slice()
                .iter()
                .flat_map(|&d| {
                    let v = if d > 0.0 {
                        (1.0 + 254.0 * ((d - min_m) / (max_m - min_m)).clamp(0.0, 1.0)).round()
                    } else {
                        0.0
                    };
                    [v as u8; 3]
                })
                .collect();
            Some(RgbImage::from_vec(depth.width(), depth.height(), data)?)
        }
    })
}

/// The published OverFeat-shaped RGB front: conv 3→96 11×11 (pad 5) +
/// ReLU + 2× max-pool, conv 96→256 5×5 (pad 2) + ReLU + 2× max-pool.
#[derive(Module, Debug)]
pub struct FaithfulRgbFront {
    /// 11 × 11 convolution.
    pub conv1: Conv2d,
    /// 5 × 5 convolution.
    pub conv2: Conv2d,
}

/// The published HHA front: conv 3→96 11×11 (pad 5) + ReLU + 4× max-pool.
#[derive(Module, Debug)]
pub struct FaithfulDepthFront {
    /// 11 × 11 convolution.
    pub conv1: Conv2d,
}

fn he_conv(c_in: usize, c_out: usize, k: usize, device: &Device) -> Conv2d {
    let p = k / 2;
    Conv2dConfig::new([c_in, c_out], [k, k])
        .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
        .with_initializer(Initializer::KaimingNormal { gain: 2f64.sqrt(), fan_out_only: false })
        .init(device)
}

fn pool(x: Tensor<4>, k: usize) -> Tensor<4> {
    MaxPool2dConfig::new([k, k]).init().forward(x)
}

/// What one pass of the fast front gives ([`FrozenFront::fast_pass`]).
struct FastPass {
    stride8: Tensor<4>,
    tuned_input: Option<Tensor<4>>,
    context: Option<Tensor<4>>,
}

/// `[b, c, h, w]` → `[1, b·c, h, w]` (the first item's channels first).
fn batch_to_channels(x: Tensor<4>) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    x.reshape([1, b * c, h, w])
}

#[derive(Debug)]
enum Nets {
    Fast(Box<EfficientNetLite0>),
    Faithful(Box<(FaithfulRgbFront, Option<FaithfulDepthFront>)>),
}

/// Front features of one image.
#[derive(Debug, Clone)]
pub struct FrontFeatures {
    /// `[1, c, h/s, w/s]` (c = [`SegNetConfig::frozen_channels`], s =
    /// [`SegNetConfig::stride`]): everything the trained layers see, or
    /// with fine-tuned blocks the stride-8 part of each branch.
    pub tensor: Tensor<4>,
    /// With fine-tuned blocks ([`SegNetConfig::tuned_blocks`]): the
    /// activations entering them, one batch item per branch (RGB first),
    /// `[branches, c, h/16, w/16]` (c = [`SegNetConfig::tuned_input_channels`];
    /// stride 8 when all of stage 3 is tuned); `None` otherwise.
    pub tuned_input: Option<Tensor<4>>,
    /// With context ([`SegNetConfig::context`]): the last block's output of
    /// each branch, `[1, c, h/32, w/32]` (c = [`SegNetConfig::context_channels`],
    /// RGB channels first); `None` otherwise.
    pub context: Option<Tensor<4>>,
    /// Network input size `(w, h)`.
    pub input_size: (usize, usize),
    /// Original image size `(w, h)`.
    pub image_size: (u32, u32),
    /// Whether the image was mirrored left–right.
    pub flipped: bool,
}

/// The frozen front of a [`SegNetConfig`].
#[derive(Debug)]
pub struct FrozenFront {
    nets: Nets,
    config: SegNetConfig,
    device: Device,
}

impl FrozenFront {
    /// The front for `config`: EfficientNet-Lite0 from `weights` (the
    /// PyPI `.pth`, `scripts/fetch-weights.sh`), or the faithful front
    /// initialised from its seed (`weights` unused).
    ///
    /// # Errors
    /// Invalid config; weights that cannot be loaded.
    pub fn load(config: &SegNetConfig, weights: &Path, device: &Device) -> Result<Self, SegError> {
        config.validate()?;
        let nets = match config.front {
            FrontKind::EfficientNetLite0 => {
                let cfg = EfficientNetConfig { classifier: false, ..EfficientNetConfig::default() };
                Nets::Fast(Box::new(EfficientNetLite0::load(weights, cfg, device)?))
            }
            FrontKind::Faithful { seed } => {
                // Drawn now, from the seed alone (burn draws a parameter when
                // first read: at the first frame otherwise, from whatever the
                // random stream held then).
                let (rgb, depth) = cnn_backbones::layers::build_seeded(device, seed, || {
                    let rgb = FaithfulRgbFront {
                        conv1: he_conv(3, 96, 11, device),
                        conv2: he_conv(96, FAITHFUL_CHANNELS[0], 5, device),
                    };
                    let depth = config
                        .depth
                        .is_used()
                        .then(|| FaithfulDepthFront { conv1: he_conv(3, FAITHFUL_CHANNELS[1], 11, device) });
                    (rgb, depth)
                });
                Nets::Faithful(Box::new((rgb, depth)))
            }
        };
        Ok(Self { nets, config: config.clone(), device: device.clone() })
    }

    /// The config it serves.
    pub fn config(&self) -> &SegNetConfig {
        &self.config
    }

    /// Copies of the blocks the config fine-tunes, with their pretrained
    /// weights: where fine-tuning starts ([`crate::SegNet::from_pretrained`]).
    /// Empty for a config that tunes none.
    ///
    /// # Errors
    /// [`SegError::InvalidConfig`] for a config that tunes blocks of a front without them.
    pub fn pretrained_tuned_blocks(&self) -> Result<Vec<MbConvBlock>, SegError> {
        let t = self.config.tuned_blocks;
        match &self.nets {
            _ if t == 0 => Ok(Vec::new()),
            Nets::Fast(net) if t <= MAX_TUNED_BLOCKS => Ok(net.blocks[STRIDE16_BLOCKS - t..STRIDE16_BLOCKS].to_vec()),
            _ => Err(SegError::InvalidConfig {
                field: "tuned_blocks",
                message: format!("{t} blocks cannot be fine-tuned on {:?}", self.config.front),
            }),
        }
    }

    /// The device it runs on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    fn normalization(&self) -> InputNormalization {
        match &self.nets {
            Nets::Fast(n) => n.normalization(),
            Nets::Faithful(_) => InputNormalization::IMAGENET,
        }
    }

    fn input(&self, img: &RgbImage, flip: bool) -> Result<Tensor<4>, SegError> {
        let size = self.config.input_size(img.width(), img.height());
        let (w, h) = (img.width() as usize, img.height() as usize);
        let x = self.normalization().image_to_tensor_resized(img.as_raw(), w, h, size, &self.device)?; // [1, 3, h', w']
        Ok(if flip { x.flip([3]) } else { x })
    }

    /// The fast front on a batch `[b, 3, h, w]` (one item per branch): the
    /// stride-8 features (stage 2's output, with stage 4's upsampled behind
    /// it without tuned blocks: `[b, 40 or 152, h/8, w/8]`), the activations
    /// entering the tuned blocks and the last block's output (stride 32),
    /// the latter two when the config asks for them.
    fn fast_pass(&self, net: &EfficientNetLite0, x: Tensor<4>) -> Result<FastPass, SegError> {
        let (t, context) = (self.config.tuned_blocks, self.config.context > 0);
        let mid = STRIDE16_BLOCKS - t;
        let last = if context { STRIDE32_BLOCKS } else { mid };
        let [s8, s16, s32] = net.forward_taps(x, [STRIDE8_BLOCKS, mid, last])?; // [b, 40, h/8, w/8], [b, c, h/16, w/16], …
        let context = context.then_some(s32); // [b, 320, h/32, w/32]
        Ok(if t == 0 {
            FastPass { stride8: concat_upsampled(s8, s16)?, tuned_input: None, context }
        } else {
            FastPass { stride8: s8, tuned_input: Some(s16), context }
        })
    }

    /// The views of one image a segmenter runs on: its features, then with
    /// `flip_test` those of its left–right mirror
    /// ([`crate::SegNet::segment_views`]).
    ///
    /// # Errors
    /// As [`FrozenFront::extract`].
    pub fn extract_views(
        &self,
        rgb: &RgbImage,
        depth: Option<&RgbImage>,
        flip_test: bool,
    ) -> Result<Vec<FrontFeatures>, SegError> {
        let mut views = vec![self.extract(rgb, depth, false)?];
        if flip_test {
            views.push(self.extract(rgb, depth, true)?);
        }
        Ok(views)
    }

    /// Front features of `rgb` and, with a depth branch, its 3-channel
    /// depth image `depth` ([`encode_depth`]), optionally mirrored.
    ///
    /// # Errors
    /// [`SegError::InvalidInput`] for an empty image, a depth image of
    /// another size than the colour, or one missing when the config needs it.
    pub fn extract(&self, rgb: &RgbImage, depth: Option<&RgbImage>, flip: bool) -> Result<FrontFeatures, SegError> {
        if rgb.width() == 0 || rgb.height() == 0 {
            return Err(SegError::InvalidInput("empty colour image".into()));
        }
        let depth = match (self.config.depth.is_used(), depth) {
            (true, None) => {
                return Err(SegError::InvalidInput(format!(
                    "this segmenter needs a depth image ({:?})",
                    self.config.depth
                )));
            }
            (true, Some(d)) if (d.width(), d.height()) != (rgb.width(), rgb.height()) => {
                return Err(SegError::InvalidInput(format!(
                    "depth image is {}×{}, colour is {}×{}",
                    d.width(),
                    d.height(),
                    rgb.width(),
                    rgb.height()
                )));
            }
            (true, d) => d,
            (false, _) => None,
        };
        let (mut tuned_input, mut context) = (None, None);
        let tensor = match &self.nets {
            Nets::Fast(net) => {
                // RGB and depth image through the shared frozen weights as one batch: [b, 3, h, w].
                let mut inputs = vec![self.input(rgb, flip)?];
                if let Some(d) = depth {
                    inputs.push(self.input(d, flip)?);
                }
                let pass = self.fast_pass(net, Tensor::cat(inputs, 0))?;
                tuned_input = pass.tuned_input; // [b, c, h/16, w/16]
                context = pass.context.map(batch_to_channels); // [1, 320·b, h/32, w/32]
                batch_to_channels(pass.stride8) // [1, c·b, h/8, w/8]: RGB channels first
            }
            Nets::Faithful(nets) => {
                let (rgb_net, depth_net) = nets.as_ref();
                let x = pool(relu(rgb_net.conv1.forward(self.input(rgb, flip)?)), 2); // [1, 96, h/2, w/2]
                let x = pool(relu(rgb_net.conv2.forward(x)), 2); // [1, 256, h/4, w/4]
                match (depth_net, depth) {
                    (Some(dn), Some(d)) => {
                        let y = pool(relu(dn.conv1.forward(self.input(d, flip)?)), 4); // [1, 96, h/4, w/4]
                        Tensor::cat(vec![x, y], 1) // [1, 352, h/4, w/4]
                    }
                    _ => x,
                }
            }
        };
        Ok(FrontFeatures {
            tensor,
            tuned_input,
            context,
            input_size: self.config.input_size(rgb.width(), rgb.height()),
            image_size: (rgb.width(), rgb.height()),
            flipped: flip,
        })
    }
}
