//! The frozen part: scaling the image to the network input and running the
//! pretrained backbone(s) to stride 16 ([`FeatureExtractor`]).
//!
//! Training fine-tunes nothing here: on two CPU cores a backward pass
//! through the backbone at 720 px costs far more than the rest of the
//! network, so its output is computed once per frame (and per flip) and
//! cached ([`crate::train`]). The trade: the backbone keeps its ImageNet
//! features (no adaptation of the early and middle layers to the objects),
//! which the paper's fine-tuning of everything above conv1 had. With
//! [`DenseCapConfig::tuned_blocks`] the last blocks move out of this frozen
//! part into the trained [`crate::net::DetectorHeads`]: the extractor then
//! stops below them (at 80 channels when all of stage 4 is tuned).

use std::path::Path;

use burn::tensor::module::adaptive_avg_pool2d;
use burn::tensor::{Device, Tensor};
use cnn_backbones::{
    Backbone, EfficientNetConfig, EfficientNetLite0, MbConvBlock, Vgg16, Vgg16Config, deepest_at_stride,
};
use rgbd_fusion::RgbImage;

use crate::config::{
    BackboneKind, DenseCapConfig, FEATURE_STRIDE, FINE_STRIDE, MAX_TUNED_BLOCKS, STRIDE8_BLOCKS, STRIDE16_BLOCKS,
};
use crate::error::DetectError;

/// A pretrained stride-16 feature extractor.
#[derive(Debug)]
pub enum BackboneNet {
    /// EfficientNet-Lite0 (BatchNorm folded).
    EfficientNet(Box<EfficientNetLite0>),
    /// VGG-16 convolutions.
    Vgg16(Box<Vgg16>),
}

impl BackboneNet {
    /// Loads the backbone of `kind` from `weights` (EfficientNet-Lite0: the
    /// PyPI `.pth`; VGG-16: a torchvision `.pth` or safetensors).
    ///
    /// # Errors
    /// [`DetectError::Weights`] for a missing, corrupt or mismatched file.
    pub fn load(kind: BackboneKind, weights: &Path, device: &Device) -> Result<Self, DetectError> {
        Ok(match kind {
            BackboneKind::EfficientNetLite0 => {
                let cfg = EfficientNetConfig { classifier: false, ..EfficientNetConfig::default() };
                Self::EfficientNet(Box::new(EfficientNetLite0::load(weights, cfg, device)?))
            }
            BackboneKind::Vgg16 => Self::Vgg16(Box::new(Vgg16::load(weights, Vgg16Config::default(), device)?)),
        })
    }

    /// Which kind.
    pub fn kind(&self) -> BackboneKind {
        match self {
            Self::EfficientNet(_) => BackboneKind::EfficientNetLite0,
            Self::Vgg16(_) => BackboneKind::Vgg16,
        }
    }

    fn backbone(&self) -> &dyn Backbone {
        match self {
            Self::EfficientNet(n) => n.as_ref(),
            Self::Vgg16(n) => n.as_ref(),
        }
    }

    /// The deepest stride-16 features of a normalised `[1, 3, h, w]` input,
    /// or, with `tuned` > 0 blocks fine-tuned elsewhere, the input of the
    /// first of them; with `fine`, also the deepest stride-8 features.
    fn levels(&self, x: Tensor<4>, tuned: usize, fine: bool) -> Result<(Option<Tensor<4>>, Tensor<4>), DetectError> {
        match (tuned, fine) {
            (0, false) => Ok((None, stride16_of(self.backbone(), x)?)),
            (0, true) => {
                let feats = self.backbone().forward_features(x, FEATURE_STRIDE)?;
                Ok((Some(deepest_at_stride(&feats, FINE_STRIDE)?), deepest_at_stride(&feats, FEATURE_STRIDE)?))
            }
            (t, false) => Ok((None, self.tunable(t)?.forward_blocks(x, STRIDE16_BLOCKS - t)?)),
            (t, true) => {
                // tuned ≤ MAX_TUNED_BLOCKS: all above stride 8.
                let [s8, below] = self.tunable(t)?.forward_taps(x, [STRIDE8_BLOCKS, STRIDE16_BLOCKS - t])?;
                Ok((Some(s8), below))
            }
        }
    }

    /// Copies of the last `tuned` stride-16 blocks with their pretrained
    /// weights: where fine-tuning starts.
    fn last_blocks(&self, tuned: usize) -> Result<Vec<MbConvBlock>, DetectError> {
        Ok(self.tunable(tuned)?.blocks[STRIDE16_BLOCKS - tuned..STRIDE16_BLOCKS].to_vec())
    }

    /// The network whose last `tuned` stride-16 blocks can be fine-tuned.
    fn tunable(&self, tuned: usize) -> Result<&EfficientNetLite0, DetectError> {
        match self {
            Self::EfficientNet(n) if tuned <= MAX_TUNED_BLOCKS => Ok(n),
            _ => Err(DetectError::InvalidConfig {
                field: "tuned_blocks",
                message: format!("{tuned} blocks cannot be fine-tuned on {:?}", self.kind()),
            }),
        }
    }
}

/// The deepest stride-16 features of `net` on a normalised `[1, 3, h, w]` input.
pub(crate) fn stride16_of(net: &dyn Backbone, x: Tensor<4>) -> Result<Tensor<4>, DetectError> {
    Ok(deepest_at_stride(&net.forward_features(x, FEATURE_STRIDE)?, FEATURE_STRIDE)?)
}

/// `img` normalised for `net` and resized (bilinear) to `(w, h)`: `[1, 3, h, w]`.
pub(crate) fn network_input(
    net: &dyn Backbone,
    img: &RgbImage,
    size: (usize, usize),
    device: &Device,
) -> Result<Tensor<4>, DetectError> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    Ok(net.normalization().image_to_tensor_resized(img.as_raw(), w, h, size, device)?)
}

/// Frozen backbone features of one image.
#[derive(Debug, Clone)]
pub struct Features {
    /// `[1, c, ⌈h/16⌉, ⌈w/16⌉]` (c = [`DenseCapConfig::frozen_channels`]).
    pub tensor: Tensor<4>,
    /// With [`DenseCapConfig::feature_stride`] 8: the RGB backbone's
    /// deepest stride-8 features, `[1, c, ⌈h/8⌉, ⌈w/8⌉]` (c =
    /// [`DenseCapConfig::fine_channels`]); `None` at stride 16.
    pub fine: Option<Tensor<4>>,
    /// Network input size `(w, h)` in pixels.
    pub input_size: (usize, usize),
    /// Original image size `(w, h)`.
    pub image_size: (u32, u32),
    /// Whether the image was mirrored left–right before the backbone.
    pub flipped: bool,
}

impl Features {
    /// `(original / input)` scale per axis, for boxes back to image pixels.
    pub fn scale_to_image(&self) -> (f32, f32) {
        (self.image_size.0 as f32 / self.input_size.0 as f32, self.image_size.1 as f32 / self.input_size.1 as f32)
    }
}

/// The frozen backbone(s) and input scaling of a detector.
#[derive(Debug)]
pub struct FeatureExtractor {
    rgb: BackboneNet,
    hha: Option<BackboneNet>,
    config: DenseCapConfig,
    device: Device,
}

impl FeatureExtractor {
    /// The extractor for `config` from pretrained `weights`; with
    /// `depth.hha_cnn` a second copy runs on HHA ("initialised from RGB").
    ///
    /// # Errors
    /// Invalid config, or weights that cannot be loaded.
    pub fn load(config: &DenseCapConfig, weights: &Path, device: &Device) -> Result<Self, DetectError> {
        config.validate()?;
        let rgb = BackboneNet::load(config.backbone, weights, device)?;
        let hha = if config.depth.hha_cnn { Some(BackboneNet::load(config.backbone, weights, device)?) } else { None };
        Ok(Self { rgb, hha, config: config.clone(), device: device.clone() })
    }

    /// An extractor from backbones built elsewhere (e.g. a distilled HHA network).
    ///
    /// # Errors
    /// [`DetectError::ModelMismatch`] when a backbone is not of `config.backbone`
    /// or `hha` is given without `depth.hha_cnn` (or missing with it).
    pub fn from_backbones(
        config: &DenseCapConfig,
        rgb: BackboneNet,
        hha: Option<BackboneNet>,
        device: &Device,
    ) -> Result<Self, DetectError> {
        config.validate()?;
        let wrong_kind = rgb.kind() != config.backbone || hha.as_ref().is_some_and(|h| h.kind() != config.backbone);
        if wrong_kind || hha.is_some() != config.depth.hha_cnn {
            return Err(DetectError::ModelMismatch {
                path: "<backbones>".into(),
                message: format!(
                    "backbones do not match {:?} with hha_cnn = {}",
                    config.backbone, config.depth.hha_cnn
                ),
            });
        }
        Ok(Self { rgb, hha, config: config.clone(), device: device.clone() })
    }

    /// The config this extractor serves.
    pub fn config(&self) -> &DenseCapConfig {
        &self.config
    }

    /// The RGB backbone's last [`DenseCapConfig::tuned_blocks`] blocks with
    /// their pretrained weights, where [`crate::DenseCap::from_pretrained`]
    /// starts fine-tuning.
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`] for a backbone that cannot be fine-tuned.
    pub fn pretrained_tuned_blocks(&self) -> Result<Vec<MbConvBlock>, DetectError> {
        self.rgb.last_blocks(self.config.tuned_blocks)
    }

    /// The device it runs on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// A normalised, resized (and optionally mirrored) `[1, 3, h, w]` input.
    fn input(&self, net: &BackboneNet, img: &RgbImage, flip: bool) -> Result<Tensor<4>, DetectError> {
        let x = network_input(net.backbone(), img, self.config.input_size(img.width(), img.height()), &self.device)?;
        Ok(if flip { x.flip([3]) } else { x })
    }

    /// Features of `rgb` (and `hha`, same size, when the config uses depth).
    ///
    /// # Errors
    /// [`DetectError::InvalidInput`] for an empty image, an HHA image of
    /// another size, or HHA missing when the config needs it.
    pub fn extract(&self, rgb: &RgbImage, hha: Option<&RgbImage>, flip: bool) -> Result<Features, DetectError> {
        if rgb.width() == 0 || rgb.height() == 0 {
            return Err(DetectError::InvalidInput("empty colour image".into()));
        }
        let depth = self.config.depth;
        let hha = match (depth.needs_hha(), hha) {
            (true, None) => return Err(DetectError::InvalidInput("this detector needs an HHA image".into())),
            (true, Some(h)) if (h.width(), h.height()) != (rgb.width(), rgb.height()) => {
                return Err(DetectError::InvalidInput(format!(
                    "HHA is {}×{}, colour is {}×{}",
                    h.width(),
                    h.height(),
                    rgb.width(),
                    rgb.height()
                )));
            }
            (true, h) => h,
            (false, _) => None,
        };
        let input_size = self.config.input_size(rgb.width(), rgb.height());
        let tuned = self.config.tuned_blocks;
        let fine = self.config.feature_stride == FINE_STRIDE;
        let (fine, rgb16) = self.rgb.levels(self.input(&self.rgb, rgb, flip)?, tuned, fine)?;
        let mut parts = vec![rgb16]; // [1, c, h/16, w/16]
        let [_, _, fh, fw] = parts[0].dims();
        if let (Some(net), Some(h)) = (&self.hha, hha) {
            parts.push(net.levels(self.input(net, h, flip)?, 0, false)?.1);
        }
        if let (true, Some(h)) = (depth.hha_concat, hha) {
            // HHA in [−1, 1], averaged over each feature cell: [1, 3, h/16, w/16].
            let x = self.input(&self.rgb, h, flip)?;
            let x = adaptive_avg_pool2d(x, [fh, fw]);
            parts.push(x);
        }
        let tensor = if parts.len() == 1 { parts.pop().expect("one part") } else { Tensor::cat(parts, 1) };
        Ok(Features { tensor, fine, input_size, image_size: (rgb.width(), rgb.height()), flipped: flip })
    }
}
