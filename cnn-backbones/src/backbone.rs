//! The [`Backbone`] abstraction: input normalisation, named feature levels
//! with stride, channels and receptive field, and which layers are frozen.

use burn::tensor::{Device, Tensor, TensorData};

use crate::error::BackboneError;

/// Per-channel input normalisation `(x − mean) / std`, on 0–255 RGB values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputNormalization {
    /// Channel means (R, G, B), 0–255 scale.
    pub mean: [f32; 3],
    /// Channel standard deviations (R, G, B), 0–255 scale.
    pub std: [f32; 3],
}

impl InputNormalization {
    /// EfficientNet-Lite (TF): `(x − 127) / 128`.
    pub const EFFICIENTNET_LITE: Self = Self { mean: [127.0; 3], std: [128.0; 3] };
    /// torchvision ImageNet statistics (VGG).
    pub const IMAGENET: Self = Self { mean: [123.675, 116.28, 103.53], std: [58.395, 57.12, 57.375] };

    /// Converts an interleaved 8-bit image (`channels` = 3 RGB, or 3 of
    /// e.g. an HHA encoding) of `width × height` into a normalised
    /// `[1, 3, height, width]` tensor.
    ///
    /// # Errors
    /// [`BackboneError::InvalidInput`] if `pixels.len() != width · height · 3`
    /// or the image is empty.
    pub fn image_to_tensor(
        &self,
        pixels: &[u8],
        width: usize,
        height: usize,
        device: &Device,
    ) -> Result<Tensor<4>, BackboneError> {
        if width == 0 || height == 0 || pixels.len() != width * height * 3 {
            return Err(BackboneError::InvalidInput(format!(
                "expected {width}×{height}×3 = {} bytes, got {}",
                width * height * 3,
                pixels.len()
            )));
        }
        let plane = width * height;
        let mut data = vec![0f32; 3 * plane];
        for (i, px) in pixels.chunks_exact(3).enumerate() {
            for c in 0..3 {
                data[c * plane + i] = (px[c] as f32 - self.mean[c]) / self.std[c];
            }
        }
        Ok(Tensor::from_data(TensorData::new(data, [1, 3, height, width]), device))
    }
}

/// One output of a backbone.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FeatureLevel {
    /// Name, e.g. `"stage5"` or `"conv5_3"`.
    pub name: String,
    /// Output stride relative to the input, in pixels.
    pub stride: usize,
    /// Channel count.
    pub channels: usize,
    /// Theoretical receptive field, in input pixels.
    pub receptive_field_px: usize,
    /// Whether every layer up to this level is frozen (not trainable).
    pub frozen: bool,
}

/// A feature map with its level.
#[derive(Debug, Clone)]
pub struct FeatureMap {
    /// Which level.
    pub level: FeatureLevel,
    /// `[n, channels, ⌈h/stride⌉, ⌈w/stride⌉]` (exact size depends on padding rules).
    pub tensor: Tensor<4>,
}

/// A pretrained feature extractor.
pub trait Backbone {
    /// Short name, e.g. `"efficientnet-lite0"`.
    fn name(&self) -> &'static str;
    /// Input normalisation the weights expect.
    fn normalization(&self) -> InputNormalization;
    /// The feature levels, shallow to deep.
    fn levels(&self) -> Vec<FeatureLevel>;
    /// Runs the network on `[n, 3, h, w]` up to (and including) the deepest
    /// level with stride ≤ `max_stride`, returning every level on the way.
    ///
    /// # Errors
    /// [`BackboneError::InvalidInput`] for a wrong channel count or an empty
    /// image; [`BackboneError::NoSuchLevel`] if no level has stride ≤ `max_stride`.
    fn forward_features(&self, input: Tensor<4>, max_stride: usize) -> Result<Vec<FeatureMap>, BackboneError>;

    /// The level with exactly this stride (the deepest one if several).
    ///
    /// # Errors
    /// [`BackboneError::NoSuchLevel`].
    fn level_at_stride(&self, stride: usize) -> Result<FeatureLevel, BackboneError> {
        let levels = self.levels();
        levels
            .iter()
            .rev()
            .find(|l| l.stride == stride)
            .cloned()
            .ok_or_else(|| BackboneError::NoSuchLevel { stride, available: levels.iter().map(|l| l.stride).collect() })
    }
}

/// Checks a `[n, 3, h, w]` input.
pub(crate) fn check_input(input: &Tensor<4>) -> Result<(), BackboneError> {
    let [n, c, h, w] = input.dims();
    if c != 3 || n == 0 || h == 0 || w == 0 {
        return Err(BackboneError::InvalidInput(format!("expected [n≥1, 3, h≥1, w≥1], got [{n}, {c}, {h}, {w}]")));
    }
    Ok(())
}

/// The deepest level index with stride ≤ `max_stride`.
pub(crate) fn last_level(levels: &[FeatureLevel], max_stride: usize) -> Result<usize, BackboneError> {
    levels.iter().rposition(|l| l.stride <= max_stride).ok_or_else(|| BackboneError::NoSuchLevel {
        stride: max_stride,
        available: levels.iter().map(|l| l.stride).collect(),
    })
}
