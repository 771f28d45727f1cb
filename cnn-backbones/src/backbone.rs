//! The [`Backbone`] abstraction: input normalisation, named feature levels
//! with stride, channels and receptive field, and which layers are frozen.

use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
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

    /// [`InputNormalization::image_to_tensor`], then resized bilinearly to
    /// `out_w × out_h` where that differs from the image: `[1, 3, out_h,
    /// out_w]`, the network input of a model that scales its images (e.g.
    /// longest side 720 px). Corner-aligned (the first and the last pixel
    /// centres of each row and column map onto each other; burn's
    /// `align_corners` default), as the detector and the segmenter of this
    /// workspace were trained.
    ///
    /// # Errors
    /// As [`InputNormalization::image_to_tensor`], and
    /// [`BackboneError::InvalidInput`] for an empty output size.
    pub fn image_to_tensor_resized(
        &self,
        pixels: &[u8],
        width: usize,
        height: usize,
        (out_w, out_h): (usize, usize),
        device: &Device,
    ) -> Result<Tensor<4>, BackboneError> {
        if out_w == 0 || out_h == 0 {
            return Err(BackboneError::InvalidInput(format!("output size {out_w}×{out_h} is empty")));
        }
        let x = self.image_to_tensor(pixels, width, height, device)?;
        Ok(if (out_w, out_h) == (width, height) {
            x
        } else {
            interpolate(x, InterpolateOptions::new(InterpolateMode::Bilinear).with_output_size([out_h, out_w]))
        })
    }
}

/// `width × height` scaled so its longest side is `longest_px` (each side
/// rounded, at least 1): the network input size of a model that fixes its
/// input's longest side (DenseCap: 720 px).
pub fn size_with_longest_side(width: u32, height: u32, longest_px: usize) -> (usize, usize) {
    let s = longest_px as f64 / width.max(height).max(1) as f64;
    (((width as f64 * s).round() as usize).max(1), ((height as f64 * s).round() as usize).max(1))
}

/// `x` (`[n, c, h', w']`) resized bilinearly with half-pixel centres
/// (`align_corners` off) to `[n, c, h, w]`: how every feature map here is
/// brought onto a finer grid.
pub fn resize_bilinear(x: Tensor<4>, [h, w]: [usize; 2]) -> Tensor<4> {
    interpolate(
        x,
        InterpolateOptions::new(InterpolateMode::Bilinear).with_align_corners(false).with_output_size([h, w]),
    )
}

/// A one-level feature pyramid: `fine` (`[n, c_f, h, w]`) with `coarse`
/// (`[n, c_c, h', w']`, typically stride 16 against the fine stride 8)
/// resized bilinearly to `h × w` and concatenated behind it:
/// `[n, c_f + c_c, h, w]`.
///
/// # Errors
/// [`BackboneError::InvalidInput`] when the batch sizes differ or a map is empty.
pub fn concat_upsampled(fine: Tensor<4>, coarse: Tensor<4>) -> Result<Tensor<4>, BackboneError> {
    let ([n, _, h, w], [m, _, h2, w2]) = (fine.dims(), coarse.dims());
    if n != m || [n, h, w, h2, w2].contains(&0) {
        return Err(BackboneError::InvalidInput(format!(
            "fine map {:?} and coarse map {:?}: batch sizes differ or a map is empty",
            fine.dims(),
            coarse.dims()
        )));
    }
    Ok(Tensor::cat(vec![fine, resize_bilinear(coarse, [h, w])], 1))
}

/// The deepest of `feats` (as [`Backbone::forward_features`] returns them) with exactly `stride`.
///
/// # Errors
/// [`BackboneError::NoSuchLevel`] when none has it.
pub fn deepest_at_stride(feats: &[FeatureMap], stride: usize) -> Result<Tensor<4>, BackboneError> {
    feats
        .iter()
        .rev()
        .find(|f| f.level.stride == stride)
        .map(|f| f.tensor.clone())
        .ok_or_else(|| BackboneError::NoSuchLevel { stride, available: feats.iter().map(|f| f.level.stride).collect() })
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

#[cfg(test)]
mod tests {
    use super::*;

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec().unwrap()
    }

    #[test]
    fn a_resized_input_is_normalised_and_bilinear() {
        let device = Device::default();
        let n = InputNormalization { mean: [10.0, 20.0, 30.0], std: [2.0, 4.0, 5.0] };
        // 2 × 1 image: R 10 then 30; doubling the width corner-aligned samples it at
        // 0, 1/3, 2/3 and 1 pixel: 10, 16.67, 23.33, 30, normalised (v − 10) / 2.
        let px = [10, 20, 30, 30, 20, 30];
        let x = n.image_to_tensor_resized(&px, 2, 1, (4, 1), &device).unwrap();
        assert_eq!(x.dims(), [1, 3, 1, 4]);
        let v = values(x);
        for (got, want) in v[..4].iter().zip([0.0, 10.0 / 3.0, 20.0 / 3.0, 10.0]) {
            assert!((got - want).abs() < 1e-5, "{:?}", &v[..4]);
        }
        assert_eq!(&v[4..8], &[0.0; 4]);
        assert_eq!(
            values(n.image_to_tensor_resized(&px, 2, 1, (2, 1), &device).unwrap()),
            values(n.image_to_tensor(&px, 2, 1, &device).unwrap())
        );
        assert!(n.image_to_tensor_resized(&px, 2, 1, (0, 1), &device).is_err());
        assert!(n.image_to_tensor_resized(&px[..5], 2, 1, (4, 1), &device).is_err());
    }

    #[test]
    fn the_longest_side_is_scaled_to_the_asked_length() {
        assert_eq!(size_with_longest_side(640, 480, 720), (720, 540));
        assert_eq!(size_with_longest_side(480, 640, 720), (540, 720));
        assert_eq!(size_with_longest_side(1280, 720, 720), (720, 405));
        assert_eq!(size_with_longest_side(1000, 1, 10), (10, 1), "never an empty side");
    }

    #[test]
    fn the_coarse_map_is_resized_onto_the_fine_grid_behind_it() {
        let device = Device::default();
        let fine = Tensor::<4>::ones([1, 2, 2, 4], &device);
        let coarse = Tensor::<4>::from_data(TensorData::new(vec![1.0f32, 3.0], [1, 1, 1, 2]), &device);
        let y = concat_upsampled(fine, coarse).unwrap();
        assert_eq!(y.dims(), [1, 3, 2, 4]);
        let v = values(y);
        assert_eq!(&v[..16], &[1.0; 16], "the fine channels come first, unchanged");
        assert_eq!(&v[16..], &[1.0, 1.5, 2.5, 3.0, 1.0, 1.5, 2.5, 3.0]);
        let e = concat_upsampled(Tensor::ones([2, 1, 2, 2], &device), Tensor::ones([1, 1, 1, 1], &device));
        assert!(matches!(e, Err(BackboneError::InvalidInput(_))));
    }

    #[test]
    fn the_deepest_map_of_a_stride_is_found_or_named_missing() {
        let device = Device::default();
        let map = |stride, c| FeatureMap {
            level: FeatureLevel {
                name: format!("s{stride}c{c}"),
                stride,
                channels: c,
                receptive_field_px: 1,
                frozen: true,
            },
            tensor: Tensor::zeros([1, c, 1, 1], &device),
        };
        let feats = [map(8, 1), map(8, 2), map(16, 3)];
        assert_eq!(deepest_at_stride(&feats, 8).unwrap().dims()[1], 2);
        assert_eq!(deepest_at_stride(&feats, 16).unwrap().dims()[1], 3);
        match deepest_at_stride(&feats, 32) {
            Err(BackboneError::NoSuchLevel { stride: 32, available }) => assert_eq!(available, [8, 8, 16]),
            other => panic!("{other:?}"),
        }
    }
}
